"""The study schema: the sections of a study file, their keys with units and bounds, validated strictly.

Each section is a pydantic model (:class:`PumpSection`, :class:`CylinderSection`, ...); :class:`Study` holds them
all. Quantities are strings with units (``"17 mm"``) or bare SI numbers; after validation every quantity is an SI
float. Unknown or misplaced keys are errors naming the dotted path and the closest valid key
(:func:`parse_study`). The ``[uncertainty] inputs`` table is checked here too (keys, distribution forms and the
units of their spreads, :func:`check_inputs`), so a misspelt key stops a run when the file is read. Reading
files (``extends``, TOML, CSV tables) is :mod:`vdesign.study`'s.

Examples
--------
>>> study = parse_study({"pump": {"stator_radius": "17 mm"}}, name="demo")
>>> study.pump.stator_radius
0.017
>>> try:
...     parse_study({"pump": {"stator_radus": "17 mm"}}, name="demo")
... except StudyError as exc:
...     print(exc)
pump.stator_radus: unknown key (did you mean 'stator_radius'?)
"""

from __future__ import annotations

import difflib
import math
import types
import typing
import unicodedata
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    WrapValidator,
    field_validator,
    model_validator,
)

from vdesign.errors import VdesignError
from vdesign.units import UnitError, digit_count, quantity, registry, to_si

if TYPE_CHECKING:
    import numpy as np
    from pydantic_core import ErrorDetails


class StudyError(VdesignError):
    """A study file that cannot be used; the message is one line naming the key and the cause."""


#: Units a bare number might have been meant in, per SI unit of a key, in the order they are suggested
#: (the first whose reading lands in the key's plausible range is named in the message).
_MEANT_UNITS: dict[str, tuple[str, ...]] = {
    "Pa": ("bar", "MPa", "kPa", "psi", "GPa"),
    "m": ("mm", "um", "cm", "inch"),
    "m^2": ("mm^2", "cm^2"),
    "m^3": ("cm^3", "mm^3", "L"),
    "rad/s": ("rpm", "Hz"),
    "rad": ("deg",),
    "Hz": ("kHz", "mHz"),
    "s": ("ms", "min", "h"),
    "kg": ("g", "lb"),
    "N": ("kN", "lbf"),
    "m/s": ("mm/s",),
    "m^3/s": ("L/min", "cm^3/s"),
    "K": ("degC",),
}


def _meant(value: float, unit: str, plausible: tuple[float, float]) -> str | None:
    """The first unit of :data:`_MEANT_UNITS` in which the bare ``value`` would be plausible."""
    for candidate in _MEANT_UNITS.get(unit, ()):
        try:
            si = to_si(f"{value!r} {candidate}", unit)
        except UnitError:
            continue
        if plausible[0] <= abs(si) <= plausible[1]:
            return candidate
    return None


def _quantity(unit: str, plausible: tuple[float, float] | None = None) -> BeforeValidator:
    def convert(value: Any) -> float:
        try:
            si = to_si(value, unit)
        except UnitError as exc:
            raise ValueError(str(exc)) from None
        bare = isinstance(value, (int, float)) and not isinstance(value, bool)
        if bare and plausible is not None and si != 0.0 and not plausible[0] <= abs(si) <= plausible[1]:
            shown = f"{value!r} {unit}" if unit else repr(value)
            meant = _meant(float(value), unit, plausible)
            hint = f'write "{value!r} {meant}" if you meant {meant}' if meant else "write it with its unit"
            raise ValueError(
                f"{value!r} was read as {shown} (a bare number is SI), outside the plausible "
                f"{plausible[0]:.3g}..{plausible[1]:.3g} {unit}; {hint}"
            )
        return si

    return BeforeValidator(convert)


def _signed(rule: str, unit: str) -> Any:
    """The check of a quantity's sign (``"positive"`` or ``">=0"``); the message gives the value in ``unit``."""

    def check(value: float) -> float:
        shown = f"{value:g} {unit}" if unit else f"{value:g}"
        if rule == "positive" and not value > 0.0:
            raise ValueError(f"must be positive, got {shown}")
        if rule == ">=0" and value < 0.0:
            raise ValueError(f"must not be negative, got {shown}")
        return value

    return check


def _at_most(limit: float, unit: str, reason: str) -> Any:
    from pydantic import AfterValidator

    def check(value: float) -> float:
        if abs(value) > limit:
            raise ValueError(f"{value:g} {unit} is above the limit {limit:g} {unit} ({reason})")
        return value

    return AfterValidator(check)


def _most(limit: int, reason: str, noun: str = "") -> Any:
    """A validator: at most ``limit`` (a number, or the length of a text or list), else the limit and ``reason``.

    It runs around the value's own validation, before it, so a long list is refused before its items are
    parsed (a wrap, not a before validator: those mark a quantity for ``_no_coercion``).
    """

    def check(value: Any, handler: Any) -> Any:
        size = len(value) if isinstance(value, (str, list, tuple)) else value
        if isinstance(size, (int, float)) and not isinstance(size, bool) and size > limit:
            raise ValueError(f"{size}{noun} is above the limit {limit}{noun} ({reason})")
        return handler(value)

    return WrapValidator(check)


def Q(  # noqa: N802 - reads as a type in annotations
    unit: str,
    sign: str = "any",
    plausible: tuple[float, float] | None = None,
    limit: tuple[float, str] | None = None,
) -> Any:
    """An SI float parsed from a quantity in ``unit``.

    Parameters
    ----------
    unit : str
        The SI unit of the key.
    sign : str
        ``"any"``, ``"positive"`` or ``">=0"``.
    plausible : (float, float), optional
        Range of magnitudes [SI] a value of this key can take on any machine; used only for bare numbers
        (read as SI), which outside it stop the run naming the unit they were read in. Strings with units
        are taken as written.
    limit : (float, str), optional
        Largest magnitude [SI] accepted in any spelling, and the reason for it.
    """
    from pydantic import AfterValidator

    checks: list[Any] = [_quantity(unit, plausible)]
    if sign in ("positive", ">=0"):
        checks.append(AfterValidator(_signed(sign, unit)))
    if limit is not None:
        checks.append(_at_most(limit[0], unit, limit[1]))
    return Annotated[float, *checks]


# Plausible magnitudes [SI] of a bare number (read as SI) on any machine this tool sizes, from a watch-sized
# pump to an excavator's: outside them the number was almost surely meant in another unit.
_RADIUS = (1e-4, 1.0)  # pump radii, widths, depths and travels: 0.1 mm .. 1 m
_CLEARANCE = (1e-7, 1e-2)  # running gaps: 0.1 um .. 10 mm
_BORE = (1e-3, 2.0)  # cylinder bore and rod: 1 mm .. 2 m
_STROKE = (1e-3, 20.0)  # cylinder stroke and positions: 1 mm .. 20 m
_PRESSURE = (1e5, 1e9)  # a pressure limit or rating: 1 bar .. 10 kbar
_ABS_PRESSURE = (1e3, 1e9)  # an absolute pressure (charge, reference): 10 mbar .. 10 kbar
_BULK = (1e4, 1e11)  # an (effective) bulk modulus: 10 kPa (much air) .. 100 GPa
_SPEED = (0.1, 1.05e4)  # shaft speed [rad/s]: 1 rpm .. 100 000 rpm
_FREQUENCY = (1e-3, 1e4)  # duty, bandwidth and natural frequencies [Hz]
_RATE = (1.0, 1e6)  # control rates [Hz]
_MASS = (1e-3, 1e6)  # moving masses: 1 g .. 1000 t
_FORCE = (1e-2, 1e8)  # forces: 10 mN .. 100 MN
_VOLUME = (1e-10, 1.0)  # chamber and port volumes: 0.1 mm^3 .. 1 m^3
_TIME = (1e-4, 1e6)  # durations and time constants

# Hard limits, in any spelling, with their reasons; the work estimate of
# :mod:`vdesign.budget` bounds what these allow together.
_MAX_CONTROL_RATE = (1e6, "no digital servo loop runs faster than 1 MHz")
_MAX_DURATION = (1e6, "11.6 days of simulated time; longer runs are not a duty cycle")
_MAX_HZ = (1e6, "above 1 MHz a hydraulic actuator has no response")
#: Longest ``name`` [characters]: it titles plots and tables and names the output folder (file systems take
#: 255 bytes per path component).
MAX_NAME_LENGTH = 200
_NAME = "it titles plots and tables and names the output folder"
_VANES = "vane pumps have 2 to 16 vanes; at 64 the slots leave no rotor between them"
_PISTONS = "axial piston pumps have 5 to 13 pistons; at 25 the bores leave no ligament between them"
# a swash angle of 45 deg or more puts a side load on each piston as large as its axial load (tan a >= 1)
_SWASH_BOUND = (math.radians(45.0), "a swash angle of 45 deg or more side-loads each piston beyond its axial load")
_SWASH_LIMIT = (
    math.radians(30.0),
    "swashplate pumps are built to about 20 deg; 30 deg is beyond any slipper hold-down",
)
#: Longest ``description`` [characters]: one paragraph, printed in reports.
MAX_DESCRIPTION_LENGTH = 4000
#: Longest ``notes`` [characters]: several pages of text.
MAX_NOTES_LENGTH = 100_000


_QUANTITY = "quantity"  # a Q() field: its own validator parses strings with units (vdesign.units.to_si)


def _kind(annotation: Any) -> Any:
    """What a field holds, for :func:`_strict_number`: ``int``, ``float``, ``"quantity"``, ``(list, kind)``,
    ``(tuple, kinds)``, or None for anything else."""
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        inner, *metadata = typing.get_args(annotation)
        return _QUANTITY if any(isinstance(m, BeforeValidator) for m in metadata) else _kind(inner)
    if origin in (typing.Union, types.UnionType):
        kinds = [_kind(a) for a in typing.get_args(annotation) if a is not type(None)]
        return kinds[0] if len(kinds) == 1 else None
    if annotation is bool:
        return None
    if annotation in (int, float):
        return annotation
    if origin is list:
        return (list, _kind(typing.get_args(annotation)[0]))
    if origin is tuple:
        return (tuple, [_kind(a) for a in typing.get_args(annotation) if a is not Ellipsis])
    return None


#: Largest whole number a study may hold: TOML integers are 64-bit signed (toml.io spec: "if an integer cannot be
#: represented losslessly, an error must be thrown"; tomllib reads any length).
_MAX_INT = 2**63 - 1


def _strict_number(value: Any, kind: Any, where: str = "") -> Any:
    """Refuse what pydantic's lax mode would coerce silently: ``true`` as 1, ``2.0`` or ``"2"`` as a count.

    A whole number is meant where the schema says ``int`` (counts, seeds, indices): anything else is an error.
    A boolean is never a number. Integers beyond 64 bits are out of range, as the TOML spec says. A string
    where a plain number is meant goes through the one quantity parser as a dimensionless number
    (:func:`vdesign.units.to_si`: ``"\u22120.5"`` is -0.5, ``"15 %"`` is 0.15), never pydantic's own. Returns the
    value to validate.
    """
    at = f"{where}: " if where else ""  # an item of a list: "[2]: ", joined to the key by _format_error
    if value is None or kind is None:
        return value
    if isinstance(kind, tuple):
        container, inner = kind
        if isinstance(value, list | tuple):
            items = [
                _strict_number(
                    item, inner if container is list else (inner[i] if i < len(inner) else None), f"{where}[{i}]"
                )
                for i, item in enumerate(value)
            ]
            return type(value)(items)
        return value
    if kind == _QUANTITY:
        return value  # to_si refuses booleans and integers beyond 64 bits itself
    if isinstance(value, bool):
        raise ValueError(
            f"{at}must be a {'whole number' if kind is int else 'number'}, got a boolean ({str(value).lower()})"
        )
    if kind is int and not isinstance(value, int):
        raise ValueError(f"{at}must be a whole number, got {value!r}")
    if isinstance(value, int) and not -_MAX_INT - 1 <= value <= _MAX_INT:
        raise ValueError(
            f"{at}a whole number of {digit_count(value)} digits is out of range (TOML integers are 64-bit)"
        )
    if kind is float and isinstance(value, str):
        try:
            return to_si(value, "")
        except UnitError as exc:
            raise ValueError(f"{at}{exc}") from None
    return value


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    @field_validator("*", mode="before")
    @classmethod
    def _no_coercion(cls, value: Any, info: ValidationInfo) -> Any:
        field = cls.model_fields.get(info.field_name or "")
        if field is None:
            return value
        quantity = any(isinstance(m, BeforeValidator) for m in field.metadata)
        return _strict_number(value, _QUANTITY if quantity else _kind(field.annotation))

    def need(self, key: str, command: str = "this command") -> Any:
        """The value of ``key``, or a :class:`StudyError` naming ``[section] key`` when the study leaves it out.

        For the keys that define the problem and have no default (see :data:`REQUIRED`).
        """
        value = getattr(self, key)
        if value is None:
            section = _SECTION_OF.get(type(self), type(self).__name__)
            why = REQUIRED.get(f"{section}.{key}", "no default fits every case")
            raise StudyError(f"{section}.{key}: required by {command} ({why}); the study does not give it")
        return value


