"""Simulation of the human countermovement jump of §2 (Fig. 3): the biorobotic model.

The subject-scaled model (:mod:`jumpctl.model.human`) is driven by the COG controller of
eqs. (5)–(14) (:mod:`jumpctl.control.cog`) along a desired COG height above the ankle y_TA^d(t); the
biarticular link (gastrocnemius in series with the Achilles tendon) engages at the activation
instant with its rest length set to |BC| then (eq. 1) and stays engaged until take-off. The
passive joint springs act throughout. Muscle torques are not bounded (the chapter's model has
no muscle dynamics; the torques of eq. 14 are what the muscles must supply).

Phases: on the toes with the foot held at its angle until activation (the chapter's virtual
toe joint, eq. 8); afterwards the foot turns freely about the toe (a heel strike puts it flat
on the ground, where it stays until the ground would have to pull the heel down); take-off
when the vertical ground force reaches zero. The jump height is the ballistic rise of the COG
above its height in the start posture, ``z_to + ż_to²/2g − z_start``, which is what the force
plate measures (eq. 15). The flight is simulated until the apex for the viewer, with the joints
held at their take-off angles by a PD law.

A start in the fully erect posture would make eq. (10) singular (at straight knee and hip the
COG height does not depend on the knee to first order), so the jump starts slightly flexed
(``StartPosture``), with the COG above the toe (eq. 5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from jumpctl.control.cog import CogController, CogControllerParams, Trajectory1D
from jumpctl.exceptions import ParameterError, SimulationError
from jumpctl.model.dynamics import com_state, ground_wrench
from jumpctl.model.human import PASSIVE_SPRINGS, HumanLink, HumanSubject, passive_moments
from jumpctl.model.human_leg import human_leg
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.link import Activation
from jumpctl.sim import hybrid
from jumpctl.sim.human_start import (
    CmjProfile,
    SampledTrajectory,
    StartPosture,
    start_com_above_ankle,
    start_posture,
)
from jumpctl.sim.hybrid import Flow, HybridState, Log, Scenario, Step
from jumpctl.sim.plant import Plant
from jumpctl.sim.robot import LOG_KEYS, SimulationResult
from jumpctl.sim.summary import (
    ballistic_flight,
    joint_power_W,
    max_abs_torque_Nm,
    net_work_J,
    positive_work_J,
    require_engaged,
    stance_mask,
)

__all__ = [
    "SampledTrajectory",
    "start_com_above_ankle",
    "CmjProfile",
    "StartPosture",
    "HumanJumpConfig",
    "human_leg",
    "start_posture",
    "simulate_human",
    "HumanPrefix",
    "human_prefix",
]


@dataclass(frozen=True)
class HumanJumpConfig:
    """One simulated human jump.

    Attributes:
        subject: Stature, mass, sex.
        link: Gastrocnemius–Achilles link, or None (no link).
        activation: Activation instant: a time [s], or a knee flexion the knee extends back
            through after the countermovement has taken it deeper.
        profile: Desired COG motion of a virtual subject (ignored if ``y_ta_ref`` is given).
        y_ta_ref: A desired COG height above the ankle, ``f(t) -> (y, ẏ, ÿ)`` (e.g. measured).
        start: Start posture.
        controller: Gains and the knee–hip ratio n.
        passive_joints: Whether the passive joint springs act.
        control_rate_Hz: Control rate [Hz].
        substeps: RK4 steps per control period.
        max_time_s: Time limit [s].
        simulate_flight: Continue after take-off until the apex (for viewing).
    """

    subject: HumanSubject = field(default_factory=HumanSubject)
    link: HumanLink | None = field(default_factory=HumanLink)
    activation: Activation = field(
        default_factory=lambda: Activation(time_s=0.7, knee_angle_rad=None)
    )
    profile: CmjProfile = field(default_factory=CmjProfile)
    y_ta_ref: Trajectory1D | None = None
    start: StartPosture = field(default_factory=StartPosture)
    controller: CogControllerParams = field(default_factory=CogControllerParams)
    passive_joints: bool = True
    control_rate_Hz: float = 1000.0
    substeps: int = 4
    max_time_s: float = 3.0
    simulate_flight: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.control_rate_Hz) and self.control_rate_Hz >= 200):
            raise ParameterError("control_rate_Hz", self.control_rate_Hz, "must be >= 200")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ParameterError("substeps", self.substeps, "must be an integer >= 1")
        if not (math.isfinite(self.max_time_s) and self.max_time_s > 0):
            raise ParameterError("max_time_s", self.max_time_s, "must be > 0")


_LEGS = 2  # the model is both legs; passive_moments' default


class _HumanPlant(Plant):
    """The robot's plant (link included) plus the passive joint springs as known forces.

    The control force here spans every DOF (the virtual toe torque before activation).
    """

    def __init__(self, leg: LegModel, cfg: HumanJumpConfig) -> None:
        super().__init__(leg, cfg.link.link_params() if cfg.link is not None else None)
        self.passive = cfg.passive_joints

    def known_force(self, contact: Contact, q, v) -> tuple[np.ndarray, object, np.ndarray]:
        nb = self.leg.n_base(contact)
        ls = self.link_state(contact, q, v)
        pas = passive_moments(q[nb:]) if self.passive else np.zeros(3)
        Q = ls.generalized_force.copy()
        Q[nb:] += pas
        return Q, ls, pas

    def acceleration(self, contact: Contact, q, v, tau) -> np.ndarray:
        """q̈ for the generalised control force ``tau`` (size nv: root torque + muscles)."""
        Q, _, _ = self.known_force(contact, q, v)
        Q += tau
        return pin.aba(self.leg.models[contact], self.leg.datas[contact], q, v, Q).copy()

    def derivative(self, contact: Contact, tau):
        """ẋ of the stacked state with the generalised control force ``tau`` (size nv) held."""
        model, data = self.leg.models[contact], self.leg.datas[contact]
        nv, nb, passive = model.nv, self.leg.n_base(contact), self.passive
        aba = pin.aba
        tau_list = np.asarray(tau, float).tolist()
        # the springs of passive_moments (both legs: its default), called one by one on floats
        springs = [(nb + i, sp.moment) for i, sp in enumerate(PASSIVE_SPRINGS.values())]
        link_force = self.link_force

        def xdot(x: np.ndarray, out: np.ndarray) -> np.ndarray:
            q, v = x[:nv], x[nv:]
            # link + passive springs + control, summed in that order (as known_force does)
            Q = link_force(contact, q, v)
            f = [0.0] * nv if Q is None else Q.tolist()
            if passive:
                ql = q.tolist()
                for i, moment in springs:
                    f[i] = f[i] + _LEGS * moment(ql[i])
            gen = np.array([a + b for a, b in zip(f, tau_list, strict=True)])
            out[:nv] = v
            out[nv:] = aba(model, data, q, v, gen)
            return out

        return xdot


_KEYS = LOG_KEYS + ("passive_moment_Nm", "y_ta_m", "y_ta_ref_m")


@dataclass
class HumanPrefix:
    """The part of a run before any activation, shared by every activation instant.

    ``states[k]`` is the toe-pivot state (q, v) at tick k, ``log`` the log, ``toe_torques[k]``
    the virtual toe torque |Q₁| at tick k.
    """

    ticks: int
    states: list[tuple[np.ndarray, np.ndarray]]
    log: dict[str, list]
    toe_torques: list[float]


def _reference(leg: LegModel, cfg: HumanJumpConfig, q_toe: np.ndarray) -> Trajectory1D:
    if cfg.y_ta_ref is not None:
        return cfg.y_ta_ref
    return cfg.profile.trajectory(start_com_above_ankle(leg, q_toe))


def human_prefix(cfg: HumanJumpConfig, leg: LegModel | None = None) -> HumanPrefix:
    """Simulate with the link never activated, up to take-off, and keep every tick's state.

    A sweep over activation instants starts each case from this prefix
    (:func:`simulate_human` with ``prefix=``): before its activation a run is identical to it.
    """
    leg = leg or human_leg(cfg.subject)
    cfg_no = replace(cfg, link=None, simulate_flight=False)
    log, ev, states = _run(leg, cfg_no, keep_states=True)
    return HumanPrefix(len(states), states, log, ev["toe_torques"])


def simulate_human(
    cfg: HumanJumpConfig | None = None,
    leg: LegModel | None = None,
    prefix: HumanPrefix | None = None,
) -> SimulationResult:
    """Simulate one human jump (start posture → countermovement → push-off → apex).

    Args:
        cfg: Run parameters (default: the chapter's mean subject with the default link).
        leg: The subject's model (built from ``cfg.subject`` if omitted).
        prefix: A shared no-activation prefix of the same configuration (speeds up sweeps).

    Raises:
        ParameterError: bad configuration, or the link would engage after take-off.
        SimulationError: the state became non-finite or the COG left the model's reach.
    """
    cfg = cfg or HumanJumpConfig()
    leg = leg or human_leg(cfg.subject)
    log, ev, _ = _run(leg, cfg, keep_states=False, prefix=prefix)
    return SimulationResult({k: np.asarray(v) for k, v in log.items()}, _summary(leg, cfg, log, ev))


def _run(
    leg: LegModel,
    cfg: HumanJumpConfig,
    keep_states: bool,
    prefix: HumanPrefix | None = None,
):
    try:
        return _run_unguarded(leg, cfg, keep_states, prefix)
    except (ArithmeticError, np.linalg.LinAlgError) as exc:
        # a run that diverged (e.g. an exploding passive spring): a simulation failure
        raise SimulationError(f"the simulation diverged ({exc})") from exc


class _HumanJump(Scenario):
    """The human jump: COG controller, passive springs and link as known forces, apex end."""

    def __init__(self, leg: LegModel, cfg: HumanJumpConfig, keep_states: bool, ctrl) -> None:
        self.leg, self.cfg, self.keep_states, self.ctrl = leg, cfg, keep_states, ctrl
        self.plant = _HumanPlant(leg, cfg)
        self.dt, self.substeps = 1.0 / cfg.control_rate_Hz, cfg.substeps
        self.log = Log(_KEYS)
        self.ev = {
            "activation_time_s": None,
            "activation_knee_angle_rad": None,
            "heel_off_time_s": None,
            "takeoff": None,
            "apex_time_s": None,
            "heel_strikes": 0,
            "max_toe_torque_Nm": 0.0,
        }
        self.states: list = []
        self.toe_torques: list[float] = []
        self.knee_max = -math.inf
        self.hold = self.hold_inertia = np.zeros(3)
        self.activation = hybrid.LinkActivation()
        self.events = (hybrid.HeelOff(), hybrid.TakeOff(), hybrid.HeelStrike())

    def before_tick(self, s: HybridState) -> None:
        """Keep the stance state of every tick (a prefix for sweeps)."""
        if self.keep_states and s.contact != Contact.FLIGHT:
            self.states.append((s.q.copy(), s.v.copy()))

    def activation_due(self, s: HybridState) -> bool:
        """At the activation time, or when the knee extends back through the activation angle."""
        act = self.cfg.activation
        nb = self.leg.n_base(s.contact)
        qk, vk = s.q[nb + 1], s.v[nb + 1]
        self.knee_max = max(self.knee_max, qk)
        return (act.time_s is not None and s.t >= act.time_s - 1e-12) or (
            act.knee_angle_rad is not None
            and _extending_through(self.knee_max, qk, vk, act.knee_angle_rad)
        )

    def heel_strike_enabled(self, s: HybridState) -> bool:
        """Before activation the foot is held at its angle (the virtual toe joint)."""
        return self.plant.rest_length_m is not None

    def control(self, s: HybridState) -> Step:
        """COG controller in stance (PD hold of the take-off posture in flight)."""
        leg, contact, q, v = self.leg, s.contact, s.q, s.v
        nb = leg.n_base(contact)
        activated = self.plant.rest_length_m is not None
        Q, ls, pas = self.plant.known_force(contact, q, v)
        if contact == Contact.FLIGHT:
            # muscles hold the take-off posture: PD with a 20 rad/s bandwidth per joint
            tau_j = self.hold_inertia * (400.0 * (self.hold - q[3:]) - 40.0 * v[3:])
            tau = np.concatenate([np.zeros(3), tau_j])
            return Step(None, tau_j, None, tau, Q, ls, extra=pas)
        out = self.ctrl.step(contact, q, v, Q, s.t, activated)
        tau_j = out.tau_Nm
        tau = np.concatenate([[out.toe_torque_Nm] if nb else [], tau_j])
        a = pin.aba(leg.models[contact], leg.datas[contact], q, v, tau + Q).copy()
        w = ground_wrench(leg, contact, q, v, a, s.toe, Q)
        if not activated:
            self.ev["max_toe_torque_Nm"] = max(self.ev["max_toe_torque_Nm"], abs(out.toe_torque_Nm))
            self.toe_torques.append(abs(out.toe_torque_Nm))
        return Step(out, tau_j, None, tau, Q, ls, a, w, pas)

    def with_torques(self, s: HybridState, step: Step, other: Step) -> Step:
        """``step`` with ``other``'s muscle torques (the root torque of the flat foot is none)."""
        leg, contact = self.leg, s.contact
        nb = leg.n_base(contact)
        tau = np.concatenate([np.zeros(nb), other.tau])
        a = pin.aba(leg.models[contact], leg.datas[contact], s.q, s.v, tau + step.known).copy()
        w = ground_wrench(leg, contact, s.q, s.v, a, s.toe, step.known)
        return Step(other.out, other.tau, None, tau, step.known, step.ls, a, w, step.extra)

    def on_takeoff(self, s: HybridState, step: Step) -> Flow:
        """Record the take-off; the muscles then hold the take-off posture."""
        if self.keep_states:
            self.states.pop()
        leg = self.leg
        air, d = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
        com, vcom, _, _ = com_state(air, d, s.q, s.v)
        self.ev["takeoff"] = {"t": s.t, "com": com[[0, 2]].copy(), "vcom": vcom[[0, 2]].copy()}
        self.hold = s.q[3:].copy()
        Hf = pin.crba(air, d, s.q)
        self.hold_inertia = 1.0 / np.diag(np.linalg.inv(np.triu(Hf) + np.triu(Hf, 1).T))[3:]
        return Flow.RECHECK if self.cfg.simulate_flight else Flow.STOP

    def on_heel_strike(self, s: HybridState, impact: dict) -> None:
        """Count it."""
        self.ev["heel_strikes"] += 1

    def record(self, s: HybridState, step: Step) -> bool:
        """Log the tick; the run ends at the apex of the flight."""
        leg, out = self.leg, step.out
        q6, v6 = leg.to_air(s.contact, s.q, s.v, s.toe)
        if out is not None:  # in stance the controller has just evaluated the COM here
            com, vcom = out.com_m, out.vcom_mps
        else:
            air, d = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
            com, vcom, _, _ = com_state(air, d, q6, v6)
        apex = s.contact == Contact.FLIGHT and vcom[2] <= 0.0
        w = None if apex else step.wrench
        tau = np.asarray(step.tau, float)
        nan = float("nan")
        self.log.append(
            t=s.t,
            q=q6,
            v=v6,
            tau=tau.copy(),
            tau_cmd=tau.copy(),
            saturated=np.zeros(3, bool),
            phase=int(s.contact),
            mode=2 if s.contact == Contact.FLIGHT else 0,
            link_force_N=step.ls.tension_N,
            link_length_m=step.ls.length_m,
            link_generalized_force_Nm=step.ls.generalized_force[-3:].copy(),
            passive_moment_Nm=np.asarray(step.extra, float).copy(),
            com_position=com[[0, 2]].copy(),
            com_velocity=vcom[[0, 2]].copy(),
            grf=w.force_N.copy() if w is not None else np.zeros(2),
            cop_x_m=w.cop_x_m if w is not None else nan,
            com_height_ref_m=out.y_ta_ref_m + out.ankle_height_m if out is not None else nan,
            y_ta_m=out.y_ta_m if out is not None else nan,
            y_ta_ref_m=out.y_ta_ref_m if out is not None else nan,
        )
        if apex:
            self.ev["apex_time_s"] = s.t
        return apex


def _run_unguarded(
    leg: LegModel,
    cfg: HumanJumpConfig,
    keep_states: bool,
    prefix: HumanPrefix | None,
):
    q0 = start_posture(leg, cfg.start)
    pitch0 = cfg.start.foot_pitch_rad
    ref = _reference(leg, cfg, np.concatenate([[pitch0], q0]))
    sc = _HumanJump(leg, cfg, keep_states, CogController(leg, ref, cfg.controller, q0, pitch0))
    sc.ev["q_start"] = q0
    q, v = np.concatenate([[pitch0], q0]), np.zeros(4)
    k0 = 0
    if prefix is not None and cfg.link is not None:
        # start at the last prefix tick before activation (identical up to there)
        k_act = _activation_tick(prefix, cfg.activation, sc.dt)
        if k_act is not None and k_act > 0:
            k0 = k_act
            q, v = (x.copy() for x in prefix.states[k0])
            for key in _KEYS:
                sc.log[key] = list(prefix.log[key][:k0])
            sc.ev["max_toe_torque_Nm"] = max(prefix.toe_torques[:k0], default=0.0)
            sc.knee_max = max(st[0][2] for st in prefix.states[: k0 + 1])
    state = HybridState(0.0, Contact.TOE_PIVOT, q, v, np.zeros(2))
    hybrid.run(sc, state, k0, int(round(cfg.max_time_s / sc.dt)))
    sc.ev["toe_torques"] = sc.toe_torques
    return sc.log, sc.ev, sc.states


def _activation_tick(prefix: HumanPrefix, act: Activation, dt: float) -> int | None:
    """First prefix tick at which a run with this activation would activate."""
    if act.time_s is not None:
        k = int(math.ceil(act.time_s / dt - 1e-9))
        return k if k < prefix.ticks else None
    knee_max = -math.inf
    for k, (q, v) in enumerate(prefix.states):
        knee_max = max(knee_max, q[2])
        if _extending_through(knee_max, q[2], v[2], act.knee_angle_rad):
            return k
    return None


def _extending_through(knee_max: float, knee: float, knee_rate: float, angle: float) -> bool:
    """The knee, after flexing beyond ``angle``, extends back through it [rad]."""
    return knee_max > angle and knee_rate < 0 and knee <= angle


def _summary(leg: LegModel, cfg: HumanJumpConfig, log: dict, ev: dict) -> dict:
    t = np.asarray(log["t"])
    v = np.asarray(log["v"])
    tau = np.asarray(log["tau"])
    com = np.asarray(log["com_position"])
    phase = np.asarray(log["phase"])
    g = leg.gravity_mps2
    to = ev["takeoff"]
    if cfg.link is not None:
        require_engaged(cfg.activation, ev["activation_time_s"], to)
    z0 = float(com[0, 1])
    if to is not None:
        z_to, vz = float(to["com"][1]), float(to["vcom"][1])
        flight_h, apex = ballistic_flight(z_to, vz, g)
    else:
        z_to = vz = flight_h = apex = None
    stance = stance_mask(phase)
    link_work = net_work_J(joint_power_W(np.asarray(log["link_generalized_force_Nm"]), v[:, 3:]), t)
    ka = ev["activation_knee_angle_rad"]
    s = {
        "model": "human",
        "subject": {
            "height_m": cfg.subject.height_m,
            "mass_kg": cfg.subject.mass_kg,
            "sex": cfg.subject.sex,
        },
        "urdf": leg.urdf_path.name,
        "link_enabled": cfg.link is not None,
        "stiffness_N_per_m": cfg.link.series_stiffness_N_per_m if cfg.link else None,
        "k_ga_N_per_m": cfg.link.k_ga_N_per_m if cfg.link else None,
        "k_at_N_per_m": cfg.link.k_at_N_per_m if cfg.link else None,
        "damping_N_s_per_m": cfg.link.damping_N_s_per_m if cfg.link else None,
        "activation_time_s": ev["activation_time_s"],
        "activation_knee_angle_deg": math.degrees(ka) if ka is not None else None,
        "heel_off_time_s": ev["heel_off_time_s"],
        "takeoff_time_s": to["t"] if to else None,
        "took_off": to is not None,
        "start_com_height_m": z0,
        "jump_height_m": (apex - z0) if to else None,
        "flight_height_m": flight_h,
        "com_rise_from_start_m": (apex - z0) if to else None,
        "takeoff_com_height_m": z_to,
        "takeoff_com_velocity_mps": to["vcom"].tolist() if to else None,
        "max_abs_torque_Nm": max_abs_torque_Nm(tau, stance),
        "positive_work_J": positive_work_J(joint_power_W(tau, v[:, 3:]), t),
        "link_work_J": {"knee": link_work["knee"], "ankle": link_work["ankle"]},
        "max_link_force_N": float(np.max(log["link_force_N"])) if len(t) else 0.0,
        "max_toe_torque_before_activation_Nm": ev["max_toe_torque_Nm"],
        # eq. (5) is held before activation; afterwards the COG's horizontal drift is reported
        "max_abs_cog_x_after_activation_m": (
            float(np.abs(com[(t >= ev["activation_time_s"]) & stance, 0]).max())
            if ev["activation_time_s"] is not None
            and np.any((t >= ev["activation_time_s"]) & stance)
            else None
        ),
        "max_abs_y_ta_error_m": float(
            np.nanmax(np.abs(np.asarray(log["y_ta_m"]) - np.asarray(log["y_ta_ref_m"]))[stance])
        )
        if stance.any()
        else None,
        "heel_strikes": ev["heel_strikes"],
        "mass_kg": leg.mass_kg,
        "gravity_mps2": g,
        "knee_hip_ratio": cfg.controller.knee_hip_ratio,
    }
    return s
