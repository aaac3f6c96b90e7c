"""What the actuator must do, resolved from a study into SI numbers the design problem uses.

``[requirements]`` states the duty (cylinder, load, sine amplitude and frequency, shaft speed, pressure) and
the limits a pump must respect; keys it leaves out fall back to the study's other sections, so a study that
already describes a rig only needs the limits. :func:`requirements_from_study` does the fall-back once and
returns a frozen :class:`Requirements`.

Defaults of ``[requirements]`` (each an assumption a user should revisit, see ``templates/design.toml``):
``max_pressure`` 10 bar, ``min_volumetric_efficiency`` 80 %, ``natural_frequency_ratio`` 3 (the hydraulic
natural frequency at least three times the duty frequency), ``stator_force_limit`` 150 N,
``stator_moving_mass`` 50 g besides the ring (lead-screw nut and carriage), ``stator_friction`` 0.15 (as
:func:`vdesign.pumps.vane.stator_actuator_force`), ``min_rotor_gap`` 50 um at full offset, ``shaft_radius``
6 mm and ``slot_depth_ratio`` 0.5 and ``max_slot_fraction`` 0.5 (as :class:`vdesign.pumps.vane.VaneGeometry`),
``min_hub_wall`` 1 mm between shaft and slot bottoms, ``port_volume`` 0.5 cm^3 per side, ``vane_stress_limit``
90 MPa (hardened tool steel yield about 360 MPa over a safety factor of 4), ``ring_stress_limit`` 8 MPa
(isostatic carbon-graphite tensile strength 30-40 MPa over 4), ``ripple_limit`` 40 %, ``tip_speed_limit``
10 m/s, ``flow_margin`` 20 %.

The duty's envelope: a sine duty's load pressure and the circuit's charge hold at :data:`ENVELOPE` of its frequency
(at its amplitude) as well as at it, so a spring the duty's inertia partly cancels cannot cavitate the circuit when
the actuator runs slower. ``[[requirements.case]]`` states operating cases besides the duty (:class:`Case`:
``sine``, ``stall``, ``no-load-velocity``, ``bandwidth``); each adds the duty's constraints at its own operating
point, named ``<constraint>[<case>]`` (:func:`vdesign.sizing.constraints.case_constraints`), and the charge is the
largest any point needs (:func:`vdesign.sizing.constraints.required_charge_at`).

Examples
--------
>>> from vdesign.study import parse_study
>>> rig = {"fluid": {"preset": "water"}, "cylinder": {"bore": "19.05 mm", "stroke": "101.6 mm"},
...        "load": {"mass": "10 kg", "viscous": "400 N*s/m"}, "pump": {"speed": "1750 rpm"},
...        "stator": {"bandwidth": "7 Hz"}}  # the thesis rig: Table I speed, Table II load, chapter II
>>> duty = {"amplitude": "5 mm", "frequency": "5 Hz", "max_pressure": "10 bar", "stator_force_limit": "150 N",
...         "stator_moving_mass": "50 g", "shaft_radius": "6 mm"}  # as studies/prototype_design.toml
>>> req = requirements_from_study(parse_study(rig | {"requirements": duty}))
>>> round(req.peak_demand(req.bore_bounds[0]) * 60e3, 3)  # L/min, 19.05 mm bore at 5 mm, 5 Hz
2.686
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign import glossary
from vdesign.errors import VdesignError
from vdesign.hydraulics.circuit import CircuitSpec
from vdesign.pumps.losses import Clearances, LossParameters
from vdesign.pumps.vane import Construction

if TYPE_CHECKING:
    from vdesign.study import Study

__all__ = [
    "Requirements",
    "Case",
    "CaseParams",
    "ENVELOPE",
    "requirements_from_study",
    "design_pump",
    "piston_area",
    "cylinder_areas",
    "PARAMETERS",
]

#: Requirement parameters the design problem keeps symbolic, so the optimum's sensitivity to each is exact:
#: (field of :class:`Requirements`, display unit, factor SI -> display unit).
PARAMETERS: tuple[tuple[str, str, float], ...] = tuple(
    (name, unit, glossary.factor(unit))
    for name, unit in (
        ("max_pressure", "bar"),
        ("bandwidth", "Hz"),
        ("frequency", "Hz"),
        ("amplitude", "mm"),
        ("axial_clearance", "um"),
        ("tip_clearance", "um"),
        ("side_clearance", "um"),
    )
)


def piston_area(bore: Any, rod: Any) -> Any:
    """Effective piston area of a double-rod cylinder, ``pi/4 (D^2 - d^2)`` [m^2].

    Parameters
    ----------
    bore : array_like
        Bore ``D`` [m]; a number or a CasADi symbol.
    rod : float
        Rod diameter ``d`` [m].

    Returns
    -------
    a : array_like
        Annulus area [m^2].

    Notes
    -----
    The area rule of :meth:`vdesign.hydraulics.cylinder.Cylinder.from_geometry` (double rod), written with
    operators only so that it also takes a symbolic bore.

    Examples
    --------
    >>> round(piston_area(0.01905, 0.0) * 1e6, 1)  # mm^2, the thesis 0.75 in bore
    285.0
    """
    return math.pi / 4.0 * (bore**2 - rod**2)


def cylinder_areas(bore: Any, rod: Any, single_rod: bool) -> tuple[Any, Any]:
    """Cap-side (A) and rod-side (B) piston areas ``(a_a, a_b)`` [m^2], numbers or CasADi symbols.

    Parameters
    ----------
    bore, rod : array_like
        Bore ``D`` and rod ``d`` [m].
    single_rod : bool
        Rod on side B only (``a_a = pi D^2/4``, ``a_b = pi (D^2 - d^2)/4``), else both sides annuli.

    Notes
    -----
    The area rule of :meth:`vdesign.hydraulics.cylinder.Cylinder.from_geometry`, with operators only.

    Examples
    --------
    >>> a_a, a_b = cylinder_areas(0.04, 0.025, single_rod=True)
    >>> round(a_a * 1e6, 1), round(a_b * 1e6, 1), round(a_a / a_b, 4)  # mm^2; 40/25 mm: ratio 1.6410
    (1256.6, 765.8, 1.641)
    """
    annulus = piston_area(bore, rod)
    return (math.pi / 4.0 * bore**2 if single_rod else annulus), annulus


@dataclass(frozen=True)
class Requirements:
    """A design requirement in SI units (see the module docstring for the defaults).

    Attributes
    ----------
    bore_bounds : tuple of float
        Lowest and highest admissible bore [m]; equal when the bore is given.
    rod, stroke : float
        Rod diameter and stroke [m].
    dead_volume : float
        Hose and port volume on each side outside the pump [m^3].
    mass, viscous, coulomb, spring : float
        Load: moving mass [kg], viscous [N s/m], Coulomb [N], spring [N/m].
    amplitude, frequency : float
        Duty cycle ``a sin(2 pi f t)`` [m], [Hz].
    speed : float
        Shaft speed [rad/s].
    max_pressure : float
        Largest pressure difference the pump must hold [Pa].
    min_volumetric_efficiency : float
        Least net over ideal flow at ``max_pressure`` and full offset [-].
    bandwidth : float
        Closed-loop bandwidth the stator must follow at full offset [Hz].
    natural_frequency_ratio : float
        Least hydraulic natural frequency over the duty frequency [-].
    bulk_modulus : float
        Effective bulk modulus of the circuit [Pa].
    viscosity : float
        Fluid viscosity [Pa s].
    stator_force_limit, stator_bandwidth, stator_moving_mass, stator_friction : float
        Stator actuator: force [N], bandwidth [Hz], moving mass besides the ring [kg], guide friction [-]; the
        force and moving mass are NaN for a piston-pump study that does not state them (vane-only constraints).
    clearances : Clearances
        Running gaps [m].
    min_rotor_gap, shaft_radius, min_hub_wall : float
        [m].
    slot_depth_ratio, max_slot_fraction : float
        [-].
    port_volume : float
        Port and passage volume of the pump on each side [m^3].
    vane_stress_limit, ring_stress_limit : float
        [Pa].
    ripple_limit, flow_margin : float
        [-] (fractions).
    tip_speed_limit : float
        [m/s].
    construction : Construction
        Walls, plates and densities for the envelope and mass.
    losses : LossParameters
        Friction parameters of the loss model.
    stator_damping : float or None
        Damping ratio of the second-order stator actuator [-] (``[stator] damping``; prototype 0.8); None
        when the study neither models the stator as second-order nor states ``stator_bandwidth`` (the
        ``stator_flow`` constraint then takes the stator as ideal).
    stator_rate_limit : float or None
        Largest stator offset rate [m/s] (``[stator] rate_limit``); None for none.
    max_input_energy : float or None
        Largest shaft energy per duty cycle [J] (an epsilon constraint).
    single_rod : bool
        Rod on side B only: the cap side (A) carries the pushing load and takes the extending flow, the annulus
        (B) the pulling load and the retracting flow (:func:`cylinder_areas`).
    circuit : CircuitSpec
        The circuit (:mod:`vdesign.hydraulics.circuit`); its ``charge_pressure`` is None when the study leaves
        it to the design (a design output).
    vapour_pressure : float
        The fluid's vapour pressure [Pa].
    profile_pressure_peak, profile_pressure_rms : float
        Peak and rms load pressure of the ``[[load.profile]]`` forces along the duty (:func:`profile_load_pressure`)
        at the largest bore of the range [Pa]; 0 without profiles.
    profile_push, profile_pull : float
        With ``[[load.profile]]``: the peak pushing force (opposing +x, held by side A) and the peak pulling force
        (held by side B, as a positive number) of the whole load along the duty, ``max_t (+-)(m x'' + b x' + k
        (x - x_0) + F_0 + F_profile(t, x(t))) + F_c`` on ``x(t) = x_0 + a sin(2 pi f t)`` (:func:`duty_side_forces`)
        [N]; bore-independent. NaN without profiles (the design then uses the sine's closed form with ``F_0``).
    profile_force_range : tuple of float
        With ``[[load.profile]]``: the least and the largest signed force of the whole load along the duty, Coulomb
        friction left out (:func:`duty_force_extremes`) [N]; NaN without profiles.
    force : float
        The constant load force ``F_0``: ``[load] force`` plus the spring ``preload`` [N], positive opposing +x
        (:mod:`vdesign.hydraulics.load`; gravity on a lift that extends upwards is ``m g``).
    coulomb_velocity : float
        The smoothing velocity of Coulomb friction (``[load] coulomb_velocity``) [m/s].
    duty_periods : int
        Periods of the duty sine the drive and the cycle energy sample (:func:`duty_periods`): 1 unless a load
        profile varies over time.
    profiles : tuple of ForceProfile
        The ``[[load.profile]]`` tables.
    piston_area : float or None
        ``[cylinder] piston_area``: the cap-side area [m^2] in place of the bore's (the rod side is it less the rod
        area for a single rod, equal for a double rod), as the plant's cylinder.
    pump_constant, leakage_coefficient : float or None
        ``vdesign check`` of a study whose ``[pump]`` gives them (identified values): ``k_p`` [m^2/s] replaces the
        geometry's ideal flow per offset, ``L_f`` [m^3/(s Pa)] its gap leakage, as in the plant; None in a design
        (it sizes the geometry's own).
    stator_travel : float or None
        ``vdesign check`` of a study whose ``[stator] travel`` holds the offset below the pump's ``max_offset``: the
        offset the plant can reach [m] (the flow constraints take the smaller); None in a design.
    hold_force : float
        A force the load adds either way to the sine's peak force [N] (a stall case's holding force); 0 for a duty.
    offset : float
        The operating point's mean position from mid-stroke [m] (a case's ``offset`` or ``position``); 0 for a duty.
        A closed circuit's charge takes the loaded chamber at ``|offset| + amplitude`` from mid-stroke.
    envelope : tuple of float
        The duty's frequencies as fractions of ``frequency`` at which the load pressure and the charge must also
        hold (:data:`ENVELOPE`: a sine duty's default envelope reaches down to a quarter of its frequency).
    cases : tuple of Case
        The ``[[requirements.case]]`` operating cases (:class:`Case`); each adds its constraints to the registry
        (``load_pressure[stall]``) and the circuit's charge covers every one.
    root : Requirements or None
        In a case's requirement, the study's (whose duty and cases set the circuit's charge); None otherwise.
    """

    bore_bounds: tuple[float, float]
    rod: float
    stroke: float
    dead_volume: float
    mass: float
    viscous: float
    coulomb: float
    spring: float
    amplitude: float
    frequency: float
    speed: float
    max_pressure: float
    min_volumetric_efficiency: float
    bandwidth: float
    natural_frequency_ratio: float
    bulk_modulus: float
    viscosity: float
    stator_force_limit: float
    stator_bandwidth: float
    stator_moving_mass: float
    stator_friction: float
    clearances: Clearances
    min_rotor_gap: float
    shaft_radius: float
    min_hub_wall: float
    slot_depth_ratio: float
    max_slot_fraction: float
    port_volume: float
    vane_stress_limit: float
    ring_stress_limit: float
    ripple_limit: float
    tip_speed_limit: float
    flow_margin: float
    construction: Construction = field(default_factory=Construction)
    losses: LossParameters = field(default_factory=LossParameters)
    stator_damping: float | None = None
    stator_rate_limit: float | None = None
    max_input_energy: float | None = None
    single_rod: bool = False
    circuit: CircuitSpec = field(default_factory=CircuitSpec)
    vapour_pressure: float = 2339.0
    motors: tuple[Any, ...] = ()  # [design] motor = "catalogue": vdesign.sizing.motors.Motor rows some motor must fit
    profile_pressure_peak: float = 0.0
    profile_pressure_rms: float = 0.0
    profile_push: float = math.nan
    profile_pull: float = math.nan
    profile_force_range: tuple[float, float] = (math.nan, math.nan)
    force: float = 0.0
    coulomb_velocity: float = 1.0e-3
    profiles: tuple[Any, ...] = ()
    duty_periods: int = 1
    piston_area: float | None = None
    pump_constant: float | None = None
    leakage_coefficient: float | None = None
    stator_travel: float | None = None
    hold_force: float = 0.0
    offset: float = 0.0
    envelope: tuple[float, ...] = (1.0,)
    cases: tuple[Case, ...] = ()
    root: Requirements | None = field(default=None, compare=False, repr=False)

    def load(self) -> Any:
        """The load as a :class:`vdesign.hydraulics.load.Load` (numbers only; the sign convention there)."""
        from vdesign.hydraulics.load import Load

        return Load(
            mass=self.mass,
            viscous=self.viscous,
            coulomb=self.coulomb,
            coulomb_velocity=self.coulomb_velocity,
            spring=self.spring,
            force=self.force,
            profiles=self.profiles,
        )

    def areas(self, bore: Any) -> tuple[Any, Any]:
        """``(a_a, a_b)`` at ``bore`` [m^2] (:func:`cylinder_areas`; ``piston_area`` when given)."""
        if self.piston_area is not None:
            rod_area = math.pi / 4.0 * self.rod**2
            a_a = self.piston_area + 0.0 * bore
            return a_a, (a_a - rod_area if self.single_rod else a_a)
        return cylinder_areas(bore, self.rod, self.single_rod)

    @property
    def axial_clearance(self) -> float:
        """Axial (end-plate) gap [m]."""
        return self.clearances.axial

    @property
    def tip_clearance(self) -> float:
        """Vane-tip film [m]."""
        return self.clearances.tip

    @property
    def side_clearance(self) -> float:
        """Vane-side gap [m]."""
        return self.clearances.side

    def parameter_values(self) -> list[float]:
        """The values of :data:`PARAMETERS` in SI, in that order."""
        return [float(getattr(self, name)) for name, _, _ in PARAMETERS]

    def peak_demand(self, bore: float) -> float:
        """Peak flow of the duty sine into the cap side, ``a A_a 2 pi f`` [m^3/s], without margin."""
        return self.amplitude * self.areas(bore)[0] * 2.0 * math.pi * self.frequency


#: A sine duty's default envelope: the load pressure and the charge hold at these fractions of its frequency too (at
#: its amplitude), so that a spring the duty's inertia partly cancels cannot cavitate the circuit when it runs
#: slower (the efficiency map's :data:`vdesign.study.FREQUENCY_SPREAD`).
ENVELOPE: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0)

#: The frequency of a stall case's quasi-static formulas, as a fraction of the duty frequency (zero velocity in the
#: limit: inertia, compression and valve flow vanish, the spring, the constant and the holding force stay).
STALL_FREQUENCY = 1e-3

#: A stall case without a position holds over this fraction of the half stroke, where the loop holds the rod (at
#: the stroke's end the stop would).
STALL_REACH = 0.9

#: A stall case at a stated position: the amplitude of its quasi-static sine about it [m].
HOLD_SPAN = 1e-6

#: The constraints each case kind adds (those its pump's registry has), named ``<constraint>[<case>]``.
CASE_CHECKS: dict[str, tuple[str, ...]] = {
    "sine": ("net_flow", "stator_flow", "load_pressure", "natural_frequency", "peak_pressure", "net_flow_retract"),
    "stall": ("load_pressure", "peak_pressure"),
    "no-load-velocity": ("net_flow", "stator_flow", "load_pressure", "peak_pressure", "net_flow_retract"),
    "bandwidth": (
        "net_flow",
        "stator_flow",
        "load_pressure",
        "natural_frequency",
        "stator_bandwidth",
        "peak_pressure",
        "net_flow_retract",
    ),
    "dynamic-stiffness": ("load_pressure", "peak_pressure", "dynamic_stiffness"),
}


class CaseParams:
    """The requirement parameters of an operating point: ``base``'s (numbers or CasADi symbols) with some replaced,
    on top of those an operating point ``base`` already replaced.

    >>> from types import SimpleNamespace
    >>> p = CaseParams(SimpleNamespace(amplitude=1.0, frequency=2.0, max_pressure=3.0), frequency=0.5)
    >>> p.amplitude, p.frequency, p.max_pressure, CaseParams(p, amplitude=4.0).frequency
    (1.0, 0.5, 3.0, 0.5)
    """

    def __init__(self, base: Any, **values: Any) -> None:
        self.base: Any = base.base if isinstance(base, CaseParams) else base
        self._values: dict[str, Any] = (base._values if isinstance(base, CaseParams) else {}) | values

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_") or name == "base":
            raise AttributeError(name)
        return self._values[name] if name in self._values else getattr(self.base, name)


def base_params(p: Any) -> Any:
    """The study's requirement parameters behind an operating point's (``p`` itself when it is them)."""
    return p.base if isinstance(p, CaseParams) else p


def at_frequency(p: Any, factor: float) -> Any:
    """``p`` with its frequency times ``factor`` (``p`` itself at 1)."""
    return p if factor == 1.0 else CaseParams(p, frequency=factor * p.frequency)


@dataclass(frozen=True)
class Case:
    """One ``[[requirements.case]]`` in SI: the motion its constraints and its verification take, its load.

    Each kind is the duty's formulas on a sine ``offset + amplitude sin(2 pi frequency t)`` on the case's load
    (``req``): ``sine`` as written (its constant ``force`` and the spring at its ``offset`` added to the load's
    constant force); ``stall`` the holding force either way (``hold_force``) at zero velocity, the sine's formulas
    at :data:`STALL_FREQUENCY` of the duty's frequency over :data:`STALL_REACH` of the half stroke (or
    :data:`HOLD_SPAN` about its ``position``); ``no-load-velocity`` the velocity ``v`` on the load without its
    spring, constant force and profiles (mass and friction stay), a sine of amplitude a quarter of the stroke at ``v
    / (2 pi a)``, whose peak flow is ``A v``; ``dynamic-stiffness`` the disturbance force either way
    (``hold_force``) at its frequency on a held position, and the fluid columns' stiffness (with the load's spring)
    at least ``stiffness`` (:func:`vdesign.sizing.constraints.case_constraint_set`); ``bandwidth`` its small
    amplitude at the bandwidth frequency, the stator at least as fast and the natural frequency the ratio above it.
    ``checks`` are the constraints it adds (:data:`CASE_CHECKS`).
    """

    name: str
    kind: str
    req: Requirements
    amplitude: float
    frequency: float
    offset: float = 0.0
    force: float = 0.0
    velocity: float = math.nan
    bandwidth: float = math.nan
    phase_at: float | None = None
    phase_lag: float | None = None
    stiffness: float = math.nan

    @property
    def checks(self) -> tuple[str, ...]:
        """The constraints the case adds, by their name in the pump's registry."""
        return CASE_CHECKS[self.kind]

    def params(self, p: Any) -> Any:
        """The case's operating point from the study's parameters ``p``: its amplitude and frequency (and, for a
        bandwidth case, its bandwidth), the rest (pressure, clearances) ``p``'s."""
        values: dict[str, Any] = {"amplitude": self.amplitude, "frequency": self.frequency}
        if self.kind == "bandwidth":
            values["bandwidth"] = self.bandwidth
        return CaseParams(base_params(p), **values)


