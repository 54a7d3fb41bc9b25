"""The robot description (Table 1) and the URDF generated from it."""

import math

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from jumpctl.exceptions import ParameterError
from jumpctl.model.description import ROBOT, RobotDescription, build_urdf_xml, default_urdf_path
from jumpctl.model.leg import Contact


def test_shipped_urdf_is_generated_from_the_description():
    assert default_urdf_path().read_text() == build_urdf_xml(ROBOT)


def test_yourdfpy_validates_the_urdf():
    urdf = yourdfpy.URDF.load(str(default_urdf_path()))
    assert urdf.validate()
    assert urdf.actuated_joint_names == ["ankle", "knee", "hip"]


def test_table1_masses_lengths_inertias(bare_leg):
    model = bare_leg.models[Contact.FLIGHT]
    masses = {model.names[i]: model.inertias[i].mass for i in range(1, model.njoints)}
    # the root joint carries the foot
    assert sum(masses.values()) == pytest.approx(4.426, abs=1e-9)
    assert bare_leg.mass_kg == pytest.approx(4.426, abs=1e-9)
    iyy = [model.inertias[i].inertia[1, 1] for i in range(1, model.njoints)]
    assert iyy == pytest.approx([1057e-6, 7487e-6, 7440e-6, 20366e-6])
    # lengths: toe-ankle, ankle-knee, knee-hip, hip-head; height when stretched out = 972.5 mm
    d = bare_leg.datas[Contact.FLIGHT]
    q = np.zeros(6)
    q[2] = math.atan2(-ROBOT.ankle_in_foot[0], ROBOT.ankle_in_foot[1])  # foot vertical
    q[3] = -q[2]
    pin.framesForwardKinematics(model, d, q)
    head = d.oMf[model.getFrameId("head")].translation
    assert head[2] == pytest.approx(0.9725, abs=1e-9)
    assert head[0] == pytest.approx(0.0, abs=1e-9)


def test_bad_description_values():
    with pytest.raises(ParameterError, match="ankle_height_m"):
        RobotDescription(ankle_height_m=-0.01)
    with pytest.raises(ParameterError, match="ankle_height_m"):
        RobotDescription(ankle_height_m=0.2)
