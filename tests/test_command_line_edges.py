"""Edges of the command line and the API: nothing the user wrote is replaced, every message names its value, a flag
a command does not read is refused, an API command takes a Study or says what to pass.

Expected values come from the files the tests write, from the rule the test states, or from the input itself
(bytes unchanged), never from the code's own output. The studies are pumps unlike the thesis rig (an oil pump of
seven vanes, 32 mm bore).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import vdesign as vd
from vdesign.cli import app
from vdesign.io import LIVE_FILES, MANIFEST, OUTPUT_FILES, read_manifest
from vdesign.study import StudyError

runner = CliRunner()

# an oil pump of seven vanes at 40 bar on a 32/16 mm cylinder, 25 kg (not the thesis rig)
PUMP = """
name = "edge_pump"
[pump]
stator_radius = "24 mm"
rotor_radius = "22.5 mm"
vane_width = "2.5 mm"
depth = "20 mm"
vane_count = 7
max_offset = "1.0 mm"
speed = "1450 rpm"
rated_pressure = "40 bar"
[fluid]
preset = "iso-vg-46"
[cylinder]
type = "double-rod"
bore = "32 mm"
rod = "16 mm"
stroke = "200 mm"
[load]
mass = "25 kg"
viscous = "900 N*s/m"
[stator]
model = "ideal"
[controller]
type = "smc"
lambda = "60 1/s"
gain = "4e7 mm/s^3"
boundary_layer = "400 m/s^2"
[trajectory]
type = "sine"
amplitude = "10 mm"
frequency = "2 Hz"
duration = "2 s"
[requirements]
amplitude = "10 mm"
frequency = "2 Hz"
max_pressure = "40 bar"
stator_force_limit = "600 N"
stator_bandwidth = "12 Hz"
stator_moving_mass = "120 g"
shaft_radius = "8 mm"
"""
SWEEP = '\n[sweep]\nevaluate = "pump"\n[sweep.axes]\n"pump.depth" = ["16 mm", "20 mm"]\n'


def _cli(*args: object) -> object:
    return runner.invoke(app, [str(a) for a in args])


def _one_line(result: object, *needles: str) -> str:
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    assert "internal error" not in lines[0] and "Traceback" not in result.output
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def _study(folder: Path, extra: str = "", name: str = "study.toml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(PUMP + extra, encoding="utf-8")
    return path


def _log(path: Path, rows: int = 400) -> Path:
    """A first-order plant's log (y[k+1] = 0.9 y[k] + 0.1 u[k], u a seeded +-1 sequence), 10 ms samples."""
    rng = np.random.default_rng(7)
    u = np.sign(rng.standard_normal(rows))
    y = np.zeros(rows)
    for k in range(rows - 1):
        y[k + 1] = 0.9 * y[k] + 0.1 * u[k]
    path.write_text("time_s,u_V,y_V\n" + "".join(f"{0.01 * k:.2f},{u[k]:g},{y[k]:.9g}\n" for k in range(rows)))
    return path


# ------------------------------------------------------------------ a file no run wrote is never replaced
def _input_in_the_folder(tmp_path: Path, case: str) -> tuple[list[object], Path]:
    """The command line of a run whose input lies in its -o folder under one of the run's output names."""
    out = tmp_path / "out"
    out.mkdir()
    if case == "identify log":
        return ["identify", _log(out / "fit.csv"), "-m", "subspace", "-o", out, "--no-plots"], out / "fit.csv"
    study = _study(tmp_path / "s", SWEEP)
    if case == "sweep cases":
        (out / "sweep.csv").write_text("pump.depth\n18 mm\n")
        return ["sweep", study, "--cases", out / "sweep.csv", "-o", out, "--executor", "serial"], out / "sweep.csv"
    if case == "check motors":
        (out / "drive.csv").write_text("name,rated_speed_rpm,rated_torque_Nm\nm1,3000,20\n")
        return ["check", study, "--motors", out / "drive.csv", "-o", out, "--no-plots"], out / "drive.csv"
    (out / "design_best.toml").write_text(PUMP)  # a study copied there, then designed from
    return ["design", out / "design_best.toml", "-o", out, "--no-plots"], out / "design_best.toml"


