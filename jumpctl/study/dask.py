"""Sweeps on a Dask cluster: a ``concurrent.futures`` executor backed by ``dask.distributed``.

:func:`jumpctl.study.sweep.run_cases` takes any ``concurrent.futures``-style executor; this
module makes the Dask one that is tested (``tests/study/test_dask.py``: a
``distributed.LocalCluster`` of two worker processes, results equal to a serial run's, a worker
killed mid-sweep loses no case, progress bar and resumable ``cases.csv`` unchanged).

From the command line::

    jumpctl sweep --scheduler tcp://10.0.0.5:8786 --out runs/cohort
    # or, with the address in Dask's own setting:
    DASK_SCHEDULER_ADDRESS=tcp://10.0.0.5:8786 jumpctl sweep --executor jumpctl.study.dask:executor

Each case is one task (``pure=False``); a task whose worker dies is run again on another
worker by the scheduler (Dask's ``distributed.scheduler.allowed-failures``, 3 by default), and
a case that still fails is recomputed when the sweep is resumed. Every worker needs
``pip install 'jumpctl[dask]'`` of the same version as the client, and should run one thread
per process (``dask worker ADDRESS --nworkers N --nthreads 1``): the simulation is Python
that holds the GIL.

Dask is an optional dependency (the ``dask`` extra), imported only when an executor is made.
"""

from __future__ import annotations

import concurrent.futures as cf
from typing import Any

from jumpctl.exceptions import ParameterError

__all__ = ["DaskExecutor", "executor", "connect"]

#: Seconds to wait for the scheduler before giving up.
CONNECT_TIMEOUT_S = 10.0


def _distributed(flag: str):
    """Import ``dask.distributed``, or say which extra installs it (naming ``flag``)."""
    try:
        import distributed
    except ImportError as exc:
        raise ParameterError(
            flag,
            "dask",
            f"needs the optional extra jumpctl[dask] (pip install 'jumpctl[dask]'): {exc}",
        ) from exc
    return distributed


class DaskExecutor(cf.Executor):
    """A ``concurrent.futures`` executor whose tasks run on a Dask cluster.

    ``submit`` returns :class:`concurrent.futures.Future` objects (Dask's own
    ``ClientExecutor`` under the hood, tasks not hashed: ``pure=False``). ``shutdown`` cancels
    what has not finished (an interrupted sweep) and closes the client it opened.

    Args:
        client: A connected ``distributed.Client``.
        own_client: Close ``client`` at shutdown.
    """

    def __init__(self, client: Any, own_client: bool = True) -> None:
        self.client = client
        self._own = own_client
        self._inner = client.get_executor(pure=False)
        self._futures: list[cf.Future] = []

    def submit(self, fn, /, *args, **kwargs) -> cf.Future:
        """Run ``fn(*args, **kwargs)`` on a worker."""
        fut = self._inner.submit(fn, *args, **kwargs)
        self._futures.append(fut)
        return fut

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = True) -> None:
        """Cancel the unfinished tasks and close the client if this executor opened it.

        A sweep that stops early so leaves nothing running on the cluster; its finished cases
        are in ``cases.csv``.
        """
        if cancel_futures:
            for f in self._futures:
                f.cancel()
        self._inner.shutdown(wait=wait and not cancel_futures)
        if self._own:
            self.client.close()


def connect(address: str, flag: str = "--scheduler", timeout_s: float | None = None):
    """A :class:`DaskExecutor` on the scheduler at ``address`` (e.g. ``tcp://host:8786``).

    Raises:
        ParameterError: dask is not installed, or the scheduler cannot be reached within
            ``timeout_s`` [s] (default :data:`CONNECT_TIMEOUT_S`), named by ``flag``.
    """
    distributed = _distributed(flag)
    timeout_s = CONNECT_TIMEOUT_S if timeout_s is None else timeout_s
    try:
        client = distributed.Client(address, timeout=timeout_s, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise ParameterError(
            flag, address, f"cannot reach a Dask scheduler there within {timeout_s:g} s ({exc})"
        ) from exc
    return DaskExecutor(client)


def executor() -> DaskExecutor:
    """Factory for ``--executor jumpctl.study.dask:executor``: the scheduler of Dask's config.

    The address is Dask's ``scheduler-address`` setting (the ``DASK_SCHEDULER_ADDRESS``
    environment variable, or ``~/.config/dask/*.yaml``).

    Raises:
        ParameterError: dask is not installed, no address is configured, or the scheduler
            cannot be reached.
    """
    _distributed("--executor")
    import dask

    address = dask.config.get("scheduler-address", None)
    if not address:
        raise ParameterError(
            "--executor",
            "jumpctl.study.dask:executor",
            "set DASK_SCHEDULER_ADDRESS=tcp://HOST:PORT (or use --scheduler ADDRESS)",
        )
    return connect(address, "--executor")
