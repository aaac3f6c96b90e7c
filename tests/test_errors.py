"""The error family: every input error is a VdesignError (exit 2, one line), anything else is a bug (exit 3)."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest
from typer.testing import CliRunner

import vdesign.pumpsheet
from vdesign.cli import app
from vdesign.errors import VdesignError, VdesignWarning

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "vdesign"
STUDY = str(ROOT / "studies" / "prototype.toml")
runner = CliRunner()

#: Exception classes of the package that are not input errors, each with why (never seen by a user):
INTERNAL = {
    "vdesign.cli.Terminated": "SIGTERM raised as Ctrl-C inside a command; the CLI exits 143",
    "vdesign.codegen.NotStable": "control flow of the compiled-loop cache: the value gets no cache key",
    "vdesign.codegen.NotParametric": "control flow of the compiled-loop cache: the loop is built with numbers",
    "vdesign.htmlreport._NotRegular": "control flow of the report reader: the listed file is skipped",
}
#: The base names a class deriving from an exception or a warning can name (builtins and the package's own).
EXCEPTION_BASES = {"Exception", "BaseException", "ValueError", "TypeError", "KeyError", "OSError", "RuntimeError",
                   "UserWarning", "Warning", "KeyboardInterrupt", "LookupError", "ArithmeticError"}  # fmt: skip


def _exception_classes() -> list[type[BaseException]]:
    """Every class in ``vdesign/`` whose bases name an exception or a warning, found by reading the source."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        names = []
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef):
                bases = {b.id if isinstance(b, ast.Name) else getattr(b, "attr", "") for b in node.bases}
                if bases & EXCEPTION_BASES or any(b.endswith(("Error", "Warning", "Requirement")) for b in bases):
                    names.append(node.name)
        if names:
            module = importlib.import_module(".".join(path.relative_to(ROOT).with_suffix("").parts))
            found.extend(getattr(module, name) for name in names)
    return found


def test_every_exception_class_is_of_the_family_or_listed_as_internal() -> None:
    classes = _exception_classes()
    assert len(classes) >= 18  # the dozen input errors, OutputError, the warnings, the four internal ones
    for cls in classes:
        name = f"{cls.__module__}.{cls.__qualname__}"
        if name in INTERNAL:
            continue
        assert issubclass(cls, (VdesignError, VdesignWarning)), f"{name} is neither in the family nor internal"


def test_the_named_input_errors_are_value_errors_of_the_family() -> None:
    from vdesign.budget import BudgetError
    from vdesign.codegen import CompileWarning
    from vdesign.io import OutputError
    from vdesign.sizing.solve import InfeasibleRequirement
    from vdesign.study import StudyError
    from vdesign.units import UnitError

    for cls in (BudgetError, InfeasibleRequirement, StudyError, UnitError, OutputError):
        assert issubclass(cls, VdesignError) and issubclass(cls, ValueError), cls
    assert issubclass(OutputError, OSError)  # a file-system error too (the choice in vdesign.io)
    assert issubclass(CompileWarning, VdesignWarning) and issubclass(VdesignWarning, UserWarning)
    for name in INTERNAL:
        module, _, attr = name.rpartition(".")
        assert not issubclass(getattr(importlib.import_module(module), attr), VdesignError), name


def _pump_raising(monkeypatch: pytest.MonkeyPatch, exc: BaseException) -> None:
    def broken(study: object) -> None:
        raise exc

    monkeypatch.setattr(vdesign.pumpsheet, "pump_report", broken)


@pytest.mark.parametrize("cls", [c for c in _exception_classes() if issubclass(c, VdesignError)],
                         ids=lambda c: c.__name__)  # fmt: skip
def test_each_family_class_exits_2_with_its_message(
    cls: type[VdesignError], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    _pump_raising(monkeypatch, cls("pump.depth: a made-up cause"))
    result = runner.invoke(app, ["pump", STUDY, "-o", str(tmp_path / "o"), "--no-plots"])
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert result.exit_code == 2, result.output
    assert lines == ["error: pump.depth: a made-up cause"]


def test_a_bare_value_error_in_the_library_is_an_internal_error_exit_3(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.delenv("VDESIGN_DEBUG", raising=False)
    _pump_raising(monkeypatch, ValueError("operands could not be broadcast\ntogether with shapes (3,) (4,)"))
    result = runner.invoke(app, ["pump", STUDY, "-o", str(tmp_path / "o"), "--no-plots"])
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert result.exit_code == 3, result.output
    assert len(lines) == 1 and lines[0].startswith("error: internal error"), lines
    assert "ValueError" in lines[0] and "VDESIGN_DEBUG=1" in lines[0] and "Traceback" not in result.output


def test_vdesign_debug_shows_the_bug_itself(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("VDESIGN_DEBUG", "1")
    _pump_raising(monkeypatch, KeyError("vane_count"))
    result = runner.invoke(app, ["pump", STUDY, "-o", str(tmp_path / "o"), "--no-plots"])
    assert result.exit_code != 0 and isinstance(result.exception, KeyError)  # raised, with its traceback


def test_api_options_are_keyword_only_and_bad_ones_are_family_errors() -> None:
    import vdesign as vd

    study = vd.load_study(STUDY)
    with pytest.raises(TypeError):
        vd.design(study, False)  # type: ignore[misc]
    with pytest.raises(VdesignError, match="--samples must be at least 1"):
        vd.robust(study, samples=0)
    with pytest.raises(VdesignError, match="fmt must be 'dxf'"):
        vd.export(study, "x.svg", fmt="svg")  # type: ignore[arg-type]
    with pytest.raises(VdesignError, match="expected a Study"):
        vd.simulate({"pump": {}})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("option", "value"),
    [("samples", 2.5), ("samples", "10"), ("seed", 1.5), ("samples", True)],
)
def test_a_robust_count_that_is_no_whole_number_is_refused(option: str, value: object) -> None:
    # a count of samples or a seed is a whole number: 2.5 samples is not 2 of them (the CLI's typer option refuses it)
    import vdesign as vd

    with pytest.raises(VdesignError, match=f"--{option} must be a whole number"):
        vd.robust(vd.load_study(STUDY), **{option: value})


def test_frequencies_and_amplitude_that_are_no_numbers_are_refused() -> None:
    import vdesign as vd

    study = vd.load_study(str(ROOT / "studies" / "pid_1hz.toml"))
    with pytest.raises(VdesignError, match="frequencies: must be numbers in Hz"):
        vd.response(study, frequencies="abc")
    with pytest.raises(VdesignError, match="amplitude: must be a length in m"):
        vd.response(study, amplitude="1 mm")


def test_a_plant_whose_equations_are_not_finite_is_bad_input_exit_2(tmp_path: Path) -> None:
    # a 1 Pa bulk modulus: the Jacobian of the pressure rates at the initial state (the simulator's stiffness probe)
    # is not finite -- a study value outside its physical range, not a bug of the package
    study = tmp_path / "soft.toml"
    study.write_text(f'extends = "{Path(STUDY).as_posix()}"\n[fluid]\neffective_bulk_modulus = "1 Pa"\n', "utf-8")
    result = runner.invoke(app, ["simulate", str(study), "-o", str(tmp_path / "out"), "--no-plots"])
    assert result.exit_code == 2, result.output
    assert "not finite at its initial state" in result.output and "internal error" not in result.output
    assert len(result.output.strip().splitlines()) == 1
