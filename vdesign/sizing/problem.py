"""The vane-pump sizing problem: decision variables, one registry of named constraints, objectives.

Decision variables (per vane count ``N``, which is enumerated): stator bore radius ``R``, rotor radius ``r``,
vane width ``W``, depth ``L``, stator travel ``x_max`` and the cylinder bore ``D`` (fixed, i.e. equal bounds,
unless ``[requirements] bore_range`` is given). The optimizer works in millimetres; every constraint is one
named :class:`Constraint` whose physical value and limit come from the pump and loss models
(:mod:`vdesign.pumps.vane`, :mod:`vdesign.pumps.losses`) and is handed to IPOPT normalised as
``g/limit - 1 <= 0`` (or ``1 - g/limit <= 0``). The optimizer, the numpy re-check and ``vdesign check`` all
evaluate the same registry, on CasADi symbols or on floats.

The vane count ``N`` is a parameter of the NLP, not part of its structure: :mod:`vdesign.sizing.solve` builds
one solver per problem structure and re-solves it for every count and every sweep point. Every constraint's
``expr_fn(point, params, N)`` must therefore accept ``N`` as a CasADi symbol as well as an ``int``: write it with
operations smooth in ``N`` (``N * W``, ``2 pi / N``; the displacement, leakage, drag and mass formulas already
are). A quantity that needs the integer itself (the flow ripple picks which chambers deliver) takes a per-count
piece from :class:`Params` instead, computed from the integer ``N`` (:func:`ripple_grid`, passed as
``Params.ripple``). To add a constraint, append a :class:`Constraint` to the tuple :func:`constraint_registry`
returns; the optimizer, the numpy re-check and ``vdesign check`` then all see it.

A few physics expressions the pump modules do not hold yet are defined here, each usable on numbers and on
CasADi symbols: the stator ring mass, vane bending and ring hoop stress, the pump's internal volume, the
hydraulic natural frequency (the formula of :func:`vdesign.hydraulics.cylinder.hydraulic_natural_frequency`,
which uses ``math.sqrt`` and so takes numbers only), the flow ripple sampled on a fixed angle grid, and the
input energy over one duty cycle.

Examples
--------
>>> from vdesign.study import parse_study
>>> from vdesign.sizing.requirements import requirements_from_study
>>> rig = {"fluid": {"preset": "water"}, "cylinder": {"bore": "19.05 mm", "stroke": "101.6 mm"},
...        "load": {"mass": "10 kg", "viscous": "400 N*s/m"}, "pump": {"speed": "1750 rpm"},
...        "stator": {"bandwidth": "7 Hz"}}  # the thesis rig: Table I speed, Table II load, chapter II
>>> duty = {"amplitude": "5 mm", "frequency": "5 Hz", "max_pressure": "10 bar", "stator_force_limit": "150 N",
...         "stator_moving_mass": "50 g", "shaft_radius": "6 mm"}  # as studies/prototype_design.toml
>>> req = requirements_from_study(parse_study(rig | {"requirements": duty}))
>>> point = DesignPoint(0.017, 0.016, 0.0033, 0.016, 0.0007, 0.01905)
>>> c = {k.name: k for k in constraint_registry(req)}
>>> round(float(c["net_flow"].value(point, Params.of(req), 4)) * 60e3, 2)  # L/min at 10 bar
3.37
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign import glossary
from vdesign.hydraulics.cylinder import AMBIENT_PRESSURE
from vdesign.pumps.losses import (
    Clearances,
    leakage_paths,
    vane_tip_friction_torque,
    viscous_drag,
)
from vdesign.pumps.vane import (
    chamber_area_rate,
    flow,
    package_envelope,
    pump_mass,
    stator_actuator_force,
    tip_speed,
    vane_extension,
)
from vdesign.sizing.constraints import (
    Constraint,
    Expr,
    PumpTerms,
    case_constraints,
    charge_at,
    circuit_constraints,
    peak_load_force,
    required_charge_at,
    shared_constraints,
    side_volumes,
    stator_gain,
)
from vdesign.sizing.drive import DUTY_SAMPLES
from vdesign.sizing.requirements import PARAMETERS, Requirements
from vdesign.symbolic import math_for

if TYPE_CHECKING:  # pragma: no cover
    from vdesign.sizing.drive import DriveResult
    from vdesign.sizing.motors import Motor

TWO_PI = 2.0 * np.pi

__all__ = [
    "VARIABLES",
    "DesignPoint",
    "Params",
    "Constraint",
    "Objective",
    "constraint_registry",
    "objective_for",
    "OBJECTIVES",
    "stator_ring_mass",
    "vane_bending_stress",
    "ring_hoop_stress",
    "pump_internal_volume",
    "ripple_fraction",
    "cycle_input_energy",
    "duty_shaft_power",
    "stator_gain",
    "chamber_volume",
    "chamber_volumes",
    "peak_load_force",
    "required_charge",
    "charge_used",
    "RIPPLE_SAMPLES",
    "ripple_grid",
    "ripple_slots",
]

#: Decision variables in the optimizer's order: (name, CSV column, display unit).
VARIABLES: tuple[tuple[str, str], ...] = (
    ("stator_radius", "stator_radius_mm"),
    ("rotor_radius", "rotor_radius_mm"),
    ("vane_width", "vane_width_mm"),
    ("depth", "depth_mm"),
    ("max_offset", "max_offset_mm"),
    ("bore", "bore_mm"),
)


@dataclass(frozen=True)
class DesignPoint:
    """One candidate geometry in SI; fields are floats or CasADi symbols.

    Attributes
    ----------
    R, r, W, L, x_max, bore : float
        Stator bore radius, rotor radius, vane width, depth, stator travel, cylinder bore [m].
    """

    R: Any
    r: Any
    W: Any
    L: Any
    x_max: Any
    bore: Any

    @classmethod
    def from_mm(cls, z: Any) -> DesignPoint:
        """From the optimizer's vector in millimetres (numpy array or CasADi column)."""
        return cls(*(z[i] * 1e-3 for i in range(len(VARIABLES))))

    def to_mm(self) -> np.ndarray:
        """The optimizer's vector [mm] (numbers only)."""
        return np.array([self.R, self.r, self.W, self.L, self.x_max, self.bore], dtype=float) * 1e3


