"""The ``vdesign`` command line: each command parses, calls one library function, prints, writes files.

Every command takes a study file and ``-o/--out DIR`` (default ``out/<study-name>/``), prints a short table,
writes CSV files plus ``manifest.json``, and exits non-zero with a one-line message naming the cause on bad
input. Heavy libraries are imported inside the commands so that ``vdesign --help`` stays fast.
"""

from __future__ import annotations

import os
import shutil
import sys
from collections.abc import Iterator
from contextlib import contextmanager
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
OutOpt = Annotated[
    Path | None,
    typer.Option("-o", "--out", help="Output folder [default: out/<study-name>/].", show_default=False),
]

EXIT_INPUT = 2  # bad input: study, flag, geometry, data
EXIT_FAILED = 1  # the run completed but a requirement or check failed
EXIT_INTERNAL = 3  # a bug: reported in one line; VDESIGN_DEBUG=1 shows the traceback


def _fail(message: str, code: int = EXIT_INPUT) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code)


@contextmanager
def _errors() -> Iterator[None]:
    """Turn the library's input errors into one line and a non-zero exit; never a traceback."""
    from vdesign.io import OutputError
    from vdesign.study import StudyError
    from vdesign.units import UnitError

    try:
        yield
    except typer.Exit:
        raise
    except (StudyError, UnitError, OutputError) as exc:
        raise _fail(str(exc)) from None
    except ValueError as exc:  # GeometryError, DataError and other validated input problems
        raise _fail(str(exc)) from None
    except KeyboardInterrupt:
        raise _fail("interrupted", 130) from None
    except Exception as exc:  # noqa: BLE001 - the contract: one line, no traceback
        if os.environ.get("VDESIGN_DEBUG"):
            raise
        raise _fail(
            f"internal error: {type(exc).__name__}: {exc} (set VDESIGN_DEBUG=1 for the traceback)",
            EXIT_INTERNAL,
        ) from None


def _budget(study: Any, command: str, force: bool, points: int = 1, workers: int = 1) -> None:
    """The work estimate of :mod:`vdesign.budget`, before any work: exit 2 above a limit unless ``--force``."""
    from vdesign.budget import check, estimate

    work = estimate(study, command, points=points, workers=workers)
    check(work, force)
    if force and work.problems():
        typer.echo(f"warning: --force: {'; '.join(work.problems())}", err=True)


def _defaults(study: Any, *sections: str) -> None:
    """One line naming the stated-rule defaults the run took because the study left the keys out."""
    from vdesign.study import defaults_used

    used = defaults_used(study, sections)
    if used:
        typer.echo(f"defaults used: {'; '.join(used)}")


