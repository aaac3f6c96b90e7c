"""Uncertain study inputs: the ``[uncertainty]`` section, samples of it, and studies built from a sample.

A study names the spread of any numeric study key by its dotted path (manufacturing tolerances of the pump
geometry, running clearances, oil temperature, load mass and friction, shaft speed, bulk modulus or air
content). Each input is one independent distribution; values with units as everywhere in a study file (a bare
number is SI)::

    [uncertainty]
    method = "lhs"          # mc | lhs | sobol  (vdesign robust --method overrides)
    samples = 2000          # (--samples overrides)
    seed = 1                # (--seed overrides)

    [uncertainty.inputs]
    "pump.tip_clearance" = { dist = "triangular", low = "8 um", mode = "10 um", high = "14 um" }
    "pump.stator_radius" = { tol = ["0 um", "+12.5 um"] }       # a band of deviations about the nominal
    "pump.rotor_radius" = { tol = "±4.5 um", dist = "normal" }  # the band is +-3 std
    "fluid.temperature" = { dist = "uniform", low = "30 degC", high = "60 degC" }
    "load.mass" = { dist = "normal", std = "0.5 kg" }            # mean: the study's [load] mass

Forms of an input
-----------------
``{dist = "normal", mean = ..., std = ...}``
    ``mean`` defaults to the study's own (nominal) value of the key; ``std`` is a spread (a difference:
    ``"2 K"`` and ``"2 degC"`` are the same spread).
``{dist = "uniform", low = ..., high = ...}``
``{dist = "triangular", low = ..., mode = ..., high = ...}``
``{tol = ..., dist = "uniform" | "normal" | "triangular"}``
    A tolerance band about the study's nominal value: ``tol = "±5 um"`` (symmetric; ``"5 um"`` and ``"+-5 um"``
    say the same) or ``tol = [lower, upper]`` deviations (ISO 286-1 writes a class as two deviations: an H7
    hole of 30..50 mm is 0 / +25 um). ``uniform`` (the default) spreads the parts evenly over the band: the
    assumption of worst-case tolerance analysis, where every part inside the band is accepted. ``normal`` takes
    the band as +-3 std about its centre (a process capability C_p = 1, Montgomery, *Introduction to Statistical
    Quality Control*, sec 8.2), ``triangular`` peaks at the band's centre.

A normal input is sampled within +-6 std (probabilities clipped to [1e-9, 1 - 1e-9], :data:`TAIL`); every
sampled value must be a valid value of its key (a clearance stays positive): the section is refused otherwise.
Tables may also be nested (``[uncertainty.inputs.pump] tip_clearance = {...}``): a table holding ``dist`` or
``tol`` is an input, any other table a level of the dotted path.

API
---
:func:`parse` (``study -> UncertaintySpec``)
    The study's ``[uncertainty]`` resolved against its nominal values: one :class:`Input` per key, SI.
:func:`parse_section` (``mapping, study -> UncertaintySpec``)
    The same from a mapping laid out as the section (for code that builds its own spreads).
:func:`sample` (``spec, n, method, seed -> ndarray (rows, inputs)``)
    SI values, one column per input in ``spec.paths`` order. ``mc`` (numpy's PCG64 from ``seed``), ``lhs``
    (scipy.stats.qmc.LatinHypercube) or ``sobol`` (SALib's Saltelli design for Sobol indices: ``base * (d + 2)``
    rows, ``base`` the largest power of two that fits in ``n``; its rows are what :mod:`vdesign.batch.robust` needs to
    compute first and total order indices). Same arguments, same array, bit for bit.
:func:`apply` (``study, row -> Study``)
    The study with the keys of ``row`` (a sequence in ``spec.paths`` order or a mapping path -> SI value) set,
    validated like a study file.
:func:`corners` (``spec, sigmas -> list of tuples``)
    The ``2**d`` corners of the box of the inputs' ranges (uniform and triangular: low and high; normal: mean
    +- ``sigmas`` std, default the section's ``corner_sigmas``, 3), first input varying slowest; with
    :func:`nominal` (the centre row), for worst-case design.

Examples
--------
>>> from vdesign.study import parse_study
>>> study = parse_study({"pump": {"tip_clearance": "10 um", "speed": "1500 rpm"},
...                      "uncertainty": {"inputs": {"pump.tip_clearance": {"tol": "±2 um"},
...                                                 "pump.speed": {"dist": "normal", "std": "15 rpm"}}}})
>>> spec = parse(study)
>>> spec.paths, [i.dist for i in spec.inputs]
(('pump.tip_clearance', 'pump.speed'), ['uniform', 'normal'])
>>> rows = sample(spec, 8, "lhs", seed=1)
>>> rows.shape, bool(((rows[:, 0] >= 8e-6) & (rows[:, 0] <= 12e-6)).all())
((8, 2), True)
>>> bool(apply(study, rows[0]).pump.tip_clearance == rows[0, 0])
True
>>> [tuple(round(v * 1e6, 3) for v in c[:1]) for c in corners(spec)][:: 2]  # tip clearance of every other corner
[(8.0,), (12.0,)]
>>> try:
...     parse_study({"uncertainty": {"inputs": {"pump.tip_clerance": {"tol": "2 um"}}}})
... except Exception as exc:
...     print(exc)
uncertainty.inputs: pump.tip_clerance: unknown key (did you mean 'tip_clearance'?)
"""

