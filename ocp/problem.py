"""Deprecated: the optimal jump under its 0.1 module name (goes in jumpctl 0.3).

The programme now lives in :mod:`jumpctl.ocp.jump` (settings and NLP), its pieces in
:mod:`jumpctl.ocp.phases`, :mod:`jumpctl.ocp.rows`, :mod:`jumpctl.ocp.library` and
:mod:`jumpctl.ocp.transcription`, its result in :mod:`jumpctl.ocp.solution`.
"""

from __future__ import annotations

import warnings

from jumpctl.ocp.compiled import default_cache_dir
from jumpctl.ocp.jump import LAYOUTS, JumpOcp, JumpOcpSettings
from jumpctl.ocp.library import PhaseLibrary
from jumpctl.ocp.rows import actuator_lines
from jumpctl.ocp.solution import OcpSolution
from jumpctl.ocp.transcription import TRANSCRIPTIONS

warnings.warn(
    "jumpctl.ocp.problem is deprecated and goes in jumpctl 0.3; import jumpctl.ocp.jump, "
    "jumpctl.ocp.library, jumpctl.ocp.rows, jumpctl.ocp.solution or jumpctl.ocp.transcription",
    DeprecationWarning,
    stacklevel=2,
)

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
