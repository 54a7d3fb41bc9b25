"""jumpctl.ocp.search: the multistart, then the refinement of each family's best start."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from jumpctl.ocp.mesh import APEX_RTOL
from jumpctl.ocp.multistart import SerialExecutor, leg_of
from jumpctl.ocp.presets import jump_setup
from jumpctl.ocp.search import optimal_jump

from jumpctl.exceptions import ParameterError
from jumpctl.sim.robot import SimulationConfig, simulate

CASES = {
    "default": {},
    "weak_ankle": {"ankle_torque_limit_Nm": 3.0},
    "human": {"model": "human"},
}


def _search(link: bool, **kw):
    setup = jump_setup(link=link, **kw)
    return setup, optimal_jump(
        setup.settings, setup.layouts, stiffness_guesses=setup.stiffness_guesses_N_per_m
    )


@pytest.fixture(scope="module", params=sorted(CASES))
def both_searches(request):
    """The link-allowed search and the no-link one of a case, with their defaults."""
    kw = CASES[request.param]
    return request.param, _search(True, **kw), _search(False, **kw)


@pytest.mark.slow
def test_link_allowed_optimum_is_never_below_the_no_link_one(both_searches):
    """A design that contains another never loses to it (default, weak-ankle robot, human).

    The link-allowed problem contains the no-link one (its ``no_link`` layout), and the search
    refines the best start of each family: the no-link candidate it refines is the
    ``--no-link`` result itself, so the link-allowed optimum is at least that, bit for bit.
    """
    case, (setup, link), (_, none) = both_searches
    standing = setup.leg.standing_com_height_m
    assert none.solution.success and link.solution.success
    assert link.solution.apex_m >= none.solution.apex_m * (1 - APEX_RTOL), case
    (cand,) = [c for c in link.candidates if c["family"] == "no_link"]
    assert cand["jump_height_m"] == none.solution.apex_m - standing
    assert link.solution.apex_m >= none.solution.apex_m
    # each refined candidate converged its mesh and the chosen one is the highest
    assert all(c["converged"] for c in link.candidates), link.candidates
    best = max(link.candidates, key=lambda c: c["jump_height_m"])
    assert best["chosen"] and link.mesh["converged"]


@pytest.mark.slow
def test_the_chapters_link_jump_is_a_start_and_never_beats_the_optimum(both_searches):
    """The chapter's controller jump with its link is among the link problem's starts."""
    case, (setup, link), _ = both_searches
    rows = [r for r in link.table if r["guess"] == "chapter_link"]
    if case == "human":  # the robot's controller cannot jump the human model
        assert rows == []
        return
    base = setup.settings
    cfg = SimulationConfig(
        actuators=base.actuators, squat=base.squat, friction_coefficient=base.friction_coefficient
    )
    try:
        sim = simulate(cfg, leg_of(base)).summary
    except ParameterError:  # a 3 N m ankle: the chapter's controller finds no push-off
        assert rows == []
        return
    if not (sim["took_off"] and sim["link_engaged_before_takeoff"]):
        assert rows == []
        return
    (row,) = rows
    assert row["layout"] == ("flat" if sim["activation_time_s"] < sim["heel_off_time_s"] else "toe")
    assert row["at_stiffness_guess"] is not None  # continued from the chapter's stiffness
    assert row["stiffness_guess_N_per_m"] == sim["stiffness_N_per_m"]
    standing = setup.leg.standing_com_height_m
    assert row["valid"] and row["jump_height_m"] >= sim["jump_height_m"]
    assert link.solution.apex_m - standing >= sim["jump_height_m"]


@pytest.mark.slow
def test_same_inputs_give_the_same_optimum_whatever_the_workers():
    """Bit for bit: twice in a pool of two workers, and once in this process alone."""
    setup = jump_setup()
    kw = {"time_scales": (1.0,), "stiffness_guesses": (2000.0,), "max_refinements": 1}
    runs = [optimal_jump(setup.settings, ("no_link", "toe"), workers=2, **kw) for _ in range(2)]
    runs.append(optimal_jump(setup.settings, ("no_link", "toe"), executor=SerialExecutor(), **kw))
    first = runs[0].solution
    for r in runs[1:]:
        assert r.solution.apex_m == first.apex_m
        assert r.solution.settings.layout == first.settings.layout
        np.testing.assert_array_equal(r.solution.x, first.x)
        assert [row["jump_height_m"] for row in r.table] == [
            row["jump_height_m"] for row in runs[0].table
        ]


@pytest.mark.slow
def test_ctrl_c_stops_the_solve_and_its_workers_at_once(tmp_path):
    """Ctrl-C during the starts: exit 130 within seconds, one line, no worker left, no files."""
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "solve"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "jumpctl", "solve", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    parent = psutil.Process(proc.pid)
    workers = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(workers) < 2:  # the pool is up and solving
        workers = parent.children(recursive=True)
        time.sleep(0.2)
    assert workers, "no worker started"
    time.sleep(2.0)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    elapsed = time.monotonic() - t0
    assert proc.returncode == 130
    # measured 0.3-0.6 s; the bound is 2 s, asserted with room for a loaded machine
    assert elapsed < 5.0, elapsed
    lines = [x for x in err.decode().splitlines() if x.strip() and "\r" not in x]
    assert lines == ["jumpctl: interrupted; nothing was written"], lines
    assert not any(w.is_running() and w.status() != psutil.STATUS_ZOMBIE for w in workers)
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".solve")]
