"""Defaults come from the study: required problem keys, plausible bare numbers, titles."""

from __future__ import annotations

import ast
import copy
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rig import LIMITS, thesis
from typer.testing import CliRunner

from vdesign.actuator import defaults_used
from vdesign.cli import app
from vdesign.study import StudyError, parse_study

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()


def _without(data: dict, dotted: str) -> dict:
    data = copy.deepcopy(data)
    section, key = dotted.split(".")
    data[section].pop(key)
    return data


# ------------------------------------------------------------------------------------------ required keys
SIMULATED = [
    "fluid.preset", "pump.speed", "pump.stator_radius", "pump.rotor_radius", "pump.vane_width", "pump.depth",
    "pump.vane_count", "pump.max_offset", "cylinder.bore", "cylinder.stroke", "load.mass",
]  # fmt: skip


@pytest.mark.parametrize("dotted", SIMULATED)
def test_a_simulation_without_a_problem_key_names_it(dotted):
    from vdesign.assemble import setup_from_study

    with pytest.raises(StudyError) as info:
        setup_from_study(parse_study(_without(thesis(), dotted), name="t"))
    message = str(info.value)
    assert message.startswith(f"{dotted}: required") and "\n" not in message


@pytest.mark.parametrize(
    ("dotted", "fallback"),
    [
        ("requirements.max_pressure", None),
        ("requirements.stator_force_limit", "stator.force_limit"),
        ("requirements.stator_moving_mass", "stator.mass"),
        ("requirements.shaft_radius", None),
        ("fluid.preset", None),
    ],
)
def test_a_design_without_a_limit_names_it(dotted, fallback):
    from vdesign.sizing.requirements import requirements_from_study

    data = thesis({"requirements": {"amplitude": "4 mm", "frequency": "5 Hz"}})
    with pytest.raises(StudyError, match=rf"^{dotted}: required"):
        requirements_from_study(parse_study(_without(data, dotted), name="t"))
    if fallback is not None:  # the stator section's own key is the fall-back (one value, two places)
        section, key = fallback.split(".")
        moved = _without(data, dotted)
        moved[section] = {**moved.get(section, {}), key: LIMITS[dotted.split(".")[1]]}
        requirements_from_study(parse_study(moved, name="t"))


def test_a_second_order_stator_needs_its_bandwidth():
    with pytest.raises(StudyError, match=r"^stator.bandwidth: a second-order stator needs its bandwidth"):
        parse_study({"stator": {"model": "second-order"}})


def test_minimal_study_of_my_own_is_told_what_is_missing(tmp_path):
    # a new user's study: an oil-filled 40 mm actuator; each run names the next missing key, one line, exit 2
    path = tmp_path / "mine.toml"
    text = '[cylinder]\nbore = "40 mm"\n'
    missing = []
    for _ in range(20):
        path.write_text(text)
        result = runner.invoke(app, ["simulate", str(path), "-o", str(tmp_path / "o")])
        if result.exit_code != 2 or "required" not in result.output and "controller" not in result.output:
            break
        assert result.output.count("\n") == 1, result.output
        key = result.output.removeprefix("error: ").split(":")[0]
        missing.append(key)
        given_values = {
            "cylinder.stroke": '"200 mm"', "fluid.preset": '"iso-vg-46"', "pump.speed": '"1500 rpm"',
            "pump.stator_radius": '"25 mm"', "pump.rotor_radius": '"23 mm"', "pump.vane_width": '"4 mm"',
            "pump.depth": '"20 mm"', "pump.vane_count": "7", "pump.max_offset": '"1.2 mm"', "load.mass": '"50 kg"',
            "trajectory.duration": '"2 s"', "trajectory.amplitude": '"20 mm"',
            "trajectory.frequency": '"0.5 Hz"',
        }  # fmt: skip
        if key == "controller":
            text += '[controller]\ntype = "pid"\nkp = 0.05\n'
        else:
            section, name = key.split(".")
            text = text.replace(f"[{section}]\n", f"[{section}]\n{name} = {given_values[key]}\n", 1)
            if f"[{section}]" not in text:
                text += f"[{section}]\n{name} = {given_values[key]}\n"
    assert {"cylinder.stroke", "load.mass", "pump.stator_radius", "trajectory.duration"} <= set(missing)
    assert "trajectory.amplitude" in missing  # no thesis duty


# ------------------------------------------------------------------------------------------ plausible numbers
PLAUSIBLE = [
    # key, SI unit, plausible range (vdesign.study), the unit the message should suggest for a small number
    ("requirements.max_pressure", "Pa", (1e5, 1e9), "bar"),
    ("cylinder.precharge", "Pa", (1e3, 1e9), "bar"),
    ("pump.stator_radius", "m", (1e-4, 1.0), "mm"),
    ("cylinder.bore", "m", (1e-3, 2.0), "mm"),
    ("pump.speed", "rad/s", (0.1, 1.05e4), "rpm"),
    ("load.mass", "kg", (1e-3, 1e6), "g"),
    ("fluid.effective_bulk_modulus", "Pa", (1e4, 1e11), "bar"),
]


