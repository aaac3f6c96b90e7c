"""Robust sizing: a pump whose constraints hold over the study's ``[uncertainty]``, not only at nominal values.

``[design] robust = "corners"`` or ``"yield"`` sizes the pump with the same NLP as ``vdesign design``
(:func:`vdesign.sizing.solve.run_design`), each constraint tightened by a normalised *back-off* ``b_c``
(solved to ``g_c/limit - 1 <= -b_c``), the back-offs found by iteration from the uncertain inputs:

``corners`` (worst-case tolerance design)
    Every constraint must hold at the worst corner of the declared ranges (uniform and triangular: low and
    high; normal: mean +- ``[uncertainty] corner_sigmas`` std, :func:`vdesign.uncertainty.corners`). With
    ``d`` inputs there are ``2^d`` corners; **assumed: each constraint is monotonic in each input over its
    range**, so its worst corner takes, input by input, the end at which the constraint is worse. Each input is
    moved alone to :data:`LINE_POINTS` points across its range (``5 d`` checks): that picks the worse end and
    tests the assumption along each axis. At the converged design every one of the ``2^d`` corners is
    evaluated (up to :data:`vdesign.uncertainty.MAX_CORNER_INPUTS` inputs; :data:`RANDOM_CORNERS` random
    corners beyond), and a constraint whose worst corner is not the one chosen is reported non-monotonic and
    re-designed on the worst corner found (:attr:`RobustDesign.monotone`).
``yield`` (chance constraint by back-off)
    The study's samples (:func:`vdesign.uncertainty.sample`; ``[design] robust_samples`` or ``[uncertainty]
    samples``; ``[uncertainty] method`` mc or lhs, lhs for sobol, whose Saltelli rows are not independent
    draws; ``[uncertainty] seed``, default 0) are evaluated at the design; each constraint is backed off to its
    sampled ``alpha``-quantile, ``b_c = Q_alpha(g_c) - g_c(nominal)`` (the constraint then holds on a fraction
    ``alpha`` of the samples, up to how the design moves), and the design re-solved until the back-offs
    settle. ``alpha`` starts at the target and its tail halves (``1 - alpha`` -> ``(1 - alpha)/2``) until the
    *joint* yield on these samples, all constraints at once, has a one-sided :data:`CONFIDENCE`
    Clopper-Pearson lower bound at or above ``[design] yield_target``. The design is then checked on as many
    fresh samples drawn with ``seed + 1`` (independent of the design's), which
    :attr:`RobustDesign.robust_check` reports with its two-sided 95 % Clopper-Pearson interval.

Uncertain pump geometry (``pump.stator_radius``, ``rotor_radius``, ``vane_width``, ``depth``, ``max_offset``,
``cylinder.bore``) is a machining *deviation*: a sample's value minus the key's nominal value, added to the
candidate geometry the optimizer chose (:data:`GEOMETRY_KEYS`). Every other key changes the study
(:func:`vdesign.uncertainty.apply`) and so the requirement (:func:`requirements_from_study`): clearances,
temperature (viscosity), bulk modulus or air, mass and friction, speed.

Examples
--------
>>> from vdesign.study import parse_study
>>> rig = {"fluid": {"preset": "water", "effective_bulk_modulus": "100 MPa"},
...        "cylinder": {"bore": "19.05 mm", "stroke": "101.6 mm"}, "load": {"mass": "10 kg", "viscous": "400 N*s/m"},
...        "pump": {"speed": "1750 rpm", "tip_clearance": "10 um"}, "stator": {"bandwidth": "7 Hz"}}  # the thesis rig
>>> duty = {"amplitude": "4 mm", "frequency": "5 Hz", "max_pressure": "10 bar", "stator_force_limit": "150 N",
...         "stator_moving_mass": "50 g", "shaft_radius": "6 mm"}  # as studies/prototype_design.toml
>>> spread = {"inputs": {"pump.tip_clearance": {"tol": "±4 um"}, "load.mass": {"dist": "normal", "std": "1 kg"}}}
>>> study = parse_study(rig | {"requirements": duty, "uncertainty": spread,
...                            "design": {"vane_counts": [5, 5], "starts": 1, "robust": "corners"}})
>>> out = run_robust_design(study)
>>> out.robust_corner_ok, out.robust.best.mass > out.nominal.best.mass
(True, True)
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign import glossary
from vdesign.display import Displayed
from vdesign.sizing.problem import VARIABLES, Constraint, DesignPoint, Params, constraint_registry
from vdesign.sizing.requirements import requirements_from_study
from vdesign.sizing.solve import DesignResult, InfeasibleRequirement, run_design
from vdesign.sizing.table import CHECK_TOLERANCE

if TYPE_CHECKING:
    import pandas as pd

    from vdesign.study import Study
    from vdesign.uncertainty import UncertaintySpec

__all__ = [
    "GEOMETRY_KEYS",
    "LINE_POINTS",
    "RANDOM_CORNERS",
    "CONFIDENCE",
    "MAX_ITERATIONS",
    "Scenario",
    "ScenarioBuilder",
    "YieldEstimate",
    "RobustDesign",
    "estimate_yield",
    "fixed_constraints",
    "run_robust_design",
]

#: Study keys that are machining deviations of the optimizer's geometry, and their place in a DesignPoint.
GEOMETRY_KEYS: dict[str, int] = {
    "pump.stator_radius": 0,
    "pump.rotor_radius": 1,
    "pump.vane_width": 2,
    "pump.depth": 3,
    "pump.max_offset": 4,
    "cylinder.bore": 5,
}
#: Points across an input's range at which its monotonicity is tested, the two ends included.
LINE_POINTS = 5
#: Corners tested at random when there are too many to test them all (more inputs than the corner limit).
RANDOM_CORNERS = 4096
#: One-sided confidence with which the yield design's sampled yield must show the target [-].
CONFIDENCE = 0.95
#: Design re-solves of one back-off iteration before it is reported as not converged.
MAX_ITERATIONS = 8
#: Back-offs [-] (normalised) that change less than this between two solves have settled.
SETTLED = 1e-4
#: Added to a back-off step so that an iteration converging from below ends met, not a rounding short [-].
STEP_MARGIN = 1e-6
#: Design solves of the yield design before it stops short of the target (each halving of the tail takes a few).
MAX_SOLVES = 24


@dataclass(frozen=True)
class Scenario:
    """One realisation of the uncertain inputs, ready to evaluate constraints at a candidate geometry.

    Attributes
    ----------
    row : tuple of float
        The inputs [SI], in ``spec.paths`` order.
    params : Params
        The scenario requirement's parameters.
    constraints : tuple of Constraint
        Its constraint registry (same names and order as the nominal one).
    offset : numpy.ndarray
        Geometry deviation added to the design point, ``DesignPoint`` order [m].
    """

    row: tuple[float, ...]
    params: Params
    constraints: tuple[Constraint, ...]
    offset: np.ndarray

    def normalized(self, point: DesignPoint, N: int) -> np.ndarray:
        """``g_c/limit - 1`` (or ``1 - g_c/limit``) of every constraint at ``point + offset``: met when <= 0.

        A constraint that cannot be evaluated there (a geometry the deviation makes impossible) is ``inf``.
        """
        shifted = DesignPoint(*(float(v) + float(o) for v, o in zip(_fields(point), self.offset, strict=True)))
        out = np.empty(len(self.constraints))
        for i, c in enumerate(self.constraints):
            try:
                value = float(c.normalized(shifted, self.params, N))
            except (ValueError, ZeroDivisionError, FloatingPointError):
                value = math.inf
            out[i] = value if math.isfinite(value) else math.inf
        return out


def _fields(point: DesignPoint) -> tuple[Any, ...]:
    return (point.R, point.r, point.W, point.L, point.x_max, point.bore)


class ScenarioBuilder:
    """Scenarios of a study's uncertain inputs; the requirement of each distinct non-geometry row is built once.

    Parameters
    ----------
    study : Study
        The nominal study.
    spec : UncertaintySpec
        Its ``[uncertainty]`` (:func:`vdesign.uncertainty.parse`).
    """

    def __init__(self, study: Study, spec: UncertaintySpec) -> None:
        from vdesign.uncertainty import nominal

        self.study, self.spec = study, spec
        self.centre = np.array(nominal(spec), dtype=float)
        self.geometry = [(j, GEOMETRY_KEYS[p]) for j, p in enumerate(spec.paths) if p in GEOMETRY_KEYS]
        self.other = [j for j, p in enumerate(spec.paths) if p not in GEOMETRY_KEYS]
        nominal_req = requirements_from_study(study)
        self.names = tuple(c.name for c in constraint_registry(nominal_req))
        self._cache: dict[tuple[float, ...], tuple[Params, tuple[Constraint, ...]]] = {}
        self._requirements: dict[tuple[float, ...], Any] = {(): nominal_req}
        registry = constraint_registry(nominal_req)
        #: the study itself: the requirement the optimizer solves (a default the spread is not centred on included)
        self.nominal = Scenario(tuple(self.centre), Params.of(nominal_req), registry, np.zeros(len(VARIABLES)))

    def __call__(self, row: Any) -> Scenario:
        """The scenario of one row of input values [SI, ``spec.paths`` order]."""
        from vdesign.uncertainty import apply

        values = tuple(float(v) for v in row)
        key = tuple(values[j] for j in self.other)
        if key not in self._cache:
            changed = apply(self.study, {self.spec.paths[j]: values[j] for j in self.other}) if key else self.study
            req = requirements_from_study(changed)
            registry = constraint_registry(req)
            if tuple(c.name for c in registry) != self.names:
                raise ValueError(f"the sample {values} changes which constraints the design has")
            self._cache[key] = (Params.of(req), registry)
            self._requirements[key] = req
        params, registry = self._cache[key]
        offset = np.zeros(len(VARIABLES))
        for j, slot in self.geometry:
            offset[slot] = values[j] - self.centre[j]
        return Scenario(values, params, registry, offset)

    def many(self, rows: Any) -> list[Scenario]:
        """Scenarios of every row."""
        return [self(row) for row in np.atleast_2d(np.asarray(rows, dtype=float))]

    def required_charge(self, row: Any, point: DesignPoint) -> float:
        """The least charge pressure the duty of ``row`` needs at ``point`` plus the row's geometry deviation [Pa]
        (:func:`vdesign.sizing.problem.required_charge`, the rule of the ``charge_pressure`` constraint)."""
        from vdesign.sizing.problem import required_charge

        scenario = self(row)
        key = tuple(scenario.row[j] for j in self.other)
        shifted = DesignPoint(*(float(v) + float(o) for v, o in zip(_fields(point), scenario.offset, strict=True)))
        return float(required_charge(self._requirements[key], shifted, scenario.params))


def _matrix(scenarios: list[Scenario], point: DesignPoint, N: int) -> np.ndarray:
    """Normalised constraints, one row per scenario: ``(samples, constraints)``."""
    return np.array([s.normalized(point, N) for s in scenarios]).reshape(len(scenarios), -1)


@dataclass(frozen=True)
class YieldEstimate:
    """The sampled yield of one design: all constraints at once and each alone.

    Attributes
    ----------
    passed, samples : int
        Samples meeting every constraint, and samples evaluated [-].
    low, high : float
        Two-sided 95 % Clopper-Pearson interval of the yield [-] (scipy.stats.binomtest, ``method="exact"``).
    per_constraint : dict of float
        Fraction of the samples meeting each constraint [-].
    seed : int
        Seed of the samples.
    method : str
        ``mc``, ``lhs`` or ``sobol``.
    """

    passed: int
    samples: int
    low: float
    high: float
    per_constraint: dict[str, float]
    seed: int
    method: str

    @property
    def value(self) -> float:
        """``passed / samples`` [-]."""
        return self.passed / self.samples if self.samples else math.nan


def _clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="exact")
    return float(ci.low), float(ci.high)


def _lower_bound(k: int, n: int, confidence: float = CONFIDENCE) -> float:
    """One-sided Clopper-Pearson lower bound of a binomial proportion [-]."""
    from scipy.stats import binomtest

    return float(binomtest(k, n, alternative="greater").proportion_ci(confidence_level=confidence).low)


def estimate_yield(
    g: np.ndarray, names: tuple[str, ...], seed: int, method: str, tol: float = CHECK_TOLERANCE
) -> YieldEstimate:
    """The yield of a ``(samples, constraints)`` matrix of normalised constraints (met when ``<= tol``).

    >>> est = estimate_yield(np.array([[-0.1, -0.2], [0.3, -0.1], [-0.2, -0.3], [-0.1, 0.2]]), ("a", "b"), 1, "mc")
    >>> est.passed, est.samples, est.per_constraint
    (2, 4, {'a': 0.75, 'b': 0.75})
    """
    ok = g <= tol
    passed = int(np.all(ok, axis=1).sum())
    n = int(g.shape[0])
    low, high = _clopper_pearson(passed, n) if n else (math.nan, math.nan)
    per = {name: float(ok[:, i].mean()) if n else math.nan for i, name in enumerate(names)}
    return YieldEstimate(passed, n, low, high, per, seed, method)


@dataclass(frozen=True, repr=False)
class RobustDesign(Displayed):
    """The nominal and the robust design of one requirement, side by side.

    Attributes
    ----------
    method : str
        ``corners`` or ``yield``.
    nominal, robust : DesignResult
        ``vdesign design`` without and with the back-offs.
    backoff : dict of float
        The converged normalised back-off per constraint [-].
    iterations : int
        Design solves after the nominal one.
    nominal_corner, robust_corner : dict of float
        Each constraint's normalised value at its worst corner [-] (met when <= 0).
    worst_corner : dict of tuple
        Each constraint's worst corner [SI, ``paths`` order] at the robust design.
    monotone : dict of bool
        Whether the per-constraint corner rule held for each constraint (the line and full-corner checks).
    corners_checked : int
        Corners evaluated at the robust design to test the rule.
    nominal_check, robust_check : YieldEstimate or None
        Yield on the check samples (seed + 1), or None without a sample count.
    design_yield : YieldEstimate or None
        ``yield``: the yield on the design's own samples at the robust design.
    target : float or None
        ``[design] yield_target``.
    alpha : float or None
        ``yield``: the per-constraint quantile level the back-offs converged at.
    paths : tuple of str
        The uncertain inputs.
    """

    method: str
    nominal: DesignResult
    robust: DesignResult
    backoff: dict[str, float]
    iterations: int
    nominal_corner: dict[str, float]
    robust_corner: dict[str, float]
    worst_corner: dict[str, tuple[float, ...]]
    monotone: dict[str, bool]
    corners_checked: int
    nominal_check: YieldEstimate | None
    robust_check: YieldEstimate | None
    design_yield: YieldEstimate | None = None
    target: float | None = None
    alpha: float | None = None
    paths: tuple[str, ...] = field(default_factory=tuple)
    #: the study the robust design solved: the input with the charge and the motor catalogue it fixed
    #: (:func:`run_robust_design`); ``design_best.toml`` and the verification are written from it
    study: Study | None = None
    #: what :func:`run_robust_design` fixed in the study, one line (empty when the study gave both)
    fixed: str = ""

    @property
    def robust_corner_ok(self) -> bool:
        """Every constraint of the robust design met at its worst corner (within the check tolerance)."""
        return all(v <= CHECK_TOLERANCE for v in self.robust_corner.values())

    @property
    def passed(self) -> bool:
        """``corners``: every worst corner met; ``yield``: the check samples' yield at or above the target."""
        if self.method == "corners":
            return self.robust_corner_ok
        assert self.target is not None and self.robust_check is not None
        return self.robust_check.value >= self.target

    def shortfall(self) -> str:
        """What a design that has not :attr:`passed` misses, in one line (empty when it passed)."""
        if self.passed:
            return ""
        if self.method == "corners":
            missed = sorted((v, k) for k, v in self.robust_corner.items() if v > CHECK_TOLERANCE)[::-1]
            shown = ", ".join(f"{k} {100 * v:.3g} % beyond its limit" for v, k in missed[:3])
            return f"after {self.iterations} solves, at their worst corners: {shown}"
        assert self.robust_check is not None and self.target is not None
        check = self.robust_check
        return (
            f"yield {100 * check.value:.4g} % on {check.samples} check samples (seed {check.seed}) is below the "
            f"target {100 * self.target:.4g} %"
        )

    def to_frame(self) -> pd.DataFrame:
        """``robust_design.csv``: one row for the nominal design and one for the robust design.

        Columns: ``design``, ``method``, ``vane_count``, the geometry [mm], ``mass_kg``, ``objective_*``,
        ``yield_pct`` with its 95 % interval ``yield_low_pct``/``yield_high_pct`` on the check samples,
        ``check_samples``, ``check_seed``, then per constraint ``margin_<c>_pct`` (nominal inputs),
        ``corner_margin_<c>_pct`` (at its worst corner), ``yield_<c>_pct`` and ``backoff_<c>_pct``.
        """
        import pandas as pd

        records = []
        for label, result, corner, check in (
            ("nominal", self.nominal, self.nominal_corner, self.nominal_check),
            ("robust", self.robust, self.robust_corner, self.robust_check),
        ):
            best = result.best
            rec: dict[str, Any] = {"design": label, "method": self.method, "vane_count": best.count}
            z = best.point.to_mm() if best.point is not None else np.full(len(VARIABLES), math.nan)
            for (_, column), value in zip(VARIABLES, z, strict=True):
                rec[column] = float(value)
            rec["mass_kg"] = best.mass
            rec[result.objective_column] = best.objective
            rec["yield_pct"] = glossary.to_unit(check.value, "_pct") if check else math.nan
            rec["yield_low_pct"] = glossary.to_unit(check.low, "_pct") if check else math.nan
            rec["yield_high_pct"] = glossary.to_unit(check.high, "_pct") if check else math.nan
            rec["target_yield_pct"] = glossary.to_unit(self.target, "_pct") if self.target is not None else math.nan
            rec["check_samples"] = check.samples if check else 0
            rec["check_seed"] = check.seed if check else -1
            for c in result.constraints:
                rec[f"margin_{c.name}_pct"] = glossary.to_unit(best.margins.get(c.name, math.nan), "_pct")
            for name, value in corner.items():
                rec[f"corner_margin_{name}_pct"] = glossary.to_unit(-value, "_pct")
            if check:
                for name, value in check.per_constraint.items():
                    rec[f"yield_{name}_pct"] = glossary.to_unit(value, "_pct")
            for c in result.constraints:
                backoff = self.backoff.get(c.name, 0.0) if label == "robust" else 0.0
                rec[f"backoff_{c.name}_pct"] = glossary.to_unit(backoff, "_pct")
            records.append(rec)
        return pd.DataFrame.from_records(records)

    def _display_items(self) -> dict[str, Any]:
        return self.headline()  # the numbers the CLI prints: repr stays one line, not the arrays and tables

    def headline(self) -> dict[str, Any]:
        """The few numbers for the terminal: masses, yields and the back-offs that bind."""
        head: dict[str, Any] = {"method": self.method, "nominal mass_kg": self.nominal.best.mass}
        head["robust mass_kg"] = self.robust.best.mass
        if self.robust_check is not None and self.nominal_check is not None:
            head["nominal yield_pct"] = glossary.to_unit(self.nominal_check.value, "_pct")
            head["robust yield_pct"] = glossary.to_unit(self.robust_check.value, "_pct")
            head["check samples (seed)"] = f"{self.robust_check.samples} ({self.robust_check.seed})"
        if self.target is not None:
            head["target_yield_pct"] = glossary.to_unit(self.target, "_pct")
        head["worst corners met"] = self.robust_corner_ok
        head["monotone"] = (
            "all" if all(self.monotone.values()) else ", ".join(k for k, v in self.monotone.items() if not v)
        )
        binding = set(self.robust.best.binding)  # a back-off on a constraint with room to spare changes nothing
        backed = sorted(((v, k) for k, v in self.backoff.items() if v > 0.0 and k in binding), reverse=True)[:4]
        head["binding back-offs"] = ", ".join(f"{k} {100 * v:.3g} %" for v, k in backed) or "none"
        head["iterations"] = self.iterations
        return head


