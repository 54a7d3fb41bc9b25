"""jumpctl.ocp.jump: the optimal jump, checked against independent Pinocchio computations."""

import math

import numpy as np
import pinocchio as pin
import pytest
from jumpctl.ocp.jump import JumpOcp, JumpOcpSettings
from jumpctl.ocp.multistart import initial_guess_times
from jumpctl.ocp.replay import dynamics_gaps, replay

from jumpctl.model.leg import Contact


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
    # an unrefined 15-node plan: its toe phase has 19 ms intervals with the torque ramping by
    # up to a stall torque, measured 0.063 rad/s (0.3 % of the joints' 20 rad/s; the held torque
    # of the old transcription found a shorter toe phase, 12 ms intervals, 0.0023); resolving
    # the dynamics is mesh refinement's job (tests/ocp/test_mesh.py)
    assert dynamics_gaps(leg, sol) < 0.1
    r = replay(leg, sol)
    assert r.summary["jump_height_m"] == pytest.approx(height, rel=0.03)
    # actuator model respected by the optimum (torque-speed line at the interval ends)
    acts = sol.settings.actuators
    for tau, v in zip(sol.tau, sol.v6[:, 3:], strict=True):  # node torques at node speeds
        lo, hi = acts.torque_limits(v)
        assert np.all(tau <= hi + 1e-6) and np.all(tau >= lo - 1e-6)


def test_same_inputs_same_result(leg, small_solution):
    ocp, sol, sim = small_solution
    s, a = sim.summary, sim.arrays
    times = initial_guess_times("no_link", s["heel_off_time_s"], s["takeoff_time_s"], 1.0)
    again = ocp.solve(ocp.guess_from_trajectory(a["t"], a["q"], a["v"], a["tau"], times))
    assert again.apex_m == sol.apex_m and again.iterations == sol.iterations


@pytest.mark.slow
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


def _pinocchio_wrenches(leg, sol):
    """Re-integrate every interval with pin.aba (own RK4) and recompute the ground wrench.

    Returns (worst end-state gap, [(contact, interval, Fx, Fz, My)] at every interval start):
    the wrench is the air model's root rows of pin.rnea at the start acceleration that
    pin.aba gives under the interval's torque (with the link's generalised force when it is
    engaged, computed from Pinocchio's frame Jacobians).
    """
    air, d_air = leg.models[Contact.FLIGHT], leg.models[Contact.FLIGHT].createData()
    s = sol.settings
    L0 = None
    out, worst = [], 0.0
    for i, tau in enumerate(sol.tau[:-1]):
        c, link_on = s.phases[int(sol.phase_of_interval[i])]
        m, d = leg.models[c], leg.models[c].createData()
        nb = leg.n_base(c)
        q, v = sol.q6[i][3 - nb :].copy(), sol.v6[i][3 - nb :].copy()

        if link_on and L0 is None:
            pin.framesForwardKinematics(m, d, q)
            L0 = np.linalg.norm(
                d.oMf[m.getFrameId("insertion_C")].translation
                - d.oMf[m.getFrameId("insertion_B")].translation
            )

        def link_force(q, v, m=m, d=d, link_on=link_on, L0=L0):
            if not link_on:
                return np.zeros(m.nv)
            pin.computeJointJacobians(m, d, q)
            pin.framesForwardKinematics(m, d, q)
            fb, fc = m.getFrameId("insertion_B"), m.getFrameId("insertion_C")
            pb, pc = d.oMf[fb].translation, d.oMf[fc].translation
            Jb = pin.getFrameJacobian(m, d, fb, pin.LOCAL_WORLD_ALIGNED)[:3]
            Jc = pin.getFrameJacobian(m, d, fc, pin.LOCAL_WORLD_ALIGNED)[:3]
            e = (pc - pb) / np.linalg.norm(pc - pb)
            dL = e @ (Jc - Jb)
            T = sol.stiffness_N_per_m * (np.linalg.norm(pc - pb) - L0) + s.damping_N_s_per_m * (
                dL @ v
            )
            return -T * dL

        gen0 = np.concatenate([np.zeros(nb), tau])
        gen1 = np.concatenate([np.zeros(nb), sol.tau[i + 1]])  # the torque is linear in time

        def acc(q, v, s=0.0, g0=gen0, g1=gen1, m=m, d=d, lf=link_force):
            return pin.aba(m, d, q, v, g0 + s * (g1 - g0) + lf(q, v))

        a0 = acc(q, v)
        q6 = np.concatenate([np.zeros(3 - nb), q])
        v6 = np.concatenate([np.zeros(3 - nb), v])
        a6 = np.concatenate([np.zeros(3 - nb), a0])
        fx, fz, my = pin.rnea(air, d_air, q6, v6, a6)[:3]
        out.append((c, i, fx, fz, my))
        h = (sol.t[i + 1] - sol.t[i]) / 20
        for j in range(20):  # classical RK4 on pin.aba, the torque at each stage's time
            s0, sh, s1 = j / 20, (j + 0.5) / 20, (j + 1) / 20
            k1q, k1v = v, acc(q, v, s0)
            k2q, k2v = v + h / 2 * k1v, acc(q + h / 2 * k1q, v + h / 2 * k1v, sh)
            k3q, k3v = v + h / 2 * k2v, acc(q + h / 2 * k2q, v + h / 2 * k2v, sh)
            k4q, k4v = v + h * k3v, acc(q + h * k3q, v + h * k3v, s1)
            q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        gap = max(
            np.abs(q - sol.q6[i + 1][3 - nb :]).max(), np.abs(v - sol.v6[i + 1][3 - nb :]).max()
        )
        worst = max(worst, gap)
    return worst, out


