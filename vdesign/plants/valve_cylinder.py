"""Valve-controlled cylinder: the throttling baseline pump control is measured against (velocity-control paper sec. 3).

A 4-way proportional valve (:mod:`vdesign.hydraulics.valve`) fed by a constant-pressure supply
(:mod:`vdesign.hydraulics.supply`) meters flow into the same cylinder and load as the pump plant
(:mod:`vdesign.plants.pump_cylinder`).

States ``[spool, spool_rate, position, velocity, pressure_a, pressure_b]`` plus ``[supply_pressure]`` for the
``"relief"`` supply. Input ``u``: the normalised valve command in ``[-1, 1]`` (saturated inside ``f``);
full command holds the spool at its stroke.

Model:

- spool: ``x_v'' + 2 zeta w_n x_v' + w_n^2 x_v = w_n^2 k_v u`` (velocity-control paper eqs 20-22);
- valve: the four metering edges with the signed orifice law (velocity-control paper eqs 23-28, generalised);
- chambers: ``dP/dt = g(P) B/V (Q - dV/dt)`` (velocity-control paper eqs 29-30 = thesis eq 4-3) with the cavitation
  factor, by :func:`vdesign.hydraulics.cylinder.pressure_rates`; each edge passes mass at its upstream density and
  ``Q`` is the flow in at the chamber's density (:mod:`vdesign.hydraulics.density`, as the pump plant);
- piston: ``m dv/dt = P_a a_a - P_b a_b - p_amb (a_a - a_b) - F_load + F_stop`` (velocity-control paper eq 31, thesis eq
  4-1; load of :func:`vdesign.hydraulics.load.load_forces`, spring = velocity-control paper eq 32);
- supply (``"relief"``): ``(V_s/B) dp_s/dt = (rho_t/rho_s) Q_pump - Q_relief - Q_P`` (the pump fills at the
  tank's density).

Examples
--------
>>> p = thesis_params()
>>> x0 = VALVE_CYLINDER.initial_state(p)
>>> VALVE_CYLINDER.state_names(p)
('spool', 'spool_rate', 'position', 'velocity', 'pressure_a', 'pressure_b')
>>> dx = VALVE_CYLINDER.f(0.0, x0, 1.0, p)
>>> round(float(dx[1]), 1)  # spool accelerates towards full stroke: w_n^2 * stroke [m/s^2]
49.3
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from vdesign import glossary
from vdesign.fluids import preset
from vdesign.hydraulics.air import EntrainedAir
from vdesign.hydraulics.cylinder import (
    AMBIENT_PRESSURE,
    Cylinder,
    cavitation_factor,
    chamber_volumes,
    end_stop_force,
    hydraulic_natural_frequency,
    piston_force,
    pressure_rates,
    vapour_relaxation,
)
from vdesign.hydraulics.density import density_ratio, enthalpy, tangent_modulus, upstream_mass_flow
from vdesign.hydraulics.load import Load, load_forces
from vdesign.hydraulics.supply import (
    Supply,
    SupplyFluid,
    load_sensing_pressure,
    pump_delivery,
    relief_flow,
    supply_powers,
    supply_pressure_rate,
)
from vdesign.hydraulics.valve import (
    Valve,
    ValvePowers,
    land_openings,
    spool_acceleration,
    valve_flows,
)
from vdesign.plants import Plant, vector
from vdesign.symbolic import math_for

__all__ = [
    "ValveCylinderParams",
    "VALVE_CYLINDER",
    "POWER_TERMS",
    "THROTTLE_TERMS",
    "DriveCheck",
    "check_drive",
    "size_baseline",
    "valve_bandwidth",
    "VALVE_BANDWIDTH_RATIO",
    "size_load_sensing",
    "peak_supply_flow",
    "load_demand",
    "flow_gain",
    "command_for_flow",
    "jerk_input_gains",
    "thesis_params",
    "from_pump_params",
]

#: Throttling losses of the four metering edges [W].
THROTTLE_TERMS = ("throttle_pa", "throttle_at", "throttle_pb", "throttle_bt")

#: Names of :func:`power_terms` [W]. Over any interval they balance as
#: ``supply_shaft = pump_loss + precompression + leakage + pump_drag + pump_friction + relief + supply_compression +
#: throttle_pa + throttle_at + throttle_pb + throttle_bt + compression + d(kinetic)/dt + viscous + coulomb + spring +
#: end_stop_spring + end_stop_damping + external``, and ``supply_hydraulic`` (hydraulic power into the valve's P
#: port) equals the sum of the throttle terms, ``compression`` and the mechanical terms. ``leakage``,
#: ``pump_drag`` and ``pump_friction`` are the supply pump's (zero with a lumped efficiency), named as the
#: pump-controlled plant's so the two circuits' losses line up. All hydraulic powers are relative to the tank.
POWER_TERMS = (
    "supply_shaft",
    "pump_loss",
    "precompression",
    "leakage",
    "pump_drag",
    "pump_friction",
    "pump_hydraulic",
    "relief",
    "supply_compression",
    "supply_hydraulic",
    *THROTTLE_TERMS,
    "compression",
    "viscous",
    "coulomb",
    "spring",
    "end_stop_spring",
    "end_stop_damping",
    "external",
)


@dataclass(frozen=True)
class ValveCylinderParams:
    """Parameters of the valve-controlled cylinder (numbers only).

    Parameters
    ----------
    cylinder : Cylinder
        Geometry, start volumes, end stops (shared with the pump plant).
    load : Load
        Mass, friction, spring (shared with the pump plant).
    bulk_modulus : float
        Effective bulk modulus of chambers and supply volume [Pa].
    vapour_pressure : float
        Absolute cavitation pressure [Pa].
    density : float
        Density of the working fluid [kg/m^3] (orifice flows).
    valve : Valve
        The proportional valve (default :class:`~vdesign.hydraulics.valve.Valve`: 10 L/min at 35 bar per land).
    supply : Supply
        The pressure supply (default: ideal, 70 bar gauge).
    precharge : float or None
        Absolute pressure of both chambers at ``t = 0`` [Pa]; ``None`` for the null pressure of a symmetric
        valve, ``(p_s + p_t)/2``.
    initial_position : float
        Piston position at ``t = 0`` [m] (from mid-stroke).
    cavitation_width : float
        Pressure band of the cavitation softening [Pa].
    air : EntrainedAir or None
        Entrained air: chambers and supply volume take the modulus at their own pressure
        (:func:`vdesign.hydraulics.air.chamber_bulk_modulus`); None: the constant ``bulk_modulus``.
    """

    cylinder: Cylinder
    load: Load
    bulk_modulus: float
    vapour_pressure: float
    density: float
    valve: Valve = field(default_factory=Valve)
    supply: Supply = field(default_factory=Supply)
    precharge: float | None = None
    initial_position: float = 0.0
    cavitation_width: float = 5.0e3
    air: EntrainedAir | None = None

    def __post_init__(self) -> None:
        for name in ("bulk_modulus", "density", "cavitation_width"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        if not self.initial_pressure > self.vapour_pressure:
            raise ValueError("precharge must be above the vapour pressure")
        if not self.supply.tank_pressure > self.vapour_pressure:
            raise ValueError("tank pressure must be above the vapour pressure")
        if abs(self.initial_position) >= self.cylinder.stroke / 2.0:
            raise ValueError("initial_position must lie inside the stroke")

    @property
    def initial_pressure(self) -> float:
        """Absolute chamber pressure at ``t = 0`` [Pa]."""
        if self.precharge is None:
            return 0.5 * (self.supply.pressure + self.supply.tank_pressure)
        return self.precharge

    @property
    def has_supply_state(self) -> bool:
        """True when the supply pressure is a state (the ``"relief"`` supply)."""
        return self.supply.model == "relief"


def thesis_params(**overrides: Any) -> ValveCylinderParams:
    """The thesis rig's cylinder and load with a valve instead of the pump (the efficiency baseline).

    Cylinder, load, bulk modulus and vapour pressure are those of
    :func:`vdesign.plants.pump_cylinder.thesis_params` (thesis Tables II and III, water); density of water at
    20 degC (:mod:`vdesign.fluids`); default valve and ideal supply. ``overrides`` replace fields.
    """
    from vdesign.plants.pump_cylinder import thesis_params as pump_thesis_params

    return replace(from_pump_params(pump_thesis_params(), density=preset("water").density), **overrides)


def from_pump_params(
    pump_params: Any, density: float, valve: Valve | None = None, supply: Supply | None = None
) -> ValveCylinderParams:
    """The valve-controlled twin of a pump-controlled plant: same cylinder, load and fluid.

    Parameters
    ----------
    pump_params : PumpCylinderParams
        The pump plant's parameters (cylinder, load, bulk modulus, vapour pressure, start position).
    density : float
        Fluid density [kg/m^3].
    valve, supply : optional
        Defaults as :class:`ValveCylinderParams`.
    """
    return ValveCylinderParams(
        cylinder=pump_params.cylinder,
        load=pump_params.load,
        bulk_modulus=pump_params.bulk_modulus,
        vapour_pressure=pump_params.vapour_pressure,
        density=density,
        valve=valve if valve is not None else Valve(),
        supply=supply if supply is not None else Supply(),
        initial_position=pump_params.initial_position,
        cavitation_width=pump_params.cavitation_width,
        air=pump_params.air,
    )


# ------------------------------------------------------------------------------------------ contract
def state_names(p: ValveCylinderParams) -> tuple[str, ...]:
    """State names (see module docstring)."""
    base = ("spool", "spool_rate", "position", "velocity", "pressure_a", "pressure_b")
    return base + (("supply_pressure",) if p.has_supply_state else ())


def state_scale(p: ValveCylinderParams) -> np.ndarray:
    """Typical magnitudes: spool stroke (and stroke x w_n), a tenth of the stroke, 0.1 m/s, supply pressure."""
    stroke = p.valve.stroke
    scale = [stroke, stroke * p.valve.natural_frequency, p.cylinder.stroke / 10.0, 0.1]
    scale += [p.supply.pressure, p.supply.pressure]
    if p.has_supply_state:
        scale.append(p.supply.pressure)
    return np.array(scale)


def initial_state(p: ValveCylinderParams) -> np.ndarray:
    """Spool centred, piston at rest at ``initial_position``, chambers at the precharge, supply at cracking."""
    x0 = [0.0, 0.0, p.initial_position, 0.0, p.initial_pressure, p.initial_pressure]
    if p.has_supply_state:
        x0.append(p.supply.pressure)
    return np.array(x0)


def _modulus(p: ValveCylinderParams, pressure: Any) -> Any:
    """The bulk modulus at an absolute pressure [Pa]: ``B_e(p)`` with ``air`` (as the pump plant), else constant."""
    return tangent_modulus(pressure, p.bulk_modulus, p.air)


def _terms(x: Any, u: Any, p: ValveCylinderParams, t: Any = None) -> dict[str, Any]:
    """Every intermediate quantity, once (f, outputs and power_terms all read from here)."""
    xv, vv, pos, vel, pa, pb = x[0], x[1], x[2], x[3], x[4], x[5]
    cyl, supply = p.cylinder, p.supply
    pt = supply.tank_pressure
    ns = math_for(xv, pa, pb)
    if p.has_supply_state:
        ps = x[6]
    elif supply.model == "load-sensing":  # senses the work port the spool connects to P
        ps = load_sensing_pressure(ns.where(xv >= 0.0, pa, pb), supply)
    else:
        ps = supply.pressure + 0.0 * pa
    flows = valve_flows(xv, ps, pt, pa, pb, p.valve, p.density)
    # each metering edge passes mass at its upstream density (vdesign.hydraulics.density)
    ra, rb = density_ratio(pa, p.bulk_modulus, p.air), density_ratio(pb, p.bulk_modulus, p.air)
    rs, rt = density_ratio(ps, p.bulk_modulus, p.air), density_ratio(pt + 0.0 * pa, p.bulk_modulus, p.air)
    ha, hb = enthalpy(pa, p.bulk_modulus, p.air), enthalpy(pb, p.bulk_modulus, p.air)
    hs, ht = enthalpy(ps, p.bulk_modulus, p.air), enthalpy(pt + 0.0 * pa, p.bulk_modulus, p.air)
    m_pa, m_at = upstream_mass_flow(flows.q_pa, rs, ra), upstream_mass_flow(flows.q_at, ra, rt)
    m_pb, m_bt = upstream_mass_flow(flows.q_pb, rs, rb), upstream_mass_flow(flows.q_bt, rb, rt)
    m_a, m_b = m_pa - m_at, m_pb - m_bt
    q_valve = (m_pa + m_pb) / rs  # drawn from the supply, at its density
    edge = (m_pa * (hs - ha), m_at * (ha - ht), m_pb * (hs - hb), m_bt * (hb - ht))  # m dh >= 0 each
    losses = ValvePowers(*edge, edge[0] + edge[1] + edge[2] + edge[3])
    va, vb = chamber_volumes(cyl, pos)
    ga = cavitation_factor(pa, p.vapour_pressure, p.cavitation_width, p.bulk_modulus)
    gb = cavitation_factor(pb, p.vapour_pressure, p.cavitation_width, p.bulk_modulus)
    dpa, dpb = pressure_rates(
        (ga * _modulus(p, pa), gb * _modulus(p, pb)), va, vb, m_a / ra, m_b / rb, cyl.area_a, cyl.area_b, vel
    )
    # a step that overshot below p_v would stay there (g = 0): flash back to it, as the pump plant does
    dpa = dpa + vapour_relaxation(pa, p.vapour_pressure, p.cavitation_width)
    dpb = dpb + vapour_relaxation(pb, p.vapour_pressure, p.cavitation_width)
    loads = load_forces(p.load, pos, vel, t)
    f_stop, stop_spring, stop_damping = end_stop_force(cyl, pos, vel)
    f_amb = AMBIENT_PRESSURE * (cyl.area_a - cyl.area_b)
    # velocity-control paper eq 31, thesis eq 4-1
    acc = (piston_force(cyl, pa, pb) - loads.total + f_stop) / p.load.mass
    if p.has_supply_state:
        gs = cavitation_factor(ps, p.vapour_pressure, p.cavitation_width, p.bulk_modulus)
        dps = supply_pressure_rate(ps, q_valve, supply, gs * _modulus(p, ps), rt / rs)
        q_pump = pump_delivery(ps, supply)
        q_relief = relief_flow(ps, supply)
    else:
        dps = 0.0 * ps
        q_pump = q_valve * rs / rt  # the ideal supply sweeps at the tank what the valve draws
        q_relief = 0.0 * ps
    fluid = SupplyFluid(rt, rs, hs - ht)
    return {
        "ps": ps,
        "pt": pt,
        "spool": ns.minimum(ns.maximum(xv, -p.valve.stroke), p.valve.stroke),
        "spool_acc": spool_acceleration(xv, vv, u, p.valve),
        "flows": flows,
        "losses": losses,
        "supply": supply_powers(ps, q_valve, supply, fluid),
        "m_a": m_a,
        "m_b": m_b,
        "ha": ha,
        "hb": hb,
        "ht": ht,
        "dpa": dpa,
        "dpb": dpb,
        "dps": dps,
        "q_pump": q_pump,
        "q_relief": q_relief,
        "loads": loads,
        "stop_spring": stop_spring,
        "stop_damping": stop_damping,
        "f_amb": f_amb,
        "acc": acc,
    }


def f(t: Any, x: Any, u: Any, p: ValveCylinderParams) -> Any:
    """State derivative of the valve-controlled cylinder (module docstring; velocity-control paper eqs 20-32)."""
    tm = _terms(x, u, p, t)
    rates = [x[1], tm["spool_acc"], x[3], tm["acc"], tm["dpa"], tm["dpb"]]
    if p.has_supply_state:
        rates.append(tm["dps"])
    return vector(rates)


def outputs(x: Any, u: Any, p: ValveCylinderParams, t: Any = None) -> dict[str, Any]:
    """Named outputs [SI].

    The standard outputs (``offset`` is the metering spool position, clipped to the stroke, and
    ``pump_flow`` the supply pump's delivery) plus ``spool``, ``supply_pressure``, ``supply_flow`` (into the
    P port), ``return_flow``, ``flow_a``, ``flow_b``, ``relief_flow``, the edge flows ``flow_pa`` ...
    ``flow_bt``, the edge throttling powers ``throttle_pa`` ... ``throttle_bt`` and ``throttle_power``,
    ``supply_shaft_power``, ``kinetic_energy`` and ``spring_energy`` (and ``load_force``, opposing +x, when the load
    has profiles; ``t`` [s] for time ones).
    """
    tm = _terms(x, u, p, t)
    q, loss = tm["flows"], tm["losses"]
    return {
        "position": x[2],
        "velocity": x[3],
        "acceleration": tm["acc"],
        "offset": tm["spool"],
        "pressure_a": x[4],
        "pressure_b": x[5],
        "pump_flow": tm["q_pump"],
        "spool": x[0],
        "supply_pressure": tm["ps"],
        "supply_flow": q.q_supply,
        "return_flow": q.q_return,
        "flow_a": q.q_a,
        "flow_b": q.q_b,
        "relief_flow": tm["q_relief"],
        "flow_pa": q.q_pa,
        "flow_at": q.q_at,
        "flow_pb": q.q_pb,
        "flow_bt": q.q_bt,
        "throttle_pa": loss.p_pa,
        "throttle_at": loss.p_at,
        "throttle_pb": loss.p_pb,
        "throttle_bt": loss.p_bt,
        "throttle_power": loss.total,
        "supply_shaft_power": tm["supply"].shaft,
        "kinetic_energy": 0.5 * p.load.mass * x[3] * x[3],
        "spring_energy": 0.5 * p.load.spring * x[2] * x[2] + p.load.preload * x[2],
        **({"load_force": tm["loads"].external} if p.load.profiles else {}),
    }


def power_terms(x: Any, u: Any, p: ValveCylinderParams, t: Any = None) -> dict[str, Any]:
    """Instantaneous powers [W] named in :data:`POWER_TERMS` (hydraulic powers relative to tank, ``p_t``).

    ``supply_shaft = max(pump_hydraulic, 0)/eta`` and ``pump_loss = supply_shaft - pump_hydraulic`` with a lumped
    efficiency, or ``supply_shaft = max(pump_hydraulic, 0) + leakage + pump_drag + pump_friction`` with the
    supply pump's loss model (:func:`vdesign.hydraulics.supply.supply_powers`),
    ``pump_hydraulic = (p_s - p_t) Q_pump`` (``Q_pump`` swept at the tank), and with ``m`` the mass flows (as volumes
    at the reference density) and ``h`` the fluid's ``rho_0 h(p)`` (:mod:`vdesign.hydraulics.density`, ``~ p``):
    ``precompression = pump_hydraulic - m_pump (h_s - h_t)``, ``relief = m_relief (h_s - h_t)``,
    ``supply_compression = (m_pump - m_relief - m_P)(h_s - h_t)``, ``supply_hydraulic = m_P (h_s - h_t)``;
    ``throttle_*`` ``m dh`` per metering edge; ``compression = m_a (h_a - h_t) + m_b (h_b - h_t) - ((P_a - p_t) a_a
    - (P_b - p_t) a_b) v``; the mechanical
    terms as the pump plant's; ``external = (p_amb (a_a - a_b) - p_t (a_a - a_b) - F) v`` (work on the outside
    world, the ambient terms cancel for a vented tank); ``t`` [s]: the time of a load that changes in time.
    """
    tm = _terms(x, u, p, t)
    vel = x[3]
    pt = tm["pt"]
    cyl, loads, sup, loss = p.cylinder, tm["loads"], tm["supply"], tm["losses"]
    return {
        "supply_shaft": sup.shaft,
        "pump_loss": sup.pump_loss,
        "precompression": sup.precompression,
        "leakage": sup.leakage + 0.0 * vel,
        "pump_drag": sup.drag + 0.0 * vel,
        "pump_friction": sup.friction + 0.0 * vel,
        "pump_hydraulic": sup.hydraulic,
        "relief": sup.relief,
        "supply_compression": sup.compression,
        "supply_hydraulic": sup.delivered,
        "throttle_pa": loss.p_pa,
        "throttle_at": loss.p_at,
        "throttle_pb": loss.p_pb,
        "throttle_bt": loss.p_bt,
        "compression": tm["m_a"] * (tm["ha"] - tm["ht"])
        + tm["m_b"] * (tm["hb"] - tm["ht"])
        - ((x[4] - pt) * cyl.area_a - (x[5] - pt) * cyl.area_b) * vel,
        "viscous": loads.viscous * vel,
        "coulomb": loads.coulomb * vel,
        "spring": loads.spring * vel,
        "end_stop_spring": tm["stop_spring"],
        "end_stop_damping": tm["stop_damping"],
        "external": (tm["f_amb"] - pt * (cyl.area_a - cyl.area_b) + loads.external) * vel,
    }


def _input_delay(p: ValveCylinderParams) -> float:
    return 0.0


def _stiffness_probes(p: ValveCylinderParams, x0: np.ndarray) -> list[np.ndarray]:
    """Spool at either end of its stroke with every metering drop at half the orifice transition pressure.

    The orifice's pressure-flow slope ``dQ/dp`` is largest in the transition near a vanishing drop, so a wide-open
    valve whose chamber nears the supply (meter-in) or the tank (meter-out) is the plant's stiffest state,
    ``B/V dQ/dp`` (velocity-control paper eqs 24-30); with the spool closed, as at the start, it is not seen at all.
    """
    ps, pt = p.supply.pressure, p.supply.tank_pressure
    drop = 0.5 * p.valve.transition_pressure
    probes = []
    for sign in (1.0, -1.0):
        xp = np.array(x0, dtype=float)
        xp[0] = sign * p.valve.stroke
        high, low = ps - drop, pt + drop
        xp[4], xp[5] = (high, low) if sign > 0 else (low, high)
        probes.append(xp)
    return probes


def _input_limit(p: ValveCylinderParams) -> float:
    return 1.0


def _timed(p: Any) -> bool:
    """Whether a load profile depends on time (the plant then takes ``t``); a module-level name, so the
    compiled loop's structure key (:func:`vdesign.codegen.structure_key`) stays stable."""
    return bool(p.load.timed)


