"""Input classes: no silent wrong value, one geometry check, sampling, strict CSV, exit 2 with the key.

Each test draws several members of its class. Expected values come from closed forms stated in the test (the
sign of a minus, ``R - r``, the half stroke ``stroke / 2``, the sampling rule ``f_s / f >= 20`` from the ZOH
phase lag ``180 f / f_s <= 9 deg``, the file line of a CSV row = its data index + 2), never from the code's
own output.
"""

from __future__ import annotations

import io
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rig import thesis, toml_text
from typer.testing import CliRunner

from vdesign.actuator import build_pump
from vdesign.assemble import MIN_SAMPLES_PER_PERIOD, check_sampling, setup_from_study
from vdesign.batch.engine import read_journal
from vdesign.batch.evaluators import output_columns
from vdesign.batch.sweep import JOURNAL, case_points
from vdesign.cli import app
from vdesign.sizing import run_check
from vdesign.sizing.requirements import requirements_from_study
from vdesign.study import MAX_EXTENDS, StudyError, load_study, parse_study, read_csv_frame, study_hash
from vdesign.sysid.data import DataError, load_log

runner = CliRunner()
parse_study({"pump": {"depth": "16 mm"}})  # pint loads once, outside hypothesis's per-example deadline
DASHES = "\u2212\u2013\u2012\u2014\ufe63\uff0d"
# a rig unlike the thesis one: 40 mm bore, 25 mm rod (single-rod), 300 mm stroke, 80 kg
OWN_RIG = {
    "cylinder": {"bore": "40 mm", "rod": "0 mm", "stroke": "300 mm"},
    "load": {"mass": "80 kg", "viscous": "1500 N*s/m"},
}


def _cli(*args: str) -> tuple[int, str]:
    result = runner.invoke(app, list(args))
    return result.exit_code, result.output


def _one_error_line(output: str) -> str:
    lines = [line for line in output.splitlines() if line.strip()]
    assert len(lines) == 1, output
    assert lines[0].startswith("error: ") and "internal error" not in lines[0] and "Traceback" not in output
    return lines[0]


