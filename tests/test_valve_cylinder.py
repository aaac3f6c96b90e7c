"""Valve-controlled cylinder plant and its drive diagnostics (vdesign.plants.valve_cylinder; velocity-control paper
sec. 3)."""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from vdesign.hydraulics.cylinder import Cylinder
from vdesign.hydraulics.load import Load
from vdesign.hydraulics.supply import Supply
from vdesign.hydraulics.valve import Valve
from vdesign.plants import STANDARD_OUTPUTS
from vdesign.plants import valve_cylinder as vc

PLANT = vc.VALVE_CYLINDER
BAR = 1e5


#: Bulk modulus of the valve tests' oil [Pa] (gas-free mineral oil, Merritt 1967 sec. 2.5): the valve's closed forms
#: below are incompressible (Merritt's), which the plant's mass flows (each edge at its upstream density,
#: rho ~ exp(p/B)) follow to the order of the 70 bar head over B, 5e-3; at the rig's 700 kPa the head would
#: change the fluid's density e^10-fold and no incompressible form applies.
OIL = 1.5e9
#: Relative tolerance of an incompressible closed form against the plant: twice the head over B.
COMPRESSIBLE = 2 * 70 * 1e5 / OIL


def params(**kw) -> vc.ValveCylinderParams:
    """Thesis rig geometry (Tables II, III: 283.5 mm^2, 10 kg, 400 N s/m) with a valve, on oil (:data:`OIL`)."""
    return vc.thesis_params(**({"bulk_modulus": OIL, "density": 850.0} | kw))


def relief_params() -> vc.ValveCylinderParams:
    supply = Supply(pressure=20 * BAR + 101325.0, model="relief", pump_flow=6.0 / 60e3, volume=0.2e-3)
    load = Load(mass=10.0, viscous=400.0, coulomb=20.0, spring=2000.0)
    return params(supply=supply, load=load)


def steady_state(p: vc.ValveCylinderParams, command: float, guess: tuple[float, float, float]) -> np.ndarray:
    """Solve dv/dt = dPa/dt = dPb/dt = 0 at x = 0 with the spool settled at ``stroke * command``."""
    xv = p.valve.stroke * command

    def residual(z):
        x = np.array([xv, 0.0, 0.0, z[0], z[1] * BAR, z[2] * BAR])
        dx = PLANT.f(0.0, x, command, p)
        return [dx[3] * p.load.mass / 1e2, dx[4] / 1e7, dx[5] / 1e7]

    z, info, ok, msg = fsolve(residual, [guess[0], guess[1] / BAR, guess[2] / BAR], xtol=1e-13, full_output=True)
    assert ok == 1, msg
    return np.array([xv, 0.0, 0.0, z[0], z[1] * BAR, z[2] * BAR])


def integrate(p, command, t_end, quadratures=False, x0=None):
    n = len(PLANT.state_names(p))
    scale = PLANT.state_scale(p)

    def rhs(t, z):
        x = z[:n] * scale
        u = command(t)
        dx = PLANT.f(t, x, u, p) / scale
        if not quadratures:
            return dx
        pw = PLANT.power_terms(x, u, p)
        return np.concatenate([dx, [float(pw[k]) for k in vc.POWER_TERMS]])

    z0 = (PLANT.initial_state(p) if x0 is None else x0) / scale
    if quadratures:
        z0 = np.concatenate([z0, np.zeros(len(vc.POWER_TERMS))])
    sol = solve_ivp(rhs, (0.0, t_end), z0, method="LSODA", rtol=1e-8, atol=1e-9)
    assert sol.success, sol.message
    states = sol.y[:n] * scale[:, None]
    energies = dict(zip(vc.POWER_TERMS, sol.y[n:, -1], strict=True)) if quadratures else {}
    return sol.t, states, energies


# ------------------------------------------------------------------------------------------ contract
@pytest.mark.parametrize("model", ["ideal", "relief"])
def test_contract_shapes_and_names(model):
    p = params(supply=Supply(model=model))
    names = PLANT.state_names(p)
    assert names[:6] == ("spool", "spool_rate", "position", "velocity", "pressure_a", "pressure_b")
    assert (names[6:] == ("supply_pressure",)) == (model == "relief")
    x0 = PLANT.initial_state(p)
    assert x0.shape == PLANT.state_scale(p).shape == (len(names),)
    assert np.all(PLANT.state_scale(p) > 0)
    assert PLANT.f(0.0, x0, 0.0, p).shape == (len(names),)
    assert set(STANDARD_OUTPUTS) <= set(PLANT.outputs(x0, 0.0, p))
    assert tuple(PLANT.power_terms(x0, 0.0, p)) == vc.POWER_TERMS
    assert PLANT.input_limit(p) == 1.0 and PLANT.input_delay(p) == 0.0
    # the plant shares the pump plant's cylinder, load and fluid (one copy of those parameters)
    from vdesign.plants.pump_cylinder import thesis_params as pump_thesis

    assert p.cylinder == pump_thesis().cylinder and p.load == pump_thesis().load