from __future__ import annotations

import difflib
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from vdesign.study import StudyError
from vdesign.units import UnitError, quantity, registry, to_si

if TYPE_CHECKING:  # pragma: no cover
    from vdesign.study import Study

__all__ = [
    "DISTRIBUTIONS",
    "METHODS",
    "TAIL",
    "Input",
    "UncertaintySpec",
    "apply",
    "check_inputs",
    "corners",
    "nominal",
    "parse",
    "parse_section",
    "sample",
    "unit_sample",
]

Method = Literal["mc", "lhs", "sobol"]
METHODS: tuple[str, ...] = ("mc", "lhs", "sobol")
DISTRIBUTIONS: tuple[str, ...] = ("normal", "uniform", "triangular")
#: Probabilities a sample is drawn from are clipped to ``[TAIL, 1 - TAIL]``: a normal input stays within
#: ``Phi^-1(1e-9) = -6.0`` std of its mean (2e-9 of its mass lies beyond), so a finite sample has finite values.
TAIL = 1e-9
#: Most inputs for :func:`corners` (2**12 = 4096 corner studies; beyond, sample instead).
MAX_CORNER_INPUTS = 12
#: Sections whose keys are not properties of a built pump or its use: they cannot be uncertain.
_NOT_SAMPLED = ("uncertainty", "sweep", "design", "drawing")
_KEYS: dict[str, tuple[str, ...]] = {
    "normal": ("dist", "mean", "std"),
    "uniform": ("dist", "low", "high"),
    "triangular": ("dist", "low", "mode", "high"),
}
_INPUT_MARKERS = ("dist", "tol")


# ---------------------------------------------------------------------------------------------- the keys
def _file_fields(section: str) -> dict[str, Any]:
    """The fields of a study section by the names a study file writes (``controller.lambda``, not ``lambda_``)."""
    from vdesign.study import _SECTIONS

    return {info.alias or name: info for name, info in _SECTIONS[section].model_fields.items()}


def _attribute(path: str) -> str:
    """The attribute of the section object that holds the file key ``path`` (its field name)."""
    section, key = path.split(".")
    from vdesign.study import _SECTIONS

    for name, info in _SECTIONS[section].model_fields.items():
        if (info.alias or name) == key:
            return name
    return key


