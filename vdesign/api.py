"""The Python API: every CLI command as a function returning a typed result.

``import vdesign as vd`` gives these names (loaded on first use, so ``vdesign --help`` stays fast). Each
function takes a :class:`~vdesign.study.Study` (from :func:`load_study`, :meth:`Study.from_dict` or
:meth:`Study.with_changes`) and returns a result whose attributes are SI and whose ``to_frame()`` is the table
the CLI writes, in that CSV's engineering units (column names in :mod:`vdesign.glossary`).

=====================  =======================================  ============================================
function               returns                                  ``to_frame()`` is
=====================  =======================================  ============================================
:func:`load_study`     :class:`~vdesign.study.Study`            --
:func:`pump_report`    :class:`PumpResult`                      ``pump_summary.csv``
:func:`simulate`       :class:`~vdesign.simulation.SimulationResult`  ``trajectory.csv``
:func:`design`         :class:`DesignOutcome`                   ``design.csv``
:func:`check`          :class:`~vdesign.sizing.table.CheckResult`   ``check.csv``
:func:`efficiency`     :class:`~vdesign.comparison.EfficiencyResult`  ``efficiency.csv``
:func:`response`       :class:`~vdesign.freqresp.FrequencyResponse`  ``response.csv``
:func:`sweep`          :class:`~vdesign.batch.sweep.SweepResult`   ``sweep.csv`` (``pareto_frame()``: pareto.csv)
:func:`identify`       :class:`IdentifyOutcome`                 ``fit.csv``
:func:`drive`          :class:`~vdesign.sizing.drive.DriveResult`      ``drive.csv``
:func:`robust`         :class:`~vdesign.batch.robust.RobustResult`     ``robust.csv`` (``yield_frame()``: yield.csv)
:func:`export`         :class:`ExportOutcome`                   -- (``pump.dxf``, the drawing)
:func:`report`         :class:`ReportOutcome`                   -- (``report.html`` of a run folder)
=====================  =======================================  ============================================

Options after the study are keyword-only (``vd.design(study, verify=False)``). Every result has a short
``repr`` (and a table in a notebook), ``.warnings`` (the diagnostics the CLI prints after ``warning:``, as
:class:`~vdesign.errors.VdesignWarning` instances, also issued through :mod:`warnings`) and ``.defaults_used``
(the stated-rule defaults the run took). Bad input raises a :class:`~vdesign.errors.VdesignError`.

Dotted study keys: ``study.with_changes({"requirements.bore": "25 mm"})`` (a mapping, since a Python keyword
cannot hold a dot) or ``study.with_changes(requirements__bore="25 mm")`` (``__`` for the dot); values are
written as in a study file, a bare number is SI.

Examples
--------
>>> import vdesign as vd
>>> pump = {"stator_radius": "20 mm", "rotor_radius": "18 mm", "vane_width": "1.5 mm", "depth": "12 mm",
...         "vane_count": 6, "max_offset": "0.8 mm", "speed": "1500 rpm", "rated_pressure": "20 bar"}
>>> study = vd.Study.from_dict({"fluid": {"preset": "iso-vg-32"}, "pump": pump}, name="mine")  # every key is mine
>>> pump = vd.pump_report(study)
>>> round(pump.max_flow * 6e4, 3) == round(float(pump.to_frame()["max_flow_L_min"].iloc[0]), 3)  # SI vs CSV
True
"""

from __future__ import annotations

import math
import tempfile
import warnings as _warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from vdesign import glossary
from vdesign.display import Displayed
from vdesign.errors import VdesignError, VdesignWarning
from vdesign.sizing.solve import InfeasibleRequirement
from vdesign.study import Study, StudyError, load_study

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from vdesign.batch.robust import RobustResult
    from vdesign.batch.sweep import SweepResult
    from vdesign.comparison import EfficiencyResult
    from vdesign.drawing import PartGeometry
    from vdesign.freqresp import FrequencyResponse
    from vdesign.pumpsheet import PumpReport
    from vdesign.simulation import SimulationResult
    from vdesign.sizing.drive import DriveResult
    from vdesign.sizing.robust import RobustDesign
    from vdesign.sizing.solve import DesignResult
    from vdesign.sizing.table import CheckResult
    from vdesign.sizing.verify import VerifyResult
    from vdesign.sysid.run import IdentifyResult

__all__ = [
    "Study",
    "load_study",
    "pump_report",
    "simulate",
    "design",
    "check",
    "efficiency",
    "response",
    "sweep",
    "identify",
    "drive",
    "robust",
    "export",
    "report",
    "PumpResult",
    "DesignOutcome",
    "IdentifyOutcome",
    "ExportOutcome",
    "ReportOutcome",
    "InfeasibleRequirement",
    "VdesignError",
    "VdesignWarning",
]