def _table(title: str, rows: dict[str, Any] | list[dict[str, Any]]) -> None:
    """Print a short rich table: a mapping as name/value rows, a list of mappings as columns."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title, title_justify="left")
    records = [rows] if isinstance(rows, dict) else rows
    if isinstance(rows, dict):
        table.add_column("quantity")
        table.add_column("value", justify="right")
        for key, value in rows.items():
            table.add_row(key, _fmt(value))
    else:
        for key in records[0]:
            table.add_column(str(key), justify="right")
        for record in records:
            table.add_row(*(_fmt(v) for v in record.values()))
    Console(width=120).print(table)


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _templates_dir() -> Path:
    return Path(__file__).resolve().parent.parent / "templates"


def _template_names() -> list[str]:
    return sorted(p.stem for p in _templates_dir().glob("*.toml"))


# --------------------------------------------------------------------------------------------------- commands
@app.command()
def init(
    path: Annotated[Path, typer.Argument(help="Where to write the new study file.", show_default=False)],
    template: Annotated[str, typer.Option("--template", "-t", help="Template name (see templates/).")] = "prototype",
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing file.")] = False,
) -> None:
    """Write a commented study file from a template."""
    source = _templates_dir() / f"{template}.toml"
    if not source.is_file():
        raise _fail(f"unknown template {template!r} (templates: {', '.join(_template_names())})")
    if path.exists() and not force:
        raise _fail(f"{path} exists (use --force to overwrite)")
    with _errors():
        path.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, path)
    typer.echo(f"wrote {path} from template {template!r}")


@app.command()
def pump(study_file: StudyArg, out: OutOpt = None) -> None:
    """Pump characteristics: summary, flow curve versus stator offset, flow ripple."""
    with _errors():
        from vdesign.io import output_dir, write_csv, write_manifest
        from vdesign.pump_report import pump_report
        from vdesign.study import load_study

        study = load_study(study_file)
        report = pump_report(study)
        folder = output_dir(out, study.name)
        files = {
            "pump_summary.csv": report.summary,
            "pump_curve.csv": report.curve,
            "pump_ripple.csv": report.ripple,
        }
        for name, frame in files.items():
            write_csv(frame, folder / name)
        report.plot(folder / "pump_curve.png")
        write_manifest(folder, "pump", study, [*files, "pump_curve.png"])
        _table(f"pump: {study.name}", report.headline())
        typer.echo(f"wrote {folder}")


@app.command()
def simulate(study_file: StudyArg, out: OutOpt = None, force: ForceOpt = False) -> None:
    """Closed-loop simulation on the study's trajectory: a row per control sample, tracking summary, plot."""
    with _errors():
        from vdesign.io import output_dir, write_csv, write_manifest
        from vdesign.simulate import plot_tracking, run_study
        from vdesign.study import load_study

        study = load_study(study_file)
        _budget(study, "simulate", force)
        folder = output_dir(out, study.name)
        result = run_study(study)
        summary = result.summary()
        write_csv(result.to_frame(), folder / "trajectory.csv")
        # wall time varies run to run: it goes to the manifest, so equal studies give equal CSV bytes
        write_csv(summary.to_frame().drop(columns=["wall_time_s"]), folder / "summary.csv")
        plot_tracking(result, folder / "tracking.png")
        files = ["trajectory.csv", "summary.csv", "tracking.png"]
        if study.controller is not None and study.controller.type == "lqg":
            from vdesign.assemble import lqg_loop_report

            loop, plot_loop = lqg_loop_report(study)
            write_csv(loop, folder / "loop.csv")
            plot_loop(folder / "bode.png")
            files += ["loop.csv", "bode.png"]
        write_manifest(
            folder,
            "simulate",
            study,
            files,
            solver_options={
                "integrator": study.simulation.integrator,
                "control_rate_Hz": study.simulation.control_rate,
            },
            seed=study.trajectory.seed,
            extra={"wall_time_s": summary.wall_time_s},
        )
        _table(f"simulate: {study.name}", summary.to_frame().iloc[0].to_dict())
        _defaults(study, "load", "cylinder", "stator", "simulation")
        typer.echo(f"wrote {folder}")
        for warning in _simulation_warnings(summary):
            typer.echo(f"warning: {warning}", err=True)
        if not result.ok:
            raise _fail(f"simulation {result.status}: {result.message}", EXIT_FAILED)


def _simulation_warnings(summary: Any) -> list[str]:
    """What a completed run's numbers say the user should look at (the run itself is ok)."""
    warnings = []
    if summary.cavitation_pct > 1.0:
        warnings.append(
            f"a chamber is at the vapour pressure in {summary.cavitation_pct:.3g} % of samples: the cylinder does "
            "not follow the pump (raise cylinder.precharge)"
        )
    if summary.saturated_pct > 50.0:
        warnings.append(
            f"the stator command is saturated in {summary.saturated_pct:.3g} % of samples: the duty needs more "
            "flow than the pump gives (larger pump, smaller amplitude or frequency)"
        )
    return warnings


