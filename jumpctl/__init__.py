"""jumpctl: dynamics, control and optimal design of jumping legs with a biarticular link.

The folders are the architecture; data flows one way, each layer using only those before it:

``model`` (URDF, contact models, dynamics, impacts, link, actuators) → ``control``
(Schur complement, squat jump, COG tracking, trajectory tracking) → ``sim`` (plant, hybrid
contact loop, robot / human / landing set-ups, summaries) → ``ocp`` (trajectory optimisation)
and ``study`` (recordings, lab sessions, sweeps) → ``io`` (result files) → ``report`` and
``viewer`` (read files only) → ``cli``.
"""

from jumpctl import _compat
from jumpctl.exceptions import (
    JumpctlError,
    ModelError,
    ParameterError,
    ResultFileError,
    SimulationError,
)
from jumpctl.io.results import load_result, write_result
from jumpctl.model.actuators import Actuator, ActuatorSet, DCMotor, default_actuators
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.link import Activation, LinkParams
from jumpctl.sim.robot import SimulationConfig, SimulationResult, simulate

__version__ = "0.2.0"

_compat.install()

__all__ = [
    "__version__",
    "LegModel",
    "Contact",
    "LinkParams",
    "DCMotor",
    "Actuator",
    "ActuatorSet",
    "default_actuators",
    "Activation",
    "SimulationConfig",
    "SimulationResult",
    "simulate",
    "write_result",
    "load_result",
    "JumpctlError",
    "ParameterError",
    "ModelError",
    "SimulationError",
    "ResultFileError",
]
