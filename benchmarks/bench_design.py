"""Benchmark (run by hand): design on the prototype requirement, vane counts 3-12, plus verification.

Targets: ``vdesign design studies/prototype_design.toml`` as a whole process, cold, within 1 s; the
design's share of it is the solver build and solves measured here. The peer, measured in the same run, is the
per-count build (one IPOPT solver per vane count, ``run_design(per_count=True)``, the build before the
shared NLP): each figure is printed with its target and as a ratio to the peer, so a shared machine still
compares like with like. Every measurement is a fresh process (cold: imports, solver build, GP compile);
``--repeats`` gives medians.

    python benchmarks/bench_design.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "studies" / "prototype_design.toml"

_PROBE = """
import json, sys, time
t0 = time.perf_counter()
from vdesign.sizing import run_design, run_verification
from vdesign.study import load_study
study = load_study(sys.argv[1])
t1 = time.perf_counter()
result = run_design(study, per_count=sys.argv[2] == "per-count")
t2 = time.perf_counter()
warm = run_design(study, per_count=sys.argv[2] == "per-count")
t3 = time.perf_counter()
verify = run_verification(result, study)
t4 = time.perf_counter()
best = result.best
print(json.dumps({"import": t1 - t0, "design": t2 - t1, "build": result.build_time, "warm": t3 - t2,
                  "verify": t4 - t3, "solves": len(result.solve_times), "N": best.count,
                  "objective": best.objective, "geometry": [float(v) for v in best.point.to_mm()],
                  "same_warm": warm.to_frame().equals(result.to_frame()), "passed": verify.passed}))
"""


def _probe(mode: str) -> dict[str, float]:
    out = subprocess.run([sys.executable, "-c", _PROBE, str(STUDY), mode], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _cli() -> float:
    with tempfile.TemporaryDirectory() as folder:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "vdesign", "design", str(STUDY), "-o", folder], capture_output=True,
                       check=True)  # fmt: skip
        return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (shared machine: compare the ratios); "
          f"medians of {args.repeats} fresh processes")  # fmt: skip
    runs: dict[str, list[dict[str, float]]] = {"shared": [], "per-count": []}
    cli = []
    for _ in range(args.repeats):
        for mode in runs:
            runs[mode].append(_probe(mode))
        cli.append(_cli())

    def med(mode: str, key: str) -> float:
        return statistics.median(r[key] for r in runs[mode])

    for key, label in (("build", "solver build"), ("design", "design cold (N = 3..12)"), ("warm", "design warm"),
                       ("verify", "verification")):  # fmt: skip
        new, old = med("shared", key), med("per-count", key)
        print(f"{label:26s} {new:7.3f} s   per-count build {old:7.3f} s   ratio {new / old:5.2f}")
    print(f"{'imports + study':26s} {med('shared', 'import'):7.3f} s")
    whole = statistics.median(cli)
    design = med("shared", "import") + med("shared", "design")
    print(f"vdesign design, whole process, cold: {whole:.3f} s   target <= 1 s: {'met' if whole <= 1 else 'MISSED'}")
    print(f"  of which imports + design (this work): {design:.3f} s; the rest is verification, CSV, plots, exit")
    a, b = runs["shared"][0], runs["per-count"][0]
    same = a["N"] == b["N"] and [f"{v:.9g}" for v in a["geometry"]] == [f"{v:.9g}" for v in b["geometry"]]
    print(f"same best design as the per-count build (9 digits): {same}; N = {a['N']}, "
          f"{' '.join(f'{v:.4f}' for v in a['geometry'])} mm, objective {a['objective']:.2f}; "
          f"warm re-run identical: {a['same_warm']}; verification passed: {a['passed']}")  # fmt: skip


if __name__ == "__main__":
    main()
