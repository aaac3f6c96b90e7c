"""The constraint registry: the named constraint type and the constraints every pump shares, written once.

A sizing problem is a tuple of :class:`Constraint`. The ones that follow from the *actuator* and not from the
pump's mechanism -- net flow at full displacement and at the amplitude the displacement actuator gives at the
duty frequency, load pressure within ``p_max``, volumetric efficiency, actuator bandwidth, hydraulic natural
frequency, the circuit's charge pressure and the retracting flow of a single rod -- are built here from a
:class:`PumpTerms`: the few things they need to know about a pump (its ideal flow at a displacement control,
its full control, its leakage coefficient and its internal volume). Each pump's registry
(:func:`vdesign.sizing.problem.constraint_registry` for the vane pump, :func:`vdesign.sizing.piston.piston_registry`
for the swashplate piston pump) takes these and adds its own mechanism's constraints, so the optimizer, the
numpy re-check and ``vdesign check`` of either pump evaluate one expression of each shared requirement.

A constraint's ``expr_fn(point, params, N)`` takes the pump's design point (any object with a ``bore``
attribute), the symbolic requirement values :class:`vdesign.sizing.problem.Params` and the element count ``N``
(vanes or pistons), each a number or a CasADi symbol.

Examples
--------
>>> terms = PumpTerms(lambda d, u, N: 1e-4 * u, lambda d: d.x, lambda d, p, N: 1e-12, lambda d, N: 0.0, "toy")
>>> from types import SimpleNamespace
>>> d = SimpleNamespace(x=0.5, bore=0.02)
>>> round(terms.flow(d, terms.control(d), 3) - terms.leakage(d, None, 3) * 1e6, 12)  # 5e-5 less 1e-6 at 10 bar
4.9e-05
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from vdesign import glossary
from vdesign.hydraulics.circuit import required_charge_pressure
from vdesign.hydraulics.cylinder import AMBIENT_PRESSURE, hydraulic_natural_frequency
from vdesign.pumps.losses import volumetric_efficiency
from vdesign.symbolic import math_for

if TYPE_CHECKING:
    from vdesign.sizing.requirements import Requirements

TWO_PI = 2.0 * np.pi

__all__ = [
    "Constraint",
    "Expr",
    "PumpTerms",
    "side_volumes",
    "peak_load_force",
    "reversal_load_force",
    "side_load_forces",
    "required_charge_at",
    "point_charge",
    "operating_points",
    "case_constraints",
    "case_constraint_set",
    "charge_at",
    "stator_gain",
    "shared_constraints",
    "circuit_constraints",
]

#: ``expr(point, params, N)``; ``N`` is an ``int`` or a CasADi symbol.
Expr = Callable[[Any, Any, Any], Any]


@dataclass(frozen=True)
class Constraint:
    """One named requirement constraint, shared by the optimizer, the numpy re-check and ``vdesign check``.

    Attributes
    ----------
    name : str
        Identifier (CSV column suffix, message text).
    expr_fn : callable
        ``expr_fn(point, params, N)``: the physical value [SI].
    limit : callable or float
        The bound [SI], a constant or ``limit(point, params, N)``; positive.
    unit : str
        Display unit (a key of :data:`vdesign.glossary.UNIT_TEXT`).
    sense : {"<=", ">="}
        ``value <= limit`` or ``value >= limit``.
    description : str
        One line, with the source of the formula.
    """

    name: str
    expr_fn: Expr
    limit: Expr | float
    unit: str
    sense: Literal["<=", ">="]
    description: str = ""

    def value(self, point: Any, params: Any, N: Any) -> Any:
        """The constrained quantity [SI]."""
        return self.expr_fn(point, params, N)

    def limit_value(self, point: Any, params: Any, N: Any) -> Any:
        """The bound [SI]."""
        return self.limit(point, params, N) if callable(self.limit) else self.limit

    def normalized(self, point: Any, params: Any, N: Any) -> Any:
        """``g/limit - 1`` (``<=``) or ``1 - g/limit`` (``>=``): feasible when ``<= 0``."""
        ratio = self.value(point, params, N) / self.limit_value(point, params, N)
        return ratio - 1.0 if self.sense == "<=" else 1.0 - ratio

    @property
    def factor(self) -> float:
        """Factor from SI to :attr:`unit` (:func:`vdesign.glossary.factor`)."""
        return glossary.factor(self.unit)


@dataclass(frozen=True)
class PumpTerms:
    """What the shared constraints need from a pump; each callable takes numbers or CasADi symbols.

    Attributes
    ----------
    flow : callable
        ``flow(point, control, N)``: ideal flow at the displacement control ``control`` [m^3/s] (stator offset
        [m] of a vane pump, swash angle [rad] of a piston pump).
    control : callable
        ``control(point)``: the full displacement control (``x_max``, ``a_max``).
    leakage : callable
        ``leakage(point, params, N)``: the leakage coefficient ``Q_l / dp`` [m^3/(s Pa)].
    internal_volume : callable
        ``internal_volume(point, N)``: the pump's fluid volume, shared half and half by the two sides [m^3].
    flow_source : str
        Where the ideal flow comes from, for the descriptions (``"thesis eq 2-7"``).
    """

    flow: Callable[[Any, Any, Any], Any]
    control: Callable[[Any], Any]
    leakage: Callable[[Any, Any, Any], Any]
    internal_volume: Callable[[Any, Any], Any]
    flow_source: str


def side_volumes(req: Requirements, bore: Any, pump_volume: Any) -> tuple[Any, Any]:
    """Fluid volume of sides A and B at mid-stroke: dead volume, half the swept volume, port, half the pump [m^3].

    The design's natural frequency, its charge pressure and the verification's cylinder all use it (one
    expression); for a double rod both sides are equal.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> req = SimpleNamespace(dead_volume=1e-6, port_volume=0.5e-6, stroke=0.1,
    ...                       areas=lambda b: (np.pi / 4 * b**2, np.pi / 4 * b**2))
    >>> [round(v * 1e6, 4) for v in side_volumes(req, 0.02, 1e-6)]  # cm^3: 1 + 0.5 + 0.5 + 31.4159/2
    [17.708, 17.708]
    """
    shared = req.dead_volume + req.port_volume + 0.5 * pump_volume
    a_a, a_b = req.areas(bore)
    return shared + a_a * req.stroke / 2.0, shared + a_b * req.stroke / 2.0


def peak_load_force(req: Requirements, p: Any, bore: Any = None, side_volume: Any = None) -> Any:
    """Peak force of the duty sine about ``F_0`` [N] (closed form; either sign).

    ``a sqrt((k - m w^2)^2 + (b w)^2) + F_c``; with the cylinder (``bore`` [m] and the mean ``side_volume`` [m^3])
    the larger of that and :func:`reversal_load_force`, the peak at a velocity reversal where Coulomb friction
    changes sign against the fluid spring.
    """
    ns = math_for(p.frequency, p.amplitude, req.mass, req.viscous, req.spring)
    w = TWO_PI * p.frequency
    quasi = p.amplitude * ns.sqrt((req.spring - req.mass * w**2) ** 2 + (req.viscous * w) ** 2) + req.coulomb
    if req.hold_force:  # a stall case's holding force, either way
        quasi = quasi + req.hold_force
    if bore is None:
        return quasi
    ns = math_for(quasi, bore, side_volume)
    return ns.maximum(quasi, reversal_load_force(req, p, bore, side_volume))


def reversal_load_force(req: Requirements, p: Any, bore: Any, side_volume: Any) -> Any:
    """Peak force about ``F_0`` at a velocity reversal of the duty sine, with the Coulomb step's overshoot [N].

    Parameters
    ----------
    req : Requirements
        The load (mass, spring, Coulomb friction and its smoothing velocity ``v_s``) and the fluid.
    p : Params
        The duty's amplitude and frequency (numbers or CasADi symbols).
    bore : array_like
        Bore [m].
    side_volume : array_like
        Mean fluid volume of one side [m^3] (:func:`side_volumes`).

    Notes
    -----
    At a reversal the velocity is zero and the chambers hold ``a |k - m w^2|`` (spring and inertia at the end of
    the stroke) while Coulomb friction ``F_c tanh(v/v_s)`` swings by ``2 F_c`` over ``t_r = 2 v_s / (a w^2)``
    (the ramp of tanh's slope at zero as the acceleration ``a w^2`` carries the velocity through ``+-v_s``).
    A force ramp of rise time ``t_r`` on the mass on its fluid spring (undamped, ``w_h``) overshoots its final value
    by ``|sin(theta)|/theta`` of the step, ``theta = w_h t_r / 2`` (the dynamic load factor of a ramped load, e.g.
    Biggs 1964, Introduction to Structural Dynamics, sec. 2.4; 1 for a sudden step, -> 0 for a slow ramp):
    ``F = a |k - m w^2| + F_c + 2 F_c |sin(theta)|/theta``. ``w_h`` is the stiffer one-side spring on pilot-operated
    checks, ``sqrt(B a^2 / (m V))`` with the larger area (the larger overshoot), or the closed (and closed-charged)
    circuit's two sides (:func:`vdesign.hydraulics.cylinder.hydraulic_natural_frequency`).
    """
    ns = math_for(p.frequency, p.amplitude, bore, side_volume)
    w = TWO_PI * p.frequency
    a_a, _ = req.areas(bore)
    if req.circuit.kind in ("closed", "closed-charged"):
        w_h = hydraulic_natural_frequency(req.bulk_modulus, a_a, req.mass, side_volume, side_volume)
    else:
        w_h = ns.sqrt(req.bulk_modulus * a_a**2 / (req.mass * side_volume))
    rise = 2.0 * req.coulomb_velocity / (p.amplitude * w**2)
    theta = 0.5 * w_h * rise
    overshoot = 2.0 * ns.abs(ns.sin(theta)) / theta
    force = p.amplitude * ns.abs(req.spring - req.mass * w**2) + req.coulomb * (1.0 + overshoot)
    return force + req.hold_force if req.hold_force else force


def side_load_forces(req: Requirements, p: Any, bore: Any = None, side_volume: Any = None) -> tuple[Any, Any]:
    """Peak push (side A) and pull (side B) of the load on the duty [N], both positive.

    The load's sign convention (:mod:`vdesign.hydraulics.load`): positive opposes +x and is held by side A. Without
    ``[[load.profile]]``, the sine's closed form :func:`peak_load_force` ``S + F_c`` about the constant load force
    ``F_0`` (``[load] force`` plus the spring preload): push ``max(F_0 + S, 0) + F_c``, pull
    ``max(S - F_0, 0) + F_c`` (both ``S + F_c`` without a constant force: a sine demands both). With profiles they
    are the whole load's sampled peaks ``req.profile_push``, ``req.profile_pull``
    (:func:`vdesign.sizing.requirements.duty_side_forces`, ``F_0`` included) at the study's duty, moved with the
    parameters ``p`` as the sine's closed form moves (``+ peak_load_force(p) - peak_load_force(nominal)``), so the
    sensitivities to the duty's amplitude and frequency stay those of the sine. ``bore`` and ``side_volume``:
    as :func:`peak_load_force` (the reversal's overshoot included).
    """
    peak = peak_load_force(req, p, bore, side_volume)
    if math.isnan(req.profile_push):
        if req.force == 0.0:
            return peak, peak
        ns = math_for(peak)
        sine = peak - req.coulomb
        return ns.maximum(req.force + sine, 0.0) + req.coulomb, ns.maximum(sine - req.force, 0.0) + req.coulomb
    shift = peak - peak_load_force(req, req, bore, side_volume)
    return req.profile_push + shift, req.profile_pull + shift


def duty_force_range(req: Requirements, p: Any, bore: Any = None, side_volume: Any = None) -> tuple[Any, Any]:
    """Least and largest signed force of the duty, Coulomb friction included, ``(F_lo, F_hi)`` [N].

    Positive opposes +x (side A carries it). Without ``[[load.profile]]``, ``F_0 -+ (S + F_c)`` with ``S + F_c``
    the sine's closed form :func:`peak_load_force` about the constant load ``F_0``; with profiles the sampled
    extremes ``req.profile_force_range`` (:func:`vdesign.sizing.requirements.duty_force_extremes`) widened by
    ``F_c`` and moved with the parameters ``p`` as :func:`side_load_forces` moves the push and the pull.
    ``bore`` and ``side_volume``: as :func:`peak_load_force`.
    """
    peak = peak_load_force(req, p, bore, side_volume)
    if math.isnan(req.profile_push):
        return req.force - peak, req.force + peak
    shift = peak - peak_load_force(req, req, bore, side_volume)
    low, high = req.profile_force_range
    return low - req.coulomb - shift, high + req.coulomb + shift


def operating_points(req: Requirements, p: Any) -> list[tuple[Requirements, Any]]:
    """Every operating point the circuit's one charge must serve: ``(requirement, parameters)`` of the duty at each
    frequency of its envelope (:data:`vdesign.sizing.requirements.ENVELOPE`) and of each case at each of its own.

    ``req`` may be a case's requirement (its ``root`` is the study's) and ``p`` an operating point's parameters: the
    points are always the study's, from its parameters (:func:`vdesign.sizing.requirements.base_params`).
    """
    from vdesign.sizing.requirements import at_frequency, base_params

    root = req.root if req.root is not None else req
    base = base_params(p)
    points = [(root, at_frequency(base, f)) for f in root.envelope]
    for case in root.cases:
        points += [(case.req, at_frequency(case.params(base), f)) for f in case.req.envelope]
    return points


def required_charge_at(req: Requirements, bore: Any, side_volume: Any, p: Any, switching: bool = True) -> Any:
    """Least charge pressure of the circuit for the duty, its envelope and every case [Pa]: the largest
    :func:`point_charge` over :func:`operating_points` (one charge serves them all)."""
    from vdesign.sizing.requirements import base_params

    # the valves are the duty's (sized for its piston flow, as the verified actuator's), at every operating point
    root, base = (req.root if req.root is not None else req), base_params(p)
    valve = base.amplitude * root.areas(bore)[0] * TWO_PI * base.frequency
    values = [point_charge(r, bore, side_volume, q, switching, valve) for r, q in operating_points(req, p)]
    ns = math_for(*values)
    out = values[0]
    for value in values[1:]:
        out = ns.maximum(out, value)
    return out


def point_charge(
    req: Requirements, bore: Any, side_volume: Any, p: Any, switching: bool = True, valve_flow: Any = None
) -> Any:
    """Least charge pressure of the circuit for one operating point [Pa] (``required_charge_pressure``; its valves
    sized for ``valve_flow``, None: for this point's piston flow).

    Peak push and pull are :func:`side_load_forces` (the sine's :func:`peak_load_force` on both sides without
    load profiles), the piston speed ``a 2 pi f``; ``side_volume`` is the mean of :func:`side_volumes`. With
    ``switching`` the charge a design chooses for a single rod on pilot-operated checks also keeps one chamber
    loaded over the duty (:func:`vdesign.hydraulics.circuit.switching_free_low_side`); without, the cavitation
    limit alone, what a charge the study fixes is held to (the switching is then the verification's to judge). A
    force held either way (a stall or dynamic-stiffness case, ``hold_force``) changes the loaded chamber by
    definition: it is held to the cavitation limit alone. The piston's excursion from mid-stroke is the point's
    ``|offset| + amplitude``.
    """
    a_a, a_b = req.areas(bore)
    push, pull = side_load_forces(req, p, bore, side_volume)
    switching = switching and req.hold_force == 0.0
    return required_charge_pressure(
        req.circuit,
        vapour_pressure=req.vapour_pressure,
        margin=req.circuit.margin,
        area_a=a_a,
        area_b=a_b,
        side_volume=side_volume,
        amplitude=p.amplitude,
        excursion=abs(req.offset) + p.amplitude,
        peak_push=push,
        peak_pull=pull,
        peak_velocity=p.amplitude * TWO_PI * p.frequency,
        bulk_modulus=req.bulk_modulus,
        stroke=req.stroke,
        force_range=duty_force_range(req, p, bore, side_volume) if switching else None,
        valve_flow=valve_flow,
    )


def charge_at(req: Requirements, bore: Any, side_volume: Any, p: Any) -> Any:
    """The charge pressure the circuit runs at [Pa]: the study's, or the design output :func:`required_charge_at`."""
    if req.circuit.charge_pressure is not None:
        return req.circuit.charge_pressure + 0.0 * bore
    return required_charge_at(req, bore, side_volume, p)


def loaded_side(req: Requirements, bore: Any, side_volume: Any, p: Any) -> tuple[Any, Any]:
    """Which chamber carries the duty's load: ``(cap, annulus)``, each 1 when that side carries it throughout, else
    0 (numbers or CasADi expressions; both 0 when the load changes sides, always for a double rod's sign change).

    With the low side at the charge ``p_c`` the chambers give ``u = (p_c - p_amb)(a_a - a_b)`` at equal pressure
    (:func:`vdesign.actuator.pressure_difference`): the cap side carries the duty's forces when ``F_lo >= u``, the
    annulus when ``F_hi <= u`` (:func:`duty_force_range`). A closed circuit has no side held at the charge: both 0.
    """
    if req.circuit.kind == "closed":
        return 0.0 * bore, 0.0 * bore
    ns = math_for(bore, p.amplitude, p.frequency)
    a_a, a_b = req.areas(bore)
    unequal = (charge_at(req, bore, side_volume, p) - AMBIENT_PRESSURE) * (a_a - a_b)
    low, high = duty_force_range(req, p, bore, side_volume)
    return ns.where(low >= unequal, 1.0, 0.0), ns.where(high <= unequal, 1.0, 0.0)


def pump_flow_area(req: Requirements, bore: Any, side_volume: Any, p: Any) -> Any:
    """Area whose flow the pump carries at the duty's peak speed [m^2]: the loaded chamber's.

    The low side's line takes the area difference from the supply, so the pump displaces the loaded side's
    ``a_i v``: ``a_b`` when the annulus carries the load throughout (:func:`loaded_side`), else ``a_a`` (the cap
    side, or the larger when the load changes sides).
    """
    a_a, a_b = req.areas(bore)
    _, annulus = loaded_side(req, bore, side_volume, p)
    return a_a + annulus * (a_b - a_a)


def stator_gain(frequency: Any, bandwidth: Any, damping: float) -> Any:
    """Amplitude ratio offset over command of the second-order stator at ``frequency`` [-].

    Parameters
    ----------
    frequency : float
        Frequency of the command [Hz]; a number or a CasADi symbol.
    bandwidth : float
        Natural frequency of the stator actuator [Hz] (prototype: about 7 Hz, thesis Fig 2-16).
    damping : float
        Damping ratio [-] (prototype model: 0.8).

    Returns
    -------
    gain : float
        ``|G(j w)| = 1 / sqrt((1 - r^2)^2 + (2 zeta r)^2)``, ``r = f / f_n`` (second-order lag, e.g. Ogata,
        Modern Control Engineering, sec. 8-2), the model of :func:`vdesign.hydraulics.stator.stator_rates`.

    Notes
    -----
    A controller that inverts the stator (:mod:`vdesign.control.smc`) must command ``1/|G|`` times the offset
    it wants at the duty frequency, and the command is held to the travel ``x_max``: the offset amplitude
    the stator can give at ``f`` is ``|G| x_max``. The same actuator model moves a piston pump's swashplate.

    Examples
    --------
    >>> round(float(stator_gain(5.0, 7.0, 0.8)), 3)  # the prototype's stator at the 5 Hz duty
    0.804
    """
    r = frequency / bandwidth
    ns = math_for(r)
    return 1.0 / ns.sqrt((1.0 - r**2) ** 2 + (2.0 * damping * r) ** 2)


def _mean_side(req: Requirements, pump: PumpTerms, d: Any, N: Any) -> Any:
    va, vb = side_volumes(req, d.bore, pump.internal_volume(d, N))
    return 0.5 * (va + vb)


def shared_constraints(req: Requirements, pump: PumpTerms, control: str = "x_max") -> dict[str, Constraint]:
    """The constraints every pump shares, by name, for requirement ``req`` and the pump ``pump``.

    Parameters
    ----------
    req : Requirements
        The requirement.
    pump : PumpTerms
        The pump's flow, control, leakage and internal volume.
    control : str, optional
        The full control's symbol in the descriptions (``x_max``, ``a_max``).

    Returns
    -------
    dict of str to Constraint
        ``net_flow``, ``stator_flow``, ``load_pressure``, ``volumetric_efficiency``, ``stator_bandwidth``,
        ``natural_frequency``; a pump's registry places them among its own in its order.
    """

    from vdesign.sizing.requirements import at_frequency

    def ideal(d: Any, N: Any) -> Any:
        return pump.flow(d, pump.control(d), N)

    def net_flow(d: Any, p: Any, N: Any) -> Any:
        return ideal(d, N) - pump.leakage(d, p, N) * p.max_pressure

    def demand(d: Any, p: Any, N: Any) -> Any:  # the loaded side's flow (the cap side's unless the annulus's)
        area = pump_flow_area(req, d.bore, _mean_side(req, pump, d, N), p)
        return (1.0 + req.flow_margin) * p.amplitude * area * TWO_PI * p.frequency

    def stator_flow(d: Any, p: Any, N: Any) -> Any:
        offset = pump.control(d)
        if req.stator_damping is not None:
            offset = stator_gain(p.frequency, req.stator_bandwidth, req.stator_damping) * offset
        if req.stator_rate_limit is not None:
            ns = math_for(offset)
            offset = ns.minimum(offset, req.stator_rate_limit / (TWO_PI * p.frequency))
        return pump.flow(d, offset, N) - pump.leakage(d, p, N) * p.max_pressure

    def load_pressure(d: Any, p: Any, N: Any) -> Any:  # the largest over the duty's envelope
        values = [load_pressure_at(d, at_frequency(p, f), N) for f in req.envelope]
        out = values[-1]
        for value in values[:-1]:
            out = math_for(value, out).maximum(value, out)
        return out

    def load_pressure_at(d: Any, p: Any, N: Any) -> Any:
        # peak of F = m x'' + b x' + k x on x = a sin(w t), closed form, plus Coulomb friction, on the side that
        # carries it: pushing on the cap side A against the charge on B, pulling on the annulus B against the
        # charge on A (p_a a_a - p_b a_b - p_amb (a_a - a_b) = F, the low side at the charge pressure p_c); with
        # [[load.profile]] the push and pull are the whole load's peaks along the duty (side_load_forces)
        ns = math_for(d.bore, p.frequency, p.amplitude)
        a_a, a_b = req.areas(d.bore)
        side = _mean_side(req, pump, d, N)
        if math.isnan(req.profile_push) and req.force == 0.0:
            peak = peak_load_force(req, p, d.bore, side)
            if not req.single_rod:
                return peak / a_a
            charge = charge_at(req, d.bore, side, p)
            unequal = (charge - AMBIENT_PRESSURE) * (a_a - a_b)
            return ns.maximum((peak - unequal) / a_a, (peak + unequal) / a_b)
        push, pull = side_load_forces(req, p, d.bore, side)
        unequal = 0.0
        if req.single_rod:
            unequal = (charge_at(req, d.bore, _mean_side(req, pump, d, N), p) - AMBIENT_PRESSURE) * (a_a - a_b)
        return ns.maximum((push - unequal) / a_a, (pull + unequal) / a_b)

    def eta_v(d: Any, p: Any, N: Any) -> Any:
        return volumetric_efficiency(ideal(d, N), pump.leakage(d, p, N), p.max_pressure)

    def f_h(d: Any, p: Any, N: Any) -> Any:
        a_a, a_b = req.areas(d.bore)
        # closed, and closed-charged: the replenishing checks only pass make-up flow when the low side falls below
        # the supply, so about the running point both chambers are closed springs (Merritt 1967 eq 6-45)
        if req.circuit.kind in ("closed", "closed-charged"):
            side = _mean_side(req, pump, d, N)
            return hydraulic_natural_frequency(req.bulk_modulus, a_a, req.mass, side, side) / TWO_PI
        # pilot-operated checks hold the low side at the supply: only the loaded chamber is a spring (the stiffer
        # of the two sides is not counted: the smaller of B a_i^2 / (m V_i), Merritt 1967 eq 6-45 with one side)
        # of the two sides when the load changes sides; the loaded side's when one carries it throughout (the
        # other stays at the supply both ways: loaded_side)
        ns = math_for(d.bore, pump.control(d))
        va, vb = side_volumes(req, d.bore, pump.internal_volume(d, N))
        cap, annulus = loaded_side(req, d.bore, 0.5 * (va + vb), p)
        k = ns.minimum(a_a**2 / va, a_b**2 / vb)
        k = k + cap * (a_a**2 / va - k) + annulus * (a_b**2 / vb - k)
        return ns.sqrt(req.bulk_modulus * k / req.mass) / TWO_PI

    return {
        "net_flow": Constraint(
            "net_flow",
            net_flow,
            demand,
            "L/min",
            ">=",
            f"ideal flow at {control} ({pump.flow_source}) less leakage at p_max covers (1 + margin) a A 2 pi f "
            "(A: the loaded side's area, the cap side's unless the annulus carries the load throughout)",
        ),
        "stator_flow": Constraint(
            "stator_flow",
            stator_flow,
            demand,
            "L/min",
            ">=",
            "net flow at the control amplitude the displacement actuator gives at the duty frequency with its "
            f"command held to +-{control}, |G_s(j 2 pi f)| {control} (and rate limit / 2 pi f), covers "
            "(1 + margin) a A 2 pi f",
        ),
        "load_pressure": Constraint(
            "load_pressure",
            load_pressure,
            lambda d, p, N: p.max_pressure,
            "bar",
            "<=",
            "peak load pressure of the duty sine, a sqrt((k - m w^2)^2 + (b w)^2) + F_c about the constant load F_0 "
            "(and the profiles) over the loaded side's area, within p_max, at each frequency of the duty's envelope",
        ),
        "volumetric_efficiency": Constraint(
            "volumetric_efficiency",
            eta_v,
            req.min_volumetric_efficiency,
            "%",
            ">=",
            f"net over ideal flow at p_max and {control} (laminar gap leakage)",
        ),
        "stator_bandwidth": Constraint(
            "stator_bandwidth",
            lambda d, p, N: req.stator_bandwidth + 0.0 * d.bore,
            lambda d, p, N: p.bandwidth,
            "Hz",
            ">=",
            "the displacement actuator is at least as fast as the closed-loop bandwidth",
        ),
        "natural_frequency": Constraint(
            "natural_frequency",
            f_h,
            lambda d, p, N: req.natural_frequency_ratio * p.frequency,
            "Hz",
            ">=",
            "w_h = sqrt(B a^2/m (1/Va + 1/Vb)) with lines and pump volume, a multiple of the duty frequency",
        ),
    }


def circuit_constraints(req: Requirements, pump: PumpTerms) -> tuple[Constraint, ...]:
    """The circuit's constraints: ``charge_pressure`` when the study gives the charge (else the charge is the
    design output :func:`required_charge_at`), ``peak_pressure`` for a charged circuit (its loaded chamber sits
    the load pressure above the charge) and ``net_flow_retract`` for a single rod."""
    out: tuple[Constraint, ...] = ()
    if req.circuit.charge_pressure is not None:
        out += (
            Constraint(
                "charge_pressure",
                lambda d, p, N: charge_at(req, d.bore, _mean_side(req, pump, d, N), p),
                lambda d, p, N: required_charge_at(req, d.bore, _mean_side(req, pump, d, N), p, switching=False),
                "bar",
                ">=",
                f"the {req.circuit.kind} circuit's charge keeps the low side >= vapour pressure + margin over the "
                "duty (vdesign.hydraulics.circuit.required_charge_pressure)",
            ),
        )
    if req.circuit.kind != "closed":
        load_pressure = shared_constraints(req, pump)["load_pressure"].expr_fn

        def peak_pressure(d: Any, p: Any, N: Any) -> Any:  # gauge, as the verification's overpressure criterion
            charge = charge_at(req, d.bore, _mean_side(req, pump, d, N), p)
            return charge - AMBIENT_PRESSURE + load_pressure(d, p, N)

        out += (
            Constraint(
                "peak_pressure",
                peak_pressure,
                lambda d, p, N: p.max_pressure,
                "bar",
                "<=",
                f"the {req.circuit.kind} circuit's loaded chamber, charge plus load pressure (gauge), within p_max "
                "(the supply holds the low side at the charge)",
            ),
        )
    if req.single_rod:

        def net_flow(d: Any, p: Any, N: Any) -> Any:
            return pump.flow(d, pump.control(d), N) - pump.leakage(d, p, N) * p.max_pressure

        def demand_retract(d: Any, p: Any, N: Any) -> Any:  # retracting: the annulus (B)
            return (1.0 + req.flow_margin) * p.amplitude * req.areas(d.bore)[1] * TWO_PI * p.frequency

        out += (
            Constraint(
                "net_flow_retract",
                net_flow,
                demand_retract,
                "L/min",
                ">=",
                "retracting, the pump takes the annulus flow: net flow covers (1 + margin) a A_b 2 pi f",
            ),
        )
    return out


def case_constraints(
    req: Requirements, registry: Callable[[Requirements], tuple[Constraint, ...]]
) -> tuple[Constraint, ...]:
    """The constraints of ``req``'s operating cases: each case's :attr:`vdesign.sizing.requirements.Case.checks`
    from the pump's ``registry`` on the case's requirement, at the case's operating point, named
    ``<constraint>[<case>]``.

    The case's requirement has the study's as its ``root``, so its charge is the circuit's (:func:`charge_at`).
    """

    return tuple(c for case in req.cases for c in case_constraint_set(req, case, registry, named=True).values())


def case_constraint_set(
    req: Requirements, case: Any, registry: Callable[[Requirements], tuple[Constraint, ...]], named: bool = False
) -> dict[str, Constraint]:
    """One case's constraints (:func:`case_constraints`) by their name in the registry (``named``: the case's
    name appended, as the registry holds them); ``req`` is the study's requirement, whose charge the case's uses."""
    from dataclasses import replace

    own = {c.name: c for c in registry(replace(case.req, root=req))}
    if case.kind == "dynamic-stiffness":
        own["dynamic_stiffness"] = _stiffness(own["natural_frequency"], case.req, case.stiffness)
    return {name: _at_case(own[name], case, named) for name in case.checks if name in own}


def _stiffness(natural_frequency: Constraint, req: Requirements, stiffness: float) -> Constraint:
    """A dynamic-stiffness case's design rule: the fluid columns' stiffness, ``m w_h^2`` of the ``natural_frequency``
    constraint (``B a^2 (1/V_a + 1/V_b)``, Merritt 1967 eq 6-45, or the loaded side's alone on pilot-operated
    checks), plus the load's spring, at least ``stiffness``: what holds the position against a force disturbance
    faster than the loop, the loop adding to it below its bandwidth (the verification measures the sum)."""

    def value(d: Any, p: Any, N: Any) -> Any:
        return req.mass * (TWO_PI * natural_frequency.expr_fn(d, p, N)) ** 2 + req.spring

    return Constraint(
        "dynamic_stiffness",
        value,
        stiffness,
        "N/m",
        ">=",
        "the fluid columns' stiffness m w_h^2 = B a^2 (1/Va + 1/Vb) plus the load's spring, at least the stiffness",
    )


def _at_case(c: Constraint, case: Any, named: bool = True) -> Constraint:
    limit = c.limit

    def value(d: Any, p: Any, N: Any) -> Any:
        return c.expr_fn(d, case.params(p), N)

    def bound(d: Any, p: Any, N: Any) -> Any:
        return limit(d, case.params(p), N) if callable(limit) else limit

    return Constraint(
        f"{c.name}[{case.name}]" if named else c.name,
        value,
        bound,
        c.unit,
        c.sense,
        f"{case.kind} case {case.name}: {c.description}",
    )
