"""Solve the sizing problem: one CasADi SX + IPOPT solver for every vane count, enumerated; binding constraints.

The vane count ``N`` is a parameter of the NLP (with the objective scale, the flow ripple's per-count grid and
the requirement values, :data:`VALUE_FIELDS`): one IPOPT solver is built per problem structure, from the
constraint registry of :mod:`vdesign.sizing.problem`, and re-solved for every ``N`` in ``[design]
vane_counts`` and every sweep point in the process. Each count is started from the geometric-programming
warm start (:mod:`vdesign.sizing.warmstart`) plus a few deterministic points in the box. A solution is
accepted only when IPOPT returns ``Solve_Succeeded`` *and* every constraint, re-evaluated on floats through
the numpy path of the same functions, holds within ``[design] tolerance`` (normalised). The best accepted row
over ``N`` is the design. The integer is handled exactly by enumeration (bonmin's outer approximation returned
a suboptimal integer on a toy of this problem). In a sweep, a count is solved once from the
nearest solved point's solution and the multistart runs only where the reduced-start rule of
:class:`NeighbourStarts` does not certify that run. No count is skipped by a bound: the GP is
not a relaxation of the NLP (its housing mass is the whole block, the cavity not subtracted; its natural
frequency counts the whole bore as pump volume; so its optimum can lie above the NLP's), and a certified
bound of a nonconvex count costs more than solving it. ``run_design(per_count=True)`` builds one solver per
count with ``N`` a constant, as before the shared NLP: the reference of the tests and
``benchmarks/bench_design.py``.

Sensitivities come from the multipliers at the optimum, scaled back to engineering units: for a binding
constraint, the objective change per unit of its limit (``lam * f_ref / limit``); for a requirement
parameter (pressure, bandwidth, frequency, amplitude, clearances), the derivative of the Lagrangian with
respect to it (exact first-order parametric sensitivity); for a variable at its bound, ``lam_x``.

Examples
--------
>>> from vdesign.study import parse_study
>>> rig = {"fluid": {"preset": "water"}, "cylinder": {"bore": "19.05 mm", "stroke": "101.6 mm"},
...        "load": {"mass": "10 kg", "viscous": "400 N*s/m"}, "pump": {"speed": "1750 rpm"},
...        "stator": {"bandwidth": "7 Hz"}}  # the thesis rig: Table I speed, Table II load, chapter II
>>> duty = {"amplitude": "5 mm", "frequency": "5 Hz", "max_pressure": "10 bar", "stator_force_limit": "150 N",
...         "stator_moving_mass": "50 g", "shaft_radius": "6 mm"}  # as studies/prototype_design.toml
>>> study = parse_study(rig | {"requirements": duty, "design": {"vane_counts": [5, 6], "starts": 1}})
>>> result = run_design(study)
>>> result.best.vane_count in (5, 6) and result.best.accepted
True
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign.display import Displayed
from vdesign.errors import VdesignError
from vdesign.sizing.problem import (
    RIPPLE_SAMPLES,
    VARIABLES,
    Constraint,
    DesignPoint,
    Objective,
    Params,
    charge_used,
    constraint_registry,
    objective_for,
    ripple_grid,
    ripple_slots,
)
from vdesign.sizing.requirements import PARAMETERS, Requirements, requirements_from_study
from vdesign.sizing.warmstart import bounds_mm, box_starts, geometric_start

if TYPE_CHECKING:
    import pandas as pd

    from vdesign.study import DesignSection, Study

__all__ = [
    "InfeasibleRequirement",
    "Sensitivity",
    "DesignRow",
    "DesignResult",
    "VaneCountSolver",
    "NeighbourStarts",
    "SolvedCount",
    "run_design",
    "evaluate_point",
    "IPOPT_OPTIONS",
]

#: IPOPT options of every solve (silenced; exact Hessian; MUMPS).
IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "print_time": False,
    "ipopt.sb": "yes",
    "ipopt.max_iter": 300,
    "ipopt.tol": 1e-9,
    "ipopt.constr_viol_tol": 1e-9,
}

#: IPOPT options of a single start from a neighbouring sweep point's solution (:class:`NeighbourStarts`):
#: the same tolerances and iteration limit as :data:`IPOPT_OPTIONS` (what is accepted does not change), but the
#: primal point *and* its multipliers are taken as given (``warm_start_init_point``) and the barrier starts
#: near zero, since the start is already close to a KKT point; the bound pushes keep the start where it is
#: instead of moving it 1 % into the interior (IPOPT's defaults, made for a cold start). Measured on the
#: prototype's 20 x 10 frequency x amplitude grid: 5.4 iterations a warm solve (7.3 with ``mu_init`` 1e-6,
#: 9.8 with 1e-4; 16 from the GP start under :data:`IPOPT_OPTIONS`), the same rows certified.
WARM_OPTIONS: dict[str, Any] = IPOPT_OPTIONS | {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.mu_init": 1e-9,
    "ipopt.warm_start_bound_push": 1e-10,
    "ipopt.warm_start_bound_frac": 1e-10,
    "ipopt.warm_start_slack_bound_push": 1e-10,
    "ipopt.warm_start_slack_bound_frac": 1e-10,
    "ipopt.warm_start_mult_bound_push": 1e-10,
}

#: Every normalised constraint is solved to ``<= -BACKOFF`` (one part per million of its limit), so that a
#: solution written with 9 significant digits still passes the strict geometry checks of the pump model.
BACKOFF = 1e-6

#: A constraint is reported as binding when its normalised margin is below this (0.01 %).
BINDING_TOL = 1e-4


class InfeasibleRequirement(VdesignError):
    """No geometry in the box meets the requirement; the message names the most violated constraint."""


@dataclass(frozen=True)
class Sensitivity:
    """Objective change per unit of a limit, parameter or bound at the optimum.

    Attributes
    ----------
    name : str
        What changes (``"max_pressure"``, ``"constraint natural_frequency"``, ``"bound vane_width lower"``).
    value : float
        Objective units per ``per`` unit.
    unit : str
        ``"<objective unit>/<per unit>"``, e.g. ``"g/bar"``.
    kind : str
        ``parameter``, ``constraint`` or ``bound``.
    """

    name: str
    value: float
    unit: str
    kind: str


@dataclass(frozen=True)
class DesignRow:
    """The outcome for one vane count."""

    vane_count: int
    point: DesignPoint | None
    objective: float
    status: str
    solver_status: str
    accepted: bool
    start: str
    iterations: int
    solve_time: float
    values: dict[str, float] = field(default_factory=dict)
    limits: dict[str, float] = field(default_factory=dict)
    margins: dict[str, float] = field(default_factory=dict)
    binding: tuple[str, ...] = ()
    sensitivities: tuple[Sensitivity, ...] = ()
    mass: float = math.nan
    envelope: float = math.nan
    input_energy: float = math.nan


@dataclass(frozen=True, repr=False)
class DesignResult(Displayed):
    """A row per vane count, the best one, and how long it took.

    Attributes
    ----------
    rows : tuple of DesignRow
        In vane-count order.
    best : DesignRow
        The accepted row with the lowest objective.
    objective : Objective
        What was minimised.
    requirements : Requirements
        The resolved requirement.
    constraints : tuple of Constraint
        The registry used.
    solve_times : tuple of float
        Wall time of every IPOPT call [s].
    build_time, wall_time : float
        Solver construction and total time [s].
    """

    rows: tuple[DesignRow, ...]
    best: DesignRow
    objective: Objective
    requirements: Requirements
    constraints: tuple[Constraint, ...]
    solve_times: tuple[float, ...]
    build_time: float
    wall_time: float

    #: What the enumerated count counts (the plot's axis; a piston design's result says "piston count").
    count_name = "vane count"
    #: The pump sized (``[design] pump``).
    pump = "vane"

    def to_frame(self) -> pd.DataFrame:
        """One row per vane count: geometry [mm], objective, status, binding constraints, every margin [%]."""
        import pandas as pd

        records = []
        for row in self.rows:
            rec: dict[str, Any] = {"vane_count": row.vane_count}
            z = row.point.to_mm() if row.point is not None else np.full(len(VARIABLES), math.nan)
            for (_, column), value in zip(VARIABLES, z, strict=True):
                rec[column] = float(value)
            rec.update(outcome_columns(self, row, _charge_bar(self.requirements, row.point)))
            records.append(rec)
        return pd.DataFrame.from_records(records)

    @property
    def objective_column(self) -> str:
        """The objective's column in ``design.csv``: ``objective_g``, ``objective_cm3`` or ``objective_J``."""
        return "objective_" + self.objective.column.rsplit("_", 1)[1]

    @property
    def charge_pressure(self) -> float:
        """Charge pressure of the best design's circuit [Pa]: the study's, or the least the duty needs."""
        assert self.best.point is not None
        return float(charge_used(self.requirements, self.best.point, Params.of(self.requirements)))

    @property
    def solver_options(self) -> dict[str, Any]:
        """The IPOPT options every solve used (for the run manifest)."""
        return dict(IPOPT_OPTIONS)

    def _display_items(self) -> dict[str, Any]:
        return self.headline()  # the numbers the CLI prints: repr stays one line, not the arrays and tables

    def headline(self) -> dict[str, Any]:
        """The best design's few numbers for the terminal."""
        best = self.best
        assert best.point is not None
        head: dict[str, Any] = {"vane_count": best.vane_count}
        for (_, column), value in zip(VARIABLES, best.point.to_mm(), strict=True):
            head[column] = float(value)
        head["objective"] = self.objective.name
        head[self.objective_column] = best.objective
        head["mass_kg"] = best.mass
        head["binding"] = ", ".join(best.binding) or "none"
        head["accepted vane counts"] = sum(r.accepted for r in self.rows)
        head["wall_time_s"] = self.wall_time
        return head

    def plot(self, path: str | Path, name: str = "") -> Path:
        """``design.png``: objective per vane count (accepted rows) and the best design's constraint margins;
        ``name`` (the study) titles it."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
        accepted = [r for r in self.rows if r.accepted]
        ax.plot([r.vane_count for r in accepted], [r.objective for r in accepted], "o-", label="accepted")
        rejected = [r for r in self.rows if not r.accepted]
        if rejected:
            ax.plot([r.vane_count for r in rejected], [0 * r.vane_count for r in rejected], "x", color="C3",
                    label="no accepted solution")  # fmt: skip
        ax.plot([self.best.vane_count], [self.best.objective], "*", ms=14, color="C2", label="best")
        ax.set(xlabel=f"{self.count_name} N", ylabel=f"{self.objective.name} [{self.objective.unit}]",
               title=f"{name + ': ' if name else ''}objective per {self.count_name}")  # fmt: skip
        ax.grid(alpha=0.3)
        ax.legend()
        names = [c.name for c in self.constraints]
        margins = [self.best.margins.get(n, float("nan")) * 100.0 for n in names]
        colors = ["C3" if n in self.best.binding else "C0" for n in names]
        ax2.barh(names, margins, color=colors)
        # binding constraints sit at zero margin, where a bar has no length: mark them
        binding = [(n, m) for n, m in zip(names, margins, strict=True) if n in self.best.binding]
        if binding:
            ax2.plot([m for _, m in binding], [n for n, _ in binding], "o", color="C3", label="binding")
            ax2.legend(loc="lower right")
        ax2.set_xscale("symlog", linthresh=1.0)
        ax2.set(xlabel="margin [% of limit] (binding in red)", title=f"constraints of the best design, N = "
                f"{self.best.vane_count}")  # fmt: skip
        ax2.grid(alpha=0.3, axis="x")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return Path(path)

    def sensitivity_frame(self) -> pd.DataFrame:
        """The best row's sensitivities: ``name``, ``kind``, ``value``, ``unit``."""
        import pandas as pd

        return pd.DataFrame(
            [{"name": s.name, "kind": s.kind, "value": s.value, "unit": s.unit} for s in self.best.sensitivities],
            columns=["name", "kind", "value", "unit"],
        )

    def constraint_frame(self) -> pd.DataFrame:
        """The best row's constraints (``check.csv``'s columns, :meth:`CheckResult.to_frame`)."""
        from vdesign.sizing.check import constraint_table

        assert self.best.point is not None
        return constraint_table(
            self.constraints, self.best.point, Params.of(self.requirements), self.best.vane_count
        ).to_frame()


