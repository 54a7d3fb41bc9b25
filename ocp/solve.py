"""The multistart solve under its old module name (now :mod:`jumpctl.ocp.multistart`)."""

from __future__ import annotations

from jumpctl.ocp import multistart as _multistart
from jumpctl.ocp.multistart import *  # noqa: F403

__all__ = list(_multistart.__all__)
