"""The pieces a programme is made of: phases, the transitions between them, the NLP builder.

A programme (the jump of :mod:`jumpctl.ocp.jump`, the landing of :mod:`jumpctl.ocp.landing`) is
a list of ``(transition, phase)`` pairs, in the spirit of crocoddyl's ``createJumpingProblem``:

* a :class:`Phase` is one contact (flat foot, toe pivot, flight) with or without the link, its
  intervals and duration bounds; :func:`add_phase` declares its variables (duration, states,
  torques at the N + 1 nodes, linear in time between them, then the transcription's own) with
  the shared bounds of :mod:`jumpctl.ocp.rows` (a torque within its bounds at both nodes stays
  within them between);
* a transition ties the new phase's first node to what came before: :class:`FixedStart` (a
  given state), :class:`Continuity` (the same state, flat foot → toe pivot mapped),
  :class:`ToeTouchdown` and :class:`HeelStrike` (the impacts, eq. 18, as transitions with
  their own rows);
* the transcription object (:mod:`jumpctl.ocp.transcription`) adds the dynamics and says where
  the path rows are evaluated.

The programmes call these in their own order (IPOPT's iterates depend on the order of the
variables and rows, which is kept as it was when each programme had its own builder).
"""

from __future__ import annotations

import ctypes
import os
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
from jumpctl.ocp.rows import state_bounds, torque_bounds
from jumpctl.ocp.structured import StructuredNlp

from jumpctl.model.leg import Contact, LegModel

__all__ = [
    "Phase",
    "PhaseVars",
    "NlpBuilder",
    "add_phase",
    "FixedStart",
    "Continuity",
    "ToeTouchdown",
    "HeelStrike",
    "ipopt_options",
]


_BLAS_SET: list[bool] = [False]


def one_blas_thread() -> int | None:
    """Run the OpenBLAS bundled with CasADi (IPOPT's MUMPS calls it) on one thread.

    Unless ``OPENBLAS_NUM_THREADS`` is set, when the user's choice stands. On the 2-core
    machine the threaded BLAS made IPOPT's iterates depend on the number of cores (the `toe`
    starts of the default solve took 540 and 822 iterations with two threads, 389 and 257
    with one), and the multistart's worker processes, one per core, spent most of their
    linear-algebra time in the BLAS threads' system calls (50 of 63 s CPU), not computing.
    With one thread the results are the same on every machine.

    Returns:
        The thread count set (1), or None if left as it is (the variable is set, or the
        library is not found).
    """
    if _BLAS_SET[0] or os.environ.get("OPENBLAS_NUM_THREADS"):
        return None
    _BLAS_SET[0] = True
    # the file IPOPT's plugin loads by its soname (the wheel ships copies under other
    # names); loaded here first, the plugin's own load then finds it in memory
    path = Path(ca.__file__).parent / "libcasadi-tp-openblas.so.0"
    try:
        maps = Path("/proc/self/maps").read_text().split()
        path = next((x for x in maps if "libcasadi-tp-openblas" in x), path)
    except OSError:
        pass
    try:
        ctypes.CDLL(str(path)).openblas_set_num_threads(1)
    except (OSError, AttributeError):
        return None
    return 1


#: IPOPT's linear solver and its settings for every programme: MUMPS with the approximate
#: minimum degree ordering and without MUMPS's own row/column scaling. With IPOPT's defaults
#: (ordering chosen by MUMPS, scaling on) MUMPS's factorisations of the jump's indefinite KKT
#: systems delayed many pivots and reported inertias that made IPOPT regularise the Hessian in
#: almost every iteration: one ``toe`` start at a fixed stiffness took 476 iterations and
#: 30.8 s, and 85 iterations and 1.8 s with these (ending higher, 0.5409 against 0.5380 m).
#: The measurements are in the README's speed table (``scripts/bench_ocp.py
#: --linear-solvers``).
LINEAR_SOLVER_OPTIONS: dict[str, object] = {
    "linear_solver": "mumps",
    "mumps_pivot_order": 0,
    "mumps_scaling": 0,
    "mumps_permuting_scaling": 0,
}


