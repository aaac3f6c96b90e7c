"""LQR with integral action, Kalman gains, the discrete LQG controller, and the LQG paper's example.

References: LQR and Kalman gains against Riccati *difference* equations iterated to convergence in the test
(independent of scipy's DARE solver) and ``control.dlqr``; the innovations model's Kalman gain against its own
K (closed form: P = 0); the LQG paper's published model, weights and gains (eqs 3, 15, 16, 21).
"""

import numpy as np
import pytest

from vdesign.control.lqg import (
    LQGController,
    design_lqg,
    extended_model,
    innovations_kalman_gain,
    kalman_gain,
    lqr_integral,
)

DT = 0.01  # LQG paper: 10 ms sample time

# LQG paper eq 3 (its F, G are A, B). Its C is garbled by OCR; the text names the states
# (x_q, x2, x3, x_p, x5, x6) and says C_q, C_p each pick one state: y_q = x1, y_p = x4.
PAPER_A = np.array(
    [
        [0, 1, 0, 0, 0, 0],
        [0, 0, 1, 0, 0, 0],
        [-0.3, 0.43, 0.84, -0.01, 0.04, -0.03],
        [0, 0, 0, 0, 1, 0],
        [0, 0, 0, 0, 0, 1],
        [0.57, -11.17, 10.83, 0.72, -1.62, 1.9],
    ]
)
PAPER_B = np.array([[0.005], [0.161], [0], [0.209], [0.046], [0.058]])
PAPER_K = np.array([[0, 0.075], [0.082, -0.015], [0.031, 0.031], [0.423, 0.099], [-0.033, 0.259], [0.141, -0.029]])
PAPER_C = np.zeros((2, 6))
PAPER_C[0, 0] = PAPER_C[1, 3] = 1.0
PAPER_L = np.array([[0, 0.07], [0.08, -0.02], [0.03, 0.03], [0.42, 0.1], [-0.03, 0.26], [0.14, -0.03]])  # eq 21
PAPER_KI = 637.7478  # eq 15
PAPER_KP = np.array([-1.27, 19.9, 28.91, -0.88, 1.77, -0.92])  # eq 16
PAPER_WEIGHTS = dict(w_integral=500.0, output_weights=[0.001, 0.001], r=0.001)  # section 4


def _paper_a(a66=1.899):
    """The published A with its rounded a66 = 1.9 replaced by a value that also rounds to 1.9.

    As printed, row 6 sums over the pressure states to 0.72 - 1.62 + 1.9 = 1 and row 3's pressure coupling
    to 0, so the rounded A has an exact pole at z = 1 in the pressure channel (det(I - A) = 0).
    """
    a = PAPER_A.copy()
    a[5, 5] = a66
    return a


def _riccati_iteration(F, G, Q, R, steps=20000):
    """Iterate the Riccati difference equation backwards until it stops changing (independent of scipy)."""
    P = Q.copy()
    for _ in range(steps):
        K = np.linalg.solve(G.T @ P @ G + R, G.T @ P @ F)
        P_new = F.T @ P @ F - F.T @ P @ G @ K + Q
        if np.max(np.abs(P_new - P)) < 1e-12 * max(1.0, np.max(np.abs(P))):
            return P_new, K
        P = P_new
    raise AssertionError("Riccati iteration did not converge")


def _random_plant(seed=0, n=4, nu=2, ny=2):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A *= 0.95 / np.max(np.abs(np.linalg.eigvals(A)))
    return A, rng.standard_normal((n, nu)), rng.standard_normal((ny, n))


def test_extended_model_is_the_lqg_papers_eq_10():
    F, G = extended_model(PAPER_A, PAPER_B, PAPER_C[[0]], DT)
    assert F.shape == (7, 7) and G.shape == (7, 1)
    assert F[0, 0] == 1.0 and F[0, 1] == -DT and np.all(F[1:, 0] == 0)
    np.testing.assert_array_equal(F[1:, 1:], PAPER_A)
    np.testing.assert_array_equal(G[1:], PAPER_B)