# --------------------------------------------------------------------------------------------------- sections
class PlantSection(_Section):
    """``[plant]``: which dynamic model the study simulates."""

    type: Literal["pump-cylinder", "valve-cylinder", "linear", "statespace"] = "pump-cylinder"
    # linear plant of thesis eq 3-3: G(s) = gain * exp(-delay s) / (s (s + pole)), position per stator offset
    gain: Q("1/s^2", "positive") | None = None  # type: ignore[valid-type]
    pole: Q("1/s", ">=0") | None = None  # type: ignore[valid-type]
    delay: Q("s", ">=0") | None = None  # type: ignore[valid-type]
    # identified state-space model (vdesign identify --method subspace); a model.toml path or inline matrices
    model: str | None = None
    A: list[list[float]] | None = None
    B: list[list[float]] | None = None
    C: list[list[float]] | None = None
    D: list[list[float]] | None = None
    K: list[list[float]] | None = None
    sample_time: Q("s", "positive") | None = None  # type: ignore[valid-type]
    output_unit: str | None = None
    input_unit: str | None = None
    # operating point of the inline model (model.toml carries its own): u = u_offset + du, y = y_offset + dy
    u_offset: list[float] | None = None
    y_offset: list[float] | None = None

    @model_validator(mode="after")
    def _complete(self) -> PlantSection:
        if self.type == "linear":
            missing = [k for k in ("gain", "pole", "delay") if getattr(self, k) is None]
            if missing:
                raise ValueError(f"linear plant needs {', '.join(missing)} (thesis eq 3-3)")
        if self.type == "statespace" and self.model is None:
            missing = [k for k in ("A", "B", "C", "sample_time") if getattr(self, k) is None]
            if missing:
                raise ValueError(f"statespace plant needs 'model' or {', '.join(missing)}")
        return self


class PumpSection(_Section):
    """``[pump]``: the variable-displacement pump.

    Speed and geometry define the problem and have no default: a command that evaluates the pump stops
    naming the first one missing (:meth:`_Section.need`).
    """

    type: Literal["vane", "piston"] = "vane"
    speed: Q("rad/s", "positive", _SPEED) | None = None  # type: ignore[valid-type]
    # vane pump geometry (the thesis prototype is Table I, as built: +-0.7 mm stator travel)
    stator_radius: Q("m", "positive", _RADIUS) | None = None  # type: ignore[valid-type]
    rotor_radius: Q("m", "positive", _RADIUS) | None = None  # type: ignore[valid-type]
    vane_width: Q("m", "positive", _RADIUS) | None = None  # type: ignore[valid-type]
    depth: Q("m", "positive", _RADIUS) | None = None  # type: ignore[valid-type]
    vane_count: Annotated[int, _most(64, _VANES)] | None = None
    max_offset: Q("m", "positive", _RADIUS) | None = None  # type: ignore[valid-type]
    # clearances; None takes the documented defaults of vdesign.pumps.losses.Clearances
    axial_clearance: Q("m", "positive", _CLEARANCE) | None = None  # type: ignore[valid-type]
    tip_clearance: Q("m", "positive", _CLEARANCE) | None = None  # type: ignore[valid-type]
    side_clearance: Q("m", "positive", _CLEARANCE) | None = None  # type: ignore[valid-type]
    # axial piston pump (velocity-control paper eqs 10-19)
    piston_count: Annotated[int, _most(64, "axial piston pumps have 5 to 13 pistons")] | None = None
    piston_diameter: Q("m", "positive", _RADIUS) | None = None  # type: ignore[valid-type]
    pitch_radius: Q("m", "positive", _RADIUS) | None = None  # type: ignore[valid-type]
    max_angle: Q("rad", "positive") | None = None  # type: ignore[valid-type]
    leakage_coefficient: Q("m^3/(s*Pa)", ">=0") | None = None  # type: ignore[valid-type]
    # identified values (thesis Table II: k_p = 0.085 m^2/s) override the geometric model in the plant
    pump_constant: Q("m^2/s", "positive") | None = None  # type: ignore[valid-type]
    # the pressure `vdesign pump` reports the pump at (design_best.toml writes the requirement's max_pressure)
    rated_pressure: Q("Pa", "positive", _PRESSURE) | None = None  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _complete(self) -> PumpSection:
        if self.type == "piston":
            missing = [
                k
                for k in ("piston_count", "piston_diameter", "pitch_radius", "max_angle", "leakage_coefficient")
                if getattr(self, k) is None
            ]
            if missing:
                raise ValueError(f"piston pump needs {', '.join(missing)}")
        return self


class FluidSection(_Section):
    """``[fluid]``: a preset of :mod:`vdesign.fluids` with optional overrides."""

    # which liquid defines the problem: no default (water and oil differ tenfold in viscosity)
    preset: str | None = None
    # working temperature; None keeps the preset's reference (water 20 degC, ISO VG oils 40 degC)
    temperature: Q("K", "positive", (150.0, 700.0)) | None = None  # type: ignore[valid-type]
    density: Q("kg/m^3", "positive", (1.0, 3e4)) | None = None  # type: ignore[valid-type]
    viscosity: Q("Pa*s", "positive", (1e-6, 1e3)) | None = None  # type: ignore[valid-type]
    bulk_modulus: Q("Pa", "positive", _BULK) | None = None  # type: ignore[valid-type]
    vapour_pressure: Q("Pa", ">=0", (1e-3, 1e7)) | None = None  # type: ignore[valid-type]
    # undissolved air at reference_pressure: > 0 makes each chamber's modulus follow its pressure (Merritt eq 2-39)
    air_fraction: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.0
    # the air's process exponent: 1 isothermal (the rule vdesign.fluids.effective_bulk_modulus states), 1.4 adiabatic
    polytropic_index: Annotated[float, Field(ge=1.0, le=1.4)] = 1.0
    # standard atmosphere (ISO 2533), where gas is dissolved at the tank
    reference_pressure: Q("Pa", "positive", _ABS_PRESSURE) = 101325.0  # type: ignore[valid-type]
    hose_compliance: Q("m^3/Pa", ">=0") = 0.0  # type: ignore[valid-type]
    effective_bulk_modulus: Q("Pa", "positive", _BULK) | None = None  # type: ignore[valid-type]


class CylinderSection(_Section):
    """``[cylinder]``: the actuator; bore and stroke define the problem and have no default.

    The thesis rig's is a Bimba HL-044-DXDE, 19.05 mm bore, 101.6 mm stroke, double rod (its studies say so).
    """

    type: Literal["double-rod", "single-rod"] = "double-rod"
    bore: Q("m", "positive", _BORE) | None = None  # type: ignore[valid-type]
    rod: Q("m", ">=0", _BORE) = 0.0  # type: ignore[valid-type]
    stroke: Q("m", "positive", _STROKE) | None = None  # type: ignore[valid-type]
    piston_area: Q("m^2", "positive", (1e-7, 10.0)) | None = None  # type: ignore[valid-type]
    dead_volume_a: Q("m^3", ">=0", _VOLUME) = 0.0  # type: ignore[valid-type]
    dead_volume_b: Q("m^3", ">=0", _VOLUME) = 0.0  # type: ignore[valid-type]
    volume_a0: Q("m^3", "positive", _VOLUME) | None = None  # type: ignore[valid-type]
    volume_b0: Q("m^3", "positive", _VOLUME) | None = None  # type: ignore[valid-type]
    initial_position: Q("m", "any", _STROKE) = 0.0  # type: ignore[valid-type]
    # absolute pressure of both chambers at t = 0 (closed circuit charge; default: filled at the standard
    # atmosphere, ISO 2533); end-stop contact
    precharge: Q("Pa", "positive", _ABS_PRESSURE) = 101325.0  # type: ignore[valid-type]
    stop_stiffness: Q("N/m", "positive") = 1.0e7  # type: ignore[valid-type]
    stop_damping: Q("N*s/m", ">=0") = 1.0e4  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _rod_inside_bore(self) -> CylinderSection:
        if self.bore is not None and self.rod >= self.bore:
            raise ValueError(
                f"rod: the rod ({self.rod * 1e3:g} mm) must be smaller than the bore ({self.bore * 1e3:g} mm)"
            )
        return self


class LoadProfileSection(_Section):
    """``[[load.profile]]``: a load force over time or position (:mod:`vdesign.load_profile`), positive opposing
    +x (velocity-control paper eq 31 ``F_L``); linear between points, a step where two points share an abscissa.

    Give ``time`` or ``position`` with ``force`` (lists of quantities, one force per point), or ``file``: a CSV of
    ``time_<unit>`` or ``position_<unit>`` and ``force_<unit>`` (relative to the study file).
    """

    time: list[Q("s", ">=0")] | None = None  # type: ignore[valid-type]
    position: list[Q("m")] | None = None  # type: ignore[valid-type]
    force: list[Q("N")] | None = None  # type: ignore[valid-type]
    file: str | None = None

    @model_validator(mode="after")
    def _one_table(self) -> LoadProfileSection:
        axes = [k for k in ("time", "position") if getattr(self, k) is not None]
        if self.file is not None:
            if axes or self.force is not None:
                raise ValueError("file: give a CSV file or the time/position and force lists, not both")
            return self
        if len(axes) != 1:
            raise ValueError("give time or position (one of them) with force, or a file")
        if self.force is None:
            raise ValueError(f"force: the profile over {axes[0]} needs one force per point")
        points = getattr(self, axes[0])
        if len(points) != len(self.force):
            raise ValueError(f"force: {len(self.force)} forces for {len(points)} {axes[0]} points")
        if len(points) > 100_000:
            raise ValueError(f"{axes[0]}: {len(points)} points is above the limit 100000 (use a file)")
        return self


def _profiles(value: Any) -> Any:
    """``[load.profile]`` (one table) or ``[[load.profile]]`` (several): always a list."""
    return [value] if isinstance(value, dict) else value


class LoadSection(_Section):
    """``[load]``: what the rod moves; the mass defines the problem and has no default.

    Friction, spring and external force are zero unless given (the run lists the frictions it took as zero under
    "defaults used"; a load without a spring or a constant force has none, as written). ``profile``:
    load forces that change in time or with position (:class:`LoadProfileSection`), added to the rest. Every load
    force (``preload``, ``force``, the profiles) is positive when it opposes +x, the extending direction
    (:mod:`vdesign.hydraulics.load`): gravity on a lift that extends upwards is ``force = m g``.
    """

    mass: Q("kg", "positive", _MASS) | None = None  # type: ignore[valid-type]
    viscous: Q("N*s/m", ">=0") = 0.0  # type: ignore[valid-type]
    coulomb: Q("N", ">=0", _FORCE) = 0.0  # type: ignore[valid-type]
    spring: Q("N/m", ">=0") = 0.0  # type: ignore[valid-type]
    preload: Q("N", "any", _FORCE) = 0.0  # type: ignore[valid-type]
    force: Q("N", "any", _FORCE) = 0.0  # type: ignore[valid-type]
    coulomb_velocity: Q("m/s", "positive") = 1.0e-3  # type: ignore[valid-type]
    profile: Annotated[list[LoadProfileSection], BeforeValidator(_profiles), _most(32, "profiles add up")] = Field(
        default_factory=list
    )


