"""The figures of a jump report, built from a result's arrays (no file written here).

Every legend sits to the right of its axes, off the curves; ``fig.savefig(...,
bbox_inches="tight")`` keeps it in the picture. A solve result also has its plan (the
optimiser's nodes, ``ocp_solution.npz``): the joint angles and torques show its nodes as dots
beside the replayed curves.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FIGURES", "build_figures", "legend_outside"]

JOINTS = ("ankle", "knee", "hip")
PHASE_COLORS = {0: "#e3f2fd", 1: "#fff3e0", 2: "#f1f8e9"}
PHASE_NAMES = {0: "flat foot", 1: "toe pivot", 2: "flight"}
FIGURES = ("joint_angles", "joint_velocities", "torques", "ground_force", "link", "com", "power")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def legend_outside(ax, **kwargs) -> None:
    """A legend to the right of ``ax``, its top level with the axes' top: never over the data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8, **kwargs)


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


def build_figures(summary: dict, a: dict, plan: dict | None = None) -> dict:
    """The report's matplotlib figures, by name (:data:`FIGURES`); the caller closes them.

    Args:
        summary: ``summary.json`` of the result.
        a: ``trajectory.npz`` arrays.
        plan: The plan's nodes (``t``, ``q``, ``tau``) of a solve result, drawn as dots.
    """
    plt = _plt()
    t, q, v, phase = a["t"], a["q"], a["v"], a["phase"]
    fly = phase <= 2
    figs = {}
    replay = "replay" if plan is not None else None

    def fig_axes(n=1, title=""):
        fig, axes = plt.subplots(n, 1, figsize=(8, 2.6 * n), sharex=True, squeeze=False)
        for ax in axes[:, 0]:
            _shade(ax, t, phase)
            ax.grid(alpha=0.3)
        axes[0, 0].set_title(title)
        axes[-1, 0].set_xlabel("time [s]")
        return fig, axes[:, 0]

    fig, (ax,) = fig_axes(1, "Joint angles" + (" (lines: replay, dots: plan)" if plan else ""))
    for j, n in enumerate(JOINTS):
        ax.plot(t, np.degrees(q[:, 3 + j]), f"C{j}", label=n)
        if plan is not None:
            ax.plot(plan["t"], np.degrees(plan["q"][:, 3 + j]), f"C{j}.", ms=3)
    ax.plot(t, np.degrees(q[:, 2]), "k--", label="foot pitch")
    ax.set_ylabel("[deg]")
    legend_outside(ax)
    figs["joint_angles"] = fig

    fig, (ax,) = fig_axes(1, "Joint velocities")
    for j, n in enumerate(JOINTS):
        ax.plot(t, v[:, 3 + j], label=n)
    ax.set_ylabel("[rad/s]")
    legend_outside(ax)
    figs["joint_velocities"] = fig

    fig, axes = fig_axes(3, "Joint torques and the actuator limits (torque-speed line)")
    limits = _torque_limits(summary, v)
    for j, (ax, n) in enumerate(zip(axes, JOINTS, strict=True)):
        ax.plot(t, a["tau"][:, j], "C0", label=replay or "applied")
        if "tau_cmd" in a:
            ax.plot(t, a["tau_cmd"][:, j], "C1:", label="commanded")
        if plan is not None:
            ax.plot(plan["t"], plan["tau"][:, j], "k.", ms=3, label="plan (nodes)")
        if limits[j] is not None:
            ax.plot(t, limits[j][0], "r--", lw=0.8, label="limits")
            ax.plot(t, limits[j][1], "r--", lw=0.8)
        ax.set_ylabel(f"{n} [N m]")
    legend_outside(axes[0])
    figs["torques"] = fig

    fig, axes = fig_axes(2, "Ground reaction force (phases shaded) and centre of pressure")
    axes[0].plot(t[fly], a["grf"][fly, 1], label="Fz")
    axes[0].plot(t[fly], a["grf"][fly, 0], label="Fx")
    axes[0].axhline(
        summary["mass_kg"] * summary["gravity_mps2"], color="k", lw=0.6, ls=":", label="weight"
    )
    axes[0].set_ylabel("[N]")
    legend_outside(axes[0])
    if "cop_x_m" in a:
        axes[1].plot(t, a["cop_x_m"] - q[:, 0], label="COP − toe")
    axes[1].set_ylabel("COP x from toe [m]")
    figs["ground_force"] = fig

    fig, axes = fig_axes(2, "Biarticular link")
    if "link_length_m" in a:
        axes[0].plot(t, 1e3 * a["link_length_m"])
    axes[0].set_ylabel("length |BC| [mm]")
    axes[1].plot(t, a["link_force_N"])
    axes[1].set_ylabel("tension [N]")
    figs["link"] = fig

    fig, axes = fig_axes(2, "Centre of mass")
    axes[0].plot(t, a["com_position"][:, 1], label="COM z")
    if "com_height_ref_m" in a and np.isfinite(a["com_height_ref_m"]).any():
        axes[0].plot(t, a["com_height_ref_m"], "k:", label="reference")
    axes[0].set_ylabel("height [m]")
    legend_outside(axes[0])
    axes[1].plot(t, a["com_velocity"][:, 1], label="vz")
    axes[1].plot(t, a["com_velocity"][:, 0], label="vx")
    axes[1].set_ylabel("velocity [m/s]")
    legend_outside(axes[1])
    figs["com"] = fig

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
    legend_outside(ax)
    figs["power"] = fig
    return figs
