"""Forward simulation of a squat jump: flat foot → toe pivot → flight → landing impact.

Integrator: classical 4th-order Runge–Kutta on (q, q̇) of the current contact model, with the
motor torques held constant over each control period (zero-order hold, ``control_rate_Hz``,
default 1 kHz) and ``substeps`` RK4 steps per period (default 4, i.e. 4 kHz). The link force is
part of the plant and is re-evaluated at every RK4 stage. All coordinates here are Euclidean
(prismatic and revolute joints), so RK4 applies as is.

Phase switching follows §3.3.2 (q and q̇ continuous):

* flat foot → toe pivot when holding the heel down would need a negative ground moment about
  the toe (the centre of pressure reaches the toe);
* stance → flight on the foot switch: the vertical ground force reaches zero (located to the
  control period);
* toe pivot → flat foot on a heel strike (inelastic impact at the heel);
* flight → landed at the first touchdown of the toe or heel (located by bisection to 1e-9 m),
  with the impact map of eqs. (18)–(19). The run ends there.

The biarticular link is enabled at the activation instant (by time or by knee angle) with its
rest length set to |BC| at that instant, and released at take-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from jumpctl.control.base import Mode
from jumpctl.control.squat_jump import JumpControllerParams, SquatJumpController
from jumpctl.exceptions import ParameterError
from jumpctl.model.actuators import ActuatorSet
from jumpctl.model.dynamics import com_state, ground_wrench, joint_stop_deceleration
from jumpctl.model.impact import touchdown_impact
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.link import Activation, LinkParams
from jumpctl.model.posture import SquatSpec, squat_posture
from jumpctl.sim import hybrid
from jumpctl.sim.hybrid import Flow, HybridState, Log, Scenario, Step
from jumpctl.sim.plant import Plant
from jumpctl.sim.summary import (
    max_cop_outside_support_m,
    max_friction_ratio,
    max_push_off_deviation,
)
from jumpctl.sim.summary import summarize as _summary

_N_BASE = {c: LegModel.n_base(c) for c in (Contact.FLAT_FOOT, Contact.TOE_PIVOT, Contact.FLIGHT)}
_ZERO2 = np.zeros(2)
_ZERO2.flags.writeable = False  # shared by the log rows in flight

__all__ = [
    "Activation",
    "SimulationConfig",
    "SimulationResult",
    "simulate",
    "simulate_with_controller",
    "find_push_duration",
]


@dataclass(frozen=True)
class SimulationConfig:
    """Everything that defines one simulated jump.

    Attributes:
        link: Link parameters, or None for the conventional robot (no link).
        activation: Activation instant of the link.
        actuators: Motors and gears per joint.
        controller: Gains of the squat-jump controller.
        squat: Start posture.
        control_rate_Hz: Controller rate [Hz] (≥ 1000).
        substeps: RK4 steps per control period.
        max_time_s: Simulated time limit [s].
        friction_coefficient: Static friction coefficient μ at the toe, for the no-slip check.
        urdf_path: Robot URDF (None: the shipped one).
    """

    link: LinkParams | None = field(default_factory=LinkParams)
    activation: Activation = field(default_factory=Activation)
    actuators: ActuatorSet = field(default_factory=ActuatorSet)
    controller: JumpControllerParams = field(default_factory=JumpControllerParams)
    squat: SquatSpec = field(default_factory=SquatSpec)
    control_rate_Hz: float = 1000.0
    substeps: int = 4
    max_time_s: float = 2.0
    friction_coefficient: float = 0.8
    urdf_path: str | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.control_rate_Hz) and self.control_rate_Hz >= 1000):
            raise ParameterError("control_rate_Hz", self.control_rate_Hz, "must be >= 1000")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ParameterError("substeps", self.substeps, "must be an integer >= 1")
        if not (math.isfinite(self.max_time_s) and self.max_time_s > 0):
            raise ParameterError("max_time_s", self.max_time_s, "must be > 0")
        if not (math.isfinite(self.friction_coefficient) and self.friction_coefficient > 0):
            raise ParameterError("friction_coefficient", self.friction_coefficient, "must be > 0")


@dataclass
class SimulationResult:
    """Time series (air coordinates) and the summary of one run.

    ``arrays`` holds, per control tick: ``t`` [s], ``q``/``v`` (toe x, toe z, pitch, ankle, knee,
    hip) [m, rad, m/s, rad/s], ``tau`` (ankle, knee, hip) [N·m], ``tau_cmd``, ``saturated``,
    ``phase`` (:class:`~jumpctl.model.leg.Contact` codes: 0 flat foot, 1 toe pivot, 2 flight,
    3 landed), ``mode`` (0 push, 1 brake, 2 flight), ``link_force_N``, ``link_length_m``,
    ``link_generalized_force_Nm`` (ankle, knee, hip), ``com_position``/``com_velocity`` (x, z),
    ``grf`` (Fx, Fz) [N], ``cop_x_m``, ``com_height_ref_m``.
    """

    arrays: dict[str, np.ndarray]
    summary: dict


#: The log channels of every scenario (see :class:`SimulationResult`).
LOG_KEYS = (
    "t",
    "q",
    "v",
    "tau",
    "tau_cmd",
    "saturated",
    "phase",
    "mode",
    "link_force_N",
    "link_length_m",
    "link_generalized_force_Nm",
    "com_position",
    "com_velocity",
    "grf",
    "cop_x_m",
    "com_height_ref_m",
)


def simulate(
    config: SimulationConfig | None = None, leg: LegModel | None = None
) -> SimulationResult:
    """Simulate one squat jump from the squat start until the landing impact.

    If ``config.controller.push_duration_s`` is None, the shortest push-off duration the
    actuators allow is searched first (:func:`find_push_duration`).

    Args:
        config: Run parameters (defaults: the chapter's robot with the link).
        leg: A prebuilt leg model (must carry the armature of ``config.actuators``); built
            from ``config.urdf_path`` when omitted.

    Raises:
        ParameterError: bad configuration, or the activation instant is after take-off.
        SimulationError: the state became non-finite.
    """
    cfg = config or SimulationConfig()
    if leg is None:
        leg = LegModel(cfg.urdf_path, armature_kg_m2=cfg.actuators.armature())
    search = None
    if cfg.controller.push_duration_s is None:
        duration, search = find_push_duration(cfg, leg)
        cfg = replace(cfg, controller=replace(cfg.controller, push_duration_s=duration))
    log, ev, diag = _run(cfg, leg, stop_at_takeoff=False)
    summary = _summary(leg, cfg, log, ev, diag)
    summary["push_duration_search"] = search
    return SimulationResult({k: np.asarray(val) for k, val in log.items()}, summary)


def find_push_duration(
    cfg: SimulationConfig,
    leg: LegModel,
    bounds_s: tuple[float, float] = (0.08, 1.0),
    tol_s: float = 0.002,
    torque_tolerance: float = 0.02,
    tracking_tolerance_m: float = 0.01,
) -> tuple[float, dict]:
    """Shortest push-off duration whose push-off the actuators and the foot can carry out.

    A duration is feasible when, during push-off, the commanded torques never exceed the
    available ones by more than ``torque_tolerance`` × stall torque, the centre of pressure
    stays within the foot, the COM follows its height reference within ``tracking_tolerance_m``
    (an underactuated leg that cannot hold itself up fails here) and the feet do not leave the
    ground before the profile has ended.
    Bisection on [``bounds_s``] to ``tol_s``; each trial is a simulation up to take-off.

    Returns:
        The duration [s] and a record of the search (trials, bound hit).
    """
    lo, hi = bounds_s
    trials = []

    def feasible(T: float) -> bool:
        c = replace(cfg, controller=replace(cfg.controller, push_duration_s=T))
        try:
            _, _, diag = _run(c, leg, stop_at_takeoff=True)
        except ParameterError:
            raise
        stall = max(a.stall_torque_Nm for a in cfg.actuators.joints.values() if a is not None)
        ok = (
            diag["max_torque_excess_Nm"] <= torque_tolerance * stall
            and diag["cop_violation_m"] <= 1e-3
            and diag["heel_strikes"] == 0
            and diag["max_com_tracking_error_m"] <= tracking_tolerance_m
            and not diag["premature_takeoff"]
        )
        trials.append(
            {
                "push_duration_s": T,
                "feasible": ok,
                "max_torque_excess_Nm": diag["max_torque_excess_Nm"],
                "cop_violation_m": diag["cop_violation_m"],
            }
        )
        return ok

    # walk down a coarse grid of durations while they stay feasible, then bisect the gap
    # between the fastest feasible and the next (infeasible) one
    grid = [d for d in np.geomspace(hi, lo, 9)]
    best = None
    for i, d in enumerate(grid):
        if feasible(float(d)):
            best = i
        elif best is not None:
            break
    if best is None:
        stalls = {
            n: (round(a.stall_torque_Nm, 3) if a is not None else 0.0)
            for n, a in cfg.actuators.joints.items()
        }
        raise ParameterError(
            "joint stall torques [N m]",
            stalls,
            f"no push-off between {lo:.2f} s and {hi:.2f} s is feasible (torques within the "
            "limits, centre of pressure on the foot, COM on its reference until the end): the "
            "robot cannot jump with these actuators",
        )
    if best == len(grid) - 1:
        return float(grid[-1]), {"trials": trials, "at_lower_bound": True}
    hi, lo = float(grid[best]), float(grid[best + 1])
    while hi - lo > tol_s:
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return hi, {"trials": trials, "at_lower_bound": False}


def simulate_with_controller(
    cfg: SimulationConfig, leg: LegModel, controller, q_start: np.ndarray | None = None
) -> SimulationResult:
    """Simulate from a flat-foot start at rest with any controller (e.g. a trajectory tracker).

    Args:
        cfg: Run parameters (``cfg.controller`` is ignored).
        leg: Leg model carrying the actuators' armature.
        controller: Object with ``step(contact, q, v, known_force, time_s) -> ControlOutput``.
        q_start: Flat-foot start posture (ankle, knee, hip) [rad]; default: ``cfg.squat``.
    """
    log, ev, diag = _run(cfg, leg, stop_at_takeoff=False, controller=controller, q_start=q_start)
    return SimulationResult(
        {k: np.asarray(val) for k, val in log.items()},
        _summary(leg, cfg, log, ev, diag, strict_activation=False),
    )


class MotorScenario(Scenario):
    """A leg driven by motors through any controller: ABA with the link as the known force.

    Shared by the robot's push-off and the landing. The controller is called as
    ``step(contact, q, v, known_force, time_s)``; its torques are saturated on the actuators'
    torque–speed lines.
    """

    def __init__(self, leg: LegModel, plant: Plant, actuators: ActuatorSet, controller, dt, n):
        self.leg, self.plant, self.actuators, self.controller = leg, plant, actuators, controller
        self.dt, self.substeps = dt, n
        self.log = Log(LOG_KEYS)

    def control(self, s: HybridState) -> Step:
        """Controller, saturation, ABA and the ground wrench at ``s``."""
        contact, q, v = s.contact, s.q, s.v
        nb = _N_BASE[contact]
        ls = self.plant.link_state(contact, q, v)
        known = ls.generalized_force
        out = self.controller.step(contact, q, v, known, s.t)
        tau, sat = self.actuators.saturate(out.tau_Nm, v[nb:])
        return self._dynamics(s, Step(out, tau, sat, tau, known, ls))

    def with_torques(self, s: HybridState, step: Step, other: Step) -> Step:
        """``step`` with ``other``'s controller output and torques."""
        return self._dynamics(
            s, Step(other.out, other.tau, other.sat, other.tau, step.known, step.ls)
        )

    def _dynamics(self, s: HybridState, st: Step) -> Step:
        leg, contact = self.leg, s.contact
        gen = st.known.copy()
        gen[_N_BASE[contact] :] += st.tau
        st.a = pin.aba(leg.models[contact], leg.datas[contact], s.q, s.v, gen).copy()
        st.wrench = ground_wrench(leg, contact, s.q, s.v, st.a, s.toe, st.known)
        return st

    def record(self, s: HybridState, step: Step) -> bool:
        """Log the tick in air coordinates."""
        leg, w, ls, out = self.leg, step.wrench, step.ls, step.out
        q6, v6 = leg.to_air(s.contact, s.q, s.v, s.toe)
        com, vcom, _, _ = com_state(leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT], q6, v6)
        # the row's arrays are the tick's own (fresh every tick): no copies
        self.log.append(
            t=s.t,
            q=q6,
            v=v6,
            tau=step.tau,
            tau_cmd=out.tau_Nm,
            saturated=step.sat,
            phase=int(s.contact),
            mode=int(out.mode),
            link_force_N=ls.tension_N,
            link_length_m=ls.length_m,
            link_generalized_force_Nm=ls.generalized_force[-3:],
            com_position=com[::2],
            com_velocity=vcom[::2],
            grf=w.force_N if s.contact != Contact.FLIGHT else _ZERO2,
            cop_x_m=w.cop_x_m,
            com_height_ref_m=out.com_height_ref_m,
        )
        return self.end_of_tick(s, v6)

    def end_of_tick(self, s: HybridState, v6: np.ndarray) -> bool:
        """The scenario's end after the tick's row (none here)."""
        return False

    def contact_diagnostics(self) -> tuple[float, float]:
        """(max friction ratio, max COP outside the flat foot [m]) over the logged stance."""
        a = self.log
        phase, grf = np.asarray(a["phase"]), np.asarray(a["grf"]).reshape(-1, 2)
        weight = self.leg.mass_kg * self.leg.gravity_mps2
        cop, toe_x = np.asarray(a["cop_x_m"]), np.asarray(a["q"]).reshape(-1, 6)[:, 0]
        heel_x = float(self.leg.heel_in_foot[0])
        return (
            max_friction_ratio(phase, grf, weight),
            max_cop_outside_support_m(phase, grf, cop, toe_x, heel_x, weight),
        )


