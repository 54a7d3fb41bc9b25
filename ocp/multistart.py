"""Multi-start solution of the optimal jump: phase layouts × initial guesses, in parallel.

The problem is strongly multi-modal: where the link engages (while flat-footed or after heel-off)
and the initial guess can move the optimum by tens of per cent. :func:`solve_jump` therefore
solves every layout from several guesses (the controller-based simulation of the same robot,
time-scaled), keeps the best feasible optimum and reports the spread. With the stiffness free,
each start of a link layout is a continuation in the stiffness: the optimum at the start's
stiffness guess first, then the stiffness released from it. Started with the stiffness free,
IPOPT found poor local optima: on the default robot the `toe` starts reached 0.25–0.41 m
(0.5297 m without the link), the same starts through the fixed-stiffness optima 0.537–0.539 m,
every one with the stiffness on its lower bound. Where the robot's controller cannot jump the
model (a human, a 3 N·m ankle), the guess is the squat at rest; a no-link start from it is solved
directly and also without the flight first, then with the flight from that optimum, and the
better valid one is kept (from the squat alone IPOPT ended on tiptoe: human 0.07–0.08 m against
0.22–0.23 m through the take-off-only optimum). Work is spread over a
``concurrent.futures`` executor (a process pool by default; pass your own, e.g. a Dask or Ray
executor, to run elsewhere).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from concurrent.futures import Executor, Future, as_completed
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin
from jumpctl.ocp.guesses import (
    GUESSES,
    GuessSource,
    chapter_layout,
    guess_sources,
    initial_guess_times,
    start_times,
)
from jumpctl.ocp.jump import LAYOUTS, JumpOcp, JumpOcpSettings
from jumpctl.ocp.mesh import KEEP_BASIN_IPOPT
from jumpctl.ocp.replay import dynamics_gaps
from jumpctl.ocp.solution import OcpSolution

from jumpctl.exceptions import OcpError, ParameterError
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.posture import squat_posture
from jumpctl.parallel import process_pool, stop_pool

__all__ = [
    "OcpError",
    "Candidate",
    "SerialExecutor",
    "GuessSource",
    "GUESSES",
    "solve_jump",
    "multistart",
    "best_start",
    "start_candidates",
    "guess_sources",
    "leg_of",
    "check_feasible_start",
    "initial_guess_times",
]


class SerialExecutor(Executor):
    """A ``concurrent.futures`` executor that runs each task at once in this process."""

    def submit(self, fn, /, *args, **kwargs):  # noqa: D102
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # handed to the caller through the future
            fut.set_exception(exc)
        return fut


@dataclass(frozen=True)
class Candidate:
    """One start: a layout, a time scale of the guess, an initial stiffness and its guess."""

    layout: str
    time_scale: float
    stiffness_guess: float | None = None
    guess: str = "controller"


def check_feasible_start(leg: LegModel, settings: JumpOcpSettings) -> None:
    """Raise a plain :class:`ParameterError` if the motors cannot even hold the squat."""
    q = squat_posture(leg, settings.squat)
    m, d = leg.models[Contact.FLAT_FOOT], leg.datas[Contact.FLAT_FOOT]
    need = pin.computeGeneralizedGravity(m, d, q)
    for j, name in enumerate(("ankle", "knee", "hip")):
        a = settings.actuators.joints[name]
        cap = a.stall_torque_Nm if a is not None else 0.0
        if abs(need[j]) > cap + 1e-9 and not (a is None and name == "ankle"):
            raise ParameterError(
                f"torque limit at the {name}",
                round(cap, 3),
                f"cannot hold the squat, which needs {abs(need[j]):.2f} N m: the robot cannot "
                "be lifted with these actuators",
            )


def _starts(base: JumpOcpSettings, layout: str, scales, stiffness_guesses) -> list[tuple]:
    """(time scale, stiffness guess) of every start of a layout from the controller's guess."""
    if layout == "no_link" or base.stiffness_N_per_m is not None:
        return [(s, base.stiffness_N_per_m) for s in scales]
    return [(s, k) for s in scales for k in stiffness_guesses]


#: The NLPs a worker process has built, by their settings (a start reuses its layout's NLP:
#: IPOPT keeps no state between two solves of one solver, so a start's result does not depend
#: on what its worker solved before, which a test checks; a build costs 0.3-0.6 s).
_BUILT: dict[str, JumpOcp] = {}
_LEGS: dict[str, LegModel] = {}


