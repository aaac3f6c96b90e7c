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

from pathlib import Path
from typing import TYPE_CHECKING, Any

from vdesign.sizing.problem import DesignPoint, Params, constraint_registry
from vdesign.sizing.requirements import Requirements, requirements_from_study
from vdesign.sizing.table import CheckResult, constraint_table

if TYPE_CHECKING:
    from vdesign.study import Study

__all__ = ["run_check", "point_from_study"]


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
        A motor catalogue CSV (:func:`vdesign.sizing.motors.load_motors`); when None, ``[design] motors`` of a study
        with ``[design] motor = "catalogue"``, else the bundled catalogue. The smallest motor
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
        For a geometry that cannot exist (:func:`vdesign.actuator.vane_geometry`, as ``vdesign pump``).
    """
    from vdesign.actuator import vane_geometry

    if study.pump.type == "piston":
        return _run_piston_check(study, motors)
    vane_geometry(study)  # the geometry check every command shares: what `pump` refuses, `check` refuses
    from vdesign.sizing.drive import motor_rows
    from vdesign.sizing.motors import load_motors
    from vdesign.sizing.problem import size_drive, vane_shaft

    req = _with_pump_numbers(study, requirements_from_study(study))
    point = point_from_study(study, req)
    params, N = Params.of(req), study.pump.need("vane_count", "vdesign check")
    catalogue = load_motors(motors) if motors is not None or not req.motors else req.motors
    drive = size_drive(point, params, N, req, catalogue)
    motor = drive.motor or max(catalogue, key=lambda m: m.continuous_torque)
    motor_checks = motor_rows(req, motor, vane_shaft(req))
    result = constraint_table(_without_motor_envelope(constraint_registry(req)) + motor_checks, point,
                              params, N)  # fmt: skip
    return CheckResult(result.rows, result.count, point, req, drive)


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
    """Every requirement constraint for the study's swashplate piston pump (velocity-control paper eqs 15-18)."""
    from dataclasses import replace

    from vdesign.actuator import build_pump
    from vdesign.sizing.drive import motor_rows
    from vdesign.sizing.motors import load_motors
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
