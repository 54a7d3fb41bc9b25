"""Events of vertical jumps on force plates, after the countermovement-jump literature.

:func:`detect_jumps` finds every jump of a record (labs often record three in one file) and
analyses each (:class:`~jumpctl.study.plate.PlateAnalysis`). The steps, in order:

1. **Unloaded plate** (flight): the runs where the summed force stays near its lowest level
   for 0.1–1.2 s (a jump's flight; longer runs are the subject off the plate). Each plate's
   offset is its median over the flights' middle 80 % — one offset per plate, or a straight
   line through the flights' offsets when there are several (the plate's drift), else the
   flight's own slope when it is significant (> 3 standard errors). The plates are zeroed
   with it and summed.
2. **Take-off and landing**: the summed force crosses ``max(5 SD of the unloaded plate,
   10 N)`` (linear interpolation between samples); below-threshold runs separated by less than
   20 ms are one flight (spikes of noise closed).
3. **Body weight** (Street et al. 2001, J Appl Biomech 17:43; McMahon et al. 2018, Strength
   Cond J 40:96): the mean force of the quietest 1 s window (lowest SD; windows on a 10 ms
   step) between the previous landing (+0.5 s) and the take-off (−0.3 s) that carries a body
   (mean at least 200 N above the unloaded plate). m = W/g. A record whose quiet standing is
   shorter than 1 s is weighed over the quietest 0.5 s or 0.25 s instead, and says so
   (``weighing_window_s``, ``weighing_window_as_the_method_asks``); none of them quiet
   (SD over 2 % of W) is refused.
4. **Movement onset** (Owen et al. 2014, J Strength Cond Res 28:1552): the force departs from W
   by more than 5 SD of the weighing window; the departure that leads into the jump is found
   backwards from the take-off (out-of-band runs joined across in-band returns shorter than
   50 ms, so the quick crossing of W between unweighting and braking does not end it, while
   earlier sway, back in the band for longer, does not start it); the onset is that
   departure's first sample stepped back 30 ms, as the method says. The COG is integrated
   from 0.1 s before the onset with v = 0.
5. **Heights** (Linthorne 2001, Am J Phys 69:1198): by take-off velocity (impulse–momentum,
   trapezoids) v_to²/2g and by flight time g t_f²/8; their difference is reported and flags the
   trial (``heights_agree``: within 1 cm or 5 %).
6. **Phases** (McMahon et al. 2018): unweighting (onset → lowest COG velocity), braking (→ the
   velocity back to 0, the lowest COG), propulsion (→ take-off); a squat jump has no
   unweighting or braking (lowest velocity above −0.05 m/s). Peak force and the braking
   phase's mean rate of force development.

A record that cannot be analysed raises :class:`~jumpctl.exceptions.DataError` naming the
event, the threshold and the time window.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy import ndimage

from jumpctl.exceptions import DataError
from jumpctl.study.plate import PlateAnalysis

__all__ = ["detect_jumps", "flight_runs", "quietest_window"]

MIN_FLIGHT_S = 0.1
MAX_FLIGHT_S = 1.2
FLIGHT_GAP_S = 0.02
WEIGHING_S = 1.0
#: weighing windows tried in turn [s]: the method's 1 s, then shorter (``weighing_window_s``)
WEIGHING_FALLBACK_S = (WEIGHING_S, 0.5, 0.25)
ONSET_SD = 5.0
ONSET_STEP_BACK_S = 0.03
ONSET_RETURN_S = 0.05
MIN_THRESHOLD_N = 10.0
BODY_MIN_N = 200.0


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)


def _robust_sd(x: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(x - np.median(x)))) if x.size else 0.0


def _crossing(t: np.ndarray, x: np.ndarray, i: int, level: float) -> float:
    d = x[i + 1] - x[i]
    return float(t[i] if d == 0 else t[i] + (level - x[i]) / d * (t[i + 1] - t[i]))


def flight_runs(below: np.ndarray, dt: float, gap_s: float = FLIGHT_GAP_S) -> list[tuple[int, int]]:
    """Runs [start, end) of ``below``, joined across gaps shorter than ``gap_s``."""
    starts, ends = _runs(below)
    out: list[list[int]] = []
    for s, e in zip(starts.tolist(), ends.tolist(), strict=True):
        if out and (s - out[-1][1]) * dt < gap_s:
            out[-1][1] = e
        else:
            out.append([s, e])
    return [(a, b) for a, b in out]


def quietest_window(
    F: np.ndarray, dt: float, lo: int, hi: int, min_level: float, window_s: float = WEIGHING_S
) -> tuple[int, int] | None:
    """The quietest window: [start, end) of ``window_s`` in [lo, hi), lowest SD, mean >= min_level.

    Returns None if no window qualifies.
    """
    n = int(round(window_s / dt))
    if hi - lo < n:
        return None
    x = F[lo:hi]
    c1 = np.concatenate([[0.0], np.cumsum(x)])
    c2 = np.concatenate([[0.0], np.cumsum((x - x.mean()) ** 2)])
    c1c = np.concatenate([[0.0], np.cumsum(x - x.mean())])
    step = max(int(round(0.01 / dt)), 1)
    s = np.arange(0, len(x) - n + 1, step)
    mean = (c1[s + n] - c1[s]) / n
    m0 = (c1c[s + n] - c1c[s]) / n
    var = (c2[s + n] - c2[s]) / n - m0**2
    ok = mean >= min_level
    if not ok.any():
        return None
    k = int(np.argmin(np.where(ok, var, np.inf)))
    return lo + int(s[k]), lo + int(s[k]) + n


def _offsets(t, plates, flights, dt) -> tuple[list[np.ndarray], dict]:
    """Each plate's unloaded reading over time, from the flights (module docstring, step 1)."""
    mids = []
    for a, b in flights:
        trim = (b - a) // 10
        mids.append(np.arange(a + trim, b - trim))
    offs, info = [], {"offset_from": "flight", "drift_N_per_s": []}
    for p in plates:
        meds = np.array([np.median(p[m]) for m in mids])
        tm = np.array([t[m].mean() for m in mids])
        if len(flights) >= 2:
            slope, icpt = np.polyfit(tm, meds, 1)
            info["offset_from"] = f"{len(flights)} flights (linear)"
        else:
            m = mids[0]
            tf = t[m] - t[m].mean()
            coef = np.polyfit(tf, p[m], 1)
            resid = p[m] - np.polyval(coef, tf)
            se = float(np.std(resid)) / math.sqrt(max(float(np.sum(tf**2)), 1e-300))
            slope = float(coef[0]) if abs(coef[0]) > 3 * se else 0.0
            icpt = float(meds[0]) - slope * float(tm[0])
        offs.append(icpt + slope * t)
        info["drift_N_per_s"].append(float(slope))
    return offs, info


