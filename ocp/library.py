"""The SX pieces of every phase: dynamics residuals, node quantities, link, impacts.

:class:`PhaseLibrary` builds, from one :class:`~jumpctl.model.leg.LegModel`, the symbolic
functions both programmes (jump and landing) call, each once per (contact, link engaged) and
cached with named inputs and outputs. It needs only the leg, the actuators and the link's
damping, never a problem's settings; the transcription objects of
:mod:`jumpctl.ocp.transcription` turn its dynamics into interval functions.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np
from jumpctl.ocp.symbolic import SymbolicModel

from jumpctl.model.actuators import ActuatorSet
from jumpctl.model.dynamics import joint_stop_deceleration
from jumpctl.model.leg import Contact, LegModel

__all__ = ["PhaseLibrary", "shared_library", "impact_functions", "heel_z_of_state"]


class PhaseLibrary:
    """The SX functions of the phases, built once per (contact, link engaged) and cached.

    Args:
        leg: Leg model carrying the actuators' armature.
        actuators: Motors and gears (which joints are actuated, stall torques).
        damping_N_s_per_m: Link damping [N·s/m].
        flight_stop_fraction: Fraction of the ideal deceleration available to stop each joint
            in flight (see :attr:`jumpctl.ocp.jump.JumpOcpSettings.flight_stop_fraction`).
    """

    def __init__(
        self,
        leg: LegModel,
        actuators: ActuatorSet | None = None,
        damping_N_s_per_m: float = 20.0,
        flight_stop_fraction: float = 0.5,
    ) -> None:
        self.leg = leg
        self.actuators = actuators if actuators is not None else ActuatorSet()
        self.damping_N_s_per_m = damping_N_s_per_m
        self.sym = {
            c: SymbolicModel(leg.models[c])
            for c in (Contact.FLAT_FOOT, Contact.TOE_PIVOT, Contact.FLIGHT)
        }
        stall = np.array(
            [a.stall_torque_Nm if a is not None else 0.0 for a in self.actuators.joints.values()]
        )
        self._stop_accel = joint_stop_deceleration(leg, stall, flight_stop_fraction)
        # the equations of motion in units of body weight × standing COM height, so that those
        # of a 4 kg robot and of a 77 kg human are equally well scaled for IPOPT's linear
        # solver (unscaled, MUMPS needed 20× longer on the human landing)
        self.torque_scale_Nm = leg.mass_kg * leg.gravity_mps2 * leg.standing_com_height_m
        self._cache: dict = {}

    def cached(self, key, build: Callable[[], Any]) -> Any:
        """The function(s) stored under ``key``, built by ``build()`` on first use."""
        if key not in self._cache:
            self._cache[key] = build()
        return self._cache[key]

    # ------------------------------------------------------------ link
    def link(self, c: Contact) -> ca.Function:
        """The link function ``(q, v, k, L0) -> (L, T, Q)``: length, tension, generalised force."""

        def build():
            n = self.leg.models[c].nv
            q, v = ca.SX.sym("q", n), ca.SX.sym("v", n)
            k, L0 = ca.SX.sym("k"), ca.SX.sym("L0")
            sm = self.sym[c]
            d = sm.frame_position("insertion_C")(q) - sm.frame_position("insertion_B")(q)
            L = ca.norm_2(d)
            dL = ca.jacobian(L, q)
            T = k * (L - L0) + self.damping_N_s_per_m * (dL @ v)
            return ca.Function(
                f"link_{c.name}", [q, v, k, L0], [L, T, -T * dL.T], ["q", "v", "k", "L0"],
                ["L", "T", "Q"],
            )  # fmt: skip

        return self.cached(("link", c), build)

    def link_terms(self, c: Contact, q, v, k, L0):
        """(L, T, Q) of the link at (q, v) in contact ``c`` (symbolic)."""
        return self.link(c)(q, v, k, L0)

    # ------------------------------------------------------------ dynamics
    def residual(self, c: Contact, link_on: bool, u, k, L0) -> Callable:
        """``(q, v, a) -> (rnea(q, v, a) − S u − Q_link) / torque_scale`` (zero on the motion)."""
        nb = self.leg.n_base(c)
        rnea = self.sym[c].rnea

        def residual(q, v, a):
            r = rnea(q, v, a) - ca.vertcat(ca.SX.zeros(nb), u)
            if link_on:
                r = r - self.link_terms(c, q, v, k, L0)[2]
            return r / self.torque_scale_Nm

        return residual

    def forward(self, c: Contact, link_on: bool, u, k, L0) -> Callable:
        """``x -> ẋ`` by the SX forward dynamics under the torques ``u`` (and the link)."""
        n = self.leg.models[c].nv
        nb = self.leg.n_base(c)

        def f(xx):
            qq, vv = xx[:n], xx[n:]
            gen = ca.vertcat(ca.SX.zeros(nb), u)
            if link_on:
                gen = gen + self.link_terms(c, qq, vv, k, L0)[2]
            return ca.vertcat(vv, self.sym[c].forward_dynamics(qq, vv, gen))

        return f

    # ------------------------------------------------------------ node quantities
    def _air_terms(self, c: Contact, x):
        n = self.leg.models[c].nv
        nb = self.leg.n_base(c)
        q, v = x[:n], x[n:]
        q6 = ca.vertcat(ca.SX.zeros(3 - nb), q)
        v6 = ca.vertcat(ca.SX.zeros(3 - nb), v)
        air = self.sym[Contact.FLIGHT]
        com = air.com(q6)
        vcom = ca.jacobian(com, q) @ v
        return q, v, q6, v6, com, vcom

    def node_outputs(self, c: Contact, link_on: bool, x, acc, k, L0) -> list:
        """[wrench (Fx, Fz, My), L, T, com, vcom] at a node with accelerations ``acc``.

        The ground wrench is read from the air model's root rows of RNEA; L and T are zero
        without the link.
        """
        nb = self.leg.n_base(c)
        q, v, q6, v6, com, vcom = self._air_terms(c, x)
        a6 = ca.vertcat(ca.SX.zeros(3 - nb), acc)
        lam = self.sym[Contact.FLIGHT].rnea(q6, v6, a6)[:3]
        if link_on:
            L, T, _ = self.link_terms(c, q, v, k, L0)
        else:
            L, T = ca.SX(0), ca.SX(0)
        return [lam, L, T, com, vcom]

    def _x(self, c: Contact):
        return ca.SX.sym("x", 2 * self.leg.models[c].nv)

    def momentum(self, c: Contact) -> ca.Function:
        """``L_com(x)``: angular momentum about the COM [kg·m²/s] (H v = rnea(q, 0, v) − g)."""

        def build():
            x = self._x(c)
            _, _, q6, v6, com, vcom = self._air_terms(c, x)
            air = self.sym[Contact.FLIGHT]
            zero6 = ca.SX.zeros(6)
            L_toe = (air.rnea(q6, zero6, v6) - air.rnea(q6, zero6, zero6))[2]
            m = self.leg.mass_kg
            L_com = L_toe - (com[2] * m * vcom[0] - com[0] * m * vcom[2])
            return ca.Function(f"momentum_{c.name}", [x], [L_com], ["x"], ["L_com"])

        return self.cached(("momentum", c), build)

    def apex(self, c: Contact) -> ca.Function:
        """``apex(x)``: ballistic apex of the COM, z + v_z²/(2 g) [m]."""

        def build():
            x = self._x(c)
            _, _, _, _, com, vcom = self._air_terms(c, x)
            g_acc = self.leg.gravity_mps2
            return ca.Function(
                f"apex_{c.name}", [x], [com[2] + vcom[2] ** 2 / (2 * g_acc)], ["x"], ["apex"]
            )

        return self.cached(("apex", c), build)

    def stop_margin(self, c: Contact) -> ca.Function:
        """``margin(x)``: q − q_lo − v²/(2 a_max) per actuated joint (≥ 0: it stops in time)."""

        def build():
            x = self._x(c)
            n = self.leg.models[c].nv
            nb = self.leg.n_base(c)
            q, v = x[:n], x[n:]
            lo_q = self.leg.lower_limits_rad
            stop = [
                q[nb + j] - lo_q[j] - v[nb + j] ** 2 / (2 * self._stop_accel[j])
                for j in np.flatnonzero(self.actuators.actuated_mask)
            ]
            return ca.Function(f"stop_{c.name}", [x], [ca.vertcat(*stop)], ["x"], ["margin"])

        return self.cached(("stop", c), build)

    def length(self, c: Contact) -> ca.Function:
        """``L(x)``: the link's length |BC| [m]."""

        def build():
            x = self._x(c)
            n = self.leg.models[c].nv
            L = self.link_terms(c, x[:n], x[n:], 0, 0)[0]
            return ca.Function(f"len_{c.name}", [x], [L], ["x"], ["L"])

        return self.cached(("length", c), build)


