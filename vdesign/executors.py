"""Executors: run batches of independent work serially, on a local process pool, or on Dask distributed.

All three give the same results for the same batches; only the order in which batches finish differs, so
callers key results by their inputs and sort. Work is sent in batches (a task costs 2-5 ms of overhead on
Dask), and a batch whose worker dies is run again: the pool is rebuilt (local) or the scheduler reassigns it
(Dask). Nothing is returned twice for one batch.

Workers never outlive the process that started them: a local pool's workers ask the kernel for SIGKILL when
their parent dies (Linux ``prctl(PR_SET_PDEATHSIG)``) and, on any platform, a watchdog thread ends them when
their parent pid changes. A LocalCluster's worker processes already end with their parent (distributed's
``AsyncProcess`` exits the child when its parent-alive pipe closes); the tests kill both kinds. Ctrl-C (or
SIGTERM, which the CLI raises as an interrupt) in the parent terminates the workers at once instead of waiting
for their batches; finished batches have been handed to the caller already (a sweep has journaled them), so
the run can resume.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

__all__ = ["Executor", "SerialExecutor", "ProcessExecutor", "DaskExecutor", "make_executor", "batches"]

BatchFn = Callable[[Sequence[Any]], list[Any]]

# how often a worker's watchdog looks for its parent [s]: an orphan stops within this time where the kernel
# cannot signal it (not Linux); a poll is one getppid() call, so 0.5 s costs nothing measurable
PARENT_POLL_S = 0.5
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _die_with_parent(parent: int) -> None:
    """Make this worker process end when process ``parent`` ends (call it first thing in the worker)."""
    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="vdesign-parent-watch", daemon=True).start()


def worker_init(parent: int) -> None:
    """Initializer of a local pool's workers: end with the parent; leave Ctrl-C to the parent, which stops us."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent(parent)


