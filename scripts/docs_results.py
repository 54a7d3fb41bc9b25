"""Write the docs' results page from result files that the commands produce.

No number on ``docs/results.md`` is typed by hand: this script runs the commands of
:data:`COMMANDS` (each into its own result directory), records each command line with the
package version in ``RUNS/manifest.json``, then reads the result files and writes
``docs/results.md``, the figures it shows (``docs/results/*.png``) and ``docs/results.json``,
every value the page cites. ``tests/docs`` fails if the page shows a number that is not there.

::

    python scripts/docs_results.py --run         # run the commands into runs/, write the page
    python scripts/docs_results.py               # rewrite the page from runs/manifest.json
    python scripts/docs_results.py --runs DIR --out docs/results.md

``--run`` takes about two minutes on two cores (``jumpctl solve`` is most of it).
"""

from __future__ import annotations

import argparse
import json
import re
import shlex
import shutil
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[+-]?\d+)?")
MISSING = "–"


@dataclass(frozen=True)
class Command:
    """One run of the results page: a name, what it shows, and its ``jumpctl`` arguments.

    ``{runs}`` in the arguments is the runs directory; the result directory is the one after
    ``--out``.
    """

    name: str
    title: str
    argv: tuple[str, ...]


COMMANDS = (
    Command(
        "simulate",
        "The chapter's controller with the biarticular link",
        ("simulate", "--out", "{runs}/simulate"),
    ),
    Command(
        "simulate-no-link",
        "The chapter's controller without the link",
        ("simulate", "--no-link", "--out", "{runs}/simulate-no-link"),
    ),
    Command("solve", "The optimal jump (jumpctl solve)", ("solve", "--out", "{runs}/solve")),
)

#: (summary key, label) of the quantities every run's table shows, when the run has them
QUANTITIES = (
    ("jump_height_m", "jump height (COM apex above standing) [m]"),
    ("flight_height_m", "COM rise in flight [m]"),
    ("com_rise_from_start_m", "COM rise from the start [m]"),
    ("takeoff_time_s", "take-off time [s]"),
    ("stiffness_N_per_m", "link stiffness [N/m]"),
    ("activation_time_s", "link activation time [s]"),
    ("max_link_force_N", "peak link tension [N]"),
    ("positive_work_total_J", "positive joint work [J]"),
    ("max_friction_ratio", "peak friction ratio (horizontal / normal force)"),
)
#: (plan section key, label) shown plan beside replay for a solve
PLAN_REPLAY = (
    ("jump_height_m", "jump height [m]"),
    ("takeoff_time_s", "take-off time [s]"),
    ("positive_work_total_J", "positive joint work [J]"),
)
FIGURE = "com"  # the report figure each run shows