# ------------------------------------------------------------------------------------------------ corners
class _Corners:
    """The per-constraint worst corner rule of the module docstring, at one design."""

    def __init__(self, build: ScenarioBuilder, sigmas: float) -> None:
        self.build = build
        spans = [item.span(sigmas) for item in build.spec.inputs]
        self.lo = np.array([s[0] for s in spans])
        self.hi = np.array([s[1] for s in spans])
        centre = build.centre
        # one input at a time across its range, the others at their centre
        self.line_rows = []
        for j in range(len(spans)):
            for t in np.linspace(0.0, 1.0, LINE_POINTS):
                row = centre.copy()
                row[j] = self.lo[j] + t * (self.hi[j] - self.lo[j])
                self.line_rows.append(row)
        self.line = build.many(np.array(self.line_rows))

    def worst(self, point: DesignPoint, N: int) -> tuple[dict[str, tuple[float, ...]], dict[str, bool]]:
        """Each constraint's worst corner by the per-input rule, and whether it is monotonic along every axis."""
        names = self.build.names
        d = len(self.lo)
        g = _matrix(self.line, point, N).reshape(d, LINE_POINTS, len(names))
        corners: dict[str, tuple[float, ...]] = {}
        monotone: dict[str, bool] = {}
        for i, name in enumerate(names):
            row = []
            mono = True
            for j in range(d):
                values = g[j, :, i]
                step = np.diff(values)
                slack = 1e-9 * (1.0 + np.abs(values).max()) if np.all(np.isfinite(values)) else 0.0
                mono &= bool(np.all(step >= -slack) or np.all(step <= slack))
                row.append(self.hi[j] if values[-1] > values[0] else self.lo[j])
            corners[name] = tuple(float(v) for v in row)
            monotone[name] = mono
        return corners, monotone

    def values(self, point: DesignPoint, N: int, corners: dict[str, tuple[float, ...]]) -> dict[str, float]:
        """Each constraint's normalised value at its own corner."""
        out = {}
        index = {name: i for i, name in enumerate(self.build.names)}
        for name, row in corners.items():
            out[name] = float(self.build(row).normalized(point, N)[index[name]])
        return out

    def all_corners(self, point: DesignPoint, N: int) -> tuple[np.ndarray, np.ndarray]:
        """Every corner (or :data:`RANDOM_CORNERS` random ones beyond the corner limit): rows and matrix."""
        from vdesign.uncertainty import MAX_CORNER_INPUTS

        d = len(self.lo)
        if d <= MAX_CORNER_INPUTS:
            rows = np.array(list(itertools.product(*zip(self.lo, self.hi, strict=True))), dtype=float)
        else:
            pick = np.random.default_rng(0).integers(0, 2, size=(RANDOM_CORNERS, d)).astype(bool)
            rows = np.where(pick, self.hi, self.lo)
        return rows, _matrix(self.build.many(rows), point, N)


