"""Entrained air in the plant: Merritt's effective modulus versus pressure, on numbers and symbols.

Expected values come from closed forms written out here (Merritt 1967 eq 2-39 by hand, the tangent modulus
``-V dp/dV`` of a liquid-gas mixture by numerical differentiation of its volume, the hydraulic natural
frequency ``w_h = sqrt(B a^2/m (1/Va + 1/Vb))``, Merritt eq 6-45) and from the energy balance's own
definition (input minus every term).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vdesign.assemble import pump_plant_from_study, setup_from_study
from vdesign.energy import energy_balance
from vdesign.hydraulics.air import EntrainedAir, chamber_bulk_modulus, stiffest_pressure
from vdesign.hydraulics.cylinder import Cylinder, chamber_volumes
from vdesign.hydraulics.load import Load
from vdesign.hydraulics.stator import Stator
from vdesign.plants.pump_cylinder import PUMP_CYLINDER, PumpCylinderParams, chamber_modulus
from vdesign.plants.valve_cylinder import VALVE_CYLINDER, from_pump_params
from vdesign.simulation import simulate
from vdesign.study import StudyError, parse_study

P_ATM = 101325.0  # ISO 2533 standard atmosphere [Pa]


def _mixture_tangent_modulus(bl: float, a: float, p0: float, n: float, p: float) -> float:
    """``-V dp/dV`` of liquid (modulus ``bl``) plus gas (``p V^n`` constant) by central differences of V(p).

    Per unit volume at ``p0``: gas ``a (p0/p)^(1/n)``, liquid ``(1 - a) exp(-(p - p0)/bl)`` (a constant
    tangent modulus); Merritt's sum keeps the liquid volume at ``1 - a`` in the gas fraction, which differs from
    this by a relative ``(p - p0)/bl``.
    """

    def volume(q: float) -> float:
        return a * (p0 / q) ** (1.0 / n) + (1.0 - a) * math.exp(-(q - p0) / bl)

    h = 1e-5 * p
    dv_dp = (volume(p + h) - volume(p - h)) / (2.0 * h)
    return -volume(p) / dv_dp


@settings(max_examples=60, deadline=None)
@given(
    bl=st.floats(5e8, 3e9),
    a=st.floats(1e-4, 0.1),
    p=st.floats(2e4, 3e7),
    n=st.sampled_from([1.0, 1.2, 1.4]),
    p0=st.floats(5e4, 2e5),
)
def test_chamber_modulus_is_the_mixture_tangent_modulus(bl: float, a: float, p: float, n: float, p0: float) -> None:
    air = EntrainedAir(liquid_bulk_modulus=bl, air_fraction=a, reference_pressure=p0, polytropic_index=n)
    expected = _mixture_tangent_modulus(bl, a, p0, n, p)
    # tolerance: Merritt's uncompressed liquid in the gas fraction, (p - p0)/bl, plus the differencing error
    assert float(chamber_bulk_modulus(air, p)) == pytest.approx(expected, rel=abs(p - p0) / bl + 1e-6)


@pytest.mark.parametrize("pressure", [1.0e5, 5.0e5, 2.0e6, 2.0e7])
def test_series_springs_at_a_few_pressures_by_hand(pressure: float) -> None:
    # series springs, isothermal, 2 % air at 1 atm in water (2.18 GPa) behind a hose of C/V = 2e-10 1/Pa, with
    # the liquid compressed to p in the gas fraction and the hose term on the liquid share (vdesign.fluids)
    bl, a, c_over_v = 2.18e9, 0.02, 2e-10
    gas = a * P_ATM / pressure
    liquid = (1.0 - a) * math.exp(-(pressure - P_ATM) * (1.0 / bl + c_over_v))
    e = gas / (liquid + gas)
    expected = 1.0 / ((1.0 - e) * (1.0 / bl + c_over_v) + e / pressure)
    air = EntrainedAir(liquid_bulk_modulus=bl, air_fraction=a, compliance_ratio=c_over_v, pressure_floor=2339.0)
    assert float(chamber_bulk_modulus(air, pressure)) == pytest.approx(expected, rel=1e-12)
    # Merritt 1967 eq 2-39 as printed: the liquid at its reference volume in e, C/V on the whole mixture
    e_m = gas / (1.0 - a + gas)
    merritt = 1.0 / ((1.0 - e_m) / bl + e_m / pressure + c_over_v)
    tolerance = abs(pressure - P_ATM) * (1.0 / bl + c_over_v) + e_m * c_over_v * merritt + 1e-12
    assert float(chamber_bulk_modulus(air, pressure)) == pytest.approx(merritt, rel=tolerance)


def test_symbolic_and_numeric_agree() -> None:
    air = EntrainedAir(liquid_bulk_modulus=1.5e9, air_fraction=0.03, polytropic_index=1.4, pressure_floor=1e4)
    p = ca.SX.sym("p")
    fun = ca.Function("b", [p], [chamber_bulk_modulus(air, p)])
    for value in (5e3, 1e4, 3e5, 4e6, 3e7):  # 5 kPa: below the floor, held there
        assert float(fun(value)) == pytest.approx(float(chamber_bulk_modulus(air, value)), rel=1e-14)
    assert float(fun(5e3)) == pytest.approx(float(chamber_bulk_modulus(air, 1e4)), rel=1e-14)


def test_stiffest_pressure_bounds_the_modulus() -> None:
    # past the probe pressure the modulus is within 1 % of its limit 1/(1/B_l + C/V), and it only grows
    air = EntrainedAir(liquid_bulk_modulus=1.8e9, air_fraction=0.05, polytropic_index=1.4, compliance_ratio=1e-10)
    limit = 1.0 / (1.0 / 1.8e9 + 1e-10)
    p_hi = stiffest_pressure(air)
    pressures = np.geomspace(1e4, 10 * p_hi, 200)
    moduli = chamber_bulk_modulus(air, pressures)
    assert np.all(np.diff(moduli) > 0.0)
    assert float(chamber_bulk_modulus(air, p_hi)) >= limit / 1.0101 and np.all(moduli < limit)


def _made_up_plant(air: EntrainedAir | None, precharge: float, bulk: float) -> PumpCylinderParams:
    """A 50 mm bore, 25 mm rod double-rod axis with 80 kg and no friction or leakage (unlike the thesis rig)."""
    cyl = Cylinder.from_geometry(bore=0.05, rod=0.025, stroke=0.3, dead_volume_a=4e-5, dead_volume_b=6e-5)
    return PumpCylinderParams(
        cylinder=cyl,
        load=Load(mass=80.0),
        stator=Stator(travel=1e-3),
        pump_constant=0.3,
        leakage_coefficient=0.0,
        bulk_modulus=bulk,
        vapour_pressure=1e4,
        precharge=precharge,
        air=air,
    )


@pytest.mark.parametrize("precharge", [1.5e5, 5e5, 2e6])
@pytest.mark.parametrize("fraction", [0.002, 0.02])
def test_natural_frequency_drops_with_air_as_merritt_says(precharge: float, fraction: float) -> None:
    # linearised plant at rest: eigenvalues +-i w_h with w_h = sqrt(B_e(p0) a^2/m (1/Va + 1/Vb)) (Merritt eq 6-45)
    bl = 1.6e9
    air = EntrainedAir(liquid_bulk_modulus=bl, air_fraction=fraction, pressure_floor=1e4)
    gas = fraction * P_ATM / precharge  # series springs, isothermal, written out (the liquid compressed to p too)
    e = gas / ((1.0 - fraction) * math.exp(-(precharge - P_ATM) / bl) + gas)
    b_e = 1.0 / ((1.0 - e) / bl + e / precharge)
    z = ca.SX.sym("z", 4)
    frequencies = []
    for plant_air, bulk in ((None, bl), (air, b_e)):
        p = _made_up_plant(plant_air, precharge, bulk)
        jac = ca.Function("j", [z], [ca.jacobian(PUMP_CYLINDER.f(0.0, z, 0.0, p), z)])
        eig = np.linalg.eigvals(np.array(jac(PUMP_CYLINDER.initial_state(p))))
        frequencies.append(float(np.max(np.abs(eig.imag))))
        va, vb = chamber_volumes(p.cylinder, 0.0)
        area = p.cylinder.area_a
        expected = math.sqrt(bulk * area**2 / p.load.mass * (1.0 / va + 1.0 / vb))
        assert frequencies[-1] == pytest.approx(expected, rel=1e-6)
    assert frequencies[1] / frequencies[0] == pytest.approx(math.sqrt(b_e / bl), rel=1e-6)


def test_chamber_rates_take_each_chambers_own_pressure() -> None:
    # dp/dt = B_e(p)/V (Q - a v) in each chamber, pump and valve plants (thesis eq 4-3; velocity-control paper,
    # eqs 29-30)
    air = EntrainedAir(liquid_bulk_modulus=1.6e9, air_fraction=0.01, pressure_floor=1e4)
    p = _made_up_plant(air, 3e5, float(chamber_bulk_modulus(air, 3e5)))
    x = np.array([0.02, 0.05, 4e6, 2e5])
    dx = PUMP_CYLINDER.f(0.0, x, 0.4e-3, p)
    out = PUMP_CYLINDER.outputs(x, 0.4e-3, p)
    va, vb = chamber_volumes(p.cylinder, x[0])
    a = p.cylinder.area_a

    # the pump delivers the mass it draws at B (y > 0): A receives Q v(p_a)/v(p_b), v the mixture's volume by hand
    def volume(q: float) -> float:
        return 0.99 * math.exp(-(q - P_ATM) / 1.6e9) + 0.01 * P_ATM / q

    q_in = out["flow_a"] * volume(4e6) / volume(2e5)
    assert dx[2] == pytest.approx(float(chamber_bulk_modulus(air, 4e6)) / va * (q_in - a * x[1]), rel=1e-9)
    assert dx[3] == pytest.approx(float(chamber_bulk_modulus(air, 2e5)) / vb * (-out["flow_a"] + a * x[1]), rel=1e-9)
    assert chamber_modulus(p, 4e6) > 10 * chamber_modulus(p, 2e5)
    v = from_pump_params(p, density=870.0)
    for spool in (0.0, 0.4 * v.valve.stroke):  # centred, then open: the chamber flows come from the valve
        xv = np.array([spool, 0.0, 0.02, 0.05, 4e6, 2e5])
        dxv = VALVE_CYLINDER.f(0.0, xv, 0.0, v)
        out_v = VALVE_CYLINDER.outputs(xv, 0.0, v)
        # P->A arrives at A's density, A->T and B->T leave at their chambers' own (mass at the upstream density)
        into_a = out_v["flow_pa"] * volume(4e6) / volume(out_v["supply_pressure"]) - out_v["flow_at"]
        into_b = out_v["flow_pb"] * volume(2e5) / volume(out_v["supply_pressure"]) - out_v["flow_bt"]
        expected_a = float(chamber_bulk_modulus(air, 4e6)) / va * (into_a - a * xv[3])
        expected_b = float(chamber_bulk_modulus(air, 2e5)) / vb * (into_b + a * xv[3])
        assert dxv[4] == pytest.approx(expected_a, rel=1e-9) and dxv[5] == pytest.approx(expected_b, rel=1e-9)
    assert out_v["flow_a"] != 0.0


def _rig(air_fraction: float, **fluid: object) -> dict:
    """A made-up rig unlike the thesis's: 40 mm bore on ISO VG 46 at 50 degC, 120 kg, a 7-vane pump."""
    return {
        "pump": {
            "type": "vane",
            "stator_radius": "30 mm",
            "rotor_radius": "27 mm",
            "vane_width": "2.5 mm",
            "depth": "30 mm",
            "vane_count": 7,
            "speed": "1450 rpm",
            "max_offset": "1.5 mm",
        },
        "fluid": {"preset": "iso-vg-46", "temperature": "50 degC", "air_fraction": air_fraction, **fluid},
        "cylinder": {"bore": "40 mm", "rod": "20 mm", "stroke": "200 mm", "precharge": "3 bar"},
        "load": {"mass": "120 kg", "viscous": "800 N*s/m", "coulomb": "40 N"},
        "controller": {"type": "smc"},
        "trajectory": {"type": "sine", "amplitude": "30 mm", "frequency": "0.5 Hz", "duration": "2 s"},
        "simulation": {"control_rate": "1 kHz", "integrator": "rk"},
    }