def _check_contact_rows(leg, sol):
    """Normal force, friction cone and COP at the interval starts, by Pinocchio."""
    s = sol.settings
    mu, weight = s.friction_coefficient, leg.mass_kg * leg.gravity_mps2
    span = -float(leg.heel_in_foot[0])
    gap, wrenches = _pinocchio_wrenches(leg, sol)
    tol = 1e-5 * weight
    for c, _i, fx, fz, my in wrenches:
        assert fz >= -tol
        assert abs(fx) <= mu * fz + tol
        if c == Contact.FLAT_FOOT:
            assert s.cop_margin_m * fz - tol <= my <= (span - s.cop_margin_m) * fz + tol
    return gap


def test_optimum_contact_rows_hold_by_pinocchio_reintegration(leg, small_solution):
    """Independent of the NLP's SX: the contact rows the problem claims at every interval start.

    Unlike the collocation-versus-shooting agreement (both share the start-of-interval rows),
    this recomputes the wrench with pin.aba + pin.rnea from the plan's states and torques.
    """
    _, sol, _ = small_solution
    gap = _check_contact_rows(leg, sol)
    assert gap < 0.1  # a solution of Pinocchio's dynamics on this coarse mesh (see above)


@pytest.mark.slow
def test_toe_layout_with_a_fixed_link_satisfies_its_constraints(leg):
    """`toe` with k fixed: stiffness, activation, taut link and contacts, checked by Pinocchio.

    (Replaces "optional link never below no link", true by construction.)
    """
    from jumpctl.sim.robot import SimulationConfig, simulate

    sim = simulate(SimulationConfig(link=None), leg)
    s, a = sim.summary, sim.arrays
    times = initial_guess_times("toe", s["heel_off_time_s"], s["takeoff_time_s"], 1.0)
    settings = JumpOcpSettings(layout="toe", nodes=8, stiffness_N_per_m=8000.0)
    ocp = JumpOcp(leg, settings)
    sol = ocp.solve(ocp.guess_from_trajectory(a["t"], a["q"], a["v"], a["tau"], times))
    assert sol.success, sol.status
    assert sol.stiffness_N_per_m == 8000.0
    assert sol.activation_time_s == pytest.approx(sum(sol.durations_s[:2]), abs=1e-12)
    # 8 intervals per phase with the linear torque: measured gap 0.077 (held torque: < 0.02);
    # a coarse mesh's dynamics are resolved by refinement (tests/ocp/test_mesh.py)
    assert _check_contact_rows(leg, sol) < 0.1
    # the link taut at every node of its phase: |BC| >= rest length (Pinocchio's frames)
    m, d = leg.models[Contact.TOE_PIVOT], leg.models[Contact.TOE_PIVOT].createData()
    first = int(np.flatnonzero(sol.phase_of_interval == 2)[0])

    def length(i):
        pin.framesForwardKinematics(m, d, sol.q6[i][2:])
        return np.linalg.norm(
            d.oMf[m.getFrameId("insertion_C")].translation
            - d.oMf[m.getFrameId("insertion_B")].translation
        )

    L0 = length(first)
    for i in range(first, sol.takeoff_node + 1):  # released at take-off
        assert length(i) >= L0 - 1e-9
    # the take-off: no normal force, no horizontal COM velocity (Pinocchio's COM)
    air, da = leg.models[Contact.FLIGHT], leg.models[Contact.FLIGHT].createData()
    k = sol.takeoff_node
    pin.centerOfMass(air, da, sol.q6[k], sol.v6[k])
    assert abs(da.vcom[0][0]) < 1e-6