def _known(value: Any, point: Any, params: Any, N: Any) -> Any:
    """An expression whose value is already known (:func:`evaluate_point`)."""
    return value


def evaluate_point(
    constraints: tuple[Constraint, ...], point: DesignPoint, params: Params, N: int
) -> tuple[dict[str, float], dict[str, float], dict[str, float]]:
    """Values and limits (display units) and normalised margins (``-g_norm``, >= 0 when met) on floats."""
    import dataclasses

    values, limits, margins = {}, {}, {}
    for c in constraints:
        value, limit = c.value(point, params, N), c.limit_value(point, params, N)
        values[c.name] = float(value) * c.factor
        limits[c.name] = float(limit) * c.factor
        # the constraint's own normalisation of the value and limit just computed (each evaluated once)
        known = dataclasses.replace(c, expr_fn=functools.partial(_known, value), limit=limit)
        margins[c.name] = -float(known.normalized(point, params, N))
    return values, limits, margins


#: Float fields of :class:`vdesign.sizing.requirements.Requirements` that the shared NLP takes as parameters
#: besides :data:`vdesign.sizing.requirements.PARAMETERS` (an optional one only when it is set), so that a sweep
#: over the cylinder, load, fluid, speed or limits re-solves one solver. Bounds (bore range, ``[design]``
#: box) are IPOPT's ``lbx``/``ubx``; the construction and loss parameters stay part of the structure.
VALUE_FIELDS: tuple[str, ...] = (
    "rod",
    "stroke",
    "dead_volume",
    "mass",
    "viscous",
    "coulomb",
    "spring",
    "speed",
    "min_volumetric_efficiency",
    "natural_frequency_ratio",
    "bulk_modulus",
    "viscosity",
    "stator_force_limit",
    "stator_bandwidth",
    "stator_moving_mass",
    "stator_friction",
    "min_rotor_gap",
    "shaft_radius",
    "min_hub_wall",
    "slot_depth_ratio",
    "max_slot_fraction",
    "port_volume",
    "vane_stress_limit",
    "ring_stress_limit",
    "ripple_limit",
    "tip_speed_limit",
    "flow_margin",
    "stator_damping",
    "stator_rate_limit",
)


