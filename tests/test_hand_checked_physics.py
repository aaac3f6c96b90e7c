"""Physics and numbers a hydraulics engineer checks by hand, on actuators unlike the thesis rig.

Each expected value comes from an independent computation inside the test (the law of cosines of thesis eq 2-1,
the eigenvalues of the linearised mass and two chambers), never from vdesign's own output.
"""

from __future__ import annotations

import math
from pathlib import Path

import ezdxf
import numpy as np
import pytest
from typer.testing import CliRunner

from vdesign.cli import app
from vdesign.hydraulics.cylinder import hydraulic_natural_frequency
from vdesign.pumps.vane import GeometryError, VaneGeometry


def _rs(theta: np.ndarray, R: float, x: float) -> np.ndarray:
    """Rotor centre to stator bore along the vane at ``theta`` (clockwise from upright), thesis eq 2-1."""
    alpha = np.arcsin(x / R * np.sin(theta))
    return np.sqrt(R**2 + x**2 - 2.0 * R * x * np.cos(theta - alpha))


# ------------------------------------------------------------------------------------------- geometry limits
@pytest.mark.parametrize(
    ("R", "x", "r"),
    [
        # r = 4 (R + x - r), i.e. slot depth r/2 = 2 x the vane extension, exactly in decimal millimetres
        (25.0, 2.5, 22.0),
        (20.5, 0.0, 16.4),
        (30.0, 1.25, 25.0),
        (18.0, 2.0, 16.0),  # also at the offset limit x = R - r
    ],
)
def test_a_slot_exactly_twice_the_vane_extension_is_a_valid_pump(R: float, x: float, r: float) -> None:
    # the rule is slot_depth >= 2 (R + x - r) (vanes stay guided); at equality the pump is buildable, whatever
    # the last bits of the floating-point sums say
    R, x, r = R * 1e-3, x * 1e-3, r * 1e-3
    assert 0.5 * r == pytest.approx(2.0 * (R + x - r), rel=1e-12)  # the case is at the limit
    VaneGeometry(R, r, 1e-3, 0.02, 9, x, shaft_radius=2e-3)
    # and a slot 0.1 % shallower is still refused
    with pytest.raises(GeometryError, match="twice the vane extension"):
        VaneGeometry(R, r, 1e-3, 0.02, 9, x, shaft_radius=2e-3, slot_depth_ratio=0.4995)


def test_a_study_at_the_vane_guide_limit_runs_vdesign_pump(tmp_path: Path) -> None:
    study = tmp_path / "limit.toml"
    study.write_text(
        'name = "limit"\n[pump]\ntype = "vane"\nstator_radius = "25 mm"\nrotor_radius = "22 mm"\n'
        'vane_width = "2 mm"\ndepth = "20 mm"\nvane_count = 9\nmax_offset = "2.5 mm"\nspeed = "3000 rpm"\n'
        'rated_pressure = "50 bar"\n[fluid]\npreset = "iso-vg-32"\n[requirements]\nshaft_radius = "4 mm"\n'
    )
    result = CliRunner().invoke(app, ["pump", str(study), "-o", str(tmp_path / "out"), "--no-plots"])
    assert result.exit_code == 0, result.output