def _problem(settings: JumpOcpSettings, compiled: bool) -> JumpOcp:
    """This process's NLP of ``settings`` (built on first use)."""
    key = repr((settings, compiled))
    if key not in _BUILT:
        if len(_BUILT) >= 12:  # mesh rounds and studies bring new meshes: keep a few
            _BUILT.pop(next(iter(_BUILT)))
        _BUILT[key] = JumpOcp(leg_of(settings), settings, compiled=compiled)
    return _BUILT[key]


def leg_of(settings: JumpOcpSettings) -> LegModel:
    """This process's leg model of ``settings`` (its URDF and the actuators' armature)."""
    key = repr((settings.urdf_path, settings.actuators))
    if key not in _LEGS:
        _LEGS[key] = LegModel(settings.urdf_path, armature_kg_m2=settings.actuators.armature())
    return _LEGS[key]


def _solve_starts(
    base: JumpOcpSettings,
    layout: str,
    starts: tuple[tuple[float, float | None], ...],
    compiled: bool = False,
    max_dynamics_gap: float = 0.1,
    source: GuessSource | None = None,
    guess: str = "controller",
):
    """Solve one layout's NLP from each (time scale, stiffness guess) of one guess source.

    Runs in a worker process (the layout's NLPs are built once per process, see
    :func:`_problem`). Returns one (solution, first solve, static start) triple per start:
    the first solve is the continuation's optimum at the guessed stiffness (a link layout
    with the stiffness free), None otherwise; the static start is, for a no-link start from
    the squat at rest, its three solves by name (``direct``, ``without_flight``,
    ``then_flight``; the solution is the better valid of the first and the last), None
    otherwise. ``max_dynamics_gap`` is :func:`solve_jump`'s; ``source`` the guess (default:
    the controller's, simulated here).
    """
    settings = replace(base, layout=layout)
    if layout == "no_link":
        settings = replace(settings, stiffness_N_per_m=None, activation_time_s=None)
    leg = leg_of(settings)
    if source is None:
        source = guess_sources(base, leg, (layout,))["controller"]
    arrays, tt = source.arrays, source.takeoff_s
    continuation = layout != "no_link" and settings.stiffness_N_per_m is None
    ocp = _problem(settings, compiled)
    # a static first guess has no take-off: its flight is 20 ms at rest, and from it IPOPT
    # ended on tiptoe (human, no link: 0.07-0.10 m from 6 such starts). Such a start is also
    # solved without the flight first (the take-off state's ballistic apex), then with the
    # flight from that optimum (0.222-0.233 m from 5 time scales), and the better kept
    takeoff_first = None
    if layout == "no_link" and source.static and settings.flight != "none":
        takeoff_first = _problem(replace(settings, flight="none"), compiled)
    keep = None
    if continuation:
        keep_opts = (*settings.ipopt_options, *KEEP_BASIN_IPOPT.items())
        keep = _problem(replace(settings, ipopt_options=keep_opts), compiled)
    out = []
    for scale, k_guess in starts:
        times = start_times(settings, source, guess, scale)
        flight_start = None
        if settings.flight != "none":  # the source's own flight from its take-off
            flight_start = tt
        guess_args = (arrays["t"], arrays["q"], arrays["v"], arrays["tau"], times)
        if not continuation:
            x0 = ocp.guess_from_trajectory(
                *guess_args, stiffness=k_guess or 10000.0, flight_start_s=flight_start
            )
            direct = ocp.solve(x0)
            if takeoff_first is None:
                out.append((direct, None, None))
                continue
            first = takeoff_first.solve(takeoff_first.guess_from_trajectory(*guess_args))
            then = ocp.solve(_seed(ocp, first))
            kept = max(
                (direct, then),
                key=lambda x: (
                    _valid(x, _push_off_gap(leg, x), max_dynamics_gap),
                    x.success,
                    x.apex_m,
                ),
            )
            out.append(
                (kept, None, {"direct": direct, "without_flight": first, "then_flight": then})
            )
            continue
        # a continuation in the stiffness: the optimum at the guessed stiffness first, then
        # the stiffness released from there (the free problem's decision vector is the fixed
        # one's with k in front), first in that optimum's basin, then, if that fails or ends
        # lower, with IPOPT's own start, keeping the better
        fixed = _problem(replace(settings, stiffness_N_per_m=k_guess), compiled)
        at_k = fixed.solve(fixed.guess_from_trajectory(*guess_args, flight_start_s=flight_start))
        x_k = np.concatenate([[k_guess], at_k.x])
        sol = keep.solve(x_k)
        if not sol.success or (at_k.success and sol.apex_m < at_k.apex_m):
            retry = ocp.solve(x_k)
            if retry.success and (not sol.success or retry.apex_m > sol.apex_m):
                sol = retry
        out.append((sol, at_k, None))
    return out


