"""Bounded work: schema limits, the work estimate of vdesign.budget, --force, --workers."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rig import thesis
from typer.testing import CliRunner

from vdesign import budget
from vdesign.batch.sweep import grid_points
from vdesign.budget import BudgetError, cap_workers, check, count_rows, estimate, grid_size
from vdesign.cli import app
from vdesign.schema import MAX_NAME_LENGTH
from vdesign.study import StudyError, parse_study
from vdesign.units import to_si

runner = CliRunner()
STUDIES = Path(__file__).resolve().parents[1] / "studies"


# ------------------------------------------------------------------------------------------- schema limits
@settings(max_examples=25, deadline=None)
@given(
    case=st.one_of(
        st.floats(1.01e6, 1e300).map(lambda v: ("trajectory", "duration", f"{v:g} s")),
        st.floats(1.01e6, 1e300).map(lambda v: ("simulation", "control_rate", f"{v:g} Hz")),
        st.floats(1.01e6, 1e300).map(lambda v: ("trajectory", "frequency", f"{v:g} Hz")),
        st.integers(1001, 10**12).map(lambda v: ("simulation", "substeps", v)),
        st.integers(1001, 10**12).map(lambda v: ("efficiency", "cycles", v)),
        st.integers(65, 10**9).map(lambda v: ("design", "vane_counts", [2, v])),
        st.integers(65, 10**9).map(lambda v: ("pump", "vane_count", v)),
        st.integers(51, 2000).map(lambda n: ("efficiency", "frequencies", ["1 Hz"] * n)),
    )
)
def test_values_above_a_schema_limit_name_the_key(case):
    section, key, value = case
    to_si("1 m", "m")  # the unit registry is built once, on first use: not part of the refusal
    t0 = time.perf_counter()
    with pytest.raises(StudyError) as info:
        parse_study({section: {key: value}}, name="hostile")
    assert time.perf_counter() - t0 < 5.0  # refused at once, not after the work (5 s: a shared, loaded machine)
    message = str(info.value)
    assert message.startswith(f"{section}.{key}") and "\n" not in message


@settings(max_examples=25, deadline=None)
@given(
    case=st.one_of(
        st.floats(1e-3, 1e6).map(lambda v: ("trajectory", "duration", f"{v:g} s")),
        st.floats(1.0, 1e6).map(lambda v: ("simulation", "control_rate", f"{v:g} Hz")),
        st.integers(1, 1000).map(lambda v: ("simulation", "substeps", v)),
        st.integers(1, 1000).map(lambda v: ("efficiency", "cycles", v)),
        st.integers(2, 64).map(lambda v: ("design", "vane_counts", [2, v])),
        st.integers(1, 50).map(lambda n: ("efficiency", "frequencies", ["1 Hz"] * n)),
    )
)
def test_values_inside_the_limits_are_accepted(case):
    section, key, value = case
    parse_study({section: {key: value}}, name="fine")


@settings(max_examples=30, deadline=None)
@given(
    name=st.one_of(
        st.text(min_size=MAX_NAME_LENGTH + 1, max_size=3 * MAX_NAME_LENGTH),
        st.tuples(st.text(max_size=20), st.characters(categories=["Cc"]), st.text(max_size=20)).map("".join),
    )
)
def test_long_names_and_control_characters_are_refused(name):
    with pytest.raises(StudyError) as info:
        parse_study({"name": name})
    assert str(info.value).startswith("name:") and "\n" not in str(info.value)


def test_a_megabyte_name_is_refused_at_once():
    # without the limit a 1 MB name took 73 s and 742 MB in the plot title
    t0 = time.perf_counter()
    with pytest.raises(StudyError, match=r"^name: 1048576 characters is above the limit 200 characters \(it titles"):
        parse_study({"name": "x" * 2**20})
    assert time.perf_counter() - t0 < 5.0


@pytest.mark.parametrize(
    ("axes", "message"),
    [
        ({"pump.depth": {"start": "1 mm", "stop": "2 mm", "count": 10_001}}, "above the limit 10000 per axis"),
        ({"pump.depth": ["1 mm"] * 10_001}, "above the limit 10000 per axis"),
        ({f"pump.k{i}": [1, 2] for i in range(9)}, "at most 8 axes"),
    ],
)
def test_sweep_axes_are_bounded(axes, message):
    with pytest.raises(StudyError, match=message):
        parse_study({"sweep": {"evaluate": "pump", "axes": axes}})


# ------------------------------------------------------------------------------------------- the estimate
def test_state_counts_are_the_plants_own():
    # the table of vdesign.budget against the states the built plants declare (vdesign.plants state_names)
    from vdesign.assemble import setup_from_study

    cases = {
        "pump-cylinder": thesis(),
        "valve-cylinder": thesis({"plant": {"type": "valve-cylinder"}}),
        "linear": thesis(
            {
                "plant": {"type": "linear", "gain": 540, "pole": 10, "delay": 0},
                "controller": {"type": "pid", "kp": 0.1, "tuning": "given"},
            }
        ),  # fmt: skip
    }
    for plant, data in cases.items():
        setup = setup_from_study(parse_study(data, name=plant))
        assert budget.PLANT_STATES[plant] == len(setup.plant.state_names(setup.params)), plant
    second = parse_study(thesis({"stator": {"model": "second-order"}}), name="s2")
    setup = setup_from_study(second)
    assert estimate(second, "simulate").states == len(setup.plant.state_names(setup.params))


@settings(max_examples=40, deadline=None)
@given(duration=st.floats(1e-3, 1e6), rate=st.floats(1.0, 1e6), substeps=st.integers(1, 1000))
def test_simulate_estimate_counts_samples_substeps_and_states(duration, rate, substeps):
    study = parse_study(
        thesis({"trajectory": {"duration": duration}, "simulation": {"control_rate": rate, "substeps": substeps}})
    )
    work = estimate(study, "simulate")
    samples = max(1, round(duration * rate))  # one control sample per period (vdesign.simulation)
    # at least the study's sub-steps: the simulator raises them on a stiff plant (vdesign.closedloop.rk_substeps)
    assert work.samples == samples and work.substeps >= substeps and work.state_steps == samples * work.substeps * 4
    assert work.memory == samples * budget.RECORD_COLUMNS * 8 * budget.RECORD_COPIES
    over = work.memory > budget.MAX_MEMORY or work.seconds > budget.MAX_SECONDS
    if over:
        with pytest.raises(BudgetError, match=r"--force runs it anyway"):
            check(work, force=False)
    else:
        check(work, force=False)
    check(work, force=True)  # --force lifts every limit


@settings(max_examples=30, deadline=None)
@given(frequencies=st.lists(st.floats(0.05, 50.0), min_size=1, max_size=50), cycles=st.integers(1, 1000))
def test_efficiency_estimate_counts_the_three_loops_at_every_frequency(frequencies, cycles):
    study = parse_study(thesis({"efficiency": {"frequencies": frequencies, "cycles": cycles}}))
    work = estimate(study, "efficiency")
    runs = [max(1, round((1 + cycles) / f * 1000.0)) for f in frequencies]  # 1 kHz, warm-up + cycles
    # pump loop, fixed-pressure valve loop and load-sensing valve loop
    assert work.samples == 3 * sum(runs) and work.longest == max(runs)


@settings(max_examples=40, deadline=None)
@given(
    axes=st.dictionaries(
        st.sampled_from(["pump.depth", "pump.vane_count", "requirements.frequency", "load.mass"]),
        st.one_of(
            st.lists(st.integers(1, 9), min_size=1, max_size=5),
            st.integers(1, 6).map(lambda n: {"start": "1 mm", "stop": "3 mm", "count": n}),
        ),
        max_size=4,
    )
)
def test_grid_size_is_the_number_of_grid_points(axes):
    # counted without building the grid, against the grid the sweep builds (vdesign.batch.sweep.grid_points)
    assert grid_size(axes) == len(grid_points({}, axes))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rows=st.integers(1, 300), newline=st.booleans())
def test_case_rows_are_counted_like_pandas_reads_them(tmp_path, rows, newline):
    path = tmp_path / "cases.csv"
    text = "pump.depth [mm],pump.vane_count\n" + "\n".join(f"{10 + i % 5},{3 + i % 4}" for i in range(rows))
    path.write_text(text + ("\n" if newline else ""))
    assert count_rows(path) == len(pd.read_csv(path)) == rows


@settings(max_examples=50, deadline=None)
@given(workers=st.integers(1, 10_000), available=st.integers(1, 256))
def test_workers_are_capped_at_the_cores(workers, available):
    capped, warning = cap_workers(workers, available)
    assert capped == min(workers, available)
    assert (warning is not None) == (workers > available)


# ------------------------------------------------------------------------------------------- the commands
HOSTILE = [
    ("simulate", 'name = "x"\n[trajectory]\nduration = "1e9 s"', "trajectory.duration"),
    ("simulate", 'name = "x"\n[trajectory]\nduration = "1e5 s"', "GiB of trajectory arrays"),
    ("simulate", 'name = "x"\n[trajectory]\nduration = "2e4 s"', "--force"),
    ("simulate", 'name = "x"\n[simulation]\ncontrol_rate = "1e9 Hz"', "simulation.control_rate"),
    ("simulate", 'name = "x"\n[simulation]\ncontrol_rate = "1 MHz"', "above the limit"),
    ("simulate", 'name = "x"\n[simulation]\nsubsteps = 100000000', "simulation.substeps"),
    ("simulate", 'name = "x"\n[simulation]\nsubsteps = 1000\n[trajectory]\nduration = "300 s"', "state-steps"),
    ("simulate", "name = '" + "x" * 2**20 + "'", "name:"),
    ("simulate", 'name = "a\\nb"', "name:"),
    ("efficiency", 'name = "x"\n[efficiency]\ncycles = 100000000', "efficiency.cycles"),
    ("efficiency", 'name = "x"\n[efficiency]\ncycles = 1000\nfrequencies = ["0.01 Hz"]', "--force"),
    ("efficiency", 'name = "x"\n[efficiency]\nfrequencies = ["1e9 Hz"]', "efficiency.frequencies"),
    ("efficiency", 'name = "x"\n[efficiency]\nfrequencies = [' + ", ".join(['"1 Hz"'] * 60) + "]", "efficiency"),
    ("design", 'name = "x"\n[design]\nvane_counts = [2, 1000]', "design.vane_counts"),
    ("design", 'name = "x"\n[simulation]\ncontrol_rate = "1 MHz"\n[trajectory]\nfrequency = "0.1 Hz"', "GiB"),
    ("design", 'name = "x"\n[requirements]\nfrequency = "1e-6 Hz"', "requirements.frequency"),
    ("sweep", 'name = "x"\n[sweep]\nevaluate = "pump"\n[sweep.axes]\n'
     + "\n".join(f'"pump.k{i}" = {{ start = 1, stop = 2, count = 300 }}' for i in range(3)), "sweep points"),
    ("sweep", 'name = "x"\n[sweep]\n[sweep.axes]\n"requirements.frequency" = { start = 1, stop = 2, count = 9000 }',
     "per point"),
    ("sweep", 'name = "x"\n[sweep]\n[sweep.axes]\n"pump.depth" = { start = 1, stop = 2, count = 20000 }', "axes"),
    ("sweep", 'name = "x"\n[sweep]\nepsilon = 100000', "sweep.epsilon"),
    ("simulate", 'name = "x"\n[requirements]\nmax_pressure = 80', "requirements.max_pressure"),
    ("simulate", 'name = "x"\n[pump]\nstator_radius = 17', "pump.stator_radius"),
]  # fmt: skip


@pytest.mark.parametrize(("command", "text", "message"), HOSTILE)
def test_hostile_inputs_exit_2_at_once(tmp_path, command, text, message):
    path = tmp_path / "hostile.toml"
    path.write_text(text + "\n" + _rig_toml(text))
    t0 = time.perf_counter()
    result = runner.invoke(app, [command, str(path), "-o", str(tmp_path / "out")])
    elapsed = time.perf_counter() - t0
    assert result.exit_code == 2, result.output
    assert message in result.output and result.output.count("\n") == 1, result.output
    assert elapsed < 5.0, elapsed
    assert not (tmp_path / "out").exists()  # refused before any work or output


def _rig_toml(text: str) -> str:
    """The thesis rig (tests/rig.py) as TOML, leaving out the sections ``text`` already opens."""
    lines = []
    # charged to 5 bar as the shipped thesis studies are: filled at the atmosphere, the moving rig cavitates
    for section, values in thesis({"requirements": {}, "cylinder": {"precharge": "5 bar"}}).items():
        if f"[{section}]" in text:
            continue
        lines.append(f"[{section}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in values.items()]
    return "\n".join(lines) + "\n"


def test_force_runs_what_the_estimate_refuses(tmp_path, monkeypatch):
    # a limit lowered below a 0.05 s run: refused without --force, run (with one warning line) with it
    monkeypatch.setattr(budget, "MAX_SECONDS", 1e-6)
    path = tmp_path / "short.toml"
    path.write_text(
        'name = "short"\n[trajectory]\nduration = "0.05 s"\namplitude = "20 mm"\nfrequency = "1 Hz"\n'
        + _rig_toml("[trajectory]")
    )
    refused = runner.invoke(app, ["simulate", str(path), "-o", str(tmp_path / "a")])
    assert refused.exit_code == 2 and "--force runs it anyway" in refused.output
    forced = runner.invoke(app, ["simulate", str(path), "-o", str(tmp_path / "b"), "--force"])
    assert forced.exit_code == 0, forced.output
    assert "warning: --force:" in forced.output and (tmp_path / "b" / "trajectory.csv").is_file()


def test_workers_beyond_the_cores_warn_once_and_are_capped(tmp_path):
    import os

    path = tmp_path / "psweep.toml"
    path.write_text('name = "psweep"\n[sweep]\nevaluate = "pump"\n[sweep.axes]\n"pump.vane_count" = [3, 4]\n'
                    + _rig_toml("[sweep]"))  # fmt: skip
    result = runner.invoke(app, ["sweep", str(path), "-o", str(tmp_path / "o"), "--workers", "999"])
    assert result.exit_code == 0, result.output
    cores = os.cpu_count() or 1
    assert result.output.count(f"--workers 999 is more than the {cores} cores there are: using {cores}") == 1
    manifest = json.loads((tmp_path / "o" / "manifest.json").read_text())
    assert json.dumps(manifest).count(f'"workers": {min(999, cores)}') >= 1


def test_shipped_studies_are_inside_every_limit():
    # the thesis studies run as they are: none needs --force
    for name, command in [
        ("smc_1hz", "simulate"),
        ("smc_random", "simulate"),
        ("efficiency_thesis", "efficiency"),
        ("prototype_design", "design"),
    ]:
        from vdesign.study import load_study

        work = estimate(load_study(STUDIES / f"{name}.toml"), command)
        assert not work.problems(), (name, work.problems())
        assert work.seconds < budget.MAX_SECONDS / 10 and math.isfinite(work.memory)


def test_workers_beyond_a_dask_clusters_threads_warn_once(tmp_path):
    from distributed import LocalCluster

    path = tmp_path / "psweep.toml"
    path.write_text('name = "psweep"\n[sweep]\nevaluate = "pump"\n[sweep.axes]\n"pump.vane_count" = [3, 4]\n'
                    + _rig_toml("[sweep]"))  # fmt: skip
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster:
        args = ["sweep", str(path), "-o", str(tmp_path / "o"), "--scheduler", cluster.scheduler_address]
        result = runner.invoke(app, [*args, "--workers", "5"])
    assert result.exit_code == 0, result.output
    assert result.output.count("--workers 5 is more than the cluster's 2 threads") == 1
