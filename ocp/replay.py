"""Checks of an optimum with jumpctl's numeric models: one dense reference, gaps and replays.

Every interval of a plan (jump or landing) is re-integrated from its start node under its
torque with Pinocchio (:class:`jumpctl.sim.plant.Plant`): :func:`dense_reference` samples that
at any step, :func:`dynamics_gaps` compares its end with the next node, and :func:`replay` /
:func:`replay_landing` re-simulate the plan with the tracking controller.

The torque of an interval is the plan's own interpolation (:mod:`jumpctl.ocp.transcription`):
linear in time from its start node's torque to its end node's; :meth:`Interval.integrate` is
RK4 under that torque, the one re-integration every check of a plan uses.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from jumpctl.ocp.solution import LandingSolution, OcpSolution

from jumpctl.control import TrajectoryTracker
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.link import Activation, LinkParams
from jumpctl.sim.landing import LandingConfig, simulate_landing
from jumpctl.sim.plant import Plant
from jumpctl.sim.robot import SimulationConfig, SimulationResult, simulate_with_controller

__all__ = [
    "Interval",
    "intervals",
    "dynamics_gaps",
    "replay",
    "replay_landing",
    "dense_reference",
    "landing_reference",
    "sample_interval",
    "PhaseClock",
]


def _link(sol: OcpSolution) -> LinkParams | None:
    s = sol.settings
    return LinkParams(sol.stiffness_N_per_m, s.damping_N_s_per_m) if sol.stiffness_N_per_m else None


@dataclass
class Interval:
    """One interval of a plan in its contact's coordinates.

    Attributes:
        contact: Contact model.
        q0: Start configuration.
        v0: Start velocity.
        q1: End configuration (the next node).
        v1: End velocity.
        tau0: Joint torques at the start [N·m].
        tau1: Joint torques at the end [N·m] (linear in time between).
        t0_s: Start time [s].
        t1_s: End time [s].
        plant: The plant to integrate it with (its link set up).
    """

    contact: Contact
    q0: np.ndarray
    v0: np.ndarray
    q1: np.ndarray
    v1: np.ndarray
    tau0: np.ndarray
    tau1: np.ndarray
    t0_s: float
    t1_s: float
    plant: Plant

    @property
    def dt(self) -> float:
        """Length [s]."""
        return self.t1_s - self.t0_s

    def torque(self, s: float) -> np.ndarray:
        """Joint torques at the fraction ``s`` of the interval [N·m]."""
        return self.tau0 + s * (self.tau1 - self.tau0)

    def acceleration(self, q, v, s: float) -> np.ndarray:
        """q̈ by ABA at (q, v) under the torque at the fraction ``s``."""
        return self.plant.acceleration(self.contact, q, v, self.torque(s))

    def integrate(self, q, v, s0: float, s1: float, steps: int):
        """(q, v) at the fraction ``s1`` from (q, v) at ``s0``: ``steps`` RK4 steps."""
        h = (s1 - s0) / steps
        dt = self.dt
        for i in range(steps):
            sa = s0 + i * h
            hd = h * dt
            a1 = self.acceleration(q, v, sa)
            q2, v2 = q + 0.5 * hd * v, v + 0.5 * hd * a1
            a2 = self.acceleration(q2, v2, sa + 0.5 * h)
            q3, v3 = q + 0.5 * hd * v2, v + 0.5 * hd * a2
            a3 = self.acceleration(q3, v3, sa + 0.5 * h)
            q4, v4 = q + hd * v3, v + hd * a3
            a4 = self.acceleration(q4, v4, sa + h)
            q = q + hd / 6.0 * (v + 2 * v2 + 2 * v3 + v4)
            v = v + hd / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
        return q, v


def intervals(leg: LegModel, sol: OcpSolution | LandingSolution) -> Iterator[Interval]:
    """Every interval of a jump or landing plan, in time order.

    For a jump the plant carries the link, its rest length |BC| at the start of its first
    phase, as in the optimiser; the landing has no link.
    """
    if isinstance(sol, LandingSolution):
        plant = Plant(leg, None)
        for p, c in enumerate((Contact.FLIGHT, Contact.TOE_PIVOT, Contact.FLAT_FOOT)):
            nb = leg.n_base(c)
            q6, v6, t = sol.q6[p], sol.v6[p], sol.t[p]
            for i in range(len(t) - 1):
                yield Interval(
                    c, q6[i][3 - nb :].copy(), v6[i][3 - nb :].copy(), q6[i + 1][3 - nb :],
                    v6[i + 1][3 - nb :], sol.tau[p][i], sol.tau[p][i + 1], t[i], t[i + 1],
                    plant,
                )  # fmt: skip
        return
    plant = Plant(leg, _link(sol))
    L0 = None
    for i in range(sol.n_intervals):
        c, link_on = sol.settings.phases[int(sol.phase_of_interval[i])]
        nb = leg.n_base(c)
        q, v = sol.q6[i][3 - nb :].copy(), sol.v6[i][3 - nb :].copy()
        if link_on and L0 is None:
            plant.rest_length_m = None
            L0 = plant.link_state(c, q, v).length_m
        plant.rest_length_m = L0 if link_on else None
        yield Interval(
            c, q, v, sol.q6[i + 1][3 - nb :], sol.v6[i + 1][3 - nb :], sol.tau[i],
            sol.tau[i + 1], sol.t[i], sol.t[i + 1], plant,
        )  # fmt: skip


def dynamics_gaps(
    leg: LegModel,
    sol: OcpSolution | LandingSolution,
    substeps: int = 8,
    push_off_only: bool = False,
) -> float:
    """Largest state mismatch when each interval is re-integrated with Pinocchio.

    Every interval is integrated from its start node under its linear torque
    (:meth:`Interval.integrate`: ABA, RK4 with ``substeps`` steps) and compared with the next
    node, in the interval's contact model; returns max |Δx| (rad, rad/s, m, m/s mixed). With
    ``push_off_only`` (a jump plan) only the intervals up to the take-off count.
    """
    worst = 0.0
    last = None
    if push_off_only and isinstance(sol, OcpSolution):
        last = int(np.flatnonzero(sol.phase_of_interval <= sol.settings.takeoff_phase)[-1])
    for i, iv in enumerate(intervals(leg, sol)):
        if last is not None and i > last:
            break
        qn, vn = iv.integrate(iv.q0, iv.v0, 0.0, 1.0, substeps)
        gap = max(np.abs(qn - iv.q1).max(), np.abs(vn - iv.v1).max())
        worst = max(worst, float(gap))
    return worst


def sample_interval(iv: Interval, dt: float, out) -> None:
    """Re-integrate one interval from its start node under its torque; append joint samples.

    Appends to ``out`` = (t, q, v, a, tau) lists one sample per step of at most ``dt`` in
    [t0, t1): joint angles, speeds and accelerations (ankle, knee, hip) in the interval's
    contact (RK4, two steps per sample, :meth:`Interval.integrate`), and the torque there.
    """
    ts, qs, vs, as_, taus = out
    nb = iv.plant.leg.n_base(iv.contact)
    n = max(int(np.ceil(iv.dt / dt)), 1)
    q, v = iv.q0, iv.v0
    for k in range(n):
        s = k / n
        a = iv.acceleration(q, v, s)
        ts.append(iv.t0_s + s * iv.dt)
        qs.append(q[nb:].copy())
        vs.append(v[nb:].copy())
        as_.append(a[nb:].copy())
        taus.append(iv.torque(s))
        q, v = iv.integrate(q, v, s, (k + 1) / n, 2)


#: How long before a change of contact the last sample of a phase is placed [s].
_EDGE_S = 1e-6


def dense_reference(leg: LegModel, sol: OcpSolution | LandingSolution, dt: float = 1e-3):
    """Joint reference at ``dt``: every interval re-integrated from its node with Pinocchio.

    Works for a jump and a landing plan alike. Before a change of contact (an impact of the
    landing, where the plan's torque may step) the phase's end state and torque are sampled
    1 µs before the boundary. The last sample is the plan's final node with
    the last torque; its acceleration is the previous sample's for a jump (take-off) and zero
    for a landing (at rest). Zero-length intervals (an empty phase) leave no sample.

    Returns:
        (t, q, v, a, tau): times [s] from the plan's start, joint angles, speeds and
        accelerations (ankle, knee, hip), and the plan's torque at each sample (linear between
        them, like the plan).
    """
    ts, qs, vs, as_, taus = out = [], [], [], [], []
    ivs = list(intervals(leg, sol))
    for k, iv in enumerate(ivs):
        sample_interval(iv, dt, out)
        if k + 1 < len(ivs) and ivs[k + 1].contact != iv.contact and iv.dt > 2 * _EDGE_S:
            # an impact follows, where the landing's torque may step: end the phase with its
            # own torque just before the boundary, so that a reference interpolated linearly
            # between samples does not blend the next phase's torque into this one
            nb = leg.n_base(iv.contact)
            q, v = iv.integrate(iv.q0, iv.v0, 0.0, 1.0, 8)
            ts.append(iv.t1_s - _EDGE_S)
            qs.append(q[nb:].copy())
            vs.append(v[nb:].copy())
            as_.append(iv.acceleration(q, v, 1.0)[nb:].copy())
            taus.append(iv.tau1.copy())
    if isinstance(sol, LandingSolution):
        t_end, q_end, v_end = sol.t[-1][-1], sol.q6[-1][-1], sol.v6[-1][-1]
        a_end, tau_end = np.zeros(3), sol.tau[-1][-1]
    else:
        t_end, q_end, v_end = sol.t[-1], sol.q6[-1], sol.v6[-1]
        a_end, tau_end = as_[-1], sol.tau[-1]
    ts.append(t_end)
    qs.append(q_end[3:])
    vs.append(v_end[3:])
    as_.append(a_end)
    taus.append(tau_end)
    t = np.array(ts)
    keep = np.concatenate([[True], np.diff(t) > 1e-9])
    return tuple(np.array(x)[keep] for x in (ts, qs, vs, as_, taus))


def landing_reference(leg: LegModel, sol: LandingSolution, dt: float = 1e-3):
    """The landing's :func:`dense_reference` (kept under its old name)."""
    return dense_reference(leg, sol, dt)


