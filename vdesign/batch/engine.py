"""The batch engine: points of a study, their evaluation on an executor, the journal and resume.

Each point is the base study with some keys replaced (``requirements.frequency = "2 Hz"``), validated like a
study file, and evaluated by an evaluator (:mod:`vdesign.batch.evaluators`). Points are keyed by a hash of the
base study and the point's inputs (:func:`point_key`). Finished rows are journaled (one JSON line each, flushed
and synced) as they arrive, each under a journal key of everything its row depends on (:func:`journal_keys`), so
``resume`` after a kill at any moment skips what finished and ends with the same rows, and never takes a row
computed for other inputs. A point that raises, or returns a non-finite value, is recorded with its status and
the run goes on (``resume`` runs it again). Files a study names are read relative to the study file in every
point. :func:`run_points` runs a schedule on an executor; a sweep (:mod:`vdesign.batch.sweep`) and a robust run
(:mod:`vdesign.batch.robust`) are its two schedules.
"""

from __future__ import annotations

import copy
import errno
import hashlib
import json
import math
import os
import stat
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vdesign.batch.evaluators import EVALUATORS, evaluate_design, row_geometry
from vdesign.errors import VdesignError

if TYPE_CHECKING:  # pragma: no cover
    from vdesign.batch.executors import Executor

__all__ = [
    "Point",
    "point_key",
    "distinct_key",
    "apply_inputs",
    "point_groups",
    "evaluate_batch",
    "evaluate_chain",
    "read_journal",
    "journal_keys",
    "reusable_rows",
    "run_points",
    "RUN_KEY",
    "JOURNAL_FORMAT",
    "STUDY_FILE_KEYS",
]


@dataclass(frozen=True)
class Point:
    """One sweep point: its position in the schedule and the study keys it sets (raw study-file values)."""

    index: int
    inputs: tuple[tuple[str, Any], ...]
    key: str


def point_key(base: dict[str, Any], inputs: Sequence[tuple[str, Any]]) -> str:
    text = json.dumps({"base": base, "inputs": sorted(inputs, key=lambda kv: kv[0])}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def distinct_key(base: dict[str, Any], inputs: Sequence[tuple[str, Any]], seen: dict[str, int]) -> str:
    """The point key of ``inputs``; a repeat of earlier inputs is a point of its own (its own number and journal
    entry): the n-th repeat's key is salted with n, so points that are not repeats keep the key of their inputs
    (and ``--resume`` finds them)."""
    key = point_key(base, inputs)
    repeat = seen.get(key, 0)
    seen[key] = repeat + 1
    return key if repeat == 0 else point_key(base, [*inputs, ("#", repeat)])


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


# ---------------------------------------------------------------------------------------------- evaluation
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
            outputs = evaluate_design(study, warm_start, neighbours)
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
        A key of :data:`vdesign.batch.evaluators.EVALUATORS`.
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


def run_points(
    base: dict[str, Any],
    name: str,
    points: Sequence[Point],
    executor: Executor,
    folder: str | Path,
    evaluator: str,
    resume: bool,
    journal_name: str,
    on_rows: Callable[[list[dict[str, Any]]], None] | None = None,
    chain: bool = False,
    source: str | None = None,
) -> tuple[list[dict[str, Any]], int, dict[str, int]]:
    """Run every point not already journaled; returns all rows (journaled and new, in schedule order), how many
    were taken from the journal, and the count of each status.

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
        A key of :data:`vdesign.batch.evaluators.EVALUATORS`.
    resume : bool
        Take the rows journaled under their point's journal key (:func:`reusable_rows`); the others, failed
        points among them, run again. Without it an existing journal is started afresh.
    journal_name : str
        The journal's file name in ``folder`` (each command its own: :data:`vdesign.io.OUTPUT_FILES`).
    on_rows : callable, optional
        Called with each finished batch's rows (progress display).
    chain : bool
        The points are an epsilon-constraint schedule: run them in order, warm-started point to point.
    source : str, optional
        The study file: files the study names (a load profile, a trajectory) are relative to its folder, in
        every point as in the study itself.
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
            warm = row_geometry(finished.get(before.key, {})) if before is not None else None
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
    return rows, len(points) - len(todo), counts
