"""The constraint registry: the named constraint type and the constraints every pump shares, written once.

A sizing problem is a tuple of :class:`Constraint`. The ones that follow from the *actuator* and not from the
pump's mechanism -- net flow at full displacement and at the amplitude the displacement actuator gives at the
duty frequency, load pressure within ``p_max``, volumetric efficiency, actuator bandwidth, hydraulic natural
frequency, the circuit's charge pressure and the retracting flow of a single rod -- are built here from a
:class:`PumpTerms`: the few things they need to know about a pump (its ideal flow at a displacement control,
its full control, its leakage coefficient and its internal volume). Each pump's registry
(:func:`vdesign.design.problem.constraint_registry` for the vane pump, :func:`vdesign.design.piston.piston_registry`
for the swashplate piston pump) takes these and adds its own mechanism's constraints, so the optimizer, the
numpy re-check and ``vdesign check`` of either pump evaluate one expression of each shared requirement.

A constraint's ``expr_fn(point, params, N)`` takes the pump's design point (any object with a ``bore``
attribute), the symbolic requirement values :class:`vdesign.design.problem.Params` and the element count ``N``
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

from vdesign.hydraulics.circuit import required_charge_pressure
from vdesign.hydraulics.cylinder import AMBIENT_PRESSURE, hydraulic_natural_frequency
from vdesign.pumps.losses import volumetric_efficiency
from vdesign.symbolic import math_for

if TYPE_CHECKING:
    from vdesign.design.requirements import Requirements

TWO_PI = 2.0 * np.pi

__all__ = [
    "Constraint",
    "Expr",
    "PumpTerms",
    "UNIT_FACTOR",
    "side_volumes",
    "peak_load_force",
    "side_load_forces",
    "required_charge_at",
    "charge_at",
    "stator_gain",
    "shared_constraints",
    "circuit_constraints",
]

#: Display units of constraints and objectives: factor from SI.
UNIT_FACTOR: dict[str, float] = {
    "L/min": 6e4,
    "bar": 1e-5,
    "mm": 1e3,
    "%": 100.0,
    "N": 1.0,
    "Hz": 1.0,
    "m/s": 1.0,
    "MPa": 1e-6,
    "MPa m/s": 1e-6,
    "g": 1e3,
    "cm^3": 1e6,
    "J": 1.0,
    "N m": 1.0,
    "rpm": 60.0 / TWO_PI,
    "deg": 180.0 / np.pi,
    "-": 1.0,
}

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
        Display unit (a key of :data:`UNIT_FACTOR`).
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
        """Factor from SI to :attr:`unit`."""
        return UNIT_FACTOR[self.unit]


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


def peak_load_force(req: Requirements, p: Any) -> Any:
    """Peak force of the duty sine, ``a sqrt((k - m w^2)^2 + (b w)^2) + F_c`` [N] (closed form; either sign)."""
    ns = math_for(p.frequency, p.amplitude, req.mass, req.viscous, req.spring)
    w = TWO_PI * p.frequency
    return p.amplitude * ns.sqrt((req.spring - req.mass * w**2) ** 2 + (req.viscous * w) ** 2) + req.coulomb


def side_load_forces(req: Requirements, p: Any) -> tuple[Any, Any]:
    """Peak push (side A) and pull (side B) of the load on the duty [N], both positive.

    Without ``[[load.profile]]`` both are :func:`peak_load_force` (a sine demands both). With profiles they are
    the whole load's sampled peaks ``req.profile_push``, ``req.profile_pull``
    (:func:`vdesign.design.requirements.duty_side_forces`) at the study's duty, moved with the parameters ``p`` as
    the sine's closed form moves (``+ peak_load_force(p) - peak_load_force(nominal)``), so the sensitivities to the
    duty's amplitude and frequency stay those of the sine.
    """
    peak = peak_load_force(req, p)
    if math.isnan(req.profile_push):
        return peak, peak
    shift = peak - peak_load_force(req, req)
    return req.profile_push + shift, req.profile_pull + shift


def required_charge_at(req: Requirements, bore: Any, side_volume: Any, p: Any) -> Any:
    """Least charge pressure of the circuit for the duty [Pa] (``required_charge_pressure`` of the circuit).

    Peak push and pull are :func:`side_load_forces` (the sine's :func:`peak_load_force` on both sides without
    load profiles), the piston speed ``a 2 pi f``; ``side_volume`` is the mean of :func:`side_volumes`.
    """
    a_a, a_b = req.areas(bore)
    push, pull = side_load_forces(req, p)
    return required_charge_pressure(
        req.circuit,
        vapour_pressure=req.vapour_pressure,
        margin=req.circuit.margin,
        area_a=a_a,
        area_b=a_b,
        side_volume=side_volume,
        amplitude=p.amplitude,
        peak_push=push,
        peak_pull=pull,
        peak_velocity=p.amplitude * TWO_PI * p.frequency,
        bulk_modulus=req.bulk_modulus,
        stroke=req.stroke,
    )


def charge_at(req: Requirements, bore: Any, side_volume: Any, p: Any) -> Any:
    """The charge pressure the circuit runs at [Pa]: the study's, or the design output :func:`required_charge_at`."""
    if req.circuit.charge_pressure is not None:
        return req.circuit.charge_pressure + 0.0 * bore
    return required_charge_at(req, bore, side_volume, p)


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

    def ideal(d: Any, N: Any) -> Any:
        return pump.flow(d, pump.control(d), N)

    def net_flow(d: Any, p: Any, N: Any) -> Any:
        return ideal(d, N) - pump.leakage(d, p, N) * p.max_pressure

    def demand(d: Any, p: Any, N: Any) -> Any:  # extending: the cap side (A) takes the pump's flow
        return (1.0 + req.flow_margin) * p.amplitude * req.areas(d.bore)[0] * TWO_PI * p.frequency

    def stator_flow(d: Any, p: Any, N: Any) -> Any:
        offset = pump.control(d)
        if req.stator_damping is not None:
            offset = stator_gain(p.frequency, req.stator_bandwidth, req.stator_damping) * offset
        if req.stator_rate_limit is not None:
            ns = math_for(offset)
            offset = ns.minimum(offset, req.stator_rate_limit / (TWO_PI * p.frequency))
        return pump.flow(d, offset, N) - pump.leakage(d, p, N) * p.max_pressure

    def load_pressure(d: Any, p: Any, N: Any) -> Any:
        # peak of F = m x'' + b x' + k x on x = a sin(w t), closed form, plus Coulomb friction, on the side that
        # carries it: pushing on the cap side A against the charge on B, pulling on the annulus B against the
        # charge on A (p_a a_a - p_b a_b - p_amb (a_a - a_b) = F, the low side at the charge pressure p_c); with
        # [[load.profile]] the push and pull are the whole load's peaks along the duty (side_load_forces)
        ns = math_for(d.bore, p.frequency, p.amplitude)
        a_a, a_b = req.areas(d.bore)
        if math.isnan(req.profile_push):
            peak = peak_load_force(req, p)
            if not req.single_rod:
                return peak / a_a
            charge = charge_at(req, d.bore, _mean_side(req, pump, d, N), p)
            unequal = (charge - AMBIENT_PRESSURE) * (a_a - a_b)
            return ns.maximum((peak - unequal) / a_a, (peak + unequal) / a_b)
        push, pull = side_load_forces(req, p)
        unequal = 0.0
        if req.single_rod:
            unequal = (charge_at(req, d.bore, _mean_side(req, pump, d, N), p) - AMBIENT_PRESSURE) * (a_a - a_b)
        return ns.maximum((push - unequal) / a_a, (pull + unequal) / a_b)

    def eta_v(d: Any, p: Any, N: Any) -> Any:
        return volumetric_efficiency(ideal(d, N), pump.leakage(d, p, N), p.max_pressure)

    def f_h(d: Any, p: Any, N: Any) -> Any:
        a_a, a_b = req.areas(d.bore)
        if req.circuit.kind == "closed":
            side = _mean_side(req, pump, d, N)
            return hydraulic_natural_frequency(req.bulk_modulus, a_a, req.mass, side, side) / TWO_PI
        # a charged circuit holds the low side at the supply: only the loaded chamber is a spring (the stiffer
        # of the two sides is not counted: the smaller of B a_i^2 / (m V_i), Merritt 1967 eq 6-45 with one side)
        ns = math_for(d.bore, pump.control(d))
        va, vb = side_volumes(req, d.bore, pump.internal_volume(d, N))
        k = ns.minimum(a_a**2 / va, a_b**2 / vb)
        return ns.sqrt(req.bulk_modulus * k / req.mass) / TWO_PI

    return {
        "net_flow": Constraint(
            "net_flow",
            net_flow,
            demand,
            "L/min",
            ">=",
            f"ideal flow at {control} ({pump.flow_source}) less leakage at p_max covers (1 + margin) a A_a 2 pi f "
            "(A_a: the cap side, which takes the extending flow)",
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
            "peak load pressure of the duty sine, a sqrt((k - m w^2)^2 + (b w)^2) + F_c over A, within p_max",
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
    design output :func:`required_charge_at`) and ``net_flow_retract`` for a single rod."""
    out: tuple[Constraint, ...] = ()
    if req.circuit.charge_pressure is not None:
        out = (
            Constraint(
                "charge_pressure",
                lambda d, p, N: charge_at(req, d.bore, _mean_side(req, pump, d, N), p),
                lambda d, p, N: required_charge_at(req, d.bore, _mean_side(req, pump, d, N), p),
                "bar",
                ">=",
                f"the {req.circuit.kind} circuit's charge keeps the low side >= vapour pressure + margin over the "
                "duty (vdesign.hydraulics.circuit.required_charge_pressure)",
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