@pytest.mark.parametrize("model", ["ideal", "relief"])
def test_dynamics_evaluate_on_casadi_sx_and_match_numpy(model):
    p = params(supply=Supply(model=model), valve=Valve(underlap=0.01e-3), load=Load(10.0, 400.0, coulomb=15.0))
    n = len(PLANT.state_names(p))
    xs, us = ca.SX.sym("x", n), ca.SX.sym("u")
    outs = PLANT.outputs(xs, us, p)
    pws = PLANT.power_terms(xs, us, p)
    fun = ca.Function("f", [xs, us], [PLANT.f(0.0, xs, us, p), ca.vertcat(*pws.values()), outs["supply_flow"]])
    jac = ca.Function("j", [xs, us], [ca.jacobian(PLANT.f(0.0, xs, us, p), xs)])
    rng = np.random.default_rng(3)
    x0 = PLANT.initial_state(p)
    for k in range(5):
        x = x0 * (1 + 0.3 * rng.standard_normal(n)) if k else x0.copy()
        x[0] = rng.uniform(-1, 1) * p.valve.stroke if k else 0.0
        x[1] = rng.uniform(-1, 1) * 0.1 if k else 0.0
        x[2], x[3] = rng.uniform(-0.02, 0.02), rng.uniform(-0.1, 0.1)
        u = rng.uniform(-1.5, 1.5)
        f_sx, pw_sx, qs_sx = fun(x, u)
        f_np = PLANT.f(0.0, x, u, p)
        pw_np = np.array([float(v) for v in PLANT.power_terms(x, u, p).values()])
        assert np.asarray(f_sx).ravel() == pytest.approx(f_np, rel=1e-10, abs=1e-9)
        assert np.asarray(pw_sx).ravel() == pytest.approx(pw_np, rel=1e-10, abs=1e-9)
        assert float(qs_sx) == pytest.approx(float(PLANT.outputs(x, u, p)["supply_flow"]), rel=1e-10, abs=1e-15)
        assert np.all(np.isfinite(np.asarray(jac(x, u))))  # also at the closed centre x_v = 0


# ---------------------------------------------------------------------------------------------- physics
def test_null_pressure_at_centre_is_half_supply():
    # symmetric (equal-area, underlapped, matched) valve and cylinder, spool centred: both chambers settle
    # at p_null = (p_s + p_t)/2 (closed form: equal orifices in series, Merritt 1967, sec. 5.3)
    # oil-stiff circuit (1.5 GPa, Merritt sec. 2.5) so the centre settles in milliseconds, not seconds
    p = params(valve=Valve(underlap=0.05e-3), precharge=20 * BAR, bulk_modulus=1.5e9, density=850.0)
    # each edge passes mass at its upstream density (rho ~ exp(p/B)): r_s sqrt(p_s - p) = r_p sqrt(p - p_t)
    from scipy.optimize import brentq

    t, x, _ = integrate(p, lambda t: 0.0, 0.1)
    ps, pt, b = p.supply.pressure, p.supply.tank_pressure, p.bulk_modulus
    p_null = brentq(lambda q: math.sqrt(ps - q) - math.exp((q - ps) / b) * math.sqrt(q - pt), pt + 1.0, ps - 1.0)
    assert p_null == pytest.approx(0.5 * (ps + pt), rel=2 * (ps - pt) / b)  # the midpoint, to dp/B
    assert x[4, -1] == pytest.approx(p_null, rel=1e-4)
    assert x[5, -1] == pytest.approx(p_null, rel=1e-4)


