"""The activation × stiffness sweep (jumpctl.study.sweep) on the human jump simulator."""

from __future__ import annotations

from dataclasses import replace

import pytest

from jumpctl.exceptions import ParameterError, ResultFileError
from jumpctl.model.human import HumanSubject
from jumpctl.sim.human import HumanJumpConfig, simulate_human
from jumpctl.study.sweep import SweepSpec, cases_for, load_cases, run_cases, study

SPEC = SweepSpec(stiffness_N_per_m=(2e5, 8e5, 3.2e6), activation_times_s=(0.6, 0.675, 0.75, 0.82))


def test_interior_optimum_in_activation_and_stiffness(tmp_path):
    """The chapter's central claim, for the mean subject, on a coarse grid, in its own model.

    With eq. (1) as written (``link_engagement="slack"``). With the hand-over (the default)
    this grid's best stiffness is its softest, 0.2 MN/m: the tendon's pre-stretch energy at
    the hand-over, ½ T₀²/k, grows as k falls (README, "The human jump").
    """
    spec = replace(SPEC, link_engagement="slack")
    s = study([HumanSubject()], spec, tmp_path, workers=2, progress=False)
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
    from jumpctl.exceptions import SimulationError
    from jumpctl.sim.plant import Plant
    from jumpctl.study.sweep import _PREFIX_CACHE, Case, run_case

    calls = {"n": 0}
    real = Plant.rk4

    def exploding(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 300:  # a control period each: the springs' exp overflows mid-run
            raise OverflowError("math range error")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Plant, "rk4", exploding)
    with pytest.raises(SimulationError, match="diverged"):
        simulate_human(HumanJumpConfig(link=None, simulate_flight=False))
    _PREFIX_CACHE.clear()
    calls["n"] = 0
    row = run_case(Case("x", 0, HumanSubject(), 8e5, 2e6, 300.0, 0.6, SPEC.profile))
    assert row["status"].startswith("failed") and "diverged" in row["status"]
    _PREFIX_CACHE.clear()


@pytest.mark.slow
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


def test_sweep_cases_carry_the_link_engagement():
    assert {c.link_engagement for c in cases_for([HumanSubject()], SPEC)} == {"handover"}
    slack = replace(SPEC, link_engagement="slack")
    assert {c.link_engagement for c in cases_for([HumanSubject()], slack)} == {"slack"}
    with pytest.raises(ParameterError, match="link_engagement"):
        replace(SPEC, link_engagement="tight")


def test_sweep_cases_carry_the_link_law_and_old_records_still_match():
    assert {c.link_law for c in cases_for([HumanSubject()], SPEC)} == {"cable"}
    chapter = replace(SPEC, link_law="chapter")
    assert {c.link_law for c in cases_for([HumanSubject()], chapter)} == {"chapter"}
    # the default law is left out of the record: a sweep written before the option resumes
    assert "link_law" not in SPEC.to_json()
    assert chapter.to_json()["link_law"] == "chapter"
    with pytest.raises(ParameterError, match="link_law"):
        replace(SPEC, link_law="vector")


def test_refined_activation_finds_the_ridge_between_grid_points():
    """Issue 15 item 7: the bounded search against a 2.5 ms brute-force scan of its bracket."""
    import numpy as np

    from jumpctl.study.sweep import refine_activation, run_case

    spec = replace(SPEC, stiffness_N_per_m=(8e5, 1.6e6, 3.2e6), link_engagement="slack")
    case = cases_for([HumanSubject()], spec)[0]
    assert case.k_at_N_per_m == 8e5
    ts = np.arange(0.65, 0.750001, 0.0025)
    hs = [run_case(replace(case, activation_time_s=float(t)))["jump_height_m"] for t in ts]
    r = refine_activation(case, 0.65, 0.75, xatol_s=1e-3)
    assert r["evaluations"] < 20  # fewer runs than the scan's 41
    assert r["jump_height_m"] >= max(hs) - 1e-3
    assert abs(r["activation_time_s"] - ts[int(np.argmax(hs))]) < 5e-3
    assert r["jump_height_m"] == pytest.approx(
        run_case(replace(case, activation_time_s=r["activation_time_s"]))["jump_height_m"]
    )
