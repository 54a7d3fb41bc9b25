"""Command-line interface of jumpctl (robot: simulate, solve; human: see :mod:`.cli_human`).

Exit status: 0 on success, 2 on bad input (a clear message names the field and value) or a
failed simulation (non-finite state, with the time). Nothing is written unless the run succeeds.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from jumpctl import __version__
from jumpctl.cli.human import COMMANDS as HUMAN_COMMANDS
from jumpctl.cli.human import add_parsers as add_human_parsers
from jumpctl.cli.human import finite as _finite
from jumpctl.cli.human import run as run_human
from jumpctl.control import JumpControllerParams
from jumpctl.exceptions import JumpctlError, ParameterError, SimulationError
from jumpctl.io.results import write_result
from jumpctl.model.actuators import default_actuators
from jumpctl.model.link import Activation, LinkParams
from jumpctl.model.posture import SquatSpec
from jumpctl.sim.robot import SimulationConfig, simulate

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``jumpctl`` command."""
    p = argparse.ArgumentParser(prog="jumpctl", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"jumpctl {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="simulate a squat jump of the biarticular robot")
    s.add_argument(
        "--no-link", action="store_true", help="conventional robot (no biarticular link)"
    )
    s.add_argument(
        "--stiffness",
        type=_finite,
        default=LinkParams().stiffness_N_per_m,
        metavar="N_PER_M",
        help="link stiffness [N/m] (default %(default)s)",
    )
    s.add_argument(
        "--damping",
        type=_finite,
        default=LinkParams().damping_N_s_per_m,
        metavar="N_S_PER_M",
        help="link damping [N s/m] (default %(default)s)",
    )
    act = s.add_mutually_exclusive_group()
    act.add_argument(
        "--activation-time",
        type=_finite,
        metavar="S",
        help="activate the link at this time after the start [s]",
    )
    act.add_argument(
        "--activation-knee-deg",
        type=_finite,
        metavar="DEG",
        help="activate the link when the knee extends through this flexion [deg] (default 40)",
    )
    s.add_argument(
        "--torque-limit",
        type=_finite,
        metavar="NM",
        help="cap every joint torque by an amplifier current limit [N m]",
    )
    s.add_argument(
        "--ankle-torque-limit",
        type=_finite,
        metavar="NM",
        help="cap the ankle torque only [N m] (a weaker ankle motor)",
    )
    s.add_argument("--no-ankle-motor", action="store_true", help="no ankle motor at all")
    s.add_argument("--supply-voltage", type=_finite, metavar="V", help="motor supply voltage [V]")
    s.add_argument(
        "--squat-knee-deg",
        type=_finite,
        default=math.degrees(SquatSpec().knee_angle_rad),
        help="knee flexion of the squat start [deg] (default %(default).0f)",
    )
    s.add_argument(
        "--squat-trunk-deg",
        type=_finite,
        default=math.degrees(SquatSpec().trunk_pitch_rad),
        help="trunk pitch of the squat start [deg] (default %(default).0f)",
    )
    s.add_argument(
        "--squat-com-from-toe",
        type=_finite,
        default=SquatSpec().com_x_from_toe_m,
        metavar="M",
        help="COM position relative to the toe in the squat [m], negative = behind "
        "(default %(default)s)",
    )
    s.add_argument(
        "--push-duration",
        type=_finite,
        metavar="S",
        help="duration of the push-off profile [s] (default: the shortest the actuators allow, "
        "found by bisection)",
    )
    s.add_argument(
        "--friction", type=_finite, default=0.8, help="friction coefficient (default 0.8)"
    )
    s.add_argument("--max-time", type=_finite, default=2.0, help="time limit [s] (default 2)")
    s.add_argument("--urdf", type=Path, help="robot URDF (default: the shipped one)")
    s.add_argument(
        "--out",
        type=Path,
        default=Path("runs/simulate"),
        help="output directory (default %(default)s)",
    )

    o = sub.add_parser(
        "solve", help="optimal jump: co-optimise trajectories, activation, stiffness"
    )
    o.add_argument("--no-link", action="store_true", help="conventional robot (no link)")
    o.add_argument(
        "--stiffness", type=_finite, metavar="N_PER_M", help="fix the link stiffness [N/m]"
    )
    o.add_argument(
        "--stiffness-min",
        type=_finite,
        help="lower stiffness bound [N/m] (default 500; human 5e4)",
    )
    o.add_argument(
        "--stiffness-max",
        type=_finite,
        help="upper stiffness bound [N/m] (default 60000; human 5e6)",
    )
    o.add_argument(
        "--activation-time", type=_finite, metavar="S", help="fix the activation instant [s]"
    )
    o.add_argument("--nodes", type=int, default=15, help="intervals per phase (default 15)")
    o.add_argument(
        "--transcription",
        choices=("collocation", "shooting"),
        default="collocation",
        help="Hermite-Simpson collocation on inverse dynamics (default) or multiple shooting "
        "with RK4 on forward dynamics",
    )
    o.add_argument(
        "--torque-limit", type=_finite, metavar="NM", help="cap every joint torque [N m]"
    )
    o.add_argument(
        "--ankle-torque-limit", type=_finite, metavar="NM", help="cap the ankle torque [N m]"
    )
    o.add_argument("--no-ankle-motor", action="store_true", help="no ankle motor")
    o.add_argument("--supply-voltage", type=_finite, metavar="V", help="motor supply voltage [V]")
    o.add_argument(
        "--friction", type=_finite, default=0.8, help="friction coefficient (default 0.8)"
    )
    o.add_argument(
        "--layouts",
        default=None,
        help="comma-separated phase layouts to try (no_link, flat, toe); default: all "
        "that the link options allow",
    )
    o.add_argument(
        "--workers", type=int, default=None, help="worker processes (default: all cores)"
    )
    o.add_argument("--max-iter", type=int, default=1000, help="IPOPT iteration limit per start")
    o.add_argument(
        "--free-squat",
        nargs=2,
        type=_finite,
        metavar=("KNEE_MIN_DEG", "KNEE_MAX_DEG"),
        help="optimise the squat posture too, with the knee flexion in this range [deg] (at "
        "rest, COM over the foot, gravity torques within the stall torques)",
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
    o.add_argument("--height-m", type=_finite, default=1.803, help="human: stature [m]")
    o.add_argument("--mass-kg", type=_finite, default=77.1, help="human: body mass [kg]")
    o.add_argument("--sex", default="male", choices=["male", "female"], help="human: de Leva")
    o.add_argument("--damping", type=_finite, metavar="N_S_PER_M", help="link damping [N s/m]")
    o.add_argument("--out", type=Path, default=Path("runs/solve"), help="output directory")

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
        type=_finite,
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
        type=_finite,
        default=0.01,
        metavar="S",
        help="an impact counts as its impulse spread over this time [s] (default 0.01)",
    )
    la.add_argument("--torque-limit", type=_finite, metavar="NM", help="cap every joint torque")
    la.add_argument("--supply-voltage", type=_finite, metavar="V", help="motor supply voltage [V]")
    la.add_argument(
        "--friction", type=_finite, default=0.8, help="friction coefficient (default 0.8)"
    )
    la.add_argument("--max-iter", type=int, default=1000, help="IPOPT iteration limit")
    la.add_argument("--out", type=Path, default=Path("runs/land"))

    v = sub.add_parser("view", help="play a result in the meshcat viewer, or export HTML")
    v.add_argument("result", type=Path, help="result directory (summary.json + trajectory.npz)")
    v.add_argument("--model", help="expected model name (error if the result is of another)")
    v.add_argument("--speed", type=_finite, default=1.0, help="playback speed (default 1)")
    v.add_argument("--loop", action="store_true", help="repeat the animation")
    v.add_argument("--fps", type=_finite, default=60.0, help="animation frames per second")
    v.add_argument(
        "--port", type=int, help="web port of the viewer (default: first free from 7000)"
    )
    v.add_argument("--no-open", action="store_true", help="do not open a browser (headless)")
    v.add_argument(
        "--html",
        type=Path,
        metavar="FILE",
        help="write a self-contained offline HTML animation and exit",
    )
    v.add_argument(
        "--serve-seconds",
        type=_finite,
        metavar="S",
        help="keep serving this long, then exit (default: until Ctrl-C)",
    )

    r = sub.add_parser("report", help="write figures and a report page into a result directory")
    r.add_argument("result", type=Path, help="result directory")

    u = sub.add_parser("urdf", help="write the robot URDF from its description (Table 1)")
    u.add_argument("--out", type=Path, required=True, help="output URDF file")
    add_human_parsers(sub)
    return p


def _config_from_args(a: argparse.Namespace) -> SimulationConfig:
    acts = _actuators_from_args(a)
    if a.activation_time is not None:
        activation = Activation(time_s=a.activation_time, knee_angle_rad=None)
    elif a.activation_knee_deg is not None:
        activation = Activation(knee_angle_rad=math.radians(a.activation_knee_deg))
    else:
        activation = Activation()
    link = None if a.no_link else LinkParams(a.stiffness, a.damping)
    squat = SquatSpec(
        knee_angle_rad=math.radians(a.squat_knee_deg),
        trunk_pitch_rad=math.radians(a.squat_trunk_deg),
        com_x_from_toe_m=a.squat_com_from_toe,
    )
    ctrl = JumpControllerParams(push_duration_s=a.push_duration)
    cfg = SimulationConfig(
        controller=ctrl,
        link=link,
        activation=activation,
        actuators=acts,
        squat=squat,
        friction_coefficient=a.friction,
        max_time_s=a.max_time,
        urdf_path=str(a.urdf) if a.urdf else None,
    )
    return replace(cfg)


def _one_line(s: dict) -> str:
    if not s["took_off"]:
        return "no take-off within the time limit"
    link = (
        f"link k={s['stiffness_N_per_m']:.0f} N/m at t={s['activation_time_s']:.3f} s"
        if s["link_enabled"]
        else "no link"
    )
    tq = "/".join(f"{v:.1f}" for v in s["max_abs_torque_Nm"].values())
    return (
        f"jump height {s['jump_height_m']:.4f} m (flight {s['flight_height_m']:.4f} m), "
        f"push-off {s['push_duration_s']:.3f} s, take-off at {s['takeoff_time_s']:.3f} s, "
        f"{link}, max |tau| ankle/knee/hip {tq} N m"
    )


def _actuators_from_args(a: argparse.Namespace):
    return default_actuators(
        torque_limit_Nm=a.torque_limit,
        supply_voltage_V=a.supply_voltage,
        ankle_torque_limit_Nm=None if a.no_ankle_motor else a.ankle_torque_limit,
        ankle_motor=not a.no_ankle_motor,
    )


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


def _view(a: argparse.Namespace) -> int:
    import time
    import webbrowser

    from jumpctl.viewer.meshcat_viewer import JumpViewer, load_checked

    summary, arrays = load_checked(a.result, a.model)
    if a.speed <= 0:
        raise ParameterError("--speed", a.speed, "must be > 0")
    if a.fps <= 0:
        raise ParameterError("--fps", a.fps, "must be > 0")
    from jumpctl.viewer.meshcat_viewer import MODEL_URDFS

    with JumpViewer(MODEL_URDFS[summary["model"]](a.result), port=a.port) as viewer:
        if a.html is not None:
            path = viewer.export_html(
                arrays, a.html, speed=a.speed, fps=min(a.fps, 30.0), loop=a.loop
            )
            print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB)")
            return 0
        print(f"meshcat viewer at {viewer.web_url}")
        if not a.no_open:
            webbrowser.open(viewer.web_url, new=2)
        viewer.play(arrays, speed=a.speed, loop=a.loop, fps=a.fps)
        try:
            if a.serve_seconds is not None:
                time.sleep(a.serve_seconds)
            else:
                print("serving; press Ctrl-C to stop")
                while True:
                    time.sleep(3600)
        except KeyboardInterrupt:
            pass
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``jumpctl`` command line; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        if args.command == "urdf":
            from jumpctl.model.description import write_urdf

            path = write_urdf(args.out)
            print(f"wrote {path}")
            return 0
        if args.command in HUMAN_COMMANDS:
            return run_human(args)
        if args.command == "solve":
            return _solve(args)
        if args.command == "view":
            return _view(args)
        if args.command == "land":
            return _land(args)
        if args.command == "report":
            from jumpctl.report.jump import write_report
            from jumpctl.report.sweep import is_sweep_dir, write_sweep_report

            if is_sweep_dir(args.result):
                paths = write_sweep_report(args.result)
                print(f"wrote {len(paths)} files into {args.result} (sweep report)")
                return 0
            paths = write_report(args.result)
            print(f"wrote {len(paths)} files into {args.result} (report.html, report.md, PNGs)")
            return 0
        if args.stiffness <= 0:
            raise ParameterError("--stiffness", args.stiffness, "must be > 0 [N/m]")
        cfg = _config_from_args(args)
        result = simulate(cfg)
        out = write_result(args.out, result.summary, result.arrays)
        print(f"{_one_line(result.summary)} -> {out}")
        return 0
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
