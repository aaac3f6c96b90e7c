"""The ``vdesign`` command line: each command parses, calls one library function, prints, writes files.

Every command takes a study file and ``-o/--out DIR`` (default ``out/<study-name>/``), prints a short table,
writes CSV files plus ``manifest.json``, and exits non-zero with a one-line message naming the cause on bad
input. Heavy libraries are imported inside the commands so that ``vdesign --help`` stays fast.
"""

from __future__ import annotations

import os
import re
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any

import typer

app = typer.Typer(
    name="vdesign",
    help="Design, size and verify variable-displacement pumps for valveless hydraulic actuation.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help text names [sections] and [defaults]: print brackets as written
)

StudyArg = Annotated[Path, typer.Argument(help="Study file (TOML).", show_default=False)]
ForceOpt = Annotated[
    bool, typer.Option("--force", help="Run even when the work estimate is above its limit (vdesign.budget).")
]


def _out_folder(text: str) -> Path:
    """``-o/--out`` as given: an empty or blank path names no folder (it would be the working directory)."""
    if not text.strip():
        typer.echo(f"error: -o/--out {text!r}: an empty path names no folder (give one, e.g. -o out/run; "
                   "-o . for the working directory)", err=True)  # fmt: skip
        raise typer.Exit(EXIT_INPUT)
    return Path(text)


OutOpt = Annotated[
    Path | None,
    typer.Option(
        "-o", "--out", help="Output folder [default: out/<study-name>/].", show_default=False, parser=_out_folder
    ),
]

PlotsOpt = Annotated[
    bool,
    typer.Option("--plots/--no-plots", help="Draw the PNG plots (--no-plots: tables and manifest only, faster)."),
]

# the executor options of the commands that run many points (sweep, robust)
WorkersOpt = Annotated[int, typer.Option("--workers", "-w", help="Parallel worker processes.")]
SchedulerOpt = Annotated[
    str | None, typer.Option("--scheduler", help="Dask scheduler address (tcp://host:port).", show_default=False)
]
ExecutorOpt = Annotated[
    str | None,
    typer.Option(
        "--executor",
        help="local (process pool; the default), dask (LocalCluster, or the --scheduler), serial.",
        show_default=False,
    ),
]

EXIT_INPUT = 2  # bad input: study, flag, geometry, data
EXIT_FAILED = 1  # the run completed but a requirement or check failed
EXIT_INTERNAL = 3  # a bug: reported in one line; VDESIGN_DEBUG=1 shows the traceback


def _fail(message: str, code: int = EXIT_INPUT) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that a terminated run cleans up as an interrupted one does."""


def _raise_terminated(signum: int, frame: Any) -> None:
    raise Terminated()


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """While a command runs, SIGTERM stops it as Ctrl-C does: pools shut down, staged files are dropped."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


def _warning_line(message: Any, category: type[Warning], filename: str, lineno: int, file: Any = None,
                  line: str | None = None) -> None:  # fmt: skip
    """A warning as one line on stderr, a library's (matplotlib's missing glyph) as vdesign's: no source line."""
    text = " ".join(str(message).split())
    (file or sys.stderr).write(f"warning: {category.__name__}: {text}\n")