@dataclass
class _BuiltNLP:
    """The CasADi functions of one problem structure (shared by every solve with that structure).

    ``fields`` are the requirement values the parameter vector carries after :data:`PARAMETERS`; ``slots``
    is the ripple grid's width when the vane count is a parameter, or None for an NLP built for one count
    (the per-count reference, whose parameter vector is :data:`PARAMETERS` alone).
    """

    solver: Any
    dL_dp: Any
    g: Any
    z: Any
    p: Any
    active: tuple[int, ...]
    fixed: tuple[int, ...]
    fields: tuple[str, ...] = ()
    slots: int | None = None
    phase1: Any = None
    f: Any = None
    warm: Any = None
    key: str = ""

    def warm_solver(self) -> Any:
        """The same NLP under :data:`WARM_OPTIONS` (built on first use, then kept with the structure)."""
        if self.warm is None:
            import casadi as ca

            nlp = {"x": self.z, "p": self.p, "f": self.f, "g": self.g}
            self.warm = ca.nlpsol("design_warm", "ipopt", nlp, WARM_OPTIONS)
        return self.warm

    def vector(self, req: Requirements, N: int, f_ref: float, p_req: np.ndarray) -> np.ndarray:
        """The NLP's parameter values for vane count ``N`` and objective scale ``f_ref``."""
        if self.slots is None:
            return np.asarray(p_req, dtype=float)
        lead, weight = ripple_grid(N, self.slots)
        values = [float(getattr(req, name)) for name in self.fields]
        return np.concatenate([p_req, values, [float(N), f_ref], lead.ravel(), weight.ravel()])


_NLP_CACHE: dict[str, _BuiltNLP] = {}
_NLP_CACHE_SIZE = 64


def _cached(key: str, build: Any) -> _BuiltNLP:
    built = _NLP_CACHE.get(key)
    if built is None:
        built = build()
        built.key = key
        if len(_NLP_CACHE) >= _NLP_CACHE_SIZE:
            _NLP_CACHE.pop(next(iter(_NLP_CACHE)))
        _NLP_CACHE[key] = built
    return built


def _symbolic_values(req: Requirements, design: Any) -> tuple[str, ...]:
    """The :data:`VALUE_FIELDS` the NLP keeps symbolic; none when the duty cycle is integrated in the problem.

    The input-energy objective and constraint integrate the duty cycle with the requirement's numbers
    (:func:`vdesign.sizing.problem.cycle_input_energy`): then every requirement value is structural.
    """
    if design.objective == "input_energy" or req.max_input_energy is not None or req.motors:
        return ()  # req.motors: the motor constraints integrate the duty too (vdesign.sizing.drive)
    return tuple(name for name in VALUE_FIELDS if getattr(req, name) is not None)


def _structure_key(req: Requirements, design: Any, fields: tuple[str, ...], extra: Any) -> str:
    """What the symbolic graph depends on: the requirement less its parameter values, the objective, ``extra``.

    A reused solver is therefore the same function a fresh build would give (same results bit for bit).
    """
    import dataclasses

    names = {f.name for f in dataclasses.fields(req)}
    zeroed: dict[str, Any] = {name: 0.0 for name in fields}
    if design.objective != "input_energy" and req.max_input_energy is None and not req.motors:
        zeroed.update({name: 0.0 for name, _, _ in PARAMETERS if name in names})
        zeroed["clearances"] = None  # the three clearances are parameters; the dataclass holds them together
    zeroed["bore_bounds"] = None  # the bore enters as the bounds of its variable only
    structural = dataclasses.replace(req, **zeroed)
    return repr((design.objective, structural, extra))


