"""One unit path: vdesign.glossary holds the package's only table of unit factors and its only unit-suffix spelling.

The scan reads every module of the package (ast) but the glossary and flags

- a *unit table*: a dict literal with two or more keys that are unit spellings (a column suffix of
  ``SI_FACTOR``, a unit text of ``UNIT_TEXT``, an SI unit of ``SI_UNIT_SUFFIX``) whose values hold a number or a
  unit spelling (a factor or a label), such as ``{"bar": 1e-5, "mm": 1e3}`` or ``{"_pct": "%", "_Nm": "N m"}``;
- a *unit row*: a tuple literal holding a unit spelling, or a column name with a unit suffix, beside a number
  equal to that unit's factor from SI (other than 1), such as ``("amplitude", "mm", 1e3)`` or
  ``("bore", "bore_mm", 1e3)``; numbers are literal arithmetic, ``pi`` included;
- a *suffix spelling*: ``.replace("/", "_")`` or ``.replace("_", "/")``, which turns a unit into a column suffix or
  back (:func:`vdesign.glossary.column_suffix`, :func:`vdesign.glossary.unit_text` do);
- a *hand conversion*: a dict entry or an item assignment whose key is a column name with a unit suffix (a string
  or an f-string ending in it) and whose value multiplies by that suffix's factor (``"offset_mm": x * 1e3``,
  ``row["supply_bar"] = p * 1e-5``, ``f"margin_{name}_pct": m * 100.0``, ``np.degrees`` for ``_deg``), where
  :func:`vdesign.glossary.to_columns` or :func:`vdesign.glossary.to_unit` convert.

Each rule is checked against a planted example, so a scan that finds nothing is a scan that works.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

from vdesign.glossary import SI_FACTOR, SI_UNIT_SUFFIX, UNIT_TEXT, unit_of

PACKAGE = Path(__file__).resolve().parent.parent / "vdesign"
UNITS = (set(SI_FACTOR) | set(UNIT_TEXT) | set(SI_UNIT_SUFFIX)) - {""}

#: What the scan knows is left, by (module, top-level name the line is in), with why (none left: every table
#: converts through the glossary).
LEFT: set[tuple[str, str]] = set()

_NAMES = {"pi": math.pi, "TWO_PI": 2.0 * math.pi}


def _number(node: ast.AST) -> float | None:
    """The value of literal arithmetic (``1e3``, ``-1e-5``, ``180.0 / np.pi``, ``60.0 / TWO_PI``), else None."""
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float) and not isinstance(node.value, bool):
        return float(node.value)
    if isinstance(node, ast.Name | ast.Attribute):
        return _NAMES.get(node.id if isinstance(node, ast.Name) else node.attr)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        value = _number(node.operand)
        return None if value is None else -value
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult | ast.Div):
        left, right = _number(node.left), _number(node.right)
        if left is None or right is None or (isinstance(node.op, ast.Div) and right == 0.0):
            return None
        return left * right if isinstance(node.op, ast.Mult) else left / right
    return None


def _text(node: ast.AST) -> str | None:
    return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) else None


def _factor_of(text: str) -> float | None:
    """The glossary factor a string names: a unit spelling, or a column name by its suffix (None: neither)."""
    if text in SI_FACTOR:
        return SI_FACTOR[text]
    if text in UNIT_TEXT:
        return SI_FACTOR.get(UNIT_TEXT[text], 1.0)
    suffix = unit_of(text)
    return SI_FACTOR[suffix] if suffix and suffix != text else None


def _key_factor(key: ast.AST | None) -> float | None:
    """The factor of the unit suffix a key ends in (a string or an f-string), when it is not 1."""
    if isinstance(key, ast.JoinedStr) and key.values:
        key = key.values[-1]
    text = _text(key) if key is not None else None
    suffix = unit_of(text) if text else ""
    return SI_FACTOR[suffix] if suffix and SI_FACTOR[suffix] != 1.0 else None


def _multiplies_by(value: ast.AST, factor: float) -> bool:
    """``value`` is ``x * factor``, ``factor * x``, ``x / (1/factor)`` (within an ``if``-expression, ``np.full``,
    ``float``), or ``degrees(x)`` for the degree's factor."""
    close = lambda n: n is not None and abs(n - factor) <= 1e-12 * abs(factor)  # noqa: E731
    if isinstance(value, ast.IfExp):
        return _multiplies_by(value.body, factor) or _multiplies_by(value.orelse, factor)
    if isinstance(value, ast.Call):
        name = value.func.attr if isinstance(value.func, ast.Attribute) else getattr(value.func, "id", "")
        if name == "degrees":
            return close(SI_FACTOR["_deg"])
        return name in ("full", "float", "array", "asarray") and any(_multiplies_by(a, factor) for a in value.args)
    if isinstance(value, ast.BinOp) and isinstance(value.op, ast.Mult):
        return close(_number(value.right)) or close(_number(value.left)) or _multiplies_by(value.left, factor)
    if isinstance(value, ast.BinOp) and isinstance(value.op, ast.Div):
        right = _number(value.right)
        return (right is not None and right != 0.0 and close(1.0 / right)) or _multiplies_by(value.left, factor)
    return False


