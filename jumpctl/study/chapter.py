"""The chapter's three comparisons on one trial (§2.2.7), and the soleus correction they need.

1. **Measured against simulated height** — the chapter: measured 4.3 ± 1.1 % higher.
   ``measured_over_simulated_pct`` = 100 (h_measured / h_simulated − 1), the simulation at the
   EMG's activation instant.
2. **Activation knee angle against the optimal one** — the chapter: 6.4 ± 2.2° early.
   ``activation_before_optimum_deg`` = knee flexion at the EMG's activation minus the knee
   flexion at the best activation instant of the sweep at the subject's own stiffness (positive:
   activated earlier in the extension, at a more flexed knee).
3. **The soleus-corrected optimal height against the measured one** — the chapter: 1.6 ± 0.7 cm
   higher. The chapter corrects its soleus-less simulations "by adding the contribution of the
   m. soleus to the height" without saying how; here the contribution is measured with the
   project's soleus (:data:`jumpctl.model.human.SOLEUS`, a Hill torque generator at the ankle
   after activation) on the same model: :func:`soleus_correction` simulates the own stiffness's
   optimal activation instant (the sweep's refined one) with and without the soleus, and the
   corrected optimal height is the sweep's optimal height plus their difference.
   ``soleus_corrected_minus_measured_m`` = corrected − measured.

Each number is ``None`` where its inputs are missing, with the reason under
``not_available`` (never guessed).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from jumpctl.exceptions import JumpctlError
from jumpctl.model.human import SOLEUS
from jumpctl.model.link import Activation

__all__ = ["CHAPTER", "soleus_correction", "chapter_comparisons", "chapter_stage"]

#: The chapter's cohort values (mean, SD) of the three comparisons.
CHAPTER = {
    "measured_over_simulated_pct": (4.3, 1.12),
    "activation_before_optimum_deg": (6.4, 2.22),
    "soleus_corrected_minus_measured_m": (0.016, 0.0074),
}


def soleus_correction(sim: Any, task: str = "ankle") -> tuple[dict | None, str | None]:
    """The soleus's contribution at the own stiffness's optimal activation instant.

    Args:
        sim: The :class:`~jumpctl.study.lab.SimulationStage` (with the sweep).
        task: The soleus's task: ``"ankle"`` (the measured ankle marker's rise, the heel rise
            the chapter's tasks do not ask for) or ``"cog"`` (eq. 5).

    Returns:
        (the ``soleus_correction`` block, None) or (None, the reason it is not available).
    """
    from jumpctl.sim.human import simulate_human

    sub = sim.sweep
    if sub is None:
        return None, "needs the sweep (not run: --no-sweep)"
    t_opt = sub.get("own_refined_activation_time_s")
    h_opt = sub.get("own_refined_jump_height_m")
    if t_opt is None or h_opt is None:
        return None, "the sweep has no refined optimum at the own stiffness"
    cfg = replace(sim.base, activation=Activation(time_s=t_opt, knee_angle_rad=None))
    try:
        without = simulate_human(cfg, sim.leg).summary
        with_ = simulate_human(
            replace(cfg, soleus=SOLEUS, y_a_ref=sim.ankle_ref if task == "ankle" else None),
            sim.leg,
        ).summary
    except JumpctlError as exc:
        return None, f"the soleus simulation failed: {exc}"
    if without["jump_height_m"] is None or with_["jump_height_m"] is None:
        return None, "a soleus simulation did not take off"
    gain = with_["jump_height_m"] - without["jump_height_m"]
    sol = with_.get("soleus", {})
    return {
        "task": task,
        "activation_time_s": t_opt + sim.start_time_s,
        "optimal_jump_height_m": h_opt,
        "without_soleus_jump_height_m": without["jump_height_m"],
        "with_soleus_jump_height_m": with_["jump_height_m"],
        "soleus_contribution_m": gain,
        "soleus_work_J": sol.get("work_J"),
        "soleus_corrected_optimal_jump_height_m": h_opt + gain,
    }, None


def _pct(a: float | None, b: float | None) -> float | None:
    return None if a is None or b in (None, 0) else 100.0 * (a / b - 1.0)


def chapter_comparisons(summary: dict, na: dict) -> dict:
    """The ``chapter_comparisons`` block (module docstring), reasons from ``na``."""
    measured = summary["measured_jump_height_m"]
    corr = summary.get("soleus_correction")
    corrected = corr["soleus_corrected_optimal_jump_height_m"] if corr else None
    values = {
        "measured_over_simulated_pct": _pct(measured, summary.get("simulated_jump_height_m")),
        "activation_before_optimum_deg": summary.get("activation_knee_angle_before_optimum_deg"),
        "soleus_corrected_minus_measured_m": (
            corrected - measured if corrected is not None else None
        ),
    }
    reasons = {
        "measured_over_simulated_pct": na.get("simulated_jump_height_m"),
        "activation_before_optimum_deg": na.get("activation_knee_angle_before_optimum_deg")
        or (f"needs the sweep's optimum ({na['sweep']})" if "sweep" in na else None),
        "soleus_corrected_minus_measured_m": na.get("soleus_correction"),
    }
    return {
        k: {
            "value": v,
            "chapter_mean": CHAPTER[k][0],
            "chapter_sd": CHAPTER[k][1],
            "not_available": None if v is not None else (reasons[k] or "not available"),
        }
        for k, v in values.items()
    }


def chapter_stage(trial: Any, pa: Any, em: Any, sim: Any, opts: Any) -> tuple[dict, dict]:
    """The hand-over variants and the soleus correction of one jump.

    Args:
        trial: The :class:`~jumpctl.study.trial.Trial`.
        pa: The jump's :class:`~jumpctl.study.plate.PlateAnalysis`.
        em: The :class:`~jumpctl.study.emg.EmgAnalysis`, or None.
        sim: The :class:`~jumpctl.study.lab.SimulationStage`, or None (no ankle marker).
        opts: The :class:`~jumpctl.study.stages.AnalysisOptions`.

    Returns:
        (the ``handover_variants`` and ``soleus_correction`` blocks that could be made, the
        reasons of those that could not).
    """
    from jumpctl.study.handover import handover_stage, handover_summary

    blocks: dict = {}
    na: dict = {}
    if sim is None or sim.run is None:
        need = [w for w, ok in (("the ankle marker", sim is not None), ("the EMG", em)) if not ok]
        na["handover_variants"] = "needs " + " and ".join(need)
    elif not opts.handover_variants:
        na["handover_variants"] = "not run (--no-handover-variants)"
    else:
        angle = (
            None if trial.ankle_angle is not None else "needs the heel, toe, ankle, knee markers"
        )
        blocks["handover_variants"] = handover_summary(handover_stage(trial, pa, em, sim), angle)
    if sim is None:
        na["soleus_correction"] = "needs the ankle marker (the sweep)"
    else:
        corr, why = soleus_correction(sim, opts.soleus or "ankle")
        if corr is not None:
            blocks["soleus_correction"] = corr
        else:
            na["soleus_correction"] = why
    return blocks, na
