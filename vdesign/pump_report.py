"""``vdesign pump``: build the study's pump and tabulate its characteristics (summary, flow curve, ripple).

The pump object comes from :func:`build_pump`, the one place a study's ``[pump]`` and ``[fluid]`` become a
:class:`vdesign.pumps.vane.VanePump` or :class:`vdesign.pumps.piston.PistonPump`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from vdesign.fluids import Fluid
    from vdesign.pumps import Pump
    from vdesign.pumps.vane import VaneGeometry
    from vdesign.study import Study

__all__ = ["PumpReport", "build_fluid", "build_pump", "pump_report", "rule_shaft_radius", "vane_geometry"]


def build_fluid(study: Study) -> Fluid:
    """The study's liquid: the ``[fluid]`` preset at its ``temperature``, with its overrides."""
    from vdesign.fluids import preset
    from vdesign.study import StudyError

    section = study.fluid
    overrides = {
        k: getattr(section, k)
        for k in ("density", "viscosity", "bulk_modulus", "vapour_pressure")
        if getattr(section, k) is not None
    }
    name = section.need("preset")
    try:
        fluid = preset(name, **overrides)
    except ValueError as exc:
        raise StudyError(f"fluid.preset: {exc}") from None
    if section.temperature is None:
        return fluid
    try:
        return preset(name, temperature=section.temperature, **overrides)
    except ValueError as exc:
        raise StudyError(f"fluid.temperature: {exc}") from None


def vane_geometry(study: Study) -> VaneGeometry:
    """The study's vane-pump geometry, validated: the one geometry check of every command.

    ``vdesign pump``, ``simulate``, ``efficiency`` (through :func:`build_pump`), ``check``, design verification
    (the best design as a study), ``export`` and ``sweep`` with ``evaluate = "pump"`` all build the geometry
    here, so a geometry that one command refuses every command refuses, with the same message. The rules are
    :meth:`vdesign.pumps.vane.VaneGeometry.validate` (whole vane count >= 2, positive finite sizes,
    rotor inside the stator, offset within ``R - r``, vanes fit, hub under the slots, vanes guided), with the
    shaft radius and slot proportions of ``[requirements]`` (their defaults when the study has none). Without
    ``[requirements] shaft_radius`` the shaft is the torsion minimum for the ideal torque at full offset and the
    rated pressure, or the largest the hub holds without a pressure (:func:`rule_shaft_radius`).

    Raises
    ------
    StudyError
        ``pump: <rule>`` for a geometry that cannot exist.
    """
    from vdesign.pumps.vane import GeometryError, VaneGeometry
    from vdesign.study import RequirementsSection, StudyError

    p = study.pump
    rq = study.requirements if study.requirements is not None else RequirementsSection()
    try:
        sizes = {k: p.need(k) for k in ("stator_radius", "rotor_radius", "vane_width", "depth", "max_offset")}
        geometry = VaneGeometry(
            **sizes,
            vane_count=p.need("vane_count"),
            # the design requires a shaft radius; a pump evaluated without one gets the torsion rule's, once the
            # rest of the geometry has passed the same checks (a hairline shaft stands in for it meanwhile)
            shaft_radius=rq.shaft_radius if rq.shaft_radius is not None else 1e-9,
            slot_depth_ratio=rq.slot_depth_ratio,
            max_slot_fraction=rq.max_slot_fraction,
        )
        if rq.shaft_radius is None:
            geometry = replace(geometry, shaft_radius=rule_shaft_radius(study, geometry))
        return geometry
    except GeometryError as exc:
        raise StudyError(f"{_geometry_key(str(exc))}: {exc}") from None


