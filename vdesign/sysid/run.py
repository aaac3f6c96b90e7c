"""``vdesign identify``: identify a model from a logged experiment, as one library call.

:func:`run_identify` loads the log, runs the chosen method and validates the model; the CLI writes what the
returned :class:`IdentifyResult` gives (``model.toml``, ``fit.csv``, a plot) and prints its headline.

- ``method="pem"`` (gray box, thesis chapter IV): the study supplies everything known about the rig
  (geometry, mass, volumes, precharge) and the initial guesses (its ``[fluid] effective_bulk_modulus``,
  ``[pump] pump_constant``, ``[load] viscous``); the log's input is the stator offset and its output the
  position, by default the columns ``vdesign simulate`` writes (``offset_mm``, ``position_mm``: in mm, a
  ``_m`` column is taken in metres). See :mod:`vdesign.sysid.pem`.
- ``method="subspace"`` (black box, LQG paper section 3): every column but ``time_s`` is an input or an
  output; by default the first column after time is the input and the others the outputs. ``model.toml``
  holds the innovations model in the columns' own units (a ``[plant] type = "statespace"`` study reads it
  with ``model = "model.toml"``). See :mod:`vdesign.sysid.subspace`.

Bad data raise :class:`~vdesign.sysid.data.DataError` with one line naming the problem.

This module is the study-facing entry of the identification layer: it reads a study through
:mod:`vdesign.assemble` (imported when a study is given).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from vdesign.display import Displayed
from vdesign.errors import VdesignError
from vdesign.sysid.data import DataError, LogData, load_log
from vdesign.sysid.pem import PARAMETERS, PEMResult, identify_pem
from vdesign.sysid.subspace import SubspaceResult, identify_subspace
from vdesign.sysid.validation import ResidualTest, estimate_initial_state, fit_percent, residual_test

__all__ = ["IdentifyResult", "run_identify", "model_toml_text", "PEM_COLUMNS"]

#: Default pem log columns: what ``vdesign simulate`` writes (input, output).
PEM_COLUMNS = ("offset_mm", "position_mm")

_LENGTH_SUFFIX = {"_mm": 1e-3, "_m": 1.0}


#: Lowest validation FIT [%] of a published model: 0 % is the constant model (the output's mean) of the FIT's own
#: definition (Ljung, *System Identification*, 2nd ed., sec. 16.6, the "fit" of ``compare``); a model at or below
#: it explains none of the output's variation.
FIT_FLOOR_PCT = 0.0


def toml_string(text: str) -> str:
    """``text`` as a TOML basic string, escaped by tomli-w (a newline, quote or control character stays inside).

    Examples
    --------
    >>> print(toml_string('log\\n[pump]"x".csv'))
    "log\\n[pump]\\"x\\".csv"
    """
    import tomli_w

    return tomli_w.dumps({"v": text}).removeprefix("v = ").rstrip("\n")


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return toml_string(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"cannot write the non-finite number {v!r} to TOML")
        return repr(v)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def model_toml_text(model: dict[str, Any], comments: Sequence[str] = ()) -> str:
    """A flat TOML document of plain numbers, strings and (nested) lists, matrices one row per line.

    Examples
    --------
    >>> print(model_toml_text({"order": 1, "A": [[0.5]], "outputs": ["y"]}, ["# demo"]), end="")
    # demo
    order = 1
    A = [
        [0.5],
    ]
    outputs = ["y"]
    """
    lines = list(comments)
    for key, value in model.items():
        if isinstance(value, list) and value and isinstance(value[0], list):
            lines.append(f"{key} = [")
            lines += [f"    {_toml_value(row)}," for row in value]
            lines.append("]")
        else:
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True, repr=False)
class IdentifyResult(Displayed):
    """What ``vdesign identify`` reports: the model, its validation and the data it came from.

    Attributes
    ----------
    method : str
        ``"pem"`` or ``"subspace"``.
    data_path : str
        The log file.
    log : LogData
        The loaded log (in the file's units).
    time : ndarray, shape (M,)
        Times of the compared signals [s].
    measured, simulated : ndarray, shape (M, ny)
        Measured and simulated outputs in the log's units (pem: the whole log up to the later segment;
        subspace: the validation part).
    fit_pct : ndarray, shape (ny,)
        Validation FIT of the simulated outputs [%].
    residuals : ResidualTest
        Whiteness and input-independence of the validation residuals (subspace: one-step prediction errors;
        pem: output errors).
    pem : PEMResult or None
    subspace : SubspaceResult or None
    """

    method: str
    data_path: str
    log: LogData
    time: NDArray[np.float64]
    measured: NDArray[np.float64]
    simulated: NDArray[np.float64]
    fit_pct: NDArray[np.float64]
    residuals: ResidualTest
    pem: PEMResult | None = None
    subspace: SubspaceResult | None = None

    @property
    def output_names(self) -> tuple[str, ...]:
        """Output column names."""
        return self.log.output_names

    def failures(self) -> tuple[str, ...]:
        """Why the model is no model of the log (empty when it is one): a validation FIT at or below
        :data:`FIT_FLOOR_PCT`, or pem parameters left on the edge of their search range."""
        out = [
            f"validation FIT of {name!r} is {fit:.4g} %, at or below {FIT_FLOOR_PCT:g} % (no better than the "
            "output's mean)"
            for name, fit in zip(self.output_names, self.fit_pct, strict=True)
            if not fit > FIT_FLOOR_PCT
        ]
        if self.pem is not None and self.pem.at_bounds:
            out.append(
                f"{', '.join(self.pem.at_bounds)} ended on the edge of the search range (a factor "
                f"{self.pem.bound_factor:g} from the study's guess): the log does not determine "
                f"{'it' if len(self.pem.at_bounds) == 1 else 'them'}"
            )
        return tuple(out)

    @property
    def ok(self) -> bool:
        """True when :meth:`failures` is empty."""
        return not self.failures()

    def model_toml(self) -> str:
        """``model.toml``: pem, the identified values as study sections with units; subspace, the matrices."""
        if self.pem is not None:
            return self.pem.to_toml()
        assert self.subspace is not None
        s = self.subspace
        fits = ", ".join(f"{toml_string(n)} {f:.2f} %" for n, f in zip(self.output_names, self.fit_pct, strict=True))
        comments = [
            "# Innovations model x+ = A x + B (u - u_offset) + K e, y = C x + D (u - u_offset) + y_offset + e",
            f"# identified by vdesign identify --method subspace from {toml_string(Path(self.data_path).name)}",
            f"# validation FIT {fits}; sample_time in s; signals in the log's units",
            '# use it in a study: [plant] type = "statespace", model = "model.toml"',
        ]
        return model_toml_text(s.to_dict(), comments)

    def fit_frame(self):  # -> pandas.DataFrame
        """``fit.csv``.

        Subspace: one row per candidate order (``order``, ``singular_value`` of the weighted Hankel matrix,
        ``fit_sim_<y>_pct``, ``fit_pred_<y>_pct``, ``gap_order``, ``chosen``) plus, on the chosen row, the
        residual tests (``whiteness_<y>``, ``white_<y>``, ``independence_<y>``, ``independent_<y>``).
        Pem: one row per segment (``segment``, ``start_s``, ``end_s``, ``samples``, ``fit_<y>_pct``) with the
        residual tests on the validation row, then the parameters (:meth:`PEMResult.to_frame`) after it
        (``parameter``, ``value``, ...).
        """
        import pandas as pd

        res = self.residuals
        tests: dict[str, Any] = {}
        for i, name in enumerate(self.output_names):
            tests[f"whiteness_{name}"] = float(res.whiteness_stat[i])
            tests[f"white_{name}"] = bool(res.white[i])
            tests[f"independence_{name}"] = float(np.max(res.independence_stat[i]))
            tests[f"independent_{name}"] = bool(np.all(res.independent[i]))
        if self.subspace is not None:
            frame = self.subspace.to_frame()
            for key, value in tests.items():
                frame[key] = [value if c else None for c in frame["chosen"]]
            return frame
        assert self.pem is not None
        p = self.pem
        name = self.output_names[0]
        rows = []
        for seg, (t0, t1), fit in (
            ("estimation", p.estimation, p.fit_estimation_pct),
            ("validation", p.validation, p.fit_validation_pct),
        ):
            samples = int(np.sum((p.time >= t0 - 1e-9) & (p.time <= t1 + 1e-9)))
            row: dict[str, Any] = {"segment": seg, "start_s": t0, "end_s": t1, "samples": samples}
            row[f"fit_{name}_pct"] = fit
            if seg == "validation":
                row.update(tests)
            rows.append(row)
        return pd.concat([pd.DataFrame(rows), p.to_frame()], ignore_index=True)

    def _display_items(self) -> dict[str, Any]:
        return self.headline()  # the numbers the CLI prints: repr stays one line, not the arrays and tables

    def headline(self) -> dict[str, Any]:
        """A few numbers for the CLI's table (plain floats, ints, strings and bools)."""
        out: dict[str, Any] = {"method": self.method, "samples": self.log.n_samples, "sample_time_s": self.log.dt}
        if self.subspace is not None:
            out["order"] = self.subspace.order
            out["gap_order"] = self.subspace.gap_order
        if self.pem is not None:
            for i, name in enumerate(self.pem.names):
                spec = PARAMETERS[name]
                out[f"{name}_{spec.column_unit}"] = float(self.pem.values[i] / spec.display_scale)
            out["fit_estimation_pct"] = self.pem.fit_estimation_pct
        for name, fit in zip(self.output_names, self.fit_pct, strict=True):
            out[f"fit_{name}_pct"] = float(fit)
        out["residuals_white"] = bool(np.all(self.residuals.white))
        out["residuals_independent"] = bool(np.all(self.residuals.independent))
        return out

    def plot(self, path: str | Path) -> None:
        """Measured vs simulated outputs (pem: the estimation and validation segments shaded) to ``path``."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        ny = self.measured.shape[1]
        fig = Figure(figsize=(8.0, 2.6 * ny + 0.8), layout="constrained")
        FigureCanvasAgg(fig)
        axes: Any = np.atleast_1d(fig.subplots(ny, 1, sharex=True))  # type: ignore[call-overload]
        for j, ax in enumerate(axes):
            ax.plot(self.time, self.measured[:, j], color="0.3", lw=1.0, label="measured")
            ax.plot(self.time, self.simulated[:, j], lw=1.2, label=f"simulated (FIT {self.fit_pct[j]:.1f} %)")
            ax.set_ylabel(self.output_names[j])
            ax.grid(True, alpha=0.3)
            ax.legend(loc="upper right", fontsize="small")
            if self.pem is not None:
                ax.axvspan(*self.pem.estimation, color="tab:blue", alpha=0.08, label="estimation")
                ax.axvspan(*self.pem.validation, color="tab:green", alpha=0.08, label="validation")
        axes[-1].set_xlabel("time [s]")
        what = f"order {self.subspace.order}" if self.subspace is not None else "gray box"
        axes[0].set_title(f"{Path(self.data_path).name}: {self.method} ({what}), validation")
        fig.savefig(path, dpi=120)


def _header(path: str | Path) -> list[str]:
    from vdesign.study import StudyError, read_csv_frame

    try:  # the one input-CSV reader: a folder, binary file or ragged row is a one-line error naming the file
        frame = read_csv_frame(Path(path), "log")
    except StudyError as exc:
        raise DataError(str(exc)) from None
    return list(frame.columns)


def _columns(
    header: list[str], inputs: Sequence[str] | None, outputs: Sequence[str] | None, time_column: str
) -> tuple[list[str], list[str]]:
    """Subspace columns: the named ones, else every other column; default first after time = input."""
    if time_column not in header:
        raise DataError(f"time column {time_column!r} not in the log; it has {header}")
    rest = [c for c in header if c != time_column]
    if inputs is None and outputs is None:
        if len(rest) < 2:
            raise DataError(
                f"the log has {len(rest)} signal column(s) besides {time_column!r}: need an input and an output"
            )
        return rest[:1], rest[1:]
    ins = list(inputs) if inputs is not None else [c for c in rest if c not in (outputs or [])]
    outs = list(outputs) if outputs is not None else [c for c in rest if c not in ins]
    if not ins or not outs:
        raise DataError(f"no {'input' if not ins else 'output'} column left in {rest}: name them with inputs/outputs")
    return ins, outs


def _length_scale(name: str) -> float:
    from vdesign.study import StudyError, column_scale

    need = f"column {name!r}: pem needs a length, its unit in the name (in mm or m: *_mm, *_m; any length unit)"
    try:
        scale = column_scale(name, "m", "pem column")
    except StudyError:
        raise DataError(need) from None
    if scale is None:
        raise DataError(need)
    return scale


def _time_column(header: list[str], given: str | None, path: str | Path) -> str:
    """The log's time column: the one given, else the one column named ``time_<unit>`` with a time unit."""
    from vdesign.study import StudyError, column_scale

    if given is not None:
        return given
    found = []
    for name in header:
        if name.startswith("time_"):
            try:
                if column_scale(name, "s", "time column") is not None:
                    found.append(name)
            except StudyError:
                continue
    if len(found) != 1:
        raise DataError(
            f"{path}: the log needs one time column named time_<unit> (time_s, time_ms); it has "
            f"{found if found else header}"
        )
    return found[0]


