"""The squat-jump controller: push profile, COM law realised by the plant, braking, flight.

Independent references: finite differences of the profile; the plant's response to the
controller's torques computed by Pinocchio's ABA, with the COM acceleration from
``pin.centerOfMass(q, v, a)`` and the trunk's angular acceleration from its frame acceleration.
"""

import math

import numpy as np
import pinocchio as pin
import pytest

from jumpctl.control.base import Mode
from jumpctl.control.squat_jump import (
    JumpControllerParams,
    SquatJumpController,
    push_profile,
    takeoff_com_height,
)
from jumpctl.exceptions import ParameterError
from jumpctl.model.leg import Contact
from jumpctl.model.link import LinkParams, link_state
from jumpctl.model.posture import squat_posture

T_PUSH = 0.3
ALL = np.ones(3, bool)


def _controller(leg, **kw):
    params = JumpControllerParams(push_duration_s=T_PUSH, **kw)
    return SquatJumpController(leg, ALL, squat_posture(leg), params)


# ----------------------------------------------------------------------------- push profile
def test_push_profile_derivatives_by_finite_differences():
    h = 1e-5
    for tau in np.linspace(0.02, 0.98, 25):
        s, ds, dds = push_profile(tau)
        sp, dsp, _ = push_profile(tau + h)
        sm, dsm, _ = push_profile(tau - h)
        assert ds == pytest.approx((sp - sm) / (2 * h), rel=1e-7, abs=1e-8)
        assert dds == pytest.approx((dsp - dsm) / (2 * h), rel=1e-7, abs=1e-9)
        assert dds == pytest.approx((sp - 2 * s + sm) / h**2, rel=1e-4, abs=1e-5)


def test_push_profile_boundary_conditions():
    """From rest with zero acceleration to s = 1 at top speed 2 and zero acceleration."""
    assert push_profile(0.0) == (0.0, 0.0, 0.0)
    assert push_profile(1.0) == (1.0, 2.0, 0.0)
    eps = 1e-9
    for got, want in zip(push_profile(eps), (0.0, 0.0, 0.0), strict=True):
        assert got == pytest.approx(want, abs=1e-7)
    for got, want in zip(push_profile(1 - eps), (1.0, 2.0, 0.0), strict=True):
        assert got == pytest.approx(want, abs=1e-7)
    assert push_profile(-0.5) == (0.0, 0.0, 0.0)  # held outside [0, 1]
    assert push_profile(1.5) == (1.0, 2.0, 0.0)
    s = [push_profile(t)[0] for t in np.linspace(0, 1, 101)]
    assert np.all(np.diff(s) > 0)  # monotone rise


def test_reference_rises_from_the_squat_com_with_its_documented_speed(leg):
    ctrl = _controller(leg)
    q0 = squat_posture(leg)
    air = leg.models[Contact.FLIGHT]
    com0 = pin.centerOfMass(air, air.createData(), np.concatenate([np.zeros(3), q0]))
    z, dz, ddz = ctrl.reference(0.0)
    assert (z, dz, ddz) == (pytest.approx(com0[2], abs=1e-12), 0.0, 0.0)
    z1, dz1, ddz1 = ctrl.reference(T_PUSH)
    assert z1 > com0[2]
    assert dz1 == pytest.approx(2 * (z1 - com0[2]) / T_PUSH, rel=1e-12)
    h = 1e-6
    for t in (0.05, 0.15, 0.25):
        assert ctrl.reference(t)[1] == pytest.approx(
            (ctrl.reference(t + h)[0] - ctrl.reference(t - h)[0]) / (2 * h), rel=1e-6
        )


def test_takeoff_height_is_that_of_a_posture_with_the_com_in_place(leg):
    """Search the take-off posture independently (grid on the ankle) and compare heights."""
    p = JumpControllerParams(push_duration_s=T_PUSH)
    ctrl = _controller(leg)
    air = leg.models[Contact.FLIGHT]
    d = air.createData()
    fid = air.getFrameId("trunk")
    pin.framesForwardKinematics(air, d, np.zeros(6))
    R0 = d.oMf[fid].rotation.copy()

    def posture(ankle, hip):
        return np.array([0.0, 0.0, p.takeoff_foot_pitch_rad, ankle, p.takeoff_knee_angle_rad, hip])

    def residual(x):
        q6 = posture(*x)
        pin.framesForwardKinematics(air, d, q6)
        R = d.oMf[fid].rotation @ R0.T
        com = pin.centerOfMass(air, d, q6)
        return np.array([com[0] - ctrl.com_x_start, math.atan2(R[0, 2], R[0, 0]) - ctrl.trunk_ref])

    x = np.array([0.0, 0.0])
    for _ in range(30):  # Newton with a finite-difference Jacobian
        r = residual(x)
        J = np.column_stack([(residual(x + 1e-7 * e) - r) / 1e-7 for e in np.eye(2)])
        x = x - np.linalg.solve(J, r)
    assert np.linalg.norm(residual(x)) < 1e-10
    z = pin.centerOfMass(air, d, posture(*x))[2]
    assert takeoff_com_height(leg, ctrl.com_x_start, ctrl.trunk_ref, p) == pytest.approx(
        z, abs=1e-9
    )
    assert ctrl.reference(T_PUSH)[0] == pytest.approx(z, abs=1e-9)


