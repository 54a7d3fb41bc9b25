"""Lab recordings: readers and events on real files and on the C3D fixtures (issue 26)."""

import json
from pathlib import Path

import numpy as np
import pytest

from jumpctl.exceptions import DataError
from jumpctl.study.events import detect_jumps
from jumpctl.study.forcetext import read_force_text
from jumpctl.study.stages import events_stage, subject_stage
from jumpctl.study.trial import C3dLabels, read_c3d_trial, read_text_trial

pytest.importorskip("ezc3d")

DATA = Path(__file__).resolve().parents[1] / "data"
QUALISYS = DATA / "ezc3d_qualisys_gait.c3d"
CMJ = DATA / "gidiel_dual_cmj_fz.txt"
SJ = DATA / "gidiel_dual_sj_fz.txt"
FIXTURE = DATA / "synthetic_cmj_2plates.c3d"
G = 9.81
#: the CMJ's movement onset marked by hand on a plot of the summed force (tests/data/README.md)
CMJ_ONSET_BY_HAND_S = 1.595


def _labels(truth):
    lab = truth["labels"]
    return C3dLabels(lab["emg"], lab["ankle"], lab["heel"], lab["toe"], lab["knee"])


# --- readers on real files -------------------------------------------------------------------


def test_c3d_reader_on_a_real_qualisys_file():
    from jumpctl.study.c3d import read_c3d

    f = read_c3d(QUALISYS)
    assert (f.analog_rate_Hz, f.marker_rate_Hz) == (2000.0, 200.0)
    assert len(f.plate_force_N) == 2 and f.vertical_axis == 2 and f.marker_units == "mm"
    assert len(f.markers_m) == 55 and "FP1_FZ" in f.analogs
    # the lateral malleolus in metres: a few cm above the floor while the foot is down
    z = f.markers_m["L_FAL"][:, 2]
    assert 0.02 < np.nanmin(z) < 0.12 and np.nanmax(z) < 0.5
    # the centre of pressure exists only where the plate carries load, inside its corners
    import ezc3d

    corners = ezc3d.c3d(str(QUALISYS))["parameters"]["FORCE_PLATFORM"]["CORNERS"]["value"] / 1e3
    for p, (fz, cop) in enumerate(zip(f.plate_vertical_N, f.plate_cop_m, strict=True)):
        loaded = fz > 100
        assert np.isnan(cop[fz < 20, 0]).all() and not np.isnan(cop[loaded, 0]).any()
        lo, hi = corners[:2, :, p].min(axis=1), corners[:2, :, p].max(axis=1)
        assert np.all(cop[loaded, :2] >= lo - 0.01) and np.all(cop[loaded, :2] <= hi + 0.01)


def test_unknown_c3d_label_names_the_flag_and_the_closest_labels():
    with pytest.raises(DataError, match="--ankle-marker 'L_FA'.*did you mean .*'L_FAL'") as e:
        read_c3d_trial(QUALISYS, C3dLabels(ankle="L_FA"))
    assert "array(" not in str(e.value)


def test_a_real_gait_trial_is_refused_in_words():
    with pytest.raises(DataError) as e:
        events_stage(read_c3d_trial(QUALISYS))
    msg = str(e.value)
    assert "flight" in msg and " s" in msg and "array(" not in msg


def _independent_flight(F, fs, level=20.0):
    """Take-off and landing where the raw sum crosses 20 N above its flight median (interp)."""
    i = int(np.argmin(F))
    base = np.median(F[i - 50 : i + 50])
    below = F < base + level
    a = i
    while below[a - 1]:
        a -= 1
    b = i
    while below[b + 1]:
        b += 1
    thr = base + level

    def cross(k):
        return (k + (thr - F[k]) / (F[k + 1] - F[k])) / fs

    return cross(a - 1), cross(b), base


