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

A motor (a row of a catalogue CSV, :func:`load_motors`) suits the pump when (standard servo sizing, e.g. Oriental
Motor *Motor sizing calculations*, "Technical reference" G-2..G-8) on its speed-torque curve at the pump speed
(:func:`continuous_torque_at`, :func:`peak_torque_at`):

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
import difflib
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign.display import Displayed
from vdesign.errors import VdesignError, VdesignWarning
from vdesign.sizing.problem import Constraint, DesignPoint, Params, duty_shaft_power
from vdesign.symbolic import math_for

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

    from vdesign.sizing.requirements import Requirements

__all__ = [
    "Motor",
    "DriveResult",
    "MotorError",
    "load_motors",
    "shaft_torques",
    "limit_torque",
    "continuous_torque_at",
    "peak_torque_at",
    "top_speed",
    "drive_from_torques",
    "choose_motor",
    "size_drive",
    "motor_constraints",
    "catalogue_constraints",
    "motor_rows",
    "curve_torque",
    "CATALOGUE",
]

#: The bundled catalogue (sources in the file's comment lines).
CATALOGUE = Path(__file__).resolve().parents[1] / "data" / "motors.csv"
RPM = 2.0 * math.pi / 60.0  # rad/s per rpm
DUTY_SAMPLES = 64  # midpoint steps over one duty period for the peak and rms
#: A motor catalogue larger than this is refused before it is parsed (tens of thousands of rows).
MAX_CATALOGUE_BYTES = 4 * 2**20


class MotorError(VdesignError):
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
        Maximum speed [rad/s]; NaN when not given (the rated speed is then the limit).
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


def top_speed(motor: Motor) -> float:
    """The speed limit [rad/s]: the maximum speed, the rated speed when the catalogue gives no maximum."""
    return motor.max_speed if math.isfinite(motor.max_speed) else motor.rated_speed


def _derate(torque: float, motor: Motor, speed: float) -> float:
    if speed > top_speed(motor) * (1.0 + 1e-9):
        return 0.0
    return torque if speed <= motor.rated_speed else torque * motor.rated_speed / speed


def continuous_torque_at(motor: Motor, speed: float) -> float:
    """Continuous torque at ``speed`` [rad/s] -> [N m] (module docstring: flat to the rated speed, constant power
    above it to the maximum speed, 0 beyond).

    >>> m = Motor("m", math.nan, 1.0, 3.0, 3000 * RPM, 1e-5, "", max_speed=6000 * RPM)
    >>> [round(continuous_torque_at(m, n * RPM), 4) for n in (1500, 4500, 7000)]  # 1, 3000/4500, 0 N m
    [1.0, 0.6667, 0.0]
    """
    return _derate(motor.continuous_torque, motor, speed)


def peak_torque_at(motor: Motor, speed: float) -> float:
    """Peak (intermittent) torque at ``speed`` [rad/s] -> [N m], NaN when the catalogue gives none (module
    docstring)."""
    return _derate(motor.peak_torque, motor, speed) if math.isfinite(motor.peak_torque) else math.nan


_COLUMNS = ("name", "standstill_torque_Nm", "rated_torque_Nm", "peak_torque_Nm", "rated_speed_rpm", "max_speed_rpm",
            "inertia_kg_cm2")  # fmt: skip
#: Columns kept as text: the supply a row is rated at and where its figures come from.
_TEXT_COLUMNS = ("supply", "source")


