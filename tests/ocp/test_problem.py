import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from jumpctl.ocp.problem import JumpOcp, JumpOcpSettings
from jumpctl.ocp.replay import dynamics_gaps, replay
from jumpctl.ocp.solve import SerialExecutor, initial_guess_times, solve_jump
from jumpctl.ocp.symbolic import SymbolicModel
from jumpctl.ocp.transcription import rk4_step, shooting_function

from jumpctl.cli.main import main
from jumpctl.exceptions import ParameterError
from jumpctl.model.actuators import default_actuators
from jumpctl.model.leg import Contact


@pytest.mark.parametrize("contact", [Contact.FLAT_FOOT, Contact.TOE_PIVOT, Contact.FLIGHT])
def test_symbolic_dynamics_match_pinocchio(leg, contact, rng):
    m = leg.models[contact]
    d = m.createData()
    s = SymbolicModel(m)
    for _ in range(20):
        q, v = rng.uniform(-1, 1, m.nq), rng.uniform(-2, 2, m.nv)
        a, tau = rng.normal(size=m.nv), rng.normal(size=m.nv)
        assert np.allclose(np.array(s.rnea(q, v, a)).ravel(), pin.rnea(m, d, q, v, a), atol=1e-10)
        assert np.allclose(np.array(s.mass_matrix(q)), pin.crba(m, d, q), atol=1e-10)
        assert np.allclose(
            np.array(s.bias(q, v)).ravel(), pin.nonLinearEffects(m, d, q, v), atol=1e-10
        )
        ref = pin.aba(m, d, q, v, tau)
        fd = np.array(s.forward_dynamics(q, v, tau)).ravel()
        assert np.abs(fd - ref).max() <= 1e-10 * max(1.0, np.abs(ref).max())
        pin.framesForwardKinematics(m, d, q)
        for f in ("toe", "heel", "insertion_B", "insertion_C"):
            p = np.array(s.frame_position(f)(q)).ravel()
            assert np.allclose(p, d.oMf[m.getFrameId(f)].translation, atol=1e-12)
        if contact != Contact.FLAT_FOOT:  # the fixed base leaves the foot out of Pinocchio's COM
            assert np.allclose(np.array(s.com(q)).ravel(), pin.centerOfMass(m, d, q), atol=1e-12)


def test_rk4_is_exact_for_ballistic_flight():
    g = 9.81
    f = ca.Function("f", [x := ca.SX.sym("x", 2)], [ca.vertcat(x[1], -g)])
    xT = np.array(rk4_step(lambda xx: f(xx), ca.DM([0.3, 2.0]), 0.5, 3)).ravel()
    assert xT == pytest.approx([0.3 + 2.0 * 0.5 - 0.5 * g * 0.25, 2.0 - g * 0.5], abs=1e-12)


def test_point_mass_thrown_to_maximal_apex():
    """1-D mass m pushed by 0 <= F <= F_max over a stroke d: apex = d F_max / (m g).

    The stroke bound holds at the nodes; with v >= 0 the mass cannot leave the stroke between
    nodes and come back, so the transcription's optimum must be the closed form.
    """
    m, g, Fmax, d, N = 2.0, 9.81, 60.0, 0.3, 20
    step = shooting_function("pm", lambda x, u, p: ca.vertcat(x[1], u[0] / m - g), 2, 1)
    X = ca.MX.sym("X", 2, N + 1)
    U = ca.MX.sym("U", 1, N)
    T = ca.MX.sym("T")
    Xn = step.map(N)(X[:, :N], U, ca.repmat(T / N, 1, N), ca.MX.zeros(0, N))
    g_ = ca.vertcat(ca.vec(Xn - X[:, 1:]), X[:, 0])
    w = ca.vertcat(T, ca.vec(X), ca.vec(U))
    apex = X[0, N] + X[1, N] ** 2 / (2 * g)
    solver = ca.nlpsol(
        "pm",
        "ipopt",
        {"x": w, "f": -apex, "g": g_},
        {"ipopt": {"print_level": 0, "sb": "yes"}, "print_time": False},
    )
    lbx = np.concatenate([[0.01], np.tile([0.0, 0.0], N + 1), np.zeros(N)])
    ubx = np.concatenate([[2.0], np.tile([d, 10.0], N + 1), np.full(N, Fmax)])
    x0 = np.concatenate([[0.3], np.tile([0.1, 1.0], N + 1), np.full(N, 40.0)])
    r = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=0, ubg=0)
    assert solver.stats()["success"]
    assert float(-r["f"]) == pytest.approx(d * Fmax / (m * g), rel=1e-6)


