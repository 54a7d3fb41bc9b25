"""The simulate command: result contract, exit codes, nothing written on bad input."""

import json

import numpy as np
import pinocchio as pin
import pytest

from jumpctl.cli.app import main
from jumpctl.io.results import REQUIRED_ARRAYS, REQUIRED_SUMMARY_KEYS, load_result
from jumpctl.model.leg import Contact, LegModel


def test_simulate_with_a_given_duration_writes_a_consistent_result(tmp_path, capsys):
    """The summary agrees with its own trajectory and with an independent COM computation."""
    out = tmp_path / "run"
    assert main(["simulate", "--push-duration", "0.14", "--out", str(out)]) == 0
    assert "jump height" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert set(REQUIRED_SUMMARY_KEYS) <= set(summary)
    with np.load(out / "trajectory.npz", allow_pickle=False) as z:
        assert set(REQUIRED_ARRAYS) <= set(z.files)
        q, tau, phase, com = z["q"], z["tau"], z["phase"], z["com_position"]
    assert q.shape[1] == 6 and tau.shape[1] == 3
    s, _ = load_result(out)
    assert s["link_enabled"] is True
    # jump height = ballistic apex above the standing COM; the standing COM from Pinocchio
    leg = LegModel()
    air = leg.models[Contact.FLIGHT]
    standing = pin.centerOfMass(air, air.createData(), np.zeros(6))[2]
    flight = phase == int(Contact.FLIGHT)
    assert flight.sum() > 50
    sampled_apex = com[flight, 1].max()
    assert summary["jump_height_m"] == pytest.approx(sampled_apex - standing, abs=1e-4)
    assert summary["jump_height_m"] > 0.05
    peaks = summary["max_abs_torque_Nm"]
    assert [peaks[n] for n in ("ankle", "knee", "hip")] == pytest.approx(
        np.abs(tau).max(axis=0), rel=1e-12
    )


@pytest.mark.slow
def test_simulate_searches_the_duration_and_writes_the_contract(tmp_path):
    out = tmp_path / "run"
    assert main(["simulate", "--out", str(out)]) == 0
    s, arrays = load_result(out)
    assert s["link_enabled"] is True and s["push_duration_s"] > 0
    assert arrays["q"].shape[1] == 6


@pytest.mark.slow
def test_no_link_flag(tmp_path):
    out = tmp_path / "nolink"
    assert main(["simulate", "--no-link", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["link_enabled"] is False
    with np.load(out / "trajectory.npz", allow_pickle=False) as z:
        assert np.all(z["link_force_N"] == 0.0)


FAST_BAD = [  # the message names the flag the user typed
    (["--stiffness", "-5"], "--stiffness"),
    (["--torque-limit", "0"], "--torque-limit"),
    (["--urdf", "missing.urdf"], "missing.urdf"),
    (["--squat-knee-deg", "200"], "--squat-knee-deg"),
    (["--push-duration", "-1"], "--push-duration"),
    (["--push-duration", "1e-9"], "--push-duration"),
    (["--no-link", "--stiffness", "5000"], "--no-link"),
    (["--activation-knee-deg", "500"], "--activation-knee-deg"),
    (["--activation-time", "-1"], "--activation-time"),
    (["--damping", "-1"], "--damping"),
    (["--friction", "0"], "--friction"),
]
SLOW_BAD = [  # found only by simulating
    (["--activation-time", "1.5"], "--activation-time"),
    (["--torque-limit", "3"], "cannot jump"),
    (["--stiffness", "1e300"], "--stiffness"),
]


def _bad(tmp_path, capsys, extra, match):
    out = tmp_path / "bad"
    extra = [str(tmp_path / x) if x.endswith(".urdf") else x for x in extra]
    assert main(["simulate", "--out", str(out), *extra]) == 2, extra
    err = capsys.readouterr().err
    assert "error" in err and match in err, err
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("extra, match", FAST_BAD, ids=[c[0][0] for c in FAST_BAD])
def test_bad_inputs_exit_2_and_write_nothing(tmp_path, capsys, extra, match):
    _bad(tmp_path, capsys, extra, match)


@pytest.mark.slow
@pytest.mark.parametrize("extra, match", SLOW_BAD, ids=[c[0][0] for c in SLOW_BAD])
def test_infeasible_runs_exit_2_and_write_nothing(tmp_path, capsys, extra, match):
    _bad(tmp_path, capsys, extra, match)


def test_malformed_urdf(tmp_path, capsys):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    assert main(["simulate", "--urdf", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "bad.urdf" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
