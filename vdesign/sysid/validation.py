"""Validate identified discrete state-space models on data.

Simulation (output error, the model driven by the input only), one-step prediction (the innovations
predictor, which also uses past outputs), the FIT percentage, and the residual tests of Ljung, *System
Identification: Theory for the User*, 2nd ed., section 16.6: whiteness of the residuals and independence of
residuals and past inputs, drawn with the 99 % bounds ``+-2.58/sqrt(N)`` that the LQG paper uses for its
Figure 10.

The model convention throughout is the innovations form of the LQG paper (eqs 1-2)::

    x[k+1] = A x[k] + B u[k] + K e[k]
    y[k]   = C x[k] + D u[k] + e[k]

with ``u`` (N x nu) and ``y`` (N x ny) arrays, one row per sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "simulate",
    "predict",
    "estimate_initial_state",
    "fit_percent",
    "ResidualTest",
    "residual_test",
    "autocorrelation",
    "cross_correlation",
]

Z99 = 2.5758293035489  # two-sided 99 % quantile of the standard normal distribution


def _2d(a: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(a, dtype=float)
    return arr[:, None] if arr.ndim == 1 else arr


def _free_response_matrix(A: NDArray, C: NDArray, n_samples: int) -> NDArray[np.float64]:
    """Stack ``C A^k`` for k = 0..N-1 into an (N*ny x n) matrix."""
    n = A.shape[0]
    ny = C.shape[0]
    out = np.empty((n_samples, ny, n))
    ca = C.copy()
    for k in range(n_samples):
        out[k] = ca
        ca = ca @ A
    return out.reshape(n_samples * ny, n)


def simulate(
    A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike, u: ArrayLike, x0: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Simulate ``x[k+1] = A x + B u, y = C x + D u`` (no noise).

    Parameters
    ----------
    A, B, C, D : array_like
        Discrete state-space matrices, shapes (n, n), (n, nu), (ny, n), (ny, nu).
    u : array_like, shape (N, nu) or (N,)
        Input sequence.
    x0 : array_like, shape (n,), optional
        Initial state (zero by default).

    Returns
    -------
    ndarray, shape (N, ny)
        Simulated outputs. An unstable model may overflow; non-finite values are returned, not warned about.

    Examples
    --------
    >>> simulate([[0.5]], [[1.0]], [[1.0]], [[0.0]], [1.0, 1.0, 1.0]).ravel().tolist()
    [0.0, 1.0, 1.5]
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.atleast_2d(np.asarray(B, dtype=float))
    C = np.atleast_2d(np.asarray(C, dtype=float))
    D = np.atleast_2d(np.asarray(D, dtype=float))
    u = _2d(u)
    n = A.shape[0]
    x = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float).reshape(n)
    xs = np.empty((u.shape[0], n))
    bu = u @ B.T
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(u.shape[0]):
            xs[k] = x
            x = A @ x + bu[k]
        return xs @ C.T + u @ D.T


def predict(
    A: ArrayLike,
    B: ArrayLike,
    C: ArrayLike,
    D: ArrayLike,
    K: ArrayLike,
    u: ArrayLike,
    y: ArrayLike,
    x0: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """One-step-ahead prediction ``y_hat[k | k-1]`` of the innovations model.

    Parameters
    ----------
    A, B, C, D : array_like
        State-space matrices.
    K : array_like, shape (n, ny)
        Innovations (steady-state Kalman predictor) gain.
    u : array_like, shape (N, nu)
        Inputs.
    y : array_like, shape (N, ny)
        Measured outputs.
    x0 : array_like, shape (n,), optional
        Initial state estimate (zero by default; the predictor forgets it at the rate of ``eig(A - K C)``).

    Returns
    -------
    ndarray, shape (N, ny)
        Predicted outputs; ``y - y_hat`` are the model's residuals (innovations).

    Notes
    -----
    ``x_hat[k+1] = A x_hat + B u + K (y - C x_hat - D u)``, ``y_hat = C x_hat + D u`` (LQG paper eqs 1-2
    solved for ``e``).

    Examples
    --------
    >>> predict([[0.5]], [[1.0]], [[1.0]], [[0.0]], [[0.5]], [0, 0, 0], [1.0, 0.0, 0.0]).ravel().tolist()
    [0.0, 0.5, 0.0]
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.atleast_2d(np.asarray(B, dtype=float))
    C = np.atleast_2d(np.asarray(C, dtype=float))
    D = np.atleast_2d(np.asarray(D, dtype=float))
    K = np.atleast_2d(np.asarray(K, dtype=float))
    u = _2d(u)
    y = _2d(y)
    n = A.shape[0]
    x = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float).reshape(n)
    yhat = np.empty_like(y)
    du = u @ D.T
    bu = u @ B.T
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(y.shape[0]):
            yhat[k] = C @ x + du[k]
            x = A @ x + bu[k] + K @ (y[k] - yhat[k])
    return yhat


