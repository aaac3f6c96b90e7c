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

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from vdesign.schema import DISTRIBUTIONS, TAIL, Input, StudyError, _parse_entry, check_inputs

if TYPE_CHECKING:  # pragma: no cover
    from vdesign.schema import Study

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
#: Most inputs for :func:`corners` (2**12 = 4096 corner studies; beyond, sample instead).
MAX_CORNER_INPUTS = 12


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
    from vdesign.schema import UncertaintySection

    try:
        model = UncertaintySection.model_validate(dict(section))
    except Exception as exc:  # noqa: BLE001 - reported as the schema reports it
        from pydantic import ValidationError

        from vdesign.schema import _format_error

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