class _PushOff(MotorScenario):
    """The robot's squat jump: flat foot → toe pivot → flight → landing impact (run ends)."""

    def __init__(self, cfg: SimulationConfig, leg, controller, stop_at_takeoff: bool):
        super().__init__(
            leg,
            Plant(leg, cfg.link),
            cfg.actuators,
            controller,
            1.0 / cfg.control_rate_Hz,
            cfg.substeps,
        )
        self.cfg, self.stop_at_takeoff = cfg, stop_at_takeoff
        self.ev = {
            "activation_time_s": None,
            "activation_knee_angle_rad": None,
            "takeoff": None,
            "heel_off_time_s": None,
            "landing": None,
            "heel_strikes": 0,
        }
        self.activation = hybrid.LinkActivation()
        self.events = (hybrid.HeelOff(), hybrid.TakeOff(), hybrid.HeelStrike())
        self.touchdown = hybrid.Touchdown(tol_s=1e-9)

    def activation_due(self, s: HybridState) -> bool:
        """At the activation time, or once the knee has flexed to the activation angle."""
        act, knee = self.cfg.activation, s.q[self.leg.n_base(s.contact) + 1]
        return (act.time_s is not None and s.t >= act.time_s - 1e-12) or (
            act.knee_angle_rad is not None and knee <= act.knee_angle_rad
        )

    def on_takeoff(self, s: HybridState, step: Step) -> Flow:
        """Record the take-off state; stop there for a push-duration trial."""
        air, d = self.leg.models[Contact.FLIGHT], self.leg.datas[Contact.FLIGHT]
        com, vcom, _, _ = com_state(air, d, s.q, s.v)
        self.ev["takeoff"] = {
            "t": s.t,
            "com": com[[0, 2]].copy(),
            "vcom": vcom[[0, 2]].copy(),
            "mode": int(step.out.mode),
        }
        return Flow.STOP if self.stop_at_takeoff else Flow.RECHECK

    def on_heel_strike(self, s: HybridState, impact: dict) -> None:
        """Count it."""
        self.ev["heel_strikes"] += 1

    def touchdown_armed(self, s: HybridState) -> bool:
        """Only after two control periods in the air."""
        return (s.t - self.ev["takeoff"]["t"]) > 2 * self.dt

    def on_touchdown(self, s: HybridState, step: Step, hit) -> Flow:
        """Apply the impact of eqs. (18)–(19) at the first point down, log it, end the run."""
        hi, qc, vc, toe_z, heel_z = hit
        point = "toe" if toe_z <= heel_z else "heel"
        v_after = touchdown_impact(self.leg, qc, vc, point)["v6"]
        air, d = self.leg.models[Contact.FLIGHT], self.leg.datas[Contact.FLIGHT]
        com, vcom, _, _ = com_state(air, d, qc, v_after)
        log = self.log
        log.append(
            t=s.t + hi,
            q=qc.copy(),
            v=v_after.copy(),
            tau=np.zeros(3),
            tau_cmd=np.zeros(3),
            saturated=np.zeros(3, bool),
            phase=int(Contact.LANDED),
            mode=int(Mode.FLIGHT),
            link_force_N=0.0,
            link_length_m=log["link_length_m"][-1],
            link_generalized_force_Nm=np.zeros(3),
            com_position=com[[0, 2]].copy(),
            com_velocity=vcom[[0, 2]].copy(),
            grf=np.zeros(2),
            cop_x_m=float("nan"),
            com_height_ref_m=float("nan"),
        )
        self.ev["landing"] = {
            "t": s.t + hi,
            "point": point,
            "v_before": vc.copy(),
            "v_after": v_after,
        }
        return Flow.STOP