VALVE_CYLINDER = Plant(
    name="valve-cylinder",
    f=f,
    state_names=state_names,
    state_scale=state_scale,
    initial_state=initial_state,
    outputs=outputs,
    power_terms=power_terms,
    input_delay=_input_delay,
    input_limit=_input_limit,
    stiffness_probes=_stiffness_probes,
    timed=_timed,
)


# ------------------------------------------------------------------------------------ control helpers
def flow_gain(p: ValveCylinderParams, load_pressure: float = 0.0) -> float:
    """Valve flow gain ``K_q = dQ/du`` at the null, per unit command [m^3/s].

    Parameters
    ----------
    p : ValveCylinderParams
        The plant.
    load_pressure : float
        Load pressure ``P_a - P_b`` [Pa] the gain is taken at (0: no load).

    Notes
    -----
    For a critically lapped, matched and symmetric valve on equal areas, the two metering edges in series
    share the drop, ``p_s - p_t - p_L``, equally: ``Q = C_d w x_v sqrt((p_s - p_t - p_L)/rho)`` (Merritt 1967,
    eq 5-29), with ``x_v = stroke u``. A feedforward ``u = a v_ref / K_q`` plus position feedback is the
    usual valve-cylinder controller; this gives its scale.

    Examples
    --------
    >>> p = thesis_params()
    >>> round(flow_gain(p) * 60e3, 2)  # water, 70 bar supply, 10 L/min at 35 bar per land in oil [L/min]
    9.23
    """
    head = p.supply.pressure - p.supply.tank_pressure - load_pressure
    return p.valve.flow_coefficient * p.valve.stroke * math.sqrt(max(head, 0.0) / p.density)