def _solve(study: Study, backoff: dict[str, float], start: DesignResult, method: str) -> DesignResult:
    """The design with ``backoff``, started from the last best geometry; one line when no geometry meets it."""
    warm = start.best.point.to_mm() if start.best.point is not None else None
    try:
        return run_design(study, warm_start=warm, backoff=backoff)
    except InfeasibleRequirement:
        backed = sorted(((v, k) for k, v in backoff.items() if v > 0.0), reverse=True)[:3]
        shown = ", ".join(f"{k} {100 * v:.3g} %" for v, k in backed)
        raise InfeasibleRequirement(
            f"robust design ({method}) infeasible: no geometry in the [design] box keeps the margins the uncertain "
            f"ranges take away ({shown} of the limit): narrow the spreads or relax the requirement"
        ) from None


def _best(result: DesignResult) -> tuple[DesignPoint, int]:
    point = result.best.point
    assert point is not None
    return point, result.best.count


def fixed_constraints(build: ScenarioBuilder, N: int) -> tuple[str, ...]:
    """Constraints that do not depend on the geometry at vane count ``N`` (no back-off can help them)."""
    import casadi as ca

    z = ca.SX.sym("z", len(VARIABLES))
    point = DesignPoint.from_mm(z)
    nominal = build.nominal
    return tuple(
        c.name for c in nominal.constraints if not ca.depends_on(ca.SX(c.normalized(point, nominal.params, N)), z)
    )


