"""Trajectory optimisation (installed as ``jumpctl.ocp``): CasADi programmes on the URDF's model.

A programme is a list of phases (:mod:`.phases`) with transitions between them (continuity, or
an impact), each phase transcribed by a transcription object (:mod:`.transcription`) and
constrained by the shared rows of :mod:`.rows`, on the SX pieces of :mod:`.library` (the
symbolic RNEA/CRBA of :mod:`.symbolic`; exact derivatives assembled per function by
:mod:`.structured`). Two programmes are built from them: the optimal squat jump
(:mod:`.jump`, multistart in :mod:`.multistart`) and the optimal landing (:mod:`.landing`).
:mod:`.presets` sets either up for a model kind (robot or human subject); :mod:`.replay`
re-integrates and re-simulates a plan; :mod:`.checks` samples a plan densely and checks it and
its replay (friction, centre of pressure, joint limits, exact work); :mod:`.mesh` refines a
solved jump's mesh; :mod:`.report` writes a jump's summary.
"""

from jumpctl.ocp.jump import JumpOcp, JumpOcpSettings
from jumpctl.ocp.landing import LandingOcp, LandingSettings, land_jump
from jumpctl.ocp.mesh import refine_jump
from jumpctl.ocp.multistart import solve_jump
from jumpctl.ocp.presets import jump_setup, landing_setup
from jumpctl.ocp.replay import dense_reference, dynamics_gaps, replay, replay_landing
from jumpctl.ocp.solution import LandingSolution, OcpSolution

__all__ = [
    "JumpOcpSettings",
    "JumpOcp",
    "OcpSolution",
    "solve_jump",
    "refine_jump",
    "LandingSettings",
    "LandingOcp",
    "LandingSolution",
    "land_jump",
    "jump_setup",
    "landing_setup",
    "dense_reference",
    "dynamics_gaps",
    "replay",
    "replay_landing",
]
