"""Sweeps: a study repeated over a grid of dotted-key values or a table of cases, resumable and parallel.

Each point is the base study with some keys replaced (``requirements.frequency = "2 Hz"``), validated like a
study file, and evaluated by an evaluator (``design``: the full design + verification; ``pump``: the pump
summary). Points are keyed by a hash of the base study and the point's inputs. Finished rows are journaled
(one JSON line each, flushed and synced) as they arrive, each under a journal key of everything its row depends
on (:func:`journal_keys`), so ``resume`` after a kill at any moment skips what finished and ends with the same
rows, and never takes a row computed for other inputs; the final CSVs are written atomically. A point that
raises, or returns a non-finite value, is recorded with its status and the sweep goes on (``resume`` runs it
again). Files a study names are read relative to the study file in every point.
"""

from __future__ import annotations

import copy
import errno
import hashlib
import itertools
import json
import math
import os
import stat
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign.display import Displayed
from vdesign.errors import VdesignError, VdesignWarning

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from vdesign.batch.executors import Executor

__all__ = [
    "Point",
    "SweepResult",
    "grid_points",
    "case_points",
    "apply_inputs",
    "run_sweep",
    "read_journal",
    "EVALUATORS",
]

JOURNAL = "sweep_journal.jsonl"
#: Requirement keys that bound an objective (the epsilon-constraint schedule): one front over all their values.
OBJECTIVE_BOUNDS = ("requirements.max_input_energy",)


@dataclass(frozen=True)
class Point:
    """One sweep point: its position in the schedule and the study keys it sets (raw study-file values)."""

    index: int
    inputs: tuple[tuple[str, Any], ...]
    key: str


