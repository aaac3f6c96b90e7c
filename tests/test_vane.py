"""Vane pump geometry, displacement, ripple, forces, package (vdesign.pumps.vane).

Each expected value names its source and tolerance.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from vdesign.pumps import GeometryError, Pump, VaneGeometry, VanePump
from vdesign.pumps import vane as v

# thesis Table I prototype; 0.7 mm is the measured stator travel (thesis Fig 2-18 text)
R, r, W, L, N, X = 0.017, 0.016, 0.0033, 0.016, 4, 0.0007
SPEED = 1750 * 2 * np.pi / 60  # [rad/s] thesis Table I, 1750 rpm
WATER_VISCOSITY = 1.0e-3  # [Pa s] water near 20 degC (CRC Handbook: 1.002 mPa s)
WATER_DENSITY = 998.0  # [kg/m^3] water at 20 degC (CRC Handbook)


def prototype() -> VanePump:
    return VanePump(VaneGeometry.table_i(), SPEED, WATER_VISCOSITY, WATER_DENSITY)


# ---------------------------------------------------------------- independent reference, thesis 2-2/2-4
def rs2_law_of_cosines(theta: float, R: float, x: float) -> float:
    """r_s^2 from thesis eq 2-1/2-2 (x >= 0) or eq 2-4 (x < 0), written as the thesis writes them."""
    if x >= 0.0:
        alpha = np.arcsin(x / R * np.sin(theta))
        return R**2 + x**2 - 2.0 * R * x * np.cos(theta - alpha)
    alpha = np.arcsin(abs(x) / R * np.sin(theta))
    return R**2 + x**2 - 2.0 * R * abs(x) * np.cos(np.pi - (theta + alpha))


def gross_area_quad(theta: float, R: float, r: float, x: float, N: int) -> float:
    """Thesis eq 2-3/2-4 by numeric quadrature (scipy quad), independent of the closed form."""
    value, _ = quad(lambda t: 0.5 * rs2_law_of_cosines(t, R, x), theta - 2 * np.pi / N, theta, epsabs=1e-16)
    return value - np.pi * r**2 / N


@pytest.mark.parametrize("x", [0.0007, -0.0007, 0.001, -0.001, 0.0003])
@pytest.mark.parametrize("theta", [0.0, 0.7, np.pi / 4, 2.0, np.pi + np.pi / 4, 5.5])
@pytest.mark.parametrize("n_vanes", [2, 4, 7])
def test_gross_area_matches_quadrature(x, theta, n_vanes):
    # reference: scipy quad of eq 2-2/2-4; tolerance 1e-10 relative (quadrature accuracy)
    expected = gross_area_quad(theta, R, r, x, n_vanes)
    got = v.chamber_area_gross(theta, R, r, x, n_vanes)
    assert got == pytest.approx(expected, rel=1e-10, abs=1e-16)


@pytest.mark.parametrize("x", [0.0009, -0.0009])
def test_closed_form_distance_equals_thesis_law_of_cosines(x):
    # thesis eq 2-2 / 2-4 versus the one-expression form; 1e-12 relative (round-off)
    theta = np.linspace(0, 2 * np.pi, 37)
    expected = np.array([rs2_law_of_cosines(t, R, x) for t in theta])
    np.testing.assert_allclose(v.stator_distance(theta, R, x) ** 2, expected, rtol=1e-12)


@pytest.mark.parametrize("x", [0.0007, -0.0009])
def test_sector_antiderivative_derivative_is_half_rs_squared(x):
    # dF/dphi = r_s^2/2 (closed form claim in the docstring); central difference, 1e-8 relative
    phi = np.linspace(-3.0, 9.0, 25)
    h = 1e-5
    dF = (v._sector_integral(phi + h, R, x) - v._sector_integral(phi - h, R, x)) / (2 * h)
    np.testing.assert_allclose(dF, 0.5 * v.stator_distance(phi, R, x) ** 2, rtol=1e-8)


def test_distance_rate_matches_finite_difference():
    # analytic r_s' against central difference; 1e-7 relative
    theta = np.linspace(0.1, 6.0, 20)
    h = 1e-6
    fd = (v.stator_distance(theta + h, R, X) - v.stator_distance(theta - h, R, X)) / (2 * h)
    np.testing.assert_allclose(v.stator_distance_rate(theta, R, X), fd, rtol=1e-6, atol=1e-14)


def test_chamber_area_rate_matches_finite_difference():
    # dA_net/dtheta (the derivative of thesis eqs 2-3..2-6) against central difference of the net area; 1e-6 relative
    theta = np.linspace(0.1, 6.0, 20)
    h = 1e-6
    fd = (v.chamber_area(theta + h, R, r, W, X, N) - v.chamber_area(theta - h, R, r, W, X, N)) / (2 * h)
    np.testing.assert_allclose(v.chamber_area_rate(theta, R, W, X, N), fd, rtol=1e-6, atol=1e-14)


def test_vane_area_typo_fixed():
    # thesis eq 2-5 with "- r" on both halves: at x = 0 the two halves are W (R - r); 1e-15 absolute
    assert v.vane_area(1.0, R, r, W, 0.0, N) == pytest.approx(W * (R - r), abs=1e-15)


# ---------------------------------------------------------------- displacement
@pytest.mark.parametrize("x", [0.0002, 0.0007, 0.001, -0.0007])
def test_thin_many_vanes_limit(x):
    # closed-form limit 4 pi R x L (the swept annulus pi L ((R + x)^2 - (R - x)^2)); N = 2000 thin vanes,
    # error ~ pi^2/(6 N^2); 1e-6 relative
    expected = 4 * np.pi * R * x * L
    assert v.displacement(x, R, r, 0.0, L, 2000) == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("n_vanes", [2, 3, 4, 5, 8, 13])
def test_zero_offset_gives_zero_flow(n_vanes):
    # physics: concentric stator, every chamber constant; 1e-20 m^3 absolute (round-off)
    assert abs(v.displacement(0.0, R, r, W, L, n_vanes)) < 1e-20
    assert abs(v.flow(0.0, R, r, W, L, n_vanes, SPEED)) < 1e-18


@pytest.mark.parametrize("n_vanes", [2, 3, 4, 9])
def test_flow_odd_in_offset(n_vanes):
    # symmetry of Fig 2-11 / 2-12 (mirror about the horizontal); 1e-12 relative
    x = np.linspace(1e-5, R - r, 9)
    np.testing.assert_allclose(
        v.flow(-x, R, r, W, L, n_vanes, SPEED), -v.flow(x, R, r, W, L, n_vanes, SPEED), rtol=1e-12
    )


def test_four_vane_displacement_equals_thesis_2_7_by_quadrature():
    # thesis eq 2-7 per revolution (4 chambers x area difference x L), areas from scipy quad of 2-2/2-4,
    # vanes from eq 2-5 (typo fixed); 1e-10 relative
    def net(theta, x):
        return gross_area_quad(theta, R, r, x, 4) - v.vane_area(theta, R, r, W, x, 4)

    expected = 4 * L * (net(np.radians(225), X) - net(np.radians(45), X))
    assert v.displacement(X, R, r, W, L, 4) == pytest.approx(expected, rel=1e-10)


def test_pump_constant_is_slope_of_flow():
    # cross-method: analytic dQ/dx at 0 vs central difference of the flow; 1e-8 relative
    h = 1e-7
    fd = (v.flow(h, R, r, W, L, N, SPEED) - v.flow(-h, R, r, W, L, N, SPEED)) / (2 * h)
    assert v.pump_constant(R, W, L, N, SPEED) == pytest.approx(fd, rel=1e-8)


def test_pump_constant_thin_vane_limit():
    # 4 pi R L * f (the thin-vane, many-vane limit) = 0.0997 m^2/s for Table I; N = 5000, W = 0: 1e-6 relative
    expected = 4 * np.pi * R * L * SPEED / (2 * np.pi)
    assert v.pump_constant(R, 0.0, L, 5000, SPEED) == pytest.approx(expected, rel=1e-6)
    assert expected == pytest.approx(0.0997, abs=1e-4)


def test_table_i_prototype_numbers():
    pump = prototype()
    # thesis Table II identified k_p = 0.085 m^2/s on the rig; geometry gives 0.081: within 10 %
    assert pump.pump_constant() == pytest.approx(0.085, rel=0.10)
    # displacement at 0.7 mm is k_p x / f to within the cubic term (< 0.1 %, docstring claim)
    D = pump.displacement(X)
    assert D == pytest.approx(pump.geometry.displacement_slope() * X, rel=1e-3)
    # max flow 3.4 L/min; thesis Fig 2-17 is a plot only, so check D f: 1e-12 relative
    assert pump.ideal_flow(X) == pytest.approx(D * 1750 / 60, rel=1e-12)


# ---------------------------------------------------------------- ripple
@pytest.mark.parametrize("n_vanes", [2, 3, 4, 5, 7, 8])
@pytest.mark.parametrize("x", [0.0007, -0.0005])
def test_ripple_mean_equals_displacement_flow(n_vanes, x):
    # mean of the instantaneous flow = D omega / (2 pi) (continuity, thesis eq 2-7); the waveform is
    # continuous and piecewise smooth, so the rectangle rule converges as O(h^2): 1e-5 relative
    w = W if n_vanes * W < np.pi * r else 0.001
    res = v.flow_ripple(x, R, r, w, L, n_vanes, SPEED, n_angles=4000)
    assert res.mean == pytest.approx(v.flow(x, R, r, w, L, n_vanes, SPEED), rel=1e-5)


@pytest.mark.parametrize("n_vanes", [3, 4, 5, 6, 7])
def test_ripple_frequency_by_fft(n_vanes):
    # N f for even N, 2 N f for odd N (standard result); the FFT peak of the computed waveform: exact bin
    n = 4096
    res = v.flow_ripple(X, R, r, 0.002, L, n_vanes, SPEED, n_angles=n)
    spectrum = np.abs(np.fft.rfft(res.flow - res.mean))
    k = int(np.argmax(spectrum))
    f_shaft = SPEED / (2 * np.pi)
    assert k == (n_vanes if n_vanes % 2 == 0 else 2 * n_vanes)
    assert res.frequency_Hz == pytest.approx(k * f_shaft, rel=1e-12)


def test_ripple_zero_offset_has_nan_amplitude():
    res = prototype().ripple(0.0, 64)
    assert np.isnan(res.amplitude_pct)
    assert np.allclose(res.flow, 0.0, atol=1e-18)


def test_ripple_to_frame():
    frame = prototype().ripple(X, 36).to_frame()
    assert list(frame.columns) == ["angle_deg", "flow_L_min"]
    assert len(frame) == 36


# ---------------------------------------------------------------- vanes and forces
def test_vane_extension_stroke_tip_speed():
    # max r_s - r = R + |x| - r from eq 2-2 at theta = pi; checked on a dense grid: 1e-12 absolute
    theta = np.linspace(0, 2 * np.pi, 3601)
    for x in (X, -X):
        ext = v.stator_distance(theta, R, x) - r
        assert v.vane_extension(R, r, x) == pytest.approx(ext.max(), abs=1e-12)
        assert v.vane_stroke(x) == pytest.approx(ext.max() - ext.min(), abs=1e-12)
    assert v.tip_speed(R, X, SPEED) == pytest.approx(SPEED * (R + X), rel=1e-15)


@pytest.mark.parametrize(("a1", "a2"), [(np.pi, 2 * np.pi), (np.pi - 0.3, 2 * np.pi), (0.5, 2.0)])
def test_stator_force_matches_pressure_integral(a1, a2):
    # reference: quad of dp L R (sin, cos) over the arc; magnitude dp L 2 R sin(arc/2); 1e-10 relative
    dp = 1e6
    fx = quad(lambda t: dp * L * R * np.sin(t), a1, a2)[0]
    fy = quad(lambda t: dp * L * R * np.cos(t), a1, a2)[0]
    across, along = v.stator_pressure_force(dp, R, L, a1, a2)
    assert across == pytest.approx(fx, rel=1e-10, abs=1e-9)
    assert along == pytest.approx(fy, rel=1e-10, abs=1e-9)
    assert np.hypot(across, along) == pytest.approx(dp * L * 2 * R * np.sin((a2 - a1) / 2), rel=1e-10)
    expected = abs(fy) + 0.2 * abs(fx)
    assert v.stator_actuator_force(dp, R, L, 0.2, a1, a2) == pytest.approx(expected, rel=1e-10)


def test_package_and_mass_near_thesis_prototype():
    # thesis Fig 2-14 text: 8.5 x 8.5 x 10.4 cm and 1.25 kg with the stator motor; loose calibration,
    # so 10 % on the envelope and 15 % on the mass
    s = prototype().summary(1e6)
    assert s.width == pytest.approx(0.085, rel=0.10)
    assert s.height == pytest.approx(0.085, rel=0.10)
    assert s.length == pytest.approx(0.104, rel=0.10)
    assert s.mass == pytest.approx(1.25, rel=0.15)


def test_housing_wall_grows_with_pressure():
    # thin-wall hoop stress takes over from the minimum wall at high pressure (Roark); monotone
    w_low = v.package_envelope(R, L, X, 1e6)[0]
    w_high = v.package_envelope(R, L, X, 2e9)[0]
    assert w_high > w_low


# ---------------------------------------------------------------- the pump object and its frames
def test_summary_frame_columns():
    frame = prototype().summary(1e6).to_frame()
    required = {
        "displacement_cm3_rev",
        "pump_constant_m2_s",
        "max_flow_L_min",
        "leakage_L_min_bar",
        "volumetric_efficiency_pct",
        "mechanical_efficiency_pct",
        "ripple_pct",
        "ripple_frequency_Hz",
        "vane_extension_mm",
        "tip_speed_m_s",
        "stator_force_N",
        "mass_kg",
        "width_mm",
        "height_mm",
        "length_mm",
    }
    assert required <= set(frame.columns)
    assert len(frame) == 1
    # unit conversion: 1 cm^3 = 1e-6 m^3, 1 L/min = 1/60e3 m^3/s; 1e-12 relative
    pump = prototype()
    assert frame["displacement_cm3_rev"][0] == pytest.approx(pump.displacement(X) * 1e6, rel=1e-12)
    assert frame["max_flow_L_min"][0] == pytest.approx(pump.ideal_flow(X) * 60e3, rel=1e-12)


def test_curve_is_odd_and_spans_the_travel():
    frame = prototype().curve(1e6, 21)
    assert list(frame.columns) == ["offset_mm", "flow_L_min", "net_flow_L_min"]
    assert frame["offset_mm"].iloc[0] == pytest.approx(-0.7)
    assert frame["offset_mm"].iloc[-1] == pytest.approx(0.7)
    np.testing.assert_allclose(frame["flow_L_min"], -frame["flow_L_min"][::-1].to_numpy(), atol=1e-12)
    # net = ideal - C dp, the pressure always against the delivering port (thesis eq 4-4); 1e-12 relative
    leak = prototype().leakage_coefficient() * 1e6 * 60e3
    expected = frame["flow_L_min"] - leak * np.sign(frame["offset_mm"])
    np.testing.assert_allclose(frame["net_flow_L_min"], expected, rtol=1e-12, atol=1e-12)


def test_vane_pump_satisfies_pump_protocol():
    assert isinstance(prototype(), Pump)


def test_pump_is_frozen():
    pump = prototype()
    with pytest.raises(AttributeError):
        pump.speed = 1.0  # type: ignore[misc]


# ---------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"rotor_radius": 0.017}, "rotor_radius .* must be smaller than stator_radius"),
        ({"rotor_radius": 0.018}, "rotor_radius .* must be smaller than stator_radius"),
        ({"max_offset": 0.0011}, "max_offset .* exceeds stator_radius - rotor_radius"),
        ({"max_offset": -0.0001}, "max_offset must be >= 0"),
        ({"vane_count": 1}, "vane_count must be at least 2"),
        ({"vane_count": 4.5}, "vane_count must be an integer"),
        ({"vane_count": 4.0}, "vane_count must be an integer"),
        ({"vane_count": True}, "vane_count must be an integer"),
        ({"vane_count": 30}, "do not fit the rotor"),
        ({"vane_width": 0.03}, "do not fit the rotor"),
        ({"stator_radius": 0.0}, "stator_radius must be a positive length"),
        ({"rotor_radius": -0.01}, "rotor_radius must be a positive length"),
        ({"vane_width": 0.0}, "vane_width must be a positive length"),
        ({"depth": -0.016}, "depth must be a positive length"),
        ({"depth": float("nan")}, "depth must be a positive length"),
        ({"shaft_radius": 0.0}, "shaft_radius must be a positive length"),
        ({"shaft_radius": 0.0085}, "leaves no hub"),
        ({"slot_depth_ratio": 0.05}, "slot depth .* twice the vane extension"),
        ({"slot_depth_ratio": 1.5}, "must lie in"),
    ],
)
def test_geometry_errors(kwargs, match):
    base = {
        "stator_radius": R,
        "rotor_radius": r,
        "vane_width": W,
        "depth": L,
        "vane_count": N,
        "max_offset": X,
        "shaft_radius": VaneGeometry.table_i().shaft_radius,
    }
    base.update(kwargs)
    with pytest.raises(GeometryError, match=match) as info:
        VaneGeometry(**base)
    assert "\n" not in str(info.value)
    assert isinstance(info.value, ValueError)


def test_table_i_is_valid():
    VaneGeometry.table_i().validate()
    VaneGeometry.table_i(max_offset=0.001)  # Table I's +-1.0 mm: the rotor just touches the stator


# ---------------------------------------------------------------- CasADi: one formula, two evaluators
def test_casadi_symbols_give_the_same_numbers():
    xs, Rs, rs, Ws, Ls, th, dp = (ca.SX.sym(n) for n in ("x", "R", "r", "W", "L", "th", "dp"))
    exprs = [
        v.stator_distance(th, Rs, xs),
        v.stator_distance_rate(th, Rs, xs),
        v.chamber_area_gross(th, Rs, rs, xs, N),
        v.chamber_area(th, Rs, rs, Ws, xs, N),
        v.chamber_area_rate(th, Rs, Ws, xs, N),
        v.displacement(xs, Rs, rs, Ws, Ls, N),
        v.pump_constant(Rs, Ws, Ls, N, SPEED),
        v.flow(xs, Rs, rs, Ws, Ls, N, SPEED),
        v.vane_extension(Rs, rs, xs),
        v.vane_stroke(xs),
        v.tip_speed(Rs, xs, SPEED),
        *v.stator_pressure_force(dp, Rs, Ls),
        v.stator_actuator_force(dp, Rs, Ls),
        *v.package_envelope(Rs, Ls, xs, dp),
        v.pump_mass(Rs, rs, Ws, Ls, N, xs, 0.006, 0.5 * rs, dp),
    ]
    f = ca.Function("f", [xs, Rs, rs, Ws, Ls, th, dp], [ca.vertcat(*exprs)])
    values = (-X, R, r, W, L, 2.1, 1e6)
    symbolic = np.array(f(*values)).ravel()
    x_, R_, r_, W_, L_, th_, dp_ = values
    numeric = np.array(
        [
            v.stator_distance(th_, R_, x_),
            v.stator_distance_rate(th_, R_, x_),
            v.chamber_area_gross(th_, R_, r_, x_, N),
            v.chamber_area(th_, R_, r_, W_, x_, N),
            v.chamber_area_rate(th_, R_, W_, x_, N),
            v.displacement(x_, R_, r_, W_, L_, N),
            v.pump_constant(R_, W_, L_, N, SPEED),
            v.flow(x_, R_, r_, W_, L_, N, SPEED),
            v.vane_extension(R_, r_, x_),
            v.vane_stroke(x_),
            v.tip_speed(R_, x_, SPEED),
            *v.stator_pressure_force(dp_, R_, L_),
            v.stator_actuator_force(dp_, R_, L_),
            *v.package_envelope(R_, L_, x_, dp_),
            v.pump_mass(R_, r_, W_, L_, N, x_, 0.006, 0.5 * r_, dp_),
        ],
        dtype=float,
    )
    # same expression evaluated twice: 1e-12 relative
    np.testing.assert_allclose(symbolic, numeric, rtol=1e-12, atol=1e-15)


def test_casadi_jacobian_of_displacement_is_pump_slope():
    # CasADi differentiates the same expression: dD/dx at 0 equals the analytic slope; 1e-10 relative
    xs = ca.SX.sym("x")
    jac = ca.Function("j", [xs], [ca.jacobian(v.displacement(xs, R, r, W, L, N), xs)])
    assert float(jac(0.0)) == pytest.approx(v.displacement_slope(R, W, L, N), rel=1e-10)


# ---------------------------------------------------------------- properties over valid geometry
@st.composite
def geometries(draw, min_ratio=0.80):
    R_ = draw(st.floats(0.005, 0.08))
    r_ = R_ * draw(st.floats(min_ratio, 0.97))
    n = draw(st.integers(2, 12))
    w = draw(st.floats(0.02, 0.95)) * 0.5 * 2 * np.pi * r_ / n
    return R_, r_, w, draw(st.floats(0.005, 0.08)), n


@settings(max_examples=150, deadline=None)
@given(geometries(), st.floats(0.01, 1.0), st.floats(0.01, 1.0))
def test_displacement_monotone_and_bounded(geom, s1, s2):
    R_, r_, w, L_, n = geom
    x1, x2 = sorted((s1 * (R_ - r_), s2 * (R_ - r_)))
    d1 = v.displacement(x1, R_, r_, w, L_, n)
    d2 = v.displacement(x2, R_, r_, w, L_, n)
    # monotone for x > 0 and positive; bounded by the thin-vane many-vane limit 4 pi R x L
    assert d1 > 0.0
    if x2 > x1 * (1 + 1e-9):
        assert d2 > d1
    assert d2 <= 4 * np.pi * R_ * x2 * L_ * (1 + 1e-12)


@settings(max_examples=100, deadline=None)
@given(geometries(min_ratio=0.85), st.floats(-1.0, 1.0), st.floats(0.0, 3e7), st.floats(50.0, 800.0))
def test_efficiencies_in_unit_interval(geom, s, dp, speed):
    R_, r_, w, L_, n = geom
    geometry = VaneGeometry(R_, r_, w, L_, n, 0.5 * (R_ - r_), shaft_radius=0.2 * r_, slot_depth_ratio=0.6)
    pump = VanePump(geometry, speed, WATER_VISCOSITY, WATER_DENSITY)
    u = s * geometry.max_offset
    for eta in (pump.volumetric_efficiency(u, dp), pump.mechanical_efficiency(u, dp)):
        assert 0.0 <= float(eta) <= 1.0