# ------------------------------------------------------------------- push law through the plant
def _realised(leg, contact, q, v, tau_joints, known):
    """COM (x, z) acceleration and trunk angular acceleration of the plant under tau."""
    m = leg.models[contact]
    d = m.createData()
    nb = leg.n_base(contact)
    f = known.copy()
    f[nb:] += tau_joints
    a = pin.aba(m, d, q, v, f)
    q6, v6 = leg.to_air(contact, q, v, np.zeros(2))
    _, a6 = leg.to_air(contact, q, a, np.zeros(2))
    air = leg.models[Contact.FLIGHT]
    da = air.createData()
    com = pin.centerOfMass(air, da, q6, v6, a6)
    vcom, acom = da.vcom[0].copy(), da.acom[0].copy()
    fid = air.getFrameId("trunk")
    pin.forwardKinematics(air, da, q6, v6, a6)
    pin.updateFramePlacements(air, da)
    w = pin.getFrameVelocity(air, da, fid, pin.LOCAL_WORLD_ALIGNED).angular[1]
    dw = pin.getFrameAcceleration(air, da, fid, pin.LOCAL_WORLD_ALIGNED).angular[1]
    pin.framesForwardKinematics(air, da, np.zeros(6))
    R0 = da.oMf[fid].rotation.copy()
    pin.framesForwardKinematics(air, da, q6)
    R = da.oMf[fid].rotation @ R0.T
    pitch = math.atan2(R[0, 2], R[0, 0])
    return a, com, vcom, acom, pitch, w, dw


def _check_push_law(leg, ctrl, contact, q, v, known, time_s, plant_contact=None):
    out = ctrl.step(contact, q, v, known, time_s)
    assert out.mode == Mode.PUSH
    pc = plant_contact or contact
    if pc != contact:  # the flat-foot state driven by the toe-pivot law: pitch 0, at rest
        q, v, known = (np.concatenate([[0.0], x]) for x in (q, v, known))
    _, com, vcom, acom, pitch, w, dw = _realised(leg, pc, q, v, out.tau_Nm, known)
    p = ctrl.params
    z, dz, ddz = ctrl.reference(time_s)
    assert out.com_height_ref_m == pytest.approx(z, abs=1e-12)
    want_z = ddz + p.com_kp_per_s2 * (z - com[2]) + p.com_kd_per_s * (dz - vcom[2])
    want_x = p.com_kp_per_s2 * (ctrl.com_x_start - com[0]) - p.com_kd_per_s * vcom[0]
    want_pitch = p.trunk_kp_per_s2 * (ctrl.trunk_ref - pitch) - p.trunk_kd_per_s * w
    scale = 1.0 + abs(want_z) + abs(want_x) + abs(want_pitch)
    assert acom[2] == pytest.approx(want_z, abs=1e-8 * scale)
    assert acom[0] == pytest.approx(want_x, abs=1e-8 * scale)
    assert dw == pytest.approx(want_pitch, abs=1e-8 * scale)


def _perturbed(leg, rng, contact):
    # the squat's ankle is 0.07 rad below its upper limit: perturb it downwards only
    q3 = squat_posture(leg) + rng.uniform([-0.1, -0.1, -0.1], [0.0, 0.1, 0.1])
    v3 = rng.uniform(-0.5, 0.5, 3)
    if contact == Contact.TOE_PIVOT:
        return np.concatenate([[rng.uniform(0.0, 0.3)], q3]), np.concatenate(
            [[rng.uniform(-0.5, 0.5)], v3]
        )
    return q3, v3


