"""The meshcat viewer: scene geometry, animation export, refusal of results it cannot draw."""

import shutil

import numpy as np
import pytest

from jumpctl.cli.app import main
from jumpctl.exceptions import ResultFileError
from jumpctl.viewer.meshcat_viewer import JumpViewer, ViewerError, _segment_transform, load_checked

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def test_segment_transform_spans_the_two_points():
    a, b = np.array([0.1, 0.0, 0.2]), np.array([-0.05, 0.0, 0.5])
    T, scale = _segment_transform(a, b)
    for end, sign in ((b, 0.5), (a, -0.5)):
        p = T[:3, :3] @ (np.array([0.0, sign, 0.0]) * scale) + T[:3, 3]
        assert np.allclose(p, end)
    assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3))


def test_animation_frames_and_html_size(jump_result_dir, tmp_path):
    summary, arrays = load_checked(jump_result_dir, "biarticular_leg")
    with JumpViewer() as v:
        anim = v.animation(arrays, fps=30, speed=0.5)
        duration = arrays["t"][-1] - arrays["t"][0]
        n = int(np.floor(duration / 0.5 * 30)) + 1
        clip = next(iter(anim.clips.values()))
        assert max(max(tr.frames) for tr in clip.tracks.values()) == n - 1
        out = v.export_html(arrays, tmp_path / "jump.html", speed=0.25)
    assert out.stat().st_size < 5e6
    text = out.read_text()
    assert "<html" in text.lower() and "meshcat" in text.lower()


@pytest.mark.slow
def test_exported_html_renders_in_a_real_browser(jump_result_dir, tmp_path, screenshot):
    html = tmp_path / "jump.html"
    assert main(["view", str(jump_result_dir), "--html", str(html), "--speed", "0.25"]) == 0
    early = screenshot(html, 300, tmp_path / "early.png")
    late = screenshot(html, 1600, tmp_path / "late.png")
    for img in (early, late):
        body = img[40:]  # below meshcat's control bar
        # the background is a vertical gradient and the ground a horizontal band: per row the
        # median is background; the robot is what differs from it
        diff = np.abs(body - np.median(body, axis=1, keepdims=True)).sum(axis=2)
        assert (diff > 60).sum() > 800, "robot not drawn"
    changed = (np.abs(early - late).sum(axis=2) > 60).sum()
    assert changed > 300, "the two animation times show the same picture"


def test_bad_result_directories(tmp_path, jump_result_dir, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["view", str(empty), "--no-open"]) == 2
    assert not any(empty.iterdir())
    bad = tmp_path / "bad"
    shutil.copytree(jump_result_dir, bad)
    data = (bad / "trajectory.npz").read_bytes()
    (bad / "trajectory.npz").write_bytes(data[:100])
    assert main(["view", str(bad), "--no-open"]) == 2
    assert "trajectory.npz" in capsys.readouterr().err
    with pytest.raises(ResultFileError, match="not 'human'"):
        load_checked(jump_result_dir, "human")


@pytest.mark.slow
def test_busy_port(jump_result_dir):
    with JumpViewer(port=7311) as v:
        assert "7311" in v.web_url
        with pytest.raises(ViewerError, match="busy"):
            JumpViewer(port=7311)


@pytest.fixture
def human_dir(human_result_dir):
    return human_result_dir


@pytest.mark.slow
def test_human_result_is_drawn_in_a_real_browser(human_dir, tmp_path, screenshot):
    summary, arrays = load_checked(human_dir, "human")
    assert summary["model"] == "human"
    html = tmp_path / "human.html"
    assert main(["view", str(human_dir), "--html", str(html)]) == 0
    assert html.stat().st_size < 5e6
    early = screenshot(html, 300, tmp_path / "early.png")
    late = screenshot(html, 1000, tmp_path / "late.png")
    body = early[40:]
    diff = np.abs(body - np.median(body, axis=1, keepdims=True)).sum(axis=2)
    assert (diff > 60).sum() > 800, "human not drawn"
    assert (np.abs(early - late).sum(axis=2) > 60).sum() > 300


def test_human_result_without_its_urdf_is_refused(human_dir, tmp_path, capsys):
    d = tmp_path / "copy"
    shutil.copytree(human_dir, d)
    (d / "human.urdf").unlink()
    with pytest.raises(ResultFileError, match="model file"):
        load_checked(d)
    assert main(["view", str(d), "--html", str(tmp_path / "x.html")]) == 2
    assert not (tmp_path / "x.html").exists()
    assert main(["view", str(human_dir), "--model", "biarticular_leg", "--html", "y.html"]) == 2