@app.command()
def efficiency(study_file: StudyArg, out: OutOpt = None, force: ForceOpt = False) -> None:
    """Pump-controlled versus valve-controlled energy per frequency of [efficiency] (as thesis Fig 5-3)."""
    with _errors():
        from vdesign.efficiency import run_efficiency
        from vdesign.io import output_dir, write_csv, write_manifest
        from vdesign.study import load_study

        study = load_study(study_file)
        _budget(study, "efficiency", force)
        folder = output_dir(out, study.name)
        result = run_efficiency(study)
        frame = result.to_frame()
        write_csv(frame, folder / "efficiency.csv")
        result.plot(folder / "efficiency.png")
        write_manifest(folder, "efficiency", study, ["efficiency.csv", "efficiency.png"])
        columns = ("frequency_Hz", "pump_efficiency_pct", "valve_efficiency_pct", "pump_energy_in_J",
                   "valve_energy_in_J", "work_out_J", "pump_status", "valve_status")  # fmt: skip
        _table(
            f"efficiency: {study.name} ({result.mass:g} kg)", [{c: r[c] for c in columns} for _, r in frame.iterrows()]
        )
        _defaults(study, "load", "cylinder", "stator", "simulation")
        typer.echo(f"wrote {folder}")
        if not result.ok:
            failed = [
                f"{r.frequency_Hz:g} Hz {system}: {getattr(r, f'{system}_message') or getattr(r, f'{system}_status')}"
                for r in frame.itertuples()
                for system in ("pump", "valve")
                if getattr(r, f"{system}_status") != "ok"
            ]
            raise _fail(f"{len(failed)} run(s) not ok: {'; '.join(failed)}", EXIT_FAILED)


@app.command()
def design(study_file: StudyArg, out: OutOpt = None, force: ForceOpt = False) -> None:
    """Size a vane pump to the study's [requirements]: a row per vane count, the best as a study, verified."""
    with _errors():
        from vdesign.design import run_design, run_verification, write_best_study
        from vdesign.design.solve import InfeasibleRequirement
        from vdesign.io import output_dir, write_csv, write_manifest
        from vdesign.study import load_study

        study = load_study(study_file)
        _budget(study, "design", force)
        folder = output_dir(out, study.name)
        try:
            result = run_design(study)
        except InfeasibleRequirement as exc:
            raise _fail(str(exc), EXIT_FAILED) from None
        write_csv(result.to_frame(), folder / "design.csv")
        write_csv(result.sensitivity_frame(), folder / "sensitivity.csv")
        write_best_study(result, study, folder / "design_best.toml")
        verification = run_verification(result, study)
        write_csv(verification.to_frame(), folder / "verify.csv")
        result.plot(folder / "design.png", study.name)
        files = ["design.csv", "sensitivity.csv", "design_best.toml", "verify.csv", "design.png"]
        write_manifest(folder, "design", study, files, solver_options=result.solver_options)
        best = result.best
        _table(f"design: {study.name} (best of {len(result.rows)} vane counts)", result.headline())
        _table("verification", verification.headline())
        _defaults(study, "load", "cylinder", "stator", "simulation", "requirements")
        typer.echo(f"wrote {folder}")
        if best is None or not verification.passed:
            raise _fail(f"the chosen design failed verification: {verification.failure_reason()}", EXIT_FAILED)


@app.command()
def check(study_file: StudyArg, out: OutOpt = None) -> None:
    """Check the study's [pump] against its [requirements]: value, limit, margin and ok per constraint."""
    with _errors():
        from vdesign.design import run_check
        from vdesign.io import output_dir, write_csv, write_manifest
        from vdesign.study import load_study

        study = load_study(study_file)
        result = run_check(study)
        folder = output_dir(out, study.name)
        frame = result.to_frame()
        write_csv(frame, folder / "check.csv")
        result.plot(folder / "check.png", study.name)
        write_manifest(folder, "check", study, ["check.csv", "check.png"])
        _table(
            f"check: {study.name}",
            [
                {"constraint": r.constraint, "value": r.value, "limit": r.limit, "unit": r.unit, "ok": r.ok}
                for r in frame.itertuples()
            ],
        )
        _defaults(study, "requirements")
        typer.echo(f"wrote {folder}")
        if not result.ok:
            names = ", ".join(result.failed)
            raise _fail(f"{len(result.failed)} requirement constraint(s) fail: {names}", EXIT_FAILED)