def _unfixable(method: str, name: str, how: str) -> InfeasibleRequirement:
    return InfeasibleRequirement(
        f"robust design ({method}) infeasible: {name} does not depend on the pump geometry and fails {how}"
    )


def _corner_design(
    study: Study, build: ScenarioBuilder, rule: _Corners, nominal: DesignResult
) -> tuple[DesignResult, dict[str, float], int, dict[str, tuple[float, ...]], dict[str, bool], int]:
    """Back off each constraint by its violation at its worst corner until every worst corner is met."""
    names = build.names
    index = {name: i for i, name in enumerate(names)}
    result, backoff, iterations = nominal, {name: 0.0 for name in names}, 0
    forced: dict[str, tuple[float, ...]] = {}  # worst corners the full check found beyond the rule's
    previous: dict[str, float] = {}
    while True:
        point, N = _best(result)
        corners, monotone = rule.worst(point, N)
        corners.update(forced)
        at_corner = rule.values(point, N, corners)
        fixed = fixed_constraints(build, N)
        for name in fixed:
            if at_corner[name] > CHECK_TOLERANCE:
                raise _unfixable("corners", name, f"at its worst corner ({-100 * at_corner[name]:.3g} % margin)")
        if all(at_corner[name] <= CHECK_TOLERANCE for name in names):
            rows, g = rule.all_corners(point, N)
            worse = False
            for name in names:
                k = int(np.argmax(g[:, index[name]]))
                if g[k, index[name]] > at_corner[name] + 1e-9 * (1.0 + abs(at_corner[name])):
                    monotone[name] = False  # the rule missed this constraint's worst corner
                    if g[k, index[name]] > CHECK_TOLERANCE and name not in forced:
                        forced[name] = tuple(float(v) for v in rows[k])
                        worse = True
            if not worse:
                monotone.update({name: False for name in forced})
                return result, backoff, iterations, corners, monotone, len(rows)
            continue  # re-design on the worst corners found
        if iterations >= MAX_ITERATIONS:
            rows, _ = rule.all_corners(point, N)
            return result, backoff, iterations, corners, monotone, len(rows)
        # a binding constraint sits at -b: its violation at the corner is what its back-off lacks, less what the
        # design's move takes back; the ratio of two successive violations estimates that share (Aitken)
        step = {name: max(0.0, at_corner[name]) for name in names}
        for name in names:
            last = previous.get(name, 0.0)
            rho = min(max(step[name] / last, 0.0), 0.5) if last > 0.0 else 0.0
            previous[name] = step[name]
            step[name] = step[name] / (1.0 - rho) + (STEP_MARGIN if step[name] > 0.0 else 0.0)
        backoff = {name: backoff[name] + step[name] for name in names}
        result = _solve(study, backoff, result, "corners")
        iterations += 1


