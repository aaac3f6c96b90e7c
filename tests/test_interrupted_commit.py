"""A signal or a kill during the commit of an output folder leaves one whole run of each command in it.

A real ``vdesign check`` runs in its own process and is stopped inside its commit, at the two points where the
folder is between runs: ``aside`` (the files it replaces moved out, none of its own in) and ``landing`` (its first
file in, the manifest not yet). The commit waits there through the test seam ``VDESIGN_COMMIT_PAUSE``
(:data:`vdesign.io.COMMIT_PAUSE_ENV`). The expected folder is computed in the test by independent runs: the
earlier run's bytes, read before the interrupted run started, and the new run's bytes, written by the same study
into a folder of its own. Waits are bounded by generous deadlines, not by sleeps that assume a speed.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vdesign.cli import app
from vdesign.io import COMMIT_PAUSE_ENV, MANIFEST, read_manifest
from vdesign.study import load_study, study_hash

runner = CliRunner()

# a pump unlike the thesis rig: water, 25 bar, six vanes on a 30 mm stator
STUDY = """
name = "hup_pump"
[fluid]
preset = "water"
[pump]
stator_radius = "30 mm"
rotor_radius = "27 mm"
vane_width = "5 mm"
depth = "20 mm"
vane_count = 6
max_offset = "1.5 mm"
speed = "{speed}"
rated_pressure = "25 bar"
[cylinder]
bore = "32 mm"
stroke = "200 mm"
[load]
mass = "40 kg"
[trajectory]
amplitude = "20 mm"
frequency = "1 Hz"
duration = "5 s"
[requirements]
max_pressure = "25 bar"
stator_force_limit = "400 N"
stator_bandwidth = "10 Hz"
stator_moving_mass = "0.1 kg"
shaft_radius = "8 mm"
"""
#: Deadline for a subprocess to reach the commit point or to end [s]: imports and the check take a few seconds
#: on an idle machine; a loaded 2-core machine may take ten times that.
DEADLINE_S = 300.0


def _write(path: Path, speed: str) -> Path:
    path.write_text(STUDY.format(speed=speed), encoding="utf-8")
    return path


def _check(study: Path, out: Path) -> None:
    result = runner.invoke(app, ["check", str(study), "-o", str(out), "--no-plots"])
    assert result.exit_code in (0, 1), result.output  # 1: a requirement fails; the files are written either way


def _run_files(out: Path, command: str) -> dict[str, bytes]:
    """The files the manifest lists for ``command``, with their bytes."""
    entry = read_manifest(out)["runs"][command]
    return {name: (out / name).read_bytes() for name in entry["files"]}


def _pending(out: Path) -> list[Path]:
    return sorted(out.glob(".vdesign-run-*"))


@pytest.fixture()
def runs(tmp_path: Path) -> dict[str, object]:
    """An output folder holding an earlier check run, the new study, and the new run's bytes (own folder)."""
    earlier = _write(tmp_path / "earlier.toml", "1450 rpm")
    new = _write(tmp_path / "new.toml", "1500 rpm")
    out = tmp_path / "out"
    _check(earlier, out)
    _check(new, tmp_path / "reference")
    before = _run_files(out, "check")
    after = _run_files(tmp_path / "reference", "check")
    assert set(before) == set(after) and before["check.csv"] != after["check.csv"]  # the runs can be told apart
    return {
        "out": out,
        "new": new,
        "before": before,
        "after": after,
        "entry": read_manifest(out)["runs"]["check"],
        "new_sha": study_hash(load_study(new)),
    }


