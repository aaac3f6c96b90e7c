"""The compiled closed loop (vdesign.codegen, vdesign.simulation): equal to the interpreted loop, cached by
structure, safe under concurrent builds, and an interpreted fallback with one warning without a compiler.

Expected values come from independent evaluations in the tests: the interpreted CasADi function (the same
loop evaluated by CasADi's virtual machine, ``VDESIGN_COMPILE=never``), the loop with its numbers built in
(``vdesign.closedloop._Loop``: the path every run took before the compiled one) and the plant's own numpy
formulas.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import warnings
from collections import OrderedDict
from dataclasses import dataclass, replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rig import thesis

import vdesign.closedloop as closed
import vdesign.codegen as codegen
import vdesign.simulation as sim
from vdesign.assemble import setup_from_study
from vdesign.study import parse_study

HAS_CC = codegen.compiler() is not None
needs_cc = pytest.mark.skipif(not HAS_CC, reason="no C compiler on this machine (the fallback is tested below)")


def _own_rig(duration: float = 1.2) -> dict:
    """A rig unlike the thesis one: 32/18 mm double-rod cylinder in oil, 45 kg with Coulomb friction, 2 kHz
    control, SMC with its own gains, a 0.6 Hz sine of 12 mm."""
    return {
        "plant": {"type": "pump-cylinder"},
        "pump": {
            "type": "vane",
            "speed": "1450 rpm",
            "stator_radius": "24 mm",
            "rotor_radius": "22.5 mm",
            "depth": "20 mm",
            "max_offset": "1.2 mm",
            "vane_width": "3.3 mm",  # the thesis' vanes and count (Table I)
            "vane_count": 4,
        },
        "fluid": {"preset": "iso-vg-46", "effective_bulk_modulus": "0.9 GPa"},
        "cylinder": {
            "type": "double-rod",
            "bore": "32 mm",
            "rod": "18 mm",
            "stroke": "250 mm",
            "dead_volume_a": "30 cm^3",
            "dead_volume_b": "25 cm^3",
            "precharge": "12 bar",
        },
        "load": {"mass": "45 kg", "viscous": "900 N*s/m", "coulomb": "35 N"},
        "stator": {"model": "ideal", "travel": "1.2 mm"},
        "controller": {"type": "smc", "lambda": "60 1/s", "gain": "4e7 mm/s^3", "boundary_layer": "400 m/s^2"},
        "trajectory": {"type": "sine", "amplitude": "12 mm", "frequency": "0.6 Hz", "duration": f"{duration} s"},
        "simulation": {"control_rate": "2 kHz", "integrator": "rk"},
    }


def _thesis(duration: float = 1.2) -> dict:
    # the thesis rig's values (tests/rig.py) with the SMC tuned to it, charged to 5 bar as the thesis studies are
    # (at 1 atm the chambers sit at vapour pressure, where the run is too sensitive to compare two builds to 1e-12)
    trajectory = {"type": "sine", "amplitude": "20 mm", "frequency": "1 Hz", "duration": f"{duration} s"}
    return thesis({"trajectory": trajectory, "controller": {"type": "smc"}, "cylinder": {"precharge": "5 bar"}})


@pytest.fixture
def fresh(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    """An empty cache folder and an empty in-process structure memo; the one-warning flag reset."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("VDESIGN_CACHE", str(cache))
    monkeypatch.setattr(closed, "_STRUCTURES", OrderedDict())
    monkeypatch.setattr(codegen, "_warned", False)
    return cache


def _run(data: dict, mode: str, monkeypatch: pytest.MonkeyPatch, name: str = "case") -> sim.SimulationResult:
    monkeypatch.setenv("VDESIGN_COMPILE", mode)
    monkeypatch.setattr(closed, "_STRUCTURES", OrderedDict())
    return sim.simulate(setup_from_study(parse_study(data, name=name)))