@contextmanager
def _errors() -> Iterator[None]:
    """Turn the library's errors into one line and an exit status; never a traceback.

    A :class:`~vdesign.errors.VdesignError` (bad input, an infeasible requirement, an unusable output folder) is
    exit 2 with its message; anything else is a bug: exit 3 naming the exception's type, the traceback only with
    ``VDESIGN_DEBUG=1``.
    """
    import warnings

    from vdesign.errors import VdesignError
    from vdesign.io import _WRITE_ERRNOS

    shown = warnings.showwarning
    warnings.showwarning = _warning_line
    try:
        with _sigterm_as_interrupt():
            yield
    except typer.Exit:
        raise
    except VdesignError as exc:  # StudyError, UnitError, GeometryError, OutputError, ... (vdesign.errors)
        raise _fail(str(exc)) from None
    except UnicodeDecodeError as exc:  # a reader that has no file name to give: still one line, no codec dump
        raise _fail(f"an input file is not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except Terminated:
        raise _fail("terminated (SIGTERM)", 128 + signal.SIGTERM) from None
    except KeyboardInterrupt:
        raise _fail("interrupted", 130) from None
    except OSError as exc:  # the file system refused (full disk, permissions) outside an output run
        if exc.errno not in _WRITE_ERRNOS or os.environ.get("VDESIGN_DEBUG"):
            raise
        raise _fail(f"{exc.filename or 'a file'}: {exc.strerror}") from None
    except Exception as exc:  # noqa: BLE001 - the contract: one line, no traceback
        if os.environ.get("VDESIGN_DEBUG"):
            raise
        text = " ".join(str(exc).split())  # one line, whatever the exception's message holds
        text = text if len(text) <= 300 else text[:300] + " ..."
        raise _fail(
            f"internal error (a bug in vdesign): {type(exc).__name__}: {text} (set VDESIGN_DEBUG=1 for the traceback)",
            EXIT_INTERNAL,
        ) from None
    finally:
        warnings.showwarning = shown


def _budget(study: Any, command: str, force: bool, points: int = 1, workers: int = 1) -> None:
    """The work estimate of :mod:`vdesign.budget`, before any work: exit 2 above a limit unless ``--force``."""
    from vdesign.budget import check, estimate

    work = estimate(study, command, points=points, workers=workers)
    check(work, force)
    if force and work.problems():
        typer.echo(f"warning: --force: {'; '.join(work.problems())}", err=True)


def _defaults(study: Any, command: str) -> None:
    """One line naming the stated-rule defaults the run took because the study left the keys out."""
    from vdesign.diagnostics import defaults_for

    used = defaults_for(study, command)
    if used:
        typer.echo(f"defaults used: {'; '.join(used)}")


def _print_defaults(result: Any) -> None:
    """The ``defaults used:`` line of a result's ``defaults_used`` (none: no line)."""
    if result.defaults_used:
        typer.echo(f"defaults used: {'; '.join(result.defaults_used)}")


def _print_warnings(found: Any) -> None:
    """A ``warning:`` line on stderr per diagnostic (a result's ``warnings``, or a tuple of them)."""
    for warning in getattr(found, "warnings", found):
        typer.echo(f"warning: {warning}", err=True)


def _table(title: str, rows: dict[str, Any] | list[dict[str, Any]]) -> None:
    """Print a short table: a mapping as name/value rows, a list of mappings as columns.

    On a terminal (and wherever :func:`_plain_table` cannot match it) the table is drawn by rich; written to a
    pipe or a file it is the same text without importing rich (~0.05 s of a ``vdesign simulate``).
    """
    records = [rows] if isinstance(rows, dict) else rows
    if isinstance(rows, dict):
        header = ["quantity", "value"]
        justify = ["left", "right"]
        cells = [[str(key), _fmt(value)] for key, value in rows.items()]
    else:
        header = [str(key) for key in records[0]]
        justify = ["right"] * len(header)
        cells = [[_fmt(v) for v in record.values()] for record in records]
    text = None if _rich_wanted() else _plain_table(title, header, justify, cells)
    if text is not None:
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    _rich_table(title, header, justify, cells)


def _rich_wanted() -> bool:
    """Whether rich may style the output: a terminal, or colour forced through rich's variables."""
    if any(os.environ.get(name) for name in ("FORCE_COLOR", "TTY_COMPATIBLE", "TTY_INTERACTIVE")):
        return True
    try:
        return sys.stdout.isatty()
    except (AttributeError, ValueError):
        return True


def _rich_table(title: str, header: list[str], justify: list[str], cells: list[list[str]]) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    # names from files (study, motor, column) are text, never rich markup: "[/bold]" in a name is printed as is
    table = Table(title=escape(title), title_justify="left")
    for name, side in zip(header, justify, strict=True):
        table.add_column(escape(name), justify=side)  # type: ignore[arg-type]
    for row in cells:
        table.add_row(*(escape(c) for c in row))
    Console(width=120).print(table)


def _plain_table(title: str, header: list[str], justify: list[str], cells: list[list[str]]) -> str | None:
    """The text rich prints for this table on a 120-column non-terminal (box ``HEAVY_HEAD``, one space of
    padding, title on the left), or ``None`` where rich would wrap, shrink, measure wide characters, escape a
    backslash or draw an emoji code.

    >>> text = _plain_table("t", ["quantity", "value"], ["left", "right"], [["a", "1"]])
    >>> print(text.replace(" \\n", "~\\n"), end="")  # the title line is padded to the table's width
    t                  ~
    ┏━━━━━━━━━━┳━━━━━━━┓
    ┃ quantity ┃ value ┃
    ┡━━━━━━━━━━╇━━━━━━━┩
    │ a        │     1 │
    └──────────┴───────┘
    """
    texts = [title, *header, *(c for row in cells for c in row)]
    # rich.markup.escape doubles a backslash before markup or at the end, and rich turns ":name:" into an emoji:
    # those tables go to rich as before
    plain = (t.isascii() and t.isprintable() and t == t.strip() and "\\" not in t for t in texts)
    if not cells or not all(plain) or any(re.search(r":\S*?:", t) for t in texts):
        return None
    widths = [max(len(r[j]) for r in [header, *cells]) for j in range(len(header))]
    total = sum(widths) + 3 * len(widths) + 1
    if total > 120 or len(title) > total or not title:
        return None

    def line(left: str, fill: str, mid: str, right: str) -> str:
        return left + mid.join(fill * (w + 2) for w in widths) + right + "\n"

    def row(edge: str, values: list[str]) -> str:
        parts = [
            v.rjust(w) if side == "right" else v.ljust(w) for v, w, side in zip(values, widths, justify, strict=True)
        ]
        return edge + edge.join(f" {p} " for p in parts) + edge + "\n"

    body = "".join(row("│", r) for r in cells)
    return (
        title.ljust(total)
        + "\n"
        + line("┏", "━", "┳", "┓")
        + row("┃", header)
        + line("┡", "━", "╇", "┩")
        + body
        + line("└", "─", "┴", "┘")
    )


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _templates_dir() -> Path:
    return Path(__file__).resolve().parent.parent / "templates"


def _template_names() -> list[str]:
    return sorted(p.stem for p in _templates_dir().glob("*.toml") if p.is_file())


def _commit(run: Any, **entry: Any) -> None:
    """Land a run's files and manifest entry in its folder; say what stale files went."""
    for note in run.commit(**entry):
        typer.echo(f"note: {note}", err=True)


# --------------------------------------------------------------------------------------------------- commands
@app.command()
def init(
    path: Annotated[Path, typer.Argument(help="Where to write the new study file.", show_default=False)],
    template: Annotated[str, typer.Option("--template", "-t", help="Template name (see templates/).")] = "prototype",
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing file.")] = False,
) -> None:
    """Write a commented study file from a template."""
    # a template is a name in templates/, never a path: nothing outside that folder can be copied
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}", template) or template not in _template_names():
        raise _fail(f"unknown template {template[:80]!r} (templates, by name: {', '.join(_template_names())})")
    if path.is_dir():
        raise _fail(f"{path} is a folder: give the path of the study file to write")
    if path.exists() or path.is_symlink():
        if not force:
            raise _fail(f"{path} exists (use --force to overwrite)")
        if path.exists() and not path.is_file():
            raise _fail(f"{path} is not a regular file (a device or pipe): init writes only a study file")
    with _errors():
        from vdesign.io import atomic_write_bytes, make_folder

        blocker = next((p for p in path.parents if p.exists() and not p.is_dir()), None)
        if blocker is not None:
            raise _fail(f"cannot write {path}: {blocker} is a file")
        make_folder(path.parent, "folder")
        atomic_write_bytes(path, (_templates_dir() / f"{template}.toml").read_bytes())
    typer.echo(f"wrote {path} from template {template!r}")