# -------------------------------------------------------------------------------------------------- yield
def _yield_design(
    study: Study, build: ScenarioBuilder, scenarios: list[Scenario], target: float, nominal: DesignResult, seed: int,
    method: str,
) -> tuple[DesignResult, dict[str, float], int, float, YieldEstimate]:  # fmt: skip
    """Back off each constraint to its sampled alpha-quantile; raise alpha until the joint yield shows the target."""
    names = build.names
    n = len(scenarios)
    result, iterations = nominal, 0
    backoff = {name: 0.0 for name in names}
    alpha = target
    point, N = _best(result)
    g = _matrix(scenarios, point, N)
    fixed = [i for i, name in enumerate(names) if name in fixed_constraints(build, N)]
    if fixed:
        fixed_yield = float(np.all(g[:, fixed] <= CHECK_TOLERANCE, axis=1).mean())
        if fixed_yield < target:
            worst = min(fixed, key=lambda i: float((g[:, i] <= CHECK_TOLERANCE).mean()))
            share = 100.0 * float((g[:, worst] > CHECK_TOLERANCE).mean())
            raise _unfixable("yield", names[worst], f"on {share:.3g} % of the samples")
    while True:
        estimate = estimate_yield(g, names, seed, method)
        if iterations > 0 and _lower_bound(estimate.passed, n) >= target:
            return result, backoff, iterations, alpha, estimate
        if iterations >= MAX_SOLVES:
            return result, backoff, iterations, alpha, estimate
        nominal_g = build.nominal.normalized(point, N)
        q = np.quantile(g, alpha, axis=0, method="higher")
        new = {name: max(0.0, float(q[i] - nominal_g[i])) for i, name in enumerate(names)}
        if iterations > 0 and all(abs(new[k] - backoff[k]) < SETTLED for k in names):
            if alpha >= 1.0 - 0.5 / n:  # the quantile is already the worst sample
                return result, backoff, iterations, alpha, estimate
            alpha = 1.0 - 0.5 * (1.0 - alpha)  # settled short of the target: a thinner tail per constraint
            q = np.quantile(g, alpha, axis=0, method="higher")
            new = {name: max(0.0, float(q[i] - nominal_g[i])) for i, name in enumerate(names)}
        backoff = new
        result = _solve(study, backoff, result, "yield")
        iterations += 1
        point, N = _best(result)
        g = _matrix(scenarios, point, N)