def _study(study: Any, command: str) -> Study:
    """``study`` when it is a :class:`Study`; anything else is one :class:`StudyError` saying what to pass."""
    if isinstance(study, Study):
        return study
    raise StudyError(
        f"vd.{command}: expected a Study (vd.load_study(path) or vd.Study.from_dict(mapping)), got "
        f"{type(study).__name__}"
    )


def _issued(
    result: Any, found: tuple[VdesignWarning, ...] = (), defaults: tuple[str, ...] = (), stacklevel: int = 3
) -> Any:
    """``result`` carrying its diagnostics and defaults; each warning is also issued (:func:`warnings.warn`).

    ``stacklevel`` points the warning at the line that called the API function.
    """
    for warning in found:
        _warnings.warn(warning, stacklevel=stacklevel)
    if not found and not defaults:
        return result
    return replace(result, warnings=tuple(found), defaults_used=tuple(defaults))


def _si(row: Any, column: str) -> float:
    """A CSV cell back in SI (the inverse of :func:`vdesign.glossary.to_column_unit`); NaN when absent."""
    from vdesign.glossary import SI_FACTOR, unit_of

    if column not in row:
        return math.nan
    suffix = unit_of(column)
    return float(row[column]) / (SI_FACTOR[suffix] if suffix else 1.0)


# ----------------------------------------------------------------------------------------------------- pump
@dataclass(frozen=True, repr=False)
class PumpResult(Displayed):
    """The study's pump at its rated pressure (``vdesign pump``).

    Attributes
    ----------
    displacement : float
        Geometric displacement at maximum offset [m^3/rev].
    pump_constant : float
        ``k_p = dQ/dx`` [m^2/s] (thesis eq 3-1).
    max_flow : float
        Ideal flow at maximum offset [m^3/s].
    leakage : float
        Internal leakage per pressure difference [m^3/(s Pa)].
    volumetric_efficiency, mechanical_efficiency : float
        At the rated pressure and maximum offset [-] (fractions).
    shaft_torque : float
        At the rated pressure and maximum offset [N m].
    ripple : float
        Peak-to-peak flow ripple over mean flow [-].
    stator_force : float
        Pressure force on the stator ring at the rated pressure [N].
    mass : float
        Estimated pump mass [kg].
    rated_pressure : float
        The pressure the numbers refer to [Pa].
    report : PumpReport
        The tables (summary, curve, ripple) in CSV units, and the plot.
    warnings : tuple of VdesignWarning
        Diagnostics of the run (as the CLI prints them after ``warning:``).
    defaults_used : tuple of str
        The stated-rule defaults the run took (``key = value unit (rule)``).
    """

    displacement: float
    pump_constant: float
    max_flow: float
    leakage: float
    volumetric_efficiency: float
    mechanical_efficiency: float
    shaft_torque: float
    ripple: float
    stator_force: float
    mass: float
    rated_pressure: float
    report: PumpReport
    warnings: tuple[VdesignWarning, ...] = ()
    defaults_used: tuple[str, ...] = ()

    def _display_items(self) -> dict[str, Any]:
        return {
            "displacement_cm3_rev": glossary.to_unit(self.displacement, "_cm3_rev"),
            "max_flow_L_min": glossary.to_unit(self.max_flow, "_L_min"),
            "rated_pressure_bar": glossary.to_unit(self.rated_pressure, "_bar"),
            "mass_kg": self.mass,
        }

    def to_frame(self) -> pd.DataFrame:
        """``pump_summary.csv``: one row, engineering units (``displacement_cm3_rev``, ``max_flow_L_min``, ...)."""
        return self.report.summary.copy()


def pump_report(study: Study) -> PumpResult:
    """Pump summary, flow curve and ripple of the study's ``[pump]`` at ``[pump] rated_pressure`` (``vdesign pump``).

    Parameters
    ----------
    study : Study
        A pump-cylinder or valve-cylinder study (vane or piston pump).

    Returns
    -------
    PumpResult
        SI attributes; ``to_frame()`` is ``pump_summary.csv``.

    Raises
    ------
    VdesignError
        A study that is not a :class:`Study`, or a pump geometry that cannot exist (``GeometryError``).

    Examples
    --------
    >>> vd.pump_report(vd.load_study("studies/prototype.toml")).max_flow  # doctest: +SKIP
    """
    study = _study(study, "pump_report")
    from vdesign.diagnostics import defaults_for
    from vdesign.pumpsheet import pump_report as _report

    report = _report(study)
    row = report.summary.iloc[0]
    result = PumpResult(
        displacement=_si(row, "displacement_cm3_rev"),
        pump_constant=_si(row, "pump_constant_m2_s"),
        max_flow=_si(row, "max_flow_L_min"),
        leakage=_si(row, "leakage_L_min_bar"),
        volumetric_efficiency=_si(row, "volumetric_efficiency_pct"),
        mechanical_efficiency=_si(row, "mechanical_efficiency_pct"),
        shaft_torque=_si(row, "shaft_torque_Nm"),
        ripple=_si(row, "ripple_pct"),
        stator_force=_si(row, "stator_force_N"),
        mass=_si(row, "mass_kg"),
        rated_pressure=report.rated_pressure,
        report=report,
    )
    return _issued(result, (), defaults_for(study, "pump"))


