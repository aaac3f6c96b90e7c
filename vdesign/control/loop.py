"""Loop analysis of a discrete plant under an LQG controller: sensitivities, bandwidth, margins, Bode plot.

The plant ``P(z) = C (zI - A)^-1 B + D`` (nu inputs, ny outputs) is closed by the linear part of
:class:`vdesign.control.lqg.LQGController` (no saturation), written as ``u = Kr(z) r - Ky(z) y``. With the
loop broken at the plant output the LQG paper's Figure 14 quantities are

- output sensitivity ``S = (I + P Ky)^-1`` (output disturbance to output),
- complementary sensitivity ``T = I - S`` (measurement noise to output),
- control sensitivity ``Ky S`` (output disturbance or noise to the plant input),
- reference response ``Tr = S P Kr`` (reference to output), whose -3 dB frequency is the bandwidth,

and with the loop broken at the plant input, ``L_in = Ky P``, whose gain and phase margins are reported
(single-input plants; for several inputs the margins are left undefined).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from vdesign.control.lqg import LQGDesign

__all__ = ["frequency_response", "LoopAnalysis", "analyse_loop", "plot_loop", "controller_statespace"]


def frequency_response(
    A: ArrayLike,
    B: ArrayLike,
    C: ArrayLike,
    D: ArrayLike,
    dt: float,
    frequency_Hz: ArrayLike,  # noqa: N803
) -> NDArray[np.complex128]:
    """Frequency response of a discrete state-space model.

    Parameters
    ----------
    A, B, C, D : array_like
        Discrete matrices, shapes (n, n), (n, nu), (ny, n), (ny, nu).
    dt : float
        Sample time [s].
    frequency_Hz : array_like, shape (nf,)
        Frequencies [Hz], below the Nyquist frequency ``1 / (2 dt)``.

    Returns
    -------
    ndarray, shape (nf, ny, nu)
        ``C (zI - A)^-1 B + D`` at ``z = exp(j 2 pi f dt)``.

    Examples
    --------
    >>> g = frequency_response([[0.5]], [[1.0]], [[1.0]], [[0.0]], 0.01, [0.0])
    >>> complex(g[0, 0, 0])
    (2+0j)
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.atleast_2d(np.asarray(B, dtype=float))
    C = np.atleast_2d(np.asarray(C, dtype=float))
    D = np.atleast_2d(np.asarray(D, dtype=float))
    f = np.atleast_1d(np.asarray(frequency_Hz, dtype=float))
    z = np.exp(2j * np.pi * f * dt)
    n = A.shape[0]
    eye = np.eye(n)
    out = np.empty((f.size, C.shape[0], B.shape[1]), dtype=complex)
    for k, zk in enumerate(z):
        out[k] = C @ np.linalg.solve(zk * eye - A, B) + D
    return out


def controller_statespace(design: LQGDesign) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
    """Linear LQG controller as a discrete state-space system from ``[y; r]`` to ``u``.

    Parameters
    ----------
    design : LQGDesign
        Gains and model from :func:`vdesign.control.lqg.design_lqg`.

    Returns
    -------
    Ac, Bc_y, Bc_r, Cc, Dc : ndarray
        Controller state ``xc = [x_hat; I]``::

            x_hat+ = (A - B Kx - L C) x_hat - B Ki I + L y
            I+     = I + dt (r - Et y)      (Et picks the tracked outputs)
            u      = -Kx x_hat - Ki I

        so ``Dc = 0`` (the control uses the predicted state, no direct feedthrough).
    """
    A, B, C = design.A, design.B, design.C
    Kx, Ki, L = design.lqr.K_x, design.lqr.K_i, design.L
    n, ni = A.shape[0], Ki.shape[1]
    Et = np.eye(C.shape[0])[list(design.lqr.tracked)]  # picks the tracked outputs from y
    dt = design.dt
    Ac = np.block([[A - B @ Kx - L @ C, -B @ Ki], [np.zeros((ni, n)), np.eye(ni)]])
    Bc_y = np.vstack([L, -dt * Et])
    Bc_r = np.vstack([np.zeros((n, ni)), dt * np.eye(ni)])
    Cc = np.hstack([-Kx, -Ki])
    Dc = np.zeros((B.shape[1], C.shape[0]))
    return Ac, Bc_y, Bc_r, Cc, Dc


def _db(x: NDArray) -> NDArray:
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.abs(x))


def _deg(x: NDArray) -> NDArray:
    return np.degrees(np.unwrap(np.angle(x), axis=0))


