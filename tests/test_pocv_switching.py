"""A single rod on pilot-operated checks: the charge at which one chamber carries the load over the whole duty.

Expected values come from the poppet's force balance (:func:`vdesign.hydraulics.check_valve.pilot_check_flow`
evaluated at the chambers' static pressures of :func:`vdesign.actuator.holding_pressures`), independent of the
rule's closed form in :func:`vdesign.hydraulics.circuit.switching_free_low_side`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vdesign.actuator import holding_pressures
from vdesign.hydraulics.check_valve import CheckValve, opening
from vdesign.hydraulics.circuit import CircuitSpec, required_charge_pressure, switching_free_low_side
from vdesign.hydraulics.cylinder import AMBIENT_PRESSURE


def _pilot_open(valve: CheckValve, p_s: float, p_line: float, p_pilot: float) -> float:
    """Opening of the POCV between the accumulator and a line, piloted by the other line (its force balance)."""
    drive = (p_s - p_line) + valve.pilot_ratio * max(p_pilot - p_s, 0.0)
    return float(opening(valve, drive))


def _low_side_open(valve: CheckValve, charge: float, a_a: float, a_b: float, force: float) -> float:
    """How far the low side's POCV is open while the chambers hold ``force`` at rest with the low side at ``charge``."""
    pa, pb = holding_pressures(force, a_a, a_b, charge, charged=True)
    if pa >= pb:  # the cap side carries: B's valve, piloted by A, must stay open
        return _pilot_open(valve, charge, pb, pa)
    return _pilot_open(valve, charge, pa, pb)


@settings(max_examples=40, deadline=None)
@given(
    bore=st.floats(0.025, 0.1),
    rod_ratio=st.floats(0.3, 0.7),
    low=st.floats(-2000.0, 500.0),
    span=st.floats(100.0, 5000.0),
    ratio=st.floats(2.0, 8.0),
)
def test_the_low_side_valve_stays_open_over_the_duty_at_the_rule_charge(bore, rod_ratio, low, span, ratio):
    # a duty whose force runs over [low, low + span]: at the rule's low-side pressure the loaded chamber pilots the
    # other line's valve fully open at every force of the duty (no switching), whichever side the rule picks
    valve = CheckValve(0.5e5, 1e-9, 1e4, pilot_ratio=ratio)
    a_a = math.pi / 4 * bore**2
    a_b = a_a - math.pi / 4 * (rod_ratio * bore) ** 2
    p_low = float(switching_free_low_side(valve, a_a, a_b, 1.1e5, low, low + span))
    assert p_low >= 1.1e5
    forces = np.linspace(low, low + span, 201)
    sides = set()
    for force in forces:
        pa, pb = holding_pressures(float(force), a_a, a_b, p_low, charged=True)
        sides.add(pa > pb)
        assert _low_side_open(valve, p_low, a_a, a_b, float(force)) == pytest.approx(1.0, abs=1e-9), force
    assert len(sides) == 1  # one chamber carries the load throughout


def test_a_reversing_load_closes_the_valve_below_the_rule_charge():
    # the spring actuator's duty on 32/18 mm: -60 N .. 660 N (300 N preload +- the sine's 330 N, 30 N Coulomb).
    # At the cavitation rule's 1.1 bar the load changes sides; 2 % below the rule's charge the valve of the low
    # side closes at the largest force, at the rule's charge it stays open
    valve = CheckValve(0.5e5, 1e-9, 1e4, pilot_ratio=3.0)
    a_a = math.pi / 4 * 0.032**2
    a_b = a_a - math.pi / 4 * 0.018**2
    p_low = float(switching_free_low_side(valve, a_a, a_b, 1.1e5, -60.0, 660.0))
    # annulus loaded at the largest force with the pilot's hold (p_crack + p_open)/phi = 0.2 bar: closed form
    assert p_low == pytest.approx(AMBIENT_PRESSURE + (660.0 + a_b * 0.2e5) / (a_a - a_b), rel=1e-12)
    pa, pb = holding_pressures(-60.0, a_a, a_b, 1.1e5, charged=True)
    qa, qb = holding_pressures(660.0, a_a, a_b, 1.1e5, charged=True)
    assert pb > pa and qa > qb  # at 1.1 bar the two ends of the duty load opposite chambers
    assert _low_side_open(valve, p_low, a_a, a_b, 660.0) == pytest.approx(1.0)
    assert _low_side_open(valve, 0.98 * p_low, a_a, a_b, 660.0) < 1.0


