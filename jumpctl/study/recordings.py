"""Measured-data processing of §2.2.3–2.2.6 and synthetic recordings of a virtual subject.

File formats (CSV with a header row; SI units; one shared clock for all files):

=================  =============================  ============================================
file               columns                        content
=================  =============================  ============================================
force plate        ``time_s``, ``force_z_N``      vertical ground force at 1 kHz, the plate
                                                  zeroed with the subject standing still
                                                  (standing ≈ 0 N, flight ≈ −m g)
ankle marker       ``time_s``, ``ankle_z_m``      height of the ankle marker [m], any rate
                                                  ≥ 50 Hz
EMG                ``time_s``, ``emg_V``          raw surface EMG of m. gastrocnemius at 1 kHz
free vibration     ``time_s``, ``angle_rad``      ankle angle of one leg oscillating against a
                                                  load of known moment of inertia
=================  =============================  ============================================

Processing:

* **Force plate** (§2.2.3): body mass m = −mean(F in flight)/g; the flight phase is the longest
  run of samples within a band around the minimum force. COG height by double integration of
  F/m from rest (eq. 15); the jump height is the take-off height above the start plus
  v_to²/2g.
* **Ankle marker**: low-pass filtered (Butterworth, zero lag), interpolated onto the plate's
  clock; y_TA = y_T − y_A (eq. 16).
* **EMG** (§2.2.4, 2.2.6): band-pass 1–200 Hz, full-wave rectification, low-pass Butterworth
  (zero lag), normalisation by the maximum during the jump; activation where the envelope
  first reaches 95 % of its maximum (the last upward crossing before the maximum, linearly
  interpolated).
* **Free vibration** (§2.2.5, after the method of Babič & Lenarčič 2004): a damped cosine is
  fitted to the record; with the load's inertia J, K = J ω_n² and B = 2 ζ ω_n J; along the
  tendon, k = K / r² and b = B / r² with the subject's Achilles moment arm r. This is the
  muscle–tendon complex (k_GA and k_AT in series) of one leg; the joined leg has twice it.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import optimize, signal

from jumpctl.exceptions import DataError, ParameterError

__all__ = [
    "read_columns",
    "PlateAnalysis",
    "analyze_plate",
    "ankle_on_clock",
    "EmgAnalysis",
    "analyze_emg",
    "VibrationAnalysis",
    "analyze_vibration",
    "DataError",
]


def read_columns(path: str | Path, columns: tuple[str, ...], min_rows: int = 10) -> dict:
    """Read the named numeric columns of a CSV file.

    Raises:
        DataError: missing file or column, a non-numeric or NaN value (with its row), too few
            rows, or a time column that is not strictly increasing.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "file", "not found")
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise DataError(path, "header", "the file is empty") from None
        missing = [c for c in columns if c not in header]
        if missing:
            raise DataError(path, f"column {missing[0]!r}", f"missing (found {header})")
        idx = [header.index(c) for c in columns]
        data: list[list[float]] = [[] for _ in columns]
        for line, row in enumerate(reader, start=2):
            if not row or all(not x.strip() for x in row):
                continue
            for j, (c, i) in enumerate(zip(columns, idx, strict=True)):
                try:
                    x = float(row[i])
                except (IndexError, ValueError):
                    raise DataError(path, f"column {c!r} line {line}", "is not a number") from None
                if not math.isfinite(x):
                    raise DataError(path, f"column {c!r} line {line}", f"is {row[i]!r}")
                data[j].append(x)
    out = {c: np.asarray(d) for c, d in zip(columns, data, strict=True)}
    if len(out[columns[0]]) < min_rows:
        raise DataError(path, "rows", f"only {len(out[columns[0]])}, need at least {min_rows}")
    if "time_s" in out and np.any(np.diff(out["time_s"]) <= 0):
        k = int(np.argmax(np.diff(out["time_s"]) <= 0)) + 3
        raise DataError(path, f"column 'time_s' line {k}", "time is not strictly increasing")
    return out


def _check_rate(path, t: np.ndarray, rate_Hz: float | None, min_rate_Hz: float = 0.0) -> float:
    dt = float(np.median(np.diff(t)))
    fs = 1.0 / dt
    jitter = float(np.max(np.abs(np.diff(t) - dt)))
    if rate_Hz is not None and abs(fs - rate_Hz) > 0.01 * rate_Hz:
        raise DataError(path, "sampling", f"{fs:.1f} Hz, expected {rate_Hz:.0f} Hz")
    if jitter > 0.1 * dt:
        raise DataError(path, "sampling", f"not uniform (jitter {jitter * 1e3:.2f} ms)")
    if fs < min_rate_Hz:
        raise DataError(path, "sampling", f"{fs:.1f} Hz, need at least {min_rate_Hz:.0f} Hz")
    return fs


