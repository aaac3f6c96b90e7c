"""Robust sizing ([design] robust): worst corners against brute force, yield against the normal closed form.

The rig is made up, unlike the thesis's: a 32 mm bore press axis on ISO VG 46 at 50 degC, 40 kg, 2 Hz, 25 bar,
1450 rpm. Expected values come from an independent path (every corner through ``vdesign.uncertainty.corners``,
the study API and ``run_check``), from the normal distribution (``scipy.stats.norm``: a single monotonic
constraint of a normal input holds on ``Phi((h* - mu)/sigma)`` of the samples) and from the binomial bound
(``scipy.stats.binomtest``).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from scipy import optimize, stats
from typer.testing import CliRunner

from vdesign.cli import app
from vdesign.glossary import describe
from vdesign.sizing.check import run_check
from vdesign.sizing.robust import GEOMETRY_KEYS, RobustDesign, run_robust_design
from vdesign.sizing.solve import InfeasibleRequirement, run_design
from vdesign.study import Study, StudyError, parse_study
from vdesign.uncertainty import corners, parse

MU, SIGMA = 12e-6, 1e-6  # the tip clearance of the yield test: 12 um nominal, 1 um std [m]


def _rig(design: dict[str, Any], inputs: dict[str, Any], **uncertainty: Any) -> dict[str, Any]:
    return {
        "name": "press",
        "fluid": {"preset": "iso-vg-46", "temperature": "50 degC", "effective_bulk_modulus": "400 MPa"},
        "cylinder": {
            "bore": "32 mm",
            "stroke": "150 mm",
            "dead_volume_a": "20 cm^3",
            "dead_volume_b": "20 cm^3",
            "precharge": "5 bar",
        },
        "load": {"mass": "40 kg", "viscous": "1500 N*s/m"},
        "pump": {
            "speed": "1450 rpm",
            "tip_clearance": "12 um",
            "axial_clearance": "15 um",
            "side_clearance": "8 um",
            # a drawing's geometry: the nominal the machining deviations are read from (the design moves it)
            "stator_radius": "20 mm",
            "rotor_radius": "17.5 mm",
            "vane_width": "2 mm",
            "depth": "12 mm",
            "vane_count": 6,
            "max_offset": "1.5 mm",
        },
        "stator": {"bandwidth": "12 Hz"},
        "requirements": {
            "amplitude": "6 mm",
            "frequency": "2 Hz",
            "max_pressure": "25 bar",
            "stator_force_limit": "400 N",
            "stator_moving_mass": "80 g",
            "shaft_radius": "5 mm",
            "flow_margin": "15 %",
            "min_volumetric_efficiency": "75 %",
        },
        "design": {"vane_counts": [6, 7], "starts": 1, **design},
        "uncertainty": {"inputs": inputs, **uncertainty},
    }


CORNER_INPUTS = {
    "pump.tip_clearance": {"dist": "triangular", "low": "10 um", "mode": "12 um", "high": "16 um"},
    "pump.axial_clearance": {"tol": "±3 um"},
    "pump.stator_radius": {"tol": ["0 um", "+18 um"]},  # H7-like: the bore only grows
    "pump.vane_width": {"tol": "±6 um", "dist": "normal"},
    "fluid.temperature": {"dist": "uniform", "low": "35 degC", "high": "65 degC"},
    "load.mass": {"dist": "normal", "std": "2 kg"},
}


@pytest.fixture(scope="module")
def corner_design() -> tuple[Study, RobustDesign]:
    study = parse_study(_rig({"robust": "corners"}, CORNER_INPUTS, samples=200, seed=11), name="press")
    return study, run_robust_design(study)


def _at(study: Study, design: Any, values: dict[str, float]) -> dict[str, float]:
    """Normalised margins (check.csv's, >= 0 met) of a design's pump built with ``values`` of the inputs.

    Geometry inputs are deviations from the study's nominal value, added to the design's geometry; the others
    are set in the study. Evaluated by ``vdesign check`` on the changed study (not by the robust module).
    """
    best = design.best
    keys = ("pump.stator_radius", "pump.rotor_radius", "pump.vane_width", "pump.depth", "pump.max_offset")
    geometry = dict(zip(keys, (best.point.R, best.point.r, best.point.W, best.point.L, best.point.x_max), strict=True))
    changes: dict[str, float] = {k: float(v) for k, v in geometry.items()} | {"pump.vane_count": best.count}
    for item in parse(study).inputs:
        if item.path in GEOMETRY_KEYS:
            centre = item.nominal if item.nominal is not None else item.mean
            changes[item.path] = changes[item.path] + values[item.path] - centre
        else:
            changes[item.path] = values[item.path]
    base = study
    try:
        checked = run_check(base.with_changes(changes))
    except StudyError as exc:  # a pump that cannot be built (vdesign.pumps.vane.VaneGeometry): fails outright
        return {f"geometry: {exc}": -math.inf}
    return {r.constraint: r.margin for r in checked.rows if not r.constraint.startswith("motor")}


def test_every_corner_holds_by_brute_force(corner_design: tuple[Study, RobustDesign]) -> None:
    study, out = corner_design
    spec = parse(study)
    worst_nominal = math.inf
    for row in corners(spec):  # all 2^6 corners, through the check path
        values = dict(zip(spec.paths, row, strict=True))
        margins = _at(study, out.robust, values)
        assert min(margins.values()) >= -1e-6, (values, min(margins.items(), key=lambda kv: kv[1]))
        worst_nominal = min(worst_nominal, min(_at(study, out.nominal, values).values()))
    assert worst_nominal < -1e-3  # the nominal design fails some corner: the robust one is not trivially robust
    assert out.corners_checked == 2 ** len(spec.paths) and out.robust_corner_ok and out.passed
    assert out.robust.best.mass > out.nominal.best.mass


def test_worst_corner_of_the_flow_is_the_loose_hot_pump(corner_design: tuple[Study, RobustDesign]) -> None:
    # laminar gap leakage Q = b h^3 dp/(12 mu l): the widest gaps and the thinnest (hottest) oil deliver least
    _, out = corner_design
    corner = dict(zip(out.paths, out.worst_corner["net_flow"], strict=True))
    assert corner["pump.tip_clearance"] == pytest.approx(16e-6)
    assert corner["pump.axial_clearance"] == pytest.approx(18e-6)
    assert corner["fluid.temperature"] == pytest.approx(273.15 + 65.0)
    assert out.monotone["net_flow"] and out.monotone["load_pressure"]
    # the load pressure peaks with the heaviest load: m w^2 A + b w A over the area, mean + 3 std
    heavy = dict(zip(out.paths, out.worst_corner["load_pressure"], strict=True))
    assert heavy["load.mass"] == pytest.approx(40.0 + 3 * 2.0)


def _first_alpha(target: float, n: int) -> float:
    """The quantile level the yield design stops at: the tail halves until ceil(alpha n) of n samples show the
    target at 95 % one-sided Clopper-Pearson confidence (a monotonic constraint of one input holds on exactly
    the samples below its quantile)."""
    alpha = target
    while True:
        k = math.ceil(alpha * n - 1e-9)
        low = stats.binomtest(k, n, alternative="greater").proportion_ci(confidence_level=0.95).low
        if low >= target:
            return alpha
        alpha = 1.0 - 0.5 * (1.0 - alpha)


@pytest.mark.parametrize("target, n", [(0.9, 400), (0.8, 250)])
def test_yield_design_meets_the_normal_closed_form(target: float, n: int) -> None:
    inputs = {"pump.tip_clearance": {"dist": "normal", "std": "1 um"}}  # mean: the study's 12 um
    data = _rig({"robust": "yield", "yield_target": target, "robust_samples": n}, inputs, method="lhs", seed=5)
    study = parse_study(data, name="press")
    out = run_robust_design(study)
    alpha = _first_alpha(target, n)
    assert out.alpha == pytest.approx(alpha)
    h_q = MU + SIGMA * stats.norm.ppf(alpha)

    def margin(h: float, name: str) -> float:
        return _at(study, out.robust, {"pump.tip_clearance": h})[name]

    # the stator flow (the flow through the stator's lag at 2 Hz) binds: it holds exactly up to the quantile
    assert margin(MU, "stator_flow") > 0.0 > margin(MU + 5 * SIGMA, "stator_flow")
    h_star = optimize.brentq(margin, MU, MU + 5 * SIGMA, args=("stator_flow",), xtol=1e-10)
    assert h_star == pytest.approx(h_q, abs=0.05 * SIGMA)
    assert margin(h_q, "net_flow") >= -1e-6  # the full-offset flow, backed off as far, holds there too
    # the joint yield on fresh samples is the normal probability below the first constraint's h*
    h_star = optimize.brentq(
        lambda h: min(_at(study, out.robust, {"pump.tip_clearance": h}).values()), MU, MU + 5 * SIGMA, xtol=1e-10
    )
    expected = stats.norm.cdf((h_star - MU) / SIGMA)
    assert out.robust_check is not None and out.robust_check.seed == 6
    assert out.robust_check.value == pytest.approx(expected, abs=2.0 / n + 1e-9)  # LHS: one sample per stratum
    assert out.robust_check.value >= target and out.passed
    # the nominal design sits on its flow constraints at 12 um: half the pumps fail
    assert out.nominal_check is not None
    assert out.nominal_check.value == pytest.approx(0.5, abs=2.0 / n)


def test_cli_writes_both_designs_side_by_side(tmp_path: Path, corner_design: tuple[Study, RobustDesign]) -> None:
    import tomli_w

    path = tmp_path / "press.toml"
    path.write_text(tomli_w.dumps(_rig({"robust": "corners"}, CORNER_INPUTS, samples=200, seed=11)))
    result = CliRunner().invoke(app, ["design", str(path), "-o", str(tmp_path / "out"), "--no-plots"])
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(tmp_path / "out" / "robust_design.csv")
    assert list(frame.design) == ["nominal", "robust"]
    for column in frame.columns:
        assert describe(column)  # every column has its glossary entry
    _, out = corner_design
    assert frame.mass_kg.tolist() == pytest.approx([out.nominal.best.mass, out.robust.best.mass], rel=1e-7)
    assert (frame.filter(like="corner_margin_").iloc[1] >= -1e-4).all()
    design_csv = pd.read_csv(tmp_path / "out" / "design.csv")
    assert design_csv[design_csv.best].mass_kg.iloc[0] == pytest.approx(out.robust.best.mass, rel=1e-7)
    report = CliRunner().invoke(app, ["report", str(tmp_path / "out")])
    assert report.exit_code == 0, report.output
    page = (tmp_path / "out" / "report.html").read_text()
    assert "Robust against nominal" in page and f"{out.robust.best.mass:.4g} kg" in page


@pytest.mark.parametrize(
    "design, uncertainty, message",
    [
        ({"robust": "yield"}, {"inputs": {"load.mass": {"dist": "normal", "std": "1 kg"}}}, "design.yield_target"),
        ({"robust": "yield", "yield_target": 0.95}, {"inputs": {"load.mass": {"dist": "normal", "std": "1 kg"}}},
         "design.robust_samples"),
        ({"robust": "corners"}, None, "no \\[uncertainty\\] section"),
        # 0 failures in n samples bound the yield below by 0.05^(1/n): 0.999 needs 2995, 0.99 needs 299
        ({"robust": "yield", "yield_target": 0.999, "robust_samples": 2994},
         {"inputs": {"load.mass": {"dist": "normal", "std": "1 kg"}}}, "design.robust_samples: 2994 samples .* 2995$"),
        ({"robust": "yield", "yield_target": 0.99}, {"inputs": {"load.mass": {"dist": "normal", "std": "1 kg"}},
         "samples": 298}, "uncertainty.samples: 298 samples .* at least 299$"),
    ],
)  # fmt: skip
def test_bad_robust_studies_say_which_key(
    tmp_path: Path, design: dict[str, Any], uncertainty: dict[str, Any] | None, message: str
) -> None:
    import tomli_w

    data = _rig(design, {})
    if uncertainty is None:
        del data["uncertainty"]
    else:
        data["uncertainty"] = uncertainty
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(data))
    result = CliRunner().invoke(app, ["design", str(path), "-o", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in result.output
    assert re.search(message, lines[0]), lines[0]


def test_a_spread_no_geometry_can_absorb_is_infeasible() -> None:
    # stator_bandwidth compares two requirement values: a stator slower than the loop at one corner is no pump's fault
    inputs = {"requirements.stator_bandwidth": {"dist": "uniform", "low": "1.5 Hz", "high": "12 Hz"}}
    study = parse_study(_rig({"robust": "corners"}, inputs), name="press")
    with pytest.raises(InfeasibleRequirement, match="stator_bandwidth does not depend on the pump geometry"):
        run_robust_design(study)
    run_design(study)  # nominally (12 Hz) the same requirement is feasible


def test_an_infeasible_robust_design_is_one_line_and_exit_1(tmp_path: Path) -> None:
    import tomli_w

    inputs = {"requirements.stator_bandwidth": {"dist": "uniform", "low": "1.5 Hz", "high": "12 Hz"}}
    path = tmp_path / "slow_stator.toml"
    path.write_text(tomli_w.dumps(_rig({"robust": "corners"}, inputs)))
    result = CliRunner().invoke(app, ["design", str(path), "-o", str(tmp_path / "out")])
    assert result.exit_code == 1 and "Traceback" not in result.output
    assert result.output.strip().splitlines()[-1].startswith("error: robust design (corners) infeasible: ")
    assert not (tmp_path / "out" / "design.csv").exists()  # nothing half-written


def test_geometry_deviation_moves_the_candidate_not_the_study() -> None:
    # a bore tolerance shifts the optimizer's R by the sampled deviation: the scenario offset is value - nominal
    from vdesign.sizing.robust import ScenarioBuilder

    inputs = {"pump.stator_radius": {"tol": ["0 um", "+18 um"]}, "load.mass": {"dist": "normal", "std": "2 kg"}}
    data = _rig({}, inputs)
    study = parse_study(data, name="press")
    build = ScenarioBuilder(study, parse(study))
    rows = np.array([[0.020, 40.0], [0.020018, 44.0]])
    first, second = build.many(rows)
    assert first.offset.tolist() == [0.0] * 6 and second.offset[0] == pytest.approx(18e-6)
    assert second.params.amplitude == first.params.amplitude  # mass is a requirement value, not a Params one
    heavy = {c.name: c for c in second.constraints}["load_pressure"]
    light = {c.name: c for c in first.constraints}["load_pressure"]
    from vdesign.sizing.problem import DesignPoint

    point = DesignPoint(0.02, 0.018, 0.002, 0.01, 0.001, 0.032)
    assert float(heavy.value(point, second.params, 6)) > float(light.value(point, first.params, 6))


def test_the_api_returns_the_robust_design(corner_design: tuple[Study, RobustDesign]) -> None:
    from vdesign import api

    study, out = corner_design
    outcome = api.design(study, verify=False)
    assert outcome.robust is not None and outcome.robust.method == "corners"
    assert outcome.mass == pytest.approx(out.robust.best.mass, rel=1e-9)
    assert outcome.stator_radius == pytest.approx(float(out.robust.best.point.R), rel=1e-9)


def test_a_sweep_of_a_robust_study_is_refused_not_run_nominal(tmp_path: Path) -> None:
    import tomli_w

    data = _rig({"robust": "corners"}, CORNER_INPUTS) | {
        "sweep": {"axes": {"requirements.frequency": ["2 Hz", "3 Hz"]}}
    }
    path = tmp_path / "sweep.toml"
    path.write_text(tomli_w.dumps(data))
    result = CliRunner().invoke(app, ["sweep", str(path), "-o", str(tmp_path / "out"), "--executor", "serial"])
    assert result.exit_code == 2 and result.output.strip().startswith("error: design.robust: vdesign sweep sizes")
    assert len(result.output.strip().splitlines()) == 1


def test_same_seed_same_bytes() -> None:
    inputs = {"pump.tip_clearance": {"dist": "normal", "std": "1 um"}, "load.mass": {"dist": "uniform", "low": "36 kg",
              "high": "44 kg"}}  # fmt: skip
    data = _rig({"robust": "yield", "yield_target": 0.8, "robust_samples": 120}, inputs, method="mc", seed=9)
    # the first solve of a fresh NLP differs from a reused one in the last bits (vdesign.sizing.solve, main as well):
    # warm the solvers once, then two runs must agree byte for byte
    run_robust_design(parse_study(data, name="press"))
    first = run_robust_design(parse_study(data, name="press")).to_frame().to_csv(index=False)
    again = run_robust_design(parse_study(data, name="press")).to_frame().to_csv(index=False)
    assert first == again
    data["uncertainty"]["seed"] = 10
    other = run_robust_design(parse_study(data, name="press")).to_frame()
    assert other.check_seed.tolist() == [11, 11]