_PARAMETER_NAMES = tuple(name for name, _, _ in PARAMETERS)


@dataclass(frozen=True)
class Params:
    """The requirement values the problem keeps symbolic (see :data:`vdesign.sizing.requirements.PARAMETERS`).

    ``ripple`` is the per-count piece of a symbolic vane count: the lead angles and weights of
    :func:`ripple_grid` (numbers or CasADi parameters); None when ``N`` is an ``int``.
    """

    max_pressure: Any
    bandwidth: Any
    frequency: Any
    amplitude: Any
    axial_clearance: Any
    tip_clearance: Any
    side_clearance: Any
    ripple: tuple[Any, Any] | None = None

    @classmethod
    def of(cls, req: Requirements) -> Params:
        """The numeric values of ``req`` (``ripple`` None: the ripple grid follows from the integer ``N``)."""
        values: dict[str, Any] = dict(zip(_PARAMETER_NAMES, req.parameter_values(), strict=True))
        return cls(**values)

    @classmethod
    def from_vector(cls, p: Any, ripple: tuple[Any, Any] | None = None) -> Params:
        """From a vector ordered as :data:`PARAMETERS` (SI) and, for a symbolic ``N``, the ripple grid."""
        return cls(**{name: p[i] for i, name in enumerate(_PARAMETER_NAMES)}, ripple=ripple)

    @property
    def clearances(self) -> Clearances:
        """The gaps as a :class:`vdesign.pumps.losses.Clearances` (fields may be symbols)."""
        return Clearances(self.axial_clearance, self.tip_clearance, self.side_clearance)


# ---------------------------------------------------------------------------------------------- physics helpers
def stator_ring_mass(R: Any, L: Any, wall: float, density: float) -> Any:
    """Mass of the stator ring the actuator moves [kg].

    Parameters
    ----------
    R : array_like
        Stator bore radius [m].
    L : array_like
        Depth [m].
    wall : float
        Radial ring wall [m] (``Construction.stator_wall``).
    density : float
        Ring material [kg/m^3] (``Construction.graphite_density``).

    Returns
    -------
    m : array_like
        ``rho pi ((R + t)^2 - R^2) L`` [kg]; the ring term of :func:`vdesign.pumps.vane.pump_mass`.

    Examples
    --------
    >>> round(stator_ring_mass(0.017, 0.016, 0.005, 1800.0) * 1e3, 1)  # g, Table I ring
    17.6
    """
    return density * np.pi * ((R + wall) ** 2 - R**2) * L


