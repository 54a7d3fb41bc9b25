"""The biarticular link: a tension-only spring–damper between insertions B (heel) and C (thigh).

Eq. (1) of the chapter gives the link force from the stretch of BC relative to its length at the
activation instant. We use its scalar form along the line BC (the chapter writes it with vectors):

    T = k (L − L0) + b L̇,    T ← max(T, 0),    T = 0 if L ≤ L0 or the link is disabled,

with L = |BC|, L0 = |BC| at activation, k the series stiffness [N/m] and b the damping [N·s/m].
The link is a wire: it cannot push, and a slack wire carries no damping force either. It engages
at its :class:`Activation` instant (a time, or a knee angle).
The force acts on B towards C and on C towards B; its generalised force in any contact model is

    Q = J_Bᵀ f_B + J_Cᵀ f_C = −T (∂L/∂q)ᵀ,

which at the ankle and knee equals eqs. (2)–(3) (tested).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from jumpctl.exceptions import ParameterError

__all__ = [
    "Activation",
    "LinkGeometry",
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
        b_world: Position of B in the world (3-D) [m] (None from :class:`LinkGeometry`).
        c_world: Position of C in the world (3-D) [m] (None from :class:`LinkGeometry`).
    """

    length_m: float
    rate_m_per_s: float
    tension_N: float
    length_jacobian: np.ndarray
    generalized_force: np.ndarray
    b_world: np.ndarray | None = None
    c_world: np.ndarray | None = None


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
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    b = data.oMf[frame_b].translation.copy()
    c = data.oMf[frame_c].translation.copy()
    Jb = pin.getFrameJacobian(model, data, frame_b, pin.LOCAL_WORLD_ALIGNED)[:3]
    Jc = pin.getFrameJacobian(model, data, frame_c, pin.LOCAL_WORLD_ALIGNED)[:3]
    d = c - b
    length = float(np.linalg.norm(d))
    u = d / length
    dL = u @ (Jc - Jb)
    rate = float(dL @ v)
    tension = link_tension_N(params, rest_length_m, length, rate)
    return LinkState(length, rate, tension, dL, -tension * dL, b, c)


def _y_angle(rotation: np.ndarray) -> float | None:
    """Angle of a rotation about +y [rad], or None if it is not one."""
    r = np.asarray(rotation)
    if abs(r[1, 1] - 1.0) > 1e-12 or np.abs(r[1, [0, 2]]).max() > 1e-12:
        return None
    return math.atan2(r[0, 2], r[0, 0])