@pytest.mark.parametrize("fraction, index", [(0.01, 1.0), (0.05, 1.4)])
def test_study_air_reaches_the_plant_and_the_energy_still_balances(fraction: float, index: float) -> None:
    study = parse_study(_rig(fraction, polytropic_index=index), name="air")
    params = pump_plant_from_study(study)
    assert params.air is not None and params.air.air_fraction == fraction and params.air.polytropic_index == index
    # the controllers' nominal modulus is the chamber's at the precharge (the constant model's value)
    assert params.bulk_modulus == pytest.approx(float(chamber_modulus(params, params.precharge)), rel=1e-12)
    result = simulate(setup_from_study(study))
    assert result.status == "ok"
    pa = result.states[:, 2]
    assert pa.max() > 3 * params.precharge  # the run reaches pressures where the air has shrunk
    bal = energy_balance(result)
    assert abs(bal.residual) < 1e-6 * bal.energy_in


def test_no_air_or_a_fixed_modulus_keeps_the_constant_model() -> None:
    assert pump_plant_from_study(parse_study(_rig(0.0), name="a")).air is None
    fixed = parse_study(_rig(0.01, effective_bulk_modulus="50 MPa"), name="b")
    params = pump_plant_from_study(fixed)
    assert params.air is None and params.bulk_modulus == 5e7


