"""Sweeps: a study repeated over a grid of dotted-key values or a table of cases, resumable and parallel.

The sweep's schedule is its points (:func:`grid_points` over ``[sweep] axes``, :func:`case_points` from a cases
CSV, :func:`epsilon_points` between two objectives), each the base study with some keys replaced; the batch
engine (:mod:`vdesign.batch.engine`) runs them on an executor, journaled and resumable, with an evaluator of
:mod:`vdesign.batch.evaluators` (``design``: the full design + verification; ``pump``: the pump summary).
:func:`run_sweep` gathers the rows into a :class:`SweepResult` (its Pareto front over the objectives), and
:func:`write_sweep` writes the CSVs atomically.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign.batch.engine import Point, apply_inputs, distinct_key, journal_keys, point_key, reusable_rows, run_points
from vdesign.batch.evaluators import output_columns
from vdesign.display import Displayed
from vdesign.errors import VdesignError, VdesignWarning

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from vdesign.batch.executors import Executor

__all__ = [
    "SweepResult",
    "grid_points",
    "case_points",
    "epsilon_points",
    "run_sweep",
    "plan_sweep",
    "write_sweep",
]

JOURNAL = "sweep_journal.jsonl"
#: Requirement keys that bound an objective (the epsilon-constraint schedule): one front over all their values.
OBJECTIVE_BOUNDS = ("requirements.max_input_energy",)


def _axis_values(path: str, spec: Any) -> list[Any]:
    """An axis as a list: values as given, or ``{start, stop, count[, scale]}`` with units on start/stop."""
    if isinstance(spec, list):
        if not spec:
            raise VdesignError(f"sweep.axes.{path}: needs at least one value")
        return spec
    if isinstance(spec, dict):
        unknown = set(spec) - {"start", "stop", "count", "scale"}
        if unknown:
            raise VdesignError(f"sweep.axes.{path}.{sorted(unknown)[0]}: unknown key (start, stop, count, scale)")
        if not {"start", "stop", "count"} <= set(spec):
            raise VdesignError(f"sweep.axes.{path}: a range needs start, stop and count")
        count = spec["count"]
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            shown = str(count).lower() if isinstance(count, bool) else repr(count)
            raise VdesignError(f"sweep.axes.{path}.count: must be a whole number >= 1, got {shown}")
        from vdesign.units import UnitError, quantity, registry

        ureg = registry()
        ends = {}
        for end in ("start", "stop"):
            value = spec[end]
            if isinstance(value, bool) or not isinstance(value, str | int | float):
                raise UnitError(f"sweep.axes.{path}.{end}: expected a number or a quantity, got {value!r}")
            try:  # strings through the one safe parser (look-alike minus signs, bounded work)
                ends[end] = ureg.Quantity(quantity(value)) if isinstance(value, str) else ureg.Quantity(float(value))
            except (UnitError, OverflowError) as exc:
                raise UnitError(f"sweep.axes.{path}.{end}: {exc}") from None
        start, stop = ends["start"], ends["stop"]
        try:
            stop_m = stop.to(start.units).magnitude
        except Exception as exc:  # pint raises many types
            raise UnitError(f"sweep.axes.{path}: cannot use start/stop ({exc})") from None
        import numpy as np

        scale = spec.get("scale", "linear")
        if scale == "log":
            if start.magnitude <= 0 or stop_m <= 0:
                raise VdesignError(f"sweep.axes.{path}: a log range needs positive start and stop")
            mags = np.geomspace(start.magnitude, stop_m, count)
        elif scale == "linear":
            mags = np.linspace(start.magnitude, stop_m, count)
        else:
            raise VdesignError(f"sweep.axes.{path}.scale: must be 'linear' or 'log', got {scale!r}")
        unit = format(start.units, "~")
        return [f"{m:.12g} {unit}" if unit else float(m) for m in mags]
    return [spec]


def grid_points(base: dict[str, Any], axes: dict[str, Any]) -> list[Point]:
    """Every combination of the axes' values (the first axis varies slowest)."""
    paths = list(axes)
    values = [_axis_values(p, axes[p]) for p in paths]
    points = []
    seen: dict[str, int] = {}
    for index, combo in enumerate(itertools.product(*values)):
        inputs = tuple(zip(paths, combo, strict=True))
        points.append(Point(index, inputs, distinct_key(base, inputs, seen)))
    return points


