"""jumpctl: dynamics, control and optimal design of jumping legs with a biarticular link.

The folders are the architecture; data flows one way, each layer using only those before it:

``model`` (URDF, contact models, dynamics, impacts, link, actuators) → ``control``
(Schur complement, squat jump, COG tracking, trajectory tracking) → ``sim`` (plant, hybrid
contact loop, robot / human / landing set-ups, summaries) → ``ocp`` (trajectory optimisation)
and ``study`` (recordings, lab sessions, sweeps) → ``io`` (result files) → ``report`` and
``viewer`` (read files only) → ``cli``.

The names below are imported on first use (``import jumpctl`` itself loads neither Pinocchio
nor CasADi), so the command line starts, and answers Ctrl-C, at once.
"""

from __future__ import annotations

import importlib
from typing import Any

from jumpctl import _compat

__version__ = "0.2.0"

_compat.install()

#: public name → the module that defines it
_EXPORTS = {
    "LegModel": "jumpctl.model.leg",
    "Contact": "jumpctl.model.leg",
    "LinkParams": "jumpctl.model.link",
    "Activation": "jumpctl.model.link",
    "DCMotor": "jumpctl.model.actuators",
    "Actuator": "jumpctl.model.actuators",
    "ActuatorSet": "jumpctl.model.actuators",
    "default_actuators": "jumpctl.model.actuators",
    "SimulationConfig": "jumpctl.sim.robot",
    "SimulationResult": "jumpctl.sim.robot",
    "simulate": "jumpctl.sim.robot",
    "write_result": "jumpctl.io.results",
    "load_result": "jumpctl.io.results",
    "JumpctlError": "jumpctl.exceptions",
    "ParameterError": "jumpctl.exceptions",
    "ModelError": "jumpctl.exceptions",
    "SimulationError": "jumpctl.exceptions",
    "ResultFileError": "jumpctl.exceptions",
    "OutputError": "jumpctl.exceptions",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'jumpctl' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
