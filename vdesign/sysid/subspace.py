"""Black-box subspace identification of a discrete innovations state-space model.

The model is the LQG paper's eqs 1-2 (its ``F, G`` are ``A, B`` here)::

    x[k+1] = A x[k] + B u[k] + K e[k]
    y[k]   = C x[k] + D u[k] + e[k],      e white, covariance Re

for any number of inputs and outputs, from open-loop data. The LQG paper identified its pump with MATLAB's
``n4sid``; this module is a numpy/scipy implementation of the same family of methods (Van Overschee & De Moor,
*Subspace Identification for Linear Systems*, 1996; Verhaegen's PO-MOESP; Larimore's CVA), written here rather
than taken from PyPI: ``nfoursid`` (the maintained candidate) has one weighting, no order selection, no
innovations gain (only residual covariances) and a pandas-frame API, and ``sippy-unipi`` is a large,
lightly tested port; neither is a dependency of vdesign.

Algorithm (one SVD serves every order):

1. centre and scale each signal to unit variance (the LQG paper's flow and pressure differ by orders of
   magnitude; scaling keeps the weighting from favouring one output), and split off the last
   ``validation_fraction`` of the samples for validation;
2. block Hankel matrices of past ``Wp = [Up; Yp]`` and future ``Uf, Yf`` data with ``i`` block rows each,
   every row centred on its own mean; oblique projection ``Ob = Yf /_Uf Wp`` by least squares of ``Yf`` on
   ``[Wp; Uf]``. Centring the signals by their segment means is not enough: the model's steady state
   ``G(1) mean(u)`` differs from ``mean(y)`` by the transient and the noise, and that constant offset is
   perfectly predictable from the past, so CVA's scale-free weighting sees it as a mode at ``z = 1`` with
   canonical correlation ~1 however small it is. Centring each Hankel row projects the constant out of every
   data matrix (the same as a constant input row in ``Uf``); the offset is then estimated explicitly in step 4;
3. SVD of the weighted projection ``W1 Ob W2`` (CVA: ``W1 = (Yf Pi_Uf^perp Yf^T)^(-1/2)``,
   ``W2 = Pi_Uf^perp``; MOESP: ``W1 = I``; N4SID: ``W1 = W2 = I``). Its singular values, reported for the
   order choice, are for CVA the canonical correlations between future outputs and past data (0..1);
4. for order n: extended observability ``Gamma = W1^-1 U_n S_n^(1/2)``; ``C`` = first block row,
   ``A`` from the shift invariance of ``Gamma``; ``B``, ``D``, the initial state and a constant output offset
   ``c`` by linear least squares of the simulated output on the data (unbiased for open-loop data whatever
   the noise colour). ``c`` moves into ``y_offset``, so the model itself has no constant;
5. Kalman state sequence ``X = S_n^(-1/2) U_n^T W1 Ob``; residuals ``w = x[k+1] - A x - B u``,
   ``v = y - C x - D u`` give the noise covariances ``Q, S, R``; the steady-state Kalman predictor gain
   ``K = (A P C^T + S)(C P C^T + R)^-1`` from the filter Riccati equation (scipy ``solve_discrete_are``), and
   ``Re = C P C^T + R``. For data that do come from an innovations model the states are the Kalman states,
   ``P`` is ~0 and ``K = S R^-1`` (the fallback if the Riccati equation has no stabilising solution).
   The states come from a finite past window, so ``K`` is only asymptotically unbiased as the horizon grows:
   for output-error data (``K = 0``) with slow poles it comes out small but nonzero. A prediction-error
   refinement of ``K`` with ``A, B, C, D`` fixed would remove that bias; it is not done here.

Order choice (``order="auto"``): Schwarz's Bayesian information criterion of the one-step prediction errors
(the innovations) on the validation segment (on the estimation data when ``validation_fraction = 0``),

    BIC(n) = N log det(Sigma_e(n)) + p(n) log N,    p(n) = n (nu + 2 ny) + ny nu [D] + ny [offset],

``p(n)`` the free parameters of an innovations model of order n (``A, B, C, K`` up to a change of basis:
n^2 + n nu + 2 n ny - n^2) plus ``D`` when estimated and the offset (Ljung, *System Identification*, 2nd ed.,
1999, sec. 16.4; Bauer, "Order estimation for subspace methods", Automatica 37, 2001, for its consistency
with subspace estimates). Scored out of sample, an order above the true one cannot buy a lower criterion
by absorbing the estimation bias of a subspace (not maximum-likelihood) model, which on low-noise data it
does in-sample. Parsimony on ties: the smallest order whose BIC is within 2 of the minimum (a
difference below 2 is "not worth more than a bare mention", Kass & Raftery, JASA 90, 1995). An order whose
``A`` has a pole on or outside the unit circle is not a candidate unless ``integrating=True`` (a plant that
integrates, such as position from flow): a stable plant identified with a pole at ``|z| >= 1`` is fitting
an offset or a drift, not its dynamics. The validation FIT per order (simulation and one-step prediction) is
reported beside the criterion, as the evidence the LQG paper's figures 8-9 show; the *gap order* (largest ratio
``s_n / s_(n+1)`` of consecutive singular values) is reported too.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from vdesign.errors import VdesignError
from vdesign.sysid.data import DataError, check_io_arrays, default_horizon
from vdesign.sysid.validation import estimate_initial_state, fit_percent, predict, simulate

__all__ = ["SubspaceResult", "identify_subspace", "Weighting"]

Weighting = Literal["cva", "moesp", "n4sid"]

# Prediction errors below 1 ppm of an output's rms (the signals are scaled to unit variance) are not resolved:
# on noise-free data the innovations of every order >= the true one are rounding error, which must not pick
# the order. Without the floor, BIC would rank those orders by the size of their rounding.
_RESOLUTION = 1e-6
_BIC_TIE = 2.0  # orders within this BIC of the best are ties, broken towards the smaller (Kass & Raftery 1995)


@dataclass(frozen=True)
class SubspaceResult:
    """An identified innovations model and the order-selection evidence behind it.

    Attributes
    ----------
    A, B, C, D, K : ndarray
        Model matrices in physical units of the deviations ``u - u_offset``, ``y - y_offset``; shapes (n, n),
        (n, nu), (ny, n), (ny, nu), (n, ny).
    dt : float
        Sample time [s].
    order : int
        Chosen order n.
    singular_values : ndarray
        Singular values of the weighted projection, largest first (all ``i * ny`` of them).
    fit_pct : ndarray, shape (max_order, ny)
        Validation FIT [%] of the *simulated* output (input only, least-squares initial state) for orders
        ``1..max_order``; ``-inf`` where the model is unstable and the simulation diverges.
    fit_pred_pct : ndarray, shape (max_order, ny)
        Validation FIT [%] of the one-step *prediction* (same least-squares initial state).
    bic : ndarray, shape (max_order,)
        Bayesian information criterion of each order's innovations on the validation data [-].
    spectral_radius : ndarray, shape (max_order,)
        Largest pole magnitude ``max |eig(A)|`` of each order [-].
    noise_covariance : ndarray, shape (ny, ny)
        Innovations covariance ``Re = E[e e^T]`` in output units squared.
    u_offset, y_offset : ndarray
        Operating point: the input mean of the estimation data, and the output mean plus the constant offset
        estimated with the model (so that ``y - y_offset`` has no constant the model cannot produce).
    gap_order : int
        Order with the largest singular-value gap.
    weighting : str
        ``"cva"``, ``"moesp"`` or ``"n4sid"``.
    integrating : bool
        Whether orders with poles on or outside the unit circle were candidates.
    horizon : int
        Hankel block rows ``i`` (past = future).
    n_estimation, n_validation : int
        Samples used to estimate and to validate.
    input_names, output_names : tuple of str
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    K: NDArray[np.float64]
    dt: float
    order: int
    singular_values: NDArray[np.float64]
    fit_pct: NDArray[np.float64]
    fit_pred_pct: NDArray[np.float64]
    bic: NDArray[np.float64]
    spectral_radius: NDArray[np.float64]
    noise_covariance: NDArray[np.float64]
    u_offset: NDArray[np.float64]
    y_offset: NDArray[np.float64]
    gap_order: int
    weighting: str
    integrating: bool
    horizon: int
    n_estimation: int
    n_validation: int
    input_names: tuple[str, ...] = field(default=())
    output_names: tuple[str, ...] = field(default=())

    @property
    def max_order(self) -> int:
        """Largest order estimated."""
        return int(self.fit_pct.shape[0])

    @property
    def poles(self) -> NDArray[np.complex128]:
        """Eigenvalues of ``A`` (discrete poles)."""
        return np.linalg.eigvals(self.A).astype(complex)

    def simulate(self, u: ArrayLike, x0: ArrayLike | None = None) -> NDArray[np.float64]:
        """Simulated outputs (with offsets) for inputs ``u`` (N x nu) in physical units."""
        u2 = np.atleast_2d(np.asarray(u, dtype=float).T).T
        return simulate(self.A, self.B, self.C, self.D, u2 - self.u_offset, x0) + self.y_offset

    def predict(self, u: ArrayLike, y: ArrayLike, x0: ArrayLike | None = None) -> NDArray[np.float64]:
        """One-step predicted outputs (with offsets) given measured ``u`` and ``y``."""
        u2 = np.atleast_2d(np.asarray(u, dtype=float).T).T
        y2 = np.atleast_2d(np.asarray(y, dtype=float).T).T
        yh = predict(self.A, self.B, self.C, self.D, self.K, u2 - self.u_offset, y2 - self.y_offset, x0)
        return yh + self.y_offset

    def frequency_response(self, frequency_Hz: ArrayLike) -> NDArray[np.complex128]:  # noqa: N803
        """Input-to-output frequency response ``C (zI - A)^-1 B + D`` at ``z = exp(j 2 pi f dt)``.

        Returns an array of shape (nf, ny, nu).
        """
        from vdesign.control.loop import frequency_response

        return frequency_response(self.A, self.B, self.C, self.D, self.dt, frequency_Hz)

    def to_frame(self):  # -> pandas.DataFrame
        """One row per candidate order: singular value, validation FITs, chosen flag.

        Columns: ``order``, ``singular_value``, ``fit_sim_<output>_pct``, ``fit_pred_<output>_pct``,
        ``bic``, ``spectral_radius``, ``gap_order`` (bool), ``chosen`` (bool).
        """
        import pandas as pd

        orders = np.arange(1, self.max_order + 1)
        data: dict[str, Any] = {"order": orders, "singular_value": self.singular_values[: self.max_order]}
        for j, name in enumerate(self.output_names):
            data[f"fit_sim_{name}_pct"] = self.fit_pct[:, j]
        for j, name in enumerate(self.output_names):
            data[f"fit_pred_{name}_pct"] = self.fit_pred_pct[:, j]
        data["bic"] = self.bic
        data["spectral_radius"] = self.spectral_radius
        data["gap_order"] = orders == self.gap_order
        data["chosen"] = orders == self.order
        return pd.DataFrame(data)

    def to_dict(self) -> dict[str, Any]:
        """Plain lists and numbers for a TOML/JSON model file (``model.toml``): matrices, sample time, order,
        offsets, innovations covariance and signal names."""
        return {
            "order": self.order,
            "sample_time": self.dt,
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "C": self.C.tolist(),
            "D": self.D.tolist(),
            "K": self.K.tolist(),
            "noise_covariance": self.noise_covariance.tolist(),
            "u_offset": self.u_offset.tolist(),
            "y_offset": self.y_offset.tolist(),
            "inputs": list(self.input_names),
            "outputs": list(self.output_names),
            "weighting": self.weighting,
            "horizon": self.horizon,
        }


