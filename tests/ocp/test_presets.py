"""jumpctl.ocp.presets: problems by model kind, and the CLI's checks of them."""

import pytest
from jumpctl.ocp.presets import default_layouts, jump_setup

from jumpctl.cli.app import main
from jumpctl.exceptions import ParameterError


def test_cli_solve_bad_inputs(tmp_path):
    out = tmp_path / "o"
    assert main(["solve", "--model", "human", "--height-m", "3.0", "--out", str(out)]) == 2
    assert main(["solve", "--model", "human", "--supply-voltage", "24", "--out", str(out)]) == 2
    assert main(["solve", "--model", "human", "--torque-limit", "5", "--out", str(out)]) == 2
    assert (
        main(["solve", "--stiffness-min", "5000", "--stiffness-max", "100", "--out", str(out)]) == 2
    )
    assert main(["solve", "--torque-limit", "2", "--out", str(out)]) == 2
    assert main(["solve", "--max-iter", "0", "--out", str(out)]) == 2
    assert main(["solve", "--workers", "0", "--out", str(out)]) == 2
    assert main(["solve", "--layouts", "flat,foo", "--out", str(out)]) == 2
    assert not out.exists()


def test_model_kinds_carry_their_label_bounds_and_guesses():
    from jumpctl.ocp.jump import STIFFNESS_BOUNDS_N_PER_M

    robot = jump_setup("robot", nodes=4)
    assert robot.settings.model == "biarticular_leg"
    assert robot.settings.stiffness_bounds_N_per_m == STIFFNESS_BOUNDS_N_PER_M["biarticular_leg"]
    assert robot.layouts == ("no_link", "flat", "toe")
    human = jump_setup(
        "human", nodes=4, torque_limit_Nm=150.0, stiffness_bounds_N_per_m=(1e5, None)
    )
    assert human.settings.model == "human" and human.settings.urdf_path
    assert human.settings.stiffness_bounds_N_per_m == (1e5, STIFFNESS_BOUNDS_N_PER_M["human"][1])
    assert all(a.stall_torque_Nm <= 150.0 + 1e-9 for a in human.settings.actuators.joints.values())
    assert human.stiffness_guesses_N_per_m[0] > robot.stiffness_guesses_N_per_m[-1]
    with pytest.raises(ParameterError, match="supply"):
        jump_setup("human", supply_voltage_V=24.0)


def test_layouts_follow_the_link_options():
    assert default_layouts(False, None, None) == ("no_link",)
    assert default_layouts(True, 5000.0, None) == ("flat", "toe")
    with pytest.raises(ParameterError, match="no-link"):
        default_layouts(False, 5000.0, None)


def test_a_custom_robot_urdf_is_labelled_a_robot(tmp_path):
    """The summary's model comes from the settings, not from whether a URDF path is set."""
    from jumpctl.ocp.jump import JumpOcpSettings

    from jumpctl.model.description import write_urdf

    urdf = write_urdf(tmp_path / "robot.urdf")
    s = JumpOcpSettings(urdf_path=str(urdf))
    assert s.model == "biarticular_leg"
    with pytest.raises(ParameterError, match="model"):
        JumpOcpSettings(model="dog")


def test_torque_rate_weight_reaches_the_settings_and_a_bad_one_exits_2(tmp_path, capsys):
    assert jump_setup("robot", torque_rate_weight=0.3).settings.torque_rate_weight == 0.3
    assert jump_setup("robot").settings.torque_rate_weight == 4e-4
    out = tmp_path / "o"
    for value in ("-1", "nan", "inf"):
        assert main(["solve", "--torque-rate-weight", value, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "error:" in err and "--torque-rate-weight" in err and "Traceback" not in err
        assert not out.exists()
