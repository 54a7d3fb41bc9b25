"""jumpctl.ocp.multistart: solve_jump over layouts and guesses."""

import numpy as np
import pytest
from jumpctl.ocp.jump import JumpOcpSettings
from jumpctl.ocp.multistart import SerialExecutor, solve_jump
from jumpctl.ocp.replay import dynamics_gaps

from jumpctl.cli.app import main
from jumpctl.exceptions import ParameterError
from jumpctl.model.actuators import default_actuators


def test_bad_requests():
    with pytest.raises(ParameterError, match="stiffness_bounds"):
        JumpOcpSettings(stiffness_bounds_N_per_m=(5000.0, 1000.0))
    weak = JumpOcpSettings(actuators=default_actuators(torque_limit_Nm=2.0))
    with pytest.raises(ParameterError, match="cannot hold the squat"):
        solve_jump(weak, ("no_link",), executor=SerialExecutor())


@pytest.mark.slow
def test_solver_failure_is_reported_and_saved(tmp_path, capsys):
    import json

    from jumpctl.ocp.multistart import OcpError

    with pytest.raises(OcpError) as err:
        solve_jump(
            JumpOcpSettings(nodes=4, max_iter=2),
            ("no_link",),
            time_scales=(1.0,),
            executor=SerialExecutor(),
        )
    assert err.value.status == "Maximum_Iterations_Exceeded"
    out = tmp_path / "fail"
    code = main(
        [
            "solve",
            "--no-link",
            "--nodes",
            "4",
            "--max-iter",
            "2",
            "--workers",
            "1",
            "--out",
            str(out),
        ]
    )
    assert code == 1
    assert "not optimal" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["solver"]["optimal"] is False
    assert summary["solver"]["status"] == "Maximum_Iterations_Exceeded"


@pytest.mark.slow
def test_human_optimum_is_replayed_within_3_percent():
    """--model human: the subject's URDF, Anderson et al. (2007) torque generators."""
    from jumpctl.ocp.replay import replay

    from jumpctl.model.human import HumanSubject, human_actuators
    from jumpctl.model.leg import LegModel
    from jumpctl.sim.human import human_leg

    subj = HumanSubject()
    urdf = str(human_leg(subj).urdf_path)
    # 12 intervals per phase: at 8 the optimiser stretches the last phase to its 0.4 s bound
    # with 50 ms intervals and exploits their collocation error (measured dynamics gap 8.6; the
    # multistart rejects it, > 0.1); at 12 the gap is 0.07, plan 0.2301 m, replay 0.2297 m
    base = JumpOcpSettings(
        layout="no_link", nodes=12, actuators=human_actuators(subj), urdf_path=urdf
    )
    sol, table = solve_jump(base, ("no_link",), time_scales=(1.0,), executor=SerialExecutor())
    assert sol.success and table[0]["valid"]
    leg = LegModel(urdf)
    h_opt = sol.apex_m - leg.standing_com_height_m
    h_rep = replay(leg, sol).summary["jump_height_m"]
    # the robot's controller cannot jump the human, so the start is a static squat; solved
    # directly from it IPOPT ends on tiptoe (0.0798 m here; 0.1452 m before the flight was
    # planned), through the optimum without the flight at 0.2301 m
    static = table[0]["static_start"]
    assert set(static) == {"direct", "without_flight", "then_flight"}
    # measured 0.0798 m with IPOPT's default MUMPS settings, 0.1057 m with
    # LINEAR_SOLVER_OPTIONS: less than half of the jump through the take-off-only optimum
    assert static["direct"]["jump_height_m"] < 0.5 * static["then_flight"]["jump_height_m"]
    assert h_opt > 0.2
    assert h_opt == pytest.approx(
        max(v["jump_height_m"] for k, v in static.items() if k != "without_flight")
    )
    assert abs(h_rep - h_opt) / h_opt < 0.03
    # the joint torques respect the subject's peak torques
    caps = [a.stall_torque_Nm for a in base.actuators.joints.values()]
    assert np.all(np.abs(sol.tau) <= np.array(caps) * (1 + 1e-6))


