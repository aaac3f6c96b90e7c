"""Cylinder block, slippers and valve plate of a swashplate axial piston pump: geometry, leakage, drag, mass.

The sizing relations the optimizer needs beyond the flow model of :mod:`vdesign.pumps.piston` (ehss eqs 15-19):
the piston stroke and mean speed, the ligament between neighbouring bores on the pitch circle, the kidney
port area of the valve plate, the hydrostatically balanced slipper, the total leakage coefficient ``C_tp``
of ehss eq 18 built from the laminar gaps (pistons in their bores, slippers on the swashplate, the valve
plate's sealing lands), the viscous drag torque of the same gaps, and a solid model of the pump for its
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
        [m]; ``N A s`` is the displacement per revolution, ``2 pi`` times ehss eq 15.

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
    """Total leakage coefficient ``C_tp`` of ehss eq 18 from the laminar gaps [m^3/(s Pa)].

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
    ehss eq 18 gives the form ``Q_lp = C_tp p_p`` and no value; here ``C_tp`` is the sum of the laminar gap
    flows (plane Poiseuille flow, ``Q = b h^3 dp / (12 mu l)``, as :func:`vdesign.pumps.losses.gap_leakage`):
    on average ``N/2`` pistons face the pressure kidney, each leaking along its concentric annular gap of
    circumference ``pi d`` over the guide length ``l_g = guide_ratio d`` (an eccentric piston leaks up to
    2.5 times more) and radially out of its slipper's land (radial Poiseuille flow across an annulus,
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
    The pistons' drag in their bores, which vanishes at zero swash, and the churning of the case are left
    out; so is the mechanical friction the seed does not model (ehss eq 14 is the swashplate's, not the
    shaft's).

    Examples
    --------
    >>> c = PistonConstruction()
    >>> T = piston_drag_torque(0.01, 0.02, 7, 0.3, 157.0, 0.04, 10e-6, 5e-6, c, 0.95)
    >>> bool(0.0 < float(T) < 1.0)
    True
    """
    r_o = slipper_radius(d, angle, balance, c.pocket_ratio)
    slipper = np.pi * r_o**2 * (1.0 - c.pocket_ratio**2)
    plate = 2.0 * 2.0 * np.pi * R * c.land_ratio * d
    return viscosity * speed * R**2 * (N * slipper / slipper_gap + plate / plate_gap)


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

    The swashplate actuator (the stator-model drive or a stepper) is not counted: it is the same for any pump
    of the box. The envelope is the case's square section ``(2 R_o)^2`` by its length plus the shaft stub.

    Examples
    --------
    >>> c = PistonConstruction()
    >>> body = piston_pump_body(0.010, 0.020, 7, np.radians(17.0), 100e5, 0.006, 0.002, c, 0.95)
    >>> round(float(body.mass), 3), round(float(body.width) * 1e3, 1)  # kg, mm
    (1.081, 72.0)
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
    mass = rho * (block + pistons + slippers + plates + shaft) + c.housing_density * case
    return PistonBody(width=2.0 * r_out, length=case_length + c.shaft_extension, mass=mass)
