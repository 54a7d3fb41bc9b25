"""``jumpctl view``, ``jumpctl report`` and ``jumpctl urdf``: looking at results and models."""

from __future__ import annotations

import argparse
from pathlib import Path

from jumpctl.cli.common import finite
from jumpctl.exceptions import ParameterError

__all__ = ["COMMANDS", "add_parsers", "run"]

COMMANDS = ("view", "report", "urdf")


def add_parsers(sub) -> None:
    """Register ``view``, ``report`` and ``urdf`` on the ``jumpctl`` sub-parser set."""
    v = sub.add_parser("view", help="play a result in the meshcat viewer, or export HTML")
    v.add_argument("result", type=Path, help="result directory (summary.json + trajectory.npz)")
    v.add_argument("--model", help="expected model name (error if the result is of another)")
    v.add_argument("--speed", type=finite, default=1.0, help="playback speed (default 1)")
    v.add_argument("--loop", action="store_true", help="repeat the animation")
    v.add_argument("--fps", type=finite, default=60.0, help="animation frames per second")
    v.add_argument(
        "--port", type=int, help="web port of the viewer (default: first free from 7000)"
    )
    v.add_argument("--no-open", action="store_true", help="do not open a browser (headless)")
    v.add_argument(
        "--html",
        type=Path,
        metavar="FILE",
        help="write a self-contained offline HTML animation and exit",
    )
    v.add_argument(
        "--validation",
        choices=("open", "tracked"),
        help="also show the MuJoCo replay of this mode (jumpctl validate's mujoco_<mode>.npz) "
        "as a translucent robot",
    )
    v.add_argument(
        "--serve-seconds",
        type=finite,
        metavar="S",
        help="keep serving this long, then exit (default: until Ctrl-C)",
    )

    r = sub.add_parser(
        "report",
        help="write figures and a report page into a result directory",
        description="Write PNG figures (joint angles, velocities, torques against the "
        "torque-speed limits, ground force, link, COM, powers) and report.md / report.html "
        "into a result directory; a sweep directory gets its heat maps and the Fig. 4 chart.",
    )
    r.add_argument("result", type=Path, help="result directory")

    u = sub.add_parser("urdf", help="write the robot URDF from its description (Table 1)")
    u.add_argument("--out", type=Path, required=True, help="output URDF file")


def _view(a: argparse.Namespace) -> int:
    from jumpctl.viewer.meshcat_viewer import JumpViewer, load_checked

    if a.speed <= 0:
        raise ParameterError("--speed", a.speed, "must be > 0")
    if a.fps <= 0:
        raise ParameterError("--fps", a.fps, "must be > 0")
    if a.serve_seconds is not None and a.serve_seconds < 0:
        raise ParameterError("--serve-seconds", a.serve_seconds, "must be >= 0 [s]")
    if a.port is not None and not 0 < a.port < 65536:
        raise ParameterError("--port", a.port, "must be in 1..65535")
    if a.html is not None:
        html = Path(a.html)
        if html.is_dir() or str(a.html) in ("", "."):
            raise ParameterError("--html", str(a.html), "must name a file, not a directory")
        parent = html.parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise ParameterError("--html", str(a.html), f"{parent} is a file, not a directory")
    summary, arrays = load_checked(a.result, a.model)
    from jumpctl.viewer.meshcat_viewer import MODEL_URDFS

    ghost = None
    if a.validation is not None:
        import numpy as np

        from jumpctl.exceptions import ResultFileError

        f = Path(a.result) / f"mujoco_{a.validation}.npz"
        if not f.is_file():
            raise ResultFileError(
                f"--validation: run 'jumpctl validate --mode {a.validation}'", str(f)
            )
        with np.load(f, allow_pickle=False) as z:
            ghost = {k: z[k] for k in ("t", "q")}
    with JumpViewer(MODEL_URDFS[summary["model"]](a.result), port=a.port) as viewer:
        if ghost is not None:
            viewer.add_ghost(ghost)
        if a.html is not None:
            path = viewer.export_html(
                arrays, a.html, speed=a.speed, fps=min(a.fps, 30.0), loop=a.loop
            )
            print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB)")
            return 0
        viewer.play(arrays, speed=a.speed, loop=a.loop, fps=a.fps)
        viewer.serve(seconds=a.serve_seconds, open=not a.no_open)
    return 0


def _report(a: argparse.Namespace) -> int:
    from jumpctl.io.resultdir import result_kind
    from jumpctl.report.jump import write_report
    from jumpctl.report.sweep import is_sweep_dir, write_stiffness_spread, write_sweep_report

    if result_kind(a.result) == "stiffness-study":  # scripts/stiffness_study.py
        path = write_stiffness_spread(a.result)
        print(f"wrote {path.name} into {a.result} (stiffness study)")
        return 0
    if is_sweep_dir(a.result):
        paths = write_sweep_report(a.result)
        print(f"wrote {len(paths)} files into {a.result} (sweep report)")
        return 0
    paths = write_report(a.result)
    print(f"wrote {len(paths)} files into {a.result} (report.html, report.md, PNGs)")
    return 0


def _urdf(a: argparse.Namespace) -> int:
    from jumpctl.model.description import write_urdf

    path = write_urdf(a.out)
    print(f"wrote {path}")
    return 0


def run(a: argparse.Namespace) -> int:
    """Run ``view``, ``report`` or ``urdf``."""
    return {"view": _view, "report": _report, "urdf": _urdf}[a.command](a)
