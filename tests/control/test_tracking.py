"""The trajectory tracker on references that are exact solutions of the dynamics.

The reference is recorded from a short ``pin.aba`` integration of the leg under known torques
(torques held over each sample, the accelerations ABA's at each sample), so at a sample the
computed torque must give those torques back; the PD correction is checked through the plant's
response (ABA again), never through the tracker's own formula.
"""

import math

import numpy as np
import pinocchio as pin
import pytest

from jumpctl.control.base import Mode
from jumpctl.control.tracking import TrajectoryTracker
from jumpctl.exceptions import ParameterError
from jumpctl.model.leg import Contact
from jumpctl.model.link import LinkParams, link_state
from jumpctl.model.posture import squat_posture

ALL = np.ones(3, bool)
DT = 2e-3
N = 40


def _link_force(leg, contact, q, v, L0):
    if L0 is None:
        return np.zeros(leg.models[contact].nv)
    fr = leg.frames[contact]
    m = leg.models[contact]
    return link_state(
        m, m.createData(), fr.insertion_b, fr.insertion_c, q, v, LinkParams(1e4, 20.0), L0
    ).generalized_force


def _record(leg, contact, with_link=False):
    """(t, q, v, a, tau, L0) of an ABA + RK4 integration under smooth, known torques."""
    m = leg.models[contact]
    d = m.createData()
    nb = leg.n_base(contact)
    q = squat_posture(leg) - np.array([0.1, 0.0, 0.0])
    if nb:
        q = np.concatenate([[0.05], q])
    v = np.zeros(m.nv)
    g0 = pin.computeGeneralizedGravity(m, d, q)[nb:].copy()
    L0 = None
    if with_link:
        fr = leg.frames[contact]
        L0 = link_state(m, d, fr.insertion_b, fr.insertion_c, q, v, None, None).length_m - 0.01
    t = np.arange(N) * DT
    tau = g0 + np.array([3.0, -4.0, 2.0]) * np.sin(2 * np.pi * 5 * t)[:, None]

    def acc(qq, vv, tj):
        f = _link_force(leg, contact, qq, vv, L0)
        f[nb:] += tj
        return pin.aba(m, d, qq, vv, f).copy()

    Q, V, A = [], [], []
    for i in range(N):
        Q.append(q.copy())
        V.append(v.copy())
        A.append(acc(q, v, tau[i]))
        h = DT / 4
        for _ in range(4):  # RK4, torque held over the sample
            k1 = acc(q, v, tau[i])
            k2 = acc(q + 0.5 * h * v, v + 0.5 * h * k1, tau[i])
            k3 = acc(q + 0.5 * h * (v + 0.5 * h * k1), v + 0.5 * h * k2, tau[i])
            k4 = acc(q + h * (v + 0.5 * h * k2), v + h * k3, tau[i])
            q = q + h * (v + h / 6 * (k1 + k2 + k3))
            v = v + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return t, np.array(Q), np.array(V), np.array(A), tau, L0


@pytest.mark.parametrize(
    "contact, with_link",
    [(Contact.FLAT_FOOT, False), (Contact.TOE_PIVOT, False), (Contact.TOE_PIVOT, True)],
    ids=["flat", "toe", "toe+link"],
)
def test_tracker_gives_back_the_torques_of_an_exact_solution(leg, contact, with_link):
    t, Q, V, A, tau, L0 = _record(leg, contact, with_link)
    nb = leg.n_base(contact)
    assert np.ptp(Q[:, nb + 1]) > 1e-3  # the reference moves
    tr = TrajectoryTracker(leg, ALL, t, Q[:, nb:], V[:, nb:], A[:, nb:])
    for i in range(N):
        known = _link_force(leg, contact, Q[i], V[i], L0)
        out = tr.step(contact, Q[i], V[i], known, t[i])
        assert out.mode == Mode.PUSH
        assert np.allclose(out.tau_Nm, tau[i], rtol=1e-9, atol=1e-9), i


