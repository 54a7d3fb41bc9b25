"""Pinocchio models of the leg and the three contact models derived from one URDF.

The URDF describes the open chain foot → shank → thigh → trunk with the foot frame at the toe.
From it, :class:`LegModel` builds three Pinocchio models that differ only in how the foot is
attached to the world (§3.2, Table 2 of the chapter):

=============  ===================================================  ====  ======================
contact        root joint                                           nq    coordinates
=============  ===================================================  ====  ======================
``FLAT_FOOT``  fixed base (foot flat on the ground)                 3     ankle, knee, hip
``TOE_PIVOT``  revolute y at the toe (passive hinge; chapter's      4     pitch, ankle, knee, hip
               4-DOF ground model)
``FLIGHT``     composite: prismatic x, prismatic z, revolute y at   6     toe x, toe z, pitch,
               the toe (chapter's 6-DOF air model)                        ankle, knee, hip
=============  ===================================================  ====  ======================

In the stance models the toe sits at the world origin; the simulation carries the toe position
separately (dynamics are invariant to a translation). :meth:`LegModel.to_air` and
:meth:`LegModel.from_air` map states between models so q and q̇ stay continuous (§3.3.2).
"""

from __future__ import annotations

import enum
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from jumpctl.exceptions import ModelError, ParameterError
from jumpctl.model.description import default_urdf_path

__all__ = ["Contact", "LegModel", "ACTUATED_JOINTS", "REQUIRED_FRAMES", "check_urdf"]

ACTUATED_JOINTS: tuple[str, ...] = ("ankle", "knee", "hip")
REQUIRED_FRAMES: tuple[str, ...] = ("toe", "heel", "insertion_B", "insertion_C", "trunk")


class Contact(enum.IntEnum):
    """Contact model, also used as the phase code in ``trajectory.npz``.

    ``LANDED`` marks the post-impact sample that ends a run.
    """

    FLAT_FOOT = 0
    TOE_PIVOT = 1
    FLIGHT = 2
    LANDED = 3


_N_BASE = {Contact.FLAT_FOOT: 0, Contact.TOE_PIVOT: 1, Contact.FLIGHT: 3}


@dataclass(frozen=True)
class _Frames:
    toe: int
    heel: int
    insertion_b: int
    insertion_c: int
    trunk: int
    ankle: int
    knee: int
    hip: int


def _root_joint(contact: Contact):
    if contact == Contact.TOE_PIVOT:
        return pin.JointModelRY()
    if contact == Contact.FLIGHT:
        comp = pin.JointModelComposite()
        comp.addJoint(pin.JointModelPX())
        comp.addJoint(pin.JointModelPZ())
        comp.addJoint(pin.JointModelRY())
        return comp
    return None


def _number(el, attr: str, path: Path, where: str) -> float:
    text = el.get(attr)
    try:
        x = float(text)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: {attr}={text!r} is not a number", str(path)) from None
    if not math.isfinite(x):
        raise ModelError(f"{where}: {attr}={text!r} is not finite", str(path))
    return x