@app.command()
def pump(study_file: StudyArg, out: OutOpt = None, plots: PlotsOpt = True) -> None:
    """Pump characteristics: summary, flow curve versus stator offset, flow ripple."""
    with _errors():
        from vdesign.io import open_run, write_csv
        from vdesign.pumpsheet import pump_report
        from vdesign.study import load_study

        study = load_study(study_file)
        report = pump_report(study)
        with open_run(out, study.name, "pump", study) as run:
            files = {
                "pump_summary.csv": report.summary,
                "pump_curve.csv": report.curve,
                "pump_ripple.csv": report.ripple,
            }
            for name, frame in files.items():
                write_csv(frame, run.file(name))
            if plots:
                report.plot(run.file("pump_curve.png"))
            _commit(run)
        _table(f"pump: {study.name}", report.headline())
        _defaults(study, "pump")
        typer.echo(f"wrote {run.folder}")


@app.command()
def simulate(study_file: StudyArg, out: OutOpt = None, plots: PlotsOpt = True, force: ForceOpt = False) -> None:
    """Closed-loop simulation on the study's trajectory: a row per control sample, tracking summary, plot."""
    with _errors():
        from vdesign.assemble import setup_from_study, smc_robustness, tuning_used
        from vdesign.control.tuning import gain_columns, robustness_columns
        from vdesign.criteria import judge_study
        from vdesign.diagnostics import defaults_for, simulation_warnings
        from vdesign.io import open_run, write_csv
        from vdesign.simulation import plot_tracking
        from vdesign.simulation import simulate as simulate_setup
        from vdesign.study import load_study

        study = load_study(study_file)
        _budget(study, "simulate", force)
        with open_run(out, study.name, "simulate", study) as run:
            setup = setup_from_study(study)
            smc = smc_robustness(study, setup.plant, setup.params, setup.controller)
            result = simulate_setup(setup)
            summary = result.summary()
            write_csv(result.columns(), run.file("trajectory.csv"))  # a mapping of arrays: no pandas on this path
            # wall time varies run to run: it goes to the manifest, so equal studies give equal CSV bytes
            # the failure criteria (vdesign.criteria): a completed run can still have failed; the status names why
            verdict = judge_study(result, study)
            row = summary.to_row() | {"status": verdict.status} | verdict.to_row()
            # the gains it ran with (tuning): columns after the summary's own, as frame.assign adds them
            table = {k: v for k, v in row.items() if k != "wall_time_s"} | gain_columns(
                setup.controller, tuning_used(study)
            )
            table |= robustness_columns(smc, summary.max_error_mm * 1e-3)  # the SMC's guarantee where it runs
            write_csv({k: [v] for k, v in table.items()}, run.file("summary.csv"))
            steps = result.steps_table()  # a row per step of the reference (vdesign.steps); none, no file
            if steps:
                write_csv(steps, run.file("steps.csv"))
            if plots:
                plot_tracking(result, run.file("tracking.png"))
            if study.controller.type == "lqg":
                from vdesign.assemble import lqg_loop_report

                loop, plot_loop = lqg_loop_report(study)
                write_csv(loop, run.file("loop.csv"))
                if plots:
                    plot_loop(run.file("bode.png"))
            _commit(
                run,
                solver_options={
                    "integrator": study.simulation.integrator,
                    "control_rate_Hz": study.simulation.control_rate,
                },
                seed=study.trajectory.seed,
                extra={"wall_time_s": summary.wall_time_s},
            )
        result = replace(result, warnings=simulation_warnings(result, summary, smc),
                         defaults_used=defaults_for(study, "simulate"))  # fmt: skip
        _table(f"simulate: {study.name}", {k: v for k, v in row.items() if k != "reason"})
        _print_defaults(result)
        typer.echo(f"wrote {run.folder}")
        if smc is not None and result.ok:
            bound = smc.precision_bound * 1e3
            within = "within" if summary.max_error_mm <= bound else "OUTSIDE"
            robust = "guaranteed" if smc.robust else "not guaranteed"
            typer.echo(f"SMC precision bound 2 phi/lambda^2 = {bound:.3g} mm, peak error {summary.max_error_mm:.3g} mm "
                       f"({within}); robustness {robust}")  # fmt: skip
        _print_warnings(result)
        if not result.ok:
            raise _fail(f"simulation {result.status}: {result.message}", EXIT_FAILED)
        if not verdict.ok:
            raise _fail(f"simulation failed ({verdict.status}): {verdict.reason}", EXIT_FAILED)