@pytest.mark.slow
def test_stiff_human_link_stays_taut_between_nodes():
    """A stiff link must not go slack between nodes (mid-interval taut check).

    The stiffness is fixed at 300 kN/m: left free, the optimum with the planned flight chose
    52.5 kN/m, which no longer tests a stiff link. 20 intervals per phase: with the 4e-4 m
    torque-change weight the 10-interval optimum used its collocation error (dynamics gap
    0.68, apex 1.0901 m; 15 intervals: 0.070, 1.0847 m; 20: 0.0016, 1.0790 m).
    """
    from jumpctl.model.human import HumanSubject, human_actuators
    from jumpctl.model.leg import LegModel
    from jumpctl.sim.human import human_leg

    subj = HumanSubject()
    urdf = str(human_leg(subj).urdf_path)
    base = JumpOcpSettings(
        layout="toe",
        nodes=20,
        actuators=human_actuators(subj),
        urdf_path=urdf,
        stiffness_N_per_m=3e5,
        damping_N_s_per_m=300.0,
    )
    sol, table = solve_jump(base, ("toe",), time_scales=(1.0,), executor=SerialExecutor())
    assert sol.stiffness_N_per_m == 3e5  # a stiff link is engaged
    assert dynamics_gaps(LegModel(urdf), sol) < 0.05


def _blas_threads(env: dict) -> int:
    """CasADi's OpenBLAS thread count after building and solving a tiny IPOPT problem."""
    import os
    import subprocess
    import sys

    code = (
        "import casadi as ca, ctypes, pathlib\n"
        "from jumpctl.ocp.phases import ipopt_options\n"
        "x = ca.SX.sym('x')\n"
        "s = ca.nlpsol('s', 'ipopt', {'x': x, 'f': (x - 1) ** 2},"
        " {'print_time': False, 'ipopt': ipopt_options(10)})\n"
        "s(x0=0)\n"
        "maps = pathlib.Path('/proc/self/maps').read_text().split()\n"
        "libs = sorted({p for p in maps if 'libcasadi-tp-openblas' in p})\n"
        "assert len(libs) == 1, libs\n"
        "print(ctypes.CDLL(libs[0]).openblas_get_num_threads())\n"
    )
    full = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    out = subprocess.run(
        [sys.executable, "-c", code], env={**full, **env}, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    return int(out.stdout.split()[-1])


def test_ipopt_linear_algebra_runs_on_one_thread_unless_the_user_says_otherwise():
    """One BLAS thread (the same iterates on every machine), unless OPENBLAS_NUM_THREADS."""
    assert _blas_threads({}) == 1
    assert _blas_threads({"OPENBLAS_NUM_THREADS": "2"}) == 2


@pytest.mark.slow
def test_the_multistart_flags_choose_the_starts(tmp_path):
    """--time-scales and --stiffness-guesses: one start per (scale, guess), in the table."""
    import json

    out = tmp_path / "s"
    argv = ["solve", "--layouts", "no_link,flat", "--nodes", "4", "--max-refinements", "0"]
    argv += ["--time-scales", "0.9,1.1", "--stiffness-guesses", "5000", "--workers", "1"]
    assert main([*argv, "--out", str(out)]) == 0
    table = json.loads((out / "summary.json").read_text())["multistart"]
    starts = [(r["layout"], r["time_scale"], r["stiffness_guess_N_per_m"]) for r in table]
    assert starts == [
        ("no_link", 0.9, None),
        ("no_link", 1.1, None),
        ("flat", 0.9, 5000.0),
        ("flat", 1.1, 5000.0),
    ]


@pytest.mark.slow
def test_free_stiffness_starts_are_continued_from_the_guessed_stiffness():
    """A free-stiffness start is solved at its guessed stiffness first, then released.

    The released optimum is never below the fixed one (that is a feasible point of the free
    problem); the table keeps both. Started with the stiffness free, the default robot's
    ``toe`` starts reached 0.25–0.41 m, through the fixed-stiffness optima 0.537–0.539 m.
    """
    base = JumpOcpSettings(nodes=12)
    sol, table = solve_jump(
        base, ("toe",), time_scales=(1.0,), stiffness_guesses=(3000.0,),
        executor=SerialExecutor(),
    )  # fmt: skip
    # the controller's start, beside the chapter's own link jump (a start of its own)
    (row,) = [r for r in table if r["guess"] == "controller"]
    assert [r["guess"] for r in table] == ["controller", "chapter_link"]
    first = row["at_stiffness_guess"]
    assert first is not None and first["success"], first
    assert row["success"] and row["jump_height_m"] >= first["jump_height_m"] - 1e-6
    lo, hi = base.stiffness_bounds_N_per_m
    assert lo <= sol.stiffness_N_per_m <= hi
    # a start without a free stiffness has no such first solve
    _, fixed = solve_jump(
        JumpOcpSettings(nodes=12, stiffness_N_per_m=3000.0), ("toe",),
        time_scales=(1.0,), executor=SerialExecutor(),
    )  # fmt: skip
    assert fixed[0]["at_stiffness_guess"] is None
    assert fixed[0]["jump_height_m"] == pytest.approx(first["jump_height_m"], abs=1e-9)
