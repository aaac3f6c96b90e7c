"""The glossary names every CSV column the commands write, and every unit suffix is one the glossary converts.

Every command runs once (module fixture) through typer's runner on short versions of the shipped studies; the
tests then read the header of every CSV written.
"""

from __future__ import annotations

import functools
import re
from pathlib import Path
from typing import Any

import pandas as pd
import pytest
from typer.testing import CliRunner

from vdesign.cli import app
from vdesign.glossary import COLUMNS, SI_FACTOR, UNIT_TEXT, describe, factor, to_column_unit, to_unit, unit_of

STUDIES = Path(__file__).resolve().parent.parent / "studies"
SIMULATED = (
    "prototype",
    "smc_1hz",
    "lqg_flow",
    "pid_linear_1hz",
    "eha_single_rod",
    "velocity_pump",
    "smith_linear_1hz_auto",
)  # eha: circuit
# columns; velocity_pump: velocity-loop, stepper and load-profile columns; smith_linear_1hz_auto: the
# margins of an auto-tuned loop
PUMPED = ("prototype", "smc_1hz")  # lqg_flow and pid_linear_1hz: state-space and linear plants, no pump

# a column "ends in a unit" when its last token(s) read as a unit, known to the glossary or not (so a new
# spelling such as _N_m or _um is caught); columns that are not quantities (status, constraint, ok) end otherwise
UNIT_TOKENS = (
    "cm3_rev", "L_min_bar", "L_min", "m2_s", "mm_s", "m_s", "rad_s", "N_m", "N_s_m", "kg_m3",
    "mm3", "cm3", "mm2", "m2", "m3", "um", "mm", "cm", "m", "bar", "Pa", "kPa", "MPa", "GPa",
    "W", "kW", "J", "kJ", "Hz", "rpm", "rad", "deg", "dB", "pct", "s", "ms", "us", "min", "N", "kN", "Nm", "kg", "g",
)  # fmt: skip
UNIT_RE = re.compile(r"_(" + "|".join(map(re.escape, UNIT_TOKENS)) + r")$")


def _run(*args: object, codes: tuple[int, ...] = (0,)) -> None:
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code in codes, f"vdesign {' '.join(map(str, args))}:\n{result.output}"


def _short(folder: Path, name: str, body: str) -> Path:
    """A study that extends a shipped one (absolute path) with ``body``."""
    path = folder / f"{name}.toml"
    path.write_text(f'extends = "{(STUDIES / f"{name}.toml").as_posix()}"\n{body}')
    return path


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[str]]:
    """Every command once; ``{"<run>/<file>.csv": columns}``."""
    root = tmp_path_factory.mktemp("glossary")
    studies = tmp_path_factory.mktemp("studies")
    for name in PUMPED:
        _run("pump", STUDIES / f"{name}.toml", "-o", root / f"pump_{name}")
    for name in SIMULATED:
        _run("simulate", _short(studies, name, '[trajectory]\nduration = "2 s"\n'), "-o", root / f"sim_{name}")
    _run("response", STUDIES / "pid_linear_1hz.toml", "--frequencies", "1 Hz, 4 Hz", "--no-plots", "-o",
         root / "response")  # fmt: skip
    efficiency = _short(studies, "efficiency_thesis", '[efficiency]\nfrequencies = ["2 Hz"]\ncycles = 1\n')
    _run("efficiency", efficiency, "-o", root / "efficiency")
    _run("design", STUDIES / "prototype_design.toml", "-o", root / "design")
    _run("check", STUDIES / "prototype_design.toml", "-o", root / "check")
    # the piston pump's columns: written whether its verification passes (0) or fails a criterion (1)
    _run("design", STUDIES / "piston_design.toml", "-o", root / "design_piston", codes=(0, 1))
    _run("check", root / "design_piston" / "design_best.toml", "-o", root / "check_piston")
    # a two-pump stack of six_axis.toml's light wrist axes, with a front as in sweep_frequency.toml
    (studies / "cases.csv").write_text(
        "requirements.bore [mm],requirements.mass [kg],requirements.amplitude [mm],requirements.frequency [Hz]\n"
        "16,3,4,4\n16,2,4,4\n"
    )
    sweep = _short(
        studies,
        "six_axis",
        '[sweep]\ncases = "cases.csv"\nobjectives = ["duty_frequency_Hz", "mass_kg"]\nsenses = ["max", "min"]\n',
    )
    _run("sweep", sweep, "--workers", "2", "-o", root / "sweep")
    _run("simulate", STUDIES / "identify_prototype.toml", "-o", root / "rig")
    log = root / "rig" / "trajectory.csv"
    _run("identify", log, "--method", "pem", "--study", STUDIES / "identify_prototype.toml", "-o", root / "pem")
    _run("identify", log, "--method", "subspace", "--inputs", "offset_mm", "--outputs", "position_mm",
         "-o", root / "subspace")  # fmt: skip
    return {
        path.relative_to(root).as_posix(): list(pd.read_csv(path, nrows=0).columns)
        for path in sorted(root.glob("*/*.csv"))
    }


