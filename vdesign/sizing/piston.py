"""Size a swashplate axial piston pump (``[design] pump = "piston"``): variables, registry, objectives, solve.

Decision variables (per piston count ``N``, which is enumerated over ``[design] piston_counts`` as the vane
count is): piston diameter ``d``, pitch radius ``R``, largest swash angle ``a_max``, the cylinder bore (fixed
unless ``[requirements] bore_range``) and the shaft speed (fixed at the requirement's unless ``[design] speed``
gives bounds). The flow is velocity-control paper eq 16 (``Q = omega N A R tan(a) / pi``), the leakage velocity-control
paper eq 18 (``Q_l = C_tp p``) with ``C_tp`` built from the laminar gaps of the geometry
(:func:`vdesign.pumps.piston_block.piston_leakage_coefficient`).

The registry (:func:`piston_registry`) takes the constraints every pump shares from
:mod:`vdesign.sizing.constraints` (net flow at ``a_max`` and at the swing the displacement actuator gives at the
duty frequency, load pressure within ``p_max``, volumetric efficiency, actuator bandwidth, natural frequency,
the circuit's charge and the single rod's retracting flow) and adds the piston pump's own: ``swash_angle``
(``a_max`` within ``[requirements] swash_angle_limit``), ``piston_speed`` (mean piston speed), ``ligament``
(block material between neighbouring bores at least the wall rule
:func:`vdesign.pumps.piston_block.block_wall`: a fraction of ``d`` and the hoop stress at ``p_max``), ``hub``
(the same wall between the bores and the shaft), ``kidney_port`` (flow velocity through the pressure kidney
of the valve plate), ``slipper_fit`` (the slipper sized for the hydrostatic balance ratio fits between its
neighbours), ``ripple`` (the kinematic flow ripple of ``N`` pistons within ``[requirements] ripple_limit``,
the same requirement as the vane pump's), ``slipper_pressure`` (the contact pressure of the unbalanced rest
of the piston force) and the limits of a catalogue series: ``speed_size`` (``omega V^(1/3)``, the similarity
number whose limit ``n_max V^(1/3) = const`` a catalogue series follows), ``slipper_speed`` (``omega R / cos a``),
``slipper_pv`` (contact pressure times sliding speed), ``slipper_lift_off`` (piston and slipper inertia at the
dead centre against the charge's hold-down and the retainer) and ``side_pressure`` (the piston's bearing pressure
on its bore mouth). With ``[design] motor = "catalogue"`` the motor constraints of :mod:`vdesign.sizing.drive` take the
piston pump's shaft torque (:func:`piston_shaft`).
Its mass model is :func:`vdesign.pumps.piston_block.piston_pump_body` (block, pistons, slippers, plates,
shaft and aluminium case, the port cover thickened with the pressure, times the catalogue factor of
:class:`vdesign.pumps.piston_block.PistonConstruction`); its losses (energy, drive, and the plant's
``PumpTorque``) are :func:`vdesign.pumps.piston_block.piston_loss_torque`. The best count is chosen by
:func:`choose_count` (odd counts first, then the fewest pistons within ``[design] piston_count_tolerance``).

:class:`PistonDesign` is the piston pump's plug-in of the design loop (:func:`vdesign.sizing.solve.design_loop`):
one CasADi SX + IPOPT solver is built per run with ``N`` a parameter (every expression is smooth in ``N``) and
re-solved for each count from deterministic starts in the box (:class:`PistonCountSolver`); a solution is
accepted only when IPOPT returns ``Solve_Succeeded`` *and* every constraint re-evaluated on floats holds within
``[design] tolerance``.

Defaults of the piston keys of ``[requirements]`` (assumptions a user should revisit): ``swash_angle_limit``
20 deg (swashplate units are commonly built to 15-21 deg: the slipper hold-down and the piston side load
``F tan a`` grow with it), ``piston_speed_limit`` 5 m/s mean, ``port_velocity_limit`` 8 m/s in the kidney,
``block_stress_limit`` 100 MPa (steel or ductile-iron block, yield about 400 MPa over 4),
``min_ligament_ratio`` 0.2 of the diameter, ``slipper_balance`` 0.95 (the film carries 95 % of the piston
force), ``slipper_pressure_limit`` 10 MPa on the bronze-faced land, running films ``piston_clearance``
10 um (radial), ``slipper_clearance`` 15 um, ``valve_plate_clearance`` 10 um (swashplate units run films of
5-20 um). The catalogue limits are the envelope of the Bosch Rexroth A10VSO series 31 (data sheet RE 92711:
18 to 140 cm^3 at nominal speeds 3300 to 1800 rpm, 280 bar nominal, 350 bar maximum), each size modelled with
9 pistons at 18 deg and ``R = 2.2 d`` (the tests recompute every number): ``speed_size_limit`` 9.55 m/s
(``n V^(1/3)`` = 9120 rpm cm^3^(1/3), the series' geometric mean; its sizes lie within -5/+3 %),
``slipper_speed_limit`` 10.5 m/s and ``slipper_pv_limit`` 15.5 MPa m/s (the series' largest at its nominal
speed and pressure), ``side_pressure_limit`` 12 MPa (its largest at 350 bar); ``retainer_force`` 0 N (the
charge alone holds the slippers down: give the retainer's force for a pump that has one).

Examples
--------
>>> from vdesign.study import parse_study
>>> rig = {"fluid": {"preset": "iso-vg-46"}, "cylinder": {"bore": "40 mm", "stroke": "200 mm"},
...        "load": {"mass": "80 kg", "viscous": "2000 N*s/m"}, "pump": {"speed": "1500 rpm"},
...        "stator": {"bandwidth": "15 Hz"}}  # a made-up press axis, unlike the thesis rig
>>> duty = {"amplitude": "40 mm", "frequency": "1 Hz", "max_pressure": "80 bar", "shaft_radius": "8 mm"}
>>> study = parse_study(rig | {"requirements": duty, "design": {"pump": "piston", "piston_counts": [7, 9]}})
>>> from vdesign.sizing.solve import run_design
>>> result = run_design(study)
>>> result.best.count in (7, 8, 9) and result.best.accepted
True
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign import glossary
from vdesign.hydraulics.cylinder import AMBIENT_PRESSURE
from vdesign.pumps.piston import piston_flow
from vdesign.pumps.piston_block import (
    PistonConstruction,
    PistonLosses,
    PistonLossTorque,
    block_wall,
    bore_ligament,
    kidney_area,
    kinematic_ripple,
    mean_piston_speed,
    piston_internal_volume,
    piston_leakage_coefficient,
    piston_loss_torque,
    piston_pump_body,
    piston_side_pressure,
    slipper_contact_pressure,
    slipper_lift_off_force,
    slipper_radius,
    slipper_sliding_speed,
    speed_size,
)
from vdesign.sizing.constraints import (
    Constraint,
    PumpTerms,
    case_constraints,
    charge_at,
    circuit_constraints,
    shared_constraints,
    side_volumes,
)
from vdesign.sizing.outcome import (
    BACKOFF,
    IPOPT_OPTIONS,
    DesignResult,
    DesignRow,
    InfeasibleRequirement,
    Sensitivity,
    _ipopt_outcome,
    evaluate_point,
    outcome_columns,
)
from vdesign.sizing.problem import Objective, Params, _duty_forces
from vdesign.sizing.requirements import PARAMETERS, Requirements, requirements_from_study

if TYPE_CHECKING:
    import pandas as pd

    from vdesign.schema import DesignSection
    from vdesign.study import Study

__all__ = [
    "PISTON_VARIABLES",
    "PistonPoint",
    "PistonRequirements",
    "piston_requirements",
    "piston_terms",
    "piston_registry",
    "piston_objective",
    "piston_cycle_energy",
    "piston_shaft_power",
    "piston_limit_torque",
    "piston_shaft",
    "piston_drive",
    "piston_losses",
    "piston_chamber_volumes",
    "PistonDesignResult",
    "PistonCountSolver",
    "PistonDesign",
    "piston_point_from_study",
    "piston_result",
    "choose_count",
]

TWO_PI = 2.0 * np.pi

#: Decision variables in the optimizer's order: (name, CSV column, factor SI -> CSV unit).
PISTON_VARIABLES: tuple[tuple[str, str, float], ...] = (
    ("piston_diameter", "piston_diameter_mm", glossary.factor("_mm")),
    ("pitch_radius", "pitch_radius_mm", glossary.factor("_mm")),
    ("max_angle", "max_angle_deg", glossary.factor("_deg")),
    ("bore", "bore_mm", glossary.factor("_mm")),
    ("speed", "speed_rpm", glossary.factor("_rpm")),
)
#: The optimizer's units (factor from SI): mm, mm, deg, mm, hundreds of rpm, so every variable is of order 10.
_SCALE = np.array([1e3, 1e3, 180.0 / np.pi, 1e3, 60.0 / TWO_PI / 100.0])

#: Running films of the piston pump when the study gives none [m] (:class:`PistonLosses`' defaults).
_FILMS = ("piston_clearance", "slipper_clearance", "valve_plate_clearance")
DEFAULT_GAPS = {k: getattr(PistonLosses(), k) for k in _FILMS}


@dataclass(frozen=True)
class PistonPoint:
    """One candidate piston pump in SI; fields are floats or CasADi symbols.

    The fields are named as the decision variables (:data:`PISTON_VARIABLES`), the ``[pump]`` keys and the
    ``design.csv`` columns; the formulas write them ``d``, ``R`` and ``a_max``.

    Attributes
    ----------
    piston_diameter, pitch_radius : float
        Piston diameter d, pitch radius R of the bores [m].
    max_angle : float
        Largest swash angle a_max [rad].
    bore : float
        Cylinder bore [m].
    speed : float
        Shaft speed [rad/s].
    """

    piston_diameter: Any
    pitch_radius: Any
    max_angle: Any
    bore: Any
    speed: Any

    @classmethod
    def from_scaled(cls, z: Any) -> PistonPoint:
        """From the optimizer's vector (mm, mm, deg, mm, 100 rpm), numpy array or CasADi column."""
        return cls(*(z[i] / _SCALE[i] for i in range(len(PISTON_VARIABLES))))

    def to_scaled(self) -> np.ndarray:
        """The optimizer's vector (numbers only)."""
        return (
            np.array([self.piston_diameter, self.pitch_radius, self.max_angle, self.bore, self.speed], dtype=float)
            * _SCALE
        )

    def display(self) -> dict[str, float]:
        """The CSV columns of :data:`PISTON_VARIABLES`."""
        values = (self.piston_diameter, self.pitch_radius, self.max_angle, self.bore, self.speed)
        return {col: float(v) * f for (_, col, f), v in zip(PISTON_VARIABLES, values, strict=True)}


