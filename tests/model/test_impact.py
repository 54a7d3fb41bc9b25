import numpy as np
import pinocchio as pin

from jumpctl.model.dynamics import terms
from jumpctl.model.impact import TOE_SELECTION, impact_velocity_change
from jumpctl.model.leg import Contact


def test_toe_impact_matches_pinocchio_impulse_dynamics(leg, rng):
    air, d = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    fid = leg.frames[Contact.FLIGHT].toe
    for _ in range(10):
        q = rng.uniform(-0.6, 0.6, 6)
        v = rng.uniform(-2, 2, 6)
        pin.computeJointJacobians(air, d, q)
        J = pin.getFrameJacobian(air, d, fid, pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
        assert np.allclose(J, TOE_SELECTION)  # eq. (19) is the toe Jacobian of the air model
        H = terms(air, d, q, v).H
        v_after = v + impact_velocity_change(H, TOE_SELECTION, -TOE_SELECTION @ v)
        assert np.allclose(TOE_SELECTION @ v_after, 0.0, atol=1e-12)
        ref = pin.impulseDynamics(air, air.createData(), q, v, J, 0.0, 0.0)
        assert np.allclose(v_after, ref, atol=1e-10)
        # an inelastic impact never adds kinetic energy
        assert 0.5 * v_after @ H @ v_after <= 0.5 * v @ H @ v + 1e-12
