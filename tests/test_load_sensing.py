"""Four-quadrant efficiency, energy per cycle, the load-sensing valve baseline and the valve's sizing rules
(vdesign.energy, vdesign.comparison, vdesign.hydraulics.supply, vdesign.plants.valve_cylinder)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vdesign.cli import app
from vdesign.energy import EnergyBalance, quadrant_energies
from vdesign.hydraulics.cylinder import Cylinder
from vdesign.hydraulics.supply import ATMOSPHERE, Supply, load_sensing_pressure, supply_powers
from vdesign.hydraulics.valve import Valve, valve_flows
from vdesign.plants.valve_cylinder import (
    VALVE_CYLINDER,
    peak_supply_flow,
    size_baseline,
    size_load_sensing,
    thesis_params,
    valve_bandwidth,
)

STUDIES = Path(__file__).resolve().parent.parent / "studies"
CYL = Cylinder(283.5e-6, 283.5e-6, 0.1016, 2.7e-5, 4.2e-5)  # thesis Table III


def _sine_trace(eta_pump: float, eta_motor: float, samples: int = 20001):
    """One period of rod power ``P0 sin(w t)``; the shaft pays ``F v / eta_pump`` while the actuator drives the
    load and gets ``eta_motor F v`` back while the load drives it (a constructed four-quadrant trace)."""
    p0, period = 50.0, 0.5
    t = np.linspace(0.0, period, samples)
    rod = p0 * np.sin(2.0 * np.pi * t / period)
    mid = 0.5 * (rod[1:] + rod[:-1])
    shaft_power = np.where(mid > 0.0, mid / eta_pump, eta_motor * mid)
    return rod, shaft_power * np.diff(t), t, p0, period


def test_quadrant_efficiencies_of_a_constructed_trace_in_closed_form():
    rod, shaft, t, p0, period = _sine_trace(0.8, 0.36)
    q = quadrant_energies(rod, shaft, t)
    # closed form: int_0^T max(P0 sin(w t), 0) dt = P0 T / pi, and the same for the negative half
    half = p0 * period / math.pi
    assert q.pumping_work == pytest.approx(half, rel=1e-6)
    assert q.pumping_input == pytest.approx(half / 0.8, rel=1e-6)
    assert q.motoring_work == pytest.approx(half, rel=1e-6)
    assert q.motoring_return == pytest.approx(0.36 * half, rel=1e-6)
    bal = EnergyBalance("pump-cylinder", 0.0, period, float(np.sum(shaft)), 0.0, 0.0, 0.0, quadrants=q)
    assert bal.pumping_efficiency_pct == pytest.approx(80.0, rel=1e-9)
    assert bal.motoring_efficiency_pct == pytest.approx(36.0, rel=1e-9)


def test_a_drive_that_still_puts_power_in_while_the_load_drives_is_not_motoring():
    # the shaft draws 0.1 P0 |sin| while the load drives (a supply that cannot regenerate): no motoring interval
    rod, shaft, t, p0, period = _sine_trace(0.8, -0.1)
    q = quadrant_energies(rod, shaft, t)
    assert q.motoring_work == 0.0 and q.motoring_return == 0.0
    bal = EnergyBalance("valve-cylinder", 0.0, period, float(np.sum(shaft)), 0.0, 0.0, 0.0, quadrants=q)
    assert math.isnan(bal.motoring_efficiency_pct)
    assert bal.pumping_efficiency_pct == pytest.approx(80.0, rel=1e-9)


def test_load_sensing_supply_power_is_load_pressure_plus_margin_times_flow():
    supply = Supply(model="load-sensing", ls_margin=15e5, pressure=ATMOSPHERE + 100e5)
    flow = 1e-4  # 6 L/min
    p_load = ATMOSPHERE + 40e5
    p_s = load_sensing_pressure(p_load, supply)
    pw = supply_powers(p_s, flow, supply)
    # closed form: (p_load - p_t + dp_LS) Q = (40 + 15) bar x 1e-4 m^3/s = 550 W, over the 0.85 pump efficiency
    assert float(pw.hydraulic) == pytest.approx(55e5 * 1e-4, rel=1e-12)
    assert float(pw.shaft) == pytest.approx(550.0 / 0.85, rel=1e-12)
    # above the compensator's setting the pump holds 100 bar: (100 bar) Q
    held = supply_powers(load_sensing_pressure(ATMOSPHERE + 95e5, supply), flow, supply)
    assert float(held.hydraulic) == pytest.approx(100e5 * 1e-4, rel=1e-12)
    # no load: it stands by at the margin
    assert float(load_sensing_pressure(ATMOSPHERE, supply)) == pytest.approx(ATMOSPHERE + 15e5, rel=1e-12)


def test_the_plant_senses_the_work_port_the_spool_connects_to_p():
    base = thesis_params()
    supply = Supply(model="load-sensing", ls_margin=2e5, pressure=ATMOSPHERE + 20e5)
    p = type(base)(**{**base.__dict__, "supply": supply})
    pa, pb = ATMOSPHERE + 6e5, ATMOSPHERE + 3e5
    for spool, sensed in ((0.5, pa), (-0.5, pb)):  # spool > 0 connects P to A, < 0 P to B
        x = np.array([spool * p.valve.stroke, 0.0, 0.0, 0.0, pa, pb])
        out = VALVE_CYLINDER.outputs(x, spool, p)
        assert float(out["supply_pressure"]) == pytest.approx(sensed + 2e5, rel=1e-12)


def test_load_sensing_margin_rule_lets_the_open_valve_pass_its_reserve():
    force, vel = np.array([300.0, -300.0]), np.array([0.2, -0.2])
    valve, fixed = size_baseline(force, vel, CYL, 998.2)
    ls = size_load_sensing(force, vel, CYL, 998.2, valve, fixed, flow_margin=0.1)
    # independent check through the valve's own orifice law: fully open with the margin across P->A it passes
    # 1.1 x the peak flow a_d v = 283.5 mm^2 x 0.2 m/s
    pa = ATMOSPHERE + 5e5
    flows = valve_flows(valve.stroke, pa + ls.ls_margin, ATMOSPHERE, pa, ATMOSPHERE, valve, 998.2)
    assert float(flows.q_pa) == pytest.approx(1.1 * 283.5e-6 * 0.2, rel=1e-6)
    assert peak_supply_flow(force, vel, CYL) == pytest.approx(283.5e-6 * 0.2, rel=1e-12)
    # compensator: F/a + 2 dp_LS on equal areas (meter-in and meter-out each drop the margin)
    assert ls.pressure - ls.tank_pressure == pytest.approx(300.0 / 283.5e-6 + 2.0 * ls.ls_margin, rel=1e-12)


def test_valve_is_sized_three_times_faster_than_the_actuator():
    # Merritt 1967 eq 6-45, computed here: w_h = sqrt(B a^2 (1/V_a + 1/V_b) / m), 100 MPa, 10 kg
    w_h = math.sqrt(1e8 * 283.5e-6**2 * (1 / 2.7e-5 + 1 / 4.2e-5) / 10.0)
    assert valve_bandwidth(CYL, 10.0, 1e8) == pytest.approx(3.0 * w_h, rel=1e-12)
    slow = Valve(natural_frequency=2 * math.pi * 50.0)
    sized, _ = size_baseline([300.0, -300.0], [0.2, -0.2], CYL, 998.2, valve=slow, mass=10.0, bulk_modulus=1e8)
    assert sized.natural_frequency == pytest.approx(3.0 * w_h, rel=1e-12)
    fast = Valve(natural_frequency=2 * math.pi * 500.0)  # a faster valve is kept
    kept, _ = size_baseline([300.0, -300.0], [0.2, -0.2], CYL, 998.2, valve=fast, mass=10.0, bulk_modulus=1e8)
    assert kept.natural_frequency == fast.natural_frequency


def _cli(*args: object) -> object:
    return CliRunner().invoke(app, [str(a) for a in args])


def test_efficiency_of_a_fresh_design_exits_zero_on_its_defaults(tmp_path: Path):
    design = _cli("design", STUDIES / "prototype_design.toml", "-o", tmp_path / "d", "--no-plots")
    assert design.exit_code == 0, design.output
    run = _cli("efficiency", tmp_path / "d" / "design_best.toml", "-o", tmp_path / "e", "--no-plots")
    assert run.exit_code == 0, run.output
    import pandas as pd

    frame = pd.read_csv(tmp_path / "e" / "efficiency.csv")
    assert (frame.valve_status == "ok").all() and (frame.ls_status == "ok").all()
    # the load-sensing supply never costs more than the fixed-pressure one on the same valve and duty
    assert (frame.ls_energy_in_J < frame.valve_energy_in_J).all()
    # energy per cycle: the window is `cycles` periods (3 by default)
    assert np.allclose(frame.pump_energy_per_cycle_J * 3.0, frame.pump_energy_in_J, rtol=1e-3)


@pytest.mark.parametrize(
    ("body", "key"),
    [
        ('[supply]\nls_margin = "-1 bar"\n', "supply.ls_margin"),
        ('[supply]\nmodel = "load-sensing"\nls_margin = "50 bar"\npressure = "10 bar"\n', "supply.ls_margin"),
        ('[supply]\nmodel = "load-sense"\n', "supply.model"),
    ],
)
def test_bad_load_sensing_keys_stop_with_one_line(tmp_path: Path, body: str, key: str):
    study = tmp_path / "s.toml"
    study.write_text(f'extends = "{(STUDIES / "efficiency_thesis.toml").as_posix()}"\n{body}')
    run = _cli("efficiency", study, "-o", tmp_path / "o", "--no-plots")
    assert run.exit_code == 2, run.output
    lines = [line for line in run.output.strip().splitlines() if line.strip()]
    assert any(key in line for line in lines), run.output
    assert "Traceback" not in run.output
