"""The actuator model: loads once with one sign, a run that starts at static equilibrium, drive = shaft.

Three actuators unlike the thesis rig's study files and the prototype itself: a 400 kg vertical lift on a 50/28 mm
single rod (gravity as ``[load] force``), a spring-loaded 32/18 mm double-rod axis (20 kN/m with a 300 N preload)
and the thesis prototype on its 4 mm, 5 Hz duty. The pump geometries are vane pumps of the size ``vdesign design``
picks for each duty (inputs here, not expected values); the expected torques are measured on the closed-loop
simulation of the same study (the plant's shaft torque, an independent path through the integrator and the
controller), the pressures on closed forms.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from vdesign.actuator import holding_pressures, pressure_difference
from vdesign.hydraulics.cylinder import AMBIENT_PRESSURE
from vdesign.hydraulics.load import Load, actuator_force, load_forces
from vdesign.load_profile import ForceProfile
from vdesign.sizing.check import run_check
from vdesign.study import StudyError, parse_study

STUDIES = Path(__file__).resolve().parents[1] / "studies"
G = 9.80665  # standard gravity [m/s^2] (CGPM 1901)

LIFT = """
name = "lift"
[pump]
type = "vane"
speed = "1500 rpm"
stator_radius = "15.775014 mm"
rotor_radius = "14.000014 mm"
vane_width = "1.00000001 mm"
depth = "19.21 mm"
vane_count = 7
max_offset = "1.72499997 mm"
rated_pressure = "40 bar"
[fluid]
preset = "iso-vg-46"
effective_bulk_modulus = "800 MPa"
[cylinder]
type = "single-rod"
bore = "50 mm"
rod = "28 mm"
stroke = "200 mm"
dead_volume_a = "10 cm^3"
dead_volume_b = "10 cm^3"
[circuit]
type = "single-rod-pocv"
charge_pressure = "5 bar"
[load]
mass = "400 kg"
viscous = "1500 N*s/m"
coulomb = "30 N"
force = "3922.66 N"          # m g, the rod extends upwards
[stator]
model = "second-order"
bandwidth = "15 Hz"
damping = 0.8
[controller]
type = "smc"
[trajectory]
type = "sine"
amplitude = "20 mm"
frequency = "0.5 Hz"
duration = "6 s"
rise_time = "2 s"
[simulation]
control_rate = "1 kHz"
metrics_start = "2 s"
[requirements]
amplitude = "20 mm"
frequency = "0.5 Hz"
max_pressure = "40 bar"
ring_stress_limit = "60 MPa"
vane_stress_limit = "200 MPa"
stator_force_limit = "400 N"
stator_moving_mass = "50 g"
shaft_radius = "6 mm"
stator_bandwidth = "15 Hz"
"""

AXIS = """
name = "axis"
[pump]
type = "vane"
speed = "1800 rpm"
stator_radius = "15.775014 mm"
rotor_radius = "14.000014 mm"
vane_width = "1.00000001 mm"
depth = "8.965 mm"
vane_count = 7
max_offset = "1.72499997 mm"
rated_pressure = "40 bar"
[fluid]
preset = "iso-vg-46"
effective_bulk_modulus = "800 MPa"
[cylinder]
type = "double-rod"
bore = "32 mm"
rod = "18 mm"
stroke = "150 mm"
dead_volume_a = "20 cm^3"
dead_volume_b = "20 cm^3"
precharge = "10 bar"
[load]
mass = "60 kg"
viscous = "2000 N*s/m"
coulomb = "100 N"
spring = "20 kN/m"
preload = "300 N"
[stator]
model = "second-order"
bandwidth = "12 Hz"
damping = 0.7
[controller]
type = "smc"
[trajectory]
type = "sine"
amplitude = "20 mm"
frequency = "1 Hz"
duration = "4 s"
rise_time = "1 s"
[simulation]
control_rate = "1 kHz"
metrics_start = "1 s"
[requirements]
amplitude = "20 mm"
frequency = "1 Hz"
max_pressure = "40 bar"
ring_stress_limit = "60 MPa"
vane_stress_limit = "200 MPa"
stator_force_limit = "400 N"
stator_moving_mass = "50 g"
shaft_radius = "6 mm"
stator_bandwidth = "12 Hz"
"""


def _prototype() -> dict:
    """studies/prototype_design.toml (Table I pump) with the simulated reference the duty, faded in over a period."""
    data = tomllib.loads((STUDIES / "prototype_design.toml").read_text())
    data["trajectory"] |= {"duration": "1.4 s", "rise_time": "0.2 s"}
    data["simulation"] = {"control_rate": "1 kHz", "metrics_start": "0.4 s"}
    return data


def _pulse() -> dict:
    """The axis with a 300 N push from 2.85 s to 3.15 s of its 4 s run (while it extends at full speed), charged to
    20 bar so that its low side holds: a load profile over time that the first duty period does not see."""
    data = tomllib.loads(AXIS)
    data["cylinder"]["precharge"] = "20 bar"
    data["load"]["profile"] = [{"time": ["0 s", "2.85 s", "2.85 s", "3.15 s", "3.15 s", "4 s"],
                                "force": ["0 N", "0 N", "300 N", "300 N", "0 N", "0 N"]}]  # fmt: skip
    return data


def _study(case: str):
    data = {"lift": lambda: tomllib.loads(LIFT), "axis": lambda: tomllib.loads(AXIS), "prototype": _prototype,
            "pulse": _pulse}[case]()  # fmt: skip
    return parse_study(data, name=case)


# ------------------------------------------------------------------------------------------- drive = shaft
@pytest.mark.parametrize("case,peak", [("lift", True), ("axis", True), ("prototype", False), ("pulse", True)])
def test_drive_matches_the_simulated_shaft_torque(case, peak):
    """Peak and rms of ``drive.csv`` within 10 % of the simulated shaft torque over the duty (the metrics window).

    The prototype's peak is not compared: on its 5 Hz duty the closed loop moves the rod up to 11 % faster than the
    demanded sine (its 35 Hz hydraulic mode rings on the tracking), and the drive is that of the demanded motion;
    its rms, which sizes the motor, agrees within 2 %."""
    from vdesign.assemble import run_study

    study = _study(case)
    drive = run_check(study).drive
    assert drive is not None
    sim = run_study(study)
    assert sim.ok, sim.message
    window = np.asarray(sim.time) >= sim.metrics_start
    tau = np.asarray(sim.outputs["shaft_torque"], dtype=float)[window]
    if peak:
        assert drive.torque_peak == pytest.approx(float(np.max(np.abs(tau))), rel=0.10)
    assert drive.torque_rms == pytest.approx(float(np.sqrt(np.mean(tau**2))), rel=0.10)


def test_gravity_is_in_the_lifts_drive():
    """The lift holds m g: its mean shaft torque is at least the leakage and friction of holding ~20 bar, far above
    the torque without the weight (same study, ``force`` removed)."""
    with_weight = run_check(_study("lift")).drive
    data = tomllib.loads(LIFT)
    del data["load"]["force"]
    without = run_check(parse_study(data, name="no-weight")).drive
    assert with_weight is not None and without is not None
    assert with_weight.torque_rms > 1.5 * without.torque_rms


# ------------------------------------------------------------------------------------- loads once, one sign
@pytest.mark.parametrize("force", [500.0, 1500.0, -800.0])
def test_load_force_moves_check_load_pressure_by_f_over_a(force):
    """``[load] force`` F on the axis (double rod, area a): the peak load pressure is ``(S + |F|) / a`` with
    ``S = a_d sqrt((k - m w^2)^2 + (b w)^2)`` the sine's peak (closed form), i.e. it moves by ``|F| / a``. Without
    Coulomb friction, whose sign change at a reversal rings on the fluid spring, the sine's peak is the peak."""

    def load_pressure(extra: float) -> float:
        data = tomllib.loads(AXIS)
        data["load"] |= {"preload": "0 N", "coulomb": "0 N", "force": f"{extra} N"}
        rows = {r.constraint: r for r in run_check(parse_study(data, name="f")).rows}
        return rows["load_pressure"].value * 1e5  # bar -> Pa

    a = math.pi / 4 * (0.032**2 - 0.018**2)
    w = 2 * math.pi * 1.0
    sine = 0.02 * math.hypot(20e3 - 60.0 * w**2, 2000.0 * w)
    assert load_pressure(0.0) == pytest.approx(sine / a, rel=1e-9)
    assert load_pressure(force) - load_pressure(0.0) == pytest.approx(abs(force) / a, rel=1e-9)


