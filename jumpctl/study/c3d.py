"""C3D motion-capture files (ezc3d): force plates, markers and analog channels by label.

:func:`read_c3d` returns a :class:`C3dFile`: every force plate's force and centre of pressure
in the laboratory frame (ezc3d's ``extract_forceplat_data``, which applies the file's
``FORCE_PLATFORM`` calibration, channels, corners and origin), the marker trajectories by label
converted to metres from the file's ``POINT:UNITS`` (mm, cm or m), the analog channels by label
(``ANALOG`` scale and offset applied by ezc3d), the rates and the start time from the file.

* **Vertical axis**: the laboratory axis along which the plates' summed force has the largest
  median magnitude (gravity); its sign is chosen so that the standing load is positive.
* **Centre of pressure**: ezc3d's, in metres, set to NaN where the plate carries less than
  :data:`COP_MIN_LOAD_N` (an unloaded plate has no centre of pressure).
* **Marker gaps**: samples that the file marks invalid (NaN, or a negative residual) are NaN.
* **Per-plate zeroing** is not done here: the flight gives each plate's offset
  (:mod:`jumpctl.study.events`).

ezc3d is the optional extra ``jumpctl[c3d]``, imported when a C3D file is read.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from jumpctl.exceptions import DataError, MissingExtraError

__all__ = ["C3dFile", "read_c3d", "c3d_info", "COP_MIN_LOAD_N", "lookup"]

#: Load below which a plate's centre of pressure is undefined [N].
COP_MIN_LOAD_N = 20.0

_TO_M = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "dm": 0.1}


def _ezc3d():
    try:
        import ezc3d
    except ImportError as exc:
        raise MissingExtraError("ezc3d", "c3d") from exc
    return ezc3d


@dataclass(frozen=True)
class C3dFile:
    """The contents of one C3D file, in SI units, on one clock from the first frame.

    Attributes:
        path: The file.
        analog_rate_Hz: Analog (and force-plate) sampling rate [Hz].
        marker_rate_Hz: Marker sampling rate [Hz].
        t_analog: Analog sample times [s].
        t_marker: Marker frame times [s].
        plate_force_N: One (n_analog, 3) array per plate, lab frame [N].
        plate_cop_m: One (n_analog, 3) array per plate, lab frame [m] (NaN unloaded).
        vertical_axis: 0, 1 or 2: the lab axis of gravity.
        vertical_sign: +1 or -1: the sign that makes the standing load positive.
        markers_m: Label → (n_marker, 3) positions [m] (NaN in gaps).
        marker_units: The file's ``POINT:UNITS``.
        analogs: Label → (n_analog,) values in the file's units.
        analog_units: Label → unit.
    """

    path: Path
    analog_rate_Hz: float
    marker_rate_Hz: float
    t_analog: np.ndarray
    t_marker: np.ndarray
    plate_force_N: tuple[np.ndarray, ...]
    plate_cop_m: tuple[np.ndarray, ...]
    vertical_axis: int
    vertical_sign: float
    markers_m: dict[str, np.ndarray] = field(default_factory=dict)
    marker_units: str = "mm"
    analogs: dict[str, np.ndarray] = field(default_factory=dict)
    analog_units: dict[str, str] = field(default_factory=dict)

    @property
    def plate_vertical_N(self) -> tuple[np.ndarray, ...]:
        """Each plate's vertical force, standing load positive [N] (not zeroed)."""
        return tuple(self.vertical_sign * f[:, self.vertical_axis] for f in self.plate_force_N)

    def marker(self, label: str, flag: str = "--marker") -> np.ndarray:
        """A marker's (n, 3) trajectory [m]; a missing label names the closest ones."""
        return lookup(self.markers_m, label, self.path, "marker", flag)

    def analog(self, label: str, flag: str = "--emg-channel") -> np.ndarray:
        """An analog channel by label; a missing label names the closest ones."""
        return lookup(self.analogs, label, self.path, "analog channel", flag)


