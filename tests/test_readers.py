"""Readers of input CSVs and of run tables: units from column names, the sampling rule of a recorded reference,
identification that refuses data and fits that are no model, tables of another schema, escaped text, a recording's
or a load profile's bad row named by its file line, a recorded reference's filter corner.

Expected values: closed forms (a sine and its samples, unit factors from their definitions: 1 in = 25.4 mm,
1 min = 60 s; a 2nd-order Butterworth run forwards and backwards keeps ``1 / (1 + (f / f_c)^4)`` of a component
at ``f``), the FIT's definition (0 % is the output's mean), the DXF Reference's control codes, and the files the
tests write (a data row's file line is its index + 2, blank lines counted).
"""

from __future__ import annotations

import io
import math
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from vdesign.cli import app
from vdesign.load_profile import ProfileError, read_profile_csv
from vdesign.study import StudyError, column_scale, parse_study
from vdesign.sysid import DataError, load_log, run_identify
from vdesign.trajectory import Trajectory, TrajectoryError, recorded_bandwidth, sample

runner = CliRunner()

#: Time units and their factor to seconds, by definition (SI prefixes, 1 min = 60 s, 1 h = 3600 s).
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "min": 60.0, "h": 3600.0}


def _sine_csv(path: Path, time_unit: str, value_column: str, value_scale: float, f: float, duration: float) -> Path:
    """A recorded sine ``5 mm sin(2 pi f t)`` at 1 kHz, time in ``time_unit``, value in ``value_scale`` m."""
    t = np.arange(int(duration * 1000) + 1) / 1000.0
    x = 5e-3 * np.sin(2 * math.pi * f * t)
    pd.DataFrame({f"time_{time_unit}": t / TIME_UNITS[time_unit], value_column: x / value_scale}).to_csv(
        path, index=False
    )
    return path


# ------------------------------------------------------------------------------------- units from names
@pytest.mark.parametrize("unit", sorted(TIME_UNITS))
def test_a_trajectory_time_column_is_read_in_its_suffix_unit(tmp_path, unit):
    path = _sine_csv(tmp_path / "ref.csv", unit, "position_mm", 1e-3, 1.0, 2.0)
    traj = Trajectory(kind="csv", file=str(path), column="position_mm", time_column=f"time_{unit}",
                      duration=2.0, bandwidth=50.0)  # fmt: skip
    t = np.array([0.25, 0.75, 1.25])  # the peaks of a 1 Hz sine: +5, -5, +5 mm
    x = sample(traj, np.linspace(0, 2, 2001)).position[np.searchsorted(np.linspace(0, 2, 2001), t)]
    assert np.allclose(x, 5e-3 * np.sin(2 * math.pi * t), atol=5e-5)


@pytest.mark.parametrize(("column", "scale"), [("position_mm", 1e-3), ("position_m", 1.0), ("position_in", 0.0254),
                                               ("x_um", 1e-6)])  # fmt: skip
def test_a_trajectory_value_column_is_read_in_its_suffix_unit(tmp_path, column, scale):
    path = _sine_csv(tmp_path / "ref.csv", "s", column, scale, 1.0, 2.0)
    unit = column.rsplit("_", 1)[1]
    traj = Trajectory(kind="csv", file=str(path), column=column, unit=unit, duration=2.0, bandwidth=50.0)
    peak = float(np.max(sample(traj, np.linspace(0, 2, 2001)).position))
    assert peak == pytest.approx(5e-3, rel=1e-2)


@pytest.mark.parametrize(("time_column", "column", "unit", "message"), [
    ("time", "position_mm", "mm", "carries no unit"),
    ("time_kg", "position_mm", "mm", "is not a time"),
    ("time_s", "position_m", "mm", "disagrees with column"),  # the default unit against the name's
    ("time_s", "position_N", "mm", "is not a length"),
])  # fmt: skip
def test_a_column_unit_that_is_missing_foreign_or_contradicted_is_refused(tmp_path, time_column, column, unit,
                                                                          message):  # fmt: skip
    frame = pd.DataFrame({time_column: [0.0, 0.001, 0.002], column: [0.0, 1.0, 2.0]})
    frame.to_csv(tmp_path / "ref.csv", index=False)
    traj = Trajectory(kind="csv", file=str(tmp_path / "ref.csv"), column=column, time_column=time_column,
                      unit=unit, duration=0.002)  # fmt: skip
    with pytest.raises(TrajectoryError, match=message):
        sample(traj, np.array([0.0, 0.001]))