def test_real_cmj_export_meets_the_goals():
    pf = read_force_text(CMJ, rate_Hz=1000.0)
    assert pf.plate_labels == ("FP1", "FP2")
    (j,) = detect_jumps(CMJ, pf.t, pf.plates_N)
    F = np.sum(pf.plates_N, axis=0)
    # body mass: the authors' weighing (mean of the first second) as the reference
    m_ref = F[:1000].mean() / G
    assert j.body_mass_kg == pytest.approx(m_ref, rel=5e-3)
    assert abs(j.movement_onset_s - CMJ_ONSET_BY_HAND_S) < 0.030
    t_to, t_land, _ = _independent_flight(F, 1000.0)
    assert abs(j.flight_height_flight_time_m - G * (t_land - t_to) ** 2 / 8) < 0.005
    # take-off velocity by Simpson's rule from the hand-marked onset, reference weight
    from scipy.integrate import simpson

    k0, k1 = int(CMJ_ONSET_BY_HAND_S * 1000), int(t_to * 1000)
    v_to = simpson((F[k0 : k1 + 1] - m_ref * G) / m_ref, dx=1e-3)
    assert j.flight_height_impulse_m == pytest.approx(v_to**2 / (2 * G), rel=0.02)
    assert j.quality["jump_type"] == "countermovement" and j.quality["heights_agree"]
    # the one-column export is the same jump
    one = read_force_text(DATA / "gidiel_single_cmj_fz.txt", rate_Hz=1000.0)
    (k,) = detect_jumps("single", one.t, one.plates_N)
    assert k.body_mass_kg == pytest.approx(j.body_mass_kg, rel=1e-3)


def test_real_squat_jump_export_is_a_squat_jump_with_agreeing_heights():
    tr = read_text_trial(SJ, rate_Hz=1000.0)
    (j,) = events_stage(tr)
    assert j.quality["jump_type"] == "squat"
    assert j.quality["unweighting_s"] == 0.0 and j.quality["heights_agree"]
    F = tr.force_N
    t_to, t_land, _ = _independent_flight(F, 1000.0)
    assert abs(j.flight_height_flight_time_m - G * (t_land - t_to) ** 2 / 8) < 0.005


# --- OpenSim storage and text exports --------------------------------------------------------


def _storage(path, t, plates, axis="y", sep="\t"):
    cols = ["time"]
    for i in range(len(plates)):
        pre = "" if i == 0 else f"{i}_"
        cols += [f"{pre}ground_force_v{a}" for a in "xyz"] + [
            f"{pre}ground_force_p{a}" for a in "xyz"
        ]
    rows = []
    for k in range(len(t)):
        r = [t[k]]
        for p in plates:
            v = {"x": 1.0, "y": 0.5, "z": 0.2}
            v[axis] = p[k]
            r += [v["x"], v["y"], v["z"], 0.1, 0.0, 0.2]
        rows.append(sep.join(f"{x:.6f}" for x in r))
    head = [path.name, "version=1", f"nRows={len(t)}", f"nColumns={len(cols)}", "inDegrees=yes"]
    path.write_text("\n".join([*head, "endheader", sep.join(cols), *rows]) + "\n")


@pytest.mark.parametrize("axis, sep", [("y", "\t"), ("z", ","), ("y", " ")])
def test_opensim_storage_reads_every_plate_on_its_vertical_axis(tmp_path, axis, sep):
    t = np.arange(3000) / 1000.0
    p1, p2 = 300 + 10 * np.sin(t), 420 + 5 * np.cos(t)
    f = tmp_path / "grf.mot"
    _storage(f, t, [p1, p2], axis, sep)
    pf = read_force_text(f)
    assert pf.plate_labels == (f"ground_force_v{axis}", f"1_ground_force_v{axis}")
    np.testing.assert_allclose(pf.plates_N[0], p1, atol=1e-6)
    np.testing.assert_allclose(pf.plates_N[1], p2, atol=1e-6)
    assert pf.rate_Hz == pytest.approx(1000.0)


def test_force_export_with_header_and_time_column(tmp_path):
    t = np.arange(1000) / 2000.0
    f = tmp_path / "trial.txt"
    lines = ["Exported by some plate software", "Subject: S01", "Time (s)\tFz1 (N)\tFz2 (N)"]
    lines += [f"{a:.5f}\t{100 + a:.3f}\t{200 - a:.3f}" for a in t]
    f.write_text("\n".join(lines) + "\n")
    pf = read_force_text(f)
    assert pf.plate_labels == ("Fz1 (N)", "Fz2 (N)") and pf.rate_Hz == pytest.approx(2000.0)
    with pytest.raises(DataError, match="--rate"):
        read_force_text(f, rate_Hz=1000.0)