@pytest.mark.parametrize("case", ["identify log", "sweep cases", "check motors", "design study"])
def test_an_input_under_an_output_name_is_refused_before_the_run_and_kept(tmp_path: Path, case: str) -> None:
    args, path = _input_in_the_folder(tmp_path, case)
    before = path.read_bytes()
    _one_line(_cli(*args), str(path), "no vdesign run wrote", "another -o")
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]  # no lock, no staging, no manifest left


def test_a_file_a_run_listed_is_still_replaced_by_the_next_run(tmp_path: Path) -> None:
    study, out = _study(tmp_path / "s"), tmp_path / "out"
    for _ in range(2):
        result = _cli("check", study, "-o", out, "--no-plots")
        assert result.exit_code in (0, 1) and "error: cannot write" not in result.output, result.output
    assert "check.csv" in read_manifest(out)["runs"]["check"]["files"]


def test_a_journal_outlives_its_unlisted_run_and_resumes(tmp_path: Path) -> None:
    """A sweep killed before its commit leaves only its journal, which no manifest lists: --resume takes it."""
    study, out = _study(tmp_path / "s", SWEEP), tmp_path / "out"
    assert _cli("sweep", study, "-o", out, "--executor", "serial").exit_code == 0
    for name in ("sweep.csv", MANIFEST):
        (out / name).unlink()
    assert "sweep_journal.jsonl" in LIVE_FILES and (out / "sweep_journal.jsonl").is_file()
    result = _cli("sweep", study, "-o", out, "--executor", "serial", "--resume")
    assert result.exit_code == 0, result.output
    assert read_manifest(out)["runs"]["sweep"]["resumed"] == 2  # both grid points from the journal


def test_every_live_file_is_a_registered_output() -> None:
    assert LIVE_FILES <= frozenset().union(*OUTPUT_FILES.values())


# ------------------------------------------------------------------------------- API: a Study or one error
@pytest.mark.parametrize("function", ["pump_report", "simulate", "design", "check", "efficiency", "drive", "sweep"])
@pytest.mark.parametrize("given", [None, "studies/prototype_design.toml", {"pump": {}}, 3])
def test_api_commands_take_a_study_or_say_what_to_pass(function: str, given: object) -> None:
    with pytest.raises(StudyError, match=rf"^vd\.{function}: expected a Study .*got {type(given).__name__}$"):
        getattr(vd, function)(given)


def test_api_identify_refuses_a_study_of_another_type(tmp_path: Path) -> None:
    with pytest.raises(StudyError, match="^vd.identify: expected a Study"):
        vd.identify(_log(tmp_path / "log.csv"), method="subspace", study=3)  # type: ignore[arg-type]


# --------------------------------------------------------------------- flags a command does not read
@pytest.mark.parametrize(
    ("flags", "expected"),
    [
        (["-m", "subspace", "--study", "STUDY"], "--study is read by --method pem only"),
        (["-m", "pem", "--study", "STUDY", "--order", "2"], "--order is read by --method subspace only"),
        (["-m", "pem", "--study", "STUDY", "--integrating"], "--integrating is read by --method subspace only"),
    ],
)
def test_identify_refuses_a_flag_its_method_does_not_read(tmp_path: Path, flags: list[str], expected: str) -> None:
    study = _study(tmp_path / "s")
    args = [study if f == "STUDY" else f for f in flags]
    _one_line(_cli("identify", _log(tmp_path / "log.csv"), *args, "-o", tmp_path / "o"), expected)
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------------- output folder edges
@pytest.mark.parametrize("below", ["", "sub/dir"])
def test_an_output_folder_under_a_broken_link_is_named_as_one(tmp_path: Path, below: str) -> None:
    link = tmp_path / "out"
    link.symlink_to(tmp_path / "gone")
    out = link / below if below else link
    _one_line(_cli("check", _study(tmp_path / "s"), "-o", out, "--no-plots"), f"{link} is a link to", "does not exist")
    assert not (tmp_path / "gone").exists()