def _cases(study: Study, base: Requirements) -> tuple[Case, ...]:
    """The study's ``[[requirements.case]]`` tables as :class:`Case` on the requirement ``base`` (the duty's)."""
    from dataclasses import replace

    from vdesign.study import StudyError

    rq = study.requirements
    out: list[Case] = []
    half = base.stroke / 2.0
    tables: list[Any] = list(rq.case) if rq is not None else []  # each kind's keys are checked by the study
    for i, c in enumerate(tables):
        key = f"requirements.case[{i}] ({c.name})"
        plain: dict[str, Any] = {"cases": (), "envelope": (1.0,)}
        if c.kind == "sine":
            offset = float(c.offset or 0.0)
            if c.amplitude + abs(offset) >= half:
                raise StudyError(
                    f"{key}: the case reaches {(c.amplitude + abs(offset)) * 1e3:g} mm, not inside the "
                    f"{half * 1e3:g} mm half stroke"
                )
            check_sampling_case(study, c.frequency, key)
            force = base.force + float(c.force or 0.0) + base.spring * offset
            req = replace(base, amplitude=c.amplitude, frequency=c.frequency, force=force, offset=offset, cases=())
            if base.profiles:
                raise StudyError(f"{key}: a sine case on a load with [[load.profile]] is not supported")
            out.append(Case(c.name, c.kind, req, c.amplitude, c.frequency, offset, float(c.force or 0.0)))
        elif c.kind == "stall":
            if c.position is not None and abs(c.position) + HOLD_SPAN >= half:
                raise StudyError(
                    f"{key}: position {c.position * 1e3:g} mm is not inside the {half * 1e3:g} mm half stroke"
                )
            offset = 0.0 if c.position is None else float(c.position)
            amplitude = STALL_REACH * half if c.position is None else HOLD_SPAN
            frequency = STALL_FREQUENCY * base.frequency
            req = replace(
                base, amplitude=amplitude, frequency=frequency, force=base.force + base.spring * offset,
                hold_force=float(c.force), offset=offset, **plain,
            )  # fmt: skip
            out.append(Case(c.name, c.kind, req, amplitude, frequency, offset, float(c.force)))
        elif c.kind == "no-load-velocity":
            amplitude = base.stroke / 4.0
            frequency = float(c.velocity) / (2.0 * math.pi * amplitude)
            check_sampling_case(study, frequency, key)
            req = replace(
                base, amplitude=amplitude, frequency=frequency, spring=0.0, force=0.0, profiles=(),
                profile_pressure_peak=0.0, profile_pressure_rms=0.0, profile_push=math.nan, profile_pull=math.nan,
                profile_force_range=(math.nan, math.nan), **plain,
            )  # fmt: skip
            out.append(Case(c.name, c.kind, req, amplitude, frequency, velocity=float(c.velocity)))
        elif c.kind == "dynamic-stiffness":
            offset = 0.0 if c.position is None else float(c.position)
            if abs(offset) + HOLD_SPAN >= half:
                raise StudyError(f"{key}: position {offset * 1e3:g} mm is not inside the {half * 1e3:g} mm half stroke")
            check_sampling_case(study, float(c.frequency), key)
            req = replace(
                base, amplitude=HOLD_SPAN, frequency=float(c.frequency), force=base.force + base.spring * offset,
                hold_force=float(c.force), offset=offset, **plain,
            )  # fmt: skip
            out.append(Case(c.name, c.kind, req, HOLD_SPAN, float(c.frequency), offset, float(c.force),
                            stiffness=float(c.stiffness)))  # fmt: skip
        else:  # bandwidth
            if c.amplitude >= half:
                raise StudyError(
                    f"{key}: amplitude {c.amplitude * 1e3:g} mm is not inside the {half * 1e3:g} mm half stroke"
                )
            check_sampling_case(study, max(c.bandwidth, c.phase_at or 0.0), key)
            req = replace(base, amplitude=c.amplitude, frequency=c.bandwidth, **plain)
            if base.profiles:
                raise StudyError(f"{key}: a bandwidth case on a load with [[load.profile]] is not supported")
            out.append(
                Case(c.name, c.kind, req, c.amplitude, c.bandwidth, bandwidth=float(c.bandwidth),
                     phase_at=c.phase_at, phase_lag=c.phase_lag)
            )  # fmt: skip
    return tuple(out)


