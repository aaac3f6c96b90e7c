"""Inputs that come back by name: hostile names, manifests and case files get one clear line (exit 2) or print as text.

Each test draws a class of inputs: rich console markup in names from files (study name, motor name), a manifest
run whose command field is blank, a cases CSV whose first case is unusable. The expected behaviour is the rule
the test states (a name is printed as written; a bad file names itself and the row), not the code's own output.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from vdesign.cli import app

ROOT = Path(__file__).resolve().parent.parent
FEED = ROOT / "tests" / "data" / "feed_axis.toml"  # a new user's oil feed axis, not the thesis rig
runner = CliRunner()

# names with rich console markup: unbalanced closing tags raised MarkupError (exit 3, "internal error")
markup = st.builds(
    lambda a, tag, b: f"{a}{tag}{b}",
    st.text(alphabet="abc _-", min_size=1, max_size=5),
    st.sampled_from(["[/bold]", "[/]", "[red]", "[link=file:///etc/passwd]", "[bold", "]", "[[/]]", "[/red][/"]),
    st.text(alphabet="xyz", max_size=4),
)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=markup)
def test_a_study_name_with_markup_prints_as_written(tmp_path: Path, name: str) -> None:
    text = FEED.read_text(encoding="utf-8").replace('name = "feed_axis"', "name = " + tomli_w.dumps({"n": name})[4:])
    study = tmp_path / "markup.toml"
    study.write_text(text, encoding="utf-8")
    result = runner.invoke(app, ["pump", str(study), "-o", str(tmp_path / "out"), "--no-plots"])
    assert result.exit_code == 0, result.output
    assert f"pump: {name}" in result.output  # the table title, character for character


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=markup)
def test_a_motor_name_with_markup_prints_as_written(tmp_path: Path, name: str) -> None:
    cat = tmp_path / "motors.csv"
    quoted = '"' + name.replace('"', '""') + '"'
    cat.write_text(f"name,rated_torque_Nm,peak_torque_Nm,rated_speed_rpm\n{quoted},50,200,3000\n", encoding="utf-8")
    out = tmp_path / "out"
    result = runner.invoke(app, ["check", str(FEED), "-o", str(out), "--motors", str(cat), "--no-plots"])
    assert result.exit_code in (0, 1) and "internal error" not in result.output, result.output
    assert name.strip() in result.output  # the catalogue reader trims a cell, as every CSV field it reads


@pytest.mark.parametrize("blank", ["", " ", "\t"])
def test_a_manifest_entry_with_a_blank_command_field_is_reported_by_its_key(tmp_path: Path, blank: str) -> None:
    (tmp_path / "check.csv").write_text("constraint,value,limit,unit,sense,margin_pct,ok\nhub,8,7,mm,>=,14.3,True\n")
    entry = {"command": blank, "files": ["check.csv"], "study": {"name": "s", "source": "s.toml", "sha256": "0"}}
    (tmp_path / "manifest.json").write_text(json.dumps({"format": 2, "runs": {"check": entry}}))
    result = runner.invoke(app, ["report", str(tmp_path)])
    assert result.exit_code == 0, result.output
    page = (tmp_path / "report.html").read_text()
    assert 'id="card-check"' in page and "<b>check</b>" in page


@pytest.mark.parametrize(
    ("cell", "why"),
    [("nan Hz", "not a finite number"), ("=1+1", "has no place in a quantity"), ("inf", "not a finite number")],
)
def test_an_unusable_first_case_names_the_file_and_row(tmp_path: Path, cell: str, why: str) -> None:
    study = tmp_path / "sw.toml"
    study.write_text(f'extends = "{FEED.as_posix()}"\nname = "sw"\n[sweep]\nevaluate = "pump"\n', encoding="utf-8")
    cases = tmp_path / "cases.csv"
    cases.write_text(f"requirements.frequency\n{cell}\n2 Hz\n", encoding="utf-8")
    result = runner.invoke(app, ["sweep", str(study), "--cases", str(cases), "-o", str(tmp_path / "o")])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {cases}: row 2 (the first case): ") and why in lines[0]


# ------------------------------------------------------------------ vdesign robust / [uncertainty]
# A new user's spreads on the oil feed axis (not the thesis rig): ring bore tolerance, tip clearance, oil
# temperature, load mass. Each test states where its expected value comes from.
UNCERTAIN = """
[uncertainty]
seed = 3
[uncertainty.inputs]
"pump.stator_radius" = { tol = ["0 um", "+20 um"] }
"pump.tip_clearance" = { dist = "triangular", low = "3 um", mode = "6 um", high = "15 um" }
"fluid.temperature" = { dist = "uniform", low = "30 degC", high = "70 degC" }
"load.mass" = { dist = "normal", std = "4 kg" }
"""


def _robust_study(tmp_path: Path, extra: str = "", inputs: str | None = None) -> Path:
    section = UNCERTAIN if inputs is None else UNCERTAIN.split('"pump.stator_radius"')[0] + inputs + "\n"
    text = f'extends = "{FEED.as_posix()}"\nname = "feed_axis_robust"\n[pump]\ntip_clearance = "6 um"\n'
    path = tmp_path / "robust_feed.toml"
    path.write_text(text + section + extra, encoding="utf-8")
    return path


def test_the_weakest_constraint_is_the_one_closest_to_its_limit_not_a_pass_fail_rule(tmp_path: Path) -> None:
    """``weakest`` ranked ``geometry`` (a rule without a margin, given -inf) first at every tie, so a run in which
    every constraint passes named it the weakest. Expected: recomputed here from robust.csv: among the
    constraints of lowest yield, the one whose margin has the lowest 5th percentile (numpy's percentile)."""
    from vdesign.batch.executors import make_executor
    from vdesign.batch.robust import plan_robust, run_robust
    from vdesign.study import load_study

    plan = plan_robust(load_study(_robust_study(tmp_path)), 24, "lhs", 3)
    (tmp_path / "o").mkdir()
    pool = make_executor("serial", 1)
    try:
        result = run_robust(plan, pool, tmp_path / "o")
    finally:
        pool.close()
    frame = result.to_frame()
    flags = [c for c in frame.columns if c.startswith("pass_") and c != "pass_all"]
    yields = {c[5:]: float(frame[c].astype(float).mean()) for c in flags}
    lowest = min(yields.values())
    tied = [c for c, y in yields.items() if y == lowest and f"margin_{c}_pct" in frame]
    assert tied, "the feed axis must have a margin constraint at the lowest yield for this test to bite"
    p5 = {c: float(np.percentile(frame[f"margin_{c}_pct"].to_numpy(dtype=float), 5)) for c in tied}
    assert result.weakest() == min(p5, key=lambda c: p5[c])
    assert result.weakest() != "geometry"


def _saltelli_rows(d: int, n: int) -> int:
    """Saltelli's design without second order terms: base * (d + 2) rows, base the largest power of two with
    base * (d + 2) <= n, and at least 2 (Saltelli 2002; SALib sample.sobol wants a power of two)."""
    base = 2
    while 2 * base * (d + 2) <= n:
        base *= 2
    return base * (d + 2)


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(n=st.integers(min_value=1, max_value=200))
def test_a_sobol_run_of_another_size_than_asked_says_so(tmp_path: Path, n: int) -> None:
    """``--method sobol --samples 5`` ran 12 samples (and 2000 ran 1536) while the table said only "samples 12":
    the size the user asked for was silently replaced. Expected: the closed form of the design's size."""
    from vdesign.batch.robust import plan_robust
    from vdesign.study import load_study

    plan = plan_robust(load_study(_robust_study(tmp_path)), n, "sobol", 1)
    rows = _saltelli_rows(4, n)
    assert len(plan.points) == rows
    said = [note for note in plan.notes if note.startswith("sobol:")]
    assert said == ([] if rows == n else [said[0]]) and (rows == n or f"{rows} samples, not the {n} asked" in said[0])


def test_a_sweep_section_is_said_not_applied_by_robust(tmp_path: Path) -> None:
    """A study with [sweep] and [uncertainty] ran robust at the nominal point with the axes silently dropped."""
    sweep = '\n[sweep]\nevaluate = "pump"\n[sweep.axes]\n"load.mass" = ["30 kg", "60 kg"]\n'
    out = tmp_path / "o"
    args = ["robust", str(_robust_study(tmp_path, sweep)), "-o", str(out), "-n", "4", "--no-plots"]
    result = runner.invoke(app, [*args, "--executor", "serial"])
    assert result.exit_code == 0, result.output
    assert "note: [sweep] is not applied" in result.output
    assert any("[sweep] is not applied" in n for n in json.loads((out / "manifest.json").read_text())
               ["runs"]["robust"]["sensitivity_notes"])  # fmt: skip


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    key=st.sampled_from(["pump.stator_radius", "pump.rotor_radius", "pump.vane_width", "pump.depth"]),
    half_mm=st.floats(min_value=41.0, max_value=500.0),
)
def test_a_tolerance_wider_than_the_part_names_the_file_and_key(tmp_path: Path, key: str, half_mm: float) -> None:
    """A band wider than the part (a negative radius at its low end) was refused without the file's name,
    unlike every other error of the section. Expected: the rule every study error follows (file: key: cause)."""
    study = _robust_study(tmp_path, inputs=f'"{key}" = {{ tol = "{half_mm} mm" }}')
    result = runner.invoke(app, ["robust", str(study), "-o", str(tmp_path / "o"), "-n", "4", "--no-plots"])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: robust_feed.toml: uncertainty.inputs: {key}: ")
    assert "must be positive" in lines[0] and "Traceback" not in result.output