# ----------------------------------------------------------------------------------------------- simulate
def simulate(study: Study) -> SimulationResult:
    """Closed-loop simulation of the study's trajectory (``vdesign simulate``).

    Parameters
    ----------
    study : Study
        With a ``[trajectory]`` (and the plant and controller sections it runs).

    Returns
    -------
    SimulationResult
        ``time`` [s], ``states`` [SI], ``offset_command`` [m], ``outputs`` and ``energy`` [SI, J] per control
        sample; ``summary()`` the tracking and energy numbers; ``to_frame()`` is ``trajectory.csv``;
        ``warnings`` (cavitation, saturation, missed steps, an SMC without its guarantee) and ``defaults_used``.

    Raises
    ------
    VdesignError
        A study that cannot be simulated (one line naming the key).

    Examples
    --------
    >>> vd.simulate(vd.load_study("studies/prototype.toml")).summary().max_error_mm  # doctest: +SKIP
    """
    study = _study(study, "simulate")
    from vdesign.assemble import setup_from_study, smc_robustness
    from vdesign.diagnostics import defaults_for, simulation_warnings
    from vdesign.simulation import simulate as simulate_setup

    setup = setup_from_study(study)  # as vdesign.assemble.run_study, keeping the setup for the SMC guarantee
    smc = smc_robustness(study, setup.plant, setup.params, setup.controller)
    result = simulate_setup(setup)
    return _issued(result, simulation_warnings(result, smc=smc), defaults_for(study, "simulate"))


# ------------------------------------------------------------------------------------------------- design
@dataclass(frozen=True, repr=False)
class DesignOutcome(Displayed):
    """A sized pump (``vdesign design``): the best geometry, every vane (or piston) count, the closed-loop check.

    Attributes
    ----------
    count : int
        Vanes N of the best design, or its pistons for a piston pump [-].
    stator_radius, rotor_radius, vane_width, depth, max_offset : float
        Best vane-pump geometry R, r, W, L and travel x_max [m]; NaN for a piston pump.
    bore : float
        Cylinder bore [m].
    mass : float
        Estimated pump mass [kg].
    envelope : float
        Package volume [m^3].
    input_energy : float
        Shaft energy per duty cycle (loss model) [J].
    binding : tuple of str
        Constraints and bounds active at the optimum.
    result : DesignResult
        Every vane count (``rows``), sensitivities, the requirement.
    verification : VerifyResult or None
        The closed-loop check of the best design (None with ``verify=False``).
    best_study : Study
        The input study with the best pump in ``[pump]`` (as ``design_best.toml``): simulate it, check it, sweep it.
    robust : RobustDesign or None
        With ``[design] robust``: the nominal and the robust design side by side (``robust.to_frame()`` is
        ``robust_design.csv``); the outcome's geometry is the robust one.
    pump : {"vane", "piston"}
        The pump sized.
    piston_diameter, pitch_radius, max_angle, speed : float
        Best piston-pump geometry d, R [m], largest swash angle a_max [rad] and shaft speed [rad/s]; NaN for a
        vane pump (its speed is the requirement's).
    warnings : tuple of VdesignWarning
        Diagnostics of the run (as the CLI prints them after ``warning:``).
    defaults_used : tuple of str
        The stated-rule defaults the run took (``key = value unit (rule)``).
    """

    count: int
    stator_radius: float
    rotor_radius: float
    vane_width: float
    depth: float
    max_offset: float
    bore: float
    mass: float
    envelope: float
    input_energy: float
    binding: tuple[str, ...]
    result: DesignResult
    verification: VerifyResult | None
    best_study: Study
    robust: RobustDesign | None = None
    pump: str = "vane"
    piston_diameter: float = math.nan
    pitch_radius: float = math.nan
    max_angle: float = math.nan
    speed: float = math.nan
    warnings: tuple[VdesignWarning, ...] = ()
    defaults_used: tuple[str, ...] = ()

    def _display_items(self) -> dict[str, Any]:
        verification = "not run" if self.verification is None else "passed" if self.passed else "failed"
        return {
            "pump": f"{self.pump} N={self.count}",
            "bore_mm": glossary.to_unit(self.bore, "_mm"),
            "mass_kg": self.mass,
            "input_energy_J": self.input_energy,
            "binding": self.binding,
            "verification": verification,
        }

    @property
    def passed(self) -> bool:
        """The closed-loop verification passed (False when it did not run)."""
        return self.verification is not None and self.verification.passed

    def to_frame(self) -> pd.DataFrame:
        """``design.csv``: a row per vane count, geometry [mm], ``mass_kg``, margins [%], ``binding``."""
        return self.result.to_frame()

    def sensitivity_frame(self) -> pd.DataFrame:
        """``sensitivity.csv``: objective change per unit of each binding limit, parameter or bound."""
        return self.result.sensitivity_frame()