@pytest.fixture(scope="module")
def small_solution(leg):
    from jumpctl.sim.robot import SimulationConfig, simulate

    sim = simulate(SimulationConfig(link=None), leg)
    s = sim.summary
    # the default resolution: the replay's 1 kHz controller uses the torque-speed line more
    # fully than the plan's 10 ms torque steps, so coarser plans replay higher (10 nodes: +3.1 %)
    ocp = JumpOcp(leg, JumpOcpSettings(layout="no_link", nodes=15))
    times = initial_guess_times("no_link", s["heel_off_time_s"], s["takeoff_time_s"], 1.0)
    a = sim.arrays
    sol = ocp.solve(ocp.guess_from_trajectory(a["t"], a["q"], a["v"], a["tau"], times))
    return ocp, sol, sim


def test_optimum_beats_the_controller_and_replays(leg, small_solution):
    ocp, sol, sim = small_solution
    assert sol.success, sol.status
    height = sol.apex_m - leg.standing_com_height_m
    assert height >= sim.summary["jump_height_m"] - 1e-6  # started from it, never worse
    assert dynamics_gaps(leg, sol) < 2e-2
    r = replay(leg, sol)
    assert r.summary["jump_height_m"] == pytest.approx(height, rel=0.03)
    # actuator model respected by the optimum (torque-speed line at the interval ends)
    acts = sol.settings.actuators
    for i, tau in enumerate(sol.tau):
        for v in (sol.v6[i, 3:], sol.v6[i + 1, 3:]):
            lo, hi = acts.torque_limits(v)
            assert np.all(tau <= hi + 1e-6) and np.all(tau >= lo - 1e-6)


def test_same_inputs_same_result(leg, small_solution):
    ocp, sol, sim = small_solution
    s, a = sim.summary, sim.arrays
    times = initial_guess_times("no_link", s["heel_off_time_s"], s["takeoff_time_s"], 1.0)
    again = ocp.solve(ocp.guess_from_trajectory(a["t"], a["q"], a["v"], a["tau"], times))
    assert again.apex_m == sol.apex_m and again.iterations == sol.iterations


def test_optional_link_never_below_no_link():
    base = JumpOcpSettings(nodes=8)
    best, table = solve_jump(
        base, ("no_link", "toe"), time_scales=(1.0,), executor=SerialExecutor()
    )
    no_link = max(r["jump_height_m"] for r in table if r["layout"] == "no_link" and r["success"])
    from jumpctl.model.leg import LegModel

    standing = LegModel().standing_com_height_m
    assert best.apex_m - standing >= no_link - 1e-9


def test_bad_requests():
    with pytest.raises(ParameterError, match="stiffness_bounds"):
        JumpOcpSettings(stiffness_bounds_N_per_m=(5000.0, 1000.0))
    weak = JumpOcpSettings(actuators=default_actuators(torque_limit_Nm=2.0))
    with pytest.raises(ParameterError, match="cannot hold the squat"):
        solve_jump(weak, ("no_link",), executor=SerialExecutor())


def test_cli_solve_bad_inputs(tmp_path):
    out = tmp_path / "o"
    assert main(["solve", "--model", "human", "--height-m", "3.0", "--out", str(out)]) == 2
    assert main(["solve", "--model", "human", "--supply-voltage", "24", "--out", str(out)]) == 2
    assert main(["solve", "--model", "human", "--torque-limit", "5", "--out", str(out)]) == 2
    assert (
        main(["solve", "--stiffness-min", "5000", "--stiffness-max", "100", "--out", str(out)]) == 2
    )
    assert main(["solve", "--torque-limit", "2", "--out", str(out)]) == 2
    assert main(["solve", "--max-iter", "0", "--out", str(out)]) == 2
    assert main(["solve", "--workers", "0", "--out", str(out)]) == 2
    assert main(["solve", "--layouts", "flat,foo", "--out", str(out)]) == 2
    assert not out.exists()


def test_solver_failure_is_reported_and_saved(tmp_path, capsys):
    import json

    from jumpctl.ocp.solve import OcpError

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