@pytest.mark.slow
def test_free_squat_start_is_a_posture_the_motors_hold(leg):
    """The free squat's start: at rest, knee in range, gravity torques ≤ stall, COM over the foot.

    Checked with pin.computeGeneralizedGravity and pin.centerOfMass (replaces "free squat never
    below the fixed squat", true by construction). With the 4e-4 m torque-change weight this
    start's flight (0.4 s, its graded mesh's last interval 55 ms) had a dynamics gap of 0.41
    rad/s, and the multistart rejected it; only the push-off's gap decides validity now.
    """
    from jumpctl.ocp.multistart import SerialExecutor, solve_jump

    lo, hi = math.radians(40), math.radians(110)
    free = JumpOcpSettings(layout="no_link", nodes=6, free_squat_knee_range_rad=(lo, hi))
    sol, table = solve_jump(free, ("no_link",), time_scales=(1.0,), executor=SerialExecutor())
    assert sol.success and table[0]["valid"]
    assert np.all(np.abs(sol.v6[0]) < 1e-8)  # at rest
    q = sol.q6[0, 3:]
    assert lo - 1e-6 <= q[1] <= hi + 1e-6
    m, d = leg.models[Contact.FLAT_FOOT], leg.models[Contact.FLAT_FOOT].createData()
    need = pin.computeGeneralizedGravity(m, d, q)
    caps = np.array([x.stall_torque_Nm for x in free.actuators.joints.values()])
    assert np.all(np.abs(need) <= caps + 1e-6)
    air, da = leg.models[Contact.FLIGHT], leg.models[Contact.FLIGHT].createData()
    com = pin.centerOfMass(air, da, sol.q6[0])
    assert float(leg.heel_in_foot[0]) - 1e-9 <= com[0] <= 1e-9
    _check_contact_rows(leg, sol)
    # the push-off is a solution of Pinocchio's dynamics (measured 0.0016; the flight's last
    # 6-node intervals 0.38, resolved by mesh refinement, not part of this check)
    assert dynamics_gaps(leg, sol, push_off_only=True) < 2e-2


def _collocation_wrenches(leg, ocp, sol):
    """Ground wrench at the start, middle and end of every interval, by Pinocchio alone.

    The NLP's accelerations are not used: each point's acceleration is ``pin.aba`` under the
    interval's torque, the midpoint state is the cubic Hermite interpolant of the two nodes
    with those end accelerations (the transcription's own interpolation), and the wrench is
    the air model's root rows of ``pin.rnea``. No link (the fixture is the conventional robot).
    """
    air, d_air = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    out = []
    for ph in ocp.phases:
        c, nb = ph.contact, ph.nb
        m, d = leg.models[c], leg.datas[c]
        T, X, U, _ = ph.unpack(sol.x)
        n, dt = ph.n, T / ph.N
        for i in range(ph.N):
            t0 = np.concatenate([np.zeros(nb), U[i]])
            t1 = np.concatenate([np.zeros(nb), U[i + 1]])
            q0, v0, q1, v1 = X[i, :n], X[i, n:], X[i + 1, :n], X[i + 1, n:]
            a0, a1 = pin.aba(m, d, q0, v0, t0), pin.aba(m, d, q1, v1, t1)
            qm = 0.5 * (q0 + q1) + dt / 8 * (v0 - v1)
            vm = 0.5 * (v0 + v1) + dt / 8 * (a0 - a1)
            am = pin.aba(m, d, qm, vm, 0.5 * (t0 + t1))
            for where, q, v, a in (("start", q0, v0, a0), ("mid", qm, vm, am), ("end", q1, v1, a1)):
                pad = np.zeros(3 - nb)
                w = pin.rnea(air, d_air, *(np.concatenate([pad, x]) for x in (q, v, a)))[:3]
                last = where == "end" and i == ph.N - 1
                out.append((c, "final" if last else where, *w))
    return out


