"""Check a study's ``[pump]`` geometry against its ``[requirements]``, with the optimizer's own constraints.

Every row is one :class:`vdesign.sizing.problem.Constraint` of the registry, evaluated on floats (the numpy
path of the same functions the optimizer differentiates): value, limit, unit, margin and whether it holds.

Examples
--------
>>> from vdesign.study import parse_study
>>> rig = {"fluid": {"preset": "water"}, "cylinder": {"bore": "19.05 mm", "stroke": "101.6 mm"},
...        "load": {"mass": "10 kg", "viscous": "400 N*s/m"}, "pump": {"speed": "1750 rpm"},
...        "stator": {"bandwidth": "7 Hz"}}  # the thesis rig: Table I speed, Table II load, chapter II
>>> duty = {"amplitude": "5 mm", "frequency": "5 Hz", "max_pressure": "10 bar", "stator_force_limit": "150 N",
...         "stator_moving_mass": "50 g", "shaft_radius": "6 mm"}  # as studies/prototype_design.toml
>>> table_i = {"stator_radius": "17 mm", "rotor_radius": "16 mm", "vane_width": "3.3 mm", "depth": "16 mm",
...            "vane_count": 4, "max_offset": "0.7 mm"}  # thesis Table I at +-0.7 mm
>>> study = parse_study(rig | {"pump": rig["pump"] | table_i, "requirements": duty})
>>> result = run_check(study)
>>> result.ok, result.failed
(True, ())
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vdesign.display import Displayed
from vdesign.errors import VdesignWarning
from vdesign.sizing.problem import Constraint, DesignPoint, Params, constraint_registry
from vdesign.sizing.requirements import Requirements, requirements_from_study

if TYPE_CHECKING:
    import pandas as pd

    from vdesign.sizing.drive import DriveResult
    from vdesign.study import Study

__all__ = ["CheckRow", "CheckResult", "constraint_table", "run_check", "point_from_study"]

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
    vane_count : int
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
    vane_count: int
    point: Any
    requirements: Requirements | None = None
    drive: DriveResult | None = None

    warnings: tuple[VdesignWarning, ...] = ()
    defaults_used: tuple[str, ...] = ()

    def _display_items(self) -> dict[str, Any]:
        return {
            "count": self.vane_count,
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
               title=f"{name + ': ' if name else ''}N = {self.vane_count}: {len(names) - failed} of {len(names)} "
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
                    "margin_pct": r.margin * 100.0,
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


def point_from_study(study: Study, req: Requirements) -> DesignPoint:
    """The study's ``[pump]`` geometry and the requirement's bore as a :class:`DesignPoint`.

    With a ``bore_range`` requirement the ``[cylinder]`` bore is used when it lies inside the range, else the
    lower end.
    """
    pump = study.pump
    lo, hi = req.bore_bounds
    given = study.cylinder.bore
    bore = given if given is not None and lo <= given <= hi else lo
    R, r, W, L, x = (
        pump.need(k, "vdesign check") for k in ("stator_radius", "rotor_radius", "vane_width", "depth", "max_offset")
    )
    return DesignPoint(R, r, W, L, x, bore)


def run_check(study: Study, motors: str | Path | None = None) -> CheckResult:
    """Every requirement constraint for the study's vane pump, and the drive motor's checks.

    Parameters
    ----------
    study : Study
        With ``[pump] type = "vane"``; ``[requirements]`` may be absent (defaults and fall-backs apply).
    motors : path, optional
        A motor catalogue CSV (:func:`vdesign.sizing.drive.load_motors`); when None, ``[design] motors`` of a study with
        ``[design] motor = "catalogue"``, else the bundled catalogue. The smallest motor
        that carries the pump is checked (``motor_thermal``, ``motor_peak``, ``motor_speed``); when none does,
        the largest, which fails.

    Returns
    -------
    CheckResult
        A row per constraint (``to_frame()`` gives ``constraint, value, limit, unit, sense, margin_pct, ok``).

    A ``[pump] type = "piston"`` study is checked against the piston pump's registry
    (:func:`vdesign.sizing.piston.piston_registry`, with the study's ``leakage_coefficient``) and its drive
    (:func:`vdesign.sizing.piston.piston_drive`, the same motor checks). A vane study's ``[pump] pump_constant``
    and ``leakage_coefficient`` replace the geometry's model values, as in the plant.

    Raises
    ------
    vdesign.study.StudyError
        For a geometry that cannot exist (:func:`vdesign.pumpsheet.vane_geometry`, as ``vdesign pump``).
    """
    from vdesign.actuator import vane_geometry

    if study.pump.type == "piston":
        return _run_piston_check(study, motors)
    vane_geometry(study)  # the geometry check every command shares: what `pump` refuses, `check` refuses
    from vdesign.sizing.drive import load_motors, motor_rows, size_drive

    req = _with_pump_numbers(study, requirements_from_study(study))
    point = point_from_study(study, req)
    params, N = Params.of(req), study.pump.need("vane_count", "vdesign check")
    catalogue = load_motors(motors) if motors is not None or not req.motors else req.motors
    drive = size_drive(point, params, N, req, catalogue)
    motor = drive.motor or max(catalogue, key=lambda m: m.continuous_torque)
    result = constraint_table(_without_motor_envelope(constraint_registry(req)) + motor_rows(req, motor), point,
                              params, N)  # fmt: skip
    return CheckResult(result.rows, result.vane_count, point, req, drive)


def _without_motor_envelope(constraints: tuple[Any, ...]) -> tuple[Any, ...]:
    """The registry without its ``motor_*`` constraints: with ``[design] motor = "catalogue"`` the design keeps the
    pump within the catalogue's largest motor; `check` checks the motor it chose instead (:func:`motor_rows`), so
    each motor check is one row."""
    return tuple(c for c in constraints if not c.name.startswith("motor_"))


def _with_pump_numbers(study: Study, req: Requirements) -> Requirements:
    """``req`` with the study's ``[pump] pump_constant`` and ``leakage_coefficient`` (identified values the plant
    takes in place of the geometry's model, :func:`vdesign.actuator.pump_numbers`) and ``[stator] travel`` (the
    offset the plant's stator reaches), so `check` and `simulate` judge one pump."""
    from dataclasses import replace

    k_p = getattr(study.pump, "pump_constant", None)
    l_f = study.pump.leakage_coefficient
    travel = study.stator.travel
    return replace(
        req,
        pump_constant=None if k_p is None else float(k_p),
        leakage_coefficient=None if l_f is None else float(l_f),
        stator_travel=None if travel is None else float(travel),
    )


def _run_piston_check(study: Study, motors: str | Path | None) -> CheckResult:
    """Every requirement constraint for the study's swashplate piston pump (ehss eqs 15-18)."""
    from dataclasses import replace

    from vdesign.actuator import build_pump
    from vdesign.sizing.drive import load_motors, motor_rows
    from vdesign.sizing.piston import (
        piston_drive,
        piston_point_from_study,
        piston_registry,
        piston_requirements,
        piston_shaft,
    )

    pump = build_pump(study)  # the geometry check `vdesign pump` makes: a count below 1, an angle beyond 90 deg
    leakage = float(pump.leakage_coefficient())
    # the study's C_tp is the pump's (the plant runs it): the registry and the drive take it
    req = replace(requirements_from_study(study), leakage_coefficient=leakage)
    pq = piston_requirements(study)
    point = piston_point_from_study(study, req)
    N = study.pump.need("piston_count", "vdesign check")
    catalogue = load_motors(motors) if motors is not None or not req.motors else req.motors
    drive = piston_drive(point, N, req, pq, catalogue)
    motor = drive.motor or max(catalogue, key=lambda m: m.continuous_torque)
    checks = motor_rows(req, motor, piston_shaft(req, pq))
    result = constraint_table(_without_motor_envelope(piston_registry(req, pq, leakage)) + checks, point,
                              Params.of(req), N)  # fmt: skip
    return CheckResult(result.rows, N, point, req, drive)