def design(study: Study, *, verify: bool = True) -> DesignOutcome:
    """Size a vane or piston pump to the study's ``[requirements]`` (every count of ``[design]``), then verify it.

    Parameters
    ----------
    study : Study
        With a ``[requirements]`` section.
    verify : bool
        Run the closed-loop verification of the best design on the duty.

    Returns
    -------
    DesignOutcome
        The best geometry [m], mass [kg], the table of every count; ``warnings`` (a verification that did not
        pass, an SMC without its guarantee, a robust design short of its target) and ``defaults_used``.

    Raises
    ------
    vdesign.sizing.InfeasibleRequirement
        No geometry meets the requirement (the message names the most violated constraint).
    VdesignError
        A study without ``[requirements]`` or with a key the design cannot use.

    Examples
    --------
    >>> vd.design(vd.load_study("studies/prototype_design.toml"), verify=False).mass  # doctest: +SKIP
    """
    study = _study(study, "design")
    from vdesign.sizing import run_design, run_verification
    from vdesign.sizing.requirements import design_pump
    from vdesign.sizing.verify import best_study

    if design_pump(study) == "piston":
        return _piston_outcome(study, verify)
    robust = None
    if study.design is not None and study.design.robust != "none":
        from vdesign.sizing.robust import run_robust_design

        robust = run_robust_design(study)  # [design] robust: the robust design is the outcome
        result = robust.robust
        study = robust.study if robust.study is not None else study  # with the charge and motor it fixed
    elif study.design is not None and study.design.method == "codesign":
        from vdesign.sizing.codesign import run_codesign

        codesign = run_codesign(study, verify=False)  # the co-designed pump and gains are the outcome
        if not codesign.accepted:
            raise InfeasibleRequirement(f"the co-design was not certified: {codesign.reason()}")
        result, study = codesign.result, codesign.study
    else:
        result = run_design(study)
    best = result.best
    assert best.point is not None  # run_design raises when no vane count is accepted
    p = best.point
    verification = run_verification(result, study) if verify else None
    outcome = DesignOutcome(
        count=best.count,
        stator_radius=float(p.R),
        rotor_radius=float(p.r),
        vane_width=float(p.W),
        depth=float(p.L),
        max_offset=float(p.x_max),
        bore=float(p.bore),
        mass=float(best.mass),
        envelope=float(best.envelope),
        input_energy=float(best.input_energy),
        binding=tuple(best.binding),
        result=result,
        verification=verification,
        best_study=best_study(result, study),
        robust=robust,
    )
    return _design_issued(outcome, study)


def _design_issued(outcome: DesignOutcome, study: Study) -> DesignOutcome:
    """``outcome`` with the warnings and defaults ``vdesign design`` prints (:mod:`vdesign.diagnostics`)."""
    from vdesign.diagnostics import defaults_for, design_warnings

    found = design_warnings(outcome.verification, outcome.robust)
    return _issued(outcome, found, defaults_for(study, "design"), stacklevel=4)


def _piston_outcome(study: Study, verify: bool) -> DesignOutcome:
    """:func:`design` of a ``[design] pump = "piston"`` study (:class:`vdesign.sizing.piston.PistonDesign`)."""
    from vdesign.sizing import run_design, run_verification
    from vdesign.sizing.piston import PistonDesignResult
    from vdesign.sizing.verify import best_study

    if study.design is not None and study.design.robust != "none":
        from vdesign.study import StudyError

        raise StudyError("design.robust: robust sizing backs off the vane pump's NLP; a piston design is nominal "
                         "(check a piston design's yield with vdesign robust)")  # fmt: skip
    result = run_design(study)
    assert isinstance(result, PistonDesignResult)  # [design] pump = "piston"
    best = result.best
    p = result.point_of(best)
    nan = math.nan
    outcome = DesignOutcome(
        count=best.count,
        stator_radius=nan,
        rotor_radius=nan,
        vane_width=nan,
        depth=nan,
        max_offset=nan,
        bore=float(p.bore),
        mass=float(best.mass),
        envelope=float(best.envelope),
        input_energy=float(best.input_energy),
        binding=tuple(best.binding),
        result=result,
        verification=run_verification(result, study) if verify else None,
        best_study=best_study(result, study),
        pump="piston",
        piston_diameter=float(p.piston_diameter),
        pitch_radius=float(p.pitch_radius),
        max_angle=float(p.max_angle),
        speed=float(p.speed),
    )
    return _design_issued(outcome, study)