def test_single_rod_load_pressure_takes_the_force_on_the_cap_side():
    """The lift pushes m g + the sine peak on the cap side against the charge on the annulus (closed form:
    ``(F_0 + S - (p_c - p_amb)(a_a - a_b)) / a_a``; without Coulomb friction, so that no reversal rings)."""
    data = tomllib.loads(LIFT)
    data["load"]["coulomb"] = "0 N"
    rows = {r.constraint: r for r in run_check(parse_study(data, name="lift")).rows}
    a_a, a_b = math.pi / 4 * 0.05**2, math.pi / 4 * (0.05**2 - 0.028**2)
    w = 2 * math.pi * 0.5
    sine = 0.02 * math.hypot(400.0 * w**2, 1500.0 * w)
    unequal = (5e5 - AMBIENT_PRESSURE) * (a_a - a_b)
    expected = (400.0 * G + sine - unequal) / a_a
    assert rows["load_pressure"].value * 1e5 == pytest.approx(expected, rel=1e-6)
    assert expected > 19e5  # gravity alone needs about 20 bar on the 50 mm bore


@pytest.mark.parametrize("x,v,t", [(0.0, 0.1, 0.0), (0.01, -0.05, 0.5), (-0.02, 0.2, 2.0)])
def test_every_load_force_opposes_plus_x(x, v, t):
    """Friction, spring with preload, constant force and profiles all resist +x when positive (one convention):
    ``F = m a + b v + F_c tanh(v/v_s) + k x + F_0 + F + F_profile``."""
    prof = ForceProfile("time", (0.0, 1.0), (100.0, 300.0))
    load = Load(mass=5.0, viscous=40.0, coulomb=10.0, spring=1e3, preload=20.0, force=50.0, profiles=(prof,))
    f_prof = 100.0 + 200.0 * min(max(t, 0.0), 1.0)
    expected = 5.0 * 2.0 + 40.0 * v + 10.0 * math.tanh(v / 1e-3) + 1e3 * x + 20.0 + 50.0 + f_prof
    assert float(actuator_force(load, x, v, 2.0, t)) == pytest.approx(expected, rel=1e-12)
    assert float(load_forces(load, x, v, t).external) == pytest.approx(50.0 + f_prof, rel=1e-12)