def _point_key(base: dict[str, Any], inputs: Sequence[tuple[str, Any]]) -> str:
    text = json.dumps({"base": base, "inputs": sorted(inputs, key=lambda kv: kv[0])}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _distinct_key(base: dict[str, Any], inputs: Sequence[tuple[str, Any]], seen: dict[str, int]) -> str:
    """The point key of ``inputs``; a repeat of earlier inputs is a point of its own (its own number and journal
    entry): the n-th repeat's key is salted with n, so points that are not repeats keep the key of their inputs
    (and ``--resume`` finds them)."""
    key = _point_key(base, inputs)
    repeat = seen.get(key, 0)
    seen[key] = repeat + 1
    return key if repeat == 0 else _point_key(base, [*inputs, ("#", repeat)])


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
        points.append(Point(index, inputs, _distinct_key(base, inputs, seen)))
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
        points.append(Point(int(index), inputs_t, _distinct_key(base, inputs_t, seen)))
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
    from vdesign.units import UnitError, format_unit_hint, to_si

    if _is_key(key) or "_" not in key.rsplit(".", 1)[-1]:
        return key, ""
    section, name = key.rsplit(".", 1)
    parts = name.split("_")
    for i in range(len(parts) - 1, 0, -1):
        base, suffix = f"{section}.{'_'.join(parts[:i])}", "/".join(parts[i:])
        si = _field_si_unit(base) if _is_key(base) else None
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


def apply_inputs(base: dict[str, Any], inputs: Iterable[tuple[str, Any]]) -> dict[str, Any]:
    """A copy of the raw study mapping with the dotted keys set (the sweep section removed)."""
    raw = copy.deepcopy(base)
    raw.pop("sweep", None)
    for path, value in inputs:
        parts = path.split(".")
        node = raw
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise VdesignError(f"{path}: {part} is not a table")
            node = child
        node[parts[-1]] = value
    return raw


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
        points.append(Point(index, inputs, _point_key(base, inputs)))
    return points, {"min_mass_energy_J": e_hi, "min_energy_J": e_lo}


# --------------------------------------------------------------------------------------------- evaluation
def _evaluate_pump(study: Any) -> dict[str, Any]:
    from vdesign.pumpsheet import pump_report

    return {k: v for k, v in pump_report(study).summary.iloc[0].items()}


GEOMETRY_COLUMNS = ("stator_radius_mm", "rotor_radius_mm", "vane_width_mm", "depth_mm", "max_offset_mm", "bore_mm")


def _geometry(row: dict[str, Any]) -> Any:
    """The best design's geometry of a finished row [mm] (a warm start for the next epsilon point), or None."""
    if row.get("status") != "ok" or not all(c in row for c in GEOMETRY_COLUMNS):
        return None
    return np.array([float(row[c]) for c in GEOMETRY_COLUMNS])


def _evaluate_design(study: Any, warm_start: Any = None, neighbours: Any = None) -> dict[str, Any]:
    """The full pipeline on one point: design over the vane counts, then closed-loop verification.

    ``neighbours`` (:class:`vdesign.sizing.solve.NeighbourStarts`) holds the solutions of the points solved
    before this one in its group: a vane count is then solved from the nearest of them once, and by the full
    multistart only when the reduced-start rule does not certify that solution. A point whose requirement no
    pump meets raises :class:`vdesign.sizing.InfeasibleRequirement` (status ``infeasible``); a design that
    fails verification is ``ok`` with ``verify_pass`` False and the reason.
    """
    from vdesign.sizing import run_design, run_verification

    result = run_design(study, warm_start, neighbours=neighbours)
    return _design_outputs(result, run_verification(result, study))


def _design_outputs(result: Any, verification: Any) -> dict[str, Any]:
    """The sweep row of a design point from its design and verification results."""
    best = result.best
    index = next(i for i, r in enumerate(result.rows) if r is best)  # the best row, for either pump
    row = {k: v for k, v in result.to_frame().iloc[index].items()}
    outputs: dict[str, Any] = {k: row[k] for k in row if k not in ("best", "accepted", "start", "iterations")}
    outputs["design_status"] = outputs.pop("status")
    req = result.requirements
    outputs["duty_frequency_Hz"] = req.frequency
    outputs["duty_amplitude_mm"] = req.amplitude * 1e3
    outputs["max_pressure_bar"] = req.max_pressure * 1e-5
    # the loss model's shaft energy per duty cycle over the period: the mean power the shaft must supply
    outputs["mean_shaft_power_W"] = outputs["input_energy_J"] * req.frequency
    outputs["shaft_speed_rpm"] = req.speed * 60.0 / (2.0 * math.pi)
    for key, value in verification.to_frame().iloc[0].items():
        outputs[f"verify_{key}"] = value
    outputs["verify_reason"] = verification.failure_reason() if not verification.passed else ""
    return outputs


def _evaluate_check(study: Any) -> dict[str, Any]:
    """A robust-run sample: ``vdesign check`` of the sampled pump (:func:`vdesign.batch.robust.evaluate_sample`)."""
    from vdesign.batch.robust import evaluate_sample

    return evaluate_sample(study, verify=False)


def _evaluate_check_verify(study: Any) -> dict[str, Any]:
    """A robust-run sample with the closed-loop verification of the sampled pump (``vdesign robust --verify``)."""
    from vdesign.batch.robust import evaluate_sample

    return evaluate_sample(study, verify=True)


EVALUATORS: dict[str, Callable[[Any], dict[str, Any]]] = {
    "pump": _evaluate_pump,
    "design": _evaluate_design,
    "check": _evaluate_check,
    "check-verify": _evaluate_check_verify,
}


def output_columns(evaluator: str, study: Any) -> tuple[str, ...]:
    """The output columns a sweep point of ``study`` produces, without solving anything.

    Derived from the evaluator itself, not from a second list: the pump evaluator's row is a
    :class:`vdesign.pumps.vane.PumpSummary` frame (built here from a placeholder summary); the design
    evaluator's row builder (:func:`_design_outputs`) runs on a placeholder design and verification of the
    study's requirement (its constraint registry gives the ``margin_*`` columns).

    Parameters
    ----------
    evaluator : str
        A key of :data:`EVALUATORS`.
    study : Study
        One point's validated study.

    Returns
    -------
    tuple of str
    """
    if evaluator == "pump":
        from dataclasses import fields

        from vdesign.pumps.vane import PumpSummary

        placeholder = PumpSummary(**{f.name: math.nan for f in fields(PumpSummary)})
        return tuple(str(c) for c in placeholder.to_frame().columns)
    from vdesign.sizing.problem import constraint_registry, objective_for
    from vdesign.sizing.requirements import design_pump, requirements_from_study
    from vdesign.sizing.solve import DesignResult, DesignRow
    from vdesign.sizing.verify import VerifyResult
    from vdesign.study import DesignSection

    req = requirements_from_study(study)
    design = study.design if study.design is not None else DesignSection()
    nan = math.nan
    result: DesignResult
    if design_pump(study) == "piston":
        from vdesign.sizing.piston import PistonDesignResult, piston_objective, piston_registry, piston_requirements

        pq = piston_requirements(study)
        row = DesignRow(design.piston_counts[0], None, nan, "placeholder", "", False, "", 0, 0.0)
        result = PistonDesignResult((row,), row, piston_objective(design.objective, req, pq), req,
                                    piston_registry(req, pq), (), 0, 0, piston=pq)  # fmt: skip
    else:
        row = DesignRow(design.vane_counts[0], None, nan, "placeholder", "", False, "", 0, 0.0)
        result = DesignResult(
            (row,), row, objective_for(design.objective, req), req, constraint_registry(req), (), 0, 0
        )
    verification = VerifyResult(
        "placeholder", "", nan, nan, nan, nan, nan, 1.0, nan, nan, nan, nan, result.pump == "piston"
    )
    return tuple(_design_outputs(result, verification))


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


def _infeasible_types() -> tuple[type[BaseException], ...]:
    from vdesign.sizing import InfeasibleRequirement

    return (InfeasibleRequirement,)


def _prediction_column(column: str) -> bool:
    """A ``verify_`` column of a design prediction beside the simulation (vdesign.sizing.verify.PREDICTED)."""
    return any(part in column for part in ("_predicted_", "_simulated_")) or column.endswith("_ratio")


def _evaluate_point(task: tuple[Any, ...], warm_start: Any = None, neighbours: Any = None) -> dict[str, Any]:
    """Evaluate one point; never raises: failures become a row with a status and a message."""
    index, key, inputs, base, name, evaluator = task[:6]
    source = task[6] if len(task) > 6 else None  # the study file: its folder is where relative files are
    row: dict[str, Any] = {"point": index, "key": key}
    row.update({path: value for path, value in inputs})
    try:
        from vdesign.study import parse_study

        study = parse_study(apply_inputs(base, inputs), name=f"{name}-{index}", source=source)
        if evaluator == "design":
            outputs = _evaluate_design(study, warm_start, neighbours)
        else:
            outputs = EVALUATORS[evaluator](study)
        # a failed verification leaves its numbers undefined (NaN) and says why in verify_reason: that is a
        # result; so is a quantity the design does not predict (its prediction columns NaN, judged not missed);
        # any other non-finite output is an error of the point
        unverified = outputs.get("verify_pass") is not None and not bool(outputs["verify_pass"])
        bad = [
            k
            for k, v in outputs.items()
            if isinstance(v, float)
            and not math.isfinite(v)
            and not (k.startswith("verify_") and (unverified or _prediction_column(k)))
        ]
        row.update(outputs)
        if bad:
            row.update(status="error", error_message=f"non-finite output {bad[0]}")
        elif unverified:
            # the optimizer's pump does not do the duty in closed loop: the requirement is not met (the design
            # columns stay, for the engineer to see what was tried)
            row.update(status="infeasible", error_message=f"verification failed: {outputs.get('verify_reason', '')}")
        else:
            row.update(status="ok", error_message="")
    except Exception as exc:  # noqa: BLE001 - a sweep records every failure and goes on
        status = "infeasible" if isinstance(exc, _infeasible_types()) else "error"
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if status == "error" and not isinstance(exc, ValueError):
            message = f"{type(exc).__name__}: {message} at {traceback.extract_tb(exc.__traceback__)[-1].name}"
        row.update(status=status, error_message=message)
    return row


#: Points per executor task at most, by evaluator. A task is a *group* of consecutive schedule points
#: (:func:`point_groups`). A design point's first solve in its group is the full multistart (ten vane counts,
#: about forty IPOPT solves, 0.3-0.5 s on one core); every later point starts each count from its nearest
#: solved neighbour in the group (:class:`vdesign.sizing.solve.NeighbourStarts`, about ten solves, 0.1 s).
#: Sixteen points keep the full multistarts at one point in sixteen and the executor's cost (1-5 ms a task)
#: far below 1 % of the work; rows still arrive every couple of seconds. A pump point takes a few milliseconds:
#: 64 per task.
POINTS_PER_BATCH: dict[str, int] = {"design": 16, "pump": 64}

#: Groups per sweep at least (when it has that many points), so that a small sweep still keeps two workers
#: busy to the end (four groups each).
MIN_GROUPS = 8


def point_groups(points: Sequence[Point], evaluator: str) -> list[list[Point]]:
    """The schedule cut into consecutive groups, each one executor task: about ``len(points) / MIN_GROUPS``
    points, at most :data:`POINTS_PER_BATCH`.

    The cut depends on the schedule alone, not on the executor or its workers, and a group's points are
    solved in order in one process, each warm-started from the group's points before it: so a sweep gives
    the same rows serially, on the local pool and on Dask, and ``--resume`` (which re-sends every group that
    still has an unfinished point, whole) gives the rows of an uninterrupted run.

    >>> [len(g) for g in point_groups([Point(i, (), str(i)) for i in range(40)], "design")]
    [5, 5, 5, 5, 5, 5, 5, 5]
    >>> [len(g) for g in point_groups([Point(i, (), str(i)) for i in range(200)], "design")][:3]
    [16, 16, 16]
    """
    from vdesign.batch.executors import batches

    return batches(list(points), MIN_GROUPS, per_worker=1, max_size=POINTS_PER_BATCH.get(evaluator))


def evaluate_batch(batch: Sequence[tuple[Any, ...]]) -> list[dict[str, Any]]:
    """Evaluate a group of point tasks in this process, in order (the unit of work sent to an executor).

    Each design point is warm-started from the solutions of the points before it in the batch
    (:class:`vdesign.sizing.solve.NeighbourStarts`), so the batch's rows depend on the batch alone. The
    design solvers (:mod:`vdesign.sizing.solve`) and the warm-start GP (:mod:`vdesign.sizing.warmstart`) are
    cached per process: a worker builds them on its first point and re-solves them for every later one.
    """
    neighbours = None
    if any(task[5] == "design" for task in batch):  # a pump sweep needs no solver module
        from vdesign.sizing.solve import NeighbourStarts

        neighbours = NeighbourStarts()
    return [_evaluate_point(task, neighbours=neighbours) for task in batch]


def evaluate_chain(batch: Sequence[tuple[Any, ...]]) -> list[dict[str, Any]]:
    """Evaluate epsilon-constraint points whose eighth task element is their warm start (or None)."""
    return [_evaluate_point(task[:7], task[7] if len(task) > 7 else None) for task in batch]


# ----------------------------------------------------------------------------------------------- journal
#: The field of a journal line holding its row's journal key (:func:`journal_keys`); never part of a row.
RUN_KEY = "run_key"
#: The journal's layout and key rule: a row journaled under another is computed again, not reused.
JOURNAL_FORMAT = 2
#: Dotted study keys that name a file a point reads (relative to the study file); ``[]`` marks a list of tables.
#: A test walks the study schema so that a new file key cannot be missed here.
STUDY_FILE_KEYS = ("plant.model", "load.profile[].file", "trajectory.file", "design.motors")


def _open_journal(path: Path, append: bool) -> int:
    """Open the journal without following a link or blocking on a FIFO; refuse anything but a plain file.

    A journal that is a symbolic link, a FIFO, a device, a folder or a file with other hard links would read
    or append rows somewhere outside the output folder (or hang): one line naming it, exit 2.
    """
    hint = "remove it (the journal is a plain file vdesign writes in the output folder)"
    flags = getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    flags |= (os.O_RDWR | os.O_APPEND | os.O_CREAT) if append else os.O_RDONLY
    try:
        fd = os.open(path, flags, 0o644)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise VdesignError(f"{path}: the journal is a symbolic link; {hint}") from None
        if exc.errno in (errno.ENXIO, errno.EISDIR):
            raise VdesignError(f"{path}: the journal is not a regular file; {hint}") from None
        raise
    info = os.fstat(fd)
    problem = None
    if not stat.S_ISREG(info.st_mode):
        problem = "is not a regular file (a FIFO, device or folder)"
    elif info.st_nlink > 1:
        problem = f"has {info.st_nlink - 1} other hard link(s) (rows would land in a file outside the folder)"
    if problem is not None:
        os.close(fd)
        raise VdesignError(f"{path}: the journal {problem}; {hint}")
    return fd


def read_journal(path: str | Path) -> dict[str, dict[str, Any]]:
    """Journaled rows by point key (the last line of a key wins: a retried point's row follows its failure);
    a line cut short by a kill is ignored.

    Raises
    ------
    VdesignError
        The journal is not a plain file (:func:`_open_journal`), not text, or holds a line that is not a row.
    """
    rows: dict[str, dict[str, Any]] = {}
    path = Path(path)
    try:
        path.lstat()
    except FileNotFoundError:
        return rows
    hint = "remove it, or run without --resume"
    fd = _open_journal(path, append=False)
    with os.fdopen(fd, "rb") as handle:
        data = handle.read()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise VdesignError(f"{path}: not a text file (not a sweep journal; {hint})") from None
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except (json.JSONDecodeError, RecursionError):
            continue  # a line cut short by a kill (rows are written whole, each on its own line)
        # a complete JSON value that is not a row is no kill artefact: another file, or an edited journal
        if not isinstance(row, dict):
            raise VdesignError(f"{path}: line {number} is not a sweep row (a JSON object expected; {hint})")
        if not isinstance(row.get("key"), str) or row.get("status") not in ("ok", "infeasible", "error"):
            raise VdesignError(f"{path}: line {number} is not a sweep row (no key or status; {hint})")
        rows[row["key"]] = row
    return rows


def _append_journal(path: Path, rows: Iterable[dict[str, Any]]) -> None:
    text = "".join(json.dumps(row, sort_keys=True, default=str) + "\n" for row in rows)
    fd = _open_journal(path, append=True)
    try:
        size = os.fstat(fd).st_size
        # a kill mid-line leaves a fragment: start on a fresh line so the next row is intact
        if size > 0 and os.pread(fd, 1, size - 1) != b"\n":
            text = "\n" + text
        data = text.encode("utf-8")
        while data:
            data = data[os.write(fd, data) :]
        os.fsync(fd)
    finally:
        os.close(fd)


def _study_file_values(raw: dict[str, Any]) -> list[str]:
    """The values of :data:`STUDY_FILE_KEYS` in a raw study mapping (file names as written)."""
    found = []
    for key in STUDY_FILE_KEYS:
        nodes: list[Any] = [raw]
        for part in key.split("."):
            listed = part.endswith("[]")
            part = part.removesuffix("[]")
            nodes = [n.get(part) for n in nodes if isinstance(n, dict)]
            if listed:
                nodes = [m for n in nodes for m in (n if isinstance(n, list) else [n])]
        found += [n for n in nodes if isinstance(n, str)]
    return found


def _file_digest(name: str, folder: Path, cache: dict[Path, str]) -> str:
    """SHA-256 of the file a study names (relative to ``folder``), or why there is none (the point fails)."""
    path = Path(name) if Path(name).is_absolute() else folder / name
    if path not in cache:
        try:
            if not stat.S_ISREG(path.stat().st_mode):  # a FIFO would block the read: the point reports it
                cache[path] = "not a regular file"
                return cache[path]
            digest = hashlib.sha256()
            with path.open("rb") as handle:
                for block in iter(lambda: handle.read(2**20), b""):
                    digest.update(block)
            cache[path] = digest.hexdigest()
        except OSError as exc:
            cache[path] = f"unreadable: {exc.strerror or type(exc).__name__}"
    return cache[path]


def _sets_a_file(path: str) -> bool:
    """An input at dotted ``path`` may change a file a point reads (it is, or holds, a :data:`STUDY_FILE_KEYS`)."""
    plain = [k.replace("[]", "") for k in STUDY_FILE_KEYS]
    return any(path == k or k.startswith(path + ".") or path.startswith(k + ".") for k in plain)


def journal_keys(
    points: Sequence[Point], base: dict[str, Any], evaluator: str, source: str | None = None, chain: bool = False
) -> dict[str, str]:
    """The journal key of each point (by point key): everything its row depends on, hashed.

    A journaled row is reused on ``--resume`` only under the same key, which covers the journal format, the
    package versions, the evaluator (``check`` and ``check-verify`` are two), the base study, the point's inputs
    (its point key), the content of every file the point reads (:data:`STUDY_FILE_KEYS`, by SHA-256) and, where a
    row depends on the points solved before it, their keys: the earlier points of its group for the design
    evaluator (warm starts, :func:`point_groups`), the point before it in an epsilon chain. The point's number
    is not in the key: it is a label, set from the current schedule.

    Parameters
    ----------
    points : sequence of Point
        The schedule, in order.
    base : dict
        The raw study the points modify.
    evaluator : str
        A key of :data:`EVALUATORS`.
    source : str, optional
        The study file; the files the study names are relative to its folder.
    chain : bool
        An epsilon-constraint schedule (each point warm-started from the one before).

    Returns
    -------
    dict of str to str
        The journal key of each point, by point key.
    """
    from vdesign.io import _PACKAGES, _versions

    folder = Path(source).parent if source else Path(".")
    context = {"format": JOURNAL_FORMAT, "evaluator": evaluator, "chain": chain, "packages": _versions(_PACKAGES),
               "base": base}  # fmt: skip
    head = hashlib.sha256(json.dumps(context, sort_keys=True, default=str).encode()).hexdigest()
    cache: dict[Path, str] = {}
    base_files = json.dumps([(n, _file_digest(n, folder, cache)) for n in _study_file_values(base)])
    sets_files = {path for p in points for path, _ in p.inputs if _sets_a_file(path)}

    def own(point: Point) -> str:
        files = base_files
        if sets_files and any(path in sets_files for path, _ in point.inputs):
            names = _study_file_values(apply_inputs(base, point.inputs))
            files = json.dumps([(n, _file_digest(n, folder, cache)) for n in names])
        return f"{head}|{point.key}|{files}"

    if chain:
        groups = [list(points)]
    elif evaluator == "design":
        groups = point_groups(points, evaluator)
    else:
        groups = [[p] for p in points]
    keys: dict[str, str] = {}
    for group in groups:
        before: list[str] = []
        for point in group:
            # the key of the point before (it holds the keys before it): a change anywhere earlier changes this one
            key = hashlib.sha256("|".join([own(point), *before[-1:]]).encode()).hexdigest()[:32]
            keys[point.key] = key
            before.append(key)
    return keys


def reusable_rows(points: Sequence[Point], journal: str | Path, keys: dict[str, str]) -> dict[str, dict[str, Any]]:
    """The journaled rows ``--resume`` takes as they are: a row under its point's journal key (:func:`journal_keys`)
    whose point did not fail (an ``error`` row is computed again); by point key.

    Parameters
    ----------
    points : sequence of Point
        The schedule.
    journal : path
        The journal file (absent: nothing to take).
    keys : dict of str to str
        :func:`journal_keys` of ``points``.
    """
    done = read_journal(journal)
    return {
        p.key: done[p.key]
        for p in points
        if p.key in done and done[p.key].get(RUN_KEY) == keys[p.key] and done[p.key].get("status") != "error"
    }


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


def _field_si_unit(path: str) -> str | None:
    """The SI unit a dotted study key is parsed into (``""`` dimensionless), or None when it is no quantity."""
    import typing

    from pydantic import BaseModel

    from vdesign.sizing.verify import _field_unit
    from vdesign.study import Study

    model: type[BaseModel] = Study
    parts = path.split(".")
    for depth, part in enumerate(parts):
        fields = {info.alias or name: info for name, info in model.model_fields.items()}
        info = fields.get(part)
        if info is None:
            return None
        annotation = typing.Annotated[(info.annotation, *info.metadata)] if info.metadata else info.annotation
        if depth == len(parts) - 1:
            return _field_unit(annotation)
        nested = [a for a in typing.get_args(info.annotation) or (info.annotation,) if isinstance(a, type)]
        sections = [a for a in nested if issubclass(a, BaseModel)]
        if not sections:
            return None
        model = sections[0]
    return None


def _input_columns(values: dict[str, list[Any]]) -> dict[str, tuple[str, list[Any], str]]:
    """``{key: (column, values, unit)}``: each sweep input as a number in its column's unit where it is one."""
    from vdesign.glossary import SI_FACTOR, SI_UNIT_SUFFIX
    from vdesign.units import UnitError, to_si

    out: dict[str, tuple[str, list[Any], str]] = {}
    for key, cells in values.items():
        unit = _field_si_unit(key)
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
            suffix, factor, shown = ("_pct", 100.0, "%") if percent else ("", 1.0, "")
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
        Take the rows journaled under their point's journal key (:func:`reusable_rows`); the others, failed
        points among them, run again. Without it an existing journal is started afresh.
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
    if evaluator not in EVALUATORS:
        raise VdesignError(f"sweep.evaluate: must be one of {', '.join(EVALUATORS)}, got {evaluator!r}")
    journal = Path(folder) / journal_name
    if not resume:
        journal.unlink(missing_ok=True)
    keys = journal_keys(points, base, evaluator, source, chain)
    number = {p.key: p.index for p in points}
    # a reused row takes its number from this schedule (reordered cases keep their rows, not their old numbers)
    finished = {k: {**r, "point": number[k]} for k, r in reusable_rows(points, journal, keys).items()}
    todo = [p for p in points if p.key not in finished]
    tasks: list[tuple[Any, ...]] = [(p.index, p.key, p.inputs, base, name, evaluator, source) for p in todo]

    def record(rows: list[dict[str, Any]]) -> None:
        fresh = [r for r in rows if r["key"] not in finished]
        for r in fresh:
            finished[r["key"]] = r
        _append_journal(journal, [{**r, RUN_KEY: keys[r["key"]]} for r in fresh])
        if on_rows is not None:
            on_rows(fresh)

    if chain:
        # the schedule is sequential by nature: one point at a time, each warm-started from the row before it
        # (journaled, so a resumed chain starts exactly where an uninterrupted one would be)
        by_index = {p.index: p for p in points}
        for task in tasks:
            before = by_index.get(task[0] - 1)
            warm = _geometry(finished.get(before.key, {})) if before is not None else None
            for _, rows in executor.run(evaluate_chain, [[(*task, warm)]]):
                record(rows)
    else:
        # whole groups (a finished point of a group that still has work is solved again for its neighbours,
        # and its journaled row kept): the rows do not depend on what an earlier run finished
        work = [
            [(p.index, p.key, p.inputs, base, name, evaluator, source) for p in group]
            for group in point_groups(points, evaluator)
            if any(p.key not in finished for p in group)
        ]
        for _, rows in executor.run(evaluate_batch, work):
            record(rows)
    rows = [{k: v for k, v in finished[p.key].items() if k != RUN_KEY} for p in points]
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    inputs = tuple(path for path, _ in points[0].inputs) if points else ()
    return SweepResult(rows, inputs, tuple(objectives), tuple(senses), skipped=len(points) - len(todo), counts=counts)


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


_UNIT_LABEL = {"_pct": "%", "_Nm": "N m", "_cm3": "cm³", "_mm2": "mm²", "_cm3_rev": "cm³/rev", "_m2_s": "m²/s"}


def axis_label(column: str) -> str:
    """A plot label from a glossary column: ``mass_kg`` -> ``mass [kg]``, ``max_flow_L_min`` -> ``max flow [L/min]``.

    >>> axis_label("mass_kg"), axis_label("max_flow_L_min"), axis_label("requirements.bore_mm"), axis_label("ok")
    ('mass [kg]', 'max flow [L/min]', 'requirements.bore [mm]', 'ok')
    """
    from vdesign.glossary import unit_of

    suffix = unit_of(column)
    if not suffix:
        return column
    name = column[: -len(suffix)]
    unit = _UNIT_LABEL.get(suffix, suffix[1:].replace("_", "/"))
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
