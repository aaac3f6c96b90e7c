"""``vdesign report OUTDIR``: one HTML page with a run's tables and plots.

The page comes from ``templates/report.html`` (a :class:`string.Template`); tables are rendered from the
CSV files of the folder (long ones cut to their first rows, with a note) and plots are embedded as base64
PNG, so the page is a single file that can be mailed or archived.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path
from string import Template
from typing import Any

from vdesign.io import OutputError, atomic_write_text, read_manifest

__all__ = ["render_report", "ReportError"]

MAX_ROWS = 40
# tables in the order an engineer reads a run; anything else follows alphabetically
ORDER = (
    "design.csv",
    "verify.csv",
    "check.csv",
    "pump_summary.csv",
    "summary.csv",
    "efficiency.csv",
    "pareto.csv",
    "sweep.csv",
    "fit.csv",
    "pump_curve.csv",
    "trajectory.csv",
)


class ReportError(ValueError):
    """The folder holds nothing to report."""


def _template_path() -> Path:
    return Path(__file__).resolve().parent.parent / "templates" / "report.html"


def _table_html(path: Path) -> str:
    import pandas as pd

    try:
        frame = pd.read_csv(path)
    except (pd.errors.EmptyDataError, pd.errors.ParserError) as exc:
        return f'<p class="note">{html.escape(path.name)} could not be read: {html.escape(str(exc))}</p>'
    note = ""
    if len(frame) > MAX_ROWS:
        note = f'<p class="note">first {MAX_ROWS} of {len(frame)} rows; the full table is {html.escape(path.name)}</p>'
        frame = frame.head(MAX_ROWS)
    table = frame.to_html(index=False, float_format=lambda v: f"{v:.5g}", na_rep="", border=0, escape=True)
    return table + note


def _run_meta(entry: dict[str, Any]) -> str:
    """One line of the page header per run of the folder's manifest."""
    study = entry.get("study") or {}
    return (
        f"command <b>{html.escape(str(entry.get('command', '?')))}</b> on study "
        f"<b>{html.escape(str(study.get('name', '?')))}</b> ({html.escape(str(study.get('source', '')))}), "
        f"{html.escape(str(entry.get('created_utc', '')))}; vdesign "
        f"{html.escape(str((entry.get('packages') or {}).get('vdesign', '?')))}; study sha256 "
        f"{html.escape(str(study.get('sha256', ''))[:12])}"
    )


def render_report(folder: str | Path) -> Path:
    """Write ``report.html`` in ``folder`` from its CSV files, PNG plots and manifest; returns its path."""
    folder = Path(folder)
    if folder.is_file():
        raise ReportError(f"{folder}: is a file; give the output folder of a run")
    if not folder.is_dir():
        raise ReportError(f"{folder}: no such output folder")
    csvs = sorted(
        (p for p in folder.glob("*.csv") if p.is_file()),
        key=lambda p: (ORDER.index(p.name) if p.name in ORDER else len(ORDER), p.name),
    )
    pngs = sorted(p for p in folder.glob("*.png") if p.is_file())
    if not csvs and not pngs:
        raise ReportError(f"{folder}: no CSV tables or PNG plots to report (run a vdesign command into it first)")
    meta = folder.name
    try:
        runs = read_manifest(folder)["runs"]
    except OutputError as exc:  # a manifest that is not ours: one line naming it, exit 2
        raise ReportError(str(exc)) from None
    if runs:
        meta = "; ".join(_run_meta(entry) for _, entry in sorted(runs.items()))
    parts = []
    for png in pngs:
        data = base64.b64encode(png.read_bytes()).decode()
        parts.append(
            f'<h2>{html.escape(png.stem)}</h2>\n<img alt="{html.escape(png.name)}" src="data:image/png;base64,{data}">'
        )
    for csv in csvs:
        parts.append(f"<h2>{html.escape(csv.name)}</h2>\n{_table_html(csv)}")
    page = Template(_template_path().read_text(encoding="utf-8")).substitute(
        title=html.escape(folder.name), meta=meta, sections="\n".join(parts)
    )
    return atomic_write_text(folder / "report.html", page)