def case_points(base: dict[str, Any], path: str | Path) -> list[Point]:
    """One point per row of a cases CSV whose headers are dotted keys, units in brackets: ``key [Hz]``."""
    from vdesign.study import csv_line, read_csv_frame

    path = Path(path)
    frame = read_csv_frame(path, "cases file")  # every row as many fields as the header, named by line
    if frame.empty:
        raise VdesignError(f"{path}: no cases (the file has a header but no rows)")
    columns = []
    for header in frame.columns:
        text = str(header).strip()
        unit = ""
        if text.endswith("]") and "[" in text:
            text, unit = text[:-1].split("[", 1)
            text, unit = text.strip(), unit.strip()
        if "." not in text:
            raise VdesignError(
                f"{path}: column {header!r} is not a dotted study key like 'requirements.frequency [Hz]'"
            )
        if not unit:  # sweep.csv's own input columns: the unit as the name's suffix (requirements.bore_mm)
            text, unit = _suffixed_key(text, f"{path}: column {header!r}")
        columns.append((header, text, unit))
    points = []
    seen: dict[str, int] = {}
    for index, row in frame.iterrows():
        inputs = []
        for header, key, unit in columns:
            cell = str(row[header]).strip()
            if cell == "":
                raise VdesignError(f"{path}: row {csv_line(frame, int(index))} has no value for {header!r}")
            inputs.append((key, _cell_value(cell, unit)))
        inputs_t = tuple(inputs)
        points.append(Point(int(index), inputs_t, distinct_key(base, inputs_t, seen)))
    return points


def _is_key(path: str) -> bool:
    """True when ``path`` names a field of the study schema (by the names a study file writes)."""
    from pydantic import BaseModel

    from vdesign.study import Study

    model: Any = Study
    for depth, part in enumerate(path.split(".")):
        fields = {info.alias or name: info for name, info in model.model_fields.items()}
        if part not in fields:
            return False
        if depth < len(path.split(".")) - 1:
            nested = [a for a in getattr(fields[part].annotation, "__args__", (fields[part].annotation,))
                      if isinstance(a, type) and issubclass(a, BaseModel)]  # fmt: skip
            if not nested:
                return False
            model = nested[0]
    return True


def _suffixed_key(key: str, where: str) -> tuple[str, str]:
    """``(key, "")`` for a study key; ``("requirements.bore", "mm")`` for ``requirements.bore_mm``, the column
    name sweep.csv writes (the unit the name's suffix, ``_`` for ``/``); a suffix that is no unit of the key's
    dimension is refused."""
    from vdesign.schema import field_si_unit
    from vdesign.units import UnitError, format_unit_hint, to_si

    if _is_key(key) or "_" not in key.rsplit(".", 1)[-1]:
        return key, ""
    section, name = key.rsplit(".", 1)
    parts = name.split("_")
    for i in range(len(parts) - 1, 0, -1):
        base, suffix = f"{section}.{'_'.join(parts[:i])}", "/".join(parts[i:])
        si = field_si_unit(base) if _is_key(base) else None
        if si is None:
            continue
        try:
            to_si(f"1 {suffix}", si)
        except UnitError:
            raise VdesignError(f"{where}: the suffix {suffix!r} of {base} is not {format_unit_hint(si)}") from None
        return base, suffix
    return key, ""


def _cell_value(cell: str, unit: str) -> Any:
    try:
        number = float(cell)
    except ValueError:
        return cell if not unit else f"{cell} {unit}"
    if unit:
        return f"{cell} {unit}"
    return int(number) if number.is_integer() and "." not in cell and "e" not in cell.lower() else number


