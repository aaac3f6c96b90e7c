"""Operating cases (``[[requirements.case]]``) and the duty's envelope: each case's constraint against its closed
form, the charge a spring needs at the slow end of the envelope, the verification's row per case, and the one-line
refusal of a table the design cannot take."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vdesign.sizing.problem import DesignPoint, Params, constraint_registry
from vdesign.sizing.requirements import requirements_from_study
from vdesign.study import StudyError, parse_study

TESTS = Path(__file__).resolve().parent
STUDIES = TESTS.parent / "studies"

# a double-rod actuator of our own: 25/16 mm, 100 mm stroke; area pi/4 (25^2 - 16^2) mm^2 = 289.81 mm^2
BORE, ROD, STROKE = 0.025, 0.016, 0.1
AREA = math.pi / 4.0 * (BORE**2 - ROD**2)
# one vane-pump geometry to evaluate the constraints at (any point will do: the cases' closed forms below do not
# depend on the pump, except the natural frequency and the charge through its internal volume pi (R^2 - r^2) L)
POINT = DesignPoint(R=0.016, r=0.0145, W=0.0015, L=0.015, x_max=0.0012, bore=BORE)


def _study(load: dict[str, Any], cases: list[dict[str, Any]] | None = None, **rq: Any) -> Any:
    requirements = {
        "amplitude": "20 mm", "frequency": "3 Hz", "max_pressure": "100 bar", "stator_force_limit": "1 kN",
        "stator_bandwidth": "25 Hz", "stator_moving_mass": "50 g", "shaft_radius": "4 mm",
    } | rq  # fmt: skip
    if cases is not None:
        requirements["case"] = cases
    return parse_study(
        {
            "fluid": {"preset": "iso-vg-46"},
            "cylinder": {
                "type": "double-rod",
                "bore": "25 mm",
                "rod": "16 mm",
                "stroke": "100 mm",
                "dead_volume_a": "5 cm^3",
                "dead_volume_b": "5 cm^3",
            },  # fmt: skip
            "load": {"mass": "20 kg"} | load,
            "pump": {"speed": "1800 rpm"},
            "stator": {"model": "second-order", "bandwidth": "25 Hz"},
            "requirements": requirements,
        }
    )


def _constraints(study: Any) -> tuple[Any, dict[str, Any]]:
    req = requirements_from_study(study)
    return req, {c.name: c for c in constraint_registry(req)}


def test_stall_pressure_is_the_holding_force_over_the_area() -> None:
    """No spring, no friction: holding F = 1 kN either way needs F / A = 1000 N / 289.81 mm^2 = 34.505 bar."""
    req, by = _constraints(_study({}, [{"name": "hold", "kind": "stall", "force": "1 kN"}]))
    value = float(by["load_pressure[hold]"].value(POINT, Params.of(req), 7))
    assert value == pytest.approx(1000.0 / AREA, rel=1e-6)
    assert 1000.0 / AREA == pytest.approx(34.505e5, rel=1e-4)  # the number, by hand


def test_stall_with_spring_and_friction_holds_at_the_reach() -> None:
    """A 30 kN/m spring and 20 N of Coulomb friction: over 90 % of the 50 mm half stroke the spring adds
    30e3 * 0.045 = 1350 N, so (800 + 1350 + 20) N / A = 74.876 bar; at a stated position of 10 mm, 30e3 * 0.01 =
    300 N (and 1 um about it: 0.03 N): (800 + 300 + 20) / A."""
    cases = [
        {"name": "anywhere", "kind": "stall", "force": "800 N"},
        {"name": "at-10", "kind": "stall", "force": "800 N", "position": "10 mm"},
    ]
    req, by = _constraints(_study({"spring": "30 kN/m", "coulomb": "20 N"}, cases))
    p = Params.of(req)
    assert float(by["load_pressure[anywhere]"].value(POINT, p, 7)) == pytest.approx(2170.0 / AREA, rel=1e-5)
    assert float(by["load_pressure[at-10]"].value(POINT, p, 7)) == pytest.approx(1120.03 / AREA, rel=1e-5)
    assert 2170.0 / AREA == pytest.approx(74.876e5, rel=1e-4)


def test_no_load_velocity_flow_is_area_times_velocity() -> None:
    """The no-load velocity 0.35 m/s needs A v = 289.81 mm^2 * 0.35 m/s = 6.086 L/min, with the design's 20 % flow
    margin 7.303 L/min; the spring is taken off, so its load pressure is the mass's m v^2 / a over A (a a quarter
    of the stroke: 20 kg * 0.35^2 / 0.025 = 98 N) and the 300 N s/m viscous friction's b v = 105 N."""
    req, by = _constraints(_study({"spring": "30 kN/m", "viscous": "300 N*s/m"},
                                  [{"name": "rapid", "kind": "no-load-velocity", "velocity": "0.35 m/s"}]))  # fmt: skip
    p = Params.of(req)
    demand = float(by["net_flow[rapid]"].limit_value(POINT, p, 7))
    assert demand == pytest.approx(1.2 * AREA * 0.35, rel=1e-9)
    assert AREA * 0.35 * 6e4 == pytest.approx(6.086, abs=1e-3)
    pressure = float(by["load_pressure[rapid]"].value(POINT, p, 7))
    assert pressure == pytest.approx(math.hypot(98.0, 105.0) / AREA, rel=1e-6)  # m a w^2, b a w in quadrature


