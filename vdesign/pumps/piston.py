"""Swashplate axial piston pump (velocity-control paper section 3.1.2, eqs 10-19).

Convention: the velocity-control paper's displacement ``D_p = N A_p R_p tan(a) / pi`` (eq 15) is per **radian** of
shaft turn, so that ``Q = omega D_p`` with ``omega`` in rad/s (eq 16). The shared pump interface reports
displacement per **revolution**, ``2 pi D_p = 2 N A_p R_p tan(a)`` (each piston strokes ``2 R_p tan a``
once per turn). Control ``u`` is the swash angle [rad].

References
----------
Full records, with DOIs where they exist: ``docs/references.md``.

.. [1] *The Velocity Control of the Electro-Hydraulic Servo System*, cited by title: displacement, flow,
   leakage and pressure (eqs 15-19), the swashplate moment (eqs 10-14).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign import glossary
from vdesign.pumps.losses import ideal_torque, mechanical_efficiency, volumetric_efficiency
from vdesign.pumps.piston_block import (
    PistonConstruction,
    PistonLosses,
    PistonLossTorque,
    block_wall,
    piston_loss_torque,
    piston_pump_body,
)
from vdesign.pumps.vane import (
    GeometryError,
    PumpSummary,
    RippleResult,
    _ripple_stats,
    summary_fields,
    symmetric_grid,
)
from vdesign.symbolic import math_for

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "SwashplateParameters",
    "PistonPump",
    "swashplate_pump",
    "piston_displacement",
    "piston_flow",
    "piston_leakage",
    "pump_pressure_rate",
    "swashplate_torque",
    "piston_flow_ripple",
]

TWO_PI = 2.0 * np.pi


def piston_displacement(angle: Any, N: int, A_p: Any, R_p: Any) -> Any:
    """Displacement per radian of shaft turn, ``D_p = N A_p R_p tan(a) / pi`` [m^3/rad].

    Parameters
    ----------
    angle : array_like
        Swash angle ``a`` [rad], signed.
    N : int
        Number of pistons [-].
    A_p : float
        Piston area [m^2].
    R_p : float
        Piston pitch radius [m].

    Returns
    -------
    D_p : array_like
        [m^3/rad]; multiply by ``2 pi`` for m^3/rev.

    Notes
    -----
    velocity-control paper eq 15. Valid for ``|a| < pi/2`` (in practice below about 20 deg).

    Examples
    --------
    >>> D = piston_displacement(np.radians(18.0), 9, np.pi * 0.004**2, 0.02)
    >>> round(float(D) * 2 * np.pi * 1e6, 2)  # cm^3/rev
    5.88
    """
    ns = math_for(angle, A_p, R_p)
    return N * A_p * R_p * ns.tan(angle) / np.pi


def piston_flow(angle: Any, N: int, A_p: Any, R_p: Any, speed: Any) -> Any:
    """Ideal pump flow ``omega_p D_p`` [m^3/s].

    Parameters
    ----------
    angle : array_like
        Swash angle [rad].
    N : int
        Number of pistons [-].
    A_p : float
        Piston area [m^2].
    R_p : float
        Pitch radius [m].
    speed : float
        Shaft speed [rad/s].

    Returns
    -------
    Q : array_like
        Ideal flow [m^3/s].

    Notes
    -----
    velocity-control paper eq 16.

    Examples
    --------
    >>> Q = piston_flow(np.radians(18.0), 9, np.pi * 0.004**2, 0.02, 1000 * 2 * np.pi / 60)
    >>> round(float(Q) * 60e3, 2)  # L/min; the velocity-control paper's PVQ06 gives about 6 L/min at 1000 rpm
    5.88
    """
    return speed * piston_displacement(angle, N, A_p, R_p)


def piston_leakage(p: Any, C_tp: Any) -> Any:
    """Internal plus external leakage ``Q_lp = C_tp p_p`` [m^3/s].

    Parameters
    ----------
    p : array_like
        Pump (delivery) pressure above suction [Pa].
    C_tp : float
        Total leakage coefficient [m^3/(s Pa)].

    Returns
    -------
    Q_l : array_like
        Leakage flow [m^3/s].

    Notes
    -----
    velocity-control paper eq 18, suction pressure taken as zero.

    Examples
    --------
    >>> round(piston_leakage(1e7, 1e-12) * 1e6, 6)  # cm^3/s
    10.0
    """
    return C_tp * p


def pump_pressure_rate(
    p: Any,
    Q_out: Any,
    angle: Any,
    speed: Any,
    N: int,
    A_p: Any,
    R_p: Any,
    C_tp: Any,
    V_p: Any,
    bulk_modulus: Any,
) -> Any:
    """Pressure dynamics of the pump's forward chamber, ``dp_p/dt`` [Pa/s].

    Parameters
    ----------
    p : array_like
        Pump pressure ``p_p`` [Pa].
    Q_out : array_like
        Flow out to the circuit ``Q_p`` [m^3/s].
    angle : array_like
        Swash angle [rad].
    speed : float
        Shaft speed [rad/s].
    N : int
        Number of pistons [-].
    A_p : float
        Piston area [m^2].
    R_p : float
        Pitch radius [m].
    C_tp : float
        Leakage coefficient [m^3/(s Pa)].
    V_p : float
        Volume of the pump forward chamber [m^3].
    bulk_modulus : float
        Effective bulk modulus ``B`` [Pa].

    Returns
    -------
    dp_dt : array_like
        ``B / V_p (omega D_p - C_tp p - Q_p)`` [Pa/s].

    Notes
    -----
    velocity-control paper eq 17 with eqs 16 and 18 substituted (eq 19).

    Examples
    --------
    >>> round(float(pump_pressure_rate(0.0, 0.0, 0.1, 100.0, 9, 5e-5, 0.02, 1e-12, 1e-5, 1e9)) * 1e-9, 3)
    2.874
    """
    q_ideal = piston_flow(angle, N, A_p, R_p, speed)
    return bulk_modulus / V_p * (q_ideal - piston_leakage(p, C_tp) - Q_out)


@dataclass(frozen=True)
class SwashplateParameters:
    """Constants of the swashplate torque model (velocity-control paper eqs 10-14). The paper gives no values.

    Attributes
    ----------
    inertia : float
        ``J_p``, swashplate and yoke inertia [kg m^2].
    coulomb_torque : float
        ``T_fc`` [N m].
    damping : float
        ``B_p`` [N m s/rad].
    pressure_torque_1 : float
        ``K_p1`` [N m/Pa].
    pressure_torque_2 : float
        ``K_p2`` [N m/(Pa rad)].
    barrel_torque_1 : float
        ``S_1`` [N m].
    barrel_torque_2 : float
        ``S_2`` [N m/rad].
    velocity_scale : float, optional
        Rate over which ``sign`` is smoothed to ``tanh(rate / scale)`` [rad/s]; 1e-3 (chosen so the
        smoothing is invisible at stepper-driven rates of 0.1-1 rad/s).
    """

    inertia: float
    coulomb_torque: float
    damping: float
    pressure_torque_1: float
    pressure_torque_2: float
    barrel_torque_1: float
    barrel_torque_2: float
    velocity_scale: float = 1e-3


def swashplate_torque(angle: Any, rate: Any, accel: Any, p: Any, params: SwashplateParameters) -> Any:
    """Torque the swashplate actuator must apply, ``T_d`` [N m].

    Parameters
    ----------
    angle : array_like
        Swash angle ``theta_p`` [rad].
    rate : array_like
        Swash angular velocity [rad/s].
    accel : array_like
        Swash angular acceleration [rad/s^2].
    p : array_like
        Pump pressure [Pa].
    params : SwashplateParameters
        Model constants.

    Returns
    -------
    T_d : array_like
        ``J a'' + S1 + S2 a + sgn(a') T_fc + B_p a' + K_p2 p a - K_p1 p`` [N m].

    Notes
    -----
    velocity-control paper eq 14 (eqs 10-13 combined: friction 11, pressure 12, barrel 13). ``sgn`` is smoothed with
    ``tanh(rate / velocity_scale)`` so the expression is differentiable; stiction is neglected as in
    the paper.

    Examples
    --------
    >>> prm = SwashplateParameters(1e-3, 0.1, 0.01, 1e-7, 1e-7, 0.0, 0.0)
    >>> round(float(swashplate_torque(0.1, 1.0, 0.0, 1e7, prm)), 4)
    -0.79
    """
    ns = math_for(angle, rate, accel, p)
    q = params
    return (
        q.inertia * accel
        + q.barrel_torque_1
        + q.barrel_torque_2 * angle
        + ns.tanh(rate / q.velocity_scale) * q.coulomb_torque
        + q.damping * rate
        + q.pressure_torque_2 * p * angle
        - q.pressure_torque_1 * p
    )


def piston_flow_ripple(angle: float, N: int, A_p: float, R_p: float, speed: float, n_angles: int = 720) -> RippleResult:
    """Kinematic delivered flow of ``N`` pistons over one revolution (numbers only).

    Parameters
    ----------
    angle : float
        Swash angle [rad].
    N : int
        Number of pistons [-].
    A_p : float
        Piston area [m^2].
    R_p : float
        Pitch radius [m].
    speed : float
        Shaft speed [rad/s].
    n_angles : int, optional
        Samples per revolution [-].

    Returns
    -------
    RippleResult
        Angles, flow [m^3/s], peak-to-peak amplitude [%], frequency [Hz].

    Notes
    -----
    Piston ``j`` at shaft angle ``phi_j`` moves at ``omega R_p tan(a) sin(phi_j)`` and delivers while that
    is positive; the mean ``omega N A_p R_p tan(a) / pi`` is velocity-control paper eq 16. Compressibility ignored.

    Examples
    --------
    >>> res = piston_flow_ripple(np.radians(18.0), 9, 5e-5, 0.02, 100.0)
    >>> round(res.amplitude_pct, 1)
    1.5
    """
    phis = np.linspace(0.0, TWO_PI, n_angles, endpoint=False)
    phase = phis[:, None] + TWO_PI * np.arange(N)[None, :] / N
    velocity = speed * R_p * np.tan(angle) * np.sin(phase)
    q = A_p * np.sum(np.maximum(velocity, 0.0), axis=1)
    return _ripple_stats(phis, q, N, speed)


@dataclass(frozen=True)
class PistonPump:
    """A swashplate axial piston pump at a fixed speed; control ``u`` is the swash angle [rad].

    Attributes
    ----------
    piston_count : int
        ``N`` [-].
    piston_area : float
        ``A_p`` [m^2].
    pitch_radius : float
        ``R_p`` [m].
    max_angle : float
        Largest swash angle [rad], ``0 < a < pi/2``.
    speed : float
        Shaft speed [rad/s].
    leakage : float
        ``C_tp`` of velocity-control paper eq 18 [m^3/(s Pa)].
    chamber_volume : float, optional
        Forward chamber volume ``V_p`` for eq 19 [m^3]; 0 when not modelled.
    loss_torque : float, optional
        Constant shaft loss torque [N m] beyond ``losses``; 0 (the velocity-control paper gives no mechanical loss
    model). swashplate : SwashplateParameters or None, optional
        Torque model constants for :meth:`swash_torque`.
    losses : PistonLossTorque or None, optional
        Drag and friction of the pistons, slippers and valve plate
        (:func:`vdesign.pumps.piston_block.piston_loss_torque`); None: no such loss.
    mass : float, optional
        Estimated mass [kg] (:func:`vdesign.pumps.piston_block.piston_pump_body`); NaN when not estimated.

    Examples
    --------
    >>> pump = PistonPump(9, np.pi * 0.004**2, 0.02, np.radians(18.0), 1000 * 2 * np.pi / 60, 1e-12)
    >>> round(float(pump.displacement(pump.max_control)) * 1e6, 2)
    5.88
    """

    piston_count: int
    piston_area: float
    pitch_radius: float
    max_angle: float
    speed: float
    leakage: float
    chamber_volume: float = 0.0
    loss_torque: float = 0.0
    swashplate: SwashplateParameters | None = None
    losses: PistonLossTorque | None = None
    mass: float = float("nan")

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise :class:`GeometryError` naming the first violated rule."""
        N = self.piston_count
        if isinstance(N, bool) or not isinstance(N, int | np.integer):
            raise GeometryError(f"piston_count must be an integer, got {N!r}")
        if N < 1:
            raise GeometryError(f"piston_count must be at least 1, got {N}")
        for name in ("piston_area", "pitch_radius"):
            if not getattr(self, name) > 0.0:
                raise GeometryError(f"{name} must be positive, got {getattr(self, name)!r}")
        if not 0.0 < self.max_angle < np.pi / 2:
            raise GeometryError(f"max_angle must lie in (0, pi/2) rad, got {self.max_angle!r}")
        if self.leakage < 0.0 or self.chamber_volume < 0.0 or self.loss_torque < 0.0:
            raise GeometryError("leakage, chamber_volume and loss_torque must be >= 0")
        if self.losses is not None and not min(float(self.losses.drag), float(self.losses.friction),
                                               float(self.losses.friction_slope)) >= 0.0:  # fmt: skip
            raise GeometryError("the loss torque terms must be >= 0")
        if N >= 2:  # the bores sit on the pitch circle: neighbours must not overlap (pumps.piston_block)
            from vdesign.pumps.piston_block import bore_ligament

            d = float(np.sqrt(4.0 * self.piston_area / np.pi))
            if not float(bore_ligament(d, self.pitch_radius, int(N))) > 0.0:
                chord = 2.0 * self.pitch_radius * np.sin(np.pi / int(N))
                raise GeometryError(
                    f"piston_diameter {d * 1e3:.4g} mm is not less than the {chord * 1e3:.4g} mm between "
                    f"neighbouring bore centres (2 R sin(pi/N), R = {self.pitch_radius * 1e3:.4g} mm, N = {N}): "
                    "the bores overlap"
                )

    @property
    def max_control(self) -> float:
        """Largest swash angle [rad]."""
        return self.max_angle

    def displacement(self, u: Any) -> Any:
        """Displacement per revolution at swash angle ``u`` [rad] -> [m^3/rev] (``2 pi`` x velocity-control paper eq
        15)."""
        return TWO_PI * piston_displacement(u, self.piston_count, self.piston_area, self.pitch_radius)

    def pump_constant(self) -> float:
        """``dQ/da`` at zero angle, ``omega N A_p R_p / pi`` [m^3/s per rad] (derivative of velocity-control paper eq
        16)."""
        return float(self.speed * self.piston_count * self.piston_area * self.pitch_radius / np.pi)

    def ideal_flow(self, u: Any) -> Any:
        """velocity-control paper eq 16 [m^3/s]."""
        return piston_flow(u, self.piston_count, self.piston_area, self.pitch_radius, self.speed)

    def leakage_coefficient(self) -> float:
        """``C_tp`` [m^3/(s Pa)] (velocity-control paper eq 18)."""
        return float(self.leakage)

    def net_flow(self, u: Any, dp: Any) -> Any:
        """``Q_i - C_tp dp`` [m^3/s] (velocity-control paper eq 19 at steady state)."""
        return self.ideal_flow(u) - piston_leakage(dp, self.leakage)

    def pressure_rate(self, p: Any, Q_out: Any, u: Any, bulk_modulus: Any) -> Any:
        """velocity-control paper eq 19 with this pump's constants [Pa/s]; needs ``chamber_volume > 0``."""
        if self.chamber_volume <= 0.0:
            raise GeometryError("chamber_volume must be positive to evaluate the pressure dynamics")
        return pump_pressure_rate(
            p,
            Q_out,
            u,
            self.speed,
            self.piston_count,
            self.piston_area,
            self.pitch_radius,
            self.leakage,
            self.chamber_volume,
            bulk_modulus,
        )

    def swash_torque(self, u: Any, rate: Any, accel: Any, p: Any) -> Any:
        """velocity-control paper eq 14 [N m]; needs ``swashplate`` parameters."""
        if self.swashplate is None:
            raise GeometryError("swashplate parameters are required for the swash torque model")
        return swashplate_torque(u, rate, accel, p, self.swashplate)

    def loss(self, dp: Any) -> Any:
        """Shaft loss torque at the pressure difference ``dp`` [Pa]: ``loss_torque`` plus ``losses.total(dp)`` [N m]."""
        return self.loss_torque + (self.losses.total(dp) if self.losses is not None else 0.0 * dp)

    def shaft_torque(self, u: Any, dp: Any) -> Any:
        """``D dp / (2 pi) + loss(dp)`` [N m]."""
        return ideal_torque(self.displacement(u), dp) + self.loss(dp)

    def volumetric_efficiency(self, u: Any, dp: Any) -> Any:
        """Net over ideal flow in pumping [-]."""
        return volumetric_efficiency(self.ideal_flow(u), self.leakage, dp)

    def mechanical_efficiency(self, u: Any, dp: Any) -> Any:
        """Ideal over actual shaft torque in pumping [-]."""
        return mechanical_efficiency(ideal_torque(self.displacement(u), dp), self.loss(dp))

    def ripple(self, u: float, n_angles: int = 720) -> RippleResult:
        """Kinematic flow ripple at swash angle ``u`` [rad]."""
        return piston_flow_ripple(u, self.piston_count, self.piston_area, self.pitch_radius, self.speed, n_angles)

    def summary(self, rated_pressure: float) -> PumpSummary:
        """Headline numbers at ``rated_pressure`` [Pa] and the largest swash angle (vane-only fields NaN)."""
        u = self.max_angle
        return PumpSummary(**summary_fields(self, u, rated_pressure), mass=float(self.mass))

    def curve(self, rated_pressure: float, n: int = 41) -> pd.DataFrame:
        """Flow versus swash angle: ``swash_angle_deg``, ``flow_L_min``, ``net_flow_L_min``."""
        import pandas as pd

        u = self.max_angle * symmetric_grid(n)
        q = self.ideal_flow(u)
        net = q - self.leakage * rated_pressure * np.sign(u)
        return pd.DataFrame(glossary.to_columns({"swash_angle_deg": u, "flow_L_min": q, "net_flow_L_min": net}))


def swashplate_pump(
    piston_count: int,
    piston_diameter: float,
    pitch_radius: float,
    max_angle: float,
    speed: float,
    leakage: float,
    viscosity: float,
    losses: PistonLosses,
    pressure: float | None,
    shaft_radius: float | None,
    wall_ratio: float,
    block_stress: float,
    construction: PistonConstruction = PistonConstruction(),  # noqa: B008 - frozen, immutable default
) -> PistonPump:
    """A :class:`PistonPump` with the loss torque and mass of its geometry (numbers only).

    Parameters
    ----------
    piston_count : int
        ``N`` [-].
    piston_diameter, pitch_radius : float
        [m].
    max_angle : float
        Largest swash angle [rad].
    speed : float
        Shaft speed [rad/s].
    leakage : float
        ``C_tp`` of velocity-control paper eq 18 [m^3/(s Pa)].
    viscosity : float
        Fluid viscosity [Pa s].
    losses : PistonLosses
        Films, balance ratios and friction coefficients.
    pressure : float or None
        The pressure the body is sized for [Pa] (the port cover and block wall); None: mass not estimated.
    shaft_radius : float or None
        [m]; None: the torsion rule :func:`vdesign.pumps.vane.shaft_radius_for_torque` for the ideal torque at
        full swash and ``pressure``.
    wall_ratio, block_stress : float
        The block wall rule of :func:`vdesign.pumps.piston_block.block_wall` [-, Pa].
    construction : PistonConstruction, optional
        Proportions and materials.

    Returns
    -------
    PistonPump
        ``losses`` from :func:`vdesign.pumps.piston_block.piston_loss_torque` at ``max_angle`` (the upper bound
        the design uses), ``mass`` from :func:`vdesign.pumps.piston_block.piston_pump_body`.

    Examples
    --------
    >>> pump = swashplate_pump(7, 0.01, 0.02, np.radians(17.0), 104.7, 3.4e-13, 0.04, PistonLosses(), 1e7, 0.006,
    ...                        0.2, 100e6)
    >>> bool(0.8 < float(pump.mechanical_efficiency(pump.max_angle, 1e7)) < 1.0), round(pump.mass, 2)
    (True, 4.54)
    """
    from vdesign.pumps.vane import shaft_radius_for_torque

    d, R, a, N = piston_diameter, pitch_radius, max_angle, piston_count
    area = np.pi * d**2 / 4.0
    geometric = PistonPump(N, area, R, a, speed, leakage)  # the geometry check first
    loss = piston_loss_torque(d, R, N, a, speed, viscosity, losses, construction)
    terms = PistonLossTorque(*(float(getattr(loss, f)) for f in PistonLossTorque.__dataclass_fields__))
    mass = float("nan")
    if pressure is not None:
        r_s = (
            shaft_radius
            if shaft_radius is not None
            else float(shaft_radius_for_torque(ideal_torque(geometric.displacement(a), pressure)))
        )
        wall = block_wall(d, pressure, wall_ratio, block_stress)
        body = piston_pump_body(d, R, N, a, pressure, r_s, wall, construction, losses.slipper_balance)
        mass = float(body.mass)
    return PistonPump(N, area, R, a, speed, leakage, losses=terms, mass=mass)
