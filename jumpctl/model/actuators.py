"""DC motor + gear actuator model: torque–speed line, current limit, reflected rotor inertia.

A brushed DC motor supplied at a voltage |V| ≤ V_s through an amplifier that limits the current
to i_max delivers a motor torque (steady state, inductance neglected)

    τ_m ∈ [ k_t (−V_s − k_e ω_m) / R ,  k_t (V_s − k_e ω_m) / R ],   |τ_m| ≤ k_t i_max,

with ω_m = N q̇ the motor speed. The ideal-motor identity k_t = k_e (SI) lets everything follow
from the datasheet's nominal voltage V_n, stall torque τ_s and no-load speed ω_0:
k_e = V_n / ω_0 and R = k_t V_n / τ_s. The joint torque is η N τ_m (gear ratio N, efficiency η,
applied in both directions for simplicity), and the rotor's inertia appears at the joint as
N² J_rotor (Pinocchio's ``armature``). This neglects the rotor's gyroscopic coupling with the
segment it is mounted on (relative size ~1/N).

Default: the chapter's Maxon RE 40 with a 1:8 gear. maxon catalogue, "RE 40 Ø40 mm, Graphite
Brushes, 150 Watt", order number 148867 (48 V winding): nominal voltage 48 V, no-load speed
7580 rpm, stall torque 2500 mN·m, torque constant 60.3 mN·m/A, terminal resistance 1.16 Ω,
rotor inertia 138 g·cm². (Internal consistency, tested: k_t V/R = 2.50 N·m; speed constant
158 rpm/V × 48 V = 7584 rpm.) With η = 1 and no extra current limit the joint stall torque is
8 × 2.5 = 20 N·m, the chapter's ±20 N·m.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Protocol, runtime_checkable

import numpy as np

from jumpctl.exceptions import ParameterError

__all__ = [
    "TorqueSpeedEnvelope",
    "DCMotor",
    "Actuator",
    "MuscleTorqueGenerator",
    "HillTorqueGenerator",
    "hill_force_velocity",
    "ActuatorSet",
    "MAXON_RE40_48V",
    "default_actuators",
    "torque_limited",
]

RPM = 2.0 * math.pi / 60.0


def _positive(name: str, value: float, allow_zero: bool = False) -> None:
    ok = isinstance(value, (int, float)) and math.isfinite(value)
    ok = ok and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ParameterError(
            name, value, "must be a finite number " + (">= 0" if allow_zero else "> 0")
        )


@runtime_checkable
class TorqueSpeedEnvelope(Protocol):
    """A joint torque source bounded by a torque–speed envelope (a geared motor, a muscle group).

    The envelope is the line τ_max(ω) = c0 − c1 ω, τ_min(ω) = −c0 − c1 ω, capped at
    ±``stall_torque_Nm``; the simulator saturates on :meth:`torque_limits`, the optimiser uses
    :meth:`torque_speed_line`.
    """

    @property
    def stall_torque_Nm(self) -> float:
        """Joint torque available at zero speed [N·m]."""
        ...

    @property
    def no_load_speed_rad_per_s(self) -> float:
        """Joint speed at which the available torque vanishes [rad/s]."""
        ...

    @property
    def reflected_inertia_kg_m2(self) -> float:
        """Inertia the source adds at the joint [kg·m²]."""
        ...

    def torque_limits(self, joint_speed_rad_per_s: float | np.ndarray) -> tuple:
        """Lowest and highest joint torque available at a joint speed [N·m]."""
        ...

    def torque_speed_line(self) -> tuple[float, float]:
        """(c0 [N·m], c1 [N·m·s/rad]) of the envelope's line."""
        ...


