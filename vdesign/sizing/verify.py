"""Prove the chosen design: write it as a complete study and run it closed loop on the duty cycle.

:func:`write_best_study` writes ``design_best.toml``: every section of the input study, quantities as strings
with units, the ``[pump]`` geometry replaced by the best design (and the ``[cylinder]`` bore, when the bore
was a variable), ``[stator] travel`` set to the design's ``x_max``, ``[trajectory]`` set to the duty sine
(faded in over one period, or the study's ``rise_time``, then five cycles, at least 1 s) and ``[simulation]
metrics_start`` to the end of the fade-in, so that ``vdesign simulate``, ``vdesign efficiency``, ``vdesign pump``
and ``vdesign check`` accept it.
:func:`run_verification` reads that text back through the strict study parser, simulates it with the study's
controller (SMC by default) and tabulates tracking error, peak pressure, offset used and efficiency, each with
a pass/fail, and the failure criteria of the run (:mod:`vdesign.criteria`: overpressure, cavitation, chatter,
saturation; the same rules ``vdesign simulate`` fails by). Beside them each quantity the design predicts
(:data:`PREDICTED`: load pressure, peak pressure, charge, peak flow, drive torque peak and rms, natural
frequency) is put next to the verification run's value of it, with their ratio and a stated tolerance; a
prediction that misses is reported (``predictions_missed``), it does not fail the verification: the items say
whether the pump works, a missed prediction that the design's model of it is off. Each operating case
(:func:`verification_cases`: the duty's slow end for a spring load, each ``[[requirements.case]]``) is a run of its
own on ``design_best.toml`` with its trajectory and load (:func:`case_study`), a row of verify.csv with its ``case``.

Examples
--------
>>> print(format_quantity(0.017, "m"), format_quantity(183.2595714594046, "rad/s"), format_quantity(1e6, "Pa"))
"17 mm" "1750 rpm" "10 bar"
"""

from __future__ import annotations

import math
import tomllib
import typing
from dataclasses import dataclass
from dataclasses import replace as dataclasses_replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign import glossary
from vdesign.criteria import RunVerdict
from vdesign.display import Displayed
from vdesign.hydraulics.cylinder import AMBIENT_PRESSURE
from vdesign.schema import field_unit
from vdesign.sizing.problem import Params, cycle_input_energy

if TYPE_CHECKING:
    import pandas as pd
    from pydantic import BaseModel

    from vdesign.sizing.solve import DesignResult
    from vdesign.study import Study

__all__ = ["best_study_text", "write_best_study", "run_verification", "VerifyResult", "format_quantity"]

#: SI units of study fields written in the unit of their glossary column suffix (vdesign.glossary.SI_UNIT_SUFFIX);
#: the others are written in SI
_PRETTY = ("m", "Pa", "rad/s", "m^3", "m^2", "m/s^3", "m/s^2")


def _quantity(value: float, unit: str) -> str:
    """The study-file text of an SI value of a field whose SI unit is ``unit`` (9 significant digits)."""
    if unit not in _PRETTY:
        return f"{value * 1.0:.9g} {unit}"
    suffix = glossary.SI_UNIT_SUFFIX[unit]
    return f"{glossary.to_unit(value, suffix):.9g} {glossary.unit_text(suffix)}"


def format_quantity(value: float, unit: str) -> str:
    """A TOML string literal for an SI value of a field whose SI unit is ``unit`` (9 significant digits)."""
    return f'"{_quantity(value, unit)}"'


def _toml_value(value: Any, unit: str | None) -> Any:
    """A study field's value as the TOML writer takes it: quantities as strings with units, SI numbers bare."""
    if isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return _quantity(value, unit) if unit else value
    if isinstance(value, list | tuple):
        return [_toml_value(v, unit) for v in value]
    if isinstance(value, dict):
        return {str(k): _toml_value(v, None) for k, v in value.items()}
    from pydantic import BaseModel

    if isinstance(value, BaseModel):  # a sub-table, e.g. [[load.profile]]
        return _section_table(value)
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def _section_table(section: BaseModel) -> dict[str, Any]:
    table = {}
    for key, info in type(section).model_fields.items():
        value = getattr(section, key)
        if value is None or info.exclude or (key == "case" and not value):  # no [[requirements.case]]: none written
            continue
        annotation = typing.Annotated[(info.annotation, *info.metadata)] if info.metadata else info.annotation
        table[info.alias or key] = _toml_value(value, field_unit(annotation))
    return table


def _comment(text: str) -> str:
    """``text`` as one TOML comment line: control characters (newlines, tabs, ...) become spaces."""
    return "# " + "".join(c if c.isprintable() else " " for c in text)


def best_study(result: DesignResult, study: Study) -> Study:
    """The input study with the best design in ``[pump]``, its travel in ``[stator]``, the duty in ``[trajectory]``.

    The ``[pump]`` and ``[stator]`` tables are the pump type's (:meth:`DesignResult.best_pump`,
    :meth:`vdesign.sizing.piston.PistonDesignResult.best_pump`).
    """
    if result.best.point is None:
        raise ValueError("the design result has no accepted geometry")
    pump, stator, sides = result.best_pump(study)
    return _with_duty(result, study, pump, stator, sides)


