"""``jumpctl study``: the optimum over a design parameter, each point continued from the last.

:func:`ankle_torque_study` sweeps the ankle motor's torque limit: the first limit is solved by
the whole search (:func:`jumpctl.ocp.search.optimal_jump`, which refines the best robot
without the link and the best with it); from there one chain per family
(:func:`jumpctl.ocp.continuation.continue_chain`) follows the limits, the two chains in
parallel. Each point gives the optimal jump with and without the link, so the study answers
where the link pays as the ankle motor shrinks.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import as_completed

from jumpctl.ocp.continuation import ChainPoint, continue_chain
from jumpctl.ocp.mesh import MAX_REFINEMENTS, MESH_TOL
from jumpctl.ocp.presets import jump_setup
from jumpctl.ocp.search import optimal_jump

from jumpctl.exceptions import ParameterError
from jumpctl.parallel import process_pool, stop_pool

__all__ = ["STUDIES", "ankle_torque_study", "check_values"]

#: Study kinds of ``jumpctl study``.
STUDIES = ("ankle-torque",)


def check_values(name: str, values: Sequence[float], low: float = 0.0) -> tuple[float, ...]:
    """The study's values as floats: at least two, finite, above ``low``, all different.

    Raises:
        ParameterError: naming ``name`` (the flag).
    """
    vals = tuple(float(v) for v in values)
    if len(vals) < 2:
        raise ParameterError(name, values, "needs at least two values")
    if not all(math.isfinite(v) and v > low for v in vals):
        raise ParameterError(name, values, f"every value must be finite and > {low:g}")
    if len(set(vals)) != len(vals):
        raise ParameterError(name, values, "has a value twice")
    return vals


def ankle_torque_study(
    limits_Nm: Sequence[float],
    *,
    workers: int | None = None,
    mesh_tol: float = MESH_TOL,
    max_refinements: int = MAX_REFINEMENTS,
    progress: Callable[[str, int, int, str], None] | None = None,
) -> dict:
    """The default robot's optimal jump over the ankle torque limit, with and without the link.

    Args:
        limits_Nm: Ankle torque limits [N·m], in the order the chains follow (a sweep from
            the first; neighbours should be close).
        workers: Worker processes (default: all cores).
        mesh_tol: Interval tolerance of every point's check.
        max_refinements: Refinement rounds of the first point and of a point that fails
            its check.
        progress: ``progress(stage, done, total, note)``.

    Returns:
        ``{"points": [...], "seed": {...}, "timing": {...}}``: per limit the jump height of
        each family [m], the link's gain [m] and each chain's record.
    """
    limits = check_values("--limits", limits_Nm)
    t0 = time.perf_counter()
    setups = [jump_setup(ankle_torque_limit_Nm=lim) for lim in limits]
    first = setups[0]
    search = optimal_jump(
        first.settings,
        first.layouts,
        stiffness_guesses=first.stiffness_guesses_N_per_m,
        workers=workers,
        mesh_tol=mesh_tol,
        max_refinements=max_refinements,
        progress=progress,
    )
    t_seed = time.perf_counter() - t0
    standing = first.leg.standing_com_height_m
    chains: dict[str, list[dict]] = {}
    points = [
        ChainPoint({"ankle_torque_limit_Nm": lim}, s.settings)
        for lim, s in zip(limits[1:], setups[1:], strict=True)
    ]
    pool = process_pool(min(workers or os.cpu_count() or 1, len(search.refined)))
    try:
        futures = {
            pool.submit(continue_chain, seed, points, mesh_tol, max_refinements): fam
            for fam, seed in search.refined.items()
        }
        if progress is not None:
            progress("chains", 0, len(futures), f"{len(points)} points per chain")
        for n, f in enumerate(as_completed(futures), 1):
            chains[futures[f]] = f.result()
            if progress is not None:
                progress("chains", n, len(futures), f"{futures[f]} done")
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown()
    t_chains = time.perf_counter() - t0 - t_seed
    rows = []
    for i, lim in enumerate(limits):
        row: dict = {"ankle_torque_limit_Nm": lim}
        for fam, seed in search.refined.items():
            if i == 0:
                rec = {
                    "layout": seed.settings.layout,
                    "success": bool(seed.success),
                    "jump_height_m": seed.apex_m - standing,
                    "stiffness_N_per_m": seed.stiffness_N_per_m,
                    "activation_time_s": seed.activation_time_s,
                    "intervals": seed.n_intervals,
                    "converged": bool(search.mesh["converged"])
                    if seed is search.solution
                    else next(c["converged"] for c in search.candidates if c["family"] == fam),
                    "accurate": None,
                    "refined": None,
                    "source": "search",
                }
            else:
                rec = {**chains[fam][i - 1], "source": "chain"}
            row[fam] = rec
        ok = {
            fam: row[fam]["jump_height_m"]
            for fam in search.refined
            if row[fam]["success"] and row[fam]["converged"]
        }
        row["best_family"] = max(ok, key=ok.get) if ok else None
        row["link_gain_m"] = ok["link"] - ok["no_link"] if {"link", "no_link"} <= set(ok) else None
        rows.append(row)
    return {
        "study": "ankle-torque",
        "points": rows,
        "seed": {"candidates": search.candidates, "time_s": t_seed},
        "timing": {
            "total_s": time.perf_counter() - t0,
            "seed_s": t_seed,
            "chains_s": t_chains,
            "per_point_s": t_chains / max(len(points), 1),
        },
    }
