"""What every controller of a jumping leg shares: its step signature and its output.

A controller is any object with ``step(contact, q, v, known_force, time_s) -> ControlOutput``
(:class:`Controller`): the simulator calls it once per control period with the state in the
current contact model's coordinates and the generalised force of everything that is not a
motor (the biarticular link, passive joint springs), and saturates the torques it returns on
the actuators' torque–speed envelopes.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from jumpctl.model.leg import Contact

__all__ = ["Mode", "ControlOutput", "Controller"]


class Mode(enum.IntEnum):
    """Controller mode."""

    PUSH = 0
    BRAKE = 1
    FLIGHT = 2


@dataclass
class ControlOutput:
    """What the controller computed at one step.

    Attributes:
        tau_Nm: Commanded torques (ankle, knee, hip) [N·m] (0 where no motor).
        mode: Controller mode.
        com_height_ref_m: Reference COM height during push-off [m] (NaN otherwise).
    """

    tau_Nm: np.ndarray
    mode: Mode
    com_height_ref_m: float


class Controller(Protocol):
    """The interface the simulator drives (the squat-jump controller, the trajectory tracker)."""

    def step(
        self, contact: Contact, q: np.ndarray, v: np.ndarray, known_force: np.ndarray, time_s: float
    ) -> ControlOutput:
        """Torques for the state (q, v) [rad, rad/s] in ``contact`` coordinates at ``time_s`` [s].

        Args:
            contact: The current contact model.
            q: Configuration in that model's coordinates.
            v: Velocity in that model's coordinates.
            known_force: Generalised force of the link and passive elements [N·m].
            time_s: Time from the start of the run [s].
        """
        ...
