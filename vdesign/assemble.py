"""Build the frozen parameter objects of a run from a validated :class:`vdesign.study.Study`.

Everything study-specific happens here (pydantic stays at the edge): the pump model fills the plant's
``pump_constant`` and ``leakage_coefficient``; the fluid section gives the effective bulk modulus and the
vapour pressure; controller model values default to the plant's own. Checks that need more than one
section (a trajectory beyond the stroke, a controller missing a gain) raise :class:`StudyError` with the
dotted key.

Examples
--------
>>> from vdesign.study import parse_study
>>> table_i = {"speed": "1750 rpm", "stator_radius": "17 mm", "rotor_radius": "16 mm", "vane_width": "3.3 mm",
...            "depth": "16 mm", "vane_count": 4, "max_offset": "0.7 mm"}  # the thesis pump
>>> rig = {"pump": table_i, "fluid": {"preset": "water"}, "cylinder": {"bore": "19.05 mm", "stroke": "101.6 mm"},
...        "load": {"mass": "10 kg", "viscous": "400 N*s/m"},  # the thesis rig (chapter II, Table II)
...        "controller": {"type": "smc", "lambda": "19.5 1/s", "gain": "2e7 mm/s^3"},  # Table III
...        "trajectory": {"amplitude": "20 mm", "frequency": "1 Hz", "duration": "5 s"}}
>>> setup = setup_from_study(parse_study(rig, name="doc"))
>>> setup.plant.name, round(setup.params.pump_constant, 3)
('pump-cylinder', 0.081)
>>> try:
...     duty = {"amplitude": "80 mm", "frequency": "1 Hz", "duration": "5 s"}
...     setup_from_study(parse_study(rig | {"trajectory": duty}, name="doc"))
... except StudyError as exc:
...     print(exc)
trajectory.amplitude: the reference reaches 80 mm, beyond the 50.8 mm half stroke (cylinder.stroke)
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from vdesign.actuator import (
    _fail,
    build_fluid,
    build_pump,
    bulk_modulus,
    charge_pressure,
    circuit_spec,
    cylinder_from_study,
    entrained_air,
    holding_pressures,
    load_from_study,
    pump_numbers,
    vane_pump_torque,
)
from vdesign.control.base import Controller, OpenLoop
from vdesign.control.pid import PID
from vdesign.control.smc import SlidingMode
from vdesign.control.smith import SmithPID
from vdesign.hydraulics.accumulator import Accumulator
from vdesign.hydraulics.circuit import (
    PRECHARGE_RATIO,
    Circuit,
    default_accumulator_volume,
    stroke_exchange,
)
from vdesign.hydraulics.cylinder import Cylinder
from vdesign.hydraulics.load import Load
from vdesign.hydraulics.stator import Stator
from vdesign.plants import Plant
from vdesign.plants.linear import LINEAR, LinearParams
from vdesign.plants.pump_cylinder import PUMP_CYLINDER, PumpCylinderParams, PumpTorque
from vdesign.plants.valve_cylinder import VALVE_CYLINDER, ValveCylinderParams
from vdesign.pumps.piston import PistonPump
from vdesign.simulation import SimulationResult, SimulationSetup, simulate
from vdesign.study import Study, StudyError
from vdesign.trajectory import Trajectory

__all__ = [
    "setup_from_study",
    "run_study",
    "circuit_spec",
    "charge_pressure",
    "check_sampling",
    "reference_frequency",
    "MIN_SAMPLES_PER_PERIOD",
    "MIN_WINDOW_SAMPLES",
    "plant_from_study",
    "pump_plant_from_study",
    "valve_plant_from_study",
    "supply_pump_losses",
    "load_sensing_twin",
    "controller_from_study",
    "auto_gains",
    "tuning_used",
    "linear_plant_from_study",
    "velocity_plant_from_study",
    "trajectory_from_study",
    "vane_pump",
    "pump_torque",
    "statespace_plant_from_study",
    "lqg_design_from_study",
    "lqg_controller_from_study",
    "lqg_loop_report",
]


def vane_pump(study: Study) -> Any:
    """The study's :class:`vdesign.pumps.VanePump`, or a StudyError naming the key."""
    if study.pump.type != "vane":
        raise _fail("pump.type", "this needs a vane pump (stator offset input)")
    return build_pump(study)


def _fluid(study: Study) -> Any:
    return build_fluid(study)


def pump_torque(pump: Any) -> PumpTorque:
    """The shaft-torque numbers of a :class:`vdesign.pumps.VanePump` for the plant (:class:`PumpTorque`), from
    :func:`vdesign.actuator.vane_pump_torque`."""
    drag, friction, slope = vane_pump_torque(pump)
    return PumpTorque(speed=float(pump.speed), drag=drag, friction=friction, friction_slope=slope)


def _circuit(study: Study, cyl: Cylinder, bulk: float, load: Load) -> Circuit:
    """The plant's :class:`Circuit`; valve and accumulator sized to the duty."""
    spec = circuit_spec(study)
    p_c = charge_pressure(study)
    if spec.kind == "closed":
        return Circuit("closed", p_c, margin=spec.margin)
    from vdesign.plants.valve_cylinder import load_demand
    from vdesign.trajectory import sample

    traj = trajectory_from_study(study)
    rate = study.simulation.control_rate
    t = np.arange(max(2, int(round(traj.duration * rate)))) / rate
    ref = sample(traj, t)
    v_peak = float(np.max(np.abs(ref.velocity)))
    force = np.asarray(load_demand(load, ref.position, ref.velocity, ref.acceleration, t), dtype=float)
    dp_peak = max(float(np.max(force, initial=0.0)) / cyl.area_a, float(-np.min(force, initial=0.0)) / cyl.area_b)
    try:
        valve = spec.valve(max(cyl.area_a * v_peak, 1e-9))
        accumulator = None
        if spec.supply_kind == "accumulator":
            pre = spec.accumulator_precharge if spec.accumulator_precharge is not None else PRECHARGE_RATIO * p_c
            volume = spec.accumulator_volume
            if volume is None:
                side = 0.5 * (cyl.volume_a0 + cyl.volume_b0)
                exchange = max(float(stroke_exchange(cyl.area_a, cyl.area_b, cyl.stroke, side, bulk, dp_peak)), 1e-9)
                volume = float(default_accumulator_volume(exchange, p_c, pre, spec.polytropic_exponent))
            accumulator = Accumulator(volume, pre, spec.polytropic_exponent)
        return Circuit(spec.kind, p_c, valve, accumulator, margin=spec.margin)
    except ValueError as exc:
        text = str(exc)
        key = "circuit.accumulator_precharge" if "precharge" in text else "circuit"
        raise _fail(key, text) from None


def _piston_torque(study: Study) -> PumpTorque:
    """The shaft-torque numbers of the study's piston pump for the plant (:class:`PumpTorque`).

    ``drag`` the viscous drag of pistons, slippers and valve plate, ``friction`` the seal (and any constant
    ``loss_torque``), ``friction_slope`` the mixed friction per pascal: the terms of
    :func:`vdesign.pumps.piston_block.piston_loss_torque` at the largest swash angle, the loss model the piston
    design sizes with (:mod:`vdesign.sizing.piston`).
    """
    pump = piston_pump(study)
    loss = pump.losses
    if loss is None:
        return PumpTorque(speed=float(pump.speed), friction=float(pump.loss_torque))
    return PumpTorque(
        speed=float(pump.speed),
        drag=float(loss.drag),
        friction=float(loss.friction) + float(pump.loss_torque),
        friction_slope=float(loss.friction_slope),
    )


def plant_from_study(study: Study) -> tuple[Plant, Any]:
    """The study's plant model and its parameters."""
    if study.load.profile and study.plant.type in ("linear", "statespace"):
        raise _fail("load.profile", f"the {study.plant.type} plant has no load model to apply it to (the "
                    "pump-cylinder and valve-cylinder plants have)")  # fmt: skip
    if study.plant.type == "linear":
        pl = study.plant
        travel = study.stator.travel or study.pump.need("max_offset", "a linear plant without [stator] travel")
        params = LinearParams(
            gain=float(pl.gain or 0.0),
            pole=float(pl.pole or 0.0),
            delay=float(pl.delay or 0.0),
            input_limit=travel,
            position_scale=max(abs(float(study.trajectory.need("amplitude", "a linear plant"))), 1e-3),
        )
        return LINEAR, params
    if study.plant.type == "valve-cylinder":
        return VALVE_CYLINDER, valve_plant_from_study(study)
    if study.plant.type == "statespace":
        from vdesign.plants.statespace import STATESPACE

        return STATESPACE, statespace_plant_from_study(study)
    if study.plant.type != "pump-cylinder":
        raise _fail("plant.type", f"{study.plant.type!r} is not simulated by vdesign.simulation yet")
    return PUMP_CYLINDER, pump_plant_from_study(study)


