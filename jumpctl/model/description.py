"""Parameters of the biarticular legged robot and the writer of its URDF.

This module is the *one place* where the robot of the chapter (§3, Table 1) is described:
segment masses, lengths, centre-of-mass offsets and inertias, plus the foot geometry and the
biarticular insertion points that the chapter leaves open. :func:`write_urdf` turns a
:class:`RobotDescription` into the URDF shipped in ``urdf/biarticular_leg.urdf``; at run time
everything else (Pinocchio models, contact models, the link geometry) is read from the URDF.

Conventions (also in the README):

* Sagittal plane x–z; x points forward (anterior), z up; joint axes along y.
* The ``foot`` link frame has its origin at the toe contact point, x forward and z up when the
  foot is flat on the ground. A positive foot pitch (rotation about +y) lifts the heel.
* ``ankle`` (axis +y): positive = dorsiflexion (shank tilts forward over the foot).
* ``knee`` (axis -y): positive = flexion; 0 = straight leg; the knee never hyperextends (q ≥ 0).
* ``hip`` (axis +y): positive = flexion (trunk leans forward relative to the thigh).
* Table 1 gives each centre of mass as (along, across) [mm] in the segment frame whose origin is
  the segment's joint nearer the ground (toe, ankle, knee, hip), "along" towards the next joint,
  "across" perpendicular to it, positive anterior for an upright segment. The chapter does not
  define the sign of the second coordinate; this is our reading, and it moves each COM by at
  most 12 mm.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from jumpctl.exceptions import ParameterError
from jumpctl.io.atomic import atomic_write_text

__all__ = ["Segment", "RobotDescription", "ROBOT", "write_urdf", "default_urdf_path"]


@dataclass(frozen=True)
class Segment:
    """One rigid segment of the planar leg (a row of Table 1).

    Attributes:
        name: Link name in the URDF.
        mass_kg: Mass [kg].
        length_m: Distance between the segment's two joints [m].
        com_along_m: COM offset along the segment from its lower joint [m].
        com_across_m: COM offset perpendicular to the segment, positive anterior [m].
        inertia_yy_kg_m2: Moment of inertia about the transverse (y) axis at the COM [kg·m²].
    """

    name: str
    mass_kg: float
    length_m: float
    com_along_m: float
    com_across_m: float
    inertia_yy_kg_m2: float

    def __post_init__(self) -> None:
        for f in ("mass_kg", "length_m", "inertia_yy_kg_m2"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"{self.name}.{f}", v, "must be a finite number > 0")


def _table1() -> tuple[Segment, ...]:
    # Table 1 of the chapter: mass [kg], length [mm], COM position [mm], inertia [kg mm^2].
    mm, kgmm2 = 1e-3, 1e-6
    return (
        Segment("foot", 0.399, 93.5 * mm, 70.7 * mm, -3.4 * mm, 1057 * kgmm2),
        Segment("shank", 0.963, 255 * mm, 127.8 * mm, 10.5 * mm, 7487 * kgmm2),
        Segment("thigh", 1.033, 254 * mm, 119.2 * mm, -12.0 * mm, 7440 * kgmm2),
        Segment("trunk", 2.031, 370 * mm, 186.4 * mm, -12.0 * mm, 20366 * kgmm2),
    )


@dataclass(frozen=True)
class RobotDescription:
    """Everything needed to write the robot's URDF.

    The foot geometry and the insertion points are not given in the chapter; the defaults are
    plausible values for a half-size human leg (a human foot is ~0.26 m long with the ankle
    ~0.08 m above the sole; the Achilles tendon moment arm is ~0.05 m and the gastrocnemius
    moment arm at the knee ~0.02–0.025 m; halved here).

    Attributes:
        segments: foot, shank, thigh, trunk (Table 1).
        ankle_height_m: Height of the ankle axis above the sole with the foot flat [m]. The
            toe–ankle distance is the foot length of Table 1.
        heel_behind_ankle_m: Horizontal distance from the ankle axis back to the heel contact [m].
        insertion_b_behind_ankle_m: Insertion B (heel) behind the ankle axis, foot flat [m].
        insertion_b_below_ankle_m: Insertion B below the ankle axis, foot flat [m].
        insertion_c_behind_knee_m: Insertion C (thigh) behind the knee axis, across the thigh [m].
        insertion_c_above_knee_m: Insertion C above the knee axis, along the thigh [m].
        joint_limits_rad: (lower, upper) per joint [rad], in the sign conventions of the module.
        joint_speed_limit_rad_per_s: URDF velocity limit [rad/s] (no-load speed of RE 40 / 8).
        joint_effort_limit_Nm: URDF effort limit [N·m] (stall torque of RE 40 × 8; the
            actuator model, not this number, limits the torque in simulation).
        foot_width_m: Visual width of the foot [m].
    """

    segments: tuple[Segment, ...] = field(default_factory=_table1)
    ankle_height_m: float = 0.040
    heel_behind_ankle_m: float = 0.030
    insertion_b_behind_ankle_m: float = 0.025
    insertion_b_below_ankle_m: float = 0.015
    insertion_c_behind_knee_m: float = 0.018
    insertion_c_above_knee_m: float = 0.035
    joint_limits_rad: dict[str, tuple[float, float]] = field(
        default_factory=lambda: {
            # ankle: 50 deg plantarflexion .. 40 deg dorsiflexion
            "ankle": (-math.radians(50.0), math.radians(40.0)),
            # knee: straight (no hyperextension) .. 140 deg flexion
            "knee": (0.0, math.radians(140.0)),
            # hip: 20 deg extension .. 125 deg flexion
            "hip": (-math.radians(20.0), math.radians(125.0)),
        }
    )
    joint_speed_limit_rad_per_s: float = 7580.0 * 2 * math.pi / 60 / 8
    joint_effort_limit_Nm: float = 20.0
    foot_width_m: float = 0.06

    def __post_init__(self) -> None:
        names = [s.name for s in self.segments]
        if names != ["foot", "shank", "thigh", "trunk"]:
            raise ParameterError("segments", names, "must be foot, shank, thigh, trunk")
        foot = self.segments[0].length_m
        for f in (
            "ankle_height_m",
            "heel_behind_ankle_m",
            "insertion_b_behind_ankle_m",
            "insertion_c_behind_knee_m",
            "insertion_c_above_knee_m",
        ):
            v = getattr(self, f)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f, v, "must be a finite number > 0")
        if not (0 < self.ankle_height_m < foot):
            raise ParameterError(
                "ankle_height_m", self.ankle_height_m, f"must be below the foot length {foot} m"
            )
        if not (0 <= self.insertion_b_below_ankle_m < self.ankle_height_m):
            raise ParameterError(
                "insertion_b_below_ankle_m",
                self.insertion_b_below_ankle_m,
                "must put B between the sole and the ankle",
            )
        for j, (lo, hi) in self.joint_limits_rad.items():
            if not lo < hi:
                raise ParameterError(f"joint_limits_rad[{j}]", (lo, hi), "lower must be < upper")

    @property
    def mass_kg(self) -> float:
        """Total mass [kg]."""
        return sum(s.mass_kg for s in self.segments)

    @property
    def ankle_in_foot(self) -> tuple[float, float]:
        """Ankle axis (x, z) in the foot frame (toe at the origin) [m]."""
        foot = self.segments[0].length_m
        return (-math.sqrt(foot**2 - self.ankle_height_m**2), self.ankle_height_m)

    @property
    def heel_in_foot(self) -> tuple[float, float]:
        """Heel contact point (x, z) in the foot frame [m]."""
        return (self.ankle_in_foot[0] - self.heel_behind_ankle_m, 0.0)


ROBOT = RobotDescription()


def default_urdf_path() -> Path:
    """Path of the shipped robot URDF (``urdf/biarticular_leg.urdf`` in the repository).

    A source checkout (or an editable install) reads the repository's ``urdf/``; a wheel ships
    the same file as ``jumpctl/urdf/``. ``JUMPCTL_URDF_DIR`` overrides both.
    """
    env = os.environ.get("JUMPCTL_URDF_DIR")
    if env:
        return Path(env) / "biarticular_leg.urdf"
    here = Path(__file__).resolve()
    checkout = here.parents[2] / "urdf" / "biarticular_leg.urdf"
    return checkout if checkout.is_file() else here.parents[1] / "urdf" / "biarticular_leg.urdf"


def _fmt(*xs: float) -> str:
    return " ".join(f"{x:.9g}" for x in xs)


def _inertial(link: ET.Element, seg: Segment, com_xz: tuple[float, float], long_axis: str) -> None:
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=_fmt(com_xz[0], 0.0, com_xz[1]), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=_fmt(seg.mass_kg))
    iyy = seg.inertia_yy_kg_m2
    # Only Iyy matters in the plane; the other two make a physically valid 3-D tensor
    # (triangle inequalities hold): a slender body about its long axis has a small moment.
    ixx, izz = (0.1 * iyy, iyy) if long_axis == "x" else (iyy, 0.1 * iyy)
    ET.SubElement(
        inertial, "inertia", ixx=_fmt(ixx), ixy="0", ixz="0", iyy=_fmt(iyy), iyz="0", izz=_fmt(izz)
    )


def _visual(link: ET.Element, shape: str, size: tuple[float, ...], xyz, rpy, material: str) -> None:
    visual = ET.SubElement(link, "visual")
    ET.SubElement(visual, "origin", xyz=_fmt(*xyz), rpy=_fmt(*rpy))
    geom = ET.SubElement(visual, "geometry")
    if shape == "box":
        ET.SubElement(geom, "box", size=_fmt(*size))
    elif shape == "cylinder":
        ET.SubElement(geom, "cylinder", radius=_fmt(size[0]), length=_fmt(size[1]))
    else:
        ET.SubElement(geom, "sphere", radius=_fmt(size[0]))
    ET.SubElement(visual, "material", name=material)


def _frame(robot: ET.Element, name: str, parent: str, xyz: tuple[float, float, float]) -> None:
    """A massless frame link attached by a fixed joint (Pinocchio turns it into a frame)."""
    ET.SubElement(robot, "link", name=name)
    joint = ET.SubElement(robot, "joint", name=f"{name}_fixed", type="fixed")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=name)
    ET.SubElement(joint, "origin", xyz=_fmt(*xyz), rpy="0 0 0")


def build_urdf_xml(desc: RobotDescription = ROBOT) -> str:
    """Return the URDF text of a robot description."""
    foot, shank, thigh, trunk = desc.segments
    ax, az = desc.ankle_in_foot
    hx, _ = desc.heel_in_foot
    robot = ET.Element("robot", name="biarticular_leg")
    robot.append(
        ET.Comment(
            " Generated by jumpctl.model.description.write_urdf from Table 1 of 'Biarticular"
            " Actuation of Robotic Systems' (Babic); edit the RobotDescription, not this file. "
        )
    )
    for name, rgba in (
        ("aluminium", "0.75 0.77 0.80 1"),
        ("dark", "0.25 0.27 0.30 1"),
        ("blue", "0.20 0.40 0.80 1"),
    ):
        mat = ET.SubElement(robot, "material", name=name)
        ET.SubElement(mat, "color", rgba=rgba)

    # foot: origin at the toe; segment axis from toe to ankle
    link = ET.SubElement(robot, "link", name="foot")
    ux, uz = ax / foot.length_m, az / foot.length_m  # unit vector toe -> ankle
    px, pz = uz, -ux  # R_y(+90 deg) u: "anterior" normal of the segment
    com = (
        foot.com_along_m * ux + foot.com_across_m * px,
        foot.com_along_m * uz + foot.com_across_m * pz,
    )
    _inertial(link, foot, com, long_axis="x")
    sole = -hx
    _visual(
        link, "box", (sole, desc.foot_width_m, 0.6 * az), (hx / 2, 0, 0.3 * az), (0, 0, 0), "dark"
    )

    chain = (
        ("shank", "foot", "ankle", (ax, 0.0, az), (0, 1, 0)),
        ("thigh", "shank", "knee", (0.0, 0.0, shank.length_m), (0, -1, 0)),
        ("trunk", "thigh", "hip", (0.0, 0.0, thigh.length_m), (0, 1, 0)),
    )
    for seg, (child, parent, jname, xyz, axis) in zip(desc.segments[1:], chain, strict=True):
        link = ET.SubElement(robot, "link", name=child)
        _inertial(link, seg, (seg.com_across_m, seg.com_along_m), long_axis="z")
        if child == "trunk":
            _visual(
                link,
                "box",
                (0.12, 0.10, seg.length_m),
                (0, 0, seg.length_m / 2),
                (0, 0, 0),
                "aluminium",
            )
        else:
            _visual(
                link,
                "cylinder",
                (0.018, seg.length_m),
                (0, 0, seg.length_m / 2),
                (0, 0, 0),
                "aluminium",
            )
            _visual(link, "cylinder", (0.028, 0.05), (0, 0, 0), (math.pi / 2, 0, 0), "blue")
        joint = ET.SubElement(robot, "joint", name=jname, type="revolute")
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=child)
        ET.SubElement(joint, "origin", xyz=_fmt(*xyz), rpy="0 0 0")
        ET.SubElement(joint, "axis", xyz=_fmt(*axis))
        lo, hi = desc.joint_limits_rad[jname]
        ET.SubElement(
            joint,
            "limit",
            lower=_fmt(lo),
            upper=_fmt(hi),
            effort=_fmt(desc.joint_effort_limit_Nm),
            velocity=_fmt(desc.joint_speed_limit_rad_per_s),
        )

    _frame(robot, "toe", "foot", (0.0, 0.0, 0.0))
    _frame(robot, "heel", "foot", (hx, 0.0, 0.0))
    _frame(
        robot,
        "insertion_B",
        "foot",
        (ax - desc.insertion_b_behind_ankle_m, 0.0, az - desc.insertion_b_below_ankle_m),
    )
    _frame(
        robot,
        "insertion_C",
        "thigh",
        (-desc.insertion_c_behind_knee_m, 0.0, desc.insertion_c_above_knee_m),
    )
    _frame(robot, "head", "trunk", (0.0, 0.0, trunk.length_m))
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def write_urdf(path: str | Path, desc: RobotDescription = ROBOT) -> Path:
    """Write the URDF of ``desc`` to ``path`` atomically and return the path."""
    path = Path(path)
    atomic_write_text(path, build_urdf_xml(desc))
    return path
