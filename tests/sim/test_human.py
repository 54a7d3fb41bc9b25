"""Human model of §2: URDF, passive springs, COG controller, simulation, sweep."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from jumpctl.control.cog import CogController
from jumpctl.exceptions import ParameterError, ResultFileError
from jumpctl.model.anthropometry import DE_LEVA, segment_lengths
from jumpctl.model.dynamics import whole_body_com
from jumpctl.model.human import (
    PASSIVE_SPRINGS,
    HumanDescription,
    HumanLink,
    HumanSubject,
    passive_energy,
    passive_moments,
    write_human_urdf,
)
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.link import Activation
from jumpctl.sim.human import (
    HumanJumpConfig,
    _HumanPlant,
    human_leg,
    human_prefix,
    simulate_human,
    start_posture,
)
from jumpctl.study.sweep import SweepSpec, cases_for, load_cases, run_cases, study


def test_human_urdf_scales_with_subject(tmp_path):
    subj = HumanSubject(1.75, 70.0)
    path = write_human_urdf(tmp_path, subj)
    urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    assert {j.name for j in urdf.robot.joints} >= {"ankle", "knee", "hip"}
    leg = LegModel(path)
    assert leg.mass_kg == pytest.approx(70.0, abs=1e-9)
    # joint placements equal the stature fractions (Winter) independently of the code
    L = segment_lengths(1.75)
    air = leg.models[Contact.FLIGHT]
    assert air.jointPlacements[air.getJointId("knee")].translation[2] == pytest.approx(L["shank"])
    assert air.jointPlacements[air.getJointId("hip")].translation[2] == pytest.approx(L["thigh"])
    ankle = air.jointPlacements[air.getJointId("ankle")].translation
    assert ankle[2] == pytest.approx(0.039 * 1.75)
    # thigh COM: de Leva fraction from the hip (both legs joined: double mass)
    mf, cf, _ = DE_LEVA["male"]["thigh"]
    thigh = air.inertias[air.getJointId("knee")]
    assert thigh.mass == pytest.approx(2 * mf * 70.0)
    assert L["thigh"] - thigh.lever[2] == pytest.approx(cf * L["thigh"])
    # Delp's Achilles moment arm (0.0488 m for 1.80 m) scaled by stature
    d = HumanDescription.from_subject(subj)
    assert d.achilles_moment_arm_m == pytest.approx(0.04877 * 1.75 / 1.80)


def test_bad_subject_is_named():
    with pytest.raises(ParameterError, match="height_m"):
        HumanSubject(3.2, 70.0)
    with pytest.raises(ParameterError, match="mass_kg"):
        HumanSubject(1.8, -5.0)
    with pytest.raises(ParameterError, match="k_at_N_per_m"):
        HumanLink(k_at_N_per_m=-1.0)


def test_passive_moment_is_gradient_of_energy_and_resists_limits():
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform([-0.9, -0.1, -0.6], [0.6, 2.3, 1.9])
        tau = passive_moments(q)
        for i in range(3):
            e = np.zeros(3)
            e[i] = 1e-6
            fd = -(passive_energy(q + e) - passive_energy(q - e)) / 2e-6
            assert tau[i] == pytest.approx(fd, rel=1e-5, abs=1e-8)
    # beyond the free range the springs push back (ankle +, knee flexion +, hip flexion +)
    assert passive_moments(np.radians([40, 30, 30]))[0] < -10
    assert passive_moments(np.radians([-60, 30, 30]))[0] > 0.5
    assert passive_moments(np.radians([0, -12, 30]))[1] > 10  # hyperextension -> flexion
    assert passive_moments(np.radians([0, 30, -50]))[2] > 10  # hip hyperextension
    assert set(PASSIVE_SPRINGS) == {"ankle", "knee", "hip"}


def test_energy_conserved_with_passive_springs_in_flight():
    subj = HumanSubject()
    leg = human_leg(subj)
    plant = _HumanPlant(leg, HumanJumpConfig(link=None))
    air = leg.models[Contact.FLIGHT]
    d = air.createData()
    q = np.array([0.0, 1.0, 0.1, 0.45, -0.05, 1.7])  # springs loaded at ankle, knee, hip
    v = np.array([0.2, 1.0, 0.5, -1.0, 2.0, 1.0])

    def energy(q, v):
        return (
            pin.computeKineticEnergy(air, d, q, v)
            + pin.computePotentialEnergy(air, d, q)
            + passive_energy(q[3:])
        )

    e0 = energy(q, v)
    for _ in range(400):
        q, v = plant.rk4(Contact.FLIGHT, q, v, np.zeros(6), 2.5e-4, 1)
    assert abs(energy(q, v) - e0) / abs(e0) < 1e-6


def _cog_and_ankle(leg, q, v, a):
    """Independent reference: COM and ankle position, velocity, acceleration (Pinocchio)."""
    q6, v6 = leg.to_air(Contact.TOE_PIVOT, q, v, np.zeros(2))
    _, a6 = leg.to_air(Contact.TOE_PIVOT, q, a, np.zeros(2))
    air, d6 = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    pin.centerOfMass(air, d6, q6, v6, a6)
    acom, com, vcom = d6.acom[0].copy(), d6.com[0].copy(), d6.vcom[0].copy()
    pin.forwardKinematics(air, d6, q6, v6, a6)
    pin.updateFramePlacements(air, d6)
    fid = air.getFrameId("ankle")
    aa = pin.getFrameClassicalAcceleration(air, d6, fid, pin.LOCAL_WORLD_ALIGNED).linear
    va = pin.getFrameVelocity(air, d6, fid, pin.LOCAL_WORLD_ALIGNED).linear
    za = d6.oMf[fid].translation[2]
    return com, vcom, acom, za, va, aa


def test_cog_controller_realises_eqs_6_to_13():
    """Before activation the joint accelerations are q̈_c: COG acceleration = eq. (6)."""
    subj = HumanSubject()
    leg = human_leg(subj)
    rng = np.random.default_rng(3)
    m, data = leg.models[Contact.TOE_PIVOT], leg.datas[Contact.TOE_PIVOT]
    for _ in range(5):
        q = np.array([0.3, rng.uniform(0, 0.4), rng.uniform(0.4, 1.4), rng.uniform(0.4, 1.4)])
        v = rng.normal(size=4)

        def ref(t):
            return 0.6, 0.3, -2.0

        ctrl = CogController(leg, ref, None, q[1:], foot_pitch_rad=0.3)
        Q = np.concatenate([[0.0], passive_moments(q[1:])])
        out = ctrl.step(Contact.TOE_PIVOT, q, v, Q, 0.0, activated=False)
        tau = np.concatenate([[out.toe_torque_Nm], out.tau_Nm])
        a = pin.aba(m, data, q, v, tau + Q)
        # independent: COM and ankle accelerations from Pinocchio's second-order kinematics
        com, vcom, acom, za, va, aa = _cog_and_ankle(leg, q, v, a)
        kp, kd = 400.0, 40.0
        assert acom[0] == pytest.approx(-kp * com[0] - kd * vcom[0], abs=1e-8)
        y, vy = com[2] - za, vcom[2] - va[2]
        assert acom[2] - aa[2] == pytest.approx(-2.0 + kp * (0.6 - y) + kd * (0.3 - vy), abs=1e-8)
        # eq. (8) and eq. (9) with their drift correction
        assert a[0] == pytest.approx(kp * (0.3 - q[0]) - kd * v[0], abs=1e-8)
        assert a[3] == pytest.approx(a[2] + kd * (v[2] - v[3]), abs=1e-8)


def test_no_link_jump_tracks_reference_and_flight_is_ballistic():
    res = simulate_human(HumanJumpConfig(link=None))
    a, s = res.arrays, res.summary
    stance = a["phase"] != Contact.FLIGHT
    assert np.nanmax(np.abs(a["y_ta_m"][stance] - a["y_ta_ref_m"][stance])) < 1e-3
    assert np.abs(a["com_position"][stance, 0]).max() < 1e-3  # eq. (5)
    assert np.ptp(a["q"][stance, 2]) < 5e-3  # eq. (8): foot angle held (zero-order hold)
    assert s["took_off"] and s["jump_height_m"] > 0.03
    # the simulated flight reaches the ballistic apex of the take-off state
    apex_sim = a["com_position"][:, 1].max()
    assert apex_sim == pytest.approx(s["jump_height_m"] + s["start_com_height_m"], abs=2e-3)


def test_prefix_run_equals_full_run():
    cfg = HumanJumpConfig(
        link=HumanLink(k_at_N_per_m=8e5),
        activation=Activation(time_s=0.675, knee_angle_rad=None),
        simulate_flight=False,
    )
    leg = human_leg(cfg.subject)
    full = simulate_human(cfg, leg).summary
    fast = simulate_human(cfg, leg, prefix=human_prefix(cfg, leg)).summary
    assert fast["jump_height_m"] == pytest.approx(full["jump_height_m"], abs=1e-12)
    # after activation x_T is free: it must still stay near the toe
    assert full["max_abs_cog_x_after_activation_m"] < 0.01
    by_knee = replace(cfg, activation=Activation.at_knee_angle(math.radians(90.0)))
    full = simulate_human(by_knee, leg).summary
    fast = simulate_human(by_knee, leg, prefix=human_prefix(by_knee, leg)).summary
    assert fast["jump_height_m"] == pytest.approx(full["jump_height_m"], abs=1e-12)
    assert fast["activation_time_s"] == pytest.approx(full["activation_time_s"], abs=1e-12)
    assert fast["activation_knee_angle_deg"] == pytest.approx(full["activation_knee_angle_deg"])


def test_activation_after_takeoff_is_an_error():
    cfg = HumanJumpConfig(activation=Activation(time_s=2.5, knee_angle_rad=None))
    with pytest.raises(ParameterError, match="activation_time_s"):
        simulate_human(cfg)


def test_start_posture_has_cog_over_toe():
    leg = human_leg(HumanSubject())
    q = start_posture(leg)
    q4 = np.concatenate([[math.radians(20)], q])
    x_com = whole_body_com(leg, Contact.TOE_PIVOT, q4, np.zeros(4))[0][0]
    assert x_com == pytest.approx(0, abs=1e-9)


SPEC = SweepSpec(stiffness_N_per_m=(2e5, 8e5, 3.2e6), activation_times_s=(0.6, 0.675, 0.75, 0.82))


def test_interior_optimum_in_activation_and_stiffness(tmp_path):
    """The chapter's central claim, for the mean subject, on a coarse grid."""
    s = study([HumanSubject()], SPEC, tmp_path, workers=2, progress=False)
    sub = s["subjects"][0]
    assert s["n_failed"] == 0
    assert sub["stiffness_optimum_interior"]
    assert sub["activation_optimum_interior_at_optimal_stiffness"]
    best = max(sub["per_stiffness"], key=lambda p: p["best_jump_height_m"])
    heights = best["heights_m"]
    assert max(heights) > heights[0] + 0.01 and max(heights) > heights[-1] + 0.01
    for f in ("cases.csv", "optimum.csv", "cohort.csv", "summary.json"):
        assert (tmp_path / f).is_file()