def _assemble(
    name: str, z: Any, p: Any, p_req: Any, constraints: tuple[Constraint, ...], f: Any, point: Any, params: Any, N: Any
) -> tuple[Any, Any, Any, tuple[int, ...], tuple[int, ...]]:
    import casadi as ca

    rows, active, fixed = [], [], []
    for i, c in enumerate(constraints):
        g = c.normalized(point, params, N)
        if ca.depends_on(g, z):
            rows.append(g)
            active.append(i)
        else:
            fixed.append(i)
    g = ca.vertcat(*rows)
    solver = ca.nlpsol(name, "ipopt", {"x": z, "p": p, "f": f, "g": g}, IPOPT_OPTIONS)
    lam = ca.SX.sym("lam", g.shape[0])
    dL_dp = ca.Function("dL_dp", [z, p, lam], [ca.gradient(f + ca.dot(lam, g), p_req)])
    return solver, dL_dp, g, tuple(active), tuple(fixed)


def _build_nlp(req: Requirements, design: Any) -> _BuiltNLP:
    """Build (or reuse) the NLP of every vane count: ``N``, the objective scale and the ripple grid are parameters.

    Building costs tens of milliseconds, a solve a few: the solver is built once per problem structure (see
    :func:`_structure_key`) and reused across vane counts and sweep points. The parameter vector is
    ``[PARAMETERS, VALUE_FIELDS kept symbolic, N, f_ref, ripple lead angles, ripple weights]``.
    """
    import dataclasses

    import casadi as ca

    fields = _symbolic_values(req, design)
    slots = ripple_slots(range(2, design.vane_counts[1] + 1))

    def build() -> _BuiltNLP:
        z = ca.SX.sym("z", len(VARIABLES))
        p_req = ca.SX.sym("p", len(PARAMETERS))
        values = ca.SX.sym("q", len(fields))
        n_sym, f_ref = ca.SX.sym("N"), ca.SX.sym("f_ref")
        lead, weight = ca.SX.sym("lead", RIPPLE_SAMPLES * slots), ca.SX.sym("weight", RIPPLE_SAMPLES * slots)
        symbols: dict[str, Any] = {name: values[i] for i, name in enumerate(fields)}
        sreq = dataclasses.replace(req, **symbols)
        point, params = DesignPoint.from_mm(z), Params.from_vector(p_req, ripple=(lead, weight))
        objective = objective_for(design.objective, sreq)
        f = objective.fn(point, params, n_sym) / f_ref
        p = ca.vertcat(p_req, values, n_sym, f_ref, lead, weight)
        solver, dL_dp, g, active, fixed = _assemble(
            "design", z, p, p_req, constraint_registry(sreq), f, point, params, n_sym
        )
        return _BuiltNLP(solver, dL_dp, g, z, p, active, fixed, fields, slots, f=f)

    return _cached(_structure_key(req, design, fields, ("shared", slots)), build)


def _build_count_nlp(req: Requirements, design: Any, N: int, f_ref: float) -> _BuiltNLP:
    """The NLP of one vane count with ``N`` and ``f_ref`` as constants: the build before the shared NLP.

    Kept as the reference the shared NLP is tested and benchmarked against (same registry, same options).
    """
    import casadi as ca

    def build() -> _BuiltNLP:
        constraints = constraint_registry(req)
        objective = objective_for(design.objective, req)
        z = ca.SX.sym("z", len(VARIABLES))
        p = ca.SX.sym("p", len(PARAMETERS))
        point, params = DesignPoint.from_mm(z), Params.from_vector(p)
        f = objective.fn(point, params, N) / f_ref
        solver, dL_dp, g, active, fixed = _assemble(f"design_N{N}", z, p, p, constraints, f, point, params, N)
        return _BuiltNLP(solver, dL_dp, g, z, p, active, fixed, f=f)

    return _cached(_structure_key(req, design, (), ("count", N, float(f_ref).hex())), build)


