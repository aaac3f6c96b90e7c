"""Circuits: valves and accumulator as components, the plant and its energy balance on every circuit,
sizing on the cap side and the annulus, the charge pressure as a design output, valves that switch in a run.

Expected values come from closed forms written out in the tests (area ratio, gas law, the fluid-conservation
rule of the closed circuit, the check valve's drop), never from the code's own output.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rig import thesis

from vdesign.assemble import setup_from_study
from vdesign.energy import energy_balance
from vdesign.hydraulics.accumulator import Accumulator, gas_energy, gas_pressure
from vdesign.hydraulics.check_valve import CheckValve, check_valve_flow, opening, pilot_check_flow
from vdesign.hydraulics.circuit import GAS_RELEASE_MARGIN, CircuitSpec, required_charge_pressure
from vdesign.simulation import simulate
from vdesign.sizing.problem import DesignPoint, Params, constraint_registry, required_charge
from vdesign.sizing.requirements import requirements_from_study
from vdesign.study import StudyError, load_study, parse_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"


# ------------------------------------------------------------------------------------------------ components
@given(
    crack=st.floats(0.1e5, 3e5),
    band=st.floats(1e3, 5e4),
    k=st.floats(1e-11, 1e-8),
    dp=st.floats(-20e5, 20e5),
)
def test_check_valve_is_closed_below_cracking_and_linear_when_open(crack, band, k, dp):
    v = CheckValve(crack, k, band)
    q = float(check_valve_flow(v, 5e5 + dp, 5e5))
    if dp <= crack:
        assert abs(q) <= 1e-20  # closed (the smoothstep's argument rounds to a few ulp above 0 at dp = crack)
    elif dp >= crack + band:
        assert q == pytest.approx(k * dp, rel=1e-12)  # fully open: Q = K dp
    else:
        assert 0.0 <= q <= k * dp
    assert q * dp >= 0.0  # the valve only dissipates


@pytest.mark.parametrize("crack,band", [(0.5e5, 1e4), (2e5, 4e4), (0.0, 1e3)])
def test_valve_opening_is_c1(crack, band):
    v = CheckValve(crack, 1e-9, band)
    h = 1e-6 * band
    for joint in (crack, crack + band):
        left = (float(opening(v, joint)) - float(opening(v, joint - h))) / h
        right = (float(opening(v, joint + h)) - float(opening(v, joint))) / h
        assert abs(left - right) < 1e-4 / band  # smoothstep: slope 0 at both joints


def test_pilot_opens_the_valve_against_the_flow_direction():
    # POCV with pilot ratio 3, 0.5 bar cracking: a chamber 2 bar above the accumulator stays sealed until the
    # pilot exceeds p_acc + (2 bar + 0.5 bar)/3 + band/3; then 2 bar drive K x 2 bar back to the accumulator
    k, crack, band, phi = 2e-9, 0.5e5, 1e4, 3.0
    v = CheckValve(crack, k, band, pilot_ratio=phi)
    p_acc, p_ch = 5e5, 7e5
    assert abs(float(pilot_check_flow(v, p_acc, p_ch, p_acc))) == 0.0
    opening_pilot = p_acc + (p_ch - p_acc + crack + band) / phi + band  # past the C1 ramp knee as well
    q = float(pilot_check_flow(v, p_acc, p_ch, opening_pilot + 1e4))
    assert q == pytest.approx(-k * (p_ch - p_acc), rel=1e-12)
    # a pilot below the accumulator does not pull the poppet shut against free flow
    assert float(pilot_check_flow(v, p_acc, p_acc - 3e5, 0.0)) == pytest.approx(k * 3e5, rel=1e-12)


@given(v0=st.floats(1e-4, 1e-2), p0=st.floats(2e5, 50e5), n=st.floats(1.0, 1.4), ratio=st.floats(0.3, 0.99))
def test_accumulator_gas_law_and_energy(v0, p0, n, ratio):
    acc = Accumulator(v0, p0, n)
    vg = ratio * v0
    assert float(gas_pressure(acc, vg)) == pytest.approx(p0 * ratio ** (-n), rel=1e-12)  # p V^n = const
    # stored energy = int_{V_g}^{V_0} p dV, by a trapezoid on 20001 points
    vv = np.linspace(vg, v0, 20001)
    assert float(gas_energy(acc, vg)) == pytest.approx(float(np.trapezoid(gas_pressure(acc, vv), vv)), rel=1e-6)


# ------------------------------------------------------------------------------------------------ sizing
SINGLE = {
    "cylinder": {"type": "single-rod"},
    "circuit": {"type": "single-rod-pocv", "charge_pressure": "6 bar"},
}


@settings(deadline=None, max_examples=15)
@given(bore=st.floats(0.02, 0.08), ratio=st.floats(0.2, 0.8), amp=st.floats(2e-3, 20e-3), f=st.floats(0.5, 5.0))
def test_single_rod_flow_demand_exceeds_double_rod_by_the_area_ratio(bore, ratio, amp, f):
    rod = ratio * bore
    rq = {"bore": f"{bore} m", "rod": f"{rod} m", "amplitude": f"{amp} m", "frequency": f"{f} Hz"}
    lift = {"force": "5 kN"}  # the cap side carries the load throughout (above the 6 bar charge's (p_c - p_atm) A_r)
    double = requirements_from_study(parse_study(thesis({"requirements": rq, "load": lift})))
    single = requirements_from_study(parse_study(thesis({**SINGLE, "requirements": rq, "load": lift})))
    point = DesignPoint(0.017, 0.016, 0.0033, 0.016, 0.0007, bore)

    def limit(req, name):
        c = {k.name: k for k in constraint_registry(req)}[name]
        return float(c.limit_value(point, Params.of(req), 4))

    # extending, the cap side takes D^2 / (D^2 - d^2) times the annulus flow the double-rod sizing used
    assert limit(single, "net_flow") / limit(double, "net_flow") == pytest.approx(bore**2 / (bore**2 - rod**2))
    # retracting, the annulus: (1 + margin) a pi/4 (D^2 - d^2) 2 pi f
    annulus = (1.0 + single.flow_margin) * amp * math.pi / 4 * (bore**2 - rod**2) * 2 * math.pi * f
    assert limit(single, "net_flow_retract") == pytest.approx(annulus)
    assert "net_flow_retract" not in {c.name for c in constraint_registry(double)}


def _side_volume(req, d):
    """Mean side volume at mid-stroke, by hand: dead + port + half the pump annulus pi (R^2 - r^2) L + A s/2."""
    a_a = math.pi / 4 * (d.bore**2 if req.single_rod else d.bore**2 - req.rod**2)
    a_b = math.pi / 4 * (d.bore**2 - req.rod**2)
    shared = req.dead_volume + req.port_volume + 0.5 * math.pi * (d.R**2 - d.r**2) * d.L
    return shared + 0.5 * (a_a + a_b) * req.stroke / 2, a_a, a_b


@pytest.mark.parametrize("mass,amp,f", [(10.0, 4e-3, 5.0), (80.0, 15e-3, 1.2), (300.0, 30e-3, 0.5)])
def test_closed_circuit_charge_constraint_by_hand(mass, amp, f):
    # fluid is conserved in a closed circuit: V_a dp_a + V_b dp_b = 0, so the low side falls by
    # dp (V + A a)/(2 V) with the loaded side at its largest; p_c >= p_v + 1 bar + that
    study = parse_study(
        thesis(
            {
                "fluid": {"preset": "iso-vg-46", "effective_bulk_modulus": "1 GPa"},
                "cylinder": {"bore": "40 mm", "rod": "20 mm", "stroke": "200 mm", "precharge": "4 bar"},
                "load": {"mass": f"{mass} kg", "viscous": "500 N*s/m"},
                "requirements": {"amplitude": f"{amp} m", "frequency": f"{f} Hz"},
            }
        )
    )
    req = requirements_from_study(study)
    d = DesignPoint(0.02, 0.018, 0.002, 0.02, 0.001, 0.04)
    w = 2 * math.pi * f
    force = amp * math.hypot(mass * w**2, 500.0 * w)  # |m x'' + b x'| peak of the sine, no spring or Coulomb
    side, a_a, _ = _side_volume(req, d)
    hand = 1.0e4 + GAS_RELEASE_MARGIN + force / a_a * (side + a_a * amp) / (2 * side)  # ISO VG 46: p_v = 0.1 bar
    assert float(required_charge(req, d, Params.of(req))) == pytest.approx(hand, rel=1e-9)
    c = {k.name: k for k in constraint_registry(req)}["charge_pressure"]
    assert float(c.value(d, Params.of(req), 4)) == pytest.approx(4e5)  # the study's precharge


def test_single_rod_charge_by_hand():
    # extending, the rod side draws (A_a - A_b) v from the accumulator through the check direction:
    # p_c (V_c / (V_c + dV))^n - (p_crack + p_open + Q/K) >= p_v + margin; default V_c = 10 (A_a - A_b) s
    spec = CircuitSpec(kind="single-rod-pocv", cracking_pressure=0.4e5, flow_coefficient=3e-9)
    a_a, a_b, s, amp, v = 1.2566e-3, 0.7658e-3, 0.2, 0.03, 0.19
    side, bulk = 1.3e-4, 8e8
    dp_peak = 400.0 / a_b
    omega = v / amp
    compression = side / bulk * dp_peak * omega
    q = (a_a - a_b) * v + compression
    band = max(0.2 * 0.4e5, 1e3)
    drop = 0.4e5 + band + q / 3e-9
    gas = 10 * (a_a - a_b) * s
    exchange = (a_a - a_b) * amp + compression / omega
    hand = (1e4 + 1e5 + drop) * ((gas + exchange) / gas) ** 1.4
    got = required_charge_pressure(spec, vapour_pressure=1e4, margin=1e5, area_a=a_a, area_b=a_b, side_volume=side,
                                   amplitude=amp, peak_push=400.0, peak_pull=400.0, peak_velocity=v,
                                   bulk_modulus=bulk, stroke=s)  # fmt: skip
    assert float(got) == pytest.approx(hand, rel=1e-12)


@pytest.mark.parametrize("volume", [None, 0.5e-3])
def test_a_stated_precharge_keeps_the_charge_above_it(volume):
    # an accumulator holds fluid only above its precharge; by the 0.9 sizing rule (HYDAC, Parker) the least
    # charge is precharge / 0.9 when that is above what the duty needs (here 3 bar against a duty of ~1.6 bar)
    spec = CircuitSpec(kind="closed-charged", supply="accumulator", cracking_pressure=0.3e5,
                       accumulator_volume=volume, accumulator_precharge=3e5)  # fmt: skip
    got = required_charge_pressure(spec, vapour_pressure=1e3, margin=1e5, area_a=5e-4, area_b=5e-4, side_volume=5e-5,
                                   amplitude=0.01, peak_push=200.0, peak_pull=200.0, peak_velocity=0.06,
                                   bulk_modulus=1e9, stroke=0.1)  # fmt: skip
    assert float(got) == pytest.approx(3e5 / 0.9, rel=1e-12)
    free = required_charge_pressure(replace(spec, accumulator_precharge=None), vapour_pressure=1e3, margin=1e5,
                                    area_a=5e-4, area_b=5e-4, side_volume=5e-5, amplitude=0.01, peak_push=200.0,
                                    peak_pull=200.0, peak_velocity=0.06, bulk_modulus=1e9, stroke=0.1)  # fmt: skip
    assert float(free) < 3e5 / 0.9  # the duty alone needs less: the precharge decides


# ------------------------------------------------------------------------------------------------ plant
def _short(study, seconds):
    setup = setup_from_study(study)
    return replace(setup, trajectory=replace(setup.trajectory, duration=seconds))


CIRCUIT_CASES = {
    "closed": {"cylinder": {"precharge": "6 bar"}},
    "closed-charged-pump": {"circuit": {"type": "closed-charged", "charge_pressure": "3 bar"}},
    "closed-charged-accumulator": {
        "circuit": {"type": "closed-charged", "charge_pressure": "3 bar", "supply": "accumulator"}
    },
    "single-rod-pocv": {
        "cylinder": {"type": "single-rod", "rod": "10 mm"},
        "circuit": {"type": "single-rod-pocv", "charge_pressure": "4 bar"},
    },
}


@pytest.mark.parametrize("case", list(CIRCUIT_CASES))
def test_energy_balance_on_every_circuit(case):
    # a 25 mm bore of our own (not the thesis cylinder) on ISO VG 32, 12 kg, 15 mm at 1.5 Hz
    base = {
        "fluid": {"preset": "iso-vg-32", "effective_bulk_modulus": "300 MPa"},
        "cylinder": {"bore": "25 mm", "stroke": "100 mm", "dead_volume_a": "4 cm^3", "dead_volume_b": "4 cm^3"},
        "pump": {
            "stator_radius": "20 mm",
            "rotor_radius": "18.5 mm",
            "max_offset": "1.2 mm",
            "speed": "1500 rpm",
            "vane_width": "3.3 mm",
            "depth": "16 mm",
            "vane_count": 4,
            "rated_pressure": "20 bar",
        },  # Table I vanes, depth and count
        "load": {"mass": "12 kg", "viscous": "300 N*s/m"},
        "controller": {"type": "smc", "lambda": "30 rad/s", "gain": "2000 m/s^3", "boundary_layer": "5000 m/s^2"},
        "trajectory": {"amplitude": "15 mm", "frequency": "1.5 Hz", "duration": "1.5 s"},
    }
    data = {k: dict(v) for k, v in base.items()}
    for section, values in CIRCUIT_CASES[case].items():
        data[section] = {**data.get(section, {}), **values}
    result = simulate(_short(parse_study(data, name=case), 1.5))
    assert result.ok, result.message
    bal = energy_balance(result)
    assert bal.energy_in > 0.0
    assert abs(bal.residual) < 1e-6 * bal.energy_in  # the balance closes: residual below 1e-6 of the input energy
    if case != "closed":
        assert bal.terms["check_valve_loss"] >= 0.0
    if "accumulator" in case or case == "single-rod-pocv":
        assert "accumulator" in result.energy


def test_pocv_valves_open_and_close_every_stroke():
    # the single-rod study: extending, POCV B refills the rod side; retracting, POCV A returns the cap excess
    # (Rahmfeld and Ivantysynova 2006). 30 mm at 1 Hz for 4 s: each valve opens at least once per cycle
    setup = _short(load_study(STUDIES / "eha_single_rod.toml"), 4.0)
    result = simulate(setup)
    assert result.ok, result.message
    counts = {}
    for name in ("valve_flow_a", "valve_flow_b"):
        q = np.abs(result.outputs[name])
        is_open = q > 0.02 * np.max(q)
        counts[name] = int(np.sum(is_open[1:] & ~is_open[:-1]))
    assert counts["valve_flow_a"] >= 4 and counts["valve_flow_b"] >= 4, counts
    # the accumulator exchanges the area difference: from mid-stroke to the top of the sine it gives about
    # (A_a - A_b) x 30 mm (plus compression), so its gas volume swings by at least that
    gas = result.states[:, result.state_names.index("gas_volume")]
    a_diff = setup.params.cylinder.area_a - setup.params.cylinder.area_b
    assert np.ptp(gas) >= 0.9 * a_diff * 0.03 * 2


# ------------------------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "data,key",
    [
        # [circuit] type left out follows the cylinder (single-rod-pocv), which needs its charge
        ({"cylinder": {"type": "single-rod", "rod": "8 mm"}}, "circuit.charge_pressure"),
        ({"cylinder": {"type": "single-rod", "rod": "8 mm"}, "circuit": {"type": "closed"}}, "circuit.type"),
        ({"cylinder": {"type": "single-rod", "rod": "8 mm"}, "circuit": {"type": "closed-charged"}}, "circuit.type"),
        ({"circuit": {"type": "closed-charged"}}, "circuit.charge_pressure"),
        ({"circuit": {"type": "single-rod-pocv"}}, "circuit.charge_pressure"),
        (
            {"circuit": {"type": "closed-charged", "charge_pressure": "3 bar", "accumulator_precharge": "4 bar"}},
            "circuit",
        ),
        ({"circuit": {"type": "closed-charged", "charge_pressure": "50"}}, "circuit.charge_pressure"),
        ({"circuit": {"charge_pressure": "3 bar"}, "cylinder": {"precharge": "5 bar"}}, "circuit.charge_pressure"),
    ],
)
def test_bad_circuits_are_one_line_errors_naming_the_key(data, key):
    with pytest.raises(StudyError) as exc:
        setup_from_study(parse_study(thesis(data), name="bad"))
    text = str(exc.value)
    assert text.startswith(key) and "\n" not in text


# ------------------------------------------------------------------------------------------------ design
def test_design_of_a_single_rod_actuator_covers_the_cap_side_and_verifies():
    """vdesign design on the single-rod study: the pump's flow at full offset, by the thesis eq 2-7 closed form
    ``Q = 4 pi R x L w`` corrected for the vanes (:func:`vdesign.pumps.vane.flow`), covers the cap-side demand
    ``a A_cap 2 pi f`` extending (and so the annulus retracting), and the closed loop with the POCV circuit in the
    plant passes verification."""
    from vdesign.pumps.vane import flow
    from vdesign.sizing import run_design, run_verification

    study = load_study(STUDIES / "eha_single_rod.toml")
    result = run_design(study)
    best = result.best
    assert best.point is not None
    req = result.requirements
    cap = math.pi / 4 * 0.04**2  # 40 mm bore, no rod on the cap side
    demand = 0.03 * cap * 2 * math.pi * 1.0  # 30 mm at 1 Hz
    p = best.point
    q_max = float(flow(p.x_max, p.R, p.r, p.W, p.L, best.count, req.speed))
    assert q_max >= (1.0 + req.flow_margin) * demand
    # a sizing on the annulus (the old rule) would have fallen short by the area ratio 1.64
    assert q_max >= 1.5 * (1.0 + req.flow_margin) * 0.03 * math.pi / 4 * (0.04**2 - 0.025**2) * 2 * math.pi
    verification = run_verification(result, study)
    assert verification.passed, verification.failure_reason()


def test_charge_pressure_is_a_design_output_when_the_study_leaves_it_out():
    """A closed circuit with no precharge given: design_best.toml carries the least charge the duty needs,
    rounded up to 0.01 bar, as both [circuit] charge_pressure and [cylinder] precharge, and `vdesign check` of it
    meets the charge_pressure constraint (computed by hand as in test_closed_circuit_charge_constraint_by_hand)."""
    import tomllib

    from vdesign.sizing import run_design
    from vdesign.sizing.check import run_check
    from vdesign.sizing.problem import chamber_volume
    from vdesign.sizing.verify import best_study_text
    from vdesign.study import read_study_data

    data = read_study_data(STUDIES / "prototype_design.toml")
    data["cylinder"].pop("precharge")
    data["design"] = {**data.get("design", {}), "vane_counts": [4, 4]}
    study = parse_study(data, name="no_charge")
    result = run_design(study)
    req, p = result.requirements, result.best.point
    assert req.circuit.charge_pressure is None and p is not None
    w = 2 * math.pi * req.frequency
    force = req.amplitude * math.hypot(req.mass * w**2, req.viscous * w)
    side = float(chamber_volume(req, p))
    area = math.pi / 4 * float(p.bore) ** 2  # no rod
    hand = req.vapour_pressure + GAS_RELEASE_MARGIN + force / area * (side + area * req.amplitude) / (2 * side)
    text = best_study_text(result, study)
    best = tomllib.loads(text)
    written = float(best["circuit"]["charge_pressure"].split()[0]) * 1e5
    assert written == pytest.approx(math.ceil(hand / 1e3) * 1e3, abs=1.0)
    assert best["cylinder"]["precharge"] == best["circuit"]["charge_pressure"]
    checked = run_check(parse_study(best, name="best"))
    row = {r.constraint: r for r in checked.rows}["charge_pressure"]
    assert row.ok and row.limit == pytest.approx(hand * 1e-5, rel=1e-6)


def test_cavitation_diagnosis_names_a_charge_that_removes_the_cavitation():
    """The thesis rig at 2 Hz, 15 mm, charged to only 1.05 bar: chamber A cavitates; the diagnosis computes the
    least charge for the run's own duty, and the same run at that charge keeps both chambers above vapour
    pressure plus the 1 bar margin (the rule the charge was computed for)."""
    from vdesign.cavitation import diagnose
    from vdesign.study import read_study_data

    def run(charge: str):
        data = read_study_data(STUDIES / "smc_2hz.toml")
        data["cylinder"]["precharge"] = charge
        data["trajectory"] |= {"amplitude": "15 mm", "duration": "2.5 s"}
        return simulate(setup_from_study(parse_study(data, name="low_charge")))

    low = run("1.05 bar")
    report = diagnose(low)
    assert report.cavitated and "raise [circuit] charge_pressure to at least" in report.message()
    need = float(report.message().split("at least ")[1].split(" bar")[0])
    assert need * 1e5 >= report.required_charge > 1.05e5
    fixed = run(f"{need} bar")
    assert not diagnose(fixed).cavitated
    lowest = min(np.min(fixed.outputs["pressure_a"]), np.min(fixed.outputs["pressure_b"]))
    assert lowest >= fixed.params.vapour_pressure + GAS_RELEASE_MARGIN


def test_divergence_names_the_state_nearest_its_physical_range():
    """When every state turns NaN in one control period, the message names the state that was nearest its
    physical range before it, in units of its scale: here the gas volume, 0.02 scales above its bound of 0,
    against a position 10 mm inside a 79 mm bound and pressures far from theirs."""
    from vdesign.plants.pump_cylinder import thesis_params
    from vdesign.simulation import _nearest_bound, physical_bounds

    names = ("position", "velocity", "pressure_a", "pressure_b", "gas_volume")
    bounds = physical_bounds(names, thesis_params())
    assert tuple(bounds[4]) == (0.0, np.inf)
    scale = np.array([0.01, 0.1, 5e5, 5e5, 1e-6])
    x = np.array([float(bounds[0, 1]) - 0.01, 0.0, 5e5, 5e5, 0.02e-6])
    assert _nearest_bound(x, bounds, scale) == 4
    x[4] = 5e-6  # the gas volume far from 0: the position (one scale from its bound) is now the nearest
    assert _nearest_bound(x, bounds, scale) == 0


# ------------------------------------------------------------------------------------------------ hostile keys
HOSTILE_CIRCUIT = [
    ({"circuit.supply": "accumulator", "circuit.accumulator_volume": "0 L"}, "circuit.accumulator_volume"),
    ({"circuit.supply": "accumulator", "circuit.accumulator_volume": "-1 L"}, "circuit.accumulator_volume"),
    ({"circuit.supply": "accumulator", "circuit.accumulator_precharge": "50 bar"}, "circuit.accumulator_precharge"),
    ({"circuit.charge_pressure": "40 bar"}, "circuit.charge_pressure"),  # above requirements.max_pressure 20 bar
    ({"circuit.charge_pressure": "20 bar"}, "circuit.charge_pressure"),  # at it
    ({"circuit.charge_pressure": "0.01 bar"}, "circuit.charge_pressure"),  # below vapour pressure
    ({"circuit.polytropic_exponent": 5.0}, "circuit.polytropic_exponent"),  # above a monatomic gas's 1.67
    ({"circuit.polytropic_exponent": 0.5}, "circuit.polytropic_exponent"),  # below isothermal
    ({"circuit.flow_coefficient": "0 m^3/(s*Pa)"}, "circuit.flow_coefficient"),
    ({"circuit.pilot_ratio": 0.0}, "circuit.pilot_ratio"),
    ({"circuit.cavitation_margin": "-1 bar"}, "circuit.cavitation_margin"),
    ({"circuit.cracking_pressure": "-0.1 bar"}, "circuit.cracking_pressure"),
    ({"controller.tuning": "atuo"}, "controller.tuning"),
    ({"circuit.type": "closed", "circuit.supply": "accumulator"}, "circuit"),
]


@pytest.mark.parametrize(("changes", "key"), HOSTILE_CIRCUIT, ids=[k for _, k in HOSTILE_CIRCUIT])
def test_hostile_circuit_and_controller_keys_name_the_key(changes, key):
    # studies/eha_charged.toml (ours, not the thesis rig) with one hostile key: one line naming it, before a run
    base = load_study(STUDIES / "eha_charged.toml")
    with pytest.raises(StudyError) as info:
        setup_from_study(base.with_changes(changes))
    message = str(info.value)
    assert "\n" not in message and key in message, message


def test_zero_cracking_pressure_is_an_ideal_check_valve_that_still_balances():
    # 0 bar cracking is a valid (ideal) check valve: the run completes and the balance closes to 1e-6
    study = load_study(STUDIES / "eha_charged.toml").with_changes(
        {"circuit.cracking_pressure": "0 bar", "trajectory.duration": "1.5 s", "simulation.metrics_start": "0.5 s"}
    )
    result = simulate(setup_from_study(study))
    assert result.ok, result.message
    bal = energy_balance(result)
    assert abs(bal.residual) < 1e-6 * bal.energy_in and bal.terms["check_valve_loss"] >= 0.0
