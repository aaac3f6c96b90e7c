"""Closed-loop frequency response: the stepped sine on the simulated loop against closed forms (vdesign.freqresp)."""

from __future__ import annotations

import cmath
import math
from pathlib import Path

import numpy as np
import pytest

from vdesign.freqresp import (
    bandwidth,
    default_amplitude,
    fit_fundamental,
    linear_loop,
    measured_response,
)
from vdesign.glossary import describe
from vdesign.study import StudyError, load_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"


# ------------------------------------------------------------------------------------------------ the fit
def test_fit_recovers_a_known_fundamental_among_harmonics_and_an_offset() -> None:
    # a signal built with gain 0.3 and phase -70 deg at 3.3 Hz, plus a constant, a 2nd and a 3rd harmonic, sampled
    # at 1 kHz over 4 whole periods (303 samples per period is not a whole number: the fit must not care)
    f = 3.3
    t = np.arange(round(4 * 1000 / f)) / 1000.0
    w = 2 * math.pi * f
    ref = 0.002 * np.sin(w * t)
    y = 0.3 * 0.002 * np.sin(w * t - math.radians(70.0)) + 5e-4 + 1e-5 * np.sin(2 * w * t) + 2e-5 * np.cos(3 * w * t)
    gy, resid = fit_fundamental(t, y, f)
    gr, resid_r = fit_fundamental(t, ref, f)
    assert abs(gy / gr) == pytest.approx(0.3, rel=1e-3)  # the harmonics leak a little: 4 periods are 1212 samples
    assert math.degrees(cmath.phase(gy / gr)) == pytest.approx(-70.0, abs=0.1)
    # the residual is the harmonics' rms: sqrt((1e-5^2 + 2e-5^2)/2)
    assert resid == pytest.approx(math.sqrt((1e-10 + 4e-10) / 2), rel=0.05)
    assert resid_r < 1e-12


def test_bandwidth_of_a_first_order_lag_is_its_corner() -> None:
    # 1/(1 + j f/f_c) is -3.01 dB at f_c (closed form); on a log grid the interpolation is within 0.5 %
    f = np.logspace(-1, 2, 61)
    gain = 20 * np.log10(np.abs(1 / (1 + 1j * f / 7.0)))
    assert bandwidth(f, gain) == pytest.approx(7.0, rel=5e-3)
    assert bandwidth(f[:20], gain[:20]) == math.inf  # never crossed below 0.1 * 10^(19/20) Hz: above the grid
    assert math.isnan(bandwidth(f[-10:], gain[-10:]))  # below -3 dB at the first point: below the grid


# ------------------------------------------------------------------------------------------------ linear plant
def _pid_eq33_closed_loop(f: np.ndarray, study: object, open_loop_plant: bool = False) -> np.ndarray:
    """The discrete closed loop of thesis eq 3-3 under vdesign's PID, written out by hand (independent of the code).

    Plant: ``K/(s(s+p))`` behind a zero-order hold, ``G(z) = K/p^2 [(pT - 1 + e^(-pT)) z + (1 - e^(-pT) - pT
    e^(-pT))] / ((z - 1)(z - e^(-pT)))`` (the samples of its step response ``K/p^2 (p t - 1 + e^(-p t))``), then
    ``z^-n`` for the delay of n samples. PID (vdesign.control.pid, its docstring's recursions):
    ``u = kp e + ki I + kd D``, ``I(z) = T e/(z - 1)``, ``D(z) = (1 - z^-1) e / (tf + T - tf z^-1)``.
    ``open_loop_plant``: the plant ``G(z) z^-n`` alone.
    """
    pl, ctl = study.plant, study.controller  # type: ignore[attr-defined]
    k, p, dt = pl.gain, pl.pole, 1.0 / study.simulation.control_rate  # type: ignore[attr-defined]
    n = round(pl.delay / dt)
    z = np.exp(2j * np.pi * f * dt)
    q = math.exp(-p * dt)
    g = k / p**2 * ((p * dt - 1 + q) * z + (1 - q - p * dt * q)) / ((z - 1) * (z - q)) * z ** (-n)
    if open_loop_plant:
        return g
    c = ctl.kp + ctl.ki * dt / (z - 1) + ctl.kd * (1 - 1 / z) / (ctl.derivative_filter + dt - ctl.derivative_filter / z)
    return g * c / (1 + g * c)


