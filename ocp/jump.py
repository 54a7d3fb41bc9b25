"""The optimal squat jump: a programme of three push-off phases and the flight (CasADi + IPOPT).

Transcription (``transcription`` setting), both with continuous, piecewise-linear motor
torques (a torque at every node, linear in time between nodes, continuous across the phase
boundaries) and the state at every node:

* ``"collocation"`` (default): **Hermite–Simpson collocation on the inverse dynamics**. The
  accelerations at the start, middle and end of every interval are decision variables and the
  equations of motion are imposed there as RNEA residuals ``M(q) a + h − τ − Q_link = 0``. Why:
  inverse dynamics is a short, low-degree expression, so its exact Hessian is cheap, while
  integrating forward dynamics needs the symbolic solve with the mass matrix, whose nested RK4
  second derivatives were 3/4 of the solve time; with the linear torque the control is resolved
  at second order in the mesh and the state at fourth, so the optimum replays in the simulator
  and mesh refinement converges (:mod:`jumpctl.ocp.mesh`). The
  ground wrench follows from the same accelerations.
* ``"shooting"``: **multiple shooting** with ``substeps`` RK4 steps of the SX forward dynamics
  per interval, the simulator's own integrator (kept as an independent second transcription;
  tests check that both reach the same optimum).

Phases (each with its own free duration and N intervals; state and torque continuity at the
boundaries):

* ``no_link``: flat foot → toe pivot → toe pivot → take-off (three phases like the others);
* ``flat``: flat foot (link disabled) → flat foot, link engaged at the free activation instant →
  toe pivot with the link → take-off;
* ``toe``: flat foot → toe pivot (link disabled) → toe pivot, link engaged → take-off;
* then the **flight** (``flight`` setting, default ``"apex"``): the air model with the link
  released, from the take-off state (toe at rest at the origin) to the COM's apex, v_z/g later,
  where the motor joints are at rest; or on to a toe-first touchdown (``"touchdown"``); or
  none (``"none"``, the plan ends at take-off with a stop-before-limit rule instead).

Constraints: the actuator model (torque–speed line from the supply voltage and the current
limit, both linear in torque and speed, checked at both ends of every interval; the rotor
inertia is in the dynamics as armature), joint and speed limits, normal force ≥ 0, friction cone
|Fx| ≤ μ Fz, centre of pressure between heel and toe while flat-footed, heel above ground on the
toe, zero normal force at take-off, no horizontal COM velocity at take-off, bounded angular
momentum about the COM at take-off (optional; the default bound is kept because without it no
landing is found, see ``max_angular_momentum``), the squat start at rest; in flight the joint
and speed limits, the torque–speed line and the heel above ground at every collocation point.

The link: rest length L0 = |BC| at the start of its first phase (the activation instant); the
tension T = k (L − L0) + b L̇ is used without the wire's max(·, 0): instead the engaged phases are
constrained to the taut branch (L ≥ L0, T ≥ 0) at every node and in the middle of every
interval. That keeps the NLP smooth; a motion that would
need a slack wire is excluded (the replay simulates the wire exactly, slack included).

Objective: maximise the ballistic COM apex of the take-off state, z + v_z²/(2g) (exact: the COM
is ballistic in flight), with a small penalty on torque changes between nodes and on the
flight's torque effort (``flight_effort_weight``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
from jumpctl.ocp.compiled import cache_key, compiled_library, default_cache_dir
from jumpctl.ocp.library import PhaseLibrary, heel_z_of_state, impact_functions, shared_library
from jumpctl.ocp.phases import (
    Continuity,
    FixedStart,
    NlpBuilder,
    Phase,
    PhaseVars,
    add_phase,
    ipopt_options,
)
from jumpctl.ocp.rows import (
    actuator_lines,
    add_point_box,
    contact_rows,
    cop_rows,
    taut_rows,
    trunk_pitch,
)
from jumpctl.ocp.solution import OcpSolution
from jumpctl.ocp.transcription import TRANSCRIPTIONS, make_transcription

from jumpctl.exceptions import ParameterError
from jumpctl.model.actuators import ActuatorSet
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.posture import SquatSpec, squat_posture

__all__ = [
    "JumpOcpSettings",
    "JumpOcp",
    "LAYOUTS",
    "FLIGHTS",
    "STIFFNESS_BOUNDS_N_PER_M",
    "TORQUE_RATE_PENALTIES",
    "TORQUE_RATE_REFERENCE_NODES",
    "TORQUE_RATE_REFERENCE_S",
    "FreeSquatStart",
]

#: Forms of the torque-change penalty (``JumpOcpSettings.torque_rate_penalty``).
TORQUE_RATE_PENALTIES = ("phase", "integral", "sum")
#: The interval whose Σ‖Δτ‖² the ``"integral"`` penalty equals on a uniform mesh [s].
TORQUE_RATE_REFERENCE_S = 1e-3
#: Intervals per phase of the uniform mesh whose Σ‖Δτ‖² the ``"phase"`` penalty equals (the
#: default first mesh, ``JumpOcpSettings.nodes``).
TORQUE_RATE_REFERENCE_NODES = 15

#: Default bounds of a free link stiffness by model kind [N/m] (``JumpOcpSettings.model``).
STIFFNESS_BOUNDS_N_PER_M: dict[str, tuple[float, float]] = {
    "biarticular_leg": (500.0, 60000.0),
    "human": (5e4, 5e6),
}

#: What of the flight a jump programme plans, and its flight phases (see
#: :attr:`JumpOcpSettings.flight`).
FLIGHTS = {"touchdown": 2, "apex": 1, "none": 0}

#: Bounds of a flight phase's duration [s]: wide, the rise's is v_z/g and the descent's ends at
#: the touchdown (``phase_duration_bounds_s`` is the push-off's).
FLIGHT_DURATION_BOUNDS_S = (0.01, 1.0)

LAYOUTS: dict[str, tuple[tuple[Contact, bool], ...]] = {
    # the conventional robot has the same three phases (and phase caps) as the link layouts,
    # so that layouts are compared on equal terms
    "no_link": ((Contact.FLAT_FOOT, False), (Contact.TOE_PIVOT, False), (Contact.TOE_PIVOT, False)),
    "flat": ((Contact.FLAT_FOOT, False), (Contact.FLAT_FOOT, True), (Contact.TOE_PIVOT, True)),
    "toe": ((Contact.FLAT_FOOT, False), (Contact.TOE_PIVOT, False), (Contact.TOE_PIVOT, True)),
}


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
        friction_margin: The plan keeps |Fx| ≤ (1 − margin) μ Fz, so that the replay's feedback
            has room: planned on the cone's edge at about one body weight of normal load (the
            toe phase of the default optimum), the replay's ratio reached 0.8126 for μ = 0.8
            (+1.6 %) over 3 ticks. The checks of the plan and of the replay use μ itself.
        cop_margin_m: The centre of pressure stays this far inside heel and toe while
            flat-footed [m] (a plan on the toe's edge lifts the heel in the replay).
        squat: Start posture (at rest, flat foot).
        phase_duration_bounds_s: Bounds of every phase duration [s], (0.01, 0.4) s. Neither is
            a property of the robot; both guard directions in which the optimum is degenerate,
            and their cost is measured. Upper: the one phase that reaches it (the human's
            flat-foot phase; the robot's default optimum ends at 0.044 / 0.290 / 0.010 s,
            but a second one 0.29 % higher, found with ``expand=True``, at 0.400 / 0.316 / 0.010)
            spends the time on a slow shift of the posture before the push; without the bound
            it grew to 1.52 s for +0.16 mm of apex (+0.07 %), and on the robot's coarse
            first mesh to 1.7 s, 113 ms intervals whose collocation error the optimiser
            used (dynamics gap 0.23; the refined optimum was 2 % lower, 0.5154 against
            0.5254 m, and its replay did not take off within 2 s). Lower: a phase of zero
            length leaves its intervals with no time to constrain their accelerations; with
            (0, ∞) and a stance-time penalty of 1 mm/s (tried to break the degeneracy above)
            the human's optimum collapsed both toe phases to 0 and "took off" from an 85 ms
            interval with a gap of 1.43 and no jump. The robot's last phase sits on it,
            but in the ``no_link`` layout phases 2 and 3 are the same contact, so their split
            is arbitrary and the bound costs nothing; in ``toe`` it means the link acts for at
            least 10 ms.
        max_angular_momentum: Bound on |L_COM| at take-off [kg·m²/s] (default 0.05); None: no
            bound. It stands for "a body attitude the landing can handle": planned to the
            apex without it, the robot's optimum took off with −0.35 kg·m²/s and
            ``jumpctl land --from`` found no landing (README, "What each modelling choice
            costs"). For a human (about 17 times the robot's mass) the same number is a far
            tighter bound on the rotation.
        trunk_pitch_range_rad: (min, max) trunk pitch in the world during push-off [rad]; keeps
            the optimiser from a jack-knife trunk swing, which is not the jump this robot does.
        allow_countermovement: If False (a squat jump) the COM may not move down in stance.
        transcription: ``"collocation"`` (Hermite–Simpson on inverse dynamics) or ``"shooting"``
            (RK4 on forward dynamics); see the module docstring.
        substeps: RK4 steps per shooting interval (``"shooting"`` only).
        max_interval_s: Longest interval [s]; if given, bounds every phase to nodes × this
            (the old guard against long, inaccurate intervals). None (default): the phase
            durations are bounded by ``phase_duration_bounds_s`` only and the accuracy comes
            from mesh refinement (:mod:`jumpctl.ocp.mesh`).
        mesh: Interval fractions per phase (each a tuple summing to 1; see
            :attr:`jumpctl.ocp.phases.Phase.fractions`); None: ``nodes_per_phase`` uniform
            intervals in every phase.
        flight: What of the flight the programme plans (the air model, link released, the
            motors under their torque–speed lines, joint and speed limits and the heel above
            ground at every collocation point; the leg must brake its joints before their
            limits with the torques it really has, which replaces the stop rule below):

            * ``"touchdown"`` (default): the rise to the apex (t = v_z/g after take-off, the
              COM being ballistic) and the descent to the toe's touchdown, toe first with the
              heel above it (foot pitch ≥ 0) and the trunk within
              ``touchdown_trunk_pitch_range_rad``: the attitude the landing programme
              (:mod:`jumpctl.ocp.landing`) starts from. The angular momentum is conserved in
              flight, so the body's rotation shows at touchdown, not at the apex; planned to
              the apex only, the optimum took off with −0.35 kg·m²/s, tucked to a knee of 139°,
              pitched at −184°/s at the apex and ``jumpctl land --from`` found no landing
              (IPOPT: infeasible).
            * ``"apex"``: the rise only, ending with the motor joints at rest.
            * ``"none"``: the plan ends at take-off, with the stop rule (the problem until 0.1).
        flight_nodes: Intervals of the rise to the apex.
        descent_nodes: Intervals of the descent (``flight="touchdown"``).
        flight_effort_weight: Weight of the flight's torque effort Σ ∫ τ² dt in the objective
            [m/(N²·m²·s)]. The apex is fixed at take-off, so without it every feasible flight
            is optimal and IPOPT returned one that folded the leg onto its knee and hip limits
            (140°, 125°) with the foot pitched to its 80° bound at the apex; the dense plan
            then crossed the limits between collocation points and the mesh did not converge.
            1e-6 makes the flight the least-effort braking and hold (worth ~1e-4 m).
        touchdown_trunk_pitch_range_rad: (min, max) trunk pitch in the world at the planned
            touchdown [rad], the landing programme's own range
            (:attr:`jumpctl.ocp.landing.LandingSettings.trunk_pitch_range_rad`).
        flight_mesh_ratio: Each flight interval is this many times longer than the one before
            (without ``mesh``): the joints brake hard just after take-off and are at rest at the
            apex, so the first mesh is fine where the motion is fast (with 20 uniform intervals
            the first ones had state gaps of 0.26, the last 0.002).
        flight_stop_fraction: With ``flight="none"`` only: fraction of the ideal
            deceleration (stall torque over the joint's apparent inertia in flight) assumed
            available to stop each joint before its extension limit after take-off; the
            joints brake together, so less than 1.
        torque_rate_weight: Weight of the torque-change penalty in the objective [m], the
            torques counted in each motor's stall torque (joints without a motor have none),
            so that one weight regularises a 20 N·m robot and a 300 N·m human alike. A
            regulariser without a physical value, so it is chosen to change the optimum by
            less than its resolution (0.1 % of the apex): 4e-4 m is the largest decade whose
            converged optimum lies within that of one ten times weaker, for both models
            (measured with the ``phase`` penalty, robot / human jump: 4e-3 m 0.5240 /
            0.2551 m, 4e-4 m 0.5450 / 0.2584 m, 4e-5 m 0.5455 / 0.2587 m, 4e-6 m 0.5461 m
            for the robot; apex changes 4e-4 → 4e-5 of 0.05 % and 0.02 %). The robot's weight
            until 0.8 was 4e-3 m (1e-5 m/(N·m)², counted in N·m, which made the human's 300
            times stronger); at 4e-3 m the regulariser costs the robot 4 % of its jump.
        torque_rate_penalty: The torques are counted in stall torques (Δτ/τ_stall) in each
            form. ``"phase"`` (default): the integral of the squared torque rate over each
            phase's normalised time s = t/T, ∫₀¹ ‖dτ/ds‖² ds = Σ_i ‖Δτ_i‖²/f_i (f_i the
            interval's fraction of its phase, exact for the linear torque), divided by
            ``TORQUE_RATE_REFERENCE_NODES``: the old sum on the uniform first mesh of 15
            intervals per phase, the same on every mesh that holds the same torque (the
            optimum converges under refinement), and, like the sum, independent of the
            phase durations. ``"sum"``: Σ ‖Δτ‖² over the nodes (the default before 0.8); it
            halves when every interval is split, so the objective changed from one
            refinement round to the next and the human's optimum climbed in every round
            (0.2–0.5 %). ``"integral"``: ``TORQUE_RATE_REFERENCE_S`` × ∫ ‖τ̇‖² dt in real
            time; mesh-independent too, but a ramp of Δτ over T costs Δτ²/T, so it rewards
            slow phases: the default robot's flat-foot phase went to its 0.4 s bound
            (0.044 s with the sum) and both of the human's first phases to theirs.
        max_iter: IPOPT iteration limit.
        free_squat_knee_range_rad: If given, the squat posture is a decision variable too: the
            start is at rest with the knee within this range [rad], the trunk within its range,
            the COM over the foot and the gravity torques within the actuators' stall torques
            (a posture the motors can hold); ``squat`` is then only the initial guess.
        urdf_path: Model URDF (None: the shipped robot; a human model's ``human.urdf``).
        model: What the URDF describes, a key of :data:`STIFFNESS_BOUNDS_N_PER_M`
            (``"biarticular_leg"``: a robot, shipped or custom; ``"human"``); written to
            ``summary.json`` as ``model``.
        expand: Expand the NLP to SX before solving (faster evaluation).
        ipopt_options: Extra IPOPT options as (name, value) pairs.
    """

    layout: str = "flat"
    nodes: int = 15
    stiffness_N_per_m: float | None = None
    stiffness_bounds_N_per_m: tuple[float, float] = STIFFNESS_BOUNDS_N_PER_M["biarticular_leg"]
    damping_N_s_per_m: float = 20.0
    activation_time_s: float | None = None
    actuators: ActuatorSet = field(default_factory=ActuatorSet)
    friction_coefficient: float = 0.8
    friction_margin: float = 0.03
    cop_margin_m: float = 0.01
    squat: SquatSpec = field(default_factory=SquatSpec)
    phase_duration_bounds_s: tuple[float, float] = (0.01, 0.4)
    max_angular_momentum: float | None = 0.05
    trunk_pitch_range_rad: tuple[float, float] = (math.radians(-10.0), math.radians(45.0))
    allow_countermovement: bool = False
    transcription: str = "collocation"
    substeps: int = 1
    max_interval_s: float | None = None
    mesh: tuple[tuple[float, ...], ...] | None = None
    flight: str = "apex"
    flight_nodes: int = 20
    descent_nodes: int = 10
    flight_mesh_ratio: float = 1.15
    flight_effort_weight: float = 1e-6
    touchdown_trunk_pitch_range_rad: tuple[float, float] = (
        math.radians(-10.0),
        math.radians(60.0),
    )
    flight_stop_fraction: float = 0.5
    torque_rate_weight: float = 4e-4
    torque_rate_penalty: str = "phase"
    max_iter: int = 1000
    free_squat_knee_range_rad: tuple[float, float] | None = None
    urdf_path: str | None = None
    model: str = "biarticular_leg"
    expand: bool = False
    ipopt_options: tuple[tuple[str, object], ...] = ()

    def __post_init__(self) -> None:
        if self.layout not in LAYOUTS:
            raise ParameterError("layout", self.layout, f"must be one of {sorted(LAYOUTS)}")
        if self.transcription not in TRANSCRIPTIONS:
            raise ParameterError(
                "transcription", self.transcription, f"must be one of {sorted(TRANSCRIPTIONS)}"
            )
        if self.model not in STIFFNESS_BOUNDS_N_PER_M:
            raise ParameterError(
                "model", self.model, f"must be one of {sorted(STIFFNESS_BOUNDS_N_PER_M)}"
            )
        if not (isinstance(self.nodes, int) and self.nodes >= 3):
            raise ParameterError("nodes", self.nodes, "must be an integer >= 3")
        if self.flight not in FLIGHTS:
            raise ParameterError("flight", self.flight, f"must be one of {FLIGHTS}")
        for name in ("flight_nodes", "descent_nodes"):
            val = getattr(self, name)
            if not (isinstance(val, int) and val >= 2):
                raise ParameterError(name, val, "must be an integer >= 2")
        r = self.flight_mesh_ratio
        if not (isinstance(r, (int, float)) and math.isfinite(r) and 0.5 <= r <= 2.0):
            raise ParameterError("flight_mesh_ratio", r, "must be a number in [0.5, 2]")
        h = self.max_angular_momentum
        if h is not None and not (math.isfinite(h) and h > 0):
            raise ParameterError("max_angular_momentum", h, "must be None or a number > 0")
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
        if not (math.isfinite(self.friction_margin) and 0 <= self.friction_margin < 0.5):
            raise ParameterError("friction_margin", self.friction_margin, "must be in [0, 0.5)")
        if not (math.isfinite(self.cop_margin_m) and 0 <= self.cop_margin_m < 0.05):
            raise ParameterError("cop_margin_m", self.cop_margin_m, "must be in [0, 0.05) m")
        fw = self.flight_effort_weight
        if not (isinstance(fw, (int, float)) and math.isfinite(fw) and fw >= 0):
            raise ParameterError("flight_effort_weight", fw, "must be a finite number >= 0")
        w = self.torque_rate_weight
        if not (isinstance(w, (int, float)) and math.isfinite(w) and w >= 0):
            raise ParameterError("torque_rate_weight", w, "must be a finite number >= 0 [m]")
        if self.torque_rate_penalty not in TORQUE_RATE_PENALTIES:
            raise ParameterError(
                "torque_rate_penalty",
                self.torque_rate_penalty,
                f"must be one of {', '.join(TORQUE_RATE_PENALTIES)}",
            )
        lo_d, hi_d = self.phase_duration_bounds_s
        if not (math.isfinite(lo_d) and 0 <= lo_d < hi_d):
            raise ParameterError("phase_duration_bounds_s", (lo_d, hi_d), "need 0 <= min < max")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise ParameterError("max_iter", self.max_iter, "must be an integer >= 1")
        mi = self.max_interval_s
        if mi is not None and not (math.isfinite(mi) and mi > 0):
            raise ParameterError("max_interval_s", mi, "must be None or > 0 [s]")
        if self.mesh is not None and len(self.mesh) != len(self.phases):
            raise ParameterError("mesh", self.mesh, f"needs {len(self.phases)} phases")
        r = self.free_squat_knee_range_rad
        if r is not None and not (
            len(r) == 2 and all(math.isfinite(x) for x in r) and 0 <= r[0] < r[1]
        ):
            raise ParameterError("free_squat_knee_range_rad", r, "need 0 <= min < max")

    @property
    def nodes_per_phase(self) -> int:
        """Intervals in each push-off phase of this layout."""
        return int(round(self.nodes * 3 / len(LAYOUTS[self.layout])))

    @property
    def phases(self) -> tuple[tuple[Contact, bool], ...]:
        """(contact, link engaged) per phase: the layout's push-off, then the flight if planned."""
        return (*LAYOUTS[self.layout], *(((Contact.FLIGHT, False),) * FLIGHTS[self.flight]))

    def phase_fractions(self, p: int) -> tuple[float, ...] | None:
        """Interval fractions of phase ``p`` (None: uniform).

        The ``mesh``'s if given; else uniform, and graded by ``flight_mesh_ratio`` in the rise
        to the apex.
        """
        if self.mesh is not None:
            return self.mesh[p]
        if p != self.takeoff_phase + 1 or self.flight_mesh_ratio == 1.0:
            return None
        w = self.flight_mesh_ratio ** np.arange(self.flight_nodes)
        return tuple(float(x) for x in w / w.sum())

    @property
    def takeoff_phase(self) -> int:
        """Index of the phase that ends at take-off (the layout's last)."""
        return len(LAYOUTS[self.layout]) - 1


