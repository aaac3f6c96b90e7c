"""The integral sliding-mode law's guarantee: its precision bound, the gain the uncertainty needs against what the
stator gives, and the bulk modulus of air-laden oil over the pressures the duty reaches.

Sources of the expected values:

- Precision: Slotine & Li, *Applied Nonlinear Control* (1991), sec. 7.2, eq 7.4 — ``|s| <= phi`` on
  ``s = (d/dt + lambda)^(n-1) z`` bounds ``|z^(i)| <= (2 lambda)^i phi/lambda^(n-1)``; here ``z = int(e)``,
  ``n - 1 = 3``, ``i = 1``: ``|e| <= 2 phi/lambda^2``. Checked against the closed form of the error dynamics
  written here:
  ``e = p/(p + lambda)^3 s`` has the impulse response ``h(t) = (t - lambda t^2/2) e^(-lambda t)``, whose L1 norm
  ``4 e^-2/lambda^2`` (integrated by hand: ``h`` changes sign at ``t = 2/lambda``, ``int_0^inf h = 0``, so
  ``||h||_1 = 2 int_0^(2/lambda) h = 4 e^-2/lambda^2``) is the worst ``|e|`` any ``|s| <= phi`` gives.
- The gain bound and the authority ``b u_max``: written out here from thesis eq 4-6 (``b = B k_p (a/V_a +
  a/V_b)/m``) and the rule of :mod:`vdesign.control.tuning` (Slotine & Li sec. 7.1, ``b`` within
  ``[(1-d)^2, (1+d)^2]``).
- Entrained air: the isothermal mixture of liquid and gas (Merritt, *Hydraulic Control Systems*, 1967, sec. 2.6),
  ``V(p) = (1 - a0) exp(-(p - p0)/B_l) + a0 p0/p`` and ``B = -V/(dV/dp)``, written out here; the chamber pressures
  of a charged double-rod cylinder holding ``F``: ``p_c + F/a`` and ``p_c``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vdesign.control.tuning import LinearPlant, SMCGains, precision_bound, smc_gains

STUDIES = Path(__file__).resolve().parents[1] / "studies"


def _impulse_response(lam: float, t: np.ndarray) -> np.ndarray:
    """``h(t)`` of ``p/(p + lambda)^3``: the derivative of ``t^2 e^(-lambda t)/2``."""
    return (t - lam * t**2 / 2.0) * np.exp(-lam * t)


@pytest.mark.parametrize("lam", [5.0, 31.4, 200.0])
def test_precision_bound_holds_for_the_worst_surface_inside_the_layer(lam: float) -> None:
    phi = 3.0
    assert precision_bound(lam, phi) == pytest.approx(2.0 * phi / lam**2, rel=1e-15)
    t = np.linspace(0.0, 40.0 / lam, 400_001)
    h = _impulse_response(lam, t)
    l1 = float(np.trapezoid(np.abs(h), t))
    assert l1 == pytest.approx(4.0 * math.exp(-2.0) / lam**2, rel=1e-6)  # the hand integral
    # the worst |s| <= phi, s(T - t) = phi sign(h(t)), through the error dynamics simulated as a transfer function
    from scipy.signal import lsim

    grid = t[::10]
    surface = phi * np.sign(_impulse_response(lam, grid))[::-1]
    _, e, _ = lsim(([1.0, 0.0], np.poly([-lam] * 3)), surface, grid)
    assert abs(e[-1]) == pytest.approx(phi * l1, rel=1e-3)
    assert abs(e[-1]) <= precision_bound(lam, phi)


def _plant(command_limit: float) -> LinearPlant:
    # symmetric 19 mm cylinder on stiff oil, ideal stator, 1 kHz (numbers of our own choice)
    return LinearPlant(flow_gain=0.08, area_a=2.85e-4, area_b=2.85e-4, volume_a=2e-5, volume_b=2e-5,
                       bulk_modulus=1e8, mass=10.0, viscous=400.0, control_rate=1000.0, peak_velocity=0.1,
                       peak_acceleration=0.6, peak_jerk=4.0, error_tolerance=1e-3,
                       command_limit=command_limit)  # fmt: skip


def test_capped_gain_says_robustness_is_not_guaranteed() -> None:
    p = _plant(command_limit=1e-4)
    g = smc_gains(p, "none")
    lam = g.lambda_
    # thesis eq 4-6: b = B k_p (a/V_a + a/V_b)/m, times the full travel
    authority = 1e8 * 0.08 * (2.85e-4 / 2e-5) * 2 / 10.0 * 1e-4
    w_h2 = 1e8 * 2.85e-4**2 * 2 / (2e-5 * 10.0)  # Merritt eq 6-45, symmetric
    f = w_h2 * 0.1 + 400.0 * 0.6 / 10.0
    u = 4.0 + lam**3 * 1e-3
    needed = (0.3 * f + (1.3**2 - 1) * (f + u) + 0.1 * (f + u)) / 0.7**2
    assert needed > authority  # the case: the stator cannot give the gain
    assert g.needed == pytest.approx(needed, rel=1e-12) and g.authority == pytest.approx(authority, rel=1e-12)
    assert g.gain == pytest.approx(authority, rel=1e-12) and not g.robust
    assert g.boundary_layer == pytest.approx(authority / lam, rel=1e-12)  # phi from the k run: k/phi = lambda
    warning = g.warning()
    assert warning.startswith(f"SMC robustness not guaranteed: k needs {needed:.3g} m/s^3, ")
    assert f"gives {authority:.3g}" in warning
    # a stator with the travel for it: the gain is the bound, and the guarantee holds
    big = smc_gains(_plant(command_limit=needed / authority * 1e-4 * 1.01), "none")
    assert big.robust and big.gain == pytest.approx(needed, rel=1e-12) and big.warning() == ""


def test_modulus_of_air_laden_oil_over_the_duty_sets_the_bounds() -> None:
    from vdesign.assemble import linear_plant_from_study, setup_from_study
    from vdesign.study import parse_study

    raw = tomllib.loads((STUDIES / "eha_charged.toml").read_text())
    raw.pop("design", None)
    raw["load"] = {"mass": "60 kg", "viscous": "0 N*s/m", "coulomb": "0 N", "spring": "0 N/m"}  # F = m a
    raw["circuit"]["charge_pressure"] = "2 bar"
    study = parse_study(raw, name="air")
    setup = setup_from_study(study)
    lin = linear_plant_from_study(study, setup.plant, setup.params)
    cyl = setup.params.cylinder
    assert cyl.area_a == cyl.area_b and cyl.volume_a0 == pytest.approx(cyl.volume_b0)  # symmetric: weights cancel
    b_l, a0, p0, p_c = 1.5e9, 0.005, 101325.0, 2e5  # iso-vg-32 gas-free, [fluid] air_fraction, 1 atm, the charge

    def modulus(p: float) -> float:
        volume = (1 - a0) * math.exp(-(p - p0) / b_l) + a0 * p0 / p
        return volume / ((1 - a0) / b_l * math.exp(-(p - p0) / b_l) + a0 * p0 / p**2)

    amplitude, w = 0.020, 2 * math.pi * 1.5
    p_peak = p_c + 60.0 * amplitude * w**2 / cyl.area_a  # the loaded chamber; the other at the charge
    low, high = lin.bulk_modulus_range
    assert low == pytest.approx(modulus(p_c), rel=1e-6)
    assert high == pytest.approx(0.5 * (modulus(p_peak) + modulus(p_c)), rel=1e-3)
    assert lin.bulk_modulus == pytest.approx(modulus(p_c), rel=1e-6)  # the linear plant's own: at the charge
    # the gain rule: f bounded at the stiffest modulus, the authority at the softest
    g = smc_gains(lin, "none")
    stiff = smc_gains(replace(lin, bulk_modulus=high, bulk_modulus_range=None), "none", lambda_=g.lambda_)
    assert g.needed == pytest.approx(stiff.needed, rel=1e-12)
    a_over_v = cyl.area_a / cyl.volume_a0 + cyl.area_b / cyl.volume_b0
    assert g.authority == pytest.approx(low * lin.flow_gain * a_over_v / 60.0 * lin.command_limit, rel=1e-12)


def _oil_study(amplitude: str) -> dict:
    raw = tomllib.loads((STUDIES / "smc_oil_1hz.toml").read_text())
    for key in ("lambda", "gain", "boundary_layer"):  # tuned to the plant
        raw["controller"].pop(key)
    raw["trajectory"]["amplitude"] = amplitude
    # the law's model off the plant, inside the 30 % on B and k_p the gain assumes
    raw["controller"]["bulk_modulus"] = "1.2 GPa"  # the plant's lines: 1.5 GPa
    raw["controller"]["pump_constant"] = "0.065 m^2/s"  # the vane geometry gives 0.081 m^2/s
    return raw


def test_surface_stays_in_the_layer_and_the_error_within_the_bound() -> None:
    """A model 20 % off in B and in k_p (inside the assumed 30 %): the gain covers it, ``|s| <= phi`` through the
    run, and the peak error is within ``2 phi/lambda^2``."""
    from vdesign.assemble import setup_from_study, smc_robustness
    from vdesign.simulation import simulate
    from vdesign.study import parse_study

    study = parse_study(_oil_study("8 mm"), name="oil_mismatch")
    setup = setup_from_study(study)
    g = smc_robustness(study, setup.plant, setup.params, setup.controller)
    assert g is not None and g.robust, g
    sim = simulate(setup)
    assert sim.ok, sim.message
    t, out, ref = np.asarray(sim.time), sim.outputs, sim.reference
    e = np.asarray(out["position"]) - ref.position
    de = np.asarray(out["velocity"]) - ref.velocity
    dde = np.asarray(out["acceleration"]) - ref.acceleration
    z = np.concatenate([[0.0], np.cumsum(0.5 * (e[1:] + e[:-1]) * np.diff(t))])  # int(e), trapezoids
    lam = g.lambda_
    s = dde + 3 * lam * de + 3 * lam**2 * e + lam**3 * z  # eq 4-9
    window = t >= sim.metrics_start
    assert np.max(np.abs(s[window])) <= g.boundary_layer
    assert np.max(np.abs(e[window])) <= 2.0 * g.boundary_layer / lam**2


def test_simulate_reports_the_bound_and_warns_when_the_stator_caps_k(tmp_path: Path) -> None:
    import pandas as pd
    from typer.testing import CliRunner

    from vdesign.cli import app

    study = tmp_path / "oil.toml"
    text = (STUDIES / "smc_oil_1hz.toml").read_text()  # the given gains: lambda 100, k 2e4, phi 50
    study.write_text(text.replace('name = "smc_oil_1hz"', 'name = "oil"'))
    result = CliRunner().invoke(app, ["simulate", str(study), "-o", str(tmp_path / "out"), "--no-plots"])
    assert result.exit_code == 0, result.output
    row = pd.read_csv(tmp_path / "out" / "summary.csv").iloc[0]
    # b u_max of the law's model (thesis eq 4-6): B 1.5 GPa, k_p 0.085 m^2/s, a 283.5 mm^2, V 27 and 42 cm^3, 10 kg
    authority = 1.5e9 * 0.085 * 283.5e-6 * (1 / 2.7e-5 + 1 / 4.2e-5) / 10.0 * 0.7e-3
    assert row.smc_jerk_authority_m_s3 == pytest.approx(authority, rel=1e-7)
    assert row.smc_gain_needed_m_s3 > authority and not bool(row.smc_robust)
    assert row.smc_precision_bound_mm == pytest.approx(2 * 50.0 / 100.0**2 * 1e3, rel=1e-7)
    assert bool(row.smc_within_bound) == (row.max_error_mm <= row.smc_precision_bound_mm)
    assert "warning: SMC robustness not guaranteed: k needs" in result.output
    assert "SMC precision bound 2 phi/lambda^2 = 10 mm" in result.output


def test_verify_row_states_the_bound_beside_the_peak_error() -> None:
    from vdesign.sizing.verify import VerifyResult

    smc = SMCGains(lambda_=20.0, gain=100.0, boundary_layer=5.0, needed=400.0, authority=100.0)

    def result(max_error: float, gains: SMCGains | None) -> VerifyResult:
        return VerifyResult("ok", "", 1e-3, max_error, 1.0, 1e6, 1e-4, 2e-4, 0.5, 0.4, 10.0, 2e7, smc=gains,
                            predictions=())  # fmt: skip

    row = result(0.01, smc).to_frame().iloc[0]
    assert row.smc_precision_bound_mm == pytest.approx(2 * 5.0 / 20.0**2 * 1e3)  # 25 mm
    assert row.smc_gain_needed_m_s3 == 400.0 and row.smc_jerk_authority_m_s3 == 100.0
    assert not row.smc_robust and row.smc_within_bound
    assert not result(0.03, smc).to_frame().iloc[0].smc_within_bound
    assert "not guaranteed" in result(0.01, smc).smc_summary()
    assert not any(c.startswith("smc_") for c in result(0.01, None).to_frame().columns)


def test_law_takes_the_air_laden_modulus_at_the_measured_pressures() -> None:
    """Without ``[controller] bulk_modulus`` the law's ``b`` follows the chambers' modulus at their pressures (the
    mixture above); a modulus written there is the model's constant one."""
    from vdesign.assemble import setup_from_study
    from vdesign.plants.pump_cylinder import jerk_model
    from vdesign.study import parse_study

    raw = tomllib.loads((STUDIES / "eha_charged.toml").read_text())
    raw.pop("design", None)
    b_l, a0, p0 = 1.5e9, 0.005, 101325.0

    def modulus(p: float) -> float:
        volume = (1 - a0) * math.exp(-(p - p0) / b_l) + a0 * p0 / p
        return volume / ((1 - a0) / b_l * math.exp(-(p - p0) / b_l) + a0 * p0 / p**2)

    law = setup_from_study(parse_study(raw, name="air")).controller
    low, high = 2e5, 8e5  # both chambers at each (density ratios 1): b is proportional to the modulus
    _, b_low = jerk_model([0.0, 0.0, low, low], law.model, 1.0)
    _, b_high = jerk_model([0.0, 0.0, high, high], law.model, 1.0)
    assert float(b_high) / float(b_low) == pytest.approx(modulus(high) / modulus(low), rel=1e-6)
    raw["controller"]["bulk_modulus"] = "700 MPa"
    fixed = setup_from_study(parse_study(raw, name="fixed")).controller
    _, b_low = jerk_model([0.0, 0.0, low, low], fixed.model, 1.0)
    _, b_high = jerk_model([0.0, 0.0, high, high], fixed.model, 1.0)
    assert float(b_high) == pytest.approx(float(b_low), rel=1e-12)


def test_a_written_gain_sets_the_layer() -> None:
    """``k`` from the study, ``phi`` tuned: the balance ``k/phi = lambda`` on the written ``k`` (Slotine & Li
    sec. 7.2), not on the bound's, so the layer's filter stays at ``lambda`` whatever ``k`` is written."""
    p = _plant(command_limit=1e-4)
    g = smc_gains(p, "none", lambda_=20.0, gain=2e4)
    assert g.gain == 2e4 and g.boundary_layer == pytest.approx(2e4 / 20.0, rel=1e-15)
    assert not g.robust  # the stator's travel gives less than the bound, whatever k is written
    with pytest.raises(ValueError, match="gain must be positive"):
        smc_gains(p, "none", gain=-1.0)