def check_sampling_case(study: Study, frequency: float, key: str) -> None:
    """A case's frequency the control rate samples (:func:`vdesign.assemble.check_sampling`), named by ``key``."""
    from vdesign.assemble import check_sampling

    check_sampling(frequency, study.simulation.control_rate, key)


def _first(*values: Any) -> Any:
    for value in values:
        if value is not None:
            return value
    return None


def _one(key: str, value: Any, section: Any, other: str) -> Any:
    """``[requirements] key`` or its fall-back ``other`` (a dotted key) where the fall-back is read by no other
    command (``[stator] force_limit`` and ``mass`` exist only for the requirement): one quantity under two keys, so
    two different values are refused (a StudyError naming both); the fall-back counts only when the study wrote it.
    Elsewhere ``[requirements]`` states the actuator to design for and replaces the study's rig (bore, load, speed,
    clearances, modulus, stator bandwidth), which the verification then runs."""
    from vdesign.study import StudyError

    name, field_name = other.split(".")
    written = section is not None and field_name in section.model_fields_set
    fallback = getattr(section, field_name) if section is not None else None
    if value is not None and written and fallback is not None:
        a, b = float(value), float(fallback)
        if abs(a - b) > 1e-9 * max(abs(a), abs(b)):
            raise StudyError(
                f"requirements.{key} ({a:g}) and {other} ({b:g}) give one quantity two values (SI): give one of them"
            )
    return value if value is not None else fallback


