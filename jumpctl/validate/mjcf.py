"""MJCF of a leg URDF: the same bodies, joints and frames, a planar root and soft contact.

The URDF stays the one source of truth: this module reads it (robot or ``human.urdf``) and
writes the MuJoCo model that :class:`~jumpctl.model.leg.LegModel`'s ``FLIGHT`` model describes,

* the root link (the foot, origin at the toe) on a planar root: slide x, slide z and a hinge
  about y at the toe, in this order, so ``qpos`` is the project's air coordinates
  (toe x, toe z, pitch, ankle, knee, hip);
* every revolute joint with its axis, its limits (``range``) and the actuators' reflected rotor
  inertia (``armature``);
* every fixed-joint frame (toe, heel, insertions B and C, head) as a site;
* a sphere of radius r centred at the toe and at the heel, on a ground plane at z = −r, so a
  sphere touches the ground exactly when its frame is at the project's ground height z = 0;
* the biarticular link as a straight spatial tendon between the insertion sites (its force is
  applied by :mod:`jumpctl.validate.replay`, with the project's tension-only law).

The contact is MuJoCo's soft contact: friction μ (elliptic cone, no torsional or rolling
friction), the constraint softness ``solref`` = (time constant [s], damping ratio) and the
integrator step of :class:`ContactSettings`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from jumpctl.exceptions import ModelError, ParameterError
from jumpctl.model.leg import ACTUATED_JOINTS, REQUIRED_FRAMES
from jumpctl.validate.engine import import_mujoco

__all__ = ["ContactSettings", "build_mjcf", "load_mjcf", "ROOT_JOINTS", "LINK_TENDON"]

ROOT_JOINTS: tuple[str, ...] = ("root_x", "root_z", "root_pitch")
LINK_TENDON = "biarticular_link"
CONTACT_SITES: tuple[str, ...] = ("toe", "heel")


@dataclass(frozen=True)
class ContactSettings:
    """Contact and integration settings of the MuJoCo model.

    Attributes:
        friction_coefficient: Coulomb friction μ > 0 at toe and heel.
        timestep_s: Integrator step [s].
        solref: (time constant [s], damping ratio) of the contact constraint (MuJoCo's
            ``solref``; smaller time constant = stiffer contact).
        sphere_radius_m: Radius of the toe and heel contact spheres [m].
        integrator: MuJoCo integrator (``RK4``, ``Euler``, ``implicit``, ``implicitfast``).
    """

    friction_coefficient: float = 0.8
    timestep_s: float = 0.25e-3
    solref: tuple[float, float] = (0.02, 1.0)
    sphere_radius_m: float = 0.002
    integrator: str = "RK4"

    def __post_init__(self) -> None:
        for name, val in (
            ("friction_coefficient", self.friction_coefficient),
            ("timestep_s", self.timestep_s),
            ("sphere_radius_m", self.sphere_radius_m),
        ):
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
                raise ParameterError(name, val, "must be a finite number > 0")
        if self.timestep_s > 0.01:
            raise ParameterError("timestep_s", self.timestep_s, "must be <= 0.01 s")
        if len(self.solref) != 2 or not all(math.isfinite(x) and x > 0 for x in self.solref):
            raise ParameterError("solref", self.solref, "must be two finite numbers > 0")
        if self.solref[0] < 2 * self.timestep_s:
            raise ParameterError(
                "solref",
                self.solref,
                f"the time constant must be >= 2 time steps ({2 * self.timestep_s:g} s)",
            )
        if self.integrator not in ("RK4", "Euler", "implicit", "implicitfast"):
            raise ParameterError("integrator", self.integrator, "must be RK4, Euler or implicit")


@dataclass(frozen=True)
class _Inertial:
    mass_kg: float
    com_m: np.ndarray
    inertia_kg_m2: np.ndarray  # about the COM, in the link frame


@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    xyz: np.ndarray
    rotation: np.ndarray
    axis: np.ndarray
    limits_rad: tuple[float, float] | None


def _floats(text: str | None, n: int, default: float, where: str, path: Path) -> np.ndarray:
    if text is None:
        return np.full(n, default)
    try:
        vals = np.array([float(x) for x in text.split()])
    except ValueError as exc:
        raise ModelError(f"{where}: not numbers ({text!r})", str(path)) from exc
    if vals.shape != (n,) or not np.all(np.isfinite(vals)):
        raise ModelError(f"{where}: expected {n} finite numbers, got {text!r}", str(path))
    return vals


def _origin(el: ET.Element | None, where: str, path: Path) -> tuple[np.ndarray, np.ndarray]:
    if el is None:
        return np.zeros(3), np.eye(3)
    xyz = _floats(el.get("xyz"), 3, 0.0, f"{where} origin xyz", path)
    rpy = _floats(el.get("rpy"), 3, 0.0, f"{where} origin rpy", path)
    # URDF rpy: fixed-axis roll, pitch, yaw, R = Rz(yaw) Ry(pitch) Rx(roll)
    return xyz, Rotation.from_euler("xyz", rpy).as_matrix()


def _read_urdf(path: Path) -> tuple[dict[str, _Inertial | None], list[_Joint]]:
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ModelError(f"cannot parse URDF ({exc})", str(path)) from exc
    links: dict[str, _Inertial | None] = {}
    for link in root.findall("link"):
        name = link.get("name")
        inertial = link.find("inertial")
        if inertial is None:
            links[name] = None
            continue
        xyz, R = _origin(inertial.find("origin"), f"link {name} inertial", path)
        mass_el = inertial.find("mass")
        mass = _floats(
            mass_el.get("value") if mass_el is not None else None, 1, 0.0, f"{name} mass", path
        )
        i_el = inertial.find("inertia")
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        vals = [
            _floats(i_el.get(k) if i_el is not None else None, 1, 0.0, f"{name} {k}", path)[0]
            for k in keys
        ]
        ixx, ixy, ixz, iyy, iyz, izz = vals
        inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        links[name] = _Inertial(float(mass[0]), xyz, R @ inertia @ R.T)
    joints = []
    for j in root.findall("joint"):
        name, kind = j.get("name"), j.get("type")
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            raise ModelError(f"joint '{name}' lacks a parent or child", str(path))
        xyz, R = _origin(j.find("origin"), f"joint {name}", path)
        axis_el = j.find("axis")
        axis = _floats(
            axis_el.get("xyz") if axis_el is not None else None, 3, 0.0, f"{name} axis", path
        )
        limits = None
        lim = j.find("limit")
        if kind == "revolute" and lim is not None:
            lo = _floats(lim.get("lower"), 1, 0.0, f"{name} lower limit", path)[0]
            hi = _floats(lim.get("upper"), 1, 0.0, f"{name} upper limit", path)[0]
            limits = (float(lo), float(hi))
        joints.append(
            _Joint(name, kind, parent.get("link"), child.get("link"), xyz, R, axis, limits)
        )
    return links, joints


def _fmt(values) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(values))


def _quat(R: np.ndarray) -> str:
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return _fmt((w, x, y, z))


def build_mjcf(
    urdf_path: str | Path,
    armature_kg_m2: Mapping[str, float] | None = None,
    contact: ContactSettings | None = None,
    gravity_mps2: float = 9.81,
) -> str:
    """MJCF text of a leg URDF on a planar root with toe and heel contact spheres.

    Args:
        urdf_path: The robot's URDF, or a subject's ``human.urdf``.
        armature_kg_m2: Reflected rotor inertia per joint name [kg·m²].
        contact: Contact and integrator settings (default :class:`ContactSettings`).
        gravity_mps2: Gravitational acceleration [m/s²], along −z.

    Raises:
        ModelError: the file is missing or malformed, or holds what this planar model cannot
            represent (a joint other than revolute or fixed, a second root, a missing frame).
    """
    path = Path(urdf_path)
    if not path.is_file():
        raise ModelError("URDF file not found", str(path))
    cs = contact or ContactSettings()
    arm = dict(armature_kg_m2 or {})
    links, joints = _read_urdf(path)
    children = {j.child for j in joints}
    roots = [n for n in links if n not in children]
    if len(roots) != 1:
        raise ModelError(f"expected one root link, found {roots}", str(path))
    for j in joints:
        if j.kind not in ("revolute", "fixed"):
            raise ModelError(
                f"joint '{j.name}' is {j.kind!r}: the MuJoCo model takes revolute and fixed "
                "joints only",
                str(path),
            )
        if j.parent not in links or j.child not in links:
            raise ModelError(f"joint '{j.name}' names an unknown link", str(path))
    by_parent: dict[str, list[_Joint]] = {}
    for j in joints:
        by_parent.setdefault(j.parent, []).append(j)
    r = cs.sphere_radius_m
    mj = ET.Element("mujoco", model=f"{path.stem}_planar")
    ET.SubElement(mj, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    ET.SubElement(
        mj,
        "option",
        timestep=_fmt([cs.timestep_s]),
        integrator=cs.integrator,
        cone="elliptic",
        gravity=_fmt((0.0, 0.0, -gravity_mps2)),
    )
    world = ET.SubElement(mj, "worldbody")
    ET.SubElement(
        world,
        "geom",
        name="ground",
        type="plane",
        size="0 0 1",
        pos=_fmt((0.0, 0.0, -r)),
        contype="0",
        conaffinity="1",
        condim="3",
        friction=_fmt((cs.friction_coefficient, 0.0, 0.0)),
        solref=_fmt(cs.solref),
    )
    sites: set[str] = set()

    def add_body(parent_el: ET.Element, name: str, joint: _Joint | None) -> None:
        body = ET.SubElement(parent_el, "body", name=name)
        if joint is None:  # the root: a planar joint at the link origin
            for jn, kind, axis in (
                (ROOT_JOINTS[0], "slide", "1 0 0"),
                (ROOT_JOINTS[1], "slide", "0 0 1"),
                (ROOT_JOINTS[2], "hinge", "0 1 0"),
            ):
                ET.SubElement(body, "joint", name=jn, type=kind, axis=axis, limited="false")
        else:
            body.set("pos", _fmt(joint.xyz))
            body.set("quat", _quat(joint.rotation))
            if joint.kind == "revolute":
                norm = float(np.linalg.norm(joint.axis))
                if norm == 0.0:
                    raise ModelError(f"joint '{joint.name}' has a zero axis", str(path))
                attrs = {
                    "name": joint.name,
                    "type": "hinge",
                    "axis": _fmt(joint.axis / norm),
                    "armature": _fmt([arm.get(joint.name, 0.0)]),
                }
                if joint.limits_rad is not None:
                    attrs["range"] = _fmt(joint.limits_rad)
                    attrs["limited"] = "true"
                ET.SubElement(body, "joint", **attrs)
        inertial = links[name]
        if inertial is not None and inertial.mass_kg > 0:
            inertia = inertial.inertia_kg_m2
            ET.SubElement(
                body,
                "inertial",
                pos=_fmt(inertial.com_m),
                mass=_fmt([inertial.mass_kg]),
                fullinertia=_fmt(inertia[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]),
            )
        for cj in by_parent.get(name, []):
            massless = links[cj.child] is None or links[cj.child].mass_kg <= 0
            if cj.kind == "fixed" and massless:
                if cj.child in by_parent:
                    raise ModelError(
                        f"massless frame '{cj.child}' carries further links", str(path)
                    )
                ET.SubElement(
                    body, "site", name=cj.child, pos=_fmt(cj.xyz), quat=_quat(cj.rotation)
                )
                sites.add(cj.child)
                if cj.child in CONTACT_SITES:
                    ET.SubElement(
                        body,
                        "geom",
                        name=f"{cj.child}_sphere",
                        type="sphere",
                        size=_fmt([r]),
                        pos=_fmt(cj.xyz),
                        contype="1",
                        conaffinity="0",
                        condim="3",
                        friction=_fmt((cs.friction_coefficient, 0.0, 0.0)),
                        solref=_fmt(cs.solref),
                    )
            else:
                add_body(body, cj.child, cj)

    add_body(world, roots[0], None)
    missing = [f for f in REQUIRED_FRAMES if f not in sites and f not in links]
    if missing:
        raise ModelError(f"frames {missing} missing (fixed-joint frame links)", str(path))
    names = {j.name for j in joints if j.kind == "revolute"}
    if names != set(ACTUATED_JOINTS):
        raise ModelError(
            f"expected revolute joints {ACTUATED_JOINTS}, found {sorted(names)}", str(path)
        )
    tendon = ET.SubElement(mj, "tendon")
    spatial = ET.SubElement(tendon, "spatial", name=LINK_TENDON)
    ET.SubElement(spatial, "site", site="insertion_B")
    ET.SubElement(spatial, "site", site="insertion_C")
    ET.indent(mj, space="  ")
    return ET.tostring(mj, encoding="unicode") + "\n"


def load_mjcf(
    urdf_path: str | Path,
    armature_kg_m2: Mapping[str, float] | None = None,
    contact: ContactSettings | None = None,
    gravity_mps2: float = 9.81,
):
    """Compile :func:`build_mjcf` into a ``mujoco.MjModel``.

    Raises:
        MissingExtraError: MuJoCo is not installed.
        ModelError: the URDF cannot be represented, or MuJoCo's compiler rejects the model
            (e.g. a moving body without mass); the message names the URDF.
    """
    mujoco = import_mujoco()
    text = build_mjcf(urdf_path, armature_kg_m2, contact, gravity_mps2)
    try:
        model = mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:
        raise ModelError(f"MuJoCo cannot represent this model ({exc})", str(urdf_path)) from exc
    order = [model.joint(i).name for i in range(model.njnt)]
    if order != [*ROOT_JOINTS, *ACTUATED_JOINTS]:
        raise ModelError(f"joint order {order} is not root, ankle, knee, hip", str(urdf_path))
    return model
