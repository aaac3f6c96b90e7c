"""The ``[uncertainty]`` section and its samples (vdesign.uncertainty).

Expected values come from the distributions' closed forms (uniform mean (a+b)/2 and std (b-a)/sqrt 12, the
triangular's moments, the normal's), from the definition of a Latin hypercube (one point per stratum, McKay,
Beckman & Conover 1979) and of Saltelli's design (N (d + 2) rows, Saltelli 2002), and from the study file's own
numbers (a tolerance band about the nominal).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vdesign import uncertainty as unc
from vdesign.study import StudyError, parse_study

# not the thesis rig: an ISO VG 46 oil at 50 degC, a 2200 rpm shaft, a 35 kg load
BASE = {
    "pump": {"tip_clearance": "12 um", "stator_radius": "30 mm", "speed": "2200 rpm"},
    "fluid": {"preset": "iso-vg-46", "temperature": "50 degC"},
    "load": {"mass": "35 kg", "coulomb": "40 N"},
}


def study_with(inputs: dict, **settings_: object):
    return parse_study(BASE | {"uncertainty": {"inputs": inputs, **settings_}}, name="unc")


def test_tolerance_band_about_the_nominal():
    study = study_with(
        {
            "pump.stator_radius": {"tol": ["0 um", "+12.5 um"]},  # H7 on a 60 mm bore: 0/+30 um is IT7; half here
            "pump.tip_clearance": {"tol": "±3 um", "dist": "normal"},
            "fluid.temperature": {"tol": "+-10 degC", "dist": "triangular"},
        }
    )
    r, tip, temp = unc.parse(study).inputs
    assert r.dist == "uniform" and r.params == pytest.approx((0.030, 0.0300125), abs=1e-12)
    assert tip.dist == "normal" and tip.params == pytest.approx((12e-6, 1e-6), abs=1e-15)  # the band is +-3 std
    # a temperature spread is a difference: 10 degC = 10 K about 323.15 K
    assert temp.params == pytest.approx((313.15, 323.15, 333.15))
    assert r.nominal == pytest.approx(0.030) and temp.nominal == pytest.approx(323.15)


def test_normal_mean_defaults_to_the_nominal_and_std_is_a_spread():
    (mass,) = unc.parse(study_with({"load.mass": {"dist": "normal", "std": "500 g"}})).inputs
    assert mass.params == pytest.approx((35.0, 0.5))
    (temp,) = unc.parse(
        study_with({"fluid.temperature": {"dist": "normal", "mean": "45 degC", "std": "3 degC"}})
    ).inputs
    assert temp.params == pytest.approx((318.15, 3.0))


def test_nested_tables_are_levels_of_the_path():
    study = parse_study(BASE | {"uncertainty": {"inputs": {"pump": {"tip_clearance": {"tol": "1 um"}}}}})
    assert unc.parse(study).paths == ("pump.tip_clearance",)


@pytest.mark.parametrize(
    ("inputs", "says"),
    [
        ({"pump.tip_clerance": {"tol": "1 um"}}, "did you mean 'tip_clearance'"),
        ({"geometry.R": {"tol": "1 um"}}, "pump.stator_radius"),
        ({"pump.vane_count": {"tol": 1}}, "whole number"),
        ({"pump.type": {"tol": 1}}, "not a numeric key"),
        ({"design.depth": {"tol": "1 mm"}}, "names no section"),
        ({"pump.tip_clearance": {"tol": "2 kg"}}, "not a spread in m"),
        ({"pump.tip_clearance": {"dist": "uniform", "low": "3 um", "high": "2 bar"}}, "pump.tip_clearance.high"),
        ({"pump.tip_clearance": {"dist": "normal", "std": "1 um", "low": "1 um"}}, "unknown key"),
        ({"pump.tip_clearance": {"dist": "gauss", "std": "1 um"}}, "must be one of"),
        ({"pump.tip_clearance": {"dist": "uniform", "low": "3 um"}}, "needs high"),
        ({"pump.tip_clearance": {"dist": "uniform", "low": "3 um", "high": "2 um"}}, "high must exceed low"),
        ({"pump.tip_clearance": {"dist": "triangular", "low": "1 um", "mode": "5 um", "high": "4 um"}}, "mode"),
        ({"pump.tip_clearance": {"dist": "normal", "std": "-1 um"}}, "must be positive"),
        ({"pump.tip_clearance": {"tol": ["+2 um", "-2 um"]}}, "upper deviation must exceed"),
        ({"pump.tip_clearance": {"tol": ["1 um"]}}, "two deviations"),
        ({"pump.tip_clearance": "1 um"}, "must be a table"),
        ({"pump.tip_clearance": {}}, "empty table"),
    ],
)
def test_bad_inputs_are_one_line_naming_the_key(inputs, says):
    with pytest.raises(StudyError) as info:
        study_with(inputs)
    message = str(info.value)
    assert says in message and "\n" not in message and message.startswith("uncertainty.inputs")


@pytest.mark.parametrize(
    ("inputs", "says"),
    [
        ({"pump.tip_clearance": {"tol": "±20 um"}}, "lowest value sampled"),  # 12 um - 20 um < 0
        ({"pump.tip_clearance": {"dist": "normal", "std": "3 um"}}, "must be positive"),  # 6 std reach below 0
        ({"fluid.air_fraction": {"dist": "uniform", "low": 0.0, "high": 1.5}}, "highest value sampled"),
        ({"pump.axial_clearance": {"tol": "1 um"}}, "does not give"),  # no nominal: no silent default
        ({"cylinder.bore": {"dist": "normal", "std": "0.1 mm"}}, "does not give"),
    ],
)
def test_inputs_the_study_cannot_take_are_refused(inputs, says):
    with pytest.raises(StudyError) as info:
        unc.parse(study_with(inputs))
    assert says in str(info.value) and str(info.value).startswith("uncertainty.inputs: ")


def test_no_section_says_so():
    with pytest.raises(StudyError, match="no \\[uncertainty\\] section"):
        unc.parse(parse_study(BASE, name="plain"))


def test_lhs_has_one_point_per_stratum_and_is_reproducible():
    n, d = 97, 4
    u = unc.unit_sample(d, n, "lhs", seed=5)
    for j in range(d):  # the definition of a Latin hypercube: each of the n strata holds one point
        assert sorted(np.floor(u[:, j] * n).astype(int)) == list(range(n))
    assert np.array_equal(u, unc.unit_sample(d, n, "lhs", seed=5))
    assert not np.array_equal(u, unc.unit_sample(d, n, "lhs", seed=6))


@pytest.mark.parametrize("method", ["mc", "lhs", "sobol"])
def test_same_seed_same_bytes(method):
    spec = unc.parse(
        study_with({"load.mass": {"dist": "normal", "std": "1 kg"}, "pump.tip_clearance": {"tol": "2 um"}})
    )
    a, b = unc.sample(spec, 300, method, seed=11), unc.sample(spec, 300, method, seed=11)
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != unc.sample(spec, 300, method, seed=12).tobytes()


def test_saltelli_design_size():
    # Saltelli (2002) without second-order terms: N (d + 2) rows; N the largest power of two in the budget
    for d, n in ((1, 10), (3, 2000), (6, 1000)):
        rows = unc.unit_sample(d, n, "sobol", seed=0)
        base = rows.shape[0] // (d + 2)
        assert rows.shape == (base * (d + 2), d) and base & (base - 1) == 0
        assert rows.shape[0] <= n or base == 2
        assert 2 * base * (d + 2) > n


@settings(max_examples=25, deadline=None)
@given(
    low=st.floats(1.0, 50.0),
    width=st.floats(0.1, 20.0),
    mode_at=st.floats(0.0, 1.0),
    seed=st.integers(0, 2**31),
)
def test_sample_moments_match_the_closed_forms(low, width, mode_at, seed):
    high, mode = low + width, low + mode_at * width
    study = study_with(
        {
            "load.mass": {"dist": "uniform", "low": f"{low!r} kg", "high": f"{high!r} kg"},
            "load.coulomb": {"dist": "triangular", "low": f"{low!r} N", "mode": f"{mode!r} N", "high": f"{high!r} N"},
            "pump.speed": {"dist": "normal", "mean": "2000 rpm", "std": "20 rpm"},
        }
    )
    spec = unc.parse(study)
    x = unc.sample(spec, 4000, "lhs", seed=seed)
    uniform, tri, normal = spec.inputs
    assert uniform.mean == pytest.approx((low + high) / 2) and uniform.std == pytest.approx(width / math.sqrt(12))
    # triangular: mean (a + b + c)/3, variance (a^2 + b^2 + c^2 - ab - ac - bc)/18
    a, b, c = low, high, mode
    assert tri.mean == pytest.approx((a + b + c) / 3)
    assert tri.std == pytest.approx(math.sqrt((a * a + b * b + c * c - a * b - a * c - b * c) / 18))
    for j, item in enumerate(spec.inputs):
        # a Latin hypercube of 4000 stratifies each marginal: its mean and std are within 1 % of the std
        assert x[:, j].mean() == pytest.approx(item.mean, abs=0.01 * item.std)
        assert x[:, j].std() == pytest.approx(item.std, rel=0.01)
    assert x[:, 0].min() >= low and x[:, 0].max() <= high
    assert normal.params == pytest.approx((2000 * math.pi / 30, 20 * math.pi / 30))


def test_normal_is_sampled_within_six_std():
    (item,) = unc.parse(study_with({"load.mass": {"dist": "normal", "std": "1 kg"}})).inputs
    ends = item.ppf([0.0, 1.0])
    # Phi^-1(1e-9) = -5.9978 (the clip of TAIL), closed form by scipy's ndtri in the test
    from scipy.special import ndtri

    assert ends == pytest.approx([35.0 + ndtri(unc.TAIL), 35.0 - ndtri(unc.TAIL)])
    assert -6.0 < ndtri(unc.TAIL) < -5.99


def test_apply_sets_the_keys_and_keeps_the_original():
    study = study_with({"pump.tip_clearance": {"tol": "2 um"}, "fluid.temperature": {"tol": "5 K"}})
    spec = unc.parse(study)
    changed = unc.apply(study, [13e-6, 320.0], spec)
    assert changed.pump.tip_clearance == 13e-6 and changed.fluid.temperature == 320.0
    assert study.pump.tip_clearance == pytest.approx(12e-6)
    assert unc.apply(study, {"load.mass": 40.0}).load.mass == 40.0
    with pytest.raises(ValueError, match="2 inputs"):
        unc.apply(study, [1.0], spec)


def test_corners_are_the_box_of_the_ranges():
    study = study_with(
        {
            "load.mass": {"dist": "normal", "std": "2 kg"},
            "pump.tip_clearance": {"tol": ["-2 um", "+4 um"]},
            "fluid.temperature": {"dist": "triangular", "low": "40 degC", "mode": "45 degC", "high": "60 degC"},
        },
        corner_sigmas=2.0,
    )
    spec = unc.parse(study)
    rows = unc.corners(spec)
    assert len(rows) == 8 and len(set(rows)) == 8
    assert rows[0] == pytest.approx((31.0, 10e-6, 313.15))  # mean - 2 std, nominal - 2 um, low
    assert rows[-1] == pytest.approx((39.0, 16e-6, 333.15))
    assert unc.corners(spec, sigmas=3.0)[0][0] == pytest.approx(29.0)
    assert unc.nominal(spec) == pytest.approx((35.0, 12e-6, 323.15))  # the study's own values
