"""An actuator matrix: ten actuators unlike the thesis rig, each designed, verified and measured as a user would.

Each study in ``tests/data/actuators/`` was written from ``vdesign init --template design`` and the README, with
numbers of our own (each file says what it models). For each one :func:`run_actuator` runs

1. ``vdesign design STUDY`` (the pump, ``design_drive.csv``, ``design_best.toml``, ``verify.csv``);
2. ``vdesign simulate design_best.toml`` (``trajectory.csv``: what the verification runs, sample by sample);
3. ``vdesign check design_best.toml`` (``check.csv``, ``drive.csv``);
4. a ring-down of the designed actuator (open loop, an instant step of the pump's displacement) for the hydraulic
   natural frequency,

and puts what the design predicts beside what the simulation measures. The measured values are computed here from
the trajectory (:func:`measure`), not read from the tool's own verification columns:

- load pressure: the 99th percentile of ``|p_a - p_b|`` over the metrics window (the pressure the pump works
  against; the top 1 % of samples holds valve-switching transients, which the peak pressure below covers);
- peak pressure: the highest chamber pressure over the whole run above the atmosphere (gauge);
- charge: the circuit's resting pressure, the mean of ``(p_a + p_b) / 2`` for a closed circuit (its inventory
  sets it), the median low-side pressure ``min(p_a, p_b)`` for one with pilot-operated checks (they join the low
  side to the accumulator both ways) and that plus the check valve's cracking pressure for a charged one (its
  checks only let make-up flow in, so the low side rests one cracking drop below the charge);
- peak flow: the largest ``|flow|`` through the pump over the metrics window;
- drive torque: ``shaft_power / omega`` over the metrics window (the shaft turns at the study's constant speed),
  its peak ``max |tau|`` and rms ``sqrt(mean tau^2)``;
- natural frequency: ``sqrt(w_d^2 + sigma^2) / 2 pi`` of a damped sine ``c + A exp(-sigma t) sin(w_d t + phi)``
  fitted by least squares to the piston velocity after a step of the pump each way, the lower of the two
  (:func:`ring_down`; Ogata, Modern Control Engineering, sec. 5-3: the undamped natural frequency of a
  second-order response from its damped frequency and decay rate).

Run as a script (``python tests/test_actuator_matrix.py OUT``) it prints the table of every actuator.
"""

from __future__ import annotations

import csv
import math
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pytest

from vdesign.sizing.verify import PREDICTED

AMBIENT_BAR = 1.01325  # the standard atmosphere [bar] (ISO 2533)

ACTUATORS = Path(__file__).resolve().parent / "data" / "actuators"
STUDIES = Path(__file__).resolve().parent.parent / "studies"

# The ten actuators (file stem: what makes it unlike the thesis rig's 19 mm double-rod slide on water at 1750 rpm).
MATRIX = {
    "vertical_lift": "single-rod, 400 kg lifted against gravity on a 50 mm bore",
    "robot_knee": "double-rod, 4000 rpm shaft",
    "spring_eha_3hz": "single-rod against a preloaded 40 kN/m spring at 3 Hz",
    "charged_air": "closed circuit on a charge pump, 0.8 % entrained air",
    "water_press": "water, single-rod, a position-dependent squeeze of 8 kN",
    "piston_lift": "swashplate piston pump ([design] pump = 'piston'), single-rod lift against gravity",
    "long_stroke_slow": "1 m stroke, 600 kg, 0.05 Hz",
    "small_fast": "0.5 mm at 15 Hz",
    "aiding_load": "an overrunning load pushing along the motion (the pump motors)",
    "pulling_load": "single-rod with the rod in tension (the annulus carries the load)",
}

