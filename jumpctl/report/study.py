"""The figure of a design study (``jumpctl study``), drawn from its ``summary.json``."""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["write_study_figure"]

_LABELS = {"no_link": "without the link", "link": "with the link (stiffness, activation free)"}


def write_study_figure(study_dir: str | Path) -> Path:
    """``study.png``: the optimal jump height of each family over the study's parameter.

    Reads ``summary.json`` of the directory; a point whose optimum did not converge is drawn
    hollow.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = Path(study_dir)
    s = json.loads((d / "summary.json").read_text())
    pts = s["points"]
    x = [p["ankle_torque_limit_Nm"] for p in pts]
    fig, ax = plt.subplots(figsize=(7.0, 4.2), constrained_layout=True)
    for fam, marker in (("no_link", "s"), ("link", "o")):
        if fam not in pts[0]:
            continue
        ys = [p[fam]["jump_height_m"] if p[fam]["success"] else float("nan") for p in pts]
        ok = [p[fam]["success"] and p[fam]["converged"] for p in pts]
        ax.plot(x, ys, "-", color="C0" if fam == "link" else "C1", label=_LABELS[fam])
        ax.plot([a for a, o in zip(x, ok, strict=True) if o],
                [b for b, o in zip(ys, ok, strict=True) if o],
                marker, color="C0" if fam == "link" else "C1")  # fmt: skip
        ax.plot([a for a, o in zip(x, ok, strict=True) if not o],
                [b for b, o in zip(ys, ok, strict=True) if not o],
                marker, mfc="none", color="C0" if fam == "link" else "C1")  # fmt: skip
    ax.set_xlabel("ankle torque limit [N·m]")
    ax.set_ylabel("optimal jump height [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", frameon=True)
    out = d / "study.png"
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