def rule_shaft_radius(study: Study, geometry: VaneGeometry | None = None) -> float:
    """The shaft a study without ``[requirements] shaft_radius`` gets [m], by a stated rule.

    With a pressure (``[pump] rated_pressure``, else ``[requirements] max_pressure``): the torsion minimum
    :func:`vdesign.pumps.vane.shaft_radius_for_torque` (solid steel shaft, ASME shafting code allowable) of the
    ideal torque ``D(x_max) p / (2 pi)`` (:func:`vdesign.pumps.losses.ideal_torque`) at full offset. Without one
    the torque is unknown and the shaft is the largest the rotor hub holds, ``r - slot_depth - min_hub_wall``
    (``[requirements] min_hub_wall``, 1 mm unless given): the drag and mass are then those of the stiffest shaft
    the rotor allows.

    Parameters
    ----------
    study : Study
        The study.
    geometry : VaneGeometry, optional
        Its geometry, already checked (default: :func:`vane_geometry` of the study).
    """
    from vdesign.pumps.losses import ideal_torque
    from vdesign.pumps.vane import shaft_radius_for_torque
    from vdesign.study import RequirementsSection

    p = study.pump
    rq = study.requirements if study.requirements is not None else RequirementsSection()
    pressure = p.rated_pressure if p.rated_pressure is not None else rq.max_pressure
    g = geometry if geometry is not None else vane_geometry(study)
    if pressure is None:
        return float(g.rotor_radius - g.slot_depth - rq.min_hub_wall)
    return float(shaft_radius_for_torque(ideal_torque(g.displacement(g.max_offset), pressure)))


def _geometry_key(message: str) -> str:
    """The dotted key a :class:`GeometryError` message is about (its first word names the dimension)."""
    from vdesign.study import PumpSection, RequirementsSection

    word = message.split()[0] if message.split() else ""
    if word in PumpSection.model_fields:
        return f"pump.{word}"
    if word in RequirementsSection.model_fields:
        return f"requirements.{word}"
    if word.isdigit():  # "<N> vanes of <W> m do not fit the rotor"
        return "pump.vane_count"
    return "pump"


def build_pump(study: Study) -> Pump:
    """The study's pump; a geometry that cannot exist is a one-line error naming the ``[pump]`` key."""
    from vdesign.pumps.losses import Clearances
    from vdesign.pumps.vane import GeometryError, VanePump
    from vdesign.study import StudyError

    p = study.pump
    fluid = build_fluid(study)
    try:
        if p.type == "piston":
            from vdesign.pumps.piston import swashplate_pump
            from vdesign.pumps.piston_block import PistonLosses
            from vdesign.study import RequirementsSection

            piston_count, pitch_radius, max_angle = p.piston_count, p.pitch_radius, p.max_angle
            leakage, diameter = p.leakage_coefficient, p.piston_diameter
            # PumpSection._complete requires these for a piston pump
            assert piston_count is not None and pitch_radius is not None and max_angle is not None
            assert leakage is not None and diameter is not None
            rq = study.requirements if study.requirements is not None else RequirementsSection()
            films = {k: getattr(rq, k) for k in ("piston_clearance", "slipper_clearance", "valve_plate_clearance")}
            losses = PistonLosses(
                **{k: v for k, v in films.items() if v is not None}, slipper_balance=rq.slipper_balance
            )
            return swashplate_pump(piston_count, diameter, pitch_radius, max_angle, p.need("speed"), leakage,
                                   fluid.viscosity, losses, p.rated_pressure or rq.max_pressure, rq.shaft_radius,
                                   rq.min_ligament_ratio, rq.block_stress_limit)  # fmt: skip
        defaults = Clearances()
        clearances = Clearances(
            axial=p.axial_clearance if p.axial_clearance is not None else defaults.axial,
            tip=p.tip_clearance if p.tip_clearance is not None else defaults.tip,
            side=p.side_clearance if p.side_clearance is not None else defaults.side,
        )
        geometry = vane_geometry(study)
        return VanePump(
            geometry, speed=p.need("speed"), viscosity=fluid.viscosity, density=fluid.density, clearances=clearances
        )
    except GeometryError as exc:
        raise StudyError(f"pump: {exc}") from None


@dataclass(frozen=True)
class PumpReport:
    """The tables of ``vdesign pump`` (engineering-unit columns) and the rated pressure they refer to."""

    summary: pd.DataFrame
    curve: pd.DataFrame
    ripple: pd.DataFrame
    rated_pressure: float
    name: str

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
    return PumpReport(summary, curve, ripple, rated, study.name)
