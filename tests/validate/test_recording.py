"""Reading a result directory for a replay."""

import json
import shutil

import numpy as np
import pytest

from jumpctl.exceptions import ResultFileError
from jumpctl.model.actuators import ActuatorSet, default_actuators
from jumpctl.validate.recording import actuators_from_summary, load_recording


def test_actuators_round_trip_through_the_summary(jump_result_dir):
    summary = json.loads((jump_result_dir / "summary.json").read_text())
    acts = actuators_from_summary(summary, "summary.json")
    ref = ActuatorSet()
    w = np.array([-50.0, 0.0, 30.0])
    for a, b in zip(acts.torque_limits(w), ref.torque_limits(w), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-12)
    assert acts.armature() == pytest.approx(ref.armature())


def test_a_weaker_ankle_and_a_passive_one_are_kept():
    for acts in (
        default_actuators(ankle_torque_limit_Nm=5.0),
        default_actuators(ankle_motor=False),
    ):
        entry = {
            n: None
            if a is None
            else {
                "motor": a.motor.name,
                "gear_ratio": a.gear_ratio,
                "gear_efficiency": a.gear_efficiency,
                "supply_voltage_V": a.voltage_V,
                "current_limit_A": a.current_limit_A,
            }
            for n, a in acts.joints.items()
        }
        back = actuators_from_summary({"actuators": entry}, "s.json")
        np.testing.assert_allclose(back.torque_limits(np.zeros(3)), acts.torque_limits(np.zeros(3)))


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
