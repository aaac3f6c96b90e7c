"""Leakage, viscous drag and friction of a vane pump; volumetric and mechanical efficiency.

The thesis sets the leakage factor ``L_f`` of eq 4-4 to zero; a design tool must not. Each loss path is a
laminar parallel-plate gap (Poiseuille for leakage, Couette for drag), which holds while the gap
Reynolds number is small (gaps of 5-20 um at the speeds of small pumps). All functions accept numbers,
numpy arrays or CasADi symbols; the vane count ``N`` is a Python ``int``.

Sealing picture (ports timed to the chamber pitch): the two lands between the ports (top and bottom)
each span one pitch ``2 pi/N`` and hold one sealing vane, taken at the land centre (``theta = 0`` and
``pi``). Leakage runs from the discharge to the suction port across both lands in parallel.

References
----------
Full records, with DOIs where they exist: ``docs/references.md``.

.. [1] T. B. Li, *Design and Control of a Variable Displacement Vane Pump for Valveless Hydraulic Actuation*, PhD
   dissertation, Vanderbilt University, 2008 ("the thesis"): the pump's leakage factor (eq 4-4), push rods (Fig
   2-7), the shaft power (ch. V).
.. [2] *The Velocity Control of the Electro-Hydraulic Servo System*, cited by title: the pump's net flow
   (eq 19).
.. [3] F. M. White, *Viscous Fluid Flow*, 3rd ed., McGraw-Hill, 2006: plane Poiseuille (eq 3-42) and Couette (eq
   3-36) flow.
.. [4] J. Ivantysyn and M. Ivantysynova, *Hydrostatic Pumps and Motors*, Akadémiai Kiadó, 2001: running clearances
   (ch. 5).
.. [5] Y. Inaguma and A. Hibi, Proceedings of the IMechE, Part C, 2005: the clearances of small vane pumps.
.. [6] Toyota repair manual of an automotive vane pump: the service limit of the rotor-to-plate clearance.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from vdesign.symbolic import math_for

__all__ = [
    "Clearances",
    "LossParameters",
    "LeakageBreakdown",
    "DragBreakdown",
    "gap_leakage",
    "couette_shear_force",
    "leakage_paths",
    "viscous_drag",
    "vane_tip_friction_torque",
    "ideal_torque",
    "volumetric_efficiency",
    "mechanical_efficiency",
]


@dataclass(frozen=True)
class Clearances:
    """Running clearances (gap heights) of a small precision vane pump [m].

    Attributes
    ----------
    axial : float
        Gap between each rotor/vane end face and its end plate [m]; 10 um.
    tip : float
        Mean film between a vane tip and the stator bore [m]; 5 um (tips are pushed onto the ring, thesis
        push rods, so the film is thinner than the machined gaps).
    side : float
        Gap between a vane face and its slot wall [m]; 10 um.

    Notes
    -----
    Lubricating gaps in hydrostatic displacement machines are typically 5-20 um (Ivantysyn and
    Ivantysynova, *Hydrostatic Pumps and Motors*, 2001, ch. 5; the same range is quoted for vane pumps
    by Inaguma and Hibi, Proc. IMechE C 2005). A service limit of 30 um for the rotor-groove-to-plate
    clearance of an automotive vane pump (Toyota repair manual) bounds them from above.

    Examples
    --------
    >>> Clearances().axial
    1e-05
    """

    axial: float = 10e-6
    tip: float = 5e-6
    side: float = 10e-6

    def scaled(self, factor: float) -> Clearances:
        """All three gaps times ``factor`` [-]."""
        return Clearances(self.axial * factor, self.tip * factor, self.side * factor)


@dataclass(frozen=True)
class LossParameters:
    """Friction and seal parameters of a vane pump.

    Attributes
    ----------
    tip_friction : float
        Coulomb coefficient, vane tip on the stator [-]; 0.1 (carbon-graphite on steel in water, typical
        0.05-0.2, e.g. Roymech friction tables).
    tip_pressure_fraction : float
        Share of the discharge pressure that loads a discharge-side vane tip radially [-]; 0.5 for a
        linear pressure drop across the tip land with the slot bottom unbalanced (assumption).
    seal_torque : float
        Shaft lip seal plus two small ball bearings [N m]; 0.03 (a few watts at 1750 rpm, the order
        given by lip-seal friction-loss charts for a 12 mm shaft, e.g. SKF *Industrial shaft seals*).
    vane_density : float
        Vane material [kg/m^3]; 7850 (steel, ASM).
    """

    tip_friction: float = 0.1
    tip_pressure_fraction: float = 0.5
    seal_torque: float = 0.03
    vane_density: float = 7850.0


def gap_leakage(b: Any, h: Any, l: Any, viscosity: Any) -> Any:  # noqa: E741 - textbook symbol
    """Leakage coefficient of a laminar parallel-plate gap [m^3/(s Pa)].

    Parameters
    ----------
    b : array_like
        Gap width across the flow [m].
    h : array_like
        Gap height [m].
    l : array_like
        Gap length along the flow [m].
    viscosity : float
        Dynamic viscosity [Pa s].

    Returns
    -------
    C : array_like
        ``Q / dp = b h^3 / (12 mu l)`` [m^3/(s Pa)].

    Notes
    -----
    Plane Poiseuille flow (e.g. White, *Viscous Fluid Flow*, 3rd ed., eq 3-42), stationary walls; wall
    motion adds a Couette flow that is pressure-independent and averages out over a land. Valid for
    ``h << b, l`` and laminar gap flow.

    Examples
    --------
    >>> gap_leakage(0.016, 10e-6, 0.0033, 1e-3)  # doctest: +ELLIPSIS
    4.04...e-13
    """
    return b * h**3 / (12.0 * viscosity * l)


def couette_shear_force(area: Any, velocity: Any, h: Any, viscosity: Any) -> Any:
    """Viscous shear force on a plate sliding over a gap [N].

    Parameters
    ----------
    area : array_like
        Wetted area [m^2].
    velocity : array_like
        Sliding speed [m/s].
    h : array_like
        Gap height [m].
    viscosity : float
        Dynamic viscosity [Pa s].

    Returns
    -------
    F : array_like
        ``mu v A / h`` [N].

    Notes
    -----
    Plane Couette flow (White, *Viscous Fluid Flow*, eq 3-36). Valid for a laminar gap.

    Examples
    --------
    >>> couette_shear_force(1e-4, 1.0, 10e-6, 1e-3)
    0.01
    """
    return viscosity * velocity * area / h


@dataclass(frozen=True)
class LeakageBreakdown:
    """Leakage coefficient of each path [m^3/(s Pa)]; fields may be CasADi expressions."""

    end_plate: Any
    vane_end: Any
    vane_tip: Any
    vane_side: Any

    @property
    def total(self) -> Any:
        """Sum over the parallel paths [m^3/(s Pa)]."""
        return self.end_plate + self.vane_end + self.vane_tip + self.vane_side


def leakage_paths(
    R: Any,
    r: Any,
    W: Any,
    L: Any,
    N: int,
    slot_depth: Any,
    clearances: Clearances,
    viscosity: Any,
) -> LeakageBreakdown:
    """Leakage coefficient of each gap path from discharge to suction.

    Parameters
    ----------
    R : float
        Stator bore radius [m].
    r : float
        Rotor radius [m].
    W : float
        Vane width [m].
    L : float
        Rotor depth [m].
    N : int
        Vane count [-].
    slot_depth : float
        Radial depth of the vane slots (= vane length) [m].
    clearances : Clearances
        Gap heights [m].
    viscosity : float
        Dynamic viscosity [Pa s].

    Returns
    -------
    LeakageBreakdown
        Per-path coefficients [m^3/(s Pa)].

    Notes
    -----
    Each path is :func:`gap_leakage`; the two lands act in parallel.

    - ``end_plate``: rotor face across each land, both plates (4 paths); ``b = slot_depth`` (the slotted
      rim band, the hub seals to the shaft separately), ``l = (r - slot_depth/2) 2 pi/N``, ``h = axial``.
    - ``vane_end``: the sealing vane's two ends, ``l = W``, ``b`` = its extension ``r_s - r``; at the land
      centres the extensions ``R - x - r`` and ``R + x - r`` sum to ``2 (R - r)`` for any ``x``, so the path
      does not depend on the offset. ``h = axial``.
    - ``vane_tip``: the sealing vane's tip land, ``b = L``, ``l = W`` (flat tip; a rounded tip seals over
      less), ``h = tip``, one vane per land.
    - ``vane_side``: down one face of the sealing vane's slot and up the other (two gaps in series),
      ``b = L``, ``l`` = engaged length ``slot_depth - (R - r)`` at the mean extension, ``h = side``.

    The thesis (eq 4-4) sets this coefficient ``L_f`` to zero.

    Examples
    --------
    >>> paths = leakage_paths(0.017, 0.016, 0.0033, 0.016, 4, 0.008, Clearances(), 1e-3)
    >>> round(paths.total * 1e13, 3)  # m^3/(s Pa) x 1e13
    5.34
    """
    mu = viscosity
    pitch = 2.0 * np.pi / N
    land_length = (r - 0.5 * slot_depth) * pitch
    end_plate = 4.0 * gap_leakage(slot_depth, clearances.axial, land_length, mu)
    vane_end = 2.0 * gap_leakage(2.0 * (R - r), clearances.axial, W, mu)
    vane_tip = 2.0 * gap_leakage(L, clearances.tip, W, mu)
    engaged = slot_depth - (R - r)
    vane_side = 2.0 * gap_leakage(L, clearances.side, 2.0 * engaged, mu)
    return LeakageBreakdown(end_plate, vane_end, vane_tip, vane_side)


@dataclass(frozen=True)
class DragBreakdown:
    """Viscous drag torque of each gap [N m]; fields may be CasADi expressions."""

    rotor_faces: Any
    vane_tips: Any
    vane_ends: Any

    @property
    def total(self) -> Any:
        """Sum [N m]."""
        return self.rotor_faces + self.vane_tips + self.vane_ends


def viscous_drag(
    R: Any,
    r: Any,
    W: Any,
    L: Any,
    N: int,
    shaft_radius: Any,
    clearances: Clearances,
    viscosity: Any,
    speed: Any,
) -> DragBreakdown:
    """Couette drag torque in the running gaps.

    Parameters
    ----------
    R : float
        Stator bore radius [m].
    r : float
        Rotor radius [m].
    W : float
        Vane width [m].
    L : float
        Rotor depth [m].
    N : int
        Vane count [-].
    shaft_radius : float
        Inner radius of the rotor face [m].
    clearances : Clearances
        Gap heights [m].
    viscosity : float
        Dynamic viscosity [Pa s].
    speed : array_like
        Shaft speed [rad/s].

    Returns
    -------
    DragBreakdown
        Torque per gap [N m].

    Notes
    -----
    - Rotor faces (both): ``2 * pi mu omega (r^4 - r_0^4) / (2 h_axial)``, the integral of
      ``mu omega rho / h`` times ``rho`` over the annulus (slots ignored).
    - Vane tips: ``N mu (omega R) W L / h_tip * R``.
    - Vane ends: ``2 N mu omega r_m^2 W (R - r) / h_axial`` at the mean radius ``r_m = (r + R)/2``.

    Plane Couette flow (White, *Viscous Fluid Flow*, eq 3-36); churning in the chambers is neglected.

    Examples
    --------
    >>> d = viscous_drag(0.017, 0.016, 0.0033, 0.016, 4, 0.006, Clearances(), 1e-3, 183.26)
    >>> round(d.total * 1e3, 2)  # mN m
    6.07
    """
    mu = viscosity
    faces = 2.0 * np.pi * mu * speed * (r**4 - shaft_radius**4) / (2.0 * clearances.axial)
    tips = N * couette_shear_force(W * L, speed * R, clearances.tip, mu) * R
    r_mean = 0.5 * (r + R)
    ends = 2.0 * N * couette_shear_force(W * (R - r), speed * r_mean, clearances.axial, mu) * r_mean
    return DragBreakdown(faces, tips, ends)


def vane_tip_friction_torque(
    dp: Any,
    R: Any,
    r: Any,
    W: Any,
    L: Any,
    N: int,
    slot_depth: Any,
    speed: Any,
    losses: LossParameters = LossParameters(),  # noqa: B008 - frozen, immutable default
) -> Any:
    """Contact friction torque of the vane tips on the stator ring [N m].

    Parameters
    ----------
    dp : array_like
        Discharge minus suction pressure [Pa].
    R : float
        Stator bore radius [m].
    r : float
        Rotor radius [m].
    W : float
        Vane width [m].
    L : float
        Rotor depth [m].
    N : int
        Vane count [-].
    slot_depth : float
        Vane length [m].
    speed : array_like
        Shaft speed [rad/s].
    losses : LossParameters, optional
        Friction coefficient, pressure share and vane density.

    Returns
    -------
    T : array_like
        ``mu_f R (N F_c + (N/2) F_p)`` [N m].

    Notes
    -----
    Normal tip load: centrifugal ``F_c = m omega^2 r_cg`` on every vane (``m = rho W L slot_depth``,
    ``r_cg = r - slot_depth/2 + (R - r)``) plus a pressure load ``F_p = k |dp| W L`` on the ``N/2`` vanes
    in the discharge half. The thesis rig links opposite vanes with push rods (thesis Fig 2-7), which
    keeps the tips in contact; their preload is not modelled.

    Examples
    --------
    >>> T = vane_tip_friction_torque(1e6, 0.017, 0.016, 0.0033, 0.016, 4, 0.008, 183.26)
    >>> round(float(T), 4)
    0.0996
    """
    ns = math_for(dp, R, r, W, L, speed)
    mass = losses.vane_density * W * L * slot_depth
    r_cg = r - 0.5 * slot_depth + (R - r)
    centrifugal = mass * speed**2 * r_cg
    pressure = losses.tip_pressure_fraction * ns.abs(dp) * W * L
    return losses.tip_friction * R * (N * centrifugal + 0.5 * N * pressure)


def ideal_torque(displacement: Any, dp: Any) -> Any:
    """Ideal shaft torque ``D dp / (2 pi)`` [N m].

    Parameters
    ----------
    displacement : array_like
        Displacement [m^3/rev].
    dp : array_like
        Pressure rise across the pump [Pa].

    Returns
    -------
    T : array_like
        Torque without losses [N m]; negative when the pump motors.

    Notes
    -----
    Energy balance of a lossless machine, ``T omega = Q dp`` with ``Q = D omega / (2 pi)``; thesis
    chapter V uses the same shaft power.

    Examples
    --------
    >>> round(ideal_torque(2e-6, 1e6), 4)
    0.3183
    """
    return displacement * dp / (2.0 * np.pi)


def volumetric_efficiency(ideal_flow: Any, leakage_coefficient: Any, dp: Any) -> Any:
    """Volumetric efficiency in pumping, ``1 - C |dp| / |Q_i|`` clipped to ``[0, 1]`` [-].

    Parameters
    ----------
    ideal_flow : array_like
        Geometric flow [m^3/s].
    leakage_coefficient : array_like
        Total leakage coefficient [m^3/(s Pa)].
    dp : array_like
        Pressure rise the pump works against [Pa].

    Returns
    -------
    eta_v : array_like
        Net over ideal flow [-]; 0 at zero displacement or when leakage exceeds the ideal flow.

    Notes
    -----
    ``Q_net = Q_i - C dp`` (velocity-control paper eq 19 at steady state, thesis eq 4-4 with ``L_f = C``). Defined for
    pumping, with the pressure magnitude opposing delivery.

    Examples
    --------
    >>> round(float(volumetric_efficiency(1e-4, 1e-12, 1e7)), 6)
    0.9
    """
    ns = math_for(ideal_flow, leakage_coefficient, dp)
    q = ns.abs(ideal_flow)
    safe = ns.where(q > 0.0, q, 1.0)
    eta = ns.where(q > 0.0, 1.0 - leakage_coefficient * ns.abs(dp) / safe, 0.0)
    return ns.minimum(ns.maximum(eta, 0.0), 1.0)


def mechanical_efficiency(ideal: Any, loss: Any) -> Any:
    """Mechanical (hydro-mechanical) efficiency ``|T_i| / (|T_i| + T_loss)`` [-].

    Parameters
    ----------
    ideal : array_like
        Ideal torque [N m] (:func:`ideal_torque`).
    loss : array_like
        Loss torque, drag plus friction plus seal, ``>= 0`` [N m].

    Returns
    -------
    eta_m : array_like
        In ``[0, 1]``; 0 when no ideal torque is transmitted.

    Notes
    -----
    Pumping mode; thesis chapter V defines the system efficiency from the same shaft power.

    Examples
    --------
    >>> round(float(mechanical_efficiency(0.9, 0.1)), 6)
    0.9
    """
    ns = math_for(ideal, loss)
    t = ns.abs(ideal)
    total = t + loss
    safe = ns.where(total > 0.0, total, 1.0)
    return ns.where(total > 0.0, t / safe, 0.0)
