"""Plants against closed forms: eq 3-3's response, eq 3-1's steady speed, the energy balance."""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from vdesign.control.base import OpenLoop
from vdesign.plants.linear import LINEAR, LinearParams
from vdesign.plants.pump_cylinder import POWER_TERMS, PUMP_CYLINDER, thesis_params
from vdesign.simulation import SimulationSetup, simulate
from vdesign.trajectory import Trajectory


def test_linear_plant_step_response_matches_closed_form():
    # thesis eq 3-3: G = 540 e^{-0.01 s}/(s (s + 30)); step u0 at t = 0:
    # x(t) = u0 K/p [(t - L) - (1 - e^{-p (t - L)})/p] for t >= L (inverse Laplace of K/(s^2 (s+p)))
    K, p_, L, u0 = 540.0, 30.0, 0.01, 1e-3
    params = LinearParams(gain=K, pole=p_, delay=L, position_scale=1e-3)
    setup = SimulationSetup(LINEAR, params, OpenLoop(1e-3, 1.0), Trajectory(kind="step", amplitude=u0, duration=1.0))
    res = simulate(setup)
    assert res.ok
    t = res.time
    tau = np.maximum(t - L, 0.0)
    expected = u0 * K / p_ * (tau - (1 - np.exp(-p_ * tau)) / p_)
    assert np.max(np.abs(res.position - expected)) < 1e-7 * np.max(expected)
    # independent cross-check with scipy.signal on the delay-free TF, shifted by the 10-sample delay
    from scipy import signal

    _, y = signal.step(signal.lti([K], [1, p_, 0]), T=t[: t.size - 10])
    assert np.allclose(res.position[10:], u0 * y, rtol=1e-5, atol=1e-9)


def test_nonlinear_plant_steady_speed_is_kp_y_over_a():
    # thesis eq 3-1: A dx/dt = k_p y in steady state for an incompressible fluid. The pump moves mass: it draws
    # k_p y at B's density and A receives k_p y r (r = rho_b/rho_a = exp(-dp/B)), the gap leaks L dp at A's;
    # with dp constant both pressures move at one rate, so continuity of A and B gives
    # a v (1/V_a + 1/V_b) = k_p y (r/V_a + 1/V_b) - L dp (1/V_a + 1/(r V_b)), and the force balance dp = b_p v/a
    # (solved here by fixed point at the run's final position)
    y = 0.1e-3  # 30 mm/s: 24 mm travelled in 0.8 s, inside the 50.8 mm half stroke
    for leak in (0.0, 2e-11):
        p = thesis_params(leakage_coefficient=leak)
        setup = SimulationSetup(
            PUMP_CYLINDER, p, OpenLoop(1e-3, 0.7e-3), Trajectory(kind="step", amplitude=y, duration=0.8)
        )
        res = simulate(setup)
        a, bp, bulk = 283.5e-6, 400.0, 7e5
        x_end = float(res.outputs["position"][-1])
        va, vb = 2.7e-5 + a * x_end, 4.2e-5 - a * x_end
        v = 0.085 * y / a
        for _ in range(50):
            dp = bp * v / a
            r = math.exp(-dp / bulk)
            v = (0.085 * y * (r / va + 1 / vb) - leak * dp * (1 / va + 1 / (r * vb))) / (a * (1 / va + 1 / vb))
        assert res.outputs["velocity"][-1] == pytest.approx(v, rel=1e-3)
        # an incompressible fluid's k_p y/(a + L_f b_p/a) to the precompression share dp/B
        assert v == pytest.approx(0.085 * y / (a + leak * bp / a), rel=2 * bp * v / a / bulk)
    assert 0.085 * y / 283.5e-6 == pytest.approx(0.029982, rel=1e-4)


def test_symbolic_and_numeric_f_agree():
    p = thesis_params(stator=replace(thesis_params().stator, model="second-order"))
    x = np.array([0.01, 0.05, 4e5, 3e5, 0.2e-3, 0.0])
    z = ca.SX.sym("x", 6)
    u = ca.SX.sym("u")
    fun = ca.Function("f_sym", [z, u], [PUMP_CYLINDER.f(0.0, z, u, p)])
    assert np.allclose(np.array(fun(x, 0.4e-3)).ravel(), PUMP_CYLINDER.f(0.0, x, 0.4e-3, p), rtol=1e-12)
    assert len(PUMP_CYLINDER.state_names(p)) == len(PUMP_CYLINDER.state_scale(p)) == 6


def test_energy_balance_closes_over_a_tracking_run():
    # pump_hydraulic = leakage + compression + d(kinetic) + viscous + coulomb + spring + stops + external
    from vdesign.control.smc import SlidingMode
    from vdesign.hydraulics.load import Load

    p = thesis_params(leakage_coefficient=5e-12, load=Load(mass=10.0, viscous=400.0, coulomb=20.0, spring=1e3))
    ctl = SlidingMode(lambda_=19.5, gain=2e4, model=p, dt=1e-3, boundary_layer=200.0)
    res = simulate(SimulationSetup(PUMP_CYLINDER, p, ctl, Trajectory(amplitude=0.02, frequency=1.0, duration=2.0)))
    assert res.ok and set(res.energy) == set(POWER_TERMS)
    e = {k: v.sum() for k, v in res.energy.items()}
    ke = 0.5 * p.load.mass * (res.final_state[1] ** 2 - 0.0)
    out = sum(e[k] for k in POWER_TERMS if k != "pump_hydraulic") + ke
    gross = sum(abs(v).sum() for v in res.energy.values())
    assert e["pump_hydraulic"] > 0
    assert abs(e["pump_hydraulic"] - out) < 0.01 * gross


def test_rk_and_cvodes_agree():
    from vdesign.control.smc import SlidingMode

    p = thesis_params()
    results = []
    for integ in ("rk", "cvodes"):
        ctl = SlidingMode(lambda_=19.5, gain=2e4, model=p, dt=1e-3, boundary_layer=200.0)
        traj = Trajectory(amplitude=0.02, frequency=1.0, duration=1.0)
        results.append(simulate(SimulationSetup(PUMP_CYLINDER, p, ctl, traj, integrator=integ, rtol=1e-8, atol=1e-10)))
    assert np.max(np.abs(results[0].position - results[1].position)) < 1e-6  # 1 um on a 20 mm sine
