"""Tests of the design layer: optimizer against brute force, re-checks, perturbations, infeasibility, determinism.

Expected values and their sources:
- thesis Table I (R 17, r 16, W 3.3, L 16 mm, 4 vanes, +-0.7 mm as built) and the prototype duty of chapter II
  ("Flow Rate Calculation and Sizing": 19 mm bore, 10 cm stroke, about 5 Hz) in ``studies/prototype_design.toml``;
- the hydraulic natural frequency of :func:`vdesign.hydraulics.cylinder.hydraulic_natural_frequency` and the
  flow ripple of :func:`vdesign.pumps.vane.flow_ripple` (independent implementations, numbers only);
- a numpy grid search over the same constraint functions (brute force) for the optimizer.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from vdesign.sizing import InfeasibleRequirement, run_check, run_design, write_best_study
from vdesign.sizing.problem import DesignPoint, Params, constraint_registry, ripple_fraction
from vdesign.sizing.requirements import requirements_from_study
from vdesign.sizing.solve import VaneCountSolver
from vdesign.study import load_study, parse_study

ROOT = Path(__file__).resolve().parent.parent
PROTOTYPE = ROOT / "studies" / "prototype_design.toml"


@pytest.fixture(scope="module")
def prototype():
    return load_study(PROTOTYPE)


@pytest.fixture(scope="module")
def prototype_result(prototype):
    return run_design(prototype)


def _with(study, **sections):
    data = tomllib.loads(PROTOTYPE.read_text())
    for name, update in sections.items():
        data.setdefault(name, {}).update(update)
    return parse_study(data, name="variant")


def test_table_i_meets_its_requirement(prototype):
    # thesis Table I at the as-built +-0.7 mm covers 4 mm at 5 Hz with the 20 % margin through its 7 Hz stator
    # (study comment)
    check = run_check(prototype)
    assert check.ok, check.failed
    frame = check.to_frame()
    assert list(frame.columns) == ["constraint", "value", "limit", "unit", "sense", "margin_pct", "ok"]
    rows = frame.set_index("constraint")
    net = rows.loc["net_flow"]
    # 4 mm * pi/4 * 19.05^2 mm^2 * 2 pi * 5 Hz * 1.2 = 2.579 L/min (closed form)
    assert net["limit"] == pytest.approx(0.004 * np.pi / 4 * 0.01905**2 * 2 * np.pi * 5 * 1.2 * 6e4, rel=1e-9)
    # stator_flow: the ideal flow scales with the offset (thesis eq 2-7; the exact chamber area adds terms of
    # relative order (x/R)^2 / 10, 5.6e-5 here), so it is |G| times the ideal flow at x_max less the same
    # leakage; |G| of 1/(1 - r^2 + 2 j zeta r), r = 5/7, zeta 0.8 (complex arithmetic)
    gain = abs(1.0 / (1.0 - (5 / 7) ** 2 + 2j * 0.8 * 5 / 7))
    ideal = net["value"] / (rows.loc["volumetric_efficiency", "value"] / 100)
    leak = ideal - net["value"]
    assert rows.loc["stator_flow", "value"] == pytest.approx(gain * ideal - leak, rel=2e-4)
    assert rows.loc["stator_flow", "limit"] == pytest.approx(net["limit"], rel=1e-12)


def test_stator_gain_matches_the_second_order_frequency_response():
    from vdesign.sizing.problem import stator_gain

    # |w^2 / ((j w)^2 + 2 zeta w_n j w + w_n^2)| evaluated with complex numbers; at resonance 1/(2 zeta)
    for f, fn, z in [(5.0, 7.0, 0.8), (1.0, 7.0, 0.8), (7.0, 7.0, 0.5), (20.0, 7.0, 0.3)]:
        w, wn = 2 * np.pi * f, 2 * np.pi * fn
        assert stator_gain(f, fn, z) == pytest.approx(abs(wn**2 / (-(w**2) + 2j * z * wn * w + wn**2)), rel=1e-12)
    assert stator_gain(7.0, 7.0, 0.5) == pytest.approx(1.0, rel=1e-12)


def test_as_built_prototype_cannot_give_5mm_at_5hz_through_its_stator(prototype):
    # 0.804 x 3.40 L/min - leakage = 2.70 L/min < 5 mm x 285 mm^2 x 2 pi 5 Hz x 1.2 = 3.22 L/min (study comment);
    # the static net_flow still passes, so the stator's dynamics are what fails
    check = run_check(_with(prototype, requirements={"amplitude": "5 mm"}))
    assert check.failed == ("stator_flow",)
    # a stator rate-limited to 5 mm/s gives at most 5 mm/s / (2 pi 5 Hz) = 0.16 mm of offset at 5 Hz: no pump
    # within the bounds (tip speed, 40 mm depth) makes 2.58 L/min from it, and the optimizer says which constraint
    slow = _with(prototype, stator={"rate_limit": "5 mm/s"}, design={"starts": 1})
    with pytest.raises(InfeasibleRequirement, match=r"stator_flow is [\d.]+ L/min, [\d.]+ L/min below its limit 2.579"):
        run_design(slow)


def test_prototype_design_verifies(prototype, prototype_result):
    # the requirement: `vdesign design studies/prototype_design.toml` verifies closed loop (SMC with the 7 Hz stator in
    # its law) within the study's 10 % rms tracking limit, and the chosen design meets stator_flow
    from vdesign.sizing import run_verification

    assert "stator_flow" in prototype_result.best.binding
    verify = run_verification(prototype_result, prototype)
    assert verify.passed, verify.failure_reason()
    assert verify.rms_error_pct < 5.0


def test_helpers_agree_with_independent_models():
    import casadi as ca

    from vdesign.hydraulics.cylinder import hydraulic_natural_frequency
    from vdesign.pumps.vane import flow_ripple

    # thesis Tables II and III, computed here by hand: sqrt(B a^2 / m (1/Va + 1/Vb))
    expected = (7e5 * 283.5e-6**2 / 10.0 * (1 / 2.7e-5 + 1 / 4.2e-5)) ** 0.5
    assert hydraulic_natural_frequency(7e5, 283.5e-6, 10.0, 2.7e-5, 4.2e-5) == pytest.approx(expected, rel=1e-12)
    # the same expression serves the optimizer: evaluated on a CasADi symbol it gives the same number
    b = ca.SX.sym("b")
    f = ca.Function("w_h", [b], [hydraulic_natural_frequency(b, 283.5e-6, 10.0, 2.7e-5, 4.2e-5)])
    assert float(f(7e5)) == pytest.approx(expected, rel=1e-12)
    w = 1750 * 2 * np.pi / 60
    for N in (3, 4, 7, 12):
        args = (0.0012, 0.02, 0.018, 0.002, 0.01, N, w)
        fine = flow_ripple(*args, n_angles=14400).amplitude_pct / 100.0
        # 8 angles per period: exact extremes for even N, within 2 % for odd N (whose extremes move)
        assert float(ripple_fraction(*args)) == pytest.approx(fine, rel=5e-3 if N % 2 == 0 else 2e-2)


def test_every_reported_optimum_meets_every_constraint(prototype, prototype_result):
    req = requirements_from_study(prototype)
    params = Params.of(req)
    assert prototype_result.best.accepted
    for row in prototype_result.rows:
        if not row.accepted:
            continue
        for c in constraint_registry(req):
            assert float(c.normalized(row.point, params, row.count)) <= 1e-6, (row.count, c.name)
    # the check command agrees on the written design
    frame = prototype_result.to_frame()
    assert frame["best"].sum() == 1
    assert set(frame["vane_count"]) == set(range(3, 13))


def test_perturbing_the_optimum_violates_or_worsens(prototype, prototype_result):
    req = requirements_from_study(prototype)
    params = Params.of(req)
    best = prototype_result.best
    obj = prototype_result.objective
    z = best.point.to_mm()
    f0 = float(obj.fn(best.point, params, best.count))
    cons = constraint_registry(req)
    lo = np.array([b[0] for b in [prototype.design.stator_radius, prototype.design.rotor_radius,
                                  prototype.design.vane_width, prototype.design.depth,
                                  prototype.design.max_offset]] + [req.bore_bounds[0]]) * 1e3  # fmt: skip
    for i in range(5):
        for step in (-1e-3, 1e-3):
            zp = z.copy()
            zp[i] *= 1.0 + step
            if zp[i] < lo[i] - 1e-12:
                continue  # outside the box: not a candidate
            point = DesignPoint.from_mm(zp)
            worst = max(float(c.normalized(point, params, best.count)) for c in cons)
            f = float(obj.fn(point, params, best.count))
            assert worst > 1e-9 or f >= f0 * (1 - 1e-9), (i, step, worst, f, f0)


def test_optimizer_matches_brute_force_grid(prototype):
    # three free variables (R, L, x_max); r, W and the bore fixed; N = 6
    study = _with(
        prototype,
        design={"vane_counts": [6, 6], "rotor_radius": ["14.5 mm", "14.5 mm"], "vane_width": ["1.5 mm", "1.5 mm"],
                "stator_radius": ["14.6 mm", "20 mm"], "depth": ["4 mm", "20 mm"], "max_offset": ["0.2 mm", "3 mm"]},
    )  # fmt: skip
    result = run_design(study)
    best = result.best
    req = requirements_from_study(study)
    params = Params.of(req)
    n = 60
    R, L, x = np.meshgrid(np.linspace(14.6, 20, n), np.linspace(4, 20, n), np.linspace(0.2, 3, n), indexing="ij")
    point = DesignPoint(R * 1e-3, np.full_like(R, 0.0145), np.full_like(R, 0.0015), L * 1e-3, x * 1e-3, 0.01905)
    feasible = np.ones(R.shape, dtype=bool)
    for c in constraint_registry(req):
        feasible &= np.asarray(c.normalized(point, params, 6)) <= 0.0
    assert feasible.any()
    f = np.asarray(result.objective.fn(point, params, 6)) * result.objective.factor
    grid_best = float(np.min(f[feasible]))
    # no feasible grid point beats the optimum; the grid (spacing ~0.1-0.3 mm) comes within 2 %
    assert grid_best >= best.objective * (1 - 1e-7)
    assert grid_best <= best.objective * 1.02


def test_infeasible_requirement_names_the_most_violated_constraint(prototype):
    study = _with(prototype, requirements={"max_pressure": "200 bar"}, design={"starts": 1})
    with pytest.raises(InfeasibleRequirement, match=r"ring_stress is [\d.]+ MPa, [\d.]+ MPa above its limit 8 MPa"):
        run_design(study)
    slow_stator = _with(prototype, requirements={"stator_bandwidth": "3 Hz"})
    with pytest.raises(InfeasibleRequirement, match="stator_bandwidth is 3 Hz, 2 Hz below its limit 5 Hz"):
        run_design(slow_stator)
    assert issubclass(InfeasibleRequirement, ValueError)


def test_same_study_gives_the_same_design_frame(prototype):
    study = _with(prototype, design={"vane_counts": [4, 6]})
    a = run_design(study).to_frame()
    b = run_design(study).to_frame()
    pd.testing.assert_frame_equal(a, b)


def test_parameter_sensitivity_matches_finite_difference(prototype, prototype_result):
    # d(mass)/d(amplitude) from lam_g against a re-solve with the amplitude raised by 1 %
    req = requirements_from_study(prototype)
    best = prototype_result.best
    solver = VaneCountSolver(req, prototype.design, best.count)
    sens = {s.name: s for s in best.sensitivities}
    base = solver.solve(best.point.to_mm())
    p = np.array(req.parameter_values())
    names = [name for name, _, _ in __import__("vdesign.sizing.requirements", fromlist=["PARAMETERS"]).PARAMETERS]
    k = names.index("amplitude")
    p[k] *= 1.01
    moved = solver.solve(best.point.to_mm(), p)
    assert moved["status"] == "Solve_Succeeded"
    fd = (moved["f"] - base["f"]) * solver.f_ref * 1e3 / (p[k] * 1e3 / 1.01 * 0.01)  # g per mm
    assert sens["amplitude"].unit == "g/mm"
    assert sens["amplitude"].value == pytest.approx(fd, rel=0.02)


def test_best_study_round_trip(prototype, prototype_result, tmp_path):
    path = write_best_study(prototype_result, prototype, tmp_path / "design_best.toml")
    written = load_study(path)
    best = prototype_result.best
    assert written.pump.vane_count == best.count
    assert written.pump.stator_radius == pytest.approx(float(best.point.R), rel=1e-8)
    assert written.stator.travel == pytest.approx(float(best.point.x_max), rel=1e-8)
    assert written.trajectory.frequency == pytest.approx(5.0)
    assert '"1750 rpm"' in path.read_text()
    check = run_check(written)
    assert check.ok, check.failed
    from vdesign.pumps.vane import VaneGeometry

    p = written.pump
    shaft = written.requirements.shaft_radius
    VaneGeometry(p.stator_radius, p.rotor_radius, p.vane_width, p.depth, p.vane_count, p.max_offset, shaft)


def test_bore_range_is_a_variable(prototype):
    study = _with(prototype, requirements={"bore_range": ["12 mm", "25 mm"]}, cylinder={}, design={"starts": 1})
    result = run_design(study)
    bore = float(result.best.point.bore)
    assert 0.012 - 1e-9 <= bore <= 0.025 + 1e-9
    # a smaller bore needs less flow and the load is light: the optimizer takes the smallest bore it may
    # unless the natural frequency binds
    assert "bore>=min" in result.best.binding or "natural_frequency" in result.best.binding


@pytest.mark.slow
def test_verification_runs(prototype, prototype_result):
    from vdesign.sizing import run_verification

    frame = run_verification(prototype_result, prototype).to_frame()
    for column in ("rms_error_mm", "max_error_mm", "rms_error_pct", "peak_load_pressure_bar", "peak_offset_mm",
                   "efficiency_pct", "tracking_ok", "pressure_ok", "offset_ok", "pass"):  # fmt: skip
        assert column in frame.columns
