"""Stepper motor on a swashplate (velocity-control paper sec. 3.1.1-3.1.2): steps, rate, acceleration, missed steps.

The velocity-control paper's rig turns the swashplate of its piston pump with a stepper motor "rigidly connected" to it
(velocity-control paper sec. 2), open loop: the driver counts the pulses it sends, nobody measures the angle.
:func:`stepper_update` advances such a drive by one control sample ``dt``:

- the target angle is quantised to whole steps, ``n_t = round(a_t / step)``, and to the swash stops
  ``+-floor(a_max / step)``;
- the driver's pulse position ``n_c`` moves towards ``n_t`` at a pulse rate ``r`` limited to ``+-r_max`` and
  changing by at most ``alpha_max dt`` per sample, braking in time (``|r| <= sqrt(2 alpha_max |n_t - n_c|)``) and
  never passing the target within a sample;
- the rotor follows the pulses (whole steps, ``round(n_c)``) unless the torque the swashplate demands, ``T_d`` of
  velocity-control paper eq 14 at the new rate and acceleration (:func:`vdesign.pumps.piston.swashplate_torque`),
  exceeds the holding torque: then that sample's pulses are **missed** (the rotor stays), and when even the static
  moment (eq 14 at rest) exceeds it the swashplate is back-driven by ``max(1, round(r_max dt))`` steps in the direction
  of the moment. Missed and back-driven steps are counted; the driver does not know (its count goes on), which is what
  an open-loop stepper does.

The holding torque is the motor's torque at standstill; a stepper's pull-out torque falls with the pulse rate, so
the missed-step count is a lower bound at high rates (the velocity-control paper gives no torque-speed curve).

Pressure on the swashplate: eq 14 takes the pump pressure with the suction at zero (velocity-control paper eq 18), i.e.
the rise ``P = p_a - p_b`` across a pump delivering into line A for ``a > 0``; for ``a < 0`` the mirror image (lines
swapped, angle, rate and acceleration negated) gives ``T_d(a, P) = -T_d^{eq 14}(-a, ..., -P)``.

Examples
--------
>>> st = Stepper(step_angle=math.radians(0.225), max_step_rate=1000.0, max_acceleration=2e4, holding_torque=1.0)
>>> state = (0.0, 0.0, 0.0, 0.0)  # pulse position, pulse rate, rotor steps, missed steps
>>> out = stepper_update(st, state, math.radians(10.0), 0.0, 1e-3, None, math.radians(17.0))
>>> [float(v) for v in out[0]]  # one sample at 2e4 steps/s^2 from rest: 20 steps/s, 0.02 steps, rotor at 0
[0.02, 20.0, 0.0, 0.0]

References
----------
Full records, with DOIs where they exist: ``docs/references.md``.

.. [1] *The Velocity Control of the Electro-Hydraulic Servo System*, cited by title: the stepper-driven
   swashplate (secs. 2, 3.1.1-3.1.2) and its moment (eq 14).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from vdesign.pumps.piston import SwashplateParameters, swashplate_torque
from vdesign.symbolic import math_for

__all__ = ["Stepper", "stepper_update", "swash_moment", "quantised_angle"]


@dataclass(frozen=True)
class Stepper:
    """A stepper motor driving a swashplate directly.

    Parameters
    ----------
    step_angle : float
        Angle per (micro)step [rad] (a 1.8 deg motor at 1/8 microstepping: 0.225 deg).
    max_step_rate : float
        Largest pulse rate [steps/s].
    max_acceleration : float
        Largest change of the pulse rate [steps/s^2].
    holding_torque : float
        Torque the motor holds at standstill [N m].
    """

    step_angle: float
    max_step_rate: float
    max_acceleration: float
    holding_torque: float

    def __post_init__(self) -> None:
        for name in ("step_angle", "max_step_rate", "max_acceleration", "holding_torque"):
            value = getattr(self, name)
            if isinstance(value, float | int) and not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"stepper {name} must be positive, got {value!r}")


def _round(ns: Any, v: Any) -> Any:
    return ns.floor(v + 0.5)


def quantised_angle(stepper: Stepper, angle: Any, max_angle: Any) -> Any:
    """``angle`` [rad] as whole steps, within ``+-floor(max_angle/step)`` steps [steps].

    >>> st = Stepper(math.radians(1.8), 500.0, 1e4, 0.5)
    >>> float(quantised_angle(st, math.radians(4.0), math.radians(17.0))), float(quantised_angle(st, 1.0, 0.3))
    (2.0, 9.0)
    """
    ns = math_for(angle, max_angle)
    stops = ns.floor(max_angle / stepper.step_angle + 1e-9)
    n = _round(ns, angle / stepper.step_angle)
    return ns.minimum(ns.maximum(n, -stops), stops)


def swash_moment(angle: Any, rate: Any, accel: Any, dp: Any, swash: SwashplateParameters) -> Any:
    """Torque the stepper must apply to the swashplate [N m]: velocity-control paper eq 14, mirrored for negative
    angles.

    Parameters
    ----------
    angle, rate, accel : array_like
        Swash angle [rad], rate [rad/s], acceleration [rad/s^2].
    dp : array_like
        Pressure rise ``p_a - p_b`` across the pump [Pa] (line A delivers for ``angle > 0``).
    swash : SwashplateParameters
        The constants of eqs 10-14.

    Notes
    -----
    ``T_d(a) = s T_14(s a, s a', s a'', s dp)`` with ``s = +1`` for ``a >= 0`` and ``-1`` below (module docstring).

    Examples
    --------
    >>> prm = SwashplateParameters(0.0, 0.0, 0.0, 1e-7, 0.0, 0.0, 0.0)
    >>> float(swash_moment(0.1, 0.0, 0.0, 1e7, prm)), float(swash_moment(-0.1, 0.0, 0.0, -1e7, prm))
    (-1.0, 1.0)
    """
    ns = math_for(angle, rate, accel, dp)
    s = ns.where(angle >= 0.0, 1.0 + 0.0 * angle, -1.0 + 0.0 * angle)
    return s * swashplate_torque(s * angle, s * rate, s * accel, s * dp, swash)


def stepper_update(
    stepper: Stepper,
    state: tuple[Any, Any, Any, Any],
    target: Any,
    dp: Any,
    dt: float,
    swash: SwashplateParameters | None,
    max_angle: Any,
) -> tuple[tuple[Any, Any, Any, Any], Any]:
    """One control sample of the drive: ``(next state, torque demanded [N m])`` (module docstring).

    Parameters
    ----------
    stepper : Stepper
        The motor.
    state : tuple
        ``(pulse position [steps], pulse rate [steps/s], rotor position [steps], missed steps)``.
    target : array_like
        Target swash angle [rad].
    dp : array_like
        Pressure rise across the pump [Pa].
    dt : float
        Sample time [s].
    swash : SwashplateParameters or None
        Moment constants (eqs 10-14); None: no moment (the motor never misses a step).
    max_angle : float
        Swash stop [rad].

    Returns
    -------
    state : tuple
        The next ``(pulse position, pulse rate, rotor position, missed steps)``.
    torque : array_like
        ``T_d`` at the rotor's angle, the new rate and acceleration [N m].
    """
    n_c, rate, rotor, missed = state
    ns = math_for(n_c, rate, rotor, target, dp)
    n_t = quantised_angle(stepper, target, max_angle)
    remaining = n_t - n_c
    away = ns.abs(remaining)
    direction = ns.where(remaining >= 0.0, 1.0 + 0.0 * remaining, -1.0 + 0.0 * remaining)
    reach = ns.minimum(ns.minimum(stepper.max_step_rate, ns.sqrt(2.0 * stepper.max_acceleration * away)), away / dt)
    dv = stepper.max_acceleration * dt
    rate_next = rate + ns.minimum(ns.maximum(direction * reach - rate, -dv), dv)
    n_next = n_c + rate_next * dt
    pulses = _round(ns, n_next) - _round(ns, n_c)  # whole steps sent this sample
    step = stepper.step_angle
    if swash is None:
        torque = 0.0 * dp
        overloaded = 0.0 * dp > 1.0
        slip = 0.0 * dp
    else:
        torque = swash_moment(rotor * step, rate_next * step, (rate_next - rate) / dt * step, dp, swash)
        static = swash_moment(rotor * step, 0.0 * dp, 0.0 * dp, dp, swash)
        overloaded = ns.abs(torque) > stepper.holding_torque
        back = ns.maximum(_round(ns, stepper.max_step_rate * dt + 0.0 * dp), 1.0)
        slip = ns.where(ns.abs(static) > stepper.holding_torque, -ns.sign(static) * back, 0.0 * dp)
    stops = ns.floor(max_angle / step + 1e-9)
    moved = ns.where(overloaded, slip, pulses)
    rotor_next = ns.minimum(ns.maximum(rotor + moved, -stops), stops)
    missed_next = missed + ns.where(overloaded, ns.abs(pulses) + ns.abs(slip), 0.0 * dp)
    return (n_next, rate_next, rotor_next, missed_next), torque