# -------------------------------------------------------------------------------------- check, efficiency
def check(study: Study, *, motors: str | Path | None = None) -> CheckResult:
    """Every requirement constraint of the study's ``[pump]``, vane or piston, and its drive (``vdesign check``).

    Parameters
    ----------
    study : Study
        With a ``[pump]`` geometry and ``[requirements]``.
    motors : path, optional
        Motor catalogue CSV (:func:`vdesign.sizing.drive.load_motors`); the bundled one when None.

    Returns
    -------
    CheckResult
        ``rows`` (value and limit in each row's display unit, ``margin`` a fraction), ``point`` [m], ``ok``,
        ``failed``; ``to_frame()`` is ``check.csv`` (``margin_pct`` in percent); ``warnings`` (a motor whose
        peak torque the catalogue does not give) and ``defaults_used``.

    Raises
    ------
    VdesignError
        A study the check cannot read, or a motor catalogue that is not one (``MotorError``).

    Examples
    --------
    >>> vd.check(vd.load_study("studies/prototype.toml")).failed  # doctest: +SKIP
    """
    study = _study(study, "check")
    from vdesign.diagnostics import defaults_for, drive_warnings
    from vdesign.sizing import run_check

    result = run_check(study, motors)
    return _issued(result, drive_warnings(result.drive), defaults_for(study, "check"))


def efficiency(study: Study) -> EfficiencyResult:
    """Pump-controlled versus valve-controlled energy at each ``[efficiency]`` frequency (``vdesign efficiency``).

    Parameters
    ----------
    study : Study
        With an ``[efficiency]`` section.

    Returns
    -------
    EfficiencyResult
        ``points`` (energies [J], frequency [Hz], amplitude [m]); ``to_frame()`` is ``efficiency.csv``;
        ``defaults_used``.

    Raises
    ------
    VdesignError
        A study the comparison cannot run.

    Examples
    --------
    >>> vd.efficiency(vd.load_study("studies/efficiency_thesis.toml")).to_frame()  # doctest: +SKIP
    """
    study = _study(study, "efficiency")
    from vdesign.comparison import run_efficiency
    from vdesign.diagnostics import defaults_for

    return _issued(run_efficiency(study), (), defaults_for(study, "efficiency"))


def response(study: Study, *, frequencies: Any = None, amplitude: float | None = None) -> FrequencyResponse:
    """Closed-loop frequency response, stepped sine beside the linear model's (``vdesign response``).

    Parameters
    ----------
    study : Study
        A closed-loop study (a pump-cylinder or valve-cylinder plant and its controller).
    frequencies : sequence of float, optional
        Sine frequencies [Hz]; default around the linear model's bandwidth
        (:func:`vdesign.freqresp.default_frequencies`).
    amplitude : float, optional
        Sine amplitude [m]; default 1 % of the stroke.

    Returns
    -------
    FrequencyResponse
        ``bandwidth`` [Hz], ``phase_lag(f)`` [deg], the linear loop's margins; ``to_frame()`` is ``response.csv``.

    Raises
    ------
    VdesignError
        A non-positive frequency or amplitude, or a study the response cannot run.

    Examples
    --------
    >>> vd.response(vd.load_study("studies/pid_1hz.toml"), frequencies=[0.5, 1.0, 2.0]).bandwidth  # doctest: +SKIP
    """
    study = _study(study, "response")
    from vdesign.freqresp import measured_response

    return measured_response(study, frequencies, amplitude)


def drive(study: Study, *, motors: str | Path | None = None) -> DriveResult:
    """Shaft torque and power of the study's vane pump over the duty and at ``p_max``, and the motor for it.

    Parameters
    ----------
    study : Study
        With a vane ``[pump]``.
    motors : path, optional
        Motor catalogue CSV (:func:`vdesign.sizing.motors.load_motors`); the bundled one when None.

    Returns
    -------
    DriveResult
        ``torque_rms``, ``torque_peak``, ``torque_limit`` [N m], ``power_*`` [W], ``speed`` [rad/s], ``motor``;
        ``to_frame()`` is ``drive.csv`` (written by ``vdesign check``); ``warnings`` (a peak torque not checked).

    Raises
    ------
    VdesignError
        A study the check cannot read, or a motor catalogue that is not one (``MotorError``).

    Examples
    --------
    >>> vd.drive(vd.load_study("studies/prototype.toml")).torque_rms  # doctest: +SKIP
    """
    study = _study(study, "drive")
    from vdesign.diagnostics import drive_warnings
    from vdesign.sizing import run_check

    result = run_check(study, motors).drive
    assert result is not None  # run_check always sizes the drive
    return _issued(result, drive_warnings(result))


