"""The Hill fibre of the gastrocnemius option against analytic cases and finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jumpctl.exceptions import ParameterError, SimulationError
from jumpctl.model.muscle import (
    GASTROCNEMIUS,
    HillMuscle,
    fibre_force_N,
    tendon_slack_length_m,
)
from jumpctl.sim.human_muscle import MuscleTendon

M = GASTROCNEMIUS
LO = M.optimal_fibre_length_m
VMAX = M.max_speed_m_per_s


def test_isometric_force_at_optimal_length_is_fmax():
    assert M.active_force_N(1.0, LO, 0.0) == M.max_force_N
    assert fibre_force_N(M, 1.0, LO) == M.max_force_N  # no passive force at l_opt
    assert M.active_force_N(0.4, LO, 0.0) == pytest.approx(0.4 * M.max_force_N, rel=1e-15)


def test_force_length_bell():
    """exp(c |x|³): the residual c = 0.05 at one width from l_opt, symmetric, 1 at l_opt."""
    w = M.width * LO
    assert M.force_length(LO) == 1.0
    assert M.force_length(LO + w) == pytest.approx(0.05, rel=1e-12)
    assert M.force_length(LO - w) == pytest.approx(0.05, rel=1e-12)
    x = 0.3
    assert M.force_length(LO + x * w) == pytest.approx(math.exp(math.log(0.05) * x**3), rel=1e-14)


@pytest.mark.parametrize(
    ("v_over_vmax", "expected"),
    [
        (0.0, 1.0),
        (-1.0, 0.0),  # shortening at v_max: no force
        (-2.0, 0.0),  # beyond it: still none (clipped)
        (-0.5, 0.5 / (1 + 5 * 0.5)),  # Hill: (1 − w)/(1 + K w)
        (-0.1, 0.9 / 1.5),
        (1.0, 1.5),  # Aubert's side: N at v_max of lengthening
        (0.1, 1.5 - 0.5 * 0.9 / (1 + 7.56 * 5 * 0.1)),
    ],
)
def test_force_velocity_at_given_speeds(v_over_vmax, expected):
    f = M.active_force_N(1.0, LO, v_over_vmax * VMAX) / M.max_force_N
    assert f == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_force_velocity_is_continuous_and_monotone():
    v = np.linspace(-1.2, 3.0, 2001) * VMAX
    f = np.array([M.active_force_N(1.0, LO, x) for x in v])
    assert np.all(np.diff(f) >= -1e-12)  # force rises with lengthening speed
    assert f.max() < M.eccentric_limit * M.max_force_N
    eps = 1e-9 * VMAX
    assert M.active_force_N(1.0, LO, eps) == pytest.approx(M.active_force_N(1.0, LO, -eps))


@pytest.mark.parametrize("l_over_lopt", [0.6, 0.9, 1.0, 1.2, 1.4])
@pytest.mark.parametrize("v_over_vmax", [-0.9, -0.4, -0.05, 0.0, 0.05, 0.5, 2.0])
def test_fibre_velocity_inverts_the_force(l_over_lopt, v_over_vmax):
    """The explicit model's inverse: the velocity at which the fibre carries a given force."""
    a, lce, v = 0.7, l_over_lopt * LO, v_over_vmax * VMAX
    force = fibre_force_N(M, a, lce, v)  # active + passive
    assert M.fibre_velocity(a, lce, force) == pytest.approx(v, rel=1e-9, abs=1e-12)


def test_fibre_velocity_limits():
    # a pull below the passive force: shortening at v_max; above the eccentric supremum: capped
    assert M.fibre_velocity(1.0, LO, 0.0) == pytest.approx(-VMAX)
    v = M.fibre_velocity(1.0, LO, 10 * M.max_force_N)
    assert v > 0 and math.isfinite(v)


def test_passive_energy_is_the_integral_of_the_passive_force():
    """F_PE − F_BE = dE/dl (central differences), both elasticities, zero in between."""
    h = 1e-7
    for lce in (0.3 * LO, 0.4 * LO, 0.8 * LO, 1.1 * LO, 1.5 * LO):
        fd = (M.passive_energy_J(lce + h) - M.passive_energy_J(lce - h)) / (2 * h)
        assert fd == pytest.approx(M.passive_force_N(lce), rel=1e-6, abs=1e-6)
    assert M.passive_force_N(LO + M.width * LO) == pytest.approx(M.max_force_N)
    assert M.passive_force_N(0.8 * LO) == 0.0 and M.passive_energy_J(0.8 * LO) == 0.0
    assert M.passive_force_N(0.3 * LO) < 0.0  # the buffer pushes the fibre back


def test_tendon_slack_length_and_bad_parameters():
    assert tendon_slack_length_m(M, 0.47) == pytest.approx(0.42)
    with pytest.raises(ParameterError, match="reference_length_m"):
        tendon_slack_length_m(M, 0.04)
    with pytest.raises(ParameterError, match="max_force_N"):
        HillMuscle("x", -1.0, 0.05, 12.0)
    with pytest.raises(ParameterError, match="eccentric_plateau"):
        HillMuscle("x", 1.0, 0.05, 12.0, eccentric_plateau=1.0)
    with pytest.raises(ParameterError, match="preactivation"):
        HillMuscle("x", 1.0, 0.05, 12.0, preactivation=0.0)


