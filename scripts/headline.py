"""The chapter's headline, re-run: conventional robot vs biarticular robot, same controller.

For the chapter's actuators (RE 40 + 1:8 at every joint) and for weaker ankle motors, runs
``jumpctl.simulate`` without the link and with the link over a grid of activation instants
(knee angle) and stiffnesses, like the chapter's design study. Each run uses the shortest
push-off the actuators allow (``find_push_duration``). Writes into OUT:

* ``headline.csv``: one row per run (actuators, link settings, jump height, works);
* ``headline.json``: per actuator setting, the conventional height, the best biarticular height
  and where it is, and the chapter's 0.11 m / 0.13 m;
* ``power.csv`` and ``power.png``: knee and ankle motor power and the power the link takes at
  the knee and delivers at the ankle, for the conventional run and the best biarticular run of
  the weakest-ankle setting (where the link pays).

Usage: python scripts/headline.py [--out runs/headline] [--quick]
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import numpy as np

from jumpctl import LinkParams, SimulationConfig, simulate
from jumpctl.exceptions import ParameterError
from jumpctl.model.actuators import ActuatorSet, default_actuators
from jumpctl.model.leg import LegModel
from jumpctl.model.link import Activation
from jumpctl.sim.robot import SimulationResult

KNEE_DEG = (90.0, 70.0, 55.0, 40.0)  # 90 > the squat's 70 deg: engaged from the start
STIFFNESS = (3000.0, 10000.0, 30000.0)
ANKLE_LIMITS = (None, 10.0, 6.0)  # [N m]; None = the chapter's 20 N m


def actuators(ankle_limit_Nm: float | None) -> ActuatorSet:
    return default_actuators(ankle_torque_limit_Nm=ankle_limit_Nm)


def _row(s: dict) -> dict:
    return {
        "jump_height_m": s["jump_height_m"],
        "push_duration_s": s["push_duration_s"],
        "takeoff_time_s": s["takeoff_time_s"],
        "knee_positive_work_J": s["positive_work_J"]["knee"],
        "ankle_positive_work_J": s["positive_work_J"]["ankle"],
        "link_work_at_knee_J": s["link_work_J"]["knee"],
        "link_work_at_ankle_J": s["link_work_J"]["ankle"],
        "max_link_force_N": s["max_link_force_N"],
    }


def build_runs(knee_deg=KNEE_DEG, stiffness=STIFFNESS, ankle_limits=ANKLE_LIMITS):
    rows, best = [], {}
    for ank in ankle_limits:
        acts = actuators(ank)
        leg = LegModel(armature_kg_m2=acts.armature())
        label = "20 (chapter)" if ank is None else f"{ank:g}"
        base = simulate(SimulationConfig(link=None, actuators=acts), leg)
        rows.append(
            {
                "ankle_limit_Nm": label,
                "link": False,
                "activation_knee_deg": None,
                "stiffness_N_per_m": None,
                **_row(base.summary),
            }
        )
        top = (base.summary["jump_height_m"], None, base)
        for k in stiffness:
            for kn in knee_deg:
                cfg = SimulationConfig(
                    link=LinkParams(k, 20.0),
                    actuators=acts,
                    activation=Activation(knee_angle_rad=math.radians(kn)),
                )
                try:
                    r = simulate(cfg, leg)
                except ParameterError:
                    continue  # the knee never extends through that angle before take-off
                rows.append(
                    {
                        "ankle_limit_Nm": label,
                        "link": True,
                        "activation_knee_deg": kn,
                        "stiffness_N_per_m": k,
                        **_row(r.summary),
                    }
                )
                if r.summary["jump_height_m"] > top[0]:
                    top = (r.summary["jump_height_m"], (kn, k), r)
        best[label] = {"conventional": base, "best": top}
    return rows, best


def _power(result: SimulationResult) -> dict[str, np.ndarray]:
    a = result.arrays
    v = a["v"][:, 3:]
    return {
        "t_s": a["t"],
        "ankle_motor_W": a["tau"][:, 0] * v[:, 0],
        "knee_motor_W": a["tau"][:, 1] * v[:, 1],
        "link_at_ankle_W": a["link_generalized_force_Nm"][:, 0] * v[:, 0],
        "link_at_knee_W": a["link_generalized_force_Nm"][:, 1] * v[:, 1],
        "phase": a["phase"],
    }


def _plot(out: Path, runs: dict[str, SimulationResult], title: str) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:  # pragma: no cover - matplotlib is a dependency
        return
    fig, axes = plt.subplots(1, len(runs), figsize=(11, 4), sharey=True)
    for ax, (name, r) in zip(np.atleast_1d(axes), runs.items(), strict=True):
        p = _power(r)
        stance = p["phase"] <= 1
        t = p["t_s"][stance]
        for key, style in (
            ("knee_motor_W", "C0-"),
            ("ankle_motor_W", "C1-"),
            ("link_at_knee_W", "C0--"),
            ("link_at_ankle_W", "C1--"),
        ):
            ax.plot(t, p[key][stance], style, label=key.replace("_W", " [W]").replace("_", " "))
        ax.axhline(0, color="k", lw=0.5)
        ax.set_title(f"{name}: {r.summary['jump_height_m']:.3f} m")
        ax.set_xlabel("time [s]")
    np.atleast_1d(axes)[0].set_ylabel("power [W]")
    np.atleast_1d(axes)[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out / "power.png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("runs/headline"))
    ap.add_argument("--quick", action="store_true", help="a 2 x 2 grid (for a smoke test)")
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    grid = ((90.0, 55.0), (3000.0, 30000.0)) if a.quick else (KNEE_DEG, STIFFNESS)
    rows, best = build_runs(*grid)
    with open(a.out / "headline.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    res = {"chapter_hardware_m": {"conventional": 0.11, "biarticular": 0.13, "ratio": 0.13 / 0.11}}
    for label, b in best.items():
        h0 = b["conventional"].summary["jump_height_m"]
        h1, where, _ = b["best"]
        res[f"ankle_limit_{label}_Nm"] = {
            "conventional_m": h0,
            "biarticular_best_m": h1,
            "ratio": h1 / h0,
            "best_activation_knee_deg": where[0] if where else None,
            "best_stiffness_N_per_m": where[1] if where else None,
        }
    (a.out / "headline.json").write_text(json.dumps(res, indent=2) + "\n")
    weakest = list(best)[-1]
    pair = {"conventional": best[weakest]["conventional"], "biarticular": best[weakest]["best"][2]}
    p0, p1 = _power(pair["conventional"]), _power(pair["biarticular"])
    n = min(len(p0["t_s"]), len(p1["t_s"]))
    keys = [k for k in p0 if k not in ("t_s", "phase")]
    with open(a.out / "power.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["t_s"] + [f"conventional_{k}" for k in keys] + [f"biarticular_{k}" for k in keys]
        )
        for i in range(n):
            w.writerow([p0["t_s"][i]] + [p0[k][i] for k in keys] + [p1[k][i] for k in keys])
    _plot(a.out, pair, f"ankle motor limited to {weakest} N m: stance powers")
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