@dataclass(frozen=True)
class LoopAnalysis:
    """Frequency responses and robustness numbers of a closed LQG loop.

    Attributes
    ----------
    frequency_Hz : ndarray, shape (nf,)
        Frequency grid [Hz].
    S, T : ndarray, shape (nf, ny, ny)
        Output sensitivity and complementary sensitivity.
    CS : ndarray, shape (nf, nu, ny)
        Control sensitivity ``Ky S``.
    Tr : ndarray, shape (nf, ny, n_tracked)
        Reference-to-output response.
    L_in : ndarray, shape (nf, nu, nu)
        Loop transfer broken at the plant input.
    gain_margin_dB, phase_margin_deg : float
        Margins of ``L_in`` (nan for several inputs; inf when the phase never crosses -180 deg).
    gain_crossover_Hz, phase_crossover_Hz : float
        Frequencies of those margins [Hz] (nan when absent).
    bandwidth_Hz : float
        First frequency where ``|Tr|`` of the first tracked output falls 3 dB below its low-frequency value.
    peak_sensitivity_dB : float
        Peak of ``|S|`` of the first tracked output over the grid (the SISO ``Ms``; the largest singular value
        of the MIMO ``S`` can be far larger when an untracked output integrates, as the LQG paper's pressure
        does).
    closed_loop_poles : ndarray
        Eigenvalues of the closed loop (plant and controller).
    stable : bool
        All closed-loop poles inside the unit circle.
    output_names, input_names : tuple of str
    tracked : tuple of int
    """

    frequency_Hz: NDArray[np.float64]  # noqa: N815
    S: NDArray[np.complex128]
    T: NDArray[np.complex128]
    CS: NDArray[np.complex128]
    Tr: NDArray[np.complex128]
    L_in: NDArray[np.complex128]
    gain_margin_dB: float  # noqa: N815
    phase_margin_deg: float
    gain_crossover_Hz: float  # noqa: N815
    phase_crossover_Hz: float  # noqa: N815
    bandwidth_Hz: float  # noqa: N815
    peak_sensitivity_dB: float  # noqa: N815
    closed_loop_poles: NDArray[np.complex128]
    stable: bool
    output_names: tuple[str, ...]
    input_names: tuple[str, ...]
    tracked: tuple[int, ...]

    @property
    def bandwidth_rad_s(self) -> float:
        """Bandwidth [rad/s]."""
        return 2.0 * np.pi * self.bandwidth_Hz

    def to_frame(self):  # -> pandas.DataFrame
        """One row per frequency: ``frequency_Hz`` and, for each element, ``<name>_dB`` and ``<name>_deg``.

        Element names: ``S_<out>_<out>``, ``T_<out>_<out>``, ``CS_<in>_<out>``, ``Tr_<out>_<tracked out>``,
        ``L_<in>_<in>``; phases are unwrapped.
        """
        import pandas as pd

        data: dict[str, Any] = {"frequency_Hz": self.frequency_Hz}
        yn, un = self.output_names, self.input_names
        tn = tuple(yn[t] for t in self.tracked)
        for label, arr, rows, cols in (
            ("S", self.S, yn, yn),
            ("T", self.T, yn, yn),
            ("CS", self.CS, un, yn),
            ("Tr", self.Tr, yn, tn),
            ("L", self.L_in, un, un),
        ):
            for a, ra in enumerate(rows):
                for b, cb in enumerate(cols):
                    data[f"{label}_{ra}_{cb}_dB"] = _db(arr[:, a, b])
                    data[f"{label}_{ra}_{cb}_deg"] = _deg(arr[:, a, b])
        return pd.DataFrame(data)


def _margins(dt: float, A: NDArray, B: NDArray, C: NDArray, D: NDArray) -> tuple[float, float, float, float]:
    import control

    sys = control.ss(A, B, C, D, dt)
    gm, pm, _sm, wpc, wgc, _wms = control.stability_margins(sys)  # frequencies in rad/s
    gm_db = float(20.0 * np.log10(gm)) if np.isfinite(gm) and gm > 0 else float("inf")
    to_hz = 1.0 / (2.0 * np.pi)
    wgc_hz = float(wgc) * to_hz if np.isfinite(wgc) else float("nan")
    wpc_hz = float(wpc) * to_hz if np.isfinite(wpc) else float("nan")
    return gm_db, float(pm), wgc_hz, wpc_hz