def epsilon_points(base: dict[str, Any], count: int, source: str | None = None) -> tuple[list[Point], dict[str, float]]:
    """An epsilon-constraint schedule between the lightest and the most frugal pump (mass vs input energy).

    The two anchors are designs of the base study: minimum mass (its cycle input energy ``E_hi``) and minimum
    input energy (``E_lo``). The schedule bounds ``requirements.max_input_energy`` at ``count`` values from
    ``E_lo`` to ``E_hi``; each point minimises mass under it. Both ends are relaxed by the same factor
    ``(1 + BACKOFF) / (1 - BACKOFF)`` and a part per million more: the optimizer solves every normalised
    constraint to ``E / eps - 1 <= -BACKOFF`` (:data:`vdesign.sizing.solve.BACKOFF`), so an anchor's own energy
    as the bound would be infeasible by the back-off — the lightest design would fall off its own front.
    With the relaxation both anchors are feasible at their end of the schedule and the front holds them.
    """
    from vdesign.sizing import run_design
    from vdesign.sizing.solve import BACKOFF
    from vdesign.study import parse_study

    if count < 2:
        raise VdesignError(f"sweep.epsilon.count: needs at least 2 points, got {count}")
    raw = apply_inputs(base, [])
    # the anchors read the study's files where the study is (``source``), as every point does
    lightest = run_design(
        parse_study(apply_inputs(raw, [("design.objective", "mass")]), name="anchor-mass", source=source)
    )
    frugal = run_design(
        parse_study(apply_inputs(raw, [("design.objective", "input_energy")]), name="anchor-energy", source=source)
    )
    relax = (1.0 + BACKOFF) / (1.0 - BACKOFF) * (1.0 + 1e-6)
    e_hi, e_lo = float(lightest.best.input_energy) * relax, float(frugal.best.input_energy) * relax
    if not e_lo < e_hi:
        raise VdesignError(
            f"sweep.epsilon: the lightest pump already uses the least energy ({e_hi:.6g} J per cycle): no front"
        )
    values = np.linspace(e_lo, e_hi, count)
    points = []
    for index, eps in enumerate(values):
        inputs = (("design.objective", "mass"), ("requirements.max_input_energy", f"{float(eps)!r} J"))
        points.append(Point(index, inputs, point_key(base, inputs)))
    return points, {"min_mass_energy_J": e_hi, "min_energy_J": e_lo}


#: Points tried for the output columns of a sweep before it runs (a few may be invalid on purpose).
CHECK_POINTS = 50


def check_objectives(objectives: Sequence[str], evaluator: str, studies: Iterable[Any], inputs: Sequence[str]) -> None:
    """Refuse, before any point runs, a ``sweep.objectives`` name that no row of this sweep will hold.

    Parameters
    ----------
    objectives : sequence of str
        ``sweep.objectives``.
    evaluator : str
        ``sweep.evaluate``.
    studies : iterable of callables
        Builders of point studies, tried in order until one gives the columns (a point may be invalid on
        purpose: it becomes an error row, the sweep goes on); when none does, the check is left to the end.
    inputs : sequence of str
        The swept keys (columns of every row too).

    Raises
    ------
    StudyError
        Naming the objective, the closest producible column and where the full list is.
    """
    import difflib

    from vdesign.study import StudyError

    if not objectives:
        return
    produced: tuple[str, ...] | None = None
    for build in studies:
        try:
            produced = output_columns(evaluator, build())
            break
        except ValueError:  # this point is invalid (its row will say why): try the next
            continue
    if produced is None:
        return
    columns = [*produced, *inputs]
    for i, name in enumerate(objectives):
        if name not in columns:
            close = difflib.get_close_matches(name, columns, n=1, cutoff=0.6)
            hint = f"did you mean {close[0]!r}?" if close else "columns: " + ", ".join(columns)
            raise StudyError(f"sweep.objectives[{i}]: {name!r} is not a column of this sweep ({hint})")


