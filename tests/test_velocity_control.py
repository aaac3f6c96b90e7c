"""Velocity loops, the stepper-driven swashplate and load profiles.

Every expected value is computed here from a closed form or an independent computation, named at each test:
the stepper's trapezoidal motion and its missed steps from the drive's stated rules (vdesign.pumps.stepper),
the steady-state velocity error of a proportional loop from the linear closed loop at steady state, the rise time
of a first-order response (ln 9 tau = 2.197 tau) and the overshoot of a second-order one (exp(-pi z/sqrt(1-z^2))).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from vdesign.assemble import setup_from_study
from vdesign.cli import app
from vdesign.control.velocity import velocity_metrics
from vdesign.load_profile import ForceProfile, ProfileError, profile_force
from vdesign.pumps.piston import SwashplateParameters
from vdesign.pumps.stepper import Stepper, stepper_update
from vdesign.simulation import simulate
from vdesign.study import StudyError, load_study, parse_study
from vdesign.trajectory import Trajectory, sample

STUDIES = Path(__file__).resolve().parent.parent / "studies"


def _drive(stepper: Stepper, target: float, samples: int, dt: float, swash=None, dp: float = 0.0):
    state = (0.0, 0.0, 0.0, 0.0)
    rotor = []
    for _ in range(samples):
        state, _ = stepper_update(stepper, state, target, dp, dt, swash, math.radians(20.0))
        rotor.append(state[2])
    return np.array(rotor), state


# ----------------------------------------------------------------------------------------------- stepper
@settings(max_examples=25, deadline=None)
@given(
    rate=st.floats(200.0, 4000.0),
    accel=st.floats(2e3, 1e5),
    step_deg=st.sampled_from([0.0140625, 0.028125, 0.05625]),
)
def test_a_stepper_that_cannot_follow_moves_at_its_rate_limit(rate, accel, step_deg):
    """A target beyond reach in the window: the rotor accelerates at alpha_max to r_max and cruises there, so after
    ``t`` it has made ``r_max (t - r_max / (2 alpha_max))`` steps (the trapezoid's area, closed form), within the
    discretisation of one sample's acceleration and one step of rounding. The window ends before the drive must
    brake for the target (``r_max^2 / alpha_max`` steps short of it, twice the braking distance)."""
    dt = 1e-3
    st_ = Stepper(math.radians(step_deg), rate, accel, holding_torque=1.0)
    far = math.radians(19.0)
    t_acc = rate / accel
    budget = round(19.0 / step_deg) - rate * rate / accel - 2.0 * rate * dt - 2.0
    assume(budget > 0.05 * rate)
    samples = int(min(0.5, budget / rate + t_acc / 2.0) / dt)
    rotor, state = _drive(st_, far, samples, dt)
    t = samples * dt
    if t > t_acc + dt:
        expected = rate * (t - t_acc / 2.0)
        assert state[1] == pytest.approx(rate, rel=1e-9)  # cruising at the rate limit
    else:
        expected = 0.5 * accel * t * t
    # the discrete ramp runs one sample ahead of the continuous one: at most r_max dt + a dt^2 more, one step rounding
    assert abs(rotor[-1] - expected) <= rate * dt + accel * dt * dt + 1.0
    steps = np.diff(np.concatenate([[0.0], rotor]))
    assert np.all(steps <= rate * dt + 1.0)  # never more pulses in a sample than the rate allows (plus rounding)


@pytest.mark.parametrize(("target_deg", "step_deg"), [(5.0, 0.225), (12.0, 1.8), (-7.3, 0.9)])
def test_a_stepper_stops_on_the_quantised_target(target_deg, step_deg):
    """Within reach, the rotor comes to rest on round(target/step) steps (the quantisation, closed form), without
    passing it."""
    st_ = Stepper(math.radians(step_deg), 1000.0, 2e4, holding_torque=1.0)
    rotor, state = _drive(st_, math.radians(target_deg), 2000, 1e-3)
    n = round(target_deg / step_deg)
    assert rotor[-1] == n
    assert np.all(np.abs(rotor) <= abs(n))
    assert state[3] == 0.0  # no moment, nothing missed


@pytest.mark.parametrize(("rate", "accel", "inertia"), [(800.0, 2e4, 0.2), (2000.0, 5e4, 0.05)])
def test_a_stepper_loses_the_steps_of_its_acceleration_when_the_inertia_torque_exceeds_holding(rate, accel, inertia):
    """Swashplate inertia only (eq 14 with every other constant zero): accelerating needs ``J alpha_max step``; above
    the holding torque every pulse sent while accelerating is missed, and cruising (no torque) loses none. The
    driver's pulses during the ramp: ``rate_k = k alpha dt``, ``n_K = alpha dt^2 K (K + 1) / 2`` with
    ``K = r_max / (alpha dt)`` (the drive's rules, summed here), so the rotor ends ``round(n_K)`` behind the driver."""
    dt = 1e-3
    step = math.radians(0.05625)  # 1.8 deg at 1/32: the 19 deg target is far beyond the ramp and its braking
    torque = inertia * accel * step
    hold = 0.5 * torque  # below what the acceleration needs
    swash = SwashplateParameters(inertia, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    st_ = Stepper(step, rate, accel, holding_torque=hold)
    k_ramp = round(rate / (accel * dt))
    assert abs(k_ramp - rate / (accel * dt)) < 1e-9  # whole samples of ramp in these cases
    n_ramp = accel * dt * dt * k_ramp * (k_ramp + 1) / 2.0
    samples = k_ramp + 5  # five samples of cruise after the ramp
    rotor, state = _drive(st_, math.radians(19.0), samples, dt, swash)
    assert state[3] == round(n_ramp)
    assert state[0] - rotor[-1] == pytest.approx(round(n_ramp), abs=1.0)  # the driver does not know: it is ahead


def test_a_static_moment_above_holding_back_drives_the_swashplate():
    """Pressure torque K_p1 dp above the holding torque at rest: every sample the plate is pushed back
    max(1, round(r_max dt)) steps in the direction of the moment (opposite to T_d), each counted missed."""
    dt = 1e-3
    swash = SwashplateParameters(0.0, 0.0, 0.0, 1e-7, 0.0, 0.0, 0.0)  # T_d = -K_p1 dp at a >= 0
    st_ = Stepper(math.radians(0.225), 3000.0, 1e5, holding_torque=0.5)
    dp = 100e5  # T_d = -1 N m: the plate is pushed to +a... by -T_d = +1 N m, twice the holding torque
    state = (0.0, 0.0, 0.0, 0.0)
    for _ in range(4):
        state, torque = stepper_update(st_, state, 0.0, dp, dt, swash, math.radians(17.0))
    back = max(1, round(3000.0 * dt))
    assert state[2] == 4 * back  # T_d < 0: the moment turns the plate towards +a
    assert state[3] == 4 * back


# ------------------------------------------------------------------------------------------- velocity metrics
@settings(max_examples=30, deadline=None)
@given(tau=st.floats(0.01, 3.0), level=st.floats(-2.0, 2.0).filter(lambda v: abs(v) > 1e-3))
def test_first_order_velocity_metrics_match_the_closed_form(tau, level):
    """``v = V (1 - exp(-t/tau))``: rise time ln(0.9/0.1) tau = 2.197 tau, no overshoot, steady-state error the
    mean of ``V exp(-t/tau)`` over the last tenth, rms the closed-form integral."""
    t_end = 8.0 * tau
    t = np.linspace(0.0, t_end, 40001)
    v = level * (1.0 - np.exp(-t / tau))
    m = velocity_metrics(t, v, np.full_like(t, level))
    assert m.rise_time == pytest.approx(math.log(9.0) * tau, rel=1e-3)
    assert m.overshoot_pct == 0.0
    a = 0.9 * t_end
    steady = level * tau * (math.exp(-a / tau) - math.exp(-t_end / tau)) / (t_end - a)
    assert m.steady_state_error == pytest.approx(steady, rel=1e-3, abs=1e-12)
    rms = abs(level) * math.sqrt(tau / 2.0 * (1.0 - math.exp(-2.0 * t_end / tau)) / t_end)
    assert m.rms_error == pytest.approx(rms, rel=1e-3)


@pytest.mark.parametrize("zeta", [0.2, 0.5, 0.7])
def test_second_order_overshoot_matches_the_closed_form(zeta):
    """Step response of ``w^2/(s^2 + 2 z w s + w^2)``: overshoot ``exp(-pi z / sqrt(1 - z^2))`` (closed form), the
    response by scipy.signal.step (an independent computation)."""
    from scipy.signal import lti, step

    w = 2.0 * math.pi
    t = np.linspace(0.0, 10.0, 20001)
    _, y = step(lti([w * w], [1.0, 2.0 * zeta * w, w * w]), T=t)
    m = velocity_metrics(t, 0.05 * y, np.full_like(t, 0.05))
    assert m.overshoot_pct == pytest.approx(100.0 * math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta**2)), rel=1e-3)


def test_velocity_reference_integrates_to_the_position_reference():
    """A velocity ramp from 0 to V over T_r from t_0: the position is ``V (t - t_0)^2 / (2 T_r)`` on the ramp and
    ``V (T_r/2 + t - t_0 - T_r)`` after (closed form), from ``origin``."""
    traj = Trajectory(kind="ramp", amplitude=0.03, rise_time=2.0, start=1.0, duration=6.0, quantity="velocity",
                      origin=-0.05)  # fmt: skip
    t = np.array([0.5, 2.0, 3.0, 5.0])
    ref = sample(traj, t)
    tau = np.maximum(t - 1.0, 0.0)
    expected = np.where(tau < 2.0, 0.03 * tau**2 / 4.0, 0.03 * (1.0 + tau - 2.0)) - 0.05
    assert np.allclose(ref.position, expected, atol=1e-8)
    assert np.allclose(ref.velocity, 0.03 * np.minimum(tau / 2.0, 1.0))


# ------------------------------------------------------------------------------------------------ load profiles
@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-5e3, 5e3)), min_size=1, max_size=8, unique_by=lambda p: p[0])
)
def test_profile_force_is_linear_interpolation_with_constant_ends(points):
    """Strictly increasing abscissae: the force equals numpy.interp's (an independent implementation)."""
    points = sorted(points)
    xs = tuple(p[0] for p in points)
    fs = tuple(p[1] for p in points)
    prof = ForceProfile("position", xs, fs)
    probe = np.linspace(min(xs) - 10.0, max(xs) + 10.0, 97)
    assert np.allclose(profile_force(prof, 0.0, probe), np.interp(probe, xs, fs), rtol=1e-12, atol=1e-9)


