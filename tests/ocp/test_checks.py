"""jumpctl.ocp.checks: the path checks of a plan or a replay, on hand-made samples."""

import numpy as np
from jumpctl.ocp.checks import TOLERANCES, path_checks, positive_work_J, violation_text

from jumpctl.model.leg import Contact


def _samples(leg, fx, fz, cop, joints=None):
    n = len(fx)
    q6 = np.zeros((n, 6))
    q6[:, 3:] = 0.5 * (leg.lower_limits_rad + leg.upper_limits_rad) if joints is None else joints
    contact = np.full(n, int(Contact.FLAT_FOOT))
    return contact, q6, np.asarray(fx, float), np.asarray(fz, float), np.asarray(cop, float)


def test_a_plan_inside_every_limit_passes(leg):
    w = leg.mass_kg * leg.gravity_mps2
    out = path_checks(leg, *_samples(leg, [0.1 * w, -0.7 * w], [w, w], [0.05, 0.05]), mu=0.8)
    assert not out["violated"] and out["max_friction_ratio"] == 0.7
    assert violation_text(out, 0.8) == ""


def test_each_violation_is_found_and_named(leg):
    w = leg.mass_kg * leg.gravity_mps2
    span = -float(leg.heel_in_foot[0])
    out = path_checks(leg, *_samples(leg, [0.9 * w], [w], [0.05]), mu=0.8)
    assert out["violated"] and "friction cone" in violation_text(out, 0.8)
    out = path_checks(leg, *_samples(leg, [0.0], [w], [span + 0.01]), mu=0.8)
    assert np.isclose(out["max_cop_outside_foot_m"], 0.01)
    assert "COP" in violation_text(out, 0.8)
    joints = (leg.lower_limits_rad - np.radians([1.0, 0.0, 0.0]))[None, :]
    out = path_checks(leg, *_samples(leg, [0.0], [w], [0.05], joints), mu=0.8)
    assert np.isclose(out["max_joint_past_limit_deg"]["ankle"], 1.0)
    assert "ankle limit" in violation_text(out, 0.8)
    # within the tolerance: not a violation
    small = (leg.lower_limits_rad - 0.5 * TOLERANCES["joint_rad"])[None, :]
    assert not path_checks(leg, *_samples(leg, [0.0], [w], [0.05], small), mu=0.8)["violated"]


def test_positive_work_of_a_constant_power_and_of_a_sign_change():
    t = np.linspace(0.0, 2.0, 2001)
    tau = np.tile([2.0, 1.0, 1.0], (t.size, 1))
    omega = np.stack([np.full(t.size, 3.0), np.sin(np.pi * t), -np.ones(t.size)], axis=1)
    w = positive_work_J(t, tau, omega)
    assert np.isclose(w["ankle"], 12.0) and w["hip"] == 0.0
    assert np.isclose(w["knee"], 2.0 / np.pi, rtol=1e-5)  # ∫₀¹ sin(πt) dt