# ---------------------------------------------------------------------------------------------- the sweep
@dataclass(repr=False)
class SweepResult(Displayed):
    """All rows of a sweep (sorted by point) and the non-dominated subset for the chosen objectives.

    Attributes
    ----------
    rows : list of dict
        One per point: ``point``, ``key``, the inputs as written in the study (``"2 Hz"``), ``status``,
        ``error_message`` and the evaluator's outputs in their CSV units (``mass_kg``, ``input_energy_J``, ...).
        :meth:`to_frame` turns the inputs into numbers in the unit their column names.
    inputs : tuple of str
        The swept study keys, in schedule order.
    objectives, senses : tuple of str
        Output columns of the front and ``min``/``max`` for each.
    skipped : int
        Points taken from the journal (``--resume``).
    counts : dict of str to int
        Points by status (``ok``, ``infeasible``, ``error``).
    warnings : tuple of VdesignWarning
        The run's diagnostics (:mod:`vdesign.diagnostics`), as the CLI prints them after ``warning:``.
    defaults_used : tuple of str
        The stated-rule defaults the run took (``key = value unit (rule)``).
    """

    rows: list[dict[str, Any]]
    inputs: tuple[str, ...] = ()
    objectives: tuple[str, ...] = ()
    senses: tuple[str, ...] = ()
    skipped: int = 0
    counts: dict[str, int] = field(default_factory=dict)

    warnings: tuple[VdesignWarning, ...] = ()
    defaults_used: tuple[str, ...] = ()

    def _display_items(self) -> dict[str, Any]:
        return {"points": len(self.rows), **self.counts, "objectives": self.objectives}

    def to_frame(self) -> pd.DataFrame:
        """``sweep.csv``: point, key, the inputs (numbers in the unit their column names), status, the outputs.

        A study quantity set by the sweep (``requirements.frequency = "2 Hz"``) becomes the numeric column
        ``requirements.frequency_Hz`` (see :func:`input_columns`); text and lists stay as written.
        """
        import pandas as pd

        frame = pd.DataFrame(self.rows)
        if frame.empty:
            return frame
        first = ["point", "key"]
        keys = list(self.inputs) + sorted(c for c in frame.columns if "." in c and c not in self.inputs)
        columns = input_columns({k: frame[k].tolist() for k in keys})
        inputs = []
        for key in keys:
            column, values = columns[key]
            frame = frame.drop(columns=[key]).assign(**{column: values})
            inputs.append(column)
        last = ["status", "error_message"]
        rest = sorted(c for c in frame.columns if c not in first + inputs + last)
        return frame[first + inputs + last + rest].sort_values("point", kind="stable").reset_index(drop=True)

    def axes(self) -> dict[str, dict[str, str]]:
        """Each input column of ``sweep.csv`` with its study key and unit (for the run manifest)."""
        keys = list(self.inputs) + sorted({k for r in self.rows for k in r if "." in k and k not in self.inputs})
        values = {k: [r.get(k) for r in self.rows] for k in keys}
        return {column: {"key": key, "unit": unit} for key, (column, _, unit) in _input_columns(values).items()}

    def fixed_requirements(self, frame: pd.DataFrame | None = None) -> list[str]:
        """The ``requirements.*`` input columns a front is drawn per value of.

        Designs for different requirements do not compete: a front over a grid of requirements is taken per
        combination of the requirement columns that vary and that no objective stands for (an objective stands
        for an input when the two determine each other, as ``duty_frequency_Hz`` does ``requirements.frequency_Hz``).
        """
        frame = self.to_frame() if frame is None else frame
        if frame.empty:
            return []
        fixed = []
        for column in frame.columns:
            if not column.startswith("requirements.") or frame[column].nunique(dropna=True) < 2:
                continue
            if any(column.startswith(bound) for bound in OBJECTIVE_BOUNDS):
                continue  # a bound on an objective traces the front, it is not a requirement of the duty
            stands_for = False
            for objective in self.objectives:
                if objective not in frame:
                    continue
                pairs = frame[[column, objective]].dropna().drop_duplicates()
                if len(pairs) == pairs[column].nunique() == pairs[objective].nunique():
                    stands_for = True
            if not stands_for:
                fixed.append(column)
        return fixed

    def pareto_frame(self) -> pd.DataFrame:
        """Rows with status ok that no other ok row dominates in ``objectives`` (per :meth:`fixed_requirements`)."""
        import pandas as pd

        from vdesign.sizing.pareto import non_dominated

        frame = self.to_frame()
        if not self.objectives or frame.empty:
            return frame.iloc[0:0]
        missing = [c for c in self.objectives if c not in frame.columns]
        ok = frame[frame["status"] == "ok"]
        if missing:
            if ok.empty:  # no point succeeded, so no row holds the outputs: the front is empty, not an error
                return frame.iloc[0:0].reindex(columns=[*frame.columns, *missing])
            raise VdesignError(f"sweep.objectives: {missing[0]!r} is not an output column of this sweep")
        groups = self.fixed_requirements(frame)
        parts = [ok] if not groups else [g for _, g in ok.groupby(groups, sort=True, dropna=False)]
        fronts = [g[non_dominated(g[list(self.objectives)].to_numpy(dtype=float), self.senses or None)] for g in parts]
        fronts = [f for f in fronts if not f.empty]
        if not fronts:
            return ok.iloc[0:0].reset_index(drop=True)
        return pd.concat(fronts).sort_values("point", kind="stable").reset_index(drop=True)

    def conflict_free(self) -> list[str]:
        """Fronts whose objectives do not conflict (one design is best in every objective), described.

        A fixed requirement with a single successful point has nothing to compare (every axis is a requirement):
        it is not reported as a conflict-free front.
        """
        front = self.pareto_frame()
        if front.empty:
            return []
        groups = self.fixed_requirements()
        parts = [("all points", front)] if not groups else list(front.groupby(groups, sort=True))
        frame = self.to_frame()
        ok = frame[frame["status"] == "ok"]
        sizes = {"all points": len(ok)} if not groups else ok.groupby(groups, sort=True).size().to_dict()
        out = []
        for name, part in parts:
            if sizes.get(name, 0) < 2:
                continue
            if len(part.drop_duplicates(list(self.objectives))) == 1 and len(self.objectives) > 1:
                label = name if isinstance(name, str) else _group_label(groups, name)
                out.append(f"{label}: point {int(part['point'].iloc[0])} is best in {' and '.join(self.objectives)}")
        return out