def command_for_flow(
    flow_a: Any, pressure_a: Any, pressure_b: Any, p: ValveCylinderParams, supply_pressure: Any = None
) -> Any:
    """Valve command that meters a desired flow into chamber A at the measured pressures (flow inversion).

    Parameters
    ----------
    flow_a : float or CasADi expression
        Desired flow into chamber A [m^3/s] (negative: out of A, the piston retracts).
    pressure_a, pressure_b : float or CasADi expression
        Measured chamber pressures [Pa].
    p : ValveCylinderParams
        The plant.
    supply_pressure : float or CasADi expression, optional
        Measured supply pressure [Pa]; default the supply's setting.

    Returns
    -------
    float or CasADi expression
        Normalised command ``u`` [-], not clipped.

    Notes
    -----
    Inverts the meter-in edge of a critically lapped valve: for ``Q_a > 0`` P->A,
    ``Q_a = C_d w x_max u sqrt(2 (p_s - P_a)/rho)``; for ``Q_a < 0`` P->B with ``Q_b = -Q_a a_b/a_a``,
    ``Q_b = -C_d w x_max u sqrt(2 (p_s - P_b)/rho)`` (velocity-control paper eqs 24-25 at ``x_v = stroke u``). A
    controller that computes a chamber flow, as the pump plant's controllers do (``Q = k_p y``), drives the valve
    through this, which cancels the valve's pressure-dependent flow gain. The drop is floored at the orifice
    transition pressure.

    Examples
    --------
    >>> p = thesis_params()
    >>> u = command_for_flow(1e-4, 36e5, 20e5, p)
    >>> x = [p.valve.stroke * u, 0.0, 0.0, 0.0, 36e5, 20e5]
    >>> round(float(VALVE_CYLINDER.outputs(x, u, p)["flow_pa"]) * 1e4, 9)
    1.0
    """
    ns = math_for(flow_a, pressure_a, pressure_b)
    ps = p.supply.pressure if supply_pressure is None else supply_pressure
    c = p.valve.flow_coefficient * p.valve.stroke * math.sqrt(2.0 / p.density)
    floor = p.valve.transition_pressure
    u_extend = flow_a / (c * ns.sqrt(ns.maximum(ps - pressure_a, floor)))
    ratio = p.cylinder.area_b / p.cylinder.area_a
    u_retract = flow_a * ratio / (c * ns.sqrt(ns.maximum(ps - pressure_b, floor)))
    return ns.where(flow_a >= 0.0, u_extend, u_retract)