@pytest.mark.parametrize(("low_f", "high_f"), [(60.0, 120.0), (-40.0, 212.0), (32.0, 33.0)])
def test_a_temperature_range_in_degf_is_read_as_temperatures_and_a_degf_tolerance_as_a_spread(
    tmp_path: Path, low_f: float, high_f: float
) -> None:
    """Expected: the definition of the Fahrenheit scale, K = (F - 32) * 5/9 + 273.15, and a spread of 1 degF
    = 5/9 K (NIST SP 811, B.8), computed here without pint."""
    from vdesign.study import load_study
    from vdesign.uncertainty import parse

    inputs = f'"fluid.temperature" = {{ dist = "uniform", low = "{low_f} degF", high = "{high_f} degF" }}\n'
    inputs += '"load.mass" = { tol = "±10 degF" }'
    bad = _robust_study(tmp_path, inputs=inputs)
    result = runner.invoke(app, ["robust", str(bad), "-o", str(tmp_path / "o"), "-n", "4"])
    assert result.exit_code == 2 and "load.mass.tol" in result.output  # degF is no spread of a mass
    spec = parse(
        load_study(_robust_study(tmp_path, inputs=inputs.splitlines()[0] + '\n"pump.depth" = { tol = "2 um" }'))
    )
    low, high = spec.inputs[0].params
    assert low == pytest.approx((low_f - 32.0) * 5.0 / 9.0 + 273.15, abs=1e-9)
    assert high == pytest.approx((high_f - 32.0) * 5.0 / 9.0 + 273.15, abs=1e-9)
    temp = _robust_study(tmp_path, '\n[fluid]\ntemperature = "50 degC"\n', '"fluid.temperature" = { tol = "±10 degF" }')
    (item,) = parse(load_study(temp)).inputs
    assert item.params == pytest.approx((323.15 - 50.0 / 9.0, 323.15 + 50.0 / 9.0), abs=1e-9)