_CALLS: list[str] = []


def _counting_runner(case):
    _CALLS.append(case.case_id)
    return {
        "case_id": case.case_id,
        "subject": case.subject_index,
        "height_m": case.subject.height_m,
        "mass_kg": case.subject.mass_kg,
        "sex": case.subject.sex,
        "k_at_N_per_m": case.k_at_N_per_m,
        "k_ga_N_per_m": case.k_ga_N_per_m,
        "stiffness_N_per_m": 1.0,
        "activation_time_s": case.activation_time_s,
        "activation_knee_angle_deg": 90.0,
        "jump_height_m": 0.1,
        "takeoff_time_s": 0.8,
        "heel_strikes": 0,
        "status": "ok",
    }


def test_sweep_resumes_without_recomputing(tmp_path):
    cases = cases_for([HumanSubject()], SPEC)
    _CALLS.clear()
    run_cases(cases[:5], tmp_path, workers=1, progress=False, runner=_counting_runner)
    # a crash mid-write leaves a partial line: it is dropped and that case recomputed
    with open(tmp_path / "cases.csv", "a") as fh:
        fh.write(cases[5].case_id + ",0,1.8")
    _CALLS.clear()
    rows = run_cases(cases, tmp_path, workers=1, progress=False, runner=_counting_runner)
    assert _CALLS == [c.case_id for c in cases[5:]]
    assert [r["case_id"] for r in rows] == [c.case_id for c in cases]
    assert len(load_cases(tmp_path / "cases.csv")) == len(cases)


