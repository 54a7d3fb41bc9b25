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
from jumpctl.ocp.jump import LAYOUTS, JumpOcp, JumpOcpSettings
from jumpctl.ocp.mesh import KEEP_BASIN_IPOPT
from jumpctl.ocp.replay import dynamics_gaps
from jumpctl.ocp.solution import OcpSolution

from jumpctl.exceptions import OcpError, ParameterError
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.posture import squat_posture
from jumpctl.parallel import process_pool
from jumpctl.sim.robot import SimulationConfig, simulate

__all__ = [
    "OcpError",
    "Candidate",
    "SerialExecutor",
    "solve_jump",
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
    """One start: a layout, a time scale of the guess and an initial stiffness."""

    layout: str
    time_scale: float
    stiffness_guess: float | None = None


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


def initial_guess_times(
    layout: str, heel_off_s: float, takeoff_s: float, scale: float
) -> list[float]:
    """Phase durations of a guess from a simulated jump's heel-off and take-off times."""
    th = max(heel_off_s, 0.02)
    tt = max(takeoff_s, th + 0.02)
    base = {
        "no_link": [th, 0.5 * (tt - th), 0.5 * (tt - th)],
        "flat": [0.5 * th, 0.5 * th, tt - th],
        "toe": [th, 0.5 * (tt - th), 0.5 * (tt - th)],
    }[layout]
    return [scale * x for x in base]


def _guess_source(settings: JumpOcpSettings, leg: LegModel):
    """A simulated jump of the same robot (controller of jumpctl.simulate), or None."""
    cfg = SimulationConfig(
        link=None,
        actuators=settings.actuators,
        squat=settings.squat,
        friction_coefficient=settings.friction_coefficient,
        urdf_path=settings.urdf_path,
    )
    try:
        r = simulate(cfg, leg)
    except ParameterError:
        return None
    s = r.summary
    if not s["took_off"]:
        return None
    return r.arrays, s["heel_off_time_s"] or 0.4 * s["takeoff_time_s"], s["takeoff_time_s"]


def _static_guess(leg: LegModel, settings: JumpOcpSettings):
    q = squat_posture(leg, settings.squat)
    tau = pin.computeGeneralizedGravity(
        leg.models[Contact.FLAT_FOOT], leg.datas[Contact.FLAT_FOOT], q
    )
    t = np.linspace(0.0, 0.3, 31)
    q6 = np.tile(np.concatenate([np.zeros(3), q]), (t.size, 1))
    return {"t": t, "q": q6, "v": np.zeros_like(q6), "tau": np.tile(tau, (t.size, 1))}, 0.15, 0.3


def _starts(base: JumpOcpSettings, layout: str, scales, stiffness_guesses) -> list[tuple]:
    """(time scale, stiffness guess) of every start of a layout."""
    if layout == "no_link" or base.stiffness_N_per_m is not None:
        return [(s, base.stiffness_N_per_m) for s in scales]
    return [(s, k) for s in scales for k in stiffness_guesses]


def _solve_starts(
    base: JumpOcpSettings,
    layout: str,
    starts: tuple[tuple[float, float | None], ...],
    compiled: bool = False,
    max_dynamics_gap: float = 0.1,
):
    """Build one layout's NLP once and solve it from each (time scale, stiffness guess).

    Runs in a worker process. Returns one (solution, first solve, static start) triple per
    start: the first solve is the continuation's optimum at the guessed stiffness (a link
    layout with the stiffness free), None otherwise; the static start is, for a no-link start
    from the squat at rest, its three solves by name (``direct``, ``without_flight``,
    ``then_flight``; the solution is the better valid of the first and the last), None
    otherwise. ``max_dynamics_gap`` is :func:`solve_jump`'s.
    """
    leg = LegModel(base.urdf_path, armature_kg_m2=base.actuators.armature())
    settings = replace(base, layout=layout)
    if layout == "no_link":
        settings = replace(settings, stiffness_N_per_m=None, activation_time_s=None)
    source = _guess_source(settings, leg)
    arrays, th, tt = source or _static_guess(leg, settings)
    continuation = layout != "no_link" and settings.stiffness_N_per_m is None
    ocp = JumpOcp(leg, settings, compiled=compiled)
    # a static first guess has no take-off: its flight is 20 ms at rest, and from it IPOPT
    # ended on tiptoe (human, no link: 0.07-0.10 m from 6 such starts). Such a start is also
    # solved without the flight first (the take-off state's ballistic apex), then with the
    # flight from that optimum (0.222-0.233 m from 5 time scales), and the better kept
    takeoff_first = None
    if layout == "no_link" and source is None and settings.flight != "none":
        takeoff_first = JumpOcp(leg, replace(settings, flight="none"), compiled=compiled)
    keep = None
    if continuation:
        keep_opts = (*settings.ipopt_options, *KEEP_BASIN_IPOPT.items())
        keep = JumpOcp(leg, replace(settings, ipopt_options=keep_opts), compiled=compiled)
    lo, hi = settings.phase_duration_bounds_s
    out = []
    for scale, k_guess in starts:
        times = [float(np.clip(x, lo, hi)) for x in initial_guess_times(layout, th, tt, scale)]
        if settings.activation_time_s is not None:  # put the boundary where it must be
            n_before = 1 if layout == "flat" else 2
            total = sum(times)
            times[n_before - 1] = max(settings.activation_time_s - sum(times[: n_before - 1]), lo)
            times[-1] = max(total - sum(times[:-1]), lo)
        flight_start = None
        if settings.flight != "none":  # the source's own flight from its take-off
            flight_start = tt
        guess = (arrays["t"], arrays["q"], arrays["v"], arrays["tau"], times)
        if not continuation:
            x0 = ocp.guess_from_trajectory(
                *guess, stiffness=k_guess or 10000.0, flight_start_s=flight_start
            )
            direct = ocp.solve(x0)
            if takeoff_first is None:
                out.append((direct, None, None))
                continue
            first = takeoff_first.solve(takeoff_first.guess_from_trajectory(*guess))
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
        fixed = JumpOcp(leg, replace(settings, stiffness_N_per_m=k_guess), compiled=compiled)
        at_k = fixed.solve(fixed.guess_from_trajectory(*guess, flight_start_s=flight_start))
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


def solve_jump(
    base: JumpOcpSettings,
    layouts: tuple[str, ...],
    time_scales: tuple[float, ...] = (1.0, 0.8),
    executor: Executor | None = None,
    workers: int | None = None,
    stiffness_guesses: tuple[float, ...] = (2000.0, 20000.0),
    max_dynamics_gap: float = 0.1,
    compiled: bool = False,
    progress: Callable[[str], None] | None = None,
) -> tuple[OcpSolution, list[dict]]:
    """Solve every (layout, guess) start and return the best optimum and the whole table.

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
        progress: Called with one line of text as each layout's starts finish.

    Raises:
        OcpError: no start converged (carries the best iterate).
    """
    leg = LegModel(base.urdf_path, armature_kg_m2=base.actuators.armature())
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
    cands = [
        Candidate(lay, ts, k)
        for lay in layouts
        for ts, k in _starts(base, lay, time_scales, stiffness_guesses)
    ]
    # One task per start: the starts' solve times differ by 10x (5…70 s on the default
    # solve), and a task per layout, or per (layout, time scale), left one worker running
    # the slowest starts in a row; building a layout's NLP again costs well under a second.
    # The link layouts' starts go first (the slowest: 7–65 s against 3–5 s without the
    # link), so that the short ones fill the gaps at the end; the table keeps cands' order.
    order = sorted(range(len(cands)), key=lambda i: cands[i].layout == "no_link")
    tasks = [(cands[i].layout, ((cands[i].time_scale, cands[i].stiffness_guess),)) for i in order]
    own = executor is None
    if own:
        n = workers or os.cpu_count() or 1
        executor = process_pool(min(n, len(tasks)))  # workers die with this process
    try:
        futures = [
            executor.submit(_solve_starts, base, lay, starts, compiled, max_dynamics_gap)
            for lay, starts in tasks
        ]
        if progress is not None:
            done, best = 0, -math.inf
            for f in as_completed(futures):
                done += 1
                ok = [x.apex_m for x, _, _ in f.result() if x.success]
                best = max([best, *ok])
                shown = f"{best - leg.standing_com_height_m:.4f} m" if best > -math.inf else "-"
                progress(f"{done}/{len(futures)} starts solved; best jump so far {shown}")
        sols: list = [None] * len(cands)
        at_k: list = [None] * len(cands)
        static: list = [None] * len(cands)
        for i, f in zip(order, futures, strict=True):
            ((sols[i], at_k[i], static[i]),) = f.result()
    except BaseException:  # Ctrl-C or a failed start: do not wait for the other solves
        if own:
            executor.shutdown(wait=False, cancel_futures=True)  # workers die with us
        raise
    if own:
        executor.shutdown()
    standing = leg.standing_com_height_m
    table = [
        {
            "layout": c.layout,
            "time_scale": c.time_scale,
            "stiffness_guess_N_per_m": c.stiffness_guess,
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
    ok = [i for i, s in enumerate(sols) if table[i]["valid"]]
    if not ok:
        best = max(range(len(sols)), key=lambda i: sols[i].apex_m)
        raise OcpError(sols[best])
    best = max(ok, key=lambda i: (round(sols[i].apex_m, 9), -i))
    return sols[best], table