@dataclass(frozen=True)
class PistonRequirements:
    """The piston pump's own limits, films and proportions (SI; see the module docstring for the defaults)."""

    swash_angle_limit: float
    piston_speed_limit: float
    port_velocity_limit: float
    block_stress_limit: float
    min_ligament_ratio: float
    slipper_balance: float
    slipper_pressure_limit: float
    piston_clearance: float
    slipper_clearance: float
    valve_plate_clearance: float
    speed_size_limit: float
    slipper_speed_limit: float
    slipper_pv_limit: float
    side_pressure_limit: float
    retainer_force: float
    construction: PistonConstruction = PistonConstruction()

    @property
    def losses(self) -> PistonLosses:
        """The films and slipper balance as the loss model's :class:`PistonLosses` (its friction defaults)."""
        return PistonLosses(
            piston_clearance=self.piston_clearance,
            slipper_clearance=self.slipper_clearance,
            valve_plate_clearance=self.valve_plate_clearance,
            slipper_balance=self.slipper_balance,
        )


def piston_requirements(study: Study) -> PistonRequirements:
    """The piston keys of ``[requirements]`` (films fall back to the defaults of :data:`DEFAULT_GAPS`)."""
    from vdesign.schema import RequirementsSection

    rq = study.requirements if study.requirements is not None else RequirementsSection()

    def gap(key: str) -> float:
        value = getattr(rq, key)
        return float(DEFAULT_GAPS[key] if value is None else value)

    return PistonRequirements(
        swash_angle_limit=float(rq.swash_angle_limit),
        piston_speed_limit=float(rq.piston_speed_limit),
        port_velocity_limit=float(rq.port_velocity_limit),
        block_stress_limit=float(rq.block_stress_limit),
        min_ligament_ratio=float(rq.min_ligament_ratio),
        slipper_balance=float(rq.slipper_balance),
        slipper_pressure_limit=float(rq.slipper_pressure_limit),
        piston_clearance=gap("piston_clearance"),
        slipper_clearance=gap("slipper_clearance"),
        valve_plate_clearance=gap("valve_plate_clearance"),
        speed_size_limit=float(rq.speed_size_limit),
        slipper_speed_limit=float(rq.slipper_speed_limit),
        slipper_pv_limit=float(rq.slipper_pv_limit),
        side_pressure_limit=float(rq.side_pressure_limit),
        retainer_force=float(rq.retainer_force),
    )


