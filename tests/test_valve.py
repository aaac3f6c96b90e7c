"""4-way proportional valve and supply (vdesign.hydraulics.valve, .supply; velocity-control paper eqs 20-28)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from vdesign.hydraulics import supply as sp
from vdesign.hydraulics import valve as vl

RHO = 850.0  # [kg/m^3] ISO VG 32 at 40 degC (vdesign.fluids preset)
P_T = 101325.0  # [Pa] vented tank, absolute
P_S = 70e5 + P_T  # [Pa] 70 bar gauge supply
BAR = 1e5


def closed_form(cda: float, dp: float, rho: float = RHO) -> float:
    """Turbulent orifice law, velocity-control paper eqs 23-26 (Merritt 1967, eq 3-3), computed independently."""
    return cda * np.sqrt(2.0 * abs(dp) / rho) * np.sign(dp)


@pytest.mark.parametrize("dp", [0.5 * BAR, 3.0 * BAR, 35.0 * BAR, 210.0 * BAR, -12.0 * BAR])
def test_orifice_flow_is_the_turbulent_law_above_transition(dp):
    cda = 0.61 * 2e-6  # [m^2] C_d 0.61 (sharp edge, Merritt sec. 3.2) on 2 mm^2
    got = float(vl.orifice_flow(cda, dp, RHO, transition_pressure=1e4))
    assert got == pytest.approx(closed_form(cda, dp), rel=1e-12)


def test_orifice_laminar_region_is_c1_odd_and_finite_at_zero():
    cda, p_tr = 1e-6, 1e4
    h = 1e-3
    for side in (-1.0, 1.0):  # value and slope continuous at +-p_tr (C1 join with the turbulent law)
        below = float(vl.orifice_flow(cda, side * (p_tr - h), RHO, p_tr))
        above = float(vl.orifice_flow(cda, side * (p_tr + h), RHO, p_tr))
        assert below == pytest.approx(above, rel=1e-6)
        slope_turbulent = cda * np.sqrt(2.0 / RHO) / (2.0 * np.sqrt(p_tr))  # d/ddp of closed form at p_tr
        slope_in = (
            float(vl.orifice_flow(cda, side * (p_tr - h), RHO, p_tr))
            - float(vl.orifice_flow(cda, side * (p_tr - 2 * h), RHO, p_tr))
        ) / h
        assert side * slope_in == pytest.approx(slope_turbulent, rel=1e-4)
    # odd, and the Jacobian at dp = 0 is finite (CasADi, symbolic)
    assert float(vl.orifice_flow(cda, -500.0, RHO, p_tr)) == -float(vl.orifice_flow(cda, 500.0, RHO, p_tr))
    dp = ca.SX.sym("dp")
    jac = ca.Function("j", [dp], [ca.jacobian(vl.orifice_flow(cda, dp, RHO, p_tr), dp)])
    slope0 = float(jac(0.0))
    assert np.isfinite(slope0) and slope0 > 0.0


def test_rated_flow_at_rated_drop_per_land():
    # catalogue rating (Moog: rated flow at 35 bar per land): full command, 35 bar across P->A
    valve = vl.Valve(rated_flow=20.0 / 60e3)
    q = vl.valve_flows(valve.stroke, P_S, P_T, P_S - 35 * BAR, P_T, valve, RHO)
    assert float(q.q_pa) == pytest.approx(20.0 / 60e3, rel=1e-12)
    # C_d w from the rating, computed independently
    assert valve.flow_coefficient == pytest.approx(20.0 / 60e3 / (valve.stroke * np.sqrt(2 * 35e5 / RHO)))


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_flow_direction_for_both_spool_signs(sign):
    valve = vl.Valve()
    p_a = p_b = 0.5 * (P_S + P_T)
    q = vl.valve_flows(sign * 0.6 * valve.stroke, P_S, P_T, p_a, p_b, valve, RHO)
    if sign > 0:  # P->A and B->T open, the others closed: A fills, B empties (extends)
        assert float(q.q_pa) > 0 and float(q.q_bt) > 0
        assert float(q.q_pb) == 0.0 and float(q.q_at) == 0.0
        assert float(q.q_a) > 0 and float(q.q_b) < 0
    else:  # P->B and A->T open: B fills, A empties (retracts)
        assert float(q.q_pb) > 0 and float(q.q_at) > 0
        assert float(q.q_pa) == 0.0 and float(q.q_bt) == 0.0
        assert float(q.q_b) > 0 and float(q.q_a) < 0
    # equal drops on both metering edges give equal flows: closed form
    cda = valve.flow_coefficient * 0.6 * valve.stroke
    assert abs(float(q.q_a)) == pytest.approx(closed_form(cda, P_S - p_a), rel=1e-12)


def test_open_centre_option_is_the_velocity_control_papers_eqs_23_to_28():
    valve = vl.Valve(open_centre=True)
    x_vmax = 2.0 * valve.stroke  # the velocity-control paper's spool coordinate runs 0..x_vmax, centre at x_vmax/2
    cdw = valve.flow_coefficient
    p_a, p_b = 40 * BAR, 25 * BAR
    for x in (-0.8 * valve.stroke, 0.0, 0.3 * valve.stroke):
        xs = x + valve.stroke
        qa_ = cdw * (x_vmax - xs) * np.sqrt(2 * (p_a - P_T) / RHO)  # eq 23
        qb_ = cdw * xs * np.sqrt(2 * (P_S - p_a) / RHO)  # eq 24
        qc_ = cdw * (x_vmax - xs) * np.sqrt(2 * (P_S - p_b) / RHO)  # eq 25
        qd_ = cdw * xs * np.sqrt(2 * (p_b - P_T) / RHO)  # eq 26
        q = vl.valve_flows(x, P_S, P_T, p_a, p_b, valve, RHO)
        assert float(q.q_a) == pytest.approx(qb_ - qa_, rel=1e-12)  # eq 27
        assert float(q.q_b) == pytest.approx(qc_ - qd_, rel=1e-12)  # eq 28


def test_null_pressure_of_symmetric_underlapped_valve_is_half_supply():
    # blocked ports, centred spool: P->A and A->T are equal orifices in series, so q_pa = q_at gives
    # p_a = (p_s + p_t)/2 (closed form, Merritt 1967, sec. 5.3)
    for valve in (vl.Valve(underlap=0.05e-3), vl.Valve(leakage_opening=1e-6), vl.Valve(open_centre=True)):

        def net_a(p_a, valve=valve):
            return float(vl.valve_flows(0.0, P_S, P_T, p_a, P_T, valve, RHO).q_a)

        p_null = brentq(net_a, P_T + 1.0, P_S - 1.0, xtol=1e-6)
        assert p_null == pytest.approx(0.5 * (P_S + P_T), rel=1e-9)


def test_throttling_power_identity_at_random_states():
    # (p_s - p_t) q_s = sum(Q dp) + (p_a - p_t) q_a + (p_b - p_t) q_b at every instant (power bookkeeping)
    rng = np.random.default_rng(7)
    valve = vl.Valve(underlap=0.02e-3, leakage_opening=0.5e-6)
    for _ in range(20):
        x = rng.uniform(-1.2, 1.2) * valve.stroke
        p_a, p_b = rng.uniform(0.1, 1.1, size=2) * P_S
        q = vl.valve_flows(x, P_S, P_T, p_a, p_b, valve, RHO)
        pw = vl.throttling_power(q, P_S, P_T, p_a, p_b)
        lhs = (P_S - P_T) * float(q.q_supply)
        rhs = float(pw.total) + (p_a - P_T) * float(q.q_a) + (p_b - P_T) * float(q.q_b)
        assert lhs == pytest.approx(rhs, rel=1e-10, abs=1e-9)
        assert min(float(pw.p_pa), float(pw.p_at), float(pw.p_pb), float(pw.p_bt)) >= 0.0


def test_spool_step_response_is_second_order_eq_22():
    valve = vl.Valve()
    wn, z, s = valve.natural_frequency, valve.damping, valve.stroke
    sol = solve_ivp(
        lambda t, y: [y[1], vl.spool_acceleration(y[0], y[1], 0.5, valve)],
        (0.0, 0.03),
        [0.0, 0.0],
        rtol=1e-10,
        atol=1e-14,
        dense_output=True,
    )
    t = np.linspace(0.0, 0.03, 31)
    wd = wn * np.sqrt(1 - z * z)  # underdamped step of eq 22 with gain k_v = stroke (closed form)
    expected = 0.5 * s * (1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / np.sqrt(1 - z * z) * np.sin(wd * t)))
    assert sol.sol(t)[0] == pytest.approx(expected, abs=1e-9 * s)
    # command saturates at +-1: u = 3 holds the spool at the stroke
    assert float(vl.spool_acceleration(s, 0.0, 3.0, valve)) == 0.0


def test_valve_functions_match_on_casadi_sx():
    valve = vl.Valve(underlap=0.01e-3, leakage_opening=0.2e-6)
    syms = ca.SX.sym("s", 5)
    q = vl.valve_flows(syms[0], syms[1], P_T, syms[2], syms[3], valve, RHO)
    pw = vl.throttling_power(q, syms[1], P_T, syms[2], syms[3])
    acc = vl.spool_acceleration(syms[0], 0.0, syms[4], valve)
    fun = ca.Function("v", [syms], [ca.vertcat(*q, pw.total, acc)])
    jac = ca.Function("j", [syms], [ca.jacobian(ca.vertcat(*q, pw.total), syms)])
    for point in (
        [0.3e-3, P_S, 30 * BAR, 20 * BAR, 0.4],
        [-0.2e-3, P_S, 20 * BAR, 20 * BAR, -2.0],
        [0.0] + [P_T] * 3 + [0],
    ):
        num = vl.valve_flows(point[0], point[1], P_T, point[2], point[3], valve, RHO)
        npw = vl.throttling_power(num, point[1], P_T, point[2], point[3])
        nacc = vl.spool_acceleration(point[0], 0.0, point[4], valve)
        expected = np.array([float(v) for v in (*num, npw.total, nacc)])
        assert np.asarray(fun(point)).ravel() == pytest.approx(expected, rel=1e-12, abs=1e-15)
        assert np.all(np.isfinite(np.asarray(jac(point))))  # also at dp = 0 and x_v = 0


def test_valve_rejects_bad_parameters():
    with pytest.raises(ValueError, match="rated_flow"):
        vl.Valve(rated_flow=0.0)
    with pytest.raises(ValueError, match="overlap"):
        vl.Valve(underlap=-1e-3)


# --------------------------------------------------------------------------------------------- supply
def test_relief_valve_limits_supply_pressure():
    # fixed pump, valve closed: all pump flow goes over the relief, p_s -> p_crack + override
    # (G (p - p_crack) = Q_pump with G = Q_pump / override: closed form)
    supply = sp.Supply(model="relief")
    bulk = 1.5e9
    sol = solve_ivp(
        lambda t, y: [sp.supply_pressure_rate(y[0], 0.0, supply, bulk)],
        (0.0, 0.2),
        [supply.tank_pressure],
        method="LSODA",
        rtol=1e-9,
        atol=1.0,
    )
    limit = supply.pressure + supply.relief_override
    assert sol.y[0, -1] == pytest.approx(limit, rel=1e-6)
    assert np.max(sol.y[0]) <= limit * (1 + 1e-6)
    # with the valve drawing half the pump flow, the relief passes the other half
    q = 0.5 * supply.pump_flow
    p_half = brentq(lambda p: sp.supply_pressure_rate(p, q, supply, bulk), supply.tank_pressure, 2 * limit)
    assert p_half == pytest.approx(supply.pressure + 0.5 * supply.relief_override, rel=1e-6)


def test_compensated_pump_holds_pressure_without_relief_flow():
    supply = sp.Supply(model="relief", pump="compensated")
    q = 0.25 * supply.pump_flow  # the compensator destrokes to 25 %: p = destroke + 0.75 band (closed form)
    p_eq = brentq(lambda p: sp.supply_pressure_rate(p, q, supply, 1.5e9), supply.tank_pressure, 2 * supply.pressure)
    assert p_eq == pytest.approx(supply.destroke_pressure + 0.75 * supply.compensator_band, rel=1e-6)
    assert float(sp.relief_flow(p_eq, supply)) < 1e-5 * supply.pump_flow  # softplus tail, 2.75 bar below cracking


def test_supply_power_balance_and_efficiency():
    for supply in (sp.Supply(), sp.Supply(model="relief")):
        p_s, q = supply.pressure + 2e5, 0.4 * supply.pump_flow
        pw = sp.supply_powers(p_s, q, supply)
        assert float(pw.hydraulic) == pytest.approx(float(pw.relief + pw.compression + pw.delivered), rel=1e-12)
        # shaft power = supply pressure x supply flow / overall pump efficiency (0.85 default)
        assert float(pw.shaft) == pytest.approx(float(pw.hydraulic) / 0.85, rel=1e-12)
    ideal = sp.supply_powers(sp.Supply().pressure, 1e-4, sp.Supply())
    assert float(ideal.hydraulic) == pytest.approx(70e5 * 1e-4, rel=1e-12)
