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
