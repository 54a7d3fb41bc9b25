"""Measured-data processing of §2.2.3–2.2.6: the file formats and the public functions.

File formats (CSV with a header row; SI units; one shared clock for all files):

=================  =============================  ============================================
file               columns                        content
=================  =============================  ============================================
force plate        ``time_s``, ``force_z_N``      vertical ground force, ≥ 500 Hz (1 kHz in
                   (or several ``force_z*_N``,    the chapter); zeroed with the subject
                   summed; or one plain column    standing (standing ≈ 0 N, flight ≈ −m g) or
                   at ``--rate HZ``)              the raw load (standing ≈ m g, flight ≈ 0 N)
ankle marker       ``time_s``, ``ankle_z_m``      height of the ankle marker [m], ≥ 50 Hz
EMG                ``time_s``, ``emg_V``          raw surface EMG of m. gastrocnemius, ≥ 500 Hz
free vibration     ``time_s``, ``angle_rad``      ankle angle of one leg oscillating against a
                                                  load of known moment of inertia
=================  =============================  ============================================

Processing, one module per record:

* :mod:`jumpctl.study.plate` (§2.2.3, eq. 15): body mass, offset and drift, COG by double
  integration, jump height by take-off impulse and by flight time, movement phases.
* :mod:`jumpctl.study.ankle`: the marker low-pass filtered onto the plate's clock;
  y_TA = y_T − y_A (eq. 16).
* :mod:`jumpctl.study.emg` (§2.2.4, 2.2.6): band-pass 1–200 Hz, rectification, low-pass,
  normalisation; activation at 95 % of the burst's rise.
* :mod:`jumpctl.study.vibration` (§2.2.5): damped-cosine fit → K, B → k, b, with its quality.

Every reader and analysis raises :class:`~jumpctl.exceptions.DataError` naming the file, the
column or property and the reason — for malformed files and for records that carry no signal.
"""

from __future__ import annotations

from jumpctl.exceptions import DataError
from jumpctl.study.ankle import ankle_on_clock
from jumpctl.study.csvdata import check_rate, read_columns
from jumpctl.study.emg import EmgAnalysis, analyze_emg
from jumpctl.study.plate import PlateAnalysis, analyze_force, analyze_plate, read_force
from jumpctl.study.vibration import VibrationAnalysis, analyze_vibration

__all__ = [
    "read_columns",
    "check_rate",
    "read_force",
    "PlateAnalysis",
    "analyze_plate",
    "analyze_force",
    "ankle_on_clock",
    "EmgAnalysis",
    "analyze_emg",
    "VibrationAnalysis",
    "analyze_vibration",
    "DataError",
]
