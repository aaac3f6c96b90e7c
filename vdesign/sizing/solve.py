"""The design loop: enumerate a pump's element counts, multistart IPOPT, re-check on floats, binding constraints.

One loop sizes every pump type (:func:`design_loop`); what differs between pumps is a plug-in
(:class:`PumpDesign`): the decision variables and their bounds, the constraint registry, the objectives, the warm
start, the element counts, how a solution becomes a point, a row and a result (whose ``[pump]`` table
:func:`vdesign.sizing.verify.best_study` writes). :class:`vdesign.sizing.vane.VaneDesign` is the vane pump's
(``[design] vane_counts``), :class:`vdesign.sizing.piston.PistonDesign` the swashplate piston pump's
(``[design] pump = "piston"``, ``piston_counts``).

For every element count ``N`` the plug-in gives a solver (:class:`CountSolver`), solved from each of its starts. A
solution is accepted only when IPOPT returns ``Solve_Succeeded`` *and* every constraint, re-evaluated on floats
through the numpy path of the same functions, holds within ``[design] tolerance`` (normalised). The plug-in chooses
the design among the accepted rows. The integer is handled exactly by enumeration (bonmin's outer approximation
returned a suboptimal integer on a toy of this problem). In a sweep, a vane count is solved once from the
nearest solved point's solution and the multistart runs only where the reduced-start rule of
:class:`NeighbourStarts` does not certify that run. No count is skipped by a bound: the GP is
not a relaxation of the NLP (its housing mass is the whole block, the cavity not subtracted; its natural
frequency counts the whole bore as pump volume; so its optimum can lie above the NLP's), and a certified
bound of a nonconvex count costs more than solving it. ``run_design(per_count=True)`` builds one solver per
vane count with ``N`` a constant, as before the shared NLP: the reference of the tests and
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
>>> result.best.count in (5, 6) and result.best.accepted
True
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from vdesign.sizing.outcome import (
    BACKOFF,
    BINDING_TOL,
    IPOPT_OPTIONS,
    WARM_OPTIONS,
    DesignResult,
    DesignRow,
    InfeasibleRequirement,
    Sensitivity,
    SolvedCount,
    evaluate_point,
    outcome_columns,
)
from vdesign.sizing.piston import PistonDesign
from vdesign.sizing.requirements import design_pump
from vdesign.sizing.vane import VALUE_FIELDS, VaneCountSolver, VaneDesign

if TYPE_CHECKING:
    from vdesign.sizing.constraints import Constraint
    from vdesign.sizing.problem import Objective
    from vdesign.study import Study

__all__ = [
    "InfeasibleRequirement",
    "Sensitivity",
    "DesignRow",
    "DesignResult",
    "CountSolver",
    "PumpDesign",
    "VaneCountSolver",
    "NeighbourStarts",
    "SolvedCount",
    "design_loop",
    "run_design",
    "evaluate_point",
    "outcome_columns",
    "IPOPT_OPTIONS",
    "WARM_OPTIONS",
    "BACKOFF",
    "BINDING_TOL",
    "VALUE_FIELDS",
]


class CountSolver(Protocol):
    """One element count's NLP as the design loop uses it (:class:`vdesign.sizing.vane.VaneCountSolver`,
    :class:`vdesign.sizing.piston.PistonCountSolver`).

    Attributes
    ----------
    N : int
        The element count [-].
    lo, hi : numpy.ndarray
        Bounds of the optimizer's vector (the plug-in's units).
    names : tuple of str
        The decision variables in that vector's order (a bound's name in the binding set).
    f_ref : float
        The objective's scale: IPOPT minimises ``objective / f_ref``.
    objective : Objective
        What is minimised.
    constraints : tuple of Constraint
        The registry, in its order.
    backoff : dict of float
        Normalised back-off per constraint name (none for most solves).

    A plug-in whose ``neighbours`` is true also gives ``structure`` (its NLP's key), ``pv`` (the parameter
    vector) and ``solve_warm(start)`` for :class:`NeighbourStarts`.
    """

    N: int
    lo: np.ndarray
    hi: np.ndarray
    names: tuple[str, ...]
    f_ref: float
    objective: Objective
    constraints: tuple[Constraint, ...]
    backoff: dict[str, float]

    def solve(self, z0: np.ndarray) -> dict[str, Any]:
        """One IPOPT run from ``z0``: ``z``, ``f``, ``lam_g``, ``lam_x``, ``status``, ``iterations``, ``time``."""
        ...

    def accept(self, z: np.ndarray) -> tuple[bool, dict[str, float], dict[str, float], dict[str, float]]:
        """The numpy re-check: accepted, and the values, limits and normalised margins of every constraint."""
        ...

    def sensitivities(self, run: dict[str, Any], margins: dict[str, float]) -> tuple[Sensitivity, ...]:
        """The run's sensitivities in display units."""
        ...

    def point(self, z: np.ndarray) -> Any:
        """The pump's design point (SI) of the optimizer's vector ``z``."""
        ...

    def metrics(self, point: Any) -> tuple[float, float, float]:
        """Mass [kg], envelope [m^3] and input energy [J] of ``point`` at this count."""
        ...


