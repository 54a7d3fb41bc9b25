"""Recordings of a virtual subject rendered from the project's own model (``--kind model``).

:func:`render_session` simulates a virtual subject (the project's own human model and
controller) and renders what a lab would record: force plate, ankle marker, EMG and a
free-vibration test, with realistic noise, plus ``truth.json`` with the values used. As a check
of the pipeline this is circular (the model that analyses generated the data);
:mod:`jumpctl.study.synthetic` is the independent generator.

EMG rendering. Surface EMG is band-limited noise (20–450 Hz) modulated by an excitation
envelope that rises in 20 ms from 5 % to its peak (the burst), decays (15 ms) towards 25 %
until take-off and falls to rest after it. The envelope's timing is placed so that the
chapter's own processing (band-pass, rectification, low-pass, normalisation, 95 % crossing),
applied to its noise-free expectation, gives the virtual subject's activation instant; the
stochastic carrier then decides how well the pipeline recovers it (over 30 noise seeds: bias
0.4 ms, standard deviation 2.6 ms, 90 % within 5 ms, for the literal 95 %-of-maximum rule).
A slow rise or a long plateau makes that rule ill-posed under the ripple (tens of ms); see
:mod:`jumpctl.study.emg`.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy import signal

from jumpctl.io.atomic import atomic_write_text
from jumpctl.io.results import to_jsonable
from jumpctl.model.human import HumanDescription, HumanLink, HumanSubject
from jumpctl.model.leg import Contact
from jumpctl.model.link import Activation
from jumpctl.sim.human import (
    HumanJumpConfig,
    human_leg,
    simulate_human,
)
from jumpctl.study.synthetic import free_vibration_record, write_session_files

__all__ = ["render_session", "VIBRATION_INERTIA_KG_M2"]

#: Moment of inertia of the free-vibration rig's load about the ankle [kg·m²] (synthetic).
VIBRATION_INERTIA_KG_M2 = 0.6
_PRE_S = 0.5  # quiet standing before the movement in a rendered record [s]


def _ankle_heights(leg, q6: np.ndarray) -> np.ndarray:
    air, d = leg.models[Contact.FLIGHT], leg.models[Contact.FLIGHT].createData()
    fid = leg.frames[Contact.FLIGHT].ankle
    out = np.empty(len(q6))
    for i, q in enumerate(q6):
        pin.framesForwardKinematics(air, d, q)
        out[i] = d.oMf[fid].translation[2]
    return out


def _emg_envelope(t: np.ndarray, t_on: float, t_off: float) -> np.ndarray:
    """Excitation: 5 % rest, 20 ms rise to the burst peak, 15 ms decay to 25 %, rest after."""
    u = np.full_like(t, 0.05)
    rise = 0.02
    r = (t >= t_on) & (t < t_on + rise)
    u[r] = 0.05 + 0.95 * (t[r] - t_on) / rise
    p = (t >= t_on + rise) & (t < t_off)
    u[p] = 0.25 + 0.75 * np.exp(-(t[p] - t_on - rise) / 0.015)
    return u


def _processed_expectation(t, u, lowpass_Hz: float = 15.0, until: float | None = None) -> float:
    """95 % crossing of the noise-free processed envelope (rectified mean ∝ u)."""
    fs = 1.0 / (t[1] - t[0])
    b, a = signal.butter(2, lowpass_Hz / (fs / 2))
    e = signal.filtfilt(b, a, u)
    win = t <= until if until is not None else np.ones_like(t, bool)
    k = int(np.argmax(np.where(win, e, -np.inf)))
    e = e / e[k]
    i = int(np.flatnonzero(e[:k] < 0.95)[-1])
    return float(t[i] + (0.95 - e[i]) / (e[i + 1] - e[i]) * (t[i + 1] - t[i]))


def render_session(
    out_dir: str | Path,
    subject: HumanSubject | None = None,
    link: HumanLink | None = None,
    activation_time_s: float = 0.675,
    seed: int = 0,
) -> dict:
    """Simulate a virtual subject and write plate, ankle, EMG and free-vibration CSV files.

    Args:
        out_dir: Directory for ``plate.csv``, ``ankle.csv``, ``emg.csv``, ``vibration.csv``,
            ``truth.json``.
        subject: The virtual subject (default: the chapter's mean subject).
        link: Its muscle–tendon properties, both legs.
        activation_time_s: Its activation instant from the start of the movement [s].
        seed: Noise seed.

    Returns:
        The truth record (also in ``truth.json``).
    """
    subject = subject or HumanSubject()
    link = link or HumanLink(k_at_N_per_m=8.0e5)
    rng = np.random.default_rng(seed)
    cfg = HumanJumpConfig(
        subject=subject,
        link=link,
        activation=Activation(time_s=activation_time_s, knee_angle_rad=None),
    )
    leg = human_leg(subject)
    res = simulate_human(cfg, leg)
    a, s = res.arrays, res.summary
    g, m = leg.gravity_mps2, leg.mass_kg
    t_sim = a["t"]
    to = s["takeoff_time_s"]
    vz = s["takeoff_com_velocity_mps"][1]
    t_flight = 2 * vz / g
    t_land = to + t_flight
    T = _PRE_S + t_land + 1.5
    t = np.arange(0.0, T, 1e-3)
    ts = t - _PRE_S
    F = np.zeros_like(t)
    stance = (ts >= 0) & (ts < to)
    F[stance] = np.interp(ts[stance], t_sim, a["grf"][:, 1]) - m * g
    fl = (ts >= to) & (ts < t_land)
    F[fl] = -m * g
    land = ts >= t_land
    w = 15.0  # critically damped landing, 15 rad/s
    tl = ts[land] - t_land
    F[land] = m * vz * w * (2 - w * tl) * np.exp(-w * tl)
    F += rng.normal(0, 2.0, t.size) + 1.0 * np.sin(2 * np.pi * 50 * t)
    # ankle marker at 200 Hz: simulated to the apex, then the posture rides the COG
    tm = np.arange(0.0, T, 5e-3)
    tms = tm - _PRE_S
    za_sim = _ankle_heights(leg, a["q"])
    za0 = za_sim[0]
    apex_t = t_sim[-1]
    com_apex = a["com_position"][-1, 1]
    za = np.full_like(tm, za0)
    on = (tms >= 0) & (tms <= apex_t)
    za[on] = np.interp(tms[on], t_sim, za_sim)
    fall = (tms > apex_t) & (tms < t_land)
    com_ball = com_apex - 0.5 * g * (tms[fall] - apex_t) ** 2
    za[fall] = za_sim[-1] + com_ball - com_apex
    after = tms >= t_land
    za_land = za_sim[-1] + (com_apex - 0.5 * g * (t_land - apex_t) ** 2) - com_apex
    za[after] = za0 + (za_land - za0) * np.exp(-(tms[after] - t_land) / 0.05)
    za += rng.normal(0, 1e-3, tm.size)
    # EMG at 1 kHz
    t_act_rec = _PRE_S + s["activation_time_s"]
    t_off = _PRE_S + to
    t_on = t_act_rec - 0.03
    for _ in range(5):
        u = _emg_envelope(t, t_on, t_off)
        t_on += t_act_rec - _processed_expectation(t, u, until=t_off)
    u = _emg_envelope(t, t_on, t_off)
    b, aa = signal.butter(4, [20 / 500, 450 / 500], btype="band")
    carrier = signal.filtfilt(b, aa, rng.normal(size=t.size))
    carrier /= np.std(carrier)
    emg = 1e-3 * u * carrier + rng.normal(0, 2e-5, t.size)
    # free vibration of one leg: the complex k_GA, k_AT in series; half the joined leg
    r = HumanDescription.from_subject(subject).achilles_moment_arm_m
    k_leg = link.series_stiffness_N_per_m / 2
    b_leg = link.damping_N_s_per_m / 2
    K, B, J = k_leg * r**2, b_leg * r**2, VIBRATION_INERTIA_KG_M2
    wn = math.sqrt(K / J)
    zeta = B / (2 * math.sqrt(K * J))
    tv = np.arange(0.0, 3.0, 2e-3)
    ang = free_vibration_record(tv, K, B, J) + rng.normal(0, 5e-4, tv.size)
    out = write_session_files(out_dir, (t, F), (tm, za), (t, emg), (tv, ang))
    truth = {
        "subject": asdict(subject),
        "body_mass_kg": m,
        "jump_height_m": s["jump_height_m"],
        "activation_time_s": t_act_rec,
        "activation_knee_angle_deg": s["activation_knee_angle_deg"],
        "takeoff_time_s": _PRE_S + to,
        "k_ga_N_per_m": link.k_ga_N_per_m,
        "k_at_N_per_m": link.k_at_N_per_m,
        "damping_N_s_per_m": link.damping_N_s_per_m,
        "vibration_inertia_kg_m2": J,
        "natural_frequency_Hz": wn / (2 * math.pi),
        "damping_ratio": zeta,
        "seed": seed,
    }
    atomic_write_text(out / "truth.json", json.dumps(to_jsonable(truth), indent=2) + "\n")
    return truth