# ------------------------------------------------------------------------------------------- port plate timing
@pytest.mark.parametrize(("R", "r", "N", "x"), [(25.0, 22.5, 9, 2.0), (15.775, 14.0, 7, 1.7), (40.0, 37.0, 4, 2.5)])
def test_the_kidney_ports_lie_beside_the_stator_travel_not_on_the_lands(
    tmp_path: Path, R: float, r: float, N: int, x: float
) -> None:
    study = tmp_path / "plate.toml"
    study.write_text(
        f'name = "plate"\n[pump]\nstator_radius = "{R} mm"\nrotor_radius = "{r} mm"\nvane_width = "1 mm"\n'
        f'depth = "15 mm"\nvane_count = {N}\nmax_offset = "{x} mm"\n[requirements]\nshaft_radius = "4 mm"\n'
    )
    result = CliRunner().invoke(app, ["export", str(study), "--format", "dxf", "-o", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    msp = ezdxf.readfile(str(tmp_path / "out" / "pump.dxf")).modelspace()
    (plate, _shaft) = sorted(msp.query("CIRCLE[layer=='PORT_PLATE']"), key=lambda c: -c.dxf.radius)
    cx, cy = plate.dxf.center[0], plate.dxf.center[1]
    kidneys = list(msp.query("LWPOLYLINE[layer=='PORT_PLATE']"))
    assert len(kidneys) == 2
    # the stator slides vertically (thesis Fig 2-11): r_s (eq 2-1, law of cosines) has its extremes at the top and
    # bottom; while a chamber is over a port it must only grow or only shrink, so r_s is monotone across each
    # kidney and the extremes (theta = 0, pi) fall on the lands between the kidneys
    for kidney in kidneys:
        (x0, y0, bulge), (x1, y1, _), *_ = kidney.get_points("xyb")
        phi0 = math.atan2(y0 - cy, x0 - cx)
        span = 4.0 * math.atan(bulge)  # the DXF bulge of the outer arc, counter-clockwise from its first vertex
        assert math.degrees(span) == pytest.approx(180.0 - 360.0 / N, abs=1e-6)
        phi = phi0 + np.linspace(0.0, span, 721)  # drawing angle, counter-clockwise from +x
        theta = np.pi / 2.0 - phi  # the model's angle, clockwise from upright
        slope = np.diff(_rs(theta, R * 1e-3, x * 1e-3))
        assert np.all(slope > 0.0) or np.all(slope < 0.0)


# ------------------------------------------------------------------------------------------- natural frequency
@pytest.mark.parametrize(
    ("B", "a", "m", "Va", "Vb"),
    [(1e9, 9.42e-4, 80.0, 124e-6, 124e-6), (8e8, 1.96e-3, 300.0, 50e-6, 400e-6), (5e7, 6.0e-4, 5.0, 20e-6, 90e-6)],
)
def test_natural_frequency_is_the_eigenvalue_of_mass_and_two_chambers(
    B: float, a: float, m: float, Va: float, Vb: float
) -> None:
    # states (x, v, pa, pb) of the blocked-pump actuator linearised at rest: x' = v, m v' = a (pa - pb),
    # pa' = -B a v / Va, pb' = B a v / Vb (Merritt 1967 sec. 5.5); the oscillating pair is +-j w_h
    M = np.array([[0, 1, 0, 0], [0, 0, a / m, -a / m], [0, -B * a / Va, 0, 0], [0, B * a / Vb, 0, 0]])
    w = float(np.max(np.abs(np.linalg.eigvals(M).imag)))
    assert float(hydraulic_natural_frequency(B, a, m, Va, Vb)) == pytest.approx(w, rel=1e-10)


# ------------------------------------------------------------------------------------------- Pareto fronts
def _dominated_as_written(rows: list[tuple[float, float]], a: tuple[float, float]) -> bool:
    """Brute force on the CSV's numbers: minimise the first objective, maximise the second."""
    return any(b[0] <= a[0] and b[1] >= a[1] and (b[0] < a[0] or b[1] > a[1]) for b in rows)


def test_a_pump_sweep_front_is_non_dominated_as_written(tmp_path: Path) -> None:
    # the body mass does not depend on the vane count (the vanes fill their slots with the rotor's steel), so the
    # counts tie in mass up to the last bits of the sums while their flows differ: only the best flow of each
    # tie may stay on the front, whatever the rounding of the mass
    import pandas as pd

    study = tmp_path / "fan.toml"
    study.write_text(
        'name = "fan"\n[pump]\ntype = "vane"\nstator_radius = "25 mm"\nrotor_radius = "22.5 mm"\n'
        'vane_width = "2 mm"\ndepth = "10 mm"\nvane_count = 5\nmax_offset = "2 mm"\nspeed = "3000 rpm"\n'
        'rated_pressure = "60 bar"\n[fluid]\npreset = "iso-vg-32"\n[requirements]\nshaft_radius = "6 mm"\n'
        '[sweep]\nevaluate = "pump"\nobjectives = ["mass_kg", "max_flow_L_min"]\nsenses = ["min", "max"]\n'
        '[sweep.axes]\n"pump.vane_count" = [5, 7, 9]\n"pump.stator_radius" = ["25 mm", "26 mm"]\n'
    )
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sweep", str(study), "-o", str(out), "--workers", "1"])
    assert result.exit_code == 0, result.output
    sweep = pd.read_csv(out / "sweep.csv")
    front = pd.read_csv(out / "pareto.csv")
    rows = list(zip(sweep["mass_kg"], sweep["max_flow_L_min"], strict=True))
    expected = sorted(int(p) for p, a in zip(sweep["point"], rows, strict=True) if not _dominated_as_written(rows, a))
    assert sorted(front["point"].astype(int)) == expected
    assert set(front["pump.vane_count"]) == {7}  # N = 7 gives the most flow of this body at both radii


@pytest.mark.parametrize("shift", [1e-16, 1e-13, 1e-10])
def test_objectives_equal_to_nine_digits_are_ties(shift: float) -> None:
    from vdesign.sizing.pareto import non_dominated

    # b is lighter than a only below the CSV's 9 significant digits and gives less flow: a dominates b
    a, b = (1.5684967, 16.7058294), (1.5684967 * (1.0 - shift), 16.4370469)
    assert non_dominated(np.array([a, b]), ("min", "max")).tolist() == [True, False]
    # a real difference in the 8th digit still counts
    c = (1.5684967 * (1.0 - 1e-7), 16.4370469)
    assert non_dominated(np.array([a, c]), ("min", "max")).tolist() == [True, True]


def test_designs_that_print_alike_are_all_kept() -> None:
    from vdesign.sizing.pareto import non_dominated

    # an epsilon-constraint schedule whose neighbouring points converge to one design: mass [kg] and shaft energy
    # [J] agree to the 9 digits of the CSV (1.03377308, 1.89108897) and differ below them; by the numbers as
    # written none dominates another, so all three stay (formerly only the one lucky in the last bits)
    rows = np.array([[1.033773081, 1.891088971], [1.033773079, 1.891088969], [1.0337730804, 1.8910889704]])
    assert [f"{m:.9g}" for m in rows[:, 0]] == ["1.03377308"] * 3
    assert non_dominated(rows).tolist() == [True, True, True]


# ------------------------------------------------------------------------------------------- one geometry check
_PLATE = (
    'name = "plate"\n[pump]\ntype = "vane"\nstator_radius = "30 mm"\nrotor_radius = "{r}"\nvane_width = "1.5 mm"\n'
    'depth = "50 mm"\nvane_count = {N}\nmax_offset = "{x}"\nspeed = "1500 rpm"\nrated_pressure = "20 bar"\n'
    '[fluid]\npreset = "iso-vg-46"\n[requirements]\nshaft_radius = "5 mm"\n'
)


@pytest.mark.parametrize(
    ("r", "N", "x", "key"),
    [
        ("27 mm", 1, "2.5 mm", "pump.vane_count"),  # a negative port span on the old drawing
        ("27 mm", 4, "4 mm", "pump.max_offset"),  # the rotor would cut into the bore (x > R - r)
        ("29.9 mm", 4, "2.5 mm", "pump.max_offset"),
        ("27 mm", 6, "3 mm", "pump.max_offset"),  # x = R - r: rotor touches the ring, still refused by the gap rule
    ],
)
def test_export_refuses_every_geometry_the_pump_command_refuses(
    tmp_path: Path, r: str, N: int, x: str, key: str
) -> None:
    study = tmp_path / "plate.toml"
    study.write_text(_PLATE.format(r=r, N=N, x=x))
    pump = CliRunner().invoke(app, ["pump", str(study), "-o", str(tmp_path / "p"), "--no-plots"])
    drawing = CliRunner().invoke(app, ["export", str(study), "--format", "dxf", "-o", str(tmp_path / "d")])
    if pump.exit_code == 0:  # x = R - r passes the geometry rules (a design keeps min_rotor_gap on top)
        assert drawing.exit_code == 0, drawing.output
        return
    assert pump.exit_code == 2 and drawing.exit_code == 2, drawing.output
    assert key in pump.output
    assert drawing.output.strip().splitlines()[-1] == pump.output.strip().splitlines()[-1]  # the same line
    assert not (tmp_path / "d").exists()


def test_two_vanes_leave_no_port_to_draw(tmp_path: Path) -> None:
    # ports timed to the chamber pitch: each land spans 360/N deg, each kidney 180 - 360/N deg, zero for N = 2
    study = tmp_path / "plate.toml"
    study.write_text(_PLATE.format(r="27 mm", N=2, x="2.5 mm"))
    drawing = CliRunner().invoke(app, ["export", str(study), "--format", "dxf", "-o", str(tmp_path / "d")])
    assert drawing.exit_code == 2
    assert "pump.vane_count" in drawing.output and "0 deg" in drawing.output


# ------------------------------------------------------------------------------------------- cycles and radians
# a hertz counts cycles and a revolution is one cycle, 2 pi rad (ISO 80000-3: w = 2 pi f, w = 2 pi n)
@pytest.mark.parametrize(
    ("text", "unit", "expected"),
    [
        ("50 Hz", "rad/s", 2.0 * math.pi * 50.0),  # a valve spool's natural frequency, a shaft at 50 rev/s
        ("25 Hz", "rad/s", 2.0 * math.pi * 25.0),  # 1500 rpm written as a rotational frequency
        ("5 kHz", "rad/s", 2.0 * math.pi * 5e3),
        ("100 mHz", "rad/s", 2.0 * math.pi * 0.1),
        ("1500 rpm", "Hz", 25.0),
        ("44 rad/s", "Hz", 44.0 / (2.0 * math.pi)),  # a stator bandwidth read off a Bode plot in rad/s
        ("360 deg/s", "Hz", 1.0),
        ("2 turn/s", "Hz", 2.0),
        # unchanged: same kind on both sides, or a bare rate
        ("1750 rpm", "rad/s", 1750.0 * 2.0 * math.pi / 60.0),
        ("7 Hz", "Hz", 7.0),
        ("19.5 rad/s", "1/s", 19.5),
        ("50 1/s", "rad/s", 50.0),
    ],
)
def test_a_frequency_and_an_angular_speed_differ_by_two_pi(text: str, unit: str, expected: float) -> None:
    from vdesign.units import to_si

    assert to_si(text, unit) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    ("key", "cycles", "angular"),
    [
        ("pump.speed", "25 Hz", "1500 rpm"),
        ("stator.bandwidth", "15 Hz", f"{2.0 * math.pi * 15.0!r} rad/s"),
        ("valve.natural_frequency", "60 Hz", f"{2.0 * math.pi * 60.0!r} rad/s"),
        ("requirements.frequency", "2 Hz", "120 rpm"),
    ],
)
def test_a_study_reads_the_same_rate_in_either_spelling(key: str, cycles: str, angular: str) -> None:
    from vdesign.study import Study

    base = {
        "pump": {"type": "vane", "speed": "1500 rpm"},
        "stator": {"model": "second-order", "bandwidth": "15 Hz"},
        "valve": {"natural_frequency": "60 Hz"},
        "requirements": {"frequency": "2 Hz"},
    }
    section, name = key.split(".")
    values = []
    for text in (cycles, angular):
        data = {k: dict(v) for k, v in base.items()}
        data[section][name] = text
        values.append(getattr(getattr(Study.from_dict(data, name="rates"), section), name))
    assert values[0] == pytest.approx(values[1], rel=1e-12)
