"""jumpctl.ocp.mesh: refinement of a solved jump until its apex stops moving."""

import pytest
from jumpctl.ocp.checks import plan_checks
from jumpctl.ocp.mesh import APEX_RTOL, MESH_TOL, refine_jump

from jumpctl.cli.app import main


def test_bad_mesh_flags_exit_2_naming_the_flag(tmp_path, capsys):
    out = tmp_path / "o"
    for flag, value in (("--mesh-tol", "0"), ("--mesh-tol", "nan"), ("--max-refinements", "-1")):
        assert main(["solve", flag, value, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "error:" in err and flag in err and "Traceback" not in err
        assert not out.exists()


@pytest.mark.slow
def test_one_more_refinement_round_moves_the_apex_less_than_a_tenth_of_a_percent(
    leg, small_solution_for_mesh
):
    """Refine to convergence, then refine once more: the apex moves by < 0.1 %.

    With the torque held over each interval the extra round moved it by +0.17 % (first-order
    convergence). With the linear torque and rounds that split as few as 3 intervals the
    refinement "converged" at 72 intervals and one more round moved it +0.22 %. With the
    flight planned and every round splitting at least a quarter of the intervals: 65 -> 91 ->
    115 -> 146 intervals, apex 1.01083 -> 1.01438 -> 1.01674 -> 1.01773 m (last round
    +0.097 %), and the extra round stays within 0.1 %.
    """
    sol, record = refine_jump(leg, small_solution_for_mesh, mesh_tol=MESH_TOL, max_refinements=6)
    assert record["converged"], record["rounds"]
    # converged: the dense plan passes the summary's path checks (joints within 0.1 deg of
    # their limits, mu + 1 %, COP within 1 mm), the tolerances of check_tolerances
    assert not plan_checks(leg, sol)["violated"]
    again, rec2 = refine_jump(leg, sol, mesh_tol=MESH_TOL, max_refinements=1)
    last = rec2["rounds"][-1]
    assert len(rec2["rounds"]) == 2 and not last.get("failed") and last.get("kept", True)
    assert last["intervals"] > rec2["rounds"][0]["intervals"]
    assert abs(last["apex_m"] - sol.apex_m) / sol.apex_m < APEX_RTOL
    assert again.apex_m == last["apex_m"]


@pytest.fixture(scope="module")
def small_solution_for_mesh(leg):
    from jumpctl.ocp.jump import JumpOcp, JumpOcpSettings
    from jumpctl.ocp.multistart import initial_guess_times

    from jumpctl.sim.robot import SimulationConfig, simulate

    sim = simulate(SimulationConfig(link=None), leg)
    s, a = sim.summary, sim.arrays
    ocp = JumpOcp(leg, JumpOcpSettings(layout="no_link", nodes=15))
    times = initial_guess_times("no_link", s["heel_off_time_s"], s["takeoff_time_s"], 1.0)
    sol = ocp.solve(ocp.guess_from_trajectory(a["t"], a["q"], a["v"], a["tau"], times))
    assert sol.success
    return sol
