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
from pathlib import Path

import numpy as np

from jumpctl.exceptions import ResultFileError
from jumpctl.io.atomic import atomic_write_bytes
from jumpctl.io.results import REQUIRED_SUMMARY_KEYS, load_result
from jumpctl.report.page import write_pages

__all__ = ["write_report", "FIGURES"]

JOINTS = ("ankle", "knee", "hip")
PHASE_COLORS = {0: "#e3f2fd", 1: "#fff3e0", 2: "#f1f8e9"}
PHASE_NAMES = {0: "flat foot", 1: "toe pivot", 2: "flight"}
FIGURES = ("joint_angles", "joint_velocities", "torques", "ground_force", "link", "com", "power")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _shade(ax, t: np.ndarray, phase: np.ndarray) -> None:
    start = 0
    labelled = set()
    for i in range(1, len(t) + 1):
        if i == len(t) or phase[i] != phase[start]:
            p = int(phase[start])
            if p in PHASE_COLORS:
                ax.axvspan(
                    t[start],
                    t[min(i, len(t) - 1)],
                    color=PHASE_COLORS[p],
                    lw=0,
                    label=None if p in labelled else PHASE_NAMES[p],
                )
                labelled.add(p)
            start = i


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")  # keeps labels and legends
    return buf.getvalue()


def _torque_limits(summary: dict, v: np.ndarray) -> list[tuple[np.ndarray, np.ndarray] | None]:
    out = []
    for j, name in enumerate(JOINTS):
        a = (summary.get("actuators") or {}).get(name)
        if not a:
            out.append(None)
            continue
        # rebuild the torque-speed line from the stored stall torque and no-load speed
        stall, w0 = a["stall_torque_Nm"], a["no_load_speed_rad_per_s"]
        w = v[:, 3 + j]
        hi = np.minimum(stall * (1 - w / w0), stall)
        lo = np.maximum(-stall * (1 + w / w0), -stall)
        out.append((lo, hi))
    return out