def test_profile_steps_and_bad_tables():
    """Two points at one time are a jump; decreasing times and mismatched lengths are refused."""
    prof = ForceProfile("time", (0.0, 2.0, 2.0), (10.0, 10.0, -40.0))
    assert [float(profile_force(prof, t, 0.0)) for t in (1.999, 2.0, 9.0)] == [10.0, -40.0, -40.0]
    for bad in (("time", (1.0, 0.0), (0.0, 1.0)), ("time", (0.0, 1.0), (0.0,)), ("time", (1.0, 1.0, 1.0), (0, 1, 2))):
        with pytest.raises(ProfileError):
            ForceProfile(*bad)  # type: ignore[arg-type]


# ------------------------------------------------------------------------------------ the loop under a load step
def _loop_study(kp: float, ki: float, bore: str, load_step: float, leakage: str) -> dict:
    """A piston-pump cylinder of our own (not the velocity-control paper's rig), velocity P or PI loop, a load step at 2
    s."""
    return {
        "pump": {"type": "piston", "piston_count": 9, "piston_diameter": "8 mm", "pitch_radius": "25 mm",
                 "max_angle": "15 deg", "speed": "1500 rpm", "leakage_coefficient": leakage},
        "fluid": {"preset": "iso-vg-32"},
        "cylinder": {"bore": bore, "rod": "18 mm", "stroke": "400 mm", "initial_position": "-150 mm",
                     "precharge": "60 bar"},
        "load": {"mass": "25 kg", "viscous": "800 N*s/m", "profile": {"time": ["0 s", "2 s", "2 s"],
                                                                       "force": ["0 N", "0 N", f"{load_step} N"]}},
        "controller": {"type": "pid", "tuning": "given", "kp": kp, "ki": ki, "error_scale": "10 mm/s"},
        "sensor": {"velocity_filter": "first-order", "velocity_cutoff": "20 Hz"},
        "trajectory": {"quantity": "velocity", "type": "step", "amplitude": "40 mm/s", "duration": "5 s",
                       "start": "0.2 s"},
        "simulation": {"control_rate": "500 Hz"},
    }  # fmt: skip


