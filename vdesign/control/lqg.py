"""LQG control with integral action for a discrete (identified) state-space plant.

Design (the LQG paper, section 4):

- LQR on the model extended by the integral of the tracking error, eqs 9-16. With ``x_ext = [I; x]``
  (eq 9, ``I`` one integrator per tracked output) the extended model is (eq 10)::

      I[k+1] = I[k] + dt (r[k] - Ct x[k])          F = [[I, -dt Ct], [0, A]],  G = [[0], [B]]
      x[k+1] = A x[k] + B u[k]

  with the state weight ``Q_ext = diag(w_I, C^T Q_y C)`` (eqs 7, 8, 11), ``Q_y = diag(w_q, w_p)``, input
  weight ``R``, and ``K_ext = (G^T P G + R)^-1 G^T P F`` (eq 13) with ``P`` the stabilising solution of the
  discrete algebraic Riccati equation (eq 14; the paper's ``G^T P B`` is a typo for ``G^T P G``), solved by
  ``scipy.linalg.solve_discrete_are``. The control is ``u = -K_ext x_ext = -K_i I - K_x x`` (eq 12); the paper
  quotes the integral gain as ``k_i = -K_i`` (positive: it multiplies the integrated error).
- State estimate: the steady-state Kalman *predictor* ``x_hat[k+1] = A x_hat + B u + L (y - C x_hat - D u)``.
  For an identified innovations model (eqs 1-2) the noise is ``w = K e``, ``v = e``, so the filter Riccati
  equation has ``P = 0`` and ``L = K``; the paper's published ``L`` (eq 21) is indeed its ``K`` rounded to two
  digits. The paper's eq 18 writes a current-estimator form with ``C G x_hat`` for ``C G u`` (typo) and its eq 20
  is a Lyapunov equation, not the filter Riccati equation: neither is reproduced here; the predictor is
  what the innovations model makes optimal (its filtered and predicted states coincide).
- Implementation: :class:`LQGController` with ``reset()`` and ``step(y, r) -> u``, called once per sample,
  clips ``u`` to its limits, feeds the *applied* (clipped) input to the estimator and stops integrating
  when integrating would drive a saturated input further into saturation (conditional-integration
  anti-windup).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "extended_model",
    "LQRGains",
    "lqr_integral",
    "KalmanGains",
    "kalman_gain",
    "innovations_kalman_gain",
    "LQGDesign",
    "design_lqg",
    "LQGController",
]


def _m(a: ArrayLike) -> NDArray[np.float64]:
    return np.atleast_2d(np.asarray(a, dtype=float))


def extended_model(
    A: ArrayLike, B: ArrayLike, C_tracked: ArrayLike, dt: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Plant extended by the integral of the tracking error (LQG paper eqs 9-10).

    Parameters
    ----------
    A, B : array_like
        Plant matrices, (n, n) and (n, nu).
    C_tracked : array_like, shape (ni, n)
        Rows of ``C`` of the tracked outputs.
    dt : float
        Sample time [s] (forward-Euler integral, LQG paper eq 6).

    Returns
    -------
    F, G : ndarray
        ``F = [[I, -dt Ct], [0, A]]`` (ni + n square) and ``G = [[0], [B]]``, state ``[I; x]``.

    Examples
    --------
    >>> F, G = extended_model([[0.9]], [[0.1]], [[1.0]], 0.01)
    >>> F.tolist(), G.tolist()
    ([[1.0, -0.01], [0.0, 0.9]], [[0.0], [0.1]])
    """
    A, B, Ct = _m(A), _m(B), _m(C_tracked)
    n, ni = A.shape[0], Ct.shape[0]
    F = np.block([[np.eye(ni), -dt * Ct], [np.zeros((n, ni)), A]])
    G = np.vstack([np.zeros((ni, B.shape[1])), B])
    return F, G


