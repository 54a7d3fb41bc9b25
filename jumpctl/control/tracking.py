"""Tracking of a precomputed jump (e.g. an optimal one) with the Schur-complement controller.

In stance the actuated joints follow the reference q₂d(t), q̇₂d(t), q̈₂d(t) through eqs. (25)–(26)
in the current contact model, with the link's generalised force as a known term; the reference
torques are not needed (the computed torque reproduces them when the plant follows the plan).
After the reference ends, or in flight, the joints are stopped and held inside their limits as
by :class:`~jumpctl.control.squat_jump.SquatJumpController`.
"""

from __future__ import annotations

import numpy as np

from jumpctl.control.base import ControlOutput, Mode
from jumpctl.control.schur import schur_complement
from jumpctl.exceptions import ParameterError
from jumpctl.model.dynamics import terms
from jumpctl.model.leg import Contact, LegModel

__all__ = ["TrajectoryTracker"]


class TrajectoryTracker:
    """Follow joint trajectories given at sample times.

    Args:
        leg: The leg model.
        actuated_mask: Which of (ankle, knee, hip) have a motor.
        t: Sample times [s], increasing, starting at 0.
        q: Joint angles (n × 3) [rad].
        v: Joint velocities (n × 3) [rad/s].
        a: Joint accelerations (n × 3) [rad/s²].
        kp: Joint PD stiffness [1/s²].
        kd: Joint PD damping [1/s].
        brake_kd: Joint damping after the reference ends and in flight [1/s].
        hold_kp: Joint stiffness holding the flight posture [1/s²].
        limit_margin_rad: Distance kept from the joint limits in flight [rad].
        tau_ff: Optional feedforward torques (n × 3) [N·m], held from each sample to the next
            (or linear between them with ``tau_ff_linear``). With it the law is
            τ = τ_ff + H_new (K_p e + K_d ė); without it the full computed torque of eq. (25).
        tau_ff_linear: Interpolate ``tau_ff`` linearly between samples (the optimiser's
            piecewise-linear torques) instead of holding each sample.
        track_in_flight: Follow the reference in flight too (a landing plans the flight) instead
            of holding the posture.
        hold_final: After the reference ends in stance, hold its last posture (computed torque
            with K_p, K_d) instead of only damping the joints.
        tau_ff_lead_s: Read the feedforward this long after the controller's time [s]. A
            controller whose torque is held over a period T gives the plan's mean torque over
            that period when it reads a linear torque at T/2 ahead; read at the period's start
            it lags the plan by T/2 (a replay riding the friction cone's edge then exceeded μ
            by 1.5 %).
    """

    def __init__(
        self,
        leg: LegModel,
        actuated_mask,
        t,
        q,
        v,
        a,
        kp: float = 900.0,
        kd: float = 60.0,
        brake_kd: float = 80.0,
        hold_kp: float = 400.0,
        limit_margin_rad: float = 0.05,
        tau_ff=None,
        track_in_flight: bool = False,
        hold_final: bool = False,
        tau_ff_linear: bool = False,
        tau_ff_lead_s: float = 0.0,
    ) -> None:
        self.leg = leg
        self.mask = np.asarray(actuated_mask, bool)
        self.t = np.asarray(t, float)
        self.q, self.v, self.a = (np.asarray(x, float) for x in (q, v, a))
        if self.t.ndim != 1 or np.any(np.diff(self.t) <= 0):
            raise ParameterError("t", "reference times", "must be strictly increasing")
        for name, x in (("q", self.q), ("v", self.v), ("a", self.a)):
            if x.shape != (self.t.size, 3) or not np.all(np.isfinite(x)):
                raise ParameterError(name, x.shape, f"must be finite with shape ({self.t.size}, 3)")
        self.tau_ff = None if tau_ff is None else np.asarray(tau_ff, float)
        if self.tau_ff is not None and self.tau_ff.shape != (self.t.size, 3):
            raise ParameterError("tau_ff", self.tau_ff.shape, f"must have shape ({self.t.size}, 3)")
        self.kp, self.kd, self.brake_kd, self.hold_kp = kp, kd, brake_kd, hold_kp
        self.margin = limit_margin_rad
        self.track_in_flight = bool(track_in_flight)
        self.hold_final = bool(hold_final)
        self.tau_ff_linear = bool(tau_ff_linear)
        self.tau_ff_lead_s = float(tau_ff_lead_s)
        self.mode = Mode.PUSH
        self.hold: np.ndarray | None = None

    def _ref(self, time_s: float):
        i = int(np.clip(np.searchsorted(self.t, time_s, side="right") - 1, 0, self.t.size - 2))
        s = float(np.clip((time_s - self.t[i]) / (self.t[i + 1] - self.t[i]), 0.0, 1.0))
        lerp = lambda x: (1 - s) * x[i] + s * x[i + 1]  # noqa: E731
        return lerp(self.q), lerp(self.v), lerp(self.a)

    def step(self, contact: Contact, q, v, known_force, time_s: float) -> ControlOutput:
        """Joint torques (ankle, knee, hip) for the current state."""
        nb = self.leg.n_base(contact)
        model = self.leg.models[contact]
        t = terms(model, self.leg.datas[contact], q, v)
        passive = list(range(nb)) + [nb + i for i in range(3) if not self.mask[i]]
        H_new, b_new, _ = schur_complement(
            t.H, t.C + t.g - known_force, np.zeros(model.nv), passive
        )
        qj, vj = q[nb:], v[nb:]
        in_ref = time_s <= self.t[-1]
        track = in_ref and (contact != Contact.FLIGHT or self.track_in_flight)
        if self.hold_final and not in_ref and contact != Contact.FLIGHT:
            self.mode = Mode.BRAKE
            acc = self.kp * (self.q[-1] - qj) - self.kd * vj
        elif not track:
            if contact == Contact.FLIGHT and self.mode != Mode.FLIGHT:
                self.mode = Mode.FLIGHT
                lo, hi = self.leg.lower_limits_rad, self.leg.upper_limits_rad
                self.hold = np.clip(qj, lo + self.margin, hi - self.margin)
            elif contact != Contact.FLIGHT:
                self.mode = Mode.BRAKE
            acc = -self.brake_kd * vj
            if self.hold is not None and self.mode == Mode.FLIGHT:
                acc = acc + self.hold_kp * (self.hold - qj)
        else:
            qr, vr, ar = self._ref(time_s)
            fb = self.kp * (qr - qj) + self.kd * (vr - vj)
            if self.tau_ff is not None:
                tf = time_s + self.tau_ff_lead_s
                i = int(np.clip(np.searchsorted(self.t, tf, side="right") - 1, 0, self.t.size - 1))
                ff = self.tau_ff[i]
                if self.tau_ff_linear and i < self.t.size - 1:
                    s = (tf - self.t[i]) / (self.t[i + 1] - self.t[i])
                    ff = ff + min(max(s, 0.0), 1.0) * (self.tau_ff[i + 1] - ff)
                tau = np.zeros(3)
                tau[self.mask] = ff[self.mask] + H_new @ fb[self.mask]
                return ControlOutput(tau, self.mode, float("nan"))
            acc = ar + fb
        tau = np.zeros(3)
        tau[self.mask] = H_new @ acc[self.mask] + b_new
        return ControlOutput(tau, self.mode, float("nan"))