def jerk_input_gains(
    position: Any, pressure_a: Any, pressure_b: Any, p: ValveCylinderParams, supply_pressure: Any = None
) -> tuple[Any, Any]:
    """``(b_+, b_-)``: piston jerk per unit valve command, extending and retracting [m/s^3].

    Parameters
    ----------
    position : float or CasADi expression
        Piston position [m] (sets the chamber volumes).
    pressure_a, pressure_b : float or CasADi expression
        Measured chamber pressures [Pa].
    p : ValveCylinderParams
        The plant (the controller's model of it).
    supply_pressure : float or CasADi expression, optional
        Measured supply pressure [Pa]; default the supply's setting.

    Returns
    -------
    tuple
        ``b_+`` for ``u > 0`` and ``b_-`` for ``u < 0``, both positive [m/s^3].

    Notes
    -----
    Differentiating the force balance (velocity-control paper eq 31) and substituting the chamber continuity
    (velocity-control paper eqs 29-30), ``m x''' = c_a Q_a + c_b Q_bo - (a_a c_a + a_b c_b) v - (friction slope) x'' - k
    v`` with ``c_i = a_i B/V_i``, ``Q_a`` the flow into A and ``Q_bo`` the flow out of B. Both metering edges of a
    critically lapped valve open with the command (velocity-control paper eqs 24-26 at ``x_v = stroke u``, spool
    dynamics left out): ``u > 0`` meters P->A and B->T, ``Q_a = u K sqrt(2 (p_s - P_a)/rho)``,
    ``Q_bo = u K sqrt(2 (P_b - p_t)/rho)`` with ``K = C_d w x_max``; ``u < 0`` meters P->B and A->T, with
    ``P_a - p_t`` and ``p_s - P_b``. Hence

    ``b_+ = K sqrt(2/rho) (c_a (r_s/r_a) sqrt(p_s - P_a) + c_b sqrt(P_b - p_t)) / m``,

    ``b_- = K sqrt(2/rho) (c_a sqrt(P_a - p_t) + c_b (r_s/r_b) sqrt(p_s - P_b)) / m``, with ``r_i`` the density at
    ``P_i`` (the meter-in edge passes mass at the supply's density, :mod:`vdesign.hydraulics.density`).

    Each edge is its own orifice: on a single-rod cylinder the flow out of the annulus is not the flow into
    the cap (the pressures settle where the two are in the area ratio, far from the equal-area null), which a
    model of one flow into A and out of B (the pump's, thesis eq 4-6) misses. The drops are floored at the
    orifice transition pressure, as in :func:`command_for_flow`.

    Examples
    --------
    >>> p = thesis_params()
    >>> null = p.initial_pressure  # (p_s + p_t)/2
    >>> b_up, b_down = jerk_input_gains(0.0, null, null, p)
    >>> # equal areas and drops at the null: b_+/b_- = (c_a r + c_b)/(c_a + c_b r), r = exp((p_s - P)/B) the
    >>> # supply's density over the chambers' (a fixed modulus), c_i ~ 1/V_i
    >>> import math
    >>> c_a, c_b = 1 / p.cylinder.volume_a0, 1 / p.cylinder.volume_b0
    >>> r = math.exp((p.supply.pressure - null) / p.bulk_modulus)
    >>> round(float(b_up / b_down) / ((c_a * r + c_b) / (c_a + c_b * r)), 9)
    1.0
    """
    ns = math_for(position, pressure_a, pressure_b)
    cyl = p.cylinder
    ps = p.supply.pressure if supply_pressure is None else supply_pressure
    pt = p.supply.tank_pressure
    va, vb = chamber_volumes(cyl, position)
    ca = cyl.area_a * p.bulk_modulus / va
    cb = cyl.area_b * p.bulk_modulus / vb
    k = p.valve.flow_coefficient * p.valve.stroke * math.sqrt(2.0 / p.density) / p.load.mass
    floor = p.valve.transition_pressure
    # the meter-in edge passes mass at the supply's density, arriving at the chamber's (meter-out leaves at its own)
    rs = density_ratio(ps + 0.0 * pressure_a, p.bulk_modulus, p.air)
    into_a, into_b = (
        rs / density_ratio(pressure_a, p.bulk_modulus, p.air),
        rs / density_ratio(pressure_b, p.bulk_modulus, p.air),
    )

    def root(dp: Any) -> Any:
        return ns.sqrt(ns.maximum(dp, floor))

    b_extend = k * (ca * into_a * root(ps - pressure_a) + cb * root(pressure_b - pt))
    b_retract = k * (ca * root(pressure_a - pt) + cb * into_b * root(ps - pressure_b))
    return b_extend, b_retract