@dataclass(frozen=True)
class DCMotor:
    """Datasheet values of a brushed DC motor.

    Attributes:
        name: Catalogue designation.
        nominal_voltage_V: Winding's nominal voltage V_n [V].
        stall_torque_Nm: Stall torque at V_n [N·m].
        no_load_speed_rad_per_s: No-load speed at V_n [rad/s].
        rotor_inertia_kg_m2: Rotor inertia [kg·m²].
    """

    name: str
    nominal_voltage_V: float
    stall_torque_Nm: float
    no_load_speed_rad_per_s: float
    rotor_inertia_kg_m2: float

    def __post_init__(self) -> None:
        _positive("nominal_voltage_V", self.nominal_voltage_V)
        _positive("stall_torque_Nm", self.stall_torque_Nm)
        _positive("no_load_speed_rad_per_s", self.no_load_speed_rad_per_s)
        _positive("rotor_inertia_kg_m2", self.rotor_inertia_kg_m2, allow_zero=True)

    @property
    def torque_constant_Nm_per_A(self) -> float:
        """k_t = k_e = V_n / ω_0 [N·m/A]."""
        return self.nominal_voltage_V / self.no_load_speed_rad_per_s

    @property
    def terminal_resistance_ohm(self) -> float:
        """R = k_t V_n / τ_s [Ω]."""
        return self.torque_constant_Nm_per_A * self.nominal_voltage_V / self.stall_torque_Nm


MAXON_RE40_48V = DCMotor(
    name="maxon RE 40, 150 W, 48 V (order no. 148867)",
    nominal_voltage_V=48.0,
    stall_torque_Nm=2.5,
    no_load_speed_rad_per_s=7580.0 * RPM,
    rotor_inertia_kg_m2=138e-7,  # 138 g cm^2
)


@dataclass(frozen=True)
class Actuator:
    """A motor behind a gear at one joint.

    Attributes:
        motor: The DC motor.
        gear_ratio: N (joint speed × N = motor speed) > 0.
        gear_efficiency: η in (0, 1].
        supply_voltage_V: Supply voltage V_s [V] (default: the motor's nominal voltage).
        current_limit_A: Amplifier current limit [A] (default: the motor's stall current at
            its nominal voltage, so the joint torque never exceeds the datasheet stall torque
            times η N, also when the motor is back-driven).
    """

    motor: DCMotor = MAXON_RE40_48V
    gear_ratio: float = 8.0
    gear_efficiency: float = 1.0
    supply_voltage_V: float | None = None
    current_limit_A: float | None = None

    def __post_init__(self) -> None:
        _positive("gear_ratio", self.gear_ratio)
        if not (math.isfinite(self.gear_efficiency) and 0 < self.gear_efficiency <= 1):
            raise ParameterError("gear_efficiency", self.gear_efficiency, "must be in (0, 1]")
        if self.supply_voltage_V is not None:
            _positive("supply_voltage_V", self.supply_voltage_V)
        if self.current_limit_A is not None:
            _positive("current_limit_A", self.current_limit_A)

    @property
    def voltage_V(self) -> float:
        """Supply voltage in use [V]."""
        return (
            self.supply_voltage_V
            if self.supply_voltage_V is not None
            else self.motor.nominal_voltage_V
        )

    @property
    def current_A(self) -> float:
        """Current limit in use [A]."""
        if self.current_limit_A is not None:
            return self.current_limit_A
        return self.motor.stall_torque_Nm / self.motor.torque_constant_Nm_per_A

    @property
    def reflected_inertia_kg_m2(self) -> float:
        """Rotor inertia seen at the joint, N² J_rotor [kg·m²]."""
        return self.gear_ratio**2 * self.motor.rotor_inertia_kg_m2

    @property
    def stall_torque_Nm(self) -> float:
        """Joint torque at zero speed [N·m] (voltage and current limits applied)."""
        lo, hi = self.torque_limits(0.0)
        return float(hi)

    @property
    def no_load_speed_rad_per_s(self) -> float:
        """Joint speed at which the available torque vanishes [rad/s]."""
        m = self.motor
        return m.no_load_speed_rad_per_s * self.voltage_V / m.nominal_voltage_V / self.gear_ratio

    def torque_speed_line(self) -> tuple[float, float]:
        """The voltage-limited envelope as a line: τ_max(ω) = c0 − c1 ω, τ_min(ω) = −c0 − c1 ω.

        Returns:
            (c0 [N·m], c1 [N·m·s/rad]); :meth:`torque_limits` caps both at ±``stall_torque_Nm``.
        """
        m = self.motor
        kt, r = m.torque_constant_Nm_per_A, m.terminal_resistance_ohm
        gain = self.gear_efficiency * self.gear_ratio
        return gain * kt * self.voltage_V / r, gain * kt * kt * self.gear_ratio / r

    def torque_limits(self, joint_speed_rad_per_s: float | np.ndarray) -> tuple:
        """Lowest and highest joint torque available at a joint speed [N·m]."""
        m = self.motor
        kt = m.torque_constant_Nm_per_A
        r = m.terminal_resistance_ohm
        w = self.gear_ratio * np.asarray(joint_speed_rad_per_s, dtype=float)
        v = self.voltage_V
        hi = kt * (v - kt * w) / r
        lo = kt * (-v - kt * w) / r
        cap = kt * self.current_A
        hi = np.minimum(hi, cap)
        lo = np.maximum(lo, -cap)
        k = self.gear_efficiency * self.gear_ratio
        return k * lo, k * hi