def test_a_load_on_one_side_keeps_the_cavitation_charge():
    # a lift: the cap side carries 3.5-4.3 kN on 50/28 mm; the rule leaves the low side at vapour + margin
    valve = CheckValve(0.5e5, 1e-9, 1e4, pilot_ratio=3.0)
    a_a = math.pi / 4 * 0.05**2
    a_b = a_a - math.pi / 4 * 0.028**2
    assert float(switching_free_low_side(valve, a_a, a_b, 1.1e5, 3500.0, 4300.0)) == 1.1e5
    # a pull on the annulus throughout (-3.4 .. -2.6 kN) too
    assert float(switching_free_low_side(valve, a_a, a_b, 1.1e5, -3400.0, -2600.0)) == 1.1e5


def test_the_charge_rule_raises_the_low_side_to_the_switching_free_pressure():
    # required_charge_pressure with the duty's force range: its low side floor is the switching-free pressure, so
    # the charge is that floor plus the same valve drop and accumulator swing as without (their ratio to the
    # floor is the same: p_c = (p_floor + drop) ((V_c + dV)/V_c)^n)
    spec = CircuitSpec(kind="single-rod-pocv", cracking_pressure=0.5e5, flow_coefficient=3e-9)
    a_a = math.pi / 4 * 0.032**2
    a_b = a_a - math.pi / 4 * 0.018**2
    common = dict(vapour_pressure=1e4, margin=1e5, area_a=a_a, area_b=a_b, side_volume=5e-5, amplitude=0.01,
                  peak_push=660.0, peak_pull=60.0, peak_velocity=0.19, bulk_modulus=9e8, stroke=0.1)  # fmt: skip
    plain = float(required_charge_pressure(spec, **common))
    ruled = float(required_charge_pressure(spec, **common, force_range=(-60.0, 660.0)))
    valve = spec.valve(1.0)
    floor = float(switching_free_low_side(valve, a_a, a_b, 1.1e5, -60.0, 660.0))
    q = (a_a - a_b) * 0.19 + 5e-5 / 9e8 * (660.0 / a_a) * 19.0
    drop = 0.5e5 + valve.opening_band + q / 3e-9
    assert ruled / plain == pytest.approx((floor + drop) / (1.1e5 + drop), rel=1e-12)


# ------------------------------------------------------------------------------------ the side that carries the load
def _single_rod(force: str, extra: dict | None = None):
    from rig import thesis

    from vdesign.sizing.requirements import requirements_from_study
    from vdesign.study import parse_study

    data = {
        "cylinder": {"type": "single-rod", "bore": "40 mm", "rod": "25 mm", "stroke": "200 mm"},
        "circuit": {"type": "single-rod-pocv"},
        "fluid": {"preset": "iso-vg-46", "effective_bulk_modulus": "1 GPa"},
        "load": {"mass": "100 kg", "viscous": "1000 N*s/m", "coulomb": "50 N", "force": force},
        "requirements": {"amplitude": "15 mm", "frequency": "0.8 Hz", "max_pressure": "80 bar"},
    }
    return requirements_from_study(parse_study(thesis(data | (extra or {}))))


@pytest.mark.parametrize(
    ("force", "charge", "side"),
    [("-3 kN", None, "annulus"), ("3 kN", None, "cap"), ("0 N", None, "annulus"), ("0 N", "2 bar", "both")],
)
def test_flow_and_stiffness_are_the_loaded_sides(force, charge, side):
    # a 40/25 mm single rod, 100 kg, 15 mm at 0.8 Hz: a 3 kN pull (the annulus carries it throughout), a 3 kN
    # lift (the cap side does), no constant force (the sine changes sides: the design's charge puts the load on
    # the annulus throughout) and the same on a 2 bar charge the study fixes (the load takes turns). By hand: the
    # pump carries the loaded side's a A w (the cap side's when the load changes sides), and the hydraulic spring
    # is that side's B A^2 / V, V = dead + port + half the pump + A s/2 (Merritt 1967 eq 6-45 with one side
    # compressed; the smaller of the two sides when both take turns)
    from vdesign.sizing.problem import DesignPoint, Params, constraint_registry

    extra = None if charge is None else {"circuit": {"type": "single-rod-pocv", "charge_pressure": charge}}
    req = _single_rod(force, extra)
    d = DesignPoint(0.02, 0.018, 0.002, 0.02, 0.001, 0.04)
    by_name = {c.name: c for c in constraint_registry(req)}
    a_a = math.pi / 4 * 0.04**2
    a_b = a_a - math.pi / 4 * 0.025**2
    shared = req.dead_volume + req.port_volume + 0.5 * math.pi * (d.R**2 - d.r**2) * d.L
    v_a, v_b = shared + a_a * 0.1, shared + a_b * 0.1
    k_a, k_b = a_a**2 / v_a, a_b**2 / v_b
    area, k = {"annulus": (a_b, k_b), "cap": (a_a, k_a), "both": (a_a, min(k_a, k_b))}[side]
    w = 2 * math.pi * 0.8
    params = Params.of(req)
    assert float(by_name["net_flow"].limit_value(d, params, 4)) == pytest.approx(
        (1 + req.flow_margin) * 0.015 * area * w, rel=1e-12
    )
    f_h = math.sqrt(1e9 * k / 100.0) / (2 * math.pi)
    assert float(by_name["natural_frequency"].value(d, params, 4)) == pytest.approx(f_h, rel=1e-12)


