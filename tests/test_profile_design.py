"""A duty with a ``[[load.profile]]`` force drives the design's load-pressure constraint.

The study is made up here (not the thesis rig, not the velocity-control paper's): a 30 kg press on a 12 mm, 1.5 Hz sine,
ISO VG 46 at 1500 rpm, a double-rod cylinder whose bore the design chooses in 16-40 mm, and an 800 N push step at 0.2 s
that holds for the rest of the 3 s duty. Expected values are closed forms computed in the tests: the sine's peak force
``a sqrt((k - m w^2)^2 + (b w)^2) + F_c`` plus the step, over the annulus ``pi/4 (D^2 - d^2)``.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from vdesign.cli import app
from vdesign.hydraulics.load import Load
from vdesign.load_profile import ForceProfile
from vdesign.sizing import run_check, run_design
from vdesign.sizing.constraints import peak_load_force, side_load_forces
from vdesign.sizing.problem import Params, constraint_registry
from vdesign.sizing.requirements import duty_side_forces, requirements_from_study
from vdesign.study import load_study, parse_study

MASS, VISCOUS, COULOMB, SPRING = 30.0, 250.0, 20.0, 0.0
AMPLITUDE, FREQUENCY, STEP, ROD = 0.012, 1.5, 800.0, 0.012

STUDY: dict[str, Any] = {
    "name": "step_push",
    "description": "A made-up press: 12 mm at 1.5 Hz, 30 kg, ISO VG 46, 1500 rpm, an 800 N push step at 0.2 s",
    "pump": {"type": "vane", "stator_radius": "20 mm", "rotor_radius": "18 mm", "vane_width": "3 mm",
             "depth": "20 mm", "vane_count": 7, "max_offset": "1 mm", "speed": "1500 rpm"},
    "fluid": {"preset": "iso-vg-46", "effective_bulk_modulus": "1.2 GPa"},
    "cylinder": {"type": "double-rod", "bore": "25 mm", "rod": "12 mm", "stroke": "150 mm", "precharge": "8 bar"},
    "load": {"mass": "30 kg", "viscous": "250 N*s/m", "coulomb": "20 N",
             "profile": [{"time": ["0 s", "0.2 s", "0.2 s", "10 s"], "force": ["0 N", "0 N", "800 N", "800 N"]}]},
    "stator": {"model": "ideal", "travel": "1 mm", "bandwidth": "20 Hz"},
    "controller": {"type": "smc", "lambda": "60 1/s", "gain": "2e7 mm/s^3", "boundary_layer": "50 m/s^2"},
    "trajectory": {"type": "sine", "amplitude": "12 mm", "frequency": "1.5 Hz", "duration": "3 s"},
    "simulation": {"control_rate": "1 kHz", "integrator": "rk", "metrics_start": "1 s"},
    "requirements": {"bore_range": ["16 mm", "40 mm"], "max_pressure": "30 bar", "stator_force_limit": "300 N",
                     "stator_moving_mass": "0.1 kg", "shaft_radius": "4 mm"},
    "design": {"stator_radius": ["8 mm", "40 mm"], "rotor_radius": ["6 mm", "38 mm"], "vane_width": ["1 mm", "6 mm"],
               "depth": ["4 mm", "40 mm"], "max_offset": ["0.2 mm", "3 mm"], "vane_counts": [5, 9],
               "objective": "mass", "tracking_error_limit": "10 %"},
}  # fmt: skip


def _sine_peak(mass: float, viscous: float, coulomb: float, spring: float, amp: float, freq: float) -> float:
    """Peak of ``m x'' + b x' + k x`` on ``x = a sin(w t)`` plus Coulomb: the amplitude of a sum of sinusoids."""
    w = 2.0 * math.pi * freq
    return amp * math.hypot(spring - mass * w**2, viscous * w) + coulomb


def _study(with_profile: bool = True) -> dict[str, Any]:
    data = copy.deepcopy(STUDY)
    if not with_profile:
        del data["load"]["profile"]
    return data


