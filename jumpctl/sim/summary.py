"""Metrics of a simulated run over its logged arrays, and the robot's ``summary.json``.

The metrics are plain functions over arrays (one row per logged tick), shared by the robot's
push-off (:func:`summarize`), the human jump (:mod:`jumpctl.sim.human`) and the landing
(:mod:`jumpctl.sim.landing`). Units: time ``t`` [s], joint speeds [rad/s], torques [N·m],
forces [N], positions [m]; power [W], work [J].

Work is integrated as Σ p_k Δt_k with Δt_k = t_{k+1} − t_k and Δt = 0 for the last row (a
left-point rule over the logged ticks).
"""

from __future__ import annotations

import math

import numpy as np

from jumpctl.control.base import Mode
from jumpctl.exceptions import ParameterError
from jumpctl.model.leg import Contact

__all__ = [
    "JOINTS",
    "time_steps_s",
    "joint_power_W",
    "positive_work_J",
    "negative_work_J",
    "net_work_J",
    "max_abs_torque_Nm",
    "ballistic_flight",
    "stance_mask",
    "max_friction_ratio",
    "max_cop_outside_support_m",
    "max_push_off_deviation",
    "actuator_record",
    "summarize",
]

#: Joint names in model order.
JOINTS = ("ankle", "knee", "hip")


def time_steps_s(t: np.ndarray) -> np.ndarray:
    """Δt_k = t_{k+1} − t_k [s], 0 for the last row."""
    return np.diff(t, append=t[-1])


def joint_power_W(tau_Nm: np.ndarray, joint_speed_rad_per_s: np.ndarray) -> np.ndarray:
    """Mechanical power τ·ω per row and joint [W]."""
    return tau_Nm * joint_speed_rad_per_s


def positive_work_J(power_W: np.ndarray, t: np.ndarray) -> dict[str, float]:
    """Σ max(p, 0) Δt per joint [J] (power from :func:`joint_power_W`, ``t`` [s])."""
    dts = time_steps_s(t)
    return {n: float(np.sum(np.clip(power_W[:, i], 0, None) * dts)) for i, n in enumerate(JOINTS)}


def negative_work_J(power_W: np.ndarray, t: np.ndarray) -> dict[str, float]:
    """Σ min(p, 0) Δt per joint [J] (≤ 0)."""
    dts = time_steps_s(t)
    return {n: float(np.sum(np.clip(power_W[:, i], None, 0.0) * dts)) for i, n in enumerate(JOINTS)}


def net_work_J(power_W: np.ndarray, t: np.ndarray) -> dict[str, float]:
    """Σ p Δt per joint [J] (e.g. the link's generalised force times the joint speeds)."""
    dts = time_steps_s(t)
    return {n: float(np.sum(power_W[:, i] * dts)) for i, n in enumerate(JOINTS)}


def max_abs_torque_Nm(tau_Nm: np.ndarray, rows: np.ndarray | None = None) -> dict[str, float]:
    """Peak |τ| per joint [N·m] over all rows, or over the boolean ``rows`` (0 if none)."""
    if rows is None:
        return {n: float(np.abs(tau_Nm[:, i]).max()) for i, n in enumerate(JOINTS)}
    return {
        n: float(np.abs(tau_Nm[rows, i]).max()) if rows.any() else 0.0 for i, n in enumerate(JOINTS)
    }


def ballistic_flight(z_m: float, vz_mps: float, gravity_mps2: float) -> tuple[float, float]:
    """(rise ż²/2g [m], apex z + ż²/2g [m]) of a COM leaving z [m] with ż [m/s] (rise 0: ż ≤ 0)."""
    rise = vz_mps**2 / (2 * gravity_mps2) if vz_mps > 0 else 0.0
    return rise, z_m + rise


def require_engaged(activation, activation_time_s: float | None, takeoff: dict | None) -> None:
    """Refuse a run whose link was to engage but never did (the instant came after take-off).

    Args:
        activation: The run's :class:`~jumpctl.model.link.Activation`.
        activation_time_s: When the link engaged [s] (None: never).
        takeoff: The take-off event (``{"t": ...}``) or None.

    Raises:
        ParameterError: naming the activation field and its value.
    """
    if activation_time_s is not None:
        return
    field_name, value = (
        ("activation_time_s", activation.time_s)
        if activation.time_s is not None
        else ("activation_knee_angle_rad", activation.knee_angle_rad)
    )
    when = f"take-off at {takeoff['t']:.4f} s" if takeoff is not None else "the end of the run"
    raise ParameterError(field_name, value, f"the link would engage after {when}")