# What the design predicts and the tolerance on its ratio to the simulated value, |predicted / simulated - 1|: the
# product's own (vdesign.sizing.verify.PREDICTED states each one and why; the drive's 10 % is the agreement a motor
# choice needs), so that the matrix and verify.csv judge a prediction alike.
_VERIFY_NAME = {"drive_peak_torque": "torque_peak", "drive_rms_torque": "torque_rms"}
TOLERANCE = {
    q: PREDICTED[_VERIFY_NAME.get(q, q)][2]
    for q in ("load_pressure", "peak_pressure", "charge", "peak_flow", "drive_peak_torque", "drive_rms_torque",
              "natural_frequency")
}  # fmt: skip
QUANTITIES = tuple(TOLERANCE)
# verify.csv's column of each prediction (in the units of UNITS)
VERIFY_PREDICTION = {
    "load_pressure": "load_pressure_predicted_bar",
    "peak_pressure": "peak_pressure_predicted_bar",
    "charge": "charge_predicted_bar",
    "peak_flow": "peak_flow_predicted_L_min",
    "drive_peak_torque": "torque_peak_predicted_Nm",
    "drive_rms_torque": "torque_rms_predicted_Nm",
    "natural_frequency": "natural_frequency_predicted_Hz",
}
UNITS = {
    "load_pressure": "bar",
    "peak_pressure": "bar",
    "charge": "bar",
    "peak_flow": "L/min",
    "drive_peak_torque": "N m",
    "drive_rms_torque": "N m",
    "natural_frequency": "Hz",
}


@dataclass
class ActuatorRun:
    """One actuator through design, simulate, check and the ring-down.

    ``outcome`` is ``"pass"`` (the design passed its own verification), ``"fail"`` (a design that failed it),
    ``"infeasible"`` (the design stopped naming a limit) or ``"error"``; ``message`` what the command said.
    ``predicted`` and ``simulated`` are in the units of :data:`UNITS`; a prediction the tool does not make is
    absent. ``check_drive`` holds ``check``'s ``drive.csv`` peak and rms torque [N m], ``verify_predicted`` each
    prediction ``verify.csv`` writes with the other file's prediction of it (NaN where none gives one).
    """

    name: str
    outcome: str
    message: str = ""
    predicted: dict[str, float] = field(default_factory=dict)
    simulated: dict[str, float] = field(default_factory=dict)
    check_drive: dict[str, float] = field(default_factory=dict)
    verify: dict[str, str] = field(default_factory=dict)
    check_failed: list[str] = field(default_factory=list)
    verify_predicted: dict[str, tuple[float, float]] = field(default_factory=dict)

    def ratio(self, quantity: str) -> float:
        """Predicted over simulated (NaN when either is missing)."""
        p, s = self.predicted.get(quantity, math.nan), self.simulated.get(quantity, math.nan)
        return p / s if s else math.nan


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _columns(path: Path) -> dict[str, np.ndarray]:
    rows = _rows(path)
    return {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}


def _invoke(*args: object) -> Any:
    from typer.testing import CliRunner

    from vdesign.cli import app

    return CliRunner().invoke(app, [str(a) for a in args])


