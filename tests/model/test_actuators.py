import math

import numpy as np
import pytest

from jumpctl.exceptions import ParameterError
from jumpctl.model.actuators import MAXON_RE40_48V, Actuator, ActuatorSet, default_actuators
from jumpctl.model.leg import Contact


def test_re40_datasheet_consistency():
    m = MAXON_RE40_48V
    # catalogue: torque constant 60.3 mNm/A, speed constant 158 rpm/V, terminal resistance 1.16 ohm
    assert m.torque_constant_Nm_per_A == pytest.approx(60.3e-3, rel=0.005)
    assert 1 / m.torque_constant_Nm_per_A * 60 / (2 * math.pi) == pytest.approx(158, rel=0.005)
    assert m.terminal_resistance_ohm == pytest.approx(1.16, rel=0.005)


def test_default_joint_is_the_chapters_20_Nm():
    a = Actuator()
    assert a.stall_torque_Nm == pytest.approx(20.0)
    assert a.reflected_inertia_kg_m2 == pytest.approx(64 * 138e-7)
    assert a.no_load_speed_rad_per_s == pytest.approx(7580 * 2 * math.pi / 60 / 8)


def test_torque_speed_line_and_limits():
    a = Actuator()
    w0 = a.no_load_speed_rad_per_s
    lo, hi = a.torque_limits(np.array([0.0, 0.5 * w0, w0, -0.5 * w0]))
    assert hi == pytest.approx([20.0, 10.0, 0.0, 20.0])  # back-driven: capped by the current limit
    assert lo == pytest.approx([-20.0, -20.0, -20.0, -10.0])
    half_v = Actuator(supply_voltage_V=24.0)
    assert half_v.stall_torque_Nm == pytest.approx(10.0)
    assert half_v.no_load_speed_rad_per_s == pytest.approx(0.5 * w0)
    capped = default_actuators(torque_limit_Nm=12.0).joints["knee"]
    assert capped.torque_limits(0.0)[1] == pytest.approx(12.0)
    assert Actuator(gear_efficiency=0.9).stall_torque_Nm == pytest.approx(18.0)


def test_armature_enters_pinocchio(leg, bare_leg):
    H = leg.models[Contact.FLAT_FOOT].armature
    assert H == pytest.approx([64 * 138e-7] * 3)
    assert np.all(bare_leg.models[Contact.FLAT_FOOT].armature == 0)


def test_joint_without_motor_and_bad_values():
    s = ActuatorSet().with_joint("ankle", None)
    assert list(s.actuated_mask) == [False, True, True]
    lo, hi = s.torque_limits(np.zeros(3))
    assert lo[0] == hi[0] == 0.0
    with pytest.raises(ParameterError, match="torque_limit_Nm"):
        default_actuators(torque_limit_Nm=-1.0)
    with pytest.raises(ParameterError, match="gear_efficiency"):
        Actuator(gear_efficiency=1.5)


def test_weak_or_missing_ankle():
    weak = default_actuators(ankle_torque_limit_Nm=6.0)
    assert weak.joints["ankle"].stall_torque_Nm == pytest.approx(6.0)
    assert weak.joints["knee"].stall_torque_Nm == pytest.approx(20.0)
    assert default_actuators(ankle_motor=False).joints["ankle"] is None
    with pytest.raises(ParameterError, match="ankle_torque_limit_Nm"):
        default_actuators(ankle_torque_limit_Nm=0.0)
