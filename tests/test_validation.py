"""Validation (simulation, prediction, FIT, residual tests) and data loading (every DataError case).

Expected values are closed forms or follow from how the test builds its signals."""

import numpy as np
import pytest
from scipy.signal import lfilter

from vdesign.sysid import (
    DataError,
    check_io_arrays,
    estimate_initial_state,
    fit_percent,
    load_log,
    min_samples,
    predict,
    residual_test,
    simulate,
)


def test_simulate_matches_closed_form_step():
    # x+ = 0.5 x + u, y = x: unit-step response 2 (1 - 0.5^k) (closed form)
    y = simulate([[0.5]], [[1.0]], [[1.0]], [[0.0]], np.ones(30))
    np.testing.assert_allclose(y[:, 0], 2.0 * (1.0 - 0.5 ** np.arange(30)), rtol=1e-12)


def test_predict_of_innovations_model_returns_innovations():
    """Data made by the innovations model: y - y_hat equals the e that generated it (exact, x0 = 0)."""
    rng = np.random.default_rng(0)
    A, B, C, K = np.array([[0.8]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[0.3]])
    u = rng.standard_normal(200)
    e = rng.standard_normal(200)
    x, y = 0.0, np.empty(200)
    for k in range(200):
        y[k] = x + e[k]
        x = 0.8 * x + u[k] + 0.3 * e[k]
    yhat = predict(A, B, C, np.zeros((1, 1)), K, u, y)
    np.testing.assert_allclose(y - yhat[:, 0], e, atol=1e-12)


def test_initial_state_and_fit():
    A, B, C, D = [[0.9]], [[0.0]], [[2.0]], [[0.0]]
    y = 2.0 * 3.0 * 0.9 ** np.arange(50)
    x0 = estimate_initial_state(A, B, C, D, np.zeros(50), y)
    assert x0[0] == pytest.approx(3.0, rel=1e-10)
    assert fit_percent(y, simulate(A, B, C, D, np.zeros(50), x0))[0] == pytest.approx(100.0)
    # FIT of y_hat = mean is 0 %, of 2 y - mean is 0 % too: |y - y_hat| = |y - mean| (definition)
    y2 = np.column_stack([y, -y])
    assert fit_percent(y2, np.full_like(y2, 0.0) + y2.mean(axis=0)).tolist() == pytest.approx([0.0, 0.0])
    assert fit_percent(y, np.full(50, np.inf))[0] == -np.inf


def test_residual_test_accepts_white_noise():
    rng = np.random.default_rng(42)
    e = rng.standard_normal((3000, 2))
    u = lfilter([1.0], [1.0, -0.7], rng.standard_normal(3000))  # coloured input, independent of e
    res = residual_test(e, u)
    assert res.passed
    assert res.bound == pytest.approx(2.5758 / np.sqrt(3000), rel=1e-4)
    assert res.autocorr.shape == (2, 26) and res.crosscorr.shape == (2, 1, 51)
    frame = res.to_frame()
    assert set(frame["test"]) == {"auto", "cross"}
    assert len(frame) == 2 * 26 + 2 * 51


def test_residual_test_rejects_coloured_noise():
    rng = np.random.default_rng(42)
    e = lfilter([1.0, 0.5], [1.0], rng.standard_normal(3000))  # MA(1): r(1) = 0.4 (closed form)
    res = residual_test(e, rng.standard_normal(3000))
    assert not res.white[0]
    assert res.autocorr[0, 1] == pytest.approx(0.4, abs=0.05)
    assert res.independent[0, 0]


def test_residual_test_rejects_input_leak():
    rng = np.random.default_rng(7)
    u = rng.standard_normal(3000)
    e = rng.standard_normal(3000) + 0.2 * np.r_[0.0, 0.0, u[:-2]]  # residual still carries u(t-2)
    res = residual_test(e, u)
    assert not res.independent[0, 0]
    assert abs(res.crosscorr[0, 0, 25 + 2]) > res.bound


def test_white_noise_false_alarm_rate_is_about_one_percent():
    """Joint chi-square tests at 99 %: over 100 seeded white series about 1 % fail (not 18 % as M = 20 per-lag
    tests at 99 % would). Binomial(100, 0.01) exceeds 5 with probability < 0.1 %."""
    rng = np.random.default_rng(5)
    fails = sum(
        not residual_test(rng.standard_normal(600), rng.standard_normal(600), max_lag=20).white[0] for _ in range(100)
    )
    assert fails <= 5


# ------------------------------------------------------------------------------------ data loading (DataError)