@app.command()
def efficiency(study_file: StudyArg, out: OutOpt = None, plots: PlotsOpt = True, force: ForceOpt = False) -> None:
    """Pump-controlled versus valve-controlled energy per frequency of [efficiency] (as thesis Fig 5-3)."""
    with _errors():
        from vdesign.comparison import run_efficiency
        from vdesign.io import open_run, write_csv
        from vdesign.study import load_study

        study = load_study(study_file)
        _budget(study, "efficiency", force)
        with open_run(out, study.name, "efficiency", study) as run:
            result = run_efficiency(study)
            frame = result.to_frame()
            write_csv(frame, run.file("efficiency.csv"))
            if plots:
                result.plot(run.file("efficiency.png"))
            _commit(run)
        columns = ("frequency_Hz", "pump_efficiency_pct", "valve_efficiency_pct", "ls_efficiency_pct",
                   "pump_energy_per_cycle_J", "valve_energy_per_cycle_J", "ls_energy_per_cycle_J", "pump_status",
                   "valve_status", "ls_status")  # fmt: skip
        _table(
            f"efficiency: {study.name} ({result.mass:g} kg)", [{c: r[c] for c in columns} for _, r in frame.iterrows()]
        )
        typer.echo(result.valve_sizing)
        _defaults(study, "efficiency")
        typer.echo(f"wrote {run.folder}")

        def not_ok(inside: bool) -> list[str]:
            return [
                f"{r.frequency_Hz:g} Hz {system}: {getattr(r, f'{system}_message') or getattr(r, f'{system}_status')}"
                for r in frame.itertuples()
                for system in ("pump", "valve")
                if getattr(r, f"{system}_status") != "ok" and bool(r.in_envelope) is inside
            ]

        outside = not_ok(False)
        if outside:
            typer.echo(f"note: above the duty frequency the pump was sized for, not failed: {'; '.join(outside)}")
        if not result.ok:
            failed = not_ok(True)
            raise _fail(f"{len(failed)} run(s) not ok: {'; '.join(failed)}", EXIT_FAILED)


@app.command()
def response(
    study_file: StudyArg,
    out: OutOpt = None,
    amplitude: Annotated[
        str | None,
        typer.Option(help='Sine amplitude, e.g. "0.5 mm" [default: 1 % of the stroke].', show_default=False),
    ] = None,
    frequencies: Annotated[
        str | None,
        typer.Option(
            help='Frequencies, comma-separated, e.g. "0.5 Hz, 1 Hz, 2 Hz" [default: around the linear bandwidth].',
            show_default=False,
        ),
    ] = None,
    plots: PlotsOpt = True,
    force: ForceOpt = False,
) -> None:
    """Closed-loop frequency response: stepped sine on the simulated loop beside the linear model's, margins."""
    with _errors():
        from vdesign.freqresp import measured_response
        from vdesign.io import open_run, write_csv
        from vdesign.study import load_study
        from vdesign.units import UnitError, to_si

        def parsed(flag: str, texts: list[str], unit: str) -> list[float]:
            try:
                return [to_si(text.strip(), unit) for text in texts]
            except UnitError as exc:
                raise _fail(f"{flag}: {exc}") from None

        amp = parsed("--amplitude", [amplitude], "m")[0] if amplitude is not None else None
        freqs = parsed("--frequencies", frequencies.split(","), "Hz") if frequencies is not None else None
        study = load_study(study_file)
        with open_run(out, study.name, "response", study) as run:
            result = measured_response(study, freqs, amp, budget=not force)
            write_csv(result.to_frame(), run.file("response.csv"))
            if plots:
                result.plot(run.file("response.png"))
            _commit(run, extra={"wall_time_s": result.wall_time})
        typer.echo(result.summary())
        typer.echo(f"amplitude {result.amplitude * 1e3:.4g} mm ({result.amplitude_rule}); {result.linear_model}")
        typer.echo(f"wrote {run.folder}")
        failed = [f"{p.frequency:.3g} Hz: {p.status} ({p.message})" for p in result.points if p.status != "ok"]
        if failed:
            raise _fail(f"{len(failed)} run(s) not ok: {'; '.join(failed)}", EXIT_FAILED)


@app.command()
def design(study_file: StudyArg, out: OutOpt = None, plots: PlotsOpt = True, force: ForceOpt = False) -> None:
    """Size a vane (or [design] pump = "piston": piston) pump to the [requirements]: a row per count, verified."""
    with _errors():
        from vdesign.diagnostics import design_warnings
        from vdesign.errors import RobustnessWarning
        from vdesign.io import open_run, write_csv
        from vdesign.sizing import run_design, run_verification, write_best_study
        from vdesign.sizing.solve import InfeasibleRequirement
        from vdesign.study import load_study

        study = load_study(study_file)
        _budget(study, "design", force)
        robust = codesign = None
        with open_run(out, study.name, "design", study) as run:
            try:
                if study.design is not None and study.design.robust != "none":
                    from vdesign.sizing.robust import run_robust_design

                    robust = run_robust_design(study)  # [design] robust: the robust design is the result
                    result = robust.robust
                    # the study it solved: the charge and the motor catalogue check applies, fixed
                    study = robust.study if robust.study is not None else study
                elif study.design is not None and study.design.method == "codesign":
                    from vdesign.sizing.codesign import run_codesign

                    codesign = run_codesign(study)  # [design] method = "codesign": the co-designed pump is the result
                    result, study = codesign.result, codesign.study
                else:
                    result = run_design(study)
            except InfeasibleRequirement as exc:
                raise _fail(str(exc), EXIT_FAILED) from None
            # every file is staged: a failure below (verification, plot, full disk) leaves the folder as it was
            write_best_study(result, study, run.file("design_best.toml"))
            write_csv(result.to_frame(), run.file("design.csv"))
            if robust is not None:
                write_csv(robust.to_frame(), run.file("robust_design.csv"))
            if codesign is not None:
                write_csv(codesign.to_frame(), run.file("codesign.csv"))
            write_csv(result.sensitivity_frame(), run.file("sensitivity.csv"))
            verification = run_verification(result, study)
            write_csv(verification.to_frame(), run.file("verify.csv"))
            if plots:
                result.plot(run.file("design.png"), study.name)
            # the chosen pump's summary and drive, for the design sheet of vdesign report
            drive = _design_sheet_tables(result, study, run)
            _commit(run, solver_options=result.solver_options)
        best = result.best
        _table(f"design: {study.name} (best of {len(result.rows)} {result.count_name}s)", result.headline())
        if robust is not None:
            _table(f"robust design ({robust.method}) against the nominal one", robust.headline())
            if robust.fixed:
                typer.echo(f"robust design: {robust.fixed}")
        if codesign is not None:
            _table("co-design against the sequential design", codesign.headline())
        _table("verification", verification.headline())
        typer.echo(verification.predictions_summary())
        if verification.smc is not None and verification.smc_summary():
            typer.echo(verification.smc_summary())
        # the failures among the warnings end the command below (exit 1): printed here, the SMC guarantee only
        _print_warnings(w for w in design_warnings(verification) if isinstance(w, RobustnessWarning))
        _defaults(study, "design")
        typer.echo(f"wrote {run.folder}")
        if best is None or not verification.passed:
            raise _fail(f"the chosen design failed verification: {verification.failure_reason()}", EXIT_FAILED)
        if codesign is not None and not codesign.accepted:
            raise _fail(f"the co-design was not certified: {codesign.reason()}", EXIT_FAILED)
        if robust is not None and not robust.passed:
            raise _fail(f"the robust design ({robust.method}) falls short: {robust.shortfall()}", EXIT_FAILED)
        if drive is not None and study.design is not None and study.design.motor == "catalogue" and not drive.fits:
            raise _fail(f"the chosen design has no motor: {drive.reason}", EXIT_FAILED)


