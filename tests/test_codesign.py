"""Tests of the co-design (vdesign.sizing.codesign): the in-problem loop, its gradients, the certified co-design.

Expected values and their sources:
- the closed-loop simulator (:func:`vdesign.simulation.simulate`, its own summary of the run) for the in-problem
  loop at the sequential design: an independent evaluation of the same duty through the simulator's path (the
  study read back from ``design_best.toml``, the setup, the compiled or interpreted loop, the summary's metrics);
- central finite differences of the loop rolled on numbers for the gradients CasADi computes through it;
- the sequential design (:func:`vdesign.sizing.solve.run_design`) and its verification for the co-design, which
  must be at most as heavy and pass the same verification.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from vdesign.simulation import simulate
from vdesign.sizing.codesign import PEAK_AGREEMENT, RMS_AGREEMENT, loop_problem, run_codesign
from vdesign.sizing.solve import run_design
from vdesign.study import StudyError, load_study, parse_study

ROOT = Path(__file__).resolve().parent.parent
PROTOTYPE = ROOT / "studies" / "prototype_design.toml"


@pytest.fixture(scope="module")
def prototype():
    return load_study(PROTOTYPE)


@pytest.fixture(scope="module")
def sequential(prototype):
    return run_design(prototype)


@pytest.fixture(scope="module")
def problem(prototype, sequential):
    return loop_problem(prototype, sequential)


def test_in_problem_loop_is_the_simulators_on_the_sequential_design(problem):
    sim = simulate(problem.setup)
    summary = sim.summary()
    m = problem.metrics(problem.z0, np.ones(3))
    window = np.asarray(sim.time) >= sim.metrics_start
    dp = np.abs(np.asarray(sim.outputs["pressure_a"]) - np.asarray(sim.outputs["pressure_b"]))[window]
    # the simulator's own summary of the same run (the verification's rms error and peak pressure difference)
    assert m.rms_error_pct == pytest.approx(summary.rms_error_pct, rel=1e-9)
    assert m.max_error * 1e3 == pytest.approx(summary.max_error_mm, rel=1e-9)
    assert m.peak_pressure == pytest.approx(float(np.max(dp)), rel=1e-9)


def test_geometry_map_reproduces_the_plant_numbers(problem):
    # the assembled plant of design_best.toml (vdesign.assemble) against the map's formulas at the written geometry
    c = problem.values_of(problem.z0, np.ones(3))
    p = problem.setup.params
    assert c[problem.slots["pump_constant"][0]] == pytest.approx(p.pump_constant, rel=1e-12)
    assert c[problem.slots["leakage"][0]] == pytest.approx(p.leakage_coefficient, rel=1e-9)
    assert c[problem.slots["travel"][0]] == pytest.approx(p.stator.travel, rel=1e-12)
    # a larger depth gives a proportionally larger pump constant (thesis eq 2-7: k_p is linear in L)
    z = problem.z0.copy()
    z[3] *= 1.5
    assert problem.values_of(z, np.ones(3))[problem.slots["pump_constant"][0]] == pytest.approx(
        1.5 * p.pump_constant, rel=1e-12
    )


@pytest.mark.parametrize(("index", "what"), [(3, "depth"), (4, "max_offset"), (5, "lambda"), (6, "gain")])
def test_rms_gradient_matches_central_differences(problem, index, what):
    fun = problem.rms_function()
    x0 = np.concatenate([problem.z0, np.ones(3)])
    rms, grad = (np.array(v).ravel() for v in fun(x0[:5], x0[5:]))
    assert rms[0] == pytest.approx(problem.metrics(x0[:5], x0[5:]).rms_error, rel=1e-12)
    h = 1e-5 * x0[index]

    def at(x: np.ndarray) -> float:
        return problem.metrics(x[:5], x[5:]).rms_error

    up, down = x0.copy(), x0.copy()
    up[index] += h
    down[index] -= h
    fd = (at(up) - at(down)) / (2.0 * h)
    assert abs(fd) > 0.0, what
    assert grad[index] == pytest.approx(fd, rel=2e-3), what


def test_prototype_codesign_is_certified_verified_and_not_heavier(prototype, sequential):
    result = run_codesign(prototype, sequential)
    assert result.accepted, result.reason()
    assert result.result.best.mass <= sequential.best.mass * (1.0 + 1e-9)
    ver = result.verification
    assert ver is not None and ver.passed, ver.failure_reason()
    rms, peak = result.agreement()
    assert rms <= RMS_AGREEMENT and peak <= PEAK_AGREEMENT, result.agreement_text()
    frame = result.to_frame()
    assert list(frame["design"]) == ["sequential", "codesign"]
    from vdesign.glossary import describe

    for column in frame.columns:
        describe(column)
    # the gains written for the verification are the co-design's, read back through the strict parser
    from vdesign.sizing.verify import best_study_text

    chosen = parse_study(tomllib.loads(best_study_text(result.result, result.study)), name="x")
    assert chosen.controller.lambda_ == pytest.approx(result.gains["lambda"], rel=1e-8)
    assert chosen.controller.tuning == "given"


def test_codesign_refuses_what_it_does_not_design(prototype):
    design = prototype.design.model_dump()
    with pytest.raises(Exception, match="method"):
        parse_study({"design": design | {"method": "codesign", "objective": "envelope"}}, name="x")
    with pytest.raises(Exception, match="method"):
        parse_study({"design": design | {"method": "codesign", "pump": "piston"}}, name="x")
    with pytest.raises(Exception, match="method"):
        parse_study({"design": design | {"method": "together"}}, name="x")
    pid = prototype.model_copy(update={"controller": prototype.controller.model_copy(update={"type": "pid"})})
    with pytest.raises(StudyError, match="design.method"):
        loop_problem(pid, run_design(pid))
