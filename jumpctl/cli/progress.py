"""Progress bars of the long commands, drawn by tqdm on stderr (on a terminal only)."""

from __future__ import annotations

import shutil
import sys

__all__ = ["StageBar"]

#: What each stage of a solve is called on its bar.
STAGE_LABELS = {
    "setup": "setting up",
    "compile": "compiling",
    "starts": "starts",
    "refinement": "mesh refinement",
}


class StageBar:
    """One tqdm bar per stage, fed as ``bar(stage, done, total, note)``.

    Args:
        enabled: Draw at all (False for ``--no-progress``); tqdm itself draws nothing when
            stderr is not a terminal.
    """

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self._bar = None
        self._stage: str | None = None

    def __call__(self, stage: str, done: int, total: int, note: str = "") -> None:
        """Show ``done`` of ``total`` for ``stage`` with a short note."""
        if not self.enabled:
            return
        from tqdm import tqdm

        if stage != self._stage:
            self.close()
            self._stage = stage
            self._bar = tqdm(
                total=total,
                desc=STAGE_LABELS.get(stage, stage),
                file=sys.stderr,
                ncols=shutil.get_terminal_size((100, 20)).columns or 100,
                bar_format="{desc}: {n_fmt}/{total_fmt} |{bar}| {elapsed} {postfix}",
            )
        bar = self._bar
        bar.total = total
        bar.n = done
        bar.set_postfix_str(note, refresh=False)
        bar.refresh()

    def close(self) -> None:
        """End the current bar (it stays on the screen)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
            self._stage = None