class CircuitSection(_Section):
    """``[circuit]``: how the pump's lines meet the cylinder (:mod:`vdesign.hydraulics.circuit`).

    ``type``: ``"closed"`` (default for a double-rod cylinder; trapped fluid), ``"single-rod-pocv"`` (default for a
    single-rod cylinder, :class:`Study`), ``"closed-charged"`` (replenishing check valves
    from a charge supply), ``"single-rod-pocv"`` (pilot-operated checks to a low-pressure accumulator).
    ``charge_pressure`` is absolute; for ``"closed"`` it is the start pressure of both chambers (``[cylinder]
    precharge``, which it replaces). Every other key left out takes the rule stated in
    :class:`vdesign.hydraulics.circuit.CircuitSpec`.
    """

    type: Literal["closed", "closed-charged", "single-rod-pocv"] = "closed"
    charge_pressure: Q("Pa", "positive") | None = None  # type: ignore[valid-type]
    supply: Literal["charge-pump", "accumulator"] | None = None
    # check valves: 0.5 bar cracking and a 3:1 pilot ratio are catalogue-typical charge and pilot check valves
    # (state yours); None flow coefficient: sized so the piston's peak flow passes at 1 bar (VALVE_SIZING_DROP)
    cracking_pressure: Q("Pa", ">=0") = 0.5e5  # type: ignore[valid-type]
    flow_coefficient: Q("m^3/(s*Pa)", "positive") | None = None  # type: ignore[valid-type]
    pilot_ratio: Annotated[float, Field(gt=0.0)] = 3.0
    accumulator_volume: Q("m^3", "positive") | None = None  # type: ignore[valid-type]
    accumulator_precharge: Q("Pa", "positive") | None = None  # type: ignore[valid-type]
    # accumulator: None volume and precharge take the stated rules (ten times the stroke's exchange, 0.9 x charge);
    # 1.4: adiabatic nitrogen; the low side kept 1 bar above vapour pressure (gas release, GAS_RELEASE_MARGIN)
    polytropic_exponent: Annotated[float, Field(ge=1.0, le=1.67)] = 1.4
    cavitation_margin: Q("Pa", ">=0") = 1.0e5  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _consistent(self) -> CircuitSection:
        if self.type == "closed" and self.supply is not None:
            raise ValueError("supply: a closed circuit has no charge supply (use type = 'closed-charged')")
        if self.supply == "charge-pump" and (self.accumulator_volume or self.accumulator_precharge):
            raise ValueError("accumulator_volume: the charge supply is a charge pump (supply = 'charge-pump')")
        return self


class StatorSection(_Section):
    """``[stator]``: the actuator that moves the stator; a second-order one needs its ``bandwidth``.

    ``damping`` 0.8 is the usual design target of a position servo (overshoot 1.5 %); ``ideal`` follows the
    command at once (no bandwidth needed).
    """

    model: Literal["ideal", "second-order"] = "ideal"
    bandwidth: Q("Hz", "positive", _FREQUENCY, _MAX_HZ) | None = None  # type: ignore[valid-type]
    damping: Annotated[float, Field(gt=0.0)] = 0.8
    travel: Q("m", "positive", _RADIUS) | None = None  # type: ignore[valid-type]
    rate_limit: Q("m/s", "positive") | None = None  # type: ignore[valid-type]
    # the actuator's force and what it moves besides the ring: [requirements] stator_force_limit and
    # stator_moving_mass fall back to these
    force_limit: Q("N", "positive", _FORCE) | None = None  # type: ignore[valid-type]
    mass: Q("kg", ">=0", _MASS) | None = None  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _complete(self) -> StatorSection:
        if self.model == "second-order" and self.bandwidth is None:
            raise ValueError('bandwidth: a second-order stator needs its bandwidth (e.g. "7 Hz")')
        return self


class ControllerSection(_Section):
    """``[controller]``: the feedback law and its gains; ``tuning = "auto"`` derives the gains left out from the
    plant (:mod:`vdesign.control.tuning`), written gains win key by key."""

    type: Literal["pid", "smith-pid", "smc", "lqg", "open-loop"] = "smc"
    # "auto": gains the study leaves out are tuned to the plant (vdesign.control.tuning); "given": all written
    tuning: Literal["auto", "given"] = "auto"
    # pid (ideal parallel form), output in metres of stator offset per metre of error
    kp: Q("") | None = None  # type: ignore[valid-type]
    ki: Q("1/s") | None = None  # type: ignore[valid-type]
    kd: Q("s") | None = None  # type: ignore[valid-type]
    derivative_filter: Q("s", "positive") | None = None  # type: ignore[valid-type]
    # setpoint weight c of the derivative, which acts on c r - y (0: on the measurement, no kick on a step)
    derivative_weight: Annotated[float, Field(ge=0.0, le=1.0)] = 0.0
    # a velocity loop ([trajectory] quantity = "velocity"): the velocity error one unit of the gains' error stands for;
    # the pid's output is then a fraction of the full actuator command (vdesign.control.velocity)
    error_scale: Q("m/s", "positive") | None = None  # type: ignore[valid-type]
    # ... and the pid output that is the full actuator command (1: the output is that fraction itself)
    command_scale: Annotated[float, Field(gt=0.0)] = 1.0
    # smith predictor model (thesis eq 3-3)
    model_gain: Q("1/s^2", "positive") | None = None  # type: ignore[valid-type]
    model_pole: Q("1/s", ">=0") | None = None  # type: ignore[valid-type]
    model_delay: Q("s", ">=0") | None = None  # type: ignore[valid-type]
    # integral sliding mode (thesis eqs 4-7..4-11, Table III)
    lambda_: Q("1/s", "positive") | None = Field(default=None, alias="lambda")  # type: ignore[valid-type]
    gain: Q("m/s^3", "positive") | None = None  # type: ignore[valid-type]
    boundary_layer: Q("m/s^2", "positive") | None = None  # type: ignore[valid-type]
    # model used by the controller (defaults: the plant's own values)
    bulk_modulus: Q("Pa", "positive") | None = None  # type: ignore[valid-type]
    pump_constant: Q("m^2/s", "positive") | None = None  # type: ignore[valid-type]
    damping: Q("N*s/m", ">=0") | None = None  # type: ignore[valid-type]
    leakage_factor: Q("m^3/(s*Pa)", ">=0") | None = None  # type: ignore[valid-type]
    # lqg (LQG paper eqs 9-20)
    w_i: Annotated[float, Field(gt=0.0)] | None = None
    w_q: Annotated[float, Field(ge=0.0)] | None = None
    w_p: Annotated[float, Field(ge=0.0)] | None = None
    r: Annotated[float, Field(gt=0.0)] | None = None
    # absolute input limits and tracked output, in the state-space model's units (LQG paper: valve 0..10 V)
    u_min: float | None = None
    u_max: float | None = None
    tracked: Annotated[int, Field(ge=0)] = 0
    # estimator: innovations covariance Re (with the model's K), or Qn, Rn for a model without K
    noise_covariance: list[list[float]] | None = None
    process_noise: list[list[float]] | None = None
    measurement_noise: list[list[float]] | None = None

    @model_validator(mode="after")
    def _gains(self) -> ControllerSection:
        required = {
            "pid": ("kp",),
            "smith-pid": ("kp", "model_gain", "model_pole", "model_delay"),
            "smc": ("lambda_", "gain"),
            "lqg": ("w_i", "r"),
        }.get(self.type, ())
        if self.tuning == "auto" and self.type != "lqg":
            required = ()
        missing = [k.rstrip("_") for k in required if getattr(self, k) is None]
        if missing:
            raise ValueError(f"{self.type} controller needs {', '.join(missing)}")
        foreign = [
            k.rstrip("_") for k, types in _LAW_KEYS.items() if getattr(self, k) is not None and self.type not in types
        ]
        if foreign:
            raise ValueError(f"{', '.join(foreign)}: not a key of the {self.type} law (it would be ignored)")
        return self


#: ``[controller]`` keys that belong to some laws only: written for another law they would be ignored.
_LAW_KEYS = (
    dict.fromkeys(("kp", "ki", "kd", "derivative_filter"), ("pid", "smith-pid"))
    | dict.fromkeys(("model_gain", "model_pole", "model_delay"), ("smith-pid",))
    | dict.fromkeys(("lambda_", "gain", "boundary_layer"), ("smc",))
    | dict.fromkeys(("w_i", "w_q", "w_p", "r", "noise_covariance", "process_noise", "measurement_noise"), ("lqg",))
)


def _velocity_quantities(data: Any) -> Any:
    """A velocity reference's ``amplitude`` and ``offset`` read as velocities (m/s), for ``quantity = "velocity"``."""
    if not isinstance(data, dict) or data.get("quantity") != "velocity":
        return data
    converted = dict(data)
    for key in ("amplitude", "offset"):
        if key in converted:
            try:
                converted[key] = to_si(converted[key], "m/s")
            except UnitError as exc:
                raise ValueError(f"{key}: a velocity reference takes a velocity ({exc})") from None
    return converted


class TrajectorySection(_Section):
    """``[trajectory]``: the reference the actuator tracks (or the offset command, for open-loop).

    ``quantity`` says what the reference is and so what the loop controls: the piston ``"position"`` or its
    ``"velocity"`` (then ``amplitude`` and ``offset`` are velocities, a csv column is in a velocity ``unit``, and
    the velocity is measured as ``[sensor]`` says). ``ramp``: linear from ``offset`` to ``offset + amplitude`` over
    ``rise_time`` from ``start``.
    """

    quantity: Literal["position", "velocity"] = "position"
    type: Literal["step", "ramp", "sine", "random", "csv"] = "sine"
    # the duty is the user's: no amplitude, frequency or duration fits every actuator; a command
    # that runs the reference asks for the ones its type needs (TrajectorySection.need)
    amplitude: Q("m") | None = None  # type: ignore[valid-type]
    frequency: Q("Hz", "positive", _FREQUENCY, _MAX_HZ) | None = None  # type: ignore[valid-type]
    duration: Q("s", "positive", _TIME, _MAX_DURATION) | None = None  # type: ignore[valid-type]
    offset: Q("m") = 0.0  # type: ignore[valid-type]
    start: Q("s", ">=0", _TIME, _MAX_DURATION) = 0.0  # type: ignore[valid-type]
    bandwidth: Q("Hz", "positive", _FREQUENCY, _MAX_HZ) = 2.0  # type: ignore[valid-type]
    seed: Annotated[int, Field(ge=0)] = 0
    file: str | None = None
    column: str | None = None
    time_column: str = "time_s"
    unit: str = "mm"
    rise_time: Q("s", ">=0") = 0.0  # type: ignore[valid-type]

    _velocity = model_validator(mode="before")(_velocity_quantities)

    @model_validator(mode="after")
    def _complete(self) -> TrajectorySection:
        if self.type == "csv" and (self.file is None or self.column is None):
            raise ValueError("csv trajectory needs file and column")
        if self.type == "csv" and "bandwidth" not in self.model_fields_set:
            # the causal filter of a recording (vdesign.trajectory.filter_pole) keeps (1 + (f/f_c)^2 (2^(1/4) -
            # 1))^-2 of a component at f and delays it by 0.277/f_c: 99 % at f_c = 6.1 f, 91 % at f_c = 2 f. A
            # corner no one chose shrinks and delays the recording the loop tracks, so it is the study's to give.
            raise ValueError(
                "bandwidth: a csv reference needs it: the -3 dB frequency of the causal low-pass the recording and "
                "its derivatives are taken through, which smooths and delays it (it keeps 99 % of a component at "
                "a sixth of it, delayed by 0.277/bandwidth): give it above the recording's fastest component, "
                'e.g. bandwidth = "20 Hz"'
            )
        if self.type == "ramp" and not self.rise_time > 0.0:
            raise ValueError("rise_time: a ramp needs its duration (a positive rise_time)")
        if self.duration is not None and self.type != "csv" and self.start >= self.duration:
            raise ValueError(
                f"start: the reference starts at {self.start:g} s, not before the end of the run (duration "
                f"{self.duration:g} s): the run would track its offset only"
            )
        return self


class SimulationSection(_Section):
    """``[simulation]``: controller rate and integrator settings."""

    control_rate: Q("Hz", "positive", _RATE, _MAX_CONTROL_RATE) = 1000.0  # type: ignore[valid-type]
    rtol: Annotated[float, Field(gt=0.0, lt=1.0)] = 1e-6
    atol: Annotated[float, Field(gt=0.0, lt=1.0)] = 1e-8
    integrator: Literal["cvodes", "idas", "rk"] = "rk"  # measured: rk 160x real time, cvodes 27x (bench_simulate)
    seed: Annotated[int, Field(ge=0)] = 0
    substeps: Annotated[
        int,
        Field(ge=1),
        _most(1000, "the integrator step adapts to the plant's stiffness by itself; more only asks for work"),
    ] = 2
    metrics_start: Q("s", ">=0") = 0.0  # type: ignore[valid-type]


