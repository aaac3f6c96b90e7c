"""Study files: reading them (``extends``, TOML, CSV tables) and the study's entry points.

:func:`load_study` reads a TOML study file (following ``extends``, checking its characters and depth) and
validates it with :func:`parse_study` against the schema of :mod:`vdesign.schema` (a :class:`Study`); the
readers of the CSV tables a study names (:func:`read_csv_frame`, :func:`column_scale`) and the helpers that read a
validated study (:func:`duty_frequency`, :func:`efficiency_frequencies`, :func:`study_hash`) are here too.

Examples
--------
>>> study = parse_study({"pump": {"stator_radius": "17 mm"}}, name="demo")
>>> study.pump.stator_radius
0.017
>>> try:
...     parse_study({"pump": {"stator_radus": "17 mm"}}, name="demo")
... except StudyError as exc:
...     print(exc)
pump.stator_radus: unknown key (did you mean 'stator_radius'?)
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from vdesign.schema import MAX_NESTING, ControllerSection, Study, StudyError, _depth, parse_study
from vdesign.units import UnitError, to_si

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "column_scale",
    "csv_line",
    "MAX_EXTENDS",
    "MAX_NESTING",
    "Study",
    "StudyError",
    "load_study",
    "parse_study",
    "read_csv_frame",
    "read_study_data",
    "read_text_file",
    "study_hash",
]


#: ``[efficiency] frequencies`` when the study gives none: these multiples of the duty frequency (one octave
#: below to one above it, the range a duty's harmonics and a slower operating point span).
#: Default efficiency frequencies per duty frequency [-]: from a quarter of the duty up to it, inside the envelope
#: the pump is sized for (at the duty's amplitude a sine above its frequency asks for more flow than it has).
FREQUENCY_SPREAD = (0.25, 0.5, 0.75, 1.0)


def duty_frequency(study: Study) -> float | None:
    """The duty's frequency [Hz]: ``[requirements] frequency`` when the study states one, else ``[trajectory]
    frequency``; None when it states neither."""
    rq = study.requirements
    if rq is not None and rq.frequency is not None:
        return float(rq.frequency)
    return None if study.trajectory.frequency is None else float(study.trajectory.frequency)


def efficiency_frequencies(study: Study) -> tuple[float, ...]:
    """``[efficiency] frequencies`` [Hz], or :data:`FREQUENCY_SPREAD` times the duty frequency
    (:func:`duty_frequency`).

    >>> s = parse_study({"trajectory": {"frequency": "4 Hz"}})
    >>> efficiency_frequencies(s)
    (1.0, 2.0, 3.0, 4.0)
    """
    if study.efficiency.frequencies is not None:
        return tuple(float(f) for f in study.efficiency.frequencies)
    duty = duty_frequency(study)
    if duty is None:  # the one-line error naming the key
        duty = float(study.trajectory.need("frequency", "vdesign efficiency (or give [efficiency] frequencies)"))
    return tuple(k * duty for k in FREQUENCY_SPREAD)


def efficiency_mass(study: Study) -> float:
    """The load of ``vdesign efficiency`` [kg]: ``[efficiency] mass``, else ``[load] mass`` (required)."""
    if study.efficiency.mass is not None:
        return float(study.efficiency.mass)
    return float(study.load.need("mass", "vdesign efficiency"))


MAX_EXTENDS = 32


def read_text_file(path: Path, what: str) -> str:
    """The UTF-8 text of ``path`` (a leading byte-order mark removed), or a one-line error naming the file.

    Parameters
    ----------
    path : Path
        The file.
    what : str
        What the file should be (``"study file"``, ``"log"``), for the messages.

    Raises
    ------
    StudyError
        For a folder, a missing or unreadable file, or one that is not UTF-8 text (NUL bytes, invalid UTF-8).
    """
    if path.is_dir():
        raise StudyError(f"{path}: is a folder, not a {what}")
    if not path.is_file():
        raise StudyError(f"{path}: no such {what}" if not path.exists() else f"{path}: not a regular file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise StudyError(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
    if b"\x00" in raw:
        raise StudyError(f"{path}: not a text file (it holds NUL bytes)")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise StudyError(f"{path}: not a text file (not UTF-8 at byte {exc.start})") from None


def read_csv_frame(source: str | Path | IO[str], what: str) -> pd.DataFrame:
    """A CSV table as text cells, every row checked against the header: the one CSV reader of input files.

    Cases files (``--cases``), identification logs and trajectory files are read here. Each data line must have
    exactly as many fields as the header: pandas would take a surplus first field as the row index and shift
    every value one column (``1,2,3`` under ``a,b`` reads as ``a=2, b=3``), or fill a missing one with NaN. Blank
    lines are skipped; a UTF-8 byte-order mark is removed; quoted fields follow :mod:`csv`'s dialect.

    Parameters
    ----------
    source : str, Path or text file object
        The file (or an open text stream).
    what : str
        What the file is (``"cases file"``, ``"log"``), for the messages.

    Returns
    -------
    pandas.DataFrame
        One ``str`` column per header field (names stripped), in file order; no index column. ``attrs["lines"]``
        holds each row's line in the file (:func:`csv_line`).

    Raises
    ------
    StudyError
        For a file that cannot be read as text (:func:`read_text_file`), an empty file, a repeated or empty
        column name, or a line whose field count differs from the header's (naming the file and the line).

    Examples
    --------
    >>> import io
    >>> read_csv_frame(io.StringIO("a,b\\n1,2\\n"), "table").to_dict("list")
    {'a': ['1'], 'b': ['2']}
    >>> try:
    ...     read_csv_frame(io.StringIO("a,b\\n1,2,3\\n"), "table")
    ... except StudyError as exc:
    ...     print(exc)
    table: line 2 has 3 fields, the header has 2 (a surplus or missing comma)
    """
    import csv
    import io

    import pandas as pd

    if isinstance(source, str | Path):
        name = str(source)
        text = read_text_file(Path(source), what)
    else:
        name = what
        text = source.read().removeprefix("\ufeff")
    reader = csv.reader(io.StringIO(text, newline=""))
    header: list[str] | None = None
    rows: list[list[str]] = []
    lines: list[int] = []  # the file line of each data row (blank lines are skipped, not counted away)
    try:
        for fields in reader:
            if not fields or all(not f.strip() for f in fields) and len(fields) <= 1:
                continue  # a blank line
            if header is None:
                header = [f.strip() for f in fields]
                continue
            if len(fields) != len(header):
                raise StudyError(
                    f"{name}: line {reader.line_num} has {len(fields)} fields, the header has {len(header)} "
                    "(a surplus or missing comma)"
                )
            rows.append(fields)
            lines.append(reader.line_num)
    except csv.Error as exc:
        raise StudyError(f"{name}: not a readable CSV at line {reader.line_num} ({exc})") from None
    if header is None:
        raise StudyError(f"{name}: empty (no header line)")
    for i, column in enumerate(header):
        if not column:
            raise StudyError(f"{name}: column {i + 1} of the header has no name")
        if column in header[:i]:
            raise StudyError(f"{name}: column {column!r} appears twice in the header")
    frame = pd.DataFrame(rows, columns=header, dtype=str)
    frame.attrs["lines"] = lines
    return frame


def csv_line(frame: pd.DataFrame, row: int) -> int:
    """The file line of data row ``row`` (from 0) of a :func:`read_csv_frame` table: blank lines counted.

    Examples
    --------
    >>> import io
    >>> csv_line(read_csv_frame(io.StringIO("a\\n\\n1\\n\\n2\\n"), "table"), 1)
    5
    """
    lines = frame.attrs.get("lines")
    return int(lines[row]) if lines is not None and 0 <= row < len(lines) else row + 2


def column_scale(column: str, unit: str, what: str) -> float | None:
    """The factor to ``unit`` of a CSV column's unit suffix, or None for a name that carries no unit.

    vdesign names columns ``<name>_<unit>`` with ``_`` for ``/`` inside the unit (``time_ms``, ``flow_L_min``,
    ``speed_mm_s``): every reader of input CSVs takes the unit from the name through this one rule. The longest
    suffix that parses as a unit of ``unit``'s dimension is the column's unit (``cyl_a_mm``: ``mm``).

    Parameters
    ----------
    column : str
        The column name.
    unit : str
        The SI unit the column is read into (``"s"``, ``"m"``, ``"N"``).
    what : str
        What the column is (``"time column"``), for the message.

    Returns
    -------
    float or None
        ``1 <suffix>`` in ``unit``; None when no suffix of the name is a unit at all (``signal``, ``x``).

    Raises
    ------
    StudyError
        When a suffix is a unit of another dimension and none is of the right one (``time_kg``, ``force_mm``).

    Examples
    --------
    >>> column_scale("time_ms", "s", "time column"), round(column_scale("flow_L_min", "m^3/s", "flow") * 6e4, 12)
    (0.001, 1.0)
    >>> column_scale("signal", "s", "time column") is None
    True
    """
    from vdesign.glossary import column_suffix
    from vdesign.units import format_unit_hint, quantity

    parts = column.split("_")
    foreign = None
    for i in range(1, len(parts)):
        suffix = "/".join(parts[i:])
        if not suffix or not all(parts[i:]):
            continue
        try:
            quantity(f"1 {suffix}")
        except UnitError:
            continue  # not a unit at all
        try:
            return to_si(f"1 {suffix}", unit)
        except UnitError:
            foreign = foreign or suffix
    if foreign is not None:
        raise StudyError(
            f"{what} {column!r}: its unit suffix {foreign!r} is not {format_unit_hint(unit)} (name it like "
            f"{parts[0]}{column_suffix(unit) if unit else '_pct'})"
        )
    return None


def _read_toml(path: Path) -> dict[str, Any]:
    text = read_text_file(path, "study file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{path}: not valid TOML ({exc})") from None
    except RecursionError:
        raise StudyError(f"{path}: tables or arrays nested too deep (at most {MAX_NESTING} levels)") from None
    if _depth(data) > MAX_NESTING:
        raise StudyError(f"{path}: tables or arrays nested too deep (at most {MAX_NESTING} levels)")
    return data


def _merge(base: dict[str, Any], child: dict[str, Any]) -> dict[str, Any]:
    """``child`` over ``base``: tables merge key by key, any other value replaces."""
    merged = dict(base)
    for key, value in child.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def read_study_data(path: str | Path, _seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """The raw TOML of a study, with ``extends = "base.toml"`` resolved (path relative to the file).

    A study that extends another takes every section of the base and overrides key by key; ``name`` and
    ``description`` are its own. A study that changes the base's ``[controller] type`` writes a new controller: it
    takes none of the base's ``[controller]`` keys (the base's gains and model values belong to the base's law).
    Chains are followed; a cycle is an error.
    """
    path = Path(path)
    data = _read_toml(path)
    parent = data.pop("extends", None)
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise StudyError(f"{path.name}: extends: must be a path to a study file, got {type(parent).__name__}")
    base_path = (path.parent / parent).resolve()
    if base_path in _seen or base_path == path.resolve():
        raise StudyError(f"{path.name}: extends: {parent} extends itself (a cycle)")
    if len(_seen) + 1 >= MAX_EXTENDS:
        first = _seen[0] if _seen else path
        raise StudyError(f"{first.name}: extends: a chain of more than {MAX_EXTENDS} study files (at {path.name})")
    base = read_study_data(base_path, (*_seen, path.resolve()))
    for own in ("name", "description", "notes"):
        base.pop(own, None)
    own_ctl, base_ctl = data.get("controller"), base.get("controller")
    if isinstance(own_ctl, dict) and isinstance(base_ctl, dict) and "type" in own_ctl:
        if own_ctl["type"] != base_ctl.get("type", ControllerSection.model_fields["type"].default):
            base.pop("controller")
    return _merge(base, data)


def load_study(path: str | Path) -> Study:
    """Read and validate a TOML study file; every problem is a one-line :class:`StudyError`."""
    path = Path(path)
    data = read_study_data(path)
    try:
        return parse_study(data, name=path.stem, source=str(path))
    except StudyError as exc:
        raise StudyError(f"{path.name}: {exc}") from None


def study_hash(study: Study) -> str:
    """SHA-256 of the study's validated content (SI values), stable across formatting and unit spelling."""
    text = json.dumps(study.model_dump(mode="json", by_alias=True), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()
