"""Motor catalogues: the electric motors a pump's drive is chosen from, and their speed-torque curves.

A catalogue is a CSV, one motor a row (:func:`load_motors`; the bundled one, :data:`CATALOGUE`, cites its
datasheets). On its curve a motor's continuous torque (the rated torque, else the standstill torque M0) and its peak
torque hold up to the rated speed; above it both fall at constant power, ``T(n) = T n_r / n``, to the maximum
speed, beyond which the motor does not run (:func:`continuous_torque_at`, :func:`peak_torque_at`,
:func:`curve_torque`; :mod:`vdesign.sizing.drive` gives the source of the shape and the checks a motor meets).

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
from typing import Any

from vdesign.errors import VdesignError
from vdesign.symbolic import math_for

__all__ = [
    "CATALOGUE",
    "RPM",
    "Motor",
    "MotorError",
    "load_motors",
    "top_speed",
    "continuous_torque_at",
    "peak_torque_at",
    "curve_torque",
]

#: The bundled catalogue (sources in the file's comment lines).
CATALOGUE = Path(__file__).resolve().parents[1] / "data" / "motors.csv"
RPM = 2.0 * math.pi / 60.0  # rad/s per rpm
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


def curve_torque(torque: float, rated_speed: float, speed: Any) -> Any:
    """A motor's torque ``torque`` [N m] at ``speed`` [rad/s] below its maximum speed: flat to ``rated_speed``, then
    ``torque rated_speed / speed`` (module docstring); numbers or CasADi symbols (a piston design's free speed)."""
    ns = math_for(speed)
    return torque * ns.minimum(1.0, rated_speed / speed)