@pytest.mark.parametrize("contact", [Contact.FLAT_FOOT, Contact.TOE_PIVOT])
def test_push_mode_com_and_trunk_accelerations_are_realised_by_the_plant(leg, rng, contact):
    """Exact task-space law (no damping of the inverse): the plant does what the law asks."""
    nv = leg.models[contact].nv
    for _ in range(8):
        ctrl = _controller(leg, damping_rcond=0.0)
        q, v = _perturbed(leg, rng, contact)
        t = rng.uniform(0.0, 0.35 * T_PUSH)  # before the heel-off time
        _check_push_law(leg, ctrl, contact, q, v, np.zeros(nv), t)


def test_push_law_with_the_link_as_a_known_force(leg, rng):
    """The link's generalised force enters the plant; the controller compensates it."""
    c = Contact.TOE_PIVOT
    fr = leg.frames[c]
    m, d = leg.models[c], leg.models[c].createData()
    for _ in range(5):
        ctrl = _controller(leg, damping_rcond=0.0)
        q, v = _perturbed(leg, rng, c)
        L = link_state(m, d, fr.insertion_b, fr.insertion_c, q, v, None, None).length_m
        known = link_state(
            m, d, fr.insertion_b, fr.insertion_c, q, v, LinkParams(1e4, 20.0), L - 0.03
        ).generalized_force
        assert np.linalg.norm(known) > 10.0
        _check_push_law(leg, ctrl, c, q, v, known, 0.05)


def test_after_heel_off_time_the_flat_foot_gets_the_toe_pivot_law(leg, rng):
    t = 0.6 * T_PUSH  # past heel_off_fraction = 0.4
    for _ in range(5):
        ctrl = _controller(leg, damping_rcond=0.0)
        q, v = _perturbed(leg, rng, Contact.FLAT_FOOT)
        _check_push_law(leg, ctrl, Contact.FLAT_FOOT, q, v, np.zeros(3), t, Contact.TOE_PIVOT)


def test_default_damping_of_the_inverse_is_small_near_the_squat(leg, rng):
    """The damped least squares departs from the exact law by far less than the law itself."""
    for _ in range(5):
        ctrl = _controller(leg)
        exact = _controller(leg, damping_rcond=0.0)
        q, v = _perturbed(leg, rng, Contact.FLAT_FOOT)
        a = ctrl.step(Contact.FLAT_FOOT, q, v, np.zeros(3), 0.1).tau_Nm
        b = exact.step(Contact.FLAT_FOOT, q, v, np.zeros(3), 0.1).tau_Nm
        assert np.linalg.norm(a - b) < 1e-3 * np.linalg.norm(b)


# ------------------------------------------------------------------------ braking and flight
def test_brake_starts_when_a_joint_would_reach_its_limit_within_the_lead_time(leg):
    """Knee extending at 3 rad/s towards its limit 0: braking fires at 3 rad/s x 10 ms."""
    ctrl = _controller(leg)
    speed, lead = 3.0, ctrl.params.brake_lead_time_s
    q = squat_posture(leg)
    v = np.array([0.0, -speed, 0.0])
    switched_at = None
    for knee in np.arange(0.3, 0.0, -0.001):
        q[1] = knee
        if ctrl.step(Contact.FLAT_FOOT, q, v, np.zeros(3), 0.05).mode == Mode.BRAKE:
            switched_at = knee
            break
    assert switched_at is not None
    time_to_limit = (switched_at - leg.lower_limits_rad[1]) / speed
    assert lead - 0.001 / speed <= time_to_limit <= lead + 1e-9
    # once braking, it stays braking even back in the middle of the range
    q[1] = 1.0
    assert ctrl.step(Contact.FLAT_FOOT, q, np.zeros(3), np.zeros(3), 0.05).mode == Mode.BRAKE


def test_brake_with_stop_deceleration_leaves_room_to_stop(leg):
    """With a stop deceleration a, a joint at speed w needs w^2 / (2 a) to stop: braking
    fires early enough that, after the lead time, constant deceleration a stops it in range."""
    stop = np.array([200.0, 200.0, 200.0])
    ctrl = SquatJumpController(
        leg, ALL, squat_posture(leg), JumpControllerParams(push_duration_s=T_PUSH), stop
    )
    speed = 6.0
    q, v = squat_posture(leg), np.array([0.0, -speed, 0.0])
    for knee in np.arange(0.5, 0.0, -0.0005):
        q[1] = knee
        if ctrl.step(Contact.FLAT_FOOT, q, v, np.zeros(3), 0.05).mode == Mode.BRAKE:
            break
    # kinematic stop from the switching point: lead time at speed, then constant deceleration
    lead = ctrl.params.brake_lead_time_s
    t = np.linspace(0, speed / stop[1], 200)
    knee_path = q[1] - speed * lead - speed * t + 0.5 * stop[1] * t**2
    assert knee_path.min() >= leg.lower_limits_rad[1] - 1e-12
    assert knee_path.min() < leg.lower_limits_rad[1] + speed * 0.0005 + 1e-9  # not too early