def _with_duty(result: DesignResult, study: Study, pump: Any, stator: Any, sides: tuple[float, float]) -> Study:
    """The study with ``pump`` and ``stator``, the design's cylinder (``sides``: its chamber volumes), circuit,
    load and the duty as its trajectory."""
    req = result.requirements
    p = result.best.point
    assert p is not None
    cylinder = study.cylinder
    if (
        cylinder.bore is None
        or cylinder.stroke is None
        or abs(float(p.bore) - cylinder.bore) > 1e-12
        or abs(req.stroke - cylinder.stroke) > 1e-12
    ):
        # another cylinder than the study's: its chambers are the ones the design assumed (natural frequency)
        side_a, side_b = sides
        cylinder = cylinder.model_copy(
            update={
                "bore": float(p.bore),
                "rod": req.rod,
                "stroke": req.stroke,
                "piston_area": None,
                "volume_a0": side_a,
                "volume_b0": side_b,
            }
        )
    # the charge pressure is a design output unless the study gave it: the least the duty needs, rounded up to
    # 0.01 bar (vdesign.sizing.problem.required_charge)
    circuit = study.circuit
    if req.circuit.charge_pressure is None:
        charge = math.ceil(result.charge_pressure / 1e3) * 1e3
        circuit = circuit.model_copy(update={"charge_pressure": charge})
        if circuit.type == "closed":
            cylinder = cylinder.model_copy(update={"precharge": charge})
    if circuit.type != "closed" and circuit.flow_coefficient is None:
        # the check valves the design sized for the duty's piston flow a A_a 2 pi f (the charge rule's), a part
        # of the actuator: a run of design_best.toml on another trajectory keeps them
        from vdesign.hydraulics.circuit import sized_flow_coefficient

        flow = req.amplitude * float(req.areas(float(p.bore))[0]) * 2.0 * math.pi * req.frequency
        circuit = circuit.model_copy(update={"flow_coefficient": float(sized_flow_coefficient(flow))})
    # the load the requirement states is the load the verification moves
    load = study.load.model_copy(
        update={"mass": req.mass, "viscous": req.viscous, "coulomb": req.coulomb, "spring": req.spring}
    )
    cycles = 5.0
    # the duty fades in over one period (a C3 envelope: from rest, no velocity step) unless the study sets its
    # own rise_time; the metrics start when it has faded in
    period = 1.0 / req.frequency
    rise = study.trajectory.rise_time if study.trajectory.rise_time > 0.0 else period
    trajectory = study.trajectory.model_copy(
        update={
            "type": "sine",
            "amplitude": req.amplitude,
            "frequency": req.frequency,
            "duration": rise + max(cycles * period, 1.0),
            "offset": 0.0,
            "start": 0.0,
            "rise_time": rise,
        }
    )
    simulation = study.simulation.model_copy(update={"metrics_start": max(study.simulation.metrics_start, rise)})
    update = {
        "pump": pump,
        "cylinder": cylinder,
        "circuit": circuit,
        "load": load,
        "stator": stator,
        "trajectory": trajectory,
        "simulation": simulation,
    }
    design = study.design
    if design is not None and design.motors is not None and study.source and not Path(design.motors).is_absolute():
        # [design] motors is relative to the study file: the written study lives elsewhere
        motors = str((Path(study.source).parent / design.motors).resolve())
        update["design"] = design.model_copy(update={"motors": motors})
    return _with_tuned_gains(study.model_copy(update=update))


def _with_tuned_gains(chosen: Study) -> Study:
    """``chosen`` with the gains its controller runs with written into ``[controller]`` (``tuning = "auto"``
    fills the ones the study left out from the designed plant, :mod:`vdesign.control.tuning`), so that
    ``design_best.toml`` records them. A study that cannot be assembled is returned as it is: the verification
    run reports why."""
    from vdesign.assemble import controller_from_study, plant_from_study, tuning_used
    from vdesign.control.tuning import controller_gains
    from vdesign.study import StudyError

    ctl = chosen.controller
    if tuning_used(chosen) != "auto":
        return chosen
    try:
        plant, params = plant_from_study(chosen)
        gains = controller_gains(controller_from_study(chosen, plant, params))
    except (StudyError, ValueError):
        return chosen
    fields = {"lambda_" if key == "lambda" else key: float(value) for key, value in gains.items()}
    return chosen.model_copy(update={"controller": ctl.model_copy(update=fields | {"tuning": "given"})})


def _profile_files_absolute(chosen: Study, study: Study) -> Study:
    """``chosen`` with each ``[[load.profile]] file`` made absolute against ``study``'s file: the written study
    (``design_best.toml`` in the output folder, and the verification that reads it back) finds the same CSV."""
    if study.source is None or not any(p.file is not None for p in chosen.load.profile):
        return chosen
    base = Path(study.source).parent
    profiles = [
        p if p.file is None or Path(p.file).is_absolute() else p.model_copy(update={"file": str(base / p.file)})
        for p in chosen.load.profile
    ]
    return chosen.model_copy(update={"load": chosen.load.model_copy(update={"profile": profiles})})


def best_study_text(result: DesignResult, study: Study) -> str:
    """``design_best.toml`` as text: a complete study, quantities as strings with units.

    The TOML is written by ``tomli_w``, so any text of the study (a multi-line ``notes``, a tab or a control
    character in ``description``) is escaped as TOML requires and reads back unchanged.
    """
    import tomli_w

    from vdesign.schema import _SECTIONS

    chosen = _profile_files_absolute(best_study(result, study), study)
    b = result.best
    header = [
        _comment(
            f"Written by vdesign design from {study.source or study.name}: best of {result.count_name}s "
            f"{result.rows[0].count}-{result.rows[-1].count}, N = {b.count}, "
            f"{result.objective.name} = {b.objective:.6g} {result.objective.unit}"
        ),
        _comment(f"binding: {', '.join(b.binding) or 'none'}"),
        *(
            [_comment("[controller] gains: tuned to this design by vdesign.control.tuning (the study's tuning = auto)")]
            if study.controller.tuning == "auto" and chosen.controller != study.controller
            else []
        ),
    ]
    document: dict[str, Any] = {
        "name": chosen.name + "_best",
        "description": "Best design for " + (chosen.description or chosen.name),
    }
    if chosen.notes:
        document["notes"] = chosen.notes
    for name in _SECTIONS:
        section = getattr(chosen, name, None)
        if section is not None:
            document[name] = _section_table(section)
    return "\n".join(header) + "\n" + tomli_w.dumps(document)


def write_best_study(result: DesignResult, study: Study, path: str | Path) -> Path:
    """Write ``design_best.toml`` (atomically) and check it parses as a study; returns the path."""
    from vdesign.io import atomic_write_text
    from vdesign.study import parse_study

    text = best_study_text(result, study)
    parse_study(tomllib.loads(text), name=Path(path).stem)
    return atomic_write_text(path, text)


#: The failure criteria of :mod:`vdesign.criteria`, each an item ``<name>_ok`` of the verification.
CRITERIA = ("overpressure", "cavitation", "chatter", "saturation")
#: verify.csv's columns of the run's failure criteria (:meth:`vdesign.criteria.RunVerdict.to_row`).
_VERDICT_COLUMNS = (
    "peak_chamber_pressure_bar", "pressure_limit_bar", "low_pressure_pct", "low_pressure_limit_pct",
    "command_reversals_Hz", "reversal_limit_Hz", "at_travel_pct", "at_travel_limit_pct", "duty_offset_pct",
)  # fmt: skip