def test_human_optimum_is_replayed_within_3_percent():
    """--model human: the subject's URDF, Anderson et al. (2007) torque generators."""
    from jumpctl.ocp.replay import replay

    from jumpctl.model.human import HumanSubject, human_actuators
    from jumpctl.model.leg import LegModel
    from jumpctl.sim.human import human_leg

    subj = HumanSubject()
    urdf = str(human_leg(subj).urdf_path)
    base = JumpOcpSettings(
        layout="no_link", nodes=8, actuators=human_actuators(subj), urdf_path=urdf
    )
    sol, table = solve_jump(base, ("no_link",), time_scales=(1.0,), executor=SerialExecutor())
    assert sol.success and table[0]["valid"]
    leg = LegModel(urdf)
    h_opt = sol.apex_m - leg.standing_com_height_m
    h_rep = replay(leg, sol).summary["jump_height_m"]
    assert h_opt > 0.05
    assert abs(h_rep - h_opt) / h_opt < 0.03
    # the joint torques respect the subject's peak torques
    caps = [a.stall_torque_Nm for a in base.actuators.joints.values()]
    assert np.all(np.abs(sol.tau) <= np.array(caps) * (1 + 1e-6))


def test_free_squat_is_never_below_the_fixed_squat():
    """The squat posture as a decision variable: the fixed squat is one of its choices."""
    import math

    fixed = JumpOcpSettings(layout="no_link", nodes=6)
    free = JumpOcpSettings(
        layout="no_link", nodes=6, free_squat_knee_range_rad=(math.radians(40), math.radians(110))
    )
    h = []
    for base in (fixed, free):
        sol, table = solve_jump(base, ("no_link",), time_scales=(1.0,), executor=SerialExecutor())
        assert sol.success and table[0]["valid"]
        h.append(sol.apex_m)
        knee = sol.q6[0, 4]
        assert np.all(np.abs(sol.v6[0]) < 1e-8)  # at rest
    assert math.radians(40) - 1e-6 <= knee <= math.radians(110) + 1e-6
    assert h[1] >= h[0] - 1e-6


def test_takeoff_angular_momentum_matches_pinocchio(leg, rng):
    """The NLP's L_COM (from RNEA) equals Pinocchio's centroidal angular momentum."""
    ocp = JumpOcp(leg, JumpOcpSettings(layout="toe", nodes=3))
    air = leg.models[Contact.FLIGHT]
    d = air.createData()
    for c in (Contact.FLAT_FOOT, Contact.TOE_PIVOT):
        fn = ocp.lib.momentum(c)
        nb = leg.n_base(c)
        for _ in range(5):
            q = rng.uniform(-0.5, 0.5, 3 + nb)
            v = rng.normal(size=3 + nb)
            q6, v6 = leg.to_air(c, q, v, np.zeros(2))
            h = pin.computeCentroidalMomentum(air, d, q6, v6)
            L = float(fn(np.concatenate([q, v])))
            assert L == pytest.approx(h.angular[1], abs=1e-10)


def test_stiff_human_link_stays_taut_between_nodes():
    """A stiff link must not go slack between nodes (mid-interval taut check)."""
    from jumpctl.model.human import HumanSubject, human_actuators
    from jumpctl.model.leg import LegModel
    from jumpctl.sim.human import human_leg

    subj = HumanSubject()
    urdf = str(human_leg(subj).urdf_path)
    base = JumpOcpSettings(
        layout="toe",
        nodes=10,
        actuators=human_actuators(subj),
        urdf_path=urdf,
        stiffness_bounds_N_per_m=(5e4, 5e6),
        damping_N_s_per_m=300.0,
    )
    sol, table = solve_jump(
        base, ("toe",), time_scales=(1.0,), stiffness_guesses=(3e5,), executor=SerialExecutor()
    )
    assert sol.stiffness_N_per_m > 1e5  # a stiff link is engaged
    assert dynamics_gaps(LegModel(urdf), sol) < 0.05


# ------------------------------------------------------------------ collocation and derivatives
def test_hermite_simpson_is_exact_for_ballistic_flight():
    """A cubic in time (constant jerk, here constant acceleration) satisfies the defects."""
    from jumpctl.ocp.transcription import hermite_simpson

    g, dt, q0, v0 = 9.81, 0.37, 0.3, 2.0
    q1, v1 = q0 + v0 * dt - 0.5 * g * dt**2, v0 - g * dt
    d, qm, vm = hermite_simpson(q0, v0, q1, v1, -g, -g, -g, dt)
    assert np.abs(np.array(ca.DM(d))).max() < 1e-12
    assert float(qm) == pytest.approx(q0 + v0 * dt / 2 - 0.5 * g * (dt / 2) ** 2, abs=1e-12)
    assert float(vm) == pytest.approx(v0 - g * dt / 2, abs=1e-12)