def test_contact_rows_hold_at_every_collocation_point(leg, small_solution):
    """Friction cone, Fz ≥ 0 and COP at the middle and end of every interval, not only the start.

    The flat-foot phase ends at the heel-off with the centre of pressure at the toe (the heel's
    force zero), not a margin behind it.

    With the contact rows at the interval starts only, |Fx|/Fz reached 1.6 at the midpoints
    of this very problem (μ = 0.8); the tolerance is 1e-4 body weights, the scale of IPOPT's
    constraint tolerance on these rows.
    """
    ocp, sol, _ = small_solution
    s = sol.settings
    mu, tol = s.friction_coefficient, 1e-4 * leg.mass_kg * leg.gravity_mps2
    span = -float(leg.heel_in_foot[0])
    points = _collocation_wrenches(leg, ocp, sol)
    assert {p[1] for p in points} == {"start", "mid", "end", "final"}
    heel_offs = 0
    for c, where, fx, fz, my in points[:-1]:  # the last is the take-off: checked below
        assert fz >= -tol
        assert abs(fx) <= mu * fz + tol
        if c == Contact.FLAT_FOOT and where == "final":  # the heel-off: heel force zero
            assert abs(my) <= tol * span
            heel_offs += 1
        elif c == Contact.FLAT_FOOT:
            assert s.cop_margin_m * fz - tol <= my <= (span - s.cop_margin_m) * fz + tol
    assert heel_offs == 1
    _, _, fx, fz, _ = points[-1]
    assert abs(fz) < tol and abs(fx) < tol  # take-off: no normal, hence no tangential force


def test_heel_off_is_where_the_heel_force_vanishes(leg, small_solution):
    """At the heel-off the toe pivot's own dynamics lift the heel (independent of the rows).

    The first toe-pivot node's pitch acceleration by ``pin.aba`` of the toe model under the
    node's torque is ≥ 0 (heel up): the heel lifts because its force has reached zero. Before
    the heel-off row it was −30.3 rad/s² on this plan (My 0.467 N·m at the heel-off, the centre
    of pressure 1.1 cm behind the toe), and a human plan's replay kept the heel
    down for 6 ms and then fell back onto it.
    """
    ocp, sol, _ = small_solution
    toe = next(ph for ph in ocp.phases if ph.contact == Contact.TOE_PIVOT)
    _, X, U, _ = toe.unpack(sol.x)
    m, d = leg.models[Contact.TOE_PIVOT], leg.datas[Contact.TOE_PIVOT]
    n = toe.n
    a = pin.aba(m, d, X[0, :n], X[0, n:], np.concatenate([[0.0], U[0]]))
    assert X[0, n] == pytest.approx(0.0, abs=1e-9)  # the foot at rest on the ground
    assert a[0] >= -1e-3


def _reintegrated_positive_work(leg, sol, samples: int = 200):
    """∫ max(τ ω, 0) dt per motor from scipy DOP853 on pin.aba, interval by interval."""
    from scipy.integrate import solve_ivp

    work = np.zeros(3)
    for i in range(sol.n_intervals):
        c = sol.settings.phases[int(sol.phase_of_interval[i])][0]
        m, d, nb = leg.models[c], leg.datas[c], leg.n_base(c)
        n = m.nv
        t0, t1 = sol.t[i], sol.t[i + 1]
        tau0, tau1 = sol.tau[i], sol.tau[i + 1]

        def tau_at(t, t0=t0, t1=t1, tau0=tau0, tau1=tau1):  # linear in time, like the plan
            return tau0 + (t - t0) / (t1 - t0) * (tau1 - tau0)

        def rhs(t, x, m=m, d=d, n=n, nb=nb, tau_at=tau_at):
            gen = np.concatenate([np.zeros(nb), tau_at(t)])
            return np.concatenate([x[n:], pin.aba(m, d, x[:n], x[n:], gen)])

        x0 = np.concatenate([sol.q6[i, 3 - nb :], sol.v6[i, 3 - nb :]])
        r = solve_ivp(rhs, (t0, t1), x0, method="DOP853", rtol=1e-10, atol=1e-12,
                      dense_output=True)  # fmt: skip
        ts = np.linspace(t0, t1, samples + 1)
        omega = r.sol(ts)[n + nb :].T
        tau = np.array([tau_at(t) for t in ts])
        work += np.trapezoid(np.clip(tau * omega, 0.0, None), ts, axis=0)
    return work


