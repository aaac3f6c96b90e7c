"""The shared NLP, the compile-once warm start and batched sweeps give the designs of the per-count build.

Expected values and their sources:
- ``tests/data/designs_802b3e4.csv``: every vane count's row of every design the shipped design studies run
  (``prototype_design``, ``sweep_bore``, ``sweep_frequency``, ``pareto_mass_energy``, ``six_axis``), written
  by the code *before* the shared NLP (commit 802b3e4, one IPOPT solver per vane count, a GP compiled per
  requirement) with this file's :func:`design_rows`::

      git archive 802b3e4 | tar -x -C /tmp/base
      PYTHONPATH=/tmp/base python tests/test_design_speed.py tests/data/designs_802b3e4.csv

- the per-count NLP of :func:`vdesign.sizing.run_design` (``per_count=True``: ``N`` a constant, one solver per
  count, as before) for requirements drawn at random, unlike the thesis rig (another bore, rod, load, oil,
  speed, vane-count range);
- the numpy path of the same constraint functions at integer ``N`` (the shared NLP's constraint function,
  with ``N`` and the ripple grid as parameters, must equal it: the formulas are smooth in ``N`` and the
  ripple's per-count grid reproduces the integer sums);
- the serial executor for the rows of a small design sweep on the local pool and on Dask.

"Same design" is the CSV's printed precision: geometry, objective and mass to 9 significant digits (``%.9g``,
:func:`vdesign.io.write_csv`), the same status and starting point.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "tests" / "data" / "designs_802b3e4.csv"
STUDIES = ("prototype_design", "sweep_bore", "sweep_frequency", "pareto_mass_energy", "six_axis")
GEOMETRY = ("stator_radius_mm", "rotor_radius_mm", "vane_width_mm", "depth_mm", "max_offset_mm", "bore_mm")
PRINTED = (*GEOMETRY, "objective", "mass_kg")


def design_rows(name: str, **options: Any) -> pd.DataFrame:
    """Every vane count's row of every design study ``name`` runs (a sweep: each point; a chain warm-started).

    Only public API that existed before the shared NLP, so the same function writes the reference.
    """
    from vdesign.batch.engine import apply_inputs
    from vdesign.batch.sweep import plan_sweep
    from vdesign.sizing import run_design
    from vdesign.study import load_study, parse_study

    study = load_study(ROOT / "studies" / f"{name}.toml")
    if study.sweep is None:
        designs = [(0, run_design(study, **options))]
    else:
        plan = plan_sweep(study)
        designs, warm = [], None
        for point in plan.points:
            result = run_design(parse_study(apply_inputs(plan.base, point.inputs), name=name), warm, **options)
            designs.append((point.index, result))
            warm = result.best.point.to_mm() if plan.chain else None
    frames = []
    for index, result in designs:
        frame = result.to_frame()
        # design.csv names the objective in "objective" and gives its value as objective_<unit> (the reference
        # file, written before, holds the value under "objective")
        frame = frame.assign(objective=frame[result.objective_column])
        frame = frame[["vane_count", *GEOMETRY, "objective", "mass_kg", "status", "start", "best"]]
        frames.append(frame.assign(study=name, point=index))
    return pd.concat(frames, ignore_index=True)


def _printed(frame: pd.DataFrame) -> list[list[str]]:
    value = [c for c in frame.columns if c.startswith("objective_")]  # design.csv's objective_<unit>
    if value:
        frame = frame.assign(objective=frame[value[0]])
    return [[f"{v:.9g}" for v in row] for row in frame[list(PRINTED)].to_numpy(dtype=float)]


def _same_designs(new: pd.DataFrame, ref: pd.DataFrame) -> None:
    assert len(new) == len(ref)
    for column in ("vane_count", "status", "start", "best", "point"):
        assert new[column].astype(str).tolist() == ref[column].astype(str).tolist(), column
    assert _printed(new) == _printed(ref)


@pytest.mark.parametrize("name", STUDIES)
def test_shipped_studies_give_the_designs_of_the_per_count_build(name: str) -> None:
    ref = pd.read_csv(REFERENCE, keep_default_na=False, na_values=[""])
    ref = ref[ref["study"] == name].reset_index(drop=True)
    assert not ref.empty
    _same_designs(design_rows(name), ref)


# ------------------------------------------------------------------- the shared NLP for a class of requirements
def _random_study(seed: int, counts: list[int] | None = None) -> Any:
    """A requirement unlike the thesis rig: bore, rod, load, duty, oil, shaft speed and vane counts drawn."""
    import tomllib

    from vdesign.study import parse_study

    rng = np.random.default_rng(seed)
    data = tomllib.loads((ROOT / "studies" / "prototype_design.toml").read_text())
    bore = float(rng.uniform(14.0, 32.0))
    data["fluid"] = {"preset": str(rng.choice(["water", "iso-vg-32"])), "effective_bulk_modulus": "300 MPa"}
    data["cylinder"].update(bore=f"{bore:.3f} mm", rod=f"{bore * rng.uniform(0.0, 0.5):.3f} mm")
    data["load"] = {"mass": f"{rng.uniform(2.0, 30.0):.3f} kg", "viscous": f"{rng.uniform(50, 800):.1f} N*s/m"}
    data["pump"]["speed"] = f"{rng.uniform(1000.0, 3000.0):.1f} rpm"
    data["requirements"].update(
        amplitude=f"{rng.uniform(1.0, 5.0):.3f} mm",
        frequency=f"{rng.uniform(0.5, 4.0):.3f} Hz",
        max_pressure=f"{rng.uniform(10.0, 40.0):.2f} bar",
    )
    low = int(rng.integers(2, 6))
    data["design"].update(vane_counts=counts or [low, low + int(rng.integers(2, 6))], starts=1)
    return parse_study(data, name=f"random-{seed}")


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_shared_nlp_gives_the_per_count_designs_for_random_requirements(seed: int) -> None:
    from vdesign.sizing import InfeasibleRequirement, run_design

    study = _random_study(seed)
    try:
        ref = run_design(study, per_count=True).to_frame()
    except InfeasibleRequirement as exc:
        with pytest.raises(InfeasibleRequirement) as shared:
            run_design(study)
        assert str(shared.value) == str(exc)
        return
    new = run_design(study).to_frame()
    assert new["status"].tolist() == ref["status"].tolist()
    assert new["start"].tolist() == ref["start"].tolist()
    assert _printed(new) == _printed(ref)


@pytest.mark.parametrize("N", range(2, 13))
def test_constraints_with_a_symbolic_vane_count_equal_the_integer_formulas(N: int) -> None:
    import casadi as ca

    from vdesign.sizing.problem import DesignPoint, Params, constraint_registry, objective_for
    from vdesign.sizing.requirements import PARAMETERS, requirements_from_study
    from vdesign.sizing.solve import evaluate_point
    from vdesign.sizing.vane import _build_nlp
    from vdesign.sizing.warmstart import bounds_mm

    study = _random_study(N, counts=[2, 12])
    req = requirements_from_study(study)
    built = _build_nlp(req, study.design)
    g = ca.Function("g", [built.z, built.p], [built.g])
    lo, hi = bounds_mm(req, study.design)
    rng = np.random.default_rng(N)
    constraints = [constraint_registry(req)[i] for i in built.active]
    for _ in range(5):
        z = lo + rng.uniform(0.0, 1.0, lo.size) * (hi - lo)
        z[1] = min(z[1], z[0] - z[4] - 0.1)  # rotor inside the bore at full offset (the formulas' domain)
        if z[1] <= lo[1]:
            continue
        point = DesignPoint.from_mm(z)
        _, _, margins = evaluate_point(tuple(constraints), point, Params.of(req), N)
        f_ref = float(objective_for(study.design.objective, req).fn(point, Params.of(req), N))
        symbolic = np.asarray(g(z, built.vector(req, N, f_ref, np.array(req.parameter_values())))).ravel()
        expected = -np.array([margins[c.name] for c in constraints])
        assert symbolic == pytest.approx(expected, rel=1e-12, abs=1e-12)
    assert len(PARAMETERS) == 7


def test_one_solver_and_one_gp_serve_every_vane_count_and_sweep_point() -> None:
    from vdesign.batch.engine import apply_inputs
    from vdesign.sizing import run_design, vane, warmstart
    from vdesign.study import load_study, parse_study

    base = load_study(ROOT / "studies" / "prototype_design.toml").raw
    vane._NLP_CACHE.clear()
    warmstart._CACHE.clear()
    for inputs in ([], [("requirements.frequency", "3 Hz"), ("requirements.bore", "25 mm")],
                   [("requirements.mass", "4 kg"), ("requirements.max_pressure", "20 bar")]):  # fmt: skip
        run_design(parse_study(apply_inputs(base, inputs), name="reuse"))
    # three requirements, ten vane counts each: one NLP and one compiled GP
    assert len(vane._NLP_CACHE) == 1
    assert len(warmstart._CACHE) == 1


# -------------------------------------------------------------------------------------------- batched sweeps
def test_batches_hold_at_most_max_size_items_in_order() -> None:
    from vdesign.batch.executors import batches

    for n, workers, size in [(1, 2, 4), (7, 2, 4), (100, 2, 4), (10_000, 2, 4), (9, 1, 64)]:
        work = batches(list(range(n)), workers, max_size=size)
        assert [x for b in work for x in b] == list(range(n))
        assert max(len(b) for b in work) <= size
        assert len(work) >= min(n, workers)


def test_a_design_sweep_gives_the_same_rows_serially_on_the_local_pool_and_on_dask(tmp_path: Path) -> None:
    import tomllib

    from vdesign.batch.executors import DaskExecutor, ProcessExecutor, SerialExecutor
    from vdesign.batch.sweep import grid_points, run_sweep

    raw = tomllib.loads((ROOT / "studies" / "prototype_design.toml").read_text())
    raw["trajectory"]["duration"] = "0.5 s"
    points = grid_points(raw, {"requirements.frequency": ["2 Hz", "4 Hz"], "requirements.bore": ["25 mm"]})
    frames = {}
    for name, executor in (
        ("serial", SerialExecutor()),
        ("local", ProcessExecutor(2)),
        ("dask", DaskExecutor(None, 2)),
    ):
        try:
            (tmp_path / name).mkdir()
            frames[name] = run_sweep(raw, "rows", points, executor, tmp_path / name, "design").to_frame()
        finally:
            executor.close()
    assert (frames["serial"]["status"] == "ok").all()
    pd.testing.assert_frame_equal(frames["local"], frames["serial"])
    pd.testing.assert_frame_equal(frames["dask"], frames["serial"])


if __name__ == "__main__":  # write the reference (see the module docstring)
    out = pd.concat([design_rows(name) for name in STUDIES], ignore_index=True)
    out.to_csv(sys.argv[1], index=False, float_format="%.17g", lineterminator="\n")
    print(f"{len(out)} rows -> {sys.argv[1]}", np.unique(out["study"]).tolist())
