"""jumpctl study: optimal jumps over a design parameter, continued from point to point."""

import json

import numpy as np
import pytest
from jumpctl.ocp.mesh import APEX_RTOL

from jumpctl.cli.app import main


@pytest.mark.parametrize(
    "limits",
    ["5", "3,3", "4,-1", "a:b:3", "5:1:1", "nan,2"],
)
def test_bad_limits_exit_2_naming_the_flag(tmp_path, capsys, limits):
    out = tmp_path / "s"
    assert main(["study", "ankle-torque", "--limits", limits, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--limits" in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.slow
def test_a_weaker_ankle_never_jumps_higher_and_the_files_agree(tmp_path):
    """Three limits from 20 N m down: each chain's optimum does not rise as the limit falls.

    A robot with a weaker ankle motor has fewer torque histories, so its optimum cannot be
    higher (to the mesh resolution, 0.1 %); the points after the first are continued from
    their neighbour, and every point's mesh passed its check.
    """
    out = tmp_path / "study"
    assert main(["study", "ankle-torque", "--limits", "20,16,12", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["kind"] == "study" and len(s["points"]) == 3
    for fam in ("no_link", "link"):
        h = [p[fam]["jump_height_m"] for p in s["points"]]
        assert all(p[fam]["success"] and p[fam]["converged"] for p in s["points"]), fam
        assert all(b <= a * (1 + APEX_RTOL) for a, b in zip(h, h[1:], strict=False)), (fam, h)
        assert [p[fam]["source"] for p in s["points"]] == ["search", "chain", "chain"]
    with np.load(out / "points.npz", allow_pickle=False) as z:
        np.testing.assert_allclose(z["ankle_torque_limit_Nm"], [20.0, 16.0, 12.0])
        np.testing.assert_allclose(
            z["link_jump_height_m"], [p["link"]["jump_height_m"] for p in s["points"]]
        )
    assert (out / "study.png").stat().st_size > 10_000
    assert (out / "points.csv").read_text().count("\n") == 4