def write_report(result_dir: str | Path) -> list[Path]:
    """Write the figures and the report page into ``result_dir``; returns the written paths.

    Raises:
        ResultFileError: the directory holds no valid result.
    """
    d = Path(result_dir)
    summary, a = load_result(d)
    plt = _plt()
    pngs: dict[Path, bytes] = {}  # rendered first, written last: a failure leaves no figure

    def _save(fig, path: Path) -> None:
        pngs[path] = _png(fig)

    t, q, v, phase = a["t"], a["q"], a["v"], a["phase"]
    fly = phase <= 2
    written = []

    def fig_axes(n=1, title=""):
        fig, axes = plt.subplots(n, 1, figsize=(8, 2.6 * n), sharex=True, squeeze=False)
        for ax in axes[:, 0]:
            _shade(ax, t, phase)
            ax.grid(alpha=0.3)
        axes[0, 0].set_title(title)
        axes[-1, 0].set_xlabel("time [s]")
        return fig, axes[:, 0]

    fig, (ax,) = fig_axes(1, "Joint angles")
    for j, n in enumerate(JOINTS):
        ax.plot(t, np.degrees(q[:, 3 + j]), label=n)
    ax.plot(t, np.degrees(q[:, 2]), "k--", label="foot pitch")
    ax.set_ylabel("[deg]")
    ax.legend(fontsize=8, ncol=4)
    written.append(d / "joint_angles.png")
    _save(fig, written[-1])
    plt.close(fig)

    fig, (ax,) = fig_axes(1, "Joint velocities")
    for j, n in enumerate(JOINTS):
        ax.plot(t, v[:, 3 + j], label=n)
    ax.set_ylabel("[rad/s]")
    ax.legend(fontsize=8)
    written.append(d / "joint_velocities.png")
    _save(fig, written[-1])
    plt.close(fig)

    fig, axes = fig_axes(3, "Joint torques and the actuator limits (torque-speed line)")
    limits = _torque_limits(summary, v)
    for j, (ax, n) in enumerate(zip(axes, JOINTS, strict=True)):
        ax.plot(t, a["tau"][:, j], "C0", label="applied")
        if "tau_cmd" in a:
            ax.plot(t, a["tau_cmd"][:, j], "C1:", label="commanded")
        if limits[j] is not None:
            ax.plot(t, limits[j][0], "r--", lw=0.8, label="limits")
            ax.plot(t, limits[j][1], "r--", lw=0.8)
        ax.set_ylabel(f"{n} [N m]")
    axes[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # off the lines
    written.append(d / "torques.png")
    _save(fig, written[-1])
    plt.close(fig)

    fig, axes = fig_axes(2, "Ground reaction force (phases shaded) and centre of pressure")
    axes[0].plot(t[fly], a["grf"][fly, 1], label="Fz")
    axes[0].plot(t[fly], a["grf"][fly, 0], label="Fx")
    axes[0].axhline(
        summary["mass_kg"] * summary["gravity_mps2"], color="k", lw=0.6, ls=":", label="weight"
    )
    axes[0].set_ylabel("[N]")
    axes[0].legend(fontsize=8, loc="upper right")
    if "cop_x_m" in a:
        axes[1].plot(t, a["cop_x_m"] - q[:, 0], label="COP − toe")
    axes[1].set_ylabel("COP x from toe [m]")
    written.append(d / "ground_force.png")
    _save(fig, written[-1])
    plt.close(fig)

    fig, axes = fig_axes(2, "Biarticular link")
    if "link_length_m" in a:
        axes[0].plot(t, 1e3 * a["link_length_m"])
    axes[0].set_ylabel("length |BC| [mm]")
    axes[1].plot(t, a["link_force_N"])
    axes[1].set_ylabel("tension [N]")
    written.append(d / "link.png")
    _save(fig, written[-1])
    plt.close(fig)

    fig, axes = fig_axes(2, "Centre of mass")
    axes[0].plot(t, a["com_position"][:, 1], label="COM z")
    if "com_height_ref_m" in a and np.isfinite(a["com_height_ref_m"]).any():
        axes[0].plot(t, a["com_height_ref_m"], "k:", label="reference")
    axes[0].set_ylabel("height [m]")
    axes[0].legend(fontsize=8)
    axes[1].plot(t, a["com_velocity"][:, 1], label="vz")
    axes[1].plot(t, a["com_velocity"][:, 0], label="vx")
    axes[1].set_ylabel("velocity [m/s]")
    axes[1].legend(fontsize=8)
    written.append(d / "com.png")
    _save(fig, written[-1])
    plt.close(fig)

    drive = "muscles" if summary.get("model") == "human" else "motors"
    fig, (ax,) = fig_axes(1, f"Joint powers: {drive} and the link (knee to ankle)")
    w = v[:, 3:]
    ax.plot(t, a["tau"][:, 1] * w[:, 1], "C0", label=f"knee {drive[:-1]}")
    ax.plot(t, a["tau"][:, 0] * w[:, 0], "C1", label=f"ankle {drive[:-1]}")
    ax.plot(t, a["tau"][:, 2] * w[:, 2], "C2", label=f"hip {drive[:-1]}")
    if "link_generalized_force_Nm" in a:
        lq = a["link_generalized_force_Nm"]
        ax.plot(t, lq[:, 1] * w[:, 1], "C0--", label="link at knee")
        ax.plot(t, lq[:, 0] * w[:, 0], "C1--", label="link at ankle")
    ax.set_ylabel("[W]")
    ax.legend(fontsize=8, ncol=2)
    written.append(d / "power.png")
    _save(fig, written[-1])
    plt.close(fig)

    for path, data in pngs.items():
        atomic_write_bytes(path, data)
    written += _write_page(d, summary)
    return written


def _fmt(x) -> str:
    if isinstance(x, float):
        return f"{x:.4g}"
    if isinstance(x, dict):
        return ", ".join(f"{k} {_fmt(val)}" for k, val in x.items())
    return str(x)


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
    rows = [(k, _fmt(s[k])) for k in KEYS if k in s]
    table = _validation_table(d)
    figures = FIGURES + (("validation",) if (d / "validation.png").is_file() else ())
    return write_pages(d, "Jump report", rows, figures, table)
