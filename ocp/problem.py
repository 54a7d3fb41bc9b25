"""The optimal jump under its old module name (kept so that existing imports work).

The programme now lives in :mod:`jumpctl.ocp.jump` (settings and NLP), its pieces in
:mod:`jumpctl.ocp.phases`, :mod:`jumpctl.ocp.rows`, :mod:`jumpctl.ocp.library` and
:mod:`jumpctl.ocp.transcription`, its result in :mod:`jumpctl.ocp.solution`.
"""

from __future__ import annotations

from jumpctl.ocp.compiled import default_cache_dir
from jumpctl.ocp.jump import LAYOUTS, JumpOcp, JumpOcpSettings
from jumpctl.ocp.library import PhaseLibrary
from jumpctl.ocp.rows import actuator_lines
from jumpctl.ocp.solution import OcpSolution
from jumpctl.ocp.transcription import TRANSCRIPTIONS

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
