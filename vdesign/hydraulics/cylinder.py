"""Hydraulic cylinder: geometry, chamber volumes, pressure dynamics, end stops and cavitation bound.

Position ``x`` is measured from mid-stroke (the stroke ends are at ``+-stroke/2``), positive towards
chamber B, so chamber A grows with ``x``. ``volume_a0`` and ``volume_b0`` are the chamber volumes at
``x = 0`` (thesis eq 4-5: ``V_a = V_a0 + a x``, ``V_b = V_b0 - a x``; Table III: ``V_a0 = 2.7e-5``,
``V_b0 = 4.2e-5`` m^3, ``a = 283.5`` mm^2).

Examples
--------
>>> cyl = Cylinder.from_geometry(bore=0.019, stroke=0.1016, piston_area=283.5e-6,
...                              volume_a0=2.7e-5, volume_b0=4.2e-5)
>>> round(cyl.area_a * 1e6, 1), cyl.volume_a0
(283.5, 2.7e-05)
>>> round(float(hydraulic_natural_frequency(7e5, 283.5e-6, 10.0, 2.7e-5, 4.2e-5)), 2)
18.5

References
----------
Full records, with DOIs where they exist: ``docs/references.md``.

.. [1] T. B. Li, *Design and Control of a Variable Displacement Vane Pump for Valveless Hydraulic Actuation*, PhD
   dissertation, Vanderbilt University, 2008 ("the thesis"): chamber volumes and continuity (eqs 4-3, 4-5), the
   piston force (eq 4-1), the rig (Tables II, III).
.. [2] *The Velocity Control of the Electro-Hydraulic Servo System*, cited by title: chamber continuity and
   piston (eqs 29-31).
.. [3] H. E. Merritt, *Hydraulic Control Systems*, Wiley, 1967: cavitation (sec. 2.6), the hydraulic natural
   frequency (eq 6-45).
.. [4] K. H. Hunt and F. R. E. Crossley, "Coefficient of restitution interpreted as damping in vibroimpact", ASME
   Journal of Applied Mechanics 42(2), 440-445, 1975: the end-stop contact, linearised.
.. [5] ISO 2533, *Standard Atmosphere*: the ambient pressure on the rod side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from vdesign.hydraulics.smooth import ramp_c1, step_c1
from vdesign.symbolic import math_for

__all__ = [
    "Cylinder",
    "chamber_volumes",
    "pressure_rates",
    "cavitation_factor",
    "end_stop_force",
    "hydraulic_natural_frequency",
    "smooth_max0",
    "vapour_relaxation",
    "VAPOUR_RELAXATION_RATE",
]

#: Ambient pressure acting on the rod side of a single-rod cylinder [Pa] (standard atmosphere, ISO 2533).
AMBIENT_PRESSURE = 101325.0
#: Default dead volume as a fraction of the chamber's swept volume when none is given [-] (an assumption).
MIN_DEAD_FRACTION = 0.05
#: Distance from an end stop, in stop widths, beyond which the contact force is exactly zero [-].
STOP_CUTOFF_WIDTHS = 8.0


@dataclass(frozen=True)
class Cylinder:
    """A double- or single-rod cylinder with its end stops.

    Parameters
    ----------
    area_a, area_b : float
        Effective piston areas on the A (cap) and B (rod) side [m^2]; equal for a double rod.
    stroke : float
        Full stroke [m]; the piston moves in ``[-stroke/2, +stroke/2]``.
    volume_a0, volume_b0 : float
        Chamber volumes at mid-stroke ``x = 0``, including dead (hose, port) volume [m^3].
    stop_stiffness : float
        End-stop contact stiffness [N/m].
    stop_damping : float
        End-stop contact damping [N s/m].
    stop_width : float
        Smoothing length of the end-stop contact [m].
    """

    area_a: float
    area_b: float
    stroke: float
    volume_a0: float
    volume_b0: float
    stop_stiffness: float = 1.0e7
    stop_damping: float = 1.0e4
    stop_width: float = 1.0e-5

    def __post_init__(self) -> None:
        for name in ("area_a", "area_b", "stroke", "volume_a0", "volume_b0", "stop_stiffness", "stop_width"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"cylinder {name} must be positive, got {getattr(self, name)!r}")
        if self.volume_a0 - self.area_a * self.stroke / 2 <= 0.0:
            raise ValueError("cylinder volume_a0 is smaller than the half-stroke swept volume of chamber A")
        if self.volume_b0 - self.area_b * self.stroke / 2 <= 0.0:
            raise ValueError("cylinder volume_b0 is smaller than the half-stroke swept volume of chamber B")

    @classmethod
    def from_geometry(
        cls,
        bore: float,
        stroke: float,
        rod: float = 0.0,
        double_rod: bool = True,
        piston_area: float | None = None,
        dead_volume_a: float = 0.0,
        dead_volume_b: float = 0.0,
        volume_a0: float | None = None,
        volume_b0: float | None = None,
    ) -> Cylinder:
        """A cylinder from its bore, rod and stroke.

        Parameters
        ----------
        bore, rod, stroke : float
            [m]. ``rod`` is the rod diameter (both sides when ``double_rod``).
        double_rod : bool
            Rod on both sides (equal areas) or on side B only.
        piston_area : float, optional
            Override of the A-side area [m^2] (thesis Table III gives 283.5 mm^2); for a double rod the B side
            equals it, for a single rod the B side is it minus the rod area.
        dead_volume_a, dead_volume_b : float
            Hose and port volumes [m^3], used for the default start volumes. Zero is replaced by
            ``MIN_DEAD_FRACTION`` (5 %) of the chamber's full swept volume: a real cylinder always has port
            volume, and none would make the chamber infinitely stiff at the end stop.
        volume_a0, volume_b0 : float, optional
            Chamber volumes at mid-stroke [m^3]; default ``dead + area * stroke / 2``.
        """
        rod_area = math.pi / 4.0 * rod**2
        area_a = piston_area if piston_area is not None else math.pi / 4.0 * bore**2 - (rod_area if double_rod else 0)
        area_b = area_a if double_rod else area_a - rod_area
        if not area_b > 0.0:
            raise ValueError("cylinder rod is not smaller than the bore")
        dead_a = dead_volume_a if dead_volume_a > 0.0 else MIN_DEAD_FRACTION * area_a * stroke
        dead_b = dead_volume_b if dead_volume_b > 0.0 else MIN_DEAD_FRACTION * area_b * stroke
        va0 = volume_a0 if volume_a0 is not None else dead_a + area_a * stroke / 2.0
        vb0 = volume_b0 if volume_b0 is not None else dead_b + area_b * stroke / 2.0
        return cls(area_a=area_a, area_b=area_b, stroke=stroke, volume_a0=va0, volume_b0=vb0)


def chamber_volumes(cyl: Cylinder, x: Any) -> tuple[Any, Any]:
    """Chamber volumes ``(V_a, V_b)`` at position ``x`` [m^3] (thesis eq 4-5: ``V_a0 + a x``, ``V_b0 - a x``).

    >>> cyl = Cylinder(283.5e-6, 283.5e-6, 0.1, 2.7e-5, 4.2e-5)
    >>> [round(v * 1e6, 4) for v in chamber_volumes(cyl, 0.01)]
    [29.835, 39.165]
    """
    return cyl.volume_a0 + cyl.area_a * x, cyl.volume_b0 - cyl.area_b * x


def cavitation_factor(p: Any, vapour_pressure: float, width: float, bulk_modulus: Any) -> Any:
    """Smooth factor on the bulk modulus that keeps the pressure above the vapour pressure [-].

    Parameters
    ----------
    p : float
        Absolute pressure [Pa].
    vapour_pressure : float
        Absolute pressure at which the liquid cavitates (gas release for oils) [Pa].
    width : float
        Pressure band over which the fluid softens [Pa].
    bulk_modulus : float
        Effective bulk modulus of the liquid at working pressure [Pa] (sets the floor).

    Notes
    -----
    ``g = g_0 + (1 - g_0) tanh(r(p - p_v)/w)`` with ``r`` the C¹ ramp of
    :func:`vdesign.hydraulics.smooth.ramp_c1` (knee ``w``): 1 at working pressures, never negative, so
    ``dp/dt = g B/V (Q - dV/dt)`` never has a negative bulk modulus (``tanh((p - p_v)/w)`` alone went negative
    below ``p_v``). At and below ``p_v`` the chamber holds liquid with vapour and released gas; the gas sets its
    stiffness, and an isothermal gas has ``B = -V dp/dV = p`` (Boyle's law). The floor is the stiffness of that gas
    at the top of the band, ``g_0 = min((p_v + w)/B, 1)`` (never 0, also for ``p_v = 0``), so the chamber's
    capacitance ``V/(g B)`` stays finite and an expanding chamber's pressure falls towards ``p_v`` at a finite
    rate. Near ``p_v`` the liquid part ``~ (p - p_v)^2/(2 w^2)`` adds to it. Below ``p_v`` the floor lets the
    pressure fall on at ``(p_v + w) r`` (``r`` the chamber's volumetric rate ``|Q - dV/dt|/V``) until
    :func:`vapour_relaxation` balances it, ``d = sqrt(2 w (p_v + w) r / k)`` under ``p_v`` (0.3 kPa for the
    thesis rig's water pulled at full offset: ``tests/test_cylinder.py``). A smooth stand-in for the standard
    cavitation model (Merritt 1967, sec. 2.6), valid for the quasi-static vapour/gas-release behaviour, not
    bubble collapse.

    >>> round(float(cavitation_factor(101325.0, 2339.0, 5e3, 7e5)), 6)
    1.0
    >>> g0 = (2339.0 + 5e3) / 7e5  # a gas at the band's top pressure, over the liquid's bulk modulus
    >>> [round(float(cavitation_factor(p, 2339.0, 5e3, 7e5)) / g0, 12) for p in (2339.0, 0.0)]
    [1.0, 1.0]
    """
    ns = math_for(p, bulk_modulus)
    floor = ns.minimum((vapour_pressure + width) / bulk_modulus, 1.0)
    return floor + (1.0 - floor) * ns.tanh(ramp_c1(p - vapour_pressure, width) / width)


#: Rate at which a pressure below the vapour pressure relaxes back to it [1/s] (1/ms: faster than any hydraulic
#: mode a loop controls, slow enough for explicit integration at the sub-steps of vdesign.simulation).
VAPOUR_RELAXATION_RATE = 1.0e3


def vapour_relaxation(p: Any, vapour_pressure: float, width: float, rate: float = VAPOUR_RELAXATION_RATE) -> Any:
    """Pressure rate that returns a pressure below ``p_v`` to it [Pa/s]: ``rate r(p_v - p)``, 0 above ``p_v``.

    Parameters
    ----------
    p : array_like
        Absolute pressure [Pa].
    vapour_pressure : float
        [Pa].
    width : float
        Knee of the C¹ ramp :func:`vdesign.hydraulics.smooth.ramp_c1` [Pa].
    rate : float
        [1/s].

    Notes
    -----
    With :func:`cavitation_factor` zero below ``p_v`` a state an integrator step carried below it would stay
    there; liquid below its vapour pressure flashes and the pressure returns to ``p_v``, which this first-order
    relaxation stands for. It moves no fluid, so it adds no power term (the energy balance is unchanged); the
    fluid it stands in for (the void an overshooting step skipped) is not tracked, so a run that cavitates
    deeply and long can drift up in mean pressure: diagnose such a run (:mod:`vdesign.cavitation`) rather than
    trust its numbers.

    >>> float(vapour_relaxation(5e5, 2339.0, 5e3)), float(vapour_relaxation(2339.0 - 1e4, 2339.0, 5e3)) > 0
    (0.0, True)
    """
    return rate * ramp_c1(vapour_pressure - p, width)


def pressure_rates(
    bulk_modulus: float | tuple[Any, Any],
    volume_a: Any,
    volume_b: Any,
    flow_a: Any,
    flow_b: Any,
    area_a: float,
    area_b: float,
    velocity: Any,
) -> tuple[Any, Any]:
    """Chamber pressure rates from continuity [Pa/s] (thesis eq 4-3; velocity-control paper eqs 29-30).

    Parameters
    ----------
    bulk_modulus : float or tuple
        Effective bulk modulus ``B`` [Pa], or a pair ``(B_a, B_b)`` of floats or expressions, one per chamber
        (each may already carry the cavitation factor).
    volume_a, volume_b : float
        Chamber volumes [m^3].
    flow_a, flow_b : float
        Flows *into* chambers A and B [m^3/s].
    area_a, area_b : float
        Piston areas [m^2].
    velocity : float
        Piston velocity [m/s], positive growing chamber A.

    Notes
    -----
    ``dPa/dt = B/Va (Qa - a_a dx/dt)``, ``dPb/dt = B/Vb (Qb + a_b dx/dt)``. Energy-consistent: the hydraulic
    power ``Pa Qa + Pb Qb`` equals ``sum P V/B dP/dt`` (compression) plus ``(Pa a_a - Pb a_b) dx/dt``
    (mechanical), which ``tests/test_cylinder.py`` checks.

    >>> pressure_rates(7e5, 2.7e-5, 4.2e-5, 1e-6, -1e-6, 283.5e-6, 283.5e-6, 0.0)[0] > 0
    True
    """
    if isinstance(bulk_modulus, tuple):
        ba, bb = bulk_modulus
    else:
        ba = bb = bulk_modulus
    return ba / volume_a * (flow_a - area_a * velocity), bb / volume_b * (flow_b + area_b * velocity)


def smooth_max0(d: Any, width: float) -> Any:
    """Smooth ``max(d, 0)`` = ``(d + sqrt(d^2 + w^2))/2`` [same unit as ``d``]: ``w/2`` at 0, 0 at ``-inf``.

    >>> round(float(smooth_max0(1.0, 1e-6)), 6), round(float(smooth_max0(-1.0, 1e-6)), 6)
    (1.0, 0.0)
    """
    ns = math_for(d)
    return 0.5 * (d + ns.sqrt(d * d + width * width))


def end_stop_force(cyl: Cylinder, x: Any, v: Any) -> tuple[Any, Any, Any]:
    """Smooth end-stop force on the piston and its two powers.

    Parameters
    ----------
    cyl : Cylinder
        Geometry and stop properties.
    x, v : float
        Position [m] and velocity [m/s].

    Returns
    -------
    force : float
        Force on the piston, positive in +x [N].
    spring_power : float
        Rate of energy stored in the contact springs, ``-F_spring v`` [W].
    damping_power : float
        Dissipation in the contact damper ``c s v^2`` >= 0 [W].

    Notes
    -----
    Penetration ``d = smoothmax(x - x_end, 0)`` at each end, force ``-k d - c s v`` with the contact weight
    ``s = (1 + tanh(d_raw / w))/2``: a stiff spring-damper (Hunt-Crossley-like, linearised) that is smooth for
    CVODES. Both are multiplied by the C¹ switch ``step_c1((d_raw + 8 w)/(4 w))``
    (:func:`vdesign.hydraulics.smooth.step_c1`), which is 0 more than ``STOP_CUTOFF_WIDTHS`` = 8 widths from the
    stop and 1 from 4 widths on: without it the smooth max leaves a tail ``k w^2/(4|d|)`` that pushed on the
    piston anywhere in the stroke (5 mN at mid-stroke of the thesis cylinder). The spring force stays a function
    of ``x`` alone, so its energy is still a potential (``end_stop_spring``).

    >>> f, _, _ = end_stop_force(Cylinder(2e-4, 2e-4, 0.1, 3e-5, 3e-5), 0.0, 0.0)
    >>> float(f)
    0.0
    """
    ns = math_for(x, v)
    half = cyl.stroke / 2.0
    w = cyl.stop_width
    d_hi = x - half
    d_lo = -half - x
    on_hi = step_c1((d_hi + STOP_CUTOFF_WIDTHS * w) / (0.5 * STOP_CUTOFF_WIDTHS * w))
    on_lo = step_c1((d_lo + STOP_CUTOFF_WIDTHS * w) / (0.5 * STOP_CUTOFF_WIDTHS * w))
    pen_hi = on_hi * smooth_max0(d_hi, w)
    pen_lo = on_lo * smooth_max0(d_lo, w)
    s_hi = on_hi * 0.5 * (1.0 + ns.tanh(d_hi / w))
    s_lo = on_lo * 0.5 * (1.0 + ns.tanh(d_lo / w))
    k, c = cyl.stop_stiffness, cyl.stop_damping
    force = -k * pen_hi + k * pen_lo - c * (s_hi + s_lo) * v
    # power into the contact springs = -(spring force) * v; their energy is k * integral(pen dx)
    spring_power = k * pen_hi * v - k * pen_lo * v
    damping_power = c * (s_hi + s_lo) * v * v
    return force, spring_power, damping_power


def piston_force(cyl: Cylinder, pa: Any, pb: Any) -> Any:
    """Net hydraulic force on the piston rod from absolute chamber pressures [N].

    Parameters
    ----------
    cyl : Cylinder
        Areas ``a_a``, ``a_b`` [m^2].
    pa, pb : array_like
        Absolute pressures in chambers A and B [Pa].

    Returns
    -------
    array_like
        ``p_a a_a - p_b a_b - p_atm (a_a - a_b)`` [N]: the left side of thesis eq 4-1 and velocity-control paper eq 31;
        the ambient term is the atmosphere on the rod side of a single-rod cylinder (zero for a double rod).

    Examples
    --------
    >>> cyl = Cylinder(area_a=283.5e-6, area_b=283.5e-6, stroke=0.1, volume_a0=3e-5, volume_b0=3e-5)
    >>> round(float(piston_force(cyl, 6e5, 5e5)), 2)  # 1 bar across 283.5 mm^2
    28.35
    """
    return pa * cyl.area_a - pb * cyl.area_b - AMBIENT_PRESSURE * (cyl.area_a - cyl.area_b)


def hydraulic_natural_frequency(bulk_modulus: Any, area: Any, mass: Any, volume_a: Any, volume_b: Any) -> Any:
    """Hydraulic natural frequency ``w_h = sqrt(B a^2/m (1/Va + 1/Vb))`` [rad/s] (Merritt 1967, eq 6-45).

    Parameters
    ----------
    bulk_modulus : array_like
        Effective bulk modulus [Pa].
    area : array_like
        Piston area [m^2].
    mass : array_like
        Moving mass [kg].
    volume_a, volume_b : array_like
        Chamber volumes [m^3].

    Returns
    -------
    array_like
        [rad/s]; numbers, or a CasADi expression for the design optimizer (one copy of the formula).

    Notes
    -----
    Thesis values (Tables II, III, 10 kg): 18.5 rad/s (2.9 Hz), which is why the sliding surface uses
    ``lambda = 19.5`` rad/s and why tracking above 2 Hz is hard on that rig.

    Examples
    --------
    >>> round(float(hydraulic_natural_frequency(7e5, 283.5e-6, 10.0, 2.7e-5, 4.2e-5)), 2)  # thesis Tables II, III
    18.5
    """
    ns = math_for(bulk_modulus, area, mass, volume_a, volume_b)
    return ns.sqrt(bulk_modulus * area**2 / mass * (1.0 / volume_a + 1.0 / volume_b))
