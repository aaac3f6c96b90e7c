"""Identification data: load a logged experiment and check that it can identify a model.

A log is a CSV file with a time column (``time_s`` by default; the name's suffix is the unit, ``time_ms`` is in
milliseconds) and one column per signal. The loader
returns a :class:`LogData` with the inputs ``u`` (N x nu) and outputs ``y`` (N x ny) as float arrays and the
sample time; every defect that would make identification meaningless raises :class:`DataError` with one line
that names the column, the row or the count that is wrong.

Rows are counted from 0 over the data (the header is not a row), as pandas counts them; the message also gives
the line in the file (row + 2).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vdesign.errors import VdesignError

__all__ = ["DataError", "LogData", "load_log", "check_io_arrays", "min_samples", "default_horizon"]


class DataError(VdesignError):
    """Identification data that cannot be used, with a one-line message naming the problem."""


def default_horizon(max_order: int, n_outputs: int) -> int:
    """Default past/future block-row count of the subspace Hankel matrices.

    Parameters
    ----------
    max_order : int
        Largest model order that will be estimated [-].
    n_outputs : int
        Number of outputs ny [-].

    Returns
    -------
    int
        ``max(2 * max_order, ceil((max_order + 1) / ny), 5)`` block rows: the future horizon must give
        ``f * ny > n`` rows to hold an n-dimensional extended observability matrix, and a past horizon of twice
        the order keeps the finite-memory bias of the estimated Kalman states small (it decays like
        ``|eig(A - K C)|**p``).

    Examples
    --------
    >>> default_horizon(10, 2)
    20
    """
    return max(2 * max_order, -(-(max_order + 1) // n_outputs), 5)


def min_samples(order: int, n_inputs: int, n_outputs: int, horizon: int | None = None) -> int:
    """Fewest samples with which subspace identification of a given order is well posed.

    Parameters
    ----------
    order : int
        Model order n (for automatic choice, the largest order tried) [-].
    n_inputs : int
        Number of inputs nu [-].
    n_outputs : int
        Number of outputs ny [-].
    horizon : int, optional
        Block rows p = f of the Hankel matrices; :func:`default_horizon` when omitted.

    Returns
    -------
    int
        ``2 i + 2 r - 1`` with ``i`` the horizon and ``r = 2 i (nu + ny)`` the rows of the stacked data
        matrix: the Hankel matrices then have at least twice as many columns as rows, the least for the
        projections to be estimated from data rather than fitted exactly.

    Examples
    --------
    >>> min_samples(6, 1, 2)
    167
    """
    i = default_horizon(order, n_outputs) if horizon is None else horizon
    rows = 2 * i * (n_inputs + n_outputs)
    return 2 * i + 2 * rows - 1


@dataclass(frozen=True)
class LogData:
    """Sampled input/output data of one experiment, SI units, uniform sample time.

    Attributes
    ----------
    time : ndarray, shape (N,)
        Sample instants [s].
    u : ndarray, shape (N, nu)
        Inputs, one column per input.
    y : ndarray, shape (N, ny)
        Outputs, one column per output.
    dt : float
        Sample time [s].
    input_names, output_names : tuple of str
        Column names of the inputs and outputs.
    """

    time: NDArray[np.float64]
    u: NDArray[np.float64]
    y: NDArray[np.float64]
    dt: float
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.u.shape[0])


#: Significant digits a logged number is trusted to: vdesign's CSV writer keeps nine, as a spreadsheet does
#: about; an output whose span is below its magnitude's ninth digit changes only by rounding.
SIGNIFICANT_DIGITS = 9


def _constant(column: NDArray[np.float64]) -> bool:
    """True when the column's span is at most its magnitude times ``10**-SIGNIFICANT_DIGITS`` (or zero)."""
    span = float(np.ptp(column))
    return span == 0.0 or span <= float(np.max(np.abs(column))) * 10.0**-SIGNIFICANT_DIGITS


