"""Leakage, drag, friction and efficiency (vdesign.pumps.losses). Each expected value names its source."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import dblquad, quad

from vdesign.pumps import Clearances, LossParameters, VaneGeometry, VanePump
from vdesign.pumps import losses as lo

R, r, W, L, N, X = 0.017, 0.016, 0.0033, 0.016, 4, 0.0007  # thesis Table I, 0.7 mm travel
SPEED = 1750 * 2 * np.pi / 60  # [rad/s] thesis Table I
MU = 1.0e-3  # [Pa s] water near 20 degC (CRC Handbook)
RHO = 998.0  # [kg/m^3] water at 20 degC (CRC Handbook)


def pump(**kw) -> VanePump:
    return VanePump(VaneGeometry.table_i(), kw.pop("speed", SPEED), MU, RHO, **kw)


def test_gap_leakage_matches_integrated_poiseuille_profile():
    # reference: integrate u(y) = dp/(2 mu l) y (h - y) over the gap (White, Viscous Fluid Flow); 1e-12
    b, h, length, dp = 0.016, 12e-6, 0.003, 2e5
    q = b * quad(lambda y: dp / (2 * MU * length) * y * (h - y), 0.0, h)[0]
    assert lo.gap_leakage(b, h, length, MU) * dp == pytest.approx(q, rel=1e-12)


def test_leakage_scales_with_clearance_cubed():
    # Poiseuille: Q ~ h^3 on every path; doubling all gaps multiplies each by 8: 1e-12 relative
    base = pump().leakage_paths()
    doubled = pump(clearances=Clearances().scaled(2.0)).leakage_paths()
    for name in ("end_plate", "vane_end", "vane_tip", "vane_side"):
        assert getattr(doubled, name) == pytest.approx(8.0 * getattr(base, name), rel=1e-12)
    assert doubled.total == pytest.approx(8.0 * base.total, rel=1e-12)
    h = np.array([5e-6, 10e-6, 20e-6])
    c = lo.gap_leakage(0.01, h, 0.002, MU)
    np.testing.assert_allclose(c / c[0], (h / h[0]) ** 3, rtol=1e-12)


def test_leakage_inverse_in_viscosity():
    # Poiseuille: Q ~ 1/mu; 1e-12 relative
    water = pump().leakage_coefficient()
    oil = VanePump(VaneGeometry.table_i(), SPEED, 30 * MU, 870.0).leakage_coefficient()
    assert oil == pytest.approx(water / 30, rel=1e-12)


def test_leakage_paths_documented_geometry():
    # each path recomputed from the widths and lengths in the docstring; 1e-12 relative
    c = Clearances()
    slot = 0.5 * r
    paths = pump().leakage_paths()

    def k(b, h, length):
        return b * h**3 / (12 * MU * length)

    assert paths.end_plate == pytest.approx(4 * k(slot, c.axial, (r - slot / 2) * 2 * np.pi / N), rel=1e-12)
    assert paths.vane_end == pytest.approx(2 * k(2 * (R - r), c.axial, W), rel=1e-12)
    assert paths.vane_tip == pytest.approx(2 * k(L, c.tip, W), rel=1e-12)
    assert paths.vane_side == pytest.approx(2 * k(L, c.side, 2 * (slot - (R - r))), rel=1e-12)


def test_default_clearances_in_typical_range():
    # Ivantysyn & Ivantysynova (2001): lubricating gaps of displacement machines 5-20 um
    c = Clearances()
    for h in (c.axial, c.tip, c.side):
        assert 5e-6 <= h <= 20e-6


def test_rotor_face_drag_matches_integral():
    # reference: 2 faces x int_{r0}^{r} mu (omega rho / h) rho 2 pi rho d rho (Couette); 1e-12 relative
    c = Clearances()
    r0 = 0.006
    one = quad(lambda p: MU * SPEED * p / c.axial * p * 2 * np.pi * p, r0, r)[0]
    drag = lo.viscous_drag(R, r, W, L, N, r0, c, MU, SPEED)
    assert drag.rotor_faces == pytest.approx(2 * one, rel=1e-12)


def test_vane_end_drag_matches_integral():
    # reference: double integral of the shear over each vane end, at the mean radius the torque is exact
    # to second order in (R - r)/r; 1e-3 relative
    c = Clearances()
    one, _ = dblquad(lambda y, p: MU * SPEED * p / c.axial * p, r, R, 0.0, W)
    drag = lo.viscous_drag(R, r, W, L, N, 0.006, c, MU, SPEED)
    assert drag.vane_ends == pytest.approx(2 * N * one, rel=1e-3)


def test_drag_linear_in_speed_and_viscosity():
    # Couette: tau ~ mu omega / h; 1e-12 relative
    c = Clearances()
    base = lo.viscous_drag(R, r, W, L, N, 0.006, c, MU, SPEED).total
    assert lo.viscous_drag(R, r, W, L, N, 0.006, c, 2 * MU, SPEED).total == pytest.approx(2 * base, rel=1e-12)
    assert lo.viscous_drag(R, r, W, L, N, 0.006, c, MU, 3 * SPEED).total == pytest.approx(3 * base, rel=1e-12)
    half_gap = lo.viscous_drag(R, r, W, L, N, 0.006, c.scaled(0.5), MU, SPEED).total
    assert half_gap == pytest.approx(2 * base, rel=1e-12)


def test_tip_friction_components():
    # centrifugal m omega^2 r_cg on N vanes + k dp W L on N/2 vanes, times mu_f R (docstring); 1e-12
    p = LossParameters()
    slot = 0.008
    m = p.vane_density * W * L * slot
    fc = m * SPEED**2 * (r - slot / 2 + (R - r))
    fp = p.tip_pressure_fraction * 1e6 * W * L
    expected = p.tip_friction * R * (N * fc + N / 2 * fp)
    assert lo.vane_tip_friction_torque(1e6, R, r, W, L, N, slot, SPEED) == pytest.approx(expected, rel=1e-12)
    # pressure sign does not matter (magnitude loads the tip)
    assert lo.vane_tip_friction_torque(-1e6, R, r, W, L, N, slot, SPEED) == pytest.approx(expected, rel=1e-12)


def test_ideal_torque_power_balance():
    # T omega = Q dp for a lossless machine; 1e-12 relative
    p = pump()
    dp = 3e6
    assert lo.ideal_torque(p.displacement(X), dp) * SPEED == pytest.approx(p.ideal_flow(X) * dp, rel=1e-12)


def test_shaft_torque_is_ideal_plus_losses():
    p = pump()
    dp = 1e6
    loss = p.drag().total + p.losses.seal_torque
    loss += lo.vane_tip_friction_torque(dp, R, r, W, L, N, 0.008, SPEED)
    expected = p.displacement(X) * dp / (2 * np.pi) + loss
    assert p.shaft_torque(X, dp) == pytest.approx(expected, rel=1e-12)


def test_volumetric_efficiency_trends():
    p = pump()
    # no pressure, no leakage loss: exactly 1
    assert float(p.volumetric_efficiency(X, 0.0)) == 1.0
    # net/ideal at rated pressure (definition, velocity-control paper eq 19 at steady state); 1e-12 relative
    dp = 1e6
    assert float(p.volumetric_efficiency(X, dp)) == pytest.approx(float(p.net_flow(X, dp) / p.ideal_flow(X)), rel=1e-12)
    # falls with pressure, rises with speed and with offset
    etas = [float(p.volumetric_efficiency(X, q)) for q in (1e5, 1e6, 5e6)]
    assert etas[0] > etas[1] > etas[2]
    assert float(pump(speed=2 * SPEED).volumetric_efficiency(X, dp)) > float(p.volumetric_efficiency(X, dp))
    assert float(p.volumetric_efficiency(X, dp)) > float(p.volumetric_efficiency(X / 2, dp))
    # zero displacement and leakage beyond the ideal flow give 0, not negative numbers
    assert float(p.volumetric_efficiency(0.0, dp)) == 0.0
    assert float(p.volumetric_efficiency(X, 1e9)) == 0.0


def test_mechanical_efficiency_trends():
    p = pump()
    assert float(p.mechanical_efficiency(0.0, 1e6)) < 1e-12  # D(0) is zero to round-off
    assert float(p.mechanical_efficiency(X, 0.0)) == 0.0
    eta = [float(p.mechanical_efficiency(X, q)) for q in (1e5, 1e6, 5e6)]
    assert 0.0 < eta[0] < eta[1] < eta[2] < 1.0
    # drag grows with speed, so efficiency falls with speed at fixed pressure
    assert float(pump(speed=3 * SPEED).mechanical_efficiency(X, 1e6)) < eta[1]
    # definition: ideal over actual shaft torque; 1e-12 relative
    ideal = p.displacement(X) * 1e6 / (2 * np.pi)
    assert eta[1] == pytest.approx(ideal / p.shaft_torque(X, 1e6), rel=1e-12)


def test_efficiencies_on_arrays():
    p = pump()
    u = np.linspace(-X, X, 7)
    eta = p.volumetric_efficiency(u, 1e6)
    assert eta.shape == (7,)
    assert ((eta >= 0) & (eta <= 1)).all()
    np.testing.assert_allclose(eta, eta[::-1], rtol=1e-12)


def test_leakage_does_not_depend_on_offset():
    # the land-centre extensions R - x - r and R + x - r sum to 2 (R - r) exactly (thesis eq 2-2)
    from vdesign.pumps.vane import stator_distance

    for x in (0.0, 0.0004, -0.0009):
        assert stator_distance(0.0, R, x) + stator_distance(np.pi, R, x) - 2 * r == pytest.approx(
            2 * (R - r), rel=1e-12
        )


def test_loss_functions_on_casadi_symbols():
    Rs, rs, Ws, Ls, hs, mus, ws, dps, qs = (ca.SX.sym(n) for n in ("R", "r", "W", "L", "h", "mu", "w", "dp", "q"))
    c = Clearances(axial=hs, tip=0.5 * hs, side=hs)
    exprs = [
        lo.leakage_paths(Rs, rs, Ws, Ls, N, 0.5 * rs, c, mus).total,
        lo.viscous_drag(Rs, rs, Ws, Ls, N, 0.006, c, mus, ws).total,
        lo.vane_tip_friction_torque(dps, Rs, rs, Ws, Ls, N, 0.5 * rs, ws),
        lo.ideal_torque(qs, dps),
        lo.volumetric_efficiency(qs, 1e-13, dps),
        lo.mechanical_efficiency(qs * dps, 0.05),
    ]
    f = ca.Function("f", [Rs, rs, Ws, Ls, hs, mus, ws, dps, qs], [ca.vertcat(*exprs)])
    vals = (R, r, W, L, 10e-6, MU, SPEED, 1e6, 5e-5)
    R_, r_, W_, L_, h_, mu_, w_, dp_, q_ = vals
    cn = Clearances(h_, 0.5 * h_, h_)
    numeric = [
        lo.leakage_paths(R_, r_, W_, L_, N, 0.5 * r_, cn, mu_).total,
        lo.viscous_drag(R_, r_, W_, L_, N, 0.006, cn, mu_, w_).total,
        lo.vane_tip_friction_torque(dp_, R_, r_, W_, L_, N, 0.5 * r_, w_),
        lo.ideal_torque(q_, dp_),
        lo.volumetric_efficiency(q_, 1e-13, dp_),
        lo.mechanical_efficiency(q_ * dp_, 0.05),
    ]
    # same expression, two evaluators: 1e-12 relative
    np.testing.assert_allclose(np.array(f(*vals)).ravel(), np.array(numeric, dtype=float), rtol=1e-12)


def test_loss_parameters_are_used():
    base = pump()
    grippy = replace(base, losses=LossParameters(tip_friction=0.2))
    assert grippy.shaft_torque(X, 1e6) > base.shaft_torque(X, 1e6)
