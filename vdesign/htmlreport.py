"""``vdesign report OUTDIR``: one HTML page per output folder, opening with a design sheet.

The page comes from ``templates/report.html`` (a :class:`string.Template`). It opens with a one-screen card per
design (``vdesign design``: geometry, displacement, flow, pressures, shaft torque and power over the duty, stator
force, envelope, mass, verification with its reasons, binding constraints with their sensitivities) and per
checked pump (``vdesign check``), then every command that wrote into the folder, the plots, and the tables: short
ones in full in a scrolling box, long ones (more than :data:`FULL_ROWS` rows) as a per-column summary with a link
to the CSV. Plots are embedded as base64 PNG, so the page is one file that can be mailed or archived.

Only files a run's ``manifest.json`` lists are read, and only regular files inside the folder: a symbolic link,
a FIFO, a device or a folder under a listed name is skipped with a note (never followed, never waited on), and a
``.png`` must carry the PNG signature. The manifest may be the per-command format 2
(``{"format": 2, "runs": {"<command>": {"command", "argv", "created_utc", "files", "study", ...}}}``) or the
older single-run mapping (``{"command", "files", "study", ...}``).
"""

from __future__ import annotations

import base64
import html
import io
import math
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path
from string import Template
from typing import Any

from vdesign.errors import VdesignError
from vdesign.io import OutputError, atomic_write_text
from vdesign.io import read_manifest as read_manifest_entries

__all__ = ["render_report", "ReportError", "read_manifest", "read_listed", "FULL_ROWS"]

FULL_ROWS = 60  # a table with more rows is summarised (per column) and linked, not dumped
MAX_BYTES = 64 * 1024 * 1024  # a listed file larger than this is linked, not read
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
# tables in the order an engineer reads a run; anything else follows alphabetically
ORDER = (
    "design.csv",
    "robust_design.csv",
    "verify.csv",
    "sensitivity.csv",
    "check.csv",
    "drive.csv",
    "design_drive.csv",
    "design_pump.csv",
    "pump_summary.csv",
    "summary.csv",
    "efficiency.csv",
    "pareto.csv",
    "sweep.csv",
    "fit.csv",
    "pump_curve.csv",
    "trajectory.csv",
)


class ReportError(VdesignError):
    """The folder holds nothing to report, or its manifest cannot be read."""


@dataclass
class Run:
    """One command's manifest entry."""

    command: str
    created: str
    files: list[str]
    study: dict[str, Any]
    argv: list[str] = field(default_factory=list)
    versions: dict[str, Any] = field(default_factory=dict)


def read_manifest(folder: Path) -> list[Run]:
    """The runs of ``folder/manifest.json`` (format 2 or the older single run), oldest first.

    Validated by :func:`vdesign.io.read_manifest` (the writer's own reader): a manifest that is not ours is one
    :class:`ReportError` naming it.
    """
    try:
        runs = read_manifest_entries(folder)["runs"]
    except OutputError as exc:
        raise ReportError(str(exc)) from None
    out = []
    for key, entry in runs.items():
        study = entry.get("study") or {}
        argv = entry.get("argv") if isinstance(entry.get("argv"), list) else []
        versions = entry.get("packages") or {}
        command = str(entry.get("command") or "").strip() or key  # the entry's own name, else its key (not blank)
        out.append(Run(command, str(entry.get("created_utc", "")), list(entry.get("files", [])),
                       study, [str(a) for a in argv], versions))  # fmt: skip
    return sorted(out, key=lambda r: r.created)


def _safe_name(name: str) -> bool:
    return bool(name) and name == Path(name).name and name not in (".", "..") and "\\" not in name and "\0" not in name


def _read_regular(path: Path, folder: Path, limit: int = MAX_BYTES) -> bytes | None:
    """The bytes of ``path`` when it is a regular file inside ``folder`` (no link followed, no FIFO opened).

    Returns None when there is nothing there; raises :class:`OSError` subclasses only for what ``lstat`` says
    is a regular file that then cannot be read.
    """
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        return None
    if not stat.S_ISREG(info.st_mode):
        raise _NotRegular(_kind(info.st_mode))
    if path.parent.resolve() != folder.resolve():
        raise _NotRegular("outside the folder")
    if info.st_size > limit:
        raise _NotRegular(f"larger than {limit // (1024 * 1024)} MB")
    # O_NOFOLLOW: a link swapped in after the lstat is refused; O_NONBLOCK: a FIFO swapped in does not block
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOFOLLOW", 0))
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise _NotRegular("not a regular file")
        with os.fdopen(fd, "rb", closefd=False) as handle:
            return handle.read(limit + 1)
    finally:
        os.close(fd)


