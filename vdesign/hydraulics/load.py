"""The load the rod moves: mass, viscous and Coulomb friction, spring, constant force, force profiles.

Sign convention (one for every load force of a study): ``+x`` is the direction the rod extends (side A, the cap
side of a single rod, grows); every load force -- viscous and Coulomb friction, spring with its preload, the constant
``force`` and the ``[[load.profile]]`` tables -- is positive when it **opposes** ``+x``, i.e. when the actuator must
push (side A loaded) to hold it. Gravity on a lift whose rod extends upwards is ``force = m g`` (positive); a load
that pulls the rod out is negative. :func:`actuator_force` is the force the actuator exerts along a motion ``x(t)``;
the design (load pressure, charge, drive torque, input energy) and the plants read the load through it and
:func:`load_forces`.

Examples
--------
>>> load = Load(mass=10.0, viscous=400.0)
>>> forces = load_forces(load, 0.0, 0.1)
>>> round(float(forces.viscous), 6)
40.0

References
----------
Full records, with DOIs where they exist: ``docs/references.md``.

.. [1] T. B. Li, *Design and Control of a Variable Displacement Vane Pump for Valveless Hydraulic Actuation*, PhD
   dissertation, Vanderbilt University, 2008 ("the thesis"): the piston's equation of motion (eq 4-1) and the rig's
   load (Table II).
.. [2] *The Velocity Control of the Electro-Hydraulic Servo System*, cited by title: the load and its
   spring (eqs 31-32).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

from vdesign.load_profile import ForceProfile, profile_force
from vdesign.symbolic import math_for

__all__ = ["Load", "LoadForces", "load_forces", "actuator_force", "sine_motion"]


@dataclass(frozen=True)
class Load:
    """Moving mass and what resists it (thesis eq 4-1; velocity-control paper eqs 31-32).

    Parameters
    ----------
    mass : float
        Moving mass, piston and rod included [kg] (thesis rig: 10 kg slide; 29.5 kg in chapter V).
    viscous : float
        Viscous friction ``b_p`` [N s/m] (thesis Table II: 400; its "N-m" unit is an OCR/typo slip).
    coulomb : float
        Coulomb (seal) friction ``f_c`` [N].
    coulomb_velocity : float
        Velocity scale of the ``tanh`` smoothing of Coulomb friction [m/s].
    spring : float
        Spring rate ``k_mech`` [N/m] (velocity-control paper eq 32).
    preload : float
        Spring force at ``x = 0`` [N], opposing +x when positive.
    force : float
        Constant load force on the rod (gravity, a process force), positive opposing +x [N] (module docstring).
    profiles : tuple of ForceProfile
        Load forces over time or position (:mod:`vdesign.load_profile`), positive opposing +x [N]; they add.
    """

    mass: float
    viscous: float = 0.0
    coulomb: float = 0.0
    coulomb_velocity: float = 1.0e-3
    spring: float = 0.0
    preload: float = 0.0
    force: float = 0.0
    profiles: tuple[ForceProfile, ...] = ()

    @property
    def timed(self) -> bool:
        """True when a profile changes the force in time (plants then pass the time to :func:`load_forces`)."""
        return any(prof.axis == "time" for prof in self.profiles)

    def __post_init__(self) -> None:
        if not self.mass > 0.0:
            raise ValueError(f"load mass must be positive, got {self.mass!r}")
        for name in ("viscous", "coulomb", "spring"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"load {name} must not be negative, got {getattr(self, name)!r}")
        if not self.coulomb_velocity > 0.0:
            raise ValueError(f"load coulomb_velocity must be positive, got {self.coulomb_velocity!r}")


class LoadForces(NamedTuple):
    """Resisting forces [N] (each opposes +x when positive) of :func:`load_forces`."""

    viscous: Any
    coulomb: Any
    spring: Any
    external: Any

    @property
    def total(self) -> Any:
        """Net resisting force [N]."""
        return self.viscous + self.coulomb + self.spring + self.external


def load_forces(load: Load, x: Any, v: Any, t: Any = None) -> LoadForces:
    """Forces resisting the piston at position ``x`` [m], velocity ``v`` [m/s] and time ``t`` [s].

    Notes
    -----
    Viscous ``b_p v``; Coulomb ``f_c tanh(v / v_s)`` (a smooth sign, so CVODES and the SMC's derivative of
    f_c exist; error against ``f_c sign(v)`` below 4 % for ``|v| > 2 v_s``); spring ``k x + F_0``; the
    constant force and the profiles (:func:`vdesign.load_profile.profile_force`) are ``external``; all of them
    oppose +x when positive (module docstring). With ``t = None`` a time profile is
    left out: that is a controller's model, which does not know the load's schedule; every plant passes ``t``.
    """
    ns = math_for(x, v)
    external = load.force + 0.0 * v
    for prof in load.profiles:
        if prof.axis == "position" or t is not None:
            external = external + profile_force(prof, t, x)
    return LoadForces(
        viscous=load.viscous * v,
        coulomb=load.coulomb * ns.tanh(v / load.coulomb_velocity),
        spring=load.spring * x + load.preload,
        external=external,
    )


def actuator_force(load: Load, x: Any, v: Any, a: Any, t: Any = None) -> Any:
    """Force the actuator exerts on the rod to move the load along ``x, v, a`` at ``t`` [N], positive in +x.

    Parameters
    ----------
    load : Load
        The load.
    x, v, a : array_like
        Position [m], velocity [m/s] and acceleration [m/s^2] of the rod.
    t : array_like, optional
        Time [s]; a time profile is left out without it (as :func:`load_forces`).

    Returns
    -------
    F : array_like
        ``m a + F_load(x, v, t)`` (thesis eq 4-1, velocity-control paper eq 31), the net hydraulic force ``p_a a_a - p_b
        a_b - p_amb (a_a - a_b)`` the chambers must give; positive: side A holds it.

    Examples
    --------
    A 400 kg lift held still (``force = m g``, +x up): the actuator pushes with ``m g``.

    >>> round(float(actuator_force(Load(mass=400.0, force=400.0 * 9.80665), 0.0, 0.0, 0.0)), 3)
    3922.66
    """
    return load.mass * a + load_forces(load, x, v, t).total


def sine_motion(amplitude: float, frequency: float, t: Any, offset: float = 0.0) -> tuple[Any, Any, Any]:
    """Position, velocity and acceleration of the duty ``x = x_0 + a sin(2 pi f t)`` at ``t`` [s] -> [m, m/s, m/s^2].

    Examples
    --------
    >>> [round(float(q), 6) for q in sine_motion(0.01, 1.0, 0.25)]
    [0.01, 0.0, -0.394784]
    """
    import numpy as np

    w = 2.0 * np.pi * frequency
    s, c = np.sin(w * np.asarray(t, dtype=float)), np.cos(w * np.asarray(t, dtype=float))
    return offset + amplitude * s, amplitude * w * c, -amplitude * w**2 * s