def impact_functions(lib: PhaseLibrary):
    """SX functions of the impacts, the heel height and the effort.

    Args:
        lib: The phase library (symbolic models).

    Returns:
        (touchdown, heel_strike, heel_height, effort): ``touchdown(q6, v⁻, v⁺₄)`` →
        (momentum gap [4], toe impulse [2]); ``heel_strike(q4, v⁻, v⁺₃)`` → (momentum gap [3],
        pitch impulse [1]); ``heel_height(q6)``; ``effort(u, dt)`` = ∫ |u(t)|² dt over an
        interval of length dt whose torque goes linearly from ``u[:3]`` to ``u[3:]``:
        dt (|u₀|² + u₀·u₁ + |u₁|²) / 3 (exact).
    """

    def build():
        air = lib.sym[Contact.FLIGHT]
        toe = lib.sym[Contact.TOE_PIVOT]
        q6, v6, v4 = ca.SX.sym("q6", 6), ca.SX.sym("v6", 6), ca.SX.sym("v4", 4)
        z6 = ca.SX.zeros(6)
        # H v = rnea(q, 0, v) - rnea(q, 0, 0): generalised momentum without a mass matrix
        g6 = air.rnea(q6, z6, z6)
        dh = (air.rnea(q6, z6, ca.vertcat(0, 0, v4)) - g6) - (air.rnea(q6, z6, v6) - g6)
        touchdown = ca.Function(
            "touchdown", [q6, v6, v4], [dh[2:], dh[:2]], ["q6", "v_minus", "v_plus"],
            ["momentum_gap", "impulse"],
        )  # fmt: skip
        q4, w4, v3 = ca.SX.sym("q4", 4), ca.SX.sym("w4", 4), ca.SX.sym("v3", 3)
        z4 = ca.SX.zeros(4)
        g4 = toe.rnea(q4, z4, z4)
        dh4 = (toe.rnea(q4, z4, ca.vertcat(0, v3)) - g4) - (toe.rnea(q4, z4, w4) - g4)
        heel = ca.Function(
            "heel_strike", [q4, w4, v3], [dh4[1:], dh4[:1]], ["q4", "v_minus", "v_plus"],
            ["momentum_gap", "impulse"],
        )  # fmt: skip
        heel_z = ca.Function(
            "heel_height", [q6], [air.frame_position("heel")(q6)[2]], ["q6"], ["z"]
        )
        u, dt = ca.SX.sym("u", 6), ca.SX.sym("dt")
        u0, u1 = u[:3], u[3:]
        e = dt * (ca.sumsqr(u0) + ca.dot(u0, u1) + ca.sumsqr(u1)) / 3.0
        effort = ca.Function("effort_lin", [u, dt], [e], ["u", "dt"], ["e"])
        return touchdown, heel, heel_z, effort

    return lib.cached("impacts", build)