# ------------------------------------------------------------------------------------------------ internals
def _block_hankel(s: NDArray, rows: int, cols: int) -> NDArray[np.float64]:
    """Block Hankel matrix with ``rows`` block rows of the (N x m) signal ``s``: block (r, c) = s[r + c]."""
    m = s.shape[1]
    out = np.empty((rows * m, cols))
    for r in range(rows):
        out[r * m : (r + 1) * m] = s[r : r + cols].T
    return out


def _perp(M: NDArray, Z: NDArray) -> NDArray[np.float64]:
    """``M Pi_Z^perp``: remove from the rows of M their projection on the row space of Z."""
    coef, *_ = np.linalg.lstsq(Z.T, M.T, rcond=None)
    return M - (Z.T @ coef).T


def _inv_sqrt_psd(M: NDArray, rel_floor: float = 1e-10) -> tuple[NDArray, NDArray]:
    """``M^(-1/2)`` and ``M^(1/2)`` of a symmetric PSD matrix, eigenvalues floored at ``rel_floor * max``."""
    w, V = np.linalg.eigh((M + M.T) / 2.0)
    w = np.maximum(w, rel_floor * max(float(w.max()), 1e-300))
    return (V / np.sqrt(w)) @ V.T, (V * np.sqrt(w)) @ V.T


