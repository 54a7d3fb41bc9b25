"""Meshcat viewer of jump results: live playback, offline HTML animation, notebook display.

The viewer reads result files (``summary.json`` + ``trajectory.npz``, see
:mod:`jumpctl.io.results`), never live solver objects. The scene holds the robot (the URDF's visual
geometry through :class:`pinocchio.visualize.MeshcatVisualizer`), the ground, the biarticular
link drawn between its insertions and coloured by its tension (grey when slack), the COM marker
and the ground-reaction-force arrow. The camera frames the jump from the side; meshcat 0.3.2
breaks Pinocchio's camera helpers, so the ``/Cameras/default`` transform is set directly.

Example (in Jupyter, ``viewer.jupyter_cell()`` shows the scene inline instead of ``serve``)::

    from jumpctl.viewer import JumpViewer

    viewer, summary, arrays = JumpViewer.from_result("runs/simulate")
    with viewer:
        viewer.play(arrays, speed=0.25, loop=True)
        viewer.serve()  # prints the URL, opens a browser, serves until Ctrl-C
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import meshcat.transformations as tf
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation
from pinocchio.visualize import MeshcatVisualizer

from jumpctl.exceptions import (
    ModelError,
    ParameterError,
    ResultFileError,
    ViewerError,
)
from jumpctl.io.atomic import atomic_write_text
from jumpctl.io.results import load_result
from jumpctl.model.description import default_urdf_path
from jumpctl.model.leg import Contact, LegModel

__all__ = ["JumpViewer", "ViewerError", "start_server", "MODEL_URDFS"]

#: Model name in ``summary.json`` → the URDF used to draw it, given the result directory (a
#: human result carries its subject's ``human.urdf``).
MODEL_URDFS = {
    "biarticular_leg": lambda result_dir: default_urdf_path(),
    "human": lambda result_dir: Path(result_dir) / "human.urdf",
}

N_TENSION_BINS = 5
#: Everything drawn hangs below this node; shifting it centres the jump on the world origin,
#: which is where meshcat's orbit camera looks.
ROOT = "jump"
GRF_SCALE_M_PER_N = 1.0 / 400.0
#: Scale of an overlay that is not shown. Not zero: meshcat decomposes a transform into
#: position, rotation and scale, and a zero scale has no rotation.
HIDDEN = [1e-6, 1e-6, 1e-6]


def start_server(
    port: int | None = None, timeout_s: float = 20.0, host: str = "127.0.0.1"
) -> tuple[subprocess.Popen, str, str]:
    """Start a meshcat server process; returns (process, zmq_url, web_url).

    The server listens on ``host`` only (default: this machine) and ends with this process.

    Raises:
        ViewerError: the port is busy or the server did not start.
    """
    args = [sys.executable, "-u", "-m", "jumpctl.viewer._server", "--host", host]
    args += ["--parent", str(os.getpid())]
    if port is not None:
        if not (isinstance(port, int) and 0 < port < 65536):
            raise ParameterError("port", port, "must be an integer in 1..65535")
        args += ["--port", str(port)]
    proc = subprocess.Popen(
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        env=dict(os.environ),
    )
    zmq_url = web_url = None
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        line = proc.stdout.readline().decode().strip()
        if line.startswith("error="):
            proc.wait(timeout=5)
            raise ViewerError(line[len("error=") :])
        if line.startswith("zmq_url="):
            zmq_url = line[len("zmq_url=") :]
        if line.startswith("web_url="):
            web_url = line[len("web_url=") :]
            break
        if proc.poll() is not None:
            err = proc.stderr.read().decode()[-500:]
            raise ViewerError(f"the meshcat server exited ({proc.returncode}): {err}")
    if zmq_url is None or web_url is None:
        proc.kill()
        raise ViewerError("the meshcat server did not start in time")
    return proc, zmq_url, web_url


def _tension_colors(n: int) -> list[int]:
    cols = [0x9E9E9E]  # slack or disabled: grey
    for i in range(1, n):
        s = i / (n - 1)
        r, g, b = 255, int(220 * (1 - s)), int(40 * (1 - s))
        cols.append((r << 16) | (g << 8) | b)
    return cols


def _segment_transform(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, list[float]]:
    """Pose and scale of a unit meshcat cylinder (axis y, centred) spanning a → b."""
    d = b - a
    length = float(np.linalg.norm(d))
    T = np.eye(4)
    T[:3, 3] = 0.5 * (a + b)
    if length > 1e-9:
        y = d / length
        ref = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
        x = np.cross(y, ref)
        x /= np.linalg.norm(x)
        z = np.cross(x, y)
        T[:3, :3] = np.column_stack([x, y, z])
    return T, [1.0, max(length, 1e-6), 1.0]


def _scaled(T: np.ndarray, scale: list[float]) -> np.ndarray:
    """``T`` with its rotation columns scaled: one transform that sets a node's pose and scale.

    The overlays (link, force) are unit cylinders scaled to their length. Meshcat's
    ``set_transform`` decomposes its matrix into position, rotation *and* scale, so a scale
    set apart (``set_property("scale")``) is reset to 1 by the next transform. The live viewer
    receives the commands in order and never showed it, but ``static_html()`` (meshcat 0.3.2)
    replays each node's properties before its transform, each command in its own asynchronous
    ``fetch``; and three.js writes an animated property only when its value changes. An overlay
    whose animated scale stays constant (a tension colour never reached, the force in flight)
    kept scale 1 there: the unit cylinder, 1 m long, through the ground. With the scale inside
    the transform, the static state is the animation's first frame.
    """
    S = np.eye(4)
    S[:3, :3] = np.diag(scale)
    return T @ S


class JumpViewer:
    """A meshcat scene for one robot model.

    Args:
        urdf_path: Robot URDF (default: the shipped robot).
        visualizer: An existing ``meshcat.Visualizer``; if None a local server is started.
        port: Web port for a new server (default: the first free one from 7000).
    """

    def __init__(
        self,
        urdf_path: str | Path | None = None,
        visualizer: meshcat.Visualizer | None = None,
        port: int | None = None,
    ) -> None:
        self.leg = LegModel(urdf_path)
        # overlays scale with the body: the robot's standing COM is 0.53 m high
        self.size = self.leg.standing_com_height_m / 0.53
        self.grf_scale_m_per_N = (
            GRF_SCALE_M_PER_N * (4.43 * 9.81) / (self.leg.mass_kg * self.leg.gravity_mps2)
        ) * self.size
        self.model = self.leg.models[Contact.FLIGHT]
        self.data = self.model.createData()
        path = str(self.leg.urdf_path)
        try:
            self.visual_model = pin.buildGeomFromUrdf(self.model, path, pin.GeometryType.VISUAL)
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"cannot read the visual geometry ({exc})", path) from exc
        self._server = None
        if visualizer is None:
            self._server, zmq_url, self.web_url = start_server(port)
            atexit.register(self.close)  # no server left behind by a script that forgets
            with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
                visualizer = meshcat.Visualizer(zmq_url=zmq_url)
        else:
            self.web_url = visualizer.url()
        self.vis = visualizer
        self.viz = MeshcatVisualizer(self.model, self.visual_model, self.visual_model)
        self.viz.initViewer(viewer=self.vis)
        self.viz.loadViewerModel(rootNodeName=f"{ROOT}/robot")
        self.ghost: dict | None = None
        self._build_scene()

    def add_ghost(self, arrays: dict, rgba: tuple = (0.25, 0.55, 1.0, 0.35)) -> None:
        """Draw a second, translucent robot that follows ``arrays`` (``t``, ``q``).

        Used for ``jumpctl validate``'s MuJoCo replay (``mujoco_<mode>.npz``), played on the
        same clock as the main trajectory.
        """
        self.ghost = {"t": np.asarray(arrays["t"], float), "q": np.asarray(arrays["q"], float)}
        self.ghost_viz = MeshcatVisualizer(self.model, self.visual_model, self.visual_model)
        self.ghost_viz.initViewer(viewer=self.vis)
        self.ghost_viz.loadViewerModel(rootNodeName=f"{ROOT}/ghost", visual_color=list(rgba))

    def _ghost_q(self, time_s: float) -> np.ndarray:
        t = self.ghost["t"]
        i = int(np.clip(np.searchsorted(t, time_s, side="right") - 1, 0, len(t) - 1))
        return self.ghost["q"][i]

    @classmethod
    def from_result(
        cls, result_dir: str | Path, model: str | None = None, **kwargs: Any
    ) -> tuple[JumpViewer, dict, dict]:
        """Viewer for a result directory; returns (viewer, summary, arrays).

        Args:
            result_dir: Directory with ``summary.json`` and ``trajectory.npz``.
            model: Expected model name; a result of another model is an error.
            **kwargs: Passed to :class:`JumpViewer`.
        """
        summary, arrays = load_checked(result_dir, model)
        return cls(MODEL_URDFS[summary["model"]](result_dir), **kwargs), summary, arrays

    def close(self) -> None:
        """Stop the server this viewer started (if any); also runs at interpreter exit."""
        if self._server is not None:
            self._server.kill()
            self._server.wait(timeout=5)
            self._server = None
            atexit.unregister(self.close)

    def __enter__(self) -> JumpViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ----------------------------------------------------------------- scene
    def _build_scene(self) -> None:
        v = self.vis
        v["/Grid"].set_property("visible", False)
        v["/Axes"].set_property("visible", False)
        v[f"{ROOT}/ground"].set_object(
            mg.Box([3.0 * self.size, 0.6 * self.size, 0.01]), mg.MeshLambertMaterial(color=0xC8C8C0)
        )
        v[f"{ROOT}/ground"].set_transform(tf.translation_matrix([0.0, 0.0, -0.005]))
        self.link_paths = []
        for i, col in enumerate(_tension_colors(N_TENSION_BINS)):
            p = f"{ROOT}/link/bin{i}"
            radius = (0.004 if i == 0 else 0.005 + 0.002 * i) * self.size
            v[p].set_object(mg.Cylinder(1.0, radius), mg.MeshLambertMaterial(color=col))
            v[p].set_transform(_scaled(np.eye(4), HIDDEN))
            self.link_paths.append(p)
        v[f"{ROOT}/com"].set_object(
            mg.Sphere(0.015 * self.size), mg.MeshLambertMaterial(color=0xD32F2F)
        )
        v[f"{ROOT}/grf"].set_object(
            mg.Cylinder(1.0, 0.006 * self.size), mg.MeshLambertMaterial(color=0x2E7D32)
        )
        v[f"{ROOT}/grf"].set_transform(_scaled(np.eye(4), HIDDEN))

    def set_camera(
        self, target: np.ndarray, distance_m: float = 1.6, height_m: float = 0.0
    ) -> None:
        """Look at ``target`` (world coordinates of the jump) from the robot's right side (−y).

        Meshcat's orbit camera always looks at the world origin, so the scene root is shifted
        to put ``target`` there; the camera sits in a y-up frame rotated about x, where
        (a, b, c) is the world's (a, −c, b).
        """
        self.vis[ROOT].set_transform(tf.translation_matrix([-x for x in target]))
        self.vis["/Cameras/default"].set_transform(np.eye(4))
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [0.0, height_m, distance_m]
        )

    def frame_camera(self, arrays: dict) -> None:
        """Frame the whole jump: centre of the COM path, distance from its extent."""
        com = arrays["com_position"]
        lo, hi = com.min(axis=0), com.max(axis=0)
        top = hi[1] + 0.85 * self.leg.standing_com_height_m  # the head above the COM
        centre = np.array([0.5 * (lo[0] + hi[0]), 0.0, 0.5 * top])
        extent = max(top, hi[0] - lo[0] + 0.6)
        self.set_camera(centre, distance_m=1.25 * extent)

    def _overlays(self, arrays: dict, i: int, t_max: float) -> dict:
        """Poses/scales of link, COM and GRF at sample ``i`` (model data already updated)."""
        fr = self.leg.frames[Contact.FLIGHT]
        b = self.data.oMf[fr.insertion_b].translation.copy()
        c = self.data.oMf[fr.insertion_c].translation.copy()
        T, scale = _segment_transform(b, c)
        tension = float(arrays["link_force_N"][i])
        engaged = "link_generalized_force_Nm" in arrays and tension > 0.0
        k = (
            0
            if not engaged
            else 1 + min(int(tension / max(t_max, 1e-9) * (N_TENSION_BINS - 1)), N_TENSION_BINS - 2)
        )
        out = {p: (T, scale if j == k else HIDDEN) for j, p in enumerate(self.link_paths)}
        com = arrays["com_position"][i]
        out[f"{ROOT}/com"] = (tf.translation_matrix([com[0], 0.0, com[1]]), [1.0, 1.0, 1.0])
        f = arrays["grf"][i]
        q = arrays["q"][i]
        cop = arrays["cop_x_m"][i] if "cop_x_m" in arrays else q[0]
        if not np.isfinite(cop):
            cop = q[0]
        a = np.array([cop, 0.0, q[1]])
        tip = a + self.grf_scale_m_per_N * np.array([f[0], 0.0, f[1]])
        Tg, sg = _segment_transform(a, tip)
        out[f"{ROOT}/grf"] = (Tg, sg if np.hypot(*f) > 1e-6 else HIDDEN)
        return out

    def display(self, arrays: dict, i: int) -> None:
        """Show sample ``i`` of a trajectory."""
        q = np.asarray(arrays["q"][i], float)
        self.viz.display(q)
        if self.ghost is not None:
            self.ghost_viz.display(self._ghost_q(float(arrays["t"][i])))
        pin.framesForwardKinematics(self.model, self.data, q)
        t_max = float(np.max(arrays["link_force_N"])) if len(arrays["link_force_N"]) else 0.0
        for path, (T, scale) in self._overlays(arrays, i, t_max).items():
            # the scale goes into the transform, not a "scale" property: meshcat's set_transform
            # resets the scale, and its static HTML replays a node's properties before its
            # transform (see _scaled)
            self.vis[path].set_transform(_scaled(T, scale))

    def animation(self, arrays: dict, fps: float = 60.0, speed: float = 1.0) -> Animation:
        """Meshcat animation of a trajectory, resampled at ``fps`` frames per second of playback.

        Args:
            arrays: Trajectory arrays (``t``, ``q``, ``link_force_N``, ``com_position``, ``grf``).
            fps: Frames per second of the animation.
            speed: Playback speed (0.25 = four times slower than real time).
        """
        if not (np.isfinite(fps) and fps > 0):
            raise ParameterError("fps", fps, "must be > 0")
        if not (np.isfinite(speed) and speed > 0):
            raise ParameterError("speed", speed, "must be > 0")
        t = np.asarray(arrays["t"], float)
        n_frames = max(int(np.floor((t[-1] - t[0]) / speed * fps)) + 1, 1)
        times = t[0] + np.arange(n_frames) * speed / fps
        idx = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 1)
        t_max = float(np.max(arrays["link_force_N"])) if len(arrays["link_force_N"]) else 0.0
        anim = Animation(default_framerate=fps)
        vm = self.visual_model
        vd = pin.GeometryData(vm)
        for frame, i in enumerate(idx):
            q = np.asarray(arrays["q"][i], float)
            pin.forwardKinematics(self.model, self.data, q)
            pin.updateFramePlacements(self.model, self.data)
            pin.updateGeometryPlacements(self.model, self.data, vm, vd)
            with anim.at_frame(self.vis, frame) as f:
                for g in vm.geometryObjects:
                    name = self.viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
                    f[name].set_transform(vd.oMg[vm.getGeometryId(g.name)].homogeneous)
                for path, (T, scale) in self._overlays(arrays, i, t_max).items():
                    f[path].set_transform(T)
                    f[path].set_property("scale", "vector3", scale)
                if self.ghost is not None:
                    pin.forwardKinematics(self.model, self.data, self._ghost_q(times[frame]))
                    pin.updateGeometryPlacements(self.model, self.data, vm, vd)
                    for g in vm.geometryObjects:
                        name = self.ghost_viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
                        f[name].set_transform(vd.oMg[vm.getGeometryId(g.name)].homogeneous)
        return anim

    def play(self, arrays: dict, speed: float = 1.0, loop: bool = False, fps: float = 60.0) -> None:
        """Play a trajectory in the browser in real time × ``speed`` (``loop`` repeats it)."""
        self.frame_camera(arrays)
        self.display(arrays, 0)
        self.vis.set_animation(
            self.animation(arrays, fps, speed), play=True, repetitions=1000 if loop else 1
        )

    def export_html(
        self,
        arrays: dict,
        path: str | Path,
        speed: float = 1.0,
        fps: float = 30.0,
        loop: bool = True,
    ) -> Path:
        """Write a self-contained HTML animation (plays offline) atomically; returns the path."""
        self.play(arrays, speed=speed, loop=loop, fps=fps)
        html = self.vis.static_html()
        out = Path(path)
        atomic_write_text(out, html)
        return out

    def serve(self, seconds: float | None = None, open: bool = True) -> None:
        """Print the viewer's URL and keep its server running until Ctrl-C (or ``seconds``).

        A script that plays a trajectory and ends stops the server with it; call this last to
        keep the scene in the browser. Ctrl-C returns normally, so a ``with`` block around the
        viewer still closes it.

        Args:
            seconds: Serve this long [s], then return (default: until Ctrl-C).
            open: Also open the URL in a web browser (``False`` for headless use and tests).
        """
        if seconds is not None and not (np.isfinite(seconds) and seconds >= 0):
            raise ParameterError("seconds", seconds, "must be >= 0 [s]")
        print(f"meshcat viewer at {self.web_url}", flush=True)
        if open:
            import webbrowser

            webbrowser.open(self.web_url, new=2)
        try:
            if seconds is not None:
                time.sleep(seconds)
            else:
                print("serving; press Ctrl-C to stop", flush=True)
                while True:
                    time.sleep(3600)
        except KeyboardInterrupt:
            pass

    def jupyter_cell(self, height: int = 400):
        """An IFrame showing the scene inside a Jupyter notebook."""
        return self.vis.jupyter_cell(height=height)


def load_checked(result_dir: str | Path, model: str | None = None) -> tuple[dict, dict]:
    """Load a result directory and check that it is of a model the viewer can draw."""
    summary, arrays = load_result(result_dir)
    name = summary.get("model")
    if model is not None and name != model:
        raise ResultFileError(f"is a result of model '{name}', not '{model}'", str(result_dir))
    if name not in MODEL_URDFS:
        raise ResultFileError(
            f"model '{name}' has no viewer (known: {sorted(MODEL_URDFS)})", str(result_dir)
        )
    urdf = MODEL_URDFS[name](result_dir)
    if not Path(urdf).is_file():
        raise ResultFileError(f"the model file of this '{name}' result is missing", str(urdf))
    q = np.asarray(arrays["q"])
    if q.ndim != 2 or q.shape[1] != 6:
        raise ResultFileError(f"q has shape {q.shape}, expected (n, 6)", str(result_dir))
    if not np.all(np.isfinite(q)):
        raise ResultFileError("q contains NaN or inf", str(result_dir))
    return summary, arrays