#: Each quantity the design predicts: its column unit, the factor from SI, and the tolerance of the simulated
#: value over the prediction (``|simulated / predicted - 1| <= tolerance``), with why:
#:
#: - ``load_pressure`` (the ``load_pressure`` constraint's peak of the duty's load force over the loaded area) and
#:   ``peak_pressure`` (the charge plus the load pressure; half of it on each side of a closed circuit): 25 %.
#:   The closed form takes the reference's force; the loop adds its tracking error's acceleration and the
#:   chamber's compression swing, which at the design's natural-frequency rule (``f_h >= 3 f``) amplifies a
#:   second-order plant's response by ``1 / (1 - (f / f_h)^2) = 1.125`` (12.5 %), the other half is the loop.
#: - ``charge`` (the charge the circuit runs at, :func:`vdesign.sizing.problem.charge_used`): 25 %. The simulated
#:   one is the low side's median pressure (a charged circuit: the supply holds it, less the check valve's
#:   cracking drop, a few tenths of a bar against a charge of about 1 bar and up) or the chambers' volume-weighted
#:   mean pressure (a closed circuit: its fluid inventory is fixed, so its mean pressure is).
#: - ``peak_flow`` (the duty's ``a A_a 2 pi f``, the flow the design sizes the pump for before its margin): 15 %,
#:   the compression flow ``C dp/dt`` at ``f_h >= 3 f`` (a ninth of the piston's flow) and the loop's error.
#: - ``torque_peak``, ``torque_rms`` (the drive, :func:`vdesign.sizing.problem.size_drive`): 10 %, the drive requirement
#:   the motor is chosen by (the motor's rms is its thermal load; 10 % is one frame size of a servo catalogue).
#: - ``natural_frequency`` (the closed form ``w_h = sqrt(B a^2 / m (1/V_a + 1/V_b))`` on the loaded side's areas):
#:   20 %, the closed form at mid-stroke and one modulus against the plant linearised at rest in its first state
#:   (chamber volumes at that position, the modulus at each chamber's pressure, the load's spring).
PREDICTED: dict[str, tuple[str, float, float]] = {
    name: (unit, glossary.factor(f"_{unit}"), tolerance)
    for name, unit, tolerance in (
        ("load_pressure", "bar", 0.25),
        ("peak_pressure", "bar", 0.25),
        ("charge", "bar", 0.25),
        ("peak_flow", "L_min", 0.15),
        ("torque_peak", "Nm", 0.10),
        ("torque_rms", "Nm", 0.10),
        ("natural_frequency", "Hz", 0.20),
    )
}


@dataclass(frozen=True)
class Prediction:
    """One quantity the design predicts beside the verification run's value of it [SI].

    Attributes
    ----------
    name : str
        A key of :data:`PREDICTED`.
    predicted, simulated : float
        The design's value and the simulation's [SI]; NaN where the design or the run gives none.
    """

    name: str
    predicted: float
    simulated: float

    @property
    def tolerance(self) -> float:
        """Allowed ``|simulated / predicted - 1|`` [-] (:data:`PREDICTED`)."""
        return PREDICTED[self.name][2]

    @property
    def ratio(self) -> float:
        """``simulated / predicted`` [-] (NaN without both)."""
        if not (math.isfinite(self.predicted) and math.isfinite(self.simulated)) or self.predicted == 0.0:
            return math.nan
        return self.simulated / self.predicted

    @property
    def ok(self) -> bool:
        """Within the tolerance; a quantity the design does not predict (NaN) is not judged."""
        if not math.isfinite(self.predicted):
            return True
        return bool(abs(self.ratio - 1.0) <= self.tolerance)  # NaN simulated: False

    def text(self) -> str:
        """``name predicted P, simulated S unit (ratio R, tolerance T %)``."""
        unit, factor, _ = PREDICTED[self.name]
        shown = glossary.unit_text(f"_{unit}")
        return (
            f"{self.name} predicted {self.predicted * factor:.4g} {shown}, simulated {self.simulated * factor:.4g} "
            f"(ratio {self.ratio:.3g}, tolerance {100 * self.tolerance:g} %)"
        )


