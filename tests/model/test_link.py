import numpy as np
import pinocchio as pin
import pytest

from jumpctl.exceptions import ParameterError
from jumpctl.model.leg import Contact
from jumpctl.model.link import LinkParams, chapter_link_state, link_state, series_stiffness


def _eval(leg, contact, q, v, params, L0):
    fr = leg.frames[contact]
    return link_state(
        leg.models[contact], leg.datas[contact], fr.insertion_b, fr.insertion_c, q, v, params, L0
    )


def test_generalized_force_equals_eqs_2_and_3(bare_leg, rng):
    """Q_ankle = -|r_B x f| (eq. 2), Q_knee = +|r_C x f| (eq. 3; knee flexion positive)."""
    c = Contact.FLAT_FOOT
    m, d = bare_leg.models[c], bare_leg.datas[c]
    fr = bare_leg.frames[c]
    for _ in range(20):
        q = np.array([rng.uniform(-0.5, 0.5), rng.uniform(0.1, 1.8), rng.uniform(-0.2, 1.5)])
        L = _eval(bare_leg, c, q, np.zeros(3), None, None).length_m
        st = _eval(bare_leg, c, q, np.zeros(3), LinkParams(5000.0, 0.0), L - 0.01)
        assert st.tension_N == pytest.approx(50.0)
        pin.framesForwardKinematics(m, d, q)
        B = d.oMf[fr.insertion_b].translation
        C = d.oMf[fr.insertion_c].translation
        ankle = d.oMf[fr.ankle].translation
        knee = d.oMf[fr.knee].translation
        f_on_C = st.tension_N * (B - C) / np.linalg.norm(B - C)  # the wire pulls C towards B
        r_B, r_C = B - ankle, C - knee
        assert st.generalized_force[0] == pytest.approx(
            -np.linalg.norm(np.cross(r_B, f_on_C)), rel=1e-9
        )
        assert st.generalized_force[1] == pytest.approx(
            np.linalg.norm(np.cross(r_C, f_on_C)), rel=1e-9
        )
        assert st.generalized_force[2] == pytest.approx(0.0, abs=1e-12)


def test_spring_force_is_minus_gradient_of_elastic_energy(leg, rng):
    """Q = -dV/dq with V = k (L - L0)^2 / 2, by central finite differences (no damping)."""
    k = 8000.0
    for c in (Contact.TOE_PIVOT, Contact.FLIGHT):
        n = leg.models[c].nq
        q = rng.uniform(-0.4, 0.4, n)
        q[-2] = 0.8
        L0 = _eval(leg, c, q, np.zeros(n), None, None).length_m - 0.02
        Q = _eval(leg, c, q, np.zeros(n), LinkParams(k, 0.0), L0).generalized_force

        def V(qq, c=c, n=n, L0=L0):
            L = _eval(leg, c, qq, np.zeros(n), None, None).length_m
            return 0.5 * k * max(L - L0, 0.0) ** 2

        eps = 1e-6
        num = np.array([-(V(q + eps * e) - V(q - eps * e)) / (2 * eps) for e in np.eye(n)])
        assert np.allclose(Q, num, atol=1e-5)
        if c == Contact.FLIGHT:
            assert np.allclose(Q[:3], 0.0, atol=1e-10)  # internal force: nothing on the root


def test_link_off_states_carry_no_tension(bare_leg):
    c = Contact.FLAT_FOOT
    q = np.array([0.2, 0.8, 0.4])
    L = _eval(bare_leg, c, q, np.zeros(3), None, None).length_m
    p = LinkParams(5000.0, 50.0)
    v = np.array([0.0, -2.0, 0.0])  # knee extending: stretches the link
    for params, L0 in ((p, L + 0.01), (None, L - 0.01), (p, None)):  # slack, disabled, inactive
        st = _eval(bare_leg, c, q, v, params, L0)
        assert st.tension_N == 0.0
        assert np.all(st.generalized_force == 0.0)


