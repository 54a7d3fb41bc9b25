"""The optional second engine: MuJoCo, imported lazily with an actionable message."""

from __future__ import annotations

import importlib
from types import ModuleType

from jumpctl.exceptions import JumpctlError

__all__ = ["MissingExtraError", "import_mujoco"]

EXTRA_HINT = "pip install 'jumpctl[mujoco]'"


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


def import_mujoco() -> ModuleType:
    """The ``mujoco`` module.

    Raises:
        MissingExtraError: MuJoCo is not installed (the ``jumpctl[mujoco]`` extra).
    """
    try:
        return importlib.import_module("mujoco")
    except ImportError as exc:
        raise MissingExtraError("mujoco", "mujoco") from exc
