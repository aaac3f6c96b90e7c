"""Writers at the IO edge: CSV tables, the run manifest, plots; all written atomically.

A file is written to a temporary sibling and renamed into place, so a reader never sees half a file and a
crash never leaves a truncated table behind.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import tempfile
import time
from collections.abc import Iterable, Mapping
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from vdesign.study import Study

__all__ = ["atomic_write_text", "csv_text", "write_csv", "write_manifest", "output_dir", "OutputError"]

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


_UMASK = os.umask(0o022)
os.umask(_UMASK)


class OutputError(OSError):
    """The output folder cannot be created or written."""


def output_dir(out: str | Path | None, study_name: str) -> Path:
    """The output folder (``out/<study-name>/`` by default), created if needed."""
    path = Path(out) if out is not None else Path("out") / study_name
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create output folder {path}: {exc.strerror}") from None
    if not os.access(path, os.W_OK):
        raise OutputError(f"output folder {path} is not writable")
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and an atomic rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600 files; results are for everyone who may read
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_csv(frame: pd.DataFrame | Mapping[str, Any], path: str | Path, float_format: str = "%.9g") -> Path:
    """Write a table as CSV (no index, ``%.9g`` floats so equal runs give equal bytes).

    ``frame`` is a pandas DataFrame or ``{column: 1-D array}`` (no pandas needed: :func:`csv_text`).
    """
    return atomic_write_text(path, csv_text(frame, float_format))


_PLAIN_FORMAT = r"%[-+ #0]*\d*(\.\d+)?[eEfFgG]"


def csv_text(frame: pd.DataFrame | Mapping[str, Any], float_format: str = "%.9g") -> str:
    """The text ``pandas.DataFrame(frame).to_csv(index=False, float_format=float_format, lineterminator="\\n")``
    writes, faster, and for a mapping without importing pandas.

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
        names = list(frame)
        # a list of str stays a list (numpy would drop trailing NUL characters)
        columns = [_text_or_array(frame[k]) for k in names]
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
        return column
    if column.dtype.kind == "f":
        return ["" if v != v else float_format % v for v in column.tolist()]
    return [str(v) for v in column.tolist()]


def _versions(packages: Iterable[str]) -> dict[str, str]:
    versions = {}
    for name in packages:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def write_manifest(
    folder: str | Path,
    command: str,
    study: Study | None = None,
    files: Iterable[str] = (),
    solver_options: dict[str, Any] | None = None,
    seed: int | None = None,
    extra: dict[str, Any] | None = None,
) -> Path:
    """Write ``manifest.json``: what ran, on what, with which versions, producing which files."""
    from vdesign.study import study_hash

    manifest: dict[str, Any] = {
        "command": command,
        "argv": sys.argv,
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "packages": _versions(_PACKAGES),
        "files": sorted(files),
        "solver_options": solver_options or {},
        "seed": seed,
    }
    if study is not None:
        manifest["study"] = {"name": study.name, "source": study.source, "sha256": study_hash(study)}
    if extra:
        manifest.update(extra)
    return atomic_write_text(Path(folder) / "manifest.json", json.dumps(manifest, indent=2, sort_keys=True) + "\n")