class VaneCountSolver:
    """The NLP for one vane count: the shared solver with this count's parameters, re-solved from several starts.

    Parameters
    ----------
    req : Requirements
        The requirement.
    design : DesignSection
        Bounds, objective, tolerance.
    N : int
        Vane count [-].
    per_count : bool, optional
        Build an NLP for this count alone with ``N`` as a constant (the reference of the shared NLP).
    backoff : dict of float, optional
        Normalised back-off per constraint name (:mod:`vdesign.sizing.robust`): the constraint is solved to
        ``g_norm <= -BACKOFF - b`` and accepted with a nominal margin of at least ``b`` (less the tolerance).
    """

    def __init__(
        self,
        req: Requirements,
        design: DesignSection,
        N: int,
        per_count: bool = False,
        backoff: dict[str, float] | None = None,
    ) -> None:
        self.req, self.design, self.N = req, design, N
        self.backoff = dict(backoff or {})
        self.constraints = constraint_registry(req)
        self.objective = objective_for(design.objective, req)
        self.lo, self.hi = bounds_mm(req, design)
        p0 = np.array(req.parameter_values())
        # objective scale: its value at the box centre (numbers), so IPOPT sees f of order one
        centre = DesignPoint.from_mm(0.5 * (self.lo + self.hi))
        self.f_ref = abs(float(self.objective.fn(centre, Params.of(req), N))) or 1.0
        built = _build_count_nlp(req, design, N, self.f_ref) if per_count else _build_nlp(req, design)
        self.solver, self.dL_dp, self.g, self._z, self._p = built.solver, built.dL_dp, built.g, built.z, built.p
        self.active = [self.constraints[i] for i in built.active]
        self.fixed = [self.constraints[i] for i in built.fixed]
        self.p0 = p0
        self.pv = built.vector(req, N, self.f_ref, p0)
        self._built = built
        self._ubg = -BACKOFF - np.array([self.backoff.get(c.name, 0.0) for c in self.active])
        # a neighbour's solution serves the same NLP with the same back-offs (NeighbourStarts)
        self.structure = built.key + repr(sorted(self.backoff.items()))

    def solve(self, z0: np.ndarray, p: np.ndarray | None = None) -> dict[str, Any]:
        """One IPOPT run from ``z0`` [mm]: ``z``, ``f``, ``lam_g``, ``lam_x``, ``status``, ``iterations``, ``time``.

        ``p`` replaces the values of :data:`PARAMETERS` (SI) for this run.
        """
        pv = self.pv if p is None else self._built.vector(self.req, self.N, self.f_ref, p)
        t0 = time.perf_counter()
        sol = self.solver(x0=np.clip(z0, self.lo, self.hi), p=pv, lbx=self.lo, ubx=self.hi, lbg=-np.inf, ubg=self._ubg)
        elapsed = time.perf_counter() - t0
        return _ipopt_outcome(sol, self.solver.stats(), elapsed)

    def solve_warm(self, start: SolvedCount) -> dict[str, Any]:
        """One IPOPT run under :data:`WARM_OPTIONS` from a neighbour's solution and multipliers (as :meth:`solve`)."""
        warm = self._built.warm_solver()
        t0 = time.perf_counter()
        sol = warm(x0=np.clip(start.z, self.lo, self.hi), lam_g0=start.lam_g, lam_x0=start.lam_x, p=self.pv,
                   lbx=self.lo, ubx=self.hi, lbg=-np.inf, ubg=self._ubg)  # fmt: skip
        elapsed = time.perf_counter() - t0
        return _ipopt_outcome(sol, warm.stats(), elapsed)

    def fixed_violations(self) -> list[tuple[float, Constraint]]:
        """Constraints that do not depend on the geometry and are violated (normalised violation, constraint)."""
        centre = DesignPoint.from_mm(0.5 * (self.lo + self.hi))
        params = Params.of(self.req)
        out = []
        for c in self.fixed:
            viol = float(c.normalized(centre, params, self.N))
            if viol > self.design.tolerance:
                out.append((viol, c))
        return out

    def least_violation(self, z0: np.ndarray) -> tuple[np.ndarray, float]:
        """Phase 1: minimise the worst normalised violation ``s`` subject to ``g(z) <= s``; returns ``(z, s)``."""
        import casadi as ca

        if self._built.phase1 is None:
            s = ca.SX.sym("s")
            nlp = {"x": ca.vertcat(self._z, s), "p": self._p, "f": s, "g": self.g - s}
            self._built.phase1 = ca.nlpsol("phase1", "ipopt", nlp, IPOPT_OPTIONS)
        phase1 = self._built.phase1
        zc = np.clip(z0, self.lo, self.hi)
        point = DesignPoint.from_mm(zc)
        s0 = max(float(c.normalized(point, Params.of(self.req), self.N)) for c in self.active)
        sol = phase1(
            x0=np.append(zc, s0),
            p=self.pv,
            lbx=np.append(self.lo, -10.0),
            ubx=np.append(self.hi, np.inf),
            lbg=-np.inf,
            ubg=0.0,
        )
        x = np.asarray(sol["x"]).ravel()
        return np.clip(x[:-1], self.lo, self.hi), float(x[-1])

    def accept(self, z: np.ndarray) -> tuple[bool, dict[str, float], dict[str, float], dict[str, float]]:
        """Re-check a solution on floats (numpy path): inside the bounds and every constraint within tolerance."""
        tol = self.design.tolerance
        span = self.hi - self.lo
        inside = bool(np.all(z >= self.lo - tol * (1.0 + span)) and np.all(z <= self.hi + tol * (1.0 + span)))
        point = DesignPoint.from_mm(z)
        values, limits, margins = evaluate_point(self.constraints, point, Params.of(self.req), self.N)
        ok = inside and all(m >= self.backoff.get(name, 0.0) - tol for name, m in margins.items())
        return ok, values, limits, margins

    def sensitivities(self, run: dict[str, Any], margins: dict[str, float]) -> tuple[Sensitivity, ...]:
        """Binding-constraint, parameter and bound sensitivities in display units."""
        obj = self.objective
        point = DesignPoint.from_mm(run["z"])
        params = Params.of(self.req)
        out = []
        for c, lam in zip(self.active, run["lam_g"], strict=True):
            if margins[c.name] > BINDING_TOL and abs(lam) < 1e-9:
                continue
            if abs(lam) < 1e-9:
                continue
            limit = float(c.limit_value(point, params, self.N))
            sign = 1.0 if c.sense == ">=" else -1.0
            value = sign * lam * self.f_ref / limit * obj.factor / c.factor
            out.append(Sensitivity(f"constraint {c.name}", float(value), f"{obj.unit}/{c.unit}", "constraint"))
        grad = np.asarray(self.dL_dp(run["z"], self.pv, run["lam_g"])).ravel()
        for (name, unit, factor), dval in zip(PARAMETERS, grad, strict=True):
            out.append(
                Sensitivity(name, float(dval * self.f_ref * obj.factor / factor), f"{obj.unit}/{unit}", "parameter")
            )
        span = self.hi - self.lo
        for i, ((name, _), lam) in enumerate(zip(VARIABLES, run["lam_x"], strict=True)):
            if abs(lam) < 1e-9 or span[i] <= 0.0:
                continue
            side = "upper" if lam > 0 else "lower"
            out.append(
                Sensitivity(f"bound {name} {side}", float(-lam * self.f_ref * obj.factor), f"{obj.unit}/mm", "bound")
            )
        return tuple(out)


def _binding(solver: VaneCountSolver, run: dict[str, Any], margins: dict[str, float]) -> tuple[str, ...]:
    names = [c.name for c in solver.constraints if margins[c.name] - solver.backoff.get(c.name, 0.0) <= BINDING_TOL]
    span = solver.hi - solver.lo
    for i, (name, _) in enumerate(VARIABLES):
        if span[i] <= 0.0:
            continue
        if run["z"][i] <= solver.lo[i] + BINDING_TOL * span[i]:
            names.append(f"{name}>=min")
        elif run["z"][i] >= solver.hi[i] - BINDING_TOL * span[i]:
            names.append(f"{name}<=max")
    return tuple(names)


