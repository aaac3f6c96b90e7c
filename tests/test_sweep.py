"""Sweeps: grid and cases, failures recorded, resume after a kill, executors agree, Pareto subset exact."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from rig import thesis
from typer.testing import CliRunner

from vdesign.batch.engine import read_journal
from vdesign.batch.executors import DaskExecutor, ProcessExecutor, SerialExecutor, batches
from vdesign.batch.sweep import JOURNAL, case_points, grid_points, run_sweep
from vdesign.cli import app
from vdesign.io import read_manifest

runner = CliRunner()

STUDY = """
name = "psweep"
[fluid]
preset = "water"
[pump]
rated_pressure = "10 bar"
speed = "1750 rpm"          # thesis Table I pump: the axes vary vane_count and depth
stator_radius = "17 mm"
rotor_radius = "16 mm"
vane_width = "3.3 mm"
max_offset = "0.7 mm"
[sweep]
evaluate = "pump"
objectives = ["mass_kg", "max_flow_L_min"]
senses = ["min", "max"]
[sweep.axes]
"pump.vane_count" = [1, 3, 4, 6]
"pump.depth" = { start = "8 mm", stop = "24 mm", count = 4 }
"""


@pytest.fixture()
def study(tmp_path: Path) -> Path:
    path = tmp_path / "psweep.toml"
    path.write_text(STUDY)
    return path


def _sweep(study: Path, out: Path, *args: str) -> pd.DataFrame:
    result = runner.invoke(app, ["sweep", str(study), "-o", str(out), *args])
    assert result.exit_code == 0, result.output
    return pd.read_csv(out / "sweep.csv")


def test_grid_is_the_product_of_its_axes() -> None:
    points = grid_points({}, {"a.x": [1, 2, 3], "b.y": {"start": "1 mm", "stop": "3 mm", "count": 2}})
    assert [dict(p.inputs) for p in points][:2] == [{"a.x": 1, "b.y": "1 mm"}, {"a.x": 1, "b.y": "3 mm"}]
    assert len(points) == 6 and len({p.key for p in points}) == 6


def test_cases_csv_units_in_headers(tmp_path: Path) -> None:
    cases = tmp_path / "cases.csv"
    cases.write_text("pump.depth [mm],pump.vane_count\n10,4\n12,6\n")
    points = case_points({}, cases)
    assert [dict(p.inputs) for p in points] == [
        {"pump.depth": "10 mm", "pump.vane_count": 4},
        {"pump.depth": "12 mm", "pump.vane_count": 6},
    ]
    bad = tmp_path / "bad.csv"
    bad.write_text("depth\n10\n")
    with pytest.raises(ValueError, match="not a dotted study key"):
        case_points({}, bad)


def test_failing_points_are_recorded_and_the_sweep_goes_on(study: Path, tmp_path: Path) -> None:
    frame = _sweep(study, tmp_path / "out")
    assert len(frame) == 16
    failed = frame[frame["pump.vane_count"] == 1]
    assert (failed["status"] == "error").all()
    assert failed["error_message"].str.contains("vane_count must be at least 2").all()
    assert (frame[frame["pump.vane_count"] != 1]["status"] == "ok").all()


def test_pareto_is_exactly_the_non_dominated_subset(study: Path, tmp_path: Path) -> None:
    frame = _sweep(study, tmp_path / "out")
    front = pd.read_csv(tmp_path / "out" / "pareto.csv")
    ok = frame[frame["status"] == "ok"]
    # brute force, written out independently: minimise mass, maximise flow
    expected = []
    for _, a in ok.iterrows():
        dominated = any(
            (b["mass_kg"] <= a["mass_kg"] and b["max_flow_L_min"] >= a["max_flow_L_min"])
            and (b["mass_kg"] < a["mass_kg"] or b["max_flow_L_min"] > a["max_flow_L_min"])
            for _, b in ok.iterrows()
        )
        if not dominated:
            expected.append(a["key"])
    assert sorted(front["key"]) == sorted(expected)
    assert (tmp_path / "out" / "pareto.png").is_file()


def test_cases_option_writes_one_row_per_case(study: Path, tmp_path: Path) -> None:
    cases = tmp_path / "cases.csv"
    cases.write_text("pump.depth [mm],pump.vane_count\n10,4\n12,6\n14,5\n")
    frame = _sweep(study, tmp_path / "out", "--cases", str(cases))
    # the cells as numbers in the header's unit (a spreadsheet reads them without parsing "10 mm")
    assert list(frame["pump.depth_mm"]) == [10.0, 12.0, 14.0] and (frame["status"] == "ok").all()


def test_resume_after_a_kill_equals_an_uninterrupted_run(study: Path, tmp_path: Path) -> None:
    reference = _sweep(study, tmp_path / "ref")
    out = tmp_path / "killed"
    out.mkdir()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "vdesign", "sweep", str(study), "-o", str(out)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    journal = out / JOURNAL
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (journal.is_file() and journal.stat().st_size > 0):
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    # a kill can also land mid-line: leave a fragment as such a kill would
    with journal.open("a") as handle:
        handle.write('{"key": "cut-sh')
    finished = len(read_journal(journal))
    resumed = _sweep(study, out, "--resume")
    assert finished < 16 or not (out / "sweep.csv").exists()
    pd.testing.assert_frame_equal(resumed, reference)
    assert len(read_journal(journal)) == 16


def test_resume_runs_again_only_the_points_that_failed(study: Path, tmp_path: Path) -> None:
    first = _sweep(study, tmp_path / "out")
    result = runner.invoke(app, ["sweep", str(study), "-o", str(tmp_path / "out"), "--resume"])
    assert result.exit_code == 0 and "resumed" in result.output
    # the vane_count = 1 column (4 depths) fails: those points run again, the 12 others are taken as journaled
    assert (first["status"] == "error").sum() == 4
    assert read_manifest(tmp_path / "out")["runs"]["sweep"]["resumed"] == 12


def test_local_pool_and_dask_give_the_same_rows(study: Path, tmp_path: Path) -> None:
    serial = _sweep(study, tmp_path / "serial")
    local = _sweep(study, tmp_path / "local", "--workers", "2")
    dask = _sweep(study, tmp_path / "dask", "--executor", "dask", "--workers", "2")
    pd.testing.assert_frame_equal(serial, local)
    pd.testing.assert_frame_equal(serial, dask)


def _die_once(batch: list[str]) -> list[str]:
    """Kill this worker the first time a batch holding a marker path runs; afterwards echo the batch."""
    for item in batch:
        marker = Path(item)
        if marker.suffix == ".die" and not marker.exists():
            marker.write_text("died")
            os._exit(1)
    return [f"done {Path(item).name}" for item in batch]


def test_a_dying_worker_costs_only_a_rerun(tmp_path: Path) -> None:
    items = [str(tmp_path / f"p{i}.ok") for i in range(7)] + [str(tmp_path / "p7.die")]
    work = batches(items, workers=2, per_worker=2)
    results = dict(ProcessExecutor(workers=2).run(_die_once, work))
    assert sorted(results) == list(range(len(work)))
    flat = [x for i in sorted(results) for x in results[i]]
    assert flat == [f"done {Path(x).name}" for x in items]


def test_executors_on_the_same_batches() -> None:
    work = batches(list(range(10)), workers=2)
    expected = {i: [x * x for x in b] for i, b in enumerate(work)}
    assert dict(SerialExecutor().run(_squares, work)) == expected
    dask = DaskExecutor(workers=2)
    try:
        assert dict(dask.run(_squares, work)) == expected
    finally:
        dask.close()


def _squares(batch: list[int]) -> list[int]:
    return [x * x for x in batch]


def test_run_sweep_library_call_skips_finished_points(tmp_path: Path) -> None:
    base = {"name": "lib", **thesis()}
    points = grid_points(base, {"pump.vane_count": [3, 4]})
    first = run_sweep(base, "lib", points[:1], SerialExecutor(), tmp_path, evaluator="pump")
    both = run_sweep(base, "lib", points, SerialExecutor(), tmp_path, evaluator="pump", resume=True)
    assert first.skipped == 0 and both.skipped == 1
    assert np.isclose(both.rows[0]["mass_kg"], first.rows[0]["mass_kg"])


EPSILON = """
extends = "{base}"
name = "eps"
[design]
vane_counts = [3, 5]
[sweep]
epsilon = 3
"""


def test_epsilon_schedule_traces_a_monotone_front(tmp_path: Path) -> None:
    study = tmp_path / "eps.toml"
    study.write_text(
        EPSILON.format(base=(Path(__file__).parent.parent / "studies" / "prototype_design.toml").as_posix())
    )
    frame = _sweep(study, tmp_path / "out")
    assert (frame["status"] == "ok").all()
    eps = frame["requirements.max_input_energy_J"]
    # every point meets its own energy bound (the epsilon-constraint), to the optimizer's tolerance
    assert (frame["input_energy_J"] <= eps * (1 + 1e-6)).all()
    # relaxing the bound can only keep or lower the least mass (theory of the epsilon-constraint method)
    assert (frame["mass_kg"].diff().dropna() <= 1e-9).all()
    front = pd.read_csv(tmp_path / "out" / "pareto.csv")
    assert 1 <= len(front) <= len(frame)
    # both single-objective optima (solved here on their own) are on the front (the lightest
    # design used to exceed its own energy bound by the optimizer's back-off and fall off)
    from vdesign.sizing import run_design
    from vdesign.study import load_study

    base = load_study(study)
    for objective, column in (("mass", "mass_kg"), ("input_energy", "input_energy_J")):
        anchor = run_design(base.model_copy(update={"design": base.design.model_copy(update={"objective": objective})}))
        value = anchor.best.mass if objective == "mass" else anchor.best.input_energy
        assert np.isclose(front[column], value, rtol=1e-5).any(), (objective, value, front[column].tolist())
    # resume after losing the last row gives the same rows (warm start taken from the journal)
    journal = tmp_path / "out" / JOURNAL
    lines = journal.read_text().splitlines()
    journal.write_text("\n".join(lines[:-1]) + "\n")
    resumed = _sweep(study, tmp_path / "out", "--resume")
    pd.testing.assert_frame_equal(resumed, frame)


def test_a_dying_dask_worker_costs_only_a_rerun(tmp_path: Path) -> None:
    items = [str(tmp_path / f"p{i}.ok") for i in range(5)] + [str(tmp_path / "p5.die")]
    work = batches(items, workers=2, per_worker=2)
    dask = DaskExecutor(workers=2)
    try:
        results = dict(dask.run(_die_once, work))
    finally:
        dask.close()
    # the scheduler reassigns the dead worker's batch; every batch returns once, in full
    assert sorted(results) == list(range(len(work)))
    assert [x for i in sorted(results) for x in results[i]] == [f"done {Path(x).name}" for x in items]
    assert (tmp_path / "p5.die").read_text() == "died"


def test_sweep_on_a_running_dask_scheduler(study: Path, tmp_path: Path) -> None:
    from distributed import LocalCluster

    serial = _sweep(study, tmp_path / "serial")
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster:
        remote = _sweep(study, tmp_path / "remote", "--scheduler", cluster.scheduler_address)
    pd.testing.assert_frame_equal(serial, remote)
