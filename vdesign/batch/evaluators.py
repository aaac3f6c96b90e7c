"""What one batch point computes: the evaluators a sweep or a robust run sends to its executors.

An evaluator takes one validated study and returns the outputs of its row (a mapping of column to value):
``pump`` the pump summary of ``vdesign pump``, ``design`` the design over the element counts and the closed-loop
verification of the best (``vdesign design``), ``check`` the constraint table and drive of ``vdesign check`` of a
sampled pump and ``check-verify`` the same with its verification (``vdesign robust``). :data:`EVALUATORS` names
them; :func:`output_columns` gives the columns a point of one produces without solving anything.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign import glossary
from vdesign.study import StudyError

if TYPE_CHECKING:  # pragma: no cover
    from vdesign.sizing.table import CheckResult
    from vdesign.sizing.verify import VerifyResult
    from vdesign.study import Study

__all__ = [
    "DRIVE_COLUMNS",
    "EVALUATORS",
    "GEOMETRY_COLUMNS",
    "evaluate_design",
    "evaluate_sample",
    "output_columns",
    "row_geometry",
    "verify_study",
]


def _evaluate_pump(study: Any) -> dict[str, Any]:
    from vdesign.pumpsheet import pump_report

    return {k: v for k, v in pump_report(study).summary.iloc[0].items()}


GEOMETRY_COLUMNS = ("stator_radius_mm", "rotor_radius_mm", "vane_width_mm", "depth_mm", "max_offset_mm", "bore_mm")


def row_geometry(row: dict[str, Any]) -> Any:
    """The best design's geometry of a finished row [mm] (a warm start for the next epsilon point), or None."""
    if row.get("status") != "ok" or not all(c in row for c in GEOMETRY_COLUMNS):
        return None
    return np.array([float(row[c]) for c in GEOMETRY_COLUMNS])


def evaluate_design(study: Any, warm_start: Any = None, neighbours: Any = None) -> dict[str, Any]:
    """The full pipeline on one point: design over the vane counts, then closed-loop verification.

    ``neighbours`` (:class:`vdesign.sizing.solve.NeighbourStarts`) holds the solutions of the points solved
    before this one in its group: a vane count is then solved from the nearest of them once, and by the full
    multistart only when the reduced-start rule does not certify that solution. A point whose requirement no
    pump meets raises :class:`vdesign.sizing.InfeasibleRequirement` (status ``infeasible``); a design that
    fails verification is ``ok`` with ``verify_pass`` False and the reason.
    """
    from vdesign.sizing import run_design, run_verification

    result = run_design(study, warm_start, neighbours=neighbours)
    return _design_outputs(result, run_verification(result, study))


def _design_outputs(result: Any, verification: Any) -> dict[str, Any]:
    """The sweep row of a design point from its design and verification results."""
    best = result.best
    index = next(i for i, r in enumerate(result.rows) if r is best)  # the best row, for either pump
    row = {k: v for k, v in result.to_frame().iloc[index].items()}
    outputs: dict[str, Any] = {k: row[k] for k in row if k not in ("best", "accepted", "start", "iterations")}
    outputs["design_status"] = outputs.pop("status")
    req = result.requirements
    outputs["duty_frequency_Hz"] = req.frequency
    outputs["duty_amplitude_mm"] = glossary.to_unit(req.amplitude, "_mm")
    outputs["max_pressure_bar"] = glossary.to_unit(req.max_pressure, "_bar")
    # the loss model's shaft energy per duty cycle over the period: the mean power the shaft must supply
    outputs["mean_shaft_power_W"] = outputs["input_energy_J"] * req.frequency
    outputs["shaft_speed_rpm"] = req.speed * 60.0 / (2.0 * math.pi)
    for key, value in verification.to_frame().iloc[0].items():
        outputs[f"verify_{key}"] = value
    outputs["verify_reason"] = verification.failure_reason() if not verification.passed else ""
    return outputs


def _evaluate_check(study: Any) -> dict[str, Any]:
    """A robust-run sample: ``vdesign check`` of the sampled pump (:func:`evaluate_sample`)."""
    return evaluate_sample(study, verify=False)


def _evaluate_check_verify(study: Any) -> dict[str, Any]:
    """A robust-run sample with the closed-loop verification of the sampled pump (``vdesign robust --verify``)."""
    return evaluate_sample(study, verify=True)


EVALUATORS: dict[str, Callable[[Any], dict[str, Any]]] = {
    "pump": _evaluate_pump,
    "design": evaluate_design,
    "check": _evaluate_check,
    "check-verify": _evaluate_check_verify,
}


