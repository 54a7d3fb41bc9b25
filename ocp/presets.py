"""Problems by model kind: the robot or a human subject, as the CLI's ``solve`` and ``land`` ask.

What differs between the kinds lives here, not in the CLI: the actuators (the robot's motors,
or a subject's torque generators with optional caps), the URDF, the default link stiffness
bounds and damping, the multistart's stiffness guesses and the phase layouts to try.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from jumpctl.ocp.jump import STIFFNESS_BOUNDS_N_PER_M, JumpOcpSettings
from jumpctl.ocp.landing import LandingSettings

from jumpctl.exceptions import ParameterError
from jumpctl.model.actuators import ActuatorSet, default_actuators, torque_limited
from jumpctl.model.leg import LegModel
from jumpctl.model.link import LinkParams

__all__ = [
    "MODEL_KINDS",
    "STIFFNESS_GUESSES_N_PER_M",
    "JumpSetup",
    "jump_setup",
    "default_layouts",
    "landing_setup",
]

#: CLI model name → the ``model`` label of ``summary.json``.
MODEL_KINDS = {"robot": "biarticular_leg", "human": "human"}
#: Initial stiffnesses of the multistart per model kind [N/m]. The robot's second, stiffer
#: seed is the chapter's own link jump (10 000 N/m at its activation instant, a start of its
#: own: :mod:`jumpctl.ocp.guesses`); with (2000, 20000) as well the default and the 3 N·m
#: ankle reached the same optima (0.5451 m without the link chosen; 0.3695 m, toe) from 11
#: and 10 starts instead of 7 and 6. The controller cannot jump the human, so it keeps two.
STIFFNESS_GUESSES_N_PER_M = {"biarticular_leg": (2000.0,), "human": (3e5, 1e6)}


@dataclass(frozen=True)
class JumpSetup:
    """Everything a solve of one model needs.

    Attributes:
        settings: The problem's settings (layout: the first of ``layouts``).
        layouts: Phase layouts the multistart tries.
        stiffness_guesses_N_per_m: Initial stiffnesses of the multistart [N/m].
        leg: The leg model (armature of the actuators).
    """

    settings: JumpOcpSettings
    layouts: tuple[str, ...]
    stiffness_guesses_N_per_m: tuple[float, ...]
    leg: LegModel


def default_layouts(
    link: bool, stiffness_N_per_m: float | None, activation_time_s: float | None
) -> tuple[str, ...]:
    """Layouts worth trying for the link options.

    Without the link only ``no_link``; with a fixed stiffness or activation instant the two
    link layouts; otherwise all three.

    Raises:
        ParameterError: no link but a stiffness or an activation instant.
    """
    if not link:
        if stiffness_N_per_m is not None or activation_time_s is not None:
            raise ParameterError(
                "--no-link", True, "cannot be combined with --stiffness or --activation-time"
            )
        return ("no_link",)
    if stiffness_N_per_m is None and activation_time_s is None:
        return ("no_link", "flat", "toe")
    return ("flat", "toe")


def _human_actuators(subject, torque_limit_Nm, ankle_torque_limit_Nm, ankle_motor: bool):
    from jumpctl.model.human import human_actuators

    acts = human_actuators(subject)
    for name in ("ankle", "knee", "hip"):
        cap = ankle_torque_limit_Nm if name == "ankle" else None
        cap = cap if cap is not None else torque_limit_Nm
        if cap is not None:
            acts = acts.with_joint(name, torque_limited(acts.joints[name], cap, "--torque-limit"))
    if not ankle_motor:
        acts = acts.with_joint("ankle", None)
    return acts


def jump_setup(
    model: str = "robot",
    *,
    subject=None,
    nodes: int = 15,
    transcription: str = "collocation",
    link: bool = True,
    stiffness_N_per_m: float | None = None,
    stiffness_bounds_N_per_m: tuple[float | None, float | None] = (None, None),
    damping_N_s_per_m: float | None = None,
    activation_time_s: float | None = None,
    layouts: tuple[str, ...] | None = None,
    free_squat_knee_range_rad: tuple[float, float] | None = None,
    torque_limit_Nm: float | None = None,
    ankle_torque_limit_Nm: float | None = None,
    ankle_motor: bool = True,
    supply_voltage_V: float | None = None,
    friction_coefficient: float = 0.8,
    max_iter: int = 1000,
    torque_rate_weight: float | None = None,
    constraints: dict | None = None,
) -> JumpSetup:
    """The optimal-jump problem of a model kind (``jumpctl solve``).

    Args:
        model: ``"robot"`` or ``"human"``.
        subject: The :class:`~jumpctl.model.human.HumanSubject` (human only; default the
            chapter's mean subject).
        nodes: Intervals per phase.
        transcription: ``"collocation"`` or ``"shooting"``.
        link: Whether the link may be used.
        stiffness_N_per_m: Fixed link stiffness [N/m] (None: free).
        stiffness_bounds_N_per_m: (min, max) of a free stiffness [N/m]; None: the model's
            default (:data:`~jumpctl.ocp.jump.STIFFNESS_BOUNDS_N_PER_M`).
        damping_N_s_per_m: Link damping [N·s/m]; None: the model's (robot
            :class:`~jumpctl.model.link.LinkParams`, human
            :class:`~jumpctl.model.human.HumanLink`).
        activation_time_s: Fixed activation instant [s] (None: free).
        layouts: Layouts to try (None: :func:`default_layouts`).
        free_squat_knee_range_rad: Knee range of a free squat posture [rad] (None: fixed).
        torque_limit_Nm: Cap of every joint torque [N·m].
        ankle_torque_limit_Nm: Cap of the ankle torque [N·m].
        ankle_motor: Whether the ankle has an actuator.
        supply_voltage_V: Motor supply voltage [V] (robot only).
        friction_coefficient: μ.
        max_iter: IPOPT iterations per start.
        torque_rate_weight: :attr:`~jumpctl.ocp.jump.JumpOcpSettings.torque_rate_weight` [m]
            (None: its default).
        constraints: Further :class:`~jumpctl.ocp.jump.JumpOcpSettings` fields, the
            modelling choices (``flight``, ``max_angular_momentum``,
            ``trunk_pitch_range_rad``, ``cop_margin_m``, ...).

    Raises:
        ParameterError: a bad combination (e.g. a supply voltage for a human, fewer than 3
            nodes, no link with a stiffness).
    """
    if model not in MODEL_KINDS:
        raise ParameterError("--model", model, f"must be one of {sorted(MODEL_KINDS)}")
    kind = MODEL_KINDS[model]
    if nodes < 3:
        raise ParameterError("--nodes", nodes, "must be >= 3")
    urdf_path = None
    if kind == "human":
        from jumpctl.model.human import HumanLink, HumanSubject
        from jumpctl.sim.human import human_leg

        if supply_voltage_V is not None:
            raise ParameterError("--supply-voltage", supply_voltage_V, "has no meaning for a human")
        subject = subject if subject is not None else HumanSubject()
        urdf_path = str(human_leg(subject).urdf_path)
        acts = _human_actuators(subject, torque_limit_Nm, ankle_torque_limit_Nm, ankle_motor)
        default_damping = HumanLink().damping_N_s_per_m
    else:
        acts = default_actuators(
            torque_limit_Nm=torque_limit_Nm,
            supply_voltage_V=supply_voltage_V,
            ankle_torque_limit_Nm=None if not ankle_motor else ankle_torque_limit_Nm,
            ankle_motor=ankle_motor,
        )
        default_damping = LinkParams().damping_N_s_per_m
    k_lo, k_hi = stiffness_bounds_N_per_m
    d_lo, d_hi = STIFFNESS_BOUNDS_N_PER_M[kind]
    damping = default_damping if damping_N_s_per_m is None else damping_N_s_per_m
    chosen = default_layouts(link, stiffness_N_per_m, activation_time_s)
    if layouts:
        chosen = tuple(layouts)
    settings = JumpOcpSettings(
        layout=chosen[0],
        nodes=nodes,
        transcription=transcription,
        stiffness_N_per_m=stiffness_N_per_m,
        stiffness_bounds_N_per_m=(d_lo if k_lo is None else k_lo, d_hi if k_hi is None else k_hi),
        damping_N_s_per_m=damping,
        urdf_path=urdf_path,
        model=kind,
        free_squat_knee_range_rad=free_squat_knee_range_rad,
        activation_time_s=activation_time_s if chosen[0] != "no_link" else None,
        actuators=acts,
        friction_coefficient=friction_coefficient,
        max_iter=max_iter,
        **({} if torque_rate_weight is None else {"torque_rate_weight": torque_rate_weight}),
        **(constraints or {}),
    )
    leg = LegModel(urdf_path, armature_kg_m2=acts.armature())
    return JumpSetup(settings, chosen, STIFFNESS_GUESSES_N_PER_M[kind], leg)


def landing_setup(
    source: tuple[dict, str | Path] | None = None,
    *,
    torque_limit_Nm: float | None = None,
    supply_voltage_V: float | None = None,
    friction_coefficient: float = 0.8,
    objective: str = "peak_force",
    impact_duration_s: float = 0.01,
    max_iter: int = 1000,
) -> tuple[LandingSettings, LegModel, Path | None]:
    """The optimal-landing problem of a jump (``jumpctl land``).

    Args:
        source: (summary, directory) of the result to land, or None (the robot's simulated
            jump). A human result brings its own URDF and torque generators.
        torque_limit_Nm: Cap of every motor torque [N·m] (robot only).
        supply_voltage_V: Motor supply voltage [V] (robot only).
        friction_coefficient: μ.
        objective: ``"peak_force"`` or ``"effort"``.
        impact_duration_s: Rating time of a rigid impact [s].
        max_iter: IPOPT iterations.

    Returns:
        (settings, leg, urdf): urdf is the human's URDF (None for the robot).

    Raises:
        ParameterError: motor options for a human result, a human result without its URDF,
            or a result of another model.
    """
    acts: ActuatorSet = default_actuators(
        torque_limit_Nm=torque_limit_Nm, supply_voltage_V=supply_voltage_V
    )
    urdf = None
    if source is not None:
        summary, directory = source
        model = summary.get("model")
        if model == "human":
            from jumpctl.model.human import torque_generators_from_summary

            if torque_limit_Nm is not None or supply_voltage_V is not None:
                raise ParameterError(
                    "--torque-limit/--supply-voltage",
                    "given",
                    "apply to the robot's motors; a human result brings its own torque generators",
                )
            acts = torque_generators_from_summary(summary)
            urdf = Path(directory) / "human.urdf"
            if not urdf.is_file():
                raise ParameterError("--from", str(directory), "has no human.urdf")
        elif model != "biarticular_leg":
            raise ParameterError("--from", str(directory), f"is a '{model}' result")
    settings = LandingSettings(
        actuators=acts,
        friction_coefficient=friction_coefficient,
        objective=objective,
        impact_duration_s=impact_duration_s,
        max_iter=max_iter,
        urdf_path=str(urdf) if urdf else None,
    )
    leg = LegModel(str(urdf) if urdf else None, armature_kg_m2=acts.armature())
    return settings, leg, urdf
