"""Swashplate axial piston pump (vdesign.pumps.piston, velocity-control paper eqs 10-19)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from vdesign.pumps import GeometryError, PistonPump, Pump, SwashplateParameters
from vdesign.pumps import piston as pp

# illustrative pump of the velocity-control paper's size class (PVQ06: about 6 L/min at 1000 rpm, velocity-control paper
# section 2); the paper gives no geometry, so these are assumptions, not the paper's values
N, A_P, R_P = 9, np.pi * 0.004**2, 0.02  # [-], [m^2] 8 mm bore, [m]
A_MAX = np.radians(18.0)  # [rad]
SPEED = 1000 * 2 * np.pi / 60  # [rad/s] 1000 rpm, velocity-control paper section 2
C_TP = 1e-12  # [m^3/(s Pa)] assumed


def pump(**kw) -> PistonPump:
    return PistonPump(N, A_P, R_P, A_MAX, SPEED, C_TP, **kw)


def test_displacement_per_revolution_is_kinematic_stroke():
    # each piston strokes 2 R_p tan(a) per revolution: D_rev = 2 N A_p R_p tan(a) = 2 pi x velocity-control paper eq 15
    expected = N * A_P * 2 * R_P * np.tan(A_MAX)
    assert pump().displacement(A_MAX) == pytest.approx(expected, rel=1e-14)
    assert pp.piston_displacement(A_MAX, N, A_P, R_P) * 2 * np.pi == pytest.approx(expected, rel=1e-14)


def test_flow_is_eq_16_and_odd():
    # velocity-control paper eq 16: Q = omega D_p; odd in the swash angle; 1e-14 relative
    a = np.linspace(-A_MAX, A_MAX, 9)
    q = pump().ideal_flow(a)
    np.testing.assert_allclose(q, SPEED * N * A_P * R_P * np.tan(a) / np.pi, rtol=1e-14)
    np.testing.assert_allclose(q, -q[::-1], atol=1e-20)


def test_size_class_of_the_paper_pump():
    # velocity-control paper section 2: "about 6 L/min at 1000 rpm"; the illustrative geometry lands within 5 %
    assert pump().ideal_flow(A_MAX) * 60e3 == pytest.approx(6.0, rel=0.05)


def test_pump_constant_is_slope():
    # dQ/da at 0 against central difference of eq 16; 1e-8 relative
    h = 1e-6
    fd = (pump().ideal_flow(h) - pump().ideal_flow(-h)) / (2 * h)
    assert pump().pump_constant() == pytest.approx(fd, rel=1e-8)


def test_leakage_and_net_flow():
    # velocity-control paper eq 18 and eq 19 at steady state; 1e-14 relative
    p = pump()
    assert pp.piston_leakage(2e7, C_TP) == pytest.approx(2e-5, rel=1e-14)
    assert p.net_flow(A_MAX, 1e7) == pytest.approx(p.ideal_flow(A_MAX) - C_TP * 1e7, rel=1e-14)
    assert float(p.volumetric_efficiency(A_MAX, 1e7)) == pytest.approx(
        p.net_flow(A_MAX, 1e7) / p.ideal_flow(A_MAX), rel=1e-12
    )


def test_pressure_dynamics_eq_19():
    p = pump(chamber_volume=1e-5)
    B = 1.5e9  # [Pa] mineral oil bulk modulus, typical (e.g. Merritt, Hydraulic Control Systems)
    q_out = p.ideal_flow(A_MAX) - C_TP * 1e7
    # steady state: omega D_p - C_tp p - Q_p = 0, so dp/dt = 0; 1e-6 Pa/s absolute (round-off x B/V)
    assert abs(p.pressure_rate(1e7, q_out, A_MAX, B)) < 1e-3
    # closed outlet: dp/dt = B/V (Q_i - C p); 1e-12 relative
    assert p.pressure_rate(0.0, 0.0, A_MAX, B) == pytest.approx(B / 1e-5 * p.ideal_flow(A_MAX), rel=1e-12)
    with pytest.raises(GeometryError, match="chamber_volume"):
        pump().pressure_rate(0.0, 0.0, A_MAX, B)


def test_swashplate_torque_eq_14():
    prm = SwashplateParameters(2e-3, 0.2, 0.05, 1e-7, 3e-7, 0.1, 0.4)
    a, rate, acc, pres = 0.2, 0.5, 3.0, 5e6
    # velocity-control paper eq 14 with sign(rate) = +1 (rate >> velocity scale): 1e-9 relative
    expected = 2e-3 * acc + 0.1 + 0.4 * a + 0.2 + 0.05 * rate + 3e-7 * pres * a - 1e-7 * pres
    assert pp.swashplate_torque(a, rate, acc, pres, prm) == pytest.approx(expected, rel=1e-9)
    expected_neg = 2e-3 * acc + 0.1 + 0.4 * a - 0.2 - 0.05 * rate + 3e-7 * pres * a - 1e-7 * pres
    assert pp.swashplate_torque(a, -rate, acc, pres, prm) == pytest.approx(expected_neg, rel=1e-9)
    # smoothed sign is zero at rest
    expected_rest = 2e-3 * acc + 0.1 + 0.4 * a + 3e-7 * pres * a - 1e-7 * pres
    assert pp.swashplate_torque(a, 0.0, acc, pres, prm) == pytest.approx(expected_rest, rel=1e-12)
    assert pump(swashplate=prm).swash_torque(a, rate, acc, pres) == pytest.approx(expected, rel=1e-9)
    with pytest.raises(GeometryError, match="swashplate"):
        pump().swash_torque(a, rate, acc, pres)


@pytest.mark.parametrize("n_pistons", [7, 8, 9, 10])
def test_ripple_matches_textbook_amplitude_and_fft(n_pistons):
    # kinematic ripple of an axial piston pump, peak-to-peak over mean: (pi/(2N)) tan(pi/(4N)) for odd N,
    # (pi/N) tan(pi/(2N)) for even N (Manring, Hydraulic Control Systems, 2005, ch. 8); 0.5 % relative
    # with 7200 samples per revolution
    res = pp.piston_flow_ripple(A_MAX, n_pistons, A_P, R_P, SPEED, n_angles=7200)
    n = n_pistons
    theory = np.pi / (2 * n) * np.tan(np.pi / (4 * n)) if n % 2 else np.pi / n * np.tan(np.pi / (2 * n))
    assert res.amplitude_pct == pytest.approx(100 * theory, rel=5e-3)
    # mean = velocity-control paper eq 16; the waveform has kinks, so the rectangle rule is O(h^2): 1e-6 relative
    assert res.mean == pytest.approx(pp.piston_flow(A_MAX, n, A_P, R_P, SPEED), rel=1e-6)
    # FFT peak at N f (even) or 2 N f (odd)
    k = int(np.argmax(np.abs(np.fft.rfft(res.flow - res.mean))))
    assert k == (n if n % 2 == 0 else 2 * n)
    assert res.frequency_Hz == pytest.approx(k * SPEED / (2 * np.pi), rel=1e-12)


def test_torque_and_efficiency():
    p = pump(loss_torque=0.5)
    dp = 1e7
    ideal = p.displacement(A_MAX) * dp / (2 * np.pi)
    assert p.shaft_torque(A_MAX, dp) == pytest.approx(ideal + 0.5, rel=1e-14)
    assert float(p.mechanical_efficiency(A_MAX, dp)) == pytest.approx(ideal / (ideal + 0.5), rel=1e-12)
    assert float(pump().mechanical_efficiency(A_MAX, dp)) == 1.0


def test_summary_and_curve_frames():
    frame = pump().summary(1e7).to_frame()
    assert frame["displacement_cm3_rev"][0] == pytest.approx(pump().displacement(A_MAX) * 1e6, rel=1e-12)
    assert np.isnan(frame["vane_extension_mm"][0]) and np.isnan(frame["mass_kg"][0])
    curve = pump().curve(1e7, 11)
    assert list(curve.columns) == ["swash_angle_deg", "flow_L_min", "net_flow_L_min"]
    assert curve["swash_angle_deg"].iloc[-1] == pytest.approx(18.0)


def test_piston_pump_satisfies_pump_protocol():
    assert isinstance(pump(), Pump)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"piston_count": 0}, "piston_count must be at least 1"),
        ({"piston_count": 9.0}, "piston_count must be an integer"),
        ({"piston_area": 0.0}, "piston_area must be positive"),
        ({"pitch_radius": -0.01}, "pitch_radius must be positive"),
        ({"max_angle": 0.0}, "max_angle must lie in"),
        ({"max_angle": 2.0}, "max_angle must lie in"),
        ({"leakage": -1e-12}, "must be >= 0"),
    ],
)
def test_piston_geometry_errors(kwargs, match):
    base = {
        "piston_count": N,
        "piston_area": A_P,
        "pitch_radius": R_P,
        "max_angle": A_MAX,
        "speed": SPEED,
        "leakage": C_TP,
    }
    base.update(kwargs)
    with pytest.raises(GeometryError, match=match) as info:
        PistonPump(**base)
    assert "\n" not in str(info.value)


def test_piston_functions_on_casadi_symbols():
    a, w, p, q, ap, rp = (ca.SX.sym(n) for n in ("a", "w", "p", "q", "ap", "rp"))
    prm = SwashplateParameters(2e-3, 0.2, 0.05, 1e-7, 3e-7, 0.1, 0.4)
    exprs = [
        pp.piston_displacement(a, N, ap, rp),
        pp.piston_flow(a, N, ap, rp, w),
        pp.piston_leakage(p, C_TP),
        pp.pump_pressure_rate(p, q, a, w, N, ap, rp, C_TP, 1e-5, 1.5e9),
        pp.swashplate_torque(a, w * 1e-3, 1.0, p, prm),
    ]
    f = ca.Function("f", [a, w, p, q, ap, rp], [ca.vertcat(*exprs)])
    vals = (0.2, SPEED, 5e6, 1e-4, A_P, R_P)
    a_, w_, p_, q_, ap_, rp_ = vals
    numeric = [
        pp.piston_displacement(a_, N, ap_, rp_),
        pp.piston_flow(a_, N, ap_, rp_, w_),
        pp.piston_leakage(p_, C_TP),
        pp.pump_pressure_rate(p_, q_, a_, w_, N, ap_, rp_, C_TP, 1e-5, 1.5e9),
        pp.swashplate_torque(a_, w_ * 1e-3, 1.0, p_, prm),
    ]
    # same expression, two evaluators: 1e-12 relative
    np.testing.assert_allclose(np.array(f(*vals)).ravel(), np.array(numeric, dtype=float), rtol=1e-12)


# ---------------------------------------------------------------------------------------- losses and limits
# Bosch Rexroth A10VSO series 31, data sheet RE 92711 (technical data, standard unit): displacement V_g max
# [cm^3], nominal speed at V_g max [rpm], mass without through drive [kg]
A10VSO = {18: (3300, 12.0), 28: (3000, 15.0), 45: (2600, 21.0), 71: (2200, 33.0), 100: (2000, 45.0),
          140: (1800, 60.0)}  # fmt: skip
RPM = 2 * np.pi / 60
# proportions the catalogue sizes are modelled at: 9 pistons, 18 deg, R = 2.2 d, at the series' 280 bar
CAT_N, CAT_ANGLE, CAT_RATIO, CAT_P = 9, np.radians(18.0), 2.2, 280e5


def _catalogue_geometry(v_cm3: float) -> tuple[float, float]:
    """d and R of a catalogue size: V = N pi d^2/4 * 2 R tan a with R = 2.2 d."""
    d = (v_cm3 * 1e-6 / (CAT_N * np.pi / 4 * 2 * CAT_RATIO * np.tan(CAT_ANGLE))) ** (1 / 3)
    return d, CAT_RATIO * d


def test_the_speed_size_default_is_the_catalogue_series_fit():
    # n_max V^(1/3) over the series: the least-squares constant of log n = log C - log(V)/3 is the geometric mean
    values = [n * RPM * (v * 1e-6) ** (1 / 3) for v, (n, _) in A10VSO.items()]
    fit = float(np.exp(np.mean(np.log(values))))
    from vdesign.schema import RequirementsSection

    assert RequirementsSection().speed_size_limit == pytest.approx(fit, rel=0.005)
    assert fit / RPM / 1e-2 == pytest.approx(9120, rel=0.005)  # in rpm cm: 9120 rpm (cm^3)^(1/3)
    assert max(values) / min(values) < 1.1  # the series follows the similarity law within 10 %


def test_the_slipper_defaults_admit_the_catalogue_series():
    # slipper speed w R / cos a and p v at the series' nominal speed and 280 bar, its side pressure at 350 bar,
    # written out here: the defaults are the series' largest values, rounded up by at most 5 %
    from vdesign.schema import RequirementsSection

    rq = RequirementsSection()
    speeds, pvs, sides = [], [], []
    for v, (n, _) in A10VSO.items():
        d, R = _catalogue_geometry(v)
        w = n * RPM
        r_o = d / 2 * np.sqrt(2 * 0.95 * np.log(1 / 0.6) / ((1 - 0.36) * np.cos(CAT_ANGLE)))
        contact = 0.05 * CAT_P * np.pi * d**2 / 4 / np.cos(CAT_ANGLE) / (np.pi * r_o**2 * (1 - 0.36))
        speeds.append(w * R / np.cos(CAT_ANGLE))
        pvs.append(contact * speeds[-1])
        guide, stroke = 1.5 * d, 2 * R * np.tan(CAT_ANGLE)
        sides.append(350e5 * np.pi * d**2 / 4 * np.tan(CAT_ANGLE) * (1 + stroke / guide) / (d * guide))
    limits = ((rq.slipper_speed_limit, speeds), (rq.slipper_pv_limit, pvs), (rq.side_pressure_limit, sides))
    for limit, values in limits:
        assert max(values) <= limit <= 1.05 * max(values)


def test_the_mass_model_matches_the_catalogue_masses_by_its_factor():
    # the solid model times PistonConstruction.mass_factor against the A10VSO masses: unbiased (geometric mean
    # of catalogue over model within 2 % of 1) and each size within -15/+30 %
    from vdesign.pumps.losses import ideal_torque
    from vdesign.pumps.piston_block import PistonConstruction, block_wall, piston_pump_body
    from vdesign.pumps.vane import shaft_radius_for_torque

    c = PistonConstruction()
    ratios = []
    for v, (_, mass) in A10VSO.items():
        d, R = _catalogue_geometry(v)
        shaft = float(shaft_radius_for_torque(ideal_torque(v * 1e-6, CAT_P)))
        body = piston_pump_body(d, R, CAT_N, CAT_ANGLE, CAT_P, shaft, block_wall(d, CAT_P, 0.2, 100e6), c, 0.95)
        ratios.append(mass / float(body.mass))
    assert float(np.exp(np.mean(np.log(ratios)))) == pytest.approx(1.0, abs=0.02)
    assert 0.85 < min(ratios) and max(ratios) < 1.3


def test_the_slipper_speed_and_lift_off_are_the_numeric_kinematics():
    # the piston's centre on the swashplate runs at (R cos wt, R sin wt, R tan a cos wt): its speed by central
    # differences peaks at w R / cos a; its axial acceleration peaks at w^2 R tan a (times the mass: the lift-off)
    from vdesign.pumps.piston_block import (
        PistonConstruction,
        piston_slider_mass,
        slipper_lift_off_force,
        slipper_sliding_speed,
    )

    R, a, w, d = 0.031, np.radians(17.0), 2500 * RPM, 0.012
    t = np.linspace(0.0, 2 * np.pi / w, 20001)
    path = np.stack([R * np.cos(w * t), R * np.sin(w * t), R * np.tan(a) * np.cos(w * t)])
    speed = np.linalg.norm(np.gradient(path, t, axis=1), axis=0)
    assert float(slipper_sliding_speed(R, a, w)) == pytest.approx(speed.max(), rel=1e-6)
    accel = np.gradient(np.gradient(path[2], t), t)
    c = PistonConstruction()
    mass = float(piston_slider_mass(d, R, a, c, 0.95))
    assert float(slipper_lift_off_force(d, R, a, w, c, 0.95)) == pytest.approx(mass * np.abs(accel).max(), rel=1e-4)


def test_the_bore_friction_is_the_integral_of_its_power():
    # N/2 pistons on the pressure side, each pushed sideways by p A tan a on two bore contacts summing to
    # F_s (1 + s / l_g), sliding at w R tan a |sin phi|: the mean power over a turn over w, by quadrature
    from scipy.integrate import quad

    from vdesign.pumps.piston_block import PistonConstruction, PistonLosses, piston_loss_torque

    d, R, n, a, w, p = 0.009, 0.024, 9, np.radians(15.0), 2000 * RPM, 2e7
    A, guide, stroke = np.pi * d**2 / 4, 1.5 * d, 2 * R * np.tan(a)
    contact = p * A * np.tan(a) * (1 + stroke / guide)
    power, _ = quad(lambda phi: 0.1 * contact * w * R * np.tan(a) * abs(np.sin(phi)), 0.0, np.pi)
    expected = n / 2 * power / np.pi / w  # mean over the pressure half-turn, N/2 pistons there
    loss = piston_loss_torque(d, R, n, a, w, 0.03, PistonLosses(), PistonConstruction())
    assert float(loss.bore_slope) * p == pytest.approx(expected, rel=1e-9)
    # and the bore's viscous drag: mu v pi d l_g / h over the stroke, its mean power over w
    drag_power, _ = quad(lambda phi: 0.03 * (w * R * np.tan(a) * np.sin(phi)) ** 2 * np.pi * d * guide / 10e-6,
                         0.0, 2 * np.pi)  # fmt: skip
    assert float(loss.bore_drag) == pytest.approx(n * drag_power / (2 * np.pi) / w, rel=1e-9)


# a pump-controlled press axis of our own (not the thesis rig, not the velocity-control paper's rig): a 50/28 mm
# double-rod cylinder holding 6 kN against its end, 9 pistons of 8 mm on a 21 mm pitch radius at 1500 rpm, oil at 0.03
# Pa s
HOLD = {
    "pump": {"type": "piston", "piston_count": 9, "piston_diameter": "8 mm", "pitch_radius": "21 mm",
             "max_angle": "16 deg", "speed": "1500 rpm", "leakage_coefficient": "2e-13 m^3/(s*Pa)"},
    "fluid": {"preset": "iso-vg-46", "viscosity": "0.03 Pa*s", "effective_bulk_modulus": "1200 MPa"},
    "cylinder": {"type": "double-rod", "bore": "50 mm", "rod": "28 mm", "stroke": "200 mm",
                 "dead_volume_a": "25 cm^3", "dead_volume_b": "25 cm^3", "precharge": "20 bar"},
    "load": {"mass": "30 kg", "viscous": "4000 N*s/m", "force": "6 kN"},
    "stator": {"model": "second-order", "bandwidth": "15 Hz", "damping": 0.7},
    "controller": {"type": "smc", "tuning": "auto"},
    "trajectory": {"type": "step", "amplitude": "2 mm", "duration": "1.5 s"},
    "simulation": {"control_rate": "1 kHz"},
}  # fmt: skip


def _loss_written_out(dp: np.ndarray) -> np.ndarray:
    """The loss torque of HOLD's pump from the formulas of the loss model, written out [N m]."""
    n, d, R, a, w, mu = 9, 0.008, 0.021, np.radians(16.0), 1500 * RPM, 0.03
    A, guide, stroke, kappa, beta = np.pi * d**2 / 4, 1.5 * d, 2 * R * np.tan(a), 0.6, 0.95
    r_o = d / 2 * np.sqrt(2 * beta * np.log(1 / kappa) / ((1 - kappa**2) * np.cos(a)))
    drag = (
        mu
        * w
        * R**2
        * (
            n * np.pi * d * guide * np.tan(a) ** 2 / (2 * 10e-6)  # pistons in bores, 10 um
            + n * np.pi * r_o**2 * (1 - kappa**2) / 15e-6  # slipper lands, 15 um
            + 2 * 2 * np.pi * R * 0.25 * d / 10e-6  # two valve-plate lands of d/4, 10 um
        )
    )
    slope = (
        n * 0.1 * A * R * np.tan(a) ** 2 * (1 + stroke / guide) / np.pi
        + n / 2 * 0.1 * (1 - beta) * A * R / np.cos(a)
        + n / 2 * 0.1 * (1 - 0.93) * A * R
    )
    return drag + 0.03 + slope * np.abs(dp)


