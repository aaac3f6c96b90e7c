"""What a completed run says the user should look at, and the defaults it took: one source for CLI and API.

Each function turns a run's numbers into :class:`~vdesign.errors.VdesignWarning` instances (their text is the
line ``vdesign`` prints after ``warning:``); :func:`defaults_for` names the stated-rule defaults a command took
because the study left the keys out (the ``defaults used:`` line). The results carry both
(``.warnings``, ``.defaults_used``), so a Python user sees what the command line prints.
"""

from __future__ import annotations

from typing import Any

from vdesign.errors import (
    CavitationWarning,
    DriveWarning,
    InertInputWarning,
    MissedStepsWarning,
    ObjectivesWarning,
    RobustnessWarning,
    SaturationWarning,
    VdesignWarning,
    VerificationWarning,
)

__all__ = [
    "DEFAULT_SECTIONS",
    "defaults_for",
    "design_warnings",
    "drive_warnings",
    "robust_warnings",
    "simulation_warnings",
    "sweep_warnings",
]

#: The study sections whose left-out keys each command reports as ``defaults used``.
DEFAULT_SECTIONS: dict[str, tuple[str, ...]] = {
    "pump": ("pump",),
    "simulate": ("pump", "load", "cylinder", "circuit", "stator", "simulation"),
    "efficiency": ("pump", "load", "cylinder", "circuit", "stator", "simulation"),
    "design": ("load", "cylinder", "circuit", "stator", "simulation", "requirements"),
    "check": ("requirements",),
}

#: Share of samples a saturated stator command may take before it is worth a warning [%].
SATURATED_LIMIT_PCT = 50.0
#: Share of samples at the vapour pressure worth a warning when the run did not complete [%].
CAVITATION_LIMIT_PCT = 1.0


def defaults_for(study: Any, command: str) -> tuple[str, ...]:
    """``key = value unit (rule)`` for each reported default ``command`` took (:func:`vdesign.actuator.defaults_used`).

    Parameters
    ----------
    study : Study
        The study the command ran.
    command : str
        A key of :data:`DEFAULT_SECTIONS` (``"simulate"``, ``"design"``, ...); another command reports none.

    Returns
    -------
    tuple of str
        One entry per default, in the order of :data:`vdesign.schema.REPORTED_DEFAULTS`.
    """
    from vdesign.actuator import defaults_used

    sections = DEFAULT_SECTIONS.get(command)
    return tuple(defaults_used(study, sections)) if sections else ()


def simulation_warnings(result: Any, summary: Any = None, smc: Any = None) -> tuple[VdesignWarning, ...]:
    """Cavitation, saturation, missed steps and an SMC without its guarantee, in that order.

    Parameters
    ----------
    result : SimulationResult
        The run.
    summary : TrackingSummary, optional
        ``result.summary()`` when the caller has it already (it is computed otherwise).
    smc : SMCGains or None
        The sliding-mode guarantee (:func:`vdesign.assemble.smc_robustness`); None for another controller.

    Returns
    -------
    tuple of VdesignWarning
        Empty for a clean run.
    """
    summary = result.summary() if summary is None else summary
    found: list[VdesignWarning] = []
    if result.ok:
        from vdesign.cavitation import diagnose

        note = diagnose(result).message()  # which chamber, when, how long, the charge to set (vdesign.cavitation)
        if note:
            found.append(CavitationWarning(f"the cylinder does not follow the pump: {note}"))
    elif summary.cavitation_pct > CAVITATION_LIMIT_PCT:
        found.append(CavitationWarning(
            f"a chamber is at the vapour pressure in {summary.cavitation_pct:.3g} % of samples: the cylinder does "
            "not follow the pump (raise [circuit] charge_pressure)"
        ))  # fmt: skip
    if summary.saturated_pct > SATURATED_LIMIT_PCT:
        found.append(SaturationWarning(
            f"the stator command is saturated in {summary.saturated_pct:.3g} % of samples: the duty needs more "
            "flow than the pump gives (larger pump, smaller amplitude or frequency)"
        ))  # fmt: skip
    missed = getattr(summary, "extra", {}).get("missed_steps", 0.0)
    if missed > 0.0:
        found.append(MissedStepsWarning(
            f"the swashplate stepper missed {missed:.0f} steps (the swashplate moment, velocity-control paper eqs "
            "10-14, exceeded its holding torque): its angle is not the driver's count ([swashplate] holding_torque, "
            "max_acceleration)"
        ))  # fmt: skip
    if smc is not None and not smc.robust:
        found.append(RobustnessWarning(smc.warning()))
    return tuple(found)


