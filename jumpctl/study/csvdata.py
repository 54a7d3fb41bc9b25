"""The recordings' CSV files: named numeric columns, checked sampling; writing columns."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from jumpctl.exceptions import DataError

__all__ = ["read_columns", "parse_cells", "check_rate", "write_columns"]


def parse_cells(
    path: str | Path,
    rows: list[list[str]],
    names: list[str] | tuple[str, ...],
    idx: list[int],
    first_line: int,
) -> np.ndarray:
    """The numeric cells of CSV rows (blank rows skipped) as an array, one column per name.

    Raises:
        DataError: a cell that is missing, not a number or not finite, with its line.
    """
    out = []
    for line, row in enumerate(rows, start=first_line):
        if not row or all(not x.strip() for x in row):
            continue
        vals = []
        for c, i in zip(names, idx, strict=True):
            try:
                x = float(row[i])
            except (IndexError, ValueError):
                raise DataError(path, f"column {c!r} line {line}", "is not a number") from None
            if not math.isfinite(x):
                raise DataError(path, f"column {c!r} line {line}", f"is {row[i]!r}")
            vals.append(x)
        out.append(vals)
    return np.asarray(out, dtype=float).reshape(len(out), len(names))


def read_columns(path: str | Path, columns: tuple[str, ...], min_rows: int = 10) -> dict:
    """Read the named numeric columns of a CSV file.

    Raises:
        DataError: missing file or column, a non-numeric or NaN value (with its row), too few
            rows, or a time column that is not strictly increasing.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "file", "not found")
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise DataError(path, "header", "the file is empty") from None
        missing = [c for c in columns if c not in header]
        if missing:
            raise DataError(path, f"column {missing[0]!r}", f"missing (found {header})")
        rows = list(reader)
    values = parse_cells(path, rows, columns, [header.index(c) for c in columns], first_line=2)
    out = {c: values[:, j] for j, c in enumerate(columns)}
    if len(out[columns[0]]) < min_rows:
        raise DataError(path, "rows", f"only {len(out[columns[0]])}, need at least {min_rows}")
    if "time_s" in out and np.any(np.diff(out["time_s"]) <= 0):
        k = int(np.argmax(np.diff(out["time_s"]) <= 0)) + 3
        raise DataError(path, f"column 'time_s' line {k}", "time is not strictly increasing")
    return out


def check_rate(path, t: np.ndarray, rate_Hz: float | None, min_rate_Hz: float = 0.0) -> float:
    """Sampling rate [Hz] of a time column, checked (uniform, ``rate_Hz`` if given, minimum).

    Raises:
        DataError: a rate other than ``rate_Hz``, jitter over 10 % of a step, or too slow.
    """
    dt = float(np.median(np.diff(t)))
    fs = 1.0 / dt
    jitter = float(np.max(np.abs(np.diff(t) - dt)))
    if rate_Hz is not None and abs(fs - rate_Hz) > 0.01 * rate_Hz:
        raise DataError(path, "sampling", f"{fs:.1f} Hz, expected {rate_Hz:.0f} Hz")
    if jitter > 0.1 * dt:
        raise DataError(path, "sampling", f"not uniform (jitter {jitter * 1e3:.2f} ms)")
    if fs < min_rate_Hz:
        raise DataError(path, "sampling", f"{fs:.1f} Hz, need at least {min_rate_Hz:.0f} Hz")
    return fs


def write_columns(path: str | Path, header: tuple[str, ...], cols: list[np.ndarray]) -> None:
    """Write equal-length columns as a CSV file with a header row (atomically)."""
    from jumpctl.io.atomic import atomic_write_text

    rows = np.column_stack(cols)
    lines = [",".join(header)] + [",".join(f"{x:.9g}" for x in r) for r in rows]
    atomic_write_text(path, "\n".join(lines) + "\n")
