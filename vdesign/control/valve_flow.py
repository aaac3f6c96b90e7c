"""Integral sliding-mode position control of the valve-controlled cylinder, on the valve's own model.

The pump's integral SMC (:class:`vdesign.control.smc.SlidingMode`, thesis eqs 4-7..4-11) gives the wanted jerk
``x_d''' - 3 lambda e'' - 3 lambda^2 e' - lambda^3 e - k sat(s/phi)``. The valve meters it in one of two ways,
chosen as the pump's SMC chooses for its stator (:data:`vdesign.control.smc.QUASI_STATIC_RATIO`: singular
perturbation, the law neglects the faster of the two dynamics):

- ``"none"`` (``w_h < 2 w_spool``: a soft circuit such as the thesis rig): the spool is left out (as the stator
  in thesis eq 4-5) and the command inverts the valve's third-order model ``x''' = f + b_+- u``
  (:func:`vdesign.plants.valve_cylinder.jerk_input_gains`: each metering edge its own orifice at the measured
  pressures, so the cap and annulus flows of a single-rod cylinder are each right; ``f`` the motion terms of
  :func:`vdesign.plants.pump_cylinder.jerk_model`);
- ``"quasi-static"`` (``w_h >= 2 w_spool``: a stiff circuit, e.g. ISO VG 46 in a short single-rod EHA): the
  hydraulics follow the spool, ``x' = k_v(P) y`` with ``y`` the measured spool position over its stroke and
  ``k_v`` the meter-in edge's speed per unit command at the measured pressures
  (:func:`vdesign.plants.valve_cylinder.command_for_flow`: cap side extending, annulus retracting), and the
  spool ``y'' = w^2 (u - y) - 2 zeta w y'`` is the plant: ``u = y + (2 zeta/w) y' + (wanted jerk)/(k_v w^2)``
  with ``e'' = k_v y' - x_d''``. Cancelling a hydraulic mode above the spool's bandwidth from the pressures
  instead makes a 50 Hz spool chase a 110 Hz mode: measured on ``studies/eha_single_rod.toml``
  (``w_h = 710`` rad/s), 160-305 % rms error at 1-2 Hz.

The SMC's model is a *virtual* pump with the valve circuit's cylinder, load and bulk modulus, no leakage and
``k_p = k_q``, the valve's no-load flow at full command (:func:`vdesign.plants.valve_cylinder.flow_gain`,
Merritt 1967 eq 5-29), the tuning's scale (:func:`vdesign.assemble.auto_gains` takes the neglected dynamics
from :func:`valve_mode`). The command is the normalised spool command, its limit 1.

This is the recommendation of the valve plant's author: PID cannot track on the thesis rig (700 kPa effective
bulk modulus and 29.5 kg put the hydraulic resonance near 1.7 Hz), the model-based SMC can.

Examples
--------
>>> from vdesign.plants.valve_cylinder import VALVE_CYLINDER, thesis_params
>>> from vdesign.control.base import Reference
>>> p = thesis_params()
>>> c = ValveFlowSMC(lambda_=19.5, gain=2e4, plant=p, dt=1e-3, boundary_layer=200.0)
>>> x0 = VALVE_CYLINDER.initial_state(p)
>>> meas = VALVE_CYLINDER.outputs(x0, 0.0, p)
>>> c.reset()
>>> c.step(0.0, meas, Reference(0.0, 0.0, 0.0, 0.0))
0.0
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from vdesign.control.base import Controller, Reference, saturate, state_vector
from vdesign.control.smc import QUASI_STATIC_RATIO, SlidingMode
from vdesign.hydraulics.cylinder import hydraulic_natural_frequency
from vdesign.hydraulics.stator import Stator
from vdesign.plants.pump_cylinder import PumpCylinderParams, jerk_model, model_acceleration
from vdesign.plants.valve_cylinder import ValveCylinderParams, command_for_flow, flow_gain, jerk_input_gains
from vdesign.symbolic import math_for

__all__ = ["ValveFlowSMC", "invert_lapped_jerk", "virtual_pump", "valve_mode"]


def invert_lapped_jerk(need: Any, b_extend: Any, b_retract: Any, lap: float) -> Any:
    """The command ``u`` whose metering gives the jerk ``need`` on a valve of underlap ``lap`` [-].

    Parameters
    ----------
    need : float or CasADi expression
        Wanted jerk from the valve's flows [m/s^3].
    b_extend, b_retract : float or CasADi expression
        ``b_+``, ``b_-`` of :func:`vdesign.plants.valve_cylinder.jerk_input_gains` (both > 0) [m/s^3].
    lap : float
        Underlap over the spool stroke, ``u_l = lap / stroke`` [-] (0: critically lapped; 1: open centre).

    Notes
    -----
    Each land of an underlapped valve opens ``max(+-u + u_l, 0)`` (Merritt 1967, sec. 5.2;
    :func:`vdesign.hydraulics.valve.land_openings`), so the forward lands (P->A, B->T) give ``b_+ (u + u_l)^+``
    and the backward lands (A->T, P->B) ``-b_- (u_l - u)^+``: the jerk ``J(u) = b_+ (u + u_l)^+ - b_- (u_l - u)^+``
    is continuous and increasing, with slope ``b_+ + b_-`` inside the lap (both edges meter) and the null jerk
    ``u_l (b_+ - b_-)``. Its inverse, piece by piece: ``need >= 2 u_l b_+``: ``u = need/b_+ - u_l``;
    ``need <= -2 u_l b_-``: ``u = need/b_- + u_l``; else ``u = (need - u_l (b_+ - b_-))/(b_+ + b_-)``. With
    ``u_l = 0`` it is ``need/b_+`` or ``need/b_-`` by the sign of ``need`` (the critically lapped law), which
    read an underlapped valve's doubled gain near null as the single edge's and missed by 3-4x the critical lap's
    error on a single-rod cylinder.

    Examples
    --------
    >>> b_p, b_m, lap = 3.0, 2.0, 0.1
    >>> jerk = lambda u: b_p * max(u + lap, 0.0) - b_m * max(lap - u, 0.0)
    >>> [round(jerk(float(invert_lapped_jerk(j, b_p, b_m, lap))), 12) for j in (-1.0, -0.1, 0.05, 0.5)]
    [-1.0, -0.1, 0.05, 0.5]
    """
    ns = math_for(need, b_extend, b_retract)
    outer_extend = need / b_extend - lap
    outer_retract = need / b_retract + lap
    inner = (need - lap * (b_extend - b_retract)) / (b_extend + b_retract)
    return ns.where(
        need >= 2.0 * lap * b_extend, outer_extend, ns.where(need <= -2.0 * lap * b_retract, outer_retract, inner)
    )


def virtual_pump(plant: ValveCylinderParams, bulk_modulus: float | None = None) -> PumpCylinderParams:
    """The pump-controlled twin the valve's SMC is designed on (same cylinder, load, fluid; ``k_p = k_q``).

    Parameters
    ----------
    plant : ValveCylinderParams
        The valve-controlled plant (the controller's model of it).
    bulk_modulus : float, optional
        The controller's bulk modulus [Pa]; default the plant's.

    Returns
    -------
    PumpCylinderParams
        ``pump_constant = flow_gain(plant)`` [m^3/s per unit command], no leakage, an ideal stator of travel 1.
    """
    return PumpCylinderParams(
        cylinder=plant.cylinder,
        load=plant.load,
        stator=Stator(travel=1.0),
        pump_constant=flow_gain(plant),
        leakage_coefficient=0.0,
        bulk_modulus=plant.bulk_modulus if bulk_modulus is None else bulk_modulus,
        vapour_pressure=plant.vapour_pressure,
        precharge=plant.initial_pressure,
        initial_position=plant.initial_position,
        cavitation_width=plant.cavitation_width,
    )


def valve_mode(plant: ValveCylinderParams, bulk_modulus: float | None = None) -> str:
    """How the law accounts for the spool: ``"quasi-static"`` when ``w_h >= 2 w_spool``, else ``"none"``.

    The rule of :mod:`vdesign.control.smc` for the stator, with the spool in its place (singular perturbation:
    the law neglects the faster of the two dynamics). ``w_h`` is the hydraulic natural frequency at mid-stroke
    on the mean area (:func:`vdesign.hydraulics.cylinder.hydraulic_natural_frequency`).

    >>> from vdesign.plants.valve_cylinder import thesis_params
    >>> valve_mode(thesis_params())  # 700 kPa: w_h = 18.5 rad/s, far below the 50 Hz spool
    'none'
    """
    cyl = plant.cylinder
    bulk = plant.bulk_modulus if bulk_modulus is None else bulk_modulus
    area = 0.5 * (cyl.area_a + cyl.area_b)
    w_h = hydraulic_natural_frequency(bulk, area, plant.load.mass, cyl.volume_a0, cyl.volume_b0)
    return "quasi-static" if w_h >= QUASI_STATIC_RATIO * plant.valve.natural_frequency else "none"


class ValveFlowSMC(Controller):
    """The pump's integral SMC driving a valve through the valve's own jerk model (module docstring).

    Parameters
    ----------
    lambda_ : float
        Error-dynamics gain [rad/s] (thesis Table III: 19.5).
    gain : float
        Robustness gain [m/s^3] (thesis Table III: 2e4).
    plant : ValveCylinderParams
        The controller's model of the valve-controlled plant.
    dt : float
        Sample time [s].
    boundary_layer : float or None
        ``phi`` [m/s^2] (as :class:`SlidingMode`).
    bulk_modulus : float or None
        The model's bulk modulus [Pa]; default the plant's.
    mode : {"none", "quasi-static"} or None
        How the spool is accounted for (module docstring); default :func:`valve_mode`.
    """

    def __init__(
        self,
        lambda_: float,
        gain: float,
        plant: ValveCylinderParams,
        dt: float,
        boundary_layer: float | None = None,
        bulk_modulus: float | None = None,
        mode: str | None = None,
    ) -> None:
        self.plant = plant
        self.model = virtual_pump(plant, bulk_modulus)
        self.smc = SlidingMode(
            lambda_=lambda_, gain=gain, model=self.model, dt=dt, boundary_layer=boundary_layer, limit=1.0
        )
        self.dt = dt
        self.limit = 1.0
        self.mode = valve_mode(plant, bulk_modulus) if mode is None else mode
        if self.mode not in ("none", "quasi-static"):
            raise ValueError(f"valve SMC mode must be 'none' or 'quasi-static', got {self.mode!r}")

    @property
    def flow_gain(self) -> float:
        """``k_q``: the valve's no-load flow at full command [m^3/s] (the tuning's scale)."""
        return self.model.pump_constant

    @property
    def n_states(self) -> int:
        # int(e); "quasi-static": last measured spool command, its filtered rate
        return 1 if self.mode == "none" else 3

    def initial_state(self) -> np.ndarray:
        return np.zeros(self.n_states)

    def _velocity_gains(self, measurement: Mapping[str, Any]) -> tuple[Any, Any]:
        """Piston speed per unit spool command through the meter-in edge, extending and retracting [m/s]."""
        p, cyl = self.plant, self.plant.cylinder
        pa, pb = measurement["pressure_a"], measurement["pressure_b"]
        ps = measurement.get("supply_pressure")
        one = 1.0 + 0.0 * pa
        g_extend = command_for_flow(one * 0.0 + 1.0, pa, pb, p, ps)  # u per m^3/s into A, extending
        g_retract = command_for_flow(-one, pa, pb, p, ps)  # u per m^3/s out of A (P->B meters a_b/a_a of it)
        return 1.0 / (g_extend * cyl.area_a), -1.0 / (g_retract * cyl.area_a)

    def law(self, xc: Any, t: Any, measurement: Mapping[str, Any], reference: Reference) -> tuple[Any, Any]:
        x = [measurement[k] for k in ("position", "velocity", "pressure_a", "pressure_b")]
        ns = math_for(*x, xc[0])
        integral = xc[0]
        e = x[0] - reference.position
        de = x[1] - reference.velocity
        if self.mode == "quasi-static":
            valve = self.plant.valve
            w, z = valve.natural_frequency, valve.damping
            g = self.dt / (self.smc.tau + self.dt)
            y, y_prev, dy_prev = measurement["spool"] / valve.stroke, xc[1], xc[2]
            dy = dy_prev + g * ((y - y_prev) / self.dt - dy_prev)
            kv_extend, kv_retract = self._velocity_gains(measurement)
            kv = ns.where(y >= 0.0, kv_extend, kv_retract)  # x' = kv y at the measured pressures
            _, wanted_jerk = self.smc._surface(integral, e, de, kv * dy - reference.acceleration, reference)
            u_raw = y + (2.0 * z / w) * dy + wanted_jerk / (kv * w**2)
            winding = (ns.abs(u_raw) > self.limit) * (u_raw * e < 0)
            i_next = ns.where(winding, integral, integral + self.dt * e)
            return saturate(u_raw, self.limit), state_vector([i_next, y, dy])
        dde = model_acceleration(x, self.model) - reference.acceleration
        _, wanted_jerk = self.smc._surface(integral, e, de, dde, reference)
        f, _ = jerk_model(x, self.model)  # the motion terms; no leakage in the valve's model
        need = wanted_jerk - f
        b_extend, b_retract = jerk_input_gains(x[0], x[2], x[3], self.plant, measurement.get("supply_pressure"))
        u_raw = invert_lapped_jerk(need, b_extend, b_retract, self.plant.valve.lap / self.plant.valve.stroke)
        # u decreases with int(e): saturated high with e < 0 (or low with e > 0) would wind it further
        winding = (ns.abs(u_raw) > self.limit) * (u_raw * e < 0)
        i_next = ns.where(winding, integral, integral + self.dt * e)
        return saturate(u_raw, self.limit), state_vector([i_next])
