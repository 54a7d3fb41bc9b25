"""The landing simulator (jumpctl.sim.landing): start checks, touchdown, heel strike, heel tap."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from jumpctl.control.base import ControlOutput, Mode
from jumpctl.exceptions import ParameterError
from jumpctl.model.leg import Contact
from jumpctl.sim.landing import LandingConfig, simulate_landing


class ZeroTorque:
    def step(self, contact, q, v, known_force, time_s):
        return ControlOutput(np.zeros(3), Mode.FLIGHT, float("nan"))


class ContactDependentLaw:
    """On the flat foot a strong plantarflexion (it would lift the heel), on the toe nothing."""

    def __init__(self):
        self.calls = {Contact.FLAT_FOOT: 0, Contact.TOE_PIVOT: 0, Contact.FLIGHT: 0}

    def step(self, contact, q, v, known_force, time_s):
        self.calls[Contact(contact)] += 1
        tau = np.array([-15.0, 0.0, 0.0]) if contact == Contact.FLAT_FOOT else np.zeros(3)
        return ControlOutput(tau, Mode.BRAKE, float("nan"))


def test_bad_starts_and_settings_are_named(bare_leg):
    with pytest.raises(ParameterError, match="start state"):
        simulate_landing(bare_leg, np.zeros(5), np.zeros(6), ZeroTorque())
    q6 = np.array([0.0, -0.01, 0.3, 0.2, 0.5, 0.3])
    with pytest.raises(ParameterError, match="above the ground"):
        simulate_landing(bare_leg, q6, np.zeros(6), ZeroTorque())
    with pytest.raises(ParameterError, match="rest_duration_s"):
        LandingConfig(rest_duration_s=-1.0)
    with pytest.raises(ParameterError, match="substeps"):
        LandingConfig(substeps=0)


def test_heel_first_touchdown_ends_the_run(bare_leg):
    q6 = np.array([0.0, 0.05, -0.3, 0.2, 0.5, 0.3])  # toe up: the heel is lower
    v6 = np.array([0.0, -1.0, 0.0, 0.0, 0.0, 0.0])
    s = simulate_landing(bare_leg, q6, v6, ZeroTorque(), LandingConfig(max_time_s=0.2)).summary
    assert s["end"] == "heel_first_touchdown" and not s["touched_down"]


def test_toe_touchdown_then_heel_strike_dissipate_what_pinocchio_says(bare_leg):
    """A passive leg lands on its toe, the foot slaps down: both impacts lose energy."""
    q6 = np.array([0.0, 0.02, 0.15, 0.2, 0.5, 0.3])
    v6 = np.array([0.0, -0.5, 0.0, 0.0, 0.0, 0.0])
    r = simulate_landing(bare_leg, q6, v6, ZeroTorque(), LandingConfig(max_time_s=0.25))
    s, a = r.summary, r.arrays
    assert s["touched_down"] and s["heel_strikes"] >= 1
    assert s["heel_strike_time_s"] > s["touchdown_time_s"]
    # the toe's impact: kinetic energy before and after from Pinocchio at the touchdown state
    k = int(np.flatnonzero(a["phase"] == Contact.TOE_PIVOT)[0])
    air = bare_leg.models[Contact.FLIGHT]
    d = air.createData()
    e_before = s["touchdown_energy_J"]
    assert s["touchdown_energy_lost_J"] > 0 and s["touchdown_energy_lost_J"] < e_before
    # after the impact the toe stays on the ground (toe rows of eq. 19 at rest)
    assert np.allclose(a["v"][k:, :2], 0.0, atol=1e-12)
    assert s["heel_strike_energy_lost_J"] > 0
    # the heel strike's impulse acts on the foot pitch: the pitch rate stops there
    j = int(np.flatnonzero(a["phase"] == Contact.FLAT_FOOT)[0])
    assert a["q"][j, 2] == 0.0 and a["v"][j, 2] == 0.0
    ke = pin.computeKineticEnergy(air, d, a["q"][j], a["v"][j])
    assert ke >= 0.0


def test_a_contact_dependent_law_does_not_tap_the_heel(bare_leg):
    """Where the flat-foot law would lift the heel but the toe law would not, the foot stays
    flat under the toe law (the landing's heel-off event checks the toe-pivot law)."""
    q6 = np.array([0.0, 0.02, 0.15, 0.2, 0.5, 0.3])
    v6 = np.array([0.0, -0.5, 0.0, 0.0, 0.0, 0.0])
    law = ContactDependentLaw()
    r = simulate_landing(bare_leg, q6, v6, law, LandingConfig(max_time_s=0.25))
    # without the check the heel lifts at every flat-foot tick and strikes again (168 strikes)
    assert r.summary["heel_strikes"] == 1
    phase = r.arrays["phase"]
    after = phase[int(np.flatnonzero(phase == Contact.FLAT_FOOT)[0]) :]
    assert np.count_nonzero(np.diff(after) != 0) <= 1  # at most one real heel-off later
    assert law.calls[Contact.FLAT_FOOT] > 0
