"""The public API: curated root names, the deprecated 0.1 module names, the README's snippets."""

import ast
import importlib
import re
import sys
import warnings
from pathlib import Path

import pytest

import jumpctl
from jumpctl import _compat

ROOT = Path(__file__).resolve().parents[1]


def test_root_exports_resolve():
    for name in jumpctl.__all__:
        assert getattr(jumpctl, name) is not None, name


@pytest.mark.parametrize("old", sorted(_compat.MOVED))
def test_old_module_name_is_the_new_module_with_a_warning(old):
    sys.modules.pop(old, None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mod = importlib.import_module(old)
    assert mod is importlib.import_module(_compat.MOVED[old])
    assert any(
        issubclass(w.category, DeprecationWarning) and _compat.MOVED[old] in str(w.message)
        for w in caught
    )


def test_old_names_used_by_0_1_code_still_import():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from jumpctl.controllers import ControlOutput, SquatJumpController  # noqa: F401
        from jumpctl.human_sim import simulate_human  # noqa: F401
        from jumpctl.simulation import Activation, simulate  # noqa: F401

        from jumpctl.model import Contact, LegModel  # noqa: F401
        from jumpctl.viewer import JumpViewer  # noqa: F401


def _readme_snippets() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_python_snippets_parse_and_import_without_deprecated_names():
    snippets = _readme_snippets()
    assert snippets
    for code in snippets:
        tree = ast.parse(code)
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                assert node.module not in _compat.MOVED, node.module
                mod = importlib.import_module(node.module)
                for alias in node.names:
                    assert hasattr(mod, alias.name), (node.module, alias.name)


@pytest.mark.slow
def test_readme_python_snippets_run_as_written(tmp_path, monkeypatch):
    """Each ```python block of the README, executed in a fresh directory (slow: a sweep)."""
    from jumpctl.cli import main
    from jumpctl.viewer import JumpViewer

    monkeypatch.chdir(tmp_path)
    # the viewer snippet serves until Ctrl-C (tests/viewer/test_serve.py sends it one in a
    # subprocess); here it serves a second, headless
    serve = JumpViewer.serve
    monkeypatch.setattr(
        JumpViewer, "serve", lambda self, seconds=None, open=True: serve(self, 1.0, open=False)
    )
    assert main(["simulate", "--out", "runs/simulate"]) == 0  # what the viewer snippet shows
    for code in _readme_snippets():
        namespace: dict = {}
        exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102
    assert (tmp_path / "runs" / "sweep" / "summary.json").is_file()
