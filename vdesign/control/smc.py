"""Integral sliding-mode control of the pump-controlled cylinder (thesis eqs 4-7..4-11, Table III).

Sliding surface (4-7, 4-9): ``s = e'' + 3 lambda e' + 3 lambda^2 e + lambda^3 int(e)``, ``e = x - x_d``.
Control (4-11): ``u = (x_d''' - f - 3 lambda e'' - 3 lambda^2 e' - lambda^3 e - k sat(s/phi)) / b``, with
``f``, ``b`` of the third-order model from :func:`vdesign.plants.pump_cylinder.jerk_model` (which keeps the
leakage and the Coulomb derivative that eq 4-6 drops). ``e''`` uses the model acceleration from the measured
pressures and velocity.

The OCR of 4-10 is garbled (its second line drops ``3 lambda e''`` and writes ``x'''`` as ``x''``);
implemented is the derivative of (4-9): ``s' = e''' + 3 lambda e'' + 3 lambda^2 e' + lambda^3 e`` with
``e''' = f + b u - x_d'''``. ``sgn(s)`` is replaced by ``sat(s/phi)`` (boundary layer, Slotine & Li, Applied
Nonlinear Control, 1991, sec. 7.3): inside it ``s' = -(k/phi) s``, which the discrete loop holds stable
for ``(k/phi) dt`` well below 1. The integral of ``e`` is frozen while the command saturates (it would
otherwise wind up through ``lambda^3``).

Stator actuator. Eq 4-11 takes the offset ``y`` as the input. The rig's stator is a servo that answers its
command ``y_c`` as ``y'' + 2 zeta w y' + w^2 y = w^2 y_c`` (about 7 Hz, thesis ch. II, Fig 2-16; 67 degrees of lag
at 5 Hz), so with a second-order stator in the controller's model the law commands ``y_c`` and accounts for
the stator in one of two ways, chosen by which of the two dynamics is the slower (singular perturbation: the
faster one is the one the law may neglect or invert):

- ``"prefilter"`` (the hydraulic natural frequency ``w_h`` below ``2 w``: the thesis rig at 700 kPa, where
  ``w_h = 18.5`` rad/s): eq 4-11 gives the wanted offset ``y*`` and the stator is inverted on it,
  ``y_c = y* + (2 zeta/w) y*' + y*''/w^2``, with ``y*'``, ``y*''`` from differences filtered with time
  constant ``tau`` (a bounded lead: the high-frequency gain is ``1 + 2 zeta/(w tau) + 1/(w tau)^2``).
- ``"quasi-static"`` (``w_h >= 2 w``: a stiff circuit, e.g. the 100 MPa design, ``w_h = 222`` rad/s): the
  hydraulics are fast against the stator, so ``x' = (k_p/a) y`` (flow continuity, leakage and compressibility
  left to the robust term and the integral) and the stator is the plant: ``x''' = (k_p/a) y''`` with ``y''``
  of the stator model. The same surface then gives ``y_c = y + (2 zeta/w) y' + (x_d''' - 3 lambda e'' -
  3 lambda^2 e' - lambda^3 e - k sat(s/phi)) a/(k_p w^2)`` with ``e'' = (k_p/a) y' - x_d''``. The stator
  position ``y`` is measured (the thesis stator motor has an encoder), its rate by a filtered difference.
  Feeding back the acceleration from the pressures instead would ask the 7 Hz stator to cancel the 35 Hz
  hydraulic mode, which it cannot (measured: 29 % rms against 1 % at 5 Hz, prototype design).

Both keep the command within ``limit`` and freeze the integral while the command (or the stator rate, when
rate-limited) saturates, so the loop stays stable when the actuator saturates.

Gains for stiff circuits (ideal or fast stator, thesis law): ``lambda`` about ``w_h/8`` and
``(k/phi) dt = 0.4``. Measured on gas-free ISO VG 32 (1.5 GPa, ``w_h = 850`` rad/s) at 1 kHz, 20 mm at 1 Hz:
Table III's ``lambda = 19.5`` gives 80 % rms error (the ``lambda^3`` integral is too weak against the
discretisation error of cancelling ``w_h`` at ``w_h dt = 0.85``); ``lambda`` 50-400 tracks (1.2 %-0.001 %);
``lambda = 500`` diverges (``studies/smc_oil_1hz.toml``, ``tests/test_simulate.py``).

Examples
--------
>>> from vdesign.plants.pump_cylinder import thesis_params
>>> c = SlidingMode(lambda_=19.5, gain=2e4, model=thesis_params(), dt=1e-3)
>>> round(c.boundary_layer, 1), c.stator_mode
(200.0, 'none')
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from vdesign.control.base import Controller, Reference, saturate, state_vector
from vdesign.hydraulics.cylinder import hydraulic_natural_frequency
from vdesign.plants.pump_cylinder import PumpCylinderParams, jerk_model, model_acceleration
from vdesign.symbolic import math_for

__all__ = ["SlidingMode", "STATOR_MODES", "QUASI_STATIC_RATIO"]

#: Ways the law accounts for the stator actuator (module docstring).
STATOR_MODES = ("none", "prefilter", "quasi-static")

#: ``w_h / w_stator`` from which the hydraulics count as fast against the stator (``"quasi-static"``).
QUASI_STATIC_RATIO = 2.0


def _auto_mode(model: Any) -> str:
    stator = getattr(model, "stator", None)
    if stator is None or not stator.has_states:
        return "none"
    cyl = model.cylinder
    area = 0.5 * (cyl.area_a + cyl.area_b)
    w_h = hydraulic_natural_frequency(model.bulk_modulus, area, model.load.mass, cyl.volume_a0, cyl.volume_b0)
    return "quasi-static" if w_h >= QUASI_STATIC_RATIO * stator.omega else "prefilter"


class SlidingMode(Controller):
    """Integral SMC with boundary layer, and the stator actuator in its model when second-order.

    Parameters
    ----------
    lambda_ : float
        Error-dynamics gain ``lambda`` [rad/s] (Table III: 19.5).
    gain : float
        Robustness gain ``k`` [m/s^3] (Table III: 2e7 mm/s^3 = 2e4 m/s^3).
    model : PumpCylinderParams
        The controller's model of the plant (its own ``B_k``, ``k_p``, ``b_p``, ``L_f`` and stator).
    dt : float
        Sample time [s].
    boundary_layer : float or None
        ``phi`` [m/s^2]; default ``k dt / 0.1`` (``(k/phi) dt = 0.1``).
    limit : float or None
        Command limit [m]; default the model's stator travel.
    stator_mode : {"none", "prefilter", "quasi-static"} or None
        How the law accounts for the stator (module docstring); default ``"none"`` for an ideal stator,
        else ``"quasi-static"`` when ``w_h >= 2 w_stator`` and ``"prefilter"`` otherwise.
    derivative_filter : float or None
        Time constant ``tau`` of the filtered differences (of ``y*`` or of the measured offset) [s];
        default ``2 dt``.
    """

    def __init__(
        self,
        lambda_: float,
        gain: float,
        model: PumpCylinderParams,
        dt: float,
        boundary_layer: float | None = None,
        limit: float | None = None,
        stator_mode: str | None = None,
        derivative_filter: float | None = None,
    ) -> None:
        if not (lambda_ > 0.0 and gain > 0.0 and dt > 0.0):
            raise ValueError("SMC lambda, gain and dt must be positive")
        self.lam = lambda_
        self.k = gain
        self.model = model
        self.dt = dt
        self.boundary_layer = boundary_layer if boundary_layer is not None else gain * dt / 0.1
        self.limit = limit if limit is not None else model.stator.travel
        mode = _auto_mode(model) if stator_mode is None else stator_mode
        if mode not in STATOR_MODES:
            raise ValueError(f"stator_mode must be one of {', '.join(STATOR_MODES)}, got {mode!r}")
        if mode != "none" and not model.stator.has_states:
            raise ValueError(f"stator_mode {mode!r} needs a second-order stator in the controller's model")
        self.stator_mode = mode
        self.tau = derivative_filter if derivative_filter is not None else 2.0 * dt
        if not self.tau > 0.0:
            raise ValueError(f"derivative_filter must be positive, got {self.tau!r}")

    @property
    def n_states(self) -> int:
        # int(e); "prefilter": last y*, filtered y*' and y*''; "quasi-static": last measured y, filtered y'
        return {"none": 1, "prefilter": 4, "quasi-static": 3}[self.stator_mode]

    def initial_state(self) -> np.ndarray:
        return np.zeros(self.n_states)

    def _smoothing(self) -> float:
        """Gain of the backward-Euler filter ``tau v' = (difference) - v`` per sample."""
        return self.dt / (self.tau + self.dt)

    def _surface(self, integral: Any, e: Any, de: Any, dde: Any, reference: Reference) -> tuple[Any, Any]:
        """``(s, x_d''' - 3 lambda e'' - 3 lambda^2 e' - lambda^3 e - k sat(s/phi))`` (eqs 4-9, 4-11)."""
        ns = math_for(e, de, dde, integral)
        lam = self.lam
        s = dde + 3 * lam * de + 3 * lam**2 * e + lam**3 * integral
        sat = ns.minimum(ns.maximum(s / self.boundary_layer, -1.0), 1.0)
        return s, reference.jerk - 3 * lam * dde - 3 * lam**2 * de - lam**3 * e - self.k * sat

    def law(self, xc: Any, t: Any, measurement: Mapping[str, Any], reference: Reference) -> tuple[Any, Any]:
        x = [measurement[k] for k in ("position", "velocity", "pressure_a", "pressure_b")]
        ns = math_for(*x, xc[0])
        integral = xc[0]
        e = x[0] - reference.position
        de = x[1] - reference.velocity
        dt, g = self.dt, self._smoothing()
        if self.stator_mode == "quasi-static":
            st, cyl = self.model.stator, self.model.cylinder
            w, z = st.omega, st.damping
            kv = self.model.pump_constant / (0.5 * (cyl.area_a + cyl.area_b))  # x' = kv y [1/s]
            y, y_prev, dy_prev = measurement["offset"], xc[1], xc[2]
            dy = dy_prev + g * ((y - y_prev) / dt - dy_prev)
            _, wanted_jerk = self._surface(integral, e, de, kv * dy - reference.acceleration, reference)
            u_raw = y + (2.0 * z / w) * dy + wanted_jerk / (kv * w**2)
            saturated = ns.abs(u_raw) > self.limit
            if st.rate_limit is not None:
                saturated = saturated + (ns.abs(dy) > 0.95 * st.rate_limit) > 0
            winding = saturated * (u_raw * e < 0)
            i_next = ns.where(winding, integral, integral + dt * e)
            return saturate(u_raw, self.limit), state_vector([i_next, y, dy])
        f, b_up = jerk_model(x, self.model, 1.0)
        _, b_down = jerk_model(x, self.model, -1.0)
        dde = model_acceleration(x, self.model) - reference.acceleration
        _, wanted_jerk = self._surface(integral, e, de, dde, reference)
        # b > 0 either way, so the offset has the sign of (wanted - f): the pump's inlet follows from it
        y_star = (wanted_jerk - f) / ns.where(wanted_jerk - f >= 0.0, b_up, b_down)
        if self.stator_mode == "none":
            # u decreases with int(e): saturated high with e < 0 (or low with e > 0) would wind it further
            winding = (ns.abs(y_star) > self.limit) * (y_star * e < 0)
            i_next = ns.where(winding, integral, integral + dt * e)
            return saturate(y_star, self.limit), state_vector([i_next])
        st = self.model.stator
        w, z = st.omega, st.damping
        y_clip = saturate(y_star, self.limit)
        y_prev, dy_prev, ddy_prev = xc[1], xc[2], xc[3]
        dy = dy_prev + g * ((y_clip - y_prev) / dt - dy_prev)
        if st.rate_limit is not None:
            dy = saturate(dy, st.rate_limit)  # no lead for a rate the actuator cannot give
        ddy = ddy_prev + g * ((dy - dy_prev) / dt - ddy_prev)
        u_cmd = y_clip + (2.0 * z / w) * dy + ddy / w**2
        saturated = (ns.abs(y_star) > self.limit) + (ns.abs(u_cmd) > self.limit) > 0
        winding = saturated * (y_star * e < 0)
        i_next = ns.where(winding, integral, integral + dt * e)
        return saturate(u_cmd, self.limit), state_vector([i_next, y_clip, dy, ddy])
