"""Cold start of ``vdesign design``: the warm-start GP without importing cvxpy, with the same starts bit for bit.

Expected values and their sources:
- cvxpy's own solve of the same GP (``problem.solve(gp=True, solver=cp.CLARABEL)`` on
  :func:`vdesign.sizing.warmstart._build_gp`, one problem object re-solved over the vane counts, as the code
  did before the stored cone program), for requirements drawn at random unlike the thesis rig (bore, rod,
  mass, frequency, pressure, oil, speed) and all three objectives: the starts must be *equal* (``==`` on every
  float), because IPOPT's iterations and every printed digit of ``design.csv`` follow from them;
- the same comparison after the stored program is loaded from the cache folder in a new process state, after
  the stored file is corrupted, and with a cache folder that cannot be written;
- cvxpy's problem data for Clarabel (``problem.get_problem_data``: ``c``, ``A``, ``b``), byte for byte, which
  the scipy-free products of :class:`vdesign.sizing.warmstart._ConeProgram` must reproduce;
- a fresh interpreter's ``sys.modules``: with the cache filled, a design imports neither cvxpy nor scipy.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "studies" / "prototype_design.toml"


def _requirement(inputs: list[tuple[str, Any]], study: Path = BASE) -> tuple[Any, Any]:
    from vdesign.batch.engine import apply_inputs
    from vdesign.schema import DesignSection
    from vdesign.sizing.requirements import requirements_from_study
    from vdesign.study import load_study, parse_study

    raw = apply_inputs(load_study(study).raw, inputs)
    parsed = parse_study(raw, name="cold")
    return requirements_from_study(parsed), parsed.design if parsed.design is not None else DesignSection()


def _cvxpy_starts(req: Any, design: Any, objective: str, counts: range) -> list[np.ndarray | None]:
    """The starts as cvxpy itself computes them: one parametrised problem re-solved per vane count."""
    import cvxpy as cp

    from vdesign.sizing import warmstart as ws

    lo, hi = ws.bounds_mm(req, design)
    problem = v = params = None
    out: list[np.ndarray | None] = []
    for N in counts:
        values = ws._coefficients(req, design, objective, N)
        if problem is None:
            problem, v, params = ws._build_gp(values, objective)
        params["coefficients"].value = np.array([values[n] for n in ws._scalar_names(values)], dtype=float)
        params["lo"].value, params["hi"].value = values["lo"], values["hi"]
        try:
            problem.solve(gp=True, solver=cp.CLARABEL)
        except cp.error.SolverError:
            out.append(None)
            continue
        ok = problem.status in ("optimal", "optimal_inaccurate") and v.value is not None
        out.append(np.clip(np.asarray(v.value, dtype=float), lo, hi) if ok else None)
    return out


def _our_starts(req: Any, design: Any, objective: str, counts: range) -> list[np.ndarray | None]:
    from vdesign.sizing import warmstart as ws

    ws._CACHE.clear()  # a new process: the structure comes from the cache folder (or is compiled)
    return [ws.geometric_start(req, N, design, objective) for N in counts]


def _same(a: list[np.ndarray | None], b: list[np.ndarray | None]) -> bool:
    return len(a) == len(b) and all(
        (x is None and y is None) or (x is not None and y is not None and np.array_equal(x, y))
        for x, y in zip(a, b, strict=True)
    )


# ---------------------------------------------------------------------------------------------- the same bits
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    bore=st.sampled_from(["19.05 mm", "25 mm", "32 mm"]),
    rod=st.sampled_from([None, "8 mm", "12 mm"]),
    mass=st.sampled_from(["10 kg", "3 kg", "40 kg"]),
    frequency=st.sampled_from(["5 Hz", "2 Hz", "3.5 Hz"]),
    pressure=st.sampled_from(["10 bar", "25 bar"]),
    oil=st.sampled_from(["water", "iso-vg-32"]),
    speed=st.sampled_from(["1750 rpm", "3000 rpm"]),
    objective=st.sampled_from(["mass", "envelope", "input_energy"]),
)
def test_the_stored_cone_program_gives_cvxpys_starts_bit_for_bit(
    tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch, **case: Any
) -> None:
    monkeypatch.setenv("VDESIGN_CACHE", str(tmp_path_factory.mktemp("cache")))
    inputs: list[tuple[str, Any]] = [
        ("cylinder.bore", case["bore"]),
        ("load.mass", case["mass"]),
        ("requirements.frequency", case["frequency"]),
        ("requirements.max_pressure", case["pressure"]),
        ("fluid", {"preset": case["oil"]}),
        ("pump.speed", case["speed"]),
        ("design.objective", case["objective"]),
    ]
    if case["rod"] is not None:
        inputs.append(("requirements.rod", case["rod"]))
    req, design = _requirement(inputs)
    counts = range(3, 9)
    expected = _cvxpy_starts(req, design, design.objective, counts)
    compiled = _our_starts(req, design, design.objective, counts)  # cache empty: compiled, then stored
    loaded = _our_starts(req, design, design.objective, counts)  # from the stored file
    assert _same(compiled, expected)
    assert _same(loaded, expected)
    assert any(z is not None for z in expected)


@pytest.mark.parametrize("study", ["prototype_design", "eha_charged", "eha_single_rod"])
def test_every_shipped_design_study_gets_cvxpys_starts(
    study: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("VDESIGN_CACHE", str(tmp_path))
    req, design = _requirement([], ROOT / "studies" / f"{study}.toml")
    counts = range(design.vane_counts[0], design.vane_counts[1] + 1)
    expected = _cvxpy_starts(req, design, design.objective, counts)
    assert _same(_our_starts(req, design, design.objective, counts), expected)
    assert _same(_our_starts(req, design, design.objective, counts), expected)
    assert len(list(tmp_path.glob("gp-*.npz"))) == 1


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    scale=st.lists(st.floats(0.25, 4.0), min_size=3, max_size=3),
    objective=st.sampled_from(["mass", "envelope", "input_energy"]),
)
def test_the_solver_data_are_cvxpys_byte_for_byte(
    tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch, scale: list[float], objective: str
) -> None:
    import cvxpy as cp

    from vdesign.sizing import warmstart as ws

    monkeypatch.setenv("VDESIGN_CACHE", str(tmp_path_factory.mktemp("cache")))
    req, design = _requirement([("design.objective", objective), ("requirements.rod", "6 mm")])
    values = ws._coefficients(req, design, objective, 5)
    key = (objective, values["exponent"], tuple(sorted(k for k, v in values.items() if ws._scalar_zero(v))))
    program = ws._ConeProgram.of(key, values, objective)
    problem, _, params = ws._build_gp(values, objective)
    # parameter values off the study's (scaled, one coefficient set to exactly 1: a zero log-parameter)
    coefficients = np.array([values[n] for n in ws._scalar_names(values)], dtype=float) * scale[0]
    coefficients[0] = 1.0
    lo, hi = np.asarray(values["lo"]) * scale[1], np.asarray(values["hi"]) * scale[1] * scale[2]
    params["coefficients"].value, params["lo"].value, params["hi"].value = coefficients, lo, hi
    problem.get_problem_data(cp.CLARABEL, gp=True)  # the first call compiles; the second takes the DPP path
    data, _, _ = problem.get_problem_data(cp.CLARABEL, gp=True)
    ours = program.data({"coefficients": coefficients, "lo": lo, "hi": hi})
    assert ours is not None
    _, q, A, b = ours
    theirs = data["A"].tocsc()
    assert q.tobytes() == np.asarray(data["c"], dtype=float).tobytes()
    assert b.tobytes() == np.asarray(data["b"], dtype=float).tobytes()
    assert A.shape == theirs.shape and A.has_canonical_format == theirs.has_canonical_format
    assert A.data.tobytes() == theirs.data.tobytes()
    assert np.array_equal(A.indices, theirs.indices) and np.array_equal(A.indptr, theirs.indptr)


def test_a_corrupt_or_unwritable_cache_only_costs_a_compile(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("VDESIGN_CACHE", str(tmp_path))
    req, design = _requirement([("requirements.frequency", "3 Hz")])
    counts = range(3, 7)
    expected = _cvxpy_starts(req, design, design.objective, counts)
    assert _same(_our_starts(req, design, design.objective, counts), expected)
    (stored,) = tmp_path.glob("gp-*.npz")
    good = dict(np.load(stored))
    for damage in (b"", b"PK\x03\x04 not a zip", stored.read_bytes()[: stored.stat().st_size // 2]):
        stored.write_bytes(damage)
        assert _same(_our_starts(req, design, design.objective, counts), expected)
    # a readable file whose arrays do not fit together (row indices out of range, a missing array)
    for broken in ({**good, "index": good["index"] + 10_000}, {k: v for k, v in good.items() if k != "layout"}):
        np.savez(stored, **broken)
        assert _same(_our_starts(req, design, design.objective, counts), expected)
    blocked = tmp_path / "file"
    blocked.write_text("a file where the cache folder should be")
    monkeypatch.setenv("VDESIGN_CACHE", str(blocked / "cache"))
    assert _same(_our_starts(req, design, design.objective, counts), expected)


def test_a_nonpositive_coefficient_gives_no_start_instead_of_an_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from vdesign.sizing import warmstart as ws

    monkeypatch.setenv("VDESIGN_CACHE", str(tmp_path))
    req, design = _requirement([])
    values = ws._coefficients(req, design, design.objective, 4)
    key = (design.objective, values["exponent"], ())
    program = ws._ConeProgram.of(key, values, design.objective)
    coefficients = np.array([values[n] for n in ws._scalar_names(values)], dtype=float)
    good = {"coefficients": coefficients, "lo": values["lo"], "hi": values["hi"]}
    assert program.solve(good) is not None
    for bad in (-1.0, 0.0, np.nan, np.inf):
        changed = coefficients.copy()
        changed[0] = bad
        assert program.solve({**good, "coefficients": changed}) is None


# --------------------------------------------------------------------------------------------- the cold path
def test_a_design_with_the_cache_filled_imports_neither_cvxpy_nor_scipy(tmp_path: Path) -> None:
    env = {**os.environ, "VDESIGN_CACHE": str(tmp_path), "PYTHONPATH": str(ROOT)}
    code = (
        "import sys\n"
        "from vdesign.sizing import run_design\n"
        "from vdesign.study import load_study\n"
        f"result = run_design(load_study({str(BASE)!r}))\n"
        "assert any(row.start == 'gp' for row in result.rows)\n"
        "print(sorted(m for m in ('cvxpy', 'scipy.stats', 'scipy.sparse') if m in sys.modules))\n"
    )
    first = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert "cvxpy" in first.stdout  # an empty cache: cvxpy compiles the GP once
    again = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert again.stdout.strip() == "[]"


def test_a_cache_file_with_non_finite_wrong_typed_or_unreadable_arrays_is_rebuilt(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Adversarial input: a stored program whose arrays are all there and fit together by shape but
    hold NaN / inf (a damaged disk, a hand-edited file) was used as is, so every warm start failed silently
    and the file was never rebuilt; integer, complex or text arrays, a directory named like the file and a file
    the process may not read must all cost one compile. Expected: cvxpy's own starts, for a requirement unlike
    the thesis rig (oil feed axis, 1450 rpm)."""
    from vdesign.sizing import warmstart as ws

    monkeypatch.setenv("VDESIGN_CACHE", str(tmp_path))
    req, design = _requirement([], ROOT / "tests" / "data" / "feed_axis.toml")
    counts = range(5, 8)
    expected = _cvxpy_starts(req, design, design.objective, counts)
    assert any(s is not None for s in expected)
    assert _same(_our_starts(req, design, design.objective, counts), expected)
    (stored,) = tmp_path.glob("gp-*.npz")
    good = dict(np.load(stored))
    damaged = [
        {**good, "q_data": np.full_like(good["q_data"], np.nan)},
        {**good, "a_data": np.where(np.arange(good["a_data"].size) == 0, np.inf, good["a_data"])},
        {**good, "q_data": good["q_data"].astype(np.int64)},
        {**good, "a_data": good["a_data"].astype(complex)},
        {**good, "layout": good["layout"].astype(str)},
    ]
    for broken in damaged:
        np.savez(stored, **broken)
        assert _same(_our_starts(req, design, design.objective, counts), expected)
        assert ws._consistent(dict(np.load(stored)))  # rebuilt, not left damaged
    stored.unlink()
    stored.mkdir()  # a directory where the file should be: compiled every time, never an error
    assert _same(_our_starts(req, design, design.objective, counts), expected)
    stored.rmdir()
    np.savez(stored, **good)
    real_load = np.load

    def unreadable(path: Any, *args: Any, **kwargs: Any) -> Any:  # the tests run as root: chmod 000 reads anyway
        if Path(path) == stored:
            raise PermissionError(13, "Permission denied", str(path))
        return real_load(path, *args, **kwargs)

    monkeypatch.setattr(ws.np, "load", unreadable)
    assert _same(_our_starts(req, design, design.objective, counts), expected)
