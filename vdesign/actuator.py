"""The physical actuator of a study, built once: cylinder, circuit, fluid at its state, pump numbers, loads, shaft.

Every command that describes the actuator reads it from here: the plants (:mod:`vdesign.assemble`), the design
requirement (:mod:`vdesign.sizing.requirements`), ``vdesign check`` and the drive (:mod:`vdesign.sizing.drive`),
``vdesign pump`` (:mod:`vdesign.pumpsheet`). Each quantity has one rule:

- **Fluid and pump**: :func:`build_fluid` (preset, temperature, overrides), :func:`build_pump` with the one
  geometry check of every command (:func:`vane_geometry`).
- **Cylinder**: :func:`cylinder_from_study` (``[cylinder] piston_area`` replaces the areas of the bore and rod).
- **Circuit and charge**: :func:`circuit_spec`, :func:`charge_pressure`; the charge a design knows,
  :func:`known_charge` (None: the design computes the least one).
- **Fluid at its state**: :func:`bulk_modulus` -- the effective bulk modulus (Merritt 1967 eq 2-39, entrained air
  and hose compliance, :func:`vdesign.fluids.effective_bulk_modulus`) at the pressure the lines rest at, the charge;
  when the charge is a design output, at the least charge the circuit admits (vapour pressure plus the cavitation
  margin), the softest the design can meet. ``[fluid] effective_bulk_modulus`` fixes it instead.
- **Pump numbers**: :func:`pump_numbers` -- ``[pump] pump_constant`` and ``leakage_coefficient`` replace the
  geometry's model values, in every command.
- **Loads**: :func:`load_from_study` (the sign convention of :mod:`vdesign.hydraulics.load`: every load force is
  positive opposing +x).
- **Pressures that hold a load**: :func:`holding_pressures` (the static equilibrium a run starts at) and
  :func:`pressure_difference` (the design's load pressure, the drive), from the circuit's charge.
- **Shaft torque**: :func:`shaft_torque`, the plant's :class:`vdesign.plants.pump_cylinder.PumpTorque` model
  ``tau = Q_pump dp / w + drag + friction + friction_slope |dp|`` (thesis eq 5-1 with the loss model), and
  :func:`duty_shaft_torques` along a duty, the drive's and the design's.

Examples
--------
A 400 kg vertical lift (``force = m g``, +x up) on a 50/28 mm single rod, charge 5 bar absolute: side A holds
``m g`` plus the charge on the annulus.

>>> import math
>>> a_a, a_b = math.pi / 4 * 0.05**2, math.pi / 4 * (0.05**2 - 0.028**2)
>>> p_a, p_b = holding_pressures(400 * 9.80665, a_a, a_b, 5e5, charged=True)
>>> round(p_a / 1e5, 3), round(p_b / 1e5, 3)  # (m g + p_c a_b + p_amb (a_a - a_b)) / a_a; p_b = p_c
(23.728, 5.0)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from vdesign.fluids import effective_bulk_modulus
from vdesign.hydraulics.air import EntrainedAir
from vdesign.hydraulics.circuit import CircuitSpec
from vdesign.hydraulics.cylinder import AMBIENT_PRESSURE, Cylinder
from vdesign.hydraulics.load import Load, actuator_force
from vdesign.symbolic import math_for

if TYPE_CHECKING:  # pragma: no cover
    from vdesign.fluids import Fluid
    from vdesign.pumps import Pump
    from vdesign.pumps.vane import VaneGeometry
    from vdesign.study import Study, StudyError

__all__ = [
    "build_fluid",
    "build_pump",
    "vane_geometry",
    "rule_shaft_radius",
    "defaults_used",
    "cylinder_from_study",
    "circuit_spec",
    "charge_pressure",
    "known_charge",
    "modulus_pressure",
    "bulk_modulus",
    "entrained_air",
    "load_from_study",
    "load_profiles",
    "pump_numbers",
    "vane_pump_torque",
    "holding_pressures",
    "pressure_difference",
    "shaft_torque",
    "torque_loss",
    "duty_shaft_torques",
    "duty_samples",
]


def _fail(key: str, message: str) -> StudyError:
    """The one-line error of a study key (the actuator model's and the plant assembly's)."""
    from vdesign.study import StudyError

    return StudyError(f"{key}: {message}")


# ------------------------------------------------------------------------------------------- fluid and pump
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
    from vdesign.schema import RequirementsSection
    from vdesign.study import StudyError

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
    from vdesign.schema import RequirementsSection

    p = study.pump
    rq = study.requirements if study.requirements is not None else RequirementsSection()
    pressure = p.rated_pressure if p.rated_pressure is not None else rq.max_pressure
    g = geometry if geometry is not None else vane_geometry(study)
    if pressure is None:
        return float(g.rotor_radius - g.slot_depth - rq.min_hub_wall)
    return float(shaft_radius_for_torque(ideal_torque(g.displacement(g.max_offset), pressure)))


def defaults_used(study: Study, sections: tuple[str, ...]) -> list[str]:
    """``key = value unit (rule)`` for each :data:`vdesign.schema.REPORTED_DEFAULTS` key of ``sections`` the study
    left out.

    >>> from vdesign.study import parse_study
    >>> defaults_used(parse_study({"load": {"viscous": "400 N*s/m"}}), ("load",))
    ['load.coulomb = 0 N (no Coulomb friction)']
    """
    from vdesign.schema import PISTON_ONLY_DEFAULTS, REPORTED_DEFAULTS, VANE_ONLY_DEFAULTS, StudyError

    used = []
    design = study.design
    piston = (design.pump if design is not None and design.pump is not None else study.pump.type) == "piston"
    other = VANE_ONLY_DEFAULTS if piston else PISTON_ONLY_DEFAULTS
    for dotted, (unit, rule) in REPORTED_DEFAULTS.items():
        if dotted in other:
            continue
        section_name, key = dotted.split(".")
        section = getattr(study, section_name)
        if section_name not in sections or section is None or key in section.model_fields_set:
            continue
        if dotted == "cylinder.precharge" and not _precharge_used(study, sections):
            continue
        value = getattr(section, key)
        shown = f"{value:g} {unit}".strip() if isinstance(value, float) else str(value)
        used.append(f"{dotted} = {shown} ({rule})")
    rq = study.requirements
    if "pump" in sections and study.pump.type == "vane" and (rq is None or rq.shaft_radius is None):
        try:
            shaft = rule_shaft_radius(study)
        except (StudyError, ValueError):  # the command itself names what is missing
            return used
        pressure = study.pump.rated_pressure is not None or (rq is not None and rq.max_pressure is not None)
        rule = (
            "torsion minimum of a steel shaft for the rated torque, vdesign.pumps.vane.shaft_radius_for_torque"
            if pressure
            else "no pressure to size it on: the largest the rotor hub holds"
        )
        used.append(f"requirements.shaft_radius = {shaft * 1e3:.3g} mm ({rule})")
    return used


def _precharge_used(study: Study, sections: tuple[str, ...]) -> bool:
    """Whether a run of ``sections`` starts its lines at ``[cylinder] precharge``: a charged circuit runs at
    ``[circuit] charge_pressure`` (which also replaces it in a closed one), and a design (``requirements``) of a
    closed circuit without a stated charge runs at the least charge its duty needs (a design output it reports)."""
    if study.circuit.type != "closed" or study.circuit.charge_pressure is not None:
        return False
    return "requirements" not in sections


def _geometry_key(message: str) -> str:
    """The dotted key a :class:`GeometryError` message is about (its first word names the dimension)."""
    from vdesign.schema import PumpSection, RequirementsSection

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
            from vdesign.schema import RequirementsSection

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


# ------------------------------------------------------------------------------------------------ cylinder
def cylinder_from_study(study: Study) -> Cylinder:
    """The study's :class:`vdesign.hydraulics.cylinder.Cylinder` (areas, start volumes, end stops)."""
    c = study.cylinder
    bore, stroke = c.need("bore"), c.need("stroke")
    try:
        cyl = Cylinder.from_geometry(
            bore=bore,
            stroke=stroke,
            rod=c.rod,
            double_rod=c.type == "double-rod",
            piston_area=c.piston_area,
            dead_volume_a=c.dead_volume_a,
            dead_volume_b=c.dead_volume_b,
            volume_a0=c.volume_a0,
            volume_b0=c.volume_b0,
        )
        return replace(cyl, stop_stiffness=c.stop_stiffness, stop_damping=c.stop_damping)
    except ValueError as exc:
        msg = str(exc).removeprefix("cylinder ")
        key = "cylinder." + (msg.split()[0] if msg.split()[0] in type(c).model_fields else "bore")
        raise _fail(key, msg) from None


