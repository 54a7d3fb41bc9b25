"""The ankle marker on the force plate's clock (for y_TA = y_T − y_A, eq. 16)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import signal

from jumpctl.exceptions import DataError
from jumpctl.study.csvdata import check_rate, read_columns

__all__ = ["ankle_on_clock"]


def ankle_on_clock(
    path: str | Path, t_clock: np.ndarray, cutoff_Hz: float = 10.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ankle-marker height, velocity and acceleration on the plate's clock.

    Raises:
        DataError: bad file, sampling below 50 Hz, or a record that does not cover the clock.
    """
    d = read_columns(path, ("time_s", "ankle_z_m"))
    t, z = d["time_s"], d["ankle_z_m"]
    fs = check_rate(path, t, None, min_rate_Hz=50.0)
    if t[0] > t_clock[0] + 1e-9 or t[-1] < t_clock[-1] - 1e-9:
        raise DataError(
            path,
            "column 'time_s'",
            f"covers {t[0]:.3f}-{t[-1]:.3f} s, the force plate needs {t_clock[0]:.3f}-"
            f"{t_clock[-1]:.3f} s",
        )
    b, a = signal.butter(2, min(cutoff_Hz / (fs / 2), 0.99))
    zf = signal.filtfilt(b, a, z)
    dz = np.gradient(zf, t)
    ddz = np.gradient(dz, t)
    return (np.interp(t_clock, t, zf), np.interp(t_clock, t, dz), np.interp(t_clock, t, ddz))
