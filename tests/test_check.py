"""``run_check``: a study's vane pump against its requirement (thesis Table I and the prototype duty)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from vdesign.sizing import run_check
from vdesign.study import parse_study

PROTOTYPE = Path(__file__).resolve().parent.parent / "studies" / "prototype_design.toml"


def _study(**pump):
    data = tomllib.loads(PROTOTYPE.read_text())
    data["pump"].update(pump)
    return parse_study(data, name="check")


def test_table_i_passes_with_the_expected_numbers():
    frame = run_check(_study()).to_frame().set_index("constraint")
    assert frame["ok"].all()
    # thesis Table I: R - r - x = 17 - 16 - 0.7 mm; tip speed omega (R + x) = 183.26 rad/s * 17.7 mm
    assert frame.loc["rotor_gap", "value"] == pytest.approx(0.3, rel=1e-9)
    assert frame.loc["tip_speed", "value"] == pytest.approx(1750 * 2 * 3.141592653589793 / 60 * 0.0177, rel=1e-9)
    assert frame.loc["rotor_gap", "unit"] == "mm"


def test_full_table_i_offset_touches_the_rotor():
    # Table I designs for +-1.0 mm with R - r = 1 mm: the rotor touches the bore, below the 50 um running gap
    result = run_check(_study(max_offset="1.0 mm"))
    assert result.failed == ("rotor_gap",)
    row = result.to_frame().set_index("constraint").loc["rotor_gap"]
    assert row["value"] == pytest.approx(0.0, abs=1e-9) and not row["ok"]


def test_rig_bulk_modulus_fails_only_the_natural_frequency():
    # with the rig's identified 700 kPa (thesis Table II) w_h is 2.9 Hz < 3 x 5 Hz (study comment)
    data = tomllib.loads(PROTOTYPE.read_text())
    data["fluid"]["effective_bulk_modulus"] = "700 kPa"
    result = run_check(parse_study(data, name="rig"))
    assert result.failed == ("natural_frequency",)


def test_a_piston_pump_is_checked_against_the_piston_registry():
    # `vdesign check` accepts either pump; a piston pump gets its own constraints and no vane ones
    data = tomllib.loads(PROTOTYPE.read_text())
    data["pump"] = {"type": "piston", "piston_count": 9, "piston_diameter": "5 mm", "pitch_radius": "10 mm",
                    "max_angle": "0.3 rad", "leakage_coefficient": "1e-13 m^3/(s*Pa)", "speed": "1750 rpm"}  # fmt: skip
    result = run_check(parse_study(data, name="piston"))
    names = [row.constraint for row in result.rows]
    assert {"swash_angle", "ligament", "slipper_fit", "net_flow", "natural_frequency"} <= set(names)
    assert "vane_fit" not in names and "stator_force" not in names
    assert result.drive is not None and {"motor_thermal", "motor_peak", "motor_speed"} <= set(names)