@dataclass(frozen=True, repr=False)
class VerifyResult(Displayed):
    """Closed-loop check of the best design on its duty cycle (SI fields; ``to_frame`` in engineering units)."""

    status: str
    message: str
    rms_error: float
    max_error: float
    rms_error_pct: float
    peak_pressure: float
    peak_offset: float
    max_offset: float
    efficiency: float
    cycle_efficiency: float
    tracking_limit_pct: float
    max_pressure: float
    #: the displacement control is a swash angle [rad] (a piston pump), not a stator offset [m]
    swash: bool = False
    #: the run's failure criteria (:func:`vdesign.criteria.judge`), None when it did not run
    verdict: RunVerdict | None = None
    #: each design prediction beside its simulated value (:data:`PREDICTED` order)
    predictions: tuple[Prediction, ...] = ()
    #: the sliding-mode law's guarantee (:func:`vdesign.assemble.smc_robustness`), None for another controller
    smc: Any = None
    #: the operating case the run is of (``"duty"``: the [requirements] duty) and its kind
    case: str = "duty"
    kind: str = "sine"
    #: a case's own measure beside its target, by column (:data:`CASE_MEASURES`); empty for a duty or a stall
    measures: tuple[tuple[str, float, float], ...] = ()
    #: the runs of the operating cases (:func:`verification_cases`), each a :class:`VerifyResult` of its case
    cases: tuple[VerifyResult, ...] = ()

    @property
    def items(self) -> dict[str, bool]:
        """Pass/fail per item: the run, tracking, the pressure difference, the offset and the failure criteria of
        :mod:`vdesign.criteria` (``<criterion>_ok``)."""
        items = {
            "simulation_ok": self.status == "ok",
            "tracking_ok": bool(self.rms_error_pct <= self.tracking_limit_pct or math.isinf(self.tracking_limit_pct)),
            "pressure_ok": bool(self.peak_pressure <= self.max_pressure),
            # the simulated travel is read back from design_best.toml, written with 9 significant digits
            "offset_ok": bool(self.peak_offset <= self.max_offset * (1.0 + 1e-8)),
        }
        for name in CRITERIA:
            items[f"{name}_ok"] = self.verdict.get(name).ok if self.verdict is not None else self.status == "ok"
        if self.measures:
            items["case_ok"] = all(_measure_ok(column, value, target) for column, value, target in self.measures)
        return items

    @property
    def predictions_ok(self) -> bool:
        """Every prediction within its tolerance (reported beside the pass, not part of it: a missed prediction
        says the design's model is off, the items say whether the pump works)."""
        return not self.missed

    @property
    def missed(self) -> tuple[Prediction, ...]:
        """The predictions outside their tolerance."""
        return tuple(p for p in self.predictions if not p.ok)

    def predictions_line(self) -> str:
        """One line: each prediction that missed, predicted against simulated (empty when none missed)."""
        return "; ".join(p.text() for p in self.missed)

    @property
    def passed(self) -> bool:
        """Every item passed, the operating cases' included."""
        return all(self.items.values()) and all(c.passed for c in self.cases)

    @property
    def failed_cases(self) -> tuple[str, ...]:
        """The names of the runs that failed, the duty's (``"duty"``) and the operating cases'."""
        own = () if all(self.items.values()) else (self.case,)
        return own + tuple(c.case for c in self.cases if not c.passed)

    def _display_items(self) -> dict[str, Any]:
        return self.headline()  # the numbers the CLI prints: repr stays one line, not the arrays and tables

    def headline(self) -> dict[str, Any]:
        """Verification numbers and verdicts for the terminal."""
        head: dict[str, Any] = {
            "status": self.status,
            "rms_error_pct": self.rms_error_pct,
            "tracking_limit_pct": self.tracking_limit_pct,
            "peak_load_pressure_bar": glossary.to_unit(self.peak_pressure, "_bar"),
            "offset_used_pct": glossary.to_unit(self.peak_offset / self.max_offset, "_pct"),
        }
        head.update(self.items)
        if self.cases:
            head["cases"] = ", ".join(c.case for c in self.cases)
            head["cases_failed"] = ", ".join(self.failed_cases) or "none"
        head["pass"] = self.passed
        return head

    def smc_summary(self) -> str:
        """The terminal's line on the sliding-mode law's guarantee (empty for another controller)."""
        if self.smc is None or not math.isfinite(self.max_error):
            return ""
        bound = self.smc.precision_bound
        within = "within" if self.max_error <= bound else "OUTSIDE"
        robust = "guaranteed" if self.smc.robust else "not guaranteed"
        return (
            f"SMC precision bound 2 phi/lambda^2 = {bound * 1e3:.3g} mm, peak error {self.max_error * 1e3:.3g} mm "
            f"({within}); robustness {robust}"
        )

    def predictions_summary(self) -> str:
        """The terminal's one line on the predictions: which missed, or that all held."""
        if not self.predictions:
            return "predictions: not compared (the run did not complete)"
        if not self.missed:
            judged = [p for p in self.predictions if math.isfinite(p.predicted)]
            return f"predictions: all {len(judged)} within tolerance (verify.csv)"
        return "predictions missed: " + self.predictions_line()

    def failure_reason(self) -> str:
        """One line naming the failed items, with their numbers."""
        reasons = []
        items = self.items
        if not items["simulation_ok"]:
            reasons.append(f"simulation {self.status}: {self.message}")
        if not items["tracking_ok"]:
            reasons.append(f"rms tracking error {self.rms_error_pct:.3g} % > {self.tracking_limit_pct:.3g} %")
        if not items["pressure_ok"]:
            reasons.append(f"peak pressure {self.peak_pressure / 1e5:.3g} bar > {self.max_pressure / 1e5:.3g} bar")
        if self.verdict is not None and self.status == "ok":
            reasons.extend(c.text for c in self.verdict.criteria if not c.ok)
        if not items["offset_ok"] and self.swash:
            reasons.append(
                f"swash angle {math.degrees(self.peak_offset):.3g} deg > {math.degrees(self.max_offset):.3g} deg"
            )
        elif not items["offset_ok"]:
            reasons.append(f"offset {self.peak_offset * 1e3:.3g} mm > travel {self.max_offset * 1e3:.3g} mm")
        reasons.extend(_measure_text(column, value, target) for column, value, target in self.measures
                       if not _measure_ok(column, value, target))  # fmt: skip
        if self.cases and reasons:
            reasons = [f"case {self.case}: " + "; ".join(reasons)]
        reasons.extend(f"case {c.case}: {c.failure_reason()}" for c in self.cases if not c.passed)
        return "; ".join(reasons) or "none"

    def to_frame(self) -> pd.DataFrame:
        """One row: ``rms_error_mm``, ``max_error_mm``, ``rms_error_pct``, ``peak_load_pressure_bar``,
        ``peak_offset_mm`` (``peak_swash_angle_deg`` for a piston pump),
        ``offset_used_pct``, ``efficiency_pct``, ``cycle_efficiency_pct``, the SMC's guarantee where it runs
        (:func:`vdesign.control.tuning.robustness_columns`), the ``*_ok`` items and ``pass``."""
        import pandas as pd

        from vdesign.control.tuning import robustness_columns

        row: dict[str, Any] = {
            "status": self.verdict.status if self.verdict is not None else self.status,
            "rms_error_mm": glossary.to_unit(self.rms_error, "_mm"),
            "max_error_mm": glossary.to_unit(self.max_error, "_mm"),
            "rms_error_pct": self.rms_error_pct,
            "tracking_limit_pct": self.tracking_limit_pct,
            "peak_load_pressure_bar": glossary.to_unit(self.peak_pressure, "_bar"),
            "max_pressure_bar": glossary.to_unit(self.max_pressure, "_bar"),
            **(
                {"peak_swash_angle_deg": glossary.to_unit(self.peak_offset, "_deg")}
                if self.swash
                else {"peak_offset_mm": glossary.to_unit(self.peak_offset, "_mm")}
            ),
            "offset_used_pct": glossary.to_unit(self.peak_offset / self.max_offset, "_pct"),
            "efficiency_pct": glossary.to_unit(self.efficiency, "_pct"),
            "cycle_efficiency_pct": glossary.to_unit(self.cycle_efficiency, "_pct"),
        }
        verdict = self.verdict.to_row() if self.verdict is not None else dict.fromkeys(_VERDICT_COLUMNS, math.nan)
        row.update({k: v for k, v in verdict.items() if k != "reason"})
        by_name = {p.name: p for p in self.predictions}
        for name, (unit, factor, _) in PREDICTED.items():
            pred = by_name.get(name, Prediction(name, math.nan, math.nan))
            row[f"{name}_predicted_{unit}"] = pred.predicted * factor
            row[f"{name}_simulated_{unit}"] = pred.simulated * factor
            row[f"{name}_ratio"] = pred.ratio
            row[f"{name}_tolerance_pct"] = glossary.to_unit(pred.tolerance, "_pct")
            row[f"{name}_ok"] = pred.ok
        row.update(robustness_columns(self.smc, self.max_error))
        row.update(self.items)
        row["pass"] = self.passed
        row["predictions_ok"] = self.predictions_ok if self.predictions else False
        row["predictions_missed"] = ", ".join(p.name for p in self.missed)
        row["reason"] = self.failure_reason() if not self.passed else ""
        row["message"] = self.message
        if not self.cases and self.case == "duty":
            return pd.DataFrame([row])
        # a row per case: which case, its kind, its own measures beside their targets, its pass alone
        for column, value, target in self.measures:
            row[column] = value
            if CASE_MEASURES[column][0]:
                row[CASE_MEASURES[column][0]] = target
        own = dataclasses_replace(self, cases=())
        row.update({"pass": all(self.items.values()), "reason": own.failure_reason() if not own.passed else ""})
        frame = pd.DataFrame([{"case": self.case, "case_kind": self.kind, **row}])
        if not self.cases:
            return frame
        return pd.concat([frame, *(c.to_frame() for c in self.cases)], ignore_index=True)


