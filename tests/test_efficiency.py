"""Efficiency sweep, pump- against valve-controlled (vdesign.comparison; thesis ch. V, Fig 5-3)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vdesign.assemble import run_study, setup_from_study, valve_plant_from_study
from vdesign.comparison import run_efficiency
from vdesign.control.valve_flow import ValveFlowSMC
from vdesign.glossary import COLUMNS
from vdesign.study import StudyError, efficiency_frequencies, efficiency_mass, load_study, parse_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"
REQUIRED = [
    "frequency_Hz",
    "pump_efficiency_pct",
    "valve_efficiency_pct",
    "pump_energy_in_J",
    "valve_energy_in_J",
    "work_out_J",
    "thesis_work_J",
    "pump_leakage_loss_J",
    "pump_pump_drag_loss_J",
    "pump_pump_friction_loss_J",
    "valve_throttling_loss_J",
    "valve_supply_pump_loss_J",
    "pump_balance_residual_pct",
    "valve_balance_residual_pct",
    "pump_rms_error_pct",
    "valve_rms_error_pct",
    "pump_status",
    "valve_status",
    "valve_message",
]


@pytest.fixture(scope="module")
def thesis():
    study = load_study(STUDIES / "efficiency_thesis.toml")
    return study, run_efficiency(study)


def _one_point(study, **sections):
    data = dict(study.raw)
    data["efficiency"] = {**data.get("efficiency", {}), "frequencies": ["1 Hz"], "cycles": 1}
    for key, value in sections.items():
        data[key] = {**data.get(key, {}), **value}
    return parse_study(data, name="point")


def test_thesis_study_states_chapter_v():
    eff = load_study(STUDIES / "efficiency_thesis.toml").efficiency
    assert eff.frequencies == [0.5, 1.0, 1.5, 2.0]  # thesis ch. V
    assert eff.mass == 29.5  # thesis ch. V: 29.5 kg (65 lb)
    assert parse_study({}, name="t").valve is None and parse_study({}, name="t").supply is None


@settings(max_examples=30, deadline=None)
@given(
    duty=st.floats(0.01, 200.0),
    required=st.one_of(st.none(), st.floats(0.01, 200.0)),
    mass=st.floats(0.01, 5000.0),
)
def test_sweep_defaults_come_from_the_study(duty, required, mass):
    # the rule of vdesign.study.FREQUENCY_SPREAD: 0.25, 0.5, 0.75, 1 times the duty frequency (the envelope the
    # pump is sized for), which is [requirements] frequency when given, else [trajectory] frequency; the load is
    # [load] mass
    data = {"trajectory": {"frequency": duty}, "load": {"mass": mass}}
    if required is not None:
        data["requirements"] = {"frequency": required}
    study = parse_study(data, name="t")
    f = required if required is not None else duty
    assert efficiency_frequencies(study) == pytest.approx([0.25 * f, 0.5 * f, 0.75 * f, f], rel=1e-12)
    assert efficiency_mass(study) == mass
    given_mass = parse_study({**data, "efficiency": {"mass": 2 * mass}}, name="t")
    assert efficiency_mass(given_mass) == 2 * mass  # [efficiency] mass, when written, wins


def test_efficiency_moves_the_load_mass_when_the_study_gives_no_other(thesis):
    # a 3 kg load (not the thesis' 29.5 kg): eq 5-3 work over 1 cycle at 1 Hz is 2 m A^2 w^2 (vdesign.energy)
    data = dict(thesis[0].raw)
    data["load"] = {**data["load"], "mass": "3 kg"}
    data["efficiency"] = {k: v for k, v in data["efficiency"].items() if k != "mass"} | {
        "frequencies": ["1 Hz"],
        "cycles": 1,
    }
    res = run_efficiency(parse_study(data, name="light"))
    assert res.mass == 3.0
    w = 2 * 3.141592653589793
    assert res.to_frame().thesis_work_J[0] == pytest.approx(2 * 3.0 * 0.005**2 * w**2, rel=0.02)


def test_study_without_mass_names_the_key():
    with pytest.raises(StudyError, match=r"^load\.mass: required"):
        efficiency_mass(parse_study({}, name="t"))


def test_thesis_sweep_table(thesis):
    study, res = thesis
    frame = res.to_frame()
    assert list(frame.frequency_Hz) == [0.5, 1.0, 1.5, 2.0]
    assert set(REQUIRED) <= set(frame.columns)
    assert all(c in COLUMNS for c in frame.columns), [c for c in frame.columns if c not in COLUMNS]
    assert (frame.pump_status == "ok").all() and (frame.valve_status == "ok").all(), frame.valve_message.tolist()
    for system in ("pump", "valve"):
        assert (frame[f"{system}_balance_residual_pct"].abs() < 1.0).all()
        assert (frame[f"{system}_efficiency_pct"] > 0.0).all() and (frame[f"{system}_efficiency_pct"] <= 100.0).all()
        assert (frame[f"{system}_thesis_efficiency_pct"] <= 100.0).all()
        assert (frame[f"{system}_rms_error_pct"] < 5.0).all()
    # 5 mm sine, 29.5 kg, 3 cycles: eq 5-3 gives 2 m A^2 w^2 per cycle (closed form, vdesign.energy); the work
    # depends on the motion only, so each loop is within twice its amplitude error (at most sqrt 2 x its rms error)
    w = 2 * 3.141592653589793 * frame.frequency_Hz
    closed = (3 * 2 * 29.5 * 0.005**2 * w**2).to_numpy()
    for system, work in (("pump", "thesis_work_J"), ("valve", "valve_thesis_work_J")):
        tol = 2 * 2**0.5 * frame[f"{system}_rms_error_pct"].to_numpy() / 100 + 0.005
        assert (abs(frame[work].to_numpy() / closed - 1) <= tol).all(), (system, frame[work].tolist())
    # energies are compared where both loops track (all do here)
    assert frame.compared.all() and (frame.valve_over_pump_energy_pct > 0).all()
    assert frame.comparison.str.startswith("both track").all()


def test_plot_writes_fig_5_3(thesis, tmp_path):
    _, res = thesis
    res.plot(tmp_path / "efficiency.png")
    assert (tmp_path / "efficiency.png").stat().st_size > 1000


def test_oil_sweep_balances():
    res = run_efficiency(load_study(STUDIES / "efficiency_oil.toml"))
    frame = res.to_frame()
    for system in ("pump", "valve"):
        assert (frame[f"{system}_balance_residual_pct"].abs() < 1.0).all()
        assert (frame[f"{system}_efficiency_pct"] <= 100.0).all()


def test_too_low_supply_is_reported_as_such(thesis):
    # peak force at 1 Hz, 5 mm, 29.5 kg, 400 N s/m: about 14 N on 283.5 mm^2 = 0.5 bar; 0.2 bar cannot hold it
    study = _one_point(thesis[0], supply={"pressure": "0.2 bar"})
    row = run_efficiency(study).to_frame().iloc[0]
    assert row.valve_status == "supply-pressure-too-low"
    assert row.valve_message.startswith("supply pressure too low")


def test_too_small_valve_is_reported_as_such(thesis):
    # 1 Hz, 5 mm: the piston alone needs a v = 283.5 mm^2 x 31 mm/s = 0.53 L/min; a 0.05 L/min valve is short
    study = _one_point(thesis[0], supply={"pressure": "3 bar"}, valve={"size": "given", "rated_flow": "0.05 L/min"})
    res = run_efficiency(study)
    row = res.to_frame().iloc[0]
    assert row.valve_status == "valve-too-small"
    assert row.valve_message.startswith("valve too small")
    assert res.status == "partial" and not res.ok
    # energies are not compared where a loop does not do the duty, and the row says which one
    assert not row.compared and math.isnan(row.valve_over_pump_energy_pct)
    assert row.comparison.startswith("not compared: valve loop valve-too-small")


def test_valve_cylinder_study_runs_with_the_valve_smc(thesis):
    data = dict(thesis[0].raw)
    data["plant"] = {"type": "valve-cylinder"}
    data["simulation"] = {**data["simulation"], "metrics_start": "1 s"}  # the sine starts at full speed
    study = parse_study(data, name="valve")
    setup = setup_from_study(study)
    assert isinstance(setup.controller, ValveFlowSMC)
    res = run_study(study)
    assert res.ok and res.summary().rms_error_pct < 1.0
    assert res.summary().efficiency_pct <= 100.0


def test_auto_sizing_passes_the_drive_check(thesis):
    from vdesign.assemble import duty_cycle
    from vdesign.plants.valve_cylinder import check_drive

    study = thesis[0]
    p = valve_plant_from_study(study)
    force, vel, rate = duty_cycle(study)
    check = check_drive(force, vel, p.cylinder, p.valve, p.supply, p.density, rate, p.bulk_modulus)
    assert check.ok  # size_baseline: peak load pressure 2/3 of the supply, 10 % flow margin


def test_valve_and_supply_sections_are_strict():
    with pytest.raises(StudyError, match=r"valve\.rated_flw: unknown key"):
        parse_study({"valve": {"rated_flw": "5 L/min"}}, name="t")
    with pytest.raises(StudyError, match=r"supply\.model"):
        parse_study({"supply": {"model": "accumulator"}}, name="t")


def test_a_piston_pumps_supply_is_the_same_pump_scaled_to_the_flow():
    """The valve baseline of a piston study: asked for the flow the study's own pump nets at the head, the scaling
    is 1 and the losses are that pump's (identity); asked for 8x, the factor is about 2 (displacement ~ factor^3)
    and the drag grows, the leakage (the study's coefficient) stays."""
    from vdesign.assemble import _piston_torque, piston_pump, supply_pump_losses

    study = load_study(Path(__file__).parent.parent / "studies" / "velocity_pump.toml")
    pump, head = piston_pump(study), 50e5
    own = float(pump.net_flow(pump.max_control, head))
    same = supply_pump_losses(study, own, head)
    torque = _piston_torque(study)
    assert same.drag == pytest.approx(torque.drag, rel=1e-8)
    assert same.friction_slope == pytest.approx(torque.friction_slope, rel=1e-8)
    assert same.leakage_coefficient == pytest.approx(float(pump.leakage_coefficient()), rel=1e-12)
    eight = 8.0 * float(pump.ideal_flow(pump.max_control)) - float(pump.leakage_coefficient()) * head
    larger = supply_pump_losses(study, eight, head)
    assert larger.drag > 2.0 * same.drag
    assert larger.leakage_coefficient == pytest.approx(same.leakage_coefficient, rel=1e-12)


def test_a_fresh_design_runs_its_efficiency_sweep_inside_its_envelope(tmp_path):
    """``vdesign efficiency`` of a fresh ``design_best.toml`` on its defaults runs a quarter of the duty frequency up
    to it, where the designed pump holds every point; a frequency above the duty is run and labelled outside the
    envelope (``in_envelope`` False), and its failures do not fail the command."""
    import pandas as pd
    from typer.testing import CliRunner

    from vdesign.cli import app

    study = tmp_path / "six.toml"  # the prototype's requirement, one vane count to keep the design short
    prototype = (Path(__file__).parent.parent / "studies" / "prototype_design.toml").as_posix()
    study.write_text(f'extends = "{prototype}"\n[design]\nvane_counts = [6, 6]\n')
    runner = CliRunner()
    designed = runner.invoke(app, ["design", str(study), "-o", str(tmp_path / "d"), "--no-plots"])
    assert designed.exit_code == 0, designed.output
    path = tmp_path / "d" / "design_best.toml"
    result = runner.invoke(app, ["efficiency", str(path), "-o", str(tmp_path / "e"), "--no-plots"])
    frame = pd.read_csv(tmp_path / "e" / "efficiency.csv")
    duty = 5.0  # studies/prototype_design.toml: [requirements] frequency
    assert frame["frequency_Hz"].tolist() == pytest.approx([0.25 * duty, 0.5 * duty, 0.75 * duty, duty])
    assert frame["in_envelope"].all() and (frame["pump_status"] == "ok").all(), result.output
    assert "valve baseline:" in result.output and frame["valve_sizing"].iloc[0].startswith("valve baseline:")
    wide = tmp_path / "wide.toml"
    wide.write_text(f'extends = "{path.as_posix()}"\n[efficiency]\nfrequencies = ["{0.75 * duty} Hz", '
                    f'"{2 * duty} Hz"]\n')  # fmt: skip
    result = runner.invoke(app, ["efficiency", str(wide), "-o", str(tmp_path / "w"), "--no-plots"])
    frame = pd.read_csv(tmp_path / "w" / "efficiency.csv")
    assert frame["in_envelope"].tolist() == [True, False]
    assert frame["pump_status"].iloc[1] != "ok"  # twice the duty's flow: the pump saturates ...
    assert result.exit_code == 0, result.output  # ... and the command does not fail on it
    assert "note: above the duty frequency the pump was sized for, not failed: 10 Hz pump" in result.output
