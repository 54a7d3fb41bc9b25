"""Physical checks of a plan and of its replay: friction, centre of pressure, joint limits, work.

The **dense plan** samples every interval of a jump plan with the transcription's own
interpolation: for Hermite–Simpson the state is the cubic Hermite interpolant of the two nodes
(positions from positions and speeds, speeds from speeds and the end accelerations) and the
acceleration the quadratic through the interval's start, middle and end accelerations; for
multiple shooting the interval is re-integrated from its start node with Pinocchio's ABA under
its torque (the scheme's own integrator is an RK4 of the same dynamics). The torque is the
plan's own: linear in time between the two node torques of each interval. The ground wrench
at every sample is the air model's root rows of Pinocchio's RNEA, so it does not use the NLP's
expressions.

The **replay** is checked per simulator tick from ``trajectory.npz``'s arrays.

:data:`TOLERANCES` says when a check counts as violated, and why.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from jumpctl.ocp.replay import intervals
from jumpctl.ocp.solution import OcpSolution

from jumpctl.model.leg import Contact, LegModel

__all__ = [
    "TOLERANCES",
    "DensePlan",
    "dense_plan",
    "path_checks",
    "plan_checks",
    "positive_work_J",
    "quadratic",
    "replay_checks",
    "landing_replay_problems",
    "violation_text",
]

#: When a check counts as violated. ``friction_ratio``: relative excess of |Fx|/Fz over μ
#: (the replay's 1 kHz feedback torques differ from the plan's held torques by a few tenths of
#: a N·m, which moves the ratio by a few thousandths); ``cop_m``: COP outside heel–toe [m];
#: ``joint_rad``: a joint past its limit [rad] (0.1°, the replay's tracking error at the limit);
#: ``normal_force_weights``: Fz below zero in body weights. Ticks with Fz under
#: ``min_load_weights`` body weights (the instants of heel-off and take-off, where the ratio is
#: 0/0) are left out of the friction and COP checks, as in the simulator's own summary.
TOLERANCES = {
    "friction_ratio": 0.01,
    "cop_m": 1e-3,
    "joint_rad": np.radians(0.1),
    "normal_force_weights": 1e-3,
    "min_load_weights": 0.05,
}

_JOINTS = ("ankle", "knee", "hip")


class DensePlan:
    """Samples of a jump plan inside its intervals (see the module docstring).

    Attributes:
        t: Times [s].
        contact: Contact code per sample.
        q6, v6, a6: Air-coordinate configurations, velocities, accelerations.
        tau: The plan's torque at each sample [N·m] (linear inside an interval).
        wrench: Ground (Fx, Fz, My about the toe) [N, N, N·m] by Pinocchio's RNEA.
        interval: The plan's interval of each sample.
    """

    def __init__(self, t, contact, q6, v6, a6, tau, wrench, interval) -> None:
        self.t, self.contact, self.q6, self.v6, self.a6 = t, contact, q6, v6, a6
        self.tau, self.wrench, self.interval = tau, wrench, interval


def _hermite(s: np.ndarray, dt: float, y0, dy0, y1, dy1) -> np.ndarray:
    """Cubic Hermite interpolant at fractions ``s`` of an interval of length ``dt``."""
    s = s[:, None]
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * y0 + h10 * dt * dy0 + h01 * y1 + h11 * dt * dy1


def quadratic(s, a0, am, a1):
    """The quadratic through ``a0``, ``am``, ``a1`` at fractions 0, ½, 1, at fractions ``s``."""
    return a0 * (2 * s - 1) * (s - 1) + am * 4 * s * (1 - s) + a1 * s * (2 * s - 1)


def dense_plan(leg: LegModel, sol: OcpSolution, per_interval: int = 32) -> DensePlan:
    """Sample every interval of a jump plan at ``per_interval`` + 1 points (ends included).

    Args:
        leg: Leg model of the plan.
        sol: The jump plan.
        per_interval: Sub-intervals per interval.
    """
    air, d_air = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    s = np.linspace(0.0, 1.0, per_interval + 1)
    ts, cs, qs, vs, as_, taus, ivs = [], [], [], [], [], [], []
    for i, iv in enumerate(intervals(leg, sol)):
        nb = leg.n_base(iv.contact)
        dt = iv.t1_s - iv.t0_s
        if sol.acc is not None:
            a0, am, a1 = (sol.acc[i, j, 3 - nb :] for j in range(3))
            q = _hermite(s, dt, iv.q0, iv.v0, iv.q1, iv.v1)
            v = _hermite(s, dt, iv.v0, a0, iv.v1, a1)
            sc = s[:, None]
            a = a0 * (2 * sc - 1) * (sc - 1) + am * 4 * sc * (1 - sc) + a1 * sc * (2 * sc - 1)
        else:
            q, v, a = [iv.q0], [iv.v0], []
            for j in range(per_interval):
                a.append(iv.acceleration(q[-1], v[-1], s[j]))
                qn, vn = iv.integrate(q[-1], v[-1], s[j], s[j + 1], 4)
                q.append(qn)
                v.append(vn)
            a.append(iv.acceleration(q[-1], v[-1], 1.0))
            q, v, a = np.array(q), np.array(v), np.array(a)
        pad = np.zeros((len(s), 3 - nb))
        ts.append(iv.t0_s + s * dt)
        cs.append(np.full(len(s), int(iv.contact)))
        qs.append(np.hstack([pad, q]))
        vs.append(np.hstack([pad, v]))
        as_.append(np.hstack([pad, a]))
        taus.append(iv.tau0 + s[:, None] * (iv.tau1 - iv.tau0))
        ivs.append(np.full(len(s), i))
    t, c, q6, v6, a6, tau, iv_of = (np.concatenate(x) for x in (ts, cs, qs, vs, as_, taus, ivs))
    wrench = np.array([pin.rnea(air, d_air, q6[k], v6[k], a6[k])[:3] for k in range(len(t))])
    return DensePlan(t, c, q6, v6, a6, tau, wrench, iv_of)


def path_checks(
    leg: LegModel, contact, q6, fx, fz, cop_behind_toe_m, mu: float
) -> dict[str, object]:
    """Friction, normal force, centre of pressure and joint limits over samples.

    Args:
        leg: Leg model (limits, heel, mass).
        contact: Contact code per sample.
        q6: Air-coordinate configurations per sample.
        fx: Tangential ground force per sample [N].
        fz: Normal ground force per sample [N].
        cop_behind_toe_m: Distance of the COP behind the toe per sample [m] (NaN: none).
        mu: Friction coefficient.

    Returns:
        ``max_friction_ratio``, ``friction_samples_over`` (over μ(1 + tol)),
        ``min_normal_force_N``, ``max_cop_outside_foot_m``, ``max_joint_past_limit_deg``
        (per joint, negative: inside), and ``violated`` (any beyond :data:`TOLERANCES`).
    """
    weight = leg.mass_kg * leg.gravity_mps2
    stance = np.asarray(contact) <= int(Contact.TOE_PIVOT)
    loaded = stance & (fz > TOLERANCES["min_load_weights"] * weight)
    ratio = np.abs(fx[loaded]) / fz[loaded]
    span = -float(leg.heel_in_foot[0])
    flat = loaded & (np.asarray(contact) == int(Contact.FLAT_FOOT))
    d = np.asarray(cop_behind_toe_m)[flat]
    cop_out = float(np.max(np.maximum(d - span, -d), initial=0.0))
    joints = q6[:, 3:]
    past = np.maximum(leg.lower_limits_rad - joints, joints - leg.upper_limits_rad).max(axis=0)
    max_ratio = float(ratio.max(initial=0.0))
    fz_min = float(fz[stance].min(initial=np.inf))
    out = {
        "max_friction_ratio": max_ratio,
        "friction_samples_over": int(np.sum(ratio > mu * (1 + TOLERANCES["friction_ratio"]))),
        "min_normal_force_N": fz_min,
        "max_cop_outside_foot_m": max(cop_out, 0.0),
        "max_joint_past_limit_deg": dict(zip(_JOINTS, np.degrees(past).tolist(), strict=True)),
    }
    out["violated"] = bool(
        max_ratio > mu * (1 + TOLERANCES["friction_ratio"])
        or fz_min < -TOLERANCES["normal_force_weights"] * weight
        or cop_out > TOLERANCES["cop_m"]
        or past.max() > TOLERANCES["joint_rad"]
    )
    return out


def positive_work_J(t: np.ndarray, tau: np.ndarray, omega: np.ndarray) -> dict[str, float]:
    """Positive work of each motor, ∫ max(τ ω, 0) dt by the trapezoid rule [J].

    Args:
        t: Times [s] (a repeated time, an interval boundary, adds nothing).
        tau: Joint torques per sample [N·m].
        omega: Joint speeds per sample [rad/s].
    """
    p = np.clip(tau * omega, 0.0, None)
    dt = np.diff(t)[:, None]
    w = np.sum(0.5 * (p[1:] + p[:-1]) * dt, axis=0)
    return dict(zip(_JOINTS, w.tolist(), strict=True))


def plan_checks(leg: LegModel, sol: OcpSolution, per_interval: int = 32) -> dict[str, object]:
    """:func:`path_checks` and the exact positive work of the dense plan of a jump."""
    dp = dense_plan(leg, sol, per_interval)
    fx, fz, my = dp.wrench.T
    with np.errstate(divide="ignore", invalid="ignore"):
        cop = np.where(fz > 0, my / fz, np.nan)
    out = path_checks(leg, dp.contact, dp.q6, fx, fz, cop, sol.settings.friction_coefficient)
    work = positive_work_J(dp.t, dp.tau, dp.v6[:, 3:])
    return {**out, "positive_work_J": work, "samples": len(dp.t)}


def replay_checks(leg: LegModel, arrays: dict, mu: float) -> dict[str, object]:
    """:func:`path_checks` per simulator tick of a replay, and its positive work.

    Args:
        leg: Leg model.
        arrays: ``trajectory.npz`` arrays (``phase``, ``q``, ``grf``, ``cop_x_m``, ``t``,
            ``tau``, ``v``).
        mu: Friction coefficient.
    """
    fx, fz = arrays["grf"][:, 0], arrays["grf"][:, 1]
    cop = arrays["q"][:, 0] - arrays["cop_x_m"]  # toe x minus COP x: behind the toe
    out = path_checks(leg, arrays["phase"], arrays["q"], fx, fz, cop, mu)
    work = positive_work_J(arrays["t"], arrays["tau"], arrays["v"][:, 3:])
    return {**out, "positive_work_J": work, "ticks": len(arrays["t"])}


def violation_text(checks: dict, mu: float) -> str:
    """The violated checks of :func:`path_checks` in one line (empty when none is)."""
    tol = TOLERANCES
    parts = []
    if checks["max_friction_ratio"] > mu * (1 + tol["friction_ratio"]):
        parts.append(
            f"the friction cone (|Fx|/Fz up to {checks['max_friction_ratio']:.3f} > mu {mu:g}, "
            f"{checks['friction_samples_over']} samples)"
        )
    if checks["min_normal_force_N"] < 0:
        parts.append(f"Fz >= 0 (down to {checks['min_normal_force_N']:.2f} N)")
    if checks["max_cop_outside_foot_m"] > tol["cop_m"]:
        parts.append(f"the foot (COP {1e3 * checks['max_cop_outside_foot_m']:.1f} mm outside)")
    for j, deg in checks["max_joint_past_limit_deg"].items():
        if np.radians(deg) > tol["joint_rad"]:
            parts.append(f"the {j} limit ({deg:.2f} deg past)")
    return "; ".join(parts)


def landing_replay_problems(replay: dict) -> list[str]:
    """What went wrong in a landing's replay (``summary["landing"]["replay"]``), one phrase each.

    Empty for a landing that comes to rest without bouncing, inside the friction cone and the
    joint limits (the joint tolerance of :data:`TOLERANCES`).
    """
    out = []
    if not replay["came_to_rest"]:
        out.append(f"did not come to rest (it ends at {replay['end']})")
    if replay["bounces"]:
        out.append(f"left the ground {replay['bounces']} times after the touchdown")
    if replay["friction_cone_violated"]:
        out.append(
            f"left the friction cone (|Fx|/Fz up to {replay['max_friction_ratio']:.2f} > mu "
            f"{replay['friction_coefficient']:g})"
        )
    if np.radians(-replay["min_joint_limit_margin_deg"]) > TOLERANCES["joint_rad"]:
        out.append(f"passed a joint limit by {-replay['min_joint_limit_margin_deg']:.2f} deg")
    return out