def _push_off_gap(leg: LegModel, sol: OcpSolution) -> float:
    """The push-off's dynamics gap (the flight's is not counted; see :func:`solve_jump`)."""
    return dynamics_gaps(leg, sol, push_off_only=True)


def _valid(sol: OcpSolution, gap: float, max_dynamics_gap: float) -> bool:
    """A start counts: converged, and its push-off agrees with Pinocchio's integration."""
    return bool(sol.success and gap <= max_dynamics_gap)


def _solve_record(sol: OcpSolution, standing_com_height_m: float) -> dict:
    """One solve's line in the multistart table: status, iterations, time, jump height [m]."""
    return {
        "status": sol.status,
        "success": sol.success,
        "iterations": sol.iterations,
        "solve_time_s": sol.solve_time_s,
        "jump_height_m": sol.apex_m - standing_com_height_m,
    }


def _seed(ocp: JumpOcp, sol: OcpSolution) -> np.ndarray:
    """``ocp``'s decision vector interpolated from another problem's solution ``sol``."""
    push = sol.durations_s[: sol.settings.takeoff_phase + 1]
    return ocp.guess_from_trajectory(
        sol.t,
        sol.q6,
        sol.v6,
        sol.tau,
        list(push),
        stiffness=sol.stiffness_N_per_m,
        flight_start_s=float(sum(push)),
    )


def start_candidates(
    base: JumpOcpSettings,
    layouts: tuple[str, ...],
    time_scales: tuple[float, ...],
    stiffness_guesses: tuple[float, ...],
    sources: dict[str, GuessSource],
) -> list[Candidate]:
    """Every start of a multistart, in the order of its table.

    Per layout the controller guess at each time scale (and stiffness guess, for a free
    stiffness); then the chapter's link jump (:func:`guess_sources`) if its layout is tried.
    """
    cands = [
        Candidate(lay, ts, k)
        for lay in layouts
        for ts, k in _starts(base, lay, time_scales, stiffness_guesses)
    ]
    chapter = sources.get("chapter_link")
    if chapter is not None and chapter_layout(chapter) in layouts:
        k = base.stiffness_N_per_m or chapter.stiffness_N_per_m
        cands.append(Candidate(chapter_layout(chapter), 1.0, k, "chapter_link"))
    return cands