@dataclass(frozen=True)
class LQRGains:
    """State-feedback gains with integral action, ``u = -K_i I - K_x x``.

    Attributes
    ----------
    K_x : ndarray, shape (nu, n)
        Gains on the plant state (the LQG paper's ``K_p``, eq 16).
    K_i : ndarray, shape (nu, ni)
        Gains on the error integrals, sign as in ``u = -K_ext x_ext``.
    K_ext : ndarray, shape (nu, ni + n)
        ``[K_i, K_x]`` (eq 12).
    P : ndarray
        Riccati solution (eq 14).
    Q_ext, R : ndarray
        Weights used (eq 11 and ``r``).
    tracked : tuple of int
        Indices of the tracked outputs.
    dt : float
        Sample time [s].
    closed_loop_poles : ndarray
        ``eig(F - G K_ext)``.
    """

    K_x: NDArray[np.float64]
    K_i: NDArray[np.float64]
    K_ext: NDArray[np.float64]
    P: NDArray[np.float64]
    Q_ext: NDArray[np.float64]
    R: NDArray[np.float64]
    tracked: tuple[int, ...]
    dt: float
    closed_loop_poles: NDArray[np.complex128]

    @property
    def integral_gain(self) -> NDArray[np.float64]:
        """``k_i = -K_i``: gain on the integrated error ``sum dt (r - y)``, as the LQG paper quotes it (eq 15)."""
        return -self.K_i

    def to_frame(self):  # -> pandas.DataFrame
        """One row per gain: ``gain`` ('k_i' | 'K_x'), ``input``, ``index`` (tracked output or state),
        ``value`` (``k_i`` reported as the LQG paper does, i.e. ``-K_i``)."""
        import pandas as pd

        rows = []
        for m in range(self.K_x.shape[0]):
            for t, idx in enumerate(self.tracked):
                rows.append(("k_i", m, idx, float(-self.K_i[m, t])))
            for s in range(self.K_x.shape[1]):
                rows.append(("K_x", m, s, float(self.K_x[m, s])))
        return pd.DataFrame(rows, columns=["gain", "input", "index", "value"])


def _stabilisability_problem(F: NDArray, G: NDArray) -> str | None:
    """Describe the first mode on or outside the unit circle that the input cannot move (PBH test)."""
    n = F.shape[0]
    for lam in np.linalg.eigvals(F):
        if abs(lam) >= 1.0 - 1e-9:
            rank = np.linalg.matrix_rank(np.hstack([F - lam * np.eye(n), G]), tol=1e-9 * max(1.0, abs(lam)))
            if rank < n:
                return f"mode z = {complex(lam):.6g} cannot be moved by the input"
    return None