def test_bandwidth_case_raises_the_stator_and_natural_frequency_limits() -> None:
    """A 6 Hz bandwidth case: the stator (25 Hz) must be at least 6 Hz, the natural frequency 3 x 6 = 18 Hz, and the
    flow at 1 mm, 6 Hz is 1.2 A a 2 pi f; the requirement's stator bandwidth (the stator's force) is raised to 6 Hz."""
    case = {"name": "bw", "kind": "bandwidth", "bandwidth": "6 Hz", "amplitude": "1 mm"}
    req, by = _constraints(_study({}, [case]))
    p = Params.of(req)
    assert req.bandwidth == pytest.approx(6.0)
    assert float(by["stator_bandwidth[bw]"].limit_value(POINT, p, 7)) == pytest.approx(6.0)
    assert float(by["natural_frequency[bw]"].limit_value(POINT, p, 7)) == pytest.approx(18.0)
    flow = 1.2 * AREA * 1e-3 * 2 * math.pi * 6.0
    assert float(by["net_flow[bw]"].limit_value(POINT, p, 7)) == pytest.approx(flow, rel=1e-9)


def test_quasi_static_charge_comes_from_the_spring_at_the_stroke_end() -> None:
    """A closed circuit's charge is p_min + dp (V + a A) / (2 V) (vdesign.hydraulics.circuit), dp the peak load
    pressure. Spring 30 kN/m, 20 kg, no friction, 20 mm at 3 Hz: at the duty, a |k - m w^2| = 0.02 |30e3 -
    20 (6 pi)^2| = 457.9 N; at a quarter of it (0.75 Hz), 0.02 |30e3 - 20 (1.5 pi)^2| = 591.1 N, which sets the
    charge. V: 5 cm^3 dead + 0.5 cm^3 port + half the pump pi (R^2 - r^2) L + A s / 2."""
    req, _ = _constraints(_study({"spring": "30 kN/m"}))
    from vdesign.sizing.problem import charge_used

    p_min = req.vapour_pressure + req.circuit.margin
    pump = math.pi * (POINT.R**2 - POINT.r**2) * POINT.L
    v = 5e-6 + 0.5e-6 + 0.5 * pump + AREA * STROKE / 2.0
    frac = (v + 0.02 * AREA) / (2.0 * v)
    force = 0.02 * abs(30e3 - 20.0 * (2 * math.pi * 0.75) ** 2)
    assert force == pytest.approx(591.1, abs=0.05)
    expected = p_min + force / AREA * frac
    assert float(charge_used(req, POINT, Params.of(req))) == pytest.approx(expected, rel=1e-9)
    duty_only = p_min + 0.02 * abs(30e3 - 20.0 * (6 * math.pi) ** 2) / AREA * frac
    assert expected > duty_only * 1.2  # what the design sized at the duty alone missed


