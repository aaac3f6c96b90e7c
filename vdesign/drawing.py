"""``vdesign export STUDY --format dxf``: outline drawings of the pump's parts for the workshop, 1:1 in mm.

Four part views side by side, each on its own layer, with its key dimensions (ezdxf dimension entities) and the
ISO 286 tolerance classes of the study's ``[drawing]`` section:

- ``STATOR``: the stator ring, bore ``2R`` and outside ``2(R + t)`` (``t`` the ring wall,
  :class:`vdesign.pumps.vane.Construction`), depth ``L + 2 c_axial``;
- ``ROTOR``: the rotor outline with its ``N`` radial vane slots (width ``W + 2 c_side``, depth
  ``slot_depth_ratio r``) as one closed polyline, and the shaft bore ``2 r_shaft``;
- ``VANE``: one vane, ``W`` by its radial length (the slot depth) and the depth ``L``;
- ``PORT_PLATE``: the end plate over the housing cavity (radius ``R + t + x_max``) with the shaft bore and two
  kidney ports over the chamber band between the rotor rim ``r`` and the bore ``R``, each spanning
  ``180 deg - 360 deg / N`` (a sealing land of one chamber pitch at each end, the timing for which the
  displacement of :mod:`vdesign.pumps.vane` holds), centred right and left of the stator's vertical travel so that
  the lands sit at the top and bottom, where the offset moves the bore.

Geometry comes from the study's ``[pump]`` (``design_best.toml`` of a design is a study) and, for the slots,
shaft and clearances, from ``[requirements]`` as :func:`vdesign.sizing.requirements.requirements_from_study`
resolves them (a requirements key over the ``[pump]`` clearance over the documented default), so the drawing
shows the pump the checks evaluate; a drawing needs no duty, fluid or limit, and a missing geometry key or
``shaft_radius`` stops with one line naming it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from vdesign.errors import VdesignError

if TYPE_CHECKING:  # pragma: no cover
    from vdesign.study import Study

__all__ = ["PartGeometry", "part_geometry", "write_dxf", "dxf_text", "LAYERS", "ExportError"]

LAYERS = ("STATOR", "ROTOR", "VANE", "PORT_PLATE", "DIMENSIONS", "TEXT")


class ExportError(VdesignError):
    """The study's pump cannot be drawn (not a vane pump, or a geometry with no room for its slots)."""


@dataclass(frozen=True)
class PartGeometry:
    """The dimensions drawn [m].

    Attributes
    ----------
    R, r, W, L, x_max : float
        Stator bore radius, rotor radius, vane thickness, depth, stator travel.
    N : int
        Vane count.
    slot_width, slot_depth : float
        Vane slot: ``W + 2 c_side`` and ``slot_depth_ratio r``.
    shaft_radius : float
    ring_outer : float
        ``R + t``.
    ring_depth : float
        ``L + 2 c_axial``.
    plate_radius : float
        ``R + t + x_max``.
    port_inner, port_outer : float
        Kidney port radii ``r`` and ``R``.
    port_span : float
        Angle of each kidney [rad].
    """

    R: float
    r: float
    W: float
    L: float
    x_max: float
    N: int
    slot_width: float
    slot_depth: float
    shaft_radius: float
    ring_outer: float
    ring_depth: float
    plate_radius: float
    port_inner: float
    port_outer: float
    port_span: float


