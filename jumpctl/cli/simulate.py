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
)
from jumpctl.control import JumpControllerParams
from jumpctl.exceptions import ParameterError
from jumpctl.io.results import write_result
from jumpctl.model.actuators import default_actuators
from jumpctl.model.link import Activation, LinkParams
from jumpctl.model.posture import SquatSpec
from jumpctl.sim.robot import SimulationConfig, simulate

__all__ = ["COMMANDS", "add_parsers", "run", "actuators_from_args"]

COMMANDS = ("simulate",)


def add_parsers(sub) -> None:
    """Register ``simulate`` on the ``jumpctl`` sub-parser set."""
    s = sub.add_parser("simulate", help="simulate a squat jump of the biarticular robot")
    s.add_argument(
        "--no-link", action="store_true", help="conventional robot (no biarticular link)"
    )
    s.add_argument(
        "--stiffness",
        type=finite,
        default=LinkParams().stiffness_N_per_m,
        metavar="N_PER_M",
        help="link stiffness [N/m] (default %(default)s)",
    )
    s.add_argument(
        "--damping",
        type=finite,
        default=LinkParams().damping_N_s_per_m,
        metavar="N_S_PER_M",
        help="link damping [N s/m] (default %(default)s)",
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
        help="activate the link when the knee extends through this flexion [deg] (default 40)",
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
    add_out_flag(s, "runs/simulate")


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


def run(a: argparse.Namespace) -> int:
    """Run ``simulate``."""
    if a.stiffness <= 0:
        raise ParameterError("--stiffness", a.stiffness, "must be > 0 [N/m]")
    cfg = _config_from_args(a)
    result = simulate(cfg)
    out = write_result(a.out, result.summary, result.arrays)
    print(f"{_one_line(result.summary)} -> {out}")
    return 0