@pytest.fixture(scope="module")
def designs():
    """The best design with and without the step (one run each)."""
    return {flag: run_design(parse_study(_study(flag), name="step_push")) for flag in (True, False)}


# ------------------------------------------------------------------------------------------ the side forces
@settings(max_examples=40, deadline=None)
@given(
    mass=st.floats(1e-3, 200.0),  # a Load has a positive mass
    viscous=st.floats(0.0, 2000.0),
    coulomb=st.floats(0.0, 300.0),
    spring=st.floats(0.0, 5e4),
    amp=st.floats(1e-3, 0.05),
    freq=st.floats(0.2, 8.0),
    level=st.floats(-3000.0, 3000.0),
)
def test_side_forces_of_a_constant_profile_are_the_shifted_sine(mass, viscous, coulomb, spring, amp, freq, level):
    """A constant load ``F_0`` shifts the sine: push ``max(A + F_0, 0) + F_c``, pull ``max(A - F_0, 0) + F_c``,
    ``A = a sqrt((k - m w^2)^2 + (b w)^2)`` (closed form; sampled densely over one period)."""
    t = np.linspace(0.0, 1.0 / freq, 20001)
    load = Load(mass=mass, viscous=viscous, coulomb=coulomb, spring=spring,
                profiles=(ForceProfile("time", (0.0,), (level,)),))  # fmt: skip
    push, pull = duty_side_forces(load, t, amp, 0.0, freq)
    sine = _sine_peak(mass, viscous, 0.0, spring, amp, freq)
    tol = 1e-6 * (sine + abs(level)) + 1e-9
    assert push == pytest.approx(max(sine + level, 0.0) + coulomb, abs=tol)
    assert pull == pytest.approx(max(sine - level, 0.0) + coulomb, abs=tol)


def test_position_profile_is_read_along_the_offset_duty():
    """A spring-like profile ``F = k_p x`` on ``x = x_0 + a sin`` (no other load): push ``k_p (x_0 + a)``, pull
    ``max(-k_p (x_0 - a), 0)`` (closed form); the duty's own spring is taken about the centre ``x_0``."""
    k_p, x0, amp = 2e4, 0.01, 0.02
    prof = ForceProfile("position", (-0.1, 0.1), (-k_p * 0.1, k_p * 0.1))
    t = np.linspace(0.0, 1.0, 40001)
    push, pull = duty_side_forces(Load(mass=1e-9, profiles=(prof,)), t, amp, x0, 1.0)
    assert push == pytest.approx(k_p * (x0 + amp), rel=1e-6)
    assert pull == pytest.approx(k_p * (amp - x0), rel=1e-6)


def test_requirements_carry_the_whole_loads_push_and_pull():
    """The step holds over the sine's peaks (after 0.2 s of a 3 s duty): push = sine peak + step; pull = the
    sine's pulling peak less the step, floored at zero, plus Coulomb (the step opposes pulling)."""
    req = requirements_from_study(parse_study(_study(), name="step_push"))
    sine = _sine_peak(MASS, VISCOUS, COULOMB, SPRING, AMPLITUDE, FREQUENCY)
    assert req.profile_push == pytest.approx(sine + STEP, rel=1e-6)
    # before the step (t < 0.2 s) the sine pulls; its sampled pulling peak before 0.2 s is below the closed form
    assert COULOMB <= req.profile_pull <= sine
    plain = requirements_from_study(parse_study(_study(False), name="step_push"))
    assert math.isnan(plain.profile_push) and math.isnan(plain.profile_pull)
    assert side_load_forces(plain, Params.of(plain)) == (peak_load_force(plain, plain), peak_load_force(plain, plain))


# ---------------------------------------------------------------------------------------------- the design
def _load_pressure(req: Any, row: Any) -> float:
    (c,) = [c for c in constraint_registry(req) if c.name == "load_pressure"]
    return float(c.value(row.point, Params.of(req), row.count))


