"""Controller gains from the linearised designed plant: integral SMC, PID and Smith-PID (``tuning = "auto"``).

Every rule is a pure function of a :class:`LinearPlant`: the cylinder, load and fluid of the design at
mid-stroke (chamber volumes and effective bulk modulus as built), the flow gain of what drives it (a pump's
``k_p``, a valve's ``k_q``), the actuator in front of it (stator or spool) and the control rate, plus the peaks
of the duty it must follow. :mod:`vdesign.assemble` builds the plant and applies the gains; gains written in
the study win, key by key.

Integral sliding mode (thesis eqs 4-7..4-11; Slotine & Li, *Applied Nonlinear Control*, 1991, ch. 7):

- ``lambda`` is the largest bandwidth the neglected dynamics and the sampling allow (Slotine & Li ch. 7,
  the bandwidth bounds on lambda): ``lambda <= w_R/3`` for the lowest dynamics the law neglects (the second-order
  stator when the law inverts it only through filtered differences, the hydraulic mode when the law takes the
  hydraulics as quasi-static, the valve spool), ``lambda <= 1/(3 T_A)`` for the delay ``T_A`` (half a sample of
  zero-order hold plus any transport delay) and ``lambda <= nu_s/5`` for the sampling rate ``nu_s`` [1/s].
  Dynamics the law does model it cancels through a model known only to ``+-delta``; for them this module adds
  bounds of its own, calibrated on simulation: ``lambda <= w_h`` for a modelled hydraulic mode (the error
  dynamics no faster than the mode they cancel) and ``lambda <= w_s/2`` for a stator the quasi-static law
  commands through its model (its rate is a filtered difference of the measured offset, and its travel
  saturates). Measured with ``vdesign design`` verification: on the thesis rig (700 kPa, ``w_h = 18.5`` rad/s,
  ideal stator) ``lambda = 200`` rad/s (sampling bound alone) gives 22 % rms at 1 Hz, ``lambda = w_h`` 0.4 %;
  on a 32 mm, 60 kg, ISO VG 46 actuator at 1.5 Hz (100 MPa, quasi-static, 44 rad/s stator) ``lambda = w_s``
  gives 5 % rms with the stator saturated 55 % of the time, ``lambda = w_s/2`` 0.12 % and no saturation. The
  duty asks ``lambda >= w_d/0.51``: the error dynamics ``(p + lambda)^3`` pass ``w_d`` at -3 dB from
  ``0.51 lambda`` on; a plant whose bounds fall below that is reported (:attr:`SMCGains.duty_ok`), not hidden.
  A circuit with check valves to a charge supply (``closed-charged``, ``single-rod-pocv``) changes the plant at
  every switch: one chamber is held at the charge, so the hydraulic mode the bounds use is the loaded
  chamber's alone, ``min_i sqrt(B a_i^2/(V_i m))`` (Merritt 1967 eq 6-45 without the other chamber), and the
  valve's flow lies outside the quasi-static law's model ``x' = k_v y``, which then neglects the stator:
  ``lambda <= w_s/3`` (the neglected-dynamics bound) instead of ``w_s/2``. Measured with ``vdesign design`` on
  ``studies/eha_single_rod.toml`` (POCVs, 15 Hz stator, ``w_s/2 = 47`` rad/s): ``lambda = 47`` drives the
  switching chamber to 160 bar and both to vapour pressure (320 % rms, whatever ``k``), ``lambda = w_s/3 = 31``
  gives 1.9 % rms and no cavitation.
- ``k`` from the model-uncertainty bound (Slotine & Li ch. 7, the gain under parametric uncertainty): with
  ``B`` and ``k_p`` each known to ``+-delta`` (default 30 %), the input gain ``b ~ B k_p`` of ``x''' = f + b y``
  lies in ``[(1-delta)^2, (1+delta)^2]`` times the model's, ``|f - f_hat| <= delta |f_hat|``, and the sliding condition
  ``s s' <= -eta |s|`` holds for ``k = [delta F + ((1+delta)^2 - 1)(F + U) + eta] / (1-delta)^2``, ``F`` the
  peak of ``|f_hat|`` and ``U`` the peak of the wanted jerk (reference jerk plus ``lambda^3 e``) over the duty
  (``e`` up to the error tolerance), and the reaching margin ``eta = 0.1 (F + U)``. A gain is only a sliding
  gain if the actuator can deliver it: ``k`` is capped at ``b u_max`` (:func:`jerk_authority`, the jerk the
  stator's full travel gives the law's model), since a switching term beyond it saturates the command whatever
  the rest of the law asks (measured on ``studies/eha_single_rod.toml``: the uncertainty bound 4.2e4 m/s^3
  against ``b u_max = 2.5e3`` m/s^3 saturates the stator 91 % of the run).
  A cap that binds leaves the sliding condition unproven: :attr:`SMCGains.robust` is False and
  :meth:`SMCGains.warning` names the gain needed against the one the actuator gives (the verification and
  ``vdesign simulate`` report it). With entrained air the effective modulus grows with pressure (Merritt 1967
  sec. 2.6), so the bounds are taken over the chamber pressures the duty reaches (the charge up to the peak,
  :attr:`LinearPlant.bulk_modulus_range`): ``F`` at the stiffest modulus, the authority at the softest (the law
  takes ``f`` and ``b`` at the measured pressures, so ``delta`` stays the model's own).
- ``phi`` from the balance condition ``k/phi = lambda`` (Slotine & Li sec. 7.2, boundary layer) on the gain
  used: inside the layer ``s' = -(k/phi) s + d`` with ``|d| <= k`` the uncertainty the gain covers, so
  ``|s| <= phi``, a first-order filter as fast as the error dynamics. The discrete loop holds that filter for
  ``(k/phi) dt <= 0.2`` (:data:`LAYER_RATE`, :mod:`vdesign.control.smc`); the bounds keep ``lambda <= nu_s/5``, so
  only a ``lambda`` given above that widens the layer to ``phi = k dt/0.2``. Where the quasi-static law neglects
  the stator behind check valves the layer's filter is a loop through that neglected stator as well, and this
  module slows it to ``k/phi = lambda/10`` (:data:`NEGLECTED_STATOR_LAYER`, calibrated on simulation: on
  ``studies/eha_single_rod.toml`` ``k/phi = lambda`` gives 23 % rms with the chambers at 330 bar and vapour,
  ``lambda/2`` 14 %, ``lambda/4`` 1.7 % at the duty but 23 % at 1.5x its frequency, ``lambda/10`` 1.9 % and
  8.6 %; the single-rod check-valve actuators of the test matrix track with any, a vertical lift at 0.12 % with
  ``lambda`` and 0.61 % with ``lambda/10``). Measured with ``vdesign design`` verification on the auto-tuned
  studies and test actuators, this ``phi`` on the capped ``k`` against the former one from the uncapped bound:
  rms error as low or lower on each, up to 6x (e.g. ``studies/eha_charged.toml`` 0.102 % -> 0.047 %).
- Guaranteed precision (Slotine & Li sec. 7.2, eq 7.4): the surface is ``s = (d/dt + lambda)^3 z`` with
  ``z = int(e)``, order ``n - 1 = 3`` in ``z``, so ``|s| <= phi`` gives ``|z^(i)| <= (2 lambda)^i phi/lambda^3``
  and ``|e| = |z'| <= 2 phi/lambda^2`` (:func:`precision_bound`) once the start transient has decayed. (The exact
  worst case of ``e = p/(p + lambda)^3 s`` is ``4 e^-2 phi/lambda^2 = 0.54 phi/lambda^2``, the L1 norm of its
  impulse response; the bound stated is Slotine & Li's.) It holds while the uncertainty stays inside what ``k``
  covers: with the cap binding it is a figure, not a guarantee.

PID and Smith-PID (loop shaping; Astrom & Hagglund, *Advanced PID Control*, 2006, ch. 4 robustness margins; Astrom &
Murray, *Feedback Systems*, 2008, ch. 11 loop shaping): a PI law ``C = k_p (1 + w_i/s)`` with the integral corner a
decade below the crossover, ``w_i = w_c/10``, and ``k_p = 1/|G(j w_c)(1 + w_i/(j w_c))|`` so that ``w_c`` is the
gain crossover of the design model ``G``. ``w_c`` is the largest frequency for which the true loop (the linearised
plant with the zero-order-hold delay) has phase margin >= 45 deg and gain margin >= 2 (6 dB), checked on a frequency
grid, and a closed loop (delay as a Pade approximant) with all poles in the left half plane. No derivative action:
on a type-1 plant with a lightly damped hydraulic mode it raises the loop gain at the resonance, where the gain
margin binds. Smith-PID designs the same law on the delay-free model ``K/(s (s + p))`` (thesis eq 3-3) fitted to the
plant (``K/p`` its velocity gain, ``1/p`` the first moment of its velocity response) and checks the margins of the
predictor loop on the true plant.

Examples
--------
>>> plant = LinearPlant(flow_gain=0.08, area_a=2.85e-4, area_b=2.85e-4, volume_a=2e-5, volume_b=2e-5,
...                     bulk_modulus=1e8, mass=10.0, viscous=400.0, control_rate=1000.0,
...                     peak_velocity=0.1, peak_acceleration=0.6, peak_jerk=4.0, error_tolerance=1e-3)
>>> round(plant.natural_frequency, 1)
285.0
>>> g = smc_gains(plant, neglects="none")
>>> round(g.lambda_, 1), g.binding
(200.0, 'sampling')
>>> round(g.gain / g.boundary_layer, 1)  # balance condition k/phi = lambda
200.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from vdesign import glossary
from vdesign.hydraulics.cylinder import hydraulic_natural_frequency

__all__ = [
    "LinearPlant",
    "SMCGains",
    "PIDGains",
    "SmithGains",
    "UNCERTAINTY",
    "PHASE_MARGIN_DEG",
    "GAIN_MARGIN",
    "smc_gains",
    "jerk_authority",
    "precision_bound",
    "balanced_boundary_layer",
    "robustness_columns",
    "pid_gains",
    "smith_gains",
    "loop_margins",
    "controller_gains",
    "gain_columns",
]

#: Relative uncertainty assumed on the effective bulk modulus and on the flow gain (each) [-].
UNCERTAINTY = 0.3
#: Least phase margin of a tuned PID loop [deg] (Astrom & Hagglund 2006, ch. 4: 30-60 deg is usual).
PHASE_MARGIN_DEG = 45.0
#: Least gain margin of a tuned PID loop [-] (Astrom & Hagglund 2006, ch. 4: 2-5 is usual).
GAIN_MARGIN = 2.0
#: -3 dB frequency of ``1/(1 + s/lambda)^3`` over ``lambda``: ``sqrt(2^(1/3) - 1)``.
TRIPLE_POLE_BANDWIDTH = math.sqrt(2.0 ** (1.0 / 3.0) - 1.0)
#: Reaching margin ``eta`` of the sliding condition as a fraction of the peak ``|f|`` plus wanted jerk [-].
ETA = 0.1
#: Integral corner of the PI law below the crossover, ``w_i = w_c / INTEGRAL_RATIO``.
INTEGRAL_RATIO = 10.0
#: Largest ``(k/phi) dt`` of the boundary layer's filter ``s' = -(k/phi) s`` the discrete loop holds [-].
LAYER_RATE = 0.2
#: Relative slack of the gain comparisons: a tuned gain read back from ``design_best.toml`` (9 digits) [-].
GAIN_DIGITS = 1e-6
#: ``lambda / (k/phi)`` where the quasi-static law neglects the stator behind check valves (module docstring).
NEGLECTED_STATOR_LAYER = 10.0


@dataclass(frozen=True)
class LinearPlant:
    """The designed plant linearised at mid-stroke, and the duty it must follow.

    Parameters
    ----------
    flow_gain : float
        Flow into chamber A per unit command [m^3/s per command unit] (pump: ``k_p`` [m^2/s] per metre of
        offset, thesis eq 4-4; valve: ``k_q``, no-load flow at full command, Merritt 1967 eq 5-29).
    area_a, area_b : float
        Piston areas of chambers A and B [m^2].
    volume_a, volume_b : float
        Chamber volumes at mid-stroke, dead volumes included [m^3].
    bulk_modulus : float
        Effective bulk modulus [Pa].
    mass : float
        Moving mass [kg].
    viscous : float
        Viscous friction [N s/m].
    spring : float
        Load spring [N/m].
    leakage : float
        Cross-port leakage coefficient [m^3/(s Pa)].
    actuator_bandwidth : float
        Natural frequency of the actuator in front of the flow gain (stator, spool) [rad/s]; ``inf`` for an
        ideal one.
    actuator_damping : float
        Its damping ratio [-].
    control_rate : float
        Controller sample rate ``nu_s`` [Hz].
    delay : float
        Transport delay besides the zero-order hold [s].
    peak_velocity, peak_acceleration, peak_jerk : float
        Peaks of the reference's derivatives over the duty [m/s, m/s^2, m/s^3].
    duty_frequency : float
        Highest frequency of the duty [rad/s] (0: none stated).
    error_tolerance : float
        Tracking error the duty allows [m] (bounds ``lambda^3 e`` in the gain).
    command_limit : float
        Full travel of the command (stator offset) [command units]; ``inf`` when the law's command is not
        bounded in the units of ``flow_gain`` (the valve-flow SMC).
    charge_valves : bool
        The circuit has check valves that connect a chamber to a charge supply (``closed-charged``,
        ``single-rod-pocv``): at each switch one chamber is held at the charge pressure.
    bulk_modulus_range : tuple of float or None
        Least and largest effective modulus of the chambers over the pressures the duty reaches [Pa] (entrained
        air: it grows with pressure); None for a constant modulus (``bulk_modulus``).
    """

    flow_gain: float
    area_a: float
    area_b: float
    volume_a: float
    volume_b: float
    bulk_modulus: float
    mass: float
    viscous: float = 0.0
    spring: float = 0.0
    leakage: float = 0.0
    actuator_bandwidth: float = math.inf
    actuator_damping: float = 1.0
    control_rate: float = 1000.0
    delay: float = 0.0
    peak_velocity: float = 0.0
    peak_acceleration: float = 0.0
    peak_jerk: float = 0.0
    duty_frequency: float = 0.0
    error_tolerance: float = 0.0
    command_limit: float = math.inf
    charge_valves: bool = False
    bulk_modulus_range: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name in ("flow_gain", "area_a", "area_b", "volume_a", "volume_b", "bulk_modulus", "mass", "control_rate"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"linear plant {name} must be positive, got {getattr(self, name)!r}")
        if not self.actuator_bandwidth > 0.0:
            raise ValueError(f"linear plant actuator_bandwidth must be positive, got {self.actuator_bandwidth!r}")
        if not self.command_limit > 0.0:
            raise ValueError(f"linear plant command_limit must be positive, got {self.command_limit!r}")
        if self.bulk_modulus_range is not None and not 0.0 < self.bulk_modulus_range[0] <= self.bulk_modulus_range[1]:
            raise ValueError(
                f"linear plant bulk_modulus_range must be 0 < low <= high, got {self.bulk_modulus_range!r}"
            )

    @property
    def natural_frequency(self) -> float:
        """``w_h = sqrt(B/m (a_a^2/V_a + a_b^2/V_b))`` [rad/s] (Merritt 1967 eq 6-45 for unequal areas)."""
        b, m = self.bulk_modulus, self.mass
        va, vb = self.volume_a / self.area_a**2, self.volume_b / self.area_b**2
        return float(hydraulic_natural_frequency(b, 1.0, m, va, vb))

    @property
    def loaded_chamber_frequency(self) -> float:
        """``min_i sqrt(B a_i^2 / (V_i m))`` [rad/s]: the mode with one chamber held at the charge pressure
        (Merritt 1967 eq 6-45 with the other chamber's stiffness gone), what a check valve leaves at a switch."""
        b, m = self.bulk_modulus, self.mass
        return min(
            float(hydraulic_natural_frequency(b, 1.0, m, self.volume_a / self.area_a**2, math.inf)),
            float(hydraulic_natural_frequency(b, 1.0, m, math.inf, self.volume_b / self.area_b**2)),
        )

    @property
    def velocity_gain(self) -> float:
        """``k_v = k_p / a``, piston speed per unit command at steady state (``a`` the mean area) [m/s]."""
        return self.flow_gain / (0.5 * (self.area_a + self.area_b))

    @property
    def sample_time(self) -> float:
        """``1/nu_s`` [s]."""
        return 1.0 / self.control_rate

    @property
    def hold_delay(self) -> float:
        """Delay of the zero-order hold (half a sample) plus the transport delay [s]."""
        return 0.5 * self.sample_time + self.delay

    def statespace(self) -> tuple[NDArray[np.float64], ...]:
        """Continuous ``(A, B, C)`` from the command to the position (states ``x, v, P_a, P_b`` [+ ``y, y'``]).

        ``m v' = a_a P_a - a_b P_b - b v - k x``, ``(V_a/B) P_a' = Q - a_a v - L (P_a - P_b)``,
        ``(V_b/B) P_b' = -Q + a_b v + L (P_a - P_b)`` (thesis eqs 4-1, 4-3, 4-4 linearised at mid-stroke),
        ``Q = k_p y`` with ``y'' + 2 zeta w y' + w^2 y = w^2 u`` for a second-order actuator (``y = u``
        for an ideal one).
        """
        m, bk = self.mass, self.bulk_modulus
        ca, cb = bk / self.volume_a, bk / self.volume_b
        a4 = np.array(
            [
                [0.0, 1.0, 0.0, 0.0],
                [-self.spring / m, -self.viscous / m, self.area_a / m, -self.area_b / m],
                [0.0, -ca * self.area_a, -ca * self.leakage, ca * self.leakage],
                [0.0, cb * self.area_b, cb * self.leakage, -cb * self.leakage],
            ]
        )
        q = np.array([0.0, 0.0, ca * self.flow_gain, -cb * self.flow_gain])
        if not math.isfinite(self.actuator_bandwidth):
            return a4, q.reshape(4, 1), np.array([[1.0, 0.0, 0.0, 0.0]])
        w, z = self.actuator_bandwidth, self.actuator_damping
        a = np.zeros((6, 6))
        a[:4, :4] = a4
        a[:4, 4] = q
        a[4, 5] = 1.0
        a[5, 4:] = [-(w**2), -2.0 * z * w]
        b = np.zeros((6, 1))
        b[5, 0] = w**2
        c = np.zeros((1, 6))
        c[0, 0] = 1.0
        return a, b, c

    def response(self, omega: NDArray[np.float64], with_delay: bool = True) -> NDArray[np.complex128]:
        """``G(j w)`` from command to position [m per command unit], with the hold delay ``e^(-j w T)``."""
        a, b, c = self.statespace()
        s = 1j * np.asarray(omega, dtype=float)
        resolvent = s[:, None, None] * np.eye(a.shape[0])[None] - a[None]  # (s I - A), one per frequency
        rhs = np.broadcast_to(b.astype(complex), (s.size, *b.shape))
        g = (c[0] @ np.linalg.solve(resolvent, rhs))[..., 0]
        return g * np.exp(-s * self.hold_delay) if with_delay else g


# ------------------------------------------------------------------------------------------------------ SMC
#: What the sliding-mode law leaves out of its model (``vdesign.control.smc`` stator modes): ``"none"``,
#: ``"actuator"`` (the stator, inverted by the law only through filtered differences), ``"actuator-lag"`` (an
#: actuator the law neither models nor inverts, e.g. the valve spool), ``"hydraulics"`` (the hydraulic mode,
#: quasi-static law).
Neglected = Literal["none", "actuator", "actuator-lag", "hydraulics"]


@dataclass(frozen=True)
class SMCGains:
    """Integral SMC gains and the bounds they came from (SI).

    Attributes
    ----------
    lambda_ : float
        ``lambda`` [rad/s].
    gain : float
        ``k`` [m/s^3].
    boundary_layer : float
        ``phi`` [m/s^2].
    bounds : dict
        Each upper bound on ``lambda`` [rad/s] by name (``"sampling"``, ``"delay"``, ``"actuator"`` or
        ``"hydraulics"``).
    binding : str
        The bound that set ``lambda``.
    duty_lambda : float
        ``w_d/0.51``, the least ``lambda`` whose error dynamics pass the duty [rad/s].
    needed : float
        ``k`` the sliding condition needs under the model uncertainty [m/s^3].
    authority : float
        ``b u_max``, the jerk the actuator's full travel gives (:func:`jerk_authority`) [m/s^3].
    """

    lambda_: float
    gain: float
    boundary_layer: float
    bounds: dict[str, float] = field(default_factory=dict)
    binding: str = ""
    duty_lambda: float = 0.0
    needed: float = 0.0
    authority: float = math.inf

    @property
    def duty_ok(self) -> bool:
        """``lambda`` reaches the duty's bandwidth."""
        return self.lambda_ >= self.duty_lambda

    @property
    def robust(self) -> bool:
        """``k`` covers the uncertainty bound and the actuator delivers it (the sliding condition holds, so
        ``|s| <= phi``)."""
        return min(self.gain, self.authority) >= self.needed * (1.0 - GAIN_DIGITS)

    @property
    def precision_bound(self) -> float:
        """``|e| <= 2 phi/lambda^2`` [m] (:func:`precision_bound`): guaranteed when :attr:`robust`."""
        return precision_bound(self.lambda_, self.boundary_layer)

    def warning(self) -> str:
        """One line when the robustness is not guaranteed (the gain below the bound), else empty."""
        if self.robust:
            return ""
        if self.authority < self.needed * (1.0 - GAIN_DIGITS):
            why = f"the actuator's full travel gives {self.authority:.3g}"
            if self.gain > self.authority * (1.0 + GAIN_DIGITS):
                why += f" (the k = {self.gain:.3g} run saturates it)"
        else:
            why = f"k = {self.gain:.3g} is run"
        return (
            f"SMC robustness not guaranteed: k needs {self.needed:.3g} m/s^3, {why}; the precision bound "
            f"{self.precision_bound * 1e3:.3g} mm holds only for an uncertainty inside k"
        )


def precision_bound(lambda_: float, boundary_layer: float) -> float:
    """Guaranteed tracking precision ``|e| <= 2 phi/lambda^2`` of the integral surface [m].

    ``s = (d/dt + lambda)^3 z``, ``z = int(e)``, held in ``|s| <= phi`` bounds ``z`` by ``phi/lambda^3`` and its
    ``i``-th derivative by ``(2 lambda)^i phi/lambda^3`` (Slotine & Li, *Applied Nonlinear Control*, 1991,
    sec. 7.2, eq 7.4 with ``n - 1 = 3``); ``e = z'`` is the first.

    >>> round(precision_bound(10.0, 5.0), 6)  # 2 * 5 / 10^2
    0.1
    """
    if not (lambda_ > 0.0 and boundary_layer > 0.0):
        raise ValueError("precision bound needs a positive lambda and boundary layer")
    return 2.0 * boundary_layer / lambda_**2


def smc_gains(
    plant: LinearPlant,
    neglects: Neglected = "none",
    uncertainty: float = UNCERTAINTY,
    lambda_: float | None = None,
    gain: float | None = None,
) -> SMCGains:
    """``lambda``, ``k`` and ``phi`` of the integral SMC for ``plant`` (module docstring, Slotine & Li ch. 7).

    Parameters
    ----------
    plant : LinearPlant
        The designed plant and duty.
    neglects : {"none", "actuator", "actuator-lag", "hydraulics"}
        The dynamics the law leaves out of its model (they bound ``lambda`` by ``w_R/3``; an actuator the law
        does not invert at all, ``"actuator-lag"``, acts as the delay ``T_A = 2 zeta/w`` of its low-frequency
        phase lag and bounds ``lambda`` by ``1/(3 T_A) = w/(6 zeta)`` as well).
    uncertainty : float
        ``delta``, relative uncertainty of the bulk modulus and of the flow gain [-], in ``[0, 1)``.
    lambda_ : float or None
        A ``lambda`` [rad/s] fixed by the study: ``k`` and ``phi`` follow from it (``binding = "given"``).
    gain : float or None
        A ``k`` [m/s^3] fixed by the study: ``phi`` follows from it (the balance on the gain the law runs),
        ``needed`` and ``authority`` say whether it is a sliding gain.

    Returns
    -------
    SMCGains
    """
    if not 0.0 <= uncertainty < 1.0:
        raise ValueError(f"uncertainty must be in [0, 1), got {uncertainty!r}")
    bounds = {"sampling": plant.control_rate / 5.0, "delay": 1.0 / (3.0 * plant.hold_delay)}
    w_a = plant.actuator_bandwidth
    # with check valves the mode at a switch is the loaded chamber's alone (the other is held at the charge)
    w_h = plant.loaded_chamber_frequency if plant.charge_valves else plant.natural_frequency
    # neglected dynamics: w/3 (Slotine & Li); dynamics the law cancels through its +-delta model: w itself
    if neglects in ("actuator", "actuator-lag"):
        if not math.isfinite(w_a):
            raise ValueError(f"neglects={neglects!r} needs an actuator bandwidth")
        bounds |= {"actuator": w_a / 3.0, "hydraulics": w_h}
        if neglects == "actuator-lag":
            bounds["actuator"] = min(w_a / 3.0, w_a / (6.0 * plant.actuator_damping))
    elif neglects == "hydraulics":
        bounds["hydraulics"] = w_h / 3.0
        if math.isfinite(w_a):
            # commanded through its model x' = k_v y, its rate a filtered difference; a check valve's flow at
            # each switch is outside that model, which then neglects the stator: w_a/3 (Slotine & Li)
            bounds["actuator"] = w_a / (3.0 if plant.charge_valves else 2.0)
    elif neglects == "none":
        bounds["hydraulics"] = w_h
        if math.isfinite(w_a):
            bounds["actuator"] = w_a
    else:
        raise ValueError(f"neglects must be 'none', 'actuator', 'actuator-lag' or 'hydraulics', got {neglects!r}")
    binding = min(bounds, key=bounds.__getitem__)
    lam = bounds[binding]
    if lambda_ is not None:
        if not lambda_ > 0.0:
            raise ValueError(f"lambda must be positive, got {lambda_!r}")
        binding, lam = "given", float(lambda_)
    f_peak = _jerk_model_peak(plant)
    u_peak = plant.peak_jerk + lam**3 * plant.error_tolerance
    d = uncertainty
    eta = ETA * (f_peak + u_peak)  # the reaching margin of s s' <= -eta |s|
    needed = (d * f_peak + ((1.0 + d) ** 2 - 1.0) * (f_peak + u_peak) + eta) / (1.0 - d) ** 2
    if not needed > 0.0:
        raise ValueError("the duty has no motion (zero velocity, jerk and error tolerance): no gain to bound")
    authority = jerk_authority(plant, neglects)
    k = min(needed, authority) if gain is None else float(gain)
    if not k > 0.0:
        raise ValueError(f"SMC gain must be positive, got {gain!r}")
    stator_neglected = neglects == "hydraulics" and plant.charge_valves and math.isfinite(w_a)
    layer = lam / NEGLECTED_STATOR_LAYER if stator_neglected else lam
    return SMCGains(
        lambda_=lam,
        gain=k,
        boundary_layer=balanced_boundary_layer(k, layer, plant.sample_time),
        bounds=bounds,
        binding=binding,
        duty_lambda=plant.duty_frequency / TRIPLE_POLE_BANDWIDTH,
        needed=needed,
        authority=authority,
    )


def balanced_boundary_layer(gain: float, lambda_: float, sample_time: float) -> float:
    """``phi`` [m/s^2]: the balance ``k/phi = lambda`` (Slotine & Li sec. 7.2; ``lambda`` the layer's bandwidth),
    no thinner than the discrete loop holds, ``(k/phi) dt <= LAYER_RATE``.

    >>> balanced_boundary_layer(100.0, 10.0, 1e-3)  # 100/10
    10.0
    >>> balanced_boundary_layer(100.0, 1000.0, 1e-2)  # 100 * 0.01/0.2
    5.0
    """
    return max(gain / lambda_, gain * sample_time / LAYER_RATE)


def jerk_authority(plant: LinearPlant, neglects: Neglected = "none") -> float:
    """``b u_max``, the jerk the actuator's full travel gives the law's model ``x''' = f + b u`` [m/s^3].

    ``b = B k_p (a_a/V_a + a_b/V_b)/m`` when the law models the hydraulics (thesis eq 4-6, the jerk per unit
    offset), ``b = k_v w_a^2`` when it takes them as quasi-static (``x''' = k_v y''`` with the stator's
    ``y'' = w_a^2 (u - y) - 2 zeta w_a y'``, :mod:`vdesign.control.smc`); ``inf`` without a command limit.

    Examples
    --------
    >>> p = LinearPlant(flow_gain=0.1, area_a=1e-3, area_b=1e-3, volume_a=1e-4, volume_b=1e-4,
    ...                 bulk_modulus=1e9, mass=100.0, actuator_bandwidth=100.0, command_limit=2e-3)
    >>> round(jerk_authority(p, "hydraulics"), 6), round(jerk_authority(p, "none"), 6)
    (2000.0, 40000.0)
    """
    if not math.isfinite(plant.command_limit):
        return math.inf
    if neglects == "hydraulics" and math.isfinite(plant.actuator_bandwidth):
        b = plant.velocity_gain * plant.actuator_bandwidth**2
    else:
        a_over_v = plant.area_a / plant.volume_a + plant.area_b / plant.volume_b
        b = _modulus_range(plant)[0] * plant.flow_gain * a_over_v / plant.mass  # the softest the duty reaches
    return b * plant.command_limit


def _modulus_range(plant: LinearPlant) -> tuple[float, float]:
    """Least and largest effective modulus over the duty [Pa] (``bulk_modulus`` twice when it is constant)."""
    rng = plant.bulk_modulus_range
    return (plant.bulk_modulus, plant.bulk_modulus) if rng is None else (float(rng[0]), float(rng[1]))


def _jerk_model_peak(plant: LinearPlant) -> float:
    """Peak ``|f|`` of ``x''' = f + b y`` over the duty (:func:`vdesign.plants.pump_cylinder.jerk_model`, each
    term at its peak, ``B`` the stiffest the duty reaches):
    ``[c_h v + L dP (B a_a/V_a + B a_b/V_b) + b_p alpha + k v]/m`` [m/s^3]."""
    m, bk = plant.mass, _modulus_range(plant)[1]
    stiffness = bk * (plant.area_a**2 / plant.volume_a + plant.area_b**2 / plant.volume_b)
    area = 0.5 * (plant.area_a + plant.area_b)
    dp = (m * plant.peak_acceleration + plant.viscous * plant.peak_velocity) / area
    leak = plant.leakage * dp * bk * (plant.area_a / plant.volume_a + plant.area_b / plant.volume_b)
    return ((stiffness + plant.spring) * plant.peak_velocity + leak + plant.viscous * plant.peak_acceleration) / m


# ------------------------------------------------------------------------------------------------ PID / Smith
@dataclass(frozen=True)
class PIDGains:
    """PI(D) gains (SI) and the margins of the tuned loop.

    Attributes
    ----------
    kp, ki, kd : float
        [command per m], [command per m s], [command s per m].
    crossover : float
        Gain crossover ``w_c`` [rad/s].
    phase_margin : float
        [deg].
    gain_margin : float
        [-] (``inf`` when the phase never crosses -180 deg).
    """

    kp: float
    ki: float
    kd: float
    crossover: float
    phase_margin: float
    gain_margin: float


@dataclass(frozen=True)
class SmithGains:
    """Smith-PID gains: the PI law and the eq 3-3 model ``K e^(-L s)/(s (s + p))`` it predicts with.

    Attributes
    ----------
    pid : PIDGains
        The PI law, margins of the predictor loop on the true plant.
    model_gain : float
        ``K`` [m/s^2 per command unit].
    model_pole : float
        ``p`` [1/s].
    model_delay : float
        ``L`` [s], a whole number of samples.
    """

    pid: PIDGains
    model_gain: float
    model_pole: float
    model_delay: float


def loop_margins(omega: NDArray[np.float64], loop: NDArray[np.complex128]) -> tuple[float, float]:
    """Phase margin [deg] and gain margin [-] of an open loop sampled at increasing ``omega``.

    Every gain crossing counts (the worst is returned), as does every -180 deg crossing of the unwrapped
    phase; a loop that never reaches unit gain has an infinite phase margin.

    Examples
    --------
    >>> w = np.logspace(-2, 3, 4000)
    >>> pm, gm = loop_margins(w, 1.0 / (1j * w * (1j * w + 1.0)))  # 1/(s(s+1)): w_c = 0.786, PM = 51.8 deg
    >>> round(pm, 1), gm
    (51.8, inf)
    """
    mag = np.abs(loop)
    phase = np.unwrap(np.angle(loop))
    pm = math.inf
    for k in np.flatnonzero(np.diff(np.sign(mag - 1.0)) != 0):
        t = (1.0 - mag[k]) / (mag[k + 1] - mag[k])
        ph = phase[k] + t * (phase[k + 1] - phase[k])
        pm = min(pm, math.degrees(ph) + 180.0 - 360.0 * math.floor((math.degrees(ph) + 180.0) / 360.0 + 0.5))
    gm = math.inf
    q = (phase + math.pi) / (2.0 * math.pi)  # integer where the phase is -180 deg (mod 360)
    for k in np.flatnonzero(np.floor(q[1:]) != np.floor(q[:-1])):
        n = max(math.floor(q[k]), math.floor(q[k + 1]))
        t = (n - q[k]) / (q[k + 1] - q[k])
        m = mag[k] + t * (mag[k + 1] - mag[k])
        gm = min(gm, 1.0 / m if m > 0 else math.inf)
    return pm, gm


def _pade(delay: float, order: int = 3) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Numerator and denominator (highest power first) of the ``order`` Pade approximant of ``e^(-delay s)``."""
    k = np.arange(order + 1)
    fact = np.array([math.factorial(i) for i in range(2 * order + 1)])
    c = fact[2 * order - k] * fact[order] / (fact[2 * order] * fact[k] * fact[order - k])
    num = c * (-delay) ** k
    den = c * delay**k
    return num[::-1], den[::-1]


def _closed_loop_stable(plant: LinearPlant, num_c: NDArray, den_c: NDArray, smith: Any = None) -> bool:
    """All closed-loop poles in the open left half plane (delay as a 3rd-order Pade approximant)."""
    a, b, c = plant.statespace()
    # plant transfer function numerator / denominator from the state space
    den_p = np.poly(a)
    num_p = _tf_num(a, b, c)
    pn, pd = _pade(plant.hold_delay)
    num_l = np.polymul(np.polymul(num_c, num_p), pn)
    den_l = np.polymul(np.polymul(den_c, den_p), pd)
    if smith is not None:
        # C_eff = C / (1 + C G_m (1 - e^(-L s))): with G_m = K/(s(s+p)) and the model delay as Pade
        kk, pp, ll = smith
        gm_num, gm_den = np.array([kk]), np.array([1.0, pp, 0.0])
        mn, md = _pade(ll) if ll > 0 else (np.array([1.0]), np.array([1.0]))
        one_minus = np.polysub(md, mn)  # (1 - e^-Ls) = (md - mn)/md
        extra_num = np.polymul(np.polymul(num_c, gm_num), one_minus)
        extra_den = np.polymul(np.polymul(den_c, gm_den), md)
        # C_eff = num_c/den_c / (1 + extra_num/extra_den) = num_c extra_den / (den_c (extra_den + extra_num))
        num_ce = np.polymul(num_c, extra_den)
        den_ce = np.polymul(den_c, np.polyadd(extra_den, extra_num))
        num_l = np.polymul(np.polymul(num_ce, num_p), pn)
        den_l = np.polymul(np.polymul(den_ce, den_p), pd)
    poles = np.roots(np.polyadd(den_l, num_l))
    scale = max(plant.natural_frequency, plant.control_rate)
    return bool(np.all(poles.real < 1e-9 * scale))


def _tf_num(a: NDArray, b: NDArray, c: NDArray) -> NDArray:
    """Numerator of ``c (sI - a)^-1 b`` (``det(sI - a + b c) - det(sI - a)``, single input and output)."""
    return np.real(np.polysub(np.poly(a - b @ c), np.poly(a)))


def _grid(plant: LinearPlant) -> NDArray[np.float64]:
    """Frequencies of the margin checks [rad/s]: six decades below the Nyquist frequency, and up to ten times a
    hydraulic or actuator mode above it (a resonance beyond Nyquist still crosses unit gain)."""
    nyquist = math.pi * plant.control_rate
    modes = [w for w in (plant.natural_frequency, plant.actuator_bandwidth) if math.isfinite(w)]
    top = max([nyquist] + [10.0 * w for w in modes])
    return np.logspace(math.log10(nyquist) - 6.0, math.log10(top), 3000 + int(500 * math.log10(top / nyquist)))


def _search(plant: LinearPlant, model: NDArray[np.complex128], smith: Any, phase_margin: float) -> PIDGains:
    """The largest crossover of the PI law on ``model`` whose true loop keeps the margins (module docstring)."""
    w = _grid(plant)
    g_true = plant.response(w)
    s = 1j * w
    peak = float(np.nanmax(np.abs(model)))
    best: PIDGains | None = None
    for wc_index in range(len(w) - 1, 0, -10):
        wc = w[wc_index]
        wi = wc / INTEGRAL_RATIO
        c0 = 1.0 + wi / s
        gain_at_wc = abs(model[wc_index] * c0[wc_index])
        if not (math.isfinite(gain_at_wc) and gain_at_wc > 1e-12 * peak):
            continue
        kp = 1.0 / gain_at_wc
        ctl = kp * c0
        if smith is not None:
            kk, pp, ll = smith
            gm0 = kk / (s * (s + pp))
            ctl = ctl / (1.0 + ctl * gm0 * (1.0 - np.exp(-s * ll)))
        pm, gm = loop_margins(w, ctl * g_true)
        if pm >= phase_margin and gm >= GAIN_MARGIN:
            num_c, den_c = np.array([kp, kp * wi]), np.array([1.0, 0.0])
            if _closed_loop_stable(plant, num_c, den_c, smith):
                best = PIDGains(kp=kp, ki=kp * wi, kd=0.0, crossover=wc, phase_margin=pm, gain_margin=gm)
                break
    if best is None:
        raise ValueError(f"no PI crossover keeps {phase_margin:g} deg phase margin on this plant")
    return best


def pid_gains(plant: LinearPlant, phase_margin: float = PHASE_MARGIN_DEG) -> PIDGains:
    """PI gains for ``plant`` by loop shaping with phase margin >= ``phase_margin`` (module docstring).

    Parameters
    ----------
    plant : LinearPlant or SampledPlant
        The designed plant, or a plant as the sampled loop sees it (:class:`SampledPlant`: the search runs on
        the exact discrete loop).
    phase_margin : float
        Least phase margin [deg].

    Returns
    -------
    PIDGains
    """
    if isinstance(plant, SampledPlant):
        return _sampled_search(plant, plant.response(_sampled_grid(plant)), None, phase_margin)
    w = _grid(plant)
    return _search(plant, plant.response(w), None, phase_margin)


def smith_gains(plant: LinearPlant, phase_margin: float = PHASE_MARGIN_DEG) -> SmithGains:
    """Smith-PID for ``plant``: the eq 3-3 model fitted to it and the PI law designed on it (module docstring).

    Returns
    -------
    SmithGains
    """
    if isinstance(plant, SampledPlant):
        return _sampled_smith(plant, phase_margin)
    w_low = 1e-4 * min(plant.natural_frequency, plant.actuator_bandwidth, plant.control_rate)
    g = plant.response(np.array([w_low]), with_delay=False)[0] * 1j * w_low  # velocity response at low frequency
    k_v = abs(g)
    tau = max(-float(np.angle(g)) / w_low, 0.5 * plant.sample_time)
    pole = 1.0 / tau
    delay = plant.sample_time * round(plant.hold_delay / plant.sample_time)
    w = _grid(plant)
    s = 1j * w
    model = k_v * pole / (s * (s + pole))
    pid = _search(plant, model, (k_v * pole, pole, delay), phase_margin)
    return SmithGains(pid=pid, model_gain=k_v * pole, model_pole=pole, model_delay=delay)


# ------------------------------------------------------------------------------------- sampled loops (exact)
@dataclass(frozen=True)
class SampledPlant:
    """A plant as the discrete control loop sees it: ``x_{k+1} = A x_k + B u_k``, measurement ``y_k = C x_k``.

    ``u_k`` is the command computed from ``y_k`` and held over the next period (:mod:`vdesign.simulation`), so
    ``C (zI - A)^-1 B`` is the loop's exact plant, hold and delay line included. Built by
    :func:`delayed_plant` (thesis eq 3-3), :func:`discrete_plant` (an identified state-space model),
    :func:`sampled_plant` (a :class:`LinearPlant`) and :func:`velocity_loop` (the velocity a loop measures).

    Parameters
    ----------
    a, b, c : ndarray
        ``(n, n)``, ``(n, 1)``, ``(1, n)``.
    control_rate : float
        ``nu_s`` [Hz].
    continuous : tuple of ndarray or None
        ``(A, B, C)`` of the continuous plant before sampling, without its delay (what a Smith predictor's
        eq 3-3 model is fitted to); ``None`` for a plant identified in discrete time.
    delay_samples : int
        Whole control periods of transport delay in ``a``, ``b`` (the Smith model's delay).
    """

    a: NDArray[np.float64]
    b: NDArray[np.float64]
    c: NDArray[np.float64]
    control_rate: float
    continuous: tuple[NDArray[np.float64], ...] | None = None
    delay_samples: int = 0

    @property
    def sample_time(self) -> float:
        """``1/nu_s`` [s]."""
        return 1.0 / self.control_rate

    def response(self, omega: NDArray[np.float64]) -> NDArray[np.complex128]:
        """``C (z I - A)^-1 B`` at ``z = e^(j w T)`` [measurement per command unit]."""
        return _discrete_response(self.a, self.b, self.c, np.asarray(omega, dtype=float) * self.sample_time)


def _discrete_response(a: NDArray, b: NDArray, c: NDArray, theta: NDArray) -> NDArray[np.complex128]:
    """``c (z I - a)^-1 b`` at ``z = e^(j theta)``."""
    z = np.exp(1j * theta)
    resolvent = z[:, None, None] * np.eye(a.shape[0])[None] - a[None]
    rhs = np.broadcast_to(b.astype(complex), (z.size, *b.shape))
    return (c[0] @ np.linalg.solve(resolvent, rhs))[..., 0]


def _zoh(a: NDArray, b: NDArray, dt: float) -> tuple[NDArray, NDArray]:
    """Exact zero-order-hold ``(A_d, B_d)`` (matrix exponential of the augmented matrix, Franklin, Powell &
    Workman, *Digital Control of Dynamic Systems*, 3rd ed., sec. 4.3.3)."""
    from scipy.linalg import expm

    n = a.shape[0]
    m = np.zeros((n + 1, n + 1))
    m[:n, :n], m[:n, n] = a, b[:, 0]
    e = expm(m * dt)
    return e[:n, :n], e[:n, n : n + 1]


def sampled_plant(a: NDArray, b: NDArray, c: NDArray, control_rate: float, delay: float = 0.0) -> SampledPlant:
    """The continuous plant ``(A, B, C)`` with an input delay, sampled exactly: zero-order hold, then a line of
    ``round(delay nu_s)`` samples (what :mod:`vdesign.simulation` applies).

    Examples
    --------
    >>> p = sampled_plant(np.array([[0.0]]), np.array([[2.0]]), np.array([[1.0]]), 100.0, delay=0.03)
    >>> p.delay_samples, p.a.shape  # an integrator behind a 3-sample line
    (3, (4, 4))
    """
    a, b, c = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (a, b, c))
    dt = 1.0 / control_rate
    ad, bd = _zoh(a, b.reshape(-1, 1), dt)
    n, d = ad.shape[0], int(round(delay * control_rate))
    if d == 0:
        return SampledPlant(ad, bd, c.reshape(1, -1), control_rate, (a, b.reshape(-1, 1), c.reshape(1, -1)), 0)
    # states [x, u_{k-1} ... u_{k-d}]: the plant is driven by the oldest command of the line
    big = np.zeros((n + d, n + d))
    big[:n, :n] = ad
    big[:n, n + d - 1] = bd[:, 0]
    for i in range(1, d):
        big[n + i, n + i - 1] = 1.0
    bb = np.zeros((n + d, 1))
    bb[n, 0] = 1.0
    cc = np.hstack([c.reshape(1, -1), np.zeros((1, d))])
    return SampledPlant(big, bb, cc, control_rate, (a, b.reshape(-1, 1), c.reshape(1, -1)), d)


def delayed_plant(gain: float, pole: float, delay: float, control_rate: float) -> SampledPlant:
    """Thesis eq 3-3, ``K e^(-L s)/(s (s + p))``, sampled (:func:`sampled_plant`)."""
    a = np.array([[0.0, 1.0], [0.0, -pole]])
    return sampled_plant(a, np.array([[0.0], [gain]]), np.array([[1.0, 0.0]]), control_rate, delay)


def discrete_plant(a: NDArray, b: NDArray, c: NDArray, d: NDArray, sample_time: float) -> SampledPlant:
    """An identified discrete model ``x_{k+1} = A x_k + B u_k``, ``y_k = C x_k + D u_{k-1}`` (one input, the
    tracked output row): the simulator measures ``y`` with the command held from the previous sample, so the
    feedthrough ``D`` enters through a state that holds ``u_{k-1}``."""
    a, b = np.atleast_2d(np.asarray(a, dtype=float)), np.asarray(b, dtype=float).reshape(-1, 1)
    c, feedthrough = np.asarray(c, dtype=float).reshape(1, -1), float(np.asarray(d, dtype=float).reshape(-1)[0])
    n = a.shape[0]
    if feedthrough == 0.0:
        return SampledPlant(a, b, c, 1.0 / sample_time)
    big = np.zeros((n + 1, n + 1))
    big[:n, :n] = a
    bb = np.vstack([b, [[1.0]]])
    return SampledPlant(big, bb, np.hstack([c, [[feedthrough]]]), 1.0 / sample_time)


def velocity_loop(plant: SampledPlant, cutoff: float, order: int) -> SampledPlant:
    """The velocity a :class:`vdesign.control.velocity.VelocityPID` measures on ``plant``: the one-sample
    difference ``(y_k - y_{k-1})/T`` through its Butterworth low-pass (the controller's own coefficients,
    :func:`vdesign.control.velocity.lowpass_coefficients`), as a :class:`SampledPlant` [m/s per command unit].

    Examples
    --------
    >>> p = velocity_loop(delayed_plant(10.0, 5.0, 0.0, 100.0), cutoff=10.0, order=1)
    >>> w = np.array([1e-3])
    >>> round(float(abs(p.response(w)[0])), 3)  # velocity gain K/p of K/(s (s + p)) at low frequency
    2.0
    """
    from vdesign.control.velocity import lowpass_coefficients

    dt = plant.sample_time
    fb, fa = lowpass_coefficients(order, cutoff, dt)
    n = plant.a.shape[0]
    # states [x, y_{k-1}, z_0 .. z_{order-1}] (the filter's transposed direct form II, as VelocityPID runs it)
    size = n + 1 + order
    big = np.zeros((size, size))
    big[:n, :n] = plant.a
    big[n, :n] = plant.c[0]  # y_k becomes the previous reading
    raw = np.zeros(size)  # v_raw_k = (y_k - y_{k-1})/T as a row over the states
    raw[:n], raw[n] = plant.c[0] / dt, -1.0 / dt
    out = fb[0] * raw
    out[n + 1] += 1.0  # v_k = b0 v_raw + z_0
    for i in range(order):
        row = fb[i + 1] * raw - fa[i + 1] * out
        if i + 1 < order:
            row[n + 2 + i] += 1.0
        big[n + 1 + i] = row
    bb = np.zeros((size, 1))
    bb[:n] = plant.b
    return SampledPlant(big, bb, out.reshape(1, -1), plant.control_rate, None, plant.delay_samples)


def _sampled_smith(plant: SampledPlant, phase_margin: float) -> SmithGains:
    """:func:`smith_gains` on a sampled plant: the eq 3-3 model fitted to its continuous form as
    :func:`smith_gains` fits it, sampled as :class:`vdesign.control.smith.SmithPID` runs it (zero-order hold),
    its delay the plant's delay line."""
    from vdesign.control.smith import zoh_double_integrator_lag

    if plant.continuous is None:
        msg = "a Smith predictor's eq 3-3 model is fitted to a continuous plant with a separate delay; an "
        raise ValueError(msg + 'identified discrete model has none: give the gains and the model (tuning = "given")')
    a, b, c = plant.continuous
    modes = [abs(v) for v in np.linalg.eigvals(a) if abs(v) > 0.0]
    w_low = 1e-4 * min([*modes, plant.control_rate])
    g = (c[0] @ np.linalg.solve(1j * w_low * np.eye(a.shape[0]) - a, b.astype(complex)))[0] * 1j * w_low
    k_v = abs(g)
    pole = 1.0 / max(-float(np.angle(g)) / w_low, 0.5 * plant.sample_time)
    am, bm = zoh_double_integrator_lag(k_v * pole, pole, plant.sample_time)
    smith = (am, bm, plant.delay_samples)
    w = _sampled_grid(plant)
    model = _discrete_response(am, bm.reshape(-1, 1), np.array([[1.0, 0.0]]), w * plant.sample_time)
    pid = _sampled_search(plant, model, smith, phase_margin)
    return SmithGains(
        pid=pid, model_gain=k_v * pole, model_pole=pole, model_delay=plant.delay_samples * plant.sample_time
    )


def _sampled_grid(plant: SampledPlant) -> NDArray[np.float64]:
    """Six decades below the Nyquist frequency up to just under it [rad/s] (a sampled loop's whole band)."""
    nyquist = math.pi * plant.control_rate
    return np.logspace(math.log10(nyquist) - 6.0, math.log10(0.999 * nyquist), 3000)


def _pi_smith_controller(kp: float, ki: float, dt: float, smith: Any) -> tuple[NDArray, ...]:
    """``(A_q, B_q, C_q, D_q)`` of the discrete PI (``I_{k+1} = I_k + T e_k``, ``u = kp e + ki I``, as
    :func:`vdesign.control.pid.pid_terms` runs it) from the measurement ``y`` to ``u`` with ``r = 0``, with the
    Smith predictor's model and delay line when ``smith = (A_m, B_m, n)`` (:class:`vdesign.control.smith.SmithPID`)."""
    if smith is None:
        return np.array([[1.0]]), np.array([[-dt]]), np.array([[ki]]), np.array([[-kp]])
    am, bm, n = smith
    size = 1 + 2 + n
    # e = -(y + x_m - x_m delayed); states [I, x_m, v_m, line oldest .. newest]
    e_row = np.zeros(size)
    e_row[1] = -1.0
    if n > 0:
        e_row[3] = 1.0
    else:
        e_row[1] = 0.0
    u_row = kp * e_row
    u_row[0] += ki
    aq = np.zeros((size, size))
    aq[0] = e_row * dt
    aq[0, 0] += 1.0
    aq[1:3, 1:3] = am
    aq[1:3] += np.outer(bm, u_row)
    for i in range(n - 1):
        aq[3 + i, 4 + i] = 1.0
    if n > 0:
        aq[3 + n - 1, 1] = 1.0
    bq = np.zeros((size, 1))
    bq[0, 0] = -dt
    bq[1:3, 0] = -kp * bm
    return aq, bq, u_row.reshape(1, -1), np.array([[-kp]])


def _sampled_poles(plant: SampledPlant, kp: float, ki: float, smith: Any) -> NDArray[np.complex128]:
    """Poles of the sampled closed loop: the plant with the PI (and Smith predictor) of
    :func:`_pi_smith_controller` in its feedback."""
    aq, bq, cq, dq = _pi_smith_controller(kp, ki, plant.sample_time, smith)
    a, b, c = plant.a, plant.b, plant.c
    top = np.hstack([a + b @ dq @ c, b @ cq])
    bottom = np.hstack([bq @ c, aq])
    return np.linalg.eigvals(np.vstack([top, bottom]))


def _sampled_stable(plant: SampledPlant, kp: float, ki: float, smith: Any) -> bool:
    """All poles of the sampled closed loop inside the unit circle (exact: no Pade, no hold approximation),
    but the open loop's integrators the feedback cannot move.

    A pole at ``z = 1`` that stays there when the loop gain doubles is a mode the loop neither sees nor drives
    (unobservable from the measurement or uncontrollable by the command, the PBH test; Kailath, *Linear
    Systems*, 1980, sec. 2.4): a constant, not a growing error. Such are the sum of the chamber pressures of an
    equal-area cylinder without leakage to the outside, the position behind a measured velocity, the PI's
    integrator against a plant zero at ``z = 1`` (the velocity of a spring-loaded, leaking cylinder, whose
    command must ramp to hold a constant speed), and a Smith predictor's plant-minus-model mode on an
    integrating plant (Normey-Rico & Camacho, *Control of Dead-time Processes*, 2007, ch. 3: the exact model
    cancels it from the reference). They are accepted; every other pole must lie inside the circle.
    """
    poles = _sampled_poles(plant, kp, ki, smith)
    doubled = _sampled_poles(plant, 2.0 * kp, 2.0 * ki, smith)
    near = np.abs(poles - 1.0) < 1e-7
    open_loop = int(np.sum(np.abs(np.linalg.eigvals(plant.a) - 1.0) < 1e-9)) + 1 + (smith is not None)
    fixed = min(int(np.sum(near)), int(np.sum(np.abs(doubled - 1.0) < 1e-7)), open_loop)
    keep = np.ones(poles.size, dtype=bool)
    keep[np.argsort(np.abs(poles - 1.0))[:fixed]] = False
    return bool(np.max(np.abs(poles[keep]), initial=0.0) < 1.0 - 1e-9)


def _sampled_search(plant: SampledPlant, model: NDArray, smith: Any, phase_margin: float) -> PIDGains:
    """:func:`_search` on the sampled loop: the PI law with its discrete integral, margins on ``z = e^(j w T)``
    up to the Nyquist frequency and the closed loop's poles inside the unit circle.

    When no crossover keeps the margins with the integral corner a decade below it, the search is repeated with
    the corner a decade above it, ``w_i = 10 w_c``: an integral-dominated law, what a plant whose gain does not
    fall at the crossover needs (the velocity of a cylinder fed by a flow source is flat up to its hydraulic
    mode, so ``k_p = 1/|G|`` would keep ``|L| = 1`` up to the resonance; the flow loops of Astrom & Hagglund
    2006, ch. 4, small ``k_p`` and fast integral action)."""
    w = _sampled_grid(plant)
    dt = plant.sample_time
    z = np.exp(1j * w * dt)
    g_true = plant.response(w)
    integral = dt / (z - 1.0)
    peak = float(np.nanmax(np.abs(model)))
    if smith is not None:
        am, bm, n = smith
        g_model = _discrete_response(am, bm.reshape(-1, 1), np.array([[1.0, 0.0]]), w * dt)
    for ratio in (1.0 / INTEGRAL_RATIO, INTEGRAL_RATIO):
        for wc_index in range(len(w) - 1, 0, -10):
            wc = w[wc_index]
            wi = wc * ratio
            c0 = 1.0 + wi * integral
            gain_at_wc = abs(model[wc_index] * c0[wc_index])
            if not (math.isfinite(gain_at_wc) and gain_at_wc > 1e-12 * peak):
                continue
            kp = 1.0 / gain_at_wc
            ctl = kp * c0
            if smith is not None:
                ctl = ctl / (1.0 + ctl * g_model * (1.0 - z ** (-n)))
            pm, gm = loop_margins(w, ctl * g_true)
            if pm >= phase_margin and gm >= GAIN_MARGIN and _sampled_stable(plant, kp, kp * wi, smith):
                return PIDGains(kp=kp, ki=kp * wi, kd=0.0, crossover=wc, phase_margin=pm, gain_margin=gm)
    raise ValueError(f"no PI crossover keeps {phase_margin:g} deg phase margin and a stable loop on this plant")


# ------------------------------------------------------------------------------------------------ reporting
def controller_gains(controller: Any) -> dict[str, float]:
    """The gains a controller runs with, SI, keyed by ``[controller]`` key (``lambda``, ``gain``, ``kp``...).

    Examples
    --------
    >>> from vdesign.control.pid import PID
    >>> controller_gains(PID(kp=2.0, ki=1.0, dt=1e-3))
    {'kp': 2.0, 'ki': 1.0, 'kd': 0.0, 'derivative_filter': 0.01}
    """
    from vdesign.control.pid import PID
    from vdesign.control.smc import SlidingMode
    from vdesign.control.smith import SmithPID
    from vdesign.control.velocity import VelocityPID

    controller = getattr(controller, "inner", controller)  # a law behind an actuator drive (control.stepped)
    if isinstance(controller, VelocityPID):
        return {"kp": controller.kp, "ki": controller.ki, "kd": controller.kd, "derivative_filter": controller.tf,
                "error_scale": controller.error_scale, "command_scale": controller.command_scale}  # fmt: skip
    smc = getattr(controller, "smc", controller)
    if isinstance(smc, SlidingMode):
        return {"lambda": smc.lam, "gain": smc.k, "boundary_layer": smc.boundary_layer}
    if isinstance(controller, PID):
        out = {"kp": controller.kp, "ki": controller.ki, "kd": controller.kd, "derivative_filter": controller.tf}
        if isinstance(controller, SmithPID):
            out |= {
                "model_gain": controller.model_gain,
                "model_pole": controller.model_pole,
                "model_delay": controller.model_delay,
            }
        return out
    return {}


#: ``[controller]`` key of a gain -> its ``summary.csv`` column (:mod:`vdesign.glossary`; SI, factor 1).
GAIN_COLUMNS = {
    "lambda": "lambda_rad_s",
    "gain": "smc_gain_m_s3",
    "boundary_layer": "boundary_layer_m_s2",
    "kp": "kp",
    "ki": "ki_1_s",
    "kd": "kd_s",
    "derivative_filter": "derivative_filter_s",
    "model_gain": "model_gain_1_s2",
    "model_pole": "model_pole_1_s",
    "model_delay": "model_delay_s",
    "error_scale": "error_scale_m_s",
    "command_scale": "command_scale",
}


#: ``summary.csv`` columns of an auto-tuned PID loop's margins (:attr:`vdesign.control.pid.PID.margins`).
MARGIN_COLUMNS = ("phase_margin_deg", "gain_margin", "crossover_rad_s")


def robustness_columns(gains: SMCGains | None, max_error: float) -> dict[str, Any]:
    """``verify.csv``/``summary.csv`` columns of a sliding-mode law's guarantee (none for another controller).

    ``smc_gain_needed_m_s3`` (the uncertainty bound on ``k``), ``smc_jerk_authority_m_s3`` (``b u_max``),
    ``smc_robust`` (the gain run covers the bound and the actuator delivers it), ``smc_precision_bound_mm``
    (``2 phi/lambda^2``) and ``smc_within_bound`` (the measured peak error ``max_error`` [m] within it).

    >>> robustness_columns(SMCGains(lambda_=10.0, gain=100.0, boundary_layer=10.0, needed=50.0), 0.1)
    ... # doctest: +NORMALIZE_WHITESPACE
    {'smc_gain_needed_m_s3': 50.0, 'smc_jerk_authority_m_s3': inf, 'smc_robust': True,
     'smc_precision_bound_mm': 200.0, 'smc_within_bound': True}
    """
    if gains is None:
        return {}
    bound = gains.precision_bound
    return {
        "smc_gain_needed_m_s3": float(gains.needed),
        "smc_jerk_authority_m_s3": float(gains.authority),
        "smc_robust": gains.robust,
        "smc_precision_bound_mm": glossary.to_unit(bound, "_mm"),
        "smc_within_bound": bool(max_error <= bound),
    }


def gain_columns(controller: Any, tuning: str) -> dict[str, Any]:
    """``summary.csv`` columns of the gains a controller runs with, and ``tuning`` (``"auto"``/``"given"``);
    for a PID loop tuned by the rule, the phase and gain margins and the crossover the rule checked.

    Examples
    --------
    >>> from vdesign.control.pid import PID
    >>> gain_columns(PID(kp=2.0, dt=1e-3), "given")
    {'tuning': 'given', 'kp': 2.0, 'ki_1_s': 0.0, 'kd_s': 0.0, 'derivative_filter_s': 0.01}
    """
    gains = controller_gains(controller)
    if not gains:
        return {}
    row = {"tuning": tuning} | {GAIN_COLUMNS[key]: float(value) for key, value in gains.items()}
    margins = getattr(getattr(controller, "inner", controller), "margins", None)
    if margins is not None:  # a loop tuned by vdesign.assemble.auto_gains: the margins its rule checked
        row |= dict(zip(MARGIN_COLUMNS, (float(v) for v in margins), strict=True))
    return row
