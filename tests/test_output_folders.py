"""Output folders, locks, manifests, workers, writers.

Each test tries a class of inputs (hostile study names, unwritable output paths, manifests that are not ours,
formula-like CSV text, TOML text with control characters, kills of a real sweep). Expected values come from the
rule the test states (OWASP's CSV-injection advice, the TOML spec through ``tomllib``, POSIX file semantics), never
from the code's own output.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from vdesign.batch.engine import read_journal
from vdesign.cli import app
from vdesign.io import (
    LOCK,
    MANIFEST,
    OutputError,
    folder_name,
    open_run,
    output_dir,
    read_manifest,
    write_csv,
    write_manifest,
)

runner = CliRunner()
ROOT = Path(__file__).resolve().parent.parent
TEMPLATES = ROOT / "templates"
# a pump study unlike the thesis rig: 25 bar, 1450 rpm, six vanes on a 30 mm stator
PUMP_STUDY = """
name = {name}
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
SWEEP_STUDY = (
    PUMP_STUDY
    + """
[sweep]
evaluate = "pump"
[sweep.axes]
"pump.vane_count" = [3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14]
"pump.depth" = {{ start = "8 mm", stop = "30 mm", count = 200 }}
"""
)


def _study(tmp_path: Path, name: str = "wide_pump", text: str = PUMP_STUDY, file: str = "study.toml") -> Path:
    path = tmp_path / file
    path.write_text(text.format(name=tomli_w.dumps({"n": name})[4:].strip()), encoding="utf-8")
    return path


def _run(*args: object) -> object:
    return runner.invoke(app, [str(a) for a in args])


def _one_line_error(result: object, *needles: str) -> str:
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def _tree(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


# ------------------------------------------------------------------------------ 6: the study name as a path
HOSTILE_NAMES = [
    "../../x",
    "/tmp/vdesign_abs_name",
    "",
    ".",
    "..",
    "a/../../../b",
    "two\nlines",
    "tab\there",
    "C:\\Windows\\x",
    "CON",
    " ",
    "...",
    "名前/../..",
    "x" * 400,
    "\u202eevil",
    "-rf",
    ".hidden",
]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.text(min_size=0, max_size=300) | st.sampled_from(HOSTILE_NAMES))
def test_the_default_folder_of_any_name_is_one_level_below_out(name: str, tmp_path: Path) -> None:
    with tempfile.TemporaryDirectory(dir=tmp_path) as work, contextlib.chdir(work):
        try:
            folder = output_dir(None, name)
        except OutputError as exc:
            # refused only when nothing usable is left: no letter or digit in the name
            assert not any(c.isalnum() for c in name), name
            assert "\n" not in str(exc)
            return
        # POSIX path rules: one component below out/, not '.', '..' or hidden, no control characters
        assert folder.resolve().parent == (Path(work) / "out").resolve()
        assert folder.name not in ("", ".", "..") and not folder.name.startswith(".")
        assert all(c.isprintable() and c not in "/\\" for c in folder.name)
        assert len(folder.name.encode()) <= 100
        assert {p.relative_to(work) for p in Path(work).rglob("*")} == {Path("out"), Path("out") / folder.name}


@given(st.from_regex(r"[A-Za-z0-9][A-Za-z0-9_-]{0,40}[A-Za-z0-9]", fullmatch=True))
def test_a_plain_name_is_its_own_folder(name: str) -> None:
    assert folder_name(name) == name or name.upper() in ("CON", "PRN", "AUX", "NUL")


@pytest.mark.parametrize("name", HOSTILE_NAMES)
def test_a_hostile_study_name_writes_nothing_outside_out(name: str, tmp_path: Path, monkeypatch) -> None:
    (tmp_path / "in").mkdir()
    study = _study(tmp_path / "in", name)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    before = _tree(tmp_path)
    result = _run("pump", study)
    new = _tree(tmp_path) - before
    if result.exit_code == 2:
        _one_line_error(result)
        assert not [p for p in new if p.is_file()]
    else:
        assert result.exit_code == 0, result.output
        assert all(p.is_relative_to(work / "out") for p in new)
        folders = {p.relative_to(work / "out").parts[0] for p in new - {work / "out"}}
        assert len(folders) == 1 and not folders.pop().startswith(".")
    assert not Path("/tmp/vdesign_abs_name").exists()


