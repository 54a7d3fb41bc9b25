"""Deprecated module names of jumpctl 0.1, kept importable for one version.

jumpctl 0.2 moved its modules into folders that show the architecture (``model/``,
``control/``, ``sim/``, ``study/``, ``io/``, ``report/``, ``viewer/``, ``cli/``, ``ocp/``).
Importing an old name (``jumpctl.simulation``, ``jumpctl.human_sim``, ...) still works: it
returns the new module itself (so monkeypatching either name patches both) and emits a
:class:`DeprecationWarning` naming the new one. The old names go in jumpctl 0.3.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings

#: old module name → new module name
MOVED: dict[str, str] = {
    "jumpctl.atomic": "jumpctl.io.atomic",
    "jumpctl.results": "jumpctl.io.results",
    "jumpctl.description": "jumpctl.model.description",
    "jumpctl.dynamics": "jumpctl.model.dynamics",
    "jumpctl.impact": "jumpctl.model.impact",
    "jumpctl.link": "jumpctl.model.link",
    "jumpctl.posture": "jumpctl.model.posture",
    "jumpctl.actuators": "jumpctl.model.actuators",
    "jumpctl.anthropometry": "jumpctl.model.anthropometry",
    "jumpctl.human": "jumpctl.model.human",
    "jumpctl.controllers": "jumpctl.control",
    "jumpctl.controllers.jump": "jumpctl.control.squat_jump",
    "jumpctl.controllers.schur": "jumpctl.control.schur",
    "jumpctl.controllers.cog": "jumpctl.control.cog",
    "jumpctl.controllers.tracking": "jumpctl.control.tracking",
    "jumpctl.simulation": "jumpctl.sim.robot",
    "jumpctl.summary": "jumpctl.sim.summary",
    "jumpctl.human_sim": "jumpctl.sim.human",
    "jumpctl.landing": "jumpctl.sim.landing",
    "jumpctl.recordings": "jumpctl.study.recordings",
    "jumpctl.lab": "jumpctl.study.lab",
    "jumpctl.sweep": "jumpctl.study.sweep",
    "jumpctl.report_sweep": "jumpctl.report.sweep",
    "jumpctl.cli_human": "jumpctl.cli.human",
}


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Resolves an old module name to its new module, with a deprecation warning."""

    def find_spec(self, fullname, path=None, target=None):  # noqa: D102
        if fullname in MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):  # noqa: D102
        return None

    def exec_module(self, module) -> None:  # noqa: D102
        new = MOVED[module.__name__]
        warnings.warn(
            f"{module.__name__} is deprecated and goes in jumpctl 0.3; import {new}",
            DeprecationWarning,
            stacklevel=2,
        )
        # the import system returns what sys.modules holds after exec_module
        sys.modules[module.__name__] = importlib.import_module(new)


def install() -> None:
    """Put the finder first on ``sys.meta_path`` (once).

    First, because ``jumpctl.controllers`` resolves to the package ``jumpctl.control``, whose
    ``__path__`` would otherwise let the path finder load ``jumpctl.controllers.cog`` as a
    second copy of ``jumpctl.control.cog``. The finder answers only for the names in
    :data:`MOVED`.
    """
    if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
        sys.meta_path.insert(0, _MovedModules())