# ------------------------------------------------------------------------------------------------- circuit
def circuit_spec(study: Study) -> CircuitSpec:
    """The study's ``[circuit]`` as a :class:`vdesign.hydraulics.circuit.CircuitSpec` (SI, rules where silent).

    For ``"closed"`` the charge pressure is ``[circuit] charge_pressure`` or ``[cylinder] precharge``; giving
    both (different) is a StudyError.
    """
    c = study.circuit
    charge = c.charge_pressure
    if study.cylinder.type == "single-rod" and c.type != "single-rod-pocv":
        raise _fail(
            "circuit.type",
            f"a single-rod cylinder cannot run in a {c.type} circuit (its chambers exchange unequal flows, "
            'the cap side has nowhere to return the excess): use type = "single-rod-pocv"',
        )
    if c.type == "closed":
        given = "precharge" in (study.raw.get("cylinder") or {})
        if charge is not None and given and abs(charge - study.cylinder.precharge) > 1e-9 * charge:
            raise _fail("circuit.charge_pressure", "differs from cylinder.precharge: give one of them")
        if charge is None:
            charge = study.cylinder.precharge
    spec = CircuitSpec(
        kind=c.type,
        charge_pressure=charge,
        supply=c.supply,
        cracking_pressure=c.cracking_pressure,
        flow_coefficient=c.flow_coefficient,
        pilot_ratio=c.pilot_ratio,
        accumulator_volume=c.accumulator_volume,
        accumulator_precharge=c.accumulator_precharge,
        polytropic_exponent=c.polytropic_exponent,
        margin=c.cavitation_margin,
    )
    if spec.supply_kind != "accumulator":
        for key in ("accumulator_volume", "accumulator_precharge"):
            if getattr(c, key) is not None:
                raise _fail(f"circuit.{key}", f'the charge supply is {spec.supply_kind}: set supply = "accumulator"')
    return spec


