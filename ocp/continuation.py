"""Design studies with the optimiser: a chain of optima, each warm-started from its neighbour.

A study varies one design parameter (the ankle's torque limit) or two (a fixed link stiffness
× a fixed activation instant) over a grid. Its first point is solved by the whole search
(:func:`jumpctl.ocp.search.optimal_jump`); every further point continues a **chain** from
its neighbour's optimum: the same layout on the neighbour's converged mesh, started at the
neighbour's decision vector with a small barrier (:data:`jumpctl.ocp.mesh.KEEP_BASIN_IPOPT`),
so that one solve of a few dozen iterations replaces the multistart and the refinement.

Every point is then checked: its intervals re-integrated with Pinocchio and its dense plan
sampled (:func:`jumpctl.ocp.mesh.interval_errors`); a point whose errors exceed those of the
chain's last converged mesh (:data:`ACCURACY_FACTOR`), or whose dense plan breaks a path
check, is refined (:func:`jumpctl.ocp.mesh.refine_jump`) before it counts, and the chain
continues on the refined mesh. A point whose warm solve fails is solved once more from
IPOPT's own start.

There is one chain per design family (the robot with and without the link for a torque study;
the ``flat`` and ``toe`` layouts for a stiffness × activation grid), run in parallel, and
each point reports every chain and the best.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from jumpctl.ocp.checks import plan_checks
from jumpctl.ocp.jump import JumpOcp, JumpOcpSettings
from jumpctl.ocp.mesh import (
    KEEP_BASIN_IPOPT,
    MAX_REFINEMENTS,
    MESH_TOL,
    WARM_START_IPOPT,
    interval_errors,
    refine_jump,
)
from jumpctl.ocp.multistart import leg_of
from jumpctl.ocp.solution import OcpSolution

__all__ = ["ChainPoint", "continue_chain", "mesh_of", "ACCURACY_FACTOR"]

#: A chain point solved on its neighbour's converged mesh counts as converged when its largest
#: interval gap and dense path violation are within this factor of those of the last converged
#: mesh of the chain (or within the mesh tolerance) and its dense plan passes the path checks;
#: otherwise it is refined. The main job's criterion (one more round moves the apex < 0.1 %)
#: was met on that mesh, and a point with errors of the same size is resolved alike. With the
#: tolerance alone every point was refined, and each round added a quarter of the intervals
#: (157 -> 198 -> 250 over two points of the ankle-torque study).
ACCURACY_FACTOR = 2.0


@dataclass(frozen=True)
class ChainPoint:
    """One point of a chain: its label values and the settings of its problem.

    Attributes:
        values: The study's parameters at this point (name → value, SI units).
        settings: The problem's settings at this point (without a mesh: the chain's is used).
    """

    values: dict
    settings: JumpOcpSettings


def mesh_of(sol: OcpSolution) -> tuple[tuple[float, ...], ...]:
    """The interval fractions of every phase of a solution (its mesh)."""
    out = []
    for p in range(len(sol.durations_s)):
        idx = np.flatnonzero(sol.phase_of_interval == p)
        dt = np.diff(sol.t)[idx]
        total = dt.sum()
        out.append(
            tuple(float(x) for x in (dt / total if total > 0 else np.full(idx.size, 1 / idx.size)))
        )
    return tuple(out)


def _warm(ocp: JumpOcp, prev: OcpSolution) -> np.ndarray:
    """``prev``'s decision vector for ``ocp`` (same layout, mesh and free variables)."""
    if prev.x.size != ocp.n_w:
        raise ValueError("the neighbour's decision vector does not fit this problem")
    return np.clip(np.asarray(prev.x, dtype=float), ocp.lbw, ocp.ubw)


def _duals(ocp: JumpOcp, prev: OcpSolution) -> tuple:
    """``prev``'s multipliers if they fit ``ocp`` (the same NLP but for its bounds)."""
    lam_x, lam_g = prev.lam_x, prev.lam_g
    if lam_x is None or lam_g is None or lam_x.size != ocp.n_w or lam_g.size != ocp.lbg.size:
        return None, None
    return lam_x, lam_g


def _record(point: ChainPoint, sol: OcpSolution, status: dict, t0: float) -> dict:
    leg = leg_of(sol.settings)
    return {
        **point.values,
        "layout": sol.settings.layout,
        "success": bool(sol.success),
        "jump_height_m": sol.apex_m - leg.standing_com_height_m,
        "stiffness_N_per_m": sol.stiffness_N_per_m,
        "activation_time_s": sol.activation_time_s,
        "iterations": sol.iterations,
        "intervals": sol.n_intervals,
        "time_s": time.perf_counter() - t0,
        **status,
    }


def continue_chain(
    seed: OcpSolution,
    points: list[ChainPoint],
    mesh_tol: float = MESH_TOL,
    max_refinements: int = MAX_REFINEMENTS,
) -> list[dict]:
    """Solve ``points`` in order, each warm-started from the previous optimum.

    Args:
        seed: A converged optimum (the chain's first neighbour; its layout is the chain's).
        points: The points to solve, in the chain's order.
        mesh_tol: Interval tolerance of the check (and of a refinement if needed).
        max_refinements: Refinement rounds of a point that fails the check.

    Returns:
        One record per point: its values, layout, jump height [m], design, iterations,
        intervals, time [s], ``accurate`` (errors within the tolerance on the mesh it was
        solved on, without refinement), ``refined`` (rounds it needed), ``converged``.
    """
    prev = seed
    leg = leg_of(seed.settings)
    ref = interval_errors(leg, seed)  # the errors of a mesh known to be converged
    out = []
    for point in points:
        t0 = time.perf_counter()
        base = replace(point.settings, layout=prev.settings.layout, mesh=mesh_of(prev))
        if base.layout == "no_link":
            base = replace(base, stiffness_N_per_m=None, activation_time_s=None)
        keep = tuple(dict(base.ipopt_options, **KEEP_BASIN_IPOPT).items())
        ocp = JumpOcp(leg, replace(base, ipopt_options=keep))
        sol = ocp.solve(_warm(ocp, prev), *_duals(ocp, prev))
        if not sol.success:
            retry = JumpOcp(leg, replace(base, ipopt_options=tuple(WARM_START_IPOPT.items())))
            sol = retry.solve(_warm(retry, prev))
        status = {"accurate": False, "refined": 0, "converged": False}
        if sol.success:
            gaps, viol = interval_errors(leg, sol)
            accurate = gaps.max() <= max(mesh_tol, ACCURACY_FACTOR * ref[0].max()) and (
                viol.max() <= max(mesh_tol, ACCURACY_FACTOR * ref[1].max())
            )
            if accurate and not plan_checks(leg, sol)["violated"]:
                status = {"accurate": True, "refined": 0, "converged": True}
            else:
                sol, rec = refine_jump(leg, sol, mesh_tol, max_refinements)
                status = {
                    "accurate": False,
                    "refined": len(rec["rounds"]) - 1,
                    "converged": bool(rec["converged"]),
                }
                if rec["converged"]:
                    ref = interval_errors(leg, sol)
        out.append(_record(point, sol, status, t0))
        if sol.success:
            prev = sol
    return out