# ---------------------------------------------------------------------------------------------------- run
def run_robust_design(study: Study) -> RobustDesign:
    """Size the pump of ``study`` for its ``[design] robust`` method over its ``[uncertainty]`` (module docstring).

    Parameters
    ----------
    study : Study
        With ``[design] robust = "corners"`` or ``"yield"`` (then ``yield_target``) and an ``[uncertainty]``
        section.

    Returns
    -------
    RobustDesign
        Both designs, the back-offs, worst-corner values, the monotonicity check and the check samples' yields;
        ``study`` the study solved: every constraint ``vdesign check`` applies is in it (:func:`_fixed_inputs`:
        a charge the study leaves to the design is fixed at the most the uncertain duty needs, and the motor
        catalogue's constraints are added), so ``vdesign robust`` of the written design evaluates the same
        constraints on its samples.

    Raises
    ------
    vdesign.study.StudyError
        No ``[uncertainty]``, no robust method, or ``yield`` without a sample count; one line naming the key.
    InfeasibleRequirement
        No geometry meets the requirement nominally, or with the back-offs.
    """

    first = _run_robust_design(study)
    changes, note = _fixed_inputs(study, first)
    if not changes:
        return replace(first, study=study)
    fixed = study.with_changes(changes)
    again = _run_robust_design(fixed)
    return replace(again, study=fixed, fixed=note)