def _order(order: int | str) -> int | Literal["auto"]:
    if isinstance(order, str):
        if order == "auto":
            return "auto"
        if not order.isdigit():
            raise VdesignError(f"order must be a positive integer or 'auto', got {order!r}")
        order = int(order)
    if int(order) < 1:
        raise VdesignError(f"order must be a positive integer or 'auto', got {order!r}")
    return int(order)


def run_identify(
    data_path: str | Path,
    method: str,
    study: Any = None,
    order: int | str = "auto",
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    *,
    time_column: str | None = None,
    max_order: int = 10,
    parameters: Sequence[str] | None = None,
    integrating: bool = False,
) -> IdentifyResult:
    """Identify a model from a logged experiment (the CLI's ``vdesign identify``).

    Parameters
    ----------
    data_path : str or Path
        CSV log with a time column (``time_s``, ``time_ms``).
    method : {"pem", "subspace"}
        Gray-box prediction error on the pump-cylinder plant, or black-box subspace.
    study : Study, str or Path, optional
        pem only (required there): the rig and the initial guesses.
    order : int, str or "auto"
        subspace only: model order, or ``"auto"`` (information criterion of the validation innovations, see
        :func:`~vdesign.sysid.subspace.identify_subspace`).
    inputs, outputs : sequence of str, optional
        Log columns. pem: one each, default ``offset_mm`` and ``position_mm``. subspace: default the first
        column after time is the input and the rest are outputs; naming one side makes the other the rest.
    time_column : str, optional
        Time column, its unit the name's suffix; default the one column named ``time_<unit>``.
    max_order : int
        subspace: largest order scored (raised to ``order`` when that is larger).
    parameters : sequence of str, optional
        pem: names of :data:`vdesign.sysid.pem.PARAMETERS` to fit (bulk modulus, pump constant and
        damping by default).
    integrating : bool
        subspace: the plant integrates, so orders with poles on or outside the unit circle stay candidates of
        the automatic order choice.

    Returns
    -------
    IdentifyResult

    Raises
    ------
    DataError
        Bad data: missing file or column, NaN, a constant input, too few samples, a non-uniform time base.
    vdesign.study.StudyError
        pem without a study, or a study whose plant is not the pump-cylinder.
    ValueError
        An unknown method or order.
    """
    path = str(data_path)
    if method not in ("pem", "subspace"):
        raise VdesignError(f"unknown identification method {method!r} (pem, subspace)")
    time_column = _time_column(_header(path), time_column, path)
    if method == "subspace":
        return _run_subspace(path, _order(order), inputs, outputs, time_column, max_order, integrating)
    if method == "pem":
        return _run_pem(path, study, inputs, outputs, time_column, parameters)
    raise VdesignError(f"unknown identification method {method!r} (pem, subspace)")