def test_a_stall_held_off_centre_charges_a_closed_circuit_for_its_position() -> None:
    """A closed circuit's low side falls by dp V_hi / (V_a + V_b) (vdesign.hydraulics.circuit): held at 40 mm from
    mid-stroke the loaded chamber is V + 40 mm A, not V. No spring, no friction, 1 kN held either way: dp = F / A,
    charge p_min + dp (V + (0.04 + 1e-6) A) / (2 V) (the hold spans 1 um about its position)."""
    from vdesign.sizing.problem import charge_used

    case = {"name": "held", "kind": "stall", "force": "1 kN", "position": "40 mm"}
    req, _ = _constraints(_study({}, [case], amplitude="1 mm"))
    p_min = req.vapour_pressure + req.circuit.margin
    pump = math.pi * (POINT.R**2 - POINT.r**2) * POINT.L
    v = 5e-6 + 0.5e-6 + 0.5 * pump + AREA * STROKE / 2.0
    expected = p_min + 1000.0 / AREA * (v + (0.04 + 1e-6) * AREA) / (2.0 * v)
    assert float(charge_used(req, POINT, Params.of(req))) == pytest.approx(expected, rel=1e-9)


def test_a_force_held_either_way_does_not_ask_a_single_rod_to_keep_one_chamber_loaded() -> None:
    """A single rod on pilot-operated checks: a duty's charge keeps one chamber loaded (switching-free), but a stall
    held both ways changes the loaded chamber by definition, so it asks only the cavitation limit. A 981 N hanging
    weight on a 40/25 mm cylinder, 30 mm at 1 Hz, and a 1.5 kN stall: with the stall held to the switching-free
    rule the charge would hold 2.5 kN of swing on (a_a - a_b) = 7.66 cm^2, over 30 bar; the duty alone needs a few."""
    from vdesign.sizing.problem import charge_used

    data = {
        "fluid": {"preset": "iso-vg-46"},
        "cylinder": {"type": "single-rod", "bore": "40 mm", "rod": "25 mm", "stroke": "200 mm",
                     "dead_volume_a": "10 cm^3", "dead_volume_b": "10 cm^3"},
        "circuit": {"type": "single-rod-pocv", "cracking_pressure": "0.5 bar", "pilot_ratio": 3.0},
        "load": {"mass": "100 kg", "viscous": "1500 N*s/m", "force": "981 N"},
        "pump": {"speed": "1500 rpm"},
        "stator": {"model": "second-order", "bandwidth": "15 Hz"},
        "requirements": {"amplitude": "30 mm", "frequency": "1 Hz", "max_pressure": "100 bar",
                         "stator_force_limit": "1.5 kN", "stator_moving_mass": "50 g", "shaft_radius": "6 mm"},
    }  # fmt: skip
    duty = requirements_from_study(parse_study(data))
    data["requirements"]["case"] = [{"name": "hold", "kind": "stall", "force": "1.5 kN"}]
    held = requirements_from_study(parse_study(data))
    point = DesignPoint(R=0.016, r=0.0145, W=0.0015, L=0.015, x_max=0.0012, bore=0.04)
    alone, with_stall = (float(charge_used(r, point, Params.of(r))) for r in (duty, held))
    assert with_stall < 15e5  # the 56 bar of a switching-free stall is gone
    assert with_stall >= alone  # the stall still asks its cavitation limit