def load_motors(path: str | Path | None = None) -> tuple[Motor, ...]:
    """Read a motor catalogue CSV (``#`` lines are comments); the bundled one when ``path`` is None.

    Columns: ``name``, ``rated_speed_rpm`` (required, positive), ``standstill_torque_Nm`` and ``rated_torque_Nm``
    (at least one of them, positive, in every row); ``peak_torque_Nm``, ``max_speed_rpm``, ``inertia_kg_cm2`` (may
    be empty); ``supply`` and ``source`` are kept as text. Any other column is refused (a misspelt
    ``max_speed_RPM`` would drop the maximum speed), as is a column given twice; rows are named by their line in the
    file (comments and blank lines counted).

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
    # the file's own line numbers (comments and blank lines counted), for every message about a row
    numbered = [(n, line) for n, line in enumerate(text.splitlines(), start=1)
                if line.strip() and not line.lstrip().startswith("#")]  # fmt: skip
    reader = csv.DictReader(io.StringIO("\n".join(line for _, line in numbered)))
    header = reader.fieldnames or []
    written = ", ".join(header) if header else "none"
    for column in ("name", "rated_speed_rpm"):
        if column not in header:
            raise MotorError(
                f"{path}: no column {column!r} (the file's columns: {written}; a catalogue has "
                f"{', '.join(_COLUMNS)}, optional {', '.join(_TEXT_COLUMNS)})"
            )
    if "standstill_torque_Nm" not in header and "rated_torque_Nm" not in header:
        raise MotorError(f"{path}: no column 'rated_torque_Nm' or 'standstill_torque_Nm' (the continuous torque)")
    for k, column in enumerate(header):
        if column in header[:k]:
            raise MotorError(f"{path}: column {column!r} appears twice in the header")
        if column not in _COLUMNS + _TEXT_COLUMNS:
            close = difflib.get_close_matches(column, _COLUMNS + _TEXT_COLUMNS, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else f" (columns: {', '.join(_COLUMNS + _TEXT_COLUMNS)})"
            raise MotorError(f"{path}: unknown column {column!r}{hint}")
    motors = []
    seen: dict[str, int] = {}
    for (number, _), row in zip(numbered[1:], reader, strict=False):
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

    ``T_k = P_k / omega``, ``P_k`` from :func:`vdesign.sizing.problem.duty_shaft_power`.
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
    from vdesign.actuator import shaft_torque
    from vdesign.pumps.losses import vane_tip_friction_torque, viscous_drag
    from vdesign.sizing.problem import vane_terms

    slot = req.slot_depth_ratio * point.r
    clear = params.clearances
    p = params.max_pressure
    drag = viscous_drag(point.R, point.r, point.W, point.L, N, req.shaft_radius, clear, req.viscosity, req.speed)
    terms = vane_terms(req)
    ideal = terms.flow(point, terms.control(point), N)
    tip = vane_tip_friction_torque(p, point.R, point.r, point.W, point.L, N, slot, req.speed, req.losses)
    # the shaft turns the ideal flow Q = D omega / (2 pi) against p: T = D p / (2 pi) = Q p / omega; leakage
    # lowers the flow delivered, not the torque
    return shaft_torque(ideal * p, req.speed, drag.total + req.losses.seal_torque + tip)


# -------------------------------------------------------------------------------------------- constraints
def curve_torque(torque: float, rated_speed: float, speed: Any) -> Any:
    """A motor's torque ``torque`` [N m] at ``speed`` [rad/s] below its maximum speed: flat to ``rated_speed``, then
    ``torque rated_speed / speed`` (module docstring); numbers or CasADi symbols (a piston design's free speed)."""
    ns = math_for(speed)
    return torque * ns.minimum(1.0, rated_speed / speed)


def motor_constraints(
    req: Requirements,
    motors: tuple[Motor, ...],
    name: str,
    shaft: tuple[Any, Any, Any] | None = None,
) -> tuple[Constraint, ...]:
    """The thermal, peak and speed constraints that one of ``motors`` carries the pump (the largest of their
    speed-torque curves at the pump speed, and the highest maximum speed); ``name`` names them in the descriptions.

    ``shaft``: the pump's ``(rms torque, torque at p_max, speed)`` as functions of ``(point, params, N)`` [N m, N m,
    rad/s] when it is not the vane pump of :func:`rms_torque` and :func:`limit_torque` at the requirement's speed (a
    piston pump's, :func:`vdesign.sizing.piston.piston_shaft`). Motors without a peak torque leave the peak
    unchecked: no ``motor_peak`` constraint when none gives one.
    """
    rms_fn, limit_fn, speed_fn = shaft if shaft is not None else (None, None, None)

    def thermal(d: DesignPoint, p: Params, N: int) -> Any:
        return rms_fn(d, p, N) if rms_fn is not None else rms_torque(d, p, N, req)

    def at_limit(d: DesignPoint, p: Params, N: int) -> Any:
        return limit_fn(d, p, N) if limit_fn is not None else limit_torque(d, p, N, req)

    def speed(d: DesignPoint, p: Params, N: int) -> Any:
        return speed_fn(d, p, N) if speed_fn is not None else req.speed

    def largest(values: list[Any]) -> Any:
        out = values[0]
        for v in values[1:]:
            out = math_for(out, v).maximum(out, v)
        return out

    def continuous(d: DesignPoint, p: Params, N: int) -> Any:
        n = speed(d, p, N)
        return largest([curve_torque(m.continuous_torque, m.rated_speed, n) for m in motors])

    peaked = [m for m in motors if math.isfinite(m.peak_torque)]

    def peak(d: DesignPoint, p: Params, N: int) -> Any:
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
    req: Requirements, motors: tuple[Motor, ...], shaft: tuple[Any, Any, Any] | None = None
) -> tuple[Constraint, ...]:
    """Constraints that some catalogue motor carries the pump: the largest continuous and peak torque at the pump
    speed, the highest maximum speed (``shaft`` as :func:`motor_constraints`)."""
    return motor_constraints(req, motors, "the largest catalogue motor", shaft)


def motor_rows(req: Requirements, motor: Motor, shaft: tuple[Any, Any, Any] | None = None) -> tuple[Constraint, ...]:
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
            "motor_inertia_kg_cm2": m.inertia * 1e4 if m else math.nan,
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


def size_drive(
    point: DesignPoint, params: Params, N: int, req: Requirements, motors: tuple[Motor, ...] | None = None
) -> DriveResult:
    """Shaft torque and power of the vane pump ``point`` over the requirement's duty and at ``p_max``; the motor."""
    torques = shaft_torques(point, params, N, req)
    return drive_from_torques(torques, float(limit_torque(point, params, N, req)), req.speed, motors)
