"""``jumpctl study``: the optimal jump over a design parameter (continued optima)."""

from __future__ import annotations

import argparse
import csv
import io
import json

import numpy as np

from jumpctl.cli.common import add_out_flag, positive_int
from jumpctl.cli.progress import StageBar
from jumpctl.exceptions import ParameterError

__all__ = ["COMMANDS", "add_parsers", "run", "parse_values"]

COMMANDS = ("study",)


def parse_values(flag: str, text: str) -> tuple[float, ...]:
    """``START:STOP:N`` (N evenly spaced values) or a comma-separated list.

    Raises:
        ParameterError: naming ``flag``.
    """
    try:
        if ":" in text:
            start, stop, n = text.split(":")
            count = int(n)
            if count < 2:
                raise ParameterError(flag, text, "START:STOP:N needs N >= 2")
            return tuple(float(v) for v in np.linspace(float(start), float(stop), count))
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ParameterError(
            flag, text, "must be START:STOP:N or comma-separated numbers"
        ) from None


def add_parsers(sub) -> None:
    """Register ``study`` on the ``jumpctl`` sub-parser set."""
    p = sub.add_parser(
        "study",
        help="optimal jumps over a design parameter, each point continued from its neighbour",
    )
    p.add_argument(
        "kind",
        choices=("ankle-torque",),
        help="ankle-torque: the ankle motor's torque limit, with and without the link",
    )
    p.add_argument(
        "--limits",
        default="20:12:5",
        metavar="START:STOP:N",
        help="ankle torque limits [N m], in the order the chains follow from the first (solved "
        "by the whole search): START:STOP:N or a comma list (default 20:12:5, from the "
        "chapter's 20 N m down; about 14 s a point)",
    )
    p.add_argument(
        "--workers", type=positive_int, default=None, help="worker processes (default: all cores)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    add_out_flag(p, "runs/study")


def _csv(points: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    fams = [f for f in ("no_link", "link") if f in points[0]]
    w.writerow(
        ["ankle_torque_limit_Nm"]
        + [f"{f}_{k}" for f in fams for k in ("jump_height_m", "converged", "layout")]
        + ["link_gain_m", "best_family"]
    )
    for p in points:
        w.writerow(
            [p["ankle_torque_limit_Nm"]]
            + [p[f][k] for f in fams for k in ("jump_height_m", "converged", "layout")]
            + [p["link_gain_m"], p["best_family"]]
        )
    return buf.getvalue()


def run(a: argparse.Namespace) -> int:
    """Run ``jumpctl study``."""
    from jumpctl.io.atomic import atomic_write_text
    from jumpctl.io.results import to_jsonable, write_npz_atomic
    from jumpctl.ocp.study import ankle_torque_study
    from jumpctl.report.study import write_study_figure

    limits = parse_values("--limits", a.limits)
    if any(v <= 0 for v in limits):
        raise ParameterError("--limits", a.limits, "every limit must be > 0 [N m]")
    bar = StageBar(not a.no_progress)
    bar("setup", 0, 1, f"{len(limits)} ankle torque limits")
    try:
        result = ankle_torque_study(limits, workers=a.workers, progress=bar)
    finally:
        bar.close()
    summary = {"kind": "study", **result, "command": "jumpctl study " + a.kind}
    out = a.out
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "summary.json", json.dumps(to_jsonable(summary), indent=2) + "\n")
    atomic_write_text(out / "points.csv", _csv(result["points"]))
    pts = result["points"]
    arrays = {"ankle_torque_limit_Nm": np.array([p["ankle_torque_limit_Nm"] for p in pts])}
    for fam in ("no_link", "link"):
        if fam in pts[0]:
            arrays[f"{fam}_jump_height_m"] = np.array([p[fam]["jump_height_m"] for p in pts])
            arrays[f"{fam}_converged"] = np.array([bool(p[fam]["converged"]) for p in pts])
    write_npz_atomic(out / "points.npz", arrays)
    write_study_figure(out)
    t = result["timing"]
    print(
        f"study {a.kind}: {len(pts)} points in {t['total_s']:.1f} s (first point's search "
        f"{t['seed_s']:.1f} s, then {t['per_point_s']:.2f} s a point); "
        f"{sum(p['best_family'] == 'link' for p in pts)} points where the link is higher "
        f"-> {a.final_out}"
    )
    return 0
