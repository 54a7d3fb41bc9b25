"""C3D trials of the analytic jump, as a lab would record them (test fixtures, ezc3d).

:func:`write_analytic_c3d` writes the analytic countermovement jump of
:mod:`jumpctl.study.synthetic` (independent of the project's model) into a C3D file with what
real recordings have: long quiet standing, two type-2 force plates sharing the load, each
with its own offset, drift and noise; markers in millimetres at 200 Hz with a gap; an EMG
channel in millivolts with a lab's channel name; optionally several repetitions in one file.
It returns the truth (each jump's mass, onset, take-off, landing, flight heights, and the
ankle angle the markers were built from).

Markers (sagittal plane x forward, z up; lateral offsets y): the foot is rigid and pitches
about its ground contact under the first metatarsophalangeal joint by the analytic jump's foot
pitch θ (heel up > 0), the heel and toe markers at the same height on the flat foot; the
shank leans forward from the vertical by β(t) (a smooth bump through the countermovement, an
assumption of the fixture). The ankle angle of :func:`jumpctl.study.trial.ankle_angle_from_markers`
is then θ − β by construction.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from jumpctl.study.c3d import _ezc3d
from jumpctl.study.synthetic import AnalyticJump, analytic_force, ankle_kinematics, emg_record

__all__ = ["write_analytic_c3d", "LABELS"]

#: The fixture's channel and marker names (as odd as a lab's).
LABELS = {
    "emg": "Voltage.GASMED_R",
    "ankle": "Sub01:RANK",
    "heel": "Sub01:RHEE",
    "toe": "Sub01:RTOE",
    "knee": "Sub01:RKNE",
}

_SHANK_M_PER_STATURE = 0.246  # de Leva 1996 (knee to lateral malleolus), fraction of stature


def _foot_points(jump: AnalyticJump, z_ankle: np.ndarray, pitch: np.ndarray) -> dict:
    """Heel, toe and ankle (x, z) [m] of the rigid foot pitched about the MTP contact at x = 0."""
    f = jump.foot
    L = f.foot_length_m
    heel0 = np.array([-0.72 * L, 0.03])  # flat foot, heel and toe markers 3 cm up
    toe0 = np.array([0.25 * L, 0.03])
    ank0 = np.array([-f.mtp_to_ankle_m, f.ankle_height_m])
    c, s = np.cos(pitch), np.sin(pitch)

    def rot(p):  # heel up: clockwise about the contact
        return np.column_stack([p[0] * c + p[1] * s, -p[0] * s + p[1] * c])

    heel, toe, ank = rot(heel0), rot(toe0), rot(ank0)
    lift = z_ankle - ank[:, 1]  # in flight the whole foot moves with the ankle marker
    for p in (heel, toe, ank):
        p[:, 1] += lift
    return {"heel": heel, "toe": toe, "ankle": ank}


def write_analytic_c3d(
    path: str | Path,
    jump: AnalyticJump | None = None,
    repetitions: int = 1,
    analog_rate_Hz: float = 2000.0,
    marker_rate_Hz: float = 200.0,
    plate_share: float = 0.46,
    plate_offsets_N: tuple[float, float] = (35.0, -22.0),
    plate_drifts_N_per_s: tuple[float, float] = (0.6, -0.4),
    plate_noise_N: float = 1.5,
    marker_gap_s: tuple[float, float] | None = (1.0, 1.06),
    seed: int = 0,
) -> dict:
    """Write the analytic jump (``repetitions`` times) as a C3D trial; returns the truth.

    Args:
        path: The file to write.
        jump: The analytic jump (default: 3.5 s of quiet standing).
        repetitions: Jumps in the file (each after its own quiet standing).
        analog_rate_Hz: Plates and EMG [Hz].
        marker_rate_Hz: Markers [Hz].
        plate_share: Fraction of the load on plate 1.
        plate_offsets_N: Each plate's constant offset [N].
        plate_drifts_N_per_s: Each plate's drift [N/s].
        plate_noise_N: White noise of each plate [N].
        marker_gap_s: A gap of the knee marker [s] (None: no gap).
        seed: Noise seed.
    """
    ezc3d = _ezc3d()
    jump = jump or AnalyticJump(quiet_s=3.5)
    rng = np.random.default_rng(seed)
    tr = analytic_force(jump)
    T = float(tr["duration_s"])
    ratio = int(round(analog_rate_Hz / marker_rate_Hz))  # C3D: analog samples per frame
    n_m = int(round(repetitions * T * marker_rate_Hz))
    n_a = n_m * ratio
    ta = np.arange(n_a) / analog_rate_Hz
    tm = np.arange(n_m) / marker_rate_Hz
    F = tr["force_N"](np.mod(ta, T))
    t_act = tr["takeoff_time_s"] - 0.15
    emg = np.zeros(n_a)
    z = np.zeros(n_m)
    for r in range(repetitions):
        k = (ta >= r * T) & (ta < (r + 1) * T)
        emg[k] = emg_record(ta[k] - r * T, t_act, tr["takeoff_time_s"], 0.04, rng)
        km = (tm >= r * T) & (tm < (r + 1) * T)
        z[km] = ankle_kinematics(jump, tr, tm[km] - r * T)[0]
    pitch0 = jump.foot.pitch_at(np.clip(z, 0.0, jump.foot.radius_m))
    tl = np.mod(tm, T)
    flight = (tl >= tr["takeoff_time_s"]) & (tl < tr["landing_time_s"])
    pitch = np.where(flight, math.radians(jump.takeoff_foot_pitch_deg), pitch0)
    span = tr["takeoff_time_s"] - tr["movement_onset_s"]
    u = np.clip((tl - tr["movement_onset_s"]) / span, 0.0, 1.0)
    beta = np.radians(8.0 + 22.0 * np.sin(np.pi * u) ** 2)
    foot = _foot_points(jump, z, pitch)
    shank = _SHANK_M_PER_STATURE * jump.height_m
    x0, y0 = 0.25, 0.12  # the MTP contact in the lab [m]
    pts = np.zeros((4, 4, n_m))
    for i, (key, y) in enumerate((("ankle", 0.04), ("heel", 0.0), ("toe", 0.0))):
        pts[0, i] = x0 + foot[key][:, 0]
        pts[1, i] = y0 + y
        pts[2, i] = foot[key][:, 1]
    pts[0, 3] = pts[0, 0] + shank * np.sin(beta)
    pts[1, 3] = y0 + 0.07  # the knee marker sits further out: projected away
    pts[2, 3] = pts[2, 0] + shank * np.cos(beta)
    pts[:3] += rng.normal(0, 0.5e-3, pts[:3].shape)
    pts[:3] *= 1e3  # mm
    if marker_gap_s is not None:
        pts[:3, 3, (tm >= marker_gap_s[0]) & (tm < marker_gap_s[1])] = np.nan
    analogs = np.zeros((1, 13, n_a))
    for p, (share, off, drift) in enumerate(
        zip((plate_share, 1 - plate_share), plate_offsets_N, plate_drifts_N_per_s, strict=True)
    ):
        analogs[0, 6 * p + 2] = share * F + off + drift * ta + rng.normal(0, plate_noise_N, n_a)
        for j in (0, 1, 3, 4, 5):
            analogs[0, 6 * p + j] = rng.normal(0, 0.5, n_a)
    analogs[0, 12] = emg * 1e3  # mV
    c = ezc3d.c3d()
    pp = c["parameters"]
    pp["POINT"]["RATE"]["value"] = [marker_rate_Hz]
    pp["POINT"]["LABELS"]["value"] = [LABELS[k] for k in ("ankle", "heel", "toe", "knee")]
    pp["POINT"]["UNITS"]["value"] = ["mm"]
    pp["ANALOG"]["RATE"]["value"] = [analog_rate_Hz]
    labels = []
    for p in (1, 2):
        labels += [f"Force.F{a}{p}" for a in "xyz"] + [f"Moment.M{a}{p}" for a in "xyz"]
    pp["ANALOG"]["LABELS"]["value"] = [*labels, LABELS["emg"]]
    pp["ANALOG"]["UNITS"]["value"] = ["N", "N", "N", "Nmm", "Nmm", "Nmm"] * 2 + ["mV"]
    c["data"]["points"] = pts
    c["data"]["analogs"] = analogs
    fp = pp["FORCE_PLATFORM"]
    fp["USED"]["value"] = [2]
    fp["TYPE"]["value"] = [2, 2]
    fp["ZERO"]["value"] = [0, 0]
    fp["CHANNEL"]["value"] = np.arange(1, 13).reshape(2, 6).T
    corners = np.zeros((3, 4, 2))
    for p, xc in enumerate((0.0, 600.0)):  # plates side by side, 600 x 400 mm
        corners[:, :, p] = np.array(
            [[xc + 600, 400, 0], [xc, 400, 0], [xc, 0, 0], [xc + 600, 0, 0]], float
        ).T
    fp["CORNERS"]["value"] = corners
    fp["ORIGIN"]["value"] = np.zeros((3, 2))
    c.write(str(path))
    g = jump.gravity_mps2
    jumps = [
        {
            "movement_onset_s": r * T + tr["movement_onset_s"],
            "takeoff_time_s": r * T + tr["takeoff_time_s"],
            "landing_time_s": r * T + tr["landing_time_s"],
            "activation_time_s": r * T + t_act,
        }
        for r in range(repetitions)
    ]
    return {
        "body_mass_kg": jump.body_mass_kg,
        "height_m": jump.height_m,
        "flight_height_m": tr["flight_height_m"],
        "flight_time_s": tr["flight_time_s"],
        "flight_time_height_m": g * tr["flight_time_s"] ** 2 / 8,
        "jump_height_m": tr["jump_height_m"],
        "jumps": jumps,
        "labels": dict(LABELS),
        "plate_centres_m": [[0.3, 0.2, 0.0], [0.9, 0.2, 0.0]],
        "ankle_angle_rad": {"t": tm, "angle": pitch - beta},
        "analog_rate_Hz": analog_rate_Hz,
        "marker_rate_Hz": marker_rate_Hz,
    }
