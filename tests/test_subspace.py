"""Subspace identification: order, frequency response and noise model of a known system from noisy data.

Reference values are computed independently in the tests: the true system's frequency response and noise
model from its own matrices (closed form ``C (zI - A)^-1 B``), and white-noise properties by construction.
"""

import numpy as np
import pytest

from vdesign.control.loop import frequency_response
from vdesign.sysid import DataError, SubspaceResult, identify_subspace, residual_test

DT = 0.01


def _true_system(seed: int = 0):
    """A random stable 4th-order, 2-input 2-output innovations model with poles 0.6..0.9 and a stable predictor."""
    rng = np.random.default_rng(seed)
    while True:
        radius = rng.uniform(0.6, 0.9, 2)
        angle = rng.uniform(0.3, 1.5, 2)
        blocks = [
            r * np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]) for r, t in zip(radius, angle, strict=True)
        ]
        T = rng.standard_normal((4, 4))
        A = T @ np.block([[blocks[0], np.zeros((2, 2))], [np.zeros((2, 2)), blocks[1]]]) @ np.linalg.inv(T)
        B = rng.standard_normal((4, 2))
        C = rng.standard_normal((2, 4))
        K = 0.2 * rng.standard_normal((4, 2))
        if np.max(np.abs(np.linalg.eigvals(A - K @ C))) < 0.9:
            return A, B, C, K


def _data(A, B, C, K, n_samples=3000, noise_std=0.2, seed=100):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n_samples, B.shape[1]))
    e = noise_std * rng.standard_normal((n_samples, C.shape[0]))
    x = np.zeros(A.shape[0])
    y = np.empty((n_samples, C.shape[0]))
    for k in range(n_samples):
        y[k] = C @ x + e[k]
        x = A @ x + B @ u[k] + K @ e[k]
    return u, y


@pytest.fixture(scope="module")
def identified():
    A, B, C, K = _true_system()
    u, y = _data(A, B, C, K)
    return (A, B, C, K), (u, y), identify_subspace(u, y, DT, output_names=("q", "p"))


def test_recovers_order(identified):
    _, _, res = identified
    assert isinstance(res, SubspaceResult)
    assert res.order == 4
    assert res.gap_order == 4
    # CVA singular values are canonical correlations: within [0, 1], largest first
    s = res.singular_values
    assert np.all(np.diff(s) <= 1e-12) and 0.0 <= s[-1] and s[0] <= 1.0 + 1e-9


def test_recovers_frequency_response(identified):
    (A, B, C, _), _, res = identified
    f = np.linspace(0.1, 49.0, 40)
    g_true = frequency_response(A, B, C, np.zeros((2, 2)), DT, f)
    g_id = res.frequency_response(f)
    # tolerance: 2 % of the peak gain, for 2100 estimation samples at noise std 0.2 (errors seen ~0.4 %)
    assert np.max(np.abs(g_id - g_true)) < 0.02 * np.max(np.abs(g_true))


def test_recovers_innovations_gain(identified):
    """K is basis-dependent: compare the noise model H(z) = C (zI - A)^-1 K + I and the covariance."""
    (A, _, C, K), _, res = identified
    f = np.linspace(0.1, 49.0, 40)
    h_true = frequency_response(A, K, C, np.eye(2), DT, f)
    h_id = frequency_response(res.A, res.K, res.C, np.eye(2), DT, f)
    assert np.max(np.abs(h_id - h_true)) < 0.15 * np.max(np.abs(h_true))
    np.testing.assert_allclose(res.noise_covariance, 0.04 * np.eye(2), atol=0.006)  # true Re = 0.2^2 I
    assert np.max(np.abs(np.linalg.eigvals(res.A - res.K @ res.C))) < 1.0


def test_fit_table_and_residuals(identified):
    _, (u, y), res = identified
    frame = res.to_frame()
    assert list(frame["order"]) == list(range(1, 11))
    assert {"fit_sim_q_pct", "fit_sim_p_pct", "fit_pred_q_pct", "fit_pred_p_pct"} <= set(frame.columns)
    assert frame.loc[frame["chosen"], "order"].item() == 4
    # the true order beats order 2 clearly in both simulation and prediction
    assert np.all(res.fit_pct[3] > res.fit_pct[1] + 3.0)
    assert np.all(res.fit_pred_pct[3] > res.fit_pred_pct[1] + 3.0)
    # validation residuals of the chosen model are white and independent of the inputs
    n = res.n_estimation
    e = y[n:] - res.predict(u[n:], y[n:])
    assert residual_test(e[50:], u[n + 50 :]).passed


