"""Gray-box prediction-error identification (vdesign.sysid.pem) on logs made by vdesign's own simulator.

Truth: the thesis rig with Table II's identified values (B_k = 700 kPa, k_p = 0.085 m^2/s, b_p = 400 N s/m),
Table III's area and volumes, 10 kg; the log is `vdesign simulate`'s trajectory frame of an open-loop
random-frequency square wave of the stator offset (thesis chapter IV), position with seeded white noise.
Tolerances: 3 % on the three parameters and validation FIT > 90 % (the acceptance numbers).
"""

from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from rig import thesis

from vdesign.study import parse_study
from vdesign.sysid import DataError, PEMResult, identify_pem

TRUTH = {"bulk_modulus": 7.0e5, "pump_constant": 0.085, "damping": 400.0}  # thesis Table II
NOISE_MM = 0.05  # position sensor noise, standard deviation [mm]


def square_wave(duration: float, dt: float, amplitude: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random-frequency square wave: alternating +-amplitude, each level held 0.1..0.4 s (uniform), 0 before 0.5 s."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(duration / dt))) * dt
    level = np.zeros_like(t)
    edge, sign = 0.5, 1.0
    while edge < duration:
        level[t >= edge] = sign * amplitude
        edge += rng.uniform(0.1, 0.4)
        sign = -sign
    return t, level


def rig_study(command_csv: Path, duration: float) -> dict:
    """The thesis rig with Table II's values, open loop on the offset command in ``command_csv``."""
    return thesis(
        {
            "pump": {"pump_constant": "0.085 m^2/s", "leakage_coefficient": 0.0},
            "fluid": {"effective_bulk_modulus": "700 kPa"},
            "cylinder": {
                "piston_area": "283.5 mm^2",
                "volume_a0": "2.7e-5 m^3",
                "volume_b0": "4.2e-5 m^3",
                "precharge": "5 bar",
            },
            "load": {"mass": "10 kg", "viscous": "400 N*s/m"},
            "stator": {"model": "ideal"},
            "controller": {"type": "open-loop"},
            # csv commands are low-passed (causal, -3 dB) at `bandwidth`: 50 Hz keeps the square wave's edges
            "trajectory": {
                "type": "csv",
                "file": str(command_csv),
                "column": "offset_mm",
                "duration": f"{duration} s",
                "bandwidth": "50 Hz",
            },
            "simulation": {"control_rate": "1 kHz"},
        }
    )


def make_pem_log(folder: Path, seed: int = 1, duration: float = 8.5) -> tuple[Path, dict]:
    """Simulate the rig (vdesign.assemble.run_study) and write its log with noisy position; returns (csv, study)."""
    from vdesign.assemble import run_study

    t, offset = square_wave(duration, 1e-3, 0.1e-3, seed)
    command = folder / "command.csv"
    pd.DataFrame({"time_s": t, "offset_mm": offset * 1e3}).to_csv(command, index=False)
    data = rig_study(command, duration)
    result = run_study(parse_study(data, name="rig"))
    assert result.ok, result.message
    frame = result.to_frame()[["time_s", "offset_mm", "position_mm"]].copy()
    rng = np.random.default_rng(seed + 100)
    frame["position_mm"] += NOISE_MM * rng.standard_normal(len(frame))
    path = folder / "log.csv"
    frame.to_csv(path, index=False)
    return path, data


@pytest.fixture(scope="module")
def rig_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    return make_pem_log(tmp_path_factory.mktemp("pem"))


@pytest.fixture(scope="module")
def fitted(rig_log: tuple[Path, dict]) -> PEMResult:
    from vdesign.assemble import plant_from_study

    path, data = rig_log
    _, truth = plant_from_study(parse_study(data, name="rig"))
    guess = replace(truth, bulk_modulus=1.0e6, pump_constant=0.07, load=replace(truth.load, viscous=300.0))
    log = pd.read_csv(path)
    return identify_pem(log.time_s, log.offset_mm * 1e-3, log.position_mm * 1e-3, guess)


def test_log_is_a_thesis_like_experiment(rig_log: tuple[Path, dict]) -> None:
    log = pd.read_csv(rig_log[0])
    assert log.time_s.iloc[-1] > 8.0
    assert log.position_mm.abs().max() < 40.0  # stays clear of the 50.8 mm half stroke
    levels = log.offset_mm[log.time_s > 0.6]
    assert np.mean(np.abs(np.abs(levels) - 0.1) < 0.005) > 0.9  # a square wave: +-0.1 mm most of the time
    assert np.sum(np.diff(np.sign(levels.to_numpy())) != 0) > 20  # many random-length levels


def test_recovers_table_ii_within_3_percent(fitted: PEMResult) -> None:
    assert fitted.success
    assert fitted.estimation == (2.0, 5.0) and fitted.validation == (6.0, 8.0)  # thesis segments
    for name, true in TRUTH.items():
        assert fitted.value(name) == pytest.approx(true, rel=0.03), name
    assert fitted.fit_validation_pct > 90.0
    assert fitted.noise_std * 1e3 == pytest.approx(NOISE_MM, rel=0.1)  # residual = the sensor noise


def test_confidence_intervals_hold_the_truth(fitted: PEMResult) -> None:
    for i, name in enumerate(fitted.names):
        assert fitted.ci_low[i] < TRUTH[name] < fitted.ci_high[i], name
        assert fitted.ci_low[i] < fitted.values[i] < fitted.ci_high[i]
        assert fitted.std[i] / fitted.values[i] < 0.02  # a 3 s square-wave segment pins each to ~1 %


def test_frame_and_toml_are_study_sections(fitted: PEMResult) -> None:
    frame = fitted.to_frame()
    assert list(frame.parameter) == ["bulk_modulus", "pump_constant", "damping"]
    assert list(frame.study_key) == ["fluid.effective_bulk_modulus", "pump.pump_constant", "load.viscous"]
    assert frame.unit[0] == "kPa" and frame.value[0] == pytest.approx(700.0, rel=0.03)
    text = fitted.to_toml()
    assert 'effective_bulk_modulus = "' in text and ' kPa"' in text
    study = parse_study(tomllib.loads(text), name="identified")  # a study can use it as it stands
    assert study.fluid.effective_bulk_modulus == pytest.approx(fitted.value("bulk_modulus"), rel=1e-5)
    assert study.pump.pump_constant == pytest.approx(fitted.value("pump_constant"), rel=1e-5)
    assert study.load.viscous == pytest.approx(fitted.value("damping"), rel=1e-5)


def test_bad_data_is_one_line(rig_log: tuple[Path, dict]) -> None:
    from vdesign.plants.pump_cylinder import thesis_params

    log = pd.read_csv(rig_log[0])
    t, u, y = log.time_s.to_numpy(), log.offset_mm.to_numpy() * 1e-3, log.position_mm.to_numpy() * 1e-3
    p = thesis_params()
    bad = u.copy()
    bad[123] = np.nan
    cases = [
        ((t, bad, y), {}, "NaN or infinite at row 123"),
        ((t, np.full_like(u, 1e-4), y), {}, "constant"),
        ((t, u, y[:-5]), {}, "samples"),
        ((t[490:520], u[490:520], y[490:520]), {}, "too few"),  # 30 samples across the first edge, at 0.5 s
        ((t, u, y), {"estimation": (2.0, 5.0), "validation": (8.0, 12.0)}, "outside the log"),
    ]
    for args, kwargs, text in cases:
        with pytest.raises(DataError, match=text) as info:
            identify_pem(*args, p, **kwargs)
        assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match="unknown PEM parameter"):
        identify_pem(t, u, y, p, parameters=("bulk_modulus", "mass"))
