"""The transcriptions shared by every problem in ``ocp``.

* **Multiple shooting with RK4**: an interval of length dt is integrated with ``substeps``
  classical RK4 steps of the SX dynamics ``xdot = f(x)`` (controls held constant, a zero-order
  hold like the simulator's).
* **Hermite–Simpson collocation on the inverse dynamics** (compressed form) for second-order
  systems: per interval the accelerations at its start, middle and end are decision variables,
  the equations of motion are imposed there as residuals of inverse dynamics
  (``M(q) a + h(q, v) − τ = 0``, no mass-matrix solve), and the states are joined by the
  Hermite–Simpson defects below. The torque is held over the interval, so the motion inside an
  interval is smooth and the scheme keeps its fourth-order accuracy; accelerations may jump at
  the nodes, which is why each interval has its own start and end accelerations.

The same functions transcribe the jump's phases and the small test problems with known optima.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca

__all__ = ["rk4_step", "shooting_function", "hermite_simpson", "collocation_function"]


def rk4_step(f: Callable, x, dt, substeps: int = 1):
    """State after ``dt`` of ``xdot = f(x)`` with ``substeps`` RK4 steps (symbolic)."""
    h = dt / substeps
    for _ in range(substeps):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def shooting_function(
    name: str, f: Callable, nx: int, nu: int, n_params: int = 0, substeps: int = 1
) -> ca.Function:
    """CasADi Function ``(x, u, dt, p) -> x_next`` for dynamics ``f(x, u, p)`` (SX)."""
    x, u = ca.SX.sym("x", nx), ca.SX.sym("u", nu)
    dt, p = ca.SX.sym("dt"), ca.SX.sym("p", n_params)
    x_next = rk4_step(lambda xx: f(xx, u, p), x, dt, substeps)
    return ca.Function(name, [x, u, dt, p], [x_next], ["x", "u", "dt", "p"], ["x_next"])


def hermite_simpson(q0, v0, q1, v1, a0, am, a1, dt):
    """Compressed Hermite–Simpson for ``q̈ = a`` over one interval of length ``dt``.

    Args:
        q0: Position at the start of the interval.
        v0: Velocity at the start.
        q1: Position at the end.
        v1: Velocity at the end.
        a0: Acceleration at the start.
        am: Acceleration in the middle.
        a1: Acceleration at the end.
        dt: Interval length [s].

    Returns:
        (defects, q_mid, v_mid): the 2n defects (zero on a solution) of Simpson's rule for q and
        v, and the midpoint state of the cubic Hermite interpolant (where ``am`` must satisfy
        the equations of motion).
    """
    qm = 0.5 * (q0 + q1) + dt / 8.0 * (v0 - v1)
    vm = 0.5 * (v0 + v1) + dt / 8.0 * (a0 - a1)
    dq = q1 - q0 - dt / 6.0 * (v0 + 4.0 * vm + v1)
    dv = v1 - v0 - dt / 6.0 * (a0 + 4.0 * am + a1)
    return ca.vertcat(dq, dv), qm, vm


def collocation_function(
    name: str, residual: Callable, n: int, nu: int, n_params: int = 0
) -> ca.Function:
    """CasADi Function ``(x0, x1, a, u, dt, p) -> eq`` of one Hermite–Simpson interval.

    ``residual(q, v, a, u, p)`` is the inverse-dynamics residual (n values, zero when the
    equations of motion hold); ``x = (q, v)``; ``a`` stacks the start, middle and end
    accelerations (3n). ``eq`` stacks the 2n defects and the 3n residuals.
    """
    x0, x1 = ca.SX.sym("x0", 2 * n), ca.SX.sym("x1", 2 * n)
    a, u = ca.SX.sym("a", 3 * n), ca.SX.sym("u", nu)
    dt, p = ca.SX.sym("dt"), ca.SX.sym("p", n_params)
    q0, v0, q1, v1 = x0[:n], x0[n:], x1[:n], x1[n:]
    a0, am, a1 = a[:n], a[n : 2 * n], a[2 * n :]
    defects, qm, vm = hermite_simpson(q0, v0, q1, v1, a0, am, a1, dt)
    eq = ca.vertcat(
        defects,
        residual(q0, v0, a0, u, p),
        residual(qm, vm, am, u, p),
        residual(q1, v1, a1, u, p),
    )
    return ca.Function(name, [x0, x1, a, u, dt, p], [eq], ["x0", "x1", "a", "u", "dt", "p"], ["eq"])