def _as_2d(name: str, values: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise DataError(f"{name} must be a 1-D or 2-D array (samples x channels), got {arr.ndim}-D")
    return arr


def check_io_arrays(
    u: ArrayLike,
    y: ArrayLike,
    *,
    order: int | None = None,
    horizon: int | None = None,
    input_names: Sequence[str] | None = None,
    output_names: Sequence[str] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Check identification arrays and return them as float (N x channels) arrays.

    Parameters
    ----------
    u : array_like, shape (N,) or (N, nu)
        Inputs.
    y : array_like, shape (N,) or (N, ny)
        Outputs.
    order : int, optional
        Model order that will be estimated (the largest one when the order is chosen automatically); when
        given, the sample count is checked against :func:`min_samples`.
    horizon : int, optional
        Hankel block rows used for the sample-count check.
    input_names, output_names : sequence of str, optional
        Names used in the messages (``u0, u1, ...`` and ``y0, ...`` by default).

    Returns
    -------
    u, y : ndarray
        2-D float arrays.

    Raises
    ------
    DataError
        Lengths differ, a value is NaN or infinite, an input is constant, an output is constant to
        :data:`SIGNIFICANT_DIGITS` digits, or there are too few samples.

    Examples
    --------
    >>> check_io_arrays([1.0, 2.0, float("nan")], [0.0, 1.0, 2.0])
    Traceback (most recent call last):
    ...
    vdesign.sysid.data.DataError: input 'u0' is NaN or infinite at row 2
    """
    u2 = _as_2d("u", u)
    y2 = _as_2d("y", y)
    unames = list(input_names) if input_names is not None else [f"u{j}" for j in range(u2.shape[1])]
    ynames = list(output_names) if output_names is not None else [f"y{j}" for j in range(y2.shape[1])]
    if len(unames) != u2.shape[1] or len(ynames) != y2.shape[1]:
        raise DataError(
            f"{len(unames)} input and {len(ynames)} output names for {u2.shape[1]} input and "
            f"{y2.shape[1]} output columns"
        )
    if u2.shape[0] != y2.shape[0]:
        raise DataError(f"inputs have {u2.shape[0]} samples but outputs have {y2.shape[0]}")
    for kind, arr, names in (("input", u2, unames), ("output", y2, ynames)):
        bad = ~np.isfinite(arr)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise DataError(f"{kind} {names[col]!r} is NaN or infinite at row {row}")
    for j, name in enumerate(unames):
        if u2.shape[0] > 0 and np.ptp(u2[:, j]) == 0.0:
            raise DataError(f"input {name!r} is constant ({u2[0, j]:g}): it excites nothing")
    for j, name in enumerate(ynames):
        if y2.shape[0] > 0 and _constant(y2[:, j]):
            raise DataError(
                f"output {name!r} is constant ({y2[0, j]:g}) to {SIGNIFICANT_DIGITS} significant digits: "
                "there is no response to fit (an unconnected sensor, or inputs and outputs swapped)"
            )
    if order is not None:
        need = min_samples(order, u2.shape[1], y2.shape[1], horizon)
        if u2.shape[0] < need:
            raise DataError(
                f"{u2.shape[0]} samples are too few for order {order} with {u2.shape[1]} input(s) and "
                f"{y2.shape[1]} output(s): need at least {need}"
            )
    return u2, y2


def load_log(
    path: str | Path | IO[str],
    inputs: Sequence[str],
    outputs: Sequence[str],
    *,
    time_column: str = "time_s",
    order: int | None = None,
    horizon: int | None = None,
    rtol: float = 1e-3,
) -> LogData:
    """Load an experiment log CSV into arrays for identification.

    Parameters
    ----------
    path : str, Path or text file object
        CSV file with a header row.
    inputs : sequence of str
        Input column names, in order.
    outputs : sequence of str
        Output column names, in order.
    time_column : str
        Name of the time column; its suffix is its unit (``time_s``, ``time_ms``), the times are returned in s.
    order : int, optional
        Model order to be estimated; checks that there are enough samples (:func:`min_samples`).
    horizon : int, optional
        Hankel block rows for that check.
    rtol : float
        Largest relative deviation of any time step from the median step before the time base counts as
        non-uniform [-].

    Returns
    -------
    LogData
        Time, inputs, outputs and the sample time (the median step).

    Raises
    ------
    DataError
        Missing file or columns, a column named twice, a row with too many fields, a non-numeric, NaN or
        infinite value, a constant input, a non-increasing or non-uniform time base, or too few samples.

    Examples
    --------
    >>> import io, numpy as np
    >>> text = "time_s,u_V,q_L_min\\n0.00,1,0\\n0.01,2,1\\n0.02,1,3\\n0.03,2,2\\n"
    >>> log = load_log(io.StringIO(text), ["u_V"], ["q_L_min"])
    >>> log.dt, log.u.shape, log.y[:, 0].tolist()
    (0.01, (4, 1), [0.0, 1.0, 3.0, 2.0])
    """
    import pandas as pd

    inputs = list(inputs)
    outputs = list(outputs)
    if not inputs or not outputs:
        raise DataError("name at least one input and one output column")
    wanted = [time_column, *inputs, *outputs]
    seen: set[str] = set()
    for name in wanted:
        if name in seen:
            raise DataError(f"column {name!r} is named twice (time, inputs and outputs must differ)")
        seen.add(name)
    from vdesign.study import StudyError, column_scale, csv_line, read_csv_frame

    try:  # a folder, a binary file, a BOM, a row with a surplus or missing field: one reader for every input CSV
        frame = read_csv_frame(path if isinstance(path, str | Path) else path, "log")
    except StudyError as exc:
        raise DataError(str(exc)) from None
    where = f"{path}: " if isinstance(path, str | Path) else ""  # a file's errors name it
    missing = [name for name in wanted if name not in frame.columns]
    if missing:
        raise DataError(f"{where}column(s) {missing} not in the log; it has {list(frame.columns)}")
    values = {}
    for name in wanted:
        text = frame[name].str.strip()
        numeric = pd.to_numeric(text, errors="coerce")
        is_nan_text = text.str.lower().isin(["nan", ""])
        bad_text = numeric.isna() & ~is_nan_text
        if bad_text.any():
            row = int(np.flatnonzero(bad_text.to_numpy())[0])
            raise DataError(
                f"{where}column {name!r} has non-numeric value {text.iloc[row]!r} at row {row} "
                f"(file line {csv_line(frame, row)})"
            )
        arr = numeric.to_numpy(dtype=float)
        bad = ~np.isfinite(arr)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise DataError(
                f"{where}column {name!r} is NaN, infinite or empty at row {row} (file line {csv_line(frame, row)})"
            )
        values[name] = arr
    try:
        scale = column_scale(time_column, "s", f"{where}time column")
    except StudyError as exc:
        raise DataError(str(exc)) from None
    if scale is None:
        raise DataError(f"{where}time column {time_column!r} carries no unit: name it with one (time_s, time_ms)")
    time = values[time_column] * scale
    if time.size < 2:
        raise DataError(f"{where}the log has {time.size} row(s): too few to identify anything")
    steps = np.diff(time)
    if np.any(steps <= 0):
        row = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise DataError(
            f"{where}time column {time_column!r} does not increase at row {row} (file line {csv_line(frame, row)})"
        )
    # differences of logged times carry the log's decimal rounding (0.0010000000000000009): the sample time is
    # the median step to 12 significant digits, far inside the uniformity tolerance checked below
    dt = float(f"{float(np.median(steps)):.12g}")
    dev = np.abs(steps - dt) > rtol * dt
    if dev.any():
        row = int(np.flatnonzero(dev)[0]) + 1
        raise DataError(
            f"{where}time column {time_column!r} is not uniform: step {steps[row - 1]:.6g} s at row {row} "
            f"(file line {csv_line(frame, row)}) differs from the sample time {dt:.6g} s"
        )
    u, y = check_io_arrays(
        np.column_stack([values[n] for n in inputs]),
        np.column_stack([values[n] for n in outputs]),
        order=order,
        horizon=horizon,
        input_names=inputs,
        output_names=outputs,
    )
    return LogData(time=time, u=u, y=y, dt=dt, input_names=tuple(inputs), output_names=tuple(outputs))
