"""Drive sizing: the shaft torque and power a pump asks of its electric motor, and a motor that gives it.

The pump turns at the constant speed ``omega`` of the requirement. Its shaft torque over the duty cycle is the
plant's shaft-torque model (:class:`vdesign.plants.pump_cylinder.PumpTorque`, :func:`vdesign.actuator.shaft_torque`)
on the demanded motion: ``T_k = Q_pump,k dp_k / omega + T_loss(dp_k)`` with ``dp_k`` the pressure difference that
holds the whole load (mass, friction, spring with preload, constant force, profiles: :mod:`vdesign.hydraulics.load`)
with the circuit's charge on the low side, and ``Q_pump`` the loaded chamber's flow plus the leakage the pump makes
up (:func:`vdesign.actuator.duty_shaft_torques`). For a vane design the loss torque is drag, vane-tip friction and
seal (:func:`vdesign.sizing.problem.duty_shaft_power`, the terms the design's input energy sums); for a study's
pump it is the plant's :class:`PumpTorque` of that pump (vane or piston: whatever losses the pump model provides).
At the pressure limit the pump delivers its full flow against ``p_max``: ``T_lim = Q_ideal p_max / omega +
T_loss(p_max)``.

A motor (a row of a catalogue CSV, :func:`vdesign.sizing.motors.load_motors`) suits the pump when (standard servo
sizing, e.g. Oriental Motor *Motor sizing calculations*, "Technical reference" G-2..G-8) on its speed-torque curve
at the pump speed (:func:`vdesign.sizing.motors.continuous_torque_at`, :func:`vdesign.sizing.motors.peak_torque_at`):

- ``motor_thermal``: the rms torque over the duty cycle is within the continuous torque at the pump speed;
- ``motor_peak``: the torque at the pressure limit is within the peak torque at the pump speed (when the catalogue
  gives one);
- ``motor_speed``: the pump speed is within the motor's maximum speed (its rated speed when the catalogue gives no
  maximum).

The curve: the continuous torque (the rated torque, else the standstill torque M0) holds up to the rated speed and
the peak torque up to the rated speed; above it both fall at constant power, ``T(n) = T n_r / n``, to the maximum
speed, beyond which the motor does not run. This is the shape of the torque-motor speed characteristics the Yaskawa
Sigma-7 Rotary Servomotor Product Manual draws beside the ratings tables the bundled catalogue cites (continuous and
intermittent duty zones flat to the rated speed, falling above it to the maximum speed); the constant-power fall is
this module's approximation of the drawn curves (the rated output ``T_r w_r`` the tables list), not digitised
points.

These are :class:`vdesign.sizing.problem.Constraint` objects, evaluated by ``vdesign check`` like every other
constraint and added to the design's registry with ``[design] motor = "catalogue"`` (then against the largest
limits in the catalogue: some motor fits, and :func:`choose_motor` picks the smallest that does; a design whose
chosen pump no single motor carries fails, :attr:`DriveResult.fits`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign import glossary
from vdesign.display import Displayed
from vdesign.errors import VdesignWarning
from vdesign.sizing.constraints import Constraint
from vdesign.sizing.motors import (
    RPM,
    Motor,
    continuous_torque_at,
    curve_torque,
    load_motors,
    peak_torque_at,
    top_speed,
)
from vdesign.symbolic import math_for

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from vdesign.sizing.requirements import Requirements

__all__ = [
    "DriveResult",
    "drive_from_torques",
    "choose_motor",
    "motor_constraints",
    "catalogue_constraints",
    "motor_rows",
    "DUTY_SAMPLES",
]

DUTY_SAMPLES = 64  # midpoint steps over one duty period for the peak and rms


# -------------------------------------------------------------------------------------------- constraints
def motor_constraints(
    req: Requirements,
    motors: tuple[Motor, ...],
    name: str,
    shaft: tuple[Any, Any, Any],
) -> tuple[Constraint, ...]:
    """The thermal, peak and speed constraints that one of ``motors`` carries the pump (the largest of their
    speed-torque curves at the pump speed, and the highest maximum speed); ``name`` names them in the descriptions.

    ``shaft``: the pump's ``(rms torque, torque at p_max, speed)`` as functions of ``(point, params, N)`` [N m, N m,
    rad/s] (the vane pump's :func:`vdesign.sizing.problem.vane_shaft`, a piston pump's
    :func:`vdesign.sizing.piston.piston_shaft`). Motors without a peak torque leave the peak unchecked: no
    ``motor_peak`` constraint when none gives one.
    """
    rms_fn, limit_fn, speed_fn = shaft

    def thermal(d: Any, p: Any, N: int) -> Any:
        return rms_fn(d, p, N)

    def at_limit(d: Any, p: Any, N: int) -> Any:
        return limit_fn(d, p, N)

    def speed(d: Any, p: Any, N: int) -> Any:
        return speed_fn(d, p, N)

    def largest(values: list[Any]) -> Any:
        out = values[0]
        for v in values[1:]:
            out = math_for(out, v).maximum(out, v)
        return out

    def continuous(d: Any, p: Any, N: int) -> Any:
        n = speed(d, p, N)
        return largest([curve_torque(m.continuous_torque, m.rated_speed, n) for m in motors])

    peaked = [m for m in motors if math.isfinite(m.peak_torque)]

    def peak(d: Any, p: Any, N: int) -> Any:
        n = speed(d, p, N)
        return largest([curve_torque(m.peak_torque, m.rated_speed, n) for m in peaked])

    out = [
        Constraint("motor_thermal", thermal, continuous, "N m", "<=",
                   f"rms shaft torque over the duty <= continuous torque of {name} at the pump speed (thermal, RMS "
                   "sizing; the speed-torque curve of vdesign.sizing.drive)"),
        Constraint("motor_speed", speed, max(top_speed(m) for m in motors), "rpm", "<=",
                   f"pump speed <= maximum speed of {name}"),
    ]  # fmt: skip
    if peaked:
        out.insert(1, Constraint("motor_peak", at_limit, peak, "N m", "<=",
                                 f"shaft torque at full displacement and p_max <= peak torque of {name} at the pump "
                                 "speed"))  # fmt: skip
    return tuple(out)


def catalogue_constraints(
    req: Requirements, motors: tuple[Motor, ...], shaft: tuple[Any, Any, Any]
) -> tuple[Constraint, ...]:
    """Constraints that some catalogue motor carries the pump: the largest continuous and peak torque at the pump
    speed, the highest maximum speed (``shaft`` as :func:`motor_constraints`)."""
    return motor_constraints(req, motors, "the largest catalogue motor", shaft)


def motor_rows(req: Requirements, motor: Motor, shaft: tuple[Any, Any, Any]) -> tuple[Constraint, ...]:
    """:func:`motor_constraints` of one catalogue motor (``vdesign check``'s motor rows)."""
    return motor_constraints(req, (motor,), motor.name, shaft)


@dataclass(frozen=True, repr=False)
class DriveResult(Displayed):
    """What the pump asks of its motor over the duty and at the pressure limit, and the motor chosen.

    Attributes
    ----------
    speed : float
        Pump (and motor) speed [rad/s].
    torque_peak, torque_rms, torque_mean : float
        Over one duty cycle: largest ``|T|``, root mean square, mean [N m].
    power_peak, power_rms, power_mean : float
        The same of the shaft power [W] (negative power is regenerated by the load).
    torque_limit, power_limit : float
        At full offset against ``p_max`` [N m, W].
    motor : Motor or None
        The smallest catalogue motor (by continuous torque) that meets every check, None when none does.
    reason : str
        Why no motor fits (empty when one does).
    peak_checked : bool
        The chosen motor's catalogue row gives a peak torque (else the peak is not checked: say so).
    warnings : tuple of VdesignWarning
        The run's diagnostics (:mod:`vdesign.diagnostics`), as the CLI prints them after ``warning:``.
    defaults_used : tuple of str
        The stated-rule defaults the run took (``key = value unit (rule)``).
    """

    @property
    def fits(self) -> bool:
        """A catalogue motor carries the pump (``motor`` is not None); a design that asks for a motor fails
        without one."""
        return self.motor is not None

    speed: float
    torque_peak: float
    torque_rms: float
    torque_mean: float
    power_peak: float
    power_rms: float
    power_mean: float
    torque_limit: float
    power_limit: float
    motor: Motor | None
    reason: str
    peak_checked: bool
    warnings: tuple[VdesignWarning, ...] = ()
    defaults_used: tuple[str, ...] = ()

    def _display_items(self) -> dict[str, Any]:
        return {
            "motor": self.motor.name if self.motor is not None else None,
            "torque_rms_Nm": self.torque_rms,
            "torque_peak_Nm": self.torque_peak,
            "power_mean_W": self.power_mean,
            "fits": self.fits,
        }

    def to_frame(self) -> pd.DataFrame:
        """``drive.csv``: one row, engineering units."""
        import pandas as pd

        m = self.motor
        row: dict[str, Any] = {
            "shaft_speed_rpm": self.speed / RPM,
            "peak_torque_Nm": self.torque_peak,
            "rms_torque_Nm": self.torque_rms,
            "mean_torque_Nm": self.torque_mean,
            "peak_power_W": self.power_peak,
            "rms_power_W": self.power_rms,
            "mean_shaft_power_W": self.power_mean,
            "limit_torque_Nm": self.torque_limit,
            "limit_power_W": self.power_limit,
            "motor": m.name if m else "",
            "motor_continuous_torque_Nm": m.continuous_torque if m else math.nan,
            "motor_peak_torque_Nm": m.peak_torque if m else math.nan,
            "motor_rated_speed_rpm": m.rated_speed / RPM if m else math.nan,
            "motor_max_speed_rpm": m.max_speed / RPM if m else math.nan,
            "motor_continuous_torque_at_speed_Nm": continuous_torque_at(m, self.speed) if m else math.nan,
            "motor_peak_torque_at_speed_Nm": peak_torque_at(m, self.speed) if m else math.nan,
            "motor_inertia_kg_cm2": glossary.to_unit(m.inertia, "_kg_cm2") if m else math.nan,
            "motor_peak_checked": self.peak_checked,
            "motor_source": m.source if m else "",
            "motor_message": self.reason,
        }
        return pd.DataFrame([row])


def _fits(motor: Motor, torque_rms: float, torque_limit: float, speed: float) -> str:
    """Empty when ``motor`` carries the duty on its speed-torque curve, else the first reason it does not."""
    if speed > top_speed(motor) * (1.0 + 1e-9):
        return f"speed {speed / RPM:.4g} rpm > maximum {top_speed(motor) / RPM:.4g} rpm"
    continuous = continuous_torque_at(motor, speed)
    if torque_rms > continuous:
        return f"rms torque {torque_rms:.3g} N m > continuous {continuous:.3g} N m at {speed / RPM:.4g} rpm"
    peak = peak_torque_at(motor, speed)
    if math.isfinite(peak) and torque_limit > peak:
        return f"torque at p_max {torque_limit:.3g} N m > peak {peak:.3g} N m at {speed / RPM:.4g} rpm"
    return ""


def choose_motor(
    motors: tuple[Motor, ...], torque_rms: float, torque_limit: float, speed: float
) -> tuple[Motor | None, str]:
    """The motor with the least continuous torque that meets the thermal, peak and speed checks."""
    for motor in sorted(motors, key=lambda m: (m.continuous_torque, m.name)):
        if not _fits(motor, torque_rms, torque_limit, speed):
            return motor, ""
    largest = max(motors, key=lambda m: m.continuous_torque)
    return None, f"no catalogue motor fits (largest, {largest.name}: {_fits(largest, torque_rms, torque_limit, speed)})"


def drive_from_torques(
    torques: Any, torque_limit: float, speed: float, motors: tuple[Motor, ...] | None = None
) -> DriveResult:
    """The :class:`DriveResult` of shaft torques over one duty period (equal steps) [N m], the torque at ``p_max``
    [N m] and the speed [rad/s]; the motor chosen from ``motors`` (default the bundled catalogue)."""
    torques = np.asarray([float(t) for t in torques])
    power = torques * speed
    rms = float(np.sqrt(np.mean(torques**2)))
    motor, reason = choose_motor(motors if motors is not None else load_motors(), rms, torque_limit, speed)
    return DriveResult(
        speed=speed,
        torque_peak=float(np.max(np.abs(torques))),
        torque_rms=rms,
        torque_mean=float(np.mean(torques)),
        power_peak=float(np.max(np.abs(power))),
        power_rms=float(np.sqrt(np.mean(power**2))),
        power_mean=float(np.mean(power)),
        torque_limit=torque_limit,
        power_limit=torque_limit * speed,
        motor=motor,
        reason=reason,
        peak_checked=motor is not None and math.isfinite(motor.peak_torque),
    )