def _write_study(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


# -------------------------------------------------------------------------------------------------- signs never dropped
SIGNED_KEYS = ["load.force", "load.preload", "trajectory.offset", "cylinder.initial_position", "valve.underlap"]
SIGNED_UNITS = {"load.force": ("kN", 1e3), "load.preload": ("N", 1.0)}


@given(
    key=st.sampled_from(SIGNED_KEYS),
    dash=st.sampled_from(DASHES),
    value=st.floats(min_value=0.001, max_value=40.0, allow_nan=False),
)
def test_a_dash_is_a_minus_in_every_signed_key(key: str, dash: str, value: float) -> None:
    section, name = key.split(".")
    unit, factor = SIGNED_UNITS.get(key, ("mm", 1e-3))
    study = parse_study({section: {name: f"{dash}{value!r} {unit}"}})
    assert getattr(getattr(study, section), name) == pytest.approx(-value * factor, rel=1e-12)


@given(key=st.sampled_from(["pump.stator_radius", "cylinder.bore", "load.mass", "trajectory.duration"]))
def test_a_dash_on_a_positive_key_is_refused_not_flipped(key: str) -> None:
    section, name = key.split(".")
    unit = {"load.mass": "kg", "trajectory.duration": "s"}.get(key, "mm")
    with pytest.raises(StudyError, match=f"^{key}: must be positive, got -"):
        parse_study({section: {name: f"\u221217 {unit}"}})


@given(
    dash=st.sampled_from(DASHES),
    value=st.floats(min_value=0.001, max_value=5.0, allow_nan=False),
    key=st.sampled_from(["controller.u_min", "controller.u_max", "valve.damping"]),
)
def test_plain_numbers_written_as_text_take_the_same_parser(dash: str, value: float, key: str) -> None:
    """A plain (unitless) number given as a string: a dash is a minus there too, never pydantic's own parse."""
    section, name = key.split(".")
    extra = {"type": "lqg", "w_i": 1.0, "r": 1.0} if section == "controller" else {}
    text = f"{dash}{value!r}"
    if key == "valve.damping":
        with pytest.raises(StudyError, match=f"^{key}: .*greater than 0"):
            parse_study({section: {name: text}})
    else:
        assert getattr(getattr(parse_study({section: {name: text, **extra}}), section), name) == -value


@given(pct=st.floats(min_value=0.0, max_value=99.0, allow_nan=False))
def test_a_percentage_is_a_fraction(pct: float) -> None:
    assert parse_study({"fluid": {"air_fraction": f"{pct!r} %"}}).fluid.air_fraction == pytest.approx(pct / 100.0)


# --------------------------------------------------------------------------------------------- strict ints, no booleans
INT_KEYS = [
    ("pump", "vane_count"),
    ("simulation", "seed"),
    ("simulation", "substeps"),
    ("trajectory", "seed"),
    ("efficiency", "cycles"),
    ("design", "starts"),
    ("controller", "tracked"),
]


@given(where=st.sampled_from(INT_KEYS), bad=st.sampled_from([True, False, 2.0, 4.5, "3", "4 mm"]))
def test_counts_take_whole_numbers_only(where: tuple[str, str], bad: object) -> None:
    section, key = where
    with pytest.raises(StudyError, match=f"^{section}.{key}: must be a whole number"):
        parse_study({section: {key: bad}})


@given(where=st.sampled_from(INT_KEYS), digits=st.integers(20, 400))
def test_huge_whole_numbers_are_out_of_range(where: tuple[str, str], digits: int) -> None:
    section, key = where
    with pytest.raises(StudyError, match=f"^{section}.{key}: a whole number of {digits} digits is out of range"):
        parse_study({section: {key: 10 ** (digits - 1)}})


@given(
    key=st.sampled_from(["stator.damping", "fluid.air_fraction", "simulation.rtol", "design.tolerance", "load.mass"]),
    flag=st.booleans(),
)
def test_a_boolean_is_never_a_number(key: str, flag: bool) -> None:
    section, name = key.split(".")
    with pytest.raises(StudyError, match=f"^{key}: .*boolean"):
        parse_study({section: {name: flag}})


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"design": {"vane_counts": [2, True]}}, r"^design\.vane_counts\[1\]: must be a whole number"),
        (
            {"efficiency": {"frequencies": ["1 Hz", True]}},
            r"^efficiency\.frequencies\[1\]: expected a frequency.*boolean",
        ),
        (
            {"efficiency": {"frequencies": ["1 Hz", "\u22122 Hz"]}},
            r"^efficiency\.frequencies\[1\]: must be positive, got -2",
        ),
        ({"design": {"depth": ["4 mm", "\u221240 mm"]}}, r"^design\.depth\[1\]: must be positive, got -0\.04"),
        ({"efficiency": {"frequencies": []}}, r"^efficiency\.frequencies: .*at least 1"),
        ({"simulation": {"seed": -1}}, r"^simulation\.seed: .*greater than or equal to 0"),
        ({"trajectory": {"seed": -5}}, r"^trajectory\.seed: .*greater than or equal to 0"),
        ({"source": "/etc/passwd"}, r"^source: unknown key"),
        ({"raw": {"pump": {}}}, r"^raw: unknown key"),
        ({"pump": {"hub_radius": "3 mm"}}, r"^pump\.hub_radius: unknown key \(the rotor hub"),
        ({"pump": {"depth": "__import__(...)"}}, r"^pump\.depth: .*function call"),
        ({"pump": {"depth": "17 mm.to('m')"}}, r"^pump\.depth: .*APOSTROPHE"),
        ({"pump": {"depth": "17 mm / 0"}}, r"^pump\.depth: .*divides by zero"),
        ({"pump": {"depth": "2**1000000 m"}}, r"^pump\.depth: .*out of range"),
        ({"load": {"mass": 10**400}}, r"^load\.mass: a whole number of 401 digits is out of range"),
    ],
)
def test_every_message_names_the_dotted_key(data: dict, message: str) -> None:
    with pytest.raises(StudyError, match=message) as info:
        parse_study(data)
    assert "\n" not in str(info.value)