def lookup(table: dict, label: str, path, what: str, flag: str):
    """``table[label]``, else a :class:`DataError` naming ``flag`` and the closest labels."""
    if label in table:
        return table[label]
    close = difflib.get_close_matches(label, list(table), n=3, cutoff=0.5)
    hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    listing = ", ".join(list(table)[:12]) + (" ..." if len(table) > 12 else "")
    raise DataError(
        path, f"{flag} {label!r}", f"no {what} of that label (the file has: {listing}){hint}"
    )


def _value(group: dict, key: str, default=None):
    item = group.get(key)
    return default if item is None else item.get("value", default)


def _labels(group: dict, n: int) -> list[str]:
    labels: list[str] = []
    for key in ("LABELS", "LABELS2", "LABELS3", "LABELS4"):
        labels += [str(x).strip() for x in (_value(group, key, []) or [])]
    labels = labels[:n] + [f"channel_{i + 1}" for i in range(len(labels), n)]
    seen: dict[str, int] = {}
    out = []
    for lab in labels:  # duplicated labels get a suffix, so each stays reachable
        seen[lab] = seen.get(lab, 0) + 1
        out.append(lab if seen[lab] == 1 else f"{lab}#{seen[lab]}")
    return out


def read_c3d(path: str | Path) -> C3dFile:
    """Read a C3D file's plates, markers and analog channels (see the module docstring).

    Raises:
        DataError: a missing or unreadable file, or one without analog data.
        MissingExtraError: ezc3d is not installed.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "file", "not found")
    ezc3d = _ezc3d()
    try:
        c = ezc3d.c3d(str(path), extract_forceplat_data=True)
    except Exception as exc:  # ezc3d raises plain RuntimeErrors / IOErrors on a bad file
        raise DataError(path, "file", f"not a readable C3D file ({exc})") from None
    p = c["parameters"]
    pts = np.asarray(c["data"]["points"], float)
    ana = np.asarray(c["data"]["analogs"], float)
    fr = float(
        np.ravel(_value(p["POINT"], "RATE", [0.0]))[0] or c["header"]["points"]["frame_rate"]
    )
    fa = float(np.ravel(_value(p.get("ANALOG", {}), "RATE", [0.0]) or [0.0])[0] or 0.0)
    if fa <= 0 or ana.size == 0:
        raise DataError(path, "ANALOG", "the file has no analog data (no force plate, no EMG)")
    n_a = ana.shape[2]
    t_a = np.arange(n_a) / fa
    t_m = np.arange(pts.shape[2]) / fr if fr > 0 else np.zeros(0)
    units = _value(p["POINT"], "UNITS", ["mm"]) or ["mm"]
    unit = str(units[0]).strip().lower() if len(units) else "mm"
    if unit not in _TO_M:
        raise DataError(path, "POINT:UNITS", f"{unit!r} is not a length unit (mm, cm, m)")
    scale = _TO_M[unit]
    mlabels = _labels(p["POINT"], pts.shape[1])
    markers = {}
    for i, lab in enumerate(mlabels):
        xyz = pts[:3, i, :].T * scale
        if pts.shape[0] > 3:
            xyz[pts[3, i, :] < 0] = np.nan
        markers[lab] = xyz
    alabels = _labels(p["ANALOG"], ana.shape[1])
    aunits = [str(u).strip() for u in (_value(p["ANALOG"], "UNITS", []) or [])]
    analogs = {lab: ana[0, i, :] for i, lab in enumerate(alabels)}
    analog_units = {lab: (aunits[i] if i < len(aunits) else "") for i, lab in enumerate(alabels)}
    forces, cops = [], []
    for pf in c["data"].get("platform", []):
        f = np.asarray(pf["force"], float).T  # (n, 3)
        if f.shape[0] != n_a:
            raise DataError(path, "FORCE_PLATFORM", "plate samples do not match the analog rate")
        fu = str(pf.get("unit_force", "N")).strip()
        if fu not in ("N", ""):
            raise DataError(path, "FORCE_PLATFORM", f"force unit {fu!r}, expected N")
        cop = np.asarray(pf["center_of_pressure"], float).T
        cop = cop * _TO_M.get(str(pf.get("unit_position", "mm")).strip().lower(), 1e-3)
        forces.append(f)
        cops.append(cop)
    axis, sign = 2, 1.0
    if forces:
        total = np.sum(forces, axis=0)
        med = np.median(total, axis=0)
        axis = int(np.argmax(np.abs(med)))
        sign = 1.0 if med[axis] >= 0 else -1.0
        for f, cop in zip(forces, cops, strict=True):
            cop[np.abs(f[:, axis]) < COP_MIN_LOAD_N] = np.nan
    return C3dFile(
        path=path,
        analog_rate_Hz=fa,
        marker_rate_Hz=fr,
        t_analog=t_a,
        t_marker=t_m,
        plate_force_N=tuple(forces),
        plate_cop_m=tuple(cops),
        vertical_axis=axis,
        vertical_sign=sign,
        markers_m=markers,
        marker_units=unit,
        analogs=analogs,
        analog_units=analog_units,
    )


def c3d_info(path: str | Path) -> dict:
    """What a C3D file holds: plates, markers, analog channels, rates, durations.

    Returns:
        A JSON-ready dict (``jumpctl c3d-info`` prints it as text, ``--json`` as is).
    """
    f = read_c3d(path)
    gaps = {k: int(np.isnan(v[:, 0]).sum()) for k, v in f.markers_m.items()}
    return {
        "file": str(f.path),
        "analog_rate_Hz": f.analog_rate_Hz,
        "marker_rate_Hz": f.marker_rate_Hz,
        "analog_duration_s": len(f.t_analog) / f.analog_rate_Hz,
        "marker_duration_s": len(f.t_marker) / f.marker_rate_Hz if f.marker_rate_Hz else 0.0,
        "vertical_axis": "xyz"[f.vertical_axis],
        "plates": [
            {
                "index": i + 1,
                "vertical_force_median_N": float(np.median(fz)),
                "vertical_force_max_N": float(np.max(fz)),
                "loaded_fraction": float(np.mean(fz > COP_MIN_LOAD_N)),
            }
            for i, fz in enumerate(f.plate_vertical_N)
        ],
        "marker_units": f.marker_units,
        "markers": {k: {"missing_frames": gaps[k]} for k in f.markers_m},
        "analogs": {k: {"unit": f.analog_units[k]} for k in f.analogs},
    }


def format_info(info: dict) -> str:
    """The text ``jumpctl c3d-info`` prints."""
    lines = [
        f"{info['file']}",
        f"  analog  {info['analog_rate_Hz']:g} Hz, {info['analog_duration_s']:.3f} s",
        f"  markers {info['marker_rate_Hz']:g} Hz, {info['marker_duration_s']:.3f} s, "
        f"units {info['marker_units']} (read as m)",
        f"  vertical axis {info['vertical_axis']}",
        f"  force plates: {len(info['plates'])}",
    ]
    for pl in info["plates"]:
        lines.append(
            f"    plate {pl['index']}: median {pl['vertical_force_median_N']:.1f} N, max "
            f"{pl['vertical_force_max_N']:.1f} N, loaded {100 * pl['loaded_fraction']:.0f} %"
        )
    lines.append(f"  markers: {len(info['markers'])}")
    for k, v in info["markers"].items():
        gap = f" ({v['missing_frames']} frames missing)" if v["missing_frames"] else ""
        lines.append(f"    {k}{gap}")
    lines.append(f"  analog channels: {len(info['analogs'])}")
    for k, v in info["analogs"].items():
        lines.append(f"    {k} [{v['unit']}]" if v["unit"] else f"    {k}")
    return "\n".join(lines)