def _standing_drift(t, F, dt, flights, info) -> np.ndarray:
    """With one flight: the drift between quiet standing before it and after landing [N].

    The subject's load is the same standing before and after, so a difference between the two
    quiet levels is the plate's drift (applied only when the after-landing window is as quiet
    as the one before and within 10 % of it; with several flights their offsets already
    carry the drift).
    """
    zero = np.zeros_like(F)
    if len(flights) != 1:
        return zero
    a, b = flights[0]
    before = quietest_window(F, dt, 0, a - int(round(0.3 / dt)), BODY_MIN_N, 0.4)
    after = quietest_window(F, dt, b + int(round(0.5 / dt)), len(F), BODY_MIN_N, 0.4)
    if before is None or after is None:
        return zero
    fb, fa = F[before[0] : before[1]], F[after[0] : after[1]]
    if np.std(fa) > 3 * max(np.std(fb), 1.0) or abs(fa.mean() - fb.mean()) > 0.1 * fb.mean():
        return zero
    tb, ta = t[before[0] : before[1]].mean(), t[after[0] : after[1]].mean()
    rate = float((fa.mean() - fb.mean()) / (ta - tb))
    info["offset_from"] = "flight, drift from quiet standing before and after"
    info["standing_drift_N_per_s"] = rate
    return rate * (t - t[a:b].mean())