MotorsOpt = Annotated[
    Path | None,
    typer.Option("--motors", help="Motor catalogue CSV [default: the bundled vdesign/data/motors.csv].",
                 show_default=False),
]  # fmt: skip


def _design_sheet_tables(result: Any, study: Any, run: Any) -> Any:
    """Stage ``design_pump.csv`` and ``design_drive.csv`` of the best design (its pump summary and drive); return
    the drive (None without a best design)."""
    from vdesign.io import write_csv
    from vdesign.pumpsheet import pump_report
    from vdesign.sizing import run_check
    from vdesign.sizing.verify import best_study

    if result.best is None or result.best.point is None:
        return None
    chosen = best_study(result, study)
    write_csv(pump_report(chosen).summary, run.file("design_pump.csv"))
    drive = run_check(chosen).drive
    if drive is not None:
        write_csv(drive.to_frame(), run.file("design_drive.csv"))
    return drive


@app.command()
def check(study_file: StudyArg, out: OutOpt = None, motors: MotorsOpt = None, plots: PlotsOpt = True) -> None:
    """Check the study's [pump] against its [requirements] and size its motor: value, limit, margin, ok."""
    with _errors():
        from vdesign.diagnostics import drive_warnings
        from vdesign.io import open_run, write_csv
        from vdesign.sizing import run_check
        from vdesign.study import load_study

        study = load_study(study_file)
        result = run_check(study, motors)
        with open_run(out, study.name, "check", study) as run:
            frame = result.to_frame()
            write_csv(frame, run.file("check.csv"))
            if plots:
                result.plot(run.file("check.png"), study.name)
            if result.drive is not None:
                write_csv(result.drive.to_frame(), run.file("drive.csv"))
            _commit(run, extra={"motors": str(motors) if motors else "bundled"})
        _table(
            f"check: {study.name}",
            [
                {
                    "constraint": r.constraint,
                    "value": r.value,
                    "limit": r.limit,
                    "unit": r.unit,
                    "margin_pct": r.margin_pct,
                    "ok": r.ok,
                }
                for r in frame.itertuples()
            ],
        )
        if result.drive is not None:
            d = result.drive
            row = d.to_frame().iloc[0]
            keys = ("motor", "shaft_speed_rpm", "rms_torque_Nm", "peak_torque_Nm", "limit_torque_Nm",
                    "mean_shaft_power_W", "limit_power_W")  # fmt: skip
            _table("drive", {k: row[k] or "none fits" if k == "motor" else row[k] for k in keys})
            _print_warnings(drive_warnings(d))
        _defaults(study, "check")
        typer.echo(f"wrote {run.folder}")
        if not result.ok:
            names = ", ".join(result.failed)
            raise _fail(f"{len(result.failed)} requirement constraint(s) fail: {names}", EXIT_FAILED)


