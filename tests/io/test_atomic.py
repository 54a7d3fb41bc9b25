"""Atomic writes: the target holds the old or the new content, never a part, and no temp file."""

from pathlib import Path

import pytest

from jumpctl.io.atomic import atomic_write, atomic_write_bytes, atomic_write_text


def _leftovers(d: Path) -> list[Path]:
    return [p for p in d.iterdir() if p.name.endswith(".tmp")]


def test_text_and_bytes_round_trip_and_parents_are_created(tmp_path):
    p = atomic_write_text(tmp_path / "a" / "b" / "x.txt", "héllo\n")
    assert p == tmp_path / "a" / "b" / "x.txt"
    assert p.read_text() == "héllo\n"
    q = atomic_write_bytes(tmp_path / "y.bin", bytes(range(256)))
    assert q.read_bytes() == bytes(range(256))
    assert _leftovers(tmp_path) == [] and _leftovers(p.parent) == []


def test_overwrite_replaces_the_whole_file(tmp_path):
    p = tmp_path / "x.txt"
    atomic_write_text(p, "a much longer first version\n")
    atomic_write_text(p, "short\n")
    assert p.read_text() == "short\n"  # no tail of the old content


def test_target_keeps_the_old_content_while_the_writer_runs(tmp_path):
    p = tmp_path / "x.txt"
    p.write_text("old")
    seen = []

    def writer(tmp: str) -> None:
        Path(tmp).write_text("new, half")
        seen.append(p.read_text())  # a reader during the write
        assert Path(tmp).parent == p.parent  # same directory: the rename is atomic
        Path(tmp).write_text("new")

    atomic_write(p, writer)
    assert seen == ["old"]
    assert p.read_text() == "new"
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("exc", [RuntimeError("disk full"), KeyboardInterrupt()])
def test_failing_writer_leaves_old_file_and_no_temp_file(tmp_path, exc):
    p = tmp_path / "x.txt"
    p.write_text("old")

    def writer(tmp: str) -> None:
        Path(tmp).write_text("partial")
        raise exc

    with pytest.raises(type(exc)):
        atomic_write(p, writer)
    assert p.read_text() == "old"
    assert sorted(q.name for q in tmp_path.iterdir()) == ["x.txt"]


def test_failing_writer_creates_nothing_when_there_was_nothing(tmp_path):
    def writer(tmp: str) -> None:
        raise ValueError("boom")

    with pytest.raises(ValueError, match="boom"):
        atomic_write(tmp_path / "new.txt", writer)
    assert list(tmp_path.iterdir()) == []