@dataclass
class PlateAnalysis:
    """Force-plate results (times on the recording's clock).

    Attributes:
        body_mass_kg: m from the flight phase [kg].
        takeoff_time_s: First flight sample [s].
        landing_time_s: Last flight sample [s].
        movement_onset_s: First sample where the force leaves the quiet-standing band [s].
        t: Time up to take-off [s].
        com_rise_m: y_T − y_T(0) up to take-off (eq. 15) [m].
        com_velocity_mps: ẏ_T [m/s].
        com_acceleration_mps2: ÿ_T = F/m [m/s²].
        jump_height_m: Rise of the COG at the apex above the start [m].
        takeoff_velocity_mps: ẏ_T at take-off [m/s].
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


def analyze_plate(path: str | Path, gravity_mps2: float = 9.81) -> PlateAnalysis:
    """Body mass, flight phase and COG motion from a zeroed force-plate record (eq. 15).

    Raises:
        DataError: bad file, sampling other than 1 kHz, no quiet start, or no flight phase.
    """
    d = read_columns(path, ("time_s", "force_z_N"), min_rows=200)
    t, F = d["time_s"], d["force_z_N"]
    _check_rate(path, t, 1000.0)
    dt = float(np.median(np.diff(t)))
    quiet = F[: int(0.1 / dt)]
    sigma = float(np.std(quiet))
    if abs(float(np.mean(quiet))) > max(5 * sigma, 20.0):
        raise DataError(
            path,
            "column 'force_z_N'",
            "does not start near 0 N: the plate must be zeroed with the subject standing still",
        )
    fmin = float(np.percentile(F, 0.5))
    if fmin > -100.0:
        raise DataError(path, "flight phase", f"none found (lowest force {fmin:.0f} N)")
    band = max(6 * sigma, 0.05 * abs(fmin))
    low = F < fmin + band
    # longest run of 'low' samples
    edges = np.diff(np.concatenate([[0], low.astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    if starts.size == 0:
        raise DataError(path, "flight phase", "none found")
    j = int(np.argmax(ends - starts))
    i0, i1 = int(starts[j]), int(ends[j]) - 1
    if (i1 - i0) * dt < 0.05:
        raise DataError(path, "flight phase", f"only {(i1 - i0) * dt * 1e3:.0f} ms long")
    trim = max(1, int(0.01 / dt))
    m = -float(np.mean(F[i0 + trim : i1 - trim + 1])) / gravity_mps2
    if not 20.0 <= m <= 250.0:
        raise DataError(path, "body mass", f"{m:.1f} kg from the flight phase is implausible")
    moving = np.flatnonzero(np.abs(F[:i0]) > max(6 * sigma, 10.0))
    onset = float(t[moving[0]]) if moving.size else float(t[0])
    a = F[: i0 + 1] / m
    tt = t[: i0 + 1]
    v = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(tt))])
    y = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(tt))])
    # take-off between the last stance sample and the first flight sample: extrapolate the
    # last stance interval linearly to where F = -m g
    vto, yto = float(v[-1]), float(y[-1])
    h = yto + (vto**2 / (2 * gravity_mps2) if vto > 0 else 0.0)
    return PlateAnalysis(m, float(t[i0]), float(t[i1]), onset, tt, y, v, a, h, vto)


def ankle_on_clock(
    path: str | Path, t_clock: np.ndarray, cutoff_Hz: float = 10.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ankle-marker height, velocity and acceleration on the plate's clock.

    Raises:
        DataError: bad file, sampling below 50 Hz, or a record that does not cover the clock.
    """
    d = read_columns(path, ("time_s", "ankle_z_m"))
    t, z = d["time_s"], d["ankle_z_m"]
    fs = _check_rate(path, t, None, min_rate_Hz=50.0)
    if t[0] > t_clock[0] + 1e-9 or t[-1] < t_clock[-1] - 1e-9:
        raise DataError(
            path,
            "column 'time_s'",
            f"covers {t[0]:.3f}-{t[-1]:.3f} s, the force plate needs {t_clock[0]:.3f}-"
            f"{t_clock[-1]:.3f} s",
        )
    b, a = signal.butter(2, min(cutoff_Hz / (fs / 2), 0.99))
    zf = signal.filtfilt(b, a, z)
    dz = np.gradient(zf, t)
    ddz = np.gradient(dz, t)
    return (np.interp(t_clock, t, zf), np.interp(t_clock, t, dz), np.interp(t_clock, t, ddz))


@dataclass
class EmgAnalysis:
    """EMG results.

    Attributes:
        activation_time_s: 95 % crossing of the normalised envelope [s].
        t: Time [s].
        envelope: Normalised envelope (max 1 within the analysed window).
    """

    activation_time_s: float
    t: np.ndarray
    envelope: np.ndarray