def _measured_length(leg, contact, q):
    """|BC| from Pinocchio frame placements (no link code involved)."""
    m, d = leg.models[contact], leg.datas[contact]
    fr = leg.frames[contact]
    pin.framesForwardKinematics(m, d, q)
    return float(
        np.linalg.norm(d.oMf[fr.insertion_c].translation - d.oMf[fr.insertion_b].translation)
    )


# a closed path in joint space: knee flexes and extends, the ankle and hip follow
_Q_MID = np.array([0.2, 0.8, 0.4])
_Q_AMP = np.array([0.15, 0.5, -0.2])


def _path(s):
    return _Q_MID + _Q_AMP * np.sin(2 * np.pi * s), 2 * np.pi * _Q_AMP * np.cos(2 * np.pi * s)


def test_tension_against_finite_differences_of_measured_length(bare_leg):
    """T = k (L - L0) + b dL/dt where taut, else 0, with L and dL/dt measured independently.

    L is |BC| from frame placements, dL/dt a central difference of it along the trajectory;
    the trajectory visits the slack, taut and "would push" (clipped) regimes.
    """
    c = Contact.FLAT_FOOT
    k, b = 5000.0, 50.0
    p = LinkParams(k, b)
    L0 = _measured_length(bare_leg, c, _Q_MID)
    seen = {"slack": 0, "taut": 0, "clipped": 0}
    eps = 1e-6
    for omega in (0.5, 20.0):  # cycles per second: slow (damping small), fast (clipping)
        for s in np.linspace(0.0, 1.0, 101):
            q, dq_ds = _path(s)
            v = omega * dq_ds
            L = _measured_length(bare_leg, c, q)
            Ldot = (
                omega
                * (
                    _measured_length(bare_leg, c, _path(s + eps)[0])
                    - _measured_length(bare_leg, c, _path(s - eps)[0])
                )
                / (2 * eps)
            )
            st = _eval(bare_leg, c, q, v, p, L0)
            assert st.length_m == pytest.approx(L, abs=1e-12)
            assert st.rate_m_per_s == pytest.approx(Ldot, rel=1e-6, abs=1e-9)
            if L <= L0 - 1e-9:
                seen["slack"] += 1
                assert st.tension_N == 0.0
            elif L > L0 + 1e-9:
                expected = k * (L - L0) + b * Ldot
                if expected > 1e-3:
                    seen["taut"] += 1
                    assert st.tension_N == pytest.approx(expected, rel=1e-6)
                elif expected < -1e-3:
                    seen["clipped"] += 1
                    assert st.tension_N == 0.0
    assert min(seen.values()) > 3, seen


def _cycle_work(leg, contact, params, L0, omega, s0=0.0, s1=1.0, n=4001):
    """Work [J] of the link's generalised force along the path from s0 to s1 at omega [1/s]."""
    s = np.linspace(s0, s1, n)
    power = np.empty(n)
    for i, si in enumerate(s):
        q, dq_ds = _path(si)
        v = omega * dq_ds
        power[i] = _eval(leg, contact, q, v, params, L0).generalized_force @ v
    return float(np.trapezoid(power, s / omega))


def test_link_work_is_elastic_energy_change_minus_viscous_dissipation(bare_leg):
    """Without damping the link is conservative: W(path) = -(V(end) - V(start)), W(cycle) = 0,
    with V = k max(L - L0, 0)^2 / 2 from the measured length. With damping a closed cycle
    dissipates, and the loss is linear in the speed (viscous): W(2 omega) = 2 W(omega)."""
    c = Contact.FLAT_FOOT
    k = 5000.0
    L0 = _measured_length(bare_leg, c, _Q_MID) - 0.002

    def V(s):
        return 0.5 * k * max(_measured_length(bare_leg, c, _path(s)[0]) - L0, 0.0) ** 2

    spring = LinkParams(k, 0.0)
    w_half = _cycle_work(bare_leg, c, spring, L0, 1.0, 0.0, 0.3)
    assert abs(V(0.3) - V(0.0)) > 0.01  # the path stores a measurable energy
    assert w_half == pytest.approx(-(V(0.3) - V(0.0)), rel=1e-5)
    assert abs(_cycle_work(bare_leg, c, spring, L0, 1.0)) < 1e-6 * abs(w_half)
    damped = LinkParams(k, 5.0)
    w1 = _cycle_work(bare_leg, c, damped, L0, 0.5)
    w2 = _cycle_work(bare_leg, c, damped, L0, 1.0)
    assert w1 < 0
    # just before the wire goes slack k (L - L0) + b dL/dt < 0 and the tension is clipped;
    # that sliver grows with the speed and costs ~0.1 % of the linearity here
    assert w2 == pytest.approx(2 * w1, rel=5e-3)


