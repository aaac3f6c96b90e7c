"""Pump-controlled cylinder: a variable-displacement pump drives a cylinder directly (thesis ch. IV).

States ``[position, velocity, pressure_a, pressure_b]`` plus ``[offset, offset_rate]`` when the stator
actuator is second-order, plus ``[gas_volume]`` when the circuit (:mod:`vdesign.hydraulics.circuit`) has a
charge accumulator. Input ``u``: the commanded stator offset [m]. The chamber pressures are the line
pressures (each line lumped with its chamber); the low-pressure line is lumped with the accumulator.

Model (thesis eqs 4-1, 4-3, 4-4, with what a design tool must not drop):

- pump: ``Q_a = k_p y - L_f (P_a - P_b)``, ``Q_b = -Q_a`` (eq 4-4 with its leakage, not zero), as *mass*:
  the pump fills its displacement at the inlet (port B for ``y > 0``) and delivers that mass, so the outlet
  receives ``k_p y rho_in/rho_out``, less than it swept by the precompression loss ``Q (1 - rho_in/rho_out) ~
  Q dp/B``; the gap leaks at its high side's density (:mod:`vdesign.hydraulics.density`);
- circuit: the check-valve flows ``q_va``, ``q_vb`` from the charge supply (mass at the upstream density: the
  supply's, or the chamber's through a piloted-open POCV) add to them
  (:func:`vdesign.hydraulics.circuit.circuit_flows`); the accumulator's gas expands by what its (compressible)
  liquid delivers (:func:`vdesign.hydraulics.accumulator.gas_volume_rate`);
- chambers: ``dP/dt = g(P) B/V (Q - dV/dt)`` (eq 4-3) with ``Q`` the flow in at the chamber's density and the
  cavitation factor ``g`` (:func:`vdesign.hydraulics.cylinder.cavitation_factor`); with entrained air (``air``)
  ``B = B_e(P)`` per chamber (:func:`vdesign.hydraulics.air.chamber_bulk_modulus`, Merritt 1967 eq 2-39). The
  density law ``d ln rho/dp = 1/B`` makes the inventory :func:`fluid_inventory` an exact invariant of a
  closed circuit wherever ``g = 1`` (above the cavitation band; :func:`vapour_relaxation` below it moves no fluid);
- piston: ``m dv/dt = P_a a_a - P_b a_b - p_amb (a_a - a_b) - b_p v - f_c tanh(v/v_s) - k x - F_0 + F +
  F_stop`` (eq 4-1 with a smooth Coulomb term, spring, end stops).

:func:`jerk_model` gives ``f`` and ``b`` of ``x''' = f + b y`` for the sliding-mode controller, derived
with the leakage and the Coulomb derivative that eq 4-6 drops.

Examples
--------
>>> p = thesis_params()
>>> x0 = PUMP_CYLINDER.initial_state(p)
>>> dx = PUMP_CYLINDER.f(0.0, x0, 0.35e-3, p)
>>> round(float(dx[2]) / 1e6, 3)  # dPa/dt at rest = B/Va * k_p y [MPa/s]
0.771
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from vdesign.hydraulics.accumulator import gas_pressure, gas_volume_rate, liquid_volume
from vdesign.hydraulics.air import AIR_STEP_BOUND, EntrainedAir, pressure_grid
from vdesign.hydraulics.circuit import Circuit, circuit_flows
from vdesign.hydraulics.cylinder import (
    AMBIENT_PRESSURE,
    Cylinder,
    cavitation_factor,
    chamber_volumes,
    end_stop_force,
    piston_force,
    pressure_rates,
    vapour_relaxation,
)
from vdesign.hydraulics.density import density_ratio, enthalpy, tangent_modulus, upstream_mass_flow
from vdesign.hydraulics.load import Load, load_forces
from vdesign.hydraulics.stator import Stator, clip_offset, stator_rates
from vdesign.plants import Plant, vector
from vdesign.pumps.losses import ideal_torque
from vdesign.symbolic import math_for

TWO_PI = 2.0 * np.pi

__all__ = [
    "PumpCylinderParams",
    "PumpTorque",
    "PUMP_CYLINDER",
    "chamber_modulus",
    "fluid_inventory",
    "POWER_TERMS",
    "SHAFT_TERMS",
    "CIRCUIT_TERMS",
    "jerk_model",
    "model_acceleration",
    "thesis_params",
]

#: Names of :func:`power_terms` [W]. Over any interval they balance as
#: ``pump_hydraulic = precompression + leakage + compression + d(kinetic)/dt + viscous + coulomb + spring +
#: end_stop_spring + end_stop_damping + external`` (kinetic energy ``m v^2/2`` is an output, not a quadrature).
POWER_TERMS = (
    "pump_hydraulic",
    "precompression",
    "leakage",
    "compression",
    "viscous",
    "coulomb",
    "spring",
    "end_stop_spring",
    "end_stop_damping",
    "external",
)

#: Circuit terms of :func:`power_terms` [W], present for a charged circuit: ``check_valve`` the valves' loss
#: ``sum m_vi (h_s - h_i) >= 0``; ``accumulator`` the power into the accumulator (its gas and liquid)
#: ``-h_s (m_va + m_vb)``; ``charge_supply`` the enthalpy ``h_s (m_va + m_vb)`` a relief-held charge pump
#: delivers (an input; ``~ p_s Q``). Then ``pump_hydraulic + charge_supply = precompression + leakage +
#: check_valve + accumulator + compression + ...``.
CIRCUIT_TERMS = ("check_valve", "accumulator", "charge_supply")

#: Shaft terms of :func:`power_terms` [W], present when the plant carries a :class:`PumpTorque`:
#: ``shaft = pump_hydraulic + pump_drag + pump_friction`` (thesis eq 5-1, ``P_in = w tau``).
SHAFT_TERMS = ("shaft", "pump_drag", "pump_friction")


@dataclass(frozen=True)
class PumpTorque:
    """The pump's shaft-torque model as numbers, filled from :meth:`vdesign.pumps.VanePump.loss_torque`.

    ``tau = D dp/(2 pi) + drag + friction + friction_slope |dp|`` with ``D = 2 pi Q_pump / speed`` the
    plant's displacement (:func:`vdesign.pumps.losses.ideal_torque`), so ``w tau = Q_pump dp + w (drag +
    friction + friction_slope |dp|)``. :func:`vdesign.assemble.plant_from_study` takes ``drag`` from
    ``VanePump.drag()``, ``friction`` and ``friction_slope`` from ``VanePump.loss_torque`` at two pressures
    (it is affine in ``|dp|``: vane-tip friction, thesis Fig 2-7 push rods, plus the seal torque).

    Parameters
    ----------
    speed : float
        Shaft speed ``w`` [rad/s].
    drag : float
        Viscous (Couette) drag torque in the running gaps [N m].
    friction : float
        Pressure-independent friction torque: centrifugal vane-tip load and seal [N m].
    friction_slope : float
        Friction torque per pascal of ``|P_a - P_b|`` [N m/Pa].
    """

    speed: float
    drag: float = 0.0
    friction: float = 0.0
    friction_slope: float = 0.0

    def __post_init__(self) -> None:
        if not self.speed > 0.0:
            raise ValueError(f"pump speed must be positive, got {self.speed!r}")
        for name in ("drag", "friction", "friction_slope"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"pump {name} torque must not be negative, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class PumpCylinderParams:
    """Parameters of the pump-controlled cylinder (numbers only; :mod:`vdesign.assemble` fills them).

    Parameters
    ----------
    cylinder : Cylinder
        Geometry, start volumes, end stops.
    load : Load
        Mass, friction, spring.
    stator : Stator
        Stator actuator (travel, dynamics).
    pump_constant : float
        ``k_p = dQ/dy`` [m^2/s] (``VanePump.pump_constant()``; thesis Table II identified 0.085).
    leakage_coefficient : float
        ``L_f`` [m^3/(s Pa)] (``VanePump.leakage_coefficient()``).
    bulk_modulus : float
        Effective bulk modulus ``B_k`` [Pa] (thesis Table II: 700 kPa): the chambers' stiffness without
        ``air``; with it, the modulus at the precharge, which the controllers' models take.
    vapour_pressure : float
        Absolute cavitation pressure [Pa].
    precharge : float
        Absolute pressure of both chambers at ``t = 0`` [Pa].
    initial_position : float
        Piston position at ``t = 0`` [m] (from mid-stroke).
    cavitation_width : float
        Pressure band of the cavitation softening [Pa].
    torque : PumpTorque or None
        Shaft-torque model; with it :func:`power_terms` adds :data:`SHAFT_TERMS` and :func:`outputs` adds
        ``shaft_power`` and ``shaft_torque``.
    circuit : Circuit or None
        The circuit between pump and cylinder; None is the closed circuit (``precharge`` is its charge).
    air : EntrainedAir or None
        Entrained air: each chamber's modulus follows its pressure (:func:`chamber_modulus`); None: the
        constant ``bulk_modulus``.
    initial_pressures : tuple of float or None
        ``(P_a, P_b)`` at ``t = 0`` [Pa]: the pressures that hold a steady load at rest
        (:func:`vdesign.actuator.holding_pressures`); None: both at the precharge.
    """

    cylinder: Cylinder
    load: Load
    stator: Stator
    pump_constant: float
    leakage_coefficient: float
    bulk_modulus: float
    vapour_pressure: float
    precharge: float = 5.0e5
    initial_position: float = 0.0
    cavitation_width: float = 5.0e3
    torque: PumpTorque | None = None
    circuit: Circuit | None = None
    air: EntrainedAir | None = None
    initial_pressures: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not self.pump_constant > 0.0:
            raise ValueError(f"pump_constant must be positive, got {self.pump_constant!r}")
        if self.leakage_coefficient < 0.0:
            raise ValueError(f"leakage_coefficient must not be negative, got {self.leakage_coefficient!r}")
        if not self.bulk_modulus > 0.0:
            raise ValueError(f"bulk_modulus must be positive, got {self.bulk_modulus!r}")
        if not self.precharge > self.vapour_pressure:
            raise ValueError("precharge must be above the vapour pressure")
        if abs(self.initial_position) >= self.cylinder.stroke / 2.0:
            raise ValueError("initial_position must lie inside the stroke")
        if self.circuit is not None and abs(self.circuit.charge_pressure - self.precharge) > 1e-9 * self.precharge:
            raise ValueError("precharge must equal the circuit's charge pressure (the lines start at it)")

    @property
    def charged(self) -> bool:
        """True when the circuit has check valves to a charge supply."""
        return self.circuit is not None and self.circuit.kind != "closed"


def thesis_params(**overrides: Any) -> PumpCylinderParams:
    """The thesis rig: Tables II and III, 10 kg on the slide, water, +-0.7 mm stator, ideal stator.

    ``k_p = 0.085`` m^2/s, ``b_p = 400`` N s/m, ``B_k = 700`` kPa (Table II); ``a = 283.5`` mm^2,
    ``V_a0 = 2.7e-5``, ``V_b0 = 4.2e-5`` m^3, ``L_f = 0`` (Table III); 10.16 cm stroke (Bimba HL-044-DXDE);
    water's vapour pressure 2.339 kPa; precharge 5 bar absolute (not in the thesis: an assumption that
    keeps both chambers above vapour pressure at the 2 Hz load). ``overrides`` replace fields.
    """
    base = PumpCylinderParams(
        cylinder=Cylinder(283.5e-6, 283.5e-6, 0.1016, 2.7e-5, 4.2e-5),
        load=Load(mass=10.0, viscous=400.0),
        stator=Stator(travel=0.7e-3),
        pump_constant=0.085,
        leakage_coefficient=0.0,
        bulk_modulus=7.0e5,
        vapour_pressure=2339.0,
    )
    return replace(base, **overrides)


# ------------------------------------------------------------------------------------------ contract
def state_names(p: PumpCylinderParams) -> tuple[str, ...]:
    """State names (see module docstring)."""
    base: tuple[str, ...] = ("position", "velocity", "pressure_a", "pressure_b")
    base += ("offset", "offset_rate") if p.stator.has_states else ()
    return base + (("gas_volume",) if p.circuit is not None and p.circuit.has_state else ())


def state_scale(p: PumpCylinderParams) -> np.ndarray:
    """Typical magnitudes: a tenth of the stroke, 0.1 m/s, the precharge, the travel (and 10x travel /s)."""
    scale = [p.cylinder.stroke / 10.0, 0.1, p.precharge, p.precharge]
    if p.stator.has_states:
        scale += [p.stator.travel, 10.0 * p.stator.travel]
    if p.circuit is not None and p.circuit.has_state:
        scale += [p.circuit.initial_gas_volume()]
    return np.array(scale)


def initial_state(p: PumpCylinderParams) -> np.ndarray:
    """At rest at ``initial_position``, the chambers at ``initial_pressures`` (else both at the precharge), stator
    centred, accumulator charged."""
    pa, pb = p.initial_pressures if p.initial_pressures is not None else (p.precharge, p.precharge)
    x0 = [p.initial_position, 0.0, pa, pb]
    if p.stator.has_states:
        x0 += [0.0, 0.0]
    if p.circuit is not None and p.circuit.has_state:
        x0 += [p.circuit.initial_gas_volume()]
    return np.array(x0)


def chamber_modulus(p: PumpCylinderParams, pressure: Any) -> Any:
    """A chamber's bulk modulus at its absolute pressure [Pa]: ``B_e(p)`` with ``air``, else ``bulk_modulus``.

    >>> from vdesign.hydraulics.air import EntrainedAir
    >>> p = thesis_params(air=EntrainedAir(liquid_bulk_modulus=2.18e9, air_fraction=0.01, pressure_floor=2339.0))
    >>> round(float(chamber_modulus(p, 101325.0)) / 1e6, 2)  # 1/(0.99/2.18e9 + 0.01/101325) [MPa]
    10.09
    >>> chamber_modulus(thesis_params(), 101325.0)  # thesis Table II
    700000.0
    """
    return tangent_modulus(pressure, p.bulk_modulus, p.air)


def _stiffness_probes(p: PumpCylinderParams, x0: np.ndarray) -> list[np.ndarray]:
    """With entrained air, the chamber pressures over :func:`vdesign.hydraulics.air.pressure_grid` (each pair).

    The modulus grows with pressure (the air shrinks), but the Jacobian also carries ``dB/dp Q/V``, largest at
    intermediate pressures; the grid spans the vapour pressure to where the modulus is within 1 % of its limit
    (or the precharge, if higher), so it covers both. No probes without air.
    """
    if p.air is None:
        return []
    grid = pressure_grid(p.air, p.precharge)
    probes = []
    for pa in grid:
        for pb in grid:
            probe = np.array(x0, dtype=float)
            probe[2], probe[3] = pa, pb
            probes.append(probe)
    return probes


def _stiffness_commands(p: PumpCylinderParams) -> tuple[float, ...]:
    """With entrained air, the full offset both ways: ``dB/dp Q/V`` grows with the pump flow."""
    return () if p.air is None else (-p.stator.travel, p.stator.travel)


def _step_bound(p: PumpCylinderParams) -> float:
    """:data:`vdesign.hydraulics.air.AIR_STEP_BOUND` with entrained air or check valves, else 1 (RK4's stability
    rule).

    A charged circuit's check valves switch between open and shut within their opening band, which the probe
    states do not all sit in; at ``h |lambda| <= 1`` the balance residual of studies/eha_single_rod.toml reached
    1.7e-5 of the input (0.3x its duty frequency, 2x its mass), at 4 sub-steps 1.0e-6, at 8 below 1e-11.
    """
    return AIR_STEP_BOUND if p.air is not None or p.charged else 1.0


def _offset(x: Any, u: Any, p: PumpCylinderParams) -> Any:
    return clip_offset(p.stator, x[4]) if p.stator.has_states else clip_offset(p.stator, u)


def _terms(x: Any, u: Any, p: PumpCylinderParams, t: Any = None) -> dict[str, Any]:
    """Every intermediate quantity, once (f, outputs and power_terms all read from here).

    Mass flows ``m_*`` are volumes at the reference density per second (:mod:`vdesign.hydraulics.density`);
    ``q_in_a``, ``q_in_b`` the volume flows into the chambers at their own densities; ``h_*`` ``rho_0 h``.
    """
    pos, vel, pa, pb = x[0], x[1], x[2], x[3]
    cyl = p.cylinder
    y = _offset(x, u, p)
    dp = pa - pb
    q_pump = p.pump_constant * y
    q_leak = p.leakage_coefficient * dp
    qa = q_pump - q_leak
    ra, rb = density_ratio(pa, p.bulk_modulus, p.air), density_ratio(pb, p.bulk_modulus, p.air)
    # the pump fills at its inlet (B for y > 0) and delivers that mass; the gap leaks from its high side
    m_pump = upstream_mass_flow(q_pump, rb, ra)
    m_leak = upstream_mass_flow(q_leak, ra, rb)
    m_a, m_b = m_pump - m_leak, m_leak - m_pump
    va, vb = chamber_volumes(cyl, pos)
    ga = cavitation_factor(pa, p.vapour_pressure, p.cavitation_width, p.bulk_modulus)
    gb = cavitation_factor(pb, p.vapour_pressure, p.cavitation_width, p.bulk_modulus)
    circuit: dict[str, Any] = {}
    if p.charged:
        assert p.circuit is not None
        gas = x[-1] if p.circuit.has_state else None
        q_va, q_vb, p_s = circuit_flows(p.circuit, pa, pb, gas)
        rs = density_ratio(p_s, p.bulk_modulus, p.air)
        m_va, m_vb = upstream_mass_flow(q_va, rs, ra), upstream_mass_flow(q_vb, rs, rb)
        m_a, m_b = m_a + m_va, m_b + m_vb
        circuit = {"q_va": q_va, "q_vb": q_vb, "p_s": p_s, "m_va": m_va, "m_vb": m_vb, "rs": rs}
        if p.circuit.has_state:
            assert p.circuit.accumulator is not None
            outflow = (m_va + m_vb) / rs  # at the accumulator's density
            modulus = tangent_modulus(p_s, p.bulk_modulus, p.air)
            circuit["gas_rate"] = gas_volume_rate(p.circuit.accumulator, gas, outflow, modulus)
    q_in_a, q_in_b = m_a / ra, m_b / rb
    dpa, dpb = pressure_rates(
        (ga * chamber_modulus(p, pa), gb * chamber_modulus(p, pb)), va, vb, q_in_a, q_in_b, cyl.area_a, cyl.area_b, vel
    )
    dpa = dpa + vapour_relaxation(pa, p.vapour_pressure, p.cavitation_width)
    dpb = dpb + vapour_relaxation(pb, p.vapour_pressure, p.cavitation_width)
    loads = load_forces(p.load, pos, vel, t)
    f_stop, stop_spring, stop_damping = end_stop_force(cyl, pos, vel)
    f_amb = AMBIENT_PRESSURE * (cyl.area_a - cyl.area_b)
    acc = model_acceleration(x, p, t) + f_stop / p.load.mass
    shaft: dict[str, Any] = {}
    if p.torque is not None:
        ns = math_for(pa, pb)
        w = p.torque.speed
        ideal = ideal_torque(TWO_PI * q_pump / w, dp)  # the plant's displacement D = 2 pi k_p y / w
        drag = p.torque.drag + 0.0 * dp
        friction = p.torque.friction + p.torque.friction_slope * ns.abs(dp)
        shaft = {"shaft_torque": ideal + drag + friction, "drag_torque": drag, "friction_torque": friction}
    return {
        "circuit": circuit,
        "q_in_a": q_in_a,
        "q_in_b": q_in_b,
        "m_pump": m_pump,
        "m_leak": m_leak,
        "m_a": m_a,
        "m_b": m_b,
        "shaft": shaft,
        "y": y,
        "dp": dp,
        "q_pump": q_pump,
        "q_leak": q_leak,
        "qa": qa,
        "va": va,
        "vb": vb,
        "dpa": dpa,
        "dpb": dpb,
        "loads": loads,
        "f_stop": f_stop,
        "stop_spring": stop_spring,
        "stop_damping": stop_damping,
        "f_amb": f_amb,
        "acc": acc,
    }


def f(t: Any, x: Any, u: Any, p: PumpCylinderParams) -> Any:
    """State derivative of the pump-controlled cylinder (module docstring; thesis eqs 4-1, 4-3, 4-4)."""
    tm = _terms(x, u, p, t)
    rates = [x[1], tm["acc"], tm["dpa"], tm["dpb"]]
    if p.stator.has_states:
        rates += list(stator_rates(p.stator, x[4], x[5], u))
    if p.circuit is not None and p.circuit.has_state:
        rates.append(tm["circuit"]["gas_rate"])
    return vector(rates)


def outputs(x: Any, u: Any, p: PumpCylinderParams, t: Any = None) -> dict[str, Any]:
    """Named outputs [SI]: position, velocity, acceleration, offset, pressures, pump and chamber flows, powers
    (and ``load_force``, the external load opposing +x, when the load has profiles; ``t`` [s] for time ones)."""
    tm = _terms(x, u, p, t)
    return {
        "position": x[0],
        "velocity": x[1],
        "acceleration": tm["acc"],
        "offset": tm["y"],
        "pressure_a": x[2],
        "pressure_b": x[3],
        "pump_flow": tm["q_pump"],
        "leakage_flow": tm["q_leak"],
        "flow_a": tm["qa"],
        **(
            {
                "valve_flow_a": tm["circuit"]["q_va"],
                "valve_flow_b": tm["circuit"]["q_vb"],
                "supply_pressure": tm["circuit"]["p_s"],
            }
            if p.charged
            else {}
        ),
        "kinetic_energy": 0.5 * p.load.mass * x[1] * x[1],
        "spring_energy": 0.5 * p.load.spring * x[0] * x[0] + p.load.preload * x[0],
        **({"load_force": tm["loads"].external} if p.load.profiles else {}),
        **(
            {"shaft_torque": tm["shaft"]["shaft_torque"], "shaft_power": p.torque.speed * tm["shaft"]["shaft_torque"]}
            if p.torque is not None
            else {}
        ),
    }


def power_terms(x: Any, u: Any, p: PumpCylinderParams, t: Any = None) -> dict[str, Any]:
    """Instantaneous powers [W] named in :data:`POWER_TERMS`.

    With ``m`` a mass flow (as a volume at the reference density) and ``h`` the fluid's ``rho_0 h(p)``
    (:func:`vdesign.hydraulics.density.enthalpy`, ``~ p``): ``pump_hydraulic = Q_pump (Pa - Pb)`` (the shaft's
    ideal torque times speed, thesis eq 5-1); ``precompression = Q_pump (Pa - Pb) - m_pump (h_a - h_b) >= 0``
    (``~ Q dp^2/(2B)``); ``leakage = m_leak (h_a - h_b) >= 0`` (``~ L_f dp^2``); ``compression = sum m_i h_i -
    P_i dV_i/dt``, the rate of the fluid's energy ``sum m u(p)`` (exact for the continuous equations above the
    cavitation band); viscous ``b_p v^2``; Coulomb ``f_c tanh(v/v_s) v``; load spring ``(k x + F_0) v``; end
    stops (spring, damper); ``external``: work on the outside world ``(p_amb (a_a - a_b) - F) v``. With a
    :class:`PumpTorque`, also :data:`SHAFT_TERMS`: ``shaft = w tau`` (thesis eq 5-1), ``pump_drag = w drag``,
    ``pump_friction = w (friction + friction_slope |dp|)``. A charged circuit adds :data:`CIRCUIT_TERMS` (check
    valves, accumulator or charge pump) and its valve flows to ``compression``. ``t`` [s]: the time of a load that
    changes in time.
    """
    tm = _terms(x, u, p, t)
    vel = x[1]
    loads = tm["loads"]
    cyl = p.cylinder
    shaft: dict[str, Any] = {}
    if p.torque is not None:
        w = p.torque.speed
        sh = tm["shaft"]
        shaft = {
            "shaft": w * sh["shaft_torque"],
            "pump_drag": w * sh["drag_torque"],
            "pump_friction": w * sh["friction_torque"],
        }
    circuit: dict[str, Any] = {}
    ha = enthalpy(x[2], p.bulk_modulus, p.air)
    hb = enthalpy(x[3], p.bulk_modulus, p.air)
    if p.charged:
        assert p.circuit is not None
        c = tm["circuit"]
        hs = enthalpy(c["p_s"], p.bulk_modulus, p.air)
        supplied = c["m_va"] + c["m_vb"]
        circuit = {"check_valve": c["m_va"] * (hs - ha) + c["m_vb"] * (hs - hb)}
        if p.circuit.has_state:
            circuit["accumulator"] = -hs * supplied
        else:
            circuit["charge_supply"] = hs * supplied
    return {
        "pump_hydraulic": tm["q_pump"] * tm["dp"],
        "precompression": tm["q_pump"] * tm["dp"] - tm["m_pump"] * (ha - hb),
        "leakage": tm["m_leak"] * (ha - hb),
        "compression": tm["m_a"] * ha + tm["m_b"] * hb - (x[2] * cyl.area_a - x[3] * cyl.area_b) * vel,
        **circuit,
        "viscous": loads.viscous * vel,
        "coulomb": loads.coulomb * vel,
        "spring": loads.spring * vel,
        "end_stop_spring": tm["stop_spring"],
        "end_stop_damping": tm["stop_damping"],
        "external": (tm["f_amb"] + loads.external) * vel,
        **shaft,
    }


def fluid_inventory(x: Any, p: PumpCylinderParams) -> Any:
    """The fluid the circuit holds, as its volume at the reference pressure [m^3] (numbers or arrays).

    Parameters
    ----------
    x : array_like
        A state, or states in rows (``SimulationResult.states``) [SI].
    p : PumpCylinderParams
        The plant.

    Returns
    -------
    float or numpy.ndarray
        ``(rho_a V_a + rho_b V_b + rho_s V_l)/rho_0``: both chamber lines and the liquid in a charge
        accumulator, ``V_l = V_0 - V_g`` at the gas pressure (:mod:`vdesign.hydraulics.density`). A closed
        circuit keeps it; a charged one changes it by what its supply delivers.

    Examples
    --------
    >>> p = thesis_params()
    >>> x0 = PUMP_CYLINDER.initial_state(p)
    >>> va, vb = p.cylinder.volume_a0, p.cylinder.volume_b0
    >>> import math
    >>> math.isclose(float(fluid_inventory(x0, p)), (va + vb) * math.exp((5e5 - 101325.0) / 7e5))
    True
    """
    xs = np.asarray(x, dtype=float)
    va, vb = chamber_volumes(p.cylinder, xs[..., 0])
    ra = density_ratio(xs[..., 2], p.bulk_modulus, p.air)
    total = va * ra + vb * density_ratio(xs[..., 3], p.bulk_modulus, p.air)
    if p.circuit is not None and p.circuit.has_state:
        assert p.circuit.accumulator is not None
        gas = xs[..., -1]
        p_s = gas_pressure(p.circuit.accumulator, gas)
        total = total + liquid_volume(p.circuit.accumulator, gas) * density_ratio(p_s, p.bulk_modulus, p.air)
    return total


def model_acceleration(x: Any, p: PumpCylinderParams, t: Any = None) -> Any:
    """Acceleration from position, velocity and pressures, end stops left out (thesis eq 4-1) [m/s^2] (a load
    profile over time only with ``t`` [s]: a controller's model does not know the schedule)."""
    loads = load_forces(p.load, x[0], x[1], t)
    return (piston_force(p.cylinder, x[2], x[3]) - loads.total) / p.load.mass


def jerk_model(x: Any, p: PumpCylinderParams, command_sign: float = 1.0) -> tuple[Any, Any]:
    """``(f, b)`` of the third-order model ``x''' = f + b y`` at state ``x`` (thesis eq 4-6, corrected).

    Parameters
    ----------
    x : array_like
        ``[position, velocity, pressure_a, pressure_b]`` [SI] (numbers or CasADi symbols).
    p : PumpCylinderParams
        The model.
    command_sign : float
        Sign of the offset ``y`` that ``b`` is for (the pump's inlet is B for ``y >= 0``, A below).

    Notes
    -----
    Differentiating the force balance (4-1) and substituting (4-3), (4-4) (no end stops, no cavitation;
    ``B_i`` each chamber's modulus at its pressure, :func:`chamber_modulus`; ``alpha = x''``), with the pump's
    mass at its inlet density (``r_i = rho(P_i)``; into A ``k_p y r_b/r_a``, out of B ``k_p y`` for ``y > 0``)
    and the gap's at its high side's ``r_up``:

    ``b = k_p (a_a B_a/V_a s_a + a_b B_b/V_b s_b) / m`` with ``(s_a, s_b) = (r_b/r_a, 1)`` for ``y >= 0`` and
    ``(1, r_a/r_b)`` below;

    ``f = -[(a_a^2 B_a/V_a + a_b^2 B_b/V_b) v + L_f (P_a - P_b)(a_a B_a/V_a r_up/r_a + a_b B_b/V_b r_up/r_b)
    + (b_p + f_c sech^2(v/v_s)/v_s) alpha + k v] / m``

    For ``a_a = a_b = a``, ``L_f = f_c = k = 0`` and an incompressible fluid (``r_a = r_b``) this is eq 4-6:
    ``b = B k_p a/m (1/V_a + 1/V_b)``, ``f = -[B a^2 (1/V_a + 1/V_b) v + b_p x''] / m`` (the OCR of 4-2/4-6
    prints ``b_p x'''``-like slips and keeps a ``df_c/dt`` it says it drops; the leakage term is new: eq 4-4 has
    it, 4-5 sets it to zero). ``alpha`` is evaluated from the measured pressures and velocity.
    """
    ns = math_for(x[0], x[1], x[2], x[3])
    pos, vel, pa, pb = x[0], x[1], x[2], x[3]
    cyl, load = p.cylinder, p.load
    va, vb = chamber_volumes(cyl, pos)
    ca = cyl.area_a * chamber_modulus(p, pa) / va
    cb = cyl.area_b * chamber_modulus(p, pb) / vb
    ra, rb = density_ratio(pa, p.bulk_modulus, p.air), density_ratio(pb, p.bulk_modulus, p.air)
    alpha = model_acceleration(x, p)
    sech2 = 1.0 - ns.tanh(vel / load.coulomb_velocity) ** 2
    friction_slope = load.viscous + load.coulomb * sech2 / load.coulomb_velocity
    dp = pa - pb
    upstream = ns.maximum(ra, rb)
    f_ = (
        -(
            (cyl.area_a * ca + cyl.area_b * cb) * vel
            + p.leakage_coefficient * dp * (ca * upstream / ra + cb * upstream / rb)
            + friction_slope * alpha
            + load.spring * vel
        )
        / load.mass
    )
    inflow = ca * rb / ra + cb if command_sign >= 0.0 else ca + cb * ra / rb
    b_ = p.pump_constant * inflow / load.mass
    return f_, b_


def _input_delay(p: PumpCylinderParams) -> float:
    return 0.0


def _input_limit(p: PumpCylinderParams) -> float:
    return p.stator.travel


def _timed(p: Any) -> bool:
    """Whether a load profile depends on time (the plant then takes ``t``); a module-level name, so the
    compiled loop's structure key (:func:`vdesign.codegen.structure_key`) stays stable."""
    return bool(p.load.timed)


PUMP_CYLINDER = Plant(
    name="pump-cylinder",
    f=f,
    state_names=state_names,
    state_scale=state_scale,
    initial_state=initial_state,
    outputs=outputs,
    power_terms=power_terms,
    input_delay=_input_delay,
    input_limit=_input_limit,
    stiffness_probes=_stiffness_probes,
    stiffness_commands=_stiffness_commands,
    step_bound=_step_bound,
    timed=_timed,
)
