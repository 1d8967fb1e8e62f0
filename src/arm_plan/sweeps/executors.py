"""Where a sweep's tasks run: one :class:`concurrent.futures.Executor` interface for all of them.

- ``workers=1``: :class:`InProcess`, each task runs at once in the calling thread.
- ``workers=N``: a :class:`~concurrent.futures.ProcessPoolExecutor` of N ``spawn``-ed processes,
  N never more than the cores (``os.cpu_count()``) nor the grid's points (:func:`capped_workers`)
  (nothing of Pinocchio or coal crosses a fork). Workers ignore SIGINT and die with their parent
  (Linux ``PR_SET_PDEATHSIG``); on any exception, Ctrl-C included, the parent terminates them.
- ``scheduler="tcp://host:8786"``: ``distributed.Client(address).get_executor(pure=False)``;
  dask is imported only here (the optional ``cluster`` extra).
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from arm_plan.sweeps.grid import SweepError

__all__ = ["InProcess", "capped_workers", "cores", "executor"]


def cores() -> int:
    """The cores this process may run on (its CPU affinity where the platform tells, else
    ``os.cpu_count()``)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def capped_workers(workers: int | None, points: int) -> int:
    """Local processes for ``points`` grid points: ``workers`` (None: the cores), at most the
    cores and at most the points (more processes would only wait), at least 1."""
    wanted = cores() if workers is None else workers
    return max(1, min(wanted, cores(), points))


class InProcess(cf.Executor):
    """Runs each task at once in the calling thread (``workers=1``): no process, same code path."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        future: cf.Future[Any] = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:
            future.set_exception(exc)
        return future


def _worker_init(parent: int) -> None:
    """In a local worker: leave Ctrl-C to the parent (it stops the workers) and die with it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform == "linux":
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:
        os._exit(1)


def _stop_pool(pool: cf.ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the worker processes now (they hold no state to save)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=5)
        if process.is_alive():
            process.kill()
            process.join()


@contextmanager
def executor(workers: int, scheduler: str | None) -> Iterator[tuple[cf.Executor, int]]:
    """(executor, parallel slots); on any exception the work stops at once (local processes end)."""
    if scheduler is not None:
        with _dask_executor(scheduler) as pair:
            yield pair
        return
    if workers == 1:
        yield InProcess(), 1
        return
    pool = cf.ProcessPoolExecutor(
        workers, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init, initargs=(os.getpid(),)
    )
    try:
        yield pool, workers
    except BaseException:
        _stop_pool(pool)
        raise
    pool.shutdown(wait=True)


@contextmanager
def _dask_executor(address: str) -> Iterator[tuple[cf.Executor, int]]:
    try:
        import distributed
    except ImportError:
        raise SweepError("--scheduler needs dask.distributed: pip install 'arm_plan[cluster]'") from None
    try:
        connect: Any = distributed.Client  # untyped
        client: Any = connect(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepError(f"--scheduler {address}: cannot connect: {' '.join(str(exc).split())}") from None
    try:
        slots = max(1, sum(client.nthreads().values()))
        yield client.get_executor(pure=False), slots
    finally:
        client.close()
