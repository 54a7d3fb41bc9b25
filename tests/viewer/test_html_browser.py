"""The offline HTML animation, read back from headless Chromium, draws what the result says.

The page is the one ``jumpctl view DIR --html FILE`` writes; the browser seeks its animation to
chosen frames and reports the world matrices of the drawn nodes. They are compared with the
result file's trajectory through the robot's kinematics: every body where ``q`` puts it, the
biarticular link from one insertion to the other, the ground force from the ground up.
"""

import json

import numpy as np
import pinocchio as pin
import pytest

from jumpctl.cli.app import main
from jumpctl.model.leg import Contact, LegModel

FPS = 30.0  # jumpctl view --html caps the frame rate at 30
SPEED = 0.25
BINS = [f"meshcat/jump/link/bin{i}" for i in range(5)]
GRF = "meshcat/jump/grf"
ROOT = "meshcat/jump"


def _load(result_dir):
    summary = json.loads((result_dir / "summary.json").read_text())
    with np.load(result_dir / "trajectory.npz", allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    return summary, arrays


def _sample(t: np.ndarray, frame: int) -> int:
    """The trajectory sample an animation frame shows (the last one at or before its time)."""
    time_s = t[0] + frame * SPEED / FPS
    return int(np.clip(np.searchsorted(t, time_s, side="right") - 1, 0, len(t) - 1))


def _frame_near(t: np.ndarray, i: int) -> int:
    """The animation frame nearest sample ``i`` (frames are coarser than the samples)."""
    return int(np.floor((t[i] - t[0]) / SPEED * FPS))


def _ends(M: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Ends of a drawn unit cylinder (meshcat's axis is y) and its drawn radius scale."""
    lo, hi = M @ [0.0, -0.5, 0.0, 1.0], M @ [0.0, 0.5, 0.0, 1.0]
    return lo[:3], hi[:3], float(np.linalg.norm(M[:3, 0]))


def _same_segment(ends, a, b, tol=2e-3) -> bool:
    p, q, _ = ends
    return (np.allclose(p, a, atol=tol) and np.allclose(q, b, atol=tol)) or (
        np.allclose(p, b, atol=tol) and np.allclose(q, a, atol=tol)
    )


@pytest.fixture(scope="module")
def no_link_result_dir(tmp_path_factory):
    """A jump of the conventional robot: its link is drawn slack (grey) all through.

    Like the default ``jumpctl solve`` result (its optimum has no link), most overlays keep
    one scale for the whole animation, which three.js never writes: the static scene must
    already be right.
    """
    d = tmp_path_factory.mktemp("no_link") / "run"
    assert main(["simulate", "--no-link", "--out", str(d)]) == 0
    return d


@pytest.mark.parametrize("which", ["link", "no_link"])
def test_offline_html_draws_the_link_between_its_insertions(
    which, jump_result_dir, no_link_result_dir, tmp_path, drawn_nodes
):
    result_dir = jump_result_dir if which == "link" else no_link_result_dir
    summary, arrays = _load(result_dir)
    t, q, tension = arrays["t"], arrays["q"], arrays["link_force_N"]
    assert (tension.max() > 0) == (which == "link")
    stance = np.flatnonzero(np.hypot(*arrays["grf"].T) > 1.0)
    # link taut (or the largest ground force without a link), foot on the ground
    i_push = int(np.argmax(tension)) if which == "link" else int(stance[len(stance) // 2])
    i_apex = int(np.argmax(arrays["com_position"][:, 1]))  # flight: no force, link slack
    frames = [0, _frame_near(t, i_push), _frame_near(t, i_apex)]
    samples = [_sample(t, k) for k in frames]
    assert samples[1] in stance and (tension[samples[1]] > 0) == (which == "link")
    assert tension[samples[2]] == 0 and samples[2] not in stance

    leg = LegModel()
    model = leg.models[Contact.FLIGHT]
    data = model.createData()
    geom = pin.buildGeomFromUrdf(model, str(leg.urdf_path), pin.GeometryType.VISUAL)
    geom_data = pin.GeometryData(geom)
    bodies = [f"meshcat/jump/robot/visuals/{g.name}" for g in geom.geometryObjects]
    ins = leg.frames[Contact.FLIGHT]

    html = tmp_path / "jump.html"
    argv = ["view", str(result_dir), "--html", str(html), "--speed", str(SPEED)]
    assert main(argv) == 0
    drawn = drawn_nodes(html, BINS + [GRF] + bodies, [k / FPS for k in frames], 1, ROOT)
    to_jump = np.linalg.inv(drawn["root"])  # three.js world -> the viewer's jump frame

    trunk = []
    for i, frame in zip(samples, drawn["frames"], strict=True):
        nodes = {p: {k: to_jump @ M for k, M in n.items()} for p, n in frame["nodes"].items()}
        pin.framesForwardKinematics(model, data, q[i])
        pin.updateGeometryPlacements(model, data, geom, geom_data)
        for g, path in zip(geom.geometryObjects, bodies, strict=True):
            want = geom_data.oMg[geom.getGeometryId(g.name)].homogeneous
            assert np.allclose(nodes[path]["group"], want, atol=2e-3), (path, i)
        trunk.append(nodes[bodies[-1]]["group"][:3, 3])

        b = data.oMf[ins.insertion_b].translation
        c = data.oMf[ins.insertion_c].translation
        shown = [k for k, p in enumerate(BINS) if _ends(nodes[p]["mesh"])[2] > 1e-3]
        assert len(shown) == 1, f"sample {i}: link bins drawn: {shown}"
        link = _ends(nodes[BINS[shown[0]]]["mesh"])
        assert _same_segment(link, b, c), (
            f"sample {i}: link drawn from {link[0]} to {link[1]}, insertions at {b} and {c}"
        )
        assert (shown[0] > 0) == (tension[i] > 0), f"sample {i}: tension colour"

        f = arrays["grf"][i]
        grf = _ends(nodes[GRF]["mesh"])
        if i in stance:
            foot = np.array([arrays["cop_x_m"][i], 0.0, q[i, 1]])
            tip = foot + (grf[1] - grf[0]) * np.sign(np.dot(grf[1] - grf[0], [f[0], 0, f[1]]))
            assert _same_segment(grf, foot, tip)
            assert min(grf[0][2], grf[1][2]) > -2e-3, "ground force drawn below the ground"
            direction = (tip - foot) / np.linalg.norm(tip - foot)
            assert np.allclose(direction, [f[0] / np.hypot(*f), 0, f[1] / np.hypot(*f)], atol=1e-3)
        else:
            assert np.linalg.norm(grf[1] - grf[0]) < 1e-3, "a ground force drawn in flight"
    # the frames differ: the body rose between the start and the apex
    assert trunk[2][2] - trunk[0][2] > 0.05
