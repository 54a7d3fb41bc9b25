"""The multistart solve under its old module name (now :mod:`jumpctl.ocp.multistart`)."""

from __future__ import annotations

from jumpctl.ocp.multistart import (
    Candidate,
    SerialExecutor,
    check_feasible_start,
    initial_guess_times,
    solve_jump,
)

from jumpctl.exceptions import OcpError

__all__ = [
    "OcpError",
    "Candidate",
    "SerialExecutor",
    "solve_jump",
    "check_feasible_start",
    "initial_guess_times",
]