def replay(
    leg: LegModel, sol: OcpSolution, max_time_s: float = 2.0, ff_lead_periods: float = 0.5
) -> SimulationResult:
    """Re-simulate the optimum with the Schur-complement controller tracking it.

    The optimal torques are fed forward and the Schur-complement PD of eqs. (25)–(26) corrects
    the joints towards the re-integrated optimal trajectory (through the planned flight too,
    when the plan has one); contact phases switch by physics. The controller holds each torque
    over its period; the feedforward is read ``ff_lead_periods`` periods ahead, half a period
    by default, so that each held torque is the plan's mean over its period.
    Returns the :class:`~jumpctl.sim.robot.SimulationResult` of the replay.
    """
    s = sol.settings
    t, qj, vj, aj, tau = dense_reference(leg, sol)
    link = _link(sol)
    act = Activation(time_s=sol.activation_time_s, knee_angle_rad=None) if link else Activation()
    cfg = SimulationConfig(
        link=link,
        activation=act,
        actuators=s.actuators,
        squat=s.squat,
        friction_coefficient=s.friction_coefficient,
        max_time_s=max_time_s,
        urdf_path=s.urdf_path,
    )
    tracker = TrajectoryTracker(
        leg, s.actuators.actuated_mask, t, qj, vj, aj, tau_ff=tau, tau_ff_linear=True,
        track_in_flight=sol.has_flight, tau_ff_lead_s=ff_lead_periods / cfg.control_rate_Hz,
    )  # fmt: skip
    return simulate_with_controller(cfg, leg, tracker, q_start=sol.q6[0, 3:])