class PumpDesign(Protocol):
    """A pump type as the design loop enumerates it (:class:`vdesign.sizing.vane.VaneDesign`,
    :class:`vdesign.sizing.piston.PistonDesign`); built from the study, it reads the requirement, checks the
    keys it cannot use and raises :class:`InfeasibleRequirement` for what no geometry changes, when it can tell.

    Attributes
    ----------
    pump : str
        ``[design] pump``: ``"vane"`` or ``"piston"``.
    neighbours : bool
        Whether a sweep point starts from its solved neighbours (:class:`NeighbourStarts`).
    """

    pump: str
    neighbours: bool

    def build(self) -> Sequence[CountSolver]:
        """A solver per element count, in the enumeration's order (the NLP built here is timed)."""
        ...

    def stops(self, solver: Any) -> bool:
        """True when the enumeration ends before ``solver``'s count."""
        ...

    def cold_start(self, N: int) -> np.ndarray | None:
        """The multistart's first start of count ``N`` alone (tier 2 of :class:`NeighbourStarts`)."""
        ...

    def starts(self, solver: Any, warm_start: np.ndarray | None) -> list[tuple[str, np.ndarray]]:
        """The labelled starts of ``solver``'s count, ``warm_start`` (when given) first."""
        ...

    def infeasible(self, solvers: Any, starts: dict[int, list[tuple[str, np.ndarray]]]) -> str:
        """The one line naming the most violated constraint when no count was accepted."""
        ...

    def choose(self, accepted: list[DesignRow]) -> DesignRow:
        """The design among the accepted rows."""
        ...

    def result(
        self,
        rows: tuple[DesignRow, ...],
        best: DesignRow,
        solvers: Any,
        times: tuple[float, ...],
        build_time: float,
        wall_time: float,
    ) -> DesignResult:
        """The pump's result of the enumeration."""
        ...


def _binding(solver: CountSolver, run: dict[str, Any], margins: dict[str, float]) -> tuple[str, ...]:
    """The constraints within :data:`BINDING_TOL` of their limit (less their back-off) and the variables at a bound."""
    names = [c.name for c in solver.constraints if margins[c.name] - solver.backoff.get(c.name, 0.0) <= BINDING_TOL]
    span = solver.hi - solver.lo
    for i, name in enumerate(solver.names):
        if span[i] <= 0.0:
            continue
        if run["z"][i] <= solver.lo[i] + BINDING_TOL * span[i]:
            names.append(f"{name}>=min")
        elif run["z"][i] >= solver.hi[i] - BINDING_TOL * span[i]:
            names.append(f"{name}<=max")
    return tuple(names)


