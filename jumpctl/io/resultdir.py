"""Result directories: one kind per directory, one writer at a time, never half-written.

A run writes its files into a staging directory beside the target (``.NAME.staging-*``) and
renames it into place as its last step — an atomic exchange where the kernel offers it
(``renameat2(RENAME_EXCHANGE)``, Linux ≥ 3.15), else two renames — so the target holds either
the previous result or the new one, never a mix, and a failed, interrupted or killed run
leaves the previous result untouched. An exclusive lock (``fcntl.flock``, on the run's own staging
directory, or on the target directory for a run that writes in place) refuses a second writer
while the first runs; staging directories left by a killed run (nobody holds their lock) are
removed by the next one. A directory that holds another
kind of result (or files that are no jumpctl result at all) is refused unless the caller
asks to replace it (``force``), and then it is replaced whole.

Resumable runs (sweeps) write in place: they take the lock and the kind check only
(:func:`claim`).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from jumpctl.exceptions import OutputError
from jumpctl.io.atomic import umask

__all__ = ["KINDS", "result_kind", "claim", "staged", "Staged"]

#: What each command writes: ``summary.json`` carries ``kind`` from jumpctl 0.2 on; older
#: results are recognised by their content (:func:`result_kind`).
KINDS = (
    "simulate",
    "solve",
    "land",
    "simulate-human",
    "human-model",
    "synth-session",
    "analyze",
    "analyze-batch",
    "sweep",
    "stiffness-study",
    "study",
)

_HIDDEN_PREFIXES = (".",)


def _visible(d: Path) -> list[Path]:
    return [p for p in d.iterdir() if not p.name.startswith(_HIDDEN_PREFIXES)]


def result_kind(d: str | Path) -> str | None:
    """The kind of result ``d`` holds: one of :data:`KINDS`, ``"foreign"``, or None (empty).

    ``"foreign"`` is a directory with files that no jumpctl command wrote.
    """
    d = Path(d)
    if not d.is_dir() or not _visible(d):
        return None
    names = {p.name for p in _visible(d)}
    summary = d / "summary.json"
    if summary.is_file():
        try:
            s = json.loads(summary.read_text())
        except (OSError, ValueError):
            return "foreign"
        if not isinstance(s, dict):
            return "foreign"
        if s.get("kind") in KINDS:
            return s["kind"]
        if "landing" in s:
            return "land"
        if "solver" in s and "multistart" in s:
            return "solve"
        if "measured_jump_height_m" in s:
            return "analyze"
        if s.get("model") == "human":
            return "simulate-human"
        if "jump_height_m" in s:
            return "simulate"
        return "foreign"
    if "sweep_spec.json" in names or "cases.csv" in names:
        return "sweep"
    if "human_model.json" in names:
        return "human-model"
    if {"plate.csv", "truth.json"} <= names:
        return "synth-session"
    return "foreign"


def _check_target(out: Path, kind: str, force: bool, flag: str) -> str | None:
    if str(out) in ("", "."):
        raise OutputError(str(out), f"{flag} must name a directory")
    if out.exists() and not out.is_dir():
        raise OutputError(str(out), f"exists and is not a directory (give {flag} a directory)")
    parent = out.parent
    for p in (parent, *parent.parents):
        if p.exists():
            if not p.is_dir():
                raise OutputError(str(out), f"{p} is a file, not a directory")
            if not os.access(p, os.W_OK | os.X_OK):
                raise OutputError(str(out), f"{p} is not writable")
            break
    have = result_kind(out)
    if have is not None and have != kind and not force:
        what = "files that are not a jumpctl result" if have == "foreign" else f"a {have} result"
        raise OutputError(
            str(out), f"holds {what}; choose another {flag} or add --force to replace it"
        )
    return have


_BUSY = "another jumpctl run is writing into it; wait for it to end"


def _try_lock(fd: int) -> bool:
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _check_others(out: Path, own: Path | None = None, probe_out: bool = True) -> None:
    """Refuse if another run holds ``out`` or one of its staging directories.

    A staging directory nobody holds belongs to a run that was killed (``kill -9``): it is
    removed.

    Raises:
        OutputError: another run is writing into ``out``.
    """
    if probe_out and out.is_dir():
        fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
        try:
            if not _try_lock(fd):
                raise OutputError(str(out), _BUSY)
        finally:
            os.close(fd)  # released at once: only a probe
    for p in out.parent.glob(f".{out.name}.staging-*"):
        if own is not None and p == own:
            continue
        try:
            fd = os.open(p, os.O_RDONLY | os.O_DIRECTORY)
        except OSError:
            continue
        try:
            if not _try_lock(fd):
                raise OutputError(str(out), _BUSY)
            shutil.rmtree(p, ignore_errors=True)  # a killed run's
        finally:
            os.close(fd)


@contextlib.contextmanager
def _lock(out: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on the directory ``out`` (created empty if missing).

    For runs that write in place (sweeps). No lock file: the directory itself is locked, and a
    directory this call created is removed again if it is still empty at the end.
    """
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    except OSError as exc:
        raise OutputError(str(out), exc.strerror or str(exc)) from exc
    try:
        if not _try_lock(fd):
            raise OutputError(str(out), _BUSY)
        _check_others(out, probe_out=False)  # staged writers hold their staging directories
        yield
    finally:
        os.close(fd)  # releases the lock
        if created:
            with contextlib.suppress(OSError):
                out.rmdir()  # only if empty