def heel_z_of_state(lib: PhaseLibrary) -> ca.Function:
    """``heel_z(x)``: the heel's height [m] of a flight state x = (q6, v6)."""

    def build():
        x = ca.SX.sym("x", 12)
        z = lib.sym[Contact.FLIGHT].frame_position("heel")(x[:6])[2]
        return ca.Function("heel_z_x", [x], [z], ["x"], ["z"])

    return lib.cached("heel_z_x", build)


#: This process's phase libraries by (leg, actuators, damping, stop fraction), with the leg
#: they were built from (kept alive, so its ``id`` is not reused).
_SHARED: dict[tuple, tuple[LegModel, PhaseLibrary]] = {}


def shared_library(
    leg: LegModel,
    actuators: ActuatorSet | None = None,
    damping_N_s_per_m: float = 20.0,
    flight_stop_fraction: float = 0.5,
) -> PhaseLibrary:
    """This process's :class:`PhaseLibrary` of these arguments, built on first use.

    Every NLP of one leg (the multistart's layouts, every mesh round, a design study's points)
    then calls the same CasADi functions, so their derivatives are built and their compiled
    twins loaded once per process (:class:`~jumpctl.ocp.structured.StructuredNlp`): a refined
    mesh's build went from about 0.8 s to 0.3 s. The functions depend only on these
    arguments, never on a mesh or a problem's bounds.
    """
    key = (id(leg), repr(actuators), float(damping_N_s_per_m), float(flight_stop_fraction))
    if key not in _SHARED:
        if len(_SHARED) >= 8:
            _SHARED.pop(next(iter(_SHARED)))
        lib = PhaseLibrary(leg, actuators, damping_N_s_per_m, flight_stop_fraction)
        _SHARED[key] = (leg, lib)
    return _SHARED[key][1]
