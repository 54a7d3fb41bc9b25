"""The replay of the default ``jumpctl solve``: the physics holds at every simulator tick."""

import numpy as np
import pytest

from jumpctl.io.results import load_result
from jumpctl.model.actuators import ActuatorSet
from jumpctl.model.leg import Contact, LegModel


@pytest.mark.slow
def test_default_solve_replays_inside_the_friction_cone_the_foot_and_the_joint_limits(
    default_solve_dir,
):
    """Friction ratio, COP, Fz ≥ 0 and joint limits per tick of the replay's stance.

    Before the path rows were imposed at every collocation point the replay reached
    |Fx|/Fz = 1.42 (μ = 0.8) for 14 ticks and the ankle passed its limit by 0.4°.

    Tolerances, and why: the replay's 1 kHz feedback torques differ from the plan's held
    torques by tenths of a N·m, so the ratio may exceed μ by 1 % and a joint at its limit may
    pass it by 0.1°; ticks under 5 % of body weight (heel-off, take-off: 0/0) carry no ratio.
    """
    summary, a = load_result(default_solve_dir)
    leg = LegModel(armature_kg_m2=ActuatorSet().armature())
    mu = summary["friction_coefficient"]
    stance = a["phase"] <= int(Contact.TOE_PIVOT)
    fx, fz = a["grf"][stance, 0], a["grf"][stance, 1]
    assert fz.min() >= 0.0
    loaded = fz > 0.05 * leg.mass_kg * leg.gravity_mps2
    assert np.max(np.abs(fx[loaded]) / fz[loaded]) <= 1.01 * mu
    flat = a["phase"] == int(Contact.FLAT_FOOT)
    behind = a["q"][flat, 0] - a["cop_x_m"][flat]
    span = -float(leg.heel_in_foot[0])
    assert behind.min() >= -1e-3 and behind.max() <= span + 1e-3
    q = a["q"][:, 3:]
    tol = np.radians(0.1)
    assert np.all(q >= leg.lower_limits_rad - tol) and np.all(q <= leg.upper_limits_rad + tol)
    assert summary["replay"]["checks"]["violated"] is False
