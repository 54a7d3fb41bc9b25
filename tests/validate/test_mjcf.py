"""The generated MJCF against Pinocchio's flight model of the same URDF (independent engine)."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from jumpctl.exceptions import ModelError
from jumpctl.model.actuators import ActuatorSet
from jumpctl.model.human import HumanSubject, write_human_urdf
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.link import LinkParams, link_state
from jumpctl.validate.mjcf import ContactSettings, build_mjcf, load_mjcf


@pytest.fixture(scope="module")
def human_urdf(tmp_path_factory):
    return write_human_urdf(tmp_path_factory.mktemp("h") / "human.urdf", HumanSubject(1.7, 65.0))


def _models(urdf, armature):
    leg = LegModel(urdf, armature_kg_m2=armature)
    m = load_mjcf(leg.urdf_path, armature, gravity_mps2=leg.gravity_mps2)
    return leg, m, mujoco.MjData(m)


@pytest.mark.parametrize("which", ["robot", "human"])
def test_mass_matrix_bias_and_com_equal_pinocchio(which, human_urdf, rng):
    urdf, arm = (None, ActuatorSet().armature()) if which == "robot" else (human_urdf, {})
    leg, m, d = _models(urdf, arm)
    pm, pd = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    assert m.nq == m.nv == 6
    assert np.sum(m.body_mass) == pytest.approx(leg.mass_kg, abs=1e-12)
    for _ in range(25):
        q, v = rng.uniform(-1.2, 1.2, 6), rng.uniform(-4, 4, 6)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        M = np.zeros((6, 6))
        mujoco.mj_fullM(m, d, M)
        Mp = pin.crba(pm, pd, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        np.testing.assert_allclose(M, Mp, rtol=0, atol=1e-9)
        np.testing.assert_allclose(d.qfrc_bias, pin.rnea(pm, pd, q, v, np.zeros(6)), atol=1e-9)
        np.testing.assert_allclose(d.subtree_com[1], pin.centerOfMass(pm, pd, q), atol=1e-9)


def test_link_tendon_is_the_project_link_geometry(leg, rng):
    m = load_mjcf(leg.urdf_path, ActuatorSet().armature())
    d = mujoco.MjData(m)
    pm, pd = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    fr = leg.frames[Contact.FLIGHT]
    for _ in range(10):
        q, v = rng.uniform(-1, 1, 6), rng.uniform(-3, 3, 6)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        ls = link_state(pm, pd, fr.insertion_b, fr.insertion_c, q, v, LinkParams(), None)
        assert d.ten_length[0] == pytest.approx(ls.length_m, abs=1e-12)
        assert d.ten_velocity[0] == pytest.approx(ls.rate_m_per_s, abs=1e-12)


def test_contact_spheres_touch_the_ground_at_the_project_ground_height(leg):
    cs = ContactSettings(sphere_radius_m=0.003)
    m = load_mjcf(leg.urdf_path, contact=cs)
    d = mujoco.MjData(m)
    d.qpos[1] = -1e-4  # foot flat, 0.1 mm below the project's ground
    mujoco.mj_forward(m, d)
    assert d.ncon == 2
    np.testing.assert_allclose(d.contact.dist, -1e-4, atol=1e-12)
    d.qpos[1] = 1e-4
    mujoco.mj_forward(m, d)
    assert d.ncon == 0


def test_unrepresentable_models_raise_model_error(tmp_path, leg):
    text = leg.urdf_path.read_text()
    bad = tmp_path / "prismatic.urdf"
    bad.write_text(text.replace('name="knee" type="revolute"', 'name="knee" type="prismatic"'))
    with pytest.raises(ModelError, match="prismatic.urdf.*revolute and fixed"):
        build_mjcf(bad)
    massless = tmp_path / "massless.urdf"
    massless.write_text(text.replace('<mass value="1.033" />', '<mass value="0" />'))
    with pytest.raises(ModelError, match="massless.urdf: MuJoCo cannot represent"):
        load_mjcf(massless)
