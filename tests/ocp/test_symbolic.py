"""jumpctl.ocp.symbolic: the SX dynamics against Pinocchio."""

import numpy as np
import pinocchio as pin
import pytest
from jumpctl.ocp.symbolic import SymbolicModel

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
