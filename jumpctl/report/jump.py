"""Figures and a one-page report of a result directory (reads files only).

``write_report(DIR)`` writes PNG figures into ``DIR`` — joint angles, joint velocities, torques
against the actuator limits, ground force with the phases shaded, link length and force, COM
height and velocity, and joint powers (knee, ankle, and the power the link takes at the knee and
delivers at the ankle) — and ``report.md`` + ``report.html`` showing them with the summary
numbers. Every file is written through a temporary file and a rename.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from jumpctl.exceptions import ResultFileError
from jumpctl.io.atomic import atomic_write_bytes
from jumpctl.io.results import REQUIRED_SUMMARY_KEYS, load_result
from jumpctl.report.figures import FIGURES, _plt, build_figures
from jumpctl.report.page import write_pages

__all__ = ["write_report", "FIGURES", "plan_replay_table"]


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")  # keeps labels and legends
    return buf.getvalue()


def _load_plan(d: Path, summary: dict) -> dict | None:
    """The plan's nodes of a solve result (``ocp_solution.npz``), or None for other results."""
    f = d / "ocp_solution.npz"
    if not (isinstance(summary.get("plan"), dict) and f.is_file()):
        return None
    try:
        with np.load(f, allow_pickle=False) as z:
            plan = {k: np.asarray(z[k], float) for k in ("t", "q", "tau")}
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
        raise ResultFileError(f"unreadable plan ({exc})", str(f)) from exc
    n = len(plan["t"])
    if plan["q"].shape != (n, 6) or plan["tau"].shape != (n, 3):
        raise ResultFileError(
            f"t, q, tau have shapes {[plan[k].shape for k in ('t', 'q', 'tau')]}, "
            "expected (n,), (n, 6), (n, 3)",
            str(f),
        )
    return plan


def write_report(result_dir: str | Path) -> list[Path]:
    """Write the figures and the report page into ``result_dir``; returns the written paths.

    Raises:
        ResultFileError: the directory holds no valid result.
    """
    d = Path(result_dir)
    summary, a = load_result(d)
    plan = _load_plan(d, summary)
    plt = _plt()
    pngs: dict[Path, bytes] = {}  # rendered first, written last: a failure leaves no figure
    for name, fig in build_figures(summary, a, plan).items():
        pngs[d / f"{name}.png"] = _png(fig)
        plt.close(fig)
    for path, data in pngs.items():
        atomic_write_bytes(path, data)
    return list(pngs) + _write_page(d, summary)


def _fmt(x) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    if isinstance(x, dict):
        return ", ".join(f"{k} {_fmt(val)}" for k, val in x.items())
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_fmt(val) for val in x) + "]"
    return str(x)


#: Sections of a solve summary whose entries get a row each (``checks.max_friction_ratio``).
NESTED = ("checks", "flight")
MISSING = "–"
#: A plan quantity whose replay value is at the summary's top level under another name.
TOP_LEVEL_NAMES = {"apex_m": "com_apex_m"}


def _flat(section: dict) -> dict:
    out = {}
    for k, val in section.items():
        if k in NESTED and isinstance(val, dict):
            out.update({f"{k}.{sub}": x for sub, x in val.items()})
        else:
            out[k] = val
    return out


def plan_replay_table(summary: dict) -> tuple[list[str], list[list[str]]] | None:
    """Plan and replay of a solve result side by side: (header, rows), or None for others.

    A row per quantity either section holds (``checks`` and ``flight`` entries one each). The
    summary's top-level keys are the replay's, so a quantity the replay section leaves out is
    read there. A quantity only one side has shows ``–`` in the other column; a row with no
    value on either side is left out.
    """
    plan, replay = summary.get("plan"), summary.get("replay")
    if not (isinstance(plan, dict) and isinstance(replay, dict)):
        return None
    p, r = _flat(plan), _flat(replay)
    body = []
    for k in list(p) + [k for k in r if k not in p]:
        pv, rv = p.get(k), r.get(k, summary.get(TOP_LEVEL_NAMES.get(k, k)))
        if pv is None and rv is None:
            continue
        body.append([k] + [MISSING if x is None else _fmt(x) for x in (pv, rv)])
    return ["quantity", "plan (optimiser)", "replay (simulator)"], body


KEYS = REQUIRED_SUMMARY_KEYS + (
    "push_duration_s",
    "link_law",
    "link_engagement",
    "link_work_J",
    "max_friction_ratio",
    "friction_cone_violated",
)


def _validation_table(d: Path) -> tuple[list[str], list[list[str]]] | None:
    """The second engine's comparison (``jumpctl validate``'s ``validation.json``), if any."""
    f = d / "validation.json"
    if not f.is_file():
        return None
    try:
        v = json.loads(f.read_text())
        keys = ("jump_height_m", "takeoff_time_s", "toe_slip_m", "max_friction_ratio_push_off")
        from jumpctl.validate.report import trajectory_digest

        digest = trajectory_digest(d)
        stale = (
            " (stale: trajectory.npz changed since)" if v.get("trajectory_sha256") != digest else ""
        )
        head = ["quantity", "jumpctl"] + [f"MuJoCo {m}{stale}" for m in v["modes"]]
        body = [
            [k, _fmt(v["project"][k])] + [_fmt(r["mujoco"][k]) for r in v["modes"].values()]
            for k in keys
        ]
        conds = [r.get("conditioning") for r in v["modes"].values()]
        if any(c is not None for c in conds):
            eps = next(c for c in conds if c is not None)["perturbation_rad"]
            body.append(
                [f"open-loop jump change per {eps:g} rad start error", ""]
                + [
                    ""
                    if c is None or c["max_relative_change"] is None
                    else f"{c['max_relative_change'] * 100:.2f} %"
                    + (" (ill-conditioned)" if c["ill_conditioned"] else "")
                    for c in conds
                ]
            )
        lin = (v.get("project_open_loop_linearisation") or {}).get("stance_growth_per_joint")
        if lin is not None or any(c is not None for c in conds):
            body.append(
                [
                    "open-loop growth of a start error by take-off",
                    "" if lin is None else f"{lin:.1f}x (linearised)",
                ]
                + ["" if c is None else f"{c['max_growth']:.1f}x" for c in conds]
            )
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as exc:
        raise ResultFileError(f"unreadable validation ({exc!r})", str(f)) from exc
    return head, body


def _write_page(d: Path, s: dict) -> list[Path]:
    tables = []
    both = plan_replay_table(s)
    shown = set()
    if both is not None:
        tables.append(("Plan and replay", *both))
        # the top-level copies of the replay's numbers are in that table
        shown = {row[0].removeprefix("checks.") for row in both[1]}
    # a quantity this kind of result does not have (None) gets no row
    rows = [(k, _fmt(s[k])) for k in KEYS if s.get(k) is not None and k not in shown]
    validation = _validation_table(d)
    if validation is not None:
        tables.append(("Second engine (jumpctl validate)", *validation))
    figures = FIGURES + (("validation",) if (d / "validation.png").is_file() else ())
    return write_pages(d, "Jump report", rows, figures, tables)
