"""One subject's trial: ``jumpctl analyze`` (§2.2) as a row of stages with typed results.

read (:mod:`jumpctl.study.trial`: CSV, C3D, OpenSim storage, force-platform exports) →
**events** (:func:`events_stage`: body mass, onset, take-off, landing, phases, both heights;
:mod:`jumpctl.study.events`) → **subject model** (:func:`subject_stage`: the scaled model from
the plate's mass and the stature, the link's properties from the free vibration or the
defaults) → **simulation** (:func:`simulation_stage`: the subject-specific simulation at the
EMG's activation and the timing × stiffness sweep at the measured trajectory) →
**comparison** (:func:`comparison_stage`: the chapter's measured-against-simulated numbers).
Each stage takes the results of the ones before it and returns its own; each is tested alone.

The force plate alone gives the body mass, the jump height by take-off impulse and by flight
time, the COG trajectory of eq. 15 and the movement phases. With the ankle marker, the COG
relative to the ankle (eq. 16) and the sweep; with the EMG as well, the subject-specific
simulation at the measured activation. What needs a missing input is ``null`` in
``summary.json`` with its reason under ``not_available``, never guessed, and the step that
needs it is listed under ``skipped``.

Synthetic sessions: :func:`render_session` (the project's own model, re-exported from
:mod:`jumpctl.study.model_session`) and :func:`jumpctl.study.synthetic.write_analytic_session`
(independent of it).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy import signal

from jumpctl.io.atomic import atomic_write_text
from jumpctl.io.results import to_jsonable, write_result
from jumpctl.model.human import SOLEUS, HumanLink
from jumpctl.model.link import Activation
from jumpctl.model.muscle import MUSCLE_PARAMETER_SETS
from jumpctl.study.chapter import chapter_comparisons, chapter_stage
from jumpctl.study.csvdata import write_columns
from jumpctl.study.model_session import VIBRATION_INERTIA_KG_M2, render_session
from jumpctl.study.plate import PlateAnalysis
from jumpctl.study.stages import (
    AnalysisOptions,
    SubjectModel,
    activation_stage,
    events_stage,
    subject_stage,
)
from jumpctl.study.trial import Trial, read_csv_trial

if TYPE_CHECKING:
    from jumpctl.study.emg import EmgAnalysis
    from jumpctl.study.sweep import SweepSpec

__all__ = [
    "render_session",
    "analyze_session",
    "analyze_trial",
    "AnalysisOptions",
    "SubjectModel",
    "SimulationStage",
    "events_stage",
    "activation_stage",
    "subject_stage",
    "simulation_stage",
    "comparison_stage",
    "VIBRATION_INERTIA_KG_M2",
]


def _smooth(x: np.ndarray, fs: float, cutoff_Hz: float) -> np.ndarray:
    b, a = signal.butter(2, cutoff_Hz / (fs / 2))
    return signal.filtfilt(b, a, x)


def _model_ankle_height(leg, q0: np.ndarray) -> float:
    """y_A of the model's start posture on the toes (foot at 20°) [m]."""
    import pinocchio as pin

    from jumpctl.model.leg import Contact

    m, d = leg.models[Contact.TOE_PIVOT], leg.datas[Contact.TOE_PIVOT]
    pin.framesForwardKinematics(m, d, np.concatenate([[math.radians(20.0)], q0]))
    return float(d.oMf[leg.frames[Contact.TOE_PIVOT].ankle].translation[2])


@dataclass
class SimulationStage:
    """The simulation stage's result.

    Attributes:
        leg: The subject's model.
        reference: The measured y_TA trajectory the controller tracks (from its start).
        start_time_s: The simulation's start on the recording's clock [s].
        run: The subject-specific simulation (None without EMG).
        sweep: The sweep's subject record (None without the sweep).
        columns: Measured signals for ``measured.csv``.
        ankle: Ankle height, velocity, acceleration on the plate's clock.
        base: The simulations' configuration without activation (the sweep's).
        ankle_ref: The measured ankle rise from the model's start (the soleus's ``ankle``
            task).
    """

    leg: Any
    reference: Any
    start_time_s: float
    run: Any = None
    sweep: dict | None = None
    columns: dict = field(default_factory=dict)
    ankle: tuple | None = None
    base: Any = None
    ankle_ref: Any = None


