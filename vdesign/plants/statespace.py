"""Identified discrete-time state-space plant (``[plant] type = "statespace"``).

The innovations model of the LQG paper (eqs 1-2), as :func:`vdesign.sysid.identify_subspace` writes
it to ``model.toml``::

    x[k+1] = A x[k] + B (u[k] - u_offset)            (+ K e[k], the noise model, not simulated)
    y[k]   = C x[k] + D (u[k] - u_offset) + y_offset

States are deviations from the operating point; ``u`` and ``y`` are absolute, in the model's own units (the
log's columns: V, L/min, bar ...), not SI. The plant is *discrete*: a :class:`DiscretePlant` carries the
exact one-sample update ``update(x, u, params)`` and its ``sample_time``, and the simulator steps it exactly
once per control period (the control rate must equal ``1 / sample_time``). Its ``f`` is the rate
``((A - I) x + B du) / dt`` whose single Euler step over the sample time is that update, for code that
needs a continuous-time rate; it is not a continuous-time model of the plant.

Outputs (plant contract): ``position`` is the *tracked* output ``y[tracked]`` in model units (what the
simulator compares with the trajectory, which is therefore in the same units), ``offset`` is the input
``u``, ``y0 .. y{ny-1}`` are all outputs; ``velocity``, ``acceleration``, pressures and ``pump_flow`` are NaN.

Examples
--------
>>> p = statespace_params(A=[[0.9]], B=[[0.1]], C=[[1.0]], sample_time=0.01)
>>> x1 = STATESPACE.update(STATESPACE.initial_state(p), 1.0, p)
>>> x1.tolist(), float(STATESPACE.outputs(x1, 1.0, p)["position"])
([0.1], 0.1)
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vdesign.plants import Plant
from vdesign.symbolic import is_symbolic

__all__ = ["StateSpaceParams", "statespace_params", "load_model_file", "DiscretePlant", "STATESPACE"]


@dataclass(frozen=True, eq=False)
class StateSpaceParams:
    """A discrete innovations model (matrices in the model's units).

    Parameters
    ----------
    A, B, C, D : ndarray
        Shapes (n, n), (n, nu), (ny, n), (ny, nu).
    K : ndarray or None
        Innovations gain (n, ny); the LQG controller's Kalman predictor gain.
    sample_time : float
        ``dt`` [s].
    u_offset, y_offset : ndarray
        Operating point (nu,), (ny,) [model units].
    noise_covariance : ndarray or None
        Innovations covariance ``Re`` (ny, ny).
    input_names, output_names : tuple of str
        Signal names (the log's columns).
    tracked : int
        Output reported as ``position`` (the one the trajectory is for).
    input_limit : float
        Largest ``|u|`` for open-loop clipping and the saturation statistics [model units].
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    K: NDArray[np.float64] | None
    sample_time: float
    u_offset: NDArray[np.float64]
    y_offset: NDArray[np.float64]
    noise_covariance: NDArray[np.float64] | None = None
    input_names: tuple[str, ...] = ()
    output_names: tuple[str, ...] = ()
    tracked: int = 0
    input_limit: float = float("inf")
    extra: dict[str, Any] = field(default_factory=dict)
    input_unit: str = ""
    output_unit: str = ""

    @property
    def order(self) -> int:
        """State dimension n."""
        return int(self.A.shape[0])


def _matrix(name: str, value: ArrayLike | None, shape: tuple[int | None, int | None]) -> NDArray[np.float64]:
    try:
        arr = np.atleast_2d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"{name} is not a numeric matrix (rows of equal length)") from None
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a matrix, got {arr.ndim} dimensions")
    for axis, want in enumerate(shape):
        if want is not None and arr.shape[axis] != want:
            raise ValueError(f"{name} has shape {arr.shape}, expected {'rows' if axis == 0 else 'columns'} = {want}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} has a NaN or infinite entry")
    return arr


def statespace_params(
    A: ArrayLike,
    B: ArrayLike,
    C: ArrayLike,
    sample_time: float,
    D: ArrayLike | None = None,
    K: ArrayLike | None = None,
    *,
    u_offset: ArrayLike | None = None,
    y_offset: ArrayLike | None = None,
    noise_covariance: ArrayLike | None = None,
    input_names: Sequence[str] = (),
    output_names: Sequence[str] = (),
    tracked: int = 0,
    input_limit: float = float("inf"),
) -> StateSpaceParams:
    """Checked :class:`StateSpaceParams`; a ValueError names the matrix whose shape or values are wrong.

    Parameters
    ----------
    A, B, C : array_like
        Model matrices.
    sample_time : float
        [s], positive.
    D, K : array_like, optional
        Feedthrough (zero by default) and innovations gain.
    u_offset, y_offset : array_like, optional
        Operating point (zero by default).
    noise_covariance : array_like, optional
        ``Re``.
    input_names, output_names : sequence of str
        Names (``u0``.., ``y0``.. by default).
    tracked : int
        Index of the output reported as ``position``.
    input_limit : float
        Largest ``|u|``.

    Returns
    -------
    StateSpaceParams
    """
    A_ = _matrix("A", A, (None, None))
    n = A_.shape[0]
    if A_.shape[1] != n:
        raise ValueError(f"A must be square, got shape {A_.shape}")
    B_ = _matrix("B", B, (n, None))
    C_ = _matrix("C", C, (None, n))
    nu, ny = B_.shape[1], C_.shape[0]
    D_ = np.zeros((ny, nu)) if D is None else _matrix("D", D, (ny, nu))
    K_ = None if K is None else _matrix("K", K, (n, ny))
    Re = None if noise_covariance is None else _matrix("noise_covariance", noise_covariance, (ny, ny))
    if not sample_time > 0:
        raise ValueError(f"sample_time must be positive, got {sample_time!r}")
    uo = np.zeros(nu) if u_offset is None else np.asarray(u_offset, dtype=float).reshape(-1)
    yo = np.zeros(ny) if y_offset is None else np.asarray(y_offset, dtype=float).reshape(-1)
    if uo.size != nu or yo.size != ny:
        raise ValueError(f"u_offset has {uo.size} and y_offset {yo.size} entries for {nu} input(s), {ny} output(s)")
    if not 0 <= tracked < ny:
        raise ValueError(f"tracked output {tracked} out of range for {ny} output(s)")
    return StateSpaceParams(
        A=A_,
        B=B_,
        C=C_,
        D=D_,
        K=K_,
        sample_time=float(sample_time),
        u_offset=uo,
        y_offset=yo,
        noise_covariance=Re,
        input_names=tuple(input_names) or tuple(f"u{j}" for j in range(nu)),
        output_names=tuple(output_names) or tuple(f"y{i}" for i in range(ny)),
        tracked=int(tracked),
        input_limit=float(input_limit),
    )


def load_model_file(path: str | Path) -> dict[str, Any]:
    """Read a ``model.toml`` (from :meth:`vdesign.sysid.run.IdentifyResult.model_toml`) into keyword
    arguments of :func:`statespace_params`.

    Raises
    ------
    FileNotFoundError, ValueError
        Missing file, invalid TOML or missing matrices (the message names the file and the key).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such model file")
    try:
        data = tomllib.loads(path.read_bytes().decode("utf-8-sig"))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path.name}: not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path.name}: not a text file") from None
    except RecursionError:
        raise ValueError(f"{path.name}: tables or arrays nested too deep") from None
    missing = [k for k in ("A", "B", "C", "sample_time") if k not in data]
    if missing:
        raise ValueError(f"{path.name}: the model needs {', '.join(missing)}")
    return {
        "A": data["A"],
        "B": data["B"],
        "C": data["C"],
        "sample_time": float(data["sample_time"]),
        "D": data.get("D"),
        "K": data.get("K"),
        "u_offset": data.get("u_offset"),
        "y_offset": data.get("y_offset"),
        "noise_covariance": data.get("noise_covariance"),
        "input_names": tuple(data.get("inputs", ())),
        "output_names": tuple(data.get("outputs", ())),
    }


def _affine(M: NDArray, x: Any, N: NDArray, u: Any, p: StateSpaceParams, c: NDArray) -> Any:
    """``M x + N (u - u_offset) + c`` for numpy or CasADi ``x`` and ``u`` (a scalar when nu = 1)."""
    if is_symbolic(x) or is_symbolic(u):
        import casadi as ca

        xs = x if is_symbolic(x) else ca.DM(np.asarray(x, dtype=float).reshape(-1))
        us = u if is_symbolic(u) else ca.DM(np.asarray(u, dtype=float).reshape(-1))
        return ca.mtimes(ca.DM(M), xs) + ca.mtimes(ca.DM(N), us - ca.DM(p.u_offset)) + ca.DM(c)
    du = np.asarray(u, dtype=float).reshape(-1) - p.u_offset
    return M @ np.asarray(x, dtype=float).reshape(-1) + N @ du + c


def update(x: Any, u: Any, p: StateSpaceParams) -> Any:
    """One sample: ``A x + B (u - u_offset)``."""
    return _affine(p.A, x, p.B, u, p, np.zeros(p.order))


def f(t: Any, x: Any, u: Any, p: StateSpaceParams) -> Any:
    """``(update(x, u) - x) / dt`` (module docstring: not a continuous-time model)."""
    return (update(x, u, p) - x) / p.sample_time


def outputs(x: Any, u: Any, p: StateSpaceParams) -> dict[str, Any]:
    """``y = C x + D (u - u_offset) + y_offset`` as ``y0..``; ``position`` = tracked output; ``offset`` = u."""
    y = _affine(p.C, x, p.D, u, p, p.y_offset)
    nan = float("nan")
    out: dict[str, Any] = {
        "position": y[p.tracked],
        "velocity": nan,
        "acceleration": nan,
        "offset": u,
        "pressure_a": nan,
        "pressure_b": nan,
        "pump_flow": nan,
    }
    for i in range(p.C.shape[0]):
        out[f"y{i}"] = y[i]
    return out


@dataclass(frozen=True)
class DiscretePlant(Plant):
    """A :class:`~vdesign.plants.Plant` that is discrete in time: the simulator steps ``update`` exactly.

    Parameters
    ----------
    sample_time : callable
        ``sample_time(params) -> float`` [s].
    update : callable
        ``update(x, u, params) -> x_next`` over one sample, numpy or CasADi.
    """

    sample_time: Callable[[Any], float] = lambda p: float("nan")
    update: Callable[[Any, Any, Any], Any] = lambda x, u, p: x


STATESPACE = DiscretePlant(
    name="statespace",
    f=f,
    state_names=lambda p: tuple(f"x{i}" for i in range(p.order)),
    state_scale=lambda p: np.ones(p.order),
    initial_state=lambda p: np.zeros(p.order),
    outputs=outputs,
    power_terms=lambda x, u, p: {},
    input_delay=lambda p: 0.0,
    input_limit=lambda p: p.input_limit,
    sample_time=lambda p: p.sample_time,
    update=update,
)