@pytest.mark.parametrize(("bore", "load_step", "leakage"), [("50 mm", 4000.0, "2e-11 m^3/(s*Pa)"),
                                                            ("36 mm", -2500.0, "5e-11 m^3/(s*Pa)")])  # fmt: skip
def test_proportional_velocity_loop_error_under_a_load_step_is_the_linear_closed_loop_value(bore, load_step, leakage):
    """P loop, ideal actuator: at steady state ``a v = k_p y - L_f dp`` with ``a dp = F + b v`` and
    ``y = Y kp (v_r - v)/e_s`` (the full stroke Y), so ``v = (G v_r - L_f F / a^2) / (1 + G + L_f b / a^2)``,
    ``G = k_p Y kp / (e_s a)``: computed here from the study's numbers, against the simulated velocity at the end."""
    data = _loop_study(0.1, 0.0, bore, load_step, leakage)
    setup = setup_from_study(parse_study(data, name="p-loop"))
    result = simulate(setup)
    assert result.ok
    p = setup.params
    a = p.cylinder.area_a
    k_p, travel, lf, b = p.pump_constant, p.stator.travel, p.leakage_coefficient, p.load.viscous
    g = k_p * travel * 0.1 / (0.01 * a)
    v_r = 0.04
    v_ss = (g * v_r - lf * load_step / a**2) / (1.0 + g + lf * b / a**2)
    v_before = (g * v_r) / (1.0 + g + lf * b / a**2)

    # the pump moves mass: its outlet receives less than it swept by the precompression share ~ dp/B of its flow
    # a v + L_f dp (vdesign.hydraulics.density), which the incompressible form leaves out; on v that share is
    # (a v + L_f dp)/(a v) dp/B, taken twice (the gap's flow is at its own side's density too)
    def share(v: float, force: float) -> float:
        dp = (force + b * v) / a
        return 2.0 * abs((a * v + lf * dp) / (a * v)) * abs(dp) / p.bulk_modulus

    tail = result.time > 4.5
    assert np.mean(result.outputs["velocity"][tail]) == pytest.approx(v_ss, rel=2e-3 + share(v_ss, load_step))
    before = (result.time > 1.6) & (result.time < 2.0)
    assert np.mean(result.outputs["velocity"][before]) == pytest.approx(v_before, rel=2e-3 + share(v_before, 0.0))
    assert abs(v_ss - v_before) > 0.02 * v_r  # the load step does change it (the test can fail)