def test_sweep_directory_of_another_grid_is_refused(tmp_path):
    spec2 = replace(SPEC, activation_times_s=(0.6, 0.7, 0.8))
    (tmp_path / "sweep_spec.json").write_text('{"spec": {}}')
    with pytest.raises(ParameterError, match="another grid"):
        study([HumanSubject()], spec2, tmp_path, workers=1, progress=False)
    (tmp_path / "sweep_spec.json").write_text("{broken")
    with pytest.raises(ResultFileError):
        study([HumanSubject()], spec2, tmp_path, workers=1, progress=False)


def test_sweep_runs_on_a_caller_supplied_executor(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    cases = cases_for([HumanSubject()], SPEC)
    _CALLS.clear()
    with ThreadPoolExecutor(max_workers=3) as ex:
        rows = run_cases(cases, tmp_path, executor=ex, progress=False, runner=_counting_runner)
    assert sorted(_CALLS) == sorted(c.case_id for c in cases)
    assert [r["case_id"] for r in rows] == [c.case_id for c in cases]


def test_diverging_run_is_a_simulation_error_and_a_failed_case(monkeypatch):
    """An arithmetic blow-up inside a run is a SimulationError, and a failed sweep case."""
    import jumpctl.sim.human as hs
    from jumpctl.exceptions import SimulationError
    from jumpctl.study.sweep import _PREFIX_CACHE, Case, run_case

    calls = {"n": 0}
    real = hs.passive_moments

    def exploding(q, legs=2):
        calls["n"] += 1
        if calls["n"] > 2000:
            raise OverflowError("math range error")
        return real(q, legs)

    monkeypatch.setattr(hs, "passive_moments", exploding)
    with pytest.raises(SimulationError, match="diverged"):
        simulate_human(HumanJumpConfig(link=None, simulate_flight=False))
    _PREFIX_CACHE.clear()
    calls["n"] = 0
    row = run_case(Case("x", 0, HumanSubject(), 8e5, 2e6, 300.0, 0.6, SPEC.profile))
    assert row["status"].startswith("failed") and "diverged" in row["status"]
    _PREFIX_CACHE.clear()


def test_cli_sweep_on_a_named_executor(tmp_path, capsys):
    from jumpctl.cli.app import main

    out = tmp_path / "s"
    args = ["sweep", "--n-k", "3", "--n-t", "3", "--no-progress"]
    args += ["--k-min", "2e5", "--k-max", "3.2e6", "--t-min", "0.6", "--t-max", "0.8"]
    ex = ["--executor", "concurrent.futures:ThreadPoolExecutor"]
    assert main(args + ex + ["--out", str(out)]) == 0
    threaded = {r["case_id"]: r["jump_height_m"] for r in load_cases(out / "cases.csv")}
    assert len(threaded) == 3 * 3 + 3  # grid + own stiffness row
    # threads share nothing mutable: the same heights as one process alone
    assert main(args + ["--workers", "1", "--out", str(tmp_path / "serial")]) == 0
    serial = {r["case_id"]: r["jump_height_m"] for r in load_cases(tmp_path / "serial/cases.csv")}
    assert serial == pytest.approx(threaded, abs=1e-12)
    bad = tmp_path / "b"
    assert main(args + ["--executor", "nosuchmodule:f", "--out", str(bad)]) == 2
    assert "--executor" in capsys.readouterr().err and not bad.exists()


def test_cog_controller_after_activation_tracks_y_ta_exactly():
    """After activation: ankle and foot passive, hip tied to the knee, ÿ_TA = eq. (6) exactly."""
    subj = HumanSubject()
    leg = human_leg(subj)
    m, data = leg.models[Contact.TOE_PIVOT], leg.datas[Contact.TOE_PIVOT]
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = np.array([rng.uniform(0.1, 0.4), 0.3, rng.uniform(0.6, 1.4), rng.uniform(0.6, 1.4)])
        v = rng.normal(size=4)
        ctrl = CogController(leg, lambda t: (0.7, 0.5, 3.0), None, q[1:], foot_pitch_rad=0.3)
        Q = np.concatenate([[0.0], passive_moments(q[1:])])
        Q[1] -= 150.0  # a link pulling the heel (known force)
        Q[2] += 30.0
        out = ctrl.step(Contact.TOE_PIVOT, q, v, Q, 0.0, activated=True)
        assert out.toe_torque_Nm == 0.0 and out.tau_Nm[0] == 0.0  # foot and ankle passive
        tau = np.concatenate([[0.0], out.tau_Nm])
        a = pin.aba(m, data, q, v, tau + Q)
        com, vcom, acom, za, va, aa = _cog_and_ankle(leg, q, v, a)
        y, vy = com[2] - za, vcom[2] - va[2]
        assert acom[2] - aa[2] == pytest.approx(3.0 + 400 * (0.7 - y) + 40 * (0.5 - vy), abs=1e-7)
        assert a[3] == pytest.approx(a[2] + 40 * (v[2] - v[3]), abs=1e-7)  # eq. (9)


def test_activation_constructors():
    assert Activation.at_time(0.6) == Activation(time_s=0.6, knee_angle_rad=None)
    assert Activation.at_knee_angle(1.0) == Activation(time_s=None, knee_angle_rad=1.0)
    with pytest.raises(ParameterError, match="activation_time_s"):
        Activation.at_time(-1.0)


def test_activation_by_knee_angle_engages_while_extending():
    cfg = HumanJumpConfig(
        link=HumanLink(k_at_N_per_m=8e5),
        activation=Activation.at_knee_angle(math.radians(90.0)),
        simulate_flight=False,
    )
    s = simulate_human(cfg).summary
    # the knee passes 90 deg on the way down too; the link engages on the way up
    assert s["activation_knee_angle_deg"] == pytest.approx(90.0, abs=0.5)
    assert s["activation_time_s"] > cfg.profile.descent_s