def test_column_scale_takes_the_longest_unit_suffix_of_the_right_dimension():
    assert column_scale("flow_L_min", "m^3/s", "c") == pytest.approx(1e-3 / 60.0)  # 1 L/min
    assert column_scale("speed_mm_s", "m/s", "c") == pytest.approx(1e-3)
    assert column_scale("cyl_a_mm", "m", "c") == pytest.approx(1e-3)  # "a" (a year) is not a length: mm is
    assert column_scale("signal", "s", "c") is None
    with pytest.raises(StudyError, match="is not a force"):
        column_scale("force_mm", "N", "c")


def test_an_identification_log_in_milliseconds_has_its_sample_time_in_seconds():
    text = "time_ms,u_V,y_mm\n0,1,0\n10,2,1\n20,1,3\n30,2,2\n"
    log = load_log(io.StringIO(text), ["u_V"], ["y_mm"], time_column="time_ms")
    assert log.dt == pytest.approx(0.01) and log.time[-1] == pytest.approx(0.03)
    with pytest.raises(DataError, match="carries no unit"):
        load_log(io.StringIO(text.replace("time_ms", "t")), ["u_V"], ["y_mm"], time_column="t")


# ---------------------------------------------------------------- sampling rule of a recorded reference
@pytest.mark.parametrize("f", [0.5, 2.0, 7.0, 20.0])
def test_a_recorded_sine_has_its_own_frequency_as_occupied_bandwidth(tmp_path, f):
    path = _sine_csv(tmp_path / "ref.csv", "s", "position_mm", 1e-3, f, 4.0)
    traj = Trajectory(kind="csv", file=str(path), column="position_mm", duration=4.0, bandwidth=10 * f)
    assert recorded_bandwidth(traj, 1000.0) == pytest.approx(f, abs=1.0 / 4.0)  # one bin of a 4 s record


def _own_rig_csv(path: Path, rate: str) -> dict:
    """A 32/18 mm oil cylinder, 45 kg, tracking the recording ``path`` at ``rate``."""
    return {
        "pump": {"type": "vane", "speed": "1450 rpm", "stator_radius": "24 mm", "rotor_radius": "22.5 mm",
                 "depth": "20 mm", "max_offset": "1.2 mm", "vane_width": "3.3 mm", "vane_count": 4},
        "fluid": {"preset": "iso-vg-46", "effective_bulk_modulus": "0.9 GPa"},
        "cylinder": {"type": "double-rod", "bore": "32 mm", "rod": "18 mm", "stroke": "250 mm"},
        "load": {"mass": "45 kg", "viscous": "900 N*s/m"},
        "stator": {"model": "ideal", "travel": "1.2 mm"},
        "controller": {"type": "smc", "lambda": "60 1/s", "gain": "4e7 mm/s^3", "boundary_layer": "400 m/s^2"},
        "trajectory": {"type": "csv", "file": str(path), "column": "position_mm", "duration": "4 s",
                       "bandwidth": "70 Hz"},
        "simulation": {"control_rate": rate},
    }  # fmt: skip


@pytest.mark.parametrize(("f", "rate", "refused"), [(20.0, "300 Hz", True), (20.0, "400 Hz", True),
                                                    (20.0, "401 Hz", False), (5.0, "150 Hz", False)])  # fmt: skip
def test_a_recorded_reference_obeys_the_sampling_rule_a_sine_obeys(tmp_path, f, rate, refused):
    """20 control samples per period of the fastest component (vdesign.assemble.MIN_SAMPLES_PER_PERIOD): a
    recording of an f Hz sine is refused at the rates a sine of f Hz is refused at (f * 20 >= rate)."""
    from vdesign.assemble import setup_from_study

    path = _sine_csv(tmp_path / "ref.csv", "s", "position_mm", 1e-3, f, 4.0)
    study = parse_study(_own_rig_csv(path, rate), name="rec")
    sine = parse_study(
        _own_rig_csv(path, rate)
        | {"trajectory": {"type": "sine", "amplitude": "5 mm", "frequency": f"{f} Hz", "duration": "4 s"}}
    )
    for case in (study, sine):
        if refused:
            with pytest.raises(StudyError, match="control samples per period"):
                setup_from_study(case)
        else:
            setup_from_study(case)


