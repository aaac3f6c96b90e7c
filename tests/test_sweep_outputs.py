"""Spreadsheet-ready sweep outputs: numeric inputs in their header's unit, fronts per requirement, log progress."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from vdesign.batch.sweep import SweepResult, axis_label, input_columns
from vdesign.cli import _ProgressLog, app

# conversions written out here (NIST SP 811): 1 in = 25.4 mm, 1 psi = 6894.757 Pa, 1 rpm = 1/60 Hz
TO_MM = {"mm": 1.0, "cm": 10.0, "in": 25.4, "m": 1000.0}
TO_BAR = {"bar": 1.0, "kPa": 0.01, "MPa": 10.0, "psi": 6894.757e-5}


@settings(max_examples=25, deadline=None)
@given(
    bores=st.lists(st.tuples(st.floats(5.0, 80.0), st.sampled_from(sorted(TO_MM))), min_size=1, max_size=4),
    pressures=st.lists(st.tuples(st.floats(1.0, 300.0), st.sampled_from(sorted(TO_BAR))), min_size=1, max_size=4),
)
def test_quantity_inputs_become_numbers_in_the_header_unit(
    bores: list[tuple[float, str]], pressures: list[tuple[float, str]]
) -> None:
    bore_cells = [f"{mm / TO_MM[u]!r} {u}" for mm, u in bores]
    bar_cells = [f"{b / TO_BAR[u]!r} {u}" for b, u in pressures]
    columns = input_columns({"requirements.bore": bore_cells, "requirements.max_pressure": bar_cells})
    name, values = columns["requirements.bore"]
    assert name == "requirements.bore_mm"
    assert values == pytest.approx([mm for mm, _ in bores], rel=1e-9)
    name, values = columns["requirements.max_pressure"]
    assert name == "requirements.max_pressure_bar"
    assert values == pytest.approx([b for b, _ in pressures], rel=1e-6)


@pytest.mark.parametrize(
    ("key", "cells", "column", "expected"),
    [
        ("requirements.frequency", ["2 Hz", "2500 mHz", 3], "requirements.frequency_Hz", [2.0, 2.5, 3.0]),
        ("pump.speed", ["1500 rpm", 2 * math.pi * 10], "pump.speed_rpm", [1500.0, 600.0]),  # bare SI: rad/s
        ("load.mass", ["500 g", 2.0], "load.mass_kg", [0.5, 2.0]),
        ("requirements.flow_margin", ["20 %", "5 %"], "requirements.flow_margin_pct", [20.0, 5.0]),
        ("requirements.flow_margin", [0.2, 0.05], "requirements.flow_margin", [0.2, 0.05]),  # as a fraction
        ("load.viscous", ["400 N*s/m", 250], "load.viscous_N_s_m", [400.0, 250.0]),
        ("pump.vane_count", [4, 6], "pump.vane_count", [4, 6]),  # a count, no unit
        ("design.objective", ["mass", "envelope"], "design.objective", ["mass", "envelope"]),  # text stays text
    ],
)
def test_each_kind_of_input(key: str, cells: list[object], column: str, expected: list[object]) -> None:
    name, values = input_columns({key: cells})[key]
    assert name == column
    assert values == pytest.approx(expected) if isinstance(expected[0], float) else values == expected


def test_labels_name_the_quantity_and_unit() -> None:
    assert axis_label("mass_kg") == "mass [kg]"
    assert axis_label("duty_frequency_Hz") == "duty frequency [Hz]"
    assert axis_label("margin_hub_pct") == "margin hub [%]"
    assert axis_label("requirements.bore_mm") == "requirements.bore [mm]"


def _rows(rng: np.random.Generator, bores: list[float], n: int) -> list[dict[str, object]]:
    rows = []
    for i in range(n):
        rows.append(
            {
                "point": i,
                "key": f"k{i}",
                "requirements.bore": f"{bores[i % len(bores)]} mm",
                "pump.vane_count": int(rng.integers(3, 9)),
                "status": "ok" if rng.random() > 0.15 else "infeasible",
                "error_message": "",
                "mass_kg": float(rng.uniform(0.5, 2.0)),
                "input_energy_J": float(rng.uniform(1.0, 3.0)),
            }
        )
    return rows


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_one_front_per_fixed_requirement(seed: int) -> None:
    rng = np.random.default_rng(seed)
    bores = [16.0, 20.0, 25.0]
    result = SweepResult(_rows(rng, bores, 30), ("requirements.bore", "pump.vane_count"), ("mass_kg", "input_energy_J"))
    assert result.fixed_requirements() == ["requirements.bore_mm"]
    front = result.pareto_frame()
    frame = result.to_frame()
    ok = frame[frame["status"] == "ok"]
    # brute force per bore, written out here: minimise both objectives among the same bore's points
    expected = []
    for _, a in ok.iterrows():
        same = ok[ok["requirements.bore_mm"] == a["requirements.bore_mm"]]
        dominated = any(
            b["mass_kg"] <= a["mass_kg"]
            and b["input_energy_J"] <= a["input_energy_J"]
            and (b["mass_kg"] < a["mass_kg"] or b["input_energy_J"] < a["input_energy_J"])
            for _, b in same.iterrows()
        )
        if not dominated:
            expected.append(a["point"])
    assert sorted(front["point"]) == sorted(expected)


def test_an_objective_that_stands_for_the_requirement_keeps_one_front() -> None:
    rows = [
        {"point": i, "key": f"k{i}", "requirements.frequency": f"{f} Hz", "status": "ok", "error_message": "",
         "duty_frequency_Hz": float(f), "mass_kg": 0.5 + 0.1 * f}
        for i, f in enumerate([1, 2, 3, 4])
    ]  # fmt: skip
    result = SweepResult(rows, ("requirements.frequency",), ("duty_frequency_Hz", "mass_kg"), ("max", "min"))
    assert result.fixed_requirements() == []
    assert len(result.pareto_frame()) == 4  # heavier pumps for higher frequencies: every point is on the front
    assert result.conflict_free() == []


def test_objectives_that_do_not_conflict_are_reported() -> None:
    rows = [
        {"point": i, "key": f"k{i}", "pump.depth": f"{d} mm", "status": "ok", "error_message": "",
         "mass_kg": 0.5 + 0.1 * d, "input_energy_J": 1.0 + d}
        for i, d in enumerate([4, 6, 8])
    ]  # fmt: skip
    result = SweepResult(rows, ("pump.depth",), ("mass_kg", "input_energy_J"))
    notes = result.conflict_free()
    assert len(notes) == 1 and "point 0 is best in mass_kg and input_energy_J" in notes[0]


@pytest.mark.parametrize("counts", [(3, 2), (3, 3), (4,), (5,)])
def test_a_fixed_requirement_with_one_point_is_not_called_conflict_free(counts: tuple[int, ...]) -> None:
    # every axis a requirement: each fixed requirement holds one design, so there is no trade-off to judge
    import itertools

    values = [[f"{10 + 5 * j} mm" for j in range(n)] for n in counts]
    keys = ["requirements.bore", "requirements.stroke", "requirements.amplitude"][: len(counts)]
    rows = [
        {"point": i, "key": f"k{i}", **dict(zip(keys, combo, strict=True)), "status": "ok", "error_message": "",
         "mass_kg": 1.0 + 0.5 * ((i // 2) % 2), "input_energy_J": 2.0 + (i % 3 == 0)}
        for i, combo in enumerate(itertools.product(*values))
    ]  # fmt: skip
    result = SweepResult(rows, tuple(keys), ("mass_kg", "input_energy_J"))
    assert result.fixed_requirements() == [f"{k}_mm" for k in keys]  # no objective stands for an axis
    assert len(result.pareto_frame()) == len(rows)  # a front of one per fixed requirement
    assert result.conflict_free() == []


@pytest.mark.parametrize(("total", "batch"), [(25, 1), (100, 7), (3, 1), (40, 40)])
def test_progress_log_one_line_per_ten_percent(total: int, batch: int, capsys: pytest.CaptureFixture[str]) -> None:
    log = _ProgressLog(total)
    done = 0
    while done < total:
        step = min(batch, total - done)
        done += step
        log.advance(step, "ok")
    lines = capsys.readouterr().err.splitlines()
    # a line each time a 10 % mark is crossed (several marks in one batch give one line), and one at the end
    marks = {math.floor(10.0 * min(k, total) / total) for k in range(batch, total + batch, batch)}
    assert len(lines) == len(marks - {0}) and lines[-1].startswith(f"points {total}/{total} (100 %)")


STUDY = """
name = "csweep"
[fluid]
preset = "iso-vg-32"
[pump]
stator_radius = "25 mm"
rotor_radius = "23.5 mm"
vane_width = "2 mm"
vane_count = 7
max_offset = "0.6 mm"
rated_pressure = "10 bar"
[sweep]
evaluate = "pump"
objectives = ["mass_kg", "max_flow_L_min"]
senses = ["min", "max"]
[sweep.axes]
"pump.depth" = ["8 mm", "1.2 cm", 0.016]
"pump.speed" = ["1200 rpm", "1800 rpm"]
"""


def test_sweep_csv_reads_into_pandas_as_numbers(tmp_path: Path) -> None:
    study = tmp_path / "csweep.toml"
    study.write_text(STUDY)
    result = CliRunner().invoke(app, ["sweep", str(study), "-o", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    assert "points 6/6 (100 %)" in result.output  # no terminal under the runner: log lines
    frame = pd.read_csv(tmp_path / "out" / "sweep.csv")
    assert frame["pump.depth_mm"].dtype.kind in "if" and frame["pump.speed_rpm"].dtype.kind in "if"  # numbers
    assert sorted(set(frame["pump.depth_mm"])) == [8.0, 12.0, 16.0]
    assert sorted(set(frame["pump.speed_rpm"])) == [1200.0, 1800.0]
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    axes = manifest.get("runs", {}).get("sweep", manifest)["axes"]
    assert axes == {
        "pump.depth_mm": {"key": "pump.depth", "unit": "mm"},
        "pump.speed_rpm": {"key": "pump.speed", "unit": "rpm"},
    }


def test_an_epsilon_bound_is_not_a_fixed_requirement() -> None:
    # an epsilon schedule: the bound on input energy varies point to point, and the same design can meet two bounds
    designs = [(1.00, 2.0), (1.00, 2.0), (1.10, 1.8), (1.25, 1.7)]  # (mass_kg, input_energy_J)
    rows = [
        {"point": i, "key": f"k{i}", "requirements.max_input_energy": f"{2.1 - 0.1 * i} J", "status": "ok",
         "error_message": "", "mass_kg": m, "input_energy_J": e}
        for i, (m, e) in enumerate(designs)
    ]  # fmt: skip
    result = SweepResult(rows, ("requirements.max_input_energy",), ("mass_kg", "input_energy_J"))
    assert result.fixed_requirements() == []
    # one front over the whole schedule: every design above is non-dominated (written out: mass up, energy down)
    assert sorted(result.pareto_frame()["point"]) == [0, 1, 2, 3]
    rows.append({**rows[0], "point": 4, "key": "k4", "mass_kg": 1.3, "input_energy_J": 1.9})  # dominated by 2
    result = SweepResult(rows, ("requirements.max_input_energy",), ("mass_kg", "input_energy_J"))
    assert 4 not in set(result.pareto_frame()["point"])


@pytest.mark.parametrize("bad", ["nan Hz", "=1+1", "2 parsecs", "abc", "1e999 Hz"])
def test_a_bad_cell_of_one_failed_point_keeps_the_input_column_numeric(bad: str) -> None:
    # every input column numeric; one failed point's unusable value (its error_message says why) is an
    # empty cell of the numeric column, not a reason to write the whole column as text
    rows = [
        {"point": 0, "key": "k0", "requirements.frequency": "2 Hz", "status": "ok", "error_message": ""},
        {"point": 1, "key": "k1", "requirements.frequency": bad, "status": "error", "error_message": "bad value"},
        {"point": 2, "key": "k2", "requirements.frequency": "500 mHz", "status": "ok", "error_message": ""},
    ]
    frame = SweepResult(rows, ("requirements.frequency",)).to_frame()
    column = frame["requirements.frequency_Hz"]
    assert column.dtype.kind == "f"
    assert column[0] == pytest.approx(2.0) and math.isnan(column[1]) and column[2] == pytest.approx(0.5)