class SensorSection(_Section):
    """``[sensor]``: how the loop measures the piston (velocity-control paper sec. 2: a potentiometer; velocity by
    differentiation).

    A velocity loop differences the position over one sample and smooths it by a Butterworth low-pass of
    ``velocity_filter`` order at ``velocity_cutoff`` (:mod:`vdesign.control.velocity`): both are required for one,
    no filter fits every rig. ``position_noise`` is the rms of white noise on the reading (0: an ideal sensor; seeded
    by ``[simulation] seed``); ``range`` the potentiometer's useful track, centred on mid-stroke (None: the whole
    stroke is read).
    """

    velocity_filter: Literal["first-order", "second-order"] | None = None
    velocity_cutoff: Q("Hz", "positive", _FREQUENCY, _MAX_HZ) | None = None  # type: ignore[valid-type]
    position_noise: Q("m", ">=0", _CLEARANCE) = 0.0  # type: ignore[valid-type]
    range: Q("m", "positive", _STROKE) | None = None  # type: ignore[valid-type]


class SwashplateSection(_Section):
    """``[swashplate]``: the stepper motor that sets a piston pump's swash angle and the moment it works against.

    The motor (velocity-control paper sec. 3.1.1, :mod:`vdesign.pumps.stepper`): ``step_angle`` per (micro)step,
    ``max_step_rate`` [steps/s, written in Hz], ``max_acceleration`` [steps/s^2, Hz/s], ``holding_torque``. The moment
    (velocity-control paper eqs 10-14, :func:`vdesign.pumps.piston.swashplate_torque`): ``inertia`` J_p,
    ``coulomb_torque`` T_fc, ``damping`` B_p, ``pressure_torque_1`` K_p1, ``pressure_torque_2`` K_p2,
    ``barrel_torque_1`` S_1, ``barrel_torque_2`` S_2. Every key is required: the velocity-control paper gives none of
    them, and a missed-step count against an unknown moment says nothing.
    """

    actuator: Literal["stepper"] = "stepper"
    step_angle: Q("rad", "positive") | None = None  # type: ignore[valid-type]
    max_step_rate: Q("Hz", "positive") | None = None  # type: ignore[valid-type]
    max_acceleration: Q("Hz/s", "positive") | None = None  # type: ignore[valid-type]
    holding_torque: Q("N*m", "positive") | None = None  # type: ignore[valid-type]
    inertia: Q("kg*m^2", ">=0") | None = None  # type: ignore[valid-type]
    coulomb_torque: Q("N*m", ">=0") | None = None  # type: ignore[valid-type]
    damping: Q("N*m*s/rad", ">=0") | None = None  # type: ignore[valid-type]
    pressure_torque_1: Q("N*m/Pa") | None = None  # type: ignore[valid-type]
    pressure_torque_2: Q("N*m/(Pa*rad)") | None = None  # type: ignore[valid-type]
    barrel_torque_1: Q("N*m") | None = None  # type: ignore[valid-type]
    barrel_torque_2: Q("N*m/rad") | None = None  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _complete(self) -> SwashplateSection:
        missing = [k for k in type(self).model_fields if k != "actuator" and getattr(self, k) is None]
        if missing:
            raise ValueError(f"a stepper-driven swashplate needs {', '.join(missing)}")
        return self


if TYPE_CHECKING:  # Q() builds the validated type at run time; the checker sees the SI float it yields
    _Hz = float
else:
    _Hz = Q("Hz", "positive", _FREQUENCY, _MAX_HZ)


class EfficiencySection(_Section):
    """``[efficiency]``: the frequency sweep of ``vdesign efficiency``.

    ``frequencies`` default to :data:`FREQUENCY_SPREAD` times the duty frequency (``[requirements] frequency``,
    else ``[trajectory] frequency``): a quarter of it up to it; a frequency above the duty is outside the envelope
    the pump was sized for, and its runs are reported, not failed. ``mass`` defaults to ``[load] mass``.
    """

    frequencies: (
        Annotated[list[_Hz], Field(min_length=1), _most(50, "each is two closed-loop runs", " frequencies")] | None
    ) = None
    cycles: Annotated[int, Field(ge=1), _most(1000, "the energy per cycle settles within a few cycles")] = 3
    supply_pressure: Q("Pa", "positive") | None = None  # type: ignore[valid-type]  # gauge, as [supply] pressure
    supply_pump_efficiency: Annotated[float, Field(gt=0.0, le=1.0)] = 0.85
    # the load of the sweep when it differs from [load] mass (thesis ch. V drove 29.5 kg on the slide)
    mass: Q("kg", "positive", _MASS) | None = None  # type: ignore[valid-type]


class ValveSection(_Section):
    """``[valve]``: the 4-way proportional valve of the valve-controlled baseline (velocity-control paper sec. 3.2).

    ``size = "auto"`` (default) rates the valve for the duty with
    :func:`vdesign.plants.valve_cylinder.size_baseline` (so the baseline is not a straw man); ``"given"``
    takes ``rated_flow`` as written. Defaults are :class:`vdesign.hydraulics.valve.Valve`'s.
    """

    size: Literal["auto", "given"] = "auto"
    rated_flow: Q("m^3/s", "positive") = 10.0 / 60e3  # type: ignore[valid-type]
    rated_pressure_drop: Q("Pa", "positive") = 35e5  # type: ignore[valid-type]
    natural_frequency: Q("rad/s", "positive") = 2.0 * 3.141592653589793 * 50.0  # type: ignore[valid-type]
    damping: Annotated[float, Field(gt=0.0)] = 0.7
    underlap: Q("m") = 0.0  # type: ignore[valid-type]
    open_centre: bool = False


class SupplySection(_Section):
    """``[supply]``: the constant-pressure supply of the valve baseline (:class:`vdesign.hydraulics.supply.Supply`).

    ``pressure`` is gauge, above the (vented) tank, as catalogues quote it; ``None`` sizes it to the duty
    (:func:`size_baseline`: peak load pressure 2/3 of the supply) unless ``[efficiency] supply_pressure`` gives
    it. ``model = "ideal"`` is a pressure-compensated pump (flow on demand), ``"relief"`` a fixed pump with a
    relief valve (thesis Fig 1-1), ``"load-sensing"`` a load-sensing pump (outlet at the load pressure plus
    ``ls_margin``; :func:`vdesign.plants.valve_cylinder.size_load_sensing`). ``ls_margin`` (gauge, the
    load-sensing margin) is the user's; left out, it is the drop at which the sized valve, fully open, passes its
    flow reserve over the duty's peak flow (the same rule sizes the load-sensing baseline of ``vdesign
    efficiency``). ``losses = "pump"`` (default) charges the supply pump the same leakage, drag
    and friction models as the vane pump (a pump of the study's kind sized for ``pump_flow``, itself sized to the
    duty when not given); ``"efficiency"`` one overall ``pump_efficiency`` (``None`` takes ``[efficiency]
    supply_pump_efficiency``).
    """

    pressure: Q("Pa", "positive") | None = None  # type: ignore[valid-type]
    model: Literal["ideal", "relief", "load-sensing"] = "ideal"
    ls_margin: Q("Pa", "positive") | None = None  # type: ignore[valid-type]
    # "pump": the supply pump pays the vane pump's leakage, drag and friction (vdesign.pumps.losses);
    # "efficiency": one overall efficiency (pump_efficiency) instead
    losses: Literal["pump", "efficiency"] = "pump"
    pump_flow: Q("m^3/s", "positive") | None = None  # type: ignore[valid-type]
    # pressure rise over cracking at full pump flow; None: RELIEF_OVERRIDE_FRACTION of the supply (vdesign.assemble)
    relief_override: Q("Pa", "positive") | None = None  # type: ignore[valid-type]
    pump_efficiency: Annotated[float, Field(gt=0.0, le=1.0)] | None = None

    @model_validator(mode="after")
    def _one_loss_model(self) -> SupplySection:
        if self.pump_efficiency is not None and self.losses == "pump":
            raise ValueError(
                "pump_efficiency: a lumped efficiency needs losses = 'efficiency' (the default 'pump' charges the "
                "supply pump's leakage, drag and friction)"
            )
        return self


#: ``[[requirements.case]]`` kinds and the keys each needs (``required``) and takes besides (``optional``).
CASE_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "sine": (("amplitude", "frequency"), ("offset", "force")),
    "stall": (("force",), ("position",)),
    "no-load-velocity": (("velocity",), ()),
    "bandwidth": (("bandwidth", "amplitude"), ("phase_at", "phase_lag")),
    "dynamic-stiffness": (("stiffness", "frequency", "force"), ("position",)),
}
#: kinds an actuator specification states that the design does not size for yet, with why.
UNSUPPORTED_CASES: dict[str, str] = {
    "duty-cycle": "a profile over time is a [[load.profile]] with a csv trajectory; the design sizes a sine duty",
}


class RequirementCaseSection(_Section):
    """``[[requirements.case]]``: one operating case the design must hold besides the duty (see
    :mod:`vdesign.sizing.requirements`, :class:`vdesign.sizing.requirements.Case`).

    ``kind`` ``"sine"`` (``amplitude``, ``frequency``, optional ``offset`` and a constant ``force`` added to the
    load), ``"stall"`` (a holding ``force``, either way, at zero velocity anywhere in the stroke or at
    ``position``), ``"no-load-velocity"`` (a ``velocity`` to reach with the external load taken off) and
    ``"bandwidth"`` (the -3 dB ``bandwidth`` at a small ``amplitude``; ``phase_at`` with the largest
    ``phase_lag`` there) and ``"dynamic-stiffness"`` (the ``stiffness`` against a sine force disturbance of
    amplitude ``force`` at ``frequency`` on a held position, mid-stroke or ``position``). Forces are positive
    opposing +x, as in ``[load]``.
    """

    name: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_-]{0,31}$")]
    kind: str
    amplitude: Q("m", "positive", _STROKE) | None = None  # type: ignore[valid-type]
    frequency: Q("Hz", "positive", _FREQUENCY, _MAX_HZ) | None = None  # type: ignore[valid-type]
    offset: Q("m", "any", _STROKE) | None = None  # type: ignore[valid-type]
    force: Q("N", "any", _FORCE) | None = None  # type: ignore[valid-type]
    position: Q("m", "any", _STROKE) | None = None  # type: ignore[valid-type]
    velocity: Q("m/s", "positive") | None = None  # type: ignore[valid-type]
    bandwidth: Q("Hz", "positive", _FREQUENCY, _MAX_HZ) | None = None  # type: ignore[valid-type]
    phase_at: Q("Hz", "positive", _FREQUENCY, _MAX_HZ) | None = None  # type: ignore[valid-type]
    phase_lag: Q("rad", "positive") | None = None  # type: ignore[valid-type]
    stiffness: Q("N/m", "positive") | None = None  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _keys_of_kind(self) -> RequirementCaseSection:
        if self.kind in UNSUPPORTED_CASES:
            raise ValueError(f"kind {self.kind!r} is not supported: {UNSUPPORTED_CASES[self.kind]}")
        if self.kind not in CASE_KEYS:
            raise ValueError(f"kind {self.kind!r}: not one of {', '.join(CASE_KEYS)}")
        required, optional = CASE_KEYS[self.kind]
        given = {k for k in self.model_fields_set if k not in ("name", "kind") and getattr(self, k) is not None}
        missing = [k for k in required if k not in given]
        if missing:
            raise ValueError(f"case {self.name!r} ({self.kind}) needs {', '.join(missing)}")
        extra = sorted(given - set(required) - set(optional))
        if extra:
            raise ValueError(f"case {self.name!r} ({self.kind}) does not take {', '.join(extra)}")
        if self.kind in ("stall", "dynamic-stiffness") and self.force is not None and self.force <= 0.0:
            raise ValueError(f"case {self.name!r}: the {self.kind} force acts either way; give its magnitude (> 0)")
        if (self.phase_at is None) != (self.phase_lag is None):
            raise ValueError(f"case {self.name!r}: give phase_at and phase_lag together")
        return self