@dataclass(frozen=True)
class MuscleTorqueGenerator:
    """A muscle group's joint torque generator: a linear torque–velocity envelope.

    τ_max(ω) = τ₀ (1 − ω/ω_max), τ_min(ω) = −τ₀ (1 + ω/ω_max), capped at ±τ_cap in both
    directions (τ_cap = τ₀ unless ``torque_cap_Nm`` lowers it): the linear approximation of a
    muscle's concentric force–velocity relation, without activation dynamics or inertia.

    Attributes:
        name: What it stands for (e.g. "knee extensors (Anderson et al. 2007)").
        peak_torque_Nm: Peak isometric torque τ₀ [N·m] (> 0).
        max_speed_rad_per_s: Joint speed ω_max at which the torque vanishes [rad/s] (> 0).
        torque_cap_Nm: Lower cap on |τ| [N·m] (None: τ₀).
    """

    name: str
    peak_torque_Nm: float
    max_speed_rad_per_s: float
    torque_cap_Nm: float | None = None

    def __post_init__(self) -> None:
        _positive("peak_torque_Nm", self.peak_torque_Nm)
        _positive("max_speed_rad_per_s", self.max_speed_rad_per_s)
        if self.torque_cap_Nm is not None:
            _positive("torque_cap_Nm", self.torque_cap_Nm)

    @property
    def stall_torque_Nm(self) -> float:
        """Joint torque at zero speed [N·m] (the cap applied)."""
        return float(self.torque_limits(0.0)[1])

    @property
    def no_load_speed_rad_per_s(self) -> float:
        """ω_max [rad/s]."""
        return self.max_speed_rad_per_s

    @property
    def reflected_inertia_kg_m2(self) -> float:
        """No inertia of its own [kg·m²] (the segments carry the muscle mass)."""
        return 0.0

    # The line is evaluated as k_t (V − k_t ω) / R with V = 1, k_t = 1/ω_max, R = k_t/τ₀ — the
    # floating-point arithmetic of the 1 V direct-drive DC motor that represented a muscle before,
    # so every result is bit-identical to it; mathematically it is τ₀ (1 − ω/ω_max).
    def _kt_r(self) -> tuple[float, float]:
        kt = 1.0 / self.max_speed_rad_per_s
        return kt, kt * 1.0 / self.peak_torque_Nm

    def torque_speed_line(self) -> tuple[float, float]:
        """(c0, c1) = (τ₀ [N·m], τ₀/ω_max [N·m·s/rad])."""
        kt, r = self._kt_r()
        return kt / r, kt * kt / r

    def torque_limits(self, joint_speed_rad_per_s: float | np.ndarray) -> tuple:
        """Lowest and highest joint torque at a joint speed [N·m]."""
        kt, r = self._kt_r()
        w = np.asarray(joint_speed_rad_per_s, dtype=float)
        tau_cap = self.peak_torque_Nm if self.torque_cap_Nm is None else self.torque_cap_Nm
        cap = kt * (tau_cap / kt)
        return np.maximum(kt * (-1.0 - kt * w) / r, -cap), np.minimum(kt * (1.0 - kt * w) / r, cap)

    # The envelope as the equivalent 1 V direct-drive DC motor, for readers of the motor model
    # (``jumpctl.ocp.problem.actuator_lines`` and the ``actuators`` record of ``summary.json``);
    # new code reads :meth:`torque_speed_line`.
    @property
    def motor(self) -> DCMotor:
        """The equivalent 1 V DC motor (stall τ₀, no-load speed ω_max, no rotor)."""
        return DCMotor(self.name, 1.0, self.peak_torque_Nm, self.max_speed_rad_per_s, 0.0)

    @property
    def gear_ratio(self) -> float:
        """1 (direct drive) for the motor model's readers."""
        return 1.0

    @property
    def gear_efficiency(self) -> float:
        """1 for the motor model's readers."""
        return 1.0

    @property
    def voltage_V(self) -> float:
        """1 V, the equivalent motor's supply, for the motor model's readers."""
        return 1.0

    @property
    def current_limit_A(self) -> float | None:
        """The cap as the equivalent motor's current limit τ_cap/k_t [A] (None: no cap)."""
        if self.torque_cap_Nm is None:
            return None
        return self.torque_cap_Nm / self.motor.torque_constant_Nm_per_A


