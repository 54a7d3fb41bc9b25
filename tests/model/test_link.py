import numpy as np
import pinocchio as pin
import pytest

from jumpctl.exceptions import ParameterError
from jumpctl.model.leg import Contact
from jumpctl.model.link import LinkParams, link_state, series_stiffness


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


def test_tension_only_and_damping(bare_leg):
    c = Contact.FLAT_FOOT
    q = np.array([0.2, 0.8, 0.4])
    L = _eval(bare_leg, c, q, np.zeros(3), None, None).length_m
    p = LinkParams(5000.0, 50.0)
    assert _eval(bare_leg, c, q, np.zeros(3), p, L + 0.01).tension_N == 0.0  # slack
    assert _eval(bare_leg, c, q, np.zeros(3), None, L - 0.01).tension_N == 0.0  # disabled
    assert _eval(bare_leg, c, q, np.zeros(3), p, None).tension_N == 0.0  # not activated
    v = np.array([0.0, -2.0, 0.0])  # knee extending
    st = _eval(bare_leg, c, q, v, p, L - 0.001)
    assert st.rate_m_per_s > 0  # knee extension stretches the link (knee flexor, ankle extensor)
    assert st.tension_N == pytest.approx(5000 * 0.001 + 50 * st.rate_m_per_s)
    # a fast-shortening stretched link would push: clipped to zero
    st = _eval(bare_leg, c, q, -20 * v, p, L - 0.001)
    assert st.tension_N == 0.0
    # length rate against finite differences
    eps = 1e-7
    Lp = _eval(bare_leg, c, q + eps * v, np.zeros(3), None, None).length_m
    Lm = _eval(bare_leg, c, q - eps * v, np.zeros(3), None, None).length_m
    assert _eval(bare_leg, c, q, v, None, None).rate_m_per_s == pytest.approx(
        (Lp - Lm) / (2 * eps), rel=1e-6
    )


def test_series_stiffness_and_validation():
    assert series_stiffness(2000.0, 2000.0) == pytest.approx(1000.0)
    with pytest.raises(ParameterError, match="stiffness_N_per_m"):
        LinkParams(-5.0)
    with pytest.raises(ParameterError, match="damping"):
        LinkParams(100.0, float("nan"))