def test_integral_action_removes_the_load_steps_velocity_error():
    """PI loop: the linear closed loop's steady-state error under a load step is zero (type-1 loop)."""
    result = simulate(setup_from_study(parse_study(_loop_study(0.1, 2.0, "50 mm", 4000.0, "2e-11 m^3/(s*Pa)"))))
    assert result.ok
    tail = result.time > 4.5
    assert abs(np.mean(result.outputs["velocity"][tail]) - 0.04) < 2e-4
    assert abs(result.summary().extra["velocity_steady_state_error_mm_s"]) < 0.2


def test_noise_is_seeded_and_changes_the_measurement_only():
    """The same seed gives the same run (bytes); a different seed another; the plant's position is not noisy."""
    data = _loop_study(0.1, 2.0, "50 mm", 0.0, "2e-11 m^3/(s*Pa)")
    data["trajectory"]["duration"] = "1 s"
    data["sensor"]["position_noise"] = "0.02 mm"
    runs = [simulate(setup_from_study(parse_study(data | {"simulation": {"control_rate": "500 Hz", "seed": s}})))
            for s in (3, 3, 4)]  # fmt: skip
    assert runs[0].states.tobytes() == runs[1].states.tobytes()
    assert runs[0].states.tobytes() != runs[2].states.tobytes()
    assert np.all(np.abs(np.diff(runs[0].position)) < 1e-3)  # the plant moves smoothly (~0.1 mm a sample)


