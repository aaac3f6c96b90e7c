"""Study files: strict keys, units, one-line errors naming the dotted path."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from vdesign.schema import REQUIRED
from vdesign.study import StudyError, load_study, parse_study, study_hash
from vdesign.units import UnitError, to_si

STUDIES = Path(__file__).resolve().parent.parent / "studies"
TEMPLATES = Path(__file__).resolve().parent.parent / "templates"


@pytest.mark.parametrize(
    ("text", "unit", "expected"),
    [
        # conversions by hand: 1 mm = 1e-3 m; 1750 rev/min = 1750*2*pi/60 rad/s; 1 bar = 1e5 Pa;
        # 1 L/min = 1e-3/60 m^3/s; 2e7 mm/s^3 = 2e4 m/s^3 (thesis Table III's k)
        ("17 mm", "m", 0.017),
        ("1750 rpm", "rad/s", 1750 * 2 * math.pi / 60),
        ("10 bar", "Pa", 1e6),
        ("700 kPa", "Pa", 7e5),
        ("6 L/min", "m^3/s", 1e-4),
        ("2e7 mm/s^3", "m/s^3", 2e4),
        ("283.5 mm^2", "m^2", 283.5e-6),
        ("10 ms", "s", 0.01),
        ("1 mPa*s", "Pa*s", 1e-3),
        (0.5, "m", 0.5),
    ],
)
def test_quantities_convert_to_si(text: object, unit: str, expected: float) -> None:
    assert to_si(text, unit) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("bad", ["17 kg", "17 mmm", "abc", "nan m", True, [1]])
def test_bad_quantities_raise_unit_error(bad: object) -> None:
    with pytest.raises(UnitError):
        to_si(bad, "m")


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"pump": {"stator_radus": "17 mm"}}, "pump.stator_radus: unknown key (did you mean 'stator_radius'?)"),
        ({"stator_radius": "17 mm"}, "stator_radius: unknown key (it belongs in [pump])"),
        ({"pump": {"bore": "19 mm"}}, "pump.bore: unknown key (it belongs in [cylinder])"),
        ({"pumpp": {}}, "pumpp: unknown key (did you mean 'pump'?)"),
        ({"pump": {"stator_radius": "17 kg"}}, "pump.stator_radius: '17 kg' is not a length"),
        ({"pump": {"depth": "16 furlongs per"}}, "pump.depth: cannot parse"),
        ({"load": {"mass": "-1 kg"}}, "load.mass: must be positive"),
        ({"controller": {"type": "pid", "tuning": "given"}}, "controller: pid controller needs kp"),
        ({"controller": {"type": "pd"}}, "controller.type: must be one of"),
        ({"pump": "vane"}, "pump: must be a table"),
        ({"plant": {"type": "linear", "gain": 540}}, "plant: linear plant needs pole, delay"),
    ],
)
def test_errors_name_the_dotted_path(data: dict, message: str) -> None:
    with pytest.raises(StudyError) as info:
        parse_study(data)
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value)


def test_problem_keys_have_no_default() -> None:
    # what defines the problem is the user's; the thesis values live in the thesis studies
    study = parse_study({})
    for dotted in REQUIRED:
        section, key = dotted.split(".")
        value = getattr(getattr(study, section), key) if getattr(study, section) is not None else None
        assert value is None, dotted
    # no thesis gains: the default controller is the SMC tuned to the study's plant (vdesign.control.tuning)
    assert study.controller.type == "smc" and study.controller.tuning == "auto"
    assert study.controller.lambda_ is None and study.controller.gain is None
    # and the thesis studies state them (thesis Table I, chapter II)
    proto = load_study(STUDIES / "prototype.toml")
    assert (proto.pump.stator_radius, proto.pump.rotor_radius) == (0.017, 0.016)
    assert (proto.pump.vane_width, proto.pump.depth, proto.pump.vane_count) == (0.0033, 0.016, 4)
    assert proto.pump.max_offset == 0.0007
    assert proto.pump.speed == pytest.approx(1750 * 2 * math.pi / 60)


def test_load_study_reports_file_problems(tmp_path: Path) -> None:
    with pytest.raises(StudyError, match="no such study file"):
        load_study(tmp_path / "missing.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[pump\nstator_radius = 1\n")
    with pytest.raises(StudyError, match="not valid TOML"):
        load_study(broken)
    wrong = tmp_path / "wrong.toml"
    wrong.write_text('[pump]\nrotor_radius = "16 kg"\n')
    with pytest.raises(StudyError, match=r"^wrong.toml: pump.rotor_radius"):
        load_study(wrong)


def test_hash_ignores_unit_spelling() -> None:
    a = parse_study({"pump": {"stator_radius": "17 mm"}}, name="x")
    b = parse_study({"pump": {"stator_radius": "1.7 cm"}}, name="x")
    c = parse_study({"pump": {"stator_radius": "18 mm"}}, name="x")
    assert study_hash(a) == study_hash(b) != study_hash(c)


@pytest.mark.parametrize(
    "path", sorted(STUDIES.glob("*.toml")) + sorted(TEMPLATES.glob("*.toml")), ids=lambda p: p.name
)
def test_shipped_studies_and_templates_validate(path: Path) -> None:
    load_study(path)


def test_extends_merges_the_base_key_by_key(tmp_path: Path) -> None:
    (tmp_path / "base.toml").write_text('name = "base"\n[pump]\ndepth = "20 mm"\nvane_count = 6\n')
    (tmp_path / "child.toml").write_text('extends = "base.toml"\n[pump]\nvane_count = 5\n')
    study = load_study(tmp_path / "child.toml")
    assert (study.name, study.pump.depth, study.pump.vane_count) == ("child", 0.02, 5)


def test_a_study_that_changes_the_controller_type_takes_none_of_the_base_controller(tmp_path: Path) -> None:
    """A pid base's gains and derivative weight belong to the pid law: an extending study that writes another type
    starts its controller from the schema's defaults; one that keeps the type takes the base's keys."""
    (tmp_path / "base.toml").write_text(
        '[controller]\ntype = "pid"\nkp = 0.2\nki = "0.5 1/s"\nderivative_weight = 1.0\n'
    )
    (tmp_path / "smc.toml").write_text('extends = "base.toml"\n[controller]\ntype = "smc"\n')
    (tmp_path / "pid.toml").write_text('extends = "base.toml"\n[controller]\ntype = "pid"\nki = "1 1/s"\n')
    smc = load_study(tmp_path / "smc.toml").controller
    assert smc.type == "smc" and smc.kp is None and smc.ki is None and smc.derivative_weight == 0.0
    pid = load_study(tmp_path / "pid.toml").controller
    assert (pid.kp, pid.ki, pid.derivative_weight) == (pytest.approx(0.2), pytest.approx(1.0), 1.0)


def test_extends_cycles_and_missing_bases_are_errors(tmp_path: Path) -> None:
    (tmp_path / "a.toml").write_text('extends = "b.toml"\n')
    (tmp_path / "b.toml").write_text('extends = "a.toml"\n')
    with pytest.raises(StudyError, match="cycle"):
        load_study(tmp_path / "a.toml")
    (tmp_path / "c.toml").write_text('extends = "nope.toml"\n')
    with pytest.raises(StudyError, match="no such study file"):
        load_study(tmp_path / "c.toml")


@pytest.mark.parametrize(
    ("law", "key", "value"),
    [("smc", "kp", 0.2), ("pid", "lambda", "20 1/s"), ("pid", "model_delay", "5 ms"), ("smc", "w_i", 1.0)],
)
def test_a_gain_of_another_law_is_refused_not_ignored(law: str, key: str, value: object) -> None:
    """kp means nothing to the sliding-mode law, lambda nothing to a PID: the study names the key instead of running
    a controller that ignores it."""
    with pytest.raises(StudyError, match=f"{key}: not a key of the {law} law"):
        parse_study({"controller": {"type": law, key: value}}, name="t")