def simulation_stage(
    trial: Trial,
    pa: PlateAnalysis,
    em: EmgAnalysis | None,
    model: SubjectModel,
    opts: AnalysisOptions,
    out_dir: Path,
    executor=None,
    workers: int | None = None,
    progress: bool = True,
) -> SimulationStage:
    """The subject-specific simulation at the EMG's activation and the sweep (needs the ankle).

    Raises:
        DataError: an ankle record that does not cover the plate's clock.
    """
    from jumpctl.sim.human import (
        HumanJumpConfig,
        SampledTrajectory,
        human_leg,
        simulate_human,
        start_com_above_ankle,
        start_posture,
    )
    from jumpctl.study.ankle import ankle_signal_on_clock
    from jumpctl.study.sweep import SweepSpec, study

    t = pa.t
    subject = model.subject
    leg = human_leg(subject)
    an = trial.ankle_z
    ya, va, aa = ankle_signal_on_clock(an.source, an.t, an.x, t, what=an.label)
    fs = 1.0 / float(np.median(np.diff(t)))
    # the simulation starts 0.1 s before the movement; y_TA relative to its start value
    i0 = int(np.searchsorted(t, max(pa.movement_onset_s - 0.1, t[0])))
    y_ta = pa.com_rise_m - ya
    a_ta = _smooth(pa.com_acceleration_mps2, fs, 20.0) - aa
    q0 = start_posture(leg)
    y0 = start_com_above_ankle(leg, np.concatenate([[math.radians(20.0)], q0]))
    ts = t[i0:] - t[i0]
    key = hashlib.sha1(np.ascontiguousarray(np.column_stack([t, y_ta])).tobytes()).hexdigest()
    ref = SampledTrajectory(
        ts,
        y0 + y_ta[i0:] - y_ta[i0],
        pa.com_velocity_mps[i0:] - va[i0:],
        a_ta[i0:],
        key=f"measured-{key}",
    )
    base = HumanJumpConfig(
        subject=subject,
        link=model.link,
        y_ta_ref=ref,
        link_engagement=opts.link_engagement,
        link_law=opts.link_law,
    )
    # the soleus's ankle task: the subject's own ankle rise (the marker), from the model's start
    ankle_ref = SampledTrajectory(
        ts, _model_ankle_height(leg, q0) + ya[i0:] - ya[i0], va[i0:], aa[i0:], key=f"ankle-{key}"
    )
    y_a_ref = ankle_ref if opts.soleus == "ankle" else None
    run = None
    if em is not None:
        gastro, sol = MUSCLE_PARAMETER_SETS[opts.muscle_parameters]
        run = simulate_human(
            replace(
                base,
                activation=Activation(
                    time_s=max(em.activation_time_s - t[i0], 0.0), knee_angle_rad=None
                ),
                soleus=SOLEUS if opts.soleus is not None else None,
                y_a_ref=y_a_ref,
                gastrocnemius=opts.gastrocnemius,
                gastrocnemius_muscle=gastro,
                soleus_fibre=sol if opts.soleus_fibre else None,
                ankle_moment_decay_s=opts.ankle_moment_decay_s,
            ),
            leg,
        )
    sub = None
    if opts.sweep:
        k_at, b = model.k_at_N_per_m, model.damping_N_s_per_m
        t_low = float(ts[int(np.argmin(ref.y_m))])
        t_end = float(ts[-1]) - 0.01
        spec = opts.spec or SweepSpec(
            stiffness_N_per_m=tuple(np.geomspace(k_at / 10, k_at * 10, opts.n_stiffness).tolist()),
            activation_times_s=tuple(np.linspace(t_low, t_end, opts.n_activation).tolist()),
            k_ga_N_per_m=model.k_ga_N_per_m,
            damping_N_s_per_m=b,
            link_engagement=opts.link_engagement,
            link_law=opts.link_law,
        )
        sw = study(
            [subject],
            spec,
            out_dir / "sweep",
            own_k_at_N_per_m=[k_at],
            executor=executor,
            workers=workers,
            progress=progress,
            references=[ref],
        )
        sub = sw["subjects"][0]
    cols = {"ankle_z_m": ya, "y_ta_m": y_ta}
    return SimulationStage(leg, ref, float(t[i0]), run, sub, cols, (ya, va, aa), base, ankle_ref)


