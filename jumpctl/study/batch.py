"""A cohort of lab trials: every file of a folder analysed, one table out (``analyze-batch``).

:func:`find_trials` lists the trial files of a folder (C3D, OpenSim storage, force-platform
exports, the project's ``plate.csv`` sessions); :func:`run_batch` analyses each in a worker
process (:func:`jumpctl.parallel.process_pool`, or any ``concurrent.futures`` executor, as the
sweeps do) and :func:`cohort_rows` turns the per-jump summaries into the table's rows
(:data:`COLUMNS`). A trial that cannot be analysed is a row with its reason; the others go on.

Each trial's stature and sex come from ``subjects.csv`` in the folder when it has one
(columns ``file``, ``height_m``, optional ``sex``), else from the command's flags.
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import io
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from jumpctl.exceptions import DataError, JumpctlError
from jumpctl.io.atomic import atomic_write_text
from jumpctl.parallel import process_pool
from jumpctl.study.handover import HANDOVER_VARIANTS

__all__ = [
    "TrialJob",
    "find_trials",
    "run_trial",
    "run_batch",
    "cohort_rows",
    "write_table",
    "COLUMNS",
    "TRIAL_SUFFIXES",
]

TRIAL_SUFFIXES = (".c3d", ".mot", ".sto", ".txt", ".tsv")

#: The cohort table's columns (units in the names).
COLUMNS = (
    "trial",
    "jump",
    "status",
    "reason",
    "jump_type",
    "body_mass_kg",
    "jump_height_flight_time_m",
    "jump_height_impulse_m",
    "height_difference_m",
    "heights_agree",
    "peak_force_N",
    "braking_rfd_N_per_s",
    "movement_onset_s",
    "takeoff_time_s",
    "activation_time_s",
    "unweighting_s",
    "braking_s",
    "propulsion_s",
    "flight_time_s",
    "simulated_jump_height_m",
    "measured_over_simulated_pct",
    "activation_knee_angle_deg",
    "optimal_knee_angle_deg",
    "activation_before_optimum_deg",
    "optimal_jump_height_m",
    "soleus_contribution_m",
    "soleus_corrected_optimal_jump_height_m",
    "soleus_corrected_minus_measured_m",
    "best_handover_variant",
    *(f"simulated_{v.name}_m" for v in HANDOVER_VARIANTS),
    "comparisons_not_available",
    "missing_inputs",
)

#: Columns that are a measurement of the chapter's comparison: "n/a" in cohort.md when missing
#: (the reason is in ``comparisons_not_available``).
_COMPARISON_COLUMNS = frozenset(COLUMNS[COLUMNS.index("simulated_jump_height_m") :]) - {
    "comparisons_not_available",
    "missing_inputs",
}


@dataclass(frozen=True)
class TrialJob:
    """One trial to analyse (picklable: runs in a worker process).

    Attributes:
        path: The trial's file.
        out_dir: Its result directory.
        height_m: Stature [m].
        sex: de Leva's table.
        labels: :class:`~jumpctl.study.trial.C3dLabels` for C3D files.
        rate_Hz: Sampling rate of text exports without a time column [Hz].
        options: :class:`~jumpctl.study.stages.AnalysisOptions`.
    """

    path: Path
    out_dir: Path
    height_m: float
    sex: str = "male"
    labels: object = None
    rate_Hz: float | None = None
    options: object = None
    extra: dict = field(default_factory=dict)


def find_trials(folder: str | Path) -> list[Path]:
    """The trial files of ``folder`` (sorted): C3D, ``.mot``/``.sto``, text exports, ``plate.csv``.

    Raises:
        DataError: not a folder, or a folder without trial files.
    """
    d = Path(folder)
    if not d.is_dir():
        raise DataError(d, "folder", "not found")
    files = sorted(
        p
        for p in d.rglob("*")
        if p.is_file()
        and (p.suffix.lower() in TRIAL_SUFFIXES or p.name == "plate.csv")
        and not p.name.startswith(".")
        and p.name.lower() != "readme.txt"
    )
    if not files:
        raise DataError(d, "folder", f"holds no trial file ({', '.join(TRIAL_SUFFIXES)})")
    return files


def subjects_table(folder: Path) -> dict[str, dict]:
    """``subjects.csv`` of the folder: file name → {height_m, sex} (empty without the file).

    Raises:
        DataError: a row without a file name or with an unreadable stature.
    """
    f = folder / "subjects.csv"
    if not f.is_file():
        return {}
    out = {}
    with open(f, newline="") as fh:
        for k, row in enumerate(csv.DictReader(fh), start=2):
            name = (row.get("file") or "").strip()
            try:
                h = float(row.get("height_m", ""))
            except ValueError:
                raise DataError(f, f"line {k} column 'height_m'", "is not a number") from None
            if not name:
                raise DataError(f, f"line {k} column 'file'", "is empty")
            out[name] = {"height_m": h, "sex": (row.get("sex") or "").strip() or None}
    return out


def read_trial(job: TrialJob):
    """The read stage for the job's file kind."""
    from jumpctl.study.trial import C3dLabels, read_c3d_trial, read_csv_trial, read_text_trial

    p = job.path
    if p.suffix.lower() == ".c3d":
        # the labels are batch-wide: a file lacking one is analysed with what it has
        return read_c3d_trial(p, job.labels or C3dLabels(), missing_ok=True)
    if p.name == "plate.csv":
        ankle, emg = p.with_name("ankle.csv"), p.with_name("emg.csv")
        return read_csv_trial(p, ankle if ankle.is_file() else None, emg if emg.is_file() else None)
    return read_text_trial(p, job.rate_Hz)


