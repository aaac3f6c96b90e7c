"""What a sizing run gives, for every pump type: rows per element count, the result, sensitivities, options.

:func:`vdesign.sizing.solve.run_design` enumerates the element count (vanes or pistons) of a pump plug-in
(:class:`vdesign.sizing.solve.PumpDesign`) and gives a :class:`DesignRow` per count; :class:`DesignResult` holds
them with the best one (:class:`vdesign.sizing.piston.PistonDesignResult` is the piston pump's). The IPOPT
options, the back-off every constraint is solved to and the binding tolerance are the same for every pump.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign import glossary
from vdesign.display import Displayed
from vdesign.errors import VdesignError
from vdesign.sizing.problem import VARIABLES, Constraint, DesignPoint, Objective, Params, charge_used
from vdesign.sizing.requirements import Requirements

if TYPE_CHECKING:
    import pandas as pd

    from vdesign.study import Study

__all__ = [
    "IPOPT_OPTIONS",
    "WARM_OPTIONS",
    "BACKOFF",
    "BINDING_TOL",
    "InfeasibleRequirement",
    "Sensitivity",
    "DesignRow",
    "DesignResult",
    "SolvedCount",
    "evaluate_point",
    "outcome_columns",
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

#: IPOPT options of a single start from a neighbouring sweep point's solution
#: (:class:`vdesign.sizing.solve.NeighbourStarts`): the same tolerances and iteration limit as :data:`IPOPT_OPTIONS`
#: (what is accepted does not change), but the primal point *and* its multipliers are taken as given
#: (``warm_start_init_point``) and the barrier starts near zero, since the start is already close to a KKT point; the
#: bound pushes keep the start where it is instead of moving it 1 % into the interior (IPOPT's defaults, made for a cold
#: start). Measured on the prototype's 20 x 10 frequency x amplitude grid: 5.4 iterations a warm solve (7.3 with
#: ``mu_init`` 1e-6, 9.8 with 1e-4; 16 from the GP start under :data:`IPOPT_OPTIONS`), the same rows certified.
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
    """The outcome for one element count (vanes of a vane pump, pistons of a piston pump).

    ``count`` is that element count [-]; ``point`` the accepted geometry (a
    :class:`vdesign.sizing.problem.DesignPoint` or a :class:`vdesign.sizing.piston.PistonPoint`), None when no
    start gave one.
    """

    count: int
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
            rec: dict[str, Any] = {"vane_count": row.count}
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
        head: dict[str, Any] = {"vane_count": best.count}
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
        ax.plot([r.count for r in accepted], [r.objective for r in accepted], "o-", label="accepted")
        rejected = [r for r in self.rows if not r.accepted]
        if rejected:
            ax.plot([r.count for r in rejected], [0 * r.count for r in rejected], "x", color="C3",
                    label="no accepted solution")  # fmt: skip
        ax.plot([self.best.count], [self.best.objective], "*", ms=14, color="C2", label="best")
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
                f"{self.best.count}")  # fmt: skip
        ax2.grid(alpha=0.3, axis="x")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return Path(path)

    def best_pump(self, study: Study) -> tuple[Any, Any, tuple[float, float]]:
        """The best design as ``study``'s ``[pump]`` and ``[stator]`` tables and its chamber volumes at mid-stroke
        [m^3] (:func:`vdesign.sizing.verify.best_study`): the vane geometry with the requirement's speed, rated
        pressure and clearances; the stator's travel is the largest offset."""
        from vdesign.sizing.problem import chamber_volumes

        best = self.best
        assert best.point is not None
        req = self.requirements
        p = best.point
        pump = study.pump.model_copy(
            update={
                "type": "vane",
                "stator_radius": float(p.R),
                "rotor_radius": float(p.r),
                "vane_width": float(p.W),
                "depth": float(p.L),
                "vane_count": best.count,
                "max_offset": float(p.x_max),
                "speed": req.speed,
                "rated_pressure": req.max_pressure,
                "axial_clearance": req.clearances.axial,
                "tip_clearance": req.clearances.tip,
                "side_clearance": req.clearances.side,
            }
        )
        stator = study.stator.model_copy(update={"travel": float(p.x_max)})
        side_a, side_b = chamber_volumes(req, p)
        return pump, stator, (float(side_a), float(side_b))

    def sensitivity_frame(self) -> pd.DataFrame:
        """The best row's sensitivities: ``name``, ``kind``, ``value``, ``unit``."""
        import pandas as pd

        return pd.DataFrame(
            [{"name": s.name, "kind": s.kind, "value": s.value, "unit": s.unit} for s in self.best.sensitivities],
            columns=["name", "kind", "value", "unit"],
        )

    def constraint_frame(self) -> pd.DataFrame:
        """The best row's constraints (``check.csv``'s columns, :meth:`CheckResult.to_frame`)."""
        from vdesign.sizing.table import constraint_table

        assert self.best.point is not None
        return constraint_table(
            self.constraints, self.best.point, Params.of(self.requirements), self.best.count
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


@dataclass(frozen=True)
class SolvedCount:
    """One vane count's accepted solution at one requirement: a start for the next sweep point.

    Attributes
    ----------
    structure : str
        The NLP's structure key (:func:`vdesign.sizing.vane._structure_key`): a start serves only the same NLP.
    N : int
        Vane count [-].
    p : numpy.ndarray
        The NLP's parameter vector at that requirement (SI, the plug-in's ``pv``).
    z, lam_g, lam_x : numpy.ndarray
        The solution [mm] and its constraint and bound multipliers.
    binding : tuple of str
        Its binding constraints and bounds (:func:`vdesign.sizing.solve._binding`).
    """

    structure: str
    N: int
    p: np.ndarray
    z: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    binding: tuple[str, ...]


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
        "envelope_cm3": glossary.to_unit(row.envelope, "_cm3"),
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
        rec[f"margin_{c.name}_pct"] = glossary.to_unit(row.margins.get(c.name, math.nan), "_pct")
    return rec


def _charge_bar(req: Requirements, point: DesignPoint | None) -> float:
    """The circuit's charge pressure at ``point`` [bar] (:func:`vdesign.sizing.problem.charge_used`)."""
    return math.nan if point is None else float(charge_used(req, point, Params.of(req))) * 1e-5