@contextlib.contextmanager
def claim(out: str | Path, kind: str, force: bool = False, flag: str = "--out") -> Iterator[Path]:
    """Hold ``out`` for an in-place (resumable) writer of ``kind``.

    Raises:
        OutputError: ``out`` cannot be written, holds another kind of result (without
            ``force``), or another writer holds it.
    """
    out = Path(out)
    have = _check_target(out, kind, force, flag)
    with _lock(out):
        if have is not None and have != kind:  # force: replace it whole
            for child in out.iterdir():
                if child.is_dir() and not child.is_symlink():
                    shutil.rmtree(child)
                else:
                    child.unlink()
        yield out


def _exchange(a: Path, b: Path) -> bool:
    """Atomically exchange two paths (Linux renameat2); False where not supported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    rc = fn(at_fdcwd, os.fsencode(str(a)), at_fdcwd, os.fsencode(str(b)), rename_exchange)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.EXDEV, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


@dataclass
class Staged:
    """A staging directory that becomes ``target`` on :meth:`commit`.

    Attributes:
        path: Where the run writes its files.
        target: The directory the user named.
        replaced: The kind of result the commit replaced (None: there was none).
    """

    path: Path
    target: Path
    replaced: str | None = None

    def abort(self) -> None:
        """Drop the staged files; ``target`` stays as it was."""
        shutil.rmtree(self.path, ignore_errors=True)

    def commit(self) -> None:
        """Put the staged files in place of ``target`` (the previous content is removed)."""
        os.chmod(self.path, 0o777 & ~umask())
        if self.target.exists():
            if _exchange(self.path, self.target):
                shutil.rmtree(self.path)  # now holds the previous result
                return
            old = Path(tempfile.mkdtemp(dir=self.target.parent, prefix=f".{self.target.name}.old-"))
            os.rmdir(old)
            os.rename(self.target, old)
            os.rename(self.path, self.target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(self.path, self.target)


@contextlib.contextmanager
def staged(
    out: str | Path, kind: str, force: bool = False, flag: str = "--out"
) -> Iterator[Staged]:
    """Check ``out``, lock it, and give a staging directory that replaces it on success.

    The staging directory is committed when the block ends normally (unless the block called
    :meth:`Staged.abort`); it is removed, and ``out`` left as it was, when the block raises
    (including ``KeyboardInterrupt``).

    Raises:
        OutputError: as :func:`claim`, or an OS error (full disk, permissions) while writing.
    """
    out = Path(out)
    have = _check_target(out, kind, force, flag)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        path = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.staging-"))
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    except OSError as exc:
        raise OutputError(str(out), exc.strerror or str(exc)) from exc
    # the run holds its own staging directory; others find it and are refused. Nothing is
    # created at ``out`` itself until the commit, so a killed run leaves no empty directory
    # there (its staging directory is removed by the next run).
    try:
        _try_lock(fd)
        _check_others(out, own=path)
        stage = Staged(path, out, have)
        yield stage
        if stage.path.exists():
            stage.commit()
    except OSError as exc:
        shutil.rmtree(path, ignore_errors=True)
        where = exc.filename or out
        raise OutputError(str(where), exc.strerror or str(exc)) from exc
    except BaseException:
        shutil.rmtree(path, ignore_errors=True)
        raise
    finally:
        os.close(fd)
