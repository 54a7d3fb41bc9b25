"""Figures and a report page of a sweep directory (``jumpctl sweep`` output; reads files only).

* ``heatmap_subjectN.png`` — jump height over (activation instant, tendon stiffness) for each
  subject (up to four), with each stiffness's optimal instant marked; the y axis is k_AT on a
  log scale, the x axis the activation time with the knee angle at activation on top.
* ``stiffness.png`` — best jump height (optimal timing) over k_AT for every subject.
* ``fig4.png`` — the chapter's Fig. 4: per subject, the height at its own stiffness (dark) and
  at its optimal stiffness (whole bar), the difference in per cent, and the ratio of optimal to
  own stiffness (line, right axis); subjects ordered by that ratio.
* ``report.md`` / ``report.html`` with the summary numbers.
* ``stiffness_spread.png`` (:func:`write_stiffness_spread`, for a stiffness study of
  :mod:`jumpctl.study.stiffness`) — the height over k_AT for every (k_GA, b) assumption, with the
  literature's own-stiffness ranges.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from jumpctl.exceptions import ResultFileError
from jumpctl.io.atomic import atomic_write_bytes
from jumpctl.report.page import write_pages
from jumpctl.study.sweep import load_cases

__all__ = ["is_sweep_dir", "write_sweep_report", "write_stiffness_spread"]


def is_sweep_dir(d: str | Path) -> bool:
    """Whether ``d`` holds a sweep (``summary.json`` of kind ``sweep``)."""
    p = Path(d) / "summary.json"
    if not p.is_file():
        return False
    try:
        return json.loads(p.read_text()).get("kind") == "sweep"
    except (json.JSONDecodeError, UnicodeDecodeError, AttributeError):
        return False


def _save(fig, path: Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    atomic_write_bytes(path, buf.getvalue())
    return path


def write_sweep_report(sweep_dir: str | Path) -> list[Path]:
    """Write the sweep figures and page into ``sweep_dir``; returns the written paths.

    Raises:
        ResultFileError: missing or corrupt ``summary.json`` / ``cases.csv``.
    """
    d = Path(sweep_dir)
    try:
        s = json.loads((d / "summary.json").read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ResultFileError(f"no readable sweep summary ({exc})", str(d)) from exc
    if not (d / "cases.csv").is_file():
        raise ResultFileError("missing cases.csv", str(d))
    rows = load_cases(d / "cases.csv")
    subjects = s.get("subjects") or []
    if not subjects:
        raise ResultFileError("the sweep summary lists no subjects", str(d / "summary.json"))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written: list[Path] = []
    names: list[str] = []
    for sub in subjects[:4]:
        i = sub["subject"]
        mine = [r for r in rows if r["subject"] == i and "-kown-" not in r["case_id"]]
        ks = sorted({r["k_at_N_per_m"] for r in mine})
        ts = sorted({r["activation_time_s"] for r in mine})
        H = np.full((len(ks), len(ts)), np.nan)
        for r in mine:
            H[ks.index(r["k_at_N_per_m"]), ts.index(r["activation_time_s"])] = r["jump_height_m"]
        fig, ax = plt.subplots(figsize=(8, 4.5))
        ke = np.geomspace(ks[0], ks[-1], len(ks))
        lk = np.log10(ke)
        dlk = (lk[1] - lk[0]) / 2 if len(lk) > 1 else 0.5
        dt = (ts[1] - ts[0]) / 2 if len(ts) > 1 else 0.01
        im = ax.imshow(
            H,
            origin="lower",
            aspect="auto",
            extent=[ts[0] - dt, ts[-1] + dt, lk[0] - dlk, lk[-1] + dlk],
            cmap="viridis",
        )
        fig.colorbar(im, ax=ax, label="jump height [m]")
        per = sub.get("per_stiffness", [])
        bt = [p.get("best_activation_time_s") for p in per]
        bk = [np.log10(p["k_at_N_per_m"]) for p in per]
        ax.plot(bt, bk, "w.-", label="optimal instant per stiffness")
        ax.plot(
            [sub["optimal_activation_time_s"]],
            [np.log10(sub["optimal_k_at_N_per_m"])],
            "r*",
            ms=14,
            label="optimum",
        )
        if sub.get("own_k_at_N_per_m"):
            ax.axhline(np.log10(sub["own_k_at_N_per_m"]), color="w", ls="--", label="own k_AT")
        ax.set_xlabel("activation time [s]")
        ax.set_ylabel("log10 k_AT [N/m]")
        # knee angle at activation along the top axis (from the cases at the optimal stiffness)
        knee = {}
        for r in mine:
            if np.isfinite(r["activation_knee_angle_deg"]):
                knee.setdefault(r["activation_time_s"], r["activation_knee_angle_deg"])
        if knee:
            top = ax.secondary_xaxis("top")
            top.set_xticks(list(knee))
            top.set_xticklabels([f"{knee[t]:.0f}" for t in knee], fontsize=7)
            top.set_xlabel("knee flexion at activation [deg]")
        ax.legend(loc="lower left", fontsize=8)
        ax.set_title(
            f"subject {i}: {sub['height_m']:.3f} m, {sub['mass_kg']:.1f} kg", fontsize=10, pad=28
        )
        fig.tight_layout()
        name = f"heatmap_subject{i}"
        written.append(_save(fig, d / f"{name}.png"))
        names.append(name)
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for sub in subjects:
        per = sub.get("per_stiffness", [])
        ax.semilogx(
            [p["k_at_N_per_m"] for p in per],
            [p["best_jump_height_m"] for p in per],
            ".-",
            label=f"subject {sub['subject']}",
        )
    ax.set_xlabel("k_AT, both legs [N/m]")
    ax.set_ylabel("jump height at optimal timing [m]")
    ax.grid(alpha=0.3, which="both")
    if len(subjects) <= 10:
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    written.append(_save(fig, d / "stiffness.png"))
    names.append("stiffness")
    plt.close(fig)
    own = [x for x in subjects if x.get("own_k_at_N_per_m")]
    if own:
        own = sorted(own, key=lambda x: x["stiffness_ratio_optimal_to_own"])
        x = np.arange(len(own))
        h_opt = np.array([o["optimal_jump_height_m"] for o in own])
        h_own = np.array([o["own_jump_height_m"] for o in own])
        fig, ax = plt.subplots(figsize=(8, 4))
        ax.bar(x, h_opt, color="#90caf9", label="at the optimal stiffness (simulated)")
        ax.bar(x, h_own, color="#1565c0", label="at the own stiffness (simulated)")
        for xi, a, b in zip(x, h_own, h_opt, strict=True):
            if a > 0:
                ax.text(xi, b, f"{100 * (b - a) / a:+.0f}%", ha="center", va="bottom", fontsize=8)
        ax.set_xticks(x)
        ax.set_xticklabels([str(o["subject"]) for o in own])
        ax.set_xlabel("subject (ordered by optimal / own stiffness)")
        ax.set_ylabel("jump height [m]")
        ax2 = ax.twinx()
        ax2.plot(x, [o["stiffness_ratio_optimal_to_own"] for o in own], "k-o", lw=2)
        ax2.set_ylabel("optimal / own k_AT")
        ax.legend(loc="upper left", fontsize=8)
        ax.set_title("Fig. 4 of the chapter, for the virtual cohort")
        fig.tight_layout()
        written.append(_save(fig, d / "fig4.png"))
        names.append("fig4")
        plt.close(fig)
    keys = [
        "n_subjects",
        "n_cases",
        "n_failed",
        "wall_time_s",
        "activation_optimum_interior_all",
        "stiffness_optimum_interior_all",
    ]
    rows_tab = [
        (k, f"{v:.4g}" if isinstance(v, float) else str(v)) for k in keys for v in [s.get(k)]
    ]
    for k, v in (s.get("cohort") or {}).items():
        rows_tab.append((f"cohort.{k}", f"{v:.4g}" if isinstance(v, float) else str(v)))
    sub_rows = [
        (
            str(x["subject"]),
            f"{x['optimal_k_at_N_per_m']:.3g}",
            f"{x['optimal_jump_height_m']:.3f}",
            f"{x['optimal_knee_angle_deg']:.1f}",
            f"{x.get('own_k_at_N_per_m') or float('nan'):.3g}",
            f"{x.get('own_jump_height_m') or float('nan'):.3f}",
        )
        for x in subjects
    ]
    head = ("subject", "optimal k_AT [N/m]", "optimal h [m]", "knee at opt. [deg]", "own k_AT",
            "h at own k [m]")  # fmt: skip
    return written + write_pages(d, "Sweep report", rows_tab, names, [("", head, sub_rows)])


def write_stiffness_spread(study_dir: str | Path) -> Path:
    """Fig. 4's height-versus-stiffness curve over the stiffness study's assumptions.

    Reads ``summary.json`` of a stiffness study (:mod:`jumpctl.study.stiffness`) and writes
    ``stiffness_spread.png``: the best jump height (optimal timing) over k_AT for every
    (k_GA, b) — colour by k_GA, line style by b — with each optimum marked and each source's
    own-stiffness range shaded (a source read as series stiffness gives one range per k_GA,
    drawn as a bar in that k_GA's colour).

    Raises:
        ResultFileError: missing or corrupt ``summary.json``, or not a stiffness study.
    """
    d = Path(study_dir)
    try:
        s = json.loads((d / "summary.json").read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ResultFileError(f"no readable stiffness-study summary ({exc})", str(d)) from exc
    if not isinstance(s, dict) or s.get("kind") != "stiffness-study" or not s.get("combos"):
        raise ResultFileError("not a stiffness study (kind, combos)", str(d / "summary.json"))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k_gas = sorted({c["k_ga_N_per_m"] for c in s["combos"]})
    dampings = sorted({c["damping_N_s_per_m"] for c in s["combos"]})
    cmap = plt.get_cmap("viridis")
    colour = {k: cmap(i / max(len(k_gas) - 1, 1) * 0.9) for i, k in enumerate(k_gas)}
    styles = ["-", "--", ":", "-."]
    style = {b: styles[i % len(styles)] for i, b in enumerate(dampings)}
    fig, ax = plt.subplots(figsize=(11, 5))
    bands = plt.get_cmap("tab10")
    ymax = max(
        (p["best_jump_height_m"] for c in s["combos"] for p in c["curve"]
         if p["best_jump_height_m"] is not None and np.isfinite(p["best_jump_height_m"])),
        default=1.0,
    )  # fmt: skip
    for n, src in enumerate(s["sources"]):
        rows = [r for r in s["rows"] if r["source"] == src["key"]]
        if src.get("element") == "tendon" and rows:
            lo, hi = rows[0]["own_k_at_low_N_per_m"], rows[0]["own_k_at_high_N_per_m"]
            ax.axvspan(lo, hi, color=bands(n), alpha=0.15, label=f"own: {src['label']}")
            continue
        first = True
        for k in k_gas:
            r = next((r for r in rows if r["k_ga_N_per_m"] == k), None)
            if r is None or r["own_k_at_low_N_per_m"] is None or r["own_k_at_high_N_per_m"] is None:
                continue
            y = -0.02 * ymax * (1 + k_gas.index(k))
            ax.plot(
                [r["own_k_at_low_N_per_m"], r["own_k_at_high_N_per_m"]], [y, y],
                color=colour[k], lw=4, solid_capstyle="butt",
                label=f"own: {src['label']} (per k_GA)" if first else None,
            )  # fmt: skip
            first = False
    for c in s["combos"]:
        ks = [p["k_at_N_per_m"] for p in c["curve"]]
        hs = [p["best_jump_height_m"] for p in c["curve"]]
        col, ls = colour[c["k_ga_N_per_m"]], style[c["damping_N_s_per_m"]]
        ax.semilogx(ks, hs, ls, color=col, lw=1.5)
        ax.plot(
            [c["optimal_k_at_N_per_m"]], [c["optimal_jump_height_m"]], "o", color=col,
            mfc="white" if not c["stiffness_optimum_interior"] else col, ms=6,
        )  # fmt: skip
    for k in k_gas:
        ax.plot([], [], "-", color=colour[k], label=f"k_GA {k / 1e6:.3g} MN/m")
    for b in dampings:
        ax.plot([], [], style[b], color="0.3", label=f"b {b:.0f} N·s/m")
    nl = s.get("no_link_jump_height_m")
    if nl is not None:
        ax.axhline(nl, color="0.5", lw=0.8)
        ax.text(ax.get_xlim()[0], nl, " no link", va="bottom", fontsize=7, color="0.4")
    ax.set_xlabel("k_AT, both legs [N/m]")
    ax.set_ylabel("jump height at optimal timing [m]")
    ax.set_title("Height vs tendon stiffness over the assumptions (dots: optima; open: grid edge)",
                 fontsize=10)  # fmt: skip
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    path = _save(fig, d / "stiffness_spread.png")
    plt.close(fig)
    return path
