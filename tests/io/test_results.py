"""Result files: round trip, plain-numeric npz, and errors that name the file and the key."""

import json
import math
import zipfile

import numpy as np
import pytest

from jumpctl.exceptions import JumpctlError, ResultFileError
from jumpctl.io.results import (
    REQUIRED_ARRAYS,
    REQUIRED_SUMMARY_KEYS,
    load_result,
    to_jsonable,
    write_npz_atomic,
    write_result,
)

N = 7


def _arrays(rng):
    a = {k: rng.normal(size=(N, 2)) for k in REQUIRED_ARRAYS}
    a["q"] = rng.normal(size=(N, 6))
    a["tau"] = rng.normal(size=(N, 3))
    a["t"] = np.linspace(0.0, 0.6, N)
    a["v"] = rng.normal(size=(N, 6))
    a["phase"] = np.array([0, 0, 1, 1, 2, 2, 3], dtype=np.int64)
    a["link_force_N"] = np.abs(rng.normal(size=N)).astype(np.float32)
    a["saturated"] = rng.normal(size=(N, 3)) > 0
    return a


def _summary():
    s = {k: 1.0 for k in REQUIRED_SUMMARY_KEYS}
    s.update(
        model="biarticular_leg",
        link_enabled=np.bool_(True),
        jump_height_m=np.float64(0.123456789012345),
        activation_time_s=float("nan"),  # never activated: written as null
        max_abs_torque_Nm={"ankle": 1.5, "knee": 2.5, "hip": np.inf},
        positive_work_J={"ankle": np.float32(2.5), "knee": 0.0, "hip": 0.0},
        extra={"n": np.int64(3), "pair": (1, 2)},
    )
    return s


@pytest.fixture
def written(tmp_path, rng):
    arrays, summary = _arrays(rng), _summary()
    d = write_result(tmp_path / "run", summary, arrays)
    return d, summary, arrays


def test_round_trip_preserves_values_and_dtypes(written):
    d, summary, arrays = written
    s, got = load_result(d)
    assert set(got) == set(arrays)
    for k, a in arrays.items():
        assert got[k].dtype == a.dtype, k
        assert np.array_equal(got[k], a), k
    assert s["model"] == "biarticular_leg"
    assert s["link_enabled"] is True
    assert s["jump_height_m"] == 0.123456789012345  # full double precision, not rounded
    assert s["activation_time_s"] is None
    assert s["max_abs_torque_Nm"] == {"ankle": 1.5, "knee": 2.5, "hip": None}
    assert s["extra"] == {"n": 3, "pair": [1, 2]}
    assert sorted(p.name for p in d.iterdir()) == ["summary.json", "trajectory.npz"]