def lqr_integral(
    A: ArrayLike,
    B: ArrayLike,
    C: ArrayLike,
    dt: float,
    *,
    tracked: Sequence[int] = (0,),
    w_integral: float | ArrayLike = 500.0,
    output_weights: ArrayLike | None = None,
    r: float | ArrayLike = 1e-3,
    Q_x: ArrayLike | None = None,
) -> LQRGains:
    """LQR with integral action on the extended model (LQG paper eqs 4-16).

    Parameters
    ----------
    A, B, C : array_like
        Discrete plant, shapes (n, n), (n, nu), (ny, n).
    dt : float
        Sample time [s].
    tracked : sequence of int
        Outputs whose error is integrated (the LQG paper: flow, output 0).
    w_integral : float or array_like
        Weight ``w_I`` of each error integral (LQG paper: 500).
    output_weights : array_like, optional
        Diagonal of ``Q_y`` (LQG paper: ``w_q = w_p = 0.001``), giving ``Q_x = C^T Q_y C`` (eqs 7-8); zeros by
        default. Ignored when ``Q_x`` is given.
    r : float or array_like
        Input weight, scalar or (nu, nu) matrix (LQG paper: 0.001).
    Q_x : array_like, optional
        State weight (n, n), used as is.

    Returns
    -------
    LQRGains

    Raises
    ------
    ValueError
        The extended model is not stabilisable (a mode on or outside the unit circle that the input cannot
        move, e.g. a plant pole at z = 1 in an untracked output: with a single input it and the integrator
        cannot both be placed) or the Riccati equation has no stabilising solution.

    Examples
    --------
    >>> g = lqr_integral([[0.9]], [[0.1]], [[1.0]], 0.01, w_integral=100.0, output_weights=[1.0], r=0.01)
    >>> bool(np.all(np.abs(g.closed_loop_poles) < 1)), g.K_ext.shape
    (True, (1, 2))
    """
    A, B, C = _m(A), _m(B), _m(C)
    nu, ny = B.shape[1], C.shape[0]
    tracked = tuple(int(t) for t in tracked)
    if any(not 0 <= t < ny for t in tracked):
        raise ValueError(f"tracked outputs {tracked} out of range for {ny} output(s)")
    ni = len(tracked)
    F, G = extended_model(A, B, C[list(tracked)], dt)
    if Q_x is None:
        qy = np.zeros(ny) if output_weights is None else np.asarray(output_weights, dtype=float).ravel()
        if qy.size != ny:
            raise ValueError(f"{qy.size} output weights for {ny} output(s)")
        Qx = C.T @ np.diag(qy) @ C
    else:
        Qx = _m(Q_x)
    wi = np.broadcast_to(np.asarray(w_integral, dtype=float).ravel(), (ni,))
    Q_ext = sla.block_diag(np.diag(wi), Qx)
    R = np.eye(nu) * float(np.asarray(r)) if np.ndim(r) == 0 else _m(r)
    problem = _stabilisability_problem(F, G)
    if problem is not None:
        raise ValueError(f"extended model (plant + {ni} integrator(s)) is not stabilisable: {problem}")
    try:
        P = sla.solve_discrete_are(F, G, Q_ext, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"LQR Riccati equation has no stabilising solution: {exc}") from exc
    K_ext = np.linalg.solve(G.T @ P @ G + R, G.T @ P @ F)
    poles = np.linalg.eigvals(F - G @ K_ext)
    if np.any(np.abs(poles) >= 1.0):
        raise ValueError("LQR closed loop is not stable: check the weights (is every unstable mode weighted?)")
    return LQRGains(
        K_x=K_ext[:, ni:],
        K_i=K_ext[:, :ni],
        K_ext=K_ext,
        P=P,
        Q_ext=Q_ext,
        R=R,
        tracked=tracked,
        dt=float(dt),
        closed_loop_poles=poles.astype(complex),
    )


@dataclass(frozen=True)
class KalmanGains:
    """Steady-state Kalman filter gains.

    Attributes
    ----------
    L : ndarray, shape (n, ny)
        Predictor gain: ``x_hat[k+1|k] = A x_hat[k|k-1] + B u + L (y - C x_hat - D u)``.
    M : ndarray, shape (n, ny)
        Filter gain: ``x_hat[k|k] = x_hat[k|k-1] + M (y - C x_hat - D u)``.
    P : ndarray, shape (n, n)
        Steady a-priori error covariance.
    innovation_covariance : ndarray, shape (ny, ny)
        ``C P C^T + Rn``.
    observer_poles : ndarray
        ``eig(A - L C)``.
    """

    L: NDArray[np.float64]
    M: NDArray[np.float64]
    P: NDArray[np.float64]
    innovation_covariance: NDArray[np.float64]
    observer_poles: NDArray[np.complex128]