def test_steady_throttling_loss_equals_supply_minus_load_power():
    # the valve baseline's throttling loss equals the supply-minus-load power (steady state, viscous load)
    p = params()
    for command in (0.5, -0.8):
        x = steady_state(p, command, (0.3 * np.sign(command), 40 * BAR, 30 * BAR))
        pw = {k: float(v) for k, v in PLANT.power_terms(x, command, p).items()}
        throttle = sum(pw[k] for k in vc.THROTTLE_TERMS)
        load = p.load.viscous * x[3] ** 2  # b v^2
        # the balance holds at every instant; in steady motion the chambers still take the net mass the
        # density difference of A and B asks for (its enthalpy is the compression term, of order dp/B)
        assert throttle == pytest.approx(pw["supply_hydraulic"] - load - pw["compression"], rel=1e-9)
        assert throttle == pytest.approx(pw["supply_hydraulic"] - load, rel=COMPRESSIBLE)
        assert pw["compression"] == pytest.approx(0.0, abs=COMPRESSIBLE * pw["supply_hydraulic"])
        # velocity: Q^2 + (c^2 b / (rho a^2)) Q - c^2 (p_s - p_t)/rho = 0, c = C_d w |x_v| (closed form of
        # the two metering edges in series against a viscous load, Merritt 1967, eq 5-29)
        a, b, rho = p.cylinder.area_a, p.load.viscous, p.density
        c = p.valve.flow_coefficient * abs(command) * p.valve.stroke
        beta, gamma = c * c * b / (rho * a * a), c * c * (p.supply.pressure - p.supply.tank_pressure) / rho
        q = 0.5 * (-beta + np.sqrt(beta * beta + 4 * gamma))
        assert abs(x[3]) * a == pytest.approx(q, rel=COMPRESSIBLE)


def test_energy_balance_closes_with_relief_supply():
    p = relief_params()
    t, x, e = integrate(p, lambda t: 0.3 * np.sin(2 * np.pi * t), 1.0, quadratures=True)
    kinetic = 0.5 * p.load.mass * (x[3, -1] ** 2 - x[3, 0] ** 2)
    out = [e[k] for k in vc.POWER_TERMS if k not in ("supply_shaft", "pump_hydraulic", "supply_hydraulic")]
    residual = e["supply_shaft"] - sum(out) - kinetic
    assert abs(residual) < 1e-2 * e["supply_shaft"]  # required: closes to < 1 %
    assert abs(residual) < 1e-5 * e["supply_shaft"]  # in fact to the integrator tolerance
    valve_side = sum(e[k] for k in vc.THROTTLE_TERMS) + e["compression"] + kinetic
    valve_side += sum(e[k] for k in ("viscous", "coulomb", "spring", "end_stop_spring", "end_stop_damping", "external"))
    assert e["supply_hydraulic"] == pytest.approx(valve_side, rel=1e-5)
    # most of the fixed pump's flow is dumped over the relief: the baseline's dominant loss here
    assert e["relief"] > sum(e[k] for k in vc.THROTTLE_TERMS) > 0
    assert np.max(x[6]) <= p.supply.pressure + p.supply.relief_override * 1.001  # relief limits the supply


def test_relief_supply_settles_at_override_with_valve_closed():
    # valve closed (critically lapped, centred): all pump flow over the relief, p_s -> p_crack + override
    p = replace(relief_params(), bulk_modulus=1.5e9, density=850.0)  # oil-stiff: settles in ms
    t, x, _ = integrate(p, lambda t: 0.0, 0.1)
    assert x[6, -1] == pytest.approx(p.supply.pressure + p.supply.relief_override, rel=COMPRESSIBLE)


# ------------------------------------------------------------------------------------------ diagnostics
CYL_SINGLE = Cylinder(283.5e-6, 200e-6, 0.1016, 2.7e-5, 4.2e-5)


def test_check_drive_catches_too_low_supply():
    p = params()
    peak = 3000.0  # [N] needs 3000 / 283.5 mm^2 = 105.8 bar at stall, the supply has 70
    check = vc.check_drive([peak, -0.5 * peak], [0.1, -0.1], p.cylinder, p.valve, p.supply, p.density)
    assert check.status == "supply-pressure-too-low" and not check.ok
    assert check.needed_pressure == pytest.approx(peak / p.cylinder.area_a)
    assert check.available_pressure == pytest.approx(70 * BAR)
    assert "supply pressure too low" in check.message and "105.8 bar" in check.message
    assert check.to_frame().loc[0, "drive_status"] == "supply-pressure-too-low"


