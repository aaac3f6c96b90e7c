"""The vane pump as a plug-in of the design loop: its shared NLP, its solver per vane count, starts and result.

The vane count ``N`` is a parameter of the NLP (with the objective scale, the flow ripple's per-count grid and
the requirement values, :data:`VALUE_FIELDS`): one IPOPT solver is built per problem structure, from the
constraint registry of :mod:`vdesign.sizing.problem`, and re-solved for every ``N`` in ``[design]
vane_counts`` and every sweep point in the process (:func:`_structure_key`). Each count starts from the
geometric-programming warm start (:mod:`vdesign.sizing.warmstart`) plus the box starts of
:func:`vdesign.sizing.warmstart.box_starts`. :class:`VaneDesign` is what :func:`vdesign.sizing.solve.run_design`
enumerates for a vane pump (:class:`vdesign.sizing.solve.PumpDesign`); :class:`VaneCountSolver` is its
:class:`vdesign.sizing.solve.CountSolver`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign.sizing.outcome import (
    BACKOFF,
    BINDING_TOL,
    IPOPT_OPTIONS,
    WARM_OPTIONS,
    DesignResult,
    DesignRow,
    Sensitivity,
    _ipopt_outcome,
    evaluate_point,
)
from vdesign.sizing.problem import (
    RIPPLE_SAMPLES,
    VARIABLES,
    Constraint,
    DesignPoint,
    Params,
    constraint_registry,
    objective_for,
    ripple_grid,
    ripple_slots,
)
from vdesign.sizing.requirements import PARAMETERS, Requirements, requirements_from_study
from vdesign.sizing.warmstart import bounds_mm, box_starts, geometric_start

if TYPE_CHECKING:
    from vdesign.schema import DesignSection
    from vdesign.sizing.outcome import SolvedCount
    from vdesign.study import Study

__all__ = ["VALUE_FIELDS", "VaneCountSolver", "VaneDesign"]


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

    #: The decision variables in the optimizer's order (their bounds are ``lo``, ``hi`` [mm]).
    names: tuple[str, ...] = tuple(name for name, _ in VARIABLES)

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

    def point(self, z: np.ndarray) -> DesignPoint:
        """The geometry of the optimizer's vector ``z`` [mm]."""
        return DesignPoint.from_mm(z)

    def metrics(self, point: DesignPoint) -> tuple[float, float, float]:
        """Mass [kg], envelope [m^3] and input energy [J] of ``point`` at this count (the objectives' functions)."""
        return _metrics(self.req, point, self.N)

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


def _metrics(req: Requirements, point: DesignPoint, N: int) -> tuple[float, float, float]:
    params = Params.of(req)
    return tuple(float(objective_for(k, req).fn(point, params, N)) for k in ("mass", "envelope", "input_energy"))  # type: ignore[return-value]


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


class VaneDesign:
    """The vane pump for the design loop (:class:`vdesign.sizing.solve.PumpDesign`).

    Parameters
    ----------
    study : Study
        A validated study; ``[design]`` defaults apply when absent.
    per_count : bool, optional
        Build one NLP per vane count with ``N`` as a constant (:func:`_build_count_nlp`).
    backoff : dict of float, optional
        Normalised back-off per constraint (:class:`VaneCountSolver`).

    Raises
    ------
    vdesign.study.StudyError
        For ``[design] speed``: the shaft speed is a design variable of the piston pump only.
    """

    pump = "vane"
    #: A sweep point starts from its solved neighbours (:class:`vdesign.sizing.solve.NeighbourStarts`).
    neighbours = True

    def __init__(self, study: Study, per_count: bool = False, backoff: dict[str, float] | None = None) -> None:
        from vdesign.schema import DesignSection

        self.req = requirements_from_study(study)
        design = study.design if study.design is not None else DesignSection()
        if design.speed is not None:
            from vdesign.study import StudyError

            raise StudyError('design.speed: the shaft speed is a design variable of the piston pump (pump = "piston"); '
                             "a vane design runs at the requirement's speed")  # fmt: skip
        self.design = design
        self.counts = range(design.vane_counts[0], design.vane_counts[1] + 1)
        self.per_count, self.backoff = per_count, backoff
        self._box: list[np.ndarray] | None = None
        self._gps: dict[int, np.ndarray | None] = {}

    def build(self) -> list[VaneCountSolver]:
        """A solver per vane count (the shared NLP, built or reused once)."""
        return [VaneCountSolver(self.req, self.design, N, self.per_count, self.backoff) for N in self.counts]

    def stops(self, solver: VaneCountSolver) -> bool:
        """A count with a constraint no geometry changes violated ends the enumeration."""
        return bool(solver.fixed_violations())

    def cold_start(self, N: int) -> np.ndarray | None:
        """The convex warm start of count ``N`` (computed once, and only when a solve needs it)."""
        if N not in self._gps:
            self._gps[N] = geometric_start(self.req, N, self.design, self.design.objective)
        return self._gps[N]

    def starts(self, solver: VaneCountSolver, warm_start: np.ndarray | None) -> list[tuple[str, np.ndarray]]:
        """The multistart of a count: ``warm_start`` when given, the GP start, then the box starts."""
        if self._box is None:
            self._box = box_starts(self.req, self.design, self.design.starts)
        gp = self.cold_start(solver.N)
        labelled = ([("gp", gp)] if gp is not None else []) + [(f"box{i}", z) for i, z in enumerate(self._box)]
        if warm_start is not None:
            labelled.insert(0, ("warm", np.asarray(warm_start, dtype=float)))
        if not labelled:
            labelled = [("box0", box_starts(self.req, self.design, 1)[0])]  # box_starts(..., 1) always has one start
        return labelled

    def infeasible(self, solvers: list[VaneCountSolver], starts: dict[int, list[tuple[str, np.ndarray]]]) -> str:
        """The one line of :class:`vdesign.sizing.outcome.InfeasibleRequirement` when no count was accepted."""
        if not starts:
            starts = {s.N: [("box0", box_starts(self.req, self.design, 1)[0])] for s in solvers}
        # (a row certified from a neighbour is accepted, so here every count ran the full multistart)
        return _infeasible_message([s for s in solvers if s.N in starts], starts)

    def choose(self, accepted: list[DesignRow]) -> DesignRow:
        """The accepted row with the lowest objective (the fewer vanes on a tie)."""
        return min(accepted, key=lambda row: (row.objective, row.count))

    def result(
        self,
        rows: tuple[DesignRow, ...],
        best: DesignRow,
        solvers: list[VaneCountSolver],
        times: tuple[float, ...],
        build_time: float,
        wall_time: float,
    ) -> DesignResult:
        """The :class:`vdesign.sizing.outcome.DesignResult` of the enumeration."""
        return DesignResult(
            rows=rows,
            best=best,
            objective=solvers[0].objective,
            requirements=self.req,
            constraints=solvers[0].constraints,
            solve_times=times,
            build_time=build_time,
            wall_time=wall_time,
        )
