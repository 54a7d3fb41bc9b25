"""The hybrid loop's events (jumpctl.sim.hybrid), each against an independent reference."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from jumpctl.control.base import ControlOutput, Mode
from jumpctl.control.squat_jump import JumpControllerParams
from jumpctl.model.dynamics import ground_wrench
from jumpctl.model.human import HumanLink
from jumpctl.model.leg import Contact
from jumpctl.model.link import Activation
from jumpctl.sim import hybrid
from jumpctl.sim.human import HumanJumpConfig, simulate_human
from jumpctl.sim.landing import LandingConfig, simulate_landing
from jumpctl.sim.plant import Plant
from jumpctl.sim.robot import SimulationConfig, simulate, simulate_with_controller

PUSH = JumpControllerParams(push_duration_s=0.25)


class ZeroTorque:
    """A controller that applies nothing (a passive leg)."""

    def step(self, contact, q, v, known_force, time_s):
        return ControlOutput(np.zeros(3), Mode.FLIGHT, float("nan"))


@pytest.fixture(scope="module")
def no_link(leg):
    return simulate(SimulationConfig(link=None, controller=PUSH), leg)


class ConstantTorque:
    """A controller that holds the same torques (ankle, knee, hip) [N·m] throughout."""

    def __init__(self, tau):
        self.tau = np.asarray(tau, float)

    def step(self, contact, q, v, known_force, time_s):
        return ControlOutput(self.tau.copy(), Mode.BRAKE, float("nan"))


def test_takeoff_tick_is_the_first_after_the_root_of_the_normal_force(leg):
    """Reference: bisection on Fz(t) under the held torques, in the period before take-off.

    Constant torques extend the leg until the normal force fades to zero continuously.
    """
    cfg = SimulationConfig(link=None, max_time_s=0.3)
    r = simulate_with_controller(cfg, leg, ConstantTorque([-3.0, -10.0, -4.0]))
    a, s = r.arrays, r.summary
    n = int(np.flatnonzero(a["phase"] <= Contact.TOE_PIVOT)[-1])  # last stance tick
    c = Contact(int(a["phase"][n]))
    q0, v0, toe = leg.from_air(c, a["q"][n], a["v"][n])
    plant, tau, dt = Plant(leg, None), a["tau"][n], 1e-3

    def fz(time_s: float) -> float:
        q, v = plant.rk4(c, q0, v0, tau, time_s / 64, 64) if time_s > 0 else (q0, v0)
        acc = plant.acceleration(c, q, v, tau)
        return float(ground_wrench(leg, c, q, v, acc, toe).force_N[1])

    lo, hi = 0.0, dt
    assert fz(lo) > 0.0 >= fz(hi)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fz(mid) > 0.0 else (lo, mid)
    root = a["t"][n] + hi
    assert a["t"][n] < root <= s["takeoff_time_s"] == pytest.approx(a["t"][n] + dt, abs=1e-12)


def test_link_activates_at_the_first_tick_the_knee_reaches_its_angle(leg, no_link):
    """Reference: the link-free run, identical before activation, scanned for the knee angle."""
    knee = no_link.arrays["q"][:, 4]
    angle = float(knee[0] - 0.3 * (knee[0] - knee.min()))  # reached while flexing
    k = int(np.flatnonzero(knee <= angle)[0])
    cfg = SimulationConfig(activation=Activation.at_knee_angle(angle), controller=PUSH)
    r = simulate(cfg, leg)
    assert r.summary["activation_time_s"] == pytest.approx(no_link.arrays["t"][k], abs=1e-12)
    a = r.arrays
    assert np.all(a["link_force_N"][:k] == 0.0) and a["link_force_N"][k + 5] > 0.0
    # rest length = |BC| at activation: the link length there, from the URDF's frames
    air = leg.models[Contact.FLIGHT]
    d = air.createData()
    pin.framesForwardKinematics(air, d, a["q"][k])
    fr = leg.frames[Contact.FLIGHT]
    bc = np.linalg.norm(d.oMf[fr.insertion_b].translation - d.oMf[fr.insertion_c].translation)
    assert a["link_length_m"][k] == pytest.approx(bc, abs=1e-12)


def test_heel_strike_reset_against_impulse_dynamics(leg, rng):
    """The event's reset: flat foot, pitch gone, joint speeds of Pinocchio's impact solution."""

    class Sc(hybrid.Scenario):
        def __init__(self):
            self.leg, self.strikes = leg, []

        def on_heel_strike(self, s, impact):
            self.strikes.append(impact)

    q4 = np.array([-1e-4, 0.3, 0.9, -0.4])
    v4 = np.array([-0.8, 0.5, -1.0, 2.0])
    sc, s = Sc(), hybrid.HybridState(0.1, Contact.TOE_PIVOT, q4, v4, np.zeros(2))
    ev = hybrid.HeelStrike()
    assert ev.guard(sc, s, None)
    flow, _ = ev.reset(sc, s, None)
    assert flow is hybrid.Flow.RECHECK and s.contact == Contact.FLAT_FOOT
    assert np.array_equal(s.q, q4[1:]) and len(sc.strikes) == 1
    air = leg.models[Contact.FLIGHT]
    q6, v6 = leg.to_air(Contact.TOE_PIVOT, q4, v4, np.zeros(2))
    d = air.createData()
    pin.computeJointJacobians(air, d, q6)
    fr = leg.frames[Contact.FLIGHT]
    J = np.vstack(
        [
            pin.getFrameJacobian(air, d, fr.toe, pin.LOCAL_WORLD_ALIGNED)[[0, 2]],
            pin.getFrameJacobian(air, d, fr.heel, pin.LOCAL_WORLD_ALIGNED)[[2]],
        ]
    )
    v_ref = pin.impulseDynamics(air, air.createData(), q6, v6, J, 0.0, 0.0)
    assert np.allclose(s.v, v_ref[3:], atol=1e-10)


def _falling_start(bare_leg, pitch: float):
    q6 = np.array([0.0, 0.05, pitch, 0.2, 0.5, 0.3])
    v6 = np.array([0.0, -1.0, 0.0, 0.0, 0.0, 0.0])
    return q6, v6


def test_touchdown_time_of_a_rigid_free_fall_is_the_closed_form(bare_leg):
    """A passive leg falling without spin keeps its shape: the toe height is z0 − v t − g t²/2."""
    q6, v6 = _falling_start(bare_leg, pitch=0.3)  # toe down
    toe_z, heel_z = hybrid.contact_point_heights(bare_leg, q6)
    assert heel_z > toe_z
    cfg = LandingConfig(max_time_s=0.06)
    s = simulate_landing(bare_leg, q6, v6, ZeroTorque(), cfg).summary
    g = bare_leg.gravity_mps2
    t_closed = (-1.0 + math.sqrt(1.0 + 2 * g * toe_z)) / g
    assert s["touchdown_time_s"] == pytest.approx(t_closed, abs=1e-9)
    # the impact: the toe's impulse is Pinocchio's, for the state the closed form gives
    q_td = q6.copy()
    q_td[1] = 0.0
    v_td = v6.copy()
    v_td[1] = -(1.0 + g * t_closed)
    air = bare_leg.models[Contact.FLIGHT]
    d = air.createData()
    pin.computeJointJacobians(air, d, q_td)
    J = pin.getFrameJacobian(air, d, bare_leg.frames[Contact.FLIGHT].toe, pin.LOCAL_WORLD_ALIGNED)
    pin.impulseDynamics(air, d, q_td, v_td, J[[0, 2]], 0.0, 0.0)
    assert s["touchdown_impulse_Ns"] == pytest.approx(d.impulse_c, rel=1e-6, abs=1e-8)


def test_link_free_flight_conserves_energy_and_is_ballistic(bare_leg):
    """Reference: energy of Pinocchio (kinetic + potential), and the COM's parabola."""
    q6 = np.array([0.0, 0.4, 0.2, 0.3, 0.6, 0.2])
    v6 = np.array([0.3, 1.5, 0.5, -1.0, 2.0, 1.0])  # joints swinging, no torques
    r = simulate_landing(bare_leg, q6, v6, ZeroTorque(), LandingConfig(max_time_s=0.15))
    a = r.arrays
    flight = np.flatnonzero(a["phase"] == Contact.FLIGHT)
    assert len(flight) > 50
    air = bare_leg.models[Contact.FLIGHT]
    d = air.createData()

    def energy(q, v):
        return pin.computeKineticEnergy(air, d, q, v) + pin.computePotentialEnergy(air, d, q)

    e = np.array([energy(a["q"][k], a["v"][k]) for k in flight])
    assert np.abs(e - e[0]).max() < 1e-8 * abs(e[0])
    t = a["t"][flight] - a["t"][flight[0]]
    c0, v0 = a["com_position"][flight[0]], a["com_velocity"][flight[0]]
    g = bare_leg.gravity_mps2
    assert np.allclose(a["com_position"][flight, 0], c0[0] + v0[0] * t, atol=1e-10)
    assert np.allclose(a["com_position"][flight, 1], c0[1] + v0[1] * t - g * t**2 / 2, atol=1e-10)


def test_human_flight_ends_at_the_ballistic_apex():
    """Reference: t_apex = t_to + ż/g and z_apex = z_to + ż²/2g (closed form)."""
    cfg = HumanJumpConfig(link=HumanLink(k_at_N_per_m=8e5))
    r = simulate_human(cfg)
    s, a = r.summary, r.arrays
    g, dt = s["gravity_mps2"], 1e-3
    vz = s["takeoff_com_velocity_mps"][1]
    t_apex = s["takeoff_time_s"] + vz / g
    assert a["t"][-1] == pytest.approx(t_apex, abs=dt)  # the first tick past the apex
    assert a["com_velocity"][-1, 1] <= 0.0 < a["com_velocity"][-2, 1]
    z_apex = s["takeoff_com_height_m"] + vz**2 / (2 * g)
    assert a["com_position"][:, 1].max() == pytest.approx(z_apex, abs=g * dt**2)
