"""The validation record and the contact sweep."""

import shutil

import pytest

from jumpctl.validate.mjcf import ContactSettings
from jumpctl.validate.recording import load_recording
from jumpctl.validate.report import sweep_settings, validate, write_validation


def test_sweep_settings_vary_one_factor_at_a_time():
    base = ContactSettings()
    cases = sweep_settings(base)
    assert cases[0] == base
    assert {c.solref[0] for c in cases} == {0.01, 0.02, 0.04}
    assert {c.timestep_s for c in cases} == {1.25e-4, 2.5e-4, 5e-4}
    assert all(c.solref[0] >= 2 * c.timestep_s for c in cases)
    assert all(c.solref == base.solref or c.timestep_s == base.timestep_s for c in cases)


@pytest.mark.slow
def test_sweep_reports_the_spread_of_its_cases(tmp_path, jump_result_dir):
    d = tmp_path / "r"
    shutil.copytree(jump_result_dir, d)
    v = validate(load_recording(d), ("open",), sweep=True)
    sw = v.record["modes"]["open"]["sweep_contact"]
    assert len(sw["cases"]) == len(sweep_settings(ContactSettings()))
    heights = [c["jump_height_m"] for c in sw["cases"]]
    assert sw["spread"]["jump_height_m"] == pytest.approx(max(heights) - min(heights))
    assert sw["cases"][0]["jump_height_m"] == v.record["modes"]["open"]["mujoco"]["jump_height_m"]
    paths = write_validation(v, tmp_path / "elsewhere")
    assert {p.name for p in paths} == {"mujoco_open.npz", "validation.png", "validation.json"}
    assert not (d / "validation.json").exists()
