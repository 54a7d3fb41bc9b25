"""``jumpctl simulate``: the chapter's squat-jump controller on the robot (§3)."""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path

from jumpctl.cli.common import (
    add_actuator_flags,
    add_friction_flag,
    add_out_flag,
    finite,
    flags_named,
)
from jumpctl.control import JumpControllerParams
from jumpctl.exceptions import ParameterError, SimulationError
from jumpctl.io.results import write_result
from jumpctl.model.actuators import default_actuators
from jumpctl.model.link import Activation, LinkParams
from jumpctl.model.posture import SquatSpec
from jumpctl.sim.robot import SimulationConfig, simulate

__all__ = ["COMMANDS", "add_parsers", "run", "actuators_from_args"]

COMMANDS = ("simulate",)

_LINK = LinkParams()
#: the shortest push-off the controller's profile is defined for: 20 control periods [s]
_MIN_PUSH_S = 0.02


def add_parsers(sub) -> None:
    """Register ``simulate`` on the ``jumpctl`` sub-parser set."""
    s = sub.add_parser("simulate", help="simulate a squat jump of the biarticular robot")
    s.add_argument(
        "--no-link", action="store_true", help="conventional robot (no biarticular link)"
    )
    s.add_argument(
        "--stiffness",
        type=finite,
        metavar="N_PER_M",
        help=f"link stiffness [N/m] (default {_LINK.stiffness_N_per_m:g})",
    )
    s.add_argument(
        "--damping",
        type=finite,
        metavar="N_S_PER_M",
        help=f"link damping [N s/m] (default {_LINK.damping_N_s_per_m:g})",
    )
    act = s.add_mutually_exclusive_group()
    act.add_argument(
        "--activation-time",
        type=finite,
        metavar="S",
        help="activate the link at this time after the start [s]",
    )
    act.add_argument(
        "--activation-knee-deg",
        type=finite,
        metavar="DEG",
        help="activate the link when the knee extends through this flexion [deg] (default "
        f"{math.degrees(Activation().knee_angle_rad):.0f})",
    )
    add_actuator_flags(s)
    s.add_argument(
        "--squat-knee-deg",
        type=finite,
        default=math.degrees(SquatSpec().knee_angle_rad),
        help="knee flexion of the squat start [deg] (default %(default).0f)",
    )
    s.add_argument(
        "--squat-trunk-deg",
        type=finite,
        default=math.degrees(SquatSpec().trunk_pitch_rad),
        help="trunk pitch of the squat start [deg] (default %(default).0f)",
    )
    s.add_argument(
        "--squat-com-from-toe",
        type=finite,
        default=SquatSpec().com_x_from_toe_m,
        metavar="M",
        help="COM position relative to the toe in the squat [m], negative = behind "
        "(default %(default)s)",
    )
    s.add_argument(
        "--push-duration",
        type=finite,
        metavar="S",
        help="duration of the push-off profile [s] (default: the shortest the actuators allow, "
        "found by bisection)",
    )
    add_friction_flag(s)
    s.add_argument("--max-time", type=finite, default=2.0, help="time limit [s] (default 2)")
    s.add_argument("--urdf", type=Path, help="robot URDF (default: the shipped one)")
    add_out_flag(s, "runs/simulate (runs/simulate-no-link with --no-link)")


def _config_from_args(a: argparse.Namespace) -> SimulationConfig:
    acts = actuators_from_args(a)
    if a.activation_time is not None:
        activation = Activation(time_s=a.activation_time, knee_angle_rad=None)
    elif a.activation_knee_deg is not None:
        activation = Activation(knee_angle_rad=math.radians(a.activation_knee_deg))
    else:
        activation = Activation()
    link = None if a.no_link else LinkParams(a.stiffness, a.damping)
    squat = SquatSpec(
        knee_angle_rad=math.radians(a.squat_knee_deg),
        trunk_pitch_rad=math.radians(a.squat_trunk_deg),
        com_x_from_toe_m=a.squat_com_from_toe,
    )
    ctrl = JumpControllerParams(push_duration_s=a.push_duration)
    cfg = SimulationConfig(
        controller=ctrl,
        link=link,
        activation=activation,
        actuators=acts,
        squat=squat,
        friction_coefficient=a.friction,
        max_time_s=a.max_time,
        urdf_path=str(a.urdf) if a.urdf else None,
    )
    return replace(cfg)


