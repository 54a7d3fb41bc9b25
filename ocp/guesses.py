"""The first guesses of the optimal jump's starts: simulated jumps, time-scaled.

Every start of :func:`jumpctl.ocp.multistart.multistart` is interpolated from a simulated jump
of the same robot (:class:`GuessSource`, simulated once in the parent process):

* ``controller``: the chapter's controller (:func:`jumpctl.sim.robot.simulate`) without the
  link, its phase durations time-scaled per start; the squat at rest where the controller
  cannot jump the model (a human, a 3 N·m ankle);
* ``chapter_link``: the chapter's controller jump **with** its link, in the layout where its
  activation falls, at its own stiffness and activation instant: a jump the robot really does
  with the link, so that the link problem's optimum is never below it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin
from jumpctl.ocp.jump import JumpOcpSettings

from jumpctl.exceptions import ParameterError
from jumpctl.model.leg import Contact, LegModel
from jumpctl.model.posture import squat_posture
from jumpctl.sim.robot import SimulationConfig, simulate

__all__ = [
    "GUESSES",
    "GuessSource",
    "guess_sources",
    "chapter_layout",
    "initial_guess_times",
    "start_times",
]

#: The guesses of the starts, by name (see the module docstring).
GUESSES = ("controller", "chapter_link")


@dataclass(frozen=True)
class GuessSource:
    """A simulated jump the starts are interpolated from (computed once, in the parent).

    Attributes:
        arrays: ``t``, ``q``, ``v``, ``tau`` of the simulation (air coordinates).
        heel_off_s: Heel-off time [s].
        takeoff_s: Take-off time [s].
        activation_s: The link's activation instant [s] (None without the link).
        stiffness_N_per_m: The link's stiffness [N/m] (None without the link).
        static: The squat at rest (the controller could not jump the model).
    """

    arrays: dict
    heel_off_s: float
    takeoff_s: float
    activation_s: float | None = None
    stiffness_N_per_m: float | None = None
    static: bool = False


def initial_guess_times(
    layout: str, heel_off_s: float, takeoff_s: float, scale: float
) -> list[float]:
    """Phase durations of a guess from a simulated jump's heel-off and take-off times."""
    th = max(heel_off_s, 0.02)
    tt = max(takeoff_s, th + 0.02)
    base = {
        "no_link": [th, 0.5 * (tt - th), 0.5 * (tt - th)],
        "flat": [0.5 * th, 0.5 * th, tt - th],
        "toe": [th, 0.5 * (tt - th), 0.5 * (tt - th)],
    }[layout]
    return [scale * x for x in base]


def _guess_source(
    settings: JumpOcpSettings, leg: LegModel, link: bool = False
) -> GuessSource | None:
    """A simulated jump of the same robot (controller of jumpctl.simulate), or None.

    Without ``link`` the conventional robot's jump; with it the chapter's jump with the link
    (its default activation, the problem's damping, the stiffness clipped into the problem's
    bounds), None if the link does not engage before take-off.
    """
    from jumpctl.model.link import LinkParams

    params = None
    if link:
        lo, hi = settings.stiffness_bounds_N_per_m
        k = settings.stiffness_N_per_m or float(np.clip(LinkParams().stiffness_N_per_m, lo, hi))
        params = LinkParams(k, settings.damping_N_s_per_m)
    cfg = SimulationConfig(
        link=params,
        actuators=settings.actuators,
        squat=settings.squat,
        friction_coefficient=settings.friction_coefficient,
        urdf_path=settings.urdf_path,
    )
    try:
        r = simulate(cfg, leg)
    except ParameterError:
        return None
    s = r.summary
    if not s["took_off"]:
        return None
    arrays = {key: r.arrays[key] for key in ("t", "q", "v", "tau")}
    heel_off = s["heel_off_time_s"] or 0.4 * s["takeoff_time_s"]
    if not link:
        return GuessSource(arrays, heel_off, s["takeoff_time_s"])
    t_act = s["activation_time_s"]
    if t_act is None or not s["link_engaged_before_takeoff"]:
        return None
    return GuessSource(arrays, heel_off, s["takeoff_time_s"], t_act, params.stiffness_N_per_m)


def _static_guess(leg: LegModel, settings: JumpOcpSettings) -> GuessSource:
    q = squat_posture(leg, settings.squat)
    tau = pin.computeGeneralizedGravity(
        leg.models[Contact.FLAT_FOOT], leg.datas[Contact.FLAT_FOOT], q
    )
    t = np.linspace(0.0, 0.3, 31)
    q6 = np.tile(np.concatenate([np.zeros(3), q]), (t.size, 1))
    arrays = {"t": t, "q": q6, "v": np.zeros_like(q6), "tau": np.tile(tau, (t.size, 1))}
    return GuessSource(arrays, 0.15, 0.3, static=True)


def guess_sources(base: JumpOcpSettings, leg: LegModel, layouts) -> dict[str, GuessSource]:
    """The starts' first guesses by name (:data:`GUESSES`), simulated once for all starts.

    ``controller`` is always there (the squat at rest where the controller cannot jump the
    model); ``chapter_link`` where a link layout is tried, the stiffness is free or fixed, no
    activation instant is imposed and the chapter's controller jumps with its link.
    """
    plain = replace(base, layout="no_link", stiffness_N_per_m=None, activation_time_s=None)
    out = {"controller": _guess_source(plain, leg) or _static_guess(leg, plain)}
    if any(lay != "no_link" for lay in layouts) and base.activation_time_s is None:
        linked = _guess_source(replace(base, layout="toe"), leg, link=True)
        if linked is not None:
            out["chapter_link"] = linked
    return out


def chapter_layout(source: GuessSource) -> str:
    """The layout where a link jump's activation falls: ``flat`` before heel-off, else ``toe``."""
    return "flat" if source.activation_s < source.heel_off_s else "toe"


def start_times(settings: JumpOcpSettings, src: GuessSource, guess: str, scale: float):
    """The push-off phases' durations of a start [s], within the phase bounds."""
    layout = settings.layout
    if guess == "chapter_link":
        th, ta, tt = src.heel_off_s, src.activation_s, src.takeoff_s
        base = [th, ta - th, tt - ta] if layout == "toe" else [ta, th - ta, tt - th]
    else:
        base = initial_guess_times(layout, src.heel_off_s, src.takeoff_s, scale)
    lo, hi = settings.phase_duration_bounds_s
    times = [float(np.clip(x, lo, hi)) for x in base]
    if settings.activation_time_s is not None:  # put the boundary where it must be
        n_before = 1 if layout == "flat" else 2
        total = sum(times)
        times[n_before - 1] = max(settings.activation_time_s - sum(times[: n_before - 1]), lo)
        times[-1] = max(total - sum(times[:-1]), lo)
    return times