def charge_pressure(study: Study) -> float:
    """Absolute pressure of both lines at rest [Pa]: the circuit's charge (or the closed circuit's precharge).

    Raises
    ------
    StudyError
        For a charged circuit without ``[circuit] charge_pressure``, or a charge not below the pressure limit.
    """
    spec = circuit_spec(study)
    if spec.charge_pressure is None:
        raise _fail(
            "circuit.charge_pressure",
            f"a {spec.kind} circuit needs its absolute charge pressure (vdesign design computes the least one)",
        )
    rq = study.requirements
    if rq is not None and rq.max_pressure is not None and spec.charge_pressure >= rq.max_pressure:
        key = "circuit.charge_pressure" if study.circuit.charge_pressure is not None else "cylinder.precharge"
        raise _fail(
            key,
            f"{spec.charge_pressure / 1e5:g} bar (absolute) is not below requirements.max_pressure "
            f"{rq.max_pressure / 1e5:g} bar: the low side would sit at or above the pressure the pump must hold",
        )
    return float(spec.charge_pressure)


def known_charge(study: Study) -> float | None:
    """The charge a design runs at when the study states it (``[circuit] charge_pressure`` or ``[cylinder]
    precharge``), else None: the design computes the least one the duty needs (a design output) [Pa]."""
    given = study.circuit.charge_pressure is not None or "precharge" in (study.raw.get("cylinder") or {})
    spec = circuit_spec(study)  # also rejects a single-rod cylinder on a closed circuit
    return spec.charge_pressure if given else None


# -------------------------------------------------------------------------------------------------- fluid
def modulus_pressure(study: Study) -> float:
    """The absolute pressure the effective bulk modulus is taken at [Pa] (module docstring: one rule).

    The charge the lines rest at (:func:`known_charge`); when the design computes it, the least charge the
    circuit admits, ``p_v + [circuit] cavitation_margin`` (the design's charge is never below it, and the modulus
    grows with pressure, so the natural frequency and compression flows the design predicts are not optimistic).
    """
    charge = known_charge(study)
    if charge is not None:
        return float(charge)
    return float(build_fluid(study).vapour_pressure + study.circuit.cavitation_margin)