def output_columns(evaluator: str, study: Any) -> tuple[str, ...]:
    """The output columns a sweep point of ``study`` produces, without solving anything.

    Derived from the evaluator itself, not from a second list: the pump evaluator's row is a
    :class:`vdesign.pumps.vane.PumpSummary` frame (built here from a placeholder summary); the design
    evaluator's row builder (:func:`_design_outputs`) runs on a placeholder design and verification of the
    study's requirement (its constraint registry gives the ``margin_*`` columns).

    Parameters
    ----------
    evaluator : str
        A key of :data:`EVALUATORS`.
    study : Study
        One point's validated study.

    Returns
    -------
    tuple of str
    """
    if evaluator == "pump":
        from dataclasses import fields

        from vdesign.pumps.vane import PumpSummary

        placeholder = PumpSummary(**{f.name: math.nan for f in fields(PumpSummary)})
        return tuple(str(c) for c in placeholder.to_frame().columns)
    from vdesign.schema import DesignSection
    from vdesign.sizing.problem import constraint_registry, objective_for
    from vdesign.sizing.requirements import design_pump, requirements_from_study
    from vdesign.sizing.solve import DesignResult, DesignRow
    from vdesign.sizing.verify import VerifyResult

    req = requirements_from_study(study)
    design = study.design if study.design is not None else DesignSection()
    nan = math.nan
    result: DesignResult
    if design_pump(study) == "piston":
        from vdesign.sizing.piston import PistonDesignResult, piston_objective, piston_registry, piston_requirements

        pq = piston_requirements(study)
        row = DesignRow(design.piston_counts[0], None, nan, "placeholder", "", False, "", 0, 0.0)
        result = PistonDesignResult((row,), row, piston_objective(design.objective, req, pq), req,
                                    piston_registry(req, pq), (), 0, 0, piston=pq)  # fmt: skip
    else:
        row = DesignRow(design.vane_counts[0], None, nan, "placeholder", "", False, "", 0, 0.0)
        result = DesignResult(
            (row,), row, objective_for(design.objective, req), req, constraint_registry(req), (), 0, 0
        )
    verification = VerifyResult(
        "placeholder", "", nan, nan, nan, nan, nan, 1.0, nan, nan, nan, nan, result.pump == "piston"
    )
    return tuple(_design_outputs(result, verification))


# ---------------------------------------------------------------------------------------------- one sample
DRIVE_COLUMNS = ("peak_torque_Nm", "rms_torque_Nm", "mean_shaft_power_W")


# ---------------------------------------------------------------------------------------------- one sample
def verify_study(study: Study, check: CheckResult | None = None) -> VerifyResult:
    """Closed-loop verification of the study's own pump on its requirement's duty (as ``vdesign design`` verifies
    its best design: :func:`vdesign.sizing.verify.run_verification`).

    Parameters
    ----------
    study : Study
        With a vane or piston ``[pump]`` and ``[requirements]``.
    check : CheckResult, optional
        :func:`vdesign.sizing.check.run_check` of ``study`` (computed when not given).
    """
    from vdesign.schema import DesignSection
    from vdesign.sizing import run_check, run_verification
    from vdesign.sizing.problem import constraint_registry, objective_for
    from vdesign.sizing.solve import DesignResult, DesignRow

    check = run_check(study) if check is None else check
    req = check.requirements
    assert req is not None  # run_check always resolves the requirement
    row = DesignRow(check.count, check.point, math.nan, "given", "", True, "study", 0, 0.0)
    design = study.design if study.design is not None else DesignSection()
    if study.pump.type == "piston":
        from vdesign.sizing.piston import piston_result

        return run_verification(piston_result(study, row, design.objective), study)
    result = DesignResult((row,), row, objective_for(design.objective, req), req, constraint_registry(req), (), 0, 0)
    return run_verification(result, study)


def evaluate_sample(study: Study, verify: bool = False) -> dict[str, Any]:
    """The ``robust.csv`` outputs of one sampled study: ``pass_all``, ``pass_<c>`` and ``margin_<c>_pct`` per
    constraint of ``vdesign check``, the drive's torques and power, and with ``verify`` the ``verify_*`` columns
    of the closed-loop verification (whose pass is part of ``pass_all``)."""
    from vdesign.actuator import build_pump, vane_geometry
    from vdesign.sizing import run_check

    try:  # a sampled pump whose parts cannot be assembled fails, it is no error of the run
        if study.pump.type == "vane":
            vane_geometry(study)
        else:
            build_pump(study)
    except StudyError as exc:
        return {"pass_all": False, "pass_geometry": False, "geometry_message": str(exc)}
    check = run_check(study)
    out: dict[str, Any] = {"pass_geometry": True, "geometry_message": ""}
    for r in check.rows:
        out[f"margin_{r.constraint}_pct"] = glossary.to_unit(r.margin, "_pct")
        out[f"pass_{r.constraint}"] = bool(r.ok)
    if check.drive is not None:
        drive = check.drive.to_frame().iloc[0]
        out.update({k: float(drive[k]) for k in DRIVE_COLUMNS})
    passed = check.ok
    if verify:
        verification = verify_study(study, check)
        for key, value in verification.to_frame().iloc[0].items():
            out[f"verify_{key}"] = value
        out["verify_reason"] = verification.failure_reason() if not verification.passed else ""
        passed = passed and verification.passed
    out["pass_all"] = bool(passed)
    return out