# ------------------------------------------------------------------------------------- files: BOM, binary, depth
def test_a_study_with_a_bom_is_the_same_study(tmp_path: Path) -> None:
    text = '[pump]\nstator_radius = "18 mm"\n[load]\nmass = "80 kg"\n'
    plain = _write_study(tmp_path / "plain.toml", text)
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert study_hash(load_study(bom).model_copy(update={"name": "plain"})) == study_hash(load_study(plain))


@pytest.mark.parametrize(
    "content", [b"\x00\x01\x02", b"\xff\xfe[pump]", b"\x89PNG\r\n\x1a\n\x00\x00", b"name = 'x'\x00"]
)
def test_binary_files_are_not_text(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "bin.toml"
    path.write_bytes(content)
    code, out = _cli("pump", str(path), "-o", str(tmp_path / "out"))
    assert code == 2 and "not a text file" in _one_error_line(out)


@pytest.mark.parametrize("depth", [17, 40, 2000])
def test_deep_nesting_is_an_input_error(tmp_path: Path, depth: int) -> None:
    study = _write_study(tmp_path / "deep.toml", "x = " + "[" * depth + "]" * depth + "\n")
    code, out = _cli("check", str(study), "-o", str(tmp_path / "out"))
    assert code == 2 and "nested too deep" in _one_error_line(out)


@pytest.mark.parametrize("length", [MAX_EXTENDS + 1, 200, 1500])
def test_long_extends_chains_stop_at_the_limit(tmp_path: Path, length: int) -> None:
    _write_study(tmp_path / "s0.toml", '[pump]\nstator_radius = "17 mm"\n')
    for i in range(1, length):
        _write_study(tmp_path / f"s{i}.toml", f'extends = "s{i - 1}.toml"\n')
    code, out = _cli("check", str(tmp_path / f"s{length - 1}.toml"), "-o", str(tmp_path / "out"))
    assert code == 2 and f"more than {MAX_EXTENDS} study files" in _one_error_line(out)


def test_a_chain_within_the_limit_is_followed(tmp_path: Path) -> None:
    _write_study(tmp_path / "s0.toml", '[load]\nmass = "80 kg"\n')
    for i in range(1, MAX_EXTENDS - 1):
        _write_study(tmp_path / f"s{i}.toml", f'extends = "s{i - 1}.toml"\n')
    assert load_study(tmp_path / f"s{MAX_EXTENDS - 2}.toml").load.mass == 80.0


# --------------------------------------------------------------------------------------------------- one geometry check
def _geometry_study(**pump: object) -> dict:
    return thesis({"pump": pump, "requirements": {"amplitude": "5 mm", "frequency": "2 Hz"}})


BAD_GEOMETRIES = [
    ({"vane_count": -4}, "pump.vane_count: vane_count must be at least 2"),
    ({"vane_count": 0}, "pump.vane_count: vane_count must be at least 2"),
    ({"vane_count": 1}, "pump.vane_count: vane_count must be at least 2"),
    ({"rotor_radius": "17 mm"}, "pump.rotor_radius: rotor_radius (0.017 m) must be smaller than stator_radius"),
    ({"rotor_radius": "20 mm"}, "pump.rotor_radius: rotor_radius (0.02 m) must be smaller than stator_radius"),
    ({"max_offset": "1.2 mm"}, "pump.max_offset: max_offset (0.0012 m) exceeds stator_radius - rotor_radius"),
    ({"vane_count": 40}, "pump.vane_count: 40 vanes of 0.0033 m do not fit the rotor"),
]


@pytest.mark.parametrize(("pump", "message"), BAD_GEOMETRIES)
def test_check_refuses_what_pump_refuses(tmp_path: Path, pump: dict, message: str) -> None:
    study = _write_study(tmp_path / "g.toml", toml_text(_geometry_study(**pump)))
    results = {command: _cli(command, str(study), "-o", str(tmp_path / command)) for command in ("pump", "check")}
    errors = {command: _one_error_line(out) for command, (code, out) in results.items()}
    assert {code for code, _ in results.values()} == {2}
    assert errors["pump"] == errors["check"]
    assert message in errors["check"]
    assert not (tmp_path / "check" / "check.csv").exists()


@settings(max_examples=40, suppress_health_check=[HealthCheck.too_slow])
@given(
    R=st.floats(5.0, 40.0),
    excess=st.floats(0.0, 10.0),
    N=st.integers(-10, 30),
)
def test_rotor_not_inside_the_stator_is_refused_everywhere(R: float, excess: float, N: int) -> None:
    """r >= R (closed form: no chamber can exist) fails build_pump and run_check alike, naming the same rule."""
    study = parse_study(_geometry_study(stator_radius=f"{R!r} mm", rotor_radius=f"{R + excess!r} mm", vane_count=N))
    with pytest.raises(StudyError) as pumped:
        build_pump(study)
    with pytest.raises(StudyError) as checked:
        run_check(study)
    assert str(pumped.value) == str(checked.value)
    assert str(checked.value).startswith(("pump.vane_count:", "pump.rotor_radius:"))


@given(
    R=st.floats(14.0, 30.0),
    gap=st.floats(0.3, 2.0),
    over=st.floats(1.0001, 3.0),
)
def test_offset_beyond_the_gap_is_refused_everywhere(R: float, gap: float, over: float) -> None:
    """max_offset > R - r puts the rotor through the stator (closed form of the offset limit)."""
    study = parse_study(
        _geometry_study(stator_radius=f"{R!r} mm", rotor_radius=f"{R - gap!r} mm", max_offset=f"{gap * over!r} mm")
    )
    with pytest.raises(StudyError, match="^pump.max_offset: .*exceeds stator_radius - rotor_radius") as checked:
        run_check(study)
    with pytest.raises(StudyError) as pumped:
        build_pump(study)
    assert str(pumped.value) == str(checked.value)


def test_sweep_pump_points_use_the_same_check(tmp_path: Path) -> None:
    study = _write_study(
        tmp_path / "sw.toml",
        toml_text(thesis({"sweep": {"evaluate": "pump", "axes": {"pump.vane_count": [0, 4]}}})),
    )
    code, out = _cli("sweep", str(study), "-o", str(tmp_path / "out"), "--executor", "serial")
    assert code == 0, out
    text = (tmp_path / "out" / "sweep.csv").read_text()
    assert "pump.vane_count: vane_count must be at least 2, got 0" in text


# ------------------------------------------------------------------------------------------------------------- sampling
@given(rate=st.floats(10.0, 1e5), ratio=st.floats(0.5, 100.0))
def test_sampling_rule_is_twenty_samples_per_period(rate: float, ratio: float) -> None:
    """Refused exactly when f_s / f < 20 (ZOH lag 180 f / f_s > 9 deg), from the closed form, not the code."""
    frequency = rate / ratio
    lag_deg = 180.0 * frequency / rate
    if lag_deg > 180.0 / MIN_SAMPLES_PER_PERIOD * (1 + 1e-9):
        with pytest.raises(StudyError, match="^trajectory.frequency: .* control samples per period"):
            check_sampling(frequency, rate, "trajectory.frequency")
    elif lag_deg < 180.0 / MIN_SAMPLES_PER_PERIOD * (1 - 1e-9):
        check_sampling(frequency, rate, "trajectory.frequency")


@pytest.mark.parametrize(
    ("trajectory", "simulation", "key"),
    [
        ({"frequency": "1000 Hz"}, {"control_rate": "1 kHz"}, "trajectory.frequency"),
        ({"frequency": "60 Hz"}, {"control_rate": "1 kHz"}, "trajectory.frequency"),
        ({"frequency": "1 Hz"}, {"control_rate": "10 Hz"}, "trajectory.frequency"),
        ({"type": "random", "bandwidth": "80 Hz"}, {"control_rate": "1 kHz"}, "trajectory.bandwidth"),
        ({"frequency": "1e-5 Hz", "duration": "5 s"}, {"control_rate": "1e-3 Hz"}, "simulation.control_rate"),
        (
            {"frequency": "1 Hz", "duration": "2 s"},
            {"control_rate": "100 Hz", "metrics_start": "1.9 s"},
            "simulation.control_rate",
        ),  # fmt: skip
    ],
)
def test_simulate_refuses_coarse_sampling(trajectory: dict, simulation: dict, key: str) -> None:
    with pytest.raises(StudyError, match=f"^{key}: "):
        setup_from_study(parse_study({**OWN_RIG, "trajectory": trajectory, "simulation": simulation}))


def test_efficiency_and_design_duties_are_sampled_before_any_work(tmp_path: Path) -> None:
    efficiency = _write_study(
        tmp_path / "eff.toml",
        toml_text(thesis({"efficiency": {"frequencies": ["1 Hz", "80 Hz"]}, "simulation": {"control_rate": "1 kHz"}})),
    )
    start = time.perf_counter()
    code, out = _cli("efficiency", str(efficiency), "-o", str(tmp_path / "e"))
    assert code == 2 and "efficiency.frequencies[1]: 80 Hz needs at least 20" in _one_error_line(out)
    design = parse_study(
        thesis({"requirements": {"frequency": "30 Hz", "amplitude": "2 mm"}, "simulation": {"control_rate": "500 Hz"}})
    )
    with pytest.raises(StudyError, match="^requirements.frequency: 30 Hz"):
        requirements_from_study(design)
    assert time.perf_counter() - start < 30.0


# ------------------------------------------------------------------------------------------------------- duty vs stroke
@given(stroke=st.floats(20.0, 500.0), over=st.floats(1.0, 3.0))
def test_a_duty_beyond_half_the_stroke_is_a_requirement_error(stroke: float, over: float) -> None:
    amplitude = stroke / 2.0 * over  # closed form: the centred sine reaches +-amplitude
    study = parse_study(
        thesis(
            {
                "cylinder": {"stroke": f"{stroke!r} mm"},
                "requirements": {"amplitude": f"{amplitude!r} mm", "frequency": "1 Hz"},
            }
        )
    )
    with pytest.raises(StudyError, match="^requirements.amplitude: .* half stroke .cylinder.stroke"):
        requirements_from_study(study)


@given(offset=st.floats(1.0, 40.0), dash=st.sampled_from(["-", *DASHES]))
def test_a_non_centred_duty_counts_its_offset(offset: float, dash: str) -> None:
    # 300 mm stroke: amplitude + |offset| reaches the 150 mm half stroke when amplitude = 150 - offset
    study = parse_study(
        {
            **OWN_RIG,
            "trajectory": {"amplitude": f"{150.0 - offset + 0.5!r} mm", "offset": f"{dash}{offset!r} mm"},
            "requirements": {"frequency": "1 Hz"},
        }
    )
    with pytest.raises(StudyError, match="^trajectory.amplitude: .* trajectory.offset"):
        requirements_from_study(study)


def test_check_refuses_the_duty_before_any_work(tmp_path: Path) -> None:
    study = _write_study(
        tmp_path / "a.toml", toml_text(thesis({"requirements": {"amplitude": "60 mm", "frequency": "1 Hz"}}))
    )
    code, out = _cli("check", str(study), "-o", str(tmp_path / "o"))
    assert code == 2 and "requirements.amplitude" in _one_error_line(out)
    code, out = _cli("design", str(study), "-o", str(tmp_path / "d"))
    assert code == 2 and "requirements.amplitude" in _one_error_line(out)
    assert not (tmp_path / "d" / "design.csv").exists()


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"cylinder": {"bore": "20 mm", "rod": "25 mm"}}, "cylinder.rod"),
        ({"cylinder": {"bore": "20 mm", "rod": "20 mm"}}, "cylinder.rod"),
        ({"requirements": {"rod": "30 mm"}}, "requirements.rod"),
        ({"cylinder": {"rod": "15 mm"}, "requirements": {"bore": "12 mm"}}, "cylinder.rod"),
    ],
)
def test_rod_not_below_bore_names_the_key_written(data: dict, key: str) -> None:
    with pytest.raises(StudyError, match=f"^{key}: the rod"):
        requirements_from_study(parse_study(thesis(data)))


