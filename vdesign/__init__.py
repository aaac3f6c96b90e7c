"""vdesign: design, size and verify variable-displacement pumps for valveless hydraulic actuation.

Python API (``import vdesign as vd``; each name is loaded on first use, so ``vdesign --help`` stays fast)::

    study = vd.load_study("my.toml")               # or vd.Study.from_dict({...}, name="mine")
    study = study.with_changes({"requirements.bore": "25 mm"})   # or requirements__bore="25 mm"
    vd.pump_report(study)   -> PumpResult          .to_frame(): pump_summary.csv
    vd.simulate(study)      -> SimulationResult    .to_frame(): trajectory.csv
    vd.design(study, verify=True) -> DesignOutcome .to_frame(): design.csv; .best_study, .verification
    vd.check(study, motors=None)  -> CheckResult   .to_frame(): check.csv
    vd.efficiency(study)    -> EfficiencyResult    .to_frame(): efficiency.csv
    vd.response(study, frequencies=None, amplitude=None) -> FrequencyResponse  .to_frame(): response.csv
    vd.sweep(study, cases=None, workers=1, executor="serial") -> SweepResult   .pareto_frame(): pareto.csv
    vd.robust(study, samples=None, method=None, seed=None, verify=False) -> RobustResult  .yield_frame()
    vd.identify(data, method="pem", study=None) -> IdentifyOutcome  .to_frame(): fit.csv; .apply(study)
    vd.drive(study, motors=None)  -> DriveResult   .to_frame(): drive.csv (shaft torque, power, motor)
    vd.export(study, "pump.dxf")  -> ExportOutcome the outline drawing (DXF, mm)
    vd.report("out/run")          -> ReportOutcome report.html of a run folder

Options after the study are keyword-only. Result attributes are SI; ``to_frame()`` gives the CSV's columns in
engineering units (:mod:`vdesign.glossary`); every result has a short ``repr``, ``.warnings`` (diagnostics,
:class:`vdesign.errors.VdesignWarning`) and ``.defaults_used``. Bad input raises
:class:`vdesign.errors.VdesignError` (a ``ValueError``). See :mod:`vdesign.api` for the signatures and the
fields with their units.

Layers (each imports only those before it; ``docs/architecture.md``, guarded by ``tests/test_layers.py``):
foundation (units, schema and study readers, glossary, IO), physics (``pumps``, ``fluids``, ``hydraulics``),
actuator model, plants, control, simulation and energy (with ``sysid``), design (``sizing``), batch runs
(``batch``), API, CLI.
SI units inside; engineering units only at the CSV/CLI edge (see :mod:`vdesign.glossary`).
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

# public name -> module that defines it (imported on first attribute access, PEP 562)
_LAZY: dict[str, str] = {
    name: "vdesign.api"
    for name in (
        "Study",
        "load_study",
        "pump_report",
        "simulate",
        "design",
        "check",
        "efficiency",
        "response",
        "drive",
        "sweep",
        "identify",
        "robust",
        "export",
        "report",
        "PumpResult",
        "DesignOutcome",
        "IdentifyOutcome",
        "ExportOutcome",
        "ReportOutcome",
        "InfeasibleRequirement",
    )
} | {"VdesignError": "vdesign.errors", "VdesignWarning": "vdesign.errors"}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'vdesign' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
