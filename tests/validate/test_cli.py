"""``jumpctl validate``: a good run writes its files beside the result; bad input exits 2."""

import hashlib
import json
import shutil
import sys

import numpy as np
import pytest

from jumpctl.cli import main


def _snapshot(d):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(d.iterdir())}


@pytest.fixture
def result(tmp_path, jump_result_dir):
    d = tmp_path / "r"
    shutil.copytree(jump_result_dir, d)
    return d


def test_validate_writes_its_files_and_leaves_the_result_intact(result, capsys):
    before = _snapshot(result)
    assert main(["validate", str(result), "--mode", "open"]) == 0
    after = _snapshot(result)
    assert {k: after[k] for k in before} == before
    assert set(after) - set(before) == {"validation.json", "validation.png", "mujoco_open.npz"}
    v = json.loads((result / "validation.json").read_text())
    assert set(v["modes"]) == {"open"}
    d = v["modes"]["open"]["difference"]
    assert abs(d["jump_height_m"]) < 2e-3
    assert v["settings"]["friction_coefficient"] == 0.8
    with np.load(result / "mujoco_open.npz") as z:
        assert z["q"].shape[1] == 6
    assert "MuJoCo open" in capsys.readouterr().out


def _fails(argv, capsys, *needles):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for n in needles:
        assert n in err, err
    return err


def test_directory_without_the_arrays_it_needs(result, capsys):
    with np.load(result / "trajectory.npz") as z:
        arrays = {k: z[k] for k in z.files if k != "tau"}
    np.savez(result / "trajectory.npz", **arrays)
    before = _snapshot(result)
    _fails(["validate", str(result)], capsys, "trajectory.npz", "tau")
    assert _snapshot(result) == before


def test_a_model_mujoco_cannot_represent(tmp_path, human_result_dir, capsys):
    d = tmp_path / "h"
    shutil.copytree(human_result_dir, d)
    urdf = d / "human.urdf"
    text = urdf.read_text()
    start = text.index('<link name="thigh">')
    mass = text.index("<mass value=", start)
    end = text.index("/>", mass)
    urdf.write_text(text[:mass] + '<mass value="0.0"' + text[end:])
    before = _snapshot(d)
    _fails(["validate", str(d)], capsys, "human.urdf", "MuJoCo cannot represent")
    assert _snapshot(d) == before


def test_mujoco_not_installed(result, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    before = _snapshot(result)
    _fails(["validate", str(result)], capsys, "jumpctl[mujoco]")
    assert _snapshot(result) == before


@pytest.mark.parametrize(
    ("flags", "needle"),
    [
        (["--timestep", "0"], "--timestep"),
        (["--timestep", "0.5"], "--timestep"),
        (["--friction", "-1"], "--friction"),
        (["--solref", "0.0001", "1"], "--solref TIMECONST"),
        (["--solref", "0.02", "0"], "--solref DAMPRATIO"),
        (["--perturbation", "-1e-4"], "--perturbation"),
        (["--perturbation", "1"], "--perturbation"),
    ],
)
def test_bad_flag_values(result, capsys, flags, needle):
    before = _snapshot(result)
    _fails(["validate", str(result), *flags], capsys, needle)
    assert _snapshot(result) == before


def test_a_result_another_run_is_writing(result, capsys):
    from jumpctl.io.resultdir import claim

    before = _snapshot(result)
    with claim(result, "simulate"):
        _fails(["validate", str(result), "--mode", "open"], capsys, "another jumpctl run")
    assert _snapshot(result) == before


def test_bad_mode_and_missing_directory(tmp_path, capsys):
    assert main(["validate", str(tmp_path), "--mode", "closed"]) == 2  # argparse's status
    assert "--mode" in capsys.readouterr().err
    _fails(["validate", str(tmp_path / "nope")], capsys, "nope", "not found")


def test_view_validation_needs_the_replay_file(result, capsys):
    _fails(["view", str(result), "--validation", "open", "--no-open"], capsys, "mujoco_open.npz")


def test_report_includes_the_validation(result):
    assert main(["validate", str(result), "--mode", "tracked"]) == 0
    assert main(["report", str(result)]) == 0
    md = (result / "report.md").read_text()
    assert "MuJoCo tracked" in md and "validation.png" in md and "stale" not in md
    # the project's own open-loop estimate is shown also when MuJoCo's (open mode) was not run
    row = next(line for line in md.splitlines() if "open-loop growth of a start error" in line)
    assert "x (linearised)" in row
    with np.load(result / "trajectory.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["tau"] = arrays["tau"] * 1.01
    np.savez(result / "trajectory.npz", **arrays)
    assert main(["report", str(result)]) == 0
    assert "stale" in (result / "report.md").read_text()


@pytest.mark.slow
def test_an_ill_conditioned_plan_is_said_so_with_both_estimates(
    tmp_path, default_solve_dir, capsys
):
    """The default optimum's open-loop warning names MuJoCo's and the project's own growth."""
    d = tmp_path / "solve"
    shutil.copytree(default_solve_dir, d)
    for f in ("validation.json", "validation.png", "mujoco_open.npz", "mujoco_tracked.npz"):
        (d / f).unlink(missing_ok=True)
    assert main(["validate", str(d)]) == 0
    out = capsys.readouterr().out
    warning = next(line for line in out.splitlines() if line.startswith("warning:"))
    assert "ill-conditioned" in warning and "linearised" in warning
    lin = json.loads((d / "validation.json").read_text())["project_open_loop_linearisation"]
    assert f"{lin['stance_growth_per_joint']:.1f}x" in warning
    assert [p["contact"] for p in lin["phases"]] == ["flat_foot", "toe_pivot"]
