"""The ankle marker on the force plate's clock (for y_TA = y_T − y_A, eq. 16)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import signal

from jumpctl.exceptions import DataError
from jumpctl.study.csvdata import check_rate, read_columns

__all__ = ["ankle_on_clock", "ankle_signal_on_clock"]


def ankle_on_clock(
    path: str | Path, t_clock: np.ndarray, cutoff_Hz: float = 10.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ankle-marker height, velocity and acceleration on the plate's clock.

    Raises:
        DataError: bad file, sampling below 50 Hz, or a record that does not cover the clock.
    """
    d = read_columns(path, ("time_s", "ankle_z_m"))
    return ankle_signal_on_clock(path, d["time_s"], d["ankle_z_m"], t_clock, cutoff_Hz)


def ankle_signal_on_clock(
    path: str | Path,
    t: np.ndarray,
    z: np.ndarray,
    t_clock: np.ndarray,
    cutoff_Hz: float = 10.0,
    what: str = "column 'time_s'",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`ankle_on_clock` on a marker height already read; gaps (NaN) are filled linearly.

    Raises:
        DataError: sampling below 50 Hz, a gap over 0.1 s, or a record that does not cover the
            clock.
    """
    fs = check_rate(path, t, None, min_rate_Hz=50.0)
    gap = np.isnan(z)
    if gap.any():
        if gap.all():
            raise DataError(path, what, "the marker is missing in every frame")
        edges = np.diff(np.concatenate([[0], gap.astype(int), [0]]))
        longest = int(np.max(np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)))
        if longest / fs > 0.1:
            raise DataError(
                path, what, f"has a gap of {longest / fs * 1e3:.0f} ms (at most 100 ms is filled)"
            )
        z = np.interp(t, t[~gap], z[~gap])
    if t[0] > t_clock[0] + 1e-9 or t[-1] < t_clock[-1] - 1e-9:
        raise DataError(
            path,
            what,
            f"covers {t[0]:.3f}-{t[-1]:.3f} s, the force plate needs {t_clock[0]:.3f}-"
            f"{t_clock[-1]:.3f} s",
        )
    b, a = signal.butter(2, min(cutoff_Hz / (fs / 2), 0.99))
    zf = signal.filtfilt(b, a, z)
    dz = np.gradient(zf, t)
    ddz = np.gradient(dz, t)
    return (np.interp(t_clock, t, zf), np.interp(t_clock, t, dz), np.interp(t_clock, t, ddz))
