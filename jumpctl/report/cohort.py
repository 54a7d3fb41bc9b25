"""The cohort plot of ``jumpctl analyze-batch``: both measured heights, and the simulated one."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

from jumpctl.io.atomic import atomic_write_bytes

__all__ = ["write_cohort_plot"]


def write_cohort_plot(path: str | Path, rows: Sequence[dict]) -> Path:
    """Per analysed jump: the flight-time and impulse heights, and the simulated one if any."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r["status"] == "ok"]
    names = [f"{r['trial']}#{r['jump']}" for r in ok]
    x = range(len(ok))
    fig, ax = plt.subplots(figsize=(max(6.0, 0.6 * len(ok) + 2), 4.0))
    for key, label, mark in (
        ("jump_height_flight_time_m", "flight time", "o"),
        ("jump_height_impulse_m", "take-off velocity", "s"),
        ("simulated_jump_height_m", "simulated (apex above standing)", "^"),
    ):
        pts = [(i, r[key]) for i, r in zip(x, ok, strict=True) if r.get(key) is not None]
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], mark, label=label)
    ax.set_xticks(list(x))
    ax.set_xticklabels(names, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("height [m]")
    failed = len(rows) - len(ok)
    ax.set_title(f"{len(ok)} jumps analysed" + (f", {failed} trials failed" if failed else ""))
    ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())