def _leakage(req: Requirements, pq: PistonRequirements, d: PistonPoint, N: Any) -> Any:
    if req.leakage_coefficient is not None:  # vdesign check: the study's pump states its C_tp, as the plant runs it
        return req.leakage_coefficient + 0.0 * d.piston_diameter
    return piston_leakage_coefficient(
        d.piston_diameter, d.pitch_radius, N, req.viscosity, pq.piston_clearance, pq.slipper_clearance,
        pq.valve_plate_clearance, pq.construction,
    )  # fmt: skip


def piston_losses(req: Requirements, pq: PistonRequirements, d: PistonPoint, N: Any) -> PistonLossTorque:
    """Shaft loss torque of the point at its largest swash angle and speed
    (:func:`vdesign.pumps.piston_block.piston_loss_torque`, the terms the plant's ``PumpTorque`` carries)."""
    return piston_loss_torque(
        d.piston_diameter, d.pitch_radius, N, d.max_angle, d.speed, req.viscosity, pq.losses, pq.construction
    )


def piston_terms(req: Requirements, pq: PistonRequirements, leakage: float | None = None) -> PumpTerms:
    """What the shared constraints need from the piston pump: velocity-control paper eq 16 at the swash angle, full
    control ``a_max``, ``C_tp`` of velocity-control paper eq 18 (the gaps'
    :func:`~vdesign.pumps.piston_block.piston_leakage_coefficient`, or ``leakage`` when a study states its pump's
    coefficient) and :func:`~vdesign.pumps.piston_block.piston_internal_volume`."""
    c = pq.construction

    def leak(d: PistonPoint, p: Any, N: Any) -> Any:
        return leakage + 0.0 * d.piston_diameter if leakage is not None else _leakage(req, pq, d, N)

    return PumpTerms(
        flow=lambda d, a, N: piston_flow(a, N, np.pi * d.piston_diameter**2 / 4.0, d.pitch_radius, d.speed),
        control=lambda d: d.max_angle,
        leakage=leak,
        internal_volume=lambda d, N: piston_internal_volume(d.piston_diameter, d.pitch_radius, N, d.max_angle, c),
        flow_source="velocity-control paper eq 16",
    )


def piston_chamber_volumes(req: Requirements, pq: PistonRequirements, d: PistonPoint, N: int) -> tuple[Any, Any]:
    """Side volumes at mid-stroke with the piston pump's internal volume (``constraints.side_volumes``) [m^3]."""
    return side_volumes(
        req, d.bore, piston_internal_volume(d.piston_diameter, d.pitch_radius, N, d.max_angle, pq.construction)
    )


def piston_registry(req: Requirements, pq: PistonRequirements, leakage: float | None = None) -> tuple[Constraint, ...]:
    """Every constraint of the piston-pump sizing problem, in a fixed order (the module docstring lists them).

    Parameters
    ----------
    req : Requirements
        The shared requirement.
    pq : PistonRequirements
        The piston pump's own limits.
    leakage : float, optional
        A stated leakage coefficient [m^3/(s Pa)] instead of the gap model (``vdesign check`` of a study that
        gives ``[pump] leakage_coefficient``).

    Returns
    -------
    tuple of Constraint
    """
    terms = piston_terms(req, pq, leakage)
    shared = shared_constraints(req, terms, "a_max")
    c = pq.construction
    beta = pq.slipper_balance

    def wall(d: PistonPoint, p: Any) -> Any:
        return block_wall(d.piston_diameter, p.max_pressure, pq.min_ligament_ratio, pq.block_stress_limit)

    def port_velocity(d: PistonPoint, p: Any, N: Any) -> Any:
        return terms.flow(d, d.max_angle, N) / kidney_area(d.piston_diameter, d.pitch_radius, c.port_ratio)

    def slipper_room(d: PistonPoint, p: Any, N: Any) -> Any:
        return c.slipper_fit * (
            bore_ligament(d.piston_diameter, d.pitch_radius, N) + d.piston_diameter
        )  # the fit fraction of the pitch chord

    def displacement(d: PistonPoint, N: Any) -> Any:
        return N * np.pi * d.piston_diameter**2 / 4.0 * piston_stroke_of(d)

    def slipper_pv(d: PistonPoint, p: Any, N: Any) -> Any:
        contact = slipper_contact_pressure(p.max_pressure, d.piston_diameter, d.max_angle, beta, c.pocket_ratio)
        return contact * slipper_sliding_speed(d.pitch_radius, d.max_angle, d.speed)

    def hold_down(d: PistonPoint, p: Any, N: Any) -> Any:
        va, vb = piston_chamber_volumes(req, pq, d, N)
        charge = charge_at(req, d.bore, 0.5 * (va + vb), p)
        return (charge - AMBIENT_PRESSURE) * np.pi * d.piston_diameter**2 / 4.0 + pq.retainer_force

    own = (
        Constraint(
            "swash_angle",
            lambda d, p, N: d.max_angle,
            pq.swash_angle_limit,
            "deg",
            "<=",
            "largest swash angle within the limit of the swashplate's hold-down and the pistons' side load",
        ),
        Constraint(
            "piston_speed",
            lambda d, p, N: mean_piston_speed(d.pitch_radius, d.max_angle, d.speed),
            pq.piston_speed_limit,
            "m/s",
            "<=",
            "mean piston speed 2 R tan(a_max) omega / pi (stroke velocity-control paper eq 15)",
        ),
        Constraint(
            "ligament",
            lambda d, p, N: bore_ligament(d.piston_diameter, d.pitch_radius, N),
            lambda d, p, N: wall(d, p),
            "mm",
            ">=",
            "block between neighbouring bores 2 R sin(pi/N) - d at least max(ratio d, p d / (2 sigma)) (hoop rule)",
        ),
        Constraint(
            "hub",
            lambda d, p, N: d.pitch_radius - 0.5 * d.piston_diameter - req.shaft_radius,
            lambda d, p, N: wall(d, p),
            "mm",
            ">=",
            "block between the bores and the shaft at least the same wall",
        ),
        Constraint(
            "kidney_port",
            port_velocity,
            pq.port_velocity_limit,
            "m/s",
            "<=",
            "ideal flow at a_max through the pressure kidney w (pi R - w), w = port_ratio d",
        ),
        Constraint(
            "slipper_fit",
            lambda d, p, N: 2.0 * slipper_radius(d.piston_diameter, d.max_angle, beta, c.pocket_ratio),
            slipper_room,
            "mm",
            "<=",
            "the slipper sized for the balance ratio (hydrostatic pad, Rowe) within the fit fraction of the pitch "
            "chord",
        ),
        Constraint(
            "ripple",
            lambda d, p, N: kinematic_ripple(N) + 0.0 * d.piston_diameter,
            req.ripple_limit,
            "%",
            "<=",
            "kinematic flow ripple peak-to-peak over mean, pi/(2N) tan(pi/(4N)) odd, pi/N tan(pi/(2N)) even",
        ),
        Constraint(
            "slipper_pressure",
            lambda d, p, N: slipper_contact_pressure(
                p.max_pressure, d.piston_diameter, d.max_angle, beta, c.pocket_ratio
            ),
            pq.slipper_pressure_limit,
            "MPa",
            "<=",
            "contact pressure of the piston force the slipper film does not carry, (1 - beta) p / (2 beta ln(1/k))",
        ),
        Constraint(
            "speed_size",
            lambda d, p, N: speed_size(displacement(d, N), d.speed),
            pq.speed_size_limit,
            "m/s",
            "<=",
            "omega V^(1/3) within the catalogue series' n_max V^(1/3) (Rexroth A10VSO RE 92711; similarity, "
            "Ivantysyn and Ivantysynova)",
        ),
        Constraint(
            "slipper_speed",
            lambda d, p, N: slipper_sliding_speed(d.pitch_radius, d.max_angle, d.speed),
            pq.slipper_speed_limit,
            "m/s",
            "<=",
            "largest slipper sliding speed omega R / cos(a_max) (Ivantysyn and Ivantysynova, slipper kinematics)",
        ),
        Constraint(
            "slipper_pv",
            slipper_pv,
            pq.slipper_pv_limit,
            "MPa m/s",
            "<=",
            "slipper contact pressure at p_max times its sliding speed (wear and heat of the land)",
        ),
        Constraint(
            "slipper_lift_off",
            lambda d, p, N: slipper_lift_off_force(d.piston_diameter, d.pitch_radius, d.max_angle, d.speed, c, beta),
            hold_down,
            "N",
            "<=",
            "piston and slipper inertia m omega^2 R tan(a_max) at the dead centre within the hold-down: the charge "
            "over the case on the piston plus the retainer",
        ),
        Constraint(
            "side_pressure",
            lambda d, p, N: piston_side_pressure(p.max_pressure, d.piston_diameter, d.pitch_radius, d.max_angle, c),
            pq.side_pressure_limit,
            "MPa",
            "<=",
            "bearing pressure of the piston on its bore mouth under the side force p A tan(a_max) (Manring)",
        ),
    )
    base = (
        shared["net_flow"],
        shared["stator_flow"],
        shared["load_pressure"],
        shared["volumetric_efficiency"],
        *own,
        shared["stator_bandwidth"],
        shared["natural_frequency"],
    )
    energy: tuple[Constraint, ...] = ()
    if req.max_input_energy is not None:
        energy = (
            Constraint(
                "input_energy",
                lambda d, p, N: piston_cycle_energy(d, p, N, req, pq),
                req.max_input_energy,
                "J",
                "<=",
                "shaft energy per duty cycle: load work, leakage C_tp p^2, slipper and valve-plate drag",
            ),
        )
    drive: tuple[Constraint, ...] = ()
    if req.motors:
        from vdesign.sizing.drive import catalogue_constraints

        drive = catalogue_constraints(req, req.motors, piston_shaft(req, pq))
    cases = case_constraints(req, lambda r: piston_registry(r, pq, leakage))
    return base + circuit_constraints(req, terms) + energy + drive + cases