def _accepted_row(solver: CountSolver, run: dict[str, Any], label: str, checks: tuple[Any, ...]) -> DesignRow:
    """The row of an accepted run (``checks``: the values, limits and margins of :meth:`CountSolver.accept`)."""
    values, limits, margins = checks
    point = solver.point(run["z"])
    N = solver.N
    mass, envelope, energy = solver.metrics(point)
    return DesignRow(
        count=N,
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
    solver: CountSolver,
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

    def add(self, solver: Any, run: dict[str, Any], binding: tuple[str, ...]) -> None:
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


def _accepted(solver: Any, run: dict[str, Any]) -> _Accepted | None:
    if run["status"] != "Solve_Succeeded":
        return None
    ok, values, limits, margins = solver.accept(run["z"])
    return _Accepted(run, (values, limits, margins), _binding(solver, run, margins)) if ok else None


def _solve_reduced(
    solver: Any, start: SolvedCount, gp: Callable[[], np.ndarray | None], times: list[float]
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


def design_loop(
    plugin: PumpDesign,
    warm_start: np.ndarray | None = None,
    neighbours: NeighbourStarts | None = None,
    t_start: float | None = None,
) -> DesignResult:
    """Size ``plugin``'s pump: every element count from its starts, the accepted rows, the plug-in's choice.

    Parameters
    ----------
    plugin : PumpDesign
        The pump type, built from the study.
    warm_start : numpy.ndarray, optional
        A point in the plug-in's optimizer units tried first for every count.
    neighbours : NeighbourStarts, optional
        Solutions of nearby sweep points (used only when ``plugin.neighbours``).
    t_start : float, optional
        ``time.perf_counter()`` when the run began (the plug-in's construction included) [s].

    Returns
    -------
    DesignResult
        The plug-in's result: a row per count and the best.

    Raises
    ------
    InfeasibleRequirement
        When no count gives an accepted solution.
    """
    t_start = time.perf_counter() if t_start is None else t_start
    if not plugin.neighbours:
        neighbours = None
    t0 = time.perf_counter()
    solvers = list(plugin.build())
    build_time = time.perf_counter() - t0
    starts: dict[int, list[tuple[str, np.ndarray]]] = {}
    rows: list[DesignRow] = []
    times: list[float] = []
    for solver in solvers:
        if plugin.stops(solver):
            break
        near = neighbours.nearest(solver.structure, solver.N, solver.pv) if neighbours is not None else None  # type: ignore[attr-defined]
        certified: tuple[DesignRow, dict[str, Any]] | None = None
        known: dict[str, dict[str, Any]] = {}
        if near is not None and warm_start is None:
            certified, known = _solve_reduced(solver, near, functools.partial(plugin.cold_start, solver.N), times)
        run: dict[str, Any] | None
        if certified is not None:
            row, run = certified
        else:  # the full multistart
            labelled = plugin.starts(solver, warm_start)
            starts[solver.N] = labelled
            row, run = _solve_count(solver, labelled, times, known)
        if neighbours is not None and run is not None:
            neighbours.add(solver, run, row.binding)
        rows.append(row)
    accepted = [row for row in rows if row.accepted]
    if not accepted:
        raise InfeasibleRequirement(plugin.infeasible(solvers, starts))
    best = plugin.choose(accepted)
    return plugin.result(tuple(rows), best, solvers, tuple(times), build_time, time.perf_counter() - t_start)


def run_design(
    study: Study,
    warm_start: np.ndarray | None = None,
    *,
    per_count: bool = False,
    backoff: dict[str, float] | None = None,
    neighbours: NeighbourStarts | None = None,
) -> DesignResult:
    """Size a vane pump (or, with ``[design] pump = "piston"``, a piston pump) for the study's ``[requirements]``.

    The loop is :func:`design_loop` on :class:`vdesign.sizing.vane.VaneDesign` or
    :class:`vdesign.sizing.piston.PistonDesign`; a piston design takes no ``per_count``, ``backoff`` or
    ``neighbours`` (every piston point runs its own starts).

    Parameters
    ----------
    study : Study
        A validated study; ``[design]`` defaults apply when absent.
    warm_start : numpy.ndarray, optional
        A point tried first for every count: for a vane pump ``[R, r, W, L, x_max, bore]`` [mm] (the previous
        point of an epsilon-constraint schedule), for a piston pump ``PistonPoint.to_scaled``'s vector.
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
        A row per element count and the best design (:class:`vdesign.sizing.piston.PistonDesignResult` for a
        piston pump).

    Raises
    ------
    InfeasibleRequirement
        When no count gives an accepted solution; the message names the most violated constraint,
        its value, limit and shortfall in its unit.
    vdesign.study.StudyError
        For a study key the pump type cannot use (``[design] speed`` of a vane design; a stator travel or rate
        limit of a piston design).
    """
    t_start = time.perf_counter()
    plugin: PumpDesign
    if design_pump(study) == "piston":  # [design] pump = "piston"
        plugin = PistonDesign(study)
    else:
        plugin = VaneDesign(study, per_count, backoff)
    return design_loop(plugin, warm_start, neighbours, t_start)
