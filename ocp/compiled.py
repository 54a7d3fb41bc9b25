"""Compiled NLPs: CasADi's generated C, built with the system C compiler and cached on disk."""

from __future__ import annotations

import contextlib
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import casadi as ca

from jumpctl.exceptions import ModelError

__all__ = ["default_cache_dir", "cache_key", "compiled_library", "native_functions"]

#: The sources whose text defines a programme's NLP (part of a compiled library's key).
_SOURCES = (
    "jump.py",
    "library.py",
    "phases.py",
    "rows.py",
    "structured.py",
    "symbolic.py",
    "transcription.py",
)


def default_cache_dir() -> Path:
    """Where compiled problems are kept: ``$JUMPCTL_CACHE`` or ``~/.cache/jumpctl``."""
    env = os.environ.get("JUMPCTL_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "jumpctl"


def cache_key(*parts: str) -> str:
    """A hash of ``parts``, the CasADi version and the programme's source files."""
    src = Path(__file__).parent
    h = hashlib.sha256()
    for part in (*parts, ca.__version__, *((src / f).read_text() for f in _SOURCES)):
        h.update(part.encode())
    return h.hexdigest()[:20]


def compiled_library(nlp: dict, derivatives: dict, opts: dict, lib: Path) -> Path:
    """Path of the compiled NLP ``lib``, generated and compiled unless it exists.

    Args:
        nlp: ``{"x", "f", "g"}``.
        derivatives: The assembled ``jac_g`` / ``hess_lag`` functions, which the library must
            export for IPOPT to use them.
        opts: The solver options (with the derivatives).
        lib: Where the shared library goes.

    Raises:
        ModelError: no C compiler on the PATH.
    """
    if lib.is_file():
        return lib
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise ModelError("compiled=True needs a C compiler (cc or gcc) on the PATH")
    lib.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        solver = ca.nlpsol("jump", "ipopt", nlp, opts)
        c_file = Path(tmp) / "jump_nlp.c"
        solver.generate_dependencies(c_file.name, {"with_header": False})
        shutil.move(c_file.name, c_file)
        cg = ca.CodeGenerator("jump_derivatives.c", {"with_header": False})
        for fn in derivatives.values():
            cg.add(fn)
        cg.generate(tmp + os.sep)
        out = Path(tmp) / "jump.so"
        subprocess.run(
            [cc, "-fPIC", "-shared", "-O1", str(c_file), str(Path(tmp) / "jump_derivatives.c")]
            + ["-o", str(out)],
            check=True,
            capture_output=True,
        )
        os.replace(out, lib)
    return lib


#: The compiler flags of the native libraries (part of their key). ``-O1``: the default
#: solve took 2 min 00 s (192 s CPU) against 2 min 20 s (219 s) at ``-O0``, whose libraries
#: build 3–5× faster (the robot's 22 functions: 17 s at ``-O0``, 53 s at ``-O1``, once per
#: machine and model); no FMA contraction, so every machine rounds alike.
NATIVE_FLAGS = ("-O1", "-ffp-contract=off", "-fPIC", "-shared")


def native_functions(
    groups: list[tuple[ca.Function, ...]], cache_dir: Path | None = None
) -> list[tuple[ca.Function, ...]] | None:
    """Each group of SX functions compiled to C in one cached shared library, loaded back.

    The pieces of a structured NLP (one collocation interval, its Jacobian and Hessian, ...)
    are evaluated by CasADi's virtual machine at every IPOPT iteration; compiled, the same
    algorithm runs about 4× faster and gives bitwise the same numbers (no FMA
    contraction). A library depends only on its functions, not on the mesh, so it is reused
    by every mesh round, every start and every later run: its key is a hash of the
    functions' serialised form (every number and operation), the CasADi version (which
    writes the C), :data:`NATIVE_FLAGS` and the platform.

    Args:
        groups: Tuples of CasADi Functions (each with a unique name within its group).
        cache_dir: Where the libraries go (default ``default_cache_dir() / "blocks"``).

    Returns:
        The loaded ``casadi.external`` functions, group by group, or None when the compiled
        path is off (``JUMPCTL_NO_COMPILE=1``), there is no C compiler, or a build fails
        (then with a warning): the caller keeps the interpreted functions.
    """
    from jumpctl.model import fast

    if not fast.enabled():
        return None
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        return None
    out_dir = cache_dir or default_cache_dir() / "blocks"
    # the machine too: a home directory shared by machines of different kinds
    tail = " ".join((ca.__version__, *NATIVE_FLAGS, sys.platform, platform.machine()))
    libs = []
    for fns in groups:
        h = hashlib.sha256(tail.encode())
        for fn in fns:
            h.update(fn.serialize().encode())
        libs.append(out_dir / f"blk_{h.hexdigest()[:24]}.so")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        if all(lib.is_file() for lib in libs):
            return _load_native(groups, libs)
        # one builder at a time (the multistart's workers start together on a cold cache):
        # the others wait, then find the shared functions built
        with _build_lock(out_dir / ".lock"), tempfile.TemporaryDirectory(dir=out_dir) as tmp:
            todo = []
            for fns, lib in zip(groups, libs, strict=True):
                if lib.is_file():
                    continue
                name = lib.stem + ".c"
                cg = ca.CodeGenerator(name, {"with_header": False})
                cg.add_include("math.h")
                for fn in fns:
                    cg.add(fn)
                cg.generate(tmp + os.sep)
                part = Path(tmp) / (lib.stem + ".so")
                cmd = [cc, *NATIVE_FLAGS, str(Path(tmp) / name), "-o", str(part), "-lm"]
                todo.append((cmd, part, lib))
            _compile_all(todo)
        return _load_native(groups, libs)
    except (OSError, RuntimeError) as exc:
        import warnings

        warnings.warn(
            f"jumpctl: the optimiser's functions are interpreted, not compiled "
            f"({type(exc).__name__}: {exc}); slower, the same numbers",
            RuntimeWarning,
            stacklevel=2,
        )
        return None


def _load_native(groups, libs) -> list[tuple[ca.Function, ...]]:
    return [
        tuple(ca.external(fn.name(), str(lib)) for fn in fns)
        for fns, lib in zip(groups, libs, strict=True)
    ]


@contextlib.contextmanager
def _build_lock(path: Path) -> Iterator[None]:
    """An exclusive advisory lock on ``path`` (none where ``fcntl`` does not exist)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: concurrent builders duplicate work, atomically
        yield
        return
    with path.open("a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _compile_all(todo: list[tuple[list[str], Path, Path]]) -> None:
    """Run the compiler commands, as many at once as there are cores; install each result.

    Raises:
        OSError: a compilation failed (the others are stopped).
    """
    width = max(1, os.cpu_count() or 1)
    running: list[tuple[subprocess.Popen, Path, Path]] = []
    pending = list(todo)
    try:
        while pending or running:
            while pending and len(running) < width:
                cmd, part, lib = pending.pop(0)
                running.append((subprocess.Popen(cmd, stderr=subprocess.PIPE), part, lib))
            proc, part, lib = running.pop(0)
            _, err = proc.communicate()
            if proc.returncode != 0:
                raise OSError(f"the C compiler failed: {err.decode(errors='replace')[-500:]}")
            os.replace(part, lib)  # atomic: a reader never sees half a library
    finally:
        for proc, _, _ in running:  # interrupted or failed: leave no compiler behind
            proc.kill()
            proc.wait()