def _given(key: str, *values: Any) -> Any:
    """The first value that is not None, else a StudyError naming ``requirements.key`` and its fall-back."""
    from vdesign.schema import REQUIRED
    from vdesign.study import StudyError

    value = _first(*values)
    if value is None:
        why = REQUIRED.get(f"requirements.{key}") or _FALLBACK[key]
        raise StudyError(f"requirements.{key}: required by design and check ({why}); the study does not give it")
    return value


#: Where a requirement falls back to, for the message of a missing one.
_FALLBACK = {
    "bore": "the actuator's bore, or [cylinder] bore, or requirements.bore_range",
    "stroke": "the actuator's stroke, or [cylinder] stroke",
    "mass": "the moving mass, or [load] mass",
    "amplitude": "the duty's amplitude, or [trajectory] amplitude",
    "frequency": "the duty's frequency, or [trajectory] frequency",
}


def requirements_from_study(study: Study) -> Requirements:
    """Resolve ``[requirements]`` (and its fall-backs to the other sections) into :class:`Requirements`.

    Parameters
    ----------
    study : Study
        A validated study; ``[requirements]`` may be absent, in which case every value falls back.

    Returns
    -------
    Requirements
        SI numbers.

    Raises
    ------
    ValueError
        When the duty or the cylinder is not physical (bandwidth below the duty frequency, rod not smaller
        than the bore, a duty beyond the half stroke, a duty the control rate cannot sample); a
        :class:`vdesign.study.StudyError` naming the key the user wrote where one is to blame.
    """
    from vdesign.assemble import check_sampling
    from vdesign.schema import RequirementsSection
    from vdesign.study import StudyError

    rq = study.requirements if study.requirements is not None else RequirementsSection()
    cyl, load, pump, stator, traj, fl = (
        study.cylinder,
        study.load,
        study.pump,
        study.stator,
        study.trajectory,
        study.fluid,
    )
    if rq.bore_range is not None:
        bore_bounds = (float(rq.bore_range[0]), float(rq.bore_range[1]))
    else:
        bore = float(_given("bore", rq.bore, cyl.bore))
        bore_bounds = (bore, bore)
    rod = float(_first(rq.rod, cyl.rod))
    if rod >= bore_bounds[0]:
        # name the keys the user wrote: a rod or bore in [requirements] overrides the [cylinder] one
        rod_key = "requirements.rod" if rq.rod is not None else "cylinder.rod"
        bore_key = (
            "requirements.bore_range"
            if rq.bore_range is not None
            else ("requirements.bore" if rq.bore is not None else "cylinder.bore")
        )
        raise StudyError(
            f"{rod_key}: the rod ({rod * 1e3:g} mm) must be smaller than the bore ({bore_key}, "
            f"{bore_bounds[0] * 1e3:g} mm)"
        )
    stroke = float(_given("stroke", rq.stroke, cyl.stroke))
    # the duty a sin(2 pi f t) about the trajectory's offset must stay inside the stroke (a requirement no pump
    # can meet otherwise, found here before any optimisation; the verification runs the centred duty)
    amplitude = float(_given("amplitude", rq.amplitude, None if traj.amplitude is None else abs(traj.amplitude)))
    offset = 0.0 if rq.amplitude is not None else abs(float(traj.offset))
    if amplitude + offset >= stroke / 2.0:
        amp_key = "requirements.amplitude" if rq.amplitude is not None else "trajectory.amplitude"
        stroke_key = "requirements.stroke" if rq.stroke is not None else "cylinder.stroke"
        reach = f"{amplitude * 1e3:g} mm" + (f" about the {offset * 1e3:g} mm trajectory.offset" if offset else "")
        raise StudyError(
            f"{amp_key}: the duty reaches {reach}, not inside the {stroke / 2.0 * 1e3:g} mm half stroke "
            f"({stroke_key} {stroke * 1e3:g} mm): no pump can meet it"
        )
    if rq.dead_volume is not None:
        dead = float(rq.dead_volume)
    elif cyl.volume_a0 is not None and cyl.volume_b0 is not None:
        if cyl.piston_area is not None:
            area = cyl.piston_area
        else:
            area = 0.5 * sum(cylinder_areas(cyl.bore, cyl.rod, cyl.type == "single-rod"))
        dead = max(0.5 * (cyl.volume_a0 + cyl.volume_b0) - area * cyl.stroke / 2.0, 0.0)
    else:
        dead = 0.5 * (cyl.dead_volume_a + cyl.dead_volume_b)
    frequency = float(_given("frequency", rq.frequency, traj.frequency))
    # the design is verified in closed loop on this duty at the study's control rate: sample it, before any work
    check_sampling(
        frequency,
        study.simulation.control_rate,
        "requirements.frequency" if rq.frequency is not None else "trajectory.frequency",
    )
    bandwidth = float(_first(rq.bandwidth, frequency))
    # a bandwidth case asks the stator (its force and its speed) for its bandwidth too
    bandwidth = max([bandwidth] + [float(c.bandwidth or 0.0) for c in rq.case if c.kind == "bandwidth"])
    if bandwidth < frequency:
        raise VdesignError(f"requirements.bandwidth ({bandwidth:g} Hz) is below the duty frequency ({frequency:g} Hz)")
    from vdesign.actuator import build_fluid

    fluid = build_fluid(study)  # the one study -> liquid rule: preset, temperature, overrides
    vane = design_pump(study) == "vane"
    max_pressure = float(rq.need("max_pressure", "design and check"))
    given_bulk = _first(rq.bulk_modulus, fl.effective_bulk_modulus)
    if given_bulk is not None:
        bulk = float(given_bulk)
    else:  # the one rule of the actuator model: the modulus at the charge the lines rest at
        from vdesign.actuator import bulk_modulus

        bulk = bulk_modulus(study, dead + piston_area(bore_bounds[0], rod) * stroke / 2.0)
    base = Clearances()
    clearances = Clearances(
        axial=float(_first(rq.axial_clearance, pump.axial_clearance, base.axial)),
        tip=float(_first(rq.tip_clearance, pump.tip_clearance, base.tip)),
        side=float(_first(rq.side_clearance, pump.side_clearance, base.side)),
    )
    mass = float(_given("mass", rq.mass, load.mass))
    viscous, coulomb, spring = (
        float(_first(rq.viscous, load.viscous)),
        float(_first(rq.coulomb, load.coulomb)),
        float(_first(rq.spring, load.spring)),
    )
    from vdesign.actuator import load_profiles
    from vdesign.hydraulics.load import Load

    # the study's load (sign convention of vdesign.hydraulics.load) with the requirement's values; the preload is
    # a constant force like [load] force (the spring's force at x = 0)
    the_load = Load(
        mass=mass,
        viscous=viscous,
        coulomb=coulomb,
        coulomb_velocity=load.coulomb_velocity,
        spring=spring,
        force=float(load.force + load.preload),
        profiles=load_profiles(study),
    )
    profile_peak, profile_rms, profile_push, profile_pull, profile_range = _profile_pressures(
        study, bore_bounds[1], rod, amplitude, offset, frequency, max_pressure, the_load
    )
    force_limit = _one("stator_force_limit", rq.stator_force_limit, stator, "stator.force_limit")
    req = Requirements(
        bore_bounds=bore_bounds,
        rod=rod,
        stroke=stroke,
        dead_volume=dead,
        mass=mass,
        viscous=viscous,
        coulomb=coulomb,
        spring=spring,
        amplitude=amplitude,
        frequency=frequency,
        speed=float(_given("speed", rq.speed, pump.speed)),
        max_pressure=max_pressure,
        min_volumetric_efficiency=float(rq.min_volumetric_efficiency),
        bandwidth=bandwidth,
        natural_frequency_ratio=float(rq.natural_frequency_ratio),
        bulk_modulus=float(bulk),
        viscosity=float(fluid.viscosity),
        # the stator ring's force and moving mass are the vane pump's (its stator_force constraint); a piston
        # pump's swashplate actuator has no such constraint here, so they are not asked of a piston design
        stator_force_limit=float(_given("stator_force_limit", force_limit) if vane else _first(force_limit, math.nan)),
        stator_bandwidth=float(_given("stator_bandwidth", rq.stator_bandwidth, stator.bandwidth)),
        stator_moving_mass=float(
            _given("stator_moving_mass", _one("stator_moving_mass", rq.stator_moving_mass, stator, "stator.mass"))
            if vane
            else _first(_one("stator_moving_mass", rq.stator_moving_mass, stator, "stator.mass"), math.nan)
        ),
        stator_friction=float(rq.stator_friction),
        clearances=clearances,
        min_rotor_gap=float(rq.min_rotor_gap),
        shaft_radius=float(rq.need("shaft_radius", "design and check")),
        min_hub_wall=float(rq.min_hub_wall),
        slot_depth_ratio=float(rq.slot_depth_ratio),
        max_slot_fraction=float(rq.max_slot_fraction),
        port_volume=float(rq.port_volume),
        vane_stress_limit=float(rq.vane_stress_limit),
        ring_stress_limit=float(rq.ring_stress_limit),
        ripple_limit=float(rq.ripple_limit),
        tip_speed_limit=float(rq.tip_speed_limit),
        flow_margin=float(rq.flow_margin),
        stator_damping=(
            float(stator.damping) if stator.model == "second-order" or rq.stator_bandwidth is not None else None
        ),
        stator_rate_limit=None if stator.rate_limit is None else float(stator.rate_limit),
        max_input_energy=None if rq.max_input_energy is None else float(rq.max_input_energy),
        single_rod=cyl.type == "single-rod",
        piston_area=_piston_area(study, rq),
        circuit=_circuit_spec(study),
        vapour_pressure=float(fluid.vapour_pressure),
        motors=_catalogue(study),
        profile_pressure_peak=profile_peak,
        profile_pressure_rms=profile_rms,
        profile_push=profile_push,
        profile_pull=profile_pull,
        profile_force_range=profile_range,
        force=the_load.force,
        coulomb_velocity=the_load.coulomb_velocity,
        profiles=the_load.profiles,
        duty_periods=duty_periods(study, frequency, the_load.profiles),
        envelope=ENVELOPE,
    )
    if not rq.case:
        return req
    from dataclasses import replace

    return replace(req, cases=_cases(study, req))


