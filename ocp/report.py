"""Summary and files of an optimal jump: the same keys as ``jumpctl simulate`` plus the solver's."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
from jumpctl.ocp.checks import TOLERANCES, plan_checks, replay_checks
from jumpctl.ocp.solution import OcpSolution
from jumpctl.ocp.transcription import TRANSCRIPTIONS

from jumpctl.io.results import write_npz_atomic, write_result
from jumpctl.model.dynamics import com_state
from jumpctl.model.leg import Contact, LegModel

__all__ = ["solution_summary", "write_solution"]

_JOINTS = ("ankle", "knee", "hip")


def _replay_gap(sol: OcpSolution, replay_arrays: dict) -> float:
    """Max |q_replay − q_opt| over the optimal stance (joints and foot pitch) [rad]."""
    t = replay_arrays["t"]
    stance = replay_arrays["phase"] <= Contact.TOE_PIVOT
    worst = 0.0
    for j in range(2, 6):
        ref = np.interp(t[stance], sol.t, sol.q6[:, j])
        worst = max(worst, float(np.abs(replay_arrays["q"][stance, j] - ref).max()))
    return worst


def _plan_section(leg: LegModel, sol: OcpSolution, dynamics_gap: float) -> dict:
    """The plan's own quantities: its take-off state, torques, exact work and dense checks."""
    g = leg.gravity_mps2
    air, d = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    k = sol.takeoff_node
    com, vcom, _, _ = com_state(air, d, sol.q6[k], sol.v6[k])
    com0 = float(com_state(air, d, sol.q6[0], sol.v6[0])[0][2])
    checks = plan_checks(leg, sol)
    out = {
        "apex_m": sol.apex_m,
        "jump_height_m": sol.apex_m - leg.standing_com_height_m,
        "flight_height_m": float(max(vcom[2], 0.0) ** 2 / (2 * g)),
        "com_rise_from_start_m": sol.apex_m - com0,
        "takeoff_time_s": float(sol.t[k]),
        "takeoff_com_velocity_mps": [float(vcom[0]), float(vcom[2])],
        "max_abs_torque_Nm": {n: float(np.abs(sol.tau[:, i]).max()) for i, n in enumerate(_JOINTS)},
        "positive_work_J": checks.pop("positive_work_J"),
        "work_integration": "dense plan, the transcription's own interpolation, 32 per interval",
        "dynamics_gap": dynamics_gap,
        "checks": checks,
    }
    if sol.has_flight:
        out["flight"] = _flight_section(leg, sol)
    return out


def _flight_section(leg: LegModel, sol: OcpSolution) -> dict:
    """The planned flight to the apex: its end state, attitude and the joints' braking."""
    air, d = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    k = sol.takeoff_node
    com_end = com_state(air, d, sol.q6[-1], sol.v6[-1])[0]
    pin.ccrba(air, d, sol.q6[k], sol.v6[k])
    L_to = float(d.hg.angular[1])
    pin.ccrba(air, d, sol.q6[-1], sol.v6[-1])
    L_apex, inertia = float(d.hg.angular[1]), float(d.Ig.inertia[1, 1])
    flight = slice(k, None)
    return {
        "duration_s": float(sol.t[-1] - sol.t[k]),
        "apex_com_height_m": float(com_end[2]),
        "apex_time_s": float(sol.t[-1]),
        "apex_foot_pitch_deg": float(np.degrees(sol.q6[-1, 2])),
        "apex_joint_angles_deg": dict(
            zip(_JOINTS, np.degrees(sol.q6[-1, 3:]).tolist(), strict=True)
        ),
        "apex_pitch_rate_deg_per_s": float(np.degrees(L_apex / inertia)),
        "angular_momentum_takeoff_kg_m2_per_s": L_to,
        "angular_momentum_apex_kg_m2_per_s": L_apex,
        "max_abs_torque_Nm": {
            n: float(np.abs(sol.tau[flight, i]).max()) for i, n in enumerate(_JOINTS)
        },
    }


def _modelling_choices(s) -> dict:
    """The problem's constraints without a physical value, as set (README: what each costs)."""
    lo, hi = s.trunk_pitch_range_rad
    return {
        "flight": s.flight,
        "max_angular_momentum_kg_m2_per_s": s.max_angular_momentum,
        "trunk_pitch_range_deg": [float(np.degrees(lo)), float(np.degrees(hi))],
        "cop_margin_m": s.cop_margin_m,
        "friction_margin": s.friction_margin,
        "countermovement_allowed": s.allow_countermovement,
        "phase_duration_bounds_s": list(s.phase_duration_bounds_s),
        "torque_rate_weight_m": s.torque_rate_weight,
        "torque_rate_penalty": s.torque_rate_penalty,
        "flight_effort_weight": s.flight_effort_weight if s.flight != "none" else None,
    }


