"""Where does the link pay? Optimal jumps with and without the biarticular link.

With jumpctl's optimal control (``jumpctl.ocp.multistart.solve_jump``: every phase layout, two
guesses each) this script measures, under the same actuators:

1. the optimal jump with and without the link for the chapter's actuators;
2. the same as the ankle motor is weakened from the default (20 N·m) down to none;
3. the same over the supply voltage;
4. the optimal jump over a fixed stiffness on a log range, for the default and for a weak-ankle
   robot (6 N·m), to see whether an interior optimum exists;
5. the co-optimised jump against the best point of a grid sweep of ``jumpctl simulate`` over
   (activation knee angle, stiffness) — the optimum must be at least as high.

Writes ``OUT/link_study.csv`` (one row per solve), ``OUT/link_study.json`` and
``OUT/link_study.png``. Usage: python scripts/link_study.py [--out runs/link_study] [--quick]
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
from jumpctl.ocp.jump import JumpOcpSettings
from jumpctl.ocp.mesh import MAX_REFINEMENTS, MESH_TOL, refine_jump
from jumpctl.ocp.multistart import solve_jump

from jumpctl.exceptions import JumpctlError
from jumpctl.model.actuators import default_actuators
from jumpctl.model.leg import LegModel
from jumpctl.model.link import Activation, LinkParams
from jumpctl.sim.robot import SimulationConfig, simulate


def actuators(ankle_Nm: float | None = None, voltage_V: float | None = None):
    """Chapter's actuators with an optional ankle cap (0 = no ankle motor) and supply voltage."""
    return default_actuators(
        supply_voltage_V=voltage_V,
        ankle_torque_limit_Nm=ankle_Nm if ankle_Nm else None,
        ankle_motor=ankle_Nm is None or ankle_Nm > 0,
    )


def optimum(acts, link: bool, stiffness: float | None = None, nodes: int = 15) -> dict:
    """Best optimal jump height [m] (NaN if infeasible) on a refined mesh, its link settings.

    The best start of the multistart is refined as ``jumpctl solve`` does (its defaults);
    ``resolution`` is the relative apex change of the last refinement round.
    """
    base = JumpOcpSettings(actuators=acts, nodes=nodes, stiffness_N_per_m=stiffness)
    if not link:
        layouts = ("no_link",)
    elif stiffness is None:
        layouts = ("no_link", "flat", "toe")  # optional link: may stay idle
    else:
        layouts = ("flat", "toe")
    leg = LegModel(armature_kg_m2=acts.armature())
    standing = leg.standing_com_height_m
    try:
        sol, table = solve_jump(base, layouts)
        sol, mesh = refine_jump(leg, sol, MESH_TOL, MAX_REFINEMENTS)
    except JumpctlError as exc:
        return {
            "jump_height_m": float("nan"),
            "layout": None,
            "stiffness_N_per_m": None,
            "activation_time_s": None,
            "note": str(exc)[:120],
            "intervals": None,
            "resolution": None,
            "mesh_converged": False,
        }
    return {
        "jump_height_m": sol.apex_m - standing,
        "intervals": sol.n_intervals,
        # the apex change of the last refinement round: no difference below it is a finding
        "resolution": mesh["apex_change_last_round"],
        "mesh_converged": mesh["converged"],
        "layout": sol.settings.layout,
        "stiffness_N_per_m": sol.stiffness_N_per_m,
        "activation_time_s": sol.activation_time_s,
        "note": "",
    }


#: The non-physical constraints of the jump problem, each switched off alone (``--costs``).
MODELLING_CHOICES = {
    "as modelled (defaults)": {},
    "trunk range off (-90..90 deg)": {"trunk_pitch_range_rad": (-math.pi / 2, math.pi / 2)},
    "CoP margin 0 (COP anywhere on the foot)": {"cop_margin_m": 0.0},
    "free squat (knee 40..110 deg) instead of the fixed squat": {
        "free_squat_knee_range_rad": (math.radians(40.0), math.radians(110.0))
    },
    "angular-momentum bound off": {"max_angular_momentum": None},
    "countermovement allowed": {"allow_countermovement": True},
    "flight not planned (stop-before-limit rule)": {"flight": "none"},
    "friction margin 0 (plan on the cone's edge)": {"friction_margin": 0.0},
}


def modelling_costs(acts, layouts: tuple[str, ...], choices=tuple(MODELLING_CHOICES)) -> list:
    """The refined optimum with each of ``choices`` (:data:`MODELLING_CHOICES`) switched off."""
    leg = LegModel(armature_kg_m2=acts.armature())
    out = []
    for label in choices:
        change = MODELLING_CHOICES[label]
        base = replace(JumpOcpSettings(actuators=acts), **change)
        try:
            sol, _ = solve_jump(base, layouts)
            sol, mesh = refine_jump(leg, sol, MESH_TOL, MAX_REFINEMENTS)
            row = {
                "choice": label,
                "jump_height_m": sol.apex_m - leg.standing_com_height_m,
                "layout": sol.settings.layout,
                "intervals": sol.n_intervals,
                "resolution": mesh["apex_change_last_round"],
                "mesh_converged": mesh["converged"],
            }
        except JumpctlError as exc:
            row = {"choice": label, "jump_height_m": float("nan"), "note": str(exc)[:160]}
        print("cost", label, layouts, row, flush=True)
        out.append(row)
    return out


