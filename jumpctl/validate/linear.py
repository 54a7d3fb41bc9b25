"""The open-loop stability of a recorded push-off in the project's own model (no MuJoCo).

An open-loop replay applies the recorded joint torques and nothing else. Whether it can follow
the recording is a property of the recording, not of the engine that replays it: linearised
about the recorded stance, with the torques held, the leg is ẋ = A(t) x, and a start error
grows as the state-transition matrix Φ of that linear system says. This module computes Φ along
the recorded samples with the project's own forward dynamics (Pinocchio's ABA with the forces
the MuJoCo replay adds: the link's tension-only law engaged at the recorded activation, the
human's passive joint springs), A by central finite differences of ẋ, and reports per contact
phase:

* the largest real part of A's eigenvalues (median and maximum over the phase) [1/s]: the
  instability rate of the torque-driven leg (a chain of links carrying the body's weight with
  fixed torques buckles; balancing on the toe adds the foot's pitch); its e-folding time;
* the growth of a joint-angle start error in joint angles over the phase, ‖Φ_qq‖₂ on the joint
  coordinates, and over the whole stance (the heel-off maps a flat-foot error onto the toe
  model with zero foot pitch; the sensitivity of the switching instant itself is left out).

A feedback that is to hold such a plan needs a bandwidth above the instability rate (the
tracked replay's default joint PD: 50 rad/s). :func:`jumpctl.validate.report.open_loop_conditioning`
measures the same growth in MuJoCo by perturbed replays; the two are independent estimates.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from jumpctl.model.human import passive_moments
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.link import link_kinematics
from jumpctl.validate.recording import Recording

__all__ = ["open_loop_linearisation", "state_transition", "SUBSTEPS"]

SUBSTEPS = 4
"""RK4 substeps per recorded sample interval (the project's simulators: 4 per 1 ms tick)."""

_STANCE = (Contact.FLAT_FOOT, Contact.TOE_PIVOT)


def _rest_length_m(rec: Recording) -> float | None:
    """|BC| at the recorded activation, less the hand-over's pre-stretch (as the replay)."""
    if rec.link is None or rec.activation_time_s is None:
        return None
    t = rec.t_s
    k = min(int(np.searchsorted(t, rec.activation_time_s - 1e-9)), t.size - 1)
    return float(rec.arrays["link_length_m"][k]) - rec.link_prestretch_m


class _Dynamics:
    """ẋ = f(q, q̇, L0) of one contact model with the recorded torque held.

    The link's rest length L0 is a state (constant in time): both replays set it from their
    own |BC| at the activation, so a start error moves it. Linearised about the recording the
    link is in the mode it is in there: taut (T = k (L − L0) + b L̇, unclipped, also at the
    engagement, where the recorded L equals L0 and the tension-only law has its kink) or slack
    (no force).
    """

    def __init__(self, rec: Recording, leg: LegModel, contact: Contact) -> None:
        self.model, self.data = leg.models[contact], leg.datas[contact]
        self.nv, self.nb = self.model.nv, leg.n_base(contact)
        fr = leg.frames[contact]
        self.frames = (fr.insertion_b, fr.insertion_c)
        self.link = rec.link
        self.human = rec.human

    def link_length(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """L [m] and ∂L/∂q."""
        length, _, dL, _, _ = link_kinematics(
            self.model, self.data, self.frames, q, np.zeros_like(q)
        )
        return length, dL

    def __call__(self, x: np.ndarray, tau: np.ndarray, taut: bool) -> np.ndarray:
        nv = self.nv
        q, v, rest = x[:nv], x[nv : 2 * nv], x[2 * nv]
        f = np.zeros(nv)
        f[self.nb :] = tau
        if taut:
            length, rate, dL, _, _ = link_kinematics(self.model, self.data, self.frames, q, v)
            k, b = self.link.stiffness_N_per_m, self.link.damping_N_s_per_m
            f -= (k * (length - rest) + b * rate) * dL
        if self.human:
            f[self.nb :] += passive_moments(q[self.nb :])
        return np.concatenate([v, pin.aba(self.model, self.data, q, v, f), [0.0]])


def _jacobian(f, x: np.ndarray) -> np.ndarray:
    """∂f/∂x by central differences (step 1e-6 relative, at least 1e-7)."""
    n = x.size
    J = np.empty((n, n))
    for i in range(n):
        h = max(1e-7, 1e-6 * abs(x[i]))
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        J[:, i] = (f(xp) - f(xm)) / (2.0 * h)
    return J


def state_transition(
    rec: Recording, leg: LegModel, contact: Contact, k0: int, k1: int
) -> tuple[np.ndarray, list[float]]:
    """Φ from sample ``k0`` to ``k1`` of the recording, all in ``contact``'s coordinates.

    The state is (q, q̇, L0); the linear system is RK4-integrated per sample interval
    (:data:`SUBSTEPS` steps) with A frozen at the interval's start sample and the recorded
    torque held. At the activation sample L0's error becomes ∂L/∂q times the joint error (the
    replay measures L0 on its own state then).

    Returns:
        Φ (2 nv + 1 square) and the largest real part of the (q, q̇) block's eigenvalues at each
        sample [1/s].
    """
    dyn = _Dynamics(rec, leg, contact)
    t, A = rec.t_s, rec.arrays
    t_act = rec.activation_time_s
    rest = _rest_length_m(rec)
    nv = dyn.nv
    n = 2 * nv + 1
    Phi = np.eye(n)
    rates: list[float] = []
    k_act = None if rest is None else int(np.searchsorted(t, t_act - 1e-9))
    engaged = k_act is not None and k_act < k0
    for k in range(k0, k1):
        q, v, _ = leg.from_air(contact, A["q"][k], A["v"][k])
        if k == k_act:  # L0 is measured on the replay's own state now
            engaged = True
            reset = np.eye(n)
            reset[2 * nv, 2 * nv] = 0.0
            reset[2 * nv, :nv] = dyn.link_length(q)[1]
            Phi = reset @ Phi
        taut = engaged and (
            float(A["link_force_N"][k]) > 0.0 or (k + 1 < t.size and A["link_force_N"][k + 1] > 0)
        )
        x = np.concatenate([q, v, [rest if rest is not None else 0.0]])
        tau = np.asarray(A["tau"][k], float)
        J = _jacobian(lambda x_, tau=tau, taut=taut: dyn(x_, tau, taut), x)
        rates.append(float(np.max(np.linalg.eigvals(J[: 2 * nv, : 2 * nv]).real)))
        h = (t[k + 1] - t[k]) / SUBSTEPS
        hJ = h * J
        eye = np.eye(n)
        step = eye + hJ @ (eye + hJ @ (eye / 2 + hJ @ (eye / 6 + hJ / 24)))
        Phi = np.linalg.matrix_power(step, SUBSTEPS) @ Phi
    return Phi, rates


def _joint_block(Phi: np.ndarray, nv: int, nb: int) -> np.ndarray:
    return Phi[nb:nv, nb:nv]


def open_loop_linearisation(rec: Recording, leg: LegModel) -> dict:
    """The recorded push-off's open-loop instability, per stance phase and over the stance.

    Args:
        rec: The recorded run (from its replay start: the human's activation).
        leg: Its model.

    Returns:
        ``phases``: per contiguous stance phase, ``contact``, ``start_s``, ``end_s``,
        ``max_rate_per_s_median`` / ``max_rate_per_s_max`` (largest real eigenvalue of A over the
        phase [1/s]), ``e_folding_time_s`` (1 / the median rate; None if it is not > 0) and
        ``joint_angle_growth`` (‖Φ_qq‖₂ on the joint angles over the phase); ``stance_growth``
        (the same over the whole stance, phases chained at their switches),
        ``stance_growth_per_joint`` (the largest joint-angle error at take-off per unit error
        of one joint at the start: the measure of
        :func:`~jumpctl.validate.report.open_loop_conditioning`, there as the largest over the
        push) and ``stance_duration_s``.
    """
    t = rec.t_s
    phase = np.asarray(rec.arrays["phase"])
    k = rec.start_index
    phases, total = [], None
    prev_contact = None
    while k < t.size - 1 and int(phase[k]) in (int(c) for c in _STANCE):
        c = Contact(int(phase[k]))
        k_end = k
        while k_end < t.size - 1 and int(phase[k_end]) == int(c):
            k_end += 1
        Phi, rates = state_transition(rec, leg, c, k, k_end)
        nv, nb = leg.models[c].nv, leg.n_base(c)
        med = float(np.median(rates))
        phases.append(
            {
                "contact": c.name.lower(),
                "start_s": float(t[k]),
                "end_s": float(t[k_end]),
                "max_rate_per_s_median": med,
                "max_rate_per_s_max": float(np.max(rates)),
                "e_folding_time_s": 1.0 / med if med > 0 else None,
                "joint_angle_growth": float(np.linalg.norm(_joint_block(Phi, nv, nb), 2)),
            }
        )
        if total is None:
            # a start error of the joint angles only (the foot stays where it was recorded)
            E = np.zeros((2 * nv + 1, 3))
            E[nb:nv] = np.eye(3)
            total = Phi @ E
        else:
            # the switch: the previous model's joint state carried over; a foot pitch (rate)
            # starts at zero after a heel-off and is dropped at a heel strike
            pnv, pnb = leg.models[prev_contact].nv, leg.n_base(prev_contact)
            S = np.zeros((2 * nv + 1, 2 * pnv + 1))
            S[nb:nv, pnb:pnv] = np.eye(3)
            S[nv + nb : 2 * nv, pnv + pnb : 2 * pnv] = np.eye(3)
            S[2 * nv, 2 * pnv] = 1.0  # the rest length carries over
            total = Phi @ S @ total
        prev_contact = c
        k = k_end
    if total is None:
        return {
            "phases": [],
            "stance_growth": None,
            "stance_growth_per_joint": None,
            "stance_duration_s": 0.0,
        }
    nv, nb = leg.models[prev_contact].nv, leg.n_base(prev_contact)
    growth = float(np.linalg.norm(total[nb:nv], 2))
    per_joint = float(np.abs(total[nb:nv]).max())
    return {
        "phases": phases,
        "stance_growth": growth if math.isfinite(growth) else None,
        "stance_growth_per_joint": per_joint if math.isfinite(per_joint) else None,
        "stance_duration_s": float(phases[-1]["end_s"] - phases[0]["start_s"]),
    }