# -------------------------------------------------------------------------------------- static equilibrium
@pytest.mark.parametrize("case", ["lift", "axis"])
def test_a_steady_load_starts_at_equilibrium(case):
    """The plant's initial pressures hold the start load: the piston's acceleration at t = 0 is zero (force balance
    ``p_a a_a - p_b a_b - p_amb (a_a - a_b) = F``)."""
    from vdesign.assemble import pump_plant_from_study
    from vdesign.plants.pump_cylinder import PUMP_CYLINDER

    p = pump_plant_from_study(_study(case))
    x0 = PUMP_CYLINDER.initial_state(p)
    load = float(actuator_force(p.load, x0[0], 0.0, 0.0, 0.0))
    assert abs(load) > 100.0  # a steady load: the weight, the preload
    cyl = p.cylinder
    net = x0[2] * cyl.area_a - x0[3] * cyl.area_b - AMBIENT_PRESSURE * (cyl.area_a - cyl.area_b)
    assert net == pytest.approx(load, rel=1e-9)
    assert float(PUMP_CYLINDER.f(0.0, x0, 0.0, p)[1]) == pytest.approx(0.0, abs=1e-9)


def test_holding_pressures_closed_form():
    """Charged: low side at the charge; closed: the split in the ratio of the other side's volume."""
    p_a, p_b = holding_pressures(1000.0, 1e-3, 1e-3, 10e5, charged=False, volume_a=1e-5, volume_b=3e-5)
    assert p_a - p_b == pytest.approx(1000.0 / 1e-3)
    assert p_a - 10e5 == pytest.approx(1e6 * 0.75)  # dp V_b / (V_a + V_b)
    p_a, p_b = holding_pressures(-500.0, 2e-3, 1e-3, 5e5, charged=True)
    assert p_a == 5e5  # pulling: the cap side rests at the charge
    assert p_b == pytest.approx(5e5 + (500.0 + (5e5 - AMBIENT_PRESSURE) * 1e-3) / 1e-3)
    assert float(pressure_difference(-500.0, 2e-3, 1e-3, 5e5, single_rod=True)) == pytest.approx(p_a - p_b)


