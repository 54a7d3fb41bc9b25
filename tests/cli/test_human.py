"""The human commands of the CLI (human-model, simulate-human, analyze, sweep): bad input."""

import pytest

from jumpctl.cli.app import main


@pytest.fixture
def session(lab_session):
    return lab_session[0]


def test_cli_analyze_bad_input_exits_2_and_writes_nothing(session, tmp_path, capsys):
    d = session
    bad = tmp_path / "emg.csv"
    bad.write_text("time_s,emg\n0,1\n")
    out = tmp_path / "out"
    rc = main(
        ["analyze", "--plate", str(d / "plate.csv"), "--ankle", str(d / "ankle.csv")]
        + ["--emg", str(bad), "--out", str(out), "--no-progress"]
    )
    assert rc == 2
    assert "emg.csv" in capsys.readouterr().err
    assert not out.exists()
    rc = main(["analyze", "--plate", "x.csv", "--ankle", "y", "--emg", "z", "--out", str(out)])
    assert rc == 2 and not out.exists()


def test_human_model_and_sweep_bad_arguments_are_named(tmp_path, capsys):
    out = tmp_path / "out"
    rc = main(["human-model", "--height-m", "3.5", "--out", str(out)])
    assert rc == 2 and "height_m" in capsys.readouterr().err and not out.exists()
    rc = main(["sweep", "--k-min", "-1", "--out", str(out)])
    assert rc == 2 and "--k-min" in capsys.readouterr().err and not out.exists()
    rc = main(["simulate-human", "--k-at=-8e5", "--out", str(out)])
    assert rc == 2 and "error" in capsys.readouterr().err and not out.exists()


def test_simulate_human_writes_a_human_result(human_result_dir):
    from jumpctl.io.results import load_result

    s, arrays = load_result(human_result_dir)
    assert s["model"] == "human"
    assert (human_result_dir / "human.urdf").is_file()
    assert arrays["q"].shape[1] == 6
