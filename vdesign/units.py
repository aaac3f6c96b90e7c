"""Units at the edge: parse quantities from study files into SI floats.

A quantity in a study file is either a string with units parsed by pint (``"17 mm"``, ``"1750 rpm"``,
``"700 kPa"``, ``"2e7 mm/s^3"``) or a bare number, which is taken as SI. Inside vdesign every value is a
float in SI base units (m, kg, s, Pa, rad/s, ...). The registry is built lazily: pint costs about half a
second to load and ``vdesign --help`` should not pay it.

Every quantity string goes through :func:`normalise` and :func:`quantity`, the one place that

- maps typographic look-alikes to the ASCII character they stand for: the Unicode minus sign and the dashes
  (U+2212, U+2010..U+2015, U+FE58, U+FE63, U+FF0D, ...) to ``-`` (pint's tokenizer would otherwise drop them and
  read ``"−17 mm"`` as +17 mm), non-breaking and thin spaces to a space, the micro signs ``µ``/``μ`` to ``u``,
  ``×``/``·``/``⋅`` to ``*``, ``÷``/``∕`` to ``/``, superscript exponents (``m²``, ``s⁻¹``) to ``**2``, ``**-1``,
  fullwidth ASCII to ASCII;
- rejects any other character outside the ASCII letters, digits, spaces and ``. + - * / ^ ( ) _ % °``, naming it,
  so that no character is ever dropped silently;
- bounds the work pint may do: pint *evaluates* the string as an arithmetic expression, so ``"10**10**10 m"`` or
  ``"2**1000000 m"`` would compute a huge exact integer and hang. Strings longer than :data:`MAX_LENGTH` are
  refused, and every integer literal is read as a float, so any power overflows at once
  (``OverflowError``, reported as "out of range") instead of growing a big integer; function calls
  (``__import__(...)``) and attribute access (``17 mm.to('m')``) are refused before pint sees them.

Examples
--------
>>> to_si("17 mm", "m")
0.017
>>> round(to_si("1750 rpm", "rad/s"), 4)
183.2596
>>> round(to_si("50 Hz", "rad/s"), 4), round(to_si("1500 rpm", "Hz"), 4)  # a hertz counts cycles
(314.1593, 25.0)
>>> to_si(3.0, "m")
3.0
>>> to_si("\\u221217 mm", "m")  # a Unicode minus, as pasted from a PDF
-0.017
>>> normalise("5\\u00a0\\u00b5m \\u00d7 2")
'5 um * 2'
>>> try:
...     to_si("10**10**10 m", "m")
... except UnitError as exc:
...     print(exc)
'10**10**10 m': a number in it is out of range
"""

from __future__ import annotations

import math
import re
import unicodedata
from functools import lru_cache
from typing import Any

from vdesign.errors import VdesignError

__all__ = ["UnitError", "MAX_LENGTH", "digit_count", "to_si", "registry", "format_unit_hint", "normalise", "quantity"]

#: Longest quantity string accepted [characters]; the longest unit this project writes (``"m^3/(s*Pa)"`` with a
#: 20-digit number) is under 40, so 200 leaves room for any honest spelling and bounds pint's work.
MAX_LENGTH = 200


class UnitError(VdesignError):
    """A quantity that cannot be parsed, or whose dimension is not the one expected."""


@lru_cache(maxsize=1)
def registry() -> Any:
    """The shared pint registry (built once, on first use)."""
    import pint

    ureg: pint.UnitRegistry[float] = pint.UnitRegistry(autoconvert_offset_to_baseunit=True)
    ureg.define("percent = 0.01 = pct")
    return ureg