# ----------------------------------------------------------------------------------------- studies and hostile
@pytest.mark.parametrize("name", ["velocity_pump", "velocity_valve", "velocity_valve_noload"])
def test_the_velocity_control_studies_run_and_print_velocity_metrics(name, tmp_path):
    short = tmp_path / f"{name}.toml"
    short.write_text(f'extends = "{(STUDIES / f"{name}.toml").as_posix()}"\n[trajectory]\nduration = "2.5 s"\n')
    result = CliRunner().invoke(app, ["simulate", str(short), "-o", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    assert "velocity_rise_time_s" in result.output
    import pandas as pd

    summary = pd.read_csv(tmp_path / "out" / "summary.csv")
    assert summary["status"][0] == "ok"
    assert ("missed_steps" in summary.columns) == (name == "velocity_pump")


HOSTILE = [
    (
        {
            "controller": {
                "type": "smc",
                "tuning": "auto",
                "kp": None,
                "ki": None,
                "kd": None,
                "derivative_filter": None,
            }
        },
        "controller.type",
    ),
    ({"controller": {"type": "smc", "tuning": "auto"}}, "controller: kp"),  # the pid's gains under another law
    ({"controller": {"error_scale": None}}, "controller.error_scale"),
    ({"sensor": {"velocity_cutoff": "400 Hz"}}, "sensor.velocity_cutoff"),
    ({"sensor": {"velocity_filter": None}}, "sensor.velocity_filter"),
    ({"trajectory": {"amplitude": "40 mm"}}, "trajectory"),
    ({"trajectory": {"duration": "60 s"}}, "trajectory.duration"),
    ({"swashplate": {"step_angle": "1 deg"}}, "swashplate"),
    ({"load": {"profile": {"time": ["2 s", "1 s"], "force": ["0 N", "1 N"]}}}, "load.profile[0]"),
    ({"load": {"profile": {"file": "nowhere.csv"}}}, "load.profile[0].file"),
    ({"load": {"profile": {"file": "."}}}, "load.profile[0].file: a folder"),  # the study's folder, not a table
]


@pytest.mark.parametrize(("change", "key"), HOSTILE)
def test_hostile_inputs_are_one_line_naming_the_key(change, key):
    data = _loop_study(0.1, 2.0, "50 mm", 100.0, "2e-11 m^3/(s*Pa)")
    for section, values in change.items():
        for k, v in values.items():
            if v is None:
                data[section].pop(k, None)
            else:
                data.setdefault(section, {})[k] = v
    with pytest.raises(StudyError) as exc:
        setup_from_study(parse_study(data, name="hostile"))
    message = str(exc.value)
    assert "\n" not in message
    assert message.startswith(key), message


def test_profile_csv_file_with_units_in_the_column_names(tmp_path):
    """A CSV of position_mm and force_kN reads in SI (mm -> m, kN -> N), and a bad cell names its line."""
    from vdesign.load_profile import read_profile_csv

    path = tmp_path / "load.csv"
    path.write_text("position_mm,force_kN\n-100,0\n0,1.5\n100,1.5\n")
    prof = read_profile_csv(path)
    assert prof.axis == "position" and prof.points == (-0.1, 0.0, 0.1) and prof.forces == (0.0, 1500.0, 1500.0)
    path.write_text("position_mm,force_kN\n-100,0\n0,lots\n")
    with pytest.raises(ProfileError, match="line 3"):
        read_profile_csv(path)
    path.write_text("time_s,torque_N_m\n0,1\n")
    with pytest.raises(ProfileError, match="force_<unit>"):
        read_profile_csv(path)


# ------------------------------------------------------------------------------------- design requirements
def _design_study(profile: dict) -> dict:
    """A vane-pump design duty of our own (not the thesis rig) with a load profile over position."""
    return {
        "pump": {"speed": "3000 rpm"},
        "fluid": {"preset": "iso-vg-46"},
        "cylinder": {"bore": "32 mm", "rod": "16 mm", "stroke": "200 mm"},
        "load": {"mass": "40 kg", "profile": profile},
        "stator": {"bandwidth": "10 Hz"},
        "trajectory": {"amplitude": "30 mm", "frequency": "0.5 Hz", "duration": "4 s"},
        "requirements": {"max_pressure": "60 bar", "stator_force_limit": "300 N", "stator_moving_mass": "0.1 kg",
                         "shaft_radius": "8 mm"},
    }  # fmt: skip


def test_design_requirements_carry_the_profiles_peak_and_rms_load_pressure():
    """A force linear in position, F = k x with k = 20 N/mm, along x = A sin(w t) over whole periods: peak
    ``k A / a_a`` (F > 0 on side A) and rms ``k A / (sqrt 2) / a`` (a double rod: a_a = a_b), closed forms."""
    from vdesign.sizing.requirements import requirements_from_study

    k, amp = 2e4, 0.03
    profile = {"position": ["-0.1 m", "0.1 m"], "force": [f"{-k * 0.1} N", f"{k * 0.1} N"]}
    req = requirements_from_study(parse_study(_design_study(profile), name="req"))
    a = math.pi / 4.0 * (0.032**2 - 0.016**2)
    assert req.profile_pressure_peak == pytest.approx(k * amp / a, rel=1e-6)
    assert req.profile_pressure_rms == pytest.approx(k * amp / math.sqrt(2.0) / a, rel=1e-3)


def test_a_profile_no_pump_can_hold_is_refused_before_the_design():
    from vdesign.sizing.requirements import requirements_from_study

    profile = {"time": ["0 s", "1 s"], "force": ["0 N", "20 kN"]}  # 20 kN on 603 mm^2: 332 bar > 60 bar
    with pytest.raises(StudyError, match=r"^load\.profile: the profiles alone need 33\d\.?\d* bar"):
        requirements_from_study(parse_study(_design_study(profile), name="req"))


def test_the_stepper_velocity_loop_compiles_as_one_parametrised_function(monkeypatch):
    """The velocity PID, its filter, the stepper drive and the time profile are written on CasADi symbols: the loop
    runs on the parametrised structure (vdesign.codegen), and it agrees with the loop with its numbers built in
    (the cross-method check of tests/test_codegen.py, here on the velocity-control pump study)."""
    import vdesign.closedloop as closed
    import vdesign.simulation as sim

    monkeypatch.setenv("VDESIGN_COMPILE", "never")
    study = load_study(STUDIES / "velocity_pump.toml").with_changes(
        {"trajectory.duration": "2 s", "sensor.position_noise": 0}
    )
    setup = setup_from_study(study)
    assert isinstance(closed.parametric_loop(setup, 10), closed._ParamLoop)
    new = simulate(setup)
    t = new.time
    ref = sim.sample(setup.trajectory, t)
    inputs = np.vstack([ref.position, ref.velocity, ref.acceleration, ref.jerk, t, np.zeros_like(t)])
    old_loop = closed._Loop(setup, t.size)
    rec, _, status, _ = sim._run_chunks(old_loop, inputs, t)
    old = old_loop.unpack(rec)[0]
    assert status == new.status == "ok"
    span = np.ptp(old, axis=0) + 1e-30
    assert np.all(np.abs(new.states - old) <= 1e-6 * span)


def test_missed_steps_are_said_in_the_summary_and_warned(tmp_path):
    """A holding torque at the barrel torque S_1 of the study's swashplate: the static moment back-drives it, the
    count is in summary.csv and the CLI warns. The run completes; the back-driven swashplate loses the velocity and
    the chambers cavitate, so it fails its criteria (exit 1, not an error)."""
    import pandas as pd

    weak = tmp_path / "weak.toml"
    weak.write_text(
        f'extends = "{(STUDIES / "velocity_pump.toml").as_posix()}"\n'
        '[swashplate]\nholding_torque = "0.01 N*m"\n[trajectory]\nduration = "1.5 s"\n'
    )
    result = CliRunner().invoke(app, ["simulate", str(weak), "-o", str(tmp_path / "out")])
    assert result.exit_code == 1, result.output
    assert "stepper missed" in result.output and "simulation failed (cavitation" in result.output
    assert pd.read_csv(tmp_path / "out" / "summary.csv")["missed_steps"][0] > 0
