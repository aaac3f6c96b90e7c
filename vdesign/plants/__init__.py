"""Plants: assembled dynamic models that the simulator, linearisation and the optimizer share.

The plant contract
------------------
A plant is a :class:`Plant`: a frozen bundle of plain functions over a frozen parameter dataclass. Every
function is written with :func:`vdesign.symbolic.math_for`, so the *same* formula evaluates on numpy floats
and on CasADi ``SX``/``MX`` symbols (one copy of each formula).

``f(t, x, u, params) -> vector``
    State derivative. ``x`` is the state vector (numpy 1-D array or CasADi column), ``u`` the scalar input
    (for pump plants: the commanded stator offset [m]; for valve plants: the spool command), ``t`` [s].
    Return it with :func:`vector` so it is a numpy array for numbers and a CasADi column for symbols.
    Pressures are absolute [Pa] and bounded below (smoothly) by the fluid's ``vapour_pressure``; the piston
    has smooth stiff end stops at the stroke ends. Input saturation that belongs to the hardware (the
    stator's travel) is applied inside ``f``.
``state_names(params) -> tuple[str, ...]``
    One name per state, in order. Standard names: ``position`` [m], ``velocity`` [m/s], ``pressure_a``,
    ``pressure_b`` [Pa], ``offset`` and ``offset_rate`` (stator, when it has dynamics), ``spool`` ...
``state_scale(params) -> numpy array``
    A typical magnitude of each state (positive). The simulator integrates ``z = x / scale`` so that one
    scalar ``abstol`` suits metres and pascals alike (1.5 GPa oil is stiff).
``initial_state(params) -> numpy array``
    The state at ``t = 0`` (piston at its start position, at rest, chambers at the precharge pressure).
``outputs(x, u, params) -> dict[str, expression]``
    Named physical outputs in SI, symbolic-safe. Every plant gives at least ``position``, ``velocity``,
    ``acceleration``, ``offset`` (the actual actuator input: stator offset) and, when it models them,
    ``pressure_a``, ``pressure_b`` [Pa] and ``pump_flow`` [m^3/s] (geometric delivery ``k_p y``). These are
    also what a controller measures.
``power_terms(x, u, params) -> dict[str, expression]``
    Instantaneous powers [W] that the simulator integrates as quadratures over each control interval (for
    the energy balance); an empty dict when the plant has none. See
    :data:`vdesign.plants.pump_cylinder.POWER_TERMS` for the pump plant's names and the balance they close.
``input_delay(params) -> float``
    Pure transport delay of the input [s] (0 for physical plants); the simulator realises it as an exact
    discrete delay line at the control rate.
``input_limit(params) -> float``
    Largest useful ``|u|`` (stator travel) [m]; controllers clip their command to it.

Examples
--------
>>> from vdesign.plants.linear import LINEAR, LinearParams
>>> p = LinearParams(gain=540.0, pole=30.0, delay=0.01)
>>> LINEAR.state_names(p)
('position', 'velocity')
>>> [float(v) for v in LINEAR.f(0.0, LINEAR.initial_state(p), 1.0, p)]
[0.0, 540.0]
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vdesign.symbolic import is_symbolic

__all__ = ["Plant", "vector", "STANDARD_OUTPUTS"]

#: Outputs every plant returns from ``outputs`` (NaN when a plant does not model one, e.g. linear pressures).
STANDARD_OUTPUTS = ("position", "velocity", "acceleration", "offset", "pressure_a", "pressure_b", "pump_flow")


def vector(items: Sequence[Any]) -> Any:
    """Stack scalars into a state vector: a CasADi column if any item is symbolic, else a float numpy array.

    >>> vector([1.0, 2.0])
    array([1., 2.])
    """
    if any(is_symbolic(i) for i in items):
        import casadi as ca

        return ca.vertcat(*items)
    return np.array([float(i) for i in items])


@dataclass(frozen=True)
class Plant:
    """A dynamic model: the functions of the plant contract (module docstring) over a parameter dataclass.

    Parameters
    ----------
    name : str
        Study ``[plant] type`` this model implements (``"pump-cylinder"``, ``"linear"``, ...).
    f, state_names, state_scale, initial_state, outputs, power_terms, input_delay, input_limit : callable
        The contract functions, documented in the module docstring.
    stiffness_probes : callable or None
        ``(params, x0) -> list of states`` where the plant is stiffest beyond the generic probes of
        :func:`vdesign.closedloop._probe_states` (e.g. a valve wide open at a small metering drop); ``None``: none.
    stiffness_commands : callable or None
        ``params -> tuple of commands`` at which every probe state is also evaluated, beyond ``0`` and half the
        input limit (entrained air: the full command, whose flow the pressure-dependent modulus multiplies);
        ``None``: none.
    step_bound : callable or None
        ``params -> b``, the largest ``h |lambda|_max`` an RK4 sub-step may take
        (:func:`vdesign.closedloop.rk_substeps`); ``None``: 1 (the stability rule).
    timed : callable or None
        ``params -> bool``: True when the plant's load changes in time (:mod:`vdesign.load_profile`); its
        ``outputs`` and ``power_terms`` then take the time as a fourth argument ``t`` [s]. ``None``: never.
    """

    name: str
    f: Callable[[Any, Any, Any, Any], Any]
    state_names: Callable[[Any], tuple[str, ...]]
    state_scale: Callable[[Any], np.ndarray]
    initial_state: Callable[[Any], np.ndarray]
    outputs: Callable[[Any, Any, Any], dict[str, Any]]
    power_terms: Callable[[Any, Any, Any], dict[str, Any]]
    input_delay: Callable[[Any], float]
    input_limit: Callable[[Any], float]
    stiffness_probes: Callable[[Any, np.ndarray], list[np.ndarray]] | None = None
    stiffness_commands: Callable[[Any], tuple[float, ...]] | None = None
    step_bound: Callable[[Any], float] | None = None
    timed: Callable[[Any], bool] | None = None