def run_verification(result: DesignResult, study: Study) -> VerifyResult:
    """Simulate the best design closed loop on the duty cycle and on each operating case.

    Parameters
    ----------
    result : DesignResult
        From :func:`vdesign.sizing.run_design`.
    study : Study
        The input study (controller, simulation settings).

    Returns
    -------
    VerifyResult
        Tracking error, peak pressure difference, offset used, efficiencies, pass/fail per item, and a run per
        operating case (:func:`verification_cases`) in ``cases``. A simulator that is missing or fails gives
        ``status`` ``"unavailable"`` or ``"failed"`` and a failed item, never an exception.
    """
    from vdesign.study import parse_study

    req = result.requirements
    chosen = parse_study(tomllib.loads(best_study_text(result, study)), name="design_best")
    duty = _verify_run(result, study, chosen, None)
    cases = tuple(_verify_case(result, study, chosen, case) for case in verification_cases(req))
    return dataclasses_replace(duty, cases=cases) if cases else duty


#: Points per period of a dynamic-stiffness case's force disturbance (a time ``[[load.profile]]``, linear between).
DISTURBANCE_POINTS = 40

#: Periods of an operating case's run after its fade-in (at least 1 s); the duty runs five. A stall case's slow
#: sweep runs one: it passes every position it holds at, in both directions of motion.
CASE_PERIODS = 3

#: A case's own measure: its column, the column of its target, the sense it holds by, what it is (the unit is
#: the column's suffix):
#:
#: - ``velocity_peak_mm_s``: a no-load-velocity case's largest ``|v|`` over its run, at least the velocity less the
#:   design's tracking error limit;
#: - ``bandwidth_gain``: a bandwidth case's position over reference at its bandwidth, measured by stepped sine at
#:   its amplitude on the simulated loop (:func:`vdesign.freqresp.measured_response`), at least ``1/sqrt(2)``
#:   (-3 dB); ``linear_bandwidth_gain`` the linear model's beside it;
#: - ``stiffness_N_mm``: a dynamic-stiffness case's disturbance force over the position's fundamental at its
#:   frequency (fitted over the run after the fade-in, the position held), at least its ``stiffness``;
#: - ``phase_lag_deg``: its lag of position behind reference at ``phase_at``, at most ``phase_lag``;
#:   ``linear_phase_lag_deg`` the linear model's.
CASE_MEASURES: dict[str, tuple[str, str, str]] = {
    "velocity_peak_mm_s": ("velocity_target_mm_s", ">=", "peak velocity"),
    "bandwidth_gain": ("bandwidth_gain_limit", ">=", "amplitude ratio at the bandwidth"),
    "stiffness_N_mm": ("stiffness_target_N_mm", ">=", "dynamic stiffness"),
    "phase_lag_deg": ("phase_lag_limit_deg", "<=", "phase lag"),
    # the linear model's, beside the measured ones (not judged: :mod:`vdesign.freqresp` compares them)
    "linear_bandwidth_gain": ("", "", "linear model's gain at the bandwidth"),
    "linear_phase_lag_deg": ("", "", "linear model's phase lag"),
}


def _measure_ok(column: str, value: float, target: float) -> bool:
    sense = CASE_MEASURES[column][1]
    if not sense:  # shown beside, not judged
        return True
    return bool(value >= target if sense == ">=" else value <= target)  # NaN: False


def _measure_text(column: str, value: float, target: float) -> str:
    _, sense, text = CASE_MEASURES[column]
    unit = column.rsplit("_", 2)[-2:] if column.endswith("_mm_s") else column.rsplit("_", 1)[-1:]
    shown = "mm/s" if column.endswith("_mm_s") else ("deg" if unit == ["deg"] else "")
    shown = "N/mm" if column.endswith("_N_mm") else shown
    return f"{text} {value:.4g}{' ' + shown if shown else ''} {'<' if sense == '>=' else '>'} {target:.4g}"


def verification_cases(req: Any) -> tuple[Any, ...]:
    """The operating cases the verification simulates besides the duty, as
    :class:`vdesign.sizing.requirements.Case`: the duty at the lowest frequency of its envelope
    (:data:`vdesign.sizing.requirements.ENVELOPE`; ``"quasi-static"``) when the load has a spring or a force over
    position (the loads for which a slower duty can need more pressure or charge), then each
    ``[[requirements.case]]``."""
    from vdesign.sizing.requirements import ENVELOPE, Case

    out: list[Any] = []
    if req.spring > 0.0 or any(p.axis == "position" for p in req.profiles):
        f = ENVELOPE[0] * req.frequency
        quasi = dataclasses_replace(req, frequency=f, envelope=(1.0,), cases=())
        out.append(Case("quasi-static", "sine", quasi, req.amplitude, f))
    return (*out, *req.cases)


def case_study(chosen: Study, case: Any, req: Any, sign: float = 1.0) -> Study:
    """``chosen`` (the design's study) running ``case``: its sine as the trajectory, faded in over a period, then
    :data:`CASE_PERIODS` (a stall one; at least 1 s); its load (a sine's constant force added, a stall's holding force
    ``sign`` times added, a no-load case's spring, constant force and profiles taken off); started at its offset.

    A stall case sweeps the positions it holds at slowly, at the lowest frequency of the duty's envelope or
    slower, so that its peak velocity is at most that fraction of the duty's (``req`` is the study's requirement).
    """
    from vdesign.sizing.requirements import ENVELOPE

    frequency, amplitude = case.frequency, case.amplitude
    load = chosen.load
    if case.kind == "stall":
        frequency = ENVELOPE[0] * req.frequency * min(1.0, req.amplitude / amplitude)
        load = load.model_copy(update={"force": load.force + sign * case.force})
    elif case.kind == "sine":
        load = load.model_copy(update={"force": load.force + case.force})
    elif case.kind == "no-load-velocity":
        load = load.model_copy(update={"spring": 0.0, "preload": 0.0, "force": 0.0, "profile": []})
    period = 1.0 / frequency
    periods = 1 if case.kind == "stall" else CASE_PERIODS
    duration = period + max(periods * period, 1.0)
    motion: dict[str, Any] = {"type": "sine", "amplitude": amplitude, "frequency": frequency}
    if case.kind == "dynamic-stiffness":  # the position held, a sine force faded in over a period pushes on it
        from vdesign.schema import LoadProfileSection

        t = np.arange(int(math.ceil(duration * frequency * DISTURBANCE_POINTS)) + 1) / (frequency * DISTURBANCE_POINTS)
        force = case.force * np.sin(2.0 * math.pi * frequency * t) * np.minimum(t * frequency, 1.0)
        push = LoadProfileSection.model_validate({"time": [float(v) for v in t], "force": [float(v) for v in force]})
        load = load.model_copy(update={"profile": [*load.profile, push]})
        motion = {"type": "step", "amplitude": 0.0}
    trajectory = chosen.trajectory.model_copy(
        update={**motion, "offset": case.offset, "duration": duration, "start": 0.0, "rise_time": period}
    )
    simulation = chosen.simulation.model_copy(update={"metrics_start": period})
    cylinder = chosen.cylinder.model_copy(update={"initial_position": case.offset})
    return chosen.model_copy(
        update={"trajectory": trajectory, "simulation": simulation, "load": load, "cylinder": cylinder}
    )


