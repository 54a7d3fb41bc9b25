import example_robot_data
import numpy as np
import pinocchio as pin
import pytest

from jumpctl.control import SchurController, passive_acceleration_map, schur_complement
from jumpctl.model.dynamics import terms
from jumpctl.model.leg import Contact
from jumpctl.model.link import LinkParams
from jumpctl.sim.plant import Plant


def test_schur_complement_matches_the_full_constrained_solve(rng):
    """Independent of eq. (24)'s formula: solve the full system H q'' + C + g = [0; tau2]
    for q'' and check that the reduced model maps the actuated q''_2 back to tau2."""
    A = rng.normal(size=(5, 5))
    H = A @ A.T + 5 * np.eye(5)
    C, g = rng.normal(size=5), rng.normal(size=5)
    p, a = [0, 3], [1, 2, 4]
    Hn, Cn, gn = schur_complement(H, C, g, [3, 0])  # any order of the passive indices
    # H_new^-1 is the (a, a) block of H^-1
    assert np.allclose(np.linalg.inv(Hn), np.linalg.inv(H)[np.ix_(a, a)], atol=1e-12)
    for _ in range(5):
        tau = np.zeros(5)
        tau[a] = rng.normal(size=3)
        qdd = np.linalg.solve(H, tau - C - g)
        assert np.allclose(Hn @ qdd[a] + Cn + gn, tau[a], atol=1e-12)
    # C and g enter separately: with g = 0 the same holds with C alone, and vice versa
    _, Cn0, gn0 = schur_complement(H, C, np.zeros(5), p)
    assert np.allclose(gn0, 0.0) and np.allclose(Cn0, Cn)
    # no passive DOF: nothing to eliminate
    Hf, Cf, gf = schur_complement(H, C, g, [])
    assert np.array_equal(Hf, H) and np.array_equal(Cf, C) and np.array_equal(gf, g)


def _check_tracking(model, passive, q, v, q2d, v2d, a2d, known=None):
    ctrl = SchurController(model, passive, kp=100.0, kd=20.0)
    tau2 = ctrl.torque(q, v, q2d, v2d, a2d, known)
    tau = np.zeros(model.nv)
    tau[ctrl.actuated] = tau2
    f = tau + (known if known is not None else 0.0)
    d = model.createData()
    qdd = pin.aba(model, d, q, v, f)
    a2c = ctrl.control_acceleration(q, v, q2d, v2d, a2d)
    assert np.allclose(qdd[ctrl.actuated], a2c, atol=1e-9)
    # the applied generalised force is zero on the passive DOFs, and the dynamics hold
    t = terms(model, d, q, v)
    resid = t.H @ qdd + t.C + t.g - f
    assert np.allclose(resid, 0.0, atol=1e-9)
    assert np.allclose(tau[ctrl.passive], 0.0)
    # eq. (22) gives the passive accelerations
    N, n = passive_acceleration_map(t.H, t.C + t.g - (known if known is not None else 0), passive)
    assert np.allclose(qdd, N @ a2c + n, atol=1e-9)


def test_acrobot_from_example_robot_data(rng):
    model = example_robot_data.load("double_pendulum").model
    for _ in range(10):
        q, v = rng.uniform(-2, 2, 2), rng.uniform(-3, 3, 2)
        _check_tracking(
            model, [0], q, v, rng.normal(size=1), rng.normal(size=1), rng.normal(size=1)
        )


def test_toe_pivot_robot_with_link_as_known_force(leg, rng):
    c = Contact.TOE_PIVOT
    model = leg.models[c]
    plant = Plant(leg, LinkParams(10000.0, 30.0))
    for _ in range(10):
        q = np.array(
            [
                rng.uniform(0, 0.6),
                rng.uniform(-0.5, 0.3),
                rng.uniform(0.1, 1.5),
                rng.uniform(0, 1.2),
            ]
        )
        v = rng.uniform(-2, 2, 4)
        plant.rest_length_m = plant.link_state(c, q, v).length_m - 0.01
        Q = plant.link_state(c, q, v).generalized_force
        assert np.linalg.norm(Q) > 0
        _check_tracking(model, [0], q, v, q[1:] + 0.05, np.zeros(3), rng.normal(size=3), Q)


def test_bad_passive_indices():
    model = example_robot_data.load("double_pendulum").model
    with pytest.raises(ValueError, match="passive"):
        SchurController(model, [5])


def test_nan_state_is_rejected():
    model = example_robot_data.load("double_pendulum").model
    ctrl = SchurController(model, [0])
    with pytest.raises(ValueError, match="q"):
        ctrl.torque(np.array([np.nan, 0.0]), np.zeros(2), np.zeros(1), np.zeros(1), np.zeros(1))
