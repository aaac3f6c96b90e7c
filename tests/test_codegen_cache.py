"""A damaged compiled-loop cache is detected before a library is loaded, and rebuilt.

Every damage of the class (a truncated library, other bytes of the same size, a library of another structure
copied under the key, a build record lost, bytes that do not load) must give the run the same numbers as a
fresh build, bit for bit (the reference is the run on an empty cache, made once in this module), with one warning,
and leave a library in the cache that passes the checks. The case is a rig unlike the thesis one (oil, 32/18 mm
cylinder, 45 kg, 2 kHz control).
"""

from __future__ import annotations

import json
import shutil
import warnings
from collections import OrderedDict
from pathlib import Path

import numpy as np
import pytest

import vdesign.closedloop as closed
import vdesign.codegen as codegen
import vdesign.simulation as sim
from vdesign.assemble import setup_from_study
from vdesign.study import parse_study

needs_cc = pytest.mark.skipif(codegen.compiler() is None, reason="no C compiler")


def _rig(mass: str = "45 kg") -> dict:
    return {
        "pump": {"type": "vane", "speed": "1450 rpm", "stator_radius": "24 mm", "rotor_radius": "22.5 mm",
                 "depth": "20 mm", "max_offset": "1.2 mm", "vane_width": "3.3 mm", "vane_count": 4},
        "fluid": {"preset": "iso-vg-46", "effective_bulk_modulus": "0.9 GPa"},
        "cylinder": {"type": "double-rod", "bore": "32 mm", "rod": "18 mm", "stroke": "250 mm",
                     "dead_volume_a": "30 cm^3", "dead_volume_b": "25 cm^3", "precharge": "12 bar"},
        "load": {"mass": mass, "viscous": "900 N*s/m", "coulomb": "35 N"},
        "stator": {"model": "ideal", "travel": "1.2 mm"},
        "controller": {"type": "smc", "lambda": "60 1/s", "gain": "4e7 mm/s^3", "boundary_layer": "400 m/s^2"},
        "trajectory": {"type": "sine", "amplitude": "12 mm", "frequency": "0.6 Hz", "duration": "0.6 s"},
        "simulation": {"control_rate": "2 kHz", "integrator": "rk"},
    }  # fmt: skip


@pytest.fixture()
def cache(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv("VDESIGN_CACHE", str(folder))
    monkeypatch.setenv("VDESIGN_COMPILE", "always")
    monkeypatch.setattr(closed, "_STRUCTURES", OrderedDict())
    monkeypatch.setattr(codegen, "_warned", False)
    return folder


def _run(monkeypatch: pytest.MonkeyPatch, data: dict) -> tuple[np.ndarray, list[str]]:
    """A run in a fresh process state (no structure memo, the one-warning flag reset): its arrays, its warnings."""
    monkeypatch.setattr(closed, "_STRUCTURES", OrderedDict())
    monkeypatch.setattr(codegen, "_warned", False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = sim.simulate(setup_from_study(parse_study(data, name="case")))
    parts = [res.states.ravel(), res.offset_command, *res.outputs.values()]
    arrays = np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts])
    return arrays, [str(w.message) for w in caught if issubclass(w.category, codegen.CompileWarning)]


def _library(cache: Path) -> Path:
    (lib,) = cache.glob("vdesign_loop_block*.so")
    return lib


def _replace(path: Path, data: bytes) -> None:
    """New bytes under ``path`` as another process leaves them (a new file: the library this test process has
    loaded stays mapped, as it would in the process that loaded it)."""
    tmp = path.with_name(path.name + ".new")
    tmp.write_bytes(data)
    tmp.replace(path)


