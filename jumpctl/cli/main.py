"""Command line of jumpctl: the robot (simulate, solve, land), the human (§2), looking at results.

Exit status: 0 on success, 2 on bad input (a clear message names the field and value) or a
failed simulation (non-finite state, with the time), 130 when interrupted. Nothing is written
unless the run succeeds.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from jumpctl import __version__
from jumpctl.cli import human, optimal, validate, viewing
from jumpctl.cli import simulate as simulate_cmd
from jumpctl.exceptions import JumpctlError, ParameterError, SimulationError

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``jumpctl`` command."""
    p = argparse.ArgumentParser(prog="jumpctl", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"jumpctl {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for family in (simulate_cmd, optimal, viewing, human, validate):
        family.add_parsers(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``jumpctl`` command line; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        for family in (simulate_cmd, optimal, viewing, human, validate):
            if args.command in family.COMMANDS:
                return family.run(args)
        raise ParameterError("command", args.command, "unknown")  # pragma: no cover
    except KeyboardInterrupt:
        hint = " (run the same command again to resume)" if args.command == "sweep" else ""
        print(f"\njumpctl: interrupted{hint}", file=sys.stderr)
        return 130
    except SimulationError as exc:
        print(f"jumpctl: error: simulation failed: {exc}", file=sys.stderr)
        return 2
    except JumpctlError as exc:
        print(f"jumpctl: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
