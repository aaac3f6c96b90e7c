"""vdesign robust: yield against closed forms, Sobol indices of an additive function, interval coverage,
determinism across executors, resume after a kill, and one-line errors for hostile flags.

The study is not the thesis rig: a 7-vane pump (R 24 mm, x_max 1 mm) on ISO VG 46 oil at 45 degC, 1450 rpm, a
32/16 mm cylinder moving 25 kg at 2 Hz. Expected values: the tip speed ``omega (R + x_max)`` (the ring's farthest
point from the rotor axis at full offset) is linear in the shaft speed, so with a normal speed its yield is
``Phi(z)`` (a closed form); an additive function's Sobol indices are ``a_i^2 Var x_i / sum`` (Saltelli et al.
2008, Global Sensitivity Analysis, sec 4.1); Clopper-Pearson intervals cover at least their level (Clopper &
Pearson 1934).
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.stats import norm
from typer.testing import CliRunner

from vdesign.batch.engine import read_journal
from vdesign.batch.executors import SerialExecutor
from vdesign.batch.robust import JOURNAL, RobustResult, plan_robust, run_robust, write_robust, yield_interval
from vdesign.cli import app
from vdesign.glossary import describe
from vdesign.io import read_manifest
from vdesign.study import load_study, parse_study

runner = CliRunner()

STUDY = """
name = "mine"
[pump]
type = "vane"
stator_radius = "24 mm"
rotor_radius = "22.5 mm"
vane_width = "2.5 mm"
depth = "20 mm"
vane_count = 7
max_offset = "1.0 mm"
speed = "1450 rpm"
rated_pressure = "40 bar"
axial_clearance = "12 um"
tip_clearance = "6 um"
side_clearance = "12 um"
[fluid]
preset = "iso-vg-46"
temperature = "45 degC"
effective_bulk_modulus = "800 MPa"
[cylinder]
type = "double-rod"
bore = "32 mm"
rod = "16 mm"
stroke = "200 mm"
precharge = "10 bar"
[load]
mass = "25 kg"
viscous = "900 N*s/m"
[stator]
model = "second-order"
bandwidth = "12 Hz"
damping = 0.7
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
ripple_limit = "20 %"
tip_speed_limit = "{limit!r} m/s"
[uncertainty]
seed = 3
[uncertainty.inputs]
"pump.speed" = {{ dist = "normal", std = "{std} rpm" }}
"load.mass" = {{ dist = "uniform", low = "20 kg", high = "30 kg" }}
"""
RPM = math.pi / 30.0
TIP_RADIUS = 0.024 + 0.001  # R + x_max [m]


def study_text(z: float = 0.5, std: float = 30.0) -> str:
    """The study with its tip speed limit at ``z`` standard deviations of the speed above the mean."""
    limit = TIP_RADIUS * (1450.0 + z * std) * RPM
    return STUDY.format(limit=limit, std=std)


@pytest.fixture()
def study_file(tmp_path: Path) -> Path:
    path = tmp_path / "mine.toml"
    path.write_text(study_text())
    return path


def _yield_of(result: RobustResult, constraint: str) -> pd.Series:
    table = result.yield_frame().set_index("constraint")
    return table.loc[constraint]


@pytest.mark.parametrize(("z", "std"), [(0.5, 30.0), (-1.2, 45.0)])
def test_yield_of_a_linear_constraint_with_a_normal_input_is_phi(tmp_path: Path, z: float, std: float) -> None:
    path = tmp_path / "mine.toml"
    path.write_text(study_text(z, std))
    n = 300
    plan = plan_robust(load_study(path), samples=n, method="lhs")
    result = run_robust(plan, SerialExecutor(), tmp_path)
    row = _yield_of(result, "tip_speed")
    expected = norm.cdf(z)
    # a Latin hypercube puts one sample in each of n equal-probability strata of the speed, and the constraint
    # passes below one speed: the count of passing samples is n Phi(z) to within one sample
    assert abs(row["yield_pct"] / 100.0 - expected) <= 1.0 / n + 1e-12
    assert row["ci_low_pct"] / 100.0 <= expected <= row["ci_high_pct"] / 100.0
    # the constraint's margin is linear in the speed: its P50 is the margin at the median speed, in closed form
    median = result.quantile_frame().set_index("statistic").loc["P50", "margin_tip_speed_pct"]
    limit = TIP_RADIUS * (1450.0 + z * std) * RPM
    assert median == pytest.approx(100.0 * (1.0 - TIP_RADIUS * 1450.0 * RPM / limit), abs=100.0 * 3.0 * std / 1450 / n)


def test_clopper_pearson_covers_at_least_its_level() -> None:
    rng = np.random.default_rng(7)
    for p, n in ((0.5, 40), (0.9, 60), (0.99, 200), (0.03, 100)):
        draws = rng.binomial(n, p, size=1500)
        covered = np.mean([lo <= p <= hi for lo, hi in (yield_interval(int(k), n) for k in draws)])
        # exact intervals are conservative: coverage >= 95 % (1500 draws: Monte Carlo error about 0.6 %)
        assert covered >= 0.95 - 0.015, (p, n, covered)
    low, high = yield_interval(10, 10)  # k = n: [(alpha/2)^(1/n), 1], closed form
    assert high == 1.0 and low == pytest.approx(0.025 ** (1 / 10))


def _fake_result(spec_study, method: str, n: int, coefficients: tuple[float, ...], tmp_path: Path) -> RobustResult:
    """A robust result whose one output is the additive ``sum a_i x_i`` of the sampled inputs (no check run)."""
    plan = plan_robust(spec_study, samples=n, method=method, seed=4)
    y = plan.values @ np.asarray(coefficients)
    rows = []
    for point, value in zip(plan.points, y, strict=True):
        row = {"point": point.index, "key": point.key, **dict(point.inputs), "status": "ok", "error_message": ""}
        row.update({"margin_linear_pct": float(value), "pass_linear": bool(value > 0), "pass_all": bool(value > 0)})
        rows.append(row)
    return RobustResult(plan, rows)


def test_sobol_indices_of_an_additive_function(study_file: Path, tmp_path: Path) -> None:
    text = study_file.read_text().split("[uncertainty.inputs]")[0] + (
        "[uncertainty.inputs]\n"
        '"load.mass" = { dist = "uniform", low = "20 kg", high = "30 kg" }\n'
        '"load.viscous" = { dist = "uniform", low = "800 N*s/m", high = "1000 N*s/m" }\n'
        '"load.coulomb" = { dist = "normal", mean = "50 N", std = "4 N" }\n'
    )
    study = parse_study(tomllib.loads(text), name="additive")
    a = (1.0, 0.1, 1.0)
    variances = np.array([10.0**2 / 12.0, 200.0**2 / 12.0, 4.0**2]) * np.square(a)
    expected = variances / variances.sum()  # additive: S1 = ST = a_i^2 Var x_i / sum
    table = _fake_result(study, "sobol", 8000, a, tmp_path).sensitivity_frame()
    assert list(table["method"].unique()) == ["sobol"]
    assert table["S1"].to_numpy() == pytest.approx(expected, abs=0.05)
    assert table["ST"].to_numpy() == pytest.approx(expected, abs=0.05)
    # the bootstrap intervals are honest here: each covers the analytic value within two half-widths
    assert (np.abs(table["ST"] - expected) <= 2 * table["ST_conf"] + 0.01).all()
    given = _fake_result(study, "lhs", 3000, a, tmp_path).sensitivity_frame()
    assert list(given["method"].unique()) == ["rbd-fast"] and given["ST"].isna().all()
    assert given["S1"].to_numpy() == pytest.approx(expected, abs=0.06)


def test_sensitivity_of_the_real_check(study_file: Path, tmp_path: Path) -> None:
    plan = plan_robust(load_study(study_file), samples=300, method="sobol")
    result = run_robust(plan, SerialExecutor(), tmp_path)
    table = result.sensitivity_frame()
    tip = table[table["output"] == "margin_tip_speed_pct"].set_index("input")
    # omega (R + x_max) does not see the load: all its variance is the speed's
    assert tip.loc["pump.speed", "ST"] == pytest.approx(1.0, abs=0.05)
    assert abs(tip.loc["load.mass", "ST"]) < 0.02
    assert any("does not vary" in note and "margin_rotor_gap_pct" in note for note in result.notes)  # geometry only
    # the yield counts Saltelli's A and B rows only: 2 x 64 base rows of the 256 (d = 2: 64 (2 + 2) rows)
    assert len(result.rows) == 256 and result.yield_frame().set_index("constraint").loc["all", "samples"] == 128
    row = result.yield_frame().set_index("constraint").loc["tip_speed"]
    assert row["ci_low_pct"] / 100 <= norm.cdf(0.5) <= row["ci_high_pct"] / 100  # the study's limit is at z = 0.5


def _robust(study: Path, out: Path, *args: str) -> dict[str, bytes]:
    result = runner.invoke(app, ["robust", str(study), "-o", str(out), "--no-plots", *args])
    assert result.exit_code == 0, result.output
    names = ("robust.csv", "yield.csv", "quantiles.csv", "robust_sensitivity.csv")
    return {name: (out / name).read_bytes() for name in names}


def test_same_seed_same_bytes_across_executors(study_file: Path, tmp_path: Path) -> None:
    serial = _robust(study_file, tmp_path / "serial", "--samples", "48", "--executor", "serial")
    local = _robust(study_file, tmp_path / "local", "--samples", "48", "--workers", "2")
    assert serial == local
    other = _robust(study_file, tmp_path / "other", "--samples", "48", "--executor", "serial", "--seed", "9")
    assert other["robust.csv"] != serial["robust.csv"]
    entry = read_manifest(tmp_path / "local")["runs"]["robust"]
    assert entry["seed"] == 3 and entry["method"] == "lhs" and entry["samples"] == 48
    assert entry["inputs"]["pump.speed_rpm"]["key"] == "pump.speed"
    assert entry["defaults_used"] == ["method = lhs"]  # samples from the flag, seed from the study


def test_csv_columns_are_in_the_glossary_with_units(study_file: Path, tmp_path: Path) -> None:
    _robust(study_file, tmp_path / "out", "--samples", "20", "--executor", "serial")
    frame = pd.read_csv(tmp_path / "out" / "robust.csv")
    assert {"pump.speed_rpm", "load.mass_kg", "pass_all", "pass_tip_speed", "margin_tip_speed_pct"} <= set(frame)
    assert frame["pump.speed_rpm"].between(1450 - 6.1 * 30, 1450 + 6.1 * 30).all()  # rpm, not rad/s
    for name in ("robust.csv", "yield.csv", "quantiles.csv", "robust_sensitivity.csv"):
        for column in pd.read_csv(tmp_path / "out" / name, nrows=0).columns:
            assert describe(column), column


def test_resume_after_a_kill_equals_an_uninterrupted_run(study_file: Path, tmp_path: Path) -> None:
    args = ("--samples", "400", "--executor", "serial")
    reference = _robust(study_file, tmp_path / "ref", *args)
    out = tmp_path / "killed"
    out.mkdir()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "vdesign", "robust", str(study_file), "-o", str(out), "--no-plots", *args]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    journal = out / JOURNAL
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (journal.is_file() and journal.stat().st_size > 0):
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    with journal.open("a") as handle:  # a kill mid-line leaves a fragment
        handle.write('{"key": "cut-sh')
    finished = len(read_journal(journal))
    assert 0 < finished < 400
    resumed = _robust(study_file, out, *args, "--resume")
    assert resumed == reference
    assert read_manifest(out)["runs"]["robust"]["resumed"] == finished


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--method", "halton"], "--method must be mc, lhs or sobol"),
        (["--samples", "0"], "--samples must be at least 1"),
        (["--samples", "2000000"], "above the limit"),
        (["--seed", "-1"], "--seed must be"),
        (["--workers", "0"], "--workers must be at least 1"),
        (["--executor", "gpu"], "--executor must be"),
    ],
)
def test_hostile_flags_are_one_line(study_file: Path, tmp_path: Path, args: list[str], says: str) -> None:
    result = runner.invoke(app, ["robust", str(study_file), "-o", str(tmp_path / "o"), *args])
    assert result.exit_code == 2 and says in result.output
    assert "Traceback" not in result.output


@pytest.mark.parametrize(
    ("body", "says"),
    [
        ("", "no [uncertainty] section"),
        ('[uncertainty.inputs]\n"pump.sped" = { tol = "5 rpm" }\n', "did you mean 'speed'"),
        ('[uncertainty.inputs]\n"pump.speed" = { tol = "5 mm" }\n', "not a spread in rad/s"),
        ('[uncertainty.inputs]\n"pump.stator_radius" = { tol = "30 mm" }\n', "lowest value sampled"),
        ('[uncertainty]\nmethod = "quasi"\n', "uncertainty.method"),
    ],
)
def test_hostile_studies_are_one_line(study_file: Path, tmp_path: Path, body: str, says: str) -> None:
    base = study_file.read_text().split("[uncertainty]")[0]
    path = tmp_path / "bad.toml"
    path.write_text(base + body)
    result = runner.invoke(app, ["robust", str(path), "-o", str(tmp_path / "o")])
    assert result.exit_code == 2 and says in result.output, result.output
    assert len(result.output.strip().splitlines()) == 1


def test_a_sample_that_cannot_be_built_fails_and_is_counted(study_file: Path, tmp_path: Path) -> None:
    # rotor radius up to the ring's: rotors above R - x_max - min_rotor_gap = 22.95 mm touch the ring at full
    # offset (vdesign.pumps.vane.VaneGeometry.validate): they fail geometry and every other constraint is unknown
    text = study_file.read_text() + '"pump.rotor_radius" = { dist = "uniform", low = "22.5 mm", high = "23.6 mm" }\n'
    path = tmp_path / "tight.toml"
    path.write_text(text)
    plan = plan_robust(load_study(path), samples=40, method="lhs")
    result = run_robust(plan, SerialExecutor(), tmp_path)
    frame = result.to_frame()
    table = result.yield_frame().set_index("constraint")
    unbuilt = frame["pass_geometry"] == False  # noqa: E712 - the column also holds empty cells
    assert unbuilt.any() and (~unbuilt).any()
    assert frame.loc[unbuilt, "geometry_message"].str.len().gt(0).all()
    assert not frame.loc[unbuilt, "pass_all"].any() and frame.loc[unbuilt, "margin_tip_speed_pct"].isna().all()
    assert table.loc["geometry", "samples"] == 40 and table.loc["geometry", "passed"] == int((~unbuilt).sum())
    assert table.loc["tip_speed", "samples"] == int((~unbuilt).sum())
    assert table.loc["all", "passed"] <= int((~unbuilt).sum()) and table.loc["all", "errors"] == 0
    (tmp_path / "w").mkdir()
    assert "yield.csv" in write_robust(result, tmp_path / "w", plots=True)
    assert (tmp_path / "w" / "tornado.png").is_file() and (tmp_path / "w" / "robust_hist.png").is_file()


def test_an_input_the_requirement_overrides_is_named(study_file: Path, tmp_path: Path) -> None:
    # [requirements] tip_clearance wins over [pump]'s (vdesign.sizing.requirements): sampling the pump's moves nothing
    text = study_file.read_text().replace("[requirements]\n", '[requirements]\ntip_clearance = "6 um"\n', 1)
    text += '"pump.tip_clearance" = { tol = "2 um" }\n"pump.axial_clearance" = { tol = "2 um" }\n'
    path = tmp_path / "override.toml"
    path.write_text(text)
    plan = plan_robust(load_study(path), samples=8)
    assert plan.inert == ("pump.tip_clearance",)
    result = runner.invoke(app, ["robust", str(path), "-o", str(tmp_path / "o"), "-n", "8", "--executor", "serial"])
    assert result.exit_code == 0 and "pump.tip_clearance moves no margin" in result.output