def test_designed_pump_holds_the_sine_plus_the_step(designs):
    """At the best design, load_pressure is ``(F_sine_peak + F_step) / a_a`` with ``a_a = pi/4 (D^2 - d^2)`` at the
    designed bore (double rod), and the step makes the design move: a bigger bore than without it."""
    req = requirements_from_study(parse_study(_study(), name="step_push"))
    best = designs[True].best
    assert best.accepted
    bore = best.point.bore
    area = math.pi / 4.0 * (bore**2 - ROD**2)
    expected = (_sine_peak(MASS, VISCOUS, COULOMB, SPRING, AMPLITUDE, FREQUENCY) + STEP) / area
    assert _load_pressure(req, best) == pytest.approx(expected, rel=1e-6)
    plain = designs[False].best
    plain_req = requirements_from_study(parse_study(_study(False), name="step_push"))
    assert plain.accepted
    # without the step only the sine: at least the sine's quasi-static peak; at most the velocity reversal's
    # a |k - m w^2| + F_c plus the Coulomb step's overshoot, which is at most the step 2 F_c (the dynamic load
    # factor of a ramp is below 2, Biggs 1964); the bore is smaller
    plain_area = math.pi / 4.0 * (plain.point.bore**2 - ROD**2)
    sine_only = _sine_peak(MASS, VISCOUS, COULOMB, SPRING, AMPLITUDE, FREQUENCY) / plain_area
    w = 2.0 * math.pi * FREQUENCY
    reversal_bound = (AMPLITUDE * abs(SPRING - MASS * w**2) + 3.0 * COULOMB) / plain_area
    assert sine_only * (1 - 1e-9) <= _load_pressure(plain_req, plain) <= max(sine_only, reversal_bound) * (1 + 1e-9)
    assert bore > 1.2 * plain.point.bore


def test_every_constraint_holds_at_the_profile_design(designs):
    req = requirements_from_study(parse_study(_study(), name="step_push"))
    params = Params.of(req)
    for row in designs[True].rows:
        if row.accepted:
            for c in constraint_registry(req):
                assert float(c.normalized(row.point, params, row.count)) <= 1e-6, (row.count, c.name)


def test_cli_design_verifies_with_the_profile_and_check_agrees(tmp_path: Path):
    """``vdesign design`` runs its closed-loop verification with the step in the plant; ``vdesign check`` of the
    written best study reports the same load pressure, the closed form at the best bore. (Whether the
    verification passes: :func:`test_the_step_push_design_passes_its_verification`.)"""
    import pandas as pd

    study_file = tmp_path / "step_push.toml"
    study_file.write_text(tomli_w.dumps(_study()))
    out = tmp_path / "out"
    runner = CliRunner()
    result = runner.invoke(app, ["design", str(study_file), "-o", str(out), "--no-plots"])
    assert result.exit_code in (0, 1), result.output
    verify = pd.read_csv(out / "verify.csv")
    assert bool(verify["simulation_ok"].iloc[0]), verify.to_dict("records")
    # the verification holds the step: the peak pressure is at least the step over the area
    frame = pd.read_csv(out / "design.csv")
    bore = float(frame.loc[frame["best"], "bore_mm"].iloc[0]) * 1e-3
    area = math.pi / 4.0 * (bore**2 - ROD**2)
    assert float(verify["peak_load_pressure_bar"].iloc[0]) * 1e5 >= STEP / area
    best = load_study(out / "design_best.toml")
    assert best.load.profile is not None and len(best.load.profile) == 1
    check = run_check(best).to_frame().set_index("constraint")
    expected = (_sine_peak(MASS, VISCOUS, COULOMB, SPRING, AMPLITUDE, FREQUENCY) + STEP) / area
    assert check.loc["load_pressure", "unit"] == "bar"
    assert float(check.loc["load_pressure", "value"]) * 1e5 == pytest.approx(expected, rel=1e-6)
    assert bool(check.loc["load_pressure", "ok"])


@pytest.mark.xfail(
    strict=True,
    reason="the design binds its closed-circuit charge to the static load; the step pushes the piston back before "
    "the loop answers and the 1.2 GPa oil's compression draws chamber B to the vapour pressure for the whole run "
    "(vdesign.criteria cavitation)",
)
def test_the_step_push_design_passes_its_verification(tmp_path: Path):
    study_file = tmp_path / "step_push.toml"
    study_file.write_text(tomli_w.dumps(_study()))
    result = CliRunner().invoke(app, ["design", str(study_file), "-o", str(tmp_path / "out"), "--no-plots"])
    assert result.exit_code == 0, result.output