# ------------------------------------------------------------------------------------------ diagnostics
@dataclass(frozen=True)
class DriveCheck:
    """Can this valve and supply drive the load's duty cycle? (:func:`check_drive`).

    Attributes
    ----------
    status : {"ok", "supply-pressure-too-low", "valve-too-small"}
        The first cause that fails: a supply that cannot hold the peak force whatever the valve, or a valve
        that cannot pass the peak flow at the pressure left for metering.
    needed_pressure : float
        Supply pressure above tank needed to hold the largest force with the valve wide open and no flow
        (stall) [Pa].
    available_pressure : float
        Supply pressure above tank, ``p_s - p_t`` [Pa].
    needed_flow : float
        Flow into the driving chamber at the sample that loads the valve most [m^3/s].
    available_flow : float
        Flow the valve passes at full command at that sample's force [m^3/s] (0 when stalled).
    needed_rated_flow : float
        Catalogue rating (at the valve's ``rated_pressure_drop`` per land) that would just pass every
        sample [m^3/s] (``inf`` when the supply is too low).
    rated_flow : float
        The valve's rating [m^3/s].
    worst_index : int
        Index of the sample that sets ``needed_flow`` (or ``needed_pressure`` when the supply is too low).
    message : str
        One line naming the cause with the numbers, in bar and L/min.
    """

    status: Literal["ok", "supply-pressure-too-low", "valve-too-small"]
    needed_pressure: float
    available_pressure: float
    needed_flow: float
    available_flow: float
    needed_rated_flow: float
    rated_flow: float
    worst_index: int
    message: str

    @property
    def ok(self) -> bool:
        """True when the valve and supply can drive every sample of the duty cycle."""
        return self.status == "ok"

    def to_frame(self) -> Any:
        """One-row table with glossary-style engineering-unit columns (for ``efficiency.csv``)."""
        import pandas as pd

        return pd.DataFrame(
            [
                {
                    "drive_status": self.status,
                    "needed_supply_bar": glossary.to_unit(self.needed_pressure, "_bar"),
                    "supply_bar": glossary.to_unit(self.available_pressure, "_bar"),
                    "needed_flow_L_min": glossary.to_unit(self.needed_flow, "_L_min"),
                    "valve_flow_L_min": glossary.to_unit(self.available_flow, "_L_min"),
                    "needed_rated_flow_L_min": glossary.to_unit(self.needed_rated_flow, "_L_min"),
                    "rated_flow_L_min": glossary.to_unit(self.rated_flow, "_L_min"),
                    "drive_message": self.message,
                }
            ]
        )