def hill_force_velocity(
    w: float | np.ndarray, curvature: float, eccentric_plateau: float
) -> float | np.ndarray:
    """Normalised Hill force–velocity relation f(w) of Geyer & Herr (2010), eq. of their CE.

    ``w`` is the fibre shortening speed over the maximal one (w > 0 shortening, w < 0
    lengthening). Concentric (w ≥ 0): f = (1 − w)/(1 + K w), 0 at and beyond w = 1 (Hill 1938's
    hyperbola). Eccentric (w < 0): f = N − (N − 1)(1 + w)/(1 − 7.56 K w), rising from 1 at
    w = 0 towards N + (N − 1)/(7.56 K) (Geyer & Herr 2010, IEEE Trans. Neural Syst. Rehabil.
    Eng. 18:263, after Aubert 1956). Continuous at w = 0.

    Args:
        w: Normalised shortening speed (scalar or array).
        curvature: K (> 0; Geyer & Herr: 5).
        eccentric_plateau: N (≥ 1; Geyer & Herr: 1.5).
    """
    w_arr = np.asarray(w, dtype=float)
    conc = np.clip((1.0 - w_arr) / (1.0 + curvature * np.maximum(w_arr, 0.0)), 0.0, None)
    ecc = eccentric_plateau - (eccentric_plateau - 1.0) * (1.0 + w_arr) / (
        1.0 - 7.56 * curvature * np.minimum(w_arr, 0.0)
    )
    f = np.where(w_arr >= 0.0, conc, ecc)
    return float(f) if f.ndim == 0 else f


