"""Bounded work and inputs that are kept: sensitivity sample counts decided before the work, the work estimate
of sub-steps, profile rows, robust samples and identification logs, spreads never dropped, studies that own
their data and refuse what is no study.

Sources: RBD-FAST's periodogram (Tarantola et al. 2006) of n samples has floor(n/2) frequencies above zero,
SALib's bootstrap draws int(n/2) samples; RK4's stability interval on the imaginary axis is |h lambda| <=
2 sqrt(2) (Hairer & Wanner, *Solving ODEs II*, sec. IV.2), and the hydraulic natural frequency
``w_h = sqrt(B a^2 / m (1/V_a + 1/V_b))`` (DESIGN's physics list) is an eigenvalue scale of the cylinder.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from vdesign import budget
from vdesign.batch.robust import RBD_HARMONICS, _rbd_fast, rbd_fast_reach
from vdesign.cli import app
from vdesign.study import Study, StudyError, load_study, parse_study

runner = CliRunner()
ROOT = Path(__file__).resolve().parent.parent


# ---------------------------------------------------------------------------------------- RBD-FAST
@pytest.mark.parametrize("n", [21, 22, 30, 39, 40, 41, 42, 43, 44, 45, 60])
def test_rbd_fast_gives_indices_and_confidences_only_where_the_counts_allow(n):
    """Indices from 2M + 2 samples (floor(n/2) > M harmonics), confidences from twice that (the bootstrap's
    halves); never a division by zero, never a half-width of exactly 0 for an output that varies."""
    rng = np.random.default_rng(n)
    X = rng.random((n, 3))
    y = X[:, 0] + 0.5 * X[:, 1] ** 2 + 0.1 * rng.standard_normal(n)
    first = 2 * RBD_HARMONICS + 2
    if n < first:
        assert "gives S1 from 22 samples" in (rbd_fast_reach(n) or "")
        return
    s1, conf = _rbd_fast(X, y, seed=0)
    assert all(math.isfinite(v) for v in s1)
    if n < 2 * first:
        assert all(math.isnan(c) for c in conf) and rbd_fast_reach(n) is not None
    else:
        assert all(c > 0.0 for c in conf) and rbd_fast_reach(n) is None


def test_rbd_fast_matches_salib_where_salib_works():
    from SALib.analyze import rbd_fast

    rng = np.random.default_rng(5)
    X = rng.random((200, 2))
    y = np.sin(3 * X[:, 0]) + X[:, 1]
    res = rbd_fast.analyze({"num_vars": 2, "names": ["a", "b"], "bounds": [[0, 1]] * 2}, X, y, M=RBD_HARMONICS,
                           num_resamples=100, conf_level=0.95, seed=3)  # fmt: skip
    s1, conf = _rbd_fast(X, y, seed=3)
    assert s1 == [float(v) for v in res["S1"]] and conf == [float(v) for v in res["S1_conf"]]


@pytest.mark.parametrize("n", [40, 41])
def test_robust_with_40_or_41_samples_completes_and_says_what_it_left_out(tmp_path, n):
    out = tmp_path / "out"
    args = ["robust", str(ROOT / "studies" / "robust_prototype.toml"), "-n", str(n), "-o", str(out), "--no-plots"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "S1_conf not computed" in result.output or "sensitivity: " in result.output
    import pandas as pd

    frame = pd.read_csv(out / "robust_sensitivity.csv")
    assert frame["S1"].notna().all() and frame["S1_conf"].isna().all()
    resumed = runner.invoke(app, [*args, "--resume"])
    assert resumed.exit_code == 0, resumed.output


# ------------------------------------------------------------------------------------------- budget
def _light_rig(mass: str) -> dict:
    """A 25/12 mm oil cylinder on a 20 mm stroke, unlike the thesis rig, with a load of ``mass``."""
    return {
        "name": "light",
        "pump": {"type": "vane", "speed": "1450 rpm", "stator_radius": "24 mm", "rotor_radius": "22.5 mm",
                 "depth": "20 mm", "max_offset": "1.2 mm", "vane_width": "3.3 mm", "vane_count": 4},
        "fluid": {"preset": "iso-vg-46", "effective_bulk_modulus": "1.2 GPa"},
        "cylinder": {"type": "double-rod", "bore": "25 mm", "rod": "12 mm", "stroke": "200 mm",
                     "dead_volume_a": "10 cm^3", "dead_volume_b": "10 cm^3"},
        "load": {"mass": mass, "viscous": "200 N*s/m"},
        "stator": {"model": "ideal", "travel": "1.2 mm"},
        "controller": {"type": "smc", "lambda": "60 1/s", "gain": "4e7 mm/s^3", "boundary_layer": "400 m/s^2"},
        "trajectory": {"type": "sine", "amplitude": "5 mm", "frequency": "1 Hz", "duration": "2 s"},
        "simulation": {"control_rate": "1 kHz"},
    }  # fmt: skip


@pytest.mark.parametrize("mass", ["1e-9 kg", "1e-6 kg", "1 g", "2 kg", "200 kg"])
def test_the_estimate_takes_the_sub_steps_the_plant_needs(mass):
    study = parse_study(_light_rig(mass))
    work = budget.estimate(study, "simulate")
    area = math.pi / 4 * (0.025**2 - 0.012**2)
    w_h = math.sqrt(1.2e9 * area**2 / study.load.mass * (2 / (10e-6 + area * 0.1)))
    # RK4 is unstable beyond |h lambda| = 2 sqrt(2): at least dt w_h / 2.83 sub-steps (a necessary condition)
    assert work.substeps >= max(2, math.floor(1e-3 * w_h / (2 * math.sqrt(2))))


def test_a_feather_load_is_refused_before_any_work(tmp_path):
    import tomli_w

    path = tmp_path / "light.toml"
    path.write_text(tomli_w.dumps(_light_rig("1e-9 kg")))
    t0 = time.perf_counter()
    result = runner.invoke(app, ["simulate", str(path), "-o", str(tmp_path / "out")])
    assert result.exit_code == 2 and "substeps" in result.output and "--force" in result.output, result.output
    assert time.perf_counter() - t0 < 30.0
    assert not (tmp_path / "out" / "trajectory.csv").exists()


@pytest.mark.parametrize(("rows", "duration"), [(10_000, "10 s"), (1_000_000, "2 s")])
def test_load_profile_rows_count_in_the_estimate(tmp_path, monkeypatch, rows, duration):
    import tomli_w

    monkeypatch.setenv("VDESIGN_COMPILE", "auto")  # the default a user runs with: the build's memory counts

    t = np.linspace(0.0, 2.0, rows)
    with open(tmp_path / "prof.csv", "w") as handle:
        handle.write("time_s,force_N\n")
        np.savetxt(handle, np.column_stack([t, 10.0 * np.sin(t)]), delimiter=",", fmt="%.6g")
    data = _light_rig("2 kg") | {"load": {"mass": "2 kg", "profile": {"file": "prof.csv"}}}
    data["trajectory"]["duration"] = duration
    (tmp_path / "s.toml").write_text(tomli_w.dumps(data))
    study = load_study(tmp_path / "s.toml")
    work = budget.estimate(study, "simulate")
    # 10^4 segments over 10^4 samples: the compiled loop's build holds 17 GB; 10^6 segments: hours of integration
    assert work.problems(), work
    result = runner.invoke(app, ["simulate", str(tmp_path / "s.toml"), "-o", str(tmp_path / "out")])
    assert result.exit_code == 2 and "load-profile segments" in result.output, result.output


def test_identify_on_a_huge_log_is_refused_from_its_row_count(tmp_path):
    rows = 2_000_000
    with open(tmp_path / "big.csv", "w") as handle:
        handle.write("time_s,u_V,y_mm\n")
        block = "\n".join(f"{i * 1e-3:.3f},{(i * 7919) % 13 - 6},{(i * 104729) % 17 - 8}" for i in range(10_000))
        for _ in range(rows // 10_000):
            handle.write(block.replace("\n", "\n") + "\n")  # the values repeat; only the count matters here
    work = budget.estimate_identify(tmp_path / "big.csv", "subspace")
    hankel = 2 * 20 * 2  # default horizon 2 * max_order 10 block rows, one input and one output
    assert work.memory == pytest.approx(rows * hankel * 8 * budget.SUBSPACE_COPIES)
    t0 = time.perf_counter()
    result = runner.invoke(app, ["identify", str(tmp_path / "big.csv"), "--method", "subspace", "-o",
                                 str(tmp_path / "out")])  # fmt: skip
    assert result.exit_code == 2 and "Hankel" in result.output, result.output
    assert time.perf_counter() - t0 < 30.0


@pytest.mark.parametrize(("samples", "verify"), [(1_000_000, True), (200_000, False), (20_000, True)])
def test_robust_samples_times_verification_are_refused_before_the_plan(tmp_path, samples, verify):
    args = ["robust", str(ROOT / "studies" / "robust_prototype.toml"), "-n", str(samples), "-o", str(tmp_path)]
    t0 = time.perf_counter()
    result = runner.invoke(app, args + (["--verify"] if verify else []))
    assert result.exit_code == 2 and "refused before any work" in result.output, result.output
    assert time.perf_counter() - t0 < 30.0


# -------------------------------------------------------------------------- spreads and study data
def test_a_spread_given_twice_is_refused_naming_both_spellings():
    inputs = {"pump.tip_clearance": {"tol": "2 um"}, "pump": {"tip_clearance": {"tol": "5 um"}}}
    with pytest.raises(StudyError, match=r'"pump.tip_clearance" in \[uncertainty.inputs\] and as '
                                         r"\[uncertainty.inputs.pump\] tip_clearance"):  # fmt: skip
        parse_study({"uncertainty": {"inputs": inputs}})


def test_an_aliased_key_is_uncertain_under_its_file_name():
    study = parse_study({"controller": {"type": "smc", "lambda": "20 1/s", "gain": "1e7 mm/s^3"},
                         "uncertainty": {"inputs": {"controller.lambda": {"tol": "2 1/s"}}}})  # fmt: skip
    from vdesign import uncertainty

    (spread,) = uncertainty.parse(study).inputs
    assert spread.unit == "1/s" and spread.params == pytest.approx((18.0, 22.0))
    with pytest.raises(StudyError, match="did you mean 'lambda'"):
        parse_study({"uncertainty": {"inputs": {"controller.lambda_": {"tol": "2 1/s"}}}})


def test_a_study_owns_its_data():
    data = {"cylinder": {"bore": "25 mm"}, "load": {"mass": "3 kg"}}
    study = Study.from_dict(data, name="mine")
    data["cylinder"]["bore"] = "99 mm"
    data["load"] = {"mass": "1 g"}
    changed = study.with_changes({"trajectory.duration": "1 s"})
    assert study.cylinder.bore == changed.cylinder.bore == pytest.approx(0.025)
    assert changed.load.mass == pytest.approx(3.0)
    from vdesign.batch.engine import apply_inputs

    assert apply_inputs(study.raw, [("load.viscous", 5.0)])["cylinder"]["bore"] == "25 mm"


def _nested(depth: int) -> dict:
    node: dict = {}
    root = node
    for _ in range(depth):
        node["a"] = {}
        node = node["a"]
    return root


@pytest.mark.parametrize("data", [None, 3, "pump", ["pump"], (("pump", {}),), _nested(10_000), {1: {}},
                                  {"pump": {2: "x"}}, {"pump": {"speed": object()}}])  # fmt: skip
def test_what_is_no_study_mapping_is_one_study_error(data):
    with pytest.raises(StudyError) as info:
        Study.from_dict(data)  # type: ignore[arg-type]
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("changes", [["load.mass"], "load.mass=1", {"": 1}, {"load..mass": 1}, {3: 1}])
def test_with_changes_refuses_what_is_no_mapping_of_dotted_keys(changes):
    with pytest.raises(StudyError):
        Study.from_dict({"load": {"mass": "1 kg"}}).with_changes(changes)  # type: ignore[arg-type]
