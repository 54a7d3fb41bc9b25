import numpy as np
import pinocchio as pin
import pytest

from jumpctl.model.dynamics import terms
from jumpctl.model.impact import (
    TOE_SELECTION,
    heel_strike,
    impact_velocity_change,
    toe_impact,
    touchdown_impact,
)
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


def _impulse_reference(model, q, v, J):
    """Pinocchio's impulse dynamics (perfectly inelastic, r = 0): velocity after, impulse."""
    d = model.createData()
    v_after = pin.impulseDynamics(model, d, q, v, J, 0.0, 0.0).copy()
    return v_after, d.impulse_c.copy()


def test_touchdown_impact_of_toe_and_heel_match_impulse_dynamics(leg, rng):
    air = leg.models[Contact.FLIGHT]
    frames = leg.frames[Contact.FLIGHT]
    for point, fid in (("toe", frames.toe), ("heel", frames.heel)):
        for _ in range(5):
            q = rng.uniform(-0.6, 0.6, 6)
            v = rng.uniform(-2, 2, 6)
            d = air.createData()
            pin.computeJointJacobians(air, d, q)
            J = pin.getFrameJacobian(air, d, fid, pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
            imp = touchdown_impact(leg, q, v, point)
            v_ref, impulse_ref = _impulse_reference(air, q, v, J)
            assert np.allclose(imp["v6"], v_ref, atol=1e-10)
            assert np.allclose(J @ imp["v6"], 0.0, atol=1e-10)  # the point stops
            assert np.allclose(imp["impulse_Ns"], impulse_ref, rtol=1e-8, atol=1e-10)
            H = pin.crba(air, air.createData(), q)
            ke = 0.5 * v @ H @ v
            assert imp["energy_before_J"] == pytest.approx(ke, rel=1e-12)
            assert imp["energy_lost_J"] == pytest.approx(ke - 0.5 * v_ref @ H @ v_ref, abs=1e-9)
            assert imp["energy_lost_J"] >= -1e-12
    toe = toe_impact(leg, q, v)
    assert np.allclose(toe["v6"], touchdown_impact(leg, q, v, "toe")["v6"], atol=0)


def test_heel_strike_matches_impulse_dynamics_of_the_air_model(leg, rng):
    """The heel strike on the toe pivot = the air model's impact with toe (x, z) and heel z held."""
    air = leg.models[Contact.FLIGHT]
    frames = leg.frames[Contact.FLIGHT]
    for _ in range(5):
        q4 = np.concatenate([[rng.uniform(-0.05, 0.05)], rng.uniform(-0.6, 0.6, 3)])
        v4 = rng.uniform(-2, 2, 4)
        q6, v6 = leg.to_air(Contact.TOE_PIVOT, q4, v4, np.array([0.1, 0.0]))
        d = air.createData()
        pin.computeJointJacobians(air, d, q6)
        J_toe = pin.getFrameJacobian(air, d, frames.toe, pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
        J_heel = pin.getFrameJacobian(air, d, frames.heel, pin.LOCAL_WORLD_ALIGNED)[[2]]
        v_ref, _ = _impulse_reference(air, q6, v6, np.vstack([J_toe, J_heel]))
        hs = heel_strike(leg, q4, v4)
        assert abs(v_ref[2]) < 1e-10  # the foot stops turning
        assert np.allclose(hs["v3"], v_ref[3:], atol=1e-10)
        H4 = pin.crba(leg.models[Contact.TOE_PIVOT], leg.models[Contact.TOE_PIVOT].createData(), q4)
        v_after = np.concatenate([[0.0], hs["v3"]])
        assert hs["impulse_Nms"] == pytest.approx((H4 @ (v_after - v4))[0], rel=1e-10)
        assert hs["energy_lost_J"] == pytest.approx(
            0.5 * v4 @ H4 @ v4 - 0.5 * v_after @ H4 @ v_after, rel=1e-10
        )