def key_unit(path: str) -> str:
    """The SI unit of the numeric study key ``path`` (``""`` dimensionless), or a one-line StudyError.

    >>> key_unit("pump.tip_clearance"), key_unit("fluid.temperature"), key_unit("fluid.air_fraction")
    ('m', 'K', '')
    """
    import typing

    from vdesign.batch.sweep import _field_si_unit
    from vdesign.study import _SECTIONS

    if not isinstance(path, str) or path.count(".") != 1:
        raise StudyError(f"{path}: not a dotted study key like 'pump.tip_clearance' (section.key)")
    section, key = path.split(".")
    if section not in _SECTIONS or section in _NOT_SAMPLED:
        names = [s for s in _SECTIONS if s not in _NOT_SAMPLED]
        close = difflib.get_close_matches(section, names, n=1, cutoff=0.6)
        hint = f"did you mean '{close[0]}'?" if close else f"sections are {', '.join(names)}"
        if section == "geometry":
            hint = "the vane pump's R, r, W, L are pump.stator_radius, pump.rotor_radius, pump.vane_width, pump.depth"
        raise StudyError(f"{path}: names no section of a study whose keys can be uncertain ({hint})")
    fields = _file_fields(section)
    if key not in fields:
        close = difflib.get_close_matches(key, list(fields), n=1, cutoff=0.6)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise StudyError(f"{path}: unknown key{hint}")
    unit = _field_si_unit(path)
    if unit is not None:
        return unit
    annotation = fields[key].annotation
    kinds = {a for a in typing.get_args(annotation) if a is not type(None)} or {annotation}
    kinds = {typing.get_args(a)[0] if typing.get_origin(a) is typing.Annotated else a for a in kinds}
    if kinds == {float}:
        return ""
    if kinds == {int}:
        raise StudyError(f"{path}: a whole number (a count) cannot vary continuously; sweep it instead")
    raise StudyError(f"{path}: not a numeric key (only numbers can be uncertain)")


def _spread(value: Any, unit: str, where: str) -> float:
    """A spread (a difference of two values of the key) in SI: ``"5 um"``, ``"2 degC"`` (= 2 K), a bare SI number.

    Offset units (degC, degF) are read as differences, not as temperatures.
    """
    if isinstance(value, bool) or not isinstance(value, str | int | float):
        raise StudyError(f"{where}: expected a quantity such as '5 um', got {value!r}")
    if isinstance(value, int | float):
        return float(value)
    text = value.strip()
    for sign in ("±", "+-", "+/-"):
        if text.startswith(sign):
            text = text[len(sign) :]
            break
    try:
        q = quantity(text)
        ureg = registry()
        if not isinstance(q, ureg.Quantity):
            q = ureg.Quantity(float(q))
        zero = ureg.Quantity(0.0, q.units)
        difference = q - zero  # an offset unit gives a delta (2 degC - 0 degC = 2 delta_degC = 2 K)
        target = ureg.Quantity(1.0, unit).units if unit else ureg.dimensionless
        if difference.dimensionality != ureg.Quantity(1.0, target).dimensionality:
            raise UnitError(f"{value!r} is not a spread in {unit or 'plain numbers'}")
        si = float(difference.to(target).magnitude)
    except UnitError as exc:
        raise StudyError(f"{where}: {exc}") from None
    if not math.isfinite(si):
        raise StudyError(f"{where}: {value!r} is not a finite number")
    return si


def _value(value: Any, unit: str, where: str) -> float:
    try:
        return to_si(value, unit)
    except UnitError as exc:
        raise StudyError(f"{where}: {exc}") from None


def _flatten(table: Mapping[str, Any], prefix: str = "", spelled: dict[str, str] | None = None) -> dict[str, Any]:
    """``{dotted path: input table}``: nested tables are levels of the path until one holds ``dist`` or ``tol``.

    One key may be written in two ways (``"pump.tip_clearance" = {...}`` beside ``[uncertainty.inputs.pump]
    tip_clearance = {...}``): a path reached twice is refused naming both spellings, never one spread dropped.
    """
    spelled = {} if spelled is None else spelled
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        name = _quoted(str(key))
        spelling = f"[uncertainty.inputs.{prefix}] {name}" if prefix else f"{name} in [uncertainty.inputs]"
        if isinstance(value, Mapping) and not any(m in value for m in _INPUT_MARKERS):
            if not value:
                raise StudyError(f"{path}: an empty table (an input needs dist = ... or tol = ...)")
            out.update(_flatten(value, path, spelled))
        else:
            if path in spelled:
                raise StudyError(f"{path}: given twice, as {spelled[path]} and as {spelling}: give its spread once")
            spelled[path] = spelling
            out[path] = value
    return out