def part_geometry(study: Study) -> PartGeometry:
    """The drawn dimensions of the study's vane pump.

    Raises
    ------
    ExportError
        For a piston pump, two vanes (lands of one pitch each leave no port), or slots that do not fit the rotor
        (wider than its circumference allows, or reaching the shaft bore).
    vdesign.study.StudyError
        For a geometry every other command refuses (:func:`vdesign.actuator.vane_geometry`, the one geometry
        check: vane count, rotor inside the bore, offset within ``R - r``, vanes fit and stay guided, hub).
    """
    from vdesign.actuator import vane_geometry
    from vdesign.pumps.losses import Clearances
    from vdesign.pumps.vane import Construction
    from vdesign.schema import RequirementsSection

    if study.pump.type != "vane":
        raise ExportError(f"vdesign export draws vane pumps; [pump] type is {study.pump.type!r}")
    p = study.pump
    rq = study.requirements if study.requirements is not None else RequirementsSection()
    # only what a drawing needs, each missing key one line (the duty, fluid and limits do not enter a drawing)
    R, r, W, L, x_max = (
        float(p.need(k, "export")) for k in ("stator_radius", "rotor_radius", "vane_width", "depth", "max_offset")
    )
    N = int(p.need("vane_count", "export"))
    shaft_radius = float(rq.need("shaft_radius", "export"))
    base = Clearances()
    side = float(next(v for v in (rq.side_clearance, p.side_clearance, base.side) if v is not None))
    axial = float(next(v for v in (rq.axial_clearance, p.axial_clearance, base.axial) if v is not None))
    wall = Construction().stator_wall
    slot_w = W + 2.0 * side
    slot_d = float(rq.slot_depth_ratio) * r
    if r >= R:
        raise ExportError(f"pump: rotor_radius ({r * 1e3:g} mm) must be below stator_radius")
    if N * slot_w >= 2.0 * math.pi * (r - slot_d):
        raise ExportError(f"pump: {N} slots of {slot_w * 1e3:.3g} mm do not fit round the rotor")
    if r - slot_d <= shaft_radius:
        raise ExportError("pump: the vane slots reach the shaft bore (requirements.shaft_radius, slot_depth_ratio)")
    # then the rules every command applies, with the same one-line message
    vane_geometry(study)
    if N < 3:
        raise ExportError(
            f"pump.vane_count: {N} vanes leave no port to draw (each sealing land spans one chamber pitch, "
            f"{360 // N} deg, so a kidney spans 180 - 360/N = {180 - 360 // N} deg): use at least 3 vanes"
        )
    return PartGeometry(
        R=R,
        r=r,
        W=W,
        L=L,
        x_max=x_max,
        N=N,
        slot_width=slot_w,
        slot_depth=slot_d,
        shaft_radius=shaft_radius,
        ring_outer=R + wall,
        ring_depth=L + 2.0 * axial,
        plate_radius=R + wall + x_max,
        port_inner=r,
        port_outer=R,
        port_span=math.pi - 2.0 * math.pi / N,
    )


def _rotor_outline(g: PartGeometry, cx: float) -> list[tuple[float, float, float]]:
    """``(x, y, bulge)`` vertices [mm] of the slotted rotor, counter-clockwise, slot k centred at ``2 pi k / N``."""
    r, w, d = g.r * 1e3, 0.5 * g.slot_width * 1e3, g.slot_depth * 1e3
    edge = math.sqrt(r * r - w * w)  # where a slot wall meets the rim, along the slot's centre line
    phi = math.asin(w / r)
    pitch = 2.0 * math.pi / g.N
    bulge = math.tan((pitch - 2.0 * phi) / 4.0)  # the rim arc from one slot to the next

    def at(theta: float, radial: float, across: float) -> tuple[float, float]:
        c, s = math.cos(theta), math.sin(theta)
        return cx + radial * c - across * s, radial * s + across * c

    points: list[tuple[float, float, float]] = []
    for k in range(g.N):
        theta = k * pitch
        # from the rim down the slot's trailing wall, across its bottom, up its leading wall to the rim
        points.append((*at(theta, edge, -w), 0.0))
        points.append((*at(theta, r - d, -w), 0.0))
        points.append((*at(theta, r - d, w), 0.0))
        points.append((*at(theta, edge, w), bulge))  # then the rim arc to the next slot
    return points


def _tol(cls: str | None) -> str:
    return f" {cls}" if cls else ""