# ---------------------------------------------------------------------------------- one key, one quantity
@pytest.mark.parametrize(
    "section,key,value,req_key,req_value",
    [
        ("stator", "force_limit", "300 N", "stator_force_limit", "400 N"),
        ("stator", "force_limit", "0.4 kN", "stator_force_limit", "401 N"),
        ("stator", "mass", "80 g", "stator_moving_mass", "50 g"),
    ],
)
def test_two_keys_for_one_quantity_are_refused(section, key, value, req_key, req_value):
    from vdesign.sizing.requirements import requirements_from_study

    data = tomllib.loads(AXIS)
    data.setdefault(section, {})[key] = value
    data["requirements"][req_key] = req_value
    with pytest.raises(StudyError, match=rf"requirements\.{req_key} .* and {section}\.{key} .*one of them"):
        requirements_from_study(parse_study(data, name="twice"))
    data[section][key] = req_value  # the same value under both keys is one statement
    requirements_from_study(parse_study(data, name="once"))


def test_check_reads_the_studys_leakage_coefficient():
    """A 6 L/min/bar leakage (as the plant would run it) fails check's net flow and volumetric efficiency."""
    data = tomllib.loads(AXIS)
    data["pump"]["leakage_coefficient"] = "1e-9 m^3/(s*Pa)"  # 6 L/min/bar
    result = run_check(parse_study(data, name="leaky"))
    assert {"net_flow", "volumetric_efficiency"} <= set(result.failed)
    rows = {r.constraint: r for r in result.rows}
    # net flow = ideal - L_f p_max: the ideal is that of the unmodified check
    ideal = {r.constraint: r for r in run_check(_study("axis")).rows}
    leak = 1e-9 * 40e5 * 6e4  # L/min at p_max
    assert rows["net_flow"].value < ideal["net_flow"].value - 0.99 * leak


def test_check_reads_the_piston_area_and_pump_reads_the_identified_numbers():
    """``[cylinder] piston_area`` sets check's flow demand ``(1 + margin) a A 2 pi f`` (closed form), as the plant's
    area; ``[pump] pump_constant`` and ``leakage_coefficient`` set ``vdesign pump``'s flow and leakage columns."""
    from vdesign.pumpsheet import pump_report

    data = tomllib.loads(AXIS)
    data["cylinder"]["piston_area"] = "600 mm^2"
    rows = {r.constraint: r for r in run_check(parse_study(data, name="area")).rows}
    demand = 1.2 * 0.02 * 600e-6 * 2 * math.pi * 1.0 * 6e4  # L/min, default 20 % flow margin
    assert rows["net_flow"].limit == pytest.approx(demand, rel=1e-9)
    data = tomllib.loads(AXIS)
    data["pump"] |= {"pump_constant": "0.05 m^2/s", "leakage_coefficient": "2e-12 m^3/(s*Pa)"}
    summary = pump_report(parse_study(data, name="identified")).summary.iloc[0]
    assert summary["pump_constant_m2_s"] == pytest.approx(0.05)
    assert summary["max_flow_L_min"] == pytest.approx(0.05 * 1.72499997e-3 * 6e4)
    assert summary["leakage_L_min_bar"] == pytest.approx(2e-12 * 6e4 * 1e5)