# ---------------------------------------------------------------------------------------------------- strict CSV reader
@settings(max_examples=60)
@given(
    columns=st.integers(1, 6),
    rows=st.integers(1, 12),
    data=st.data(),
    bom=st.booleans(),
)
def test_a_row_with_another_field_count_is_named_by_line(
    columns: int, rows: int, data: st.DataObject, bom: bool
) -> None:
    bad = data.draw(st.integers(0, rows - 1))
    delta = data.draw(st.sampled_from([-1, 1, 2]).filter(lambda d: columns + d >= 1))
    header = ",".join(f"c{j}" for j in range(columns))
    lines = [header] + [
        ",".join(str(i * 10 + j) for j in range(columns + (delta if i == bad else 0))) for i in range(rows)
    ]
    text = ("\ufeff" if bom else "") + "\n".join(lines) + "\n"
    if columns + delta == columns:
        return
    with pytest.raises(StudyError, match=f"^t: line {bad + 2} has {columns + delta} fields, the header has {columns}"):
        read_csv_frame(io.StringIO(text), "t")


@given(columns=st.integers(1, 6), rows=st.integers(1, 12), bom=st.booleans())
def test_a_regular_table_reads_as_written(columns: int, rows: int, bom: bool) -> None:
    header = [f"c{j}" for j in range(columns)]
    body = [[str(i * 10 + j) for j in range(columns)] for i in range(rows)]
    text = ("\ufeff" if bom else "") + "\n".join(",".join(r) for r in [header, *body]) + "\n"
    frame = read_csv_frame(io.StringIO(text), "t")
    assert list(frame.columns) == header and frame.values.tolist() == body