def test_every_command_wrote_its_tables(written: dict[str, list[str]]) -> None:
    files = {Path(p).name for p in written}
    for name in ("pump_summary.csv", "pump_curve.csv", "pump_ripple.csv", "trajectory.csv", "summary.csv",
                 "loop.csv", "efficiency.csv", "design.csv", "sensitivity.csv", "verify.csv", "check.csv",
                 "sweep.csv", "pareto.csv", "stack.csv", "fit.csv", "response.csv"):  # fmt: skip
        assert name in files, name


def test_every_column_is_in_the_glossary(written: dict[str, list[str]]) -> None:
    missing = []
    for path, columns in written.items():
        for column in columns:
            try:
                assert describe(column).strip(), column
            except KeyError:
                missing.append(f"{path}: {column}")
    assert not missing, "columns without a glossary line:\n" + "\n".join(missing)


def test_every_unit_suffix_is_one_the_glossary_converts(written: dict[str, list[str]]) -> None:
    unknown = sorted(
        {f"{path}: {c}" for path, columns in written.items() for c in columns if UNIT_RE.search(c) and not unit_of(c)}
    )
    assert not unknown, "columns whose unit suffix has no SI_FACTOR:\n" + "\n".join(unknown)


def test_one_spelling_of_the_torque() -> None:
    assert "_Nm" in SI_FACTOR and "_N_m" not in SI_FACTOR
    assert unit_of("shaft_torque_Nm") == unit_of("mean_shaft_torque_Nm") == "_Nm"


def test_exact_names_win_over_patterns() -> None:
    assert describe("energy_in_J") == COLUMNS["energy_in_J"]  # not energy_<term>_J
    assert describe("pump_status") == COLUMNS["pump_status"]  # not pump_<column>


@pytest.mark.parametrize(
    ("column", "part"),
    [
        ("margin_vane_stress_pct", "vane_stress"),
        ("energy_throttle_xy_J", "throttle_xy"),
        ("verify_peak_offset_mm", COLUMNS["peak_offset_mm"]),
        ("valve_max_error_mm", COLUMNS["max_error_mm"]),
        ("pump.stator_radius_mm", "stator_radius"),
        ("CS_u0_y1_deg", "y1"),
        ("independent_flow_L_min", "flow_L_min"),
        ("output_L_min", "output"),
        ("y1_pressure", "pressure"),
    ],
)
def test_patterns_fill_in_the_name(column: str, part: str) -> None:
    assert part in describe(column)


@pytest.mark.parametrize("column", ["no_such_column", "verify_no_such_column", "pump_", "margin__pct", "a.b c"])
def test_unknown_column_raises_key_error(column: str) -> None:
    with pytest.raises(KeyError):
        describe(column)


def test_longest_suffix_wins() -> None:
    assert unit_of("velocity_mm_s") == "_mm_s" and unit_of("tip_speed_m_s") == "_m_s"
    assert unit_of("leakage_L_min_bar") == "_L_min_bar" and unit_of("displacement_cm3_rev") == "_cm3_rev"
    assert to_column_unit(2.5e-6, "total_envelope_cm3") == pytest.approx(2.5)


