"""The controller interface: a discrete law written once for numbers and CasADi symbols.

A controller runs at a fixed sample time ``dt``. Its state (integrators, filters, delay lines) is an explicit
vector so the same law serves an interactive loop (:meth:`Controller.step`) and the compiled closed loop in
:mod:`vdesign.simulation` (:meth:`Controller.law` on CasADi symbols). Laws are written with
:func:`vdesign.symbolic.math_for` and branch with ``ns.where``.

``measurement`` is the plant's :func:`outputs` mapping (``position``, ``velocity``, ``acceleration``,
``pressure_a``, ``pressure_b``, ``offset``, ...): each law reads only what it needs. ``reference`` is a
:class:`Reference` (position and its first three derivatives).

Examples
--------
>>> from vdesign.control.pid import PID
>>> c = PID(kp=2.0, dt=1e-3, limit=1.0)
>>> c.reset()
>>> c.step(0.0, {"position": 0.0}, Reference(0.1, 0.0, 0.0, 0.0))
0.2
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from vdesign.symbolic import is_symbolic, math_for

__all__ = ["Controller", "Reference", "saturate", "OpenLoop"]


class Reference(NamedTuple):
    """Desired position and derivatives at one sample [m, m/s, m/s^2, m/s^3]."""

    position: Any
    velocity: Any
    acceleration: Any
    jerk: Any


def saturate(u: Any, limit: float) -> Any:
    """``u`` clipped to ``[-limit, limit]``.

    >>> float(saturate(2.0, 1.0))
    1.0
    """
    if not is_symbolic(limit) and limit == float("inf"):  # a symbolic limit (a compiled loop's input) clips
        return u
    ns = math_for(u)
    return ns.minimum(ns.maximum(u, -limit), limit)


class Controller(ABC):
    """A discrete controller: ``reset()``, ``step(t, measurement, reference) -> command``.

    Subclasses define :attr:`n_states`, :meth:`initial_state` and :meth:`law`. Every command is clipped to
    ``limit`` (the stator travel), and integral states are frozen while the command saturates (clamping
    anti-windup), so the loop stays stable when the actuator saturates.
    """

    dt: float
    limit: float

    @property
    @abstractmethod
    def n_states(self) -> int:
        """Length of the controller state vector."""

    @abstractmethod
    def initial_state(self) -> np.ndarray:
        """State at ``reset()``."""

    @abstractmethod
    def law(self, xc: Any, t: Any, measurement: Mapping[str, Any], reference: Reference) -> tuple[Any, Any]:
        """``(command, next_state)``: the command for this sample and the state for the next one."""

    def reset(self) -> None:
        """Back to the initial state."""
        self._state = self.initial_state()

    def step(self, t: float, measurement: Mapping[str, Any], reference: Reference) -> float:
        """One sample: the command [m of stator offset] to hold until the next sample."""
        if not hasattr(self, "_state"):
            self.reset()
        u, nxt = self.law(self._state, t, measurement, reference)
        self._state = np.asarray(nxt, dtype=float).reshape(-1)
        return float(u)


class OpenLoop(Controller):
    """Open loop: the trajectory *is* the stator offset command [m], clipped to the travel."""

    def __init__(self, dt: float, limit: float) -> None:
        self.dt = dt
        self.limit = limit

    @property
    def n_states(self) -> int:
        return 0

    def initial_state(self) -> np.ndarray:
        return np.zeros(0)

    def law(self, xc: Any, t: Any, measurement: Mapping[str, Any], reference: Reference) -> tuple[Any, Any]:
        return saturate(reference.position, self.limit), xc


def state_vector(items: list[Any]) -> Any:
    """Stack controller states (numpy or CasADi), an empty float array for none."""
    if not items:
        return np.zeros(0)
    from vdesign.plants import vector

    return vector(items)
