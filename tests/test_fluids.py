"""Fluid presets and the effective bulk modulus (Merritt's series-spring form)."""

from __future__ import annotations

import pytest

from vdesign.fluids import PRESETS, effective_bulk_modulus, preset


def test_presets_have_their_sources_values() -> None:
    water = preset("water")
    # CRC Handbook, water at 20 degC
    assert water.density == pytest.approx(998.2) and water.viscosity == pytest.approx(1.002e-3)
    # ISO 3448 grade points: kinematic viscosity 32 and 46 cSt at 40 degC
    assert PRESETS["iso-vg-32"].kinematic_viscosity == pytest.approx(32e-6)
    assert PRESETS["iso-vg-46"].kinematic_viscosity == pytest.approx(46e-6)


def test_overrides_and_unknowns() -> None:
    assert preset("water", viscosity=2e-3).viscosity == 2e-3
    with pytest.raises(ValueError, match="unknown fluid preset"):
        preset("honey")
    with pytest.raises(ValueError, match="unknown fluid property"):
        preset("water", colour=1.0)


def test_gas_free_rigid_gives_liquid_modulus() -> None:
    assert effective_bulk_modulus(1.5e9, 1e6) == pytest.approx(1.5e9)


def test_air_dominates_at_low_pressure() -> None:
    # closed form for 1 % air at the reference pressure (isothermal): 1/Be = 0.99/Bl + 0.01/p0
    bl, p0 = 2.18e9, 101325.0
    expected = 1.0 / (0.99 / bl + 0.01 / p0)
    assert effective_bulk_modulus(bl, p0, air_fraction=0.01) == pytest.approx(expected, rel=1e-12)
    # compressing the air raises the modulus
    assert effective_bulk_modulus(bl, 10 * p0, air_fraction=0.01) > 5 * expected


def test_compliance_is_a_series_spring() -> None:
    # hose compliance C on volume V alone: Be = V/C
    assert effective_bulk_modulus(1e30, 1e5, compliance=1e-13, volume=7e-5) == pytest.approx(7e-5 / 1e-13, rel=1e-9)


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="absolute pressure"):
        effective_bulk_modulus(1e9, 0.0)
    with pytest.raises(ValueError, match="air fraction"):
        effective_bulk_modulus(1e9, 1e5, air_fraction=1.0)


# ------------------------------------------------------------------------------------ temperature dependence
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from vdesign.fluids import (  # noqa: E402
    REFERENCE_TEMPERATURE,
    walther_viscosity,
    water_density,
    water_vapour_pressure,
    water_viscosity,
)

C0 = 273.15


@pytest.mark.parametrize("grade, nu40", [("iso-vg-32", 32e-6), ("iso-vg-46", 46e-6)])
def test_walther_passes_through_both_grade_points(grade: str, nu40: float) -> None:
    # closed form: the two points define A and B, so the equation returns them exactly
    nu100 = {"iso-vg-32": 5.4e-6, "iso-vg-46": 6.7e-6}[grade]  # the data-sheet values the module cites
    assert walther_viscosity(C0 + 40.0, nu40, C0 + 40.0, nu100, C0 + 100.0) == pytest.approx(nu40, rel=1e-12)
    assert preset(grade, temperature=C0 + 40.0).kinematic_viscosity == pytest.approx(nu40, rel=1e-12)
    assert preset(grade, temperature=C0 + 100.0).kinematic_viscosity == pytest.approx(nu100, rel=1e-12)


@given(st.floats(C0 - 20.0, C0 + 149.0), st.floats(0.5, 30.0))
def test_oil_thins_as_it_warms(t: float, dt: float) -> None:
    cold, warm = preset("iso-vg-46", temperature=t), preset("iso-vg-46", temperature=min(t + dt, C0 + 150.0))
    assert warm.kinematic_viscosity < cold.kinematic_viscosity
    assert warm.density < cold.density