@pytest.mark.parametrize("cylinder", [None, CYL_SINGLE], ids=["double-rod", "single-rod"])
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_check_drive_available_flow_matches_plant_at_full_command(cylinder, direction):
    # cross-method: the plant's steady velocity at full command against a constant resisting force is the
    # largest velocity check_drive admits, so its available flow must equal a_d * v_plant
    force = 500.0 * direction  # [N] the actuator must push this way
    p = params(load=Load(mass=10.0, force=force))  # a load force opposes +x when positive
    if cylinder is not None:
        p = replace(p, cylinder=cylinder)
    x = steady_state(
        p, direction, (0.5 * direction, 50 * BAR, 20 * BAR) if direction > 0 else (-0.5, 20 * BAR, 50 * BAR)
    )
    v_plant = x[3]
    check = vc.check_drive(force, v_plant, p.cylinder, p.valve, p.supply, p.density)
    a_d = p.cylinder.area_a if direction > 0 else p.cylinder.area_b
    assert check.available_flow == pytest.approx(a_d * abs(v_plant), rel=COMPRESSIBLE)
    assert check.needed_rated_flow == pytest.approx(p.valve.rated_flow, rel=COMPRESSIBLE)  # at the limit
    # 20 % faster than the plant can go: the valve is reported too small, with the rating it would need
    fast = vc.check_drive(force, 1.2 * v_plant, p.cylinder, p.valve, p.supply, p.density)
    assert fast.status == "valve-too-small"
    assert fast.needed_rated_flow == pytest.approx(1.2 * p.valve.rated_flow, rel=COMPRESSIBLE)
    assert "valve too small" in fast.message
    assert vc.check_drive(force, 0.8 * v_plant, p.cylinder, p.valve, p.supply, p.density).ok


def test_size_baseline_passes_its_own_check_and_the_plant_reaches_the_speed():
    p = params()
    t = np.linspace(0.0, 1.0, 201)  # 1 Hz, 20 mm sine on the thesis load (thesis ch. V duty)
    pos, vel, acc = (
        0.02 * np.sin(2 * np.pi * t),
        0.04 * np.pi * np.cos(2 * np.pi * t),
        -0.08 * np.pi**2 * np.sin(2 * np.pi * t),
    )
    force = vc.load_demand(p.load, pos, vel, acc)
    valve, supply = vc.size_baseline(force, vel, p.cylinder, p.density)
    check = vc.check_drive(force, vel, p.cylinder, valve, supply, p.density)
    assert check.ok, check.message
    # supply at 3/2 of the peak load pressure (Merritt 1967, sec. 5.4 maximum-power point)
    peak_load_pressure = np.max(np.abs(force)) / p.cylinder.area_a
    assert supply.pressure - supply.tank_pressure == pytest.approx(1.5 * peak_load_pressure, rel=1e-9)
    assert check.needed_rated_flow == pytest.approx(valve.rated_flow / 1.1, rel=1e-9)
    # the plant at full command against the peak viscous load moves at least the peak demanded speed
    sized = replace(p, valve=valve, supply=supply)
    x = steady_state(sized, 1.0, (0.2, 5 * BAR, 2 * BAR))
    assert x[3] > np.max(vel)


def test_flow_gain_matches_plant_at_no_load():
    p = params(load=Load(mass=10.0))
    x = steady_state(p, 0.4, (0.2, 40 * BAR, 30 * BAR))
    assert p.cylinder.area_a * x[3] == pytest.approx(0.4 * vc.flow_gain(p), rel=COMPRESSIBLE)


def test_check_drive_counts_compression_flow_on_a_soft_circuit():
    # thesis rig: 700 kPa effective bulk modulus (Table II) makes the chamber compression flow V/B dp/dt
    # comparable to a v at 1 Hz; a valve sized for a v alone is then reported too small, not "tracking failed"
    p = params(load=Load(mass=29.5, viscous=400.0), bulk_modulus=7e5, density=998.2)  # thesis ch. V, Table II
    t = np.linspace(0.0, 1.0, 401)
    w = 2 * np.pi
    pos, vel, acc = 0.02 * np.sin(w * t), 0.02 * w * np.cos(w * t), -0.02 * w * w * np.sin(w * t)
    force = vc.load_demand(p.load, pos, vel, acc)
    force_rate = np.gradient(force, t)
    valve, supply = vc.size_baseline(force, vel, p.cylinder, p.density)
    assert vc.check_drive(force, vel, p.cylinder, valve, supply, p.density).ok
    soft = vc.check_drive(force, vel, p.cylinder, valve, supply, p.density, force_rate, p.bulk_modulus)
    assert soft.status == "valve-too-small" and soft.needed_flow > 1.2 * p.cylinder.area_a * np.max(vel)
    valve2, supply2 = vc.size_baseline(
        force, vel, p.cylinder, p.density, force_rate=force_rate, bulk_modulus=p.bulk_modulus
    )
    assert vc.check_drive(force, vel, p.cylinder, valve2, supply2, p.density, force_rate, p.bulk_modulus).ok
