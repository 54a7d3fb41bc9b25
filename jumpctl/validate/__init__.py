"""A second physics engine: replay any result in MuJoCo (soft contact) and compare.

Needs the optional extra ``jumpctl[mujoco]``; MuJoCo is imported only when a model is compiled
or replayed, so this package imports without it. :mod:`.mjcf` writes the MJCF from the URDF,
:mod:`.recording` reads a result directory, :mod:`.replay` runs it (open-loop or tracked),
:mod:`.metrics` measures both engines' runs alike, :mod:`.linear` linearises the recorded
stance in the project's own model (its open-loop instability, no MuJoCo needed),
:mod:`.report` writes ``validation.json``.
"""

from jumpctl.validate.engine import MissingExtraError, import_mujoco
from jumpctl.validate.mjcf import ContactSettings, build_mjcf, load_mjcf
from jumpctl.validate.recording import Recording, load_recording
from jumpctl.validate.replay import MujocoRun, TrackingGains, replay
from jumpctl.validate.report import Validation, validate, write_validation

__all__ = [
    "ContactSettings",
    "MissingExtraError",
    "MujocoRun",
    "Recording",
    "TrackingGains",
    "Validation",
    "build_mjcf",
    "import_mujoco",
    "load_mjcf",
    "load_recording",
    "replay",
    "validate",
    "write_validation",
]
