"""A per-user memo of parsed study-file quantities, so a run whose quantities were seen before needs no pint.

Importing pint and building its registry costs about half a second of CPU, more than the rest of a
``vdesign simulate`` run. A quantity's SI value depends only on its text, the expected unit, pint's version
and vdesign's unit definitions (:mod:`vdesign.units`), so :func:`lookup` keeps ``(text, unit) -> value`` in
``<cache>/units-<key>.json`` (:func:`vdesign.codegen.cache_dir`), the key a hash of pint's version and of
``units.py`` itself (size and modification time). Only values that parsed and are finite are remembered;
anything else goes to pint every time, so every error message is pint's and vdesign's own. The file is
rewritten once at exit, atomically, merged with what other processes wrote meanwhile; a cache folder that
cannot be written only means the next run parses again.

Examples
--------
>>> lookup("17 mm", "m", lambda text, unit: 0.017)
0.017
"""

from __future__ import annotations

import atexit
import hashlib
import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ["lookup"]

_memo: dict[str, float] | None = None
_new: dict[str, float] = {}
_path: Path | None = None


def _file() -> Path:
    from importlib import metadata

    from vdesign.codegen import cache_dir

    units = Path(__file__).with_name("units.py")
    try:
        st = units.stat()
        stamp = f"{st.st_size}:{st.st_mtime_ns}"
    except OSError:
        stamp = "?"
    try:
        pint_version = metadata.version("pint")
    except metadata.PackageNotFoundError:
        pint_version = "?"
    key = hashlib.sha256(f"{pint_version}\0{stamp}".encode()).hexdigest()[:16]
    return cache_dir() / f"units-{key}.json"


def _read(path: Path) -> dict[str, float]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    if not isinstance(data, dict):
        return {}
    return {k: float(v) for k, v in data.items() if isinstance(k, str) and isinstance(v, float) and math.isfinite(v)}


def lookup(text: str, unit: str, parse: Callable[[str, str], float]) -> float:
    """The SI value of ``text`` in ``unit``: remembered, or ``parse(text, unit)`` (then remembered if finite).

    Parameters
    ----------
    text : str
        The quantity as the study file writes it.
    unit : str
        The SI unit expected.
    parse : callable
        ``(text, unit) -> float`` (:func:`vdesign.units._parse_string`); its exceptions propagate.
    """
    global _memo, _path
    if _memo is None:
        _path = _file()
        _memo = _read(_path)
    key = f"{unit}\x1f{text}"
    if key in _memo:
        return _memo[key]
    value = parse(text, unit)
    if math.isfinite(value):
        if not _new:
            atexit.register(_save)
        _memo[key] = value
        _new[key] = value
    return value


def _save() -> None:
    """Merge the new entries into the file (atomic rename); errors are ignored: it is a cache."""
    if not _new or _path is None:
        return
    try:
        _path.parent.mkdir(parents=True, exist_ok=True)
        merged = {**_read(_path), **_new}
        fd, tmp = tempfile.mkstemp(dir=_path.parent, prefix=".units-", suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            json.dump(merged, handle, sort_keys=True)
        os.replace(tmp, _path)
    except OSError:
        pass
