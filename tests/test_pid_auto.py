"""PID with the derivative on the measurement, its anti-windup, and ``tuning = "auto"`` on every plant.

Sources of the expected values:

- Derivative on the measurement (Astrom & Hagglund, *Advanced PID Control*, 2006, sec. 3.4): a step of the
  reference leaves the derivative term at zero, so the first command after it is ``kp e`` (plus ``ki I`` of the
  error before the step, zero here); a step of the measurement by ``h`` gives the backward-Euler filtered
  derivative ``-h/(tf + dt)`` (written out below).
- Clamping anti-windup (Astrom & Hagglund 2006, sec. 3.5): the integral only grows while the unclipped command is
  inside the limit, so with a positive error ``ki I_k <= limit - kp e_k < limit`` before each growing step and
  ``I <= limit/ki + dt e_max`` for ever after, however long the saturation lasts.
- Margins of the auto-tuned loops: the loop is rebuilt here with python-control (``control.c2d`` zero-order
  hold of the continuous plant, the delay as ``z^-n``, the discrete PI ``kp + ki T/(z - 1)`` the controller
  runs) and ``control.stability_margins``; closed-loop poles from ``control.feedback``. Targets: 45 deg and a
  gain margin of 2 (Astrom & Hagglund 2006, ch. 4).
- Thesis Fig 3-8 (T. B. Li, *Design and control of a variable displacement vane pump for valveless hydraulic
  actuation*, ch. III): error variance 1.8718 with PID, 1.5373 with the Smith predictor + PID, a ratio of
  0.821. On a linear loop tracking a sine the error is the reference through the sensitivity ``S = 1/(1 + L)``,
  so the ratio of error variances is ``|S_smith|^2/|S_pid|^2`` at 1 Hz (computed here from the gains the runs
  report).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from vdesign.cli import app
from vdesign.control.base import Reference
from vdesign.control.pid import PID
from vdesign.control.smith import SmithPID
from vdesign.control.tuning import (
    GAIN_MARGIN,
    PHASE_MARGIN_DEG,
    delayed_plant,
    discrete_plant,
    pid_gains,
    smith_gains,
    velocity_loop,
)
from vdesign.control.velocity import VelocityPID

control = pytest.importorskip("control")

STUDIES = Path(__file__).resolve().parent.parent / "studies"
K, POLE, DELAY, RATE = 7714.0, 30.0, 0.01, 1000.0  # thesis eq 3-3 per metre of offset (studies/*_linear_1hz*)
#: Thesis Fig 3-8: error variance with the Smith predictor + PID over that with PID alone.
THESIS_RATIO = 1.5373 / 1.8718


# ------------------------------------------------------------------------------ derivative on the measurement
def _controllers(kd: float) -> dict[str, object]:
    return {
        "pid": PID(kp=2.0, ki=5.0, kd=kd, derivative_filter=5e-3, dt=1e-3, limit=1e3),
        "smith": SmithPID(
            kp=2.0,
            ki=5.0,
            kd=kd,
            derivative_filter=5e-3,
            model_gain=K,
            model_pole=POLE,
            model_delay=DELAY,
            dt=1e-3,
            limit=1e3,
        ),  # fmt: skip
    }


@pytest.mark.parametrize("kind", ["pid", "smith"])
def test_a_reference_step_gives_no_derivative_kick(kind: str) -> None:
    c = _controllers(kd=0.5)[kind]
    c.reset()
    assert c.step(0.0, {"position": 0.0}, Reference(0.0, 0, 0, 0)) == 0.0
    # the reference jumps by 0.1: kp e = 0.2 (derivative on the error would add kd e/(tf + dt) = 8.3)
    assert c.step(1e-3, {"position": 0.0}, Reference(0.1, 0, 0, 0)) == pytest.approx(2.0 * 0.1, rel=1e-12)


def test_derivative_weight_one_differentiates_the_error() -> None:
    # c = 1: the derivative acts on r - y, the classical kick kd e/(tf + dt) on a reference step
    kp, kd, tf, dt = 2.0, 0.5, 5e-3, 1e-3
    c = PID(kp=kp, kd=kd, derivative_filter=tf, dt=dt, derivative_weight=1.0)
    c.reset()
    c.step(0.0, {"position": 0.0}, Reference(0.0, 0, 0, 0))
    assert c.step(dt, {"position": 0.0}, Reference(0.1, 0, 0, 0)) == pytest.approx(kp * 0.1 + kd * 0.1 / (tf + dt))


def test_a_measurement_step_gives_the_filtered_derivative() -> None:
    kp, kd, tf, dt, h = 2.0, 0.5, 5e-3, 1e-3, 0.01
    c = PID(kp=kp, kd=kd, derivative_filter=tf, dt=dt)
    c.reset()
    c.step(0.0, {"position": 0.0}, Reference(0.0, 0, 0, 0))
    # e = -h, D = (tf 0 - h)/(tf + dt) (backward Euler of -s y/(tf s + 1))
    assert c.step(dt, {"position": h}, Reference(0.0, 0, 0, 0)) == pytest.approx(-kp * h - kd * h / (tf + dt))


def test_velocity_pid_step_of_the_velocity_reference_gives_no_derivative_kick() -> None:
    # error_scale 0.01 m/s, command_scale 1, limit 2: the command is kp e/0.01 x 2 (no kd term on a reference step)
    c = VelocityPID(kp=0.3, ki=0.0, kd=5.0, error_scale=0.01, dt=1e-3, limit=2.0, cutoff=20.0)
    c.reset()
    assert c.step(0.0, {"position": 0.0}, Reference(0.0, 0.0, 0.0, 0.0)) == 0.0
    u = c.step(1e-3, {"position": 0.0}, Reference(0.0, 0.004, 0.0, 0.0))
    assert u == pytest.approx(0.3 * 0.4 * 2.0, rel=1e-12)


# ----------------------------------------------------------------------------------------------- anti-windup
@pytest.mark.parametrize("kind", ["pid", "smith", "velocity"])
def test_integral_stays_bounded_under_sustained_saturation(kind: str) -> None:
    kp, ki, limit, dt = 1e-3, 100.0, 0.01, 1e-3
    if kind == "pid":
        c = PID(kp=kp, ki=ki, dt=dt, limit=limit)
        ref = Reference(1.0, 0, 0, 0)
    elif kind == "smith":
        c = SmithPID(kp=kp, ki=ki, model_gain=K, model_pole=POLE, model_delay=DELAY, dt=dt, limit=limit)
        ref = Reference(1.0, 0, 0, 0)  # the model's 10 ms of travel at the limit corrects e by 26 um only
    else:
        c = VelocityPID(kp=kp, ki=ki, kd=0.0, error_scale=1.0, dt=dt, limit=limit, cutoff=50.0, command_scale=limit)
        ref = Reference(0.0, 1.0, 0, 0)
    c.reset()
    e_max = 1.0
    for k in range(20000):  # 20 s at the limit: an unclamped integral would reach 20 e
        u = c.step(k * dt, {"position": 0.0}, ref)
    assert abs(u) == pytest.approx(limit)
    assert 0.0 < c._state[0] <= limit / ki + dt * e_max


# ------------------------------------------------------------------------------ margins of the tuned loops
def _sampled_eq_3_3(delay: float = DELAY):
    """Eq 3-3 sampled with a zero-order hold by python-control, the delay as whole samples."""
    g = control.c2d(control.tf([K], [1.0, POLE, 0.0]), 1.0 / RATE, method="zoh")
    n = int(round(delay * RATE))
    return g * control.tf([1.0], [1.0] + [0.0] * n, 1.0 / RATE), g


def _pi(kp: float, ki: float):
    """``kp + ki T/(z - 1)``: the integral ``I_{k+1} = I_k + T e_k`` of the controller."""
    return control.tf([kp, -kp + ki / RATE], [1.0, -1.0], 1.0 / RATE)


def _check(loop, closed) -> tuple[float, float]:
    gm, pm, _, _ = control.margin(loop)
    assert pm >= PHASE_MARGIN_DEG - 0.5  # 0.5 deg: the rule's frequency grid
    assert gm >= GAIN_MARGIN * 0.99 or not np.isfinite(gm)
    assert np.all(np.abs(control.poles(closed)) < 1.0)
    return gm, pm


def test_auto_pi_on_the_delayed_plant_keeps_its_margins() -> None:
    g = pid_gains(delayed_plant(K, POLE, DELAY, RATE))
    plant, _ = _sampled_eq_3_3()
    loop = _pi(g.kp, g.ki) * plant
    gm, pm = _check(loop, control.feedback(loop, 1))
    assert pm == pytest.approx(g.phase_margin, abs=0.1) and gm == pytest.approx(g.gain_margin, rel=1e-2)


def test_auto_smith_pi_on_the_delayed_plant_keeps_its_margins() -> None:
    sm = smith_gains(delayed_plant(K, POLE, DELAY, RATE))
    assert (sm.model_gain, sm.model_pole, sm.model_delay) == pytest.approx((K, POLE, DELAY), rel=1e-6)
    plant, free = _sampled_eq_3_3()
    c = _pi(sm.pid.kp, sm.pid.ki)
    n = int(round(DELAY * RATE))
    # C_eff = C/(1 + C G_m (1 - z^-n)) (Smith 1957), G_m the delay-free model
    one_minus = control.tf([1.0] + [0.0] * (n - 1) + [-1.0], [1.0] + [0.0] * n, 1.0 / RATE)
    loop = control.minreal(c / (1 + c * free * one_minus) * plant, verbose=False)
    # with the exact model the closed loop's poles are the delay-free loop's (and the plant's own integrator)
    _check(loop, control.feedback(c * free, 1))


def test_auto_pi_on_an_identified_state_space_model_keeps_its_margins() -> None:
    # the flow channel of studies/lqg_flow.toml (6th order, 10 ms)
    a = np.array([[0, 1, 0, 0, 0, 0], [0, 0, 1, 0, 0, 0], [-0.3, 0.43, 0.84, -0.01, 0.04, -0.03],
                  [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1], [0.57, -11.17, 10.83, 0.72, -1.62, 1.899]])  # fmt: skip
    b = np.array([[0.005], [0.161], [0.0], [0.209], [0.046], [0.058]])
    c = np.array([[1.0, 0, 0, 0, 0, 0]])
    g = pid_gains(discrete_plant(a, b, c, np.zeros((1, 1)), 0.01))
    plant = control.ss(a, b, c, 0.0, 0.01)
    loop = control.tf([g.kp, -g.kp + g.ki * 0.01], [1.0, -1.0], 0.01) * control.ss2tf(plant)
    _check(loop, control.feedback(loop, 1))


def test_auto_pi_on_a_velocity_loop_keeps_its_margins() -> None:
    from vdesign.control.velocity import lowpass_coefficients

    g = pid_gains(velocity_loop(delayed_plant(K, POLE, DELAY, RATE), cutoff=20.0, order=2))
    plant, _ = _sampled_eq_3_3()
    fb, fa = lowpass_coefficients(2, 20.0, 1.0 / RATE)
    difference = control.tf([1.0, -1.0], [1.0, 0.0], 1.0 / RATE) * RATE  # (y_k - y_{k-1})/T
    measured = control.minreal(plant * difference * control.tf(fb, fa, 1.0 / RATE), verbose=False)
    loop = _pi(g.kp, g.ki) * measured
    _check(loop, control.feedback(loop, 1))


# ----------------------------------------------------------------------------------------- thesis Fig 3-8
def _run(study: Path, out: Path) -> tuple[pd.Series, pd.DataFrame]:
    result = CliRunner().invoke(app, ["simulate", str(study), "-o", str(out), "--no-plots"])
    assert result.exit_code == 0, result.output
    return pd.read_csv(out / "summary.csv").iloc[0], pd.read_csv(out / "trajectory.csv")


def test_fig_3_8_auto_smith_pi_beats_auto_pi_from_the_shipped_studies(tmp_path: Path) -> None:
    rows, variance = {}, {}
    for kind, name in (("pid", "pid_linear_1hz_auto"), ("smith", "smith_linear_1hz_auto")):
        row, traj = _run(STUDIES / f"{name}.toml", tmp_path / kind)
        assert row.tuning == "auto" and row.status == "ok"
        assert row.phase_margin_deg >= PHASE_MARGIN_DEG and row.gain_margin >= GAIN_MARGIN
        window = traj[traj.time_s >= 1.0]  # the studies' metrics_start
        variance[kind] = float(np.var(window.error_mm))
        rows[kind] = row
    ratio = variance["smith"] / variance["pid"]
    assert ratio < 1.0  # the thesis ranking: the Smith predictor + PID tracks better
    # the linear loops' sinusoidal steady state: |S_smith / S_pid|^2 at 1 Hz, from the reported gains
    z = np.exp(1j * 2 * math.pi * 1.0 / RATE)
    plant, free = _sampled_eq_3_3()
    g, gm = complex(plant(z)), complex(free(z))
    c_pid = complex(_pi(rows["pid"].kp, rows["pid"].ki_1_s)(z))
    c = complex(_pi(rows["smith"].kp, rows["smith"].ki_1_s)(z))
    c_smith = c / (1 + c * gm * (1 - z ** -int(round(DELAY * RATE))))
    expected = abs((1 + c_pid * g) / (1 + c_smith * g)) ** 2
    assert ratio == pytest.approx(expected, rel=0.01)  # 1 %: the transient left after the first second
    # the thesis measured 0.821 on its rig, where eq 3-3 only approximates the plant (air, hose compliance,
    # seal friction: thesis ch. III); with the exact model here the predictor removes the whole delay, so the
    # improvement is at least the thesis'
    assert ratio <= THESIS_RATIO


# --------------------------------------------------------------------------------- velocity loops, CLI errors
def _invoke(*args: object):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_velocity_loop_auto_tunes_on_the_linear_plant(tmp_path: Path) -> None:
    study = tmp_path / "vel.toml"
    study.write_text(
        '[plant]\ntype = "linear"\ngain = "7714 1/s^2"\npole = "30 1/s"\ndelay = "10 ms"\n[stator]\n'
        'travel = "0.7 mm"\n[controller]\ntype = "pid"\nerror_scale = "10 mm/s"\n[sensor]\n'
        'velocity_filter = "second-order"\nvelocity_cutoff = "20 Hz"\n[trajectory]\nquantity = "velocity"\n'
        'type = "step"\namplitude = "50 mm/s"\nstart = "0.2 s"\nduration = "3 s"\n'
        '[simulation]\ncontrol_rate = "1 kHz"\n'
    )
    result = _invoke("simulate", study, "-o", tmp_path / "out", "--no-plots")
    assert result.exit_code == 0, result.output
    row = pd.read_csv(tmp_path / "out" / "summary.csv").iloc[0]
    assert row.tuning == "auto" and row.phase_margin_deg >= PHASE_MARGIN_DEG and row.gain_margin >= GAIN_MARGIN
    # 50 mm/s needs 50/(K/p) = 0.19 mm of the 0.7 mm travel: the PI holds it, error gone by the end
    assert abs(row.velocity_steady_state_error_mm_s) < 0.01 * 50.0


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ('[controller]\ntype = "smc"\n', "auto tunes an smc on a pump- or valve-cylinder plant"),
        ('[controller]\ntype = "open-loop"\nderivative_weight = 0.5\n', "open-loop has none"),
        ('[controller]\ntype = "pid"\nderivative_weight = 2.0\n', "derivative_weight"),
        ('[controller]\ntype = "pid"\ntuning = "given"\nerror_scale = "10 mm/s"\n[sensor]\nvelocity_filter = '
         '"first-order"\nvelocity_cutoff = "20 Hz"\n[trajectory]\nquantity = "velocity"\ntype = "step"\n'
         'amplitude = "50 mm/s"\nduration = "1 s"\n', "needs"),
    ],
)  # fmt: skip
def test_auto_refusals_are_one_line_and_exit_2(tmp_path: Path, edit: str, message: str) -> None:
    study = tmp_path / "bad.toml"
    base = (
        '[plant]\ntype = "linear"\ngain = "7714 1/s^2"\npole = "30 1/s"\ndelay = "10 ms"\n[stator]\ntravel = "0.7 mm"\n'
    )
    if "[trajectory]" not in edit:
        edit += '[trajectory]\namplitude = "10 mm"\nfrequency = "1 Hz"\nduration = "1 s"\n'
    study.write_text(base + edit)
    result = _invoke("simulate", study, "-o", tmp_path / "out", "--no-plots")
    assert result.exit_code == 2
    assert message in result.output and "Traceback" not in result.output


def test_auto_on_a_stepper_driven_swashplate_is_refused(tmp_path: Path) -> None:
    study = tmp_path / "stepper.toml"
    text = (STUDIES / "velocity_pump.toml").read_text()
    text = text.replace('tuning = "given"\nkp = 70\nki = "70 1/s"\nkd = "5 s"\n', 'tuning = "auto"\n')
    study.write_text(text.replace('name = "velocity_pump"', 'name = "stepper"'))
    result = _invoke("simulate", study, "-o", tmp_path / "out", "--no-plots")
    assert result.exit_code == 2 and "stepper-driven swashplate" in result.output


def test_velocity_loop_auto_tunes_on_a_spring_loaded_pump_axis(tmp_path: Path) -> None:
    # a 32 mm double-rod axis, 60 kg on a 5 N/mm spring, fed by a vane pump: its velocity is flat up to the
    # hydraulic mode, so the rule's integral-dominated law tunes it; the loop holds 20 mm/s to 0.1 %
    study = tmp_path / "axis.toml"
    study.write_text(
        '[fluid]\npreset = "iso-vg-46"\neffective_bulk_modulus = "300 MPa"\n'
        '[pump]\nspeed = "1450 rpm"\nstator_radius = "20 mm"\nrotor_radius = "18 mm"\nmax_offset = "1.5 mm"\n'
        'vane_width = "3.3 mm"\ndepth = "16 mm"\nvane_count = 4\nrated_pressure = "20 bar"\n'
        '[cylinder]\nbore = "32 mm"\nstroke = "150 mm"\ndead_volume_a = "5 cm^3"\ndead_volume_b = "5 cm^3"\n'
        'precharge = "10 bar"\n[load]\nmass = "60 kg"\nviscous = "800 N*s/m"\nspring = "5 N/mm"\n'
        '[controller]\ntype = "pid"\nerror_scale = "1 cm/s"\n[sensor]\nvelocity_filter = "second-order"\n'
        'velocity_cutoff = "20 Hz"\n[trajectory]\nquantity = "velocity"\ntype = "step"\namplitude = "20 mm/s"\n'
        'start = "0.2 s"\nduration = "2 s"\n'
    )
    result = _invoke("simulate", study, "-o", tmp_path / "out", "--no-plots")
    assert result.exit_code == 0, result.output
    row = pd.read_csv(tmp_path / "out" / "summary.csv").iloc[0]
    assert row.tuning == "auto" and row.phase_margin_deg >= PHASE_MARGIN_DEG and row.gain_margin >= GAIN_MARGIN
    traj = pd.read_csv(tmp_path / "out" / "trajectory.csv")
    tail = traj[traj.time_s >= 1.5]
    assert tail.velocity_mm_s.mean() == pytest.approx(20.0, rel=1e-3)


def test_discrete_plant_measures_the_feedthrough_one_sample_late() -> None:
    # y_k = C x_k + D u_{k-1}: G(z) = C (zI - A)^-1 B + D/z, built here with python-control
    a, b, c, d, dt = np.array([[0.9]]), np.array([[0.1]]), np.array([[1.0]]), np.array([[0.5]]), 0.01
    w = np.array([1.0, 30.0, 200.0])
    z = np.exp(1j * w * dt)
    expected = control.ss(a, b, c, 0.0, dt)(z).reshape(-1) + 0.5 / z
    assert discrete_plant(a, b, c, d, dt).response(w) == pytest.approx(expected, rel=1e-12)