# ----------------------------------------------------------------------- 13: output paths that cannot be
def test_an_output_path_that_is_a_file_or_below_one_exits_2(tmp_path: Path) -> None:
    study = _study(tmp_path)
    afile = tmp_path / "afile"
    afile.write_text("keep")
    for out, needle in [(afile, "is not a folder"), (afile / "sub", "is a file"), (afile / "a" / "b", "is a file")]:
        _one_line_error(_run("pump", study, "-o", out), str(out), needle)
    assert afile.read_text() == "keep"
    for device in ("/dev/null", "/dev/full"):
        _one_line_error(_run("pump", study, "-o", device), device, "not a folder")


def _make_unwritable(folder: Path, how: str) -> contextlib.AbstractContextManager[None]:
    @contextlib.contextmanager
    def chmod():
        if os.geteuid() == 0:
            pytest.skip("root writes into a mode-555 folder")
        folder.chmod(0o555)
        try:
            yield
        finally:
            folder.chmod(0o755)

    @contextlib.contextmanager
    def immutable():
        if not shutil.which("chattr") or subprocess.run(["chattr", "+i", str(folder)]).returncode != 0:
            pytest.skip("chattr +i is not available here")
        try:
            yield
        finally:
            subprocess.run(["chattr", "-i", str(folder)], check=True)

    @contextlib.contextmanager
    def read_only_mount():
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(folder)]).returncode != 0:
            pytest.skip("cannot mount a tmpfs here")
        try:
            yield
        finally:
            subprocess.run(["umount", str(folder)], check=True)

    return {"chmod": chmod, "immutable": immutable, "read-only": read_only_mount}[how]()


@pytest.mark.parametrize("how", ["chmod", "immutable", "read-only"])
def test_an_unwritable_output_folder_exits_2_naming_it(tmp_path: Path, how: str) -> None:
    study = _study(tmp_path)
    out = tmp_path / "locked"
    out.mkdir()
    with _make_unwritable(out, how):
        _one_line_error(_run("pump", study, "-o", out), str(out))
        assert list(out.iterdir()) == []


def test_an_immutable_result_file_leaves_the_earlier_run_whole(tmp_path: Path) -> None:
    study = _study(tmp_path)
    out = tmp_path / "o"
    assert _run("pump", study, "-o", out).exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    target = out / "pump_summary.csv"
    if not shutil.which("chattr") or subprocess.run(["chattr", "+i", str(target)]).returncode != 0:
        pytest.skip("chattr +i is not available here")
    try:
        changed = _study(tmp_path, "wide_pump", PUMP_STUDY.replace("1450 rpm", "1500 rpm"), "changed.toml")
        _one_line_error(_run("pump", changed, "-o", out), str(target))
    finally:
        subprocess.run(["chattr", "-i", str(target)], check=True)
    # all or nothing: the earlier run's files, byte for byte, and no staging or temporary file
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


@pytest.mark.parametrize("where", ["replace", "write"])
def test_a_full_disk_exits_2_and_leaves_no_partial_file(tmp_path: Path, monkeypatch, where: str) -> None:
    study = _study(tmp_path)
    out = tmp_path / "o"
    assert _run("pump", study, "-o", out).exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    full = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    if where == "replace":
        real = os.replace

        def replace(src, dst):
            if str(dst).endswith(".csv"):
                raise full
            return real(src, dst)

        monkeypatch.setattr(os, "replace", replace)
    else:
        import matplotlib.figure

        def savefig(self, *args, **kwargs):
            Path(args[0]).write_bytes(b"\x89PNG half")  # what a write cut short leaves
            raise full

        monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    changed = _study(tmp_path, "wide_pump", PUMP_STUDY.replace("1450 rpm", "1500 rpm"), "changed.toml")
    _one_line_error(_run("pump", changed, "-o", out), str(out), "No space left on device")
    monkeypatch.undo()
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_a_real_full_tmpfs_exits_2_and_leaves_no_file(tmp_path: Path) -> None:
    disk = tmp_path / "disk"
    disk.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=40k", "tmpfs", str(disk)]).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        study = _study(tmp_path)
        out = disk / "o"
        # the pump plot alone is about 70 kB: the 40 kB file system fills up during the run
        line = _one_line_error(_run("pump", study, "-o", out), str(out))
        assert "No space left on device" in line
        assert [p for p in disk.rglob("*") if p.is_file()] == []
    finally:
        subprocess.run(["umount", str(disk)], check=True)