def _run_subspace(
    path: str,
    order: int | Literal["auto"],
    inputs: Sequence[str] | None,
    outputs: Sequence[str] | None,
    time_column: str,
    max_order: int,
    integrating: bool = False,
) -> IdentifyResult:
    ins, outs = _columns(_header(path), inputs, outputs, time_column)
    top = max(max_order, order) if isinstance(order, int) else max_order
    log = load_log(path, ins, outs, time_column=time_column)
    res = identify_subspace(
        log.u,
        log.y,
        log.dt,
        order=order,
        max_order=top,
        integrating=integrating,
        input_names=log.input_names,
        output_names=log.output_names,
    )
    k0 = res.n_estimation
    u_v, y_v = log.u[k0:], log.y[k0:]
    du, dy = u_v - res.u_offset, y_v - res.y_offset
    x0 = estimate_initial_state(res.A, res.B, res.C, res.D, du, dy)
    y_sim = res.simulate(u_v, x0)
    e = y_v - res.predict(u_v, y_v, x0)
    max_lag = int(min(25, max(1, (e.shape[0] - 3) // 2 - 1)))
    tests = residual_test(e, u_v, max_lag=max_lag, output_names=log.output_names, input_names=log.input_names)
    return IdentifyResult(
        method="subspace",
        data_path=path,
        log=log,
        time=log.time[k0:],
        measured=y_v,
        simulated=y_sim,
        fit_pct=fit_percent(y_v, y_sim),
        residuals=tests,
        subspace=res,
    )


def _run_pem(
    path: str,
    study: Any,
    inputs: Sequence[str] | None,
    outputs: Sequence[str] | None,
    time_column: str,
    parameters: Sequence[str] | None,
) -> IdentifyResult:
    from vdesign.assemble import plant_from_study
    from vdesign.plants.pump_cylinder import PumpCylinderParams
    from vdesign.study import StudyError, load_study

    if study is None:
        raise StudyError("identify --method pem needs a study (--study): the rig's geometry, mass and initial guesses")
    if isinstance(study, (str, Path)):
        study = load_study(study)
    ins = list(inputs) if inputs is not None else [PEM_COLUMNS[0]]
    outs = list(outputs) if outputs is not None else [PEM_COLUMNS[1]]
    if len(ins) != 1 or len(outs) != 1:
        raise DataError(f"pem takes one input (stator offset) and one output (position), got {ins} and {outs}")
    _, params = plant_from_study(study)
    if not isinstance(params, PumpCylinderParams):
        raise StudyError(f"plant.type: pem identifies the pump-cylinder plant, not {study.plant.type!r}")
    log = load_log(path, ins, outs, time_column=time_column)
    su, sy = _length_scale(ins[0]), _length_scale(outs[0])
    res = identify_pem(
        log.time,
        log.u[:, 0] * su,
        log.y[:, 0] * sy,
        params,
        parameters=tuple(parameters) if parameters is not None else ("bulk_modulus", "pump_constant", "damping"),
        output_name=outs[0],
        input_name=ins[0],
    )
    t = res.time
    val = (t >= res.validation[0] - 1e-9) & (t <= res.validation[1] + 1e-9)
    e = (res.measured - res.simulated)[val]
    max_lag = int(min(25, max(1, (e.size - 3) // 2 - 1)))
    tests = residual_test(
        e[:, None], log.u[: t.size][val], max_lag=max_lag, output_names=log.output_names, input_names=log.input_names
    )
    return IdentifyResult(
        method="pem",
        data_path=path,
        log=log,
        time=t,
        measured=(res.measured / sy)[:, None],
        simulated=(res.simulated / sy)[:, None],
        fit_pct=np.array([res.fit_validation_pct]),
        residuals=tests,
        pem=res,
    )
