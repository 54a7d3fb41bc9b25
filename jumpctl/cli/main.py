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
    from jumpctl.ocp.presets import jump_setup
    from jumpctl.ocp.replay import dynamics_gaps, replay
    from jumpctl.ocp.report import solution_summary, write_solution
    from jumpctl.ocp.solve import OcpError, solve_jump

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
    )
    base, layouts, leg = setup.settings, setup.layouts, setup.leg
    failed = None
    try:
        sol, table = solve_jump(
            base,
            layouts,
            workers=a.workers,
            compiled=a.compile,
            stiffness_guesses=setup.stiffness_guesses_N_per_m,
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
