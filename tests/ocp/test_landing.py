"""jumpctl.ocp.landing: the optimal landing (replayed) and the landing CLI."""

import json
import math
import re

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from jumpctl.ocp.landing import LandingOcp, LandingSettings, land_jump, landing_start

from jumpctl.cli.app import main
from jumpctl.control import TrajectoryTracker
from jumpctl.exceptions import ParameterError
from jumpctl.io.results import load_result
from jumpctl.model.actuators import default_actuators
from jumpctl.model.leg import Contact, LegModel
from jumpctl.sim.landing import LandingConfig, simulate_landing
from jumpctl.sim.robot import SimulationConfig, simulate


def test_drop_touches_down_at_the_ballistic_time(leg):
    """A rigid drop (joints held, at rest): touchdown at sqrt(2h/g), kinetic energy m g h."""
    acts = default_actuators()
    qj = np.radians([-10.0, 20.0, 15.0])
    h = 0.2
    q6 = np.array([0.0, h, math.radians(20.0), *qj])
    tracker = TrajectoryTracker(
        leg,
        acts.actuated_mask,
        [0.0, 5.0],
        [qj, qj],
        np.zeros((2, 3)),
        np.zeros((2, 3)),
        track_in_flight=True,
    )
    r = simulate_landing(
        leg, q6, np.zeros(6), tracker, LandingConfig(actuators=acts, max_time_s=0.3)
    )
    g = leg.gravity_mps2
    s = r.summary
    assert s["touched_down"]
    assert s["touchdown_time_s"] == pytest.approx(math.sqrt(2 * h / g), abs=1e-6)
    assert s["touchdown_energy_J"] == pytest.approx(leg.mass_kg * g * h, rel=1e-6)
    assert s["touchdown_com_velocity_mps"][1] == pytest.approx(-math.sqrt(2 * g * h), rel=1e-6)


def test_landing_start_rejects_a_jump_without_touchdown():
    arrays = {
        "phase": np.zeros(5),
        "t": np.arange(5.0),
        "q": np.zeros((5, 6)),
        "v": np.zeros((5, 6)),
    }
    with pytest.raises(ParameterError, match="touchdown"):
        landing_start(arrays)
    with pytest.raises(ParameterError, match="objective"):
        LandingSettings(objective="softest")
    with pytest.raises(ParameterError, match="impact_duration"):
        LandingSettings(impact_duration_s=0.0)
    with pytest.raises(ParameterError, match="cop_margin_m"):
        LandingSettings(cop_margin_m=-0.01)
    with pytest.raises(ParameterError, match="max_interval_s"):
        LandingSettings(max_interval_s=0.0)
    for bad in (-0.01, 0.5, float("nan")):
        with pytest.raises(ParameterError, match="friction_margin"):
            LandingSettings(friction_margin=bad)


def test_landing_derivatives_equal_casadis(leg, rng):
    """The landing NLP's assembled Jacobian and Hessian equal CasADi's AD of the whole NLP."""
    q6 = np.array([0.0, 0.1, 0.4, -0.3, 0.5, 0.5])
    ocp = LandingOcp(leg, q6, np.zeros(6), LandingSettings(nodes=(3, 3, 3)))
    x, f, g = ocp.nlp["x"], ocp.nlp["f"], ocp.nlp["g"]
    lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", g.numel())
    ref_j = ca.Function("j", [x], [ca.jacobian(g, x)])
    ref_h = ca.Function("h", [x, lf, lg], [ca.triu(ca.hessian(lf * f + ca.dot(lg, g), x)[0])])
    w = ocp.guess() + 0.01 * rng.normal(size=x.numel())
    a, b = rng.normal(), rng.normal(size=g.numel())
    J = np.array(ca.densify(ocp.derivatives["jac_g"](w, [])[1]))
    Jr = np.array(ca.densify(ref_j(w)))
    assert np.abs(J - Jr).max() <= 1e-9 * max(1.0, np.abs(Jr).max())
    H = np.array(ca.densify(ocp.derivatives["hess_lag"](w, [], a, b)))
    Hr = np.array(ca.densify(ref_h(w, a, b)))
    assert np.abs(H - Hr).max() <= 1e-9 * max(1.0, np.abs(Hr).max())


@pytest.fixture(scope="module")
def landed():
    acts = default_actuators()
    leg = LegModel(armature_kg_m2=acts.armature())
    jump = simulate(SimulationConfig(actuators=acts))
    summary, arrays, sol = land_jump(
        leg, jump.summary, jump.arrays, LandingSettings(actuators=acts)
    )
    return leg, jump, summary, arrays, sol


