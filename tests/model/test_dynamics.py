import numpy as np
import pinocchio as pin
import pytest

from jumpctl.model.dynamics import com_state, ground_wrench, terms
from jumpctl.model.leg import Contact, LegModel
from jumpctl.sim.plant import Plant

CONTACTS = (Contact.FLAT_FOOT, Contact.TOE_PIVOT, Contact.FLIGHT)


def random_state(leg: LegModel, contact: Contact, rng):
    n = leg.models[contact].nq
    q = rng.uniform(-0.8, 0.8, n)
    v = rng.uniform(-3, 3, n)
    return q, v


@pytest.mark.parametrize("contact", CONTACTS)
def test_H_symmetric_positive_definite_and_terms_match_rnea(leg, contact, rng):
    m, d = leg.models[contact], leg.datas[contact]
    for _ in range(20):
        q, v = random_state(leg, contact, rng)
        t = terms(m, d, q, v)
        assert np.allclose(t.H, t.H.T, atol=1e-14)
        assert np.linalg.eigvalsh(t.H).min() > 0
        a = rng.normal(size=m.nv)
        # independent reference: RNEA with the same (q, v, a)
        assert np.allclose(t.H @ a + t.C + t.g, pin.rnea(m, d, q, v, a), atol=1e-10)
        assert np.allclose(t.g, pin.rnea(m, d, q, np.zeros(m.nv), np.zeros(m.nv)), atol=1e-12)


def test_contact_models_are_consistent(leg, rng):
    """Stance inertia matrices are sub-blocks of the air model's (same URDF, same physics)."""
    air, da = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    for _ in range(10):
        q6 = rng.uniform(-0.8, 0.8, 6)
        H6 = terms(air, da, q6, np.zeros(6)).H
        H4 = terms(
            leg.models[Contact.TOE_PIVOT], leg.datas[Contact.TOE_PIVOT], q6[2:], np.zeros(4)
        ).H
        assert np.allclose(H4, H6[2:, 2:], atol=1e-12)
        q6[2] = 0.0
        H6 = terms(air, da, q6, np.zeros(6)).H
        H3 = terms(
            leg.models[Contact.FLAT_FOOT], leg.datas[Contact.FLAT_FOOT], q6[3:], np.zeros(3)
        ).H
        assert np.allclose(H3, H6[3:, 3:], atol=1e-12)


def total_energy(leg, contact, q, v, toe_z=0.0):
    m, d = leg.models[contact], leg.datas[contact]
    H = terms(m, d, q, v).H
    kinetic = 0.5 * v @ H @ v
    com = pin.centerOfMass(m, d, q)
    return kinetic + leg.mass_kg * leg.gravity_mps2 * (com[2] + toe_z)


@pytest.mark.parametrize("contact", [Contact.FLIGHT, Contact.TOE_PIVOT])
def test_energy_conserved_without_torque_or_link(leg, contact):
    plant = Plant(leg, None)
    if contact == Contact.FLIGHT:
        q = np.array([0.0, 0.5, 0.3, 0.2, 0.6, 0.4])
        v = np.array([0.2, 1.5, 1.0, -2.0, 3.0, -1.0])
    else:
        q = np.array([0.3, 0.2, 0.6, 0.4])
        v = np.array([0.5, -1.0, 1.0, -0.5])
    e0 = total_energy(leg, contact, q, v)
    h, steps = 1e-3 / 4, 4000  # 1 s at the simulation's default 4 kHz RK4
    worst = 0.0
    for _ in range(100):
        q, v = plant.rk4(contact, q, v, np.zeros(3), h, steps // 100)
        worst = max(worst, abs(total_energy(leg, contact, q, v) - e0))
    assert worst / abs(e0) < 1e-6


def test_ground_force_equals_mass_times_com_acceleration(leg, rng):
    """Newton for the whole body: F = m (a_COM - g), with a_COM from Pinocchio's COM kinematics."""
    for contact in (Contact.FLAT_FOOT, Contact.TOE_PIVOT):
        m, d = leg.models[contact], leg.datas[contact]
        for _ in range(10):
            q, v = random_state(leg, contact, rng)
            tau = rng.uniform(-20, 20, 3)
            f = np.zeros(m.nv)
            f[leg.n_base(contact) :] = tau
            a = pin.aba(m, d, q, v, f)
            w = ground_wrench(leg, contact, q, v, a, np.zeros(2))
            q6, v6 = leg.to_air(contact, q, v, np.zeros(2))
            _, a6 = leg.to_air(contact, q, a, np.zeros(2))
            air, da = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
            pin.centerOfMass(air, da, q6, v6, a6)
            acom = da.acom[0][[0, 2]]
            expected = leg.mass_kg * (acom - np.array([0.0, -leg.gravity_mps2]))
            assert np.allclose(w.force_N, expected, atol=1e-9)
            if contact == Contact.TOE_PIVOT:
                assert abs(w.moment_toe_Nm) < 1e-9  # the passive hinge transmits no moment


def test_com_state_matches_finite_differences(leg, rng):
    m, d = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    q, v = random_state(leg, Contact.FLIGHT, rng)
    com, vcom, J, _ = com_state(m, d, q, v)
    eps = 1e-7
    num = (pin.centerOfMass(m, d, q + eps * v) - pin.centerOfMass(m, d, q - eps * v)) / (2 * eps)
    assert np.allclose(vcom, num, atol=1e-7)
    assert np.allclose(J @ v, vcom, atol=1e-12)
