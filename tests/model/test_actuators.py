import math

import numpy as np
import pytest

from jumpctl.exceptions import ParameterError
from jumpctl.model.actuators import (
    MAXON_RE40_48V,
    Actuator,
    ActuatorSet,
    DCMotor,
    MuscleTorqueGenerator,
    TorqueSpeedEnvelope,
    default_actuators,
    torque_limited,
)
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
    # the stall torques are the torque limits at rest, 0 without a motor
    assert np.array_equal(s.stall_torques_Nm, hi)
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


def test_envelope_against_the_datasheet_line():
    """RE 40 at 48 V behind 1:8, by hand: τ_max(ω) = min(20, 20 (1 − ω/ω₀)), ω₀ = 7580 rpm / 8."""
    a = Actuator()
    w0 = 7580 * 2 * math.pi / 60 / 8
    c0, c1 = a.torque_speed_line()
    # c0 = η N k_t V / R = 8 × 2.5 N·m; c1 = c0 / ω₀ (ideal motor, k_t = k_e)
    assert c0 == pytest.approx(20.0, rel=1e-12)
    assert c1 == pytest.approx(20.0 / w0, rel=1e-12)
    for w in np.linspace(-1.5 * w0, 1.5 * w0, 13):
        lo, hi = a.torque_limits(w)
        assert hi == pytest.approx(min(20.0, 20.0 * (1 - w / w0)), abs=1e-9)
        assert lo == pytest.approx(max(-20.0, -20.0 * (1 + w / w0)), abs=1e-9)
    assert isinstance(a, TorqueSpeedEnvelope)


def test_muscle_torque_generator_envelope():
    m = MuscleTorqueGenerator("knee extensors", peak_torque_Nm=400.0, max_speed_rad_per_s=20.0)
    assert isinstance(m, TorqueSpeedEnvelope)
    assert m.stall_torque_Nm == pytest.approx(400.0, rel=1e-14)
    assert m.no_load_speed_rad_per_s == 20.0
    assert m.reflected_inertia_kg_m2 == 0.0
    assert m.torque_speed_line() == pytest.approx((400.0, 20.0), rel=1e-14)
    lo, hi = m.torque_limits(np.array([0.0, 10.0, 20.0, 30.0, -10.0]))
    assert hi == pytest.approx([400.0, 200.0, 0.0, -200.0, 400.0])  # concentric: 400 (1 − ω/20)
    assert lo == pytest.approx([-400.0, -400.0, -400.0, -400.0, -200.0])
    capped = torque_limited(m, 150.0)
    assert capped.stall_torque_Nm == pytest.approx(150.0, rel=1e-14)
    assert capped.torque_limits(15.0)[1] == pytest.approx(100.0)  # the line still binds
    assert capped.torque_speed_line() == m.torque_speed_line()
    with pytest.raises(ParameterError, match="peak_torque_Nm"):
        MuscleTorqueGenerator("x", peak_torque_Nm=0.0, max_speed_rad_per_s=1.0)


def test_human_torque_generators_keep_the_motor_models_numbers():
    """A muscle generator gives the lines a 1 V direct-drive DC motor of the same data gave."""
    from jumpctl.model.human import HumanSubject, human_actuators, torque_generators_from_summary
    from jumpctl.sim.summary import actuator_record

    acts = human_actuators(HumanSubject())
    for name, m in acts.joints.items():
        ref = Actuator(
            motor=DCMotor(name, 1.0, m.peak_torque_Nm, m.max_speed_rad_per_s, 0.0), gear_ratio=1.0
        )
        for w in (-5.0, 0.0, 3.0, 12.0):
            assert np.allclose(m.torque_limits(w), ref.torque_limits(w), rtol=1e-12, atol=1e-9)
        assert np.allclose(m.torque_speed_line(), ref.torque_speed_line(), rtol=1e-12)
        assert m.stall_torque_Nm == pytest.approx(ref.stall_torque_Nm, rel=1e-12)
        # what the optimiser's actuator lines read from the motor model
        kt, r = m.motor.torque_constant_Nm_per_A, m.motor.terminal_resistance_ohm
        assert kt * m.voltage_V / r == pytest.approx(m.torque_speed_line()[0], rel=1e-12)
        capped = torque_limited(m, 100.0)
        ref_capped = torque_limited(ref, 100.0)
        assert capped.current_limit_A == pytest.approx(ref_capped.current_limit_A, rel=1e-12)
    rebuilt = torque_generators_from_summary({"actuators": actuator_record(acts)})
    for w in (-5.0, 0.0, 3.0):
        got, want = rebuilt.torque_limits(np.full(3, w)), acts.torque_limits(np.full(3, w))
        assert np.allclose(got, want, rtol=1e-12, atol=0)


