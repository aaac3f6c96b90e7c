"""Reference trajectories: analytic derivatives against numerical differentiation, random seeding, csv."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vdesign.trajectory import Trajectory, TrajectoryError, sample


def _check_derivatives(ref, t, rtol):
    dt = t[1] - t[0]
    for lower, upper in ((ref.position, ref.velocity), (ref.velocity, ref.acceleration), (ref.acceleration, ref.jerk)):
        numeric = np.gradient(lower, dt)[5:-5]
        scale = np.max(np.abs(upper)) + 1e-12
        assert np.max(np.abs(numeric - upper[5:-5])) < rtol * scale


def test_sine_derivatives_match_central_differences():
    t = np.arange(0, 2, 1e-4)
    ref = sample(Trajectory(kind="sine", amplitude=0.02, frequency=1.5, duration=2.0), t)
    _check_derivatives(ref, t, 1e-5)
    assert ref.position.max() == pytest.approx(0.02, rel=1e-6)


def test_smoothed_step_is_c3_and_reaches_the_amplitude():
    t = np.arange(0, 1, 1e-4)
    ref = sample(Trajectory(kind="step", amplitude=0.01, start=0.2, rise_time=0.3, duration=1.0), t)
    _check_derivatives(ref, t, 2e-3)
    assert ref.position[0] == 0.0 and ref.position[-1] == pytest.approx(0.01)
    assert ref.jerk[-1] == 0.0


def test_random_is_seeded_band_limited_and_consistent():
    t = np.arange(0, 5, 1e-3)
    traj = Trajectory(kind="random", amplitude=0.02, bandwidth=2.0, seed=7, duration=5.0)
    a, b = sample(traj, t), sample(traj, t)
    assert np.array_equal(a.position, b.position)
    assert not np.array_equal(a.position, sample(Trajectory(kind="random", seed=8, duration=5.0), t).position)
    assert np.max(np.abs(a.position)) <= 0.02 * (1 + 1e-3)
    _check_derivatives(a, t, 2e-3)
    spectrum = np.abs(np.fft.rfft(a.position))
    freqs = np.fft.rfftfreq(t.size, 1e-3)
    assert spectrum[freqs > 2.5].max() < 0.05 * spectrum.max()  # band-limited to 2 Hz


def test_csv_column_with_filtered_derivatives(tmp_path):
    t_file = np.arange(0, 4, 1e-3)
    path = tmp_path / "ref.csv"
    path.write_text("time_s,x_mm\n" + "\n".join(f"{a},{20 * np.sin(2 * np.pi * a)}" for a in t_file))
    traj = Trajectory(kind="csv", file=str(path), column="x_mm", unit="mm", bandwidth=10.0, duration=4.0)
    t = np.arange(0, 4, 1e-3)
    ref = sample(traj, t)
    mid = slice(500, 3500)  # the start transient, exp(-a t) with a = 144 1/s, has died out
    w = 2 * np.pi
    # steady state of H(s) = (a/(s + a))^4 with -3 dB at 10 Hz: a = 2 pi 10 / sqrt(2^(1/4) - 1), gain
    # (1 + (w/a)^2)^-2, phase -4 atan(w/a); the derivatives are those of that sinusoid (closed form)
    a = 2 * np.pi * 10.0 / np.sqrt(2**0.25 - 1)
    gain, lag = (1 + (w / a) ** 2) ** -2, 4 * np.arctan(w / a)
    phase = w * t[mid] - lag
    assert np.max(np.abs(ref.position[mid] - 0.02 * gain * np.sin(phase))) < 1e-6
    assert np.max(np.abs(ref.velocity[mid] - 0.02 * gain * w * np.cos(phase))) < 1e-4 * 0.02 * w
    assert np.max(np.abs(ref.acceleration[mid] + 0.02 * gain * w**2 * np.sin(phase))) < 1e-3 * 0.02 * w**2
    assert np.max(np.abs(ref.jerk[mid] + 0.02 * gain * w**3 * np.cos(phase))) < 1e-2 * 0.02 * w**3
    with pytest.raises(TrajectoryError, match="trajectory.column"):
        sample(Trajectory(kind="csv", file=str(path), column="nope", duration=1.0), t)


# ------------------------------------------------------------------------------------------ sine fade-in
def test_septic_envelope_is_the_c3_smoothstep():
    # the unique degree-7 polynomial with s(0) = 0, s(1) = 1 and s', s'', s''' zero at both ends, solved here
    rows, rhs = [], []
    for x, value in ((0.0, 0.0), (1.0, 1.0)):
        for k in range(4):
            rows.append([np.polynomial.Polynomial(np.eye(8)[j]).deriv(k)(x) for j in range(8)])
            rhs.append(value if k == 0 else 0.0)
    coef = np.linalg.solve(np.array(rows), np.array(rhs))
    expected = np.polynomial.Polynomial(coef)
    tau = np.linspace(0.0, 1.0, 101)
    traj = Trajectory(kind="step", amplitude=1.0, rise_time=1.0, duration=1.0)
    ref = sample(traj, tau)
    for k, got in enumerate((ref.position, ref.velocity, ref.acceleration, ref.jerk)):
        assert np.allclose(got, expected.deriv(k)(tau), atol=1e-9)


@given(
    amplitude=st.floats(1e-3, 0.05),
    frequency=st.floats(0.2, 8.0),
    periods=st.floats(0.3, 3.0),
    start=st.floats(0.0, 0.5),
    offset=st.floats(-0.01, 0.01),
)
@settings(max_examples=30, deadline=None)
def test_faded_sine_is_c3_and_matches_numerical_derivatives(amplitude, frequency, periods, start, offset):
    rise = periods / frequency
    traj = Trajectory(kind="sine", amplitude=amplitude, frequency=frequency, start=start, rise_time=rise,
                      offset=offset, duration=start + rise + 2.0 / frequency)  # fmt: skip
    dt = 1e-4 / frequency
    t = np.arange(0.0, traj.duration, dt)
    ref = sample(traj, t)
    _check_derivatives(ref, t, 2e-3)
    # from rest: position at the offset and every derivative zero up to the start and at it
    at_start = sample(traj, np.array([start - 1e-9, start, start + 1e-9]))
    for series in at_start:
        assert np.allclose(series - (offset if series is at_start.position else 0.0), 0.0, atol=1e-7 * amplitude)
    # C3 at the end of the fade: left and right values of each derivative agree, then the plain sine
    w = 2 * np.pi * frequency
    edge = sample(traj, np.array([start + rise - 1e-9, start + rise + 1e-9]))
    for k, series in enumerate(edge):
        scale = amplitude * w**k
        assert abs(series[1] - series[0]) < 1e-5 * scale
    after = t >= start + rise
    tau = t[after] - start
    assert np.allclose(ref.position[after], offset + amplitude * np.sin(w * tau), atol=1e-12)
    assert np.allclose(ref.jerk[after], -amplitude * w**3 * np.cos(w * tau), rtol=1e-9, atol=1e-12 * w**3)


def test_no_rise_time_keeps_the_plain_sine():
    t = np.linspace(0.0, 1.0, 11)
    plain = sample(Trajectory(kind="sine", amplitude=0.01, frequency=2.0), t)
    assert plain.velocity[0] == pytest.approx(0.01 * 2 * np.pi * 2.0)