class PhaseClock:
    """Re-times a tracker's reference at the contact events that really happen.

    The plan touches down and strikes the heel at its own instants; the replay's impacts come a
    little earlier or later. When the next contact of the plan is reached, the reference clock
    is shifted so that the plan's event time matches the real one (a time-based reference
    would otherwise, e.g., keep flying on the ground and let the toe unload and bounce). Back
    in an earlier contact (heel-off, a bounce) the clock runs on.

    Args:
        tracker: Controller with ``step(contact, q, v, known_force, time_s)``.
        events: Plan time of the start of each contact [s], in the plan's order.
    """

    def __init__(self, tracker, events: dict[Contact, float]) -> None:
        self.tracker = tracker
        self.order = list(events)
        self.events = dict(events)
        self.offset_s = 0.0
        self.stage = 0

    def step(self, contact: Contact, q, v, known_force, time_s: float):
        """The tracker's output with the reference clock re-timed at the contact events.

        Until the next contact is really reached the reference waits at the end of the
        current one (just before the plan's event): a replay that strikes the heel late
        would otherwise get the flat-foot torques on the toe for those ticks.
        """
        k = self.order.index(contact) if contact in self.order else -1
        if k > self.stage:
            self.stage = k
            self.offset_s = self.events[contact] - time_s
        ref = time_s + self.offset_s
        if 0 <= self.stage < len(self.order) - 1:
            nxt = self.events[self.order[self.stage + 1]]
            if ref >= nxt - _EDGE_S:
                ref = nxt - 2 * _EDGE_S
                self.offset_s = ref - time_s
        return self.tracker.step(contact, q, v, known_force, ref)


def replay_landing(
    leg: LegModel, sol: LandingSolution, max_time_s: float = 2.0, ff_lead_periods: float = 0.5
) -> SimulationResult:
    """Re-simulate the optimal landing with the Schur-complement controller tracking it.

    The optimal torques are fed forward, the PD of eqs. (25)–(26) corrects the joints towards
    the re-integrated plan (in flight too), the contacts and impacts happen by physics
    (:func:`jumpctl.sim.landing.simulate_landing`), the reference is re-timed at the real touchdown
    and heel strike (:class:`PhaseClock`), and the last posture is held at the end. The
    feedforward is read ``ff_lead_periods`` ahead, as in :func:`replay`.
    """
    t, q, v, a, tau = dense_reference(leg, sol)
    acts = sol.settings.actuators
    cfg = LandingConfig(
        actuators=acts,
        friction_coefficient=sol.settings.friction_coefficient,
        max_time_s=max_time_s,
    )
    tracker = TrajectoryTracker(
        leg, acts.actuated_mask, t, q, v, a, tau_ff=tau, tau_ff_linear=True,
        track_in_flight=True, hold_final=True,
        tau_ff_lead_s=ff_lead_periods / cfg.control_rate_Hz,
    )  # fmt: skip
    events = {
        Contact.FLIGHT: 0.0,
        Contact.TOE_PIVOT: float(sol.t[1][0]),
        Contact.FLAT_FOOT: float(sol.t[2][0]),
    }
    tracker = PhaseClock(tracker, events)
    return simulate_landing(leg, sol.q6[0][0], sol.v6[0][0], tracker, cfg)
