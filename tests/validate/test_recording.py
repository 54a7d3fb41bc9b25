"""Reading a result directory for a replay."""

import json
import shutil

import numpy as np
import pytest

from jumpctl.exceptions import ResultFileError
from jumpctl.model.actuators import Actuator, ActuatorSet, torque_limited
from jumpctl.validate.recording import actuators_from_summary, load_recording


def test_actuators_round_trip_through_the_summary(jump_result_dir):
    summary = json.loads((jump_result_dir / "summary.json").read_text())
    acts = actuators_from_summary(summary, "summary.json")
    ref = ActuatorSet()
    w = np.array([-50.0, 0.0, 30.0])
    for a, b in zip(acts.torque_limits(w), ref.torque_limits(w), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)
    assert acts.armature() == pytest.approx(ref.armature())


def test_a_weaker_ankle_and_a_passive_hip_are_kept(jump_result_dir):
    weak = torque_limited(Actuator(), 5.0)
    summary = json.loads((jump_result_dir / "summary.json").read_text())
    summary["actuators"]["ankle"]["current_limit_A"] = weak.current_limit_A
    summary["actuators"]["hip"] = None
    back = actuators_from_summary(summary, "summary.json")
    ref = ActuatorSet({"ankle": weak, "knee": Actuator(), "hip": None})
    w = np.array([10.0, -20.0, 0.0])
    np.testing.assert_allclose(back.torque_limits(w), ref.torque_limits(w), atol=1e-12)
    assert back.actuated_mask.tolist() == [True, True, False]


def test_robot_and_human_recordings(jump_result_dir, human_result_dir):
    rec = load_recording(jump_result_dir)
    assert rec.start_index == 0 and not rec.human
    assert rec.link is not None and rec.activation_time_s == rec.summary["activation_time_s"]
    hum = load_recording(human_result_dir)
    assert hum.human and hum.urdf_path.name == "human.urdf" and hum.actuators is None
    assert hum.t_s[hum.start_index] == pytest.approx(hum.summary["activation_time_s"])


def test_unknown_motor_and_missing_human_urdf(tmp_path, jump_result_dir, human_result_dir):
    d = tmp_path / "r"
    shutil.copytree(jump_result_dir, d)
    s = json.loads((d / "summary.json").read_text())
    s["actuators"]["knee"]["motor"] = "a motor from elsewhere"
    (d / "summary.json").write_text(json.dumps(s))
    with pytest.raises(ResultFileError, match="summary.json.*knee.motor"):
        load_recording(d)
    h = tmp_path / "h"
    shutil.copytree(human_result_dir, h)
    (h / "human.urdf").unlink()
    with pytest.raises(ResultFileError, match="human.urdf"):
        load_recording(h)