def test_series_stiffness_and_validation():
    assert series_stiffness(2000.0, 2000.0) == pytest.approx(1000.0)
    with pytest.raises(ParameterError, match="stiffness_N_per_m"):
        LinkParams(-5.0)
    with pytest.raises(ParameterError, match="damping"):
        LinkParams(100.0, float("nan"))


def test_chapters_vector_law_is_the_cable_for_a_pure_stretch_and_not_otherwise(bare_leg, rng):
    """Eqs. (1)-(3) as written against the cable: equal when BC0 is BC shortened along itself.

    With BC0 the vector at another posture (the link rotated as well as stretched) the
    chapter's torques are not the cable's; with BC shorter than BC0 (a slack cable) they still
    plantarflex the ankle and flex the knee.
    """
    c = Contact.FLAT_FOOT
    m, d = bare_leg.models[c], bare_leg.datas[c]
    fr = bare_leg.frames[c]
    frames = (fr.insertion_b, fr.insertion_c)
    joints = (m.getJointId("ankle"), m.getJointId("knee"))
    params = LinkParams(5000.0, 30.0)
    for _ in range(10):
        q = np.array([rng.uniform(-0.5, 0.5), rng.uniform(0.1, 1.8), rng.uniform(-0.2, 1.5)])
        v = rng.normal(size=3)
        cable = _eval(bare_leg, c, q, v, params, None)  # geometry only
        L = cable.length_m
        bc = cable.c_world - cable.b_world
        bc0 = bc * (1 - 0.01 / L)  # 1 cm of stretch, along BC
        ch = chapter_link_state(m, d, frames, joints, q, v, params, bc0)
        cab = _eval(bare_leg, c, q, v, params, L - 0.01)
        assert cab.tension_N > 0
        # the cable's damping acts on dL/dt, the vector law's on d(BC)/dt: compare without it
        ch0 = chapter_link_state(m, d, frames, joints, q, np.zeros(3), params, bc0)
        cab0 = _eval(bare_leg, c, q, np.zeros(3), params, L - 0.01)
        np.testing.assert_allclose(ch0.generalized_force, cab0.generalized_force, rtol=1e-9)
        assert ch0.tension_N == pytest.approx(cab0.tension_N, rel=1e-12)
        assert ch.length_m == pytest.approx(L) and ch.generalized_force[2] == 0.0
        # a slack cable (BC0 longer than BC): no force; the vector law still plantarflexes
        long0 = bc * (1 + 0.01 / L)
        assert _eval(bare_leg, c, q, np.zeros(3), params, L + 0.01).tension_N == 0.0
        sl = chapter_link_state(m, d, frames, joints, q, np.zeros(3), params, long0)
        assert sl.generalized_force[0] < 0 and sl.generalized_force[1] > 0
    # BC0 rotated by 10 degrees at the same length: a force the cable does not have
    rot = np.array([[np.cos(0.17), 0, np.sin(0.17)], [0, 1, 0], [-np.sin(0.17), 0, np.cos(0.17)]])
    ch = chapter_link_state(m, d, frames, joints, q, np.zeros(3), params, rot @ bc)
    assert ch.tension_N > 50 and _eval(bare_leg, c, q, np.zeros(3), params, L).tension_N == 0.0