def _truncate(lib: Path, other: Path) -> None:
    _replace(lib, lib.read_bytes()[: lib.stat().st_size // 3])


def _same_size_other_bytes(lib: Path, other: Path) -> None:
    data = bytearray(lib.read_bytes())
    data[len(data) // 2] ^= 0xFF
    _replace(lib, bytes(data))


def _record_lost(lib: Path, other: Path) -> None:
    facts = json.loads(lib.with_suffix(".json").read_text())
    facts.pop(codegen.RECORD)
    lib.with_suffix(".json").write_text(json.dumps(facts))


def _other_structure(lib: Path, other: Path) -> None:
    """Another structure's library and facts under this key (a copied cache, a hand edit)."""
    _replace(lib, other.read_bytes())
    shutil.copyfile(other.with_suffix(".json"), lib.with_suffix(".json"))


def _garbage_with_forged_record(lib: Path, other: Path) -> None:
    """Bytes that are no library, with a record that matches them: the load fails and the library is rebuilt."""
    data = b"not an ELF file" * 100
    _replace(lib, data)
    facts = json.loads(lib.with_suffix(".json").read_text())
    facts[codegen.RECORD] |= {"size": len(data), "sha256": codegen._sha256(lib)}
    lib.with_suffix(".json").write_text(json.dumps(facts))


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Built once for every damage: the rig's library from an empty cache with that run's arrays (the fresh
    build every damaged library must give back), and another structure's library (a second-order stator adds
    two states) in a cache of its own, to copy from."""
    folder = tmp_path_factory.mktemp("built")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("VDESIGN_COMPILE", "always")
        mp.setenv("VDESIGN_CACHE", str(folder / "other"))
        other = _rig()
        other["stator"] = {"model": "second-order", "bandwidth": "40 Hz", "travel": "1.2 mm"}
        _run(mp, other)
        mp.setenv("VDESIGN_CACHE", str(folder / "fresh"))
        fresh, warned = _run(mp, _rig())
    return {"other": _library(folder / "other"), "lib": _library(folder / "fresh"), "fresh": fresh, "warned": warned}


@needs_cc
@pytest.mark.parametrize("damage", [_truncate, _same_size_other_bytes, _record_lost, _other_structure])
def test_a_damaged_library_is_rebuilt_and_the_run_matches_a_fresh_build(built, cache, monkeypatch, damage):
    assert not built["warned"]
    fresh = built["fresh"]
    cache.mkdir()
    lib = cache / built["lib"].name  # the fresh build's library and record, as the fresh run left them
    shutil.copyfile(built["lib"], lib)
    shutil.copyfile(built["lib"].with_suffix(".json"), lib.with_suffix(".json"))
    damage(lib, built["other"])
    again, warned = _run(monkeypatch, _rig())
    assert again.tobytes() == fresh.tobytes()
    assert len(warned) == 1 and str(lib) in warned[0], warned
    assert codegen._damage(lib, json.loads(lib.with_suffix(".json").read_text())[codegen.RECORD]["key"], True) is None
    third, warned = _run(monkeypatch, _rig())  # the rebuilt library is used as it is, without a warning
    assert third.tobytes() == fresh.tobytes() and not warned


@needs_cc
def test_the_loader_refuses_a_library_of_other_sizes(cache, monkeypatch):
    """A library whose record is intact but whose block takes another loop state or parameter vector (a
    library of another structure under the key, its record copied with it) is not loaded for this loop."""
    _run(monkeypatch, _rig())
    setup = setup_from_study(parse_study(_rig(), name="case"))
    monkeypatch.setattr(closed, "_STRUCTURES", OrderedDict())
    key = closed.parametric_loop(setup, 10).structure.key
    loop = closed.parametric_loop(setup, 10)
    x_size, c_size = loop.s0.size, loop.values.size
    assert closed._cached_structure(key, lambda: None, (x_size, c_size)) is not None
    for sizes in ((x_size + 2, c_size), (x_size, c_size - 1)):
        monkeypatch.setattr(codegen, "_warned", False)
        with pytest.warns(codegen.CompileWarning, match="takes inputs of sizes"):
            assert closed._cached_structure(key, lambda: None, sizes) is None


@needs_cc
def test_a_library_that_does_not_load_is_rebuilt_in_a_new_process(tmp_path):
    """Bytes that are no library under an intact-looking record: the next ``vdesign simulate`` (a new process,
    which has loaded nothing) fails to load them, rebuilds, warns once and writes the fresh run's trajectory."""
    import os
    import subprocess
    import sys

    import tomli_w

    study = tmp_path / "rig.toml"
    study.write_text(tomli_w.dumps({"name": "rig", **_rig()}))
    env = {**os.environ, "VDESIGN_CACHE": str(tmp_path / "cache"), "VDESIGN_COMPILE": "always"}

    def run(out: str) -> subprocess.CompletedProcess:
        command = [sys.executable, "-m", "vdesign.cli", "simulate", str(study), "-o", str(tmp_path / out), "--no-plots"]
        return subprocess.run(command, capture_output=True, text=True, env=env, timeout=600, check=False)

    first = run("a")
    assert first.returncode == 0, first.stderr
    lib = _library(tmp_path / "cache")
    _garbage_with_forged_record(lib, lib)
    second = run("b")
    assert second.returncode == 0, second.stderr
    assert "does not load" in second.stderr and second.stderr.count("CompileWarning") == 1, second.stderr
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == (tmp_path / "b" / "trajectory.csv").read_bytes()
    record = json.loads(lib.with_suffix(".json").read_text())[codegen.RECORD]
    assert codegen._damage(lib, record["key"], True) is None