def test_fixed_order_and_weightings_agree(identified):
    (A, B, C, _), (u, y), _ = identified
    f = np.array([0.5, 5.0, 20.0])
    g_true = frequency_response(A, B, C, np.zeros((2, 2)), DT, f)
    for weighting in ("moesp", "n4sid"):
        res = identify_subspace(u, y, DT, order=4, max_order=4, weighting=weighting)
        assert res.order == 4
        assert np.max(np.abs(res.frequency_response(f) - g_true)) < 0.03 * np.max(np.abs(g_true))


def test_siso_first_order_closed_form():
    """y = 0.5 / (z - 0.9) u plus white noise: the pole 0.9 and DC gain 0.5 / 0.1 = 5 come back (closed form)."""
    rng = np.random.default_rng(3)
    u = rng.standard_normal(1500)
    x, y = 0.0, np.empty(1500)
    for k in range(1500):
        y[k] = x + 0.05 * rng.standard_normal()
        x = 0.9 * x + 0.5 * u[k]
    res = identify_subspace(u, y, DT, max_order=3)
    assert res.order == 1
    assert res.poles[0].real == pytest.approx(0.9, abs=5e-3)
    assert abs(res.frequency_response([0.0])[0, 0, 0]) == pytest.approx(5.0, rel=2e-2)


def test_deterministic(identified):
    _, (u, y), _ = identified
    first = identify_subspace(u[:1200], y[:1200], DT, max_order=4)
    again = identify_subspace(u[:1200], y[:1200], DT, max_order=4)
    np.testing.assert_array_equal(again.A, first.A)
    np.testing.assert_array_equal(again.K, first.K)


def test_rejects_bad_input():
    rng = np.random.default_rng(0)
    with pytest.raises(DataError, match="too few"):
        identify_subspace(rng.standard_normal(50), rng.standard_normal(50), DT)
    with pytest.raises(DataError, match="constant"):
        identify_subspace(np.ones(3000), rng.standard_normal(3000), DT)
    with pytest.raises(ValueError, match="weighting"):
        identify_subspace(rng.standard_normal(3000), rng.standard_normal(3000), DT, weighting="pca")