def _input_columns(values: dict[str, list[Any]]) -> dict[str, tuple[str, list[Any], str]]:
    """``{key: (column, values, unit)}``: each sweep input as a number in its column's unit where it is one."""
    from vdesign.glossary import SI_FACTOR, SI_UNIT_SUFFIX
    from vdesign.schema import field_si_unit
    from vdesign.units import UnitError, to_si

    out: dict[str, tuple[str, list[Any], str]] = {}
    for key, cells in values.items():
        unit = field_si_unit(key)
        quantity = [c for c in cells if c is not None and not (isinstance(c, float) and math.isnan(c))]
        if unit is None or not all(isinstance(c, str | int | float) and not isinstance(c, bool) for c in quantity):
            out[key] = (key, [c if isinstance(c, str | int | float) else json.dumps(c) for c in cells], "")
            continue
        si = []
        for c in cells:  # a cell that is no quantity (a failed point's bad value, named in its error_message): NaN
            try:
                value = float(to_si(c, unit)) if c in quantity else math.nan
                si.append(value if math.isfinite(value) else math.nan)
            except (UnitError, TypeError, ValueError):
                si.append(math.nan)
        if quantity and all(math.isnan(v) for v in si):  # no cell is a quantity: the column is text
            out[key] = (key, cells, "")
            continue
        if unit == "":
            percent = any(isinstance(c, str) and c.strip().endswith("%") for c in quantity)
            suffix, factor, shown = ("_pct", SI_FACTOR["_pct"], "%") if percent else ("", 1.0, "")
        else:
            suffix = SI_UNIT_SUFFIX.get(unit, "")
            factor, shown = (SI_FACTOR[suffix], suffix[1:]) if suffix else (1.0, unit)
        if not suffix and unit:  # a unit the glossary has no column suffix for: SI, named in the manifest
            out[key] = (key, si, unit)
        else:
            out[key] = (f"{key}{suffix}", [v * factor for v in si], shown)
    return out


def input_columns(values: dict[str, list[Any]]) -> dict[str, tuple[str, list[Any]]]:
    """Sweep inputs as spreadsheet columns: ``{key: (column, numbers)}``.

    A quantity (``"2 Hz"``, ``"20 mm"``, a bare SI number) becomes a number in the glossary's unit for its SI
    unit (:data:`vdesign.glossary.SI_UNIT_SUFFIX`), named ``<key><suffix>``; a dimensionless value written
    with ``%`` becomes ``<key>_pct``; text (``design.objective``) and whole numbers stay; lists become JSON.

    >>> columns = input_columns({"requirements.bore": ["20 mm", 0.025], "design.objective": ["mass", "mass"]})
    >>> columns["requirements.bore"], columns["design.objective"]
    (('requirements.bore_mm', [20.0, 25.0]), ('design.objective', ['mass', 'mass']))
    """
    return {k: (column, cells) for k, (column, cells, _) in _input_columns(values).items()}