def _joint_acc(leg, contact, q, v, tau_joints, known=None):
    m = leg.models[contact]
    nb = leg.n_base(contact)
    f = np.zeros(m.nv) if known is None else known.copy()
    f[nb:] += tau_joints
    return pin.aba(m, m.createData(), q, v, f)[nb:]


@pytest.mark.parametrize("contact", [Contact.FLAT_FOOT, Contact.TOE_PIVOT])
@pytest.mark.parametrize("gains", [{}, {"kp": 400.0, "kd": 30.0}], ids=["default", "custom"])
def test_state_offset_produces_the_pd_correction(leg, rng, contact, gains):
    """Off the reference, the plant's joint accelerations are a_d + kp e + kd de."""
    kp, kd = gains.get("kp", 900.0), gains.get("kd", 60.0)  # the documented defaults
    t, Q, V, A, tau, _ = _record(leg, contact)
    nb = leg.n_base(contact)
    tr = TrajectoryTracker(leg, ALL, t, Q[:, nb:], V[:, nb:], A[:, nb:], **gains)
    for i in (3, 17, 30):
        dq, dv = rng.uniform(-0.05, 0.05, 3), rng.uniform(-0.5, 0.5, 3)
        q, v = Q[i].copy(), V[i].copy()
        q[nb:] += dq
        v[nb:] += dv
        out = tr.step(contact, q, v, np.zeros(len(q)), t[i])
        a = _joint_acc(leg, contact, q, v, out.tau_Nm)
        assert np.allclose(a, A[i, nb:] - kp * dq - kd * dv, atol=1e-8)


def test_reference_is_interpolated_between_samples(leg):
    """Halfway between samples, on the interpolated state, the plant realises the mean a."""
    t, Q, V, A, _, _ = _record(leg, Contact.FLAT_FOOT)
    tr = TrajectoryTracker(leg, ALL, t, Q, V, A)
    i = 11
    q, v = 0.5 * (Q[i] + Q[i + 1]), 0.5 * (V[i] + V[i + 1])
    out = tr.step(Contact.FLAT_FOOT, q, v, np.zeros(3), 0.5 * (t[i] + t[i + 1]))
    a = _joint_acc(leg, Contact.FLAT_FOOT, q, v, out.tau_Nm)
    assert np.allclose(a, 0.5 * (A[i] + A[i + 1]), atol=1e-8)


def test_feedforward_torques_plus_pd_in_acceleration_units(leg, rng):
    """With tau_ff: on the reference the torques are tau_ff; off it the PD adds exactly the
    joint accelerations kp e + kd de to what tau_ff alone would give (flat and toe pivot)."""
    for contact in (Contact.FLAT_FOOT, Contact.TOE_PIVOT):
        t, Q, V, A, tau, _ = _record(leg, contact)
        nb = leg.n_base(contact)
        tr = TrajectoryTracker(leg, ALL, t, Q[:, nb:], V[:, nb:], A[:, nb:], tau_ff=tau)
        zero = np.zeros(len(Q[0]))
        i = 9
        assert np.allclose(tr.step(contact, Q[i], V[i], zero, t[i]).tau_Nm, tau[i], atol=1e-12)
        dq, dv = rng.uniform(-0.05, 0.05, 3), rng.uniform(-0.5, 0.5, 3)
        q, v = Q[i].copy(), V[i].copy()
        q[nb:] += dq
        v[nb:] += dv
        out = tr.step(contact, q, v, zero, t[i])
        delta = _joint_acc(leg, contact, q, v, out.tau_Nm) - _joint_acc(leg, contact, q, v, tau[i])
        assert np.allclose(delta, -900.0 * dq - 60.0 * dv, atol=1e-8)
        # within a sample, on the interpolated reference, tau_ff is held (not interpolated)
        s = 0.3
        q, v = (1 - s) * Q[i] + s * Q[i + 1], (1 - s) * V[i] + s * V[i + 1]
        out = tr.step(contact, q, v, zero, t[i] + s * DT)
        assert np.allclose(out.tau_Nm, tau[i], atol=1e-9)
        assert not np.allclose(tau[i], tau[i + 1], atol=1e-3)