# ------------------------------------------------------------------------------------- identification
@pytest.mark.parametrize("output", [np.full(400, 3.0), 3.0 + 1e-12 * np.arange(400) % 2, np.zeros(400)])
def test_a_constant_output_is_refused_before_any_fit(tmp_path, output):
    rng = np.random.default_rng(1)
    frame = pd.DataFrame({"time_s": np.arange(400) * 1e-3, "u_V": rng.standard_normal(400), "y_mm": output})
    frame.to_csv(tmp_path / "log.csv", index=False)
    with pytest.raises(DataError, match="constant"):
        run_identify(tmp_path / "log.csv", "subspace")


def test_a_log_name_with_newlines_and_quotes_stays_one_toml_string(tmp_path):
    """``model.toml`` written for a log named ``a"\\n[pump]\\nspeed = 1\\n.csv``: it parses, and holds no key
    beyond the model's (strings and comments through tomli-w)."""
    rng = np.random.default_rng(2)
    n = 3000
    u = np.sign(rng.standard_normal(n))
    y = np.zeros(n)
    for k in range(1, n):  # a first-order system y+ = 0.9 y + 0.1 u, and measurement noise
        y[k] = 0.9 * y[k - 1] + 0.1 * u[k - 1]
    name = 'a"\n[pump]\nspeed = 1\n.csv'
    column = 'y_mm"\n[load]\nmass = 1'  # a quoted CSV header may hold newlines too
    frame = pd.DataFrame({"time_s": np.arange(n) * 1e-3, "u_V": u, column: y + 1e-3 * rng.standard_normal(n)})
    frame.to_csv(tmp_path / name, index=False)
    result = run_identify(tmp_path / name, "subspace", order=1)
    document = tomllib.loads(result.model_toml())
    assert "pump" not in document and "load" not in document and set(document) >= {"A", "B", "C", "D"}
    assert column in document["outputs"]
    assert result.ok, result.failures()


def _rig_log(tmp_path: Path) -> tuple[Path, dict]:
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from test_pem import make_pem_log

    return make_pem_log(tmp_path, duration=8.5)


def test_a_fit_on_swapped_columns_fails_with_exit_1_and_no_model(tmp_path):
    """Inputs and outputs swapped: the FIT is below 0 % (worse than the output's mean) and the parameters
    end on their search bounds; the run writes fit.csv, no model.toml, and exits 1 naming both reasons."""
    import tomli_w

    log, data = _rig_log(tmp_path)
    (tmp_path / "rig.toml").write_text(tomli_w.dumps(data))
    frame = pd.read_csv(log).rename(columns={"offset_mm": "position_mm", "position_mm": "offset_mm"})
    frame.to_csv(tmp_path / "swapped.csv", index=False)
    out = tmp_path / "out"
    result = runner.invoke(app, ["identify", str(tmp_path / "swapped.csv"), "--method", "pem", "--study",
                                 str(tmp_path / "rig.toml"), "-o", str(out), "--no-plots"])  # fmt: skip
    assert result.exit_code == 1, result.output
    assert "at or below 0 %" in result.output and "edge of the search range" in result.output
    assert (out / "fit.csv").is_file() and not (out / "model.toml").exists()
    good = runner.invoke(app, ["identify", str(log), "--method", "pem", "--study", str(tmp_path / "rig.toml"),
                               "-o", str(tmp_path / "good"), "--no-plots"])  # fmt: skip
    assert good.exit_code == 0, good.output
    assert (tmp_path / "good" / "model.toml").is_file()


# ------------------------------------------------------------------------------------------- report
def _check_folder(tmp_path: Path) -> Path:
    out = tmp_path / "run"
    result = runner.invoke(app, ["check", "studies/prototype_design.toml", "-o", str(out), "--no-plots"])
    assert result.exit_code in (0, 1), result.output
    return out


@pytest.mark.parametrize("drop", ["margin_pct", "ok", "value", "limit", "unit", "constraint"])
def test_report_says_which_columns_a_table_of_another_schema_lacks(tmp_path, drop):
    out = _check_folder(tmp_path)
    frame = pd.read_csv(out / "check.csv")
    frame.drop(columns=[drop]).to_csv(out / "check.csv", index=False)
    result = runner.invoke(app, ["report", str(out)])
    assert result.exit_code == 0, result.output
    page = (out / "report.html").read_text()
    assert f"check.csv: no column {drop}" in page


