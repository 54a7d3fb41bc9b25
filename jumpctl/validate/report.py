"""A validation of one result: the replays, ``validation.json``, the comparison figure.

:func:`validate` runs the MuJoCo replays and returns the validation record (nothing written);
:func:`write_validation` writes it into the result directory, beside its files and without
touching them: ``validation.json``, ``validation.png`` and one ``mujoco_<mode>.npz`` per mode
(the MuJoCo run at the recorded sample times, for the viewer), each written atomically.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from jumpctl.io.atomic import atomic_write, atomic_write_text
from jumpctl.io.results import to_jsonable, write_npz_atomic
from jumpctl.model.leg import Contact, LegModel
from jumpctl.validate.engine import import_mujoco
from jumpctl.validate.linear import open_loop_linearisation
from jumpctl.validate.metrics import (
    differences,
    mujoco_metrics,
    mujoco_takeoff,
    project_metrics,
)
from jumpctl.validate.mjcf import ContactSettings, load_mjcf
from jumpctl.validate.recording import Recording
from jumpctl.validate.replay import MujocoRun, TrackingGains, replay

__all__ = [
    "Validation",
    "validate",
    "sweep_settings",
    "open_loop_conditioning",
    "conditioning_warning",
    "linearisation_note",
    "ILL_CONDITIONED_RELATIVE",
    "ILL_CONDITIONED_GROWTH",
    "DEFAULT_PERTURBATION_RAD",
    "trajectory_digest",
    "write_validation",
    "VALIDATION_FILE",
]

VALIDATION_FILE = "validation.json"
DEFAULT_PERTURBATION_RAD = 1e-4
"""Start error of the open-loop conditioning test [rad]: 0.1 mrad, far below what any encoder
or contact settling gives (MuJoCo's soft contact alone tilts the foot by ~5 mrad at the start)."""
ILL_CONDITIONED_RELATIVE = 0.01
"""An open-loop replay is called ill-conditioned when a start error of
:data:`DEFAULT_PERTURBATION_RAD` moves its jump height by more than this fraction ..."""
ILL_CONDITIONED_GROWTH = 100.0
"""... or grows more than this many times by take-off (0.1 mrad to over 10 mrad, twice the
foot tilt of MuJoCo's contact settling: a replay that has already failed, e.g. collapsed,
moves its jump height little under the start error, but its joint errors still grow)."""
FIGURE_FILE = "validation.png"
_SPREAD_KEYS = (
    "jump_height_m",
    "takeoff_time_s",
    "toe_slip_m",
    "max_penetration_push_off_m",
    "max_friction_ratio_push_off",
)


@dataclass
class Validation:
    """The outcome of :func:`validate`.

    Attributes:
        record: The content of ``validation.json``.
        runs: The MuJoCo replay per mode.
        recording: The replayed result.
    """

    record: dict
    runs: dict[str, MujocoRun]
    recording: Recording


def _on_recorded_times(run: MujocoRun, rec: Recording) -> dict[str, np.ndarray]:
    """The MuJoCo run sampled at the recorded times (from the replay's start on)."""
    t = rec.t_s[rec.start_index :]
    A = run.arrays
    t = t[t <= A["t"][-1] + 1e-12]
    out = {"t": t}
    for key in ("q", "v", "tau", "com_position", "com_velocity", "grf"):
        a = A[key]
        out[key] = np.stack([np.interp(t, A["t"], a[:, j]) for j in range(a.shape[1])], axis=1)
    out["link_force_N"] = np.interp(t, A["t"], A["link_force_N"])
    return out


def _series_differences(run: MujocoRun, rec: Recording) -> dict:
    """Largest differences over time: the whole replay, and the push-off (to jumpctl's take-off)."""
    s = _on_recorded_times(run, rec)
    n = len(s["t"])
    k0 = rec.start_index
    R = rec.arrays
    dz = np.abs(s["com_position"][:, 1] - R["com_position"][k0 : k0 + n, 1])
    dq = np.abs(s["q"][:, 3:] - R["q"][k0 : k0 + n, 3:]).max(axis=1)
    flight = np.flatnonzero(R["phase"][k0 : k0 + n] == Contact.FLIGHT)
    push = slice(0, int(flight[0]) + 1 if flight.size else n)
    return {
        "max_abs_com_height_difference_m": float(dz.max()),
        "max_abs_joint_angle_difference_rad": float(dq.max()),
        "max_abs_com_height_difference_push_off_m": float(dz[push].max()),
        "max_abs_joint_angle_difference_push_off_rad": float(dq[push].max()),
        "compared_until_s": float(s["t"][-1]),
    }


def trajectory_digest(result_dir: str | Path) -> str:
    """SHA-256 of a result's ``trajectory.npz`` (a validation names the run it replayed)."""
    return hashlib.sha256((Path(result_dir) / "trajectory.npz").read_bytes()).hexdigest()


def reference_height_m(rec: Recording) -> float | None:
    """The COM height the result's summary measures its jump height from [m] (None: standing)."""
    s = rec.summary
    if s.get("standing_com_height_m") is not None:
        return float(s["standing_com_height_m"])
    if s.get("start_com_height_m") is not None:  # the human: above the start posture
        return float(s["start_com_height_m"])
    return None


def sweep_settings(base: ContactSettings) -> list[ContactSettings]:
    """Contact settings of ``--sweep-contact``: softness ×½, ×2 and time step ×2, ×½."""
    tc, ratio = base.solref
    out = [base]
    for f in (0.5, 2.0):
        if tc * f >= 2 * base.timestep_s:
            out.append(replace(base, solref=(tc * f, ratio)))
    for f in (2.0, 0.5):
        h = base.timestep_s * f
        if tc >= 2 * h:
            out.append(replace(base, timestep_s=h))
    return out


def validate(
    rec: Recording,
    modes: tuple[str, ...] = ("open", "tracked"),
    settings: ContactSettings | None = None,
    gains: TrackingGains | None = None,
    sweep: bool = False,
    perturbation_rad: float | None = DEFAULT_PERTURBATION_RAD,
) -> Validation:
    """Replay ``rec`` in MuJoCo in each mode and compare with the project's run.

    Args:
        rec: The recorded result.
        modes: Replay modes (``open``, ``tracked``).
        settings: Contact and integrator settings.
        gains: PD gains of the tracked mode.
        sweep: Also replay over :func:`sweep_settings` and report the spread.
        perturbation_rad: Start error of the open-loop conditioning test
            (:func:`open_loop_conditioning`, run with the ``open`` mode) [rad]; None skips it.

    Raises:
        MissingExtraError: MuJoCo is not installed.
        ModelError: the model cannot be represented in MuJoCo.
        SimulationError: a replay diverged.
    """
    mujoco = import_mujoco()
    cs = settings or ContactSettings()
    gains = gains or TrackingGains()
    g = float(rec.summary["gravity_mps2"])
    load_mjcf(rec.urdf_path, rec.armature_kg_m2, cs, g)  # fails first if MuJoCo cannot take it
    leg = LegModel(rec.urdf_path, armature_kg_m2=rec.armature_kg_m2)
    ref = reference_height_m(rec)
    project = project_metrics(rec.arrays, leg, rec.start_index, ref)
    project["max_link_force_N"] = float(np.max(rec.arrays["link_force_N"][rec.start_index :]))
    runs: dict[str, MujocoRun] = {}
    per_mode: dict[str, dict] = {}
    for mode in modes:
        run = replay(rec, mode, cs, gains)
        runs[mode] = run
        mm = mujoco_metrics(run.arrays, leg, cs.sphere_radius_m, ref)
        per_mode[mode] = {
            "mujoco": mm,
            "difference": differences(mm, project),
            **_series_differences(run, rec),
            "link_activation_time_s": run.activation_time_s,
            "link_release_time_s": run.release_time_s,
            "max_link_force_N": float(np.max(run.arrays["link_force_N"])),
            "torque_saturated_fraction": float(np.mean(run.arrays["saturated"])),
            "max_torque_above_speed_line_Nm": {
                n: float(x)
                for n, x in zip(
                    ("ankle", "knee", "hip"),
                    run.arrays["torque_excess_Nm"].max(axis=0),
                    strict=True,
                )
            },
        }
        if mode == "open" and perturbation_rad is not None:
            per_mode[mode]["conditioning"] = open_loop_conditioning(
                rec, run, leg, cs, perturbation_rad
            )
        if sweep:
            per_mode[mode]["sweep_contact"] = _sweep(rec, mode, cs, gains, leg)
    notes = [
        "The project's values are computed from trajectory.npz with the same definitions as "
        "MuJoCo's (jumpctl.validate.metrics).",
        "MuJoCo: soft contact (spheres of radius r at toe and heel, elliptic friction cone), "
        "the motors as ideal torque sources (the recorded torques, zero-order hold), rigid "
        "links.",
    ]
    warning = conditioning_warning(per_mode.get("open", {}).get("conditioning"))
    if warning is not None:
        notes.append(warning)
    linear = open_loop_linearisation(rec, leg)
    lin_note = linearisation_note(linear)
    if lin_note is not None:
        notes.append(lin_note)
    if rec.start_index > 0:
        notes.append(
            f"Replay starts at the link activation (t = {rec.t_s[rec.start_index]:.4f} s): "
            "before it the chapter's human model holds the foot with a virtual toe torque that "
            "trajectory.npz does not record."
        )
    record = {
        "engine": {"name": "MuJoCo", "version": getattr(mujoco, "__version__", None)},
        "model": rec.summary["model"],
        "urdf": rec.urdf_path.name,
        "settings": {**asdict(cs), **{f"tracking_{k}": v for k, v in asdict(gains).items()}},
        "replay_start_s": float(rec.t_s[rec.start_index]),
        "trajectory_sha256": trajectory_digest(rec.result_dir),
        "project": project,
        "modes": per_mode,
        "project_open_loop_linearisation": linear,
        "notes": notes,
    }
    return Validation(to_jsonable(record), runs, rec)


def open_loop_conditioning(
    rec: Recording,
    base: MujocoRun,
    leg: LegModel,
    settings: ContactSettings,
    perturbation_rad: float = DEFAULT_PERTURBATION_RAD,
) -> dict:
    """How far an open-loop replay can be trusted: its jump under a tiny start error.

    The recorded torques are replayed open-loop in MuJoCo again from the recorded start with
    each joint angle offset by ±``perturbation_rad`` (six runs). A plan that balances for long
    on the toe (an inverted pendulum) amplifies any start or contact difference without
    feedback; then an open-loop difference between the engines measures that instability, not
    the contact model, and only the tracked replay checks the contact.

    Args:
        rec: The recorded run.
        base: The unperturbed open-loop MuJoCo run.
        leg: The model.
        settings: The contact settings of ``base``.
        perturbation_rad: Start error per joint [rad].

    Returns:
        ``perturbation_rad``, the ``cases`` (joint, offset, jump height, relative change),
        ``max_relative_change`` of the jump height, ``max_growth`` (largest joint-angle
        difference to the unperturbed run up to the later of its take-off and the recording's,
        over the start error), and
        ``ill_conditioned`` (``max_relative_change`` > :data:`ILL_CONDITIONED_RELATIVE` or
        ``max_growth`` > :data:`ILL_CONDITIONED_GROWTH`).
    """
    ref = reference_height_m(rec)
    h0 = mujoco_metrics(base.arrays, leg, settings.sphere_radius_m, ref)["jump_height_m"]
    t = base.arrays["t"]
    k_end = mujoco_takeoff(t, base.arrays["grf"][:, 1])
    k_end = t.size if k_end is None else k_end + 1
    # over the whole push-off the recording has, also when the unperturbed MuJoCo run left the
    # ground early (a replay that collapses off its toe "takes off" as it falls: measured to its
    # own lift-off, 83 ms early, the default optimum's growth was 11; to the recorded take-off,
    # 276)
    phase = np.asarray(rec.arrays["phase"])
    flying = np.flatnonzero(phase >= int(Contact.FLIGHT))
    if flying.size:
        t_rec = float(np.asarray(rec.arrays["t"])[flying[0]])
        k_end = max(k_end, min(int(np.searchsorted(t, t_rec)) + 1, t.size))
    cases, growth = [], 0.0
    for j, name in enumerate(("ankle", "knee", "hip")):
        for sign in (1.0, -1.0):
            off = np.zeros(3)
            off[j] = sign * perturbation_rad
            run = replay(rec, "open", settings, start_offset_rad=off)
            h = mujoco_metrics(run.arrays, leg, settings.sphere_radius_m, ref)["jump_height_m"]
            dq = np.abs(run.arrays["q"][:k_end, 3:] - base.arrays["q"][:k_end, 3:]).max()
            growth = max(growth, float(dq) / perturbation_rad)
            rel = None if (h is None or not h0) else (h - h0) / h0
            cases.append(
                {"joint": name, "offset_rad": off[j], "jump_height_m": h, "relative_change": rel}
            )
    rels = [abs(c["relative_change"]) for c in cases if c["relative_change"] is not None]
    worst = max(rels) if len(rels) == len(cases) else None
    return {
        "perturbation_rad": perturbation_rad,
        "unperturbed_jump_height_m": h0,
        "cases": cases,
        "max_relative_change": worst,
        "max_growth": growth,
        "ill_conditioned": (
            worst is None or worst > ILL_CONDITIONED_RELATIVE or growth > ILL_CONDITIONED_GROWTH
        ),
    }


def conditioning_warning(cond: dict | None) -> str | None:
    """The note on an ill-conditioned open-loop replay (None: none, or well-conditioned)."""
    if cond is None or not cond["ill_conditioned"]:
        return None
    rel = cond["max_relative_change"]
    return (
        f"The open-loop replay is ill-conditioned: a start error of "
        f"{cond['perturbation_rad']:g} rad on one joint moves MuJoCo's open-loop jump by "
        + (f"{rel * 100:.2f} %" if rel is not None else "more than the jump")
        + f" and grows {cond['max_growth']:.0f}x by take-off. An open-loop difference between "
        "the engines then measures the plan's instability without feedback, not the contact "
        "model; the tracked replay is the contact check."
    )


def linearisation_note(linear: dict) -> str | None:
    """The note on the project's own open-loop linearisation (None: no stance recorded)."""
    if linear["stance_growth_per_joint"] is None or not linear["phases"]:
        return None
    worst = max(linear["phases"], key=lambda p: p["max_rate_per_s_median"])
    head = (
        f"The project's own model, linearised about the recorded stance with the torques held "
        f"(jumpctl.validate.linear), grows a start error of one joint "
        f"{linear['stance_growth_per_joint']:.1f}x by take-off over "
        f"{linear['stance_duration_s']:.3f} s"
    )
    if worst["e_folding_time_s"] is None:  # no phase with a positive median rate
        return head + "; no phase is unstable (median rate <= 0)."
    return head + (
        f"; the fastest phase ({worst['contact']}) is unstable at "
        f"{worst['max_rate_per_s_median']:.1f} 1/s (median; e-folding "
        f"{worst['e_folding_time_s'] * 1e3:.0f} ms): a feedback that holds this plan needs a "
        "bandwidth above it."
    )


def _sweep(rec, mode, cs, gains, leg) -> dict:
    cases = []
    for s in sweep_settings(cs):
        run = replay(rec, mode, s, gains)
        mm = mujoco_metrics(run.arrays, leg, s.sphere_radius_m, reference_height_m(rec))
        cases.append(
            {"timestep_s": s.timestep_s, "solref": list(s.solref)}
            | {k: mm[k] for k in _SPREAD_KEYS}
        )
    spread = {}
    for k in _SPREAD_KEYS:
        vals = [c[k] for c in cases if c[k] is not None]
        spread[k] = float(max(vals) - min(vals)) if vals else None
    return {"cases": cases, "spread": spread}


def _figure(v: Validation):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rec, R = v.recording, v.recording.arrays
    k0 = rec.start_index
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    t = R["t"][k0:]
    axes[0].plot(t, R["com_position"][k0:, 1], "k-", lw=2, label="jumpctl")
    for j, name in enumerate(("ankle", "knee", "hip")):
        axes[1].plot(t, np.degrees(R["q"][k0:, 3 + j]), "-", lw=2, color=f"C{j}", label=name)
    axes[2].plot(t, R["grf"][k0:, 1], "k-", lw=2, label="Fz jumpctl")
    axes[2].plot(t, R["grf"][k0:, 0], "-", color="0.5", lw=2, label="Fx jumpctl")
    for mode, style in zip(v.runs, ("--", ":"), strict=False):
        A = v.runs[mode].arrays
        axes[0].plot(A["t"], A["com_position"][:, 1], style, color="C3", label=f"MuJoCo {mode}")
        for j in range(3):
            axes[1].plot(A["t"], np.degrees(A["q"][:, 3 + j]), style, color=f"C{j}")
        axes[2].plot(A["t"], A["grf"][:, 1], style, color="C3", label=f"Fz MuJoCo {mode}")
        axes[2].plot(A["t"], A["grf"][:, 0], style, color="C2", label=f"Fx MuJoCo {mode}")
    axes[0].set_ylabel("COM height [m]")
    axes[1].set_ylabel("joint angle [deg]\n(solid jumpctl, broken MuJoCo)")
    axes[2].set_ylabel("ground force [N]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle("jumpctl (idealised contact) vs MuJoCo (soft contact) replay")
    fig.tight_layout()
    return fig, plt


def write_validation(v: Validation, out_dir: str | Path | None = None) -> list[Path]:
    """Write ``validation.json``, ``validation.png`` and ``mujoco_<mode>.npz`` atomically.

    Args:
        v: The validation.
        out_dir: Target directory (default: the result directory).

    Returns:
        The paths written.
    """
    out = Path(out_dir) if out_dir is not None else v.recording.result_dir
    fig, plt = _figure(v)  # built before anything is written
    paths = []
    try:
        for mode, run in v.runs.items():
            arrays = _on_recorded_times(run, v.recording)
            paths.append(write_npz_atomic(out / f"mujoco_{mode}.npz", arrays))
        paths.append(
            atomic_write(out / FIGURE_FILE, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
        )
    finally:
        plt.close(fig)
    text = json.dumps(v.record, indent=2) + "\n"
    paths.append(atomic_write_text(out / VALIDATION_FILE, text))
    return paths
