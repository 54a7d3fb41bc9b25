"""Flag definitions shared by the commands: one definition per flag, one place to fix it."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import math
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from jumpctl.exceptions import ParameterError
from jumpctl.model.human import HumanLink, HumanSubject

__all__ = [
    "finite",
    "INTERRUPTED",
    "stop_if_interrupted",
    "add_actuator_flags",
    "add_friction_flag",
    "add_out_flag",
    "add_subject_flags",
    "fill_subject_defaults",
    "add_human_link_flags",
    "add_executor_flags",
    "executor_from_flag",
    "positive",
    "positive_int",
    "flags_named",
    "nonnegative_int",
]

#: set by the dispatcher's SIGINT handler: a solver that swallowed Ctrl-C (CasADi turns it into
#: a failed solve) is recognised by it, and the command stops instead of reporting a failure
INTERRUPTED = threading.Event()


def stop_if_interrupted() -> None:
    """Raise ``KeyboardInterrupt`` if Ctrl-C was pressed while a library call ran."""
    if INTERRUPTED.is_set():
        raise KeyboardInterrupt


_SUBJECT = HumanSubject()
_LINK = HumanLink()


def finite(text: str) -> float:
    """Parse a finite float (an argparse type)."""
    try:
        x = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from exc
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return x


@contextlib.contextmanager
def flags_named(args: argparse.Namespace, fields: dict[str, str]) -> Iterator[None]:
    """Re-raise a :class:`ParameterError` about a library field as one about the user's flag.

    Args:
        args: The parsed flags (for the value the user typed).
        fields: Library field name (e.g. ``knee_angle_rad``) → flag (``--squat-knee-deg``).
    """
    try:
        yield
    except ParameterError as exc:
        flag = fields.get(exc.field)
        if flag is None:
            raise
        value = getattr(args, flag.lstrip("-").replace("-", "_"), exc.value)
        raise ParameterError(flag, value, exc.reason) from exc


def positive_int(text: str) -> int:
    """Parse an integer >= 1 (an argparse type)."""
    try:
        n = int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from exc
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1: {text!r}")
    return n


def nonnegative_int(text: str) -> int:
    """Parse an integer >= 0 (an argparse type)."""
    try:
        n = int(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from exc
    if n < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0: {text!r}")
    return n


def positive(flag: str, value: float) -> None:
    """Raise a :class:`ParameterError` naming ``flag`` unless ``value`` > 0."""
    if not value > 0:
        raise ParameterError(flag, value, "must be > 0")


def add_actuator_flags(p: argparse.ArgumentParser, ankle: bool = True) -> None:
    """``--torque-limit``, ``--supply-voltage`` and (``ankle``) the weaker or missing ankle."""
    p.add_argument(
        "--torque-limit",
        type=finite,
        metavar="NM",
        help="cap every joint torque by an amplifier current limit [N m]",
    )
    if ankle:
        g = p.add_mutually_exclusive_group()
        g.add_argument(
            "--ankle-torque-limit",
            type=finite,
            metavar="NM",
            help="cap the ankle torque only [N m] (a weaker ankle motor)",
        )
        g.add_argument("--no-ankle-motor", action="store_true", help="no ankle motor at all")
    p.add_argument("--supply-voltage", type=finite, metavar="V", help="motor supply voltage [V]")


def add_friction_flag(p: argparse.ArgumentParser) -> None:
    """``--friction`` (μ at the toe)."""
    p.add_argument(
        "--friction",
        type=finite,
        default=0.8,
        metavar="MU",
        help="friction coefficient (default %(default)s)",
    )


def add_out_flag(p: argparse.ArgumentParser, default: str | None, what: str = "result") -> None:
    """``--out DIR`` (required when ``default`` is None) and ``--force``."""
    if default is None:
        p.add_argument("--out", type=Path, required=True, metavar="DIR", help=f"{what} directory")
    else:
        p.add_argument(
            "--out",
            type=Path,
            default=Path(default),
            metavar="DIR",
            help=f"{what} directory (default %(default)s)",
        )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace DIR even if it holds another kind of result (or files of your own)",
    )


def add_subject_flags(p: argparse.ArgumentParser, mass: bool = True, fill: bool = True) -> None:
    """``--height-m``, ``--mass-kg`` (``mass``) and ``--sex`` of a human subject.

    With ``fill=False`` the flags default to None (the command can tell a value the user gave
    from the default, and fills the default itself: :func:`fill_subject_defaults`).
    """
    p.add_argument(
        "--height-m",
        type=finite,
        default=_SUBJECT.height_m if fill else None,
        metavar="H",
        help=f"stature [m] (default {_SUBJECT.height_m})",
    )
    if mass:
        p.add_argument(
            "--mass-kg",
            type=finite,
            default=_SUBJECT.mass_kg if fill else None,
            metavar="M",
            help=f"body mass [kg] (default {_SUBJECT.mass_kg})",
        )
    p.add_argument(
        "--sex",
        default=_SUBJECT.sex if fill else None,
        choices=["male", "female"],
        help=f"de Leva's table (default {_SUBJECT.sex})",
    )


def fill_subject_defaults(a: argparse.Namespace) -> list[str]:
    """Fill the subject flags left at None; returns the flags the user gave."""
    given = []
    for flag, attr, default in (
        ("--height-m", "height_m", _SUBJECT.height_m),
        ("--mass-kg", "mass_kg", _SUBJECT.mass_kg),
        ("--sex", "sex", _SUBJECT.sex),
    ):
        if getattr(a, attr, default) is None:
            setattr(a, attr, default)
        elif hasattr(a, attr):
            given.append(flag)
    return given


def add_human_link_flags(p: argparse.ArgumentParser, k_at: bool = True) -> None:
    """``--k-at`` (``k_at``), ``--k-ga`` and ``--damping`` of the gastrocnemius–Achilles link."""
    if k_at:
        p.add_argument(
            "--k-at",
            type=finite,
            default=_LINK.k_at_N_per_m,
            metavar="N_PER_M",
            help="Achilles tendon stiffness, both legs [N/m] (default %(default).0f)",
        )
    p.add_argument(
        "--k-ga",
        type=finite,
        default=_LINK.k_ga_N_per_m,
        metavar="N_PER_M",
        help="gastrocnemius stiffness, both legs [N/m] (default %(default).0f)",
    )
    p.add_argument(
        "--damping",
        type=finite,
        default=_LINK.damping_N_s_per_m,
        metavar="N_S_PER_M",
        help="gastrocnemius damping, both legs [N s/m] (default %(default).0f)",
    )


def add_executor_flags(p: argparse.ArgumentParser) -> None:
    """``--workers``, ``--executor`` and ``--no-progress`` of the commands that run cases."""
    p.add_argument(
        "--workers", type=positive_int, default=None, help="worker processes (default: all cores)"
    )
    p.add_argument(
        "--executor",
        metavar="MODULE:FACTORY",
        help="run the cases on the concurrent.futures executor that FACTORY() returns (e.g. a "
        "Dask or Ray executor for a cluster)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _probe() -> int:
    return 42


def _check_executor(spec: str, ex: Any) -> None:
    """Submit one trivial task; refuse an executor that cannot run it."""
    if not callable(getattr(ex, "submit", None)):
        raise ParameterError("--executor", spec, "did not return an executor (no submit())")
    try:
        fut = ex.submit(_probe)
        ok = callable(getattr(fut, "result", None)) and fut.result(timeout=120) == 42
    except Exception as exc:
        raise ParameterError("--executor", spec, f"cannot run a task: {exc!r}") from exc
    if not ok:
        raise ParameterError(
            "--executor", spec, "submit() did not return a future with the task's result"
        )


@contextlib.contextmanager
def executor_from_flag(spec: str | None) -> Iterator[Any]:
    """The executor named by ``--executor MODULE:FACTORY`` (None: the default pool).

    A context manager: the executor is shut down when the command ends, however it ends.
    """
    if spec is None:
        yield None
        return
    mod, _, fn = spec.partition(":")
    if not mod or not fn:
        raise ParameterError("--executor", spec, "must be MODULE:FACTORY")
    try:
        factory = getattr(importlib.import_module(mod), fn)
    except (ImportError, AttributeError) as exc:
        raise ParameterError("--executor", spec, f"cannot be imported ({exc})") from exc
    try:
        ex = factory()
    except Exception as exc:  # a user's factory: any failure is theirs to fix
        raise ParameterError("--executor", spec, f"FACTORY() failed: {exc!r}") from exc
    _check_executor(spec, ex)
    try:
        yield ex
    finally:
        if hasattr(ex, "shutdown"):
            ex.shutdown()