@app.command()
def sweep(
    study_file: StudyArg,
    out: OutOpt = None,
    workers: WorkersOpt = 1,
    scheduler: SchedulerOpt = None,
    executor: ExecutorOpt = None,
    resume: Annotated[bool, typer.Option("--resume", help="Skip points already in the journal.")] = False,
    cases: Annotated[
        Path | None, typer.Option("--cases", help="CSV of cases: one row per case, dotted keys as headers.")
    ] = None,
    force: ForceOpt = False,
) -> None:
    """Repeat the study over the [sweep] grid (or a cases CSV); write every point and the Pareto front."""
    executor = _sweep_executor(executor, workers, scheduler)
    with _errors():
        from vdesign.batch.executors import make_executor
        from vdesign.batch.sweep import (
            JOURNAL,
            finished_points,
            plan_sweep,
            run_sweep,
            stack_frame,
            write_sweep,
        )
        from vdesign.diagnostics import sweep_warnings
        from vdesign.io import open_run
        from vdesign.study import load_study

        study = load_study(study_file)
        if study.sweep is not None:
            study.sweep.need_points(str(study_file), cases is not None)
        if study.design is not None and study.design.robust != "none":
            raise _fail(f'design.robust: vdesign sweep sizes nominal designs; set robust = "none" for a sweep, or run '
                        f'vdesign design on a point for its {study.design.robust} design')  # fmt: skip
        if scheduler is None and executor in ("local", "dask"):
            workers = _cap_workers(workers)
        _budget(study, "sweep", force, points=_sweep_points(study, cases), workers=workers)
        plan = plan_sweep(study, cases)
        # the folder is locked for the whole sweep: a second sweep into it is refused, not mixed in
        with open_run(out, study.name, "sweep", study) as run:
            folder = run.folder
            journal = run.live(JOURNAL)
            pool = make_executor(executor, workers, scheduler)
            threads = getattr(pool, "threads", None)
            if scheduler is not None and threads is not None and workers > threads:
                typer.echo(f"warning: --workers {workers} is more than the cluster's {threads} threads: it runs "
                           f"{threads} batches at a time", err=True)  # fmt: skip
            try:
                result = _run_with_progress(
                    lambda on_rows: run_sweep(
                        plan.base,
                        plan.name,
                        plan.points,
                        pool,
                        folder,
                        plan.evaluator,
                        resume,
                        plan.objectives,
                        plan.senses,
                        on_rows,
                        plan.chain,
                        source=plan.source,
                    ),  # fmt: skip
                    total=len(plan.points),
                    already=finished_points(plan, folder, resume),
                )
            except KeyboardInterrupt:
                if journal.is_file():
                    typer.echo(f"note: finished points are kept in {journal}: rerun with --resume", err=True)
                raise
            finally:
                pool.close()
            for name in write_sweep(result, plan, run.staging):
                run.file(name)
            extra = {"executor": pool.name, "workers": pool.workers, "points": len(plan.points), "axes": result.axes()}
            _commit(run, extra={**extra, "resumed": result.skipped, "epsilon_anchors": plan.anchors})
        if plan.stack:
            _table("stack on one shaft", stack_frame(result).iloc[0].to_dict())
        _table(f"sweep: {study.name}", {"points": len(plan.points), **result.counts, "resumed": result.skipped})
        typer.echo(f"wrote {folder}")
        _print_warnings(sweep_warnings(result, plan.objectives))
        if result.counts.get("ok", 0) == 0:
            raise _fail("no point of the sweep succeeded (see error_message in sweep.csv)", EXIT_FAILED)


@app.command()
def robust(
    study_file: StudyArg,
    out: OutOpt = None,
    samples: Annotated[
        int | None,
        typer.Option(
            "--samples", "-n", help="Samples [default: [uncertainty] samples, else 1000].", show_default=False
        ),
    ] = None,
    method: Annotated[
        str | None,
        typer.Option(
            "--method", help="mc, lhs or sobol [default: [uncertainty] method, else lhs].", show_default=False
        ),
    ] = None,
    seed: Annotated[
        int | None, typer.Option("--seed", help="Seed [default: [uncertainty] seed, else 0].", show_default=False)
    ] = None,
    verify: Annotated[
        bool, typer.Option("--verify", help="Also run the closed-loop verification of every sample (slow).")
    ] = False,
    workers: WorkersOpt = 1,
    scheduler: SchedulerOpt = None,
    executor: ExecutorOpt = None,
    resume: Annotated[bool, typer.Option("--resume", help="Skip samples already in the journal.")] = False,
    plots: PlotsOpt = True,
    force: ForceOpt = False,
) -> None:
    """Sample the [uncertainty] inputs, check every sampled pump: yield, quantiles and sensitivities."""
    executor = _sweep_executor(executor, workers, scheduler)
    with _errors():
        from vdesign.batch.executors import make_executor
        from vdesign.batch.robust import (
            CONFIDENCE,
            JOURNAL,
            check_options,
            finished_samples,
            plan_robust,
            run_robust,
            write_robust,
        )
        from vdesign.diagnostics import robust_warnings
        from vdesign.io import open_run
        from vdesign.study import load_study

        check_options(samples, method, seed)
        study = load_study(study_file)
        if scheduler is None and executor in ("local", "dask"):
            workers = _cap_workers(workers)
        from vdesign.batch.robust import DEFAULT_SAMPLES

        asked = samples or (study.uncertainty.samples if study.uncertainty is not None else None) or DEFAULT_SAMPLES
        _budget(study, "robust-verify" if verify else "robust", force, points=asked, workers=workers)  # before the plan
        plan = plan_robust(study, samples, method, seed, verify)
        with open_run(out, study.name, "robust", study) as run:
            folder = run.folder
            journal = run.live(JOURNAL)
            already = finished_samples(plan, folder, resume)
            pool = make_executor(executor, workers, scheduler)
            for note in plan.notes:  # what the plan says (samples drawn, indices the count gives), before the work
                typer.echo(f"note: {note}", err=True)
            try:
                result = _run_with_progress(
                    lambda on_rows: run_robust(plan, pool, folder, resume, on_rows), total=len(plan.points),
                    already=already,
                )  # fmt: skip
            except KeyboardInterrupt:
                if journal.is_file():
                    typer.echo(f"note: finished samples are kept in {journal}: rerun with --resume", err=True)
                raise
            finally:
                pool.close()
            for name in write_robust(result, run.staging, plots):
                run.file(name)
            inputs = {
                result.column(i.path): {"key": i.path, "distribution": i.describe(), "nominal_SI": i.nominal}
                for i in plan.spec.inputs
            }
            extra = {
                "executor": pool.name,
                "workers": pool.workers,
                "method": plan.method,
                "samples_asked": plan.asked,
                "samples": len(plan.points),
                "verify": verify,
                "inputs": inputs,
                "defaults_used": list(plan.defaults),
                "inert_inputs": list(plan.inert),
                "yield_interval": f"Clopper-Pearson exact, {CONFIDENCE:.0%} (scipy.stats.binomtest)",
                "sensitivity": "SALib sobol (Saltelli design)" if plan.method == "sobol" else "SALib rbd_fast",
                "sensitivity_notes": result.notes,
                "resumed": result.skipped,
            }
            _commit(run, seed=plan.seed, extra=extra)
        result.warnings, result.defaults_used = robust_warnings(plan), tuple(plan.defaults)
        _print_defaults(result)
        _print_warnings(result)
        for note in result.notes:
            if note not in plan.notes:
                typer.echo(f"note: {note}", err=True)
        _table(f"robust: {study.name}", result.headline())
        table = result.yield_frame()
        weak = table[table["yield_pct"] < 100.0]
        if not weak.empty:
            _table("yield below 100 %", [
                {k: r[k] for k in ("constraint", "passed", "samples", "yield_pct", "ci_low_pct", "ci_high_pct")}
                for r in weak.to_dict("records")
            ])  # fmt: skip
        typer.echo(f"wrote {folder}")
        if result.counts.get("error", 0) == len(result.rows):
            raise _fail("no sample could be evaluated (see error_message in robust.csv)", EXIT_FAILED)


