"""Units at the edge: parse quantities from study files into SI floats.

A quantity in a study file is either a string with units parsed by pint (``"17 mm"``, ``"1750 rpm"``,
``"700 kPa"``, ``"2e7 mm/s^3"``) or a bare number, which is taken as SI. Inside vdesign every value is a
float in SI base units (m, kg, s, Pa, rad/s, ...). The registry is built lazily: pint costs about half a
second to load and ``vdesign --help`` should not pay it.

Examples
--------
>>> to_si("17 mm", "m")
0.017
>>> round(to_si("1750 rpm", "rad/s"), 4)
183.2596
>>> to_si(3.0, "m")
3.0
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

__all__ = ["UnitError", "to_si", "registry", "format_unit_hint"]


class UnitError(ValueError):
    """A quantity that cannot be parsed, or whose dimension is not the one expected."""


@lru_cache(maxsize=1)
def registry() -> Any:
    """The shared pint registry (built once, on first use)."""
    import pint

    ureg: pint.UnitRegistry[float] = pint.UnitRegistry(autoconvert_offset_to_baseunit=True)
    ureg.define("percent = 0.01 = pct")
    return ureg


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


@lru_cache(maxsize=4096)
def _parse_string(text: str, unit: str) -> float:
    import pint

    ureg = registry()
    try:
        quantity = ureg.Quantity(text)
    except (pint.errors.PintError, SyntaxError, ValueError, TypeError, AttributeError, KeyError) as exc:
        raise UnitError(f"cannot parse {text!r} as a quantity ({exc})") from None
    target = ureg.Quantity(1.0, unit) if unit else ureg.Quantity(1.0)
    if quantity.dimensionality != target.dimensionality:
        raise UnitError(f"{text!r} is not {format_unit_hint(unit)}")
    value = float(quantity.to(target.units).magnitude) if unit else float(quantity.to("").magnitude)
    return value


def to_si(value: Any, unit: str) -> float:
    """Convert a study-file quantity to a float in the SI unit ``unit``.

    Parameters
    ----------
    value : str or float
        ``"17 mm"``-style string parsed by pint, or a bare number taken as already in ``unit``.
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
    if isinstance(value, (int, float)):
        result = float(value)
    elif isinstance(value, str):
        from vdesign.unitcache import lookup  # seen before: no pint (vdesign.unitcache)

        result = lookup(value.strip(), unit, _parse_string)
    else:
        raise UnitError(f"expected {format_unit_hint(unit)}, got {type(value).__name__}")
    if not math.isfinite(result):
        raise UnitError(f"{value!r} is not a finite number")
    return result
