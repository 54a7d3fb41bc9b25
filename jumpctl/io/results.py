"""Result files: ``summary.json`` + ``trajectory.npz``, the contract between computing and looking.

Both files are written through a temporary file and an atomic rename, so a directory never holds
a half-written result. ``trajectory.npz`` contains plain numeric arrays only and loads with
``numpy.load(..., allow_pickle=False)``.
"""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from jumpctl.exceptions import ResultFileError
from jumpctl.io.atomic import atomic_write

__all__ = [
    "write_result",
    "write_npz_atomic",
    "load_result",
    "REQUIRED_ARRAYS",
    "REQUIRED_SUMMARY_KEYS",
    "SUMMARY_TYPES",
    "ARRAY_SHAPES",
    "to_jsonable",
]

REQUIRED_ARRAYS = (
    "t",
    "q",
    "v",
    "tau",
    "phase",
    "link_force_N",
    "com_position",
    "com_velocity",
    "grf",
)
REQUIRED_SUMMARY_KEYS = (
    "model",
    "link_enabled",
    "stiffness_N_per_m",
    "activation_time_s",
    "takeoff_time_s",
    "jump_height_m",
    "flight_height_m",
    "com_rise_from_start_m",
    "max_abs_torque_Nm",
    "positive_work_J",
    "mass_kg",
    "gravity_mps2",
)


#: the type of each required summary key (``number``: int or float, not bool)
SUMMARY_TYPES: dict[str, tuple[str, ...]] = {
    "model": ("str",),
    "link_enabled": ("bool",),
    "stiffness_N_per_m": ("number", "null"),
    "activation_time_s": ("number", "null"),
    "takeoff_time_s": ("number", "null"),
    "jump_height_m": ("number", "null"),
    "flight_height_m": ("number", "null"),
    "com_rise_from_start_m": ("number", "null"),
    "max_abs_torque_Nm": ("dict of numbers",),  # null: not finite
    "positive_work_J": ("dict of numbers",),
    "mass_kg": ("positive number",),
    "gravity_mps2": ("positive number",),
}
#: columns of each required array (None: one value per sample)
ARRAY_SHAPES: dict[str, int | None] = {
    "q": 6,
    "v": 6,
    "tau": 3,
    "phase": None,
    "link_force_N": None,
    "com_position": 2,
    "com_velocity": 2,
    "grf": 2,
}


def _is(val: Any, kind: str) -> bool:
    number = isinstance(val, (int, float)) and not isinstance(val, bool)
    return {
        "str": isinstance(val, str),
        "bool": isinstance(val, bool),
        "null": val is None,
        "number": number and math.isfinite(val),
        "positive number": number and math.isfinite(val) and val > 0,
        "dict of numbers": isinstance(val, dict)
        and all(
            x is None or (isinstance(x, (int, float)) and not isinstance(x, bool))
            for x in val.values()
        ),
    }[kind]


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays and non-finite floats (→ None) into plain JSON values."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


def write_npz_atomic(path: str | Path, arrays: dict[str, np.ndarray]) -> Path:
    """Write numeric arrays to an ``.npz`` through a temporary file and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **{k: np.asarray(v) for k, v in arrays.items()})

    atomic_write(path, write)
    return path


def write_result(out_dir: str | Path, summary: dict, arrays: dict[str, np.ndarray]) -> Path:
    """Write ``summary.json`` and ``trajectory.npz`` into ``out_dir`` (created if needed)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    clean = {}
    for k, a in arrays.items():
        arr = np.asarray(a)
        if arr.dtype == object:
            raise ResultFileError(f"array '{k}' is not numeric", str(out))
        clean[k] = arr

    def write_npz(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **clean)

    def write_json(tmp: str) -> None:
        with open(tmp, "w") as fh:
            json.dump(to_jsonable(summary), fh, indent=2, sort_keys=False)
            fh.write("\n")

    atomic_write(out / "trajectory.npz", write_npz)
    atomic_write(out / "summary.json", write_json)
    return out


def load_result(result_dir: str | Path) -> tuple[dict, dict[str, np.ndarray]]:
    """Load and validate a result directory; returns (summary, arrays).

    Raises:
        ResultFileError: a file is missing, unreadable, truncated or lacks required content.
    """
    d = Path(result_dir)
    if not d.is_dir():
        raise ResultFileError("result directory not found", str(d))
    sj, tz = d / "summary.json", d / "trajectory.npz"
    for f in (sj, tz):
        if not f.is_file():
            raise ResultFileError("missing result file", str(f))
    try:
        summary = json.loads(sj.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ResultFileError(f"corrupt JSON ({exc})", str(sj)) from exc
    if not isinstance(summary, dict):
        raise ResultFileError("summary is not a JSON object", str(sj))
    missing = [k for k in REQUIRED_SUMMARY_KEYS if k not in summary]
    if missing:
        raise ResultFileError(f"summary lacks keys {missing}", str(sj))
    for key, kinds in SUMMARY_TYPES.items():
        val = summary.get(key)
        ok = any(_is(val, k) for k in kinds)
        if not ok:
            want = " or ".join(kinds)
            raise ResultFileError(f"key '{key}' is {val!r}, expected {want}", str(sj))
    try:
        with np.load(tz, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ResultFileError(f"corrupt or truncated npz ({exc})", str(tz)) from exc
    missing = [k for k in REQUIRED_ARRAYS if k not in arrays]
    if missing:
        raise ResultFileError(f"trajectory lacks arrays {missing}", str(tz))
    t = arrays["t"]
    if t.ndim != 1 or t.shape[0] < 2:
        raise ResultFileError(f"array 't' has shape {t.shape}, expected (n,) with n >= 2", str(tz))
    n = t.shape[0]
    for k, cols in ARRAY_SHAPES.items():
        arr = arrays[k]
        want = (n,) if cols is None else (n, cols)
        if arr.shape != want:
            raise ResultFileError(
                f"array '{k}' has shape {arr.shape}, expected {want} (t has {n} samples)", str(tz)
            )
        if not np.issubdtype(arr.dtype, np.number) and arr.dtype != np.bool_:
            raise ResultFileError(f"array '{k}' is not numeric ({arr.dtype})", str(tz))
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise ResultFileError("array 't' is not finite and non-decreasing", str(tz))
    return summary, arrays