def _fixed_inputs(study: Study, first: RobustDesign) -> tuple[dict[str, Any], str]:
    """What ``vdesign check`` applies that the first robust design left open: the charge, when it is a design
    output (the least the nominal duty needs, which a sample with a heavier load lacks), and the motor catalogue.

    The charge is fixed at the largest the uncertain inputs need at the first robust design (every design
    sample for ``yield``, every corner for ``corners``), rounded up to 0.01 bar as ``design_best.toml`` writes it;
    ``[design] motor = "catalogue"`` adds the motor constraints ``check`` applies (some catalogue motor carries
    the pump). The robust design is then solved again on the study with both, so its samples are the ones
    ``vdesign robust`` of its ``design_best.toml`` evaluates.
    """
    from vdesign.sizing.requirements import requirements_from_study
    from vdesign.uncertainty import parse, sample

    changes: dict[str, Any] = {}
    notes = []
    req = requirements_from_study(study)
    if req.circuit.charge_pressure is None:
        spec = parse(study)
        build = ScenarioBuilder(study, spec)
        point, _ = _best(first.robust)
        design = study.design
        assert design is not None
        if first.method == "corners":
            rows = _Corners(build, spec.corner_sigmas).all_corners(point, first.robust.best.count)[0]
        else:
            samples = design.robust_samples if design.robust_samples is not None else spec.samples
            method = spec.method if spec.method in ("mc", "lhs") else "lhs"
            rows = sample(spec, int(samples or 0), method, spec.seed if spec.seed is not None else 0)
        need = max(build.required_charge(row, point) for row in np.atleast_2d(rows))
        charge = math.ceil(need / 1e3) * 1e3  # as vdesign.sizing.verify.best_study writes the charge
        changes["circuit.charge_pressure"] = f"{charge:.9g} Pa"
        if req.circuit.kind == "closed":
            changes["cylinder.precharge"] = f"{charge:.9g} Pa"
        notes.append(f"charge fixed at {charge / 1e5:.4g} bar (the most the uncertain duty needs)")
    if study.design is not None and study.design.motor != "catalogue":
        changes["design.motor"] = "catalogue"
        notes.append("motor constraints of the catalogue added")
    return changes, "; ".join(notes)