@dataclass(frozen=True)
class HillTorqueGenerator:
    """A mono-articular muscle as a joint torque generator with Hill dynamics and activation.

    The muscle acts through a constant moment arm r on a rigid tendon, without pennation and
    without a force–length relation: the fibre shortens at r ω, so its torque limit is

        τ_max(ω, t) = a(t) · F_max r · f(r ω / v_max)

    with f of :func:`hill_force_velocity` (ω > 0 in the muscle's shortening direction) and
    a(t) = 1 − exp(−t/τ_a) the first-order activation for a maximal excitation stepped on at
    t = 0 (da/dt = (u − a)/τ_a, u = 1, a(0) = 0). It can only pull (τ ≥ 0 in its direction).

    Attributes:
        name: What it stands for.
        max_force_N: Maximal isometric force F_max [N] (both legs if the model joins them).
        moment_arm_m: r [m] (> 0).
        optimal_fibre_length_m: l_opt [m] (> 0).
        max_shortening_speed_lopt_per_s: v_max in optimal fibre lengths per second (> 0).
        curvature: K of the concentric hyperbola (> 0).
        eccentric_plateau: N of the eccentric side (≥ 1).
        activation_time_constant_s: τ_a [s] (> 0).
    """

    name: str
    max_force_N: float
    moment_arm_m: float
    optimal_fibre_length_m: float
    max_shortening_speed_lopt_per_s: float
    curvature: float
    eccentric_plateau: float
    activation_time_constant_s: float

    def __post_init__(self) -> None:
        for f in (
            "max_force_N",
            "moment_arm_m",
            "optimal_fibre_length_m",
            "max_shortening_speed_lopt_per_s",
            "curvature",
            "activation_time_constant_s",
        ):
            _positive(f, getattr(self, f))
        ok = isinstance(self.eccentric_plateau, (int, float)) and math.isfinite(
            self.eccentric_plateau
        )
        if not (ok and self.eccentric_plateau >= 1.0):
            raise ParameterError(
                "eccentric_plateau", self.eccentric_plateau, "must be a finite number >= 1"
            )

    @property
    def isometric_torque_Nm(self) -> float:
        """F_max r [N·m]."""
        return self.max_force_N * self.moment_arm_m

    @property
    def max_speed_rad_per_s(self) -> float:
        """Joint speed at which the concentric torque vanishes, v_max l_opt / r [rad/s]."""
        return (
            self.max_shortening_speed_lopt_per_s * self.optimal_fibre_length_m / self.moment_arm_m
        )

    def activation(self, time_since_onset_s: float | np.ndarray) -> float | np.ndarray:
        """a(t) = 1 − exp(−t/τ_a) for t ≥ 0, 0 before the onset."""
        t = np.asarray(time_since_onset_s, dtype=float)
        a = np.where(t > 0.0, -np.expm1(-np.maximum(t, 0.0) / self.activation_time_constant_s), 0.0)
        return float(a) if a.ndim == 0 else a

    def max_torque_Nm(
        self, shortening_speed_rad_per_s: float | np.ndarray, time_since_onset_s: float | np.ndarray
    ) -> float | np.ndarray:
        """τ_max(ω, t) ≥ 0 [N·m] at the joint speed ω in the muscle's shortening direction."""
        w = np.asarray(shortening_speed_rad_per_s, dtype=float) / self.max_speed_rad_per_s
        f = hill_force_velocity(w, self.curvature, self.eccentric_plateau)
        return self.activation(time_since_onset_s) * self.isometric_torque_Nm * f