@dataclass(frozen=True)
class FreeSquatStart:
    """The start posture as a decision variable (the jump's first transition, optional).

    At rest, the knee within ``knee_range_rad`` [rad], a posture the actuators can hold (the
    gravity torques within the stall torques, zero where a joint has no actuator) and the COM
    over the foot.
    """

    knee_range_rad: tuple[float, float]
    lib: PhaseLibrary
    lines: tuple

    def add_rows(self, nlp: NlpBuilder, prev: PhaseVars | None, ph: PhaseVars) -> None:
        """The rows of the free start."""
        n, X, leg = ph.n, ph.X, self.lib.leg
        mask, tau_cap = self.lines[0], self.lines[1]
        q0, klo_khi = X[:n, 0], self.knee_range_rad
        nlp.add_g(X[n:, 0], 0.0, 0.0)  # at rest
        nlp.add_g(q0[1], klo_khi[0], klo_khi[1])  # knee bent within the range
        (tau_g,) = nlp.call(
            self.lib.sym[Contact.FLAT_FOOT].rnea, 1, q0, ca.DM.zeros(n), ca.DM.zeros(n)
        )
        nlp.add_g(tau_g, np.where(mask, -tau_cap, 0.0), np.where(mask, tau_cap, 0.0))
        (com0,) = nlp.call(self.lib.sym[Contact.FLIGHT].com, 1, ca.vertcat(ca.DM.zeros(3), q0))
        nlp.add_g(com0[0], float(leg.heel_in_foot[0]), 0.0)