@app.command()
def sweep(
    study_file: StudyArg,
    out: OutOpt = None,
    workers: Annotated[int, typer.Option("--workers", "-w", help="Parallel worker processes.")] = 1,
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Dask scheduler address (tcp://host:port).", show_default=False)
    ] = None,
    executor: Annotated[str, typer.Option("--executor", help="local (process pool), dask (LocalCluster), serial.")] = (
        "local"
    ),
    resume: Annotated[bool, typer.Option("--resume", help="Skip points already in the journal.")] = False,
    cases: Annotated[
        Path | None, typer.Option("--cases", help="CSV of cases: one row per case, dotted keys as headers.")
    ] = None,
    force: ForceOpt = False,
) -> None:
    """Repeat the study over the [sweep] grid (or a cases CSV); write every point and the Pareto front."""
    with _errors():
        from vdesign.design.sweep import finished_points, plan_sweep, run_sweep, stack_frame, write_sweep
        from vdesign.executors import make_executor
        from vdesign.io import output_dir, write_manifest
        from vdesign.study import load_study

        study = load_study(study_file)
        if scheduler is None and executor in ("local", "dask"):
            workers = _cap_workers(workers)
        _budget(study, "sweep", force, points=_sweep_points(study, cases), workers=workers)
        plan = plan_sweep(study, cases)
        folder = output_dir(out, study.name)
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
                ),  # fmt: skip
                total=len(plan.points),
                already=finished_points(plan, folder, resume),
            )
        finally:
            pool.close()
        files = write_sweep(result, plan, folder)
        extra = {"executor": pool.name, "workers": pool.workers, "points": len(plan.points), "resumed": result.skipped}
        write_manifest(folder, "sweep", study, files, extra={**extra, "epsilon_anchors": plan.anchors})
        if plan.stack:
            _table("stack on one shaft", stack_frame(result).iloc[0].to_dict())
        _table(f"sweep: {study.name}", {"points": len(plan.points), **result.counts, "resumed": result.skipped})
        typer.echo(f"wrote {folder}")
        if result.counts.get("ok", 0) == 0:
            raise _fail("no point of the sweep succeeded (see error_message in sweep.csv)", EXIT_FAILED)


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
    with Progress(*columns, transient=False, disable=not sys.stderr.isatty()) as progress:
        task = progress.add_task("points", total=total, completed=already, status="")

        def on_rows(rows: list[dict[str, Any]]) -> None:
            for row in rows:
                counts[row["status"]] = counts.get(row["status"], 0) + 1
            status = " ".join(f"{k} {v}" for k, v in counts.items())
            progress.update(task, advance=len(rows), status=status)

        return job(on_rows)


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
) -> None:
    """Identify a plant from a rig log: model.toml (a study can use it), fit.csv, measured vs model plot."""
    if method not in ("pem", "subspace"):
        raise _fail(f"--method must be pem or subspace, got {method!r}")
    if order != "auto" and not order.isdigit():
        raise _fail(f"--order must be a whole number or auto, got {order!r}")
    with _errors():
        from vdesign.identify import run_identify
        from vdesign.io import atomic_write_text, output_dir, write_csv, write_manifest
        from vdesign.study import load_study

        study = load_study(study_file) if study_file is not None else None
        folder = output_dir(out, data.stem)
        result = run_identify(
            data,
            method,
            study,
            order=int(order) if order.isdigit() else "auto",
            inputs=[c.strip() for c in inputs.split(",")] if inputs else None,
            outputs=[c.strip() for c in outputs.split(",")] if outputs else None,
            integrating=integrating,
        )
        atomic_write_text(folder / "model.toml", result.model_toml())
        write_csv(result.fit_frame(), folder / "fit.csv")
        result.plot(folder / "fit.png")
        write_manifest(folder, f"identify --method {method}", study, ["model.toml", "fit.csv", "fit.png"],
                       extra={"data": str(data)})  # fmt: skip
        _table(f"identify ({method}): {data.name}", result.headline())
        typer.echo(f"wrote {folder}")


@app.command()
def report(
    outdir: Annotated[Path, typer.Argument(help="An output folder of a vdesign run.", show_default=False)],
) -> None:
    """Render a run's tables and plots into one HTML page (report.html in the folder)."""
    with _errors():
        from vdesign.report import render_report

        path = render_report(outdir)
        typer.echo(f"wrote {path}")


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
