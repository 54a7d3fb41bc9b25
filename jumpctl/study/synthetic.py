"""Recordings of an analytic countermovement jump, independent of the project's model.

Nothing here uses the project's dynamics, controller or anthropometry: the jump is a vertical
force–time profile of an ordinary adult, written as a monotone piecewise-cubic interpolant
(PCHIP) through a few knots of F/(m g) that follow the phases of a countermovement jump
(McMahon et al. 2018, Strength Cond J 40:96): quiet standing, unweighting to 0.42 body
weights, braking and propulsion with a peak of 2.6 body weights (for 0.30 m; lowest COG
0.29 m below standing, take-off 0.15 m above it), take-off where the force
reaches zero, a flight, and a landing. The force is a piecewise polynomial, so the truth —
the COG velocity and height at take-off, flight time, jump height — follows from its exact
antiderivatives (:meth:`scipy.interpolate.PPoly.antiderivative`), not from the analysis code.
One knot (the propulsion peak) is solved for so that the flight height v_to²/2g equals the
requested one.

The ankle marker stays still until the lowest COG, then rises with a cubic Hermite profile
over the last 0.2 s of the push (the heel lifting and the ankle extending) and moves with the
COG in flight (a rigid posture); after landing it returns to its standing height.

EMG: band-limited noise (20–450 Hz) times an excitation envelope: rest at 3 %, then a burst
that rises linearly over ``rise_s`` (0 = a sharp onset) to a plateau held until take-off. The
true activation instant is where the excitation reaches 95 % of the plateau — the chapter's
rule (§2.2.6) applied to the excitation itself, not to a processed signal.

Free vibration: J θ̈ + B θ̇ + K θ = 0 from a displaced rest, in closed form.

:func:`write_analytic_session` writes the four files in the formats of
:mod:`jumpctl.study.recordings` plus ``truth.json``.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy import interpolate, optimize, signal

from jumpctl.exceptions import ParameterError, require_finite
from jumpctl.io.atomic import atomic_write_text
from jumpctl.io.results import to_jsonable
from jumpctl.study.csvdata import write_columns

__all__ = [
    "AnalyticJump",
    "analytic_force",
    "emg_record",
    "EMG_SHAPES_S",
    "free_vibration_record",
    "write_analytic_session",
    "write_session_files",
]

#: Burst rise times [s] of the EMG shapes exercised in the tests and the README.
EMG_SHAPES_S = {"sharp": 0.0, "ramp40": 0.04, "ramp100": 0.1}

# F/(m g) knots of the stance, times from the movement onset [s]; None: solved for
_KNOTS_T = (0.0, 0.12, 0.25, 0.33, 0.41, 0.48, 0.55, 0.62, 0.70, 0.77, 0.81, 0.84)
_KNOTS_F = (1.0, 0.93, 0.55, 0.42, 0.70, 1.50, 2.30, None, 2.40, 1.70, 0.70, 0.0)
# landing, times from touch-down [s]
_LAND_T = (0.0, 0.025, 0.06, 0.15, 0.30, 0.60)
_LAND_F = (0.0, 2.6, 3.3, 1.4, 0.9, 1.0)


@dataclass(frozen=True)
class AnalyticJump:
    """An analytic countermovement jump.

    Attributes:
        body_mass_kg: m [kg].
        flight_height_m: Target rise of the COG after take-off, v_to²/2g [m].
        quiet_s: Quiet standing before the movement [s].
        after_s: Record after landing [s].
        gravity_mps2: g [m/s²].
    """

    body_mass_kg: float = 75.0
    flight_height_m: float = 0.30
    quiet_s: float = 1.0
    after_s: float = 1.2
    gravity_mps2: float = 9.81

    def __post_init__(self) -> None:
        require_finite(
            self, ("body_mass_kg", "flight_height_m", "quiet_s", "after_s", "gravity_mps2")
        )
        if not 0.05 <= self.flight_height_m <= 0.6:
            raise ParameterError("flight_height_m", self.flight_height_m, "must be 0.05-0.6 m")
        if self.quiet_s < 0.6:
            raise ParameterError("quiet_s", self.quiet_s, "must be >= 0.6 s")


def _stance(peak: float) -> interpolate.PPoly:
    f = [peak if x is None else x for x in _KNOTS_F]
    p = interpolate.PchipInterpolator(_KNOTS_T, f, extrapolate=False)
    return interpolate.PPoly(p.c, p.x, extrapolate=False)


def analytic_force(jump: AnalyticJump | None = None) -> dict:
    """The force profile and its exact truth.

    Returns:
        ``force_N(t)`` (callable, raw load: standing = m g, flight = 0, t from the record's
        start [s]), ``com_rise_m(t)`` and ``com_velocity_mps(t)`` up to take-off, and the truth
        scalars (times on the record's clock).
    """
    jump = jump or AnalyticJump()
    m, g = jump.body_mass_kg, jump.gravity_mps2
    W = m * g
    v_target = math.sqrt(2 * g * jump.flight_height_m)
    T = _KNOTS_T[-1]

    def v_to(peak: float) -> float:
        acc = _stance(peak)  # F/W; a = g (F/W - 1)
        prim = acc.antiderivative()
        return g * (float(prim(T) - prim(0.0)) - T)

    peak = optimize.brentq(lambda p: v_to(p) - v_target, 2.0, 6.0, xtol=1e-13)
    fw = _stance(peak)
    p1 = fw.antiderivative()
    p2 = p1.antiderivative()

    def vel(s):
        return g * (p1(s) - p1(0.0) - s)

    def rise(s):
        return g * (p2(s) - p2(0.0) - p1(0.0) * s - 0.5 * s**2)

    vto = float(vel(T))
    yto = float(rise(T))
    t_flight = 2 * vto / g
    land = interpolate.PchipInterpolator(_LAND_T, _LAND_F, extrapolate=False)
    t0 = jump.quiet_s
    t_to = t0 + T
    t_land = t_to + t_flight

    def force(t):
        t = np.asarray(t, float)
        out = np.ones_like(t)
        st = (t >= t0) & (t < t_to)
        out[st] = fw(t[st] - t0)
        out[(t >= t_to) & (t < t_land)] = 0.0
        la = t >= t_land
        s = t[la] - t_land
        out[la] = np.where(s < _LAND_T[-1], land(np.minimum(s, _LAND_T[-1])), 1.0)
        return W * out

    s = np.linspace(0.0, T, 20001)
    v = vel(s)
    k_vmin = int(np.argmin(v))
    k_low = k_vmin + int(np.flatnonzero(v[k_vmin:] >= 0)[0])
    return {
        "force_N": force,
        "com_velocity_mps": lambda tt: vel(np.clip(np.asarray(tt) - t0, 0.0, T)),
        "com_rise_m": lambda tt: rise(np.clip(np.asarray(tt) - t0, 0.0, T)),
        "body_mass_kg": m,
        "movement_onset_s": t0,
        "lowest_com_time_s": t0 + float(s[k_low]),
        "lowest_com_m": float(rise(s[k_low])),
        "braking_start_s": t0 + float(s[k_vmin]),
        "peak_force_body_weights": float(np.max(fw(s))),
        "takeoff_time_s": t_to,
        "landing_time_s": t_land,
        "flight_time_s": t_flight,
        "takeoff_velocity_mps": vto,
        "takeoff_com_rise_m": yto,
        "flight_height_m": vto**2 / (2 * g),
        "jump_height_m": yto + vto**2 / (2 * g),
        "duration_s": t_land + jump.after_s,
    }


def ankle_height(truth: dict, t: np.ndarray, standing_m: float = 0.10) -> np.ndarray:
    """Ankle-marker height [m]: still, a 0.2 s rise of 0.08 m ending at 1.2 m/s, rigid flight."""
    t_to, t_land = truth["takeoff_time_s"], truth["landing_time_s"]
    rise_s, dz, v_end = 0.2, 0.08, 1.2
    z = np.full_like(t, standing_m)
    r = (t >= t_to - rise_s) & (t < t_to)
    u = (t[r] - (t_to - rise_s)) / rise_s
    z[r] = standing_m + dz * (3 * u**2 - 2 * u**3) + v_end * rise_s * (u**3 - u**2)
    fl = (t >= t_to) & (t < t_land)
    tf = t[fl] - t_to
    v0 = truth["takeoff_velocity_mps"]
    z[fl] = standing_m + dz + v0 * tf - 0.5 * 9.81 * tf**2
    la = t >= t_land
    z_land = standing_m + dz + v0 * (t_land - t_to) - 0.5 * 9.81 * (t_land - t_to) ** 2
    z[la] = standing_m + (z_land - standing_m) * np.exp(-(t[la] - t_land) / 0.04)
    return z


def emg_record(
    t: np.ndarray,
    activation_time_s: float,
    off_time_s: float,
    rise_s: float,
    rng: np.random.Generator,
    amplitude_V: float = 1e-3,
    rest: float = 0.03,
    noise_V: float = 2e-5,
) -> np.ndarray:
    """Raw surface EMG [V] whose excitation reaches 95 % of its plateau at ``activation_time_s``.

    Args:
        t: Uniform time [s] (1 kHz).
        activation_time_s: True activation (95 % of the plateau) [s].
        off_time_s: End of the burst (take-off) [s].
        rise_s: Linear rise time of the burst [s]; 0 for a sharp onset.
        rng: Noise generator.
        amplitude_V: Carrier RMS on the plateau [V].
        rest: Resting excitation (fraction of the plateau).
        noise_V: Amplifier noise RMS [V].
    """
    u = np.full_like(t, rest)
    if rise_s > 0:
        t_start = activation_time_s - (0.95 - rest) / (1 - rest) * rise_s
        r = (t >= t_start) & (t < t_start + rise_s)
        u[r] = rest + (1 - rest) * (t[r] - t_start) / rise_s
        u[(t >= t_start + rise_s) & (t < off_time_s)] = 1.0
    else:
        u[(t >= activation_time_s) & (t < off_time_s)] = 1.0
    fs = 1.0 / float(t[1] - t[0])
    b, a = signal.butter(4, [20 / (fs / 2), min(450 / (fs / 2), 0.99)], btype="band")
    carrier = signal.filtfilt(b, a, rng.normal(size=t.size))
    carrier /= np.std(carrier)
    return amplitude_V * u * carrier + rng.normal(0, noise_V, t.size)


def free_vibration_record(
    t: np.ndarray,
    stiffness_Nm_per_rad: float,
    damping_Nm_s_per_rad: float,
    inertia_kg_m2: float,
    amplitude_rad: float = 0.05,
    rest_rad: float = 0.1,
) -> np.ndarray:
    """θ(t) of J θ̈ + B θ̇ + K θ = 0, released at rest from ``amplitude_rad`` (underdamped)."""
    K, B, J = stiffness_Nm_per_rad, damping_Nm_s_per_rad, inertia_kg_m2
    wn = math.sqrt(K / J)
    zeta = B / (2 * math.sqrt(K * J))
    wd = wn * math.sqrt(1 - zeta**2)
    env = np.exp(-zeta * wn * t)
    return rest_rad + amplitude_rad * env * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))


def write_session_files(out_dir: str | Path, plate, ankle, emg, vibration) -> Path:
    """Write the four recordings, each a (time [s], values) pair, in the README's formats."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name, col, (t, x) in (
        ("plate.csv", "force_z_N", plate),
        ("ankle.csv", "ankle_z_m", ankle),
        ("emg.csv", "emg_V", emg),
        ("vibration.csv", "angle_rad", vibration),
    ):
        write_columns(out / name, ("time_s", col), [t, x])
    return out