def solution_summary(
    leg: LegModel, sol: OcpSolution, replay, table: list[dict], dynamics_gap: float
) -> dict:
    """``summary.json`` content of a solve: the replay's keys, a ``plan`` and a ``replay`` section.

    The top-level keys are the contract of ``jumpctl simulate`` and copy the **replay** (the
    simulated re-run of the plan, which is what ``trajectory.npz`` holds); ``plan`` holds the
    optimiser's own values (apex of its take-off state, exact work over its intervals, path
    checks on its dense sample), ``replay`` the replay's with its per-tick checks. ``model`` is
    the settings' model kind (:attr:`~jumpctl.ocp.jump.JumpOcpSettings.model`), so a custom
    robot URDF is labelled a robot.
    """
    rs = dict(replay.summary)
    mu = sol.settings.friction_coefficient
    plan = _plan_section(leg, sol, dynamics_gap)
    plan["positive_work_total_J"] = float(sum(plan["positive_work_J"].values()))
    rchecks = replay_checks(leg, replay.arrays, mu)
    rwork = rchecks.pop("positive_work_J")
    succeeded = [r["jump_height_m"] for r in table if r.get("valid", r["success"])]
    s = rs
    s.update(
        {
            "model": sol.settings.model,
            "source": "optimal control (ocp); top-level keys copy the replay section "
            "(trajectory.npz), the optimiser's own values are under plan",
            "layout": sol.settings.layout,
            "link_enabled": sol.settings.layout != "no_link",
            "stiffness_N_per_m": sol.stiffness_N_per_m,
            "damping_N_s_per_m": sol.settings.damping_N_s_per_m if sol.stiffness_N_per_m else None,
            "activation_time_s": sol.activation_time_s,
            "phase_durations_s": sol.durations_s,
            "start_posture_deg": dict(
                zip(_JOINTS, np.degrees(sol.q6[0, 3:]).tolist(), strict=True)
            ),
            "free_squat": sol.settings.free_squat_knee_range_rad is not None,
            "modelling_choices": _modelling_choices(sol.settings),
            "mass_kg": leg.mass_kg,
            "gravity_mps2": leg.gravity_mps2,
            "solver": {
                "status": sol.status,
                "optimal": sol.success,
                "iterations": sol.iterations,
                "build_time_s": sol.build_time_s,
                "solve_time_s": sol.solve_time_s,
                "nodes_per_phase": sol.settings.nodes_per_phase,
                "intervals_per_phase": np.bincount(
                    sol.phase_of_interval, minlength=len(sol.durations_s)
                ).tolist(),
                "transcription": TRANSCRIPTIONS[sol.settings.transcription],
                "torque_rate_weight_m": sol.settings.torque_rate_weight,
            },
            "plan": plan,
            "replay": {
                "jump_height_m": rs["jump_height_m"],
                "com_rise_from_start_m": rs["com_rise_from_start_m"],
                "takeoff_time_s": rs["takeoff_time_s"],
                "relative_difference": None  # the replay did not take off
                if rs["jump_height_m"] is None
                else (rs["jump_height_m"] - plan["jump_height_m"])
                / max(plan["jump_height_m"], 1e-9),
                "max_state_gap": _replay_gap(sol, replay.arrays),
                "positive_work_J": rwork,
                "positive_work_total_J": float(sum(rwork.values())),
                "work_integration": "per simulator tick, trapezoid of max(tau omega, 0)",
                "checks": rchecks,
            },
            "check_tolerances": {k: float(v) for k, v in TOLERANCES.items()},
            "multistart": table,
            "spread": {
                "best_jump_height_m": max(succeeded) if succeeded else None,
                "worst_jump_height_m": min(succeeded) if succeeded else None,
                "valid_starts": len(succeeded),
                "starts": len(table),
            },
        }
    )
    return s


def write_solution(
    out_dir: str | Path, summary: dict, replay_arrays: dict, sol: OcpSolution
) -> Path:
    """Write summary.json, trajectory.npz (the replay) and ocp_solution.npz (the nodes)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_npz_atomic(
        out / "ocp_solution.npz",
        {
            "t": sol.t,
            "q": sol.q6,
            "v": sol.v6,
            "tau": sol.tau,
            "phase_of_interval": sol.phase_of_interval,
            "contact_of_node": sol.contact_of_node,
        },
    )
    return write_result(out, summary, replay_arrays)
