"""Executors: run batches of independent work serially, on a local process pool, or on Dask distributed.

All three give the same results for the same batches; only the order in which batches finish differs, so
callers key results by their inputs and sort. Work is sent in batches (a task costs 2-5 ms of overhead on
Dask), and a batch whose worker dies is run again: the pool is rebuilt (local) or the scheduler reassigns it
(Dask). Nothing is returned twice for one batch.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

__all__ = ["Executor", "SerialExecutor", "ProcessExecutor", "DaskExecutor", "make_executor", "batches"]

BatchFn = Callable[[Sequence[Any]], list[Any]]


def batches(items: Sequence[Any], workers: int, per_worker: int = 4) -> list[list[Any]]:
    """Split ``items`` into about ``workers * per_worker`` batches, keeping their order.

    >>> batches(list(range(7)), workers=1, per_worker=3)
    [[0, 1, 2], [3, 4, 5], [6]]
    """
    if not items:
        return []
    size = max(1, math.ceil(len(items) / max(1, workers * per_worker)))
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
            pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=context)
            futures = {pool.submit(fn, work[i]): i for i in sorted(pending)}
            broken = False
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
            finally:
                pool.shutdown(wait=not broken, cancel_futures=True)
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
            self._cluster = LocalCluster(
                n_workers=workers, processes=True, threads_per_worker=1, dashboard_address=None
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
