"""The wheel of `pip wheel .` installs in a fresh venv, imports as jumpctl only, and runs."""

import json
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_installs_and_runs_in_a_fresh_venv(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(ROOT), "-w", str(wheels)],
        check=True,
        capture_output=True,
    )
    (wheel,) = wheels.glob("jumpctl-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"jumpctl"}
    assert "jumpctl/ocp/problem.py" in names and "jumpctl/urdf/biarticular_leg.urdf" in names
    assert not any(n.startswith("ocp/") for n in names)

    # the dependencies come from this interpreter's site-packages; jumpctl from the wheel only
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(system_site_packages=True, with_pip=False).create(env_dir)
    py = env_dir / "bin" / "python"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(py),
            "install",
            "-q",
            "--no-deps",
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    probe = (
        "import importlib.util, json, jumpctl, jumpctl.ocp.problem as p;"
        "from jumpctl.model.description import default_urdf_path as u;"
        "print(json.dumps([jumpctl.__file__, p.__file__, str(u()), u().is_file(),"
        " importlib.util.find_spec('ocp') is None]))"
    )
    out = subprocess.run([str(py), "-c", probe], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    pkg, ocp_file, urdf, urdf_exists, no_top_level_ocp = json.loads(out.stdout)
    site = str(env_dir)
    assert pkg.startswith(site) and ocp_file.startswith(site) and urdf.startswith(site)
    assert urdf_exists and no_top_level_ocp

    run = subprocess.run(
        [str(env_dir / "bin" / "jumpctl"), "urdf", "--out", str(tmp_path / "leg.urdf")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "leg.urdf").read_text() == (
        ROOT / "urdf" / "biarticular_leg.urdf"
    ).read_text()