# -------------------------------------------------------------------------------------------------- sweep
Executor = Literal["serial", "local", "dask"]


def sweep(
    study: Study,
    *,
    cases: str | Path | None = None,
    workers: int = 1,
    executor: Executor = "serial",
    scheduler: str | None = None,
    folder: str | Path | None = None,
    resume: bool = False,
) -> SweepResult:
    """Repeat the study over its ``[sweep]`` grid, epsilon schedule or a cases CSV (``vdesign sweep``).

    Parameters
    ----------
    study : Study
        With a ``[sweep]`` section (or pass ``cases``).
    cases : path, optional
        CSV of cases, dotted keys as headers (``requirements.bore [mm]``).
    workers : int
        Parallel workers [-] (``executor="local"`` or ``"dask"``).
    executor : {"serial", "local", "dask"}
        Where points run.
    scheduler : str, optional
        Dask scheduler address (``tcp://host:port``); with it the points run on that cluster.
    folder : path, optional
        Where the resumable journal is kept; a temporary folder (removed afterwards) when None.
    resume : bool
        Take the points already in ``folder``'s journal instead of running them again (``--resume``).

    Returns
    -------
    SweepResult
        ``rows`` (one dict per point, CSV units), ``counts`` by status; ``to_frame()`` is ``sweep.csv`` and
        ``pareto_frame()`` is ``pareto.csv``; ``warnings`` (objectives that do not conflict).

    Raises
    ------
    VdesignError
        A study without points, a cases file that cannot be read, an unknown executor (``ExecutorError``).

    Examples
    --------
    >>> vd.sweep(vd.load_study("studies/sweep_bore.toml")).counts  # doctest: +SKIP
    """
    study = _study(study, "sweep")
    if study.sweep is not None:
        study.sweep.need_points(study.source or study.name, cases is not None)
    from vdesign.batch.executors import make_executor
    from vdesign.batch.sweep import plan_sweep, run_sweep
    from vdesign.diagnostics import sweep_warnings

    plan = plan_sweep(study, cases)
    pool = make_executor(executor, workers, scheduler)
    try:
        with tempfile.TemporaryDirectory(prefix="vdesign-sweep-") as tmp:
            where = Path(folder) if folder is not None else Path(tmp)
            where.mkdir(parents=True, exist_ok=True)
            result = run_sweep(
                plan.base,
                plan.name,
                plan.points,
                pool,
                where,
                plan.evaluator,
                resume and folder is not None,
                plan.objectives,
                plan.senses,
                None,
                plan.chain,
                source=plan.source,
            )
    finally:
        pool.close()
    return _issued(result, sweep_warnings(result, plan.objectives))


# ------------------------------------------------------------------------------------------------- robust
def robust(
    study: Study,
    *,
    samples: int | None = None,
    method: Literal["mc", "lhs", "sobol"] | None = None,
    seed: int | None = None,
    verify: bool = False,
    workers: int = 1,
    executor: Executor = "serial",
    scheduler: str | None = None,
    folder: str | Path | None = None,
    resume: bool = False,
) -> RobustResult:
    """Sample the ``[uncertainty]`` inputs, check every sampled pump: yield, quantiles, sensitivities.

    The library run of ``vdesign robust`` (:func:`vdesign.batch.robust.plan_robust`, then
    :func:`~vdesign.batch.robust.run_robust`).

    Parameters
    ----------
    study : Study
        With an ``[uncertainty]`` section and a pump geometry.
    samples : int, optional
        Samples drawn [-]; default ``[uncertainty] samples``, else 1000.
    method : {"mc", "lhs", "sobol"}, optional
        Sampling; default ``[uncertainty] method``, else ``"lhs"``.
    seed : int, optional
        Random seed [-]; default ``[uncertainty] seed``, else 0.
    verify : bool
        Also run the closed-loop verification of every sample (slow).
    workers : int
        Parallel workers [-] (``executor="local"`` or ``"dask"``).
    executor : {"serial", "local", "dask"}
        Where samples run.
    scheduler : str, optional
        Dask scheduler address (``tcp://host:port``).
    folder : path, optional
        Where the resumable journal is kept; a temporary folder (removed afterwards) when None.
    resume : bool
        Take the samples already in ``folder``'s journal instead of checking them again (``--resume``).

    Returns
    -------
    RobustResult
        ``rows`` (one dict per sample, CSV units), ``counts`` by status; ``to_frame()`` is ``robust.csv``,
        ``yield_frame()`` ``yield.csv``; ``warnings`` (inputs that move no margin) and ``defaults_used``.

    Raises
    ------
    VdesignError
        A bad option (``samples`` below 1 or above :data:`vdesign.schema.MAX_SAMPLES`, an unknown method, a
        negative seed) or a study whose nominal pump cannot be checked.

    Examples
    --------
    >>> vd.robust(vd.load_study("studies/robust_prototype.toml"), samples=40).yield_frame()  # doctest: +SKIP
    """
    study = _study(study, "robust")
    from vdesign.batch.executors import make_executor
    from vdesign.batch.robust import check_options, plan_robust, run_robust
    from vdesign.diagnostics import robust_warnings

    check_options(samples, method, seed)
    plan = plan_robust(study, samples, method, seed, verify)
    pool = make_executor(executor, workers, scheduler)
    try:
        with tempfile.TemporaryDirectory(prefix="vdesign-robust-") as tmp:
            where = Path(folder) if folder is not None else Path(tmp)
            where.mkdir(parents=True, exist_ok=True)
            result = run_robust(plan, pool, where, resume and folder is not None)
    finally:
        pool.close()
    return _issued(result, robust_warnings(plan), tuple(plan.defaults))