def profile_load_pressure(profiles: tuple[Any, ...], areas: tuple[float, float], t: Any, x: Any) -> tuple[float, float]:
    """Peak and rms pressure [Pa] the load profiles need along a duty ``x(t)`` [m] at ``t`` [s].

    A profile force ``F`` (opposing +x, velocity-control paper eq 31) is held by side A when positive, ``F / a_a``, and
    by side B when negative, ``-F / a_b`` (:func:`vdesign.load_profile.profile_force`).

    >>> from vdesign.load_profile import ForceProfile
    >>> prof = ForceProfile("time", (0.0, 1.0), (0.0, 1000.0))
    >>> [round(v / 1e5, 3) for v in profile_load_pressure((prof,), (1e-3, 5e-4), np.array([0.0, 1.0]), 0.0)]
    [10.0, 7.071]
    """
    from vdesign.load_profile import profile_force

    t = np.asarray(t, dtype=float)
    force = sum((np.asarray(profile_force(p, t, x), dtype=float) + 0.0 * t for p in profiles), 0.0 * t)
    pressure = np.where(force >= 0.0, force / areas[0], -force / areas[1])
    return float(np.max(pressure, initial=0.0)), float(np.sqrt(np.mean(pressure**2))) if pressure.size else 0.0


def duty_side_forces(load: Any, t: Any, amplitude: float, offset: float, frequency: float) -> tuple[float, float]:
    """Peak pushing and pulling force [N] of the whole load along the duty ``x = x_0 + a sin(2 pi f t)`` at ``t`` [s].

    ``F(t)`` is :func:`vdesign.hydraulics.load.actuator_force` without its Coulomb term (positive: side A holds it);
    push ``= max(max_t F, 0) + F_c``, pull ``= max(max_t -F, 0) + F_c``. Coulomb friction ``F_c`` is added at its
    full value on both sides, as the sine's closed form :func:`vdesign.sizing.constraints.side_load_forces` does (it
    may act either way at a reversal), so with no profile force the push and the pull are that closed form (to the
    sampling of ``t``).

    Parameters
    ----------
    load : Load
        The load (:class:`vdesign.hydraulics.load.Load`), its profiles included.
    t : array
        Sample times [s].
    amplitude, offset, frequency : float
        ``a`` [m], ``x_0`` [m], ``f`` [Hz].

    Examples
    --------
    A 1 kg mass on a 1 mm, 10 Hz sine (closed form ``m a w^2 = 3.948 N``) with a 100 N push held throughout:

    >>> from vdesign.hydraulics.load import Load
    >>> from vdesign.load_profile import ForceProfile
    >>> t = np.linspace(0.0, 0.1, 4001)
    >>> load = Load(mass=1.0, profiles=(ForceProfile("time", (0.0,), (100.0,)),))
    >>> [round(f, 3) for f in duty_side_forces(load, t, 1e-3, 0.0, 10.0)]
    [103.948, 0.0]
    """
    low, high = duty_force_extremes(load, t, amplitude, offset, frequency)
    return max(high, 0.0) + load.coulomb, max(-low, 0.0) + load.coulomb