def test_without_a_spring_the_envelope_leaves_the_duty_as_it_was() -> None:
    """Mass and viscous friction only: every force falls with the frequency, so the charge and the load pressure are
    the duty's at its own frequency, a (m w^2, b w) in quadrature over A, w = 2 pi 3 Hz."""
    req, by = _constraints(_study({"viscous": "300 N*s/m"}))
    w = 2 * math.pi * 3.0
    expected = 0.02 * math.hypot(20.0 * w**2, 300.0 * w) / AREA
    assert float(by["load_pressure"].value(POINT, Params.of(req), 7)) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize(
    ("case", "says"),
    [
        ({"name": "x", "kind": "ramp"}, "kind 'ramp': not one of"),
        ({"name": "x", "kind": "stall"}, "needs force"),
        ({"name": "x", "kind": "stall", "force": "-5 N"}, "magnitude"),
        ({"name": "x", "kind": "sine", "amplitude": "1 mm"}, "needs frequency"),
        ({"name": "x", "kind": "sine", "amplitude": "1 mm", "frequency": "1 Hz", "velocity": "1 m/s"}, "does not take"),
        ({"name": "x", "kind": "dynamic-stiffness", "stiffness": "1 MN/m", "frequency": "5 Hz"}, "needs force"),
        ({"name": "x", "kind": "duty-cycle"}, "not supported"),
        ({"name": "duty", "kind": "stall", "force": "1 N"}, "own name"),
        ({"name": "x", "kind": "bandwidth", "bandwidth": "5 Hz", "amplitude": "1 mm", "phase_at": "2 Hz"}, "together"),
        ({"name": "x", "kind": "sine", "amplitude": "45 mm", "frequency": "1 Hz", "offset": "10 mm"}, "half stroke"),
        ({"name": "Bad Name", "kind": "stall", "force": "1 N"}, "name"),
    ],
)
def test_a_bad_case_table_is_one_line_exit_2(tmp_path: Path, case: dict[str, Any], says: str) -> None:
    """``vdesign check`` of a study with the table: exit 2 and one line naming the cause."""
    import tomli_w
    from typer.testing import CliRunner

    from vdesign.cli import app

    text = (STUDIES / "eha_cases.toml").read_text()
    doc = tomllib.loads(text)
    doc["requirements"]["case"] = [case]
    doc["pump"] |= {"stator_radius": "16 mm", "rotor_radius": "14.5 mm", "vane_width": "1.5 mm", "depth": "15 mm",
                    "vane_count": 7, "max_offset": "1.2 mm"}  # fmt: skip
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(doc))
    result = CliRunner().invoke(app, ["check", str(path), "-o", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and says in lines[0] and "Traceback" not in result.output, result.output


def test_case_kinds_are_refused_by_the_parser_too() -> None:
    with pytest.raises(StudyError, match="not supported"):
        _study({}, [{"name": "cycle", "kind": "duty-cycle"}])


def test_dynamic_stiffness_is_the_fluid_columns_and_the_spring() -> None:
    """Closed double-rod circuit: the fluid columns' stiffness B A^2 (1/V_a + 1/V_b) = 2 B A^2 / V with V the side
    volume by hand (5 cm^3 dead + 0.5 cm^3 port + half the pump pi (R^2 - r^2) L + A s / 2), plus the 30 kN/m
    spring; the 200 N disturbance adds 200 N / A to the held load pressure (spring force 30e3 * 10 mm at the
    position, 1 um about it)."""
    case = {"name": "stiff", "kind": "dynamic-stiffness", "stiffness": "2 MN/m", "frequency": "10 Hz",
            "force": "200 N", "position": "10 mm"}  # fmt: skip
    req, by = _constraints(_study({"spring": "30 kN/m"}, [case]))
    p = Params.of(req)
    v = 5e-6 + 0.5e-6 + 0.5 * math.pi * (POINT.R**2 - POINT.r**2) * POINT.L + AREA * STROKE / 2.0
    expected = 2.0 * req.bulk_modulus * AREA**2 / v + 30e3
    assert float(by["dynamic_stiffness[stiff]"].value(POINT, p, 7)) == pytest.approx(expected, rel=1e-9)
    assert by["dynamic_stiffness[stiff]"].limit_value(POINT, p, 7) == pytest.approx(2e6)
    w = 2 * math.pi * 10.0  # the 1 um about the position at 10 Hz: a |k - m w^2| beside 300 N + 200 N
    held = 300.0 + 200.0 + 1e-6 * abs(30e3 - 20.0 * w**2)
    assert float(by["load_pressure[stiff]"].value(POINT, p, 7)) == pytest.approx(held / AREA, rel=1e-6)


def test_a_held_case_runs_on_the_valves_the_duty_sizes() -> None:
    """A charged circuit's make-up valves are sized for the duty's piston flow a A 2 pi f; a stall held at a
    position (1 um at a thousandth of the duty frequency) adds no valve drop of its own, so with a load the duty
    exceeds, the charge is the duty's (valves sized for the crawl's own flow would drop tens of bar: the chambers'
    compression flow over a crawling piston's)."""
    hold = [{"name": "hold", "kind": "stall", "force": "10 N", "position": "10 mm"}]
    from vdesign.sizing.problem import charge_used

    charged = {"circuit": {"type": "closed-charged", "supply": "charge-pump"}}
    with_case = parse_study(_study({}, hold).model_dump(exclude_none=True, by_alias=True) | charged)
    without = parse_study(_study({}).model_dump(exclude_none=True, by_alias=True) | charged)
    a = float(charge_used(requirements_from_study(with_case), POINT, Params.of(requirements_from_study(with_case))))
    b = float(charge_used(requirements_from_study(without), POINT, Params.of(requirements_from_study(without))))
    assert a == pytest.approx(b, rel=1e-9) and a < 5e5


def _design(path: Path, out: Path) -> Any:
    from vdesign.sizing import run_design, run_verification, write_best_study
    from vdesign.study import load_study

    study = load_study(path)
    result = run_design(study)
    write_best_study(result, study, out / "design_best.toml")
    return run_verification(result, study)


def test_spring_eha_designed_at_3_hz_tracks_slower_without_cavitation(tmp_path: Path) -> None:
    """The 25/16 mm double-rod EHA on a 30 kN/m spring designed for 20 mm at 3 Hz: its design_best.toml run at
    a quarter, half and the whole duty frequency neither cavitates nor loses track (the design sized at 3 Hz alone
    cavitated at 0.75 and 1.5 Hz)."""
    from vdesign.assemble import setup_from_study
    from vdesign.criteria import judge
    from vdesign.simulation import simulate

    verification = _design(TESTS / "data" / "spring_eha_double.toml", tmp_path)
    assert verification.passed, verification.failure_reason()
    assert [c.case for c in verification.cases] == ["quasi-static"]
    best = tomllib.loads((tmp_path / "design_best.toml").read_text())
    for f in (0.75, 1.5, 3.0):
        doc = best | {"trajectory": best["trajectory"] | {"frequency": f"{f} Hz", "rise_time": f"{1 / f} s",
                                                         "duration": f"{1 / f + max(5 / f, 1.0)} s"}}  # fmt: skip
        doc["simulation"] = doc["simulation"] | {"metrics_start": f"{1 / f} s"}
        sim = simulate(setup_from_study(parse_study(doc)))
        verdict = judge(sim, 60e5, "requirements.max_pressure")
        assert sim.ok and verdict.get("cavitation").ok, (f, sim.message)
        assert sim.summary().rms_error_pct < 10.0, f


def test_eha_cases_designs_and_verifies_every_case(tmp_path: Path) -> None:
    """studies/eha_cases.toml: a row per case (the duty, its quasi-static end, stall, no-load, bandwidth, dynamic
    stiffness), each passing; the stall's simulated load pressure within 25 % of (800 + 1350 + 20) N / A (the
    sweep reaches 90 % of the half stroke), the no-load run reaching 0.35 m/s less 10 %, the stiffness 2 MN/m."""
    verification = _design(STUDIES / "eha_cases.toml", tmp_path)
    frame = verification.to_frame()
    assert list(frame["case"]) == ["duty", "quasi-static", "stall", "no-load", "bandwidth", "stiffness"]
    assert verification.passed, verification.failure_reason()
    assert frame["pass"].all()
    stall = frame.set_index("case").loc["stall"]
    assert stall["load_pressure_simulated_bar"] == pytest.approx(2170.0 / AREA * 1e-5, rel=0.25)
    rapid = frame.set_index("case").loc["no-load"]
    assert rapid["velocity_peak_mm_s"] >= 0.9 * 350.0 and rapid["velocity_target_mm_s"] == pytest.approx(315.0)
    bw = frame.set_index("case").loc["bandwidth"]
    assert bw["bandwidth_gain"] >= 1 / math.sqrt(2) and np.isfinite(bw["phase_lag_deg"])
    stiff = frame.set_index("case").loc["stiffness"]
    assert stiff["stiffness_N_mm"] >= stiff["stiffness_target_N_mm"] == pytest.approx(2000.0)


def test_a_stall_held_at_a_position_is_judged_by_the_duty_error_limit(tmp_path: Path) -> None:
    """studies/piston_design.toml (30 mm duty, 10 % tracking limit) with 1 kN held either way at +10 mm: the run
    holds a 1 um sine, so its rms error is thousands of per cent of that "amplitude" for a micrometre of drift;
    the hold is allowed what the duty is, 10 % of 30 mm = 3 mm (the limit in % of 1 um: 0.1 * 30 mm / 1 um)."""
    study = tmp_path / "hold.toml"
    study.write_text(
        f'extends = "{(STUDIES / "piston_design.toml").as_posix()}"\nname = "hold"\n'
        '[[requirements.case]]\nname = "hold"\nkind = "stall"\nforce = "1 kN"\nposition = "10 mm"\n'
    )
    verification = _design(study, tmp_path)
    hold = verification.to_frame().set_index("case").loc["hold"]
    assert hold["tracking_limit_pct"] == pytest.approx(10.0 * 30e-3 / 1e-6, rel=1e-9)
    assert hold["rms_error_mm"] < 0.1 * 30.0 and hold["tracking_ok"], hold["reason"]
