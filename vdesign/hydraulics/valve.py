"""Four-way proportional spool valve: spool dynamics, metering-edge flows, throttling loss, sizing.

The valve is the baseline that pump (displacement) control is compared against: it meters flow from a
constant-pressure supply by throttling, and every metering edge dissipates ``Q * dp``.

Sign conventions (velocity-control paper Fig. 4): for a positive spool position ``x_v > 0`` the edges P->A and B->T open
(the piston extends); for ``x_v < 0`` the edges P->B and A->T open. Every edge flow is signed positive in its
nominal direction (P->A, A->T, P->B, B->T); a reversed drop gives a negative flow. ``Q_A`` and ``Q_B`` are the
net flows *into* chambers A and B (velocity-control paper eqs 27-28).

Every function here is written with :func:`vdesign.symbolic.math_for`, so it evaluates on floats, numpy
arrays and CasADi ``SX``/``MX`` alike.

Examples
--------
>>> valve = Valve()
>>> round(valve.flow_coefficient * 1e3, 4)  # C_d w [mm] from 10 L/min at 35 bar per land, oil
3.6732
>>> q = valve_flows(valve.stroke, 71e5 + 101325.0, 101325.0, 36e5 + 101325.0, 101325.0, valve, 850.0)
>>> round(float(q.q_a) * 60e3, 3)  # full command, 35 bar across P->A: the rated flow [L/min]
10.0

References
----------
Full records, with DOIs where they exist: ``docs/references.md``.

.. [1] *The Velocity Control of the Electro-Hydraulic Servo System*, cited by title: the spool (eqs 20-22),
   the metering edges (eqs 23-28), the sign conventions (Fig. 4).
.. [2] H. E. Merritt, *Hydraulic Control Systems*, Wiley, 1967: the orifice law (eq 3-3), valve lap (sec. 5.2), the
   throttling loss (sec. 5.5).
.. [3] Moog, "Electrohydraulic valves... a technical look" and D633/D661 data: the rating at 70 bar valve drop, the
   default size and response.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

from vdesign.symbolic import math_for

__all__ = [
    "Valve",
    "ValveFlows",
    "ValvePowers",
    "flow_coefficient_from_rating",
    "orifice_flow",
    "land_openings",
    "valve_flows",
    "throttling_power",
    "spool_acceleration",
    "RATED_DROP_PER_LAND",
]

#: Catalogue rating condition [Pa]: servo and servo-proportional valves are rated at 35 bar (500 psi) per
#: metering land, i.e. 70 bar (1000 psi) across the whole valve, two lands in series (Moog, "Electrohydraulic
#: valves... a technical look", valve sizing: "rated flow at 1000 psi valve drop for servovalves"; Moog D661
#: data: "rated flow at dp_N = 35 bar (500 psi) per land").
RATED_DROP_PER_LAND = 35e5


@dataclass(frozen=True)
class Valve:
    """A 4-way proportional spool valve (velocity-control paper sec. 3.2).

    Parameters
    ----------
    rated_flow : float
        Catalogue rated flow through one metering land at full command and ``rated_pressure_drop`` [m^3/s].
        Default 10 L/min, the size of a small direct-operated NG6 valve (Moog D633/D661 families list 5, 10,
        20, 40 L/min).
    rated_pressure_drop : float
        Pressure drop per metering land at which ``rated_flow`` is quoted [Pa]; default 35 bar per land
        (70 bar total valve drop), :data:`RATED_DROP_PER_LAND`. Some proportional-valve catalogues quote
        10 bar per edge instead: pass that value.
    rated_density : float
        Density of the rating fluid [kg/m^3]; catalogues rate with mineral oil (ISO VG 32 at 40 degC,
        850 kg/m^3, as :mod:`vdesign.fluids`). The valve's geometry (``C_d w``) follows; a water circuit then
        passes ``sqrt(850/998)`` of the rated flow at the same drop.
    stroke : float
        Spool stroke limit ``|x_v| <= stroke`` [m]. Default 0.5 mm. With the flow coefficient derived from the
        rating, the flow characteristic depends only on the normalised spool position, so the stroke only
        scales the underlap and the spool state.
    underlap : float
        Underlap of each metering land [m]; 0 for a critically lapped (zero-lapped) valve, the default.
        A negative value is an overlap (dead band).
    leakage_opening : float
        Equivalent opening always present on every land [m], a simple model of radial-clearance leakage of a
        closed land (0 by default).
    natural_frequency : float
        Spool natural frequency ``w_n`` [rad/s] (velocity-control paper eq 21). Default ``2*pi*50``: with ``damping``
        0.7 the 10-90 % rise time is about 6.8 ms, like the 6.5 ms 0-100 % response time of a Moog D661.
    damping : float
        Spool damping ratio ``zeta`` [-] (velocity-control paper eq 21); default 0.7.
    transition_pressure : float
        Pressure drop below which an edge flow follows the laminar (smoothed) law [Pa]; see
        :func:`orifice_flow`. Default 0.1 bar, below 0.2 % of the rated drop.
    open_centre : bool
        When True the valve is the open-centre valve of velocity-control paper eqs 23-26: the underlap equals the
        stroke, so at centre every land is half open and full stroke opens a metering land to ``x_vmax = 2 * stroke``
        while closing its opposite. ``underlap`` is then ignored.
    """

    rated_flow: float = 10.0 / 60e3
    rated_pressure_drop: float = RATED_DROP_PER_LAND
    rated_density: float = 850.0
    stroke: float = 0.5e-3
    underlap: float = 0.0
    leakage_opening: float = 0.0
    natural_frequency: float = 2.0 * math.pi * 50.0
    damping: float = 0.7
    transition_pressure: float = 1e4
    open_centre: bool = False

    def __post_init__(self) -> None:
        for name in ("rated_flow", "rated_pressure_drop", "rated_density", "stroke", "natural_frequency"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"valve {name} must be positive, got {getattr(self, name)!r}")
        if not self.damping > 0.0:
            raise ValueError(f"valve damping must be positive, got {self.damping!r}")
        if not self.transition_pressure > 0.0:
            raise ValueError(f"valve transition_pressure must be positive, got {self.transition_pressure!r}")
        if self.leakage_opening < 0.0:
            raise ValueError(f"valve leakage_opening must not be negative, got {self.leakage_opening!r}")
        if not self.open_centre and self.underlap <= -self.stroke:
            raise ValueError("valve overlap must be smaller than the stroke, or the valve never opens")

    @property
    def lap(self) -> float:
        """Effective underlap of each land [m] (the stroke for the open-centre valve)."""
        return self.stroke if self.open_centre else self.underlap

    @property
    def max_opening(self) -> float:
        """Opening of a metering land at full command [m] (``x_vmax`` of velocity-control paper eqs 23-26 when
        open-centre)."""
        return self.stroke + self.lap + self.leakage_opening

    @property
    def flow_coefficient(self) -> float:
        """``C_d w`` [m]: discharge coefficient times port width, from the catalogue rating."""
        return flow_coefficient_from_rating(
            self.rated_flow, self.rated_pressure_drop, self.max_opening, self.rated_density
        )


def flow_coefficient_from_rating(
    rated_flow: float, rated_pressure_drop: float, max_opening: float, density: float
) -> float:
    """Discharge coefficient times port width ``C_d w`` of a spool valve from its catalogue rating.

    Parameters
    ----------
    rated_flow : float
        Rated flow at full opening [m^3/s].
    rated_pressure_drop : float
        Pressure drop *per metering land* at which the rating holds [Pa] (half the total valve drop: 35 bar
        per land for the usual 70 bar rating).
    max_opening : float
        Land opening at full command [m].
    density : float
        Density of the rating fluid [kg/m^3].

    Returns
    -------
    float
        ``C_d w`` [m].

    Notes
    -----
    From the turbulent orifice law (velocity-control paper eq 24 at full opening): ``Q_n = C_d w x_max sqrt(2 dp_n /
    rho)``, so ``C_d w = Q_n / (x_max sqrt(2 dp_n / rho))``.

    Examples
    --------
    >>> round(flow_coefficient_from_rating(10 / 60e3, 35e5, 1e-3, 850.0) * 1e3, 5)
    1.83658
    """
    return rated_flow / (max_opening * math.sqrt(2.0 * rated_pressure_drop / density))


def orifice_flow(effective_area: Any, dp: Any, density: float, transition_pressure: float = 1e4) -> Any:
    """Signed turbulent orifice flow with a laminar region around zero drop.

    Parameters
    ----------
    effective_area : float, array or CasADi expression
        Discharge coefficient times flow area ``C_d A = C_d w x`` [m^2], not negative.
    dp : float, array or CasADi expression
        Pressure drop in the nominal flow direction, upstream minus downstream [Pa].
    density : float
        Fluid density [kg/m^3].
    transition_pressure : float
        ``p_tr`` [Pa]: for ``|dp| >= p_tr`` the flow is exactly turbulent; below it a cubic in ``dp``.

    Returns
    -------
    float, array or CasADi expression
        Volume flow in the nominal direction [m^3/s] (negative when ``dp < 0``).

    Notes
    -----
    Turbulent sharp-edged orifice (velocity-control paper eqs 23-26; Merritt, Hydraulic Control Systems, 1967, eq 3-3):
    ``Q = C_d A sqrt(2 |dp| / rho) sign(dp)``. Its slope is infinite at ``dp = 0``, which stalls Newton
    iterations and makes the linearisation of a closed centre meaningless, so for ``|dp| < p_tr`` it is
    replaced by ``Q = C_d A sqrt(2 / rho) * dp (5 - (dp/p_tr)^2) / (4 sqrt(p_tr))``, the odd cubic that meets the
    turbulent law with equal value and slope at ``|dp| = p_tr`` (continuous first derivative); its slope at
    zero, ``5 C_d A / (2 sqrt(2 rho p_tr))`` per Pa, is finite and stands in for the laminar flow of a nearly
    closed orifice. ``Q * dp >= 0`` everywhere, so the throttling loss is never negative.

    Examples
    --------
    >>> round(float(orifice_flow(1e-6, 1e6, 850.0)) * 1e6, 3)  # 1 mm^2 at 10 bar, oil [cm^3/s]
    48.507
    >>> float(orifice_flow(1e-6, -1e6, 850.0)) < 0.0
    True
    >>> float(orifice_flow(1e-6, 0.0, 850.0))
    0.0
    """
    ns = math_for(effective_area, dp)
    magnitude = ns.abs(dp)
    # max() keeps the unused turbulent branch (and its derivative) finite at dp = 0 for CasADi's if_else
    turbulent = ns.sqrt(ns.maximum(magnitude, transition_pressure)) * ns.where(dp >= 0.0, 1.0, -1.0)
    ratio = dp / transition_pressure
    laminar = dp * (5.0 - ratio * ratio) / (4.0 * math.sqrt(transition_pressure))
    shape = ns.where(magnitude >= transition_pressure, turbulent, laminar)
    return effective_area * math.sqrt(2.0 / density) * shape


def land_openings(x_v: Any, valve: Valve) -> tuple[Any, Any, Any, Any]:
    """Openings of the four metering lands for a spool position.

    Parameters
    ----------
    x_v : float, array or CasADi expression
        Spool position from centre [m]; clipped to ``+-valve.stroke``.
    valve : Valve
        The valve.

    Returns
    -------
    tuple
        Openings of the lands P->A, A->T, P->B, B->T [m], each ``>= leakage_opening``.

    Notes
    -----
    An underlapped land of underlap ``u`` opens ``max(+-x_v + u, 0)`` (Merritt 1967, sec. 5.2); ``u = 0`` is
    the critically lapped valve, ``u = stroke`` the open-centre valve of velocity-control paper eqs 23-26 with the
    paper's spool coordinate ``x_v,paper = x_v + stroke`` and ``x_vmax = 2 stroke``: P->A (eq 24) ``x_v,paper``, A->T
    (eq 23) ``x_vmax - x_v,paper``, P->B (eq 25) ``x_vmax - x_v,paper``, B->T (eq 26) ``x_v,paper``.

    Examples
    --------
    >>> [round(float(o) * 1e3, 3) for o in land_openings(0.2e-3, Valve())]
    [0.2, 0.0, 0.0, 0.2]
    >>> [round(float(o) * 1e3, 3) for o in land_openings(0.2e-3, Valve(open_centre=True))]
    [0.7, 0.3, 0.3, 0.7]
    """
    ns = math_for(x_v)
    x = ns.minimum(ns.maximum(x_v, -valve.stroke), valve.stroke)
    lap = valve.lap
    leak = valve.leakage_opening
    forward = ns.maximum(x + lap, 0.0) + leak
    backward = ns.maximum(lap - x, 0.0) + leak
    return forward, backward, backward, forward


class ValveFlows(NamedTuple):
    """Flows through a 4-way valve [m^3/s]; edge flows signed in their nominal direction."""

    q_pa: Any
    """P -> A (velocity-control paper eq 24)."""
    q_at: Any
    """A -> T (velocity-control paper eq 23)."""
    q_pb: Any
    """P -> B (velocity-control paper eq 25)."""
    q_bt: Any
    """B -> T (velocity-control paper eq 26)."""
    q_a: Any
    """Net flow into chamber A, ``q_pa - q_at`` (velocity-control paper eq 27)."""
    q_b: Any
    """Net flow into chamber B, ``q_pb - q_bt`` (velocity-control paper eq 28)."""
    q_supply: Any
    """Drawn from the supply port P, ``q_pa + q_pb``."""
    q_return: Any
    """Returned to the tank port T, ``q_at + q_bt``."""


def valve_flows(x_v: Any, p_s: Any, p_t: Any, p_a: Any, p_b: Any, valve: Valve, density: float) -> ValveFlows:
    """Flows through the four metering lands of a 4-way valve (velocity-control paper eqs 23-28).

    Parameters
    ----------
    x_v : float, array or CasADi expression
        Spool position from centre [m] (positive opens P->A and B->T).
    p_s, p_t : float, array or CasADi expression
        Supply and tank (return) pressure [Pa].
    p_a, p_b : float, array or CasADi expression
        Chamber pressures at ports A and B [Pa].
    valve : Valve
        The valve.
    density : float
        Density of the working fluid [kg/m^3].

    Returns
    -------
    ValveFlows
        Edge flows, net chamber flows, supply and return flows [m^3/s].

    Notes
    -----
    Each edge obeys :func:`orifice_flow` with ``C_d A = C_d w x_land`` (``C_d w`` from the rating,
    :attr:`Valve.flow_coefficient`) and the land openings of :func:`land_openings`. For a critically lapped
    valve with ``x_v > 0`` only P->A and B->T are open (plus leakage); for ``x_v < 0`` only P->B and A->T.

    Examples
    --------
    >>> q = valve_flows(-0.5e-3, 71e5, 1e5, 1e5, 36e5, Valve(), 850.0)
    >>> round(float(q.q_b) * 60e3, 3), round(float(q.q_a) * 60e3, 3)
    (10.0, 0.0)
    """
    cdw = valve.flow_coefficient
    o_pa, o_at, o_pb, o_bt = land_openings(x_v, valve)
    p_tr = valve.transition_pressure
    q_pa = orifice_flow(cdw * o_pa, p_s - p_a, density, p_tr)
    q_at = orifice_flow(cdw * o_at, p_a - p_t, density, p_tr)
    q_pb = orifice_flow(cdw * o_pb, p_s - p_b, density, p_tr)
    q_bt = orifice_flow(cdw * o_bt, p_b - p_t, density, p_tr)
    return ValveFlows(q_pa, q_at, q_pb, q_bt, q_pa - q_at, q_pb - q_bt, q_pa + q_pb, q_at + q_bt)


class ValvePowers(NamedTuple):
    """Power dissipated by throttling at each metering land [W] (each ``Q * dp >= 0``)."""

    p_pa: Any
    p_at: Any
    p_pb: Any
    p_bt: Any
    total: Any


def throttling_power(flows: ValveFlows, p_s: Any, p_t: Any, p_a: Any, p_b: Any) -> ValvePowers:
    """Throttling loss ``Q * dp`` at each metering land.

    Parameters
    ----------
    flows : ValveFlows
        From :func:`valve_flows` at the same pressures.
    p_s, p_t, p_a, p_b : float, array or CasADi expression
        Supply, tank and chamber pressures [Pa].

    Returns
    -------
    ValvePowers
        Loss per land and their sum [W].

    Notes
    -----
    The loss of an orifice is the flow times the drop across it (Merritt 1967, sec. 5.5). Summed over the
    four lands, and since ``q_supply - q_return = q_a + q_b``, the identity
    ``(p_s - p_t) q_supply = total + (p_a - p_t) q_a + (p_b - p_t) q_b`` holds at every instant: the supply's
    hydraulic power (relative to tank) is the throttling loss plus the hydraulic power delivered to the
    ports (relative to tank).

    Examples
    --------
    >>> q = valve_flows(0.5e-3, 71e5, 1e5, 36e5, 1e5, Valve(), 850.0)
    >>> round(float(throttling_power(q, 71e5, 1e5, 36e5, 1e5).p_pa), 1)  # 10 L/min across 35 bar [W]
    583.3
    """
    p_pa = flows.q_pa * (p_s - p_a)
    p_at = flows.q_at * (p_a - p_t)
    p_pb = flows.q_pb * (p_s - p_b)
    p_bt = flows.q_bt * (p_b - p_t)
    return ValvePowers(p_pa, p_at, p_pb, p_bt, p_pa + p_at + p_pb + p_bt)


def spool_acceleration(x_v: Any, v_v: Any, command: Any, valve: Valve) -> Any:
    """Spool acceleration of the second-order spool model (velocity-control paper eqs 20-22).

    Parameters
    ----------
    x_v : float, array or CasADi expression
        Spool position from centre [m].
    v_v : float, array or CasADi expression
        Spool velocity [m/s].
    command : float, array or CasADi expression
        Normalised valve command ``u`` [-]; saturated to ``[-1, 1]`` (the amplifier's range).
    valve : Valve
        The valve.

    Returns
    -------
    float, array or CasADi expression
        ``d v_v / dt`` [m/s^2].

    Notes
    -----
    velocity-control paper eq 21: ``x_v'' + 2 zeta w_n x_v' + w_n^2 x_v = w_n^2 k_v u`` with the valve gain ``k_v =
    stroke`` per unit command, so full command holds the spool at its stroke limit; the transfer function is eq 22. The
    stroke limit itself is applied where the spool meters flow (:func:`land_openings` clips ``x_v``), which
    covers the few per cent of overshoot at ``zeta = 0.7``.

    Examples
    --------
    >>> valve = Valve()
    >>> float(spool_acceleration(valve.stroke, 0.0, 1.0, valve))  # at rest at full command
    0.0
    """
    ns = math_for(x_v, v_v, command)
    u = ns.minimum(ns.maximum(command, -1.0), 1.0)
    wn = valve.natural_frequency
    return wn * wn * (valve.stroke * u - x_v) - 2.0 * valve.damping * wn * v_v
