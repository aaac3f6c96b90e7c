"""The fast CSV writer (vdesign.io.csv_text) writes the bytes the writer it replaces writes (formula-like text
escaped, then pandas' ``to_csv``, run in the test as the reference), on random frames of every column kind
vdesign writes; plots on request; the light import path of ``--help`` and ``simulate``; the unit memo."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rig import thesis, toml_text

from vdesign.io import _escape_text_cells, csv_text, write_csv

SPECIAL = [float("nan"), float("inf"), float("-inf"), -0.0, 0.0, 5e-324, 1.7976931348623157e308, 1e-7, 123456789.5]


def _reference(frame: pd.DataFrame, float_format: str = "%.9g") -> str:
    """The writer before this work: formula-like text escaped, then pandas' to_csv."""
    return _escape_text_cells(frame).to_csv(index=False, float_format=float_format, lineterminator="\n")


floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64), st.sampled_from(SPECIAL))
names = st.text(st.characters(codec="utf-8", exclude_categories=["Cs"]), min_size=1, max_size=8)


@st.composite
def frames(draw: st.DrawFn) -> pd.DataFrame:
    rows = draw(st.integers(0, 12))
    kinds = draw(st.lists(st.sampled_from(["float", "float32", "int", "bool", "text", "mixed"]), min_size=1,
                          max_size=6))  # fmt: skip
    data = {}
    for j, kind in enumerate(kinds):
        name = f"{draw(names)}_{j}"
        if kind == "float":
            data[name] = pd.Series(draw(st.lists(floats, min_size=rows, max_size=rows)), dtype="float64")
        elif kind == "float32":
            values = draw(st.lists(st.floats(width=32, allow_nan=True), min_size=rows, max_size=rows))
            data[name] = pd.Series(values, dtype="float32")
        elif kind == "int":
            values = draw(st.lists(st.integers(-(2**63), 2**63 - 1), min_size=rows, max_size=rows))
            data[name] = pd.Series(values, dtype="int64")
        elif kind == "bool":
            data[name] = pd.Series(draw(st.lists(st.booleans(), min_size=rows, max_size=rows)), dtype="bool")
        elif kind == "text":
            data[name] = pd.Series(draw(st.lists(st.text(max_size=6), min_size=rows, max_size=rows)), dtype=object)
        else:
            values = draw(st.lists(st.one_of(floats, st.none(), st.text(max_size=3)), min_size=rows, max_size=rows))
            data[name] = pd.Series(values, dtype=object)
    return pd.DataFrame(data)


@settings(max_examples=300, deadline=None)
@given(frame=frames())
def test_same_bytes_as_pandas_on_random_frames(frame):
    assert csv_text(frame) == _reference(frame)


@settings(max_examples=100, deadline=None)
@given(
    values=st.lists(floats, min_size=1, max_size=30),
    fmt=st.sampled_from(["%.9g", "%.3f", "%.12e", "%g", "%.17g", "%+.4G", "%10.2f"]),
)
def test_same_bytes_as_pandas_for_other_float_formats(values, fmt):
    frame = pd.DataFrame({"a_s": values, "b_mm": values[::-1], "n": range(len(values))})
    assert csv_text(frame, fmt) == _reference(frame, fmt)


@st.composite
def mappings(draw: st.DrawFn) -> dict:
    rows = draw(st.integers(0, 8))
    kinds = draw(st.lists(st.sampled_from(["float", "int", "bool", "text"]), min_size=1, max_size=6))
    data: dict = {}
    for j, kind in enumerate(kinds):
        name = f"{draw(names)}_{j}"
        if kind == "float":
            data[name] = draw(st.lists(floats, min_size=rows, max_size=rows))
        elif kind == "int":
            data[name] = draw(st.lists(st.integers(-(2**63), 2**63 - 1), min_size=rows, max_size=rows))
        elif kind == "bool":
            data[name] = draw(st.lists(st.booleans(), min_size=rows, max_size=rows))
        else:
            data[name] = draw(st.lists(st.text(max_size=6), min_size=rows, max_size=rows))
    return data


@settings(max_examples=300, deadline=None)
@given(table=mappings())
def test_a_mapping_writes_what_pandas_writes_for_its_frame(table):
    """{column: list} (the simulate command's trajectory and summary) against pandas.DataFrame(mapping)."""
    assert csv_text(table) == _reference(pd.DataFrame(table))


@pytest.mark.parametrize("columns", [["x_mm"], ["a,b", 'q"uote', "line\nbreak"], [0, 1]])
def test_single_columns_and_awkward_headers(columns):
    frame = pd.DataFrame({c: [1.5, float("nan"), -0.0] for c in columns})
    assert csv_text(frame) == _reference(frame)


def test_a_trajectory_sized_table_skips_pandas_and_writes_the_same_file(tmp_path, monkeypatch):
    """10 000 rows x 17 float columns (a 10 s trajectory at 1 kHz) with NaN: the same file as pandas writes,
    written without pandas' to_csv (benchmarks/bench_cli.py times the two)."""
    rng = np.random.default_rng(3)
    frame = pd.DataFrame(rng.standard_normal((10_000, 17)) * 10.0 ** rng.integers(-8, 8, 17),
                         columns=[f"c{j}_mm" for j in range(17)])  # fmt: skip
    frame.iloc[::97, 3] = np.nan
    frame["n"] = np.arange(len(frame))
    reference = _reference(frame)

    def refuse(*args, **kwargs):
        raise AssertionError("pandas to_csv was called")

    monkeypatch.setattr(pd.DataFrame, "to_csv", refuse)
    path = write_csv(frame, tmp_path / "t.csv")
    assert path.read_text(encoding="utf-8") == reference


