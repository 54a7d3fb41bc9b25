"""``jumpctl solve`` and ``jumpctl land``: the optimal jump and the optimal landing."""

from __future__ import annotations

from pathlib import Path

from jumpctl.cli.common import (
    add_actuator_flags,
    add_friction_flag,
    add_out_flag,
    add_subject_flags,
    finite,
)

__all__ = ["COMMANDS", "add_parsers"]

COMMANDS = ("solve", "land")


def add_parsers(sub) -> None:
    """Register ``solve`` and ``land`` on the ``jumpctl`` sub-parser set."""
    o = sub.add_parser(
        "solve", help="optimal jump: co-optimise trajectories, activation, stiffness"
    )
    o.add_argument("--no-link", action="store_true", help="conventional robot (no link)")
    o.add_argument(
        "--stiffness", type=finite, metavar="N_PER_M", help="fix the link stiffness [N/m]"
    )
    o.add_argument(
        "--stiffness-min",
        type=finite,
        help="lower stiffness bound [N/m] (default 500; human 5e4)",
    )
    o.add_argument(
        "--stiffness-max",
        type=finite,
        help="upper stiffness bound [N/m] (default 60000; human 5e6)",
    )
    o.add_argument(
        "--activation-time", type=finite, metavar="S", help="fix the activation instant [s]"
    )
    o.add_argument("--nodes", type=int, default=15, help="intervals per phase (default 15)")
    o.add_argument(
        "--transcription",
        choices=("collocation", "shooting"),
        default="collocation",
        help="Hermite-Simpson collocation on inverse dynamics (default) or multiple shooting "
        "with RK4 on forward dynamics",
    )
    add_actuator_flags(o)
    add_friction_flag(o)
    o.add_argument(
        "--layouts",
        default=None,
        help="comma-separated phase layouts to try (no_link, flat, toe); default: all "
        "that the link options allow",
    )
    o.add_argument(
        "--workers", type=int, default=None, help="worker processes (default: all cores)"
    )
    o.add_argument("--max-iter", type=int, default=1000, help="IPOPT iteration limit per start")
    o.add_argument(
        "--free-squat",
        nargs=2,
        type=finite,
        metavar=("KNEE_MIN_DEG", "KNEE_MAX_DEG"),
        help="optimise the squat posture too, with the knee flexion in this range [deg] (at "
        "rest, COM over the foot, gravity torques within the stall torques)",
    )
    o.add_argument(
        "--compile",
        action="store_true",
        help="compile the NLPs to C (first run of a problem: minutes; later runs load the "
        "cache and solve several times faster)",
    )
    o.add_argument(
        "--model",
        default="robot",
        choices=["robot", "human"],
        help="robot (default) or human (the subject-scaled model of §2 with joint torque "
        "generators from Anderson et al. 2007)",
    )
    add_subject_flags(o.add_argument_group("human subject (with --model human)"))
    o.add_argument("--damping", type=finite, metavar="N_S_PER_M", help="link damping [N s/m]")
    add_out_flag(o, "runs/solve")

    la = sub.add_parser(
        "land",
        help="optimal landing of a jump (touchdown impact, toe pivot, heel strike, rest)",
    )
    la.add_argument(
        "--from",
        dest="source",
        type=Path,
        default=None,
        help="result directory of a jump (simulate or solve); default: simulate the chapter's "
        "controller first",
    )
    la.add_argument(
        "--lead-time",
        type=finite,
        default=0.1,
        metavar="S",
        help="the optimiser takes over this long before the jump's touchdown [s] (default 0.1)",
    )
    la.add_argument(
        "--objective",
        choices=("peak_force", "effort"),
        default="peak_force",
        help="minimise the peak ground force (impacts as impulse / impact time) or the torque "
        "effort",
    )
    la.add_argument(
        "--impact-duration",
        type=finite,
        default=0.01,
        metavar="S",
        help="an impact counts as its impulse spread over this time [s] (default 0.01)",
    )
    add_actuator_flags(la, ankle=False)
    add_friction_flag(la)
    la.add_argument("--max-iter", type=int, default=1000, help="IPOPT iteration limit")
    add_out_flag(la, "runs/land", "result (the whole jump cycle)")