def vane_bending_stress(dp: Any, extension: Any, W: Any) -> Any:
    """Root bending stress of a vane loaded by the pressure difference across it [Pa].

    Parameters
    ----------
    dp : array_like
        Pressure difference across the vane [Pa].
    extension : array_like
        Free length of the vane out of its slot [m].
    W : array_like
        Vane width (thickness) [m].

    Returns
    -------
    sigma : array_like
        ``3 dp e^2 / W^2`` [Pa].

    Notes
    -----
    Cantilever of length ``e`` under the uniform load ``dp L`` per unit length: root moment ``dp L e^2/2``,
    section modulus ``L W^2/6`` (Roark's Formulas for Stress and Strain, 7th ed., Table 8.1 case 2a).
    The slot supports the vane along its engaged length; valid for ``e`` well below the slot depth.

    Examples
    --------
    >>> round(vane_bending_stress(1e6, 0.0017, 0.0033) / 1e6, 3)  # MPa, Table I at 10 bar
    0.796
    """
    return 3.0 * dp * extension**2 / W**2


def ring_hoop_stress(dp: Any, R: Any, wall: float) -> Any:
    """Hoop stress of the stator ring under the discharge pressure [Pa].

    Parameters
    ----------
    dp : array_like
        Pressure on the bore [Pa].
    R : array_like
        Bore radius [m].
    wall : float
        Ring wall [m].

    Returns
    -------
    sigma : array_like
        ``dp R / t`` [Pa] (thin-walled ring, Roark Table 13.1 case 1a); conservative for half-bore loading.

    Examples
    --------
    >>> round(ring_hoop_stress(1e6, 0.017, 0.005) / 1e6, 2)
    3.4
    """
    return dp * R / wall


def pump_internal_volume(R: Any, r: Any, L: Any) -> Any:
    """Fluid volume between rotor and stator, shared by the two sides [m^3].

    Parameters
    ----------
    R, r, L : array_like
        Bore radius, rotor radius, depth [m].

    Returns
    -------
    V : array_like
        ``pi (R^2 - r^2) L`` [m^3]: the chambers (vanes and offset neglected: at ``x = 0`` the chamber areas of
        :func:`vdesign.pumps.vane.chamber_area_gross` sum to this annulus).

    Examples
    --------
    >>> round(pump_internal_volume(0.017, 0.016, 0.016) * 1e6, 3)  # cm^3
    1.659
    """
    return np.pi * (R**2 - r**2) * L


#: Angles per ripple period of the ripple constraint.
RIPPLE_SAMPLES = 8