@dataclass(frozen=True)
class ActuatorSet:
    """Actuators of the leg's joints; a joint mapped to ``None`` has no motor (passive).

    Attributes:
        joints: Joint name → a torque source (:class:`Actuator`, :class:`MuscleTorqueGenerator`)
            or ``None``, for ankle, knee and hip.
    """

    joints: Mapping[str, TorqueSpeedEnvelope | None] = field(
        default_factory=lambda: {"ankle": Actuator(), "knee": Actuator(), "hip": Actuator()}
    )

    def __post_init__(self) -> None:
        names = tuple(self.joints)
        if set(names) != {"ankle", "knee", "hip"}:
            raise ParameterError("actuators", names, "must name exactly ankle, knee and hip")

    @property
    def names(self) -> tuple[str, ...]:
        """Joint names in model order."""
        return ("ankle", "knee", "hip")

    @property
    def actuated_mask(self) -> np.ndarray:
        """Boolean mask over (ankle, knee, hip): True where a motor is fitted."""
        return np.array([self.joints[n] is not None for n in self.names])

    @property
    def stall_torques_Nm(self) -> np.ndarray:
        """Stall torque of (ankle, knee, hip) [N·m], 0 where no motor is fitted."""
        return np.array(
            [0.0 if self.joints[n] is None else self.joints[n].stall_torque_Nm for n in self.names]
        )

    def armature(self) -> dict[str, float]:
        """Reflected rotor inertia per joint name [kg·m²]."""
        return {n: a.reflected_inertia_kg_m2 for n, a in self.joints.items() if a is not None}

    def torque_limits(self, joint_speeds_rad_per_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bounds (lo, hi) on (ankle, knee, hip) torques at the given speeds; 0 where no motor."""
        lo = np.zeros(3)
        hi = np.zeros(3)
        for i, n in enumerate(self.names):
            act = self.joints[n]
            if act is not None:
                lo[i], hi[i] = act.torque_limits(float(joint_speeds_rad_per_s[i]))
        return lo, hi

    def saturate(
        self, tau: np.ndarray, joint_speeds_rad_per_s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Clip commanded torques to the available range; returns (torque, saturated mask)."""
        lo, hi = self.torque_limits(joint_speeds_rad_per_s)
        out = np.clip(tau, lo, hi)
        return out, np.abs(out - tau) > 1e-9

    def with_joint(self, name: str, actuator: TorqueSpeedEnvelope | None) -> ActuatorSet:
        """Copy with one joint's actuator replaced."""
        joints = dict(self.joints)
        if name not in joints:
            raise ParameterError("joint", name, "must be ankle, knee or hip")
        joints[name] = actuator
        return ActuatorSet(joints)


def torque_limited(base, torque_limit_Nm: float, field: str = "torque_limit_Nm"):
    """``base`` with its output torque capped at ``torque_limit_Nm`` [N·m].

    For an :class:`Actuator` the amplifier's current limit becomes i_max = τ / (η N k_t); for a
    :class:`MuscleTorqueGenerator` the cap is set directly. The torque–speed line is unchanged.
    ``field`` names the parameter in the error of a non-positive limit.
    """
    _positive(field, torque_limit_Nm)
    if isinstance(base, MuscleTorqueGenerator):
        return replace(base, torque_cap_Nm=torque_limit_Nm)
    kt = base.motor.torque_constant_Nm_per_A
    return replace(
        base, current_limit_A=torque_limit_Nm / (base.gear_efficiency * base.gear_ratio * kt)
    )


def default_actuators(
    torque_limit_Nm: float | None = None,
    supply_voltage_V: float | None = None,
    current_limit_A: float | None = None,
    gear_efficiency: float = 1.0,
    ankle_torque_limit_Nm: float | None = None,
    ankle_motor: bool = True,
) -> ActuatorSet:
    """The chapter's actuators (RE 40 + 1:8 gear at every joint), optionally modified.

    Args:
        torque_limit_Nm: Cap every joint torque [N·m] by an amplifier current limit
            (i_max = τ / (η N k_t)); must be > 0.
        supply_voltage_V: Supply voltage [V].
        current_limit_A: Amplifier current limit [A] (ignored when ``torque_limit_Nm`` is set).
        gear_efficiency: η in (0, 1].
        ankle_torque_limit_Nm: Cap the ankle torque only [N·m] (a weaker ankle motor).
        ankle_motor: False: no ankle motor at all (a passive ankle).
    """
    base = Actuator(
        gear_efficiency=gear_efficiency,
        supply_voltage_V=supply_voltage_V,
        current_limit_A=current_limit_A,
    )
    if torque_limit_Nm is not None:
        base = torque_limited(base, torque_limit_Nm, "torque_limit_Nm")
    ankle: Actuator | None = base
    if not ankle_motor:
        ankle = None
    elif ankle_torque_limit_Nm is not None:
        ankle = torque_limited(base, ankle_torque_limit_Nm, "ankle_torque_limit_Nm")
    return ActuatorSet({"ankle": ankle, "knee": base, "hip": base})
