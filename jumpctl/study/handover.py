"""How the ankle moment hands over to the link at activation, measured on a trial.

The simulated height depends on what happens to the ankle moment the motion controller was
producing when the link is activated (README, "The human jump"): the link takes it over
pre-stretched (``handover``, the default), it stops at once and the link engages slack
(``slack``, the chapter's eq. 1 as written), or it decays with a time constant while the link
engages slack (``slack`` with ``ankle_moment_decay_s``). :func:`handover_stage` simulates the
trial once per variant of :data:`HANDOVER_VARIANTS` and measures, over the push-off (from the
EMG's activation instant to the measured take-off), how well each reproduces the recording:

* **COM** — the RMS difference between the simulated and the measured rise of the body's
  centre of mass (the plate's double integral, eq. 15), both from their values at the
  simulation's start [m];
* **ankle angle** — the RMS difference between the simulated ankle plantarflexion and the one
  from markers (:func:`jumpctl.study.trial.ankle_angle_from_markers`), both as changes from
  their values at the activation instant [deg]: the markers' foot line (heel → toe) and the
  model's foot differ by a constant angle, which the change removes.

The best variant is the one with the lowest score, the sum over the measures available of each
RMS over the smallest RMS of that measure among the variants (1 per measure for a variant best
in all). The variants are the chapter's model — isometric gastrocnemius, no soleus — whatever
the trial's own simulation uses, since a decaying ankle moment is defined for it only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from jumpctl.exceptions import JumpctlError
from jumpctl.model.link import Activation

__all__ = [
    "HANDOVER_VARIANTS",
    "HandoverVariant",
    "VariantMatch",
    "push_off_rms",
    "handover_stage",
    "handover_summary",
]


@dataclass(frozen=True)
class HandoverVariant:
    """One way the ankle moment hands over to the link.

    Attributes:
        name: Its label in ``summary.json`` and the cohort table.
        link_engagement: ``"handover"`` or ``"slack"``.
        ankle_moment_decay_s: With ``"slack"``: the ankle moment's decay time constant [s]
            (None: it stops at once).
    """

    name: str
    link_engagement: str
    ankle_moment_decay_s: float | None = None


#: The variants measured on every trial with EMG and the ankle marker.
HANDOVER_VARIANTS: tuple[HandoverVariant, ...] = (
    HandoverVariant("handover", "handover"),
    HandoverVariant("slack", "slack"),
    *(HandoverVariant(f"slack_decay_{tau:g}s", "slack", tau) for tau in (0.01, 0.02, 0.04, 0.06)),
)


@dataclass(frozen=True)
class VariantMatch:
    """One variant's simulation against the recording.

    Attributes:
        variant: The variant.
        jump_height_m: Simulated rise of the COG above its start at the apex [m] (None: failed).
        com_rms_m: RMS of simulated minus measured COM rise over the push-off [m].
        ankle_angle_rms_deg: RMS of the ankle angles' changes since activation [deg] (None
            without the angle markers).
        push_off_s: The window compared, on the recording's clock [s].
        error: Why the simulation failed, or None.
    """

    variant: HandoverVariant
    jump_height_m: float | None
    com_rms_m: float | None
    ankle_angle_rms_deg: float | None
    push_off_s: tuple[float, float]
    error: str | None = None


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def push_off_rms(
    t_sim_s: np.ndarray,
    com_z_sim_m: np.ndarray,
    ankle_pf_sim_rad: np.ndarray,
    start_time_s: float,
    t_meas_s: np.ndarray,
    com_rise_meas_m: np.ndarray,
    window_s: tuple[float, float],
    t_angle_s: np.ndarray | None = None,
    ankle_pf_meas_rad: np.ndarray | None = None,
    n: int = 200,
) -> tuple[float, float | None]:
    """RMS differences of COM rise and ankle angle over ``window_s`` (module docstring).

    Args:
        t_sim_s: Simulation time, from its start [s].
        com_z_sim_m: Simulated COM height [m].
        ankle_pf_sim_rad: Simulated ankle plantarflexion [rad].
        start_time_s: The simulation's start on the recording's clock [s].
        t_meas_s: The plate's clock [s].
        com_rise_meas_m: Measured COM rise above quiet standing [m].
        window_s: [activation, take-off] on the recording's clock [s].
        t_angle_s: The markers' clock [s] (None: no ankle angle).
        ankle_pf_meas_rad: Ankle plantarflexion from markers [rad] (NaN in gaps).
        n: Samples of the window.

    Returns:
        (COM RMS [m], ankle-angle RMS [deg] or None).
    """
    t0, t1 = window_s
    t1 = min(t1, start_time_s + float(t_sim_s[-1]))
    tw = np.linspace(t0, t1, n)
    sim_z = np.interp(tw - start_time_s, t_sim_s, com_z_sim_m) - com_z_sim_m[0]
    meas_z = np.interp(tw, t_meas_s, com_rise_meas_m) - np.interp(
        start_time_s, t_meas_s, com_rise_meas_m
    )
    com = _rms(sim_z - meas_z)
    if t_angle_s is None or ankle_pf_meas_rad is None:
        return com, None
    ok = np.isfinite(ankle_pf_meas_rad)
    if ok.sum() < 2:
        return com, None
    meas_a = np.interp(tw, t_angle_s[ok], ankle_pf_meas_rad[ok])
    sim_a = np.interp(tw - start_time_s, t_sim_s, ankle_pf_sim_rad)
    d = (sim_a - sim_a[0]) - (meas_a - meas_a[0])
    return com, math.degrees(_rms(d))


def handover_stage(
    trial: Any,
    pa: Any,
    em: Any,
    sim: Any,
    variants: tuple[HandoverVariant, ...] = HANDOVER_VARIANTS,
) -> list[VariantMatch]:
    """Simulate the trial once per variant and match each to the recording.

    Args:
        trial: The :class:`~jumpctl.study.trial.Trial` (its ankle angle, if any).
        pa: The jump's :class:`~jumpctl.study.plate.PlateAnalysis`.
        em: The :class:`~jumpctl.study.emg.EmgAnalysis` (the activation instant).
        sim: The :class:`~jumpctl.study.lab.SimulationStage` (model, reference, clock).
        variants: The variants to run.

    Returns:
        One :class:`VariantMatch` per variant; a failed simulation has its ``error``.
    """
    from jumpctl.sim.human import simulate_human

    t0 = sim.start_time_s
    t_act = em.activation_time_s
    window = (t_act, pa.takeoff_time_s)
    act = Activation(time_s=max(t_act - t0, 0.0), knee_angle_rad=None)
    ang = trial.ankle_angle
    out = []
    for v in variants:
        cfg = replace(
            sim.base,
            activation=act,
            link_engagement=v.link_engagement,
            ankle_moment_decay_s=v.ankle_moment_decay_s,
        )
        try:
            res = simulate_human(cfg, sim.leg)
        except JumpctlError as exc:
            out.append(VariantMatch(v, None, None, None, window, str(exc)))
            continue
        a = res.arrays
        com, angle = push_off_rms(
            a["t"],
            a["com_position"][:, 1],
            -a["q"][:, 3],
            t0,
            pa.t,
            pa.com_rise_m,
            window,
            ang.t if ang is not None else None,
            ang.x if ang is not None else None,
        )
        h = res.summary["jump_height_m"]
        out.append(VariantMatch(v, h, com, angle, window))
    return out


def handover_summary(matches: list[VariantMatch], angle_reason: str | None = None) -> dict:
    """The ``handover_variants`` block of ``summary.json`` (JSON-ready).

    Args:
        matches: :func:`handover_stage`'s result.
        angle_reason: Why the ankle angle is not compared (None when it is).
    """
    ok = [m for m in matches if m.error is None]
    best_com = min((m.com_rms_m for m in ok), default=None)
    angles = [m.ankle_angle_rms_deg for m in ok if m.ankle_angle_rms_deg is not None]
    best_angle = min(angles, default=None)

    def score(m: VariantMatch) -> float:
        s = m.com_rms_m / best_com if best_com else 1.0
        if best_angle is not None and m.ankle_angle_rms_deg is not None:
            s += m.ankle_angle_rms_deg / best_angle if best_angle > 0 else 1.0
        return s

    rows = {
        m.variant.name: {
            "link_engagement": m.variant.link_engagement,
            "ankle_moment_decay_s": m.variant.ankle_moment_decay_s,
            "simulated_jump_height_m": m.jump_height_m,
            "com_rms_m": m.com_rms_m,
            "ankle_angle_rms_deg": m.ankle_angle_rms_deg,
            "score": score(m) if m.error is None else None,
            "error": m.error,
        }
        for m in matches
    }
    best = min(ok, key=score) if ok else None
    by_com = min(ok, key=lambda m: m.com_rms_m) if ok else None
    by_angle = (
        min(
            (m for m in ok if m.ankle_angle_rms_deg is not None),
            key=lambda m: m.ankle_angle_rms_deg,
        )
        if angles
        else None
    )
    return {
        "push_off_s": list(matches[0].push_off_s) if matches else None,
        "variants": rows,
        "best_variant": best.variant.name if best else None,
        "best_by_com": by_com.variant.name if by_com else None,
        "best_by_ankle_angle": by_angle.variant.name if by_angle else None,
        "best_variant_jump_height_m": best.jump_height_m if best else None,
        # whether the COM and the ankle angle point at the same variant
        "measures_agree": (by_com is by_angle) if by_angle is not None else None,
        "ankle_angle_not_compared": angle_reason,
    }
