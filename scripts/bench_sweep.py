"""Benchmark: cases per second of the activation × stiffness sweep, one core vs all cores.

Both are measured in the same run on the same grid (the chapter's mean subject), as the median
of several repetitions, each in a fresh directory (no resumed cases) and with a fresh process
pool, so the per-worker prefix simulation is included. A third figure, the one-core rate
without the shared prefix, shows what the prefix saves. A benchmark, not a test.

Usage: python scripts/bench_sweep.py [--repeat 3] [--n-k 4] [--n-t 8]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from dataclasses import replace

import numpy as np

from jumpctl.model.human import HumanLink, HumanSubject
from jumpctl.model.link import Activation
from jumpctl.sim.human import HumanJumpConfig, human_leg, simulate_human
from jumpctl.study.sweep import SweepSpec, cases_for, run_cases


def _rate(cases, workers: int) -> float:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        run_cases(cases, d, workers=workers, progress=False)
        return len(cases) / (time.perf_counter() - t0)


def _rate_no_prefix(cases) -> float:
    subj = HumanSubject()
    leg = human_leg(subj)
    base = HumanJumpConfig(subject=subj, simulate_flight=False)
    t0 = time.perf_counter()
    for c in cases:
        cfg = replace(
            base,
            link=HumanLink(c.k_ga_N_per_m, c.k_at_N_per_m, c.damping_N_s_per_m),
            activation=Activation(time_s=c.activation_time_s, knee_angle_rad=None),
        )
        simulate_human(cfg, leg)
    return len(cases) / (time.perf_counter() - t0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--n-k", type=int, default=4)
    ap.add_argument("--n-t", type=int, default=8)
    a = ap.parse_args(argv)
    spec = SweepSpec(
        stiffness_N_per_m=tuple(np.geomspace(2e5, 3.2e6, a.n_k).tolist()),
        activation_times_s=tuple(np.linspace(0.55, 0.84, a.n_t).tolist()),
    )
    cases = cases_for([HumanSubject()], spec)
    n = os.cpu_count() or 1
    human_leg(HumanSubject())  # URDF cache warm for both
    one = statistics.median(_rate(cases, 1) for _ in range(a.repeat))
    many = statistics.median(_rate(cases, n) for _ in range(a.repeat))
    plain = statistics.median(
        _rate_no_prefix(cases[: max(4, len(cases) // 4)]) for _ in range(a.repeat)
    )
    print(f"grid: {len(cases)} cases ({a.n_k} stiffnesses x {a.n_t} activation instants)")
    print(f"one core:          {one:6.2f} cases/s (median of {a.repeat})")
    print(f"all {n} cores:       {many:6.2f} cases/s  ({many / one:.2f}x one core)")
    print(
        f"one core, no prefix: {plain:6.2f} cases/s  (the shared prefix gives {one / plain:.2f}x)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
