"""Command line of jumpctl: the robot (simulate, solve, land), the human (§2), looking at results.

Exit status: 0 on success, 2 on bad input (a clear message names the field and value) or a
failed simulation (non-finite state, with the time), 130 when interrupted. Nothing is written
unless the run succeeds.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

from jumpctl import __version__
from jumpctl.cli import human, lab, optimal, study, validate, viewing
from jumpctl.cli import simulate as simulate_cmd
from jumpctl.cli.common import INTERRUPTED, stop_if_interrupted
from jumpctl.exceptions import JumpctlError, ParameterError, SimulationError
from jumpctl.io.atomic import atomic_write_text
from jumpctl.io.resultdir import staged

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``jumpctl`` command."""
    p = argparse.ArgumentParser(prog="jumpctl", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"jumpctl {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for family in (simulate_cmd, optimal, study, viewing, human, validate, lab):
        family.add_parsers(sub)
    return p


#: commands whose ``--out`` is a whole result, written into a staging directory and renamed
#: into place at the end (sweeps resume in place instead: see :func:`jumpctl.io.resultdir.claim`)
STAGED_KINDS = {
    "simulate": "simulate",
    "study": "study",
    "solve": "solve",
    "land": "land",
    "simulate-human": "simulate-human",
    "human-model": "human-model",
    "synth-session": "synth-session",
    "analyze": "analyze",
    "analyze-batch": "analyze-batch",
}


def _on_sigint(signum, frame) -> None:
    INTERRUPTED.set()
    raise KeyboardInterrupt


def _mark_kind(d: Path, kind: str) -> None:
    """Record the result's kind in its ``summary.json`` (first key), if it has one."""
    f = d / "summary.json"
    if f.is_file():
        s = json.loads(f.read_text())
        if s.get("kind") != kind:
            atomic_write_text(f, json.dumps({"kind": kind, **s}, indent=2) + "\n")


def _run(args: argparse.Namespace, family) -> int:
    if hasattr(family, "prepare"):  # flag checks and defaults, before anything is computed
        family.prepare(args)
    kind = STAGED_KINDS.get(args.command)
    args.final_out = getattr(args, "out", None)
    if kind is None:
        return family.run(args)
    with staged(args.out, kind, force=args.force) as stage:
        args.out = stage.path
        rc = family.run(args)
        stop_if_interrupted()  # a solver that swallowed Ctrl-C and returned
        if rc in (0, 1):  # 1: a solve that saved its best iterate, marked not optimal
            _mark_kind(stage.path, kind)
        else:
            stage.abort()
    if stage.replaced == kind and rc in (0, 1):
        print(f"jumpctl: replaced the previous {kind} result in {args.final_out}", file=sys.stderr)
    return rc


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``jumpctl`` command line; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a malformed flag (2, message printed)
        return int(exc.code or 0)
    INTERRUPTED.clear()
    previous = signal.signal(signal.SIGINT, _on_sigint)
    try:
        for family in (simulate_cmd, optimal, study, viewing, human, validate, lab):
            if args.command in family.COMMANDS:
                return _run(args, family)
        raise ParameterError("command", args.command, "unknown")  # pragma: no cover
    except KeyboardInterrupt:
        hint = " (run the same command again to resume)" if args.command == "sweep" else ""
        print(f"\njumpctl: interrupted{hint}; nothing was written", file=sys.stderr)
        return 130
    except (SystemError, RuntimeError):
        if INTERRUPTED.is_set():  # CasADi turns a Ctrl-C inside its C++ into these
            print("\njumpctl: interrupted; nothing was written", file=sys.stderr)
            return 130
        raise
    except SimulationError as exc:
        print(f"jumpctl: error: simulation failed: {exc}", file=sys.stderr)
        return 2
    except JumpctlError as exc:
        print(f"jumpctl: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a full disk or a permission problem while writing
        where = exc.filename or getattr(args, "final_out", None) or ""
        print(f"jumpctl: error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGINT, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