def _arrays(res: sim.SimulationResult) -> np.ndarray:
    parts = [res.states.ravel(), res.offset_command, *res.outputs.values(), *res.energy.values()]
    return np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts])


def _assert_close(a: np.ndarray, b: np.ndarray, rtol: float) -> None:
    assert a.shape == b.shape
    assert np.array_equal(np.isnan(a), np.isnan(b))
    ok = ~np.isnan(a)
    scale = np.maximum(np.abs(a[ok]), np.abs(b[ok]))
    assert np.all(np.abs(a[ok] - b[ok]) <= rtol * scale)


# ------------------------------------------------------------------------------ compiled == interpreted
@needs_cc
@pytest.mark.parametrize("case", [_own_rig, _thesis])
def test_compiled_loop_equals_interpreted_loop(case, fresh, monkeypatch):
    """Compiled C and CasADi's VM evaluate one function: equal to 1e-12 relative, sample by sample."""
    compiled = _run(case(), "always", monkeypatch)
    interpreted = _run(case(), "never", monkeypatch)
    assert compiled.status == interpreted.status == "ok"
    assert list(fresh.glob("*.so")), "the compiled path did not run"
    _assert_close(_arrays(compiled), _arrays(interpreted), 1e-12)


@needs_cc
def test_compiled_loop_is_deterministic(fresh, monkeypatch):
    """Two runs (a fresh build, then a cache hit) give the same bytes."""
    first = _run(_own_rig(), "always", monkeypatch)
    second = _run(_own_rig(), "always", monkeypatch)
    assert _arrays(first).tobytes() == _arrays(second).tobytes()


@pytest.mark.parametrize("case", [_own_rig, _thesis])
def test_parametrised_loop_agrees_with_the_loop_with_numbers_built_in(case, fresh, monkeypatch):
    """The loop whose numbers are inputs and the former loop with them as constants differ only by rounding
    (CasADi folds constants in the latter, (2 x) 3 -> 6 x). The closed loop amplifies rounding; the yardstick
    is the former loop started one rounding unit away (initial chamber pressure times 1 + 2^-52): the two
    loops may differ by no more than 100 times what that perturbation does, plus 1e-12 of each state's range.
    """
    monkeypatch.setenv("VDESIGN_COMPILE", "never")
    setup = setup_from_study(parse_study(case(), name="case"))
    new = sim.simulate(setup)
    assert isinstance(closed.parametric_loop(setup, 10), closed._ParamLoop)
    t = new.time
    ref = sim.sample(setup.trajectory, t)
    inputs = np.vstack([ref.position, ref.velocity, ref.acceleration, ref.jerk, t, np.zeros_like(t)])
    old_loop = closed._Loop(setup, t.size)
    rec, _, status, _ = sim._run_chunks(old_loop, inputs, t)
    old = old_loop.unpack(rec)[0]
    old_loop.s0 = old_loop.s0.copy()
    old_loop.s0[2] *= 1.0 + 2.0**-52
    nudged = old_loop.unpack(sim._run_chunks(old_loop, inputs, t)[0])[0]
    assert status == new.status == "ok"
    span = np.ptp(old, axis=0)
    assert np.all(np.abs(new.states - old) <= 100.0 * np.abs(nudged - old).max(axis=0) + 1e-12 * span)


