"""Failure criteria of a completed run (vdesign.criteria) on constructed trajectories, the verification's
prediction columns, the design sheet's motor verdict, and the robust design's yield reproduced by
``vdesign robust``.

Every actuator here is of our own making, unlike the thesis rig: a 40 mm bore / 20 mm rod oil cylinder with
30 kg, a 25 mm oil clamp with 8 kg.
"""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from vdesign.cli import app
from vdesign.criteria import (
    AT_TRAVEL,
    CAVITATION_FRACTION,
    CHATTER_SHARE,
    CHATTER_STEP,
    SATURATION_FRACTION,
    SATURATION_HEADROOM,
    judge,
    reversal_rate,
)
from vdesign.hydraulics.circuit import GAS_RELEASE_MARGIN
from vdesign.hydraulics.cylinder import AMBIENT_PRESSURE, Cylinder, hydraulic_natural_frequency
from vdesign.hydraulics.load import Load

RATE = 1000.0  # control rate of the constructed runs [Hz]
TRAVEL = 1.5e-3  # stator travel [m]
A = math.pi / 4 * (0.040**2 - 0.020**2)  # 40/20 mm double rod [m^2]
K_P = 0.05  # pump constant dQ/dy [m^2/s]
VAPOUR = 1.0e3  # oil's vapour pressure, as the run's params state it [Pa]


def _run(
    n: int = 2000,
    pressure_a: np.ndarray | float = 10e5,
    pressure_b: np.ndarray | float = 10e5,
    command: np.ndarray | None = None,
    offset: np.ndarray | None = None,
    ref_velocity: np.ndarray | None = None,
    mass: float = 30.0,
) -> SimpleNamespace:
    """A constructed run of the pump-controlled plant: the fields :func:`judge` reads."""
    t = np.arange(n) / RATE
    zeros = np.zeros(n)
    v = ref_velocity if ref_velocity is not None else zeros
    x = np.concatenate([[0.0], np.cumsum(v[:-1]) / RATE])
    acc = np.gradient(v, t)
    u = command if command is not None else zeros
    cylinder = Cylinder(A, A, 0.2, A * 0.1 + 2e-5, A * 0.1 + 2e-5)
    params = SimpleNamespace(
        pump_constant=K_P, cylinder=cylinder, load=Load(mass=mass), bulk_modulus=1.5e9, leakage_coefficient=0.0,
        vapour_pressure=VAPOUR, circuit=None, charged=False,
    )  # fmt: skip
    return SimpleNamespace(
        status="ok",
        time=t,
        metrics_start=0.0,
        limit=TRAVEL,
        params=params,
        offset_command=u,
        outputs={
            "pressure_a": np.broadcast_to(pressure_a, (n,)).astype(float),
            "pressure_b": np.broadcast_to(pressure_b, (n,)).astype(float),
            "offset": offset if offset is not None else np.clip(u, -TRAVEL, TRAVEL),
        },
        reference=SimpleNamespace(position=x, velocity=v, acceleration=acc),
    )


# ------------------------------------------------------------------------------------------ overpressure
@pytest.mark.parametrize("gauge_bar", [5.0, 19.9, 20.1, 60.0])
def test_overpressure_is_the_gauge_chamber_peak_against_the_limit(gauge_bar: float) -> None:
    # one chamber peaks at gauge_bar above the atmosphere for a single sample: a rating is a bound, not a share
    pa = np.full(2000, 3e5)
    pa[1234] = AMBIENT_PRESSURE + gauge_bar * 1e5
    verdict = judge(_run(pressure_a=pa, pressure_b=3e5), 20e5, "requirements.max_pressure")
    over = verdict.get("overpressure")
    assert over.value == pytest.approx(gauge_bar * 1e5, rel=1e-12)
    assert over.ok is (gauge_bar <= 20.0)
    assert verdict.ok is (gauge_bar <= 20.0)
    assert (verdict.status == "overpressure") is (gauge_bar > 20.0)
    if not over.ok:
        assert "requirements.max_pressure" in verdict.reason