def kalman_gain(A: ArrayLike, C: ArrayLike, Qn: ArrayLike, Rn: ArrayLike, Nn: ArrayLike | None = None) -> KalmanGains:
    """Steady-state Kalman gains for ``x+ = A x + B u + w``, ``y = C x + D u + v``.

    Parameters
    ----------
    A, C : array_like
        Plant matrices (n, n), (ny, n).
    Qn : array_like, shape (n, n)
        Process-noise covariance ``E[w w^T]``.
    Rn : array_like, shape (ny, ny)
        Measurement-noise covariance ``E[v v^T]`` (positive definite).
    Nn : array_like, shape (n, ny), optional
        Cross covariance ``E[w v^T]`` (zero by default).

    Returns
    -------
    KalmanGains

    Notes
    -----
    Filter Riccati equation ``P = A P A^T + Qn - (A P C^T + Nn)(C P C^T + Rn)^-1 (A P C^T + Nn)^T``, solved as
    the dual of the control equation by ``scipy.linalg.solve_discrete_are(A^T, C^T, Qn, Rn, s=Nn)``;
    ``L = (A P C^T + Nn)(C P C^T + Rn)^-1`` and ``M = P C^T (C P C^T + Rn)^-1``.

    Examples
    --------
    Scalar random walk observed in unit noise, ``q = 1``: ``P = (1 + sqrt 5)/2`` (golden ratio).

    >>> round(float(kalman_gain([[1.0]], [[1.0]], [[1.0]], [[1.0]]).P[0, 0]), 6)
    1.618034
    """
    A, C, Qn, Rn = _m(A), _m(C), _m(Qn), _m(Rn)
    Nn_ = np.zeros((A.shape[0], C.shape[0])) if Nn is None else _m(Nn)
    P = sla.solve_discrete_are(A.T, C.T, Qn, Rn, s=Nn_)
    Re = C @ P @ C.T + Rn
    L = np.linalg.solve(Re.T, (A @ P @ C.T + Nn_).T).T
    M = np.linalg.solve(Re.T, (P @ C.T).T).T
    return KalmanGains(
        L=L, M=M, P=P, innovation_covariance=Re, observer_poles=np.linalg.eigvals(A - L @ C).astype(complex)
    )


def innovations_kalman_gain(A: ArrayLike, C: ArrayLike, K: ArrayLike, Re: ArrayLike) -> KalmanGains:
    """Kalman gains of an innovations model ``x+ = A x + B u + K e``, ``y = C x + D u + e``.

    Parameters
    ----------
    A, C : array_like
        Model matrices.
    K : array_like, shape (n, ny)
        Innovations gain.
    Re : array_like, shape (ny, ny)
        Innovations covariance ``E[e e^T]``.

    Returns
    -------
    KalmanGains
        With ``w = K e``, ``v = e``: ``Qn = K Re K^T``, ``Nn = K Re``, ``Rn = Re``. When ``A - K C`` is stable
        the Riccati solution is ``P = 0`` and ``L = K``, ``M = 0``.

    Examples
    --------
    >>> g = innovations_kalman_gain([[0.9]], [[1.0]], [[0.4]], [[0.01]])
    >>> round(float(g.L[0, 0]), 9)
    0.4
    """
    A, C, K, Re = _m(A), _m(C), _m(K), _m(Re)
    return kalman_gain(A, C, K @ Re @ K.T, Re, K @ Re)


