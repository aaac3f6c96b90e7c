"""The command line through typer's runner: exit codes, one-line errors, files written."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from vdesign.cli import app

runner = CliRunner()
ROOT = Path(__file__).resolve().parent.parent


def test_help_lists_commands() -> None:
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    for command in ("init", "pump"):
        assert command in result.output


def test_init_writes_a_valid_study(tmp_path: Path) -> None:
    from vdesign.study import load_study

    target = tmp_path / "new.toml"
    result = runner.invoke(app, ["init", str(target)])
    assert result.exit_code == 0, result.output
    assert load_study(target).pump.vane_count == 4
    again = runner.invoke(app, ["init", str(target)])
    assert again.exit_code == 2 and "exists" in again.output


def test_init_unknown_template(tmp_path: Path) -> None:
    result = runner.invoke(app, ["init", str(tmp_path / "x.toml"), "--template", "nope"])
    assert result.exit_code == 2
    assert "unknown template 'nope'" in result.output


def _study(tmp_path: Path, pump_lines: str) -> Path:
    """A study of the thesis pump (tests/rig.py) with ``pump_lines`` in place of its own keys."""
    import tomllib

    from rig import RIG

    try:
        given = set(tomllib.loads(pump_lines))
    except tomllib.TOMLDecodeError:
        given = set()
    rig = "\n".join(f"{k} = {v!r}".replace("'", '"') for k, v in RIG["pump"].items() if k not in given)
    path = tmp_path / "s.toml"
    path.write_text(f'name = "s"\n[fluid]\npreset = "water"\n[pump]\n{rig}\n{pump_lines}\n')
    return path


def test_pump_writes_its_tables(tmp_path: Path) -> None:
    import pandas as pd

    out = tmp_path / "out"
    result = runner.invoke(app, ["pump", str(ROOT / "studies" / "prototype.toml"), "-o", str(out)])
    assert result.exit_code == 0, result.output
    for name in ("pump_summary.csv", "pump_curve.csv", "pump_ripple.csv", "manifest.json", "pump_curve.png"):
        assert (out / name).is_file(), name
    summary = pd.read_csv(out / "pump_summary.csv")
    # ideal flow at max offset = displacement x shaft speed: a cross-check between two columns
    assert summary["max_flow_L_min"][0] == pytest.approx(summary["displacement_cm3_rev"][0] * 1e-3 * 1750, rel=1e-6)
    curve = pd.read_csv(out / "pump_curve.csv")
    assert curve["offset_mm"].min() == -0.7 and curve["offset_mm"].max() == 0.7


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        ('stator_radius = "16 mm"\nrotor_radius = "16 mm"', "rotor_radius"),
        ('max_offset = "1.5 mm"', "max_offset"),
        ("vane_count = 1", "vane_count"),
        ('vane_count = 20\nvane_width = "4 mm"', "do not fit the rotor"),
        ('depth = "-16 mm"', "pump.depth: must be positive"),
        ('stator_radiuss = "17 mm"', "did you mean 'stator_radius'"),
        ('depth = "16 parsecs per fortnight"', "pump.depth"),
        ('depth = "16 kg"', "is not a length"),
    ],
)
def test_pump_bad_input_is_one_line(tmp_path: Path, lines: str, message: str) -> None:
    result = runner.invoke(app, ["pump", str(_study(tmp_path, lines)), "-o", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert result.output.count("\n") == 1 and "Traceback" not in result.output


def test_missing_study_file(tmp_path: Path) -> None:
    result = runner.invoke(app, ["pump", str(tmp_path / "nope.toml")])
    assert result.exit_code == 2 and "no such study file" in result.output


def test_report_renders_a_run(tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert runner.invoke(app, ["pump", str(ROOT / "studies" / "prototype.toml"), "-o", str(out)]).exit_code == 0
    result = runner.invoke(app, ["report", str(out)])
    assert result.exit_code == 0, result.output
    page = (out / "report.html").read_text()
    for name in ("pump_summary.csv", "pump_curve.csv", "pump_ripple.csv", "data:image/png;base64,", "prototype"):
        assert name in page
    assert (out / "report.html").stat().st_mode & 0o044  # readable by others, not mkstemp's 0600


def test_report_on_an_empty_folder(tmp_path: Path) -> None:
    result = runner.invoke(app, ["report", str(tmp_path)])
    assert result.exit_code == 2 and "nothing" not in result.output and "no CSV tables" in result.output


def test_pump_on_the_piston_study(tmp_path: Path) -> None:
    import pandas as pd

    out = tmp_path / "piston"
    result = runner.invoke(app, ["pump", str(ROOT / "studies" / "piston_pump.toml"), "-o", str(out)])
    assert result.exit_code == 0, result.output
    summary = pd.read_csv(out / "pump_summary.csv")
    # velocity-control paper eq 15 per revolution: 2 N A_p R_p tan(a), computed here from the study's numbers
    import math

    expected = 2 * 7 * math.pi * 0.010**2 / 4 * 0.020 * math.tan(math.radians(17)) * 1e6
    assert summary.displacement_cm3_rev[0] == pytest.approx(expected, rel=1e-9)
    assert pd.read_csv(out / "pump_curve.csv").columns[0] == "swash_angle_deg"


def test_piston_pump_needs_its_leakage(tmp_path: Path) -> None:
    study = tmp_path / "p.toml"
    study.write_text(
        '[pump]\ntype = "piston"\npiston_count = 7\npiston_diameter = "10 mm"\npitch_radius = "20 mm"\n'
        'max_angle = "17 deg"\n'
    )
    result = runner.invoke(app, ["pump", str(study), "-o", str(tmp_path / "o")])
    assert result.exit_code == 2 and "leakage_coefficient" in result.output


# ------------------------------------------------------------------ tables without rich off a terminal
_CELL = st.one_of(
    st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=14),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**12), 10**12),
    st.booleans(),
)
_NAME = st.text(st.characters(min_codepoint=32, max_codepoint=126), min_size=1, max_size=24)


def _rich_text(title, header, justify, cells) -> str:
    import contextlib
    import io

    from vdesign import cli

    out = io.StringIO()  # not a terminal: rich writes no styles, as into a pipe
    with contextlib.redirect_stdout(out):
        cli._rich_table(title, header, justify, cells)
    return out.getvalue()


@settings(max_examples=150, deadline=None)
@given(title=_NAME, mapping=st.dictionaries(_NAME, _CELL, min_size=1, max_size=8))
def test_plain_table_of_a_mapping_is_what_rich_prints(title, mapping):
    """Expected text: rich itself (the same table drawn by rich on a 120-column non-terminal); where the plain
    text cannot match (too wide, padded names) it must decline, never differ."""
    from vdesign import cli

    header, justify = ["quantity", "value"], ["left", "right"]
    cells = [[str(k), cli._fmt(v)] for k, v in mapping.items()]
    plain = cli._plain_table(title, header, justify, cells)
    if plain is not None:
        assert plain == _rich_text(title, header, justify, cells)


@settings(max_examples=100, deadline=None)
@given(
    title=_NAME,
    names=st.lists(_NAME, min_size=1, max_size=9, unique=True),
    data=st.data(),
)
def test_plain_table_of_records_is_what_rich_prints(title, names, data):
    from vdesign import cli

    n_rows = data.draw(st.integers(1, 5))
    cells = [[cli._fmt(data.draw(_CELL)) for _ in names] for _ in range(n_rows)]
    justify = ["right"] * len(names)
    plain = cli._plain_table(title, names, justify, cells)
    if plain is not None:
        assert plain == _rich_text(title, names, justify, cells)


def test_plain_table_declines_what_rich_would_wrap_or_measure():
    from vdesign import cli

    wide = [["x" * 70, "y" * 60]]
    assert cli._plain_table("t", ["a", "b"], ["left", "right"], wide) is None  # > 120 columns: rich shrinks
    assert cli._plain_table("t", ["a", "b"], ["left", "right"], [["\u00b5m", "1"]]) is None  # not ASCII
    assert cli._plain_table("t", ["a", "b"], ["left", "right"], []) is None
    assert cli._plain_table("a title longer than the table", ["a"], ["left"], [["1"]]) is None
