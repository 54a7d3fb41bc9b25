"""Multi-phase trajectory optimisation of the squat jump (CasADi + IPOPT).

Transcription (``transcription`` setting), both with piecewise-constant motor torques (the
simulator's zero-order hold) and the state at every node:

* ``"collocation"`` (default): **Hermite–Simpson collocation on the inverse dynamics**. The
  accelerations at the start, middle and end of every interval are decision variables and the
  equations of motion are imposed there as RNEA residuals ``M(q) a + h − τ − Q_link = 0``. Why:
  inverse dynamics is a short, low-degree expression, so its exact Hessian is cheap, while
  integrating forward dynamics needs the symbolic solve with the mass matrix, whose nested RK4
  second derivatives were 3/4 of the solve time; the scheme is fourth-order accurate inside an
  interval (the torque is constant there), so the optimum still replays in the simulator. The
  ground wrench follows from the same accelerations.
* ``"shooting"``: **multiple shooting** with ``substeps`` RK4 steps of the SX forward dynamics
  per interval, the simulator's own integrator (kept as an independent second transcription;
  tests check that both reach the same optimum).

Phases (each with its own free duration and N intervals; state continuity at the boundaries):

* ``no_link``: flat foot → toe pivot → toe pivot → take-off (three phases like the others);
* ``flat``: flat foot (link disabled) → flat foot, link engaged at the free activation instant →
  toe pivot with the link → take-off;
* ``toe``: flat foot → toe pivot (link disabled) → toe pivot, link engaged → take-off.

Constraints: the actuator model (torque–speed line from the supply voltage and the current
limit, both linear in torque and speed, checked at both ends of every interval; the rotor
inertia is in the dynamics as armature), joint and speed limits, normal force ≥ 0, friction cone
|Fx| ≤ μ Fz, centre of pressure between heel and toe while flat-footed, heel above ground on the
toe, zero normal force at take-off, joints able to stop in flight before their extension limits
at full motor torque, no horizontal COM velocity at take-off, bounded angular
momentum about the COM at take-off, and the squat start at rest.

The link: rest length L0 = |BC| at the start of its first phase (the activation instant); the
tension T = k (L − L0) + b L̇ is used without the wire's max(·, 0): instead the engaged phases are
constrained to the taut branch (L ≥ L0, T ≥ 0) at every node and in the middle of every
interval. That keeps the NLP smooth; a motion that would
need a slack wire is excluded (the replay simulates the wire exactly, slack included).

Objective: maximise the ballistic COM apex after take-off, z + v_z²/(2g), with a small penalty on
torque changes between intervals.
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
from jumpctl.ocp.structured import StructuredNlp
from jumpctl.ocp.symbolic import SymbolicModel
from jumpctl.ocp.transcription import hermite_simpson, rk4_step

from jumpctl.exceptions import ModelError, ParameterError
from jumpctl.model.actuators import ActuatorSet
from jumpctl.model.dynamics import joint_stop_deceleration
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.posture import SquatSpec, squat_posture

__all__ = [
    "JumpOcpSettings",
    "JumpOcp",
    "PhaseLibrary",
    "actuator_lines",
    "LAYOUTS",
    "TRANSCRIPTIONS",
    "OcpSolution",
    "default_cache_dir",
]

#: Transcriptions by setting value, with the description written to ``summary.json``.
TRANSCRIPTIONS = {
    "collocation": "Hermite-Simpson collocation on inverse dynamics",
    "shooting": "multiple shooting, RK4 on forward dynamics",
}


def default_cache_dir() -> Path:
    """Where compiled problems are kept: ``$JUMPCTL_CACHE`` or ``~/.cache/jumpctl``."""
    env = os.environ.get("JUMPCTL_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "jumpctl"


LAYOUTS: dict[str, tuple[tuple[Contact, bool], ...]] = {
    # the conventional robot has the same three phases (and phase caps) as the link layouts,
    # so that layouts are compared on equal terms
    "no_link": ((Contact.FLAT_FOOT, False), (Contact.TOE_PIVOT, False), (Contact.TOE_PIVOT, False)),
    "flat": ((Contact.FLAT_FOOT, False), (Contact.FLAT_FOOT, True), (Contact.TOE_PIVOT, True)),
    "toe": ((Contact.FLAT_FOOT, False), (Contact.TOE_PIVOT, False), (Contact.TOE_PIVOT, True)),
}


def actuator_lines(acts: ActuatorSet):
    """The actuator model as the NLP's linear constraints.

    Returns:
        (mask, tau_cap, vmax, c0, c1): which joints have a motor; the stall torques [N·m]
        (0 without motor); the no-load speeds [rad/s] (50 without motor); and the torque–speed
        lines hi(ω) = c0 − c1 ω, lo(ω) = −c0 − c1 ω from the supply voltage [N·m, N·m·s].
    """
    mask = acts.actuated_mask
    vmax = np.array(
        [a.no_load_speed_rad_per_s if a is not None else 50.0 for a in acts.joints.values()]
    )
    tau_cap = np.array([a.stall_torque_Nm if a is not None else 0.0 for a in acts.joints.values()])
    c0, c1 = np.zeros(3), np.zeros(3)
    for j, a in enumerate(acts.joints.values()):
        if a is None:
            continue
        mtr = a.motor
        kt, r = mtr.torque_constant_Nm_per_A, mtr.terminal_resistance_ohm
        gain = a.gear_efficiency * a.gear_ratio
        c0[j] = gain * kt * a.voltage_V / r
        c1[j] = gain * kt * kt * a.gear_ratio / r
    return mask, tau_cap, vmax, c0, c1


@dataclass(frozen=True)
class JumpOcpSettings:
    """Settings of one optimal-jump problem.

    Attributes:
        layout: Phase layout, a key of :data:`LAYOUTS`.
        nodes: Intervals per phase (every layout has three phases, so all have the same time
            resolution and the same longest push-off).
        stiffness_N_per_m: Link stiffness [N/m]; None: a decision variable within the bounds.
        stiffness_bounds_N_per_m: (min, max) of the free stiffness [N/m].
        damping_N_s_per_m: Link damping [N·s/m].
        activation_time_s: Fixed activation instant [s]; None: free.
        actuators: Motors and gears.
        friction_coefficient: μ.
        cop_margin_m: The centre of pressure stays this far inside heel and toe while
            flat-footed [m] (a plan on the toe's edge lifts the heel in the replay).
        squat: Start posture (at rest, flat foot).
        phase_duration_bounds_s: Bounds of every phase duration [s].
        max_angular_momentum: Bound on |L_COM| at take-off [kg·m²/s].
        trunk_pitch_range_rad: (min, max) trunk pitch in the world during push-off [rad]; keeps
            the optimiser from a jack-knife trunk swing, which is not the jump this robot does.
        allow_countermovement: If False (a squat jump) the COM may not move down in stance.
        transcription: ``"collocation"`` (Hermite–Simpson on inverse dynamics) or ``"shooting"``
            (RK4 on forward dynamics); see the module docstring.
        substeps: RK4 steps per shooting interval (``"shooting"`` only).
        max_interval_s: Longest interval [s]; bounds every phase to nodes × this, so
            that one RK4 step stays accurate (the optimiser would otherwise exploit the
            integration error of long intervals).
        flight_stop_fraction: Fraction of the ideal deceleration (stall torque over the
            joint's apparent inertia in flight) assumed available to stop each joint before its
            extension limit after take-off; the joints brake together, so less than 1.
        torque_rate_weight: Weight of Σ‖Δτ‖² in the objective [m/(N·m)²].
        max_iter: IPOPT iteration limit.
        free_squat_knee_range_rad: If given, the squat posture is a decision variable too: the
            start is at rest with the knee within this range [rad], the trunk within its range,
            the COM over the foot and the gravity torques within the actuators' stall torques
            (a posture the motors can hold); ``squat`` is then only the initial guess.
        urdf_path: Model URDF (None: the shipped robot; a human model's ``human.urdf``).
        expand: Expand the NLP to SX before solving (faster evaluation).
        ipopt_options: Extra IPOPT options as (name, value) pairs.
    """

    layout: str = "flat"
    nodes: int = 15
    stiffness_N_per_m: float | None = None
    stiffness_bounds_N_per_m: tuple[float, float] = (500.0, 60000.0)
    damping_N_s_per_m: float = 20.0
    activation_time_s: float | None = None
    actuators: ActuatorSet = field(default_factory=ActuatorSet)
    friction_coefficient: float = 0.8
    cop_margin_m: float = 0.01
    squat: SquatSpec = field(default_factory=SquatSpec)
    phase_duration_bounds_s: tuple[float, float] = (0.01, 0.4)
    max_angular_momentum: float = 0.05
    trunk_pitch_range_rad: tuple[float, float] = (math.radians(-10.0), math.radians(45.0))
    allow_countermovement: bool = False
    transcription: str = "collocation"
    substeps: int = 1
    max_interval_s: float = 0.01
    flight_stop_fraction: float = 0.5
    torque_rate_weight: float = 1e-5
    max_iter: int = 1000
    free_squat_knee_range_rad: tuple[float, float] | None = None
    urdf_path: str | None = None
    expand: bool = False
    ipopt_options: tuple[tuple[str, object], ...] = ()

    def __post_init__(self) -> None:
        if self.layout not in LAYOUTS:
            raise ParameterError("layout", self.layout, f"must be one of {sorted(LAYOUTS)}")
        if self.transcription not in TRANSCRIPTIONS:
            raise ParameterError(
                "transcription", self.transcription, f"must be one of {sorted(TRANSCRIPTIONS)}"
            )
        if not (isinstance(self.nodes, int) and self.nodes >= 3):
            raise ParameterError("nodes", self.nodes, "must be an integer >= 3")
        lo, hi = self.stiffness_bounds_N_per_m
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
            raise ParameterError(
                "stiffness_bounds_N_per_m",
                (lo, hi),
                "need 0 < min <= max (min > max is an empty range)",
            )
        k = self.stiffness_N_per_m
        if k is not None and not (math.isfinite(k) and k > 0):
            raise ParameterError("stiffness_N_per_m", k, "must be a finite number > 0")
        t = self.activation_time_s
        if t is not None and not (math.isfinite(t) and t > 0):
            raise ParameterError("activation_time_s", t, "must be a finite number > 0")
        if self.layout == "no_link" and (k is not None or t is not None):
            raise ParameterError(
                "layout", self.layout, "has no link to set a stiffness or time for"
            )
        if not (math.isfinite(self.friction_coefficient) and self.friction_coefficient > 0):
            raise ParameterError("friction_coefficient", self.friction_coefficient, "must be > 0")
        if not (math.isfinite(self.cop_margin_m) and 0 <= self.cop_margin_m < 0.05):
            raise ParameterError("cop_margin_m", self.cop_margin_m, "must be in [0, 0.05) m")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise ParameterError("max_iter", self.max_iter, "must be an integer >= 1")
        r = self.free_squat_knee_range_rad
        if r is not None and not (
            len(r) == 2 and all(math.isfinite(x) for x in r) and 0 <= r[0] < r[1]
        ):
            raise ParameterError("free_squat_knee_range_rad", r, "need 0 <= min < max")

    @property
    def nodes_per_phase(self) -> int:
        """Intervals in each phase of this layout."""
        return int(round(self.nodes * 3 / len(self.phases)))

    @property
    def phases(self) -> tuple[tuple[Contact, bool], ...]:
        """(contact, link engaged) per phase."""
        return LAYOUTS[self.layout]


@dataclass
class OcpSolution:
    """Result of one solve.

    Attributes:
        settings: The problem's settings.
        success: IPOPT reported success.
        status: IPOPT's return status string.
        iterations: IPOPT iterations.
        build_time_s: Time to build the NLP [s].
        solve_time_s: Time in IPOPT [s].
        apex_m: Ballistic COM apex after take-off [m] (objective, without the regularisation).
        stiffness_N_per_m: Link stiffness (None without link).
        activation_time_s: Start of the first link phase [s] (None without link).
        durations_s: Phase durations [s].
        t: Node times [s] (all phases, boundaries once).
        q6: Node configurations in air coordinates (toe x, toe z, pitch, ankle, knee, hip).
        v6: Node velocities in air coordinates.
        tau: Interval torques (n_nodes − 1) × 3 [N·m] (interval i starts at node i).
        phase_of_interval: Phase index of every interval.
        contact_of_node: Contact code of every node.
        x: Raw decision vector (for warm starts).
    """

    settings: JumpOcpSettings
    success: bool
    status: str
    iterations: int
    build_time_s: float
    solve_time_s: float
    apex_m: float
    stiffness_N_per_m: float | None
    activation_time_s: float | None
    durations_s: list[float]
    t: np.ndarray
    q6: np.ndarray
    v6: np.ndarray
    tau: np.ndarray
    phase_of_interval: np.ndarray
    contact_of_node: np.ndarray
    x: np.ndarray


class PhaseLibrary:
    """The SX functions of the phases (collocation intervals, node wrenches, link, ...).

    Each is built once per (contact, link engaged) and cached; shared by :class:`JumpOcp` and
    the landing problem (:mod:`jumpctl.ocp.landing`).

    Args:
        leg: Leg model carrying the actuators' armature.
        settings: Problem settings (transcription, damping, actuators, stopping margin).
    """

    def __init__(self, leg: LegModel, settings: JumpOcpSettings) -> None:
        self.leg = leg
        self.s = settings
        self.sym = {
            c: SymbolicModel(leg.models[c])
            for c in (Contact.FLAT_FOOT, Contact.TOE_PIVOT, Contact.FLIGHT)
        }
        stall = np.array(
            [
                a.stall_torque_Nm if a is not None else 0.0
                for a in settings.actuators.joints.values()
            ]
        )
        self._stop_accel = joint_stop_deceleration(leg, stall, settings.flight_stop_fraction)
        # the equations of motion in units of body weight × standing COM height, so that those
        # of a 4 kg robot and of a 77 kg human are equally well scaled for IPOPT's linear
        # solver (unscaled, MUMPS needed 20× longer on the human landing)
        self.torque_scale_Nm = leg.mass_kg * leg.gravity_mps2 * leg.standing_com_height_m

    def phase_functions(self, c: Contact, link_on: bool) -> dict[str, ca.Function]:
        """The Functions of one phase kind (contact, link engaged), built once and cached."""
        return self._phase_functions(c, link_on)

    # ------------------------------------------------------------ SX pieces
    def _link_fn(self, c: Contact) -> ca.Function:
        """(L, T, Q) = link(q, v, k, L0): length, tension and generalised force (taut branch)."""
        cache = self.__dict__.setdefault("_link_cache", {})
        if c not in cache:
            n = self.leg.models[c].nv
            q, v = ca.SX.sym("q", n), ca.SX.sym("v", n)
            k, L0 = ca.SX.sym("k"), ca.SX.sym("L0")
            sm = self.sym[c]
            d = sm.frame_position("insertion_C")(q) - sm.frame_position("insertion_B")(q)
            L = ca.norm_2(d)
            dL = ca.jacobian(L, q)
            T = k * (L - L0) + self.s.damping_N_s_per_m * (dL @ v)
            cache[c] = ca.Function(
                f"link_{c.name}",
                [q, v, k, L0],
                [L, T, -T * dL.T],
                ["q", "v", "k", "L0"],
                ["L", "T", "Q"],
            )
        return cache[c]

    def _link_terms(self, c: Contact, q, v, k, L0):
        return self._link_fn(c)(q, v, k, L0)

    def _phase_functions(self, c: Contact, link_on: bool) -> dict[str, ca.Function]:
        """The Functions of one phase kind (contact, link engaged), built once.

        Node quantities, the take-off momentum, the link length and the transcription's
        interval function (``colloc``, or ``step`` and ``mid``).
        """
        key = (c, link_on)
        cache = self.__dict__.setdefault("_fn_cache", {})
        if key in cache:
            return cache[key]
        n = self.leg.models[c].nv
        nb = self.leg.n_base(c)
        x = ca.SX.sym("x", 2 * n)
        u = ca.SX.sym("u", 3)
        k = ca.SX.sym("k")
        L0 = ca.SX.sym("L0")
        dt = ca.SX.sym("dt")
        q, v = x[:n], x[n:]
        q6 = ca.vertcat(ca.SX.zeros(3 - nb), q)
        v6 = ca.vertcat(ca.SX.zeros(3 - nb), v)
        air = self.sym[Contact.FLIGHT]
        com = air.com(q6)
        vcom = ca.jacobian(com, q) @ v

        def node_outputs(acc):
            # ground wrench (Fx, Fz, My) from the air model's root rows
            a6 = ca.vertcat(ca.SX.zeros(3 - nb), acc)
            lam = air.rnea(q6, v6, a6)[:3]
            if link_on:
                L, T, _ = self._link_terms(c, q, v, k, L0)
            else:
                L, T = ca.SX(0), ca.SX(0)
            return [lam, L, T, com, vcom]

        names_out = ["wrench", "L", "T", "com", "vcom"]
        fns: dict[str, ca.Function | None] = {}
        if self.s.transcription == "collocation":
            acc = ca.SX.sym("a", n)
            fns["node_a"] = ca.Function(
                f"node_a_{c.name}_{int(link_on)}",
                [x, acc, k, L0],
                node_outputs(acc),
                ["x", "a", "k", "L0"],
                names_out,
            )
            fns["colloc"] = self._collocation_function(c, link_on)
        else:

            def f(xx):
                qq, vv = xx[:n], xx[n:]
                gen = ca.vertcat(ca.SX.zeros(nb), u)
                if link_on:
                    gen = gen + self._link_terms(c, qq, vv, k, L0)[2]
                return ca.vertcat(vv, self.sym[c].forward_dynamics(qq, vv, gen))

            x_next = rk4_step(f, x, dt, self.s.substeps)
            fns["step"] = ca.Function(
                f"step_{c.name}_{int(link_on)}",
                [x, u, dt, k, L0],
                [x_next],
                ["x", "u", "dt", "k", "L0"],
                ["x_next"],
            )
            fns["node"] = ca.Function(
                f"node_{c.name}_{int(link_on)}",
                [x, u, k, L0],
                node_outputs(f(x)[n:]),
                ["x", "u", "k", "L0"],
                names_out,
            )
            if link_on:
                # the taut branch also at the middle of every interval (half an RK4 step): a
                # stiff link that went slack between two nodes would push in the NLP but not
                # in reality
                xm = rk4_step(f, x, 0.5 * dt, self.s.substeps)
                Lm, Tm, _ = self._link_terms(c, xm[:n], xm[n:], k, L0)
                fns["mid"] = ca.Function(
                    f"mid_{c.name}",
                    [x, u, dt, k, L0],
                    [ca.vertcat(Lm - L0, Tm)],
                    ["x", "u", "dt", "k", "L0"],
                    ["taut"],
                )
        # angular momentum about the COM (needed at take-off only): H v = rnea(q, 0, v) - g(q)
        zero6 = ca.SX.zeros(6)
        L_toe = (air.rnea(q6, zero6, v6) - air.rnea(q6, zero6, zero6))[2]
        m = self.leg.mass_kg
        L_com = L_toe - (com[2] * m * vcom[0] - com[0] * m * vcom[2])
        fns["momentum"] = ca.Function(f"momentum_{c.name}", [x], [L_com], ["x"], ["L_com"])
        # ballistic apex of the COM, and the joints' stopping margin in flight:
        # q - q_lo - v^2 / (2 a_max) >= 0 (a_max = stall torque / joint inertia in the air)
        g_acc = self.leg.gravity_mps2
        fns["apex"] = ca.Function(
            f"apex_{c.name}", [x], [com[2] + vcom[2] ** 2 / (2 * g_acc)], ["x"], ["apex"]
        )
        lo_q = self.leg.lower_limits_rad
        stop = [
            q[nb + j] - lo_q[j] - v[nb + j] ** 2 / (2 * self._stop_accel[j])
            for j in np.flatnonzero(self.s.actuators.actuated_mask)
        ]
        fns["stop"] = ca.Function(f"stop_{c.name}", [x], [ca.vertcat(*stop)], ["x"], ["margin"])
        fns["length"] = None
        if link_on:
            fns["length"] = ca.Function(
                f"len_{c.name}", [x], [self._link_terms(c, q, v, 0, 0)[0]], ["x"], ["L"]
            )
        cache[key] = fns
        return fns

    def _collocation_function(self, c: Contact, link_on: bool) -> ca.Function:
        """One Hermite–Simpson interval on inverse dynamics.

        ``(x0, x1, a, u, dt, k, L0) -> (eq, taut)``: ``a`` stacks the accelerations at the
        interval's start, middle and end; ``eq`` (= 0) the 2n defects and the 3n RNEA residuals
        ``rnea(q, v, a) − S u − Q_link`` divided by :attr:`torque_scale_Nm`; ``taut`` (≥ 0) the
        link's L − L0 and tension at the midpoint (empty without link).
        """
        n = self.leg.models[c].nv
        nb = self.leg.n_base(c)
        x0, x1 = ca.SX.sym("x0", 2 * n), ca.SX.sym("x1", 2 * n)
        A, u = ca.SX.sym("a", 3 * n), ca.SX.sym("u", 3)
        k, L0, dt = ca.SX.sym("k"), ca.SX.sym("L0"), ca.SX.sym("dt")
        q0, v0, q1, v1 = x0[:n], x0[n:], x1[:n], x1[n:]
        a0, am, a1 = A[:n], A[n : 2 * n], A[2 * n :]
        defects, qm, vm = hermite_simpson(q0, v0, q1, v1, a0, am, a1, dt)
        rnea = self.sym[c].rnea

        def residual(q, v, a):
            r = rnea(q, v, a) - ca.vertcat(ca.SX.zeros(nb), u)
            if link_on:
                r = r - self._link_terms(c, q, v, k, L0)[2]
            return r / self.torque_scale_Nm

        eq = ca.vertcat(defects, residual(q0, v0, a0), residual(qm, vm, am), residual(q1, v1, a1))
        if link_on:
            Lm, Tm, _ = self._link_terms(c, qm, vm, k, L0)
            taut = ca.vertcat(Lm - L0, Tm)
        else:
            taut = ca.SX.zeros(0)
        return ca.Function(
            f"colloc_{c.name}_{int(link_on)}",
            [x0, x1, A, u, dt, k, L0],
            [eq, taut],
            ["x0", "x1", "a", "u", "dt", "k", "L0"],
            ["eq", "taut"],
        )


class JumpOcp(PhaseLibrary):
    """Builds the NLP of one setting; ``solve(guess)`` runs IPOPT.

    Args:
        leg: Leg model carrying the actuators' armature.
        settings: Problem settings.
        compiled: Generate C code for the NLP and compile it (the first build of a problem
            takes minutes; later builds load the cached library and solve several times
            faster).
        cache_dir: Where compiled problems are kept (default :func:`default_cache_dir`).
    """

    def __init__(
        self,
        leg: LegModel,
        settings: JumpOcpSettings,
        compiled: bool = False,
        cache_dir: str | Path | None = None,
    ) -> None:
        t0 = time.perf_counter()
        super().__init__(leg, settings)
        self.compiled = compiled
        self.cache_dir = Path(cache_dir) if cache_dir else default_cache_dir()
        self.q_squat = squat_posture(leg, settings.squat)
        self._build()
        self.build_time_s = time.perf_counter() - t0

    # ------------------------------------------------------------ the NLP
    def _build(self) -> None:
        s, leg = self.s, self.leg
        N = s.nodes_per_phase
        w, lbw, ubw = [], [], []
        g, lbg, ubg = [], [], []
        self.slices = []
        rec = StructuredNlp()
        k_var = None
        if s.layout != "no_link":
            if s.stiffness_N_per_m is None:
                k_var = ca.MX.sym("k")
                w.append(k_var)
                lbw.append([s.stiffness_bounds_N_per_m[0]])
                ubw.append([s.stiffness_bounds_N_per_m[1]])
                k = k_var
            else:
                k = ca.MX(s.stiffness_N_per_m)
        else:
            k = ca.MX(0.0)
        self.k_var = k_var
        # the link's rest length |BC| at activation: a variable, tied to the first link node
        self.L0_index = None
        if s.layout != "no_link":
            self.L0_index = sum(x.numel() for x in w)
            L0_var = ca.MX.sym("L0")
            w.append(L0_var)
            lbw.append([0.0])
            ubw.append([np.inf])
        lo_q, hi_q = leg.lower_limits_rad, leg.upper_limits_rad
        mask, tau_cap, vmax, c0, c1 = actuator_lines(s.actuators)
        span = -float(leg.heel_in_foot[0])
        mu = s.friction_coefficient
        prev_end = None
        L0 = ca.MX(0.0)
        durations = []
        t_before_link = None
        obj_reg = 0
        x0 = np.concatenate([self.q_squat, np.zeros(3)])
        for p, (c, link_on) in enumerate(s.phases):
            n = leg.models[c].nv
            nb = leg.n_base(c)
            fns = self._phase_functions(c, link_on)
            X = ca.MX.sym(f"X{p}", 2 * n, N + 1)
            U = ca.MX.sym(f"U{p}", 3, N)
            T = ca.MX.sym(f"T{p}")
            durations.append(T)
            start = sum(x.numel() for x in w)
            w += [T, ca.vec(X), ca.vec(U)]
            colloc = s.transcription == "collocation"
            if colloc:  # accelerations at the start, middle and end of every interval
                Acc = ca.MX.sym(f"A{p}", 3 * n, N)
                w.append(ca.vec(Acc))
            lbw.append([s.phase_duration_bounds_s[0]])
            ubw.append([min(s.phase_duration_bounds_s[1], N * s.max_interval_s)])
            qlo = np.concatenate([[0.0] * nb, lo_q])
            qhi = np.concatenate([[math.radians(80.0)] * nb, hi_q])
            vlo = np.concatenate([[-50.0] * nb, -vmax])
            vhi = np.concatenate([[50.0] * nb, vmax])
            xlo = np.tile(np.concatenate([qlo, vlo]), N + 1)
            xhi = np.tile(np.concatenate([qhi, vhi]), N + 1)
            lbw.append(xlo)
            ubw.append(xhi)
            ulo = np.tile(np.where(mask, -tau_cap, 0.0), N)
            uhi = np.tile(np.where(mask, tau_cap, 0.0), N)
            lbw.append(ulo)
            ubw.append(uhi)
            if colloc:
                lbw.append(np.full(3 * n * N, -np.inf))
                ubw.append(np.full(3 * n * N, np.inf))
            self.slices.append({"start": start, "n": n, "contact": c, "link": link_on})
            if link_on and t_before_link is None:
                t_before_link = sum(durations[:-1], ca.MX(0.0))
                L0 = L0_var
                (length0,) = rec.call(fns["length"], 1, X[:, 0])
                g.append(L0_var - length0)
                lbg.append([0.0])
                ubg.append([0.0])
            # start / continuity
            if prev_end is None and s.free_squat_knee_range_rad is not None:
                q0, klo_khi = X[:n, 0], s.free_squat_knee_range_rad
                g.append(X[n:, 0])  # at rest
                lbg.append(np.zeros(n))
                ubg.append(np.zeros(n))
                g.append(q0[1])  # knee bent within the range
                lbg.append([klo_khi[0]])
                ubg.append([klo_khi[1]])
                # a posture the actuators can hold: gravity torques within the stall torques
                # (zero where a joint has no actuator), COM over the foot
                (tau_g,) = rec.call(
                    self.sym[Contact.FLAT_FOOT].rnea, 1, q0, ca.DM.zeros(n), ca.DM.zeros(n)
                )
                g.append(tau_g)
                lbg.append(np.where(mask, -tau_cap, 0.0))
                ubg.append(np.where(mask, tau_cap, 0.0))
                (com0,) = rec.call(self.sym[Contact.FLIGHT].com, 1, ca.vertcat(ca.DM.zeros(3), q0))
                g.append(com0[0])
                lbg.append([float(leg.heel_in_foot[0])])
                ubg.append([0.0])
            elif prev_end is None:
                g.append(X[:, 0] - x0)
                lbg.append(np.zeros(2 * n))
                ubg.append(np.zeros(2 * n))
            else:
                pe, pn = prev_end
                if pn == n:
                    g.append(X[:, 0] - pe)
                else:  # flat (3) -> toe (4): pitch and its rate start at zero
                    g.append(X[:, 0] - ca.vertcat(0, pe[:pn], 0, pe[pn:]))
                lbg.append(np.zeros(2 * n))
                ubg.append(np.zeros(2 * n))
            dt = T / N
            if colloc:  # Hermite–Simpson on inverse dynamics; the link taut mid-interval
                eq, taut = rec.call(fns["colloc"], N, X[:, :N], X[:, 1:], Acc, U, dt, k, L0)
                g.append(ca.vec(eq))
                lbg.append(np.zeros(eq.numel()))
                ubg.append(np.zeros(eq.numel()))
                if link_on:
                    g.append(ca.vec(taut))
                    lbg.append(np.zeros(taut.numel()))
                    ubg.append(np.full(taut.numel(), np.inf))
            else:  # multiple shooting
                (Xn,) = rec.call(fns["step"], N, X[:, :N], U, dt, k, L0)
                g.append(ca.vec(Xn - X[:, 1:]))
                lbg.append(np.zeros(2 * n * N))
                ubg.append(np.zeros(2 * n * N))
            # node constraints at nodes 0..N-1 with their interval's torque, and at node N of the
            # last phase with the last torque (take-off)
            last = p == len(s.phases) - 1
            Xc = ca.horzcat(X[:, :N], X[:, N]) if last else X[:, :N]
            Uc = ca.horzcat(U, U[:, N - 1]) if last else U
            m_nodes = Xc.shape[1]
            if colloc:  # the start acceleration of every interval; the end one at take-off
                Ac = Acc[:n, :]
                Ac = ca.horzcat(Ac, Acc[2 * n :, N - 1]) if last else Ac
                wr, L, Tn, com, vcom = rec.call(fns["node_a"], m_nodes, Xc, Ac, k, L0)
            else:
                wr, L, Tn, com, vcom = rec.call(fns["node"], m_nodes, Xc, Uc, k, L0)
            fx, fz, my = wr[0, :], wr[1, :], wr[2, :]
            rows = [fz, mu * fz - fx, mu * fz + fx]
            # trunk within its range (no jack-knife swing), no countermovement (a squat jump)
            pitch_row = ca.DM(leg.trunk_pitch_row[c]).T
            trunk = pitch_row @ Xc[:n, :]
            rows += [trunk - s.trunk_pitch_range_rad[0], s.trunk_pitch_range_rad[1] - trunk]
            if not s.allow_countermovement:
                rows += [vcom[2, :]]
            if c == Contact.FLAT_FOOT:  # centre of pressure inside the foot, with a margin
                m_cop = s.cop_margin_m
                rows += [my - m_cop * fz, (span - m_cop) * fz - my]
            if link_on:
                rows += [L - L0, Tn]
            G = ca.vertcat(*rows)
            if last:
                G = G[:, :-1]  # the take-off node is constrained below
            g.append(ca.vec(G))
            lbg.append(np.zeros(G.numel()))
            ubg.append(np.full(G.numel(), np.inf))
            if link_on and last:  # taut at take-off as well
                g.append(ca.vertcat(L[-1] - L0, Tn[-1]))
                lbg.append(np.zeros(2))
                ubg.append(np.full(2, np.inf))
            if link_on and not colloc:
                (M,) = rec.call(fns["mid"], N, X[:, :N], U, dt, k, L0)
                g.append(ca.vec(M))
                lbg.append(np.zeros(M.numel()))
                ubg.append(np.full(M.numel(), np.inf))
            # torque-speed line at both ends of every interval
            for j in np.flatnonzero(mask):
                for col in (slice(0, N), slice(1, N + 1)):
                    wj = X[n + nb + j, col]
                    g.append(ca.vec(U[j, :] - c0[j] + c1[j] * wj))
                    g.append(ca.vec(-U[j, :] - c0[j] - c1[j] * wj))
                    lbg += [np.full(N, -np.inf)] * 2
                    ubg += [np.zeros(N)] * 2
            if N > 1:
                obj_reg = obj_reg + ca.sumsqr(U[:, 1:] - U[:, :-1])
            if last:
                (mom,) = rec.call(fns["momentum"], 1, X[:, N])
                g += [fz[-1], vcom[0, -1], mom]
                lbg += [[0.0], [0.0], [-s.max_angular_momentum]]
                ubg += [[0.0], [0.0], [s.max_angular_momentum]]
                # the joints must be able to stop in flight before their extension limits
                (margin,) = rec.call(fns["stop"], 1, X[:, N])
                g.append(margin)
                lbg.append(np.zeros(margin.numel()))
                ubg.append(np.full(margin.numel(), np.inf))
                (apex,) = rec.call(fns["apex"], 1, X[:, N])
                apex_direct = fns["apex"](X[:, N])
            prev_end = (X[:, N], n)
        if s.activation_time_s is not None:
            g.append(t_before_link)
            lbg.append([s.activation_time_s])
            ubg.append([s.activation_time_s])
        wv = ca.vertcat(*w)
        self.apex_fn = ca.Function("apex", [wv], [apex_direct])
        f = -apex + s.torque_rate_weight * obj_reg
        self.w = wv
        self.lbw = np.concatenate([np.ravel(x) for x in lbw])
        self.ubw = np.concatenate([np.ravel(x) for x in ubw])
        self.lbg = np.concatenate([np.ravel(x) for x in lbg])
        self.ubg = np.concatenate([np.ravel(x) for x in ubg])
        self.t_before_link = (
            ca.Function("t_act", [wv], [t_before_link]) if t_before_link is not None else None
        )
        # exact derivatives assembled from each function's own (see jumpctl.ocp.structured)
        self.nlp, derivatives = rec.finalize(wv, f, ca.vertcat(*g))
        self.derivatives = derivatives
        ipopt = {
            "print_level": 0,
            "max_iter": s.max_iter,
            "tol": 1e-6,
            "acceptable_tol": 1e-4,
            "mu_strategy": "adaptive",
            "sb": "yes",
        }
        ipopt.update(dict(s.ipopt_options))
        opts = {"ipopt": ipopt, "print_time": False, "expand": s.expand, **derivatives}
        if self.compiled:
            opts.pop("expand", None)
            lib = str(self._compiled_library(opts))
            # the library holds the generated nlp_jac_g / nlp_hess_l; do not override them
            # with the interpreted functions
            for name in derivatives:
                opts.pop(name)
            self.solver = ca.nlpsol("jump", "ipopt", lib, opts)
        else:
            self.solver = ca.nlpsol("jump", "ipopt", self.nlp, opts)

    def _cache_key(self) -> str:
        src = Path(__file__).parent
        h = hashlib.sha256()
        for part in (
            repr(self.s),
            ca.__version__,
            self.leg.urdf_path.read_text(),
            (src / "problem.py").read_text(),
            (src / "symbolic.py").read_text(),
            (src / "transcription.py").read_text(),
        ):
            h.update(part.encode())
        return h.hexdigest()[:20]

    def _compiled_library(self, opts: dict) -> Path:
        """Path of the compiled NLP (C code from CasADi, built with the system C compiler).

        Libraries are cached by a hash of the settings, the URDF and this package's source, so
        only the first build of a problem pays for the compilation.
        """
        lib = self.cache_dir / f"jump_{self._cache_key()}.so"
        if lib.is_file():
            return lib
        cc = shutil.which("cc") or shutil.which("gcc")
        if cc is None:
            raise ModelError("compiled=True needs a C compiler (cc or gcc) on the PATH")
        self.cache_dir.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=self.cache_dir) as tmp:
            solver = ca.nlpsol("jump", "ipopt", self.nlp, opts)
            c_file = Path(tmp) / "jump_nlp.c"
            solver.generate_dependencies(c_file.name, {"with_header": False})
            shutil.move(c_file.name, c_file)
            # the assembled derivatives (nlp_jac_g, nlp_hess_l), which the library must export
            # for IPOPT to use them
            cg = ca.CodeGenerator("jump_derivatives.c", {"with_header": False})
            for fn in self.derivatives.values():
                cg.add(fn)
            cg.generate(tmp + os.sep)
            out = Path(tmp) / "jump.so"
            subprocess.run(
                [cc, "-fPIC", "-shared", "-O1", str(c_file), str(Path(tmp) / "jump_derivatives.c")]
                + ["-o", str(out)],
                check=True,
                capture_output=True,
            )
            os.replace(out, lib)
        return lib

    # ------------------------------------------------------------ guesses
    @cached_property
    def n_w(self) -> int:
        """Number of decision variables."""
        return int(self.w.numel())

    def guess_from_trajectory(
        self,
        t: np.ndarray,
        q6: np.ndarray,
        v6: np.ndarray,
        tau: np.ndarray,
        phase_times: list[float],
        stiffness: float | None = None,
    ) -> np.ndarray:
        """Decision vector interpolated from a trajectory (e.g. a simulated jump).

        Args:
            t: Times [s].
            q6: Air-coordinate configurations per sample.
            v6: Air-coordinate velocities per sample.
            tau: Torques (ankle, knee, hip) per sample [N·m].
            phase_times: Duration of each phase [s] (sums to the take-off time).
            stiffness: Initial stiffness if it is a decision variable.
        """
        s = self.s
        x = np.zeros(self.n_w)
        if self.k_var is not None:
            lo, hi = s.stiffness_bounds_N_per_m
            x[0] = np.clip(stiffness if stiffness is not None else math.sqrt(lo * hi), lo, hi)
        t_start = 0.0
        N = s.nodes_per_phase
        for sl, T in zip(self.slices, phase_times, strict=True):
            n, c = sl["n"], sl["contact"]
            nb = self.leg.n_base(c)
            tn = t_start + np.linspace(0.0, T, N + 1)
            qn = np.array([np.interp(tn, t, q6[:, 3 - nb + i]) for i in range(n)])
            vn = np.array([np.interp(tn, t, v6[:, 3 - nb + i]) for i in range(n)])
            if nb == 1:
                qn[0] = np.maximum(qn[0], 0.0)
            X = np.vstack([qn, vn])
            tm = 0.5 * (tn[:-1] + tn[1:])
            U = np.array([np.interp(tm, t, tau[:, j]) for j in range(3)])
            i0 = sl["start"]
            x[i0] = T
            x[i0 + 1 : i0 + 1 + X.size] = X.T.ravel()
            x[i0 + 1 + X.size : i0 + 1 + X.size + U.size] = U.T.ravel()
            if sl["link"] and self.L0_index is not None and x[self.L0_index] == 0.0:
                fn = self._phase_functions(c, True)["length"]
                x[self.L0_index] = float(fn(X[:, 0]))  # |BC| at the guessed activation
            if s.transcription == "collocation":
                # accelerations of the guessed states under the guessed torques (link left out)
                A = self._guess_accelerations(c, X, U)
                j0 = i0 + 1 + X.size + U.size
                x[j0 : j0 + A.size] = A.T.ravel()
            t_start += T
        return np.clip(x, self.lbw, self.ubw)

    def _guess_accelerations(self, c: Contact, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Start, middle and end accelerations per interval (3n × N) by Pinocchio's ABA."""
        model, data = self.leg.models[c], self.leg.datas[c]
        n, nb = model.nv, self.leg.n_base(c)
        out = np.zeros((3 * n, U.shape[1]))
        for i in range(U.shape[1]):
            tau = np.concatenate([np.zeros(nb), U[:, i]])
            a0 = pin.aba(model, data, X[:n, i], X[n:, i], tau)
            a1 = pin.aba(model, data, X[:n, i + 1], X[n:, i + 1], tau)
            out[:, i] = np.concatenate([a0, 0.5 * (a0 + a1), a1])
        return out

    # ------------------------------------------------------------ solve
    def solve(self, x0: np.ndarray) -> OcpSolution:
        """Run IPOPT from ``x0``; returns the solution (also when IPOPT fails)."""
        t0 = time.perf_counter()
        res = self.solver(x0=x0, lbx=self.lbw, ubx=self.ubw, lbg=self.lbg, ubg=self.ubg)
        solve_time = time.perf_counter() - t0
        stats = self.solver.stats()
        xs = np.asarray(res["x"]).ravel()
        return self._unpack(xs, stats, solve_time)

    def _unpack(self, xs: np.ndarray, stats: dict, solve_time: float) -> OcpSolution:
        s = self.s
        N = s.nodes_per_phase
        ts, q6s, v6s, taus, phs, cons = [], [], [], [], [], []
        t_start = 0.0
        durations = []
        for p, sl in enumerate(self.slices):
            n, c = sl["n"], sl["contact"]
            nb = self.leg.n_base(c)
            i0 = sl["start"]
            T = float(xs[i0])
            durations.append(T)
            X = xs[i0 + 1 : i0 + 1 + 2 * n * (N + 1)].reshape(N + 1, 2 * n)
            U = xs[i0 + 1 + 2 * n * (N + 1) : i0 + 1 + 2 * n * (N + 1) + 3 * N].reshape(N, 3)
            tn = t_start + np.linspace(0.0, T, N + 1)
            first = 0 if p == 0 else 1
            for i in range(first, N + 1):
                q6 = np.zeros(6)
                v6 = np.zeros(6)
                q6[3 - nb :] = X[i, :n]
                v6[3 - nb :] = X[i, n:]
                ts.append(tn[i])
                q6s.append(q6)
                v6s.append(v6)
                cons.append(int(c))
            taus += list(U)
            phs += [p] * N
            t_start += T
        k = None
        if s.layout != "no_link":
            k = float(xs[0]) if self.k_var is not None else float(s.stiffness_N_per_m)
        t_act = float(self.t_before_link(xs)) if self.t_before_link is not None else None
        return OcpSolution(
            settings=s,
            success=bool(stats.get("success", False)),
            status=str(stats.get("return_status", "unknown")),
            iterations=int(stats.get("iter_count", -1)),
            build_time_s=self.build_time_s,
            solve_time_s=solve_time,
            apex_m=float(self.apex_fn(xs)),
            stiffness_N_per_m=k,
            activation_time_s=t_act,
            durations_s=durations,
            t=np.array(ts),
            q6=np.array(q6s),
            v6=np.array(v6s),
            tau=np.array(taus),
            phase_of_interval=np.array(phs),
            contact_of_node=np.array(cons),
            x=xs,
        )
