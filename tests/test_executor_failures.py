"""Executor failures are one line and exit 2, within a stated bound: a port that is not a Dask scheduler (a
service that never answers in Dask's protocol, one that sends a banner read as a frame length, a closed port), a
scheduler without workers, a cluster whose workers all leave mid-run.

The bounds (:data:`vdesign.batch.executors.SCHEDULER_ANSWER_S`,
:data:`vdesign.batch.executors.WORKER_WAIT_S`) are shortened
in the tests so that a run that would hang fails fast; each test asserts the run ended within the bound plus a
generous margin for a loaded machine.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vdesign.batch import executors
from vdesign.batch.executors import DaskExecutor, ExecutorError
from vdesign.cli import app

runner = CliRunner()

STUDY = """
name = "port_pump"
[fluid]
preset = "water"
[pump]
stator_radius = "30 mm"
rotor_radius = "27 mm"
vane_width = "5 mm"
depth = "20 mm"
vane_count = 6
max_offset = "1.5 mm"
speed = "1450 rpm"
rated_pressure = "25 bar"
[cylinder]
bore = "32 mm"
stroke = "200 mm"
[load]
mass = "40 kg"
[sweep]
evaluate = "pump"
[sweep.axes]
"pump.vane_count" = [4, 6, 8]
"""
#: Margin on a stated bound for a loaded 2-core machine [s] (imports, thread start-up, a slow accept).
SLACK_S = 60.0


def _server(reply: bytes | None) -> Iterator[str]:
    """A TCP server on loopback that, to each client, sends ``reply`` (None: nothing) and keeps it open."""
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(8)
    held: list[socket.socket] = []
    stop = threading.Event()

    def serve() -> None:
        sock.settimeout(0.2)
        while not stop.is_set():
            try:
                conn, _ = sock.accept()
            except OSError:
                continue
            held.append(conn)
            if reply is not None:
                conn.sendall(reply)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{sock.getsockname()[1]}"
    finally:
        stop.set()
        thread.join(timeout=5)
        for conn in held:
            conn.close()
        sock.close()


@pytest.fixture()
def study(tmp_path: Path) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(STUDY)
    return path


def _one_line(result: object, *needles: str) -> str:
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    assert "internal error" not in lines[0]
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


@pytest.mark.parametrize(
    ("reply", "says"),
    [
        (b"SSH-2.0-OpenSSH_9.6\r\n", "is not a Dask scheduler"),  # read as a frame of exabytes before
        (b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n", "is not a Dask scheduler"),
        (None, "no Dask scheduler answered"),  # a service that waits for its own protocol's request
    ],
)
def test_a_port_that_is_not_a_dask_scheduler_is_one_line(
    study: Path, tmp_path: Path, monkeypatch, reply: bytes | None, says: str
) -> None:
    monkeypatch.setattr(executors, "SCHEDULER_ANSWER_S", 3.0)
    for address in _server(reply):
        start = time.monotonic()
        result = runner.invoke(app, ["sweep", str(study), "-o", str(tmp_path / "o"), "--scheduler", address])
        elapsed = time.monotonic() - start
        _one_line(result, says, address)
        assert elapsed < 3.0 + SLACK_S
        assert not (tmp_path / "o" / "sweep.csv").exists()


def test_robust_on_a_port_that_is_not_dask_is_one_line(tmp_path: Path, monkeypatch) -> None:
    path = tmp_path / "r.toml"
    path.write_text(STUDY + '[uncertainty.inputs]\n"pump.speed" = { tol = "20 rpm" }\n')
    monkeypatch.setattr(executors, "SCHEDULER_ANSWER_S", 3.0)
    for address in _server(b"SSH-2.0-OpenSSH_9.6\r\n"):
        args = ["robust", str(path), "-o", str(tmp_path / "o"), "-n", "4", "--scheduler", address]
        _one_line(runner.invoke(app, args), "is not a Dask scheduler", address)


@pytest.mark.parametrize("where", ["closed port", "unknown host"])
def test_a_closed_port_or_an_unknown_host_is_one_line(study: Path, tmp_path: Path, monkeypatch, where: str) -> None:
    monkeypatch.setattr(executors, "SCHEDULER_ANSWER_S", 2.0)
    if where == "closed port":
        sock = socket.socket()
        sock.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{sock.getsockname()[1]}"
        sock.close()  # nothing listens there now
    else:
        address = "tcp://scheduler.invalid:8786"  # RFC 6761: .invalid names never resolve
    start = time.monotonic()
    result = runner.invoke(app, ["sweep", str(study), "-o", str(tmp_path / "o"), "--scheduler", address])
    _one_line(result, "cannot reach the Dask scheduler", address)
    assert time.monotonic() - start < 2.0 + SLACK_S


def test_a_scheduler_without_workers_times_out_with_one_line(study: Path, tmp_path: Path, monkeypatch) -> None:
    from distributed import LocalCluster

    monkeypatch.setattr(executors, "WORKER_WAIT_S", 3.0)
    with LocalCluster(n_workers=0, processes=True, dashboard_address=None) as cluster:
        start = time.monotonic()
        args = ["sweep", str(study), "-o", str(tmp_path / "o"), "--scheduler", cluster.scheduler_address]
        result = runner.invoke(app, args)
        elapsed = time.monotonic() - start
    _one_line(result, "has no workers", "within 3 s", cluster.scheduler_address)
    assert elapsed < 3.0 + SLACK_S
    assert not (tmp_path / "o" / "sweep.csv").exists()


def _slow(batch: list[float]) -> list[float]:
    time.sleep(batch[0])
    return batch


def test_a_cluster_whose_workers_all_leave_mid_run_stops_within_the_bound(monkeypatch) -> None:
    from distributed import LocalCluster

    monkeypatch.setattr(executors, "WORKER_WAIT_S", 3.0)
    with LocalCluster(n_workers=1, processes=True, threads_per_worker=1, dashboard_address=None) as cluster:
        dask = DaskExecutor(cluster.scheduler_address)
        try:
            work = [[0.0], *[[30.0]] * 3]
            results = dask.run(_slow, work)
            assert next(results) == (0, [0.0])  # the cluster works: the first batch comes back
            cluster.scale(0)  # every worker leaves, three batches unfinished
            start = time.monotonic()
            with pytest.raises(ExecutorError, match="has no workers: none joined within 3 s"):
                next(results)
            assert time.monotonic() - start < 3.0 + SLACK_S
        finally:
            dask.close()