def test_linear_plant_measured_response_is_the_closed_form_closed_loop() -> None:
    study = load_study(STUDIES / "pid_linear_1hz.toml")
    res = measured_response(study)
    expected = _pid_eq33_closed_loop(res.frequencies, study)
    # the loop is linear (the 0.2 mm sine stays far below the 0.7 mm command limit): the stepped sine must give
    # the closed form to the fit's accuracy
    assert res.ok and np.all(res.linear_command < 1.0)
    np.testing.assert_allclose(res.gain_db, 20 * np.log10(np.abs(expected)), atol=2e-3)
    np.testing.assert_allclose(res.phase_deg, np.degrees(np.unwrap(np.angle(expected))), atol=0.02)
    # the linear model is the same loop, computed from the law's linearisation and the plant's ZOH state space
    np.testing.assert_allclose(res.linear_gain_db, 20 * np.log10(np.abs(expected)), atol=1e-6)
    # the -3 dB bandwidth: the closed form's, on a fine grid
    fine = np.logspace(0, 1.6, 2000)
    assert res.bandwidth == pytest.approx(bandwidth(fine, 20 * np.log10(np.abs(_pid_eq33_closed_loop(fine, study)))),
                                          rel=0.01)  # fmt: skip
    # phase lag at a grid-interior frequency, against the closed form
    lag = -math.degrees(cmath.phase(_pid_eq33_closed_loop(np.array([5.0]), study)[0]))
    assert res.phase_lag(5.0) == pytest.approx(lag, abs=1.0)  # linear interpolation in log f between grid points


def test_smith_predictor_on_the_linear_plant_is_the_closed_form_closed_loop() -> None:
    # vdesign.control.smith: the PID acts on r - (y + y_m - y_m delayed), the model M = K_m/(s(s+p_m)) behind the
    # hold driven by the command, so U = C (R - G U - M (1 - z^-n) U) and T = G C / (1 + C G + C M (1 - z^-n))
    # (Smith 1957; thesis Fig 3-2), each block written out as in the PID test above
    study = load_study(STUDIES / "smith_linear_1hz.toml")
    res = measured_response(study)
    ctl, dt = study.controller, 1.0 / study.simulation.control_rate
    z = np.exp(2j * np.pi * res.frequencies * dt)
    c = ctl.kp + ctl.ki * dt / (z - 1) + ctl.kd * (1 - 1 / z) / (ctl.derivative_filter + dt - ctl.derivative_filter / z)
    p, k = ctl.model_pole, ctl.model_gain
    q = math.exp(-p * dt)
    m = k / p**2 * ((p * dt - 1 + q) * z + (1 - q - p * dt * q)) / ((z - 1) * (z - q))
    n = round(ctl.model_delay / dt)
    g = _pid_eq33_closed_loop(res.frequencies, study, open_loop_plant=True)
    expected = g * c / (1 + c * g + c * m * (1 - z ** (-n)))
    assert res.ok
    np.testing.assert_allclose(res.gain_db, 20 * np.log10(np.abs(expected)), atol=2e-3)
    np.testing.assert_allclose(res.phase_deg, np.degrees(np.unwrap(np.angle(expected))), atol=0.02)
    np.testing.assert_allclose(res.linear_gain_db, 20 * np.log10(np.abs(expected)), atol=1e-6)


def test_linear_plant_margins_are_those_of_the_open_loop_closed_form() -> None:
    from vdesign.control.tuning import loop_margins

    study = load_study(STUDIES / "pid_linear_1hz.toml")
    lin = linear_loop(study)
    pm, gm, _ = lin.margins()
    # L = G C of the hand-written discrete loop (above), to the Nyquist frequency
    f = np.logspace(-2.3, math.log10(499.5), 6000)
    t = _pid_eq33_closed_loop(f, study)
    loop = t / (1 - t)
    pm_ref, gm_ref = loop_margins(2 * np.pi * f, loop)
    assert pm == pytest.approx(pm_ref, abs=0.05)
    assert gm == pytest.approx(gm_ref, rel=1e-3)


