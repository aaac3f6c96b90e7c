"""Benchmark (run by hand): whole ``vdesign`` processes, and the CSV writer, with peers in the same run.

    python benchmarks/bench_cli.py [--repeats 5] [--baseline /path/to/other/checkout]

Each command runs ``--repeats`` times as a fresh process (``python -m vdesign ...``); the median wall time
and the median CPU time (user + system of the child, less sensitive to a shared machine's load) are printed
with the target and, as peers, the bare interpreter start (``python -c pass``), the imports that bound the
targets (numpy + casadi + pydantic, which every command needs; pandas; matplotlib with Agg, which the plots
need) and, with ``--baseline``, the same command run from another checkout (``PYTHONPATH=<baseline>``,
e.g. an older version), alternating with this one so that both see the same load; the files the
two write are compared (every file but ``manifest.json``, which holds times and paths).

"Cold" is a new process with the disk caches filled: the first run of each command (not counted) fills a
fresh ``VDESIGN_CACHE`` (compiled loop, stored GP, unit memo) and a fresh bytecode cache
(``PYTHONPYCACHEPREFIX``, as an installed package has its ``.pyc`` files; ``PYTHONDONTWRITEBYTECODE`` is
dropped for the children, and nothing is written into the checkouts).

Targets: ``vdesign --help`` <= 0.2 s; ``vdesign simulate`` of the 10 s SMC study <= 0.5 s;
``vdesign design studies/prototype_design.toml`` <= 1 s.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _env(pythonpath: Path, tmp: Path) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(pythonpath), "VDESIGN_CACHE": str(tmp / "cache")}
    env["PYTHONPYCACHEPREFIX"] = str(tmp / "pycache")
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _once(argv: list[str], env: dict[str, str], cwd: Path) -> tuple[float, float, int]:
    before = os.times()
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, *argv], env=env, capture_output=True, text=True, check=False, cwd=cwd)
    wall = time.perf_counter() - t0
    after = os.times()
    cpu = (after.children_user - before.children_user) + (after.children_system - before.children_system)
    return wall, cpu, proc.returncode


def run(
    argv: list[str], out: Path | None, repeats: int, tmp: Path, baseline: Path | None
) -> tuple[tuple[float, float, int], tuple[float, float, int] | None]:
    """Median wall and CPU seconds and the exit code of ``python argv`` (and of the baseline's, alternating).

    Processes run in ``tmp``, which holds no ``vdesign`` package: ``python -m`` puts the working folder first
    on ``sys.path``, ahead of ``PYTHONPATH``, so a run from a checkout's root would time that checkout
    whatever the path says. The first run of each is a warm-up and is not counted.
    """
    sides = [(ROOT, "new")] + ([(baseline, "base")] if baseline is not None else [])
    times: dict[str, list[tuple[float, float, int]]] = {tag: [] for _, tag in sides}
    for i in range(repeats + 1):
        for path, tag in sides:
            extra = ["-o", str(out / tag)] if out is not None else []
            result = _once(argv + extra, _env(path, tmp / tag), tmp)
            if i > 0:
                times[tag].append(result)

    def summary(rows: list[tuple[float, float, int]]) -> tuple[float, float, int]:
        return statistics.median(r[0] for r in rows), statistics.median(r[1] for r in rows), rows[-1][2]

    return summary(times["new"]), (summary(times["base"]) if baseline is not None else None)


def same_files(out: Path) -> str:
    """Whether this checkout and the baseline wrote the same bytes (every file but the manifest)."""
    new, base = out / "new", out / "base"
    names = sorted(({p.name for p in new.iterdir()} | {p.name for p in base.iterdir()}) - {"manifest.json"})
    differ = [
        n
        for n in names
        if not (new / n).is_file() or not (base / n).is_file() or (new / n).read_bytes() != (base / n).read_bytes()
    ]
    return "same files" if not differ else f"differ: {', '.join(differ)}"


def csv_times(repeats: int) -> tuple[float, float, bool]:
    """Median seconds to turn the 10 s trajectory table into CSV text: vdesign.io.csv_text and pandas."""
    import pandas as pd

    from vdesign.assemble import setup_from_study
    from vdesign.io import csv_text
    from vdesign.simulation import simulate
    from vdesign.study import load_study

    study = load_study(ROOT / "studies" / "smc_1hz.toml")
    study = study.model_copy(update={"trajectory": study.trajectory.model_copy(update={"duration": 10.0})})
    columns = simulate(setup_from_study(study)).columns()
    frame = pd.DataFrame(columns)
    fast, slow = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        a = csv_text(columns)
        t1 = time.perf_counter()
        b = frame.to_csv(index=False, float_format="%.9g", lineterminator="\n")
        t2 = time.perf_counter()
        fast.append(t1 - t0)
        slow.append(t2 - t1)
    return statistics.median(fast), statistics.median(slow), a == b


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--baseline", type=Path, default=None, help="another checkout to run as a peer")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="vdesign-bench-"))
    text = (ROOT / "studies" / "smc_1hz.toml").read_text(encoding="utf-8")
    text = re.sub(r'(?m)^duration = "5 s"', 'duration = "10 s"', text).replace('name = "smc_1hz"', 'name = "smc_10s"')
    study10 = tmp / "smc_10s.toml"
    study10.write_text(text, encoding="utf-8")
    design = ROOT / "studies" / "prototype_design.toml"
    peers = "import numpy, casadi, pydantic"
    commands = [
        ("python -c pass (interpreter start)", ["-c", "pass"], None, False),
        (f"{peers} (every command)", ["-c", peers], None, False),
        ("import pandas", ["-c", "import pandas"], None, False),
        (
            "import matplotlib.pyplot (Agg)",
            ["-c", "import matplotlib; matplotlib.use('Agg'); import matplotlib.pyplot"],
            None,
            False,
        ),
        ("vdesign --help", ["-m", "vdesign", "--help"], 0.2, False),
        ("vdesign simulate (10 s) --no-plots", ["-m", "vdesign", "simulate", str(study10), "--no-plots"], 0.5, True),
        ("vdesign simulate (10 s)", ["-m", "vdesign", "simulate", str(study10)], 0.5, True),
        ("vdesign design --no-plots", ["-m", "vdesign", "design", str(design), "--no-plots"], 1.0, True),
        ("vdesign design", ["-m", "vdesign", "design", str(design)], 1.0, True),
    ]
    load0 = os.getloadavg()[0]
    rows = []
    for name, argv, target, writes in commands:
        out = tmp / f"out{len(rows)}" if writes else None
        baseline = args.baseline if argv[0] == "-m" else None
        mine, base = run(argv, out, args.repeats, tmp, baseline)
        files = same_files(out) if out is not None and base is not None else ""
        rows.append((name, *mine, target, base, files))
    fast, slow, same = csv_times(args.repeats)
    load1 = os.getloadavg()[0]
    print(
        f"whole processes, median of {args.repeats}; load average {load0:.1f} -> {load1:.1f} on {os.cpu_count()} cores"
    )
    head = f"{'command':46s} {'wall':>8s} {'cpu':>8s} {'target':>8s}"
    print(head + (f" {'baseline wall':>14s} {'cpu':>7s} {'x faster (cpu)':>15s}" if args.baseline else ""))
    start_cpu = rows[0][2]
    for name, wall, cpu, code, target, base, files in rows:
        tgt = f"{target:.1f} s" if target else ""
        line = f"{name:46s} {wall:6.3f} s {cpu:6.3f} s {tgt:>8s}"
        if base is not None:
            line += f" {base[0]:12.3f} s {base[1]:5.3f} s {base[1] / cpu:14.2f}x  {files}"
        if code != 0:
            line += f"  (exit {code})"
        print(line)
    print(f"(interpreter start alone: {start_cpu:.3f} s cpu)")
    print(
        f"\nCSV text of the 10 s trajectory (10 000 rows): vdesign.io.csv_text {fast * 1e3:.0f} ms, pandas to_csv "
        f"{slow * 1e3:.0f} ms ({slow / fast:.1f}x), same text: {same}"
    )


if __name__ == "__main__":
    main()
