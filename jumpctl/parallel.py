"""Worker processes that die with their parent and leave Ctrl-C to it.

``concurrent.futures.ProcessPoolExecutor`` workers outlive a parent killed with ``kill -9``
(a sweep's idle forever, a solve's keep burning CPU), and on Ctrl-C every worker prints its own
``KeyboardInterrupt`` traceback. The pool made here gives each worker, as it starts:

* ``PR_SET_PDEATHSIG = SIGKILL`` (Linux): the kernel kills the worker when its parent dies;
* ``SIGINT`` ignored: the parent alone handles Ctrl-C and shuts the pool down
  (``cancel_futures=True``), so the user sees one line.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import os
import signal
import sys

__all__ = ["process_pool", "stop_pool"]

_PR_SET_PDEATHSIG = 1


def _worker_init(parent_pid: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl
            pass
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


def process_pool(max_workers: int) -> cf.ProcessPoolExecutor:
    """A process pool of ``max_workers`` workers that die with this process.

    Submit from the thread that lives as long as the pool (the kernel's parent-death signal
    follows the thread that started the worker).
    """
    return cf.ProcessPoolExecutor(
        max_workers=max_workers, initializer=_worker_init, initargs=(os.getpid(),)
    )


def stop_pool(executor: cf.Executor) -> None:
    """Stop an executor now: cancel its queued tasks and, for a process pool, kill its workers.

    ``shutdown(cancel_futures=True)`` alone lets the running tasks finish, and the interpreter
    waits for them at exit: Ctrl-C on ``jumpctl solve`` took 164-281 s to return while the
    starts ran on. The workers hold no result the parent needs (they write nothing), so they
    are killed (SIGKILL) and reaped before this returns.
    """
    procs = list((getattr(executor, "_processes", None) or {}).values())
    executor.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        try:
            proc.kill()
        except (OSError, ValueError):  # already gone
            pass
    for proc in procs:
        proc.join(timeout=2.0)