def test_plan_positive_work_is_the_reintegrated_work(leg, small_solution):
    """The summary's plan work against an own DOP853 re-integration of every interval.

    The old summary multiplied each torque by the speed at the start of its interval (16 %
    low on the default solve); the plan's work now integrates the transcription's own
    interpolation. They differ by the plan's dynamics gap, well under 1 %.
    """
    from jumpctl.ocp.report import solution_summary

    _, sol, _ = small_solution
    summary = solution_summary(leg, sol, replay(leg, sol), [], dynamics_gaps(leg, sol))
    plan = summary["plan"]["positive_work_J"]
    ref = _reintegrated_positive_work(leg, sol)
    got = np.array([plan[j] for j in ("ankle", "knee", "hip")])
    assert got == pytest.approx(ref, rel=5e-3, abs=1e-3)
    assert summary["replay"]["com_rise_from_start_m"] == summary["com_rise_from_start_m"]


def test_planned_flight_ends_at_the_apex_with_the_motors_at_rest(leg, small_solution):
    """The flight phase against Pinocchio: ballistic COM, conserved angular momentum, limits.

    The rise lasts v_z/g of the take-off velocity, so its last node is the apex: Pinocchio's
    COM there is at the objective's ballistic apex of the take-off state and has no vertical
    speed (to the collocation's accuracy on this unrefined 20-interval flight). In flight the
    angular momentum about the COM (Pinocchio's centroidal momentum) is conserved at every
    node. The motor joints are at rest at the apex, inside their limits on the whole dense
    flight, and the heel stays above ground.
    """
    from jumpctl.ocp.checks import dense_plan

    _, sol, _ = small_solution
    assert sol.has_flight and sol.settings.flight == "apex"
    k = sol.takeoff_node
    assert np.all(sol.contact_of_node[k + 1 :] == int(Contact.FLIGHT))
    air, d = leg.models[Contact.FLIGHT], leg.models[Contact.FLIGHT].createData()
    pin.centerOfMass(air, d, sol.q6[k], sol.v6[k])
    vz = float(d.vcom[0][2])
    assert sol.t[-1] - sol.t[k] == pytest.approx(vz / leg.gravity_mps2, rel=1e-9)
    pin.centerOfMass(air, d, sol.q6[-1], sol.v6[-1])
    # measured 0.46 mm above the ballistic apex: the collocation error of the flight's last,
    # 45 ms intervals (state gaps ~2e-3 there); mesh refinement reduces it
    assert d.com[0][2] == pytest.approx(sol.apex_m, abs=1e-3)
    assert abs(d.vcom[0][2]) < 1e-2
    np.testing.assert_allclose(sol.v6[-1, 3:], 0.0, atol=1e-9)
    momenta = []
    for i in range(k, len(sol.t)):
        pin.ccrba(air, d, sol.q6[i], sol.v6[i])
        momenta.append(float(d.hg.angular[1]))
    # measured spread 5.4e-5 kg·m²/s of −0.050 (collocation error, as above)
    assert np.ptp(momenta) < 2e-4
    dp = dense_plan(leg, sol)
    fl = dp.contact == int(Contact.FLIGHT)
    joints = dp.q6[fl, 3:]
    # the rows hold at the collocation points (the nodes here); between them a joint braked
    # onto its limit dips past it on this unrefined plan (the knee 0.15 deg on the optimum
    # found with IPOPT's default MUMPS settings, the ankle 0.33 deg on the higher one found
    # with LINEAR_SOLVER_OPTIONS): the mesh refinement splits such intervals until the dense
    # plan is within 0.1 deg (tests/ocp/test_mesh.py, plan_checks)
    nodes = sol.q6[k:, 3:]
    assert np.all(nodes >= leg.lower_limits_rad - 1e-7)
    assert np.all(nodes <= leg.upper_limits_rad + 1e-7)
    assert np.all(joints >= leg.lower_limits_rad - np.radians(1.0))
    assert np.all(joints <= leg.upper_limits_rad + np.radians(1.0))
    heel = leg.models[Contact.FLIGHT].getFrameId("heel")
    for q in dp.q6[fl][::8]:
        pin.framesForwardKinematics(air, d, q)
        assert d.oMf[heel].translation[2] >= -1e-4