def grid_best(knee_deg, stiffness) -> dict:
    """Best point of a simulate() grid over activation knee angle × stiffness."""
    acts = actuators()
    leg = LegModel(armature_kg_m2=acts.armature())
    best = {
        "jump_height_m": simulate(SimulationConfig(link=None), leg).summary["jump_height_m"],
        "knee_deg": None,
        "stiffness_N_per_m": None,
    }
    for k in stiffness:
        for kn in knee_deg:
            try:
                s = simulate(
                    SimulationConfig(
                        link=LinkParams(k, 20.0),
                        activation=Activation(knee_angle_rad=math.radians(kn)),
                    ),
                    leg,
                ).summary
            except JumpctlError:
                continue
            if s["jump_height_m"] > best["jump_height_m"]:
                best = {"jump_height_m": s["jump_height_m"], "knee_deg": kn, "stiffness_N_per_m": k}
    return best


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("runs/link_study"))
    ap.add_argument("--quick", action="store_true", help="fewer points (smoke test)")
    ap.add_argument(
        "--costs",
        action="store_true",
        help="only the cost of each modelling choice (default robot; no ankle motor, with "
        "and without the link)",
    )
    ap.add_argument(
        "--costs-set",
        action="append",
        default=None,
        help="with --costs: only this set (repeatable): 'no ankle motor, no link', 'no ankle "
        "motor, link', 'default robot, link layouts', 'default robot, no link'",
    )
    a = ap.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    if a.costs:
        # the claim first: which choice makes "no ankle motor: no jump without the link" true
        no_ankle = (
            "as modelled (defaults)",
            "free squat (knee 40..110 deg) instead of the fixed squat",
            "countermovement allowed",
            "trunk range off (-90..90 deg)",
        )
        default = [c for c in MODELLING_CHOICES if "free squat" not in c and "as mod" not in c]
        res = {}
        for key, acts, layouts, choices in (
            ("no ankle motor, no link", actuators(0.0), ("no_link",), no_ankle),
            ("no ankle motor, link", actuators(0.0), ("flat", "toe"), no_ankle[:1]),
            ("default robot, link layouts", actuators(), ("flat", "toe"), no_ankle[:1]),
            ("default robot, no link", actuators(), ("no_link",), default),
        ):
            if a.costs_set and key not in a.costs_set:
                continue
            res[key] = modelling_costs(acts, layouts, choices)
            (a.out / "modelling_costs.json").write_text(json.dumps(res, indent=2, default=float))
        return 0
    ankles = (None, 10.0, 6.0, 3.0, 0.0) if not a.quick else (None, 6.0)
    volts = (48.0, 36.0, 24.0) if not a.quick else (48.0, 24.0)
    ks = (1000.0, 3000.0, 10000.0, 30000.0) if not a.quick else (3000.0, 30000.0)
    rows = []

    def add(study, label, acts, **kw):
        for link in (False, True):
            r = optimum(acts, link, **kw)
            rows.append({"study": study, "setting": label, "link": link, **r})
            print(
                study,
                label,
                "link" if link else "no link",
                f"{r['jump_height_m']:.4f}",
                r["layout"],
                r["stiffness_N_per_m"],
                r["intervals"],
                r["resolution"],
                flush=True,
            )

    for ank in ankles:
        add("ankle_limit_Nm", "20 (default)" if ank is None else f"{ank:g}", actuators(ank))
    for v in volts[1:]:
        add("supply_voltage_V", f"{v:g}", actuators(voltage_V=v))
    for robot, ank in (("default", None), ("weak ankle 6 N m", 6.0)):
        for k in ks:
            r = optimum(actuators(ank), True, stiffness=k)
            rows.append(
                {"study": f"fixed_stiffness ({robot})", "setting": f"{k:g}", "link": True, **r}
            )
            print("fixed stiffness", robot, k, f"{r['jump_height_m']:.4f}", flush=True)
    grid = grid_best((90.0, 70.0, 55.0, 40.0), (3000.0, 10000.0, 30000.0))
    co = next(
        r
        for r in rows
        if r["study"] == "ankle_limit_Nm" and r["link"] and r["setting"].startswith("20")
    )
    res = {
        "chapter_hardware_m": {"conventional": 0.11, "biarticular": 0.13},
        "rows": rows,
        "co_optimised_vs_grid": {
            "co_optimised_m": co["jump_height_m"],
            "grid_best_simulate": grid,
            "optimum_at_least_as_high": bool(co["jump_height_m"] >= grid["jump_height_m"]),
        },
    }
    with open(a.out / "link_study.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (a.out / "link_study.json").write_text(json.dumps(res, indent=2, default=float) + "\n")
    _plot(a.out, rows)
    print(json.dumps(res["co_optimised_vs_grid"], indent=2, default=float))
    return 0


def _plot(out: Path, rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    studies = [s for s in dict.fromkeys(r["study"] for r in rows)]
    fig, axes = plt.subplots(1, len(studies), figsize=(4 * len(studies), 3.4))
    for ax, st in zip(np.atleast_1d(axes), studies, strict=True):
        rs = [r for r in rows if r["study"] == st]
        labels = list(dict.fromkeys(r["setting"] for r in rs))
        for link, style in ((False, "o-"), (True, "s--")):
            ys = [
                next(
                    (r["jump_height_m"] for r in rs if r["setting"] == lab and r["link"] == link),
                    np.nan,
                )
                for lab in labels
            ]
            if not all(np.isnan(ys)):
                ax.plot(labels, ys, style, label="with link" if link else "no link")
        ax.set_title(st, fontsize=9)
        ax.set_ylabel("optimal jump height [m]")
        ax.tick_params(axis="x", labelsize=8)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "link_study.png", dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