def _quoted(key: str) -> str:
    """A key as TOML writes it: bare when it is a bare key, else quoted (``"pump.tip_clearance"``)."""
    import re

    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else f'"{key}"'


def check_inputs(table: Mapping[str, Any]) -> dict[str, Any]:
    """The ``[uncertainty] inputs`` table checked without the study: keys, forms and units; flattened.

    The study schema calls this when a file is read, so a misspelt key or a spread in the wrong unit stops the
    run before anything is sampled; :func:`parse` then resolves the nominal values. Returns ``{path: table}``.
    """
    if not isinstance(table, Mapping):
        raise StudyError(f"must be a table of dotted study keys, got {type(table).__name__}")
    flat = _flatten(table)
    for path, entry in flat.items():
        _parse_entry(path, entry, None)
    return flat


# --------------------------------------------------------------------------------------------- the inputs
@dataclass(frozen=True)
class Input:
    """One uncertain study key and its distribution, SI.

    Attributes
    ----------
    path : str
        Dotted study key (``pump.tip_clearance``).
    unit : str
        SI unit of the key [-] (``"m"``, ``"K"``; ``""`` dimensionless).
    dist : str
        ``normal``, ``uniform`` or ``triangular``.
    params : tuple of float
        ``(mean, std)``, ``(low, high)`` or ``(low, mode, high)`` [SI, the key's unit].
    nominal : float or None
        The study's own value of the key [SI] (None when the study leaves it to a default).
    """

    path: str
    unit: str
    dist: str
    params: tuple[float, ...]
    nominal: float | None = None

    def ppf(self, u: Any) -> np.ndarray:
        """Values at probabilities ``u`` (the inverse distribution function), ``u`` clipped to [TAIL, 1 - TAIL].

        >>> Input("load.mass", "kg", "uniform", (8.0, 12.0)).ppf([0.0, 0.25, 1.0]).round(6).tolist()
        [8.0, 9.0, 12.0]
        """
        from scipy import stats

        p = np.clip(np.asarray(u, dtype=float), TAIL, 1.0 - TAIL)
        if self.dist == "normal":
            mean, std = self.params
            return np.asarray(mean + std * stats.norm.ppf(p), dtype=float)
        if self.dist == "uniform":
            low, high = self.params
            return np.asarray(low + (high - low) * p, dtype=float)
        low, mode, high = self.params
        width = high - low
        return np.asarray(stats.triang.ppf(p, (mode - low) / width, loc=low, scale=width), dtype=float)

    @property
    def mean(self) -> float:
        """Mean of the distribution [SI]."""
        if self.dist == "normal":
            return self.params[0]
        return float(sum(self.params) / len(self.params))  # uniform (a+b)/2, triangular (a+c+b)/3

    @property
    def std(self) -> float:
        """Standard deviation [SI]: normal as given; uniform (b - a)/sqrt(12); triangular from its moments."""
        if self.dist == "normal":
            return self.params[1]
        if self.dist == "uniform":
            return (self.params[1] - self.params[0]) / math.sqrt(12.0)
        a, c, b = self.params
        return math.sqrt((a * a + b * b + c * c - a * b - a * c - b * c) / 18.0)

    def span(self, sigmas: float) -> tuple[float, float]:
        """The range a corner takes [SI]: low and high, or mean -+ ``sigmas`` std for a normal."""
        if self.dist == "normal":
            return self.params[0] - sigmas * self.params[1], self.params[0] + sigmas * self.params[1]
        return self.params[0], self.params[-1]

    def describe(self) -> str:
        """``triangular(8e-06, 1e-05, 1.4e-05) m``: the distribution with its SI parameters."""
        return f"{self.dist}({', '.join(f'{p:.6g}' for p in self.params)}) {self.unit}".rstrip()


