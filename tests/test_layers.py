"""The package's layering: no module imports a layer above its own (the README's Architecture)."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: layer of each top-level part of the package; a module may import its own layer and below
LAYERS = {
    "exceptions": 0,
    "parallel": 0,
    "_compat": 0,
    "io": 0,  # atomic writes and the result-file schema: what every layer writes with
    "model": 1,
    "control": 2,
    "sim": 3,
    "ocp": 4,
    "study": 4,
    "report": 5,
    "validate": 5,  # reads result files and replays them in MuJoCo (jumpctl validate)
    "viewer": 5,
    "cli": 6,
    "__main__": 6,
}


def _part(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "jumpctl" else None


def _modules():
    for base, prefix in ((ROOT / "jumpctl", "jumpctl"), (ROOT / "ocp", "jumpctl.ocp")):
        for f in sorted(base.rglob("*.py")):
            rel = f.relative_to(base).with_suffix("").parts
            rel = rel[:-1] if rel[-1] == "__init__" else rel
            yield f, ".".join((prefix, *rel))


def test_no_module_imports_a_later_layer():
    wrong = []
    for f, name in _modules():
        own = _part(name)
        if own is None:  # the package root re-exports lazily; nothing to check
            continue
        for node in ast.walk(ast.parse(f.read_text())):
            targets = []
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            for t in targets:
                other = _part(t)
                if other is not None and LAYERS[other] > LAYERS[own]:
                    wrong.append(f"{name} imports {t}")
    assert not wrong, wrong


def test_every_part_has_a_layer():
    parts = {_part(n) for _, n in _modules()} - {None}
    assert parts <= set(LAYERS), parts - set(LAYERS)