def estimate_initial_state(
    A: ArrayLike, B: ArrayLike, C: ArrayLike, D: ArrayLike, u: ArrayLike, y: ArrayLike
) -> NDArray[np.float64]:
    """Least-squares initial state for a simulation comparison.

    Parameters
    ----------
    A, B, C, D : array_like
        State-space matrices.
    u : array_like, shape (N, nu)
        Inputs.
    y : array_like, shape (N, ny)
        Measured outputs.

    Returns
    -------
    ndarray, shape (n,)
        ``x0`` minimising ``|| y - simulate(..., x0) ||``: the output is linear in ``x0`` through the stacked
        ``C A^k`` (as MATLAB's ``compare`` does by default). For a model with poles outside the unit circle the
        regression is still solved but the result means little.

    Examples
    --------
    >>> u = np.zeros(20); y = 2.0 * 0.5 ** np.arange(20)
    >>> round(float(estimate_initial_state([[0.5]], [[1.0]], [[1.0]], [[0.0]], u, y)[0]), 9)
    2.0
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    C = np.atleast_2d(np.asarray(C, dtype=float))
    y = _2d(y)
    y0 = simulate(A, B, C, D, u)
    with np.errstate(over="ignore", invalid="ignore"):
        obs = _free_response_matrix(A, C, y.shape[0])
        if not (np.all(np.isfinite(obs)) and np.all(np.isfinite(y0))):
            return np.zeros(A.shape[0])
        x0, *_ = np.linalg.lstsq(obs, (y - y0).reshape(-1), rcond=None)
    return np.asarray(x0, dtype=np.float64)


def fit_percent(y: ArrayLike, y_hat: ArrayLike) -> NDArray[np.float64]:
    """Normalised root-mean-square FIT per output, in percent.

    Parameters
    ----------
    y : array_like, shape (N, ny)
        Measured outputs.
    y_hat : array_like, shape (N, ny)
        Simulated or predicted outputs.

    Returns
    -------
    ndarray, shape (ny,)
        ``100 (1 - ||y - y_hat|| / ||y - mean(y)||)`` [%]: 100 is a perfect fit, 0 is no better than the
        mean, negative is worse. Non-finite predictions give ``-inf``.

    Examples
    --------
    >>> fit_percent([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 2.0, 3.0]).tolist()
    [100.0]
    >>> fit_percent([0.0, 1.0, 2.0, 3.0], [1.5, 1.5, 1.5, 1.5]).tolist()
    [0.0]
    """
    y = _2d(y)
    y_hat = _2d(y_hat)
    if y.shape != y_hat.shape:
        raise ValueError(f"y has shape {y.shape} but y_hat has {y_hat.shape}")
    out = np.empty(y.shape[1])
    for j in range(y.shape[1]):
        if not np.all(np.isfinite(y_hat[:, j])):
            out[j] = -np.inf
            continue
        den = np.linalg.norm(y[:, j] - y[:, j].mean())
        num = np.linalg.norm(y[:, j] - y_hat[:, j])
        with np.errstate(over="ignore"):
            out[j] = 100.0 * (1.0 - num / den) if den > 0 else (100.0 if num == 0 else -np.inf)
    return out


def autocorrelation(e: ArrayLike, max_lag: int) -> NDArray[np.float64]:
    """Normalised sample autocorrelation ``r(tau) = R(tau)/R(0)``, tau = 0..max_lag.

    Parameters
    ----------
    e : array_like, shape (N,)
        Signal (its mean is removed).
    max_lag : int
        Largest lag [samples].

    Returns
    -------
    ndarray, shape (max_lag + 1,)
        ``r[0] == 1``; biased estimator ``R(tau) = sum_t e(t) e(t+tau) / N``.

    Examples
    --------
    >>> autocorrelation([1.0, -1.0, 1.0, -1.0], 1).round(3).tolist()
    [1.0, -0.75]
    """
    x = np.asarray(e, dtype=float).ravel()
    x = x - x.mean()
    n = x.size
    r0 = float(x @ x)
    if r0 == 0:
        return np.r_[1.0, np.zeros(max_lag)]
    return np.array([float(x[: n - tau] @ x[tau:]) / r0 for tau in range(max_lag + 1)])


def cross_correlation(e: ArrayLike, u: ArrayLike, max_lag: int) -> NDArray[np.float64]:
    """Normalised sample cross-correlation of residual and input, lags -max_lag..max_lag.

    Parameters
    ----------
    e : array_like, shape (N,)
        Residual.
    u : array_like, shape (N,)
        Input.
    max_lag : int
        Largest lag [samples].

    Returns
    -------
    ndarray, shape (2 max_lag + 1,)
        ``r_eu(tau) = sum_t e(t + tau) u(t) / sqrt(sum e^2 sum u^2)`` (means removed). Positive lags: the
        residual after the input (what a model error shows); negative lags: before it (feedback).

    Examples
    --------
    A residual that repeats the input one sample later correlates at lag +1 only:

    >>> u = np.random.default_rng(0).standard_normal(1000); e = np.r_[0.0, u[:-1]]
    >>> (cross_correlation(e, u, 1).round(1) + 0.0).tolist()
    [0.0, 0.0, 1.0]
    """
    ev = np.asarray(e, dtype=float).ravel()
    uv = np.asarray(u, dtype=float).ravel()
    ev = ev - ev.mean()
    uv = uv - uv.mean()
    n = ev.size
    den = np.sqrt(float(ev @ ev) * float(uv @ uv))
    out = np.zeros(2 * max_lag + 1)
    if den == 0:
        return out
    for i, tau in enumerate(range(-max_lag, max_lag + 1)):
        if tau >= 0:
            out[i] = float(ev[tau:] @ uv[: n - tau]) / den
        else:
            out[i] = float(ev[: n + tau] @ uv[-tau:]) / den
    return out


@dataclass(frozen=True)
class ResidualTest:
    """Result of the residual whiteness and input-independence tests.

    Attributes
    ----------
    lags : ndarray, shape (max_lag + 1,)
        Lags of the autocorrelation [samples].
    cross_lags : ndarray, shape (2 max_lag + 1,)
        Lags of the cross-correlation [samples].
    autocorr : ndarray, shape (ny, max_lag + 1)
        Normalised residual autocorrelation per output.
    crosscorr : ndarray, shape (ny, nu, 2 max_lag + 1)
        Normalised residual-input cross-correlation per output and input.
    bound : float
        Per-lag confidence bound ``z / sqrt(N)`` (``2.58 / sqrt(N)`` at 99 %).
    whiteness_stat, whiteness_limit : ndarray, shape (ny,)
        Ljung-Box statistic per output and its chi-square limit.
    independence_stat, independence_limit : ndarray, shape (ny, nu)
        Ljung's cross-correlation statistic per output/input pair and its limit.
    white : ndarray of bool, shape (ny,)
        Residual of each output passes the whiteness test.
    independent : ndarray of bool, shape (ny, nu)
        Residual of each output is uncorrelated with each input.
    output_names, input_names : tuple of str
    confidence : float
        Confidence level of every test [-].
    """

    lags: NDArray[np.int64]
    cross_lags: NDArray[np.int64]
    autocorr: NDArray[np.float64]
    crosscorr: NDArray[np.float64]
    bound: float
    whiteness_stat: NDArray[np.float64]
    whiteness_limit: float
    independence_stat: NDArray[np.float64]
    independence_limit: float
    white: NDArray[np.bool_]
    independent: NDArray[np.bool_]
    output_names: tuple[str, ...]
    input_names: tuple[str, ...]
    confidence: float

    @property
    def passed(self) -> bool:
        """Every output's residual is white and independent of every input."""
        return bool(np.all(self.white) and np.all(self.independent))

    @property
    def n_outside_auto(self) -> NDArray[np.int64]:
        """Per output, how many autocorrelation lags >= 1 lie outside the per-lag bound."""
        return np.sum(np.abs(self.autocorr[:, 1:]) > self.bound, axis=1)

    def to_frame(self):  # -> pandas.DataFrame
        """Correlations in long form: one row per (test, output, input, lag).

        Columns ``test`` ('auto' | 'cross'), ``output``, ``input`` ('' for auto), ``lag``, ``correlation``,
        ``bound``, ``outside`` (bool).
        """
        import pandas as pd

        rows = []
        for i, yn in enumerate(self.output_names):
            for lag, r in zip(self.lags, self.autocorr[i], strict=True):
                rows.append(("auto", yn, "", int(lag), float(r)))
            for j, un in enumerate(self.input_names):
                for lag, r in zip(self.cross_lags, self.crosscorr[i, j], strict=True):
                    rows.append(("cross", yn, un, int(lag), float(r)))
        frame = pd.DataFrame(rows, columns=["test", "output", "input", "lag", "correlation"])
        frame["bound"] = self.bound
        frame["outside"] = (frame["correlation"].abs() > self.bound) & ~(
            (frame["test"] == "auto") & (frame["lag"] == 0)
        )
        return frame


