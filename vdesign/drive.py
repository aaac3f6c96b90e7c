"""Drive sizing: the shaft torque and power a vane pump asks of its electric motor, and a motor that gives it.

The pump turns at the constant speed ``omega`` of the requirement; its shaft torque over the duty cycle is the loss
model's shaft power over the speed, ``T_k = P_k / omega`` with ``P_k`` from
:func:`vdesign.design.problem.duty_shaft_power` (load power, leakage, gap drag, vane-tip friction and seal, the
terms the design's input energy sums). At the pressure limit the pump delivers its full flow against ``p_max``:
``T_lim = Q_ideal p_max / omega + T_drag + T_tip(p_max) + T_seal`` (``= D p_max / (2 pi)`` plus the losses).

A motor (a row of a catalogue CSV, :func:`load_motors`) suits the pump when (standard servo sizing, e.g. Oriental
Motor *Motor sizing calculations*, "Technical reference" G-2..G-8):

- ``motor_thermal``: the rms torque over the duty cycle is within the motor's continuous torque (its rated torque
  at the rated speed when the catalogue gives one, else its standstill torque M0);
- ``motor_peak``: the torque at the pressure limit is within the motor's peak torque (when the catalogue gives one);
- ``motor_speed``: the pump speed is within the motor's rated speed.

These are :class:`vdesign.design.problem.Constraint` objects, evaluated by ``vdesign check`` like every other
constraint and added to the design's registry with ``[design] motor = "catalogue"`` (then against the largest
limits in the catalogue: some motor fits, and :func:`choose_motor` picks the smallest that does).

Examples
--------
The bundled catalogue (Yaskawa Sigma-7 SGM7J/SGM7A, 200 V; sources in the file):

>>> motors = load_motors()
>>> [m.name for m in motors][:2]
['SGM7J-A5A', 'SGM7J-01A']
>>> m = motors[0]
>>> m.continuous_torque, m.peak_torque, round(m.rated_speed / RPM), round(m.max_speed / RPM)
(0.159, 0.557, 3000, 6000)
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign.design.problem import Constraint, DesignPoint, Params, duty_shaft_power

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from vdesign.design.requirements import Requirements

__all__ = [
    "Motor",
    "DriveResult",
    "MotorError",
    "load_motors",
    "shaft_torques",
    "limit_torque",
    "choose_motor",
    "size_drive",
    "drive_from_torques",
    "motor_constraints",
    "catalogue_constraints",
    "CATALOGUE",
]

#: The bundled catalogue (sources in the file's comment lines).
CATALOGUE = Path(__file__).resolve().parent / "data" / "motors.csv"
RPM = 2.0 * math.pi / 60.0  # rad/s per rpm
DUTY_SAMPLES = 64  # midpoint steps over one duty period for the peak and rms
#: A motor catalogue larger than this is refused before it is parsed (tens of thousands of rows).
MAX_CATALOGUE_BYTES = 4 * 2**20


class MotorError(ValueError):
    """A motor catalogue that cannot be used (the message names the file, row and column)."""


@dataclass(frozen=True)
class Motor:
    """One catalogue motor.

    Attributes
    ----------
    name : str
    standstill_torque : float
        M0, continuous below 100 rpm [N m]; NaN when the catalogue does not give it.
    rated_torque : float
        Continuous torque at the rated speed [N m]; NaN when the catalogue does not give it (one of the two is
        always given).
    peak_torque : float
        [N m]; NaN when the catalogue does not give it.
    rated_speed : float
        [rad/s].
    inertia : float
        Rotor moment of inertia [kg m^2]; NaN when not given.
    source : str
        The datasheet the row comes from.
    max_speed : float
        Maximum speed [rad/s]; NaN when not given (reported, not checked: the continuous torque holds up to the
        rated speed).
    """

    name: str
    standstill_torque: float
    rated_torque: float
    peak_torque: float
    rated_speed: float
    inertia: float
    source: str
    max_speed: float = math.nan

    @property
    def continuous_torque(self) -> float:
        """The thermal limit: the rated torque when given, else the standstill torque [N m]."""
        return self.rated_torque if math.isfinite(self.rated_torque) else self.standstill_torque


_COLUMNS = ("name", "standstill_torque_Nm", "rated_torque_Nm", "peak_torque_Nm", "rated_speed_rpm", "max_speed_rpm",
            "inertia_kg_cm2")  # fmt: skip


def load_motors(path: str | Path | None = None) -> tuple[Motor, ...]:
    """Read a motor catalogue CSV (``#`` lines are comments); the bundled one when ``path`` is None.

    Columns: ``name``, ``rated_speed_rpm`` (required, positive), ``standstill_torque_Nm`` and ``rated_torque_Nm``
    (at least one of them, positive, in every row); ``peak_torque_Nm``, ``max_speed_rpm``, ``inertia_kg_cm2`` (may
    be empty); ``source`` and anything else are kept as text.

    Raises
    ------
    MotorError
        Missing file or column, a cell that is not a positive number, no rows.
    """
    path = Path(path) if path is not None else CATALOGUE
    if path.is_dir():
        raise MotorError(f"{path}: is a folder, not a motor catalogue CSV")
    if path.exists() and not path.is_file():
        raise MotorError(f"{path}: not a regular file (a device or pipe), not a motor catalogue CSV")
    if not path.is_file():
        raise MotorError(f"{path}: no such motor catalogue")
    try:
        with path.open("rb") as handle:
            data = handle.read(MAX_CATALOGUE_BYTES + 1)
        if len(data) > MAX_CATALOGUE_BYTES:
            raise MotorError(
                f"{path}: larger than {MAX_CATALOGUE_BYTES // 2**20} MiB, too large for a motor catalogue "
                "(a row is about 100 bytes)"
            )
        text = data.decode("utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise MotorError(f"{path}: cannot read the motor catalogue ({exc})") from None
    lines = [line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    reader = csv.DictReader(io.StringIO("\n".join(lines)))
    header = reader.fieldnames or []
    for column in ("name", "rated_speed_rpm"):
        if column not in header:
            raise MotorError(f"{path}: no column {column!r} (columns: {', '.join(_COLUMNS)}, source)")
    if "standstill_torque_Nm" not in header and "rated_torque_Nm" not in header:
        raise MotorError(f"{path}: no column 'rated_torque_Nm' or 'standstill_torque_Nm' (the continuous torque)")
    motors = []
    seen: dict[str, int] = {}
    for number, row in enumerate(reader, start=2):
        if None in row or any(v is None for v in row.values()):
            extra = dict(row).get(None) or []  # DictReader: the cells past the header
            cells = sum(1 for k, v in row.items() if k is not None and v is not None) + len(list(extra))
            raise MotorError(f"{path}: row {number} has {cells} cells, the header {len(header)} columns")

        def cell(column: str, required: bool, row: dict[str, str] = row, number: int = number) -> float:
            raw = (row.get(column) or "").strip()
            if raw == "" and not required:
                return math.nan
            try:
                value = float(raw)
            except ValueError:
                raise MotorError(f"{path}: row {number} {column}: not a number ({raw!r})") from None
            if not (math.isfinite(value) and value > 0.0):
                raise MotorError(f"{path}: row {number} {column}: must be a positive number, got {raw!r}")
            return value

        name = (row.get("name") or "").strip()
        if not name:
            raise MotorError(f"{path}: row {number} name: empty")
        standstill, rated = cell("standstill_torque_Nm", False), cell("rated_torque_Nm", False)
        if math.isnan(standstill) and math.isnan(rated):
            raise MotorError(f"{path}: row {number} ({name}): neither rated_torque_Nm nor standstill_torque_Nm given")
        if name in seen:
            raise MotorError(f"{path}: row {number} name: {name!r} is already row {seen[name]} (names pick a motor)")
        seen[name] = number
        # a datasheet's instantaneous maximum is never below its continuous torques, nor its top speed below the
        # rated one: a row that says so has its columns swapped or mistyped
        peak, top, rated_rpm = (
            cell("peak_torque_Nm", False),
            cell("max_speed_rpm", False),
            cell("rated_speed_rpm", True),
        )
        continuous = max((t for t in (standstill, rated) if not math.isnan(t)), default=math.nan)
        if peak < continuous:
            raise MotorError(f"{path}: row {number} ({name}) peak_torque_Nm: {peak:g} is below its continuous "
                             f"torque {continuous:g} N m (the peak is at least the continuous torque)")  # fmt: skip
        if top < rated_rpm:
            raise MotorError(f"{path}: row {number} ({name}) max_speed_rpm: {top:g} is below its rated speed "
                             f"{rated_rpm:g} rpm")  # fmt: skip
        motors.append(
            Motor(
                name=name,
                standstill_torque=standstill,
                rated_torque=rated,
                peak_torque=cell("peak_torque_Nm", False),
                rated_speed=cell("rated_speed_rpm", True) * RPM,
                inertia=cell("inertia_kg_cm2", False) * 1e-4,
                source=(row.get("source") or "").strip(),
                max_speed=cell("max_speed_rpm", False) * RPM,
            )
        )
    if not motors:
        raise MotorError(f"{path}: no motors (a header but no rows)")
    return tuple(motors)


# ------------------------------------------------------------------------------------------------- torques
def shaft_torques(point: DesignPoint, params: Params, N: int, req: Requirements, samples: int = DUTY_SAMPLES) -> Any:
    """Shaft torque at the midpoints of one duty period [N m] (numbers, or CasADi expressions on symbols).

    ``T_k = P_k / omega``, ``P_k`` from :func:`vdesign.design.problem.duty_shaft_power`.
    """
    powers, _ = duty_shaft_power(point, params, N, req, samples)
    return [p / req.speed for p in powers]


def rms_torque(point: DesignPoint, params: Params, N: int, req: Requirements) -> Any:
    """Root-mean-square shaft torque over the duty cycle [N m] (the motor's thermal load)."""
    torques = shaft_torques(point, params, N, req)
    total = torques[0] ** 2
    for t in torques[1:]:
        total = total + t**2
    return (total / len(torques)) ** 0.5


def limit_torque(point: DesignPoint, params: Params, N: int, req: Requirements) -> Any:
    """Shaft torque at full offset against the pressure limit ``p_max`` [N m] (see the module notes)."""
    from vdesign.pumps.losses import vane_tip_friction_torque, viscous_drag
    from vdesign.pumps.vane import flow

    slot = req.slot_depth_ratio * point.r
    clear = params.clearances
    p = params.max_pressure
    drag = viscous_drag(point.R, point.r, point.W, point.L, N, req.shaft_radius, clear, req.viscosity, req.speed)
    ideal = flow(point.x_max, point.R, point.r, point.W, point.L, N, req.speed)
    tip = vane_tip_friction_torque(p, point.R, point.r, point.W, point.L, N, slot, req.speed, req.losses)
    # the shaft turns the ideal flow Q = D omega / (2 pi) against p: T = D p / (2 pi) = Q p / omega; leakage
    # lowers the flow delivered, not the torque
    return ideal * p / req.speed + drag.total + req.losses.seal_torque + tip


# -------------------------------------------------------------------------------------------- constraints
def motor_constraints(
    req: Requirements,
    continuous: float,
    peak: float,
    rated_speed: float,
    name: str,
    shaft: tuple[Any, Any, Any] | None = None,
) -> tuple[Constraint, ...]:
    """The thermal, peak and speed constraints of a motor with these limits [N m, N m, rad/s].

    ``peak`` NaN (the catalogue gives none) leaves the peak unchecked: no ``motor_peak`` constraint. ``shaft``:
    the pump's ``(rms torque, torque at p_max, speed)`` as functions of ``(point, params, N)`` [N m, N m, rad/s]
    when it is not the vane pump of :func:`rms_torque` and :func:`limit_torque` (a piston pump's,
    :func:`vdesign.design.piston.piston_shaft`).
    """
    rms_fn, limit_fn, speed_fn = shaft if shaft is not None else (None, None, None)

    def thermal(d: DesignPoint, p: Params, N: int) -> Any:
        return rms_fn(d, p, N) if rms_fn is not None else rms_torque(d, p, N, req)

    def at_limit(d: DesignPoint, p: Params, N: int) -> Any:
        return limit_fn(d, p, N) if limit_fn is not None else limit_torque(d, p, N, req)

    def speed(d: DesignPoint, p: Params, N: int) -> Any:
        return speed_fn(d, p, N) if speed_fn is not None else req.speed

    out = [
        Constraint("motor_thermal", thermal, continuous, "N m", "<=",
                   f"rms shaft torque over the duty <= continuous torque of {name} (thermal, RMS sizing)"),
        Constraint("motor_speed", speed, rated_speed, "rpm", "<=", f"pump speed <= rated speed of {name}"),
    ]  # fmt: skip
    if math.isfinite(peak):
        out.insert(1, Constraint("motor_peak", at_limit, peak, "N m", "<=",
                                 f"shaft torque at full offset and p_max <= peak torque of {name}"))  # fmt: skip
    return tuple(out)


def catalogue_constraints(
    req: Requirements, motors: tuple[Motor, ...], shaft: tuple[Any, Any, Any] | None = None
) -> tuple[Constraint, ...]:
    """Constraints that some catalogue motor carries the pump: the largest continuous torque, peak and speed
    (``shaft`` as :func:`motor_constraints`)."""
    peaks = [m.peak_torque for m in motors if math.isfinite(m.peak_torque)]
    return motor_constraints(
        req,
        max(m.continuous_torque for m in motors),
        max(peaks) if peaks else math.nan,
        max(m.rated_speed for m in motors),
        "the largest catalogue motor",
        shaft,
    )


@dataclass(frozen=True)
class DriveResult:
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
    """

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
            "motor_inertia_kg_cm2": m.inertia * 1e4 if m else math.nan,
            "motor_peak_checked": self.peak_checked,
            "motor_source": m.source if m else "",
            "motor_message": self.reason,
        }
        return pd.DataFrame([row])


def _fits(motor: Motor, torque_rms: float, torque_limit: float, speed: float) -> str:
    """Empty when ``motor`` carries the duty, else the first reason it does not."""
    if torque_rms > motor.continuous_torque:
        return f"rms torque {torque_rms:.3g} N m > continuous {motor.continuous_torque:.3g} N m"
    if math.isfinite(motor.peak_torque) and torque_limit > motor.peak_torque:
        return f"torque at p_max {torque_limit:.3g} N m > peak {motor.peak_torque:.3g} N m"
    if speed > motor.rated_speed * (1.0 + 1e-9):
        return f"speed {speed / RPM:.4g} rpm > rated {motor.rated_speed / RPM:.4g} rpm"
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


def size_drive(
    point: DesignPoint, params: Params, N: int, req: Requirements, motors: tuple[Motor, ...] | None = None
) -> DriveResult:
    """Shaft torque and power of the pump ``point`` over the requirement's duty and at ``p_max``; the motor."""
    torques = [float(t) for t in shaft_torques(point, params, N, req)]
    return drive_from_torques(torques, float(limit_torque(point, params, N, req)), req.speed, motors)


def drive_from_torques(
    torques: Any, t_lim: float, speed: float, motors: tuple[Motor, ...] | None = None
) -> DriveResult:
    """The :class:`DriveResult` of shaft torques over one duty period and at ``p_max`` [N m] at ``speed`` [rad/s]."""
    torques = np.asarray(torques, dtype=float)
    power = torques * speed
    rms = float(np.sqrt(np.mean(torques**2)))
    motor, reason = choose_motor(motors if motors is not None else load_motors(), rms, t_lim, speed)
    return DriveResult(
        speed=speed,
        torque_peak=float(np.max(np.abs(torques))),
        torque_rms=rms,
        torque_mean=float(np.mean(torques)),
        power_peak=float(np.max(np.abs(power))),
        power_rms=float(np.sqrt(np.mean(power**2))),
        power_mean=float(np.mean(power)),
        torque_limit=t_lim,
        power_limit=t_lim * speed,
        motor=motor,
        reason=reason,
        peak_checked=motor is not None and math.isfinite(motor.peak_torque),
    )