# ------------------------------------------------------------------------------------------------ pump-cylinder
def test_pid_on_the_pump_cylinder_prototype_measures_the_linear_bandwidth() -> None:
    # the thesis rig (700 kPa, w_h = 2.9 Hz) under the PID of studies/pid_1hz.toml, a resonant loop (phase margin
    # 14 deg): a 0.5 mm sine keeps the command the linear loop asks below 60 % of the travel at every frequency, so
    # the nonlinear plant's response is the linearised one's up to the nonlinearity of a 0.5 mm motion (chamber
    # volumes, pressure-dependent leakage): the -3 dB bandwidth within 3 %, the resonance peak (on the default grid,
    # which adds the linear peak's frequency) within 1 dB of the linear model's
    study = load_study(STUDIES / "pid_1hz.toml")
    res = measured_response(study, amplitude=0.5e-3)
    assert res.ok and np.all(res.linear_command < 0.6)
    assert math.isfinite(res.bandwidth)
    assert res.bandwidth == pytest.approx(res.linear_bandwidth, rel=0.03)
    assert res.peak_db == pytest.approx(float(np.max(res.linear_gain_db)), abs=1.0)
    assert res.peak_db > 9.0  # a resonance, not a flat response: the margins say so (PM 14 deg)


def test_smc_prototype_bandwidth_is_set_by_the_stator_travel() -> None:
    # integral SMC with the 7 Hz stator (studies/prototype.toml): inside its boundary layer the law cancels the
    # modelled plant, so the linear loop's gain stays within 3 dB far beyond the stator's bandwidth; what sets the
    # measured -3 dB point at 1 mm is the travel: the command the linear loop asks passes the stator's 0.7 mm
    # between the last grid frequency below the measured bandwidth and the first above it
    study = load_study(STUDIES / "prototype.toml")
    res = measured_response(study)
    bw = res.bandwidth
    assert math.isfinite(bw)
    below, above = res.frequencies < bw, res.frequencies > bw
    assert np.all(res.linear_command[below] < 1.0)
    assert res.linear_command[above][0] > 1.0
    assert np.all(np.abs(res.linear_gain_db[below]) < 3.0)
    # the interpolated travel frequency lies between the grid points whose linear command is below and above 100 %
    over = res.frequencies[res.linear_command > 1.0]
    assert res.frequencies[res.linear_command < 1.0].max() < res.travel_frequency <= over[0]
    # below the travel limit the loop is linear: measured and linear agree to 0.05 dB
    np.testing.assert_allclose(res.gain_db[below], res.linear_gain_db[below], atol=0.05)


def test_default_amplitude_rule() -> None:
    amp, rule = default_amplitude(load_study(STUDIES / "prototype.toml"))
    assert amp == pytest.approx(0.01 * 0.1016) and "stroke" in rule  # 1 % of the 101.6 mm stroke
    amp, rule = default_amplitude(load_study(STUDIES / "pid_linear_1hz.toml"))
    assert amp == pytest.approx(0.01 * 0.02) and "no stroke" in rule  # 1 % of its 20 mm trajectory amplitude


# ------------------------------------------------------------------------------------------------ outputs, input
def test_frame_columns_are_in_the_glossary() -> None:
    res = measured_response(load_study(STUDIES / "pid_linear_1hz.toml"), frequencies=[1.0, 2.0], linear=False)
    frame = res.to_frame()
    for column in frame.columns:
        assert describe(column)
    assert frame.linear_gain_dB.isna().all()  # linear=False: no model, NaN columns
    with pytest.raises(ValueError, match="outside the measured grid"):
        res.phase_lag(5.0)


