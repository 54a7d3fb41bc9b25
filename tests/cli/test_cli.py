import json

import numpy as np

from jumpctl.cli.main import main
from jumpctl.io.results import REQUIRED_ARRAYS, REQUIRED_SUMMARY_KEYS, load_result


def test_simulate_writes_the_result_contract(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--out", str(out)]) == 0
    assert "jump height" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    for k in REQUIRED_SUMMARY_KEYS:
        assert k in summary
    with np.load(out / "trajectory.npz", allow_pickle=False) as z:
        for k in REQUIRED_ARRAYS:
            assert k in z.files
        assert z["q"].shape[1] == 6 and z["tau"].shape[1] == 3
    s, arrays = load_result(out)
    assert s["link_enabled"] is True


def test_no_link_flag(tmp_path):
    out = tmp_path / "nolink"
    assert main(["simulate", "--no-link", "--out", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text())["link_enabled"] is False


def test_bad_inputs_exit_2_and_write_nothing(tmp_path, capsys):
    cases = [
        ["--stiffness", "-5"],
        ["--activation-time", "1.5"],
        ["--torque-limit", "0"],
        ["--urdf", str(tmp_path / "missing.urdf")],
        ["--squat-knee-deg", "200"],
        ["--torque-limit", "3"],
        ["--push-duration", "-1"],
    ]
    for i, extra in enumerate(cases):
        out = tmp_path / f"bad{i}"
        assert main(["simulate", "--out", str(out), *extra]) == 2, extra
        err = capsys.readouterr().err
        assert "error" in err
        assert not out.exists() or not any(out.iterdir())


def test_malformed_urdf(tmp_path, capsys):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    assert main(["simulate", "--urdf", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "bad.urdf" in capsys.readouterr().err


def test_corrupt_result_file(tmp_path):
    import pytest

    from jumpctl.exceptions import ResultFileError

    out = tmp_path / "run"
    assert main(["simulate", "--no-link", "--out", str(out)]) == 0
    data = (out / "trajectory.npz").read_bytes()
    (out / "trajectory.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(ResultFileError, match="trajectory.npz"):
        load_result(out)
