"""The Python API (``import vdesign as vd``): names, dotted changes, SI attributes against CSV units, examples."""

from __future__ import annotations

import pydoc
import resource
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vdesign as vd
from vdesign.study import StudyError

ROOT = Path(__file__).resolve().parent.parent
API = ("load_study", "Study", "pump_report", "simulate", "design", "check", "efficiency", "sweep", "identify")

# unit conversions written out here, not taken from vdesign: 1 in = 25.4 mm (exact), 1 cm = 10 mm
LENGTH_MM = {"mm": 1.0, "cm": 10.0, "in": 25.4, "um": 1e-3}


def test_help_lists_the_api() -> None:
    text = pydoc.render_doc(vd, renderer=pydoc.plaintext)
    for name in API:
        assert f"vd.{name}" in text or f"{name}(" in text, name
    assert set(API) <= set(dir(vd))


def test_api_names_are_the_api_functions_even_after_every_module_loads() -> None:
    import inspect

    import vdesign.api
    import vdesign.comparison  # noqa: F401
    import vdesign.pumpsheet  # noqa: F401
    import vdesign.simulation  # noqa: F401
    import vdesign.sizing.solve  # noqa: F401
    import vdesign.sysid  # noqa: F401

    for name in ("simulate", "efficiency", "identify", "pump_report", "design", "drive", "check", "sweep"):
        function = getattr(vd, name)
        assert inspect.isfunction(function) and function is getattr(vdesign.api, name), name
        # help() shows the function's own signature, not a forwarder's (*args, **kwargs)
        assert "study" in inspect.signature(function).parameters or name == "identify", name
    with pytest.raises(AttributeError):
        vd.no_such_name  # noqa: B018


def test_import_loads_nothing_heavy_and_help_is_fast() -> None:
    heavy = "('vdesign.api', 'pandas', 'casadi', 'numpy')"
    code = f"import sys, vdesign; print(sorted(m for m in {heavy} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"

    def best_of_three(*args: str) -> float:
        """CPU seconds (user + system) of the child, the best of three: wall time on a shared machine is noise."""
        times = []
        for _ in range(3):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            subprocess.run([sys.executable, *args], capture_output=True, check=True)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            times.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
        return min(times)

    # vdesign's own share of `vdesign --help` (the interpreter's start measured apart), within its 0.2 s target
    assert best_of_three("-m", "vdesign", "--help") - best_of_three("-c", "pass") <= 0.2


@settings(max_examples=12, deadline=None)
@given(bore=st.floats(8.0, 60.0), unit=st.sampled_from(sorted(LENGTH_MM)), mass=st.floats(0.5, 50.0))
def test_with_changes_mapping_and_keywords_agree(bore: float, unit: str, mass: float) -> None:
    base = vd.Study.from_dict({"cylinder": {"bore": "20 mm", "rod": "0 mm"}}, name="mine")
    text = f"{bore / LENGTH_MM[unit]!r} {unit}"
    a = base.with_changes({"cylinder.bore": text, "load.mass": f"{mass} kg"})
    b = base.with_changes(cylinder__bore=text, load__mass=mass)  # a bare number is SI
    assert a.cylinder.bore == pytest.approx(bore * 1e-3, rel=1e-12)
    assert a.cylinder.bore == b.cylinder.bore and a.load.mass == b.load.mass == pytest.approx(mass)
    assert base.cylinder.bore == pytest.approx(0.020)  # unchanged


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"cylinder.bor": "20 mm"}, "cylinder.bor"),
        ({"cylinder.bore": "20 kg"}, "cylinder.bore"),
        ({"cylinder.bore.x": 1}, "cylinder.bore"),
        ({"nosection.x": 1}, "nosection"),
    ],
)
def test_with_changes_rejects_bad_keys_naming_them(changes: dict[str, object], message: str) -> None:
    base = vd.Study.from_dict({}, name="mine")
    with pytest.raises(StudyError, match=message.replace(".", r"\.")):
        base.with_changes(changes)


@settings(max_examples=6, deadline=None)
@given(
    radius=st.floats(20.0, 30.0),  # slot depth r/2 >= 9 mm holds twice the largest vane extension 1.4 gap
    gap=st.floats(1.0, 2.0),
    rpm=st.sampled_from([900.0, 1500.0, 3000.0]),
    vanes=st.integers(3, 9),
)
def test_pump_result_is_si_and_its_frame_is_the_csv(radius: float, gap: float, rpm: float, vanes: int) -> None:
    study = vd.Study.from_dict(
        {
            "fluid": {"preset": "iso-vg-46"},
            "pump": {
                "stator_radius": f"{radius} mm",
                "rotor_radius": f"{radius - gap} mm",
                "max_offset": f"{0.4 * gap} mm",
                "vane_width": "1.5 mm",
                "depth": "15 mm",
                "rated_pressure": "20 bar",
                "vane_count": vanes,
                "speed": f"{rpm} rpm",
            },
        },
        name="mine",
    )
    pump = vd.pump_report(study)
    row = pump.to_frame().iloc[0]
    assert pump.displacement * 1e6 == pytest.approx(row["displacement_cm3_rev"], rel=1e-12)
    assert pump.max_flow * 6e4 == pytest.approx(row["max_flow_L_min"], rel=1e-12)
    assert pump.mass == pytest.approx(row["mass_kg"], rel=1e-12)
    assert pump.volumetric_efficiency * 100 == pytest.approx(row["volumetric_efficiency_pct"], rel=1e-12)
    # ideal flow is displacement per revolution times revolutions per second (definition of displacement)
    assert pump.max_flow == pytest.approx(pump.displacement * rpm / 60.0, rel=1e-9)


