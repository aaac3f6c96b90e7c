"""Loads that change: an external load force as a function of time or of the piston position.

The velocity-control paper's rig's load unit (velocity-control paper sec. 2, eq 32) is a spring whose far end a ball
screw moves, so the force on the rod changes with the piston position and in time, in "different load patterns". A
:class:`ForceProfile` is a table of ``(time or position, force)`` points, linear between points, constant beyond the
ends, with a jump where two points share an abscissa (a step). The force is the load ``F_L`` of velocity-control paper
eq 31, positive **opposing** +x. Profiles enter :func:`vdesign.hydraulics.load.load_forces` (every plant's load), so the
simulator, the valve baseline and the design requirements see the same force.

:func:`profile_force` is written with :func:`vdesign.symbolic.math_for`: it evaluates on numbers and on CasADi
symbols, and the table's numbers can be inputs of the compiled loop (:mod:`vdesign.codegen`).

Examples
--------
>>> prof = ForceProfile("time", (0.0, 1.0, 1.0, 3.0), (0.0, 0.0, 200.0, 400.0))  # a 200 N step at 1 s, then a ramp
>>> [float(profile_force(prof, t, 0.0)) for t in (0.5, 1.0, 2.0, 5.0)]
[0.0, 200.0, 300.0, 400.0]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from vdesign.errors import VdesignError
from vdesign.glossary import unit_text
from vdesign.symbolic import math_for

__all__ = ["ForceProfile", "profile_force", "read_profile_csv", "ProfileError"]


class ProfileError(VdesignError):
    """A load profile that cannot be built (the message names the cause)."""


@dataclass(frozen=True)
class ForceProfile:
    """A piecewise-linear load force over time or position.

    Parameters
    ----------
    axis : {"time", "position"}
        What the points are: times [s] or piston positions from mid-stroke [m].
    points : tuple of float
        Abscissae, non-decreasing; two equal ones make a jump (a step) [s or m].
    forces : tuple of float
        Load force at each point, positive opposing +x (velocity-control paper eq 31 ``F_L``) [N].
    jumps : tuple of bool
        Filled from ``points``: True for a segment of zero length (computed, not given).
    """

    axis: Literal["time", "position"]
    points: tuple[float, ...]
    forces: tuple[float, ...]
    jumps: tuple[bool, ...] = field(default=())

    def __post_init__(self) -> None:
        if self.axis not in ("time", "position"):
            raise ProfileError(f"a load profile is over time or position, got {self.axis!r}")
        if len(self.points) != len(self.forces):
            raise ProfileError(f"{len(self.points)} points but {len(self.forces)} forces: give one force per point")
        if len(self.points) < 1:
            raise ProfileError("a load profile needs at least one point")
        if not all(math.isfinite(v) for v in (*self.points, *self.forces)):
            raise ProfileError("load profile points and forces must be finite")
        pts = self.points
        for i in range(1, len(pts)):
            if pts[i] < pts[i - 1]:
                raise ProfileError(
                    f"load profile {self.axis} must not decrease (point {i + 1}: {pts[i]:g} < {pts[i - 1]:g})"
                )
            if i >= 2 and pts[i] == pts[i - 1] == pts[i - 2]:
                raise ProfileError(f"load profile: three points at {self.axis} {pts[i]:g} (a step takes two)")
        object.__setattr__(self, "jumps", tuple(pts[i] == pts[i - 1] for i in range(1, len(pts))))

    @property
    def peak(self) -> float:
        """Largest ``|F|`` of the table [N] (the profile's extreme: it is linear between points)."""
        return max(abs(f) for f in self.forces)


def profile_force(profile: ForceProfile, t: Any, x: Any) -> Any:
    """The load force of ``profile`` at time ``t`` [s] and position ``x`` [m] -> [N] (opposing +x).

    Parameters
    ----------
    profile : ForceProfile
        The table.
    t : float, array or CasADi symbol
        Time [s] (read for ``axis = "time"``).
    x : float, array or CasADi symbol
        Piston position [m] (read for ``axis = "position"``).

    Notes
    -----
    ``F(s) = F_0 + sum_i (F_i - F_{i-1}) [clip(s, s_{i-1}, s_i) - s_{i-1}] / (s_i - s_{i-1})`` over segments of
    positive length, plus ``(F_i - F_{i-1}) [s >= s_i]`` for a jump: linear interpolation with constant ends.
    """
    s = t if profile.axis == "time" else x
    ns = math_for(s, *profile.points, *profile.forces)
    pts, fs = profile.points, profile.forces
    total = fs[0] + 0.0 * s
    for i in range(1, len(pts)):
        rise = fs[i] - fs[i - 1]
        if profile.jumps[i - 1]:
            total = total + rise * ns.where(s >= pts[i], 1.0 + 0.0 * s, 0.0 * s)
        else:
            inside = ns.minimum(ns.maximum(s, pts[i - 1]), pts[i]) - pts[i - 1]
            total = total + rise * inside / (pts[i] - pts[i - 1])
    return total


#: Column-name prefixes of a profile CSV and the SI unit each reads into (the unit is the name's suffix).
_CSV_AXES = {"time": "s", "position": "m"}


def read_profile_csv(path: str | Path) -> ForceProfile:
    """A :class:`ForceProfile` from a CSV of two columns: ``time_<unit>`` or ``position_<unit>``, ``force_<unit>``.

    The units are the column names' suffixes as vdesign writes them (``time_s``, ``position_mm``, ``force_kN``;
    ``_`` inside a suffix is ``/``). Read by :func:`vdesign.study.read_csv_frame` (every row checked).

    Raises
    ------
    ProfileError
        For a missing column, a unit that is not time, length or force, or a value that is not a number.
    """
    from vdesign.study import StudyError, csv_line, read_csv_frame
    from vdesign.units import UnitError, to_si

    path = Path(path)
    try:
        frame = read_csv_frame(path, "load profile")
    except StudyError as exc:
        raise ProfileError(str(exc)) from None
    columns = list(frame.columns)
    axis_cols = [c for c in columns if c.split("_", 1)[0] in _CSV_AXES and "_" in c]
    force_cols = [c for c in columns if c.startswith("force_")]
    if len(axis_cols) != 1 or len(force_cols) != 1 or len(columns) != 2:
        raise ProfileError(
            f"{path.name}: needs exactly two columns, time_<unit> or position_<unit> and force_<unit> "
            f"(columns: {', '.join(columns)})"
        )
    axis_col, force_col = axis_cols[0], force_cols[0]
    axis = axis_col.split("_", 1)[0]

    def factor(column: str, unit: str) -> float:
        suffix = unit_text("_" + column.split("_", 1)[1])
        try:
            return to_si(f"1 {suffix}", unit)
        except UnitError as exc:
            raise ProfileError(f"{path.name}: column {column!r}: {exc}") from None

    if len(frame) == 0:
        raise ProfileError(f"{path.name}: no rows (a load profile needs at least one point)")
    values = []
    for column, unit in ((axis_col, _CSV_AXES[axis]), (force_col, "N")):
        scale = factor(column, unit)
        parsed = []
        for row, cell in enumerate(frame[column]):
            where = f"{path.name}: line {csv_line(frame, row)}, column {column!r}"
            try:
                number = float(cell.strip())
            except ValueError:
                raise ProfileError(f"{where}: {cell!r} is not a number") from None
            if not math.isfinite(number):
                raise ProfileError(f"{where}: {cell.strip()!r} is not a finite number")
            if column == axis_col and axis == "time" and number < 0.0:
                raise ProfileError(f"{where}: {cell.strip()!r} is before the run starts (times are 0 or later)")
            parsed.append(number * scale)
        values.append(tuple(parsed))
    # the rules of the table (ForceProfile) on the file's lines: abscissae do not decrease, a step is two points
    points, cells = values[0], frame[axis_col].str.strip()
    for i in range(1, len(points)):
        line, before = csv_line(frame, i), csv_line(frame, i - 1)
        if points[i] < points[i - 1]:
            shown = f"{cells.iloc[i]!r} is before {cells.iloc[i - 1]!r} on line {before}"
            raise ProfileError(f"{path.name}: line {line}, column {axis_col!r}: {shown} (a profile's {axis} does not "
                               "decrease)")  # fmt: skip
        if i >= 2 and points[i] == points[i - 1] == points[i - 2]:
            lines = f"lines {csv_line(frame, i - 2)}, {before} and {line} are all at {axis_col}"
            raise ProfileError(f"{path.name}: {lines} {cells.iloc[i]!r} (a step takes two points)")
    return ForceProfile("time" if axis == "time" else "position", values[0], values[1])
