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

A Dask scheduler at ``--scheduler`` is first asked who it is over Dask's protocol (a port of another service is
one line, not a hang or an exabyte allocation), and a run waits at most :data:`WORKER_WAIT_S` for a worker when
the cluster has none (:class:`ExecutorError`, one line).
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

from vdesign.errors import VdesignError

__all__ = [
    "Executor",
    "ExecutorError",
    "SerialExecutor",
    "ProcessExecutor",
    "DaskExecutor",
    "make_executor",
    "batches",
]

BatchFn = Callable[[Sequence[Any]], list[Any]]

# how often a worker's watchdog looks for its parent [s]: an orphan stops within this time where the kernel
# cannot signal it (not Linux); a poll is one getppid() call, so 0.5 s costs nothing measurable
PARENT_POLL_S = 0.5
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
#: How long a Dask scheduler may take to answer who it is [s]: a scheduler on loopback or a LAN answers in
#: milliseconds; a service of another protocol on the port may never answer in Dask's.
SCHEDULER_ANSWER_S = 10.0
#: How long a run waits for a worker while the scheduler has none [s], before the run starts and whenever all
#: workers have left: a worker joins a scheduler within seconds of starting (distributed's default connect
#: timeout is 30 s), so this bound is two of those.
WORKER_WAIT_S = 60.0
#: How often a Dask run looks for workers while it waits for results [s].
WORKER_POLL_S = 1.0


class ExecutorError(VdesignError):
    """The executor cannot run the work (no Dask scheduler at the address, no workers): one line, exit 2."""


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
            self.address = address
            _probe_scheduler(address)
            try:
                self._client = Client(address, timeout=SCHEDULER_ANSWER_S)
            except (OSError, TimeoutError) as exc:
                raise ExecutorError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
            try:
                self._wait_for_workers()
            except BaseException:
                self._client.close()
                raise
            self.workers = max(1, len(self._client.scheduler_info().get("workers", {})))
            #: threads the cluster's workers have between them (``--workers`` beyond this only queues)
            self.threads = int(sum(self._client.nthreads().values()))

    def _wait_for_workers(self) -> None:
        """Return once the cluster has a worker; :class:`ExecutorError` after :data:`WORKER_WAIT_S` without one."""
        try:
            self._client.wait_for_workers(1, timeout=WORKER_WAIT_S)
        except TimeoutError:
            where = getattr(self, "address", None) or "the local cluster"
            raise ExecutorError(
                f"the Dask scheduler at {where} has no workers: none joined within {WORKER_WAIT_S:g} s "
                "(start workers with `dask worker ADDRESS`, or run without --scheduler)"
            ) from None

    def run(self, fn: BatchFn, work: list[list[Any]]) -> Iterator[tuple[int, list[Any]]]:
        from distributed import wait

        futures = [
            self._client.submit(fn, batch, pure=False, key=f"vdesign-batch-{i}-{id(work)}")
            for i, batch in enumerate(work)
        ]
        index = {future.key: i for i, future in enumerate(futures)}
        pending = set(futures)
        while pending:
            # results as they come; after each poll without one the cluster must still have a worker (a cluster
            # whose workers all left would keep the run waiting forever): else wait for one, within a bound
            try:
                done = wait(list(pending), timeout=WORKER_POLL_S, return_when="FIRST_COMPLETED").done
            except TimeoutError:
                if not self._client.nthreads():
                    self._wait_for_workers()
                continue
            for future in sorted(done, key=lambda f: index[f.key]):
                pending.discard(future)
                yield index[future.key], future.result()

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def _probe_scheduler(address: str) -> None:
    """Ask ``address`` who it is over Dask's protocol, within :data:`SCHEDULER_ANSWER_S`; :class:`ExecutorError`
    naming the cause unless a Dask scheduler answers.

    A service of another protocol on the port (a web server, SSH) either never answers in Dask's framing (the
    client would wait forever) or sends bytes the client reads as a frame length (an allocation of exabytes):
    both are reported as what they are, before the client connects.
    """
    import asyncio
    import socket
    from urllib.parse import urlsplit

    from distributed.comm import connect

    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme in ("tcp", "tls") and parts.hostname and parts.port:
        try:  # a name that does not resolve, a closed port: said as such, before Dask's retries
            socket.create_connection((parts.hostname, parts.port), timeout=SCHEDULER_ANSWER_S).close()
        except OSError as exc:
            cause = exc.strerror or str(exc) or type(exc).__name__
            raise ExecutorError(f"cannot reach the Dask scheduler at {address}: {cause}") from None

    async def identity() -> Any:
        comm = await connect(address, timeout=SCHEDULER_ANSWER_S)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    async def bounded() -> Any:
        return await asyncio.wait_for(identity(), SCHEDULER_ANSWER_S)

    try:
        reply = asyncio.run(bounded())
    except TimeoutError:
        raise ExecutorError(
            f"no Dask scheduler answered at {address} within {SCHEDULER_ANSWER_S:g} s (is the port another service's?)"
        ) from None
    except OSError as exc:
        raise ExecutorError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - any failure to read Dask's reply: the port speaks another protocol
        detail = "" if isinstance(exc, MemoryError) else str(exc).splitlines()[0][:100] if str(exc) else ""
        raise ExecutorError(
            f"{address} is not a Dask scheduler: its reply is not in Dask's protocol ({type(exc).__name__}"
            f"{': ' + detail if detail else ''})"
        ) from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        kind = reply.get("type") if isinstance(reply, dict) else type(reply).__name__
        raise ExecutorError(f"{address} is not a Dask scheduler (it answers as {kind!r})")


def make_executor(kind: str, workers: int, scheduler: str | None = None) -> Executor:
    """``serial``, ``local`` (process pool) or ``dask`` (``scheduler`` address, else a LocalCluster)."""
    if workers < 1:
        raise ExecutorError(f"--workers must be at least 1, got {workers}")
    if scheduler is not None or kind == "dask":
        return DaskExecutor(scheduler, workers)
    if kind == "local" and workers > 1:
        return ProcessExecutor(workers)
    if kind in ("local", "serial"):
        return SerialExecutor()
    raise ExecutorError(f"unknown executor {kind!r} (serial, local or dask)")