def load_demand(load: Load, position: Any, velocity: Any, acceleration: Any, time: Any = None) -> Any:
    """Force the actuator must exert on the load along a trajectory [N] (velocity-control paper eq 31 / thesis eq 4-1).

    Parameters
    ----------
    load : Load
        Mass and what resists it.
    position, velocity, acceleration : array
        The demanded trajectory [m], [m/s], [m/s^2].
    time : array, optional
        Its sample times [s]: needed for a load profile over time (:mod:`vdesign.load_profile`).

    Returns
    -------
    array
        ``m a + F_load(x, v)`` [N], positive in +x, from :func:`vdesign.hydraulics.load.load_forces`.

    Examples
    --------
    >>> round(float(load_demand(Load(mass=10.0, viscous=400.0), 0.0, 0.1, 2.0)), 6)
    60.0
    """
    if load.timed and time is None:
        raise ValueError("load_demand: the load changes in time; give the trajectory's sample times")
    t = None if time is None else np.asarray(time, dtype=float)
    return load.mass * np.asarray(acceleration) + load_forces(load, np.asarray(position), np.asarray(velocity), t).total


def _full_open_conductance(valve: Valve) -> float:
    """``K = C_d w x_max`` of a metering edge at full command [m^2]."""
    return valve.flow_coefficient * float(land_openings(valve.stroke, valve)[0])


def _edge_limits(force: np.ndarray, velocity: np.ndarray, cylinder: Cylinder) -> tuple[np.ndarray, ...]:
    """Per sample: driving and exhausting areas, and the force the supply must beat, all positive."""
    extend = velocity > 0.0
    extend = np.where(velocity == 0.0, force >= 0.0, extend)
    a_drive = np.where(extend, cylinder.area_a, cylinder.area_b)
    a_exhaust = np.where(extend, cylinder.area_b, cylinder.area_a)
    push = np.where(extend, force, -force)  # force in the direction of the driving chamber's push
    return a_drive, a_exhaust, push


def _compression_speed(force_rate: Any, bulk_modulus: float | None, cylinder: Cylinder, a_d: Any) -> Any:
    """Piston-speed equivalent of the chamber compression flow ``V/B |dF/dt| / (a_a + a_b) / a_d`` [m/s]."""
    if force_rate is None:
        return 0.0
    if bulk_modulus is None or not bulk_modulus > 0.0:
        raise ValueError("force_rate needs a positive bulk_modulus")
    volume = max(cylinder.volume_a0, cylinder.volume_b0)
    rate = np.abs(np.asarray(force_rate, dtype=float)) / (cylinder.area_a + cylinder.area_b)
    return volume / bulk_modulus * rate / a_d


def check_drive(
    force: Any,
    velocity: Any,
    cylinder: Cylinder,
    valve: Valve,
    supply: Supply,
    density: float,
    force_rate: Any = None,
    bulk_modulus: float | None = None,
) -> DriveCheck:
    """Say whether a valve and supply can drive a duty cycle, and if not, which one is short.

    Parameters
    ----------
    force : float or array
        Force the actuator must exert on the load at each sample, positive in +x [N]
        (e.g. :func:`load_demand`).
    velocity : float or array
        Demanded piston velocity at the same samples [m/s].
    cylinder : Cylinder
        Piston areas.
    valve : Valve
        The valve (its rating gives ``C_d w``).
    supply : Supply
        Supply pressure ``p_s`` and tank pressure ``p_t``.
    density : float
        Working-fluid density [kg/m^3].
    force_rate : float or array, optional
        ``dF/dt`` at the same samples [N/s]; with ``bulk_modulus`` it adds the flow that compresses the
        chambers, ``q_c = V/B |dF/dt| / (a_a + a_b)`` (``V`` the larger mid-stroke chamber volume), which
        dominates on a soft circuit such as the thesis rig (700 kPa, thesis Table II).
    bulk_modulus : float, optional
        Effective bulk modulus [Pa], needed with ``force_rate``.

    Returns
    -------
    DriveCheck
        Status, the needed and available pressure and flow, and a one-line message.

    Notes
    -----
    Steady flow through a critically lapped valve at full command (velocity-control paper eqs 23-28 with the full
    opening ``x_max``), extending (``v > 0``: P->A and B->T metering, areas ``a_d = a_a``, ``a_e = a_b``; retracting
    swaps them): the edges drop ``rho/2 (a_d v/K)^2`` and ``rho/2 (a_e v/K)^2`` with ``K = C_d w x_max``, so the
    force balance ``F = (p_s - p_t) a_d - rho v^2 (a_d^3 + a_e^3)/(2 K^2)`` (gauge pressures; the plant's
    ambient push on a single rod cancels the tank pressure's when the tank is vented) gives

    - stall: the supply holds the force only if ``p_s - p_t > F / a_d`` (``needed_pressure``);
    - flow: the valve passes ``Q = a_d v_max`` with ``v_max^2 = 2 K^2 (p_s - p_t - F/a_d) a_d / (rho (a_d^3 +
      a_e^3))`` (``available_flow``); the needed ``K`` scales the rated flow. For equal areas this is
      ``Q = K sqrt((p_s - p_t - p_L)/rho)`` (Merritt 1967, eq 5-29).

    Spool dynamics, compressibility and underlap are ignored: a necessary condition, not a sufficient one.

    Examples
    --------
    >>> cyl = Cylinder(283.5e-6, 283.5e-6, 0.1016, 2.7e-5, 4.2e-5)
    >>> check_drive(3000.0, 0.1, cyl, Valve(), Supply(), 998.2).status
    'supply-pressure-too-low'
    >>> check_drive(500.0, 0.9, cyl, Valve(), Supply(), 998.2).status
    'valve-too-small'
    >>> check_drive(500.0, 0.3, cyl, Valve(), Supply(), 998.2).ok
    True
    """
    force_arr = np.atleast_1d(np.asarray(force, dtype=float))
    vel_arr = np.atleast_1d(np.asarray(velocity, dtype=float))
    force_arr, vel_arr = np.broadcast_arrays(force_arr, vel_arr)
    head = supply.pressure - supply.tank_pressure
    a_d, a_e, push = _edge_limits(force_arr, vel_arr, cylinder)
    stall = push / a_d  # load pressure the driving side must hold [Pa]
    i_p = int(np.argmax(stall))
    needed_pressure = max(float(stall[i_p]), 0.0)
    speed = np.abs(vel_arr) + _compression_speed(force_rate, bulk_modulus, cylinder, a_d)
    q_need = a_d * speed
    k = _full_open_conductance(valve)
    margin = head - stall  # pressure left for metering [Pa]
    shape = (a_d**3 + a_e**3) / a_d
    if needed_pressure >= head:
        q_avail = 0.0
        return DriveCheck(
            status="supply-pressure-too-low",
            needed_pressure=needed_pressure,
            available_pressure=head,
            needed_flow=float(q_need[i_p]),
            available_flow=q_avail,
            needed_rated_flow=math.inf,
            rated_flow=valve.rated_flow,
            worst_index=i_p,
            message=(
                f"supply pressure too low: {head * 1e-5:.1f} bar above tank, the peak force "
                f"{abs(float(force_arr[i_p])):.0f} N needs {needed_pressure * 1e-5:.1f} bar at stall"
            ),
        )
    # conductance needed per sample, K^2 = rho v^2 (a_d^3 + a_e^3) / (2 a_d (head - F/a_d))
    k_need = speed * np.sqrt(density * shape / (2.0 * margin))
    q_avail = a_d * k * np.sqrt(2.0 * margin / (density * shape))
    i_q = int(np.argmax(k_need))
    needed_rated = valve.rated_flow * float(k_need[i_q]) / k
    status: Literal["ok", "valve-too-small"] = "ok" if float(k_need[i_q]) <= k else "valve-too-small"
    if status == "ok":
        message = (
            f"ok: valve passes {float(q_avail[i_q]) * 6e4:.2f} L/min where {float(q_need[i_q]) * 6e4:.2f} L/min is "
            f"needed; supply {head * 1e-5:.1f} bar above tank, {needed_pressure * 1e-5:.1f} bar to hold the peak force"
        )
    else:
        message = (
            f"valve too small: it passes {float(q_avail[i_q]) * 6e4:.2f} L/min at the "
            f"{float(margin[i_q]) * 1e-5:.1f} bar left for metering, {float(q_need[i_q]) * 6e4:.2f} L/min is needed "
            f"(rate it >= {needed_rated * 6e4:.1f} L/min at {valve.rated_pressure_drop * 1e-5:.0f} bar per land)"
        )
    return DriveCheck(
        status=status,
        needed_pressure=needed_pressure,
        available_pressure=head,
        needed_flow=float(q_need[i_q]),
        available_flow=float(q_avail[i_q]),
        needed_rated_flow=needed_rated,
        rated_flow=valve.rated_flow,
        worst_index=i_q,
        message=message,
    )