def _plate_summary(pa: PlateAnalysis) -> dict:
    return {
        "body_mass_kg": pa.body_mass_kg,
        "measured_jump_height_m": pa.jump_height_m,
        "jump_height_impulse_m": pa.flight_height_impulse_m,
        "jump_height_flight_time_m": pa.flight_height_flight_time_m,
        "flight_time_s": pa.flight_time_s,
        "takeoff_velocity_mps": pa.takeoff_velocity_mps,
        "takeoff_com_rise_m": float(pa.com_rise_m[-1]),
        "lowest_com_m": float(np.min(pa.com_rise_m)),
        "measured_takeoff_time_s": pa.takeoff_time_s,
        "measured_landing_time_s": pa.landing_time_s,
        "movement_onset_s": pa.movement_onset_s,
        "phases_s": pa.phases_s,
        "plate_quality": pa.quality,
    }


def comparison_stage(
    pa: PlateAnalysis,
    em: EmgAnalysis | None,
    model: SubjectModel,
    sim: SimulationStage | None,
    has_ankle: bool,
) -> dict:
    """The summary: measured numbers, the model's, and the chapter's comparisons.

    ``not_available`` gives the reason of every ``null``; ``skipped`` lists the steps not run.
    """
    na: dict[str, str] = {}
    skipped: list[str] = []
    if em is None:
        na["activation_time_s"] = "needs --emg"
    if model.vibration is None:
        na["free_vibration"] = "needs --vibration"
    summary: dict = {
        "kind": "analysis",
        **_plate_summary(pa),
        "activation_time_s": em.activation_time_s if em else None,
        "emg_quality": em.quality if em else None,
        "muscle_tendon_stiffness_N_per_m": model.k_mtc_N_per_m,
        "k_ga_N_per_m": model.k_ga_N_per_m,
        "k_at_N_per_m": model.k_at_N_per_m,
        "damping_N_s_per_m": model.damping_N_s_per_m,
        "link_properties_from": model.link_properties_from,
        "free_vibration": asdict(model.vibration) if model.vibration is not None else None,
    }
    if not has_ankle:
        for k in ("y_ta", "sweep"):
            na[k] = "needs --ankle"
        na["simulation"] = "needs --ankle" + (" and --emg" if em is None else "")
        skipped += [
            "subject-specific simulation (needs --ankle and --emg)",
            "timing x stiffness sweep (needs --ankle)",
        ]
    elif sim is not None:
        if sim.run is None:
            na["simulation"] = "needs --emg"
            skipped.append("subject-specific simulation (needs --emg)")
        sub = sim.sweep
        t0 = summary["simulation_start_time_s"] = sim.start_time_s
        own_knee = None
        if sub is not None:
            own_knee = sub.get("own_best_knee_angle_deg")
            summary.update(
                {
                    "simulation_start_time_s": t0,
                    "optimal_activation_time_s": sub["optimal_activation_time_s"] + t0,
                    "optimal_knee_angle_deg": sub["optimal_knee_angle_deg"],
                    "optimal_stiffness_N_per_m": sub["optimal_k_at_N_per_m"],
                    "optimal_jump_height_m": sub["optimal_jump_height_m"],
                    "own_stiffness_best_timing_jump_height_m": sub.get("own_jump_height_m"),
                    "own_stiffness_optimal_knee_angle_deg": own_knee,
                    "stiffness_ratio_optimal_to_own": sub.get("stiffness_ratio_optimal_to_own"),
                    "stiffness_optimum_interior": sub["stiffness_optimum_interior"],
                    # the bounded search between the grid neighbours of the best grid instant
                    "refined_optimal_activation_time_s": (
                        sub["refined_activation_time_s"] + t0
                        if sub.get("refined_activation_time_s") is not None
                        else None
                    ),
                    "refined_optimal_knee_angle_deg": sub.get("refined_knee_angle_deg"),
                    "refined_optimal_jump_height_m": sub.get("refined_jump_height_m"),
                }
            )
        else:
            skipped.append("timing x stiffness sweep (--no-sweep)")
            na["sweep"] = "not run (--no-sweep)"
        if sim.run is not None:
            s = sim.run.summary
            summary = {**s, **summary}
            summary.update(
                {
                    "knee_angle_at_activation_deg": s["activation_knee_angle_deg"],
                    "simulated_jump_height_m": s["jump_height_m"],
                    "activation_knee_angle_before_optimum_deg": (
                        s["activation_knee_angle_deg"] - own_knee if own_knee is not None else None
                    ),
                    "activation_time_s": em.activation_time_s,
                    "gravity_mps2": sim.leg.gravity_mps2,
                    "mass_kg": sim.leg.mass_kg,
                }
            )
    for key in (
        "simulated_jump_height_m",
        "knee_angle_at_activation_deg",
        "activation_knee_angle_before_optimum_deg",
    ):
        if key not in summary:
            summary[key] = None
            na[key] = na.get("simulation", "needs --ankle and --emg")
    for key in ("optimal_activation_time_s", "optimal_stiffness_N_per_m", "optimal_jump_height_m"):
        if key not in summary:
            summary[key] = None
            na[key] = na.get("sweep", "needs --ankle")
    summary["not_available"] = na
    summary["skipped"] = skipped
    return summary


