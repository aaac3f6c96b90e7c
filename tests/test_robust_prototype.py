"""The thesis prototype's requirement: its robust design meets the target yield on samples drawn with a
different seed from those it was designed on (small N here; the full 2000-sample figure is what
``vdesign design studies/robust_prototype_design.toml`` reports)."""

from __future__ import annotations

from pathlib import Path

from vdesign.sizing.robust import run_robust_design
from vdesign.study import load_study

STUDY = Path(__file__).resolve().parent.parent / "studies" / "robust_prototype.toml"


def test_robust_prototype_design_meets_its_target_on_fresh_samples() -> None:
    # 0.95 at 120 samples: zero failures in n prove 0.95^n <= 0.05 from n = 59 on, so the target can be shown
    study = load_study(STUDY).with_changes(
        {"design.robust": "yield", "design.yield_target": 0.95, "design.robust_samples": 120,
         "design.vane_counts": [6, 7], "design.starts": 1}
    )  # fmt: skip
    out = run_robust_design(study)
    assert out.robust_check is not None and out.design_yield is not None
    assert out.robust_check.seed != out.design_yield.seed
    assert out.robust_check.value >= 0.95 and out.passed
    assert out.nominal_check is not None and out.nominal_check.value < 0.95  # the nominal design does not
    assert out.robust.best.mass > out.nominal.best.mass