# --------------------------------------------------------------------------------- plots and import weight
def _modules_after(code: str, tmp_path) -> set[str]:
    """The modules a fresh interpreter has imported after running ``code``."""
    import subprocess
    import sys

    script = code + "\nimport sys\nprint(' '.join(sorted(sys.modules)))\n"
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path, check=True)
    return set(proc.stdout.split())


HEAVY = {"pandas", "matplotlib", "cvxpy", "control", "scipy", "casadi", "pint", "numpy"}


def test_help_imports_no_heavy_library(tmp_path):
    """``vdesign --help`` loads typer and the command table only (DESIGN.md: these cost 0.3-1.2 s each)."""
    loaded = _modules_after(
        "from typer.testing import CliRunner\nfrom vdesign.cli import app\n"
        "assert CliRunner().invoke(app, ['--help']).exit_code == 0",
        tmp_path,
    )
    assert not loaded & HEAVY


def test_simulate_without_plots_needs_no_pandas_matplotlib_or_scipy(tmp_path):
    study = tmp_path / "s.toml"
    study.write_text(
        'name = "s"\n'
        + toml_text(
            thesis(
                {
                    "trajectory": {"duration": "0.05 s"},
                    "controller": {"type": "smc"},
                    "cylinder": {"precharge": "5 bar"},
                }
            )
        ),
        encoding="utf-8",
    )
    loaded = _modules_after(
        "from typer.testing import CliRunner\nfrom vdesign.cli import app\n"
        f"r = CliRunner().invoke(app, ['simulate', {str(study)!r}, '-o', 'out', '--no-plots'])\n"
        "assert r.exit_code == 0, r.output",
        tmp_path,
    )
    assert not loaded & {"pandas", "matplotlib", "cvxpy", "control", "scipy.linalg"}  # pint imports bare scipy


@pytest.mark.parametrize("plots", [True, False])
def test_plots_flag_decides_the_png_and_the_manifest_lists_what_was_written(plots, tmp_path):
    import json

    from typer.testing import CliRunner

    from vdesign.cli import app

    study = tmp_path / "s.toml"
    study.write_text(
        'name = "s"\n'
        + toml_text(
            thesis(
                {
                    "trajectory": {"duration": "0.05 s"},
                    "controller": {"type": "smc"},
                    "cylinder": {"precharge": "5 bar"},
                }
            )
        ),
        encoding="utf-8",
    )
    flag = "--plots" if plots else "--no-plots"
    result = CliRunner().invoke(app, ["simulate", str(study), "-o", str(tmp_path / "o"), flag])
    assert result.exit_code == 0, result.output
    files = json.loads((tmp_path / "o" / "manifest.json").read_text(encoding="utf-8"))["runs"]["simulate"]["files"]
    assert ("tracking.png" in files) is plots
    assert (tmp_path / "o" / "tracking.png").is_file() is plots
    assert {"trajectory.csv", "summary.csv"} <= set(files)


# ------------------------------------------------------------------------------------------- unit memo
def _run_child(code: str, cache, tmp_path) -> list[str]:
    import os
    import subprocess
    import sys

    env = {**os.environ, "VDESIGN_CACHE": str(cache)}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split()


@settings(max_examples=5, deadline=None)
@given(
    values=st.lists(
        st.tuples(
            st.floats(1e-6, 1e6),
            st.sampled_from(
                [("mm", "m"), ("bar", "Pa"), ("rpm", "rad/s"), ("L/min", "m^3/s"), ("kN", "N"), ("g", "kg")]
            ),
        ),  # fmt: skip
        min_size=1,
        max_size=6,
    )
)
def test_a_second_process_reads_remembered_quantities_without_pint(values, tmp_path_factory):
    """The memo gives pint's own values (pint, run in the test, is the reference) and a second process that
    parses the same texts does not import pint; an unparsable text is not remembered and fails each time."""
    import pint

    tmp_path = tmp_path_factory.mktemp("units")
    cache = tmp_path / "cache"
    texts = [(f"{v!r} {u}", si) for v, (u, si) in values]
    code = (
        "import sys\nfrom vdesign.units import to_si, UnitError\n"
        f"print(*[repr(to_si(t, u)) for t, u in {texts!r}])\n"
        "try:\n    to_si('3 furlongz', 'm')\nexcept UnitError:\n    print('refused')\n"
        "print('pint' in sys.modules)\n"
    )
    first = _run_child(code, cache, tmp_path)
    second = _run_child(code, cache, tmp_path)
    ureg = pint.UnitRegistry(autoconvert_offset_to_baseunit=True)
    expected = [repr(float(ureg.Quantity(t).to(u).magnitude)) for t, u in texts]
    assert first[:-2] == second[:-2] == expected
    assert first[-2:] == ["refused", "True"]
    assert second[-2:] == ["refused", "True"]  # the bad text still goes to pint
    code_ok = code.split("try:")[0] + "print('pint' in sys.modules)\n"
    assert _run_child(code_ok, cache, tmp_path)[-1] == "False"
    (memo,) = cache.glob("units-*.json")
    assert "furlongz" not in memo.read_text(encoding="utf-8")
