"""Executors of a campaign: in-process, local process pool, Dask cluster (docs/theory/robustness-campaign.md).

Everything is a :class:`concurrent.futures.Executor`. Selection: an explicit scheduler address wins
over ``DASK_SCHEDULER_ADDRESS``, which wins over the worker count; one worker (or a small job)
runs in-process. BLAS threads are pinned to 1 in every worker. A scheduler that does not answer
within the timeout (``--scheduler-timeout``, default 10 s) is a one-line
:class:`SchedulerUnreachableError` naming the address and the timeout.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from typing import Any, TypeVar

from ...errors import InvalidValueError, UavtrackError

__all__ = [
    "BLAS_THREAD_VARIABLES",
    "DEFAULT_SCHEDULER_TIMEOUT_S",
    "ClusterUnavailableError",
    "DaskExecutor",
    "InlineExecutor",
    "SchedulerUnreachableError",
    "executor_slots",
    "make_executor",
    "pin_blas_threads",
    "scheduler_address",
]

T = TypeVar("T")

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
"""Environment variables that pin BLAS/OpenMP thread pools (one thread per worker)."""

_threadpool_limiter: Any = None


SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
DEFAULT_SCHEDULER_TIMEOUT_S = 10.0
"""Seconds to wait for a Dask scheduler to answer (``--scheduler-timeout``)."""


class ClusterUnavailableError(UavtrackError, ImportError):
    """A Dask scheduler was requested but ``distributed`` is not installed (install ``uavtrack[cluster]``)."""


class SchedulerUnreachableError(UavtrackError, ConnectionError):
    """No Dask scheduler answered at the requested address within the timeout."""


def scheduler_address(scheduler: str | None = None) -> str | None:
    """The Dask scheduler a run uses: ``scheduler``, else ``DASK_SCHEDULER_ADDRESS``, else ``None``."""
    return scheduler or os.environ.get(SCHEDULER_ENV) or None


ORPHAN_POLL_S = 1.0
"""How often a pool worker checks that the driver that started it is still alive."""


def _exit_when_orphaned(driver_pid: int) -> None:
    while True:
        time.sleep(ORPHAN_POLL_S)
        if os.getppid() != driver_pid:
            os._exit(0)


def start_pool_worker(driver_pid: int) -> None:
    """Process-pool initializer: pin BLAS, and end this worker when the driver dies.

    A driver killed by SIGKILL cannot shut its pool down; its idle workers would otherwise live on with
    init as their parent. A daemon thread notices the new parent within :data:`ORPHAN_POLL_S` and exits.
    """
    pin_blas_threads()
    threading.Thread(target=_exit_when_orphaned, args=(driver_pid,), daemon=True, name="orphan-watch").start()


def pin_blas_threads() -> None:
    """Pin BLAS and OpenMP to one thread in this process (idempotent).

    Sets ``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS`` and ``MKL_NUM_THREADS`` to 1 (effective for
    libraries loaded later and for child processes) and, when ``threadpoolctl`` is importable, limits
    the already loaded pools too. Used as the process-pool initializer and called by every task.
    """
    global _threadpool_limiter
    os.environ.update(dict.fromkeys(BLAS_THREAD_VARIABLES, "1"))
    if _threadpool_limiter is None:
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:
            _threadpool_limiter = False
        else:
            _threadpool_limiter = threadpool_limits(limits=1)


class InlineExecutor(Executor):
    """Runs each task in the calling process at submit time: no processes, no pickling.

    Exceptions go into the future like in any executor, except ``KeyboardInterrupt`` and
    ``SystemExit``, which propagate from :meth:`submit`.
    """

    def __init__(self) -> None:
        self._shutdown = False

    def submit(self, fn: Callable[..., T], /, *args: Any, **kwargs: Any) -> Future[T]:
        if self._shutdown:
            raise RuntimeError("cannot schedule new futures after shutdown")
        future: Future[T] = Future()
        future.set_running_or_notify_cancel()
        try:
            result = fn(*args, **kwargs)
        except Exception as exc:
            future.set_exception(exc)
        else:
            future.set_result(result)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._shutdown = True


class DaskExecutor(Executor):
    """A ``distributed`` client's executor that also closes the client on shutdown.

    Parameters
    ----------
    client : distributed.Client
        Connected client; tasks go through ``client.get_executor(retries=2, pure=False)``.
    """

    def __init__(self, client: Any) -> None:
        self.client = client
        self._inner = client.get_executor(retries=2, pure=False)

    def submit(self, fn: Callable[..., T], /, *args: Any, **kwargs: Any) -> Future[T]:
        future: Future[T] = self._inner.submit(fn, *args, **kwargs)
        return future

    def slots(self) -> int:
        """Worker threads in the cluster now (at least 1)."""
        try:
            return max(1, sum(int(n) for n in self.client.nthreads().values()))
        except Exception:
            return 1

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        try:
            self._inner.shutdown(wait=wait and not cancel_futures)
        finally:
            self.client.close()


def executor_slots(executor: Executor) -> int:
    """How many chunks the executor runs at once (the driver keeps 2 × this many in flight)."""
    if isinstance(executor, DaskExecutor):
        return executor.slots()
    if isinstance(executor, ProcessPoolExecutor):
        return int(getattr(executor, "_max_workers", 1))
    return 1


def make_executor(
    workers: int | None = None,
    scheduler: str | None = None,
    small_job: bool = False,
    *,
    timeout: float = DEFAULT_SCHEDULER_TIMEOUT_S,
) -> Executor:
    """The executor of a campaign (docs/theory/robustness-campaign.md, executors).

    Parameters
    ----------
    workers : int, optional
        Local worker processes; ``None`` means one per CPU, 1 means in-process.
    scheduler : str, optional
        Dask scheduler address (``tcp://host:port``); wins over ``DASK_SCHEDULER_ADDRESS``, which wins
        over ``workers``.
    small_job : bool
        Run in-process (below about 8k corners pickling and process start cost more than they save).
    timeout : float
        Seconds to wait for the scheduler to answer.

    Returns
    -------
    Executor
        :class:`DaskExecutor`, :class:`InlineExecutor` or a spawn-context ``ProcessPoolExecutor``
        whose initializer is :func:`pin_blas_threads`.

    Raises
    ------
    ClusterUnavailableError
        A scheduler address is set but ``distributed`` is missing: install ``uavtrack[cluster]``.
    SchedulerUnreachableError
        No scheduler answered at the address within ``timeout`` seconds.
    InvalidValueError
        For an address ``distributed`` cannot parse (no port, unknown scheme), or a worker count below 1.
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InvalidValueError(f"workers must be a positive integer or None; got {workers!r}")
    address = scheduler_address(scheduler)
    if address:
        try:
            from distributed import Client
        except ImportError as exc:
            raise ClusterUnavailableError(
                f"a Dask scheduler ({address}) was requested but the 'distributed' package is not installed; "
                "install the cluster extra: pip install 'uavtrack[cluster]'"
            ) from exc
        source = "--scheduler" if scheduler else SCHEDULER_ENV
        try:
            client = Client(address, timeout=timeout)
        except (OSError, TimeoutError) as exc:
            raise SchedulerUnreachableError(
                f"no Dask scheduler answered at {address} ({source}) within {timeout:g} s (--scheduler-timeout); "
                "check the address and that the scheduler is running"
            ) from exc
        except (ValueError, TypeError) as exc:
            raise InvalidValueError(f"{source} {address!r}: {exc}; expected tcp://HOST:PORT") from exc
        return DaskExecutor(client)
    if workers == 1 or small_job:
        return InlineExecutor()
    os.environ.update(dict.fromkeys(BLAS_THREAD_VARIABLES, "1"))  # inherited by the spawned workers
    return ProcessPoolExecutor(
        workers or os.cpu_count() or 1,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=start_pool_worker,
        initargs=(os.getpid(),),
    )