def piston_stroke_of(d: PistonPoint) -> Any:
    """Stroke ``2 R tan(a_max)`` of the point [m] (:func:`vdesign.pumps.piston_block.piston_stroke`)."""
    from vdesign.pumps.piston_block import piston_stroke

    return piston_stroke(d.pitch_radius, d.max_angle)


def piston_shaft_power(
    d: PistonPoint, params: Any, N: Any, req: Requirements, pq: PistonRequirements, samples: int = 32
) -> tuple[list[Any], float]:
    """Shaft power at the midpoints of ``samples`` steps of one duty period, and the step [W, s].

    ``P_k = (F_k - u) v_k + C_tp p_k^2 + omega T_loss(p_k)`` with ``p_k`` the pressure difference that holds
    ``F_k`` (:func:`vdesign.actuator.pressure_difference`: ``F_k / A`` for equal areas, the charge ``u`` on the
    unequal areas of a single rod): the ideal flow of the loaded chamber plus ``C_tp p`` against ``p`` (velocity-control
    paper eqs 16, 18) plus the loss torque
    :func:`piston_losses` (drag, seal, friction ``~ |p|``), as :func:`vdesign.sizing.problem.duty_shaft_power`
    for the vane pump. Entries are numbers or CasADi expressions.
    """
    from vdesign.actuator import pressure_difference

    force, vel, dt = _duty_forces(req, samples)
    a_a, a_b = req.areas(d.bore)
    leak = _leakage(req, pq, d, N)
    loss = piston_losses(req, pq, d, N)
    # a single rod holds the load with its low side at the circuit's charge (vdesign.actuator.duty_shaft_torques)
    charge = charge_at(req, d.bore, _mean_piston_side(req, pq, d, N), params) if req.single_rod else 0.0
    unequal = (charge - AMBIENT_PRESSURE) * (a_a - a_b) if req.single_rod else 0.0
    powers = []
    for f_k, v_k in zip(force, vel, strict=True):
        p = pressure_difference(f_k, a_a, a_b, charge, req.single_rod)
        powers.append(float(f_k * v_k) - unequal * v_k + leak * p**2 + d.speed * loss.total(p))
    return powers, dt


def _mean_piston_side(req: Requirements, pq: PistonRequirements, d: PistonPoint, N: Any) -> Any:
    va, vb = piston_chamber_volumes(req, pq, d, N)
    return 0.5 * (va + vb)


def piston_cycle_energy(
    d: PistonPoint, params: Any, N: Any, req: Requirements, pq: PistonRequirements, samples: int = 32
) -> Any:
    """Shaft energy over one duty cycle: load work + leakage + drag + friction [J] (the sum of
    :func:`piston_shaft_power` over the period)."""
    powers, dt = piston_shaft_power(d, params, N, req, pq, samples)
    energy = powers[0]
    for p_k in powers[1:]:
        energy = energy + p_k
    return energy * dt


def piston_limit_torque(d: PistonPoint, params: Any, N: Any, req: Requirements, pq: PistonRequirements) -> Any:
    """Shaft torque at full swash against ``p_max``: ``D p_max / (2 pi) + T_loss(p_max)`` [N m]."""
    displacement = N * np.pi * d.piston_diameter**2 / 4.0 * piston_stroke_of(d)
    return displacement * params.max_pressure / TWO_PI + piston_losses(req, pq, d, N).total(params.max_pressure)


