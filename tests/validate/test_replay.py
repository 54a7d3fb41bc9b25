"""MuJoCo replays against closed forms and the project's own runs."""

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from jumpctl.io.results import write_result
from jumpctl.model.actuators import ActuatorSet
from jumpctl.model.leg import Contact
from jumpctl.model.link import LinkParams, link_state
from jumpctl.validate.metrics import mujoco_metrics, project_metrics
from jumpctl.validate.mjcf import load_mjcf
from jumpctl.validate.recording import load_recording
from jumpctl.validate.replay import link_tension_N, replay


def test_link_tension_is_the_project_law(leg, rng):
    pm, pd = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    fr = leg.frames[Contact.FLIGHT]
    params = LinkParams(8000.0, 40.0)
    for _ in range(50):
        q, v = rng.uniform(-1, 1, 6), rng.uniform(-3, 3, 6)
        L = link_state(pm, pd, fr.insertion_b, fr.insertion_c, q, v, params, None).length_m
        rest = L + rng.uniform(-0.01, 0.01)  # slack or stretched, damping either way
        ls = link_state(pm, pd, fr.insertion_b, fr.insertion_c, q, v, params, rest)
        assert link_tension_N(ls.length_m, ls.rate_m_per_s, params, rest) == pytest.approx(
            ls.tension_N, abs=1e-9
        )
    assert link_tension_N(0.2, 1.0, params, None) == 0.0
    assert link_tension_N(0.2, 1.0, None, 0.1) == 0.0


def _pinocchio_touchdown(leg, q0, h):
    """First time the toe reaches z = 0 in free fall: Pinocchio ABA, RK4, then bisection."""
    m, d = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]

    def step(q, v, dt):
        def f(q, v):
            return v, pin.aba(m, d, q, v, np.zeros(6))

        k1 = f(q, v)
        k2 = f(q + dt / 2 * k1[0], v + dt / 2 * k1[1])
        k3 = f(q + dt / 2 * k2[0], v + dt / 2 * k2[1])
        k4 = f(q + dt * k3[0], v + dt * k3[1])
        return (
            q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
            v + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
        )

    lo, hi = 0.0, 2 * math.sqrt(2 * h / leg.gravity_mps2)
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        q, v = q0.copy(), np.zeros(6)
        for _ in range(20):
            q, v = step(q, v, mid / 20)
        lo, hi = (mid, hi) if q[1] > 0 else (lo, mid)
    return hi


def test_ballistic_drop_lands_at_sqrt_2h_over_g_in_both_engines(leg):
    h = 0.05
    q0 = np.array([0.0, h, 0.0, 0.3, 0.6, 0.3])  # foot flat, toe and heel h above the ground
    t_ref = math.sqrt(2 * h / leg.gravity_mps2)
    assert _pinocchio_touchdown(leg, q0, h) == pytest.approx(t_ref, abs=1e-9)
    m = load_mjcf(leg.urdf_path, ActuatorSet().armature(), gravity_mps2=leg.gravity_mps2)
    d = mujoco.MjData(m)
    d.qpos[:] = q0
    mujoco.mj_forward(m, d)
    while d.ncon == 0:
        mujoco.mj_step(m, d)
        mujoco.mj_forward(m, d)
    # the first step whose state penetrates the ground: within one step after t_ref
    assert t_ref <= d.time <= t_ref + m.opt.timestep + 1e-12


@pytest.mark.slow
def test_controller_jump_open_loop_matches_the_project(tmp_path):
    from jumpctl.sim.robot import simulate

    r = simulate()
    write_result(tmp_path, r.summary, r.arrays)
    rec = load_recording(tmp_path)
    from jumpctl.model.leg import LegModel

    leg = LegModel(rec.urdf_path, armature_kg_m2=rec.armature_kg_m2)
    project = project_metrics(rec.arrays, leg)
    assert project["jump_height_m"] == pytest.approx(r.summary["jump_height_m"], abs=1e-12)
    run = replay(rec, "open")
    mj = mujoco_metrics(run.arrays, leg, run.settings.sphere_radius_m)
    assert abs(mj["jump_height_m"] - project["jump_height_m"]) < 1e-3
    assert abs(mj["takeoff_com_velocity_mps"][1] - project["takeoff_com_velocity_mps"][1]) < 1e-3
    assert abs(mj["takeoff_time_s"] - project["takeoff_time_s"]) <= 2e-3
    assert mj["toe_slip_m"] < 1e-3


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="measured after issue 11's path rows: the refined optimum (0.66 s of stance) "
    "replayed open-loop drifts, MuJoCo 0.2942 m against the project's 0.5222 m (-43.7 %), toe "
    "slip 2.5 mm; tracked it is -0.96 % with 0.87 mm slip (jumpctl validate on jumpctl solve)",
)
def test_default_optimum_open_loop_jumps_like_the_project_replay(tmp_path):
    from jumpctl.cli import main
    from jumpctl.model.leg import LegModel

    assert main(["solve", "--out", str(tmp_path), "--workers", "1"]) == 0
    rec = load_recording(tmp_path)
    leg = LegModel(rec.urdf_path, armature_kg_m2=rec.armature_kg_m2)
    project = project_metrics(rec.arrays, leg)
    run = replay(rec, "open")
    mj = mujoco_metrics(run.arrays, leg, run.settings.sphere_radius_m)
    assert mj["jump_height_m"] == pytest.approx(project["jump_height_m"], rel=0.03)
    assert mj["toe_slip_m"] < 1e-3