def test_water_against_the_crc_tables() -> None:
    # CRC Handbook of Chemistry and Physics (97th ed.): density 6-5, viscosity 6-247, vapour pressure 6-9
    for t, rho, mu, pv in [
        (40.0, 992.22, 0.6527e-3, 7.3849e3),
        (60.0, 983.20, 0.4665e-3, 19.946e3),
        (80.0, 971.80, 0.3544e-3, 47.416e3),
    ]:
        assert water_density(C0 + t) == pytest.approx(rho, abs=0.05)
        assert water_viscosity(C0 + t) == pytest.approx(mu, rel=0.025)  # Vogel's fit: within 2.5 %
        assert water_vapour_pressure(C0 + t) == pytest.approx(pv, rel=0.01)
        water = preset("water", temperature=C0 + t)
        assert water.viscosity == pytest.approx(mu, rel=0.025)
        assert water.vapour_pressure == pytest.approx(pv, rel=0.01)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_reference_temperature_keeps_the_cited_values(name: str) -> None:
    moved, cited = preset(name, temperature=REFERENCE_TEMPERATURE[name]), preset(name)
    for field in ("density", "viscosity", "bulk_modulus", "vapour_pressure"):
        assert getattr(moved, field) == pytest.approx(getattr(cited, field), rel=1e-12)  # round-off of log10s


def test_override_wins_and_range_is_checked() -> None:
    assert preset("iso-vg-32", temperature=C0 + 80.0, viscosity=0.01).viscosity == 0.01
    for name, t in [("water", C0 + 120.0), ("water", C0), ("iso-vg-46", C0 + 200.0), ("iso-vg-32", C0 - 40.0)]:
        with pytest.raises(ValueError, match="modelled from"):
            preset(name, temperature=t)


def test_study_temperature_reaches_the_pump_losses() -> None:
    """Warmer oil is thinner: more gap leakage (laminar, proportional to 1/mu), lower volumetric efficiency."""
    from vdesign.actuator import build_fluid
    from vdesign.pumpsheet import pump_report
    from vdesign.study import StudyError, parse_study

    base = {
        "pump": {"stator_radius": "30 mm", "rotor_radius": "27 mm", "vane_width": "2 mm", "depth": "20 mm",
                 "vane_count": 7, "max_offset": "1.5 mm", "speed": "1450 rpm", "rated_pressure": "50 bar"},
        "fluid": {"preset": "iso-vg-46"},
    }  # fmt: skip
    eff = {}
    for t in ("20 degC", "40 degC", "80 degC"):
        study = parse_study({**base, "fluid": {"preset": "iso-vg-46", "temperature": t}}, name="warm")
        eff[t] = float(pump_report(study).summary["volumetric_efficiency_pct"].iloc[0])
    assert eff["20 degC"] > eff["40 degC"] > eff["80 degC"]
    assert build_fluid(parse_study(base, name="warm")) == preset("iso-vg-46")
    with pytest.raises(StudyError, match="fluid.temperature"):
        build_fluid(parse_study({**base, "fluid": {"preset": "iso-vg-46", "temperature": "300 degC"}}, name="hot"))


def test_design_requirements_take_the_fluid_temperature() -> None:
    """The sizing sees the same liquid as the pump report: ISO VG 46 at 80 degC is the Walther value, not 46 cSt."""
    from pathlib import Path

    from vdesign.actuator import build_fluid
    from vdesign.sizing.requirements import requirements_from_study
    from vdesign.study import load_study

    study = load_study(Path(__file__).parent.parent / "studies" / "eha_single_rod.toml")
    hot = study.model_copy(update={"fluid": study.fluid.model_copy(update={"temperature": C0 + 80.0})})
    req = requirements_from_study(hot)
    assert req.viscosity == pytest.approx(build_fluid(hot).viscosity, rel=1e-12)
    nu_80 = walther_viscosity(C0 + 80.0, 46e-6, C0 + 40.0, 6.7e-6, C0 + 100.0)  # the grade's own two points
    assert req.viscosity == pytest.approx(nu_80 * preset("iso-vg-46", temperature=C0 + 80.0).density, rel=1e-12)
    assert requirements_from_study(study).viscosity == pytest.approx(46e-6 * 855.0, rel=1e-12)