def dxf_text(value: str) -> str:
    """``value`` as the content of a DXF TEXT entity that CAD programs draw as written.

    A TEXT string carries control codes (Autodesk, *DXF Reference*, "Control Codes and Special Characters"):
    ``%%u`` underline, ``%%o`` overline, ``%%c`` diameter, ``%%d`` degree, ``%%p`` plus-minus, ``%%nnn`` a
    character by number, ``^X`` a control character and ``\\U+nnnn`` a Unicode character. Every ``%`` is written as
    ``%%%`` (the code for one percent sign), a caret as ``^`` and a space (a literal caret), and the backslash of
    a ``\\U+`` or ``\\M+`` sequence as ``\\U+005C``, so a study name never turns into a code.

    Examples
    --------
    >>> dxf_text("pump %%u 50% ^J")
    'pump %%%%%%u 50%%% ^ J'
    """
    import re

    text = value.replace("%", "%%%").replace("^", "^ ")
    return re.sub(r"\\(?=[UuMm]\+)", r"\\U+005C", text)


def write_dxf(study: Study, path: str | Path) -> Path:
    """Write the four part views of the study's pump to ``path`` (DXF R2013, millimetres); returns the path."""
    import ezdxf
    from ezdxf import units
    from ezdxf.enums import TextEntityAlignment

    from vdesign.io import atomic_write_text

    g = part_geometry(study)
    tol = study.drawing
    mm = 1e3
    doc = ezdxf.new("R2013", setup=True)
    doc.units = units.MM
    doc.header["$MEASUREMENT"] = 1  # metric
    doc.header["$LUNITS"] = 2  # decimal
    for i, name in enumerate(LAYERS):
        doc.layers.add(name, color=i + 1)
    msp = doc.modelspace()
    gap = 20.0
    dim = {"layer": "DIMENSIONS"}
    style = {"dimlfac": 1.0, "dimtxt": 2.5, "dimasz": 2.0, "dimexe": 1.0, "dimexo": 1.0, "dimdec": 3, "dimgap": 0.6}
    R, r, ring = g.R * mm, g.r * mm, g.ring_outer * mm
    plate = g.plate_radius * mm

    def diameter(center: tuple[float, float], radius: float, angle: float, label: str) -> None:
        d = msp.add_diameter_dim(center=center, radius=radius, angle=angle, text=f"<>{label}",
                                 dimstyle="EZ_RADIUS", override={"dimtad": 1, **style}, dxfattribs=dim)  # fmt: skip
        d.render()

    def linear(p1: tuple[float, float], p2: tuple[float, float], base: tuple[float, float], angle: float,
               label: str) -> None:  # fmt: skip
        d = msp.add_linear_dim(base=base, p1=p1, p2=p2, angle=angle, text=f"<>{label}", override=style,
                               dxfattribs=dim)  # fmt: skip
        d.render()

    def text(value: str, x: float, y: float, height: float = 2.5) -> None:
        msp.add_text(dxf_text(value), height=height, dxfattribs={"layer": "TEXT"}).set_placement(
            (x, y), align=TextEntityAlignment.LEFT
        )

    # stator ring at the origin
    x0 = 0.0
    msp.add_circle((x0, 0.0), R, dxfattribs={"layer": "STATOR"})
    msp.add_circle((x0, 0.0), ring, dxfattribs={"layer": "STATOR"})
    diameter((x0, 0.0), R, 45.0, _tol(tol.bore))
    diameter((x0, 0.0), ring, 135.0, "")
    text(f"STATOR RING  depth {g.ring_depth * mm:.3f}{_tol(tol.depth)}", x0 - ring, -ring - 8.0)
    # rotor
    x1 = ring + gap + r
    msp.add_lwpolyline(_rotor_outline(g, x1), format="xyb", close=True, dxfattribs={"layer": "ROTOR"})
    msp.add_circle((x1, 0.0), g.shaft_radius * mm, dxfattribs={"layer": "ROTOR"})
    diameter((x1, 0.0), r, 180.0 + 180.0 / g.N, _tol(tol.rotor))
    diameter((x1, 0.0), g.shaft_radius * mm, 270.0 + 180.0 / g.N, "")
    w, depth = 0.5 * g.slot_width * mm, g.slot_depth * mm
    edge = math.sqrt(r * r - w * w)
    linear((x1 + edge, -w), (x1 + edge, w), (x1 + r + 6.0, 0.0), 90.0, _tol(tol.slot))  # slot width, slot 0
    linear((x1 + r - depth, 0.0), (x1 + r, 0.0), (x1, -w - 6.0), 0.0, "")  # slot depth, from the rim radius
    text(f"ROTOR  {g.N} slots equally spaced", x1 - r, -ring - 8.0)
    text(f"depth {g.L * mm:.3f}{_tol(tol.depth)}", x1 - r, -ring - 12.0)
    # vane (front view: thickness x radial length), then its depth alongside
    x2 = x1 + r + gap
    vw, vh, vl = g.W * mm, g.slot_depth * mm, g.L * mm
    msp.add_lwpolyline([(x2, 0.0), (x2 + vw, 0.0), (x2 + vw, vh), (x2, vh)], close=True, dxfattribs={"layer": "VANE"})
    linear((x2, 0.0), (x2 + vw, 0.0), (x2, -5.0), 0.0, _tol(tol.vane))
    linear((x2 + vw, 0.0), (x2 + vw, vh), (x2 + vw + 5.0, 0.0), 90.0, "")
    x2b = x2 + vw + 15.0
    msp.add_lwpolyline([(x2b, 0.0), (x2b + vl, 0.0), (x2b + vl, vh), (x2b, vh)], close=True,
                       dxfattribs={"layer": "VANE"})  # fmt: skip
    linear((x2b, 0.0), (x2b + vl, 0.0), (x2b, -5.0), 0.0, _tol(tol.depth))
    text(f"VANE  x{g.N}", x2, ring + 4.0)
    # port plate
    x3 = x2b + vl + gap + plate
    msp.add_circle((x3, 0.0), plate, dxfattribs={"layer": "PORT_PLATE"})
    msp.add_circle((x3, 0.0), g.shaft_radius * mm, dxfattribs={"layer": "PORT_PLATE"})
    half = math.degrees(g.port_span) / 2.0
    ri, ro = g.port_inner * mm, g.port_outer * mm
    # the stator travels vertically (vdesign.pumps.vane: lands at the top and bottom, theta = 0 and pi, where the
    # gap is smallest and largest): the suction and delivery kidneys lie right and left of the travel axis
    for mid in (0.0, 180.0):
        a0, a1 = math.radians(mid - half), math.radians(mid + half)
        kidney = [
            (x3 + ro * math.cos(a0), ro * math.sin(a0), math.tan((a1 - a0) / 4.0)),
            (x3 + ro * math.cos(a1), ro * math.sin(a1), 0.0),
            (x3 + ri * math.cos(a1), ri * math.sin(a1), -math.tan((a1 - a0) / 4.0)),
            (x3 + ri * math.cos(a0), ri * math.sin(a0), 0.0),
        ]
        msp.add_lwpolyline(kidney, format="xyb", close=True, dxfattribs={"layer": "PORT_PLATE"})
    diameter((x3, 0.0), plate, 45.0, "")
    text(f"PORT PLATE  kidneys R{ri:.3f}-R{ro:.3f}, {math.degrees(g.port_span):.1f} deg each", x3 - plate,
         -ring - 8.0)  # fmt: skip
    # title block
    missing = [k for k in ("bore", "rotor", "slot", "vane", "depth") if getattr(tol, k) is None]
    note = (
        f"tolerance classes not given in the study: {', '.join(missing)} ([drawing] section)"
        if missing
        else "tolerance classes from the study's [drawing] section (ISO 286)"
    )
    lines = [
        f"vdesign  {study.name}  vane pump, N = {g.N}, travel +-{g.x_max * mm:.3f} mm vertical",
        f"R {R:.3f}  r {r:.3f}  W {vw:.3f}  L {vl:.3f}  slot {g.slot_width * mm:.3f} x {depth:.3f} mm "
        "(clearances of the study: slot = W + 2 side, ring depth = L + 2 axial)",
        "scale 1:1, millimetres; " + note,
    ]
    for i, line in enumerate(lines):
        text(line, 0.0, -ring - 20.0 - 5.0 * i)
    import io

    stream = io.StringIO()
    doc.write(stream)
    return atomic_write_text(path, stream.getvalue())
