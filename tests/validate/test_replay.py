"""MuJoCo replays against closed forms and the project's own runs."""

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from jumpctl.exceptions import ParameterError
from jumpctl.io.results import write_result
from jumpctl.model.actuators import ActuatorSet
from jumpctl.model.leg import Contact
from jumpctl.model.link import LinkParams, link_state
from jumpctl.validate.linear import open_loop_linearisation
from jumpctl.validate.metrics import mujoco_metrics, project_metrics
from jumpctl.validate.mjcf import load_mjcf
from jumpctl.validate.recording import load_recording
from jumpctl.validate.replay import link_tension_N, replay
from jumpctl.validate.report import open_loop_conditioning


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
    # a start error of 0.1 mrad barely moves it: the open-loop agreement is a contact check
    cond = open_loop_conditioning(rec, run, leg, run.settings)
    assert not cond["ill_conditioned"]
    assert cond["max_relative_change"] < 1e-3  # measured 1.1e-4
    assert cond["max_growth"] < 20  # measured 4.9
    # the project's own linearisation, an independent estimate of the same growth: 4.6
    lin = open_loop_linearisation(rec, leg)["stance_growth_per_joint"]
    assert 1 / 1.5 < lin / cond["max_growth"] < 1.5


def test_a_zero_start_offset_is_the_recorded_start(tmp_path):
    """The perturbed-start path with zero offset is the plain replay; a bad offset is refused."""
    from jumpctl.sim.robot import SimulationConfig, simulate

    r = simulate(SimulationConfig(max_time_s=0.08))
    write_result(tmp_path, r.summary, r.arrays)
    rec = load_recording(tmp_path)
    a = replay(rec, "open").arrays
    b = replay(rec, "open", start_offset_rad=np.zeros(3)).arrays
    assert np.array_equal(a["q"], b["q"])
    c = replay(rec, "open", start_offset_rad=np.array([0.0, 1e-3, 0.0])).arrays
    assert c["q"][0, 4] == pytest.approx(a["q"][0, 4] + 1e-3, abs=1e-15)
    with pytest.raises(ParameterError, match="start_offset_rad"):
        replay(rec, "open", start_offset_rad=np.array([0.0, np.nan, 0.0]))


@pytest.mark.slow
def test_default_optimum_in_mujoco_tracked_and_its_open_loop_conditioning(default_solve_dir):
    """The default optimum survives the second engine with feedback; open-loop, it agrees within
    3 % unless its own conditioning (a 0.1 mrad start error in MuJoCo) says that an open-loop
    replay cannot agree, which is then what explains the difference."""
    from jumpctl.validate.report import validate

    v = validate(load_recording(default_solve_dir)).record
    tracked, opened = v["modes"]["tracked"], v["modes"]["open"]
    assert abs(tracked["difference"]["jump_height_relative"]) < 0.03  # measured -2.05 %
    # measured 0.98 mm on the toe-layout optimum of 0.2, 1.01 mm on today's default (the
    # no-link family's optimum, refined beside the link's and higher: ocp/search.py); the
    # plan's own policy is issue 25's
    assert tracked["mujoco"]["toe_slip_m"] < 1.1e-3
    cond = opened["conditioning"]
    if abs(opened["difference"]["jump_height_relative"]) > 0.03:
        # measured on the 0.66 s optimum: -43.7 % open-loop; 1.7 % per 0.1 mrad, growth 465x
        assert cond["ill_conditioned"] and cond["max_growth"] > 100
        assert any("ill-conditioned" in n for n in v["notes"])
        # and the project's own model says the same without MuJoCo (measured 118x against
        # MuJoCo's 128x): the instability is the plan's (0.25 s on the toe, 24 1/s), not the
        # second engine's
        # (their agreement in size is test_the_two_growth_estimates_agree_within_1_5x)
        lin = v["project_open_loop_linearisation"]["stance_growth_per_joint"]
        assert lin > 100
    else:
        assert opened["mujoco"]["toe_slip_m"] < 1e-3


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="measured on today's default optimum (the no-link family's, 0.5451 m, refined beside "
    "the link's): the project's linearisation grows a start error 104.6x by take-off, MuJoCo's "
    "perturbed replays 253.2x (ratio 0.41); on the previous default (the toe layout's, "
    "0.5446 m) 118x against 128x. Both say ill-conditioned (> 100x); why they differ by 2.4x "
    "on this plan (the perturbed replays' nonlinearity, the toe's slip) is open, issue 25",
)
def test_the_two_growth_estimates_agree_within_1_5x(default_solve_dir):
    """The project's own linearised growth and MuJoCo's measured one agree within 1.5x."""
    from jumpctl.validate.report import validate

    v = validate(load_recording(default_solve_dir)).record
    cond = v["modes"]["open"]["conditioning"]
    lin = v["project_open_loop_linearisation"]["stance_growth_per_joint"]
    assert 1 / 1.5 < lin / cond["max_growth"] < 1.5


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="measured on today's default optimum (flight to the apex planned, linear torque, "
    "converged mesh; 0.279 s of stance, 0.240 s of it on the toe): MuJoCo open-loop -0.0700 m "
    "against the project's replay 0.5474 m (it falls off its toe, -112.8 %), toe slip 0.96 mm; "
    "ill-conditioned open-loop: 0.1 mrad of start error grows 128x by the recorded take-off "
    "(the chapter's controller jump: 4.9x), and the project's own model linearised about the "
    "recording grows it 118x (4.6x): the torque-driven stance is unstable at 17 1/s on the flat "
    "foot and 24 1/s on the toe (median), so 0.25 s on the toe cannot be replayed open-loop in "
    "any engine that differs from the plan's; tracked it is -2.05 % with 0.98 mm slip",
)
def test_default_optimum_open_loop_jumps_like_the_project_replay(default_solve_dir):
    from jumpctl.model.leg import LegModel

    rec = load_recording(default_solve_dir)
    leg = LegModel(rec.urdf_path, armature_kg_m2=rec.armature_kg_m2)
    project = project_metrics(rec.arrays, leg)
    run = replay(rec, "open")
    mj = mujoco_metrics(run.arrays, leg, run.settings.sphere_radius_m)
    assert mj["jump_height_m"] == pytest.approx(project["jump_height_m"], rel=0.03)
    assert mj["toe_slip_m"] < 1e-3