def version() -> str:
    """The installed jumpctl's version, with the git commit when there is one."""
    from jumpctl import __version__

    try:
        commit = subprocess.run(
            ["git", "-C", str(ROOT), "describe", "--always", "--dirty"],
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return f"{__version__} ({commit})" if commit else __version__


def run_commands(runs: Path, commands: Sequence[Command] = COMMANDS) -> Path:
    """Run each command (a fresh ``python -m jumpctl`` each) and write ``runs/manifest.json``.

    Raises:
        RuntimeError: a command failed (its exit status and the end of its error output).
    """
    runs = Path(runs)
    ver = version()  # of the code that runs the commands
    entries = []
    for c in commands:
        argv = [a.format(runs=runs) for a in c.argv]
        out = Path(argv[argv.index("--out") + 1])
        if out.exists():
            shutil.rmtree(out)
        print("$ jumpctl " + shlex.join(argv), flush=True)
        p = subprocess.run([sys.executable, "-m", "jumpctl", *argv], capture_output=True, text=True)
        if p.returncode != 0:
            tail = p.stderr[-800:]
            raise RuntimeError(f"jumpctl {shlex.join(argv)} exited {p.returncode}: {tail}")
        entries.append(
            {"name": c.name, "title": c.title, "command": "jumpctl " + shlex.join(argv),
             "result": str(out)}
        )  # fmt: skip
    manifest = runs / "manifest.json"
    runs.mkdir(parents=True, exist_ok=True)
    manifest.write_text(json.dumps({"version": ver, "runs": entries}, indent=2) + "\n")
    return manifest


class Citations:
    """Formats every value the page shows, and keeps it for ``results.json``."""

    def __init__(self) -> None:
        self.values: dict[str, str] = {}

    def __call__(self, key: str, value) -> str:
        """The text of ``value`` on the page (4 significant digits), recorded under ``key``."""
        if value is None:
            text = MISSING
        elif isinstance(value, bool):
            text = "yes" if value else "no"
        elif isinstance(value, float):
            text = f"{value:.4g}"
        else:
            text = str(value)
        self.values[key] = text
        return text


def _sum(x) -> float | None:
    return float(sum(x.values())) if isinstance(x, dict) else x


def _run_section(run: dict, summary: dict, figure: str, cite: Citations, stamp: str) -> list[str]:
    name = run["name"]
    lines = [f"## {run['title']}", "", stamp, "", "| quantity | value |", "|---|---|"]
    for key, label in QUANTITIES:
        value = summary.get(key)
        if key == "positive_work_total_J" and value is None:
            value = _sum(summary.get("positive_work_J"))
        if key in summary or value is not None:
            lines.append(f"| {label} | {cite(f'{name}.{key}', value)} |")
    plan, replay = summary.get("plan"), summary.get("replay")
    if isinstance(plan, dict) and isinstance(replay, dict):
        lines += ["", stamp, "", "| quantity | plan (optimiser) | replay (simulator) |"]
        lines += ["|---|---|---|"]
        for key, label in PLAN_REPLAY:
            p = cite(f"{name}.plan.{key}", plan.get(key))
            r = cite(f"{name}.replay.{key}", replay.get(key, summary.get(key)))
            lines.append(f"| {label} | {p} | {r} |")
        solver = summary.get("solver") or {}
        status = cite(f"{name}.solver.status", solver.get("status"))
        iterations = cite(f"{name}.solver.iterations", solver.get("iterations"))
        total = cite(f"{name}.solver.total_time_s", solver.get("total_time_s"))
        lines += ["", f"Solver: {status}, {iterations} iterations on the final mesh, {total} s."]
        search = summary.get("search") or []
        if search:
            lines += ["", stamp, "", "| family | layout | jump height [m] | intervals | chosen |"]
            lines += ["|---|---|---|---|---|"]
            for i, s in enumerate(search):
                k = f"{name}.search[{i}]"
                lines.append(
                    f"| {cite(k + '.family', s.get('family'))} "
                    f"| {cite(k + '.layout', s.get('layout'))} "
                    f"| {cite(k + '.jump_height_m', s.get('jump_height_m'))} "
                    f"| {cite(k + '.intervals', s.get('intervals'))} "
                    f"| {cite(k + '.chosen', s.get('chosen'))} |"
                )
    lines += ["", f"![{name}: centre of mass]({figure})", "", f"*Centre of mass.* {stamp}", ""]
    return lines


def build_page(manifest: Path, out: Path) -> dict:
    """Write ``out`` (Markdown), its figures and ``results.json`` beside it; returns the JSON.

    Each run's report figures are written into its result directory first (``jumpctl
    report``), and the centre-of-mass one is copied beside the page.
    """
    from jumpctl.io.results import load_result
    from jumpctl.report.jump import write_report

    m = json.loads(Path(manifest).read_text())
    out = Path(out)
    figures = out.parent / out.stem
    figures.mkdir(parents=True, exist_ok=True)
    cite = Citations()
    ver = m["version"]
    head = [
        "# Results",
        "",
        "<!-- written by scripts/docs_results.py: do not edit; run it again -->",
        "",
        "Every number and figure on this page was read from the result files of the command "
        "beside it, by `scripts/docs_results.py`, with jumpctl " + ver + ".",
        "",
        "| run | command | jump height [m] |",
        "|---|---|---|",
    ]
    body: list[str] = []
    for run in m["runs"]:
        summary, _ = load_result(run["result"])
        write_report(run["result"])
        figure = figures / f"{run['name']}-{FIGURE}.png"
        shutil.copyfile(Path(run["result"]) / f"{FIGURE}.png", figure)
        stamp = f"`{run['command']}` · jumpctl {ver}"
        jump = cite(f"{run['name']}.jump_height_m", summary.get("jump_height_m"))
        head.append(f"| {run['title']} | `{run['command']}` | {jump} |")
        body += _run_section(run, summary, f"{figures.name}/{figure.name}", cite, stamp)
    out.write_text("\n".join(head + [""] + body))
    data = {
        "version": ver,
        "runs": [{k: r[k] for k in ("name", "title", "command")} for r in m["runs"]],
        "values": cite.values,
    }
    out.with_suffix(".json").write_text(json.dumps(data, indent=2, ensure_ascii=False) + "\n")
    return data


def uncited_numbers(page: str, data: dict) -> list[str]:
    """Numbers on ``page`` that are not among the generator's values, commands or version."""
    produced = " ".join(
        [data["version"], *data["values"].values()]
        + [r["command"] + " " + r["title"] for r in data["runs"]]
    )
    allowed = set(NUMBER.findall(produced))
    return [n for n in NUMBER.findall(page) if n not in allowed]


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", action="store_true", help="run the commands first")
    ap.add_argument("--runs", type=Path, default=Path("runs"), help="runs directory (runs)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "results.md", help="the page")
    a = ap.parse_args(argv)
    manifest = run_commands(a.runs) if a.run else a.runs / "manifest.json"
    if not manifest.is_file():
        print(f"docs_results: error: {manifest}: no manifest; run with --run", file=sys.stderr)
        return 2
    data = build_page(manifest, a.out)
    print(f"wrote {a.out} ({len(data['values'])} values from {len(data['runs'])} runs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