def duty_force_extremes(load: Any, t: Any, amplitude: float, offset: float, frequency: float) -> tuple[float, float]:
    """Least and largest signed force ``F(t)`` of the whole load along the duty, Coulomb friction left out [N].

    ``F(t)`` as in :func:`duty_side_forces` (positive opposing +x); the parameters are those of
    :func:`duty_side_forces`.

    >>> from vdesign.hydraulics.load import Load
    >>> t = np.linspace(0.0, 0.1, 4001)
    >>> [round(f, 3) for f in duty_force_extremes(Load(mass=1.0, force=100.0), t, 1e-3, 0.0, 10.0)]
    [96.052, 103.948]
    """
    from dataclasses import replace

    from vdesign.hydraulics.load import actuator_force, sine_motion

    t = np.asarray(t, dtype=float)
    x, v, a = sine_motion(amplitude, frequency, t, offset)
    force = np.asarray(actuator_force(replace(load, coulomb=0.0), x, v, a, t), dtype=float) + 0.0 * t
    return float(np.min(force)), float(np.max(force))


def duty_horizon(study: Study, frequency: float, profiles: tuple[Any, ...]) -> float:
    """Time over which the duty's load is taken [s]: the trajectory's duration, else the longer of one duty period
    and the time profiles' last point (a profile over time is not periodic with the sine)."""
    ends = [1.0 / frequency] + [max(p.points) for p in profiles if p.axis == "time"]
    return float(study.trajectory.duration if study.trajectory.duration is not None else max(ends))