# Look-alikes that stand for an ASCII character (see the module docstring). Dashes of every width are minus signs
# in a number: a study file has no other use for them.
_DASHES = "\u2010\u2011\u2012\u2013\u2014\u2015\u2212\u2796\u02d7\ufe58\ufe63\uff0d"
_SPACES = "\u00a0\u1680\u2000\u2001\u2002\u2003\u2004\u2005\u2006\u2007\u2008\u2009\u200a\u202f\u205f\u3000\t"
_INVISIBLE = "\u200b\u200c\u200d\u2060\ufeff"
_TRANSLATE = {
    **{ord(c): "-" for c in _DASHES},
    **{ord(c): " " for c in _SPACES},
    **{ord(c): None for c in _INVISIBLE},
    **{ord(c): "u" for c in "\u00b5\u03bc"},
    **{ord(c): "*" for c in "\u00d7\u00b7\u22c5\u2219"},
    **{ord(c): "/" for c in "\u00f7\u2215\u2044"},
    **{code: chr(code - 0xFEE0) for code in range(0xFF01, 0xFF5F)},  # fullwidth ASCII
}
_SUPERSCRIPTS = str.maketrans(
    "\u207b\u207a\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079", "-+0123456789"
)
_SUPERSCRIPT_RUN = re.compile("[\u207b\u207a]?[\u2070\u00b9\u00b2\u00b3\u2074-\u2079]+")
_ALLOWED = re.compile(r"[A-Za-z0-9 .+\-*/^()_%\u00b0]*")
_CALL = re.compile(r"[A-Za-z_]\w*\s*\(")
_ATTRIBUTE = re.compile(r"[A-Za-z_)]\s*\.")
# a numeric literal (digits grouped by optional underscores, optional fraction and exponent) not inside a name
_NUMBER = re.compile(r"(?<![\w.])\d(?:_?\d)*(?:\.(?:\d(?:_?\d)*)?)?(?:[eE][+-]?\d(?:_?\d)*)?(?![\w.])")


def _as_float(match: re.Match[str]) -> str:
    literal = match.group(0)
    return literal if any(c in literal for c in ".eE") else literal + ".0"


def digit_count(number: int) -> int:
    """Decimal digits of a whole number, without converting it to text (Python limits that to 4300 digits).

    >>> digit_count(10**300), digit_count(-99), digit_count(0)
    (301, 2, 1)
    """
    n = abs(number)
    guess = max(1, int(n.bit_length() * 0.30102999566398120))  # log10(2); exact up to one digit
    return guess + 1 if n >= 10**guess else guess


def normalise(text: str) -> str:
    """``text`` with typographic look-alikes replaced by the ASCII they stand for (see the module docstring).

    Parameters
    ----------
    text : str
        A quantity as written in a study file.

    Returns
    -------
    str
        The same quantity in ASCII (apart from ``°``), stripped.

    Examples
    --------
    >>> normalise("\\u221217\\u2009mm")
    '-17 mm'
    >>> normalise("2 m\\u00b2/s\\u207b\\u00b9")
    '2 m**2/s**-1'
    """
    text = text.translate(_TRANSLATE)
    text = _SUPERSCRIPT_RUN.sub(lambda m: "**" + m.group(0).translate(_SUPERSCRIPTS), text)
    return text.strip()


#: a digit, white space (any Unicode space, which :func:`normalise` makes a space), then a number: "17 500 Pa" is
#: 8500 Pa to pint (implicit multiplication), 17 500 Pa to a reader who groups digits (ISO 80000-1 7.3.1); a
#: following ``1/`` is a reciprocal unit (``"19.5 1/s"``), not a number
_ADJACENT = re.compile(r"\d([^\S\n]+)(?=\.?\d)(?!1[^\S\n]*/)")  # "19.5 1/s": a reciprocal unit