@pytest.mark.slow
def test_optimal_landing_comes_to_rest_and_replays(landed):
    leg, jump, summary, arrays, sol = landed
    assert sol.success, sol.status
    L = summary["landing"]
    weight = leg.mass_kg * leg.gravity_mps2
    # the plan: at rest at the end, in a posture the motors hold, never below body weight
    assert np.abs(sol.v6[-1][-1]).max() < 1e-6
    caps = np.array([a.stall_torque_Nm for a in sol.settings.actuators.joints.values()])
    m, d = leg.models[Contact.FLAT_FOOT], leg.datas[Contact.FLAT_FOOT]
    hold = pin.computeGeneralizedGravity(m, d, sol.q6[-1][-1, 3:])
    assert np.all(np.abs(hold) <= caps + 1e-6)
    assert sol.peak_force_N >= weight * (1 - 1e-6)
    assert np.all(np.abs(np.vstack(sol.tau)) <= caps * (1 + 1e-9))
    # the replay: physics decides the contacts and impacts; it comes to rest on the flat foot
    r = L["replay"]
    assert r["end"] == "rest" and r["came_to_rest"]
    assert r["touched_down"] and r["heel_strikes"] >= 1
    assert r["peak_grf_N"] >= weight
    assert L["replay_peak_grf_vs_plan"] < 0.5  # measured +0.29 (see the README)
    assert r["bounces"] == 0  # the friction cone: see the test below
    assert r["max_heel_pull_N"] == 0.0 and r["max_cop_outside_support_m"] < 1e-6
    # the result: the jump up to the hand-over, then the landing, times increasing
    assert np.all(np.diff(arrays["t"]) > 0)
    assert arrays["phase"][-1] == int(Contact.FLAT_FOOT)
    assert summary["jump_height_m"] == jump.summary["jump_height_m"]


@pytest.mark.slow
def test_optimal_landing_replay_keeps_the_friction_cone(landed):
    """The replay stays inside the cone, also on its first tick after the touchdown impact.

    With the feedforward read at the start of each 1 ms hold the first tick had |Fx|/Fz = 0.868
    (μ 0.8; the held torque lagged the plan's linear torque by half a period); read half a
    period ahead (the hold's mean torque) it is 0.746, then 0.606, 0.510.
    """
    _, _, summary, _, _ = landed
    assert not summary["landing"]["replay"]["friction_cone_violated"]


@pytest.mark.slow
def test_cli_land_writes_a_viewable_result(tmp_path, capsys):
    src = tmp_path / "jump"
    assert main(["simulate", "--out", str(src)]) == 0
    out = tmp_path / "land"
    assert main(["land", "--from", str(src), "--out", str(out)]) == 0
    summary, arrays = load_result(out)
    assert summary["landing"]["replay"]["end"] == "rest"
    # measured: the one warning is the ankle 0.106 deg past its limit in the air before the
    # touchdown (the tracking error at the limit; tolerance 0.1 deg)
    err = capsys.readouterr().err
    for line in err.splitlines():
        m = re.fullmatch(
            r"jumpctl: warning: the landing's replay passed a joint limit by (\S+) deg", line
        )
        assert m is not None and float(m.group(1)) < 0.2, line
    assert (out / "landing_solution.npz").is_file()
    with np.load(out / "landing_solution.npz", allow_pickle=False) as z:
        assert z["q"].shape[1] == 6
    assert json.loads((out / "summary.json").read_text())["landing"]["solver"]["optimal"]


def test_landing_replay_problems_name_each_failure():
    """The CLI's warning line: measured on a human no-link landing whose replay fell."""
    from jumpctl.ocp.checks import landing_replay_problems

    good = {
        "came_to_rest": True,
        "end": "rest",
        "bounces": 0,
        "friction_cone_violated": False,
        "max_friction_ratio": 0.385,
        "friction_coefficient": 0.8,
        "min_joint_limit_margin_deg": 2.0,
    }
    assert landing_replay_problems(good) == []
    assert landing_replay_problems({**good, "min_joint_limit_margin_deg": -0.001}) == []
    fell = {
        **good,
        "came_to_rest": False,
        "end": "max_time",
        "bounces": 146,
        "friction_cone_violated": True,
        "max_friction_ratio": 72.07,
        "min_joint_limit_margin_deg": -5.14,
    }
    text = "; ".join(landing_replay_problems(fell))
    assert "did not come to rest (it ends at max_time)" in text
    assert "146 times" in text and "72.07 > mu 0.8" in text and "5.14 deg" in text


