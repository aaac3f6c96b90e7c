"""Constant-pressure supply for a valve-controlled actuator: pump, supply volume, relief valve.

Two models of the supply that feeds a proportional valve's P port:

``"ideal"``
    A perfectly regulated source: the supply pressure is exactly ``pressure`` and the pump delivers whatever
    the valve draws (flow on demand, e.g. an ideal pressure-compensated pump with an accumulator). The usual
    baseline: the only loss charged to the valve circuit is throttling, plus the pump's own efficiency.
``"relief"``
    A pump of fixed delivery (or pressure-compensated) charging a supply volume ``V_s`` whose pressure is a
    state; a relief valve cracking at ``pressure`` returns the surplus flow to tank. Flow that the valve
    does not use is throttled across the relief valve at full supply pressure.
``"load-sensing"``
    A pressure-compensated variable-displacement pump with a load-sensing compensator: its outlet pressure
    follows the highest load pressure (the work port the valve connects to P) plus the margin ``ls_margin``,
    ``p_s = min(max(p_LS, p_t) + dp_LS, pressure)`` (:func:`load_sensing_pressure`; ``pressure`` is the
    pressure compensator's setting, the pump's maximum), and it delivers only the flow the valve passes (flow
    on demand, an instant compensator). Its loss is the margin throttled across the meter-in edge, where the
    constant-pressure supplies throttle everything between the supply and the load.

The supply pump's shaft power is either its hydraulic power over one overall efficiency (``losses`` None: a
lumped figure) or, with :class:`SupplyPumpLosses`, the same loss model the pump-controlled actuator's vane pump
pays (:mod:`vdesign.pumps.losses`): the pump turns at its shaft speed ``w`` and delivers its ideal flow less
laminar gap leakage, ``Q = Q_i - L (p_s - p_t)``, against the torque of its displacement plus viscous drag,
vane-tip and seal friction, ``w tau = Q_i (p_s - p_t) + w (tau_drag + tau_f0 + tau_f1 (p_s - p_t))`` (thesis eq
5-1, :class:`vdesign.plants.pump_cylinder.PumpTorque`). With ``"ideal"`` that is a pressure-compensated pump
with an instant compensator (flow on demand); with ``"relief"`` a fixed-displacement pump and relief valve
(thesis Fig 1-1).

All pressures are absolute [Pa]; hydraulic powers are taken relative to the tank, ``(p_s - p_t) Q``.

Examples
--------
>>> supply = Supply(model="relief")
>>> p_crack = supply.pressure
>>> float(relief_flow(p_crack - 5e5, supply)) < 1e-6 * supply.pump_flow  # closed 5 bar below cracking
True
>>> round(float(relief_flow(p_crack + supply.relief_override, supply) / supply.pump_flow), 3)
1.0

References
----------
Full records, with DOIs where they exist: ``docs/references.md``.

.. [1] H. E. Merritt, *Hydraulic Control Systems*, Wiley, 1967: relief valves (sec. 9.3) and pressure compensators
   (sec. 9.4).
.. [2] T. B. Li, *Design and Control of a Variable Displacement Vane Pump for Valveless Hydraulic Actuation*, PhD
   dissertation, Vanderbilt University, 2008 ("the thesis"): the shaft power (eq 5-1), the valve circuit (Fig 1-1),
   continuity (eq 4-3).
.. [3] *The Velocity Control of the Electro-Hydraulic Servo System*, cited by title: the supply-side form
   of the pump pressure (eq 19).
.. [4] ISO 2533, *Standard Atmosphere*: the vented reservoir.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

from vdesign.symbolic import math_for

__all__ = [
    "Supply",
    "SupplyPumpLosses",
    "SupplyPowers",
    "relief_flow",
    "pump_delivery",
    "supply_pressure_rate",
    "supply_powers",
    "load_sensing_pressure",
    "SupplyFluid",
    "softplus",
]

#: Atmospheric pressure [Pa], the absolute pressure of a vented reservoir (ISO 2533 standard atmosphere).
ATMOSPHERE = 101325.0


@dataclass(frozen=True)
class SupplyPumpLosses:
    """The supply pump's losses, in the terms of the pump-controlled plant's :class:`PumpTorque` and ``L_f``.

    Parameters
    ----------
    speed : float
        Shaft speed ``w`` [rad/s].
    leakage_coefficient : float
        Internal laminar leakage per pascal of ``p_s - p_t`` [m^3/(s Pa)]
        (:func:`vdesign.pumps.losses.leakage_paths`).
    drag : float
        Viscous (Couette) drag torque in the running gaps [N m] (:func:`vdesign.pumps.losses.viscous_drag`).
    friction : float
        Pressure-independent friction torque (vane tips, seal) [N m].
    friction_slope : float
        Friction torque per pascal of ``p_s - p_t`` [N m/Pa] (:func:`vdesign.pumps.losses.vane_tip_friction_torque`).

    Examples
    --------
    >>> loss = SupplyPumpLosses(speed=150.0, leakage_coefficient=1e-11, drag=0.01, friction=0.02)
    >>> pw = supply_powers(ATMOSPHERE + 10e5, 1e-4, Supply(pressure=ATMOSPHERE + 10e5, losses=loss))
    >>> round(float(pw.leakage), 3), round(float(pw.drag), 3), round(float(pw.friction), 3), float(pw.pump_loss)
    (10.0, 1.5, 3.0, 0.0)
    """

    speed: float
    leakage_coefficient: float = 0.0
    drag: float = 0.0
    friction: float = 0.0
    friction_slope: float = 0.0

    def __post_init__(self) -> None:
        if not self.speed > 0.0:
            raise ValueError(f"supply pump speed must be positive, got {self.speed!r}")
        for name in ("leakage_coefficient", "drag", "friction", "friction_slope"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"supply pump {name} must not be negative, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class Supply:
    """A constant-pressure hydraulic supply.

    Parameters
    ----------
    pressure : float
        Absolute supply pressure [Pa]: the regulated pressure (``"ideal"``) or the relief valve's cracking
        pressure (``"relief"``). Default 70 bar gauge, a common industrial supply for small servo axes; size it
        to the load with :func:`vdesign.plants.valve_cylinder.size_baseline`.
    tank_pressure : float
        Absolute return (tank) pressure [Pa]; default atmospheric (vented reservoir).
    model : {"ideal", "relief", "load-sensing"}
        Flow on demand at constant pressure, pump + supply volume + relief valve, or a load-sensing pump (flow
        on demand at the load pressure plus ``ls_margin``, at most ``pressure``) (module docstring).
    pump : {"fixed", "compensated"}
        ``"relief"`` model only: a fixed-displacement pump delivering ``pump_flow`` at any pressure, or a
        pressure-compensated pump whose delivery falls linearly from ``pump_flow`` at
        ``compensator_pressure`` to zero at ``compensator_pressure + compensator_band``.
    pump_flow : float
        Pump delivery (fixed) or maximum delivery (compensated) [m^3/s]. Default 12 L/min, 20 % above the
        default valve's 10 L/min rating.
    compensator_pressure : float or None
        Absolute pressure at which the compensator starts to destroke [Pa]; default ``pressure - 5 bar`` so
        that the relief valve stays closed in normal operation.
    compensator_band : float
        Pressure rise from start of destroke to zero delivery [Pa]; default 3 bar.
    volume : float
        Supply volume between pump, relief valve and valve P port (hoses, manifold) [m^3]; default 0.5 L.
    relief_override : float
        Pressure override of the relief valve [Pa]: the rise above cracking at which it passes the whole
        ``pump_flow``. Default 5 bar (about 7 % of 70 bar; direct-acting relief valves show 5-10 %).
    relief_smoothing : float or None
        Width of the smooth cracking corner [Pa]; default ``relief_override / 20``.
    pump_efficiency : float
        Overall efficiency of the supply pump and its drive, hydraulic power out over shaft power in [-].
        Default 0.85: typical overall efficiency of an industrial axial-piston or gear pump near its rated
        point (0.8-0.9). Used only without ``losses``.
    losses : SupplyPumpLosses or None
        The supply pump's leakage, drag and friction (module docstring); ``None`` lumps them into
        ``pump_efficiency``. :func:`vdesign.assemble.valve_plant_from_study` gives the valve baseline a vane
        pump of the study's own kind, sized for the supply flow, so both circuits pay the same loss models.
    ls_margin : float
        ``"load-sensing"`` only: the margin ``dp_LS`` the outlet pressure is held above the highest load
        pressure [Pa]; required (positive) for that model, 0 otherwise.
    """

    pressure: float = 70e5 + ATMOSPHERE
    tank_pressure: float = ATMOSPHERE
    model: Literal["ideal", "relief", "load-sensing"] = "ideal"
    pump: Literal["fixed", "compensated"] = "fixed"
    pump_flow: float = 12.0 / 60e3
    compensator_pressure: float | None = None
    compensator_band: float = 3e5
    volume: float = 0.5e-3
    relief_override: float = 5e5
    relief_smoothing: float | None = None
    pump_efficiency: float = 0.85
    losses: SupplyPumpLosses | None = None
    ls_margin: float = 0.0

    def __post_init__(self) -> None:
        if self.model not in ("ideal", "relief", "load-sensing"):
            raise ValueError(f"supply model must be 'ideal', 'relief' or 'load-sensing', got {self.model!r}")
        if self.model == "load-sensing" and not self.ls_margin > 0.0:
            raise ValueError(f"a load-sensing supply needs a positive ls_margin, got {self.ls_margin!r}")
        if self.model == "load-sensing" and not self.pressure - self.tank_pressure > self.ls_margin:
            raise ValueError("a load-sensing supply's maximum pressure must lie above tank plus its ls_margin")
        if self.pump not in ("fixed", "compensated"):
            raise ValueError(f"supply pump must be 'fixed' or 'compensated', got {self.pump!r}")
        if not self.pressure > self.tank_pressure:
            raise ValueError("supply pressure must be above the tank pressure")
        for name in ("pump_flow", "compensator_band", "volume", "relief_override"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"supply {name} must be positive, got {getattr(self, name)!r}")
        if not 0.0 < self.pump_efficiency <= 1.0:
            raise ValueError(f"supply pump_efficiency must be in (0, 1], got {self.pump_efficiency!r}")

    @property
    def smoothing(self) -> float:
        """Cracking-corner width of the relief valve [Pa]."""
        return self.relief_override / 20.0 if self.relief_smoothing is None else self.relief_smoothing

    @property
    def destroke_pressure(self) -> float:
        """Absolute pressure at which a compensated pump starts to destroke [Pa]."""
        if self.compensator_pressure is None:
            return self.pressure - 5e5
        return self.compensator_pressure


def softplus(z: Any, width: float) -> Any:
    """Smooth ``max(z, 0)``: ``w log(1 + exp(z / w))``, evaluated without overflow.

    Parameters
    ----------
    z : float, array or CasADi expression
        Argument, in any unit.
    width : float
        Corner width, in the unit of ``z``; the error against ``max(z, 0)`` is at most ``w ln 2`` (at 0).

    Returns
    -------
    float, array or CasADi expression
        In the unit of ``z``.

    Examples
    --------
    >>> round(float(softplus(0.0, 1.0)), 6)
    0.693147
    >>> float(softplus(1e6, 1.0))
    1000000.0
    """
    ns = math_for(z)
    return ns.maximum(z, 0.0) + width * ns.log(1.0 + ns.exp(-ns.abs(z) / width))


def load_sensing_pressure(load_pressure: Any, supply: Supply) -> Any:
    """Outlet pressure of the ``"load-sensing"`` supply, ``min(max(p_LS, p_t) + dp_LS, p_max)`` [Pa].

    Parameters
    ----------
    load_pressure : float, array or CasADi expression
        Absolute pressure of the sensed work port ``p_LS`` (the one the valve connects to P) [Pa].
    supply : Supply
        Its ``ls_margin`` ``dp_LS``, ``tank_pressure`` and ``pressure`` (the pressure compensator's setting).

    Returns
    -------
    float, array or CasADi expression
        Absolute supply pressure [Pa]: with no load it stands by at ``p_t + dp_LS``.

    Examples
    --------
    >>> s = Supply(model="load-sensing", ls_margin=15e5, pressure=ATMOSPHERE + 100e5)
    >>> round(float(load_sensing_pressure(ATMOSPHERE + 40e5, s) - ATMOSPHERE) * 1e-5, 6)  # 40 bar + 15 bar
    55.0
    >>> round(float(load_sensing_pressure(ATMOSPHERE + 95e5, s) - ATMOSPHERE) * 1e-5, 6)  # held at 100 bar
    100.0
    """
    ns = math_for(load_pressure)
    sensed = ns.maximum(load_pressure, supply.tank_pressure)
    return ns.minimum(sensed + supply.ls_margin, supply.pressure)


def relief_flow(p_s: Any, supply: Supply) -> Any:
    """Flow through the relief valve to tank [m^3/s].

    Parameters
    ----------
    p_s : float, array or CasADi expression
        Absolute supply pressure [Pa].
    supply : Supply
        Gives the cracking pressure ``supply.pressure``, override and smoothing.

    Returns
    -------
    float, array or CasADi expression
        Relief flow [m^3/s], not negative.

    Notes
    -----
    A linear pressure-flow characteristic above cracking, ``Q_r = G (p_s - p_crack)`` with the gradient
    ``G = Q_pump / dp_override`` (Merritt, Hydraulic Control Systems, 1967, sec. 9.3: relief valve
    characteristics), with the corner at cracking rounded by :func:`softplus` so the Jacobian is continuous.
    The smoothing lets through ``G w ln 2`` at the cracking pressure itself (``w`` the smoothing width).
    """
    gradient = supply.pump_flow / supply.relief_override
    return gradient * softplus(p_s - supply.pressure, supply.smoothing)


def pump_delivery(p_s: Any, supply: Supply) -> Any:
    """Delivery of the supply pump of the ``"relief"`` model [m^3/s].

    Parameters
    ----------
    p_s : float, array or CasADi expression
        Absolute supply pressure [Pa].
    supply : Supply
        The supply.

    Returns
    -------
    float, array or CasADi expression
        ``pump_flow`` for a fixed pump; for a compensated pump ``pump_flow`` below the destroke pressure,
        falling linearly to 0 over ``compensator_band`` (a proportional compensator, Merritt 1967, sec. 9.4).

    Examples
    --------
    >>> s = Supply(model="relief", pump="compensated")
    >>> round(float(pump_delivery(s.destroke_pressure + 0.5 * s.compensator_band, s) / s.pump_flow), 3)
    0.5
    """
    if supply.pump == "fixed":
        return supply.pump_flow + 0.0 * p_s
    ns = math_for(p_s)
    fraction = (supply.destroke_pressure + supply.compensator_band - p_s) / supply.compensator_band
    return supply.pump_flow * ns.minimum(ns.maximum(fraction, 0.0), 1.0)


def supply_pressure_rate(p_s: Any, q_valve: Any, supply: Supply, bulk_modulus: Any, inlet_ratio: Any = 1.0) -> Any:
    """Rate of change of the supply pressure of the ``"relief"`` model [Pa/s].

    Parameters
    ----------
    p_s : float, array or CasADi expression
        Absolute supply pressure [Pa].
    q_valve : float, array or CasADi expression
        Flow drawn by the valve's P port, at the supply's density [m^3/s].
    supply : Supply
        The supply.
    bulk_modulus : float or expression
        Effective bulk modulus of the fluid in the supply volume [Pa]; may carry the cavitation factor
        (:func:`vdesign.hydraulics.cylinder.cavitation_factor`).
    inlet_ratio : float or expression
        Density at the pump's inlet (the tank) over the supply's, ``rho_t/rho_s`` [-]: the pump fills at the
        tank and delivers that mass (:mod:`vdesign.hydraulics.density`); 1 for an incompressible fluid.

    Returns
    -------
    float, array or CasADi expression
        ``dp_s/dt`` [Pa/s].

    Notes
    -----
    Continuity for a fixed volume (the supply-side form of velocity-control paper eq 19 and thesis eq 4-3), each flow at
    the supply's density: ``(V_s / B) dp_s/dt = (rho_t/rho_s) Q_pump(p_s) - Q_relief(p_s) - Q_valve``.
    """
    q_in = inlet_ratio * pump_delivery(p_s, supply) - relief_flow(p_s, supply) - q_valve
    return bulk_modulus / supply.volume * q_in


class SupplyFluid(NamedTuple):
    """The fluid's density and enthalpy at the tank and the supply (:mod:`vdesign.hydraulics.density`)."""

    tank_ratio: Any
    """``rho_t/rho_0`` [-]."""
    supply_ratio: Any
    """``rho_s/rho_0`` [-]."""
    enthalpy_rise: Any
    """``rho_0 (h_s - h_t)`` [Pa]."""


class SupplyPowers(NamedTuple):
    """Powers of the supply [W]."""

    hydraulic: Any
    """Pump hydraulic power relative to tank, ``(p_s - p_t) Q_pump``."""
    shaft: Any
    """Shaft (input) power ``max(hydraulic, 0) / pump_efficiency``."""
    pump_loss: Any
    """Loss inside the pump not itemised below: ``shaft - hydraulic`` with a lumped efficiency; with
    :class:`SupplyPumpLosses` only the hydraulic power an overrunning load pushes back into a pump that does not
    regenerate."""
    relief: Any
    """Throttled across the relief valve, ``(p_s - p_t) Q_relief``."""
    compression: Any
    """Stored in the compressed supply volume, ``(p_s - p_t) (Q_pump - Q_relief - Q_valve)``, which is
    ``(p_s - p_t) (V_s / B) dp_s/dt`` (0 for ``"ideal"``)."""
    delivered: Any
    """Delivered to the valve's P port, ``(p_s - p_t) Q_valve``."""
    leakage: Any = 0.0
    """Internal leakage loss of the supply pump, ``L (p_s - p_t)^2`` (0 without :class:`SupplyPumpLosses`)."""
    drag: Any = 0.0
    """Viscous drag loss of the supply pump, ``w tau_drag``."""
    friction: Any = 0.0
    """Friction loss of the supply pump, ``w (tau_f0 + tau_f1 |p_s - p_t|)``."""
    precompression: Any = 0.0
    """Precompression loss of the supply pump, ``hydraulic - m_pump rho_0 (h_s - h_t)`` (0 incompressible)."""


def supply_powers(p_s: Any, q_valve: Any, supply: Supply, fluid: SupplyFluid | None = None) -> SupplyPowers:
    """Power flows of the supply.

    Parameters
    ----------
    p_s : float, array or CasADi expression
        Absolute supply pressure [Pa] (``supply.pressure`` for the ``"ideal"`` model).
    q_valve : float, array or CasADi expression
        Flow drawn by the valve's P port, at the supply's density [m^3/s].
    supply : Supply
        The supply.
    fluid : SupplyFluid, optional
        Densities and enthalpy rise of a compressible fluid: every flow then carries its mass (the pump's at
        the tank's density, what it sweeps there) and the powers are enthalpy flows, ``m rho_0 (h_s - h_t)``;
        None: incompressible, ``(p_s - p_t) Q``.

    Returns
    -------
    SupplyPowers
        ``hydraulic = precompression + relief + compression + delivered`` and ``shaft = hydraulic + pump_loss +
        leakage + drag + friction`` hold exactly at every instant.

    Notes
    -----
    Without ``supply.losses`` supply energy is supply pressure times supply flow over the pump efficiency,
    ``P_shaft = (p_s - p_t) Q_pump / eta`` (the counterpart of thesis eq 5-1, ``P_in = w tau``, for a pump
    whose shaft is not modelled); with them it is ``w tau`` of the module docstring. The ideal supply delivers
    exactly ``Q_pump = Q_valve``; it does not
    regenerate, so a negative demand (an overrunning load pushing flow back into P) costs no shaft power.

    Examples
    --------
    >>> pw = supply_powers(71e5 + 101325.0, 1e-4, Supply())
    >>> round(float(pw.hydraulic), 1), round(float(pw.shaft), 1)
    (710.0, 835.3)
    """
    ns = math_for(p_s, q_valve)
    head = p_s - supply.tank_pressure
    r_t, r_s, rise = (1.0, 1.0, head) if fluid is None else fluid
    m_valve = r_s * q_valve
    if supply.model != "relief":  # ideal and load-sensing: flow on demand
        q_pump: Any = m_valve / r_t  # swept at the tank: the mass the valve draws
        m_relief: Any = 0.0 * head
    else:
        q_pump = pump_delivery(p_s, supply)
        m_relief = r_s * relief_flow(p_s, supply)
    m_pump = r_t * q_pump
    hydraulic = head * q_pump
    precompression = hydraulic - m_pump * rise
    relief = m_relief * rise
    compression = (m_pump - m_relief - m_valve) * rise
    delivered = m_valve * rise
    loss = supply.losses
    if loss is None:
        shaft = ns.maximum(hydraulic, 0.0) / supply.pump_efficiency
        return SupplyPowers(
            hydraulic, shaft, shaft - hydraulic, relief, compression, delivered, precompression=precompression
        )
    # the pump's ideal flow is what it delivers plus what leaks inside it; it does not regenerate
    leakage = loss.leakage_coefficient * head * head
    drag = loss.speed * loss.drag + 0.0 * head
    friction = loss.speed * (loss.friction + loss.friction_slope * ns.abs(head))
    delivered_power = ns.maximum(hydraulic, 0.0)
    shaft = delivered_power + leakage + drag + friction
    return SupplyPowers(
        hydraulic,
        shaft,
        delivered_power - hydraulic,
        relief,
        compression,
        delivered,
        leakage,
        drag,
        friction,
        precompression,
    )