def ipopt_options(max_iter: int, extra: tuple[tuple[str, object], ...] = ()) -> dict:
    """IPOPT's options of every programme (quiet, adaptive barrier, tol 1e-6, MUMPS).

    The linear solver's settings are :data:`LINEAR_SOLVER_OPTIONS`; ``extra`` overrides any.
    Also sets CasADi's BLAS to one thread (:func:`one_blas_thread`).
    """
    one_blas_thread()
    ipopt = {
        "print_level": 0,
        "max_iter": max_iter,
        "tol": 1e-6,
        "acceptable_tol": 1e-4,
        "mu_strategy": "adaptive",
        "sb": "yes",
        **LINEAR_SOLVER_OPTIONS,
    }
    ipopt.update(dict(extra))
    return ipopt


class NlpBuilder:
    """Decision variables, constraint rows and their bounds, in the order they are added.

    Nonlinear pieces go through :meth:`call` (recorded for the assembled derivatives of
    :class:`~jumpctl.ocp.structured.StructuredNlp`).
    """

    def __init__(self, native: bool = True) -> None:
        """Start an empty NLP.

        Args:
            native: Compiled evaluation of the recorded functions (see
                :class:`~jumpctl.ocp.structured.StructuredNlp`).
        """
        self.w: list = []
        self.lbw: list = []
        self.ubw: list = []
        self.g: list = []
        self.lbg: list = []
        self.ubg: list = []
        self.rec = StructuredNlp(native)

    @property
    def n_w(self) -> int:
        """Decision variables so far."""
        return sum(x.numel() for x in self.w)

    def add_w(self, sym, lo, hi) -> int:
        """Append a variable block (column-major) with its bounds; returns its first index."""
        start = self.n_w
        self.w.append(ca.vec(sym))
        self.lbw.append(np.ravel(lo))
        self.ubw.append(np.ravel(hi))
        return start

    def add_g(self, expr, lo, hi) -> None:
        """Append constraint rows ``lo ≤ vec(expr) ≤ hi`` (scalars broadcast)."""
        self.g.append(ca.vec(expr))
        n = expr.numel()
        self.lbg.append(np.broadcast_to(lo, (n,)).astype(float))
        self.ubg.append(np.broadcast_to(hi, (n,)).astype(float))

    def call(self, fn: ca.Function, m: int, *args) -> list:
        """``m`` recorded calls of ``fn`` (see :meth:`StructuredNlp.call`)."""
        return self.rec.call(fn, m, *args)

    def finalize(self, f) -> tuple[ca.MX, dict, dict]:
        """(w, nlp, derivatives); sets the bound arrays ``lbw``, ``ubw``, ``lbg``, ``ubg``."""
        wv = ca.vertcat(*self.w)
        nlp, derivatives = self.rec.finalize(wv, f, ca.vertcat(*self.g))
        return wv, nlp, derivatives

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(lbw, ubw, lbg, ubg) as flat arrays."""
        return tuple(np.concatenate(x) for x in (self.lbw, self.ubw, self.lbg, self.ubg))


@dataclass(frozen=True)
class Phase:
    """One contact phase of a programme.

    Attributes:
        contact: Contact model of the phase.
        nodes: Intervals N.
        link: The biarticular link engaged.
        duration_bounds_s: (min, max) duration [s].
        fractions: Length of each interval as a fraction of the phase's duration (``nodes``
            values summing to 1); None: a uniform mesh. Mesh refinement
            (:mod:`jumpctl.ocp.mesh`) splits intervals by editing these.
    """

    contact: Contact
    nodes: int
    link: bool = False
    duration_bounds_s: tuple[float, float] = (0.01, 0.4)
    fractions: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        f = self.fractions
        if f is not None and (len(f) != self.nodes or abs(sum(f) - 1.0) > 1e-9 or min(f) <= 0):
            raise ValueError(f"fractions need {self.nodes} positive values summing to 1: {f}")

    @property
    def node_fractions(self) -> np.ndarray:
        """Times of the N + 1 nodes as fractions of the phase's duration, 0 … 1."""
        if self.fractions is None:
            return np.linspace(0.0, 1.0, self.nodes + 1)
        return np.concatenate([[0.0], np.cumsum(self.fractions)[:-1], [1.0]])


