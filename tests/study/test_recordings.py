"""Recording analysis (§2.2): a virtual subject's recordings, analytic records, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from jumpctl.study.lab import render_session
from jumpctl.study.recordings import DataError, analyze_emg, analyze_plate, analyze_vibration


@pytest.fixture
def session(lab_session):
    return lab_session


def test_plate_mass_and_height_recovered(session):
    d, truth = session
    pa = analyze_plate(d / "plate.csv")
    assert abs(pa.body_mass_kg - truth["body_mass_kg"]) / truth["body_mass_kg"] < 0.005
    assert abs(pa.jump_height_m - truth["jump_height_m"]) < 0.01
    assert abs(pa.takeoff_time_s - truth["takeoff_time_s"]) < 0.003


def test_emg_activation_of_the_model_rendered_burst(session):
    """The model-rendered truth is the literal 95 %-of-maximum rule on the noise-free processed
    burst (a 20 ms rise, then a decay): the literal rule recovers it within 5 ms, the fitted
    rise (robust to burst shape, tests/study/test_emg.py) within 15 ms."""
    d, truth = session
    em = analyze_emg(d / "emg.csv", until_s=truth["takeoff_time_s"])
    literal = em.quality["activation_time_95pct_of_maximum_s"]
    assert abs(literal - truth["activation_time_s"]) < 0.005
    assert abs(em.activation_time_s - truth["activation_time_s"]) < 0.015


@pytest.mark.slow
def test_emg_recovery_over_noise_seeds(tmp_path):
    """The model-rendered burst under the stochastic carrier: median error over seeds < 15 ms."""
    errs = []
    for seed in range(6):
        t = render_session(tmp_path / str(seed), seed=seed)
        em = analyze_emg(tmp_path / str(seed) / "emg.csv", until_s=t["takeoff_time_s"])
        errs.append(abs(em.activation_time_s - t["activation_time_s"]))
    assert np.median(errs) < 0.015


def test_free_vibration_stiffness_and_damping(session):
    d, truth = session
    r = 0.04877  # moment arm used only to convert; the check is on K, B
    v = analyze_vibration(d / "vibration.csv", truth["vibration_inertia_kg_m2"], r)
    assert v.natural_frequency_Hz == pytest.approx(truth["natural_frequency_Hz"], rel=1e-3)
    assert v.damping_ratio == pytest.approx(truth["damping_ratio"], rel=0.05)


def _write(path, header, rows):
    path.write_text(header + "\n" + "\n".join(",".join(str(x) for x in r) for r in rows) + "\n")


@pytest.mark.parametrize(
    "kind, match",
    [
        ("missing_column", "force_z_N"),
        ("nan", "line 5"),
        ("unsorted", "not strictly increasing"),
        ("rate", "need at least 500 Hz"),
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
        rows = rows[::4]
    elif kind == "no_flight":
        rows = [(a, 0.0) for a, _ in rows]
    p = tmp_path / "plate.csv"
    _write(p, header, rows)
    with pytest.raises(DataError, match=match) as exc:
        analyze_plate(p)
    assert "plate.csv" in str(exc.value)


def test_plate_of_a_constant_push_against_the_closed_form(tmp_path):
    """Quiet stance, a constant net push P for tp, then flight at -m g: take-off speed
    v = P tp / m, rise y = P tp^2 / (2 m), jump height y + v^2 / (2 g)."""
    m, g, P, tp = 70.0, 9.81, 700.0, 0.2
    t = np.round(np.arange(0.0, 2.5, 1e-3), 6)
    v_to = P * tp / m
    t_push, t_to = 1.0, 1.0 + tp
    t_land = t_to + 2 * v_to / g
    F = np.zeros_like(t)
    F[(t >= t_push) & (t < t_to)] = P
    F[(t >= t_to) & (t < t_land)] = -m * g
    p = tmp_path / "plate.csv"
    _write(p, "time_s,force_z_N", list(zip(t, F, strict=True)))
    pa = analyze_plate(p, gravity_mps2=g)
    assert pa.body_mass_kg == pytest.approx(m, rel=1e-9)
    assert pa.movement_onset_s == pytest.approx(t_push, abs=1.5e-3)
    assert pa.takeoff_time_s == pytest.approx(t_to, abs=1.5e-3)
    assert pa.landing_time_s == pytest.approx(t_land, abs=1.5e-3)
    h = P * tp**2 / (2 * m) + v_to**2 / (2 * g)
    assert pa.jump_height_m == pytest.approx(h, abs=3e-3)  # step edges cost O(dt) in v


def test_free_vibration_of_a_known_oscillator(tmp_path):
    """A record of J x'' + B x' + K x = 0 gives back K and B (and k = K / r^2 along the tendon)."""
    J, K, B, r = 0.05, 120.0, 0.3, 0.05
    wn = np.sqrt(K / J)
    zeta = B / (2 * np.sqrt(K * J))
    wd = wn * np.sqrt(1 - zeta**2)
    t = np.arange(0.0, 3.0, 1e-3)
    x0 = 0.1
    x = 0.02 + x0 * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    p = tmp_path / "vibration.csv"
    _write(p, "time_s,angle_rad", list(zip(t, x, strict=True)))
    v = analyze_vibration(p, J, r)
    assert v.natural_frequency_Hz == pytest.approx(wn / (2 * np.pi), rel=1e-4)
    assert v.damping_ratio == pytest.approx(zeta, rel=1e-3)
    assert v.rotational_stiffness_Nm_per_rad == pytest.approx(K, rel=2e-4)
    assert v.rotational_damping_Nm_s_per_rad == pytest.approx(B, rel=2e-3)
    assert v.stiffness_N_per_m == pytest.approx(K / r**2, rel=2e-4)
    assert v.fit_rms_rad < 1e-6
