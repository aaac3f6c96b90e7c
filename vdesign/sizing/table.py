"""The constraint table of one geometry: each constraint's value, limit, margin and whether it holds.

Every row is one :class:`vdesign.sizing.constraints.Constraint` of a registry, evaluated on floats (the numpy path
of the same functions the optimizer differentiates). ``vdesign check`` (:mod:`vdesign.sizing.check`) and the
design's best row (``check.csv`` beside ``design.csv``) write it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vdesign import glossary
from vdesign.display import Displayed
from vdesign.errors import VdesignWarning

if TYPE_CHECKING:
    import pandas as pd

    from vdesign.sizing.constraints import Constraint
    from vdesign.sizing.drive import DriveResult
    from vdesign.sizing.problem import Params
    from vdesign.sizing.requirements import Requirements

__all__ = ["CHECK_TOLERANCE", "CheckRow", "CheckResult", "constraint_table"]

#: Normalised tolerance below which a constraint still counts as met (as the optimizer's re-check).
CHECK_TOLERANCE = 1e-6


@dataclass(frozen=True)
class CheckRow:
    """One constraint at one geometry, in display units; ``margin`` is the normalised slack [-] (a fraction of the
    limit, >= 0 when met; ``check.csv`` writes it in percent as ``margin_pct``)."""

    constraint: str
    value: float
    limit: float
    unit: str
    sense: str
    margin: float
    ok: bool
    description: str


@dataclass(frozen=True, repr=False)
class CheckResult(Displayed):
    """The constraint table of one geometry.

    Attributes
    ----------
    rows : tuple of CheckRow
        In registry order.
    count : int
        The vane count, or the piston count of a piston pump [-].
    point : DesignPoint or PistonPoint
        The geometry [m] (:class:`vdesign.sizing.piston.PistonPoint` for a piston pump).
    requirements : Requirements or None
        The requirement checked against.
    drive : DriveResult or None
        Shaft torque and power over the duty and at ``p_max`` [N m, W], and the motor chosen
        (``drive.to_frame()`` is ``drive.csv``).
    warnings : tuple of VdesignWarning
        The run's diagnostics (:mod:`vdesign.diagnostics`), as the CLI prints them after ``warning:``.
    defaults_used : tuple of str
        The stated-rule defaults the run took (``key = value unit (rule)``).
    """

    rows: tuple[CheckRow, ...]
    count: int
    point: Any
    requirements: Requirements | None = None
    drive: DriveResult | None = None

    warnings: tuple[VdesignWarning, ...] = ()
    defaults_used: tuple[str, ...] = ()

    def _display_items(self) -> dict[str, Any]:
        return {
            "count": self.count,
            "constraints": len(self.rows),
            "ok": self.ok,
            "failed": self.failed,
            "motor": getattr(getattr(self.drive, "motor", None), "name", None),
        }

    @property
    def ok(self) -> bool:
        """Every constraint met."""
        return all(row.ok for row in self.rows)

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the constraints not met."""
        return tuple(row.constraint for row in self.rows if not row.ok)

    def plot(self, path: str | Path, name: str = "") -> Path:
        """``check.png``: each constraint's margin in % of its limit, failed ones in red; ``name`` (the study)
        titles it."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        names = [r.constraint for r in self.rows]
        margins = [r.margin * 100.0 for r in self.rows]
        colors = ["C0" if r.ok else "C3" for r in self.rows]
        fig, ax = plt.subplots(figsize=(7, 0.32 * len(names) + 1.5), constrained_layout=True)
        ax.barh(names, margins, color=colors)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_xscale("symlog", linthresh=1.0)
        failed = len(self.failed)
        ax.set(xlabel="margin [% of limit] (failed in red)",
               title=f"{name + ': ' if name else ''}N = {self.count}: {len(names) - failed} of {len(names)} "
                     "constraints met")  # fmt: skip
        ax.grid(alpha=0.3, axis="x")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return Path(path)

    def to_frame(self) -> pd.DataFrame:
        """``check.csv``: ``constraint``, ``value``, ``limit``, ``unit``, ``sense``, ``margin_pct`` (percent of the
        limit, as design.csv's ``margin_<constraint>_pct``), ``ok``."""
        import pandas as pd

        return pd.DataFrame(
            [
                {
                    "constraint": r.constraint,
                    "value": r.value,
                    "limit": r.limit,
                    "unit": r.unit,
                    "sense": r.sense,
                    "margin_pct": glossary.to_unit(r.margin, "_pct"),
                    "ok": r.ok,
                }
                for r in self.rows
            ],
            columns=["constraint", "value", "limit", "unit", "sense", "margin_pct", "ok"],
        )


def constraint_table(
    constraints: tuple[Constraint, ...], point: Any, params: Params, N: int, tol: float = CHECK_TOLERANCE
) -> CheckResult:
    """Evaluate ``constraints`` at ``point`` on floats."""
    rows = []
    for c in constraints:
        value = float(c.value(point, params, N)) * c.factor
        limit = float(c.limit_value(point, params, N)) * c.factor
        margin = -float(c.normalized(point, params, N))
        rows.append(CheckRow(c.name, value, limit, c.unit, c.sense, margin, margin >= -tol, c.description))
    return CheckResult(tuple(rows), N, point)