def piston_shaft(req: Requirements, pq: PistonRequirements) -> tuple[Any, Any, Any]:
    """The piston pump's ``(rms torque, torque at p_max, speed)`` over the duty as functions of
    ``(point, params, N)`` for :func:`vdesign.sizing.drive.motor_constraints` [N m, N m, rad/s]."""
    from vdesign.sizing.drive import DUTY_SAMPLES

    def rms(d: PistonPoint, p: Any, N: Any) -> Any:
        powers, _ = piston_shaft_power(d, p, N, req, pq, DUTY_SAMPLES)
        total = (powers[0] / d.speed) ** 2
        for p_k in powers[1:]:
            total = total + (p_k / d.speed) ** 2
        return (total / len(powers)) ** 0.5

    def limit(d: PistonPoint, p: Any, N: Any) -> Any:
        return piston_limit_torque(d, p, N, req, pq)

    return rms, limit, lambda d, p, N: d.speed


def piston_drive(d: PistonPoint, N: int, req: Requirements, pq: PistonRequirements, motors: Any) -> Any:
    """The :class:`vdesign.sizing.drive.DriveResult` of the point: shaft torque over the duty, at ``p_max``, motor."""
    from vdesign.sizing.drive import DUTY_SAMPLES, drive_from_torques

    params = Params.of(req)
    powers, _ = piston_shaft_power(d, params, N, req, pq, DUTY_SAMPLES)
    torques = [float(p_k) / float(d.speed) for p_k in powers]
    return drive_from_torques(torques, float(piston_limit_torque(d, params, N, req, pq)), float(d.speed), motors)


def _body(d: PistonPoint, p: Any, N: Any, req: Requirements, pq: PistonRequirements) -> Any:
    wall = block_wall(d.piston_diameter, p.max_pressure, pq.min_ligament_ratio, pq.block_stress_limit)
    return piston_pump_body(
        d.piston_diameter,
        d.pitch_radius,
        N,
        d.max_angle,
        p.max_pressure,
        req.shaft_radius,
        wall,
        pq.construction,
        pq.slipper_balance,
    )


def piston_objective(name: str, req: Requirements, pq: PistonRequirements) -> Objective:
    """The objective ``name`` (``mass``, ``envelope``, ``input_energy``) of the piston pump.

    ``mass`` and ``envelope`` are :func:`vdesign.pumps.piston_block.piston_pump_body`'s [g], [cm^3];
    ``input_energy`` is :func:`piston_cycle_energy` [J].
    """

    def mass(d: PistonPoint, p: Any, N: Any) -> Any:
        return _body(d, p, N, req, pq).mass

    def envelope(d: PistonPoint, p: Any, N: Any) -> Any:
        body = _body(d, p, N, req, pq)
        return body.width**2 * body.length

    table = {
        "mass": Objective("mass", mass, "g", "mass_g"),
        "envelope": Objective("envelope", envelope, "cm^3", "envelope_cm3"),
        "input_energy": Objective(
            "input_energy", lambda d, p, N: piston_cycle_energy(d, p, N, req, pq), "J", "input_energy_J"
        ),
    }
    if name not in table:
        raise ValueError(f"unknown objective {name!r} (objectives are {', '.join(table)})")
    return table[name]


@dataclass(frozen=True, repr=False)
class PistonDesignResult(DesignResult):
    """A row per piston count (``DesignRow.count`` is the piston count), the best one, and timings.

    ``piston`` holds the piston pump's own requirement; the rest is :class:`vdesign.sizing.solve.DesignResult`.
    """

    piston: PistonRequirements | None = None
    count_name = "piston count"
    pump = "piston"

    @staticmethod
    def point_of(row: DesignRow) -> PistonPoint:
        """``row``'s geometry (a :class:`PistonPoint`; ``DesignRow.point`` is typed for the vane pump)."""
        point: Any = row.point
        assert isinstance(point, PistonPoint)
        return point

    @property
    def preq(self) -> PistonRequirements:
        """The piston pump's own requirement."""
        assert self.piston is not None
        return self.piston

    def leakage_coefficient(self, row: DesignRow) -> float:
        """``C_tp`` of ``row``'s geometry [m^3/(s Pa)] (velocity-control paper eq 18)."""
        return float(_leakage(self.requirements, self.preq, self.point_of(row), row.count))

    def cycle_energy(self) -> float:
        """Shaft energy of the best design over one duty cycle [J] (:func:`piston_cycle_energy`)."""
        best = self.best
        return float(piston_cycle_energy(self.point_of(best), Params.of(self.requirements), best.count,
                                         self.requirements, self.preq))  # fmt: skip

    def chamber_volumes(self) -> tuple[float, float]:
        """Side volumes at mid-stroke of the best design [m^3]."""
        best = self.best
        va, vb = piston_chamber_volumes(self.requirements, self.preq, self.point_of(best), best.count)
        return float(va), float(vb)

    def _charge(self, row: DesignRow) -> float:
        point = self.point_of(row)
        va, vb = piston_chamber_volumes(self.requirements, self.preq, point, row.count)
        return float(charge_at(self.requirements, point.bore, 0.5 * (va + vb), Params.of(self.requirements)))

    def to_frame(self) -> pd.DataFrame:
        """One row per piston count: geometry, displacement, ``C_tp``, objective, status, binding, margins [%]."""
        import pandas as pd

        records = []
        for row in self.rows:
            rec: dict[str, Any] = {"piston_count": row.count}
            if row.point is not None:
                d = self.point_of(row)
                rec.update(d.display())
                area = np.pi * d.piston_diameter**2 / 4.0
                rec["displacement_cm3_rev"] = glossary.to_unit(
                    float(row.count * area * 2.0 * d.pitch_radius * np.tan(d.max_angle)), "_cm3_rev"
                )
                rec["leakage_coefficient_L_min_bar"] = glossary.to_unit(self.leakage_coefficient(row), "_L_min_bar")
            else:
                rec.update({col: math.nan for _, col, _ in PISTON_VARIABLES})
                rec["displacement_cm3_rev"] = math.nan
                rec["leakage_coefficient_L_min_bar"] = math.nan
            charge = self._charge(row) * 1e-5 if row.point is not None else math.nan
            rec.update(outcome_columns(self, row, charge))
            records.append(rec)
        return pd.DataFrame.from_records(records)

    @property
    def charge_pressure(self) -> float:
        """Charge pressure of the best design's circuit [Pa]: the study's, or the least the duty needs."""
        return self._charge(self.best)

    def headline(self) -> dict[str, Any]:
        """The best design's few numbers for the terminal."""
        best = self.best
        head: dict[str, Any] = {"pump": "piston", "piston_count": best.count}
        head.update(self.point_of(best).display())
        head["objective"] = self.objective.name
        head[self.objective_column] = best.objective
        head["mass_kg"] = best.mass
        head["binding"] = ", ".join(best.binding) or "none"
        head["accepted piston counts"] = sum(r.accepted for r in self.rows)
        head["wall_time_s"] = self.wall_time
        return head

    def best_pump(self, study: Study) -> tuple[Any, Any, tuple[float, float]]:
        """The best design as ``study``'s ``[pump]`` and ``[stator]`` tables and its chamber volumes [m^3]:
        ``[pump] type = "piston"`` with the chosen geometry and its ``C_tp`` (velocity-control paper eq 18) as
        ``leakage_coefficient``; the swashplate is moved by the ``[stator]`` model, its travel the largest swash
        angle (``[stator] travel`` left out, so the plant takes ``[pump] max_angle``)."""
        best = self.best
        p = self.point_of(best)
        req = self.requirements
        vane_keys = ("stator_radius", "rotor_radius", "vane_width", "depth", "vane_count", "max_offset",
                     "axial_clearance", "tip_clearance", "side_clearance", "pump_constant")  # fmt: skip
        pump = study.pump.model_copy(
            update={key: None for key in vane_keys}
            | {
                "type": "piston",
                "piston_count": best.count,
                "piston_diameter": float(p.piston_diameter),
                "pitch_radius": float(p.pitch_radius),
                "max_angle": float(p.max_angle),
                "leakage_coefficient": self.leakage_coefficient(best),
                "speed": float(p.speed),
                "rated_pressure": req.max_pressure,
            }
        )
        stator = study.stator.model_copy(update={"travel": None})
        return pump, stator, self.chamber_volumes()

    def constraint_frame(self) -> pd.DataFrame:
        """The best row's constraints (``check.csv``'s columns)."""
        from vdesign.sizing.table import constraint_table

        assert self.best.point is not None
        return constraint_table(
            self.constraints, self.best.point, Params.of(self.requirements), self.best.count
        ).to_frame()