@pytest.mark.parametrize("extra", [",9", ",9,9", ""])
def test_cases_with_a_ragged_row_name_file_and_line(tmp_path: Path, extra: str) -> None:
    cases = tmp_path / "cases.csv"
    row = "12,6" + extra if extra else "12"
    cases.write_text(f"pump.depth [mm],pump.vane_count\n10,4\n{row}\n14,8\n")
    fields = 2 + extra.count(",") if extra else 1
    with pytest.raises(StudyError, match=f"cases.csv: line 3 has {fields} fields, the header has 2"):
        case_points({}, cases)


def test_cases_accept_a_bom_and_number_duplicate_rows(tmp_path: Path) -> None:
    cases = tmp_path / "cases.csv"
    cases.write_bytes(b"\xef\xbb\xbfpump.depth [mm],pump.vane_count\n10,4\n10,4\n12,6\n10,4\n")
    points = case_points({}, cases)
    assert [p.index for p in points] == [0, 1, 2, 3]
    assert len({p.key for p in points}) == 4
    assert dict(points[0].inputs) == {"pump.depth": "10 mm", "pump.vane_count": 4}


@given(values=st.lists(st.integers(2, 5), min_size=1, max_size=8))
def test_repeated_grid_values_are_points_of_their_own(values: list[int]) -> None:
    from vdesign.batch.sweep import grid_points

    points = grid_points({}, {"pump.vane_count": values})
    assert [p.index for p in points] == list(range(len(values)))
    assert len({p.key for p in points}) == len(values)


