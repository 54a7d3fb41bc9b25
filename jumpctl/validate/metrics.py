"""The numbers a validation compares: the same definitions on the project's and MuJoCo's runs.

Take-off is the end of the first stance: the first instant the vertical ground force is zero
and stays zero for :data:`FLIGHT_CONFIRM_S` (a soft contact can chatter for a step). The jump
height is the project's: the ballistic apex of the COM at take-off, z + ż²/2g, above the
standing COM height of the model. Toe slip is the travel of the toe contact point along the
ground during that stance (for MuJoCo's toe sphere of radius r rolling by the foot's pitch φ,
x_toe − r φ; the project's toe is a hinge and does not move). The friction ratio is |Fx|/Fz
while Fz exceeds 5 % of the weight during push-off, as in ``summary.json``; penetration is
reported for the push-off and for the whole replay (which ends at the recorded touchdown or
rest: the project's landing impact is instantaneous, MuJoCo's lasts a few milliseconds).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from jumpctl.model.leg import Contact, LegModel

__all__ = ["jump_metrics", "project_metrics", "mujoco_metrics", "differences", "FLIGHT_CONFIRM_S"]

FLIGHT_CONFIRM_S = 0.005


def jump_metrics(
    arrays: dict[str, np.ndarray],
    heel_xz: np.ndarray,
    takeoff: int | None,
    leg: LegModel,
    contact_radius_m: float = 0.0,
    penetration_m: np.ndarray | None = None,
    start: int = 0,
    reference_height_m: float | None = None,
) -> dict:
    """Metrics of one run.

    Args:
        arrays: ``t`` [s], ``q`` (air coordinates), ``com_position``/``com_velocity`` (x, z)
            [m, m/s] and ``grf`` (Fx, Fz on the foot) [N] per sample.
        heel_xz: Heel position (x, z) [m].
        takeoff: Index of the take-off sample (None: no take-off).
        leg: The model (standing COM height, mass, gravity, joint limits).
        contact_radius_m: Radius of the toe contact sphere [m] (0: a point).
        penetration_m: Ground penetration per sample [m] (None: rigid ground).
        start: First sample of the run.
        reference_height_m: COM height the jump height is measured from [m] (default: the
            model's standing COM height; the human's summary uses the start posture's).
    """
    t, q, grf = arrays["t"], arrays["q"], arrays["grf"]
    com, vcom = arrays["com_position"], arrays["com_velocity"]
    g, weight = leg.gravity_mps2, leg.mass_kg * leg.gravity_mps2
    ref = leg.standing_com_height_m if reference_height_m is None else reference_height_m
    end = takeoff if takeoff is not None else len(t) - 1
    stance = slice(start, end + 1)
    out: dict = {"took_off": takeoff is not None}
    if takeoff is not None:
        z, vz = float(com[takeoff, 1]), float(vcom[takeoff, 1])
        out["takeoff_time_s"] = float(t[takeoff])
        out["takeoff_com_height_m"] = z
        out["takeoff_com_velocity_mps"] = [float(vcom[takeoff, 0]), vz]
        out["jump_height_m"] = z + max(vz, 0.0) ** 2 / (2 * g) - ref
    else:
        for k in ("takeoff_time_s", "takeoff_com_height_m", "takeoff_com_velocity_mps"):
            out[k] = None
        out["jump_height_m"] = None
    contact_x = q[stance, 0] - contact_radius_m * q[stance, 2]
    out["toe_slip_m"] = float(np.max(np.abs(contact_x - contact_x[0])))
    out["toe_slip_at_takeoff_m"] = float(contact_x[-1] - contact_x[0])
    out["toe_travel_m"] = float(np.max(np.abs(q[stance, 0] - q[start, 0])))  # rolling included
    heel_z = heel_xz[stance, 1]
    out["max_heel_lift_before_takeoff_m"] = float(max(np.max(heel_z) - heel_z[0], 0.0))
    fx, fz = grf[stance, 0], grf[stance, 1]
    loaded = fz > 0.05 * weight
    ratio = np.abs(fx[loaded]) / fz[loaded]
    out["max_friction_ratio_push_off"] = float(np.max(ratio)) if loaded.any() else 0.0
    out["peak_vertical_force_push_off_N"] = float(np.max(fz))
    pen = penetration_m if penetration_m is not None else np.zeros(len(t))
    out["max_penetration_push_off_m"] = float(np.max(pen[stance]))
    out["max_penetration_m"] = float(np.max(pen[start:]))
    lo, hi = leg.lower_limits_rad, leg.upper_limits_rad
    joints = q[start:, 3:]
    excess = np.maximum(np.maximum(lo - joints, joints - hi), 0.0).max(axis=0)
    out["joint_limit_excursion_rad"] = {
        n: float(x) for n, x in zip(("ankle", "knee", "hip"), excess, strict=True)
    }
    return out


def _heel_positions(leg: LegModel, q: np.ndarray) -> np.ndarray:
    air, d = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    fid = leg.frames[Contact.FLIGHT].heel
    out = np.zeros((len(q), 2))
    for i, qi in enumerate(q):
        pin.framesForwardKinematics(air, d, qi)
        out[i] = d.oMf[fid].translation[[0, 2]]
    return out


def project_metrics(
    arrays: dict[str, np.ndarray],
    leg: LegModel,
    start: int = 0,
    ref_m: float | None = None,
) -> dict:
    """:func:`jump_metrics` of a recorded run (take-off: its first flight sample).

    Args:
        arrays: The arrays of ``trajectory.npz``.
        leg: The model it ran on.
        start: First sample compared.
        ref_m: COM height the jump height is measured from [m] (None: standing).
    """
    phase = arrays["phase"]
    flight = np.flatnonzero(phase[start:] == Contact.FLIGHT)
    takeoff = int(flight[0]) + start if flight.size else None
    heel = _heel_positions(leg, arrays["q"])
    return jump_metrics(arrays, heel, takeoff, leg, start=start, reference_height_m=ref_m)


def mujoco_takeoff(t: np.ndarray, fz: np.ndarray) -> int | None:
    """Index of MuJoCo's take-off: Fz = 0 from there for :data:`FLIGHT_CONFIRM_S`."""
    air = fz <= 0.0
    was_loaded = np.maximum.accumulate(fz > 0.0)
    for i in np.flatnonzero(air & was_loaded):
        later = (t >= t[i]) & (t <= t[i] + FLIGHT_CONFIRM_S)
        if np.all(air[later]) and t[-1] >= t[i] + FLIGHT_CONFIRM_S:
            return int(i)
    return None


def mujoco_metrics(
    arrays: dict[str, np.ndarray],
    leg: LegModel,
    radius_m: float,
    ref_m: float | None = None,
) -> dict:
    """:func:`jump_metrics` of a :class:`~jumpctl.validate.replay.MujocoRun`'s arrays.

    Args:
        arrays: The run's arrays.
        leg: The model.
        radius_m: Radius of the toe contact sphere [m].
        ref_m: COM height the jump height is measured from [m] (None: standing).
    """
    takeoff = mujoco_takeoff(arrays["t"], arrays["grf"][:, 1])
    pen = arrays["penetration_m"]
    return jump_metrics(arrays, arrays["heel_position"], takeoff, leg, radius_m, pen, 0, ref_m)


def differences(mujoco: dict, project: dict) -> dict:
    """MuJoCo minus project, key by key (numbers and lists of numbers; None if either is)."""
    out: dict = {}
    for k, a in mujoco.items():
        b = project.get(k)
        if isinstance(a, dict) and isinstance(b, dict):
            out[k] = differences(a, b)
        elif isinstance(a, bool) or a is None or b is None:
            continue
        elif isinstance(a, list):
            out[k] = [x - y for x, y in zip(a, b, strict=True)]
        else:
            out[k] = a - b
    jm, jp = mujoco.get("jump_height_m"), project.get("jump_height_m")
    if jm is not None and jp:
        out["jump_height_relative"] = (jm - jp) / jp
    return out
