"""Mesh refinement of an optimal jump: split the intervals where the plan is not accurate.

After a solve every interval's error is estimated twice, with code independent of the NLP:

* the **state gap**: the interval re-integrated with Pinocchio (ABA, :data:`GAP_SUBSTEPS` RK4
  steps, the link included) from its start node under its torque (linear between the two node
  torques, :meth:`jumpctl.ocp.replay.Interval.integrate`), compared with its end node
  (max |Δx|, rad and rad/s mixed as in :func:`jumpctl.ocp.replay.dynamics_gaps`);
* the **path violation** on a dense sample inside it (:func:`jumpctl.ocp.checks.dense_plan`):
  the normal force below zero, the tangential force outside the friction cone, the centre of
  pressure outside heel–toe (in body weights, the COP as the moment excess over the heel-toe
  span), and any joint past its limit [rad]; the largest of those.

Intervals whose gap or violation exceeds the tolerance are split in two (when they are fewer
than a quarter of the intervals, :data:`MIN_SPLIT_FRACTION`, also those where the torque bends
most, the change of its slope at their nodes, up to that quarter: the control's resolution
moves the apex too, and a round that hardly changes the mesh proves nothing), the previous
solution is interpolated onto the new mesh (the Hermite–Simpson interpolant: the new node is
the cubic midpoint state, its torque the mean of the two ends — the same linear torque —, the
accelerations follow the quadratic through the interval's three) and the problem is solved
again from there, first with a small barrier (:data:`KEEP_BASIN_IPOPT`), then, if that fails
or falls below the previous round, with IPOPT's own start (:data:`WARM_START_IPOPT`). The
refinement stops when the apex changes by less than :data:`APEX_RTOL` between two rounds
**and** the dense plan passes the path checks of the summary
(:func:`jumpctl.ocp.checks.plan_checks`, within :data:`jumpctl.ocp.checks.TOLERANCES`: μ + 1 %,
1 mm of COP, 0.1° at a joint limit), or after ``max_refinements`` rounds (then it is
reported as not converged). The interval tolerance ``mesh_tol`` decides which intervals are
split; a joint braked onto its limit dips past it between collocation points by an amount
that shrinks only slowly with the interval (0.0103, 0.0021, 0.0006, 0.0004, 0.0003 rad over
the default solve's rounds), so ``mesh_tol`` (2e-4 rad) alone did not let a round whose apex
moved by < 10⁻⁵ count as converged.

A round whose apex falls by more than :data:`APEX_RTOL` below a round whose
errors were all within the tolerance, or by more than :data:`BASIN_DROP` below any round,
found another, lower local optimum (a finer mesh holds
every torque history of the coarser one): it is recorded
with ``"kept": false`` and the previous round is the result. This is the h-part of
GPOPS-II's hp scheme (Patterson & Rao 2014).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from jumpctl.ocp.checks import dense_plan, plan_checks, quadratic
from jumpctl.ocp.jump import JumpOcp
from jumpctl.ocp.replay import intervals
from jumpctl.ocp.solution import OcpSolution

from jumpctl.exceptions import ParameterError
from jumpctl.model.leg import Contact, LegModel

__all__ = [
    "APEX_RTOL",
    "GAP_SUBSTEPS",
    "WARM_START_IPOPT",
    "BASIN_DROP",
    "interval_errors",
    "refine_jump",
    "validate_mesh_options",
]

#: Default interval tolerance of ``jumpctl solve --mesh-tol`` [rad, rad/s; body weights].
MESH_TOL = 2e-4
#: Default refinement rounds of ``jumpctl solve --max-refinements``.
MAX_REFINEMENTS = 4
#: Relative apex change between two rounds below which the optimum counts as converged.
APEX_RTOL = 1e-3
#: A relative apex drop between rounds beyond which the re-solve is taken for another local
#: optimum whatever the previous round's errors (gaps of 10⁻⁴…10⁻² moved the apex by < 1 %;
#: re-solves that left the basin dropped it by 6–16 %).
BASIN_DROP = 0.01
#: IPOPT options of a re-solve's second try: none beyond the problem's own. A small initial
#: barrier parameter and bound push (mu_init 1e-4, bound_push 1e-6, without IPOPT's warm-start
#: point) once sent a re-solve of the no-link jump to another local optimum 8 % lower in 351
#: iterations, where IPOPT's defaults took 44 iterations and stayed (+0.07 %).
WARM_START_IPOPT: dict = {}
#: IPOPT options of a re-solve's first try: start at the interpolated plan with a small
#: barrier, so the solve stays in the previous round's basin. On the default solve the rounds
#: take 27, 47 and 77 iterations (2–8 s) this way; with IPOPT's own start the first round took
#: 535 iterations (64 s) and fell 12 % into another basin. A round whose first try fails, or
#: falls below the previous round (see :data:`BASIN_DROP`), is solved again with
#: :data:`WARM_START_IPOPT` and the better of the two kept.
KEEP_BASIN_IPOPT: dict = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-5,
    "warm_start_bound_push": 1e-8,
    "warm_start_mult_bound_push": 1e-8,
}
#: Every round splits at least this fraction of the intervals: those over the tolerance, then
#: those where the torque bends most. A round that split 3 of 69 intervals moved the apex by
#: 0.066 % and stopped the refinement, and the next round (90 intervals) moved it by +0.22 %:
#: "the apex changes by < 0.1 %" means something only if the mesh really changed.
MIN_SPLIT_FRACTION = 0.25
#: RK4 steps per interval of the re-integration that measures the state gap.
GAP_SUBSTEPS = 40


def validate_mesh_options(mesh_tol: float, max_refinements: int) -> None:
    """Raise :class:`~jumpctl.exceptions.ParameterError` for values that cannot mean a mesh.

    Args:
        mesh_tol: Error tolerance of an interval (> 0, finite).
        max_refinements: Refinement rounds after the first solve (integer ≥ 0).
    """
    if not (isinstance(mesh_tol, (int, float)) and math.isfinite(mesh_tol) and mesh_tol > 0):
        raise ParameterError("mesh_tol", mesh_tol, "must be a finite number > 0")
    if not (isinstance(max_refinements, int) and max_refinements >= 0):
        raise ParameterError("max_refinements", max_refinements, "must be an integer >= 0")


def interval_errors(
    leg: LegModel, sol: OcpSolution, per_interval: int = 16
) -> tuple[np.ndarray, np.ndarray]:
    """(state gap, path violation) of every interval of a jump plan (see the module docstring)."""
    gaps = []
    for iv in intervals(leg, sol):
        q, v = iv.integrate(iv.q0, iv.v0, 0.0, 1.0, GAP_SUBSTEPS)
        gaps.append(max(np.abs(q - iv.q1).max(), np.abs(v - iv.v1).max()))
    dp = dense_plan(leg, sol, per_interval)
    mu, weight = sol.settings.friction_coefficient, leg.mass_kg * leg.gravity_mps2
    span = -float(leg.heel_in_foot[0])
    fx, fz, my = dp.wrench.T
    stance = dp.contact <= int(Contact.TOE_PIVOT)
    flat = dp.contact == int(Contact.FLAT_FOOT)
    force = np.maximum.reduce([-fz, np.abs(fx) - mu * fz, np.where(flat, -my, -np.inf),
                               np.where(flat, my - span * fz, -np.inf)])  # fmt: skip
    force = np.where(stance, force / weight, 0.0)
    joints = dp.q6[:, 3:]
    past = np.maximum(leg.lower_limits_rad - joints, joints - leg.upper_limits_rad).max(axis=1)
    viol = np.zeros(len(gaps))
    np.maximum.at(viol, dp.interval, np.maximum(np.maximum(force, past), 0.0))
    return np.array(gaps), viol


def _split(sol: OcpSolution, flags: np.ndarray):
    """(mesh, t, q6, v6, tau, acc, phase_of_interval) with the flagged intervals halved.

    The new nodes are the Hermite interpolant's midpoints with the mean of the two node torques
    (the same linear torque); the accelerations of a half are the quadratic through the
    interval's three at its start, middle and end.
    """
    t, q6, v6, tau, acc, poi = [sol.t[0]], [sol.q6[0]], [sol.v6[0]], [sol.tau[0]], [], []
    fractions: list[list[float]] = [[] for _ in sol.durations_s]
    # the intervals' fractions of their phase (a zero-length phase too)
    old = [sol.settings.phase_fractions(p) for p in range(len(sol.durations_s))]
    first = {
        int(p): int(np.flatnonzero(sol.phase_of_interval == p)[0])
        for p in set(sol.phase_of_interval)
    }
    for i in range(sol.n_intervals):
        p = int(sol.phase_of_interval[i])
        n_p = int(np.sum(sol.phase_of_interval == p))
        frac = old[p][i - first[p]] if old[p] is not None else 1.0 / n_p
        dt = sol.t[i + 1] - sol.t[i]
        parts = [(0.0, 1.0)] if not flags[i] else [(0.0, 0.5), (0.5, 1.0)]
        a = sol.acc[i] if sol.acc is not None else None
        for s0, s1 in parts:
            if s1 < 1.0:
                q0, w0, q1, w1 = sol.q6[i], sol.v6[i], sol.q6[i + 1], sol.v6[i + 1]
                qm = 0.5 * (q0 + q1) + dt / 8 * (w0 - w1)
                vm = 0.5 * (w0 + w1) + dt / 8 * (a[0] - a[2]) if a is not None else 0.5 * (w0 + w1)
                t.append(sol.t[i] + 0.5 * dt)
                q6.append(qm)
                v6.append(vm)
                tau.append(0.5 * (sol.tau[i] + sol.tau[i + 1]))
            else:
                t.append(sol.t[i + 1])
                q6.append(sol.q6[i + 1])
                v6.append(sol.v6[i + 1])
                tau.append(sol.tau[i + 1])
            poi.append(p)
            fractions[p].append((s1 - s0) * frac)
            if a is not None:
                acc.append(np.array([quadratic(x, *a) for x in (s0, 0.5 * (s0 + s1), s1)]))
    mesh = tuple(tuple(float(x) for x in np.asarray(f) / np.sum(f)) for f in fractions)
    return mesh, np.array(t), np.array(q6), np.array(v6), np.array(tau), acc, np.array(poi)


def _warm_start(ocp: JumpOcp, sol: OcpSolution, split) -> np.ndarray:
    """The decision vector of ``ocp`` (the new mesh) from the split previous solution."""
    _, t, q6, v6, tau, acc, poi = split
    x = np.zeros(ocp.n_w)
    if ocp.k_var is not None:
        x[0] = sol.stiffness_N_per_m
    node = 0  # first node of the phase in the split arrays
    for p, ph in enumerate(ocp.phases):
        idx = np.flatnonzero(poi == p)
        nb, N = ph.nb, ph.N
        nodes = np.arange(node, node + N + 1)
        X = np.hstack([q6[nodes, 3 - nb :], v6[nodes, 3 - nb :]]).T
        U = tau[nodes].T
        A = None
        if acc:
            A = np.array([acc[i][:, 3 - nb :].ravel() for i in idx]).T
        ph.pack(x, sol.durations_s[p], X, U, A)
        if ph.link and ocp.L0_index is not None and x[ocp.L0_index] == 0.0:
            x[ocp.L0_index] = float(ocp.lib.length(ph.contact)(X[:, 0]))
        node += N
    return np.clip(x, ocp.lbw, ocp.ubw)


def _resolve(leg: LegModel, sol: OcpSolution, split, ipopt: tuple) -> OcpSolution:
    """Solve ``sol``'s problem on the split mesh from its interpolated plan."""
    ocp = JumpOcp(leg, replace(sol.settings, mesh=split[0], ipopt_options=ipopt))
    return ocp.solve(_warm_start(ocp, sol, split))