@dataclass
class PhaseVars:
    """A phase's symbols in the NLP and the indices of its blocks in the decision vector."""

    index: int
    phase: Phase
    n: int
    nb: int
    T: ca.MX
    X: ca.MX
    U: ca.MX
    i_T: int
    i_X: int
    i_U: int
    A: ca.MX | None = None
    i_A: int | None = None
    extra: dict = field(default_factory=dict)

    @property
    def contact(self) -> Contact:
        """The phase's contact."""
        return self.phase.contact

    @property
    def link(self) -> bool:
        """The link engaged."""
        return self.phase.link

    @property
    def N(self) -> int:
        """Intervals."""
        return self.phase.nodes

    @property
    def dt(self) -> ca.MX:
        """Interval lengths [s]: T / N, or T times the phase's fractions (1 × N, affine in T)."""
        if self.phase.fractions is None:
            return self.T / self.N
        return self.T * ca.DM(self.phase.fractions).T

    def unpack(self, xs: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray | None]:
        """(T, X (N+1 × 2n), U (N+1 × 3, node torques), A (N × 3n) or None) of a vector."""
        N, n = self.N, self.n
        X = xs[self.i_X : self.i_X + 2 * n * (N + 1)].reshape(N + 1, 2 * n)
        U = xs[self.i_U : self.i_U + 3 * (N + 1)].reshape(N + 1, 3)
        A = None
        if self.i_A is not None:
            A = xs[self.i_A : self.i_A + 3 * n * N].reshape(N, 3 * n)
        return float(xs[self.i_T]), X, U, A

    def pack(self, x: np.ndarray, T: float, X: np.ndarray, U: np.ndarray, A=None) -> None:
        """Write T, X (2n × N+1), U (3 × N+1) and A (3n × N) into the decision vector ``x``."""
        x[self.i_T] = T
        x[self.i_X : self.i_X + X.size] = X.T.ravel()
        x[self.i_U : self.i_U + U.size] = U.T.ravel()
        if A is not None:
            x[self.i_A : self.i_A + A.size] = A.T.ravel()


def add_phase(
    nlp: NlpBuilder,
    leg: LegModel,
    transcription,
    index: int,
    phase: Phase,
    lines,
    max_interval_s: float | None,
) -> PhaseVars:
    """Declare a phase's variables: duration, states, torques, then the transcription's.

    Args:
        nlp: The builder.
        leg: Leg model.
        transcription: Transcription object (adds its own variables, e.g. accelerations).
        index: Phase number (names the symbols).
        phase: The phase.
        lines: :func:`jumpctl.ocp.rows.actuator_lines` of the actuators.
        max_interval_s: Longest interval [s]: the duration is capped at N × this (None: no
            cap; the duration is bounded by ``phase.duration_bounds_s`` only).
    """
    c, N = phase.contact, phase.nodes
    n, nb = leg.models[c].nv, leg.n_base(c)
    mask, tau_cap, vmax, _, _ = lines
    T = ca.MX.sym(f"T{index}")
    X = ca.MX.sym(f"X{index}", 2 * n, N + 1)
    U = ca.MX.sym(f"U{index}", 3, N + 1)  # node torques, linear in time between nodes
    d_lo, d_hi = phase.duration_bounds_s
    if max_interval_s is not None:
        d_hi = min(d_hi, N * max_interval_s)
    i_T = nlp.add_w(T, d_lo, d_hi)
    xlo, xhi = state_bounds(leg, c, vmax)
    i_X = nlp.add_w(X, np.tile(xlo, N + 1), np.tile(xhi, N + 1))
    ulo, uhi = torque_bounds(mask, tau_cap)
    i_U = nlp.add_w(U, np.tile(ulo, N + 1), np.tile(uhi, N + 1))
    ph = PhaseVars(index, phase, n, nb, T, X, U, i_T, i_X, i_U)
    transcription.add_variables(nlp, ph)
    return ph