def _verify_case(result: DesignResult, study: Study, chosen: Study, case: Any) -> VerifyResult:
    """The run of one operating case: its row of verify.csv (a stall case holds its force either way: the failing
    direction's run, else the one with the larger load pressure)."""
    req = result.requirements
    if case.kind != "stall":
        return _verify_run(result, study, case_study(chosen, case, req), case)
    runs = [_verify_run(result, study, case_study(chosen, case, req, sign), case) for sign in (1.0, -1.0)]
    failed = [r for r in runs if not r.passed]
    return failed[0] if failed else max(runs, key=lambda r: np.nan_to_num(r.peak_pressure, nan=0.0))


def _verify_run(result: DesignResult, study: Study, chosen: Study, case: Any) -> VerifyResult:
    """Simulate ``chosen`` (the design's study, or a case's :func:`case_study`) and judge it; ``case`` None for the
    duty."""
    req = result.requirements
    design = study.design
    limit_pct = (design.tracking_error_limit if design is not None else 0.1) * 100.0
    best = result.best
    assert best.point is not None
    force_work = _load_work(req)
    swash = result.pump == "piston"
    if swash:
        from vdesign.sizing.piston import PistonDesignResult

        assert isinstance(result, PistonDesignResult)
        energy = result.cycle_energy()
        travel = float(result.point_of(best).max_angle)
    else:
        energy = float(cycle_input_energy(best.point, Params.of(req), best.count, req))
        travel = float(best.point.x_max)
    cycle_eff = force_work / energy if energy > 0 else math.nan
    nan = math.nan
    named: dict[str, Any] = {} if case is None else {"case": case.name, "kind": case.kind}
    # a bandwidth case is judged by its amplitude ratio, a dynamic-stiffness case by its stiffness
    tracks = case is None or case.kind not in ("bandwidth", "dynamic-stiffness")
    if not tracks:
        limit_pct = math.inf
    elif case is not None and case.kind == "stall" and case.amplitude < req.amplitude:
        # a stall held at its position (a sine of HOLD_SPAN) may err by what the duty may, not by a share of 1 um
        limit_pct *= req.amplitude / case.amplitude
    try:
        from vdesign.assemble import setup_from_study, smc_robustness
        from vdesign.simulation import simulate
    except ImportError:
        return VerifyResult("unavailable", "vdesign.simulation is not available", nan, nan, nan, nan, nan,
                            travel, nan, cycle_eff, limit_pct, req.max_pressure, swash, **named)  # fmt: skip
    try:
        setup = setup_from_study(chosen)
        smc = smc_robustness(chosen, setup.plant, setup.params, setup.controller)
        sim = simulate(setup)
    except Exception as exc:  # noqa: BLE001 - a failed verification is a result, not a crash
        return VerifyResult("failed", f"{type(exc).__name__}: {exc}".splitlines()[0], nan, nan, nan, nan, nan,
                            travel, nan, cycle_eff, limit_pct, req.max_pressure, swash, **named)  # fmt: skip
    from vdesign.criteria import judge

    summary = sim.summary()
    out = sim.outputs
    # the same window as the tracking metrics: the start transient (full speed from rest) is not the duty
    window = np.asarray(sim.time) >= sim.metrics_start
    dp = np.abs(np.asarray(out["pressure_a"]) - np.asarray(out["pressure_b"]))[window]
    offset = np.abs(np.asarray(out["offset"]))[window]
    from vdesign.cavitation import diagnose

    message = str(sim.message).splitlines()[0] if sim.message else ""
    if sim.ok:  # a run that stopped carries its cavitation note in its message already
        note = diagnose(sim).message()
        message = f"{message}; {note}" if note else message
    verdict = judge(sim, req.max_pressure, "requirements.max_pressure")
    if case is None:
        predictions = _predictions(result, chosen, setup, sim) if sim.ok else ()
        measures: tuple[tuple[str, float, float], ...] = ()
    else:
        predictions = _case_predictions(result, chosen, setup, sim, case) if sim.ok else ()
        measures = _case_measures(result, study, chosen, sim, case, limit_pct)
    return VerifyResult(
        status=sim.status,
        message=message,
        rms_error=summary.rms_error_mm * 1e-3,
        max_error=summary.max_error_mm * 1e-3,
        rms_error_pct=summary.rms_error_pct,
        peak_pressure=float(np.nanmax(dp)) if dp.size else nan,
        peak_offset=float(np.nanmax(offset)) if offset.size else nan,
        max_offset=travel,
        # work out over shaft energy in (thesis eq 5-4 on the physical work), as vdesign simulate reports it
        efficiency=summary.efficiency_pct / 100.0,
        cycle_efficiency=cycle_eff,
        tracking_limit_pct=limit_pct,
        max_pressure=req.max_pressure,
        swash=swash,
        verdict=verdict,
        predictions=predictions,
        measures=measures,
        **named,
        smc=smc,
    )