def _run_example(name: str, out: Path) -> str:
    result = subprocess.run(
        [sys.executable, str(ROOT / "examples" / name), str(out)], capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_example_design_then_sweep(tmp_path: Path) -> None:
    import pandas as pd

    text = _run_example("design_then_sweep.py", tmp_path)
    assert "verified: True" in text
    sweep = pd.read_csv(tmp_path / "sweep.csv")
    # the swept frequencies are numbers in the unit their header names (the example wrote "2 Hz", "4 Hz")
    assert list(sweep["requirements.frequency_Hz"]) == [2.0, 4.0]
    assert (sweep["status"] == "ok").all()
    design = pd.read_csv(tmp_path / "design.csv")
    assert design["bore_mm"].iloc[0] == pytest.approx(25.0)  # the example's own 25 mm bore


def test_example_identify_then_redesign(tmp_path: Path) -> None:
    text = _run_example("identify_then_redesign.py", tmp_path)
    # the example's rig has 5 MPa and 550 N s/m; a noise-free log identifies them (pem's own fit tolerance)
    values = dict(line.split(" = ") for line in text.splitlines() if " = " in line and "(SI)" in line)
    assert float(values["fluid.effective_bulk_modulus"].split()[0]) == pytest.approx(5e6, rel=1e-3)
    assert float(values["load.viscous"].split()[0]) == pytest.approx(550.0, rel=1e-3)
    assert "redesigned:" in text and "verified: True" in text


def test_design_outcome_is_si_and_its_best_study_passes_check() -> None:
    # the example's 25 mm oil actuator (not the thesis rig), one vane count
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        from design_then_sweep import STUDY
    finally:
        sys.path.pop(0)
    study = vd.Study.from_dict(STUDY, name="slide25").with_changes({"design.vane_counts": [6, 6]})
    out = vd.design(study, verify=False)
    frame = out.to_frame()
    best = frame[frame["best"]].iloc[0]
    assert out.stator_radius * 1e3 == pytest.approx(best["stator_radius_mm"], rel=1e-12)
    assert out.mass == pytest.approx(best["mass_kg"], rel=1e-12)
    assert out.bore == pytest.approx(0.025) and out.count == 6
    # cross-method: the check of the written best study meets every constraint, with design.csv's margins
    checked = vd.check(out.best_study)
    assert checked.ok, checked.failed
    margins = checked.to_frame().set_index("constraint")["margin_pct"]
    assert {"motor_thermal", "motor_speed"} <= set(margins.index)  # check adds the drive motor's checks
    for name, pct in margins.drop(["motor_thermal", "motor_peak", "motor_speed"], errors="ignore").items():
        assert pct == pytest.approx(best[f"margin_{name}_pct"], abs=1e-4), name
    # a notebook shows one line and a table: the numbers the CLI prints, never the arrays (limit MAX_REPR = 2000)
    text = repr(out)
    assert text.startswith("DesignOutcome(pump=vane N=6, bore_mm=25,") and "verification=not run" in text
    assert len(text) < 2000 and len(repr(out.result)) < 2000 and len(repr(checked)) < 2000
    assert out._repr_html_().startswith("<table><caption>DesignOutcome</caption>")
    assert out.warnings == () and all(" = " in d for d in out.defaults_used)  # "key = value unit (rule)"


def test_results_show_their_headline_and_carry_the_defaults_the_cli_prints() -> None:
    from vdesign.actuator import defaults_used

    pump = {"stator_radius": "20 mm", "rotor_radius": "18 mm", "vane_width": "1.5 mm", "depth": "12 mm",
            "vane_count": 6, "max_offset": "0.8 mm", "speed": "1500 rpm", "rated_pressure": "20 bar"}  # fmt: skip
    study = vd.Study.from_dict({"fluid": {"preset": "iso-vg-32"}, "pump": pump}, name="mine")
    result = vd.pump_report(study)
    # the study leaves [pump] keys with stated rules out: the same list vdesign pump prints as "defaults used"
    assert result.defaults_used == tuple(defaults_used(study, ("pump",)))
    # the SI attribute [m^3/rev] shown in the CSV's cm^3/rev (1 cm^3 = 1e-6 m^3), to four significant digits
    assert repr(result).startswith(f"PumpResult(displacement_cm3_rev={result.displacement * 1e6:.4g}, ")
    assert len(repr(result)) < 200 and "DataFrame" not in repr(result)