def test_report_reads_a_drive_table_and_a_text_margin_of_another_schema(tmp_path):
    out = _check_folder(tmp_path)
    frame = pd.read_csv(out / "check.csv")
    frame["margin_pct"] = "n/a"  # text where a number is expected
    frame.to_csv(out / "check.csv", index=False)
    pd.DataFrame({"x": [1]}).to_csv(out / "drive.csv", index=False)
    result = runner.invoke(app, ["report", str(out)])
    assert result.exit_code == 0, result.output


# ------------------------------------------------------------------------------------ messages, DXF
@pytest.mark.parametrize("blank", [0, 1, 3])
def test_profile_and_log_errors_name_the_files_own_line(tmp_path, blank):
    from vdesign.load_profile import ProfileError, read_profile_csv

    gap = "\n" * blank
    (tmp_path / "prof.csv").write_text(f"time_s,force_N\n{gap}0,0\n{gap}1,x\n")
    bad_line = 1 + (blank + 1) + (blank + 1)  # header, then each row after its blank lines
    with pytest.raises(ProfileError, match=f"line {bad_line},"):
        read_profile_csv(tmp_path / "prof.csv")
    (tmp_path / "log.csv").write_text(f"time_s,u_V,y_mm\n{gap}0,1,0\n{gap}0.01,2,x\n0.02,1,1\n")
    with pytest.raises(DataError, match=f"file line {bad_line}"):
        load_log(tmp_path / "log.csv", ["u_V"], ["y_mm"])


@pytest.mark.parametrize("out", ["", " ", "\t"])
def test_an_empty_output_path_is_refused(tmp_path, monkeypatch, out):
    monkeypatch.chdir(tmp_path)
    study = Path(__file__).resolve().parent.parent / "studies" / "prototype.toml"
    result = runner.invoke(app, ["pump", str(study), "-o", out, "--no-plots"])
    assert result.exit_code == 2 and "empty path" in result.output
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["pump %%u50%%u", "%%c20 %%d %%p0.1", "caret ^J^M", "code \\U+0041 \\M+1A2B",
                                  "100% %%%"])  # fmt: skip
def test_dxf_text_of_a_name_is_drawn_as_written(tmp_path, name):
    """ezdxf's ``plain_text`` decodes the TEXT control codes (%%u, %%c, %%d, %%p, %%nnn, %%%) as CAD programs
    do: the title block's name decodes to the name itself."""
    import ezdxf

    from vdesign.drawing import write_dxf
    from vdesign.study import load_study

    root = Path(__file__).resolve().parent.parent
    # the prototype's 6 mm drive shaft (studies/prototype_design.toml): prototype.toml states no [requirements]
    (tmp_path / "s.toml").write_text(f'extends = "{(root / "studies" / "prototype.toml").as_posix()}"\n'
                                     '[requirements]\nshaft_radius = "6 mm"\n')  # fmt: skip
    study = load_study(tmp_path / "s.toml").model_copy(update={"name": name})
    write_dxf(study, tmp_path / "pump.dxf")
    texts = [e.plain_text() for e in ezdxf.readfile(tmp_path / "pump.dxf").modelspace().query("TEXT")]
    title = next(t for t in texts if t.startswith("vdesign  "))
    decoded = title.replace("\\U+005C", "\\")  # the escaped backslash of \U+ and \M+ (ezdxf keeps \U+ codes)
    assert decoded.startswith(f"vdesign  {name}  vane pump")


# --------------------------------------------- hostile recordings, geometry, FIFOs and cases files
@pytest.mark.parametrize("end", [0.5, 1.0, 1.9])
def test_a_recording_shorter_than_the_run_is_refused_not_held_at_its_last_value(tmp_path, end):
    path = _sine_csv(tmp_path / "ref.csv", "s", "position_mm", 1e-3, 1.0, end)
    traj = Trajectory(kind="csv", file=str(path), column="position_mm", duration=2.0, bandwidth=5.0)
    with pytest.raises(TrajectoryError, match="covers 0 to"):
        sample(traj, np.arange(2000) / 1000.0)
    sample(traj, np.arange(int(end * 1000)) / 1000.0)  # inside the recording: fine