def _run_robust_design(study: Study) -> RobustDesign:
    """:func:`run_robust_design` on ``study`` as it is (no input fixed)."""
    from vdesign.sizing.requirements import design_pump
    from vdesign.study import StudyError
    from vdesign.uncertainty import parse, sample

    design = study.design
    if design is None or design.robust == "none":
        raise StudyError('design.robust: give "corners" or "yield" for a robust design')
    if design_pump(study) == "piston":
        raise StudyError("design.robust: robust sizing backs off the vane pump's NLP; a piston design is nominal")
    spec = parse(study)
    samples = design.robust_samples if design.robust_samples is not None else spec.samples
    if design.robust == "yield" and samples is None:
        raise StudyError("design.robust_samples: the yield design needs a sample count (or [uncertainty] samples)")
    if design.robust == "yield":
        assert samples is not None and design.yield_target is not None
        # with every sample passing, the one-sided Clopper-Pearson bound is (1 - CONFIDENCE)^(1/n)
        least = math.ceil(math.log(1.0 - CONFIDENCE) / math.log(design.yield_target))
        if samples < least:
            key = "design.robust_samples" if design.robust_samples is not None else "uncertainty.samples"
            raise StudyError(
                f"{key}: {samples} samples cannot show a yield of {100 * design.yield_target:g} % at "
                f"{100 * CONFIDENCE:g} % confidence even if all pass; give at least {least}"
            )
    # Saltelli's rows (sobol) reuse the columns of two base matrices: not independent draws, so no binomial bound
    method = spec.method if spec.method in ("mc", "lhs") else "lhs"
    seed = spec.seed if spec.seed is not None else 0
    build = ScenarioBuilder(study, spec)
    nominal = run_design(study)
    target = design.yield_target
    alpha = None
    design_yield = None
    rule = _Corners(build, spec.corner_sigmas)
    if design.robust == "corners":
        robust, backoff, iterations, worst, monotone, checked = _corner_design(study, build, rule, nominal)
    else:
        assert samples is not None and target is not None
        scenarios = build.many(sample(spec, samples, method, seed))
        robust, backoff, iterations, alpha, design_yield = _yield_design(
            study, build, scenarios, target, nominal, seed, method
        )
    point, N = _best(robust)
    if design.robust != "corners":
        worst, monotone = rule.worst(point, N)
        checked = 0
    robust_corner = rule.values(point, N, worst)
    n_point, n_count = _best(nominal)
    nominal_worst, _ = rule.worst(n_point, n_count)
    nominal_corner = rule.values(n_point, n_count, nominal_worst)
    nominal_check = robust_check = None
    if samples is not None:
        check = build.many(sample(spec, samples, method, seed + 1))
        robust_check = estimate_yield(_matrix(check, point, N), build.names, seed + 1, method)
        nominal_check = estimate_yield(_matrix(check, n_point, n_count), build.names, seed + 1, method)
    return RobustDesign(
        method=design.robust,
        nominal=nominal,
        robust=robust,
        backoff=backoff,
        iterations=iterations,
        nominal_corner=nominal_corner,
        robust_corner=robust_corner,
        worst_corner=worst,
        monotone=monotone,
        corners_checked=checked,
        nominal_check=nominal_check,
        robust_check=robust_check,
        design_yield=design_yield,
        target=target,
        alpha=alpha,
        paths=spec.paths,
    )
