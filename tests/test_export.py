"""``vdesign export --format dxf``: the drawing reads back (ezdxf audit) with the study's dimensions."""

from __future__ import annotations

import math
from pathlib import Path

import ezdxf
import numpy as np
import pytest
from ezdxf import recover
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from vdesign.cli import app

ROOT = Path(__file__).resolve().parent.parent


def _study(tmp: Path, R: float, r: float, W: float, N: int, drawing: str = "") -> Path:
    path = tmp / "mine.toml"
    path.write_text(
        f'name = "mine"\n[pump]\nstator_radius = "{R} mm"\nrotor_radius = "{r} mm"\nvane_width = "{W} mm"\n'
        f'depth = "12 mm"\nvane_count = {N}\nmax_offset = "{0.4 * (R - r)} mm"\n'
        f'side_clearance = "15 um"\n[requirements]\nshaft_radius = "6 mm"\n{drawing}'
    )
    return path


def _export(study: Path, out: Path) -> ezdxf.document.Drawing:
    result = CliRunner().invoke(app, ["export", str(study), "--format", "dxf", "-o", str(out)])
    assert result.exit_code == 0, result.output
    doc, auditor = recover.readfile(str(out / "pump.dxf"))
    assert not auditor.has_errors and not auditor.has_fixes  # the file as written needs no repair
    assert not doc.audit().has_errors
    assert doc.units == ezdxf.units.MM
    return doc


@settings(max_examples=8, deadline=None)
@given(
    # r >= 18 mm: the half-r slots (>= 9 mm) clear the 6 mm shaft and hold twice the vane extension 1.4 gap
    R=st.floats(20.0, 40.0),
    gap=st.floats(0.8, 2.0),
    W=st.floats(1.0, 3.0),
    N=st.integers(3, 9),
)
def test_measured_geometry_is_the_studys(tmp_path_factory: pytest.TempPathFactory, R: float, gap: float, W: float,
                                         N: int) -> None:  # fmt: skip
    tmp = tmp_path_factory.mktemp("dxf")
    r = R - gap
    msp = _export(_study(tmp, R, r, W, N), tmp / "out").modelspace()
    # stator ring: the smaller circle on its layer is the bore
    rings = sorted(c.dxf.radius for c in msp.query("CIRCLE[layer=='STATOR']"))
    assert rings[0] == pytest.approx(R, abs=1e-9)
    # rotor: the closed outline; measured from its vertices and arcs, not from any text
    (outline,) = msp.query("LWPOLYLINE[layer=='ROTOR']")
    assert outline.closed
    pts = np.array([(x, y) for x, y, *_ in outline.get_points("xyb")])
    bulges = np.array([b for *_, b in outline.get_points("xyb")])
    centre = pts.mean(axis=0)  # the vertices are symmetric about the rotor centre
    radii = np.hypot(*(pts - centre).T)
    arcs = np.flatnonzero(bulges != 0.0)
    assert len(arcs) == N  # one rim arc between each pair of slots: N slots
    # an arc's chord and bulge give its radius: R_arc = c (1 + b^2) / (4 |b|) (the DXF bulge definition)
    nxt = (arcs + 1) % len(pts)
    chord = np.hypot(*(pts[nxt] - pts[arcs]).T)
    b = np.abs(bulges[arcs])
    assert chord * (1 + b**2) / (4 * b) == pytest.approx(np.full(N, r), abs=1e-9)
    # each slot bottom: the two vertices at the least radius, their distance the slot width W + 2 x 15 um
    bottoms = np.flatnonzero(np.isclose(radii, radii.min(), atol=1e-6))
    assert len(bottoms) == 2 * N
    widths = [np.hypot(*(pts[i] - pts[j])) for i, j in zip(bottoms[::2], bottoms[1::2], strict=True)]
    assert widths == pytest.approx([W + 0.030] * N, abs=1e-9)
    # slot depth: half the rotor radius (requirements.slot_depth_ratio default 0.5), from the rim radius
    assert r - math.sqrt(radii.min() ** 2 - ((W + 0.030) / 2) ** 2) == pytest.approx(0.5 * r, abs=1e-9)


def test_tolerance_classes_and_dimensions_are_written(tmp_path: Path) -> None:
    drawing = '[drawing]\nbore = "H7"\nrotor = "g6"\nslot = "H8"\nvane = "h6"\ndepth = "h7"\n'
    msp = _export(_study(tmp_path, 20.0, 18.0, 2.0, 6, drawing), tmp_path / "out").modelspace()
    dims = msp.query("DIMENSION")
    assert len(dims) >= 8
    texts = " ".join(d.dxf.text for d in dims)
    for cls in ("H7", "g6", "H8", "h6", "h7"):
        assert cls in texts, cls
    # each dimension measures the geometry it names: the bore's diameter is 2 R
    assert any(math.isclose(d.get_measurement(), 40.0, abs_tol=1e-9) and "H7" in d.dxf.text for d in dims)


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('[pump]\nvane_count = 12\nvane_width = "6 mm"\n', "do not fit round the rotor"),
        ('[drawing]\nbore = "7H"\n', "drawing.bore"),
        ('[drawing]\nbore = "H19"\n', "drawing.bore"),
    ],
)
def test_bad_inputs_exit_2_naming_the_cause(tmp_path: Path, body: str, message: str) -> None:
    study = tmp_path / "bad.toml"
    # the prototype's 6 mm drive shaft (studies/prototype_design.toml); prototype.toml states no [requirements]
    shaft = '[requirements]\nshaft_radius = "6 mm"\n'
    study.write_text(f'extends = "{(ROOT / "studies" / "prototype.toml").as_posix()}"\n{shaft}{body}')
    result = CliRunner().invoke(app, ["export", str(study), "-o", str(tmp_path / "out")])
    assert result.exit_code == 2 and message in result.output, result.output
    assert not (tmp_path / "out" / "pump.dxf").exists()


def test_a_drawing_without_a_shaft_names_the_key(tmp_path: Path) -> None:
    # the shaft has no default; a drawing needs no duty, fluid or limit, only the shaft
    result = CliRunner().invoke(app, ["export", str(ROOT / "studies" / "prototype.toml"), "-o", str(tmp_path)])
    assert result.exit_code == 2 and "requirements.shaft_radius" in result.output, result.output
    assert "max_pressure" not in result.output and not (tmp_path / "pump.dxf").exists()


def test_a_piston_pump_is_not_drawn(tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["export", str(ROOT / "studies" / "piston_pump.toml"), "-o", str(tmp_path)])
    assert result.exit_code == 2 and "draws vane pumps" in result.output


def test_unknown_format_is_refused(tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["export", str(ROOT / "studies" / "prototype.toml"), "--format", "svg"])
    assert result.exit_code == 2 and "--format must be dxf" in result.output