def test_after_the_reference_the_joints_are_braked_or_held(leg, rng):
    t, Q, V, A, _, _ = _record(leg, Contact.FLAT_FOOT)
    late = t[-1] + 0.01
    q, v = Q[-1] + rng.uniform(-0.05, 0.05, 3), rng.uniform(-1, 1, 3)
    tr = TrajectoryTracker(leg, ALL, t, Q, V, A, brake_kd=70.0)
    out = tr.step(Contact.FLAT_FOOT, q, v, np.zeros(3), late)
    assert out.mode == Mode.BRAKE
    assert np.allclose(_joint_acc(leg, Contact.FLAT_FOOT, q, v, out.tau_Nm), -70.0 * v)
    held = TrajectoryTracker(leg, ALL, t, Q, V, A, kp=500.0, kd=40.0, hold_final=True)
    out = held.step(Contact.FLAT_FOOT, q, v, np.zeros(3), late)
    assert out.mode == Mode.BRAKE
    a = _joint_acc(leg, Contact.FLAT_FOOT, q, v, out.tau_Nm)
    assert np.allclose(a, 500.0 * (Q[-1] - q) - 40.0 * v, atol=1e-8)


def test_flight_holds_the_posture_inside_the_limits_unless_told_to_track(leg, rng):
    t, Q, V, A, _, _ = _record(leg, Contact.FLAT_FOOT)
    q6 = np.concatenate([[0.0, 0.1, 0.3], Q[5]])
    q6[4] = -0.1  # knee hyperextended: the hold posture is clipped into the limits
    v6 = rng.uniform(-1, 1, 6)
    tr = TrajectoryTracker(leg, ALL, t, Q, V, A, hold_kp=300.0, brake_kd=50.0)
    out = tr.step(Contact.FLIGHT, q6, v6, np.zeros(6), t[5])
    assert out.mode == Mode.FLIGHT
    hold = Q[5].copy()
    hold[1] = leg.lower_limits_rad[1] + 0.05
    a = _joint_acc(leg, Contact.FLIGHT, q6, v6, out.tau_Nm)
    assert np.allclose(a, 300.0 * (hold - q6[3:]) - 50.0 * v6[3:], atol=1e-8)
    flying = TrajectoryTracker(leg, ALL, t, Q, V, A, track_in_flight=True)
    q6 = np.concatenate([[0.0, 0.1, 0.3], Q[5]])
    out = flying.step(Contact.FLIGHT, q6, np.concatenate([np.zeros(3), V[5]]), np.zeros(6), t[5])
    a = _joint_acc(leg, Contact.FLIGHT, q6, np.concatenate([np.zeros(3), V[5]]), out.tau_Nm)
    assert np.allclose(a, A[5], atol=1e-8)


def test_without_a_motor_the_joint_gets_no_torque(leg):
    t, Q, V, A, _, _ = _record(leg, Contact.FLAT_FOOT)
    tr = TrajectoryTracker(leg, np.array([False, True, True]), t, Q, V, A)
    out = tr.step(Contact.FLAT_FOOT, Q[4], V[4], np.zeros(3), t[4])
    assert out.tau_Nm[0] == 0.0
    # the two motors realise their reference accelerations; the ankle moves passively
    a = _joint_acc(leg, Contact.FLAT_FOOT, Q[4], V[4], out.tau_Nm)
    assert np.allclose(a[1:], A[4, 1:], atol=1e-8)


def test_bad_references_are_named(leg):
    t = np.linspace(0, 0.1, 5)
    z = np.zeros((5, 3))
    with pytest.raises(ParameterError, match="increasing"):
        TrajectoryTracker(leg, ALL, t[::-1], z, z, z)
    with pytest.raises(ParameterError, match="invalid q="):
        TrajectoryTracker(leg, ALL, t, np.zeros((4, 3)), z, z)
    bad = z.copy()
    bad[2, 1] = math.nan
    with pytest.raises(ParameterError, match="invalid a="):
        TrajectoryTracker(leg, ALL, t, z, z, bad)
    with pytest.raises(ParameterError, match="tau_ff"):
        TrajectoryTracker(leg, ALL, t, z, z, z, tau_ff=np.zeros((5, 2)))