def _metrics(req: Requirements, point: DesignPoint, N: int) -> tuple[float, float, float]:
    params = Params.of(req)
    return tuple(float(objective_for(k, req).fn(point, params, N)) for k in ("mass", "envelope", "input_energy"))  # type: ignore[return-value]


def _accepted_row(solver: VaneCountSolver, run: dict[str, Any], label: str, checks: tuple[Any, ...]) -> DesignRow:
    """The row of an accepted run (``checks``: the values, limits and margins of :meth:`VaneCountSolver.accept`)."""
    values, limits, margins = checks
    point = DesignPoint.from_mm(run["z"])
    N = solver.N
    mass, envelope, energy = _metrics(solver.req, point, N)
    return DesignRow(
        vane_count=N,
        point=point,
        objective=run["f"] * solver.f_ref * solver.objective.factor,
        status="optimal",
        solver_status=run["status"],
        accepted=True,
        start=label,
        iterations=run["iterations"],
        solve_time=run["time"],
        values=values,
        limits=limits,
        margins=margins,
        binding=_binding(solver, run, margins),
        sensitivities=solver.sensitivities(run, margins),
        mass=mass,
        envelope=envelope,
        input_energy=energy,
    )


def _solve_count(
    solver: VaneCountSolver,
    starts: list[tuple[str, np.ndarray]],
    times: list[float],
    known: dict[str, dict[str, Any]] | None = None,
) -> tuple[DesignRow, dict[str, Any] | None]:
    """The full multistart: every start, the best accepted run; the row and that run (None when none is).

    ``known`` holds runs already made from some of these starts (by label): the same solver from the same
    start gives the same run, so they are not made again.
    """
    best: tuple[dict[str, Any], str, tuple[Any, ...]] | None = None
    last: dict[str, Any] | None = None
    last_label = ""
    for label, z0 in starts:
        if known and label in known:
            run = known[label]
        else:
            run = solver.solve(z0)
            times.append(run["time"])
        last, last_label = run, label
        if run["status"] != "Solve_Succeeded":
            continue
        if best is not None and not run["f"] < best[0]["f"] - 1e-12:
            continue  # not better than the best accepted run: its re-check could not change the row
        ok, values, limits, margins = solver.accept(run["z"])
        if ok:
            best = (run, label, (values, limits, margins))
    N = solver.N
    if best is None:
        assert last is not None
        status = "infeasible" if last["status"] == "Infeasible_Problem_Detected" else "failed"
        row = DesignRow(N, None, math.nan, status, last["status"], False, last_label, last["iterations"], last["time"])
        return row, None
    run, label, checks = best
    return _accepted_row(solver, run, label, checks), run


@dataclass(frozen=True)
class SolvedCount:
    """One vane count's accepted solution at one requirement: a start for the next sweep point.

    Attributes
    ----------
    structure : str
        The NLP's structure key (:func:`_structure_key`): a start serves only the same NLP.
    N : int
        Vane count [-].
    p : numpy.ndarray
        The NLP's parameter vector at that requirement (SI, :meth:`_BuiltNLP.vector`).
    z, lam_g, lam_x : numpy.ndarray
        The solution [mm] and its constraint and bound multipliers.
    binding : tuple of str
        Its binding constraints and bounds (:func:`_binding`).
    """

    structure: str
    N: int
    p: np.ndarray
    z: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    binding: tuple[str, ...]


class NeighbourStarts:
    """Accepted solutions of the sweep points solved so far in one group, by structure and vane count.

    :func:`run_design` with ``neighbours`` solves a vane count **once**, from the solution (and multipliers) of
    the nearest solved point of the same NLP structure and count, under :data:`WARM_OPTIONS` (the tolerances
    of every solve). The *reduced-start rule* keeps the result when

    1. IPOPT returns ``Solve_Succeeded``, the numpy re-check accepts the solution
       (:meth:`VaneCountSolver.accept`, as for every solution), and its set of binding constraints and bounds
       equals the neighbour's (row ``start = nearest``); or else, when 1 fails only on the binding set,
    2. the multistart's first start (the GP point) is solved too, succeeds, is accepted, has the same binding
       set as the neighbour's branch and an objective within :data:`AGREE_RTOL` of it: the GP run is kept (row
       ``start = gp``, the very run the multistart makes first) and the box starts are not tried.

    Otherwise the count runs the full multistart, with the starts and the result it has without
    ``neighbours`` (a GP run already made is reused, not repeated).

    Tier 1 is a continuation argument, not a proof of global optimality: where the solution at the neighbour
    is a regular KKT point (independent active gradients, strict complementarity, second-order sufficiency),
    the local optimum moves smoothly with the requirement on the same active set (implicit function
    theorem), and the warm start lands on that branch while the active set does not change. Every chain is
    rooted in a full multistart (the first point of a group has no neighbour), so a tier-1 row continues the
    branch that won the multistart at its root. Tier 2 is two independent starts (the neighbour's branch and
    the convex GP start) reaching the same KKT point. Neither excludes a third local optimum the box starts
    alone would find: ``tests/test_sweep_speed.py`` checks the chosen designs against the full multistart on
    the shipped sweep studies, the reference rows of ``tests/data/designs_802b3e4.csv`` (written by the full
    multistart; no box start wins there) and a grid of requirements unlike the thesis rig.

    No vane count is skipped: that needs a true lower bound of the objective for a count, and none is
    available -- the GP warm start is not a relaxation (see the module notes), the objective is not monotone
    in ``N`` (thin-vane displacement, ripple and vane mass pull apart; the prototype's mass falls from N = 3
    to N = 6 and rises after), and a certified bound of a nonconvex count would cost more than its solve.

    Nearness is the sum over the parameter vector of ``|a - b| / (|a| + |b|)`` (relative, so SI entries of
    any size weigh alike); ties go to the point solved last. The neighbours of a point depend only on the
    points solved before it in its group, so a sweep gives the same rows on every executor.
    """

    def __init__(self) -> None:
        self._solved: list[SolvedCount] = []

    def __len__(self) -> int:
        return len(self._solved)

    def nearest(self, structure: str, N: int, p: np.ndarray) -> SolvedCount | None:
        """The solved count nearest to parameters ``p`` with this structure and ``N``, or None."""
        best, distance = None, math.inf
        for solved in self._solved:
            if solved.structure != structure or solved.N != N or solved.p.shape != p.shape:
                continue
            scale = np.abs(solved.p) + np.abs(p)
            d = float(np.sum(np.abs(solved.p - p) / np.where(scale > 0.0, scale, 1.0)))
            if d <= distance:
                best, distance = solved, d
        return best

    def add(self, solver: VaneCountSolver, run: dict[str, Any], binding: tuple[str, ...]) -> None:
        """Keep an accepted run of ``solver`` as a start for later points."""
        self._solved.append(
            SolvedCount(solver.structure, solver.N, solver.pv.copy(), run["z"], run["lam_g"], run["lam_x"], binding)
        )