@dataclass(frozen=True)
class _Projection:
    U: NDArray  # left singular vectors of the weighted projection
    s: NDArray  # singular values (normalised by sqrt(j))
    W1: NDArray
    W1_inv: NDArray
    Ob: NDArray  # oblique projection, (i ny x j)
    horizon: int


def _projection(u: NDArray, y: NDArray, i: int, weighting: str) -> _Projection:
    nu, ny = u.shape[1], y.shape[1]
    j = u.shape[0] - 2 * i + 1
    Uh = _block_hankel(u, 2 * i, j)
    Yh = _block_hankel(y, 2 * i, j)
    # every row on its own mean: a constant output offset would otherwise be a perfectly predictable "mode"
    Uh -= Uh.mean(axis=1, keepdims=True)
    Yh -= Yh.mean(axis=1, keepdims=True)
    Up, Uf = Uh[: i * nu], Uh[i * nu :]
    Yp, Yf = Yh[: i * ny], Yh[i * ny :]
    Wp = np.vstack([Up, Yp])
    Z = np.vstack([Wp, Uf])
    theta, *_ = np.linalg.lstsq(Z.T, Yf.T, rcond=None)
    Lw = theta[: Wp.shape[0]].T
    Ob = Lw @ Wp
    if weighting == "n4sid":
        M = Ob
        W1 = W1_inv = np.eye(i * ny)
    else:
        M = _perp(Ob, Uf)
        if weighting == "cva":
            Yf_perp = _perp(Yf, Uf)
            W1, W1_inv = _inv_sqrt_psd(Yf_perp @ Yf_perp.T / j)
            M = W1 @ M
        else:
            W1 = W1_inv = np.eye(i * ny)
    Usvd, s, _ = np.linalg.svd(M / np.sqrt(j), full_matrices=False)
    return _Projection(U=Usvd, s=s, W1=W1, W1_inv=W1_inv, Ob=Ob, horizon=i)


