"""One trial's signals, whatever file they came from: the *read* stage of ``jumpctl analyze``.

A :class:`Trial` holds each force plate's vertical force on one clock, and optionally the
ankle marker's height, a raw EMG channel and the ankle angle from markers, each a
:class:`Signal` on its own clock. One reader per file kind fills it:

* :func:`read_csv_trial`: the project's CSV files (:mod:`jumpctl.study.recordings`);
* :func:`read_text_trial`: OpenSim ``.mot``/``.sto`` or a force-platform text export
  (:mod:`jumpctl.study.forcetext`), plates only;
* :func:`read_c3d_trial`: a C3D file (:mod:`jumpctl.study.c3d`): plates, the named EMG channel
  and markers.

**Ankle angle from markers** (:func:`ankle_angle_from_markers`): the markers are projected on
the sagittal plane — the plane through the vertical and the foot's forward direction, which is
the horizontal part of the heel → toe vector averaged over the trial — and the angle is
measured in that plane between the shank (ankle → knee marker) and the foot (heel → toe
marker), less 90°: 0 with the shank perpendicular to the foot, positive in plantar flexion
(the heel up relative to the shank). Out-of-plane motion of the markers does not enter it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from jumpctl.exceptions import DataError
from jumpctl.study.csvdata import read_columns

__all__ = [
    "Signal",
    "Trial",
    "read_csv_trial",
    "read_text_trial",
    "read_c3d_trial",
    "ankle_angle_from_markers",
    "C3dLabels",
]


@dataclass(frozen=True)
class Signal:
    """A sampled signal and the file (and label) it came from.

    Attributes:
        source: The file.
        label: Its column or channel (for messages).
        t: Time [s].
        x: Values (SI units).
    """

    source: Path
    label: str
    t: np.ndarray
    x: np.ndarray


@dataclass(frozen=True)
class Trial:
    """The read stage's result.

    Attributes:
        source: The force-plate file (names the trial).
        t: Force-plate time [s].
        plates_N: Each plate's vertical force [N] (raw: any offset).
        ankle_z: Ankle-marker height [m], or None.
        emg: Raw EMG [V], or None.
        ankle_angle: Ankle angle from markers [rad] (module docstring), or None.
        plate_cop_m: Each plate's centre of pressure (n, 3) [m], when the file has it.
        missing: The labels asked for that the file lacks (``read_c3d_trial(...,
            missing_ok=True)``), each in words; what needs them is not analysed.
    """

    source: Path
    t: np.ndarray
    plates_N: tuple[np.ndarray, ...]
    ankle_z: Signal | None = None
    emg: Signal | None = None
    ankle_angle: Signal | None = None
    plate_cop_m: tuple[np.ndarray, ...] | None = None
    missing: tuple[str, ...] = ()

    @property
    def force_N(self) -> np.ndarray:
        """The plates' summed vertical force [N] (not zeroed)."""
        return np.sum(self.plates_N, axis=0)

    def window(self, t0: float, t1: float) -> Trial:
        """The trial cut to [t0, t1] on every clock (one jump of a record of several)."""

        def cut(s: Signal | None) -> Signal | None:
            if s is None:
                return None
            k = (s.t >= t0) & (s.t <= t1)
            return replace(s, t=s.t[k], x=s.x[k])

        k = (self.t >= t0) & (self.t <= t1)
        cop = None if self.plate_cop_m is None else tuple(c[k] for c in self.plate_cop_m)
        return replace(
            self,
            t=self.t[k],
            plates_N=tuple(p[k] for p in self.plates_N),
            ankle_z=cut(self.ankle_z),
            emg=cut(self.emg),
            ankle_angle=cut(self.ankle_angle),
            plate_cop_m=cop,
        )


def read_csv_trial(
    plate: str | Path,
    ankle: str | Path | None = None,
    emg: str | Path | None = None,
    plate_rate_Hz: float | None = None,
) -> Trial:
    """The project's CSV files (``--plate``, ``--ankle``, ``--emg``).

    Raises:
        DataError: an unreadable file (named, with its column and line).
    """
    from jumpctl.study.plate import read_force

    t, F = read_force(plate, plate_rate_Hz)
    a = e = None
    if ankle is not None:
        d = read_columns(ankle, ("time_s", "ankle_z_m"))
        a = Signal(Path(ankle), "column 'ankle_z_m'", d["time_s"], d["ankle_z_m"])
    if emg is not None:
        d = read_columns(emg, ("time_s", "emg_V"), min_rows=200)
        e = Signal(Path(emg), "column 'emg_V'", d["time_s"], d["emg_V"])
    return Trial(Path(plate), t, (F,), a, e)


def read_text_trial(
    path: str | Path, rate_Hz: float | None = None, columns: tuple[str, ...] = ()
) -> Trial:
    """An OpenSim storage file or a force-platform export (plates only).

    Raises:
        DataError: see :func:`jumpctl.study.forcetext.read_force_text`.
    """
    from jumpctl.study.forcetext import read_force_text

    pf = read_force_text(path, rate_Hz, columns)
    if pf.rate_Hz < 500.0:
        raise DataError(path, "sampling", f"{pf.rate_Hz:.1f} Hz, need at least 500 Hz")
    return Trial(Path(path), pf.t, pf.plates_N)