def _case_measures(
    result: DesignResult, study: Study, chosen: Study, sim: Any, case: Any, limit_pct: float
) -> tuple[tuple[str, float, float], ...]:
    """A case's :data:`CASE_MEASURES` with their targets, from its run ``sim`` (and a second run at ``phase_at``)."""
    if case.kind == "no-load-velocity":
        window = np.asarray(sim.time) >= sim.metrics_start
        v = np.abs(np.asarray(sim.outputs["velocity"])[window]) if sim.ok else np.zeros(0)
        limit = study.design.tracking_error_limit if study.design is not None else 0.1
        peak = float(np.max(v)) if v.size else math.nan
        target = case.velocity * (1.0 - limit)
        return (("velocity_peak_mm_s", glossary.to_unit(peak, "_mm_s"), glossary.to_unit(target, "_mm_s")),)
    if case.kind == "dynamic-stiffness":
        from vdesign.freqresp import fit_fundamental

        stiffness = math.nan
        if sim.ok:
            t = np.asarray(sim.time)
            window = t >= sim.metrics_start
            x, _ = fit_fundamental(t[window], np.asarray(sim.outputs["position"])[window], case.frequency)
            stiffness = case.force / abs(x) if abs(x) > 0.0 else math.inf
        return (("stiffness_N_mm", glossary.to_unit(stiffness, "_N_mm"), glossary.to_unit(case.stiffness, "_N_mm")),)
    if case.kind != "bandwidth":
        return ()
    from vdesign.freqresp import measured_response

    # the small-amplitude response on the simulated loop (stepped sine) beside the linear model's
    frequencies = sorted({case.frequency, case.phase_at or case.frequency})
    try:
        response = measured_response(chosen, frequencies, case.amplitude)
    except Exception:  # noqa: BLE001 - a response that cannot be measured fails the case's measures (NaN)
        response = None
    nan = math.nan

    def at(values: Any, frequency: float) -> float:
        if response is None:
            return nan
        return float(np.asarray(values)[list(response.frequencies).index(frequency)])

    gain = 10.0 ** (at(response.gain_db if response else (), case.frequency) / 20.0)
    out = [
        ("bandwidth_gain", gain, 1.0 / math.sqrt(2.0)),
        ("linear_bandwidth_gain", 10.0 ** (at(response.linear_gain_db if response else (), case.frequency) / 20.0),
         nan),
    ]  # fmt: skip
    if case.phase_at is not None:
        lag = -at(response.phase_deg if response else (), case.phase_at)
        out.append(("phase_lag_deg", lag, glossary.to_unit(case.phase_lag, "_deg")))
        out.append(("linear_phase_lag_deg", -at(response.linear_phase_deg if response else (), case.phase_at), nan))
    return tuple(out)


def _registry(result: DesignResult) -> Any:
    """The pump's constraint registry (a function of a requirement), as the design built it."""
    if result.pump == "piston":
        from vdesign.sizing.piston import piston_registry

        return lambda r: piston_registry(r, result.preq)  # type: ignore[attr-defined]
    from vdesign.sizing.problem import constraint_registry

    return constraint_registry


def _case_predictions(result: DesignResult, chosen: Study, setup: Any, sim: Any, case: Any) -> tuple[Prediction, ...]:
    """What the design predicts of a case's run beside the run's: the case's load pressure, the circuit's charge,
    the peak pressure they make, the case's peak flow and natural frequency where the case has those constraints
    (:func:`vdesign.sizing.constraints.case_constraint_set`); no drive figures (the drive is sized on the duty)."""
    if "pressure_a" not in sim.outputs or getattr(sim.params, "cylinder", None) is None:
        return ()
    from vdesign.actuator import known_charge
    from vdesign.sizing.constraints import case_constraint_set

    req = result.requirements
    best = result.best
    params = Params.of(req)
    own = case_constraint_set(req, case, _registry(result))

    def value(name: str) -> float:
        c = own.get(name)
        return float(c.value(best.point, params, best.count)) if c is not None else math.nan

    net = own.get("net_flow")
    flow = (
        float(net.limit_value(best.point, params, best.count)) / (1.0 + req.flow_margin)
        if net is not None
        else math.nan
    )
    given = known_charge(chosen)
    charge = float(given) if given is not None else float(result.charge_pressure)
    load = value("load_pressure")
    share = 0.5 if req.circuit.kind == "closed" else 1.0
    predicted = {
        "load_pressure": load,
        "peak_pressure": charge - AMBIENT_PRESSURE + share * load,
        "charge": charge,
        "peak_flow": flow,
        "torque_peak": math.nan,
        "torque_rms": math.nan,
        "natural_frequency": value("natural_frequency"),
    }
    simulated = simulated_values(setup, sim)
    return tuple(Prediction(name, predicted[name], simulated[name]) for name in PREDICTED)


def predicted_values(result: DesignResult, chosen: Study) -> dict[str, float]:
    """What the design predicts of its verification run, by :data:`PREDICTED` name [SI].

    What ``vdesign check`` of ``chosen`` (the study the verification runs: its rounded charge, the modulus at that
    charge) says: ``load_pressure`` and ``natural_frequency`` its constraints of those names (the design's at the
    best geometry when the check cannot run); ``charge`` ``chosen``'s charge (:func:`vdesign.actuator.known_charge`,
    else :attr:`DesignResult.charge_pressure`); ``peak_pressure`` (gauge) the charge plus the load
    pressure on a charged circuit (the supply holds the low side), plus half of it on a closed one (its two
    chambers share the difference about a fixed mean); ``peak_flow`` the duty's ``a A 2 pi f`` on the loaded
    side's area (the ``net_flow`` constraint's demand over ``1 + flow_margin``); ``torque_peak`` and
    ``torque_rms`` the check's drive (NaN when the pump has none).
    """
    from vdesign.sizing.check import run_check

    req = result.requirements
    best = result.best
    params = Params.of(req)
    by_name = {c.name: c for c in result.constraints}

    def constraint(name: str) -> float:
        c = by_name.get(name)
        return float(c.value(best.point, params, best.count)) if c is not None else math.nan

    from vdesign.actuator import known_charge

    try:
        checked = run_check(chosen)
    except (ValueError, ArithmeticError):
        checked = None
    rows = {r.constraint: r for r in checked.rows} if checked is not None else {}

    def of_chosen(name: str) -> float:  # the check of the study the verification runs, else the design's
        row = rows.get(name)
        return row.value / glossary.factor(row.unit) if row is not None else constraint(name)

    load = of_chosen("load_pressure")
    given = known_charge(chosen)
    charge = float(given) if given is not None else float(result.charge_pressure)
    share = 0.5 if req.circuit.kind == "closed" else 1.0
    # the net_flow constraint's demand without its margin: the loaded side's a A 2 pi f
    # (vdesign.sizing.constraints.pump_flow_area)
    net = rows.get("net_flow")
    flow = (
        net.limit / glossary.factor(net.unit)
        if net is not None
        else float(by_name["net_flow"].limit_value(best.point, params, best.count))
    ) / (1.0 + req.flow_margin)
    drive = checked.drive if checked is not None else None
    return {
        "load_pressure": load,
        "peak_pressure": charge - AMBIENT_PRESSURE + share * load,  # gauge, as check and the overpressure criterion
        "charge": charge,
        "peak_flow": flow,
        "torque_peak": drive.torque_peak if drive is not None else math.nan,
        "torque_rms": drive.torque_rms if drive is not None else math.nan,
        "natural_frequency": of_chosen("natural_frequency"),
    }


