"""The optional second engine: MuJoCo, imported lazily with an actionable message."""

from __future__ import annotations

import importlib
from types import ModuleType

from jumpctl.exceptions import MissingExtraError

__all__ = ["MissingExtraError", "import_mujoco"]

EXTRA_HINT = "pip install 'jumpctl[mujoco]'"


def import_mujoco() -> ModuleType:
    """The ``mujoco`` module.

    Raises:
        MissingExtraError: MuJoCo is not installed (the ``jumpctl[mujoco]`` extra).
    """
    try:
        return importlib.import_module("mujoco")
    except ImportError as exc:
        raise MissingExtraError("mujoco", "mujoco") from exc