def pump_plant_from_study(study: Study) -> PumpCylinderParams:
    """The pump-controlled cylinder of a study (also the twin of the valve baseline), with the pump's torque."""
    cyl = cylinder_from_study(study)
    load = load_from_study(study)
    k_p, l_f, max_offset = pump_numbers(study)
    st = study.stator
    stator = Stator(
        travel=st.travel if st.travel is not None else max_offset,
        model=st.model,
        damping=st.damping,
        rate_limit=st.rate_limit,
        # an ideal stator has no bandwidth; StudySection requires one for a second-order stator
        **({} if st.bandwidth is None else {"bandwidth": st.bandwidth}),
    )
    fluid = _fluid(study)
    c = study.cylinder
    p_c = charge_pressure(study)
    if p_c <= fluid.vapour_pressure:
        key = "circuit.charge_pressure" if study.circuit.charge_pressure is not None else "cylinder.precharge"
        raise _fail(key, f"must exceed the fluid's vapour pressure {fluid.vapour_pressure:g} Pa")
    if abs(c.initial_position) >= cyl.stroke / 2.0:
        raise _fail("cylinder.initial_position", f"must lie inside the +-{cyl.stroke / 2 * 1e3:g} mm half stroke")
    mean_volume = 0.5 * (cyl.volume_a0 + cyl.volume_b0)
    bulk = bulk_modulus(study, mean_volume, p_c)
    circuit = _circuit(study, cyl, bulk, load)
    p_a0, p_b0 = _static_pressures(study, cyl, load, p_c, circuit)
    params = PumpCylinderParams(
        cylinder=cyl,
        load=load,
        stator=stator,
        pump_constant=k_p,
        leakage_coefficient=l_f,
        bulk_modulus=bulk,
        vapour_pressure=fluid.vapour_pressure,
        precharge=p_c,
        initial_position=c.initial_position,
        cavitation_width=max(min(0.02 * p_c, 5e3), 100.0),  # as _static_pressures' floor
        torque=pump_torque(vane_pump(study)) if study.pump.type == "vane" else _piston_torque(study),
        circuit=circuit,
        air=entrained_air(study, mean_volume, fluid.vapour_pressure),
        initial_pressures=(p_a0, p_b0),
    )
    return params


def _static_pressures(study: Study, cyl: Cylinder, load: Load, charge: float, circuit: Circuit) -> tuple[float, float]:
    """Chamber pressures that hold the load at rest at the start position (:func:`vdesign.actuator.holding_pressures`
    of :func:`vdesign.hydraulics.load.actuator_force` at ``t = 0``): a run with a steady load starts in equilibrium.

    A closed circuit whose trapped fluid cannot hold the load (the low side would fall to the vapour pressure) starts
    with the low side at the vapour pressure plus the plant's cavitation band and the high side ``dp`` above it: the
    state it cavitates into (the run's cavitation diagnosis reports it).
    """
    from vdesign.hydraulics.cylinder import chamber_volumes
    from vdesign.hydraulics.load import actuator_force

    x0 = study.cylinder.initial_position
    force = float(actuator_force(load, x0, 0.0, 0.0, 0.0))
    va, vb = chamber_volumes(cyl, x0)
    p_a, p_b = holding_pressures(force, cyl.area_a, cyl.area_b, charge, circuit.kind != "closed", float(va), float(vb))
    floor = _fluid(study).vapour_pressure + max(min(0.02 * charge, 5e3), 100.0)  # the plant's cavitation band
    low = min(p_a, p_b)
    if low < floor:
        p_a, p_b = p_a + floor - low, p_b + floor - low
    return p_a, p_b


def piston_pump(study: Study) -> PistonPump:
    """The study's :class:`vdesign.pumps.piston.PistonPump`, or a StudyError naming ``pump.type``."""
    pump = build_pump(study)
    if not isinstance(pump, PistonPump):
        raise _fail("pump.type", 'this needs a piston pump (type = "piston")')
    return pump


#: Relief-valve pressure override (rise over cracking at full flow) as a fraction of the supply pressure above
#: tank: direct-acting relief valves show 5-10 % (:class:`vdesign.hydraulics.supply.Supply`), so 7 %.
RELIEF_OVERRIDE_FRACTION = 0.07

#: Extra valve rating over what the duty needs (Moog sizing guide: "increase by 10 % for margin"), as
#: :func:`vdesign.plants.valve_cylinder.size_baseline`.
VALVE_FLOW_MARGIN = 0.1