#: Two runs "agree" (tier 2 of the reduced-start rule, :class:`NeighbourStarts`) when their objectives are this
#: close (relative) and their binding sets are equal: well above IPOPT's 1e-9 on the scaled problem, far below
#: any difference between two local optima of these problems (a few per mille and more, where they occur).
AGREE_RTOL = 1e-8


@dataclass(frozen=True)
class _Accepted:
    """A run that IPOPT solved and the numpy re-check accepted, with its checks and binding set."""

    run: dict[str, Any]
    checks: tuple[Any, ...]
    binding: tuple[str, ...]


def _accepted(solver: VaneCountSolver, run: dict[str, Any]) -> _Accepted | None:
    if run["status"] != "Solve_Succeeded":
        return None
    ok, values, limits, margins = solver.accept(run["z"])
    return _Accepted(run, (values, limits, margins), _binding(solver, run, margins)) if ok else None


def _solve_reduced(
    solver: VaneCountSolver, start: SolvedCount, gp: Callable[[], np.ndarray | None], times: list[float]
) -> tuple[tuple[DesignRow, dict[str, Any]] | None, dict[str, dict[str, Any]]]:
    """Tiers 1 and 2 of the reduced-start rule (:class:`NeighbourStarts`): the certified row and its run, or
    None; and the runs made (by start label) for the full multistart to reuse."""
    run = solver.solve_warm(start)
    times.append(run["time"])
    warm = _accepted(solver, run)
    if warm is None:
        return None, {}
    if warm.binding == start.binding:  # tier 1: the neighbour's branch, active set unchanged
        return (_accepted_row(solver, warm.run, "nearest", warm.checks), warm.run), {}
    z_gp = gp()
    if z_gp is None:
        return None, {}
    run = solver.solve(z_gp)  # tier 2: the multistart's first start, which must agree with the neighbour's branch
    times.append(run["time"])
    cold = _accepted(solver, run)
    if cold is None or cold.binding != warm.binding:
        return None, {"gp": run}
    if abs(cold.run["f"] - warm.run["f"]) > AGREE_RTOL * abs(cold.run["f"]):
        return None, {"gp": run}
    return (_accepted_row(solver, cold.run, "gp", cold.checks), cold.run), {}


def _infeasible_message(solvers: list[VaneCountSolver], starts: dict[int, list[tuple[str, np.ndarray]]]) -> str:
    """One line naming the most violated constraint at the least-violating geometry over all vane counts."""
    for solver in solvers:
        fixed = solver.fixed_violations()
        if fixed:
            viol, c = max(fixed, key=lambda item: item[0])
            return _describe(solver, c, DesignPoint.from_mm(0.5 * (solver.lo + solver.hi)), "for any geometry")
    best: tuple[float, VaneCountSolver, np.ndarray] | None = None
    for solver in solvers:
        z, s = solver.least_violation(starts[solver.N][0][1])
        if best is None or s < best[0]:
            best = (s, solver, z)
    assert best is not None
    _, solver, z = best
    point = DesignPoint.from_mm(z)
    params = Params.of(solver.req)
    worst = max(solver.constraints, key=lambda c: float(c.normalized(point, params, solver.N)))
    return _describe(solver, worst, point, f"at the least-violating geometry (N = {solver.N})")


def _describe(solver: VaneCountSolver, c: Constraint, point: DesignPoint, where: str) -> str:
    params = Params.of(solver.req)
    value = float(c.value(point, params, solver.N)) * c.factor
    limit = float(c.limit_value(point, params, solver.N)) * c.factor
    gap = abs(value - limit)
    relation = "below" if c.sense == ">=" else "above"
    cause = ""
    if c.name == "peak_pressure" and solver.req.circuit.charge_pressure is None:
        from vdesign.sizing.problem import charge_used

        charge = float(charge_used(solver.req, point, params))
        keeps = ", on pilot-operated checks one chamber loaded over the duty" if solver.req.single_rod else ""
        cause = (f"; the charge in it is the design's, {charge * 1e-5:.4g} bar absolute (the least that keeps the low "
                 f"side above vapour pressure{keeps}; [circuit] charge_pressure fixes it)")  # fmt: skip
    return (
        f"requirement infeasible: {c.name} is {value:.4g} {c.unit}, {gap:.3g} {c.unit} {relation} its limit "
        f"{limit:.4g} {c.unit} {where}{cause}"
    )