def residual_test(
    residuals: ArrayLike,
    u: ArrayLike,
    *,
    max_lag: int = 25,
    confidence: float = 0.99,
    output_names: tuple[str, ...] | None = None,
    input_names: tuple[str, ...] | None = None,
) -> ResidualTest:
    """Whiteness of residuals and their independence from the inputs.

    Parameters
    ----------
    residuals : array_like, shape (N, ny)
        Prediction errors ``y - y_hat`` (from :func:`predict`, not from :func:`simulate`: only the innovations
        of a correct model are white).
    u : array_like, shape (N, nu)
        Inputs.
    max_lag : int
        Largest lag M tested [samples].
    confidence : float
        Confidence level of each test [-]; 0.99 gives the LQG paper's bounds ``+-2.58/sqrt(N)``.
    output_names, input_names : tuple of str, optional
        Names for the frame.

    Returns
    -------
    ResidualTest

    Notes
    -----
    Each lag's normalised correlation is asymptotically ``N(0, 1/N)`` for a white residual independent of the
    input, which gives the per-lag bound ``z/sqrt(N)``. Checking M lags one by one at 99 % rejects a white
    residual with probability ``1 - 0.99**M`` (22 % for M = 25), so the pass/fail decision uses the joint
    statistics instead, each at ``confidence``:

    - whiteness: Ljung-Box ``Q = N (N + 2) sum_{tau=1..M} r(tau)^2 / (N - tau)``, chi-square with M degrees of
      freedom (Ljung 2nd ed. eq 16.54 with the small-sample correction);
    - independence: ``N r^T R_u^{-1} r / (var e)`` with ``r`` the residual/input covariances at lags -M..M and
      ``R_u`` the covariance of the lagged inputs, chi-square with 2M + 1 degrees of freedom (Ljung eq 16.57);
      it stays exact for coloured inputs, where the per-lag bounds are only indicative.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> res = residual_test(rng.standard_normal(2000), rng.standard_normal(2000))
    >>> res.passed, round(float(res.bound), 4)
    (True, 0.0576)
    """
    from scipy import stats  # ~0.3 s to import: only when testing

    e = _2d(residuals)
    uu = _2d(u)
    n, ny = e.shape
    nu = uu.shape[1]
    if uu.shape[0] != n:
        raise ValueError(f"residuals have {n} samples but inputs have {uu.shape[0]}")
    if n <= 2 * max_lag + 2:
        raise ValueError(f"{n} samples are too few for {max_lag} lags")
    z = float(stats.norm.ppf(0.5 + confidence / 2.0))
    lags = np.arange(max_lag + 1)
    cross_lags = np.arange(-max_lag, max_lag + 1)
    auto = np.array([autocorrelation(e[:, i], max_lag) for i in range(ny)])
    cross = np.array([[cross_correlation(e[:, i], uu[:, j], max_lag) for j in range(nu)] for i in range(ny)])
    q = n * (n + 2) * np.sum(auto[:, 1:] ** 2 / (n - lags[1:]), axis=1)
    q_lim = float(stats.chi2.ppf(confidence, max_lag))
    # Ljung's independence statistic on the overlapping window t = M..N-M-1.
    ec = e - e.mean(axis=0)
    uc = uu - uu.mean(axis=0)
    t = np.arange(max_lag, n - max_lag)
    s_stat = np.empty((ny, nu))
    for j in range(nu):
        phi = np.stack([uc[t - tau, j] for tau in cross_lags], axis=1)  # u(t - tau): e(t) after u by tau
        ru = phi.T @ phi / t.size
        for i in range(ny):
            r = phi.T @ ec[t, i] / t.size
            var_e = float(ec[t, i] @ ec[t, i]) / t.size
            if var_e == 0:
                s_stat[i, j] = 0.0
                continue
            sol = np.linalg.lstsq(ru, r, rcond=None)[0]
            s_stat[i, j] = t.size * float(r @ sol) / var_e
    s_lim = float(stats.chi2.ppf(confidence, cross_lags.size))
    return ResidualTest(
        lags=lags,
        cross_lags=cross_lags,
        autocorr=auto,
        crosscorr=cross,
        bound=float(z / np.sqrt(n)),
        whiteness_stat=q,
        whiteness_limit=q_lim,
        independence_stat=s_stat,
        independence_limit=s_lim,
        white=q <= q_lim,
        independent=s_stat <= s_lim,
        output_names=tuple(output_names) if output_names else tuple(f"y{i}" for i in range(ny)),
        input_names=tuple(input_names) if input_names else tuple(f"u{j}" for j in range(nu)),
        confidence=confidence,
    )
