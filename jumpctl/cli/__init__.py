"""The ``jumpctl`` command line (one module per command family; see :mod:`.main`).

:func:`main` imports the commands (and with them Pinocchio and CasADi) only once it runs, so
that Ctrl-C during the imports ends the command with one line and exit status 130.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

__all__ = ["main", "build_parser"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``jumpctl`` command line; returns the exit status."""
    try:
        from jumpctl.cli.app import main as run
    except KeyboardInterrupt:
        print("\njumpctl: interrupted", file=sys.stderr)
        return 130
    return run(argv)


def __getattr__(name: str) -> Any:
    if name == "build_parser":
        from jumpctl.cli.app import build_parser

        return build_parser
    raise AttributeError(f"module 'jumpctl.cli' has no attribute {name!r}")
