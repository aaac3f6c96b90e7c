"""Drive sizing: shaft torque and power over the duty and at p_max, a motor from a catalogue, the checks."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import vdesign as vd
from vdesign.cli import app
from vdesign.sizing.drive import choose_motor
from vdesign.sizing.motors import CATALOGUE, Motor, MotorError, load_motors

ROOT = Path(__file__).resolve().parent.parent
RPM = 2 * math.pi / 60


def _study(radius: float, gap: float, offset: float, vanes: int, rpm: float, bar: float) -> vd.Study:
    """A vane pump of my own on a 25 mm oil cylinder (not the thesis rig); rated pressure = p_max."""
    return vd.Study.from_dict(
        {
            "pump": {"stator_radius": f"{radius} mm", "rotor_radius": f"{radius - gap} mm", "vane_width": "1.5 mm",
                     "depth": "12 mm", "vane_count": vanes, "max_offset": f"{offset} mm", "speed": f"{rpm} rpm",
                     "rated_pressure": f"{bar} bar"},
            "fluid": {"preset": "iso-vg-32", "effective_bulk_modulus": "400 MPa"},
            "cylinder": {"bore": "25 mm", "stroke": "80 mm"},
            "load": {"mass": "6 kg", "viscous": "300 N*s/m"},
            "stator": {"bandwidth": "10 Hz"},
            "requirements": {"amplitude": "3 mm", "frequency": "2 Hz", "max_pressure": f"{bar} bar",
                             "stator_force_limit": "200 N", "stator_moving_mass": "80 g", "shaft_radius": "7 mm"},
        },
        name="mine",
    )  # fmt: skip


@settings(max_examples=10, deadline=None)
@given(
    radius=st.floats(20.0, 30.0),  # slot depth r/2 >= 9 mm: twice the largest vane extension 1.4 gap (pump's rule)
    gap=st.floats(1.0, 2.0),
    vanes=st.integers(4, 9),
    rpm=st.sampled_from([1000.0, 1500.0, 2800.0]),
    bar=st.floats(5.0, 60.0),
)
def test_torque_at_the_limit_is_the_pump_models_shaft_torque(
    radius: float, gap: float, vanes: int, rpm: float, bar: float
) -> None:
    study = _study(radius, gap, 0.4 * gap, vanes, rpm, bar)
    drive = vd.drive(study)
    # vdesign.pumps.vane.VanePump.shaft_torque: ideal D dp / (2 pi) plus its loss torque, assembled apart
    assert drive.torque_limit == pytest.approx(vd.pump_report(study).shaft_torque, rel=1e-9)
    assert drive.power_limit == pytest.approx(drive.torque_limit * rpm * RPM, rel=1e-12)
    # a peak is at least the rms, the rms at least the mean's magnitude (any sample set)
    assert drive.torque_peak >= drive.torque_rms - 1e-12 >= abs(drive.torque_mean) - 2e-12
    assert drive.speed == pytest.approx(rpm * RPM)


def test_mean_power_is_the_designs_energy_per_cycle() -> None:
    from vdesign.sizing.check import point_from_study
    from vdesign.sizing.problem import Params, cycle_input_energy
    from vdesign.sizing.requirements import requirements_from_study

    study = _study(22.0, 2.0, 0.8, 6, 1500.0, 20.0)
    req = requirements_from_study(study)
    energy = float(cycle_input_energy(point_from_study(study, req), Params.of(req), 6, req, samples=64))
    assert vd.drive(study).power_mean == pytest.approx(energy * req.frequency, rel=1e-9)


motors_st = st.lists(
    st.tuples(st.floats(0.05, 5.0), st.one_of(st.none(), st.floats(0.1, 20.0)), st.floats(500.0, 9000.0)),
    min_size=1,
    max_size=8,
)


@settings(max_examples=60, deadline=None)
@given(rows=motors_st, rms=st.floats(0.01, 4.0), limit=st.floats(0.05, 15.0), rpm=st.floats(500.0, 9000.0))
def test_the_chosen_motor_is_the_smallest_that_fits(
    rows: list[tuple[float, float | None, float]], rms: float, limit: float, rpm: float
) -> None:
    motors = tuple(
        Motor(f"m{i}", c, math.nan, math.nan if p is None else p, s * RPM, math.nan, "test")
        for i, (c, p, s) in enumerate(rows)
    )

    def fits(m: Motor) -> bool:  # written out here: thermal, peak when given, speed
        return (
            rms <= m.continuous_torque
            and (math.isnan(m.peak_torque) or limit <= m.peak_torque)
            and (rpm * RPM <= m.rated_speed * (1 + 1e-9))
        )

    chosen, reason = choose_motor(motors, rms, limit, rpm * RPM)
    good = [m for m in motors if fits(m)]
    if not good:
        assert chosen is None and reason.startswith("no catalogue motor fits")
    else:
        assert chosen is not None and fits(chosen) and reason == ""
        assert chosen.continuous_torque == min(m.continuous_torque for m in good)


def test_bundled_catalogue_rows_are_the_cited_table() -> None:
    motors = {m.name: m for m in load_motors()}
    # Yaskawa Sigma-7 Rotary Servomotor Product Manual, 200 V ratings without gears, typed here from the tables:
    # rated torque, instantaneous maximum torque [N m], rated / maximum speed [rpm], rotor inertia [1e-4 kg m^2]
    table = {
        "SGM7J-A5A": (0.159, 0.557, 3000, 6000, 0.0395),  # sec. 4.2.2, p. 4-4
        "SGM7J-04A": (1.27, 4.46, 3000, 6000, 0.486),
        "SGM7J-08A": (2.39, 8.36, 3000, 6000, 1.59),
        "SGM7A-15A": (4.90, 14.7, 3000, 6000, 2.00),  # sec. 5.2.4, p. 5-7
        "SGM7A-30A": (9.80, 29.4, 3000, 6000, 7.00),
        "SGM7A-50A": (15.8, 47.6, 3000, 6000, 12.3),
    }
    for name, (rated, peak, rpm, top, inertia) in table.items():
        m = motors[name]
        assert m.continuous_torque == pytest.approx(rated) and m.peak_torque == pytest.approx(peak)
        assert m.rated_speed == pytest.approx(rpm * RPM) and m.max_speed == pytest.approx(top * RPM)
        assert m.inertia == pytest.approx(inertia * 1e-4)
    for m in motors.values():  # every row gives what the thermal and peak checks need, and cites its table
        assert m.source.startswith("Yaskawa Sigma-7") and "p. " in m.source
        assert math.isfinite(m.rated_torque) and math.isfinite(m.peak_torque) and math.isfinite(m.inertia)
        assert m.peak_torque > m.rated_torque and m.max_speed >= m.rated_speed


def test_the_bundled_catalogue_checks_the_peak(tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["check", str(ROOT / "studies" / "prototype_design.toml"), "-o",
                                      str(tmp_path / "out")])  # fmt: skip
    assert result.exit_code in (0, 1), result.output
    assert "peak torque" not in result.output  # no "not checked" warning
    check = pd.read_csv(tmp_path / "out" / "check.csv").set_index("constraint")
    assert {"motor_thermal", "motor_peak", "motor_speed"} <= set(check.index)
    drive = pd.read_csv(tmp_path / "out" / "drive.csv").iloc[0]
    assert bool(drive["motor_peak_checked"]) and drive["motor"].startswith("SGM7")
    assert check.loc["motor_peak", "limit"] == pytest.approx(drive["motor_peak_torque_Nm"])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("name,rated_speed_rpm\nX,100\n", "no column 'rated_torque_Nm' or 'standstill_torque_Nm'"),
        ("name,standstill_torque_Nm,rated_torque_Nm,rated_speed_rpm\nX,,,100\n", "row 2 .X.: neither"),
        ("name,rated_torque_Nm,rated_speed_rpm\nX,1,\n", "row 2 rated_speed_rpm: not a number"),
        ("name,rated_torque_Nm,max_speed_rpm,rated_speed_rpm\nX,1,inf,100\n", "row 2 max_speed_rpm: must be"),
        ("name,standstill_torque_Nm,rated_speed_rpm\nX,abc,100\n", "row 2 standstill_torque_Nm: not a number"),
        ("name,standstill_torque_Nm,rated_speed_rpm\nX,-1,100\n", "row 2 standstill_torque_Nm: must be a positive"),
        ("name,standstill_torque_Nm,rated_speed_rpm\nX,1,nan\n", "row 2 rated_speed_rpm: must be a positive"),
        ("name,standstill_torque_Nm,rated_speed_rpm\n,1,100\n", "row 2 name: empty"),
        ("name,standstill_torque_Nm,rated_speed_rpm\nX,1,100,7\n", "row 2 has 4 cells, the header 3 columns"),
        ("name,standstill_torque_Nm,rated_speed_rpm\n", "no motors"),
        ("name,standstill_torque_Nm,peak_torque_Nm,rated_speed_rpm\nX,1,0,100\n", "row 2 peak_torque_Nm"),
        # a misspelt column would drop its figure (the maximum speed: the rated one would become the limit)
        (
            "name,rated_torque_Nm,rated_speed_rpm,max_speed_RPM\nX,1,100,200\n",
            "unknown column 'max_speed_RPM' .did you mean 'max_speed_rpm'",
        ),
        ("name,rated_torque_Nm,rated_speed_rpm,foo\nX,1,100,2\n", "unknown column 'foo' .columns: name,"),
        ("name,rated_torque_Nm,rated_torque_Nm,rated_speed_rpm\nX,1,2,100\n", "'rated_torque_Nm' appears twice"),
        # the header the file has, not the one a catalogue needs
        ("label,rated_torque_Nm,rated_speed_rpm\nX,1,100\n", "no column 'name' .the file's columns: label,"),
        # rows are named by the file's own line: two comment lines and a blank before the bad row
        (
            "# motors\nname,rated_torque_Nm,rated_speed_rpm\n# row one\n\nX,abc,100\n",
            "row 5 rated_torque_Nm: not a number",
        ),
    ],
)
def test_bad_catalogues_name_file_row_and_column(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "motors.csv"
    path.write_text(text)
    with pytest.raises(MotorError, match=message):
        load_motors(path)
    result = CliRunner().invoke(app, ["check", str(ROOT / "studies" / "prototype_design.toml"), "-o",
                                      str(tmp_path / "out"), "--motors", str(path)])  # fmt: skip
    assert result.exit_code == 2 and str(path) in result.output and "Traceback" not in result.output


@pytest.mark.parametrize("kind", ["fifo", "device", "huge", "folder", "dangling", "binary"])
def test_a_motor_catalogue_that_is_no_csv_file_is_one_line(tmp_path: Path, kind: str) -> None:
    import os

    path = tmp_path / "motors.csv"
    if kind == "fifo":
        os.mkfifo(path)  # reading it would block forever
        expected = "not a regular file"
    elif kind == "device":
        path = Path("/dev/zero")  # endless
        expected = "not a regular file"
    elif kind == "huge":
        with path.open("wb") as handle:  # sparse: 5 MiB that costs no disk
            handle.write(b"name,rated_torque_Nm,rated_speed_rpm\n")
            handle.truncate(5 * 2**20)
        expected = "larger than 4 MiB"
    elif kind == "folder":
        path.mkdir()
        expected = "is a folder"
    elif kind == "dangling":
        path.symlink_to(tmp_path / "nowhere.csv")
        expected = "no such motor catalogue"
    else:
        path.write_bytes(b"\xff\xfe\x00\x01")
        expected = "cannot read the motor catalogue"
    with pytest.raises(MotorError, match=expected):
        load_motors(path)
    result = CliRunner().invoke(app, ["check", str(ROOT / "tests" / "data" / "feed_axis.toml"), "-o",
                                      str(tmp_path / "out"), "--motors", str(path), "--no-plots"])  # fmt: skip
    assert result.exit_code == 2 and result.output.count("\n") == 1 and expected in result.output
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_a_bom_and_comment_lines_are_read(tmp_path: Path) -> None:
    path = tmp_path / "motors.csv"
    path.write_text("\ufeff# mine\nname,standstill_torque_Nm,rated_speed_rpm,source\nA,1.5,3000,my sheet\n")
    assert load_motors(path)[0].name == "A"
    assert CATALOGUE.is_file()


def test_check_writes_the_motor_checks_and_drive_csv(tmp_path: Path) -> None:
    cat = tmp_path / "motors.csv"
    cat.write_text("name,standstill_torque_Nm,peak_torque_Nm,rated_speed_rpm\nsmall,0.01,0.05,3000\nok,2,8,3000\n")
    result = CliRunner().invoke(app, ["check", str(ROOT / "studies" / "prototype_design.toml"), "-o",
                                      str(tmp_path / "out"), "--motors", str(cat)])  # fmt: skip
    assert result.exit_code == 0, result.output
    check = pd.read_csv(tmp_path / "out" / "check.csv").set_index("constraint")
    assert {"motor_thermal", "motor_peak", "motor_speed"} <= set(check.index)
    assert check.loc["motor_thermal", "limit"] == 2.0 and check.loc["motor_peak", "limit"] == 8.0
    drive = pd.read_csv(tmp_path / "out" / "drive.csv").iloc[0]
    assert drive["motor"] == "ok" and bool(drive["motor_peak_checked"])
    assert check.loc["motor_thermal", "value"] == pytest.approx(drive["rms_torque_Nm"])
    # a catalogue no motor of which carries the pump: the largest is checked, and fails (exit 1)
    cat.write_text("name,standstill_torque_Nm,rated_speed_rpm\ntiny,0.01,3000\n")
    result = CliRunner().invoke(app, ["check", str(ROOT / "studies" / "prototype_design.toml"), "-o",
                                      str(tmp_path / "out2"), "--motors", str(cat)])  # fmt: skip
    assert result.exit_code == 1 and "motor_thermal" in result.output


def test_design_with_the_catalogue_respects_the_largest_motor(tmp_path: Path) -> None:
    base = vd.load_study(ROOT / "studies" / "prototype_design.toml").with_changes({"design.vane_counts": [5, 7]})
    free = vd.design(base, verify=False)
    free_limit = vd.drive(free.best_study).torque_limit
    cat = tmp_path / "motors.csv"
    peak = 0.997 * free_limit  # just below what the free design needs at p_max (the least is about 1 % lower)
    # the continuous torque equal to the peak (a datasheet's peak is never below it): only the peak can bind
    cat.write_text(f"name,standstill_torque_Nm,peak_torque_Nm,rated_speed_rpm\nbig,{peak!r},{peak!r},3000\n")
    held = vd.design(base.with_changes({"design.motor": "catalogue", "design.motors": str(cat)}), verify=False)
    assert "margin_motor_peak_pct" in held.to_frame()
    limit = vd.drive(held.best_study, motors=cat).torque_limit
    assert limit <= peak * (1 + 1e-6) < free_limit
    # check of that design: each motor check once, against the motor it chose (not again against the design's
    # envelope of the catalogue's largest)
    rows = vd.check(held.best_study, motors=cat).rows
    names = [r.constraint for r in rows]
    assert len(names) == len(set(names))
    assert {r.constraint: r.limit for r in rows}["motor_peak"] == pytest.approx(peak)


# ------------------------------------------------------------------------------- the speed-torque curve
@pytest.mark.parametrize("rpm", [500.0, 3000.0, 4000.0, 5999.0, 6001.0])
def test_the_motor_curve_is_flat_to_rated_then_constant_power_to_max(rpm: float) -> None:
    """Continuous and peak torque at the rated value to 3000 rpm, then ``T 3000 / n`` (the rated output ``T w_r``
    held) to 6000 rpm, 0 beyond (the rule stated in vdesign.sizing.drive, written out here)."""
    from vdesign.sizing.motors import continuous_torque_at, peak_torque_at

    m = Motor("m", math.nan, 2.0, 6.0, 3000 * RPM, math.nan, "test", max_speed=6000 * RPM)
    factor = 0.0 if rpm > 6000 else min(1.0, 3000.0 / rpm)
    assert continuous_torque_at(m, rpm * RPM) == pytest.approx(2.0 * factor, rel=1e-12)
    assert peak_torque_at(m, rpm * RPM) == pytest.approx(6.0 * factor, rel=1e-12)


def test_a_pump_above_the_rated_speed_runs_on_the_derated_torque() -> None:
    """At 4500 rpm a motor rated 1 N m at 3000 rpm gives 2/3 N m: 0.7 N m rms needs the next one; the speed limit
    is the 6000 rpm maximum, not the rated speed."""
    small = Motor("small", math.nan, 1.0, 3.0, 3000 * RPM, math.nan, "test", max_speed=6000 * RPM)
    large = Motor("large", math.nan, 1.2, 3.6, 3000 * RPM, math.nan, "test", max_speed=6000 * RPM)
    chosen, _ = choose_motor((small, large), 0.6, 1.0, 4500 * RPM)
    assert chosen is small  # 0.6 <= 2/3
    chosen, _ = choose_motor((small, large), 0.7, 1.0, 4500 * RPM)
    assert chosen is large  # 0.7 > 2/3 and <= 1.2 x 2/3 = 0.8
    chosen, reason = choose_motor((small, large), 0.1, 0.1, 6500 * RPM)
    assert chosen is None and "maximum 6000 rpm" in reason


def test_design_fails_when_no_single_motor_carries_the_pump(tmp_path: Path) -> None:
    """The largest continuous torque and the largest peak belong to different motors: the design's constraints
    (against the largest of each) hold, but no one motor carries its pump, so `vdesign design` exits 1."""
    cat = tmp_path / "motors.csv"
    cat.write_text(
        "name,rated_torque_Nm,peak_torque_Nm,rated_speed_rpm,max_speed_rpm\n"
        "cool,0.2,0.2,3000,6000\n"  # carries the prototype's rms (about 0.08 N m), not its torque at p_max
        "strong,0.05,5,3000,6000\n"  # carries the torque at p_max, not the rms
    )
    study = tmp_path / "s.toml"
    text = (ROOT / "studies" / "prototype_design.toml").read_text()
    study.write_text(text.replace('objective = "mass"', f'objective = "mass"\nmotor = "catalogue"\nmotors = "{cat}"'))
    result = CliRunner().invoke(app, ["design", str(study), "-o", str(tmp_path / "out"), "--no-plots"])
    assert result.exit_code == 1, result.output
    assert "has no motor" in result.output and "no catalogue motor fits" in result.output
    drive = pd.read_csv(tmp_path / "out" / "design_drive.csv")
    assert drive["motor"].isna().all()