def stance_mask(phase: np.ndarray) -> np.ndarray:
    """Rows on the ground before any touchdown (flat foot or toe pivot)."""
    return (phase == Contact.FLAT_FOOT) | (phase == Contact.TOE_PIVOT)


def _max0(x: np.ndarray) -> float:
    """max(0, max x), NaN entries ignored (as a running ``max()`` over floats would)."""
    return float(np.fmax.reduce(np.ravel(x), initial=0.0))


def _loaded(phase: np.ndarray, grf_N: np.ndarray, weight_N: float) -> np.ndarray:
    return stance_mask(phase) & (grf_N[:, 1] > 0.05 * weight_N)


def max_friction_ratio(phase: np.ndarray, grf_N: np.ndarray, weight_N: float) -> float:
    """The largest |Fx|/Fz over the stance rows whose Fz exceeds 5 % of the weight (0 if none).

    Args:
        phase: Contact code per row.
        grf_N: Ground force (Fx, Fz) per row [N].
        weight_N: m g [N].
    """
    rows = _loaded(phase, grf_N, weight_N)
    if not rows.any():
        return 0.0
    return _max0(np.abs(grf_N[rows, 0]) / grf_N[rows, 1])


def max_cop_outside_support_m(
    phase: np.ndarray,
    grf_N: np.ndarray,
    cop_x_m: np.ndarray,
    toe_x_m: np.ndarray,
    heel_x_in_foot_m: float,
    weight_N: float,
) -> float:
    """Largest distance [m] of the centre of pressure outside the flat foot's support [heel, toe].

    Over the flat-foot rows whose Fz exceeds 5 % of the weight; 0 when it never leaves it.

    Args:
        phase: Contact code per row.
        grf_N: Ground force (Fx, Fz) per row [N].
        cop_x_m: Centre of pressure x per row [m].
        toe_x_m: Toe x per row [m].
        heel_x_in_foot_m: Heel x in the foot frame (toe at 0, heel behind: < 0) [m].
        weight_N: m g [N].
    """
    rows = _loaded(phase, grf_N, weight_N) & (phase == Contact.FLAT_FOOT)
    if not rows.any():
        return 0.0
    d = toe_x_m[rows] - cop_x_m[rows]  # distance of the COP behind the toe
    span = -heel_x_in_foot_m
    return max(_max0(d - span), _max0(-d))


def max_push_off_deviation(log: dict) -> tuple[float, float]:
    """(max |τ_cmd − τ| [N·m], max |z_ref − z_COM| [m]) over the push-off rows in stance."""
    mode, phase = np.asarray(log["mode"]), np.asarray(log["phase"])
    push = (mode == Mode.PUSH) & stance_mask(phase)
    if not push.any():
        return 0.0, 0.0
    tau_cmd, tau = np.asarray(log["tau_cmd"])[push], np.asarray(log["tau"])[push]
    z = np.asarray(log["com_position"])[push, 1]
    z_ref = np.asarray(log["com_height_ref_m"])[push]
    return _max0(np.abs(tau_cmd - tau)), _max0(np.abs(z_ref - z))


def actuator_record(actuators) -> dict:
    """Per joint: the envelope of its actuator as ``summary.json`` records it (None: no motor)."""
    return {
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
        for n, a in actuators.joints.items()
    }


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
    names = JOINTS
    positive_work = positive_work_J(joint_power_W(tau, v[:, 3:]), t)
    link_power = joint_power_W(np.asarray(log["link_generalized_force_Nm"]), v[:, 3:])
    to = ev["takeoff"]
    if to is not None:
        z_to, vz_to = float(to["com"][1]), float(to["vcom"][1])
        flight_height, apex = ballistic_flight(z_to, vz_to, g)
        flight = phase == Contact.FLIGHT
        apex_sampled = float(com[flight, 1].max()) if flight.any() else z_to
    else:
        z_to = vz_to = flight_height = apex = apex_sampled = None
    push = (mode == Mode.PUSH) & (phase != Contact.FLIGHT)
    stance = stance_mask(phase)
    link_never_engaged = cfg.link is not None and ev["activation_time_s"] is None
    if link_never_engaged and strict_activation:
        require_engaged(cfg.activation, None, to)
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
        "max_abs_torque_Nm": max_abs_torque_Nm(tau),
        "positive_work_J": positive_work,
        "positive_work_total_J": float(sum(positive_work.values())),
        "link_work_J": net_work_J(link_power, t),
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
        "actuators": actuator_record(cfg.actuators),
        "squat": {
            "knee_angle_rad": cfg.squat.knee_angle_rad,
            "trunk_pitch_rad": cfg.squat.trunk_pitch_rad,
            "com_x_from_toe_m": cfg.squat.com_x_from_toe_m,
        },
    }
    return s