def test_bad_text_files_are_named(tmp_path):
    f = tmp_path / "bad.mot"
    f.write_text("no header\n1 2 3\n")
    with pytest.raises(DataError, match="endheader"):
        read_force_text(f)
    g = tmp_path / "bad.txt"
    g.write_text("Fz\n" + "\n".join(["1.0"] * 300) + "\nabc\n")
    with pytest.raises(DataError, match="line 302"):
        read_force_text(g, rate_Hz=1000.0)


# --- the C3D fixtures (synthetic, with their truth) ------------------------------------------


def test_committed_fixture_meets_the_goals():
    truth = json.loads(FIXTURE.with_suffix(".json").read_text())
    tr = read_c3d_trial(FIXTURE, _labels(truth))
    assert len(tr.plates_N) == 2 and tr.emg is not None and tr.ankle_angle is not None
    (j,) = events_stage(tr)
    (jt,) = truth["jumps"]
    assert j.body_mass_kg == pytest.approx(truth["body_mass_kg"], rel=5e-3)
    assert abs(j.movement_onset_s - jt["movement_onset_s"]) < 0.030
    assert abs(j.takeoff_time_s - jt["takeoff_time_s"]) < 0.002
    assert abs(j.flight_height_flight_time_m - truth["flight_time_height_m"]) < 0.005
    assert j.flight_height_impulse_m == pytest.approx(truth["flight_height_m"], rel=0.02)
    # each plate's offset is found (the file's were 35 and -22 N, plus their drifts)
    off = j.quality["plate_offsets_N"]
    assert abs(off[0] - 35) < 6 and abs(off[1] + 22) < 6
    model = subject_stage(j, truth["height_m"])
    assert model.subject.mass_kg == pytest.approx(j.body_mass_kg, abs=1e-3)


def test_fixture_markers_angle_cop_and_repetitions(tmp_path):
    from jumpctl.study.c3d import read_c3d
    from jumpctl.study.c3d_write import write_analytic_c3d

    f = tmp_path / "three.c3d"
    truth = write_analytic_c3d(f, repetitions=3, seed=3)
    tr = read_c3d_trial(f, _labels(truth))
    # the ankle angle by construction (theta - beta), through the mm units and the projection
    ang = truth["ankle_angle_rad"]
    assert np.degrees(np.nanmax(np.abs(tr.ankle_angle.x - ang["angle"]))) < 1.5
    assert np.isnan(tr.ankle_angle.x).sum() > 0  # the knee marker's gap stays a gap
    c = read_c3d(f)
    for cop, centre in zip(c.plate_cop_m, truth["plate_centres_m"], strict=True):
        np.testing.assert_allclose(np.nanmedian(cop, axis=0), centre, atol=2e-3)
    jumps = events_stage(tr)
    assert len(jumps) == 3
    for j, jt in zip(jumps, truth["jumps"], strict=True):
        assert abs(j.takeoff_time_s - jt["takeoff_time_s"]) < 0.002
        assert abs(j.movement_onset_s - jt["movement_onset_s"]) < 0.030
        assert j.body_mass_kg == pytest.approx(truth["body_mass_kg"], rel=5e-3)


def test_no_quiet_standing_before_a_take_off_names_the_window():
    t = np.arange(0, 3.0, 1e-3)
    F = 700 + 300 * np.sin(2 * np.pi * 1.5 * t)
    F[(t > 2.0) & (t < 2.4)] = 0.0
    with pytest.raises(DataError, match="quiet standing.*s window") as e:
        detect_jumps("x.csv", t, [F])
    assert "array(" not in str(e.value)


# --- the stages one by one -------------------------------------------------------------------


def test_activation_and_comparison_stages_alone():
    from jumpctl.study.lab import comparison_stage
    from jumpctl.study.stages import activation_stage

    truth = json.loads(FIXTURE.with_suffix(".json").read_text())
    tr = read_c3d_trial(FIXTURE, _labels(truth))
    (pa,) = events_stage(tr)
    em = activation_stage(tr, pa)
    assert abs(em.activation_time_s - truth["jumps"][0]["activation_time_s"]) < 0.03
    assert activation_stage(read_c3d_trial(FIXTURE), pa) is None
    model = subject_stage(pa, truth["height_m"])
    s = comparison_stage(pa, em, model, None, has_ankle=False)
    assert s["body_mass_kg"] == pa.body_mass_kg and s["activation_time_s"] == em.activation_time_s
    assert s["simulated_jump_height_m"] is None and "--ankle" in s["not_available"]["simulation"]