def jump_windows(jumps) -> list[tuple[float, float]]:
    """[t0, t1] of each jump's own part of the record (between the neighbours' landings)."""
    out = []
    for i, pa in enumerate(jumps):
        t0 = jumps[i - 1].landing_time_s + 0.3 if i > 0 else -math.inf
        t1 = jumps[i + 1].phases_s["quiet"] if i + 1 < len(jumps) else math.inf
        out.append((t0, max(t1, pa.landing_time_s + 0.3)))
    return out


def run_trial(job: TrialJob) -> list[dict]:
    """Analyse every jump of one trial; a failure is one row with its reason (never raises).

    Returns:
        One summary dict per jump (``trial``, ``jump``, ``status`` added), or one failed row.
    """
    from jumpctl.study.lab import analyze_trial
    from jumpctl.study.stages import events_stage

    try:
        trial = read_trial(job)
        jumps = events_stage(trial)
        rows = []
        for i, (pa, (t0, t1)) in enumerate(zip(jumps, jump_windows(jumps), strict=True)):
            out = job.out_dir if len(jumps) == 1 else job.out_dir / f"jump_{i + 1}"
            part = trial if len(jumps) == 1 else trial.window(t0, t1)
            s = analyze_trial(
                part, out, job.height_m, job.sex, job.options, progress=False, workers=1, jump=pa
            )
            rows.append({"trial": job.path.name, "jump": i + 1, "status": "ok", **s})
        return rows
    except JumpctlError as exc:
        return [{"trial": job.path.name, "jump": None, "status": "failed", "reason": str(exc)}]


def run_batch(
    jobs: Sequence[TrialJob],
    executor: cf.Executor | None = None,
    workers: int | None = None,
    progress: bool = True,
    runner: Callable[[TrialJob], list[dict]] = run_trial,
) -> list[dict]:
    """Run the jobs (in parallel unless ``workers == 1``); rows in the order of ``jobs``."""
    results: dict[int, list[dict]] = {}
    bar = _bar(len(jobs), progress)
    own = None
    try:
        n = workers or os.cpu_count() or 1
        if executor is None and n > 1 and len(jobs) > 1:
            own = executor = process_pool(min(n, len(jobs)))
        if executor is None:
            for i, j in enumerate(jobs):
                results[i] = runner(j)
                bar.update(1)
        else:
            futures = {executor.submit(runner, j): i for i, j in enumerate(jobs)}
            for f in cf.as_completed(futures):
                results[futures[f]] = f.result()
                bar.update(1)
    finally:
        bar.close()
        if own is not None:
            own.shutdown(cancel_futures=True)
    return [r for i in range(len(jobs)) for r in results[i]]


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _bar(total: int, enabled: bool):
    if not enabled:
        return _NoBar()
    try:
        from tqdm import tqdm
    except ImportError:  # tqdm is optional: no bar without it
        return _NoBar()
    return tqdm(total=total, unit="trial", desc="trials")


def _pct(a, b):
    return None if a is None or b in (None, 0) else 100.0 * (a / b - 1.0)


