"""Bounded work: an estimate of what a study asks for, checked before any work starts.

Every command that integrates or optimises first calls :func:`estimate` and :func:`check`: a study whose
estimate exceeds a limit below stops with exit 2 and one line naming the quantity, its estimate, the limit and
the keys that set it; ``--force`` runs it anyway. The estimate counts

- **integrator work**: control samples x integrator substeps x states, for every closed-loop run the command
  makes (``simulate`` one; ``efficiency`` three per frequency; ``design`` one verification); at least
  ``[simulation] substeps`` per sample (the simulator may take more on a stiff plant, never fewer);
- **memory of the trajectory arrays**: samples x recorded columns x bytes, for the longest single run;
- **optimisation work**: vane counts x (starts + 1) IPOPT solves per design;
- **points** of a sweep, counted from its axes before the grid is built, times the work of one point;
- **integrator sub-steps** as the simulator will take them: the RK4 rule raises ``[simulation] substeps`` on a
  stiff plant (a 1e-9 kg load asks for 4e8 a sample), found from the plant's Jacobian before any loop is built
  (:func:`vdesign.closedloop.predicted_substeps`);
- **load-profile segments**: each is a term of the plant's right-hand side, evaluated at every RK4 stage, and
  a part of the compiled loop's build;
- **samples of** ``vdesign robust``: a check of each, with ``--verify`` a closed-loop verification of each;
- **log samples of** ``vdesign identify``: the Hankel matrices of subspace identification, the simulations of
  prediction-error identification.

The limits are for the machine this tool is developed on, named so that a larger one can change them: 24 GiB of
memory and 2 cores, shared by up to 8 runs at once.

Examples
--------
>>> from vdesign.study import parse_study
>>> s = parse_study({"trajectory": {"duration": "10 s"}, "simulation": {"control_rate": "1 kHz"}})
>>> e = estimate(s, "simulate")
>>> e.samples, e.state_steps
(10000, 80000)
>>> check(e, force=False)  # well inside every limit
>>> huge = estimate(parse_study({"trajectory": {"duration": "1e5 s"}}), "simulate")
>>> try:
...     check(huge, force=False)
... except BudgetError as exc:
...     print(str(exc)[:82])
simulate asks for 1e+08 control samples in one run = 143 GiB of trajectory arrays,
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vdesign.errors import VdesignError

__all__ = [
    "BudgetError",
    "Estimate",
    "check",
    "estimate",
    "grid_size",
    "cap_workers",
    "count_rows",
    "MACHINE_MEMORY",
    "MACHINE_CORES",
    "MAX_MEMORY",
    "MAX_SECONDS",
    "MAX_POINTS",
    "estimate_identify",
]

#: Memory of the machine [bytes]: 24 GiB.
MACHINE_MEMORY = 24 * 2**30
#: Cores of the machine: 2.
MACHINE_CORES = 2
#: Runs sharing the machine at once (several users or jobs on one machine).
SHARED_BY = 8
#: Largest trajectory arrays of one run [bytes]: 2 GiB, a run's share of the machine (24 GiB / 8 runs = 3 GiB)
#: less 1 GiB for the interpreter, CasADi and pandas.
MAX_MEMORY = 2 * 2**30
#: Longest estimated serial wall time of a command [s]: half an hour holds one of the 2 shared cores for as long
#: as a person waits for a run at the terminal; longer runs are asked for with ``--force``.
MAX_SECONDS = 1800.0
#: Most points of a sweep: every point is a journal line and a ``sweep.csv`` row (about 1 kB each) and one
#: schedule entry in memory; 100 000 points are 0.2 GB, and even the fastest evaluator (``pump``, about 20 ms a
#: point) holds both cores for 17 minutes.
MAX_POINTS = 100_000

#: Integrator state-steps per second on one core: measured 6.7e5 (``studies/smc_1hz.toml``: 5000 samples x 2
#: substeps x 4 states in 0.06 s, ``rk``) and 3e5 (a design's verification at 1 MHz, 1e6 samples x 2 x 6 in
#: 40 s on the shared machine); the lower, rounded down.
STATE_STEPS_PER_SECOND = 2.5e5
#: Wall time of one IPOPT solve (one vane count, one start) [s]: measured 0.04 s on
#: ``studies/prototype_design.toml`` (40 solves in 1.6 s), times 2.5 for requirements that take more iterations.
SOLVE_SECONDS = 0.1
#: Wall time of one ``evaluate = "pump"`` sweep point [s]: a pump build and its summary, measured 5 ms, rounded up.
PUMP_POINT_SECONDS = 0.02
#: Recorded columns of a run, an upper bound: the pump-cylinder plant with the SMC records 24 (states, inputs,
#: reference, pressures and power terms); 64 leaves room for a wider plant or controller.
RECORD_COLUMNS = 64
#: Copies of the record a run holds at once: the integrator's array, the padded result and the DataFrame.
RECORD_COPIES = 3
#: States of each plant model (the statespace plant's order is read from its matrices), plus 2 for a
#: second-order stator actuator.
PLANT_STATES = {"pump-cylinder": 4, "valve-cylinder": 6, "linear": 2}
#: Wall time of one ``vdesign check`` of a sampled study [s]: measured 0.15 s of CPU a sample (60 samples of
#: ``studies/robust_prototype.toml`` in 9.9 s), rounded up.
CHECK_SECONDS = 0.2
#: One load-profile segment in one evaluation of the plant's right-hand side [s]: measured on
#: ``studies/smc_1hz.toml`` with a 1000-point time profile, interpreted (``VDESIGN_COMPILE=never``): 20 s more
#: than without it over 5000 samples x 2 sub-steps x 4 RK4 stages x 1000 segments.
PROFILE_SEGMENT_SECONDS = 5e-7
#: Building the compiled loop, per load-profile segment [s] and [bytes]: measured 158 s and 1.7 GB for the same
#: 1000-point profile (the C compiler of the generated loop).
PROFILE_BUILD_SECONDS = 0.15
PROFILE_BUILD_BYTES = 1.7e6
#: Subspace identification per log sample and squared Hankel row [s], and copies of the Hankel matrices held at
#: once: measured 15 s and 215 MB for 1e5 samples of one input and one output (80 rows), rounded up.
SUBSPACE_SECONDS = 2.5e-8
SUBSPACE_COPIES = 4
#: Prediction-error identification per log sample [s] and [bytes]: measured 1.5 s and 11 MB more for 42 500 than
#: for 8500 samples of the thesis rig (``tests/test_pem.py``'s log, the fit's up to 100 simulations), rounded up.
PEM_SAMPLE_SECONDS = 1e-4
PEM_SAMPLE_BYTES = 1e3
#: Closed-loop duration of a design's verification (:func:`vdesign.sizing.verify.best_study`): 5 duty cycles,
#: at least 1 s.
VERIFY_CYCLES = 5.0


class BudgetError(VdesignError):
    """A study that asks for more work than a limit of this module; one line, ``--force`` lifts it."""


@dataclass(frozen=True)
class Estimate:
    """What a command will do with a study, counted before it starts.

    Attributes
    ----------
    command : str
        ``simulate``, ``efficiency``, ``design`` or ``sweep``.
    samples : int
        Control samples over every closed-loop run of the command (of one point, for a sweep).
    state_steps : int
        Samples x substeps x states over those runs.
    longest : int
        Control samples of the longest single run (sets the memory).
    states : int
        States of the integrated system (plant, stator, input delay line).
    substeps : int
        Integrator steps per control sample (the study's lower bound).
    solves : int
        IPOPT solves (vane counts x (starts + 1)), 0 without a design.
    points : int
        Sweep points (1 for the other commands).
    workers : int
        Worker processes the points are shared by.
    keys : str
        The study keys that set the samples, for the message.
    point_seconds : float
        Wall time of a point beyond its integration and solves [s] (checks, profile segments, identification).
    build_bytes : float
        Memory beyond the trajectory arrays [bytes]: the compiled loop of a load profile, Hankel matrices.
    what : str
        What ``point_seconds`` and ``build_bytes`` are, for the message.
    """

    command: str
    samples: int
    state_steps: int
    longest: int
    states: int
    substeps: int
    solves: int = 0
    points: int = 1
    workers: int = 1
    keys: str = ""
    point_seconds: float = 0.0
    build_bytes: float = 0.0
    what: str = ""

    @property
    def memory(self) -> float:
        """Trajectory arrays of the longest run and what building its loop or matrices holds [bytes]."""
        return float(self.longest) * RECORD_COLUMNS * 8 * RECORD_COPIES + self.build_bytes

    @property
    def seconds(self) -> float:
        """Estimated wall time [s]: per point the integration and solves, points shared by the workers."""
        per_point = self.state_steps / STATE_STEPS_PER_SECOND + self.solves * SOLVE_SECONDS + self.point_seconds
        return per_point * self.points / max(1, min(self.workers, MACHINE_CORES))

    def problems(self) -> list[str]:
        """One phrase per limit the estimate exceeds (empty when the work is inside every limit)."""
        found = []
        robust = self.command.startswith("robust")
        unit = "samples" if robust else "points"
        if self.points > MAX_POINTS:
            where = "--samples or [uncertainty] samples" if robust else "sweep.axes or the cases"
            found.append(f"{self.points:.4g} {'samples' if robust else 'sweep points'}, above the limit "
                         f"{MAX_POINTS} ({where})")  # fmt: skip
        if self.memory > MAX_MEMORY:
            held = f"{self.longest:.4g} control samples in one run" if self.longest else ""
            if self.build_bytes:
                held += (" and " if held else "") + self.what
            memory = "memory" if self.build_bytes else "trajectory arrays"
            found.append(
                f"{held} = {self.memory / 2**30:.3g} GiB of {memory}, above the limit {MAX_MEMORY / 2**30:g} GiB "
                f"({self.keys})"
            )
        if self.seconds > MAX_SECONDS:
            parts = []
            if self.state_steps:
                parts.append(
                    f"{self.samples:.4g} control samples x {self.substeps} substeps x {self.states} states = "
                    f"{self.state_steps:.4g} integrator state-steps"
                )
            if self.solves:
                parts.append(f"{self.solves} IPOPT solves")
            if self.point_seconds:
                parts.append(f"{self.point_seconds:.3g} s of {self.what or 'evaluation'}")
            what = " and ".join(parts)
            if self.points > 1:
                what += (f" per {unit[:-1]}, x {self.points:.4g} {unit} on {min(self.workers, MACHINE_CORES)} "
                         "worker(s)")  # fmt: skip
            found.append(
                f"{what}: about {_duration(self.seconds)}, above the limit {_duration(MAX_SECONDS)} ({self.keys})"
            )
        return found


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.3g} h"
    return f"{seconds / 86400:.3g} days"


def _states(study: Any) -> int:
    """States integrated for the study's plant: the model's, a second-order stator's 2, one per delay sample."""
    plant = study.plant
    if plant.type == "statespace":
        matrix = plant.A
        if matrix is None and plant.model is not None:
            path = Path(plant.model)
            if not path.is_absolute() and study.source:
                path = Path(study.source).parent / path
            try:  # a regular file only: a FIFO would block the read (the plant builder names it)
                matrix = tomllib.loads(path.read_text(encoding="utf-8")).get("A") if path.is_file() else None
            except (OSError, ValueError, RecursionError):  # not text, not TOML, nested too deep
                matrix = None  # the plant builder reports the file; the estimate takes a 10th-order model
        n = len(matrix) if isinstance(matrix, list) else 10
    else:
        n = PLANT_STATES.get(plant.type, 6)
        if study.stator.model == "second-order":
            n += 2
    delay = max(float(plant.delay or 0.0), float(getattr(study.controller, "model_delay", None) or 0.0))
    return n + int(math.ceil(delay * study.simulation.control_rate))


def _samples(duration: float, rate: float) -> int:
    return max(1, int(round(duration * rate)))


def _substeps(study: Any, samples: int, states: int) -> int:
    """RK4 sub-steps a sample the simulator will take on the study's own plant (its stiffness rule), or
    ``[simulation] substeps`` when the study describes no plant that can be run yet (a design's) or when that
    count alone already exceeds a limit (the plant is then not built: its checks sample the whole reference)."""
    from vdesign.study import StudyError

    given = int(study.simulation.substeps)
    if float(samples) * RECORD_COLUMNS * 8 * RECORD_COPIES > MAX_MEMORY:
        return given
    if samples * given * states / STATE_STEPS_PER_SECOND > MAX_SECONDS:
        return given
    try:
        from vdesign.assemble import plant_from_study
        from vdesign.closedloop import predicted_substeps

        plant, params = plant_from_study(study)  # the plant only: no controller synthesis, no reference
        sim = study.simulation
        return predicted_substeps(plant, params, float(sim.control_rate), given, sim.integrator)
    except (StudyError, ValueError):  # the command reports the study's own error where it runs it
        return int(study.simulation.substeps)


def _profile_points(study: Any) -> int:
    """Segments of the study's load profiles: the lists' points and the data rows of the files (counted, not read)."""
    total = 0
    for prof in study.load.profile:
        if prof.file is None:
            total += len(prof.time or prof.position or ())
            continue
        path = Path(prof.file)
        if not path.is_absolute() and study.source:
            path = Path(study.source).parent / path
        try:
            total += count_rows(path) if path.is_file() else 0
        except OSError:  # unreadable: the profile reader names the file
            continue
    return total


def _segments(study: Any) -> str:
    return f"{_profile_points(study)} load-profile segments"


def _profile_work(study: Any, samples: int, substeps: int) -> tuple[float, float]:
    """Wall time [s] and build memory [bytes] of the study's load-profile segments over ``samples``."""
    from vdesign.closedloop import COMPILE_SAMPLES

    points = _profile_points(study)
    if not points:
        return 0.0, 0.0
    seconds = points * samples * 4 * substeps * PROFILE_SEGMENT_SECONDS
    compiled = samples >= COMPILE_SAMPLES and os.environ.get("VDESIGN_COMPILE", "auto").strip().lower() != "never"
    if compiled:
        return seconds + points * PROFILE_BUILD_SECONDS, points * PROFILE_BUILD_BYTES
    return seconds, 0.0


def estimate(study: Any, command: str, points: int = 1, workers: int = 1) -> Estimate:
    """The work ``command`` will do on ``study`` (module docstring); nothing is built or run.

    Parameters
    ----------
    study : Study
        A validated study (for a sweep, its base point).
    command : str
        ``"simulate"``, ``"efficiency"``, ``"design"``, ``"sweep"``, ``"robust"`` or ``"robust-verify"``.
    points : int
        Points of a sweep (:func:`grid_size`), samples of a robust run.
    workers : int
        Worker processes of a sweep.

    Returns
    -------
    Estimate
    """
    from vdesign.study import efficiency_frequencies

    rate = float(study.simulation.control_rate)
    substeps = int(study.simulation.substeps)
    states = _states(study)
    profile_keys = ", load.profile" if study.load.profile else ""
    if command == "simulate":
        n = _samples(float(study.trajectory.need("duration", "a run of the reference")), rate)
        substeps = _substeps(study, n, states)
        extra, build = _profile_work(study, n, substeps)
        return Estimate(command, n, n * substeps * states, n, states, substeps,
                        keys="trajectory.duration x simulation.control_rate, the plant's stiffness (load.mass, "
                        "fluid, cylinder)" + profile_keys, point_seconds=extra, build_bytes=build,
                        what=_segments(study))  # fmt: skip
    if command == "efficiency":
        runs = [_samples((1 + study.efficiency.cycles) / f, rate) for f in efficiency_frequencies(study)]
        n = 3 * sum(runs)  # the pump-controlled loop and the fixed-pressure and load-sensing valve loops
        substeps = _substeps(study, max(runs), states)
        steps = sum(r * substeps * (states + 2 * PLANT_STATES["valve-cylinder"]) for r in runs)
        keys = "efficiency.frequencies, efficiency.cycles, simulation.control_rate, the plant's stiffness"
        work = [_profile_work(study, r, substeps) for r in runs]
        return Estimate(command, n, steps, max(runs), states, substeps, keys=keys + profile_keys,
                        point_seconds=3 * sum(w[0] for w in work), build_bytes=max(w[1] for w in work),
                        what=_segments(study))  # fmt: skip
    if command in ("robust", "robust-verify"):
        verify = command == "robust-verify"
        seconds = CHECK_SECONDS
        n, build, sub = 0, 0.0, substeps
        keys = "--samples or [uncertainty] samples"
        if verify:
            rq = study.requirements
            frequency = rq.frequency if rq is not None and rq.frequency is not None else study.trajectory.frequency
            if frequency is not None:
                n = _samples(max(VERIFY_CYCLES / float(frequency), 1.0), rate)
                sub = _substeps(study, n, states)
                extra, build = _profile_work(study, n, sub)
                seconds += extra
                keys += " x the verification (requirements.frequency, simulation.control_rate, the plant's stiffness)"
        segments = _profile_points(study) if verify else 0
        what = "checks" + (f" and {segments} load-profile segments" if segments else "")
        return Estimate(command, n, n * sub * states, n, states, sub, points=points, workers=workers, keys=keys,
                        point_seconds=seconds, build_bytes=build, what=what)  # fmt: skip
    if command in ("design", "sweep"):
        design = study.design
        piston = design is not None and (design.pump or study.pump.type) == "piston"
        counts = (3, 12) if design is None else design.piston_counts if piston else design.vane_counts
        starts = 3 if design is None else design.starts
        solves = (counts[1] - counts[0] + 1) * (starts + 1)
        keys = f"design.{'piston' if piston else 'vane'}_counts, design.starts, requirements.frequency, " + (
            "simulation.control_rate"
        )
        if command == "sweep":
            evaluate = study.sweep.evaluate if study.sweep is not None else "design"
            if evaluate == "pump":
                return Estimate(command, 0, 0, 0, 0, substeps, points=points, workers=workers,
                                keys="sweep.axes or the cases", point_seconds=PUMP_POINT_SECONDS)  # fmt: skip
            keys = "sweep.axes or the cases, " + keys
        rq = study.requirements
        if rq is not None and rq.frequency is not None:
            frequency = rq.frequency
        else:
            frequency = study.trajectory.need("frequency", "design (or give [requirements] frequency)")
        n = _samples(max(VERIFY_CYCLES / float(frequency), 1.0), rate)
        pump_states = PLANT_STATES["pump-cylinder"] + (2 if study.stator.model == "second-order" else 0)
        return Estimate(command, n, n * substeps * pump_states, n, pump_states, substeps, solves=solves,
                        points=points, workers=workers, keys=keys)  # fmt: skip
    raise ValueError(f"no work estimate for command {command!r}")


def estimate_identify(path: str | Path, method: str, study: Any = None) -> Estimate:
    """The work of ``vdesign identify`` on the log ``path``, from its size (rows counted, not parsed).

    Subspace: the stacked Hankel matrices of ``2 i (nu + ny)`` rows (``i`` the default horizon of the largest
    order scored, :func:`vdesign.sysid.data.default_horizon`) over the samples, and their QR; pem: the
    simulations of the fit over the samples. A file that cannot be read counts as empty (the reader names it).
    """
    from vdesign.sysid.data import default_horizon

    path = Path(path)
    rows, columns = 0, 2
    if path.is_file():  # a regular file only: a FIFO or device would block the open (the reader names it)
        try:
            rows = count_rows(path)
            with open(path, "rb") as handle:
                columns = max(handle.readline(2**16).count(b",") + 1, 2)
        except OSError:
            rows, columns = 0, 2
    keys = f"the rows of {path.name}"
    if method == "pem":
        what = f"prediction-error fits of {rows} samples"
        return Estimate("identify", 0, 0, 0, 0, 0, keys=keys, point_seconds=rows * PEM_SAMPLE_SECONDS,
                        build_bytes=rows * PEM_SAMPLE_BYTES, what=what)  # fmt: skip
    signals = columns - 1  # inputs and outputs
    hankel = 2 * default_horizon(10, max(signals - 1, 1)) * signals
    return Estimate("identify", 0, 0, 0, 0, 0, keys=keys, point_seconds=rows * hankel**2 * SUBSPACE_SECONDS,
                    build_bytes=float(rows) * hankel * 8 * SUBSPACE_COPIES,
                    what=f"subspace Hankel matrices of {hankel} rows x {rows} samples")  # fmt: skip


def check(work: Estimate, force: bool) -> None:
    """Raise :class:`BudgetError` (one line) when ``work`` exceeds a limit, unless ``force``."""
    problems = work.problems()
    if problems and not force:
        raise BudgetError(
            f"{work.command} asks for {'; and '.join(problems)}: refused before any work (--force runs it anyway)"
        )


def grid_size(axes: dict[str, Any]) -> int:
    """Points of a sweep grid, counted from its axes without building it (a list's length, a range's count)."""
    size = 1
    for spec in axes.values():
        if isinstance(spec, list):
            size *= max(len(spec), 1)
        elif isinstance(spec, dict) and isinstance(spec.get("count"), int) and not isinstance(spec["count"], bool):
            size *= max(spec["count"], 1)
    return size


def count_rows(path: str | Path) -> int:
    """Data rows of a cases CSV (lines after the header), counted in 1 MiB blocks without parsing it."""
    lines, last = 0, b"\n"
    with open(path, "rb") as handle:
        while block := handle.read(2**20):
            lines += block.count(b"\n")
            last = block[-1:]
    lines += last != b"\n"  # a last line without its newline
    return max(lines - 1, 0)


def cap_workers(workers: int, available: int | None = None) -> tuple[int, str | None]:
    """``workers`` capped at the cores there are (``os.cpu_count`` unless ``available``), and the warning.

    >>> cap_workers(64, available=2)
    (2, '--workers 64 is more than the 2 cores there are: using 2')
    >>> cap_workers(1, available=2)
    (1, None)
    """
    have = available if available is not None else (os.cpu_count() or 1)
    if workers > have:
        return have, f"--workers {workers} is more than the {have} cores there are: using {have}"
    return workers, None
