"""The plant: the leg's forward dynamics in one contact model, and its RK4 integrator.

The motor torques are held constant over a control period (zero-order hold); the biarticular
link's force is part of the plant and is re-evaluated at every RK4 stage. All coordinates are
Euclidean (prismatic and revolute joints), so RK4 applies to (q, q̇) as is.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.link import LinkParams, link_state

__all__ = ["Plant", "rk4_steps"]


class Plant:
    """The leg's forward dynamics in one contact model: motors + link + Pinocchio ABA.

    Args:
        leg: Leg model.
        link: Link parameters (None: no link).
    """

    def __init__(self, leg: LegModel, link: LinkParams | None) -> None:
        self.leg = leg
        self.link = link
        self.rest_length_m: float | None = None  # None: link not engaged

    def link_state(self, contact: Contact, q: np.ndarray, v: np.ndarray):
        """Link state at (q, v) in ``contact`` coordinates (zero force when not engaged)."""
        fr = self.leg.frames[contact]
        return link_state(
            self.leg.models[contact],
            self.leg.datas[contact],
            fr.insertion_b,
            fr.insertion_c,
            q,
            v,
            self.link,
            self.rest_length_m,
        )

    def generalized_force(self, contact: Contact, q, v, tau_joints) -> np.ndarray:
        """Motor torques placed on the joint DOFs plus the link's generalised force."""
        nb = self.leg.n_base(contact)
        f = np.zeros(self.leg.models[contact].nv)
        f[nb:] = tau_joints
        if self.rest_length_m is not None:
            f += self.link_state(contact, q, v).generalized_force
        return f

    def acceleration(self, contact: Contact, q, v, tau_joints) -> np.ndarray:
        """q̈ from ABA."""
        m = self.leg.models[contact]
        return pin.aba(
            m, self.leg.datas[contact], q, v, self.generalized_force(contact, q, v, tau_joints)
        ).copy()

    def rk4(self, contact: Contact, q, v, tau_joints, h: float, n: int):
        """Integrate n RK4 steps of size h with constant motor torques."""
        return rk4_steps(lambda qq, vv: self.acceleration(contact, qq, vv, tau_joints), q, v, h, n)


def rk4_steps(accel, q: np.ndarray, v: np.ndarray, h: float, n: int):
    """Integrate q̈ = accel(q, q̇) by n classical RK4 steps of size h (Euclidean q)."""
    for _ in range(n):
        a1 = accel(q, v)
        q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
        a2 = accel(q2, v2)
        q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
        a3 = accel(q3, v3)
        q4, v4 = q + h * v3, v + h * a3
        a4 = accel(q4, v4)
        q = q + h / 6.0 * (v + 2 * v2 + 2 * v3 + v4)
        v = v + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
    return q, v