def analyze_emg(
    path: str | Path,
    until_s: float | None = None,
    band_Hz: tuple[float, float] = (1.0, 200.0),
    lowpass_Hz: float = 15.0,
    threshold: float = 0.95,
) -> EmgAnalysis:
    """Activation instant of m. gastrocnemius from a raw EMG record (§2.2.4, §2.2.6).

    Args:
        path: EMG CSV file (1 kHz).
        until_s: End of the analysed window (the take-off; the maximum is taken before it).
        band_Hz: Band-pass corner frequencies [Hz].
        lowpass_Hz: Low-pass corner of the envelope [Hz].
        threshold: Fraction of the maximum that marks the activation.

    Raises:
        DataError: bad file, sampling other than 1 kHz, or a flat signal.
    """
    d = read_columns(path, ("time_s", "emg_V"), min_rows=200)
    t, x = d["time_s"], d["emg_V"]
    fs = _check_rate(path, t, 1000.0)
    nyq = fs / 2
    b, a = signal.butter(2, [band_Hz[0] / nyq, band_Hz[1] / nyq], btype="band")
    xf = signal.filtfilt(b, a, x - np.mean(x))
    rect = np.abs(xf)
    b, a = signal.butter(2, lowpass_Hz / nyq)
    env = signal.filtfilt(b, a, rect)
    win = t <= until_s if until_s is not None else np.ones_like(t, bool)
    if not win.any() or float(np.max(env[win])) <= 0:
        raise DataError(path, "column 'emg_V'", "carries no signal")
    e = env / float(np.max(env[win]))
    k = int(np.argmax(np.where(win, e, -np.inf)))
    below = np.flatnonzero(e[:k] < threshold)
    if below.size == 0:
        raise DataError(path, "column 'emg_V'", "is above 95 % of its maximum from the start")
    i = int(below[-1])
    ta = float(t[i] + (threshold - e[i]) / (e[i + 1] - e[i]) * (t[i + 1] - t[i]))
    return EmgAnalysis(ta, t, e)


@dataclass
class VibrationAnalysis:
    """Free-vibration results (one leg).

    Attributes:
        natural_frequency_Hz: f_n [Hz].
        damping_ratio: ζ.
        rotational_stiffness_Nm_per_rad: K [N·m/rad].
        rotational_damping_Nm_s_per_rad: B [N·m·s/rad].
        stiffness_N_per_m: k = K / r² along the tendon [N/m].
        damping_N_s_per_m: b = B / r² [N·s/m].
        fit_rms_rad: RMS residual of the fit [rad].
    """

    natural_frequency_Hz: float
    damping_ratio: float
    rotational_stiffness_Nm_per_rad: float
    rotational_damping_Nm_s_per_rad: float
    stiffness_N_per_m: float
    damping_N_s_per_m: float
    fit_rms_rad: float


def analyze_vibration(
    path: str | Path, inertia_kg_m2: float, moment_arm_m: float
) -> VibrationAnalysis:
    """Stiffness and damping of the muscle–tendon complex from a free-vibration record.

    Raises:
        ParameterError: inertia or moment arm not positive.
        DataError: bad file, or no decaying oscillation in the record.
    """
    for name, val in (("vibration_inertia_kg_m2", inertia_kg_m2), ("moment_arm_m", moment_arm_m)):
        if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
            raise ParameterError(name, val, "must be a finite number > 0")
    d = read_columns(path, ("time_s", "angle_rad"), min_rows=100)
    t, x = d["time_s"] - d["time_s"][0], d["angle_rad"]
    fs = _check_rate(path, d["time_s"], None, min_rate_Hz=50.0)
    xc = x - np.mean(x[-max(len(x) // 10, 5) :])
    spec = np.abs(np.fft.rfft(xc * np.hanning(len(xc))))
    freqs = np.fft.rfftfreq(len(xc), 1 / fs)
    spec[0] = 0
    f0 = float(freqs[int(np.argmax(spec))])
    if f0 <= 0:
        raise DataError(path, "column 'angle_rad'", "has no oscillation")
    peaks, _ = signal.find_peaks(xc, distance=max(1, int(0.5 * fs / f0)))
    zeta0 = 0.05
    if len(peaks) >= 2 and xc[peaks[0]] > 0 and xc[peaks[1]] > 0:
        delta = math.log(xc[peaks[0]] / xc[peaks[1]])
        zeta0 = max(min(delta / math.sqrt(4 * math.pi**2 + delta**2), 0.9), 1e-3)

    def model(tt, A, zeta, fn, phi, c):
        wn = 2 * math.pi * fn
        wd = wn * math.sqrt(max(1 - zeta**2, 1e-9))
        return A * np.exp(-zeta * wn * tt) * np.cos(wd * tt + phi) + c

    A0 = float(np.max(np.abs(xc)))
    try:
        p, _ = optimize.curve_fit(
            model,
            t,
            x,
            p0=[A0, zeta0, f0, 0.0, float(np.mean(x[-max(len(x) // 10, 5) :]))],
            bounds=(
                [0, 0, 0.1 * f0, -2 * math.pi, -np.inf],
                [np.inf, 0.99, 10 * f0, 2 * math.pi, np.inf],
            ),
            maxfev=20000,
        )
    except (RuntimeError, ValueError) as exc:
        raise DataError(
            path, "column 'angle_rad'", f"no damped oscillation could be fitted ({exc})"
        ) from exc
    _, zeta, fn, _, _ = (float(v) for v in p)
    rms = float(np.sqrt(np.mean((model(t, *p) - x) ** 2)))
    wn = 2 * math.pi * fn
    K = inertia_kg_m2 * wn**2
    B = 2 * zeta * wn * inertia_kg_m2
    r2 = moment_arm_m**2
    return VibrationAnalysis(fn, zeta, K, B, K / r2, B / r2, rms)
