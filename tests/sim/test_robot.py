import math

import numpy as np
import pytest

from jumpctl.exceptions import ParameterError
from jumpctl.model.actuators import ActuatorSet
from jumpctl.model.leg import Contact
from jumpctl.model.link import Activation
from jumpctl.sim.robot import SimulationConfig, simulate


@pytest.fixture(scope="module")
def runs(leg):
    with_link = simulate(SimulationConfig(), leg)
    without = simulate(SimulationConfig(link=None), leg)
    return {"link": with_link, "nolink": without}


@pytest.mark.parametrize("which", ["link", "nolink"])
def test_jump_takes_off_and_lands(runs, which):
    r = runs[which]
    s, a = r.summary, r.arrays
    assert s["took_off"] and s["landing_time_s"] > s["takeoff_time_s"] > 0
    phases = a["phase"]
    assert phases[0] == Contact.FLAT_FOOT and phases[-1] == Contact.LANDED
    # phases only move forward (no heel strike in the default jump)
    assert np.all(np.diff(phases) >= 0)
    assert s["jump_height_m"] > 0


@pytest.mark.parametrize("which", ["link", "nolink"])
def test_ballistic_apex(runs, which):
    s = runs[which].summary
    z, vz = s["takeoff_com_height_m"], s["takeoff_com_velocity_mps"][1]
    assert s["com_apex_sampled_m"] == pytest.approx(z + vz**2 / (2 * s["gravity_mps2"]), abs=1e-4)


@pytest.mark.parametrize("which", ["link", "nolink"])
def test_ground_impulse_equals_momentum_change(runs, which):
    """Impulse–momentum over the stance: ∫F dt = m Δv_COM + m g t (trapezoid rule, 1 ms)."""
    s, a = runs[which].summary, runs[which].arrays
    stance = a["phase"] <= Contact.TOE_PIVOT
    n = int(np.flatnonzero(stance)[-1]) + 1  # first flight sample
    t, f, vc = a["t"][: n + 1], a["grf"][: n + 1], a["com_velocity"][: n + 1]
    impulse = np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)[:, None], axis=0)
    m, g = s["mass_kg"], s["gravity_mps2"]
    expected = m * (vc[-1] - vc[0]) + m * np.array([0.0, g]) * (t[-1] - t[0])
    assert impulse[1] == pytest.approx(expected[1], rel=0.01)
    assert abs(impulse[0] - expected[0]) < 0.01 * abs(expected[1])


def test_state_continuous_across_phase_switches(runs):
    a = runs["link"].arrays
    switches = np.flatnonzero(np.diff(a["phase"]) != 0)
    assert len(switches) >= 2
    for i in switches[:-1]:  # the last switch is the landing impact (velocity jumps there)
        dt = a["t"][i + 1] - a["t"][i]
        # position: one integration step, second order small
        assert np.all(np.abs(a["q"][i + 1] - a["q"][i] - a["v"][i] * dt) < 5e-3)
        # velocity: no jump larger than the ordinary steps just before the switch
        dv = np.abs(a["v"][i + 1] - a["v"][i])
        typical = np.abs(np.diff(a["v"][i - 5 : i + 1], axis=0)).max(axis=0)
        assert np.all(dv <= 3 * typical + 1e-6)


def test_link_released_at_takeoff_and_tension_only(runs):
    a = runs["link"].arrays
    assert np.all(a["link_force_N"] >= 0)
    assert np.all(a["link_force_N"][a["phase"] >= Contact.FLIGHT] == 0)
    assert a["link_force_N"].max() > 0


def test_torques_within_actuator_limits(runs):
    acts = ActuatorSet()
    for r in runs.values():
        a = r.arrays
        for tau, v in zip(a["tau"], a["v"], strict=True):
            lo, hi = acts.torque_limits(v[3:])
            assert np.all(tau >= lo - 1e-9) and np.all(tau <= hi + 1e-9)


def test_landing_impact_stops_the_contact_point(runs):
    a = runs["nolink"].arrays
    assert np.allclose(a["v"][-1][:2], 0.0, atol=1e-10)  # toe landed first: eq. (19)


def test_activation_after_takeoff_is_rejected(leg):
    with pytest.raises(ParameterError, match="activation_time_s"):
        simulate(SimulationConfig(activation=Activation(time_s=1.5, knee_angle_rad=None)), leg)


def test_friction_and_cop_reported(runs):
    s = runs["link"].summary
    assert "friction_cone_violated" in s and s["max_friction_ratio"] >= 0
    assert s["max_cop_outside_support_m"] >= 0


def test_bad_config_values():
    with pytest.raises(ParameterError, match="control_rate_Hz"):
        SimulationConfig(control_rate_Hz=100.0)
    with pytest.raises(ParameterError, match="activation"):
        Activation(time_s=0.1, knee_angle_rad=math.radians(30))


def test_push_duration_is_the_shortest_feasible(leg, runs):
    s = runs["nolink"].summary
    T = s["push_duration_s"]
    trials = s["push_duration_search"]["trials"]
    at_T = [t for t in trials if t["push_duration_s"] == T]
    assert at_T and all(t["feasible"] for t in at_T)
    # every shorter trial was infeasible, and one lies within the bisection tolerance below T
    shorter = [t for t in trials if t["push_duration_s"] < T]
    assert shorter and not any(t["feasible"] for t in shorter)
    assert max(t["push_duration_s"] for t in shorter) > T - 0.0021
    # in the returned plan the actuators are never asked for more than they have (2 % slack)
    assert s["max_torque_shortfall_push_off_Nm"] <= 0.02 * 20.0


def test_too_weak_motors_are_reported(leg):
    from jumpctl.model.actuators import default_actuators

    acts = default_actuators(torque_limit_Nm=3.0)
    with pytest.raises(ParameterError, match="stall torques"):
        simulate(SimulationConfig(link=None, actuators=acts))
