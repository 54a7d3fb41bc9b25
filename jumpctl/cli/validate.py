"""``jumpctl validate``: replay a result in a second physics engine (MuJoCo, soft contact)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from jumpctl.cli.common import finite, positive
from jumpctl.exceptions import ParameterError

__all__ = ["COMMANDS", "add_parsers", "run"]

COMMANDS = ("validate",)


def add_parsers(sub) -> None:
    """Register ``validate`` on the ``jumpctl`` sub-parser set."""
    p = sub.add_parser(
        "validate",
        help="replay a result in MuJoCo (soft contact, friction limits) and compare",
        description="Replay a result directory (simulate, solve, land, simulate-human) in MuJoCo "
        "from its recorded initial state: the recorded torques open-loop, and/or with a joint PD "
        "around the recorded trajectory. Writes validation.json, validation.png and "
        "mujoco_<mode>.npz into the directory. Needs the optional extra: pip install "
        "'jumpctl[mujoco]'.",
    )
    p.add_argument("result", type=Path, help="result directory (summary.json + trajectory.npz)")
    p.add_argument(
        "--mode",
        choices=("open", "tracked", "both"),
        default="both",
        help="open-loop torques, joint tracking, or both (default %(default)s)",
    )
    p.add_argument(
        "--friction",
        type=finite,
        metavar="MU",
        help="friction coefficient at toe and heel (default: the result's, else 0.8)",
    )
    p.add_argument(
        "--timestep",
        type=finite,
        default=0.25e-3,
        metavar="S",
        help="MuJoCo time step [s] (default %(default)g, RK4)",
    )
    p.add_argument(
        "--solref",
        type=finite,
        nargs=2,
        default=(0.02, 1.0),
        metavar=("TIMECONST", "DAMPRATIO"),
        help="contact softness: time constant [s] and damping ratio (default 0.02 1)",
    )
    p.add_argument(
        "--perturbation",
        type=finite,
        default=1e-4,
        metavar="RAD",
        help="start error per joint of the open-loop conditioning check: the open-loop replay "
        "is repeated with each joint offset by +-RAD (default %(default)g; 0 skips it)",
    )
    p.add_argument(
        "--sweep-contact",
        action="store_true",
        help="repeat the replay over softer/stiffer contact and coarser/finer time steps and "
        "report the spread",
    )


def run(a: argparse.Namespace) -> int:
    """Run ``validate``."""
    from jumpctl.io.resultdir import claim, result_kind
    from jumpctl.validate.engine import import_mujoco
    from jumpctl.validate.recording import load_recording
    from jumpctl.validate.report import conditioning_warning, linearisation_note, write_validation

    positive("--timestep", a.timestep)
    if a.timestep > 0.01:
        raise ParameterError("--timestep", a.timestep, "must be <= 0.01 s")
    if a.friction is not None:
        positive("--friction", a.friction)
    tc, ratio = a.solref
    positive("--solref TIMECONST", tc)
    positive("--solref DAMPRATIO", ratio)
    if tc < 2 * a.timestep:
        raise ParameterError(
            "--solref TIMECONST", tc, f"must be >= 2 time steps ({2 * a.timestep:g} s)"
        )
    if a.perturbation < 0 or a.perturbation > 0.1:
        raise ParameterError("--perturbation", a.perturbation, "must be in [0, 0.1] rad")
    import_mujoco()
    load_recording(a.result)  # names a missing or malformed file before anything runs
    with claim(a.result, result_kind(a.result) or "simulate", flag="DIR"):
        rec = load_recording(a.result)  # again, under the directory's lock
        v = _validate(a, rec, tc, ratio)
        write_validation(v)
    print(_one_line(v.record) + f" -> {Path(a.result) / 'validation.json'}")
    warning = conditioning_warning(v.record["modes"].get("open", {}).get("conditioning"))
    if warning is not None:
        lin = linearisation_note(v.record["project_open_loop_linearisation"])
        print(f"warning: {warning}" + ("" if lin is None else f" {lin}"))
    return 0


def _validate(a: argparse.Namespace, rec, tc: float, ratio: float):
    from jumpctl.validate.mjcf import ContactSettings
    from jumpctl.validate.report import validate

    mu = a.friction
    if mu is None:
        mu = rec.summary.get("friction_coefficient") or 0.8
    cs = ContactSettings(friction_coefficient=float(mu), timestep_s=a.timestep, solref=(tc, ratio))
    modes = ("open", "tracked") if a.mode == "both" else (a.mode,)
    eps = a.perturbation if a.perturbation > 0 else None
    return validate(rec, modes, cs, sweep=a.sweep_contact, perturbation_rad=eps)


def _fmt(x, unit: str, scale: float = 1.0, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x * scale:.{digits}f} {unit}"


def _one_line(rec: dict) -> str:
    p = rec["project"]
    parts = [f"jumpctl jump height {_fmt(p['jump_height_m'], 'm')}"]
    for mode, r in rec["modes"].items():
        m, d = r["mujoco"], r["difference"]
        rel = d.get("jump_height_relative")
        parts.append(
            f"MuJoCo {mode} {_fmt(m['jump_height_m'], 'm')}"
            + (f" ({rel * 100:+.2f} %)" if rel is not None else "")
            + f", toe slip {_fmt(m['toe_slip_m'], 'mm', 1e3, 2)}"
        )
    return "; ".join(parts)
