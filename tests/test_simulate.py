"""The simulation loop: results, determinism, failure reporting and study checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rig import thesis

from vdesign.assemble import run_study
from vdesign.control.base import OpenLoop
from vdesign.plants import Plant, vector
from vdesign.simulation import SimulationSetup, plot_tracking, simulate
from vdesign.study import StudyError, load_study, parse_study
from vdesign.trajectory import Trajectory

STUDIES = Path(__file__).resolve().parents[1] / "studies"
COLUMNS = [
    "time_s", "reference_mm", "position_mm", "error_mm", "offset_mm", "offset_command_mm",
    "pressure_a_bar", "pressure_b_bar", "flow_L_min",
]  # fmt: skip


def test_smc_1hz_study_end_to_end(tmp_path):
    res = run_study(load_study(STUDIES / "smc_1hz.toml"))
    assert res.ok, res.message
    frame = res.to_frame()
    assert set(COLUMNS) <= set(frame.columns) and len(frame) == 5000
    s = res.summary()
    assert s.status == "ok" and s.rms_error_pct < 1.0
    assert frame.offset_mm.abs().max() <= 0.7 + 1e-9
    plot_tracking(res, tmp_path / "tracking.png")
    assert (tmp_path / "tracking.png").stat().st_size > 1000


def test_same_study_gives_the_same_csv_bytes():
    study = load_study(STUDIES / "smc_1hz.toml")
    a = run_study(study).to_frame().to_csv(index=False)
    b = run_study(study).to_frame().to_csv(index=False)
    assert a == b


@pytest.mark.parametrize("integrator", ["rk", "cvodes"])
def test_oil_at_1p5_gpa_runs(integrator):
    # gas-free ISO VG 32 (1.5 GPa): w_h = 850 rad/s at damping 0.024, stiff; the RK sub-steps follow the
    # plant's stiffness. The loop gain at the resonance is kp (k_p/a)/(w_h 2 zeta) = kp * 7.3: kp < 0.13.
    data = thesis(
        {
            "fluid": {"preset": "iso-vg-32"},
            "cylinder": {"precharge": "10 bar"},
            "controller": {"type": "pid", "kp": 0.05, "ki": 0.1},
            "trajectory": {"amplitude": "20 mm", "frequency": "0.5 Hz", "duration": "2 s"},
            "simulation": {"metrics_start": "1 s", "integrator": integrator},
        }
    )
    res = run_study(parse_study(data, name="oil"))
    assert res.ok, res.message
    assert np.all(np.isfinite(res.states)) and res.summary().rms_error_pct < 20.0


def test_non_finite_state_stops_with_time_and_state():
    # dx/dt = x^2 from x(0) = 1 blows up at t = 1 s (x = 1/(1 - t))
    blow = Plant(
        name="blow-up",
        f=lambda t, x, u, p: vector([x[0] * x[0]]),
        state_names=lambda p: ("position",),
        state_scale=lambda p: np.ones(1),
        initial_state=lambda p: np.ones(1),
        outputs=lambda x, u, p: {"position": x[0], "velocity": x[0] * x[0], "acceleration": 0.0, "offset": u,
                                 "pressure_a": 0.0, "pressure_b": 0.0, "pump_flow": 0.0},
        power_terms=lambda x, u, p: {},
        input_delay=lambda p: 0.0,
        input_limit=lambda p: 1.0,
    )  # fmt: skip
    res = simulate(
        SimulationSetup(blow, None, OpenLoop(1e-3, 1.0), Trajectory(kind="step", amplitude=0.0, duration=2.0))
    )
    assert res.status == "diverged"
    assert "'position'" in res.message
    t_fail = float(res.message.split("t = ")[1].split()[0])
    assert 0.99 < t_fail < 1.01
    assert np.isnan(res.position[-1])


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"load": {"mass": "-10 kg"}}, "load.mass"),
        ({"simulation": {"control_rate": "0 Hz"}}, "simulation.control_rate"),
        ({"trajectory": {"amplitude": "60 mm"}}, "trajectory.amplitude"),
        ({"controller": {"type": "smc", "lambda": 19.5, "tuning": "given"}}, "controller"),
        ({"controller": {"type": "pid", "tuning": "given"}}, "controller"),
        # no tuning rule for eq 3-3's linear plant: the gains must be written
        (
            {"controller": {"type": "smc"}, "plant": {"type": "linear", "gain": 540, "pole": 30, "delay": 0.01}},
            "controller.tuning",
        ),  # fmt: skip
        ({"cylinder": {"precharge": "1 kPa"}}, "cylinder.precharge"),
    ],
)
def test_bad_input_is_a_one_line_error_naming_the_key(data, key):
    with pytest.raises(StudyError) as info:
        run_study(parse_study(thesis(data), name="bad"))
    message = str(info.value)
    assert message.startswith(key) and "\n" not in message


def _oil_smc(lam, phi):
    # gas-free ISO VG 32 on the thesis cylinder (w_h about 850 rad/s, w_h dt = 0.85 at 1 kHz), ideal stator
    return thesis(
        {
            "fluid": {"preset": "iso-vg-32"},
            "cylinder": {"precharge": "10 bar"},
            "controller": {"type": "smc", "lambda": lam, "gain": "2e4 m/s^3", "boundary_layer": phi},
            "trajectory": {"amplitude": "20 mm", "frequency": "1 Hz", "duration": "3 s"},
            "simulation": {"metrics_start": "1 s"},
        }
    )


def test_unstable_smc_on_oil_is_diagnosed_as_cavitation_not_divergence():
    # lambda = 500 rad/s on gas-free oil: with the cavitation factor unclamped the run "diverged" at -100 bar and
    # beyond (the factor went negative below p_v). With the factor clamped at 0 the chambers cavitate instead: the
    # diagnosis names the chamber, the time and what to change. The fixed-step RK4 steps through the 5 kPa
    # cavitation knee (the diagnosis says so and names cvodes); CVODES keeps both chambers at or above the vapour
    # pressure.
    from vdesign.cavitation import diagnose

    res = run_study(parse_study(_oil_smc(500.0, 50.0), name="oil_unstable"))
    report = diagnose(res)
    assert report.cavitated and report.run_pct > 0.0
    text = report.message()
    assert "chamber" in text and "t = " in text and "cvodes" in text
    assert res.summary().cavitation_run_pct == pytest.approx(report.run_pct)
    study = _oil_smc(500.0, 50.0)
    study["simulation"]["integrator"] = "cvodes"
    stiff = run_study(parse_study(study, name="oil_unstable_cvodes"))
    assert stiff.ok, stiff.message
    vapour = stiff.params.vapour_pressure
    for name in ("pressure_a", "pressure_b"):
        assert np.min(stiff.outputs[name]) > vapour - 100.0  # Pa: never below p_v (the knee is 5 kPa wide)
    assert diagnose(stiff).cavitated and "cvodes" not in diagnose(stiff).message()


def test_documented_smc_gains_track_on_oil():
    # the rule of vdesign.control.smc: lambda ~ w_h/8 = 100 rad/s, (k/phi) dt = 0.4 -> phi = 50 m/s^2
    res = run_study(parse_study(_oil_smc(100.0, 50.0), name="oil_rule"))
    assert res.ok, res.message
    assert res.summary().rms_error_pct < 1.0
    study = run_study(load_study(STUDIES / "smc_oil_1hz.toml"))
    assert study.ok and study.summary().rms_error_pct < 1.0


def test_physical_bounds_closed_form():
    from vdesign.plants.pump_cylinder import thesis_params
    from vdesign.simulation import PRESSURE_BOUND, physical_bounds

    p = thesis_params()
    names = ("position", "velocity", "pressure_a", "pressure_b")
    b = physical_bounds(names, p)
    # stroke/2 + P a / k_stop = 50.8 mm + 1e9 Pa * 283.5 mm^2 / 1e7 N/m = 50.8 + 28.35 mm
    assert b[0, 1] == pytest.approx(0.0508 + 1e9 * 283.5e-6 / 1e7, rel=1e-12) and b[0, 0] == -b[0, 1]
    assert np.isinf(b[1]).all()
    assert tuple(b[2]) == (-PRESSURE_BOUND / 100, PRESSURE_BOUND) == (-1e7, 1e9)
    assert np.isinf(physical_bounds(names, None)[0]).all()  # no cylinder: no position bound