def _fit_bd(
    A: NDArray, C: NDArray, u: NDArray, y: NDArray, feedthrough: bool
) -> tuple[NDArray, NDArray, NDArray] | None:
    """Least-squares ``B``, ``D``, constant output offset ``c`` (and initial state) of the simulated output,
    given ``A`` and ``C``.

    Returns None when ``A`` is so unstable that the regressors overflow.
    """
    n, ny, nu, N = A.shape[0], C.shape[0], u.shape[1], u.shape[0]
    n_b = n * nu
    phi = np.zeros((n, n_b))  # d x_k / d vec(B), column-major vec
    obs = C.copy()  # C A^k
    blocks = np.empty((N, ny, n_b + n))
    drive = np.einsum("km,ij->kimj", u, np.eye(n)).reshape(N, n, n_b)  # kron(u_k^T, I_n)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(N):
            blocks[k, :, :n_b] = C @ phi
            blocks[k, :, n_b:] = obs
            phi = A @ phi + drive[k]
            obs = obs @ A
    reg = blocks.reshape(N * ny, n_b + n)
    if feedthrough:
        reg_d = np.einsum("km,ij->kijm", u, np.eye(ny)).reshape(N * ny, ny * nu)
        # column (i, m) of D multiplies u_m for output i; vec order (i, m) row-major
        reg = np.hstack([reg, reg_d])
    reg = np.hstack([reg, np.tile(np.eye(ny), (N, 1))])  # the constant offset of each output
    if not np.all(np.isfinite(reg)):
        return None
    theta, *_ = np.linalg.lstsq(reg, y.reshape(-1), rcond=None)
    B = theta[:n_b].reshape(nu, n).T
    D = theta[n_b + n : n_b + n + ny * nu].reshape(ny, nu) if feedthrough else np.zeros((ny, nu))
    return B, D, theta[-ny:]