def _start_paused(study: Path, out: Path, point: str) -> subprocess.Popen[str]:
    """``vdesign check`` in its own process, stopped inside its commit at ``point`` (the test seam)."""
    env = dict(os.environ, **{COMMIT_PAUSE_ENV: point})
    proc = subprocess.Popen(
        [sys.executable, "-m", "vdesign", "check", str(study), "-o", str(out), "--no-plots"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + DEADLINE_S
    while not list(out.glob(".vdesign-run-*/paused")):
        if proc.poll() is not None:
            raise AssertionError(f"the run ended before its commit: {proc.stderr.read() if proc.stderr else ''}")
        assert time.monotonic() < deadline, "the run did not reach its commit in time"
        time.sleep(0.05)
    return proc


def _assert_new_run(runs: dict[str, object]) -> None:
    out = runs["out"]
    assert isinstance(out, Path)
    assert _run_files(out, "check") == runs["after"]
    assert read_manifest(out)["runs"]["check"]["study"]["sha256"] == runs["new_sha"]


def _assert_earlier_run(runs: dict[str, object]) -> None:
    out = runs["out"]
    assert isinstance(out, Path)
    assert _run_files(out, "check") == runs["before"]
    assert read_manifest(out)["runs"]["check"] == runs["entry"]


@pytest.mark.parametrize(
    ("sig", "point", "code"),
    [
        (signal.SIGINT, "aside", 130),
        (signal.SIGTERM, "aside", 128 + signal.SIGTERM),
        (signal.SIGINT, "landing", 130),
        (signal.SIGTERM, "landing", 128 + signal.SIGTERM),
        # a closed terminal: no handler of ours, the default action ends the process once the files are in
        (signal.SIGHUP, "landing", -signal.SIGHUP),
    ],
)
def test_a_signal_during_the_commit_waits_for_the_files_and_then_stops_the_run(
    runs: dict[str, object], sig: int, point: str, code: int
) -> None:
    out, new = runs["out"], runs["new"]
    assert isinstance(out, Path) and isinstance(new, Path)
    proc = _start_paused(new, out, point)
    proc.send_signal(sig)
    proc.wait(timeout=DEADLINE_S)
    assert proc.returncode == code, proc.stderr.read() if proc.stderr else ""
    # the commit finished before the signal acted: the new run, whole, and its manifest entry
    _assert_new_run(runs)
    assert not list(out.glob(".vdesign-run-*/commit.json"))  # nothing left to finish
    if sig == signal.SIGHUP:  # ended by the default action: the next run clears its staging folder
        _check(new, out)
    assert _pending(out) == []


def test_a_kill_before_any_new_file_landed_gives_the_earlier_run_back(runs: dict[str, object]) -> None:
    out, new = runs["out"], runs["new"]
    assert isinstance(out, Path) and isinstance(new, Path)
    proc = _start_paused(new, out, "aside")
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=DEADLINE_S)
    assert not (out / "check.csv").exists() and _pending(out)  # the killed commit had moved the earlier file aside
    # the next command in the folder (another one) puts the earlier run back before it does anything else
    study = runs["new"]
    result = runner.invoke(app, ["pump", str(study), "-o", str(out), "--no-plots"])
    assert result.exit_code == 0, result.output
    assert "restored the files of the earlier check run" in result.output
    _assert_earlier_run(runs)
    assert _pending(out) == [] and "pump" in read_manifest(out)["runs"]


def test_a_kill_after_the_first_file_landed_is_completed_by_the_next_run(runs: dict[str, object]) -> None:
    out, new = runs["out"], runs["new"]
    assert isinstance(out, Path) and isinstance(new, Path)
    proc = _start_paused(new, out, "landing")
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=DEADLINE_S)
    # the manifest still names the earlier run until the next run completes the commit it finds
    assert read_manifest(out)["runs"]["check"] == runs["entry"]
    result = runner.invoke(app, ["check", str(new), "-o", str(out.parent / "elsewhere"), "--no-plots"])
    assert result.exit_code in (0, 1)  # a run in another folder does not touch this one
    assert _pending(out)
    result = runner.invoke(app, ["report", str(out)])
    assert result.exit_code == 0, result.output
    _assert_new_run(runs)
    assert _pending(out) == []


def test_a_second_kill_during_the_recovery_is_recovered_by_the_run_after(runs: dict[str, object]) -> None:
    """The recovery is itself a commit of the same record: killed again, the next run ends it the same way."""
    from vdesign.io import _recover

    out, new = runs["out"], runs["new"]
    assert isinstance(out, Path) and isinstance(new, Path)
    proc = _start_paused(new, out, "aside")
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=DEADLINE_S)
    staging = _pending(out)[0]
    record = json.loads((staging / "commit.json").read_text())
    # the recovery moved one replaced file back, then died: a repeat puts the rest back, the first stays
    first = record["aside"][0]
    os.replace(staging / ".replaced" / first, out / first)
    done, note = _recover(staging)
    assert done and note is not None and "restored" in note
    _assert_earlier_run(runs)