def check_urdf(path: Path) -> None:
    """Refuse a URDF this model cannot mean: named by file, element and attribute.

    Every ``<inertial>``: a finite mass > 0 and a finite inertia tensor that is positive
    definite and satisfies the triangle inequalities of a rigid body. Each actuated joint
    (ankle, knee, hip): ``type="revolute"``, its axis along ±y (the sagittal plane), finite
    limits with lower < upper. (Whether the chain and its frames are there is checked when
    Pinocchio has read the file.)

    Raises:
        ModelError: the first implausible element.
    """
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ModelError(f"malformed XML ({exc})", str(path)) from exc
    for link in root.iter("link"):
        name = link.get("name", "?")
        inertial = link.find("inertial")
        if inertial is None:
            continue
        where = f"link '{name}'"
        mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
        if mass_el is None or inertia_el is None:
            raise ModelError(f"{where}: <inertial> needs <mass> and <inertia>", str(path))
        m = _number(mass_el, "value", path, f"{where} <mass>")
        if m <= 0:
            raise ModelError(f"{where} <mass>: value={m:g} must be > 0 [kg]", str(path))
        c = {k: _number(inertia_el, k, path, f"{where} <inertia>") for k in _INERTIA_KEYS}
        inertia = np.array(
            [
                [c["ixx"], c["ixy"], c["ixz"]],
                [c["ixy"], c["iyy"], c["iyz"]],
                [c["ixz"], c["iyz"], c["izz"]],
            ]
        )
        ev = np.linalg.eigvalsh(inertia)
        if ev[0] <= 0 or ev[2] > ev[0] + ev[1] + 1e-12 * ev[2]:
            raise ModelError(
                f"{where} <inertia>: principal moments {ev.round(9).tolist()} kg m^2 are not "
                "those of a rigid body (each > 0, none above the sum of the other two)",
                str(path),
            )
    joints = {j.get("name"): j for j in root.iter("joint")}
    for name in ACTUATED_JOINTS:
        j = joints.get(name)
        if j is None:
            raise ModelError(f"joint '{name}' missing", str(path))
        where = f"joint '{name}'"
        if j.get("type") != "revolute":
            raise ModelError(
                f"{where}: type={j.get('type')!r} must be 'revolute' (with limits)", str(path)
            )
        axis = j.find("axis")
        text = axis.get("xyz", "1 0 0") if axis is not None else "1 0 0"  # URDF's default
        try:
            xyz = np.array([float(x) for x in text.split()])
        except ValueError:
            xyz = np.zeros(0)
        norm = float(np.linalg.norm(xyz)) if xyz.shape == (3,) else 0.0
        if norm == 0.0 or not np.allclose(np.abs(xyz) / norm, [0.0, 1.0, 0.0]):
            raise ModelError(f"{where} <axis>: xyz={text!r} must be along +-y", str(path))
        lim = j.find("limit")
        if lim is None:
            raise ModelError(f"{where}: <limit> missing", str(path))
        lo = _number(lim, "lower", path, f"{where} <limit>")
        hi = _number(lim, "upper", path, f"{where} <limit>")
        if not lo < hi:
            raise ModelError(
                f"{where} <limit>: lower={lo:g} must be below upper={hi:g} [rad]", str(path)
            )


_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _load(urdf: Path, contact: Contact) -> pin.Model:
    root = _root_joint(contact)
    try:
        if root is None:
            return pin.buildModelFromUrdf(str(urdf))
        return pin.buildModelFromUrdf(str(urdf), root)
    except (RuntimeError, ValueError) as exc:  # pinocchio's parser errors
        raise ModelError(f"cannot parse URDF ({exc})", str(urdf)) from exc


