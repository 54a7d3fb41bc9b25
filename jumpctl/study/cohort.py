"""The analysis of a sweep's grid and the virtual cohort of Fig. 4.

:func:`optimise_grid` finds the best activation instant per stiffness (a parabolic peak on
the grid) and the best stiffness; :func:`cohort` draws virtual subjects from the chapter's
spread with their own tendon stiffness after Hof (1998).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from jumpctl.exceptions import ParameterError
from jumpctl.model.human import HumanDescription, HumanSubject

__all__ = [
    "HOF_ROTATIONAL_STIFFNESS_NM_PER_RAD",
    "optimise_grid",
    "own_stiffness_N_per_m",
    "cohort",
]

#: Hof (1998): series-elastic stiffness of the triceps surae, 250–400 N·m/rad at 100 N·m.
HOF_ROTATIONAL_STIFFNESS_NM_PER_RAD = (250.0, 400.0)


def _parabolic_peak(x: np.ndarray, y: np.ndarray, i: int) -> tuple[float, float]:
    """Vertex of the parabola through points i-1, i, i+1 (clipped to that bracket)."""
    if i <= 0 or i >= len(x) - 1:
        return float(x[i]), float(y[i])
    x0, x1, x2 = x[i - 1 : i + 2]
    y0, y1, y2 = y[i - 1 : i + 2]
    den = (x0 - x1) * (x0 - x2) * (x1 - x2)
    a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den
    b = (x2**2 * (y0 - y1) + x1**2 * (y2 - y0) + x0**2 * (y1 - y2)) / den
    if a >= 0:
        return float(x1), float(y1)
    xv = float(np.clip(-b / (2 * a), x0, x2))
    c = y1 - a * x1**2 - b * x1
    return xv, float(a * xv**2 + b * xv + c)


def optimise_grid(rows: Iterable[dict]) -> dict:
    """Optimal activation per stiffness and the optimal stiffness, for one subject's rows.

    Returns:
        ``per_stiffness`` (list of dicts: k, best activation time / knee angle / height,
        whether the best instant is interior), ``optimal_stiffness_N_per_m``,
        ``optimal_jump_height_m``, ``optimal_activation_time_s``, ``optimal_knee_angle_deg``,
        ``stiffness_optimum_interior``.
    """
    by_k: dict[float, list[dict]] = {}
    for r in rows:
        by_k.setdefault(float(r["k_at_N_per_m"]), []).append(r)
    per = []
    for k in sorted(by_k):
        rs = sorted(by_k[k], key=lambda r: r["activation_time_s"])
        t = np.array([r["activation_time_s"] for r in rs])
        h = np.array([r["jump_height_m"] for r in rs], float)
        knee = np.array([r["activation_knee_angle_deg"] for r in rs], float)
        if not np.any(np.isfinite(h)):
            per.append({"k_at_N_per_m": k, "best_jump_height_m": float("nan")})
            continue
        hh = np.where(np.isfinite(h), h, -np.inf)
        i = int(np.argmax(hh))
        ok = np.isfinite(h[max(i - 1, 0) : i + 2]).all()
        tb, hb = _parabolic_peak(t, hh, i) if ok else (float(t[i]), float(h[i]))
        good = np.isfinite(knee)
        kb = float(np.interp(tb, t[good], knee[good])) if good.any() else float("nan")
        per.append(
            {
                "k_at_N_per_m": k,
                "stiffness_N_per_m": rs[0]["stiffness_N_per_m"],
                "best_activation_time_s": tb,
                "best_knee_angle_deg": kb,
                "best_jump_height_m": hb,
                "activation_optimum_interior": 0 < i < len(t) - 1,
                "heights_m": h.tolist(),
                "activation_times_s": t.tolist(),
                "knee_angles_deg": knee.tolist(),
            }
        )
    ks = np.array([p["k_at_N_per_m"] for p in per])
    hs = np.array([p["best_jump_height_m"] for p in per], float)
    if not np.any(np.isfinite(hs)):
        raise ParameterError("sweep", "all cases", "no case took off")
    hh = np.where(np.isfinite(hs), hs, -np.inf)
    j = int(np.argmax(hh))
    lk, hb = _parabolic_peak(np.log(ks), hh, j)
    kopt = float(math.exp(lk))
    best = per[j]
    return {
        "per_stiffness": per,
        "optimal_stiffness_N_per_m": kopt,
        "optimal_jump_height_m": hb,
        "optimal_activation_time_s": best["best_activation_time_s"],
        "optimal_knee_angle_deg": best["best_knee_angle_deg"],
        "stiffness_optimum_interior": 0 < j < len(ks) - 1,
    }


def own_stiffness_N_per_m(subject: HumanSubject, rotational_Nm_per_rad: float) -> float:
    """k_AT (both legs) of a per-leg rotational triceps-surae stiffness [N·m/rad] (Hof 1998)."""
    r = HumanDescription.from_subject(subject).achilles_moment_arm_m
    return 2.0 * rotational_Nm_per_rad / r**2


def cohort(n: int, seed: int = 0) -> list[tuple[HumanSubject, float]]:
    """Virtual subjects from the chapter's spread and their own tendon stiffness.

    Stature ~ N(180.3, 6.56) cm and mass ~ N(77.1, 7.24) kg (§2.2.1; independent draws), male;
    own k_AT from a rotational stiffness drawn uniformly from Hof's (1998) 250–400 N·m/rad.

    Raises:
        ParameterError: ``n`` < 1.
    """
    if not (isinstance(n, int) and n >= 1):
        raise ParameterError("cohort", n, "must be an integer >= 1")
    rng = np.random.default_rng(seed)
    out = []
    lo, hi = HOF_ROTATIONAL_STIFFNESS_NM_PER_RAD
    for _ in range(n):
        h = float(np.clip(rng.normal(1.803, 0.0656), 1.6, 2.0))
        m = float(np.clip(rng.normal(77.1, 7.24), 55.0, 100.0))
        subj = HumanSubject(round(h, 4), round(m, 2), "male")
        out.append((subj, own_stiffness_N_per_m(subj, float(rng.uniform(lo, hi)))))
    return out