def multistart(
    base: JumpOcpSettings,
    layouts: tuple[str, ...],
    time_scales: tuple[float, ...] = (1.0, 0.8),
    executor: Executor | None = None,
    workers: int | None = None,
    stiffness_guesses: tuple[float, ...] = (2000.0, 20000.0),
    max_dynamics_gap: float = 0.1,
    compiled: bool = False,
    progress: Callable[[str, int, int, str], None] | None = None,
) -> tuple[list[OcpSolution], list[dict]]:
    """Solve every start (:func:`start_candidates`); every solution and the whole table.

    Args:
        base: Settings shared by all starts (the layout is overridden per start).
        layouts: Phase layouts to try.
        time_scales: Time scalings of the simulated-jump guess.
        executor: A ``concurrent.futures`` executor; default a process pool of ``workers``.
        workers: Worker processes for the default pool (default: all cores).
        stiffness_guesses: Stiffnesses the link layouts' starts are first solved at when the
            stiffness is free, before it is released [N/m].
        max_dynamics_gap: A converged start counts only if re-integrating its push-off's
            intervals with Pinocchio moves no state by more than this (rad, rad/s mixed).
        compiled: Solve compiled NLPs (see :class:`~jumpctl.ocp.jump.JumpOcp`).
        progress: Called as ``progress("starts", done, total, note)`` as the starts finish.

    Returns:
        (solutions, table): one per start, in the table's order; a row's ``valid`` says
        whether its start counts (converged, push-off gap within ``max_dynamics_gap``).
    """
    leg = leg_of(base)
    check_feasible_start(leg, base)
    if not layouts:
        raise ParameterError("layouts", layouts, "need at least one phase layout")
    unknown = [lay for lay in layouts if lay not in LAYOUTS]
    if unknown:
        raise ParameterError("layouts", unknown, f"must be among {sorted(LAYOUTS)}")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise ParameterError("workers", workers, "must be an integer >= 1")
    for ts in time_scales:
        if not (math.isfinite(ts) and ts > 0):
            raise ParameterError("time_scales", time_scales, "must be positive")
    sources = guess_sources(base, leg, layouts)
    cands = start_candidates(base, layouts, time_scales, stiffness_guesses, sources)
    # One task per start: the starts' solve times differ by 10x, and a task per layout left
    # one worker running the slowest starts in a row. The link layouts' starts go first (the
    # slowest), so that the short ones fill the gaps at the end; the table keeps cands' order.
    order = sorted(range(len(cands)), key=lambda i: cands[i].layout == "no_link")
    own = executor is None
    if own:
        n = workers or os.cpu_count() or 1
        executor = process_pool(min(n, len(cands)))  # workers die with this process
    try:
        futures = [
            executor.submit(
                _solve_starts,
                base,
                cands[i].layout,
                ((cands[i].time_scale, cands[i].stiffness_guess),),
                compiled,
                max_dynamics_gap,
                sources[cands[i].guess],
                cands[i].guess,
            )
            for i in order
        ]
        if progress is not None:
            done, best = 0, -math.inf
            progress("starts", 0, len(futures), f"{len(futures)} starts")
            for f in as_completed(futures):
                done += 1
                ok = [x.apex_m for x, _, _ in f.result() if x.success]
                best = max([best, *ok])
                shown = f"{best - leg.standing_com_height_m:.4f} m" if best > -math.inf else "-"
                progress("starts", done, len(futures), f"best jump so far {shown}")
        sols: list = [None] * len(cands)
        at_k: list = [None] * len(cands)
        static: list = [None] * len(cands)
        for i, f in zip(order, futures, strict=True):
            ((sols[i], at_k[i], static[i]),) = f.result()
    except BaseException:  # Ctrl-C or a failed start: do not wait for the other solves
        if own:
            stop_pool(executor)
        raise
    if own:
        executor.shutdown()
    standing = leg.standing_com_height_m
    table = [
        {
            "layout": c.layout,
            "time_scale": c.time_scale,
            "stiffness_guess_N_per_m": c.stiffness_guess,
            "guess": c.guess,
            **_solve_record(s, standing),
            "stiffness_N_per_m": s.stiffness_N_per_m,
            "activation_time_s": s.activation_time_s,
            # the continuation's first solve, at the guessed stiffness (free stiffness only)
            "at_stiffness_guess": None if a is None else _solve_record(a, standing),
            # a no-link start from a static guess: solved directly, and without the flight
            # first, then with it from there (the better is the row's)
            "static_start": None
            if r is None
            else {key: _solve_record(x, standing) for key, x in r.items()},
        }
        for c, s, a, r in zip(cands, sols, at_k, static, strict=True)
    ]
    # an optimum is only kept if its push-off's intervals agree with Pinocchio's integration
    # (an optimiser using their collocation error raises the apex). The flight's are not
    # counted: the apex is the take-off state's, whatever the joints do in the air, and its
    # coarse last intervals (55 ms for the 0.4 s rise of the free squat's 0.8 m jump) had
    # gaps of 0.4 rad/s that rejected every start; the mesh refinement resolves them
    gaps = [_push_off_gap(leg, s) for s in sols]
    for row, s, gap in zip(table, sols, gaps, strict=True):
        row["dynamics_gap"] = gap
        row["valid"] = _valid(s, gap, max_dynamics_gap)
    return sols, table


def best_start(sols: list[OcpSolution], table: list[dict], rows=None) -> int | None:
    """Index of the best valid start among ``rows`` (default all), None if there is none.

    The highest apex (rounded to 1 nm, so that equal optima compare equal on every
    machine), the first such start on a tie.
    """
    ok = [i for i in (range(len(sols)) if rows is None else rows) if table[i]["valid"]]
    if not ok:
        return None
    return max(ok, key=lambda i: (round(sols[i].apex_m, 9), -i))


def solve_jump(
    base: JumpOcpSettings,
    layouts: tuple[str, ...],
    time_scales: tuple[float, ...] = (1.0, 0.8),
    executor: Executor | None = None,
    workers: int | None = None,
    stiffness_guesses: tuple[float, ...] = (2000.0, 20000.0),
    max_dynamics_gap: float = 0.1,
    compiled: bool = False,
    progress: Callable[[str, int, int, str], None] | None = None,
) -> tuple[OcpSolution, list[dict]]:
    """Solve every start and return the best optimum and the whole table.

    The arguments are :func:`multistart`'s.

    Raises:
        OcpError: no start converged (carries the best iterate).
    """
    sols, table = multistart(
        base, layouts, time_scales, executor, workers, stiffness_guesses, max_dynamics_gap,
        compiled, progress,
    )  # fmt: skip
    best = best_start(sols, table)
    if best is None:
        raise OcpError(sols[max(range(len(sols)), key=lambda i: sols[i].apex_m)])
    return sols[best], table
