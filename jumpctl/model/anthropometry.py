"""Segment inertial parameters of a subject from stature, body mass and sex (for §2 of the chapter).

Sources:

* **Mass fractions, centre-of-mass positions and transverse-axis radii of gyration**: Zatsiorsky &
  Seluyanov's data as adjusted to joint centres by de Leva (1996), "Adjustments to
  Zatsiorsky-Seluyanov's segment inertia parameters", J. Biomech. 29:1223–1230, Table 4 (the
  same values as the public dataset BMClab/BMC ``data/BSP{male,female}_ZdeLeva.txt``). Segment
  endpoints: head VERT–CERV, trunk CERV–MIDH, upper arm SJC–EJC, forearm EJC–WJC, hand WJC–MET3,
  thigh HJC–KJC, shank KJC–LMAL, foot HEEL–TTIP; positions are fractions of the segment length
  from the first endpoint. The head length VERT–CERV is de Leva's (Table 4) fraction of
  stature; the trunk runs from the hip to that cervicale (not to the shoulder: the cervicale
  lies 0.043 H above Winter's shoulder).
* **Segment lengths as fractions of stature H**: Drillis & Contini (1966) as given in Winter
  (2009), *Biomechanics and Motor Control of Human Movement*, 4th ed., Fig. 4.1: foot length
  0.152 H, ankle height 0.039 H, knee height 0.285 H, hip height 0.530 H, shoulder height
  0.818 H, upper arm 0.186 H, forearm 0.146 H, hand 0.108 H.

The chapter's four-segment model joins both legs into one (masses and inertias doubled) and
lumps trunk, head and both arms into one rigid body. Here the arms hang along the trunk from
the shoulders (the subjects jumped with their hands on the hips; the arms' exact pose changes
that body's inertia by a few per cent). This module computes numbers only; the geometry of the
foot (ankle and toe positions) and the URDF belong to the human model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from jumpctl.exceptions import ParameterError

__all__ = [
    "DE_LEVA",
    "STATURE_FRACTIONS",
    "BodySegment",
    "segment_parameters",
    "four_segment_model",
    "segment_lengths",
    "standing_com_height_m",
    "HEAD_FRACTION_OF_STATURE",
]

#: de Leva (1996) Table 4: (mass fraction, COM from the first endpoint, radius of gyration
#: about the *transverse* axis through the COM — the column de Leva heads "transverse"; the
#: flexion–extension axis of a sagittal-plane model), the last two as fractions of the
#: segment length. Endpoints: head VERT–CERV, trunk CERV–MIDH, upper arm SJC–EJC, forearm
#: EJC–WJC, hand WJC–MET3, thigh HJC–KJC, shank KJC–LMAL, foot HEEL–TTIP.
DE_LEVA: dict[str, dict[str, tuple[float, float, float]]] = {
    "male": {
        "head": (0.0694, 0.5002, 0.315),
        "trunk": (0.4346, 0.5138, 0.306),
        "upper_arm": (0.0271, 0.5772, 0.269),
        "forearm": (0.0162, 0.4574, 0.265),
        "hand": (0.0061, 0.7900, 0.513),
        "thigh": (0.1416, 0.4095, 0.329),
        "shank": (0.0433, 0.4459, 0.249),
        "foot": (0.0137, 0.4415, 0.245),
    },
    "female": {
        "head": (0.0668, 0.4841, 0.295),
        "trunk": (0.4257, 0.4964, 0.292),
        "upper_arm": (0.0255, 0.5754, 0.260),
        "forearm": (0.0138, 0.4559, 0.257),
        "hand": (0.0056, 0.7474, 0.454),
        "thigh": (0.1478, 0.3612, 0.364),
        "shank": (0.0481, 0.4416, 0.267),
        "foot": (0.0129, 0.4014, 0.279),
    },
}

#: de Leva (1996) Table 4: head length VERT–CERV (vertex to cervicale) as a fraction of the
#: sample's mean stature (males 242.9 mm of 1741 mm, females 243.7 mm of 1735 mm). The
#: cervicale, from which the trunk's and the head's fractions are measured, lies this far
#: below the vertex; the shoulder joint, from which the arms hang, lies lower (Winter).
HEAD_FRACTION_OF_STATURE = {"male": 242.9 / 1741.0, "female": 243.7 / 1735.0}

#: Winter (2009) Fig. 4.1 (Drillis & Contini 1966): heights and lengths as fractions of stature.
STATURE_FRACTIONS = {
    "foot_length": 0.152,
    "ankle_height": 0.039,
    "knee_height": 0.285,
    "hip_height": 0.530,
    "shoulder_height": 0.818,
    "upper_arm": 0.186,
    "forearm": 0.146,
    "hand": 0.108,
}


@dataclass(frozen=True)
class BodySegment:
    """Inertial parameters of one segment in the sagittal plane.

    Attributes:
        name: Segment name.
        mass_kg: Mass [kg].
        length_m: Length between its endpoints [m].
        com_from_proximal_m: COM distance from the first (proximal) endpoint [m].
        inertia_com_kg_m2: Moment of inertia about the transverse axis through the COM [kg·m²].
    """

    name: str
    mass_kg: float
    length_m: float
    com_from_proximal_m: float
    inertia_com_kg_m2: float


def _check(stature_m: float, mass_kg: float, sex: str) -> None:
    if not (
        isinstance(stature_m, (int, float)) and math.isfinite(stature_m) and 1.0 <= stature_m <= 2.5
    ):
        raise ParameterError("height_m", stature_m, "must be a stature between 1.0 and 2.5 m")
    if not (isinstance(mass_kg, (int, float)) and math.isfinite(mass_kg) and 20 <= mass_kg <= 250):
        raise ParameterError("mass_kg", mass_kg, "must be a body mass between 20 and 250 kg")
    if sex not in DE_LEVA:
        raise ParameterError("sex", sex, f"must be one of {sorted(DE_LEVA)}")


def segment_lengths(stature_m: float, sex: str = "male") -> dict[str, float]:
    """Segment lengths [m] between de Leva's endpoints, from stature.

    Legs and arms from Winter Fig. 4.1; the head VERT–CERV from de Leva's Table 4
    (:data:`HEAD_FRACTION_OF_STATURE`); the trunk CERV–MIDH from the hip (Winter) up to that
    cervicale, so that ankle height + shank + thigh + trunk + head = stature.
    """
    f = STATURE_FRACTIONS
    h = stature_m
    head = HEAD_FRACTION_OF_STATURE[sex] * h
    return {
        "foot": f["foot_length"] * h,
        "shank": (f["knee_height"] - f["ankle_height"]) * h,
        "thigh": (f["hip_height"] - f["knee_height"]) * h,
        "trunk": (1.0 - f["hip_height"]) * h - head,
        "head": head,
        "upper_arm": f["upper_arm"] * h,
        "forearm": f["forearm"] * h,
        "hand": f["hand"] * h,
    }


def segment_parameters(
    stature_m: float, mass_kg: float, sex: str = "male"
) -> dict[str, BodySegment]:
    """The eight segments of de Leva (one side for the limbs) scaled to a subject.

    Raises:
        ParameterError: implausible stature or mass, or unknown sex.
    """
    _check(stature_m, mass_kg, sex)
    lengths = segment_lengths(stature_m, sex)
    out = {}
    for name, (mf, cf, rf) in DE_LEVA[sex].items():
        L = lengths[name]
        m = mf * mass_kg
        out[name] = BodySegment(name, m, L, cf * L, m * (rf * L) ** 2)
    return out


def four_segment_model(
    stature_m: float, mass_kg: float, sex: str = "male"
) -> dict[str, BodySegment]:
    """The chapter's foot, shank, thigh (both legs joined) and trunk+head+arms body.

    For the lumped body the proximal endpoint is the hip, the length runs to the vertex, and the
    arms hang along the trunk from the shoulder. Its inertia about its COM follows from the
    parallel-axis theorem.
    """
    seg = segment_parameters(stature_m, mass_kg, sex)
    legs = {}
    for name in ("foot", "shank", "thigh"):
        s = seg[name]
        legs[name] = BodySegment(
            name, 2 * s.mass_kg, s.length_m, s.com_from_proximal_m, 2 * s.inertia_com_kg_m2
        )
    trunk_len = seg["trunk"].length_m
    # positions along the body axis measured up from the hip [m]
    parts = [
        (
            seg["trunk"].mass_kg,
            trunk_len - seg["trunk"].com_from_proximal_m,
            seg["trunk"].inertia_com_kg_m2,
        ),  # de Leva's trunk runs CERV (top) -> MIDH
        (
            seg["head"].mass_kg,
            trunk_len + seg["head"].length_m - seg["head"].com_from_proximal_m,
            seg["head"].inertia_com_kg_m2,
        ),  # head runs VERT (top) -> CERV
    ]
    shoulder = (STATURE_FRACTIONS["shoulder_height"] - STATURE_FRACTIONS["hip_height"]) * stature_m
    top = shoulder
    for name in ("upper_arm", "forearm", "hand"):  # hanging down from the shoulder
        s = seg[name]
        parts.append((2 * s.mass_kg, top - s.com_from_proximal_m, 2 * s.inertia_com_kg_m2))
        top -= s.length_m
    m = sum(p[0] for p in parts)
    c = sum(p[0] * p[1] for p in parts) / m
    inertia = sum(p[2] + p[0] * (p[1] - c) ** 2 for p in parts)
    hat = BodySegment("trunk_head_arms", m, trunk_len + seg["head"].length_m, c, inertia)
    return {**legs, "trunk_head_arms": hat}


def standing_com_height_m(stature_m: float, mass_kg: float, sex: str = "male") -> float:
    """Whole-body COM height [m] standing upright, foot flat (the check of the tables).

    The foot's COM at half the ankle height; shank, thigh and the trunk+head+arms body stacked
    vertically on the ankle (:func:`four_segment_model`).
    """
    body = four_segment_model(stature_m, mass_kg, sex)
    ankle = STATURE_FRACTIONS["ankle_height"] * stature_m
    foot, shank, thigh, hat = (body[k] for k in ("foot", "shank", "thigh", "trunk_head_arms"))
    knee = ankle + shank.length_m
    hip = knee + thigh.length_m
    heights = (
        (foot.mass_kg, 0.5 * ankle),
        (shank.mass_kg, knee - shank.com_from_proximal_m),
        (thigh.mass_kg, hip - thigh.com_from_proximal_m),
        (hat.mass_kg, hip + hat.com_from_proximal_m),
    )
    return sum(m * z for m, z in heights) / sum(m for m, _ in heights)