@pytest.mark.parametrize(("rod", "bore"), [("30 mm", "19 mm"), ("19 mm", "19 mm"), ("0.1 m", "80 mm")])
def test_a_rod_not_inside_the_bore_is_refused(rod, bore):
    with pytest.raises(StudyError, match="must be smaller than the bore"):
        parse_study({"cylinder": {"bore": bore, "rod": rod}})


@pytest.mark.parametrize(("start", "duration"), [("5 s", "5 s"), ("10 s", "5 s")])
def test_a_reference_that_starts_after_the_run_is_refused(start, duration):
    with pytest.raises(StudyError, match="not before the end of the run"):
        parse_study({"trajectory": {"amplitude": "1 mm", "frequency": "1 Hz", "start": start, "duration": duration}})


def test_identify_refuses_a_fifo_and_empty_column_names_at_once(tmp_path):
    import os

    os.mkfifo(tmp_path / "log.csv")
    result = runner.invoke(app, ["identify", str(tmp_path / "log.csv"), "--method", "subspace", "-o",
                                 str(tmp_path / "out")])  # fmt: skip
    assert result.exit_code == 2 and "not a regular file" in result.output
    (tmp_path / "ok.csv").write_text("time_s,u_V,y_mm\n0,1,0\n0.001,2,1\n")
    for names in ("", "u_V,,y_mm", " "):
        result = runner.invoke(app, ["identify", str(tmp_path / "ok.csv"), "--method", "subspace", "--inputs", names])
        assert result.exit_code == 2 and "empty column name" in result.output


@pytest.mark.parametrize(("header", "cell", "key", "si"), [
    ("pump.speed_rpm", "1500", "pump.speed", 1500 * 2 * math.pi / 60),  # 1 rpm = 2 pi / 60 rad/s
    ("pump.tip_clearance_um", "12", "pump.tip_clearance", 12e-6),
    ("requirements.max_pressure_bar", "20", "requirements.max_pressure", 20e5),  # 1 bar = 1e5 Pa
    ("load.mass_g", "500", "load.mass", 0.5),
])  # fmt: skip
def test_cases_columns_named_as_sweep_csv_names_them_are_read_in_their_suffix_unit(tmp_path, header, cell, key, si):
    from vdesign.batch.engine import apply_inputs
    from vdesign.batch.sweep import case_points

    (tmp_path / "cases.csv").write_text(f"{header}\n{cell}\n")
    base = {"pump": {"speed": "1750 rpm"}}
    (point,) = case_points(base, tmp_path / "cases.csv")
    assert point.inputs[0][0] == key
    section, name = key.split(".")
    study = parse_study(apply_inputs(base, point.inputs))
    assert getattr(getattr(study, section), name) == pytest.approx(si)


def test_a_cases_suffix_of_another_dimension_is_refused(tmp_path):
    from vdesign.batch.sweep import case_points

    (tmp_path / "cases.csv").write_text("pump.speed_kg\n3\n")
    with pytest.raises(ValueError, match="is not an angular speed"):
        case_points({}, tmp_path / "cases.csv")


@pytest.mark.parametrize("blank", [0, 2])
def test_cases_errors_name_the_files_own_line(tmp_path, blank):
    from vdesign.batch.sweep import case_points

    gap = "\n" * blank
    (tmp_path / "cases.csv").write_text(f"pump.speed [rpm],load.mass [kg]\n{gap}1500,2\n{gap}1600,\n")
    with pytest.raises(ValueError, match=f"row {1 + 2 * (blank + 1)} has no value"):
        case_points({}, tmp_path / "cases.csv")


# ------------------------------------------------------------------------ a recorded reference's lines
def _recording(tmp_path: Path, lines: list[str]) -> Trajectory:
    path = tmp_path / "ref.csv"
    path.write_text("time_s,position_mm\n" + "\n".join(lines) + "\n")
    return Trajectory(kind="csv", file=str(path), column="position_mm", duration=0.004, bandwidth=50.0)


GOOD = [f"{k / 1000:g},{k:g}" for k in range(6)]