# each column suffix as (the SI unit vdesign holds, the unit the column is in), spelled for pint from the unit
# definitions (1 bar = 1e5 Pa, 1 L = 1e-3 m^3, 1 rpm = 2 pi rad/min, ...); None: not a scale of an SI value
# (a level already in dB, a model's own unit), whose factor is 1
PINT_UNITS: dict[str, tuple[str, str] | None] = {
    "_cm3_rev": ("m^3/turn", "cm^3/turn"),
    "_L_min_bar": ("m^3/(s*Pa)", "L/(min*bar)"),
    "_L_min": ("m^3/s", "L/min"),
    "_m2_s": ("m^2/s", "m^2/s"),
    "_rad_s": ("rad/s", "rad/s"),
    "_1_s2": ("1/s^2", "1/s^2"),
    "_1_s": ("1/s", "1/s"),
    "_m_s3": ("m/s^3", "m/s^3"),
    "_m_s2": ("m/s^2", "m/s^2"),
    "_m_s": ("m/s", "m/s"),
    "_mm_s": ("m/s", "mm/s"),
    "_mm2": ("m^2", "mm^2"),
    "_mm": ("m", "mm"),
    "_um": ("m", "micrometer"),
    "_bar": ("Pa", "bar"),
    "_kPa": ("Pa", "kPa"),
    "_MPa": ("Pa", "MPa"),
    "_MPa_m_s": ("Pa*m/s", "MPa*m/s"),
    "_W": ("W", "W"),
    "_J": ("J", "J"),
    "_Hz": ("Hz", "Hz"),
    "_rpm": ("rad/s", "revolution/minute"),
    "_pct": ("dimensionless", "percent"),
    "_s": ("s", "s"),
    "_N": ("N", "N"),
    "_Nm": ("N*m", "N*m"),
    "_cm3": ("m^3", "cm^3"),
    "_kg": ("kg", "kg"),
    "_g": ("kg", "g"),
    "_deg": ("rad", "degree"),
    "_dB": None,
    "_V": ("V", "V"),
    "_model": None,
    "_N_s_m": ("N*s/m", "N*s/m"),
    "_N_mm": ("N/m", "N/mm"),
    "_mm_s3": ("m/s^3", "mm/s^3"),
    "_mm_s2": ("m/s^2", "mm/s^2"),
    "_Pa_s": ("Pa*s", "Pa*s"),
    "_kg_m3": ("kg/m^3", "kg/m^3"),
    "_cm3_bar": ("m^3/Pa", "cm^3/bar"),
    "_kg_cm2": ("kg*m^2", "kg*cm^2"),
    "_K": ("K", "K"),
}


@functools.cache
def _registry() -> Any:
    import pint

    return pint.UnitRegistry()


def _pint_factor(suffix: str) -> float:
    units = PINT_UNITS[suffix]
    if units is None:
        return 1.0
    si, unit = units
    return float(_registry().Quantity(1.0, si).to(unit).magnitude)


def test_every_written_column_converts_a_known_si_value_as_pint_does(written: dict[str, list[str]]) -> None:
    """Each column the commands write: in the glossary, and its suffix's factor turns 1 SI unit into what pint
    makes of it in the column's unit (a suffix without a PINT_UNITS line fails: the test names each unit)."""
    suffixes = {unit_of(c) for columns in written.values() for c in columns} - {""}
    missing = sorted(s for s in suffixes if s not in PINT_UNITS)
    assert not missing, f"column suffixes without a unit definition in this test: {missing}"
    for suffix in sorted(suffixes):
        assert to_column_unit(1.0, f"x{suffix}") == pytest.approx(_pint_factor(suffix), rel=1e-12), suffix


def test_every_unit_of_the_glossary_is_defined_as_pint_defines_it() -> None:
    """SI_FACTOR whole (columns the fixture's runs do not write included), and every unit text of UNIT_TEXT by
    pint's reading of the text itself."""
    registry = _registry()
    assert set(SI_FACTOR) == set(PINT_UNITS)
    for suffix in SI_FACTOR:
        assert factor(suffix) == pytest.approx(_pint_factor(suffix), rel=1e-12), suffix
    for text, suffix in UNIT_TEXT.items():
        spelled = {"%": "percent", "-": "dimensionless", "N m": "N*m", "MPa m/s": "MPa*m/s", "um": "micrometer",
                   "cm^3/rev": "cm^3/turn"}  # fmt: skip
        pint_text = spelled.get(text, text)
        if suffix:  # 1 SI unit of the suffix's quantity, in the unit pint reads the text as
            expected = registry.Quantity(1.0, PINT_UNITS[suffix][0]).to(pint_text).magnitude
        else:  # the SI unit itself: 1 in SI base units
            expected = 1.0 / registry.Quantity(1.0, pint_text).to_base_units().magnitude
        assert to_unit(1.0, text) == pytest.approx(expected, rel=1e-12), text
        assert suffix == "" or factor(suffix) == factor(text), text