def test_files_are_plain_json_and_pickle_free_npz(written):
    d, _, arrays = written
    text = (d / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text  # strict JSON
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-standard constant {c}"))
    with np.load(d / "trajectory.npz", allow_pickle=False) as z:
        assert sorted(z.files) == sorted(arrays)
        for k in z.files:
            assert z[k].dtype != object


def test_object_arrays_are_refused_and_an_old_result_stays_intact(written):
    d, summary, arrays = written
    before = {p.name: p.read_bytes() for p in d.iterdir()}
    bad = dict(arrays, notes=np.array([{"a": 1}, None], dtype=object))
    with pytest.raises(ResultFileError, match="notes"):
        write_result(d, summary, bad)
    assert {p.name: p.read_bytes() for p in d.iterdir()} == before


def test_pickled_npz_is_not_loaded(written):
    d, _, arrays = written
    with open(d / "trajectory.npz", "wb") as fh:
        np.savez(fh, **arrays, evil=np.array([object()], dtype=object))
    with pytest.raises(ResultFileError, match="trajectory.npz"):
        load_result(d)


@pytest.mark.parametrize("cut", [0, 10, 100, -50])
def test_truncated_npz_is_named(written, cut):
    d, _, _ = written
    p = d / "trajectory.npz"
    data = p.read_bytes()
    p.write_bytes(data[:cut] if cut >= 0 else data[:cut])
    with pytest.raises(ResultFileError, match="trajectory.npz") as exc:
        load_result(d)
    assert exc.value.path == str(p)


def test_npz_with_a_corrupt_member_is_named(written):
    d, _, arrays = written
    p = d / "trajectory.npz"
    with zipfile.ZipFile(p, "w") as zf:
        zf.writestr("t.npy", b"\x93NUMPY garbage")
        for k in arrays:
            if k != "t":
                zf.writestr(f"{k}.npy", b"")
    with pytest.raises(ResultFileError, match="trajectory.npz"):
        load_result(d)


@pytest.mark.parametrize(
    "text, match",
    [
        ('{"model": "biarticular_leg", ', "corrupt JSON"),
        ("\xff\xfe", "corrupt JSON"),
        ("[1, 2, 3]", "not a JSON object"),
        ('{"model": "x"}', "lacks keys"),
    ],
)
def test_bad_summary_json_is_named(written, text, match):
    d, _, _ = written
    (d / "summary.json").write_bytes(text.encode("latin-1"))
    with pytest.raises(ResultFileError, match=match) as exc:
        load_result(d)
    assert str(d / "summary.json") in str(exc.value)


def test_missing_summary_key_is_named(written):
    d, summary, _ = written
    s = json.loads((d / "summary.json").read_text())
    del s["jump_height_m"]
    (d / "summary.json").write_text(json.dumps(s))
    with pytest.raises(ResultFileError, match="jump_height_m"):
        load_result(d)


def test_missing_or_mismatched_arrays_are_named(written):
    d, summary, arrays = written
    write_result(d, summary, {k: v for k, v in arrays.items() if k != "grf"})
    with pytest.raises(ResultFileError, match="grf"):
        load_result(d)
    write_result(d, summary, dict(arrays, tau=arrays["tau"][:-1]))
    with pytest.raises(ResultFileError, match=r"'tau' has shape \(6, 3\), expected \(7, 3\)"):
        load_result(d)


BAD_READBACK = [  # (what the file holds instead, the key the error must name)
    (lambda s, a: s.update(model=["biarticular_leg"]), "'model'"),
    (lambda s, a: s.update(mass_kg="heavy"), "'mass_kg'"),
    (lambda s, a: s.update(mass_kg=-1.0), "'mass_kg'"),
    (lambda s, a: s.update(link_enabled="yes"), "'link_enabled'"),
    (lambda s, a: s.update(max_abs_torque_Nm=3.0), "'max_abs_torque_Nm'"),
    (lambda s, a: a.update(t=np.float64(0.0)), "'t'"),
    (lambda s, a: a.update({k: v[:0] for k, v in a.items()}), "'t'"),
    (lambda s, a: a.update(q=a["q"][:, 0]), "'q'"),
    (lambda s, a: a.update(t=a["t"][::-1].copy()), "non-decreasing"),
    (lambda s, a: a.update(phase=np.array(["x"] * N)), "'phase'"),
]


@pytest.mark.parametrize("spoil, key", BAD_READBACK)
def test_result_of_wrong_types_or_shapes_is_refused_naming_file_and_key(tmp_path, rng, spoil, key):
    summary, arrays = _summary(), _arrays(rng)
    spoil(summary, arrays)
    d = write_result(tmp_path / "run", summary, arrays)
    with pytest.raises(ResultFileError, match=key) as info:
        load_result(d)
    assert ("summary.json" in str(info.value)) or ("trajectory.npz" in str(info.value))


def test_missing_files_and_directories(tmp_path, written):
    with pytest.raises(ResultFileError, match="not found"):
        load_result(tmp_path / "nope")
    d, _, _ = written
    (d / "trajectory.npz").unlink()
    with pytest.raises(ResultFileError, match="trajectory.npz"):
        load_result(d)
    assert issubclass(ResultFileError, JumpctlError)


def test_writes_leave_no_temporary_files(tmp_path, rng):
    d = tmp_path / "run"
    for _ in range(3):
        write_result(d, _summary(), _arrays(rng))
    p = write_npz_atomic(tmp_path / "sub" / "x.npz", {"a": np.arange(4)})
    with np.load(p, allow_pickle=False) as z:
        assert np.array_equal(z["a"], np.arange(4))
    leftovers = [q for q in tmp_path.rglob("*") if q.name.endswith(".tmp")]
    assert leftovers == []


def test_to_jsonable_gives_plain_python():
    out = to_jsonable(
        {1: np.float32(0.5), "b": [np.int32(2), np.bool_(False)], "c": -math.inf, "d": "s"}
    )
    assert out == {"1": 0.5, "b": [2, False], "c": None, "d": "s"}
    assert type(out["b"][0]) is int and type(out["b"][1]) is bool
    json.dumps(out, allow_nan=False)
