"""Mass-conserving hydraulics: the pump, its gap, the check valves and the accumulator pass mass, not volume.

Expected values come from closed forms written out here: the density law of a constant bulk modulus,
``rho ~ exp(p/B)`` (``B = rho dp/drho``, Merritt, Hydraulic Control Systems, 1967, sec. 2.3), and of a liquid
with entrained air, ``1/rho ~ (1 - a) exp(-(p - p0)/B_l) + a (p0/p)^(1/n)`` (liquid at a constant modulus,
polytropic gas); the precompression flow ``Q (1 - rho_in/rho_out)`` and its energy ``Q dp - Q B (1 -
exp(-dp/B))`` integrated by hand; invariants that hold for any run (the inventory of a closed circuit, the
inventory change of a charged one equal to what its supply delivered, the energy balance's own definition).
The actuators are our own, unlike the thesis rig: oil, entrained air, a single-rod cylinder, each circuit.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vdesign.assemble import setup_from_study
from vdesign.energy import energy_balance
from vdesign.hydraulics.air import EntrainedAir
from vdesign.hydraulics.cylinder import Cylinder
from vdesign.hydraulics.density import density_ratio, enthalpy, tangent_modulus, volume_ratio
from vdesign.hydraulics.load import Load
from vdesign.hydraulics.stator import Stator
from vdesign.plants.pump_cylinder import PUMP_CYLINDER, PumpCylinderParams, fluid_inventory
from vdesign.simulation import simulate
from vdesign.study import parse_study, read_study_data

STUDIES = Path(__file__).resolve().parents[1] / "studies"
P_ATM = 101325.0  # ISO 2533 standard atmosphere [Pa]


# --------------------------------------------------------------------------------------- the density law
@settings(max_examples=40, deadline=None)
@given(
    bl=st.floats(5e8, 3e9),
    a=st.floats(1e-4, 0.05),
    n=st.sampled_from([1.0, 1.2, 1.4]),
    c=st.sampled_from([0.0, 3e-10]),
    p=st.floats(3e4, 3e7),
)
def test_density_law_tangent_is_the_modulus(bl: float, a: float, n: float, c: float, p: float) -> None:
    air = EntrainedAir(liquid_bulk_modulus=bl, air_fraction=a, polytropic_index=n, compliance_ratio=c,
                       pressure_floor=2e4)  # fmt: skip
    # d ln rho/dp = 1/B by central differences (relative step 1e-4: error ~1e-8 of a smooth function)
    h = 1e-4 * p
    slope = (math.log(float(density_ratio(p + h, 0.0, air))) - math.log(float(density_ratio(p - h, 0.0, air)))) / (
        2 * h
    )
    assert slope * float(tangent_modulus(p, 0.0, air)) == pytest.approx(1.0, rel=1e-6)
    # the volume by hand: liquid at its modulus (hose with it), polytropic gas
    by_hand = (1 - a) * math.exp(-(p - P_ATM) * (1 / bl + c)) + a * (P_ATM / p) ** (1 / n)
    assert float(volume_ratio(p, 0.0, air)) == pytest.approx(by_hand, rel=1e-12)
    # dh/dp = 1/rho (a barotropic fluid): the enthalpy's slope is the volume
    dh = (float(enthalpy(p + h, 0.0, air)) - float(enthalpy(p - h, 0.0, air))) / (2 * h)
    assert dh == pytest.approx(by_hand, rel=1e-6)


def test_density_law_below_the_floor_keeps_the_floor_modulus() -> None:
    air = EntrainedAir(liquid_bulk_modulus=1.5e9, air_fraction=0.01, pressure_floor=1e4)
    b_floor = float(tangent_modulus(1e4, 0.0, air))
    for p in (2e3, 6e3):  # rho follows exp(p/B_floor) from the floor down
        expected = float(density_ratio(1e4, 0.0, air)) * math.exp((p - 1e4) / b_floor)
        assert float(density_ratio(p, 0.0, air)) == pytest.approx(expected, rel=1e-12)


def test_constant_modulus_law_by_hand() -> None:
    for b in (7e5, 8e8, 1.5e9):  # thesis Table II water rig, an oil circuit, gas-free oil
        for p in (2e5, 3e6):
            assert float(density_ratio(p, b)) == pytest.approx(math.exp((p - P_ATM) / b), rel=1e-12)
            assert float(enthalpy(p, b)) == pytest.approx(P_ATM + b * (1 - math.exp(-(p - P_ATM) / b)), rel=1e-12)


# ----------------------------------------------------------------------------- precompression by hand
def _axis(bulk: float = 1.2e9, air: EntrainedAir | None = None, leak: float = 0.0) -> PumpCylinderParams:
    """A 63/36 mm double-rod axis, 250 kg, no friction (unlike the thesis rig)."""
    cyl = Cylinder.from_geometry(bore=0.063, rod=0.036, stroke=0.4, dead_volume_a=1.5e-4, dead_volume_b=1.5e-4)
    return PumpCylinderParams(
        cylinder=cyl,
        load=Load(mass=250.0),
        stator=Stator(travel=2e-3),
        pump_constant=0.05,
        leakage_coefficient=leak,
        bulk_modulus=bulk,
        vapour_pressure=2000.0,
        precharge=5e5,
        air=air,
    )


@pytest.mark.parametrize("bulk", [7e5, 1.2e9])
@pytest.mark.parametrize("y", [1.5e-3, -1.5e-3])
@pytest.mark.parametrize("pa, pb", [(80e5, 5e5), (5e5, 60e5)])  # pumping and motoring, either direction
def test_precompression_flow_is_the_closed_form(bulk: float, y: float, pa: float, pb: float) -> None:
    p = _axis(bulk)
    x = np.array([0.0, 0.0, pa, pb])
    dx = PUMP_CYLINDER.f(0.0, x, y, p)
    va, vb = p.cylinder.volume_a0, p.cylinder.volume_b0
    q_a, q_b = float(dx[2]) * va / bulk, float(dx[3]) * vb / bulk  # volume flows in, at the chambers' densities
    q = p.pump_constant * y
    # the pump sweeps q at its inlet (B for q > 0) and delivers that mass: rho_in/rho_out = exp((p_in - p_out)/B)
    if q > 0:
        assert q_b == pytest.approx(-q, rel=1e-12)
        assert q_a == pytest.approx(q * math.exp((pb - pa) / bulk), rel=1e-12)
        loss = q - q_a
        dp = pa - pb
    else:
        assert q_a == pytest.approx(q, rel=1e-12)
        assert q_b == pytest.approx(-q * math.exp((pa - pb) / bulk), rel=1e-12)
        loss = -q - q_b
        dp = pb - pa
    assert loss == pytest.approx(abs(q) * (1 - math.exp(-dp / bulk)), rel=1e-9)
    if abs(dp) / bulk < 1e-2:  # the first-order form Q dp/B for a stiff fluid
        assert loss == pytest.approx(abs(q) * dp / bulk, rel=abs(dp) / bulk)
    # its energy: Q dp less the enthalpy rho_in Q int dp/rho of the delivered mass, Q dp - Q B (1 - exp(-dp/B))
    power = PUMP_CYLINDER.power_terms(x, y, p)
    expected = abs(q) * (dp - bulk * (1 - math.exp(-dp / bulk)))
    assert float(power["precompression"]) == pytest.approx(expected, rel=1e-6, abs=1e-12 * abs(q * dp))
    assert float(power["precompression"]) >= 0.0  # also while motoring: never a gain


def test_precompression_with_entrained_air_by_hand() -> None:
    air = EntrainedAir(liquid_bulk_modulus=1.6e9, air_fraction=0.01, polytropic_index=1.4, pressure_floor=2000.0)
    p = _axis(air=air)
    pa, pb, y = 40e5, 3e5, 1e-3
    x = np.array([0.0, 0.0, pa, pb])
    tm_dx = PUMP_CYLINDER.f(0.0, x, y, p)

    def volume(q: float) -> float:  # by hand, per volume at 1 atm
        return 0.99 * math.exp(-(q - P_ATM) / 1.6e9) + 0.01 * (P_ATM / q) ** (1 / 1.4)

    va = p.cylinder.volume_a0
    b_a = float(tangent_modulus(pa, 0.0, air))
    q_a = float(tm_dx[2]) * va / b_a
    q = p.pump_constant * y
    assert q_a == pytest.approx(q * volume(pa) / volume(pb), rel=1e-12)
    # 1 % air at 1 atm, drawn at 3 bar (v = 0.9946) and delivered at 40 bar (v = 0.9883): 0.6 % less arrives
    assert 1 - q_a / q == pytest.approx(1 - volume(pa) / volume(pb), rel=1e-9)
    assert 0.005 < 1 - q_a / q < 0.008


# ---------------------------------------------------------------------------- inventory over whole runs
def _data(name: str, changes: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """``studies/<name>.toml`` as data with ``changes`` (a key set to None is removed)."""
    data = read_study_data(STUDIES / f"{name}.toml")
    for section, values in changes.items():
        data.setdefault(section, {})
        for key, value in values.items():
            if value is None:
                data[section].pop(key, None)
            else:
                data[section][key] = value
    return data


def _params(name: str, changes: dict[str, dict[str, Any]]) -> Any:
    """The plant of ``studies/<name>.toml`` with ``changes``."""
    data = _data(name, changes)
    data.pop("design", None)
    return setup_from_study(parse_study(data, name=f"{name}-variant")).params


# (study, changes): every circuit type, with and without air, none of them the thesis rig. The closed variants
# fade the duty in over a period: started at full speed from rest their low side cavitates, where the
# cavitation model (vdesign.hydraulics.cylinder.vapour_relaxation) does not track the fluid
FADE = {"rise_time": "0.667 s"}
CLOSED = {"type": "closed", "supply": None, "cracking_pressure": None, "charge_pressure": "5 bar"}
CASES = {
    "closed-oil-air": ("eha_charged", {"circuit": CLOSED, "trajectory": FADE}),
    "closed-oil": ("eha_charged", {"circuit": CLOSED, "trajectory": FADE,
                                   "fluid": {"air_fraction": None, "effective_bulk_modulus": "900 MPa"}}),
    "charged-pump-air": ("eha_charged", {}),
    "charged-accumulator-air": ("eha_charged", {"circuit": {"supply": "accumulator", "charge_pressure": "3 bar"}}),
    "single-rod-pocv": ("eha_single_rod", {}),
    "single-rod-pocv-air": ("eha_single_rod", {"fluid": {"effective_bulk_modulus": None, "air_fraction": 0.005}}),
}  # fmt: skip


def _open_loop(p: PumpCylinderParams, frequency: float, cycles: int) -> tuple[np.ndarray, float]:
    """The continuous equations under a sine offset command, by CVODES at 1e-11: the end state and the mass
    (as a volume at the reference) the charge pump delivered, ``int sum q_v rho_s/rho_0 dt`` from the plant's
    valve flows (a plain check valve passes fluid from the supply only, at the supply's density)."""
    n = len(PUMP_CYLINDER.state_names(p))
    scale = np.asarray(PUMP_CYLINDER.state_scale(p), dtype=float)
    z, t = ca.SX.sym("z", n), ca.SX.sym("t")
    x = z * scale
    u = 0.6 * p.stator.travel * ca.sin(2 * math.pi * frequency * t)
    ode = PUMP_CYLINDER.f(t, x, u, p) / scale
    out = PUMP_CYLINDER.outputs(x, u, p)
    supplied = 0.0 * t
    if p.charged and not p.circuit.has_state:
        r_s = float(density_ratio(p.circuit.charge_pressure, p.bulk_modulus, p.air))
        supplied = (out["valve_flow_a"] + out["valve_flow_b"]) * r_s
    dae = {"x": z, "t": t, "ode": ode, "quad": supplied}
    opts = {"abstol": 1e-11, "reltol": 1e-11, "max_num_steps": 10**7}
    integ = ca.integrator("open_loop", "cvodes", dae, 0.0, cycles / frequency, opts)
    res = integ(x0=np.asarray(PUMP_CYLINDER.initial_state(p)) / scale)
    return np.asarray(res["xf"]).ravel() * scale, float(res["qf"])


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_inventory_conserved_over_100_cycles(case: str) -> None:
    # the continuous equations keep the inventory (or change it by what the charge pump delivered) to 1e-6 over
    # 100 cycles of a sine offset at 60 % of the travel; the integrator's own error is far below that
    name, changes = CASES[case]
    p = _params(name, changes)
    frequency = 3.0
    x_end, supplied = _open_loop(p, frequency, 100)
    x0 = np.asarray(PUMP_CYLINDER.initial_state(p))
    m0, m1 = float(fluid_inventory(x0, p)), float(fluid_inventory(x_end, p))
    assert abs(m1 - m0 - supplied) < 1e-6 * m0
    assert min(x_end[2], x_end[3]) > p.vapour_pressure + 20 * p.cavitation_width  # above the cavitation band
    if p.charged and not p.circuit.has_state:
        assert supplied > 1e-5 * m0  # the charge pump did refill: the comparison can fail


def _study_run(name: str, changes: dict[str, dict[str, Any]]) -> Any:
    result = simulate(setup_from_study(parse_study(_data(name, changes), name=f"{name}-run")))
    assert result.ok, result.message
    return result


def _loop_drift(result: Any) -> float:
    """Largest inventory change of a closed-loop run, less a charge pump's delivery, over the inventory [-]."""
    p = result.params
    inventory = fluid_inventory(result.states, p)
    change = inventory - inventory[0]
    if "charge_supply" in result.energy:
        # a relief-held charge pump delivers at the constant charge pressure: its enthalpy over h(p_c) is the
        # mass it delivered, by the same quadrature as the states
        h_c = float(enthalpy(p.circuit.charge_pressure, p.bulk_modulus, p.air))
        delivered = np.concatenate([[0.0], np.cumsum(result.energy["charge_supply"])[:-1]]) / h_c
        assert delivered[-1] > 1e-4 * inventory[0]  # the supply did refill: the comparison can fail
        change = change - delivered
    return float(np.max(np.abs(change)) / inventory[0])


@pytest.mark.parametrize(
    "case", ["charged-pump-air", "charged-accumulator-air", "closed-oil-air", "closed-oil", "single-rod-pocv"]
)
def test_closed_loop_runs_keep_the_inventory(case: str) -> None:
    # the shipped loop on the study's own duty: the inventory within 1e-6 of what the supply delivered (the
    # continuous equations hold it to the 1e-11 of the CVODES test above; RK4 at its sub-step rule adds its own
    # error, of order 1e-7 over these 4 s), the energy balance within 1e-6 of the input, a precompression loss
    result = _study_run(*CASES[case])
    assert _loop_drift(result) < 1e-6
    balance = energy_balance(result)
    assert abs(balance.residual) < 1e-6 * balance.energy_in
    assert balance.terms["precompression_loss"] > 0.0


def test_thesis_rig_mean_pressure_stays_flat_over_60_s() -> None:
    data = read_study_data(STUDIES / "smc_1hz.toml")
    data["trajectory"]["duration"] = "60 s"
    result = simulate(setup_from_study(parse_study(data, name="smc_1hz-60s")))
    assert result.ok, result.message
    names = result.state_names
    mean = 0.5 * (result.states[:, names.index("pressure_a")] + result.states[:, names.index("pressure_b")])
    per_cycle = mean.reshape(60, -1).mean(axis=1)  # one value per 1 Hz cycle
    # from the second cycle on (the first holds the start transient) the cycle mean may move by 1 mbar: the
    # volume-moving pump raised it by 8 bar in 20 s on this rig (0.4 bar per cycle), and a periodic steady
    # state repeats it to the integration error
    assert np.ptp(per_cycle[1:]) < 1e2
    inventory = fluid_inventory(result.states, result.params)
    assert np.max(np.abs(inventory / inventory[0] - 1.0)) < 1e-9


def test_inventory_is_the_mass_by_hand() -> None:
    air = EntrainedAir(liquid_bulk_modulus=1.6e9, air_fraction=0.02, pressure_floor=2000.0)
    p = replace(_axis(air=air), precharge=4e5)
    x = np.array([0.05, 0.0, 30e5, 4e5])
    va = p.cylinder.volume_a0 + p.cylinder.area_a * 0.05
    vb = p.cylinder.volume_b0 - p.cylinder.area_b * 0.05

    def volume(q: float) -> float:
        return 0.98 * math.exp(-(q - P_ATM) / 1.6e9) + 0.02 * P_ATM / q

    assert float(fluid_inventory(x, p)) == pytest.approx(va / volume(30e5) + vb / volume(4e5), rel=1e-12)
