"""The jump report: figures and a page, from the files of a result directory only."""

import re
import shutil

import numpy as np
import pytest

from jumpctl.exceptions import ResultFileError
from jumpctl.io.results import REQUIRED_ARRAYS, REQUIRED_SUMMARY_KEYS, load_result, write_result
from jumpctl.report.jump import FIGURES, write_report

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def jump_copy(jump_result_dir, tmp_path):
    d = tmp_path / "jump"
    shutil.copytree(jump_result_dir, d)
    return d


def test_report_of_a_simulated_jump_writes_non_blank_figures(jump_copy):
    from PIL import Image

    written = write_report(jump_copy)
    names = {p.name for p in written}
    assert names == {f"{f}.png" for f in FIGURES} | {"report.md", "report.html"}
    for name in FIGURES:
        p = jump_copy / f"{name}.png"
        assert p.read_bytes()[:8] == PNG, name
        img = np.asarray(Image.open(p).convert("L"), dtype=float)
        assert img.std() > 5, f"{name} is blank"
    assert not [p for p in jump_copy.iterdir() if p.name.endswith(".tmp")]
    # the result itself is untouched
    s0, a0 = load_result(jump_copy)
    assert "jump_height_m" in s0 and a0["t"].size > 10


def _synthetic(d, **summary):
    """A result directory with known numbers and no simulation behind it."""
    n = 50
    t = np.linspace(0.0, 0.5, n)
    arrays = {k: np.zeros((n, 2)) for k in REQUIRED_ARRAYS}
    arrays.update(
        t=t,
        q=np.zeros((n, 6)),
        v=np.zeros((n, 6)),
        tau=np.column_stack([np.sin(10 * t), np.cos(10 * t), t]),
        phase=np.repeat([0, 1, 2], [20, 10, 20]),
        link_force_N=np.maximum(0.0, np.sin(8 * t)) * 100,
    )
    s = {k: 0.0 for k in REQUIRED_SUMMARY_KEYS}
    zero = {"ankle": 0.0, "knee": 0.0, "hip": 0.0}
    s.update(model="biarticular_leg", link_enabled=True, mass_kg=4.426, gravity_mps2=9.81)
    s.update(max_abs_torque_Nm=zero, positive_work_J=zero)
    s.update(summary)
    write_result(d, s, arrays)
    return d


def _md_table(text):
    return dict(re.findall(r"^\| `([^`]+)` \| (.*) \|$", text, flags=re.M))


def test_page_shows_the_summary_numbers_to_four_digits_escaped(tmp_path):
    model = "<script>alert(1)</script>"
    d = _synthetic(
        tmp_path / "r",
        jump_height_m=0.123456789,
        positive_work_J={"ankle": 12345.678, "knee": 0.5, "hip": 0.25},
        model=model,
    )
    write_report(d)
    md = (d / "report.md").read_text()
    table = _md_table(md)
    for key in REQUIRED_SUMMARY_KEYS:
        assert key in table, key
    assert float(table["jump_height_m"]) == pytest.approx(0.123456789, rel=5e-4)
    assert table["positive_work_J"] == "ankle 1.235e+04, knee 0.5, hip 0.25"
    page = (d / "report.html").read_text()
    assert "<script>" not in page and "&lt;script&gt;" in page
    for f in FIGURES:
        assert f"<img src='{f}.png'" in page and f"({f}.png)" in md


def test_bad_result_directory_is_refused_and_nothing_is_written(tmp_path, jump_result_dir):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ResultFileError):
        write_report(empty)
    assert not any(empty.iterdir())
    bad = tmp_path / "bad"
    shutil.copytree(jump_result_dir, bad)
    (bad / "trajectory.npz").write_bytes((bad / "trajectory.npz").read_bytes()[:100])
    before = sorted(p.name for p in bad.iterdir())
    with pytest.raises(ResultFileError, match="trajectory.npz"):
        write_report(bad)
    assert sorted(p.name for p in bad.iterdir()) == before
