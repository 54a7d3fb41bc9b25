"""MkDocs hooks: pages whose content comes from the code, not from a hand.

* ``<!-- generated: cli-reference -->`` becomes the reference of every ``jumpctl`` subcommand,
  read from the argparse parsers (:func:`jumpctl.cli.build_parser`).
* ``<!-- generated: equation-index -->`` becomes the list of the chapter's equations the code
  cites (``eq. (17)``, ``eq. 17``), each with the modules that cite it.

Registered in ``mkdocs.yml`` under ``hooks:``; the functions also run alone (tests).
"""

from __future__ import annotations

import argparse
import re
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI_MARK = "<!-- generated: cli-reference -->"
EQUATION_MARK = "<!-- generated: equation-index -->"
#: The folders whose modules are searched for equation citations (``ocp/`` is ``jumpctl.ocp``).
SOURCE_DIRS = {"jumpctl": "jumpctl", "ocp": "jumpctl.ocp"}
EQUATION = re.compile(r"\b[Ee]q(?:uation)?s?\.?\s*\(?(\d{1,2})\)?")


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _default(action: argparse.Action) -> str:
    if action.default in (None, False, argparse.SUPPRESS) or action.required:
        return ""
    if isinstance(action, argparse._StoreTrueAction | argparse._StoreFalseAction):
        return ""
    return f"`{action.default}`"


def _subcommands(parser: argparse.ArgumentParser) -> list[tuple[str, str, argparse.ArgumentParser]]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            return [(name, helps.get(name, ""), p) for name, p in action.choices.items()]
    return []


def _arguments_table(parser: argparse.ArgumentParser) -> list[str]:
    rows = ["| argument | value | default | what it is |", "|---|---|---|---|"]
    for a in parser._actions:
        if isinstance(a, argparse._HelpAction | argparse._SubParsersAction):
            continue
        if a.help == argparse.SUPPRESS:
            continue
        name = ", ".join(f"`{s}`" for s in a.option_strings) or f"`{a.dest}`"
        if a.choices is not None:
            value = " \\| ".join(f"`{c}`" for c in a.choices)
        elif a.nargs == 0:
            value = ""
        else:
            value = f"`{a.metavar or a.dest.upper()}`"
        need = " (required)" if a.required and a.option_strings else ""
        rows.append(f"| {name}{need} | {value} | {_default(a)} | {_cell(a.help or '')} |")
    return rows


def cli_reference_markdown() -> str:
    """The reference of the ``jumpctl`` command line, from its argparse parsers."""
    from jumpctl import __version__
    from jumpctl.cli import build_parser

    top = build_parser()
    out = [
        f"Generated from `jumpctl.cli.build_parser()` of jumpctl {__version__}; "
        "`jumpctl COMMAND --help` prints the same.",
        "",
        "```text",
        top.format_usage().strip(),
        "```",
        "",
        "| command | what it does |",
        "|---|---|",
    ]
    subs = _subcommands(top)
    out += [f"| [`{name}`](#jumpctl-{name}) | {_cell(h)} |" for name, h, _ in subs]
    for name, h, p in subs:
        out += ["", f"## jumpctl {name} {{#jumpctl-{name}}}", "", _cell(h) + "."]
        if p.description:
            out += ["", _cell(p.description)]
        usage = p.format_usage().strip().removeprefix("usage: ")
        out += ["", "```text", usage, "```", ""]
        out += _arguments_table(p)
    return "\n".join(out) + "\n"


def equation_citations() -> dict[int, list[str]]:
    """Equation number → the modules (dotted names) whose source cites it, sorted."""
    found: dict[int, set[str]] = defaultdict(set)
    for folder, package in SOURCE_DIRS.items():
        for f in sorted((ROOT / folder).rglob("*.py")):
            rel = f.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            module = ".".join([package, *parts])
            for m in EQUATION.finditer(f.read_text(encoding="utf-8")):
                found[int(m.group(1))].add(module)
    return {n: sorted(mods) for n, mods in sorted(found.items())}


def equation_index_markdown() -> str:
    """The table of the chapter's equations the code cites, each with its modules."""
    rows = ["| equation | cited in |", "|---|---|"]
    for n, modules in equation_citations().items():
        rows.append(f"| ({n}) | " + ", ".join(f"`{m}`" for m in modules) + " |")
    return "\n".join(rows) + "\n"


def on_page_markdown(markdown: str, page, config, files) -> str:  # noqa: D103 (mkdocs hook)
    if CLI_MARK in markdown:
        markdown = markdown.replace(CLI_MARK, cli_reference_markdown())
    if EQUATION_MARK in markdown:
        markdown = markdown.replace(EQUATION_MARK, equation_index_markdown())
    return markdown
