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


def _solve_like(d):
    """A solve result's summary shape: top level = replay, plus plan and replay sections."""
    plan = {
        "jump_height_m": 0.5451,
        "takeoff_time_s": 0.2627,
        "dynamics_gap": 1.7e-4,
        "checks": {"max_friction_ratio": 0.7765, "violated": False},
        "positive_work_total_J": 67.44,
    }
    replay = {
        "jump_height_m": 0.5485,
        "takeoff_time_s": 0.263,
        "max_state_gap": 0.0074,
        "checks": {"max_friction_ratio": 0.7977, "violated": False},
        "positive_work_total_J": 65.81,
    }
    d = _synthetic(
        d,
        kind="solve",
        jump_height_m=0.5485,
        flight_height_m=0.5198,
        takeoff_time_s=0.263,
        push_duration_s=None,
        activation_time_s=None,
        max_friction_ratio=0.7977,
        plan=plan,
        replay=replay,
    )
    n = 7
    np.savez(
        d / "ocp_solution.npz",
        t=np.linspace(0, 0.5, n),
        q=np.zeros((n, 6)),
        v=np.zeros((n, 6)),
        tau=np.ones((n, 3)),
    )
    return d


def _md_tables(text):
    """Every markdown table of the page: {first cell: [other cells]}."""
    rows = re.findall(r"^\| `?([^`|]+?)`? \|(.*)\|$", text, flags=re.M)
    return {k.strip(): [c.strip() for c in rest.split("|")] for k, rest in rows}


def test_solve_report_shows_plan_and_replay_side_by_side(tmp_path):
    d = _solve_like(tmp_path / "solve")
    write_report(d)
    md = (d / "report.md").read_text()
    assert "| quantity | plan (optimiser) | replay (simulator) |" in md
    rows = _md_tables(md)
    assert rows["jump_height_m"] == ["0.5451", "0.5485"]
    assert rows["takeoff_time_s"] == ["0.2627", "0.263"]
    assert rows["checks.max_friction_ratio"] == ["0.7765", "0.7977"]
    assert rows["dynamics_gap"] == ["0.00017", "–"]  # the plan's own
    assert rows["max_state_gap"] == ["–", "0.0074"]  # the replay's own
    # neither section has a flight height: the top level (the replay's) is in the first table
    assert rows["flight_height_m"] == ["0.5198"]
    # a quantity that a solve does not have gets no row, and the replay's top-level copies
    # are not shown twice
    assert "push_duration_s" not in md and "activation_time_s" not in md and "None" not in md
    assert md.count("jump_height_m") == 1 and md.count("max_friction_ratio") == 1
    page = (d / "report.html").read_text()
    assert "<th>plan (optimiser)</th><th>replay (simulator)</th>" in page


def test_simulate_report_drops_none_rows(tmp_path):
    d = _synthetic(tmp_path / "r", push_duration_s=None, activation_time_s=0.05)
    write_report(d)
    table = _md_table((d / "report.md").read_text())
    assert "push_duration_s" not in table and table["activation_time_s"] == "0.05"
    assert "plan (optimiser)" not in (d / "report.md").read_text()


def test_unreadable_plan_is_named(tmp_path):
    d = _solve_like(tmp_path / "solve")
    (d / "ocp_solution.npz").write_bytes(b"not a zip")
    with pytest.raises(ResultFileError, match="ocp_solution.npz"):
        write_report(d)
    assert not (d / "report.md").exists()


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


@pytest.mark.parametrize("with_plan", [False, True])
def test_legends_are_off_the_data(jump_result_dir, with_plan):
    from jumpctl.report.figures import build_figures

    summary, arrays = load_result(jump_result_dir)
    plan = {k: arrays[k][::10] for k in ("t", "q", "tau")} if with_plan else None
    figs = build_figures(summary, arrays, plan)
    assert tuple(figs) == FIGURES
    n_legends = 0
    for name, fig in figs.items():
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        boxes = [ax.get_window_extent(renderer) for ax in fig.axes]
        for ax in fig.axes:
            leg = ax.get_legend()
            if leg is None:
                continue
            n_legends += 1
            box = leg.get_window_extent(renderer)
            hit = [i for i, b in enumerate(boxes) if _overlap(box, b)]
            assert not hit, f"{name}: a legend covers axes {hit}"
        import matplotlib.pyplot as plt

        plt.close(fig)
    assert n_legends >= 7
