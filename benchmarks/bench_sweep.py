"""Benchmark: a design sweep (design over vane counts 3-12 + closed-loop verification per point).

Targets: at least 1000 points a minute on 2 local workers; the Dask LocalCluster within 1.3x of the
local pool; both give the same rows; the executor's cost under 5 % of the work. Each figure is printed with
its target and the peer measured in the same run (Dask against the local pool; the executor's cost against the
work it carries). The machine may be shared: compare the ratios, and take medians over ``--repeats``.

    python benchmarks/bench_sweep.py --points 40          # quick check (about a minute)
    python benchmarks/bench_sweep.py                      # 200 points
    python benchmarks/bench_sweep.py --points 10000       # a 10 000-point sweep, by hand (tens of minutes)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

from vdesign.batch.engine import evaluate_batch, point_groups
from vdesign.batch.evaluators import GEOMETRY_COLUMNS
from vdesign.batch.executors import DaskExecutor, ProcessExecutor
from vdesign.batch.sweep import grid_points, run_sweep

ROOT = Path(__file__).resolve().parent.parent


def _echo(batch: list[tuple[Any, dict[str, Any]]]) -> list[dict[str, Any]]:
    """The rows the batch carries: what an executor costs without the work (tasks out, rows back)."""
    return [row for _, row in batch]


def _same_design(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Two sweep rows hold the same design: status, vane count, objective to 1e-8 and geometry to 1e-5 relative."""
    if a["status"] != b["status"] or a.get("vane_count") != b.get("vane_count"):
        return False
    if a["status"] != "ok":
        return True
    objective = next(k for k in a if k.startswith("objective_"))
    if not math.isclose(a[objective], b[objective], rel_tol=1e-8):
        return False
    return all(math.isclose(a[c], b[c], rel_tol=1e-5) for c in GEOMETRY_COLUMNS)


def _points(count: int) -> tuple[dict[str, Any], list[Any]]:
    raw = tomllib.loads((ROOT / "studies" / "prototype_design.toml").read_text())
    n_amp = 10 if count >= 10 else count
    axes = {
        "requirements.frequency": {"start": "1 Hz", "stop": "5 Hz", "count": max(1, count // n_amp)},
        "requirements.amplitude": {"start": "2 mm", "stop": "6 mm", "count": n_amp},
    }
    return raw, grid_points(raw, axes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=1, help="runs per executor; medians are reported")
    parser.add_argument("--probe-groups", type=int, default=2, help="groups timed in-process")
    parser.add_argument("--peer-points", type=int, default=8, help="points timed with the full multistart")
    parser.add_argument("--no-dask", action="store_true", help="the local pool only")
    args = parser.parse_args()
    raw, points = _points(args.points)
    load = f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (shared machine: compare ratios)"
    print(f"{len(points)} points (design N = 3..12 + verification each), {args.workers} workers, {load}")
    # the work itself, in this process, in CPU time (the machine may be shared): after a warm-up (solvers built,
    # GP compiled), the first groups of the schedule as a worker runs them, and the peer: the same points
    # one by one, so every vane count runs the full multistart (GP + box starts), as before the reduced rule
    tasks = [(p.index, p.key, p.inputs, raw, "bench", "design") for p in points]
    by_key = {t[1]: t for t in tasks}
    task_groups = [[by_key[p.key] for p in group] for group in point_groups(points, "design")]
    evaluate_batch(tasks[:1])
    probe = [t for group in task_groups[: args.probe_groups] for t in group]
    t0 = time.process_time()
    grouped = [row for group in task_groups[: args.probe_groups] for row in evaluate_batch(group)]
    per_point = (time.process_time() - t0) / len(probe)
    peer_probe = probe[: args.peer_points]
    t0 = time.process_time()
    single = [row for t in peer_probe for row in evaluate_batch([t])]
    per_point_full = (time.process_time() - t0) / len(peer_probe)
    same = all(_same_design(a, b) for a, b in zip(grouped, single, strict=False))
    print(
        f"one point in-process, CPU {per_point * 1e3:7.1f} ms ({len(probe)} points in groups of "
        f"{len(task_groups[0])})  -> {args.workers} cores at most {args.workers * 60.0 / per_point:7.0f} points/min"
    )
    print(f"  peer: full multistart {per_point_full * 1e3:7.1f} ms ({len(peer_probe)} points)  -> "
          f"{args.workers * 60.0 / per_point_full:7.0f} points/min; ratio {per_point / per_point_full:5.2f}; "
          f"same designs (N, objective 1e-8, geometry 1e-5): {same}")  # fmt: skip

    walls: dict[str, list[float]] = {"local": [], "dask": []}
    frames_rows: list[dict[str, Any]] = []
    frames: dict[str, Any] = {}
    overhead: dict[str, list[float]] = {"local": [], "dask": []}
    makers: dict[str, Any] = {"local": lambda: ProcessExecutor(args.workers)}
    if not args.no_dask:
        makers["dask"] = lambda: DaskExecutor(None, args.workers)
    for _ in range(args.repeats):
        for name, make in makers.items():
            with tempfile.TemporaryDirectory() as folder:
                t0 = time.perf_counter()
                executor = make()
                try:
                    result = run_sweep(raw, "bench", points, executor, folder, "design")
                    wall = time.perf_counter() - t0
                    # the executor alone on the same batches: tasks out, the same rows back
                    rows = {r["key"]: r for r in result.rows}
                    echo = [[(t, rows[t[1]]) for t in b] for b in task_groups]
                    t1 = time.perf_counter()
                    for _ in executor.run(_echo, echo):
                        pass
                    cost = time.perf_counter() - t1
                finally:
                    executor.close()
            walls[name].append(wall)
            overhead[name].append(cost / max(wall - cost, 1e-9))
            frames[name] = result.to_frame()
            if name == "local":
                frames_rows = result.rows
            share = overhead[name][-1] * 100
            print(f"{name:6s}: {wall:7.1f} s wall, {len(points) / wall * 60:7.0f} points/min, "
                  f"executor cost {cost:.2f} s ({share:.2f} % of the work), {result.counts}")  # fmt: skip
    local = statistics.median(walls["local"])
    rate = len(points) / local * 60
    print(f"local pool          {rate:7.0f} points/min   target >= 1000: {'met' if rate >= 1000 else 'MISSED'}")
    print(f"  peer: in-process  {args.workers * 60.0 / per_point:7.0f} points/min ({args.workers} x one core's CPU, "
          f"no executor): local reaches {rate / (args.workers * 60.0 / per_point) * 100:.0f} % of it")  # fmt: skip
    if "dask" in frames:
        ratio = statistics.median(walls["dask"]) / local
        print(f"dask / local        {ratio:7.2f}   target <= 1.3: {'met' if ratio <= 1.3 else 'MISSED'}")
    for name in frames:
        worst = statistics.median(overhead[name]) * 100
        print(f"executor cost {name:5s} {worst:6.2f} % of the work   target < 5 %: {'met' if worst < 5 else 'MISSED'}")
    in_process = {r["key"]: json.dumps(r, sort_keys=True, default=str) for r in grouped}
    swept = {r["key"]: json.dumps(r, sort_keys=True, default=str) for r in frames_rows}
    same_rows = all(in_process[k] == swept[k] for k in in_process)
    print(f"the pool's rows of the probed points equal the in-process groups': {same_rows}")
    if "dask" in frames:
        print(f"same rows on both executors: {frames['local'].equals(frames['dask'])}")


if __name__ == "__main__":
    main()
