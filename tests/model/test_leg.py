"""The leg's three contact models from one URDF: frames, limits, coordinate maps, bad files."""

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from jumpctl.exceptions import ModelError, ParameterError
from jumpctl.model.description import ROBOT, build_urdf_xml
from jumpctl.model.leg import Contact, LegModel

CONTACTS = (Contact.FLAT_FOOT, Contact.TOE_PIVOT, Contact.FLIGHT)


def random_state(leg, contact, rng):
    n = leg.models[contact].nq
    return rng.uniform(-0.8, 0.8, n), rng.uniform(-3, 3, n)


def test_frames_present(bare_leg):
    for c in (Contact.FLAT_FOOT, Contact.TOE_PIVOT, Contact.FLIGHT):
        m = bare_leg.models[c]
        for f in ("toe", "heel", "ankle", "knee", "hip", "insertion_B", "insertion_C"):
            assert m.existFrame(f)


def test_knee_does_not_hyperextend(bare_leg):
    assert bare_leg.lower_limits_rad[1] == 0.0


def test_missing_and_malformed_urdf(tmp_path: Path):
    with pytest.raises(ModelError, match="not found"):
        LegModel(tmp_path / "nope.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ModelError):
        LegModel(bad)
    no_frame = tmp_path / "noframe.urdf"
    no_frame.write_text(
        build_urdf_xml(ROBOT)
        .replace('name="insertion_C"', 'name="other"')
        .replace('link="insertion_C"', 'link="other"')
    )
    with pytest.raises(ModelError, match="insertion_C"):
        LegModel(no_frame)


def test_coordinate_maps_round_trip(leg, rng):
    for c in CONTACTS:
        q, v = random_state(leg, c, rng)
        toe = np.array([0.3, 0.0]) if c != Contact.FLIGHT else q[:2]
        q6, v6 = leg.to_air(c, q, v, toe)
        q2, v2, toe2 = leg.from_air(c, q6, v6)
        assert np.allclose(q2, q) and np.allclose(v2, v) and np.allclose(toe2, toe)


def test_trunk_pitch_is_the_trunk_frame_rotation(bare_leg, rng):
    """trunk_pitch(q) against the trunk frame's world rotation about y (relative to q = 0)."""
    for c in CONTACTS:
        m = bare_leg.models[c]
        d = m.createData()
        fid = m.getFrameId("trunk")
        pin.framesForwardKinematics(m, d, pin.neutral(m))
        R0 = d.oMf[fid].rotation.copy()
        for _ in range(5):
            q, _ = random_state(bare_leg, c, rng)
            pin.framesForwardKinematics(m, d, q)
            R = d.oMf[fid].rotation @ R0.T
            assert bare_leg.trunk_pitch(c, q) == pytest.approx(
                math.atan2(R[0, 2], R[0, 0]), abs=1e-12
            )
            assert np.array_equal(bare_leg.joint_angles(c, q), q[bare_leg.n_base(c) :])


def test_armature_enters_the_inertia_matrix_and_is_validated(bare_leg):
    leg = LegModel(armature_kg_m2={"knee": 0.01})
    for c in CONTACTS:
        q = np.full(bare_leg.models[c].nq, 0.3)
        H0 = pin.crba(bare_leg.models[c], bare_leg.models[c].createData(), q)
        H1 = pin.crba(leg.models[c], leg.models[c].createData(), q)
        k = bare_leg.n_base(c) + 1
        diff = np.triu(H1 - H0)
        assert diff[k, k] == pytest.approx(0.01, abs=1e-15)
        diff[k, k] = 0.0
        assert np.allclose(diff, 0.0, atol=1e-15)
    with pytest.raises(ParameterError, match="armature_kg_m2"):
        LegModel(armature_kg_m2={"toe": 0.01})
    with pytest.raises(ParameterError, match="knee"):
        LegModel(armature_kg_m2={"knee": -1.0})