def test_a_check_table_whose_flags_are_not_read_gets_no_verdict(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "check.csv").write_text("constraint,value,limit,unit,sense,margin_pct,ok\nhub,8,7,mm,>=,14.3,T\n")
    entry = {"command": "check", "files": ["check.csv"], "study": {"name": "s", "source": "s.toml", "sha256": "0"}}
    (out / MANIFEST).write_text(json.dumps({"format": 2, "runs": {"check": entry}}))
    result = _cli("report", out)
    assert result.exit_code == 0, result.output
    page = (out / "report.html").read_text()
    assert "NOT READ: 1 of 1 ok flags" in page and "FAIL:" not in page and "PASS:" not in page


def test_robust_says_what_its_plan_knows_before_the_samples_run(tmp_path: Path) -> None:
    extra = '\n[uncertainty]\nseed = 2\n[uncertainty.inputs]\n"load.mass" = { tol = "±2 kg" }\n'
    result = _cli("robust", _study(tmp_path / "s", extra), "-n", "3", "-o", tmp_path / "o", "--no-plots",
                  "--executor", "serial")  # fmt: skip
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    plan = next(i for i, line in enumerate(lines) if line.startswith("note: sensitivity: 3 samples:"))
    first_point = next(i for i, line in enumerate(lines) if line.startswith("points "))
    assert plan < first_point and sum(line.startswith("note: sensitivity: 3 samples:") for line in lines) == 1


@pytest.mark.parametrize("header", ["t,u_V,y_V", "time,u_V,y_V", "time_s,time_ms,y_V"])
def test_a_log_without_one_time_column_is_named(tmp_path: Path, header: str) -> None:
    path = tmp_path / "rig log.csv"
    path.write_text(header + "\n" + "".join(f"{k},{k % 2},{k % 3}\n" for k in range(200)))
    _one_line(_cli("identify", path, "-m", "subspace", "-o", tmp_path / "o"), f"{path}: the log needs one time column")


def test_a_library_warning_is_one_line_without_its_source(tmp_path: Path) -> None:
    """A name in a script the plot font lacks: matplotlib warns per glyph; each is one line, no source line."""
    study = tmp_path / "s.toml"
    study.write_text(PUMP.replace('name = "edge_pump"', 'name = "泵 7"'), encoding="utf-8")
    result = _cli("pump", study, "-o", tmp_path / "o")
    assert result.exit_code == 0, result.output
    warned = [line for line in result.output.splitlines() if "Glyph" in line]
    assert warned and all(line.startswith("warning: UserWarning: Glyph ") for line in warned), result.output
    assert "savefig" not in result.output  # the source line Python's format adds


@pytest.mark.parametrize("kind", ["own page", "link"])
def test_report_keeps_a_report_html_it_did_not_write(tmp_path: Path, kind: str) -> None:
    study, out = _study(tmp_path / "s"), tmp_path / "out"
    assert _cli("check", study, "-o", out, "--no-plots").exit_code in (0, 1)
    mine = tmp_path / "notes.html"
    mine.write_text("<html><title>my notes</title></html>")
    page = out / "report.html"
    if kind == "link":
        page.symlink_to(mine)
    else:
        page.write_bytes(mine.read_bytes())
    _one_line(_cli("report", out), f"cannot write {page}", "vdesign did not write")
    assert page.read_bytes() == mine.read_bytes() and page.is_symlink() == (kind == "link")
    page.unlink()
    for _ in range(2):  # its own page it replaces
        assert _cli("report", out).exit_code == 0
    assert b"<title>vdesign report: " in page.read_bytes()


def test_a_sweep_that_names_no_point_is_refused_unless_cases_come(tmp_path: Path) -> None:
    study = _study(tmp_path / "s", '\n[sweep]\nevaluate = "pump"\n')
    _one_line(_cli("sweep", study, "-o", tmp_path / "o", "--executor", "serial"), "nothing to sweep")
    with pytest.raises(StudyError, match="nothing to sweep"):
        vd.sweep(vd.load_study(study))
    cases = tmp_path / "cases.csv"
    cases.write_text("pump.depth\n18 mm\n")
    result = _cli("sweep", study, "--cases", cases, "-o", tmp_path / "o", "--executor", "serial")
    assert result.exit_code == 0, result.output
    assert read_manifest(tmp_path / "o")["runs"]["sweep"]["points"] == 1  # the one row of the cases file