def bulk_modulus(study: Study, volume: float, pressure: float | None = None) -> float:
    """Effective bulk modulus of the lines [Pa]: ``[fluid] effective_bulk_modulus``, else Merritt's eq 2-39.

    Parameters
    ----------
    study : Study
        Gives ``[fluid]`` (liquid, air fraction, polytropic index, hose compliance).
    volume : float
        Fluid volume the hose compliance is spread over (a chamber with its line) [m^3].
    pressure : float, optional
        Absolute pressure [Pa]; default :func:`modulus_pressure`.
    """
    fl = study.fluid
    if fl.effective_bulk_modulus is not None:
        return float(fl.effective_bulk_modulus)
    return float(
        effective_bulk_modulus(
            build_fluid(study).bulk_modulus,
            modulus_pressure(study) if pressure is None else pressure,
            air_fraction=fl.air_fraction,
            reference_pressure=fl.reference_pressure,
            polytropic_index=fl.polytropic_index,
            compliance=fl.hose_compliance,
            volume=max(volume, 1e-9),
        )
    )


def entrained_air(study: Study, volume: float, vapour_pressure: float) -> EntrainedAir | None:
    """The chambers' entrained air when ``[fluid] air_fraction`` > 0 (and no fixed effective modulus), else None.

    The compliance goes with the same mean chamber volume as :func:`bulk_modulus`; the modulus is held below
    the fluid's vapour pressure (:class:`vdesign.hydraulics.air.EntrainedAir`), which must then be positive.
    """
    fl = study.fluid
    if fl.effective_bulk_modulus is not None or fl.air_fraction == 0.0:
        return None
    if not vapour_pressure > 0.0:
        raise _fail("fluid.vapour_pressure", "must be positive with air_fraction > 0 (the air's modulus ~ p)")
    return EntrainedAir(
        liquid_bulk_modulus=build_fluid(study).bulk_modulus,
        air_fraction=fl.air_fraction,
        reference_pressure=fl.reference_pressure,
        polytropic_index=fl.polytropic_index,
        compliance_ratio=fl.hose_compliance / volume,
        pressure_floor=vapour_pressure,
    )


# -------------------------------------------------------------------------------------------------- loads
def load_profiles(study: Study) -> tuple[Any, ...]:
    """The ``[[load.profile]]`` tables as :class:`vdesign.load_profile.ForceProfile` (files relative to the study)."""
    from pathlib import Path

    from vdesign.load_profile import ForceProfile, ProfileError, read_profile_csv

    profiles = []
    for i, prof in enumerate(study.load.profile):
        key = f"load.profile[{i}]"
        try:
            if prof.file is not None:
                path = Path(prof.file)
                if not path.is_absolute() and study.source is not None:
                    path = Path(study.source).parent / path
                if not path.is_file():
                    what = ("a folder" if path.is_dir() else "not a regular file (a pipe or device)") \
                        if path.exists() else "no such file"  # fmt: skip
                    raise _fail(f"{key}.file", f"{what} {str(path)!r}, not a load profile CSV")
                profiles.append(read_profile_csv(path))
            else:
                points = prof.time if prof.time is not None else prof.position
                assert points is not None and prof.force is not None  # LoadProfileSection._one_table
                profiles.append(ForceProfile("time" if prof.time is not None else "position", tuple(points),
                                             tuple(prof.force)))  # fmt: skip
        except ProfileError as exc:
            raise _fail(key, str(exc)) from None
    return tuple(profiles)


def load_from_study(study: Study) -> Load:
    """The study's ``[load]`` as a :class:`vdesign.hydraulics.load.Load`, profiles included (positive opposing +x)."""
    ld = study.load
    return Load(
        mass=ld.need("mass"),
        viscous=ld.viscous,
        coulomb=ld.coulomb,
        coulomb_velocity=ld.coulomb_velocity,
        spring=ld.spring,
        preload=ld.preload,
        force=ld.force,
        profiles=load_profiles(study),
    )


# --------------------------------------------------------------------------------------------------- pump
def pump_numbers(study: Study) -> tuple[float, float, float]:
    """``(k_p, L_f, travel)`` of the study's pump: ``[pump] pump_constant`` and ``leakage_coefficient`` when given,
    else the pump model's (vane: thesis eq 2-7 and the gap leakage; piston: velocity-control paper eqs 16, 18), and its
    full control.
    """
    pump = build_pump(study)
    k_override = getattr(study.pump, "pump_constant", None)
    l_override = study.pump.leakage_coefficient
    k_p = k_override if k_override is not None else pump.pump_constant()
    l_f = l_override if l_override is not None else pump.leakage_coefficient()
    return float(k_p), float(l_f), float(pump.max_control)