# ------------------------------------------------------------------------------ piston pumps
PISTON = ROOT / "studies" / "piston_pump.toml"


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    count=st.integers(min_value=2, max_value=25),
    pitch_mm=st.floats(min_value=5.0, max_value=60.0),
    ratio=st.one_of(st.floats(min_value=1.001, max_value=3.0), st.floats(min_value=0.3, max_value=0.95)),
)
def test_piston_bores_that_overlap_on_the_pitch_circle_are_refused(
    tmp_path: Path, count: int, pitch_mm: float, ratio: float
) -> None:
    """``vdesign pump`` reported 107.6 cm^3/rev for seven 40 mm bores on a 20 mm pitch radius, bores that
    overlap. Expected: the closed form of the chord between neighbouring bore centres, 2 R sin(pi/N), computed
    here; a bore at least that wide cannot be drilled (one line, exit 2), a narrower one is a pump (exit 0)."""
    import math

    diameter_mm = ratio * 2.0 * pitch_mm * math.sin(math.pi / count)
    text = PISTON.read_text(encoding="utf-8")
    for old, new in (("piston_count = 7", f"piston_count = {count}"),
                     ('piston_diameter = "10 mm"', f'piston_diameter = "{diameter_mm!r} mm"'),
                     ('pitch_radius = "20 mm"', f'pitch_radius = "{pitch_mm!r} mm"'),
                     ('speed = "1000 rpm"', 'speed = "1450 rpm"')):  # fmt: skip
        assert old in text
        text = text.replace(old, new)
    study = tmp_path / "bores.toml"
    study.write_text(text, encoding="utf-8")
    result = runner.invoke(app, ["pump", str(study), "-o", str(tmp_path / "o"), "--no-plots"])
    if ratio >= 1.0:
        assert result.exit_code == 2, result.output
        lines = result.output.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: pump: piston_diameter ") and "overlap" in lines[0]
    else:
        assert result.exit_code == 0, result.output