def test_duplicate_cases_rows_each_get_their_point(tmp_path: Path) -> None:
    study = _write_study(tmp_path / "s.toml", toml_text(thesis({"sweep": {"evaluate": "pump"}})))
    cases = tmp_path / "cases.csv"
    cases.write_text("pump.vane_count\n4\n4\n6\n4\n")
    code, out = _cli("sweep", str(study), "--cases", str(cases), "-o", str(tmp_path / "o"), "--executor", "serial")
    assert code == 0, out
    import pandas as pd

    frame = pd.read_csv(tmp_path / "o" / "sweep.csv")
    assert frame["point"].tolist() == [0, 1, 2, 3]
    assert frame["pump.vane_count"].tolist() == [4, 4, 6, 4]


def _log(rows: int = 60) -> str:
    return "time_s,u_V,q_L_min,p_bar\n" + "".join(
        f"{k * 0.01:.2f},{(k * 7) % 5},{k % 3},{k % 4}\n" for k in range(rows)
    )


@pytest.mark.parametrize("line", [2, 5, 30])
@pytest.mark.parametrize("change", ["extra", "missing"])
def test_identify_logs_name_the_ragged_line(tmp_path: Path, line: int, change: str) -> None:
    lines = _log().splitlines()
    lines[line - 1] = lines[line - 1] + ",7" if change == "extra" else lines[line - 1].rsplit(",", 1)[0]
    path = tmp_path / "log.csv"
    path.write_text("\n".join(lines) + "\n")
    fields = 5 if change == "extra" else 3
    with pytest.raises(DataError, match=f"log.csv: line {line} has {fields} fields, the header has 4"):
        load_log(path, ["u_V"], ["q_L_min"])


