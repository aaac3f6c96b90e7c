"""How a result shows itself in a console or a notebook: a short ``repr`` and a small HTML table.

A result class mixes in :class:`Displayed` and names its headline numbers in ``_display_items()``; ``repr``
is then one line such as ``CheckResult(pump=vane N=9, ok=False, failed=2, warnings=0)`` (never the arrays it
holds) and ``_repr_html_`` the same items as a two-column table. This module imports nothing of vdesign.
"""

from __future__ import annotations

import html
import math
from typing import Any

__all__ = ["Displayed", "MAX_REPR", "short_value"]

#: The longest ``repr`` of a result [characters]; a longer one is cut with "...".
MAX_REPR = 2000


def short_value(value: Any) -> str:
    """A headline value as text: a float to four significant digits, a sequence by its length past four items.

    >>> short_value(0.000123456), short_value(("a", "b")), short_value(list(range(9)))
    ('0.0001235', "('a', 'b')", '[9 items]')
    """
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.4g}"
    if isinstance(value, (list, tuple)) and len(value) > 4:
        return f"[{len(value)} items]"
    text = repr(value) if isinstance(value, (tuple, list)) else str(value)
    return text if len(text) <= 200 else text[:200] + "..."


class Displayed:
    """Mixin: ``__repr__`` and ``_repr_html_`` from ``_display_items()`` (a dataclass using it sets ``repr=False``)."""

    def _display_items(self) -> dict[str, Any]:  # pragma: no cover - every result names its own
        return {}

    def _items(self) -> dict[str, Any]:
        try:
            items = dict(self._display_items())
        except Exception as exc:  # noqa: BLE001 - a repr never raises: a result without its numbers says why
            items = {"unavailable": f"{type(exc).__name__}: {exc}"}
        warnings = getattr(self, "warnings", None)
        if warnings is not None:
            items["warnings"] = len(warnings)
        return items

    def __repr__(self) -> str:
        """``Name(key=value, ...)`` of the headline items, at most :data:`MAX_REPR` characters."""
        body = ", ".join(f"{k}={short_value(v)}" for k, v in self._items().items())
        text = f"{type(self).__name__}({body})"
        return text if len(text) <= MAX_REPR else text[: MAX_REPR - 4] + "...)"

    def _repr_html_(self) -> str:
        """The headline items as a two-column HTML table, the warnings as a list under it."""
        rows = "".join(
            f"<tr><th style='text-align:left'>{html.escape(str(k))}</th><td>{html.escape(short_value(v))}</td></tr>"
            for k, v in self._items().items()
        )
        notes = "".join(f"<li>{html.escape(str(w))}</li>" for w in getattr(self, "warnings", ()) or ())
        listed = f"<ul>{notes}</ul>" if notes else ""
        return f"<table><caption>{html.escape(type(self).__name__)}</caption>{rows}</table>{listed}"