# ------------------------------------------------------------------------- motor catalogue rows
HEADER = "name,rated_torque_Nm,peak_torque_Nm,rated_speed_rpm,max_speed_rpm\n"


def _catalogue(tmp_path: Path, rows: str) -> Path:
    path = tmp_path / "motors.csv"
    path.write_text(HEADER + rows, encoding="utf-8")
    return path


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rated=st.floats(min_value=0.1, max_value=100.0), share=st.floats(min_value=0.01, max_value=0.99))
def test_a_motor_whose_peak_torque_is_below_its_continuous_torque_is_refused(
    tmp_path: Path, rated: float, share: float
) -> None:
    """A row with peak < rated torque (columns swapped) was taken as a motor. Expected: the rule of every servo
    datasheet (the instantaneous maximum is at least the continuous torque); equal is allowed."""
    from vdesign.sizing.motors import MotorError, load_motors

    peak = rated * share
    with pytest.raises(MotorError, match=r"row 2 \(M1\) peak_torque_Nm: .* below its continuous torque"):
        load_motors(_catalogue(tmp_path, f"M1,{rated!r},{peak!r},3000,6000\n"))
    (motor,) = load_motors(_catalogue(tmp_path, f"M1,{rated!r},{rated!r},3000,3000\n"))
    assert motor.peak_torque == rated


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ("M1,5,10,3000,6000\nM2,5,10,3000,6000\nM1,6,12,3000,6000\n", r"row 4 name: 'M1' is already row 2"),
        ("M1,5,10,6000,3000\n", r"row 2 \(M1\) max_speed_rpm: 3000 is below its rated speed 6000 rpm"),
        ("M1,5\n", r"row 2 has 2 cells, the header 5 columns"),
        ("M1,5,10,3000,6000,7,8\n", r"row 2 has 7 cells, the header 5 columns"),
    ],
)
def test_a_catalogue_row_that_cannot_be_a_motor_names_its_row(tmp_path: Path, rows: str, message: str) -> None:
    """Duplicate names (which motor is picked?), a top speed below the rated one, and rows of the wrong width
    (the message said "5 columns expected, another number found"). Expected: one line naming file and row."""
    cat = _catalogue(tmp_path, rows)
    result = runner.invoke(app, ["check", str(FEED), "-o", str(tmp_path / "o"), "--motors", str(cat), "--no-plots"])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {cat}: ")
    assert re.search(message, lines[0]), lines[0]