class JumpOcp:
    """Builds the NLP of one setting; ``solve(guess)`` runs IPOPT.

    Args:
        leg: Leg model carrying the actuators' armature.
        settings: Problem settings.
        compiled: Generate C code for the NLP and compile it (the first build of a problem
            takes minutes; later builds load the cached library and solve several times
            faster).
        cache_dir: Where compiled problems are kept (default
            :func:`~jumpctl.ocp.compiled.default_cache_dir`).
    """

    def __init__(
        self,
        leg: LegModel,
        settings: JumpOcpSettings,
        compiled: bool = False,
        cache_dir: str | Path | None = None,
    ) -> None:
        t0 = time.perf_counter()
        self.leg, self.s = leg, settings
        self.lib = shared_library(
            leg, settings.actuators, settings.damping_N_s_per_m, settings.flight_stop_fraction
        )
        self.transcription = make_transcription(settings.transcription, settings.substeps)
        self.compiled = compiled
        self.cache_dir = Path(cache_dir) if cache_dir else default_cache_dir()
        self.q_squat = squat_posture(leg, settings.squat)
        self._build()
        self.build_time_s = time.perf_counter() - t0

    def programme(self, lines) -> list[tuple[object, Phase]]:
        """The jump as (transition, phase) pairs: the squat start, then continuity."""
        s = self.s
        N = s.nodes_per_phase
        if s.free_squat_knee_range_rad is not None:
            start = FreeSquatStart(s.free_squat_knee_range_rad, self.lib, lines)
        else:
            start = FixedStart(np.concatenate([self.q_squat, np.zeros(3)]))
        out = []
        for p, (c, link_on) in enumerate(s.phases):
            f = s.phase_fractions(p)
            n_default = {s.takeoff_phase + 1: s.flight_nodes, s.takeoff_phase + 2: s.descent_nodes}
            n_default = n_default.get(p, N)
            bounds = FLIGHT_DURATION_BOUNDS_S if c == Contact.FLIGHT else s.phase_duration_bounds_s
            phase = Phase(c, len(f) if f else n_default, link_on, bounds, f)
            out.append((start if p == 0 else Continuity(), phase))
        return out

    # ------------------------------------------------------------ the NLP
    def _build(self) -> None:
        s, leg, lib, tr = self.s, self.leg, self.lib, self.transcription
        # the recorded functions run compiled unless the NLP is expanded or generated whole
        nlp = NlpBuilder(native=not (s.expand or self.compiled))
        self.k_var = None
        if s.layout != "no_link":
            if s.stiffness_N_per_m is None:
                self.k_var = k = ca.MX.sym("k")
                nlp.add_w(k, s.stiffness_bounds_N_per_m[0], s.stiffness_bounds_N_per_m[1])
            else:
                k = ca.MX(s.stiffness_N_per_m)
        else:
            k = ca.MX(0.0)
        # the link's rest length |BC| at activation: a variable, tied to the first link node
        self.L0_index = None
        if s.layout != "no_link":
            L0_var = ca.MX.sym("L0")
            self.L0_index = nlp.add_w(L0_var, 0.0, np.inf)
        lines = actuator_lines(s.actuators)
        span = -float(leg.heel_in_foot[0])
        mu = s.friction_coefficient * (1.0 - s.friction_margin)
        L0 = ca.MX(0.0)
        durations = []
        t_before_link = None
        obj_reg = 0
        prev = None
        vz_takeoff = None
        obj_flight = 0
        self.phases: list[PhaseVars] = []
        programme = self.programme(lines)
        for p, (transition, phase) in enumerate(programme):
            ph = add_phase(nlp, leg, tr, p, phase, lines, s.max_interval_s)
            self.phases.append(ph)
            c, n, N, X, U = ph.contact, ph.n, ph.N, ph.X, ph.U
            durations.append(ph.T)
            if ph.link and t_before_link is None:
                t_before_link = sum(durations[:-1], ca.MX(0.0))
                L0 = L0_var
                (length0,) = nlp.call(lib.length(c), 1, X[:, 0])
                nlp.add_g(L0_var - length0, 0.0, 0.0)
            transition.add_rows(nlp, prev, ph)
            tr.add_dynamics(nlp, lib, ph, k, L0)
            if c == Contact.FLIGHT:
                self._flight_rows(nlp, ph, lines, vz_takeoff, p == s.takeoff_phase + 1)
                obj_reg = obj_reg + self._torque_rate(nlp, ph)
                # ∫ τ² dt of the linear torque, exactly (a recorded call: dt is a variable)
                effort_fn = impact_functions(lib)[3]
                dts = ph.dt if ph.phase.fractions is not None else ca.repmat(ph.dt, 1, N)
                (e,) = nlp.call(effort_fn, N, ca.vertcat(U[:, :N], U[:, 1:]), dts)
                obj_flight = obj_flight + ca.sum2(e)
                prev = ph
                continue
            # path rows at every collocation point (start, middle, end of each interval; the
            # transcription says where those are), the take-off node's contact rows apart
            last = p == s.takeoff_phase
            Xp, Up, (wr, L, Tn, com, vcom) = tr.path_points(nlp, lib, ph, k, L0)
            fx, fz, my = wr[0, :], wr[1, :], wr[2, :]
            ground = contact_rows(fx, fz, mu)
            heel_off = (
                c == Contact.FLAT_FOOT
                and p + 1 < len(programme)
                and programme[p + 1][1].contact == Contact.TOE_PIVOT
            )
            if c == Contact.FLAT_FOOT:  # centre of pressure inside the foot, with a margin
                cop = ca.vertcat(*cop_rows(my, fz, span, s.cop_margin_m))
                if heel_off:
                    # the heel lifts when its force reaches zero: the phase ends with the
                    # centre of pressure at the toe (My = 0). Without this row the plan lifted
                    # the heel with the centre of pressure a margin behind the toe, where the
                    # toe pivot's first acceleration is heel-down; the replay kept the heel
                    # down for 6 ms (a human plan) and then fell back onto it
                    nlp.add_g(cop[:, :-1], 0.0, np.inf)
                    nlp.add_g(my[-1], 0.0, 0.0)
                else:
                    ground.append(cop)
            G = ca.vertcat(*ground)
            nlp.add_g(G[:, :-1] if last else G, 0.0, np.inf)
            # trunk within its range (no jack-knife swing), no countermovement (a squat jump)
            trunk = ca.DM(leg.trunk_pitch_row[c]).T @ Xp[:n, :]
            rows = [trunk - s.trunk_pitch_range_rad[0], s.trunk_pitch_range_rad[1] - trunk]
            if not s.allow_countermovement:
                rows += [vcom[2, :]]
            if ph.link:
                rows += taut_rows(L, Tn, L0)
            nlp.add_g(ca.vertcat(*rows), 0.0, np.inf)
            add_point_box(nlp, leg, ph, Xp, Up, lines)
            obj_reg = obj_reg + self._torque_rate(nlp, ph)
            if last:
                # take-off: no normal force, hence (friction cone) no tangential force
                nlp.add_g(ca.vertcat(fz[-1], fx[-1]), 0.0, 0.0)
                nlp.add_g(vcom[0, -1], 0.0, 0.0)
                if s.max_angular_momentum is not None:
                    (mom,) = nlp.call(lib.momentum(c), 1, X[:, N])
                    nlp.add_g(mom, -s.max_angular_momentum, s.max_angular_momentum)
                if s.flight == "none":
                    # the joints must be able to stop in flight before their extension limits
                    (margin,) = nlp.call(lib.stop_margin(c), 1, X[:, N])
                    nlp.add_g(margin, 0.0, np.inf)
                # the objective: the ballistic apex of the take-off state (exact: the COM is
                # ballistic in flight whatever the joints do)
                (apex,) = nlp.call(lib.apex(c), 1, X[:, N])
                apex_direct = lib.apex(c)(X[:, N])
                vz_takeoff = vcom[2, -1]
            prev = ph
        if s.activation_time_s is not None:
            nlp.add_g(t_before_link, s.activation_time_s, s.activation_time_s)
        f = -apex + s.torque_rate_weight * obj_reg + s.flight_effort_weight * obj_flight
        # exact derivatives assembled from each function's own (see jumpctl.ocp.structured)
        wv, self.nlp, self.derivatives = nlp.finalize(f)
        #: Whether the NLP's Jacobian and Hessian blocks run compiled (see StructuredNlp).
        self.native_derivatives = nlp.rec.native_used
        self.w = wv
        self.lbw, self.ubw, self.lbg, self.ubg = nlp.bounds()
        self.apex_fn = ca.Function("apex", [wv], [apex_direct])
        self.t_before_link = (
            ca.Function("t_act", [wv], [t_before_link]) if t_before_link is not None else None
        )
        ipopt = ipopt_options(s.max_iter, s.ipopt_options)
        opts = {"ipopt": ipopt, "print_time": False, "expand": s.expand, **self.derivatives}
        if self.compiled:
            opts.pop("expand", None)
            key = cache_key(repr(self.s), self.leg.urdf_path.read_text())
            lib_path = compiled_library(
                self.nlp, self.derivatives, opts, self.cache_dir / f"jump_{key}.so"
            )
            # the library holds the generated nlp_jac_g / nlp_hess_l; do not override them
            # with the interpreted functions
            for name in self.derivatives:
                opts.pop(name)
            self.solver = ca.nlpsol("jump", "ipopt", str(lib_path), opts)
        else:
            self.solver = ca.nlpsol("jump", "ipopt", self.nlp, opts)

    def _torque_rate(self, nlp: NlpBuilder, ph: PhaseVars):
        """The phase's torque-change penalty (see ``JumpOcpSettings.torque_rate_penalty``)."""
        stall = self.s.actuators.stall_torques_Nm
        per_stall = ca.DM([1.0 / c if c > 0 else 0.0 for c in stall])
        dU = (ph.U[:, 1:] - ph.U[:, :-1]) * ca.repmat(per_stall, 1, ph.N)
        if self.s.torque_rate_penalty == "sum":
            return ca.sumsqr(dU)
        if self.s.torque_rate_penalty == "phase":
            f = ph.phase.fractions
            f = np.full(ph.N, 1.0 / ph.N) if f is None else np.asarray(f, float)
            w = ca.DM(1.0 / (TORQUE_RATE_REFERENCE_NODES * f)).T
            return ca.sum2(ca.sum1(dU**2) * w)
        du = ca.SX.sym("du", dU.shape[0])
        h = ca.SX.sym("h")
        rate = ca.Function("torque_rate_integral", [du, h], [ca.sumsqr(du) / h])
        N = ph.N
        dts = ph.dt if ph.phase.fractions is not None else ca.repmat(ph.dt, 1, N)
        (r,) = nlp.call(rate, N, dU, dts)  # a recorded call: h is a variable
        return TORQUE_RATE_REFERENCE_S * ca.sum2(r)

    def _flight_rows(self, nlp: NlpBuilder, ph: PhaseVars, lines, vz_takeoff, rise: bool) -> None:
        """A flight phase: the rise to the apex or the descent to touchdown.

        Joint and speed limits and the torque–speed line at every collocation point
        (:func:`~jumpctl.ocp.rows.add_point_box`; the toe above ground is a state bound); the
        heel above ground at the nodes and the midpoints. The rise lasts the COM's rise time
        v_z/g of the take-off velocity (the COM is ballistic), so it ends at the apex; with
        ``flight="apex"`` every joint with a motor is at rest there (the leg has braked within
        the torques it has, and holding that posture keeps it inside its limits). The descent
        ends at the toe's touchdown with the heel above ground and the trunk within
        ``touchdown_trunk_pitch_range_rad``.
        """
        lib, tr, leg, s = self.lib, self.transcription, self.leg, self.s
        N, X, n = ph.N, ph.X, ph.n
        Xp, Up, _ = tr.path_points(nlp, lib, ph, 0.0, 0.0)
        add_point_box(nlp, leg, ph, Xp, Up, lines)
        heel_z = heel_z_of_state(lib)
        (hz,) = nlp.call(heel_z, N + 1, X)
        nlp.add_g(hz, 0.0, np.inf)
        nlp.add_g(tr.midpoint_call(nlp, lib, ph, heel_z), 0.0, np.inf)
        if rise:
            nlp.add_g(ph.T * leg.gravity_mps2 - vz_takeoff, 0.0, 0.0)
            if s.flight == "apex":
                motors = np.flatnonzero(s.actuators.actuated_mask)
                nlp.add_g(X[n + 3 + motors, N], 0.0, 0.0)
        else:
            nlp.add_g(X[1, N], 0.0, 0.0)  # the toe reaches the ground ...
            nlp.add_g(X[2, N], 0.0, np.inf)  # ... with the heel above it
            lo, hi = s.touchdown_trunk_pitch_range_rad
            nlp.add_g(trunk_pitch(leg, Contact.FLIGHT, X[:n, N]), lo, hi)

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
        flight_start_s: float | None = None,
    ) -> np.ndarray:
        """Decision vector interpolated from a trajectory (e.g. a simulated jump).

        Args:
            t: Times [s].
            q6: Air-coordinate configurations per sample.
            v6: Air-coordinate velocities per sample.
            tau: Torques (ankle, knee, hip) per sample [N·m].
            phase_times: Duration of each phase [s] (the push-off's sum to the take-off time;
                then the flight's, if planned; if left out, the rise and the descent each
                last the trajectory's COM rise time v_z/g at ``flight_start_s``).
            stiffness: Initial stiffness if it is a decision variable.
            flight_start_s: Where the trajectory's own flight starts [s] (its take-off); the
                flight phase's guess is read from there. None: where the push-off phases end.
        """
        s = self.s
        x = np.zeros(self.n_w)
        if self.k_var is not None:
            lo, hi = s.stiffness_bounds_N_per_m
            x[0] = np.clip(stiffness if stiffness is not None else math.sqrt(lo * hi), lo, hi)
        t_start = 0.0
        phase_times = list(phase_times)
        n_flight = len(self.phases) - len(phase_times)
        if n_flight > 0 and len(phase_times) == s.takeoff_phase + 1:
            t0 = sum(phase_times) if flight_start_s is None else flight_start_s
            air, d = self.leg.models[Contact.FLIGHT], self.leg.datas[Contact.FLIGHT]
            q0 = np.array([np.interp(t0, t, q6[:, i]) for i in range(6)])
            v0 = np.array([np.interp(t0, t, v6[:, i]) for i in range(6)])
            pin.centerOfMass(air, d, q0, v0)
            rise = float(np.clip(d.vcom[0][2] / self.leg.gravity_mps2, 0.02, 1.0))
            phase_times += [rise] * n_flight
        for ph, T in zip(self.phases, phase_times, strict=True):
            n, c, nb = ph.n, ph.contact, ph.nb
            if ph.index == s.takeoff_phase + 1 and flight_start_s is not None:
                t_start = flight_start_s
            tn = t_start + T * ph.phase.node_fractions
            qn = np.array([np.interp(tn, t, q6[:, 3 - nb + i]) for i in range(n)])
            vn = np.array([np.interp(tn, t, v6[:, 3 - nb + i]) for i in range(n)])
            if nb == 1:
                qn[0] = np.maximum(qn[0], 0.0)
            X = np.vstack([qn, vn])
            U = np.array([np.interp(tn, t, tau[:, j]) for j in range(3)])
            if ph.link and self.L0_index is not None and x[self.L0_index] == 0.0:
                x[self.L0_index] = float(self.lib.length(c)(X[:, 0]))  # |BC| at activation
            ph.pack(x, T, X, U, self.transcription.guess_variables(self.leg, ph, X, U))
            t_start += T
        return np.clip(x, self.lbw, self.ubw)

    # ------------------------------------------------------------ solve
    def solve(
        self,
        x0: np.ndarray,
        lam_x0: np.ndarray | None = None,
        lam_g0: np.ndarray | None = None,
    ) -> OcpSolution:
        """Run IPOPT from ``x0``; returns the solution (also when IPOPT fails).

        Args:
            x0: Initial decision vector.
            lam_x0: Initial multipliers of the variable bounds (a warm start of this NLP).
            lam_g0: Initial multipliers of the constraint rows.
        """
        t0 = time.perf_counter()
        duals = {}
        if lam_x0 is not None:
            duals["lam_x0"] = lam_x0
        if lam_g0 is not None:
            duals["lam_g0"] = lam_g0
        res = self.solver(x0=x0, lbx=self.lbw, ubx=self.ubw, lbg=self.lbg, ubg=self.ubg, **duals)
        solve_time = time.perf_counter() - t0
        stats = self.solver.stats()
        xs = np.asarray(res["x"]).ravel()
        sol = self._unpack(xs, stats, solve_time)
        sol.lam_x = np.asarray(res["lam_x"]).ravel()
        sol.lam_g = np.asarray(res["lam_g"]).ravel()
        return sol

    def _unpack(self, xs: np.ndarray, stats: dict, solve_time: float) -> OcpSolution:
        s = self.s
        ts, q6s, v6s, taus, phs, cons, accs = [], [], [], [], [], [], []
        t_start = 0.0
        durations = []
        for p, ph in enumerate(self.phases):
            n, c, N, nb = ph.n, ph.contact, ph.N, ph.nb
            T, X, U, A = ph.unpack(xs)
            durations.append(T)
            if A is not None:  # start, middle, end accelerations, padded to air coordinates
                A3 = A.reshape(N, 3, n)
                accs += list(np.concatenate([np.zeros((N, 3, 6 - n)), A3], axis=2))
            tn = t_start + T * ph.phase.node_fractions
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
            taus += list(U[first:])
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
            acc=np.array(accs) if accs else None,
        )