def test_identify_logs_accept_a_bom_and_refuse_folders_and_binaries(tmp_path: Path) -> None:
    path = tmp_path / "log.csv"
    path.write_bytes(b"\xef\xbb\xbf" + _log().encode())
    assert load_log(path, ["u_V"], ["q_L_min"]).u.shape == (60, 1)
    folder = tmp_path / "folder.csv"
    folder.mkdir()
    binary = tmp_path / "bin.csv"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00")
    for bad, text in ((folder, "is a folder"), (binary, "not a text file")):
        code, out = _cli("identify", str(bad), "--method", "subspace", "-o", str(tmp_path / "o"))
        assert code == 2 and text in _one_error_line(out)


# ------------------------------------------------------------------------------------------ read paths of resume/report
@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("[1, 2, 3]", "line 2 is not a sweep row"),
        ('"text"', "line 2 is not a sweep row"),
        ('{"key": "abc"}', "line 2 is not a sweep row .no key or status"),
        ('{"status": "ok"}', "line 2 is not a sweep row .no key or status"),
        ('{"key": ["x"], "status": "ok"}', "line 2 is not a sweep row"),
        ('{"key": "abc", "status": "done"}', "line 2 is not a sweep row"),
    ],
)
def test_journal_rows_that_are_not_rows(tmp_path: Path, line: str, message: str) -> None:
    journal = tmp_path / JOURNAL
    journal.write_text('{"key": "k0", "status": "ok", "point": 0}\n' + line + "\n")
    with pytest.raises(ValueError, match=message):
        read_journal(journal)


def test_a_line_cut_by_a_kill_is_still_skipped(tmp_path: Path) -> None:
    journal = tmp_path / JOURNAL
    journal.write_text('{"key": "k0", "status": "ok"}\n{"key": "k1", "sta\n{"key": "k2", "status": "error"}\n')
    assert sorted(read_journal(journal)) == ["k0", "k2"]


def test_resume_with_a_bad_journal_exits_2(tmp_path: Path) -> None:
    study = _write_study(tmp_path / "s.toml", '[sweep]\nevaluate = "pump"\n[sweep.axes]\n"pump.vane_count" = [4, 6]\n')
    out_dir = tmp_path / "o"
    out_dir.mkdir()
    (out_dir / JOURNAL).write_text("[]\n")
    code, out = _cli("sweep", str(study), "-o", str(out_dir), "--resume", "--executor", "serial")
    assert code == 2 and JOURNAL in _one_error_line(out)


@pytest.mark.parametrize("manifest", ["[1, 2]", '"x"', "42", '{"study": [1]}', '{"packages": "x"}'])
def test_report_refuses_a_manifest_that_is_not_an_object(tmp_path: Path, manifest: str) -> None:
    (tmp_path / "summary.csv").write_text("a_mm\n1\n")
    (tmp_path / "manifest.json").write_text(manifest)
    code, out = _cli("report", str(tmp_path))
    assert code == 2 and "manifest.json: not a vdesign manifest" in _one_error_line(out)


def test_report_skips_folders_named_like_tables(tmp_path: Path) -> None:
    (tmp_path / "summary.csv").write_text("a_mm\n1\n")
    (tmp_path / "x.csv").mkdir()
    (tmp_path / "y.png").mkdir()
    code, out = _cli("report", str(tmp_path))
    assert code == 0, out
    assert "x.csv" not in (tmp_path / "report.html").read_text()


# ---------------------------------------------------------------------------------------------------- flags, objectives
@given(port=st.integers(65536, 10**7) | st.integers(-(10**6), 0))
@settings(max_examples=15, deadline=None)
def test_scheduler_ports_out_of_range_are_refused_at_once(port: int) -> None:
    start = time.perf_counter()
    code, out = _cli("sweep", "missing.toml", "--scheduler", f"tcp://127.0.0.1:{port}")
    assert code == 2 and "--scheduler" in _one_error_line(out)
    assert time.perf_counter() - start < 2.0