#: Valve natural frequency over the actuator's hydraulic natural frequency that :func:`size_baseline` asks for [-].
#: The closed loop is limited by its slowest element, so the valve is chosen fast enough that the actuator and
#: load set the response (Merritt, Hydraulic Control Systems, 1967: components faster than the hydraulic natural
#: frequency leave the actuator-load resonance as the limiting factor); 3 is the factor by which dynamics a
#: controller leaves out of its model must lie above the loop (Slotine & Li, Applied Nonlinear Control, 1991,
#: ch. 7), the rule :mod:`vdesign.control.tuning` applies to the spool.
VALVE_BANDWIDTH_RATIO = 3.0


def valve_bandwidth(
    cylinder: Cylinder, mass: float, bulk_modulus: float, ratio: float = VALVE_BANDWIDTH_RATIO
) -> float:
    """Least valve natural frequency for an actuator, ``ratio x w_h`` at mid-stroke [rad/s].

    ``w_h = sqrt(B/m (a_a^2/V_a + a_b^2/V_b))`` (Merritt 1967, eq 6-45, start volumes); see
    :data:`VALVE_BANDWIDTH_RATIO` for the rule.

    Examples
    --------
    >>> cyl = Cylinder(283.5e-6, 283.5e-6, 0.1016, 2.7e-5, 4.2e-5)
    >>> round(valve_bandwidth(cyl, 10.0, 7e5) / 18.5, 2)  # 3 x the thesis rig's 18.5 rad/s
    3.0
    """
    va, vb = cylinder.volume_a0 / cylinder.area_a**2, cylinder.volume_b0 / cylinder.area_b**2
    return ratio * float(hydraulic_natural_frequency(bulk_modulus, 1.0, mass, va, vb))


def size_baseline(
    force: Any,
    velocity: Any,
    cylinder: Cylinder,
    density: float,
    valve: Valve | None = None,
    supply: Supply | None = None,
    load_pressure_ratio: float = 2.0 / 3.0,
    flow_margin: float = 0.1,
    force_rate: Any = None,
    bulk_modulus: float | None = None,
    mass: float | None = None,
) -> tuple[Valve, Supply]:
    """A fairly sized valve and supply for a duty cycle (the baseline should not be a straw man).

    Parameters
    ----------
    force, velocity : float or array
        Demanded force [N] and velocity [m/s] over the duty cycle (as :func:`check_drive`).
    cylinder : Cylinder
        Piston areas.
    density : float
        Working-fluid density [kg/m^3].
    valve, supply : optional
        Templates whose other fields (dynamics, supply model, efficiency) are kept.
    load_pressure_ratio : float
        Peak load pressure over supply pressure above tank [-]. Default 2/3: the valve's maximum power point
        (Merritt 1967, sec. 5.4: load power of a valve-cylinder peaks at ``p_L = 2 p_s / 3``); Moog's sizing
        guide likewise sets the supply so that the valve drop is a third of the supply pressure.
    flow_margin : float
        Extra rated flow [-]; default 10 % (Moog sizing guide: "increase by 10 % for margin").
    force_rate, bulk_modulus : optional
        Size for the compression flow too (as :func:`check_drive`).
    mass : float, optional
        Moving mass [kg]; with ``bulk_modulus`` the valve's natural frequency is raised to
        :func:`valve_bandwidth` when the template's is lower (a valve that is fast enough, not only big enough).

    Returns
    -------
    (Valve, Supply)
        Supply pressure ``p_t + max(F/a_d) / load_pressure_ratio``; valve rating ``(1 + flow_margin)`` times
        the rating :func:`check_drive` needs at that pressure; valve natural frequency at least
        :func:`valve_bandwidth`; supply pump flow ``(1 + flow_margin)`` times :func:`peak_supply_flow`.

    Notes
    -----
    The flow rating alone does not make a valve loop track: on the thesis prototype's 5 Hz duty (100 MPa,
    w_h = 222 rad/s) a 50 Hz valve rated with the 10 % margin saturated with 18 % rms error, and rated 3 x
    larger it tracked no better (22 %); the spool's lag bounds the loop's ``lambda`` (:mod:`vdesign.control.tuning`)
    to 75 rad/s, barely above the duty's. At 3 w_h (106 Hz) the same rating tracks within 1 %.

    Examples
    --------
    >>> cyl = Cylinder(283.5e-6, 283.5e-6, 0.1016, 2.7e-5, 4.2e-5)
    >>> valve, supply = size_baseline([300.0, -300.0], [0.2, -0.2], cyl, 998.2)
    >>> round((supply.pressure - supply.tank_pressure) * 1e-5, 2), round(valve.rated_flow * 6e4, 2)
    (15.87, 14.75)
    >>> check_drive([300.0, -300.0], [0.2, -0.2], cyl, valve, supply, 998.2).ok
    True
    """
    valve = valve if valve is not None else Valve()
    supply = supply if supply is not None else Supply()
    if not 0.0 < load_pressure_ratio < 1.0:
        raise ValueError(f"load_pressure_ratio must be in (0, 1), got {load_pressure_ratio!r}")
    force_arr = np.atleast_1d(np.asarray(force, dtype=float))
    vel_arr = np.atleast_1d(np.asarray(velocity, dtype=float))
    force_arr, vel_arr = np.broadcast_arrays(force_arr, vel_arr)
    a_d, _, push = _edge_limits(force_arr, vel_arr, cylinder)
    peak = max(float(np.max(push / a_d)), 0.0)
    if peak == 0.0:
        raise ValueError("the duty cycle needs no force: nothing to size the supply against")
    head = peak / load_pressure_ratio
    sized_supply = replace(supply, pressure=supply.tank_pressure + head, compensator_pressure=None)
    check = check_drive(force_arr, vel_arr, cylinder, valve, sized_supply, density, force_rate, bulk_modulus)
    rated = (1.0 + flow_margin) * max(check.needed_rated_flow, 1e-12)
    sized_valve = replace(valve, rated_flow=rated)
    if mass is not None and bulk_modulus is not None:
        fast = valve_bandwidth(cylinder, mass, bulk_modulus)
        sized_valve = replace(sized_valve, natural_frequency=max(valve.natural_frequency, fast))
    # the supply pump covers the peak flow: a fixed pump delivers it all the time, a compensated one at most
    peak_flow = peak_supply_flow(force_arr, vel_arr, cylinder, force_rate, bulk_modulus)
    sized_supply = replace(sized_supply, pump_flow=(1.0 + flow_margin) * peak_flow)
    return sized_valve, sized_supply


