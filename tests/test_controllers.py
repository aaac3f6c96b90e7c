"""Controllers: SMC tracking on the nominal model, anti-windup under saturation, the Smith identity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vdesign.control.base import Reference
from vdesign.control.pid import PID
from vdesign.control.smc import SlidingMode
from vdesign.control.smith import SmithPID
from vdesign.plants.linear import LINEAR, LinearParams
from vdesign.plants.pump_cylinder import PUMP_CYLINDER, jerk_model, model_acceleration, thesis_params
from vdesign.simulation import SimulationSetup, simulate
from vdesign.trajectory import Trajectory


def test_smc_tracks_1hz_within_one_percent_on_the_nominal_model():
    # thesis Tables II/III plant and gains, ideal stator, controller model = plant: the target, < 1 % of amplitude
    p = thesis_params()
    ctl = SlidingMode(lambda_=19.5, gain=2e4, model=p, dt=1e-3, boundary_layer=200.0)
    res = simulate(
        SimulationSetup(
            PUMP_CYLINDER, p, ctl, Trajectory(amplitude=0.02, frequency=1.0, duration=3.0), metrics_start=1.0
        )
    )
    s = res.summary()
    assert res.ok and s.rms_error_pct < 1.0 and s.max_error_mm < 0.2


def test_jerk_model_matches_the_derivative_of_the_acceleration():
    # f + b y must equal d(acceleration)/dt along the flow (finite difference of model_acceleration)
    from dataclasses import replace

    from vdesign.hydraulics.load import Load

    p = thesis_params(leakage_coefficient=4e-12, load=Load(mass=10.0, viscous=400.0, coulomb=15.0, spring=2e3))
    p = replace(p, cylinder=replace(p.cylinder, stop_stiffness=1e-3))  # the jerk model leaves the end stops out
    x = np.array([0.01, 0.03, 4.2e5, 3.1e5])
    y = 0.2e-3
    f, b = jerk_model(x, p)
    h = 1e-7
    dx = PUMP_CYLINDER.f(0.0, x, y, p)
    numeric = (model_acceleration(x + h * dx, p) - model_acceleration(x - h * dx, p)) / (2 * h)
    assert f + b * y == pytest.approx(numeric, rel=1e-5)
    # eq 4-6's b for a = a_a = a_b: B k_p a/m (1/Va + 1/Vb), Va = Va0 + a x, with the pump's inlet at B (y > 0)
    # delivering its mass into A: k_p y rho_b/rho_a arrives there, rho = rho_0 exp(p/B)
    a = 283.5e-6
    into_a = math.exp((3.1e5 - 4.2e5) / 7e5)
    assert b == pytest.approx(7e5 * 0.085 * a / 10 * (into_a / (2.7e-5 + a * 0.01) + 1 / (4.2e-5 - a * 0.01)))


@pytest.mark.parametrize("kind", ["smc", "pid"])
def test_stable_when_the_stator_saturates(kind):
    # a 40 mm step saturates the +-0.7 mm stator for about half a second; states stay bounded and the error recovers
    p = thesis_params()
    if kind == "smc":
        ctl = SlidingMode(lambda_=19.5, gain=2e4, model=p, dt=1e-3, boundary_layer=200.0)
    else:
        ctl = PID(kp=0.15, ki=0.5, kd=0.002, derivative_filter=5e-3, dt=1e-3, limit=0.7e-3)
    traj = Trajectory(kind="step", amplitude=0.04, start=0.1, duration=4.0)
    res = simulate(SimulationSetup(PUMP_CYLINDER, p, ctl, traj))
    assert res.ok
    assert res.summary().saturated_pct > 5.0
    assert np.all(np.abs(res.position) < 0.0508)  # never on the end stops
    assert np.max(res.outputs["pressure_a"]) < 20e5
    err = np.abs(res.error)
    assert err[-1] < 0.1 * 0.04 and err[-1] < 0.5 * err[res.time.searchsorted(1.0)]


def test_pid_integral_is_frozen_while_saturated():
    c = PID(kp=1.0, ki=100.0, dt=1e-3, limit=0.01)
    c.reset()
    for _ in range(100):
        u = c.step(0.0, {"position": 0.0}, Reference(1.0, 0, 0, 0))
    assert u == 0.01 and c._state[0] == 0.0
    # error reverses: the command leaves saturation at once (no wound-up integral to unwind)
    assert c.step(0.0, {"position": 1.005}, Reference(1.0, 0, 0, 0)) == pytest.approx(-0.005, abs=1e-3)


def test_smith_predictor_equals_delay_free_loop_shifted_by_the_delay():
    # Smith (1957): with an exact model, the loop output is the delay-free PID loop's output delayed by L
    K, pole, L, dt = 540.0, 30.0, 0.01, 1e-3
    traj = Trajectory(kind="step", amplitude=0.01, duration=1.0)
    gains = dict(kp=0.02, ki=0.01, kd=0.0005, derivative_filter=5e-3, dt=dt)
    smith = SmithPID(model_gain=K, model_pole=pole, model_delay=L, **gains)
    delayed = simulate(SimulationSetup(LINEAR, LinearParams(K, pole, L), smith, traj))
    free = simulate(SimulationSetup(LINEAR, LinearParams(K, pole, 0.0), PID(**gains), traj))
    n = int(round(L / dt))
    assert np.max(np.abs(delayed.position[n:] - free.position[:-n])) < 1e-6 * 0.01


def _stator_params(**stator):
    from dataclasses import replace

    from vdesign.hydraulics.stator import Stator

    p = thesis_params()
    return replace(p, stator=Stator(travel=0.7e-3, model="second-order", bandwidth=7.0, damping=0.8, **stator))


def test_stator_mode_follows_the_timescale_rule():
    # w_h = sqrt(B a^2/m (1/Va + 1/Vb)) (Merritt eq 6-45) against the 7 Hz stator's 2 pi 7 = 44 rad/s:
    # 700 kPa (Table II) gives 18.5 rad/s -> the stator is the faster: invert it on eq 4-11's offset
    from dataclasses import replace

    p = _stator_params()
    a = 283.5e-6
    w_h = np.sqrt(7e5 * a**2 / 10 * (1 / 2.7e-5 + 1 / 4.2e-5))
    assert w_h == pytest.approx(18.5, abs=0.1)
    assert SlidingMode(lambda_=19.5, gain=2e4, model=p, dt=1e-3).stator_mode == "prefilter"
    # 100 MPa: w_h = 18.5 * sqrt(100e6 / 700e3) = 221 rad/s, 5x the stator: the hydraulics are quasi-static
    assert SlidingMode(lambda_=19.5, gain=2e4, model=replace(p, bulk_modulus=1e8), dt=1e-3).stator_mode == (
        "quasi-static"
    )
    assert SlidingMode(lambda_=19.5, gain=2e4, model=thesis_params(), dt=1e-3).stator_mode == "none"
    with pytest.raises(ValueError, match="second-order stator"):
        SlidingMode(lambda_=19.5, gain=2e4, model=thesis_params(), dt=1e-3, stator_mode="prefilter")


def test_prefilter_inverts_the_stator_on_a_sine():
    # on a wanted offset y* = Y sin(w t) the command y* + 2 zeta/w_s y*' + y*''/w_s^2 is the stator's inverse:
    # its amplitude is Y |1/G(j w)| = Y sqrt((1 - r^2)^2 + (2 zeta r)^2) (closed form; 1.244 at 5 Hz for 7 Hz)
    p = _stator_params()
    ctl = SlidingMode(lambda_=19.5, gain=2e4, model=p, dt=1e-4, stator_mode="prefilter", derivative_filter=1e-5)
    w, y_amp = 2 * np.pi * 5.0, 0.2e-3
    t = np.arange(0, 0.6, 1e-4)
    xc = ctl.initial_state()
    g = ctl._smoothing()
    cmd = []
    for tk in t:  # the prefilter part of law() on a known y* (states: last y*, filtered y*', y*'')
        y_star = y_amp * np.sin(w * tk)
        dy = xc[2] + g * ((y_star - xc[1]) / ctl.dt - xc[2])
        ddy = xc[3] + g * ((dy - xc[2]) / ctl.dt - xc[3])
        cmd.append(y_star + 2 * 0.8 / p.stator.omega * dy + ddy / p.stator.omega**2)
        xc = np.array([0.0, y_star, dy, ddy])
    r = 5.0 / 7.0
    expected = y_amp * np.sqrt((1 - r**2) ** 2 + (2 * 0.8 * r) ** 2)
    assert np.max(np.abs(cmd[3000:])) == pytest.approx(expected, rel=5e-3)


def test_smc_with_the_7hz_stator_tracks_1hz():
    # studies/smc_1hz_stator.toml's plant with the controller model = plant: eq 4-11 alone (stator ignored) gave
    # 1.6 % rms there; with the stator inverted well under 1 %
    p = _stator_params()
    ctl = SlidingMode(lambda_=19.5, gain=2e4, model=p, dt=1e-3, boundary_layer=1000.0)
    traj = Trajectory(amplitude=0.02, frequency=1.0, duration=3.0)
    res = simulate(SimulationSetup(PUMP_CYLINDER, p, ctl, traj, metrics_start=1.0))
    assert res.ok and res.summary().rms_error_pct < 0.5


@pytest.mark.parametrize("bulk", [7e5, 1e8])
def test_smc_with_stator_is_stable_when_travel_and_rate_saturate(bulk):
    # a 40 mm step saturates the +-0.7 mm travel and a 10 mm/s rate limit (0.7 mm in 70 ms); both stator modes
    # (prefilter at 700 kPa, quasi-static at 100 MPa) stay bounded and the error recovers
    from dataclasses import replace

    p = replace(_stator_params(rate_limit=0.01), bulk_modulus=bulk)
    ctl = SlidingMode(lambda_=19.5, gain=2e4, model=p, dt=1e-3, boundary_layer=1000.0)
    traj = Trajectory(kind="step", amplitude=0.04, start=0.1, duration=4.0)
    res = simulate(SimulationSetup(PUMP_CYLINDER, p, ctl, traj))
    assert res.ok, res.message
    assert res.summary().saturated_pct > 2.0
    # the rate limit is reached (the stator model limits smoothly, R tanh(r/R), so to within 20 %)
    assert np.max(np.abs(np.diff(res.outputs["offset"]))) / 1e-3 > 0.8 * 0.01
    assert np.all(np.abs(res.position) < 0.0508)
    assert np.max(res.outputs["pressure_a"]) < 20e5
    err = np.abs(res.error)
    assert err[-1] < 0.1 * 0.04 and err[-1] < 0.5 * err[res.time.searchsorted(1.0)]