class _NotRegular(Exception):
    """A listed name that is not a regular file (a link, FIFO, device, folder), or outside the folder."""


def _regular(path: Path) -> bool:
    """A regular file itself (a link to one is not)."""
    try:
        return stat.S_ISREG(os.lstat(path).st_mode)
    except OSError:
        return False


def _kind(mode: int) -> str:
    kinds = ((stat.S_ISLNK, "a symbolic link"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISDIR, "a folder"),
             (stat.S_ISCHR, "a device"), (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket"))  # fmt: skip
    for test, name in kinds:
        if test(mode):
            return name
    return "not a regular file"


def read_listed(folder: Path, runs: list[Run]) -> tuple[dict[str, bytes], list[str]]:
    """The listed files' bytes by name, and a note for each listed name that was skipped (and why)."""
    files: dict[str, bytes] = {}
    notes: list[str] = []
    names = sorted({name for run in runs for name in run.files})
    for name in names:
        if not _safe_name(name):
            notes.append(f"{name!r}: not a plain file name in the folder, skipped")
            continue
        path = folder / name
        try:
            data = _read_regular(path, folder)
        except _NotRegular as exc:
            notes.append(f"{name}: {exc}, skipped")
            continue
        except OSError as exc:
            notes.append(f"{name}: cannot be read ({exc.strerror or exc}), skipped")
            continue
        if data is None:
            notes.append(f"{name}: listed in the manifest but missing")
            continue
        if name.endswith(".png") and not data.startswith(PNG_SIGNATURE):
            notes.append(f"{name}: not a PNG image (signature), skipped")
            continue
        files[name] = data
    return files, notes


# ------------------------------------------------------------------------------------------------ tables
class _Files(dict[str, bytes]):
    """The listed files by name, with the notes of the tables the cards could not read as they expect."""

    def __init__(self, files: dict[str, bytes]) -> None:
        super().__init__(files)
        self.notes: list[str] = []

    def say(self, note: str) -> None:
        if note not in self.notes:
            self.notes.append(note)


def _frame(data: bytes) -> Any:
    import pandas as pd

    return pd.read_csv(io.BytesIO(data), index_col=False)


def _table(files: dict[str, bytes], name: str, need: tuple[str, ...] = ()) -> Any:
    """The table ``name`` when it is listed, reads and has the columns ``need``; else None, and the page says why
    (a table of another schema, written by another version or by hand, is reported, never a crash)."""
    if name not in files:
        return None
    try:
        frame = _frame(files[name])
    except Exception as exc:  # noqa: BLE001 - any parse failure: the table is shown as unreadable below
        _say(files, f"{name}: not read as a table ({type(exc).__name__}): left out of the sheets")
        return None
    missing = [c for c in need if c not in frame.columns]
    if missing:
        _say(files, f"{name}: no column {', '.join(missing)} (a table of another schema): left out of the sheets")
        return None
    return frame


def _say(files: dict[str, bytes], note: str) -> None:
    if isinstance(files, _Files):
        files.say(note)


def _fmt(value: Any, digits: int = 4) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if not math.isfinite(value):
            return "–"
        return f"{value:.{digits}g}"
    return html.escape(str(value))


def _number(value: Any) -> float:
    """``value`` as a float, NaN for text that is no number (a column of another schema)."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _pct(value: Any) -> str:
    """A margin in percent to one decimal (a binding constraint's 6e-05 % reads 0.0 %)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        return html.escape(str(value))
    return f"{number:.1f} %" if math.isfinite(number) else "–"


def _table_html(name: str, data: bytes) -> str:
    import pandas as pd

    try:
        frame = _frame(data)
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        return f'<p class="note">{html.escape(name)} could not be read: {html.escape(str(exc))}</p>'
    link = f'<a href="{html.escape(name)}">{html.escape(name)}</a>'
    if len(frame) > FULL_ROWS:
        numeric = frame.select_dtypes("number")
        summary = pd.DataFrame({"min": numeric.min(), "mean": numeric.mean(), "max": numeric.max()})
        summary.index.name = "column"
        body = summary.reset_index().to_html(index=False, float_format=lambda v: f"{v:.5g}", border=0, escape=True)
        others = [c for c in frame.columns if c not in numeric.columns]
        extra = f"; text columns: {html.escape(', '.join(map(str, others)))}" if others else ""
        note = f'<p class="note">{len(frame)} rows × {len(frame.columns)} columns, summarised per column{extra}; '
        return f'{note}the full table is {link}</p>\n<div class="scroll">{body}</div>'
    body = frame.to_html(index=False, float_format=lambda v: f"{v:.5g}", na_rep="", border=0, escape=True)
    return (f'<p class="note">{len(frame)} rows × {len(frame.columns)} columns ({link})</p>\n'
            f'<div class="scroll">{body}</div>')  # fmt: skip


# ------------------------------------------------------------------------------------------------- cards
def _row(files: dict[str, bytes], name: str, where: Any = None) -> dict[str, Any] | None:
    """The first row of ``name`` (of the rows ``where`` selects), or None; a column ``where`` reads and the table
    lacks is said on the page (:func:`_table`)."""
    frame = _table(files, name)
    if frame is None:
        return None
    if where is not None:
        try:
            frame = frame[where(frame)]
        except KeyError as exc:
            _say(files, f"{name}: no column {exc} (a table of another schema): left out of the sheets")
            return None
    return None if frame.empty else dict(frame.iloc[0])


def _get(row: dict[str, Any] | None, key: str) -> Any:
    return row.get(key, math.nan) if row else math.nan


def _dl(items: list[tuple[str, str]]) -> str:
    return "<dl>" + "".join(f"<dt>{k}</dt><dd>{v}</dd>" for k, v in items) + "</dl>"


def _q(value: Any, unit: str, digits: int = 4) -> str:
    text = _fmt(value, digits)
    return text if text == "–" else f"{text} {html.escape(unit)}"


def _verification(verify: dict[str, Any] | None) -> tuple[str, str]:
    """(css class, text) of the closed-loop verification: pass, or each failed item with its numbers."""
    if verify is None:
        return "unknown", "not run (no verify.csv)"
    if bool(verify.get("pass")):
        return "pass", "PASS: tracking, pressure, travel and the run's failure criteria within their limits"
    reasons = []
    if not bool(verify.get("simulation_ok", True)):
        reasons.append(f"simulation {html.escape(str(verify.get('status', '')))}: "
                       f"{html.escape(str(verify.get('message', '')))}")  # fmt: skip
    if not bool(verify.get("tracking_ok", True)):
        reasons.append(f"rms tracking error {_fmt(verify.get('rms_error_pct'))} % &gt; "
                       f"{_fmt(verify.get('tracking_limit_pct'))} %")  # fmt: skip
    if not bool(verify.get("pressure_ok", True)):
        reasons.append(f"peak load pressure {_fmt(verify.get('peak_load_pressure_bar'))} bar &gt; "
                       f"{_fmt(verify.get('max_pressure_bar'))} bar")  # fmt: skip
    if not bool(verify.get("offset_ok", True)):
        reasons.append(f"stator travel used {_fmt(verify.get('offset_used_pct'))} % &gt; 100 %")
    criteria = {"overpressure": "peak chamber pressure", "cavitation": "low side below vapour pressure + margin",
                "chatter": "command chatters", "saturation": "stator at its travel beyond the duty"}  # fmt: skip
    failed = [text for name, text in criteria.items() if not _true(verify.get(f"{name}_ok", True))]
    if failed:
        reason = str(verify.get("reason", "") or "")
        reasons.append(html.escape(reason if reason and reason != "nan" else ", ".join(failed)))
    return "fail", "FAIL: " + ("; ".join(reasons) or "see verify.csv")


def _failed_cases(files: dict[str, bytes]) -> list[str]:
    """``case: reason`` of each operating case verify.csv failed (none when it has no ``case`` column)."""
    frame = _table(files, "verify.csv")
    if frame is None or "case" not in frame.columns:
        return []
    rows = frame[~frame["pass"].map(_true)]
    return [f"{r['case']}: {r.get('reason', '')}" for _, r in rows.iterrows() if str(r["case"]) != "duty"]


def _true(value: Any) -> bool:
    """A CSV flag read back: ``True``/``true``/``1`` (pandas may give a bool, a string or a number)."""
    return str(value).strip().lower() in ("true", "1", "1.0")


def motor_failed(drive: dict[str, Any] | None) -> str:
    """Why the drive's motor check failed (no catalogue motor carries the pump), or empty when it passed or the
    run has no drive table. Read from ``design_drive.csv``/``drive.csv``: a ``motor_ok`` column when the drive
    gives one, else an empty ``motor`` (none fits) with its ``motor_message``."""
    if drive is None:
        return ""
    if "motor_ok" in drive and not _true(drive.get("motor_ok")):
        message = str(drive.get("motor_message", "") or "")
        return message if message and message != "nan" else "the motor check failed"
    name = str(drive.get("motor", "") or "")
    if not name or name == "nan":
        message = str(drive.get("motor_message", "") or "")
        return message if message and message != "nan" else "no catalogue motor fits"
    return ""


def _sensitivities(files: dict[str, bytes], binding: list[str]) -> str:
    if "sensitivity.csv" not in files or not binding:
        return ", ".join(html.escape(b) for b in binding) or "none"
    frame = _table(files, "sensitivity.csv", ("name", "value", "unit"))
    if frame is None:
        return ", ".join(html.escape(b) for b in binding)
    items = []
    for name in binding:
        match = frame[frame["name"].astype(str).isin([f"constraint {name}", name, f"bound {name}"])]
        if match.empty and (">=" in name or "<=" in name):
            var = name.split(">=")[0].split("<=")[0]
            side = "lower" if ">=" in name else "upper"
            match = frame[frame["name"].astype(str) == f"bound {var} {side}"]
        if match.empty:
            items.append(f"<li>{html.escape(name)}</li>")
        else:
            s = match.iloc[0]
            items.append(f"<li>{html.escape(name)}: {_fmt(s['value'])} {html.escape(str(s['unit']))}</li>")
    return "<ul>" + "".join(items) + "</ul>"


def _motor(drive: dict[str, Any] | None) -> str:
    """The chosen motor, or why none fits (marked as a failure), and whether its peak torque was checked."""
    if drive is None:
        return "–"
    failed = motor_failed(drive)
    if failed:
        return f'<span class="verdict fail">FAIL: {html.escape(failed)}</span>'
    name = str(drive.get("motor", ""))
    checked = str(drive.get("motor_peak_checked", "")).lower() == "true"
    return html.escape(name) + ("" if checked else " (no peak torque in the catalogue: peak not checked)")


def _robust(files: dict[str, bytes]) -> str:
    """The nominal and the robust design side by side (``robust_design.csv``), or nothing without one."""
    nominal = _row(files, "robust_design.csv", lambda f: f["design"] == "nominal")
    robust = _row(files, "robust_design.csv", lambda f: f["design"] == "robust")
    if nominal is None or robust is None:
        return ""

    def worst(row: dict[str, Any]) -> Any:
        values = [_number(v) for k, v in row.items() if str(k).startswith("corner_margin_")]
        values = [v for v in values if v == v]
        return min(values) if values else math.nan

    def share(row: dict[str, Any]) -> str:
        return (f"{_fmt(row.get('yield_pct'))} % ({_fmt(row.get('yield_low_pct'))} – "
                f"{_fmt(row.get('yield_high_pct'))} %)")  # fmt: skip

    items = [
        ("method", html.escape(str(robust.get("method", "")))),
        ("mass nominal / robust", f"{_fmt(nominal.get('mass_kg'))} / {_q(robust.get('mass_kg'), 'kg')}"),
        ("vanes nominal / robust", f"{_fmt(nominal.get('vane_count'))} / {_fmt(robust.get('vane_count'))}"),
        (f"yield nominal, 95 % CI ({_fmt(robust.get('check_samples'))} samples)", share(nominal)),
        ("yield robust, 95 % CI", share(robust)),
        ("target yield", _q(robust.get("target_yield_pct"), "%")),
        ("least margin at a worst corner, nominal / robust",
         f"{_fmt(worst(nominal))} / {_q(worst(robust), '%')}"),
    ]  # fmt: skip
    return f"<div><h3>Robust against nominal</h3>{_dl(items)}</div>"


def _design_card(files: dict[str, bytes], run: Run) -> str:
    best = _row(files, "design.csv", lambda f: f["best"].astype(str).str.lower() == "true")
    if best is None:
        return ""
    verify = _row(files, "verify.csv")
    pump = _row(files, "design_pump.csv")
    drive = _row(files, "design_drive.csv")
    css, verdict = _verification(verify)
    failed = _failed_cases(files)
    if failed:  # a row per operating case: the first row is the duty's, each other a case's
        verdict = ("FAIL: " if css != "fail" else verdict + "; ") + html.escape("cases failed: " + "; ".join(failed))
        css = "fail"
    motor = motor_failed(drive)
    if motor:  # a pump no catalogue motor drives is no finished design, whatever its verification says
        verdict = ("FAIL: " if css != "fail" else verdict + "; ") + html.escape(f"motor: {motor}")
        css = "fail"
    missed = str(_get(verify, "predictions_missed") or "")
    if missed and missed != "nan":
        verdict += html.escape(f" (predictions missed: {missed})")
    binding = [b for b in str(best.get("binding", "") or "").split(";") if b and b != "nan"]
    geometry = [
        ("R stator bore radius", _q(best.get("stator_radius_mm"), "mm")),
        ("r rotor radius", _q(best.get("rotor_radius_mm"), "mm")),
        ("W vane thickness", _q(best.get("vane_width_mm"), "mm")),
        ("L depth", _q(best.get("depth_mm"), "mm")),
        ("N vanes", _fmt(best.get("vane_count"))),
        ("travel ± x<sub>max</sub>", _q(best.get("max_offset_mm"), "mm")),
        ("cylinder bore", _q(best.get("bore_mm"), "mm")),
    ]
    if "piston_count" in best:  # a swashplate piston pump (vdesign.sizing.piston)
        geometry = [
            ("d piston diameter", _q(best.get("piston_diameter_mm"), "mm")),
            ("R pitch radius", _q(best.get("pitch_radius_mm"), "mm")),
            ("N pistons", _fmt(best.get("piston_count"))),
            ("largest swash angle a<sub>max</sub>", _q(best.get("max_angle_deg"), "deg")),
            ("shaft speed", _q(best.get("speed_rpm"), "rpm")),
            ("cylinder bore", _q(best.get("bore_mm"), "mm")),
        ]
    hydraulics = [
        ("displacement", _q(_get(pump, "displacement_cm3_rev"), "cm³/rev")),
        ("max flow", _q(_get(pump, "max_flow_L_min"), "L/min")),
        ("pressure limit p<sub>max</sub>", _q(_get(verify, "max_pressure_bar"), "bar")),
        ("peak load pressure in the duty", _q(_get(verify, "peak_load_pressure_bar"), "bar")),
        ("peak chamber pressure (gauge)", _q(_get(verify, "peak_chamber_pressure_bar"), "bar")),
        ("stator force at p<sub>max</sub>", _q(_get(pump, "stator_force_N"), "N")),
        ("stator actuator force", _q(_get(pump, "stator_actuator_force_N"), "N")),
    ]
    shaft = [
        ("speed", _q(_get(drive, "shaft_speed_rpm"), "rpm")),
        ("torque peak / rms (duty)", f"{_fmt(_get(drive, 'peak_torque_Nm'))} / "
                                      f"{_q(_get(drive, 'rms_torque_Nm'), 'N m')}"),
        ("power peak / rms (duty)", f"{_fmt(_get(drive, 'peak_power_W'))} / {_q(_get(drive, 'rms_power_W'), 'W')}"),
        ("torque / power at p<sub>max</sub>", f"{_fmt(_get(drive, 'limit_torque_Nm'))} N m / "
                                               f"{_q(_get(drive, 'limit_power_W'), 'W')}"),
        ("motor", _motor(drive)),
    ]  # fmt: skip
    package = [
        ("envelope", _q(best.get("envelope_cm3"), "cm³")),
        ("package W × H × L", f"{_fmt(_get(pump, 'width_mm'))} × {_fmt(_get(pump, 'height_mm'))} × "
                              f"{_q(_get(pump, 'length_mm'), 'mm')}"),
        ("mass", _q(best.get("mass_kg"), "kg")),
        ("objective", html.escape(str(best.get("objective", "")))),
    ]  # fmt: skip
    study = html.escape(str(run.study.get("name", "?")))
    return f"""<section class="card" id="card-design">
<h2>Design sheet: {study} <span class="verdict {css}">{verdict}</span></h2>
<div class="grid">
<div><h3>Geometry</h3>{_dl(geometry)}</div>
<div><h3>Flow and pressure</h3>{_dl(hydraulics)}</div>
<div><h3>Shaft and drive</h3>{_dl(shaft)}</div>
<div><h3>Package</h3>{_dl(package)}
<h3>Binding constraints (objective per unit)</h3>{_sensitivities(files, binding)}{_smc_guarantee(verify)}</div>
{_robust(files)}
</div>
</section>"""


def _smc_guarantee(verify: dict[str, Any] | None) -> str:
    """The sliding-mode law's guarantee from ``verify.csv`` (``vdesign.control.tuning.robustness_columns``), or
    nothing where another controller ran."""
    if verify is None or "smc_precision_bound_mm" not in verify:
        return ""
    robust = _true(verify.get("smc_robust", False))
    capped = _get(verify, "smc_jerk_authority_m_s3") < _get(verify, "smc_gain_needed_m_s3")
    items = [
        ("precision bound 2 φ/λ<sup>2</sup> / peak error", f"{_fmt(_get(verify, 'smc_precision_bound_mm'))} / "
                                                          f"{_q(_get(verify, 'max_error_mm'), 'mm')}"),
        ("gain k needed / stator gives", f"{_fmt(_get(verify, 'smc_gain_needed_m_s3'))} / "
                                         f"{_q(_get(verify, 'smc_jerk_authority_m_s3'), 'm/s³')}"),
        ("robustness", "guaranteed" if robust else "not guaranteed: " + (
            "the stator caps k below the bound" if capped else "k below the bound")),
    ]  # fmt: skip
    return f"<h3>Sliding-mode guarantee</h3>{_dl(items)}"


def _check_card(files: dict[str, bytes], run: Run) -> str:
    frame = _table(files, "check.csv", ("constraint", "ok"))
    if frame is None:
        return ""
    for column in ("value", "limit", "unit", "margin_pct"):  # said when missing, shown as "–"
        if column not in frame.columns:
            _say(files, f"check.csv: no column {column} (a table of another schema): shown as –")
            frame[column] = math.nan if column != "unit" else ""
    flags = frame["ok"].astype(str).str.strip().str.lower()
    failed = frame[flags == "false"]
    unread = frame[~flags.isin(["true", "false"])]
    drive = _row(files, "drive.csv")
    css = "pass" if failed.empty else "fail"
    verdict = (f"PASS: all {len(frame)} constraints met" if failed.empty
               else f"FAIL: {len(failed)} of {len(frame)} constraints not met")  # fmt: skip
    if not unread.empty:  # a damaged or hand-edited table: no verdict is claimed from a flag that is neither
        first = unread.iloc[0]
        _say(files, f"check.csv: ok of {first['constraint']!r} is {str(first['ok'])!r}, neither True nor False "
                    f"({len(unread)} row(s)): the check's verdict is not shown")  # fmt: skip
        css, verdict = "unknown", f"NOT READ: {len(unread)} of {len(frame)} ok flags are neither True nor False"
    margins = frame.assign(margin_pct=frame["margin_pct"].map(_number))
    tight = margins.sort_values("margin_pct", na_position="last").head(4)
    rows = [(html.escape(str(r.constraint)), f"{_fmt(r.value)} {html.escape(str(r.unit))} (limit {_fmt(r.limit)}, "
             f"margin {_pct(r.margin_pct)})") for r in tight.itertuples()]  # fmt: skip
    shaft = [
        ("torque rms / at p<sub>max</sub>", f"{_fmt(_get(drive, 'rms_torque_Nm'))} / "
                                             f"{_q(_get(drive, 'limit_torque_Nm'), 'N m')}"),
        ("motor", _motor(drive)),
    ]  # fmt: skip
    labels = {"motor_thermal": "thermal (rms)", "motor_peak": "peak at p<sub>max</sub>", "motor_speed": "speed"}
    for r in frame[frame["constraint"].isin(list(labels))].itertuples():
        mark = "ok" if str(r.ok).lower() == "true" else "FAILS"
        shaft.append((labels[str(r.constraint)], f"{_fmt(r.value)} of {_fmt(r.limit)} {html.escape(str(r.unit))}"
                                                 f" ({mark}, margin {_pct(r.margin_pct)})"))  # fmt: skip
    study = html.escape(str(run.study.get("name", "?")))
    return f"""<section class="card" id="card-check">
<h2>Check: {study} <span class="verdict {css}">{verdict}</span></h2>
<div class="grid"><div><h3>Least margins</h3>{_dl(rows)}</div><div><h3>Drive</h3>{_dl(shaft)}</div></div>
</section>"""


def _runs_html(runs: list[Run]) -> str:
    items = []
    for run in runs:
        study = run.study
        items.append(
            f"<li><b>{html.escape(run.command)}</b> on study <b>{html.escape(str(study.get('name', '?')))}</b> "
            f"({html.escape(str(study.get('source', '')))}, sha256 {html.escape(str(study.get('sha256', ''))[:12])}), "
            f"{html.escape(run.created)}: {html.escape(', '.join(run.files))}</li>"
        )
    return '<ul class="runs">' + "".join(items) + "</ul>"


def _template_path() -> Path:
    return Path(__file__).resolve().parent.parent / "templates" / "report.html"


def render_report(folder: str | Path) -> Path:
    """Write ``report.html`` in ``folder`` from the files its manifest lists; returns its path.

    Raises
    ------
    ReportError
        No such folder, a manifest that cannot be read, or nothing listed to report.
    """
    folder = Path(folder)
    if folder.is_file():
        raise ReportError(f"{folder}: is a file; give the output folder of a run")
    if not folder.is_dir():
        raise ReportError(f"{folder}: no such output folder")
    runs = read_manifest(folder)
    if not runs and not (folder / "manifest.json").exists():
        # no manifest (a folder written by hand or by an older vdesign): its regular tables and plots, said so
        names = sorted(p.name for p in folder.iterdir() if p.suffix in (".csv", ".png") and _regular(p))
        runs = [Run("(no manifest.json: every table and plot in the folder)", "", names, {})]
    listed, notes = read_listed(folder, runs)
    files = _Files(listed)
    tables = sorted((n for n in files if n.endswith(".csv")),
                    key=lambda n: (ORDER.index(n) if n in ORDER else len(ORDER), n))  # fmt: skip
    plots = sorted(n for n in files if n.endswith(".png"))
    others = sorted(n for n in files if n not in tables and n not in plots)
    if not tables and not plots and not others:
        raise ReportError(f"{folder}: no CSV tables or PNG plots to report (no manifest.json lists any: run a "
                          "vdesign command into the folder first)")  # fmt: skip
    by_command = {run.command.split()[0]: run for run in runs}
    cards = [c for c in (
        _design_card(files, by_command["design"]) if "design" in by_command else "",
        _check_card(files, by_command["check"]) if "check" in by_command else "",
    ) if c]  # fmt: skip
    parts = []
    for name in plots:
        data = base64.b64encode(files[name]).decode()
        parts.append(
            f'<h2>{html.escape(name)}</h2>\n<img alt="{html.escape(name)}" src="data:image/png;base64,{data}">'
        )
    for name in tables:
        parts.append(f"<h2>{html.escape(name)}</h2>\n{_table_html(name, files[name])}")
    if others:  # drawings, studies, models: linked, not shown
        links = ", ".join(f'<a href="{html.escape(n)}">{html.escape(n)}</a>' for n in others)
        parts.append(f"<h2>Other files</h2><p>{links}</p>")
    notes = notes + files.notes
    if notes:
        parts.append(
            '<h2>Skipped</h2><ul class="note">' + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>"
        )
    versions = next((r.versions for r in reversed(runs) if r.versions), {})
    meta = f"{len(runs)} command(s) wrote into this folder; vdesign {html.escape(str(versions.get('vdesign', '?')))}"
    page = Template(_template_path().read_text(encoding="utf-8")).substitute(
        title=html.escape(folder.resolve().name),
        meta=meta,
        cards="\n".join(cards) or '<p class="note">no design or check in this folder: no design sheet</p>',
        runs=_runs_html(runs),
        sections="\n".join(parts),
    )
    target = folder / "report.html"
    if target.is_symlink() or (target.is_file() and not _is_report(target)):
        # the page is not in the manifest (it is not a run's result), so it is known by its own title
        raise ReportError(f"cannot write {target}: a report.html vdesign did not write is there (a link, or a page "
                          "without the title of a vdesign report): move it")  # fmt: skip
    return atomic_write_text(target, page)


def _is_report(path: Path) -> bool:
    """``path`` is a page :func:`render_report` wrote: its head holds the template's title."""
    try:
        with path.open("rb") as handle:
            head = handle.read(4096)
    except OSError:
        return False
    return b"<title>vdesign report: " in head
