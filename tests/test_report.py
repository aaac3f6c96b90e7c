"""``vdesign report``: the design sheet first, only listed regular files, both manifest formats, a real browser."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from vdesign.cli import app

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
PNG = b"\x89PNG\r\n\x1a\n"

# a 25 mm oil actuator of my own (not the thesis rig), two vane counts so the design is quick
STUDY = """name = "slide25"
[fluid]
preset = "iso-vg-32"
effective_bulk_modulus = "300 MPa"
[pump]
speed = "1500 rpm"
[cylinder]
bore = "25 mm"
stroke = "60 mm"
precharge = "6 bar"
[load]
mass = "4 kg"
viscous = "250 N*s/m"
[stator]
model = "second-order"
bandwidth = "8 Hz"
[controller]
type = "smc"
lambda = "20 rad/s"
gain = "2e7 mm/s^3"
[requirements]
amplitude = "3 mm"
frequency = "3 Hz"
max_pressure = "20 bar"
bandwidth = "5 Hz"
stator_bandwidth = "8 Hz"
stator_force_limit = "200 N"
stator_moving_mass = "60 g"
shaft_radius = "6 mm"
[design]
vane_counts = [6, 7]
"""


def _run(*args: object) -> str:
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output
    return result.output


@pytest.fixture(scope="module")
def design_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("report")
    study = tmp / "slide25.toml"
    study.write_text(STUDY)
    out = tmp / "out"
    _run("design", study, "-o", out)
    _run("report", out)
    return out


def _manifest(folder: Path, runs: dict[str, list[str]], fmt: int = 2) -> None:
    entries = {
        command: {"command": command, "argv": ["vdesign", command], "created_utc": f"2026-01-0{i + 1}T00:00:00Z",
                  "files": files, "study": {"name": "mine", "source": "mine.toml", "sha256": "ab" * 32}}
        for i, (command, files) in enumerate(runs.items())
    }  # fmt: skip
    data = {"format": 2, "runs": entries} if fmt == 2 else next(iter(entries.values()))
    (folder / "manifest.json").write_text(json.dumps(data))


def test_the_design_sheet_comes_first(design_folder: Path) -> None:
    page = (design_folder / "report.html").read_text()
    card = page.index('id="card-design"')
    assert card < page.index("<img") and card < page.index("<h2>design.csv")
    sheet = page[card : page.index("</section>", card)]
    for item in ("R stator bore radius", "r rotor radius", "W vane thickness", "L depth", "N vanes", "travel",
                 "displacement", "max flow", "pressure limit", "torque peak / rms", "power peak / rms",
                 "stator force", "envelope", "mass", "Binding constraints"):  # fmt: skip
        assert item in sheet, item
    assert re.search(r'class="verdict (pass|fail)"', sheet)
    assert "25 mm" in sheet  # the study's own bore


def test_long_tables_are_summarised_and_linked(tmp_path: Path) -> None:
    rows = "\n".join(f"{i * 0.001:.3f},{i * 0.01:.3f}" for i in range(500))
    (tmp_path / "trajectory.csv").write_text("time_s,position_mm\n" + rows + "\n")
    (tmp_path / "summary.csv").write_text("rms_error_mm,status\n0.1,ok\n")
    _manifest(tmp_path, {"simulate": ["trajectory.csv", "summary.csv"]})
    _run("report", tmp_path)
    page = (tmp_path / "report.html").read_text()
    assert "500 rows" in page and '<a href="trajectory.csv">' in page
    assert page.count("<tr") < 40  # 500 rows summarised by column, not dumped
    assert "0.499" in page  # the summary's max of time_s, from the rows written above


def test_every_command_of_the_folder_is_named(tmp_path: Path) -> None:
    (tmp_path / "pump_summary.csv").write_text("mass_kg\n1.2\n")
    (tmp_path / "check.csv").write_text("constraint,value,limit,unit,sense,margin_pct,ok\nhub,8,7,mm,>=,14.3,True\n")
    (tmp_path / "pump.dxf").write_text("0\nEOF\n")
    _manifest(tmp_path, {"pump": ["pump_summary.csv"], "check": ["check.csv"], "export": ["pump.dxf"]})
    _run("report", tmp_path)
    page = (tmp_path / "report.html").read_text()
    assert "<b>pump</b>" in page and "<b>check</b>" in page and 'id="card-check"' in page
    assert "<b>export</b>" in page and '<a href="pump.dxf">' in page  # a drawing is linked, not shown
    # the older single-run manifest is read too
    _manifest(tmp_path, {"pump": ["pump_summary.csv"]}, fmt=1)
    _run("report", tmp_path)
    page = (tmp_path / "report.html").read_text()
    assert "<b>pump</b>" in page and "check.csv" not in page  # only what the manifest lists


@pytest.mark.parametrize(
    ("margin", "shown"),
    [(6e-05, "margin 0.0 %"), (-230.04, "margin -230.0 %"), (91.54, "margin 91.5 %"), (float("nan"), "margin –")],
)
def test_the_check_card_shows_the_motor_checks(tmp_path: Path, margin: float, shown: str) -> None:
    # margins to one decimal of a percent (a binding constraint's 6e-05 % is 0.0 %), the motor checks in the
    # drive block with their verdicts, as check.csv states them
    (tmp_path / "check.csv").write_text(
        "constraint,value,limit,unit,sense,margin_pct,ok\n"
        f"hub,6,6,mm,>=,{margin},True\nmotor_thermal,0.108,1.27,N m,<=,91.5,True\n"
        "motor_peak,5.0,4.46,N m,<=,-12.1,False\nmotor_speed,1450,3000,rpm,<=,51.7,True\n"
    )
    _manifest(tmp_path, {"check": ["check.csv"]})
    _run("report", tmp_path)
    page = (tmp_path / "report.html").read_text()
    card = page[page.index('id="card-check"') : page.index("</section>", page.index('id="card-check"'))]
    assert shown in card and "FAIL: 1 of 4" in card
    assert "thermal (rms)" in card and "0.108 of 1.27 N m (ok, margin 91.5 %)" in card
    assert "5 of 4.46 N m (FAILS, margin -12.1 %)" in card and "1450 of 3000 rpm (ok" in card


@pytest.mark.parametrize("kind", ["symlink", "fifo", "folder", "fake_png", "dotdot", "absolute", "unlisted"])
def test_only_listed_regular_files_are_read(tmp_path: Path, kind: str) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.csv").write_text("rms_error_mm\n0.1\n")
    (tmp_path / "secret.csv").write_text("secret_token\n42\n")
    listed = {"symlink": "plot.png", "fifo": "x.csv", "folder": "d.csv", "fake_png": "fake.png",
              "dotdot": "../secret.csv", "absolute": str(tmp_path / "secret.csv"),
              "unlisted": "summary.csv"}[kind]  # fmt: skip
    if kind == "symlink":
        (out / "plot.png").symlink_to("/etc/passwd")
        (out / "link.csv").symlink_to(tmp_path / "secret.csv")
    elif kind == "fifo":
        os.mkfifo(out / "x.csv")
    elif kind == "folder":
        (out / "d.csv").mkdir()
    elif kind == "fake_png":
        (out / "fake.png").write_bytes(b"root:x:0:0\n")
    elif kind == "unlisted":
        (out / "other.csv").write_text("secret_token\n1\n")
    names = ["summary.csv", listed] + (["link.csv"] if kind == "symlink" else [])
    _manifest(out, {"simulate": names})
    # in a child process with a deadline: a FIFO opened for reading would block it forever
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "vdesign", "report", str(out)], capture_output=True, text=True,
                          timeout=60, env=dict(os.environ, PYTHONPATH=str(ROOT)))  # fmt: skip
    assert time.monotonic() - start < 60
    if kind in ("dotdot", "absolute"):  # a manifest naming a file outside its folder is not ours: refused
        assert proc.returncode == 2 and "not a file in the folder" in proc.stderr, proc.stderr
        assert not (out / "report.html").exists()
        return
    assert proc.returncode == 0, proc.stderr
    page = (out / "report.html").read_text()
    assert "root:x:0" not in page and "secret_token" not in page and "rms_error_mm" in page
    if kind in ("symlink", "fifo", "folder", "fake_png"):
        assert "Skipped" in page
    expected = {"symlink": "a symbolic link", "fifo": "a FIFO", "folder": "a folder", "fake_png": "not a PNG"}
    if kind in expected:
        assert expected[kind] in page


def test_a_bad_manifest_is_one_line_exit_2(tmp_path: Path) -> None:
    (tmp_path / "summary.csv").write_text("a_mm\n1\n")
    for text in ("[1, 2]", "{not json", '{"runs": []}', '{"format": 2, "runs": []}',
                 '{"format": 2, "runs": {"pump": {"files": "x"}}}'):  # fmt: skip
        (tmp_path / "manifest.json").write_text(text)
        result = CliRunner().invoke(app, ["report", str(tmp_path)])
        assert result.exit_code == 2 and "not a vdesign manifest" in result.output, result.output
        assert "Traceback" not in result.output
    (tmp_path / "manifest.json").unlink()
    os.mkfifo(tmp_path / "manifest.json")
    result = CliRunner().invoke(app, ["report", str(tmp_path)])
    assert result.exit_code == 2 and "not a regular file" in result.output


# ------------------------------------------------------------------------------------------- the browser
def _chromium(tmp: Path, page: Path, *args: str) -> subprocess.CompletedProcess[str]:
    profile = tmp / f"profile-{len(list(tmp.iterdir()))}"
    profile.mkdir()
    return subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         f"--user-data-dir={profile}", "--window-size=1280,900", "--enable-logging=stderr", "--v=0", *args,
         page.as_uri()],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip


def _console(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if ":CONSOLE" in line]


# the card's box in the page's own viewport, written into the DOM where --dump-dom shows it
PROBE = """<script>addEventListener("load", () => { const c = document.querySelector(".card");
const r = c.getBoundingClientRect(); document.body.dataset.card = [r.top, r.bottom, r.left, r.right,
innerHeight, innerWidth].join(","); });</script>"""


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Chromium is not installed (.ci/run installs it)")
def test_the_page_in_a_real_browser(design_folder: Path, tmp_path: Path) -> None:
    page = design_folder / "report.html"
    shot = tmp_path / "shot.png"
    result = _chromium(tmp_path, page, f"--screenshot={shot}")
    assert result.returncode == 0, result.stderr[-2000:]
    assert shot.read_bytes().startswith(PNG) and shot.stat().st_size > 10_000
    assert _console(result.stderr) == []  # no console message at all: no error, no warning
    probe = tmp_path / "probe.html"
    probe.write_text(page.read_text().replace("</body>", PROBE + "</body>"))
    dom = _chromium(tmp_path, probe, "--virtual-time-budget=3000", "--dump-dom")
    match = re.search(r'data-card="([^"]+)"', dom.stdout)
    assert match, dom.stderr[-2000:]
    top, bottom, left, right, height, width = map(float, match.group(1).split(","))
    assert 0 <= top and bottom <= height and 0 <= left and right <= width  # the whole card above the fold
    # the console check can fail: the same browser reports a page that logs an error
    bad = tmp_path / "bad.html"
    bad.write_text("<html><body><script>console.error('boom'); missing();</script></body></html>")
    assert any("boom" in line for line in _console(_chromium(tmp_path, bad, "--dump-dom").stderr))
    shutil.copy(shot, design_folder / "browser_screenshot.png")  # for a look by hand (not listed: not reported)


# both cards' boxes, as PROBE does for the first
PROBE_ALL = """<script>addEventListener("load", () => { document.body.dataset.cards = [...document.querySelectorAll(
".card")].map(c => { const r = c.getBoundingClientRect(); return [c.id, r.top, r.bottom].join(":"); }).join(",")
+ "|" + innerHeight; });</script>"""


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Chromium is not installed (.ci/run installs it)")
def test_a_new_users_design_and_check_read_as_one_sheet(tmp_path: Path) -> None:
    # the whole workflow on a study of a new user (oil feed axis, not the thesis rig): design, then check
    # the chosen pump into the same folder, report; both cards above the fold, no console message
    out = tmp_path / "out"
    _run("design", ROOT / "tests" / "data" / "feed_axis.toml", "-o", out)
    result = CliRunner().invoke(app, ["check", str(out / "design_best.toml"), "-o", str(out)])
    assert result.exit_code == 0, result.output
    _run("report", out)
    page = out / "report.html"
    text = page.read_text()
    assert 'id="card-design"' in text and 'id="card-check"' in text and "32 mm" in text  # the study's own bore
    assert "thermal (rms)" in text and "peak at p<sub>max</sub>" in text  # the bundled catalogue checks the peak
    shot = tmp_path / "shot.png"
    taken = _chromium(tmp_path, page, f"--screenshot={shot}")
    assert taken.returncode == 0 and shot.read_bytes().startswith(PNG) and _console(taken.stderr) == []
    probe = tmp_path / "probe.html"
    probe.write_text(text.replace("</body>", PROBE_ALL + "</body>"))
    dom = _chromium(tmp_path, probe, "--virtual-time-budget=3000", "--dump-dom")
    match = re.search(r'data-cards="([^"]+)"', dom.stdout)
    assert match, dom.stderr[-2000:]
    boxes, height = match.group(1).split("|")
    cards = {c.split(":")[0]: tuple(map(float, c.split(":")[1:])) for c in boxes.split(",")}
    assert set(cards) == {"card-design", "card-check"}
    assert all(0 <= top and bottom <= float(height) for top, bottom in cards.values())