# ----------------------------------------------------------------------------------------------- identify
@dataclass(frozen=True, repr=False)
class IdentifyOutcome(Displayed):
    """An identified plant (``vdesign identify``).

    Attributes
    ----------
    method : str
        ``"pem"`` or ``"subspace"``.
    fit : dict of str to float
        Validation FIT per output column [%] (100 is a perfect fit).
    parameters : dict of str to float
        pem: the identified values by dotted study key (``"fluid.effective_bulk_modulus"``) [SI]; subspace: empty.
    order : int or None
        subspace: the chosen model order; pem: None.
    sample_time : float
        Of the log [s].
    result : IdentifyResult
        The full result (model, residual tests, the compared signals).
    warnings : tuple of VdesignWarning
        Diagnostics of the run (as the CLI prints them after ``warning:``).
    defaults_used : tuple of str
        The stated-rule defaults the run took (``key = value unit (rule)``).
    """

    method: str
    fit: dict[str, float]
    parameters: dict[str, float]
    order: int | None
    sample_time: float
    result: IdentifyResult
    warnings: tuple[VdesignWarning, ...] = ()
    defaults_used: tuple[str, ...] = ()

    def _display_items(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "fit_pct": {k: round(v, 2) for k, v in self.fit.items()},
            "parameters": len(self.parameters),
            "order": self.order,
            "sample_time_s": self.sample_time,
            "failures": self.result.failures(),
        }

    def to_frame(self) -> pd.DataFrame:
        """``fit.csv``: pem, a row per segment then per parameter; subspace, a row per candidate order."""
        return self.result.fit_frame()

    def model_toml(self) -> str:
        """``model.toml``: pem, the identified study sections with units; subspace, the state-space matrices."""
        return self.result.model_toml()

    def apply(self, study: Study) -> Study:
        """``study`` with the identified pem parameters set (SI numbers); subspace: use ``model.toml``.

        Parameters
        ----------
        study : Study
            The rig study the parameters belong to.

        Returns
        -------
        Study
            A copy with each identified ``section.key`` set.

        Raises
        ------
        VdesignError
            For a subspace model, which is a plant of its own rather than study values.
        """
        if self.method != "pem":
            raise VdesignError("identify: a subspace model is a [plant] type = 'statespace' of its own (model.toml)")
        return study.with_changes(dict(self.parameters))


def identify(
    data: str | Path,
    *,
    method: Literal["pem", "subspace"] = "pem",
    study: Study | None = None,
    order: int | Literal["auto"] = "auto",
    inputs: list[str] | None = None,
    outputs: list[str] | None = None,
    integrating: bool = False,
) -> IdentifyOutcome:
    """Identify a plant from a rig log CSV with a ``time_s`` column (``vdesign identify``).

    Parameters
    ----------
    data : path
        The log.
    method : {"pem", "subspace"}
        Gray-box prediction error (needs ``study``: the rig's known values and initial guesses) or black-box
        subspace.
    study : Study, optional
        pem: the rig study.
    order : int or "auto"
        subspace: the model order [-].
    inputs, outputs : list of str, optional
        Log columns (default: the method's).
    integrating : bool
        subspace: the plant integrates; keep orders with poles at ``|z| >= 1``.

    Returns
    -------
    IdentifyOutcome
        The validation FIT per output [%], the identified parameters [SI]; ``to_frame()`` is ``fit.csv``.

    Raises
    ------
    VdesignError
        A log that cannot be read (``DataError``), an unknown method, a pem run without its study.

    Examples
    --------
    >>> vd.identify("rig.csv", method="subspace").fit  # doctest: +SKIP
    """
    from vdesign.sysid import run_identify
    from vdesign.sysid.pem import PARAMETERS

    if study is not None and not isinstance(study, (Study, str, Path)):
        _study(study, "identify")
    if method not in ("pem", "subspace"):
        raise VdesignError(f"vd.identify: method must be 'pem' or 'subspace', got {method!r}")
    result = run_identify(
        Path(data), method, study, order=order, inputs=inputs, outputs=outputs, integrating=integrating
    )
    parameters: dict[str, float] = {}
    if result.pem is not None:
        for name, value in zip(result.pem.names, result.pem.values, strict=True):
            spec = PARAMETERS[name]
            parameters[f"{spec.section}.{spec.key}"] = float(value)
    return IdentifyOutcome(
        method=method,
        fit={n: float(f) for n, f in zip(result.output_names, result.fit_pct, strict=True)},
        parameters=parameters,
        order=result.subspace.order if result.subspace is not None else None,
        sample_time=float(result.log.dt),
        result=result,
    )