def analyse_loop(
    design: LQGDesign,
    frequency_Hz: ArrayLike | None = None,  # noqa: N803
    *,
    output_names: tuple[str, ...] | None = None,
    input_names: tuple[str, ...] | None = None,
) -> LoopAnalysis:
    """Sensitivities, bandwidth and margins of a plant closed by its LQG controller.

    Parameters
    ----------
    design : LQGDesign
        Plant model and gains from :func:`vdesign.control.lqg.design_lqg` (the plant is ``design.A, B, C,
        D``).
    frequency_Hz : array_like, optional
        Frequency grid [Hz]; 400 log-spaced points from ``1e-3`` of the Nyquist frequency to just below it
        by default.
    output_names, input_names : tuple of str, optional
        Names for the frame columns (``y0``.. and ``u0``.. by default).

    Returns
    -------
    LoopAnalysis

    Notes
    -----
    Frequency responses are evaluated directly from the state-space matrices; the margins come from
    ``control.stability_margins`` on the input loop ``L_in = Ky P`` (series of plant and controller).

    Examples
    --------
    >>> from vdesign.control.lqg import design_lqg
    >>> d = design_lqg([[0.9]], [[0.1]], [[1.0]], 0.01, K=[[0.5]], w_integral=100.0, output_weights=[1.0],
    ...                r=0.01)
    >>> res = analyse_loop(d)
    >>> res.stable, round(float(abs(res.Tr[0, 0, 0])), 3)
    (True, 1.0)
    """
    A, B, C, D = design.A, design.B, design.C, design.D
    dt = design.dt
    ny, nu, n = C.shape[0], B.shape[1], A.shape[0]
    if frequency_Hz is None:
        nyq = 0.5 / dt
        frequency_Hz = np.logspace(np.log10(1e-3 * nyq), np.log10(0.999 * nyq), 400)
    f = np.asarray(frequency_Hz, dtype=float)
    Ac, Bcy, Bcr, Cc, Dc = controller_statespace(design)
    P = frequency_response(A, B, C, D, dt, f)  # (nf, ny, nu)
    Ky = -frequency_response(Ac, Bcy, Cc, Dc, dt, f)  # u = -Ky y
    Kr = frequency_response(Ac, Bcr, Cc, np.zeros((nu, Bcr.shape[1])), dt, f)
    eye_y = np.eye(ny)
    S = np.linalg.inv(eye_y[None] + P @ Ky).astype(complex)
    T = eye_y[None] - S
    CS = Ky @ S
    Tr = S @ P @ Kr
    L_in = Ky @ P

    # closed loop: plant x, controller xc; u = Cc xc (Dc = 0), y = C x + D u
    nc = Ac.shape[0]
    Acl = np.block([[A, B @ Cc], [Bcy @ C, Ac + Bcy @ D @ Cc]])
    poles = np.linalg.eigvals(Acl)
    stable = bool(np.all(np.abs(poles) < 1.0))

    mag = np.abs(Tr[:, design.lqr.tracked[0], 0])
    below = np.flatnonzero(mag < mag[0] / np.sqrt(2.0))
    bandwidth = float(f[below[0]]) if below.size else float("nan")
    t0 = design.lqr.tracked[0]
    peak_s = float(np.max(_db(S[:, t0, t0])))

    if nu == 1:
        # L_in = Ky P as a state-space series: plant then controller's y-channel (with the minus sign)
        A_l = np.block([[A, np.zeros((n, nc))], [Bcy @ C, Ac]])
        B_l = np.vstack([B, Bcy @ D])
        C_l = np.hstack([np.zeros((nu, n)), -Cc])
        D_l = np.zeros((nu, nu))
        gm, pm, wgc, wpc = _margins(dt, A_l, B_l, C_l, D_l)
    else:
        gm = pm = wgc = wpc = float("nan")
    return LoopAnalysis(
        frequency_Hz=f,
        S=S,
        T=T,
        CS=CS,
        Tr=Tr,
        L_in=L_in,
        gain_margin_dB=gm,
        phase_margin_deg=pm,
        gain_crossover_Hz=wgc,
        phase_crossover_Hz=wpc,
        bandwidth_Hz=bandwidth,
        peak_sensitivity_dB=peak_s,
        closed_loop_poles=poles.astype(complex),
        stable=stable,
        output_names=output_names or tuple(f"y{i}" for i in range(ny)),
        input_names=input_names or tuple(f"u{i}" for i in range(nu)),
        tracked=tuple(design.lqr.tracked),
    )


def plot_loop(analysis: LoopAnalysis, path: str | Path | None = None, *, output: int | None = None):
    """Bode magnitude and phase of S, T, control sensitivity and the reference response.

    Parameters
    ----------
    analysis : LoopAnalysis
        From :func:`analyse_loop`.
    path : str or Path, optional
        Write the figure there (PNG or any format matplotlib knows); otherwise only return it.
    output : int, optional
        Output index whose diagonal S, T entries are drawn (the first tracked output by default).

    Returns
    -------
    matplotlib.figure.Figure
        Drawn on the Agg canvas (no pyplot, no GUI).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    o = analysis.tracked[0] if output is None else output
    f = analysis.frequency_Hz
    fig = Figure(figsize=(8.0, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    yname = analysis.output_names[o]
    curves = (
        (f"S ({yname})", analysis.S[:, o, o]),
        (f"T ({yname})", analysis.T[:, o, o]),
        (f"control sensitivity ({analysis.input_names[0]} from {yname})", analysis.CS[:, 0, o]),
        (f"reference to {yname}", analysis.Tr[:, o, 0]),
    )
    for label, h in curves:
        ax_m.semilogx(f, _db(h), label=label)
        ax_p.semilogx(f, _deg(h), label=label)
    if np.isfinite(analysis.bandwidth_Hz):
        ax_m.axvline(analysis.bandwidth_Hz, color="0.5", linestyle=":", label="bandwidth")
    ax_m.set_ylabel("magnitude [dB]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    ax_m.grid(True, which="both", alpha=0.3)
    ax_p.grid(True, which="both", alpha=0.3)
    ax_m.legend(fontsize="small")
    ax_m.set_title(
        f"GM {analysis.gain_margin_dB:.1f} dB, PM {analysis.phase_margin_deg:.1f} deg, "
        f"bandwidth {analysis.bandwidth_Hz:.2f} Hz"
    )
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