def test_lqr_gains_equal_riccati_iteration():
    A, B, C = _random_plant()
    g = lqr_integral(A, B, C, DT, tracked=(1,), w_integral=50.0, output_weights=[1.0, 0.5], r=0.1)
    F, G = extended_model(A, B, C[[1]], DT)
    Q = np.diag([50.0, 0, 0, 0, 0])
    Q[1:, 1:] = C.T @ np.diag([1.0, 0.5]) @ C
    P_ref, K_ref = _riccati_iteration(F, G, Q, 0.1 * np.eye(2))
    np.testing.assert_allclose(g.K_ext, K_ref, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(g.P, P_ref, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(g.K_ext, np.hstack([g.K_i, g.K_x]))
    np.testing.assert_allclose(g.integral_gain, -g.K_i)
    assert np.all(np.abs(g.closed_loop_poles) < 1.0)
    frame = g.to_frame()
    assert len(frame) == 2 * (1 + 4) and set(frame["gain"]) == {"k_i", "K_x"}


def test_lqr_gains_equal_control_dlqr():
    import control

    A, B, C = _random_plant(seed=3, nu=1)
    g = lqr_integral(A, B, C, DT, w_integral=10.0, output_weights=[1.0, 0.0], r=0.01)
    F, G = extended_model(A, B, C[[0]], DT)
    K_ref, _, _ = control.dlqr(F, G, g.Q_ext, g.R)
    np.testing.assert_allclose(g.K_ext, K_ref, rtol=1e-8)


def test_kalman_gain_equals_riccati_iteration():
    A, _, C = _random_plant(seed=5)
    rng = np.random.default_rng(6)
    M = rng.standard_normal((4, 4))
    Qn, Rn, Nn = M @ M.T * 0.1, np.diag([0.2, 0.3]), 0.01 * rng.standard_normal((4, 2))
    g = kalman_gain(A, C, Qn, Rn, Nn)
    P = Qn.copy()
    for _ in range(20000):  # filter Riccati difference equation
        L = (A @ P @ C.T + Nn) @ np.linalg.inv(C @ P @ C.T + Rn)
        P_new = A @ P @ A.T + Qn - L @ (A @ P @ C.T + Nn).T
        if np.max(np.abs(P_new - P)) < 1e-14:
            break
        P = P_new
    np.testing.assert_allclose(g.P, P_new, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(g.L, L, rtol=1e-6, atol=1e-10)
    assert np.all(np.abs(g.observer_poles) < 1.0)


def test_innovations_model_kalman_gain_is_its_k():
    """w = K e, v = e: P = 0 solves the filter Riccati equation, so L = K and M = 0 (closed form)."""
    assert np.max(np.abs(np.linalg.eigvals(PAPER_A - PAPER_K @ PAPER_C))) < 1.0
    g = innovations_kalman_gain(PAPER_A, PAPER_C, PAPER_K, 0.01 * np.eye(2))
    np.testing.assert_allclose(g.L, PAPER_K, atol=1e-8)
    np.testing.assert_allclose(g.P, 0.0, atol=1e-8)
    # the paper's published filter gain (eq 21) is its K (eq 3) to the two printed digits
    np.testing.assert_allclose(g.L, PAPER_L, atol=0.005 + 1e-9)


def test_paper_rounded_model_cannot_be_designed():
    """The printed (rounded) A has a pressure pole at exactly z = 1; with one input and the flow integrator
    (also z = 1) the extended model is not stabilisable, so no LQR solution exists."""
    assert abs(np.linalg.det(np.eye(6) - PAPER_A)) < 1e-12
    with pytest.raises(ValueError, match="not stabilisable"):
        lqr_integral(PAPER_A, PAPER_B, PAPER_C, DT, **PAPER_WEIGHTS)


@pytest.mark.parametrize("a66", [1.896, 1.899, 1.8999])
def test_paper_gains_do_not_reproduce(a66):
    """With the published weights and any a66 that rounds to 1.9 the integral gain is ~242, not 637.7."""
    import control

    A = _paper_a(a66)
    g = lqr_integral(A, PAPER_B, PAPER_C, DT, **PAPER_WEIGHTS)
    F, G = extended_model(A, PAPER_B, PAPER_C[[0]], DT)
    K_ref, _, _ = control.dlqr(F, G, g.Q_ext, g.R)  # independent solver, same problem
    np.testing.assert_allclose(g.K_ext, K_ref, rtol=1e-6)
    assert 230.0 < g.integral_gain[0, 0] < 250.0
    assert abs(g.integral_gain[0, 0] - PAPER_KI) > 300.0
    assert np.max(np.abs(g.K_x[0] - PAPER_KP)) > 10.0


def test_paper_published_gains_destabilise_published_model():
    """u = -K_ext x_ext with the published k_i, K_p (either sign convention for k_i) is unstable on eq 3."""
    F, G = extended_model(_paper_a(), PAPER_B, PAPER_C[[0]], DT)
    for ki in (PAPER_KI, -PAPER_KI):
        K_ext = np.r_[-ki, PAPER_KP][None, :]
        assert np.max(np.abs(np.linalg.eigvals(F - G @ K_ext))) > 1.5


def _closed_loop(ctl, A, B, C, K, steps, reference, noise=0.0, seed=0, y0=(14.0, 80.0)):
    rng = np.random.default_rng(seed)
    x = np.zeros(A.shape[0])
    ys, us = [], []
    for k in range(steps):
        e = noise * rng.standard_normal(C.shape[0])
        y = C @ x + e + np.asarray(y0)
        u = ctl.step(y, reference(k))
        x = A @ x + B @ (u - ctl.u_offset) + K @ e
        ys.append(y)
        us.append(u)
    return np.array(ys), np.array(us)


@pytest.fixture(scope="module")
def paper_design():
    return design_lqg(_paper_a(), PAPER_B, PAPER_C, DT, K=PAPER_K, **PAPER_WEIGHTS)


def test_paper_flow_step_14_to_17(paper_design):
    """LQG paper section 5: flow reference 14 -> 17 L/min. On the model the step settles well inside 0.3 s
    (the rig: below 100 ms), with zero steady-state error from the integral action."""
    ctl = LQGController(paper_design, u_min=-5.0, u_max=5.0, y_offset=[14.0, 80.0])
    ys, us = _closed_loop(ctl, _paper_a(), PAPER_B, PAPER_C, PAPER_K, 400, lambda k: 14.0 if k < 100 else 17.0)
    q = ys[:, 0]
    assert np.all(np.abs(q[:100] - 14.0) < 1e-9)
    assert np.all(np.abs(q[130:] - 17.0) < 0.15)  # within 5 % of the 3 L/min step 0.3 s after it
    assert abs(q[-1] - 17.0) < 0.02
    assert np.all(us <= 5.0) and np.all(us >= -5.0)


def test_anti_windup_limits_overshoot(paper_design):
    """Tight limits: integrating through saturation (no anti-windup) overshoots far more."""
    ref = lambda k: 14.0 if k < 20 else 17.0  # noqa: E731
    over = {}
    for aw in (True, False):
        ctl = LQGController(paper_design, u_min=-1.5, u_max=1.5, y_offset=[14.0, 80.0], anti_windup=aw)
        ys, us = _closed_loop(ctl, _paper_a(), PAPER_B, PAPER_C, PAPER_K, 300, ref)
        assert np.max(np.abs(us)) <= 1.5 + 1e-12
        over[aw] = np.max(ys[:, 0]) - 17.0
    assert over[True] < 0.5 * over[False]


def test_reset_makes_runs_repeatable(paper_design):
    ctl = LQGController(paper_design, u_min=-5.0, u_max=5.0, y_offset=[14.0, 80.0])
    ref = lambda k: 15.0  # noqa: E731
    first = _closed_loop(ctl, _paper_a(), PAPER_B, PAPER_C, PAPER_K, 50, ref, noise=0.1)
    ctl.reset()
    second = _closed_loop(ctl, _paper_a(), PAPER_B, PAPER_C, PAPER_K, 50, ref, noise=0.1)
    np.testing.assert_array_equal(first[1], second[1])


def test_design_needs_an_estimator_gain():
    with pytest.raises(ValueError, match="innovations gain"):
        design_lqg([[0.9]], [[0.1]], [[1.0]], DT, w_integral=1.0, r=1.0)