def test_collocation_point_mass_thrown_to_maximal_apex():
    """The closed-form optimum of the point-mass throw, with Hermite-Simpson collocation."""
    from jumpctl.ocp.transcription import collocation_function

    m, g, Fmax, d, N = 2.0, 9.81, 60.0, 0.3, 20
    col = collocation_function("pm", lambda q, v, a, u, p: m * a - (u[0] - m * g), 1, 1)
    X = ca.MX.sym("X", 2, N + 1)
    A = ca.MX.sym("A", 3, N)
    U = ca.MX.sym("U", 1, N)
    T = ca.MX.sym("T")
    eq = col.map(N)(X[:, :N], X[:, 1:], A, U, ca.repmat(T / N, 1, N), ca.MX.zeros(0, N))
    w = ca.vertcat(T, ca.vec(X), ca.vec(A), ca.vec(U))
    apex = X[0, N] + X[1, N] ** 2 / (2 * g)
    solver = ca.nlpsol(
        "pm",
        "ipopt",
        {"x": w, "f": -apex, "g": ca.vertcat(ca.vec(eq), X[:, 0])},
        {"ipopt": {"print_level": 0, "sb": "yes"}, "print_time": False},
    )
    lbx = np.concatenate([[0.01], np.tile([0.0, 0.0], N + 1), np.full(3 * N, -1e3), np.zeros(N)])
    ubx = np.concatenate([[2.0], np.tile([d, 10.0], N + 1), np.full(3 * N, 1e3), np.full(N, Fmax)])
    x0 = np.concatenate([[0.3], np.tile([0.1, 1.0], N + 1), np.zeros(3 * N), np.full(N, 40.0)])
    r = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=0, ubg=0)
    assert solver.stats()["success"]
    assert float(-r["f"]) == pytest.approx(d * Fmax / (m * g), rel=1e-6)


@pytest.mark.parametrize("contact", [Contact.FLAT_FOOT, Contact.TOE_PIVOT])
def test_collocation_residuals_vanish_at_pinocchio_accelerations(leg, contact, rng):
    """RNEA residuals (with the link) are zero at the accelerations of jumpctl's Plant (ABA)."""
    from jumpctl.model.link import LinkParams
    from jumpctl.sim.plant import Plant

    ocp = JumpOcp(leg, JumpOcpSettings(layout="toe", nodes=3))
    col = ocp.transcription.interval_function(ocp.lib, contact, True)
    n, k, dt = leg.models[contact].nv, 8000.0, 0.01
    plant = Plant(leg, LinkParams(k, ocp.s.damping_N_s_per_m))
    for _ in range(5):
        x0 = np.concatenate([rng.uniform(-0.3, 0.6, n), rng.normal(size=n)])
        x1 = x0 + np.concatenate([rng.normal(scale=0.01, size=n), rng.normal(size=n)])
        u = rng.normal(scale=5.0, size=3)
        L0 = plant.link_state(contact, x0[:n], np.zeros(n)).length_m - 0.002  # taut
        plant.rest_length_m = L0
        a0 = plant.acceleration(contact, x0[:n], x0[n:], u)
        a1 = plant.acceleration(contact, x1[:n], x1[n:], u)
        qm = 0.5 * (x0[:n] + x1[:n]) + dt / 8 * (x0[n:] - x1[n:])
        vm = 0.5 * (x0[n:] + x1[n:]) + dt / 8 * (a0 - a1)
        am = plant.acceleration(contact, qm, vm, u)
        assert plant.link_state(contact, qm, vm).tension_N > 0  # the taut branch
        eq, _ = col(x0, x1, np.concatenate([a0, am, a1]), u, dt, k, L0)
        res = np.array(eq).ravel()[2 * n :]
        assert np.abs(res).max() < 1e-9


