"""``jumpctl solve`` and ``jumpctl land``: the optimal jump and the optimal landing."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from jumpctl.cli.common import (
    add_actuator_flags,
    add_friction_flag,
    add_out_flag,
    add_subject_flags,
    finite,
    flags_named,
    nonnegative_int,
    positive_int,
    stop_if_interrupted,
)
from jumpctl.cli.progress import StageBar
from jumpctl.exceptions import ParameterError
from jumpctl.io.results import write_result
from jumpctl.ocp.jump import STIFFNESS_BOUNDS_N_PER_M
from jumpctl.ocp.mesh import MAX_REFINEMENTS, MESH_TOL
from jumpctl.sim.robot import SimulationConfig, simulate

__all__ = ["COMMANDS", "add_parsers", "run"]

_BOUNDS = STIFFNESS_BOUNDS_N_PER_M

COMMANDS = ("solve", "land")


def add_parsers(sub) -> None:
    """Register ``solve`` and ``land`` on the ``jumpctl`` sub-parser set."""
    o = sub.add_parser(
        "solve", help="optimal jump: co-optimise trajectories, activation, stiffness"
    )
    o.add_argument("--no-link", action="store_true", help="conventional robot (no link)")
    o.add_argument(
        "--stiffness", type=finite, metavar="N_PER_M", help="fix the link stiffness [N/m]"
    )
    o.add_argument(
        "--stiffness-min",
        type=finite,
        help="lower stiffness bound [N/m] (default {:g}; human {:g})".format(
            _BOUNDS["biarticular_leg"][0], _BOUNDS["human"][0]
        ),
    )
    o.add_argument(
        "--stiffness-max",
        type=finite,
        help="upper stiffness bound [N/m] (default {:g}; human {:g})".format(
            _BOUNDS["biarticular_leg"][1], _BOUNDS["human"][1]
        ),
    )
    o.add_argument(
        "--activation-time", type=finite, metavar="S", help="fix the activation instant [s]"
    )
    o.add_argument(
        "--nodes", type=positive_int, default=15, help="intervals per phase (default 15)"
    )
    o.add_argument(
        "--transcription",
        choices=("collocation", "shooting"),
        default="collocation",
        help="Hermite-Simpson collocation on inverse dynamics (default) or multiple shooting "
        "with RK4 on forward dynamics",
    )
    add_actuator_flags(o)
    add_friction_flag(o)
    o.add_argument(
        "--layouts",
        default=None,
        help="comma-separated phase layouts to try (no_link, flat, toe); default: all "
        "that the link options allow",
    )
    o.add_argument(
        "--workers", type=positive_int, default=None, help="worker processes (default: all cores)"
    )
    o.add_argument(
        "--max-iter", type=positive_int, default=1000, help="IPOPT iteration limit per start"
    )
    o.add_argument(
        "--time-scales",
        default="1.0,0.8",
        metavar="S1,S2,...",
        help="multistart: time scalings of the simulated-jump guess, one start each (and "
        "per stiffness guess with the link; default 1.0,0.8)",
    )
    o.add_argument(
        "--stiffness-guesses",
        default=None,
        metavar="K1,K2,...",
        help="multistart: initial link stiffnesses [N/m] when the stiffness is free (default "
        "2000 for the robot, beside the chapter's link jump at 10000; 3e5,1e6 for a human)",
    )
    o.add_argument(
        "--mesh-tol",
        type=float,
        default=MESH_TOL,
        help="mesh refinement: split an interval whose Pinocchio re-integration gap [rad, "
        "rad/s] or dense-sample path violation [body weights; rad] exceeds this "
        f"(default {MESH_TOL:g})",
    )
    o.add_argument(
        "--max-refinements",
        type=nonnegative_int,
        default=MAX_REFINEMENTS,
        help="refinement rounds of the best start after the multistart (0: none; default "
        f"{MAX_REFINEMENTS}); stops early when the apex changes < 0.1 %% and no dense "
        "sample violates a path constraint",
    )
    o.add_argument(
        "--free-squat",
        nargs=2,
        type=finite,
        metavar=("KNEE_MIN_DEG", "KNEE_MAX_DEG"),
        help="optimise the squat posture too, with the knee flexion in this range [deg] (at "
        "rest, COM over the foot, gravity torques within the stall torques)",
    )
    o.add_argument(
        "--torque-rate-weight",
        type=finite,
        default=None,
        metavar="M",
        help="weight of the torque-change penalty [m of apex], the torques counted in stall "
        "torques (default 4e-4; a modelling choice, see the README)",
    )
    o.add_argument(
        "--torque-rate-penalty",
        choices=("phase", "integral", "sum"),
        default="phase",
        help="the torque-change penalty: the squared torque rate integrated over each phase's "
        "normalised time (default; the same on every mesh, independent of the phase "
        "durations), 1 ms x its integral over time (favours slow phases) or the sum of "
        "squared changes between nodes (halves when every interval is split)",
    )
    o.add_argument(
        "--flight",
        choices=("apex", "touchdown", "none"),
        default="apex",
        help="what of the flight the programme plans: the rise to the apex with the motor "
        "joints at rest there (default), rise and descent to a toe-first touchdown, or none "
        "(the plan ends at take-off with the old stop-before-limit rule)",
    )
    o.add_argument(
        "--max-angular-momentum",
        type=finite,
        metavar="KG_M2_PER_S",
        default=None,
        help="bound on |L_COM| at take-off (default 0.05; 0: no bound). Without it the "
        "optimum rotates so fast that no landing is found (README)",
    )
    o.add_argument(
        "--trunk-range",
        nargs=2,
        type=finite,
        metavar=("MIN_DEG", "MAX_DEG"),
        default=None,
        help="trunk pitch range in the push-off [deg] (default -10 45: no jack-knife swing)",
    )
    o.add_argument(
        "--cop-margin",
        type=finite,
        metavar="M",
        default=None,
        help="centre of pressure this far inside heel and toe while flat-footed [m] "
        "(default 0.01; 0: none)",
    )
    o.add_argument(
        "--compile",
        action="store_true",
        help="compile the NLPs to C (first run of a problem: minutes; later runs load the "
        "cache and solve several times faster)",
    )
    o.add_argument(
        "--model",
        default="robot",
        choices=["robot", "human"],
        help="robot (default) or human (the subject-scaled model of §2 with joint torque "
        "generators from Anderson et al. 2007)",
    )
    add_subject_flags(o.add_argument_group("human subject (with --model human)"))
    o.add_argument("--damping", type=finite, metavar="N_S_PER_M", help="link damping [N s/m]")
    add_out_flag(o, "runs/solve")
    o.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bars on stderr (they are drawn only on a terminal anyway)",
    )

    la = sub.add_parser(
        "land",
        help="optimal landing of a jump (touchdown impact, toe pivot, heel strike, rest)",
    )
    la.add_argument(
        "--from",
        dest="source",
        type=Path,
        default=None,
        help="result directory of a jump (simulate or solve); default: simulate the chapter's "
        "controller first",
    )
    la.add_argument(
        "--lead-time",
        type=finite,
        default=0.1,
        metavar="S",
        help="the optimiser takes over this long before the jump's touchdown [s] (default 0.1)",
    )
    la.add_argument(
        "--objective",
        choices=("peak_force", "effort"),
        default="peak_force",
        help="minimise the peak ground force (impacts as impulse / impact time) or the torque "
        "effort",
    )
    la.add_argument(
        "--impact-duration",
        type=finite,
        default=0.01,
        metavar="S",
        help="an impact counts as its impulse spread over this time [s] (default 0.01)",
    )
    add_actuator_flags(la, ankle=False)
    add_friction_flag(la)
    la.add_argument("--max-iter", type=positive_int, default=1000, help="IPOPT iteration limit")
    add_out_flag(la, "runs/land", "result (the whole jump cycle)")


def prepare(a: argparse.Namespace) -> None:
    """Check the flags against each other before anything is computed.

    Raises:
        ParameterError: a value that cannot mean what was written, named by its flag.
    """
    if a.command != "solve":
        return
    from jumpctl.ocp.jump import LAYOUTS

    if a.layouts is not None:
        names = [x.strip() for x in a.layouts.split(",") if x.strip()]
        if not names:
            raise ParameterError(
                "--layouts", a.layouts, f"names no layout (use {', '.join(LAYOUTS)})"
            )
        unknown = [x for x in names if x not in LAYOUTS]
        if unknown:
            raise ParameterError("--layouts", a.layouts, f"unknown {unknown}; use {list(LAYOUTS)}")
        linked = [x for x in names if x != "no_link"]
        if a.no_link and linked:
            raise ParameterError("--layouts", a.layouts, f"{linked} use the link, but --no-link")
    kind = "human" if a.model == "human" else "biarticular_leg"
    lo = _BOUNDS[kind][0] if a.stiffness_min is None else a.stiffness_min
    hi = _BOUNDS[kind][1] if a.stiffness_max is None else a.stiffness_max
    for flag, val in (
        ("--stiffness-min", lo),
        ("--stiffness-max", hi),
        ("--stiffness", a.stiffness),
    ):
        if val is not None and not val > 0:
            raise ParameterError(flag, val, "must be > 0 [N/m]")
    if not lo < hi:
        raise ParameterError("--stiffness-min/--stiffness-max", (lo, hi), "min must be < max")
    if a.stiffness is not None and not lo <= a.stiffness <= hi:
        raise ParameterError(
            "--stiffness",
            a.stiffness,
            f"is outside --stiffness-min/--stiffness-max [{lo:g}, {hi:g}]",
        )
    if a.free_squat is not None and not 0 <= a.free_squat[0] < a.free_squat[1]:
        raise ParameterError("--free-squat", a.free_squat, "needs 0 <= KNEE_MIN_DEG < KNEE_MAX_DEG")


#: library field → the flag that sets it
FIELDS = {
    "lead_time_s": "--lead-time",
    "impact_duration_s": "--impact-duration",
    "torque_limit_Nm": "--torque-limit",
    "ankle_torque_limit_Nm": "--ankle-torque-limit",
    "supply_voltage_V": "--supply-voltage",
    "friction_coefficient": "--friction",
    "nodes": "--nodes",
    "damping_N_s_per_m": "--damping",
    "activation_time_s": "--activation-time",
    "torque_rate_weight": "--torque-rate-weight",
    "torque_rate_penalty": "--torque-rate-penalty",
    "max_angular_momentum": "--max-angular-momentum",
    "trunk_pitch_range_rad": "--trunk-range",
    "cop_margin_m": "--cop-margin",
}


def _positive_list(flag: str, text: str) -> tuple[float, ...]:
    """Comma-separated finite positive numbers, at least one, or a ParameterError."""
    try:
        values = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ParameterError(flag, text, "must be comma-separated numbers") from None
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise ParameterError(flag, text, "must be one or more finite numbers > 0")
    if len(set(values)) != len(values):
        raise ParameterError(flag, text, "has a value twice (the same start twice)")
    return values


def _solve(a: argparse.Namespace) -> int:
    from jumpctl.ocp.checks import violation_text
    from jumpctl.ocp.multistart import OcpError
    from jumpctl.ocp.presets import jump_setup
    from jumpctl.ocp.replay import dynamics_gaps, replay
    from jumpctl.ocp.report import solution_summary, write_solution
    from jumpctl.ocp.search import optimal_jump

    if not (math.isfinite(a.mesh_tol) and a.mesh_tol > 0):
        raise ParameterError("--mesh-tol", a.mesh_tol, "must be a finite number > 0")
    if a.max_refinements < 0:
        raise ParameterError("--max-refinements", a.max_refinements, "must be >= 0")
    time_scales = _positive_list("--time-scales", a.time_scales)
    k_guesses = None
    if a.stiffness_guesses is not None:
        k_guesses = _positive_list("--stiffness-guesses", a.stiffness_guesses)
        if a.no_link or a.stiffness is not None:
            raise ParameterError(
                "--stiffness-guesses",
                a.stiffness_guesses,
                "needs a free link stiffness (not with --no-link or --stiffness)",
            )
    bar = StageBar(not a.no_progress)
    bar("setup", 0, 1, f"the {a.model} model and its first guesses")
    human = a.model == "human"
    subject = None
    if human:
        from jumpctl.model.human import HumanSubject

        subject = HumanSubject(a.height_m, a.mass_kg, a.sex)
    setup = jump_setup(
        a.model,
        subject=subject,
        nodes=a.nodes,
        transcription=a.transcription,
        link=not a.no_link,
        stiffness_N_per_m=a.stiffness,
        stiffness_bounds_N_per_m=(a.stiffness_min, a.stiffness_max),
        damping_N_s_per_m=a.damping,
        activation_time_s=a.activation_time,
        layouts=tuple(x.strip() for x in a.layouts.split(",") if x.strip()) if a.layouts else None,
        free_squat_knee_range_rad=(
            tuple(math.radians(x) for x in a.free_squat) if a.free_squat else None
        ),
        torque_limit_Nm=a.torque_limit,
        ankle_torque_limit_Nm=a.ankle_torque_limit,
        ankle_motor=not a.no_ankle_motor,
        supply_voltage_V=a.supply_voltage,
        friction_coefficient=a.friction,
        max_iter=a.max_iter,
        torque_rate_weight=a.torque_rate_weight,
        constraints=_constraint_options(a),
    )
    base, layouts, leg = setup.settings, setup.layouts, setup.leg
    failed, mesh = None, None
    t0 = time.perf_counter()
    candidates = None
    try:
        found = optimal_jump(
            base,
            layouts,
            workers=a.workers,
            compiled=a.compile,
            time_scales=time_scales,
            stiffness_guesses=k_guesses or setup.stiffness_guesses_N_per_m,
            mesh_tol=a.mesh_tol,
            max_refinements=a.max_refinements,
            progress=bar,
        )
        sol, table, mesh, candidates = found.solution, found.table, found.mesh, found.candidates
    except OcpError as exc:
        stop_if_interrupted()
        failed, sol, table = exc, exc.solution, []
    finally:
        bar.close()
    stop_if_interrupted()
    rep = replay(leg, sol)
    summary = solution_summary(leg, sol, rep, table, dynamics_gaps(leg, sol))
    summary["mesh"] = mesh
    summary["search"] = candidates
    summary["solver"]["stage_times_s"] = None if failed is not None else found.timing
    summary["solver"]["total_time_s"] = time.perf_counter() - t0
    write_solution(a.out, summary, rep.arrays, sol)
    if human:
        from jumpctl.io.atomic import atomic_write_text

        atomic_write_text(Path(a.out) / "human.urdf", leg.urdf_path.read_text())
    if failed is not None:
        print(
            f"jumpctl: error: {failed} (saved to {a.final_out}, marked not optimal)",
            file=sys.stderr,
        )
        return 1
    s = summary
    plan, rp = s["plan"], s["replay"]
    print(
        f"optimal jump height {plan['jump_height_m']:.4f} m (plan, {s['layout']}"
        + (
            f", k={s['stiffness_N_per_m']:.0f} N/m at t={s['activation_time_s']:.3f} s"
            if s["link_enabled"]
            else ""
        )
        + f"), replay {rp['jump_height_m']:.4f} m, {s['solver']['status']} in "
        f"{s['solver']['iterations']} iterations"
        + (
            f"; mesh {mesh['rounds'][-1]['intervals']} intervals after "
            f"{len(mesh['rounds']) - 1} refinements"
            + ("" if mesh["converged"] else " (not converged)")
            if mesh
            else ""
        )
        + f"; spread over {s['spread']['starts']} starts "
        f"{s['spread']['worst_jump_height_m']:.4f}..{s['spread']['best_jump_height_m']:.4f} m "
        f"-> {a.final_out}"
    )
    if rp["checks"]["violated"]:
        text = violation_text(rp["checks"], base.friction_coefficient)
        print(f"jumpctl: warning: the replay violates {text}", file=sys.stderr)
    return 0


def _land(a: argparse.Namespace) -> int:
    from jumpctl.io.results import load_result, write_npz_atomic
    from jumpctl.ocp.checks import landing_replay_problems
    from jumpctl.ocp.landing import land_jump, solution_arrays
    from jumpctl.ocp.presets import landing_setup

    if a.lead_time <= 0:
        raise ParameterError("--lead-time", a.lead_time, "must be > 0 [s]")
    if a.impact_duration <= 0:
        raise ParameterError("--impact-duration", a.impact_duration, "must be > 0 [s]")
    source = None
    if a.source is not None:
        summary, arrays = load_result(a.source)
        source = (summary, a.source)
    settings, leg, urdf = landing_setup(
        source,
        torque_limit_Nm=a.torque_limit,
        supply_voltage_V=a.supply_voltage,
        friction_coefficient=a.friction,
        objective=a.objective,
        impact_duration_s=a.impact_duration,
        max_iter=a.max_iter,
    )
    if source is None:
        jump = simulate(
            SimulationConfig(actuators=settings.actuators, friction_coefficient=a.friction)
        )
        summary, arrays = jump.summary, jump.arrays
    out_summary, out_arrays, sol = land_jump(leg, summary, arrays, settings, a.lead_time)
    stop_if_interrupted()
    write_npz_atomic(Path(a.out) / "landing_solution.npz", solution_arrays(sol))
    if urdf is not None:  # the viewer draws a human result from its own URDF
        from jumpctl.io.atomic import atomic_write_text

        Path(a.out).mkdir(parents=True, exist_ok=True)
        atomic_write_text(Path(a.out) / "human.urdf", urdf.read_text())
    write_result(a.out, out_summary, out_arrays)
    L = out_summary["landing"]
    if not sol.success:
        print(
            f"jumpctl: error: IPOPT did not find an optimal landing ({sol.status} after "
            f"{sol.iterations} iterations; saved to {a.final_out}, marked not optimal)",
            file=sys.stderr,
        )
        return 1
    r = L["replay"]
    print(
        f"optimal landing: peak ground force {L['plan']['peak_grf_body_weights']:.2f} body "
        f"weights planned, {r['peak_grf_body_weights']:.2f} replayed; replay ends: {r['end']}"
        + (f" at {r['rest_time_s']:.3f} s" if r["rest_time_s"] is not None else "")
        + f"; {sol.status} in {sol.iterations} iterations -> {a.final_out}"
    )
    problems = landing_replay_problems(r)
    if problems:
        print(f"jumpctl: warning: the landing's replay {'; '.join(problems)}", file=sys.stderr)
    return 0


def _constraint_options(a: argparse.Namespace) -> dict:
    """The push-off's and flight's modelling choices the user set (JumpOcpSettings fields)."""
    out: dict = {"flight": a.flight, "torque_rate_penalty": a.torque_rate_penalty}
    if a.max_angular_momentum is not None:
        if a.max_angular_momentum < 0:
            raise ParameterError("--max-angular-momentum", a.max_angular_momentum, "must be >= 0")
        out["max_angular_momentum"] = a.max_angular_momentum or None
    if a.trunk_range is not None:
        lo, hi = a.trunk_range
        if not lo < hi:
            raise ParameterError("--trunk-range", a.trunk_range, "needs MIN_DEG < MAX_DEG")
        out["trunk_pitch_range_rad"] = (math.radians(lo), math.radians(hi))
    if a.cop_margin is not None:
        out["cop_margin_m"] = a.cop_margin
    return out


def run(a: argparse.Namespace) -> int:
    """Run ``solve`` or ``land``."""
    with flags_named(a, FIELDS):
        return _solve(a) if a.command == "solve" else _land(a)