# ------------------------------------------------------------------ order choice on known output-error systems
def _oe_system(order: int):
    """Known SISO systems with their poles written down: 2nd order z = 0.9 e^(+-0.4j); 4th order 0.85 e^(+-0.5j)
    and 0.7 e^(+-1.2j) in a random basis."""
    blocks = {2: [(0.9, 0.4)], 4: [(0.85, 0.5), (0.7, 1.2)]}[order]
    A = np.zeros((order, order))
    for k, (r, t) in enumerate(blocks):
        A[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = r * np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
    rng = np.random.default_rng(order)
    T = rng.standard_normal((order, order))
    A = T @ A @ np.linalg.inv(T)
    B = rng.standard_normal((order, 1))
    C = rng.standard_normal((1, order))
    poles = np.concatenate([r * np.exp(np.array([1j, -1j]) * t) for r, t in blocks])
    return A, B, C, poles


def _oe_data(A, B, C, sigma_rel: float, seed: int, n_samples: int = 2500, u_mean: float = 0.0, y_bias: float = 0.0):
    from vdesign.sysid.validation import simulate

    rng = np.random.default_rng(seed)
    u = u_mean + rng.standard_normal((n_samples, 1))
    y = simulate(A, B, C, np.zeros((1, 1)), u)
    return u, y + y_bias + sigma_rel * np.std(y) * rng.standard_normal(y.shape)


def _pole_error(found, true) -> float:
    """Largest distance between the true poles and the identified ones, matched one to one (Hungarian)."""
    from scipy.optimize import linear_sum_assignment

    M = np.abs(np.subtract.outer(np.asarray(true), np.asarray(found)))
    rows, cols = linear_sum_assignment(M)
    return float(M[rows, cols].max())


@pytest.mark.parametrize("order", [2, 4])
@pytest.mark.parametrize("sigma", [0.0, 0.001, 0.01, 0.1])
def test_auto_order_is_the_true_order_with_stable_poles(order, sigma):
    """With little output noise the old rule returned n + 1 with a pole at z ~ 1 (from the
    constant offset left by centring u and y separately); at sigma = 0.1 it underfit the 4th-order system."""
    A, B, C, poles = _oe_system(order)
    for seed in range(3):
        u, y = _oe_data(A, B, C, sigma, seed)
        res = identify_subspace(u, y, DT, max_order=6)
        assert res.order == order, (seed, res.bic)
        assert np.max(np.abs(res.poles)) < 1.0
        assert _pole_error(res.poles, poles) < 0.02


def test_offsets_are_not_a_mode():
    """A non-zero-mean input and a 100x output bias: still the true order, and the operating point carries the
    bias: the model's steady state reproduces the mean output (closed form G(1) u_mean + bias)."""
    A, B, C, poles = _oe_system(2)
    u, y = _oe_data(A, B, C, 0.01, seed=5, u_mean=2.0, y_bias=100.0)
    res = identify_subspace(u, y, DT, max_order=6)
    assert res.order == 2
    assert _pole_error(res.poles, poles) < 0.005
    dc_true = (C @ np.linalg.solve(np.eye(2) - A, B))[0, 0]
    steady = res.y_offset[0] + res.frequency_response([0.0])[0, 0, 0].real * (2.0 - res.u_offset[0])
    assert steady == pytest.approx(dc_true * 2.0 + 100.0, rel=2e-3)


def test_integrating_plant_needs_the_flag():
    """y[k+1] = y[k] + 0.1 u[k] (position from flow, a pole at exactly 1): only with integrating=True is the
    integrator a candidate; then order 1 with its pole at 1 comes back. Without it, every order this plant
    admits is unstable: a one-line DataError naming the flag, not a silently wrong stable model."""
    rng = np.random.default_rng(7)
    u = rng.standard_normal((2000, 1))
    y = np.concatenate([[0.0], np.cumsum(0.1 * u[:-1, 0])])[:, None] + 0.001 * rng.standard_normal((2000, 1))
    res = identify_subspace(u, y, DT, max_order=4, integrating=True)
    assert res.order == 1
    assert res.poles[0].real == pytest.approx(1.0, abs=2e-3)
    with pytest.raises(DataError, match="integrating"):  # without the flag: no stable order fits, and it says so
        identify_subspace(u, y, DT, max_order=4)


@pytest.mark.parametrize("order", [2, 4])
def test_order_and_poles_no_worse_than_nfoursid(order):
    """Peer: nfoursid (PO-MOESP, Verhaegen & Verdult 2007) on the same estimation samples. Its order is read
    off the largest gap of its singular values (what its plot_eigenvalues shows a user); ours must be at least
    as close to the truth. At the true order our pole error is within 25 % of nfoursid's, median over random seeds
    (measured medians 1.04-1.09x at sigma 0.01-0.1: the two methods differ in weighting and horizon)."""
    import pandas as pd

    nfoursid = pytest.importorskip("nfoursid.nfoursid")
    A, B, C, poles = _oe_system(order)
    ratios = []
    for seed in range(4):
        u, y = _oe_data(A, B, C, 0.05, seed)
        res = identify_subspace(u, y, DT, max_order=6)
        fixed = identify_subspace(u, y, DT, order=order, max_order=6)
        n_est = fixed.n_estimation
        peer = nfoursid.NFourSID(
            pd.DataFrame({"u": u[:n_est, 0], "y": y[:n_est, 0]}), output_columns=["y"], input_columns=["u"],
            num_block_rows=10,
        )  # fmt: skip
        peer.subspace_identification()
        sv = np.diag(np.asarray(peer.R32_decomposition.eigenvalues))[:7]  # nfoursid keeps them as a diagonal
        peer_order = int(np.argmax(sv[:6] / sv[1:7])) + 1
        assert abs(res.order - order) <= abs(peer_order - order)
        ss, _ = peer.system_identification(rank=order)
        ratios.append(_pole_error(fixed.poles, poles) / _pole_error(np.linalg.eigvals(ss.a), poles))
    assert np.median(ratios) <= 1.25, ratios
