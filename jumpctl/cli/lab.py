"""Lab recordings on the command line: ``analyze``, ``c3d-info``, ``analyze-batch``.

``analyze`` reads one trial from ``--plate`` (the project's CSV), ``--c3d`` (a C3D file) or
``--force-file`` (OpenSim storage or a force-platform text export); a trial with several jumps
is analysed jump by jump (``DIR/jump_N/`` and ``DIR/jumps.csv``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from jumpctl.cli.common import (
    add_executor_flags,
    add_out_flag,
    add_subject_flags,
    executor_from_flag,
    finite,
)
from jumpctl.cli.human_flags import (
    add_decay_flag,
    add_engagement_flag,
    add_gastrocnemius_flag,
    add_link_law_flag,
    add_soleus_flag,
    add_toe_pivot_flag,
    check_muscle_flags,
)
from jumpctl.exceptions import ParameterError
from jumpctl.io.atomic import atomic_write_text
from jumpctl.io.results import to_jsonable
from jumpctl.model.human import HumanLink

__all__ = [
    "COMMANDS",
    "add_analyze_parser",
    "add_parsers",
    "add_trial_flags",
    "prepare",
    "run",
    "run_analyze",
]

COMMANDS = ("analyze", "c3d-info", "analyze-batch")


def add_trial_flags(p: argparse.ArgumentParser) -> None:
    """The inputs of one lab trial besides ``--plate``: C3D, text exports, labels."""
    p.add_argument("--c3d", type=Path, metavar="FILE", help="a C3D trial (plates, markers, EMG)")
    p.add_argument(
        "--force-file",
        type=Path,
        metavar="FILE",
        help="OpenSim .mot/.sto or a force-platform text export (header, then time and force "
        "columns; without a time column give --rate)",
    )
    p.add_argument(
        "--force-column",
        action="append",
        default=[],
        metavar="LABEL",
        help="a vertical-force column of --force-file (repeat per plate; default: recognised "
        "by label)",
    )
    p.add_argument("--emg-channel", metavar="LABEL", help="the C3D analog channel of the EMG")
    for part, what in (
        ("ankle", "ankle (e.g. the lateral malleolus): its height is y_A"),
        ("heel", "heel"),
        ("toe", "toe"),
        ("knee", "knee (e.g. the lateral epicondyle)"),
    ):
        p.add_argument(f"--{part}-marker", metavar="LABEL", help=f"the C3D marker of the {what}")
    p.add_argument(
        "--no-sweep",
        action="store_true",
        help="skip the timing x stiffness sweep (no optimum; faster)",
    )
    p.add_argument(
        "--no-handover-variants",
        action="store_true",
        help="skip the simulation of each hand-over variant of the ankle moment (handover, "
        "slack, slack with a decay of 0.01-0.06 s) and their match to the recording",
    )


def add_analyze_parser(sub) -> None:
    """Register ``analyze`` (called by :func:`jumpctl.cli.human.add_parsers`, in its place)."""
    a = sub.add_parser(
        "analyze",
        help="process one subject's recordings (§2.2) and optimise",
        description="The plate alone gives body mass, jump height (take-off impulse and flight "
        "time), the COG trajectory and the movement phases; --ankle adds y_TA and the sweep, "
        "--emg the activation and the subject-specific simulation, --vibration the measured "
        "muscle-tendon stiffness.",
    )
    a.add_argument(
        "--plate",
        type=Path,
        help="force plate CSV: time_s + force_z_N (or several force_z*_N, summed), or one "
        "plain column of force with --rate (or give --c3d or --force-file)",
    )
    add_trial_flags(a)
    a.add_argument(
        "--rate",
        type=finite,
        metavar="HZ",
        help="sampling rate of a plate file without a time column [Hz]",
    )
    a.add_argument("--ankle", type=Path, help="ankle marker CSV (time_s, ankle_z_m)")
    a.add_argument("--emg", type=Path, help="EMG CSV (time_s, emg_V)")
    a.add_argument("--vibration", type=Path, help="free-vibration CSV (time_s, angle_rad)")
    a.add_argument(
        "--vibration-inertia",
        type=finite,
        default=0.6,
        metavar="KG_M2",
        help="moment of inertia of the free-vibration load about the ankle [kg m^2]",
    )
    add_subject_flags(a, mass=False)
    a.add_argument(
        "--emg-lowpass",
        type=finite,
        default=15.0,
        metavar="HZ",
        help="low-pass corner of the EMG envelope [Hz] (default 15)",
    )
    a.add_argument(
        "--k-ga",
        type=finite,
        default=HumanLink().k_ga_N_per_m,
        metavar="N_PER_M",
        help="gastrocnemius stiffness, both legs [N/m], to split the measured complex",
    )
    add_executor_flags(a)
    add_engagement_flag(a)
    add_link_law_flag(a)
    add_toe_pivot_flag(a)
    add_soleus_flag(a, tasks=True)
    add_gastrocnemius_flag(a)
    add_decay_flag(a)
    add_out_flag(a, None, "analysis")


def add_parsers(sub) -> None:
    """Register ``c3d-info`` and ``analyze-batch``."""
    i = sub.add_parser("c3d-info", help="list a C3D file's plates, markers, channels and rates")
    i.add_argument("file", type=Path)
    i.add_argument("--json", action="store_true", help="print JSON instead of text")

    b = sub.add_parser(
        "analyze-batch",
        help="analyse every trial of a folder into one cohort table (CSV, Markdown, plot)",
        description="Every C3D, .mot/.sto, text export and plate.csv session of DIR is "
        "analysed as 'jumpctl analyze' would (each jump of a file on its own); trials that "
        "cannot be analysed are listed with their reason. Stature per file from "
        "DIR/subjects.csv (file,height_m[,sex]) or --height-m.",
    )
    b.add_argument("dir", type=Path, metavar="DIR")
    b.add_argument("--height-m", type=finite, default=1.75, metavar="H", help="stature [m]")
    b.add_argument("--sex", choices=["male", "female"], default="male")
    b.add_argument("--rate", type=finite, metavar="HZ", help="rate of text files without time")
    for flag in ("--emg-channel", "--ankle-marker", "--heel-marker", "--toe-marker"):
        b.add_argument(flag, metavar="LABEL", help="as for analyze, in every C3D file")
    b.add_argument("--knee-marker", metavar="LABEL", help="as for analyze, in every C3D file")
    b.add_argument("--with-sweep", action="store_true", help="run each trial's sweep too")
    b.add_argument(
        "--no-handover-variants", action="store_true", help="as for analyze, in every trial"
    )
    b.add_argument(
        "--link-engagement", choices=("handover", "slack"), default="handover", help="as analyze"
    )
    add_executor_flags(b)
    add_out_flag(b, None, "cohort")


def prepare(a: argparse.Namespace) -> None:
    """Check the trial inputs of ``analyze`` (one source) before anything is computed.

    Raises:
        ParameterError: none or several of --plate/--c3d/--force-file, or a flag that does
            not apply to the source given.
    """
    if a.command != "analyze":
        return
    check_muscle_flags(a)
    given = [f for f, v in (("--plate", a.plate), ("--c3d", a.c3d), ("--force-file", a.force_file))
             if v is not None]  # fmt: skip
    if len(given) != 1:
        raise ParameterError(
            "--plate/--c3d/--force-file", given or None, "give exactly one source of force"
        )
    c3d_only = {
        "--emg-channel": a.emg_channel,
        "--ankle-marker": a.ankle_marker,
        "--heel-marker": a.heel_marker,
        "--toe-marker": a.toe_marker,
        "--knee-marker": a.knee_marker,
    }
    for flag, v in c3d_only.items():
        if v is not None and a.c3d is None:
            raise ParameterError(flag, v, "applies to --c3d only")
    if a.c3d is not None or a.force_file is not None:
        for flag, v in (("--ankle", a.ankle), ("--emg", a.emg)):
            if v is not None:
                raise ParameterError(flag, str(v), f"cannot be combined with {given[0]}")
    if a.force_column and a.force_file is None:
        raise ParameterError("--force-column", a.force_column[0], "applies to --force-file only")
    if a.rate is not None and not a.rate > 0:
        raise ParameterError("--rate", a.rate, "must be a sampling rate > 0 Hz")


def _read(a: argparse.Namespace):
    from jumpctl.study.trial import C3dLabels, read_c3d_trial, read_csv_trial, read_text_trial

    if a.c3d is not None:
        labels = C3dLabels(
            a.emg_channel, a.ankle_marker, a.heel_marker, a.toe_marker, a.knee_marker
        )
        return read_c3d_trial(a.c3d, labels)
    if a.force_file is not None:
        return read_text_trial(a.force_file, a.rate, tuple(a.force_column))
    return read_csv_trial(a.plate, a.ankle, a.emg, a.rate)


def run_analyze(a: argparse.Namespace) -> int:
    """``jumpctl analyze``: the stages on every jump of the trial."""
    from jumpctl.model.human import HumanSubject
    from jumpctl.study.batch import cohort_rows, jump_windows, write_table
    from jumpctl.study.lab import analyze_trial
    from jumpctl.study.stages import AnalysisOptions, events_stage

    HumanSubject(a.height_m, 70.0, a.sex)  # validates the stature first
    opts = AnalysisOptions(
        k_ga_N_per_m=a.k_ga,
        emg_lowpass_Hz=a.emg_lowpass,
        link_engagement=a.link_engagement,
        link_law=a.link_law,
        toe_pivot=a.toe_pivot,
        soleus=a.soleus,
        gastrocnemius=a.gastrocnemius,
        soleus_fibre=a.soleus_fibre,
        muscle_parameters=a.muscle_parameters,
        ankle_moment_decay_s=a.ankle_moment_decay,
        sweep=not a.no_sweep,
        handover_variants=not a.no_handover_variants,
    )
    trial = _read(a)
    jumps = events_stage(trial)
    out = Path(a.out)
    results = []
    with executor_from_flag(a.executor) as ex:
        for i, (pa, (t0, t1)) in enumerate(zip(jumps, jump_windows(jumps), strict=True)):
            many = len(jumps) > 1
            s = analyze_trial(
                trial.window(t0, t1) if many else trial,
                out / f"jump_{i + 1}" if many else out,
                a.height_m,
                a.sex,
                opts,
                a.vibration,
                a.vibration_inertia,
                ex,
                a.workers,
                not a.no_progress,
                jump=pa,
            )
            results.append({"trial": trial.source.name, "jump": i + 1, "status": "ok", **s})
    if len(jumps) > 1:
        rows = cohort_rows(results)
        stats = write_table(out, rows)
        atomic_write_text(
            out / "summary.json",
            json.dumps({"kind": "analyze", "jumps": len(jumps), "cohort": stats}, indent=2) + "\n",
        )
    for s in results:
        for step in s["skipped"]:
            print(f"jumpctl analyze: skipped {step}", file=sys.stderr)
        print(_line(s, len(jumps)) + f" -> {a.final_out}")
    return 0


def _line(s: dict, n: int) -> str:
    def num(key: str, fmt: str) -> str:
        return "n/a" if s.get(key) is None else format(s[key], fmt)

    q = s["plate_quality"]
    flag = "" if q.get("heights_agree", True) else " (heights disagree)"
    head = f"jump {s['jump']}/{n}: " if n > 1 else ""
    return head + ", ".join(
        (
            f"mass {s['body_mass_kg']:.2f} kg",
            f"jump {s['measured_jump_height_m']:.3f} m above standing (flight "
            f"{s['jump_height_impulse_m']:.3f} m by impulse, "
            f"{s['jump_height_flight_time_m']:.3f} m by flight time{flag})",
            f"activation {num('activation_time_s', '.3f')} s",
            f"simulated {num('simulated_jump_height_m', '.3f')} m",
            f"optimum {num('optimal_jump_height_m', '.3f')} m at k_AT "
            f"{num('optimal_stiffness_N_per_m', '.3g')} N/m",
            f"best hand-over {(s.get('handover_variants') or {}).get('best_variant') or 'n/a'}",
        )
    )


def run(a: argparse.Namespace) -> int:
    """Run ``analyze``, ``c3d-info`` or ``analyze-batch``."""
    if a.command == "analyze":
        return run_analyze(a)
    if a.command == "c3d-info":
        from jumpctl.study.c3d import c3d_info, format_info

        info = c3d_info(a.file)
        print(json.dumps(info, indent=2) if a.json else format_info(info))
        return 0
    if a.command == "analyze-batch":
        return _batch(a)
    raise ParameterError("command", a.command, "unknown")  # pragma: no cover


def _batch(a: argparse.Namespace) -> int:
    from jumpctl.model.human import HumanSubject
    from jumpctl.report.cohort import write_cohort_plot
    from jumpctl.study.batch import (
        TrialJob,
        cohort_rows,
        find_trials,
        jobs_for,
        run_batch,
        write_table,
    )
    from jumpctl.study.stages import AnalysisOptions
    from jumpctl.study.trial import C3dLabels

    HumanSubject(a.height_m, 70.0, a.sex)
    files = find_trials(a.dir)
    out = Path(a.out)
    base = TrialJob(
        path=Path(),
        out_dir=out,
        height_m=a.height_m,
        sex=a.sex,
        labels=C3dLabels(a.emg_channel, a.ankle_marker, a.heel_marker, a.toe_marker, a.knee_marker),
        rate_Hz=a.rate,
        options=AnalysisOptions(
            sweep=a.with_sweep,
            link_engagement=a.link_engagement,
            handover_variants=not a.no_handover_variants,
        ),
    )
    jobs = jobs_for(files, a.dir, out, base)
    with executor_from_flag(a.executor) as ex:
        results = run_batch(jobs, ex, a.workers, not a.no_progress)
    rows = cohort_rows(results)
    stats = write_table(out, rows)
    write_cohort_plot(out / "cohort.png", rows)
    failed = [r for r in rows if r["status"] != "ok"]
    summary = {
        "kind": "analyze-batch",
        "folder": str(a.dir),
        "trials": len(jobs),
        "jumps_analysed": len(rows) - len(failed),
        "failed": [{"trial": r["trial"], "reason": r["reason"]} for r in failed],
        "cohort": stats,
    }
    atomic_write_text(out / "summary.json", json.dumps(to_jsonable(summary), indent=2) + "\n")
    for r in failed:
        print(f"jumpctl analyze-batch: {r['trial']}: {r['reason']}", file=sys.stderr)
    print(
        f"{len(jobs)} trials, {summary['jumps_analysed']} jumps analysed, {len(failed)} failed "
        f"-> {a.final_out}/cohort.csv, cohort.md, cohort.png"
    )
    return 0