class RequirementsSection(_Section):
    """``[requirements]``: what the actuator must do; ``vdesign design`` sizes a vane (or piston) pump to it.

    Keys left out fall back to the study's ``[cylinder]``, ``[load]``, ``[pump]``, ``[stator]``, ``[trajectory]``
    and ``[fluid]`` sections (see :mod:`vdesign.sizing.requirements`, which also documents every default).
    """

    bore: Q("m", "positive", _BORE) | None = None  # type: ignore[valid-type]
    bore_range: tuple[Q("m", "positive", _BORE), Q("m", "positive", _BORE)] | None = None  # type: ignore[valid-type]
    rod: Q("m", ">=0", _BORE) | None = None  # type: ignore[valid-type]
    stroke: Q("m", "positive", _STROKE) | None = None  # type: ignore[valid-type]
    dead_volume: Q("m^3", ">=0", _VOLUME) | None = None  # type: ignore[valid-type]
    mass: Q("kg", "positive", _MASS) | None = None  # type: ignore[valid-type]
    viscous: Q("N*s/m", ">=0") | None = None  # type: ignore[valid-type]
    coulomb: Q("N", ">=0") | None = None  # type: ignore[valid-type]
    spring: Q("N/m", ">=0") | None = None  # type: ignore[valid-type]
    amplitude: Q("m", "positive", _STROKE) | None = None  # type: ignore[valid-type]
    frequency: Q("Hz", "positive", _FREQUENCY, _MAX_HZ) | None = None  # type: ignore[valid-type]
    speed: Q("rad/s", "positive", _SPEED) | None = None  # type: ignore[valid-type]
    max_pressure: Q("Pa", "positive", _PRESSURE) | None = None  # type: ignore[valid-type]
    min_volumetric_efficiency: Annotated[Q(""), Field(gt=0.0, lt=1.0)] = 0.8  # type: ignore[valid-type]
    bandwidth: Q("Hz", "positive") | None = None  # type: ignore[valid-type]
    natural_frequency_ratio: Annotated[float, Field(gt=0.0)] = 3.0
    bulk_modulus: Q("Pa", "positive") | None = None  # type: ignore[valid-type]
    stator_force_limit: Q("N", "positive", _FORCE) | None = None  # type: ignore[valid-type]
    stator_bandwidth: Q("Hz", "positive", _FREQUENCY, _MAX_HZ) | None = None  # type: ignore[valid-type]
    stator_moving_mass: Q("kg", ">=0", _MASS) | None = None  # type: ignore[valid-type]
    stator_friction: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.15
    axial_clearance: Q("m", "positive") | None = None  # type: ignore[valid-type]
    tip_clearance: Q("m", "positive") | None = None  # type: ignore[valid-type]
    side_clearance: Q("m", "positive") | None = None  # type: ignore[valid-type]
    min_rotor_gap: Q("m", "positive") = 50e-6  # type: ignore[valid-type]
    shaft_radius: Q("m", "positive", _RADIUS) | None = None  # type: ignore[valid-type]
    min_hub_wall: Q("m", "positive") = 0.001  # type: ignore[valid-type]
    slot_depth_ratio: Annotated[float, Field(gt=0.0, lt=1.0)] = 0.5
    max_slot_fraction: Annotated[float, Field(gt=0.0, lt=1.0)] = 0.5
    port_volume: Q("m^3", ">=0") = 0.5e-6  # type: ignore[valid-type]
    vane_stress_limit: Q("Pa", "positive") = 90e6  # type: ignore[valid-type]
    ring_stress_limit: Q("Pa", "positive") = 8e6  # type: ignore[valid-type]
    ripple_limit: Q("", "positive") = 0.4  # type: ignore[valid-type]
    tip_speed_limit: Q("m/s", "positive") = 10.0  # type: ignore[valid-type]
    flow_margin: Q("", ">=0") = 0.2  # type: ignore[valid-type]
    # shaft energy per duty cycle at most this (the epsilon of a mass versus input-energy Pareto front)
    max_input_energy: Q("J", "positive") | None = None  # type: ignore[valid-type]
    # swashplate piston pump ([design] pump = "piston"; the defaults are documented in vdesign.sizing.piston)
    swash_angle_limit: Q("rad", "positive", None, _SWASH_LIMIT) = math.radians(20.0)  # type: ignore[valid-type]
    piston_speed_limit: Q("m/s", "positive") = 5.0  # type: ignore[valid-type]
    port_velocity_limit: Q("m/s", "positive") = 8.0  # type: ignore[valid-type]
    block_stress_limit: Q("Pa", "positive") = 100e6  # type: ignore[valid-type]
    min_ligament_ratio: Annotated[float, Field(gt=0.0, lt=1.0)] = 0.2
    slipper_balance: Annotated[float, Field(gt=0.5, le=1.0)] = 0.95
    slipper_pressure_limit: Q("Pa", "positive") = 10e6  # type: ignore[valid-type]
    piston_clearance: Q("m", "positive", _CLEARANCE) | None = None  # type: ignore[valid-type]
    slipper_clearance: Q("m", "positive", _CLEARANCE) | None = None  # type: ignore[valid-type]
    valve_plate_clearance: Q("m", "positive", _CLEARANCE) | None = None  # type: ignore[valid-type]
    # n V^(1/3), slipper speed, slipper p*v, bore side pressure: the A10VSO series' envelope (vdesign.sizing.piston)
    speed_size_limit: Q("m/s", "positive") = 9.55  # type: ignore[valid-type]
    slipper_speed_limit: Q("m/s", "positive") = 10.5  # type: ignore[valid-type]
    slipper_pv_limit: Q("Pa*m/s", "positive") = 15.5e6  # type: ignore[valid-type]
    side_pressure_limit: Q("Pa", "positive") = 12e6  # type: ignore[valid-type]
    retainer_force: Q("N", ">=0") = 0.0  # type: ignore[valid-type]
    # operating cases the design holds besides the duty ([[requirements.case]], vdesign.sizing.requirements.Case)
    case: Annotated[list[RequirementCaseSection], BeforeValidator(_profiles), _most(16, "each case is a run")] = Field(
        default_factory=list
    )

    @model_validator(mode="after")
    def _consistent(self) -> RequirementsSection:
        if self.bore is not None and self.bore_range is not None:
            raise ValueError("give bore or bore_range, not both")
        if self.bore_range is not None and self.bore_range[0] > self.bore_range[1]:
            raise ValueError("bore_range: the lower bound exceeds the upper")
        names = [c.name for c in self.case]
        if {"duty", "quasi-static"} & set(names) or len(set(names)) != len(names):
            raise ValueError(
                "case: each case needs its own name ('duty' and 'quasi-static' name the duty and its slow end)"
            )
        return self


if TYPE_CHECKING:  # Q() builds the validated type at run time; the checker sees the SI floats it yields
    _Bounds = tuple[float, float]
else:
    _Bounds = tuple[Q("m", "positive"), Q("m", "positive")]


class DesignSection(_Section):
    """``[design]``: the search box, vane (or piston) counts and objective of ``vdesign design``."""

    stator_radius: _Bounds = (0.008, 0.040)
    rotor_radius: _Bounds = (0.006, 0.038)
    vane_width: _Bounds = (0.001, 0.006)
    depth: _Bounds = (0.004, 0.040)
    max_offset: _Bounds = (0.0002, 0.003)
    # every count in the span is one solver (vdesign.budget counts them)
    vane_counts: tuple[
        Annotated[int, Field(ge=2), _most(64, _VANES)], Annotated[int, Field(ge=2), _most(64, _VANES)]
    ] = (
        3,
        12,
    )
    objective: Literal["mass", "envelope", "input_energy"] = "mass"
    tracking_error_limit: Q("", "positive") = 0.1  # type: ignore[valid-type]
    starts: Annotated[int, Field(ge=0), _most(20, "starts beyond a few find the same optima")] = 3
    tolerance: Annotated[float, Field(gt=0.0, lt=0.1)] = 1e-6
    # "catalogue": the shaft torque over the duty and at p_max must fit a motor of the catalogue (vdesign.sizing.drive)
    motor: Literal["none", "catalogue"] = "none"
    motors: str | None = None  # motor catalogue CSV, relative to the study file [default: the bundled one]
    # which pump to size; None: the [pump] type (vdesign.sizing.piston sizes the swashplate piston pump)
    pump: Literal["vane", "piston"] | None = None
    piston_counts: tuple[
        Annotated[int, Field(ge=3), _most(25, _PISTONS)], Annotated[int, Field(ge=3), _most(25, _PISTONS)]
    ] = (5, 11)
    # counts whose objective is within this fraction of the best are equal: the fewest pistons wins (odd first)
    piston_count_tolerance: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.1
    piston_diameter: _Bounds = (0.003, 0.040)
    pitch_radius: _Bounds = (0.006, 0.100)
    max_angle: tuple[Q("rad", "positive", None, _SWASH_BOUND), Q("rad", "positive", None, _SWASH_BOUND)] = (  # type: ignore[valid-type]
        math.radians(2.0),
        math.radians(25.0),
    )
    # shaft speed bounds: the speed is a design variable; None keeps the requirement's speed
    speed: tuple[Q("rad/s", "positive", _SPEED), Q("rad/s", "positive", _SPEED)] | None = None  # type: ignore[valid-type]
    # robust sizing over [uncertainty] (vdesign.sizing.robust): "corners" holds every constraint at its worst
    # corner of the declared ranges; "yield" meets yield_target (a fraction) on robust_samples samples
    robust: Literal["none", "corners", "yield"] = "none"
    # "codesign": the vane geometry and the SMC gains chosen together with the closed-loop duty in the problem,
    # from the sequential design (vdesign.sizing.codesign)
    method: Literal["sequential", "codesign"] = "sequential"
    yield_target: Annotated[float, Field(gt=0.0, lt=1.0)] | None = None
    # samples of the yield design (default [uncertainty] samples); the check re-samples as many with seed + 1
    robust_samples: Annotated[int, Field(ge=10), _most(100_000, "each sample is a requirement and a check")] | None = (
        None
    )

    @model_validator(mode="after")
    def _ordered(self) -> DesignSection:
        for key in ("stator_radius", "rotor_radius", "vane_width", "depth", "max_offset", "piston_diameter",
                    "pitch_radius", "max_angle", "speed"):  # fmt: skip
            bounds = getattr(self, key)
            if bounds is not None and bounds[0] > bounds[1]:
                raise ValueError(f"{key}: the lower bound exceeds the upper")
        if self.vane_counts[0] > self.vane_counts[1]:
            raise ValueError("vane_counts: the lower count exceeds the upper")
        if self.piston_counts[0] > self.piston_counts[1]:
            raise ValueError("piston_counts: the lower count exceeds the upper")
        if self.robust == "yield" and self.yield_target is None:
            raise ValueError('yield_target: needed with robust = "yield" (the fraction of pumps that must pass)')
        if self.robust != "yield" and self.yield_target is not None:
            raise ValueError('yield_target: only with robust = "yield"')
        if self.method == "codesign":
            if self.robust != "none":
                raise ValueError('method: "codesign" does not combine with robust sizing (robust = "none")')
            if self.pump == "piston":
                raise ValueError('method: "codesign" sizes a vane pump, not pump = "piston"')
            if self.objective != "mass":
                raise ValueError('method: "codesign" minimises the mass (objective = "mass")')
        return self


#: Most axes of a sweep grid: each multiplies the points; 8 axes of 3 values are already 6561 points.
MAX_AXES = 8
#: Most values on one axis of a sweep grid (the grid is also bounded as a whole by :mod:`vdesign.budget`).
MAX_AXIS_VALUES = 10_000


class SweepSection(_Section):
    """``[sweep]``: repeat the study over a grid of dotted keys (or a cases CSV) and keep the Pareto front.

    ``axes`` maps a dotted study key to a list of values or to ``{start, stop, count, scale}``:
    ``axes = { "requirements.frequency" = ["1 Hz", "2 Hz"] }``. ``objectives`` names two output columns
    (e.g. ``["mass_kg", "energy_in_J"]``) and ``senses`` their directions.
    """

    evaluate: Literal["design", "pump"] = "design"
    axes: dict[str, Any] = Field(default_factory=dict)
    cases: str | None = None
    objectives: list[str] = Field(default_factory=list)
    senses: list[Literal["min", "max"]] = Field(default_factory=list)
    # the cases are pumps stacked on one drive shaft (thesis Fig 2-10): also write their totals (stack.csv)
    stack: bool = False
    # a mass versus input-energy Pareto front by an epsilon-constraint schedule of this many points
    epsilon: Annotated[int, Field(ge=2), _most(200, "a front of 200 points resolves any trade-off")] | None = None

    @model_validator(mode="after")
    def _consistent(self) -> SweepSection:
        if self.objectives and len(self.objectives) != 2:
            raise ValueError(f"objectives: a Pareto front needs two output columns, got {len(self.objectives)}")
        if self.senses and len(self.senses) != len(self.objectives):
            raise ValueError("senses: give one direction (min or max) per objective")
        if len(self.axes) > MAX_AXES:
            raise ValueError(f"axes: at most {MAX_AXES} axes (a grid of more is not a study), got {len(self.axes)}")
        for path, spec in self.axes.items():
            values = len(spec) if isinstance(spec, list) else spec.get("count") if isinstance(spec, dict) else 1
            if isinstance(values, int) and not isinstance(values, bool) and values > MAX_AXIS_VALUES:
                raise ValueError(
                    f"axes: {path!r} has {values} values, above the limit {MAX_AXIS_VALUES} per axis (the work "
                    "estimate bounds the whole grid)"
                )
            section = path.split(".", 1)[0]
            if "." not in path:
                raise ValueError(f"axes: {path!r} is not a dotted study key like 'requirements.frequency'")
            if section not in _SECTION_NAMES:
                close = difflib.get_close_matches(section, _SECTION_NAMES, n=1, cutoff=0.6)
                hint = f" (did you mean '{close[0]}'?)" if close else f" (sections are {', '.join(_SECTION_NAMES)})"
                raise ValueError(f"axes: {path!r} names no study section {section!r}{hint}")
        return self

    def need_points(self, where: str, cases_given: bool) -> None:
        """Refuse a ``[sweep]`` that names no point: no axes, no cases file and no epsilon schedule (the run
        would evaluate the study once and call it a sweep). ``cases_given``: a cases file comes from elsewhere
        (``--cases``)."""
        if not self.axes and self.cases is None and self.epsilon is None and not cases_given:
            raise StudyError(
                f"{where}: [sweep] names no point (no axes, no cases file, no epsilon): nothing to sweep (give "
                '[sweep.axes], cases = "file.csv" or --cases, or epsilon)'
            )