def _one_line(s: dict) -> str:
    if not s["took_off"]:
        return "no take-off within the time limit"
    link = (
        f"link k={s['stiffness_N_per_m']:.0f} N/m at t={s['activation_time_s']:.3f} s"
        if s["link_enabled"]
        else "no link"
    )
    tq = "/".join(f"{v:.1f}" for v in s["max_abs_torque_Nm"].values())
    return (
        f"jump height {s['jump_height_m']:.4f} m (flight {s['flight_height_m']:.4f} m), "
        f"push-off {s['push_duration_s']:.3f} s, take-off at {s['takeoff_time_s']:.3f} s, "
        f"{link}, max |tau| ankle/knee/hip {tq} N m"
    )


def actuators_from_args(a: argparse.Namespace):
    """The actuator set the flags describe (``--torque-limit``, ``--supply-voltage``, ankle)."""
    return default_actuators(
        torque_limit_Nm=a.torque_limit,
        supply_voltage_V=a.supply_voltage,
        ankle_torque_limit_Nm=None if a.no_ankle_motor else a.ankle_torque_limit,
        ankle_motor=not a.no_ankle_motor,
    )


def prepare(a: argparse.Namespace) -> None:
    """Check the flags against each other and fill in the defaults that depend on them.

    Raises:
        ParameterError: a value that cannot mean what was written, named by its flag.
    """
    link_flags = {
        "--stiffness": a.stiffness,
        "--damping": a.damping,
        "--activation-time": a.activation_time,
        "--activation-knee-deg": a.activation_knee_deg,
    }
    given = [f for f, v in link_flags.items() if v is not None]
    if a.no_link and given:
        raise ParameterError("--no-link", True, f"cannot be combined with {', '.join(given)}")
    if a.out == Path("runs/simulate (runs/simulate-no-link with --no-link)"):
        a.out = Path("runs/simulate-no-link" if a.no_link else "runs/simulate")
    a.stiffness = _LINK.stiffness_N_per_m if a.stiffness is None else a.stiffness
    a.damping = _LINK.damping_N_s_per_m if a.damping is None else a.damping
    if a.stiffness <= 0:
        raise ParameterError("--stiffness", a.stiffness, "must be > 0 [N/m]")
    if a.damping < 0:
        raise ParameterError("--damping", a.damping, "must be >= 0 [N s/m]")
    if a.max_time <= 0:
        raise ParameterError("--max-time", a.max_time, "must be > 0 [s]")
    if a.activation_time is not None and not 0 <= a.activation_time < a.max_time:
        raise ParameterError("--activation-time", a.activation_time, "must be in [0, --max-time)")
    if a.activation_knee_deg is not None and not 0 < a.activation_knee_deg < a.squat_knee_deg:
        raise ParameterError(
            "--activation-knee-deg",
            a.activation_knee_deg,
            f"must be between 0 and the squat's knee flexion ({a.squat_knee_deg:g} deg): the "
            "link engages when the extending knee passes it",
        )
    if a.push_duration is not None and not _MIN_PUSH_S <= a.push_duration <= a.max_time:
        raise ParameterError(
            "--push-duration", a.push_duration, f"must be in [{_MIN_PUSH_S}, --max-time] [s]"
        )


#: library field → the flag that sets it
FIELDS = {
    "stiffness_N_per_m": "--stiffness",
    "damping_N_s_per_m": "--damping",
    "torque_limit_Nm": "--torque-limit",
    "ankle_torque_limit_Nm": "--ankle-torque-limit",
    "supply_voltage_V": "--supply-voltage",
    "knee_angle_rad": "--squat-knee-deg",
    "trunk_pitch_rad": "--squat-trunk-deg",
    "com_x_from_toe_m": "--squat-com-from-toe",
    "push_duration_s": "--push-duration",
    "activation_time_s": "--activation-time",
    "activation_knee_angle_rad": "--activation-knee-deg",
    "friction_coefficient": "--friction",
    "max_time_s": "--max-time",
}


def run(a: argparse.Namespace) -> int:
    """Run ``simulate``."""
    with flags_named(a, FIELDS):
        cfg = _config_from_args(a)
        return _simulate(a, cfg)


def _simulate(a: argparse.Namespace, cfg: SimulationConfig) -> int:
    try:
        result = simulate(cfg)
    except SimulationError as exc:
        if cfg.link is not None and "not finite" in str(exc):
            raise ParameterError(
                "--stiffness",
                a.stiffness,
                f"the simulation diverged ({exc}): a link this stiff vibrates faster than the "
                f"integrator's {1e3 / (cfg.control_rate_Hz * cfg.substeps):.2f} ms step resolves",
            ) from exc
        raise
    write_result(a.out, result.summary, result.arrays)
    print(f"{_one_line(result.summary)} -> {a.final_out}")
    return 0
