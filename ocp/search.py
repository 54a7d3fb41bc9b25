"""The optimal-jump search of ``jumpctl solve``: the multistart, then the refinement of its best.

Two stages in one process pool:

1. **The multistart** (:func:`jumpctl.ocp.multistart.multistart`) on the first mesh: every
   layout from every guess.
2. **The mesh refinement** (:func:`jumpctl.ocp.mesh.refine_jump`) of the best valid start of
   each *family*, the conventional robot (``no_link``) and the robot with the link (``flat``,
   ``toe``), in parallel; the result is the higher refined optimum.

Why two candidates. The first mesh ranks starts only to its own accuracy: the default solve's
best start on it was a ``toe`` start, which refined to 0.5446 m, while the best ``no_link``
start refined to 0.5450 m. Refining only the first mesh's best made the link-allowed optimum
lower than the ``--no-link`` one, which contains no design the link problem lacks. Here the
``no_link`` candidate is computed exactly as ``jumpctl solve --no-link`` computes its result
(the same starts, the same refinement, deterministic on one machine), so the link-allowed
optimum is never below it.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass, replace

from jumpctl.ocp.compiled import cache_key, default_cache_dir
from jumpctl.ocp.jump import JumpOcp, JumpOcpSettings
from jumpctl.ocp.mesh import MAX_REFINEMENTS, MESH_TOL, refine_jump, validate_mesh_options
from jumpctl.ocp.multistart import best_start, leg_of, multistart
from jumpctl.ocp.solution import OcpSolution

from jumpctl.exceptions import OcpError
from jumpctl.parallel import process_pool, stop_pool

__all__ = ["JumpSearch", "optimal_jump", "prepare_functions", "FAMILIES"]

#: The design families whose best start is refined: the layouts of each.
FAMILIES: dict[str, tuple[str, ...]] = {"no_link": ("no_link",), "link": ("flat", "toe")}


@dataclass
class JumpSearch:
    """The result of :func:`optimal_jump`.

    Attributes:
        solution: The chosen refined optimum.
        table: The multistart's table (one row per start).
        mesh: The chosen candidate's refinement record (rounds, convergence).
        candidates: One record per refined candidate: family, layout, start (row of
            ``table``), jump height on the first mesh and refined [m], refinement rounds,
            intervals, converged, chosen.
        refined: The refined optimum of each candidate, by family.
        timing: Wall time of each stage [s] (``compile``, ``starts``, ``refinement``).
    """

    solution: OcpSolution
    table: list[dict]
    mesh: dict
    candidates: list[dict]
    refined: dict[str, OcpSolution]
    timing: dict


def prepare_functions(
    base: JumpOcpSettings,
    layouts: tuple[str, ...],
    compiled: bool = False,
    progress: Callable[[str, int, int, str], None] | None = None,
) -> bool:
    """Build each layout's NLP once in this process if this problem is new to this machine.

    The first build of a problem's functions compiles them to C (about half a minute on two
    cores, then cached, see :func:`jumpctl.ocp.compiled.native_functions`). Done here, before
    the workers start, the compilation uses every core at once and is announced; the workers
    then load the cached libraries. A marker file per problem (its settings, layouts, URDF,
    the optimiser's sources and CasADi's version) records that it was done.

    Returns:
        Whether the functions were built here (the marker was missing).
    """
    from jumpctl.model import fast

    if not fast.enabled():
        return False
    leg = leg_of(base)
    key = cache_key(repr(base), repr(tuple(layouts)), leg.urdf_path.read_text())
    marker = default_cache_dir() / "blocks" / f"ready_{key}"
    if marker.is_file():
        return False
    for n, layout in enumerate(layouts):
        if progress is not None:
            progress("compile", n, len(layouts), "compiling the optimiser's functions (once)")
        settings = replace(base, layout=layout)
        if layout == "no_link":
            settings = replace(settings, stiffness_N_per_m=None, activation_time_s=None)
        JumpOcp(leg, settings, compiled=compiled)
    if progress is not None:
        progress("compile", len(layouts), len(layouts), "compiled")
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.touch()
    except OSError:  # a read-only cache: the next run builds here again
        pass
    return True


def _refine(sol: OcpSolution, mesh_tol: float, max_refinements: int, wall_s: float):
    """Refine one candidate (in a worker process)."""
    return refine_jump(leg_of(sol.settings), sol, mesh_tol, max_refinements, wall_s=wall_s)


def optimal_jump(
    base: JumpOcpSettings,
    layouts: tuple[str, ...],
    *,
    time_scales: tuple[float, ...] = (1.0, 0.8),
    stiffness_guesses: tuple[float, ...] = (2000.0, 20000.0),
    workers: int | None = None,
    executor: Executor | None = None,
    compiled: bool = False,
    mesh_tol: float = MESH_TOL,
    max_refinements: int = MAX_REFINEMENTS,
    max_dynamics_gap: float = 0.1,
    progress: Callable[[str, int, int, str], None] | None = None,
) -> JumpSearch:
    """The optimal jump: the multistart, then the refinement of each family's best start.

    Args:
        base: Settings shared by all starts (:class:`~jumpctl.ocp.jump.JumpOcpSettings`).
        layouts: Phase layouts to try.
        time_scales: Time scalings of the simulated-jump guess.
        stiffness_guesses: Initial stiffnesses of a free link's starts [N/m].
        workers: Worker processes of the default pool (default: all cores).
        executor: A ``concurrent.futures`` executor (default a process pool of ``workers``).
        compiled: Solve compiled NLPs.
        mesh_tol: The refinement's interval tolerance (see :func:`refine_jump`).
        max_refinements: Refinement rounds of each candidate.
        max_dynamics_gap: A start counts only if its push-off's re-integration gap is within
            this.
        progress: Called as ``progress(stage, done, total, note)`` as the stages advance
            (``"compile"``, ``"starts"``, ``"refinement"``).

    Raises:
        OcpError: no start converged (carries the best iterate).
    """
    validate_mesh_options(mesh_tol, max_refinements)
    t0 = time.perf_counter()
    prepare_functions(base, layouts, compiled, progress)
    timing = {"compile": time.perf_counter() - t0}
    own = executor is None
    if own:
        n_starts = max(4, len(layouts) * len(time_scales))
        executor = process_pool(min(workers or os.cpu_count() or 1, n_starts))
    try:
        sols, table = multistart(
            base, layouts, time_scales, executor, None, stiffness_guesses, max_dynamics_gap,
            compiled, progress,
        )  # fmt: skip
        timing["starts"] = time.perf_counter() - t0 - timing["compile"]
        picks = []
        for family, members in FAMILIES.items():
            i = best_start(sols, table, [j for j, r in enumerate(table) if r["layout"] in members])
            if i is not None:
                picks.append((family, i))
        if not picks:
            raise OcpError(sols[max(range(len(sols)), key=lambda i: sols[i].apex_m)])
        wall = max(sols[i].build_time_s + sols[i].solve_time_s for _, i in picks)
        if progress is not None:
            names = ", ".join(f"{fam} ({table[i]['layout']})" for fam, i in picks)
            progress("refinement", 0, len(picks), f"refining the best of each family: {names}")
        futures = {
            executor.submit(_refine, sols[i], mesh_tol, max_refinements, wall): k
            for k, (_, i) in enumerate(picks)
        }
        refined: list = [None] * len(picks)
        for n, f in enumerate(as_completed(futures), 1):
            k = futures[f]
            refined[k] = f.result()
            if progress is not None:
                fam, sol = picks[k][0], refined[k][0]
                standing = leg_of(sol.settings).standing_com_height_m
                note = f"{fam} {sol.apex_m - standing:.4f} m on {sol.n_intervals} intervals"
                progress("refinement", n, len(picks), note)
    except BaseException:  # Ctrl-C or a failure: stop the workers now
        if own:
            stop_pool(executor)
        raise
    if own:
        executor.shutdown()
    timing["refinement"] = time.perf_counter() - t0 - timing["compile"] - timing["starts"]
    # the higher refined optimum; a converged mesh before one that is not
    chosen = max(
        range(len(picks)),
        key=lambda k: (refined[k][1]["converged"], round(refined[k][0].apex_m, 9), -k),
    )
    standing = leg_of(base).standing_com_height_m
    candidates = [
        {
            "family": fam,
            "layout": table[i]["layout"],
            "start": i,
            "first_mesh_jump_height_m": sols[i].apex_m - standing,
            "jump_height_m": sol.apex_m - standing,
            "rounds": len(rec["rounds"]) - 1,
            "intervals": sol.n_intervals,
            "converged": rec["converged"],
            "chosen": k == chosen,
        }
        for k, ((fam, i), (sol, rec)) in enumerate(zip(picks, refined, strict=True))
    ]
    sol, mesh = refined[chosen]
    if not math.isfinite(sol.apex_m):  # pragma: no cover - IPOPT returned NaN
        raise OcpError(sol)
    by_family = {fam: r[0] for (fam, _), r in zip(picks, refined, strict=True)}
    return JumpSearch(sol, table, mesh, candidates, by_family, timing)