# --------------------------------------------------------------------------------------------- export, report
@dataclass(frozen=True, repr=False)
class ExportOutcome(Displayed):
    """The outline drawing of a vane pump (``vdesign export``).

    Attributes
    ----------
    path : Path
        The DXF file written (R2013, millimetres, 1:1).
    geometry : PartGeometry
        The drawn dimensions [m] (:class:`vdesign.drawing.PartGeometry`).
    warnings : tuple of VdesignWarning
        Diagnostics of the run (none today).
    defaults_used : tuple of str
        The stated-rule defaults the run took (none today).
    """

    path: Path
    geometry: PartGeometry
    warnings: tuple[VdesignWarning, ...] = ()
    defaults_used: tuple[str, ...] = ()

    def _display_items(self) -> dict[str, Any]:
        g = self.geometry
        return {
            "path": str(self.path),
            "stator_radius_mm": glossary.to_unit(g.R, "_mm"),
            "rotor_radius_mm": glossary.to_unit(g.r, "_mm"),
            "vane_count": g.N,
        }


def export(study: Study, path: str | Path, *, fmt: Literal["dxf"] = "dxf") -> ExportOutcome:
    """Outline drawings of the study's vane pump: stator ring, rotor with slots, vane, port plate (``vdesign export``).

    Parameters
    ----------
    study : Study
        With a vane ``[pump]`` geometry.
    path : path
        The drawing file to write (its folder must exist).
    fmt : {"dxf"}
        Drawing format.

    Returns
    -------
    ExportOutcome
        The path written and the drawn dimensions [m].

    Raises
    ------
    VdesignError
        A format other than dxf, or a pump that cannot be drawn (``ExportError``, ``GeometryError``).

    Examples
    --------
    >>> vd.export(vd.load_study("out/prototype_design/design_best.toml"), "pump.dxf").geometry.N  # doctest: +SKIP
    """
    study = _study(study, "export")
    if fmt != "dxf":
        raise VdesignError(f"vd.export: fmt must be 'dxf', got {fmt!r}")
    from vdesign.drawing import part_geometry, write_dxf

    geometry = part_geometry(study)  # bad geometry fails before the file is written
    return ExportOutcome(path=write_dxf(study, path), geometry=geometry)


@dataclass(frozen=True, repr=False)
class ReportOutcome(Displayed):
    """The HTML report of a run folder (``vdesign report``).

    Attributes
    ----------
    path : Path
        ``report.html`` in the folder.
    notes : tuple of str
        What settling the folder did (a commit a killed run left, completed or undone).
    warnings : tuple of VdesignWarning
        Diagnostics of the run (none today).
    defaults_used : tuple of str
        The stated-rule defaults the run took (none today).
    """

    path: Path
    notes: tuple[str, ...] = ()
    warnings: tuple[VdesignWarning, ...] = ()
    defaults_used: tuple[str, ...] = ()

    def _display_items(self) -> dict[str, Any]:
        return {"path": str(self.path), "notes": len(self.notes)}


def report(folder: str | Path) -> ReportOutcome:
    """Render a run folder's tables and plots into one HTML page, ``report.html`` in the folder (``vdesign report``).

    Parameters
    ----------
    folder : path
        An output folder of a vdesign run (with its ``manifest.json``).

    Returns
    -------
    ReportOutcome
        The page's path and the notes of settling the folder.

    Raises
    ------
    VdesignError
        A folder that is not a run's (``ReportError``) or cannot be written (``OutputError``).

    Examples
    --------
    >>> vd.report("out/prototype").path  # doctest: +SKIP
    """
    from vdesign.htmlreport import render_report
    from vdesign.io import settle_folder

    notes = tuple(settle_folder(folder))  # a commit a killed run left: the page shows whole runs
    return ReportOutcome(path=render_report(folder), notes=notes)
