"""The ``summary.json`` of a simulated jump, computed from the run's log and events."""

from __future__ import annotations

import math

import numpy as np

from jumpctl.control.base import Mode
from jumpctl.exceptions import ParameterError
from jumpctl.model.leg import Contact

__all__ = ["summarize"]


def summarize(leg, cfg, log, ev, diag, strict_activation: bool = True) -> dict:
    """Summary of one run (see the README for the keys).

    Raises:
        ParameterError: the link was to engage but never did before take-off (only if
            ``strict_activation``).
    """
    friction_ratio_max = diag["friction_ratio_max"]
    cop_violation = diag["cop_violation_m"]
    t = np.asarray(log["t"])
    v = np.asarray(log["v"])
    tau = np.asarray(log["tau"])
    phase = np.asarray(log["phase"])
    com = np.asarray(log["com_position"])
    sat = np.asarray(log["saturated"])
    mode = np.asarray(log["mode"])
    g = leg.gravity_mps2
    names = ("ankle", "knee", "hip")
    power = tau * v[:, 3:]
    dts = np.diff(t, append=t[-1])
    positive_work = {
        n: float(np.sum(np.clip(power[:, i], 0, None) * dts)) for i, n in enumerate(names)
    }
    lq = np.asarray(log["link_generalized_force_Nm"])
    link_power = lq * v[:, 3:]
    to = ev["takeoff"]
    if to is not None:
        z_to, vz_to = float(to["com"][1]), float(to["vcom"][1])
        flight_height = vz_to**2 / (2 * g) if vz_to > 0 else 0.0
        apex = z_to + flight_height
        flight = phase == Contact.FLIGHT
        apex_sampled = float(com[flight, 1].max()) if flight.any() else z_to
    else:
        z_to = vz_to = flight_height = apex = apex_sampled = None
    push = (mode == Mode.PUSH) & (phase != Contact.FLIGHT)
    stance = (phase == Contact.FLAT_FOOT) | (phase == Contact.TOE_PIVOT)
    link_never_engaged = cfg.link is not None and ev["activation_time_s"] is None
    if link_never_engaged and strict_activation:
        act = cfg.activation
        field_name, value = (
            ("activation_time_s", act.time_s)
            if act.time_s is not None
            else ("activation_knee_angle_rad", act.knee_angle_rad)
        )
        when = f"take-off at {to['t']:.4f} s" if to is not None else "the end of the run"
        raise ParameterError(field_name, value, f"the link would engage after {when}")
    s = {
        "model": "biarticular_leg",
        "urdf": str(leg.urdf_path.name),
        "link_enabled": cfg.link is not None,
        "link_engaged_before_takeoff": not link_never_engaged if cfg.link is not None else None,
        "stiffness_N_per_m": cfg.link.stiffness_N_per_m if cfg.link else None,
        "damping_N_s_per_m": cfg.link.damping_N_s_per_m if cfg.link else None,
        "activation_time_s": ev["activation_time_s"],
        "activation_knee_angle_deg": (
            math.degrees(ev["activation_knee_angle_rad"])
            if ev["activation_knee_angle_rad"] is not None
            else None
        ),
        "heel_off_time_s": ev["heel_off_time_s"],
        "takeoff_time_s": to["t"] if to else None,
        "took_off": to is not None,
        "jump_height_m": (apex - leg.standing_com_height_m) if to else None,
        "flight_height_m": flight_height,
        "com_rise_from_start_m": (apex - float(com[0, 1])) if to else None,
        "com_apex_m": apex,
        "com_apex_sampled_m": apex_sampled,
        "standing_com_height_m": leg.standing_com_height_m,
        "initial_com_height_m": float(com[0, 1]),
        "takeoff_com_height_m": z_to,
        "takeoff_com_velocity_mps": ([float(x) for x in to["vcom"]] if to else None),
        "max_abs_torque_Nm": {n: float(np.abs(tau[:, i]).max()) for i, n in enumerate(names)},
        "positive_work_J": positive_work,
        "positive_work_total_J": float(sum(positive_work.values())),
        "link_work_J": {n: float(np.sum(link_power[:, i] * dts)) for i, n in enumerate(names)},
        "max_link_force_N": float(np.max(log["link_force_N"])) if log["link_force_N"] else 0.0,
        "saturation_fraction_push_off": {
            n: float(sat[push, i].mean()) if push.any() else 0.0 for i, n in enumerate(names)
        },
        "push_duration_s": cfg.controller.push_duration_s,
        "max_torque_shortfall_push_off_Nm": diag["max_torque_excess_Nm"],
        "max_com_tracking_error_push_off_m": diag["max_com_tracking_error_m"],
        "max_friction_ratio": float(friction_ratio_max),  # |Fx|/Fz while Fz > 5 % of weight
        "friction_coefficient": cfg.friction_coefficient,
        "friction_cone_violated": bool(friction_ratio_max > cfg.friction_coefficient),
        "max_cop_outside_support_m": float(max(cop_violation, 0.0)),
        "heel_strikes": ev["heel_strikes"],
        "stance_time_s": float(t[stance][-1] - t[0]) if stance.any() else 0.0,
        "landing_time_s": ev["landing"]["t"] if ev["landing"] else None,
        "landing_point": ev["landing"]["point"] if ev["landing"] else None,
        "mass_kg": leg.mass_kg,
        "gravity_mps2": g,
        "control_rate_Hz": cfg.control_rate_Hz,
        "integrator": f"RK4, {cfg.substeps} substeps per control period",
        "actuators": {
            n: (
                None
                if a is None
                else {
                    "motor": a.motor.name,
                    "gear_ratio": a.gear_ratio,
                    "gear_efficiency": a.gear_efficiency,
                    "supply_voltage_V": a.voltage_V,
                    "current_limit_A": a.current_limit_A,
                    "stall_torque_Nm": a.stall_torque_Nm,
                    "no_load_speed_rad_per_s": a.no_load_speed_rad_per_s,
                    "reflected_inertia_kg_m2": a.reflected_inertia_kg_m2,
                }
            )
            for n, a in cfg.actuators.joints.items()
        },
        "squat": {
            "knee_angle_rad": cfg.squat.knee_angle_rad,
            "trunk_pitch_rad": cfg.squat.trunk_pitch_rad,
            "com_x_from_toe_m": cfg.squat.com_x_from_toe_m,
        },
    }
    return s