def run_sweep(
    base: dict[str, Any],
    name: str,
    points: Sequence[Point],
    executor: Executor,
    folder: str | Path,
    evaluator: str = "design",
    resume: bool = False,
    objectives: Sequence[str] = (),
    senses: Sequence[str] = (),
    on_rows: Callable[[list[dict[str, Any]]], None] | None = None,
    chain: bool = False,
    source: str | None = None,
    journal_name: str = JOURNAL,
) -> SweepResult:
    """Run every point not already journaled; returns all rows (journaled and new).

    Parameters
    ----------
    base : dict
        The raw study mapping (as read from TOML) the points modify.
    name : str
        Study name (points are named ``<name>-<index>``).
    points : sequence of Point
        The schedule.
    executor : Executor
        Where batches run (:mod:`vdesign.batch.executors`).
    folder : path
        Output folder; holds the journal (``journal_name``).
    evaluator : str
        ``design`` or ``pump`` (``check``, ``check-verify``: the samples of ``vdesign robust``).
    resume : bool
        Take the rows journaled under their point's journal key (:func:`vdesign.batch.engine.reusable_rows`); the
        others, failed points among them, run again. Without it an existing journal is started afresh.
    objectives, senses : sequence of str
        Output columns and directions (``min``/``max``) of the Pareto front.
    on_rows : callable, optional
        Called with each finished batch's rows (progress display).
    chain : bool
        The points are an epsilon-constraint schedule: run them in order, warm-started point to point.
    source : str, optional
        The study file: files the study names (a load profile, a trajectory) are relative to its folder, in
        every point as in the study itself.
    journal_name : str
        The journal's file name in ``folder`` (each command its own: :data:`vdesign.io.OUTPUT_FILES`).
    """
    rows, skipped, counts = run_points(base, name, points, executor, folder, evaluator, resume, journal_name,
                                       on_rows=on_rows, chain=chain, source=source)  # fmt: skip
    inputs = tuple(path for path, _ in points[0].inputs) if points else ()
    return SweepResult(rows, inputs, tuple(objectives), tuple(senses), skipped=skipped, counts=counts)


def stack_frame(result: SweepResult) -> pd.DataFrame:
    """Several pumps on one shaft (thesis Fig 2-10): totals over the cases, one row.

    The pumps share the drive shaft, so the shaft must supply the sum of their mean powers; the torque is that
    power over the common speed. The stack is feasible only when every case is ok and verified.
    """
    import pandas as pd

    frame = result.to_frame()
    ok = frame[frame["status"] == "ok"] if not frame.empty else frame
    verified = ok["verify_pass"].astype(bool).sum() if "verify_pass" in ok else 0
    speeds = set(ok["shaft_speed_rpm"].round(6)) if "shaft_speed_rpm" in ok else set()
    if len(speeds) > 1:
        raise VdesignError(f"the pumps of a stack share one shaft, but the cases run at {sorted(speeds)} rpm")
    speed_rpm = speeds.pop() if speeds else math.nan
    power = float(ok["mean_shaft_power_W"].sum()) if "mean_shaft_power_W" in ok else math.nan
    row = {
        "pumps": len(frame),
        "pumps_ok": len(ok),
        "pumps_verified": int(verified),
        "feasible": bool(len(ok) == len(frame) and verified == len(frame)),
        "total_mass_kg": float(ok["mass_kg"].sum()) if "mass_kg" in ok else math.nan,
        "total_envelope_cm3": float(ok["envelope_cm3"].sum()) if "envelope_cm3" in ok else math.nan,
        "shaft_speed_rpm": speed_rpm,
        "mean_shaft_power_W": power,
        "mean_shaft_torque_Nm": power / (speed_rpm * 2.0 * math.pi / 60.0) if speed_rpm == speed_rpm else math.nan,
    }
    return pd.DataFrame([row])


@dataclass(frozen=True)
class SweepPlan:
    """What a sweep study asks for: the base study, its points and how to run and reduce them."""

    base: dict[str, Any]
    name: str
    points: tuple[Point, ...]
    evaluator: str
    chain: bool
    objectives: tuple[str, ...]
    senses: tuple[str, ...]
    stack: bool
    anchors: dict[str, float] = field(default_factory=dict)
    #: the study file (its folder is where the files the study names are)
    source: str | None = None


