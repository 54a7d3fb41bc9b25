"""The landing, simulated: flight → touchdown impact → toe pivot → heel strike → flat foot → rest.

The chapter models the touchdown impact (eqs. 18–19) but ends there. This module continues the
run from any flight state with any controller (``step(contact, q, v, known_force, t)``, e.g. the
:class:`~jumpctl.control.TrajectoryTracker` following an optimal landing):

* touchdown is located by bisection inside the control period; the toe stops by the rigid,
  perfectly inelastic impact of eq. (18) with the toe rows of eq. (19), and the leg pivots on
  the toe; a heel-first touchdown (foot pitched toe-up) is refused, since a heel pivot is not
  modelled;
* the heel strike is the same impact on the foot pitch (the toe-pivot model's root), after which
  the foot is flat;
* in stance the contacts switch by physics as in the push-off: heel-off when the ground moment
  about the toe would have to pull and the heel rises under the toe-pivot control law; if it
  would not (a controller whose law changes with the contact can otherwise make the heel tap
  at every tick), the toe-pivot law's torques act on the flat foot and any remaining pull is
  reported as ``max_heel_pull_N``; lift-off — a bounce — when the normal force vanishes;
* the run ends when the leg has been at rest on the flat foot for ``rest_duration_s``.

The impulses of both impacts and the kinetic energy they dissipate are reported; the ground
force in ``arrays["grf"]`` is the finite force between impacts (an impulse has no finite
value).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from jumpctl.exceptions import ParameterError, SimulationError
from jumpctl.model.actuators import ActuatorSet, default_actuators
from jumpctl.model.dynamics import com_state, ground_wrench
from jumpctl.model.impact import heel_strike, toe_impact
from jumpctl.model.leg import Contact, LegModel
from jumpctl.sim.robot import (
    _LOG_KEYS,
    Plant,
    SimulationResult,
    _append,
    _contact_point_height,
    locate_touchdown,
)

__all__ = ["LandingConfig", "simulate_landing"]


@dataclass(frozen=True)
class LandingConfig:
    """Parameters of a landing run.

    Attributes:
        actuators: Motors and gears (torques are saturated on their torque–speed lines).
        friction_coefficient: μ, for the reported friction ratio.
        control_rate_Hz: Control rate [Hz].
        substeps: RK4 steps per control period.
        max_time_s: Longest run [s].
        rest_speed_rad_per_s: The leg is at rest when every joint speed is below this [rad/s].
        rest_duration_s: ... for this long on the flat foot [s].
    """

    actuators: ActuatorSet = field(default_factory=default_actuators)
    friction_coefficient: float = 0.8
    control_rate_Hz: float = 1000.0
    substeps: int = 4
    max_time_s: float = 2.0
    rest_speed_rad_per_s: float = 0.02
    rest_duration_s: float = 0.1

    def __post_init__(self) -> None:
        for name in ("friction_coefficient", "control_rate_Hz", "max_time_s"):
            val = getattr(self, name)
            if not (math.isfinite(val) and val > 0):
                raise ParameterError(name, val, "must be a finite number > 0")
        for name in ("rest_speed_rad_per_s", "rest_duration_s"):
            val = getattr(self, name)
            if not (math.isfinite(val) and val >= 0):
                raise ParameterError(name, val, "must be a finite number >= 0")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ParameterError("substeps", self.substeps, "must be an integer >= 1")


def simulate_landing(
    leg: LegModel,
    q6: np.ndarray,
    v6: np.ndarray,
    controller,
    cfg: LandingConfig | None = None,
    t0_s: float = 0.0,
) -> SimulationResult:
    """Simulate from a flight state through the landing to rest.

    Args:
        leg: Leg model carrying the actuators' armature.
        q6: Air configuration (toe x, toe z, pitch, ankle, knee, hip), toe above the ground.
        v6: Air velocity.
        controller: ``step(contact, q, v, known_force, time_s) -> ControlOutput``; ``time_s``
            counts from ``t0_s``.
        cfg: Run parameters.
        t0_s: Time of the initial state [s] (the controller's clock).

    Returns:
        The arrays of :class:`~jumpctl.sim.robot.SimulationResult` (``phase`` 2 flight, 1 toe
        pivot, 0 flat foot) and a landing summary.

    Raises:
        ParameterError: the start is not in the air.
        SimulationError: a heel-first touchdown, or a state that is not finite.
    """
    cfg = cfg or LandingConfig()
    q = np.asarray(q6, float).copy()
    v = np.asarray(v6, float).copy()
    if (
        q.shape != (6,)
        or v.shape != (6,)
        or not (np.all(np.isfinite(q)) and np.all(np.isfinite(v)))
    ):
        raise ParameterError("start state", (q.shape, v.shape), "need finite 6-vectors")
    toe_z, heel_z, _ = _contact_point_height(leg, q)
    if min(toe_z, heel_z) <= 0.0:
        raise ParameterError(
            "start state", round(min(toe_z, heel_z), 6), "toe and heel must be above the ground"
        )
    plant = Plant(leg, None)
    acts = cfg.actuators
    dt = 1.0 / cfg.control_rate_Hz
    h = dt / cfg.substeps
    heel_x = float(leg.heel_in_foot[0])
    contact = Contact.FLIGHT
    toe = q[:2].copy()
    log: dict[str, list] = {k: [] for k in _LOG_KEYS}
    ev: dict = {
        "touchdown": None,
        "heel_strikes": [],
        "bounces": 0,
        "rest_time_s": None,
        "end": None,
    }
    friction_max, cop_violation, heel_pull = 0.0, 0.0, 0.0
    at_rest_since = None
    n_ticks = int(round(cfg.max_time_s / dt))
    for k in range(n_ticks + 1):
        t = t0_s + k * dt
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise SimulationError("state is not finite (NaN or inf)", t)
        for _ in range(4):  # re-evaluate after a contact switch at the same instant
            nb = leg.n_base(contact)
            known = np.zeros(leg.models[contact].nv)
            out = controller.step(contact, q, v, known, t)
            tau, sat = acts.saturate(out.tau_Nm, v[nb:])
            gen = np.concatenate([np.zeros(nb), tau])
            a = pin.aba(leg.models[contact], leg.datas[contact], q, v, gen).copy()
            w = ground_wrench(leg, contact, q, v, a, toe)
            fx, fz = w.force_N
            if contact == Contact.FLAT_FOOT and w.moment_toe_Nm < 0.0:
                # heel-off only if the heel really rises under the toe-pivot control law; a
                # controller whose law changes with the contact can otherwise make the heel
                # tap at every tick (the flat-foot law pulls it up, the toe-pivot law down)
                q4, v4 = np.concatenate([[0.0], q]), np.concatenate([[0.0], v])
                out4 = controller.step(Contact.TOE_PIVOT, q4, v4, np.zeros(4), t)
                tau4, sat4 = acts.saturate(out4.tau_Nm, v)
                m4, d4 = leg.models[Contact.TOE_PIVOT], leg.datas[Contact.TOE_PIVOT]
                a4 = pin.aba(m4, d4, q4, v4, np.concatenate([[0.0], tau4]))
                if a4[0] > 0.0:
                    q, v, contact = q4, v4, Contact.TOE_PIVOT
                    continue
                # the heel stays down under the toe-pivot law: apply that law's torques on the
                # flat foot (the heel's force is then about zero, not a pull)
                out, tau, sat = out4, tau4, sat4
                gen = np.concatenate([np.zeros(nb), tau])
                a = pin.aba(leg.models[contact], leg.datas[contact], q, v, gen).copy()
                w = ground_wrench(leg, contact, q, v, a, toe)
                fx, fz = w.force_N
                if w.moment_toe_Nm < 0.0:
                    heel_pull = max(heel_pull, -w.moment_toe_Nm / (-heel_x))
            if contact == Contact.FLAT_FOOT and fz <= 0.0 and w.moment_toe_Nm > 1e-9:
                # the heel still pushes but the toe would have to pull: the foot would roll
                # onto its heel, a contact this model does not have
                ev["end"] = "heel_pivot_not_modelled"
                break
            if contact in (Contact.FLAT_FOOT, Contact.TOE_PIVOT) and fz <= 0.0:
                q, v = leg.to_air(contact, q, v, toe)
                contact = Contact.FLIGHT
                ev["bounces"] += 1
                continue
            if contact == Contact.TOE_PIVOT and q[0] < 0.0 and v[0] < 0.0:
                hs = heel_strike(leg, q, v)
                q, v = q[1:].copy(), hs["v3"]
                contact = Contact.FLAT_FOOT
                ev["heel_strikes"].append(
                    {"t": t, "impulse_Nms": hs["impulse_Nms"], "energy_lost_J": hs["energy_lost_J"]}
                )
                continue
            break
        if ev["end"] is not None:
            break
        if contact != Contact.FLIGHT and fz > 0.05 * leg.mass_kg * leg.gravity_mps2:
            friction_max = max(friction_max, abs(fx) / fz)
            if contact == Contact.FLAT_FOOT:
                dcop = toe[0] - w.cop_x_m
                cop_violation = max(cop_violation, dcop + heel_x, -dcop)
        q6n, v6n = leg.to_air(contact, q, v, toe)
        com, vcom, _, _ = com_state(leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT], q6n, v6n)
        ls = plant.link_state(contact, q, v)
        grf = np.array([fx, fz]) if contact != Contact.FLIGHT else np.zeros(2)
        _append(log, t, q6n, v6n, tau, out, sat, contact, ls, com, vcom, grf, w.cop_x_m)
        if contact == Contact.FLAT_FOOT and np.abs(v).max() < cfg.rest_speed_rad_per_s:
            at_rest_since = t if at_rest_since is None else at_rest_since
            if t - at_rest_since >= cfg.rest_duration_s - 1e-12:
                ev["rest_time_s"] = at_rest_since
                ev["end"] = "rest"
                break
        else:
            at_rest_since = None
        if k == n_ticks:
            break
        qn, vn = plant.rk4(contact, q, v, tau, h, cfg.substeps)
        if contact == Contact.FLIGHT:
            tz, hz, _ = _contact_point_height(leg, qn)
            if min(tz, hz) <= 0.0:
                try:
                    q, v, t_hit = _touchdown(leg, plant, q, v, tau, t, h, cfg.substeps)
                except SimulationError:
                    ev["end"] = "heel_first_touchdown"
                    break
                if ev["touchdown"] is None:
                    imp = toe_impact(leg, q, v)
                    ev["touchdown"] = {
                        "t": t_hit,
                        "v6_before": v.copy(),
                        "com_velocity_before": com_state(
                            leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT], q, v
                        )[1][[0, 2]],
                        "impulse_Ns": imp["impulse_Ns"],
                        "energy_before_J": imp["energy_before_J"],
                        "energy_lost_J": imp["energy_lost_J"],
                    }
                else:  # touchdown after a bounce
                    imp = toe_impact(leg, q, v)
                toe = np.array([q[0], 0.0])
                q, v = q[2:].copy(), imp["v6"][2:].copy()
                contact = Contact.TOE_PIVOT
                # the rest of the control period on the toe, same torques
                rest = dt - (t_hit - t)
                if rest > 1e-12:
                    q, v = plant.rk4(contact, q, v, tau, rest / cfg.substeps, cfg.substeps)
                continue
        q, v = qn, vn
    arrays = {key: np.asarray(val) for key, val in log.items()}
    summary = _summary(leg, cfg, arrays, ev, friction_max, cop_violation)
    summary["max_heel_pull_N"] = heel_pull
    return SimulationResult(arrays, summary)


def _touchdown(leg, plant, q, v, tau, t, h, substeps):
    """The first toe/heel contact inside this control period; refuses a heel-first one."""
    hi, qc, vc, toe_z, heel_z = locate_touchdown(leg, plant, q, v, tau, h, substeps, 1e-10)
    if heel_z < toe_z - 1e-9:
        raise SimulationError(
            "heel-first touchdown (foot pitched toe-up); a heel pivot is not modelled", t + hi
        )
    return qc, vc, t + hi


def _summary(leg, cfg, arr, ev, friction_max, cop_violation) -> dict:
    stance = arr["phase"] != int(Contact.FLIGHT)
    names = cfg.actuators.names
    dt = np.diff(arr["t"], append=arr["t"][-1])
    power = arr["tau"] * arr["v"][:, 3:]
    td = ev["touchdown"]
    q_end = arr["q"][-1]
    lo, hi = leg.lower_limits_rad, leg.upper_limits_rad
    return {
        "end": ev["end"] or "max_time",
        "touched_down": td is not None,
        "touchdown_time_s": td["t"] if td else None,
        "touchdown_com_velocity_mps": [float(x) for x in td["com_velocity_before"]] if td else None,
        "touchdown_impulse_Ns": [float(x) for x in td["impulse_Ns"]] if td else None,
        "touchdown_energy_J": td["energy_before_J"] if td else None,
        "touchdown_energy_lost_J": td["energy_lost_J"] if td else None,
        "heel_strike_time_s": ev["heel_strikes"][0]["t"] if ev["heel_strikes"] else None,
        "heel_strike_impulse_Nms": (
            ev["heel_strikes"][0]["impulse_Nms"] if ev["heel_strikes"] else None
        ),
        "heel_strike_energy_lost_J": (
            float(sum(x["energy_lost_J"] for x in ev["heel_strikes"]))
            if ev["heel_strikes"]
            else 0.0
        ),
        "heel_strikes": len(ev["heel_strikes"]),
        "bounces": ev["bounces"],
        "came_to_rest": ev["rest_time_s"] is not None,
        "rest_time_s": ev["rest_time_s"],
        "peak_grf_N": float(arr["grf"][stance, 1].max()) if stance.any() else 0.0,
        "peak_grf_body_weights": (
            float(arr["grf"][stance, 1].max()) / (leg.mass_kg * leg.gravity_mps2)
            if stance.any()
            else 0.0
        ),
        "max_abs_torque_Nm": {
            n: float(np.abs(arr["tau"][:, i]).max()) for i, n in enumerate(names)
        },
        "negative_work_J": {
            n: float(np.sum(np.clip(power[:, i], None, 0.0) * dt)) for i, n in enumerate(names)
        },
        "saturation_fraction_stance": float(arr["saturated"][stance].any(axis=1).mean())
        if stance.any()
        else 0.0,
        "final_com_height_m": float(arr["com_position"][-1, 1]),
        "final_joint_angles_deg": [float(math.degrees(x)) for x in q_end[3:]],
        "min_joint_limit_margin_deg": float(
            math.degrees(min(np.min(arr["q"][:, 3:] - lo), np.min(hi - arr["q"][:, 3:])))
        ),
        "max_friction_ratio": friction_max,
        "friction_coefficient": cfg.friction_coefficient,
        "friction_cone_violated": bool(friction_max > cfg.friction_coefficient + 1e-9),
        "max_cop_outside_support_m": max(cop_violation, 0.0),
        "mass_kg": leg.mass_kg,
        "gravity_mps2": leg.gravity_mps2,
    }