def _bounds(req: Requirements, design: DesignSection) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the optimizer's vector (scaled)."""
    speed = design.speed if design.speed is not None else (req.speed, req.speed)
    pairs = [design.piston_diameter, design.pitch_radius, design.max_angle, req.bore_bounds, speed]
    lo = np.array([p[0] for p in pairs]) * _SCALE
    hi = np.array([p[1] for p in pairs]) * _SCALE
    return lo, hi


_FRACTIONS = (0.5, 0.25, 0.75, 0.125, 0.875, 0.375, 0.625)


def _starts(lo: np.ndarray, hi: np.ndarray, count: int) -> list[tuple[str, np.ndarray]]:
    return [(f"box{i}", lo + t * (hi - lo)) for i, t in enumerate(_FRACTIONS[: max(count, 1)])]


@dataclass
class _NLP:
    solver: Any
    phase1: Any
    dL_dp: Any
    g: Any
    constraints: tuple[Constraint, ...]


def _build(constraints: tuple[Constraint, ...], objective: Objective) -> _NLP:
    import casadi as ca

    z = ca.SX.sym("z", len(PISTON_VARIABLES))
    p_req = ca.SX.sym("p", len(PARAMETERS))
    n_sym, f_ref = ca.SX.sym("N"), ca.SX.sym("f_ref")
    point, params = PistonPoint.from_scaled(z), Params.from_vector(p_req)
    g = ca.vertcat(*(c.normalized(point, params, n_sym) for c in constraints))
    f = objective.fn(point, params, n_sym) / f_ref
    p = ca.vertcat(p_req, n_sym, f_ref)
    solver = ca.nlpsol("piston_design", "ipopt", {"x": z, "p": p, "f": f, "g": g}, IPOPT_OPTIONS)
    s = ca.SX.sym("s")
    phase1 = ca.nlpsol("piston_phase1", "ipopt", {"x": ca.vertcat(z, s), "p": p, "f": s, "g": g - s}, IPOPT_OPTIONS)
    lam = ca.SX.sym("lam", g.shape[0])
    dL_dp = ca.Function("dL_dp", [z, p, lam], [ca.gradient(f + ca.dot(lam, g), p_req)])
    return _NLP(solver, phase1, dL_dp, g, constraints)


def _check_supported(req: Requirements, study: Study) -> None:
    from vdesign.study import StudyError

    if req.stator_rate_limit is not None:
        raise StudyError("stator.rate_limit: a stator offset rate [m/s] means nothing to a swashplate; leave it out "
                         "for a piston pump (its swash rate is not limited by the stator model)")  # fmt: skip
    if study.stator.travel is not None:
        raise StudyError("stator.travel: a stator travel [m] means nothing to a swashplate; the design chooses "
                         "the largest swash angle (leave stator.travel out for a piston pump)")  # fmt: skip


def _fixed_violation(constraints: tuple[Constraint, ...], lo: np.ndarray, hi: np.ndarray, params: Params,
                     counts: range, tol: float) -> Constraint | None:  # fmt: skip
    """A constraint violated at every corner and the centre of the box, for every count, by the same amount: one
    that no geometry changes (the slipper's contact pressure, the actuator's bandwidth)."""
    probes = [lo, hi, 0.5 * (lo + hi)]
    for c in constraints:
        values = [float(c.normalized(PistonPoint.from_scaled(z), params, N)) for z in probes for N in counts]
        if min(values) > tol and max(values) - min(values) <= 1e-9 * max(1.0, abs(max(values))):
            return c
    return None


def _describe(c: Constraint, point: PistonPoint, params: Params, N: int, where: str) -> str:
    value = float(c.value(point, params, N)) * c.factor
    limit = float(c.limit_value(point, params, N)) * c.factor
    relation = "below" if c.sense == ">=" else "above"
    return (
        f"requirement infeasible: {c.name} is {value:.4g} {c.unit}, {abs(value - limit):.3g} {c.unit} {relation} "
        f"its limit {limit:.4g} {c.unit} {where}"
    )