@pytest.mark.parametrize(
    "settings",
    [
        JumpOcpSettings(layout="flat", nodes=3, free_squat_knee_range_rad=(0.7, 1.9)),
        JumpOcpSettings(layout="toe", nodes=3, transcription="shooting"),
        JumpOcpSettings(layout="no_link", nodes=3),
    ],
    ids=["collocation-flat-free-squat", "shooting-toe", "collocation-no-link"],
)
def test_assembled_derivatives_equal_casadis(leg, rng, settings):
    """The per-function Jacobian and Lagrangian Hessian equal CasADi's AD of the whole NLP."""
    ocp = JumpOcp(leg, settings)
    x, f, g = ocp.nlp["x"], ocp.nlp["f"], ocp.nlp["g"]
    lam_f, lam_g = ca.MX.sym("lf"), ca.MX.sym("lg", g.numel())
    ref_j = ca.Function("j", [x], [ca.jacobian(g, x)])
    ref_h = ca.Function(
        "h", [x, lam_f, lam_g], [ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0])]
    )
    lo = np.where(np.isfinite(ocp.lbw), ocp.lbw, -1.0)
    hi = np.where(np.isfinite(ocp.ubw), ocp.ubw, 1.0)
    for _ in range(3):
        w = rng.uniform(lo, np.maximum(hi, lo))
        lf, lg = rng.normal(), rng.normal(size=g.numel())
        j_ref = np.array(ca.densify(ref_j(w)))
        j = np.array(ca.densify(ocp.derivatives["jac_g"](w, [])[1]))
        assert np.abs(j - j_ref).max() <= 1e-9 * max(1.0, np.abs(j_ref).max())
        h_ref = np.array(ca.densify(ref_h(w, lf, lg)))
        h = np.array(ca.densify(ocp.derivatives["hess_lag"](w, [], lf, lg)))
        assert np.abs(h - h_ref).max() <= 1e-9 * max(1.0, np.abs(h_ref).max())


def test_structured_nlp_rejects_a_nonaffine_input():
    from jumpctl.ocp.structured import StructuredNlp

    from jumpctl.exceptions import ModelError

    z = ca.SX.sym("z")
    fn = ca.Function("sq", [z], [z**2])
    w = ca.MX.sym("w", 2)
    rec = StructuredNlp()
    (y,) = rec.call(fn, 1, ca.sin(w[0]))
    with pytest.raises(ModelError, match="affine"):
        rec.finalize(w, y, w[1])


def test_transcriptions_reach_the_same_optimum(leg):
    """Collocation on inverse dynamics and RK4 shooting on forward dynamics: one optimum.

    At the default 15 intervals per phase both discretisation errors are small (at 8 the two
    differ by 0.5 %, the difference of their truncation errors).
    """
    from jumpctl.sim.robot import SimulationConfig, simulate

    sim = simulate(SimulationConfig(link=None), leg)
    s, a = sim.summary, sim.arrays
    times = initial_guess_times("flat", s["heel_off_time_s"], s["takeoff_time_s"], 1.0)
    apex = []
    for tr in ("collocation", "shooting"):
        ocp = JumpOcp(leg, JumpOcpSettings(layout="flat", nodes=15, transcription=tr))
        sol = ocp.solve(ocp.guess_from_trajectory(a["t"], a["q"], a["v"], a["tau"], times, 1e4))
        assert sol.success, (tr, sol.status)
        assert dynamics_gaps(leg, sol) < 2e-2
        apex.append(sol.apex_m - leg.standing_com_height_m)
    assert apex[0] == pytest.approx(apex[1], rel=1e-3)


@pytest.mark.skipif(
    __import__("shutil").which("cc") is None and __import__("shutil").which("gcc") is None,
    reason="needs a C compiler",
)
def test_compiled_problem_gives_the_interpreted_optimum(leg, tmp_path):
    """--compile: generated C (NLP and assembled derivatives) reaches the same optimum."""
    from jumpctl.sim.robot import SimulationConfig, simulate

    sim = simulate(SimulationConfig(link=None), leg)
    s, a = sim.summary, sim.arrays
    times = initial_guess_times("toe", s["heel_off_time_s"], s["takeoff_time_s"], 1.0)
    settings = JumpOcpSettings(layout="toe", nodes=4)
    sols = []
    for compiled in (False, True):
        ocp = JumpOcp(leg, settings, compiled=compiled, cache_dir=tmp_path)
        sols.append(ocp.solve(ocp.guess_from_trajectory(a["t"], a["q"], a["v"], a["tau"], times)))
    assert list(tmp_path.glob("jump_*.so"))  # the library is cached
    assert sols[1].success and sols[1].iterations == sols[0].iterations
    assert sols[1].apex_m == pytest.approx(sols[0].apex_m, rel=1e-9)
