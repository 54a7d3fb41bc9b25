"""Checks of an optimal jump with jumpctl's numeric models: dynamics gaps and a full replay."""

from __future__ import annotations

import numpy as np
from jumpctl.ocp.problem import OcpSolution

from jumpctl.control import TrajectoryTracker
from jumpctl.model.leg import LegModel
from jumpctl.model.link import Activation, LinkParams
from jumpctl.sim.plant import Plant
from jumpctl.sim.robot import SimulationConfig, simulate_with_controller

__all__ = ["dynamics_gaps", "replay", "dense_reference", "sample_interval"]


def _link(sol: OcpSolution) -> LinkParams | None:
    s = sol.settings
    return LinkParams(sol.stiffness_N_per_m, s.damping_N_s_per_m) if sol.stiffness_N_per_m else None


def _intervals(leg: LegModel, sol: OcpSolution):
    """Yield (i, contact, nb, q, v, plant) per interval, the plant's link set up.

    The link's rest length is |BC| at the start of its first phase, as in the optimiser.
    """
    plant = Plant(leg, _link(sol))
    L0 = None
    for i in range(len(sol.tau)):
        c, link_on = sol.settings.phases[int(sol.phase_of_interval[i])]
        nb = leg.n_base(c)
        q, v = sol.q6[i][3 - nb :].copy(), sol.v6[i][3 - nb :].copy()
        if link_on and L0 is None:
            plant.rest_length_m = None
            L0 = plant.link_state(c, q, v).length_m
        plant.rest_length_m = L0 if link_on else None
        yield i, c, nb, q, v, plant


def dynamics_gaps(leg: LegModel, sol: OcpSolution, substeps: int = 8) -> float:
    """Largest state mismatch when each interval is re-integrated with Pinocchio.

    Every interval is integrated from its start node with its torque by
    :class:`jumpctl.sim.robot.Plant` (ABA, RK4 with ``substeps`` steps) and compared with the
    next node, in the interval's contact model; returns max |Δx| (rad, rad/s, m, m/s mixed).
    """
    worst = 0.0
    for i, c, nb, q, v, plant in _intervals(leg, sol):
        dt = sol.t[i + 1] - sol.t[i]
        qn, vn = plant.rk4(c, q, v, sol.tau[i], dt / substeps, substeps)
        gap = max(
            np.abs(qn - sol.q6[i + 1][3 - nb :]).max(), np.abs(vn - sol.v6[i + 1][3 - nb :]).max()
        )
        worst = max(worst, float(gap))
    return worst


def sample_interval(plant: Plant, c, q, v, tau, t0: float, t1: float, dt: float, out) -> None:
    """Re-integrate one interval from its start node under its torque; append joint samples.

    Appends to ``out`` = (t, q, v, a, tau) lists one sample per step of at most ``dt`` in
    [t0, t1): joint angles, speeds and accelerations (ankle, knee, hip) of ``plant`` in contact
    ``c`` (RK4, two steps per sample), and the torque.
    """
    ts, qs, vs, as_, taus = out
    nb = plant.leg.n_base(c)
    n = max(int(np.ceil((t1 - t0) / dt)), 1)
    h = (t1 - t0) / n
    for k in range(n):
        a = plant.acceleration(c, q, v, tau)
        ts.append(t0 + k * h)
        qs.append(q[nb:].copy())
        vs.append(v[nb:].copy())
        as_.append(a[nb:].copy())
        taus.append(tau)
        q, v = plant.rk4(c, q, v, tau, h / 2, 2)


def dense_reference(leg: LegModel, sol: OcpSolution, dt: float = 1e-3):
    """Joint reference at ``dt``: every interval re-integrated from its node with Pinocchio.

    Returns (t, q, v, a, tau) with q, v, a the joints (ankle, knee, hip) and tau the interval's
    torque held over it.
    """
    ts, qs, vs, as_, taus = out = [], [], [], [], []
    for i, c, _nb, q, v, plant in _intervals(leg, sol):
        sample_interval(plant, c, q, v, sol.tau[i], sol.t[i], sol.t[i + 1], dt, out)
    ts.append(sol.t[-1])
    qs.append(sol.q6[-1, 3:])
    vs.append(sol.v6[-1, 3:])
    as_.append(as_[-1])
    taus.append(sol.tau[-1])
    return tuple(np.array(x) for x in (ts, qs, vs, as_, taus))


def replay(leg: LegModel, sol: OcpSolution, max_time_s: float = 2.0):
    """Re-simulate the optimum with the Schur-complement controller tracking it.

    The optimal torques are fed forward and the Schur-complement PD of eqs. (25)–(26) corrects
    the joints towards the re-integrated optimal trajectory; contact phases switch by physics.
    Returns the :class:`~jumpctl.sim.robot.SimulationResult` of the replay.
    """
    s = sol.settings
    t, qj, vj, aj, tau = dense_reference(leg, sol)
    tracker = TrajectoryTracker(leg, s.actuators.actuated_mask, t, qj, vj, aj, tau_ff=tau)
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
    return simulate_with_controller(cfg, leg, tracker, q_start=sol.q6[0, 3:])
