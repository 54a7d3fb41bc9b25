"""Flag definitions shared by the commands: one definition per flag, one place to fix it."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from jumpctl.exceptions import ParameterError
from jumpctl.model.human import HumanLink, HumanSubject

__all__ = [
    "finite",
    "add_actuator_flags",
    "add_friction_flag",
    "add_out_flag",
    "add_subject_flags",
    "add_human_link_flags",
    "add_executor_flags",
    "executor_from_flag",
    "positive",
]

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
    """``--out DIR``: required when ``default`` is None."""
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


def add_subject_flags(p: argparse.ArgumentParser, mass: bool = True) -> None:
    """``--height-m``, ``--mass-kg`` (``mass``) and ``--sex`` of a human subject."""
    p.add_argument(
        "--height-m",
        type=finite,
        default=_SUBJECT.height_m,
        metavar="H",
        help="stature [m] (default %(default)s)",
    )
    if mass:
        p.add_argument(
            "--mass-kg",
            type=finite,
            default=_SUBJECT.mass_kg,
            metavar="M",
            help="body mass [kg] (default %(default)s)",
        )
    p.add_argument(
        "--sex",
        default=_SUBJECT.sex,
        choices=["male", "female"],
        help="de Leva's table (default %(default)s)",
    )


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
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all)")
    p.add_argument(
        "--executor",
        metavar="MODULE:FACTORY",
        help="run the cases on the concurrent.futures executor that FACTORY() returns (e.g. a "
        "Dask or Ray executor for a cluster)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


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
    ex = factory()
    if not hasattr(ex, "submit"):
        raise ParameterError("--executor", spec, "did not return an executor (no submit())")
    try:
        yield ex
    finally:
        if hasattr(ex, "shutdown"):
            ex.shutdown()
