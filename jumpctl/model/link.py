"""The biarticular link: a tension-only spring–damper between insertions B (heel) and C (thigh).

Eq. (1) of the chapter gives the link force from the stretch of BC relative to its length at the
activation instant. We use its scalar form along the line BC (the chapter writes it with vectors):

    T = k (L − L0) + b L̇,    T ← max(T, 0),    T = 0 if L ≤ L0 or the link is disabled,

with L = |BC|, L0 = |BC| at activation, k the series stiffness [N/m] and b the damping [N·s/m].
The link is a wire: it cannot push, and a slack wire carries no damping force either. It engages
at its :class:`Activation` instant (a time, or a knee angle).
The force acts on B towards C and on C towards B; its generalised force in any contact model is

    Q = J_Bᵀ f_B + J_Cᵀ f_C = −T (∂L/∂q)ᵀ,

which at the ankle and knee equals eqs. (2)–(3) (tested). The chapter's vector form with the
torques as norms is :func:`chapter_link_state` (``--link-law chapter``), for comparison: it is
this law when BC₀ is BC shortened along itself, and otherwise not the action of any force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from jumpctl.exceptions import ParameterError

__all__ = [
    "Activation",
    "LINK_LAWS",
    "chapter_link_state",
    "link_kinematics",
    "LinkParams",
    "LinkState",
    "link_state",
    "link_tension_N",
    "series_stiffness",
]


@dataclass(frozen=True)
class LinkParams:
    """Mechanical parameters of the link.

    Attributes:
        stiffness_N_per_m: Series stiffness k > 0 [N/m] (spring, or muscle and tendon in series).
        damping_N_s_per_m: Damping b ≥ 0 [N·s/m].
    """

    stiffness_N_per_m: float = 10000.0
    damping_N_s_per_m: float = 20.0

    def __post_init__(self) -> None:
        k, b = self.stiffness_N_per_m, self.damping_N_s_per_m
        if not (isinstance(k, (int, float)) and math.isfinite(k) and k > 0):
            raise ParameterError("stiffness_N_per_m", k, "must be a finite number > 0")
        if not (isinstance(b, (int, float)) and math.isfinite(b) and b >= 0):
            raise ParameterError("damping_N_s_per_m", b, "must be a finite number >= 0")


def series_stiffness(*stiffnesses_N_per_m: float) -> float:
    """Stiffness of springs in series (e.g. gastrocnemius k_GA and Achilles tendon k_AT) [N/m]."""
    for i, k in enumerate(stiffnesses_N_per_m):
        if not (math.isfinite(k) and k > 0):
            raise ParameterError(f"stiffness[{i}]", k, "must be a finite number > 0")
    return 1.0 / sum(1.0 / k for k in stiffnesses_N_per_m)


@dataclass(frozen=True)
class LinkState:
    """Geometry and force of the link at one state.

    Attributes:
        length_m: L = |BC| [m].
        rate_m_per_s: L̇ [m/s].
        tension_N: T ≥ 0 [N].
        length_jacobian: ∂L/∂q (row, size nv).
        generalized_force: Q = −T ∂L/∂q (size nv) [N·m or N].
        b_world: Position of B in the world (3-D) [m].
        c_world: Position of C in the world (3-D) [m].
    """

    length_m: float
    rate_m_per_s: float
    tension_N: float
    length_jacobian: np.ndarray
    generalized_force: np.ndarray
    b_world: np.ndarray
    c_world: np.ndarray


def link_tension_N(
    params: LinkParams | None, rest_length_m: float | None, length_m: float, rate_m_per_s: float
) -> float:
    """Tension T ≥ 0 of eq. (1) [N] (0 when disabled, not engaged or slack)."""
    if params is None or rest_length_m is None or not length_m > rest_length_m:
        return 0.0
    return max(
        0.0,
        params.stiffness_N_per_m * (length_m - rest_length_m)
        + params.damping_N_s_per_m * rate_m_per_s,
    )


def link_state(
    model: pin.Model,
    data: pin.Data,
    frame_b: int,
    frame_c: int,
    q: np.ndarray,
    v: np.ndarray,
    params: LinkParams | None,
    rest_length_m: float | None,
) -> LinkState:
    """Evaluate the link at (q, v).

    Args:
        model: Any of the leg's contact models.
        data: Its data (kinematics are overwritten).
        frame_b: Frame id of insertion B.
        frame_c: Frame id of insertion C.
        q: Configuration.
        v: Velocity.
        params: Link parameters, or None for a disabled link (zero force).
        rest_length_m: L0 [m], or None before activation (zero force).
    """
    length, rate, dL, b, c = link_kinematics(model, data, (frame_b, frame_c), q, v)
    tension = link_tension_N(params, rest_length_m, length, rate)
    return LinkState(length, rate, tension, dL, -tension * dL, b, c)


def _insertions(model: pin.Model, data: pin.Data, frames: tuple[int, int], q: np.ndarray):
    """B and C in the world [m] and their translation Jacobians (joint placements updated)."""
    frame_b, frame_c = frames
    pin.computeJointJacobians(model, data, q)
    b = pin.updateFramePlacement(model, data, frame_b).translation.copy()
    c = pin.updateFramePlacement(model, data, frame_c).translation.copy()
    Jb = pin.getFrameJacobian(model, data, frame_b, pin.LOCAL_WORLD_ALIGNED)[:3]
    Jc = pin.getFrameJacobian(model, data, frame_c, pin.LOCAL_WORLD_ALIGNED)[:3]
    return b, c, Jb, Jc


def link_kinematics(
    model: pin.Model, data: pin.Data, frames: tuple[int, int], q: np.ndarray, v: np.ndarray
) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray]:
    """L [m], L̇ [m/s], ∂L/∂q, and B and C in the world [m] at (q, v) (see :func:`link_state`).

    ``frames`` are the frame ids of insertions B and C.

    The two insertion frames are placed one by one (``updateFramePlacement``) rather than every
    frame of the model, and |BC| is ``sqrt(d·d)`` (what ``np.linalg.norm`` computes): the same
    numbers as placing all frames, with fewer calls per RK4 stage.
    """
    b, c, Jb, Jc = _insertions(model, data, frames, q)
    d = c - b
    length = math.sqrt(d.dot(d))
    u = d / length
    dL = u @ (Jc - Jb)
    return length, float(dL @ v), dL, b, c


#: The link's force law: ``"cable"`` (the module's tension-only spring–damper along BC) or
#: ``"chapter"`` (eqs. 1–3 as the chapter writes them, :func:`chapter_link_state`).
LINK_LAWS: tuple[str, ...] = ("cable", "chapter")


def chapter_link_state(
    model: pin.Model,
    data: pin.Data,
    frames: tuple[int, int],
    joints: tuple[int, int],
    q: np.ndarray,
    v: np.ndarray,
    params: LinkParams,
    bc0_world: np.ndarray,
) -> LinkState:
    """Eqs. (1)–(3) as the chapter writes them: a force vector, the joint torques as norms.

    f = k (BC − BC₀) + b d(BC)/dt with BC and BC₀ vectors (BC₀ the vector at activation, in the
    world), Q_ankle = −‖r_B × f‖ and Q_knee = ‖r_C × f‖ (r_B from the ankle to B, r_C from the
    knee to C), nothing on the other coordinates. The damping has the sign that resists the
    stretch (eq. 1's minus sign is that of a force read at the other insertion; with the norms
    of eqs. 2–3 the overall sign is lost). For a pure stretch along BC (BC₀ parallel to BC,
    shorter) this is the cable's −T ∂L/∂q at both joints (tested); otherwise it is not the
    action of any force: the torques never change sign, a shortened link still plantarflexes
    the ankle and flexes the knee, and its work is not the change of an elastic energy.

    Args:
        model: A contact model of the leg.
        data: Its data (kinematics are overwritten).
        frames: Frame ids of insertions B and C.
        joints: Joint ids of the ankle and the knee.
        q: Configuration.
        v: Velocity.
        params: Stiffness and damping.
        bc0_world: BC₀, the vector from B to C at activation (x, y, z) [m].

    Returns:
        The state; ``tension_N`` is ‖f‖ and ``length_jacobian`` the cable's ∂|BC|/∂q.
    """
    b, c, Jb, Jc = _insertions(model, data, frames, q)
    d = c - b
    length = math.sqrt(d.dot(d))
    dL = (d / length) @ (Jc - Jb)
    f = params.stiffness_N_per_m * (d - np.asarray(bc0_world, float))
    f = f + params.damping_N_s_per_m * ((Jc - Jb) @ v)
    r_b = b - data.oMi[joints[0]].translation
    r_c = c - data.oMi[joints[1]].translation
    Q = np.zeros(model.nv)
    Q[model.joints[joints[0]].idx_v] = -float(np.linalg.norm(np.cross(r_b, f)))
    Q[model.joints[joints[1]].idx_v] = float(np.linalg.norm(np.cross(r_c, f)))
    return LinkState(length, float(dL @ v), float(np.linalg.norm(f)), dL, Q, b, c)


@dataclass(frozen=True)
class Activation:
    """When the link is enabled: at a time, or when the knee extends through an angle.

    Attributes:
        time_s: Activation time from the start of push-off [s].
        knee_angle_rad: Knee flexion at which the link engages [rad].
    """

    time_s: float | None = None
    knee_angle_rad: float | None = math.radians(60.0)

    @classmethod
    def at_time(cls, time_s: float) -> Activation:
        """Activation at a time from the start [s]."""
        return cls(time_s=time_s, knee_angle_rad=None)

    @classmethod
    def at_knee_angle(cls, knee_angle_rad: float) -> Activation:
        """Activation when the (extending) knee reaches this flexion [rad]."""
        return cls(time_s=None, knee_angle_rad=knee_angle_rad)

    def __post_init__(self) -> None:
        if (self.time_s is None) == (self.knee_angle_rad is None):
            raise ParameterError(
                "activation",
                (self.time_s, self.knee_angle_rad),
                "give exactly one of time or knee angle",
            )
        if self.time_s is not None and not (math.isfinite(self.time_s) and self.time_s >= 0):
            raise ParameterError("activation_time_s", self.time_s, "must be a finite number >= 0")
        if self.knee_angle_rad is not None and not (
            math.isfinite(self.knee_angle_rad) and self.knee_angle_rad >= 0
        ):
            raise ParameterError("activation_knee_angle_rad", self.knee_angle_rad, "must be >= 0")
