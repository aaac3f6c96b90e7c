"""Cylinder block, slippers and valve plate of a swashplate axial piston pump: geometry, leakage, drag, mass.

The sizing relations the optimizer needs beyond the flow model of :mod:`vdesign.pumps.piston` (velocity-control paper
eqs 15-19): the piston stroke and mean speed, the ligament between neighbouring bores on the pitch circle, the kidney
port area of the valve plate, the hydrostatically balanced slipper, the total leakage coefficient ``C_tp``
of velocity-control paper eq 18 built from the laminar gaps (pistons in their bores, slippers on the swashplate, the
valve plate's sealing lands), the viscous drag torque of the same gaps, and a solid model of the pump for its
mass and envelope. Every function takes numbers or CasADi symbols (:mod:`vdesign.symbolic`); the piston
count ``N`` may be a symbol too (the expressions are smooth in it).

The construction ratios of :class:`PistonConstruction` (guide length, port and land widths, slipper pocket,
walls) are proportions of the piston diameter that a designer fixes before sizing; they are stated
assumptions, each with the rule it stands for, to revisit for a real pump.

Examples
--------
>>> c = PistonConstruction()
>>> d, R, a = 0.010, 0.020, np.radians(17.0)
>>> round(float(piston_stroke(R, a)) * 1e3, 3)  # mm: 2 R tan a
12.229
>>> round(float(bore_ligament(d, R, 7)) * 1e3, 3)  # mm: 2 R sin(pi/7) - d
7.355

References
----------
Full records, with DOIs where they exist: ``docs/references.md``.

.. [1] *The Velocity Control of the Electro-Hydraulic Servo System*, cited by title: the flow model (eqs
   15-19).
.. [2] J. Ivantysyn and M. Ivantysynova, *Hydrostatic Pumps and Motors*, Akadémiai Kiadó, 2001: piston and slipper
   kinematics (ch. 2), running gaps (ch. 5).
.. [3] N. D. Manring, *Hydraulic Control Systems*, Wiley, 2005: the piston's free body (ch. 4).
.. [4] W. B. Rowe, *Hydrostatic and Hybrid Bearing Design*, Butterworths, 1983: the circular hydrostatic pad.
.. [5] W. C. Young and R. G. Budynas, *Roark's Formulas for Stress and Strain*, 7th ed., McGraw-Hill, 2002:
   thin-walled cylinders, clamped circular plates (Table 11.2).
.. [6] Bosch Rexroth, data sheet RE 92711, axial piston variable pump A10VSO series 31: the catalogue mass factor.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from vdesign.symbolic import math_for

__all__ = [
    "PistonConstruction",
    "piston_stroke",
    "mean_piston_speed",
    "bore_ligament",
    "block_wall",
    "kidney_area",
    "slipper_radius",
    "pad_force",
    "slipper_contact_pressure",
    "piston_leakage_coefficient",
    "piston_drag_torque",
    "PistonLosses",
    "PistonLossTorque",
    "piston_loss_torque",
    "piston_slider_mass",
    "slipper_sliding_speed",
    "slipper_lift_off_force",
    "piston_side_pressure",
    "speed_size",
    "piston_internal_volume",
    "piston_pump_body",
    "kinematic_ripple",
]


@dataclass(frozen=True)
class PistonConstruction:
    """Proportions and materials of the solid model of a swashplate piston pump (ratios to the piston diameter).

    Attributes
    ----------
    guide_ratio : float
        Piston length guided in its bore at the outer dead centre over ``d`` [-]; 1.5 (the bore must hold the
        piston against the side load ``F tan a``; guide lengths of 1.2-2 diameters are usual).
    port_ratio : float
        Radial width of the block ports and of the valve-plate kidneys over ``d`` [-]; 0.8 (the port is
        narrower than the bore so the bore bottom keeps a seat).
    land_ratio : float
        Width of each sealing land of the valve plate, inside and outside the kidneys, over ``d`` [-]; 0.25.
    pocket_ratio : float
        Slipper pocket radius over its outer radius ``r_i / r_o`` [-]; 0.6.
    slipper_fit : float
        Largest slipper outer diameter over the pitch chord ``2 R sin(pi/N)`` [-]; 0.9 (the retainer plate
        needs a web between neighbouring slippers).
    bottom_ratio : float
        Block material between the bore bottoms and the port face over ``d`` [-]; 0.5.
    dead_ratio : float
        Dead length of each bore at the inner dead centre (over ``d``) [-]; 0.25.
    swashplate_ratio, valve_plate_ratio, slipper_ratio : float
        Thickness of the swashplate, the valve plate and a slipper over ``d`` [-]; 0.6, 0.3, 0.4.
    piston_fill : float
        Solid fraction of a piston (hollow pistons: 0.5).
    housing_wall : float
        Wall of the aluminium case around the block [m]; 6 mm (a drained case at low pressure: casting and
        bolting set the wall, not stress).
    housing_gap : float
        Radial gap between the block and the case [m]; 3 mm.
    shaft_extension : float
        Shaft stub and bearing boss beyond the body, counted in the length [m]; 40 mm.
    steel_density : float
        Block, pistons, slippers, plates, shaft [kg/m^3]: 7850 (carbon steel, ASM).
    housing_density : float
        Aluminium case [kg/m^3]: 2700 (6061, ASM).
    cover_stress : float
        Allowed bending stress of the aluminium port cover [Pa]: 6061-T6 yield 276 MPa over 4 (ASM).
    mass_factor : float
        Catalogue mass over the solid model's mass [-]: 4.2, the geometric-mean factor over the Bosch Rexroth
        A10VSO series 31 (data sheet RE 92711: 18, 28, 45, 71, 100, 140 cm^3 weigh 12, 15, 21, 33, 45, 60 kg),
        each size modelled at 280 bar with 9 pistons, 18 deg and ``R = 2.2 d``; the ratio runs from 5.2 at
        18 cm^3 to 3.8 at 140 cm^3 (+24/-8 % about the mean, 10 % rms; the tests recompute it). The solid model counts
        the rotating group and a bare aluminium case; a built pump also carries its bearings, the controller and
        its servo piston, the swashplate's cradle, bolts, a through-drive flange and a cast-iron housing.
    """

    guide_ratio: float = 1.5
    port_ratio: float = 0.8
    land_ratio: float = 0.25
    pocket_ratio: float = 0.6
    slipper_fit: float = 0.9
    bottom_ratio: float = 0.5
    dead_ratio: float = 0.25
    swashplate_ratio: float = 0.6
    valve_plate_ratio: float = 0.3
    slipper_ratio: float = 0.4
    piston_fill: float = 0.5
    housing_wall: float = 0.006
    housing_gap: float = 0.003
    shaft_extension: float = 0.040
    steel_density: float = 7850.0
    housing_density: float = 2700.0
    cover_stress: float = 276e6 / 4.0
    mass_factor: float = 4.2


def piston_stroke(R: Any, angle: Any) -> Any:
    """Piston stroke ``s = 2 R tan a`` [m].

    Parameters
    ----------
    R : array_like
        Pitch radius [m].
    angle : array_like
        Swash angle [rad].

    Returns
    -------
    s : array_like
        [m]; ``N A s`` is the displacement per revolution, ``2 pi`` times velocity-control paper eq 15.

    Examples
    --------
    >>> round(float(piston_stroke(0.02, np.radians(45.0))), 6)
    0.04
    """
    ns = math_for(R, angle)
    return 2.0 * R * ns.tan(angle)


def mean_piston_speed(R: Any, angle: Any, speed: Any) -> Any:
    """Mean piston speed over a revolution, ``2 s n = 2 R tan(a) omega / pi`` [m/s].

    Parameters
    ----------
    R : array_like
        Pitch radius [m].
    angle : array_like
        Swash angle [rad].
    speed : array_like
        Shaft speed ``omega`` [rad/s].

    Returns
    -------
    v_m : array_like
        [m/s]: the piston travels ``2 s`` per revolution, ``n = omega / 2 pi`` revolutions per second.

    Examples
    --------
    >>> round(float(mean_piston_speed(0.02, np.radians(45.0), 2 * np.pi * 25)), 6)  # 1500 rpm, 40 mm stroke
    2.0
    """
    return 2.0 * piston_stroke(R, angle) * speed / (2.0 * np.pi)


def bore_ligament(d: Any, R: Any, N: Any) -> Any:
    """Least block material between neighbouring bores on the pitch circle, ``2 R sin(pi/N) - d`` [m].

    Parameters
    ----------
    d : array_like
        Piston (bore) diameter [m].
    R : array_like
        Pitch radius [m].
    N : int or casadi.SX
        Piston count [-].

    Returns
    -------
    b : array_like
        The chord between bore centres less one diameter [m]; negative when the bores overlap.

    Examples
    --------
    >>> abs(round(float(bore_ligament(0.01, 0.01, 6)), 9))  # hexagon: chord = R, bores touch
    0.0
    """
    ns = math_for(d, R, N)
    return 2.0 * R * ns.sin(np.pi / N) - d


def block_wall(d: Any, p: Any, ratio: float, stress: float) -> Any:
    """Least wall of the cylinder block around a bore: the larger of ``ratio d`` and the hoop rule [m].

    Parameters
    ----------
    d : array_like
        Bore diameter [m].
    p : array_like
        Largest bore pressure [Pa].
    ratio : float
        Least wall over the diameter [-] (``[requirements] min_ligament_ratio``).
    stress : float
        Allowed hoop stress of the block [Pa] (``[requirements] block_stress_limit``).

    Returns
    -------
    t : array_like
        ``max(ratio d, p d / (2 sigma))`` [m]: the thin-walled cylinder ``sigma = p r / t`` (Roark, Formulas for
        Stress and Strain, 7th ed., Table 13.1 case 1a) with ``r = d/2``, or the least ligament ratio.

    Examples
    --------
    >>> round(float(block_wall(0.01, 400e5, 0.2, 100e6)) * 1e3, 3)  # mm: the ratio rule, 0.2 d
    2.0
    >>> round(float(block_wall(0.01, 600e5, 0.2, 100e6)) * 1e3, 3)
    3.0
    """
    ns = math_for(d, p)
    return d * ns.maximum(ratio, p / (2.0 * stress))


def kidney_area(d: Any, R: Any, port_ratio: float) -> Any:
    """Area of the pressure kidney of the valve plate, ``w (pi R - w)`` with ``w = port_ratio d`` [m^2].

    Parameters
    ----------
    d : array_like
        Piston diameter [m].
    R : array_like
        Pitch radius [m].
    port_ratio : float
        Kidney width over ``d`` [-] (:attr:`PistonConstruction.port_ratio`).

    Returns
    -------
    A_k : array_like
        [m^2]: a kidney of radial width ``w`` along half the pitch circle less one port width (the land at
        each dead centre is as wide as a block port, so no bore connects both kidneys).

    Examples
    --------
    >>> round(float(kidney_area(0.01, 0.02, 0.8)) * 1e6, 2)  # mm^2: 8 mm x (62.83 - 8) mm
    438.65
    """
    w = port_ratio * d
    return w * (np.pi * R - w)


def slipper_radius(d: Any, angle: Any, balance: float, pocket_ratio: float) -> Any:
    """Outer radius of the slipper that carries the fraction ``balance`` of the piston force hydrostatically [m].

    Parameters
    ----------
    d : array_like
        Piston diameter [m].
    angle : array_like
        Swash angle [rad] (the largest: the piston force ``p A / cos a`` is largest there).
    balance : float
        Hydrostatic balance ratio ``F_h / F`` [-] (``[requirements] slipper_balance``).
    pocket_ratio : float
        ``r_i / r_o`` [-].

    Returns
    -------
    r_o : array_like
        ``d/2 sqrt(2 beta ln(1/kappa) / ((1 - kappa^2) cos a))`` [m], from :func:`pad_force` at the pocket
        pressure ``p`` set equal to ``beta p (pi d^2/4) / cos a``.

    Examples
    --------
    >>> r = slipper_radius(0.01, 0.0, 0.95, 0.6)
    >>> round(float(pad_force(1.0, r, 0.6 * r) / (np.pi * 0.01**2 / 4)), 6)  # the balance ratio back
    0.95
    """
    ns = math_for(d, angle)
    k = pocket_ratio
    return 0.5 * d * ns.sqrt(2.0 * balance * np.log(1.0 / k) / ((1.0 - k**2) * ns.cos(angle)))


def pad_force(p: Any, r_o: Any, r_i: Any) -> Any:
    """Load a circular hydrostatic pad carries at pocket pressure ``p``, ``pi p (r_o^2 - r_i^2) / (2 ln(r_o/r_i))``.

    Parameters
    ----------
    p : array_like
        Pocket pressure over the case [Pa].
    r_o, r_i : array_like
        Outer and pocket radius [m].

    Returns
    -------
    W : array_like
        [N]: the pocket at ``p`` plus the land, over which the pressure falls logarithmically in radial laminar
        flow (Rowe, Hydrostatic and Hybrid Bearing Design, 1983, circular pad).

    Examples
    --------
    >>> round(float(pad_force(1e6, 0.01, 0.01 * (1 - 1e-9))) / (np.pi * 1e6 * 0.01**2), 6)  # thin land: pi r^2 p
    1.0
    """
    ns = math_for(p, r_o, r_i)
    return np.pi * p * (r_o**2 - r_i**2) / (2.0 * ns.log(r_o / r_i))


def slipper_contact_pressure(p: Any, d: Any, angle: Any, balance: float, pocket_ratio: float) -> Any:
    """Mean contact pressure on the slipper land from the force the film does not carry [Pa].

    Parameters
    ----------
    p : array_like
        Bore pressure [Pa].
    d : array_like
        Piston diameter [m].
    angle : array_like
        Swash angle [rad].
    balance : float
        Hydrostatic balance ratio [-].
    pocket_ratio : float
        ``r_i / r_o`` [-].

    Returns
    -------
    p_c : array_like
        ``(1 - beta) F / (pi r_o^2 (1 - kappa^2))`` with ``F = p (pi d^2/4) / cos a`` [Pa] and ``r_o`` of
        :func:`slipper_radius`; it reduces to ``(1 - beta) p / (2 beta ln(1/kappa))``, a
        number fixed by the pressure and the slipper's proportions, not by its size.

    Examples
    --------
    >>> k = 0.6
    >>> round(float(slipper_contact_pressure(1e7, 0.01, 0.3, 0.95, k)) / 1e6, 4)  # MPa at 100 bar
    0.5152
    >>> round(0.05 * 1e7 / (2 * 0.95 * float(np.log(1 / k))) / 1e6, 4)  # the closed form
    0.5152
    """
    ns = math_for(p, d, angle)
    r_o = slipper_radius(d, angle, balance, pocket_ratio)
    force = p * np.pi * d**2 / 4.0 / ns.cos(angle)
    return (1.0 - balance) * force / (np.pi * r_o**2 * (1.0 - pocket_ratio**2))


def piston_leakage_coefficient(
    d: Any,
    R: Any,
    N: Any,
    viscosity: Any,
    piston_gap: Any,
    slipper_gap: Any,
    plate_gap: Any,
    c: PistonConstruction,
) -> Any:
    """Total leakage coefficient ``C_tp`` of velocity-control paper eq 18 from the laminar gaps [m^3/(s Pa)].

    Parameters
    ----------
    d : array_like
        Piston diameter [m].
    R : array_like
        Pitch radius [m].
    N : int or casadi.SX
        Piston count [-].
    viscosity : float
        Dynamic viscosity ``mu`` [Pa s].
    piston_gap : float
        Radial clearance of a piston in its bore [m].
    slipper_gap : float
        Slipper film on the swashplate [m].
    plate_gap : float
        Film between block and valve plate [m].
    c : PistonConstruction
        Guide length, kidney and land widths, slipper pocket ratio.

    Returns
    -------
    C_tp : array_like
        ``Q_lp / p_p`` [m^3/(s Pa)]:
        ``N/2 [pi d h_p^3 / (12 mu l_g) + pi h_s^3 / (6 mu ln(1/kappa))] + 2 (pi R - w) h_v^3 / (12 mu b)``.

    Notes
    -----
    velocity-control paper eq 18 gives the form ``Q_lp = C_tp p_p`` and no value; here ``C_tp`` is the sum of the
    laminar gap flows (plane Poiseuille flow, ``Q = b h^3 dp / (12 mu l)``, as
    :func:`vdesign.pumps.losses.gap_leakage`): on average ``N/2`` pistons face the pressure kidney, each leaking along
    its concentric annular gap of circumference ``pi d`` over the guide length ``l_g = guide_ratio d`` (an eccentric
    piston leaks up to 2.5 times more) and radially out of its slipper's land (radial Poiseuille flow across an annulus,
    ``pi h^3 / (6 mu ln(r_o/r_i))``); the valve plate leaks over its inner and outer sealing lands of width
    ``b = land_ratio d`` along the kidney arc ``pi R - w``. Valid for laminar gaps (gap Reynolds number
    well below 1000) and gaps small against the parts.

    Examples
    --------
    >>> c = PistonConstruction()
    >>> C = piston_leakage_coefficient(0.01, 0.02, 7, 0.04, 10e-6, 10e-6, 5e-6, c)
    >>> round(float(C) * 1e7 * 60e3, 3)  # L/min at 100 bar, ISO VG 46 at 40 degC
    0.07
    """
    mu = viscosity
    guide = c.guide_ratio * d
    bore = np.pi * d * piston_gap**3 / (12.0 * mu * guide)
    slipper = np.pi * slipper_gap**3 / (6.0 * mu * np.log(1.0 / c.pocket_ratio))
    w = c.port_ratio * d
    plate = 2.0 * (np.pi * R - w) * plate_gap**3 / (12.0 * mu * c.land_ratio * d)
    return 0.5 * N * (bore + slipper) + plate


def piston_drag_torque(
    d: Any,
    R: Any,
    N: Any,
    angle: Any,
    speed: Any,
    viscosity: Any,
    slipper_gap: Any,
    plate_gap: Any,
    c: PistonConstruction,
    balance: float,
) -> Any:
    """Viscous (Couette) drag torque of the slippers and the valve plate at shaft speed ``speed`` [N m].

    Parameters
    ----------
    d, R : array_like
        Piston diameter, pitch radius [m].
    N : int or casadi.SX
        Piston count [-].
    angle : array_like
        The swash angle the slippers are sized at [rad] (:func:`slipper_radius`).
    speed : array_like
        Shaft speed ``omega`` [rad/s].
    viscosity : float
        [Pa s].
    slipper_gap, plate_gap : float
        Films [m].
    c : PistonConstruction
        Proportions.
    balance : float
        Slipper balance ratio [-].

    Returns
    -------
    T : array_like
        ``mu omega R^2 (N A_s / h_s + A_v / h_v)`` [N m]: each slipper's land ``A_s = pi r_o^2 (1 - kappa^2)``
        slides at ``omega R``, as do the valve plate's two sealing rings ``A_v = 2 (2 pi R) b`` (Couette shear
        ``tau = mu v / h``, lever arm ``R``).

    Notes
    -----
    The pistons' drag in their bores, which vanishes at zero swash, and the mixed friction of every contact
    are added by :func:`piston_loss_torque` (the velocity-control paper models neither: its eq 14 is the swashplate's
    torque, not the shaft's); the churning of the case is left out.

    Examples
    --------
    >>> c = PistonConstruction()
    >>> T = piston_drag_torque(0.01, 0.02, 7, 0.3, 157.0, 0.04, 10e-6, 5e-6, c, 0.95)
    >>> bool(0.0 < float(T) < 1.0)
    True
    """
    return _slipper_drag(d, R, N, angle, speed, viscosity, slipper_gap, c, balance) + _plate_drag(
        d, R, speed, viscosity, plate_gap, c
    )


def _slipper_drag(d: Any, R: Any, N: Any, angle: Any, speed: Any, viscosity: Any, gap: Any,
                  c: PistonConstruction, balance: float) -> Any:  # fmt: skip
    """``mu omega R^2 N A_s / h_s`` [N m] (:func:`piston_drag_torque`)."""
    r_o = slipper_radius(d, angle, balance, c.pocket_ratio)
    return viscosity * speed * R**2 * N * np.pi * r_o**2 * (1.0 - c.pocket_ratio**2) / gap


def _plate_drag(d: Any, R: Any, speed: Any, viscosity: Any, gap: Any, c: PistonConstruction) -> Any:
    """``mu omega R^2 A_v / h_v`` [N m] (:func:`piston_drag_torque`)."""
    return viscosity * speed * R**2 * 2.0 * 2.0 * np.pi * R * c.land_ratio * d / gap


@dataclass(frozen=True)
class PistonLosses:
    """Running films, balance ratios and friction coefficients of a swashplate piston pump's loss model.

    Attributes
    ----------
    piston_clearance : float
        Radial clearance of a piston in its bore [m]; 10 um.
    slipper_clearance : float
        Slipper film on the swashplate [m]; 15 um.
    valve_plate_clearance : float
        Film between the cylinder block and the valve plate [m]; 10 um (swashplate units run films of 5-20 um,
        Ivantysyn and Ivantysynova, *Hydrostatic Pumps and Motors*, 2001, ch. 5).
    slipper_balance : float
        Share of the piston force the slipper film carries hydrostatically [-]; 0.95.
    valve_plate_balance : float
        Share of the block's clamping force the valve-plate film carries [-]; 0.93 (blocks are over-clamped
        by 5-10 % so the film cannot open, Ivantysyn and Ivantysynova, ch. 5).
    piston_friction, slipper_friction, valve_plate_friction : float
        Coulomb coefficients of the mixed-friction contacts [-]: piston in its bore, the unbalanced rest of the
        slipper and valve-plate forces; 0.1 each (lubricated bronze on steel, typical 0.05-0.16, e.g.
        Roymech friction tables; the vane pump's tip friction takes the same).
    seal_torque : float
        Shaft lip seal and bearings [N m]; 0.03, as :class:`vdesign.pumps.losses.LossParameters`.

    Examples
    --------
    >>> PistonLosses().slipper_clearance
    1.5e-05
    """

    piston_clearance: float = 10e-6
    slipper_clearance: float = 15e-6
    valve_plate_clearance: float = 10e-6
    slipper_balance: float = 0.95
    valve_plate_balance: float = 0.93
    piston_friction: float = 0.1
    slipper_friction: float = 0.1
    valve_plate_friction: float = 0.1
    seal_torque: float = 0.03


@dataclass(frozen=True)
class PistonLossTorque:
    """Shaft loss torque of a swashplate piston pump, by contact: ``drag + friction + friction_slope |dp|``.

    Attributes
    ----------
    bore_drag, slipper_drag, plate_drag : float
        Viscous (Couette) drag of the pistons in their bores, the slippers and the valve plate [N m].
    bore_slope, slipper_slope, plate_slope : float
        Mixed-friction torque per pascal of pressure difference [N m/Pa]: pistons on their bores under the
        side force, the slippers' and the valve plate's unbalanced force.
    seal : float
        Pressure-independent friction: shaft seal and bearings [N m].
    """

    bore_drag: Any
    slipper_drag: Any
    plate_drag: Any
    bore_slope: Any
    slipper_slope: Any
    plate_slope: Any
    seal: Any

    @property
    def drag(self) -> Any:
        """All viscous drag [N m]."""
        return self.bore_drag + self.slipper_drag + self.plate_drag

    @property
    def friction_slope(self) -> Any:
        """All pressure-proportional friction [N m/Pa]."""
        return self.bore_slope + self.slipper_slope + self.plate_slope

    @property
    def friction(self) -> Any:
        """Pressure-independent friction [N m]."""
        return self.seal

    def total(self, dp: Any) -> Any:
        """``drag + friction + friction_slope |dp|`` [N m] at the pressure difference ``dp`` [Pa]."""
        ns = math_for(dp)
        return self.drag + self.friction + self.friction_slope * ns.abs(dp)


def piston_loss_torque(
    d: Any,
    R: Any,
    N: Any,
    angle: Any,
    speed: Any,
    viscosity: Any,
    losses: PistonLosses,
    c: PistonConstruction,
) -> PistonLossTorque:
    """Shaft loss torque of the pistons, slippers and valve plate at swash angle ``angle`` [N m, N m/Pa].

    Parameters
    ----------
    d, R : array_like
        Piston diameter, pitch radius [m].
    N : int or casadi.SX
        Piston count [-].
    angle : array_like
        Swash angle [rad]; the pump's largest (the slippers are sized there) gives the upper bound the design
        and the plant use.
    speed : array_like
        Shaft speed ``omega`` [rad/s].
    viscosity : float
        [Pa s].
    losses : PistonLosses
        Films, balance ratios, friction coefficients, seal.
    c : PistonConstruction
        Proportions.

    Returns
    -------
    PistonLossTorque
        The terms by contact; ``total(dp)`` is the loss torque at ``dp``.

    Notes
    -----
    Each piston moves in its bore at ``v = omega R tan(a) sin(phi)`` (Ivantysyn and Ivantysynova, *Hydrostatic
    Pumps and Motors*, 2001, ch. 2; the stroke of velocity-control paper eq 15).

    - Bore drag: Couette shear ``mu v pi d l_g / h_p`` over the guide ``l_g``; averaged over a turn
      (``<v^2> = (omega R tan a)^2 / 2``) its power over ``omega`` is ``N mu pi d l_g omega R^2 tan^2(a) / (2 h_p)``.
    - Slipper and valve-plate drag: :func:`piston_drag_torque`.
    - Bore friction: the swashplate pushes each of the ``N/2`` pistons on the pressure side with the side force
      ``F_s = p A tan a``; the bore carries it on two contacts, at the mouth and at the inner end of the guide,
      whose sum is ``F_s (1 + 2 e / l_g)`` for a force applied at ``e`` beyond the mouth (a beam on two
      supports; Manring, *Hydraulic Control Systems*, 2005, ch. 4, the piston's free body), ``e`` the mean
      overhang ``s/2``. Coulomb friction ``mu_p`` on that at the mean ``|v|`` of ``2/pi omega R tan a`` gives
      ``N mu_p A R tan^2(a) (1 + s/l_g) / pi`` per pascal.
    - Slipper friction: the part ``1 - beta`` of the piston force ``p A / cos a`` the film does not carry slides
      at ``omega R`` on ``N/2`` slippers: ``N/2 mu_s (1 - beta) A R / cos a`` per pascal.
    - Valve-plate friction: the over-clamped part ``1 - beta_v`` of the block force ``N/2 p A`` at radius ``R``:
      ``N/2 mu_v (1 - beta_v) A R`` per pascal.

    The angle-dependent terms are taken at ``angle``; below it the bore terms fall as ``tan^2``, so the loss
    at the largest angle is an upper bound over the swing. Churning of the case is left out.

    Examples
    --------
    >>> t = piston_loss_torque(0.01, 0.02, 7, 0.0, 157.0, 0.04, PistonLosses(), PistonConstruction())
    >>> float(t.bore_drag), float(t.bore_slope)  # no stroke, no bore loss
    (0.0, 0.0)
    >>> round(float(t.slipper_slope) * 1e5, 6)  # N m per bar: 7/2 * 0.1 * 0.05 * pi/4 * 0.01^2 * 0.02 * 1e5
    0.002749
    """
    ns = math_for(d, R, angle, speed)
    area = np.pi * d**2 / 4.0
    tan_a = ns.tan(angle)
    guide = c.guide_ratio * d
    stroke = piston_stroke(R, angle)
    bore_drag = N * viscosity * np.pi * d * guide * speed * R**2 * tan_a**2 / (2.0 * losses.piston_clearance)
    slipper_drag = _slipper_drag(d, R, N, angle, speed, viscosity, losses.slipper_clearance, c,
                                 losses.slipper_balance)  # fmt: skip
    bore_slope = N * losses.piston_friction * area * R * tan_a**2 * (1.0 + stroke / guide) / np.pi
    slipper_slope = 0.5 * N * losses.slipper_friction * (1.0 - losses.slipper_balance) * area * R / ns.cos(angle)
    plate_slope = 0.5 * N * losses.valve_plate_friction * (1.0 - losses.valve_plate_balance) * area * R
    return PistonLossTorque(
        bore_drag=bore_drag,
        slipper_drag=slipper_drag,
        plate_drag=_plate_drag(d, R, speed, viscosity, losses.valve_plate_clearance, c),
        bore_slope=bore_slope,
        slipper_slope=slipper_slope,
        plate_slope=plate_slope,
        seal=losses.seal_torque,
    )


def piston_slider_mass(d: Any, R: Any, angle: Any, c: PistonConstruction, balance: float) -> Any:
    """Mass of one piston with its slipper [kg] (the parts :func:`piston_pump_body` counts per piston).

    Parameters
    ----------
    d, R : array_like
        Piston diameter, pitch radius [m].
    angle : array_like
        Largest swash angle [rad].
    c : PistonConstruction
        Proportions and density.
    balance : float
        Slipper balance ratio [-].

    Returns
    -------
    m : array_like
        ``rho (pi d^2/4 (l_g + s) fill + pi r_o^2 slipper_ratio d)`` [kg].

    Examples
    --------
    >>> round(float(piston_slider_mass(0.01, 0.02, 0.3, PistonConstruction(), 0.95)) * 1e3, 2)  # g
    12.35
    """
    area = np.pi * d**2 / 4.0
    guide = c.guide_ratio * d
    r_s = slipper_radius(d, angle, balance, c.pocket_ratio)
    piston = area * (guide + piston_stroke(R, angle)) * c.piston_fill
    return c.steel_density * (piston + np.pi * r_s**2 * c.slipper_ratio * d)


def slipper_sliding_speed(R: Any, angle: Any, speed: Any) -> Any:
    """Largest sliding speed of a slipper on the swashplate, ``omega R / cos a`` [m/s].

    Parameters
    ----------
    R : array_like
        Pitch radius [m].
    angle : array_like
        Swash angle [rad].
    speed : array_like
        Shaft speed [rad/s].

    Returns
    -------
    v : array_like
        [m/s]: the slipper runs on the ellipse of semi-axes ``R / cos a`` and ``R`` that the pitch circle traces
        on the inclined plate; its speed is largest, ``omega R / cos a``, across the tilt axis (Ivantysyn and
        Ivantysynova, *Hydrostatic Pumps and Motors*, 2001, ch. 2, slipper kinematics).

    Examples
    --------
    >>> round(float(slipper_sliding_speed(0.02, 0.0, 100.0)), 6)
    2.0
    """
    ns = math_for(R, angle, speed)
    return speed * R / ns.cos(angle)


def slipper_lift_off_force(d: Any, R: Any, angle: Any, speed: Any, c: PistonConstruction, balance: float) -> Any:
    """Largest force that pulls a slipper off the swashplate on the suction stroke [N].

    Parameters
    ----------
    d, R : array_like
        Piston diameter, pitch radius [m].
    angle : array_like
        Largest swash angle [rad].
    speed : array_like
        Shaft speed [rad/s].
    c : PistonConstruction
        Proportions and density.
    balance : float
        Slipper balance ratio [-].

    Returns
    -------
    F : array_like
        ``m omega^2 R tan a`` [N], ``m`` of :func:`piston_slider_mass`.

    Notes
    -----
    The piston's axial position ``R tan(a) cos(phi)`` gives it the acceleration ``omega^2 R tan(a) cos(phi)``
    (Ivantysyn and Ivantysynova, ch. 2); at the outer dead centre the swashplate must pull the piston back
    with ``m omega^2 R tan a``, the rotating group's centrifugal effect seen along the shaft. Only a hold-down
    force holds it there: the low-side pressure on the piston above the case and the retainer plate's. When
    the force exceeds them, the slipper lifts off, tilts and wears.

    Examples
    --------
    >>> c = PistonConstruction()
    >>> m = float(piston_slider_mass(0.01, 0.02, 0.3, c, 0.95))
    >>> bool(abs(float(slipper_lift_off_force(0.01, 0.02, 0.3, 100.0, c, 0.95)) - m * 1e4 * 0.02 * np.tan(0.3)) < 1e-12)
    True
    """
    ns = math_for(d, R, angle, speed)
    return piston_slider_mass(d, R, angle, c, balance) * speed**2 * R * ns.tan(angle)


def piston_side_pressure(p: Any, d: Any, R: Any, angle: Any, c: PistonConstruction) -> Any:
    """Bearing pressure of a piston on the mouth of its bore under the swashplate's side force [Pa].

    Parameters
    ----------
    p : array_like
        Bore pressure [Pa].
    d, R : array_like
        Piston diameter, pitch radius [m].
    angle : array_like
        Largest swash angle [rad].
    c : PistonConstruction
        Guide ratio.

    Returns
    -------
    p_b : array_like
        ``F_s (1 + e / l_g) / (d l_g)`` [Pa]: the side force ``F_s = p A tan a`` applied at ``e = s`` beyond the
        mouth at the outer dead centre, carried by the contact at the mouth (a beam on two supports, Manring,
        *Hydraulic Control Systems*, 2005, ch. 4) over the projected area ``d l_g`` of the guide (the mean
        pressure of a plain bushing, as bearing tables give it).

    Examples
    --------
    >>> c = PistonConstruction()
    >>> pb = piston_side_pressure(1e7, 0.01, 0.02, np.radians(45.0), c)  # tan a = 1, s = 40 mm, l_g = 15 mm
    >>> round(float(pb) / 1e6, 4), round(1e7 * np.pi * 0.01**2 / 4 * (1 + 40 / 15) / (0.01 * 0.015) / 1e6, 4)
    (19.1986, 19.1986)
    """
    ns = math_for(p, d, R, angle)
    guide = c.guide_ratio * d
    side = p * np.pi * d**2 / 4.0 * ns.tan(angle)
    return side * (1.0 + piston_stroke(R, angle) / guide) / (d * guide)


def speed_size(displacement: Any, speed: Any) -> Any:
    """The speed-size number ``omega V^(1/3)`` of a displacement machine [m/s].

    Parameters
    ----------
    displacement : array_like
        Displacement per revolution ``V`` [m^3].
    speed : array_like
        Shaft speed [rad/s].

    Returns
    -------
    c : array_like
        ``omega V^(1/3)`` [m/s], a peripheral speed of the rotating group: geometrically similar pumps run
        their parts (slippers, valve plate, block) at the same sliding speeds and their pistons at the same
        accelerations times size when this is equal, so a catalogue series' speed limits follow
        ``n_max V^(1/3) = const`` (Ivantysyn and Ivantysynova, ch. 1, similarity laws).

    Examples
    --------
    >>> round(float(speed_size(18e-6, 3300 * 2 * np.pi / 60)), 3)  # A10VSO 18 at its nominal speed
    9.057
    """
    return speed * displacement ** (1.0 / 3.0)


def piston_internal_volume(d: Any, R: Any, N: Any, angle: Any, c: PistonConstruction) -> Any:
    """Fluid volume of the pump shared by its two sides: bores at mid-stroke and both kidneys [m^3].

    Parameters
    ----------
    d, R : array_like
        Piston diameter, pitch radius [m].
    N : int or casadi.SX
        Piston count [-].
    angle : array_like
        Largest swash angle [rad].
    c : PistonConstruction
        Proportions.

    Returns
    -------
    V : array_like
        ``N pi d^2/4 (s/2 + dead_ratio d) + 2 A_k w`` [m^3] (each kidney as deep as it is wide); half of it is
        counted on each side of the circuit, as the vane pump's chambers are.

    Examples
    --------
    >>> round(float(piston_internal_volume(0.01, 0.02, 7, np.radians(17.0), PistonConstruction())) * 1e6, 3)
    11.755
    """
    area = np.pi * d**2 / 4.0
    s = piston_stroke(R, angle)
    w = c.port_ratio * d
    return N * area * (0.5 * s + c.dead_ratio * d) + 2.0 * kidney_area(d, R, c.port_ratio) * w


def kinematic_ripple(N: Any) -> Any:
    """Peak-to-peak kinematic flow ripple over the mean flow of ``N`` pistons on a swashplate [-].

    Parameters
    ----------
    N : int or casadi.SX
        Piston count [-], at least 3 (the formula is exact at integers; between them it is smooth).

    Returns
    -------
    delta : array_like
        ``pi/(2N) tan(pi/(4N))`` for odd ``N``, ``pi/N tan(pi/(2N))`` for even ``N``, combined with the parity
        ``(1 - cos(pi N)) / 2`` (1 at odd, 0 at even integers) so that ``N`` may be a symbol.

    Notes
    -----
    The delivered flow ``A omega R tan(a) sum max(sin(phi_j), 0)`` of :func:`vdesign.pumps.piston.piston_flow_ripple`
    (compressibility and port timing ignored): its ripple does not depend on the geometry or the swash angle,
    and an odd count ripples about a quarter as much as the next even one, which is why pumps have odd counts
    (the standard kinematic result for swashplate pumps; checked against the summed delivery in the tests).

    Examples
    --------
    >>> [round(float(kinematic_ripple(n)) * 100, 2) for n in (7, 8, 9)]  # percent
    [2.53, 7.81, 1.53]
    """
    ns = math_for(N)
    odd = 0.5 * (1.0 - ns.cos(np.pi * N))
    return odd * np.pi / (2.0 * N) * ns.tan(np.pi / (4.0 * N)) + (1.0 - odd) * np.pi / N * ns.tan(np.pi / (2.0 * N))


@dataclass(frozen=True)
class PistonBody:
    """Package envelope [m] and mass [kg] of a swashplate piston pump."""

    width: Any
    length: Any
    mass: Any


def piston_pump_body(
    d: Any,
    R: Any,
    N: Any,
    angle: Any,
    p: Any,
    shaft_radius: float,
    wall: Any,
    c: PistonConstruction,
    balance: float,
) -> PistonBody:
    """Solid model of the pump: cylinder block, pistons, slippers, plates, shaft and case, for mass and envelope.

    Parameters
    ----------
    d, R : array_like
        Piston diameter, pitch radius [m].
    N : int or casadi.SX
        Piston count [-].
    angle : array_like
        Largest swash angle [rad].
    p : array_like
        Largest pressure [Pa] (the port cover's thickness).
    shaft_radius : float
        [m].
    wall : array_like
        Block wall outside the bores [m] (:func:`block_wall`).
    c : PistonConstruction
        Proportions and materials.
    balance : float
        Slipper balance ratio [-].

    Returns
    -------
    PistonBody
        ``width`` (square section of the case) and ``length`` [m], ``mass`` [kg].

    Notes
    -----
    The mass rule, each part a solid of steel (``steel_density``) unless said:

    - block: a cylinder of radius ``R_b = R + d/2 + wall`` and length ``l_g + s + bottom_ratio d``, less the
      ``N`` bores over ``l_g + s`` and the shaft bore;
    - pistons: ``N`` of ``pi d^2/4 (l_g + s)`` at the solid fraction ``piston_fill``; slippers ``N`` discs of
      radius :func:`slipper_radius` and thickness ``slipper_ratio d``;
    - swashplate and valve plate: discs of radius ``R_b`` and thickness ``swashplate_ratio d``,
      ``valve_plate_ratio d``; the shaft ``pi r_s^2`` over the case length plus ``shaft_extension``;
    - case (aluminium, ``housing_density``): a tube of inner radius ``R_b + housing_gap`` and wall
      ``housing_wall`` over block and plates, a rear end wall ``housing_wall`` and a port cover of thickness
      ``R_c sqrt(3 p / (4 sigma))`` (clamped circular plate under uniform pressure, Roark 7th ed. Table 11.2,
      edge fixed: ``sigma = 3 p a^2 / (4 t^2)`` at the edge), so the mass grows with the pressure.

    The sum is multiplied by ``mass_factor``, the ratio of catalogue masses to this solid model's
    (:class:`PistonConstruction`), so that ``mass`` estimates a built pump. The swashplate actuator (the
    stator-model drive or a stepper) is not counted: it is the same for any pump of the box. The envelope is
    the case's square section ``(2 R_o)^2`` by its length plus the shaft stub.

    Examples
    --------
    >>> c = PistonConstruction()
    >>> body = piston_pump_body(0.010, 0.020, 7, np.radians(17.0), 100e5, 0.006, 0.002, c, 0.95)
    >>> round(float(body.mass), 3), round(float(body.width) * 1e3, 1)  # kg, mm
    (4.539, 72.0)
    """
    ns = math_for(d, R, N, angle, p)
    area = np.pi * d**2 / 4.0
    s = piston_stroke(R, angle)
    guide = c.guide_ratio * d
    r_b = R + 0.5 * d + wall
    block_length = guide + s + c.bottom_ratio * d
    rho = c.steel_density
    block = np.pi * r_b**2 * block_length - N * area * (guide + s) - np.pi * shaft_radius**2 * block_length
    pistons = N * area * (guide + s) * c.piston_fill
    r_s = slipper_radius(d, angle, balance, c.pocket_ratio)
    slippers = N * np.pi * r_s**2 * c.slipper_ratio * d
    plates = np.pi * r_b**2 * (c.swashplate_ratio + c.valve_plate_ratio) * d
    r_c = r_b + c.housing_gap
    r_out = r_c + c.housing_wall
    inner_length = block_length + (c.swashplate_ratio + c.valve_plate_ratio) * d
    cover = r_c * ns.sqrt(3.0 * p / (4.0 * c.cover_stress))
    case_length = inner_length + c.housing_wall + cover
    shaft = np.pi * shaft_radius**2 * (case_length + c.shaft_extension)
    case = np.pi * (r_out**2 - r_c**2) * inner_length + np.pi * r_out**2 * (c.housing_wall + cover)
    mass = c.mass_factor * (rho * (block + pistons + slippers + plates + shaft) + c.housing_density * case)
    return PistonBody(width=2.0 * r_out, length=case_length + c.shaft_extension, mass=mass)
