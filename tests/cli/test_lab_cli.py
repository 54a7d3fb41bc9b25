"""``jumpctl analyze --c3d/--force-file``, ``c3d-info`` and ``analyze-batch`` (issue 26)."""

import csv
import json
import shutil
from pathlib import Path

import pytest

from jumpctl.cli import main

pytest.importorskip("ezc3d")

DATA = Path(__file__).resolve().parents[1] / "data"
FIXTURE = DATA / "synthetic_cmj_2plates.c3d"
LABELS = [
    "--emg-channel",
    "Voltage.GASMED_R",
    "--ankle-marker",
    "Sub01:RANK",
    "--heel-marker",
    "Sub01:RHEE",
    "--toe-marker",
    "Sub01:RTOE",
    "--knee-marker",
    "Sub01:RKNE",
]


def test_c3d_info_lists_plates_markers_and_channels(capsys):
    assert main(["c3d-info", str(DATA / "ezc3d_qualisys_gait.c3d")]) == 0
    out = capsys.readouterr().out
    assert "2000 Hz" in out and "200 Hz" in out and "force plates: 2" in out
    assert "L_FAL" in out and "FP1_FZ" in out
    assert main(["c3d-info", "--json", str(FIXTURE)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["marker_units"] == "mm" and len(info["plates"]) == 2
    assert info["markers"]["Sub01:RKNE"]["missing_frames"] > 0


def test_analyze_c3d_with_emg_and_markers_simulates(tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["analyze", "--c3d", str(FIXTURE), *LABELS, "--height-m", "1.803", "--no-sweep",
               "--no-progress", "--out", str(out)])  # fmt: skip
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    s = json.loads((out / "summary.json").read_text())
    truth = json.loads(FIXTURE.with_suffix(".json").read_text())
    assert s["body_mass_kg"] == pytest.approx(truth["body_mass_kg"], rel=5e-3)
    assert abs(s["activation_time_s"] - truth["jumps"][0]["activation_time_s"]) < 0.03
    assert s["simulated_jump_height_m"] is not None
    assert "--no-sweep" in s["not_available"]["optimal_jump_height_m"]


def test_analyze_force_file_of_three_jumps_reports_each(tmp_path, capsys):
    from jumpctl.study.c3d_write import write_analytic_c3d

    f = tmp_path / "three.c3d"
    write_analytic_c3d(f, repetitions=3, seed=1)
    out = tmp_path / "out"
    assert main(["analyze", "--c3d", str(f), "--no-progress", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [ln.split(":")[0] for ln in lines] == ["jump 1/3", "jump 2/3", "jump 3/3"]
    for k in (1, 2, 3):
        assert (out / f"jump_{k}" / "summary.json").is_file()
    rows = list(csv.DictReader(open(out / "cohort.csv")))
    assert len(rows) == 3 and all(r["status"] == "ok" for r in rows)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--c3d", str(FIXTURE), "--plate", "x.csv"], ["--plate/--c3d/--force-file"]),
        (["--plate", "x.csv", "--emg-channel", "EMG1"], ["--emg-channel", "--c3d only"]),
        (["--c3d", str(FIXTURE), "--ankle", "a.csv"], ["--ankle", "--c3d"]),
        (["--c3d", str(FIXTURE), "--emg-channel", "GASMED"], ["--emg-channel 'GASMED'", "mean"]),
        (["--c3d", "missing.c3d"], ["missing.c3d", "not found"]),
        (["--force-file", str(DATA / "gidiel_dual_cmj_fz.txt")], ["--rate"]),
        (["--c3d", str(DATA / "ezc3d_qualisys_gait.c3d")], ["flight", " s"]),
    ],
)
def test_bad_lab_inputs_are_refused_in_one_line(tmp_path, capsys, args, words):
    out = tmp_path / "out"
    rc = main(["analyze", *args, "--no-progress", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("jumpctl: error:") and len(err.strip().splitlines()) == 1, err
    for w in words:
        assert w in err, err
    assert "Traceback" not in err and "array(" not in err
    assert not out.exists()


def test_analyze_batch_writes_the_cohort_and_lists_failures(tmp_path, capsys):
    d = tmp_path / "lab"
    d.mkdir()
    for name in ("gidiel_dual_cmj_fz.txt", "gidiel_dual_sj_fz.txt", "ezc3d_qualisys_gait.c3d"):
        shutil.copy(DATA / name, d / name)
    shutil.copy(FIXTURE, d / FIXTURE.name)
    (d / "subjects.csv").write_text("file,height_m,sex\nsynthetic_cmj_2plates.c3d,1.803,male\n")
    out = tmp_path / "cohort"
    rc = main(["analyze-batch", str(d), "--rate", "1000", "--workers", "2", "--no-progress",
               "--out", str(out)])  # fmt: skip
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    rows = {r["trial"]: r for r in csv.DictReader(open(out / "cohort.csv"))}
    assert set(rows) == {p.name for p in d.iterdir() if p.name != "subjects.csv"}
    assert rows["ezc3d_qualisys_gait.c3d"]["status"] == "failed"
    assert "flight" in rows["ezc3d_qualisys_gait.c3d"]["reason"]
    assert rows["gidiel_dual_sj_fz.txt"]["jump_type"] == "squat"
    assert float(rows["synthetic_cmj_2plates.c3d"]["body_mass_kg"]) == pytest.approx(75, rel=5e-3)
    assert (out / "cohort.md").read_text().count("could not be analysed") == 1
    assert (out / "cohort.png").stat().st_size > 1000
    s = json.loads((out / "summary.json").read_text())
    assert s["kind"] == "analyze-batch" and s["jumps_analysed"] == 3 and len(s["failed"]) == 1