#: Dask address schemes a scheduler listens on (distributed.comm registers these).
_SCHEMES = ("tcp", "tls", "ucx", "inproc")


def _scheduler_address(text: str) -> str:
    """``--scheduler`` checked at once: ``[scheme://]host:port`` with a port in 1..65535, else exit 2."""
    from urllib.parse import urlsplit

    given = text.strip()
    url = given if "://" in given else f"tcp://{given}"
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError as exc:  # a port that is not a number or is above 65535
        raise _fail(f"--scheduler {text!r}: {exc} (expected tcp://host:port, port 1..65535)") from None
    if parts.scheme not in _SCHEMES:
        raise _fail(f"--scheduler {text!r}: unknown scheme {parts.scheme!r} (one of {', '.join(_SCHEMES)})")
    if parts.scheme != "inproc" and (not parts.hostname or port is None or port == 0):
        raise _fail(f"--scheduler {text!r}: expected host:port with a port in 1..65535 (e.g. tcp://127.0.0.1:8786)")
    if parts.path not in ("", "/") or parts.query or parts.fragment or parts.username is not None:
        raise _fail(f"--scheduler {text!r}: expected only scheme://host:port")
    return url


def _sweep_executor(executor: str | None, workers: int, scheduler: str | None) -> str:
    """The executor the sweep flags ask for, checked before any work: conflicting flags are an error."""
    if executor is not None and executor not in ("local", "dask", "serial"):
        raise _fail(f"--executor must be local, dask or serial, got {executor!r}")
    if workers < 1:
        raise _fail(f"--workers must be at least 1, got {workers}")
    if scheduler is None:
        return executor or "local"
    if executor in ("local", "serial"):
        raise _fail(f"--scheduler runs the sweep on a Dask cluster: it contradicts --executor {executor}")
    _scheduler_address(scheduler)
    return "dask"


def _cap_workers(workers: int) -> int:
    """``--workers`` capped at the machine's cores, with one warning line."""
    from vdesign.budget import cap_workers

    capped, warning = cap_workers(workers)
    if warning:
        typer.echo(f"warning: {warning}", err=True)
    return capped


def _sweep_points(study: Any, cases: Path | None) -> int:
    """Points of the sweep counted before its schedule is built: cases rows, epsilon count or grid size."""
    from vdesign.budget import count_rows, grid_size

    spec = study.sweep
    path = cases
    if path is None and spec is not None and spec.cases:
        path = (Path(study.source).parent if study.source else Path(".")) / spec.cases
    if path is not None:
        return count_rows(path) if path.is_file() else 1  # a missing file is reported by the schedule
    if spec is None:
        return 1
    return spec.epsilon + 2 if spec.epsilon is not None else grid_size(spec.axes)