def plan_sweep(study: Any, cases: str | Path | None = None) -> SweepPlan:
    """The schedule of a study's ``[sweep]``: grid axes, a cases CSV (``cases`` or ``sweep.cases``, relative to
    the study file) or an epsilon-constraint front; one point is validated here so a bad key fails before any
    worker starts.
    """
    from vdesign.study import StudyError, parse_study

    spec = study.sweep
    if spec is None and cases is None:
        raise StudyError(f"{study.source or study.name}: no [sweep] section and no cases file: nothing to sweep")
    base = {k: v for k, v in study.raw.items() if k != "sweep"}
    base.setdefault("name", study.name)
    folder = Path(study.source).parent if study.source else Path(".")
    cases_path = Path(cases) if cases is not None else (folder / spec.cases if spec and spec.cases else None)
    chain = spec is not None and spec.epsilon is not None and cases_path is None
    anchors: dict[str, float] = {}
    evaluator = spec.evaluate if spec else "design"
    if chain:
        assert spec is not None and spec.epsilon is not None  # what chain means
        if spec.axes:
            raise StudyError("sweep: epsilon and axes exclude each other (one schedule per sweep)")
        # the anchors are two designs: the objectives are checked before them
        anchor = [lambda: parse_study(apply_inputs(base, []), name=study.name, source=study.source)]
        check_objectives(spec.objectives, evaluator, anchor, ())
        points, anchors = epsilon_points(base, spec.epsilon, study.source)
    elif cases_path is not None:
        points = case_points(base, cases_path)
    else:
        points = grid_points(base, spec.axes if spec else {})
    if not points:
        raise StudyError("sweep: the sweep has no points (give sweep.axes, sweep.epsilon or a cases file)")
    try:
        parse_study(apply_inputs(base, points[0].inputs), name=study.name, source=study.source)
    except StudyError as exc:
        if cases_path is None or chain:
            raise
        from vdesign.study import csv_line, read_csv_frame

        line = csv_line(read_csv_frame(cases_path, "cases file"), 0)  # the file's own line: blank lines count
        raise StudyError(f"{cases_path}: row {line} (the first case): {exc}") from None  # the file and row to fix
    objectives = tuple(spec.objectives) if spec else ()
    if not chain:
        builders = [
            lambda p=p: parse_study(apply_inputs(base, p.inputs), name=study.name, source=study.source)
            for p in points[:CHECK_POINTS]
        ]
        check_objectives(objectives, evaluator, builders, [path for path, _ in points[0].inputs])
    if chain and not objectives:
        objectives = ("mass_kg", "input_energy_J")
    return SweepPlan(
        base=base,
        name=study.name,
        points=tuple(points),
        evaluator=evaluator,
        chain=chain,
        objectives=objectives,
        senses=tuple(spec.senses) if spec else (),
        stack=bool(spec is not None and spec.stack),
        anchors=anchors,
        source=study.source,
    )


def finished_points(plan: SweepPlan, folder: str | Path, resume: bool) -> int:
    """How many of the plan's points ``--resume`` takes from the journal in ``folder`` (0 without it)."""
    if not resume:
        return 0
    keys = journal_keys(plan.points, plan.base, plan.evaluator, plan.source, plan.chain)
    return len(reusable_rows(plan.points, Path(folder) / JOURNAL, keys))


def write_sweep(result: SweepResult, plan: SweepPlan, folder: str | Path) -> list[str]:
    """``sweep.csv``; with objectives ``pareto.csv`` and ``pareto.png``; for a stack ``stack.csv``. The names."""
    from vdesign.io import write_csv

    folder = Path(folder)
    files = ["sweep.csv"]
    write_csv(result.to_frame(), folder / "sweep.csv")
    if plan.objectives:
        write_csv(result.pareto_frame(), folder / "pareto.csv")
        sweep_plot(result, folder / "pareto.png", plan.name)
        files += ["pareto.csv", "pareto.png"]
    if plan.stack:
        write_csv(stack_frame(result), folder / "stack.csv")
        files.append("stack.csv")
    return files