@pytest.mark.parametrize("force", [0.0, 400.0, -2500.0])
def test_the_closed_form_side_forces_are_the_sampled_actuator_force(force):
    """The design's push and pull (closed form about the constant force) are the peaks of the one load function
    :func:`vdesign.hydraulics.load.actuator_force` sampled densely along the duty (an independent evaluation)."""
    from vdesign.sizing.constraints import side_load_forces
    from vdesign.sizing.requirements import duty_side_forces, requirements_from_study

    data = tomllib.loads(AXIS)
    data["load"] |= {"force": f"{force} N"}
    req = requirements_from_study(parse_study(data, name="sides"))
    t = np.linspace(0.0, 1.0, 200001)
    sampled = duty_side_forces(req.load(), t, req.amplitude, 0.0, req.frequency)
    closed = side_load_forces(req, req)
    assert float(closed[0]) == pytest.approx(sampled[0], rel=1e-6)
    assert float(closed[1]) == pytest.approx(sampled[1], rel=1e-6)


def test_the_energy_objective_is_the_drive_and_takes_casadi_symbols():
    """``input_energy`` over a duty period is ``w sum(T_k) dt`` of the drive's torques (one expression), and the
    same expression on a CasADi bore symbol evaluates to the number (the design differentiates it)."""
    import casadi as ca

    from vdesign.sizing.check import point_from_study
    from vdesign.sizing.problem import DesignPoint, Params, cycle_input_energy, shaft_torques
    from vdesign.sizing.requirements import requirements_from_study

    study = _study("lift")
    req = requirements_from_study(study)
    point, params, N = point_from_study(study, req), Params.of(req), 7
    torques = shaft_torques(point, params, N, req, samples=32)
    energy = float(cycle_input_energy(point, params, N, req, samples=32))
    assert energy == pytest.approx(req.speed * sum(float(t) for t in torques) / (32 * req.frequency), rel=1e-12)
    bore = ca.SX.sym("bore")
    sym = DesignPoint(point.R, point.r, point.W, point.L, point.x_max, bore)
    f = ca.Function("e", [bore], [cycle_input_energy(sym, params, N, req, samples=32)])
    assert float(f(point.bore)) == pytest.approx(energy, rel=1e-12)


def test_defaults_used_lists_the_precharge_only_where_the_run_starts_at_it():
    """A charged circuit runs at its charge and a design computes a closed circuit's least charge: neither lists the
    1 atm precharge default; a simulation of a closed circuit without one starts at it and says so."""
    from vdesign.actuator import defaults_used

    sections = ("load", "cylinder", "circuit", "stator", "simulation", "requirements")
    lift = _study("lift")  # single-rod-pocv at 5 bar
    assert not any(d.startswith("cylinder.precharge") for d in defaults_used(lift, sections))
    data = tomllib.loads(AXIS)
    del data["cylinder"]["precharge"]
    axis = parse_study(data, name="axis")
    assert not any(d.startswith("cylinder.precharge") for d in defaults_used(axis, sections))
    assert any(d.startswith("cylinder.precharge") for d in defaults_used(axis, ("cylinder", "simulation")))