def _screen(text: str) -> str:
    """The normalised string pint may evaluate, or a UnitError saying what is wrong with it."""
    if len(text) > MAX_LENGTH:
        raise UnitError(f"a quantity of {len(text)} characters is too long (at most {MAX_LENGTH})")
    clean = normalise(text)
    if not clean:
        raise UnitError("an empty string is not a quantity")
    if not _ALLOWED.fullmatch(clean):
        bad = next(c for c in clean if not _ALLOWED.fullmatch(c))
        name = unicodedata.name(bad, f"U+{ord(bad):04X}")
        raise UnitError(f"{text!r}: the character {bad!r} ({name}) has no place in a quantity")
    adjacent = _ADJACENT.search(text)
    if adjacent:
        gap = adjacent.group(1)
        named = ", ".join(sorted({"a space" if c == " " else f"U+{ord(c):04X} {unicodedata.name(c, '')}" for c in gap}))
        raise UnitError(
            f"{text!r}: two numbers stand side by side, separated by {named} (pint would multiply them; a digit "
            "group separator is not read): write one number, or a product with *"
        )
    if _CALL.search(clean):
        raise UnitError(f"{text!r}: a function call is not a quantity (write a product with *: 'kN*m')")
    if _ATTRIBUTE.search(clean):
        raise UnitError(f"{text!r}: attribute access is not a quantity (write a product with *: 'N*m')")
    return clean


@lru_cache(maxsize=4096)
def _evaluate(clean: str, text: str) -> Any:
    import pint

    ureg = registry()
    floated = _NUMBER.sub(_as_float, clean)  # no big-integer arithmetic (module docstring)
    try:
        return ureg.Quantity(floated)
    except OverflowError:
        raise UnitError(f"{text!r}: a number in it is out of range") from None
    except ZeroDivisionError:
        raise UnitError(f"{text!r}: divides by zero") from None
    except pint.errors.UndefinedUnitError as exc:
        names = ", ".join(repr(u) for u in exc.unit_names) if getattr(exc, "unit_names", None) else str(exc)
        raise UnitError(f"cannot parse {text!r} as a quantity (unknown unit {names})") from None
    except (pint.errors.PintError, SyntaxError, ValueError, TypeError, AttributeError, KeyError, AssertionError,
            IndexError, RecursionError) as exc:  # fmt: skip
        reason = str(exc).strip() or "not a number followed by a unit"
        raise UnitError(f"cannot parse {text!r} as a quantity ({reason})") from None


def quantity(text: str) -> Any:
    """A pint ``Quantity`` from a study-file string, through the one safe path described in the module docstring.

    Parameters
    ----------
    text : str
        ``"17 mm"``-style text.

    Returns
    -------
    pint.Quantity

    Raises
    ------
    UnitError
        When the string is too long, holds a character or construct that is not part of a quantity, or
        pint cannot read it.

    Examples
    --------
    >>> str(quantity("\\u20135 mm"))  # an en dash
    '-5.0 millimeter'
    """
    return _evaluate(_screen(text), text)


# Human names for the dimensions that study files use, for error messages.
_DIMENSION_NAMES = {
    "m": "a length",
    "m^2": "an area",
    "m^3": "a volume",
    "kg": "a mass",
    "s": "a time",
    "Hz": "a frequency",
    "rad/s": "an angular speed",
    "rad": "an angle",
    "Pa": "a pressure",
    "Pa*s": "a dynamic viscosity",
    "kg/m^3": "a density",
    "N": "a force",
    "N/m": "a stiffness",
    "N*s/m": "a damping coefficient",
    "m^2/s": "a pump constant (flow per offset)",
    "m^3/s": "a volume flow",
    "m/s": "a speed",
    "m/s^3": "a jerk",
    "1/s": "a rate",
    "m^3/Pa": "a compliance",
    "m^3/(s*Pa)": "a leakage coefficient",
    "N*m": "a torque",
    "W": "a power",
    "J": "an energy",
    "": "a dimensionless number",
}


def format_unit_hint(unit: str) -> str:
    """The phrase used in error messages for a quantity expected in ``unit``."""
    return f"{_DIMENSION_NAMES.get(unit, 'a quantity')} (e.g. in {unit or 'plain numbers'})"