def _parse_entry(path: str, entry: Any, study: Study | None) -> Input:
    """One input table as an :class:`Input`; ``study`` None checks the form only (nominal values unknown)."""
    where = f"{path}"
    unit = key_unit(path)
    if not isinstance(entry, Mapping):
        raise StudyError(f"{where}: must be a table such as {{dist = 'normal', std = '1 um'}} or {{tol = '±5 um'}}")
    nominal = None
    if study is not None:
        section = getattr(study, path.split(".")[0])
        value = getattr(section, _attribute(path)) if section is not None else None
        nominal = float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None

    def need_nominal(what: str) -> float:
        if study is None:
            return math.nan  # the form check: the nominal comes with the study
        if nominal is None:
            raise StudyError(f"{where}: {what} is about the study's value of {path}, which the study does not give")
        return nominal

    if "tol" in entry:
        extra = sorted(set(entry) - {"tol", "dist"})
        if extra:
            raise StudyError(f"{where}.{extra[0]}: unknown key beside tol (a tolerance takes tol and dist)")
        dist = entry.get("dist", "uniform")
        if dist not in DISTRIBUTIONS:
            raise StudyError(f"{where}.dist: must be one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
        tol = entry["tol"]
        if isinstance(tol, list):
            if len(tol) != 2:
                raise StudyError(f"{where}.tol: a band is two deviations [lower, upper], got {len(tol)} values")
            lower, upper = (_signed(t, unit, f"{where}.tol[{i}]") for i, t in enumerate(tol))
        else:
            half = _spread(tol, unit, f"{where}.tol")
            if half < 0:
                raise StudyError(f"{where}.tol: a symmetric tolerance is a size, got {tol!r}")
            lower, upper = -half, half
        if not upper > lower:
            raise StudyError(f"{where}.tol: the upper deviation must exceed the lower, got {tol!r}")
        centre = need_nominal("a tolerance")
        if dist == "uniform":
            params: tuple[float, ...] = (centre + lower, centre + upper)
        elif dist == "normal":
            params = (centre + 0.5 * (lower + upper), (upper - lower) / 6.0)  # the band is +-3 std
        else:
            params = (centre + lower, centre + 0.5 * (lower + upper), centre + upper)
        return _checked(Input(path, unit, str(dist), params, nominal), study)
    if "dist" not in entry:
        raise StudyError(f"{where}: give dist = 'normal' | 'uniform' | 'triangular', or tol = ...")
    dist = entry["dist"]
    if dist not in DISTRIBUTIONS:
        raise StudyError(f"{where}.dist: must be one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
    allowed = _KEYS[dist]
    extra = sorted(set(entry) - set(allowed))
    if extra:
        raise StudyError(f"{where}.{extra[0]}: unknown key of a {dist} input (it takes {', '.join(allowed[1:])})")
    missing = [k for k in allowed[1:] if k not in entry and not (dist == "normal" and k == "mean")]
    if missing:
        raise StudyError(f"{where}: a {dist} input needs {', '.join(missing)}")
    if dist == "normal":
        mean = _value(entry["mean"], unit, f"{where}.mean") if "mean" in entry else need_nominal("a normal's mean")
        std = _spread(entry["std"], unit, f"{where}.std")
        if not std > 0:
            raise StudyError(f"{where}.std: must be positive, got {entry['std']!r}")
        params = (mean, std)
    else:
        params = tuple(_value(entry[k], unit, f"{where}.{k}") for k in allowed[1:])
        if not params[-1] > params[0]:
            raise StudyError(f"{where}: high must exceed low, got {entry['low']!r} .. {entry['high']!r}")
        if dist == "triangular" and not params[0] <= params[1] <= params[2]:
            raise StudyError(f"{where}.mode: must lie between low and high, got {entry['mode']!r}")
    return _checked(Input(path, unit, str(dist), params, nominal), study)


def _signed(value: Any, unit: str, where: str) -> float:
    """A signed deviation (``"-5 um"``, ``"+25 um"``, ``"0 um"``) as a spread."""
    if isinstance(value, str) and value.strip().startswith("-"):
        return -_spread(value.strip()[1:], unit, where)
    return _spread(value.strip().lstrip("+") if isinstance(value, str) else value, unit, where)


def _checked(item: Input, study: Study | None) -> Input:
    """Refuse an input whose sampled extremes are not valid values of its key (as a study file would)."""
    if study is None:
        return item
    for end, u in (("lowest", 0.0), ("highest", 1.0)):
        value = float(item.ppf(u))
        try:
            apply(study, {item.path: value})
        except StudyError as exc:
            shown = f"{value:.6g} {item.unit}".strip()
            raise StudyError(
                f"{item.path}: the {end} value sampled, {shown}, is no valid value of the key ({exc})"
            ) from None
    return item


# -------------------------------------------------------------------------------------------- the section
@dataclass(frozen=True)
class UncertaintySpec:
    """The uncertain inputs of a study, resolved to SI distributions, with the section's run settings.

    Attributes
    ----------
    inputs : tuple of Input
        In the order the study names them.
    samples : int or None
        ``[uncertainty] samples`` (None: the command's own).
    method : str or None
        ``[uncertainty] method``.
    seed : int or None
        ``[uncertainty] seed``.
    corner_sigmas : float
        Std either side of a normal input's mean at a corner [-].
    """

    inputs: tuple[Input, ...]
    samples: int | None = None
    method: str | None = None
    seed: int | None = None
    corner_sigmas: float = 3.0

    @property
    def paths(self) -> tuple[str, ...]:
        """Dotted study keys, the column order of :func:`sample`."""
        return tuple(i.path for i in self.inputs)

    @property
    def units(self) -> tuple[str, ...]:
        """SI unit of each input."""
        return tuple(i.unit for i in self.inputs)


def parse_section(section: Mapping[str, Any], study: Study) -> UncertaintySpec:
    """An :class:`UncertaintySpec` from a mapping laid out as ``[uncertainty]`` (``inputs`` and settings).

    Parameters
    ----------
    section : mapping
        ``{"inputs": {...}, "samples": ..., "method": ..., "seed": ..., "corner_sigmas": ...}``.
    study : Study
        The nominal study: nominal values of tolerances and of a normal's mean, and the schema each sampled
        extreme must satisfy.

    Raises
    ------
    StudyError
        One line naming ``uncertainty.inputs.<path>`` and the cause.
    """
    from vdesign.study import UncertaintySection

    try:
        model = UncertaintySection.model_validate(dict(section))
    except Exception as exc:  # noqa: BLE001 - reported as the schema reports it
        from pydantic import ValidationError

        from vdesign.study import _format_error

        if isinstance(exc, ValidationError):
            raise StudyError("uncertainty." + _format_error(exc.errors()[0])) from None
        raise
    inputs = []
    for path, entry in model.inputs.items():
        try:
            inputs.append(_parse_entry(path, entry, study))
        except StudyError as exc:
            raise StudyError(f"uncertainty.inputs: {exc}") from None
    if not inputs:
        raise StudyError("uncertainty.inputs: names no input (a dotted study key = {dist = ...} or {tol = ...})")
    return UncertaintySpec(tuple(inputs), model.samples, model.method, model.seed, float(model.corner_sigmas))


def parse(study: Study) -> UncertaintySpec:
    """The study's ``[uncertainty]`` section resolved against its nominal values (see the module docstring)."""
    if study.uncertainty is None:
        raise StudyError(f"{study.source or study.name}: no [uncertainty] section: nothing is uncertain")
    try:
        return parse_section(study.uncertainty.model_dump(), study)
    except StudyError as exc:  # name the file, as the errors found when the file is read do
        if study.source is None:
            raise
        from pathlib import Path

        raise StudyError(f"{Path(study.source).name}: {exc}") from None


# ---------------------------------------------------------------------------------------------- sampling
def unit_sample(d: int, n: int, method: str = "lhs", seed: int = 0) -> np.ndarray:
    """Points in the unit cube ``[0, 1)^d``: the probabilities :func:`sample` maps through each input's ppf.

    Parameters
    ----------
    d : int
        Inputs [-].
    n : int
        Rows asked for [-]; ``sobol`` returns ``base * (d + 2)`` rows, ``base`` the largest power of two with
        ``base * (d + 2) <= n`` (at least 2).
    method : str
        ``mc``: independent uniforms (numpy ``default_rng(seed)``); ``lhs``: a Latin hypercube, one point in
        each of ``n`` equal strata of every input (McKay, Beckman & Conover 1979, scipy.stats.qmc); ``sobol``:
        Saltelli's design (Saltelli 2002; Saltelli et al. 2010) of scrambled Sobol points, without second order
        terms (SALib ``sample.sobol``): matrices A, B and A with column i from B, per base row.
    seed : int
        The seed: the same arguments give the same array.

    Returns
    -------
    ndarray, shape (rows, d)
    """
    if method not in METHODS:
        raise StudyError(f"--method: must be one of {', '.join(METHODS)}, got {method!r}")
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise StudyError(f"--samples: must be a whole number >= 1, got {n!r}")
    if method == "mc":
        return np.random.default_rng(seed).random((int(n), d))
    if method == "lhs":
        from scipy.stats import qmc

        return np.asarray(qmc.LatinHypercube(d=d, rng=np.random.default_rng(seed)).random(int(n)), dtype=float)
    base = sobol_base(d, int(n))
    import warnings

    from SALib.sample import sobol as saltelli

    problem = {"num_vars": d, "names": [f"x{i}" for i in range(d)], "bounds": [[0.0, 1.0]] * d}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SALib warns when base is not a power of two; sobol_base makes it one
        return np.asarray(saltelli.sample(problem, base, calc_second_order=False, scramble=True, seed=seed))


def sobol_base(d: int, n: int) -> int:
    """Base rows of a Saltelli design within ``n`` evaluations: the largest power of two ``b`` with
    ``b * (d + 2) <= n``, at least 2.

    >>> sobol_base(5, 2000), sobol_base(5, 10)
    (256, 2)
    """
    per = d + 2
    base = 2
    while base * 2 * per <= n:
        base *= 2
    return base


def sample(spec: UncertaintySpec, n: int, method: str = "lhs", seed: int = 0) -> np.ndarray:
    """SI values of the inputs: one row per sample, one column per input (``spec.paths``).

    Parameters
    ----------
    spec : UncertaintySpec
        From :func:`parse`.
    n : int
        Samples (``sobol``: the evaluation budget, see :func:`unit_sample`).
    method : str
        ``mc``, ``lhs`` or ``sobol``.
    seed : int
        Same seed, same array.

    Returns
    -------
    ndarray, shape (rows, len(spec.inputs)) [SI]
    """
    u = unit_sample(len(spec.inputs), n, method, seed)
    return np.column_stack([item.ppf(u[:, j]) for j, item in enumerate(spec.inputs)])


def apply(
    study: Study, row: Sequence[float] | Mapping[str, float] | np.ndarray, spec: UncertaintySpec | None = None
) -> Study:
    """The study with the sampled keys set: ``row`` a mapping path -> SI value, or a sequence in
    ``spec.paths`` order (``spec`` defaults to :func:`parse` of ``study``)."""
    if isinstance(row, Mapping):
        changes = {str(k): float(v) for k, v in row.items()}
    else:
        paths = (spec if spec is not None else parse(study)).paths
        values = [float(v) for v in row]
        if len(values) != len(paths):
            raise ValueError(f"a row of {len(values)} values for {len(paths)} inputs ({', '.join(paths)})")
        changes = dict(zip(paths, values, strict=True))
    return study.with_changes(changes)


def nominal(spec: UncertaintySpec) -> tuple[float, ...]:
    """The centre row [SI]: each input's nominal value where the study gives one, else its distribution's mean."""
    return tuple(i.nominal if i.nominal is not None else i.mean for i in spec.inputs)


def corners(spec: UncertaintySpec, sigmas: float | None = None) -> list[tuple[float, ...]]:
    """The ``2**d`` corners of the inputs' ranges [SI], in ``spec.paths`` order, the first input varying slowest.

    Parameters
    ----------
    spec : UncertaintySpec
    sigmas : float, optional
        Std either side of a normal input's mean; default ``spec.corner_sigmas`` (the section's, 3).
    """
    if len(spec.inputs) > MAX_CORNER_INPUTS:
        raise StudyError(
            f"corners of {len(spec.inputs)} inputs are {2 ** len(spec.inputs)} studies; at most "
            f"{MAX_CORNER_INPUTS} inputs (sample the rest)"
        )
    k = spec.corner_sigmas if sigmas is None else float(sigmas)
    return [tuple(c) for c in itertools.product(*(i.span(k) for i in spec.inputs))]
