"""The first stages of ``jumpctl analyze``: options, events, activation, subject model.

See :mod:`jumpctl.study.lab` for the row of stages; the read stage is
:mod:`jumpctl.study.trial`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from jumpctl.exceptions import ParameterError
from jumpctl.model.human import HumanDescription, HumanLink, HumanSubject
from jumpctl.model.link import series_stiffness
from jumpctl.model.muscle import MUSCLE_PARAMETER_SETS
from jumpctl.study.model_session import VIBRATION_INERTIA_KG_M2
from jumpctl.study.plate import PlateAnalysis
from jumpctl.study.trial import Trial

if TYPE_CHECKING:
    from jumpctl.study.emg import EmgAnalysis
    from jumpctl.study.vibration import VibrationAnalysis

__all__ = [
    "AnalysisOptions",
    "events_stage",
    "activation_stage",
    "SubjectModel",
    "subject_stage",
]


@dataclass(frozen=True)
class AnalysisOptions:
    """How the trial is simulated and swept (checked on construction).

    Attributes:
        k_ga_N_per_m: Gastrocnemius stiffness, both legs [N/m].
        spec: Sweep grid (default: around the subject's own stiffness and trajectory).
        emg_lowpass_Hz: Low-pass corner of the EMG envelope [Hz].
        n_stiffness: Stiffness values of the default grid.
        n_activation: Activation instants of the default grid.
        link_engagement: :data:`jumpctl.sim.human.LINK_ENGAGEMENTS`.
        link_law: :data:`jumpctl.model.link.LINK_LAWS`.
        toe_pivot: The model foot's virtual joint (:class:`~jumpctl.model.human.HumanSubject`).
        soleus: None, ``"cog"`` or ``"ankle"`` (the soleus's task; subject simulation only).
        gastrocnemius: ``"isometric"`` or ``"hill"``.
        soleus_fibre: With ``"hill"``: the soleus as a second fibre.
        muscle_parameters: :data:`jumpctl.model.muscle.MUSCLE_PARAMETER_SETS`.
        ankle_moment_decay_s: With ``"slack"``: the ankle moment's decay time constant [s].
        sweep: Run the timing × stiffness sweep (the optimum of the chapter's comparisons).
        handover_variants: Simulate every hand-over variant of the ankle moment and match each
            to the recording (:mod:`jumpctl.study.handover`).
    """

    k_ga_N_per_m: float = HumanLink().k_ga_N_per_m
    spec: Any = None
    emg_lowpass_Hz: float = 15.0
    n_stiffness: int = 9
    n_activation: int = 13
    link_engagement: str = "handover"
    link_law: str = "cable"
    toe_pivot: str = "mtp"
    soleus: str | None = None
    gastrocnemius: str = "isometric"
    soleus_fibre: bool = False
    muscle_parameters: str = "geyer-herr-2010"
    ankle_moment_decay_s: float | None = None
    sweep: bool = True
    handover_variants: bool = True

    def __post_init__(self) -> None:
        if self.soleus not in (None, "cog", "ankle"):
            raise ParameterError("soleus", self.soleus, "must be None, 'cog' or 'ankle'")
        if self.gastrocnemius not in ("isometric", "hill"):
            raise ParameterError(
                "gastrocnemius", self.gastrocnemius, "must be 'isometric' or 'hill'"
            )
        from jumpctl.sim.human import check_ankle_moment_decay, check_link_law

        check_link_law(self.link_law, self.gastrocnemius)
        check_ankle_moment_decay(
            self.ankle_moment_decay_s,
            True,
            self.link_engagement,
            self.gastrocnemius,
            self.soleus is not None,
        )
        if self.soleus_fibre and (self.gastrocnemius != "hill" or self.soleus is not None):
            raise ParameterError(
                "soleus_fibre", self.soleus_fibre, "needs gastrocnemius='hill' and no torque soleus"
            )
        if self.muscle_parameters not in MUSCLE_PARAMETER_SETS:
            raise ParameterError(
                "muscle_parameters",
                self.muscle_parameters,
                f"must be one of {tuple(MUSCLE_PARAMETER_SETS)}",
            )
        if self.muscle_parameters != "geyer-herr-2010" and self.gastrocnemius != "hill":
            raise ParameterError(
                "muscle_parameters", self.muscle_parameters, "needs gastrocnemius='hill'"
            )
        if not (math.isfinite(self.emg_lowpass_Hz) and 0 < self.emg_lowpass_Hz < 200):
            raise ParameterError("emg_lowpass_Hz", self.emg_lowpass_Hz, "must be in (0, 200) Hz")


def events_stage(trial: Trial, gravity_mps2: float = 9.81) -> list[PlateAnalysis]:
    """Every jump of the trial's plates (:func:`jumpctl.study.events.detect_jumps`).

    Raises:
        DataError: a record that cannot be analysed (the event, threshold and window named).
    """
    from jumpctl.study.events import detect_jumps

    return detect_jumps(trial.source, trial.t, trial.plates_N, gravity_mps2)


def activation_stage(
    trial: Trial, pa: PlateAnalysis, lowpass_Hz: float = 15.0
) -> EmgAnalysis | None:
    """The activation instant from the trial's EMG up to the take-off (None without EMG)."""
    from jumpctl.study.emg import analyze_emg_signal

    e = trial.emg
    if e is None:
        return None
    return analyze_emg_signal(
        e.source, e.t, e.x, until_s=pa.takeoff_time_s, lowpass_Hz=lowpass_Hz, what=e.label
    )


@dataclass(frozen=True)
class SubjectModel:
    """The subject stage's result: the scaled model and the link's properties.

    Attributes:
        subject: Stature and sex given, mass from the plate.
        k_ga_N_per_m: Gastrocnemius stiffness, both legs [N/m].
        k_at_N_per_m: Achilles-tendon stiffness, both legs [N/m].
        k_mtc_N_per_m: Their series stiffness [N/m].
        damping_N_s_per_m: Gastrocnemius damping, both legs [N·s/m].
        link_properties_from: Where k and b came from.
        vibration: The free-vibration analysis, if any.
    """

    subject: HumanSubject
    k_ga_N_per_m: float
    k_at_N_per_m: float
    k_mtc_N_per_m: float
    damping_N_s_per_m: float
    link_properties_from: str
    vibration: VibrationAnalysis | None = None

    @property
    def link(self) -> HumanLink:
        """The gastrocnemius–Achilles link."""
        return HumanLink(self.k_ga_N_per_m, self.k_at_N_per_m, self.damping_N_s_per_m)


def subject_stage(
    pa: PlateAnalysis,
    height_m: float,
    sex: str = "male",
    toe_pivot: str = "mtp",
    vibration: str | Path | None = None,
    vibration_inertia_kg_m2: float = VIBRATION_INERTIA_KG_M2,
    k_ga_N_per_m: float = HumanLink().k_ga_N_per_m,
) -> SubjectModel:
    """Scale the model to the plate's mass and the stature; measure or default the link.

    Raises:
        ParameterError: implausible stature, or a measured muscle–tendon stiffness not below
            the gastrocnemius stiffness.
    """
    from jumpctl.study.vibration import analyze_vibration

    subject = HumanSubject(height_m, round(pa.body_mass_kg, 3), sex, toe_pivot)
    if vibration is not None:
        r = HumanDescription.from_subject(subject).achilles_moment_arm_m
        vib = analyze_vibration(vibration, vibration_inertia_kg_m2, r)
        k_mtc, b = 2 * vib.stiffness_N_per_m, 2 * vib.damping_N_s_per_m
        if k_mtc >= k_ga_N_per_m:
            raise ParameterError(
                "k_ga_N_per_m",
                k_ga_N_per_m,
                f"must exceed the measured muscle-tendon stiffness {k_mtc:.4g} N/m (both legs)",
            )
        k_at = 1.0 / (1.0 / k_mtc - 1.0 / k_ga_N_per_m)
        return SubjectModel(
            subject, k_ga_N_per_m, k_at, k_mtc, b, f"free vibration ({Path(vibration).name})", vib
        )
    link0 = HumanLink(k_ga_N_per_m=k_ga_N_per_m)
    k_at, b = link0.k_at_N_per_m, link0.damping_N_s_per_m
    return SubjectModel(
        subject,
        k_ga_N_per_m,
        k_at,
        series_stiffness(k_ga_N_per_m, k_at),
        b,
        "default (Hof 1998; no --vibration)",
    )
