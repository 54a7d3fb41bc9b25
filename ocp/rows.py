"""Constraint rows shared by the jump and the landing programmes.

Plain functions, one per physical idea, each returning the expressions (or bounds) in the order
the programmes impose them: the state box, the actuators' torque–speed line, the friction cone
with the normal force, the centre of pressure, the taut link and the trunk pitch. Both
:mod:`jumpctl.ocp.jump` and :mod:`jumpctl.ocp.landing` call them; a new path constraint that
both need goes here (and stays a function, not an entry of a registry).

Every row is written ``expr ≥ 0`` unless its docstring gives other bounds.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from jumpctl.model.actuators import ActuatorSet
from jumpctl.model.leg import Contact, LegModel

__all__ = [
    "BASE_PITCH_LIMIT_RAD",
    "BASE_SPEED_LIMIT",
    "UNACTUATED_SPEED_LIMIT_RAD_PER_S",
    "actuator_lines",
    "state_bounds",
    "torque_bounds",
    "torque_speed_point_rows",
    "add_point_box",
    "contact_rows",
    "cop_rows",
    "taut_rows",
    "trunk_pitch",
]

#: Bound of the foot pitch (and of the air model's base pitch) [rad].
BASE_PITCH_LIMIT_RAD = math.radians(80.0)
#: Bound of every base speed (toe x, toe z [m/s]; foot pitch [rad/s]).
BASE_SPEED_LIMIT = 50.0
#: Speed bound of a joint without an actuator [rad/s].
UNACTUATED_SPEED_LIMIT_RAD_PER_S = 50.0


def actuator_lines(acts: ActuatorSet):
    """The actuator model as the NLP's linear constraints.

    Returns:
        (mask, tau_cap, vmax, c0, c1): which joints have a motor; the stall torques [N·m]
        (0 without motor); the no-load speeds [rad/s] (50 without motor); and the torque–speed
        lines hi(ω) = c0 − c1 ω, lo(ω) = −c0 − c1 ω from the supply voltage [N·m, N·m·s]
        (:meth:`~jumpctl.model.actuators.Actuator.torque_speed_line`).
    """
    mask = acts.actuated_mask
    vmax = np.array(
        [
            a.no_load_speed_rad_per_s if a is not None else UNACTUATED_SPEED_LIMIT_RAD_PER_S
            for a in acts.joints.values()
        ]
    )
    tau_cap = np.array([a.stall_torque_Nm if a is not None else 0.0 for a in acts.joints.values()])
    c0, c1 = np.zeros(3), np.zeros(3)
    for j, a in enumerate(acts.joints.values()):
        if a is not None:
            c0[j], c1[j] = a.torque_speed_line()
    return mask, tau_cap, vmax, c0, c1


def state_bounds(leg: LegModel, contact: Contact, vmax: np.ndarray):
    """Bounds of one node's state (q, v) in a contact's coordinates.

    Joints within their limits and speeds within ``vmax`` [rad/s]; on the toe the foot pitch
    within [0, :data:`BASE_PITCH_LIMIT_RAD`]; in flight the toe's height ≥ 0 and the base
    pitch within ±:data:`BASE_PITCH_LIMIT_RAD`; every base speed within ±:data:`BASE_SPEED_LIMIT`.

    Returns:
        (lo, hi), each of length 2 n.
    """
    lo_q, hi_q = leg.lower_limits_rad, leg.upper_limits_rad
    nb = leg.n_base(contact)
    if contact == Contact.FLIGHT:
        qlo = np.concatenate([[-np.inf, 0.0, -BASE_PITCH_LIMIT_RAD], lo_q])
        qhi = np.concatenate([[np.inf, np.inf, BASE_PITCH_LIMIT_RAD], hi_q])
    else:
        qlo = np.concatenate([[0.0] * nb, lo_q])
        qhi = np.concatenate([[BASE_PITCH_LIMIT_RAD] * nb, hi_q])
    vb = np.full(nb, BASE_SPEED_LIMIT)
    vlo, vhi = np.concatenate([-vb, -vmax]), np.concatenate([vb, vmax])
    return np.concatenate([qlo, vlo]), np.concatenate([qhi, vhi])


def torque_bounds(mask: np.ndarray, tau_cap: np.ndarray):
    """Bounds of one interval's torques: ±stall torque [N·m], zero without actuator."""
    return np.where(mask, -tau_cap, 0.0), np.where(mask, tau_cap, 0.0)


def torque_speed_point_rows(Xp, Up, n: int, nb: int, mask, c0, c1) -> list:
    """The torque–speed line at given points (rows ``≤ 0``).

    Args:
        Xp: States at the points (2 n × m), e.g. every collocation point of a phase.
        Up: The torque acting at each point (3 × m) [N·m].
        n: Coordinates of the contact model.
        nb: Base coordinates of the contact model.
        mask: Joints with an actuator.
        c0: Line offsets [N·m].
        c1: Line slopes [N·m·s/rad].

    Returns:
        Rows ``τ − c0 + c1 ω`` and ``−τ − c0 − c1 ω`` per actuated joint.
    """
    out = []
    for j in np.flatnonzero(mask):
        wj = Xp[n + nb + j, :]
        out.append(Up[j, :] - c0[j] + c1[j] * wj)
        out.append(-Up[j, :] - c0[j] - c1[j] * wj)
    return out


def add_point_box(nlp, leg: LegModel, ph, Xp, Up, lines) -> None:
    """Joint, speed and base limits and the torque–speed line at every path point of a phase.

    The nodes' states are bounded as decision variables (:func:`state_bounds`); this adds the
    same box for the points between them (the columns ``N:2N`` of ``Xp``, the midpoints of
    :meth:`~jumpctl.ocp.transcription.HermiteSimpson.path_points`; on the toe that includes
    the heel above ground, foot pitch ≥ 0) and the torque–speed line at all 3 N points.
    """
    mask, _, vmax, c0, c1 = lines
    N = ph.N
    lo, hi = state_bounds(leg, ph.contact, vmax)
    nlp.add_g(Xp[:, N : 2 * N], np.tile(lo, N), np.tile(hi, N))
    for row in torque_speed_point_rows(Xp, Up, ph.n, ph.nb, mask, c0, c1):
        nlp.add_g(row, -np.inf, 0.0)


def contact_rows(fx, fz, mu: float) -> list:
    """Normal force and friction cone: ``Fz``, ``μ Fz − Fx``, ``μ Fz + Fx`` (all ≥ 0) [N]."""
    return [fz, mu * fz - fx, mu * fz + fx]


def cop_rows(my, fz, span_m: float, margin_m: float) -> list:
    """Centre of pressure between heel and toe with a margin (flat foot; rows ≥ 0).

    ``My − m Fz`` and ``(span − m) Fz − My`` with ``My`` the ground moment about the toe [N·m],
    ``span`` the heel-to-toe distance and ``m`` the margin [m].
    """
    return [my - margin_m * fz, (span_m - margin_m) * fz - my]


def taut_rows(L, T, L0) -> list:
    """The link on its taut branch: ``L − L0`` [m] and the tension ``T`` [N] (both ≥ 0)."""
    return [L - L0, T]


def trunk_pitch(leg: LegModel, contact: Contact, Q):
    """Trunk pitch in the world [rad] of the configurations ``Q`` (n × m) of a contact model."""
    return ca.DM(leg.trunk_pitch_row[contact]).T @ Q