def choose_count(accepted: list[DesignRow], tolerance: float) -> DesignRow:
    """The best design among the accepted rows, one per piston count: odd counts first, then the fewest pistons
    within ``tolerance`` of the best objective.

    Parameters
    ----------
    accepted : list of DesignRow
        At least one row; ``count`` is the piston count, ``objective`` the value minimised.
    tolerance : float
        Relative objective difference below which two counts are taken as equal [-] (``[design]
        piston_count_tolerance``, 10 %: the rms scatter of the mass model against the catalogue series,
        :class:`vdesign.pumps.piston_block.PistonConstruction`).

    Returns
    -------
    DesignRow

    Notes
    -----
    The ripple rule: an odd count of pistons ripples about a quarter as much as its even neighbours
    (:func:`vdesign.pumps.piston_block.kinematic_ripple`; Ivantysyn and Ivantysynova, *Hydrostatic Pumps and
    Motors*, 2001, ch. 3; Manring, *Hydraulic Control Systems*, 2005, ch. 4), which is why swashplate pumps are
    built with 7, 9 or 11: even counts are taken only when no odd one is accepted. Among those, the mass (and
    envelope) falls slowly with the count while each piston adds a slipper, a bore, its friction and drag: a
    count whose objective is within ``tolerance`` of the best, a difference the model does not resolve, wins
    when it has fewer pistons.

    Examples
    --------
    >>> from types import SimpleNamespace as Row
    >>> rows = [Row(count=n, objective=f) for n, f in ((7, 2.9), (8, 2.7), (9, 2.56), (11, 2.44))]
    >>> choose_count(rows, 0.1).count, choose_count(rows, 0.0).count
    (9, 11)
    """
    odd = [r for r in accepted if r.count % 2 == 1]
    pool = odd or accepted
    best = min(r.objective for r in pool)
    scale = abs(best) if best != 0.0 else 1.0
    near = [r for r in pool if r.objective - best <= tolerance * scale]
    return min(near, key=lambda r: (r.count, r.objective))


class PistonCountSolver:
    """The piston pump's NLP at one piston count (:class:`vdesign.sizing.solve.CountSolver`): the run's one
    solver (``N`` and the objective scale are parameters) with this count's parameter values."""

    #: The decision variables in the optimizer's order (:data:`PISTON_VARIABLES`).
    names: tuple[str, ...] = tuple(name for name, _, _ in PISTON_VARIABLES)

    def __init__(
        self,
        nlp: _NLP,
        objective: Objective,
        req: Requirements,
        pq: PistonRequirements,
        N: int,
        p0: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        tol: float,
    ) -> None:
        self.nlp, self.objective, self.req, self.pq, self.N = nlp, objective, req, pq, N
        self.lo, self.hi, self.tol = lo, hi, tol
        self.constraints = nlp.constraints
        self.backoff: dict[str, float] = {}
        self.params = Params.of(req)
        # objective scale: its value at the box centre (numbers), so IPOPT sees f of order one
        self.f_ref = abs(float(objective.fn(PistonPoint.from_scaled(0.5 * (lo + hi)), self.params, N))) or 1.0
        self.pv = np.concatenate([p0, [float(N), self.f_ref]])

    def solve(self, z0: np.ndarray) -> dict[str, Any]:
        """One IPOPT run from ``z0`` (optimizer units), as :meth:`vdesign.sizing.vane.VaneCountSolver.solve`."""
        t0 = time.perf_counter()
        sol = self.nlp.solver(x0=np.clip(z0, self.lo, self.hi), p=self.pv, lbx=self.lo, ubx=self.hi, lbg=-np.inf,
                              ubg=-BACKOFF)  # fmt: skip
        elapsed = time.perf_counter() - t0
        return _ipopt_outcome(sol, self.nlp.solver.stats(), elapsed)

    def accept(self, z: np.ndarray) -> tuple[bool, dict[str, float], dict[str, float], dict[str, float]]:
        """The numpy re-check: every constraint on floats, inside the bounds, within ``[design] tolerance``."""
        tol, lo, hi = self.tol, self.lo, self.hi
        span = hi - lo
        inside = bool(np.all(z >= lo - tol * (1.0 + span)) and np.all(z <= hi + tol * (1.0 + span)))
        trial: Any = PistonPoint.from_scaled(z)
        values, limits, margins = evaluate_point(self.constraints, trial, self.params, self.N)
        return inside and all(m >= -tol for m in margins.values()), values, limits, margins

    def point(self, z: np.ndarray) -> PistonPoint:
        """The piston pump of the optimizer's vector ``z``."""
        return PistonPoint.from_scaled(z)

    def metrics(self, point: PistonPoint) -> tuple[float, float, float]:
        """Mass [kg], envelope [m^3] and input energy [J] of ``point`` (:func:`piston_objective`'s functions)."""
        req, pq, params, N = self.req, self.pq, self.params, self.N
        mass, envelope, energy = (float(piston_objective(k, req, pq).fn(point, params, N))
                                  for k in ("mass", "envelope", "input_energy"))  # fmt: skip
        return mass, envelope, energy

    def sensitivities(self, run: dict[str, Any], margins: dict[str, float]) -> tuple[Sensitivity, ...]:
        """Constraint, parameter (:data:`_PISTON_PARAMETERS`) and bound sensitivities in display units."""
        point = PistonPoint.from_scaled(run["z"])
        return _sensitivities(self.nlp, self.objective, run, margins, point, self.params, self.N, self.f_ref, self.pv,
                              self.lo, self.hi)  # fmt: skip