def test_brake_after_push_duration_damps_the_joints(leg, rng):
    """BRAKE realises joint accelerations -kd * v through the plant (flat foot and toe)."""
    for contact in (Contact.FLAT_FOOT, Contact.TOE_PIVOT):
        ctrl = _controller(leg)
        q, v = _perturbed(leg, rng, contact)
        nv = leg.models[contact].nv
        out = ctrl.step(contact, q, v, np.zeros(nv), T_PUSH + 1e-3)
        assert out.mode == Mode.BRAKE and math.isnan(out.com_height_ref_m)
        a, *_ = _realised(leg, contact, q, v, out.tau_Nm, np.zeros(nv))
        nb = leg.n_base(contact)
        assert np.allclose(a[nb:], -ctrl.params.brake_kd_per_s * v[nb:], atol=1e-8)


def test_flight_holds_a_posture_inside_the_limits(leg, rng):
    ctrl = _controller(leg)
    p = ctrl.params
    q = np.array([0.1, 0.5, 0.3, 0.2, -0.02, 0.4])  # knee beyond its lower limit 0
    v = rng.uniform(-2, 2, 6)
    out = ctrl.step(Contact.FLIGHT, q, v, np.zeros(6), 0.4)
    assert out.mode == Mode.FLIGHT
    hold = np.array([0.2, leg.lower_limits_rad[1] + p.limit_margin_rad, 0.4])
    a, *_ = _realised(leg, Contact.FLIGHT, q, v, out.tau_Nm, np.zeros(6))
    want = p.flight_kp_per_s2 * (hold - q[3:]) - p.brake_kd_per_s * v[3:]
    assert np.allclose(a[3:], want, atol=1e-8)
    # the hold posture is kept from the first flight step
    q2 = q.copy()
    q2[3:] += 0.05
    out2 = ctrl.step(Contact.FLIGHT, q2, v, np.zeros(6), 0.41)
    a2, *_ = _realised(leg, Contact.FLIGHT, q2, v, out2.tau_Nm, np.zeros(6))
    assert np.allclose(a2[3:], p.flight_kp_per_s2 * (hold - q2[3:]) - p.brake_kd_per_s * v[3:])


def test_underactuated_push_keeps_the_passive_joint_free(leg, rng):
    """Without an ankle motor the ankle torque is 0 and the plant still follows the COM z."""
    params = JumpControllerParams(push_duration_s=T_PUSH, damping_rcond=0.0)
    mask = np.array([False, True, True])
    ctrl = SquatJumpController(leg, mask, squat_posture(leg), params)
    q, v = _perturbed(leg, rng, Contact.FLAT_FOOT)
    out = ctrl.step(Contact.FLAT_FOOT, q, v, np.zeros(3), 0.05)
    assert out.tau_Nm[0] == 0.0
    _, com, vcom, acom, *_ = _realised(leg, Contact.FLAT_FOOT, q, v, out.tau_Nm, np.zeros(3))
    z, dz, ddz = ctrl.reference(0.05)
    want = ddz + params.com_kp_per_s2 * (z - com[2]) + params.com_kd_per_s * (dz - vcom[2])
    assert acom[2] == pytest.approx(want, abs=1e-8 * (1 + abs(want)))


def test_bad_controller_set_ups_are_named(leg):
    q = squat_posture(leg)
    with pytest.raises(ParameterError, match="push_duration_s"):
        SquatJumpController(leg, ALL, q, JumpControllerParams())
    with pytest.raises(ParameterError, match="actuators"):
        SquatJumpController(leg, np.zeros(3, bool), q, JumpControllerParams(push_duration_s=0.2))
    with pytest.raises(ParameterError, match="takeoff_knee_angle_rad"):
        # a "take-off" knee deeper than the squat: no rise
        SquatJumpController(
            leg,
            ALL,
            q,
            JumpControllerParams(
                push_duration_s=0.2, takeoff_knee_angle_rad=2.2, takeoff_foot_pitch_rad=0.0
            ),
        )
    with pytest.raises(ParameterError, match="push_duration_s"):
        JumpControllerParams(push_duration_s=-0.1)
    with pytest.raises(ParameterError, match="com_kp_per_s2"):
        JumpControllerParams(com_kp_per_s2=float("nan"))