def _cycle_factor(value: Any, unit: str) -> float:
    """``2 pi``, ``1 / (2 pi)`` or 1: what pint's reading of a rate misses between cycles and radians.

    pint takes the radian as dimensionless and the hertz as ``1/s``, so it reads ``"50 Hz"`` as 50 rad/s and
    ``"1500 rpm"`` as 157 Hz. A hertz counts cycles (ISO 80000-3: a frequency ``f``; the angular frequency is
    ``w = 2 pi f``, a rotational frequency in r/min is ``n``, ``w = 2 pi n``), so a value in a hertz unit read
    into an angular-speed key (``rad/s``) is multiplied by ``2 pi``, and one in an angle per time (``rad/s``,
    ``rpm``, ``deg/s``) read into a frequency key (``Hz``) is divided by it. A bare rate (``1/s``, ``1/min``)
    is neither and is taken as written.

    Parameters
    ----------
    value : pint.Quantity
        The parsed quantity, of dimension ``1/[time]`` when ``unit`` is a rate.
    unit : str
        The key's SI unit.

    Returns
    -------
    float
        Factor on pint's magnitude in ``unit`` [-].
    """
    if unit not in ("rad/s", "Hz"):
        return 1.0
    ureg = registry()
    names = dict(value.unit_items())
    cycles = sum(exponent for name, exponent in names.items() if name.endswith("hertz"))
    root = ureg.Quantity(1.0, ureg.get_root_units(value.units)[1])  # rpm -> radian / second, Hz -> 1 / second
    angle = dict(root.unit_items()).get("radian", 0)
    if unit == "rad/s" and cycles == 1 and angle == 0:
        return 2.0 * math.pi
    if unit == "Hz" and cycles == 0 and angle == 1:
        return 1.0 / (2.0 * math.pi)
    return 1.0


@lru_cache(maxsize=4096)
def _parse_string(text: str, unit: str) -> float:
    ureg = registry()
    value = quantity(text)
    target = ureg.Quantity(1.0, unit) if unit else ureg.Quantity(1.0)
    if not isinstance(value, ureg.Quantity):  # a bare number: pint returns it as is
        value = ureg.Quantity(float(value))
    if value.dimensionality != target.dimensionality:
        raise UnitError(f"{text!r} is not {format_unit_hint(unit)}")
    try:
        if not unit:
            return float(value.to("").magnitude)
        return float(value.to(target.units).magnitude) * _cycle_factor(value, unit)
    except OverflowError:
        raise UnitError(f"{text!r}: out of range") from None


def to_si(value: Any, unit: str) -> float:
    """Convert a study-file quantity to a float in the SI unit ``unit``.

    Parameters
    ----------
    value : str or float
        ``"17 mm"``-style string parsed by pint (through :func:`quantity`), or a bare number taken as already
        in ``unit``.
    unit : str
        The SI unit expected (``"m"``, ``"Pa"``, ``"rad/s"``, ...); ``""`` for dimensionless.

    Returns
    -------
    float
        The value in ``unit``.

    Raises
    ------
    UnitError
        When the string does not parse, has another dimension, or the value is not finite.
    """
    if isinstance(value, bool):
        raise UnitError(f"expected {format_unit_hint(unit)}, got a boolean")
    if isinstance(value, int) and not -(2**63) <= value < 2**63:
        # the TOML spec: integers are 64-bit, "if an integer cannot be represented losslessly, an error must be thrown"
        raise UnitError(f"a whole number of {digit_count(value)} digits is out of range (TOML integers are 64-bit)")
    if isinstance(value, (int, float)):
        result = float(value)
    elif isinstance(value, str):
        from vdesign.unitcache import lookup  # seen before: no pint (vdesign.unitcache)

        result = lookup(value, unit, _parse_string)
    else:
        raise UnitError(f"expected {format_unit_hint(unit)}, got {type(value).__name__}")
    if not math.isfinite(result):
        raise UnitError(f"{value!r} is not a finite number")
    return result
