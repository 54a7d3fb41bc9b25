import math

import numpy as np
import pinocchio as pin
import pytest

from jumpctl.control.base import ControlOutput, Mode
from jumpctl.control.squat_jump import JumpControllerParams
from jumpctl.exceptions import ParameterError
from jumpctl.io.results import load_result, write_result
from jumpctl.model.dynamics import ground_wrench
from jumpctl.model.leg import Contact
from jumpctl.model.link import Activation
from jumpctl.sim.robot import SimulationConfig, simulate, simulate_with_controller


@pytest.fixture(scope="module")
def runs(leg):
    with_link = simulate(SimulationConfig(), leg)
    without = simulate(SimulationConfig(link=None), leg)
    return {"link": with_link, "nolink": without}


@pytest.fixture(scope="module")
def hurried(leg):
    """A push-off too short for the motors: they saturate."""
    cfg = SimulationConfig(link=None, controller=JumpControllerParams(push_duration_s=0.06))
    return simulate(cfg, leg)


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


def _force_at_period_end(leg, a, k):
    """Ground force just before tick k + 1: the state there, still under tick k's torques."""
    c = Contact(int(a["phase"][k]))
    q, v, toe = leg.from_air(c, a["q"][k + 1], a["v"][k + 1])
    nb = leg.n_base(c)
    link = np.zeros(leg.models[c].nv)
    link[nb:] = a["link_generalized_force_Nm"][k + 1]
    gen = np.concatenate([np.zeros(nb), a["tau"][k]]) + link
    acc = pin.aba(leg.models[c], leg.models[c].createData(), q, v, gen)
    return ground_wrench(leg, c, q, v, acc, toe, link).force_N


@pytest.mark.parametrize("which", ["link", "nolink"])
def test_ground_impulse_equals_momentum_change(leg, runs, which):
    """Impulse–momentum over the stance: ∫F dt = m Δv_COM + m g t.

    The torques are held over each 1 ms period, so the sampled force jumps at every tick: a
    trapezoid over the logged samples alone errs by ~dt/2 per jump (≈ 0.01 N·s in x, more than
    the x impulse of ≈ 0.007 N·s itself). Each period is therefore integrated by the trapezoid
    between its start sample and the force just before the next tick under the same torques
    (recomputed with Pinocchio). What remains is the trapezoid rule's O(dt² f'') error within
    the periods, measured ≈ 5e-4 N·s in x and ≈ 2e-3 N·s in z; the tolerances are 2× and 3×
    that (14 % of the x impulse, 4e-4 of the z impulse).
    """
    s, a = runs[which].summary, runs[which].arrays
    stance = a["phase"] <= Contact.TOE_PIVOT
    n = int(np.flatnonzero(stance)[-1]) + 1  # first flight sample
    t, f, vc = a["t"][: n + 1], a["grf"][: n + 1], a["com_velocity"][: n + 1]
    f_end = np.array([_force_at_period_end(leg, a, k) for k in range(n)])
    impulse = np.sum(0.5 * (f[:-1] + f_end) * np.diff(t)[:, None], axis=0)
    m, g = s["mass_kg"], s["gravity_mps2"]
    expected = m * (vc[-1] - vc[0]) + m * np.array([0.0, g]) * (t[-1] - t[0])
    assert abs(expected[0]) > 5e-3  # the x impulse is not zero: the tolerance below is tight
    assert abs(impulse[0] - expected[0]) < 1e-3
    assert abs(impulse[1] - expected[1]) < 5e-3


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