@pytest.mark.parametrize("charge_bar", [2.0, 6.0])
def test_single_rod_pulling_step_loads_the_annulus_against_the_charge(charge_bar):
    """A single rod with a 600 N pulling step (negative: it pulls the rod out along +x) and the study's charge
    ``p_c``: the annulus B holds ``(F_sine_peak + F_step + (p_c - p_amb)(a_a - a_b)) / a_b`` (the force balance
    ``p_a a_a - p_b a_b - p_amb (a_a - a_b) = F`` with A at the charge), closed form (the profile is sampled at
    the 1 kHz control rate: rel 1e-6); the push side is far smaller."""
    from vdesign.hydraulics.cylinder import AMBIENT_PRESSURE
    from vdesign.sizing.problem import DesignPoint

    data = _study()
    data["cylinder"] = {"type": "single-rod", "bore": "30 mm", "rod": "12 mm", "stroke": "150 mm"}
    data["circuit"] = {"type": "single-rod-pocv", "charge_pressure": f"{charge_bar} bar"}
    data["load"]["profile"][0]["force"] = ["0 N", "0 N", "-600 N", "-600 N"]
    req = requirements_from_study(parse_study(data, name="pull"))
    sine = _sine_peak(MASS, VISCOUS, COULOMB, SPRING, AMPLITUDE, FREQUENCY)
    assert req.profile_pull == pytest.approx(sine + 600.0, rel=1e-6)
    bore = 0.03
    point = DesignPoint.from_mm(np.array([13.0, 11.5, 1.0, 19.0, 1.4, bore * 1e3]))
    a_a, a_b = math.pi / 4.0 * bore**2, math.pi / 4.0 * (bore**2 - ROD**2)
    unequal = (charge_bar * 1e5 - AMBIENT_PRESSURE) * (a_a - a_b)
    (c,) = [c for c in constraint_registry(req) if c.name == "load_pressure"]
    assert float(c.value(point, Params.of(req), 7)) == pytest.approx((sine + 600.0 + unequal) / a_b, rel=1e-6)
    assert req.profile_push - unequal < sine + 600.0 + unequal


def test_a_profile_file_next_to_the_study_is_found_by_the_verification_and_the_best_study(tmp_path: Path):
    """The step from a CSV beside the study (``time_s, force_kN``): the closed-loop verification and ``vdesign
    check`` of ``design_best.toml`` (written in another folder) read the same file; the load pressure is the
    closed form (F_sine_peak + F_step) / a_a at the best bore."""
    import pandas as pd

    (tmp_path / "push.csv").write_text("time_s,force_kN\n0,0\n0.2,0\n0.2,0.8\n10,0.8\n")
    data = _study()
    data["load"]["profile"] = [{"file": "push.csv"}]
    study_file = tmp_path / "step_file.toml"
    study_file.write_text(tomli_w.dumps(data))
    out = tmp_path / "elsewhere" / "out"
    result = CliRunner().invoke(app, ["design", str(study_file), "-o", str(out), "--no-plots"])
    assert result.exit_code in (0, 1), result.output
    assert bool(pd.read_csv(out / "verify.csv")["simulation_ok"].iloc[0])  # the run found the file
    frame = pd.read_csv(out / "design.csv")
    bore = float(frame.loc[frame["best"], "bore_mm"].iloc[0]) * 1e-3
    expected = (_sine_peak(MASS, VISCOUS, COULOMB, SPRING, AMPLITUDE, FREQUENCY) + STEP) / (
        math.pi / 4.0 * (bore**2 - ROD**2)
    )
    check = run_check(load_study(out / "design_best.toml")).to_frame().set_index("constraint")
    assert float(check.loc["load_pressure", "value"]) * 1e5 == pytest.approx(expected, rel=1e-6)
