"""Force-platform text files: OpenSim storage (``.mot``/``.sto``) and force-platform exports.

Both give time [s] and each plate's vertical force [N] (:class:`PlateForces`); the plates are
summed by the events stage after each is zeroed from the flight.

* **OpenSim storage** (``.mot``, ``.sto``): a header ending with ``endheader``, then a row of
  column labels, then numbers (tab-, comma- or space-separated). The vertical axis is named in
  the labels: OpenSim's ``*_force_vy`` (y up, its convention), one column per plate
  (``ground_force_vy``, ``1_ground_force_vy``, ``l_ground_force_vy``...); files written with
  z up label it ``*_force_vz`` — the vertical axis is the one of ``vx``/``vy``/``vz`` whose
  summed force has the largest median magnitude (the subject's weight).
* **Force-platform exports** (``.txt``, ``.csv``, ``.tsv``): any lines of header text, then a
  row of column labels, then numbers. The time column is the one labelled ``time``, ``Time``,
  ``t``, ``time_s``, ``Time (s)``...; the force columns are those labelled as vertical force
  (``Fz``, ``FZ``, ``force_z``, ``Fz1``, ``FP1_FZ``, ``vgrf``, ``vertical``...) or, when no
  label says so, every other column (a file of force columns only, e.g. ``FP1 FP2``). Without
  a time column the rate must be given (``--rate HZ``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from jumpctl.exceptions import DataError

__all__ = ["PlateForces", "read_storage", "read_force_export", "read_force_text"]

_TIME = re.compile(r"^(time|t|zeit|tiempo|temps)(\s*[\[(]?\s*s(ec(onds?)?)?\s*[\])]?|_s)?$", re.I)
_VERTICAL = re.compile(r"(^|[^a-z])(f_?z\d*|fz\d*|force_?z\w*|vgrf|vertical\w*)([^a-z]|$)", re.I)
_OSIM_V = re.compile(r"force_v([xyz])$", re.I)


@dataclass(frozen=True)
class PlateForces:
    """Vertical force of each plate on one clock, read from a file.

    Attributes:
        source: The file.
        t: Time [s], uniform.
        plates_N: One vertical-force array per plate [N] (not zeroed).
        plate_labels: The column each came from.
    """

    source: Path
    t: np.ndarray
    plates_N: tuple[np.ndarray, ...]
    plate_labels: tuple[str, ...]

    @property
    def rate_Hz(self) -> float:
        """Sampling rate [Hz]."""
        return 1.0 / float(np.median(np.diff(self.t)))


def _split(line: str) -> list[str]:
    if "\t" in line:
        parts = line.split("\t")
    elif "," in line:
        parts = line.split(",")
    elif ";" in line:
        parts = line.split(";")
    else:
        parts = line.split()
    return [p.strip() for p in parts]


def _is_number(x: str) -> bool:
    try:
        return math.isfinite(float(x))
    except ValueError:
        return False


def _numeric_block(path: Path, lines: list[str], start: int) -> np.ndarray:
    rows = []
    width = None
    for k in range(start, len(lines)):
        cells = _split(lines[k])
        if not cells or all(not c for c in cells):
            continue
        if width is None:
            width = len(cells)
        if len(cells) != width or not all(_is_number(c) for c in cells):
            raise DataError(
                path, f"line {k + 1}", f"expected {width} numbers, found {lines[k].strip()[:60]!r}"
            )
        rows.append([float(c) for c in cells])
    if len(rows) < 200:
        raise DataError(path, "rows", f"only {len(rows)} rows of numbers, need at least 200")
    return np.asarray(rows)


def _uniform_time(path: Path, t: np.ndarray, rate_Hz: float | None) -> np.ndarray:
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise DataError(path, "time column", f"not increasing after {t[k]:.6g} s")
    dt = float(np.median(np.diff(t)))
    if float(np.max(np.abs(np.diff(t) - dt))) > 0.1 * dt:
        raise DataError(path, "time column", "sampling is not uniform")
    if rate_Hz is not None and abs(1 / dt - rate_Hz) > 0.01 * rate_Hz:
        raise DataError(path, "--rate", f"{rate_Hz:g} Hz, but the time column says {1 / dt:.1f} Hz")
    return t


def read_storage(path: str | Path) -> PlateForces:
    """Read the vertical force of every plate in an OpenSim ``.mot``/``.sto`` file.

    Raises:
        DataError: no ``endheader``, no ``time`` column, no ``*_force_v[xyz]`` column, a
            non-numeric cell (with its line), too few rows or non-uniform time.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "file", "not found")
    lines = path.read_text(errors="replace").splitlines()
    try:
        k = next(i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader")
    except StopIteration:
        raise DataError(
            path, "header", "no 'endheader' line (not an OpenSim storage file)"
        ) from None
    labels = _split(lines[k + 1]) if k + 1 < len(lines) else []
    low = [lab.lower() for lab in labels]
    if "time" not in low:
        raise DataError(path, "column 'time'", f"missing (found {labels[:8]})")
    data = _numeric_block(path, lines, k + 2)
    if data.shape[1] != len(labels):
        raise DataError(path, "header", f"{len(labels)} labels for {data.shape[1]} columns")
    by_axis: dict[str, list[int]] = {"x": [], "y": [], "z": []}
    for i, lab in enumerate(labels):
        m = _OSIM_V.search(lab)
        if m:
            by_axis[m.group(1).lower()].append(i)
    if not any(by_axis.values()):
        raise DataError(
            path, "columns '*_force_vy'", f"no ground-force column (found {labels[:8]})"
        )
    axis = max(
        (a for a in by_axis if by_axis[a]),
        key=lambda a: abs(float(np.median(data[:, by_axis[a]].sum(axis=1)))),
    )
    cols = by_axis[axis]
    sign = 1.0 if float(np.median(data[:, cols].sum(axis=1))) >= 0 else -1.0
    t = _uniform_time(path, data[:, low.index("time")], None)
    return PlateForces(
        path, t, tuple(sign * data[:, i] for i in cols), tuple(labels[i] for i in cols)
    )


def read_force_export(
    path: str | Path, rate_Hz: float | None = None, columns: tuple[str, ...] = ()
) -> PlateForces:
    """Read a force-platform text export (module docstring).

    Args:
        path: The file.
        rate_Hz: Sampling rate [Hz] of a file without a time column (checked if it has one).
        columns: Labels of the vertical-force columns (default: recognised by their labels).

    Raises:
        DataError: no numbers, no force column, a named column missing, no time and no rate,
            a rate that contradicts the time column, non-uniform time.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "file", "not found")
    lines = path.read_text(errors="replace").splitlines()
    first = next(
        (i for i, ln in enumerate(lines) if (c := _split(ln)) and all(_is_number(x) for x in c)),
        None,
    )
    if first is None:
        raise DataError(path, "data", "no row of numbers")
    data = _numeric_block(path, lines, first)
    labels = next(
        (
            _split(lines[i])
            for i in range(first - 1, -1, -1)
            if len(_split(lines[i])) == data.shape[1]
        ),
        [f"column {i + 1}" for i in range(data.shape[1])],
    )
    time = [i for i, lab in enumerate(labels) if _TIME.match(lab)]
    if columns:
        missing = [c for c in columns if c not in labels]
        if missing:
            raise DataError(path, f"--force-column {missing[0]!r}", f"missing (found {labels})")
        cols = [labels.index(c) for c in columns]
    else:
        cols = [i for i, lab in enumerate(labels) if i not in time and _VERTICAL.search(lab)]
        if not cols:
            cols = [i for i in range(len(labels)) if i not in time]
    if not cols:
        raise DataError(path, "force column", f"none found (columns {labels})")
    if time:
        t = _uniform_time(path, data[:, time[0]], rate_Hz)
    else:
        if rate_Hz is None:
            raise DataError(path, "time column", "missing: give the sampling rate with --rate HZ")
        t = np.arange(len(data)) / rate_Hz
    return PlateForces(path, t, tuple(data[:, i] for i in cols), tuple(labels[i] for i in cols))


def read_force_text(
    path: str | Path, rate_Hz: float | None = None, columns: tuple[str, ...] = ()
) -> PlateForces:
    """OpenSim storage for ``.mot``/``.sto``, a force-platform export otherwise."""
    if Path(path).suffix.lower() in (".mot", ".sto"):
        if columns:
            raise DataError(path, "--force-column", "does not apply to an OpenSim storage file")
        return read_storage(path)
    return read_force_export(path, rate_Hz, columns)