@dataclass(frozen=True)
class LQGDesign:
    """Plant model, LQR gains with integral action and the estimator gain of one LQG design.

    Attributes
    ----------
    A, B, C, D : ndarray
        Plant (deviation) model.
    dt : float
        Sample time [s].
    lqr : LQRGains
    L : ndarray, shape (n, ny)
        Predictor gain used by the controller.
    kalman : KalmanGains or None
        Kalman solution when ``L`` came from noise covariances (None when ``L = K`` was taken as given).
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    dt: float
    lqr: LQRGains
    L: NDArray[np.float64]
    kalman: KalmanGains | None

    @property
    def closed_loop_poles(self) -> NDArray[np.complex128]:
        """Separation principle: regulator poles and observer poles ``eig(A - L C)``."""
        return np.concatenate([self.lqr.closed_loop_poles, np.linalg.eigvals(self.A - self.L @ self.C)])


def design_lqg(
    A: ArrayLike,
    B: ArrayLike,
    C: ArrayLike,
    dt: float,
    D: ArrayLike | None = None,
    *,
    K: ArrayLike | None = None,
    noise_covariance: ArrayLike | None = None,
    process_noise: ArrayLike | None = None,
    measurement_noise: ArrayLike | None = None,
    tracked: Sequence[int] = (0,),
    w_integral: float | ArrayLike = 500.0,
    output_weights: ArrayLike | None = None,
    r: float | ArrayLike = 1e-3,
) -> LQGDesign:
    """LQR with integral action plus a steady-state Kalman predictor.

    Parameters
    ----------
    A, B, C : array_like
        Plant matrices.
    dt : float
        Sample time [s].
    D : array_like, optional
        Feedthrough (zero by default).
    K : array_like, optional
        Innovations gain of an identified model. With ``noise_covariance`` the predictor gain is computed
        from the Kalman equation of the innovations model (and equals ``K`` when ``A - K C`` is stable);
        without it ``L = K`` is used directly.
    noise_covariance : array_like, optional
        Innovations covariance ``Re`` (ny, ny).
    process_noise, measurement_noise : array_like, optional
        ``Qn`` and ``Rn`` for a physical model without ``K``.
    tracked, w_integral, output_weights, r
        As in :func:`lqr_integral`.

    Returns
    -------
    LQGDesign

    Examples
    --------
    >>> d = design_lqg([[0.9]], [[0.1]], [[1.0]], 0.01, K=[[0.5]], w_integral=100.0, output_weights=[1.0],
    ...                r=0.01)
    >>> d.L.tolist(), bool(np.all(np.abs(d.closed_loop_poles) < 1))
    ([[0.5]], True)
    """
    A, B, C = _m(A), _m(B), _m(C)
    D_ = np.zeros((C.shape[0], B.shape[1])) if D is None else _m(D)
    gains = lqr_integral(A, B, C, dt, tracked=tracked, w_integral=w_integral, output_weights=output_weights, r=r)
    kal: KalmanGains | None = None
    if K is not None:
        if noise_covariance is not None:
            kal = innovations_kalman_gain(A, C, K, noise_covariance)
            L = kal.L
        else:
            L = _m(K)
    elif process_noise is not None and measurement_noise is not None:
        kal = kalman_gain(A, C, process_noise, measurement_noise)
        L = kal.L
    else:
        raise ValueError("give the innovations gain K (identified model) or process_noise and measurement_noise")
    if L.shape != (A.shape[0], C.shape[0]):
        raise ValueError(f"estimator gain has shape {L.shape}, expected {(A.shape[0], C.shape[0])}")
    return LQGDesign(A=A, B=B, C=C, D=D_, dt=float(dt), lqr=gains, L=L, kalman=kal)


class LQGController:
    """Discrete LQG controller with integral action, input limits and anti-windup.

    Call :meth:`step` once per sample with the measured outputs and the reference of the tracked outputs;
    it returns the input to apply for this sample. Signals are absolute (physical units); the design model
    works on deviations from the operating point ``(u_offset, y_offset)`` (the identified model's offsets).

    Parameters
    ----------
    design : LQGDesign
        From :func:`design_lqg`.
    u_min, u_max : float or array_like
        Input limits (absolute) [input units]; the LQG paper's valve command is 0..10 V.
    u_offset, y_offset : float or array_like
        Operating point of the model (zero by default).
    anti_windup : bool
        Conditional integration while saturated (default); ``False`` integrates regardless (for comparison).

    Notes
    -----
    Per sample ``k`` (predictor form; ``x_hat`` is ``x_hat[k|k-1]`` and ``I`` holds errors up to ``k - 1``,
    exactly the extended model of :func:`extended_model`, so :mod:`vdesign.control.loop` analyses this loop)::

        u_lin = u_offset - K_x x_hat - K_i I;   u = clip(u_lin, u_min, u_max)
        I    += dt (r - y_t)          unless that drives a saturated input further into saturation
        x_hat = A x_hat + B du + L (dy - C x_hat - D du),   du = u - u_offset, dy = y - y_offset

    Examples
    --------
    >>> d = design_lqg([[0.9]], [[0.1]], [[1.0]], 0.01, K=[[0.5]], w_integral=100.0, output_weights=[1.0],
    ...                r=0.01)
    >>> ctl = LQGController(d, u_min=-5.0, u_max=5.0)
    >>> x, y = 0.0, 0.0
    >>> for _ in range(3000):
    ...     u = ctl.step([y], 1.0)[0]
    ...     x = 0.9 * x + 0.1 * u; y = x
    >>> round(float(y), 4)
    1.0
    """

    def __init__(
        self,
        design: LQGDesign,
        *,
        u_min: float | ArrayLike = -np.inf,
        u_max: float | ArrayLike = np.inf,
        u_offset: float | ArrayLike = 0.0,
        y_offset: float | ArrayLike = 0.0,
        anti_windup: bool = True,
    ) -> None:
        self.design = design
        self.anti_windup = anti_windup
        nu, ny = design.B.shape[1], design.C.shape[0]
        self.u_min = np.broadcast_to(np.asarray(u_min, dtype=float), (nu,)).copy()
        self.u_max = np.broadcast_to(np.asarray(u_max, dtype=float), (nu,)).copy()
        if np.any(self.u_min >= self.u_max):
            raise ValueError(f"u_min {self.u_min} must be below u_max {self.u_max}")
        self.u_offset = np.broadcast_to(np.asarray(u_offset, dtype=float), (nu,)).copy()
        self.y_offset = np.broadcast_to(np.asarray(y_offset, dtype=float), (ny,)).copy()
        self._tracked = list(design.lqr.tracked)
        self.x_hat = np.zeros(design.A.shape[0])
        self.integral = np.zeros(len(self._tracked))
        self.saturated = np.zeros(nu, dtype=bool)

    def reset(self, x_hat: ArrayLike | None = None) -> None:
        """Zero the error integral and set the state estimate (zero: the operating point)."""
        self.x_hat = np.zeros(self.design.A.shape[0]) if x_hat is None else np.asarray(x_hat, float).copy()
        self.integral = np.zeros(len(self._tracked))
        self.saturated[:] = False

    def step(self, y_measured: ArrayLike, reference: float | ArrayLike) -> NDArray[np.float64]:
        """Advance one sample.

        Parameters
        ----------
        y_measured : array_like, shape (ny,)
            Measured outputs at this sample (absolute).
        reference : float or array_like, shape (ni,)
            References of the tracked outputs (absolute).

        Returns
        -------
        ndarray, shape (nu,)
            Input to apply until the next sample (absolute, within the limits).
        """
        d = self.design
        g = d.lqr
        y = np.asarray(y_measured, dtype=float).ravel()
        if y.size != d.C.shape[0]:
            raise ValueError(f"expected {d.C.shape[0]} measured output(s), got {y.size}")
        ref = np.broadcast_to(np.asarray(reference, dtype=float).ravel(), (len(self._tracked),))
        u_lin = self.u_offset - g.K_x @ self.x_hat - g.K_i @ self.integral
        u = np.clip(u_lin, self.u_min, self.u_max)
        excess = u_lin - u  # > 0: clipped at the top, < 0: at the bottom
        self.saturated = excess != 0.0
        d_int = d.dt * (ref - y[self._tracked])
        if self.anti_windup and np.any(self.saturated):
            push = -g.K_i * d_int[None, :]  # effect of each integrator update on each input
            worse = (np.sign(push) == np.sign(excess)[:, None]) & self.saturated[:, None] & (push != 0.0)
            d_int = np.where(np.any(worse, axis=0), 0.0, d_int)
        self.integral = self.integral + d_int
        du = u - self.u_offset
        dy = y - self.y_offset
        innov = dy - d.C @ self.x_hat - d.D @ du
        self.x_hat = d.A @ self.x_hat + d.B @ du + d.L @ innov
        return u