def test_a_charged_closed_circuit_rings_on_both_chambers():
    # closed-charged: the replenishing checks pass make-up flow only when the low side falls below the supply, so
    # about the running point both chambers are springs: w_h = sqrt(B a^2 (1/V_a + 1/V_b) / m) (Merritt 1967
    # eq 6-45), V = dead + port + half the pump + a s/2 on a 40/22 mm double rod, 80 kg
    from rig import thesis

    from vdesign.sizing.problem import DesignPoint, Params, constraint_registry
    from vdesign.sizing.requirements import requirements_from_study
    from vdesign.study import parse_study

    data = {
        "cylinder": {"bore": "40 mm", "rod": "22 mm", "stroke": "200 mm"},
        "circuit": {"type": "closed-charged", "charge_pressure": "5 bar"},
        "fluid": {"preset": "iso-vg-46", "effective_bulk_modulus": "1 GPa"},
        "load": {"mass": "80 kg", "viscous": "1200 N*s/m"},
        "requirements": {"amplitude": "25 mm", "frequency": "1 Hz", "max_pressure": "40 bar"},
    }
    req = requirements_from_study(parse_study(thesis(data)))
    d = DesignPoint(0.02, 0.018, 0.002, 0.02, 0.001, 0.04)
    a = math.pi / 4 * (0.04**2 - 0.022**2)
    v = req.dead_volume + req.port_volume + 0.5 * math.pi * (d.R**2 - d.r**2) * d.L + a * 0.1
    f_h = math.sqrt(1e9 * a**2 * (2.0 / v) / 80.0) / (2 * math.pi)
    c = {k.name: k for k in constraint_registry(req)}["natural_frequency"]
    assert float(c.value(d, Params.of(req), 4)) == pytest.approx(f_h, rel=1e-12)


def test_design_best_states_the_valves_and_the_charge_it_chose():
    # the spring actuator of the matrix (32/18 mm, 300 N preload + 40 kN/m, 10 mm at 3 Hz): design_best.toml
    # carries the POCVs' flow coefficient, a A_a 2 pi f over the 1 bar sizing drop, so a run on another trajectory
    # (a ring-down, a step) keeps the valves; its charge keeps the annulus loaded over the duty
    import tomllib
    from pathlib import Path

    from vdesign.sizing import run_design
    from vdesign.sizing.verify import best_study_text
    from vdesign.study import load_study, parse_study

    study = load_study(Path(__file__).parent / "data" / "actuators" / "spring_eha_3hz.toml")
    result = run_design(study)
    text = best_study_text(result, study)
    chosen = parse_study(tomllib.loads(text))
    a_a = math.pi / 4 * 0.032**2
    assert chosen.circuit.flow_coefficient == pytest.approx(0.01 * a_a * 2 * math.pi * 3.0 / 1e5, rel=1e-12)
    a_b = a_a - math.pi / 4 * 0.018**2
    # the duty's largest force is at least 300 N + 10 mm sqrt((k - m w^2)^2 + (b w)^2) + 30 N Coulomb (the
    # sine's quasi-static peak), held on the annulus with the pilot's 0.2 bar
    w = 2 * math.pi * 3.0
    high = 300.0 + 0.01 * math.hypot(40e3 - 30.0 * w**2, 800.0 * w) + 30.0
    assert chosen.circuit.charge_pressure >= AMBIENT_PRESSURE + (high + a_b * 0.2e5) / (a_a - a_b)
