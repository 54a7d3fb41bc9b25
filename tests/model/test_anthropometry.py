import pytest

from jumpctl.exceptions import ParameterError
from jumpctl.model.anthropometry import DE_LEVA, four_segment_model, segment_parameters


@pytest.mark.parametrize("sex", ["male", "female"])
def test_mass_fractions_sum_to_one(sex):
    t = DE_LEVA[sex]
    total = (
        t["head"][0]
        + t["trunk"][0]
        + 2 * sum(t[s][0] for s in ("upper_arm", "forearm", "hand", "thigh", "shank", "foot"))
    )
    assert total == pytest.approx(1.0, abs=2e-4)


def test_chapter_mean_subject():
    body = four_segment_model(1.803, 77.1)
    assert sum(s.mass_kg for s in body.values()) == pytest.approx(77.1, rel=2e-4)
    # stature: ankle height + shank + thigh + hip to vertex = H
    assert body["shank"].length_m + body["thigh"].length_m + body[
        "trunk_head_arms"
    ].length_m == pytest.approx(1.803 * (1 - 0.039))
    hat = body["trunk_head_arms"]
    assert 0.25 < hat.com_from_proximal_m / hat.length_m < 0.5  # lumped COM in the lower trunk
    # parallel axes: the lumped inertia exceeds the sum of its parts about their own COMs
    seg = segment_parameters(1.803, 77.1)
    own = seg["trunk"].inertia_com_kg_m2 + seg["head"].inertia_com_kg_m2
    assert hat.inertia_com_kg_m2 > own
    # thigh COM of a 1.80 m man about 0.39 of 0.44 m from the hip, inertia ~0.15 kg m^2 each leg
    assert body["thigh"].com_from_proximal_m == pytest.approx(0.4095 * 0.245 * 1.803)
    assert 0.1 < body["thigh"].inertia_com_kg_m2 / 2 < 0.25


def test_implausible_subjects_rejected():
    with pytest.raises(ParameterError, match="height_m"):
        segment_parameters(18.03, 77.1)
    with pytest.raises(ParameterError, match="mass_kg"):
        segment_parameters(1.803, -5.0)
    with pytest.raises(ParameterError, match="sex"):
        segment_parameters(1.803, 77.1, "other")


@pytest.mark.parametrize("sex", ["male", "female"])
@pytest.mark.parametrize("stature_m", [1.60, 1.803, 1.95])
def test_standing_com_height_is_055_to_057_of_stature(sex, stature_m):
    """Whole-body COM standing ≈ 0.55–0.57 of stature (Winter 2009, Fig. 4.1 / Table 4.1)."""
    from jumpctl.model.anthropometry import standing_com_height_m

    assert 0.55 <= standing_com_height_m(stature_m, 70.0, sex) / stature_m <= 0.57


def test_trunk_and_head_measured_from_the_cervicale():
    """de Leva's trunk runs CERV-MIDH and his head VERT-CERV (Table 4): recompute the lumped
    body's COM from those landmarks, the arms hanging from the shoulder (Winter 0.818 H)."""
    from jumpctl.model.anthropometry import HEAD_FRACTION_OF_STATURE

    H, M = 1.803, 77.1
    t = DE_LEVA["male"]
    hip, vertex = 0.530 * H, H
    cerv = vertex - HEAD_FRACTION_OF_STATURE["male"] * H
    assert cerv > 0.818 * H + 0.03  # the cervicale is well above the shoulder
    parts = [
        (t["trunk"][0], cerv - t["trunk"][1] * (cerv - hip)),
        (t["head"][0], vertex - t["head"][1] * (vertex - cerv)),
    ]
    top = 0.818 * H
    for name, L in (("upper_arm", 0.186 * H), ("forearm", 0.146 * H), ("hand", 0.108 * H)):
        parts.append((2 * t[name][0], top - t[name][1] * L))
        top -= L
    com = sum(m * z for m, z in parts) / sum(m for m, _ in parts)
    hat = four_segment_model(H, M)["trunk_head_arms"]
    assert hat.com_from_proximal_m == pytest.approx(com - hip, abs=1e-9)


def test_inertia_uses_the_transverse_axis_radius():
    """de Leva's "transverse" column (flexion-extension axis), e.g. male thigh 0.329, trunk 0.306,
    foot 0.245, not the "sagittal" one (trunk 0.328, foot 0.257)."""
    seg = segment_parameters(1.803, 77.1)
    for name, r in (("trunk", 0.306), ("thigh", 0.329), ("shank", 0.249), ("foot", 0.245)):
        s = seg[name]
        assert s.inertia_com_kg_m2 == pytest.approx(s.mass_kg * (r * s.length_m) ** 2), name