@pytest.mark.parametrize(
    "fluid, key",
    [({"vapour_pressure": 0.0}, "fluid.vapour_pressure"), ({"polytropic_index": 1.7}, "fluid.polytropic_index")],
)
def test_bad_air_inputs_name_their_key(fluid: dict, key: str) -> None:
    with pytest.raises(StudyError, match=f"^{key}: "):
        pump_plant_from_study(parse_study(_rig(0.02, **fluid), name="bad"))


def test_air_runs_on_the_parametrised_code_generated_loop() -> None:
    # the loop whose numbers are inputs is built only when it matches the loop with the numbers built in
    # (vdesign.closedloop._build_structure checks both at three states): air keeps that path
    import vdesign.closedloop as closed

    setup = setup_from_study(parse_study(_rig(0.02), name="air"))
    assert setup.params.air is not None
    assert closed.parametric_loop(setup, 10) is not None


def test_rk_substeps_cover_the_stiffness_air_reaches_at_high_pressure() -> None:
    # the modulus grows ~150x from 1 atm to 100 bar with 1 % air: probing only the precharge would take too few
    # RK4 steps; the probe at stiffest_pressure bounds every |eigenvalue| the run can meet
    from vdesign.closedloop import _worst_eigenvalue

    air = EntrainedAir(liquid_bulk_modulus=1.6e9, air_fraction=0.01, pressure_floor=1e4)
    p = _made_up_plant(air, 2e5, float(chamber_bulk_modulus(air, 2e5)))
    scale = PUMP_CYLINDER.state_scale(p)
    z = ca.SX.sym("z", 4)
    u = ca.SX.sym("u")
    jac = ca.Function("j", [z, u], [ca.jacobian(PUMP_CYLINDER.f(0.0, z * scale, u, p) / scale, z)])
    x0 = PUMP_CYLINDER.initial_state(p)
    probed = _worst_eigenvalue(jac, PUMP_CYLINDER, p, x0, scale)
    for pressure in (1e6, 1e7, 3e7):
        hot = np.array([0.0, 0.0, pressure, pressure])
        assert probed >= float(np.max(np.abs(np.linalg.eigvals(np.array(jac(hot / scale, 0.0)))))) * 0.99
    at_start = float(np.max(np.abs(np.linalg.eigvals(np.array(jac(x0 / scale, 0.0))))))
    assert probed > 5 * at_start
