"""jumpctl.ocp.transcription: known optima and exactness of the schemes."""

import casadi as ca
import numpy as np
import pytest
from jumpctl.ocp.jump import JumpOcp, JumpOcpSettings
from jumpctl.ocp.multistart import initial_guess_times
from jumpctl.ocp.replay import dynamics_gaps
from jumpctl.ocp.transcription import rk4_step, shooting_function

from jumpctl.model.leg import Contact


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
        u0, u1 = rng.normal(scale=5.0, size=3), rng.normal(scale=5.0, size=3)
        L0 = plant.link_state(contact, x0[:n], np.zeros(n)).length_m - 0.002  # taut
        plant.rest_length_m = L0
        a0 = plant.acceleration(contact, x0[:n], x0[n:], u0)
        a1 = plant.acceleration(contact, x1[:n], x1[n:], u1)
        qm = 0.5 * (x0[:n] + x1[:n]) + dt / 8 * (x0[n:] - x1[n:])
        vm = 0.5 * (x0[n:] + x1[n:]) + dt / 8 * (a0 - a1)
        am = plant.acceleration(contact, qm, vm, 0.5 * (u0 + u1))  # the torque is linear
        assert plant.link_state(contact, qm, vm).tension_N > 0  # the taut branch
        eq = col(x0, x1, np.concatenate([a0, am, a1]), np.concatenate([u0, u1]), dt, k, L0)
        res = np.array(eq).ravel()[2 * n :]
        assert np.abs(res).max() < 1e-9


@pytest.mark.slow
def test_transcriptions_reach_the_same_optimum(leg):
    """Collocation on inverse dynamics and RK4 shooting on forward dynamics: one optimum.

    The problem is multi-modal, so each transcription is started from the other's optimum:
    started from one shared guess the two end in different local optima (collocation
    0.43677 m, flat-foot phases 0.158 / 0.010 s, k 10.6 kN/m; shooting 0.44910 m, 0.097 /
    0.013 s, k on its 60 kN/m bound; measured with the heel-off row and the 4e-4 m phase
    penalty). From shooting's optimum collocation finds the same one, 0.44900 m (−0.02 %, the
    difference of their truncation errors at 15 intervals per phase), and shooting from that
    returns to its own (0.44910 m). The push-off only (``flight="none"``); the flight is
    checked against Pinocchio in ``tests/ocp/test_jump.py``.
    """
    from jumpctl.ocp.multistart import _seed

    from jumpctl.sim.robot import SimulationConfig, simulate

    sim = simulate(SimulationConfig(link=None), leg)
    s, a = sim.summary, sim.arrays
    times = initial_guess_times("flat", s["heel_off_time_s"], s["takeoff_time_s"], 1.0)
    ocps = {
        tr: JumpOcp(leg, JumpOcpSettings(layout="flat", nodes=15, transcription=tr, flight="none"))
        for tr in ("collocation", "shooting")
    }
    shoot = ocps["shooting"]
    first = shoot.solve(shoot.guess_from_trajectory(a["t"], a["q"], a["v"], a["tau"], times, 1e4))
    col = ocps["collocation"].solve(_seed(ocps["collocation"], first))
    back = shoot.solve(_seed(shoot, col))
    for sol in (first, col, back):
        assert sol.success, sol.status
        assert dynamics_gaps(leg, sol) < 2e-2
    h = [x.apex_m - leg.standing_com_height_m for x in (first, col, back)]
    assert h[1] == pytest.approx(h[0], rel=1e-3)
    assert h[2] == pytest.approx(h[0], rel=1e-5)
    np.testing.assert_allclose(col.durations_s, first.durations_s, atol=3e-3)
    assert col.stiffness_N_per_m == pytest.approx(first.stiffness_N_per_m, rel=0.01)