def test_the_simulated_shaft_torque_carries_the_loss_model_at_a_steady_hold():
    from vdesign.assemble import run_study
    from vdesign.study import parse_study

    result = run_study(parse_study(HOLD, name="piston_hold"))
    assert result.ok, result.message
    frame = result.to_frame()
    steady = frame[frame["time_s"] >= 1.2]
    w = 1500 * RPM
    dp = (steady["pressure_a_bar"] - steady["pressure_b_bar"]).to_numpy() * 1e5
    assert np.abs(dp).min() > 6e3 / (np.pi / 4 * (0.05**2 - 0.028**2)) * 0.9  # holding the 6 kN
    flow = steady["flow_L_min"].to_numpy() / 6e4
    torque = steady["shaft_power_W"].to_numpy() / w
    # T = D dp / (2 pi) + loss(dp), D = 2 pi Q / w: the ideal part from the plant's own flow, the loss written out
    np.testing.assert_allclose(torque, flow * dp / w + _loss_written_out(dp), rtol=1e-9)
    # the shaft energy exceeds the hydraulic: the mechanical efficiency is below one by the loss energy
    end = frame.iloc[-1]
    eta_m = end["energy_pump_hydraulic_J"] / end["energy_shaft_J"]
    loss = end["energy_pump_drag_J"] + end["energy_pump_friction_J"]
    assert eta_m < 0.9 and eta_m == pytest.approx(1 - loss / end["energy_shaft_J"], rel=1e-9)
    # the trajectory names the swash angle in degrees, never in mm
    assert {"swash_angle_deg", "swash_angle_command_deg"} <= set(frame.columns)
    assert not any(c.startswith("offset") for c in frame.columns)
    assert "peak_swash_angle_deg" in result.summary().to_row()