def vane_pump_torque(pump: Any) -> tuple[float, float, float]:
    """``(drag, friction, friction_slope)`` of a :class:`vdesign.pumps.VanePump` [N m, N m, N m/Pa].

    ``VanePump.loss_torque(dp)`` is drag plus vane-tip friction plus seal torque, affine in ``|dp|``
    (:func:`vdesign.pumps.losses.vane_tip_friction_torque`): its value at 0 and its slope to 10 bar are taken,
    and the affinity is checked at 100 bar so a change of the loss model cannot go unnoticed.
    """
    drag = float(pump.drag().total)
    t0 = float(pump.loss_torque(0.0))
    p_ref = 1.0e6  # 10 bar, the thesis pump's rated pressure
    slope = (float(pump.loss_torque(p_ref)) - t0) / p_ref
    check = float(pump.loss_torque(10.0 * p_ref))
    if abs(check - (t0 + slope * 10.0 * p_ref)) > 1e-9 * max(abs(check), 1.0):
        raise ValueError("VanePump.loss_torque is no longer affine in |dp|: PumpTorque cannot represent it")
    return drag, t0 - drag, slope


# ---------------------------------------------------------------------------------------- holding the load
def holding_pressures(
    force: float,
    area_a: float,
    area_b: float,
    charge: float,
    charged: bool,
    volume_a: float | None = None,
    volume_b: float | None = None,
) -> tuple[float, float]:
    """Chamber pressures ``(p_a, p_b)`` that hold ``force`` (positive: side A pushes) at rest [Pa].

    Parameters
    ----------
    force : float
        Net force the chambers give, ``p_a a_a - p_b a_b - p_amb (a_a - a_b)`` [N]
        (:func:`vdesign.hydraulics.load.actuator_force` at rest).
    area_a, area_b : float
        Cap- and rod-side areas [m^2].
    charge : float
        The circuit's charge pressure [Pa].
    charged : bool
        The low side is held at the charge by a check valve (``closed-charged``, ``single-rod-pocv``); else the
        closed circuit, whose trapped fluid keeps its inventory.
    volume_a, volume_b : float, optional
        Fluid volumes of the sides [m^3] (the closed circuit's split; equal when not given).

    Notes
    -----
    Charged: the low side sits at the charge ``p_c``, so with ``u = (p_c - p_amb)(a_a - a_b)``:
    ``p_a = p_c + max(F - u, 0)/a_a``, ``p_b = p_c + max(u - F, 0)/a_b``. Closed (equal areas): the fluid moved
    from one side to the other raises one and lowers the other in proportion to the other's volume (equal
    compliance per volume), ``p_a = p_c + dp V_b/(V_a + V_b)``, ``p_b = p_c - dp V_a/(V_a + V_b)``,
    ``dp = F/a`` (as :func:`vdesign.hydraulics.circuit.required_charge_pressure`'s closed case).
    """
    if charged:
        unequal = (charge - AMBIENT_PRESSURE) * (area_a - area_b)
        return charge + max(force - unequal, 0.0) / area_a, charge + max(unequal - force, 0.0) / area_b
    va = 1.0 if volume_a is None else volume_a
    vb = 1.0 if volume_b is None else volume_b
    dp = float(pressure_difference(force, area_a, area_b, charge, single_rod=False))
    return charge + dp * vb / (va + vb), charge - dp * va / (va + vb)


def pressure_difference(force: Any, area_a: Any, area_b: Any, charge: Any, single_rod: bool) -> Any:
    """``p_a - p_b`` that holds ``force`` [Pa] (numbers or CasADi expressions): ``F / a`` for equal areas; for a
    single rod with the low side at the charge, ``max(F - u, 0)/a_a - max(u - F, 0)/a_b``,
    ``u = (p_c - p_amb)(a_a - a_b)`` (:func:`holding_pressures`)."""
    if not single_rod:
        return force / area_a
    ns = math_for(force, area_a, area_b, charge)
    unequal = (charge - AMBIENT_PRESSURE) * (area_a - area_b)
    return ns.maximum(force - unequal, 0.0) / area_a - ns.maximum(unequal - force, 0.0) / area_b


