"""Issue 15 adversarial pass: hostile names, manifests and case files get one clear line (exit 2) or print as text.

Each test draws a class of inputs: rich console markup in names from files (study name, motor name), a manifest
run whose command field is blank, a cases CSV whose first case is unusable. The expected behaviour is the rule
the test states (a name is printed as written; a bad file names itself and the row), not the code's own output.
"""

from __future__ import annotations

import json
from pathlib import Path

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