def test_check_takes_the_stators_travel_where_it_stops_short_of_the_pump():
    """A ``[stator] travel`` of half the ``max_offset`` halves check's ideal flow (the flow is linear in the offset,
    thesis eq 2-7 at small offset to its own nonlinearity: the ratio is taken against the model at both offsets)."""
    from vdesign.pumps.vane import flow

    data = tomllib.loads(AXIS)
    full = {r.constraint: r for r in run_check(parse_study(data, name="full")).rows}
    data["stator"]["travel"] = "0.8625 mm"
    half = {r.constraint: r for r in run_check(parse_study(data, name="half")).rows}
    w = 1800 * 2 * math.pi / 60
    geometry = (15.775014e-3, 14.000014e-3, 1.00000001e-3, 8.965e-3, 7, w)
    ratio = float(flow(0.8625e-3, *geometry)) / float(flow(1.72499997e-3, *geometry))
    leak = full["net_flow"].value - float(flow(1.72499997e-3, *geometry)) * 6e4  # -L_f p_max [L/min]
    assert half["net_flow"].value - leak == pytest.approx((full["net_flow"].value - leak) * ratio, rel=1e-9)


def test_a_piston_pumps_drive_is_the_plants_shaft_torque_model():
    """On the single-rod lift with a swashplate piston pump: check's drive (the piston design's loss model, the
    charge on the low side) equals the plant's :class:`PumpTorque` along the duty through
    :func:`vdesign.actuator.duty_shaft_torques` (the two paths of one model)."""
    from vdesign.actuator import duty_samples, duty_shaft_torques, torque_loss
    from vdesign.assemble import pump_plant_from_study
    from vdesign.sizing.drive import DUTY_SAMPLES

    data = tomllib.loads(LIFT)
    data["pump"] = {"type": "piston", "piston_count": 9, "piston_diameter": "10 mm", "pitch_radius": "25 mm",
                    "max_angle": "17 deg", "leakage_coefficient": "3e-13 m^3/(s*Pa)", "speed": "1500 rpm"}  # fmt: skip
    study = parse_study(data, name="piston_lift")
    drive = run_check(study).drive
    plant = pump_plant_from_study(study)
    torque = plant.torque
    req = run_check(study).requirements
    force, vel, _ = duty_samples(req.load(), req.amplitude, req.frequency, DUTY_SAMPLES)
    cyl = plant.cylinder

    def loss(dp):
        return torque_loss(torque, dp)

    torques = duty_shaft_torques(
        force, vel, cyl.area_a, cyl.area_b, plant.precharge, True, plant.leakage_coefficient, torque.speed, loss
    )
    tau = np.array([float(t) for t in torques])
    assert drive.torque_rms == pytest.approx(float(np.sqrt(np.mean(tau**2))), rel=1e-6)
    assert drive.torque_peak == pytest.approx(float(np.max(np.abs(tau))), rel=1e-6)


def test_the_lifts_mode_rings_on_the_loaded_column_alone():
    """At rest the lift's annulus is held at the charge by its pilot-operated check, open to the accumulator: the
    plant's linearised mode is the cap column's, ``w = sqrt(B a_a^2 / (m V_a))`` (Merritt 1967, sec. 5.2, one
    side), not the two-sided ``sqrt(B a^2/m (1/V_a + 1/V_b))`` of two closed chambers (1.3 x higher here)."""
    from vdesign.assemble import pump_plant_from_study
    from vdesign.plants.pump_cylinder import PUMP_CYLINDER
    from vdesign.sizing.verify import linearised_natural_frequency

    p = pump_plant_from_study(_study("lift"))
    x0 = np.asarray(PUMP_CYLINDER.initial_state(p), dtype=float)
    cyl = p.cylinder
    v_a, v_b = cyl.volume_a0 + cyl.area_a * x0[0], cyl.volume_b0 - cyl.area_b * x0[0]
    one_side = math.sqrt(800e6 * cyl.area_a**2 / (400.0 * v_a)) / (2 * math.pi)
    two_sides = math.sqrt(800e6 / 400.0 * (cyl.area_a**2 / v_a + cyl.area_b**2 / v_b)) / (2 * math.pi)
    assert two_sides > 1.2 * one_side
    assert linearised_natural_frequency(PUMP_CYLINDER, p, x0, 0.0) == pytest.approx(one_side, rel=0.02)