def drive_warnings(drive: Any) -> tuple[VdesignWarning, ...]:
    """A motor whose catalogue entry gives no peak torque: the torque at ``p_max`` is not checked against it.

    Parameters
    ----------
    drive : DriveResult or None
        The drive of a check or a design.

    Returns
    -------
    tuple of VdesignWarning
    """
    if drive is None or drive.motor is None or drive.peak_checked:
        return ()
    return (DriveWarning(f"the catalogue gives no peak torque for {drive.motor.name}: the torque at p_max "
                         f"({drive.torque_limit:.3g} N m) is not checked against it"),)  # fmt: skip


def design_warnings(verification: Any, robust: Any = None, drive: Any = None,
                    motor_required: bool = False) -> tuple[VdesignWarning, ...]:  # fmt: skip
    """Warnings of a sized design: its SMC guarantee, its verification, its robust target and its motor.

    In that order: an SMC whose robustness is not guaranteed, a verification that did not pass, a robust
    design short of its target, a motor whose peak torque is not checked, a design no catalogue motor drives.

    Parameters
    ----------
    verification : VerifyResult or None
        The closed-loop check of the best design (None when it did not run).
    robust : RobustDesign, optional
        With ``[design] robust``: the nominal and robust designs.
    drive : DriveResult, optional
        The best design's drive.
    motor_required : bool
        ``[design] motor = "catalogue"``: a design no catalogue motor drives is a warning.

    Returns
    -------
    tuple of VdesignWarning
    """
    found: list[VdesignWarning] = []
    if verification is not None:
        if verification.smc is not None and not verification.smc.robust:
            found.append(RobustnessWarning(verification.smc.warning()))
        if not verification.passed:
            found.append(VerificationWarning(
                f"the chosen design failed verification: {verification.failure_reason()}"
            ))  # fmt: skip
    if robust is not None and not robust.passed:
        found.append(VerificationWarning(f"the robust design ({robust.method}) falls short: {robust.shortfall()}"))
    if drive is not None:
        found.extend(drive_warnings(drive))
        if motor_required and not drive.fits:
            found.append(DriveWarning(f"the chosen design has no motor: {drive.reason}"))
    return tuple(found)


def sweep_warnings(result: Any, objectives: Any) -> tuple[VdesignWarning, ...]:
    """Objectives that do not conflict over the sweep (its Pareto front is one design).

    Parameters
    ----------
    result : SweepResult
        The sweep.
    objectives : sequence of str
        The Pareto objectives (empty: no front, no warning).

    Returns
    -------
    tuple of VdesignWarning
    """
    if not objectives:
        return ()
    return tuple(
        ObjectivesWarning(f"the objectives do not conflict ({note}): the front is one design")
        for note in result.conflict_free()
    )


def robust_warnings(plan: Any) -> tuple[VdesignWarning, ...]:
    """Uncertain inputs that move no margin of ``vdesign check`` over their range.

    Parameters
    ----------
    plan : RobustPlan
        The plan of the robustness run (:func:`vdesign.batch.robust.plan_robust`).

    Returns
    -------
    tuple of VdesignWarning
    """
    return tuple(
        InertInputWarning(
            f"{path} moves no margin of vdesign check over its range (does [requirements] "
            "override it? only --verify reads it?)"
        )  # fmt: skip
        for path in plan.inert
    )
