"""Gray-box prediction-error identification of the pump-controlled cylinder (thesis chapter IV, Table II).

The thesis fitted ``B_k``, ``k_p`` and ``b_p`` of its nonlinear model (eqs 4-1, 4-3, 4-4) to a log of the
stator offset (input) and the slide position (output) with MATLAB's ``pem``, on a random-frequency square
wave, estimating on 2-5 s and validating on 6-8 s of the same log (Figs 4-3..4-5). This module does the
same with vdesign's own plant:

- the model output is an **open-loop simulation** of :data:`vdesign.plants.pump_cylinder.PUMP_CYLINDER`
  driven by the logged offset (zero-order hold between samples, the actual offset, so the stator is taken as
  ideal: its dynamics are already in the log). The dynamics are the plant's ``f`` (the same expression the
  closed-loop simulator integrates, no second copy); the parameters being fitted are CasADi symbols inside
  it, so one compiled function gives the simulated output *and* its exact Jacobian;
- the cost is the output error ``sum (x_meas - x_sim)^2`` over the estimation segment (an output-error model,
  the thesis' ``V_N``; with white measurement noise and a correct structure it is the prediction error of an
  output-error model), minimised by ``scipy.optimize.least_squares`` (trust-region reflective) on
  ``log(theta / theta_0)`` within a factor ``bound_factor`` of the initial guess, so parameters of very
  different sizes (Pa, m^2/s, N s/m) are equally scaled and stay positive;
- each simulation starts at the log's first sample, at rest (velocity 0, both chambers at the precharge):
  the thesis rig starts from rest before the square wave. The start position is fitted with the parameters
  (a nuisance parameter; the position integrates the flow, so a start taken from one noisy sample would bias
  the pump constant). The samples before a segment only carry the state into it;
- 95 % confidence intervals from the Jacobian ``J`` of the residuals in log parameters at the optimum:
  ``cov = s^2 (J^T J)^-1`` with ``s^2 = SSR / (N - p)``, ``log theta +- 1.96 sqrt(diag cov)`` (so the
  interval is asymmetric in theta). For output-error residuals that are not white (model error, coloured
  noise) these intervals are optimistic;
- validation: FIT [%] (:func:`vdesign.sysid.validation.fit_percent`) of the simulated output on the
  validation segment.

Parameters that can be fitted (names of :data:`PARAMETERS`): ``bulk_modulus`` ([fluid]
effective_bulk_modulus), ``pump_constant`` ([pump] pump_constant), ``damping`` ([load] viscous),
``leakage`` ([pump] leakage_coefficient), ``coulomb`` ([load] coulomb).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vdesign import glossary
from vdesign.errors import VdesignError
from vdesign.hydraulics.stator import Stator
from vdesign.plants.pump_cylinder import PUMP_CYLINDER, PumpCylinderParams
from vdesign.sysid.data import DataError, check_io_arrays
from vdesign.sysid.validation import fit_percent

__all__ = ["PEMParameter", "PARAMETERS", "PEMResult", "identify_pem", "THESIS_ESTIMATION", "THESIS_VALIDATION"]

#: Thesis chapter IV: estimation on 2-5 s and validation on 6-8 s of one log [s].
THESIS_ESTIMATION = (2.0, 5.0)
THESIS_VALIDATION = (6.0, 8.0)


@dataclass(frozen=True)
class PEMParameter:
    """One fittable parameter of the pump-cylinder plant.

    Attributes
    ----------
    name : str
        Name in :class:`PEMResult` (``bulk_modulus``, ...).
    section, key : str
        Where a study takes the value (``[fluid] effective_bulk_modulus``).
    unit : str
        SI unit of the value.
    display_unit : str
        Unit the TOML and frame report it in.
    display_scale : float
        SI value per display unit (1 kPa = 1e3 Pa).
    default_guess : float
        Initial guess [SI] when the plant's value is zero (log scaling needs a positive start).
    column_unit : str
        Unit suffix of a column name (``bulk_modulus_kPa``).
    """

    name: str
    section: str
    key: str
    unit: str
    display_unit: str
    display_scale: float
    default_guess: float
    column_unit: str


#: The parameters :func:`identify_pem` can fit, by name.
PARAMETERS: dict[str, PEMParameter] = {
    p.name: p
    for p in (
        PEMParameter("bulk_modulus", "fluid", "effective_bulk_modulus", "Pa", "kPa", 1e3, 7.0e5, "kPa"),
        PEMParameter("pump_constant", "pump", "pump_constant", "m^2/s", "m^2/s", 1.0, 0.085, "m2_s"),
        PEMParameter("damping", "load", "viscous", "N*s/m", "N*s/m", 1.0, 400.0, "N_s_m"),
        PEMParameter("leakage", "pump", "leakage_coefficient", "m^3/(s*Pa)", "m^3/(s*Pa)", 1.0, 1e-12, "m3_s_Pa"),
        PEMParameter("coulomb", "load", "coulomb", "N", "N", 1.0, 1.0, "N"),
    )
}


def _get(p: PumpCylinderParams, name: str) -> float:
    return {
        "bulk_modulus": p.bulk_modulus,
        "pump_constant": p.pump_constant,
        "damping": p.load.viscous,
        "leakage": p.leakage_coefficient,
        "coulomb": p.load.coulomb,
    }[name]


def _with_values(p: PumpCylinderParams, values: dict[str, Any]) -> PumpCylinderParams:
    """A copy of ``p`` with ``values`` set, which may be CasADi symbols.

    The dataclasses' ``__post_init__`` checks (``bulk_modulus > 0``) cannot run on symbols, so the copies are
    made with ``copy.copy`` and filled with ``object.__setattr__``; numbers go through ``replace`` (checked).
    """
    symbolic = any(not isinstance(v, (int, float)) for v in values.values())
    load_fields = {"damping": "viscous", "coulomb": "coulomb"}
    top_fields = {"bulk_modulus": "bulk_modulus", "pump_constant": "pump_constant", "leakage": "leakage_coefficient"}
    if not symbolic:
        changes: dict[str, Any] = {load_fields[k]: float(v) for k, v in values.items() if k in load_fields}
        load = replace(p.load, **changes)
        top: dict[str, Any] = {top_fields[k]: float(v) for k, v in values.items() if k in top_fields}
        return replace(p, load=load, **top)
    load = copy.copy(p.load)
    for k, v in values.items():
        if k in load_fields:
            object.__setattr__(load, load_fields[k], v)
    out = copy.copy(p)
    object.__setattr__(out, "load", load)
    for k, v in values.items():
        if k in top_fields:
            object.__setattr__(out, top_fields[k], v)
    return out


@dataclass(frozen=True)
class PEMResult:
    """Identified gray-box parameters, their uncertainty and the fit.

    Attributes
    ----------
    names : tuple of str
        Fitted parameters (keys of :data:`PARAMETERS`).
    values, initial, std : ndarray
        Identified values, initial guesses and standard deviations (first order, from the log-parameter
        covariance) [SI].
    ci_low, ci_high : ndarray
        95 % confidence interval [SI].
    covariance : ndarray
        Covariance of ``log theta`` (``s^2 (J^T J)^-1``).
    params : PumpCylinderParams
        The plant with the identified values (ideal stator).
    fit_estimation_pct, fit_validation_pct : float
        FIT [%] of the simulated position on the estimation and validation segments.
    estimation, validation : tuple of float
        Segments ``(start, end)`` [s].
    time, measured, simulated : ndarray
        Log time [s], measured and simulated position [m] with the identified values (from the log start to
        the end of the later segment).
    noise_std : float
        ``s``: RMS residual on the estimation segment [m].
    start_position : float
        Estimated position at the log's first sample [m] (a nuisance parameter of the fit).
    n_evaluations : int
        Model simulations used by the optimiser.
    success : bool
        ``least_squares`` converged.
    message : str
        The optimiser's message.
    output_name, input_name : str
        Log columns used.
    bound_factor : float
        The search range: each parameter within a factor ``bound_factor`` of its initial guess [-].
    """

    names: tuple[str, ...]
    values: NDArray[np.float64]
    initial: NDArray[np.float64]
    std: NDArray[np.float64]
    ci_low: NDArray[np.float64]
    ci_high: NDArray[np.float64]
    covariance: NDArray[np.float64]
    params: PumpCylinderParams
    fit_estimation_pct: float
    fit_validation_pct: float
    estimation: tuple[float, float]
    validation: tuple[float, float]
    time: NDArray[np.float64]
    measured: NDArray[np.float64]
    simulated: NDArray[np.float64]
    noise_std: float
    start_position: float
    n_evaluations: int
    success: bool
    message: str
    output_name: str = "position_mm"
    input_name: str = "offset_mm"
    bound_factor: float = 10.0

    @property
    def at_bounds(self) -> tuple[str, ...]:
        """Parameters the optimiser left on an edge of its search range (within 0.1 % of the log-range).

        A value on the edge is no estimate: the data pulled it as far as the range allowed (a log whose input and
        output are swapped, a structure that does not fit, a guess a factor ``bound_factor`` off).
        """
        lim = math.log(self.bound_factor)
        ratio = np.abs(np.log(self.values / self.initial))
        return tuple(n for n, r in zip(self.names, ratio, strict=True) if r >= lim * (1.0 - 1e-3))

    def value(self, name: str) -> float:
        """Identified value of ``name`` [SI]."""
        return float(self.values[self.names.index(name)])

    def to_frame(self):  # -> pandas.DataFrame
        """One row per parameter: ``parameter``, ``study_key`` (``fluid.effective_bulk_modulus``), ``unit``
        (display unit), ``value``, ``initial``, ``std``, ``ci95_low``, ``ci95_high`` (in the display unit),
        ``rel_std_pct``."""
        import pandas as pd

        rows = []
        for i, name in enumerate(self.names):
            spec = PARAMETERS[name]
            s = spec.display_scale
            rows.append(
                {
                    "parameter": name,
                    "study_key": f"{spec.section}.{spec.key}",
                    "unit": spec.display_unit,
                    "value": self.values[i] / s,
                    "initial": self.initial[i] / s,
                    "std": self.std[i] / s,
                    "ci95_low": self.ci_low[i] / s,
                    "ci95_high": self.ci_high[i] / s,
                    "rel_std_pct": glossary.to_unit(self.std[i], "_pct") / self.values[i],
                }
            )
        return pd.DataFrame(rows)

    def to_toml(self) -> str:
        """The identified values as study sections with units (``[fluid] effective_bulk_modulus = "702 kPa"``).

        The text parses as a (partial) study: paste its sections into a study file, or merge them.
        Confidence intervals, FITs and segments are comments.
        """
        lines = [
            "# Gray-box prediction-error identification (vdesign identify --method pem; thesis chapter IV)",
            f"# estimation {self.estimation[0]:g}-{self.estimation[1]:g} s: FIT {self.fit_estimation_pct:.2f} %; "
            f"validation {self.validation[0]:g}-{self.validation[1]:g} s: FIT {self.fit_validation_pct:.2f} %",
            f"# residual RMS {self.noise_std * 1e3:.4g} mm; {self.n_evaluations} simulations; "
            f"converged: {str(self.success).lower()}",
        ]
        by_section: dict[str, list[str]] = {}
        for i, name in enumerate(self.names):
            spec = PARAMETERS[name]
            s = spec.display_scale
            text = f'{spec.key} = "{self.values[i] / s:.6g} {spec.display_unit}"'
            note = f"  # {name}: 95 % CI {self.ci_low[i] / s:.6g} .. {self.ci_high[i] / s:.6g} {spec.display_unit}"
            by_section.setdefault(spec.section, []).append(text + note)
        for section in ("fluid", "pump", "load"):
            if section in by_section:
                lines += ["", f"[{section}]", *by_section[section]]
        return "\n".join(lines) + "\n"


class _Model:
    """Compiled open-loop simulation of the plant with the fitted parameters as inputs."""

    def __init__(self, params: PumpCylinderParams, names: Sequence[str], dt: float, n_samples: int, upper: NDArray):
        import casadi as ca

        self.params = params
        n = len(PUMP_CYLINDER.state_names(params))
        self.scale = scale = np.asarray(PUMP_CYLINDER.state_scale(params), dtype=float)
        z = ca.SX.sym("z", n)
        u = ca.SX.sym("u")
        th = ca.SX.sym("theta", len(names))
        sym_params = _with_values(params, {name: th[i] for i, name in enumerate(names)})
        ode = PUMP_CYLINDER.f(0.0, z * ca.DM(scale), u, sym_params) / ca.DM(scale)
        rhs = ca.Function("pem_rhs", [z, ca.vertcat(u, th)], [ode])
        self.substeps = sub = self._substeps(rhs, params, names, upper, dt)
        rk = ca.simpleRK(rhs, sub, 4)
        step = ca.Function("pem_step", [z, u, th], [rk(z, ca.vertcat(u, th), dt), z[0] * scale[0]]).expand()
        acc = step.mapaccum("pem_sim", n_samples, [0], [0])
        z0 = ca.MX.sym("z0", n)
        uu = ca.MX.sym("u", 1, n_samples)
        tt = ca.MX.sym("theta", len(names))
        _, pos = acc(z0, uu, tt)
        self.sim = ca.Function("pem_output", [z0, uu, tt], [pos])
        self.jac = ca.Function("pem_jacobian", [z0, uu, tt], [pos, ca.jacobian(pos, tt), ca.jacobian(pos, z0)[:, 0]])
        self.z0 = np.asarray(PUMP_CYLINDER.initial_state(params), dtype=float) / scale

    @staticmethod
    def _substeps(rhs: Any, params: PumpCylinderParams, names: Sequence[str], upper: NDArray, dt: float) -> int:
        """RK4 sub-steps so that ``h |lambda| <= 0.5`` for the fastest mode at the rest state, evaluated with
        every parameter at its upper bound (the stiffest model the optimiser may try)."""
        import casadi as ca

        z = ca.SX.sym("z", rhs.size1_in(0))
        pu = ca.SX.sym("pu", rhs.size1_in(1))
        jac = ca.Function("pem_ode_jac", [z, pu], [ca.jacobian(rhs(z, pu), z)])
        z0 = np.asarray(PUMP_CYLINDER.initial_state(params), dtype=float) / PUMP_CYLINDER.state_scale(params)
        worst = 0.0
        for theta in (np.array([_get(params, nm) for nm in names]), upper):
            for u0 in (0.0, 0.5 * params.stator.travel):
                eig = np.linalg.eigvals(np.array(jac(z0, np.concatenate([[u0], theta]))))
                worst = max(worst, float(np.max(np.abs(eig))))
        return max(1, int(math.ceil(dt * worst / 0.5)))

    def _z0(self, x0: float) -> NDArray[np.float64]:
        z0 = self.z0.copy()
        z0[0] = x0 / self.scale[0]
        return z0

    def output(self, u: NDArray, theta: NDArray, x0: float) -> NDArray[np.float64]:
        """Simulated position [m] from rest at position ``x0`` [m]."""
        return np.array(self.sim(self._z0(x0), u[None, :], theta)).ravel()

    def output_and_jacobian(self, u: NDArray, theta: NDArray, x0: float) -> tuple[NDArray, NDArray, NDArray]:
        """Position, its Jacobian in ``theta`` (N x p) and in ``x0`` (N,)."""
        y, j, j0 = self.jac(self._z0(x0), u[None, :], theta)
        return np.array(y).ravel(), np.array(j), np.array(j0).ravel() / self.scale[0]


def _segment_mask(time: NDArray, segment: tuple[float, float], kind: str) -> NDArray[np.bool_]:
    t0, t1 = segment
    if not t1 > t0:
        raise DataError(f"{kind} segment {t0:g}-{t1:g} s is empty (end must be after start)")
    if t0 < time[0] - 1e-12 or t1 > time[-1] + 0.5 * (time[1] - time[0]):
        raise DataError(f"{kind} segment {t0:g}-{t1:g} s is outside the log ({time[0]:g}-{time[-1]:g} s)")
    mask = (time >= t0 - 1e-9) & (time <= t1 + 1e-9)
    if mask.sum() < 20:
        raise DataError(f"{kind} segment {t0:g}-{t1:g} s holds {int(mask.sum())} samples: too few (need 20)")
    return mask


def _rest_position(u: NDArray, y: NDArray) -> float:
    """Start position [m]: the mean measured position while the input holds its first value (at most 0.5 s
    worth of samples are averaged; the first sample alone when the input moves at once). Refined by the fit."""
    moved = np.flatnonzero(u != u[0])
    k = int(moved[0]) if moved.size else y.size
    return float(np.mean(y[: max(1, min(k, 500))]))


def default_segments(time: ArrayLike) -> tuple[tuple[float, float], tuple[float, float]]:
    """The thesis segments (2-5 s, 6-8 s) when the log reaches 8 s, else 20-60 % and 70-100 % of its span.

    Examples
    --------
    >>> default_segments(np.arange(0.0, 10.0, 0.001))
    ((2.0, 5.0), (6.0, 8.0))
    >>> default_segments(np.linspace(0.0, 4.0, 4001))
    ((0.8, 2.4), (2.8, 4.0))
    """
    t = np.asarray(time, dtype=float)
    if t[-1] >= THESIS_VALIDATION[1] - 1e-9 and t[0] <= THESIS_ESTIMATION[0]:
        return THESIS_ESTIMATION, THESIS_VALIDATION
    t0, span = float(t[0]), float(t[-1] - t[0])
    return (
        (round(t0 + 0.2 * span, 9), round(t0 + 0.6 * span, 9)),
        (round(t0 + 0.7 * span, 9), round(float(t[-1]), 9)),
    )


def identify_pem(
    time: ArrayLike,
    offset: ArrayLike,
    position: ArrayLike,
    params: PumpCylinderParams,
    *,
    parameters: Sequence[str] = ("bulk_modulus", "pump_constant", "damping"),
    estimation: tuple[float, float] | None = None,
    validation: tuple[float, float] | None = None,
    bound_factor: float = 10.0,
    max_evaluations: int = 100,
    output_name: str = "position_mm",
    input_name: str = "offset_mm",
) -> PEMResult:
    """Fit the pump-cylinder plant's parameters to a logged offset and position (simulated output error).

    Parameters
    ----------
    time : array_like, shape (N,)
        Uniformly spaced sample times [s]; the log starts at rest.
    offset : array_like, shape (N,)
        Actual stator offset at each sample, held until the next [m].
    position : array_like, shape (N,)
        Measured piston position [m].
    params : PumpCylinderParams
        Everything known (geometry, mass, volumes, precharge, fluid); the values of the fitted parameters
        are the initial guesses (zero leakage or Coulomb friction start at :attr:`PEMParameter.default_guess`).
        The stator is replaced by an ideal one with the same travel (the log holds the actual offset).
    parameters : sequence of str
        Names from :data:`PARAMETERS` to fit (thesis: bulk modulus, pump constant, damping).
    estimation, validation : tuple of float, optional
        Segments ``(start, end)`` [s]; :func:`default_segments` when omitted.
    bound_factor : float
        Each parameter stays within ``[theta_0 / bound_factor, theta_0 * bound_factor]`` [-].
    max_evaluations : int
        Largest number of model simulations for the optimiser.
    output_name, input_name : str
        Signal names for the result and its messages.

    Returns
    -------
    PEMResult

    Raises
    ------
    DataError
        NaN or infinite values, a constant offset, mismatched lengths, a non-uniform time base, segments
        outside the log or too short.
    ValueError
        An unknown parameter name.
    """
    from scipy.optimize import least_squares

    names = tuple(parameters)
    unknown = [n for n in names if n not in PARAMETERS]
    if unknown or not names:
        raise VdesignError(f"unknown PEM parameter(s) {unknown}; choose from {sorted(PARAMETERS)}")
    if len(set(names)) != len(names):
        raise VdesignError(f"a PEM parameter is named twice in {list(names)}")
    t = np.asarray(time, dtype=float).ravel()
    u2, y2 = check_io_arrays(offset, position, input_names=[input_name], output_names=[output_name])
    if t.size != u2.shape[0]:
        raise DataError(f"time has {t.size} samples but the signals have {u2.shape[0]}")
    if t.size < 40:
        raise DataError(f"the log has {t.size} samples: too few for prediction-error identification (need 40)")
    steps = np.diff(t)
    dt = float(np.median(steps))
    if not dt > 0 or np.any(np.abs(steps - dt) > 1e-3 * dt):
        raise DataError("time is not uniformly increasing: PEM needs one sample time")
    u, y = u2[:, 0], y2[:, 0]
    est_seg, val_seg = default_segments(t) if estimation is None or validation is None else (estimation, validation)
    est_seg = estimation or est_seg
    val_seg = validation or val_seg
    est = _segment_mask(t, est_seg, "estimation")
    val = _segment_mask(t, val_seg, "validation")

    stroke_half = params.cylinder.stroke / 2.0
    p0 = replace(
        params,
        stator=Stator(travel=max(params.stator.travel, float(np.max(np.abs(u))) * (1 + 1e-9))),
        initial_position=float(np.clip(_rest_position(u, y), -0.99 * stroke_half, 0.99 * stroke_half)),
    )
    theta0 = np.array([_get(p0, n) or PARAMETERS[n].default_guess for n in names], dtype=float)
    upper = theta0 * bound_factor
    n_est = int(np.flatnonzero(est)[-1]) + 1
    n_all = int(max(np.flatnonzero(est)[-1], np.flatnonzero(val)[-1])) + 1
    model = _Model(p0, names, dt, n_est, upper)
    y_est = y[est]
    idx = est[:n_est]
    counter = {"n": 0}
    big = 10.0 * (float(np.ptp(y)) + 1.0)
    x_start = _rest_position(u, y)
    unit = max(float(np.std(np.diff(y))), 1e-9)  # scale of the start-position unknown [m]
    npar = len(names)

    def unpack(q: NDArray) -> tuple[NDArray, float]:
        return theta0 * np.exp(q[:npar]), x_start + unit * float(q[npar])

    def residuals(q: NDArray) -> NDArray:
        counter["n"] += 1
        theta, x0 = unpack(q)
        r = model.output(u[:n_est], theta, x0)[idx] - y_est
        return np.where(np.isfinite(r), r, big)

    def jacobian(q: NDArray) -> NDArray:
        theta, x0 = unpack(q)
        _, j, j0 = model.output_and_jacobian(u[:n_est], theta, x0)
        jq = np.column_stack([j[idx] * theta[None, :], unit * j0[idx]])  # d r / d [log theta, x0 / unit]
        return np.where(np.isfinite(jq), jq, 0.0)

    lim = math.log(bound_factor)
    sol = least_squares(
        residuals,
        np.zeros(npar + 1),
        jac=jacobian,
        bounds=(np.r_[np.full(npar, -lim), -np.inf], np.r_[np.full(npar, lim), np.inf]),
        max_nfev=max_evaluations,
        xtol=1e-10,
        ftol=1e-12,
        gtol=1e-10,
        method="trf",
    )
    theta, x0_hat = unpack(sol.x)
    J = jacobian(sol.x)
    r = sol.fun
    dof = max(r.size - npar - 1, 1)
    s2 = float(r @ r) / dof
    cov = (s2 * np.linalg.pinv(J.T @ J))[:npar, :npar]
    sd_log = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    z95 = 1.959963984540054  # two-sided 95 % normal quantile
    fitted = replace(_with_values(p0, dict(zip(names, theta.tolist(), strict=True))), initial_position=x0_hat)
    sim_model = _Model(fitted, names, dt, n_all, theta * 1.0) if n_all != n_est else model
    y_sim = sim_model.output(u[:n_all], theta, x0_hat)
    fit_e = float(fit_percent(y[est], y_sim[est[:n_all]])[0])
    fit_v = float(fit_percent(y[val], y_sim[val[:n_all]])[0])
    return PEMResult(
        names=names,
        values=theta,
        initial=theta0,
        std=theta * sd_log,
        ci_low=theta * np.exp(-z95 * sd_log),
        ci_high=theta * np.exp(z95 * sd_log),
        covariance=cov,
        params=fitted,
        fit_estimation_pct=fit_e,
        fit_validation_pct=fit_v,
        estimation=(float(est_seg[0]), float(est_seg[1])),
        validation=(float(val_seg[0]), float(val_seg[1])),
        time=t[:n_all],
        measured=y[:n_all],
        simulated=y_sim,
        noise_std=math.sqrt(s2),
        start_position=x0_hat,
        n_evaluations=int(sol.nfev),
        success=bool(sol.success),
        message=str(sol.message),
        output_name=output_name,
        input_name=input_name,
        bound_factor=bound_factor,
    )