def _write(tmp_path, text, name="log.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _good_log(n=200, dt=0.01):
    rng = np.random.default_rng(0)
    u = rng.standard_normal(n)
    lines = ["time_s,u_V,q_L_min,p_bar"]
    lines += [f"{k * dt:.6f},{u[k]:.6f},{0.5 * u[k]:.6f},{2.0 * u[k]:.6f}" for k in range(n)]
    return "\n".join(lines) + "\n"


def test_load_log_reads_arrays(tmp_path):
    log = load_log(_write(tmp_path, _good_log()), ["u_V"], ["q_L_min", "p_bar"])
    assert log.dt == pytest.approx(0.01)
    assert log.u.shape == (200, 1) and log.y.shape == (200, 2)
    assert log.output_names == ("q_L_min", "p_bar")
    np.testing.assert_allclose(log.y[:, 0], 0.5 * log.u[:, 0], atol=1e-6)


@pytest.mark.parametrize(
    ("header", "inputs", "outputs", "message"),
    [
        ("time_s,u_V,flow,p_bar", ["u_V"], ["q_L_min"], r"column\(s\) \['q_L_min'\] not in the log"),
        ("time_s,u_V,q_L_min,p_bar", ["u_V"], ["u_V"], "named twice"),
        ("time_s,u_V,q_L_min,p_bar", [], ["q_L_min"], "at least one input"),
        ("time_s,u_V,q_L_min,q_L_min", ["u_V"], ["q_L_min"], "'q_L_min' appears twice in the header"),
        ("t,u_V,q_L_min,p_bar", ["u_V"], ["q_L_min"], r"\['time_s'\] not in the log"),
    ],
)
def test_load_log_column_errors(tmp_path, header, inputs, outputs, message):
    text = header + _good_log()[_good_log().index("\n") :]
    with pytest.raises(DataError, match=message):
        load_log(_write(tmp_path, text), inputs, outputs)


def test_nan_names_column_and_row(tmp_path):
    lines = _good_log().splitlines()
    fields = lines[7].split(",")  # lines[0] is the header: lines[7] is data row 6, file line 8
    fields[2] = "nan"
    lines[7] = ",".join(fields)
    with pytest.raises(DataError, match=r"column 'q_L_min' is NaN, infinite or empty at row 6 \(file line 8\)"):
        load_log(_write(tmp_path, "\n".join(lines) + "\n"), ["u_V"], ["q_L_min"])
    fields[2] = ""
    lines[7] = ",".join(fields)
    with pytest.raises(DataError, match="'q_L_min' is NaN, infinite or empty at row 6"):
        load_log(_write(tmp_path, "\n".join(lines) + "\n"), ["u_V"], ["q_L_min"])


def test_non_numeric_value(tmp_path):
    lines = _good_log().splitlines()
    fields = lines[3].split(",")
    fields[1] = "abc"
    lines[3] = ",".join(fields)
    with pytest.raises(DataError, match=r"column 'u_V' has non-numeric value 'abc' at row 2 \(file line 4\)"):
        load_log(_write(tmp_path, "\n".join(lines) + "\n"), ["u_V"], ["q_L_min"])


def test_constant_input(tmp_path):
    text = "time_s,u_V,q_L_min\n" + "".join(f"{k * 0.01:.2f},3.0,{k % 3}\n" for k in range(50))
    with pytest.raises(DataError, match="input 'u_V' is constant"):
        load_log(_write(tmp_path, text), ["u_V"], ["q_L_min"])


def test_too_few_samples_for_order(tmp_path):
    need = min_samples(6, 1, 2)  # 167 for the default horizon 12 (see min_samples)
    assert need == 167
    with pytest.raises(DataError, match="200 samples are too few for order 10"):
        load_log(_write(tmp_path, _good_log()), ["u_V"], ["q_L_min", "p_bar"], order=10)
    load_log(_write(tmp_path, _good_log()), ["u_V"], ["q_L_min", "p_bar"], order=6)  # 200 >= 167


def test_non_uniform_and_non_increasing_time(tmp_path):
    lines = _good_log().splitlines()
    fields = lines[11].split(",")
    fields[0] = "0.1030"  # row 10 should be at 0.100 s
    lines[11] = ",".join(fields)
    with pytest.raises(DataError, match="not uniform: .* at row 10"):
        load_log(_write(tmp_path, "\n".join(lines) + "\n"), ["u_V"], ["q_L_min"])
    fields[0] = "0.05"
    lines[11] = ",".join(fields)
    with pytest.raises(DataError, match="does not increase at row 10"):
        load_log(_write(tmp_path, "\n".join(lines) + "\n"), ["u_V"], ["q_L_min"])


def test_ragged_missing_and_empty_files(tmp_path):
    lines = _good_log().splitlines()
    lines[5] += ",9.9"  # a row with an extra field: line 6 of the file (header, then rows 0..)
    with pytest.raises(DataError, match="line 6 has 5 fields, the header has 4"):
        load_log(_write(tmp_path, "\n".join(lines) + "\n"), ["u_V"], ["q_L_min"])
    with pytest.raises(DataError, match="no such log"):
        load_log(tmp_path / "missing.csv", ["u_V"], ["q_L_min"])
    with pytest.raises(DataError, match="empty"):
        load_log(_write(tmp_path, ""), ["u_V"], ["q_L_min"])


def test_check_io_arrays_mismatched_lengths():
    with pytest.raises(DataError, match="inputs have 10 samples but outputs have 9"):
        check_io_arrays(np.arange(10.0), np.arange(9.0))
