"""Compiled NLPs: CasADi's generated C, built with the system C compiler and cached on disk."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from jumpctl.exceptions import ModelError

__all__ = ["default_cache_dir", "cache_key", "compiled_library"]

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
