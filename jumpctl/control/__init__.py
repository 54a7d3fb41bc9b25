"""Controllers of the leg, each a :class:`Controller` the simulator drives.

What they share (:mod:`.base`), the Schur complement of eqs. 20–26 (:mod:`.schur`), the
chapter's squat-jump controller (:mod:`.squat_jump`), the COG controller of eqs. 5–14
(:mod:`.cog`) and the trajectory tracker of optimal plans (:mod:`.tracking`).
"""

from jumpctl.control.base import Controller, ControlOutput, Mode
from jumpctl.control.schur import SchurController, passive_acceleration_map, schur_complement
from jumpctl.control.squat_jump import JumpControllerParams, SquatJumpController
from jumpctl.control.tracking import TrajectoryTracker

__all__ = [
    "Controller",
    "ControlOutput",
    "Mode",
    "schur_complement",
    "passive_acceleration_map",
    "SchurController",
    "SquatJumpController",
    "JumpControllerParams",
    "TrajectoryTracker",
]