def test_no_stated_limit_is_not_judged() -> None:
    verdict = judge(_run(pressure_a=500e5))
    assert verdict.get("overpressure").ok and "not judged" in verdict.get("overpressure").text


# ------------------------------------------------------------------------------------------- cavitation
@pytest.mark.parametrize("share", [0.0, 0.5 * CAVITATION_FRACTION, 2.0 * CAVITATION_FRACTION, 0.3])
def test_cavitation_counts_the_low_side_below_vapour_plus_margin(share: float) -> None:
    n = 2000
    pb = np.full(n, 3e5)
    low = int(round(share * n))
    pb[:low] = VAPOUR + 0.5 * GAS_RELEASE_MARGIN  # above the vapour pressure, below it plus the margin
    verdict = judge(_run(pressure_b=pb))
    cav = verdict.get("cavitation")
    assert cav.value == pytest.approx(low / n)
    assert cav.ok is (low / n <= CAVITATION_FRACTION)


# ---------------------------------------------------------------------------------------------- chatter
def test_reversal_rate_counts_sign_changes_of_large_increments() -> None:
    t = np.arange(1000) / RATE
    zigzag = np.tile([0.0, 1.0], 500)  # up, down, up...: every increment reverses the one before
    assert reversal_rate(zigzag, t, 0.5) == pytest.approx(998.0)  # 999 increments, 998 sign changes, in 1 s
    assert reversal_rate(zigzag, t, 2.0) == 0.0  # none of them reaches the step counted
    # a sine at 3 Hz: its increments change sign at each extremum, 6 per second
    assert reversal_rate(np.sin(2 * np.pi * 3 * t + 0.1), t, 0.0) == pytest.approx(6.0)


