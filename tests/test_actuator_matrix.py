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
- peak pressure: the highest chamber pressure over the whole run;
- charge: the circuit's resting pressure, the mean of ``(p_a + p_b) / 2`` for a closed circuit (its inventory
  sets it) and the median low-side pressure ``min(p_a, p_b)`` for a charged or pilot-checked one (the supply
  holds it);
- peak flow: the largest ``|flow|`` through the pump over the metrics window;
- drive torque: ``shaft_power / omega`` over the metrics window (the shaft turns at the study's constant speed),
  its peak ``max |tau|`` and rms ``sqrt(mean tau^2)``;
- natural frequency: ``sqrt(w_d^2 + sigma^2) / 2 pi`` of a damped sine ``c + A exp(-sigma t) sin(w_d t + phi)``
  fitted by least squares to the piston velocity after the step (Ogata, Modern Control Engineering, sec. 5-3:
  the undamped natural frequency of a second-order response from its damped frequency and decay rate).

Run as a script (``python tests/test_actuator_matrix.py OUT``) it prints the table of every actuator.
"""

from __future__ import annotations

import csv
import math
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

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

# What the design predicts and the tolerance on its ratio to the simulated value, |predicted / simulated - 1|.
# Drive torque: 10 %, the agreement a motor choice needs (a catalogue's next frame size is 1.5-2x the torque).
# The others bound what the verification's tracking error (at most 10 % rms of the duty, its limit) and the
# sampled duty move the simulated figure away from the design's closed forms of the exact sine.
TOLERANCE = {
    "load_pressure": 0.15,
    "peak_pressure": 0.15,
    "charge": 0.10,
    "peak_flow": 0.10,
    "drive_peak_torque": 0.10,
    "drive_rms_torque": 0.10,
    "natural_frequency": 0.15,
}
QUANTITIES = tuple(TOLERANCE)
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
    absent. ``check_drive`` holds ``check``'s ``drive.csv`` peak and rms torque [N m].
    """

    name: str
    outcome: str
    message: str = ""
    predicted: dict[str, float] = field(default_factory=dict)
    simulated: dict[str, float] = field(default_factory=dict)
    check_drive: dict[str, float] = field(default_factory=dict)
    verify: dict[str, str] = field(default_factory=dict)
    check_failed: list[str] = field(default_factory=list)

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
    """Hydraulic natural frequency [Hz] of the designed actuator from an open-loop step of the pump.

    The designed study with an open-loop controller and an ideal (instant) displacement actuator steps the pump
    to a tenth of its travel at mid-stroke; Coulomb friction, which only damps the mode, is left out so the ring
    lasts. The window is ten periods of the predicted frequency (at least 0.1 s), sampled at 20 kHz.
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
    raw["trajectory"] = {"type": "step", "amplitude": 0.1 * travel, "start": f"{start} s",
                         "duration": f"{start + window} s"}  # fmt: skip
    raw["simulation"] = {"control_rate": "20 kHz", "metrics_start": "0 s"}
    for key in ("requirements", "design", "efficiency", "uncertainty", "sweep"):
        raw.pop(key, None)
    study = vd.Study.from_dict(raw, name=f"{raw['name']}_ring", source=str(best_toml))
    frame = vd.simulate(study).to_frame()
    t = frame["time_s"].to_numpy()
    after = t > start + 2e-4
    return _damped_sine_frequency(t[after], frame["velocity_mm_s"].to_numpy()[after])


def measure(best_toml: Path, trajectory: Path) -> dict[str, float]:
    """The simulated figures of :data:`QUANTITIES` but the natural frequency, from ``trajectory.csv``."""
    import vdesign as vd

    study = vd.load_study(best_toml)
    cols = _columns(trajectory)
    t = cols["time_s"]
    window = t >= study.simulation.metrics_start
    pa, pb = cols["pressure_a_bar"], cols["pressure_b_bar"]
    dp = np.abs(pa - pb)[window]
    if study.circuit.type == "closed":
        charge = float(np.mean(0.5 * (pa + pb)[window]))
    else:
        charge = float(np.median(np.minimum(pa, pb)[window]))
    torque = cols["shaft_power_W"][window] / study.pump.speed
    return {
        "load_pressure": float(np.percentile(dp, 99.0)),
        "peak_pressure": float(max(pa.max(), pb.max())),
        "charge": charge,
        "peak_flow": float(np.max(np.abs(cols["flow_L_min"][window]))),
        "drive_peak_torque": float(np.max(np.abs(torque))),
        "drive_rms_torque": float(np.sqrt(np.mean(torque**2))),
    }


def _predictions(out: Path, best_toml: Path) -> tuple[dict[str, float], dict[str, float], list[str]]:
    """What the design predicts (``check.csv``, ``design_drive.csv``, ``design.csv``, ``verify.csv``), ``check``'s
    drive torques and the constraints ``check`` failed."""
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
    verify = _rows(out / "design" / "verify.csv")[0]
    for quantity in QUANTITIES:  # a prediction column of verify.csv, where the design writes one
        for column, value in verify.items():
            if column.startswith(f"predicted_{quantity}") and value not in ("", "nan"):
                predicted.setdefault(quantity, float(value))
    drive_file = out / "design" / "design_drive.csv"
    if drive_file.is_file():
        drive = _rows(drive_file)[0]
        predicted["drive_peak_torque"] = float(drive["peak_torque_Nm"])
        predicted["drive_rms_torque"] = float(drive["rms_torque_Nm"])
    check_drive: dict[str, float] = {}
    if (out / "check" / "drive.csv").is_file():
        row = _rows(out / "check" / "drive.csv")[0]
        check_drive = {"drive_peak_torque": float(row["peak_torque_Nm"]), "drive_rms_torque": float(row["rms_torque_Nm"])}
    failed = [name for name, r in check.items() if r["ok"] != "True"]
    return predicted, check_drive, failed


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
    run.predicted, run.check_drive, run.check_failed = _predictions(out, best_toml)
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


if __name__ == "__main__":
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "out/actuator_matrix")
    chosen = sys.argv[2:] or list(MATRIX)
    runs = [run_actuator(ACTUATORS / f"{name}.toml", folder / name) for name in chosen]
    print(table(runs))
    for r in runs:
        print(f"- {r.name}: {r.outcome} {r.message[:300]} check failed: {r.check_failed}")