def _first_guess(path, F: np.ndarray, dt: float) -> tuple[float, float]:
    """Lowest level and the quiet standing level of the raw summed force [N]."""
    smooth = ndimage.uniform_filter1d(F, max(int(round(0.01 / dt)), 1))
    low = float(np.percentile(smooth, 0.5))
    high = float(np.percentile(smooth, 99.5))
    if high - low < BODY_MIN_N:
        raise DataError(
            path,
            "flight phase",
            f"none found in {0:.3f}-{len(F) * dt:.3f} s: the force never falls more than "
            f"{high - low:.0f} N below its highest level (a body weight is needed)",
        )
    q = quietest_window(F, dt, 0, len(F), low + BODY_MIN_N)
    if q is None:
        raise DataError(
            path,
            "quiet standing",
            f"none: no {WEIGHING_S:.1f} s window in {0:.3f}-{len(F) * dt:.3f} s carries a body "
            f"(mean at least {BODY_MIN_N:.0f} N above the lowest force, {low:.1f} N)",
        )
    return low, float(np.mean(F[q[0] : q[1]]))


def detect_jumps(
    path: str | Path,
    t: np.ndarray,
    plates: Sequence[np.ndarray],
    gravity_mps2: float = 9.81,
) -> list[PlateAnalysis]:
    """Every jump of a force-plate record, analysed (module docstring).

    Args:
        path: Names the record in errors.
        t: Uniform time [s].
        plates: Each plate's vertical force [N] (any offset; summed after zeroing).
        gravity_mps2: g [m/s²].

    Raises:
        DataError: no flight, no quiet standing before a take-off, no onset, an implausible
            mass; the message names the event, its threshold and the time window searched.
    """
    g = gravity_mps2
    t = np.asarray(t, float)
    plates = [np.asarray(p, float) for p in plates]
    dt = float(np.median(np.diff(t)))
    raw = np.sum(plates, axis=0)
    low, stand = _first_guess(path, raw, dt)
    smooth = ndimage.uniform_filter1d(raw, max(int(round(0.01 / dt)), 1))
    runs = flight_runs(smooth < low + 0.2 * (stand - low), dt)
    cand = [(a, b) for a, b in runs if MIN_FLIGHT_S <= (b - a) * dt <= MAX_FLIGHT_S]
    short = [(a, b) for a, b in runs if (b - a) * dt < MIN_FLIGHT_S]
    if not cand and short:
        a, b = max(short, key=lambda r: r[1] - r[0])
        raise DataError(
            path,
            "flight phase",
            f"the longest, at {t[a]:.3f} s, is only {(b - a) * dt * 1e3:.0f} ms long, need "
            f">= {MIN_FLIGHT_S * 1e3:.0f} ms",
        )
    if not cand:
        raise DataError(
            path,
            "flight phase",
            f"none found in {t[0]:.3f}-{t[-1]:.3f} s: the force never stays within 20 % of the "
            f"way from its lowest level ({low:.1f} N) to quiet standing ({stand:.1f} N) for "
            f"{MIN_FLIGHT_S * 1e3:.0f}-{MAX_FLIGHT_S * 1e3:.0f} ms",
        )
    offs, off_info = _offsets(t, plates, cand, dt)
    zeroed = [p - o for p, o in zip(plates, offs, strict=True)]
    F = np.sum(zeroed, axis=0)
    mid = np.concatenate([np.arange(a + (b - a) // 10, b - (b - a) // 10) for a, b in cand])
    sd_f = _robust_sd(F[mid])
    if sd_f > 0.05 * (stand - low):
        raise DataError(
            path,
            "flight phase",
            f"not flat: the unloaded plate's force varies by {sd_f:.0f} N (SD) in "
            f"{t[cand[0][0]]:.3f}-{t[cand[0][1] - 1]:.3f} s, over 5 % of the body weight",
        )
    F = F - _standing_drift(t, F, dt, cand, off_info)
    thr = max(5 * sd_f, MIN_THRESHOLD_N)
    flights = [
        (a, b) for a, b in flight_runs(F < thr, dt) if MIN_FLIGHT_S <= (b - a) * dt <= MAX_FLIGHT_S
    ]
    if not flights:
        raise DataError(
            path,
            "flight phase",
            f"none found in {t[0]:.3f}-{t[-1]:.3f} s: the zeroed force never stays below the "
            f"take-off threshold {thr:.1f} N (5 SD of the unloaded plate, at least "
            f"{MIN_THRESHOLD_N:.0f} N) for {MIN_FLIGHT_S * 1e3:.0f} ms",
        )
    out = []
    prev_land = 0
    common = {
        "flight_noise_sd_N": sd_f,
        "flight_threshold_N": thr,
        "plate_offsets_N": [float(np.median(o)) for o in offs],
        "n_plates": len(plates),
        **off_info,
    }
    for j, (a, b) in enumerate(flights):
        if a < 1 or b >= len(t):
            raise DataError(
                path,
                f"jump {j + 1}: landing" if a >= 1 else f"jump {j + 1}: take-off",
                f"not found: the unloaded run from {t[min(a, len(t) - 1)]:.3f} s (flight "
                f"threshold {thr:.1f} N) reaches the record's edge at "
                f"{t[0 if a < 1 else -1]:.3f} s",
            )
        out.append(_one_jump(path, t, F, dt, g, a, b, prev_land, thr, j, common))
        prev_land = b
    return out


def _one_jump(path, t, F, dt, g, a, b, prev_land, thr, j, common) -> PlateAnalysis:
    name = f"jump {j + 1} (take-off near {t[a]:.3f} s)"
    lo = prev_land + int(round(0.5 / dt)) if prev_land else 0
    hi = a - int(round(0.3 / dt))
    q = None
    for win in WEIGHING_FALLBACK_S:  # 1 s as the method asks; shorter only if the record is
        q = quietest_window(F, dt, lo, hi, thr + BODY_MIN_N, win)  # too short for it (flagged)
        if q is not None and np.std(F[q[0] : q[1]]) <= 0.02 * np.mean(F[q[0] : q[1]]):
            break
    if q is None:
        raise DataError(
            path,
            f"{name}: quiet standing",
            f"none: no {WEIGHING_S:.1f} s window carrying a body (mean above "
            f"{thr + BODY_MIN_N:.0f} N) in {t[min(lo, len(t) - 1)]:.3f}-{t[max(hi, 0)]:.3f} s",
        )
    k_q0, k_q1 = q
    W = float(np.mean(F[k_q0:k_q1]))
    sd_q = float(np.std(F[k_q0:k_q1]))
    if sd_q > 0.02 * W:
        raise DataError(
            path,
            f"{name}: quiet standing",
            f"none: the quietest {WEIGHING_S:.1f} s window ({t[k_q0]:.3f}-{t[k_q1 - 1]:.3f} s) "
            f"varies by {sd_q:.0f} N (SD), over 2 % of the body weight; the subject must stand "
            "still for a second before the jump",
        )
    m = W / g
    if not 20.0 <= m <= 250.0:
        raise DataError(path, f"{name}: body mass", f"{m:.1f} kg from the weighing is implausible")
    band = ONSET_SD * max(sd_q, 1e-9)
    outside = np.abs(F - W) > band
    ret = int(round(ONSET_RETURN_S / dt))
    k = a - 1
    while k > k_q1:
        if outside[k]:
            k -= 1
            continue
        i = k
        while i > k_q1 and not outside[i]:
            i -= 1
        if k - i >= ret or i <= k_q1:
            break
        k = i
    k_dep = k + 1
    if k_dep >= a - 1:
        raise DataError(
            path,
            f"{name}: movement onset",
            f"not found: the force does not leave W = {W:.1f} N +- {band:.1f} N (5 SD of the "
            f"weighing window {t[k_q0]:.3f}-{t[k_q1 - 1]:.3f} s) before the take-off",
        )
    k_on = max(k_dep - int(round(ONSET_STEP_BACK_S / dt)), k_q1)
    k0 = max(k_on - int(round(0.1 / dt)), 0)
    t_to = _crossing(t, F, a - 1, thr)
    t_land = _crossing(t, F, b - 1, thr)
    acc = (F[k0:a] - W) / m
    tt = t[k0:a]
    v = np.concatenate([[0.0], np.cumsum(0.5 * (acc[1:] + acc[:-1]) * np.diff(tt))])
    y = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(tt))])
    a_to = (thr - W) / m
    v_to = float(v[-1] + 0.5 * (acc[-1] + a_to) * (t_to - tt[-1]))
    y_to = float(y[-1] + 0.5 * (v[-1] + v_to) * (t_to - tt[-1]))
    h_imp = v_to**2 / (2 * g) if v_to > 0 else 0.0
    t_f = t_land - t_to
    h_ft = g * t_f**2 / 8
    k_vmin = int(np.argmin(v))
    squat = float(v[k_vmin]) > -0.05
    if squat:
        k_vmin = k_low = int(np.searchsorted(tt, t[k_on]))
    else:
        after = np.flatnonzero(v[k_vmin:] >= 0)
        k_low = k_vmin + int(after[0]) if after.size else len(v) - 1
    t_on = float(t[k_on])
    push = F[k_on:a]
    brk = (float(F[k0 + k_low]) - float(F[k0 + k_vmin])) / max(tt[k_low] - tt[k_vmin], dt)
    phases = {
        "quiet": float(t[k_q0]),
        "unweighting": t_on,
        "braking": float(tt[k_vmin]),
        "propulsion": float(tt[k_low]),
        "flight": t_to,
        "landing": t_land,
    }
    quality = {
        **common,
        "jump_index": j + 1,
        "jump_type": "squat" if squat else "countermovement",
        "standing_level_N": W,
        "unloaded_level_N": 0.0,
        "quiet_noise_sd_N": sd_q,
        "quiet_window_s": [float(t[k_q0]), float(t[k_q1 - 1])],
        "weighing_window_s": (k_q1 - k_q0) * dt,
        "weighing_window_as_the_method_asks": bool((k_q1 - k_q0) * dt >= WEIGHING_S - dt),
        "onset_band_N": band,
        "onset_departure_s": float(t[k_dep]),
        "peak_force_N": float(np.max(push)) if push.size else float("nan"),
        "braking_rfd_N_per_s": 0.0 if squat else brk,
        "unweighting_s": float(tt[k_vmin]) - t_on if not squat else 0.0,
        "braking_s": float(tt[k_low] - tt[k_vmin]),
        "propulsion_s": t_to - float(tt[k_low]),
        "height_difference_m": h_imp - h_ft,
        "heights_agree": bool(abs(h_imp - h_ft) <= max(0.01, 0.05 * h_ft)),
        "takeoff_com_rise_plausible": bool(-0.05 <= y_to <= 0.5),
    }
    return PlateAnalysis(
        m,
        t_to,
        t_land,
        t_on,
        tt,
        y,
        v,
        acc,
        y_to + h_imp,
        v_to,
        h_imp,
        h_ft,
        t_f,
        phases,
        quality,
    )
