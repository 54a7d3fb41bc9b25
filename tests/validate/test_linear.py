"""The project's open-loop linearisation against perturbed re-simulations of its own plant."""

import numpy as np
import pytest

from jumpctl.io.results import write_result
from jumpctl.model.leg import Contact, LegModel
from jumpctl.sim.plant import Plant
from jumpctl.validate.linear import (
    SUBSTEPS,
    _rest_length_m,
    open_loop_linearisation,
    state_transition,
)
from jumpctl.validate.recording import load_recording


def _resimulated_columns(rec, leg, contact, k0, k1, eps=1e-6):
    """Joint-angle errors at ``k1`` per unit start error of each joint, by re-simulation.

    The recorded torques are held per sample and the link's rest length is measured on the
    perturbed state at the activation, as both replays do.
    """
    t, A = rec.t_s, rec.arrays
    plant = Plant(leg, rec.link)
    rest = _rest_length_m(rec)
    k_act = None if rest is None else int(np.searchsorted(t, rec.activation_time_s - 1e-9))

    def run(dq):
        q, v, _ = leg.from_air(contact, A["q"][k0], A["v"][k0])
        q = q.copy()
        q[leg.n_base(contact) :] += dq
        plant.rest_length_m = rest if (k_act is not None and k_act < k0) else None
        for k in range(k0, k1):
            if k == k_act:
                plant.rest_length_m = plant.link_state(contact, q, v).length_m
            h = (t[k + 1] - t[k]) / SUBSTEPS
            q, v = plant.rk4(contact, q, v, A["tau"][k], h, SUBSTEPS)
        return q

    q0 = run(np.zeros(3))
    cols = []
    for j in range(3):
        e = np.zeros(3)
        e[j] = eps
        cols.append((run(e) - q0) / eps)
    return q0, np.array(cols).T


@pytest.mark.parametrize("link", [True, False], ids=["link", "no_link"])
def test_state_transition_predicts_a_perturbed_open_loop_run(tmp_path, link):
    """Φ of the toe stance (link engaged in it, or none) against finite-difference runs."""
    from jumpctl.sim.robot import SimulationConfig, simulate

    r = simulate() if link else simulate(SimulationConfig(link=None))
    write_result(tmp_path, r.summary, r.arrays)
    rec = load_recording(tmp_path)
    leg = LegModel(rec.urdf_path, armature_kg_m2=rec.armature_kg_m2)
    toe = np.flatnonzero(rec.arrays["phase"] == int(Contact.TOE_PIVOT))
    k0, k1 = int(toe[0]), int(toe[-1]) + 1
    if link:
        assert k0 < np.searchsorted(rec.t_s, rec.activation_time_s) < k1  # engages inside
    q0, cols = _resimulated_columns(rec, leg, Contact.TOE_PIVOT, k0, k1)
    # the unperturbed open-loop re-simulation is the recording (the same plant, same torques)
    q_rec, _, _ = leg.from_air(Contact.TOE_PIVOT, rec.arrays["q"][k1], rec.arrays["v"][k1])
    assert np.abs(q0 - q_rec).max() < 1e-9
    Phi, rates = state_transition(rec, leg, Contact.TOE_PIVOT, k0, k1)
    lin = Phi[:4, 1:4]
    # measured: within 1.2 % of the largest entry (link 2.4, no link 2.9; the default
    # optimum, 0.25 s on the toe: 108.5, within 1 %)
    assert np.abs(lin - cols).max() < 0.03 * np.abs(cols).max()
    assert len(rates) == k1 - k0 and min(rates) > 0  # a torque-driven stance is unstable


def test_linearisation_of_a_whole_stance(jump_result_dir):
    """Flat foot then toe, chained at the heel-off; the numbers a user reads."""
    rec = load_recording(jump_result_dir)
    leg = LegModel(rec.urdf_path, armature_kg_m2=rec.armature_kg_m2)
    lin = open_loop_linearisation(rec, leg)
    assert [p["contact"] for p in lin["phases"]] == ["flat_foot", "toe_pivot"]
    assert lin["phases"][0]["start_s"] == 0.0
    assert lin["phases"][1]["start_s"] == lin["phases"][0]["end_s"]
    assert lin["stance_duration_s"] == pytest.approx(lin["phases"][1]["end_s"])
    for p in lin["phases"]:
        assert p["e_folding_time_s"] == pytest.approx(1.0 / p["max_rate_per_s_median"])
        assert p["max_rate_per_s_max"] >= p["max_rate_per_s_median"] > 0
    assert lin["stance_growth"] >= lin["stance_growth_per_joint"] > 1.0


def test_a_recording_without_a_stance_sample_to_linearise(jump_result_dir):
    """Nothing to linearise (the replay starts at the last sample): no numbers, no note."""
    import dataclasses

    from jumpctl.validate.report import linearisation_note

    rec = load_recording(jump_result_dir)
    leg = LegModel(rec.urdf_path, armature_kg_m2=rec.armature_kg_m2)
    rec = dataclasses.replace(rec, start_index=rec.t_s.size - 1)
    lin = open_loop_linearisation(rec, leg)
    assert lin["phases"] == [] and lin["stance_growth_per_joint"] is None
    assert linearisation_note(lin) is None


def test_the_note_of_a_stance_with_no_unstable_phase():
    """A median rate <= 0 has no e-folding time: the note says so instead of 'nan ms'."""
    from jumpctl.validate.report import linearisation_note

    phase = {"contact": "flat_foot", "max_rate_per_s_median": -0.5, "e_folding_time_s": None}
    lin = {"phases": [phase], "stance_growth_per_joint": 0.9, "stance_duration_s": 0.1}
    note = linearisation_note(lin)
    assert "no phase is unstable" in note and "nan" not in note
    phase |= {"max_rate_per_s_median": 20.0, "e_folding_time_s": 0.05}
    assert "unstable at 20.0 1/s" in linearisation_note(lin) and "50 ms" in linearisation_note(lin)
