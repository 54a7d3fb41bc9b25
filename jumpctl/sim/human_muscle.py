"""Hill fibres in series with the Achilles tendon, in the human jump (options beyond the chapter).

``HumanJumpConfig.gastrocnemius = "hill"`` (:mod:`jumpctl.sim.human`) replaces the chapter's
locked link (eq. 1: the gastrocnemius as a spring k_GA with damping b, in series with k_AT,
rest length set at activation) by the fibre of :mod:`jumpctl.model.muscle` in series with the
tendon k_AT along the same line BC (k_GA and b then have no role: the fibre's
force–length–velocity relation is the gastrocnemius). ``soleus_fibre`` adds the soleus as a
second fibre on the same calcaneal insertion B, from its tibial origin S (Delp 1990), its own
part of the Achilles tendon in parallel: the measured k_AT is split between the two tendons in
proportion to F_max / l_s (:func:`~jumpctl.model.muscle.tendon_stiffness_shares`). Each fibre's
length l_CE and activation a are states beside (q, q̇); :class:`Plantarflexors` integrates the
whole state with the period's drive held, the passive joint springs and the tendon forces as
known forces (RK4, as the plant does).

**Engagement** (at the activation instant, the burst's onset). Every fibre starts isometric at
one common activation a₀, the one at which their tendons together carry the ankle moment the
controller applied (``"handover"``: −Q₂ of eq. 14, see :mod:`jumpctl.sim.human`; ``"slack"``:
none): Σᵢ Tᵢ(a₀) ∂Lᵢ/∂q_ankle = −Q₂, with Tᵢ(a) the force fibre i holds isometrically at its
current muscle–tendon length (l_CE = L − l_s − T/k). If that needs a₀ > 1 the fibres cannot
hold the moment: a₀ = 1 and the rest is lost at activation (``shortfall_ankle_moment_Nm``); if
it needs less than the pre-activation, a₀ is the pre-activation. From then on the excitation is
maximal (u = 1) for every fibre.

**Energy.** For each unit the integration accumulates the tendon's power on the skeleton
−T L̇ (its share of the bookkeeping of :mod:`jumpctl.sim.human`) and the fibre's power on the
tendon −T l̇_CE, so that the unit's work splits into the fibre's active work, the release of the
fibre's passive energy and the release of the tendon's energy; the split is a second,
independent closure (tested).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from jumpctl.exceptions import SimulationError
from jumpctl.model.human import HumanDescription, passive_moments
from jumpctl.model.leg import Contact
from jumpctl.model.muscle import HillMuscle, fibre_force_N

__all__ = ["MuscleTendon", "Plantarflexors", "SoleusGeometry", "LOG_CHANNELS"]

Geometry = Callable[[Contact, np.ndarray, np.ndarray], tuple[float, float, np.ndarray]]
"""``(contact, q, v) -> (L [m], L̇ [m/s], ∂L/∂q)`` of a muscle–tendon path."""

#: Log channels per unit (``{name}_...``): fibre length [m] (NaN before engagement), activation
#: [-], the accumulated tendon work on the skeleton and fibre work on the tendon [J], tendon
#: force [N].
LOG_CHANNELS = ("fibre_length_m", "activation", "mtu_work_J", "fibre_work_J", "force_N")


class MuscleTendon:
    """One fibre in series with a linear, tension-only tendon along a muscle–tendon path.

    Args:
        name: Its name (log channels and summary keys).
        muscle: The fibre's parameters.
        k_N_per_m: Tendon stiffness [N/m].
        slack_length_m: Tendon slack length l_s [m].
        geometry: The path's length, rate and gradient.

    Attributes:
        l_ce_m: Fibre length [m] (None until engaged).
        activation: a [-].
        mtu_work_J: ∫ −T L̇ dt since engagement, the tendon's work on the skeleton [J].
        fibre_work_J: ∫ −T l̇_CE dt since engagement, the fibre's work on the tendon [J].
    """

    def __init__(
        self,
        name: str,
        muscle: HillMuscle,
        k_N_per_m: float,
        slack_length_m: float,
        geometry: Geometry,
    ) -> None:
        self.name, self.muscle, self.geometry = name, muscle, geometry
        self.k = float(k_N_per_m)
        self.ls = float(slack_length_m)
        self.l_ce_m: float | None = None
        self.activation = 0.0
        self.mtu_work_J = 0.0
        self.fibre_work_J = 0.0

    @property
    def engaged(self) -> bool:
        """Whether the fibre has been engaged (its state integrates)."""
        return self.l_ce_m is not None

    def tension_N(self, length_m: float, l_ce_m: float | None = None) -> float:
        """Tendon force k max(L − l_CE − l_s, 0) [N] (0 before engagement)."""
        lce = self.l_ce_m if l_ce_m is None else l_ce_m
        if lce is None:
            return 0.0
        return self.k * max(length_m - lce - self.ls, 0.0)

    def tendon_energy_J(self, tension_N: float) -> float:
        """½ T²/k [J]."""
        return 0.5 * tension_N**2 / self.k

    def isometric_force_N(self, length_m: float, a: float) -> float:
        """The tendon force the fibre holds isometrically at activation a and path length L [N].

        The root of g(T) = F_fibre(a, L − l_s − T/k, 0) − T on [0, k (L − l_s)], by bisection
        (g(0) > 0 unless the fibre is slack there, g < 0 at the bracket's end).
        """
        m = self.muscle
        t_hi = self.k * (length_m - self.ls)
        if t_hi <= 0.0:
            raise SimulationError(
                f"{self.name}: path {length_m:.4f} m leaves no fibre beside the tendon "
                f"({self.ls:.4f} m)"
            )

        def g(t: float) -> float:
            return fibre_force_N(m, a, length_m - self.ls - t / self.k) - t

        if g(0.0) <= 0.0:
            return 0.0
        lo, hi = 0.0, t_hi
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if g(mid) > 0.0:
                lo = mid
            else:
                hi = mid
            if hi - lo < 1e-9 * max(1.0, hi):
                break
        return 0.5 * (lo + hi)

    def set_isometric(self, length_m: float, a: float) -> float:
        """Engage at activation a, isometric at path length L; returns the tendon force [N]."""
        t = self.isometric_force_N(length_m, a)
        self.l_ce_m, self.activation = length_m - self.ls - t / self.k, float(a)
        self.mtu_work_J = self.fibre_work_J = 0.0
        return t

    def release(self) -> None:
        """Disengage (take-off): the fibre state stops integrating."""
        self.l_ce_m = None

    def rates(self, length_m: float, rate_m_per_s: float, l_ce_m: float, a: float):
        """(l̇_CE, ȧ, T, tendon power on the skeleton −T L̇, fibre power on the tendon −T l̇_CE)."""
        m = self.muscle
        t = self.tension_N(length_m, l_ce_m)
        v_ce = m.fibre_velocity(a, l_ce_m, t)
        da = (1.0 - a) / m.activation_time_constant_s  # maximal excitation u = 1
        return v_ce, da, t, -t * rate_m_per_s, -t * v_ce


class SoleusGeometry:
    """The soleus path from its tibial origin S to the calcaneal insertion B (both legs' plane).

    B is on the foot, S on the shank, so |SB| depends on the ankle angle only; in the foot frame
    S = A + R_y(q_ankle) S_shank (A the ankle axis, R_y the ankle joint's rotation about +y,
    dorsiflexion positive) and ∂L/∂q is ∂L/∂q_ankle on the ankle DOF (tested against the
    Pinocchio joint placement).
    """

    def __init__(self, desc: HumanDescription, n_base: Callable[[Contact], int]) -> None:
        self.ankle = np.asarray(desc.ankle_in_foot, float)
        self.b = np.asarray(desc.insertion_b_in_foot, float)
        self.s = np.asarray(desc.soleus_origin_in_shank, float)
        self.n_base = n_base

    def length(self, q_ankle_rad: float) -> tuple[float, float]:
        """L [m] and ∂L/∂q_ankle [m/rad]."""
        c, s = math.cos(q_ankle_rad), math.sin(q_ankle_rad)
        x, z = self.s
        d = self.ankle + np.array([c * x + s * z, -s * x + c * z]) - self.b
        dd = np.array([-s * x + c * z, -c * x - s * z])
        L = math.hypot(d[0], d[1])
        return L, float(d @ dd) / L

    def __call__(self, contact: Contact, q: np.ndarray, v: np.ndarray):
        """(L, L̇, ∂L/∂q) in ``contact``'s coordinates."""
        nb = self.n_base(contact)
        L, arm = self.length(float(q[nb]))
        dL = np.zeros(len(v))
        dL[nb] = arm
        return L, arm * float(v[nb]), dL


class Plantarflexors:
    """The Hill units on the Achilles tendon (gastrocnemius first, the link's; soleus optional).

    Args:
        units: The units; the first is the gastrocnemius along the link BC.
        leg: The leg model (contact models, n_base).
        passive: Whether the passive joint springs act in the integration.
    """

    def __init__(self, units: list[MuscleTendon], leg, passive: bool) -> None:
        self.units, self.leg, self.passive = units, leg, passive
        self.engagement: dict | None = None
        self.takeoff: dict | None = None

    @property
    def engaged(self) -> bool:
        """Whether the fibres have been engaged."""
        return self.units[0].engaged

    def extra_force(self, contact: Contact, q, v) -> np.ndarray | None:
        """Generalised force of the units beyond the first (the first is the link's), or None."""
        if len(self.units) == 1 or not self.engaged:
            return None
        f = np.zeros(len(v))
        for u in self.units[1:]:
            L, _, dL = u.geometry(contact, q, v)
            f -= u.tension_N(L) * dL
        return f

    def engage(self, contact: Contact, q, v, ankle_moment_Nm: float) -> dict:
        """Engage every fibre isometrically at one activation that holds the ankle moment.

        Args:
            contact: Contact model of (q, v).
            q: Configuration.
            v: Velocity.
            ankle_moment_Nm: The plantarflexion moment the tendons should carry (≥ 0) [N·m].
        """
        nb = self.leg.n_base(contact)
        geo = [u.geometry(contact, q, v) for u in self.units]
        arms = [float(g[2][nb]) for g in geo]
        lengths = [g[0] for g in geo]
        pre = max(u.muscle.preactivation for u in self.units)
        req = max(float(ankle_moment_Nm), 0.0)

        def held(a: float) -> float:
            return sum(
                u.isometric_force_N(L, a) * r
                for u, L, r in zip(self.units, lengths, arms, strict=True)
            )

        if held(1.0) <= req:
            a = 1.0
        elif held(pre) >= req:
            a = pre
        else:
            lo, hi = pre, 1.0
            for _ in range(100):
                mid = 0.5 * (lo + hi)
                if held(mid) < req:
                    lo = mid
                else:
                    hi = mid
                if hi - lo < 1e-12:
                    break
            a = 0.5 * (lo + hi)
        per = {}
        moment = 0.0
        for u, L, r in zip(self.units, lengths, arms, strict=True):
            t = u.set_isometric(L, a)
            moment += t * r
            per[u.name] = {
                "tension_N": t,
                "fibre_length_m": u.l_ce_m,
                "fibre_length_lopt": u.l_ce_m / u.muscle.optimal_fibre_length_m,
                "ankle_moment_arm_m": r,
                "tendon_stiffness_N_per_m": u.k,
                "tendon_slack_length_m": u.ls,
                "tendon_energy_J": u.tendon_energy_J(t),
                "fibre_passive_energy_J": u.muscle.passive_energy_J(u.l_ce_m),
            }
        self.engagement = {
            "activation": a,
            "requested_ankle_moment_Nm": req,
            "held_ankle_moment_Nm": moment,
            "shortfall_ankle_moment_Nm": max(req - moment, 0.0),
            "units": per,
        }
        return self.engagement

    def release(self, contact: Contact, q, v) -> None:
        """Record the take-off state and disengage every fibre."""
        self.takeoff = {}
        for u in self.units:
            L = u.geometry(contact, q, v)[0]
            t = u.tension_N(L)
            self.takeoff[u.name] = {
                "fibre_length_m": u.l_ce_m,
                "activation": u.activation,
                "tension_N": t,
                "tendon_energy_J": u.tendon_energy_J(t),
            }
            u.release()

    def log_row(self, contact: Contact, q, v) -> dict:
        """This tick's log channels of every unit."""
        row = {}
        for u in self.units:
            on = u.engaged
            row[f"{u.name}_fibre_length_m"] = u.l_ce_m if on else math.nan
            row[f"{u.name}_activation"] = u.activation if on else 0.0
            row[f"{u.name}_mtu_work_J"] = u.mtu_work_J
            row[f"{u.name}_fibre_work_J"] = u.fibre_work_J
            row[f"{u.name}_force_N"] = u.tension_N(u.geometry(contact, q, v)[0]) if on else 0.0
        return row

    def log_keys(self) -> tuple[str, ...]:
        """Every unit's log channels."""
        return tuple(f"{u.name}_{c}" for u in self.units for c in LOG_CHANNELS)

    def rk4(self, contact: Contact, q, v, drive: np.ndarray, h: float, n: int):
        """Integrate n RK4 steps of size h [s] of (q, q̇, l_CE, a per unit), drive held.

        Returns the new (q, q̇); the fibre states and the work accumulators are updated in
        place.
        """
        leg, units = self.leg, self.units
        model, data = leg.models[contact], leg.datas[contact]
        nq, nb, nu = model.nq, leg.n_base(contact), len(units)
        passive = self.passive

        def f(x: np.ndarray) -> np.ndarray:
            qq, vv = x[:nq], x[nq : 2 * nq]
            out = np.empty_like(x)
            Q = drive.copy()
            if passive:
                Q[nb:] += passive_moments(qq[nb:])
            for i, u in enumerate(units):
                j = 2 * nq + 4 * i
                length, rate, dL = u.geometry(contact, qq, vv)
                v_ce, da, t, p_mtu, p_fib = u.rates(length, rate, float(x[j]), float(x[j + 1]))
                Q -= t * dL
                out[j : j + 4] = v_ce, da, p_mtu, p_fib
            out[:nq] = vv
            out[nq : 2 * nq] = pin.aba(model, data, qq, vv, Q)
            return out

        x = np.concatenate(
            [q, v, *[[u.l_ce_m, u.activation, 0.0, 0.0] for u in units]]  # type: ignore[list-item]
        )
        for _ in range(n):
            k1 = f(x)
            k2 = f(x + 0.5 * h * k1)
            k3 = f(x + 0.5 * h * k2)
            k4 = f(x + h * k3)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if not np.all(np.isfinite(x)):
            raise ArithmeticError("the muscle-tendon state is not finite")
        for i, u in enumerate(units[:nu]):
            j = 2 * nq + 4 * i
            u.l_ce_m = float(x[j])
            u.activation = min(float(x[j + 1]), 1.0)
            u.mtu_work_J += float(x[j + 2])
            u.fibre_work_J += float(x[j + 3])
        return x[:nq].copy(), x[nq : 2 * nq].copy()

    def summary(self, log: dict, t_to: float | None, ka: int | None) -> dict:
        """Per unit: parameters, engagement, fibre excursion, peak force, slack before take-off."""
        t = np.asarray(log["t"])
        K = int(np.argmin(np.abs(t - t_to))) if t_to is not None else len(t)
        out: dict = {"engagement": self.engagement}
        for u in self.units:
            m = u.muscle
            lo = m.optimal_fibre_length_m
            lce = np.asarray(log[f"{u.name}_fibre_length_m"], float)
            force = np.asarray(log[f"{u.name}_force_N"], float)
            on = slice(ka, K) if ka is not None and K > ka else slice(0, 0)
            slack_s = None
            if ka is not None and K > ka:
                taut = np.flatnonzero(force[on] > 0.0)
                last = ka + int(taut[-1]) if len(taut) else ka
                slack_s = float(t[min(K, len(t) - 1)] - t[last]) if last + 1 < K else 0.0
            vce = np.diff(lce[on]) / np.diff(t[on]) if len(t[on]) > 1 else np.zeros(0)
            to = (self.takeoff or {}).get(u.name)
            out[u.name] = {
                "model": "hill",
                "name": m.name,
                "max_force_N": m.max_force_N,
                "optimal_fibre_length_m": lo,
                "max_shortening_speed_m_per_s": m.max_speed_m_per_s,
                "tendon_stiffness_N_per_m": u.k,
                "tendon_slack_length_m": u.ls,
                "fibre_length_at_takeoff_lopt": to["fibre_length_m"] / lo if to else None,
                "min_fibre_length_lopt": float(np.nanmin(lce[on]) / lo) if len(t[on]) else None,
                "max_fibre_length_lopt": float(np.nanmax(lce[on]) / lo) if len(t[on]) else None,
                "max_fibre_shortening_speed_m_per_s": (
                    float(max(-vce.min(), 0.0)) if len(vce) else None
                ),
                "peak_tendon_force_N": float(force[on].max()) if len(t[on]) else None,
                "tendon_slack_before_takeoff_s": slack_s,
                "takeoff": to,
            }
        return out

    def energy(self, log: dict, K: int, ka: int | None) -> dict | None:
        """Per unit: tendon work on the skeleton, split into fibre active work and releases.

        Everything at the logged tick K (the take-off tick, or the last before it without a
        flight): the accumulated works and the tendon and passive-fibre energies there.
        """
        eng = self.engagement
        if ka is None or eng is None or K <= ka:
            return None
        out = {}
        for u in self.units:
            m, e0 = u.muscle, eng["units"][u.name]
            w_mtu = float(np.asarray(log[f"{u.name}_mtu_work_J"])[K])
            w_fib = float(np.asarray(log[f"{u.name}_fibre_work_J"])[K])
            lce_K = float(np.asarray(log[f"{u.name}_fibre_length_m"])[K])
            force_K = float(np.asarray(log[f"{u.name}_force_N"])[K])
            if math.isnan(lce_K):  # tick K is the take-off's, logged after the release
                to = (self.takeoff or {})[u.name]
                lce_K, force_K = to["fibre_length_m"], to["tension_N"]
            e_tK = u.tendon_energy_J(force_K)
            e_pK = m.passive_energy_J(lce_K)
            tendon = e0["tendon_energy_J"] - e_tK
            passive = e0["fibre_passive_energy_J"] - e_pK
            active = w_fib - passive  # P_CE = P_fibre + dE_pass/dt
            out[u.name] = {
                "mtu_work_J": w_mtu,
                "fibre_active_work_J": active,
                "fibre_passive_energy_release_J": passive,
                "tendon_energy_release_J": tendon,
                "tendon_energy_at_activation_J": e0["tendon_energy_J"],
                "split_residual_J": w_mtu - (active + passive + tendon),
            }
        return out
