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
from jumpctl.exceptions import ParameterError, SimulationError
from jumpctl.model.actuators import ActuatorSet
from jumpctl.model.dynamics import com_state, ground_wrench, joint_stop_deceleration
from jumpctl.model.impact import heel_strike, impact_velocity_change
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.link import Activation, LinkParams
from jumpctl.model.posture import SquatSpec, squat_posture
from jumpctl.sim.plant import Plant
from jumpctl.sim.summary import summarize as _summary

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


_LOG_KEYS = (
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


def _contact_point_height(leg: LegModel, q6: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Heights of toe and heel [m], and the heel position (x, z)."""
    air, d = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    pin.framesForwardKinematics(air, d, q6)
    heel = d.oMf[leg.frames[Contact.FLIGHT].heel].translation
    return float(q6[1]), float(heel[2]), heel[[0, 2]].copy()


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


def _run(
    cfg: SimulationConfig,
    leg: LegModel,
    stop_at_takeoff: bool,
    controller=None,
    q_start: np.ndarray | None = None,
) -> tuple[dict, dict, dict]:
    """One simulation; returns (log, events, diagnostics)."""
    plant = Plant(leg, cfg.link)
    q = squat_posture(leg, cfg.squat) if q_start is None else np.asarray(q_start, float).copy()
    if controller is None:
        stall = [a.stall_torque_Nm if a is not None else 0.0 for a in cfg.actuators.joints.values()]
        controller = SquatJumpController(
            leg,
            cfg.actuators.actuated_mask,
            q,
            cfg.controller,
            stop_accel=joint_stop_deceleration(leg, stall),
        )
    ctrl = controller
    dt = 1.0 / cfg.control_rate_Hz
    h = dt / cfg.substeps
    g = leg.gravity_mps2
    heel_x = float(leg.heel_in_foot[0])

    contact = Contact.FLAT_FOOT
    v = np.zeros(3)
    toe = np.zeros(2)
    log: dict[str, list] = {k: [] for k in _LOG_KEYS}
    ev: dict = {
        "activation_time_s": None,
        "activation_knee_angle_rad": None,
        "takeoff": None,
        "heel_off_time_s": None,
        "landing": None,
        "heel_strikes": 0,
    }
    friction_ratio_max = 0.0
    cop_violation = 0.0
    torque_excess = 0.0
    tracking_error = 0.0
    n_ticks = int(round(cfg.max_time_s / dt))
    t = 0.0
    for k in range(n_ticks + 1):
        t = k * dt
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise SimulationError("state is not finite (NaN or inf)", t)
        for _ in range(4):  # re-evaluate after a phase switch at the same instant
            nb = leg.n_base(contact)
            qj, vj = q[nb:], v[nb:]
            if (
                cfg.link is not None
                and plant.rest_length_m is None
                and ev["takeoff"] is None
                and contact != Contact.FLIGHT
            ):
                act = cfg.activation
                due = (act.time_s is not None and t >= act.time_s - 1e-12) or (
                    act.knee_angle_rad is not None and qj[1] <= act.knee_angle_rad
                )
                if due:
                    plant.rest_length_m = plant.link_state(contact, q, v).length_m
                    ev["activation_time_s"] = t
                    ev["activation_knee_angle_rad"] = float(qj[1])
            ls = plant.link_state(contact, q, v)
            Q = ls.generalized_force
            out = ctrl.step(contact, q, v, Q, t)
            tau, sat = cfg.actuators.saturate(out.tau_Nm, vj)
            a = pin.aba(
                leg.models[contact],
                leg.datas[contact],
                q,
                v,
                np.concatenate([np.zeros(nb), tau]) + Q,
            ).copy()
            w = ground_wrench(leg, contact, q, v, a, toe, Q)
            fx, fz = w.force_N
            # heel-off first: a flat-foot model that would need the heel pulled down can show
            # a spurious negative Fz; on the toe the normal force is evaluated again
            if contact == Contact.FLAT_FOOT and w.moment_toe_Nm < 0.0:
                q = np.concatenate([[0.0], q])
                v = np.concatenate([[0.0], v])
                contact = Contact.TOE_PIVOT
                if ev["heel_off_time_s"] is None:
                    ev["heel_off_time_s"] = t
                continue
            if contact in (Contact.FLAT_FOOT, Contact.TOE_PIVOT) and fz <= 0.0:
                q, v = leg.to_air(contact, q, v, toe)
                contact = Contact.FLIGHT
                com, vcom, _, _ = com_state(leg.models[contact], leg.datas[contact], q, v)
                ev["takeoff"] = {
                    "t": t,
                    "com": com[[0, 2]].copy(),
                    "vcom": vcom[[0, 2]].copy(),
                    "mode": int(out.mode),
                }
                plant.rest_length_m = None  # link released right after take-off
                if stop_at_takeoff:
                    break
                continue
            if contact == Contact.TOE_PIVOT and q[0] < 0.0 and v[0] < 0.0:
                q, v = q[1:].copy(), heel_strike(leg, q, v)["v3"]  # pitch exactly 0 again
                contact = Contact.FLAT_FOOT
                ev["heel_strikes"] += 1
                continue
            break
        if stop_at_takeoff and contact == Contact.FLIGHT:
            break
        if out.mode == Mode.PUSH and contact != Contact.FLIGHT:
            torque_excess = max(torque_excess, float(np.abs(out.tau_Nm - tau).max()))
        if contact != Contact.FLIGHT and fz > 0.05 * leg.mass_kg * g:
            friction_ratio_max = max(friction_ratio_max, abs(fx) / fz)
            if contact == Contact.FLAT_FOOT:
                span = -heel_x
                d = toe[0] - w.cop_x_m  # distance of the COP behind the toe
                cop_violation = max(cop_violation, d - span, -d)
        q6, v6 = leg.to_air(contact, q, v, toe)
        com, vcom, _, _ = com_state(leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT], q6, v6)
        if out.mode == Mode.PUSH and contact != Contact.FLIGHT:
            tracking_error = max(tracking_error, abs(out.com_height_ref_m - com[2]))
        _append(
            log,
            t,
            q6,
            v6,
            tau,
            out,
            sat,
            contact,
            ls,
            com,
            vcom,
            w.force_N if contact != Contact.FLIGHT else np.zeros(2),
            w.cop_x_m,
        )
        if k == n_ticks:
            break
        qn, vn = plant.rk4(contact, q, v, tau, h, cfg.substeps)
        if contact == Contact.FLIGHT:
            toe_z, heel_z, _ = _contact_point_height(leg, qn)
            if min(toe_z, heel_z) <= 0.0 and (t - ev["takeoff"]["t"]) > 2 * dt:
                ev["landing"] = _land(leg, plant, q, v, tau, t, h, cfg.substeps, log)
                break
        q, v = qn, vn
    diag = {
        "friction_ratio_max": friction_ratio_max,
        "cop_violation_m": max(cop_violation, 0.0),
        "max_torque_excess_Nm": torque_excess,
        "max_com_tracking_error_m": tracking_error,
        "heel_strikes": ev["heel_strikes"],
        # the feet left the ground while the push-off profile was still pushing
        "premature_takeoff": bool(
            ev["takeoff"] is not None
            and cfg.controller.push_duration_s is not None
            and ev["takeoff"]["t"] < float(cfg.controller.push_duration_s) - 1.5 * dt
        ),
    }
    return log, ev, diag


def _append(log, t, q6, v6, tau, out, sat, contact, ls, com, vcom, grf, cop) -> None:
    log["t"].append(t)
    log["q"].append(q6.copy())
    log["v"].append(v6.copy())
    log["tau"].append(tau.copy())
    log["tau_cmd"].append(out.tau_Nm.copy())
    log["saturated"].append(sat.copy())
    log["phase"].append(int(contact))
    log["mode"].append(int(out.mode))
    log["link_force_N"].append(ls.tension_N)
    log["link_length_m"].append(ls.length_m)
    log["link_generalized_force_Nm"].append(ls.generalized_force[-3:].copy())
    log["com_position"].append(com[[0, 2]].copy())
    log["com_velocity"].append(vcom[[0, 2]].copy())
    log["grf"].append(np.asarray(grf, float).copy())
    log["cop_x_m"].append(cop)
    log["com_height_ref_m"].append(out.com_height_ref_m)


def locate_touchdown(
    leg: LegModel, plant: Plant, q, v, tau, h: float, substeps: int, tol_s: float = 1e-9
):
    """First toe/heel contact inside a control period of ``substeps`` × ``h``, by bisection.

    Returns:
        (dt, q, v, toe_z, heel_z): time from the period's start [s], the air state there and
        the heights of toe and heel [m].
    """
    lo, hi = 0.0, h * substeps
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        qm, _ = plant.rk4(Contact.FLIGHT, q, v, tau, mid / substeps, substeps)
        toe_z, heel_z, _ = _contact_point_height(leg, qm)
        if min(toe_z, heel_z) > 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo < tol_s:
            break
    qc, vc = plant.rk4(Contact.FLIGHT, q, v, tau, hi / substeps, substeps)
    toe_z, heel_z, _ = _contact_point_height(leg, qc)
    return hi, qc, vc, toe_z, heel_z


def _land(leg, plant, q, v, tau, t, h, substeps, log) -> dict:
    """Locate the touchdown inside the last control period, apply eqs. (18)-(19), log it."""
    hi, qc, vc, toe_z, heel_z = locate_touchdown(leg, plant, q, v, tau, h, substeps)
    air, d = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    point = "toe" if toe_z <= heel_z else "heel"
    fid = leg.frames[Contact.FLIGHT].toe if point == "toe" else leg.frames[Contact.FLIGHT].heel
    pin.computeJointJacobians(air, d, qc)
    S = pin.getFrameJacobian(air, d, fid, pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
    H = pin.crba(air, d, qc)
    H = np.triu(H) + np.triu(H, 1).T
    v_before = vc.copy()
    v_after = vc + impact_velocity_change(H, S, -S @ vc)
    com, vcom, _, _ = com_state(air, d, qc, v_after)
    log["t"].append(t + hi)
    log["q"].append(qc.copy())
    log["v"].append(v_after.copy())
    for key, val in (
        ("tau", np.zeros(3)),
        ("tau_cmd", np.zeros(3)),
        ("saturated", np.zeros(3, bool)),
        ("link_generalized_force_Nm", np.zeros(3)),
        ("com_position", com[[0, 2]].copy()),
        ("com_velocity", vcom[[0, 2]].copy()),
        ("grf", np.zeros(2)),
    ):
        log[key].append(val)
    log["phase"].append(int(Contact.LANDED))
    log["mode"].append(int(Mode.FLIGHT))
    log["link_force_N"].append(0.0)
    log["link_length_m"].append(log["link_length_m"][-1])
    log["cop_x_m"].append(float("nan"))
    log["com_height_ref_m"].append(float("nan"))
    return {"t": t + hi, "point": point, "v_before": v_before, "v_after": v_after}
