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

from jumpctl.exceptions import ParameterError, require_finite
from jumpctl.model.actuators import ActuatorSet, default_actuators
from jumpctl.model.dynamics import com_state
from jumpctl.model.impact import toe_impact
from jumpctl.model.leg import Contact, LegModel
from jumpctl.sim import hybrid
from jumpctl.sim.hybrid import Flow, HybridState, Step
from jumpctl.sim.plant import Plant
from jumpctl.sim.robot import MotorScenario, SimulationResult
from jumpctl.sim.summary import (
    joint_power_W,
    max_abs_torque_Nm,
    negative_work_J,
    stance_mask,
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
        require_finite(self, ("friction_coefficient", "control_rate_Hz", "max_time_s"))
        require_finite(self, ("rest_speed_rad_per_s", "rest_duration_s"), strict=False)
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
    toe_z, heel_z = hybrid.contact_point_heights(leg, q)
    if min(toe_z, heel_z) <= 0.0:
        raise ParameterError(
            "start state", round(min(toe_z, heel_z), 6), "toe and heel must be above the ground"
        )
    sc = _Landing(leg, controller, cfg)
    state = HybridState(t0_s, Contact.FLIGHT, q, v, q[:2].copy())
    hybrid.run(sc, state, 0, int(round(cfg.max_time_s / sc.dt)), t0_s)
    arrays = sc.log.arrays()
    summary = _summary(leg, cfg, arrays, sc.ev, *sc.contact_diagnostics())
    summary["max_heel_pull_N"] = sc.ev["max_heel_pull_N"]
    return SimulationResult(arrays, summary)


class _Landing(MotorScenario):
    """The landing: touchdown on the toe, heel strike, stance until rest (no link)."""

    def __init__(self, leg: LegModel, controller, cfg: LandingConfig) -> None:
        super().__init__(
            leg,
            Plant(leg, None),
            cfg.actuators,
            controller,
            1.0 / cfg.control_rate_Hz,
            cfg.substeps,
        )
        self.cfg = cfg
        self.ev = {
            "touchdown": None,
            "takeoff": None,
            "heel_strikes": [],
            "bounces": 0,
            "rest_time_s": None,
            "end": None,
            "max_heel_pull_N": 0.0,
        }
        self.at_rest_since: float | None = None
        self.events = (
            hybrid.HeelOff(),
            hybrid.HeelPivotEnd(),
            hybrid.TakeOff(),
            hybrid.HeelStrike(),
        )
        self.touchdown = hybrid.Touchdown(tol_s=1e-10)

    def on_takeoff(self, s: HybridState, step: Step) -> Flow:
        """A bounce."""
        self.ev["bounces"] += 1
        return Flow.RECHECK

    def on_heel_strike(self, s: HybridState, impact: dict) -> None:
        """Record the heel's impulse and the energy it took."""
        self.ev["heel_strikes"].append(
            {
                "t": s.t,
                "impulse_Nms": impact["impulse_Nms"],
                "energy_lost_J": impact["energy_lost_J"],
            }
        )

    def on_touchdown(self, s: HybridState, step: Step, hit) -> Flow:
        """The toe's impact (eqs. 18–19); the rest of the period on the toe; heel-first ends."""
        hi, q, v, toe_z, heel_z = hit
        t_hit = s.t + hi
        if heel_z < toe_z - 1e-9:  # heel first (foot pitched toe-up): a heel pivot is not modelled
            self.ev["end"] = "heel_first_touchdown"
            return Flow.STOP
        imp = toe_impact(self.leg, q, v)
        if self.ev["touchdown"] is None:
            air, d = self.leg.models[Contact.FLIGHT], self.leg.datas[Contact.FLIGHT]
            self.ev["touchdown"] = {
                "t": t_hit,
                "v6_before": v.copy(),
                "com_velocity_before": com_state(air, d, q, v)[1][[0, 2]],
                "impulse_Ns": imp["impulse_Ns"],
                "energy_before_J": imp["energy_before_J"],
                "energy_lost_J": imp["energy_lost_J"],
            }
        s.toe = np.array([q[0], 0.0])
        s.q, s.v = q[2:].copy(), imp["v6"][2:].copy()
        s.contact = Contact.TOE_PIVOT
        rest = self.dt - (t_hit - s.t)  # the rest of the control period on the toe, same torques
        if rest > 1e-12:
            s.q, s.v = self.integrate(
                s.contact, s.q, s.v, step, rest / self.substeps, self.substeps
            )
        return Flow.RECHECK

    def end_of_tick(self, s: HybridState, v6: np.ndarray) -> bool:
        """At rest on the flat foot for ``rest_duration_s``."""
        cfg = self.cfg
        if s.contact == Contact.FLAT_FOOT and np.abs(s.v).max() < cfg.rest_speed_rad_per_s:
            self.at_rest_since = s.t if self.at_rest_since is None else self.at_rest_since
            if s.t - self.at_rest_since >= cfg.rest_duration_s - 1e-12:
                self.ev["rest_time_s"] = self.at_rest_since
                self.ev["end"] = "rest"
                return True
        else:
            self.at_rest_since = None
        return False


def _summary(leg, cfg, arr, ev, friction_max, cop_violation) -> dict:
    stance = stance_mask(arr["phase"])
    power = joint_power_W(arr["tau"], arr["v"][:, 3:])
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
        "max_abs_torque_Nm": max_abs_torque_Nm(arr["tau"]),
        "negative_work_J": negative_work_J(power, arr["t"]),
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
        "max_cop_outside_support_m": cop_violation,
        "mass_kg": leg.mass_kg,
        "gravity_mps2": leg.gravity_mps2,
    }