# ------------------------------------------------------------------------------------ 8: the folder lock
def test_a_second_writer_is_refused_naming_the_folder_and_pid(tmp_path: Path) -> None:
    study = _study(tmp_path)
    out = tmp_path / "o"
    sweep = _study(tmp_path, "wide_sweep", SWEEP_STUDY, "sweep.toml")
    with open_run(out, "x", "sweep"):
        for command, path in (("pump", study), ("check", study), ("sweep", sweep), ("simulate", study)):
            _one_line_error(_run(command, path, "-o", out), str(out), f"pid {os.getpid()}", "in use")
    assert _run("pump", study, "-o", out).exit_code == 0
    assert not (out / LOCK).exists()


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_stale_lock_is_taken_over(tmp_path: Path) -> None:
    study = _study(tmp_path)
    # (a) a lock file left by a process that died; (b) the lock of a process killed while it held it
    out = tmp_path / "a"
    out.mkdir()
    (out / LOCK).write_text(f"{_dead_pid()} sweep 2026-01-01T00:00:00Z\n")
    assert _run("pump", study, "-o", out).exit_code == 0
    out = tmp_path / "b"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            f"from vdesign.io import open_run\nwith open_run({str(out)!r}, 'x', 'sweep'):\n"
            "    print('held', flush=True)\n    import time; time.sleep(60)",
        ],  # fmt: skip
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout.readline().strip() == "held"
    _one_line_error(_run("pump", study, "-o", out), f"pid {holder.pid}")
    holder.kill()
    holder.wait()
    assert (out / LOCK).exists() and (out / f".vdesign-run-{holder.pid}").is_dir()
    assert _run("pump", study, "-o", out).exit_code == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(read_manifest(out)["runs"]["pump"]["files"] + [MANIFEST])


def test_a_hostile_lock_file_is_refused_not_followed(tmp_path: Path) -> None:
    study = _study(tmp_path)
    victim = tmp_path / "victim"
    victim.write_text("keep")
    for kind in ("symlink", "folder"):
        out = tmp_path / kind
        out.mkdir()
        if kind == "symlink":
            (out / LOCK).symlink_to(victim)
        else:
            (out / LOCK).mkdir()
        _one_line_error(_run("pump", study, "-o", out), str(out))
    assert victim.read_text() == "keep"