class PistonDesign:
    """The swashplate piston pump for the design loop (:class:`vdesign.sizing.solve.PumpDesign`).

    Parameters
    ----------
    study : Study
        A validated study with ``[design] pump = "piston"`` (or ``[pump] type = "piston"``).

    Raises
    ------
    InfeasibleRequirement
        For a constraint no geometry and no count changes (:func:`_fixed_violation`).
    vdesign.study.StudyError
        For a study key a piston design cannot use (a stator travel or rate limit).
    """

    pump = "piston"
    #: Every piston point runs its own starts (no :class:`vdesign.sizing.solve.NeighbourStarts`).
    neighbours = False

    def __init__(self, study: Study) -> None:
        from vdesign.schema import DesignSection

        req = requirements_from_study(study)
        _check_supported(req, study)
        pq = piston_requirements(study)
        design = study.design if study.design is not None else DesignSection()
        self.req, self.pq, self.design = req, pq, design
        self.constraints = piston_registry(req, pq)
        self.objective = piston_objective(design.objective, req, pq)
        self.lo, self.hi = lo, hi = _bounds(req, design)
        self.params = params = Params.of(req)
        self.counts = counts = range(design.piston_counts[0], design.piston_counts[1] + 1)
        fixed = _fixed_violation(self.constraints, lo, hi, params, counts, design.tolerance)
        if fixed is not None:
            point = PistonPoint.from_scaled(0.5 * (lo + hi))
            raise InfeasibleRequirement(_describe(fixed, point, params, counts[0], "for any geometry"))
        self.p0 = np.array(req.parameter_values())

    def build(self) -> list[PistonCountSolver]:
        """The one NLP of every piston count, and a solver per count."""
        self.nlp = _build(self.constraints, self.objective)
        return [PistonCountSolver(self.nlp, self.objective, self.req, self.pq, N, self.p0, self.lo, self.hi,
                                  self.design.tolerance) for N in self.counts]  # fmt: skip

    def stops(self, solver: PistonCountSolver) -> bool:
        """Never: a constraint no geometry changes is found before the build (:func:`_fixed_violation`)."""
        return False

    def cold_start(self, N: int) -> np.ndarray | None:
        """The first box start (the centre of the box) of every count."""
        return _starts(self.lo, self.hi, 1)[0][1]

    def starts(self, solver: PistonCountSolver, warm_start: np.ndarray | None) -> list[tuple[str, np.ndarray]]:
        """The box starts of every count (:func:`_starts`), ``warm_start`` (optimizer units) first when given."""
        starts = _starts(self.lo, self.hi, self.design.starts)
        if warm_start is not None:
            starts.insert(0, ("warm", np.asarray(warm_start, dtype=float)))
        return starts

    def infeasible(self, solvers: list[PistonCountSolver], starts: dict[int, list[tuple[str, np.ndarray]]]) -> str:
        """The most violated constraint at the least-violating geometry over all counts (phase 1 from the centre)."""
        return _infeasible(self.nlp, self.params, self.p0, self.lo, self.hi, self.counts, self.objective)

    def choose(self, accepted: list[DesignRow]) -> DesignRow:
        """:func:`choose_count` within ``[design] piston_count_tolerance``."""
        return choose_count(accepted, self.design.piston_count_tolerance)

    def result(
        self,
        rows: tuple[DesignRow, ...],
        best: DesignRow,
        solvers: list[PistonCountSolver],
        times: tuple[float, ...],
        build_time: float,
        wall_time: float,
    ) -> PistonDesignResult:
        """The :class:`PistonDesignResult` of the enumeration."""
        return PistonDesignResult(
            rows=rows,
            best=best,
            objective=self.objective,
            requirements=self.req,
            constraints=self.constraints,
            solve_times=times,
            build_time=build_time,
            wall_time=wall_time,
            piston=self.pq,
        )


#: The requirement parameters a piston design is sensitive to (the vane pump's clearances are not its films).
_PISTON_PARAMETERS = ("max_pressure", "bandwidth", "frequency", "amplitude")


def _sensitivities(
    nlp: _NLP,
    obj: Objective,
    run: dict[str, Any],
    margins: dict[str, float],
    point: PistonPoint,
    params: Params,
    N: int,
    f_ref: float,
    pv: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> tuple[Sensitivity, ...]:
    out = []
    for c, lam in zip(nlp.constraints, run["lam_g"], strict=True):
        if abs(lam) < 1e-9:
            continue
        limit = float(c.limit_value(point, params, N))
        sign = 1.0 if c.sense == ">=" else -1.0
        value = sign * lam * f_ref / limit * obj.factor / c.factor
        out.append(Sensitivity(f"constraint {c.name}", float(value), f"{obj.unit}/{c.unit}", "constraint"))
    grad = np.asarray(nlp.dL_dp(run["z"], pv, run["lam_g"])).ravel()
    for (name, unit, factor), dval in zip(PARAMETERS, grad, strict=True):
        if name in _PISTON_PARAMETERS:
            out.append(Sensitivity(name, float(dval * f_ref * obj.factor / factor), f"{obj.unit}/{unit}", "parameter"))
    span = hi - lo
    units = ("mm", "mm", "deg", "mm", "100 rpm")
    for i, ((name, _, _), lam) in enumerate(zip(PISTON_VARIABLES, run["lam_x"], strict=True)):
        if abs(lam) < 1e-9 or span[i] <= 0.0:
            continue
        side = "upper" if lam > 0 else "lower"
        out.append(Sensitivity(f"bound {name} {side}", float(-lam * f_ref * obj.factor), f"{obj.unit}/{units[i]}",
                               "bound"))  # fmt: skip
    return tuple(out)


def _infeasible(nlp: _NLP, params: Params, p0: np.ndarray, lo: np.ndarray, hi: np.ndarray, counts: range,
                objective: Objective) -> str:  # fmt: skip
    """One line naming the most violated constraint at the least-violating geometry over all counts."""
    best: tuple[float, int, np.ndarray] | None = None
    z0 = 0.5 * (lo + hi)
    for N in counts:
        pv = np.concatenate([p0, [float(N), 1.0]])
        s0 = max(float(c.normalized(PistonPoint.from_scaled(z0), params, N)) for c in nlp.constraints)
        sol = nlp.phase1(x0=np.append(z0, s0), p=pv, lbx=np.append(lo, -10.0), ubx=np.append(hi, np.inf), lbg=-np.inf,
                         ubg=0.0)  # fmt: skip
        x = np.asarray(sol["x"]).ravel()
        if best is None or x[-1] < best[0]:
            best = (float(x[-1]), N, np.clip(x[:-1], lo, hi))
    assert best is not None
    _, N, z = best
    point = PistonPoint.from_scaled(z)
    worst = max(nlp.constraints, key=lambda c: float(c.normalized(point, params, N)))
    return _describe(worst, point, params, N, f"at the least-violating geometry (N = {N})")


def piston_result(study: Study, row: DesignRow, objective: str) -> PistonDesignResult:
    """A one-row :class:`PistonDesignResult` of the study's own piston pump (``row`` holds its point), for the
    closed-loop verification of a given pump (:func:`vdesign.sizing.verify.run_verification`)."""
    req = requirements_from_study(study)
    pq = piston_requirements(study)
    return PistonDesignResult((row,), row, piston_objective(objective, req, pq), req, piston_registry(req, pq), (),
                              0.0, 0.0, piston=pq)  # fmt: skip


def piston_point_from_study(study: Study, req: Requirements) -> PistonPoint:
    """The study's ``[pump]`` piston geometry, speed and the requirement's bore as a :class:`PistonPoint`."""
    pump = study.pump
    lo, hi = req.bore_bounds
    given = study.cylinder.bore
    bore = given if given is not None and lo <= given <= hi else lo
    d, R, a = (pump.need(k, "vdesign check") for k in ("piston_diameter", "pitch_radius", "max_angle"))
    return PistonPoint(d, R, a, bore, req.speed)
