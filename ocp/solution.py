"""The results of the programmes: an optimal jump and an optimal landing."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from jumpctl.ocp.jump import JumpOcpSettings
    from jumpctl.ocp.landing import LandingSettings

__all__ = ["SolverRecord", "OcpSolution", "LandingSolution"]


@dataclass
class SolverRecord:
    """What every solve reports.

    Attributes:
        settings: The problem's settings.
        success: IPOPT reported success.
        status: IPOPT's return status string.
        iterations: IPOPT iterations.
        build_time_s: Time to build the NLP [s].
        solve_time_s: Time in IPOPT [s].
    """

    settings: JumpOcpSettings | LandingSettings
    success: bool
    status: str
    iterations: int
    build_time_s: float
    solve_time_s: float


@dataclass
class OcpSolution(SolverRecord):
    """Result of one jump solve (the fields of :class:`SolverRecord` first).

    Attributes:
        apex_m: Ballistic COM apex of the take-off state [m] (objective, without the
            regularisation).
        stiffness_N_per_m: Link stiffness (None without link).
        activation_time_s: Start of the first link phase [s] (None without link).
        durations_s: Phase durations [s].
        t: Node times [s] (all phases, boundaries once).
        q6: Node configurations in air coordinates (toe x, toe z, pitch, ankle, knee, hip).
        v6: Node velocities in air coordinates.
        tau: Node torques n_nodes × 3 [N·m], linear in time between two nodes (the torque of
            interval i goes from ``tau[i]`` to ``tau[i + 1]``; continuous across phases).
        phase_of_interval: Phase index of every interval.
        contact_of_node: Contact code of every node.
        x: Raw decision vector (for warm starts).
        acc: Hermite–Simpson accelerations of every interval at its start, middle and end,
            (n_intervals × 3 × 6) in air coordinates [m/s², rad/s²] (None for shooting).
        lam_x: IPOPT's multipliers of the variable bounds (for warm starts of the same NLP).
        lam_g: IPOPT's multipliers of the constraint rows (likewise).
    """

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
    acc: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    lam_g: np.ndarray | None = None

    @property
    def n_intervals(self) -> int:
        """Intervals of the plan (all phases)."""
        return len(self.phase_of_interval)

    @property
    def takeoff_node(self) -> int:
        """Index of the take-off node: the last stance node (the plan's last without a flight)."""
        from jumpctl.model.leg import Contact

        stance = np.flatnonzero(np.asarray(self.contact_of_node) != int(Contact.FLIGHT))
        return int(stance[-1])

    @property
    def has_flight(self) -> bool:
        """The plan continues after take-off (a flight phase to the apex)."""
        return self.takeoff_node < len(self.t) - 1


@dataclass
class LandingSolution(SolverRecord):
    """Result of one landing solve (the fields of :class:`SolverRecord` first).

    Attributes:
        peak_force_N: Largest vertical ground force between the impacts [N] (from the
            solution's accelerations by Pinocchio's RNEA).
        rated_peak_N: The peak-force objective: the largest of that force and the impulses
            over ``impact_duration_s`` [N] (None with the effort objective).
        effort_N2m2s: Σ |τ|² Δt [N²·m²·s].
        touchdown_impulse_Ns: Toe impulse (x, z) at touchdown [N·s].
        heel_impulse_Nms: Generalised impulse on the foot pitch at the heel strike [N·m·s].
        durations_s: Phase durations [s].
        t: Node times [s] per phase (list of arrays, N+1 each; boundaries repeated).
        q6: Air configurations per phase (list of (N+1) × 6).
        v6: Air velocities per phase (after the impact at a phase's first node).
        tau: Node torques per phase (list of (N+1) × 3) [N·m], linear in time between two
            nodes (a boundary node appears in both phases, its torque may differ at an impact).
        x: Raw decision vector.
    """

    peak_force_N: float
    rated_peak_N: float | None
    effort_N2m2s: float
    touchdown_impulse_Ns: np.ndarray
    heel_impulse_Nms: float
    durations_s: list[float]
    t: list[np.ndarray]
    q6: list[np.ndarray]
    v6: list[np.ndarray]
    tau: list[np.ndarray]
    x: np.ndarray
