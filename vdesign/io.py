"""Writers at the IO edge: output folders, CSV tables, the run manifest; all written atomically.

A file is written to a temporary sibling and renamed into place, so a reader never sees half a file and a
crash never leaves a truncated table behind. A command writes its files through an :class:`OutputRun`
(:func:`open_run`): the output folder is locked for the run (a second writer is refused, naming the pid that
holds it), files are written into a hidden staging folder and move into the output folder only when the run
commits, together with its entry in ``manifest.json``. A run that fails (full disk, an exception, Ctrl-C,
SIGTERM) leaves the output folder as it was. The commit itself is journaled (a commit record in the staging
folder) and holds SIGINT, SIGTERM, SIGHUP and SIGQUIT until its files are in place; a run killed during it is
completed or undone by the next run in the folder, so the folder always ends with one whole run of each command.
Every file name belongs to one command (:data:`OUTPUT_FILES`).

``manifest.json`` keeps one entry per command (format 2)::

    {"format": 2, "runs": {"<command>": {"command", "argv", "created_utc", "python", "platform", "packages",
                                         "files", "solver_options", "seed", "study": {"name", "source",
                                         "sha256"}, ...extra}}}

A command that runs again replaces its own entry and removes the files of its earlier run that it did not
write again (stale: an earlier run of the same command wrote them). Entries of other commands stay, with their
files, whatever their study (each entry names its own; ``vdesign check design_best.toml -o`` the design's folder
keeps the design); a file this run writes that another command listed becomes this run's. Only files an earlier
run of the same command listed are ever removed.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import platform
import shutil
import signal
import stat
import sys
import tempfile
import threading
import time
import unicodedata
from collections.abc import Iterable, Iterator, Mapping
from importlib import metadata
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING, Any

from vdesign.errors import VdesignError

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from vdesign.study import Study

__all__ = [
    "atomic_write_text",
    "csv_text",
    "write_csv",
    "write_manifest",
    "read_manifest",
    "output_dir",
    "folder_name",
    "make_folder",
    "atomic_write_bytes",
    "open_run",
    "settle_folder",
    "OutputRun",
    "OutputError",
    "OUTPUT_FILES",
    "LIVE_FILES",
    "file_owner",
]

_PACKAGES = (
    "vdesign",
    "numpy",
    "scipy",
    "casadi",
    "cvxpy",
    "pandas",
    "pint",
    "pydantic",
    "control",
    "matplotlib",
)

MANIFEST = "manifest.json"
MANIFEST_FORMAT = 2
LOCK = ".vdesign.lock"
_STAGING_PREFIX = ".vdesign-run-"
# a folder name of at most 100 UTF-8 bytes: far below the 255-byte NAME_MAX of ext4, XFS, APFS and NTFS, so
# the output folder and anything a user appends to it stay valid on every common file system
MAX_FOLDER_NAME_BYTES = 100
# names Windows reserves for devices in every folder (Microsoft, "Naming Files, Paths, and Namespaces")
_RESERVED = {"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(1, 10)), *(f"LPT{i}" for i in range(1, 10))}
# a manifest is a few kB; anything far larger is not one (and is not read into memory)
_MAX_MANIFEST_BYTES = 16 * 2**20
# errors of the file system under an output path (not bugs): reported as one line naming the path, exit 2
_WRITE_ERRNOS = {
    errno.ENOSPC,
    errno.EDQUOT,
    errno.EACCES,
    errno.EPERM,
    errno.EROFS,
    errno.EFBIG,
    errno.EIO,
    errno.ENOTDIR,
    errno.EISDIR,
    errno.ENAMETOOLONG,
    errno.ELOOP,
    errno.EEXIST,
    errno.ENOENT,
}
# text cells a spreadsheet would run as a formula (OWASP, "CSV Injection"): such cells get a leading quote
_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")

_UMASK = os.umask(0o022)
os.umask(_UMASK)


#: The files each command writes into an output folder. Every name belongs to one command: a run of another
#: command that asks for it is refused (:meth:`OutputRun.file`), so no command replaces, or deletes as stale,
#: what another wrote (a test checks that the names are distinct and that every command that writes is here).
#: Variants of one command (``identify --method pem`` and ``--method subspace``) share its names.
OUTPUT_FILES: dict[str, frozenset[str]] = {
    command: frozenset(names.split())
    for command, names in {
        "pump": "pump_summary.csv pump_curve.csv pump_ripple.csv pump_curve.png",
        "simulate": "trajectory.csv summary.csv steps.csv tracking.png loop.csv bode.png",
        "efficiency": "efficiency.csv efficiency.png",
        "response": "response.csv response.png",
        "design": "design_best.toml design.csv robust_design.csv codesign.csv sensitivity.csv verify.csv design.png "
        "design_pump.csv design_drive.csv",
        "check": "check.csv check.png drive.csv",
        "sweep": "sweep_journal.jsonl sweep.csv pareto.csv pareto.png stack.csv",
        "robust": "robust_journal.jsonl robust.csv yield.csv quantiles.csv robust_sensitivity.csv robust_hist.png "
        "tornado.png",
        "identify": "model.toml fit.csv fit.png",
        "export": "pump.dxf",
        "report": "report.html",
    }.items()
}


#: The files a run writes into the output folder as it goes (:meth:`OutputRun.live`): its journal, which outlives
#: a run that never committed (``--resume`` reads it), so it may be in the folder without a manifest entry.
LIVE_FILES = frozenset({"sweep_journal.jsonl", "robust_journal.jsonl"})


def file_owner(name: str) -> str | None:
    """The command whose output ``name`` is (:data:`OUTPUT_FILES`), or None for a name no command writes.

    >>> file_owner("sensitivity.csv"), file_owner("robust_sensitivity.csv"), file_owner("notes.txt")
    ('design', 'robust', None)
    """
    return next((command for command, names in OUTPUT_FILES.items() if name in names), None)


class OutputError(VdesignError, OSError):
    """The output folder cannot be created, locked or written (one line naming the path and the cause).

    Bad input (the folder the user named), so a :class:`~vdesign.errors.VdesignError`; an :class:`OSError` too, so
    code that catches file-system errors still catches it.
    """


def _short(text: str, limit: int = 60) -> str:
    """``repr`` of ``text`` cut to about ``limit`` characters (names in messages can be megabytes long)."""
    return repr(text) if len(text) <= limit else repr(text[:limit]) + f"... ({len(text)} characters)"


def _strerror(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


# ------------------------------------------------------------------------------------------ folder names
def folder_name(name: str) -> str:
    """A safe single folder name for a study ``name``: the default output folder is ``out/<folder_name>``.

    Letters and digits of any script and ``- _ . +`` are kept (NFC-normalised); every other character (path
    separators, whitespace, control characters, newlines, ``: * ? " < > |``) becomes ``_``, a run of them one
    ``_``; leading and trailing ``. _ - +`` go (no hidden folder, no ``..``, nothing read as an option); a
    Windows device name gets a trailing ``_``; the result is cut to :data:`MAX_FOLDER_NAME_BYTES` bytes of
    UTF-8. A name with nothing left is refused.

    Raises
    ------
    OutputError
        When no letter or digit is left (``""``, ``"."``, ``"../.."``).

    Examples
    --------
    >>> folder_name("prototype_design")
    'prototype_design'
    >>> folder_name("../../etc/x"), folder_name("/abs/name"), folder_name("two\\nlines\\tpump")
    ('etc_x', 'abs_name', 'two_lines_pump')
    >>> folder_name("Pompe à palettes"), folder_name("NUL")
    ('Pompe_à_palettes', 'NUL_')
    """
    text = unicodedata.normalize("NFC", name)
    parts: list[str] = []
    for c in text:
        if (c.isalnum() and c.isprintable()) or c in "-_.+":
            parts.append(c)
        elif not parts or parts[-1] != "\0":
            parts.append("\0")  # a run of replaced characters becomes one ``_``
    kept = "".join(parts).replace("\0", "_")
    kept = kept.strip("._-+").encode("utf-8")[: MAX_FOLDER_NAME_BYTES - 1].decode("utf-8", errors="ignore")
    kept = kept.rstrip("._-+")
    if kept.split(".")[0].upper() in _RESERVED:
        kept += "_"
    if not kept:
        raise OutputError(
            f"study name {_short(name)} gives no folder name (it has no letter or digit): "
            "give the study a name, or an output folder with -o DIR"
        )
    return kept


def make_folder(path: str | Path, what: str = "output folder") -> Path:
    """Create ``path`` (and its parents) as a folder, or explain in one line why it cannot be one.

    Raises
    ------
    OutputError
        ``path`` or one of its parents is a file, or the file system refuses (permissions, read-only).
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{what} {path} exists and is not a folder")
    broken = next((p for p in (path, *path.parents) if p.is_symlink() and not p.exists()), None)
    if broken is not None:  # mkdir would say "File exists" of a name that resolves to nothing
        raise OutputError(
            f"cannot create {what} {path}: {broken} is a link to {os.readlink(broken)}, which does not exist"
        )
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        blocker = next((p for p in (path, *path.parents) if p.exists() and not p.is_dir()), None)
        if blocker is not None:
            raise OutputError(f"cannot create {what} {path}: {blocker} is a file") from None
        raise OutputError(f"cannot create {what} {path}: {_strerror(exc)}") from None
    if not os.access(path, os.W_OK | os.X_OK):
        read_only = hasattr(os, "statvfs") and os.statvfs(path).f_flag & getattr(os, "ST_RDONLY", 1)
        raise OutputError(
            f"{what} {path} is not writable ({'read-only file system' if read_only else 'permission denied'})"
        )
    return path


def output_dir(out: str | Path | None, study_name: str) -> Path:
    """The output folder, created if needed: ``out`` when given, else ``out/<folder_name(study_name)>``.

    The study name never becomes a path of its own (see :func:`folder_name`): whatever it holds, the default
    folder is one level below ``out/``.
    """
    path = Path(out) if out is not None else Path("out") / folder_name(study_name)
    return make_folder(path)


# ---------------------------------------------------------------------------------------- atomic writers
def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary sibling and an atomic rename; nothing is left on failure.

    Raises
    ------
    OutputError
        The file system refused (full disk, permissions, read-only, a folder at ``path``): names the path.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"cannot write {path}: it is a folder")
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name[:40]}.", suffix=".tmp")
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {_strerror(exc)}") from None
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600 files; results are for everyone who may read
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"cannot write {path}: {_strerror(exc)}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def _escape_formula(value: Any) -> Any:
    """A text cell a spreadsheet would evaluate (``=``, ``+``, ``-``, ``@``, tab, CR first) gets a leading ``'``.

    A carriage return inside text becomes a newline (the CSV writer quotes a cell holding a newline, but not one
    holding a bare CR, which readers take for the end of a row).

    >>> [_escape_formula(v) for v in ("=1+1", "-5 mm", "@SUM(A1)", "ok", "a\\r\\nb", -5.0, 3)]
    ["'=1+1", "'-5 mm", "'@SUM(A1)", 'ok', 'a\\nb', -5.0, 3]
    """
    if not isinstance(value, str):
        return value
    text = value.replace("\r\n", "\n").replace("\r", "\n")
    return "'" + text if value.startswith(_FORMULA_START) else text


