"""The optimal landing: from a flight state to rest on the flat foot.

The chapter models the touchdown impact but stops there.

Phases, each with its own free duration and Hermite–Simpson collocation on inverse dynamics
(the jump's pieces of :mod:`jumpctl.ocp.phases`; no biarticular link — the wire is released
at take-off):

1. **flight** (6-DOF air model): the leg may reposition its joints before touchdown (angular
   momentum about the COM is conserved by the dynamics); ends when the toe reaches the ground
   with the heel above it (foot pitch ≥ 0);
2. **touchdown impact** at the toe, eq. (18) with the toe rows of eq. (19), written without a
   mass-matrix inverse: the impulse acts on the toe's x and z only, so the other rows of the
   generalised momentum are conserved, ``(H v⁺ − H v⁻)[2:] = 0`` with the toe at rest after it;
   the impulse ``(H v⁺ − H v⁻)[:2]`` must push (Λz ≥ 0) and stay in the friction cone;
3. **toe pivot** (foot pitch passive) until the heel reaches the ground;
4. **heel strike**: the foot pitch stops, the joints' momentum rows are conserved, and the
   generalised impulse on the foot pitch must push;
5. **flat foot** until rest: zero velocity and zero acceleration at the end (a static posture
   the motors hold, centre of pressure within the foot).

Every stance node keeps the normal force ≥ 0, the friction cone and (flat foot) the centre of
pressure between heel and toe, at both ends of every interval; the actuator model is the
push-off's (torque–speed line, stall torque, reflected rotor inertia); joint and speed limits;
the trunk within its range.

Objective ``"peak_force"`` (default): the largest vertical ground force (an epigraph
variable), where each rigid impact counts as its impulse spread over ``impact_duration_s``
(the impulses depend on the touchdown posture and velocity, which the flight phase chooses;
a rigid model gives an impact no duration, so some such rating is needed, and it is a
parameter), plus a small torque-effort term; ``"effort"``: Σ |τ|² Δt. Both add a penalty on
torque changes between intervals and across the impacts.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import pinocchio as pin
from jumpctl.ocp.library import PhaseLibrary, heel_z_of_state, impact_functions
from jumpctl.ocp.phases import (
    FixedStart,
    HeelStrike,
    NlpBuilder,
    Phase,
    ToeTouchdown,
    add_phase,
    ipopt_options,
)
from jumpctl.ocp.replay import PhaseClock, landing_reference, replay_landing
from jumpctl.ocp.rows import actuator_lines, add_point_box, contact_rows, cop_rows, trunk_pitch
from jumpctl.ocp.solution import LandingSolution
from jumpctl.ocp.transcription import HermiteSimpson

from jumpctl.exceptions import ParameterError
from jumpctl.model.actuators import ActuatorSet, default_actuators
from jumpctl.model.dynamics import ground_wrench
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.posture import SquatSpec, squat_posture

__all__ = [
    "LandingSettings",
    "LandingOcp",
    "LandingSolution",
    "OBJECTIVES",
    "landing_start",
    "landing_reference",
    "replay_landing",
    "land_jump",
    "solution_arrays",
    "impact_functions",
    "PhaseClock",
]

OBJECTIVES = ("peak_force", "effort")
_PHASES = (Contact.FLIGHT, Contact.TOE_PIVOT, Contact.FLAT_FOOT)


@dataclass(frozen=True)
class LandingSettings:
    """Settings of one optimal-landing problem.

    Attributes:
        nodes: Intervals of the flight, toe-pivot and flat-foot phases.
        actuators: Motors and gears.
        friction_coefficient: μ (ground and impulses).
        friction_margin: The plan keeps |Fx| ≤ μ (1 − margin) Fz and the touchdown impulse
            inside the same cone, the jump's 3 % (``JumpOcpSettings.friction_margin``): planned
            on the cone's edge, the replay of the landing from the default jump reached
            |Fx|/Fz 0.808 (μ = 0.8).
        objective: ``"peak_force"`` or ``"effort"``.
        impact_duration_s: A rigid impact is rated as its impulse spread over this time [s]
            (the peak-force objective counts Λ/Δt of both impacts; without it the optimiser
            would land on a straight leg and let the impact stop the body).
        effort_weight: Weight of Σ |τ|² Δt [1/(N·m²·s)] (the objective with ``"effort"``;
            a regularisation with ``"peak_force"``, in N per N²·m²·s).
        torque_rate_weight: Weight of Σ |Δτ|² between intervals, across the impacts too (a
            replay reaches an impact a little early or late and applies the next phase's
            torques in the old contact for a moment; a jump there makes a force spike).
        duration_bounds_s: (min, max) duration of each phase [s].
        cop_margin_m: The centre of pressure stays this far inside heel and toe while
            flat-footed [m] (a plan on the edge makes the replay's heel tap).
        max_interval_s: Longest interval [s]; caps each phase at nodes × this (long intervals
            let the optimiser feed on discretisation error, e.g. a flight whose COM is not
            ballistic between collocation points). Start the problem shortly before touchdown
            (see :func:`landing_start`).
        trunk_pitch_range_rad: (min, max) trunk pitch in the world [rad].
        final_posture: Squat posture of the guess's end (the optimiser chooses the real one).
        max_iter: IPOPT iteration limit.
        urdf_path: Model URDF (None: the shipped robot).
    """

    nodes: tuple[int, int, int] = (12, 8, 40)
    actuators: ActuatorSet = field(default_factory=default_actuators)
    friction_coefficient: float = 0.8
    friction_margin: float = 0.03
    objective: str = "peak_force"
    impact_duration_s: float = 0.01
    effort_weight: float = 1e-3
    torque_rate_weight: float = 1e-2
    duration_bounds_s: tuple[tuple[float, float], ...] = ((0.0, 1.0), (0.002, 0.15), (0.05, 0.8))
    max_interval_s: float = 0.01
    cop_margin_m: float = 0.01
    trunk_pitch_range_rad: tuple[float, float] = (math.radians(-10.0), math.radians(60.0))
    final_posture: SquatSpec = field(default_factory=SquatSpec)
    max_iter: int = 1000
    urdf_path: str | None = None

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise ParameterError("objective", self.objective, f"must be one of {OBJECTIVES}")
        if len(self.nodes) != 3 or not all(isinstance(n, int) and n >= 2 for n in self.nodes):
            raise ParameterError("nodes", self.nodes, "need three integers >= 2")
        if not (math.isfinite(self.friction_coefficient) and self.friction_coefficient > 0):
            raise ParameterError("friction_coefficient", self.friction_coefficient, "must be > 0")
        if not (math.isfinite(self.friction_margin) and 0 <= self.friction_margin < 0.5):
            raise ParameterError("friction_margin", self.friction_margin, "must be in [0, 0.5)")
        if not (math.isfinite(self.impact_duration_s) and self.impact_duration_s > 0):
            raise ParameterError("impact_duration_s", self.impact_duration_s, "must be > 0 [s]")
        for name in ("effort_weight", "torque_rate_weight"):
            val = getattr(self, name)
            if not (math.isfinite(val) and val >= 0):
                raise ParameterError(name, val, "must be a finite number >= 0")
        for lo, hi in self.duration_bounds_s:
            if not (0 <= lo < hi and math.isfinite(hi)):
                raise ParameterError(
                    "duration_bounds_s", self.duration_bounds_s, "need 0 <= min < max"
                )
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise ParameterError("max_iter", self.max_iter, "must be an integer >= 1")
        if not (math.isfinite(self.max_interval_s) and self.max_interval_s > 0):
            raise ParameterError("max_interval_s", self.max_interval_s, "must be > 0 [s]")
        if not (math.isfinite(self.cop_margin_m) and 0 <= self.cop_margin_m < 0.05):
            raise ParameterError("cop_margin_m", self.cop_margin_m, "must be in [0, 0.05) m")


class LandingOcp:
    """Builds the landing NLP from a flight state; ``solve()`` runs IPOPT.

    Args:
        leg: Leg model carrying the actuators' armature.
        q6: Start configuration in the air (toe x, toe z, pitch, ankle, knee, hip).
        v6: Start velocity.
        settings: Problem settings.
    """

    def __init__(
        self, leg: LegModel, q6: np.ndarray, v6: np.ndarray, settings: LandingSettings
    ) -> None:
        t0 = time.perf_counter()
        self.leg, self.s = leg, settings
        self.q0 = np.asarray(q6, float).copy()
        self.v0 = np.asarray(v6, float).copy()
        if self.q0.shape != (6,) or self.v0.shape != (6,):
            raise ParameterError("start state", (self.q0.shape, self.v0.shape), "need 6-vectors")
        if not (np.all(np.isfinite(self.q0)) and np.all(np.isfinite(self.v0))):
            raise ParameterError("start state", "non-finite", "must be finite")
        if self.q0[1] <= 0:
            raise ParameterError("start toe height", float(self.q0[1]), "must be > 0 (in the air)")
        self.lib = PhaseLibrary(leg, settings.actuators)
        self.transcription = HermiteSimpson()
        self._build()
        self.build_time_s = time.perf_counter() - t0

    def programme(self) -> list[tuple[object, Phase]]:
        """The landing as (transition, phase) pairs: flight, touchdown, toe, heel strike, flat."""
        s = self.s
        touchdown, heel, _, _ = impact_functions(self.lib)
        transitions = (
            FixedStart(np.concatenate([self.q0, self.v0])),
            ToeTouchdown(touchdown, s.friction_coefficient * (1.0 - s.friction_margin)),
            HeelStrike(heel),
        )
        return [
            (tr, Phase(c, s.nodes[p], False, s.duration_bounds_s[p]))
            for p, (tr, c) in enumerate(zip(transitions, _PHASES, strict=True))
        ]

    # ------------------------------------------------------------ the NLP
    def _build(self) -> None:
        s, leg, lib, tr = self.s, self.leg, self.lib, self.transcription
        nlp = NlpBuilder()
        _, _, heel_z, effort = impact_functions(lib)
        lines = actuator_lines(s.actuators)
        span = -float(leg.heel_in_foot[0])
        mu = s.friction_coefficient * (1.0 - s.friction_margin)
        F_peak = ca.MX.sym("F_peak")
        self.i_peak = nlp.add_w(F_peak, 0.0, np.inf)
        self.phases = []
        effort_total, reg = 0, 0
        prev = None
        for p, (transition, phase) in enumerate(self.programme()):
            ph = add_phase(nlp, leg, tr, p, phase, lines, s.max_interval_s)
            self.phases.append(ph)
            c, n, N, X, U, A = ph.contact, ph.n, ph.N, ph.X, ph.U, ph.A
            # start, impacts and continuity
            impulse = transition.add_rows(nlp, prev, ph)
            if isinstance(transition, ToeTouchdown):
                nlp.add_g(F_peak - impulse / s.impact_duration_s, 0.0, np.inf)
            elif isinstance(transition, HeelStrike):
                # the heel force's impulse is the pitch impulse over the heel's lever arm
                nlp.add_g(F_peak - impulse / (span * s.impact_duration_s), 0.0, np.inf)
            tr.add_dynamics(nlp, lib, ph, 0.0, 0.0)
            # path rows at every collocation point (start, middle and end of every interval)
            Xp, Up, (wr, _, _, _, _) = tr.path_points(nlp, lib, ph, 0.0, 0.0)
            trunk = trunk_pitch(leg, c, Xp[:n, :])
            nlp.add_g(trunk, s.trunk_pitch_range_rad[0], s.trunk_pitch_range_rad[1])
            add_point_box(nlp, leg, ph, Xp, Up, lines)
            if c == Contact.FLIGHT:  # the heel above ground, at the nodes and between them
                (hz,) = nlp.call(heel_z, N + 1, X[:6, :])
                nlp.add_g(hz, 0.0, np.inf)
                nlp.add_g(tr.midpoint_call(nlp, lib, ph, heel_z_of_state(lib)), 0.0, np.inf)
                nlp.add_g(X[1, N], 0.0, 0.0)  # the toe reaches the ground ...
                nlp.add_g(X[2, N], 0.0, np.inf)  # ... with the heel above it
            else:
                fx, fz, my = wr[0, :], wr[1, :], wr[2, :]
                rows = [*contact_rows(fx, fz, mu), F_peak - fz]
                if c == Contact.FLAT_FOOT:  # COP inside the foot, with a margin
                    rows += cop_rows(my, fz, span, s.cop_margin_m)
                nlp.add_g(ca.vertcat(*rows), 0.0, np.inf)
            if c == Contact.TOE_PIVOT:
                nlp.add_g(X[0, N], 0.0, 0.0)  # the heel reaches the ground
            if c == Contact.FLAT_FOOT:  # at rest, statically
                nlp.add_g(X[n:, N], 0.0, 0.0)
                nlp.add_g(A[2 * n :, N - 1], 0.0, 0.0)
            (e,) = nlp.call(effort, N, ca.vertcat(U[:, :N], U[:, 1:]), ph.dt)
            effort_total = effort_total + ca.sum2(e)
            if N > 1:
                reg = reg + ca.sumsqr(U[:, 1:] - U[:, :-1])
            if prev is not None:  # across the impacts too: a replay reaches them early or late
                reg = reg + ca.sumsqr(U[:, 0] - prev.U[:, -1])
            prev = ph
        if s.objective == "peak_force":
            f = F_peak + s.effort_weight * effort_total + s.torque_rate_weight * reg
        else:
            f = s.effort_weight * effort_total + s.torque_rate_weight * reg
        self.w, self.nlp, self.derivatives = nlp.finalize(f)
        self.lbw, self.ubw, self.lbg, self.ubg = nlp.bounds()
        # reported quantities as plain functions of w
        touchdown, heel, _, _ = impact_functions(lib)
        Xf, Xt, Xl = (ph.X for ph in self.phases)
        self._report = ca.Function(
            "report",
            [self.w],
            [
                touchdown(Xf[:6, -1], Xf[6:, -1], Xt[4:, 0])[1],
                heel(Xt[:4, -1], Xt[4:, -1], Xl[3:, 0])[1],
            ],
        )
        opts = {"ipopt": ipopt_options(s.max_iter), "print_time": False, **self.derivatives}
        self.solver = ca.nlpsol("landing", "ipopt", self.nlp, opts)

    # ------------------------------------------------------------ guess and solve
    def guess(self, flight_time_scale: float = 1.0, flat_duration_s: float = 0.3) -> np.ndarray:
        """A start for IPOPT.

        Ballistic flight with the joints held, a quick heel drop on the toe, then a smooth
        squat to the settings' final posture on the flat foot.

        Args:
            flight_time_scale: Scale of the ballistic flight time to touchdown.
            flat_duration_s: Duration of the squat on the flat foot [s].
        """
        s, leg = self.s, self.leg
        x = np.zeros(self.w.numel())
        g = leg.gravity_mps2
        z0, vx0, vz0 = self.q0[1], self.v0[0], self.v0[1]
        Tf = (vz0 + math.sqrt(vz0**2 + 2 * g * z0)) / g * flight_time_scale
        q_end = squat_posture(leg, s.final_posture)
        q_td = self.q0[3:]
        durations = [Tf, 0.03, flat_duration_s]
        x[self.i_peak] = 3.0 * leg.mass_kg * g
        for p, ph in enumerate(self.phases):
            c, N = ph.contact, ph.N
            T = float(np.clip(durations[p], *s.duration_bounds_s[p]))
            tn = np.linspace(0.0, T, N + 1)
            tm = np.linspace(0.0, T, 2 * N + 1)  # nodes and midpoints
            if c == Contact.FLIGHT:

                def state(t):
                    q = np.concatenate(
                        [[self.q0[0] + vx0 * t, z0 + vz0 * t - 0.5 * g * t**2, self.q0[2]], q_td]
                    )
                    v = np.array([vx0, vz0 - g * t, 0, 0, 0, 0])
                    return q, v, np.array([0.0, -g, 0, 0, 0, 0])
            elif c == Contact.TOE_PIVOT:
                p0 = max(self.q0[2], 0.0)

                def state(t, p0=p0, T=T):
                    return (
                        np.concatenate([[p0 * (1 - t / T)], q_td]),
                        np.array([-p0 / T, 0, 0, 0]),
                        np.zeros(4),
                    )
            else:
                dq = q_end - q_td

                def state(t, dq=dq, T=T):
                    r = t / T
                    sm, ds, dds = 3 * r**2 - 2 * r**3, 6 * r - 6 * r**2, 6 - 12 * r
                    return q_td + dq * sm, dq * ds / T, dq * dds / T**2

            X = np.array([np.concatenate(state(t)[:2]) for t in tn]).T
            accs = [state(t)[2] for t in tm]
            A = np.array(
                [np.concatenate([accs[2 * i], accs[2 * i + 1], accs[2 * i + 2]]) for i in range(N)]
            ).T
            model, data = leg.models[c], leg.datas[c]
            nb = leg.n_base(c)
            U = np.array([pin.rnea(model, data, *state(tn[i]))[nb:] for i in range(N + 1)]).T
            ph.pack(x, T, X, U, A)
        return np.clip(x, self.lbw, self.ubw)

    def solve(self, x0: np.ndarray | None = None) -> LandingSolution:
        """Run IPOPT (from :meth:`guess` by default); returns the solution also on failure."""
        x0 = self.guess() if x0 is None else x0
        t0 = time.perf_counter()
        res = self.solver(x0=x0, lbx=self.lbw, ubx=self.ubw, lbg=self.lbg, ubg=self.ubg)
        solve_time = time.perf_counter() - t0
        st = self.solver.stats()
        xs = np.asarray(res["x"]).ravel()
        imp_td, imp_heel = (np.asarray(v).ravel() for v in self._report(xs))
        ts, q6s, v6s, taus, durs = [], [], [], [], []
        t_start, toe = 0.0, np.zeros(2)
        fz_max, effort = 0.0, 0.0
        for ph in self.phases:
            c, n, N = ph.contact, ph.n, ph.N
            T, X, U, A = ph.unpack(xs)
            u0, u1 = U[:-1], U[1:]
            effort += T / N * float(np.sum(u0**2 + u0 * u1 + u1**2)) / 3.0
            if c != Contact.FLIGHT:  # the finite ground force at both ends of every interval
                for i in range(N):
                    for x, a in ((X[i], A[i, :n]), (X[i + 1], A[i, 2 * n :])):
                        wr = ground_wrench(self.leg, c, x[:n], x[n:], a, toe)
                        fz_max = max(fz_max, float(wr.force_N[1]))
            if c == Contact.FLIGHT:
                q6, v6 = X[:, :6], X[:, 6:]
                toe = np.array([X[-1, 0], 0.0])
            else:
                nb = self.leg.n_base(c)
                q6 = np.zeros((N + 1, 6))
                v6 = np.zeros((N + 1, 6))
                q6[:, :2] = toe
                q6[:, 3 - nb :] = X[:, :n]
                v6[:, 3 - nb :] = X[:, n:]
            ts.append(t_start + np.linspace(0.0, T, N + 1))
            q6s.append(q6)
            v6s.append(v6)
            taus.append(U)
            durs.append(T)
            t_start += T
        return LandingSolution(
            settings=self.s,
            success=bool(st.get("success", False)),
            status=str(st.get("return_status", "unknown")),
            iterations=int(st.get("iter_count", -1)),
            build_time_s=self.build_time_s,
            solve_time_s=solve_time,
            peak_force_N=fz_max,
            rated_peak_N=float(xs[self.i_peak]) if self.s.objective == "peak_force" else None,
            effort_N2m2s=effort,
            touchdown_impulse_Ns=imp_td,
            heel_impulse_Nms=float(imp_heel[0]),
            durations_s=durs,
            t=ts,
            q6=q6s,
            v6=v6s,
            tau=taus,
            x=xs,
        )


def landing_start(arrays: dict, lead_time_s: float = 0.1) -> tuple[float, np.ndarray, np.ndarray]:
    """The flight state ``lead_time_s`` before a simulated jump's touchdown.

    Args:
        arrays: ``trajectory.npz`` arrays of a jump (``jumpctl simulate`` or ``solve``), whose
            flight ends at the touchdown (the ``phase`` 3 sample).
        lead_time_s: How long before the touchdown the optimiser takes over [s].

    Returns:
        (t, q6, v6) of that sample.

    Raises:
        ParameterError: the trajectory has no flight or no touchdown.
    """
    phase, t = np.asarray(arrays["phase"]), np.asarray(arrays["t"])
    if not (math.isfinite(lead_time_s) and lead_time_s > 0):
        raise ParameterError("lead_time_s", lead_time_s, "must be a finite number > 0 [s]")
    landed = np.flatnonzero(phase == int(Contact.LANDED))
    flight = np.flatnonzero(phase == int(Contact.FLIGHT))
    if landed.size == 0 or flight.size == 0:
        raise ParameterError("trajectory", "phase", "has no flight ending in a touchdown")
    t_td = float(t[landed[0]])
    ok = flight[t[flight] <= t_td - lead_time_s + 1e-12]
    if ok.size == 0:
        raise ParameterError(
            "lead_time_s",
            lead_time_s,
            f"is longer than the jump's flight ({t_td - float(t[flight[0]]):.3f} s from take-off "
            "to touchdown)",
        )
    i = int(ok[-1])
    return float(t[i]), np.asarray(arrays["q"][i], float), np.asarray(arrays["v"][i], float)


def solution_arrays(sol: LandingSolution) -> dict[str, np.ndarray]:
    """The plan's nodes as flat arrays, for ``landing_solution.npz``.

    ``t``, ``q``, ``v`` per node (air coordinates; a phase's boundary node appears twice,
    before and after the impact), ``phase_of_node``, ``tau`` per node (linear in time
    between the nodes of a phase) and ``phase_of_interval`` (0 flight, 1 toe pivot, 2 flat
    foot).
    """
    return {
        "t": np.concatenate(sol.t),
        "q": np.vstack(sol.q6),
        "v": np.vstack(sol.v6),
        "phase_of_node": np.concatenate([np.full(len(x), p) for p, x in enumerate(sol.t)]),
        "tau": np.vstack(sol.tau),
        "phase_of_interval": np.concatenate(
            [np.full(len(x) - 1, p) for p, x in enumerate(sol.tau)]
        ),
    }


def land_jump(
    leg: LegModel,
    jump_summary: dict,
    jump_arrays: dict,
    settings: LandingSettings,
    lead_time_s: float = 0.1,
) -> tuple[dict, dict, LandingSolution]:
    """Optimal landing of a simulated jump, replayed and appended to it.

    Args:
        leg: Leg model carrying the actuators' armature.
        jump_summary: ``summary.json`` of the jump (``jumpctl simulate`` or ``solve``).
        jump_arrays: Its ``trajectory.npz`` arrays (flight ending at the touchdown).
        settings: Landing problem settings.
        lead_time_s: The optimiser takes over this long before the jump's touchdown [s].

    Returns:
        (summary, arrays, solution): the jump's summary with a ``landing`` section (plan,
        solver, replay), the jump's arrays up to the hand-over followed by the replayed
        landing, and the plan.
    """
    t0, q6, v6 = landing_start(jump_arrays, lead_time_s)
    ocp = LandingOcp(leg, q6, v6, settings)
    sol = ocp.solve()
    rep = replay_landing(leg, sol)
    keep = np.asarray(jump_arrays["t"]) < t0 - 1e-12
    arrays = {}
    for k, a in rep.arrays.items():
        a = np.asarray(a)
        before = np.asarray(jump_arrays[k])[keep] if k in jump_arrays else None
        if k == "t":
            a = a + t0
        arrays[k] = a if before is None else np.concatenate([before, a.astype(before.dtype)])
    weight = leg.mass_kg * leg.gravity_mps2
    rs = rep.summary
    for key in ("touchdown_time_s", "heel_strike_time_s", "rest_time_s"):
        if rs.get(key) is not None:
            rs[key] = rs[key] + t0
    plan = {
        "objective": settings.objective,
        "impact_duration_s": settings.impact_duration_s,
        "start_time_s": t0,
        "touchdown_time_s": t0 + sol.durations_s[0],
        "heel_strike_time_s": t0 + sum(sol.durations_s[:2]),
        "rest_time_s": t0 + sum(sol.durations_s),
        "phase_durations_s": sol.durations_s,
        "peak_grf_N": sol.peak_force_N,
        "peak_grf_body_weights": sol.peak_force_N / weight,
        "rated_peak_N": sol.rated_peak_N,
        "touchdown_impulse_Ns": sol.touchdown_impulse_Ns,
        "heel_strike_impulse_Nms": sol.heel_impulse_Nms,
        "effort_N2m2s": sol.effort_N2m2s,
        "touchdown_joint_angles_deg": np.degrees(sol.q6[0][-1, 3:]),
        "touchdown_foot_pitch_deg": float(np.degrees(sol.q6[0][-1, 2])),
        "final_joint_angles_deg": np.degrees(sol.q6[-1][-1, 3:]),
    }
    summary = dict(jump_summary)
    summary["landing"] = {
        "solver": {
            "status": sol.status,
            "optimal": sol.success,
            "iterations": sol.iterations,
            "build_time_s": sol.build_time_s,
            "solve_time_s": sol.solve_time_s,
            "nodes": list(settings.nodes),
            "transcription": HermiteSimpson.description,
        },
        "plan": plan,
        "replay": rs,
        "replay_peak_grf_vs_plan": rs["peak_grf_N"] / max(sol.peak_force_N, 1e-9) - 1.0,
    }
    summary["landing_time_s"] = rs["touchdown_time_s"]
    return summary, arrays, sol
