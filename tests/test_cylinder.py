"""Cylinder, load and stator physics: closed forms and energy consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vdesign.hydraulics.cylinder import Cylinder, chamber_volumes, end_stop_force, hydraulic_natural_frequency
from vdesign.hydraulics.stator import Stator, clip_offset
from vdesign.plants.pump_cylinder import PUMP_CYLINDER, power_terms, thesis_params


def test_table_iii_volumes_and_natural_frequency():
    # thesis Table III: a = 283.5 mm^2, Va0 = 2.7e-5, Vb0 = 4.2e-5 m^3; Table II B_k = 700 kPa; 10 kg
    cyl = Cylinder.from_geometry(bore=0.019, stroke=0.1016, piston_area=283.5e-6, volume_a0=2.7e-5, volume_b0=4.2e-5)
    va, vb = chamber_volumes(cyl, 0.0)
    assert (va, vb) == (2.7e-5, 4.2e-5)
    # closed form w_h = sqrt(B a^2/m (1/Va + 1/Vb)) evaluated by hand: 18.50 rad/s
    expected = math.sqrt(7e5 * 283.5e-6**2 / 10.0 * (1 / 2.7e-5 + 1 / 4.2e-5))
    assert hydraulic_natural_frequency(7e5, 283.5e-6, 10.0, 2.7e-5, 4.2e-5) == pytest.approx(expected, rel=1e-12)
    assert expected == pytest.approx(18.50, abs=0.01)


def test_default_volumes_from_stroke_and_dead_volume():
    # geometry: area pi/4 * 19.05^2 mm^2, half-stroke swept volume plus the dead volume
    cyl = Cylinder.from_geometry(bore=0.01905, stroke=0.1, dead_volume_a=1e-5, dead_volume_b=2e-5)
    area = math.pi / 4 * 0.01905**2
    assert cyl.volume_a0 == pytest.approx(1e-5 + area * 0.05)
    assert cyl.volume_b0 == pytest.approx(2e-5 + area * 0.05)
    single = Cylinder.from_geometry(bore=0.02, rod=0.01, stroke=0.1, double_rod=False, dead_volume_a=1e-6)
    assert single.area_a - single.area_b == pytest.approx(math.pi / 4 * 0.01**2)


def test_pressure_dynamics_are_energy_consistent():
    # continuity (thesis eq 4-3): sum P Q_i = sum P V/(g B) dP/dt + (P_a a_a - P_b a_b) v, identically, with Q_i
    # the flows into the chambers at their own densities: the pump sweeps k_p y at its inlet and the gap leaks
    # L dp at its high side, each a mass (rho = rho_0 exp(p/B) for the constant modulus, written out here)
    p = thesis_params(leakage_coefficient=3e-12)
    b = p.bulk_modulus
    rng = np.random.default_rng(1)
    for _ in range(20):
        x = np.array([rng.uniform(-0.04, 0.04), rng.uniform(-0.2, 0.2), rng.uniform(2e5, 8e5), rng.uniform(2e5, 8e5)])
        u = rng.uniform(-0.7e-3, 0.7e-3)
        dx = PUMP_CYLINDER.f(0.0, x, u, p)
        va, vb = chamber_volumes(p.cylinder, x[0])
        g = [np.tanh((pr - p.vapour_pressure) / p.cavitation_width) for pr in x[2:4]]
        rho_a, rho_b = math.exp(x[2] / b), math.exp(x[3] / b)
        q = p.pump_constant * u
        mass_pump = q * (rho_b if q > 0 else rho_a)
        leak = p.leakage_coefficient * (x[2] - x[3])
        mass_leak = leak * max(rho_a, rho_b)
        qa, qb = (mass_pump - mass_leak) / rho_a, (mass_leak - mass_pump) / rho_b
        hydraulic = x[2] * qa + x[3] * qb
        stored = x[2] * va / (g[0] * b) * dx[2] + x[3] * vb / (g[1] * b) * dx[3]
        mechanical = (x[2] - x[3]) * p.cylinder.area_a * x[1]
        assert hydraulic == pytest.approx(stored + mechanical, rel=1e-9, abs=1e-12)
        # the shaft's hydraulic power less the pump's and the gap's losses is the enthalpy the net mass carries,
        # rho_0 h = B (1 - exp(-p/B)) up to a constant (dh = dp/rho)
        pw = power_terms(x, u, p)
        h_a, h_b = -b * math.exp(-x[2] / b), -b * math.exp(-x[3] / b)
        carried = (mass_pump - mass_leak) * (h_a - h_b)  # any reference density and pressure: they cancel
        assert pw["pump_hydraulic"] - pw["precompression"] - pw["leakage"] == pytest.approx(carried, rel=1e-9)


def test_end_stops_are_quiet_inside_and_stiff_outside():
    cyl = Cylinder(283.5e-6, 283.5e-6, 0.1, 3e-5, 3e-5, stop_stiffness=1e7, stop_damping=0.0)
    # the smooth-max tail k w^2 / (4 d) (0.25 N at 1 mm, 5 mN at mid-stroke) is cut off beyond 8 widths (80 um)
    for x in np.linspace(-0.0499, 0.0499, 41):
        force, _, _ = end_stop_force(cyl, x, 0.3)
        assert float(force) == 0.0
    outside, power, _ = end_stop_force(cyl, 0.051, 0.1)
    assert outside == pytest.approx(-1e7 * 1e-3, rel=1e-3)  # k * penetration
    assert power == pytest.approx(-outside * 0.1, rel=1e-9)  # power into the spring = -F v
    low, _, _ = end_stop_force(cyl, -0.051, 0.0)
    assert low == pytest.approx(1e7 * 1e-3, rel=1e-3)


@pytest.mark.parametrize("width", [1e-6, 1e-5, 4e-5])
def test_end_stop_cutoff_is_c1(width):
    """Force and its slope continuous across the switch (central differences against one-sided, both joints)."""
    cyl = Cylinder(2e-4, 1.5e-4, 0.2, 3e-5, 3e-5, stop_stiffness=3e6, stop_damping=0.0, stop_width=width)
    half = cyl.stroke / 2

    def force(x: float) -> float:
        return float(end_stop_force(cyl, x, 0.0)[0])

    h = 1e-4 * width
    for joint in (half - 8 * width, half - 4 * width, -half + 8 * width, -half + 4 * width):
        left = (force(joint) - force(joint - h)) / h
        right = (force(joint + h) - force(joint)) / h
        assert abs(force(joint + h) - force(joint - h)) < 1e-3 * cyl.stop_stiffness * width
        assert left == pytest.approx(right, rel=1e-2, abs=1e-3 * cyl.stop_stiffness)


@settings(max_examples=60, deadline=None)
@given(
    pv=st.floats(0.0, 5e4),
    w=st.floats(1e2, 5e4),
    bulk=st.floats(1e5, 2e9),
)
def test_cavitation_factor_has_a_gas_floor_and_is_c1(pv, w, bulk):
    """Never below the floor of a gas at p_v + w (isothermal: B = p, Boyle), the floor at and below p_v (also for
    p_v = 0: a chamber at vapour pressure keeps a finite capacitance), 1 at working pressure, slope continuous;
    water to stiff oil, any band (the old tanh((p - p_v)/w) went to -1, the last version to 0)."""
    from vdesign.hydraulics.cylinder import cavitation_factor

    floor = min((pv + w) / bulk, 1.0)
    p = np.linspace(pv - 20 * w, pv + 40 * w, 6001)
    g = cavitation_factor(p, pv, w, bulk)
    assert floor > 0.0
    assert np.all(g >= floor * (1 - 1e-12)) and np.all(g <= 1.0 + 1e-12)
    assert np.allclose(g[p <= pv], floor, rtol=1e-12, atol=0.0)
    assert float(cavitation_factor(pv, pv, w, bulk)) == pytest.approx(floor, rel=1e-12)
    assert g[-1] == pytest.approx(1.0, abs=1e-12)
    slope = np.diff(g) / np.diff(p)
    step = p[1] - p[0]
    assert np.max(np.abs(np.diff(slope))) < 2.0 * step / w**2 + 1e-12  # no jump in slope: |g''| <= ~1/w^2


def test_expanding_chamber_at_vapour_pressure_has_a_finite_pressure_rate():
    # chamber A exactly at p_v, no inflow, the piston extending at v (chamber A grows): dp_a/dt = -g B a v / V_a
    # with g the gas floor (p_v + w)/B, i.e. -(p_v + w) a v / V_a (closed form of continuity, thesis eq 4-3)
    from vdesign.hydraulics.cylinder import cavitation_factor, pressure_rates

    pv, w, bulk, area, vol, v = 2339.0, 5e3, 8e8, 1.257e-3, 3e-5, 0.2
    g = float(cavitation_factor(pv, pv, w, bulk))
    dpa, _ = pressure_rates((g * bulk, bulk), vol, vol, 0.0, 0.0, area, area, v)
    assert float(dpa) == pytest.approx(-(pv + w) * area * v / vol, rel=1e-12)
    assert float(dpa) < 0.0


def test_stator_clip():
    st = Stator(travel=0.7e-3)
    assert [float(clip_offset(st, y)) for y in (-1e-3, 0.3e-3, 2e-3)] == [-0.7e-3, 0.3e-3, 0.7e-3]
    with pytest.raises(ValueError, match="travel"):
        Stator(travel=0.0)


def test_cavitation_keeps_pressure_above_vapour_pressure():
    # pull the piston hard with full offset against a stiff spring: chamber B is emptied, never below p_v
    from vdesign.control.base import OpenLoop
    from vdesign.hydraulics.load import Load
    from vdesign.simulation import SimulationSetup, simulate
    from vdesign.trajectory import Trajectory

    p = thesis_params(load=Load(mass=10.0, viscous=400.0, spring=2e5), precharge=1.5e5)
    setup = SimulationSetup(
        PUMP_CYLINDER, p, OpenLoop(1e-3, 0.7e-3), Trajectory(kind="step", amplitude=0.7e-3, duration=1.0)
    )
    res = simulate(setup)
    assert res.ok, res.message
    out = res.outputs
    pb = out["pressure_b"]
    # Below p_v the gas floor g_0 B = p_v + w still lets the pressure fall, at (p_v + w) r with r = |Q_b + a_b v|/V_b
    # the chamber's volumetric rate, and the flash-back k ramp(p_v - p) = k d^2/(2 w) (d < w) returns it: they
    # balance at d = sqrt(2 w (p_v + w) r / k) (closed form; measured 323.34 Pa against 323.38 Pa from it)
    from vdesign.hydraulics.cylinder import VAPOUR_RELAXATION_RATE

    _, vb = chamber_volumes(p.cylinder, out["position"])
    q_b = -(p.pump_constant * out["offset"] - p.leakage_coefficient * (out["pressure_a"] - pb))
    r = float(np.max(np.abs(q_b + p.cylinder.area_b * out["velocity"]) / vb))
    w, pv = p.cavitation_width, p.vapour_pressure
    deficit = math.sqrt(2 * w * (pv + w) * r / VAPOUR_RELAXATION_RATE)
    assert deficit < w  # the quadratic knee of the ramp holds
    assert pb.min() >= pv - 1.01 * deficit
    assert pb.min() < 0.2e5  # it did cavitate (near p_v = 2.339 kPa)
