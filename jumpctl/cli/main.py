"""Command line of jumpctl: the robot (simulate, solve, land), the human (§2), looking at results.

Exit status: 0 on success, 2 on bad input (a clear message names the field and value) or a
failed simulation (non-finite state, with the time), 130 when interrupted. Nothing is written
unless the run succeeds.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from jumpctl import __version__
from jumpctl.cli import human, optimal, viewing
from jumpctl.cli import simulate as simulate_cmd
from jumpctl.cli.simulate import actuators_from_args as _actuators_from_args
from jumpctl.exceptions import JumpctlError, ParameterError, SimulationError
from jumpctl.io.results import write_result
from jumpctl.model.actuators import default_actuators
from jumpctl.model.link import LinkParams
from jumpctl.sim.robot import SimulationConfig, simulate

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``jumpctl`` command."""
    p = argparse.ArgumentParser(prog="jumpctl", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"jumpctl {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for family in (simulate_cmd, optimal, viewing, human):
        family.add_parsers(sub)
    return p


def _solve(a: argparse.Namespace) -> int:
    from jumpctl.model.leg import LegModel
    from jumpctl.ocp.problem import JumpOcpSettings
    from jumpctl.ocp.replay import dynamics_gaps, replay
    from jumpctl.ocp.report import solution_summary, write_solution
    from jumpctl.ocp.solve import OcpError, solve_jump

    human = a.model == "human"
    if a.nodes < 3:
        raise ParameterError("--nodes", a.nodes, "must be >= 3")
    urdf_path = None
    if human:
        from jumpctl.model.actuators import torque_limited
        from jumpctl.model.human import HumanLink, HumanSubject, human_actuators
        from jumpctl.sim.human import human_leg

        if a.supply_voltage is not None:
            raise ParameterError("--supply-voltage", a.supply_voltage, "has no meaning for a human")
        subj = HumanSubject(a.height_m, a.mass_kg, a.sex)
        hleg = human_leg(subj)
        urdf_path = str(hleg.urdf_path)
        acts = human_actuators(subj)
        for name in ("ankle", "knee", "hip"):
            cap = a.ankle_torque_limit if name == "ankle" else None
            cap = cap if cap is not None else a.torque_limit
            if cap is not None:
                acts = acts.with_joint(
                    name, torque_limited(acts.joints[name], cap, "--torque-limit")
                )
        if a.no_ankle_motor:
            acts = acts.with_joint("ankle", None)
        k_lo = 5e4 if a.stiffness_min is None else a.stiffness_min
        k_hi = 5e6 if a.stiffness_max is None else a.stiffness_max
        damping = HumanLink().damping_N_s_per_m if a.damping is None else a.damping
    else:
        acts = _actuators_from_args(a)
        k_lo = 500.0 if a.stiffness_min is None else a.stiffness_min
        k_hi = 60000.0 if a.stiffness_max is None else a.stiffness_max
        damping = LinkParams().damping_N_s_per_m if a.damping is None else a.damping
    if a.no_link:
        if a.stiffness is not None or a.activation_time is not None:
            raise ParameterError(
                "--no-link", True, "cannot be combined with --stiffness or --activation-time"
            )
        layouts = ("no_link",)
    else:
        layouts = (
            ("no_link", "flat", "toe")
            if a.stiffness is None and a.activation_time is None
            else ("flat", "toe")
        )
    if a.layouts:
        layouts = tuple(x.strip() for x in a.layouts.split(",") if x.strip())
    base = JumpOcpSettings(
        layout=layouts[0],
        nodes=a.nodes,
        transcription=a.transcription,
        stiffness_N_per_m=a.stiffness,
        stiffness_bounds_N_per_m=(k_lo, k_hi),
        damping_N_s_per_m=damping,
        urdf_path=urdf_path,
        free_squat_knee_range_rad=(
            tuple(math.radians(x) for x in a.free_squat) if a.free_squat else None
        ),
        activation_time_s=a.activation_time if layouts[0] != "no_link" else None,
        actuators=acts,
        friction_coefficient=a.friction,
        max_iter=a.max_iter,
    )
    leg = LegModel(urdf_path, armature_kg_m2=acts.armature())
    failed = None
    try:
        guesses = (3e5, 1e6) if human else (2000.0, 20000.0)
        sol, table = solve_jump(
            base, layouts, workers=a.workers, compiled=a.compile, stiffness_guesses=guesses
        )
    except OcpError as exc:
        failed, sol, table = exc, exc.solution, []
    rep = replay(leg, sol)
    summary = solution_summary(leg, sol, rep, table, dynamics_gaps(leg, sol))
    write_solution(a.out, summary, rep.arrays, sol)
    if human:
        from jumpctl.io.atomic import atomic_write_text

        atomic_write_text(Path(a.out) / "human.urdf", leg.urdf_path.read_text())
    if failed is not None:
        print(f"jumpctl: error: {failed} (saved to {a.out}, marked not optimal)", file=sys.stderr)
        return 1
    s = summary
    print(
        f"optimal jump height {s['jump_height_m']:.4f} m ({s['layout']}"
        + (
            f", k={s['stiffness_N_per_m']:.0f} N/m at t={s['activation_time_s']:.3f} s"
            if s["link_enabled"]
            else ""
        )
        + f"), replay {s['replay']['jump_height_m']:.4f} m, {s['solver']['status']} in "
        f"{s['solver']['iterations']} iterations; spread over {s['spread']['starts']} starts "
        f"{s['spread']['worst_jump_height_m']:.4f}..{s['spread']['best_jump_height_m']:.4f} m "
        f"-> {a.out}"
    )
    return 0


def _land(a: argparse.Namespace) -> int:
    from jumpctl.io.results import load_result, write_npz_atomic
    from jumpctl.model.leg import LegModel
    from jumpctl.ocp.landing import LandingSettings, land_jump, solution_arrays

    if a.lead_time <= 0:
        raise ParameterError("--lead-time", a.lead_time, "must be > 0 [s]")
    if a.impact_duration <= 0:
        raise ParameterError("--impact-duration", a.impact_duration, "must be > 0 [s]")
    acts = default_actuators(torque_limit_Nm=a.torque_limit, supply_voltage_V=a.supply_voltage)
    urdf = None
    if a.source is not None:
        summary, arrays = load_result(a.source)
        model = summary.get("model")
        if model == "human":
            from jumpctl.model.human import torque_generators_from_summary

            if a.torque_limit is not None or a.supply_voltage is not None:
                raise ParameterError(
                    "--torque-limit/--supply-voltage",
                    "given",
                    "apply to the robot's motors; a human result brings its own torque generators",
                )
            acts = torque_generators_from_summary(summary)
            urdf = Path(a.source) / "human.urdf"
            if not urdf.is_file():
                raise ParameterError("--from", str(a.source), "has no human.urdf")
        elif model != "biarticular_leg":
            raise ParameterError("--from", str(a.source), f"is a '{model}' result")
    else:
        jump = simulate(SimulationConfig(actuators=acts, friction_coefficient=a.friction))
        summary, arrays = jump.summary, jump.arrays
    settings = LandingSettings(
        actuators=acts,
        friction_coefficient=a.friction,
        objective=a.objective,
        impact_duration_s=a.impact_duration,
        max_iter=a.max_iter,
        urdf_path=str(urdf) if urdf else None,
    )
    leg = LegModel(str(urdf) if urdf else None, armature_kg_m2=acts.armature())
    out_summary, out_arrays, sol = land_jump(leg, summary, arrays, settings, a.lead_time)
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
            f"{sol.iterations} iterations; saved to {a.out}, marked not optimal)",
            file=sys.stderr,
        )
        return 1
    r = L["replay"]
    print(
        f"optimal landing: peak ground force {L['plan']['peak_grf_body_weights']:.2f} body "
        f"weights planned, {r['peak_grf_body_weights']:.2f} replayed; replay ends: {r['end']}"
        + (f" at {r['rest_time_s']:.3f} s" if r["rest_time_s"] is not None else "")
        + f"; {sol.status} in {sol.iterations} iterations -> {a.out}"
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``jumpctl`` command line; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        if args.command == "solve":
            return _solve(args)
        if args.command == "land":
            return _land(args)
        for family in (simulate_cmd, viewing, human):
            if args.command in family.COMMANDS:
                return family.run(args)
        raise ParameterError("command", args.command, "unknown")  # pragma: no cover
    except KeyboardInterrupt:
        hint = " (run the same command again to resume)" if args.command == "sweep" else ""
        print(f"\njumpctl: interrupted{hint}", file=sys.stderr)
        return 130
    except SimulationError as exc:
        print(f"jumpctl: error: simulation failed: {exc}", file=sys.stderr)
        return 2
    except JumpctlError as exc:
        print(f"jumpctl: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