def test_cli_land_bad_inputs(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["land", "--from", str(tmp_path / "missing"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "not found" in err and "missing" in err
    assert main(["land", "--lead-time", "-1", "--out", str(out)]) == 2
    assert "--lead-time" in capsys.readouterr().err
    assert main(["land", "--impact-duration", "0", "--out", str(out)]) == 2
    assert not out.exists()


@pytest.mark.slow
def test_cli_land_solver_failure_saves_the_iterate(tmp_path, capsys):
    """IPOPT stopped early: exit 1, a plain message, the last iterate saved as not optimal."""
    src = tmp_path / "jump"
    assert main(["simulate", "--out", str(src)]) == 0
    out = tmp_path / "land"
    assert main(["land", "--from", str(src), "--max-iter", "3", "--out", str(out)]) == 1
    assert "did not find an optimal landing" in capsys.readouterr().err
    summary, _ = load_result(out)
    assert summary["landing"]["solver"]["optimal"] is False
    assert summary["landing"]["solver"]["status"] == "Maximum_Iterations_Exceeded"


@pytest.mark.slow
def test_each_objective_wins_on_its_own_measure(leg):
    """Peak-force and effort optima: each is at least as good as the other on its objective."""
    acts = default_actuators()
    jump = simulate(SimulationConfig(actuators=acts))
    _, q6, v6 = landing_start(jump.arrays)
    sols = {}
    for obj in ("peak_force", "effort"):
        sol = LandingOcp(leg, q6, v6, LandingSettings(actuators=acts, objective=obj)).solve()
        assert sol.success, (obj, sol.status)
        sols[obj] = sol
    tau_c = LandingSettings().impact_duration_s
    span = -float(leg.heel_in_foot[0])
    e = sols["effort"]
    rated_effort = max(
        e.peak_force_N, e.touchdown_impulse_Ns[1] / tau_c, e.heel_impulse_Nms / (span * tau_c)
    )
    p = sols["peak_force"]
    assert p.rated_peak_N == pytest.approx(
        max(p.peak_force_N, p.touchdown_impulse_Ns[1] / tau_c, p.heel_impulse_Nms / (span * tau_c)),
        rel=1e-4,
    )
    assert p.rated_peak_N <= rated_effort
    assert e.effort_N2m2s <= p.effort_N2m2s


@pytest.mark.slow
def test_cli_lands_a_human_optimum_with_its_own_torque_generators(tmp_path, capsys):
    """--from a `solve --model human` result: its URDF and recorded torque generators."""
    from jumpctl.model.human import HumanSubject, human_actuators, torque_generators_from_summary

    src = tmp_path / "human"
    # the converged no-link optimum (about 20 s): from the unrefined 12-interval optimum that
    # the MUMPS settings of LINEAR_SOLVER_OPTIONS find (0.2309 m), IPOPT proves the landing
    # infeasible with every MUMPS setting (it landed the 0.2301 m one found before); from the
    # converged one it lands in 43 iterations
    argv = ["solve", "--model", "human", "--layouts", "no_link"]
    assert main([*argv, "--out", str(src)]) == 0
    summary, _ = load_result(src)
    rebuilt = torque_generators_from_summary(summary)
    ref = human_actuators(HumanSubject())
    for w in (0.0, 3.0, -5.0):
        lo, hi = rebuilt.torque_limits(np.full(3, w))
        lo_r, hi_r = ref.torque_limits(np.full(3, w))
        assert np.allclose(lo, lo_r) and np.allclose(hi, hi_r)
    out = tmp_path / "land"
    assert main(["land", "--from", str(src), "--torque-limit", "5", "--out", str(out)]) == 2
    assert "torque generators" in capsys.readouterr().err and not out.exists()
    assert main(["land", "--from", str(src), "--out", str(out)]) == 0
    landed, arrays = load_result(out)
    assert landed["model"] == "human" and (out / "human.urdf").is_file()
    assert landed["landing"]["replay"]["end"] == "rest"
    caps = [a.stall_torque_Nm for a in ref.joints.values()]
    with np.load(out / "landing_solution.npz", allow_pickle=False) as z:
        assert np.all(np.abs(z["tau"]) <= np.array(caps) * (1 + 1e-9))


@pytest.mark.slow
def test_landing_from_the_default_optimum_succeeds(default_solve_dir, tmp_path):
    """``jumpctl land --from`` the default ``solve``: an optimal landing, replayed to rest.

    This is the reason the take-off angular-momentum bound (0.05 kg·m²/s) is kept: without it
    the optimum took off with −0.35 kg·m²/s and IPOPT found the landing infeasible, with the
    descent planned to a toe-first touchdown too (``--flight touchdown``).
    """
    from jumpctl.cli.app import main
    from jumpctl.io.results import load_result

    out = tmp_path / "land"
    assert main(["land", "--from", str(default_solve_dir), "--out", str(out)]) == 0
    summary, arrays = load_result(out)
    L = summary["landing"]
    assert L["solver"]["optimal"]
    assert L["replay"]["rest_time_s"] is not None
    assert not L["replay"]["friction_cone_violated"]
    assert arrays["phase"][-1] == int(Contact.FLAT_FOOT)
