"""Free-vibration test of the triceps surae (§2.2.5, after Babič & Lenarčič 2004).

A damped cosine θ(t) = A e^(−ζω_n t) cos(ω_d t + φ) + c is fitted to the ankle angle of one leg
oscillating against a load of known inertia J: K = J ω_n², B = 2 ζ ω_n J; along the tendon
k = K / r², b = B / r² with the subject's Achilles moment arm r. This is the muscle–tendon
complex (k_GA and k_AT in series) of one leg; the joined leg has twice it.

The fit reports its quality — R², the residual RMS against the oscillation's amplitude, the
number of cycles whose amplitude stands above the residual — and a record it cannot fit is
refused, never analysed: no oscillation (a constant or drifting angle: its peak-to-peak swing
under 10 times the sample-to-sample noise), R² below 0.9, a residual over 20 % of the initial
amplitude, or fewer than 1.5 cycles above the noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import optimize, signal

from jumpctl.exceptions import DataError, ParameterError
from jumpctl.study.csvdata import check_rate, read_columns

__all__ = ["VibrationAnalysis", "analyze_vibration", "MIN_R2", "MIN_CYCLES"]

#: Least R² of an accepted fit.
MIN_R2 = 0.9
#: Least number of cycles with an amplitude above the fit's residual.
MIN_CYCLES = 1.5
_MAX_RESIDUAL_FRACTION = 0.2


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
        fit_r2: Coefficient of determination of the fit.
        amplitude_rad: Fitted initial amplitude A [rad].
        residual_to_amplitude: fit_rms_rad / A.
        cycles_above_noise: Cycles before the amplitude falls under the residual RMS.
    """

    natural_frequency_Hz: float
    damping_ratio: float
    rotational_stiffness_Nm_per_rad: float
    rotational_damping_Nm_s_per_rad: float
    stiffness_N_per_m: float
    damping_N_s_per_m: float
    fit_rms_rad: float
    fit_r2: float = 1.0
    amplitude_rad: float = 0.0
    residual_to_amplitude: float = 0.0
    cycles_above_noise: float = 0.0


def _model(tt, A, zeta, fn, phi, c):
    wn = 2 * math.pi * fn
    wd = wn * math.sqrt(max(1 - zeta**2, 1e-9))
    return A * np.exp(-zeta * wn * tt) * np.cos(wd * tt + phi) + c


def analyze_vibration(
    path: str | Path, inertia_kg_m2: float, moment_arm_m: float
) -> VibrationAnalysis:
    """Stiffness and damping of the muscle–tendon complex from a free-vibration record.

    Raises:
        ParameterError: inertia or moment arm not positive.
        DataError: bad file, or a record without a decaying oscillation that fits (the reason
            and the fit's quality named).
    """
    for name, val in (("vibration_inertia_kg_m2", inertia_kg_m2), ("moment_arm_m", moment_arm_m)):
        if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
            raise ParameterError(name, val, "must be a finite number > 0")
    d = read_columns(path, ("time_s", "angle_rad"), min_rows=100)
    t, x = d["time_s"] - d["time_s"][0], d["angle_rad"]
    fs = check_rate(path, d["time_s"], None, min_rate_Hz=50.0)
    col = "column 'angle_rad'"
    noise = float(np.median(np.abs(np.diff(x)))) / 0.954  # white noise: |Δ| median = 0.954 σ
    swing = float(np.percentile(x, 99.5) - np.percentile(x, 0.5))
    if swing <= 10 * max(noise, 1e-12) or swing == 0.0:
        raise DataError(
            path,
            col,
            f"has no oscillation: its swing {swing:.3g} rad is within 10x its noise "
            f"({noise:.2g} rad)",
        )
    tail = x[-max(len(x) // 10, 5) :]
    xc = x - np.mean(tail)
    spec = np.abs(np.fft.rfft((xc - xc.mean()) * np.hanning(len(xc))))
    freqs = np.fft.rfftfreq(len(xc), 1 / fs)
    spec[0] = 0
    f0 = float(freqs[int(np.argmax(spec))])
    if f0 <= 0:
        raise DataError(path, col, "has no oscillation")
    peaks, _ = signal.find_peaks(xc, distance=max(1, int(0.5 * fs / f0)))
    zeta0 = 0.05
    if len(peaks) >= 2 and xc[peaks[0]] > 0 and xc[peaks[1]] > 0:
        delta = math.log(xc[peaks[0]] / xc[peaks[1]])
        zeta0 = max(min(delta / math.sqrt(4 * math.pi**2 + delta**2), 0.9), 1e-3)
    A0 = float(np.max(np.abs(xc)))
    try:
        p, _ = optimize.curve_fit(
            _model,
            t,
            x,
            p0=[A0, zeta0, f0, 0.0, float(np.mean(tail))],
            bounds=(
                [0, 0, 0.1 * f0, -2 * math.pi, -np.inf],
                [np.inf, 0.99, 10 * f0, 2 * math.pi, np.inf],
            ),
            maxfev=20000,
        )
    except (RuntimeError, ValueError) as exc:
        raise DataError(path, col, f"no damped oscillation could be fitted ({exc})") from exc
    A, zeta, fn, _, _ = (float(v) for v in p)
    resid = _model(t, *p) - x
    rms = float(np.sqrt(np.mean(resid**2)))
    r2 = 1.0 - float(np.sum(resid**2) / max(np.sum((x - x.mean()) ** 2), 1e-300))
    wn = 2 * math.pi * fn
    # cycles until A e^(-ζ ω_n t) falls to the residual RMS (or the record ends)
    t_noise = math.log(A / rms) / (zeta * wn) if A > rms and zeta > 0 else float(t[-1])
    cycles = min(t_noise, float(t[-1])) * fn * math.sqrt(max(1 - zeta**2, 0.0))
    q = f"R^2 {r2:.3f}, residual {rms:.2g} rad of amplitude {A:.2g} rad, {cycles:.1f} cycles"
    if r2 < MIN_R2:
        raise DataError(path, col, f"the damped-cosine fit is poor ({q}; need R^2 >= {MIN_R2})")
    if rms > _MAX_RESIDUAL_FRACTION * A:
        raise DataError(path, col, f"the oscillation is lost in the residual ({q})")
    if cycles < MIN_CYCLES:
        raise DataError(
            path, col, f"too few cycles above the noise to fit ({q}; need {MIN_CYCLES})"
        )
    K = inertia_kg_m2 * wn**2
    B = 2 * zeta * wn * inertia_kg_m2
    r2m = moment_arm_m**2
    return VibrationAnalysis(fn, zeta, K, B, K / r2m, B / r2m, rms, r2, A, rms / A, cycles)