@dataclass(frozen=True)
class _Model:
    """One candidate order, in the scaled signals: the innovations model and its constant output offset."""

    A: NDArray
    B: NDArray
    C: NDArray
    D: NDArray
    K: NDArray
    Re: NDArray
    offset: NDArray


def _realise(proj: _Projection, n: int, u: NDArray, y: NDArray, feedthrough: bool) -> _Model:
    """Model of order n from the projection (scaled signals)."""
    ny, nu = y.shape[1], u.shape[1]
    i = proj.horizon
    Un = proj.U[:, :n]
    sn = proj.s[:n]
    gamma = proj.W1_inv @ Un * np.sqrt(sn)
    C = gamma[:ny]
    A, *_ = np.linalg.lstsq(gamma[:-ny], gamma[ny:], rcond=None)
    X = (Un.T @ proj.W1 @ proj.Ob) / np.sqrt(sn)[:, None]  # states at k = i .. i + j - 1
    j = X.shape[1]
    uk = u[i : i + j]
    yk = y[i : i + j]
    bd = _fit_bd(A, C, u, y, feedthrough) if np.max(np.abs(np.linalg.eigvals(A))) < 1.0 else None
    if bd is None:  # unstable A: regress B, D on the state sequence instead
        regs = np.vstack([X[:, :-1], uk[:-1].T])
        theta, *_ = np.linalg.lstsq(regs.T, X[:, 1:].T, rcond=None)
        B = theta[n:].T
        if feedthrough:
            th2, *_ = np.linalg.lstsq(uk, (yk.T - C @ X).T, rcond=None)
            D = th2.T
        else:
            D = np.zeros((ny, nu))
        offset = np.mean(yk.T - C @ X - D @ uk.T, axis=1)
    else:
        B, D, offset = bd
    w = X[:, 1:] - A @ X[:, :-1] - B @ uk[:-1].T
    v = yk[:-1].T - offset[:, None] - C @ X[:, :-1] - D @ uk[:-1].T
    m = w.shape[1]
    Q = w @ w.T / m
    S = w @ v.T / m
    R = v @ v.T / m
    try:
        P = sla.solve_discrete_are(A.T, C.T, Q, R, s=S)
        Re = C @ P @ C.T + R
        K = np.linalg.solve(Re.T, (A @ P @ C.T + S).T).T
        if not np.all(np.isfinite(K)) or np.max(np.abs(np.linalg.eigvals(A - K @ C))) >= 1.0:
            raise np.linalg.LinAlgError("no stabilising solution")
    except (np.linalg.LinAlgError, ValueError):
        K = np.linalg.solve(R.T, S.T).T
        Re = R
    return _Model(A, B, C, D, K, Re, offset)


def _validation_fits(model: _Model, u: NDArray, y: NDArray) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    m, y = model, y - model.offset
    x0 = estimate_initial_state(m.A, m.B, m.C, m.D, u, y)
    fit_sim = fit_percent(y, simulate(m.A, m.B, m.C, m.D, u, x0))
    fit_pred = fit_percent(y, predict(m.A, m.B, m.C, m.D, m.K, u, y, x0))
    return fit_sim, fit_pred


