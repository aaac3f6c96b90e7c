"""Every command through typer's runner on the shipped studies: files, columns, exit codes, one-line errors."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from vdesign.cli import app
from vdesign.io import read_manifest

runner = CliRunner()
STUDIES = Path(__file__).resolve().parent.parent / "studies"


def _run(*args: str) -> object:
    return runner.invoke(app, [str(a) for a in args])


def test_simulate_writes_trajectory_summary_and_plot(tmp_path: Path) -> None:
    out = tmp_path / "sim"
    result = _run("simulate", STUDIES / "smc_1hz.toml", "-o", out)
    assert result.exit_code == 0, result.output
    trajectory = pd.read_csv(out / "trajectory.csv")
    for column in ("time_s", "reference_mm", "position_mm", "error_mm", "offset_mm", "offset_command_mm",
                   "pressure_a_bar", "pressure_b_bar", "flow_L_min", "shaft_power_W"):  # fmt: skip
        assert column in trajectory, column
    # one row per control sample: 1 kHz for the study's duration
    study = tomllib.loads((STUDIES / "smc_1hz.toml").read_text())
    assert len(trajectory) == round(float(study["trajectory"]["duration"].split()[0]) * 1000)
    # error column is position minus reference, recomputed here
    assert (trajectory.error_mm - (trajectory.position_mm - trajectory.reference_mm)).abs().max() < 1e-6
    summary = pd.read_csv(out / "summary.csv")
    assert summary.status[0] == "ok" and summary.rms_error_pct[0] < 1.0
    assert abs(summary.balance_residual_pct[0]) < 1.0 and summary.efficiency_pct[0] <= 100.0
    assert (out / "tracking.png").is_file()
    entry = read_manifest(out)["runs"]["simulate"]
    assert entry["command"] == "simulate" and len(entry["study"]["sha256"]) == 64
    assert entry["files"] == ["summary.csv", "tracking.png", "trajectory.csv"]


def test_simulate_is_deterministic_to_the_byte(tmp_path: Path) -> None:
    for name in ("a", "b"):
        assert _run("simulate", STUDIES / "pid_1hz.toml", "-o", tmp_path / name).exit_code == 0
    for csv in ("trajectory.csv", "summary.csv"):
        assert (tmp_path / "a" / csv).read_bytes() == (tmp_path / "b" / csv).read_bytes()


@pytest.mark.parametrize(
    ("section", "line", "message"),
    [
        ("load", 'mass = "-10 kg"', "load.mass: must be positive"),
        ("simulation", 'control_rate = "0 Hz"', "simulation.control_rate: must be positive"),
        ("trajectory", 'amplitude = "80 mm"', "trajectory.amplitude"),
        ("controller", 'type = "pid"\ntuning = "given"', "controller: pid controller needs kp"),
    ],
)
def test_simulate_bad_input(tmp_path: Path, section: str, line: str, message: str) -> None:
    study = tmp_path / "bad.toml"
    study.write_text(f'extends = "{(STUDIES / "smc_1hz.toml").as_posix()}"\n[{section}]\n{line}\n')
    result = _run("simulate", study, "-o", tmp_path / "o")
    assert result.exit_code == 2, result.output
    assert message in result.output and "Traceback" not in result.output


def test_check_prototype_against_its_requirement(tmp_path: Path) -> None:
    out = tmp_path / "check"
    result = _run("check", STUDIES / "prototype_design.toml", "-o", out)
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(out / "check.csv")
    assert list(frame.columns[:6]) == ["constraint", "value", "limit", "unit", "sense", "margin"]
    assert frame.ok.all()


def test_check_fails_with_exit_1_and_names_the_constraints(tmp_path: Path) -> None:
    study = tmp_path / "tight.toml"
    study.write_text(
        f'extends = "{(STUDIES / "prototype_design.toml").as_posix()}"\n[requirements]\namplitude = "8 mm"\n'
    )
    result = _run("check", study, "-o", tmp_path / "o")
    assert result.exit_code == 1
    assert "net_flow" in result.output and (tmp_path / "o" / "check.csv").is_file()


def test_design_writes_rows_best_study_and_verification(tmp_path: Path) -> None:
    out = tmp_path / "design"
    result = _run("design", STUDIES / "prototype_design.toml", "-o", out)
    assert result.exit_code == 0, result.output
    design = pd.read_csv(out / "design.csv")
    assert list(design.vane_count) == list(range(3, 13))
    assert design.best.sum() == 1
    verify = pd.read_csv(out / "verify.csv")
    assert bool(verify["pass"][0])
    # the best design is a complete study that the other commands accept
    best = out / "design_best.toml"
    for command in ("pump", "check"):
        assert _run(command, best, "-o", tmp_path / command).exit_code == 0


def test_design_infeasible_requirement_names_the_constraint(tmp_path: Path) -> None:
    study = tmp_path / "hard.toml"
    study.write_text(
        f'extends = "{(STUDIES / "prototype_design.toml").as_posix()}"\n[requirements]\nmax_pressure = "200 bar"\n'
    )
    result = _run("design", study, "-o", tmp_path / "o")
    assert result.exit_code == 1
    assert "requirement infeasible" in result.output and "above its limit" in result.output


def test_efficiency_writes_both_systems_per_frequency(tmp_path: Path) -> None:
    out = tmp_path / "eff"
    result = _run("efficiency", STUDIES / "efficiency_thesis.toml", "-o", out)
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(out / "efficiency.csv")
    assert list(frame.frequency_Hz) == [0.5, 1.0, 1.5, 2.0]  # the thesis's frequencies (chapter V)
    assert (frame.pump_efficiency_pct <= 100).all() and (frame.valve_efficiency_pct <= 100).all()
    assert (frame.pump_balance_residual_pct.abs() < 1).all() and (frame.valve_balance_residual_pct.abs() < 1).all()
    assert (out / "efficiency.png").is_file()


def test_identify_pem_round_trip(tmp_path: Path) -> None:
    log = tmp_path / "log"
    assert _run("simulate", STUDIES / "identify_prototype.toml", "-o", log).exit_code == 0
    out = tmp_path / "id"
    result = _run("identify", log / "trajectory.csv", "--method", "pem", "--study", STUDIES / "identify_prototype.toml",
                  "-o", out)  # fmt: skip
    assert result.exit_code == 0, result.output
    model = tomllib.loads((out / "model.toml").read_text())
    assert "effective_bulk_modulus" in model["fluid"] and "pump_constant" in model["pump"]
    assert (out / "fit.csv").is_file() and (out / "fit.png").is_file()


def test_identify_bad_method_and_bad_data(tmp_path: Path) -> None:
    data = tmp_path / "log.csv"
    data.write_text("time_s,offset_mm,position_mm\n0,0.1,0\n0.001,nan,0.1\n0.002,0.1,0.2\n")
    result = _run("identify", data, "--method", "magic")
    assert result.exit_code == 2 and "--method must be pem or subspace" in result.output
    result = _run("identify", data, "--method", "subspace", "-o", tmp_path / "o")
    assert result.exit_code == 2 and "NaN" in result.output and "Traceback" not in result.output