def _ripple_grid(N: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Leading-vane angles over one ripple period and which chambers deliver (numbers only)."""
    period = TWO_PI / N if N % 2 == 0 else np.pi / N
    angles = np.arange(n) * period / n
    lead = angles[:, None] + TWO_PI * np.arange(N)[None, :] / N
    centre = np.mod(lead - np.pi / N, TWO_PI)
    return lead, (centre > np.pi) & (centre < TWO_PI)


def ripple_slots(counts: Any, n: int = RIPPLE_SAMPLES) -> int:
    """The most chambers that deliver at one angle of the ripple grid over the vane counts ``counts`` [-]."""
    return max(int(np.max(np.sum(_ripple_grid(int(N), n)[1], axis=1))) for N in counts)


def ripple_grid(N: int, slots: int, n: int = RIPPLE_SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """The per-count piece of the ripple constraint: lead angles and weights, ``(n, slots)`` each.

    Parameters
    ----------
    N : int
        Vane count [-].
    slots : int
        Columns, at least the delivering chambers per angle (:func:`ripple_slots`).
    n : int, optional
        Angles per ripple period.

    Returns
    -------
    lead : numpy.ndarray
        Row ``i``: the leading-vane angles [rad] of the chambers that deliver at the ``i``-th angle of the
        ripple period, in chamber order, padded with zeros.
    weight : numpy.ndarray
        1 for a delivering chamber, 0 for padding.

    Notes
    -----
    Which chambers deliver depends on the integer ``N`` (ports timed to the chamber pitch, the ripple period
    ``2 pi/N`` for even and ``pi/N`` for odd ``N``), so it is no smooth function of ``N``; the NLP takes
    it as parameter values, the rest of :func:`ripple_fraction` as a formula in ``N``. The sum of
    ``weight * dA/dtheta(lead)`` over a row is the delivering-chamber sum of
    :func:`vdesign.pumps.vane.flow_ripple`, term by term in the same order.

    Examples
    --------
    >>> lead, weight = ripple_grid(4, ripple_slots([4]))
    >>> weight.sum(axis=1).tolist()  # chambers centred in (pi, 2 pi); at pi/4 one centre is on the port edge pi
    [2.0, 2.0, 2.0, 2.0, 1.0, 2.0, 2.0, 2.0]
    """
    lead, delivering = _ripple_grid(N, n)
    angles = np.zeros((n, slots))
    weight = np.zeros((n, slots))
    for i in range(n):
        chosen = lead[i, delivering[i]]
        if chosen.size > slots:
            raise ValueError(f"{chosen.size} chambers deliver at once with N = {N}: more than {slots} slots")
        angles[i, : chosen.size] = chosen
        weight[i, : chosen.size] = 1.0
    return angles, weight


def ripple_fraction(
    x: Any,
    R: Any,
    r: Any,
    W: Any,
    L: Any,
    N: Any,
    speed: Any,
    n: int = RIPPLE_SAMPLES,
    grid: tuple[Any, Any] | None = None,
) -> Any:
    """Peak-to-peak flow ripple over mean flow, on a fixed grid of ``n`` angles per ripple period [-].

    Parameters
    ----------
    x : array_like
        Stator offset [m], ``x > 0``.
    R, r, W, L : array_like
        Geometry [m].
    N : int or casadi.SX
        Vane count [-]; a symbol only together with ``grid``.
    speed : float
        Shaft speed [rad/s].
    n : int, optional
        Angles per ripple period (the grid includes the pitch start and middle, where the extremes of an
        even-``N`` pump lie).
    grid : tuple, optional
        ``(lead, weight)`` of :func:`ripple_grid` for this ``N``, flattened row by row when symbolic (the
        NLP's per-count parameters); by default computed from the integer ``N``.

    Returns
    -------
    ripple : array_like
        ``(max Q - min Q) / mean Q`` [-].

    Notes
    -----
    The delivered flow of :func:`vdesign.pumps.vane.flow_ripple`, ``Q = -omega L sum dA_net/dtheta`` over the
    delivering chambers (:func:`vdesign.pumps.vane.chamber_area_rate`), sampled on angles that do not depend on
    the geometry so that it can be differentiated; the mean is :func:`vdesign.pumps.vane.flow`.

    Examples
    --------
    >>> w = 1750 * 2 * np.pi / 60
    >>> round(float(ripple_fraction(0.0007, 0.017, 0.016, 0.0033, 0.016, 4, w)) * 100, 1)  # thesis Table I
    32.6
    """
    ns = math_for(x, R, r, W, L, N)
    if grid is not None:
        # the sums of the pick matrix below, with the delivering chambers as parameters (weight 0 pads)
        angles, weight = grid
        slots = angles.shape[0] // n
        rates = chamber_area_rate(angles, R, W, x, N)
        samples = []
        for i in range(n):
            acc: Any = 0.0
            for k in range(slots):
                acc = acc + weight[i * slots + k] * rates[i * slots + k]
            samples.append(-speed * L * acc)
    else:
        lead, delivering = _ripple_grid(int(N), n)
        if not ns.symbolic:  # arrays of geometries broadcast over the leading axes
            R_, W_, x_ = (np.asarray(v, dtype=float)[..., None, None] for v in (R, W, x))
            rate = chamber_area_rate(lead, R_, W_, x_, N)
            q = -speed * np.asarray(L, dtype=float)[..., None] * np.sum(np.where(delivering, rate, 0.0), axis=-1)
            return (np.max(q, axis=-1) - np.min(q, axis=-1)) / flow(x, R, r, W, L, N, speed)
        import casadi as ca

        rows, cols = np.nonzero(delivering)
        rates = chamber_area_rate(ca.DM(lead[rows, cols]), R, W, x, N)
        pick = np.zeros((lead.shape[0], rows.size))
        pick[rows, np.arange(rows.size)] = 1.0
        flows = -speed * L * ca.mtimes(ca.DM(pick), rates)
        samples = [flows[i] for i in range(lead.shape[0])]
    hi, lo = samples[0], samples[0]
    for q in samples[1:]:
        hi, lo = ns.maximum(hi, q), ns.minimum(lo, q)
    return (hi - lo) / flow(x, R, r, W, L, N, speed)


def _duty_forces(req: Requirements, samples: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Actuator force [N] and rod speed [m/s] at the midpoints of ``samples`` steps per duty period, and the step
    weight [s] (:func:`vdesign.actuator.duty_samples`: the requirement's whole load on its duty sine, over
    ``req.duty_periods`` periods when a load profile varies over time)."""
    from vdesign.actuator import duty_samples

    return duty_samples(req.load(), req.amplitude, req.frequency, samples, periods=req.duty_periods)


def cycle_input_energy(point: DesignPoint, params: Params, N: Any, req: Requirements, samples: int = 32) -> Any:
    """Shaft energy over one duty cycle from the loss model: load work + leakage + drag + friction [J].

    Parameters
    ----------
    point : DesignPoint
        Geometry [m].
    params : Params
        Requirement values (clearances used).
    N : int
        Vane count [-].
    req : Requirements
        Load and duty cycle.
    samples : int, optional
        Midpoint-rule steps over the period.

    Returns
    -------
    E : array_like
        ``sum dt [F v + C p^2 + omega (T_drag + T_tip(p) + T_seal)]`` [J].

    Notes
    -----
    Steady-state power balance of the pump-controlled cylinder on the sine ``a sin(2 pi f t)``: the actuator force
    ``F = m a'' + F_load(x, v, t)`` (:func:`vdesign.hydraulics.load.actuator_force`, the plant's load) sets
    ``dp`` with the circuit's charge (:func:`vdesign.actuator.pressure_difference`); the pump delivers the loaded
    chamber's flow plus the leakage ``C dp`` (:func:`vdesign.pumps.losses.leakage_paths`), so its hydraulic power
    is ``(F - u) v + C dp^2`` (:func:`vdesign.actuator.duty_shaft_torques`; ``u`` the charge on the unequal areas of
    a single rod, 0 otherwise); viscous drag (:func:`vdesign.pumps.losses.viscous_drag`), vane-tip friction
    (:func:`vdesign.pumps.losses.vane_tip_friction_torque`) and the seal torque act at the shaft speed. Energy the
    load returns (inertia, spring) is credited back, as a displacement-controlled pump regenerates.
    """
    force, vel, dt, steady, varying = _duty_power_terms(point, params, N, req, samples)
    energy = float(np.sum(force * vel) * dt) + steady * dt * samples
    for term in varying:
        energy = energy + dt * term
    return energy


def _duty_power_terms(
    point: DesignPoint, params: Params, N: Any, req: Requirements, samples: int
) -> tuple[Any, Any, float, Any, list[Any]]:
    """The pieces of the duty's shaft power shared by :func:`cycle_input_energy` and :func:`duty_shaft_power`:
    actuator force and velocity at the midpoints, the step, the pressure-independent shaft power
    ``omega (T_drag + T_seal)`` and, per midpoint, ``C dp_k^2 + omega T_tip(dp_k) - u v_k`` with ``dp_k`` the
    pressure difference that holds ``F_k`` (:func:`vdesign.actuator.pressure_difference`): the terms of
    :func:`vdesign.actuator.duty_shaft_torques` times the speed, with the vane pump's loss torque."""
    from vdesign.actuator import pressure_difference

    force, vel, dt = _duty_forces(req, samples)
    a_a, a_b = req.areas(point.bore)
    charge = charge_used(req, point, params) if req.single_rod else 0.0
    unequal = (charge - AMBIENT_PRESSURE) * (a_a - a_b) if req.single_rod else 0.0
    slot = req.slot_depth_ratio * point.r
    clear = params.clearances
    leak = vane_terms(req).leakage(point, params, N)
    drag = viscous_drag(point.R, point.r, point.W, point.L, N, req.shaft_radius, clear, req.viscosity, req.speed)
    varying = []
    for f_k, v_k in zip(force, vel, strict=True):
        p = pressure_difference(f_k, a_a, a_b, charge, req.single_rod)
        tip = vane_tip_friction_torque(p, point.R, point.r, point.W, point.L, N, slot, req.speed, req.losses)
        term = leak * p**2 + req.speed * tip
        varying.append(term - unequal * v_k if req.single_rod else term)
    return force, vel, dt, req.speed * (drag.total + req.losses.seal_torque), varying


def duty_shaft_power(
    point: DesignPoint, params: Params, N: int, req: Requirements, samples: int = 32
) -> tuple[list[Any], float]:
    """Shaft power at the midpoints of ``samples`` steps of one duty period, and the step [W, s].

    The terms :func:`cycle_input_energy` sums (both from :func:`_duty_power_terms`; the energy keeps its own
    summation order, which the epsilon schedule's resume relies on bit for bit):
    ``P_k = (F_k - u) v_k + C dp_k^2 + omega (T_drag + T_tip(dp_k) + T_seal)`` with ``dp_k`` the pressure
    difference that holds ``F_k`` (:func:`vdesign.actuator.pressure_difference`), i.e. ``omega`` times the plant's
    shaft torque model (:func:`vdesign.actuator.duty_shaft_torques`); a negative ``P_k`` is power the load returns
    through the pump.
    Each entry is a number or a CasADi expression.
    """
    force, vel, dt, steady, varying = _duty_power_terms(point, params, N, req, samples)
    return [float(f_k * v_k) + term + steady for f_k, v_k, term in zip(force, vel, varying, strict=True)], dt


# ------------------------------------------------------------------------------------------------- the registry
def vane_terms(req: Requirements) -> PumpTerms:
    """What the shared constraints of :mod:`vdesign.sizing.constraints` need from the vane pump.

    Ideal flow :func:`vdesign.pumps.vane.flow` at the stator offset (thesis eq 2-7), full control ``x_max``,
    the laminar gap leakage of :func:`vdesign.pumps.losses.leakage_paths` and the chamber annulus
    :func:`pump_internal_volume`.
    """
    speed = req.speed

    def leak(d: DesignPoint, p: Params, N: Any) -> Any:
        if req.leakage_coefficient is not None:  # the study's identified L_f (vdesign check), as the plant's
            return req.leakage_coefficient + 0.0 * d.R
        slot = req.slot_depth_ratio * d.r
        return leakage_paths(d.R, d.r, d.W, d.L, N, slot, p.clearances, req.viscosity).total

    def ideal(d: DesignPoint, x: Any, N: Any) -> Any:
        if req.pump_constant is not None:  # the study's identified k_p (vdesign check), as the plant's Q = k_p y
            return req.pump_constant * x
        return flow(x, d.R, d.r, d.W, d.L, N, speed)

    def control(d: DesignPoint) -> Any:
        if req.stator_travel is not None:  # the study's stator stops short of the geometry's offset (vdesign check)
            return min(float(d.x_max), req.stator_travel)
        return d.x_max

    return PumpTerms(
        flow=ideal,
        control=control,
        leakage=leak,
        internal_volume=lambda d, N: pump_internal_volume(d.R, d.r, d.L),
        flow_source="thesis eq 2-7",
    )


def chamber_volumes(req: Requirements, d: DesignPoint) -> tuple[Any, Any]:
    """Fluid volume of sides A and B at mid-stroke: dead volume, half the swept volume, port, half the pump [m^3].

    :func:`vdesign.sizing.constraints.side_volumes` with the vane pump's annulus :func:`pump_internal_volume`;
    the design's natural frequency, its charge pressure and the verification's cylinder all use it.
    """
    return side_volumes(req, d.bore, pump_internal_volume(d.R, d.r, d.L))


def chamber_volume(req: Requirements, d: DesignPoint) -> Any:
    """Mean fluid volume of one side at mid-stroke (:func:`chamber_volumes`) [m^3]."""
    va, vb = chamber_volumes(req, d)
    return 0.5 * (va + vb)


def required_charge(req: Requirements, d: DesignPoint, p: Params) -> Any:
    """Least charge pressure of the circuit for the duty [Pa] (:func:`vdesign.sizing.constraints.required_charge_at`
    with the vane pump's chambers)."""
    return required_charge_at(req, d.bore, chamber_volume(req, d), p)


def charge_used(req: Requirements, d: DesignPoint, p: Params) -> Any:
    """The charge pressure the circuit runs at [Pa]: the study's, or the design output :func:`required_charge`."""
    return charge_at(req, d.bore, chamber_volume(req, d), p)


def constraint_registry(req: Requirements) -> tuple[Constraint, ...]:
    """Every constraint of the vane-pump sizing problem for requirement ``req``, in a fixed order.

    Parameters
    ----------
    req : Requirements
        The requirement (numbers that are not :class:`Params`).

    Returns
    -------
    tuple of Constraint
        ``net_flow``, ``stator_flow``, ``load_pressure``, ``volumetric_efficiency`` (shared,
        :func:`vdesign.sizing.constraints.shared_constraints`), ``rotor_gap``, ``vane_fit``, ``vane_guide``, ``hub``,
        ``vane_stress``, ``ring_stress``, ``stator_force`` (the vane pump's own), ``stator_bandwidth``,
        ``natural_frequency`` (shared), ``tip_speed``, ``ripple`` (own), ``charge_pressure`` (when the study gives
        the charge; else it is the design output :func:`required_charge`) and ``net_flow_retract`` (single rod;
        :func:`vdesign.sizing.constraints.circuit_constraints`), ``input_energy`` (with ``max_input_energy``) and
        the motor catalogue's (``[design] motor = "catalogue"``).
    """
    c = req.construction
    speed = req.speed
    terms = vane_terms(req)
    shared = shared_constraints(req, terms)

    def slot(d: DesignPoint) -> Any:
        return req.slot_depth_ratio * d.r

    def stator_force(d: DesignPoint, p: Params, N: Any) -> Any:
        moving = stator_ring_mass(d.R, d.L, c.stator_wall, c.graphite_density) + req.stator_moving_mass
        inertia = moving * d.x_max * (TWO_PI * p.bandwidth) ** 2
        return inertia + stator_actuator_force(p.max_pressure, d.R, d.L, req.stator_friction)

    circuit = circuit_constraints(req, terms)
    energy: tuple[Constraint, ...] = ()
    if req.max_input_energy is not None:
        energy = (
            Constraint(
                "input_energy",
                lambda d, p, N: cycle_input_energy(d, p, N, req),
                req.max_input_energy,
                "J",
                "<=",
                "shaft energy per duty cycle from the loss model (the epsilon-constraint of a Pareto front)",
            ),
        )
    base = (
        shared["net_flow"],
        shared["stator_flow"],
        shared["load_pressure"],
        shared["volumetric_efficiency"],
        Constraint(
            "rotor_gap",
            lambda d, p, N: d.R - d.r - d.x_max,
            req.min_rotor_gap,
            "mm",
            ">=",
            "R - r - x_max: the rotor clears the bore at full offset",
        ),
        Constraint(
            "vane_fit",
            lambda d, p, N: N * d.W,
            lambda d, p, N: req.max_slot_fraction * TWO_PI * d.r,
            "mm",
            "<=",
            "N W within a fraction of the rotor rim (VaneGeometry rule)",
        ),
        Constraint(
            "vane_guide",
            lambda d, p, N: 2.0 * vane_extension(d.R, d.r, d.x_max),
            lambda d, p, N: slot(d),
            "mm",
            "<=",
            "slot depth at least twice the largest vane extension R + x_max - r (VaneGeometry rule)",
        ),
        Constraint(
            "hub",
            lambda d, p, N: d.r - slot(d),
            req.shaft_radius + req.min_hub_wall,
            "mm",
            ">=",
            "rotor material under the slots covers the shaft plus a hub wall",
        ),
        Constraint(
            "vane_stress",
            lambda d, p, N: vane_bending_stress(p.max_pressure, vane_extension(d.R, d.r, d.x_max), d.W),
            req.vane_stress_limit,
            "MPa",
            "<=",
            "vane root bending stress at p_max (cantilever, Roark)",
        ),
        Constraint(
            "ring_stress",
            lambda d, p, N: ring_hoop_stress(p.max_pressure, d.R, c.stator_wall),
            req.ring_stress_limit,
            "MPa",
            "<=",
            "stator ring hoop stress p R / t at p_max",
        ),
        Constraint(
            "stator_force",
            stator_force,
            req.stator_force_limit,
            "N",
            "<=",
            "m_s x_max (2 pi f_bw)^2 + guide friction of the pressure force at p_max",
        ),
        shared["stator_bandwidth"],
        shared["natural_frequency"],
        Constraint(
            "tip_speed",
            lambda d, p, N: tip_speed(d.R, d.x_max, speed),
            req.tip_speed_limit,
            "m/s",
            "<=",
            "vane tip sliding speed omega (R + x_max)",
        ),
        Constraint(
            "ripple",
            lambda d, p, N: ripple_fraction(d.x_max, d.R, d.r, d.W, d.L, N, speed, grid=p.ripple),
            req.ripple_limit,
            "%",
            "<=",
            "peak-to-peak flow ripple over mean at x_max",
        ),
    )
    drive: tuple[Constraint, ...] = ()
    if req.motors:  # [design] motor = "catalogue": some motor of the catalogue carries the shaft torque
        from vdesign.sizing.drive import catalogue_constraints

        drive = catalogue_constraints(req, req.motors, vane_shaft(req))
    return base + circuit + energy + drive + case_constraints(req, constraint_registry)


# ------------------------------------------------------------------------------------------------- objectives
@dataclass(frozen=True)
class Objective:
    """What the design minimises: ``fn(point, params, N)`` [SI], shown in ``unit``."""

    name: str
    fn: Expr
    unit: str
    column: str

    @property
    def factor(self) -> float:
        """Factor from SI to :attr:`unit` (:func:`vdesign.glossary.factor`)."""
        return glossary.factor(self.unit)


OBJECTIVES = ("mass", "envelope", "input_energy")


def objective_for(name: str, req: Requirements) -> Objective:
    """The objective ``name`` (one of :data:`OBJECTIVES`) for requirement ``req``.

    ``mass`` is :func:`vdesign.pumps.vane.pump_mass` [g]; ``envelope`` the box volume of
    :func:`vdesign.pumps.vane.package_envelope` [cm^3]; ``input_energy`` :func:`cycle_input_energy` [J].
    """
    c = req.construction

    def mass(d: DesignPoint, p: Params, N: Any) -> Any:
        slot = req.slot_depth_ratio * d.r
        return pump_mass(d.R, d.r, d.W, d.L, N, d.x_max, req.shaft_radius, slot, p.max_pressure, c)

    def envelope(d: DesignPoint, p: Params, N: Any) -> Any:
        w, h, length = package_envelope(d.R, d.L, d.x_max, p.max_pressure, c)
        return w * h * length

    def energy(d: DesignPoint, p: Params, N: Any) -> Any:
        return cycle_input_energy(d, p, N, req)

    table = {
        "mass": Objective("mass", mass, "g", "mass_g"),
        "envelope": Objective("envelope", envelope, "cm^3", "envelope_cm3"),
        "input_energy": Objective("input_energy", energy, "J", "input_energy_J"),
    }
    if name not in table:
        raise ValueError(f"unknown objective {name!r} (objectives are {', '.join(OBJECTIVES)})")
    return table[name]


# ------------------------------------------------------------------------------------- the drive's shaft torques
def shaft_torques(point: DesignPoint, params: Params, N: int, req: Requirements, samples: int = DUTY_SAMPLES) -> Any:
    """Shaft torque at the midpoints of one duty period [N m] (numbers, or CasADi expressions on symbols).

    ``T_k = P_k / omega``, ``P_k`` from :func:`vdesign.sizing.problem.duty_shaft_power`.
    """
    powers, _ = duty_shaft_power(point, params, N, req, samples)
    return [p / req.speed for p in powers]


def rms_torque(point: DesignPoint, params: Params, N: int, req: Requirements) -> Any:
    """Root-mean-square shaft torque over the duty cycle [N m] (the motor's thermal load)."""
    torques = shaft_torques(point, params, N, req)
    total = torques[0] ** 2
    for t in torques[1:]:
        total = total + t**2
    return (total / len(torques)) ** 0.5


def limit_torque(point: DesignPoint, params: Params, N: int, req: Requirements) -> Any:
    """Shaft torque at full offset against the pressure limit ``p_max`` [N m] (see the module notes)."""
    from vdesign.actuator import shaft_torque
    from vdesign.pumps.losses import vane_tip_friction_torque, viscous_drag

    slot = req.slot_depth_ratio * point.r
    clear = params.clearances
    p = params.max_pressure
    drag = viscous_drag(point.R, point.r, point.W, point.L, N, req.shaft_radius, clear, req.viscosity, req.speed)
    terms = vane_terms(req)
    ideal = terms.flow(point, terms.control(point), N)
    tip = vane_tip_friction_torque(p, point.R, point.r, point.W, point.L, N, slot, req.speed, req.losses)
    # the shaft turns the ideal flow Q = D omega / (2 pi) against p: T = D p / (2 pi) = Q p / omega; leakage
    # lowers the flow delivered, not the torque
    return shaft_torque(ideal * p, req.speed, drag.total + req.losses.seal_torque + tip)


def vane_shaft(req: Requirements) -> tuple[Any, Any, Any]:
    """The vane pump's ``(rms torque, torque at p_max, speed)`` as functions of ``(point, params, N)`` [N m, N m,
    rad/s]: :func:`rms_torque` and :func:`limit_torque` at the requirement's speed, for
    :func:`vdesign.sizing.drive.motor_constraints`."""
    return (
        lambda d, p, N: rms_torque(d, p, N, req),
        lambda d, p, N: limit_torque(d, p, N, req),
        lambda d, p, N: req.speed,
    )


def size_drive(
    point: DesignPoint, params: Params, N: int, req: Requirements, motors: tuple[Motor, ...] | None = None
) -> DriveResult:
    """Shaft torque and power of the vane pump ``point`` over the requirement's duty and at ``p_max``; the motor."""
    from vdesign.sizing.drive import drive_from_torques

    torques = shaft_torques(point, params, N, req)
    return drive_from_torques(torques, float(limit_torque(point, params, N, req)), req.speed, motors)