def _bic(model: _Model, u: NDArray, y: NDArray, feedthrough: bool) -> float:
    """Schwarz's criterion of the one-step prediction errors on ``u, y`` (module docstring); ``inf`` when the
    predictor diverges."""
    m, y = model, y - model.offset
    n, ny, nu, N = m.A.shape[0], y.shape[1], u.shape[1], y.shape[0]
    with np.errstate(over="ignore", invalid="ignore"):
        x0 = estimate_initial_state(m.A, m.B, m.C, m.D, u, y)
        e = y - predict(m.A, m.B, m.C, m.D, m.K, u, y, x0)
        sign, logdet = np.linalg.slogdet(e.T @ e / N + _RESOLUTION**2 * np.eye(ny))
    if not np.all(np.isfinite(e)) or sign <= 0:
        return float("inf")
    p = n * (nu + 2 * ny) + (ny * nu if feedthrough else 0) + ny
    return float(N * logdet + p * np.log(N))


# ----------------------------------------------------------------------------------------------- public API
def identify_subspace(
    u: ArrayLike,
    y: ArrayLike,
    dt: float,
    *,
    order: int | Literal["auto"] = "auto",
    max_order: int = 10,
    horizon: int | None = None,
    weighting: Weighting = "cva",
    feedthrough: bool = False,
    validation_fraction: float = 0.3,
    integrating: bool = False,
    input_names: Sequence[str] | None = None,
    output_names: Sequence[str] | None = None,
) -> SubspaceResult:
    """Identify ``x+ = A x + B u + K e, y = C x + D u + e`` from input/output data by a subspace method.

    Parameters
    ----------
    u : array_like, shape (N, nu) or (N,)
        Inputs (open loop, persistently exciting).
    y : array_like, shape (N, ny) or (N,)
        Outputs.
    dt : float
        Sample time [s].
    order : int or "auto"
        Model order, or ``"auto"`` for the rule in the module docstring.
    max_order : int
        Orders ``1..max_order`` are estimated and scored [-]; an explicit ``order`` must not exceed it.
    horizon : int, optional
        Hankel block rows ``i`` (past = future); :func:`~vdesign.sysid.data.default_horizon` by default.
    weighting : {"cva", "moesp", "n4sid"}
        Subspace weighting (CVA by default: scale-free singular values, the clearest gap).
    feedthrough : bool
        Estimate ``D``; ``False`` (default) fixes ``D = 0`` as for a pump whose output lags its command
        (the LQG paper's model has ``D = 0``).
    validation_fraction : float
        Trailing fraction of the samples kept out of the estimation to score the orders [-]; 0 scores on the
        estimation data (then the FIT always favours higher orders: give ``order`` explicitly).
    integrating : bool
        The plant integrates (or is otherwise not asymptotically stable): orders with poles on or outside the
        unit circle stay candidates of the automatic order choice. ``False`` (default) excludes them.
    input_names, output_names : sequence of str, optional
        Signal names for the result's frame.

    Returns
    -------
    SubspaceResult

    Raises
    ------
    DataError
        Bad data (NaN, constant input, mismatched lengths) or too few samples for ``max_order``.
    ValueError
        Inconsistent options.

    Examples
    --------
    A first-order system with noise, identified from 2000 samples:

    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(2000)
    >>> y = simulate([[0.9]], [[0.5]], [[1.0]], [[0.0]], u)[:, 0] + 0.05 * rng.standard_normal(2000)
    >>> res = identify_subspace(u, y, 0.01, max_order=4)
    >>> res.order, round(float(res.poles[0].real), 2)
    (1, 0.9)
    """
    if weighting not in ("cva", "moesp", "n4sid"):
        raise VdesignError(f"weighting must be 'cva', 'moesp' or 'n4sid', got {weighting!r}")
    if not 0.0 <= validation_fraction < 0.9:
        raise VdesignError(f"validation_fraction must be in [0, 0.9), got {validation_fraction}")
    if order != "auto":
        if not isinstance(order, int | np.integer) or order < 1:
            raise VdesignError(f"order must be a positive integer or 'auto', got {order!r}")
        max_order = max(max_order, int(order))
    if not dt > 0:
        raise DataError(f"sample time must be positive, got {dt}")
    u2, y2 = check_io_arrays(u, y, input_names=input_names, output_names=output_names)
    nu, ny = u2.shape[1], y2.shape[1]
    i = default_horizon(max_order, ny) if horizon is None else int(horizon)
    if i * ny <= max_order:
        raise DataError(f"horizon {i} with {ny} output(s) gives only {i * ny} rows for order {max_order}")
    n_total = u2.shape[0]
    n_val = int(round(validation_fraction * n_total))
    n_est = n_total - n_val
    check_io_arrays(
        u2[:n_est],
        y2[:n_est],
        order=max_order,
        horizon=i,
        input_names=input_names,
        output_names=output_names,
    )
    if n_val and n_val < 10 * ny:
        raise DataError(f"validation segment of {n_val} samples is too short; lower validation_fraction")
    u_off = u2[:n_est].mean(axis=0)
    y_off = y2[:n_est].mean(axis=0)
    su = u2[:n_est].std(axis=0)
    sy = y2[:n_est].std(axis=0)
    if np.any(sy == 0):
        name = (list(output_names) if output_names else [f"y{k}" for k in range(ny)])[int(np.argmin(sy))]
        raise DataError(f"output {name!r} is constant in the estimation data")
    us = (u2 - u_off) / su
    ys = (y2 - y_off) / sy
    u_est, y_est = us[:n_est], ys[:n_est]
    u_val, y_val = (us[n_est:], ys[n_est:]) if n_val else (u_est, y_est)

    proj = _projection(u_est, y_est, i, weighting)
    sv = proj.s
    floor = np.finfo(float).tiny
    ratios = np.log(np.maximum(sv[:max_order], floor)) - np.log(np.maximum(sv[1 : max_order + 1], floor))
    gap_order = int(np.argmax(ratios)) + 1

    models = {}
    fit_sim = np.full((max_order, ny), -np.inf)
    fit_pred = np.full((max_order, ny), -np.inf)
    bic = np.full(max_order, np.inf)
    radius = np.empty(max_order)
    for n in range(1, max_order + 1):
        model = models[n] = _realise(proj, n, u_est, y_est, feedthrough)
        fit_sim[n - 1], fit_pred[n - 1] = _validation_fits(model, u_val, y_val)
        bic[n - 1] = _bic(model, u_val, y_val, feedthrough)
        radius[n - 1] = float(np.max(np.abs(np.linalg.eigvals(model.A))))
    if order == "auto":
        candidate = np.isfinite(bic) & (integrating | (radius < 1.0))
        if not candidate.any():
            raise DataError(
                "no model order up to max_order is stable; if the plant integrates, pass integrating=True"
                " (identify --integrating)"
            )
        best = float(np.min(bic[candidate]))
        chosen = int(np.flatnonzero(candidate & (bic <= best + _BIC_TIE))[0]) + 1
    else:
        chosen = int(order)

    m = models[chosen]
    return SubspaceResult(
        A=m.A,
        B=m.B / su[None, :],
        C=sy[:, None] * m.C,
        D=sy[:, None] * m.D / su[None, :],
        K=m.K / sy[None, :],
        dt=float(dt),
        order=chosen,
        singular_values=sv.copy(),
        fit_pct=fit_sim,
        fit_pred_pct=fit_pred,
        bic=bic,
        spectral_radius=radius,
        noise_covariance=sy[:, None] * m.Re * sy[None, :],
        u_offset=u_off,
        y_offset=y_off + sy * m.offset,
        gap_order=gap_order,
        weighting=weighting,
        integrating=bool(integrating),
        horizon=i,
        n_estimation=n_est,
        n_validation=n_val,
        input_names=tuple(input_names) if input_names else tuple(f"u{k}" for k in range(nu)),
        output_names=tuple(output_names) if output_names else tuple(f"y{k}" for k in range(ny)),
    )
