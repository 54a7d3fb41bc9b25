"""The project's exception hierarchy.

Every error that jumpctl raises on purpose derives from :class:`JumpctlError`, so a caller
can catch the whole family with one ``except``. The subclasses carry the diagnostics a user
needs to fix the input (the offending field and value, the file, the solver status).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

__all__ = [
    "require_finite",
    "JumpctlError",
    "ParameterError",
    "ModelError",
    "SimulationError",
    "ResultFileError",
    "DataError",
    "OutputError",
    "MissingExtraError",
    "ViewerError",
    "OcpError",
]


def require_finite(obj: Any, names: tuple[str, ...], minimum: float | None = 0.0,
                   strict: bool = True) -> None:  # fmt: skip
    """Raise a :class:`ParameterError` for the first attribute of ``obj`` out of range.

    Each attribute must be a finite real number, and above ``minimum`` (``strict``) or at least
    ``minimum`` (None: any finite number). For the ``__post_init__`` of parameter dataclasses.
    """
    for name in names:
        v = getattr(obj, name)
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if ok and minimum is not None:
            ok = v > minimum if strict else v >= minimum
        if not ok:
            bound = "" if minimum is None else f" {'>' if strict else '>='} {minimum:g}"
            raise ParameterError(name, v, f"must be a finite number{bound}")


class JumpctlError(Exception):
    """Root of every error raised by jumpctl."""


class ParameterError(JumpctlError, ValueError):
    """A parameter is out of its valid range.

    Attributes:
        field: Name of the offending parameter (as the user spells it, e.g. ``stiffness_N_per_m``).
        value: The value that was rejected.
        reason: What a valid value looks like.
    """

    def __init__(self, field: str, value: Any, reason: str) -> None:
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"invalid {field}={value!r}: {reason}")


class ModelError(JumpctlError):
    """A robot description (URDF) is missing, malformed or lacks a required frame."""

    def __init__(self, message: str, path: str | None = None) -> None:
        self.path = path
        super().__init__(f"{path}: {message}" if path else message)


class SimulationError(JumpctlError):
    """A simulation could not proceed (non-finite state, singular dynamics).

    Attributes:
        time_s: Simulation time [s] at which the problem occurred, if known.
    """

    def __init__(self, message: str, time_s: float | None = None) -> None:
        self.time_s = time_s
        super().__init__(f"t={time_s:.4f} s: {message}" if time_s is not None else message)


class ResultFileError(JumpctlError):
    """A result directory or file is missing, corrupt or of another kind than expected."""

    def __init__(self, message: str, path: str | None = None) -> None:
        self.path = path
        super().__init__(f"{path}: {message}" if path else message)


class OutputError(JumpctlError):
    """An output path cannot be written (or must not be): names the path and the reason.

    Attributes:
        path: The file or directory.
        reason: Why (permissions, a file in the way, another kind of result, a full disk...).
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")


class DataError(ParameterError):
    """A recording is unusable; names the file and the column or property."""

    def __init__(self, path: str | Path, what: str, reason: str) -> None:
        super().__init__(f"{Path(path).name}: {what}", "", reason)
        self.path = str(path)
        self.what = what

    def __str__(self) -> str:
        return f"{self.path}: {self.what}: {self.reason}"


class ViewerError(JumpctlError):
    """The viewer could not be started (busy port, server failure)."""


class OcpError(JumpctlError):
    """IPOPT did not converge for any start; carries the best (last) iterate.

    Attributes:
        status: IPOPT's return status of the best iterate.
        iterations: Its iteration count.
        solution: The best iterate (an :class:`~jumpctl.ocp.solution.OcpSolution`, not optimal).
    """

    def __init__(self, solution: Any) -> None:
        self.status = solution.status
        self.iterations = solution.iterations
        self.solution = solution
        super().__init__(
            f"IPOPT did not find an optimum from any start (best: {solution.status} after "
            f"{solution.iterations} iterations); the last iterate is not optimal"
        )


class MissingExtraError(JumpctlError):
    """An optional dependency is not installed; names the extra that provides it.

    Attributes:
        package: The missing import.
        extra: The ``jumpctl`` extra that installs it.
    """

    def __init__(self, package: str, extra: str) -> None:
        self.package = package
        self.extra = extra
        super().__init__(
            f"{package} is not installed; install the optional extra with "
            f"pip install 'jumpctl[{extra}]'"
        )
