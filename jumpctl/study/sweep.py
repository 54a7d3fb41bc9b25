"""Activation-timing × tendon-stiffness studies of the human jump (§2.2.7, Fig. 4).

For each subject and each Achilles-tendon stiffness k_AT of a log grid, the jump is simulated at
every activation instant of a grid; the optimal instant for that stiffness is the grid maximum
refined by a parabola through it and its neighbours, and the optimal stiffness is found the
same way (in log k) over the stiffnesses' best heights. With a cohort of virtual subjects the
Fig. 4 analysis follows: the height at each subject's own stiffness and at its optimum, and the
ratio of optimal to own stiffness.

Execution: each case is one :func:`~jumpctl.sim.human.simulate_human` run started from a
shared no-activation prefix (identical for every case of a subject). Cases are submitted to a
``concurrent.futures``-style executor — a ``ProcessPoolExecutor`` over all cores by default,
any object with ``submit`` returning ``concurrent.futures.Future`` otherwise (a Dask
``Client.get_executor()``, a Ray or MPI pool executor) — and every finished case is appended to
``cases.csv`` at once (one flushed and fsynced line each). A sweep that stops half-way resumes
from that file without recomputing finished cases; a line cut off by a crash is dropped and
recomputed.
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import io
import json
import math
import os
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from jumpctl.exceptions import JumpctlError, ParameterError, ResultFileError
from jumpctl.io.atomic import atomic_write_text
from jumpctl.io.resultdir import claim
from jumpctl.model.human import HumanLink, HumanSubject
from jumpctl.model.link import Activation
from jumpctl.parallel import process_pool
from jumpctl.sim.human import (
    LINK_ENGAGEMENTS,
    CmjProfile,
    HumanJumpConfig,
    SampledTrajectory,
    check_link_law,
    human_leg,
    human_prefix,
    simulate_human,
)
from jumpctl.study.cohort import (
    cohort,
    optimise_grid,
    own_stiffness_N_per_m,
)

__all__ = [
    "SweepSpec",
    "Case",
    "cases_for",
    "run_cases",
    "run_case",
    "refine_activation",
    "optimise_grid",
    "cohort",
    "own_stiffness_N_per_m",
    "CASE_COLUMNS",
    "study",
    "load_cases",
]

CASE_COLUMNS = (
    "case_id",
    "subject",
    "height_m",
    "mass_kg",
    "sex",
    "k_at_N_per_m",
    "k_ga_N_per_m",
    "stiffness_N_per_m",
    "activation_time_s",
    "activation_knee_angle_deg",
    "jump_height_m",
    "takeoff_time_s",
    "heel_strikes",
    "status",
)


@dataclass(frozen=True)
class Case:
    """One simulated jump of a sweep (picklable; runs in any worker process)."""

    case_id: str
    subject_index: int
    subject: HumanSubject
    k_at_N_per_m: float
    k_ga_N_per_m: float
    damping_N_s_per_m: float
    activation_time_s: float
    profile: CmjProfile
    reference: SampledTrajectory | None = None
    link_engagement: str = "handover"
    link_law: str = "cable"


@dataclass(frozen=True)
class SweepSpec:
    """The grid of one sweep.

    Attributes:
        stiffness_N_per_m: k_AT values (both legs) [N/m], ascending.
        activation_times_s: Activation instants [s], ascending.
        k_ga_N_per_m: Gastrocnemius stiffness (both legs) [N/m].
        damping_N_s_per_m: Gastrocnemius damping (both legs) [N·s/m].
        profile: Desired COG motion of the virtual subjects (depth scaled with stature).
        link_engagement: How the link engages at activation
            (:data:`jumpctl.sim.human.LINK_ENGAGEMENTS`; ``"slack"`` is the chapter's eq. 1).
        link_law: The link's force law (:data:`jumpctl.model.link.LINK_LAWS`).
        refine_xatol_s: After the grid, the best activation instant at the best grid stiffness
            (and at the subject's own stiffness) is searched between the grid neighbours of the
            best grid instant by a bounded scalar search (:func:`refine_activation`) to this
            tolerance [s]; None: grid only. The ridge of good instants can be narrower than the
            grid spacing, so the grid's best instant alone is a grid artefact.
    """

    stiffness_N_per_m: tuple[float, ...] = tuple(np.geomspace(1e5, 1e7, 9).tolist())
    activation_times_s: tuple[float, ...] = tuple(np.linspace(0.55, 0.84, 13).tolist())
    k_ga_N_per_m: float = HumanLink().k_ga_N_per_m
    damping_N_s_per_m: float = HumanLink().damping_N_s_per_m
    profile: CmjProfile = field(default_factory=CmjProfile)
    link_engagement: str = "handover"
    link_law: str = "cable"
    refine_xatol_s: float | None = 1e-3

    def __post_init__(self) -> None:
        x = self.refine_xatol_s
        if x is not None and not (isinstance(x, (int, float)) and math.isfinite(x) and x > 0):
            raise ParameterError("refine_xatol_s", x, "must be None or a time > 0 s")
        if self.link_engagement not in LINK_ENGAGEMENTS:
            raise ParameterError(
                "link_engagement", self.link_engagement, f"must be one of {LINK_ENGAGEMENTS}"
            )
        check_link_law(self.link_law)
        for name, grid in (
            ("stiffness_N_per_m", self.stiffness_N_per_m),
            ("activation_times_s", self.activation_times_s),
        ):
            g = np.asarray(grid, float)
            if g.size < 3:
                raise ParameterError(name, list(grid), "needs at least 3 values")
            if not np.all(np.isfinite(g)) or np.any(np.diff(g) <= 0):
                raise ParameterError(name, list(grid), "must be finite and strictly ascending")
        if min(self.stiffness_N_per_m) <= 0:
            raise ParameterError("stiffness_N_per_m", min(self.stiffness_N_per_m), "must be > 0")
        if min(self.activation_times_s) < 0:
            raise ParameterError("activation_times_s", min(self.activation_times_s), "must be >= 0")
        HumanLink(self.k_ga_N_per_m, 1.0, self.damping_N_s_per_m)  # validates

    def to_json(self) -> dict:
        """A JSON-able record (stored beside the results, checked on resume)."""
        d = asdict(self)
        d["profile"] = asdict(self.profile)
        if d["link_law"] == "cable":  # so that sweeps written before the option resume
            del d["link_law"]
        return d


def _profile_for(subject: HumanSubject, base: CmjProfile) -> CmjProfile:
    """The countermovement of a virtual subject: depth scaled with stature."""
    s = subject.height_m / HumanSubject().height_m
    return replace(base, depth_m=base.depth_m * s, final_offset_m=base.final_offset_m * s)


def cases_for(
    subjects: Sequence[HumanSubject],
    spec: SweepSpec,
    own_k_at_N_per_m: Sequence[float | None] | None = None,
    references: Sequence[SampledTrajectory | None] | None = None,
) -> list[Case]:
    """Every (subject, stiffness, activation) case of the grid.

    A subject's own stiffness, if given, adds a row of cases (``-kown-`` in the case id); a
    subject's reference (a measured y_TA^d) replaces the virtual countermovement.
    """
    out = []
    own = list(own_k_at_N_per_m) if own_k_at_N_per_m is not None else [None] * len(subjects)
    refs = list(references) if references is not None else [None] * len(subjects)
    for i, subj in enumerate(subjects):
        prof = _profile_for(subj, spec.profile)
        ks = [(f"{ik:02d}", k) for ik, k in enumerate(spec.stiffness_N_per_m)]
        if own[i] is not None:
            ks.append(("own", own[i]))
        for ik, k in ks:
            for it, ta in enumerate(spec.activation_times_s):
                out.append(
                    Case(
                        f"s{i:03d}-k{ik}-t{it:02d}",
                        i,
                        subj,
                        float(k),
                        spec.k_ga_N_per_m,
                        spec.damping_N_s_per_m,
                        float(ta),
                        prof,
                        refs[i],
                        spec.link_engagement,
                        spec.link_law,
                    )
                )
    return out


_PREFIX_CACHE: dict = {}  # keyed by thread as well (a thread-pool executor shares it)


def run_case(case: Case) -> dict:
    """Simulate one case; returns its CSV row (a failed run has status ``failed: ...``)."""
    key = (case.subject, case.profile, case.reference, threading.get_ident())
    base = HumanJumpConfig(
        subject=case.subject,
        profile=case.profile,
        y_ta_ref=case.reference,
        simulate_flight=False,
        link_engagement=case.link_engagement,
        link_law=case.link_law,
    )
    leg = human_leg(case.subject)
    link = HumanLink(case.k_ga_N_per_m, case.k_at_N_per_m, case.damping_N_s_per_m)
    cfg = replace(
        base, link=link, activation=Activation(time_s=case.activation_time_s, knee_angle_rad=None)
    )
    row = {
        "case_id": case.case_id,
        "subject": case.subject_index,
        "height_m": case.subject.height_m,
        "mass_kg": case.subject.mass_kg,
        "sex": case.subject.sex,
        "k_at_N_per_m": case.k_at_N_per_m,
        "k_ga_N_per_m": case.k_ga_N_per_m,
        "stiffness_N_per_m": link.series_stiffness_N_per_m,
        "activation_time_s": case.activation_time_s,
        "activation_knee_angle_deg": float("nan"),
        "jump_height_m": float("nan"),
        "takeoff_time_s": float("nan"),
        "heel_strikes": 0,
        "status": "ok",
    }
    try:
        if key not in _PREFIX_CACHE:
            for old in [k for k in _PREFIX_CACHE if k[-1] == key[-1]]:
                del _PREFIX_CACHE[old]  # one subject at a time per worker is enough
            _PREFIX_CACHE[key] = human_prefix(base, leg)
        s = simulate_human(cfg, leg, prefix=_PREFIX_CACHE[key]).summary
    except JumpctlError as exc:
        row["status"] = f"failed: {exc}".replace("\n", " ")[:200]
        return row
    row.update(
        activation_knee_angle_deg=s["activation_knee_angle_deg"],
        jump_height_m=s["jump_height_m"] if s["jump_height_m"] is not None else float("nan"),
        takeoff_time_s=s["takeoff_time_s"] if s["takeoff_time_s"] is not None else float("nan"),
        heel_strikes=s["heel_strikes"],
    )
    return row


def refine_activation(case: Case, t_lo_s: float, t_hi_s: float, xatol_s: float = 1e-3) -> dict:
    """The activation instant of the highest jump in [t_lo_s, t_hi_s] for one case's subject.

    Brent's bounded scalar search (golden section with parabolic steps,
    :func:`scipy.optimize.minimize_scalar`, ``method="bounded"``) on the jump height as a
    function of the activation instant, every evaluation a :func:`run_case` of ``case`` at that
    instant. A local search: the bracket is meant to be the grid neighbours of the best grid
    instant. Returns the best instant seen (``activation_time_s`` [s]), its
    ``jump_height_m`` [m] and ``activation_knee_angle_deg``, and ``evaluations``.

    Raises:
        ParameterError: an empty bracket.
    """
    from scipy.optimize import minimize_scalar

    if not t_lo_s < t_hi_s:
        raise ParameterError("bracket", (t_lo_s, t_hi_s), "must satisfy lo < hi")
    seen: dict[float, dict] = {}

    def cost(t: float) -> float:
        row = run_case(replace(case, activation_time_s=float(t)))
        seen[float(t)] = row
        h = row["jump_height_m"]
        return -h if math.isfinite(h) else 0.0  # a run that fails or does not take off: 0

    minimize_scalar(cost, bounds=(t_lo_s, t_hi_s), method="bounded", options={"xatol": xatol_s})
    ok = {t: r for t, r in seen.items() if math.isfinite(r["jump_height_m"])}
    if not ok:
        return {
            "activation_time_s": float("nan"),
            "jump_height_m": float("nan"),
            "activation_knee_angle_deg": float("nan"),
            "evaluations": len(seen),
        }
    t_best = max(ok, key=lambda t: ok[t]["jump_height_m"])
    return {
        "activation_time_s": t_best,
        "jump_height_m": float(ok[t_best]["jump_height_m"]),
        "activation_knee_angle_deg": float(ok[t_best]["activation_knee_angle_deg"]),
        "evaluations": len(seen),
    }


def _refine_row(cases: list[Case], subject: int, per: dict, xatol_s: float | None) -> dict:
    """Refine the best instant of one stiffness row (``per`` from :func:`optimise_grid`)."""
    if xatol_s is None or not math.isfinite(per["best_jump_height_m"]):
        return {}
    t = per["activation_times_s"]
    h = np.where(np.isfinite(per["heights_m"]), per["heights_m"], -np.inf)
    i = int(np.argmax(h))
    case = next(
        c for c in cases if c.subject_index == subject and c.k_at_N_per_m == per["k_at_N_per_m"]
    )
    r = refine_activation(case, t[max(i - 1, 0)], t[min(i + 1, len(t) - 1)], xatol_s)
    if not r["jump_height_m"] >= h[i]:  # the search stays local: never below the grid's best
        r = {
            "activation_time_s": float(t[i]),
            "jump_height_m": float(h[i]),
            "activation_knee_angle_deg": float(per["knee_angles_deg"][i]),
            "evaluations": r["evaluations"],
        }
    return r


# ------------------------------------------------------------------ results file
def _format_row(row: dict) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([row[c] for c in CASE_COLUMNS])
    return buf.getvalue()


def _parse_row(r: dict) -> dict:
    out = dict(r)
    for c in CASE_COLUMNS:
        if c in ("case_id", "sex", "status"):
            continue
        out[c] = int(r[c]) if c in ("subject", "heel_strikes") else float(r[c])
    return out


def load_cases(path: str | Path) -> list[dict]:
    """Read ``cases.csv``; a last line cut off mid-write is ignored.

    Raises:
        ResultFileError: wrong header or an unreadable line.
    """
    path = Path(path)
    text = path.read_text()
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]  # drop the partial line
    reader = csv.DictReader(io.StringIO(text))
    if reader.fieldnames is None or tuple(reader.fieldnames) != CASE_COLUMNS:
        raise ResultFileError(f"header is {reader.fieldnames}, expected {CASE_COLUMNS}", str(path))
    rows = []
    for i, r in enumerate(reader, start=2):
        try:
            rows.append(_parse_row(r))
        except (TypeError, ValueError) as exc:
            raise ResultFileError(f"line {i} is not a valid case ({exc})", str(path)) from exc
    return rows


class _Progress:
    def __init__(self, total: int, done: int, enabled: bool, stream=None) -> None:
        self.total, self.done, self.enabled = total, done, enabled
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self.started = done

    def update(self) -> None:
        self.done += 1
        if not self.enabled:
            return
        n = 30
        filled = int(n * self.done / max(self.total, 1))
        el = time.perf_counter() - self.t0
        rate = (self.done - self.started) / el if el > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        self.stream.write(
            f"\r[{'#' * filled}{'.' * (n - filled)}] {self.done}/{self.total} cases "
            f"{rate:5.1f}/s  eta {eta:5.0f} s"
        )
        if self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()


def run_cases(
    cases: Sequence[Case],
    out_dir: str | Path,
    executor: cf.Executor | None = None,
    workers: int | None = None,
    progress: bool = True,
    runner: Callable[[Case], dict] = run_case,
) -> list[dict]:
    """Run the cases not yet in ``out_dir/cases.csv`` and append each result as it finishes.

    Args:
        cases: The grid.
        out_dir: Result directory (created).
        executor: Any ``concurrent.futures``-style executor; None: a process pool of
            ``workers`` processes (default: all cores), or in-process if ``workers == 1``.
        workers: Worker processes of the default pool.
        progress: Draw a progress bar on stderr.
        runner: The function that runs one case (a module-level function, for pickling).

    Returns:
        The rows of all cases, in the order of ``cases``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "cases.csv"
    wanted = {c.case_id for c in cases}
    done: dict[str, dict] = {}
    if path.is_file() and path.stat().st_size > 0:
        for r in load_cases(path):
            if r["case_id"] in wanted:
                done[r["case_id"]] = r
        # rewrite without a partial last line, atomically
        atomic_write_text(path, "".join([_header()] + [_format_row(r) for r in done.values()]))
    else:
        atomic_write_text(path, _header())
    todo = [c for c in cases if c.case_id not in done]
    bar = _Progress(len(cases), len(done), progress)
    if todo:
        own = None
        if executor is None:
            n = workers or os.cpu_count() or 1
            if n > 1:
                own = executor = process_pool(n)
        with open(path, "a") as fh:

            def record(row: dict) -> None:
                fh.write(_format_row(row))
                fh.flush()
                os.fsync(fh.fileno())
                done[row["case_id"]] = row
                bar.update()

            try:
                if executor is None:
                    for c in todo:
                        record(runner(c))
                else:
                    futures = [executor.submit(runner, c) for c in todo]
                    for f in cf.as_completed(futures):
                        record(f.result())
            finally:
                if own is not None:
                    own.shutdown(cancel_futures=True)
    elif progress:
        sys.stderr.write(f"all {len(cases)} cases already in {path}\n")
    return [done[c.case_id] for c in cases]


def _header() -> str:
    return ",".join(CASE_COLUMNS) + "\n"


def write_json_atomic(path: Path, obj: dict) -> None:
    """Write JSON through a temporary file."""
    from jumpctl.io.results import to_jsonable

    atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2) + "\n")


