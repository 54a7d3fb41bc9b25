"""jumpctl.ocp.library: momentum and the impact maps (eq. 18) against Pinocchio."""

import numpy as np
import pinocchio as pin
import pytest
from jumpctl.ocp.library import PhaseLibrary, impact_functions

from jumpctl.model.impact import heel_strike, toe_impact
from jumpctl.model.leg import Contact


@pytest.fixture(scope="module")
def lib(leg):
    return PhaseLibrary(leg)


def _air_state(rng):
    q6 = np.array([0.0, 0.0, rng.uniform(0.1, 0.6), *rng.uniform(-0.4, 0.8, 3)])
    v6 = np.concatenate([[rng.normal(scale=0.3), -rng.uniform(1, 3)], rng.normal(size=4)])
    return q6, v6


def test_takeoff_angular_momentum_matches_pinocchio(leg, lib, rng):
    """The NLP's L_COM (from RNEA) equals Pinocchio's centroidal angular momentum."""
    air = leg.models[Contact.FLIGHT]
    d = air.createData()
    for c in (Contact.FLAT_FOOT, Contact.TOE_PIVOT):
        fn = lib.momentum(c)
        nb = leg.n_base(c)
        for _ in range(5):
            q = rng.uniform(-0.5, 0.5, 3 + nb)
            v = rng.normal(size=3 + nb)
            q6, v6 = leg.to_air(c, q, v, np.zeros(2))
            h = pin.computeCentroidalMomentum(air, d, q6, v6)
            L = float(fn(np.concatenate([q, v])))
            assert L == pytest.approx(h.angular[1], abs=1e-10)


def test_toe_impact_conserves_momentum_and_loses_energy(leg, lib, rng):
    """Eq. (18) with the toe rows of eq. (19), against the NLP's mass-matrix-free form."""
    touchdown = impact_functions(lib)[0]
    air, d = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    for _ in range(10):
        q6, v6 = _air_state(rng)
        imp = toe_impact(leg, q6, v6)
        vp = imp["v6"]
        assert np.allclose(vp[:2], 0.0, atol=1e-12)  # the toe stops
        H = pin.crba(air, d, q6)
        H = np.triu(H) + np.triu(H, 1).T
        assert np.allclose((H @ (vp - v6))[2:], 0.0, atol=1e-10)  # only the toe is pushed
        assert imp["energy_lost_J"] >= -1e-12
        gap, impulse = (np.array(x).ravel() for x in touchdown(q6, v6, vp[2:]))
        assert np.abs(gap).max() < 1e-10
        assert np.allclose(impulse, imp["impulse_Ns"], atol=1e-10)


def test_heel_strike_conserves_joint_momentum(leg, lib, rng):
    heel = impact_functions(lib)[1]
    m, d = leg.models[Contact.TOE_PIVOT], leg.datas[Contact.TOE_PIVOT]
    for _ in range(10):
        q4 = np.array([0.0, *rng.uniform(-0.4, 0.8, 3)])
        v4 = np.concatenate([[-rng.uniform(1, 5)], rng.normal(size=3)])
        hs = heel_strike(leg, q4, v4)
        vp = np.concatenate([[0.0], hs["v3"]])
        H = pin.crba(m, d, q4)
        H = np.triu(H) + np.triu(H, 1).T
        assert np.allclose((H @ (vp - v4))[1:], 0.0, atol=1e-10)
        assert hs["impulse_Nms"] > 0 and hs["energy_lost_J"] > 0
        gap, impulse = (np.array(x).ravel() for x in heel(q4, v4, hs["v3"]))
        assert np.abs(gap).max() < 1e-10
        assert impulse[0] == pytest.approx(hs["impulse_Nms"], abs=1e-10)