def _escape_text_cells(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` with formula-like text cells and column names escaped; numbers are left as they are."""
    from pandas.api.types import is_object_dtype, is_string_dtype

    text_columns = [c for c in frame.columns if is_object_dtype(frame[c]) or is_string_dtype(frame[c])]
    columns = [_escape_formula(str(c)) if isinstance(c, str) else c for c in frame.columns]
    if not text_columns and columns == list(frame.columns):
        return frame
    frame = frame.copy()
    for column in text_columns:
        frame[column] = frame[column].map(_escape_formula)
    frame.columns = columns
    return frame


def write_csv(frame: pd.DataFrame | Mapping[str, Any], path: str | Path, float_format: str = "%.9g") -> Path:
    """Write a table as CSV (no index, ``%.9g`` floats so equal runs give equal bytes).

    Text cells that start like a spreadsheet formula are prefixed with ``'`` (OWASP's advice against CSV
    injection); numeric cells, negative numbers included, are written as numbers. ``frame`` is a pandas
    DataFrame or ``{column: 1-D array}`` (no pandas needed: :func:`csv_text`).
    """
    return atomic_write_text(path, csv_text(frame, float_format))


_PLAIN_FORMAT = r"%[-+ #0]*\d*(\.\d+)?[eEfFgG]"


def csv_text(frame: pd.DataFrame | Mapping[str, Any], float_format: str = "%.9g") -> str:
    """The text ``pandas.DataFrame(frame).to_csv(index=False, float_format=float_format, lineterminator="\\n")``
    writes after :func:`_escape_text_cells`, faster, and for a mapping without importing pandas.

    Float, integer and bool columns (every long table vdesign writes) are formatted a row at a time with one
    ``%`` format of the whole row (C-level formatting of each value, one Python operation per row); NaN
    becomes the empty field as in pandas. A mapping may also hold text columns (written through :mod:`csv`,
    quoted as pandas quotes them). Anything else (object, nullable or date columns, a non-``%`` format) goes
    through pandas unchanged. 10 000 rows by 17 columns: 0.19 s against pandas' 0.56 s (load 12 on 2 cores).

    >>> csv_text({"x_mm": [1.0, float("nan"), -0.0], "n": [1, 2, 3], "ok": [True, False, True]})
    'x_mm,n,ok\\n1,1,True\\n,2,False\\n-0,3,True\\n'
    """
    import csv
    import io
    import re

    import numpy as np

    plain = re.fullmatch(_PLAIN_FORMAT, float_format) is not None
    if isinstance(frame, Mapping):
        names = [_escape_formula(k) if isinstance(k, str) else k for k in frame]
        # a list of str stays a list (numpy would drop trailing NUL characters)
        columns = [_text_or_array(frame[k]) for k in frame]
        shapes = {(len(c),) if isinstance(c, list) else c.shape for c in columns}
        kinds = {"U" if isinstance(c, list) else c.dtype.kind for c in columns}
        if plain and len(shapes) == 1 and len(next(iter(shapes))) == 1 and kinds <= set("fiubU"):
            if "U" not in kinds and len(names) > 1:
                return _numeric_text(names, columns, float_format)
            buffer = io.StringIO()
            writer = csv.writer(buffer, lineterminator="\n")
            writer.writerow(names)
            writer.writerows(zip(*[_cells(c, float_format) for c in columns], strict=True))
            return buffer.getvalue()
        import pandas as pd

        frame = pd.DataFrame(dict(frame))
    frame = _escape_text_cells(frame)
    fast = plain and frame.shape[1] > 1 and frame.columns.nlevels == 1  # one column: pandas quotes a lone ""
    if fast and all(isinstance(d, np.dtype) and d.kind in "fiub" and d.itemsize >= 4 for d in frame.dtypes):
        arrays = [frame.iloc[:, j].to_numpy() for j in range(frame.shape[1])]
        return _numeric_text(list(frame.columns), arrays, float_format)
    return str(frame.to_csv(index=False, float_format=float_format, lineterminator="\n"))


def _numeric_text(names: list[Any], columns: list[Any], float_format: str) -> str:
    """CSV of numeric columns: a header through :mod:`csv`, the body one ``%`` row format per row."""
    import csv
    import io
    import re

    head = io.StringIO()
    csv.writer(head, lineterminator="\n").writerow(names)
    specs = {"f": float_format, "i": "%d", "u": "%d", "b": "%s"}
    row = ",".join(specs[c.dtype.kind] for c in columns) + "\n"
    body = "".join([row % values for values in zip(*[c.tolist() for c in columns], strict=True)])
    nan = float_format % float("nan")  # "nan", "NAN", "+nan", "  nan": pandas writes NaN as an empty field
    if nan in body:
        body = re.sub(rf"(?<![^,\n]){re.escape(nan)}(?![^,\n])", "", body)
    return head.getvalue() + body


def _text_or_array(values: Any) -> Any:
    """A sequence of str as a list, anything else as a numpy array."""
    import numpy as np

    if not isinstance(values, np.ndarray) and len(values) > 0 and all(isinstance(v, str) for v in values):
        return list(values)
    return np.asarray(values)


def _cells(column: Any, float_format: str) -> list[str]:
    """A column's cells as pandas writes them (NaN empty, floats through ``float_format``)."""
    if isinstance(column, list):
        return [_escape_formula(v) for v in column]
    if column.dtype.kind == "f":
        return ["" if v != v else float_format % v for v in column.tolist()]
    return [str(v) for v in column.tolist()]


# ---------------------------------------------------------------------------------------------- manifest
def _versions(packages: Iterable[str]) -> dict[str, str]:
    versions = {}
    for name in packages:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def _inside_name(name: Any) -> bool:
    """``name`` is a relative path that stays inside its folder (no absolute path, no ``..``, no drive)."""
    if not isinstance(name, str) or not name or "\\" in name or "\x00" in name:
        return False
    pure = PurePosixPath(name)
    return not pure.is_absolute() and ".." not in pure.parts and pure.parts[0] != "." and ":" not in pure.parts[0]


def read_manifest(folder: str | Path) -> dict[str, Any]:
    """The manifest of ``folder`` as ``{"format": 2, "runs": {command: entry}}`` (no runs when there is none).

    The earlier flat manifest (one run: ``{"command": ..., "files": ...}``) is read as that one run.

    Raises
    ------
    OutputError
        ``manifest.json`` is not a regular file, not UTF-8 JSON, not an object, of a newer format, or lists a
        file outside the folder: one line naming the file and the cause.
    """
    path = Path(folder) / MANIFEST
    try:
        info = path.lstat()
    except FileNotFoundError:
        return {"format": MANIFEST_FORMAT, "runs": {}}
    except OSError as exc:
        raise OutputError(f"{path}: cannot read: {_strerror(exc)}") from None
    if not stat.S_ISREG(info.st_mode):
        raise OutputError(f"{path}: not a vdesign manifest (a folder, link or device, not a regular file)")
    if info.st_size > _MAX_MANIFEST_BYTES:
        raise OutputError(f"{path}: not a vdesign manifest ({info.st_size} bytes is too large for one)")
    try:
        data = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise OutputError(f"{path}: cannot read: {_strerror(exc)}") from None
    except UnicodeDecodeError:
        raise OutputError(f"{path}: not a vdesign manifest (not UTF-8 text)") from None
    except json.JSONDecodeError as exc:
        raise OutputError(f"{path}: not a vdesign manifest (invalid JSON: {exc.msg} at line {exc.lineno})") from None
    except RecursionError:
        raise OutputError(f"{path}: not a vdesign manifest (nested too deeply)") from None
    if not isinstance(data, dict):
        raise OutputError(f"{path}: not a vdesign manifest (a JSON object; this holds a {type(data).__name__})")
    if "runs" in data:
        if data.get("format") != MANIFEST_FORMAT:
            found = data.get("format")
            raise OutputError(f"{path}: not a vdesign manifest of format {MANIFEST_FORMAT} (format {found!r})")
        runs = data["runs"]
        if not isinstance(runs, dict):
            raise OutputError(f"{path}: not a vdesign manifest (runs must be an object of one entry per command)")
    elif "command" in data:
        runs = {str(data["command"]): data}
    else:
        raise OutputError(f"{path}: not a vdesign manifest (neither runs nor command)")
    for command, entry in runs.items():
        if not command.strip():
            raise OutputError(f"{path}: not a vdesign manifest (a run without a command name: {command!r})")
        if not isinstance(entry, dict):
            raise OutputError(f"{path}: not a vdesign manifest (runs.{command} must be an object)")
        files = entry.get("files", [])
        if not isinstance(files, list):
            raise OutputError(f"{path}: not a vdesign manifest (runs.{command}.files must be a list of file names)")
        for name in files:
            if not _inside_name(name):
                raise OutputError(
                    f"{path}: not a vdesign manifest (runs.{command}.files lists {name!r}, not a file in the folder)"
                )
        for key in ("study", "packages"):
            if entry.get(key) is not None and not isinstance(entry[key], dict):
                raise OutputError(f"{path}: not a vdesign manifest (runs.{command}.{key} must be an object)")
    return {"format": MANIFEST_FORMAT, "runs": runs}


def _study_sha(entry: dict[str, Any]) -> str | None:
    study = entry.get("study")
    return study.get("sha256") if isinstance(study, dict) else None


def _remove_listed(folder: Path, names: Iterable[str]) -> list[str]:
    """Remove the listed regular files (or links) of ``folder``; returns the names removed."""
    removed = []
    for name in sorted(set(names)):
        path = folder / name
        try:
            if path.is_symlink() or path.is_file():
                path.unlink()
                removed.append(name)
        except OSError:
            continue  # a file that cannot go stays; it is no longer listed, so no report shows it as this run's
    return removed


def _plan_manifest(
    folder: Path,
    command: str,
    study: Study | None,
    files: Iterable[str],
    solver_options: dict[str, Any] | None,
    seed: int | None,
    extra: dict[str, Any] | None,
) -> tuple[str, list[str], list[str]]:
    """This run's manifest: its text, the stale files of the command's earlier run to remove, the notes to show.

    Nothing is written: :meth:`OutputRun.commit` lands the text with the run's files (or none of it).
    """
    from vdesign.study import study_hash

    written = sorted(set(files))
    for name in written:
        if not _inside_name(name):
            raise ValueError(f"manifest file names are relative to the folder, got {name!r}")
    entry: dict[str, Any] = {
        "command": command,
        "argv": list(sys.argv),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "packages": _versions(_PACKAGES),
        "files": written,
        "solver_options": solver_options or {},
        "seed": seed,
        "study": (
            {"name": study.name, "source": study.source, "sha256": study_hash(study)} if study is not None else None
        ),
    }
    if extra:
        entry.update({k: v for k, v in extra.items() if k not in entry})
    runs = read_manifest(folder)["runs"]
    notes = []
    earlier = runs.pop(command, None)
    stale_own = [f for f in (earlier or {}).get("files", []) if f not in written]
    kept: dict[str, dict[str, Any]] = {}
    for other, other_entry in runs.items():
        # a file this run wrote is this run's now (another variant of the command wrote it before: identify's
        # methods); distinct commands own distinct names (OUTPUT_FILES)
        remaining = [f for f in other_entry.get("files", []) if f not in written]
        if remaining or not other_entry.get("files"):
            kept[other] = {**other_entry, "files": remaining}
            if _study_sha(other_entry) != _study_sha(entry):
                named = other_entry.get("study")
                name = str(named.get("name", "?")) if isinstance(named, dict) else "?"
                notes.append(
                    f"{folder} also holds the {other} run of another study ({_short(name)}); its files are kept"
                )
    protected = set(written) | {f for e in kept.values() for f in e["files"]} | {MANIFEST, LOCK}
    text = json.dumps({"format": MANIFEST_FORMAT, "runs": {**kept, command: entry}}, indent=2, sort_keys=True) + "\n"
    stale = sorted({f for f in stale_own if f not in protected})
    return text, stale, notes


def _merge_manifest(
    folder: Path,
    command: str,
    study: Study | None,
    files: Iterable[str],
    solver_options: dict[str, Any] | None,
    seed: int | None,
    extra: dict[str, Any] | None,
) -> tuple[Path, list[str]]:
    """Write this run's entry into the folder's manifest, drop stale runs and files; the notes to show."""
    text, stale, notes = _plan_manifest(folder, command, study, files, solver_options, seed, extra)
    path = atomic_write_text(folder / MANIFEST, text)
    removed = _remove_listed(folder, stale)
    if removed:
        notes.append(f"removed {', '.join(removed)} of the earlier {command} run in {folder} (not written this time)")
    return path, notes


def write_manifest(
    folder: str | Path,
    command: str,
    study: Study | None = None,
    files: Iterable[str] = (),
    solver_options: dict[str, Any] | None = None,
    seed: int | None = None,
    extra: dict[str, Any] | None = None,
) -> Path:
    """Write this command's entry of ``manifest.json``: what ran, on what, with which versions, which files.

    The command's earlier entry is replaced, and the files it listed that this run did not write are removed;
    entries of other commands stay with their files (whatever their study). See the module docstring for the
    schema. Prefer :func:`open_run`, which also locks and stages the folder.
    """
    return _merge_manifest(Path(folder), command, study, files, solver_options, seed, extra)[0]


# ---------------------------------------------------------------------------------------------- the lock
def _lock_fd(fd: int) -> bool:
    """Take an exclusive lock on an open file without waiting; False when another process holds it."""
    if sys.platform == "win32":  # pragma: no cover - exercised on Windows only
        import msvcrt

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


class _FolderLock:
    """An exclusive lock file in the output folder holding ``pid command since``.

    The lock is an OS file lock (``flock``) on ``.vdesign.lock``, so it ends with its process, however that
    process ends: the lock file of a killed run is stale and the next run takes it over. The pid in the file
    only tells the user who holds the lock.
    """

    def __init__(self, folder: Path, command: str) -> None:
        self.folder = folder
        self.path = folder / LOCK
        self.command = command
        self.fd: int | None = None

    def _holder(self) -> str:
        try:
            text = self.path.read_text(encoding="utf-8", errors="replace").split()
        except OSError:
            text = []
        if not text:
            return "another vdesign run"
        since = f" since {text[2]}" if len(text) > 2 else ""
        return f"vdesign pid {text[0]} ({' '.join(text[1:2])}{since})"

    def acquire(self) -> None:
        flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
        for _ in range(20):
            try:
                fd = os.open(self.path, flags, 0o644)
            except OSError as exc:
                cause = f"{LOCK} is a symbolic link" if exc.errno == errno.ELOOP else f"{_strerror(exc)} ({LOCK})"
                raise OutputError(f"cannot write in output folder {self.folder}: {cause}") from None
            if not _lock_fd(fd):
                os.close(fd)
                raise OutputError(
                    f"output folder {self.folder} is in use by {self._holder()}: wait for that run to end, "
                    "or write to another folder with -o"
                )
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.path, follow_symlinks=False))
            except FileNotFoundError:
                same = False
            if not same:  # the holder removed the file between our open and lock: lock the new one
                os.close(fd)
                continue
            record = f"{os.getpid()} {self.command.split()[0]} {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}\n"
            try:
                os.ftruncate(fd, 0)
                os.write(fd, record.encode())
            except OSError as exc:
                os.close(fd)
                raise OutputError(f"cannot write in output folder {self.folder}: {_strerror(exc)}") from None
            self.fd = fd
            return
        raise OutputError(f"cannot lock output folder {self.folder}: the lock file keeps changing")

    def release(self) -> None:
        if self.fd is None:
            return
        with contextlib.suppress(OSError):
            if os.path.samestat(os.fstat(self.fd), os.stat(self.path, follow_symlinks=False)):
                self.path.unlink()
        os.close(self.fd)
        self.fd = None


# ----------------------------------------------------------------------------------------------- the run
class OutputRun:
    """One command's writes into one output folder: locked, staged, committed with its manifest entry.

    Use through :func:`open_run`. :meth:`file` gives the path to write a result to (in the staging folder;
    it moves into the output folder at :meth:`commit`); :meth:`live` gives a path in the output folder itself
    for a file that must survive a crash as it is written (the sweep journal). Both record the name for the
    manifest.
    """

    def __init__(self, folder: Path, command: str, study: Study | None = None) -> None:
        self.folder = folder
        self.command = command
        self.study = study
        self.staging = folder / f"{_STAGING_PREFIX}{os.getpid()}"
        self.files: list[str] = []
        self._staged: list[str] = []
        self.committed = False
        self.notes: list[str] = []
        #: what the run found and did about a commit a killed run left in the folder (shown with its notes)
        self.recovered: list[str] = []

    def _record(self, name: str) -> None:
        if not _inside_name(name) or "/" in name:
            raise ValueError(f"an output file is a plain name in the output folder, got {name!r}")
        owner = file_owner(name)
        mine = self.command.split()[0]
        if owner is not None and owner != mine:
            raise ValueError(f"{name} is a file of vdesign {owner}: vdesign {mine} cannot write it (OUTPUT_FILES)")
        if owner is None and mine in OUTPUT_FILES:  # a command's names are all registered, so none can clash
            raise ValueError(f"{name} is not one of the files of vdesign {mine} (OUTPUT_FILES)")
        target = self.folder / name
        if target.is_dir() and not target.is_symlink():
            raise OutputError(f"cannot write {target}: it is a folder")
        if name not in self.files:
            self.files.append(name)

    def file(self, name: str) -> Path:
        """The path to write result ``name`` to; it lands in the output folder when the run commits."""
        self._record(name)
        if name not in self._staged:
            self._staged.append(name)
        return self.staging / name

    def live(self, name: str) -> Path:
        """The path of ``name`` in the output folder itself, written as the run goes (listed in the manifest)."""
        if name not in LIVE_FILES:
            raise ValueError(f"{name} is not a file a run writes as it goes (LIVE_FILES)")
        self._record(name)
        return self.folder / name

    def shown(self, path: str | Path) -> str:
        """``path`` (or a message naming it) as the user knows it: a staged file is named by where it lands."""
        return str(path).replace(str(self.staging), str(self.folder))

    def commit(
        self,
        solver_options: dict[str, Any] | None = None,
        seed: int | None = None,
        extra: dict[str, Any] | None = None,
    ) -> list[str]:
        """Move the staged files into the output folder and write the manifest entry; returns notes to show.

        All or nothing, against errors, signals and a crash: a commit record in the staging folder says what
        moves (:func:`_land`); SIGINT, SIGTERM, SIGHUP and SIGQUIT wait until the files are in place, and a run
        killed on the way (SIGKILL, power loss) is completed or undone by the next run in the folder
        (:func:`_recover`), so the folder holds the earlier run, complete, or this one, and its manifest
        says which.
        """
        landing = [n for n in self._staged if (self.staging / n).is_file()]
        files = [f for f in self.files if f in landing or (f not in self._staged and (self.folder / f).exists())]
        text, stale, notes = _plan_manifest(self.folder, self.command, self.study, files, solver_options, seed, extra)
        atomic_write_text(self.staging / _STAGED_MANIFEST, text)
        replaced = [n for n in landing if (self.folder / n).exists() or (self.folder / n).is_symlink()]
        record = {"format": 1, "command": self.command, "phase": "prepare", "land": landing, "aside": replaced,
                  "stale": stale}  # fmt: skip
        with _signals_deferred() as caught:
            removed = _land(self.folder, self.staging, record, caught)
            self.files = sorted(files)
            self.committed = True
        if removed:
            earlier = f"the earlier {self.command} run in {self.folder}"
            notes.append(f"removed {', '.join(removed)} of {earlier} (not written this time)")
        self.notes = [*self.recovered, *notes]
        return self.notes

    def _clean_staging(self) -> None:
        """Remove the staging folders in the output folder, completing or undoing a commit a killed run left."""
        for stale in self.folder.glob(f"{_STAGING_PREFIX}*"):
            with contextlib.suppress(OSError):
                if stale.is_symlink() or not stale.is_dir():
                    stale.unlink()
                    continue
                with _signals_deferred():  # the recovery moves files as a commit does
                    done, note = _recover(stale)
                if note:
                    self.recovered.append(note)
                if done:  # a commit that could not be finished keeps its files for the next run to finish
                    shutil.rmtree(stale)


# ------------------------------------------------------------------------------------------- the commit
#: The commit record in a run's staging folder (:func:`_land`), the replaced files' folder and the staged manifest.
_COMMIT_RECORD = "commit.json"
_ASIDE = ".replaced"
_STAGED_MANIFEST = ".manifest.json"
#: Signals whose handlers wait while a commit moves files (their action follows once the files are in place).
_DEFERRED = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT") if hasattr(signal, n))
#: Test seam, not a setting: with ``VDESIGN_COMMIT_PAUSE=aside`` (the replaced files moved aside, nothing landed)
#: or ``=landing`` (the first file landed), a commit writes ``paused`` into its staging folder at that point and
#: waits there until a deferred signal arrives (at most :data:`_PAUSE_S`), so that tests can interrupt a real
#: commit there with SIGINT, SIGTERM or SIGKILL.
COMMIT_PAUSE_ENV = "VDESIGN_COMMIT_PAUSE"
_PAUSE_S = 600.0


@contextlib.contextmanager
def _signals_deferred() -> Iterator[list[int]]:
    """SIGINT, SIGTERM, SIGHUP and SIGQUIT wait until the block ends, then act as they would have: the handler
    that was installed runs (Ctrl-C raises KeyboardInterrupt, the CLI's SIGTERM handler its interrupt) or the
    default action ends the process. Outside the main thread (where Python runs no signal handler) the block
    runs as it is; the commit record still covers it."""
    caught: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield caught
        return
    previous: dict[int, Any] = {}

    def hold(signum: int, frame: Any) -> None:
        caught.append(signum)

    try:
        for number in _DEFERRED:
            previous[number] = signal.signal(number, hold)
        yield caught
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler if handler is not None else signal.SIG_DFL)
        for number in dict.fromkeys(caught):
            signal.raise_signal(number)


def _pause_for_test(staging: Path, point: str, caught: list[int]) -> None:
    """The :data:`COMMIT_PAUSE_ENV` test seam (a no-op unless the variable names ``point``)."""
    if os.environ.get(COMMIT_PAUSE_ENV) != point:
        return
    (staging / "paused").write_text(point, encoding="utf-8")
    deadline = time.monotonic() + _PAUSE_S
    while not caught and time.monotonic() < deadline:
        time.sleep(0.01)


def _sync_dir(folder: Path) -> None:
    """Make the renames in ``folder`` durable (a no-op where folders cannot be opened or synced)."""
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _write_record(staging: Path, record: dict[str, Any]) -> None:
    """Write the commit record durably and atomically (a reader sees the earlier record or this one, whole)."""
    tmp = staging / f".{_COMMIT_RECORD}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_NOFOLLOW", 0), 0o644)
    try:
        os.write(fd, json.dumps(record, sort_keys=True).encode("utf-8"))
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, staging / _COMMIT_RECORD)
    _sync_dir(staging)


def _land(folder: Path, staging: Path, record: dict[str, Any], caught: list[int]) -> list[str]:
    """Move a run's staged files and manifest into ``folder`` as the commit record says; the stale files removed.

    Two phases, each written to the record before its first move: ``prepare`` moves the files the run replaces
    into the staging folder's ``.replaced`` (an immutable or undeletable file fails here, before anything
    landed); ``commit`` moves the new files in and the manifest last. The record's phase decides what an
    interruption leads to: the next run (:func:`_recover`) puts the replaced files back after ``prepare`` and
    finishes the moves after ``commit``. An error on the way undoes the moves here and is raised as one line.
    """
    aside = staging / _ASIDE
    moved: list[str] = []
    landed: list[str] = []
    current = folder
    try:
        aside.mkdir(exist_ok=True)
        _write_record(staging, record)
        for name in record["aside"]:
            current = folder / name
            os.replace(current, aside / name)
            moved.append(name)
        _sync_dir(folder)
        _pause_for_test(staging, "aside", caught)
        current = staging
        _write_record(staging, {**record, "phase": "commit"})
        for name in record["land"]:
            current = folder / name
            os.replace(staging / name, current)
            landed.append(name)
            if len(landed) == 1:
                _pause_for_test(staging, "landing", caught)
        current = folder / MANIFEST
        os.replace(staging / _STAGED_MANIFEST, current)
    except OSError as exc:
        # undo in reverse: the landed files back to staging, the decision back to prepare, the replaced files back;
        # a step that fails leaves the record for the next run to finish the undo
        try:
            for name in reversed(landed):
                os.replace(folder / name, staging / name)
            _write_record(staging, {**record, "phase": "prepare"})
            for name in reversed(moved):
                os.replace(aside / name, folder / name)
            (staging / _COMMIT_RECORD).unlink()
        except OSError:
            pass
        if isinstance(exc, OutputError):
            raise
        raise OutputError(f"cannot write {current}: {_strerror(exc)}") from None
    removed = _remove_listed(folder, record["stale"])
    _sync_dir(folder)
    with contextlib.suppress(OSError):
        (staging / _COMMIT_RECORD).unlink()  # done: the staging folder (and what was replaced) can go
    return removed


def _read_record(staging: Path) -> dict[str, Any] | None:
    """The commit record of a staging folder, or None when no commit began there (or the file is not ours)."""
    path = staging / _COMMIT_RECORD
    try:
        if not stat.S_ISREG(path.lstat().st_mode) or path.lstat().st_size > _MAX_MANIFEST_BYTES:
            return None
        record = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(record, dict) or record.get("phase") not in ("prepare", "commit"):
        return None
    for key in ("land", "aside", "stale"):
        names = record.get(key)
        if not isinstance(names, list) or not all(_inside_name(n) and "/" not in n for n in names):
            return None
    return record


def _recover(staging: Path) -> tuple[bool, str | None]:
    """Finish or undo the commit a killed run left in ``staging``: ``(done, note)``; not done keeps the folder.

    No record: the run never began to commit, nothing of it is in the output folder (its staged files are
    dropped). Phase ``prepare``: the replaced files go back (the earlier run, complete). Phase ``commit``: the
    remaining staged files and the manifest move in and the stale files go (the interrupted run, complete).
    """
    record = _read_record(staging)
    if record is None:
        return True, None
    folder = staging.parent
    command = str(record.get("command", "?")).split()[0] if record.get("command") else "?"
    try:
        if record["phase"] == "commit":
            for name in record["land"]:
                if (staging / name).is_file():
                    os.replace(staging / name, folder / name)
            if (staging / _STAGED_MANIFEST).is_file():
                os.replace(staging / _STAGED_MANIFEST, folder / MANIFEST)
            _remove_listed(folder, record["stale"])
            note = f"completed the interrupted commit of a {command} run in {folder} (its files and manifest entry)"
        else:
            aside = staging / _ASIDE
            for name in record["aside"]:
                if (aside / name).exists() or (aside / name).is_symlink():
                    os.replace(aside / name, folder / name)
            note = f"restored the files of the earlier {command} run in {folder} (a run that replaced them was killed)"
        _sync_dir(folder)
        (staging / _COMMIT_RECORD).unlink()
    except OSError as exc:
        return False, f"cannot finish the interrupted commit in {staging}: {_strerror(exc)} (kept for the next run)"
    return True, note


def settle_folder(folder: str | Path) -> list[str]:
    """Complete or undo a commit a killed run left in ``folder`` (as the next run into it would); the notes.

    For readers of a folder that write no run into it (``vdesign report``): they then see one whole run of
    each command. Nothing happens when the folder has no staging folder, or a live run holds its lock (that
    run's own commit is under way).
    """
    folder = Path(folder)
    if not folder.is_dir() or not any(folder.glob(f"{_STAGING_PREFIX}*")):
        return []
    lock = _FolderLock(folder, "report")
    try:
        lock.acquire()
    except OutputError:
        return []
    try:
        run = OutputRun(folder, "report")
        run._clean_staging()
        return run.recovered
    finally:
        lock.release()


def _refuse_unlisted(folder: Path, command: str, manifest: dict[str, Any]) -> None:
    """Refuse, before any work, a run whose output names are taken in ``folder`` by files no run wrote.

    A file the manifest lists is a vdesign result, which a run of its command may replace; a file it does not
    list is the user's (a log, a cases or motor table, a study copied there: maybe this very run's input), which
    no run replaces. A journal (:data:`LIVE_FILES`) is vdesign's even unlisted: it outlives an interrupted run.
    """
    mine = command.split()[0]
    listed = {name for entry in manifest["runs"].values() for name in entry.get("files", [])}
    for name in sorted(OUTPUT_FILES.get(mine, frozenset()) - LIVE_FILES - listed):
        target = folder / name
        if target.is_symlink() or target.exists():
            raise OutputError(
                f"cannot write {target}: the folder holds a {name} that no vdesign run wrote ({MANIFEST} does not "
                f"list it; an input of this run, or your own file?) and vdesign {mine} would replace it: move it, "
                "or give another -o"
            )


@contextlib.contextmanager
def open_run(out: str | Path | None, study_name: str, command: str, study: Study | None = None) -> Iterator[OutputRun]:
    """Lock the output folder of a run (see :func:`output_dir`), stage its files, clean up however it ends.

    On leaving the block the staging folder is removed (after :meth:`OutputRun.commit` it is empty; without a
    commit nothing the run staged reaches the output folder) and the lock is released. A file-system error on
    the way (full disk, permission, read-only) becomes one :class:`OutputError` naming the output path.

    Raises
    ------
    OutputError
        The folder cannot be created or locked (another run holds it: the message names its pid), or its
        manifest is unreadable.
    """
    folder = output_dir(out, study_name)
    lock = _FolderLock(folder, command)
    lock.acquire()
    run = OutputRun(folder, command, study)
    try:
        # staging folders of killed runs (we hold the lock: no live run owns them); a commit one of them began is
        # finished or undone first, so the folder holds one whole run of each command
        run._clean_staging()
        manifest = read_manifest(folder)  # a folder whose manifest is not ours is refused before any work
        _refuse_unlisted(folder, command, manifest)
        try:
            run.staging.mkdir()
        except OSError as exc:
            raise OutputError(f"cannot write in output folder {folder}: {_strerror(exc)}") from None
        try:
            yield run
        except OutputError as exc:
            raise OutputError(run.shown(str(exc))) from None
        except OSError as exc:
            inside = exc.filename is None or os.path.abspath(exc.filename).startswith(os.path.abspath(folder))
            if exc.errno not in _WRITE_ERRNOS or not inside:
                raise
            where = run.shown(exc.filename) if exc.filename else str(folder)
            raise OutputError(f"cannot write {where}: {_strerror(exc)}") from None
    finally:
        run._clean_staging()
        lock.release()