def run_design(
    study: Study,
    warm_start: np.ndarray | None = None,
    *,
    per_count: bool = False,
    backoff: dict[str, float] | None = None,
    neighbours: NeighbourStarts | None = None,
) -> DesignResult:
    """Size a vane pump (or, with ``[design] pump = "piston"``, a piston pump) for the study's ``[requirements]``.

    A piston design is :func:`vdesign.sizing.piston.run_piston_design` (it takes no ``neighbours``: every
    piston point runs its own starts); the rest of this docstring is the vane pump's.

    Parameters
    ----------
    study : Study
        A validated study; ``[design]`` defaults apply when absent.
    warm_start : numpy.ndarray, optional
        A geometry ``[R, r, W, L, x_max, bore]`` [mm] tried first for every vane count (the previous point of
        an epsilon-constraint schedule).
    per_count : bool, optional
        Build one NLP per vane count with ``N`` as a constant, the build before the shared NLP (the reference
        that tests and ``benchmarks/bench_design.py`` compare the shared NLP with).
    backoff : dict of float, optional
        Normalised back-off per constraint (:class:`VaneCountSolver`), from :mod:`vdesign.sizing.robust`.
    neighbours : NeighbourStarts, optional
        Solutions of nearby sweep points: each vane count is solved once from the nearest of them and keeps
        that solution when the reduced-start rule certifies it (:class:`NeighbourStarts`), else runs the
        full multistart. This point's accepted solutions are added for the points after it.

    Returns
    -------
    DesignResult
        A row per vane count and the best design.

    Raises
    ------
    InfeasibleRequirement
        When no vane count gives an accepted solution; the message names the most violated constraint,
        its value, limit and shortfall in its unit.
    """
    from vdesign.sizing.requirements import design_pump
    from vdesign.study import DesignSection

    if design_pump(study) == "piston":  # [design] pump = "piston": vdesign.sizing.piston sizes it
        from vdesign.sizing.piston import run_piston_design

        return run_piston_design(study, warm_start)
    t_start = time.perf_counter()
    req = requirements_from_study(study)
    design = study.design if study.design is not None else DesignSection()
    if design.speed is not None:
        from vdesign.study import StudyError

        raise StudyError('design.speed: the shaft speed is a design variable of the piston pump (pump = "piston"); '
                         "a vane design runs at the requirement's speed")  # fmt: skip
    counts = range(design.vane_counts[0], design.vane_counts[1] + 1)
    t0 = time.perf_counter()
    solvers = [VaneCountSolver(req, design, N, per_count, backoff) for N in counts]
    build_time = time.perf_counter() - t0
    box = box_starts(req, design, design.starts)
    starts: dict[int, list[tuple[str, np.ndarray]]] = {}
    rows: list[DesignRow] = []
    times: list[float] = []
    gps: dict[int, np.ndarray | None] = {}

    def gp_start(N: int) -> np.ndarray | None:
        """The convex warm start of count ``N`` (computed once, and only when a solve needs it)."""
        if N not in gps:
            gps[N] = geometric_start(req, N, design, design.objective)
        return gps[N]

    for solver in solvers:
        if solver.fixed_violations():
            break
        near = neighbours.nearest(solver.structure, solver.N, solver.pv) if neighbours is not None else None
        certified: tuple[DesignRow, dict[str, Any]] | None = None
        known: dict[str, dict[str, Any]] = {}
        if near is not None and warm_start is None:
            certified, known = _solve_reduced(solver, near, functools.partial(gp_start, solver.N), times)
        run: dict[str, Any] | None
        if certified is not None:
            row, run = certified
        else:  # the full multistart
            gp = gp_start(solver.N)
            labelled = ([("gp", gp)] if gp is not None else []) + [(f"box{i}", z) for i, z in enumerate(box)]
            if warm_start is not None:
                labelled.insert(0, ("warm", np.asarray(warm_start, dtype=float)))
            if not labelled:
                labelled = [("box0", box_starts(req, design, 1)[0])]  # box_starts(..., 1) always has one start
            starts[solver.N] = labelled
            row, run = _solve_count(solver, labelled, times, known)
        if neighbours is not None and run is not None:
            neighbours.add(solver, run, row.binding)
        rows.append(row)
    accepted = [row for row in rows if row.accepted]
    if not accepted:
        if not starts:
            starts = {s.N: [("box0", box_starts(req, design, 1)[0])] for s in solvers}
        # (a row certified from a neighbour is accepted, so here every count ran the full multistart)
        raise InfeasibleRequirement(_infeasible_message([s for s in solvers if s.N in starts], starts))
    best = min(accepted, key=lambda row: (row.objective, row.vane_count))
    return DesignResult(
        rows=tuple(rows),
        best=best,
        objective=solvers[0].objective,
        requirements=req,
        constraints=solvers[0].constraints,
        solve_times=tuple(times),
        build_time=build_time,
        wall_time=time.perf_counter() - t_start,
    )


def _ipopt_outcome(sol: Any, stats: dict[str, Any], elapsed: float) -> dict[str, Any]:
    """One IPOPT run as :meth:`VaneCountSolver.solve` returns it: ``z``, ``f``, the multipliers, status,
    iterations and wall time [s]."""
    return {
        "z": np.asarray(sol["x"]).ravel(),
        "f": float(sol["f"]),
        "lam_g": np.asarray(sol["lam_g"]).ravel(),
        "lam_x": np.asarray(sol["lam_x"]).ravel(),
        "status": str(stats.get("return_status", "unknown")),
        "iterations": int(stats.get("iter_count", -1)),
        "time": elapsed,
    }


def outcome_columns(result: Any, row: Any, charge_bar: float) -> dict[str, Any]:
    """The ``design.csv`` columns after a row's geometry, in their order (vane and piston results alike).

    Parameters
    ----------
    result : DesignResult or PistonDesignResult
        Gives ``objective``, ``objective_column``, ``best`` and ``constraints``.
    row
        One enumerated count's row (``objective``, ``mass``, ``envelope``, ``input_energy``, ``status``, ...).
    charge_bar : float
        The row's charge pressure [bar] (NaN without a design point).
    """
    rec: dict[str, Any] = {
        "objective": result.objective.name,
        result.objective_column: row.objective,
        "mass_kg": row.mass,
        "envelope_cm3": row.envelope * 1e6,
        "input_energy_J": row.input_energy,
        "charge_pressure_bar": charge_bar,
        "status": row.status,
        "accepted": row.accepted,
        "best": row is result.best,
        "binding": ";".join(row.binding),
        "start": row.start,
        "iterations": row.iterations,
    }
    for c in result.constraints:
        rec[f"margin_{c.name}_pct"] = row.margins.get(c.name, math.nan) * 100.0
    return rec


def _charge_bar(req: Requirements, point: DesignPoint | None) -> float:
    """The circuit's charge pressure at ``point`` [bar] (:func:`vdesign.sizing.problem.charge_used`)."""
    return math.nan if point is None else float(charge_used(req, point, Params.of(req))) * 1e-5
