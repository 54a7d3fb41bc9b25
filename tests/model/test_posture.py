"""The squat start posture: COM over the foot, trunk pitch as asked, inside the joint limits.

Independent references: the COM as the mass-weighted sum of the bodies' COMs from Pinocchio's
joint placements (not ``pin.centerOfMass``), the trunk pitch from the trunk frame's rotation
matrix, and the static centre of pressure from the root rows of RNEA at rest.
"""

import math

import numpy as np
import pinocchio as pin
import pytest

from jumpctl.exceptions import ParameterError
from jumpctl.model.leg import Contact
from jumpctl.model.posture import SquatSpec, squat_posture


def _com_by_bodies(leg, q3):
    """Whole-robot COM of a flat-foot posture, summed body by body (foot included)."""
    air = leg.models[Contact.FLIGHT]
    d = air.createData()
    q6 = np.concatenate([np.zeros(3), q3])
    pin.forwardKinematics(air, d, q6)
    total = np.zeros(3)
    mass = 0.0
    for i in range(1, air.njoints):
        inertia = air.inertias[i]
        total += inertia.mass * d.oMi[i].act(inertia.lever)
        mass += inertia.mass
    return total / mass


def _trunk_pitch(leg, q3):
    """World pitch of the trunk frame relative to its orientation at q = 0 (about +y)."""
    air = leg.models[Contact.FLIGHT]
    d = air.createData()
    fid = air.getFrameId("trunk")
    pin.framesForwardKinematics(air, d, np.zeros(6))
    R0 = d.oMf[fid].rotation.copy()
    pin.framesForwardKinematics(air, d, np.concatenate([np.zeros(3), q3]))
    R = d.oMf[fid].rotation @ R0.T
    assert R[1, 1] == pytest.approx(1.0, abs=1e-12)  # planar: a rotation about y only
    return math.atan2(R[0, 2], R[0, 0])


SPECS = [
    SquatSpec(),
    SquatSpec(knee_angle_rad=math.radians(50.0), trunk_pitch_rad=0.0, com_x_from_toe_m=-0.05),
    SquatSpec(knee_angle_rad=math.radians(90.0), trunk_pitch_rad=math.radians(35.0)),
    SquatSpec(knee_angle_rad=math.radians(30.0), trunk_pitch_rad=math.radians(10.0)),
]


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: f"knee{math.degrees(s.knee_angle_rad):.0f}")
def test_squat_posture_places_the_com_and_trunk(bare_leg, spec):
    q = squat_posture(bare_leg, spec)
    assert q.shape == (3,)
    assert q[1] == spec.knee_angle_rad
    com = _com_by_bodies(bare_leg, q)
    assert com[0] == pytest.approx(spec.com_x_from_toe_m, abs=1e-9)
    # the independent sum agrees with Pinocchio's own centerOfMass on a fresh data
    air = bare_leg.models[Contact.FLIGHT]
    ref = pin.centerOfMass(air, air.createData(), np.concatenate([np.zeros(3), q]))
    assert np.allclose(com, ref, atol=1e-12)
    assert _trunk_pitch(bare_leg, q) == pytest.approx(spec.trunk_pitch_rad, abs=1e-9)
    assert np.all(q >= bare_leg.lower_limits_rad) and np.all(q <= bare_leg.upper_limits_rad)


def test_squat_is_a_static_flat_foot_equilibrium(leg):
    """At rest the centre of pressure equals the COM x: -My / Fz from RNEA's root rows."""
    q = squat_posture(leg)
    air = leg.models[Contact.FLIGHT]
    q6 = np.concatenate([np.zeros(3), q])
    root = pin.rnea(air, air.createData(), q6, np.zeros(6), np.zeros(6))[:3]
    fx, fz, my = root
    assert fx == pytest.approx(0.0, abs=1e-9)
    assert fz == pytest.approx(leg.mass_kg * leg.gravity_mps2, rel=1e-12)
    cop = -my / fz
    assert cop == pytest.approx(SquatSpec().com_x_from_toe_m, abs=1e-9)
    assert leg.heel_in_foot[0] < cop < 0.0  # over the foot, between heel and toe


def test_squat_posture_does_not_depend_on_shared_data(bare_leg):
    """Twice the same answer, whatever the leg's data last held."""
    a = squat_posture(bare_leg)
    pin.framesForwardKinematics(
        bare_leg.models[Contact.FLIGHT], bare_leg.datas[Contact.FLIGHT], np.ones(6)
    )
    assert np.array_equal(a, squat_posture(bare_leg))


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"knee_angle_rad": -0.1}, "knee_angle_rad"),  # hyperextended
        ({"knee_angle_rad": 3.5}, "knee_angle_rad"),  # beyond the upper limit
        ({"com_x_from_toe_m": 0.01}, "com_x_from_toe_m"),  # in front of the toe
        ({"com_x_from_toe_m": -1.0}, "com_x_from_toe_m"),  # behind the heel
        ({"trunk_pitch_rad": math.radians(170.0)}, "pitch|com_x"),  # unreachable
    ],
)
def test_bad_squats_are_named(bare_leg, kwargs, field):
    with pytest.raises(ParameterError, match=field):
        squat_posture(bare_leg, SquatSpec(**kwargs))


@pytest.mark.parametrize("field", ["knee_angle_rad", "trunk_pitch_rad", "com_x_from_toe_m"])
def test_non_finite_spec_is_rejected_on_construction(field):
    with pytest.raises(ParameterError, match=field):
        SquatSpec(**{field: float("nan")})