def _torque_steps(sol: OcpSolution) -> np.ndarray:
    """How much the torque bends at either end of every interval, in stall torques.

    The change of the torque's increment from one interval to the next at each inner node
    (|Δτ_i − Δτ_{i−1}|, the error of a linear torque is of that order), the largest over the
    joints, assigned to both intervals of the node.
    """
    stall = sol.settings.actuators.stall_torques_Nm
    cap = np.where(stall > 0, stall, 1.0)
    d = (np.abs(np.diff(sol.tau, n=2, axis=0)) / cap).max(axis=1)
    steps = np.zeros(sol.n_intervals)
    steps[1:] = d
    steps[:-1] = np.maximum(steps[:-1], d)
    return steps


def _round(sol: OcpSolution, gaps, viol, wall_s: float) -> dict:
    return {
        "intervals": sol.n_intervals,
        "apex_m": sol.apex_m,
        "max_gap": float(gaps.max()),
        "max_violation": float(viol.max()),
        "iterations": sol.iterations,
        "status": sol.status,
        "time_s": wall_s,
    }


def refine_jump(
    leg: LegModel,
    sol: OcpSolution,
    mesh_tol: float = MESH_TOL,
    max_refinements: int = MAX_REFINEMENTS,
    wall_s: float = 0.0,
    progress: Callable[[str], None] | None = None,
) -> tuple[OcpSolution, dict]:
    """Refine the mesh of a solved jump until its apex and path violations settle.

    Args:
        leg: Leg model of the plan.
        sol: A converged plan (its settings give the problem).
        mesh_tol: Tolerance of an interval's state gap [rad, rad/s] and of its dense-sample
            path violation [body weights; rad for the joints].
        max_refinements: Refinement rounds after ``sol`` (0: only measure ``sol``'s errors).
        wall_s: Time already spent on ``sol`` [s] (written as its round's time).
        progress: Called with one line of text after each round.

    Returns:
        (solution, record): the last round's plan and ``{"rounds": [...], "converged": bool,
        "apex_change_last_round": float | None, "mesh_tol": ..., "apex_rtol": ...}``; each
        round has its intervals, apex, largest gap, largest violation, iterations and time.
    """
    validate_mesh_options(mesh_tol, max_refinements)
    gaps, viol = interval_errors(leg, sol)
    rounds = [_round(sol, gaps, viol, wall_s)]
    warm = tuple(dict(sol.settings.ipopt_options, **WARM_START_IPOPT).items())
    keep = tuple(dict(sol.settings.ipopt_options, **KEEP_BASIN_IPOPT).items())
    change, converged = None, False
    for _ in range(max_refinements):
        t0 = time.perf_counter()
        flags = (gaps > mesh_tol) | (viol > mesh_tol)
        if flags.mean() < MIN_SPLIT_FRACTION:  # also where the torque bends most
            jump = _torque_steps(sol)
            flags |= jump >= np.quantile(jump, 1.0 - MIN_SPLIT_FRACTION)
        split = _split(sol, flags)
        accurate = gaps.max() <= mesh_tol and viol.max() <= mesh_tol
        # first from the interpolated plan with a small barrier (the finer mesh holds the
        # previous plan to its accuracy, so the optimum is near); 27–77 iterations on the
        # default solve, where IPOPT's default start took up to 535 and left the basin
        new = _resolve(leg, sol, split, keep)
        drop = (sol.apex_m - new.apex_m) / max(abs(sol.apex_m), 1e-9)
        if not new.success or drop > BASIN_DROP or (accurate and drop > APEX_RTOL):
            # once more with IPOPT's own start: a plan held too close to the previous round's
            # may miss the nearby optimum of the finer mesh
            retry = _resolve(leg, sol, split, warm)
            if retry.success and (not new.success or retry.apex_m > new.apex_m):
                new = retry
                drop = (sol.apex_m - new.apex_m) / max(abs(sol.apex_m), 1e-9)
        if not new.success:
            rounds.append({**_round(new, gaps, viol, time.perf_counter() - t0), "failed": True})
            break
        change = abs(new.apex_m - sol.apex_m) / max(abs(sol.apex_m), 1e-9)
        if drop > BASIN_DROP or (accurate and drop > APEX_RTOL):
            # a finer mesh holds every torque history of the coarser one, whose dynamics were
            # resolved, so a lower optimum is another local optimum: keep the previous round
            g2, v2 = interval_errors(leg, new)
            rounds.append({**_round(new, g2, v2, time.perf_counter() - t0), "kept": False})
            change = None
            break
        sol = new
        gaps, viol = interval_errors(leg, sol)
        rounds.append(_round(sol, gaps, viol, time.perf_counter() - t0))
        if progress is not None:
            progress(
                f"mesh round {len(rounds) - 1}: {sol.n_intervals} intervals, apex "
                f"{sol.apex_m:.4f} m ({100 * change:+.2f} %)"
            )
        if change < APEX_RTOL and not plan_checks(leg, sol)["violated"]:
            converged = True
            break
    record = {
        "rounds": rounds,
        "converged": converged,
        "apex_change_last_round": change,
        "mesh_tol": mesh_tol,
        "apex_rtol": APEX_RTOL,
    }
    return sol, record