def size_load_sensing(
    force: Any,
    velocity: Any,
    cylinder: Cylinder,
    density: float,
    valve: Valve,
    supply: Supply,
    flow_margin: float = 0.1,
    force_rate: Any = None,
    bulk_modulus: float | None = None,
    ls_margin: float | None = None,
) -> Supply:
    """A load-sensing supply (:mod:`vdesign.hydraulics.supply`, ``"load-sensing"``) for ``valve`` on a duty cycle.

    Parameters
    ----------
    force, velocity, cylinder, density, force_rate, bulk_modulus
        As :func:`size_baseline`.
    valve : Valve
        The valve it feeds (its full-open conductance ``K = C_d w x_max``).
    supply : Supply
        Template whose other fields (tank pressure, loss model, efficiency) are kept.
    flow_margin : float
        Flow reserve of the valve at the margin [-], as :func:`size_baseline`'s.
    ls_margin : float, optional
        The margin ``dp_LS`` [Pa] when the user states it; default the rule below.

    Returns
    -------
    Supply
        ``model = "load-sensing"``, ``ls_margin``, ``pressure`` (the pressure compensator's setting) and
        ``pump_flow = (1 + flow_margin) Q_peak`` (:func:`peak_supply_flow`).

    Notes
    -----
    The margin is the drop across the meter-in edge. The rule: the fully open valve passes ``(1 + flow_margin)``
    times the duty's peak supply flow at it, ``dp_LS = rho/2 ((1 + flow_margin) Q_peak / K)^2`` (the orifice law
    of :func:`check_drive`), the same reserve the fixed-pressure baseline's valve has. Catalogue load-sensing
    pumps hold 15-30 bar; a margin sized to the valve is what the valve needs and no more. In steady flow the
    meter-in edge drops ``dp_LS`` and the meter-out edge, passing ``a_e/a_d`` of the flow through the same
    opening, ``dp_LS (a_e/a_d)^2``, so the force balance needs ``p_s - p_t = F/a_d + dp_LS (1 + (a_e/a_d)^3)``;
    the compensator's setting is the largest of that over the duty.

    Examples
    --------
    >>> cyl = Cylinder(283.5e-6, 283.5e-6, 0.1016, 2.7e-5, 4.2e-5)
    >>> valve, fixed = size_baseline([300.0, -300.0], [0.2, -0.2], cyl, 998.2)
    >>> ls = size_load_sensing([300.0, -300.0], [0.2, -0.2], cyl, 998.2, valve, fixed, ls_margin=1e5)
    >>> round((ls.pressure - ls.tank_pressure) * 1e-5, 4)  # 300 N / 283.5 mm^2 + 2 x 1 bar
    12.582
    """
    force_arr, vel_arr = np.broadcast_arrays(
        np.atleast_1d(np.asarray(force, dtype=float)), np.atleast_1d(np.asarray(velocity, dtype=float))
    )
    q_peak = peak_supply_flow(force_arr, vel_arr, cylinder, force_rate, bulk_modulus)
    if ls_margin is None:
        ls_margin = 0.5 * density * ((1.0 + flow_margin) * q_peak / _full_open_conductance(valve)) ** 2
    if not ls_margin > 0.0:
        raise ValueError(f"the load-sensing margin must be positive, got {ls_margin!r}")
    a_d, a_e, push = _edge_limits(force_arr, vel_arr, cylinder)
    drops = ls_margin * (1.0 + (a_e / a_d) ** 3)
    head = max(float(np.max(push / a_d + drops)), float(np.max(drops)))
    return replace(supply, model="load-sensing", ls_margin=float(ls_margin), pressure=supply.tank_pressure + head,
                   pump_flow=(1.0 + flow_margin) * q_peak, compensator_pressure=None)  # fmt: skip


def peak_supply_flow(
    force: Any, velocity: Any, cylinder: Cylinder, force_rate: Any = None, bulk_modulus: float | None = None
) -> float:
    """Largest flow the driving chamber draws from the supply over a duty cycle [m^3/s].

    ``max(a_d (|v| + V/B |dF/dt| / ((a_a + a_b) a_d)))``: the swept flow of the driving side (cap side when
    extending, annulus when retracting) plus the compression flow of :func:`check_drive`.

    Examples
    --------
    >>> cyl = Cylinder(283.5e-6, 283.5e-6, 0.1016, 2.7e-5, 4.2e-5)
    >>> round(peak_supply_flow([300.0, -300.0], [0.2, -0.2], cyl) * 6e4, 3)  # 283.5 mm^2 x 0.2 m/s
    3.402
    """
    force_arr, vel_arr = np.broadcast_arrays(
        np.atleast_1d(np.asarray(force, dtype=float)), np.atleast_1d(np.asarray(velocity, dtype=float))
    )
    a_d, _, _ = _edge_limits(force_arr, vel_arr, cylinder)
    speed = np.abs(vel_arr) + _compression_speed(force_rate, bulk_modulus, cylinder, a_d)
    return float(np.max(a_d * speed))
