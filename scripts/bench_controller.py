"""Benchmark: one controller step and one simulated second, beside the bare Pinocchio calls.

Prints medians over several repetitions and the ratios to the Pinocchio calls each needs,
measured in the same run (a benchmark, not a test).

Usage: python scripts/bench_controller.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin

from jumpctl import SimulationConfig, simulate
from jumpctl.control import JumpControllerParams, SquatJumpController
from jumpctl.model.actuators import ActuatorSet
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.link import LinkParams
from jumpctl.model.posture import squat_posture
from jumpctl.sim.plant import Plant


def _median(fn, n_inner: int, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n_inner):
            fn()
        times.append((time.perf_counter() - t0) / n_inner)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args(argv)
    acts = ActuatorSet()
    leg = LegModel(armature_kg_m2=acts.armature())
    c = Contact.FLAT_FOOT
    m, d = leg.models[c], leg.datas[c]
    q = squat_posture(leg)
    v = np.array([-0.5, -1.0, -0.5])
    ctrl = SquatJumpController(
        leg, acts.actuated_mask, q, JumpControllerParams(push_duration_s=0.12)
    )
    plant = Plant(leg, LinkParams())
    plant.rest_length_m = plant.link_state(c, q, v).length_m - 0.005
    Q = plant.link_state(c, q, v).generalized_force

    def step():
        ctrl.step(c, q, v, Q, 0.01)

    air, da = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    q6 = np.concatenate([np.zeros(3), q])
    v6 = np.concatenate([np.zeros(3), v])

    def bare():  # the Pinocchio work of one push-off step: CRBA, NLE, gravity, COM + Jacobian
        pin.crba(m, d, q)
        pin.nonLinearEffects(m, d, q, v)
        pin.computeGeneralizedGravity(m, d, q)
        pin.jacobianCenterOfMass(air, da, q6)
        pin.centerOfMass(air, da, q6, v6, np.zeros(6))

    def aba():
        pin.aba(m, d, q, v, np.zeros(3))

    t_step = _median(step, 200, a.repeat)
    t_bare = _median(bare, 2000, a.repeat)
    t_aba = _median(aba, 5000, a.repeat)
    cfg = SimulationConfig(controller=JumpControllerParams(push_duration_s=0.12))
    t_sim = statistics.median(
        [
            (lambda t0: (simulate(cfg, leg), time.perf_counter() - t0)[1])(time.perf_counter())
            for _ in range(a.repeat)
        ]
    )
    r = simulate(cfg, leg)
    sim_s = float(r.arrays["t"][-1])
    ticks = len(r.arrays["t"])
    per_sim_second = t_sim / sim_s
    # bare Pinocchio work of one simulated second: 4 RK4 stages x substeps ABA calls per tick
    bare_second = (ticks / sim_s) * cfg.substeps * 4 * t_aba + (ticks / sim_s) * t_bare
    print(
        f"controller step      : {t_step * 1e6:9.1f} us   "
        f"bare pinocchio calls {t_bare * 1e6:7.1f} us"
        f"   ratio {t_step / t_bare:5.1f}"
    )
    print(
        f"one simulated second : {per_sim_second * 1e3:9.1f} ms   bare pinocchio calls "
        f"{bare_second * 1e3:7.1f} ms   ratio {per_sim_second / bare_second:5.1f}"
    )
    print(
        f"(pin.aba {t_aba * 1e6:.2f} us; run of {sim_s:.3f} s simulated, {ticks} control ticks;"
        f" medians of {a.repeat})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