def _needs_lab_signal(reason: str) -> bool:
    return reason.startswith("needs") and any(
        w in reason for w in ("--ankle", "--emg", "ankle marker", "EMG", "markers")
    )


def analyze_trial(
    trial: Trial,
    out_dir: str | Path,
    height_m: float,
    sex: str = "male",
    opts: AnalysisOptions | None = None,
    vibration: str | Path | None = None,
    vibration_inertia_kg_m2: float = VIBRATION_INERTIA_KG_M2,
    executor=None,
    workers: int | None = None,
    progress: bool = True,
    jump: PlateAnalysis | None = None,
) -> dict:
    """The stages on one trial (its first jump, or ``jump``); writes results into ``out_dir``.

    Outputs: ``summary.json``, ``measured.csv`` (processed signals), with the ankle
    ``human.urdf``; with the simulation ``trajectory.npz``; with the sweep ``sweep/``.
    """
    opts = opts or AnalysisOptions()
    pa = jump if jump is not None else events_stage(trial)[0]
    model = subject_stage(
        pa, height_m, sex, opts.toe_pivot, vibration, vibration_inertia_kg_m2, opts.k_ga_N_per_m
    )
    em = activation_stage(trial, pa, opts.emg_lowpass_Hz)
    out = Path(out_dir)
    cols = {"time_s": pa.t, "com_rise_m": pa.com_rise_m, "com_velocity_mps": pa.com_velocity_mps}
    sim = None
    if trial.ankle_z is not None:
        sim = simulation_stage(trial, pa, em, model, opts, out, executor, workers, progress)
        cols.update(sim.columns)
        atomic_write_text(out / "human.urdf", sim.leg.urdf_text)  # type: ignore[attr-defined]
    summary = comparison_stage(pa, em, model, sim, trial.ankle_z is not None)
    blocks, na = chapter_stage(trial, pa, em, sim, opts)
    summary.update(blocks)
    summary["not_available"].update(na)
    if trial.missing:  # a batch-wide label this file lacks: analysed with what it has
        summary["missing_inputs"] = list(trial.missing)
        why = "; ".join(trial.missing)
        summary["not_available"] = {
            k: f"{v} (not in the file: {why})" if _needs_lab_signal(v) else v
            for k, v in summary["not_available"].items()
        }
    summary["chapter_comparisons"] = chapter_comparisons(summary, summary["not_available"])
    if em is not None:
        cols["emg_envelope"] = np.interp(pa.t, em.t, em.envelope)
    out.mkdir(parents=True, exist_ok=True)
    if sim is not None and sim.run is not None:
        write_result(out, summary, dict(sim.run.arrays))
    else:
        atomic_write_text(out / "summary.json", json.dumps(to_jsonable(summary), indent=2) + "\n")
    write_columns(out / "measured.csv", tuple(cols), list(cols.values()))
    return summary


