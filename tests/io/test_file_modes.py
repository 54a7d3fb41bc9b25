"""Result files get the mode an ordinary open() gives them under the umask (not tempfile's 0600)."""

import os
import stat

import numpy as np
import pytest

from jumpctl.io.atomic import atomic_write_text, file_mode
from jumpctl.io.results import write_result


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_written_files_respect_the_umask(tmp_path, umask):
    old = os.umask(umask)
    try:
        ref = tmp_path / "reference.txt"
        ref.write_text("x")  # what open() gives
        expected = stat.S_IMODE(ref.stat().st_mode)
        assert file_mode() == expected
        atomic_write_text(tmp_path / "a.txt", "hello")
        write_result(tmp_path / "run", {"model": "m"}, {"t": np.zeros(3)})
    finally:
        os.umask(old)
    for f in (
        tmp_path / "a.txt",
        tmp_path / "run" / "summary.json",
        tmp_path / "run" / "trajectory.npz",
    ):
        assert stat.S_IMODE(f.stat().st_mode) == expected, f
    assert not list(tmp_path.rglob("*.tmp"))