class LegModel:
    """The leg's three contact models, built from one URDF.

    Args:
        urdf_path: URDF file; defaults to the shipped ``urdf/biarticular_leg.urdf``.
        armature_kg_m2: Reflected rotor inertia per joint name [kg·m²] (N² J_rotor), entered
            as Pinocchio's ``armature``. Joints not listed get none.

    Raises:
        ModelError: the file is missing or malformed, or a required joint or frame is absent.
    """

    def __init__(
        self,
        urdf_path: str | Path | None = None,
        armature_kg_m2: Mapping[str, float] | None = None,
    ) -> None:
        path = Path(urdf_path) if urdf_path is not None else default_urdf_path()
        if not path.is_file():
            raise ModelError("URDF file not found", str(path))
        check_urdf(path)
        self.urdf_path = path
        self.models: dict[Contact, pin.Model] = {}
        self.datas: dict[Contact, pin.Data] = {}
        self.frames: dict[Contact, _Frames] = {}
        armature = dict(armature_kg_m2 or {})
        for name, val in armature.items():
            if name not in ACTUATED_JOINTS:
                raise ParameterError(
                    "armature_kg_m2", name, f"joint must be one of {ACTUATED_JOINTS}"
                )
            if not (np.isfinite(val) and val >= 0):
                raise ParameterError(f"armature_kg_m2[{name}]", val, "must be finite and >= 0")
        for contact in (Contact.FLAT_FOOT, Contact.TOE_PIVOT, Contact.FLIGHT):
            model = _load(path, contact)
            for j in ACTUATED_JOINTS:
                if not model.existJointName(j):
                    raise ModelError(f"joint '{j}' missing", str(path))
                jid = model.getJointId(j)
                if model.joints[jid].nv != 1:
                    raise ModelError(f"joint '{j}' must be a 1-DOF revolute joint", str(path))
                model.armature[model.joints[jid].idx_v] = armature.get(j, 0.0)
            for f in REQUIRED_FRAMES:
                if not model.existFrame(f):
                    raise ModelError(f"frame '{f}' missing", str(path))
            expected_nq = _N_BASE[contact] + len(ACTUATED_JOINTS)
            if model.nq != expected_nq:
                raise ModelError(
                    f"expected a {len(ACTUATED_JOINTS)}-joint chain, got nq={model.nq} for "
                    f"{contact.name}",
                    str(path),
                )
            self.models[contact] = model
            self.datas[contact] = model.createData()
            self.frames[contact] = _Frames(
                *(model.getFrameId(n) for n in REQUIRED_FRAMES[:4]),
                model.getFrameId("trunk"),
                *(model.getFrameId(n) for n in ACTUATED_JOINTS),
            )
        flat = self.models[Contact.FLAT_FOOT]
        self.lower_limits_rad = flat.lowerPositionLimit.copy()
        self.upper_limits_rad = flat.upperPositionLimit.copy()
        self.speed_limits_rad_per_s = flat.velocityLimit.copy()
        air = self.models[Contact.FLIGHT]
        self.mass_kg = float(pin.computeTotalMass(air))
        self.gravity_mps2 = float(-air.gravity.linear[2])
        d = self.datas[Contact.FLIGHT]
        pin.framesForwardKinematics(air, d, np.zeros(6))
        self.heel_in_foot = d.oMf[self.frames[Contact.FLIGHT].heel].translation[[0, 2]].copy()
        self.standing_com_height_m = float(pin.centerOfMass(air, d, np.zeros(6))[2])
        # trunk pitch = row . q, the angular-y row of the trunk frame Jacobian (planar chain)
        self.trunk_pitch_row: dict[Contact, np.ndarray] = {}
        for c, m in self.models.items():
            dd = self.datas[c]
            q0 = pin.neutral(m)
            pin.computeJointJacobians(m, dd, q0)
            J = pin.getFrameJacobian(m, dd, self.frames[c].trunk, pin.LOCAL_WORLD_ALIGNED)
            self.trunk_pitch_row[c] = J[4].copy()

    # ------------------------------------------------------------------ coordinates
    @staticmethod
    def n_base(contact: Contact) -> int:
        """Number of unactuated root DOFs of a contact model (0, 1 or 3)."""
        return _N_BASE[Contact(contact)]

    def to_air(
        self, contact: Contact, q: np.ndarray, v: np.ndarray, toe_xz: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Map a state of ``contact`` to the 6-DOF air coordinates (toe x, toe z, pitch, joints)."""
        if contact == Contact.FLIGHT:
            return np.asarray(q, float).copy(), np.asarray(v, float).copy()
        nb = _N_BASE[contact]
        q6 = np.zeros(6)
        v6 = np.zeros(6)
        q6[:2] = toe_xz
        q6[3 - nb :] = q
        v6[3 - nb :] = v
        return q6, v6

    def from_air(
        self, contact: Contact, q6: np.ndarray, v6: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Map an air state to ``contact`` coordinates; returns (q, v, toe_xz).

        Velocities of the DOFs that the contact removes are dropped: call this only when they
        are zero (after an impact or while in stance).
        """
        if contact == Contact.FLIGHT:
            return q6.copy(), v6.copy(), q6[:2].copy()
        nb = _N_BASE[contact]
        return q6[3 - nb :].copy(), v6[3 - nb :].copy(), q6[:2].copy()

    def joint_angles(self, contact: Contact, q: np.ndarray) -> np.ndarray:
        """Actuated joint angles (ankle, knee, hip) [rad] of a state of ``contact``."""
        return np.asarray(q)[_N_BASE[contact] :]

    def trunk_pitch(self, contact: Contact, q: np.ndarray) -> float:
        """World pitch of the trunk [rad] (0 upright, positive leaning forward)."""
        return float(self.trunk_pitch_row[contact] @ q)