def test_flight_none_keeps_the_plan_ending_at_take_off(leg):
    """``flight="none"``: three phases, the last node is the take-off (the old programme)."""
    s = JumpOcpSettings(layout="no_link", nodes=3, flight="none")
    assert s.phases == s.phases[: s.takeoff_phase + 1]
    apex = JumpOcpSettings(layout="flat", nodes=3)
    assert [c for c, _ in apex.phases][-1] == Contact.FLIGHT and len(apex.phases) == 4
    assert len(JumpOcpSettings(nodes=3, flight="touchdown").phases) == 5
    fr = apex.phase_fractions(3)
    assert len(fr) == apex.flight_nodes and abs(sum(fr) - 1) < 1e-12
    assert fr[1] / fr[0] == pytest.approx(apex.flight_mesh_ratio)


def test_summary_states_the_modelling_choices_and_the_planned_flight(leg, small_solution):
    """``summary.json`` says which non-physical constraints were on, and what the flight did."""
    from jumpctl.ocp.report import solution_summary

    _, sol, _ = small_solution
    summary = solution_summary(leg, sol, replay(leg, sol), [], dynamics_gaps(leg, sol))
    mc = summary["modelling_choices"]
    assert mc["flight"] == "apex" and mc["max_angular_momentum_kg_m2_per_s"] == 0.05
    assert mc["trunk_pitch_range_deg"] == pytest.approx([-10.0, 45.0])
    fl = summary["plan"]["flight"]
    k = sol.takeoff_node
    assert fl["duration_s"] == pytest.approx(sol.t[-1] - sol.t[k])
    assert summary["plan"]["takeoff_time_s"] == pytest.approx(sol.t[k])
    # conserved in flight: the take-off's and the apex's angular momentum agree
    assert fl["angular_momentum_apex_kg_m2_per_s"] == pytest.approx(
        fl["angular_momentum_takeoff_kg_m2_per_s"], abs=2e-4
    )


@pytest.mark.parametrize("penalty", ["phase", "integral", "sum"])
def test_torque_rate_penalty_on_a_split_mesh(leg, penalty):
    """The phase and integral penalties are the same on a mesh with every interval split.

    The split mesh holds the same plan (the same linear torque, the same take-off and apex
    nodes), so with ``"phase"`` and ``"integral"`` the whole objective (apex, torque rate,
    flight effort) is unchanged; with ``"sum"`` its penalty term halves, which is why a
    refined optimum climbed.
    """
    from dataclasses import replace

    import casadi as ca
    from jumpctl.ocp.mesh import _split, _warm_start
    from jumpctl.ocp.multistart import _solve_starts

    s = JumpOcpSettings(layout="no_link", nodes=3, torque_rate_penalty=penalty)
    ((sol, _, _),) = _solve_starts(s, "no_link", ((1.0, None),))
    assert sol.success
    split = _split(sol, np.ones(sol.n_intervals, bool))
    fine = JumpOcp(leg, replace(s, mesh=split[0]))
    x_fine = _warm_start(fine, sol, split)
    coarse = JumpOcp(leg, s)

    def objective(ocp, x):
        return float(ca.Function("f", [ocp.nlp["x"]], [ocp.nlp["f"]])(x))

    f_c, f_f = objective(coarse, sol.x), objective(fine, x_fine)
    assert float(fine.apex_fn(x_fine)) == pytest.approx(sol.apex_m, abs=1e-12)
    dtau = np.diff(sol.tau, axis=0) / np.array(
        [a.stall_torque_Nm for a in s.actuators.joints.values()]
    )
    penalty_sum = s.torque_rate_weight * float((dtau**2).sum())
    assert penalty_sum > 1e-5  # what halving would move: far above the rounding below
    if penalty in ("phase", "integral"):
        assert abs(f_f - f_c) < 1e-8  # rounding of the graded flight mesh's interval times
    else:  # the fine mesh's penalty is half the coarse one's
        assert f_f - f_c == pytest.approx(-0.5 * penalty_sum, rel=1e-6)
