"""Variable-displacement vane pump: geometry, displacement, flow ripple, forces, package and mass.

The rotor (centre O, radius ``r``) is fixed; the circular stator bore (radius ``R``) slides vertically so
that its centre O' sits a signed distance ``x`` from O (thesis Fig 2-11 and 2-12). ``x > 0`` puts the rotor
centre above the stator centre: the gap is smallest at the top, where the rotor angle ``theta`` (measured
clockwise from upright) is zero. Vane ``k`` sits at ``theta``; the chamber it leads spans
``[theta - 2 pi / N, theta]`` and is centred at ``theta - pi / N``. With the rotor turning clockwise,
chambers grow on the right half (suction for ``x > 0``) and shrink on the left half (discharge).

All functions take plain SI numbers, numpy arrays or CasADi symbols (through
:func:`vdesign.symbolic.math_for`); the vane count ``N`` is always a Python ``int``.

References
----------
Full records, with DOIs where they exist: ``docs/references.md``.

.. [1] T. B. Li, *Design and Control of a Variable Displacement Vane Pump for Valveless Hydraulic Actuation*, PhD
   dissertation, Vanderbilt University, 2008 ("the thesis"): geometry and displacement (eq 2-7, Figs 2-11 and 2-12),
   the prototype pump (Table I), the pump constant (Table II).
.. [2] W. C. Young and R. G. Budynas, *Roark's Formulas for Stress and Strain*, 7th ed., McGraw-Hill, 2002: vane
   bending (Table 8.1), ring hoop stress (Table 13.1).
.. [3] R. G. Budynas and J. K. Nisbett, *Shigley's Mechanical Engineering Design*, McGraw-Hill: shaft torsion (eq
   3-37), AISI 1045 steel (Table A-20).
.. [4] ASME B17c-1927, *Code for Design of Transmission Shafting*: the allowable shear stress of a keyed shaft.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign import glossary
from vdesign.errors import VdesignError
from vdesign.pumps.losses import (
    Clearances,
    DragBreakdown,
    LeakageBreakdown,
    LossParameters,
    ideal_torque,
    leakage_paths,
    mechanical_efficiency,
    vane_tip_friction_torque,
    viscous_drag,
    volumetric_efficiency,
)
from vdesign.symbolic import math_for

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "GeometryError",
    "VaneGeometry",
    "VanePump",
    "Construction",
    "RippleResult",
    "PumpSummary",
    "Envelope",
    "stator_distance",
    "stator_distance_rate",
    "chamber_area_gross",
    "vane_area",
    "chamber_area",
    "chamber_area_rate",
    "displacement",
    "displacement_slope",
    "pump_constant",
    "flow",
    "flow_ripple",
    "ripple_frequency",
    "vane_extension",
    "vane_stroke",
    "tip_speed",
    "stator_pressure_force",
    "stator_actuator_force",
    "package_envelope",
    "pump_mass",
    "SHAFT_SHEAR_ALLOWABLE",
    "shaft_radius_for_torque",
]

TWO_PI = 2.0 * np.pi


class GeometryError(VdesignError):
    """A pump geometry that cannot be built; the message names the cause in one line."""


# ----------------------------------------------------------------------------------------------------
# Kinematics of the eccentric bore
# ----------------------------------------------------------------------------------------------------


def stator_distance(theta: Any, R: Any, x: Any) -> Any:
    """Distance from the rotor centre to the stator bore along the vane at angle ``theta``.

    Parameters
    ----------
    theta : array_like
        Rotor angle from upright, clockwise [rad].
    R : float
        Stator bore radius [m].
    x : array_like
        Signed offset, rotor centre above stator centre when positive [m].

    Returns
    -------
    r_s : array_like
        Distance from O to the stator surface [m].

    Notes
    -----
    ``r_s(theta) = sqrt(R^2 - x^2 sin^2 theta) - x cos theta``: the positive root of the law of cosines
    in triangle O O' P. It is equivalent to thesis eq 2-2 (``x >= 0``) and eq 2-4 (``x < 0``), written as
    one expression for both signs of ``x``. Valid for ``|x| < R``.

    Examples
    --------
    >>> round(float(stator_distance(0.0, 0.017, 0.0007)), 6)  # smallest gap at the top for x > 0
    0.0163
    >>> round(float(stator_distance(np.pi, 0.017, 0.0007)), 6)
    0.0177
    """
    ns = math_for(theta, R, x)
    s = ns.sin(theta)
    return ns.sqrt(R**2 - x**2 * s**2) - x * ns.cos(theta)


def stator_distance_rate(theta: Any, R: Any, x: Any) -> Any:
    """Derivative ``d r_s / d theta`` of :func:`stator_distance`.

    Parameters
    ----------
    theta : array_like
        Rotor angle from upright, clockwise [rad].
    R : float
        Stator bore radius [m].
    x : array_like
        Signed stator offset [m].

    Returns
    -------
    drs_dtheta : array_like
        Radial vane velocity per unit rotor angle [m/rad].

    Notes
    -----
    ``r_s' = x sin theta - x^2 sin theta cos theta / sqrt(R^2 - x^2 sin^2 theta)``, the derivative of the
    closed form of thesis eq 2-2/2-4. Valid for ``|x| < R``.

    Examples
    --------
    >>> float(stator_distance_rate(0.0, 0.017, 0.0007))
    0.0
    """
    ns = math_for(theta, R, x)
    s = ns.sin(theta)
    c = ns.cos(theta)
    return x * s - x**2 * s * c / ns.sqrt(R**2 - x**2 * s**2)


def _sector_integral(phi: Any, R: Any, x: Any) -> Any:
    """Antiderivative ``F(phi)`` of ``r_s^2(phi) / 2`` (see :func:`chamber_area_gross`)."""
    ns = math_for(phi, R, x)
    s = ns.sin(phi)
    return 0.5 * (
        R**2 * phi + 0.5 * x**2 * ns.sin(2.0 * phi) - x * s * ns.sqrt(R**2 - x**2 * s**2) - R**2 * ns.arcsin(x * s / R)
    )


def chamber_area_gross(theta: Any, R: Any, r: Any, x: Any, N: int) -> Any:
    """Cross-section between the vanes at ``theta - 2 pi/N`` and ``theta``, vanes taken as thin.

    Parameters
    ----------
    theta : array_like
        Angle of the chamber's leading vane [rad].
    R : float
        Stator bore radius [m].
    r : float
        Rotor radius [m].
    x : array_like
        Signed stator offset [m].
    N : int
        Vane count [-].

    Returns
    -------
    area : array_like
        Gross chamber cross-section [m^2].

    Notes
    -----
    Thesis eq 2-3 (``x >= 0``) and 2-4 (``x < 0``), ``Area = int r_s^2/2 dtheta - pi r^2 / N``, in closed
    form: ``Area = F(theta) - F(theta - 2pi/N) - pi r^2 / N`` with

    ``F(phi) = 1/2 [R^2 phi + (x^2/2) sin 2phi - x sin phi sqrt(R^2 - x^2 sin^2 phi)
    - R^2 arcsin(x sin phi / R)]``,

    whose derivative is ``r_s^2 / 2``. Unlike the thesis's ``A*``, ``B*`` this does not divide by ``x`` and
    holds for both signs of ``x``. Valid for ``|x| <= R - r`` (rotor inside the bore).

    Examples
    --------
    >>> a = chamber_area_gross(np.pi / 2, 0.017, 0.016, 0.0, 4)  # concentric: a quarter annulus
    >>> round(float(a) * 1e6, 4)
    25.9181
    """
    pitch = TWO_PI / N
    return _sector_integral(theta, R, x) - _sector_integral(theta - pitch, R, x) - np.pi * r**2 / N


def vane_area(theta: Any, R: Any, r: Any, W: Any, x: Any, N: int) -> Any:
    """Cross-section of the two half-vanes that bound a chamber.

    Parameters
    ----------
    theta : array_like
        Angle of the chamber's leading vane [rad].
    R : float
        Stator bore radius [m].
    r : float
        Rotor radius [m].
    W : float
        Vane width (thickness) [m].
    x : array_like
        Signed stator offset [m].
    N : int
        Vane count [-].

    Returns
    -------
    area : array_like
        Vane cross-section inside the chamber [m^2].

    Notes
    -----
    Thesis eqs 2-5 and 2-6 with their typo fixed (its second term lacks ``- r``):
    ``(r_s(theta) - r) W/2 + (r_s(theta - 2pi/N) - r) W/2``. The vanes are radial rectangles of width
    ``W`` extended to the bore; tip rounding is ignored.

    Examples
    --------
    >>> round(float(vane_area(0.0, 0.017, 0.016, 0.0033, 0.0, 4)) * 1e6, 4)  # 2 halves of 1 mm x 3.3 mm
    3.3
    """
    pitch = TWO_PI / N
    return 0.5 * W * (stator_distance(theta, R, x) - r + stator_distance(theta - pitch, R, x) - r)


def chamber_area(theta: Any, R: Any, r: Any, W: Any, x: Any, N: int) -> Any:
    """Net chamber cross-section: gross area (eq 2-3/2-4) minus the vanes (eq 2-6) [m^2].

    Parameters
    ----------
    theta : array_like
        Angle of the chamber's leading vane [rad].
    R : float
        Stator bore radius [m].
    r : float
        Rotor radius [m].
    W : float
        Vane width [m].
    x : array_like
        Signed stator offset [m].
    N : int
        Vane count [-].

    Returns
    -------
    area : array_like
        Net chamber cross-section [m^2].

    Notes
    -----
    ``A_net = Area(theta) - Area_vane(theta)``, thesis eqs 2-3..2-6.

    Examples
    --------
    >>> round(float(chamber_area(np.pi / 2, 0.017, 0.016, 0.0033, 0.0, 4)) * 1e6, 4)
    22.6181
    """
    return chamber_area_gross(theta, R, r, x, N) - vane_area(theta, R, r, W, x, N)


def chamber_area_rate(theta: Any, R: Any, W: Any, x: Any, N: int) -> Any:
    """Rate of change of the net chamber area with rotor angle, ``dA_net/dtheta`` [m^2/rad].

    Parameters
    ----------
    theta : array_like
        Angle of the chamber's leading vane [rad].
    R : float
        Stator bore radius [m].
    W : float
        Vane width [m].
    x : array_like
        Signed stator offset [m].
    N : int
        Vane count [-].

    Returns
    -------
    dA_dtheta : array_like
        Net area change per radian of rotor turn [m^2/rad].

    Notes
    -----
    Derivative of thesis eqs 2-3..2-6:
    ``dA/dtheta = (r_s^2(theta) - r_s^2(theta - 2pi/N))/2 - (W/2)(r_s'(theta) + r_s'(theta - 2pi/N))``.

    Examples
    --------
    >>> abs(float(chamber_area_rate(np.pi + np.pi / 4, 0.017, 0.0033, 0.0007, 4))) < 1e-15  # largest
    True
    """
    lag = theta - TWO_PI / N
    rs1 = stator_distance(theta, R, x)
    rs0 = stator_distance(lag, R, x)
    return 0.5 * (rs1**2 - rs0**2) - 0.5 * W * (stator_distance_rate(theta, R, x) + stator_distance_rate(lag, R, x))


# ----------------------------------------------------------------------------------------------------
# Displacement and flow
# ----------------------------------------------------------------------------------------------------


def displacement(x: Any, R: Any, r: Any, W: Any, L: Any, N: int) -> Any:
    """Geometric displacement per shaft revolution, signed and odd in the offset.

    Parameters
    ----------
    x : array_like
        Signed stator offset [m].
    R : float
        Stator bore radius [m].
    r : float
        Rotor radius [m].
    W : float
        Vane width [m].
    L : float
        Rotor (stator) depth [m].
    N : int
        Vane count, ``N >= 2`` [-].

    Returns
    -------
    D : array_like
        Displacement [m^3/rev]; positive when the left port delivers (``x > 0``).

    Notes
    -----
    Thesis eq 2-7 generalised to any ``N`` with ports timed to the chamber pitch:
    ``D(x) = N L [A_net(pi + pi/N) - A_net(pi/N)]``, the net area of the chamber centred at the bottom
    (largest for ``x > 0``) minus that centred at the top. For ``N = 4`` these are the thesis's 225 deg
    and 45 deg. Thin vanes and many vanes give ``4 pi R x L``. Valid for ``|x| <= R - r``.

    Examples
    --------
    >>> D = displacement(0.0007, 0.017, 0.016, 0.0033, 0.016, 4)  # thesis Table I prototype
    >>> round(float(D) * 1e6, 3)  # cm^3/rev
    1.945
    """
    return N * L * (chamber_area(np.pi + np.pi / N, R, r, W, x, N) - chamber_area(np.pi / N, R, r, W, x, N))


def displacement_slope(R: Any, W: Any, L: Any, N: int) -> Any:
    """Slope ``dD/dx`` of :func:`displacement` at zero offset [m^3/rev per m = m^2/rev].

    Parameters
    ----------
    R : float
        Stator bore radius [m].
    W : float
        Vane width [m].
    L : float
        Rotor depth [m].
    N : int
        Vane count [-].

    Returns
    -------
    dD_dx : float
        Displacement per unit offset [m^2/rev].

    Notes
    -----
    Analytic derivative of thesis eq 2-7 (generalised, see :func:`displacement`) at ``x = 0``, using
    ``d r_s/dx = -cos theta`` and ``dF/dx = -R sin phi``:
    ``dD/dx = N L [4 R sin(pi/N) - 2 W cos(pi/N)]``. ``D`` is odd in ``x``, so the next term is cubic:
    for Table I the secant slope at 0.7 mm differs from this by under 0.1 %.

    Examples
    --------
    >>> round(float(displacement_slope(0.017, 0.0033, 0.016, 4)) * 1e3, 4)
    2.7786
    """
    ns = math_for(R, W, L)
    return N * L * (4.0 * R * ns.sin(np.pi / N) - 2.0 * W * ns.cos(np.pi / N))


def pump_constant(R: Any, W: Any, L: Any, N: int, speed: Any) -> Any:
    """Pump constant ``k_p = dQ/dx`` at zero offset [m^3/s per m = m^2/s].

    Parameters
    ----------
    R : float
        Stator bore radius [m].
    W : float
        Vane width [m].
    L : float
        Rotor depth [m].
    N : int
        Vane count [-].
    speed : float
        Shaft speed [rad/s].

    Returns
    -------
    k_p : float
        Flow per unit stator offset [m^2/s].

    Notes
    -----
    ``k_p = (dD/dx) speed / (2 pi)`` (:func:`displacement_slope`), the gain of thesis eq 3-1 and 4-4. The
    thesis identified 0.085 m^2/s on its rig (Table II); this geometry gives 0.081 m^2/s for Table I
    with N = 4, and ``4 pi R L speed/(2 pi) = 0.0997 m^2/s`` in the thin-vane, many-vane limit.

    Examples
    --------
    >>> round(float(pump_constant(0.017, 0.0033, 0.016, 4, 1750 * 2 * np.pi / 60)), 4)
    0.081
    """
    return displacement_slope(R, W, L, N) * speed / TWO_PI


def flow(x: Any, R: Any, r: Any, W: Any, L: Any, N: int, speed: Any) -> Any:
    """Mean ideal (geometric) flow delivered to the left port [m^3/s].

    Parameters
    ----------
    x : array_like
        Signed stator offset [m].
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
    speed : float
        Shaft speed [rad/s].

    Returns
    -------
    Q : array_like
        Ideal flow [m^3/s]; no leakage.

    Notes
    -----
    ``Q = D(x) speed / (2 pi)``; thesis eq 2-7 with ``omega`` in rev per unit time.

    Examples
    --------
    >>> Q = flow(0.0007, 0.017, 0.016, 0.0033, 0.016, 4, 1750 * 2 * np.pi / 60)
    >>> round(float(Q) * 60e3, 3)  # L/min
    3.403
    """
    return displacement(x, R, r, W, L, N) * speed / TWO_PI


@dataclass(frozen=True)
class RippleResult:
    """Instantaneous delivered flow over one shaft revolution.

    Attributes
    ----------
    angles : numpy.ndarray
        Rotor angle of vane 0 [rad], ``n`` points over ``[0, 2 pi)``.
    flow : numpy.ndarray
        Instantaneous flow into the delivery port [m^3/s].
    amplitude_pct : float
        Peak-to-peak ripple over the mean flow [%]; NaN at zero mean flow.
    frequency_Hz : float
        Fundamental ripple frequency [Hz].
    """

    angles: np.ndarray
    flow: np.ndarray
    amplitude_pct: float
    frequency_Hz: float

    @property
    def mean(self) -> float:
        """Mean flow over the revolution [m^3/s]."""
        return float(np.mean(self.flow))

    def to_frame(self) -> pd.DataFrame:
        """One row per angle: ``angle_deg``, ``flow_L_min``."""
        import pandas as pd

        return pd.DataFrame(glossary.to_columns({"angle_deg": self.angles, "flow_L_min": self.flow}))


def symmetric_grid(n: int) -> np.ndarray:
    """``n`` points from -1 to 1, symmetric to the last bit, with an exact 0 when ``n`` is odd.

    >>> symmetric_grid(5).tolist()
    [-1.0, -0.5, 0.0, 0.5, 1.0]
    """
    if n < 2:
        raise ValueError(f"a curve needs at least 2 points, got {n}")
    half = (n - 1) / 2.0
    return (np.arange(n) - half) / half


def ripple_frequency(N: int, speed: float) -> float:
    """Fundamental flow-ripple frequency of an ``N``-chamber pump [Hz].

    Parameters
    ----------
    N : int
        Vane (or piston) count [-].
    speed : float
        Shaft speed [rad/s].

    Returns
    -------
    f : float
        ``N f_shaft`` for even ``N``, ``2 N f_shaft`` for odd ``N`` [Hz].

    Notes
    -----
    With an odd count, a chamber enters the delivery half while another leaves it half a pitch later,
    halving the period (standard result for vane and axial-piston pumps; checked by FFT in the tests).

    Examples
    --------
    >>> ripple_frequency(4, 2 * np.pi * 10)
    40.0
    """
    return float((N if N % 2 == 0 else 2 * N) * speed / TWO_PI)


def _ripple_stats(angles: np.ndarray, q: np.ndarray, N: int, speed: float) -> RippleResult:
    mean = float(np.mean(q))
    spread = float(np.max(q) - np.min(q))
    amplitude = 100.0 * spread / abs(mean) if mean != 0.0 else float("nan")
    return RippleResult(angles, q, amplitude, ripple_frequency(N, speed))


def flow_ripple(
    x: float, R: float, r: float, W: float, L: float, N: int, speed: float, n_angles: int = 720
) -> RippleResult:
    """Instantaneous flow into the left-half port over one revolution (numbers only).

    Parameters
    ----------
    x : float
        Signed stator offset [m].
    R : float
        Stator bore radius [m].
    r : float
        Rotor radius [m] (unused by the rate, kept for a uniform signature).
    W : float
        Vane width [m].
    L : float
        Rotor depth [m].
    N : int
        Vane count [-].
    speed : float
        Shaft speed [rad/s].
    n_angles : int, optional
        Samples over the revolution [-].

    Returns
    -------
    RippleResult
        Angles, flow [m^3/s], peak-to-peak amplitude [%] and frequency [Hz].

    Notes
    -----
    ``Q(theta) = -omega L sum_j dA_net/dtheta(theta_j)`` over the chambers whose centre angle lies in
    ``(pi, 2 pi)`` (ports timed to the pitch; the chamber area is stationary at both port edges, so the
    flow is continuous). Its mean over a revolution is ``D omega / (2 pi)`` (thesis eq 2-7). Fluid
    compressibility and port grooves are ignored.

    Examples
    --------
    >>> res = flow_ripple(0.0007, 0.017, 0.016, 0.0033, 0.016, 4, 1750 * 2 * np.pi / 60)
    >>> round(res.frequency_Hz, 2), round(res.amplitude_pct, 1)
    (116.67, 32.6)
    """
    del r
    angles = np.linspace(0.0, TWO_PI, n_angles, endpoint=False)
    lead = angles[:, None] + TWO_PI * np.arange(N)[None, :] / N
    centre = np.mod(lead - np.pi / N, TWO_PI)
    delivering = (centre > np.pi) & (centre < TWO_PI)
    rate = chamber_area_rate(lead, R, W, x, N)
    q = -speed * L * np.sum(np.where(delivering, rate, 0.0), axis=1)
    return _ripple_stats(angles, q, N, speed)


# ----------------------------------------------------------------------------------------------------
# Vane motion and forces
# ----------------------------------------------------------------------------------------------------


def vane_extension(R: Any, r: Any, x: Any) -> Any:
    """Largest vane extension beyond the rotor, ``R + |x| - r`` [m].

    Parameters
    ----------
    R : float
        Stator bore radius [m].
    r : float
        Rotor radius [m].
    x : array_like
        Signed stator offset [m].

    Returns
    -------
    e : array_like
        Maximum of ``r_s - r`` over a revolution (at the bottom for ``x > 0``) [m].

    Notes
    -----
    From thesis eq 2-2: ``max r_s = R + |x|``.

    Examples
    --------
    >>> round(float(vane_extension(0.017, 0.016, -0.0007)) * 1e3, 3)
    1.7
    """
    ns = math_for(R, r, x)
    return R + ns.abs(x) - r


def vane_stroke(x: Any) -> Any:
    """Vane stroke in its slot per revolution, ``max r_s - min r_s = 2 |x|`` [m].

    Parameters
    ----------
    x : array_like
        Signed stator offset [m].

    Returns
    -------
    stroke : array_like
        Radial travel of each vane [m].

    Notes
    -----
    From thesis eq 2-2: ``r_s`` runs from ``R - |x|`` to ``R + |x|``.

    Examples
    --------
    >>> round(float(vane_stroke(0.0007)) * 1e3, 3)
    1.4
    """
    ns = math_for(x)
    return 2.0 * ns.abs(x)


def tip_speed(R: Any, x: Any, speed: Any) -> Any:
    """Highest vane-tip sliding speed, ``omega (R + |x|)`` [m/s].

    Parameters
    ----------
    R : float
        Stator bore radius [m].
    x : array_like
        Signed stator offset [m].
    speed : float
        Shaft speed [rad/s].

    Returns
    -------
    v : array_like
        Tip speed at the largest radius [m/s] (the radial vane velocity is neglected).

    Notes
    -----
    Kinematics of thesis Fig 2-11. Graphite and steel vane pumps are usually kept below about 10 m/s.

    Examples
    --------
    >>> round(float(tip_speed(0.017, 0.0007, 1750 * 2 * np.pi / 60)), 3)
    3.244
    """
    ns = math_for(R, x, speed)
    return speed * (R + ns.abs(x))


def stator_pressure_force(dp: Any, R: Any, L: Any, arc_start: Any = np.pi, arc_end: Any = TWO_PI) -> tuple[Any, Any]:
    """Resultant of the discharge pressure on the stator ring, split across and along its travel.

    Parameters
    ----------
    dp : array_like
        Discharge minus suction pressure [Pa].
    R : float
        Stator bore radius [m].
    L : float
        Stator depth [m].
    arc_start : float, optional
        Rotor angle where the pressurised arc begins [rad] (default pi, bottom).
    arc_end : float, optional
        Rotor angle where it ends [rad] (default 2 pi, top).

    Returns
    -------
    across : array_like
        Horizontal component (perpendicular to the stator travel), positive to the right [N].
    along : array_like
        Vertical component (along the stator travel), positive upwards [N].

    Notes
    -----
    Assumption: ``dp`` acts uniformly on the bore between ``arc_start`` and ``arc_end`` (the discharge
    half, left for ``x > 0``; the sealing chambers split the difference) and suction pressure elsewhere;
    the outward normal at ``theta`` is ``(sin theta, cos theta)``. Integrating,
    ``F = dp L R (cos a1 - cos a2, sin a2 - sin a1)``, of magnitude ``dp L 2R sin((a2 - a1)/2)``.
    For the default half-ring arc the resultant is horizontal and the share along the travel is zero.

    Examples
    --------
    >>> across, along = stator_pressure_force(1e6, 0.017, 0.016)
    >>> round(float(across), 1), abs(float(along)) < 1e-9
    (-544.0, True)
    """
    ns = math_for(dp, R, L, arc_start, arc_end)
    scale = dp * L * R
    return scale * (ns.cos(arc_start) - ns.cos(arc_end)), scale * (ns.sin(arc_end) - ns.sin(arc_start))


def stator_actuator_force(
    dp: Any,
    R: Any,
    L: Any,
    friction: Any = 0.15,
    arc_start: Any = np.pi,
    arc_end: Any = TWO_PI,
) -> Any:
    """Force the stator actuator must supply to move the ring against pressure and guide friction [N].

    Parameters
    ----------
    dp : array_like
        Discharge minus suction pressure [Pa].
    R : float
        Stator bore radius [m].
    L : float
        Stator depth [m].
    friction : float, optional
        Coulomb coefficient between the ring and its guides [-]; 0.15 is mid-range for carbon-graphite
        on steel or aluminium, water lubricated (0.1-0.2, e.g. Roymech / Engineering Toolbox tables).
    arc_start : float, optional
        Start of the pressurised arc [rad].
    arc_end : float, optional
        End of the pressurised arc [rad].

    Returns
    -------
    F : array_like
        ``|F_along| + friction |F_across|`` [N].

    Notes
    -----
    The across-travel resultant of :func:`stator_pressure_force` presses the ring on its guides; sliding
    it needs ``friction`` times that, plus the along-travel share. Vane-tip forces and inertia are
    neglected.

    Examples
    --------
    >>> round(float(stator_actuator_force(1e6, 0.017, 0.016)), 1)
    81.6
    """
    ns = math_for(dp, R, L, friction)
    across, along = stator_pressure_force(dp, R, L, arc_start, arc_end)
    return ns.abs(along) + friction * ns.abs(across)


# ----------------------------------------------------------------------------------------------------
# Package and mass
# ----------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Construction:
    """Solid model of the pump body used for the envelope and mass estimate.

    Dimensions are loose calibrations to the thesis prototype (Fig 2-14: 8.5 x 8.5 x 10.4 cm, 1.25 kg
    including the stator motor) unless a source is given.

    Attributes
    ----------
    stator_wall : float
        Radial wall of the graphite stator ring [m] (assumed 5 mm).
    min_housing_wall : float
        Least housing wall around the stator cavity [m]: bolts, port drillings, O-ring grooves and the
        lead-screw bore run in it (calibrated: 20 mm gives the 8.5 cm prototype width).
    end_plate_thickness : float
        Each graphite end (port) plate [m] (assumed 6 mm).
    end_wall : float
        Each housing end wall carrying a bearing or the shaft seal [m] (assumed 12 mm).
    shaft_extension : float
        Shaft stub and bearing boss beyond the body, counted in the length [m] (calibrated: 50 mm gives
        about 10.4 cm for the prototype).
    allowable_stress : float
        Housing hoop stress limit [Pa]: 6061-T6 yield 276 MPa (ASM) over a safety factor of 4.
    housing_density : float
        Aluminium 6061 [kg/m^3], 2700 (ASM Handbook).
    graphite_density : float
        Isostatic carbon-graphite [kg/m^3], 1800 (typical 1.75-1.90 g/cm^3, e.g. Entegris/Poco data).
    steel_density : float
        Rotor, vanes and shaft [kg/m^3], 7850 (carbon steel, ASM).
    actuator_mass : float
        Stator drive: 22 mm DC motor, 4.4:1 planetary gearhead, encoder, lead screw and nut [kg]. The
        thesis mass includes it; 0.13 kg is an estimate from maxon catalogue masses of that size class
        (about 55 g motor, 45 g gearhead, 10 g encoder) plus 20 g of screw and nut.
    """

    stator_wall: float = 0.005
    min_housing_wall: float = 0.020
    end_plate_thickness: float = 0.006
    end_wall: float = 0.012
    shaft_extension: float = 0.050
    allowable_stress: float = 276e6 / 4.0
    housing_density: float = 2700.0
    graphite_density: float = 1800.0
    steel_density: float = 7850.0
    actuator_mass: float = 0.13


@dataclass(frozen=True)
class Envelope:
    """Package envelope [m] and mass [kg] of a pump body."""

    width: Any
    height: Any
    length: Any
    mass: Any


def package_envelope(
    R: Any,
    L: Any,
    max_offset: Any,
    rated_pressure: Any,
    construction: Construction = Construction(),  # noqa: B008 - frozen, immutable default
) -> tuple[Any, Any, Any]:
    """Width, height and length of a square-bodied pump [m].

    Parameters
    ----------
    R : float
        Stator bore radius [m].
    L : float
        Rotor depth [m].
    max_offset : float
        Largest stator offset [m].
    rated_pressure : float
        Design pressure for the housing wall [Pa].
    construction : Construction, optional
        Walls and plates.

    Returns
    -------
    width, height, length : float
        Envelope [m]; width equals height (square body as in thesis Fig 2-14).

    Notes
    -----
    Cavity radius ``R_c = R + t_ring + x_max`` (ring plus travel); housing wall
    ``t = max(p R_c / sigma_allow, t_min)`` (thin-wall hoop stress, Roark); side ``2 (R_c + t)``; length
    ``L + 2 t_plate + 2 t_end + l_shaft``.

    Examples
    --------
    >>> w, h, l = package_envelope(0.017, 0.016, 0.0007, 1e6)
    >>> round(float(w) * 100, 2), round(float(l) * 100, 2)
    (8.54, 10.2)
    """
    ns = math_for(R, L, max_offset, rated_pressure)
    c = construction
    cavity = R + c.stator_wall + max_offset
    wall = ns.maximum(rated_pressure * cavity / c.allowable_stress, c.min_housing_wall)
    side = 2.0 * (cavity + wall)
    length = L + 2.0 * c.end_plate_thickness + 2.0 * c.end_wall + c.shaft_extension
    return side, side, length


def pump_mass(
    R: Any,
    r: Any,
    W: Any,
    L: Any,
    N: int,
    max_offset: Any,
    shaft_radius: Any,
    slot_depth: Any,
    rated_pressure: Any,
    construction: Construction = Construction(),  # noqa: B008 - frozen, immutable default
) -> Any:
    """Mass of the pump from a simple solid model, including the stator actuator [kg].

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
    max_offset : float
        Largest stator offset [m].
    shaft_radius : float
        Shaft radius [m].
    slot_depth : float
        Radial depth of the vane slots (= vane length) [m].
    rated_pressure : float
        Design pressure [Pa].
    construction : Construction, optional
        Walls, plates, densities and actuator mass.

    Returns
    -------
    m : float
        Housing + stator ring + end plates + rotor + vanes + shaft + actuator [kg].

    Notes
    -----
    Housing: aluminium square block (:func:`package_envelope`) less the cylindrical cavity holding ring
    and plates. Ring: graphite annulus ``R .. R + t_ring``. Plates: graphite discs of the cavity radius.
    Rotor: steel disc less slots and shaft bore; vanes ``N W slot_depth L``; shaft over the body length
    plus the extension. The stator actuator is a lump (``construction.actuator_mass``), since the
    thesis's 1.25 kg includes it. Fasteners, ports and seals are in the calibration of the housing wall.

    Examples
    --------
    >>> m = pump_mass(0.017, 0.016, 0.0033, 0.016, 4, 0.0007, 0.006, 0.008, 1e6)
    >>> round(float(m), 2)
    1.26
    """
    c = construction
    side, _, length = package_envelope(R, L, max_offset, rated_pressure, c)
    body = length - c.shaft_extension
    cavity = R + c.stator_wall + max_offset
    cavity_depth = L + 2.0 * c.end_plate_thickness
    housing = c.housing_density * (side**2 * body - np.pi * cavity**2 * cavity_depth)
    ring = c.graphite_density * np.pi * ((R + c.stator_wall) ** 2 - R**2) * L
    plates = c.graphite_density * 2.0 * np.pi * cavity**2 * c.end_plate_thickness
    vanes = c.steel_density * N * W * slot_depth * L
    rotor = c.steel_density * (np.pi * (r**2 - shaft_radius**2) * L) - vanes
    shaft = c.steel_density * np.pi * shaft_radius**2 * length
    return housing + ring + plates + rotor + vanes + shaft + c.actuator_mass


#: Allowable shear stress of a steel drive shaft with a keyway [Pa]: the ASME Code for Design of Transmission
#: Shafting (ASME B17c-1927) allows the lesser of 0.3 S_y and 0.18 S_ut, times 0.75 with a keyway; for AISI 1045
#: cold drawn (S_y = 530 MPa, S_ut = 630 MPa, Shigley's Mechanical Engineering Design, Table A-20) that is
#: 0.75 x 113.4 MPa = 85 MPa.
SHAFT_SHEAR_ALLOWABLE = 0.75 * min(0.3 * 530e6, 0.18 * 630e6)


def shaft_radius_for_torque(torque: Any, shear_allowable: Any = SHAFT_SHEAR_ALLOWABLE) -> Any:
    """Least radius of a solid round shaft that carries ``torque`` at the allowable shear stress [m].

    Parameters
    ----------
    torque : array_like
        Largest shaft torque [N m] (its magnitude is used).
    shear_allowable : float, optional
        Allowable shear stress [Pa]; :data:`SHAFT_SHEAR_ALLOWABLE` (ASME shafting code, 1045 steel, keyway).

    Returns
    -------
    r_s : array_like
        Shaft radius [m].

    Notes
    -----
    Torsion of a solid circular shaft, ``tau_max = T r / J = 2 T / (pi r^3)`` (Shigley, eq 3-37), solved for
    ``r``: ``r_s = (2 |T| / (pi tau_allow))^(1/3)``. It is the torsion minimum only: bending from a belt or
    gear, bearings and a standard size make a real shaft larger, so a study that knows its shaft states
    ``[requirements] shaft_radius`` (the design requires it). Valid for a steady torque (no fatigue factor).

    Examples
    --------
    >>> r = shaft_radius_for_torque(10.0)  # 10 N m
    >>> round(float(r) * 1e3, 3)  # mm
    4.214
    >>> round(2 * 10.0 / (np.pi * float(r) ** 3) / SHAFT_SHEAR_ALLOWABLE, 12)  # back to the allowable stress
    1.0
    """
    ns = math_for(torque, shear_allowable)
    return (2.0 * ns.abs(torque) / (np.pi * shear_allowable)) ** (1.0 / 3.0)


# ----------------------------------------------------------------------------------------------------
# Geometry parameters
# ----------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class VaneGeometry:
    """Dimensions of a variable-displacement vane pump (thesis Table I names).

    Attributes
    ----------
    stator_radius : float
        Stator bore radius ``R`` [m].
    rotor_radius : float
        Rotor radius ``r`` [m].
    vane_width : float
        Vane thickness ``W`` [m].
    depth : float
        Rotor and stator depth ``L`` [m].
    vane_count : int
        Number of vanes ``N >= 2`` [-].
    max_offset : float
        Largest stator offset ``|x|`` [m]; at most ``R - r``.
    shaft_radius : float
        Drive shaft radius [m]: the study's ``[requirements] shaft_radius``, or the torsion rule
        :func:`shaft_radius_for_torque` at the rated torque (:func:`vdesign.actuator.vane_geometry`).
    slot_depth_ratio : float, optional
        Slot depth (= vane length) over rotor radius [-]; 0.5 leaves a hub around the shaft.
    max_slot_fraction : float, optional
        Largest share of the rotor rim taken by slots, ``N W <= fraction 2 pi r`` [-]; 0.5 keeps at least
        as much rotor material between slots as slot width (design rule chosen here).

    Examples
    --------
    >>> g = VaneGeometry.table_i()
    >>> round(float(g.displacement(g.max_offset)) * 1e6, 3)
    1.945
    >>> VaneGeometry(0.017, 0.017, 0.0033, 0.016, 4, 0.0, shaft_radius=0.006)
    Traceback (most recent call last):
    ...
    vdesign.pumps.vane.GeometryError: rotor_radius (0.017 m) must be smaller than stator_radius (0.017 m)
    """

    stator_radius: float
    rotor_radius: float
    vane_width: float
    depth: float
    vane_count: int
    max_offset: float
    shaft_radius: float
    slot_depth_ratio: float = 0.5
    max_slot_fraction: float = 0.5

    def __post_init__(self) -> None:
        self.validate()

    @classmethod
    def table_i(cls, max_offset: float = 0.0007, shaft_radius: float = 0.006) -> VaneGeometry:
        """The thesis prototype (Table I; 0.7 mm is the measured stator travel, thesis Fig 2-18).

        Table I gives no shaft: 6 mm (a 12 mm shaft, as on small power-steering vane pumps) is assumed for this
        thesis case only.
        """
        return cls(0.017, 0.016, 0.0033, 0.016, 4, max_offset, shaft_radius)

    @property
    def slot_depth(self) -> float:
        """Radial depth of the vane slots [m]."""
        return self.slot_depth_ratio * self.rotor_radius

    def validate(self) -> None:
        """Raise :class:`GeometryError` naming the first violated rule."""
        N = self.vane_count
        if isinstance(N, bool) or not isinstance(N, int | np.integer):
            raise GeometryError(f"vane_count must be an integer, got {N!r}")
        if N < 2:
            raise GeometryError(f"vane_count must be at least 2, got {N}")
        for name in ("stator_radius", "rotor_radius", "vane_width", "depth", "shaft_radius"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise GeometryError(f"{name} must be a positive length, got {value!r} m")
        if not np.isfinite(self.max_offset) or self.max_offset < 0.0:
            raise GeometryError(f"max_offset must be >= 0, got {self.max_offset!r} m")
        R, r = self.stator_radius, self.rotor_radius
        if r >= R:
            raise GeometryError(f"rotor_radius ({r:g} m) must be smaller than stator_radius ({R:g} m)")
        if self.max_offset > (R - r) * (1.0 + 1e-12):
            raise GeometryError(
                f"max_offset ({self.max_offset:g} m) exceeds stator_radius - rotor_radius ({R - r:g} m)"
            )
        if not 0.0 < self.slot_depth_ratio < 1.0 or not 0.0 < self.max_slot_fraction < 1.0:
            raise GeometryError("slot_depth_ratio and max_slot_fraction must lie in (0, 1)")
        if N * self.vane_width > self.max_slot_fraction * TWO_PI * r:
            raise GeometryError(
                f"{N} vanes of {self.vane_width:g} m do not fit the rotor: N*W must be <= "
                f"{self.max_slot_fraction:g} * 2*pi*r = {self.max_slot_fraction * TWO_PI * r:g} m"
            )
        if self.shaft_radius >= r - self.slot_depth:
            raise GeometryError(
                f"shaft_radius ({self.shaft_radius:g} m) leaves no hub under the vane slots "
                f"(rotor_radius - slot depth = {r - self.slot_depth:g} m)"
            )
        # the same relative allowance as the offset rule above: a slot depth written exactly at twice the extension
        # (0.5 * 22 mm = 2 * (25 + 2.5 - 22) mm) differs from it only in the last bits of the sums
        if self.slot_depth * (1.0 + 1e-12) < 2.0 * (R + self.max_offset - r):
            raise GeometryError(
                f"slot depth ({self.slot_depth:g} m) must be at least twice the vane extension "
                f"({R + self.max_offset - r:g} m) so the vanes stay guided"
            )

    # numbers from the free functions, so each formula exists once
    def chamber_area(self, theta: Any, x: Any) -> Any:
        """Net chamber area [m^2] at leading-vane angle ``theta`` [rad], offset ``x`` [m]."""
        g = self
        return chamber_area(theta, g.stator_radius, g.rotor_radius, g.vane_width, x, g.vane_count)

    def displacement(self, x: Any) -> Any:
        """Displacement [m^3/rev] at offset ``x`` [m] (:func:`displacement`)."""
        g = self
        return displacement(x, g.stator_radius, g.rotor_radius, g.vane_width, g.depth, g.vane_count)

    def displacement_slope(self) -> Any:
        """``dD/dx`` at zero offset [m^2/rev] (:func:`displacement_slope`)."""
        return displacement_slope(self.stator_radius, self.vane_width, self.depth, self.vane_count)


def summary_fields(pump: Any, u: float, rated_pressure: float) -> dict[str, float]:
    """The :class:`PumpSummary` fields every pump type has, from the shared pump interface, at control ``u``.

    Parameters
    ----------
    pump : VanePump or PistonPump
        Any pump of :class:`vdesign.pumps.Pump`'s interface.
    u : float
        Control (stator offset [m] or swash angle [rad]), normally the largest.
    rated_pressure : float
        Pressure difference for the efficiencies and the torque [Pa].
    """
    ripple = pump.ripple(u)
    return {
        "displacement": float(pump.displacement(u)),
        "pump_constant": pump.pump_constant(),
        "max_flow": float(pump.ideal_flow(u)),
        "leakage_coefficient": pump.leakage_coefficient(),
        "volumetric_efficiency": float(pump.volumetric_efficiency(u, rated_pressure)),
        "mechanical_efficiency": float(pump.mechanical_efficiency(u, rated_pressure)),
        "ripple": ripple.amplitude_pct,
        "ripple_frequency": ripple.frequency_Hz,
        "shaft_torque": float(pump.shaft_torque(u, rated_pressure)),
    }


@dataclass(frozen=True)
class PumpSummary:
    """Headline numbers of a pump at its rated pressure and largest control (SI fields).

    ``to_frame`` converts to one row with engineering-unit column names. Fields that do not apply to a
    pump type (e.g. vane extension for a piston pump) are NaN.
    """

    displacement: float  # [m^3/rev] at max control
    pump_constant: float  # [m^3/s per unit control]
    max_flow: float  # [m^3/s] ideal at max control
    leakage_coefficient: float  # [m^3/(s Pa)]
    volumetric_efficiency: float  # [-] at rated pressure and max control
    mechanical_efficiency: float  # [-] at rated pressure and max control
    ripple: float  # [%] peak-to-peak over mean
    ripple_frequency: float  # [Hz]
    shaft_torque: float  # [N m] at rated pressure and max control
    vane_extension: float = float("nan")  # [m]
    tip_speed: float = float("nan")  # [m/s]
    stator_force: float = float("nan")  # [N] pressure resultant on the ring
    stator_actuator_force: float = float("nan")  # [N] with guide friction
    width: float = float("nan")  # [m]
    height: float = float("nan")  # [m]
    length: float = float("nan")  # [m]
    mass: float = float("nan")  # [kg]

    def to_frame(self) -> pd.DataFrame:
        """One-row frame with ``_cm3_rev``, ``_L_min``, ``_pct``, ``_mm``... column names."""
        import pandas as pd

        row = {
            "displacement_cm3_rev": glossary.to_unit(self.displacement, "_cm3_rev"),
            "pump_constant_m2_s": self.pump_constant,
            "max_flow_L_min": glossary.to_unit(self.max_flow, "_L_min"),
            "leakage_L_min_bar": glossary.to_unit(self.leakage_coefficient, "_L_min_bar"),
            "volumetric_efficiency_pct": glossary.to_unit(self.volumetric_efficiency, "_pct"),
            "mechanical_efficiency_pct": glossary.to_unit(self.mechanical_efficiency, "_pct"),
            "shaft_torque_Nm": self.shaft_torque,
            "ripple_pct": self.ripple,
            "ripple_frequency_Hz": self.ripple_frequency,
            "vane_extension_mm": glossary.to_unit(self.vane_extension, "_mm"),
            "tip_speed_m_s": self.tip_speed,
            "stator_force_N": self.stator_force,
            "stator_actuator_force_N": self.stator_actuator_force,
            "width_mm": glossary.to_unit(self.width, "_mm"),
            "height_mm": glossary.to_unit(self.height, "_mm"),
            "length_mm": glossary.to_unit(self.length, "_mm"),
            "mass_kg": self.mass,
        }
        return pd.DataFrame([row])


# ----------------------------------------------------------------------------------------------------
# The pump
# ----------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class VanePump:
    """A variable-displacement vane pump at a fixed shaft speed; control ``u`` is the stator offset [m].

    Attributes
    ----------
    geometry : VaneGeometry
        Dimensions.
    speed : float
        Shaft speed [rad/s].
    viscosity : float
        Fluid dynamic viscosity [Pa s].
    density : float
        Fluid density [kg/m^3] (carried for the plants; the static loss model needs only viscosity).
    clearances : Clearances, optional
        Running gaps [m].
    losses : LossParameters, optional
        Tip friction, seal torque, vane density.
    construction : Construction, optional
        Solid model for envelope and mass.
    stator_friction : float, optional
        Coulomb coefficient of the stator ring on its guides [-]; 0.15 (see :func:`stator_actuator_force`).

    Examples
    --------
    >>> pump = VanePump(VaneGeometry.table_i(), speed=1750 * 2 * np.pi / 60, viscosity=1e-3, density=998.0)
    >>> round(pump.pump_constant(), 4), round(float(pump.ideal_flow(pump.max_control)) * 60e3, 2)
    (0.081, 3.4)
    >>> round(float(pump.volumetric_efficiency(pump.max_control, 1e6)), 4)
    0.9906
    """

    geometry: VaneGeometry
    speed: float
    viscosity: float
    density: float
    clearances: Clearances = Clearances()
    losses: LossParameters = LossParameters()
    construction: Construction = Construction()
    stator_friction: float = 0.15

    @property
    def max_control(self) -> float:
        """Largest stator offset [m]."""
        return self.geometry.max_offset

    def displacement(self, u: Any) -> Any:
        """Displacement at offset ``u`` [m] -> [m^3/rev]."""
        return self.geometry.displacement(u)

    def pump_constant(self) -> float:
        """``k_p = dQ/dx`` at zero offset [m^2/s] (:func:`pump_constant`)."""
        g = self.geometry
        return float(pump_constant(g.stator_radius, g.vane_width, g.depth, g.vane_count, self.speed))

    def ideal_flow(self, u: Any) -> Any:
        """Geometric flow at offset ``u`` [m] -> [m^3/s]."""
        return self.displacement(u) * self.speed / TWO_PI

    def leakage_paths(self) -> LeakageBreakdown:
        """Per-path leakage coefficients [m^3/(s Pa)]."""
        g = self.geometry
        return leakage_paths(
            g.stator_radius,
            g.rotor_radius,
            g.vane_width,
            g.depth,
            g.vane_count,
            g.slot_depth,
            self.clearances,
            self.viscosity,
        )

    def leakage_coefficient(self) -> float:
        """Total leakage coefficient [m^3/(s Pa)] (``L_f`` of thesis eq 4-4)."""
        return float(self.leakage_paths().total)

    def net_flow(self, u: Any, dp: Any) -> Any:
        """Flow into the delivery port, ``Q_i(u) - C dp`` [m^3/s]; ``dp`` = delivery minus other port [Pa]."""
        return self.ideal_flow(u) - self.leakage_coefficient() * dp

    def drag(self) -> DragBreakdown:
        """Viscous drag torques at the pump speed [N m]."""
        g = self.geometry
        return viscous_drag(
            g.stator_radius,
            g.rotor_radius,
            g.vane_width,
            g.depth,
            g.vane_count,
            g.shaft_radius,
            self.clearances,
            self.viscosity,
            self.speed,
        )

    def loss_torque(self, dp: Any) -> Any:
        """Drag + tip friction + seal torque at pressure ``dp`` [Pa] -> [N m] (always resisting)."""
        g = self.geometry
        friction = vane_tip_friction_torque(
            dp,
            g.stator_radius,
            g.rotor_radius,
            g.vane_width,
            g.depth,
            g.vane_count,
            g.slot_depth,
            self.speed,
            self.losses,
        )
        return self.drag().total + friction + self.losses.seal_torque

    def shaft_torque(self, u: Any, dp: Any) -> Any:
        """Shaft torque, ideal ``D dp/(2 pi)`` plus losses [N m]."""
        return ideal_torque(self.displacement(u), dp) + self.loss_torque(dp)

    def volumetric_efficiency(self, u: Any, dp: Any) -> Any:
        """Net over ideal flow in pumping [-] (:func:`vdesign.pumps.losses.volumetric_efficiency`)."""
        return volumetric_efficiency(self.ideal_flow(u), self.leakage_coefficient(), dp)

    def mechanical_efficiency(self, u: Any, dp: Any) -> Any:
        """Ideal over actual shaft torque in pumping [-]."""
        return mechanical_efficiency(ideal_torque(self.displacement(u), dp), self.loss_torque(dp))

    def ripple(self, u: float, n_angles: int = 720) -> RippleResult:
        """Instantaneous flow over a revolution at offset ``u`` [m] (:func:`flow_ripple`)."""
        g = self.geometry
        return flow_ripple(
            u,
            g.stator_radius,
            g.rotor_radius,
            g.vane_width,
            g.depth,
            g.vane_count,
            self.speed,
            n_angles,
        )

    def summary(self, rated_pressure: float) -> PumpSummary:
        """Headline numbers at ``rated_pressure`` [Pa] and the largest offset."""
        g = self.geometry
        u = g.max_offset
        across, _ = stator_pressure_force(rated_pressure, g.stator_radius, g.depth)
        width, height, length = package_envelope(g.stator_radius, g.depth, u, rated_pressure, self.construction)
        mass = pump_mass(
            g.stator_radius,
            g.rotor_radius,
            g.vane_width,
            g.depth,
            g.vane_count,
            u,
            g.shaft_radius,
            g.slot_depth,
            rated_pressure,
            self.construction,
        )
        return PumpSummary(
            **summary_fields(self, u, rated_pressure),
            vane_extension=float(vane_extension(g.stator_radius, g.rotor_radius, u)),
            tip_speed=float(tip_speed(g.stator_radius, u, self.speed)),
            stator_force=float(abs(across)),
            stator_actuator_force=float(
                stator_actuator_force(rated_pressure, g.stator_radius, g.depth, self.stator_friction)
            ),
            width=float(width),
            height=float(height),
            length=float(length),
            mass=float(mass),
        )

    def curve(self, rated_pressure: float, n: int = 41) -> pd.DataFrame:
        """Flow versus offset from ``-max`` to ``+max``: ``offset_mm``, ``flow_L_min``, ``net_flow_L_min``.

        The net flow is at ``rated_pressure`` [Pa] against the delivery port (sign follows the offset).
        """
        import pandas as pd

        u = self.max_control * symmetric_grid(n)
        q = self.ideal_flow(u)
        net = q - self.leakage_coefficient() * rated_pressure * np.sign(u)
        return pd.DataFrame(glossary.to_columns({"offset_mm": u, "flow_L_min": q, "net_flow_L_min": net}))