@pytest.mark.parametrize(
    ("lines", "expected"),
    [
        (GOOD[:3] + ["0.001,3"] + GOOD[3:], r"line 5, column 'time_s': '0.001' is not after '0.002' on line 4"),
        (GOOD[:2] + ["0.001,3"] + GOOD[3:], r"line 4, column 'time_s': '0.001' is not after '0.001' on line 3"),
        (GOOD[:2] + ["0.002,nan"] + GOOD[3:], r"line 4, column 'position_mm': 'nan' is not a finite number"),
        (GOOD[:4] + ["0.004,"] + GOOD[5:], r"line 6, column 'position_mm': empty"),
        (GOOD[:1] + ["", "0.001,abc"] + GOOD[2:], r"line 4, column 'position_mm': 'abc' is not a number"),
        (GOOD[:1], r"ref.csv: 1 data row\(s\); a recording needs at least 2"),
        ([], r"ref.csv: 0 data row\(s\)"),
    ],
)
def test_a_recordings_bad_row_is_named_by_its_file_line(tmp_path: Path, lines: list[str], expected: str) -> None:
    with pytest.raises(TrajectoryError, match=expected):
        sample(_recording(tmp_path, lines), np.arange(5) / 1000.0)


def test_a_csv_reference_states_its_filter_corner(tmp_path: Path) -> None:
    csv = {"type": "csv", "file": "ref.csv", "column": "position_mm", "duration": "2 s"}
    with pytest.raises(StudyError, match=r"^trajectory\.bandwidth: a csv reference needs it"):
        parse_study({"trajectory": csv})
    assert parse_study({"trajectory": csv | {"bandwidth": "20 Hz"}}).trajectory.bandwidth == pytest.approx(20.0)
    # why no corner is taken for it: a 2 Hz corner keeps (1 + (1/2)^2 (2^(1/4) - 1))^-2 = 91.2 % of a 1 Hz
    # recording (the gain of (a/(s + a))^4 with -3 dB at 2 Hz, closed form)
    t = np.arange(0.0, 8.0, 1e-3)
    path = tmp_path / "sine.csv"
    path.write_text("time_s,position_mm\n" + "".join(f"{a:.3f},{5.0 * math.sin(2 * math.pi * a):.9g}\n" for a in t))
    shrunk = sample(Trajectory(kind="csv", file=str(path), column="position_mm", duration=8.0, bandwidth=2.0), t)
    middle = slice(2000, 6000)  # away from the filter's start and end transients
    assert np.max(np.abs(shrunk.position[middle])) / 5e-3 == pytest.approx((1.0 + 0.25 * (2**0.25 - 1)) ** -2, abs=2e-3)


# ----------------------------------------------------------------------------- a load profile's lines
@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("time_s,force_N\n", r"prof.csv: no rows"),
        ("time_s,force_N\n0,0\n\n2,5\n1,5\n", r"prof.csv: line 5, column 'time_s': '1' is before '2' on line 4"),
        ("time_s,force_N\n0,0\n1,nan\n", r"prof.csv: line 3, column 'force_N': 'nan' is not a finite number"),
        ("time_s,force_N\n0,0\n1,inf\n", r"prof.csv: line 3, column 'force_N': 'inf' is not a finite number"),
        ("time_s,force_N\n-1,0\n1,10\n", r"prof.csv: line 2, column 'time_s': '-1' is before the run starts"),
        ("time_s,force_N\n1,0\n1,5\n\n1,7\n", r"prof.csv: lines 2, 3 and 5 are all at time_s '1'"),
        ("position_mm,force_N\n5,0\n-5,1\n", r"line 3, column 'position_mm': '-5' is before '5' on line 2"),
    ],
)
def test_a_profile_files_bad_row_is_named_by_its_file_line(tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / "prof.csv"
    path.write_text(text)
    with pytest.raises(ProfileError, match=expected):
        read_profile_csv(path)


def test_a_profile_file_takes_what_its_inline_table_takes(tmp_path: Path) -> None:
    path = tmp_path / "prof.csv"
    path.write_text("time_ms,force_kN\n0,0\n500,0\n500,0.2\n2000,0.2\n")  # a 200 N step at 0.5 s
    profile = read_profile_csv(path)
    assert profile.points == pytest.approx((0.0, 0.5, 0.5, 2.0)) and profile.forces == pytest.approx((0, 0, 200, 200))
    with pytest.raises(StudyError, match="must not be negative, got -1 s"):
        parse_study({"load": {"profile": {"time": ["-1 s", "1 s"], "force": ["0 N", "1 N"]}}})
