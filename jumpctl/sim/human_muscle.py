"""The gastrocnemius as a Hill fibre in series with the Achilles tendon, in the human jump.

The option ``HumanJumpConfig.gastrocnemius = "hill"`` (:mod:`jumpctl.sim.human`) replaces the
chapter's locked link (eq. 1: the gastrocnemius as a spring k_GA with damping b, in series with
k_AT, rest length set at activation) by the fibre of :mod:`jumpctl.model.muscle` in series with
the tendon k_AT (k_GA and b then have no role: the fibre's force–length–velocity relation is
the gastrocnemius). The fibre length l_CE and the activation a are states beside (q, q̇);
:class:`MuscleTendon` holds them and :meth:`MuscleTendon.rk4` integrates the whole state with
the period's drive held, the passive joint springs and the tendon force as known forces
(RK4, as the plant does).

**Engagement** (at the activation instant, the burst's onset). The fibre's initial state is the
isometric one that carries the tendon force of the hand-over (``"handover"``: the T₀ that
carries the ankle moment the controller applied, see :mod:`jumpctl.sim.human`; ``"slack"``:
zero force) at the current |BC|: l_CE = |BC| − l_s − T/k_AT and a such that
F_CE(a, l_CE, 0) + F_PE − F_BE = T. If that needs a > 1 the fibre cannot hold T₀: then a = 1
and T is the largest isometric force it holds there (the rest of the ankle moment is lost at
activation, reported as ``handover_shortfall_N``); if it needs less than the pre-activation,
a is the pre-activation and T the force it holds. From then on the excitation is maximal
(u = 1).

**Energy.** Besides the tendon's power on the skeleton −F_T L̇ (the link's work of the
bookkeeping in :mod:`jumpctl.sim.human`) the integration accumulates the fibre's power on the
tendon −F_T l̇_CE, so that the link's work splits into the fibre's active work, the release of
the fibre's passive elastic energy and the release of the tendon's energy; the split is a
second, independent closure (tested).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from jumpctl.exceptions import SimulationError
from jumpctl.model.human import passive_moments
from jumpctl.model.leg import Contact
from jumpctl.model.muscle import HillMuscle, fibre_force_N

__all__ = ["MuscleTendon"]


class MuscleTendon:
    """State and dynamics of one fibre in series with a linear tendon along the link BC.

    Args:
        muscle: The fibre's parameters.
        k_at_N_per_m: Tendon stiffness k_AT [N/m].
        slack_length_m: Tendon slack length l_s [m].

    Attributes:
        l_ce_m: Fibre length [m] (None until engaged).
        activation: a [-].
        link_work_J: ∫ −F_T L̇ dt since engagement, the tendon's work on the skeleton [J].
        fibre_work_J: ∫ −F_T l̇_CE dt since engagement, the fibre's work on the tendon [J].
    """

    def __init__(self, muscle: HillMuscle, k_at_N_per_m: float, slack_length_m: float) -> None:
        self.muscle = muscle
        self.k = float(k_at_N_per_m)
        self.ls = float(slack_length_m)
        self.l_ce_m: float | None = None
        self.activation = 0.0
        self.link_work_J = 0.0
        self.fibre_work_J = 0.0

    @property
    def engaged(self) -> bool:
        """Whether the fibre has been engaged (its state integrates)."""
        return self.l_ce_m is not None

    def tension_N(self, length_m: float, l_ce_m: float | None = None) -> float:
        """Tendon force k_AT max(L − l_CE − l_s, 0) [N] (0 before engagement)."""
        lce = self.l_ce_m if l_ce_m is None else l_ce_m
        if lce is None:
            return 0.0
        return self.k * max(length_m - lce - self.ls, 0.0)

    def tendon_energy_J(self, length_m: float, l_ce_m: float | None = None) -> float:
        """½ T²/k_AT [J]."""
        return 0.5 * self.tension_N(length_m, l_ce_m) ** 2 / self.k

    def _isometric_force(self, length_m: float, a: float) -> float:
        """The tendon force the fibre holds isometrically at activation a and |BC| [N].

        The root of g(T) = F_fibre(a, L − l_s − T/k, 0) − T on [0, k (L − l_s)] (g decreases
        in T wherever the fibre is on the descending side of its passive curve, and the
        bracket's ends have opposite signs unless the fibre is slack at T = 0).
        """
        m = self.muscle
        t_hi = self.k * (length_m - self.ls)
        if t_hi <= 0.0:
            return 0.0

        def g(t: float) -> float:
            return fibre_force_N(m, a, length_m - self.ls - t / self.k) - t

        if g(0.0) <= 0.0:
            return 0.0
        lo, hi = 0.0, t_hi
        if g(hi) > 0.0:
            return t_hi  # the fibre would have to be of zero length: cannot happen in a jump
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if g(mid) > 0.0:
                lo = mid
            else:
                hi = mid
            if hi - lo < 1e-9 * max(1.0, hi):
                break
        return 0.5 * (lo + hi)

    def engage(self, length_m: float, tension_N: float) -> dict:
        """Set the isometric fibre state that carries ``tension_N`` at |BC| = ``length_m``.

        Returns:
            ``requested_N``, ``tension_N`` (achieved), ``activation``, ``fibre_length_m``,
            ``shortfall_N`` (requested − achieved, ≥ 0 when a would exceed 1).

        Raises:
            SimulationError: the link is shorter than the tendon's slack length plus a fibre
                (the geometry cannot hold the muscle).
        """
        m = self.muscle
        req = max(float(tension_N), 0.0)
        if length_m - self.ls - req / self.k <= 0.0:
            raise SimulationError(
                f"|BC| {length_m:.4f} m leaves no fibre length beside the tendon ({self.ls:.4f} m)"
            )
        l_ce = length_m - self.ls - req / self.k
        fl = m.max_force_N * m.force_length(l_ce)
        a = (req - m.passive_force_N(l_ce)) / fl if fl > 0 else math.inf
        if a > 1.0 or a < m.preactivation:
            a = min(max(a, m.preactivation), 1.0)
            t = self._isometric_force(length_m, a)
            l_ce = length_m - self.ls - t / self.k
        else:
            t = req
        self.l_ce_m, self.activation = l_ce, a
        self.link_work_J = self.fibre_work_J = 0.0
        return {
            "requested_N": req,
            "tension_N": t,
            "activation": a,
            "fibre_length_m": l_ce,
            "shortfall_N": max(req - t, 0.0),
        }

    def release(self) -> None:
        """Disengage (take-off): the fibre state stops integrating."""
        self.l_ce_m = None

    def rates(self, length_m: float, rate_m_per_s: float, l_ce_m: float, a: float):
        """(l̇_CE, ȧ, F_T, tendon power on the skeleton −F_T L̇, fibre power −F_T l̇_CE)."""
        m = self.muscle
        t = self.tension_N(length_m, l_ce_m)
        v_ce = m.fibre_velocity(a, l_ce_m, t)
        da = (1.0 - a) / m.activation_time_constant_s  # maximal excitation u = 1
        return v_ce, da, t, -t * rate_m_per_s, -t * v_ce

    def rk4(self, plant, contact: Contact, q, v, drive: np.ndarray, h: float, n: int):
        """Integrate n RK4 steps of size h [s] of (q, q̇, l_CE, a) with the drive held; new (q, q̇).

        ``plant`` supplies the link's geometry (``link_geometry(contact, q, v)`` → L, L̇, ∂L/∂q)
        and the contact models; the passive joint springs act if ``plant.passive``. The fibre
        state and the work accumulators are updated in place.
        """
        leg = plant.leg
        model, data = leg.models[contact], leg.datas[contact]
        nq, nb = model.nq, leg.n_base(contact)
        passive = plant.passive

        def f(x: np.ndarray) -> np.ndarray:
            qq, vv = x[:nq], x[nq : 2 * nq]
            lce, a = float(x[2 * nq]), float(x[2 * nq + 1])
            length, rate, dL = plant.link_geometry(contact, qq, vv)
            v_ce, da, t, p_link, p_fib = self.rates(length, rate, lce, a)
            Q = drive - t * dL
            if passive:
                Q = Q.copy()
                Q[nb:] += passive_moments(qq[nb:])
            acc = pin.aba(model, data, qq, vv, Q)
            return np.concatenate([vv, acc, [v_ce, da, p_link, p_fib]])

        x = np.concatenate([q, v, [self.l_ce_m, self.activation, 0.0, 0.0]])
        for _ in range(n):
            k1 = f(x)
            k2 = f(x + 0.5 * h * k1)
            k3 = f(x + 0.5 * h * k2)
            k4 = f(x + h * k3)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if not np.all(np.isfinite(x)):
            raise ArithmeticError("the muscle-tendon state is not finite")
        self.l_ce_m = float(x[2 * nq])
        self.activation = min(float(x[2 * nq + 1]), 1.0)
        self.link_work_J += float(x[2 * nq + 2])
        self.fibre_work_J += float(x[2 * nq + 3])
        return x[:nq].copy(), x[nq : 2 * nq].copy()