# ------------------------------------------------------------------------------------- cache by structure
@needs_cc
def test_one_library_serves_every_numeric_variant(fresh, monkeypatch):
    """Mass, friction, bulk modulus, gains and amplitude are inputs: five variants, one build; each matches its
    own interpreted run."""
    monkeypatch.setenv("VDESIGN_COMPILE", "always")
    rng = np.random.default_rng(7)
    for _ in range(5):
        data = _own_rig(0.6)
        data["load"]["mass"] = f"{rng.uniform(5, 80):.6g} kg"
        data["load"]["coulomb"] = f"{rng.uniform(5, 60):.6g} N"
        data["fluid"]["effective_bulk_modulus"] = f"{rng.uniform(0.3, 1.5):.6g} GPa"
        data["controller"]["lambda"] = f"{rng.uniform(20, 90):.6g} 1/s"
        data["trajectory"]["amplitude"] = f"{rng.uniform(3, 20):.6g} mm"
        compiled = sim.simulate(setup_from_study(parse_study(data, name="v")))
        interpreted = _run(data, "never", monkeypatch)
        monkeypatch.setenv("VDESIGN_COMPILE", "always")
        _assert_close(_arrays(compiled), _arrays(interpreted), 1e-12)
    assert len(list(fresh.glob("*.so"))) == 1