def analyze_session(
    plate: str | Path,
    ankle: str | Path | None,
    emg: str | Path | None,
    out_dir: str | Path,
    height_m: float,
    sex: str = "male",
    vibration: str | Path | None = None,
    vibration_inertia_kg_m2: float = VIBRATION_INERTIA_KG_M2,
    k_ga_N_per_m: float = HumanLink().k_ga_N_per_m,
    spec: SweepSpec | None = None,
    emg_lowpass_Hz: float = 15.0,
    n_stiffness: int = 9,
    n_activation: int = 13,
    executor=None,
    workers: int | None = None,
    progress: bool = True,
    plate_rate_Hz: float | None = None,
    link_engagement: str = "handover",
    link_law: str = "cable",
    toe_pivot: str = "mtp",
    soleus: str | None = None,
    gastrocnemius: str = "isometric",
    soleus_fibre: bool = False,
    muscle_parameters: str = "geyer-herr-2010",
    ankle_moment_decay_s: float | None = None,
) -> dict:
    """The chapter's pipeline on one subject's CSV recordings (:func:`analyze_trial`).

    Args:
        plate: Force-plate file (required).
        ankle: Ankle-marker file, or None (no y_TA, no simulation, no sweep).
        emg: EMG file, or None (no activation instant, no simulation).
        out_dir: Result directory.
        height_m: Stature [m].
        sex: de Leva's table.
        vibration: Free-vibration file, or None (default link properties, labelled).
        vibration_inertia_kg_m2: The free-vibration rig's load [kg·m²].
        k_ga_N_per_m: Gastrocnemius stiffness, both legs [N/m].
        spec: Sweep grid (default: around the subject's own stiffness and trajectory).
        emg_lowpass_Hz: Low-pass corner of the EMG envelope [Hz].
        n_stiffness: Stiffness values of the default grid.
        n_activation: Activation instants of the default grid.
        executor: ``concurrent.futures`` executor for the sweep.
        workers: Worker processes for the sweep.
        progress: Show a progress bar.
        plate_rate_Hz: Sampling rate of a plate file without a time column [Hz].
        link_engagement: See :class:`AnalysisOptions` (also ``link_law``, ``toe_pivot``,
            ``soleus``, ``gastrocnemius``, ``soleus_fibre``, ``muscle_parameters``,
            ``ankle_moment_decay_s``).
        link_law: The link's force law.
        toe_pivot: The model foot's virtual joint with the ground.
        soleus: The soleus's task, or None.
        gastrocnemius: ``"isometric"`` or ``"hill"``.
        soleus_fibre: The soleus as a second Hill fibre.
        muscle_parameters: The fibres' parameter set.
        ankle_moment_decay_s: The ankle moment's decay after activation [s].

    Raises:
        DataError: an unusable recording (file, column and reason named).
        ParameterError: a bad option, implausible stature, or a measured muscle–tendon
            stiffness not below the gastrocnemius stiffness.
    """
    opts = AnalysisOptions(
        k_ga_N_per_m=k_ga_N_per_m,
        spec=spec,
        emg_lowpass_Hz=emg_lowpass_Hz,
        n_stiffness=n_stiffness,
        n_activation=n_activation,
        link_engagement=link_engagement,
        link_law=link_law,
        toe_pivot=toe_pivot,
        soleus=soleus,
        gastrocnemius=gastrocnemius,
        soleus_fibre=soleus_fibre,
        muscle_parameters=muscle_parameters,
        ankle_moment_decay_s=ankle_moment_decay_s,
    )
    trial = read_csv_trial(plate, ankle, emg, plate_rate_Hz)
    return analyze_trial(
        trial,
        out_dir,
        height_m,
        sex,
        opts,
        vibration,
        vibration_inertia_kg_m2,
        executor,
        workers,
        progress,
    )