def _run_with_progress(job: Any, total: int, already: int = 0) -> Any:
    """Run ``job(on_rows)`` under a rich progress bar counting ok / infeasible / error rows, with an ETA."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    counts = {"ok": 0, "infeasible": 0, "error": 0}
    columns = (
        TextColumn("[progress.description]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[status]}"),
        TimeRemainingColumn(),
    )
    terminal = sys.stderr.isatty()
    log = _ProgressLog(total, already)
    with Progress(*columns, transient=False, disable=not terminal) as progress:
        task = progress.add_task("points", total=total, completed=already, status="")

        def on_rows(rows: list[dict[str, Any]]) -> None:
            for row in rows:
                counts[row["status"]] = counts.get(row["status"], 0) + 1
            status = " ".join(f"{k} {v}" for k, v in counts.items())
            progress.update(task, advance=len(rows), status=status)
            if not terminal:
                log.advance(len(rows), status)

        return job(on_rows)


class _ProgressLog:
    """Progress without a terminal (a log file, CI): one line on stderr per ``step_pct`` of the points."""

    def __init__(self, total: int, already: int = 0, step_pct: float = 10.0) -> None:
        import time

        self.total, self.done, self.step = max(total, 1), already, step_pct
        self.next = (int(100.0 * already / self.total // step_pct) + 1) * step_pct
        self.start, self.already = time.monotonic(), already

    def advance(self, n: int, status: str) -> None:
        import time

        self.done += n
        pct = 100.0 * self.done / self.total
        if pct + 1e-9 < self.next and self.done < self.total:
            return
        while self.next <= pct + 1e-9:
            self.next += self.step
        elapsed = time.monotonic() - self.start
        rate = (self.done - self.already) / elapsed if elapsed > 0 else 0.0
        eta = f", about {(self.total - self.done) / rate:.0f} s left" if rate > 0 and self.done < self.total else ""
        typer.echo(f"points {self.done}/{self.total} ({pct:.0f} %): {status}; {elapsed:.0f} s{eta}", err=True)


@app.command()
def identify(
    data: Annotated[Path, typer.Argument(help="Log CSV with a time_s column.", show_default=False)],
    method: Annotated[str, typer.Option("--method", "-m", help="pem (gray box) or subspace (black box).")] = "pem",
    study_file: Annotated[
        Path | None, typer.Option("--study", help="Study with the rig's known values and guesses (pem).")
    ] = None,
    order: Annotated[str, typer.Option("--order", help="Model order for subspace, or auto.")] = "auto",
    inputs: Annotated[str | None, typer.Option("--inputs", help="Input columns, comma separated.")] = None,
    outputs: Annotated[str | None, typer.Option("--outputs", help="Output columns, comma separated.")] = None,
    integrating: Annotated[
        bool, typer.Option("--integrating", help="subspace: the plant integrates; keep orders with poles at |z| >= 1.")
    ] = False,
    out: OutOpt = None,
    plots: PlotsOpt = True,
    force: ForceOpt = False,
) -> None:
    """Identify a plant from a rig log: model.toml (a study can use it), fit.csv, measured vs model plot."""
    if method not in ("pem", "subspace"):
        raise _fail(f"--method must be pem or subspace, got {method!r}")
    if order != "auto" and not (order.isascii() and order.isdigit() and len(order) <= 9 and int(order) >= 1):
        raise _fail(f"--order must be a whole number >= 1 or auto, got {order!r}")
    # a flag the method does not read would change nothing (and the manifest would name a study not used)
    unread = {"pem": [("--order", order != "auto"), ("--integrating", integrating)],
              "subspace": [("--study", study_file is not None)]}[method]  # fmt: skip
    for flag, given in unread:
        if given:
            other = "subspace" if method == "pem" else "pem"
            raise _fail(f"{flag} is read by --method {other} only: --method {method} does not use it (leave it out)")
    with _errors():
        from vdesign.io import atomic_write_text, open_run, write_csv
        from vdesign.study import load_study
        from vdesign.sysid import run_identify

        study = load_study(study_file) if study_file is not None else None
        from vdesign.budget import check, estimate_identify

        work = estimate_identify(data, method, study)
        check(work, force)
        if force and work.problems():
            typer.echo(f"warning: --force: {'; '.join(work.problems())}", err=True)
        with open_run(out, data.stem, f"identify --method {method}", study) as run:
            result = run_identify(
                data,
                method,
                study,
                order=int(order) if order.isdigit() else "auto",
                inputs=_columns_option("--inputs", inputs),
                outputs=_columns_option("--outputs", outputs),
                integrating=integrating,
            )
            failures = result.failures()
            if not failures:  # a failed fit is no model: its evidence (fit.csv, fit.png) is written, no model.toml
                atomic_write_text(run.file("model.toml"), result.model_toml())
            write_csv(result.fit_frame(), run.file("fit.csv"))
            if plots:
                result.plot(run.file("fit.png"))
            _commit(run, extra={"data": str(data)} | ({"failures": list(failures)} if failures else {}))
        _table(f"identify ({method}): {data.name}", result.headline())
        typer.echo(f"wrote {run.folder}")
        if failures:
            raise _fail(f"the fit failed, model.toml not written: {'; '.join(failures)}", EXIT_FAILED)


def _columns_option(flag: str, text: str | None) -> list[str] | None:
    """A comma-separated column list as given; an empty name (``--inputs ""``, ``a,,b``) names no column."""
    if text is None:
        return None
    names = [c.strip() for c in text.split(",")]
    if not all(names):
        raise _fail(f"{flag} {text!r}: an empty column name (give the log's columns, comma separated)")
    return names


@app.command()
def export(
    study_file: StudyArg,
    out: OutOpt = None,
    fmt: Annotated[str, typer.Option("--format", "-f", help="Drawing format: dxf.")] = "dxf",
) -> None:
    """Outline drawings of the study's vane pump (stator ring, rotor with slots, vane, port plate), 1:1 in mm."""
    if fmt != "dxf":
        raise _fail(f"--format must be dxf, got {fmt!r}")
    with _errors():
        from vdesign import glossary
        from vdesign.drawing import part_geometry, write_dxf
        from vdesign.io import open_run
        from vdesign.study import load_study

        study = load_study(study_file)
        geometry = part_geometry(study)  # bad geometry fails before the folder is made
        with open_run(out, study.name, "export", study) as run:
            write_dxf(study, run.file("pump.dxf"))
            _commit(run, extra={"format": fmt})
        _table(f"export: {study.name}", {
            "stator_radius_mm": glossary.to_unit(geometry.R, "_mm"),
            "rotor_radius_mm": glossary.to_unit(geometry.r, "_mm"),
            "slot_width_mm": glossary.to_unit(geometry.slot_width, "_mm"),
            "slot_depth_mm": glossary.to_unit(geometry.slot_depth, "_mm"),
            "vane_count": geometry.N,
        })  # fmt: skip
        typer.echo(f"wrote {run.folder / 'pump.dxf'}")


@app.command()
def report(
    outdir: Annotated[Path, typer.Argument(help="An output folder of a vdesign run.", show_default=False)],
) -> None:
    """Render a run's tables and plots into one HTML page (report.html in the folder)."""
    with _errors():
        from vdesign.htmlreport import render_report
        from vdesign.io import settle_folder

        for note in settle_folder(outdir):  # a commit a killed run left: the page shows whole runs
            typer.echo(f"note: {note}", err=True)
        path = render_report(outdir)
        typer.echo(f"wrote {path}")


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