class LinkGeometry:
    """|BC|, L̇ and ∂L/∂q in closed form on a planar chain of revolute joints about ±y.

    The joints between B's body and C's body (ankle and knee) are walked once at construction
    from the model's joint and frame placements; an evaluation is then a few scalar operations
    instead of Pinocchio's kinematics, Jacobians and frame look-ups. Use :meth:`of`, which
    returns None for a chain it cannot represent (the caller then uses :func:`link_state`).
    ``∂L/∂q`` is nonzero only on the chain's joints ``v_indices``. Tested against
    :func:`link_state` at random states.
    """

    def __init__(self, steps: list, b_xyz: np.ndarray, c_xyz: np.ndarray, nv: int) -> None:
        # steps: per joint from B's side (idx_q, idx_v, axis sign, placement angle, x, z)
        self.steps = steps
        self.v_indices = tuple(st[1] for st in steps)
        self.nv = nv
        self._b = (float(b_xyz[0]), float(b_xyz[2]))
        self._c = (float(c_xyz[0]), float(c_xyz[2]))
        self._dy = float(c_xyz[1] - b_xyz[1])

    @classmethod
    def of(cls, model: pin.Model, frame_b: int, frame_c: int) -> LinkGeometry | None:
        """The closed form for insertions B and C of ``model``, or None if not planar."""
        fb, fc = model.frames[frame_b], model.frames[frame_c]
        chain, j = [], fc.parentJoint
        while j != fb.parentJoint:
            if j == 0:
                return None  # B's body is not an ancestor of C's
            chain.append(j)
            j = model.parents[j]
        steps, dy = [], 0.0
        for j in reversed(chain):
            jm = model.joints[j]
            name = jm.shortname()
            if name == "JointModelRY":
                sign = 1.0
            elif name == "JointModelRevoluteUnaligned":
                axis = np.asarray(jm.extract().axis, float)
                if np.abs(axis[[0, 2]]).max() > 1e-12 or abs(abs(axis[1]) - 1.0) > 1e-12:
                    return None
                sign = float(np.sign(axis[1]))
            else:
                return None
            place = model.jointPlacements[j]
            phi = _y_angle(place.rotation)
            if phi is None:
                return None
            t = place.translation
            dy += float(t[1])
            steps.append((jm.idx_q, jm.idx_v, sign, phi, float(t[0]), float(t[2])))
        if _y_angle(fb.placement.rotation) is None or _y_angle(fc.placement.rotation) is None:
            return None
        c = fc.placement.translation.copy()
        c[1] += dy
        return cls(steps, fb.placement.translation.copy(), c, model.nv)

    def evaluate(self, q: Sequence[float], v: Sequence[float]) -> tuple[float, float, list[float]]:
        """(L [m], L̇ [m/s], ∂L/∂q on ``v_indices``) at (q, v) (lists of floats are fastest)."""
        if len(self.steps) == 2:
            return self._evaluate2(q, v)
        ox, oz, th = 0.0, 0.0, 0.0
        origins = []
        for iq, _, sign, phi, tx, tz in self.steps:
            ct, st = math.cos(th), math.sin(th)
            ox, oz = ox + ct * tx + st * tz, oz - st * tx + ct * tz
            origins.append((ox, oz, sign))
            th += phi + sign * float(q[iq])
        ct, st = math.cos(th), math.sin(th)
        cx_, cz_ = self._c
        cx, cz = ox + ct * cx_ + st * cz_, oz - st * cx_ + ct * cz_
        dx, dz, dy = cx - self._b[0], cz - self._b[1], self._dy
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        grads = [s * (dx * (cz - jz) - dz * (cx - jx)) / length for jx, jz, s in origins]
        rate = 0.0
        for g, (_, iv, *_) in zip(grads, self.steps, strict=True):
            rate += g * float(v[iv])
        return length, rate, grads

    def _evaluate2(self, q: Sequence[float], v: Sequence[float]) -> tuple[float, float, list]:
        """:meth:`evaluate` unrolled for the two joints (ankle, knee) of the leg."""
        (iq1, iv1, s1, p1, x1, z1), (iq2, iv2, s2, p2, x2, z2) = self.steps
        # joint 1 at its placement (no rotation before it)
        ax, az = x1, z1
        th = p1 + s1 * q[iq1]
        c, s = math.cos(th), math.sin(th)
        kx, kz = ax + c * x2 + s * z2, az - s * x2 + c * z2
        th = th + p2 + s2 * q[iq2]
        c, s = math.cos(th), math.sin(th)
        cx_, cz_ = self._c
        cx, cz = kx + c * cx_ + s * cz_, kz - s * cx_ + c * cz_
        dx, dz, dy = cx - self._b[0], cz - self._b[1], self._dy
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        g1 = s1 * (dx * (cz - az) - dz * (cx - ax)) / length
        g2 = s2 * (dx * (cz - kz) - dz * (cx - kx)) / length
        return length, g1 * v[iv1] + g2 * v[iv2], [g1, g2]

    def state(
        self,
        q: np.ndarray,
        v: np.ndarray,
        params: LinkParams | None,
        rest_length_m: float | None,
    ) -> LinkState:
        """The :class:`LinkState` at (q, v) (without the world positions of B and C)."""
        length, rate, grads = self.evaluate(np.asarray(q).tolist(), np.asarray(v).tolist())
        tension = link_tension_N(params, rest_length_m, length, rate)
        dL = np.zeros(self.nv)
        dL[list(self.v_indices)] = grads
        return LinkState(length, rate, tension, dL, -tension * dL)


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