def duty_periods(study: Study, frequency: float, profiles: tuple[Any, ...]) -> int:
    """Periods of the duty sine the drive and the cycle energy sample: one when the load repeats with the sine (no
    profile over time), else the :func:`duty_horizon` in whole periods, so that a time profile's step or pulse
    anywhere in the run is in the drive's peak and rms as it is in the load pressure."""
    if not any(p.axis == "time" for p in profiles):
        return 1
    return max(1, math.ceil(duty_horizon(study, frequency, profiles) * frequency - 1e-9))


def _profile_pressures(
    study: Study,
    bore: float,
    rod: float,
    amplitude: float,
    offset: float,
    frequency: float,
    max_pressure: float,
    load: Any,
) -> tuple[float, float, float, float, tuple[float, float]]:
    """``(profile_pressure_peak, profile_pressure_rms, profile_push, profile_pull, profile_force_range)``
    [Pa, Pa, N, N, N] along the duty
    ``offset + a sin(2 pi f t)`` over the trajectory's duration (else the longer of one duty period and the time
    profiles' span) at the control rate; a profile that alone needs ``max_pressure`` at the largest bore is refused.
    ``load`` is the requirement's :class:`vdesign.hydraulics.load.Load` (:func:`duty_side_forces`); without profiles
    ``(0, 0, nan, nan, (nan, nan))``."""
    from vdesign.study import StudyError

    profiles = load.profiles
    if not profiles:
        return 0.0, 0.0, math.nan, math.nan, (math.nan, math.nan)
    rate = study.simulation.control_rate
    horizon = duty_horizon(study, frequency, profiles)
    t = np.arange(max(2, int(round(horizon * rate)))) / rate
    x = offset + amplitude * np.sin(2.0 * math.pi * frequency * t)
    areas = cylinder_areas(bore, rod, study.cylinder.type == "single-rod")
    peak, rms = profile_load_pressure(profiles, (float(areas[0]), float(areas[1])), t, x)
    if peak >= max_pressure:
        raise StudyError(
            f"load.profile: the profiles alone need {peak * 1e-5:.4g} bar on the duty (at the largest bore, "
            f"{bore * 1e3:g} mm), not below requirements.max_pressure {max_pressure * 1e-5:.4g} bar: no pump can "
            "meet it"
        )
    push, pull = duty_side_forces(load, t, amplitude, offset, frequency)
    return peak, rms, push, pull, duty_force_extremes(load, t, amplitude, offset, frequency)


