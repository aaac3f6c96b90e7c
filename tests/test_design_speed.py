"""The shared NLP, the compile-once warm start and batched sweeps give the designs of the per-count build.

Expected values and their sources:
- ``tests/data/designs_53ba83c.csv``: every vane count's row of every design the shipped design studies run
  (``prototype_design``, ``sweep_bore``, ``sweep_frequency``, ``pareto_mass_energy``, ``six_axis``), written
  by the code *before* the shared NLP (commit 53ba83c, one IPOPT solver per vane count, a GP compiled per
  requirement) with this file's :func:`design_rows`::

      git archive 53ba83c | tar -x -C /tmp/base
      PYTHONPATH=/tmp/base python tests/test_design_speed.py tests/data/designs_53ba83c.csv

- the per-count NLP of :func:`vdesign.design.run_design` (``per_count=True``: ``N`` a constant, one solver per
  count, as before) for requirements drawn at random, unlike the thesis rig (another bore, load, oil, speed).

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
REFERENCE = ROOT / "tests" / "data" / "designs_53ba83c.csv"
STUDIES = ("prototype_design", "sweep_bore", "sweep_frequency", "pareto_mass_energy", "six_axis")
GEOMETRY = ("stator_radius_mm", "rotor_radius_mm", "vane_width_mm", "depth_mm", "max_offset_mm", "bore_mm")
PRINTED = (*GEOMETRY, "objective", "mass_kg")


def design_rows(name: str, **options: Any) -> pd.DataFrame:
    """Every vane count's row of every design study ``name`` runs (a sweep: each point; a chain warm-started).

    Only public API that existed before the shared NLP, so the same function writes the reference.
    """
    from vdesign.design import run_design
    from vdesign.design.sweep import apply_inputs, plan_sweep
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
        frame = result.to_frame()[["vane_count", *GEOMETRY, "objective", "mass_kg", "status", "start", "best"]]
        frames.append(frame.assign(study=name, point=index))
    return pd.concat(frames, ignore_index=True)


def _printed(frame: pd.DataFrame) -> list[list[str]]:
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


if __name__ == "__main__":  # write the reference (see the module docstring)
    out = pd.concat([design_rows(name) for name in STUDIES], ignore_index=True)
    out.to_csv(sys.argv[1], index=False, float_format="%.17g", lineterminator="\n")
    print(f"{len(out)} rows -> {sys.argv[1]}", np.unique(out["study"]).tolist())