@dataclass(frozen=True)
class C3dLabels:
    """The labels that name a C3D file's channels and markers (all optional).

    Attributes:
        emg: Analog channel of m. gastrocnemius EMG (``--emg-channel``).
        emg_scale: Factor from the channel's unit to volts (``mV``: 1e-3; default from the
            file's ``ANALOG:UNITS``: V, mV, uV).
        ankle: Ankle marker, e.g. the lateral malleolus (``--ankle-marker``).
        heel: Heel marker (``--heel-marker``).
        toe: Toe marker (``--toe-marker``).
        knee: Knee marker, e.g. the lateral epicondyle (``--knee-marker``).
    """

    emg: str | None = None
    ankle: str | None = None
    heel: str | None = None
    toe: str | None = None
    knee: str | None = None


_VOLTS = {"v": 1.0, "mv": 1e-3, "uv": 1e-6, "µv": 1e-6, "": 1.0}


def ankle_angle_from_markers(
    heel: np.ndarray, toe: np.ndarray, ankle: np.ndarray, knee: np.ndarray, vertical: int = 2
) -> np.ndarray:
    """Sagittal-plane ankle angle [rad] from four marker trajectories (module docstring).

    Args:
        heel: (n, 3) heel marker [m].
        toe: (n, 3) toe marker [m].
        ankle: (n, 3) ankle marker [m].
        knee: (n, 3) knee marker [m].
        vertical: The lab axis of gravity.

    Returns:
        (n,) angle, 0 with the shank perpendicular to the foot, plantar flexion positive (NaN
        where a marker is missing).
    """
    foot = toe - heel
    horiz = [i for i in range(3) if i != vertical]
    fwd = np.nanmean(foot[:, horiz], axis=0)
    fwd = fwd / np.linalg.norm(fwd)

    def plane(v: np.ndarray) -> np.ndarray:
        return np.column_stack([v[:, horiz] @ fwd, v[:, vertical]])

    f2, s2 = plane(foot), plane(knee - ankle)
    ang_f = np.arctan2(f2[:, 1], f2[:, 0])
    ang_s = np.arctan2(s2[:, 1], s2[:, 0])
    # shank direction relative to the foot's, counter-clockwise in the (forward, up) plane:
    # 90 deg when perpendicular; a plantar-flexed foot (toes down relative to the shank) opens it
    rel = np.unwrap(ang_s - ang_f)
    return rel - np.pi / 2


def read_c3d_trial(
    path: str | Path, labels: C3dLabels = C3dLabels(), missing_ok: bool = False
) -> Trial:
    """Plates, the named EMG channel, the ankle marker's height and the ankle angle.

    Args:
        path: The C3D file.
        labels: The channel and markers to read.
        missing_ok: A label the file lacks leaves out what needs it (listed in
            :attr:`Trial.missing`) instead of refusing the file (``analyze-batch``, whose
            labels are batch-wide).

    Raises:
        DataError: no force plate, an unknown label (with the closest ones; not with
            ``missing_ok``), an EMG channel whose unit is not a voltage, or an incomplete set
            of angle markers.
    """
    from jumpctl.study.c3d import read_c3d

    f = read_c3d(path)
    path = Path(path)
    if not f.plate_force_N:
        raise DataError(path, "FORCE_PLATFORM", "the file describes no force plate")
    missing: list[str] = []
    if missing_ok:
        labels, missing = _present(f, labels)
    emg = ankle = angle = None
    if labels.emg is not None:
        x = f.analog(labels.emg)
        unit = f.analog_units.get(labels.emg, "").strip().lower()
        if unit not in _VOLTS:
            raise DataError(
                path, f"--emg-channel {labels.emg!r}", f"unit {unit!r} is not a voltage"
            )
        emg = Signal(path, f"analog channel {labels.emg!r}", f.t_analog, x * _VOLTS[unit])
    if labels.ankle is not None:
        m = f.marker(labels.ankle, "--ankle-marker")
        z = f.vertical_sign * m[:, f.vertical_axis]
        ankle = Signal(path, f"marker {labels.ankle!r}", f.t_marker, z)
    given = {"--heel-marker": labels.heel, "--toe-marker": labels.toe, "--knee-marker": labels.knee}
    if missing and (ankle is None or any(v is None for v in given.values())):
        given = {}  # the file lacks an angle marker: no angle (what is missing is listed)
    if any(v is not None for v in given.values()):
        missing = [k for k, v in given.items() if v is None]
        if labels.ankle is None:
            missing.insert(0, "--ankle-marker")
        if missing:
            raise DataError(
                path, missing[0], "the ankle angle needs the heel, toe, ankle and knee markers"
            )
        ang = ankle_angle_from_markers(
            f.marker(labels.heel, "--heel-marker"),
            f.marker(labels.toe, "--toe-marker"),
            f.marker(labels.ankle, "--ankle-marker"),
            f.marker(labels.knee, "--knee-marker"),
            f.vertical_axis,
        )
        angle = Signal(path, "ankle angle from markers", f.t_marker, ang)
    return Trial(
        path, f.t_analog, f.plate_vertical_N, ankle, emg, angle, f.plate_cop_m, tuple(missing)
    )


def _present(f, labels: C3dLabels) -> tuple[C3dLabels, list[str]]:
    """``labels`` without those the file lacks, and those, in words."""
    missing = []
    keep = {}
    for name, flag, table, what in (
        ("emg", "--emg-channel", f.analogs, "analog channel"),
        ("ankle", "--ankle-marker", f.markers_m, "marker"),
        ("heel", "--heel-marker", f.markers_m, "marker"),
        ("toe", "--toe-marker", f.markers_m, "marker"),
        ("knee", "--knee-marker", f.markers_m, "marker"),
    ):
        label = getattr(labels, name)
        if label is not None and label not in table:
            missing.append(f"{flag} {label!r}: no {what} of that label")
            label = None
        keep[name] = label
    return C3dLabels(**keep), missing
