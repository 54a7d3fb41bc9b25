"""Measured-data pipeline (§2.2) on synthetic recordings of a virtual subject; bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from jumpctl.cli.main import main
from jumpctl.model.human import HumanLink, HumanSubject
from jumpctl.study.lab import analyze_session, render_session
from jumpctl.study.recordings import DataError, analyze_emg, analyze_plate, analyze_vibration


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    d = tmp_path_factory.mktemp("session")
    truth = render_session(d, HumanSubject(1.80, 75.0), HumanLink(k_at_N_per_m=8e5), seed=3)
    return d, truth


def test_plate_mass_and_height_recovered(session):
    d, truth = session
    pa = analyze_plate(d / "plate.csv")
    assert abs(pa.body_mass_kg - truth["body_mass_kg"]) / truth["body_mass_kg"] < 0.005
    assert abs(pa.jump_height_m - truth["jump_height_m"]) < 0.01
    assert abs(pa.takeoff_time_s - truth["takeoff_time_s"]) < 0.003


def test_emg_activation_recovered_within_5ms(session):
    d, truth = session
    em = analyze_emg(d / "emg.csv", until_s=truth["takeoff_time_s"])
    assert abs(em.activation_time_s - truth["activation_time_s"]) < 0.005


def test_emg_recovery_over_noise_seeds(tmp_path):
    """The 95 % rule under the stochastic EMG carrier: median error over seeds < 5 ms."""
    errs = []
    for seed in range(6):
        t = render_session(tmp_path / str(seed), seed=seed)
        em = analyze_emg(tmp_path / str(seed) / "emg.csv", until_s=t["takeoff_time_s"])
        errs.append(abs(em.activation_time_s - t["activation_time_s"]))
    assert np.median(errs) < 0.005


def test_free_vibration_stiffness_and_damping(session):
    d, truth = session
    r = 0.04877  # moment arm used only to convert; the check is on K, B
    v = analyze_vibration(d / "vibration.csv", truth["vibration_inertia_kg_m2"], r)
    assert v.natural_frequency_Hz == pytest.approx(truth["natural_frequency_Hz"], rel=1e-3)
    assert v.damping_ratio == pytest.approx(truth["damping_ratio"], rel=0.05)


def test_analyze_session_outputs(session, tmp_path):
    d, truth = session
    s = analyze_session(
        d / "plate.csv",
        d / "ankle.csv",
        d / "emg.csv",
        tmp_path / "out",
        1.80,
        vibration=d / "vibration.csv",
        n_stiffness=3,
        n_activation=4,
        workers=1,
        progress=False,
    )
    for key in (
        "body_mass_kg",
        "measured_jump_height_m",
        "activation_time_s",
        "knee_angle_at_activation_deg",
        "simulated_jump_height_m",
        "optimal_activation_time_s",
        "optimal_knee_angle_deg",
        "optimal_stiffness_N_per_m",
        "optimal_jump_height_m",
    ):
        assert key in s and s[key] is not None and math.isfinite(s[key]), key
    # the whole pipeline recovers the virtual subject
    assert abs(s["body_mass_kg"] - truth["body_mass_kg"]) / truth["body_mass_kg"] < 0.005
    assert abs(s["measured_jump_height_m"] - truth["jump_height_m"]) < 0.01
    assert abs(s["activation_time_s"] - truth["activation_time_s"]) < 0.005
    # the free vibration and the assumed k_GA give back the virtual subject's tendon
    assert s["k_at_N_per_m"] == pytest.approx(truth["k_at_N_per_m"], rel=0.02)
    on_disk = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert on_disk["body_mass_kg"] == pytest.approx(s["body_mass_kg"])
    assert (tmp_path / "out" / "trajectory.npz").is_file()


def _write(path, header, rows):
    path.write_text(header + "\n" + "\n".join(",".join(str(x) for x in r) for r in rows) + "\n")


@pytest.mark.parametrize(
    "kind, match",
    [
        ("missing_column", "force_z_N"),
        ("nan", "line 5"),
        ("unsorted", "not strictly increasing"),
        ("rate", "expected 1000 Hz"),
        ("no_flight", "flight phase"),
    ],
)
def test_bad_plate_files_are_named(tmp_path, kind, match):
    t = np.arange(0, 2, 1e-3)
    F = np.zeros_like(t)
    F[(t > 1.0) & (t < 1.4)] = -750.0
    rows = list(zip(t, F, strict=True))
    header = "time_s,force_z_N"
    if kind == "missing_column":
        header = "time_s,fz"
    elif kind == "nan":
        rows[3] = (rows[3][0], "nan")
    elif kind == "unsorted":
        rows[10], rows[11] = rows[11], rows[10]
    elif kind == "rate":
        rows = rows[::2]
    elif kind == "no_flight":
        rows = [(a, 0.0) for a, _ in rows]
    p = tmp_path / "plate.csv"
    _write(p, header, rows)
    with pytest.raises(DataError, match=match) as exc:
        analyze_plate(p)
    assert "plate.csv" in str(exc.value)


def test_cli_analyze_bad_input_exits_2_and_writes_nothing(session, tmp_path, capsys):
    d, _ = session
    bad = tmp_path / "emg.csv"
    bad.write_text("time_s,emg\n0,1\n")
    out = tmp_path / "out"
    rc = main(
        [
            "analyze",
            "--plate",
            str(d / "plate.csv"),
            "--ankle",
            str(d / "ankle.csv"),
            "--emg",
            str(bad),
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    assert rc == 2
    assert "emg.csv" in capsys.readouterr().err
    assert not out.exists()
    rc = main(["analyze", "--plate", "x.csv", "--ankle", "y", "--emg", "z", "--out", str(out)])
    assert rc == 2 and not out.exists()
    rc = main(["human-model", "--height-m", "3.5", "--out", str(out)])
    assert rc == 2 and "height_m" in capsys.readouterr().err and not out.exists()
    rc = main(["sweep", "--k-min", "-1", "--out", str(out)])
    assert rc == 2 and "--k-min" in capsys.readouterr().err and not out.exists()
