"""Force-plate analysis of a countermovement jump (§2.2.3, eq. 15).

Accepted records (CSV; see :func:`read_force`): ``time_s`` with ``force_z_N``; ``time_s`` with
two or more vertical-force columns ``force_z*_N`` (plates under each foot, summed); or one
plain column of vertical force (a header line optional) at a rate given by the caller
(``--rate HZ``). The plate may be zeroed with the subject standing (the chapter's convention:
standing ≈ 0 N, flight ≈ −m g) or read the raw load (standing ≈ m g, flight ≈ 0 N); either way,
with an unknown offset and a slow drift:

* **Flight phase**: the longest run of samples near the lowest force level; its level is the
  unloaded reading (the true load is zero there).
* **Drift** [N/s]: from the standing level before the jump and that of the last 0.4 s when the
  subject stands still again (the true load is the same), else from the slope of the flight
  when it is significant (> 3 standard errors); removed from the whole record.
* **Quiet standing**: the 0.5 s (at least 0.2 s) ending 30 ms before the movement onset, where
  the force first leaves the standing level by 5 standard deviations of the quiet record (or
  10 N) (after Owen et al. 2014, J Strength Cond Res 28:1552). Body weight is the
  standing level minus the unloaded level, so an offset cancels.
* **COG** (eq. 15): net force (F − standing level)/m integrated twice from the quiet stance
  (v = 0) to take-off (trapezoids).
* **Jump height** (Linthorne 2001, Am J Phys 69:1198): by take-off impulse h = v_to²/2g and by
  flight time h = g t_f²/8 (the rise of the COG after take-off), and the apex above the quiet
  standing COG, y_to + v_to²/2g (the chapter's and this project's "jump height").
* **Phases** (McMahon et al. 2018, Strength Cond J 40:96): unweighting from the onset to the
  lowest COG velocity, braking to zero velocity (the lowest COG), propulsion to take-off,
  flight to landing.

A record without a quiet start, without a flat flight of at least 100 ms, or with an
implausible body mass is refused (:class:`~jumpctl.exceptions.DataError`), never analysed.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage

from jumpctl.exceptions import DataError
from jumpctl.study.csvdata import parse_cells

__all__ = ["PlateAnalysis", "read_force", "analyze_plate", "analyze_force"]

_MIN_RATE_HZ = 500.0
_QUIET_S = 0.5
_MIN_QUIET_S = 0.2
_MIN_FLIGHT_S = 0.1
_END_S = 0.4


def _numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_force(path: str | Path, rate_Hz: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Time [s] and vertical force [N] of a force-plate file (columns summed if several).

    Args:
        path: CSV file: ``time_s`` + ``force_z_N``; ``time_s`` + several ``force_z*_N`` (summed);
            or one column of force (optional header) sampled at ``rate_Hz``.
        rate_Hz: Sampling rate of a file without a time column [Hz]; checked against the time
            column when there is one.

    Raises:
        DataError: missing file, no force column, non-numeric or non-finite value (with its
            line), a file without time and no rate, a rate that contradicts the time column,
            non-uniform or too slow sampling.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "file", "not found")
    with open(path, newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and any(x.strip() for x in r)]
    if not rows:
        raise DataError(path, "header", "the file is empty")
    first = [x.strip() for x in rows[0]]
    has_header = not all(_numeric(x) for x in first)
    header = first if has_header else [f"column {i + 1}" for i in range(len(first))]
    body = rows[1:] if has_header else rows
    if has_header and "time_s" in header:
        cols = [h for h in header if h.startswith("force_z") and h.endswith("_N")]
        if not cols:
            raise DataError(path, "column 'force_z_N'", f"missing (found {header})")
        names = ["time_s", *cols]
    elif len(header) == 1:
        if rate_Hz is None:
            raise DataError(
                path, "column 'time_s'", "missing: give the sampling rate with --rate HZ"
            )
        names = header
    else:
        raise DataError(path, "column 'time_s'", f"missing (found {header})")
    first = 2 if has_header else 1
    data = parse_cells(path, body, names, [header.index(c) for c in names], first_line=first)
    if len(data) < 200:
        raise DataError(path, "rows", f"only {len(data)}, need at least 200")
    if names[0] == "time_s":
        t, F = data[:, 0], data[:, 1:].sum(axis=1)
        if np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0)) + 3
            raise DataError(path, f"column 'time_s' line {k}", "time is not strictly increasing")
    else:
        if not (math.isfinite(rate_Hz) and rate_Hz > 0):
            raise DataError(path, "--rate", f"{rate_Hz!r} is not a rate > 0 Hz")
        t, F = np.arange(len(data)) / rate_Hz, data[:, 0]
    dt = float(np.median(np.diff(t)))
    if float(np.max(np.abs(np.diff(t) - dt))) > 0.1 * dt:
        raise DataError(path, "sampling", "not uniform")
    fs = 1.0 / dt
    if rate_Hz is not None and abs(fs - rate_Hz) > 0.01 * rate_Hz:
        raise DataError(path, "--rate", f"{rate_Hz:g} Hz, but its time column says {fs:.1f} Hz")
    if fs < _MIN_RATE_HZ:
        raise DataError(path, "sampling", f"{fs:.1f} Hz, need at least {_MIN_RATE_HZ:.0f} Hz")
    return t, F


@dataclass
class PlateAnalysis:
    """Force-plate results (times on the recording's clock).

    Attributes:
        body_mass_kg: m = (standing − unloaded level)/g [kg].
        takeoff_time_s: Take-off (force crosses the flight threshold) [s].
        landing_time_s: Landing [s].
        movement_onset_s: Start of the movement (and of the integration) [s].
        t: Time from the start of the quiet window to take-off [s].
        com_rise_m: y_T − y_T(quiet) up to take-off (eq. 15) [m].
        com_velocity_mps: ẏ_T [m/s].
        com_acceleration_mps2: ÿ_T = (F − standing level)/m [m/s²].
        jump_height_m: Rise of the COG at the apex above quiet standing, y_to + v_to²/2g [m].
        takeoff_velocity_mps: ẏ_T at take-off [m/s].
        flight_height_impulse_m: v_to²/2g from the take-off impulse [m].
        flight_height_flight_time_m: g t_f²/8 from the flight time [m].
        flight_time_s: t_f [s].
        phases_s: Start times of ``quiet``, ``unweighting``, ``braking``, ``propulsion``,
            ``flight``, ``landing`` [s].
        quality: Standing level, unloaded level, drift, noise, their uncertainties [N, N/s].
    """

    body_mass_kg: float
    takeoff_time_s: float
    landing_time_s: float
    movement_onset_s: float
    t: np.ndarray
    com_rise_m: np.ndarray
    com_velocity_mps: np.ndarray
    com_acceleration_mps2: np.ndarray
    jump_height_m: float
    takeoff_velocity_mps: float
    flight_height_impulse_m: float = 0.0
    flight_height_flight_time_m: float = 0.0
    flight_time_s: float = 0.0
    phases_s: dict = field(default_factory=dict)
    quality: dict = field(default_factory=dict)


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def _robust_sd(x: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(x - np.median(x))))


def _crossing(t: np.ndarray, x: np.ndarray, i: int, level: float) -> float:
    """Time where x crosses ``level`` between samples i and i + 1 (linear)."""
    d = x[i + 1] - x[i]
    return float(t[i] if d == 0 else t[i] + (level - x[i]) / d * (t[i + 1] - t[i]))


def analyze_force(
    path: str | Path, t: np.ndarray, F: np.ndarray, gravity_mps2: float = 9.81
) -> PlateAnalysis:
    """Analyse a vertical-force record (see the module docstring); ``path`` names it in errors.

    Raises:
        DataError: no quiet start, no flat flight phase of ≥ 100 ms, or an implausible mass.
    """
    g = gravity_mps2
    dt = float(np.median(np.diff(t)))
    n_q = max(int(round(_MIN_QUIET_S / dt)), 10)
    stand0 = float(np.median(F[:n_q]))
    smooth = ndimage.uniform_filter1d(F, max(int(round(0.02 / dt)), 1))  # first pass only
    low0 = float(np.percentile(smooth, 0.5))
    if stand0 - low0 < 100.0:
        raise DataError(
            path,
            "flight phase",
            f"none found: the force never falls more than {stand0 - low0:.0f} N below its "
            "starting level (a body weight is needed)",
        )
    starts, ends = _runs(smooth < low0 + 0.1 * (stand0 - low0))
    j = int(np.argmax(ends - starts))
    i0, i1 = int(starts[j]), int(ends[j]) - 1
    if (i1 - i0) * dt < _MIN_FLIGHT_S:
        raise DataError(
            path, "flight phase", f"only {(i1 - i0) * dt * 1e3:.0f} ms long, need >= 100 ms"
        )
    # drift: from the standing levels before the jump and at the end of the record (if the
    # subject stands still again), else from the slope of the flight (a constant true load)
    m0 = i0 + (i1 - i0) // 10
    m1 = i1 - (i1 - i0) // 10
    tf, Ff = t[m0:m1], F[m0:m1]
    A = np.column_stack([np.ones_like(tf), tf - tf.mean()])
    coef, *_ = np.linalg.lstsq(A, Ff, rcond=None)
    sd_f = float(np.std(Ff - A @ coef))
    se_slope = sd_f / math.sqrt(float(np.sum((tf - tf.mean()) ** 2)))
    n_end = int(round(_END_S / dt))
    sd_q0 = _robust_sd(F[:n_q])
    end = F[-n_end:]
    drift, drift_from = 0.0, "none"
    if (
        (len(t) - 1 - i1) * dt >= _END_S + 0.5
        and _robust_sd(end) < max(3 * sd_q0, 5.0)
        and abs(float(np.median(end)) - stand0) < 0.1 * (stand0 - low0)
    ):
        drift = (float(np.median(end)) - stand0) / (
            float(np.mean(t[-n_end:])) - float(np.mean(t[:n_q]))
        )
        drift_from = "standing before and after"
    elif abs(coef[1]) > 3 * se_slope:
        drift, drift_from = float(coef[1]), "flight slope"
    Fc = F - drift * (t - t[0])
    unloaded = float(np.median(Fc[m0:m1]))
    sd_f = _robust_sd(Fc[m0:m1] - unloaded)
    stand0 = float(np.median(Fc[:n_q]))
    W0 = stand0 - unloaded
    if sd_f > 0.05 * W0:
        raise DataError(
            path,
            "flight phase",
            f"not flat: its force varies by {sd_f:.0f} N (SD), over 5 % of the body weight",
        )
    thr = unloaded + max(5 * sd_f, 10.0, 0.02 * W0)
    starts, ends = _runs(Fc < thr)
    j = int(np.argmax(ends - starts))
    i0, i1 = int(starts[j]), int(ends[j]) - 1
    if i0 < n_q + 1 or i1 >= len(t) - 1:
        raise DataError(
            path, "flight phase", "at the edge of the record: quiet standing before it is needed"
        )
    t_to = _crossing(t, Fc, i0 - 1, thr)
    t_land = _crossing(t, Fc, i1, thr)
    # quiet standing: the force leaves the standing level for good
    sd_q = max(_robust_sd(Fc[:n_q]), 1e-9)
    if sd_q > 0.02 * W0:
        raise DataError(
            path,
            "quiet standing",
            f"none: the first {_MIN_QUIET_S:.1f} s vary by {sd_q:.0f} N (SD), over 2 % of the "
            "body weight; the record must start with the subject standing still",
        )
    band = max(5 * sd_q, 10.0)
    out = np.flatnonzero(np.abs(Fc[:i0] - stand0) > band)
    if out.size == 0 or out[0] < n_q:
        raise DataError(
            path,
            "quiet standing",
            f"none: the force leaves the standing level within the first {_MIN_QUIET_S:.1f} s",
        )
    k_on = int(out[0])
    k_qend = max(k_on - int(round(0.03 / dt)), n_q)
    k_q0 = max(k_qend - int(round(_QUIET_S / dt)), 0)
    stand = float(np.mean(Fc[k_q0:k_qend]))
    W = stand - unloaded
    m = W / g
    if not 20.0 <= m <= 250.0:
        raise DataError(path, "body mass", f"{m:.1f} kg from the flight phase is implausible")
    a = (Fc[k_q0 : i0 + 1] - stand) / m
    tt = t[k_q0 : i0 + 1]
    v = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(tt))])
    y = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(tt))])
    # the last interval up to the take-off crossing (force linear between samples)
    frac = (t_to - tt[-1]) / dt
    a_to = (thr - stand) / m
    v_to = float(v[-1] + 0.5 * (a[-1] + a_to) * (t_to - tt[-1])) if frac > 0 else float(v[-1])
    y_to = float(y[-1] + 0.5 * (v[-1] + v_to) * max(t_to - tt[-1], 0.0))
    h_imp = v_to**2 / (2 * g) if v_to > 0 else 0.0
    t_f = t_land - t_to
    h_ft = g * t_f**2 / 8
    k_vmin = int(np.argmin(v))  # indices into tt from here
    after = np.flatnonzero(v[k_vmin:] >= 0)
    k_low = k_vmin + int(after[0]) if after.size else len(v) - 1
    phases = {
        "quiet": float(t[k_q0]),
        "unweighting": float(t[k_on]),
        "braking": float(tt[k_vmin]),
        "propulsion": float(tt[k_low]),
        "flight": t_to,
        "landing": t_land,
    }
    quality = {
        "standing_level_N": stand,
        "unloaded_level_N": unloaded,
        "drift_N_per_s": drift,
        "drift_from": drift_from,
        "drift_standard_error_N_per_s": se_slope,
        "quiet_noise_sd_N": sd_q,
        "flight_noise_sd_N": sd_f,
        "flight_threshold_N": thr,
        "quiet_window_s": float((k_qend - k_q0) * dt),
    }
    return PlateAnalysis(
        m,
        t_to,
        t_land,
        float(t[k_on]),
        tt,
        y,
        v,
        a,
        y_to + h_imp,
        v_to,
        h_imp,
        h_ft,
        t_f,
        phases,
        quality,
    )


def analyze_plate(
    path: str | Path, gravity_mps2: float = 9.81, rate_Hz: float | None = None
) -> PlateAnalysis:
    """Body mass, flight phase, phases and COG motion of a force-plate file (eq. 15).

    Raises:
        DataError: an unreadable file (see :func:`read_force`) or a record that cannot be
            analysed (see :func:`analyze_force`).
    """
    t, F = read_force(path, rate_Hz)
    return analyze_force(path, t, F, gravity_mps2)