def test_muscle_numbers_are_bit_identical_to_the_1V_motor_they_replace():
    """Results recorded with the 1 V DC-motor representation must not move."""
    m = MuscleTorqueGenerator("hip", peak_torque_Nm=439.111674666, max_speed_rad_per_s=9.02335)
    ref = Actuator(motor=DCMotor("hip", 1.0, 439.111674666, 9.02335, 0.0), gear_ratio=1.0)
    w = np.linspace(-20, 20, 41)
    for got, want in zip(m.torque_limits(w), ref.torque_limits(w), strict=True):
        assert np.array_equal(got, want)
    assert m.torque_speed_line() == ref.torque_speed_line()
    assert m.stall_torque_Nm == ref.stall_torque_Nm
    capped, ref_capped = torque_limited(m, 200.0), torque_limited(ref, 200.0)
    for got, want in zip(capped.torque_limits(w), ref_capped.torque_limits(w), strict=True):
        assert np.array_equal(got, want)


def _soleus(**kw):
    from jumpctl.model.actuators import HillTorqueGenerator

    base = dict(
        name="test",
        max_force_N=8000.0,
        moment_arm_m=0.05,
        optimal_fibre_length_m=0.04,
        max_shortening_speed_lopt_per_s=6.0,
        curvature=5.0,
        eccentric_plateau=1.5,
        activation_time_constant_s=0.01,
    )
    base.update(kw)
    return HillTorqueGenerator(**base)


def test_hill_torque_velocity_against_its_closed_form():
    from jumpctl.model.actuators import hill_force_velocity

    m = _soleus()
    assert m.isometric_torque_Nm == pytest.approx(400.0)
    assert m.max_speed_rad_per_s == pytest.approx(6 * 0.04 / 0.05)
    w_max = m.max_speed_rad_per_s
    assert m.max_torque_Nm(0.0, 1.0) == pytest.approx(400.0, rel=1e-12)  # isometric, a ≈ 1
    assert m.max_torque_Nm(w_max, 1.0) == pytest.approx(0.0, abs=1e-12)  # max shortening
    assert m.max_torque_Nm(2 * w_max, 1.0) == 0.0  # faster: nothing
    # concentric: (1 − w)/(1 + K w), by hand at w = 1/2 with K = 5: 0.5/3.5
    assert hill_force_velocity(0.5, 5.0, 1.5) == pytest.approx(1 / 7, rel=1e-12)
    # eccentric: N − (N − 1)(1 + w)/(1 − 7.56 K w); w = −1: 1.5 − 0 = 1.5 exactly
    assert hill_force_velocity(-1.0, 5.0, 1.5) == pytest.approx(1.5, rel=1e-12)
    assert hill_force_velocity(-0.1, 5.0, 1.5) == pytest.approx(1.5 - 0.5 * 0.9 / 4.78)
    # continuous at 0, bounded by N + (N − 1)/(7.56 K) when lengthening fast
    eps = 1e-9
    assert hill_force_velocity(eps, 5.0, 1.5) == pytest.approx(1.0, abs=1e-7)
    assert hill_force_velocity(-eps, 5.0, 1.5) == pytest.approx(1.0, abs=1e-7)
    assert hill_force_velocity(-1e6, 5.0, 1.5) == pytest.approx(1.5 + 0.5 / 37.8, rel=1e-5)
    w = np.linspace(-3, 1.5, 200)
    f = hill_force_velocity(w, 5.0, 1.5)
    assert np.all(np.diff(f) <= 1e-15)  # monotone: slower shortening, more force


def test_activation_is_the_first_order_response():
    """a(t) against a numerical solution of da/dt = (1 − a)/τ, a(0) = 0."""
    from scipy.integrate import solve_ivp

    m = _soleus(activation_time_constant_s=0.025)
    ts = np.linspace(0.0, 0.2, 41)
    sol = solve_ivp(
        lambda t, a: (1.0 - a) / 0.025, (0, 0.2), [0.0], t_eval=ts, rtol=1e-10, atol=1e-12
    )
    assert np.allclose(m.activation(ts), sol.y[0], atol=1e-8)
    assert m.activation(-0.01) == 0.0 and m.activation(0.0) == 0.0
    assert m.activation(0.025) == pytest.approx(1 - math.exp(-1))
    # the torque limit scales with it
    assert m.max_torque_Nm(0.0, 0.025) == pytest.approx(400.0 * (1 - math.exp(-1)))


@pytest.mark.parametrize(
    "field, value",
    [
        ("max_force_N", 0.0),
        ("moment_arm_m", -0.05),
        ("optimal_fibre_length_m", float("nan")),
        ("max_shortening_speed_lopt_per_s", 0.0),
        ("curvature", -1.0),
        ("activation_time_constant_s", 0.0),
        ("eccentric_plateau", 0.9),
    ],
)
def test_hill_generator_bad_parameters(field, value):
    with pytest.raises(ParameterError, match=field):
        _soleus(**{field: value})