def test_torques_within_the_datasheet_envelope(runs, hurried):
    """RE 40 + 1:8 by hand: |τ| ≤ 20 N·m and τ within 20 (±1 − ω/ω₀), ω₀ = 7580 rpm / 8."""
    w0 = 7580 * 2 * math.pi / 60 / 8
    saturated = 0
    for r in (*runs.values(), hurried):
        a = r.arrays
        w, tau = a["v"][:, 3:], a["tau"]
        hi = np.minimum(20.0, 20.0 * (1 - w / w0))
        lo = np.maximum(-20.0, -20.0 * (1 + w / w0))
        assert np.all(tau <= hi + 1e-9) and np.all(tau >= lo - 1e-9)
        # where the simulator reports saturation, the torque sits on the envelope
        sat = a["saturated"]
        on_edge = np.isclose(tau, hi, atol=1e-9) | np.isclose(tau, lo, atol=1e-9)
        assert np.all(on_edge[sat])
        saturated += int(sat.sum())
    assert saturated > 0  # the envelope was reached, so the check above means something


def test_landing_impact_stops_the_contact_point(runs):
    a = runs["nolink"].arrays
    assert np.allclose(a["v"][-1][:2], 0.0, atol=1e-10)  # toe landed first: eq. (19)


def test_activation_after_takeoff_is_rejected(leg):
    with pytest.raises(ParameterError, match="activation_time_s"):
        simulate(SimulationConfig(activation=Activation(time_s=1.5, knee_angle_rad=None)), leg)


@pytest.mark.parametrize("which", ["link", "nolink", "hurried"])
def test_friction_and_cop_recomputed_from_the_result_files(leg, runs, hurried, which, tmp_path):
    """Max |Fx|/Fz and the COP's excursion beyond the foot, from trajectory.npz and the URDF."""
    r = hurried if which == "hurried" else runs[which]
    write_result(tmp_path, r.summary, r.arrays)
    summary, _ = load_result(tmp_path)
    with np.load(tmp_path / "trajectory.npz") as z:
        phase, grf, cop, q = z["phase"], z["grf"], z["cop_x_m"], z["q"]
    loaded = (phase <= Contact.TOE_PIVOT) & (grf[:, 1] > 0.05 * leg.mass_kg * leg.gravity_mps2)
    ratio = np.abs(grf[loaded, 0]) / grf[loaded, 1]
    assert summary["max_friction_ratio"] == pytest.approx(ratio.max(), rel=1e-12)
    assert summary["friction_cone_violated"] == bool(ratio.max() > 0.8)
    # the support of the flat foot: heel and toe frames of the URDF at each logged posture
    air = leg.models[Contact.FLIGHT]
    d = air.createData()
    flat = np.flatnonzero(loaded & (phase == Contact.FLAT_FOOT))
    outside = []
    for k in flat:
        pin.framesForwardKinematics(air, d, q[k])
        heel_x = d.oMf[leg.frames[Contact.FLIGHT].heel].translation[0]
        toe_x = d.oMf[leg.frames[Contact.FLIGHT].toe].translation[0]
        outside.append(max(heel_x - cop[k], cop[k] - toe_x, 0.0))
    assert summary["max_cop_outside_support_m"] == pytest.approx(max(outside), abs=1e-12)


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


class _FlatFootKick:
    """A contact-dependent law: plantarflexion on the flat foot (it would lift the heel), nothing
    on the toe (the heel would drop back)."""

    def step(self, contact, q, v, known_force, time_s):
        tau = np.array([-12.0, 0.0, 0.0]) if contact == Contact.FLAT_FOOT else np.zeros(3)
        return ControlOutput(tau, Mode.PUSH, float("nan"))


def test_push_off_with_a_contact_dependent_law_does_not_tap_the_heel(leg):
    """The heel-off event checks the toe-pivot law (before: 200 heel strikes in 200 ticks)."""
    r = simulate_with_controller(SimulationConfig(link=None, max_time_s=0.2), leg, _FlatFootKick())
    s, a = r.summary, r.arrays
    assert s["heel_strikes"] == 0 and s["heel_off_time_s"] is None
    assert np.all(a["phase"] == Contact.FLAT_FOOT)
    # the toe-pivot law's torques act on the flat foot
    assert np.all(a["tau"] == 0.0) and np.all(a["tau_cmd"] == 0.0)