def _unit(k=8e5, ls=0.42, L=None):
    """One unit on a fixed path of length L (no skeleton): geometry (L, 0, [1])."""
    return MuscleTendon("gastrocnemius", M, k, ls, lambda c, q, v: (L, 0.0, np.array([1.0])))


def test_isometric_force_and_engagement_state():
    k, ls = 8e5, 0.42
    L = ls + LO + 1000.0 / k
    u = _unit(k, ls, L)
    a = 1000.0 / M.max_force_N  # a fibre at l_opt carrying a third of F_max
    t = u.isometric_force_N(L, a)
    assert t == pytest.approx(1000.0, rel=1e-7)
    assert u.set_isometric(L, a) == t
    assert u.l_ce_m == pytest.approx(LO, abs=1e-9) and u.activation == a
    v_ce, da, t2, p_mtu, p_fib = u.rates(L, 0.0, u.l_ce_m, u.activation)
    assert t2 == pytest.approx(t) and v_ce == pytest.approx(0.0, abs=1e-9)
    assert da == pytest.approx((1 - a) / M.activation_time_constant_s)
    assert p_mtu == 0.0 and p_fib == pytest.approx(0.0, abs=1e-6)
    # at full activation on the ascending limb: the fibre's own isometric force there
    t1 = u.isometric_force_N(L, 1.0)
    lce = L - ls - t1 / k
    assert lce < LO and fibre_force_N(M, 1.0, lce) == pytest.approx(t1, rel=1e-7)
    with pytest.raises(SimulationError, match="fibre"):
        u.isometric_force_N(0.40, 1.0)


def test_common_activation_engagement_holds_the_moment_or_reports_the_shortfall():
    """Two units on one ankle: one activation a₀ with Σ T_i(a₀) r_i = the requested moment."""
    from jumpctl.model.muscle import SOLEUS_FIBRE
    from jumpctl.sim.human_muscle import Plantarflexors

    class _Leg:
        @staticmethod
        def n_base(contact):
            return 0

    g = MuscleTendon("gastrocnemius", M, 2e5, 0.42, lambda c, q, v: (0.47, 0.0, np.array([0.04])))
    s = MuscleTendon(
        "soleus", SOLEUS_FIBRE, 6e5, 0.27, lambda c, q, v: (0.31, 0.0, np.array([0.05]))
    )
    pf = Plantarflexors([g, s], _Leg(), passive=False)
    e = pf.engage(None, np.zeros(1), np.zeros(1), 150.0)
    assert e["held_ankle_moment_Nm"] == pytest.approx(150.0, rel=1e-9)
    assert 0.01 < e["activation"] < 1.0 and e["shortfall_ankle_moment_Nm"] < 1e-6
    assert g.activation == s.activation == e["activation"]
    for u, r in ((g, 0.04), (s, 0.05)):
        t = e["units"][u.name]["tension_N"]
        assert t == pytest.approx(u.isometric_force_N(u.geometry(None, 0, 0)[0], e["activation"]))
        assert e["units"][u.name]["ankle_moment_arm_m"] == r
    e = pf.engage(None, np.zeros(1), np.zeros(1), 1e5)  # more than both can hold
    assert e["activation"] == 1.0
    assert e["held_ankle_moment_Nm"] + e["shortfall_ankle_moment_Nm"] == pytest.approx(1e5)


def test_fixed_length_contraction_settles_on_the_isometric_force():
    """An MTU held at constant length (an isometric contraction): from a low activation the
    fibre shortens against the tendon until it carries its full isometric force; the fibre's
    work then equals the energy the tendon stored (no skeleton, no passive force: l_CE < l_opt).
    """
    k, ls = 8e5, 0.42
    L = ls + LO  # fibre at l_opt with a slack tendon
    u = _unit(k, ls, L)
    t0 = u.set_isometric(L, 0.2)
    x = np.array([u.l_ce_m, u.activation, 0.0])
    e_t0 = 0.5 * t0**2 / k

    def f(x):
        v_ce, da, t, _, p_fib = u.rates(L, 0.0, x[0], x[1])
        return np.array([v_ce, da, p_fib])

    h = 1e-4
    for _ in range(5000):  # 0.5 s
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    t_end = u.tension_N(L, x[0])
    assert x[1] == pytest.approx(1.0, abs=1e-9)
    assert t_end == pytest.approx(fibre_force_N(M, 1.0, x[0]), rel=1e-6)
    assert t_end == pytest.approx(u.isometric_force_N(L, 1.0), rel=1e-6)
    assert x[0] < LO  # it shortened
    assert x[2] == pytest.approx(0.5 * t_end**2 / k - e_t0, rel=1e-6)


def test_tendon_stiffness_shares_follow_fmax_over_slack_length():
    from jumpctl.model.muscle import SOLEUS_FIBRE, tendon_stiffness_shares

    sh = tendon_stiffness_shares((M, SOLEUS_FIBRE), (0.40, 0.26))
    assert sum(sh) == pytest.approx(1.0)
    assert sh[1] / sh[0] == pytest.approx((8000 / 0.26) / (3000 / 0.40))