@pytest.mark.parametrize("period", [2, 4, 6, 20])
def test_a_command_switching_every_few_samples_chatters(period: int) -> None:
    # a square wave between +travel and -travel/2 with the given period [samples]: two reversals per period
    n = 3000
    k = np.arange(n)
    command = np.where((k // (period // 2)) % 2 == 0, TRAVEL, -0.5 * TRAVEL)
    ref = 0.05 * np.sin(2 * np.pi * 1.5 * k / RATE)  # a 1.5 Hz duty: three reversals of its increments a second
    verdict = judge(_run(n, command=command, ref_velocity=ref))
    chatter = verdict.get("chatter")
    expected_rate = 2.0 * RATE / period  # two increments of opposite sign per period
    assert chatter.value == pytest.approx(expected_rate, rel=0.01)
    assert chatter.limit == pytest.approx(3.0 + CHATTER_SHARE * RATE, rel=0.01)
    assert chatter.ok is (expected_rate <= 3.0 + CHATTER_SHARE * RATE)


def test_a_smooth_command_following_the_reference_does_not_chatter() -> None:
    n = 4000
    t = np.arange(n) / RATE
    v = 0.1 * np.sin(2 * np.pi * 2.0 * t)
    command = A * v / K_P  # the offset that gives the reference's flow
    dither = CHATTER_STEP * TRAVEL * 0.5 * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)  # below the step counted
    verdict = judge(_run(n, command=command + dither, ref_velocity=v))
    assert verdict.get("chatter").ok and verdict.get("chatter").value < 10.0


# ------------------------------------------------------------------------------------------- saturation
@pytest.mark.parametrize(("need", "at_share"), [(0.5, 0.2), (0.5, 0.02), (0.95, 0.4), (0.8, 0.06), (1.3, 0.4),
                                                (1.02, 0.0)])  # fmt: skip
def test_saturation_beyond_the_duty(need: float, at_share: float) -> None:
    # the duty's peak velocity asks for `need` of the travel (A v / k_p, the chambers' compression negligible at
    # a 1.5 GPa modulus and a 0.3 kg mass); the stator sits at its travel for `at_share` of the window
    n = 4000
    t = np.arange(n) / RATE
    v_peak = need * TRAVEL * K_P / A
    v = v_peak * np.sin(2 * np.pi * 1.0 * t)
    offset = np.clip(A * v / K_P, -TRAVEL, TRAVEL)
    at = int(round(at_share * n))
    offset[:at] = TRAVEL
    verdict = judge(_run(n, command=offset, offset=offset, ref_velocity=v, mass=0.3))
    sat = verdict.get("saturation")
    assert verdict.duty_offset == pytest.approx(need, rel=2e-3)
    share = float(np.mean(np.abs(offset) >= AT_TRAVEL * TRAVEL))  # the forced samples and, beyond 1, the clipped
    assert sat.value == pytest.approx(share)
    # the stator's own choice only between the headroom and the whole travel: beyond it the duty cannot be followed
    expected = SATURATION_HEADROOM <= need <= 1.0 or share <= SATURATION_FRACTION
    assert sat.ok is expected
    assert ("saturation" in verdict.status) is (not expected)


def test_the_stator_short_of_its_travel_is_not_at_it() -> None:
    n = 2000
    offset = np.full(n, 0.98 * TRAVEL)  # below AT_TRAVEL of the travel the whole run
    assert AT_TRAVEL > 0.98
    verdict = judge(_run(n, command=np.full(n, TRAVEL), offset=offset))
    assert verdict.get("saturation").value == 0.0


# ---------------------------------------------------------------------------- linearised natural frequency
@pytest.mark.parametrize(
    ("bore", "mass", "modulus", "viscous"), [(0.040, 30.0, 1.2e9, 500.0), (0.063, 120.0, 8e8, 0.0)]
)
def test_linearised_natural_frequency_is_the_closed_form_at_the_state(
    bore: float, mass: float, modulus: float, viscous: float
) -> None:
    # a closed double-rod circuit without leakage: the mass on its two fluid columns, w_h = sqrt(B a^2 / m
    # (1/Va + 1/Vb)) at the state's volumes exactly (Merritt 1967, sec. 5.2), whatever the viscous damping
    from vdesign.hydraulics.stator import Stator
    from vdesign.plants.pump_cylinder import PUMP_CYLINDER, PumpCylinderParams
    from vdesign.sizing.verify import linearised_natural_frequency

    a = math.pi / 4 * (bore**2 - 0.025**2)
    cyl = Cylinder(a, a, 0.1, a * 0.05 + 3e-5, a * 0.05 + 1e-5)
    p = PumpCylinderParams(cylinder=cyl, load=Load(mass=mass, viscous=viscous), stator=Stator(travel=1e-3),
                           pump_constant=0.06, leakage_coefficient=0.0, bulk_modulus=modulus,
                           vapour_pressure=VAPOUR, precharge=8e5)  # fmt: skip
    x = np.array([0.012, 0.0, 8e5, 8e5])
    va, vb = cyl.volume_a0 + a * x[0], cyl.volume_b0 - a * x[0]
    expected = float(hydraulic_natural_frequency(modulus, a, mass, va, vb)) / (2 * math.pi)
    assert linearised_natural_frequency(PUMP_CYLINDER, p, x, 0.0) == pytest.approx(expected, rel=1e-6)


# ---------------------------------------------------------------------------------- simulate and design
OIL_SLIDE = """name = "oil_slide40"
[fluid]
preset = "iso-vg-46"
effective_bulk_modulus = "1 GPa"
[pump]
speed = "1500 rpm"
stator_radius = "16 mm"
rotor_radius = "14.5 mm"
vane_width = "1.5 mm"
depth = "14 mm"
vane_count = 7
max_offset = "1.2 mm"
[cylinder]
bore = "40 mm"
rod = "20 mm"
stroke = "120 mm"
precharge = "6 bar"
[load]
mass = "30 kg"
viscous = "900 N*s/m"
spring = "100 kN/m"
[controller]
type = "smc"
[trajectory]
amplitude = "5 mm"
frequency = "1 Hz"
duration = "1.5 s"
rise_time = "0.5 s"
[simulation]
metrics_start = "0.5 s"
"""


def test_simulate_fails_with_the_criterion_named(tmp_path: Path) -> None:
    # the chambers start at 6 bar absolute (4.99 bar gauge); the spring's 500 N at 5 mm across 942 mm^2 is 5.3 bar,
    # half of it on each side of the closed circuit: the loaded chamber reaches about 7.6 bar gauge, past 7 bar
    study = tmp_path / "slide.toml"
    study.write_text(OIL_SLIDE + '[requirements]\nmax_pressure = "7 bar"\n')
    result = CliRunner().invoke(app, ["simulate", str(study), "-o", str(tmp_path / "out"), "--no-plots"])
    assert result.exit_code == 1, result.output
    summary = pd.read_csv(tmp_path / "out" / "summary.csv")
    assert summary["status"][0] == "overpressure"
    spring = 100e3 * 5e-3 / A  # the spring's load pressure at the amplitude [Pa]
    assert summary["peak_chamber_pressure_bar"][0] >= (6e5 - AMBIENT_PRESSURE + 0.45 * spring) * 1e-5
    assert "requirements.max_pressure" in summary["reason"][0] and "overpressure" in result.output
    # the same run with a limit it meets passes
    study.write_text(OIL_SLIDE + '[requirements]\nmax_pressure = "40 bar"\n')
    result = CliRunner().invoke(app, ["simulate", str(study), "-o", str(tmp_path / "ok"), "--no-plots"])
    assert result.exit_code == 0, result.output
    assert pd.read_csv(tmp_path / "ok" / "summary.csv")["status"][0] == "ok"


CLAMP = """name = "clamp25"
[fluid]
preset = "iso-vg-46"
effective_bulk_modulus = "800 MPa"
[pump]
speed = "1500 rpm"
[cylinder]
bore = "25 mm"
stroke = "80 mm"
[load]
mass = "8 kg"
viscous = "300 N*s/m"
[stator]
bandwidth = "10 Hz"
[controller]
type = "smc"
[requirements]
amplitude = "6 mm"
frequency = "2 Hz"
max_pressure = "30 bar"
stator_force_limit = "300 N"
stator_moving_mass = "50 g"
shaft_radius = "5 mm"
[design]
vane_counts = [6, 6]
starts = 1
"""


@pytest.fixture(scope="module")
def clamp_design(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("clamp")
    study = tmp / "clamp.toml"
    study.write_text(CLAMP)
    result = CliRunner().invoke(app, ["design", str(study), "-o", str(tmp / "out"), "--no-plots"])
    assert result.exit_code in (0, 1), result.output
    assert "predictions" in result.output  # the terminal's line on the predictions
    return tmp / "out"


def test_verify_csv_puts_each_prediction_beside_the_simulation(clamp_design: Path) -> None:
    from vdesign.sizing.verify import PREDICTED

    row = pd.read_csv(clamp_design / "verify.csv").iloc[0]
    for name, (unit, _, tolerance) in PREDICTED.items():
        predicted, simulated = row[f"{name}_predicted_{unit}"], row[f"{name}_simulated_{unit}"]
        assert math.isfinite(predicted) and math.isfinite(simulated), name
        assert row[f"{name}_ratio"] == pytest.approx(simulated / predicted, rel=1e-6)
        assert row[f"{name}_tolerance_pct"] == pytest.approx(100 * tolerance)
        assert bool(row[f"{name}_ok"]) is bool(abs(simulated / predicted - 1.0) <= tolerance)
    missed = str(row["predictions_missed"]) if isinstance(row["predictions_missed"], str) else ""
    assert set(filter(None, missed.split(", "))) == {n for n in PREDICTED if not bool(row[f"{n}_ok"])}
    # the load pressure prediction is the duty's closed form: a sqrt((k - m w^2)^2 + (b w)^2) / A (no spring)
    w = 2 * math.pi * 2.0
    closed = 6e-3 * math.hypot(8.0 * w**2, 300.0 * w) / (math.pi / 4 * 0.025**2)
    assert row["load_pressure_predicted_bar"] == pytest.approx(closed * 1e-5, rel=1e-6)
    # the duty's flow a A 2 pi f
    assert row["peak_flow_predicted_L_min"] == pytest.approx(6e-3 * math.pi / 4 * 0.025**2 * w * 6e4, rel=1e-9)
    for name in ("overpressure", "cavitation", "chatter", "saturation"):
        assert f"{name}_ok" in row


# ----------------------------------------------------------------------------------------- design sheet
@pytest.mark.parametrize(("motor", "message"), [("", "no catalogue motor carries 3.2 N m rms"), ("SGM7J-02A", "")])
def test_the_design_sheet_fails_without_a_motor(tmp_path: Path, motor: str, message: str) -> None:
    import json

    (tmp_path / "design.csv").write_text("vane_count,stator_radius_mm,best,binding,mass_kg\n6,15,True,hub,1.1\n")
    (tmp_path / "verify.csv").write_text("status,pass,simulation_ok,tracking_ok\nok,True,True,True\n")
    (tmp_path / "design_drive.csv").write_text(
        f"shaft_speed_rpm,peak_torque_Nm,rms_torque_Nm,motor,motor_peak_checked,motor_message\n"
        f"1500,4.1,3.2,{motor},True,{message}\n"
    )
    files = ["design.csv", "verify.csv", "design_drive.csv"]
    manifest = {"format": 2, "runs": {"design": {"command": "design", "argv": ["vdesign", "design"],
                "created_utc": "2026-01-01T00:00:00Z", "files": files,
                "study": {"name": "lift", "source": "lift.toml", "sha256": "ab" * 32}}}}  # fmt: skip
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    result = CliRunner().invoke(app, ["report", str(tmp_path)])
    assert result.exit_code == 0, result.output
    page = (tmp_path / "report.html").read_text()
    card = page[page.index('id="card-design"') : page.index("</section>", page.index('id="card-design"'))]
    heading = card[: card.index("</h2>")]
    if motor:
        assert 'class="verdict pass"' in heading and "FAIL" not in card
    else:
        assert 'class="verdict fail"' in heading and "PASS" not in heading
        assert message in heading and 'class="verdict fail">FAIL: ' + message in card


# ------------------------------------------------------------------------------------------------ robust
ROBUST = (
    CLAMP
    + """robust = "yield"
yield_target = "90 %"
robust_samples = 50
[uncertainty]
samples = 50
method = "lhs"
seed = 3
[uncertainty.inputs]
"load.mass" = { tol = "±3 kg" }
"load.viscous" = { tol = "±60 N*s/m" }
"pump.tip_clearance" = { dist = "triangular", low = "3 um", mode = "6 um", high = "12 um" }
"""
)


def test_vdesign_robust_reproduces_the_robust_designs_yield(tmp_path: Path) -> None:
    # the claimed yield is on the design's check samples (seed + 1); vdesign robust draws its own (seed 11) over
    # design_best.toml and must land inside the claim's 95 % Clopper-Pearson interval. The clamp's charge is a
    # design output that grows with the load: a design that left it at the nominal load's loses samples on it.
    study = tmp_path / "clamp_robust.toml"
    study.write_text(ROBUST)
    runner = CliRunner()
    result = runner.invoke(app, ["design", str(study), "-o", str(tmp_path / "d"), "--no-plots"])
    assert result.exit_code in (0, 1), result.output
    claim = pd.read_csv(tmp_path / "d" / "robust_design.csv").set_index("design").loc["robust"]
    assert "margin_charge_pressure_pct" in claim.index and "margin_motor_thermal_pct" in claim.index
    best = tmp_path / "d" / "design_best.toml"
    result = runner.invoke(app, ["robust", str(best), "-o", str(tmp_path / "r"), "--samples", "50", "--seed", "11",
                                 "--executor", "serial", "--no-plots"])  # fmt: skip
    assert result.exit_code == 0, result.output
    got = pd.read_csv(tmp_path / "r" / "yield.csv").set_index("constraint")
    measured = float(got.loc["all", "yield_pct"])
    assert claim["yield_low_pct"] <= measured <= claim["yield_high_pct"], (measured, claim["yield_low_pct"])
    assert float(got.loc["charge_pressure", "yield_pct"]) >= claim["yield_low_pct"]
