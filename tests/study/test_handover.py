"""Hand-over variants, the soleus correction and the chapter's comparisons on a trial (issue 26)."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from jumpctl.exceptions import DataError
from jumpctl.study.batch import TrialJob, cohort_rows, run_trial, write_table
from jumpctl.study.handover import (
    HANDOVER_VARIANTS,
    HandoverVariant,
    VariantMatch,
    handover_summary,
    push_off_rms,
)
from jumpctl.study.lab import analyze_trial
from jumpctl.study.stages import AnalysisOptions
from jumpctl.study.trial import C3dLabels, read_c3d_trial

DATA = Path(__file__).resolve().parents[1] / "data"
FIXTURE = DATA / "synthetic_cmj_2plates.c3d"
TRUTH = json.loads(FIXTURE.with_suffix(".json").read_text())
LABELS = C3dLabels(*(TRUTH["labels"][k] for k in ("emg", "ankle", "heel", "toe", "knee")))


# --- the RMS measures against closed forms ---------------------------------------------------


def test_push_off_rms_matches_closed_forms():
    """A COM deviation growing linearly from the simulation's start, and an ankle angle off by a
    constant (the markers' foot line) plus a linear drift from activation."""
    ts, ta, tb = 1.0, 1.5, 1.8  # simulation start, activation, take-off (recording clock)
    k, c, m = 0.2, 0.3, 2.0  # [m/s], [rad], [rad/s]
    t_meas = np.linspace(0.0, 3.0, 30001)
    rise = 0.1 * np.sin(3 * t_meas) - 0.05 * t_meas**2
    t_sim = np.linspace(0.0, 1.5, 15001)
    rise_at = np.interp(ts + t_sim, t_meas, rise)
    com_sim = 1.04 + rise_at + k * t_sim  # any start height: the rise from the start counts
    ang_meas = 0.2 * np.cos(t_meas)
    pf_sim = np.interp(ts + t_sim, t_meas, ang_meas) + c + m * np.clip(ts + t_sim - ta, 0, None)
    com, ang = push_off_rms(
        t_sim, com_sim, pf_sim, ts, t_meas, rise, (ta, tb), t_meas, ang_meas, n=20001
    )
    a, b = ta - ts, tb - ts
    assert com == pytest.approx(k * np.sqrt((b**3 - a**3) / (3 * (b - a))), rel=1e-4)
    assert ang == pytest.approx(np.degrees(m * (tb - ta) / np.sqrt(3)), rel=1e-4)
    # without markers there is no angle, and NaN gaps in the markers are bridged
    assert push_off_rms(t_sim, com_sim, pf_sim, ts, t_meas, rise, (ta, tb))[1] is None
    gap = ang_meas.copy()
    gap[(t_meas > 1.6) & (t_meas < 1.62)] = np.nan
    _, ang_gap = push_off_rms(
        t_sim, com_sim, pf_sim, ts, t_meas, rise, (ta, tb), t_meas, gap, n=20001
    )
    assert ang_gap == pytest.approx(ang, rel=1e-3)


def test_best_variant_by_each_measure_and_together():
    def vm(name, com, ang, h=0.2, err=None):
        return VariantMatch(HandoverVariant(name, "slack"), h, com, ang, (0.0, 1.0), err)

    s = handover_summary([vm("a", 0.01, 9.0), vm("b", 0.02, 3.0), vm("c", 0.011, 3.3),
                          vm("d", None, None, None, "no take-off")])  # fmt: skip
    assert (s["best_by_com"], s["best_by_ankle_angle"], s["best_variant"]) == ("a", "b", "c")
    assert s["measures_agree"] is False
    assert s["variants"]["c"]["score"] == pytest.approx(1.1 + 1.1)
    assert s["variants"]["d"]["error"] == "no take-off" and s["variants"]["d"]["score"] is None
    only_com = handover_summary([vm("a", 0.01, None), vm("b", 0.005, None)], "no markers")
    assert only_com["best_variant"] == only_com["best_by_com"] == "b"
    assert only_com["measures_agree"] is None and only_com["ankle_angle_not_compared"]


# --- on the committed C3D fixture ------------------------------------------------------------

pytest.importorskip("ezc3d")


def test_variants_on_the_fixture_reproduce_the_files(tmp_path):
    """Each variant is simulated; the default one is the trial's own simulation, and the COM
    RMS recomputed from the written files (trapezoid rule, not the module's sampling) agrees."""
    trial = read_c3d_trial(FIXTURE, LABELS)
    s = analyze_trial(trial, tmp_path, TRUTH["height_m"], opts=AnalysisOptions(sweep=False),
                      progress=False)  # fmt: skip
    hv = s["handover_variants"]
    assert list(hv["variants"]) == [v.name for v in HANDOVER_VARIANTS]
    assert all(v["error"] is None for v in hv["variants"].values())
    own = hv["variants"]["handover"]
    assert own["simulated_jump_height_m"] == s["simulated_jump_height_m"]
    heights = [v["simulated_jump_height_m"] for v in hv["variants"].values()]
    assert len(set(heights)) == len(heights)  # the variant changes the jump
    tr = np.load(tmp_path / "trajectory.npz", allow_pickle=False)
    meas = {k: np.array(v, float) for k, v in _columns(tmp_path / "measured.csv").items()}
    t0, (ta, tb) = s["simulation_start_time_s"], hv["push_off_s"]
    tw = meas["time_s"][(meas["time_s"] >= ta) & (meas["time_s"] <= tb)]
    z = tr["com_position"][:, 1]
    d = np.interp(tw - t0, tr["t"], z - z[0]) - (
        np.interp(tw, meas["time_s"], meas["com_rise_m"])
        - np.interp(t0, meas["time_s"], meas["com_rise_m"])
    )
    assert own["com_rms_m"] == pytest.approx(np.sqrt(np.trapezoid(d**2, tw) / (tb - ta)), rel=0.02)
    chap = s["chapter_comparisons"]
    pct = 100 * (s["measured_jump_height_m"] / s["simulated_jump_height_m"] - 1)
    assert chap["measured_over_simulated_pct"]["value"] == pytest.approx(pct)
    assert chap["soleus_corrected_minus_measured_m"]["value"] is None
    assert "--no-sweep" in chap["soleus_corrected_minus_measured_m"]["not_available"]
    assert "sweep" in chap["activation_before_optimum_deg"]["not_available"]


def test_soleus_correction_rests_on_the_sweeps_own_optimum(tmp_path):
    """Without the soleus, the re-simulated own optimum is the sweep's (its own code path, the
    shared prefix), and the corrected height is that optimum plus the soleus's difference."""
    trial = read_c3d_trial(FIXTURE, LABELS)
    opts = AnalysisOptions(n_stiffness=3, n_activation=5, handover_variants=False)
    s = analyze_trial(trial, tmp_path, TRUTH["height_m"], opts=opts, progress=False, workers=1)
    c = s["soleus_correction"]
    assert c["without_soleus_jump_height_m"] == pytest.approx(c["optimal_jump_height_m"], rel=1e-6)
    assert c["soleus_corrected_optimal_jump_height_m"] == pytest.approx(
        c["optimal_jump_height_m"]
        + c["with_soleus_jump_height_m"]
        - c["without_soleus_jump_height_m"]
    )
    sweep = json.loads((tmp_path / "sweep" / "summary.json").read_text())["subjects"][0]
    assert c["activation_time_s"] == pytest.approx(
        sweep["own_refined_activation_time_s"] + s["simulation_start_time_s"]
    )
    chap = s["chapter_comparisons"]
    assert chap["soleus_corrected_minus_measured_m"]["value"] == pytest.approx(
        c["soleus_corrected_optimal_jump_height_m"] - s["measured_jump_height_m"]
    )
    assert chap["activation_before_optimum_deg"]["value"] == pytest.approx(
        s["knee_angle_at_activation_deg"] - sweep["own_best_knee_angle_deg"]
    )
    assert "not_available" in s and "handover_variants" in s["not_available"]


# --- a C3D lacking a batch-wide label --------------------------------------------------------


def test_missing_batch_label_is_analysed_with_what_the_file_has(tmp_path):
    labels = C3dLabels("Voltage.SOL_R", LABELS.ankle, "Sub01:LHEE", LABELS.toe, LABELS.knee)
    with pytest.raises(DataError, match="--emg-channel 'Voltage.SOL_R'"):
        read_c3d_trial(FIXTURE, labels)  # one trial: a label the file lacks is refused
    trial = read_c3d_trial(FIXTURE, labels, missing_ok=True)
    assert trial.emg is None and trial.ankle_angle is None and trial.ankle_z is not None
    assert len(trial.missing) == 2 and "Sub01:LHEE" in trial.missing[1]
    job = TrialJob(FIXTURE, tmp_path / "t", TRUTH["height_m"], labels=labels,
                   options=AnalysisOptions(sweep=False))  # fmt: skip
    (row,) = run_trial(job)
    assert row["status"] == "ok" and row["body_mass_kg"] == pytest.approx(75, rel=5e-3)
    assert row["missing_inputs"] == list(trial.missing)
    assert "Voltage.SOL_R" in row["not_available"]["simulation"]
    assert (
        "Voltage.SOL_R"
        in row["chapter_comparisons"]["measured_over_simulated_pct"]["not_available"]
    )
    (r,) = cohort_rows([row])
    assert r["simulated_jump_height_m"] is None and "SOL_R" in r["comparisons_not_available"]
    write_table(tmp_path, [r])
    md = (tmp_path / "cohort.md").read_text()
    assert "| n/a |" in md and "SOL_R" in md


def _columns(path: Path) -> dict:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: [float(r[k]) for r in rows] for k in rows[0]}
