"""Journals and resume: one file name per command, keys that tell apart every input of a row, files found next
to the study, journals that are plain files.

Expected rows come from independent runs in the test (the same study and schedule run fresh in a folder of
its own), never from numbers copied from the code's output. The studies are pumps unlike the thesis rig.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from vdesign.batch import engine, evaluators
from vdesign.batch.engine import RUN_KEY, Point, journal_keys, read_journal
from vdesign.batch.executors import SerialExecutor
from vdesign.batch.robust import JOURNAL as ROBUST_JOURNAL
from vdesign.batch.sweep import JOURNAL, grid_points, run_sweep
from vdesign.cli import app
from vdesign.io import OUTPUT_FILES, file_owner, open_run, read_manifest

runner = CliRunner()

# an oil pump of seven vanes at 40 bar, 32 mm bore, with a tolerance study (unlike the thesis rig)
ROBUST = """
name = "tol_pump"
[pump]
stator_radius = "24 mm"
rotor_radius = "22.5 mm"
vane_width = "2.5 mm"
depth = "20 mm"
vane_count = 7
max_offset = "1.0 mm"
speed = "1450 rpm"
rated_pressure = "40 bar"
[fluid]
preset = "iso-vg-46"
[cylinder]
type = "double-rod"
bore = "32 mm"
rod = "16 mm"
stroke = "200 mm"
[load]
mass = "25 kg"
viscous = "900 N*s/m"
{profile}
[trajectory]
type = "sine"
amplitude = "10 mm"
frequency = "2 Hz"
duration = "2 s"
[requirements]
amplitude = "10 mm"
frequency = "2 Hz"
max_pressure = "40 bar"
stator_force_limit = "600 N"
stator_bandwidth = "12 Hz"
stator_moving_mass = "120 g"
shaft_radius = "8 mm"
[uncertainty]
seed = 5
[uncertainty.inputs]
"pump.speed" = {{ dist = "normal", std = "30 rpm" }}
"load.mass" = {{ dist = "uniform", low = "20 kg", high = "30 kg" }}
"""
PROFILE = '[[load.profile]]\nfile = "prof.csv"\n'
SWEEP = """
[sweep]
evaluate = "pump"
[sweep.axes]
"pump.vane_count" = [5, 7, 9]
"pump.depth" = { start = "12 mm", stop = "24 mm", count = 3 }
"""


def _cli(*args: object) -> object:
    return runner.invoke(app, [str(a) for a in args])


def _ok(*args: object) -> object:
    result = _cli(*args)
    assert result.exit_code == 0, result.output
    return result


def _one_line(result: object, *needles: str) -> str:
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def _study(folder: Path, profile: str | None = None, extra: str = "", name: str = "study.toml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    if profile is not None:
        (folder / "prof.csv").write_text(profile, encoding="utf-8")
    path = folder / name
    path.write_text(ROBUST.format(profile=PROFILE if profile is not None else "") + extra, encoding="utf-8")
    return path


def _robust(study: Path, out: Path, *args: str) -> object:
    return _ok("robust", study, "-o", out, "--no-plots", "--executor", "serial", *args)


# a push of 300 N (here) or 900 N (the other folder's file of the same name), from 0.2 s on
NEAR = "time_s,force_N\n0,0\n0.2,0\n0.2,300\n10,300\n"
FAR = "time_s,force_N\n0,0\n0.2,0\n0.2,900\n10,900\n"


# -------------------------------------------------------------------------------- one owner per file name
def test_every_file_name_belongs_to_one_command_and_every_writing_command_is_registered() -> None:
    owners: dict[str, str] = {}
    for command, names in OUTPUT_FILES.items():
        for name in names:
            assert name not in owners, f"{name} is written by {owners.get(name)} and {command}"
            owners[name] = command
    commands = {c.name or c.callback.__name__ for c in app.registered_commands}
    assert commands - {"init"} == set(OUTPUT_FILES)  # init writes the study file it is given, not a folder


def test_a_command_cannot_write_another_commands_file(tmp_path: Path) -> None:
    for command, names in OUTPUT_FILES.items():
        other = next(c for c in OUTPUT_FILES if c != command)
        with open_run(tmp_path / command, command, other) as run:
            for name in sorted(names):
                with pytest.raises(ValueError, match=f"{name} is a file of vdesign {command}"):
                    run.file(name)
            with pytest.raises(ValueError, match="is not one of the files"):
                run.file("unlisted.csv")  # a registered command writes only its own names
    assert file_owner("robust_sensitivity.csv") == "robust" and file_owner("sensitivity.csv") == "design"


def test_sweep_and_robust_in_one_folder_keep_each_others_journal_and_tables(tmp_path: Path) -> None:
    study = _study(tmp_path / "s", extra=SWEEP)
    out = tmp_path / "o"
    _ok("sweep", study, "-o", out, "--executor", "serial")
    sweep_journal = (out / JOURNAL).read_bytes()
    result = _robust(study, out, "-n", "24")
    assert "[sweep] is not applied" in result.output
    assert (out / JOURNAL).read_bytes() == sweep_journal and (out / ROBUST_JOURNAL).is_file()
    assert not (out / "sensitivity.csv").exists() and (out / "robust_sensitivity.csv").is_file()
    runs = read_manifest(out)["runs"]
    assert JOURNAL in runs["sweep"]["files"] and ROBUST_JOURNAL in runs["robust"]["files"]
    # the sweep's finished points are all still there to resume (9 points, none failed)
    _ok("sweep", study, "-o", out, "--executor", "serial", "--resume")
    assert read_manifest(out)["runs"]["sweep"]["resumed"] == 9
    _ok("report", out)


# ------------------------------------------------------------------------------------- keys of the journal
def test_the_journal_key_tells_apart_evaluators_versions_files_and_warm_start_context(tmp_path: Path, monkeypatch):
    base = {"name": "k", "load": {"profile": [{"file": "prof.csv"}]}}
    points = grid_points(base, {"pump.depth": [f"{10 + i} mm" for i in range(20)]})
    source = str(tmp_path / "study.toml")
    (tmp_path / "prof.csv").write_text(NEAR)
    keys = {e: journal_keys(points, base, e, source) for e in ("pump", "design", "check", "check-verify")}
    assert len({tuple(k.values()) for k in keys.values()}) == 4  # each evaluator its own rows
    assert journal_keys(points, base, "check", source) == keys["check"]  # and the same inputs the same keys
    (tmp_path / "prof.csv").write_text(FAR)  # the file a point reads, by content
    assert set(journal_keys(points, base, "check", source).values()).isdisjoint(keys["check"].values())
    (tmp_path / "prof.csv").write_text(NEAR)
    import vdesign.io

    # package versions: a newer solver may give other rows
    monkeypatch.setattr(vdesign.io, "_versions", lambda names: {n: "0.0-other" for n in names})
    assert set(journal_keys(points, base, "check", source).values()).isdisjoint(keys["check"].values())
    monkeypatch.undo()
    # a design point is warm-started from the earlier points of its group: a change there changes its key,
    # and a point of another group keeps its key; a check sample is independent of its neighbours
    changed = [Point(0, (("pump.depth", "9 mm"),), "other"), *points[1:]]
    design = journal_keys(changed, base, "design", source)
    groups = engine.point_groups(points, "design")
    first, second = groups[0], groups[1]
    assert all(design[p.key] != keys["design"][p.key] for p in first[1:])
    assert all(design[p.key] == keys["design"][p.key] for p in second)
    check = journal_keys(changed, base, "check", source)
    assert all(check[p.key] == keys["check"][p.key] for p in points[1:])


def test_resume_after_the_evaluator_changed_publishes_no_row_of_the_other(tmp_path: Path) -> None:
    axes = '[sweep.axes]\n"pump.vane_count" = [5, 7]\n'
    study = _study(tmp_path / "s", extra='[sweep]\nevaluate = "pump"\n' + axes)
    out = tmp_path / "o"
    _ok("sweep", study, "-o", out, "--executor", "serial")
    assert "design_status" not in pd.read_csv(out / "sweep.csv")
    study.write_text(study.read_text().replace('evaluate = "pump"', 'evaluate = "design"'))
    result = _cli("sweep", study, "-o", out, "--executor", "serial", "--resume")
    assert result.exit_code in (0, 1), result.output  # 1: no design meets this requirement (a result, not a bug)
    assert read_manifest(out)["runs"]["sweep"]["resumed"] == 0
    frame = pd.read_csv(out / "sweep.csv")
    # every row is a design row: a design status, or the design's own failure (no pump summary columns)
    assert len(frame) == 2 and frame["status"].isin(["ok", "infeasible"]).all()
    assert "max_flow_L_min" not in frame or frame["max_flow_L_min"].isna().all()


def test_resume_with_verify_recomputes_samples_checked_without_it(tmp_path: Path) -> None:
    study = _study(tmp_path / "s")
    out = tmp_path / "o"
    _robust(study, out, "-n", "3")
    assert "verify_pass" not in pd.read_csv(out / "robust.csv")
    _robust(study, out, "-n", "3", "--verify", "--resume")
    entry = read_manifest(out)["runs"]["robust"]
    assert entry["verify"] is True and entry["resumed"] == 0
    frame = pd.read_csv(out / "robust.csv")
    assert "verify_pass" in frame and frame["verify_pass"].notna().all()
    # and back: the verified rows are not the unverified ones either
    _robust(study, out, "-n", "3", "--resume")
    assert read_manifest(out)["runs"]["robust"]["resumed"] == 0


def test_resume_after_an_edited_profile_recomputes_every_sample(tmp_path: Path) -> None:
    study = _study(tmp_path / "s", profile=NEAR)
    out = tmp_path / "o"
    _robust(study, out, "-n", "24")
    near = (out / "robust.csv").read_bytes()
    (tmp_path / "s" / "prof.csv").write_text(FAR)
    _robust(study, out, "-n", "24", "--resume")
    assert read_manifest(out)["runs"]["robust"]["resumed"] == 0
    fresh = _study(tmp_path / "fresh", profile=FAR)
    _robust(fresh, tmp_path / "ref", "-n", "24")
    assert (out / "robust.csv").read_bytes() == (tmp_path / "ref" / "robust.csv").read_bytes() != near


def test_reordered_cases_resume_with_the_numbers_of_the_new_order(tmp_path: Path) -> None:
    study = _study(tmp_path / "s", extra='[sweep]\nevaluate = "pump"\n')
    rows = [f"{n},{d}" for n in (5, 7, 9) for d in (12, 18, 24)]
    cases = tmp_path / "cases.csv"
    cases.write_text("pump.vane_count,pump.depth [mm]\n" + "\n".join(rows) + "\n")
    out = tmp_path / "o"
    _ok("sweep", study, "-o", out, "--cases", cases, "--executor", "serial")
    cases.write_text("pump.vane_count,pump.depth [mm]\n" + "\n".join(reversed(rows)) + "\n")
    _ok("sweep", study, "-o", out, "--cases", cases, "--executor", "serial", "--resume")
    assert read_manifest(out)["runs"]["sweep"]["resumed"] == 9  # a pump row does not depend on its position
    _ok("sweep", study, "-o", tmp_path / "ref", "--cases", cases, "--executor", "serial")
    assert (out / "sweep.csv").read_bytes() == (tmp_path / "ref" / "sweep.csv").read_bytes()
    assert pd.read_csv(out / "sweep.csv")["pump.vane_count"].tolist() == [9, 9, 9, 7, 7, 7, 5, 5, 5]


def test_a_point_that_failed_runs_again_on_resume(tmp_path: Path, monkeypatch) -> None:
    """A failure that does not come back (here: the first evaluation of one point fails) is retried."""
    study = _study(tmp_path / "s")
    from vdesign.study import load_study

    base = dict(load_study(study).raw)
    points = grid_points(base, {"pump.depth": ["12 mm", "18 mm", "24 mm"]})
    real = evaluators.EVALUATORS["pump"]
    calls: list[float] = []

    def flaky(point_study):  # type: ignore[no-untyped-def]
        calls.append(point_study.pump.depth)
        if len(calls) == 2:
            raise RuntimeError("a worker ran out of memory")
        return real(point_study)

    monkeypatch.setitem(evaluators.EVALUATORS, "pump", flaky)
    first = run_sweep(base, "f", points, SerialExecutor(), tmp_path, "pump", source=str(study))
    assert first.counts == {"ok": 2, "error": 1}
    again = run_sweep(base, "f", points, SerialExecutor(), tmp_path, "pump", resume=True, source=str(study))
    assert again.counts == {"ok": 3} and again.skipped == 2 and len(calls) == 4
    journal = read_journal(tmp_path / JOURNAL)
    assert all(row["status"] == "ok" and row[RUN_KEY] for row in journal.values())  # the retried row wins
    assert all(RUN_KEY not in row for row in again.rows)  # the key stays in the journal


# ------------------------------------------------------------------------- files next to the study file
def test_sweep_and_robust_points_read_the_profile_next_to_the_study(tmp_path: Path, monkeypatch) -> None:
    design_sweep = (  # a 4 mm shaft (8 mm leaves no hub), 30 bar (the ring's stress), the design's bounds
        '[sweep]\nevaluate = "design"\n[sweep.axes]\n"requirements.shaft_radius" = ["4 mm"]\n'
        '"requirements.max_pressure" = ["30 bar"]\n'
        '"requirements.amplitude" = ["8 mm", "10 mm"]\n[design]\nstator_radius = ["8 mm", "40 mm"]\n'
        'rotor_radius = ["6 mm", "38 mm"]\nvane_width = ["1 mm", "6 mm"]\ndepth = ["4 mm", "40 mm"]\n'
        'max_offset = ["0.2 mm", "3 mm"]\nvane_counts = [5, 9]\n'
    )
    study = _study(tmp_path / "s", profile=NEAR, extra=design_sweep)
    _robust(study, tmp_path / "here", "-n", "24")
    _ok("sweep", study, "-o", tmp_path / "sweep_here", "--executor", "serial")
    other = tmp_path / "cwd"
    far = _study(other, profile=FAR, extra=design_sweep)  # the working folder holds a prof.csv of its own
    monkeypatch.chdir(other)
    _robust(study, tmp_path / "there", "-n", "24")
    assert (tmp_path / "there" / "robust.csv").read_bytes() == (tmp_path / "here" / "robust.csv").read_bytes()
    _ok("sweep", study, "-o", tmp_path / "sweep_there", "--executor", "serial")
    assert (tmp_path / "sweep_there" / "sweep.csv").read_bytes() == (tmp_path / "sweep_here" / "sweep.csv").read_bytes()
    # the working folder's file does give other rows when a study names it: the test can tell them apart
    _robust(far, tmp_path / "far", "-n", "24")
    assert (tmp_path / "far" / "robust.csv").read_bytes() != (tmp_path / "here" / "robust.csv").read_bytes()
    _ok("sweep", far, "-o", tmp_path / "sweep_far", "--executor", "serial")
    here = pd.read_csv(tmp_path / "sweep_here" / "sweep.csv")
    assert (here["status"] == "ok").all()
    far_rows = pd.read_csv(tmp_path / "sweep_far" / "sweep.csv")
    moved = [c for c in here if c.startswith("margin_") and not here[c].equals(far_rows[c])]
    assert "margin_load_pressure_pct" in moved, moved  # the 900 N push loads the cylinder more than the 300 N one


def test_a_trajectory_file_missing_next_to_the_study_is_not_taken_from_the_working_folder(
    tmp_path: Path, monkeypatch
) -> None:
    folder = tmp_path / "s"
    study = _study(folder)
    text = study.read_text().replace(
        '[trajectory]\ntype = "sine"\namplitude = "10 mm"\nfrequency = "2 Hz"\n',
        '[trajectory]\ntype = "csv"\nfile = "ref.csv"\ncolumn = "position_mm"\nbandwidth = "10 Hz"\n',
    )
    study.write_text(text)
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    (cwd / "ref.csv").write_text("time_s,position_mm\n0,0\n1,5\n2,0\n")
    monkeypatch.chdir(cwd)
    result = _cli("simulate", study, "-o", tmp_path / "o", "--no-plots")
    assert result.exit_code == 2, result.output
    assert str(folder / "ref.csv") in result.output and "Traceback" not in result.output


# ------------------------------------------------------------------------------- journals are plain files
def _journaled_sweep(tmp_path: Path) -> tuple[Path, Path]:
    study = _study(tmp_path / "s", extra=SWEEP)
    out = tmp_path / "o"
    _ok("sweep", study, "-o", out, "--executor", "serial")
    return study, out


@pytest.mark.parametrize("command", ["sweep", "robust"])
def test_a_journal_that_is_a_link_is_refused_on_resume_and_replaced_otherwise(tmp_path: Path, command: str) -> None:
    study = _study(tmp_path / "s", extra=SWEEP)
    out = tmp_path / "o"
    out.mkdir()
    name = JOURNAL if command == "sweep" else ROBUST_JOURNAL
    outside = tmp_path / "outside.jsonl"
    outside.write_text("")
    (out / name).symlink_to(outside)
    args = ["-n", "24", "--no-plots"] if command == "robust" else []
    result = _cli(command, study, "-o", out, "--executor", "serial", "--resume", *args)
    _one_line(result, str(out / name), "symbolic link")
    assert outside.read_text() == ""
    # without --resume the journal starts afresh: the link goes, a plain file takes its place
    _ok(command, study, "-o", out, "--executor", "serial", *args)
    assert outside.read_text() == "" and not (out / name).is_symlink() and (out / name).stat().st_size > 0


def test_a_journal_with_another_hard_link_is_refused(tmp_path: Path) -> None:
    study, out = _journaled_sweep(tmp_path)
    os.link(out / JOURNAL, tmp_path / "copy.jsonl")
    before = (tmp_path / "copy.jsonl").read_bytes()
    _one_line(_cli("sweep", study, "-o", out, "--executor", "serial", "--resume"), "hard link")
    assert (tmp_path / "copy.jsonl").read_bytes() == before


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
@pytest.mark.parametrize("kind", ["fifo", "folder"])
def test_a_journal_that_is_a_fifo_or_a_folder_is_one_line_not_a_hang(tmp_path: Path, kind: str) -> None:
    study = _study(tmp_path / "s", extra=SWEEP)
    out = tmp_path / "o"
    out.mkdir()
    if kind == "fifo":
        os.mkfifo(out / JOURNAL)
    else:
        (out / JOURNAL).mkdir()
    # in a process of its own, bounded: a read that blocks on the FIFO would otherwise hang the test run
    proc = subprocess.run(
        [sys.executable, "-m", "vdesign", "sweep", str(study), "-o", str(out), "--executor", "serial", "--resume"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    says = "not a regular file" if kind == "fifo" else "it is a folder"
    assert len(lines) == 1 and says in lines[0] and str(out / JOURNAL) in lines[0], proc.stderr
