"""The subject's leg model: the URDF written once per process into the cache, one model per thread.

Pinocchio's ``Data`` objects hold the results of every algorithm call, so two threads must not
share one. :func:`human_leg` therefore keeps one :class:`~jumpctl.model.leg.LegModel` per
thread and subject (in thread-local storage, released with the thread), while the URDF text and
its file are built once per process (a sweep's thread pool or process pool each build their
own in-process state; the file is written atomically, so concurrent writers agree).
"""

from __future__ import annotations

import functools
import hashlib
import os
import threading
from pathlib import Path

from jumpctl.io.atomic import atomic_write_text
from jumpctl.model.human import HumanDescription, HumanSubject, build_human_urdf
from jumpctl.model.leg import LegModel

__all__ = ["human_cache_dir", "human_urdf", "human_leg"]

_LOCAL = threading.local()
_URDF_LOCK = threading.Lock()


def human_cache_dir() -> Path:
    """Where subject URDFs are written: ``$JUMPCTL_CACHE/human`` or ``~/.cache/jumpctl/human``."""
    env = os.environ.get("JUMPCTL_CACHE")
    return (Path(env) if env else Path.home() / ".cache" / "jumpctl") / "human"


@functools.lru_cache(maxsize=64)
def _urdf(subject: HumanSubject, cache_dir: Path) -> tuple[Path, str]:
    urdf = build_human_urdf(HumanDescription.from_subject(subject))
    text = urdf.write_xml_string()
    text = text.decode() if isinstance(text, bytes) else text
    # content-addressed: another process (another version of jumpctl, another anthropometry)
    # writing the same subject's URDF never changes the file this one reads
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    path = cache_dir / f"{urdf.robot.name}-{digest}.urdf"
    if not path.is_file() or path.read_text() != text:
        atomic_write_text(path, text)
    return path, text


def human_urdf(subject: HumanSubject) -> tuple[Path, str]:
    """The subject's URDF file in the cache and its text (built once per process)."""
    with _URDF_LOCK:
        path, text = _urdf(subject, human_cache_dir())
        if not path.is_file():  # removed since it was written
            atomic_write_text(path, text)
    return path, text


def human_leg(subject: HumanSubject) -> LegModel:
    """The subject's :class:`LegModel`, one per thread (Pinocchio data are not shared).

    The model carries the URDF text as ``urdf_text``.
    """
    legs = getattr(_LOCAL, "legs", None)
    if legs is None:
        legs = _LOCAL.legs = {}
    leg = legs.get(subject)
    if leg is None:
        path, text = human_urdf(subject)
        leg = LegModel(path)
        leg.urdf_text = text  # type: ignore[attr-defined]
        legs[subject] = leg
    return leg