@settings(max_examples=40, deadline=None)
@given(case=st.sampled_from(PLAUSIBLE), factor=st.floats(1.5, 1e6), low=st.booleans())
def test_a_bare_number_outside_its_plausible_range_stops_naming_its_unit(case, factor, low):
    dotted, unit, (lo, hi), _ = case
    value = lo / factor if low else hi * factor
    section, key = dotted.split(".")
    with pytest.raises(StudyError) as info:
        parse_study({section: {key: value}})
    message = str(info.value)
    assert message.startswith(f"{dotted}: {value!r} was read as {value!r} {unit}") and "\n" not in message
    # the same number with its unit written is taken as written
    assert getattr(getattr(parse_study({section: {key: f"{value!r} {unit}"}}), section), key) == pytest.approx(value)


@settings(max_examples=40, deadline=None)
@given(case=st.sampled_from(PLAUSIBLE), position=st.floats(0.0, 1.0))
def test_a_bare_number_inside_its_plausible_range_is_si(case, position):
    dotted, _, (lo, hi), _ = case
    value = lo * (hi / lo) ** position  # log-uniform inside the range
    section, key = dotted.split(".")
    assert getattr(getattr(parse_study({section: {key: value}}), section), key) == pytest.approx(value)


@pytest.mark.parametrize(("dotted", "unit", "bounds", "meant"), PLAUSIBLE)
def test_the_message_suggests_the_unit_that_was_meant(dotted, unit, bounds, meant):
    # what a user types meaning the usual unit: 80 (bar), 17 (mm), 20000 (rpm), 5e6 (g), 700 (bar)
    small = {"Pa": 80, "m": 17, "rad/s": 20000, "kg": 5e6}[unit] if dotted != "fluid.effective_bulk_modulus" else 700
    section, key = dotted.split(".")
    with pytest.raises(StudyError) as info:
        parse_study({section: {key: small}})
    assert f'write "{small!r} {meant}" if you meant {meant}' in str(info.value)


def test_the_issue_example_reads_as_it_should():
    with pytest.raises(StudyError) as info:
        parse_study({"requirements": {"max_pressure": 80}})
    assert str(info.value) == (
        "requirements.max_pressure: 80 was read as 80 Pa (a bare number is SI), outside the plausible "
        '1e+05..1e+09 Pa; write "80 bar" if you meant bar'
    )


# ------------------------------------------------------------------------------------------ reported defaults
def test_defaults_used_lists_exactly_what_the_study_left_out():
    data = thesis({"load": {"coulomb": "5 N"}})
    used = defaults_used(parse_study(data), ("load", "cylinder"))
    # tests/rig.py gives load.viscous; coulomb is written here; cylinder.precharge is left to its rule
    assert used == ["cylinder.precharge = 101325 Pa (filled at the standard atmosphere)"]


def test_a_run_prints_its_defaults(tmp_path):
    # an open-loop rig that holds still: the run succeeds and lists the stated-rule defaults it took
    text = (
        'name = "still"\n[trajectory]\ntype = "step"\namplitude = "0 mm"\nduration = "0.05 s"\n[fluid]\n'
        'preset = "water"\n[pump]\nspeed = "1750 rpm"\nstator_radius = "17 mm"\nrotor_radius = "16 mm"\n'
        'vane_width = "3.3 mm"\ndepth = "16 mm"\nvane_count = 4\nmax_offset = "0.7 mm"\n[cylinder]\n'
        'bore = "19.05 mm"\nstroke = "101.6 mm"\n[load]\nmass = "10 kg"\n[controller]\ntype = "open-loop"\n'
    ).replace('max_offset = "0.7 mm"\n', 'max_offset = "0.7 mm"\nrated_pressure = "10 bar"\n')
    path = tmp_path / "still.toml"
    path.write_text(text)
    result = runner.invoke(app, ["simulate", str(path), "-o", str(tmp_path / "o")])
    assert result.exit_code == 0, result.output
    line = next(x for x in result.output.splitlines() if x.startswith("defaults used:"))
    assert "load.viscous = 0 N*s/m (no viscous friction)" in line and "cylinder.precharge" in line
    # no [requirements] shaft_radius: the torsion rule's shaft, stated. 1.945 cm^3/rev at 10 bar is 0.3096 N m
    # (D p / 2 pi); a solid shaft at 85 MPa needs r = (2 T / (pi tau))^(1/3) = 1.32 mm (Shigley eq 3-37)
    torque = 1.945e-6 * 10e5 / (2 * math.pi)
    radius_mm = (2 * torque / (math.pi * 0.75 * 0.18 * 630e6)) ** (1 / 3) * 1e3
    assert f"requirements.shaft_radius = {radius_mm:.3g} mm (torsion minimum" in line