# ---------------------------------------------------------------------- transitions
@dataclass(frozen=True)
class FixedStart:
    """The first node equals a given state ``x0`` = (q, v) in the phase's coordinates."""

    x0: np.ndarray

    def add_rows(self, nlp: NlpBuilder, prev: PhaseVars | None, ph: PhaseVars) -> None:
        """``X[:, 0] − x0 = 0``."""
        nlp.add_g(ph.X[:, 0] - self.x0, 0.0, 0.0)


@dataclass(frozen=True)
class Continuity:
    """The state and the torque carry over from the previous phase's last node (no impact).

    Flat foot (3 joints) → toe pivot (foot pitch + 3 joints): the pitch and its rate start at
    zero. Toe pivot → flight (toe x, toe z, pitch + 3 joints; the take-off, where the normal
    force has reached zero): the toe starts at the origin at rest. In every case the new base
    coordinates the previous model held fixed start at zero, and so do their rates. The torque
    is continuous too: a motor's current cannot jump, and without an impact nothing calls for
    a step (the plan's torque is then one continuous piecewise-linear history, which is what
    the replay feeds forward).
    """

    def add_rows(self, nlp: NlpBuilder, prev: PhaseVars, ph: PhaseVars) -> None:
        """``X[:, 0] − x_prev(N) = 0`` (mapped between contact models), ``U[:, 0] = U_prev(N)``."""
        nlp.add_g(ph.U[:, 0] - prev.U[:, prev.N], 0.0, 0.0)
        pe, pn = prev.X[:, prev.N], prev.n
        if pn == ph.n:
            nlp.add_g(ph.X[:, 0] - pe, 0.0, 0.0)
        else:
            pad = ca.DM.zeros(ph.n - pn)
            nlp.add_g(ph.X[:, 0] - ca.vertcat(pad, pe[:pn], pad, pe[pn:]), 0.0, 0.0)


@dataclass(frozen=True)
class ToeTouchdown:
    """Flight → toe pivot: the touchdown impact at the toe (eq. 18, toe rows of eq. 19).

    Same posture with the toe now fixed; the generalised momentum conserved except on the
    toe's x and z; the impulse pushes (Λz ≥ 0) within the friction cone.

    Attributes:
        touchdown: The impact function of :func:`jumpctl.ocp.library.impact_functions`.
        friction_coefficient: μ of the impulse.
    """

    touchdown: ca.Function
    friction_coefficient: float

    def add_rows(self, nlp: NlpBuilder, prev: PhaseVars, ph: PhaseVars):
        """The impact rows; returns the vertical impulse Λz [N·s]."""
        Xf, X, mu = prev.X, ph.X, self.friction_coefficient
        nlp.add_g(X[:4, 0] - Xf[2:6, -1], 0.0, 0.0)  # same posture, toe now fixed
        gap, imp = nlp.call(self.touchdown, 1, Xf[:6, -1], Xf[6:, -1], X[4:, 0])
        nlp.add_g(gap, 0.0, 0.0)
        nlp.add_g(ca.vertcat(imp[1], mu * imp[1] - imp[0], mu * imp[1] + imp[0]), 0.0, np.inf)
        return imp[1]


@dataclass(frozen=True)
class HeelStrike:
    """Toe pivot → flat foot: the foot pitch stops; the joints' momentum rows are conserved.

    The generalised impulse on the foot pitch must push.

    Attributes:
        heel_strike: The impact function of :func:`jumpctl.ocp.library.impact_functions`.
    """

    heel_strike: ca.Function

    def add_rows(self, nlp: NlpBuilder, prev: PhaseVars, ph: PhaseVars):
        """The impact rows; returns the pitch impulse [N·m·s]."""
        Xt, X = prev.X, ph.X
        nlp.add_g(X[:3, 0] - Xt[1:4, -1], 0.0, 0.0)
        gap, imp = nlp.call(self.heel_strike, 1, Xt[:4, -1], Xt[4:, -1], X[3:, 0])
        nlp.add_g(gap, 0.0, 0.0)
        nlp.add_g(imp, 0.0, np.inf)
        return imp