def design_pump(study: Study) -> str:
    """The pump ``vdesign design`` sizes and ``vdesign check`` checks: ``[design] pump``, else ``[pump] type``.

    Examples
    --------
    >>> from vdesign.study import parse_study
    >>> design_pump(parse_study({})), design_pump(parse_study({"design": {"pump": "piston"}}))
    ('vane', 'piston')
    """
    design = study.design
    if design is not None and design.pump is not None:
        return design.pump
    return study.pump.type


def _piston_area(study: Study, rq: Any) -> float | None:
    """``[cylinder] piston_area`` (None when not given); refused beside a ``bore_range`` (it fixes the area the
    range would size)."""
    from vdesign.study import StudyError

    area = study.cylinder.piston_area
    if area is not None and rq.bore_range is not None:
        raise StudyError("cylinder.piston_area fixes the piston area that requirements.bore_range sizes: give one")
    return None if area is None else float(area)


def _circuit_spec(study: Study) -> CircuitSpec:
    """The study's circuit, its charge pressure None unless the study states it (then a design output)."""
    from dataclasses import replace

    from vdesign.actuator import circuit_spec, known_charge

    spec = circuit_spec(study)  # also rejects a single-rod cylinder on a closed circuit
    return replace(spec, charge_pressure=known_charge(study))


def _catalogue(study: Study) -> tuple[Any, ...]:
    """The motor catalogue of ``[design] motor = "catalogue"`` (``[design] motors``, relative to the study)."""
    design = study.design
    if design is None or design.motor != "catalogue":
        return ()
    from pathlib import Path

    from vdesign.sizing.motors import load_motors

    if design.motors is None:
        return load_motors()
    path = Path(design.motors)
    if not path.is_absolute() and study.source:
        path = Path(study.source).parent / path
    return load_motors(path)
