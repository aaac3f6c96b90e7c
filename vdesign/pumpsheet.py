"""``vdesign pump``: build the study's pump and tabulate its characteristics (summary, flow curve, ripple).

The pump object comes from :func:`vdesign.actuator.build_pump`, the one place a study's ``[pump]`` and ``[fluid]``
become a :class:`vdesign.pumps.vane.VanePump` or :class:`vdesign.pumps.piston.PistonPump`; this module only
tabulates it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vdesign import glossary
from vdesign.actuator import build_pump
from vdesign.display import Displayed

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from vdesign.study import Study

__all__ = ["PumpReport", "pump_report"]


@dataclass(frozen=True, repr=False)
class PumpReport(Displayed):
    """The tables of ``vdesign pump`` (engineering-unit columns) and the rated pressure they refer to."""

    summary: pd.DataFrame
    curve: pd.DataFrame
    ripple: pd.DataFrame
    rated_pressure: float
    name: str

    def _display_items(self) -> dict[str, Any]:
        return self.headline()  # the numbers the CLI prints: repr stays one line, not the arrays and tables

    def headline(self) -> dict[str, Any]:
        """The few numbers printed on the terminal."""
        row = self.summary.iloc[0]
        keys = (
            "displacement_cm3_rev",
            "pump_constant_m2_s",
            "max_flow_L_min",
            "leakage_L_min_bar",
            "volumetric_efficiency_pct",
            "mechanical_efficiency_pct",
            "ripple_pct",
            "ripple_frequency_Hz",
            "mass_kg",
        )
        return {k: float(row[k]) for k in keys if k in row}

    def plot(self, path: str | Path) -> Path:
        """The pump curve: ideal and net flow at the rated pressure versus stator offset."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
        control = self.curve.columns[0]  # offset_mm (vane) or swash_angle_deg (piston)
        ax.plot(self.curve[control], self.curve["flow_L_min"], label="ideal")
        ax.plot(
            self.curve[control],
            self.curve["net_flow_L_min"],
            "--",
            label=f"net at {self.rated_pressure / 1e5:g} bar",
        )
        ax.axhline(0.0, color="0.7", lw=0.8)
        label = "stator offset [mm]" if control == "offset_mm" else "swash angle [deg]"
        ax.set(xlabel=label, ylabel="flow [L/min]", title=f"{self.name}: pump curve")
        ax.grid(alpha=0.3)
        ax.legend()
        angle = self.ripple.columns[0]
        ax2.plot(self.ripple[angle], self.ripple[self.ripple.columns[1]])
        quantity, _, unit = angle.rpartition("_")
        ax2.set(
            xlabel=f"{quantity.replace('_', ' ')} [{unit}]", ylabel="flow [L/min]", title="flow ripple at max offset"
        )
        ax2.grid(alpha=0.3)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return Path(path)


def pump_report(study: Study, points: int = 41) -> PumpReport:
    """Summary, curve and ripple of the study's pump at ``[pump] rated_pressure`` (else ``[requirements]
    max_pressure``)."""
    from vdesign.study import StudyError

    if study.plant.type in ("linear", "statespace"):
        raise StudyError(
            f"plant.type: a {study.plant.type!r} plant has no pump model to report (vdesign pump reports the [pump] "
            "of a pump-cylinder or valve-cylinder study)"
        )
    pump = build_pump(study)
    rq = study.requirements
    if study.pump.rated_pressure is None and rq is not None and rq.max_pressure is not None:
        rated = rq.max_pressure  # the pressure the pump must hold is the one to report it at
    else:
        rated = study.pump.need("rated_pressure", "vdesign pump")
    summary = pump.summary(rated).to_frame()
    curve = pump.curve(rated, points)
    ripple = pump.ripple(pump.max_control).to_frame()
    if study.pump.type == "vane":
        summary, curve = _identified(study, pump, rated, summary, curve)
    return PumpReport(summary, curve, ripple, rated, study.name)


def _identified(study: Study, pump: Any, rated: float, summary: Any, curve: Any) -> tuple[Any, Any]:
    """The summary and curve with ``[pump] pump_constant`` and ``leakage_coefficient`` in place of the geometry's
    model values (:func:`vdesign.actuator.pump_numbers`, as ``simulate`` and ``check`` run the pump): the flow
    ``k_p x`` and the leakage ``L_f dp`` follow them; ripple, torque and mass stay the geometry's."""
    import numpy as np

    from vdesign.actuator import pump_numbers

    p = study.pump
    if p.pump_constant is None and p.leakage_coefficient is None:
        return summary, curve
    k_p, l_f, travel = pump_numbers(study)
    summary, curve = summary.copy(), curve.copy()
    ideal = k_p * travel
    summary["pump_constant_m2_s"] = k_p
    summary["max_flow_L_min"] = glossary.to_unit(ideal, "_L_min")
    summary["displacement_cm3_rev"] = glossary.to_unit(2.0 * np.pi * ideal / pump.speed, "_cm3_rev")
    summary["leakage_L_min_bar"] = glossary.to_unit(l_f, "_L_min_bar")
    summary["volumetric_efficiency_pct"] = glossary.to_unit(max(ideal - l_f * rated, 0.0) / ideal, "_pct")
    offset = curve["offset_mm"].to_numpy() * 1e-3
    curve["flow_L_min"] = glossary.to_unit(k_p * offset, "_L_min")
    net = k_p * offset - l_f * rated * np.sign(offset)  # as VanePump.curve
    curve["net_flow_L_min"] = glossary.to_unit(net, "_L_min")
    return summary, curve