def write_analytic_session(
    out_dir: str | Path,
    jump: AnalyticJump | None = None,
    emg_rise_s: float = 0.04,
    activation_before_takeoff_s: float = 0.15,
    mtc_stiffness_N_per_m: float = 2.0e5,
    mtc_damping_N_s_per_m: float = 150.0,
    achilles_moment_arm_m: float = 0.049,
    vibration_inertia_kg_m2: float = 0.6,
    plate_offset_N: float = 0.0,
    plate_drift_N_per_s: float = 0.0,
    plate_noise_N: float = 2.0,
    zeroed: bool = True,
    seed: int = 0,
) -> dict:
    """Write ``plate.csv``, ``ankle.csv``, ``emg.csv``, ``vibration.csv`` and ``truth.json``.

    Args:
        out_dir: Output directory.
        jump: The analytic jump.
        emg_rise_s: Rise time of the EMG burst [s] (0: sharp onset).
        activation_before_takeoff_s: True activation before take-off [s].
        mtc_stiffness_N_per_m: Muscle–tendon complex of one leg, along the tendon [N/m].
        mtc_damping_N_s_per_m: Its damping [N·s/m].
        achilles_moment_arm_m: r converting it to the rig's rotation (K = k r²) [m].
        vibration_inertia_kg_m2: The rig's load J [kg·m²].
        plate_offset_N: Constant offset added to the plate [N].
        plate_drift_N_per_s: Linear drift of the plate [N/s].
        plate_noise_N: White noise SD [N] (plus 1 N of 50 Hz mains).
        zeroed: Plate zeroed with the subject standing (standing ≈ 0 N) or raw load.
        seed: Noise seed.

    Returns:
        The truth record (also in ``truth.json``).
    """
    jump = jump or AnalyticJump()
    rng = np.random.default_rng(seed)
    tr = analytic_force(jump)
    W = jump.body_mass_kg * jump.gravity_mps2
    t = np.round(np.arange(0.0, tr["duration_s"], 1e-3), 9)
    F = tr["force_N"](t) - (W if zeroed else 0.0)
    F += plate_offset_N + plate_drift_N_per_s * t
    F += rng.normal(0, plate_noise_N, t.size) + 1.0 * np.sin(2 * np.pi * 50 * t)
    tm = np.round(np.arange(0.0, tr["duration_s"], 5e-3), 9)
    za = ankle_height(tr, tm) + rng.normal(0, 1e-3, tm.size)
    t_act = tr["takeoff_time_s"] - activation_before_takeoff_s
    emg = emg_record(t, t_act, tr["takeoff_time_s"], emg_rise_s, rng)
    K = mtc_stiffness_N_per_m * achilles_moment_arm_m**2
    B = mtc_damping_N_s_per_m * achilles_moment_arm_m**2
    tv = np.round(np.arange(0.0, 3.0, 2e-3), 9)
    ang = free_vibration_record(tv, K, B, vibration_inertia_kg_m2)
    ang += rng.normal(0, 5e-4, tv.size)
    out = write_session_files(out_dir, (t, F), (tm, za), (t, emg), (tv, ang))
    J = vibration_inertia_kg_m2
    truth = {
        "kind_of_truth": "analytic (independent of the project's model)",
        "jump": asdict(jump),
        **{k: v for k, v in tr.items() if not callable(v)},
        "activation_time_s": t_act,
        "emg_rise_s": emg_rise_s,
        "mtc_stiffness_N_per_m": mtc_stiffness_N_per_m,
        "mtc_damping_N_s_per_m": mtc_damping_N_s_per_m,
        "achilles_moment_arm_m": achilles_moment_arm_m,
        "vibration_inertia_kg_m2": J,
        "natural_frequency_Hz": math.sqrt(K / J) / (2 * math.pi),
        "damping_ratio": B / (2 * math.sqrt(K * J)),
        "plate_offset_N": plate_offset_N,
        "plate_drift_N_per_s": plate_drift_N_per_s,
        "plate_zeroed": zeroed,
        "seed": seed,
    }
    atomic_write_text(out / "truth.json", json.dumps(to_jsonable(truth), indent=2) + "\n")
    return truth
