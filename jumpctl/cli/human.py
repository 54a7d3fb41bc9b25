"""The human-jump commands of ``jumpctl`` (§2 of the chapter).

``human-model``, ``simulate-human``, ``synth-session`` and ``sweep``; ``analyze`` is registered
in its place from :mod:`jumpctl.cli.lab`, with the other lab commands.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from jumpctl.cli import lab
from jumpctl.cli.common import (
    add_executor_flags,
    add_human_link_flags,
    add_out_flag,
    add_subject_flags,
    executor_from_flag,
    fill_subject_defaults,
    finite,
    flags_named,
    nonnegative_int,
    positive,
    positive_int,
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
from jumpctl.io.results import write_result
from jumpctl.model.human import (
    SOLEUS,
    HumanDescription,
    HumanLink,
    HumanSubject,
    write_human_urdf,
)
from jumpctl.model.link import Activation
from jumpctl.model.muscle import MUSCLE_PARAMETER_SETS

__all__ = ["COMMANDS", "add_parsers", "run"]

_LINK = HumanLink()


def add_parsers(sub) -> None:
    """Register the human commands on the ``jumpctl`` sub-parser set."""
    h = sub.add_parser("human-model", help="write a subject-scaled human URDF (de Leva 1996)")
    add_subject_flags(h)
    add_out_flag(h, None, "model")

    s = sub.add_parser("simulate-human", help="simulate a human countermovement jump (§2)")
    add_subject_flags(s)
    add_human_link_flags(s)
    s.add_argument("--no-link", action="store_true", help="no gastrocnemius link")
    g = s.add_mutually_exclusive_group()
    g.add_argument("--activation-time", type=finite, metavar="S", help="activation instant [s]")
    g.add_argument(
        "--activation-knee-deg",
        type=finite,
        metavar="DEG",
        help="activate when the extending knee reaches this flexion [deg]",
    )
    add_engagement_flag(s)
    add_link_law_flag(s)
    add_toe_pivot_flag(s)
    add_soleus_flag(s)
    add_gastrocnemius_flag(s)
    add_decay_flag(s)
    add_out_flag(s, "runs/human")

    y = sub.add_parser(
        "synth-session",
        help="render plate, ankle, EMG and free-vibration files of a synthetic subject",
        description="Render a session's recordings and truth.json. --kind analytic (default): "
        "an analytic countermovement jump, independent of the project's model; --kind model: "
        "a virtual subject simulated by the project's own model (a circular check).",
    )
    y.add_argument(
        "--kind",
        choices=["analytic", "model"],
        default="analytic",
        help="analytic force profile (default) or the project's own model",
    )
    add_subject_flags(y)
    add_human_link_flags(y)
    y.set_defaults(k_at=8.0e5)
    y.add_argument(
        "--activation-time",
        type=finite,
        metavar="S",
        help="activation instant from the movement onset [s] (--kind model; default 0.675)",
    )
    y.add_argument(
        "--flight-height",
        type=finite,
        metavar="M",
        help="rise of the COG after take-off [m] (--kind analytic; default 0.30)",
    )
    y.add_argument(
        "--emg-rise",
        type=finite,
        metavar="S",
        help="rise time of the EMG burst [s], 0 for a sharp onset (--kind analytic; default 0.04)",
    )
    y.add_argument(
        "--plate-offset",
        type=finite,
        metavar="N",
        help="constant force-plate offset [N] (--kind analytic; default 0)",
    )
    y.add_argument(
        "--plate-drift",
        type=finite,
        metavar="N_PER_S",
        help="linear force-plate drift [N/s] (--kind analytic; default 0)",
    )
    y.add_argument(
        "--seed", type=nonnegative_int, default=0, help="noise seed (default %(default)s)"
    )
    add_out_flag(y, None, "recordings")

    lab.add_analyze_parser(sub)

    w = sub.add_parser("sweep", help="activation x tendon-stiffness study (Fig. 4)")
    add_subject_flags(w, fill=False)
    w.add_argument(
        "--cohort",
        type=positive_int,
        metavar="N",
        help="N virtual subjects from the chapter's spread (instead of one subject)",
    )
    w.add_argument(
        "--seed", type=nonnegative_int, default=0, help="cohort seed (default %(default)s)"
    )
    w.add_argument(
        "--k-min",
        type=finite,
        default=1e5,
        metavar="N_PER_M",
        help="lowest k_AT, both legs [N/m] (default %(default).0e)",
    )
    w.add_argument(
        "--k-max",
        type=finite,
        default=1e7,
        metavar="N_PER_M",
        help="highest k_AT [N/m] (default %(default).0e)",
    )
    w.add_argument(
        "--n-k",
        type=positive_int,
        default=9,
        metavar="N",
        help="stiffness values, log spaced (default %(default)s); each subject's own k_AT is "
        "swept as one more row",
    )
    w.add_argument(
        "--t-min",
        type=finite,
        default=0.55,
        metavar="S",
        help="earliest activation [s] (default %(default)s)",
    )
    w.add_argument(
        "--t-max",
        type=finite,
        default=0.84,
        metavar="S",
        help="latest activation [s] (default %(default)s)",
    )
    w.add_argument(
        "--n-t",
        type=positive_int,
        default=13,
        metavar="N",
        help="activation instants (default %(default)s)",
    )
    add_human_link_flags(w, k_at=False)
    add_executor_flags(w)
    add_engagement_flag(w)
    add_link_law_flag(w)
    w.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the cases on the Dask cluster of this scheduler (e.g. tcp://host:8786; "
        "needs the jumpctl[dask] extra here and on every worker)",
    )
    add_out_flag(w, None, "sweep (resumable)")


COMMANDS = ("human-model", "simulate-human", "synth-session", "sweep")


def prepare(a: argparse.Namespace) -> None:
    """Check flags against each other before anything is computed.

    Raises:
        ParameterError: a value that cannot mean what was written, named by its flag.
    """
    if a.command == "sweep":
        if a.scheduler is not None:
            for flag, val in (("--executor", a.executor), ("--workers", a.workers)):
                if val is not None:
                    raise ParameterError(
                        "--scheduler", a.scheduler, f"cannot be combined with {flag}"
                    )
        given = fill_subject_defaults(a)
        if a.cohort is not None and given:
            raise ParameterError(
                "--cohort", a.cohort, f"draws its own subjects: drop {', '.join(given)}"
            )
    if a.command == "synth-session":
        model_only = {"--activation-time": a.activation_time}
        analytic_only = {
            "--flight-height": a.flight_height,
            "--emg-rise": a.emg_rise,
            "--plate-offset": a.plate_offset,
            "--plate-drift": a.plate_drift,
        }
        wrong = model_only if a.kind == "analytic" else analytic_only
        for flag, value in wrong.items():
            if value is not None:
                other = "model" if a.kind == "analytic" else "analytic"
                raise ParameterError(flag, value, f"applies to --kind {other} only")
        if a.emg_rise is not None and not 0.0 <= a.emg_rise <= 0.2:
            raise ParameterError("--emg-rise", a.emg_rise, "must be 0-0.2 s")
        if a.activation_time is not None and a.activation_time < 0:
            raise ParameterError("--activation-time", a.activation_time, "must be >= 0 s")
    if a.command == "simulate-human":
        check_muscle_flags(a)
    if a.command == "simulate-human":
        if a.no_link and a.activation_knee_deg is not None:
            raise ParameterError("--no-link", True, "cannot be combined with --activation-knee-deg")
        if a.no_link and a.activation_time is not None:
            raise ParameterError("--no-link", True, "cannot be combined with --activation-time")


def run(a: argparse.Namespace) -> int:
    """Run one of :data:`COMMANDS`."""
    if a.command == "human-model":
        subj = HumanSubject(a.height_m, a.mass_kg, a.sex)
        path = write_human_urdf(a.out, subj)
        d = HumanDescription.from_subject(subj)
        table = {
            "subject": {"height_m": subj.height_m, "mass_kg": subj.mass_kg, "sex": subj.sex},
            "segments": {
                k: {
                    "mass_kg": v.mass_kg,
                    "length_m": v.length_m,
                    "com_from_proximal_m": v.com_from_proximal_m,
                    "inertia_com_kg_m2": v.inertia_com_kg_m2,
                }
                for k, v in d.segments.items()
            },
            "ankle_in_foot_m": d.ankle_in_foot,
            "heel_in_foot_m": d.heel_in_foot,
            "achilles_insertion_in_foot_m": d.insertion_b_in_foot,
            "gastrocnemius_origin_from_knee_m": d.insertion_c_from_knee,
            "achilles_moment_arm_m": d.achilles_moment_arm_m,
        }
        atomic_write_text(Path(a.out) / "human_model.json", json.dumps(table, indent=2) + "\n")
        print(f"wrote {a.final_out / path.name} ({d.mass_kg:.2f} kg, {subj.height_m:.3f} m)")
        return 0
    if a.command == "simulate-human":
        from jumpctl.sim.human import HumanJumpConfig, human_leg, simulate_human

        subj = HumanSubject(a.height_m, a.mass_kg, a.sex, a.toe_pivot)
        link = None if a.no_link else HumanLink(a.k_ga, a.k_at, a.damping)
        if a.activation_knee_deg is not None:
            act = Activation(knee_angle_rad=math.radians(a.activation_knee_deg))
        else:
            act = Activation(
                time_s=0.675 if a.activation_time is None else a.activation_time,
                knee_angle_rad=None,
            )
        gastrocnemius_fibre, soleus_fibre = MUSCLE_PARAMETER_SETS[a.muscle_parameters]
        cfg = HumanJumpConfig(
            subject=subj,
            link=link,
            activation=act,
            link_engagement=a.link_engagement,
            link_law=a.link_law,
            soleus=SOLEUS if a.soleus else None,
            gastrocnemius=a.gastrocnemius,
            gastrocnemius_muscle=gastrocnemius_fibre,
            soleus_fibre=soleus_fibre if a.soleus_fibre else None,
            ankle_moment_decay_s=a.ankle_moment_decay,
        )
        res = simulate_human(cfg)
        leg = human_leg(subj)
        out = write_result(a.out, res.summary, res.arrays)
        atomic_write_text(Path(out) / "human.urdf", leg.urdf_text)
        s = res.summary
        print(
            f"jump height {s['jump_height_m']:.4f} m, activation at "
            f"{s['activation_knee_angle_deg'] or float('nan'):.1f} deg knee -> {a.final_out}"
        )
        return 0
    if a.command == "synth-session":
        subj = HumanSubject(a.height_m, a.mass_kg, a.sex)
        link = HumanLink(a.k_ga, a.k_at, a.damping)
        if a.kind == "model":
            from jumpctl.study.lab import render_session

            t_act = 0.675 if a.activation_time is None else a.activation_time
            truth = render_session(a.out, subj, link, t_act, a.seed)
            jump = truth["jump_height_m"]
        else:
            from jumpctl.study.synthetic import AnalyticJump, write_analytic_session

            with flags_named(
                a,
                {
                    "flight_height_m": "--flight-height",
                    "body_mass_kg": "--mass-kg",
                    "height_m": "--height-m",
                },
            ):
                jump_spec = AnalyticJump(
                    body_mass_kg=a.mass_kg,
                    height_m=a.height_m,
                    flight_height_m=0.30 if a.flight_height is None else a.flight_height,
                )
            truth = write_analytic_session(
                a.out,
                jump_spec,
                emg_rise_s=0.04 if a.emg_rise is None else a.emg_rise,
                mtc_stiffness_N_per_m=link.series_stiffness_N_per_m / 2,
                mtc_damping_N_s_per_m=link.damping_N_s_per_m / 2,
                achilles_moment_arm_m=HumanDescription.from_subject(subj).achilles_moment_arm_m,
                plate_offset_N=a.plate_offset or 0.0,
                plate_drift_N_per_s=a.plate_drift or 0.0,
                seed=a.seed,
            )
            jump = truth["jump_height_m"]
        flight = truth.get("flight_height_m")
        extra = f", flight {flight:.3f} m" if flight is not None else ""
        print(
            f"wrote plate.csv, ankle.csv, emg.csv, vibration.csv, truth.json ({a.kind}) into "
            f"{a.final_out} (jump {jump:.3f} m above standing{extra}, activation "
            f"{truth['activation_time_s']:.3f} s)"
        )
        return 0
    if a.command == "sweep":
        from jumpctl.study.sweep import SweepSpec, cohort, study

        for name in ("k_min", "k_max", "k_ga"):
            positive(f"--{name.replace('_', '-')}", getattr(a, name))
        if a.k_min >= a.k_max:
            raise ParameterError("--k-min/--k-max", (a.k_min, a.k_max), "min must be < max")
        if a.t_min >= a.t_max:
            raise ParameterError("--t-min/--t-max", (a.t_min, a.t_max), "min must be < max")
        for name in ("n_k", "n_t"):
            if getattr(a, name) < 3:
                raise ParameterError(
                    f"--{name.replace('_', '-')}", getattr(a, name), "must be >= 3"
                )
        spec = SweepSpec(
            stiffness_N_per_m=tuple(np.geomspace(a.k_min, a.k_max, a.n_k).tolist()),
            activation_times_s=tuple(np.linspace(a.t_min, a.t_max, a.n_t).tolist()),
            k_ga_N_per_m=a.k_ga,
            damping_N_s_per_m=a.damping,
            link_engagement=a.link_engagement,
            link_law=a.link_law,
        )
        if a.cohort is not None:
            members = cohort(a.cohort, a.seed)
            subjects = [m[0] for m in members]
            own = [m[1] for m in members]
        else:
            subj = HumanSubject(a.height_m, a.mass_kg, a.sex)
            subjects, own = [subj], [_LINK.k_at_N_per_m]
        with _sweep_executor(a) as ex:
            s = study(
                subjects,
                spec,
                a.out,
                own,
                executor=ex,
                workers=a.workers,
                progress=not a.no_progress,
                force=a.force,
            )
        best = s["subjects"]
        print(
            f"{s['n_cases']} cases ({s['n_failed']} failed) in {s['wall_time_s']:.1f} s; optimal "
            f"k_AT {np.median([b['optimal_k_at_N_per_m'] for b in best]):.3g} N/m (median), "
            f"interior optima: activation {s['activation_optimum_interior_all']}, stiffness "
            f"{s['stiffness_optimum_interior_all']} -> {a.final_out}"
        )
        return 0
    raise ParameterError("command", a.command, "unknown")  # pragma: no cover


@contextlib.contextmanager
def _sweep_executor(a: argparse.Namespace) -> Iterator[Any]:
    """The sweep's executor: a Dask cluster (``--scheduler``), ``--executor``, or the default."""
    if a.scheduler is None:
        with executor_from_flag(a.executor) as ex:
            yield ex
        return
    from jumpctl.study.dask import connect

    ex = connect(a.scheduler)  # refused here, before the result directory is touched
    try:
        yield ex
    finally:
        ex.shutdown()