def _children(pid: int) -> set[int]:
    """Every descendant pid of ``pid`` (from /proc)."""
    parents: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError, ValueError, IndexError):
            fields = stat.read_text().rsplit(")", 1)[1].split()
            parents.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = set(), [pid]
    while todo:
        for child in parents.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _start_sweep(study: Path, out: Path, *args: str) -> tuple[subprocess.Popen, set[int]]:
    """A real ``vdesign sweep`` in its own process, once it has journaled a row (its workers are busy)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "vdesign", "sweep", str(study), "-o", str(out), *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    journal = out / "sweep_journal.jsonl"
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and not (journal.is_file() and journal.stat().st_size > 0):
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.02)
    return proc, _children(proc.pid)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc to find the workers")
@pytest.mark.parametrize(("how", "executor"), [("kill", "local"), ("kill", "dask")])
def test_a_killed_sweep_leaves_no_worker(tmp_path: Path, how: str, executor: str) -> None:
    study = _study(tmp_path, "wide_sweep", SWEEP_STUDY)
    out = tmp_path / "o"
    proc, workers = _start_sweep(study, out, "--workers", "2", "--executor", executor)
    assert len(workers) >= 2, workers
    proc.send_signal(signal.SIGKILL if how == "kill" else signal.SIGTERM)
    proc.wait(timeout=30)
    deadline = time.monotonic() + 15  # the kernel's parent-death signal is immediate; the watchdog polls 0.5 s
    while time.monotonic() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.1)
    survivors = [p for p in workers if _alive(p)]
    for pid in survivors:
        os.kill(pid, signal.SIGKILL)
    assert survivors == []
    # the kill landed mid-sweep: some of the 12 x 200 points are journaled, not all, and no sweep.csv yet
    finished = len(read_journal(out / "sweep_journal.jsonl"))
    assert 0 < finished < 2400 and not (out / "sweep.csv").exists()


def test_a_second_sweep_is_refused_and_sigterm_leaves_a_resumable_journal(tmp_path: Path) -> None:
    study = _study(tmp_path, "wide_sweep", SWEEP_STUDY.replace("count = 200", "count = 50"))
    out = tmp_path / "o"
    proc, workers = _start_sweep(study, out, "--workers", "2")
    # a second sweep into the same folder while the first runs is refused, naming the folder and the pid
    _one_line_error(_run("sweep", study, "-o", out, "--workers", "2"), str(out), f"pid {proc.pid}")
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=30)
    assert proc.returncode == 128 + signal.SIGTERM and "terminated" in proc.stderr.read()
    time.sleep(1.0)  # the pool was terminated before the parent exited: no parent-death wait needed
    assert [p for p in workers if _alive(p)] == []
    finished = len(read_journal(out / "sweep_journal.jsonl"))
    result = _run("sweep", study, "-o", out, "--resume", "--workers", "2")
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(out / "sweep.csv")
    assert len(frame) == 600 and frame["key"].is_unique
    assert read_manifest(out)["runs"]["sweep"]["resumed"] == finished


def test_the_dask_local_cluster_does_not_listen_on_8787() -> None:
    from vdesign.batch.executors import DaskExecutor

    probe = socket.socket()
    try:
        probe.bind(("127.0.0.1", 8787))
        free = True
    except OSError:
        free = False
    finally:
        probe.close()
    dask = DaskExecutor(workers=1)
    try:
        scheduler = dask._cluster.scheduler
        ports = {s.getsockname()[1] for s in scheduler.http_server._sockets.values()}
        hosts = {s.getsockname()[0] for s in scheduler.http_server._sockets.values()}
        assert 8787 not in ports and hosts <= {"127.0.0.1"}
        if free:  # nothing of ours took the default dashboard port
            probe = socket.socket()
            probe.bind(("127.0.0.1", 8787))
            probe.close()
    finally:
        dask.close()


# ----------------------------------------------------------------------------------- 8 / 15: the manifest
def test_commands_keep_their_own_entries_and_a_rerun_replaces_only_its_own(tmp_path: Path) -> None:
    study = _study(tmp_path)
    out = tmp_path / "o"
    assert _run("pump", study, "-o", out).exit_code == 0
    assert _run("check", study, "-o", out).exit_code in (0, 1)
    runs = read_manifest(out)["runs"]
    # the files each command writes (the CLI contract) plus its plot
    assert runs["pump"]["files"] == ["pump_curve.csv", "pump_curve.png", "pump_ripple.csv", "pump_summary.csv"]
    assert runs["check"]["files"] == ["check.csv", "check.png", "drive.csv"]  # drive.csv: the motor sizing
    first = runs["check"]["created_utc"], runs["pump"]
    time.sleep(1.1)
    assert _run("pump", study, "-o", out).exit_code == 0
    again = read_manifest(out)["runs"]
    assert again["check"]["created_utc"] == first[0] and again["pump"]["created_utc"] > first[1]["created_utc"]
    on_disk = sorted(p.name for p in out.iterdir())
    assert on_disk == sorted({*again["pump"]["files"], *again["check"]["files"], MANIFEST})


def test_a_run_of_another_study_keeps_the_other_commands_files(tmp_path: Path) -> None:
    # the stale rule: only files an earlier run of the SAME command wrote are removed
    out = tmp_path / "o"
    first = _study(tmp_path)
    assert _run("pump", first, "-o", out).exit_code == 0
    assert _run("check", first, "-o", out).exit_code in (0, 1)
    check_files = read_manifest(out)["runs"]["check"]["files"]
    (out / "my_notes.txt").write_text("mine")  # a file no manifest lists is never touched
    other = _study(tmp_path, "wide_pump", PUMP_STUDY.replace("25 bar", "40 bar"), "other.toml")
    result = _run("pump", other, "-o", out)
    assert result.exit_code == 0
    notes = [line for line in result.output.splitlines() if line.startswith("note: ")]
    assert len(notes) == 1 and "check run of another study" in notes[0] and "kept" in notes[0]
    runs = read_manifest(out)["runs"]
    assert sorted(runs) == ["check", "pump"] and runs["check"]["files"] == check_files
    assert runs["pump"]["study"]["sha256"] != runs["check"]["study"]["sha256"]  # each entry names its own study
    listed = {*runs["pump"]["files"], *runs["check"]["files"]}
    assert sorted(p.name for p in out.iterdir()) == sorted([*listed, MANIFEST, "my_notes.txt"])


def test_check_of_design_best_in_the_designs_folder_keeps_the_design(tmp_path: Path) -> None:
    # the new user's path: design, then check the chosen pump into the same folder (a different study: the
    # design_best.toml the design wrote); every file of the design run must still be there afterwards
    study = ROOT / "tests" / "data" / "feed_axis.toml"  # a new user's oil feed axis, not the thesis rig
    out = tmp_path / "o"
    designed = _run("design", str(study), "-o", str(out), "--no-plots")
    assert designed.exit_code == 0, designed.output
    design_files = read_manifest(out)["runs"]["design"]["files"]
    assert "design_best.toml" in design_files and "design.csv" in design_files
    checked = _run("check", str(out / "design_best.toml"), "-o", str(out), "--no-plots")
    assert checked.exit_code in (0, 1), checked.output
    runs = read_manifest(out)["runs"]
    assert runs["design"]["files"] == design_files and all((out / f).is_file() for f in design_files)
    assert (out / "check.csv").is_file() and "check.csv" in runs["check"]["files"]
    # and a second check removes nothing of the design either
    again = _run("check", str(out / "design_best.toml"), "-o", str(out), "--no-plots")
    assert again.exit_code == checked.exit_code and all((out / f).is_file() for f in design_files)


def test_files_an_earlier_run_of_the_same_command_wrote_are_removed(tmp_path: Path) -> None:
    study = _study(tmp_path)
    out = tmp_path / "o"
    assert _run("pump", study, "-o", out).exit_code == 0
    data = json.loads((out / MANIFEST).read_text())
    for extra in ("old_table.csv", "old_plot.png"):
        (out / extra).write_text("from an earlier version")
        data["runs"]["pump"]["files"].append(extra)
    (out / MANIFEST).write_text(json.dumps(data))
    result = _run("pump", study, "-o", out)
    assert result.exit_code == 0
    assert "old_plot.png, old_table.csv" in result.output
    assert not (out / "old_table.csv").exists() and not (out / "old_plot.png").exists()


def test_the_flat_manifest_of_earlier_versions_reads_as_one_run(tmp_path: Path) -> None:
    flat = {"command": "design", "files": ["design.csv"], "study": {"name": "s", "source": "s.toml", "sha256": "0"}}
    (tmp_path / MANIFEST).write_text(json.dumps(flat))
    assert read_manifest(tmp_path) == {"format": 2, "runs": {"design": flat}}
    assert read_manifest(tmp_path / "nowhere") == {"format": 2, "runs": {}}
    # a run of another command (and study) keeps it, with its listed file; the same command replaces it
    (tmp_path / "design.csv").write_text("x")
    write_manifest(tmp_path, "pump", None, [])
    assert sorted(read_manifest(tmp_path)["runs"]) == ["design", "pump"] and (tmp_path / "design.csv").exists()
    write_manifest(tmp_path, "design", None, [])
    assert read_manifest(tmp_path)["runs"]["design"]["files"] == [] and not (tmp_path / "design.csv").exists()


BAD_MANIFESTS = [
    "[]",
    '"text"',
    "3",
    "null",
    "{",
    "{}",
    '{"format": 3, "runs": {}}',
    '{"format": 2, "runs": []}',
    '{"format": 2, "runs": {"pump": 1}}',
    '{"command": "pump", "files": "a.csv"}',
    '{"command": "pump", "files": ["../outside.csv"]}',
    '{"command": "pump", "files": ["/etc/hostname"]}',
    '{"format": 2, "runs": {"pump": {"files": ["C:/x"]}}}',
    "[" * 100000,
    '{"format": 2, "runs": {"": {"files": []}}}',  # a run without a command name (the report keyed on it)
    '{"format": 2, "runs": {" \\t": {"files": []}}}',
    '{"command": "", "files": []}',
]


@pytest.mark.parametrize("text", BAD_MANIFESTS, ids=range(len(BAD_MANIFESTS)))
def test_a_manifest_that_is_not_ours_is_one_line_and_nothing_is_deleted(tmp_path: Path, text: str) -> None:
    out = tmp_path / "o"
    out.mkdir()
    (out / MANIFEST).write_text(text)
    (tmp_path / "outside.csv").write_text("keep")
    with pytest.raises(OutputError) as caught:
        read_manifest(out)
    assert "\n" not in str(caught.value) and MANIFEST in str(caught.value)
    _one_line_error(_run("pump", _study(tmp_path), "-o", out), MANIFEST)
    assert (tmp_path / "outside.csv").read_text() == "keep" and (out / MANIFEST).read_text() == text


def test_a_manifest_that_is_a_folder_or_a_pipe_is_refused(tmp_path: Path) -> None:
    (tmp_path / "a" / MANIFEST).mkdir(parents=True)
    (tmp_path / "b").mkdir()
    os.mkfifo(tmp_path / "b" / MANIFEST)
    for folder in ("a", "b"):
        with pytest.raises(OutputError, match="not a regular file"):
            read_manifest(tmp_path / folder)


# --------------------------------------------------------------------------------- 11: CSV formula injection
FORMULA_CHARS = ("=", "+", "-", "@", "\t", "\r")


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    texts=st.lists(
        st.tuples(st.sampled_from(["", "", *FORMULA_CHARS]), st.text(st.characters(exclude_categories=("Cs",)))).map(
            "".join
        ),
        min_size=1,
        max_size=6,
    ),
    numbers=st.lists(st.floats(allow_nan=False, allow_infinity=False, width=32), min_size=1, max_size=6),
)
def test_formula_like_text_is_quoted_and_numbers_stay_numbers(tmp_path: Path, texts, numbers) -> None:
    n = min(len(texts), len(numbers))
    frame = pd.DataFrame({"note": texts[:n], "value_mm": numbers[:n], "count": list(range(-n, 0))})
    path = write_csv(frame, tmp_path / "t.csv")
    back = pd.read_csv(path, dtype={"note": str}, keep_default_na=False)
    # OWASP CSV injection: a text cell starting with = + - @ tab or CR is prefixed with a single quote
    # (and a bare CR inside text is a newline, so that the cell is quoted: RFC 4180 rows end at CR or LF)
    lf = [t.replace("\r\n", "\n").replace("\r", "\n") for t in texts[:n]]
    expected = ["'" + t if raw.startswith(FORMULA_CHARS) else t for raw, t in zip(texts, lf, strict=False)]
    assert list(back["note"]) == expected
    assert np.allclose(back["value_mm"], numbers[:n], rtol=1e-8, atol=0)
    assert list(back["count"]) == list(range(-n, 0))


def test_formula_like_text_in_a_sweep_input_column_is_quoted(tmp_path: Path) -> None:
    frame = pd.DataFrame({"trajectory.offset": ["-5 mm", "=cmd|'/c calc'!A1", "5 mm"], "x_mm": [-1.5, 2.0, -3.0]})
    text = write_csv(frame, tmp_path / "s.csv").read_text().splitlines()
    # RFC 4180: a cell is quoted only when it holds a comma, quote or line break; these do not
    assert text[1:] == ["'-5 mm,-1.5", "'=cmd|'/c calc'!A1,2", "5 mm,-3"]


# ---------------------------------------------------------------------------------------- 11: init
@pytest.mark.parametrize(
    "template",
    ["../../x", "/etc/passwd", "prototype.toml", "../templates/prototype", "..", "", "proto\ntype", "report", "a/b"],
)
def test_a_template_is_a_name_not_a_path(tmp_path: Path, template: str) -> None:
    target = tmp_path / "new.toml"
    _one_line_error(_run("init", target, "--template", template), "unknown template")
    assert not target.exists()


def test_init_writes_the_template_and_refuses_what_is_not_a_study_file(tmp_path: Path) -> None:
    target = tmp_path / "deep" / "new.toml"
    assert _run("init", target, "--template", "design").exit_code == 0
    assert target.read_bytes() == (TEMPLATES / "design.toml").read_bytes()
    _one_line_error(_run("init", target), "exists")
    assert _run("init", target, "--force").exit_code == 0
    assert target.read_bytes() == (TEMPLATES / "prototype.toml").read_bytes()
    afile = tmp_path / "afile"
    afile.write_text("keep")
    cases = [
        (tmp_path, "is a folder"),
        ("/dev/full", "not a regular file"),
        ("/dev/null", "not a regular file"),
        (afile / "x.toml", "is a file"),
        (afile / "a" / "x.toml", "is a file"),
    ]
    for path, needle in cases:
        _one_line_error(_run("init", path, "--force"), str(path), needle)
    assert afile.read_text() == "keep"


# ----------------------------------------------------------------------------------- 10: design_best.toml
@pytest.fixture(scope="module")
def design_case(tmp_path_factory):
    """A design unlike the thesis rig: a 32 mm bore, 25 kg, 3 mm at 2 Hz."""
    from vdesign.sizing import run_design
    from vdesign.study import load_study

    path = tmp_path_factory.mktemp("design") / "own_design.toml"
    path.write_text(OWN_DESIGN.format(base=(ROOT / "studies" / "prototype_design.toml").as_posix()))
    study = load_study(path)
    return study, run_design(study)


OWN_DESIGN = """
extends = "{base}"
name = "own_design"
description = "32 mm bore, 25 kg"
[cylinder]
bore = "32 mm"
volume_a0 = "6e-5 m^3"
volume_b0 = "6e-5 m^3"
[load]
mass = "25 kg"
[requirements]
amplitude = "3 mm"
frequency = "2 Hz"
[design]
vane_counts = [4, 6]
"""


@settings(max_examples=60, deadline=None)
@given(
    notes=st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=80),
    description=st.text(alphabet=st.characters(blacklist_categories=("Cs",)), min_size=1, max_size=40),
    source=st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=40),
)
def test_design_best_toml_reads_back_any_text(design_case, notes: str, description: str, source: str) -> None:
    from vdesign.sizing.verify import best_study_text
    from vdesign.study import parse_study

    study, result = design_case
    text = best_study_text(result, study.model_copy(update={"notes": notes, "description": description,
                                                             "source": source}))  # fmt: skip
    data = tomllib.loads(text)  # the TOML spec, through the standard library's parser
    assert data.get("notes", "") == notes
    assert data["description"] == "Best design for " + description
    assert data["pump"]["vane_count"] in (4, 5, 6)
    parse_study(data, name="best")


def test_design_writes_a_whole_folder_or_none(design_case, tmp_path: Path, monkeypatch) -> None:
    study_path = tmp_path / "s.toml"
    text = OWN_DESIGN.format(base=(ROOT / "studies" / "prototype_design.toml").as_posix())
    study_path.write_text(
        text.replace(
            'description = "32 mm bore, 25 kg"', 'description = "32 mm bore,\\t25 kg"\nnotes = """two\nlines"""'
        )
    )
    out = tmp_path / "o"
    result = _run("design", study_path, "-o", out)
    assert result.exit_code in (0, 1), result.output
    best = tomllib.loads((out / "design_best.toml").read_text())
    assert best["notes"] == "two\nlines" and best["description"] == "Best design for 32 mm bore,\t25 kg"
    assert _run("check", out / "design_best.toml", "-o", tmp_path / "c").exit_code == 0
    # a failure after the optimisation (here: the verification) leaves the earlier run's folder whole
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def boom(*args, **kwargs):
        raise RuntimeError("verification crashed")

    monkeypatch.setattr("vdesign.sizing.run_verification", boom)
    assert _run("design", study_path, "-o", out).exit_code == 3
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