# ------------------------------------------------------------------------------------------ titles
def _title_strings(tree: ast.AST):
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        name = getattr(node.func, "attr", getattr(node.func, "id", ""))
        args = list(node.args) if name in ("set_title", "suptitle", "title") else []
        args += [k.value for k in node.keywords if k.arg in ("title", "label")]
        for arg in args:
            for part in ast.walk(arg):
                if isinstance(part, ast.Constant) and isinstance(part.value, str):
                    yield part.value


def test_no_plot_title_names_the_thesis():
    # titles name the study; "thesis Fig 5-3" belongs in docstrings, not on every study's plot
    found = []
    for path in sorted((ROOT / "vdesign").rglob("*.py")):
        for text in _title_strings(ast.parse(path.read_text())):
            if "thesis fig" in text.lower():
                found.append(f"{path.name}: {text!r}")
    assert not found, found


def test_efficiency_plot_title_is_the_study_name(monkeypatch, tmp_path):
    import matplotlib.axes

    from vdesign.comparison import run_efficiency
    from vdesign.study import load_study

    titles = []
    original = matplotlib.axes.Axes.set_title
    monkeypatch.setattr(matplotlib.axes.Axes, "set_title", lambda ax, t, *a, **k: titles.append(t) or original(ax, t))
    data = dict(load_study(ROOT / "studies" / "efficiency_thesis.toml").raw)
    data["efficiency"] = {"frequencies": ["1 Hz"], "cycles": 1}  # no mass: the [load] mass is swept
    data["load"] = {**data["load"], "mass": "12.5 kg"}
    data["name"] = "my_arm"
    run_efficiency(parse_study(data, name="my_arm")).plot(tmp_path / "e.png")
    assert titles == ["my_arm: efficiency, 12.5 kg"]


def test_check_plot_title_names_the_study(monkeypatch, tmp_path):
    import matplotlib.axes

    from vdesign.sizing import run_check

    titles = []
    original = matplotlib.axes.Axes.set_title
    monkeypatch.setattr(matplotlib.axes.Axes, "set_title", lambda ax, t, *a, **k: titles.append(t) or original(ax, t))
    study = parse_study(thesis({"requirements": {"amplitude": "4 mm", "frequency": "5 Hz"}}), name="my_rig")
    run_check(study).plot(tmp_path / "check.png", study.name)
    assert len(titles) == 1 and titles[0].startswith("my_rig: N = 4: ")


@settings(max_examples=25, deadline=None)
@given(
    rotor_mm=st.floats(12.0, 60.0),
    gap_ratio=st.floats(0.05, 0.1),
    pressure_bar=st.one_of(st.none(), st.floats(5.0, 300.0)),
)
def test_shaft_rule_without_requirements_shaft_radius(rotor_mm, gap_ratio, pressure_bar):
    # pumps unlike Table I (12-60 mm rotors): with a pressure, the torsion minimum r = (2 T/(pi tau))^(1/3) of the
    # ideal torque D p / 2 pi (Shigley eq 3-37; tau = 0.75 x 0.18 x 630 MPa, ASME shafting code, 1045 CD); without
    # one the largest shaft the hub holds, r (1 - slot_depth_ratio) - min_hub_wall = r/2 - 1 mm
    from vdesign.actuator import rule_shaft_radius, vane_geometry
    from vdesign.pumps.vane import displacement

    r = rotor_mm * 1e-3
    R = r * (1 + gap_ratio)
    x = 0.4 * (R - r)
    pump = {"speed": "1500 rpm", "stator_radius": R, "rotor_radius": r, "vane_width": "2 mm", "depth": r,
            "vane_count": 7, "max_offset": x}  # fmt: skip
    if pressure_bar is not None:
        pump["rated_pressure"] = f"{pressure_bar} bar"
    study = parse_study({"pump": pump}, name="t")
    if pressure_bar is None:
        expected = r / 2 - 1e-3
    else:
        torque = float(displacement(x, R, r, 2e-3, r, 7)) * pressure_bar * 1e5 / (2 * math.pi)
        expected = (2 * torque / (math.pi * 0.75 * 0.18 * 630e6)) ** (1 / 3)
    assert rule_shaft_radius(study) == pytest.approx(expected, rel=1e-9)
    if expected < r / 2:  # the rotor holds it
        assert vane_geometry(study).shaft_radius == pytest.approx(expected, rel=1e-9)
    given_shaft = parse_study({"pump": pump, "requirements": {"shaft_radius": "3 mm"}}, name="t")
    assert vane_geometry(given_shaft).shaft_radius == 3e-3  # the study's own wins
