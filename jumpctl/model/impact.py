"""Rigid, perfectly inelastic impact map of eqs. (18)–(19) (Zheng & Hemami, 1985).

For a constraint velocity ``S q̇`` that must change by ``Δv`` at the impact,

    Δq̇ = H⁻¹ Sᵀ (S H⁻¹ Sᵀ)⁻¹ Δv,

with H the inertia matrix of the air model. With ``Δv = −S q̇⁻`` the constrained point stops.
For the toe of the 6-DOF air model, S is eq. (19): the rows selecting the toe's x and z.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from jumpctl.model.leg import Contact, LegModel

__all__ = [
    "impact_velocity_change",
    "TOE_SELECTION",
    "touchdown_impact",
    "toe_impact",
    "heel_strike",
]

#: Eq. (19): selects the toe's x and z among the air coordinates (toe x, toe z, pitch, joints).
TOE_SELECTION = np.array([[1.0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0]])


def impact_velocity_change(H: np.ndarray, S: np.ndarray, delta_v: np.ndarray) -> np.ndarray:
    """Δq̇ of eq. (18).

    Args:
        H: Inertia matrix (n × n) before the impact.
        S: Constraint selection/Jacobian (m × n).
        delta_v: Required change of the constraint velocity S q̇ (m).
    """
    Hinv_St = np.linalg.solve(H, S.T)
    return Hinv_St @ np.linalg.solve(S @ Hinv_St, delta_v)


def _kinetic(H: np.ndarray, v: np.ndarray) -> float:
    return 0.5 * float(v @ H @ v)


def touchdown_impact(leg: LegModel, q6: np.ndarray, v6: np.ndarray, point: str = "toe") -> dict:
    """The touchdown impact of the toe or the heel, eq. (18), in the air model.

    The constraint rows S are the contact point's (x, z) Jacobian (for the toe they are eq. 19,
    the first two air coordinates); the point stops.

    Args:
        leg: Leg model.
        q6: Air configuration at the touchdown.
        v6: Air velocity just before it.
        point: ``"toe"`` or ``"heel"``.

    Returns:
        A dict: ``v6`` after the impact (point at rest), the impulse on the point
        ``impulse_Ns`` (x, z) [N·s], the kinetic energy before and the energy lost [J].
    """
    air, d = leg.models[Contact.FLIGHT], leg.datas[Contact.FLIGHT]
    frames = leg.frames[Contact.FLIGHT]
    if point not in ("toe", "heel"):
        raise ValueError(f"point must be 'toe' or 'heel', not {point!r}")
    fid = frames.toe if point == "toe" else frames.heel
    pin.computeJointJacobians(air, d, q6)
    S = pin.getFrameJacobian(air, d, fid, pin.LOCAL_WORLD_ALIGNED)[[0, 2]]
    H = pin.crba(air, d, q6)
    H = np.triu(H) + np.triu(H, 1).T
    v_after = v6 + impact_velocity_change(H, S, -S @ v6)
    # the impulse Λ on the point: H Δq̇ = Sᵀ Λ, so Λ = (S Sᵀ)⁻¹ S H Δq̇ (for the toe, S Sᵀ = I
    # and Λ is the root rows of H Δq̇)
    impulse = np.linalg.solve(S @ S.T, S @ (H @ (v_after - v6)))
    return {
        "v6": v_after,
        "impulse_Ns": impulse,
        "energy_before_J": _kinetic(H, v6),
        "energy_lost_J": _kinetic(H, v6) - _kinetic(H, v_after),
    }


def toe_impact(leg: LegModel, q6: np.ndarray, v6: np.ndarray) -> dict:
    """The toe's touchdown impact, eqs. (18)–(19): :func:`touchdown_impact` at the toe.

    Returns a dict: ``v6`` after the impact (toe at rest), the impulse on the toe
    ``impulse_Ns`` (x, z) [N·s], the kinetic energy before and the energy lost [J].
    """
    return touchdown_impact(leg, q6, v6, "toe")


def heel_strike(leg: LegModel, q4: np.ndarray, v4: np.ndarray) -> dict:
    """The heel strike on the toe-pivot model: the foot pitch rate stops (eq. 18, S = e₀).

    Returns a dict: joint velocities ``v3`` after it, the generalised impulse on the foot pitch
    ``impulse_Nms`` [N·m·s], the kinetic energy lost [J].
    """
    m, d = leg.models[Contact.TOE_PIVOT], leg.datas[Contact.TOE_PIVOT]
    H = pin.crba(m, d, q4)
    S = np.eye(4)[:1]
    v_after = v4 + impact_velocity_change(H, S, -S @ v4)
    return {
        "v3": v_after[1:].copy(),
        "impulse_Nms": float((H @ (v_after - v4))[0]),
        "energy_lost_J": _kinetic(H, v4) - _kinetic(H, v_after),
    }