def _group_label(groups: list[str], name: Any) -> str:
    """``requirements.bore = 20 mm, ...`` for a group key of :meth:`SweepResult.fixed_requirements`.

    >>> _group_label(["requirements.bore_mm", "requirements.mass_kg"], (20.0, 3.0))
    'requirements.bore = 20 mm, requirements.mass = 3 kg'
    """
    values = name if isinstance(name, tuple) else (name,)
    parts = []
    for column, value in zip(groups, values, strict=True):
        label = axis_label(column)  # "requirements.bore [mm]" -> "requirements.bore = 20 mm"
        key, _, unit = label.partition(" [")
        number = f"{value:g}" if isinstance(value, float) else str(value)
        parts.append(f"{key} = {number} {unit.rstrip(']')}".rstrip())
    return ", ".join(parts)


def axis_label(column: str) -> str:
    """A plot label from a glossary column: ``mass_kg`` -> ``mass [kg]``, ``max_flow_L_min`` -> ``max flow [L/min]``.

    >>> axis_label("mass_kg"), axis_label("max_flow_L_min"), axis_label("requirements.bore_mm"), axis_label("ok")
    ('mass [kg]', 'max flow [L/min]', 'requirements.bore [mm]', 'ok')
    """
    from vdesign.glossary import unit_label, unit_of

    suffix = unit_of(column)
    if not suffix:
        return column
    name = column[: -len(suffix)]
    unit = unit_label(suffix)
    return f"{name if '.' in name else name.replace('_', ' ')} [{unit}]"


def sweep_plot(result: SweepResult, path: str | Path, name: str = "") -> Path:
    """``pareto.png``: every point in the two objectives, coloured by the first sweep input; the front(s) drawn
    (one per fixed requirement, :meth:`SweepResult.fixed_requirements`), front points labelled with their point
    number, infeasible and failed points marked apart (at their numbers where they have them); ``name`` (the study)
    titles it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frame = result.to_frame()
    front = result.pareto_frame()
    x, y = result.objectives[:2]
    fig, ax = plt.subplots(figsize=(7, 5), constrained_layout=True)
    ok = frame[frame["status"] == "ok"] if not frame.empty else frame
    inputs = [c for c in frame.columns if "." in c and c != x and c != y]
    colour = next((c for c in inputs if frame[c].dtype.kind in "fi" and frame[c].nunique() > 1), None)
    if not ok.empty:
        if colour is not None:
            dots = ax.scatter(ok[x], ok[y], s=22, c=ok[colour], cmap="viridis", label=f"ok points ({len(ok)})")
            fig.colorbar(dots, ax=ax, label=axis_label(colour))
        else:
            ax.scatter(ok[x], ok[y], s=22, color="0.5", label=f"ok points ({len(ok)})")
    groups = result.fixed_requirements(frame)
    parts = [("Pareto front", front)] if not groups else list(front.groupby(groups, sort=True))
    for i, (group, part) in enumerate(parts):
        label = group if isinstance(group, str) else "front at " + _group_label(groups, group)
        part = part.sort_values(x)
        ax.plot(part[x], part[y], "o-", mfc="none", ms=9, color=f"C{(i + 3) % 10}", label=f"{label} ({len(part)})")
        for point, px, py in zip(part["point"], part[x], part[y], strict=True):
            ax.annotate(str(point), (px, py), textcoords="offset points", xytext=(4, 4), fontsize=7)
    bad = frame[frame["status"] != "ok"] if not frame.empty else frame
    for status, marker, color in (("infeasible", "x", "C3"), ("error", "X", "k")):
        rows = bad[bad["status"] == status]
        if rows.empty:
            continue
        placed = rows.dropna(subset=[c for c in (x, y) if c in rows]) if {x, y} <= set(rows) else rows.iloc[0:0]
        if not placed.empty:
            ax.scatter(placed[x], placed[y], marker=marker, color=color, s=40, label=f"{status} ({len(rows)})")
        else:
            ax.plot([], [], marker, color=color, label=f"{status} ({len(rows)}, no numbers to place)")
    notes = result.conflict_free()
    title = f"{name + ': ' if name else ''}{len(ok)} ok of {len(frame)} points; numbers are sweep points"
    if notes:
        title += "\nobjectives do not conflict: " + "; ".join(notes)
    ax.set(xlabel=axis_label(x), ylabel=axis_label(y), title=title)
    ax.title.set_fontsize(9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
