"""Robustness of a pump to its tolerances: yield, quantiles and sensitivities over samples of ``[uncertainty]``.

``vdesign robust STUDY`` samples the study's uncertain inputs (:mod:`vdesign.uncertainty`), evaluates
``vdesign check`` of every sampled pump (and with ``verify`` its closed-loop verification on the duty) on the
sweep executors, with the sweep's journal and resume in a journal of its own, ``robust_journal.jsonl``
(:func:`vdesign.batch.engine.run_points`: each sample is a point whose key hashes the study, the sample's
values and its number; its journal key adds the evaluator, ``check`` or ``check-verify``, and the files the study
reads), and reduces the rows to

- ``robust.csv``: one row per sample: ``sample``, ``status``, the inputs as numbers in the unit their column
  names (``pump.tip_clearance_mm``, ``fluid.temperature_K``), ``pass_all`` and ``pass_<constraint>``, each
  constraint's ``margin_<constraint>_pct``, the drive's torques and power, the ``verify_*`` columns;
- ``yield.csv``: the fraction of samples that pass, overall and per constraint, with a 95 % Clopper-Pearson
  (exact binomial) interval (``scipy.stats.binomtest(...).proportion_ci(method="exact")``; Clopper & Pearson
  1934). A sample whose parts cannot be assembled (``geometry``) fails overall and has no other constraint
  evaluated; a sample whose evaluation raises is an ``error`` row and fails overall. The interval assumes
  independent samples: it is exact for ``mc``, conservative for ``lhs`` (stratification lowers the variance of
  the estimate, McKay et al. 1979); with ``sobol`` the yield counts Saltelli's matrices A and B only (their
  mixed rows repeat all inputs but one, :meth:`RobustResult.yield_frame`);
- ``quantiles.csv``: P5, P50, P95, mean and std of every numeric output and input (one row per statistic, the
  columns of ``robust.csv``, so every column keeps its unit);
- ``robust_sensitivity.csv``: per output and input, with ``method = "sobol"`` the first and total order Sobol indices
  ``S1``, ``ST`` (Saltelli 2002 estimators as SALib implements them, Saltelli et al. 2010 for ``ST``) with 95 %
  bootstrap confidence half-widths; with ``mc`` or ``lhs`` the first order ``S1`` from the same samples by
  RBD-FAST on given data (SALib ``analyze.rbd_fast``: Plischke 2010's EASI ordering, Tissot & Prieur 2012's
  bias correction), with bootstrap confidence, and no total order (``ST`` empty: it needs Saltelli's design).
  Morris screening is not used: it needs its own one-at-a-time design, where RBD-FAST reads the samples the
  yield is computed from;
- ``robust_hist.png`` (each constraint's margin against its limit at 0, yield in the title) and
  ``tornado.png`` (the sensitivity of the weakest constraint's margin to each input).

The same study, samples, method and seed give the same CSV bytes on any executor: rows are keyed and sorted by
sample, and every random draw (sampling, bootstrap) is seeded.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign import glossary
from vdesign.display import Displayed
from vdesign.errors import VdesignWarning
from vdesign.study import StudyError

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from vdesign.batch.engine import Point
    from vdesign.batch.executors import Executor
    from vdesign.study import Study
    from vdesign.uncertainty import UncertaintySpec

__all__ = [
    "DEFAULT_METHOD",
    "DEFAULT_SAMPLES",
    "DEFAULT_SEED",
    "CONFIDENCE",
    "RobustPlan",
    "check_options",
    "RobustResult",
    "finished_samples",
    "plan_robust",
    "run_robust",
    "write_robust",
    "yield_interval",
]

#: Samples when neither ``--samples`` nor ``[uncertainty] samples`` gives them: a yield of 99 % is then known to
#: about +-0.7 % (95 % Clopper-Pearson), enough to tell a 99 % design from a 95 % one.
DEFAULT_SAMPLES = 1000
#: Method when neither ``--method`` nor ``[uncertainty] method`` gives one: a Latin hypercube stratifies every
#: input, so quantiles and yields converge faster than plain Monte Carlo for the same count (McKay et al. 1979).
DEFAULT_METHOD = "lhs"
#: Seed when neither ``--seed`` nor ``[uncertainty] seed`` gives one (every run is reproducible).
DEFAULT_SEED = 0
#: Confidence level of the yield interval and of the sensitivity confidence half-widths [-].
CONFIDENCE = 0.95
#: Bootstrap resamples of the sensitivity confidence (SALib's default).
RESAMPLES = 100
#: Harmonics RBD-FAST sums for a first order index (SALib's default M; Tarantola et al. 2006 use 4-10).
RBD_HARMONICS = 10
#: Fewest samples of an RBD-FAST first-order index: the periodogram of ``n`` samples has ``floor(n / 2)``
#: frequencies above zero and the ``M`` harmonics summed must be fewer (Tarantola et al. 2006; with all of them the
#: index is 1 whatever the output), which also keeps the bias correction's ``2 M / n`` below 1 (Tissot & Prieur
#: 2012 divide by ``1 - 2 M / n``).
RBD_MIN_SAMPLES = 2 * RBD_HARMONICS + 2
#: Fewest samples of its bootstrap confidence: SALib's bootstrap draws half the samples, each draw an RBD-FAST
#: estimate that needs :data:`RBD_MIN_SAMPLES`.
RBD_MIN_CONFIDENCE_SAMPLES = 2 * RBD_MIN_SAMPLES
#: The journal of a robust run in its output folder (not the sweep's: a folder may hold both runs).
JOURNAL = "robust_journal.jsonl"


#: The drive columns a sample row carries (vdesign.sizing.drive: what the pump asks of its motor).
# --------------------------------------------------------------------------------------------------- plan
@dataclass(frozen=True)
class RobustPlan:
    """What a robust run evaluates: the samples (SI), their sweep points, and how they were drawn.

    Attributes
    ----------
    spec : UncertaintySpec
        The study's resolved ``[uncertainty]``.
    base : dict
        The raw study the samples modify.
    name : str
        Study name.
    method : str
        ``mc``, ``lhs`` or ``sobol``.
    seed : int
        The seed of the samples and of the bootstrap.
    asked : int
        Samples asked for (``sobol``: the evaluation budget, :func:`vdesign.uncertainty.unit_sample`).
    values : ndarray, shape (samples, inputs)
        The sampled inputs [SI], in ``spec.paths`` order.
    points : tuple of Point
        One sweep point per sample.
    verify : bool
        Run the closed-loop verification of every sample.
    defaults : tuple of str
        The settings taken from :data:`DEFAULT_SAMPLES`, :data:`DEFAULT_METHOD`, :data:`DEFAULT_SEED`.
    inert : tuple of str
        Inputs that move no ``vdesign check`` margin over their range (:func:`_inert_inputs`).
    notes : tuple of str
        What the run does other than the study or the flags say: a Saltelli design of another size than asked,
        a ``[sweep]`` section that is not applied.
    source : str or None
        The study file (the files the study names are relative to its folder, in every sample).
    """

    spec: UncertaintySpec
    base: dict[str, Any]
    name: str
    method: str
    seed: int
    asked: int
    values: np.ndarray
    points: tuple[Point, ...]
    verify: bool
    defaults: tuple[str, ...] = ()
    inert: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    source: str | None = None

    @property
    def evaluator(self) -> str:
        """The sweep evaluator of a sample (:data:`vdesign.batch.evaluators.EVALUATORS`)."""
        return "check-verify" if self.verify else "check"


def check_options(samples: int | None, method: str | None, seed: int | None) -> None:
    """The options of a robust run checked before any work (``vdesign robust`` and :func:`vdesign.robust`).

    Parameters
    ----------
    samples : int or None
        Samples asked [-]: at least 1, at most :data:`vdesign.schema.MAX_SAMPLES`.
    method : str or None
        ``"mc"``, ``"lhs"`` or ``"sobol"``.
    seed : int or None
        A whole number >= 0 [-].

    Raises
    ------
    StudyError
        One line naming the option and the value.
    """
    from numbers import Integral

    from vdesign.schema import MAX_SAMPLES

    for option, value in (("samples", samples), ("seed", seed)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, Integral)):
            raise StudyError(f"--{option} must be a whole number, got {value!r}")
    if method is not None and method not in ("mc", "lhs", "sobol"):
        raise StudyError(f"--method must be mc, lhs or sobol, got {method!r}")
    if samples is not None and samples < 1:
        raise StudyError(f"--samples must be at least 1, got {samples}")
    if seed is not None and seed < 0:
        raise StudyError(f"--seed must be a whole number >= 0, got {seed}")
    if samples is not None and samples > MAX_SAMPLES:
        raise StudyError(f"--samples {samples} is above the limit {MAX_SAMPLES} (a million checks are hours of work)")


def plan_robust(
    study: Study, samples: int | None = None, method: str | None = None, seed: int | None = None, verify: bool = False
) -> RobustPlan:
    """The samples of a robust run: arguments first, then ``[uncertainty]`` settings, then the stated defaults.

    The nominal study is checked to be one ``vdesign check`` evaluates (a pump with its geometry) before any
    sample runs, so a study that cannot be checked stops with its own one-line error.
    """
    from vdesign import uncertainty
    from vdesign.actuator import build_pump, vane_geometry
    from vdesign.batch.engine import Point, point_key

    spec = uncertainty.parse(study)
    if study.pump.type == "vane":  # the nominal pump must exist (its own one-line error otherwise)
        vane_geometry(study)
    else:
        build_pump(study)
    defaults = []
    if samples is None:
        samples = spec.samples
    if samples is None:
        samples = DEFAULT_SAMPLES
        defaults.append(f"samples = {DEFAULT_SAMPLES}")
    if method is None:
        method = spec.method
    if method is None:
        method = DEFAULT_METHOD
        defaults.append(f"method = {DEFAULT_METHOD}")
    if seed is None:
        seed = spec.seed
    if seed is None:
        seed = DEFAULT_SEED
        defaults.append(f"seed = {DEFAULT_SEED}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise StudyError(f"--seed: must be a whole number >= 0, got {seed!r}")
    values = uncertainty.sample(spec, int(samples), method, int(seed))
    inert = _inert_inputs(study, spec)
    notes = []
    if len(values) != int(samples):  # sobol: base * (d + 2) rows, base a power of two (unit_sample)
        notes.append(f"sobol: {len(values)} samples, not the {int(samples)} asked: a Saltelli design of "
                     f"{len(spec.inputs)} inputs has base * {len(spec.inputs) + 2} rows, base a power of two "
                     f"(here {len(values) // (len(spec.inputs) + 2)})")  # fmt: skip
    reach = rbd_fast_reach(len(values)) if method != "sobol" else None
    if reach is not None:  # said before any sample runs: which indices the count can give
        notes.append(f"sensitivity: {len(values)} samples: {reach}")
    if study.sweep is not None:
        notes.append("[sweep] is not applied: vdesign robust samples the study's nominal point only (run a study "
                     "per sweep point to see the yield along the axes)")  # fmt: skip
    base = {k: v for k, v in study.raw.items() if k != "sweep"}
    base.setdefault("name", study.name)
    points = []
    for index, row in enumerate(values):
        inputs = tuple((path, float(v)) for path, v in zip(spec.paths, row, strict=True))
        # the key hashes the study, the values and the sample's number (a Saltelli design repeats rows)
        points.append(Point(index, inputs, point_key(base, [*inputs, ("#sample", index)])))
    return RobustPlan(spec, base, study.name, method, int(seed), int(samples), values, tuple(points), verify,
                      tuple(defaults), inert, tuple(notes), study.source)  # fmt: skip


def _inert_inputs(study: Study, spec: UncertaintySpec) -> tuple[str, ...]:
    """Inputs that move no margin of ``vdesign check`` between their lowest and highest value (the others at
    their nominal): a key the requirement overrides (``[requirements] tip_clearance`` over ``[pump]``'s) or one
    only the closed-loop verification reads. Said, not refused: with ``--verify`` such a key may matter."""
    from vdesign import uncertainty
    from vdesign.sizing import run_check

    def margins(changes: dict[str, float]) -> list[float] | None:
        try:
            return [r.margin for r in run_check(uncertainty.apply(study, changes)).rows]
        except (ValueError, StudyError):  # an end that cannot be checked does move the outcome
            return None

    inert = []
    for item in spec.inputs:
        low, high = (float(v) for v in item.ppf([0.0, 1.0]))
        a, b = margins({item.path: low}), margins({item.path: high})
        if a is not None and a == b:
            inert.append(item.path)
    return tuple(inert)


# ---------------------------------------------------------------------------------------------------- run
def run_robust(
    plan: RobustPlan,
    executor: Executor,
    folder: str | Path,
    resume: bool = False,
    on_rows: Callable[[list[dict[str, Any]]], None] | None = None,
) -> RobustResult:
    """Evaluate every sample ``--resume`` cannot take from the journal of ``folder`` (:data:`JOURNAL`; the sweep's
    journal rules and executors, :func:`vdesign.batch.engine.run_points`)."""
    from vdesign.batch.engine import run_points

    rows, skipped, counts = run_points(plan.base, plan.name, plan.points, executor, folder, plan.evaluator, resume,
                                       JOURNAL, on_rows=on_rows, source=plan.source)  # fmt: skip
    return RobustResult(plan, rows, skipped=skipped, counts=dict(counts))


def finished_samples(plan: RobustPlan, folder: str | Path, resume: bool) -> int:
    """How many samples ``--resume`` takes from the journal in ``folder`` (0 without it)."""
    if not resume:
        return 0
    from vdesign.batch.engine import journal_keys, reusable_rows

    keys = journal_keys(plan.points, plan.base, plan.evaluator, plan.source)
    return len(reusable_rows(plan.points, Path(folder) / JOURNAL, keys))


def yield_interval(passed: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Clopper-Pearson (exact) interval of a binomial proportion ``passed / n`` [-]; NaN for ``n = 0``.

    >>> [round(v, 4) for v in yield_interval(0, 10)]  # closed form for k = 0: [0, 1 - (alpha/2)^(1/n)]
    [0.0, 0.3085]
    """
    if n == 0:
        return math.nan, math.nan
    from scipy.stats import binomtest

    ci = binomtest(int(passed), int(n)).proportion_ci(confidence_level=confidence, method="exact")
    return float(ci.low), float(ci.high)


@dataclass(repr=False)
class RobustResult(Displayed):
    """Every sample's row (sorted by sample) and the reductions written by ``vdesign robust``.

    Attributes
    ----------
    plan : RobustPlan
    rows : list of dict
        Sweep rows: ``point`` (the sample), inputs [SI], ``status``, ``error_message`` and the outputs of
        :func:`vdesign.batch.evaluators.evaluate_sample`.
    skipped : int
        Samples taken from the journal (``--resume``).
    counts : dict
        Samples by status (``ok``, ``infeasible``: the verification failed, ``error``).
    notes : list of str
        What the sensitivity analysis left out, and why.
    warnings : tuple of VdesignWarning
        The run's diagnostics (:mod:`vdesign.diagnostics`), as the CLI prints them after ``warning:``.
    defaults_used : tuple of str
        The stated-rule defaults the run took (``key = value unit (rule)``).
    """

    plan: RobustPlan
    rows: list[dict[str, Any]]
    skipped: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    _frame: pd.DataFrame | None = field(default=None, repr=False, compare=False)

    warnings: tuple[VdesignWarning, ...] = ()
    defaults_used: tuple[str, ...] = ()

    def _display_items(self) -> dict[str, Any]:
        return {"method": self.plan.method, "samples": len(self.rows), **self.counts}

    def to_frame(self) -> pd.DataFrame:
        """``robust.csv``: sample, status, error_message, the inputs in column units, pass, pass_*, the outputs."""
        if self._frame is None:
            self._frame = self._build_frame()
        return self._frame.copy()

    def _build_frame(self) -> pd.DataFrame:
        from vdesign.batch.sweep import SweepResult

        frame = SweepResult(self.rows, self.plan.spec.paths).to_frame()
        frame = frame.drop(columns=["key"]).rename(columns={"point": "sample"})
        inputs = [self.column(p) for p in self.plan.spec.paths]
        flags = ["pass_all"] + sorted(c for c in frame.columns if c.startswith("pass_") and c != "pass_all")
        if "pass_all" not in frame:
            frame["pass_all"] = False
        frame["pass_all"] = frame["pass_all"].fillna(False).astype(bool)  # a sample that raised passes nothing
        # a constraint not evaluated (the sample raised, or its geometry cannot exist) stays empty
        rest = [c for c in frame.columns if c not in ["sample", "status", "error_message", *inputs, *flags]]
        return frame[["sample", "status", "error_message", *inputs, *flags, *rest]]

    def column(self, path: str) -> str:
        """The ``robust.csv`` column of input ``path`` (``pump.tip_clearance`` -> ``pump.tip_clearance_mm``)."""
        from vdesign.batch.sweep import input_columns

        return input_columns({path: [0.0]})[path][0]

    def constraints(self) -> list[str]:
        """The constraints of the samples, by name (a journaled row keeps its keys sorted, a fresh one in check
        order: sorting makes the tables the same bytes after ``--resume``)."""
        return sorted({key[5:] for row in self.rows for key in row if key.startswith("pass_") and key != "pass_all"})

    def yield_frame(self) -> pd.DataFrame:
        """``yield.csv``: per ``constraint`` (``all`` first, ``verification`` with ``--verify``): ``samples``,
        ``passed``, ``errors``, ``yield_pct`` and its ``ci_low_pct``, ``ci_high_pct`` (95 % Clopper-Pearson).

        ``geometry`` is whether the sampled parts can be assembled at all (the rules of
        :func:`vdesign.actuator.vane_geometry`: rotor clear of the ring, vanes guided in their slots...); a
        sample that fails it has no other constraint evaluated, and each constraint's yield counts the samples
        that evaluated it (``samples``).

        With ``sobol`` only the rows of Saltelli's matrices A and B count (two scrambled Sobol sequences): a row
        of A with column i from B repeats all but one input of its A row, so counting those would claim
        ``d + 2`` times the independent samples there are and an interval too narrow."""
        import pandas as pd

        frame = self.to_frame()
        if self.plan.method == "sobol":
            per = len(self.plan.spec.inputs) + 2  # A, AB_1 .. AB_d, B per base row (SALib's layout)
            frame = frame[frame["sample"].mod(per).isin((0, per - 1))]
        n_all = len(frame)
        errors = int((frame["status"] == "error").sum())
        evaluated = frame[frame["status"] != "error"]
        groups: list[tuple[str, int, int]] = [("all", n_all, int(frame["pass_all"].sum()))]
        for name in self.constraints():
            flags = evaluated[f"pass_{name}"].dropna().astype(bool)
            groups.append((name, len(flags), int(flags.sum())))
        if self.plan.verify and "verify_pass" in evaluated:
            groups.append(
                ("verification", len(evaluated), int(evaluated["verify_pass"].fillna(False).astype(bool).sum()))
            )
        records = []
        for name, n, k in groups:
            low, high = yield_interval(k, n)
            records.append({
                "constraint": name,
                "samples": n,
                "passed": k,
                "errors": errors,
                "yield_pct": glossary.to_unit(k, "_pct") / n if n else math.nan,
                "ci_low_pct": glossary.to_unit(low, "_pct"),
                "ci_high_pct": glossary.to_unit(high, "_pct"),
                "confidence_pct": glossary.to_unit(CONFIDENCE, "_pct"),
            })  # fmt: skip
        return pd.DataFrame(records)

    def numeric_columns(self, frame: pd.DataFrame | None = None) -> list[str]:
        """The numeric, non-flag columns of ``robust.csv`` (inputs and outputs)."""
        frame = self.to_frame() if frame is None else frame
        skip = {"sample"}
        return [c for c in frame.columns if c not in skip and frame[c].dtype.kind == "f"]

    def quantile_frame(self) -> pd.DataFrame:
        """``quantiles.csv``: a row per ``statistic`` (P5, P50, P95, mean, std) of every numeric column of the
        samples that evaluated (linear interpolation between order statistics, numpy's default)."""
        import pandas as pd

        frame = self.to_frame()
        frame = frame[frame["status"] != "error"]
        columns = self.numeric_columns(frame)
        values = frame[columns].to_numpy(dtype=float)
        stats: dict[str, Any] = {"statistic": ["P5", "P50", "P95", "mean", "std"]}
        for j, column in enumerate(columns):
            x = values[:, j][np.isfinite(values[:, j])]
            if x.size == 0:
                stats[column] = [math.nan] * 5
                continue
            p5, p50, p95 = np.percentile(x, [5.0, 50.0, 95.0])
            stats[column] = [float(p5), float(p50), float(p95), float(x.mean()), float(x.std(ddof=1)) if x.size > 1
                             else math.nan]  # fmt: skip
        return pd.DataFrame(stats)

    def outputs(self, frame: pd.DataFrame | None = None) -> list[str]:
        """The outputs the sensitivity analysis explains: each constraint's margin, the verification's error."""
        frame = self.to_frame() if frame is None else frame
        names = [f"margin_{c}_pct" for c in self.constraints()]
        names += [c for c in ("verify_rms_error_pct",) if c in frame]
        return [c for c in names if c in frame]

    def sensitivity_frame(self) -> pd.DataFrame:
        """``robust_sensitivity.csv``: per ``output`` and ``input``, ``S1`` and ``ST`` (sobol) or ``S1`` (mc, lhs:
        RBD-FAST), each with its ``*_conf`` (95 % bootstrap half-width; empty where the sample count gives none,
        :func:`rbd_fast_reach`); outputs that do not vary or miss samples are left out and named in :attr:`notes`."""
        import pandas as pd

        frame = self.to_frame()
        spec = self.plan.spec
        X = self.plan.values
        columns = ["output", "input", "method", "S1", "S1_conf", "ST", "ST_conf"]
        records: list[dict[str, Any]] = []
        self.notes = list(self.plan.notes)
        problem = {
            "num_vars": len(spec.inputs),
            "names": list(spec.paths),
            "bounds": [[float(X[:, j].min()), float(X[:, j].max())] for j in range(X.shape[1])],
        }
        usable = (
            int(np.isfinite(frame[self.outputs(frame)].to_numpy(dtype=float)).all(axis=1).sum()) if len(frame) else 0
        )
        if self.plan.method != "sobol" and usable < RBD_MIN_SAMPLES:
            self.notes.append(f"sensitivity: not computed: {usable} evaluated samples; {rbd_fast_reach(usable)}")
            return pd.DataFrame(records, columns=columns)
        constant: list[str] = []
        unsure: dict[int, list[str]] = {}  # outputs without a confidence, by their count of evaluated samples
        for output in self.outputs(frame):
            y = frame[output].to_numpy(dtype=float)
            finite = np.isfinite(y)
            if not finite.any() or np.ptp(y[finite]) <= 1e-12 * max(1.0, float(np.abs(y[finite]).max())):
                constant.append(output)
                continue
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # SALib's estimator notes (e.g. a negative index within its CI)
                if self.plan.method == "sobol":
                    if not finite.all():
                        self.notes.append(f"{output}: {int((~finite).sum())} samples did not evaluate; Sobol "
                                          "indices need every row of the Saltelli design")  # fmt: skip
                        continue
                    from SALib.analyze import sobol

                    res = sobol.analyze(problem, y, calc_second_order=False, num_resamples=RESAMPLES,
                                        conf_level=CONFIDENCE, seed=self.plan.seed)  # fmt: skip
                    for j, path in enumerate(spec.paths):
                        records.append({"output": output, "input": path, "method": "sobol",
                                        "S1": float(res["S1"][j]), "S1_conf": float(res["S1_conf"][j]),
                                        "ST": float(res["ST"][j]), "ST_conf": float(res["ST_conf"][j])})  # fmt: skip
                else:
                    n = int(finite.sum())
                    if n < RBD_MIN_SAMPLES:
                        self.notes.append(f"{output}: not computed: {n} samples; {rbd_fast_reach(n)}")
                        continue
                    if n < RBD_MIN_CONFIDENCE_SAMPLES:
                        unsure.setdefault(n, []).append(output)
                    for path, s1, conf in zip(spec.paths, *_rbd_fast(X[finite], y[finite], self.plan.seed),
                                              strict=True):  # fmt: skip
                        records.append({"output": output, "input": path, "method": "rbd-fast", "S1": s1,
                                        "S1_conf": conf, "ST": math.nan, "ST_conf": math.nan})  # fmt: skip
        for n, names in unsure.items():
            more = ", ..." if len(names) > 1 else ""
            self.notes.append(f"sensitivity: S1_conf not computed for {len(names)} output(s) of {n} evaluated "
                              f"samples ({names[0]}{more}): {rbd_fast_reach(n)}")  # fmt: skip
        if constant:
            self.notes.append(f"no sensitivity of what does not vary over the samples: {', '.join(constant)}")
        return pd.DataFrame(records, columns=columns)

    def weakest(self) -> str | None:
        """The constraint with the lowest yield (ties: the lowest P5 margin), or None without constraints.

        A pass/fail rule without a margin (``geometry``) ranks after every constraint with one at the same yield:
        at equal yield it says nothing about how close a sample came, so it is never the weakest by default."""
        table = self.yield_frame()
        table = table[~table["constraint"].isin(["all", "verification"])]
        if table.empty:
            return None
        q = self.quantile_frame().set_index("statistic")
        p5 = [
            float(q.loc["P5", f"margin_{c}_pct"]) if f"margin_{c}_pct" in q else math.inf for c in table["constraint"]
        ]
        table = table.assign(p5=p5)
        return str(table.sort_values(["yield_pct", "p5"], kind="stable").iloc[0]["constraint"])

    def plot_histograms(self, path: str | Path) -> Path:
        """``robust_hist.png``: each constraint's margin over the samples against its limit (0 %), yield titled."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.ticker import MaxNLocator

        frame = self.to_frame()
        frame = frame[frame["status"] != "error"]
        yields = self.yield_frame().set_index("constraint")
        names = [c for c in self.constraints() if f"margin_{c}_pct" in frame]
        cols = 4
        rows = max(1, math.ceil(len(names) / cols))
        # a fixed grid (constrained_layout costs seconds on 20 axes)
        fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.4 * rows + 0.6), squeeze=False)
        fig.subplots_adjust(left=0.05, right=0.98, bottom=0.08, top=1.0 - 0.7 / (2.4 * rows + 0.6), hspace=0.65,
                            wspace=0.3)  # fmt: skip
        for ax, name in zip(axes.flat, names, strict=False):
            x = frame[f"margin_{name}_pct"].to_numpy(dtype=float)
            x = x[np.isfinite(x)]
            varies = x.size > 1 and np.ptp(x) > 1e-9 * max(1.0, float(np.abs(x).max()))
            ax.hist(x, bins=40 if varies else 1, color="C0")  # a margin that does not vary: one bar
            title = f"{name}: yield {yields.loc[name, 'yield_pct']:.4g} %"
            if x.size:
                span = max(float(np.ptp(x)), 1e-3 * max(1.0, float(np.abs(x).max())))
                if x.min() - 2.0 * span <= 0.0 <= x.max() + 2.0 * span:
                    ax.axvline(0.0, color="C3", lw=1.2, label="limit")
                else:  # the limit far from the spread would squeeze the histogram to a line
                    ax.set_xlim(x.min() - 0.1 * span, x.max() + 0.1 * span)
                    title += ", limit off scale"
            ax.set_title(title, fontsize=8)
            ax.xaxis.set_major_locator(MaxNLocator(5))
            ax.ticklabel_format(axis="x", useOffset=False)
            ax.set_xlabel("margin [% of limit]", fontsize=7)
            ax.tick_params(labelsize=6)
        for ax in list(axes.flat)[len(names) :]:
            ax.axis("off")
        overall = yields.loc["all"]
        fig.suptitle(f"{self.plan.name}: {len(self.rows)} samples ({self.plan.method}), overall yield "
                     f"{overall['yield_pct']:.4g} % [{overall['ci_low_pct']:.4g}, {overall['ci_high_pct']:.4g}]; "
                     "red line: the limit (margin 0)", fontsize=9)  # fmt: skip
        fig.savefig(path, dpi=100)
        plt.close(fig)
        return Path(path)

    def plot_tornado(self, path: str | Path, sensitivity: pd.DataFrame | None = None) -> Path:
        """``tornado.png``: the sensitivity indices of the weakest constraint's margin per input, largest on top."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        table = self.sensitivity_frame() if sensitivity is None else sensitivity
        weakest = self.weakest()
        output = f"margin_{weakest}_pct" if weakest else None
        part = table[table["output"] == output] if output is not None and not table.empty else table.iloc[0:0]
        if part.empty and not table.empty:  # the weakest margin does not vary: the most sensitive output instead
            output = str(table.loc[table["S1"].abs().idxmax(), "output"])
            part = table[table["output"] == output]
        sobol = self.plan.method == "sobol"
        key, label = ("ST", "total order ST") if sobol else ("S1", "first order S1 (RBD-FAST)")
        fig, ax = plt.subplots(figsize=(7, 0.45 * max(len(part), 1) + 1.6), constrained_layout=True)
        if not part.empty:
            part = part.sort_values(key, kind="stable")
            y = np.arange(len(part))
            ax.barh(y + 0.2, part[key], 0.4, xerr=part[f"{key}_conf"], color="C0", label=label)
            if sobol:
                ax.barh(y - 0.2, part["S1"], 0.4, xerr=part["S1_conf"], color="C1", label="first order S1")
            ax.set_yticks(y, part["input"], fontsize=8)
            ax.legend(fontsize=7)
        ax.set(xlabel="sensitivity index [-] (95 % bootstrap bars)",
               title=f"{self.plan.name}: what drives {output or 'no output (nothing varies)'}")  # fmt: skip
        ax.title.set_fontsize(9)
        ax.grid(alpha=0.3, axis="x")
        fig.savefig(path, dpi=100)
        plt.close(fig)
        return Path(path)

    def headline(self) -> dict[str, Any]:
        """Samples, statuses and the overall yield with its interval, for the terminal."""
        overall = self.yield_frame().iloc[0]
        return {
            "samples": len(self.rows),
            "method": self.plan.method,
            "seed": self.plan.seed,
            **{k: self.counts.get(k, 0) for k in ("ok", "infeasible", "error")},
            "resumed": self.skipped,
            "yield_pct": float(overall["yield_pct"]),
            "ci_low_pct": float(overall["ci_low_pct"]),
            "ci_high_pct": float(overall["ci_high_pct"]),
            "weakest": self.weakest() or "",
        }


def rbd_fast_reach(n: int) -> str | None:
    """What RBD-FAST can give from ``n`` samples, in one clause; None when it gives indices and confidences.

    Examples
    --------
    >>> rbd_fast_reach(44) is None
    True
    >>> print(rbd_fast_reach(40))
    RBD-FAST with 10 harmonics gives S1 from 22 samples, its bootstrap confidence from 44 (it draws half the samples)
    """
    if n >= RBD_MIN_CONFIDENCE_SAMPLES:
        return None
    return (f"RBD-FAST with {RBD_HARMONICS} harmonics gives S1 from {RBD_MIN_SAMPLES} samples, its bootstrap "
            f"confidence from {RBD_MIN_CONFIDENCE_SAMPLES} (it draws half the samples)")  # fmt: skip


def _rbd_fast(X: np.ndarray, y: np.ndarray, seed: int) -> tuple[list[float], list[float]]:
    """RBD-FAST first-order indices of every input column and their bootstrap half-widths (NaN below
    :data:`RBD_MIN_CONFIDENCE_SAMPLES`), by SALib's own steps in the order ``rbd_fast.analyze`` takes them."""
    from SALib.analyze import rbd_fast
    from SALib.util import handle_seed

    rng = handle_seed(seed)
    n = y.size
    s1, conf = [], []
    for i in range(X.shape[1]):
        index = rbd_fast.compute_first_order(rbd_fast.permute_outputs(X[:, i], y), RBD_HARMONICS)
        s1.append(float(rbd_fast.unskew_S1(index, RBD_HARMONICS, n)))
        if n >= RBD_MIN_CONFIDENCE_SAMPLES:
            conf.append(float(rbd_fast.bootstrap(X[:, i], y, RBD_HARMONICS, RESAMPLES, CONFIDENCE, rng)))
        else:
            conf.append(math.nan)
    return s1, conf


def write_robust(result: RobustResult, folder: str | Path, plots: bool = True) -> list[str]:
    """``robust.csv``, ``yield.csv``, ``quantiles.csv``, ``robust_sensitivity.csv`` and the plots; the names.

    The sensitivity table is ``robust_sensitivity.csv``: ``sensitivity.csv`` is ``vdesign design``'s (each file
    name belongs to one command, :data:`vdesign.io.OUTPUT_FILES`)."""
    from vdesign.io import write_csv

    folder = Path(folder)
    sensitivity = result.sensitivity_frame()
    tables: Sequence[tuple[str, Any]] = (
        ("robust.csv", result.to_frame()),
        ("yield.csv", result.yield_frame()),
        ("quantiles.csv", result.quantile_frame()),
        ("robust_sensitivity.csv", sensitivity),
    )
    for name, frame in tables:
        write_csv(frame, folder / name)
    names = [name for name, _ in tables]
    if plots:
        result.plot_histograms(folder / "robust_hist.png")
        result.plot_tornado(folder / "tornado.png", sensitivity)
        names += ["robust_hist.png", "tornado.png"]
    return names
