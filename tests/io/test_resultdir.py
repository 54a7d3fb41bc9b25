"""Result directories: one kind, one writer, never half-written (jumpctl.io.resultdir)."""

import json
import multiprocessing as mp
import os

import numpy as np
import pytest

from jumpctl.exceptions import OutputError
from jumpctl.io.resultdir import claim, result_kind, staged
from jumpctl.io.results import write_result


def _simulate_like(d, value=1.0):
    write_result(d, {"model": "biarticular_leg", "jump_height_m": value}, {"t": np.zeros(3)})


def test_staged_result_replaces_the_old_one_whole(tmp_path):
    out = tmp_path / "run"
    with staged(out, "simulate") as st:
        _simulate_like(st.path, 1.0)
        (st.path / "extra.txt").write_text("first run's extra file")
        assert not (out / "summary.json").exists()  # nothing visible before the commit
    assert json.loads((out / "summary.json").read_text())["jump_height_m"] == 1.0
    with staged(out, "simulate") as st:
        _simulate_like(st.path, 2.0)
        assert st.replaced == "simulate"
    assert json.loads((out / "summary.json").read_text())["jump_height_m"] == 2.0
    assert not (out / "extra.txt").exists()  # replaced whole, not mixed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no staging left


def test_a_failed_or_interrupted_run_leaves_the_old_result(tmp_path):
    out = tmp_path / "run"
    with staged(out, "simulate") as st:
        _simulate_like(st.path, 1.0)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    for exc in (RuntimeError("solver blew up"), KeyboardInterrupt()):
        with pytest.raises(type(exc)), staged(out, "simulate") as st:
            _simulate_like(st.path, 5.0)
            raise exc
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_a_new_directory_of_a_failed_run_is_not_left_behind(tmp_path):
    out = tmp_path / "a" / "b"
    with pytest.raises(RuntimeError), staged(out, "simulate"):
        raise RuntimeError("no")
    assert not out.exists()


def test_full_disk_while_writing_is_an_output_error_and_keeps_the_old_result(tmp_path, monkeypatch):
    out = tmp_path / "run"
    with staged(out, "simulate") as st:
        _simulate_like(st.path, 1.0)
    before = (out / "summary.json").read_bytes()

    def no_space(*a, **k):
        raise OSError(28, "No space left on device", "trajectory.npz")

    monkeypatch.setattr(np, "savez_compressed", no_space)
    with pytest.raises(OutputError, match="No space left"), staged(out, "simulate") as st:
        _simulate_like(st.path, 9.0)
    assert (out / "summary.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


@pytest.mark.parametrize(
    "setup, match",
    [
        ("file", "not a directory"),
        ("under_file", "is a file"),
        ("empty", "must name a directory"),
        ("other_kind", "holds a sweep result"),
        ("foreign", "not a jumpctl result"),
    ],
)
def test_bad_destinations_are_refused_before_anything_runs(tmp_path, setup, match):
    out = tmp_path / "out"
    if setup == "file":
        out.write_text("mine")
    elif setup == "under_file":
        (tmp_path / "f").write_text("mine")
        out = tmp_path / "f" / "out"
    elif setup == "empty":
        out = type(tmp_path)("")
    elif setup == "other_kind":
        out.mkdir()
        (out / "sweep_spec.json").write_text("{}")
        (out / "cases.csv").write_text("case_id\n")
    elif setup == "foreign":
        out.mkdir()
        (out / "thesis.tex").write_text("mine")
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    ran = []
    with pytest.raises(OutputError, match=match), staged(out, "simulate"):
        ran.append(True)
    assert not ran
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before


def test_force_replaces_another_kind_whole(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep_spec.json").write_text("{}")
    (out / "cases.csv").write_text("case_id\n")
    with staged(out, "simulate", force=True) as st:
        _simulate_like(st.path)
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "trajectory.npz"]
    assert result_kind(out) == "simulate"


def _hold(path, started, release):
    with claim(path, "sweep"):
        started.set()
        release.wait(30)


def test_a_second_writer_is_refused_while_the_first_runs(tmp_path):
    out = tmp_path / "sweep"
    ctx = mp.get_context("fork")
    started, release = ctx.Event(), ctx.Event()
    first = ctx.Process(target=_hold, args=(out, started, release))
    first.start()
    try:
        assert started.wait(30)
        with pytest.raises(OutputError, match="another jumpctl run"), claim(out, "sweep"):
            pass
        with pytest.raises(OutputError, match="another jumpctl run"), staged(out, "sweep"):
            pass
    finally:
        release.set()
        first.join(30)
    with claim(out, "sweep"):  # free again once the first has ended
        pass


def _hold_staging(path, started, release):
    import fcntl

    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    fcntl.flock(fd, fcntl.LOCK_EX)
    started.set()
    release.wait(30)
    os.close(fd)


def test_stale_staging_of_a_killed_run_is_removed_a_live_one_refuses(tmp_path):
    out = tmp_path / "run"
    stale = tmp_path / ".run.staging-killed"
    stale.mkdir()
    (stale / "summary.json").write_text("{}")
    with staged(out, "simulate") as st:
        _simulate_like(st.path)
    assert not stale.exists()
    live = tmp_path / ".run.staging-live"
    live.mkdir()
    ctx = mp.get_context("fork")
    started, release = ctx.Event(), ctx.Event()
    holder = ctx.Process(target=_hold_staging, args=(live, started, release))
    holder.start()
    try:
        assert started.wait(30)
        with pytest.raises(OutputError, match="another jumpctl run"), staged(out, "simulate"):
            pass
        with pytest.raises(OutputError, match="another jumpctl run"), claim(out, "simulate"):
            pass
        assert live.exists()
    finally:
        release.set()
        holder.join(30)


def test_a_killed_run_leaves_nothing_at_out(tmp_path):
    out = tmp_path / "new"
    ctx = mp.get_context("fork")

    def run_and_die():
        with staged(out, "simulate") as st:
            _simulate_like(st.path)
            os._exit(9)  # as kill -9: no cleanup at all

    p = ctx.Process(target=run_and_die)
    p.start()
    p.join(30)
    assert not out.exists()  # only a staging directory, which the next run removes
    with staged(out, "simulate") as st:
        _simulate_like(st.path)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["new"]


@pytest.mark.parametrize(
    "files, kind",
    [
        ({"summary.json": {"kind": "land"}}, "land"),
        ({"summary.json": {"landing": {}, "jump_height_m": 1}}, "land"),
        ({"summary.json": {"solver": {}, "multistart": []}}, "solve"),
        ({"summary.json": {"model": "human", "jump_height_m": 1}}, "simulate-human"),
        ({"summary.json": {"measured_jump_height_m": 1}}, "analyze"),
        ({"summary.json": {"model": "biarticular_leg", "jump_height_m": 1}}, "simulate"),
        ({"human_model.json": {}, "human.urdf": "<robot/>"}, "human-model"),
        ({"plate.csv": "t", "truth.json": {}}, "synth-session"),
        ({"notes.txt": "x"}, "foreign"),
        ({}, None),
    ],
)
def test_result_kind_of_results_written_before_kinds_were_recorded(tmp_path, files, kind):
    for name, content in files.items():
        text = content if isinstance(content, str) else json.dumps(content)
        (tmp_path / name).write_text(text)
    assert result_kind(tmp_path) == kind