#: Most samples of a robust run (the work estimate bounds it as a whole; a million checks is hours of work).
MAX_SAMPLES = 1_000_000


class UncertaintySection(_Section):
    """``[uncertainty]``: distributions on numeric study keys and the sampling of ``vdesign robust``.

    ``inputs`` maps a dotted study key to ``{dist = "normal", mean, std}``, ``{dist = "uniform", low, high}``,
    ``{dist = "triangular", low, mode, high}`` or a tolerance ``{tol = "±5 um"}`` about the nominal
    (:mod:`vdesign.uncertainty`, which checks keys, forms and units when the file is read). ``samples``,
    ``method`` and ``seed`` are the run's unless the command line gives them.
    """

    inputs: dict[str, Any] = Field(default_factory=dict)
    samples: Annotated[int, Field(ge=1), _most(MAX_SAMPLES, "a million checks are hours of work")] | None = None
    method: Literal["mc", "lhs", "sobol"] | None = None
    seed: Annotated[int, Field(ge=0)] | None = None
    # a normal input's corner for worst-case design: mean +- 3 std covers 99.73 % of it (vdesign.uncertainty.corners)
    corner_sigmas: Annotated[float, Field(gt=0.0, le=6.0)] = 3.0

    @field_validator("inputs", mode="after")
    @classmethod
    def _inputs(cls, value: dict[str, Any]) -> dict[str, Any]:
        try:
            return check_inputs(value)
        except StudyError as exc:
            raise ValueError(str(exc)) from None


_SECTION_NAMES = (
    "plant",
    "pump",
    "fluid",
    "cylinder",
    "circuit",
    "load",
    "stator",
    "controller",
    "trajectory",
    "simulation",
    "sensor",
    "swashplate",
    "efficiency",
    "valve",
    "supply",
    "requirements",
    "design",
)


_ISO_CLASS_RE = r"(?:[A-Z]{1,2}|[a-z]{1,2})(?:01|0|1[0-8]|[1-9])"  # ISO 286-1: deviation letters, an IT grade


def _iso_class(value: Any) -> str:
    import re

    if not isinstance(value, str) or re.fullmatch(_ISO_CLASS_RE, value) is None:
        raise ValueError(f'must be an ISO 286 tolerance class such as "H7" (hole) or "g6" (shaft), got {value!r}')
    return value


_ISO_CLASS = Annotated[str, BeforeValidator(_iso_class)]


class DrawingSection(_Section):
    """``[drawing]``: the ISO 286 tolerance classes ``vdesign export`` writes on the part drawings.

    Each is a class like ``"H7"`` (a hole) or ``"g6"`` (a shaft); a class left out is drawn as the nominal size
    with no class, and the drawing says so.
    """

    bore: _ISO_CLASS | None = None  # stator ring bore 2R (a hole, e.g. H7)
    rotor: _ISO_CLASS | None = None  # rotor diameter 2r (a shaft, e.g. g6)
    slot: _ISO_CLASS | None = None  # vane slot width (a hole, e.g. H7)
    vane: _ISO_CLASS | None = None  # vane thickness W (a shaft, e.g. h6)
    depth: _ISO_CLASS | None = None  # rotor and vane depth L (e.g. h6)


_SECTIONS: dict[str, type[_Section]] = {
    "plant": PlantSection,
    "pump": PumpSection,
    "fluid": FluidSection,
    "cylinder": CylinderSection,
    "circuit": CircuitSection,
    "load": LoadSection,
    "stator": StatorSection,
    "controller": ControllerSection,
    "trajectory": TrajectorySection,
    "simulation": SimulationSection,
    "sensor": SensorSection,
    "swashplate": SwashplateSection,
    "efficiency": EfficiencySection,
    "valve": ValveSection,
    "supply": SupplySection,
    "requirements": RequirementsSection,
    "design": DesignSection,
    "sweep": SweepSection,
    "drawing": DrawingSection,
    "uncertainty": UncertaintySection,
}
_SECTION_OF: dict[type[_Section], str] = {model: key for key, model in _SECTIONS.items()}


#: Keys that define the problem and have no default, with why: a command that needs one
#: stops with a message naming it (:meth:`_Section.need`).
REQUIRED: dict[str, str] = {
    "fluid.preset": "the liquid: water and oil differ tenfold in viscosity",
    "pump.speed": "the shaft speed of the drive",
    "pump.stator_radius": "vane pump geometry",
    "pump.rotor_radius": "vane pump geometry",
    "pump.vane_width": "vane pump geometry",
    "pump.depth": "vane pump geometry",
    "pump.vane_count": "vane pump geometry",
    "pump.max_offset": "the stator travel of the pump",
    "pump.rated_pressure": "the pressure the pump is reported at",
    "cylinder.bore": "the actuator's bore",
    "cylinder.stroke": "the actuator's stroke",
    "load.mass": "the moving mass",
    "trajectory.amplitude": "the duty's amplitude (or step height)",
    "trajectory.frequency": "the duty's sine frequency",
    "trajectory.duration": "how long the run lasts",
    "requirements.max_pressure": "the pressure the pump must hold",
    "requirements.stator_force_limit": "the stator actuator's force (or [stator] force_limit)",
    "requirements.stator_moving_mass": "what moves with the stator ring (or [stator] mass)",
    "requirements.shaft_radius": "the drive shaft the rotor sits on",
    "requirements.speed": "the shaft speed (or [pump] speed)",
    "requirements.stator_bandwidth": "the stator actuator's bandwidth (or [stator] bandwidth)",
}

#: Keys whose default is a stated rule rather than the user's, with its SI unit and the rule: a run lists the ones
#: its study left out (:func:`defaults_used`), so a default is never silent.
REPORTED_DEFAULTS: dict[str, tuple[str, str]] = {
    "load.viscous": ("N*s/m", "no viscous friction"),
    "load.coulomb": ("N", "no Coulomb friction"),
    "cylinder.precharge": ("Pa", "filled at the standard atmosphere"),
    "circuit.type": ("", "follows [cylinder] type: closed for double-rod, single-rod-pocv for single-rod"),
    "stator.model": ("", "the stator follows its command at once"),
    "simulation.control_rate": ("Hz", "a common servo rate"),
    "requirements.min_volumetric_efficiency": ("", "leakage at most a fifth of the flow"),
    "requirements.natural_frequency_ratio": ("", "hydraulic mode 3x above the duty"),
    "requirements.flow_margin": ("", "flow reserve"),
    "requirements.stator_friction": ("", "steel guide friction"),
    "requirements.min_rotor_gap": ("m", "rotor clear of the ring at full offset"),
    "requirements.min_hub_wall": ("m", "wall between shaft and slots"),
    "requirements.slot_depth_ratio": ("", "as VaneGeometry"),
    "requirements.max_slot_fraction": ("", "as VaneGeometry"),
    "requirements.port_volume": ("m^3", "port passages per side"),
    "requirements.vane_stress_limit": ("Pa", "tool steel yield over 4"),
    "requirements.ring_stress_limit": ("Pa", "carbon-graphite strength over 4"),
    "requirements.ripple_limit": ("", "peak-to-peak ripple over mean flow"),
    "requirements.tip_speed_limit": ("m/s", "graphite and steel vanes"),
    "requirements.swash_angle_limit": ("rad", "swashplate hold-down and piston side load"),
    "requirements.piston_speed_limit": ("m/s", "mean piston speed"),
    "requirements.port_velocity_limit": ("m/s", "flow velocity in the valve-plate kidney"),
    "requirements.block_stress_limit": ("Pa", "steel block yield over 4"),
    "requirements.min_ligament_ratio": ("", "block between bores over the bore"),
    "requirements.slipper_balance": ("", "slipper film carries this share of the piston force"),
    "requirements.slipper_pressure_limit": ("Pa", "contact pressure on the slipper land"),
    "requirements.speed_size_limit": ("m/s", "n V^(1/3) of the Rexroth A10VSO series"),
    "requirements.slipper_speed_limit": ("m/s", "slipper sliding speed of the A10VSO series"),
    "requirements.slipper_pv_limit": ("Pa*m/s", "slipper p*v of the A10VSO series at 280 bar"),
    "requirements.side_pressure_limit": ("Pa", "piston bore side pressure of the A10VSO series at 350 bar"),
    "requirements.retainer_force": ("N", "no retainer: the charge holds the slippers"),
}

#: Keys of :data:`REPORTED_DEFAULTS` that only one pump's design uses (a run of the other pump does not list them).
VANE_ONLY_DEFAULTS = frozenset(
    f"requirements.{k}"
    for k in ("stator_friction", "min_rotor_gap", "min_hub_wall", "slot_depth_ratio", "max_slot_fraction",
              "port_volume", "vane_stress_limit", "ring_stress_limit", "tip_speed_limit")
)  # fmt: skip
PISTON_ONLY_DEFAULTS = frozenset(
    f"requirements.{k}"
    for k in ("swash_angle_limit", "piston_speed_limit", "port_velocity_limit", "block_stress_limit",
              "min_ligament_ratio", "slipper_balance", "slipper_pressure_limit", "speed_size_limit",
              "slipper_speed_limit", "slipper_pv_limit", "side_pressure_limit", "retainer_force")
)  # fmt: skip