def _stop_pool(pool: Any) -> None:
    """Terminate a process pool's workers now (their batches are abandoned) and shut the pool down."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        with contextlib.suppress(OSError, ValueError):
            process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        with contextlib.suppress(OSError, ValueError, AssertionError):
            process.join(timeout=5.0)


def batches(items: Sequence[Any], workers: int, per_worker: int = 4, max_size: int | None = None) -> list[list[Any]]:
    """Split ``items`` into about ``workers * per_worker`` batches (at most ``max_size`` items each), in order.

    Parameters
    ----------
    items : sequence
        The work, e.g. sweep-point tasks.
    workers : int
        Worker processes.
    per_worker : int, optional
        Batches per worker at least (load balance: the last batches finish at about the same time).
    max_size : int, optional
        Items per batch at most, so that results (and a progress bar) arrive while a long run goes on; a
        batch still carries enough work that the per-task cost of the executor is small beside it.

    Returns
    -------
    list of list
        Consecutive slices of ``items``.

    Examples
    --------
    >>> batches(list(range(7)), workers=1, per_worker=3)
    [[0, 1, 2], [3, 4, 5], [6]]
    >>> batches(list(range(7)), workers=1, per_worker=1, max_size=3)
    [[0, 1, 2], [3, 4, 5], [6]]
    """
    if not items:
        return []
    size = max(1, math.ceil(len(items) / max(1, workers * per_worker)))
    if max_size is not None:
        size = min(size, max(1, max_size))
    return [list(items[i : i + size]) for i in range(0, len(items), size)]


class Executor(Protocol):
    """Runs ``fn`` on each batch and yields ``(batch_index, result)`` as batches finish."""

    name: str
    workers: int

    def run(self, fn: BatchFn, work: list[list[Any]]) -> Iterator[tuple[int, list[Any]]]: ...

    def close(self) -> None: ...


@dataclass
class SerialExecutor:
    """Every batch in this process, in order (``--workers 1``)."""

    name: str = "serial"
    workers: int = 1

    def run(self, fn: BatchFn, work: list[list[Any]]) -> Iterator[tuple[int, list[Any]]]:
        for index, batch in enumerate(work):
            yield index, fn(batch)

    def close(self) -> None:
        return None


@dataclass
class ProcessExecutor:
    """A local process pool; a pool broken by a dying worker is rebuilt and its unfinished batches rerun."""

    workers: int = 2
    name: str = "local"
    max_restarts: int = 3

    def run(self, fn: BatchFn, work: list[list[Any]]) -> Iterator[tuple[int, list[Any]]]:
        import multiprocessing
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
        from concurrent.futures.process import BrokenProcessPool

        pending = set(range(len(work)))
        restarts = 0
        context = multiprocessing.get_context("spawn")
        while pending:
            pool = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=context, initializer=worker_init, initargs=(os.getpid(),)
            )
            futures = {pool.submit(fn, work[i]): i for i in sorted(pending)}
            broken = False
            finished = False
            try:
                while futures:
                    done, _ = wait(futures, return_when=FIRST_COMPLETED)
                    for future in done:
                        index = futures.pop(future)
                        try:
                            result = future.result()
                        except BrokenProcessPool:
                            broken = True
                            continue
                        pending.discard(index)
                        yield index, result
                    if broken:
                        break
                finished = True
            finally:
                if finished and not broken:
                    pool.shutdown(wait=True)
                else:  # a broken pool, Ctrl-C, SIGTERM, or a caller that stopped reading: end the workers now
                    _stop_pool(pool)
            if broken:
                restarts += 1
                if restarts > self.max_restarts:
                    raise RuntimeError(f"worker processes died {restarts} times; {len(pending)} batches unfinished")

    def close(self) -> None:
        return None


class DaskExecutor:
    """Dask distributed: a scheduler at ``address``, or a ``LocalCluster`` of ``workers`` processes."""

    name = "dask"

    def __init__(self, address: str | None = None, workers: int = 2) -> None:
        from distributed import Client, LocalCluster

        self.workers = workers
        self._cluster = None
        if address is None:
            # dashboard_address=None does not turn the HTTP server off: the scheduler then listens on its default
            # port 8787 (distributed's Node.start_http_server takes ``dashboard_address or 8787``). Ask for no
            # dashboard and an ephemeral loopback port instead, so nothing listens on 8787 or on the network.
            self._cluster = LocalCluster(
                n_workers=workers,
                processes=True,
                threads_per_worker=1,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",
                scheduler_kwargs={"dashboard": False},
                worker_dashboard_address=None,
            )
            self._client = Client(self._cluster)
        else:
            try:
                self._client = Client(address, timeout=10)
            except (OSError, TimeoutError) as exc:
                raise ValueError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
            self.workers = max(1, len(self._client.scheduler_info().get("workers", {})))
            #: threads the cluster's workers have between them (``--workers`` beyond this only queues)
            self.threads = int(sum(self._client.nthreads().values()))

    def run(self, fn: BatchFn, work: list[list[Any]]) -> Iterator[tuple[int, list[Any]]]:
        from distributed import as_completed

        futures = [
            self._client.submit(fn, batch, pure=False, key=f"vdesign-batch-{i}-{id(work)}")
            for i, batch in enumerate(work)
        ]
        index = {future.key: i for i, future in enumerate(futures)}
        for future in as_completed(futures):
            yield index[future.key], future.result()

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(kind: str, workers: int, scheduler: str | None = None) -> Executor:
    """``serial``, ``local`` (process pool) or ``dask`` (``scheduler`` address, else a LocalCluster)."""
    if workers < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    if scheduler is not None or kind == "dask":
        return DaskExecutor(scheduler, workers)
    if kind == "local" and workers > 1:
        return ProcessExecutor(workers)
    if kind in ("local", "serial"):
        return SerialExecutor()
    raise ValueError(f"unknown executor {kind!r} (serial, local or dask)")