# ------------------------------------------------------------------------------------------------- shaft
def torque_loss(torque: Any, dp: Any) -> Any:
    """Loss torque of a :class:`vdesign.plants.pump_cylinder.PumpTorque` at ``dp`` [Pa] -> [N m]:
    ``drag + friction + friction_slope |dp|``."""
    ns = math_for(dp)
    return torque.drag + torque.friction + torque.friction_slope * ns.abs(dp)


def shaft_torque(hydraulic_power: Any, speed: float, loss: Any) -> Any:
    """Shaft torque of the pump [N m]: ``Q_pump dp / w + T_loss`` (numbers or CasADi expressions).

    Parameters
    ----------
    hydraulic_power : array_like
        ``Q_pump dp`` [W]: the pump's displaced flow ``k_p y`` (the delivered flow plus the leakage it makes up)
        times ``p_a - p_b``.
    speed : float
        Shaft speed ``w`` [rad/s].
    loss : array_like
        Loss torque at ``dp`` (drag, friction) [N m] (:func:`torque_loss`).

    Notes
    -----
    ``D dp / (2 pi)`` with ``D = 2 pi Q_pump / w`` (:func:`vdesign.pumps.losses.ideal_torque`; thesis eq 5-1
    ``P_in = w tau``), the model of the plant's shaft torque.

    Examples
    --------
    >>> round(shaft_torque(1e-4 * 1e6, 150.0, 0.1), 4)  # 100 W / 150 rad/s + 0.1 N m
    0.7667
    """
    return hydraulic_power / speed + loss


def duty_shaft_torques(
    force: Sequence[float],
    velocity: Sequence[float],
    area_a: Any,
    area_b: Any,
    charge: Any,
    single_rod: bool,
    leakage: Any,
    speed: float,
    loss: Callable[[Any], Any],
) -> list[Any]:
    """Shaft torque at each sample of a duty [N m] (numbers or CasADi expressions of the geometry).

    Parameters
    ----------
    force, velocity : sequence of float
        :func:`vdesign.hydraulics.load.actuator_force` [N] and the rod velocity [m/s] at the samples.
    area_a, area_b : array_like
        Piston areas [m^2].
    charge : array_like
        The circuit's charge pressure [Pa] (the low side of a single rod).
    single_rod : bool
        Unequal areas (:func:`pressure_difference`).
    leakage : array_like
        The pump's leakage coefficient ``L_f`` [m^3/(s Pa)].
    speed : float
        Shaft speed [rad/s].
    loss : callable
        ``loss(dp)``: the loss torque at the pressure difference [N m] (:func:`torque_loss`).

    Notes
    -----
    ``dp = p_a - p_b`` holds the load (:func:`pressure_difference`); the pump displaces the loaded chamber's flow
    plus the leakage, ``Q_pump = a_hi v + L_f dp``, so ``Q_pump dp = (F - u) v + L_f dp^2`` (``a_hi dp = F - u`` on
    either side); :func:`shaft_torque` of that. Compression flow and the tracking error are left out: the drive is
    that of the demanded motion.
    """
    out = []
    unequal = (charge - AMBIENT_PRESSURE) * (area_a - area_b) if single_rod else 0.0
    for f_k, v_k in zip(force, velocity, strict=True):
        dp = pressure_difference(f_k, area_a, area_b, charge, single_rod)
        power = (f_k - unequal) * v_k + leakage * dp**2
        out.append(shaft_torque(power, speed, loss(dp)))
    return out


def duty_samples(
    load: Load, amplitude: float, frequency: float, samples: int, offset: float = 0.0, periods: int = 1
) -> tuple[Any, Any, float]:
    """Actuator force [N] and rod velocity [m/s] at the midpoints of ``samples`` steps per duty period over
    ``periods`` periods from t = 0, and the step weight [s]: :func:`vdesign.hydraulics.load.actuator_force` on
    ``x_0 + a sin(2 pi f t)``.

    The weight is the step over ``periods``, ``1 / (samples f periods)``, so that ``sum(P_k) * weight`` is the energy
    of one period on average (the peak and rms are over every sample): with a load profile over time the duty does
    not repeat each period (``Requirements.duty_periods``)."""
    import numpy as np

    from vdesign.hydraulics.load import sine_motion

    t = (np.arange(samples * periods) + 0.5) / (samples * frequency)
    x, v, a = sine_motion(amplitude, frequency, t, offset)
    weight = 1.0 / (samples * frequency * periods)
    return np.asarray(actuator_force(load, x, v, a, t), dtype=float), v, weight
