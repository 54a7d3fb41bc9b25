"""The subject-scaled human model of §2: four segments, the gastrocnemius link, passive joints.

The chapter's planar model (Fig. 2) has a foot, a shank, a thigh (both legs joined into one) and
one body for trunk, head and arms, hinged at ankle, knee and hip, with the foot on a virtual
hinge at its tip. :class:`HumanDescription` scales it to a subject and :func:`build_human_urdf`
writes it as a URDF with yourdfpy, in the same conventions as the robot (see
:mod:`jumpctl.model.description`): link names ``foot``, ``shank``, ``thigh``, ``trunk``; joints
``ankle`` (+ dorsiflexion), ``knee`` (+ flexion, axis −y), ``hip`` (+ flexion); the foot frame
at the toe pivot; frames ``toe``, ``heel``, ``insertion_B`` (Achilles insertion on the
calcaneus), ``insertion_C`` (gastrocnemius origin on the femur) and ``head``. So
:class:`~jumpctl.model.leg.LegModel`, the link code and the dynamics load it unchanged.

Sources (facts only; every number below is traceable to one of them):

* Segment masses, lengths, COM positions, radii of gyration: :mod:`jumpctl.model.anthropometry`
  (de Leva 1996 adjustments of Zatsiorsky–Seluyanov; Winter 2009 / Drillis & Contini 1966
  stature fractions). The foot's length (heel to toe tip) is 0.152 H and the ankle axis is
  0.039 H above the sole (Winter Fig. 4.1).
* Foot landmarks and muscle attachments: Delp (1990) / Delp et al. (1990), the lower-limb
  model (OpenSim "gait2392") of an adult male of about 1.80 m and 75 kg, whose musculoskeletal
  geometry is based on Brand et al. (1982). In its bodies' frames: ankle (talus) 0.43 m below
  the knee; calcaneus origin at (−0.04877, −0.04195) m from the ankle; first
  metatarsophalangeal joint at (0.1788, −0.002) m from the calcaneus origin; medial
  gastrocnemius origin on the femur at (−0.020, −0.386) m from the hip centre, with the knee
  centre at (−0.00525, −0.396) m at full extension; gastrocnemius / Achilles insertion on the
  calcaneus at (0, 0.031) m from its origin. Horizontal foot distances are scaled by stature
  / 1.80 m, the femoral attachment by thigh length / 0.396 m.
* Passive joint moments: the double-exponential springs of Audu & Davy (1985) and Davy & Audu
  (1987), ``M = k1 exp(k2 (θ − θ2)) + k3 exp(k4 (θ − θ1))`` per joint, with the coefficients
  that Anderson & Pandy (1999) use for hip flexion, knee and ankle (as tabulated in the public
  dataset antoinefalisse/3dpredictsim ``PassiveMoments/PassiveMomentsData.m``; OpenSim sign
  conventions: knee angle negative in flexion). Audu & Davy's own coefficient tables were not
  available here. They are one-leg moments; the joined leg carries two.
* Tendon stiffness: Hof (1998) measured the series elasticity of the triceps surae in vivo as
  250–400 N·m/rad at 100 N·m; with the 0.049 m Achilles moment arm of the geometry above this
  is 104–167 kN/m per leg; the default k_AT is 120 kN/m per leg. The gastrocnemius stiffness
  k_GA has no source here: the default, 1 MN/m per leg, is an assumption that makes the
  tendon the compliant element of the series (an active muscle's short-range stiffness is
  high); it is an input of every command. Both are doubled for the joined legs, and
  ``jumpctl analyze`` replaces them with a subject's free-vibration measurement.

The toe pivot is the first metatarsophalangeal joint by default (the chapter palpated it; its
virtual joint is at the "tip of the foot", which ``HumanSubject(toe_pivot="toe_tip")`` takes
literally: the end of de Leva's foot); the heel contact is the calcaneus origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from jumpctl.exceptions import ParameterError
from jumpctl.io.atomic import atomic_write_text
from jumpctl.model.actuators import HillTorqueGenerator
from jumpctl.model.anthropometry import STATURE_FRACTIONS, BodySegment, four_segment_model
from jumpctl.model.link import LinkParams, series_stiffness

__all__ = [
    "human_actuators",
    "torque_generators_from_summary",
    "ANDERSON_2007_PEAK_TORQUE",
    "MAX_JOINT_SPEED_RAD_PER_S",
    "HumanSubject",
    "TOE_PIVOTS",
    "HumanDescription",
    "HumanLink",
    "SOLEUS",
    "PassiveSpring",
    "PASSIVE_SPRINGS",
    "passive_moments",
    "passive_energy",
    "build_human_urdf",
    "write_human_urdf",
    "CHAPTER_MEAN_SUBJECT",
]

#: Delp (1990) model reference stature [m] and its thigh length (hip to knee, extended) [m].
_DELP_STATURE_M = 1.80
_DELP_THIGH_M = 0.396
#: Delp (1990) foot landmarks relative to the ankle, foot flat (x forward, z up) [m].
_DELP_HEEL = (-0.04877, -0.04195)
_DELP_MTP = (-0.04877 + 0.1788, -0.04195 - 0.002)
_DELP_ACHILLES = (-0.04877, -0.04195 + 0.031)
#: Delp (1990) medial gastrocnemius origin relative to the knee centre (x forward, z up) [m].
_DELP_GASTROC = (-0.020 + 0.00525, -0.386 + 0.396)
#: Delp (1990) soleus origin on the tibia relative to the knee centre (x forward, z up) [m], and
#: the tibia's length (knee to ankle) in that model [m]; its insertion is the gastrocnemius' on
#: the calcaneus (B).
_DELP_SOLEUS = (-0.0024, -0.1533)
_DELP_TIBIA_M = 0.43


#: Where the foot's virtual joint with the ground is (see :class:`HumanSubject`).
TOE_PIVOTS = ("mtp", "toe_tip")


@dataclass(frozen=True)
class HumanSubject:
    """A subject: stature, body mass, sex, and where the model's foot pivots on the ground.

    Attributes:
        height_m: Stature [m] (1.0–2.5).
        mass_kg: Body mass [kg] (20–250).
        sex: ``"male"`` or ``"female"`` (de Leva's tables).
        toe_pivot: The foot's virtual joint with the ground: ``"mtp"`` (default), the first
            metatarsophalangeal joint, which the chapter palpated — the foot segment then ends
            there and its pivot is 0.148 m from the ankle (1.80 m); or ``"toe_tip"``, the
            chapter's literal "rotational joint between the tip of the foot and the ground"
            (§2.1.1): the end of de Leva's foot (heel to toe tip, 0.152 H), 0.236 m from the
            ankle, a rigid foot with its toes. A real foot rolls over the MTP joints and leaves
            the ground from the toe tips; the rigid model has to pick one.
    """

    height_m: float = 1.803
    mass_kg: float = 77.1
    sex: str = "male"
    toe_pivot: str = "mtp"

    def __post_init__(self) -> None:
        four_segment_model(self.height_m, self.mass_kg, self.sex)  # validates
        if self.toe_pivot not in TOE_PIVOTS:
            raise ParameterError("toe_pivot", self.toe_pivot, f"must be one of {TOE_PIVOTS}")


#: The chapter's mean subject (§2.2.1: 180.3 cm, 77.1 kg, male).
CHAPTER_MEAN_SUBJECT = HumanSubject()


@dataclass(frozen=True)
class HumanLink:
    """Gastrocnemius (k_GA, damping b) in series with the Achilles tendon (k_AT), joined legs.

    Attributes:
        k_ga_N_per_m: Gastrocnemius stiffness, both legs [N/m].
        k_at_N_per_m: Achilles tendon stiffness, both legs [N/m].
        damping_N_s_per_m: Gastrocnemius damping b, both legs [N·s/m].
    """

    k_ga_N_per_m: float = 2 * 1.0e6
    k_at_N_per_m: float = 2 * 120000.0
    damping_N_s_per_m: float = 2 * 150.0

    def __post_init__(self) -> None:
        for f in ("k_ga_N_per_m", "k_at_N_per_m"):
            v = getattr(self, f)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ParameterError(f, v, "must be a finite number > 0")
        b = self.damping_N_s_per_m
        if not (isinstance(b, (int, float)) and math.isfinite(b) and b >= 0):
            raise ParameterError("damping_N_s_per_m", b, "must be a finite number >= 0")

    @property
    def series_stiffness_N_per_m(self) -> float:
        """K of eq. (1): k_GA and k_AT in series [N/m]."""
        return series_stiffness(self.k_ga_N_per_m, self.k_at_N_per_m)

    def link_params(self) -> LinkParams:
        """The tension-only link of :mod:`jumpctl.model.link` with these properties."""
        return LinkParams(self.series_stiffness_N_per_m, self.damping_N_s_per_m)


@dataclass(frozen=True)
class PassiveSpring:
    """One joint's double-exponential passive moment, in OpenSim's sign convention.

    ``M(θ) = k1 exp(k2 (θ − θ2)) + k3 exp(k4 (θ − θ1))`` [N·m] with θ in rad, θ1 < θ2 the
    ends of the free range. ``sign`` maps this project's joint angle to OpenSim's (θ = sign·q)
    and the moment back (τ = sign·M).
    """

    k1: float
    k2: float
    k3: float
    k4: float
    theta1: float
    theta2: float
    sign: float

    def moment(self, q: float) -> float:
        """Passive moment on the joint in this project's convention [N·m] (one leg)."""
        th = self.sign * q
        m = self.k1 * math.exp(self.k2 * (th - self.theta2)) + self.k3 * math.exp(
            self.k4 * (th - self.theta1)
        )
        return self.sign * m

    def energy(self, q: float) -> float:
        """Potential energy V with τ = −dV/dq [J] (one leg)."""
        th = self.sign * q
        return -(
            self.k1 / self.k2 * math.exp(self.k2 * (th - self.theta2))
            + self.k3 / self.k4 * math.exp(self.k4 * (th - self.theta1))
        )


#: Anderson & Pandy (1999) coefficients (one leg), OpenSim conventions; ``sign`` maps ours.
PASSIVE_SPRINGS: dict[str, PassiveSpring] = {
    "ankle": PassiveSpring(-2.03, 38.11, 0.18, -12.12, -0.74, 0.52, 1.0),
    "knee": PassiveSpring(-6.09, 33.94, 11.03, -11.33, -2.4, 0.13, -1.0),
    "hip": PassiveSpring(-2.44, 5.05, 1.51, -21.88, -0.6981, 1.81, 1.0),
}


def passive_moments(q_joints: np.ndarray, legs: int = 2) -> np.ndarray:
    """Passive moments (ankle, knee, hip) [N·m] at joint angles [rad], for ``legs`` legs."""
    return legs * np.array(
        [s.moment(float(x)) for s, x in zip(PASSIVE_SPRINGS.values(), q_joints, strict=True)]
    )


def passive_energy(q_joints: np.ndarray, legs: int = 2) -> float:
    """Elastic energy stored in the passive joint springs [J]."""
    return legs * sum(
        s.energy(float(x)) for s, x in zip(PASSIVE_SPRINGS.values(), q_joints, strict=True)
    )


@dataclass(frozen=True)
class HumanDescription:
    """Geometry and inertia of the four-segment model of a subject (foot frame at the toe).

    Attributes:
        subject: The subject.
        segments: foot, shank, thigh, trunk_head_arms (de Leva, legs joined).
        ankle_in_foot: Ankle axis (x, z) from the toe pivot, foot flat [m].
        heel_in_foot: Heel contact (x, z) [m].
        insertion_b_in_foot: Achilles insertion on the calcaneus (x, z) [m].
        insertion_c_from_knee: Gastrocnemius origin (across, along) the thigh from the knee [m].
        foot_com_in_foot: Foot COM (x, z) [m].
    """

    subject: HumanSubject
    segments: dict[str, BodySegment]
    ankle_in_foot: tuple[float, float]
    heel_in_foot: tuple[float, float]
    insertion_b_in_foot: tuple[float, float]
    insertion_c_from_knee: tuple[float, float]
    foot_com_in_foot: tuple[float, float]

    @classmethod
    def from_subject(cls, subject: HumanSubject | None = None) -> HumanDescription:
        """Scale the model to a subject (see the module docstring for the sources)."""
        s = subject or CHAPTER_MEAN_SUBJECT
        seg = four_segment_model(s.height_m, s.mass_kg, s.sex)
        sf = s.height_m / _DELP_STATURE_M
        st = seg["thigh"].length_m / _DELP_THIGH_M
        ankle_z = STATURE_FRACTIONS["ankle_height"] * s.height_m
        if s.toe_pivot == "mtp":
            ankle_x = -_DELP_MTP[0] * sf  # toe (MTP) at the origin, ankle behind it
        else:  # de Leva's foot runs heel -> toe tip; the tip at the origin
            ankle_x = -(seg["foot"].length_m + _DELP_HEEL[0] * sf)
        heel = (ankle_x + _DELP_HEEL[0] * sf, 0.0)
        b = (ankle_x + _DELP_ACHILLES[0] * sf, ankle_z + _DELP_ACHILLES[1] * sf)
        c = (_DELP_GASTROC[0] * st, _DELP_GASTROC[1] * st)
        foot = seg["foot"]
        # de Leva's foot runs HEEL -> toe tip; its COM lies on that line, at mid ankle height
        foot_com = (heel[0] + foot.com_from_proximal_m, 0.5 * ankle_z)
        return cls(s, seg, (ankle_x, ankle_z), heel, b, c, foot_com)

    @property
    def mass_kg(self) -> float:
        """Total mass [kg]."""
        return sum(x.mass_kg for x in self.segments.values())

    @property
    def soleus_origin_in_shank(self) -> tuple[float, float]:
        """Soleus origin (x, z) in the shank frame (origin at the ankle, z to the knee) [m].

        Delp's (1990) tibial origin, scaled by the shank length over Delp's 0.43 m; used only
        by the soleus-fibre option (:mod:`jumpctl.sim.human_muscle`), not part of the URDF.
        """
        shank = self.segments["shank"].length_m
        st = shank / _DELP_TIBIA_M
        return (_DELP_SOLEUS[0] * st, shank + _DELP_SOLEUS[1] * st)

    @property
    def achilles_moment_arm_m(self) -> float:
        """Horizontal distance of the Achilles insertion behind the ankle, foot flat [m]."""
        return self.ankle_in_foot[0] - self.insertion_b_in_foot[0]


def _origin(x: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[0, 3], T[2, 3] = x, z
    return T


def build_human_urdf(desc: HumanDescription):
    """Build the subject's URDF as a ``yourdfpy.URDF`` (not yet written).

    Raises:
        ParameterError: the geometry is degenerate (should not happen for valid subjects).
    """
    import yourdfpy as yd

    seg = desc.segments
    mats = {
        "skin": yd.Material("skin", color=yd.Color(np.array([0.90, 0.72, 0.60, 1.0]))),
        "dark": yd.Material("dark", color=yd.Color(np.array([0.25, 0.27, 0.30, 1.0]))),
    }

    def inertial(m: BodySegment, com_xz: tuple[float, float], long_axis: str) -> yd.Inertial:
        iyy = m.inertia_com_kg_m2
        small = 0.1 * iyy
        ixx, izz = (small, iyy) if long_axis == "x" else (iyy, small)
        return yd.Inertial(
            origin=_origin(*com_xz), mass=m.mass_kg, inertia=np.diag([ixx, iyy, izz])
        )

    def box(size, xz, material) -> yd.Visual:
        return yd.Visual(
            name=None,
            origin=_origin(*xz),
            geometry=yd.Geometry(box=yd.Box(size=np.array(size, float))),
            material=mats[material],
        )

    ax, az = desc.ankle_in_foot
    hx = desc.heel_in_foot[0]
    width = 0.055 * desc.subject.height_m  # Winter Fig. 4.1 foot width
    links = [
        yd.Link(
            "foot",
            inertial=inertial(seg["foot"], desc.foot_com_in_foot, "x"),
            visuals=[box((-hx, width, 0.6 * az), (hx / 2, 0.3 * az), "dark")],
        )
    ]
    shank, thigh, hat = seg["shank"], seg["thigh"], seg["trunk_head_arms"]
    # de Leva: shank COM from the knee, thigh COM from the hip; our frames sit at the lower joint
    for name, m, com_up, length, radius in (
        ("shank", shank, shank.length_m - shank.com_from_proximal_m, shank.length_m, 0.05),
        ("thigh", thigh, thigh.length_m - thigh.com_from_proximal_m, thigh.length_m, 0.07),
        ("trunk", hat, hat.com_from_proximal_m, hat.length_m, 0.14),
    ):
        links.append(
            yd.Link(
                name,
                inertial=inertial(m, (0.0, com_up), "z"),
                visuals=[box((2 * radius, 2 * radius, length), (0.0, length / 2), "skin")],
            )
        )
    limits = {  # free range of the passive springs with a margin [rad]
        "ankle": (-1.0, 0.75),
        "knee": (-0.2, 2.6),
        "hip": (-0.8, 2.3),
    }
    joints = []
    for name, parent, child, xz, axis in (
        ("ankle", "foot", "shank", (ax, az), (0, 1, 0)),
        ("knee", "shank", "thigh", (0.0, shank.length_m), (0, -1, 0)),
        ("hip", "thigh", "trunk", (0.0, thigh.length_m), (0, 1, 0)),
    ):
        lo, hi = limits[name]
        joints.append(
            yd.Joint(
                name=name,
                type="revolute",
                parent=parent,
                child=child,
                origin=_origin(*xz),
                axis=np.array(axis, float),
                limit=yd.Limit(effort=1000.0, velocity=30.0, lower=lo, upper=hi),
            )
        )
    frames = (
        ("toe", "foot", (0.0, 0.0)),
        ("heel", "foot", (hx, 0.0)),
        ("insertion_B", "foot", desc.insertion_b_in_foot),
        ("insertion_C", "thigh", desc.insertion_c_from_knee),
        ("head", "trunk", (0.0, hat.length_m)),
    )
    for name, parent, xz in frames:
        links.append(yd.Link(name))
        joints.append(
            yd.Joint(
                name=f"{name}_fixed", type="fixed", parent=parent, child=name, origin=_origin(*xz)
            )
        )
    s = desc.subject
    robot = yd.Robot(
        name=f"human_{s.sex}_{s.height_m:.3f}m_{s.mass_kg:.1f}kg".replace(".", "_"),
        links=links,
        joints=joints,
        materials=list(mats.values()),
    )
    return yd.URDF(robot=robot, build_scene_graph=False, load_meshes=False)


def write_human_urdf(out: str | Path, subject: HumanSubject | None = None) -> Path:
    """Write ``human.urdf`` for a subject into directory ``out`` (atomically); return its path."""
    desc = HumanDescription.from_subject(subject)
    urdf = build_human_urdf(desc)
    text = urdf.write_xml_string()
    if isinstance(text, bytes):
        text = text.decode()
    path = Path(out) / "human.urdf"
    atomic_write_text(path, text)
    return path


#: Anderson, Madigan & Nussbaum (2007), J. Biomech. 40:3105, Table 3, 18–25-year-olds: peak
#: isometric torque of the extensors (ankle: plantarflexion) normalised by body weight × height
#: (their c1), one leg.
ANDERSON_2007_PEAK_TORQUE: dict[str, dict[str, float]] = {
    "male": {"ankle": 0.095, "knee": 0.163, "hip": 0.161},
    "female": {"ankle": 0.104, "knee": 0.159, "hip": 0.181},
}
#: Joint speed at which the torque vanishes [rad/s]: the maximum angular velocities of the
#: extensors in the "GymnastWholeBody" torque-muscle table of RBDL's muscle addon (Millard):
#: ankle 11.8, knee 19.2, hip 9.0 rad/s.
MAX_JOINT_SPEED_RAD_PER_S = {"ankle": 11.7646, "knee": 19.2161, "hip": 9.02335}


def human_actuators(subject: HumanSubject | None = None, legs: int = 2):
    """Joint torque generators of a subject for the optimiser (``jumpctl solve --model human``).

    Each joint gets a torque–velocity line ``τ_max (1 − ω/ω_max)``, the linear approximation of
    a muscle's concentric force–velocity relation, with the peak isometric torque of Anderson et
    al. (2007) (extensors, scaled by the subject's weight × height, times ``legs``) and ω_max
    from :data:`MAX_JOINT_SPEED_RAD_PER_S`, capped at τ_max in both directions
    (:class:`~jumpctl.model.actuators.MuscleTorqueGenerator`, the same torque–speed envelope as
    a motor, so the optimiser's constraints apply unchanged). Flexor torques are taken as large
    as the extensors' (a jump needs extension; this overestimates flexor strength).
    """
    from jumpctl.model.actuators import ActuatorSet, MuscleTorqueGenerator

    s = subject or CHAPTER_MEAN_SUBJECT
    wh = s.mass_kg * 9.81 * s.height_m
    joints = {}
    for name in ("ankle", "knee", "hip"):
        joints[name] = MuscleTorqueGenerator(
            name=f"{name} extensors (Anderson et al. 2007)",
            peak_torque_Nm=legs * ANDERSON_2007_PEAK_TORQUE[s.sex][name] * wh,
            max_speed_rad_per_s=MAX_JOINT_SPEED_RAD_PER_S[name],
        )
    return ActuatorSet(joints)


def torque_generators_from_summary(summary: dict):
    """The torque generators recorded in a human optimum's ``summary.json`` (``actuators``).

    Rebuilds each joint's torque–velocity line from its recorded peak torque
    (``stall_torque_Nm``) and maximum speed (``no_load_speed_rad_per_s``) as
    :func:`human_actuators` builds it.

    Raises:
        ParameterError: the summary has no usable ``actuators`` section.
    """
    from jumpctl.model.actuators import ActuatorSet, MuscleTorqueGenerator

    rec = summary.get("actuators")
    if not isinstance(rec, dict) or set(rec) != {"ankle", "knee", "hip"}:
        raise ParameterError(
            "actuators", type(rec).__name__, "the result records no torque generators per joint"
        )
    joints = {}
    for name, a in rec.items():
        if a is None:
            joints[name] = None
            continue
        try:
            joints[name] = MuscleTorqueGenerator(
                name=str(a["motor"]),
                peak_torque_Nm=float(a["stall_torque_Nm"]),
                max_speed_rad_per_s=float(a["no_load_speed_rad_per_s"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ParameterError(f"actuators.{name}", a, f"is incomplete ({exc})") from exc
    return ActuatorSet(joints)


#: The soleus of both legs (an option that departs from the chapter's requirement 4, which
#: leaves the ankle without a torque after activation). Every number is Geyer & Herr's (2010,
#: "A muscle-reflex model that encodes principles of legged mechanics ...", IEEE Trans. Neural
#: Syst. Rehabil. Eng. 18(3):263–273, Table I, for an 80 kg, 1.80 m human, one leg): F_max
#: 4000 N (their gastrocnemius 1500 N, so the soleus is 73 % of the triceps surae; Arnold et al.
#: 2010's PCSA-based 3549 of 5790 N give 61 %), moment arm r₀ 0.05 m (this model's Achilles arm
#: is 0.049 m at 1.80 m), l_opt 0.04 m, v_max 6 l_opt/s, K = 5, N = 1.5, excitation–contraction
#: time constant 0.01 s. Doubled for the joined legs: F_max r = 400 N·m isometric, zero torque at
#: 6 × 0.04 / 0.05 = 4.8 rad/s of plantar flexion. No pennation, no force–length relation, rigid
#: tendon (see :class:`jumpctl.model.actuators.HillTorqueGenerator`).
SOLEUS = HillTorqueGenerator(
    name="soleus, both legs (Geyer & Herr 2010)",
    max_force_N=2 * 4000.0,
    moment_arm_m=0.05,
    optimal_fibre_length_m=0.04,
    max_shortening_speed_lopt_per_s=6.0,
    curvature=5.0,
    eccentric_plateau=1.5,
    activation_time_constant_s=0.01,
)
