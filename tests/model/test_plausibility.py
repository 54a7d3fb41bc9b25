"""A URDF the leg model cannot mean is refused when loaded, naming the file and the element."""

import re

import pytest

from jumpctl.exceptions import ModelError
from jumpctl.model.description import default_urdf_path
from jumpctl.model.leg import LegModel

URDF = default_urdf_path().read_text()


def _link_block(name: str) -> tuple[int, int]:
    start = URDF.index(f'<link name="{name}">')
    return start, URDF.index("</link>", start)


def _edit_link(name: str, old: str, new: str) -> str:
    a, b = _link_block(name)
    block = URDF[a:b]
    assert re.search(old, block), (name, old)
    return URDF[:a] + re.sub(old, new, block, count=1) + URDF[b:]


def _edit_joint(name: str, old: str, new: str) -> str:
    a = URDF.index(f'<joint name="{name}"')
    b = URDF.index("</joint>", a)
    block = URDF[a:b]
    assert re.search(old, block), (name, old)
    return URDF[:a] + re.sub(old, new, block, count=1) + URDF[b:]


CASES = [
    ("nan trunk mass", _edit_link("trunk", r'<mass value="[^"]*"', '<mass value="nan"'),
     r"link 'trunk' <mass>: value='nan' is not finite"),
    ("zero shank mass", _edit_link("shank", r'<mass value="[^"]*"', '<mass value="0"'),
     r"link 'shank' <mass>: value=0 must be > 0"),
    ("trunk without inertia", _edit_link("trunk", r'ixx="[^"]*"(.*)iyy="[^"]*"(.*)izz="[^"]*"',
     r'ixx="0"\1iyy="0"\2izz="0"'), r"link 'trunk' <inertia>"),
    ("impossible inertia", _edit_link("thigh", r'izz="[^"]*"', 'izz="1.0"'),
     r"link 'thigh' <inertia>: principal moments"),
    ("prismatic knee", _edit_joint("knee", r'type="revolute"', 'type="prismatic"'),
     r"joint 'knee': type='prismatic' must be 'revolute'"),
    ("inverted hip limits", _edit_joint("hip", r'lower="([^"]*)" upper="([^"]*)"',
     r'lower="\2" upper="\1"'), r"joint 'hip' <limit>: lower=.* must be below upper"),
    ("ankle about x", _edit_joint("ankle", r'<axis xyz="[^"]*"', '<axis xyz="1 0 0"'),
     r"joint 'ankle' <axis>"),
    ("hip without limit", _edit_joint("hip", r"<limit [^>]*/>", ""),
     r"joint 'hip': <limit> missing"),
    ("malformed", URDF[: len(URDF) // 2], r"malformed XML"),
]  # fmt: skip


@pytest.mark.parametrize("text, message", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_implausible_urdf_is_refused_naming_file_and_element(tmp_path, text, message):
    path = tmp_path / "leg.urdf"
    path.write_text(text)
    with pytest.raises(ModelError, match=message) as info:
        LegModel(path)
    assert str(path) in str(info.value)


def test_the_shipped_urdf_is_plausible():
    leg = LegModel()
    assert leg.mass_kg == pytest.approx(4.426, abs=0.01)
