"""A stepper-driven swashplate between any controller and a piston pump (velocity-control paper sec. 3.1).

:class:`StepperDriven` wraps a controller whose command is the piston pump's input, the swash angle [rad] (as
:func:`vdesign.assemble.plant_from_study` builds a piston pump into :mod:`vdesign.plants.pump_cylinder`). Each
sample the command is the drive's target angle, the stepper drive advances
(:func:`vdesign.pumps.stepper.stepper_update`: step quantisation, rate and acceleration limits, missed steps when the
swashplate moment of eqs 10-14 exceeds the holding torque), and the plant receives the rotor's quantised angle
``n step``. The drive's states ride with the controller's, so the loop
compiles as one function; the missed-step count is its last state (``missed_steps`` in ``summary.csv``).

Examples
--------
>>> import math
>>> from vdesign.control.base import OpenLoop, Reference
>>> from vdesign.pumps.stepper import Stepper
>>> st = Stepper(math.radians(1.8), 1000.0, 1e6, 1.0)
>>> c = StepperDriven(OpenLoop(dt=1e-3, limit=1.0), st, None, max_angle=math.radians(17.0))
>>> c.reset()
>>> a = c.step(0.0, {"pressure_a": 0.0, "pressure_b": 0.0}, Reference(math.radians(4.0), 0, 0, 0))
>>> round(math.degrees(a), 3)  # one pulse per sample at 1000 steps/s: 1.8 deg
1.8
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from vdesign import glossary
from vdesign.control.base import Controller, Reference, state_vector
from vdesign.pumps.piston import SwashplateParameters
from vdesign.pumps.stepper import Stepper, stepper_update

__all__ = ["StepperDriven"]


class StepperDriven(Controller):
    """``inner``'s stroke command realised by a stepper on the swashplate (module docstring).

    Parameters
    ----------
    inner : Controller
        The feedback law; its command is the swash angle [rad], its limit the swash stop.
    stepper : Stepper
        The motor.
    swash : SwashplateParameters or None
        Moment constants of velocity-control paper eqs 10-14 (None: no moment, no missed steps).
    max_angle : float
        Swash stop [rad].
    """

    def __init__(
        self,
        inner: Controller,
        stepper: Stepper,
        swash: SwashplateParameters | None,
        max_angle: float,
    ) -> None:
        self.inner = inner
        self.stepper = stepper
        self.swash = swash
        self.max_angle = max_angle
        self.dt = inner.dt
        self.limit = inner.limit

    @property
    def columns(self) -> tuple[tuple[str, int, float], ...]:
        """Recorded states: the inner controller's, then the rotor angle [deg] and the missed steps."""
        k = self.inner.n_states
        own = (
            ("swash_angle_deg", k + 2, glossary.to_unit(self.stepper.step_angle, "_deg")),
            ("missed_steps", k + 3, 1.0),
        )
        return tuple(getattr(self.inner, "columns", ())) + own

    @property
    def missed_index(self) -> int:
        """Index of the missed-step count in the state vector."""
        return self.inner.n_states + 3

    @property
    def n_states(self) -> int:
        return self.inner.n_states + 4  # pulse position, pulse rate, rotor steps, missed steps

    def initial_state(self) -> np.ndarray:
        return np.concatenate([self.inner.initial_state(), np.zeros(4)])

    def law(self, xc: Any, t: Any, measurement: Mapping[str, Any], reference: Reference) -> tuple[Any, Any]:
        k = self.inner.n_states
        inner_state = xc[:k] if k > 0 else np.zeros(0)
        y, inner_next = self.inner.law(inner_state, t, measurement, reference)
        target = y
        dp = measurement["pressure_a"] - measurement["pressure_b"]
        drive = (xc[k], xc[k + 1], xc[k + 2], xc[k + 3])
        nxt, _torque = stepper_update(self.stepper, drive, target, dp, self.dt, self.swash, self.max_angle)
        command = nxt[2] * self.stepper.step_angle
        items = [inner_next[i] for i in range(k)] + list(nxt)
        return command, state_vector(items)