def simulated_values(setup: Any, sim: Any) -> dict[str, float]:
    """The verification run's values of the :data:`PREDICTED` quantities, over the metrics window [SI].

    ``load_pressure``: the largest ``|p_a - p_b|``, the pressure the pump works against (the design's load pressure
    is the loaded chamber's excess over the low side held at the charge). ``peak_pressure``: the highest chamber
    pressure above the atmosphere (gauge, as ``check``'s ``peak_pressure`` and the overpressure criterion).
    ``charge``: a charged circuit's low side (the median of the lower chamber pressure), a closed circuit's mean
    pressure (chambers' volume-weighted mean, averaged). ``peak_flow``: the largest pump
    flow. ``torque_peak``, ``torque_rms``: the pump shaft's largest ``|T|`` and its rms. ``natural_frequency``:
    :func:`linearised_natural_frequency` of the plant at rest in the run's first state (the static equilibrium it
    starts from, at the charge): the state the design's closed form describes (the modulus at the charge the lines
    rest at). Over the duty the mode rings faster wherever a chamber is loaded above the charge (entrained air
    stiffens with pressure), so the resting figure is the one the design's ``f_h >= 3 f`` rule bounds.
    """
    from vdesign.hydraulics.cylinder import chamber_volumes

    out = sim.outputs
    p = sim.params
    window = np.asarray(sim.time) >= sim.metrics_start
    cyl = p.cylinder
    pa, pb = np.asarray(out["pressure_a"])[window], np.asarray(out["pressure_b"])[window]
    load = float(np.max(np.abs(pa - pb), initial=0.0))
    x = np.asarray(out["position"])[window]
    if getattr(p, "charged", False):
        charge = float(np.median(np.minimum(pa, pb)))
    else:
        va, vb = chamber_volumes(cyl, x)
        charge = float(np.mean((pa * va + pb * vb) / (va + vb)))
    torque = np.asarray(out["shaft_torque"])[window] if "shaft_torque" in out else np.zeros(0)
    return {
        "load_pressure": load,
        "peak_pressure": float(max(np.max(pa), np.max(pb))) - AMBIENT_PRESSURE,
        "charge": charge,
        "peak_flow": float(np.max(np.abs(np.asarray(out["pump_flow"])[window]))),
        "torque_peak": float(np.max(np.abs(torque))) if torque.size else math.nan,
        "torque_rms": float(np.sqrt(np.mean(torque**2))) if torque.size else math.nan,
        "natural_frequency": linearised_natural_frequency(setup.plant, p, sim.states[0], 0.0, float(sim.time[0])),
    }


def linearised_natural_frequency(plant: Any, params: Any, x: np.ndarray, u: Any, t: Any = 0.0) -> Any:
    """Undamped natural frequency of the plant's hydraulic mode, linearised at state ``x`` and command ``u`` [Hz].

    The Jacobian ``J`` of ``plant.f`` (CasADi, exact) restricted to position, velocity and the two chamber
    pressures (the stator's states, an accumulator's gas held: the mode of the mass on the fluid columns), with the
    velocity's own term ``J_vv`` (viscous and Coulomb friction's slope, which only damp the mode; at rest the
    Coulomb slope ``F_c / v_s`` would overdamp it) taken out. The mode is its complex eigenvalue pair of largest
    modulus, ``w_n = |lambda|`` (Ogata, Modern Control Engineering, sec. 5-3: a pair
    ``-zeta w_n +- j w_n sqrt(1 - zeta^2)``); for the mass on two closed fluid columns
    ``w_n^2 = k/m + B a^2/m (1/V_a + 1/V_b)`` (Merritt 1967, sec. 5.2). A chamber held by an open valve (a
    pilot-operated check to its accumulator, a make-up check) relaxes towards the supply through ``J_pp``, which
    leaves the other chamber's column to carry the mode, as it rings in operation. NaN without a complex pair.

    ``x`` one state (a float comes back) or a row of states per sample with ``u`` and ``t`` per sample (an array
    comes back, the Jacobian evaluated on all of them at once).

    Independent of the design's closed form: the modulus at each chamber's pressure (entrained air), the chamber
    volumes at the state, the load's spring, leakage and the circuit's valves enter through ``plant.f``.
    """
    import casadi as ca

    names = plant.state_names(params)
    states = np.atleast_2d(np.asarray(x, dtype=float))
    single = np.ndim(x) == 1
    if not {"position", "velocity", "pressure_a", "pressure_b"} <= set(names):
        return math.nan if single else np.full(states.shape[0], math.nan)
    idx = [names.index(n) for n in ("position", "velocity", "pressure_a", "pressure_b")]
    z, us, ts = ca.SX.sym("z", len(names)), ca.SX.sym("u"), ca.SX.sym("t")
    jac = ca.jacobian(plant.f(ts, z, us, params), z)[idx, idx]
    n = states.shape[0]
    u_row = np.broadcast_to(np.asarray(u, dtype=float), (n,))[None, :]
    t_row = np.broadcast_to(np.asarray(t, dtype=float), (n,))[None, :]
    flat = np.asarray(ca.Function("plant_linearised", [z, us, ts], [jac]).map(n)(states.T, u_row, t_row))
    subs = flat.reshape(4, n, 4).transpose(1, 0, 2).copy()  # one 4 x 4 block per state
    subs[:, 1, 1] = 0.0  # friction's slope damps the mode, it does not set its frequency
    out = np.full(n, math.nan)
    finite = np.all(np.isfinite(subs), axis=(1, 2))
    if np.any(finite):
        eig = np.linalg.eigvals(subs[finite])
        scale = np.max(np.abs(eig), axis=1, initial=1.0)[:, None]
        modulus = np.where(np.abs(eig.imag) > 1e-9 * scale, np.abs(eig), -np.inf)
        best = np.max(modulus, axis=1)
        out[finite] = np.where(np.isfinite(best), best / (2.0 * math.pi), math.nan)
    return float(out[0]) if single else out


def _predictions(result: DesignResult, chosen: Study, setup: Any, sim: Any) -> tuple[Prediction, ...]:
    """Each :data:`PREDICTED` quantity, the design's and the verification run's."""
    if "pressure_a" not in sim.outputs or getattr(sim.params, "cylinder", None) is None:
        return ()
    predicted = predicted_values(result, chosen)
    simulated = simulated_values(setup, sim)
    return tuple(Prediction(name, predicted[name], simulated[name]) for name in PREDICTED)


def _load_work(req: Any) -> float:
    """Work the load absorbs over one duty cycle (viscous and Coulomb; inertia and spring return theirs) [J]."""
    from vdesign.sizing.problem import _duty_forces

    force, vel, dt = _duty_forces(req, 32)
    return float(np.sum(force * vel) * dt)