def valve_plant_from_study(
    study: Study,
    trajectory: Trajectory | None = None,
    duty: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> ValveCylinderParams:
    """The valve-controlled twin of the study's pump plant: same cylinder, load, fluid and start position.

    ``[valve]`` and ``[supply]`` give the valve and supply (defaults of :class:`~vdesign.hydraulics.valve.Valve`
    and :class:`~vdesign.hydraulics.supply.Supply` when absent). With ``[valve] size = "auto"`` (default)
    the valve, and the supply pressure unless ``[supply] pressure`` or ``[efficiency] supply_pressure`` gives
    it, are sized for the duty along ``trajectory`` (default the study's) by
    :func:`vdesign.plants.valve_cylinder.size_baseline`, compression flow included (``force_rate``,
    ``bulk_modulus``), and the valve's natural frequency raised to
    :func:`vdesign.plants.valve_cylinder.valve_bandwidth` unless ``[valve] natural_frequency`` is written, so the
    baseline is not a straw man. ``duty`` (force [N], velocity [m/s], force rate
    [N/s] samples, as :func:`duty_cycle`) sizes it for another duty, e.g. every point of a sweep at once. The
    supply pump's flow is sized to the duty's peak (:func:`vdesign.plants.valve_cylinder.peak_supply_flow`, plus
    the valve's 10 % margin) unless ``[supply] pump_flow`` gives it, and with ``[supply] losses = "pump"``
    (default) it pays the vane pump's loss models (:func:`supply_pump_losses`).
    """
    from vdesign.hydraulics.supply import ATMOSPHERE, Supply
    from vdesign.hydraulics.valve import Valve
    from vdesign.plants.valve_cylinder import (
        check_drive,
        from_pump_params,
        peak_supply_flow,
        size_baseline,
        valve_bandwidth,
    )

    pump_params = pump_plant_from_study(study)
    fluid = _fluid(study)
    vs, ss, eff = study.valve, study.supply, study.efficiency
    try:
        valve = (
            Valve()
            if vs is None
            else Valve(
                rated_flow=vs.rated_flow,
                rated_pressure_drop=vs.rated_pressure_drop,
                natural_frequency=vs.natural_frequency,
                damping=vs.damping,
                underlap=vs.underlap,
                open_centre=vs.open_centre,
            )
        )
    except ValueError as exc:
        raise _fail("valve", str(exc).removeprefix("valve ")) from None
    gauge = ss.pressure if ss is not None and ss.pressure is not None else eff.supply_pressure
    eta = ss.pump_efficiency if ss is not None and ss.pump_efficiency is not None else eff.supply_pump_efficiency
    kwargs: dict[str, Any] = {"pump_efficiency": eta}
    if ss is not None:
        kwargs["model"] = "ideal" if ss.model == "load-sensing" else ss.model  # the fixed supply it is sized from
        if ss.relief_override is not None:
            kwargs["relief_override"] = ss.relief_override
        if ss.pump_flow is not None:
            kwargs["pump_flow"] = ss.pump_flow
    if gauge is not None:
        kwargs["pressure"] = ATMOSPHERE + gauge
    supply = Supply(tank_pressure=ATMOSPHERE, **kwargs)
    if vs is None or vs.size == "auto":
        if duty is None:
            traj = trajectory if trajectory is not None else trajectory_from_study(study)
            duty = _duty(study, pump_params, traj)
        force, vel, rate = duty
        common: dict[str, Any] = {"force_rate": rate, "bulk_modulus": pump_params.bulk_modulus}
        written_wn = vs is not None and "natural_frequency" in vs.model_fields_set
        try:
            if gauge is None:
                valve, supply = size_baseline(
                    force,
                    vel,
                    pump_params.cylinder,
                    fluid.density,
                    valve,
                    supply,
                    flow_margin=VALVE_FLOW_MARGIN,
                    mass=None if written_wn else pump_params.load.mass,
                    **common,
                )
            else:
                need = check_drive(force, vel, pump_params.cylinder, valve, supply, fluid.density, **common)
                if math.isfinite(need.needed_rated_flow):  # a supply too low stays too low: check_drive says so
                    valve = replace(valve, rated_flow=(1.0 + VALVE_FLOW_MARGIN) * max(need.needed_rated_flow, 1e-12))
                if not written_wn:
                    fast = valve_bandwidth(pump_params.cylinder, pump_params.load.mass, pump_params.bulk_modulus)
                    valve = replace(valve, natural_frequency=max(valve.natural_frequency, fast))
                peak = peak_supply_flow(force, vel, pump_params.cylinder, **common)
                supply = replace(supply, pump_flow=(1.0 + VALVE_FLOW_MARGIN) * peak)
        except ValueError as exc:
            raise _fail("valve.size", str(exc)) from None
        if ss is not None and ss.pump_flow is not None:
            supply = replace(supply, pump_flow=ss.pump_flow)
    head = supply.pressure - supply.tank_pressure
    if ss is None or ss.relief_override is None:
        supply = replace(supply, relief_override=RELIEF_OVERRIDE_FRACTION * head)
    if ss is None or ss.losses == "pump":
        supply = replace(supply, losses=supply_pump_losses(study, supply.pump_flow, head))
    params = from_pump_params(pump_params, density=fluid.density, valve=valve, supply=supply)
    if ss is not None and ss.model == "load-sensing":
        if duty is None:
            traj = trajectory if trajectory is not None else trajectory_from_study(study)
            duty = _duty(study, pump_params, traj)
        params = load_sensing_twin(study, params, duty)
    return params


def load_sensing_twin(
    study: Study, params: ValveCylinderParams, duty: tuple[np.ndarray, np.ndarray, np.ndarray]
) -> ValveCylinderParams:
    """``params`` with its supply made a load-sensing pump for the same valve and duty.

    The margin is ``[supply] ls_margin`` when the study gives it, else the rule of
    :func:`vdesign.plants.valve_cylinder.size_load_sensing` (the sized valve, fully open, passes its flow reserve
    at the margin); the pressure compensator is set by the same function and the pump's flow is the duty's peak
    plus the reserve, unless ``[supply] pressure`` and ``pump_flow`` give them on a ``model = "load-sensing"``
    supply (on a fixed one they are the fixed supply's), and the pump pays
    the same loss model as the fixed supply's (re-sized for its flow at the compensator's pressure).

    Parameters
    ----------
    study : Study
        Gives ``[supply]`` and the pump the loss model is scaled from.
    params : ValveCylinderParams
        The fixed-pressure baseline (its valve is kept).
    duty : (array, array, array)
        Force [N], velocity [m/s] and force rate [N/s] samples (:func:`duty_cycle`).
    """
    from vdesign.hydraulics.supply import ATMOSPHERE
    from vdesign.plants.valve_cylinder import size_load_sensing

    ss = study.supply
    force, vel, rate = duty
    try:
        supply = size_load_sensing(
            force,
            vel,
            params.cylinder,
            params.density,
            params.valve,
            replace(params.supply, model="ideal", losses=None),
            flow_margin=VALVE_FLOW_MARGIN,
            force_rate=rate,
            bulk_modulus=params.bulk_modulus,
            ls_margin=ss.ls_margin if ss is not None else None,
        )
        if ss is not None and ss.model == "load-sensing":  # else they are the fixed-pressure supply's
            if ss.pressure is not None:
                supply = replace(supply, pressure=ATMOSPHERE + ss.pressure)
            if ss.pump_flow is not None:
                supply = replace(supply, pump_flow=ss.pump_flow)
    except ValueError as exc:
        raise _fail("supply.ls_margin", str(exc)) from None
    if params.supply.losses is not None:
        supply = replace(
            supply, losses=supply_pump_losses(study, supply.pump_flow, supply.pressure - supply.tank_pressure)
        )
    return replace(params, supply=supply)


def supply_pump_losses(study: Study, flow: float, head: float) -> Any:
    """The valve baseline's supply pump: the study's pump made a fixed-displacement pump for ``flow``.

    A vane pump keeps the study's cross-section, clearances, fluid and shaft speed, runs at full offset, and its
    depth (axial length) is set so that its net flow at ``head`` is ``flow``: displacement, tip and side
    leakage, drag and tip friction all follow the depth (:mod:`vdesign.pumps.losses`), so the valve circuit pays
    the same loss models as the displacement-controlled pump (:class:`vdesign.hydraulics.supply.SupplyPumpLosses`).
    A piston pump keeps its count, swash angle, clearances and speed and is scaled geometrically (piston diameter
    and pitch radius by one factor, the displacement by its cube) to that flow; its drag and friction follow from
    the piston loss model of the scaled pump (:func:`_piston_torque`), its leakage is the study's.

    Parameters
    ----------
    study : Study
        Gives ``[pump]`` and ``[fluid]``.
    flow : float
        Net flow the supply pump must deliver [m^3/s].
    head : float
        Supply pressure above tank [Pa].

    Returns
    -------
    SupplyPumpLosses

    Raises
    ------
    StudyError
        ``supply.losses`` when no depth makes the pump deliver ``flow`` at ``head`` (it leaks more than it pumps).
    """
    from scipy.optimize import brentq

    if study.pump.type == "piston":
        return _piston_supply_losses(study, flow, head)
    pump = vane_pump(study)

    def at(depth: float) -> Any:
        return replace(pump, geometry=replace(pump.geometry, depth=depth))

    def short(depth: float) -> float:
        return float(at(depth).net_flow(pump.max_control, head)) - flow

    lo, hi = 1e-3 * pump.geometry.depth, 1e3 * pump.geometry.depth
    if short(hi) < 0.0 or short(lo) > 0.0:
        msg = (f"a vane pump of the study's cross-section cannot deliver {flow * 6e4:.3g} L/min at "
               f"{head * 1e-5:.3g} bar (it leaks more than it pumps); give losses = 'efficiency'")  # fmt: skip
        raise _fail("supply.losses", msg)
    sized = at(brentq(short, lo, hi, xtol=1e-9 * pump.geometry.depth, rtol=1e-12))
    torque = pump_torque(sized)
    return _supply_losses(torque, float(sized.leakage_coefficient()))


def _piston_supply_losses(study: Study, flow: float, head: float) -> Any:
    """:func:`supply_pump_losses` of a piston study: its pump scaled geometrically to deliver ``flow`` at ``head``."""
    from scipy.optimize import brentq

    base = piston_pump(study)
    d = study.pump.need("piston_diameter", "the valve baseline's supply pump")
    r = study.pump.need("pitch_radius", "the valve baseline's supply pump")

    def scaled(factor: float) -> Study:
        return study.with_changes({"pump.piston_diameter": f"{d * factor!r} m",
                                   "pump.pitch_radius": f"{r * factor!r} m"})  # fmt: skip

    def short(factor: float) -> float:
        return float(piston_pump(scaled(factor)).net_flow(base.max_control, head)) - flow

    lo, hi = 0.05, 20.0
    if short(hi) < 0.0 or short(lo) > 0.0:
        msg = (f"a piston pump of the study's count and swash angle cannot deliver {flow * 6e4:.3g} L/min at "
               f"{head * 1e-5:.3g} bar (it leaks more than it pumps); give losses = 'efficiency'")  # fmt: skip
        raise _fail("supply.losses", msg)
    sized = scaled(brentq(short, lo, hi, xtol=1e-12, rtol=1e-12))
    torque = _piston_torque(sized)
    return _supply_losses(torque, float(piston_pump(sized).leakage_coefficient()))


def _supply_losses(torque: PumpTorque, leakage: float) -> Any:
    """The supply pump's :class:`vdesign.hydraulics.supply.SupplyPumpLosses` from its shaft-torque numbers and its
    leakage coefficient [m^3/(s Pa)]."""
    from vdesign.hydraulics.supply import SupplyPumpLosses

    return SupplyPumpLosses(speed=torque.speed, leakage_coefficient=leakage, drag=torque.drag,
                            friction=torque.friction, friction_slope=torque.friction_slope)  # fmt: skip


def duty_cycle(study: Study, trajectory: Trajectory | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Demanded force [N], velocity [m/s] and force rate [N/s] along the trajectory, at the control samples.

    The force is :func:`vdesign.plants.valve_cylinder.load_demand` (``m a + F_load``); its rate is the
    difference quotient of that at the control rate.
    """
    traj = trajectory if trajectory is not None else trajectory_from_study(study)
    return _duty(study, pump_plant_from_study(study), traj)


def _duty(study: Study, params: PumpCylinderParams, traj: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from vdesign.plants.valve_cylinder import load_demand
    from vdesign.trajectory import sample

    rate = study.simulation.control_rate
    t = np.arange(max(2, int(round(traj.duration * rate)))) / rate
    ref = sample(traj, t)
    force = np.asarray(load_demand(params.load, ref.position, ref.velocity, ref.acceleration, t), dtype=float)
    return force, np.asarray(ref.velocity, dtype=float), np.gradient(force, t)


def controller_from_study(study: Study, plant: Plant, params: Any) -> Controller:
    """The study's controller at ``1/control_rate``; model values default to the plant's own.

    With ``[controller] tuning = "auto"`` (default) the gains the study leaves out come from the linearised
    plant (:func:`auto_gains`, rules of :mod:`vdesign.control.tuning`); gains written in the study win, key by
    key. ``tuning = "given"`` takes every gain from the study (the schema requires them).
    """
    inner = _feedback_law(study, plant, params)
    if study.swashplate is None:
        return inner
    return stepper_drive(study, plant, params, inner)


def stepper_drive(study: Study, plant: Plant, params: Any, inner: Controller) -> Controller:
    """``inner`` behind the study's stepper-driven swashplate (:class:`vdesign.control.stepped.StepperDriven`)."""
    from vdesign.control.stepped import StepperDriven
    from vdesign.pumps.piston import SwashplateParameters
    from vdesign.pumps.stepper import Stepper

    sw = study.swashplate
    assert sw is not None
    if study.pump.type != "piston" or plant is not PUMP_CYLINDER:
        raise _fail("swashplate", "a stepper-driven swashplate drives a piston pump ([pump] type = \"piston\") on the "
                    "pump-cylinder plant")  # fmt: skip
    pump = piston_pump(study)

    def value(key: str) -> float:
        v = getattr(sw, key)
        assert v is not None  # SwashplateSection._complete
        return float(v)

    stepper = Stepper(value("step_angle"), value("max_step_rate"), value("max_acceleration"), value("holding_torque"))
    if stepper.step_angle > pump.max_angle:
        raise _fail("swashplate.step_angle", f"{math.degrees(stepper.step_angle):g} deg is above the pump's max_angle "
                    f"({math.degrees(pump.max_angle):g} deg): the swashplate could not move")  # fmt: skip
    swash = SwashplateParameters(
        inertia=value("inertia"),
        coulomb_torque=value("coulomb_torque"),
        damping=value("damping"),
        pressure_torque_1=value("pressure_torque_1"),
        pressure_torque_2=value("pressure_torque_2"),
        barrel_torque_1=value("barrel_torque_1"),
        barrel_torque_2=value("barrel_torque_2"),
    )
    return StepperDriven(inner, stepper, swash, max_angle=pump.max_angle)


def velocity_controller(study: Study, plant: Plant, params: Any) -> Controller:
    """The PID of a velocity loop (:class:`vdesign.control.velocity.VelocityPID`), filter as written.

    With ``tuning = "auto"`` the gains the study leaves out come from the PI rule of
    :func:`vdesign.control.tuning.pid_gains` on the velocity the loop measures
    (:func:`velocity_plant_from_study`), in the loop's units: ``k = k_SI error_scale command_scale / limit``
    (the PID acts on the error over ``error_scale`` and its output over ``command_scale`` is the fraction of the
    actuator's full command ``limit``).
    """
    from vdesign.control.tuning import pid_gains
    from vdesign.control.velocity import VelocityPID

    ctl, sensor = study.controller, study.sensor
    if ctl.type != "pid":
        raise _fail("controller.type", f"a velocity loop runs a pid; {ctl.type} is written for position tracking "
                    "(its model or law tracks a position reference and its derivatives)")  # fmt: skip
    if ctl.error_scale is None:
        raise _fail("controller.error_scale", "a velocity loop needs the velocity one unit of error stands for "
                    '(e.g. "1 cm/s"): the gains act on the error in that unit')  # fmt: skip
    if sensor.velocity_filter is None or sensor.velocity_cutoff is None:
        key = "sensor.velocity_filter" if sensor.velocity_filter is None else "sensor.velocity_cutoff"
        raise _fail(key, "a velocity loop measures the velocity by a filtered difference of the position: give "
                    'velocity_filter ("first-order" or "second-order") and velocity_cutoff')  # fmt: skip
    dt = 1.0 / study.simulation.control_rate
    if not sensor.velocity_cutoff < 0.5 / dt:
        raise _fail("sensor.velocity_cutoff", f"{sensor.velocity_cutoff:g} Hz is not below the Nyquist frequency "
                    f"{0.5 / dt:g} Hz of the control rate")  # fmt: skip
    limit = plant.input_limit(params)
    written = {k: getattr(ctl, k) for k in _TUNED["pid"] if getattr(ctl, k) is not None}
    gains: dict[str, Any] = {}
    if tuning_used(study) == "auto":
        _no_stepper(study)
        if not (limit > 0.0 and math.isfinite(limit)):
            raise _fail("controller.tuning", "a velocity loop needs a finite actuator limit (the full command)")
        try:
            tuned = pid_gains(velocity_plant_from_study(study, plant, params))
        except ValueError as exc:
            raise _fail("controller.tuning", str(exc)) from None
        scale = float(ctl.error_scale) * ctl.command_scale / limit
        gains = {"kp": tuned.kp * scale, "ki": tuned.ki * scale, "kd": tuned.kd * scale} | _margins(tuned)
    gains |= written
    if gains.get("kp") is None:
        raise _fail("controller.kp", 'a velocity loop with tuning = "given" needs its gains written')
    pid = VelocityPID(
        kp=float(gains["kp"]),
        ki=float(gains.get("ki") or 0.0),
        kd=float(gains.get("kd") or 0.0),
        error_scale=float(ctl.error_scale),
        dt=dt,
        limit=limit,
        cutoff=float(sensor.velocity_cutoff),
        order=1 if sensor.velocity_filter == "first-order" else 2,
        sensor_range=sensor.range,
        derivative_filter=ctl.derivative_filter,
        command_scale=ctl.command_scale,
        derivative_weight=ctl.derivative_weight,
    )
    pid.margins = _tuned_margins(gains, written, _TUNED["pid"])
    return pid


def _feedback_law(study: Study, plant: Plant, params: Any) -> Controller:
    """The study's feedback law before any actuator drive (:func:`controller_from_study`)."""
    ctl = study.controller
    dt = 1.0 / study.simulation.control_rate
    limit = plant.input_limit(params)
    if study.trajectory.quantity == "velocity":
        return velocity_controller(study, plant, params)
    for key, unset in (("error_scale", None), ("command_scale", 1.0)):
        if getattr(ctl, key) != unset:
            raise _fail(f"controller.{key}", 'is for a velocity loop ([trajectory] quantity = "velocity")')
    if ctl.derivative_weight != 0.0 and ctl.type not in ("pid", "smith-pid"):
        msg = f"is the setpoint weight of a pid's derivative; {ctl.type} has none"
        raise _fail("controller.derivative_weight", msg)
    if ctl.type == "open-loop":
        return OpenLoop(dt=dt, limit=limit)
    if ctl.type == "lqg":
        return lqg_controller_from_study(study, params)
    if ctl.type not in ("pid", "smith-pid", "smc"):
        raise _fail("controller.type", f"{ctl.type!r} is not available in vdesign.simulation")
    written = {k: v for k, v in ctl.model_dump(by_alias=True).items() if v is not None and k in _GAIN_KEYS}
    gains = auto_gains(study, plant, params) if tuning_used(study) == "auto" else {}
    gains |= written
    if ctl.type == "pid":
        _require(ctl, ("kp",), gains)
        pid = PID(
            kp=gains["kp"],
            ki=gains.get("ki", 0.0),
            kd=gains.get("kd", 0.0),
            derivative_filter=gains.get("derivative_filter"),
            dt=dt,
            limit=limit,
            derivative_weight=ctl.derivative_weight,
        )
        pid.margins = _tuned_margins(gains, written, _TUNED["pid"])
        return pid
    if ctl.type == "smith-pid":
        _require(ctl, ("kp", "model_gain", "model_pole", "model_delay"), gains)
        smith = SmithPID(
            kp=gains["kp"],
            ki=gains.get("ki", 0.0),
            kd=gains.get("kd", 0.0),
            derivative_filter=gains.get("derivative_filter"),
            model_gain=gains["model_gain"],
            model_pole=gains["model_pole"],
            model_delay=gains["model_delay"],
            dt=dt,
            limit=limit,
            derivative_weight=ctl.derivative_weight,
        )
        smith.margins = _tuned_margins(gains, written, _TUNED["smith-pid"])
        return smith
    _require(ctl, ("lambda", "gain"), gains)
    if isinstance(params, ValveCylinderParams):
        from vdesign.control.valve_flow import ValveFlowSMC

        return ValveFlowSMC(
            lambda_=gains["lambda"],
            gain=gains["gain"],
            plant=params,
            dt=dt,
            boundary_layer=gains.get("boundary_layer"),
            bulk_modulus=ctl.bulk_modulus,
        )
    if not isinstance(params, PumpCylinderParams):
        raise _fail("controller.type", "smc needs the pump-cylinder plant (its f and b, thesis eq 4-6)")
    return SlidingMode(
        lambda_=gains["lambda"],
        gain=gains["gain"],
        model=_smc_model(study, params),
        dt=dt,
        boundary_layer=gains.get("boundary_layer"),
        limit=limit,
    )


#: ``[controller]`` keys that are gains (tuned by ``tuning = "auto"``), as :func:`controller_gains` names them.
_GAIN_KEYS = ("kp", "ki", "kd", "derivative_filter", "model_gain", "model_pole", "model_delay", "lambda", "gain",
              "boundary_layer")  # fmt: skip


#: The gains ``tuning = "auto"`` derives for each controller type (a study that writes them all is not tuned).
_TUNED = {
    "pid": ("kp", "ki", "kd"),
    "smith-pid": ("kp", "ki", "kd", "model_gain", "model_pole", "model_delay"),
    "smc": ("lambda", "gain", "boundary_layer"),
}


def tuning_used(study: Study) -> str:
    """``"auto"`` when ``tuning = "auto"`` derives at least one gain of the study's controller, else ``"given"``.

    >>> from vdesign.study import parse_study
    >>> tuning_used(parse_study({}, name="doc")), tuning_used(parse_study({"controller": {"type": "lqg", "w_i": 1,
    ...     "r": 1}}, name="doc"))
    ('auto', 'given')
    """
    ctl = study.controller
    if ctl.tuning != "auto" or ctl.type not in _TUNED:
        return "given"
    written = ctl.model_dump(by_alias=True)
    return "auto" if any(written.get(key) is None for key in _TUNED[ctl.type]) else "given"


def _smc_model(study: Study, params: PumpCylinderParams) -> PumpCylinderParams:
    """The SMC's model of the pump plant: ``[controller]`` model values over the plant's own.

    Without ``[controller] bulk_modulus`` the model keeps the plant's fluid, so with entrained air its jerk
    model takes each chamber's modulus at the measured pressure
    (:func:`vdesign.plants.pump_cylinder.jerk_model`); a given modulus is the model's constant one.
    """
    ctl = study.controller
    return replace(
        params,
        air=params.air if ctl.bulk_modulus is None else None,
        bulk_modulus=ctl.bulk_modulus if ctl.bulk_modulus is not None else params.bulk_modulus,
        pump_constant=ctl.pump_constant if ctl.pump_constant is not None else params.pump_constant,
        leakage_coefficient=(ctl.leakage_factor if ctl.leakage_factor is not None else params.leakage_coefficient),
        load=replace(params.load, viscous=ctl.damping if ctl.damping is not None else params.load.viscous),
    )


def linear_plant_from_study(study: Study, plant: Plant, params: Any) -> Any:
    """The :class:`vdesign.control.tuning.LinearPlant` of a pump- or valve-controlled study at mid-stroke
    (for the linear and state-space plants, the :class:`vdesign.control.tuning.SampledPlant` of
    :func:`_sampled_plant_from_study`).

    The flow gain is the pump's ``k_p`` (the controller's model value when ``[controller] pump_constant``
    gives one) or the valve's ``k_q`` at zero load (:func:`vdesign.plants.valve_cylinder.flow_gain`: the
    operating point where the valve's flow gain, and so the loop gain, is largest and the margins smallest,
    Merritt 1967 sec. 5.2; the SMC's flow inversion takes the load pressure out at every sample); the
    actuator is the second-order stator or the valve spool, the command limit the stator's travel (none for the
    valve-flow SMC, whose command is a flow); ``charge_valves`` for a pump circuit other than ``closed`` (the
    valve loop has none); the duty peaks are those of the study's trajectory at the control samples, and the
    error tolerance ``[design] tracking_error_limit`` (10 % without ``[design]``) of its amplitude. With entrained
    air in the controller's model the modulus range is that of the chambers over the duty
    (:func:`_duty_modulus_range`).
    """
    from vdesign.control.tuning import LinearPlant
    from vdesign.plants.valve_cylinder import flow_gain
    from vdesign.trajectory import TrajectoryError, sample

    model: PumpCylinderParams | ValveCylinderParams
    if isinstance(params, ValveCylinderParams):
        model, k, actuator = params, flow_gain(params), (params.valve.natural_frequency, params.valve.damping)
        leak, bulk, limit = 0.0, params.bulk_modulus, math.inf  # ValveFlowSMC: its k is a flow, not an offset
    elif isinstance(params, PumpCylinderParams):
        pm = _smc_model(study, params)
        model, k, leak, bulk = pm, pm.pump_constant, pm.leakage_coefficient, pm.bulk_modulus
        actuator = (pm.stator.omega, pm.stator.damping) if pm.stator.has_states else (math.inf, 1.0)
        limit = float(plant.input_limit(params))
    else:
        return _sampled_plant_from_study(study, params)
    traj = trajectory_from_study(study)
    rate = study.simulation.control_rate
    t = np.arange(max(2, int(round(traj.duration * rate)))) / rate
    try:
        ref = sample(traj, t)
    except TrajectoryError as exc:
        raise StudyError(str(exc)) from None
    modulus_range = None
    if isinstance(model, PumpCylinderParams) and model.air is not None:
        modulus_range = _duty_modulus_range(study, model, ref, t)
    frequency = {"sine": traj.frequency, "random": traj.bandwidth}.get(traj.kind, 0.0)
    fraction = study.design.tracking_error_limit if study.design is not None else 0.1
    cyl, load = model.cylinder, model.load
    return LinearPlant(
        flow_gain=float(k),
        area_a=cyl.area_a,
        area_b=cyl.area_b,
        volume_a=cyl.volume_a0,
        volume_b=cyl.volume_b0,
        bulk_modulus=bulk,
        mass=load.mass,
        viscous=load.viscous,
        spring=load.spring,
        leakage=leak,
        actuator_bandwidth=actuator[0],
        actuator_damping=actuator[1],
        control_rate=rate,
        delay=float(plant.input_delay(params)),
        peak_velocity=float(np.max(np.abs(ref.velocity))),
        peak_acceleration=float(np.max(np.abs(ref.acceleration))),
        peak_jerk=float(np.max(np.abs(ref.jerk))),
        duty_frequency=2.0 * math.pi * frequency,
        error_tolerance=fraction * traj.nominal_amplitude,
        command_limit=limit,
        charge_valves=isinstance(params, PumpCylinderParams) and circuit_spec(study).kind != "closed",
        bulk_modulus_range=modulus_range,
    )


def _sampled_plant_from_study(study: Study, params: Any) -> Any:
    """The linear (thesis eq 3-3) or state-space plant as its sampled loop sees it
    (:class:`vdesign.control.tuning.SampledPlant`): eq 3-3 with its own gain, pole and delay, sampled with a
    zero-order hold at the control rate; an identified model's matrices with its tracked output."""
    from vdesign.control.tuning import delayed_plant, discrete_plant
    from vdesign.plants.statespace import StateSpaceParams

    rate = study.simulation.control_rate
    if isinstance(params, LinearParams):
        return delayed_plant(params.gain, params.pole, params.delay, rate)
    if isinstance(params, StateSpaceParams):
        if params.B.shape[1] != 1:
            raise _fail("controller.tuning", f"auto tunes a loop of one input; the model has {params.B.shape[1]}: "
                        'give the gains (tuning = "given")')  # fmt: skip
        k = params.tracked
        return discrete_plant(params.A, params.B, params.C[k], params.D[k], params.sample_time)
    raise _fail(
        "controller.tuning", f'auto has no rule for the {study.plant.type} plant; give the gains (tuning = "given")'
    )


def velocity_plant_from_study(study: Study, plant: Plant, params: Any) -> Any:
    """The plant of a velocity loop as its sampled loop sees it: the study's plant (:func:`linear_plant_from_study`,
    a pump- or valve-cylinder one sampled with a zero-order hold and its input delay) from the command to the
    velocity :class:`vdesign.control.velocity.VelocityPID` measures, the one-sample difference of the position
    through the study's velocity filter (:func:`vdesign.control.tuning.velocity_loop`)."""
    from vdesign.control.tuning import LinearPlant, sampled_plant, velocity_loop

    sensor = study.sensor
    assert sensor.velocity_cutoff is not None  # velocity_controller checks it first
    lin = linear_plant_from_study(study, plant, params)
    if isinstance(lin, LinearPlant):
        a, b, c = lin.statespace()
        lin = sampled_plant(a, b, c, lin.control_rate, lin.delay)
    order = 1 if sensor.velocity_filter == "first-order" else 2
    return velocity_loop(lin, float(sensor.velocity_cutoff), order)


def _duty_modulus_range(study: Study, model: PumpCylinderParams, ref: Any, t: Any) -> tuple[float, float]:
    """Least and largest effective modulus of the chambers over the duty's pressures [Pa] (entrained air).

    The chambers hold the demanded force (:func:`vdesign.plants.valve_cylinder.load_demand`) as at rest
    (:func:`vdesign.actuator.holding_pressures`: a charged circuit's low side at the charge, a closed circuit's
    sides split by volume), from the charge up to the peak chamber pressure; at each, the two chambers' moduli
    at their pressures (:func:`vdesign.plants.pump_cylinder.chamber_modulus`, floored at the vapour pressure)
    weighted as in the hydraulic stiffness, ``sum B_i a_i^2/V_i / sum a_i^2/V_i`` at mid-stroke.
    """
    from vdesign.plants.pump_cylinder import chamber_modulus
    from vdesign.plants.valve_cylinder import load_demand

    cyl = model.cylinder
    force = np.asarray(load_demand(model.load, ref.position, ref.velocity, ref.acceleration, t), dtype=float)
    charged = circuit_spec(study).kind != "closed"
    wa, wb = cyl.area_a**2 / cyl.volume_a0, cyl.area_b**2 / cyl.volume_b0
    moduli = []
    for f in np.append(np.linspace(float(np.min(force)), float(np.max(force)), 21), 0.0):  # and at rest
        p_a, p_b = holding_pressures(float(f), cyl.area_a, cyl.area_b, model.precharge, charged,
                                     cyl.volume_a0, cyl.volume_b0)  # fmt: skip
        b_a, b_b = (float(chamber_modulus(model, max(p, model.vapour_pressure))) for p in (p_a, p_b))
        moduli.append((b_a * wa + b_b * wb) / (wa + wb))
    return min(moduli), max(moduli)


def auto_gains(study: Study, plant: Plant, params: Any) -> dict[str, float]:
    """The gains of ``[controller] type`` tuned to the study's plant (:mod:`vdesign.control.tuning`), SI.

    SMC: ``lambda``, ``gain``, ``boundary_layer`` (a ``lambda`` written in the study sets ``k`` and ``phi``, a
    ``gain`` written sets ``phi``);
    PID: ``kp``, ``ki``, ``kd``; Smith-PID: those and the eq 3-3 model; for both, the tuned loop's
    ``phase_margin`` [deg], ``gain_margin`` [-] and ``crossover`` [rad/s] beside the gains. A StudyError names
    ``controller.tuning`` when no rule applies to the plant.
    """
    from vdesign.control.tuning import LinearPlant, pid_gains, smc_gains, smith_gains

    ctl = study.controller
    _no_stepper(study)
    lin = linear_plant_from_study(study, plant, params)
    if ctl.type == "smc" and not isinstance(lin, LinearPlant):
        msg = 'auto tunes an smc on a pump- or valve-cylinder plant; give the gains (tuning = "given")'
        raise _fail("controller.tuning", msg)
    try:
        if ctl.type == "smc":
            g = smc_gains(lin, _smc_neglects(study, params), lambda_=ctl.lambda_, gain=ctl.gain)
            return {"lambda": g.lambda_, "gain": g.gain, "boundary_layer": g.boundary_layer}
        if ctl.type == "pid":
            p = pid_gains(lin)
            return {"kp": p.kp, "ki": p.ki, "kd": p.kd} | _margins(p)
        sm = smith_gains(lin)
        return {"kp": sm.pid.kp, "ki": sm.pid.ki, "kd": sm.pid.kd, "model_gain": sm.model_gain,
                "model_pole": sm.model_pole, "model_delay": sm.model_delay} | _margins(sm.pid)  # fmt: skip
    except ValueError as exc:
        raise _fail("controller.tuning", str(exc)) from None


def _no_stepper(study: Study) -> None:
    """Auto tuning's linear plants have no model of a stepper-driven swashplate: refuse it, naming the cause.

    Measured on ``studies/velocity_pump.toml`` with its gains left out: the rule's PI (47.7 deg, gain
    margin 2.6 on the linear loop) tracks with 1.3 mm/s rms without the stepper, and cavitates through the
    stepper's step-rate and acceleration limits with it (97 mm/s rms).
    """
    if study.swashplate is not None:
        raise _fail("controller.tuning", "auto tuning has no model of the stepper-driven swashplate (its step rate "
                    'and acceleration limit the loop); give the gains (tuning = "given")')  # fmt: skip


def _margins(p: Any) -> dict[str, float]:
    """The margins of a tuned loop (:class:`vdesign.control.tuning.PIDGains`) as :func:`auto_gains` gives them."""
    return {"phase_margin": float(p.phase_margin), "gain_margin": float(p.gain_margin), "crossover": float(p.crossover)}


def _tuned_margins(gains: dict[str, float], written: dict[str, Any], tuned: tuple[str, ...]) -> Any:
    """``(phase margin, gain margin, crossover)`` of the auto-tuned loop, or None when the study wrote one of its
    gains (the margins are those of the tuned gains only)."""
    if "phase_margin" not in gains or any(key in written for key in tuned):
        return None
    return gains["phase_margin"], gains["gain_margin"], gains["crossover"]


def _smc_neglects(study: Study, params: Any) -> Any:
    """What the study's sliding-mode law leaves out of its model (:data:`vdesign.control.tuning.Neglected`)."""
    from vdesign.control.smc import _auto_mode

    if isinstance(params, ValveCylinderParams):
        from vdesign.control.valve_flow import valve_mode

        # the spool left out of the law's model, or the hydraulics taken as quasi-static (valve_flow)
        return "hydraulics" if valve_mode(params, study.controller.bulk_modulus) == "quasi-static" else "actuator-lag"
    mode = _auto_mode(_smc_model(study, params))
    return {"none": "none", "prefilter": "actuator", "quasi-static": "hydraulics"}[mode]


def smc_robustness(study: Study, plant: Plant, params: Any, controller: Controller) -> Any:
    """The guarantee of the sliding-mode law a pump-cylinder study runs, or None for another controller.

    :class:`vdesign.control.tuning.SMCGains` with the ``lambda``, ``k`` and ``phi`` the law runs (tuned or
    written), the ``k`` the model uncertainty needs at that ``lambda`` and the actuator's authority
    (:func:`vdesign.control.tuning.smc_gains`): :attr:`~vdesign.control.tuning.SMCGains.robust`, the precision
    bound ``2 phi/lambda^2`` and the warning when the gain is below the bound.
    """
    from vdesign.control.tuning import smc_gains

    law = getattr(controller, "inner", controller)  # a law behind an actuator drive (control.stepped)
    law = getattr(law, "smc", law)
    if not isinstance(law, SlidingMode) or not isinstance(params, PumpCylinderParams):
        return None
    lin = linear_plant_from_study(study, plant, params)
    try:
        needed = smc_gains(lin, _smc_neglects(study, params), lambda_=law.lam)
    except ValueError:  # a duty without motion: no uncertainty to bound, no guarantee to state
        return None
    return replace(needed, gain=law.k, boundary_layer=law.boundary_layer)


def _require(ctl: Any, keys: tuple[str, ...], gains: dict[str, float]) -> None:
    for key in keys:
        if gains.get(key) is None:
            raise _fail(f"controller.{key}", f"{ctl.type} controller needs it")


def trajectory_from_study(study: Study) -> Trajectory:
    """The study's reference; a csv file path is taken relative to the study file."""
    tr = study.trajectory
    file = tr.file
    if file is not None and study.source is not None:
        from pathlib import Path

        file = str(Path(study.source).parent / file)  # the study's folder, never the working folder
    runs = "a run of the reference"
    return Trajectory(
        kind=tr.type,
        amplitude=float(tr.need("amplitude", runs)) if tr.type != "csv" else 0.0,
        frequency=float(tr.need("frequency", "a sine reference")) if tr.type == "sine" else 0.0,
        duration=float(tr.need("duration", runs)),
        offset=tr.offset,
        start=tr.start,
        rise_time=tr.rise_time,
        bandwidth=tr.bandwidth,
        seed=tr.seed,
        file=file,
        column=tr.column,
        time_column=tr.time_column,
        unit=tr.unit,
        quantity=tr.quantity,
        origin=study.cylinder.initial_position,
    )


def _check_reach(study: Study, plant: Plant, params: Any, traj: Trajectory) -> None:
    from vdesign.trajectory import TrajectoryError, sample

    rate = study.simulation.control_rate
    t = np.arange(max(1, int(round(traj.duration * rate)))) / rate
    try:
        peak = float(np.max(np.abs(sample(traj, t).position)))
    except TrajectoryError as exc:
        raise StudyError(str(exc)) from None
    key = "trajectory.amplitude" if traj.kind != "csv" else "trajectory.column"
    if traj.quantity == "velocity":
        if isinstance(params, (PumpCylinderParams, ValveCylinderParams)) and peak >= params.cylinder.stroke / 2.0:
            half = params.cylinder.stroke / 2.0
            raise _fail("trajectory.duration", f"the velocity reference carries the piston {peak * 1e3:g} mm from "
                        f"mid-stroke, beyond the {half * 1e3:g} mm half stroke (cylinder.stroke)")  # fmt: skip
        return
    if study.controller.type == "open-loop":
        limit = plant.input_limit(params)
        if peak > limit * (1 + 1e-9):
            raise _fail(
                key, f"the offset command reaches {peak * 1e3:g} mm, beyond the {limit * 1e3:g} mm stator travel"
            )
        return
    if isinstance(params, (PumpCylinderParams, ValveCylinderParams)):
        half = params.cylinder.stroke / 2.0
        if peak >= half:
            raise _fail(
                key,
                f"the reference reaches {peak * 1e3:g} mm, beyond the {half * 1e3:g} mm half stroke (cylinder.stroke)",
            )


#: Fewest control samples per period of the fastest reference component. The controller holds its output over a
#: sample (zero-order hold), a delay of half a sample: a phase lag of ``180 deg * f / f_s`` at frequency ``f``
#: (Franklin, Powell & Workman, *Digital Control of Dynamic Systems*, sec. 6.3: the ZOH as a delay of T/2). At
#: 20 samples per period the lag is 9 deg, the most a loop tuned in continuous time tolerates without a redesign
#: (the same book's rule of thumb: sample 20 to 40 times the closed-loop bandwidth). Below it a run's tracking
#: numbers are those of the sampling, not of the pump: a 1 kHz sine at a 1 kHz rate samples the reference at its own
#: period and "tracks" it perfectly.
MIN_SAMPLES_PER_PERIOD = 20
#: Fewest control samples in the metrics window (``metrics_start`` to ``duration``): the rms and peak errors of
#: fewer samples than one period of the fastest reference the rate may carry (:data:`MIN_SAMPLES_PER_PERIOD`) are
#: no statistics of a run (``control_rate = "1e-3 Hz"`` would report one sample as "ok").
MIN_WINDOW_SAMPLES = MIN_SAMPLES_PER_PERIOD


def check_sampling(
    frequency: float | None,
    control_rate: float,
    frequency_key: str,
    duration: float | None = None,
    metrics_start: float = 0.0,
    rate_key: str = "simulation.control_rate",
) -> None:
    """Refuse a reference the controller cannot sample, and a metrics window of too few samples.

    Parameters
    ----------
    frequency : float or None
        Fastest component of the reference [Hz] (a sine's frequency, a random reference's bandwidth); None for
        a reference without one (a step, a recorded file).
    control_rate : float
        Controller sample rate [Hz].
    frequency_key : str
        The dotted key that set ``frequency``, for the message.
    duration, metrics_start : float, optional
        Run length and start of the metrics window [s]; None skips the window check.
    rate_key : str, optional
        The dotted key of the rate.

    Raises
    ------
    StudyError
        When ``frequency >= control_rate / MIN_SAMPLES_PER_PERIOD`` (module constants explain the limits) or the
        window holds fewer than :data:`MIN_WINDOW_SAMPLES` samples.

    Examples
    --------
    >>> try:
    ...     check_sampling(50.0, 1000.0, "trajectory.frequency")  # 20 samples per period: above 1 kHz
    ... except StudyError as exc:
    ...     print(str(exc)[:60])
    trajectory.frequency: 50 Hz needs at least 20 control sample
    >>> check_sampling(49.0, 1000.0, "trajectory.frequency", duration=1.0)
    """
    if frequency is not None and frequency * MIN_SAMPLES_PER_PERIOD >= control_rate:
        lag = 180.0 / MIN_SAMPLES_PER_PERIOD
        raise _fail(
            frequency_key,
            f"{frequency:g} Hz needs at least {MIN_SAMPLES_PER_PERIOD} control samples per period (a zero-order-hold "
            f"lag of at most {lag:g} deg): {rate_key} must be above {frequency * MIN_SAMPLES_PER_PERIOD:g} Hz, "
            f"it is {control_rate:g} Hz",
        )
    if duration is not None:
        samples = (duration - metrics_start) * control_rate
        if samples < MIN_WINDOW_SAMPLES:
            raise _fail(
                rate_key,
                f"{control_rate:g} Hz gives {samples:.3g} control samples from simulation.metrics_start to the end "
                f"of trajectory.duration; the tracking metrics need at least {MIN_WINDOW_SAMPLES}",
            )


def reference_frequency(study: Study) -> tuple[float | None, str]:
    """The fastest component of the study's reference [Hz] and the key that sets it (None for step and ramp).

    A recorded (csv) reference is taken by its occupied bandwidth (:func:`vdesign.trajectory.recorded_bandwidth`).
    """
    kind = study.trajectory.type
    if kind == "sine":
        return float(study.trajectory.need("frequency", "a sine reference")), "trajectory.frequency"
    if kind == "random":
        return float(study.trajectory.bandwidth), "trajectory.bandwidth"
    if kind == "csv":
        from vdesign.trajectory import OCCUPIED_POWER, TrajectoryError, recorded_bandwidth

        try:
            frequency = recorded_bandwidth(trajectory_from_study(study), study.simulation.control_rate)
        except TrajectoryError as exc:
            raise StudyError(str(exc)) from None
        return frequency, f"trajectory.file (the recording's occupied bandwidth, {OCCUPIED_POWER:.0%} of its power)"
    return None, "trajectory.type"


def setup_from_study(study: Study) -> SimulationSetup:
    """Plant, parameters, controller and trajectory of a study, checked.

    Raises
    ------
    StudyError
        One line naming the dotted key.
    """
    sim = study.simulation
    if not sim.control_rate > 0:
        raise _fail("simulation.control_rate", "must be positive")
    frequency, key = reference_frequency(study)
    check_sampling(frequency, sim.control_rate, key)  # the period first: it needs no duration
    traj_section = study.trajectory
    if traj_section.type == "csv" and traj_section.bandwidth is not None:
        nyquist = 0.5 * sim.control_rate
        if not traj_section.bandwidth < nyquist:
            raise _fail("trajectory.bandwidth", f"{traj_section.bandwidth:g} Hz is not below the Nyquist frequency "
                        f"{nyquist:g} Hz of the control rate: the recording's filter would pass what the controller "
                        "cannot sample")  # fmt: skip
    duration = float(study.trajectory.need("duration", "a run of the reference"))
    if sim.metrics_start >= duration:
        raise _fail("simulation.metrics_start", "must be before the end of the trajectory (trajectory.duration)")
    check_sampling(frequency, sim.control_rate, key, duration, sim.metrics_start)
    plant, params = plant_from_study(study)
    controller = controller_from_study(study, plant, params)
    traj = trajectory_from_study(study)
    _check_reach(study, plant, params, traj)
    piston = study.pump.type == "piston" and plant is PUMP_CYLINDER
    return SimulationSetup(
        control="swash_angle" if piston else "offset",
        plant=plant,
        params=params,
        controller=controller,
        trajectory=traj,
        control_rate=sim.control_rate,
        integrator=sim.integrator,
        rtol=sim.rtol,
        atol=sim.atol,
        substeps=sim.substeps,
        metrics_start=sim.metrics_start,
        name=study.name,
        position_noise=study.sensor.position_noise,
        noise_seed=sim.seed,
    )


# ------------------------------------------------------------------------------ identified plant and LQG
def statespace_plant_from_study(study: Study) -> Any:
    """The ``[plant] type = "statespace"`` model: inline matrices or ``model`` (a ``model.toml`` written by
    ``vdesign identify``, relative to the study file), as :class:`vdesign.plants.statespace.StateSpaceParams`.

    The output reported as ``position`` is ``[controller] tracked``; ``[controller] u_min``/``u_max`` give the
    input limit.
    """
    from pathlib import Path

    from vdesign.plants.statespace import load_model_file, statespace_params

    pl, ctl = study.plant, study.controller
    if pl.model is not None:
        path = Path(pl.model)
        if not path.is_absolute() and study.source is not None:
            path = Path(study.source).parent / path
        try:
            kwargs = load_model_file(path)
        except (FileNotFoundError, ValueError) as exc:
            raise _fail("plant.model", str(exc)) from None
        if pl.sample_time is not None and abs(pl.sample_time - kwargs["sample_time"]) > 1e-12:
            msg = f"{pl.sample_time:g} s differs from the model's {kwargs['sample_time']:g} s"
            raise _fail("plant.sample_time", msg)
    else:
        kwargs = {"A": pl.A, "B": pl.B, "C": pl.C, "D": pl.D, "K": pl.K, "sample_time": pl.sample_time}
        kwargs |= {"u_offset": pl.u_offset, "y_offset": pl.y_offset}
    limits = [abs(v) for v in (ctl.u_min, ctl.u_max) if v is not None] if ctl.type == "lqg" else []
    try:
        params = statespace_params(
            **kwargs, tracked=ctl.tracked if ctl.type == "lqg" else 0, input_limit=max(limits, default=float("inf"))
        )
        return replace(params, input_unit=pl.input_unit or "", output_unit=pl.output_unit or "")
    except ValueError as exc:
        key = "controller.tracked" if "tracked" in str(exc) else "plant"
        raise _fail(key, str(exc)) from None


def lqg_design_from_study(study: Study, params: Any = None) -> Any:
    """:func:`vdesign.control.lqg.design_lqg` for the study's state-space plant and ``[controller]`` weights.

    ``w_i`` weights the integrated error of output ``tracked``; ``w_q`` and ``w_p`` weight outputs 0 and 1
    (the LQG paper's flow and pressure; further outputs get 0); the estimator is the model's ``K`` (``L = K``), the
    Kalman predictor of the innovations model when ``noise_covariance`` is given, or the Kalman predictor for
    ``process_noise`` and ``measurement_noise`` when the model has no ``K``.
    """
    from vdesign.control.lqg import design_lqg
    from vdesign.plants.statespace import StateSpaceParams

    ctl = study.controller
    if params is None:
        if study.plant.type != "statespace":
            raise _fail("plant.type", "the lqg controller needs a statespace plant (an identified model)")
        params = statespace_plant_from_study(study)
    if not isinstance(params, StateSpaceParams):
        raise _fail("controller.type", 'lqg needs a statespace plant ([plant] type = "statespace")')
    ny = params.C.shape[0]
    weights = ([ctl.w_q or 0.0, ctl.w_p or 0.0] + [0.0] * ny)[:ny]
    if ctl.u_min is not None and ctl.u_max is not None and not ctl.u_min < ctl.u_max:
        raise _fail("controller.u_min", f"{ctl.u_min:g} must be below u_max {ctl.u_max:g}")
    if params.K is None and (ctl.process_noise is None or ctl.measurement_noise is None):
        raise _fail("controller.process_noise", "the model has no K: give process_noise and measurement_noise")
    try:
        return design_lqg(
            params.A,
            params.B,
            params.C,
            params.sample_time,
            params.D,
            K=params.K,
            noise_covariance=ctl.noise_covariance,
            process_noise=ctl.process_noise,
            measurement_noise=ctl.measurement_noise,
            tracked=(ctl.tracked,),
            w_integral=float(ctl.w_i or 0.0),  # required for lqg by the study schema
            output_weights=weights,
            r=float(ctl.r or 0.0),
        )
    except ValueError as exc:
        raise _fail("controller", str(exc).splitlines()[0]) from None


def lqg_controller_from_study(study: Study, params: Any) -> Controller:
    """The LQG law (:class:`vdesign.control.lqg_adapter.LQGLaw`) at the model's sample time; a control rate
    other than ``1 / sample_time`` is a StudyError (the discrete plant is stepped once per control period)."""
    from vdesign.control.lqg_adapter import LQGLaw

    design = lqg_design_from_study(study, params)
    rate = study.simulation.control_rate
    if abs(rate * design.dt - 1.0) > 1e-9:
        raise _fail(
            "simulation.control_rate",
            f"{rate:g} Hz must equal 1 / the model's sample time {design.dt:g} s ({1.0 / design.dt:g} Hz)",
        )
    if design.B.shape[1] != 1:
        raise _fail("plant.B", f"the simulator drives one input; the model has {design.B.shape[1]}")
    ctl = study.controller
    return LQGLaw(
        design,
        u_min=ctl.u_min if ctl.u_min is not None else -np.inf,
        u_max=ctl.u_max if ctl.u_max is not None else np.inf,
        u_offset=params.u_offset,
        y_offset=params.y_offset,
    )


def lqg_loop_report(study: Study) -> tuple[Any, Any]:
    """Loop analysis of the study's LQG design (:func:`vdesign.control.loop.analyse_loop`).

    Returns
    -------
    frame : pandas.DataFrame
        :meth:`vdesign.control.loop.LoopAnalysis.to_frame` (sensitivities per frequency) for ``loop.csv``.
    plot : callable
        ``plot(path)`` writes the Bode plot of S, T, control sensitivity and reference response.
    """
    from vdesign.control.loop import analyse_loop, plot_loop

    params = statespace_plant_from_study(study) if study.plant.type == "statespace" else None
    design = lqg_design_from_study(study, params)
    names = params.output_names if params is not None else None
    analysis = analyse_loop(design, output_names=names, input_names=params.input_names if params else None)

    def plot(path: Any) -> None:
        plot_loop(analysis, path)

    return analysis.to_frame(), plot


def run_study(study: Any) -> SimulationResult:
    """Simulate a validated :class:`vdesign.study.Study` (the CLI's ``vdesign simulate``).

    Raises
    ------
    vdesign.study.StudyError
        When the study cannot be simulated (one line naming the key).
    """
    return simulate(setup_from_study(study))