def test_bad_input_is_one_clear_line() -> None:
    study = load_study(STUDIES / "pid_linear_1hz.toml")
    with pytest.raises(StudyError, match="20 control samples per period"):
        measured_response(study, frequencies=[60.0])  # 1 kHz samples 60 Hz 17 times per period
    with pytest.raises(StudyError, match="amplitude"):
        measured_response(study, frequencies=[1.0], amplitude=-1e-3)
    with pytest.raises(StudyError, match=r"frequencies: each must be a positive frequency, got -1 Hz, 2 Hz$"):
        measured_response(study, frequencies=[2.0, -1.0])  # the message names the values in Hz, sorted
    proto = load_study(STUDIES / "prototype.toml")
    with pytest.raises(StudyError, match="50.8 mm"):  # half the 101.6 mm stroke from mid-stroke
        measured_response(proto, frequencies=[1.0], amplitude=0.06)
    with pytest.raises(StudyError, match="open-loop"):
        measured_response(proto.with_changes({"controller.type": "open-loop"}), frequencies=[1.0])
    with pytest.raises(StudyError, match="position loop"):
        measured_response(load_study(STUDIES / "velocity_pump.toml"), frequencies=[1.0])


def test_cli_writes_the_response_and_refuses_bad_flags(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from vdesign.cli import app

    study = str(STUDIES / "pid_linear_1hz.toml")
    run = CliRunner().invoke(app, ["response", study, "--frequencies", "1 Hz, 2 Hz", "-o", str(tmp_path / "r")])
    assert run.exit_code == 0, run.output
    assert (tmp_path / "r" / "response.csv").is_file() and (tmp_path / "r" / "response.png").is_file()
    assert "-3 dB bandwidth above 2 Hz" in run.output  # the closed form's is 12.5 Hz (test above): above the grid
    for flags, cause in (
        (["--amplitude", "3 kg"], "--amplitude"),
        (["--frequencies", "1 Hz, fast"], "--frequencies"),
        (["--frequencies", "80 Hz"], "20 control samples per period"),
        (["--amplitude", "-1 mm"], "amplitude"),
    ):
        bad = CliRunner().invoke(app, ["response", study, *flags, "-o", str(tmp_path / "bad")])
        assert bad.exit_code == 2, bad.output
        lines = bad.output.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error:") and cause in lines[0], bad.output


def test_every_frequency_runs_the_studys_own_valve_and_gains(tmp_path: Path) -> None:
    # a valve-controlled rig whose valve and supply the study leaves to be sized for its duty (20 mm at 1 Hz):
    # sized for that duty, the valve has ample authority for a 1 mm sine at 0.5 Hz, and an integral SMC follows so
    # slow a sine with unit gain (its error dynamics (p + lambda)^3 have lambda far above 3 rad/s); a valve sized
    # for the 1 mm test sine instead saturates there (measured: 30 % of the samples, -1 dB, -83 deg)
    path = tmp_path / "valve.toml"
    path.write_text(f'extends = "{(STUDIES / "pid_1hz.toml").as_posix()}"\n'
                    '[plant]\ntype = "valve-cylinder"\n[controller]\ntype = "smc"\n')  # fmt: skip
    res = measured_response(load_study(path), frequencies=[0.5])
    assert res.points[0].saturated == 0.0
    assert abs(res.gain_db[0]) < 0.05 and abs(res.phase_deg[0]) < 1.0
    assert res.linear is None and "valve-cylinder" in res.linear_model  # no linear model of the valve loop here


def test_the_summary_says_where_the_command_saturated() -> None:
    """A gain read from a saturated run is the saturated loop's: the one-line summary names the frequencies where
    the command saturated (here 2 of 3, from 20 Hz), so a -3 dB figure above them is not taken as small-signal."""
    from vdesign.freqresp import FrequencyResponse, ResponsePoint

    f = np.array([5.0, 20.0, 50.0])
    points = tuple(
        ResponsePoint(float(x), 1.0 + 0j, 0.0, s, "ok", "") for x, s in zip(f, (0.0, 0.1, 0.57), strict=True)
    )
    zeros = np.zeros(3)
    res = FrequencyResponse("t", 1e-3, "given", f, zeros, zeros, zeros * np.nan, zeros * np.nan, points=points)
    assert "saturated at 2 of 3 frequencies, from 20 Hz" in res.summary()
    unsaturated = tuple(ResponsePoint(float(x), 1.0 + 0j, 0.0, 0.0, "ok", "") for x in f)
    clean = FrequencyResponse("t", 1e-3, "given", f, zeros, zeros, zeros * np.nan, zeros * np.nan, points=unsaturated)
    assert "saturated" not in clean.summary()