def cohort_rows(results: Sequence[dict]) -> list[dict]:
    """The table's rows (:data:`COLUMNS`) from :func:`run_trial`'s summaries."""
    rows = []
    for s in results:
        if s["status"] != "ok":
            rows.append({c: s.get(c) for c in COLUMNS})
            continue
        q = s.get("plate_quality", {})
        sim = s.get("simulated_jump_height_m")
        hv = s.get("handover_variants") or {}
        corr = s.get("soleus_correction") or {}
        chap = s.get("chapter_comparisons") or {}
        why = {k: v["not_available"] for k, v in chap.items() if v["not_available"]}
        rows.append(
            {
                "trial": s["trial"],
                "jump": s["jump"],
                "status": "ok",
                "reason": "; ".join(f"{k}: {v}" for k, v in s["not_available"].items()) or None,
                "jump_type": q.get("jump_type"),
                "body_mass_kg": s["body_mass_kg"],
                "jump_height_flight_time_m": s["jump_height_flight_time_m"],
                "jump_height_impulse_m": s["jump_height_impulse_m"],
                "height_difference_m": q.get("height_difference_m"),
                "heights_agree": q.get("heights_agree"),
                "peak_force_N": q.get("peak_force_N"),
                "braking_rfd_N_per_s": q.get("braking_rfd_N_per_s"),
                "movement_onset_s": s["movement_onset_s"],
                "takeoff_time_s": s["measured_takeoff_time_s"],
                "activation_time_s": s.get("activation_time_s"),
                "unweighting_s": q.get("unweighting_s"),
                "braking_s": q.get("braking_s"),
                "propulsion_s": q.get("propulsion_s"),
                "flight_time_s": s["flight_time_s"],
                "simulated_jump_height_m": sim,
                # the chapter's jump height: the rise of the COG above quiet standing
                "measured_over_simulated_pct": _pct(s["measured_jump_height_m"], sim),
                "activation_knee_angle_deg": s.get("knee_angle_at_activation_deg"),
                "optimal_knee_angle_deg": s.get("own_stiffness_optimal_knee_angle_deg"),
                "activation_before_optimum_deg": s.get("activation_knee_angle_before_optimum_deg"),
                "optimal_jump_height_m": s.get("optimal_jump_height_m"),
                "soleus_contribution_m": corr.get("soleus_contribution_m"),
                "soleus_corrected_optimal_jump_height_m": corr.get(
                    "soleus_corrected_optimal_jump_height_m"
                ),
                "soleus_corrected_minus_measured_m": (
                    chap.get("soleus_corrected_minus_measured_m", {}).get("value")
                ),
                "best_handover_variant": hv.get("best_variant"),
                **{
                    f"simulated_{v.name}_m": (hv.get("variants") or {})
                    .get(v.name, {})
                    .get("simulated_jump_height_m")
                    for v in HANDOVER_VARIANTS
                },
                "comparisons_not_available": "; ".join(f"{k}: {v}" for k, v in why.items()) or None,
                "missing_inputs": "; ".join(s.get("missing_inputs", ())) or None,
            }
        )
    return rows


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.4g}"
    return str(v)


def _md_cell(r: dict, c: str) -> str:
    v = r.get(c)
    if v is None and r["status"] == "ok" and c in _COMPARISON_COLUMNS:
        return "n/a"
    return _cell(v)


def write_table(out_dir: Path, rows: Sequence[dict]) -> dict:
    """Write ``cohort.csv`` and ``cohort.md``; returns the cohort means (ok rows)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in COLUMNS])
    atomic_write_text(out_dir / "cohort.csv", buf.getvalue())
    shown = [c for c in COLUMNS if c not in ("reason", "comparisons_not_available")]
    md = ["| " + " | ".join(shown) + " |", "|" + "---|" * len(shown)]
    md += ["| " + " | ".join(_md_cell(r, c) for c in shown) + " |" for r in rows]
    why = [r for r in rows if r["status"] == "ok" and r.get("comparisons_not_available")]
    if why:
        md += ["", "n/a: the chapter's comparisons that could not be made, and why:", ""]
        md += [f"- {r['trial']} jump {r['jump']}: {r['comparisons_not_available']}" for r in why]
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        md += ["", "Trials that could not be analysed:", ""]
        md += [f"- {r['trial']}: {r['reason']}" for r in failed]
    stats = _stats(rows)
    if stats:
        md += ["", "Cohort (mean ± SD over the analysed jumps):", ""]
        md += [f"- {k}: {v['mean']:.4g} ± {v['sd']:.2g} (n = {v['n']})" for k, v in stats.items()]
    atomic_write_text(out_dir / "cohort.md", "\n".join(md) + "\n")
    return stats


def _stats(rows: Sequence[dict]) -> dict:
    out = {}
    for c in (
        "body_mass_kg",
        "jump_height_flight_time_m",
        "jump_height_impulse_m",
        "height_difference_m",
        "measured_over_simulated_pct",
        "activation_before_optimum_deg",
        "soleus_corrected_minus_measured_m",
    ):
        x = np.array([r[c] for r in rows if r["status"] == "ok" and r.get(c) is not None], float)
        if x.size:
            out[c] = {
                "mean": float(x.mean()),
                "sd": float(x.std(ddof=1)) if x.size > 1 else 0.0,
                "n": int(x.size),
            }
    return out


def jobs_for(files: Sequence[Path], folder: Path, out_dir: Path, base: TrialJob) -> list[TrialJob]:
    """One job per file, stature and sex from ``subjects.csv`` where it names the file."""
    table = subjects_table(folder)
    jobs = []
    for f in files:
        rel = f.relative_to(folder)
        row = table.get(f.name) or table.get(str(rel)) or {}
        stem = "_".join(rel.with_suffix("").parts)
        jobs.append(
            replace(
                base,
                path=f,
                out_dir=out_dir / "trials" / stem,
                height_m=row.get("height_m") or base.height_m,
                sex=row.get("sex") or base.sex,
            )
        )
    return jobs