def _write_csv(path: Path, rows: list[dict], columns: Sequence[str]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([r.get(c) for c in columns])
    atomic_write_text(path, buf.getvalue())


OPTIMUM_COLUMNS = (
    "subject",
    "k_at_N_per_m",
    "stiffness_N_per_m",
    "best_activation_time_s",
    "best_knee_angle_deg",
    "best_jump_height_m",
    "activation_optimum_interior",
)
COHORT_COLUMNS = (
    "subject",
    "height_m",
    "mass_kg",
    "own_k_at_N_per_m",
    "own_jump_height_m",
    "own_best_knee_angle_deg",
    "optimal_k_at_N_per_m",
    "optimal_jump_height_m",
    "optimal_activation_time_s",
    "optimal_knee_angle_deg",
    "stiffness_ratio_optimal_to_own",
    "height_gain_at_optimum_m",
    "refined_k_at_N_per_m",
    "refined_activation_time_s",
    "refined_knee_angle_deg",
    "refined_jump_height_m",
    "own_refined_activation_time_s",
    "own_refined_knee_angle_deg",
    "own_refined_jump_height_m",
)


def study(
    subjects: Sequence[HumanSubject],
    spec: SweepSpec,
    out_dir: str | Path,
    own_k_at_N_per_m: Sequence[float | None] | None = None,
    executor: cf.Executor | None = None,
    workers: int | None = None,
    progress: bool = True,
    references: Sequence[SampledTrajectory | None] | None = None,
    force: bool = False,
) -> dict:
    """Run (or resume) a sweep; write its CSV files and ``summary.json`` into ``out_dir``.

    Files: ``cases.csv`` (every case), ``optimum.csv`` (best activation per stiffness),
    ``cohort.csv`` (Fig. 4: own and optimal stiffness and heights per subject). The directory
    is held for the run (:func:`jumpctl.io.resultdir.claim`): a second writer is refused.

    Args:
        subjects: The subjects.
        spec: The grid of activation instants and stiffnesses.
        out_dir: Result directory (resumable).
        own_k_at_N_per_m: Each subject's own tendon stiffness (adds a row of cases) [N/m].
        executor: Any ``concurrent.futures``-style executor (None: a process pool).
        workers: Worker processes of the default pool.
        progress: Draw a progress bar on stderr.
        references: Per subject, a measured COG reference instead of the virtual profile.
        force: Replace a directory that holds another kind of result (or another grid).

    Raises:
        ParameterError: ``out_dir`` holds a sweep of another grid.
        OutputError: ``out_dir`` cannot be written, holds another kind of result, or another
            run is writing into it.
    """
    with claim(out_dir, "sweep", force=force) as out:
        return _study(subjects, spec, out, own_k_at_N_per_m, executor, workers, progress,
                      references, force)  # fmt: skip


def _study(subjects, spec, out: Path, own_k_at_N_per_m, executor, workers, progress, references,
           force: bool) -> dict:  # fmt: skip
    meta = {
        "spec": spec.to_json(),
        "subjects": [asdict(s) for s in subjects],
        "own_k_at_N_per_m": list(own_k_at_N_per_m) if own_k_at_N_per_m is not None else None,
        "references": [r.key if r is not None else None for r in references]
        if references is not None
        else None,
    }
    meta_path = out / "sweep_spec.json"
    if meta_path.is_file():
        try:
            old = json.loads(meta_path.read_text())
        except json.JSONDecodeError as exc:
            raise ResultFileError(f"corrupt JSON ({exc})", str(meta_path)) from exc
        if json.loads(json.dumps(meta)) != old:
            if not force:
                raise ParameterError(
                    "--out",
                    str(out),
                    "holds a sweep of another grid or cohort (use a new directory, or --force "
                    "to replace it)",
                )
            for f in out.iterdir():
                if f.is_file():
                    f.unlink()
            write_json_atomic(meta_path, meta)
    else:
        if (out / "cases.csv").exists() and not force:
            raise ParameterError(
                "--out",
                str(out),
                "has a cases.csv without its sweep_spec.json: its rows cannot be matched to "
                "this grid (use a new directory, or --force to replace it)",
            )
        (out / "cases.csv").unlink(missing_ok=True)
        write_json_atomic(meta_path, meta)
    cases = cases_for(subjects, spec, own_k_at_N_per_m, references)
    t0 = time.perf_counter()
    rows = run_cases(cases, out, executor=executor, workers=workers, progress=progress)
    wall = time.perf_counter() - t0
    opt_rows, cohort_rows, per_subject = [], [], []
    for i, subj in enumerate(subjects):
        mine = [r for r in rows if r["subject"] == i]
        grid = [r for r in mine if "-kown-" not in r["case_id"]]
        res = optimise_grid(grid)
        for p in res["per_stiffness"]:
            opt_rows.append({"subject": i, **p})
        entry = {
            "subject": i,
            "height_m": subj.height_m,
            "mass_kg": subj.mass_kg,
            "optimal_k_at_N_per_m": res["optimal_stiffness_N_per_m"],
            "optimal_jump_height_m": res["optimal_jump_height_m"],
            "optimal_activation_time_s": res["optimal_activation_time_s"],
            "optimal_knee_angle_deg": res["optimal_knee_angle_deg"],
            "stiffness_optimum_interior": res["stiffness_optimum_interior"],
            "activation_optimum_interior_at_optimal_stiffness": next(
                p["activation_optimum_interior"]
                for p in res["per_stiffness"]
                if p["k_at_N_per_m"]
                == max(
                    res["per_stiffness"],
                    key=lambda q: (
                        -math.inf
                        if not math.isfinite(q["best_jump_height_m"])
                        else q["best_jump_height_m"]
                    ),
                )["k_at_N_per_m"]
            ),
        }
        best_row = max(
            res["per_stiffness"],
            key=lambda q: q["best_jump_height_m"] if math.isfinite(q["best_jump_height_m"]) else -1,
        )
        ref = _refine_row(cases, i, best_row, spec.refine_xatol_s)
        if ref:
            entry.update(
                refined_k_at_N_per_m=best_row["k_at_N_per_m"],
                refined_activation_time_s=ref["activation_time_s"],
                refined_knee_angle_deg=ref["activation_knee_angle_deg"],
                refined_jump_height_m=ref["jump_height_m"],
                refinement_evaluations=ref["evaluations"],
            )
        own_rows = [r for r in mine if "-kown-" in r["case_id"]]
        if own_rows:
            own = optimise_grid(own_rows)["per_stiffness"][0]
            k_own = own["k_at_N_per_m"]
            entry.update(
                own_k_at_N_per_m=k_own,
                own_jump_height_m=own["best_jump_height_m"],
                own_best_knee_angle_deg=own["best_knee_angle_deg"],
                stiffness_ratio_optimal_to_own=res["optimal_stiffness_N_per_m"] / k_own,
                height_gain_at_optimum_m=res["optimal_jump_height_m"] - own["best_jump_height_m"],
            )
            ref_own = _refine_row(cases, i, own, spec.refine_xatol_s)
            if ref_own:
                entry.update(
                    own_refined_activation_time_s=ref_own["activation_time_s"],
                    own_refined_knee_angle_deg=ref_own["activation_knee_angle_deg"],
                    own_refined_jump_height_m=ref_own["jump_height_m"],
                )
        cohort_rows.append(entry)
        per_subject.append({**entry, "per_stiffness": res["per_stiffness"]})
    _write_csv(out / "optimum.csv", opt_rows, OPTIMUM_COLUMNS)
    _write_csv(out / "cohort.csv", cohort_rows, COHORT_COLUMNS)
    n_ok = sum(1 for r in rows if r["status"] == "ok")
    summary = {
        "kind": "sweep",
        "model": "human",
        "n_subjects": len(subjects),
        "n_cases": len(rows),
        "n_failed": len(rows) - n_ok,
        "wall_time_s": wall,
        "spec": spec.to_json(),
        "subjects": per_subject,
        "activation_optimum_interior_all": all(
            s["activation_optimum_interior_at_optimal_stiffness"] for s in per_subject
        ),
        "stiffness_optimum_interior_all": all(s["stiffness_optimum_interior"] for s in per_subject),
    }
    ratios = [s["stiffness_ratio_optimal_to_own"] for s in cohort_rows if "own_k_at_N_per_m" in s]
    if ratios:
        summary["cohort"] = {
            "stiffness_ratio_optimal_to_own_mean": float(np.mean(ratios)),
            "stiffness_ratio_optimal_to_own_sd": float(np.std(ratios, ddof=1))
            if len(ratios) > 1
            else 0.0,
            "own_stiffness_above_optimal_fraction": float(np.mean(np.array(ratios) < 1.0)),
            "chapter": "measured tendon stiffness above the optimal for every subject; subjects "
            "activated 6.4 ± 2.22 deg of knee angle before the optimum",
        }
    write_json_atomic(out / "summary.json", summary)
    return summary
