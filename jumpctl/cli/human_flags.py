"""Flags shared by the human-jump commands (``simulate-human``, ``analyze``, ``sweep``).

Each ``add_*`` function registers one option family on a parser, and :func:`check_muscle_flags`
checks those that depend on each other, so each command declares and checks them alike.
"""

from __future__ import annotations

import argparse
import math

from jumpctl.exceptions import ParameterError
from jumpctl.model.link import LINK_LAWS
from jumpctl.model.muscle import MUSCLE_PARAMETER_SETS

__all__ = [
    "add_toe_pivot_flag",
    "add_engagement_flag",
    "add_decay_flag",
    "add_link_law_flag",
    "add_gastrocnemius_flag",
    "add_soleus_flag",
    "check_muscle_flags",
]


def add_toe_pivot_flag(p: argparse.ArgumentParser) -> None:
    """``--toe-pivot``."""
    p.add_argument(
        "--toe-pivot",
        choices=("mtp", "toe_tip"),
        default="mtp",
        help="the foot's virtual joint with the ground: mtp (default; the first "
        "metatarsophalangeal joint) or toe_tip (the chapter's 'tip of the foot')",
    )


def add_engagement_flag(p: argparse.ArgumentParser) -> None:
    """``--link-engagement``."""
    p.add_argument(
        "--link-engagement",
        choices=("handover", "slack"),
        default="handover",
        help="how the link engages at activation: handover (default; the link takes over the "
        "ankle moment, pre-stretched) or slack (the chapter's eq. 1: rest length = |BC| then)",
    )


def add_decay_flag(p: argparse.ArgumentParser) -> None:
    """``--ankle-moment-decay``."""
    p.add_argument(
        "--ankle-moment-decay",
        type=float,
        default=None,
        metavar="S",
        help="with --link-engagement slack: the ankle moment applied at activation decays with "
        "this time constant [s] instead of stopping at once (a muscle's deactivation, e.g. "
        "0.05; departs from requirement 4; isometric gastrocnemius, no --soleus)",
    )


def add_link_law_flag(p: argparse.ArgumentParser) -> None:
    """``--link-law``."""
    p.add_argument(
        "--link-law",
        choices=LINK_LAWS,
        default="cable",
        help="the link's force law: cable (default; tension-only along BC) or chapter (eqs. "
        "1-3 as written: a force vector from the vector BC0, the joint torques as norms; not "
        "a force's action, its work is not an elastic energy's; isometric gastrocnemius only)",
    )


def add_gastrocnemius_flag(p: argparse.ArgumentParser) -> None:
    """``--gastrocnemius``, ``--soleus-fibre``, ``--muscle-parameters``."""
    p.add_argument(
        "--gastrocnemius",
        choices=("isometric", "hill"),
        default="isometric",
        help="the gastrocnemius after activation: isometric (default; the chapter's eq. 1, a "
        "spring k_GA locked at activation in series with k_AT) or hill (a Hill fibre of Geyer "
        "& Herr 2010 in series with k_AT, activated at the activation instant; departs from "
        "the chapter, k_GA and damping unused)",
    )
    p.add_argument(
        "--soleus-fibre",
        action="store_true",
        help="with --gastrocnemius hill: add the soleus as a second Hill fibre (Geyer & Herr "
        "2010) on the Achilles tendon, sharing k_AT by F_max / slack length (not with --soleus)",
    )
    p.add_argument(
        "--muscle-parameters",
        choices=tuple(MUSCLE_PARAMETER_SETS),
        default="geyer-herr-2010",
        help="with --gastrocnemius hill: the fibres' parameters, geyer-herr-2010 (default) or "
        "rajagopal-2016 (MRI-based forces, about 3x the gastrocnemius and 1.5x the soleus)",
    )


def add_soleus_flag(p: argparse.ArgumentParser, tasks: bool = False) -> None:
    """``--soleus`` (with ``tasks``: ``--soleus [cog|ankle]``)."""
    help_ = (
        "add a soleus at the ankle after activation (Hill torque generator, Geyer & Herr "
        "2010; departs from the chapter's requirement 4, which leaves the ankle passive)"
    )
    if not tasks:
        p.add_argument("--soleus", action="store_const", const="cog", default=None, help=help_)
        return
    p.add_argument(
        "--soleus",
        nargs="?",
        const="cog",
        default=None,
        choices=("cog", "ankle"),
        help=help_ + "; its task: cog (default: the COG over the toe, eq. 5) or ankle (the "
        "measured ankle marker's height)",
    )


def check_muscle_flags(a: argparse.Namespace) -> None:
    """Check ``--muscle-parameters`` and ``--ankle-moment-decay`` against the other flags.

    Raises:
        ParameterError: a combination that cannot mean what was written, named by its flag.
    """
    if a.muscle_parameters != "geyer-herr-2010" and a.gastrocnemius != "hill":
        raise ParameterError(
            "--muscle-parameters", a.muscle_parameters, "needs --gastrocnemius hill"
        )
    tau_d = a.ankle_moment_decay
    if tau_d is None:
        return
    if not (math.isfinite(tau_d) and tau_d > 0):
        raise ParameterError("--ankle-moment-decay", tau_d, "must be a time > 0 s")
    if a.link_engagement != "slack":
        raise ParameterError("--ankle-moment-decay", tau_d, "needs --link-engagement slack")
    for flag, on in (
        ("--gastrocnemius hill", a.gastrocnemius == "hill"),
        ("--soleus", a.soleus is not None),
        ("--no-link", getattr(a, "no_link", False)),
    ):
        if on:
            raise ParameterError("--ankle-moment-decay", tau_d, f"cannot be combined with {flag}")