def _run(
    cfg: SimulationConfig,
    leg: LegModel,
    stop_at_takeoff: bool,
    controller=None,
    q_start: np.ndarray | None = None,
) -> tuple[dict, dict, dict]:
    """One simulation on the hybrid loop; returns (log, events, diagnostics)."""
    q = squat_posture(leg, cfg.squat) if q_start is None else np.asarray(q_start, float).copy()
    if controller is None:
        stall = cfg.actuators.stall_torques_Nm.tolist()
        controller = SquatJumpController(
            leg,
            cfg.actuators.actuated_mask,
            q,
            cfg.controller,
            stop_accel=joint_stop_deceleration(leg, stall),
        )
    sc = _PushOff(cfg, leg, controller, stop_at_takeoff)
    state = HybridState(0.0, Contact.FLAT_FOOT, q, np.zeros(3), np.zeros(2))
    hybrid.run(sc, state, 0, int(round(cfg.max_time_s / sc.dt)))
    ev, log = sc.ev, sc.log
    friction, cop = sc.contact_diagnostics()
    torque_excess, tracking_error = max_push_off_deviation(log)
    diag = {
        "friction_ratio_max": friction,
        "cop_violation_m": cop,
        "max_torque_excess_Nm": torque_excess,
        "max_com_tracking_error_m": tracking_error,
        "heel_strikes": ev["heel_strikes"],
        # the feet left the ground while the push-off profile was still pushing
        "premature_takeoff": bool(
            ev["takeoff"] is not None
            and cfg.controller.push_duration_s is not None
            and ev["takeoff"]["t"] < float(cfg.controller.push_duration_s) - 1.5 * sc.dt
        ),
    }
    return log, ev, diag


def locate_touchdown(
    leg: LegModel, plant: Plant, q, v, tau, h: float, substeps: int, tol_s: float = 1e-9
):
    """First toe/heel contact inside a control period, by bisection.

    :func:`jumpctl.sim.hybrid.locate_touchdown` with the plant's flight dynamics under the joint
    torques ``tau`` [N·m]; ``h`` is the RK4 step [s].
    """

    def integrate(qq, vv, hh, n):
        return plant.rk4(Contact.FLIGHT, qq, vv, tau, hh, n)

    return hybrid.locate_touchdown(leg, integrate, q, v, h, substeps, tol_s)