def test_cache_dir_precedence(monkeypatch, tmp_path):
    """$VDESIGN_CACHE, else $XDG_CACHE_HOME/vdesign, else ~/.cache/vdesign (the XDG base directory rule)."""
    monkeypatch.setenv("VDESIGN_CACHE", str(tmp_path / "a"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert codegen.cache_dir() == tmp_path / "a"
    monkeypatch.delenv("VDESIGN_CACHE")
    assert codegen.cache_dir() == tmp_path / "x" / "vdesign"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert codegen.cache_dir() == tmp_path / "home" / ".cache" / "vdesign"


def test_key_changes_with_source_compiler_and_flags(monkeypatch):
    """The cache key covers the generated source, the compiler and the flags."""
    a = codegen.source_key("int f;", ["/bin/true"])
    assert a == codegen.source_key("int f;", ["/bin/true"])
    assert a != codegen.source_key("int g;", ["/bin/true"])
    assert a != codegen.source_key("int f;", ["/bin/true", "-m64"])
    monkeypatch.setattr(codegen, "FLAGS", ("-O3", "-fPIC", "-shared"))
    assert a != codegen.source_key("int f;", ["/bin/true"])


def _square_function() -> ca.Function:
    x = ca.SX.sym("x", 3)
    c = ca.SX.sym("c")
    return ca.Function("vdesign_square", [x, c], [c * x * x + 1.0])


def _compile_in_child(cache: str) -> str:
    os.environ["VDESIGN_CACHE"] = cache
    fun = codegen.compiled(_square_function())
    return "none" if fun is None else str(np.array(fun([1.0, 2.0, 3.0], 0.5)).ravel().tolist())


@needs_cc
def test_concurrent_builds_of_one_key(tmp_path):
    """Four processes build the same key at once: each loads a working library, one file remains, no temp."""
    cache = tmp_path / "shared"
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(4) as pool:
        results = pool.map(_compile_in_child, [str(cache)] * 4)
    assert results == [str([1.5, 3.0, 5.5])] * 4  # c x^2 + 1 at c = 1/2
    assert len(list(cache.glob("*.so"))) == 1
    assert not [p for p in cache.iterdir() if p.name.startswith(".build-")]


# ------------------------------------------------------------------------------------------- fallback
@pytest.mark.parametrize("how", ["no compiler on PATH", "CC=/bin/false", "CC is not a program"])
def test_without_a_working_compiler_the_loop_runs_interpreted_with_one_warning(how, fresh, monkeypatch, tmp_path):
    if how == "no compiler on PATH":
        monkeypatch.delenv("CC", raising=False)
        empty = tmp_path / "bin"
        empty.mkdir()
        monkeypatch.setenv("PATH", str(empty))
    elif how == "CC=/bin/false":
        monkeypatch.setenv("CC", "/bin/false")
    else:
        monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = _run(_own_rig(0.3), "always", monkeypatch)
        again = _run(_thesis(0.3), "always", monkeypatch)
    messages = [str(w.message) for w in caught if issubclass(w.category, codegen.CompileWarning)]
    assert len(messages) == 1 and "\n" not in messages[0] and "interpreted" in messages[0]
    assert first.status == again.status == "ok"
    assert not list(fresh.glob("*.so"))
    monkeypatch.delenv("CC", raising=False)
    reference = _run(_own_rig(0.3), "never", monkeypatch)
    assert _arrays(first).tobytes() == _arrays(reference).tobytes()


def test_bad_compile_mode_names_the_variable(fresh, monkeypatch):
    with pytest.raises(ValueError, match="VDESIGN_COMPILE"):
        _run(_thesis(0.05), "sometimes", monkeypatch)


@needs_cc
def test_short_runs_are_not_compiled_until_they_add_up(fresh, monkeypatch):
    """auto: a structure is built once its samples in this process reach COMPILE_SAMPLES, not before."""
    monkeypatch.setenv("VDESIGN_COMPILE", "auto")
    monkeypatch.setattr(closed, "COMPILE_SAMPLES", 3000)
    runs = [sim.simulate(setup_from_study(parse_study(_own_rig(0.5), name="s"))) for _ in range(4)]  # 1000 each
    assert [r.status for r in runs] == ["ok"] * 4
    assert len(list(fresh.glob("*.so"))) == 1
    (structure,) = [v for v in closed._STRUCTURES.values() if v is not None]
    assert structure.compiled is not None and structure.samples == 4000


# ------------------------------------------------------------------------------------------ parametrise
@dataclass(frozen=True)
class _Inner:
    a: float
    mode: str
    arr: tuple[float, ...]


@dataclass(frozen=True)
class _Outer:
    inner: _Inner
    k: float
    n: int
    limit: float
    opt: float | None = None

    def __post_init__(self) -> None:
        if not self.k != 0.0:
            raise ValueError("k must not be zero")


finite = st.floats(min_value=-1e9, max_value=1e9, allow_nan=False).filter(lambda v: v != 0.0)


@settings(max_examples=60, deadline=None)
@given(a=finite, k=finite, b=finite, c=finite, n=st.integers(0, 5))
def test_parametrise_lifts_nonzero_floats_and_keeps_the_rest(a, k, b, c, n):
    obj = _Outer(_Inner(a, "x", (b, 0.0, c)), k, n, math.inf)
    copy, sig, values, symbols = codegen.parametrise(obj, ca.SX)
    assert values == [a, b, c, k]  # walk order: inner.a, inner.arr, then k
    assert copy.n == n and copy.limit == math.inf and copy.inner.mode == "x" and copy.inner.arr[1] == 0.0
    # an expression of the copy, evaluated at the values, is the same expression on the numbers
    expr = copy.inner.a * copy.k + copy.inner.arr[0] / copy.inner.arr[2]
    fun = ca.Function("e", [ca.vertcat(*symbols)], [expr])
    assert float(fun(values)) == pytest.approx(a * k + b / c, rel=1e-12, abs=1e-300)
    new_k = k + 1.0 or 1.0  # any other non-zero value (a zero would change the structure)
    other = codegen.parametrise(_Outer(_Inner(2 * a, "x", (3.0, 0.0, -c)), new_k, n, math.inf), ca.SX)[1]
    assert other == sig
    assert codegen.parametrise(_Outer(_Inner(a, "y", (b, 0.0, c)), k, n, math.inf), ca.SX)[1] != sig
    assert codegen.parametrise(_Outer(_Inner(a, "x", (b, 1.0, c)), k, n, math.inf), ca.SX)[1] != sig
    assert codegen.parametrise(_Outer(_Inner(a, "x", (b, 0.0, c)), k, n + 1, math.inf), ca.SX)[1] != sig


def test_parametrise_refuses_unknown_objects():
    class Slots:
        __slots__ = ("x",)

        def __init__(self) -> None:
            self.x = 1.0

    with pytest.raises(codegen.NotParametric):
        codegen.parametrise((Slots(),), ca.SX)


def test_symbols_only_makes_float_of_a_symbol_an_error():
    """CasADi gives nan for float(symbol) (so math.sqrt(symbol) is nan); inside the guard it raises."""
    x = ca.SX.sym("x")
    assert math.isnan(math.sqrt(x))
    with codegen.symbols_only(), pytest.raises(codegen.NotParametric):
        math.sqrt(x)
    with codegen.symbols_only():
        assert float(ca.SX(2.5)) == 2.5  # constants still convert
    assert math.isnan(float(x))  # restored


def test_a_plant_that_needs_numbers_runs_with_them_built_in(fresh, monkeypatch):
    """A plant formula that calls math.sqrt on a parameter cannot take symbols: the run takes the former path
    (numbers built in) and gives its result."""
    from vdesign.plants import pump_cylinder as pc

    setup = setup_from_study(parse_study(_own_rig(0.2), name="n"))
    f0 = setup.plant.f

    def f_numbers(t, x, u, p):
        return f0(t, x, u, p) * (math.sqrt(p.load.mass) / math.sqrt(p.load.mass))

    plant = replace(pc.PUMP_CYLINDER, f=f_numbers)
    odd = replace(setup, plant=plant)
    monkeypatch.setenv("VDESIGN_COMPILE", "never")
    assert closed.parametric_loop(odd, 400) is None
    res = sim.simulate(odd)
    assert res.status == "ok"
    plain = sim.simulate(setup)  # sqrt(m)/sqrt(m) = 1: the same plant, through the parametrised loop
    span = np.ptp(plain.states, axis=0)
    assert np.all(np.abs(res.states - plain.states) <= 1e-9 * span)


@needs_cc
def test_a_cache_hit_keyed_by_a_smaller_function_does_not_build_the_big_one(fresh):
    """key_of: the key comes from the one-sample function; on a hit the block is neither built nor generated."""
    small = _square_function()
    calls = []

    def block() -> ca.Function:
        calls.append(1)
        x = ca.MX.sym("x", 3)
        c = ca.MX.sym("c")
        return ca.Function("vdesign_block_test", [x, c], [small(x, c) * 2.0])

    block.__name__ = "vdesign_block_test"
    first = codegen.compiled(block, key_of=small)
    assert calls == [1]

    def refuse() -> ca.Function:
        raise AssertionError("built on a cache hit")

    refuse.__name__ = "vdesign_block_test"
    second = codegen.compiled(refuse, key_of=small)
    assert float(first([1.0, 2.0, 3.0], 2.0)[2]) == float(second([1.0, 2.0, 3.0], 2.0)[2]) == 2.0 * (2.0 * 9.0 + 1.0)


# ------------------------------------------------------------------- cache key from the structure's inputs
def _structure(data: dict, monkeypatch: pytest.MonkeyPatch) -> closed._Structure:
    monkeypatch.setenv("VDESIGN_COMPILE", "never")  # always built: its symbols are there to compare
    monkeypatch.setattr(closed, "_STRUCTURES", OrderedDict())
    loop = closed.parametric_loop(setup_from_study(parse_study(data, name="k")), 10)
    assert isinstance(loop, closed._ParamLoop)
    return loop.structure


def _variants() -> list[dict]:
    """The own rig and variants: numbers only (same structure), and structure changes (a zero friction term
    drops out, another cylinder type, more RK sub-steps)."""
    base = _own_rig(0.2)
    heavier = _own_rig(0.2)
    heavier["load"]["mass"] = "70 kg"
    heavier["controller"]["lambda"] = "35 1/s"
    no_coulomb = _own_rig(0.2)
    no_coulomb["load"]["coulomb"] = "0 N"
    no_viscous = _own_rig(0.2)
    no_viscous["load"]["viscous"] = "0 N*s/m"
    single = _own_rig(0.2)
    single["cylinder"] = {"type": "single-rod", "bore": "40 mm", "rod": "22 mm", "stroke": "200 mm"}
    single["circuit"] = {"type": "single-rod-pocv", "charge_pressure": "15 bar"}
    finer = _own_rig(0.2)
    finer["simulation"]["substeps"] = 9
    return [base, heavier, no_coulomb, no_viscous, single, finer]


def test_structure_key_is_equal_exactly_when_the_generated_loop_is(fresh, monkeypatch):
    """The key is taken without generating C; the expected equalities come from the generated C itself: two
    setups share a key if and only if their one-sample loops generate the same source."""
    structures = [_structure(v, monkeypatch) for v in _variants()]
    keys = [s.key for s in structures]
    sources = [codegen.generate(s.step) for s in structures]
    assert all(k is not None and len(k) == 64 for k in keys)
    assert keys[0] == keys[1] and sources[0] == sources[1]  # numbers only
    for i in range(len(keys)):
        for j in range(i + 1, len(keys)):
            assert (keys[i] == keys[j]) == (sources[i] == sources[j]), (i, j)
    assert len(set(keys)) == 5


def test_structure_key_follows_the_package_source(monkeypatch):
    """A change of the code that builds the loop (the package hash) gives a new key; a closure has none."""
    key = codegen.structure_key("loop", 3, (math.sqrt, np.arange(3.0)))
    assert codegen.package_hash() == codegen.package_hash() and len(codegen.package_hash()) == 64
    monkeypatch.setattr(codegen, "_package_hash", "0" * 64)
    assert codegen.structure_key("loop", 3, (math.sqrt, np.arange(3.0))) != key
    assert codegen.structure_key("loop", 3, (math.sqrt, np.arange(3.0) + 1.0)) != key
    scale = 2.0
    assert codegen.structure_key("loop", lambda x: scale * x) is None
    assert codegen.structure_key("loop", object()) is None


@needs_cc
def test_a_structure_key_hit_builds_no_symbols_and_gives_the_same_bytes(fresh, monkeypatch):
    """Build once; then with the symbolic build refused, the cached library alone runs the loop, and its
    results equal the first run's bytes and the interpreted run to 1e-12."""
    first = _run(_own_rig(), "always", monkeypatch)
    assert len(list(fresh.glob("*.so"))) == len(list(fresh.glob("vdesign_loop_block*.json"))) == 1
    interpreted = _run(_own_rig(), "never", monkeypatch)

    def refuse(*args, **kwargs):
        raise AssertionError("the loop's symbols were built on a cache hit")

    monkeypatch.setattr(closed, "_build_structure", refuse)
    second = _run(_own_rig(), "always", monkeypatch)
    assert _arrays(first).tobytes() == _arrays(second).tobytes()
    _assert_close(_arrays(second), _arrays(interpreted), 1e-12)


@needs_cc
def test_damaged_library_facts_mean_a_rebuild_not_a_wrong_load(fresh, monkeypatch):
    """Facts that do not parse, or that disagree with the library (record length), are not trusted."""
    first = _run(_own_rig(), "always", monkeypatch)
    (facts,) = fresh.glob("vdesign_loop_block*.json")
    facts.write_text("{not json", encoding="utf-8")
    again = _run(_own_rig(), "always", monkeypatch)
    assert _arrays(first).tobytes() == _arrays(again).tobytes()
    facts.write_text('{"n_record": 1, "output_names": [], "power_names": []}', encoding="utf-8")
    monkeypatch.setattr(closed, "_STRUCTURES", OrderedDict())
    setup = setup_from_study(parse_study(_own_rig(), name="case"))
    skey = closed.parametric_loop(setup, 10).structure.key  # facts without a build record: rebuilt
    record = json.loads(facts.read_text(encoding="utf-8"))
    assert record["n_record"] > 1
    facts.write_text(json.dumps(record | {"n_record": 1}), encoding="utf-8")  # the library's record intact
    assert closed._cached_structure(skey, lambda: None) is None
