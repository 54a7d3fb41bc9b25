"""Activation of m. gastrocnemius from surface EMG (§2.2.4, §2.2.6).

Processing as the chapter describes it: band-pass 1–200 Hz, full-wave rectification, low-pass
Butterworth (zero lag; 15 Hz by default), normalisation. The chapter's activation is where the
envelope "increased to 95 % of its maximum value". Taken literally (the maximum sample, the
last crossing before it) the instant depends on the envelope's ripple: on a burst that holds a
plateau the maximum is a random ripple peak anywhere on it, and the rule's error on
independent bursts is tens of ms (median 58–68 ms over 20 noise seeds for sharp, 40 ms and
100 ms rises of :func:`jumpctl.study.synthetic.emg_record`). Onset detection is known to
hinge on the reference level, threshold and smoothing (Hodges & Bui 1996, Electroencephalogr
Clin Neurophysiol 101:511). Here the rule is applied to the burst's rise fitted to the
whole burst, so that no single ripple peak decides it:

1. the burst is the run of the envelope above a quarter of the way from rest to its maximum
   that holds the maximum (gaps under 40 ms closed);
2. a rest → linear rise → plateau profile is fitted by least squares to the rectified signal
   over the burst and the 0.25 s before it (onset and rise time on a grid, rest and plateau
   levels solved linearly);
3. the activation is where that profile reaches 95 % of its plateau ("increased to 95 % of
   its maximum value"); the literal crossing of 95 % of the envelope's maximum is reported
   beside it (``activation_time_95pct_of_maximum_s``).

The amplitude of surface EMG is itself random (the rectified mean over 25 ms bins of one
plateau varies by a factor of 2 in the synthetic records), so a single trial's instant has an
error of its own; its size per burst shape is measured in ``tests/study/test_emg.py``.

A record whose envelope has no burst — the maximum less than 4 times the resting level (the
median of the envelope outside the burst), or a burst shorter than 20 ms — is refused.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import signal

from jumpctl.exceptions import DataError
from jumpctl.study.csvdata import check_rate, read_columns

__all__ = ["EmgAnalysis", "analyze_emg", "analyze_emg_signal"]


def _ramp(t, onset, rise, rest, level):
    """Rest until ``onset``, a linear rise over ``rise`` to ``level`` (broadcasting)."""
    s = np.clip((t - onset) / np.maximum(rise, 1e-9), 0.0, 1.0)
    return rest + (level - rest) * s


def _fit_rise(
    t: np.ndarray, y: np.ndarray, earliest_s: float, latest_s: float
) -> tuple[float, float, float, float]:
    """Least-squares rest→ramp→plateau fit (onset, rise time [s], rest, level) to ``y``.

    Coarse grid (2 ms) over onset in [earliest, latest] and rise in [0, 0.2] s, then a 0.25 ms
    grid around the best; rest and level are solved linearly at each point.
    """

    def best(onsets: np.ndarray, rises: np.ndarray):
        out = (np.inf, 0.0, 0.0, 0.0, 0.0)
        for r in rises:
            s = np.clip((t[None, :] - onsets[:, None]) / max(r, 1e-9), 0.0, 1.0)
            # y ≈ rest (1 - s) + level s: normal equations per row
            a11 = np.sum((1 - s) ** 2, axis=1)
            a12 = np.sum((1 - s) * s, axis=1)
            a22 = np.sum(s**2, axis=1)
            b1 = (1 - s) @ y
            b2 = s @ y
            det = a11 * a22 - a12**2
            ok = det > 1e-12
            rest = np.where(ok, (a22 * b1 - a12 * b2) / np.where(ok, det, 1), 0.0)
            lvl = np.where(ok, (a11 * b2 - a12 * b1) / np.where(ok, det, 1), 0.0)
            sse = np.sum((y[None, :] - rest[:, None] * (1 - s) - lvl[:, None] * s) ** 2, axis=1)
            sse = np.where(ok, sse, np.inf)
            i = int(np.argmin(sse))
            if sse[i] < out[0]:
                out = (float(sse[i]), float(onsets[i]), float(r), float(rest[i]), float(lvl[i]))
        return out

    _, on, ri, _, _ = best(np.arange(earliest_s, latest_s, 2e-3), np.arange(0.0, 0.2001, 2e-3))
    _, on, ri, rest, lvl = best(
        np.arange(on - 2e-3, on + 2e-3, 2.5e-4), np.arange(max(ri - 2e-3, 0.0), ri + 2e-3, 2.5e-4)
    )
    return on, ri, rest, lvl


_MIN_SNR = 4.0
_MIN_BURST_S = 0.02


@dataclass
class EmgAnalysis:
    """EMG results.

    Attributes:
        activation_time_s: 95 % crossing of the burst's level [s].
        t: Time [s].
        envelope: Envelope normalised by the burst's level (≈ 1 on the burst).
        quality: ``burst_to_rest_ratio``, ``burst_start_s``, ``burst_end_s``,
            ``peak_to_level_ratio`` (the ripple the literal 95 %-of-maximum rule would see).
    """

    activation_time_s: float
    t: np.ndarray
    envelope: np.ndarray
    quality: dict = field(default_factory=dict)


def analyze_emg(
    path: str | Path,
    until_s: float | None = None,
    band_Hz: tuple[float, float] = (1.0, 200.0),
    lowpass_Hz: float = 15.0,
    threshold: float = 0.95,
) -> EmgAnalysis:
    """Activation instant of m. gastrocnemius from a raw EMG record.

    Args:
        path: EMG CSV file (``time_s``, ``emg_V``; at least 500 Hz).
        until_s: End of the analysed window (the take-off) [s].
        band_Hz: Band-pass corner frequencies [Hz].
        lowpass_Hz: Low-pass corner of the envelope [Hz].
        threshold: Fraction of the burst's level that marks the activation.

    Raises:
        DataError: bad file, sampling below 500 Hz, or a record with no burst.
    """
    d = read_columns(path, ("time_s", "emg_V"), min_rows=200)
    return analyze_emg_signal(
        path, d["time_s"], d["emg_V"], until_s, band_Hz, lowpass_Hz, threshold, "column 'emg_V'"
    )


def analyze_emg_signal(
    path: str | Path,
    t: np.ndarray,
    x: np.ndarray,
    until_s: float | None = None,
    band_Hz: tuple[float, float] = (1.0, 200.0),
    lowpass_Hz: float = 15.0,
    threshold: float = 0.95,
    what: str = "EMG",
) -> EmgAnalysis:
    """:func:`analyze_emg` on a signal already read (``path`` and ``what`` name it in errors).

    Raises:
        DataError: sampling below 500 Hz or not uniform, or a record with no burst.
    """
    fs = check_rate(path, t, None, min_rate_Hz=500.0)
    nyq = fs / 2
    hi = min(band_Hz[1], 0.9 * nyq)
    b, a = signal.butter(2, [band_Hz[0] / nyq, hi / nyq], btype="band")
    xf = signal.filtfilt(b, a, x - np.mean(x))
    b, a = signal.butter(2, lowpass_Hz / nyq)
    env = signal.filtfilt(b, a, np.abs(xf))
    win = t <= until_s if until_s is not None else np.ones_like(t, bool)
    if win.sum() < 10 or float(np.max(env[win])) <= 0:
        raise DataError(path, what, "carries no signal before take-off")
    k = int(np.argmax(np.where(win, env, -np.inf)))
    peak = float(env[k])
    # the burst: the run above a quarter of the way from rest to peak that holds the maximum,
    # gaps shorter than 40 ms closed (ripple dips)
    rest0 = float(np.median(env[win]))
    above = env >= rest0 + 0.25 * (peak - rest0)
    gap = int(round(0.04 * fs))
    s0 = k
    while s0 > 0:
        j = s0 - 1
        while j >= 0 and not above[j] and s0 - j <= gap:
            j -= 1
        if j < 0 or not above[j]:
            break
        s0 = j
    s1 = k
    while s1 < len(env) - 1 and win[s1 + 1]:
        j = s1 + 1
        while j < len(env) and win[j] and not above[j] and j - s1 <= gap:
            j += 1
        if j >= len(env) or not win[j] or not above[j]:
            break
        s1 = j
    outside = np.ones_like(above)
    outside[s0 : s1 + 1] = False
    rest = float(np.median(env[outside & win])) if (outside & win).any() else 0.0
    ratio = peak / rest if rest > 0 else float("inf")
    if ratio < _MIN_SNR:
        raise DataError(
            path,
            what,
            f"has no burst: its envelope peaks at only {ratio:.1f}x its resting level "
            f"(need {_MIN_SNR:.0f}x)",
        )
    if (s1 - s0) / fs < _MIN_BURST_S:
        raise DataError(
            path,
            what,
            f"has no burst: above a quarter of its peak for {(s1 - s0) / fs * 1e3:.0f} ms",
        )
    # the chapter's rule taken literally: last crossing of 95 % of the maximum before it
    e_max = env / peak
    below = np.flatnonzero(e_max[:k] < threshold)
    i = int(below[-1]) if below.size else 0
    literal = float(t[i] + (threshold - e_max[i]) / (e_max[i + 1] - e_max[i]) * (t[i + 1] - t[i]))
    # the rise fitted to the rectified signal over the burst and the 0.25 s before it
    j0 = max(s0 - int(round(0.25 * fs)), 0)
    tt, yy = t[j0 : s1 + 1], np.abs(xf[j0 : s1 + 1])
    onset, rise, r0, lvl = _fit_rise(tt, yy, float(t[s0]) - 0.2, float(t[k]))
    frac = (threshold * lvl - r0) / (lvl - r0) if lvl > r0 else 1.0
    ta = onset + min(max(frac, 0.0), 1.0) * rise
    resid = yy - _ramp(tt[None, :], np.array([[onset]]), np.array([[rise]]), r0, lvl)[0]
    quality = {
        "burst_to_rest_ratio": ratio,
        "burst_start_s": float(t[s0]),
        "burst_end_s": float(t[s1]),
        "rise_onset_s": onset,
        "rise_time_s": rise,
        "peak_to_level_ratio": peak / float(np.median(env[s0 : s1 + 1])),
        "fit_r2": 1.0 - float(np.var(resid) / np.var(yy)),
        "activation_time_95pct_of_maximum_s": literal,
    }
    e = env / (lvl if lvl > 0 else peak)
    return EmgAnalysis(ta, t, e, quality)
