"""The reduced-start rule of sweeps (one start per vane count from the nearest solved point) chooses the designs
of the full multistart; sweep groups make the rows independent of the executor and of ``--resume``.

Expected values and their sources:
- ``tests/data/designs_802b3e4.csv``: every vane count's row of the shipped design sweeps, written by the full
  multistart (GP start plus three box starts per count; see ``tests/test_design_speed.py`` for how);
- the full multistart run in the test itself (:func:`vdesign.sizing.run_design` without ``neighbours``) on a
  grid of requirements unlike the thesis rig (another bore, rod, oil, load, speed and vane-count range);
- a serial sweep of the same schedule, for the local pool, Dask and a resumed run.

"Same design": the same best vane count and, for every vane count, the same status; the objective to 1e-8
relative and the geometry to 1e-5 relative. The rule's single start and the multistart's GP start converge to
the same local optimum, each to IPOPT's tolerance (1e-9 on the scaled KKT conditions); the geometry is less
determined than the objective where the optimum is a shallow valley (measured: objectives 1e-10 apart, geometry
up to 9e-7 on the prototype's frequency x amplitude grid), so 9 printed digits of the geometry can differ.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "tests" / "data" / "designs_802b3e4.csv"
GEOMETRY = ("stator_radius_mm", "rotor_radius_mm", "vane_width_mm", "depth_mm", "max_offset_mm", "bore_mm")
OBJECTIVE_RTOL = 1e-8
GEOMETRY_RTOL = 1e-5


def _group_designs(base: dict[str, Any], points: list[Any], name: str) -> list[tuple[int, Any]]:
    """Every point's design as a sweep computes it: in its group, warm-started from the group's points before it."""
    from vdesign.batch.sweep import apply_inputs, point_groups
    from vdesign.sizing import InfeasibleRequirement, run_design
    from vdesign.sizing.solve import NeighbourStarts
    from vdesign.study import parse_study

    out = []
    for group in point_groups(points, "design"):
        neighbours = NeighbourStarts()
        for point in group:
            study = parse_study(apply_inputs(base, point.inputs), name=name)
            try:
                out.append((point.index, run_design(study, neighbours=neighbours)))
            except InfeasibleRequirement:
                out.append((point.index, None))
    return out


def _assert_same(rows: list[Any], ref: pd.DataFrame, objective: str) -> None:
    """``rows`` (DesignRow) against reference rows of the same point (one per vane count, full multistart)."""
    assert [r.count for r in rows] == ref["vane_count"].tolist()
    assert [r.status for r in rows] == ref["status"].tolist()
    for row, (_, expect) in zip(rows, ref.iterrows(), strict=True):
        if row.point is None:
            continue
        assert row.objective == pytest.approx(float(expect[objective]), rel=OBJECTIVE_RTOL)
        geometry = expect[list(GEOMETRY)].to_numpy(dtype=float)
        assert row.point.to_mm() == pytest.approx(geometry, rel=GEOMETRY_RTOL)


@pytest.mark.parametrize("name", ["sweep_bore", "sweep_frequency", "six_axis"])
def test_the_reduced_start_rule_chooses_the_full_multistart_designs_of_the_shipped_sweeps(
    name: str, monkeypatch: Any
) -> None:
    from vdesign.batch.sweep import plan_sweep
    from vdesign.batch import sweep
    from vdesign.study import load_study

    monkeypatch.setattr(sweep, "MIN_GROUPS", 1)  # the whole sweep one group: the longest chains of the rule

    plan = plan_sweep(load_study(ROOT / "studies" / f"{name}.toml"))
    ref = pd.read_csv(REFERENCE, keep_default_na=False, na_values=[""])
    ref = ref[ref["study"] == name]
    designs = _group_designs(plan.base, list(plan.points), name)
    starts = []
    for index, result in designs:
        expect = ref[ref["point"] == index].reset_index(drop=True)
        assert result is not None, f"point {index}"
        _assert_same(list(result.rows), expect, "objective")
        assert result.best.count == int(expect.loc[expect["best"], "vane_count"].iloc[0])
        starts += [r.start for r in result.rows]
    # the rule is used (not every count fell back to the multistart)
    assert starts.count("nearest") >= len(starts) // 4


def _foreign_base() -> dict[str, Any]:
    """A requirement unlike the thesis rig: 28 mm bore, 12 mm rod, 25 kg, ISO VG 32 oil, 2400 rpm, 20 bar."""
    raw = tomllib.loads((ROOT / "studies" / "prototype_design.toml").read_text())
    raw["fluid"] = {"preset": "iso-vg-32", "effective_bulk_modulus": "800 MPa"}
    raw["cylinder"].update(bore="28 mm", rod="12 mm", stroke="150 mm")
    raw["load"] = {"mass": "25 kg", "viscous": "900 N*s/m"}
    raw["pump"]["speed"] = "2400 rpm"
    raw["requirements"].update(max_pressure="20 bar", stator_force_limit="300 N")
    raw["design"].update(vane_counts=[4, 11])
    return raw


def test_the_reduced_start_rule_matches_the_full_multistart_on_a_grid_unlike_the_thesis_rig() -> None:
    from vdesign.batch.sweep import apply_inputs, grid_points
    from vdesign.sizing import InfeasibleRequirement, run_design
    from vdesign.study import parse_study

    base = _foreign_base()
    axes = {
        "requirements.frequency": ["0.8 Hz", "1.5 Hz", "2.5 Hz"],
        "requirements.amplitude": ["2 mm", "4 mm", "7 mm"],
    }
    points = grid_points(base, axes)
    designs = dict(_group_designs(base, points, "foreign"))
    used = 0
    for point in points:
        try:  # the expected value: the full multistart of the same point
            full = run_design(parse_study(apply_inputs(base, point.inputs), name="foreign"))
        except InfeasibleRequirement:
            assert designs[point.index] is None
            continue
        result = designs[point.index]
        assert result is not None
        frame = full.to_frame()
        frame["objective"] = frame[full.objective_column]
        _assert_same(list(result.rows), frame, "objective")
        assert result.best.count == full.best.count
        used += sum(r.start == "nearest" for r in result.rows)
    assert used > 0


def test_a_count_the_certificate_refuses_gets_the_full_multistart_rows_exactly() -> None:
    """A neighbour whose binding set differs from every solution's: tier 1 refuses it, and the row is the GP run
    (tier 2) or the full multistart: either way the very row the full multistart gives."""
    from vdesign.sizing import run_design
    from vdesign.sizing.solve import NeighbourStarts, SolvedCount
    from vdesign.study import load_study

    study = load_study(ROOT / "studies" / "prototype_design.toml")
    full = run_design(study)
    neighbours = NeighbourStarts()
    reduced = run_design(study, neighbours=neighbours)  # no neighbour yet: every count is the multistart
    assert reduced.to_frame().equals(full.to_frame())
    assert len(neighbours) == sum(r.accepted for r in full.rows)
    wrong = NeighbourStarts()
    for solved in neighbours._solved:  # the same starts, but certified binding sets no solution has
        wrong._solved.append(SolvedCount(**{**solved.__dict__, "binding": ("no such constraint",)}))
    fallback = run_design(study, neighbours=wrong)
    assert fallback.to_frame().drop(columns="iterations").equals(full.to_frame().drop(columns="iterations"))
    again = run_design(study, neighbours=neighbours)  # the true solutions: certified, one solve per count
    assert all(r.start == "nearest" for r in again.rows if r.accepted)
    assert len(again.solve_times) == len(full.rows)


def test_nearest_picks_the_closest_point_of_the_same_structure_and_count() -> None:
    from vdesign.sizing.solve import NeighbourStarts, SolvedCount

    starts = NeighbourStarts()
    empty = np.zeros(0)
    for structure, N, p in (("a", 5, [1.0, 10.0]), ("a", 5, [2.0, 10.0]), ("a", 6, [1.5, 10.0]), ("b", 5, [1.5, 10.0])):
        starts._solved.append(SolvedCount(structure, N, np.array(p), np.array(p), empty, empty, ()))
    # relative distance |a - b| / (|a| + |b|): 1.45 is 0.183 from 1 and 0.159 from 2
    assert starts.nearest("a", 5, np.array([1.45, 10.0])).p.tolist() == [2.0, 10.0]
    assert starts.nearest("a", 5, np.array([1.2, 10.0])).p.tolist() == [1.0, 10.0]
    assert starts.nearest("a", 7, np.array([1.0, 10.0])) is None
    assert starts.nearest("c", 5, np.array([1.0, 10.0])) is None


def test_sweep_rows_do_not_depend_on_the_executor_or_on_resume(tmp_path: Path, monkeypatch: Any) -> None:
    from vdesign.batch.executors import ProcessExecutor, SerialExecutor
    from vdesign.batch.sweep import JOURNAL, grid_points, run_sweep
    from vdesign.batch import sweep

    monkeypatch.setattr(sweep, "MIN_GROUPS", 2)  # six points in two groups of three (the cut is the parent's)

    raw = tomllib.loads((ROOT / "studies" / "prototype_design.toml").read_text())
    raw["trajectory"]["duration"] = "0.3 s"
    points = grid_points(
        raw, {"requirements.frequency": ["2 Hz", "3 Hz", "4 Hz"], "requirements.bore": ["20 mm", "24 mm"]}
    )
    (tmp_path / "serial").mkdir()
    serial = run_sweep(raw, "g", points, SerialExecutor(), tmp_path / "serial", "design").to_frame()
    (tmp_path / "local").mkdir()
    executor = ProcessExecutor(2)
    try:
        local = run_sweep(raw, "g", points, executor, tmp_path / "local", "design").to_frame()
    finally:
        executor.close()
    pd.testing.assert_frame_equal(local, serial, check_exact=True)
    # a run that finished only some points of a group: the resumed rows equal the uninterrupted ones exactly
    journal = tmp_path / "serial" / JOURNAL
    lines = journal.read_text().splitlines()
    journal.write_text("\n".join(lines[1:2] + lines[4:5]) + "\n")
    resumed = run_sweep(raw, "g", points, SerialExecutor(), tmp_path / "serial", "design", resume=True)
    assert resumed.skipped == 2
    assert [len(g) for g in sweep.point_groups(points, "design")] == [3, 3]
    # (journaled rows come back through JSON, where a numpy integer was written as text: compare the CSV text)
    assert resumed.to_frame().to_csv() == serial.to_csv()


def test_a_sweep_where_no_point_succeeds_still_writes_its_rows(tmp_path: Path) -> None:
    """Every point fails (vane counts below 2, on two depths): sweep.csv holds them, the front is empty, and the
    run says so and exits 1 (before, the front's missing objective columns raised and no CSV was written)."""
    from typer.testing import CliRunner

    from vdesign.cli import app

    study = tmp_path / "allbad.toml"
    study.write_text(
        'name = "allbad"\n[fluid]\npreset = "water"\n[pump]\nrated_pressure = "10 bar"\nspeed = "1500 rpm"\n'
        'stator_radius = "20 mm"\nrotor_radius = "18 mm"\nvane_width = "2 mm"\nmax_offset = "1 mm"\n'
        '[sweep]\nevaluate = "pump"\nobjectives = ["mass_kg", "max_flow_L_min"]\nsenses = ["min", "max"]\n'
        '[sweep.axes]\n"pump.vane_count" = [0, 1]\n"pump.depth" = ["10 mm", "30 mm"]\n'
    )
    result = CliRunner().invoke(app, ["sweep", str(study), "-o", str(tmp_path / "out")])
    assert result.exit_code == 1 and "no point of the sweep succeeded" in result.output, result.output
    frame = pd.read_csv(tmp_path / "out" / "sweep.csv")
    assert len(frame) == 4 and (frame["status"] == "error").all()
    assert pd.read_csv(tmp_path / "out" / "pareto.csv").empty