def _one_line(value: str) -> str:
    bad = next((c for c in value if unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp")), None)
    if bad is not None:
        raise ValueError(
            f"contains the control character U+{ord(bad):04X} at position {value.index(bad)}: a name is one "
            "line of printable text (it titles plots and tables)"
        )
    return value


class Study(_Section):
    """A validated study: every section present (defaults where the file is silent), SI floats inside."""

    name: Annotated[str, _most(MAX_NAME_LENGTH, _NAME, " characters"), AfterValidator(_one_line)] = "study"
    description: Annotated[str, _most(MAX_DESCRIPTION_LENGTH, "one paragraph", " characters")] = ""
    notes: Annotated[str, _most(MAX_NOTES_LENGTH, "several pages of text", " characters")] = ""
    plant: PlantSection = PlantSection()
    pump: PumpSection = PumpSection()
    fluid: FluidSection = FluidSection()
    cylinder: CylinderSection = CylinderSection()
    circuit: CircuitSection = CircuitSection()
    load: LoadSection = LoadSection()
    stator: StatorSection = StatorSection()
    controller: ControllerSection = ControllerSection()  # smc, gains tuned to the plant (vdesign.control.tuning)
    trajectory: TrajectorySection = TrajectorySection()
    simulation: SimulationSection = SimulationSection()
    sensor: SensorSection = SensorSection()
    swashplate: SwashplateSection | None = None
    efficiency: EfficiencySection = EfficiencySection()
    valve: ValveSection | None = None
    supply: SupplySection | None = None
    requirements: RequirementsSection | None = None
    design: DesignSection | None = None
    sweep: SweepSection | None = None
    drawing: DrawingSection = DrawingSection()
    uncertainty: UncertaintySection | None = None
    source: str | None = Field(default=None, exclude=True)
    raw: dict[str, Any] = Field(default_factory=dict, exclude=True)

    @model_validator(mode="after")
    def _circuit_follows_the_cylinder(self) -> Study:
        # [circuit] type left out: the circuit the cylinder can run in (a single-rod cylinder's unequal flows need
        # the pilot-operated checks to an accumulator; a double-rod one runs closed); defaults_used states it
        if "type" not in self.circuit.model_fields_set and self.cylinder.type == "single-rod":
            circuit = self.circuit.model_copy(update={"type": "single-rod-pocv"})
            object.__setattr__(circuit, "__pydantic_fields_set__", set(self.circuit.model_fields_set))  # not given
            object.__setattr__(self, "circuit", circuit)
        return self

    @classmethod
    def from_dict(cls, data: dict[str, Any], name: str | None = None, source: str | None = None) -> Study:
        """A study from a mapping laid out as a study file (sections as dicts, quantities as ``"17 mm"``).

        Validated exactly as :func:`parse_study` validates a file; see there for the parameters.

        >>> Study.from_dict({"cylinder": {"bore": "25 mm"}}, name="mine").cylinder.bore
        0.025
        """
        return parse_study(data, name=name, source=source)

    def with_changes(self, changes: dict[str, Any] | None = None, /, **keys: Any) -> Study:
        """A copy with dotted study keys set, validated like a study file.

        Parameters
        ----------
        changes : dict, optional
            ``{"requirements.bore": "25 mm", "pump.vane_count": 6}``: dotted keys as in a sweep axis, values
            as written in a study file (a bare number is SI).
        **keys
            The same with ``__`` for the dot (Python names cannot hold dots): ``requirements__bore="25 mm"``.

        >>> base = Study.from_dict({"cylinder": {"bore": "25 mm"}}, name="mine")
        >>> base.with_changes({"cylinder.bore": "32 mm"}, load__mass="3 kg").cylinder.bore
        0.032
        >>> base.cylinder.bore  # the original is unchanged
        0.025
        """
        import copy
        from collections.abc import Mapping

        if changes is not None and not isinstance(changes, Mapping):
            raise StudyError(f"with_changes: changes are a mapping of dotted keys, got {type(changes).__name__}")
        raw = copy.deepcopy(self.raw)
        items = list((changes or {}).items()) + [(k.replace("__", "."), v) for k, v in keys.items()]
        for path, value in items:
            if not isinstance(path, str) or not all(path.split(".")):
                raise StudyError(f"with_changes: {path!r} is not a dotted study key like 'load.mass'")
            parts = str(path).split(".")
            node = raw
            for depth, part in enumerate(parts[:-1]):
                child = node.setdefault(part, {})
                if not isinstance(child, dict):
                    raise StudyError(f"{'.'.join(parts[: depth + 1])}: is not a table, cannot set {path}")
                node = child
            node[parts[-1]] = value
        return parse_study(raw, name=self.name, source=self.source)


# ------------------------------------------------------------------------------------------------ validation
def _valid_keys(model: type[BaseModel]) -> list[str]:
    keys = []
    for name, field in model.model_fields.items():
        if field.exclude:
            continue
        keys.append(field.alias or name)
    return keys


def _model_at(path: tuple[Any, ...]) -> type[BaseModel] | None:
    model: type[BaseModel] = Study
    for part in path:
        if model is Study and part in _SECTIONS:
            model = _SECTIONS[part]
        else:
            return None
    return model


#: Keys that studies used to accept and no model read: an unknown key now, with what to write instead.
_RETIRED = {
    "pump.hub_radius": "the rotor hub under the vane slots follows from requirements.shaft_radius, "
    "requirements.slot_depth_ratio and requirements.min_hub_wall",
}


def _format_error(error: ErrorDetails) -> str:
    loc = tuple(p for p in error["loc"] if not (isinstance(p, str) and p.startswith("function-")))
    dotted = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in loc).lstrip(".") or "study"
    kind = error["type"]
    if kind == "extra_forbidden":
        key = str(loc[-1])
        parent = _model_at(loc[:-1])
        home = [section for section, model in _SECTIONS.items() if key in _valid_keys(model)]
        hint = ""
        if home and (parent is None or parent is Study or key not in _valid_keys(parent)):
            hint = f" (it belongs in [{home[0]}])"
        elif parent is not None:
            close = difflib.get_close_matches(key, _valid_keys(parent), n=1, cutoff=0.6)
            if close:
                hint = f" (did you mean '{close[0]}'?)"
            elif parent is Study:
                hint = f" (sections are {', '.join(sorted(_SECTIONS))})"
        if dotted in _RETIRED:
            hint = f" ({_RETIRED[dotted]})"
        return f"{dotted}: unknown key{hint}"
    message = str(error["msg"])
    for prefix in ("Value error, ", "Assertion failed, "):
        message = message.removeprefix(prefix)
    if kind == "literal_error":
        message = f"must be one of {error.get('ctx', {}).get('expected', '')}, got {error.get('input')!r}"
    if message.startswith("Input should be ") and isinstance(error.get("input"), (int, float, str)):
        # pydantic's own constraint messages name the bound, not the value that broke it
        given = repr(error["input"])
        given = given if len(given) <= 60 else given[:60] + "..."
        message = f"must be {message.removeprefix('Input should be ')}, got {given}"
    message = message.strip() or f"invalid value {error.get('input')!r} ({kind})"
    if message.startswith("["):  # an item of a list field: "plant.A[0][1]: ..."
        return f"{dotted}{message}"
    key, sep, rest = message.partition(": ")
    model = _model_at(loc)
    if sep and model is not None and key in _valid_keys(model):  # a section's check naming its key: "cylinder.rod"
        return f"{dotted}.{key}: {rest}"
    return f"{dotted}: {message}"


def _check_misplaced(data: dict[str, Any]) -> None:
    """Top-level keys that are really section keys (``stator_radius = ...`` above ``[pump]``)."""
    for key, value in data.items():
        if key in _SECTIONS and not isinstance(value, dict):
            raise StudyError(f"{key}: must be a table ([{key}]), got {type(value).__name__}")


def parse_study(data: dict[str, Any], name: str | None = None, source: str | None = None) -> Study:
    """Validate a study from a parsed TOML mapping.

    Parameters
    ----------
    data : dict
        The TOML content.
    name : str, optional
        The study's name when the file gives none (normally the file stem).
    source : str, optional
        Where the study came from (a path), kept for messages and relative file look-ups.

    Returns
    -------
    Study
        Every section validated, quantities as SI floats.

    Raises
    ------
    StudyError
        One line naming the dotted path of the first problem: also for a ``data`` that is no mapping, a key that
        is no string, or tables nested deeper than :data:`MAX_NESTING`.

    Notes
    -----
    The study keeps a deep copy of ``data`` (its ``raw``): a later edit of the caller's mapping changes neither
    the study nor the studies :meth:`Study.with_changes` and sweeps derive from it.
    """
    data = _own_copy(data)
    _check_misplaced(data)
    for key in data:
        field = Study.model_fields.get(key)
        if field is not None and field.exclude:  # source, raw: set by the loader, never by a file
            raise StudyError(f"{key}: unknown key (an internal field of a study, not a study-file key)")
    payload = dict(data)
    if name is not None and "name" not in payload:
        payload["name"] = name
    try:
        study = Study.model_validate(payload)
    except ValidationError as exc:
        raise StudyError(_format_error(exc.errors()[0])) from None
    return study.model_copy(update={"source": source, "raw": data})


# ------------------------------------------------------------------------------------- field units
def field_unit(annotation: Any) -> str | None:
    """The SI unit a study field is parsed into (from the ``Q(unit)`` validator in its annotation)."""
    from pydantic.functional_validators import BeforeValidator

    for meta in getattr(annotation, "__metadata__", ()):
        if isinstance(meta, BeforeValidator):
            for cell in meta.func.__closure__ or ():
                if isinstance(cell.cell_contents, str):
                    return cell.cell_contents
    for arg in typing.get_args(annotation):
        unit = field_unit(arg)
        if unit is not None:
            return unit
    return None


def field_si_unit(path: str) -> str | None:
    """The SI unit a dotted study key is parsed into (``""`` dimensionless), or None when it is no quantity."""
    import typing

    from pydantic import BaseModel

    model: type[BaseModel] = Study
    parts = path.split(".")
    for depth, part in enumerate(parts):
        fields = {info.alias or name: info for name, info in model.model_fields.items()}
        info = fields.get(part)
        if info is None:
            return None
        annotation = typing.Annotated[(info.annotation, *info.metadata)] if info.metadata else info.annotation
        if depth == len(parts) - 1:
            return field_unit(annotation)
        nested = [a for a in typing.get_args(info.annotation) or (info.annotation,) if isinstance(a, type)]
        sections = [a for a in nested if issubclass(a, BaseModel)]
        if not sections:
            return None
        model = sections[0]
    return None


#: Deepest nesting of tables and arrays a study may have. The schema's deepest value is a matrix in a section
#: (``[plant] A = [[...]]``, depth 3) or a sweep range (``[sweep] axes = {key = {start = ...}}``, depth 3); 16

#: leaves room for any honest file and keeps recursive readers (tomllib, the merge of ``extends``) bounded.
MAX_NESTING = 16
#: Longest ``extends`` chain followed (a study extends a base that extends another ...); 32 is far beyond any
#: honest layering of studies and keeps a generated chain from exhausting the stack.


def _own_copy(data: Any) -> dict[str, Any]:
    """A deep copy of a study mapping, checked to be one: a mapping, string keys, at most :data:`MAX_NESTING` deep."""
    import copy
    from collections.abc import Mapping

    if not isinstance(data, Mapping):
        raise StudyError(
            f"a study is a mapping of sections laid out as a study file (a dict), got {type(data).__name__}"
        )
    if _depth(data) > MAX_NESTING:
        raise StudyError(f"tables or arrays nested too deep (at most {MAX_NESTING} levels)")
    stack: list[tuple[Any, str]] = [(data, "")]
    while stack:  # every key a string, found without recursion (the depth is bounded above)
        node, where = stack.pop()
        if isinstance(node, Mapping):
            for key, child in node.items():
                if not isinstance(key, str):
                    raise StudyError(f"{where or 'the study'}: key {key!r} ({type(key).__name__}) is not a name")
                stack.append((child, f"{where}.{key}" if where else key))
        elif isinstance(node, list | tuple):
            stack.extend((child, f"{where}[{i}]") for i, child in enumerate(node))
    try:
        return {key: copy.deepcopy(value) for key, value in data.items()}
    except (TypeError, copy.Error) as exc:  # an object that cannot be copied is no value of a study file
        raise StudyError(f"a study value cannot be copied ({exc}): give strings, numbers, booleans, tables") from None


def _depth(value: Any) -> int:
    """Nesting depth of tables and arrays (0 for a scalar), computed without recursion."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        node, level = stack.pop()
        if isinstance(node, dict | list | tuple) or hasattr(node, "items"):
            level += 1
            deepest = max(deepest, level)
            if level <= MAX_NESTING:
                stack.extend((child, level) for child in (node.values() if hasattr(node, "items") else node))
    return deepest


# ------------------------------------------------------------------------------ the [uncertainty] inputs
DISTRIBUTIONS: tuple[str, ...] = ("normal", "uniform", "triangular")
#: Probabilities a sample is drawn from are clipped to ``[TAIL, 1 - TAIL]``: a normal input stays within
#: ``Phi^-1(1e-9) = -6.0`` std of its mean (2e-9 of its mass lies beyond), so a finite sample has finite values.
TAIL = 1e-9
#: Sections whose keys are not properties of a built pump or its use: they cannot be uncertain.
_NOT_SAMPLED = ("uncertainty", "sweep", "design", "drawing")
_KEYS: dict[str, tuple[str, ...]] = {
    "normal": ("dist", "mean", "std"),
    "uniform": ("dist", "low", "high"),
    "triangular": ("dist", "low", "mode", "high"),
}
_INPUT_MARKERS = ("dist", "tol")


# ---------------------------------------------------------------------------------------------- the keys
def _file_fields(section: str) -> dict[str, Any]:
    """The fields of a study section by the names a study file writes (``controller.lambda``, not ``lambda_``)."""
    return {info.alias or name: info for name, info in _SECTIONS[section].model_fields.items()}


def _attribute(path: str) -> str:
    """The attribute of the section object that holds the file key ``path`` (its field name)."""
    section, key = path.split(".")
    for name, info in _SECTIONS[section].model_fields.items():
        if (info.alias or name) == key:
            return name
    return key


def key_unit(path: str) -> str:
    """The SI unit of the numeric study key ``path`` (``""`` dimensionless), or a one-line StudyError.

    >>> key_unit("pump.tip_clearance"), key_unit("fluid.temperature"), key_unit("fluid.air_fraction")
    ('m', 'K', '')
    """
    import typing

    if not isinstance(path, str) or path.count(".") != 1:
        raise StudyError(f"{path}: not a dotted study key like 'pump.tip_clearance' (section.key)")
    section, key = path.split(".")
    if section not in _SECTIONS or section in _NOT_SAMPLED:
        names = [s for s in _SECTIONS if s not in _NOT_SAMPLED]
        close = difflib.get_close_matches(section, names, n=1, cutoff=0.6)
        hint = f"did you mean '{close[0]}'?" if close else f"sections are {', '.join(names)}"
        if section == "geometry":
            hint = "the vane pump's R, r, W, L are pump.stator_radius, pump.rotor_radius, pump.vane_width, pump.depth"
        raise StudyError(f"{path}: names no section of a study whose keys can be uncertain ({hint})")
    fields = _file_fields(section)
    if key not in fields:
        close = difflib.get_close_matches(key, list(fields), n=1, cutoff=0.6)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise StudyError(f"{path}: unknown key{hint}")
    unit = field_si_unit(path)
    if unit is not None:
        return unit
    annotation = fields[key].annotation
    kinds = {a for a in typing.get_args(annotation) if a is not type(None)} or {annotation}
    kinds = {typing.get_args(a)[0] if typing.get_origin(a) is typing.Annotated else a for a in kinds}
    if kinds == {float}:
        return ""
    if kinds == {int}:
        raise StudyError(f"{path}: a whole number (a count) cannot vary continuously; sweep it instead")
    raise StudyError(f"{path}: not a numeric key (only numbers can be uncertain)")


def _spread(value: Any, unit: str, where: str) -> float:
    """A spread (a difference of two values of the key) in SI: ``"5 um"``, ``"2 degC"`` (= 2 K), a bare SI number.

    Offset units (degC, degF) are read as differences, not as temperatures.
    """
    if isinstance(value, bool) or not isinstance(value, str | int | float):
        raise StudyError(f"{where}: expected a quantity such as '5 um', got {value!r}")
    if isinstance(value, int | float):
        return float(value)
    text = value.strip()
    for sign in ("±", "+-", "+/-"):
        if text.startswith(sign):
            text = text[len(sign) :]
            break
    try:
        q = quantity(text)
        ureg = registry()
        if not isinstance(q, ureg.Quantity):
            q = ureg.Quantity(float(q))
        zero = ureg.Quantity(0.0, q.units)
        difference = q - zero  # an offset unit gives a delta (2 degC - 0 degC = 2 delta_degC = 2 K)
        target = ureg.Quantity(1.0, unit).units if unit else ureg.dimensionless
        if difference.dimensionality != ureg.Quantity(1.0, target).dimensionality:
            raise UnitError(f"{value!r} is not a spread in {unit or 'plain numbers'}")
        si = float(difference.to(target).magnitude)
    except UnitError as exc:
        raise StudyError(f"{where}: {exc}") from None
    if not math.isfinite(si):
        raise StudyError(f"{where}: {value!r} is not a finite number")
    return si


def _value(value: Any, unit: str, where: str) -> float:
    try:
        return to_si(value, unit)
    except UnitError as exc:
        raise StudyError(f"{where}: {exc}") from None


def _flatten(table: Mapping[str, Any], prefix: str = "", spelled: dict[str, str] | None = None) -> dict[str, Any]:
    """``{dotted path: input table}``: nested tables are levels of the path until one holds ``dist`` or ``tol``.

    One key may be written in two ways (``"pump.tip_clearance" = {...}`` beside ``[uncertainty.inputs.pump]
    tip_clearance = {...}``): a path reached twice is refused naming both spellings, never one spread dropped.
    """
    spelled = {} if spelled is None else spelled
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        name = _quoted(str(key))
        spelling = f"[uncertainty.inputs.{prefix}] {name}" if prefix else f"{name} in [uncertainty.inputs]"
        if isinstance(value, Mapping) and not any(m in value for m in _INPUT_MARKERS):
            if not value:
                raise StudyError(f"{path}: an empty table (an input needs dist = ... or tol = ...)")
            out.update(_flatten(value, path, spelled))
        else:
            if path in spelled:
                raise StudyError(f"{path}: given twice, as {spelled[path]} and as {spelling}: give its spread once")
            spelled[path] = spelling
            out[path] = value
    return out


def _quoted(key: str) -> str:
    """A key as TOML writes it: bare when it is a bare key, else quoted (``"pump.tip_clearance"``)."""
    import re

    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else f'"{key}"'


def check_inputs(table: Mapping[str, Any]) -> dict[str, Any]:
    """The ``[uncertainty] inputs`` table checked without the study: keys, forms and units; flattened.

    The study schema calls this when a file is read, so a misspelt key or a spread in the wrong unit stops the
    run before anything is sampled; :func:`parse` then resolves the nominal values. Returns ``{path: table}``.
    """
    if not isinstance(table, Mapping):
        raise StudyError(f"must be a table of dotted study keys, got {type(table).__name__}")
    flat = _flatten(table)
    for path, entry in flat.items():
        _parse_entry(path, entry, None)
    return flat


# --------------------------------------------------------------------------------------------- the inputs
@dataclass(frozen=True)
class Input:
    """One uncertain study key and its distribution, SI.

    Attributes
    ----------
    path : str
        Dotted study key (``pump.tip_clearance``).
    unit : str
        SI unit of the key [-] (``"m"``, ``"K"``; ``""`` dimensionless).
    dist : str
        ``normal``, ``uniform`` or ``triangular``.
    params : tuple of float
        ``(mean, std)``, ``(low, high)`` or ``(low, mode, high)`` [SI, the key's unit].
    nominal : float or None
        The study's own value of the key [SI] (None when the study leaves it to a default).
    """

    path: str
    unit: str
    dist: str
    params: tuple[float, ...]
    nominal: float | None = None

    def ppf(self, u: Any) -> np.ndarray:
        """Values at probabilities ``u`` (the inverse distribution function), ``u`` clipped to [TAIL, 1 - TAIL].

        >>> Input("load.mass", "kg", "uniform", (8.0, 12.0)).ppf([0.0, 0.25, 1.0]).round(6).tolist()
        [8.0, 9.0, 12.0]
        """
        import numpy as np
        from scipy import stats

        p = np.clip(np.asarray(u, dtype=float), TAIL, 1.0 - TAIL)
        if self.dist == "normal":
            mean, std = self.params
            return np.asarray(mean + std * stats.norm.ppf(p), dtype=float)
        if self.dist == "uniform":
            low, high = self.params
            return np.asarray(low + (high - low) * p, dtype=float)
        low, mode, high = self.params
        width = high - low
        return np.asarray(stats.triang.ppf(p, (mode - low) / width, loc=low, scale=width), dtype=float)

    @property
    def mean(self) -> float:
        """Mean of the distribution [SI]."""
        if self.dist == "normal":
            return self.params[0]
        return float(sum(self.params) / len(self.params))  # uniform (a+b)/2, triangular (a+c+b)/3

    @property
    def std(self) -> float:
        """Standard deviation [SI]: normal as given; uniform (b - a)/sqrt(12); triangular from its moments."""
        if self.dist == "normal":
            return self.params[1]
        if self.dist == "uniform":
            return (self.params[1] - self.params[0]) / math.sqrt(12.0)
        a, c, b = self.params
        return math.sqrt((a * a + b * b + c * c - a * b - a * c - b * c) / 18.0)

    def span(self, sigmas: float) -> tuple[float, float]:
        """The range a corner takes [SI]: low and high, or mean -+ ``sigmas`` std for a normal."""
        if self.dist == "normal":
            return self.params[0] - sigmas * self.params[1], self.params[0] + sigmas * self.params[1]
        return self.params[0], self.params[-1]

    def describe(self) -> str:
        """``triangular(8e-06, 1e-05, 1.4e-05) m``: the distribution with its SI parameters."""
        return f"{self.dist}({', '.join(f'{p:.6g}' for p in self.params)}) {self.unit}".rstrip()


def _parse_entry(path: str, entry: Any, study: Study | None) -> Input:
    """One input table as an :class:`Input`; ``study`` None checks the form only (nominal values unknown)."""
    where = f"{path}"
    unit = key_unit(path)
    if not isinstance(entry, Mapping):
        raise StudyError(f"{where}: must be a table such as {{dist = 'normal', std = '1 um'}} or {{tol = '±5 um'}}")
    nominal = None
    if study is not None:
        section = getattr(study, path.split(".")[0])
        value = getattr(section, _attribute(path)) if section is not None else None
        nominal = float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None

    def need_nominal(what: str) -> float:
        if study is None:
            return math.nan  # the form check: the nominal comes with the study
        if nominal is None:
            raise StudyError(f"{where}: {what} is about the study's value of {path}, which the study does not give")
        return nominal

    if "tol" in entry:
        extra = sorted(set(entry) - {"tol", "dist"})
        if extra:
            raise StudyError(f"{where}.{extra[0]}: unknown key beside tol (a tolerance takes tol and dist)")
        dist = entry.get("dist", "uniform")
        if dist not in DISTRIBUTIONS:
            raise StudyError(f"{where}.dist: must be one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
        tol = entry["tol"]
        if isinstance(tol, list):
            if len(tol) != 2:
                raise StudyError(f"{where}.tol: a band is two deviations [lower, upper], got {len(tol)} values")
            lower, upper = (_deviation(t, unit, f"{where}.tol[{i}]") for i, t in enumerate(tol))
        else:
            half = _spread(tol, unit, f"{where}.tol")
            if half < 0:
                raise StudyError(f"{where}.tol: a symmetric tolerance is a size, got {tol!r}")
            lower, upper = -half, half
        if not upper > lower:
            raise StudyError(f"{where}.tol: the upper deviation must exceed the lower, got {tol!r}")
        centre = need_nominal("a tolerance")
        if dist == "uniform":
            params: tuple[float, ...] = (centre + lower, centre + upper)
        elif dist == "normal":
            params = (centre + 0.5 * (lower + upper), (upper - lower) / 6.0)  # the band is +-3 std
        else:
            params = (centre + lower, centre + 0.5 * (lower + upper), centre + upper)
        return _checked(Input(path, unit, str(dist), params, nominal), study)
    if "dist" not in entry:
        raise StudyError(f"{where}: give dist = 'normal' | 'uniform' | 'triangular', or tol = ...")
    dist = entry["dist"]
    if dist not in DISTRIBUTIONS:
        raise StudyError(f"{where}.dist: must be one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
    allowed = _KEYS[dist]
    extra = sorted(set(entry) - set(allowed))
    if extra:
        raise StudyError(f"{where}.{extra[0]}: unknown key of a {dist} input (it takes {', '.join(allowed[1:])})")
    missing = [k for k in allowed[1:] if k not in entry and not (dist == "normal" and k == "mean")]
    if missing:
        raise StudyError(f"{where}: a {dist} input needs {', '.join(missing)}")
    if dist == "normal":
        mean = _value(entry["mean"], unit, f"{where}.mean") if "mean" in entry else need_nominal("a normal's mean")
        std = _spread(entry["std"], unit, f"{where}.std")
        if not std > 0:
            raise StudyError(f"{where}.std: must be positive, got {entry['std']!r}")
        params = (mean, std)
    else:
        params = tuple(_value(entry[k], unit, f"{where}.{k}") for k in allowed[1:])
        if not params[-1] > params[0]:
            raise StudyError(f"{where}: high must exceed low, got {entry['low']!r} .. {entry['high']!r}")
        if dist == "triangular" and not params[0] <= params[1] <= params[2]:
            raise StudyError(f"{where}.mode: must lie between low and high, got {entry['mode']!r}")
    return _checked(Input(path, unit, str(dist), params, nominal), study)


def _deviation(value: Any, unit: str, where: str) -> float:
    """A signed deviation (``"-5 um"``, ``"+25 um"``, ``"0 um"``) as a spread."""
    if isinstance(value, str) and value.strip().startswith("-"):
        return -_spread(value.strip()[1:], unit, where)
    return _spread(value.strip().lstrip("+") if isinstance(value, str) else value, unit, where)


def _checked(item: Input, study: Study | None) -> Input:
    """Refuse an input whose sampled extremes are not valid values of its key (as a study file would)."""
    if study is None:
        return item
    for end, u in (("lowest", 0.0), ("highest", 1.0)):
        value = float(item.ppf(u))
        try:
            study.with_changes({item.path: value})
        except StudyError as exc:
            shown = f"{value:.6g} {item.unit}".strip()
            raise StudyError(
                f"{item.path}: the {end} value sampled, {shown}, is no valid value of the key ({exc})"
            ) from None
    return item