@pytest.mark.parametrize(
    "flags",
    [
        ["--scheduler", "tcp://127.0.0.1:8786", "--executor", "serial"],
        ["--scheduler", "tcp://127.0.0.1:8786", "--executor", "local"],
        ["--scheduler", "http://127.0.0.1:8786"],
        ["--scheduler", "127.0.0.1"],
        ["--scheduler", "tcp://127.0.0.1:87x6"],
        ["--executor", "threads"],
        ["--workers", "0"],
    ],
)
def test_conflicting_or_malformed_sweep_flags(flags: list[str]) -> None:
    code, out = _cli("sweep", "missing.toml", *flags)
    assert code == 2 and _one_error_line(out)


@pytest.mark.parametrize(("evaluate", "typo"), [("pump", "mass_kgs"), ("pump", "max_flow"), ("design", "mass_g")])
def test_an_objective_typo_is_found_before_the_sweep(tmp_path: Path, evaluate: str, typo: str) -> None:
    study = _write_study(
        tmp_path / "s.toml",
        toml_text(
            thesis(
                {
                    "sweep": {
                        "evaluate": evaluate,
                        "objectives": [typo, "mass_kg"],
                        "axes": {"pump.vane_count": [4, 5, 6]},
                    },
                    **({"requirements": {}} if evaluate == "design" else {}),
                }
            )
        ),
    )
    start = time.perf_counter()
    code, out = _cli("sweep", str(study), "-o", str(tmp_path / "o"), "--executor", "serial")
    assert code == 2 and f"sweep.objectives[0]: '{typo}' is not a column" in _one_error_line(out)
    assert not (tmp_path / "o" / "sweep.csv").exists()
    assert time.perf_counter() - start < 20.0


def test_output_columns_are_what_a_pump_point_writes(tmp_path: Path) -> None:
    """The columns derived without evaluating equal those of an evaluated pump point (cross-check)."""
    from vdesign.pumpsheet import pump_report

    study = parse_study(thesis({"pump": {"vane_count": 5, "stator_radius": "20 mm", "rotor_radius": "19 mm"}}))
    assert output_columns("pump", study) == tuple(pump_report(study).summary.columns)


@pytest.mark.parametrize(
    "content", [b"\x89PNG\r\n\x1a\n\x00", b"\xff\xfe\xfd", ("A = " + "[" * 3000 + "]" * 3000).encode()]
)
def test_a_model_file_that_is_not_toml_text(tmp_path: Path, content: bytes) -> None:
    (tmp_path / "model.toml").write_bytes(content)
    study = _write_study(
        tmp_path / "s.toml",
        '[plant]\ntype = "statespace"\nmodel = "model.toml"\n[controller]\ntype = "lqg"\nw_i = 1.0\nr = 1.0\n'
        '[trajectory]\namplitude = "1 mm"\nfrequency = "1 Hz"\nduration = "2 s"\n',
    )
    code, out = _cli("simulate", str(study), "-o", str(tmp_path / "o"))
    assert code == 2 and _one_error_line(out).startswith("error: plant.model: model.toml: ")


# -------------------------------------------------------------------- messages give the value, with unit
@pytest.mark.parametrize(
    ("data", "expected"),
    [
        ({"pump": {"depth": "-16 mm"}}, r"^pump\.depth: must be positive, got -0\.016 m$"),
        ({"fluid": {"temperature": "-300 degC"}}, r"^fluid\.temperature: must be positive, got -26\.85 K$"),
        ({"load": {"viscous": "-5 N*s/m"}}, r"^load\.viscous: must not be negative, got -5 N\*s/m$"),
        ({"requirements": {"min_volumetric_efficiency": "180 %"}}, r"must be less than 1, got '180 %'$"),
        ({"simulation": {"rtol": 2.0}}, r"^simulation\.rtol: must be less than 1, got 2\.0$"),
        ({"trajectory": {"seed": -1}}, r"^trajectory\.seed: must be greater than or equal to 0, got -1$"),
    ],
)
def test_a_refused_value_is_given_back_in_the_message(data: dict, expected: str) -> None:
    with pytest.raises(StudyError, match=expected):
        parse_study(data)
