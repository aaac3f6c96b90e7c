"""Energy of a run (vdesign.energy; thesis eqs 5-1..5-4): shaft power, work, the balance, the valve's throttling."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rig import thesis

from vdesign.assemble import pump_torque, setup_from_study, vane_pump
from vdesign.control.base import OpenLoop
from vdesign.energy import BALANCE_TERMS, STORAGE_TERMS, EnergyBalance, energy_balance, energy_summary, thesis_work
from vdesign.hydraulics.load import Load
from vdesign.hydraulics.supply import Supply
from vdesign.hydraulics.valve import Valve
from vdesign.plants import pump_cylinder as pc
from vdesign.plants import valve_cylinder as vc
from vdesign.simulation import SimulationSetup, simulate
from vdesign.study import StudyError, load_study, parse_study
from vdesign.trajectory import Trajectory

STUDIES = sorted((Path(__file__).resolve().parent.parent / "studies").glob("*.toml"))


def _open_loop(plant, params, command: float, duration: float, rate: float = 1000.0):
    """Hold ``command`` from t = 0 (a step reference is the open-loop command)."""
    ctl = OpenLoop(dt=1.0 / rate, limit=plant.input_limit(params))
    traj = Trajectory(kind="step", amplitude=command, duration=duration)
    return simulate(SimulationSetup(plant, params, ctl, traj, control_rate=rate))


def test_zero_loss_pump_shaft_energy_is_the_compression_energy_closed_form():
    # Lossless pump (no drag, friction, seal, leakage) into a blocked piston (1e6 kg, no damping): the shaft
    # energy equals the hydraulic energy int q (P_a - P_b) dt. The pump draws q at B's density and delivers that
    # mass to A (rho = rho_0 exp(p/B)), so with the piston still: rho_b = rho_0 exp(-q t/V_b), P_b = P_0 - B q t/V_b,
    # and rho_a V_a = rho_0 (V_a + V_b (1 - exp(-q t/V_b))), P_a = P_0 + B ln(1 + V_b/V_a (1 - exp(-q t/V_b)))
    # (continuity, thesis eq 4-3 with dV/dt = 0, integrated by hand); the energy by quadrature of that.
    from scipy.integrate import quad

    torque = pc.PumpTorque(speed=1750 * 2 * math.pi / 60)
    p = pc.thesis_params(load=Load(mass=1e6, viscous=0.0), torque=torque, leakage_coefficient=0.0)
    y0, duration = 0.1e-3, 0.1
    res = _open_loop(pc.PUMP_CYLINDER, p, y0, duration)
    assert res.ok
    q, b, va, vb = p.pump_constant * y0, p.bulk_modulus, p.cylinder.volume_a0, p.cylinder.volume_b0

    def dp(t: float) -> float:
        drawn = 1.0 - math.exp(-q * t / vb)
        return b * math.log(1.0 + vb / va * drawn) + b * q * t / vb

    expected = quad(lambda t: q * dp(t), 0.0, duration)[0]
    shaft, hydraulic = res.energy["shaft"].sum(), res.energy["pump_hydraulic"].sum()
    assert shaft == pytest.approx(hydraulic, rel=1e-12)
    # the piston creeps by ~1e-8 m against ~1e-6 m^3 moved: 0.1 % covers it
    assert shaft == pytest.approx(expected, rel=1e-3)
    assert res.energy["pump_drag"].sum() == 0.0 and res.energy["pump_friction"].sum() == 0.0


def test_shaft_power_matches_the_vane_pump_torque():
    # shaft_power_W per sample = speed * VanePump.shaft_torque(offset, Pa - Pb) (thesis eq 5-1). The plant's
    # flow is k_p y, the pump's D(y) w / 2 pi: the cubic term of D(y) is under 0.1 % at 0.7 mm (vane.py).
    study = load_study(STUDIES[0].parent / "prototype.toml")
    study = study.model_copy(update={"trajectory": study.trajectory.model_copy(update={"duration": 2.0})})
    res = simulate(setup_from_study(study))
    pump = vane_pump(study)
    out = res.outputs
    reference = pump.speed * np.asarray(pump.shaft_torque(out["offset"], out["pressure_a"] - out["pressure_b"]))
    frame = res.to_frame()
    assert np.allclose(frame.shaft_power_W, reference, rtol=1e-3, atol=1e-3 * np.max(np.abs(reference)))
    # and the quadrature integrates the same power: trapezoid of the samples within 0.5 %
    trapz = float(np.sum(0.5 * (reference[1:] + reference[:-1]) * np.diff(res.time)))
    assert res.energy["shaft"][:-1].sum() == pytest.approx(trapz, rel=5e-3)


def test_pump_torque_comes_from_the_pump_model():
    pump = vane_pump(parse_study(thesis(), name="t"))
    t = pump_torque(pump)
    for dp in (0.0, 3e5, -7e5, 2e6):
        assert t.drag + t.friction + t.friction_slope * abs(dp) == pytest.approx(float(pump.loss_torque(dp)), rel=1e-12)
    assert t.drag == pytest.approx(float(pump.drag().total), rel=1e-12)


def test_thesis_work_closed_form_for_a_sine():
    # thesis eq 5-3 with absolute values: int m |a| |v| dt = 2 m A^2 w^2 per cycle (int |sin cos| = 2 per cycle)
    m, amp, w = 29.5, 0.005, 2 * math.pi * 1.5
    t = np.linspace(0.0, 2 / 1.5, 40001)
    got = thesis_work(m, -amp * w**2 * np.sin(w * t), amp * w * np.cos(w * t), t)
    assert got == pytest.approx(2 * 2 * m * amp**2 * w**2, rel=1e-6)


def _simulated_studies():
    for path in STUDIES:
        study = load_study(path)
        if study.plant.type not in ("pump-cylinder", "valve-cylinder") or study.pump.type != "vane":
            continue
        yield pytest.param(path, id=path.stem)


@pytest.mark.parametrize("path", list(_simulated_studies()))
def test_balance_closes_and_efficiency_is_physical_on_every_shipped_study(path):
    study = load_study(path)
    try:
        setup = setup_from_study(study)
    except StudyError as exc:  # a study for another command (e.g. design only)
        pytest.skip(str(exc))
    res = simulate(setup)
    if not res.ok:
        pytest.skip(f"{path.stem}: {res.message}")
    bal = energy_balance(res)
    assert set(bal.terms) == set(BALANCE_TERMS)
    assert abs(bal.residual_pct) < 1.0  # the bound: within 1 % of the input energy
    assert bal.energy_in > 0.0
    assert 0.0 <= bal.efficiency_pct <= 100.0
    assert 0.0 <= bal.thesis_efficiency_pct <= 100.0
    summary = energy_summary(res, study)
    assert summary["energy_in_J"] > 0.0 and abs(summary["balance_residual_pct"]) < 1.0
    frame = bal.to_frame()
    assert frame.energy_J.iloc[0] == pytest.approx(frame.energy_J.iloc[1:].sum(), rel=1e-9, abs=1e-12)


def test_summary_carries_energy_and_efficiency():
    study = load_study(STUDIES[0].parent / "smc_1hz.toml")
    res = simulate(setup_from_study(study))
    s = res.summary()
    bal = energy_balance(res, study.simulation.metrics_start)
    assert s.energy_in_J == pytest.approx(bal.energy_in)
    assert s.efficiency_pct == pytest.approx(100 * bal.useful_work / bal.efficiency_input)
    assert s.useful_work_J == pytest.approx(bal.useful_work)
    assert "shaft_power_W" in res.to_frame().columns


def test_valve_throttling_equals_supply_minus_load_power_in_steady_state():
    # Critically lapped valve, equal areas, ideal supply, constant opening u0, viscous load and an opposing
    # force F0: at steady speed the two metering edges in series carry one mass flow, each at its upstream
    # density (rho = rho_0 exp(p/B)): P->A passes a v rho_a/rho_s at supply density, B->T passes a v, with the
    # drops summing to p_s - p_t - p_L, p_L = (b v + F0)/a (Merritt 1967 eq 5-29 with the density of each edge;
    # solved here by bisection). Throttling is the enthalpy drop of that mass, ~ (p_s - p_t) a v - (b v + F0) v.
    from scipy.optimize import brentq

    f0, b = 20.0, 400.0
    supply = Supply(pressure=20e5 + 101325.0)
    load = Load(mass=10.0, viscous=b, force=f0)  # opposing +x
    # B = 1e8 Pa (not the rig's 700 kPa) so that the hydraulic mode settles within the 0.4 s run
    p = vc.thesis_params(load=load, supply=supply, valve=Valve(rated_flow=2 / 60e3), bulk_modulus=1e8)
    u0 = 0.3
    res = _open_loop(vc.VALVE_CYLINDER, p, u0, duration=0.4)
    assert res.ok
    a, rho, head, bulk = p.cylinder.area_a, p.density, supply.pressure - supply.tank_pressure, p.bulk_modulus
    k = p.valve.flow_coefficient * p.valve.max_opening * u0  # q = k sqrt(2 dp/rho) per edge

    def drops(v: float) -> tuple[float, float]:
        out_drop = rho / 2 * (a * v / k) ** 2  # B->T passes a v
        p_a = supply.pressure - (head - (b * v + f0) / a - out_drop)  # P->A takes the rest of the head
        in_flow = a * v * math.exp((p_a - supply.pressure) / bulk)  # at the supply's density
        return head - (b * v + f0) / a - out_drop, rho / 2 * (in_flow / k) ** 2

    v = brentq(lambda v: drops(v)[0] - drops(v)[1], 1e-6, 1.0)
    throttle = head * a * v - (b * v + f0) * v  # to the order dp/B of the edges' density change
    assert float(res.outputs["velocity"][-1]) == pytest.approx(v, rel=1e-3)
    assert float(res.outputs["throttle_power"][-1]) == pytest.approx(throttle, rel=2e-2 * head / bulk + 2e-3)
    # and the supply's energy is supply pressure x flow / efficiency over the last 0.1 s (the ideal supply
    # sweeps at the tank the mass the valve draws at supply pressure: a v rho_a/rho_t, to dp/B)
    last = slice(-100, None)
    e_supply = res.energy["supply_shaft"][last].sum()
    assert e_supply == pytest.approx(head * a * v * 0.1 / supply.pump_efficiency, rel=2 * head / bulk + 2e-3)


def test_no_energy_model_is_an_error():
    study = load_study(STUDIES[0].parent / "pid_linear_1hz.toml")
    res = simulate(setup_from_study(study))
    with pytest.raises(ValueError, match="no energy model"):
        energy_balance(res)
    assert math.isnan(res.summary().energy_in_J)


def test_balance_window_starts_at_a_sample():
    study = load_study(STUDIES[0].parent / "smc_1hz.toml")
    res = simulate(setup_from_study(study))
    full, late = energy_balance(res), energy_balance(res, 2.0)
    assert late.start == pytest.approx(2.0) and late.energy_in < full.energy_in
    assert abs(late.residual_pct) < 1.0
    shifted = replace(res, params=replace(res.params, torque=None))
    assert shifted.params.torque is None  # params travel with the result


# --- efficiency: the energy the load keeps over the energy put in (no more than 100 % on any duty) --------------


@settings(max_examples=200, deadline=None)
@given(
    losses=st.lists(st.floats(0.0, 1e4), min_size=9, max_size=9),
    load=st.tuples(st.floats(0.0, 1e4), st.floats(0.0, 1e4), st.floats(-1e4, 1e4)),
    stored=st.lists(st.floats(-1e4, 1e4), min_size=4, max_size=4),
)
def test_efficiency_is_a_share_of_the_input_for_any_balance(losses, load, stored):
    # Any balance that closes (energy_in = sum of the terms, the module docstring's balance), with every loss
    # term >= 0 and the storage and external terms of either sign, gives an efficiency in [0, 100] %: the
    # useful work plus the losses plus any stored gain is the efficiency's input (independent algebra).
    loss_names = [
        n for n in BALANCE_TERMS if n.endswith("_loss") and n not in ("load_viscous_loss", "load_coulomb_loss")
    ]
    terms = dict(zip(loss_names, losses, strict=True))
    terms |= {"load_viscous_loss": load[0], "load_coulomb_loss": load[1], "external_work": load[2]}
    terms |= dict(zip(STORAGE_TERMS, stored, strict=True))
    assert set(terms) == set(BALANCE_TERMS)
    energy_in = sum(terms.values())
    bal = EnergyBalance("pump-cylinder", 0.0, 1.0, energy_in, 0.0, 0.0, 0.0, terms=terms)
    expected_useful = load[0] + load[1] + max(load[2], 0.0)
    assert bal.useful_work == pytest.approx(expected_useful, abs=1e-9)
    basis = expected_useful + sum(losses) + max(sum(stored), 0.0)
    assert bal.efficiency_input == pytest.approx(basis, rel=1e-9, abs=1e-6)
    if basis > 1e-6:
        assert -1e-9 <= bal.efficiency_pct <= 100.0 + 1e-9


def _efficiency_point(base: str, frequency_ratio: float, amplitude_ratio: float, mass_ratio: float):
    from vdesign.comparison import run_efficiency

    study = load_study(STUDIES[0].parent / f"{base}.toml")
    data = dict(study.raw)
    stroke = study.cylinder.stroke
    duty = study.trajectory.frequency
    mass = study.load.mass
    data["trajectory"] = {**data["trajectory"], "amplitude": amplitude_ratio * stroke / 2}
    data["load"] = {**data["load"], "mass": mass_ratio * mass}
    data["efficiency"] = {"frequencies": [frequency_ratio * duty], "cycles": 1}
    return run_efficiency(parse_study(data, name="prop")).points[0]


@settings(max_examples=8, deadline=None)
@given(
    base=st.sampled_from(["eha_single_rod", "eha_charged"]),
    frequency_ratio=st.floats(0.3, 2.5),
    amplitude_ratio=st.floats(0.02, 0.8),
    mass_ratio=st.floats(0.05, 5.0),
)
def test_efficiency_of_both_loops_is_within_0_and_100_pct_on_any_duty(
    base, frequency_ratio, amplitude_ratio, mass_ratio
):
    # Two circuits unlike the thesis rig (single-rod POCV and double-rod charge-pumped), sines from 0.3 to 2.5 x
    # the duty frequency, 2-80 % of the half stroke, 0.05-5 x the load mass: whether or not the loop tracks, the
    # efficiency of each completed run is a share of its input, and the balance closes to 1e-6 of the input.
    point = _efficiency_point(base, frequency_ratio, amplitude_ratio, mass_ratio)
    for bal in (point.pump, point.valve):
        if bal is None:  # a run that did not complete has no energy to bound
            continue
        assert abs(bal.residual) <= 1e-6 * abs(bal.energy_in), (bal.system, bal.residual, bal.energy_in)
        assert 0.0 <= bal.efficiency_pct <= 100.0, (bal.system, bal.efficiency_pct)


def test_inertial_duty_that_broke_the_old_efficiency_is_now_bounded():
    # eha_single_rod at 1.5 Hz (the old definition gave pump_efficiency_pct = 146 %): the positive rod work exceeds the
    # input because it counts the kinetic energy the pump takes back; the useful work is the load's dissipation,
    # which for x = A sin(w t) is pi b A^2 w per cycle (viscous) + 4 F_c A per cycle (Coulomb, tanh ~ sign), the
    # closed form, within the loop's amplitude error.
    point = _efficiency_point("eha_single_rod", 1.5, 0.3, 1.0)
    assert point.pump is not None and point.valve is not None
    assert point.pump.work_out > point.pump.energy_in  # the old numerator: > 100 %
    amp, w = 0.3 * 0.1, 2 * math.pi * 1.5
    closed = math.pi * 1500.0 * amp**2 * w + 4 * 30.0 * amp
    for bal, err in ((point.pump, point.pump_tracking), (point.valve, point.valve_tracking)):
        assert 0.0 < bal.efficiency_pct < 100.0
        assert bal.useful_work == pytest.approx(closed, rel=0.05 + 4 * err.rms_error_pct / 100), bal.system
    assert point.pump.regenerated > 0.0 and point.valve.regenerated == 0.0