def findings(tree: ast.AST) -> list[tuple[int, str, str]]:
    """``(line, rule, text)`` of each unit table, unit row, suffix spelling and hand conversion in ``tree``."""
    out = []
    for node in ast.walk(tree):
        entries = []
        if isinstance(node, ast.Dict):
            entries = list(zip(node.keys, node.values, strict=True))
        elif isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Subscript):
            entries = [(node.targets[0].slice, node.value)]
        for key, value in entries:
            factor = _key_factor(key)
            if factor is not None and _multiplies_by(value, factor):
                out.append((node.lineno, "hand conversion", ast.unparse(value)[:80]))
        if isinstance(node, ast.Dict):
            keys = [k for k in (_text(k) for k in node.keys if k is not None) if k in UNITS]
            valued = any(_number(v) is not None or _text(v) in UNITS for v in node.values) or any(
                isinstance(v, ast.Tuple) and any(_number(e) is not None for e in v.elts) for v in node.values
            )
            if len(keys) >= 2 and valued:
                out.append((node.lineno, "unit table", ast.unparse(node)[:80]))
        elif isinstance(node, ast.Tuple):
            numbers = {_number(e) for e in node.elts} - {None, 1.0}
            factors = {_factor_of(t) for t in (_text(e) for e in node.elts) if t is not None} - {None}
            if numbers & factors:
                out.append((node.lineno, "unit row", ast.unparse(node)[:80]))
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "replace":
            if len(node.args) == 2 and sorted(_text(a) or "" for a in node.args) == ["/", "_"]:
                out.append((node.lineno, "suffix spelling", ast.unparse(node)[:80]))
    return out


def _owner(tree: ast.Module) -> dict[int, str]:
    """The top-level name each line is in: an assignment's target, a function's or a class's (for :data:`LEFT`)."""
    owner = {}
    for stmt in tree.body:
        if isinstance(stmt, ast.FunctionDef | ast.ClassDef):
            for line in range(stmt.lineno, (stmt.end_lineno or stmt.lineno) + 1):
                owner[line] = stmt.name
            continue
        targets = (
            stmt.targets if isinstance(stmt, ast.Assign) else [stmt.target] if isinstance(stmt, ast.AnnAssign) else []
        )
        names = [t.id for t in targets if isinstance(t, ast.Name)]
        for line in range(stmt.lineno, (stmt.end_lineno or stmt.lineno) + 1):
            if names:
                owner[line] = names[0]
    return owner


@pytest.mark.parametrize(
    ("source", "rule"),
    [
        ('UNIT = {"bar": 1e-5, "mm": 1e3}', "unit table"),
        ('LABEL = {"_pct": "%", "_Nm": "N m"}', "unit table"),
        ('PRETTY = {"m": ("mm", 1e3), "Pa": ("bar", 1e-5)}', "unit table"),
        ('P = (("amplitude", "mm", 1e3),)', "unit row"),
        ('V = (("bore", "bore_mm", 1e3), ("angle", "angle_deg", 180.0 / np.pi))', "unit row"),
        ('def f(u):\n    return "_" + u.replace("/", "_")', "suffix spelling"),
        ('def g(s):\n    return s[1:].replace("_", "/")', "suffix spelling"),
        ('row = {"offset_mm": x * 1e3, "time_s": t}', "hand conversion"),
        ('row["supply_bar"] = p * 1e-5', "hand conversion"),
        ('rec[f"margin_{c}_pct"] = m * 100.0 if ok else nan', "hand conversion"),
        ('f = {"angle_deg": np.degrees(a)}', "hand conversion"),
        ('f = {"amplitude_mm": np.full(n, a * 1e3)}', "hand conversion"),
    ],
)
def test_the_scan_finds_a_planted_table(source: str, rule: str) -> None:
    assert rule in {r for _, r, _ in findings(ast.parse(source))}


@pytest.mark.parametrize(
    "source",
    [
        'MEANT = {"Pa": ("bar", "MPa"), "m": ("mm", "um")}',  # spellings a bare number was meant in: no factor
        'NAMES = {"m": "a length", "Pa": "a pressure"}',  # names of dimensions, for messages
        'ROW = {"time_s": t, "offset_mm": x}',  # columns of SI values, converted by glossary.to_columns
        'P = (("amplitude", "mm", glossary.factor("mm")),)',
        'C = ("rms_error_mm", 2, 3.5)',
        'row = {"offset_mm": glossary.to_unit(x, "_mm"), "ripple_pct": r}',  # converted, or already in percent
        'row["rms_error_mm"] = summary.rms_error_mm * 2.0',
    ],
)
def test_the_scan_passes_glossary_use(source: str) -> None:
    assert findings(ast.parse(source)) == []


def test_no_unit_table_or_suffix_spelling_outside_the_glossary() -> None:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "glossary.py" and path.parent == PACKAGE:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        owner = _owner(tree)
        module = path.relative_to(PACKAGE.parent).as_posix()
        for line, rule, text in findings(tree):
            if (module, owner.get(line, "")) not in LEFT:
                found.append(f"{module}:{line}: {rule}: {text}")
    assert not found, "unit factors or suffixes outside vdesign.glossary:\n" + "\n".join(found)


def test_the_left_tables_still_exist() -> None:
    """An entry of LEFT that is gone must leave LEFT too (the list cannot hide a new table under an old name)."""
    for module, name in LEFT:
        tree = ast.parse((PACKAGE.parent / module).read_text(encoding="utf-8"))
        owner = _owner(tree)
        assert any(owner.get(line) == name for line, _, _ in findings(tree)), (module, name)
