"""Sizing a swashplate piston pump (``[design] pump = "piston"``): optimality, ``vdesign check``, hostile inputs.

Expected values come from closed forms written out in this file (velocity-control paper eqs 15, 16 and 18, the laminar
gap flows, the hydrostatic pad, the pitch-circle chord, the second-order lag), never from the registry itself: the
optimality test's feasibility check is an independent numpy evaluation of every constraint.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from typer.testing import CliRunner

from vdesign.cli import app
from vdesign.study import StudyError, parse_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"
runner = CliRunner()

# a made-up actuator, unlike the thesis rig (water, 19 mm, 10 kg, 5 Hz) and the velocity-control paper's rig: oil, a
# 40/20 mm double-rod cylinder moving 120 kg +-50 mm at 0.8 Hz; the shaft speed is free between 900 and 2400 rpm
MU = 0.04  # Pa s: the study's [fluid] viscosity override (an ISO VG 46 oil near 40 degC)
BULK = 1.0e9
RIG = {
    "fluid": {"preset": "iso-vg-46", "viscosity": "0.04 Pa*s", "effective_bulk_modulus": "1000 MPa"},
    "cylinder": {"bore": "40 mm", "rod": "20 mm", "stroke": "200 mm", "dead_volume_a": "30 cm^3",
                 "dead_volume_b": "30 cm^3"},
    "load": {"mass": "120 kg", "viscous": "3000 N*s/m", "coulomb": "100 N"},
    "pump": {"speed": "1500 rpm"},
    "stator": {"model": "second-order", "bandwidth": "10 Hz", "damping": 0.7},
    "controller": {"type": "smc", "tuning": "auto"},
    "simulation": {"control_rate": "1 kHz"},
    "trajectory": {"type": "sine", "amplitude": "50 mm", "frequency": "0.8 Hz", "duration": "2 s"},
    "requirements": {"amplitude": "50 mm", "frequency": "0.8 Hz", "max_pressure": "50 bar", "shaft_radius": "6 mm",
                     "stator_bandwidth": "10 Hz"},
    "design": {"pump": "piston", "piston_counts": [7, 9], "speed": ["900 rpm", "2400 rpm"], "starts": 3},
}  # fmt: skip

# the documented defaults of [requirements] (vdesign.sizing.piston) and of PistonConstruction (its docstring)
LIMITS = {"swash": math.radians(20.0), "piston_speed": 5.0, "port_velocity": 8.0, "block_stress": 100e6,
          "ligament_ratio": 0.2, "balance": 0.95, "slipper_pressure": 10e6}  # fmt: skip
GAPS = {"piston": 10e-6, "slipper": 15e-6, "plate": 10e-6}
# the catalogue-envelope defaults of [requirements] (vdesign.sizing.piston; test_piston.py recomputes them)
CATALOGUE = {"speed_size": 9.55, "slipper_speed": 10.5, "slipper_pv": 15.5e6, "side_pressure": 12e6}
GUIDE, PORT, LAND, POCKET, FIT, DEAD = 1.5, 0.8, 0.25, 0.6, 0.9, 0.25
PORT_VOLUME = 0.5e-6  # [requirements] port_volume default
FLOW_MARGIN, MIN_ETA_V, F_H_RATIO = 0.2, 0.8, 3.0  # [requirements] defaults


def _leak(d: float, R: float, N: int) -> float:
    """C_tp written out: N/2 pistons (annulus pi d h^3 / (12 mu l)) and slippers (radial, pi h^3 / (6 mu ln(1/k)))
    plus two valve-plate lands along the kidney arc."""
    bore = math.pi * d * GAPS["piston"] ** 3 / (12 * MU * GUIDE * d)
    slipper = math.pi * GAPS["slipper"] ** 3 / (6 * MU * math.log(1 / POCKET))
    plate = 2 * (math.pi * R - PORT * d) * GAPS["plate"] ** 3 / (12 * MU * LAND * d)
    return N / 2 * (bore + slipper) + plate


def _independent(z: dict[str, float], N: int) -> dict[str, float]:
    """Every constraint of the piston design as a margin (>= 0 met), from the formulas, in plain floats."""
    d, R, a, w = z["d"], z["R"], z["a"], z["speed"]
    p_max, amp, f = 50e5, 0.05, 0.8
    area_cyl = math.pi / 4 * (0.040**2 - 0.020**2)
    A = math.pi * d**2 / 4
    q = lambda angle: w * N * A * R * math.tan(angle) / math.pi  # noqa: E731 - velocity-control paper eq 16
    leak = _leak(d, R, N)
    demand = (1 + FLOW_MARGIN) * amp * area_cyl * 2 * math.pi * f
    ratio = f / 10.0
    gain = 1 / math.sqrt((1 - ratio**2) ** 2 + (2 * 0.7 * ratio) ** 2)
    wall = d * max(LIMITS["ligament_ratio"], p_max / (2 * LIMITS["block_stress"]))
    chord = 2 * R * math.sin(math.pi / N)
    r_o = d / 2 * math.sqrt(2 * LIMITS["balance"] * math.log(1 / POCKET) / ((1 - POCKET**2) * math.cos(a)))
    w_k = PORT * d
    v_pump = N * A * (R * math.tan(a) + DEAD * d) + 2 * w_k * (math.pi * R - w_k) * w_k
    side = 30e-6 + PORT_VOLUME + v_pump / 2 + area_cyl * 0.1
    omega_h = math.sqrt(BULK * area_cyl**2 / 120 * (2 / side))
    wd = 2 * math.pi * f
    peak = amp * math.hypot(120 * wd**2, 3000 * wd) + 100
    phi = np.linspace(0.0, 2 * np.pi / N, 4001)[:, None] + 2 * np.pi * np.arange(N)[None, :] / N
    delivered = np.maximum(np.sin(phi), 0.0).sum(axis=1)  # each piston delivers while it moves in
    ripple = (delivered.max() - delivered.min()) / (N / np.pi)  # the mean of the sum is N / pi
    # the film carries beta of p A / cos a; the rest presses on the land pi r_o^2 (1 - k^2)
    contact = (1 - LIMITS["balance"]) * p_max * A / math.cos(a) / (math.pi * r_o**2 * (1 - POCKET**2))
    guide = GUIDE * d  # side force p A tan a at the stroke beyond the mouth, on a guide of l_g: lever (l_g + s)/l_g
    bore_mouth = p_max * A * math.tan(a) * (guide + 2 * R * math.tan(a)) / guide / (d * guide)
    return {
        "ripple": 1 - ripple / 0.4,  # [requirements] ripple_limit default
        "net_flow": (q(a) - leak * p_max) / demand - 1,
        "stator_flow": (q(gain * a) - leak * p_max) / demand - 1,
        "load_pressure": 1 - peak / area_cyl / p_max,
        "volumetric_efficiency": (1 - leak * p_max / q(a)) / MIN_ETA_V - 1,
        "swash_angle": 1 - a / LIMITS["swash"],
        "piston_speed": 1 - 2 * (2 * R * math.tan(a)) * w / (2 * math.pi) / LIMITS["piston_speed"],
        "ligament": (chord - d) / wall - 1,
        "hub": (R - d / 2 - 0.006) / wall - 1,
        "kidney_port": 1 - q(a) / (w_k * (math.pi * R - w_k)) / LIMITS["port_velocity"],
        "slipper_fit": 1 - 2 * r_o / (FIT * chord),
        "natural_frequency": omega_h / (2 * math.pi) / (F_H_RATIO * f) - 1,
        # n V^(1/3), slipper speed w R / cos a, its p v, the bore-mouth pressure: the catalogue envelope defaults
        "speed_size": 1 - w * (N * A * 2 * R * math.tan(a)) ** (1 / 3) / CATALOGUE["speed_size"],
        "slipper_speed": 1 - w * R / math.cos(a) / CATALOGUE["slipper_speed"],
        "slipper_pv": 1 - contact * w * R / math.cos(a) / CATALOGUE["slipper_pv"],
        "side_pressure": 1 - bore_mouth / CATALOGUE["side_pressure"],
    }


@pytest.fixture(scope="module")
def designed():
    from vdesign.sizing import run_design

    study = parse_study(RIG, name="piston_test")
    return study, run_design(study)


def test_the_fluid_viscosity_is_the_one_written_here(designed):
    study, result = designed
    assert result.requirements.viscosity == pytest.approx(MU, rel=1e-12)


def test_the_design_meets_every_constraint_by_the_independent_evaluation(designed):
    _, result = designed
    best = result.best
    assert best.accepted and best.solver_status == "Solve_Succeeded"
    p = result.point_of(best)
    margins = _independent(
        {"d": p.piston_diameter, "R": p.pitch_radius, "a": p.max_angle, "speed": p.speed}, best.count
    )
    assert min(margins.values()) >= -1e-5, margins
    # and the registry's numbers agree with the written-out ones at the optimum
    for name, margin in margins.items():
        assert best.margins[name] == pytest.approx(margin, abs=2e-4), name


def _moves(result, base: dict[str, float], N: int) -> tuple[int, list[dict[str, float]]]:
    """Feasible +-2 % moves of each variable alone and of each pair (feasibility by :func:`_independent`, the
    speed within its box): how many there are, and those that lower the objective."""
    from vdesign.sizing.piston import PistonPoint, piston_objective
    from vdesign.sizing.problem import Params

    obj = piston_objective("mass", result.requirements, result.preq)
    params = Params.of(result.requirements)
    bore = result.point_of(result.best).bore
    f0 = float(obj.fn(PistonPoint(base["d"], base["R"], base["a"], bore, base["speed"]), params, N))
    moves = [{k: s} for k in base for s in (-1.0, 1.0)]
    moves += [{k1: s1, k2: s2} for i, k1 in enumerate(base) for k2 in list(base)[i + 1 :] for s1 in (-1.0, 1.0)
              for s2 in (-1.0, 1.0)]  # fmt: skip
    feasible, better = 0, []
    for move in moves:
        z = {k: v * (1 + 0.02 * move.get(k, 0.0)) for k, v in base.items()}
        if min(_independent(z, N).values()) < 0 or not 900 * math.pi / 30 <= z["speed"] <= 2400 * math.pi / 30:
            continue  # the move leaves the feasible set or the box
        feasible += 1
        if float(obj.fn(PistonPoint(z["d"], z["R"], z["a"], bore, z["speed"]), params, N)) < f0 * (1 - 1e-9):
            better.append(move)
    return feasible, better


def test_no_feasible_two_percent_move_improves_the_objective(designed):
    _, result = designed
    best = result.best
    p = result.point_of(best)
    base = {"d": p.piston_diameter, "R": p.pitch_radius, "a": p.max_angle, "speed": p.speed}
    feasible, better = _moves(result, base, best.count)
    assert feasible >= 2 and better == []  # feasible moves exist (heavier ones), none is lighter
    # the test can fail: from a feasible point 5 % off the optimum (a wider pitch circle) a move is better
    off = dict(base, R=base["R"] * 1.05)
    assert min(_independent(off, best.count).values()) >= 0
    assert {"R": -1.0} in _moves(result, off, best.count)[1]


def test_the_best_count_is_the_fewest_odd_pistons_within_the_tolerance_of_the_lightest(designed):
    # the rule of [design] piston_count_tolerance (10 %): odd counts first (their kinematic ripple is a quarter of
    # the even neighbours'), then the fewest pistons whose mass is within 10 % of the lightest odd count's
    _, result = designed
    accepted = [r for r in result.rows if r.accepted]
    assert [r.count for r in result.rows] == [7, 8, 9]
    odd = [r for r in accepted if r.count % 2]
    lightest = min(r.objective for r in odd)
    expected = min(r.count for r in odd if r.objective <= 1.1 * lightest)
    assert result.best.count == expected
    assert result.best.count % 2 == 1


def test_the_design_verifies_in_closed_loop(designed):
    from vdesign.sizing import run_verification

    study, result = designed
    verification = run_verification(result, study)
    assert verification.passed, verification.failure_reason()
    assert verification.swash and "peak_swash_angle_deg" in verification.to_frame().columns


def test_design_best_is_a_piston_study_that_check_accepts(designed, tmp_path):
    from vdesign.sizing import run_check, write_best_study
    from vdesign.study import load_study

    study, result = designed
    path = write_best_study(result, study, tmp_path / "design_best.toml")
    chosen = load_study(path)
    assert chosen.pump.type == "piston" and chosen.pump.piston_count == result.best.count
    check = run_check(chosen)
    assert check.ok, check.failed
    # the leakage written is C_tp of the gaps (eq 18), read back through the strict parser
    p = result.point_of(result.best)
    assert chosen.pump.leakage_coefficient == pytest.approx(
        _leak(p.piston_diameter, p.pitch_radius, result.best.count), rel=1e-7
    )


# ------------------------------------------------------------------------------------------------ check.csv
PUMP = {"type": "piston", "piston_count": 9, "piston_diameter": "12 mm", "pitch_radius": "28 mm",
        "max_angle": "16 deg", "speed": "1500 rpm", "leakage_coefficient": "5e-13 m^3/(s*Pa)"}  # fmt: skip


def _check_study(tmp_path: Path, pump: dict[str, object]) -> Path:
    import tomli_w

    data = {k: v for k, v in RIG.items() if k != "design"} | {"pump": pump}
    path = tmp_path / "mine.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def test_check_csv_of_a_piston_pump_holds_the_closed_forms(tmp_path):
    import pandas as pd

    out = tmp_path / "out"
    result = runner.invoke(app, ["check", str(_check_study(tmp_path, PUMP)), "-o", str(out), "--no-plots"])
    assert result.exit_code in (0, 1), result.output
    table = pd.read_csv(out / "check.csv").set_index("constraint")
    N, d, R, a, w, C = 9, 0.012, 0.028, math.radians(16.0), 1500 * math.pi / 30, 5e-13
    q = w * N * math.pi * d**2 / 4 * R * math.tan(a) / math.pi  # velocity-control paper eq 16
    assert table.loc["net_flow", "value"] == pytest.approx((q - C * 50e5) * 6e4, rel=1e-8)  # eq 18 at p_max
    assert table.loc["swash_angle", "value"] == pytest.approx(16.0, rel=1e-12)
    assert table.loc["piston_speed", "value"] == pytest.approx(2 * 2 * R * math.tan(a) * w / (2 * math.pi))
    assert table.loc["ligament", "value"] == pytest.approx((2 * R * math.sin(math.pi / 9) - d) * 1e3)
    assert table.loc["volumetric_efficiency", "value"] == pytest.approx((1 - C * 50e5 / q) * 100)
    assert set(table.index) >= {"kidney_port", "slipper_fit", "slipper_pressure", "natural_frequency", "hub"}
    assert list(table.columns) == ["value", "limit", "unit", "sense", "margin_pct", "ok"]


# ------------------------------------------------------------------------------------------- hostile inputs
@pytest.mark.parametrize("count", [0, -3, 1.5])
def test_a_pump_with_no_pistons_is_one_line_exit_2(tmp_path, count):
    result = runner.invoke(app, ["check", str(_check_study(tmp_path, PUMP | {"piston_count": count})), "-o",
                                 str(tmp_path / "o")])  # fmt: skip
    assert result.exit_code == 2, result.output
    assert "piston_count" in result.output and result.output.count("\n") == 1, result.output


@pytest.mark.parametrize("counts", [[0, 9], [2, 9], [9, 7], [7, 40]])
def test_a_design_over_impossible_piston_counts_is_one_line_exit_2(tmp_path, counts):
    import tomli_w

    path = tmp_path / "d.toml"
    path.write_text(tomli_w.dumps(RIG | {"design": RIG["design"] | {"piston_counts": counts}}))
    result = runner.invoke(app, ["design", str(path), "-o", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    assert "piston_counts" in result.output and result.output.count("\n") == 1, result.output


@pytest.mark.parametrize("angle", ["46 deg", "80 deg", "89.9 deg"])
def test_design_bounds_beyond_45_degrees_of_swash_are_refused(angle):
    with pytest.raises(StudyError, match=r"^design\.max_angle\[1\]: .*45 deg"):
        parse_study(RIG | {"design": RIG["design"] | {"max_angle": ["3 deg", angle]}})


@pytest.mark.parametrize("angle", ["31 deg", "80 deg"])
def test_a_swash_limit_beyond_30_degrees_is_refused(angle):
    with pytest.raises(StudyError, match=r"^requirements\.swash_angle_limit: "):
        parse_study(RIG | {"requirements": RIG["requirements"] | {"swash_angle_limit": angle}})


def test_a_pump_at_80_degrees_of_swash_fails_its_swash_limit(tmp_path):
    import pandas as pd

    out = tmp_path / "o"
    result = runner.invoke(app, ["check", str(_check_study(tmp_path, PUMP | {"max_angle": "80 deg"})), "-o", str(out),
                                 "--no-plots"])  # fmt: skip
    assert result.exit_code == 1, result.output
    table = pd.read_csv(out / "check.csv").set_index("constraint")
    assert not table.loc["swash_angle", "ok"] and table.loc["swash_angle", "value"] == pytest.approx(80.0)
    assert "swash_angle" in result.output.splitlines()[-1]


def test_a_stator_travel_in_metres_is_refused_for_a_piston_design():
    from vdesign.sizing import run_design

    study = parse_study(RIG | {"stator": RIG["stator"] | {"travel": "1 mm"}})
    with pytest.raises(StudyError, match=r"^stator\.travel: "):
        run_design(study)


def test_a_requirement_no_piston_pump_meets_names_its_constraint():
    from vdesign.sizing import run_design
    from vdesign.sizing.solve import InfeasibleRequirement

    # the slipper's contact pressure (1 - beta) p / (2 beta ln(1/k)) is fixed by p and the balance ratio:
    # at 50 bar, beta = 0.6 and the pocket ratio 0.6 it is 0.4 x 50 bar / (1.2 ln(1/0.6)) = 3.263 MPa, above a
    # 1 MPa limit for any geometry
    req = RIG["requirements"] | {"slipper_balance": 0.6, "slipper_pressure_limit": "1 MPa"}
    with pytest.raises(InfeasibleRequirement, match=r"slipper_pressure is 3\.263 MPa.*for any geometry"):
        run_design(parse_study(RIG | {"requirements": req}))
    assert 0.4 * 50e5 / (2 * 0.6 * math.log(1 / POCKET)) == pytest.approx(3.2625e6, rel=1e-4)


# ------------------------------------------------------------------------------------------------- physics
@settings(max_examples=30, deadline=None)
@given(r_o=st.floats(1e-3, 0.05), kappa=st.floats(0.1, 0.95))
def test_the_pad_force_is_the_integral_of_its_pressure(r_o, kappa):
    from vdesign.pumps.piston_block import pad_force

    r_i, p = kappa * r_o, 1e7
    land, _ = quad(lambda r: p * math.log(r_o / r) / math.log(r_o / r_i) * 2 * math.pi * r, r_i, r_o)
    assert float(pad_force(p, r_o, r_i)) == pytest.approx(p * math.pi * r_i**2 + land, rel=1e-9)


@settings(max_examples=30, deadline=None)
@given(N=st.integers(3, 15), R=st.floats(0.005, 0.1), d=st.floats(0.001, 0.03))
def test_the_ligament_is_the_distance_between_neighbouring_bores(N, R, d):
    from vdesign.pumps.piston_block import bore_ligament

    centres = R * np.exp(2j * np.pi * np.arange(N) / N)
    assert float(bore_ligament(d, R, N)) == pytest.approx(abs(centres[1] - centres[0]) - d, rel=1e-9, abs=1e-15)


@settings(max_examples=20, deadline=None)
@given(R=st.floats(0.005, 0.1), angle=st.floats(0.01, 0.6), rpm=st.floats(300, 4000))
def test_the_mean_piston_speed_is_the_mean_of_its_kinematics(R, angle, rpm):
    from vdesign.pumps.piston_block import mean_piston_speed

    w = rpm * math.pi / 30
    # the piston at shaft angle phi sits at R tan(a) (1 - cos phi): its speed w R tan(a) |sin phi|
    mean, _ = quad(lambda phi: w * R * math.tan(angle) * abs(math.sin(phi)), 0, 2 * math.pi, limit=200)
    assert float(mean_piston_speed(R, angle, w)) == pytest.approx(mean / (2 * math.pi), rel=1e-8)


@settings(max_examples=20, deadline=None)
@given(d=st.floats(0.002, 0.04), angle=st.floats(0.0, 0.5), beta=st.floats(0.6, 1.0))
def test_the_slipper_carries_its_balance_share_of_the_piston_force(d, angle, beta):
    from vdesign.pumps.piston_block import pad_force, slipper_radius

    r_o = float(slipper_radius(d, angle, beta, POCKET))
    force = 1e7 * math.pi * d**2 / 4 / math.cos(angle)  # p A / cos a on the swashplate
    assert float(pad_force(1e7, r_o, POCKET * r_o)) == pytest.approx(beta * force, rel=1e-9)


def test_the_shipped_piston_study_designs_and_verifies(tmp_path):
    out = tmp_path / "o"
    result = runner.invoke(app, ["design", str(STUDIES / "piston_design.toml"), "-o", str(out), "--no-plots"])
    assert result.exit_code == 0, result.output
    assert "piston counts" in result.output
    for name in ("design.csv", "design_best.toml", "verify.csv", "sensitivity.csv", "design_drive.csv"):
        assert (out / name).exists()
    import pandas as pd

    pump = pd.read_csv(out / "design_pump.csv")
    assert pump["mass_kg"].iloc[0] > 0 and pump["mechanical_efficiency_pct"].iloc[0] < 100
    # check of the design_best.toml it wrote: the drive and its motor rows
    checked = tmp_path / "c"
    result = runner.invoke(app, ["check", str(out / "design_best.toml"), "-o", str(checked), "--no-plots"])
    assert result.exit_code == 0, result.output
    rows = set(pd.read_csv(checked / "check.csv")["constraint"])
    assert {"motor_thermal", "motor_peak", "motor_speed", "speed_size", "slipper_lift_off"} <= rows
    assert (checked / "drive.csv").exists()


def test_a_sweep_of_piston_designs_runs(tmp_path):
    import pandas as pd
    import tomli_w

    data = RIG | {"design": RIG["design"] | {"piston_counts": [7, 7], "speed": None}}
    data = {k: ({kk: vv for kk, vv in v.items() if vv is not None} if isinstance(v, dict) else v)
            for k, v in data.items()}  # fmt: skip
    data["sweep"] = {"axes": {"requirements.frequency": ["0.6 Hz", "0.8 Hz"]}}
    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(data))
    out = tmp_path / "o"
    result = runner.invoke(app, ["sweep", str(path), "-o", str(out), "--executor", "serial"])
    assert result.exit_code == 0, result.output
    sweep = pd.read_csv(out / "sweep.csv")
    assert list(sweep["status"]) == ["ok", "ok"]
    assert (sweep["piston_count"] == 7).all() and sweep["verify_pass"].all()
    # the slower duty needs less flow: a smaller displacement (velocity-control paper eq 15)
    assert sweep["displacement_cm3_rev"].iloc[0] < sweep["displacement_cm3_rev"].iloc[1]


def test_the_pump_cylinder_plant_takes_the_piston_pump_linearised(tmp_path):
    from vdesign.assemble import pump_plant_from_study
    from vdesign.study import load_study

    params = pump_plant_from_study(load_study(_check_study(tmp_path, PUMP)))
    N, d, R, w = 9, 0.012, 0.028, 1500 * math.pi / 30
    # dQ/da at a = 0 of velocity-control paper eq 16, omega N A R / pi; the leakage coefficient C_tp of eq 18 as the
    # study gives it
    assert params.pump_constant == pytest.approx(w * N * math.pi * d**2 / 4 * R / math.pi, rel=1e-12)
    assert params.leakage_coefficient == pytest.approx(5e-13, rel=1e-12)
    assert params.stator.travel == pytest.approx(math.radians(16.0), rel=1e-12)  # the swash angle is the travel


def test_a_free_speed_is_refused_for_a_vane_design():
    from vdesign.sizing import run_design

    # the vane pump's NLP has no speed variable: bounds on it would be ignored, so they are an error
    data = tomllib.loads((STUDIES / "prototype_design.toml").read_text())
    data["design"]["speed"] = ["1000 rpm", "2000 rpm"]
    with pytest.raises(StudyError, match=r"^design\.speed: "):
        run_design(parse_study(data))


@settings(max_examples=13, deadline=None)
@given(N=st.integers(3, 15))
def test_the_kinematic_ripple_is_the_one_the_pistons_deliver(N):
    from vdesign.pumps.piston import piston_flow_ripple
    from vdesign.pumps.piston_block import kinematic_ripple

    # the summed delivery of N pistons over one revolution (vdesign.pumps.piston, numbers only), any geometry
    numeric = piston_flow_ripple(0.25, N, 7e-5, 0.03, 150.0, n_angles=40 * 360).amplitude_pct / 100
    assert float(kinematic_ripple(N)) == pytest.approx(numeric, rel=1e-6)


def test_a_tight_ripple_limit_leaves_only_odd_piston_counts():
    from vdesign.sizing import run_design

    # odd counts ripple pi/(2N) tan(pi/(4N)): 2.5 % at 7, 1.5 % at 9; even ones 7.8 % at 8 (closed form above)
    data = RIG | {"requirements": RIG["requirements"] | {"ripple_limit": "3 %"}}
    result = run_design(parse_study(data))
    assert {r.count: r.accepted for r in result.rows} == {7: True, 8: False, 9: True}
    assert result.rows[1].status == "infeasible"


# ------------------------------------------------------------------------------------- drive, speed, API
def test_the_drive_predicts_the_simulated_shaft_torque(designed):
    # the drive's rms and peak torque over the duty (loss model at the requirement's sine) against the closed-loop
    # run of design_best.toml (the verification's duty): its shaft power over w after the first second; within 5 %
    from vdesign.assemble import run_study
    from vdesign.sizing import run_check
    from vdesign.sizing.verify import best_study

    study, result = designed
    chosen = best_study(result, study)
    drive = run_check(chosen).drive
    assert drive is not None and drive.speed == pytest.approx(result.point_of(result.best).speed, rel=1e-12)
    sim = run_study(chosen)
    assert sim.ok, sim.message
    mask = sim.time >= 1.0
    torque = sim.outputs["shaft_power"][mask] / drive.speed
    assert drive.torque_rms == pytest.approx(float(np.sqrt(np.mean(torque**2))), rel=0.05)
    assert drive.torque_peak == pytest.approx(float(np.max(np.abs(torque))), rel=0.05)


@pytest.fixture(scope="module")
def free_speed():
    from vdesign.sizing import run_design

    rig = dict(RIG, design=dict(RIG["design"], speed=["500 rpm", "30000 rpm"], piston_counts=[5, 11]))
    return run_design(parse_study(rig, name="piston_free_speed"))


def test_with_the_speed_free_the_design_stays_within_the_catalogue_speed(free_speed):
    # n V^(1/3) <= 9120 rpm cm (the A10VSO series' fit, test_piston.py), computed here from the design's columns,
    # and the speed well below the 30000 rpm bound
    frame = free_speed.to_frame()
    best = frame[frame["best"]].iloc[0]
    assert best["speed_rpm"] * best["displacement_cm3_rev"] ** (1 / 3) <= 9120 * (1 + 1e-5)
    assert best["speed_rpm"] < 20000
    assert "speed_rpm<=max" not in best["binding"]


def test_the_count_is_odd_and_not_the_top_of_the_range_when_the_mass_barely_falls(free_speed):
    frame = free_speed.to_frame()
    accepted = frame[frame["accepted"]]
    best = frame[frame["best"]].iloc[0]
    assert best["piston_count"] % 2 == 1
    lightest_odd = accepted[accepted["piston_count"] % 2 == 1]["objective_g"].min()
    assert best["objective_g"] <= 1.1 * lightest_odd
    if best["piston_count"] == accepted["piston_count"].max():  # the top only when nothing fewer is close
        fewer = accepted[(accepted["piston_count"] % 2 == 1) & (accepted["piston_count"] < best["piston_count"])]
        assert (fewer["objective_g"] > 1.1 * lightest_odd).all()


@settings(max_examples=40, deadline=None)
@given(masses=st.lists(st.floats(0.5, 50.0), min_size=1, max_size=9), tol=st.floats(0.0, 0.5))
def test_the_count_rule_on_any_rows(masses, tol):
    from types import SimpleNamespace

    from vdesign.sizing.piston import choose_count

    rows = [SimpleNamespace(count=5 + i, objective=m) for i, m in enumerate(masses)]
    chosen = choose_count(rows, tol)
    pool = [r for r in rows if r.count % 2] or rows
    best = min(r.objective for r in pool)
    assert chosen in pool and chosen.objective <= best * (1 + tol)
    assert all(r.count >= chosen.count for r in pool if r.objective <= best * (1 + tol))


def test_a_piston_design_with_the_motor_catalogue_meets_its_motor(tmp_path):
    from vdesign.sizing import run_check, run_design
    from vdesign.sizing.verify import best_study

    rig = dict(RIG, design=dict(RIG["design"], motor="catalogue"))
    study = parse_study(rig, name="piston_motor")
    result = run_design(study)
    names = {c.name for c in result.constraints}
    assert {"motor_thermal", "motor_peak", "motor_speed"} <= names
    check = run_check(best_study(result, study))
    assert check.ok, check.failed
    assert check.drive is not None and check.drive.motor is not None


def test_the_api_designs_a_piston_pump():
    import vdesign.api as vd

    outcome = vd.design(parse_study(RIG, name="piston_api"), verify=False)
    assert outcome.pump == "piston" and outcome.count in (7, 9)
    assert math.isnan(outcome.stator_radius) and 0.0 < outcome.piston_diameter < 0.04
    assert outcome.best_study.pump.type == "piston" and outcome.mass > 0


def test_vdesign_robust_samples_a_piston_pump(tmp_path):
    import tomli_w

    rig = dict(RIG, pump=dict(PUMP), name="piston_robust")
    rig.pop("design")
    rig["uncertainty"] = {"samples": 6, "method": "lhs", "seed": 3,
                          "inputs": {"pump.piston_diameter": {"tol": ["-5 um", "0 um"]}}}  # fmt: skip
    path = tmp_path / "robust.toml"
    path.write_text(tomli_w.dumps(rig))
    out = tmp_path / "o"
    result = runner.invoke(app, ["robust", str(path), "-o", str(out), "--no-plots"])
    assert result.exit_code == 0, result.output
    import pandas as pd

    frame = pd.read_csv(out / "robust.csv")
    assert len(frame) == 6 and "pass_slipper_lift_off" in frame.columns and "rms_torque_Nm" in frame.columns


def test_check_writes_the_lift_off_and_side_pressure_of_the_closed_forms(tmp_path):
    import pandas as pd
    import tomli_w

    N, d, R, a, w = 9, 0.012, 0.028, math.radians(16.0), 1500 * math.pi / 30
    A, guide, stroke = math.pi * d**2 / 4, GUIDE * d, 2 * R * math.tan(a)
    r_o = d / 2 * math.sqrt(2 * 0.95 * math.log(1 / POCKET) / ((1 - POCKET**2) * math.cos(a)))
    # a hollow piston (half solid) over guide and stroke, a steel slipper disc 0.4 d thick: 7850 kg/m^3
    mass = 7850 * (A * (guide + stroke) * 0.5 + math.pi * r_o**2 * 0.4 * d)
    tables = []
    for retainer in ("0 N", "100 N"):
        data = {k: v for k, v in RIG.items() if k != "design"} | {"pump": PUMP}
        data["requirements"] = dict(data["requirements"], retainer_force=retainer)
        path = tmp_path / f"lift_{retainer[0]}.toml"
        path.write_text(tomli_w.dumps(data))
        out = tmp_path / f"o{retainer[0]}"
        result = runner.invoke(app, ["check", str(path), "-o", str(out), "--no-plots"])
        assert result.exit_code in (0, 1), result.output
        tables.append(pd.read_csv(out / "check.csv").set_index("constraint"))
    lift = tables[0].loc["slipper_lift_off"]
    assert lift["value"] == pytest.approx(mass * w**2 * R * math.tan(a), rel=1e-8)
    assert tables[1].loc["slipper_lift_off", "limit"] - lift["limit"] == pytest.approx(100.0, abs=1e-5)  # 9 digits
    side = 50e5 * A * math.tan(a) * (1 + stroke / guide) / (d * guide)  # at p_max 50 bar
    assert tables[0].loc["side_pressure", "value"] == pytest.approx(side * 1e-6, rel=1e-8)  # check.csv keeps 9 digits
    assert tables[0].loc["speed_size", "value"] == pytest.approx(
        w * (N * A * stroke) ** (1 / 3), rel=1e-8
    )  # check.csv keeps 9 digits


@pytest.mark.parametrize(
    ("section", "key", "value"),
    [("requirements", "speed_size_limit", "-1 m/s"), ("requirements", "slipper_pv_limit", "0 Pa*m/s"),
     ("requirements", "retainer_force", "-5 N"), ("requirements", "side_pressure_limit", "3 m"),
     ("design", "piston_count_tolerance", 1.5)],
)  # fmt: skip
def test_a_bad_piston_limit_is_one_line_exit_2(tmp_path, section, key, value):
    import tomli_w

    data = dict(RIG)
    data[section] = dict(data[section], **{key: value})
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data))
    result = runner.invoke(app, ["design", str(path), "-o", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert key in result.output and "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) == 1
