"""Benchmark of the default optimal-jump problem: build time, solve time, IPOPT iterations.

Builds the default problem (``flat`` layout: the link engaged while flat-footed, stiffness and
activation free, 15 intervals per phase, Hermite–Simpson collocation) several times and solves
it from the simulated-jump guess; prints medians and where IPOPT's time went. Goal on a 2-core
CPU: build < 1 s, solve < 1 s (a benchmark, not a test).

As a reference measured in the same run, the same problem is also solved with the other
transcription (RK4 multiple shooting on forward dynamics) and, with ``--casadi-derivatives``,
with CasADi's own automatic Jacobian and Hessian instead of the assembled ones.

With ``--compiled`` the NLP is generated as C and compiled (cached on disk by a hash of the
problem): the first build compiles, later builds load the library.

Then the mesh refinement of ``jumpctl solve`` (:func:`jumpctl.ocp.mesh.refine_jump`) is run
from that single solve: its rounds (intervals, apex, largest gap and violation, iterations,
time) and the time to the converged optimum beside the single solve, in the same run. With
``--multistart`` also the whole default ``jumpctl solve`` pipeline (every layout and guess,
then the refinement of the best) against the multistart alone.

With ``--main-job`` it times instead the whole default ``jumpctl solve`` as a user runs it
(a fresh process per run, wall and CPU time of the process and its workers), alternating with
the same command of a reference version of the code (``--reference REV``, a git revision,
exported into a temporary directory and imported from there), ``--repeat`` times each, and
prints the medians, their ratio and each run's optimum (jump height, layout, design) so that
"faster" and "the same answer" are measured in the same run. ``--cold`` gives every run an
empty cache of compiled functions (``JUMPCTL_CACHE``): the first run on a fresh machine.

Usage: python scripts/bench_ocp.py [--repeat 5] [--layout flat] [--nodes 15]
       [--transcription collocation] [--no-reference] [--casadi-derivatives] [--compiled]
       [--no-refine] [--multistart] [--expand]
       python scripts/bench_ocp.py --main-job [--reference REV] [--repeat 3] [--cold]
       [--solve-args "--no-link"] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import casadi as ca
from jumpctl.ocp.jump import JumpOcp, JumpOcpSettings
from jumpctl.ocp.mesh import refine_jump
from jumpctl.ocp.multistart import initial_guess_times, solve_jump
from jumpctl.ocp.presets import jump_setup
from jumpctl.ocp.transcription import TRANSCRIPTIONS

from jumpctl.model.leg import LegModel
from jumpctl.sim.robot import SimulationConfig, simulate

_PARTS = ("nlp_hess_l", "nlp_jac_g", "nlp_grad_f", "nlp_g", "nlp_f")


def _run(leg, settings, guess, repeat: int, compiled: bool = False, auto: bool = False) -> dict:
    builds, solves, iters, heights, parts = [], [], [], [], []
    arr, times = guess
    for _ in range(repeat):
        ocp = JumpOcp(leg, settings, compiled=compiled)
        if auto:  # CasADi's automatic derivatives of the whole NLP, for reference
            t0 = time.perf_counter()
            opts = {
                "ipopt": {
                    "print_level": 0,
                    "sb": "yes",
                    "tol": 1e-6,
                    "acceptable_tol": 1e-4,
                    "mu_strategy": "adaptive",
                    "max_iter": settings.max_iter,
                },
                "print_time": False,
            }
            ocp.solver = ca.nlpsol("auto", "ipopt", ocp.nlp, opts)
            ocp.build_time_s += time.perf_counter() - t0
        builds.append(ocp.build_time_s)
        x0 = ocp.guess_from_trajectory(arr["t"], arr["q"], arr["v"], arr["tau"], times, 10000.0)
        sol = ocp.solve(x0)
        solves.append(sol.solve_time_s)
        iters.append(sol.iterations)
        heights.append(sol.apex_m - leg.standing_com_height_m)
        st = ocp.solver.stats()
        parts.append({p: st.get(f"t_wall_{p}", 0.0) for p in _PARTS})
    return {
        "n_w": ocp.n_w,
        "build": statistics.median(builds),
        "build_range": (min(builds), max(builds)),
        "solve": statistics.median(solves),
        "solve_range": (min(solves), max(solves)),
        "iterations": iters[0],
        "status": sol.status,
        "height": heights[0],
        "parts": {p: statistics.median(x[p] for x in parts) for p in _PARTS},
    }


def _print(name: str, r: dict, repeat: int, goal: bool) -> None:
    tail = "   goal < 1 s" if goal else ""
    print(f"{name}: {r['n_w']} variables")
    lo, hi = r["build_range"]
    print(
        f"  build time : median {r['build']:.3f} s over {repeat} (min {lo:.3f}, max {hi:.3f}){tail}"
    )
    lo, hi = r["solve_range"]
    print(
        f"  solve time : median {r['solve']:.3f} s over {repeat} (min {lo:.3f}, max {hi:.3f}){tail}"
    )
    print(f"  iterations : {r['iterations']} ({r['status']}); jump height {r['height']:.4f} m")
    print("  in IPOPT's callbacks: " + ", ".join(f"{p} {t:.3f} s" for p, t in r["parts"].items()))


def _export(rev: str, into: Path) -> Path:
    """The package of git revision ``rev`` laid out importable under ``into`` (its root)."""
    repo = Path(__file__).resolve().parents[1]
    into.mkdir(parents=True, exist_ok=True)
    tar = subprocess.run(
        ["git", "-C", str(repo), "archive", rev, "jumpctl", "ocp", "urdf"],
        check=True,
        capture_output=True,
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=tar, check=True)
    # the installed layout: the top-level ocp/ and urdf/ are jumpctl.ocp and jumpctl.urdf
    (into / "ocp").rename(into / "jumpctl" / "ocp")
    (into / "urdf").rename(into / "jumpctl" / "urdf")
    return into


def _timed_solve(pythonpath: str | None, args: list[str], out: Path, cache: str | None) -> dict:
    """One ``jumpctl solve`` in a fresh process: wall and CPU [s] and its optimum."""
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    if cache:
        env["JUMPCTL_CACHE"] = cache
    cmd = [sys.executable, "-m", "jumpctl", "solve", *args, "--force", "--out", str(out)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode(errors="replace")
    proc.stdout.close()
    proc.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"bench: {' '.join(cmd)} failed:\n{err[-2000:]}")
    s = json.loads((out / "summary.json").read_text())
    return {
        "wall_s": wall,
        # the process and its reaped workers
        "cpu_s": usage.ru_utime + usage.ru_stime,
        "jump_height_m": s["plan"]["jump_height_m"],
        "replay_jump_height_m": s["replay"]["jump_height_m"],
        "layout": s["layout"],
        "stiffness_N_per_m": s["stiffness_N_per_m"],
        "activation_time_s": s["activation_time_s"],
        "intervals": (s.get("mesh") or {"rounds": [{"intervals": None}]})["rounds"][-1][
            "intervals"
        ],
        "converged": (s.get("mesh") or {}).get("converged"),
    }


def _main_job(a) -> int:
    """The default ``jumpctl solve``, this code against ``--reference``, alternated."""
    args = shlex.split(a.solve_args)
    work = Path(tempfile.mkdtemp(prefix="bench_main_job_"))
    versions = {"current": None}
    if a.reference:
        versions[f"reference {a.reference}"] = str(_export(a.reference, work / "reference"))
    runs: dict[str, list[dict]] = {name: [] for name in versions}
    for path in versions.values():  # warm the caches (compiled functions, models)
        if not a.cold:
            _timed_solve(path, args, work / "warm", None)
    for i in range(a.repeat):
        order = list(versions.items())
        for name, path in order if i % 2 == 0 else order[::-1]:
            cache = str(work / f"cache_{len(runs[name])}_{name[:3]}") if a.cold else None
            r = _timed_solve(path, args, work / f"run_{i}", cache)
            runs[name].append(r)
            print(
                f"{name}: run {len(runs[name])}: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s "
                f"CPU; jump {r['jump_height_m']:.5f} m ({r['layout']}, k "
                f"{r['stiffness_N_per_m']}, t_a {r['activation_time_s']}), replay "
                f"{r['replay_jump_height_m']:.5f} m, {r['intervals']} intervals",
                flush=True,
            )
    print(f"jumpctl solve {a.solve_args} ({'cold' if a.cold else 'warm'} cache), {a.repeat} runs:")
    table = {}
    for name, rs in runs.items():
        w = sorted(r["wall_s"] for r in rs)
        c = sorted(r["cpu_s"] for r in rs)
        hs = [r["jump_height_m"] for r in rs]
        table[name] = {
            "wall_median_s": statistics.median(w),
            "wall_min_s": w[0],
            "wall_max_s": w[-1],
            "cpu_median_s": statistics.median(c),
            "jump_heights_m": hs,
            "runs": rs,
        }
        print(
            f"  {name}: wall median {statistics.median(w):.1f} s (min {w[0]:.1f}, max "
            f"{w[-1]:.1f}), CPU median {statistics.median(c):.1f} s; jump heights "
            f"{min(hs):.6f}..{max(hs):.6f} m (spread {max(hs) - min(hs):.1e} m)"
        )
    if a.reference:
        cur, ref = (table[n] for n in versions)
        ratio = ref["wall_median_s"] / cur["wall_median_s"]
        dh = (cur["jump_heights_m"][0] - ref["jump_heights_m"][0]) / ref["jump_heights_m"][0]
        print(f"  ratio reference / current (wall medians): {ratio:.2f}")
        print(f"  optimum current vs reference: {100 * dh:+.3f} %")
        table["ratio_reference_over_current"] = ratio
    if a.json:
        Path(a.json).write_text(json.dumps(table, indent=2) + "\n")
    shutil.rmtree(work, ignore_errors=True)
    return 0


#: IPOPT settings compared by ``--linear-solvers`` (name, extra IPOPT options over the
#: project's). The project's default is ``LINEAR_SOLVER_OPTIONS`` (MUMPS, AMD, no scaling).
LINEAR_SOLVER_CASES = (
    ("MUMPS, IPOPT's defaults (ordering auto, scaling on)",
     {"mumps_pivot_order": 7, "mumps_scaling": 77, "mumps_permuting_scaling": 7}),
    ("MUMPS, AMD ordering, scaling on", {"mumps_scaling": 77, "mumps_permuting_scaling": 7}),
    ("MUMPS, ordering auto, no scaling", {"mumps_pivot_order": 7}),
    ("MUMPS, AMD, no scaling (jumpctl's default)", {}),
    ("MUMPS, AMF, no scaling", {"mumps_pivot_order": 2}),
    ("MUMPS, METIS, no scaling", {"mumps_pivot_order": 5}),
    ("SPRAL, its defaults", {"linear_solver": "spral"}),
    ("SPRAL, no scaling", {"linear_solver": "spral", "spral_scaling": "none"}),
    ("MUMPS (default) with a limited-memory Hessian",
     {"hessian_approximation": "limited-memory"}),
)  # fmt: skip


def _linear_solvers(a) -> int:
    """One start of the multistart under each IPOPT setting of :data:`LINEAR_SOLVER_CASES`."""
    from jumpctl.ocp.guesses import guess_sources, start_times
    from jumpctl.ocp.phases import LINEAR_SOLVER_OPTIONS

    setup = jump_setup("robot")
    k = a.stiffness if a.layout != "no_link" else None
    base = replace(setup.settings, layout=a.layout, stiffness_N_per_m=k)
    src = guess_sources(base, setup.leg, (a.layout,))["controller"]
    times = start_times(base, src, "controller", 1.0)
    arr = src.arrays
    print(
        f"one start: layout {a.layout}, k {k} N/m, time scale 1.0, the controller's guess; "
        f"median of {a.repeat}; jumpctl's default {LINEAR_SOLVER_OPTIONS}"
    )
    print("| setting | iterations | solve [s] | outside the callbacks [s] | jump [m] |")
    print("|---|---|---|---|---|")
    for name, extra in LINEAR_SOLVER_CASES:
        opts = dict(LINEAR_SOLVER_OPTIONS, **extra)
        settings = replace(base, ipopt_options=tuple(opts.items()))
        walls, pds, sol = [], [], None
        for _ in range(a.repeat):
            ocp = JumpOcp(setup.leg, settings)
            x0 = ocp.guess_from_trajectory(
                arr["t"], arr["q"], arr["v"], arr["tau"], times, flight_start_s=src.takeoff_s
            )
            sol = ocp.solve(x0)
            walls.append(sol.solve_time_s)
            st = ocp.solver.stats()
            calls = sum(st.get(f"t_wall_{p}", 0.0) for p in _PARTS)
            pds.append(sol.solve_time_s - calls)
        h = sol.apex_m - setup.leg.standing_com_height_m
        print(
            f"| {name} | {sol.iterations} | {statistics.median(walls):.2f} | "
            f"{statistics.median(pds):.2f} | {h:.4f} |",
            flush=True,
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--main-job", action="store_true", help="time the whole jumpctl solve")
    ap.add_argument("--reference", default=None, help="--main-job: git revision to compare")
    ap.add_argument("--cold", action="store_true", help="--main-job: empty cache every run")
    ap.add_argument("--solve-args", default="", help="--main-job: extra jumpctl solve flags")
    ap.add_argument("--json", default=None, help="--main-job: write the numbers here")
    ap.add_argument(
        "--linear-solvers",
        action="store_true",
        help="one start under IPOPT's linear solvers, orderings and Hessian modes",
    )
    ap.add_argument(
        "--stiffness", type=float, default=2000.0, help="--linear-solvers: fixed k [N/m]"
    )
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--layout", default="flat", choices=["no_link", "flat", "toe"])
    ap.add_argument("--nodes", type=int, default=15)
    ap.add_argument("--transcription", default="collocation", choices=sorted(TRANSCRIPTIONS))
    ap.add_argument("--no-reference", action="store_true", help="skip the other transcription")
    ap.add_argument(
        "--casadi-derivatives",
        action="store_true",
        help="also solve with CasADi's automatic derivatives of the whole NLP (reference)",
    )
    ap.add_argument("--compiled", action="store_true", help="benchmark the compiled NLP")
    ap.add_argument("--no-refine", action="store_true", help="skip the mesh refinement")
    ap.add_argument(
        "--expand",
        action="store_true",
        help="also solve with the NLP expanded to SX (JumpOcpSettings.expand), same run",
    )
    ap.add_argument(
        "--multistart", action="store_true", help="also time the whole default jumpctl solve"
    )
    a = ap.parse_args(argv)
    if a.main_job:
        return _main_job(a)
    if a.linear_solvers:
        return _linear_solvers(a)
    settings = JumpOcpSettings(layout=a.layout, nodes=a.nodes, transcription=a.transcription)
    leg = LegModel(armature_kg_m2=settings.actuators.armature())
    sim = simulate(SimulationConfig(link=None), leg)
    s, arr = sim.summary, sim.arrays
    times = initial_guess_times(a.layout, s["heel_off_time_s"], s["takeoff_time_s"], 1.0)
    guess = (arr, times)
    print(f"problem: layout {a.layout}, {a.nodes} intervals/phase")
    if a.compiled:
        first = JumpOcp(leg, settings, compiled=True)  # compiles unless cached
        print(f"first build (compiles unless cached): {first.build_time_s:.3f} s")
    main_r = _run(leg, settings, guess, a.repeat, compiled=a.compiled)
    mode = "compiled C" if a.compiled else "CasADi virtual machine"
    _print(f"{TRANSCRIPTIONS[a.transcription]} ({mode})", main_r, a.repeat, goal=True)
    if not a.no_reference:
        other = next(t for t in TRANSCRIPTIONS if t != a.transcription)
        ref = _run(leg, replace(settings, transcription=other), guess, a.repeat)
        _print(f"reference, {TRANSCRIPTIONS[other]}", ref, a.repeat, goal=False)
        print(f"  solve-time ratio reference / default: {ref['solve'] / main_r['solve']:.2f}")
    if a.expand:
        ex = _run(leg, replace(settings, expand=True), guess, a.repeat)
        _print("reference, the NLP expanded to SX", ex, a.repeat, goal=False)
        print(f"  solve-time ratio expanded / default: {ex['solve'] / main_r['solve']:.2f}")
    if a.casadi_derivatives:
        auto = _run(leg, settings, guess, a.repeat, auto=True)
        _print(
            "reference, CasADi's automatic derivatives (MX; its build also counts jumpctl's own "
            "derivative build, which it then does not use)",
            auto,
            a.repeat,
            goal=False,
        )
        print(f"  solve-time ratio reference / default: {auto['solve'] / main_r['solve']:.2f}")
    if not a.no_refine:
        _refinement(leg, settings, guess)
    if a.multistart:
        _pipeline()
    return 0


def _print_rounds(record: dict) -> None:
    for i, r in enumerate(record["rounds"]):
        print(
            f"  round {i}: {r['intervals']} intervals, apex {r['apex_m']:.5f} m, max gap "
            f"{r['max_gap']:.1e}, max violation {r['max_violation']:.1e}, {r['iterations']} "
            f"iterations, {r['time_s']:.2f} s"
        )
    change = record["apex_change_last_round"]
    print(
        f"  converged: {record['converged']} (last apex change "
        + (f"{100 * change:.3f} %)" if change is not None else "-)")
    )


def _refinement(leg, settings, guess) -> None:
    """Single solve, then its refinement to a converged mesh, timed in the same run."""
    arr, times = guess
    t0 = time.perf_counter()
    ocp = JumpOcp(leg, settings)
    sol = ocp.solve(ocp.guess_from_trajectory(arr["t"], arr["q"], arr["v"], arr["tau"], times))
    single = time.perf_counter() - t0
    _, record = refine_jump(leg, sol, wall_s=single)
    total = time.perf_counter() - t0
    print(f"mesh refinement from the single solve (build + solve {single:.2f} s):")
    _print_rounds(record)
    print(f"  time to the converged optimum: {total:.2f} s (single solve {single:.2f} s)")


def _pipeline() -> None:
    """The default ``jumpctl solve``: multistart over every layout, then the refinement."""
    setup = jump_setup("robot")
    t0 = time.perf_counter()
    sol, _ = solve_jump(
        setup.settings, setup.layouts, stiffness_guesses=setup.stiffness_guesses_N_per_m
    )
    multi = time.perf_counter() - t0
    _, record = refine_jump(setup.leg, sol, wall_s=multi)
    total = time.perf_counter() - t0
    print(f"default jumpctl solve pipeline: multistart {multi:.2f} s ({sol.settings.layout} best)")
    _print_rounds(record)
    print(f"  multistart + refinement: {total:.2f} s (multistart alone {multi:.2f} s)")


if __name__ == "__main__":
    raise SystemExit(main())
