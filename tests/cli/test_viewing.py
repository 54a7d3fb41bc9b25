"""The viewing commands (view, report, urdf) beyond what tests/viewer and tests/report cover."""

from jumpctl.cli.app import main


def test_urdf_command_writes_the_shipped_description(tmp_path):
    from jumpctl.model.description import default_urdf_path

    out = tmp_path / "robot.urdf"
    assert main(["urdf", "--out", str(out)]) == 0
    assert out.read_text() == default_urdf_path().read_text()
