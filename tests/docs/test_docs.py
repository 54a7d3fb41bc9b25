"""The docs site: it builds strictly, its CLI page comes from the parsers, and its results page
cites only what the generator read from result files."""

import argparse
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _load(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


docs_results = _load(ROOT / "scripts" / "docs_results.py", "docs_results")
hooks = _load(ROOT / "docs" / "hooks.py", "docs_hooks")


def test_cli_reference_lists_every_subcommand_and_flag():
    from jumpctl.cli import build_parser

    md = hooks.cli_reference_markdown()
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert len(sub.choices) >= 10
    for name, parser in sub.choices.items():
        assert f"## jumpctl {name} " in md, name
        section = md.split(f"## jumpctl {name} ", 1)[1].split("\n## ", 1)[0]
        for action in parser._actions:
            for flag in action.option_strings:
                if flag not in ("-h", "--help"):
                    assert f"`{flag}`" in section, (name, flag)


def test_equation_index_is_read_from_the_code():
    cited = hooks.equation_citations()
    assert "jumpctl.model.link" in cited[1]  # the link force
    assert "jumpctl.model.dynamics" in cited[17]  # the equations of motion
    assert "jumpctl.control.schur" in cited[25]
    assert 3 not in cited or cited[3]  # nothing is listed that no module cites


def _stamped(page: str, data: dict) -> None:
    """Each table and figure has its run's command and the version beside it."""
    lines = page.splitlines()
    commands = [r["command"] for r in data["runs"]]
    for i, line in enumerate(lines):
        starts_table = line.startswith("|") and not lines[i - 1].startswith("|")
        if starts_table and i > 8:  # the overview table names each command in its rows
            near = "\n".join(lines[max(0, i - 3) : i])
            assert any(f"`{c}`" in near for c in commands), f"table at line {i + 1} unstamped"
            assert f"jumpctl {data['version']}" in near
        if line.startswith("!["):
            caption = "\n".join(lines[i + 1 : i + 3])
            assert any(f"`{c}`" in caption for c in commands), f"figure at line {i + 1}"
            assert f"jumpctl {data['version']}" in caption


def test_results_page_from_a_small_run_cites_only_generated_values(tmp_path):
    import json

    runs = tmp_path / "runs"
    command = docs_results.Command(
        "simulate", "The chapter's controller", ("simulate", "--out", "{runs}/simulate")
    )
    manifest = docs_results.run_commands(runs, [command])
    page_path = tmp_path / "docs" / "results.md"
    data = docs_results.build_page(manifest, page_path)
    page = page_path.read_text()
    assert json.loads(page_path.with_suffix(".json").read_text()) == data
    assert docs_results.uncited_numbers(page, data) == []
    _stamped(page, data)
    summary = json.loads((runs / "simulate" / "summary.json").read_text())
    height = f"{summary['jump_height_m']:.4g}"
    assert data["values"]["simulate.jump_height_m"] == height
    assert f"| {height} |" in page
    assert (page_path.parent / "results" / "simulate-com.png").stat().st_size > 1000
    # a number typed into the page by hand, or a value changed, is caught
    typed = page + "\nThe jump is 0.3217 m high.\n"
    assert docs_results.uncited_numbers(typed, data) == ["0.3217"]
    wrong = f"{summary['jump_height_m'] * 1.1:.4g}"
    changed = page.replace(f"| {height} |", f"| {wrong} |")
    assert wrong in docs_results.uncited_numbers(changed, data)


def test_committed_results_page_cites_only_generated_values():
    import json

    page = (ROOT / "docs" / "results.md").read_text()
    data = json.loads((ROOT / "docs" / "results.json").read_text())
    assert "scripts/docs_results.py" in page
    assert docs_results.uncited_numbers(page, data) == []
    _stamped(page, data)
    for run in data["runs"]:
        assert (ROOT / "docs" / "results" / f"{run['name']}-com.png").is_file()


def test_mkdocs_build_strict(tmp_path):
    if not all(importlib.util.find_spec(m) for m in ("mkdocs", "mkdocstrings", "material")):
        if os.environ.get("CI"):
            pytest.fail("mkdocs and mkdocstrings are required in CI (the dev extra has them)")
        pytest.skip('mkdocs not installed (pip install -e ".[dev]")')
    site = tmp_path / "site"
    p = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-f", str(ROOT / "mkdocs.yml"),
         "-d", str(site)],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
        env=dict(os.environ, NO_MKDOCS_2_WARNING="1"),
    )  # fmt: skip
    assert p.returncode == 0, p.stderr[-3000:]
    cli = (site / "cli" / "index.html").read_text()
    assert "jumpctl simulate" in cli and "--no-link" in cli
    api = (site / "api" / "index.html").read_text()
    assert "JumpViewer" in api and "serve" in api
    assert "jumpctl.model.link" in (site / "model" / "index.html").read_text()
    assert (site / "results" / "index.html").is_file()