def test_an_error_while_the_files_land_puts_the_earlier_run_back(runs: dict[str, object], monkeypatch) -> None:
    """A file system error after the first file landed (ENOSPC on a rename that needs a new folder block)."""
    out, new = runs["out"], runs["new"]
    assert isinstance(out, Path) and isinstance(new, Path)
    listing = sorted(p.name for p in out.iterdir())
    real = os.replace
    landed: list[str] = []

    def replace(src, dst):  # type: ignore[no-untyped-def]
        if Path(src).parent.name.startswith(".vdesign-run-") and Path(dst).parent == out:
            if landed:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(dst))
            landed.append(str(dst))
        return real(src, dst)

    monkeypatch.setattr(os, "replace", replace)
    result = runner.invoke(app, ["check", str(new), "-o", str(out), "--no-plots"])
    monkeypatch.undo()
    assert result.exit_code == 2 and "No space left on device" in result.output, result.output
    assert landed  # the error came after a file had landed
    _assert_earlier_run(runs)
    assert sorted(p.name for p in out.iterdir()) == listing


def test_a_record_that_is_not_ours_moves_nothing(tmp_path: Path) -> None:
    """A staging folder whose record names paths outside the folder, or is no record, is dropped untouched."""
    from vdesign.io import _recover

    out = tmp_path / "out"
    staging = out / ".vdesign-run-1"
    (staging / ".replaced").mkdir(parents=True)
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    for text in ('{"phase": "prepare", "land": [], "aside": ["../victim.txt"], "stale": []}', "[]", "{", ""):
        (staging / "commit.json").write_text(text)
        assert _recover(staging) == (True, None)
    assert victim.read_text() == "keep" and not (out / MANIFEST).exists()


# ------------------------------------------------------------------ a signal during the work of a robust run
ROBUST = (
    STUDY.format(speed="1450 rpm").replace('name = "hup_pump"', 'name = "tol_pump"')
    + '[uncertainty]\nseed = 2\n[uncertainty.inputs]\n"pump.speed" = { dist = "normal", std = "30 rpm" }\n'
    + '"load.mass" = { dist = "uniform", low = "30 kg", high = "50 kg" }\n'
)
ROBUST_TABLES = ("robust.csv", "yield.csv", "quantiles.csv", "robust_sensitivity.csv")


def _descendants(pid: int) -> set[int]:
    """Every descendant pid of ``pid`` (from /proc)."""
    parents: dict[int, list[int]] = {}
    for entry in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = entry.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        parents.setdefault(int(fields[1]), []).append(int(entry.parent.name))
    found, todo = set(), [pid]
    while todo:
        for child in parents.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc to find the workers")
@pytest.mark.parametrize(("executor", "sig"), [("local", signal.SIGINT), ("dask", signal.SIGTERM)])
def test_a_signal_during_a_robust_run_keeps_the_journal_and_resumes_to_the_same_bytes(
    tmp_path: Path, executor: str, sig: int
) -> None:
    from vdesign.batch.engine import read_journal
    from vdesign.batch.robust import JOURNAL

    study = tmp_path / "tol.toml"
    study.write_text(ROBUST)
    args = ["-n", "400", "--no-plots", "--workers", "2", "--executor", executor]
    reference = runner.invoke(app, ["robust", str(study), "-o", str(tmp_path / "ref"), *args])
    assert reference.exit_code == 0, reference.output
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "vdesign", "robust", str(study), "-o", str(out), *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    journal = out / JOURNAL
    deadline = time.monotonic() + DEADLINE_S
    while not (journal.is_file() and journal.stat().st_size > 0):
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        assert time.monotonic() < deadline, "no sample was journaled in time"
        time.sleep(0.05)
    workers = _descendants(proc.pid)
    proc.send_signal(sig)
    proc.wait(timeout=DEADLINE_S)
    assert proc.returncode == (130 if sig == signal.SIGINT else 128 + signal.SIGTERM)
    deadline = time.monotonic() + 60  # the pool is ended before the parent exits; Dask's nannies follow their pipe
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    survivors = [p for p in workers if _alive(p)]
    for pid in survivors:
        os.kill(pid, signal.SIGKILL)
    assert survivors == []
    finished = len(read_journal(journal))
    assert 0 < finished and not (out / "robust.csv").exists()  # interrupted mid-run: nothing committed
    resumed = runner.invoke(app, ["robust", str(study), "-o", str(out), *args, "--resume"])
    assert resumed.exit_code == 0, resumed.output
    assert read_manifest(out)["runs"]["robust"]["resumed"] == finished
    for name in ROBUST_TABLES:
        assert (out / name).read_bytes() == (tmp_path / "ref" / name).read_bytes(), name