def _damped_sine_frequency(t: np.ndarray, v: np.ndarray) -> float:
    """Undamped natural frequency [Hz] of the damped sine fitted to ``v(t)`` (see the module's docstring)."""
    from scipy.optimize import curve_fit

    y = v - np.mean(v[len(v) // 2 :])
    spectrum = np.abs(np.fft.rfft(y * np.hanning(len(y)), n=16 * len(y)))
    freqs = np.fft.rfftfreq(16 * len(y), t[1] - t[0])
    spectrum[freqs < 2.0 / (t[-1] - t[0])] = 0.0
    f0 = float(freqs[np.argmax(spectrum)])

    def model(tt: np.ndarray, c: float, a: float, sigma: float, w: float, phi: float) -> np.ndarray:
        return c + a * np.exp(-sigma * tt) * np.sin(w * tt + phi)

    best = None
    for phi in (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi):
        try:
            popt, _ = curve_fit(model, t - t[0], v, p0=(float(v[-1]), float(np.ptp(y)) / 2, 2.0 * f0, 2 * math.pi * f0,
                                                           phi), maxfev=20000)  # fmt: skip
        except RuntimeError:
            continue
        residual = float(np.sum((model(t - t[0], *popt) - v) ** 2))
        if best is None or residual < best[0]:
            best = (residual, popt)
    if best is None:
        return math.nan
    _, (_, _, sigma, w, _) = best
    return math.hypot(w, sigma) / (2.0 * math.pi)


def ring_down(best_toml: Path, predicted_hz: float) -> float:
    """Hydraulic natural frequency [Hz] of the designed actuator from open-loop steps of the pump.

    The designed study with an open-loop controller and an ideal (instant) displacement actuator steps the pump
    to a tenth of its travel at mid-stroke, once each way; Coulomb friction, which only damps the mode, is left
    out so the ring lasts. A step loads the chamber it fills (in a charged or pilot-checked circuit the other one
    opens to the supply), so the lower of the two frequencies is the softer side's, the one a design must keep
    above the duty; a steady load that holds one chamber loaded gives that chamber's both ways. The window is ten
    periods of the predicted frequency (at least 0.1 s), sampled at 20 kHz.
    """
    import vdesign as vd

    raw = tomllib.loads(best_toml.read_text())
    travel_key = "max_angle" if raw["pump"].get("type") == "piston" else "max_offset"
    travel = vd.load_study(best_toml).pump.model_dump()[travel_key]  # the plant's input: offset [m] or angle [rad]
    start = 0.01
    window = max(0.1, 10.0 / predicted_hz) if predicted_hz > 0 else 0.3
    raw["controller"] = {"type": "open-loop"}
    raw["stator"] = {"model": "ideal", **({"travel": raw["stator"]["travel"]} if "travel" in raw["stator"] else {})}
    raw["load"]["coulomb"] = "0 N"
    raw["simulation"] = {"control_rate": "20 kHz", "metrics_start": "0 s"}
    for key in ("requirements", "design", "efficiency", "uncertainty", "sweep"):
        raw.pop(key, None)
    found = []
    for sign in (1.0, -1.0):
        raw["trajectory"] = {"type": "step", "amplitude": sign * 0.1 * travel, "start": f"{start} s",
                             "duration": f"{start + window} s"}  # fmt: skip
        study = vd.Study.from_dict(raw, name=f"{raw['name']}_ring", source=str(best_toml))
        frame = vd.simulate(study).to_frame()
        t = frame["time_s"].to_numpy()
        after = t > start + 2e-4
        found.append(_damped_sine_frequency(t[after], frame["velocity_mm_s"].to_numpy()[after]))
    return min(found)


def measure(best_toml: Path, trajectory: Path) -> dict[str, float]:
    """The simulated figures of :data:`QUANTITIES` but the natural frequency, from ``trajectory.csv``."""
    import vdesign as vd

    study = vd.load_study(best_toml)
    cols = _columns(trajectory)
    t = cols["time_s"]
    window = t >= study.simulation.metrics_start
    pa, pb = cols["pressure_a_bar"], cols["pressure_b_bar"]
    dp = np.abs(pa - pb)[window]
    low = float(np.median(np.minimum(pa, pb)[window]))
    if study.circuit.type == "closed":
        charge = float(np.mean(0.5 * (pa + pb)[window]))
    elif study.circuit.type == "closed-charged":  # the low side takes make-up flow through a check valve only
        charge = low + study.circuit.cracking_pressure / 1e5
    else:  # pilot-operated checks join the low side to the accumulator both ways
        charge = low
    torque = cols["shaft_power_W"][window] / study.pump.speed
    return {
        "load_pressure": float(np.percentile(dp, 99.0)),
        "peak_pressure": float(max(pa.max(), pb.max())) - AMBIENT_BAR,  # gauge, as the design states it
        "charge": charge,
        "peak_flow": float(np.max(np.abs(cols["flow_L_min"][window]))),
        "drive_peak_torque": float(np.max(np.abs(torque))),
        "drive_rms_torque": float(np.sqrt(np.mean(torque**2))),
    }


class Predictions(NamedTuple):
    """What the design's files say (the fields of :class:`ActuatorRun` of the same names)."""

    predicted: dict[str, float]
    check_drive: dict[str, float]
    check_failed: list[str]
    verify_predicted: dict[str, tuple[float, float]]


def _predictions(out: Path, best_toml: Path) -> Predictions:
    """What the design predicts (``check.csv``, ``design_drive.csv``, ``design.csv``, then ``verify.csv``),
    ``check``'s drive torques, the constraints ``check`` failed and ``verify.csv``'s predictions."""
    import vdesign as vd

    study = vd.load_study(best_toml)
    check = {r["constraint"]: r for r in _rows(out / "check" / "check.csv")}
    predicted: dict[str, float] = {}
    if "load_pressure" in check:
        predicted["load_pressure"] = float(check["load_pressure"]["value"])
    if "natural_frequency" in check:
        predicted["natural_frequency"] = float(check["natural_frequency"]["value"])
    if "charge_pressure" in check:
        predicted["charge"] = float(check["charge_pressure"]["value"])
    else:
        best = [r for r in _rows(out / "design" / "design.csv") if r.get("best") == "True"]
        if best and best[0].get("charge_pressure_bar"):
            predicted["charge"] = float(best[0]["charge_pressure_bar"])
    if "net_flow" in check:  # its limit is (1 + flow_margin) times the duty's peak flow
        margin = study.requirements.flow_margin if study.requirements is not None else 0.0
        predicted["peak_flow"] = float(check["net_flow"]["limit"]) / (1.0 + margin)
    drive_file = out / "design" / "design_drive.csv"
    if drive_file.is_file():
        drive = _rows(drive_file)[0]
        predicted["drive_peak_torque"] = float(drive["peak_torque_Nm"])
        predicted["drive_rms_torque"] = float(drive["rms_torque_Nm"])
    verify = _rows(out / "design" / "verify.csv")[0]
    stated = {q: float(verify[c]) for q, c in VERIFY_PREDICTION.items() if verify.get(c, "") not in ("", "nan")}
    both = {q: (value, predicted.get(q, math.nan)) for q, value in stated.items()}
    for quantity, value in stated.items():  # verify.csv's, for what no other file predicts
        predicted.setdefault(quantity, value)
    check_drive: dict[str, float] = {}
    if (out / "check" / "drive.csv").is_file():
        row = _rows(out / "check" / "drive.csv")[0]
        check_drive = {
            "drive_peak_torque": float(row["peak_torque_Nm"]),
            "drive_rms_torque": float(row["rms_torque_Nm"]),
        }
    failed = [name for name, r in check.items() if r["ok"] != "True"]
    return Predictions(predicted, check_drive, failed, both)


def run_actuator(study: Path, out: Path) -> ActuatorRun:
    """Design the study's pump, simulate and check the design, ring it down; predictions beside measurements."""
    name = study.stem
    result = _invoke("design", study, "-o", out / "design", "--no-plots")
    text = " ".join(result.output.split())
    if "infeasible" in text:
        return ActuatorRun(name, "infeasible", text[text.find("error:") :])
    best_toml = out / "design" / "design_best.toml"
    if not best_toml.is_file():
        return ActuatorRun(name, "error", text[-400:] or repr(result.exception))
    verify = _rows(out / "design" / "verify.csv")[0]
    outcome = "pass" if verify.get("pass") == "True" and result.exit_code == 0 else "fail"
    run = ActuatorRun(name, outcome, text[text.find("error:") :] if "error:" in text else "", verify=verify)
    sim = _invoke("simulate", best_toml, "-o", out / "simulate", "--no-plots")
    chk = _invoke("check", best_toml, "-o", out / "check", "--no-plots")
    if not (out / "simulate" / "trajectory.csv").is_file() or not (out / "check" / "check.csv").is_file():
        run.outcome, run.message = "error", f"simulate: {sim.output[-300:]} check: {chk.output[-300:]}"
        return run
    run.predicted, run.check_drive, run.check_failed, run.verify_predicted = _predictions(out, best_toml)
    run.simulated = measure(best_toml, out / "simulate" / "trajectory.csv")
    run.simulated["natural_frequency"] = ring_down(best_toml, run.predicted.get("natural_frequency", 0.0))
    return run


def table(runs: list[ActuatorRun]) -> str:
    """Markdown table of every actuator: outcome, then predicted / simulated (ratio) per quantity."""
    head = "| actuator | outcome | " + " | ".join(f"{q} [{UNITS[q]}]" for q in QUANTITIES) + " | check drive pk/rms |"
    lines = [head, "|" + "---|" * (len(QUANTITIES) + 3)]
    for run in runs:
        cells = []
        for q in QUANTITIES:
            p, s = run.predicted.get(q, math.nan), run.simulated.get(q, math.nan)
            flag = "" if abs(run.ratio(q) - 1.0) <= TOLERANCE[q] else " **x**"
            cells.append(f"{p:.4g} / {s:.4g} ({run.ratio(q):.2f}){flag}")
        drive = "/".join(f"{run.check_drive.get(k, math.nan):.3g}" for k in ("drive_peak_torque", "drive_rms_torque"))
        lines.append(f"| {run.name} | {run.outcome} | " + " | ".join(cells) + f" | {drive} |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------------- the tests
# Checks that fail on this code for physics it does not have yet, each naming what is missing. They are strict:
# the day the physics lands they pass, and the mark must go.
KNOWN_MISSING: dict[tuple[str, str], str] = {}


def _case(name: str, what: str) -> Any:
    reason = KNOWN_MISSING.get((name, what))
    marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
    return pytest.param(name, marks=marks, id=name)


_RUNS: dict[str, ActuatorRun] = {}


@pytest.fixture(scope="module")
def matrix_run(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """``run(name)``: the actuator's :class:`ActuatorRun`, made once per test session.

    The closed loop runs interpreted (``VDESIGN_COMPILE=never``): each actuator's loop has its own structure, and
    compiling each to C costs more than the matrix runs.
    """
    folder = tmp_path_factory.mktemp("matrix")

    def run(name: str) -> ActuatorRun:
        if name not in _RUNS:
            with pytest.MonkeyPatch.context() as mp:
                mp.setenv("VDESIGN_COMPILE", "never")
                _RUNS[name] = run_actuator(ACTUATORS / f"{name}.toml", folder / name)
        return _RUNS[name]

    return run


def _designed(run: ActuatorRun) -> ActuatorRun:
    if run.outcome == "infeasible":
        pytest.skip(f"{run.name}: no design to measure ({run.message})")
    assert run.outcome != "error", f"{run.name}: {run.message}"
    return run


@pytest.mark.parametrize("name", [_case(n, "outcome") for n in MATRIX])
def test_design_passes_its_own_verification_or_names_the_binding_limit(matrix_run: Any, name: str) -> None:
    """``vdesign design`` gives a pump its verification passes, or stops naming the constraint that cannot hold."""
    run = matrix_run(name)
    if run.outcome == "infeasible":
        import re

        # "requirement infeasible: stator_flow is 10.42 L/min, 3.22 L/min below its limit 13.64 L/min at ..."
        limit = re.search(r"infeasible: ([a-z_]+) is \S+ \S+, \S+ \S+ (above|below) its limit \S+", run.message)
        assert limit is not None, f"{name}: {run.message}"
        if limit.group(1) == "peak_pressure":  # a charge the design chose is part of it: the line says how much
            assert re.search(r"the charge in it is the design's, \S+ bar absolute", run.message), run.message
        return
    assert run.outcome == "pass", f"{name}: {run.message} (verify.csv: {run.verify})"


@pytest.mark.parametrize("quantity", QUANTITIES)
@pytest.mark.parametrize("name", list(MATRIX))
def test_prediction_within_tolerance_of_the_simulation(matrix_run: Any, name: str, quantity: str,
                                                       request: pytest.FixtureRequest) -> None:  # fmt: skip
    """Every figure the design predicts is within its :data:`TOLERANCE` of what the verification run measures."""
    reason = KNOWN_MISSING.get((name, quantity))
    if reason:
        request.applymarker(pytest.mark.xfail(strict=True, reason=reason))
    run = _designed(matrix_run(name))
    assert quantity in run.predicted, f"{name}: the design predicts no {quantity}"
    predicted, simulated = run.predicted[quantity], run.simulated[quantity]
    assert abs(predicted / simulated - 1.0) <= TOLERANCE[quantity], (
        f"{name}: {quantity} predicted {predicted:.4g} {UNITS[quantity]}, simulated {simulated:.4g} "
        f"(ratio {predicted / simulated:.3f}, tolerance {TOLERANCE[quantity]:.0%})"
    )


@pytest.mark.parametrize("name", [_case(n, "drive_peak_torque") for n in MATRIX])
def test_check_drive_matches_the_simulated_shaft(matrix_run: Any, name: str) -> None:
    """``vdesign check``'s ``drive.csv`` peak and rms shaft torque within 10 % of the simulated shaft's."""
    run = _designed(matrix_run(name))
    assert run.check_drive, f"{name}: vdesign check wrote no drive.csv"
    for key in ("drive_peak_torque", "drive_rms_torque"):
        ratio = run.check_drive[key] / run.simulated[key]
        assert abs(ratio - 1.0) <= TOLERANCE[key], f"{name}: check {key} {run.check_drive[key]:.4g} N m, simulated " \
            f"{run.simulated[key]:.4g} (ratio {ratio:.3f})"  # fmt: skip


@pytest.mark.parametrize("name", [_case(n, "verify_columns") for n in MATRIX])
def test_verify_csv_states_the_predictions_the_other_files_give(matrix_run: Any, name: str) -> None:
    """One actuator, one truth: ``verify.csv``'s prediction of each quantity is the one ``check.csv``,
    ``design_drive.csv`` and ``design.csv`` give (to the 9 digits of the CSV files)."""
    run = _designed(matrix_run(name))
    assert run.verify_predicted, f"{name}: verify.csv has no prediction columns"
    compared = {q: pair for q, pair in run.verify_predicted.items() if not math.isnan(pair[1])}
    assert {"load_pressure", "charge", "natural_frequency", "drive_peak_torque"} <= set(compared)
    for quantity, (stated, other) in compared.items():
        assert stated == pytest.approx(other, rel=1e-6), quantity


def test_the_matrix_covers_actuators_unlike_the_thesis_rig() -> None:
    """Each study is what MATRIX says it is (read from the files), and none is the rig (19.05 mm bore, 1750 rpm,
    water, double rod, 10 kg)."""
    import vdesign as vd

    studies = {name: vd.load_study(ACTUATORS / f"{name}.toml") for name in MATRIX}
    assert len(studies) >= 10
    for name, s in studies.items():
        rig = (s.cylinder.bore == pytest.approx(19.05e-3) and s.pump.speed == pytest.approx(1750 * math.pi / 30)
               and s.fluid.preset == "water" and s.cylinder.type == "double-rod")  # fmt: skip
        assert not rig and s.load.mass != pytest.approx(10.0), name
    g = 9.80665  # standard gravity [m/s^2] (ISO 80000-3)
    lift = studies["vertical_lift"]
    assert lift.cylinder.type == "single-rod" and lift.load.force == pytest.approx(lift.load.mass * g, rel=1e-5)
    assert lift.load.mass >= 400 and lift.cylinder.bore == pytest.approx(0.05)
    assert studies["robot_knee"].pump.speed == pytest.approx(4000 * math.pi / 30)
    spring = studies["spring_eha_3hz"]
    assert spring.cylinder.type == "single-rod" and spring.load.spring > 0 and spring.load.preload != 0
    assert spring.requirements is not None and spring.requirements.frequency == pytest.approx(3.0)
    air = studies["charged_air"]
    assert air.circuit.type == "closed-charged" and 0.005 <= air.fluid.air_fraction <= 0.01
    assert studies["water_press"].fluid.preset == "water" and studies["water_press"].load.profile
    piston = studies["piston_lift"]
    assert piston.design is not None and piston.design.pump == "piston"
    assert piston.load.force == pytest.approx(piston.load.mass * g, rel=1e-5)
    slow = studies["long_stroke_slow"].requirements
    assert slow is not None and slow.frequency <= 0.1 and studies["long_stroke_slow"].cylinder.stroke >= 1.0
    fast = studies["small_fast"].requirements
    assert fast is not None and fast.amplitude <= 1e-3 and fast.frequency >= 10.0
    assert studies["pulling_load"].cylinder.type == "single-rod" and studies["pulling_load"].load.force < 0


def test_the_aiding_force_table_is_in_phase_with_the_velocity() -> None:
    """aiding_force.csv is F_L(t) = -1.2 kN cos(2 pi t) (its study's notes): positive opposing +x, so it pushes
    along the velocity of x = a sin(2 pi t) at every point, and the load does work on the actuator."""
    rows = _columns(ACTUATORS / "aiding_force.csv")
    t, force = rows["time_s"], rows["force_N"]
    np.testing.assert_allclose(force, -1200.0 * np.cos(2 * math.pi * t), atol=5e-3)  # 3 decimals, t to 1 us
    velocity_sign = np.cos(2 * math.pi * t)
    assert np.all(force * velocity_sign <= 1e-9)
    assert t[-1] >= 12.0  # twice the verification run of its duty (a period of fade-in, then 5 periods)


@pytest.mark.parametrize("circuit", ["closed", "closed-charged"])
def test_measure_on_a_trajectory_of_closed_forms(tmp_path: Path, circuit: str) -> None:
    """:func:`measure` on a trajectory written here: chambers 5 +- 2 sin(2 pi t) bar, pump flow 3 cos L/min, shaft
    torque 0.5 + 0.2 sin N m at 1500 rpm over 3 s, metrics from 1 s. Closed forms: |dp| = 4 |sin| (99th
    percentile 4 sin(0.99 pi/2)), peak 7 bar (5.98675 gauge), charge 5 bar (closed: the mean) or the low side's median
    5 - 2 sin(pi/4) plus the 0.3 bar cracking (charged), peak flow 3, torque peak 0.7, rms sqrt(0.5^2 + 0.2^2/2)."""
    study = tmp_path / "s.toml"
    extra = '\n[circuit]\ntype = "closed-charged"\ncracking_pressure = "0.3 bar"\n' if circuit != "closed" else ""
    study.write_text('name = "s"\n[pump]\nspeed = "1500 rpm"\n[simulation]\nmetrics_start = "1 s"\n' + extra)
    t = np.arange(0.0, 3.0, 1e-3)
    w = 2 * math.pi
    omega = 1500 * math.pi / 30
    columns = {"time_s": t, "pressure_a_bar": 5 + 2 * np.sin(w * t), "pressure_b_bar": 5 - 2 * np.sin(w * t),
               "flow_L_min": 3 * np.cos(w * t), "shaft_power_W": (0.5 + 0.2 * np.sin(w * t)) * omega}  # fmt: skip
    path = tmp_path / "trajectory.csv"
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        writer.writerows(zip(*columns.values(), strict=True))
    got = measure(study, path)
    assert got["load_pressure"] == pytest.approx(4 * math.sin(0.99 * math.pi / 2), rel=1e-3)
    assert got["peak_pressure"] == pytest.approx(7.0 - 1.01325, rel=1e-6)  # gauge
    # the low side 5 - 2 |sin|: its median over whole periods is 5 - 2 sin(pi/4)
    charge = 5.0 if circuit == "closed" else 5 - 2 * math.sin(math.pi / 4) + 0.3
    assert got["charge"] == pytest.approx(charge, rel=1e-3)
    assert got["peak_flow"] == pytest.approx(3.0, rel=1e-6)
    assert got["drive_peak_torque"] == pytest.approx(0.7, rel=1e-5)
    assert got["drive_rms_torque"] == pytest.approx(math.sqrt(0.25 + 0.02), rel=1e-3)


@pytest.mark.parametrize(("f_n", "zeta"), [(8.0, 0.02), (40.0, 0.1), (150.0, 0.3)])
def test_ring_down_fit_recovers_a_damped_sine(f_n: float, zeta: float) -> None:
    """The natural-frequency fit on a second-order step response of known f_n and zeta (closed form, Ogata sec.
    5-3), sampled at 20 kHz with an offset and a trend-free tail: f_n within 0.5 %."""
    w_n = 2 * math.pi * f_n
    w_d = w_n * math.sqrt(1 - zeta**2)
    t = np.arange(0.0, max(0.1, 10 / f_n), 1 / 20e3)
    v = 30.0 * (1 - np.exp(-zeta * w_n * t) * (np.cos(w_d * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(w_d * t)))
    assert _damped_sine_frequency(t, v) == pytest.approx(f_n, rel=5e-3)


# ------------------------------------------------------------------------------------------ every shipped study
# Each shipped study with the command it is written for (its notes or the README's table of studies), and the file
# that command writes. The sweeps, the robust design and the runs of more than a few CPU seconds are slow.
_SLOW = pytest.mark.slow
SHIPPED: list[tuple[str, str, tuple[str, ...], str, list[Any]]] = [
    ("efficiency_oil", "efficiency", (), "efficiency.csv", [_SLOW]),
    ("efficiency_thesis", "efficiency", (), "efficiency.csv", []),
    ("eha_charged", "simulate", (), "trajectory.csv", []),
    ("eha_charged", "check", (), "check.csv", []),
    ("eha_charged", "design", (), "verify.csv", []),
    ("eha_cases", "design", (), "verify.csv", [_SLOW]),  # tests/test_cases.py runs it too
    ("eha_single_rod", "simulate", (), "trajectory.csv", [_SLOW]),
    ("eha_single_rod", "check", (), "check.csv", []),
    ("eha_single_rod", "design", (), "verify.csv", [_SLOW]),
    ("velocity_pump", "simulate", (), "trajectory.csv", [_SLOW]),
    ("velocity_valve_noload", "simulate", (), "trajectory.csv", [_SLOW]),
    ("velocity_valve", "simulate", (), "trajectory.csv", [_SLOW]),
    ("identify_prototype", "identify", ("--method", "pem"), "model.toml", []),
    ("lqg_flow", "simulate", (), "trajectory.csv", []),
    ("pareto_mass_energy", "sweep", ("--workers", "1"), "pareto.csv", [_SLOW]),
    ("pid_1hz", "simulate", (), "trajectory.csv", []),
    ("pid_2hz", "simulate", (), "trajectory.csv", []),
    ("pid_linear_1hz", "simulate", (), "trajectory.csv", []),
    ("pid_linear_1hz_auto", "simulate", (), "trajectory.csv", []),
    ("piston_design", "design", (), "verify.csv", []),
    ("piston_pump", "pump", (), "pump_summary.csv", []),
    ("prototype", "simulate", (), "trajectory.csv", []),
    ("prototype", "pump", (), "pump_summary.csv", []),
    ("prototype_design", "design", (), "verify.csv", []),
    ("prototype_design", "check", (), "check.csv", []),
    ("robust_prototype", "robust", ("--samples", "8", "--workers", "1"), "yield.csv", []),
    ("robust_prototype_design", "design", (), "robust_design.csv", [_SLOW]),
    ("six_axis", "sweep", ("--workers", "1"), "sweep.csv", [_SLOW]),
    ("smc_0p5hz", "simulate", (), "trajectory.csv", []),
    ("smc_1hz", "simulate", (), "trajectory.csv", []),
    ("smc_1hz_stator", "simulate", (), "trajectory.csv", []),
    ("smc_1p5hz", "simulate", (), "trajectory.csv", []),
    ("smc_2hz", "simulate", (), "trajectory.csv", []),
    ("smc_oil_1hz", "simulate", (), "trajectory.csv", []),
    ("smc_random", "simulate", (), "trajectory.csv", []),
    ("smith_1hz", "simulate", (), "trajectory.csv", []),
    ("smith_2hz", "simulate", (), "trajectory.csv", []),
    ("smith_linear_1hz", "simulate", (), "trajectory.csv", []),
    ("smith_linear_1hz_auto", "simulate", (), "trajectory.csv", []),
    ("step_pid", "simulate", (), "trajectory.csv", []),
    ("step_smc", "simulate", (), "trajectory.csv", []),
    ("sweep_bore", "sweep", ("--workers", "1"), "pareto.csv", [_SLOW]),
    ("sweep_frequency", "sweep", ("--workers", "1"), "pareto.csv", [_SLOW]),
]


def test_every_shipped_study_has_its_command() -> None:
    """A study added to ``studies/`` without a command here would go untested."""
    assert {study for study, *_ in SHIPPED} == {p.stem for p in STUDIES.glob("*.toml")}


@pytest.mark.parametrize(
    ("study", "command", "extra", "written"),
    [pytest.param(s, c, e, w, marks=m, id=f"{c}-{s}") for s, c, e, w, m in SHIPPED],
)
def test_shipped_study_runs_its_command(
    study: str, command: str, extra: tuple[str, ...], written: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``vdesign COMMAND studies/STUDY.toml`` exits 0 and writes its file (identify: on a log simulated from the
    study, as the study's notes say)."""
    monkeypatch.setenv("VDESIGN_COMPILE", "never")
    path = STUDIES / f"{study}.toml"
    out = tmp_path / command
    if command == "identify":
        log = _invoke("simulate", path, "-o", tmp_path / "log", "--no-plots")
        assert log.exit_code == 0, log.output
        args: tuple[Any, ...] = ("identify", tmp_path / "log" / "trajectory.csv", "--study", path)
    else:
        args = (command, path)
    plots = () if command == "sweep" else ("--no-plots",)  # sweep draws its front without the option
    result = _invoke(*args, "-o", out, *plots, *extra)
    assert result.exit_code == 0, " ".join(result.output.split())[-600:]
    assert (out / written).is_file()


if __name__ == "__main__":
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "out/actuator_matrix")
    chosen = sys.argv[2:] or list(MATRIX)
    runs = [run_actuator(ACTUATORS / f"{name}.toml", folder / name) for name in chosen]
    print(table(runs))
    for r in runs:
        print(f"- {r.name}: {r.outcome} {r.message[:300]} check failed: {r.check_failed}")
