"""Benchmark (run by hand): the co-design of the prototype, from its sequential design to its verification.

Target: a co-design of ``studies/prototype_design.toml`` (:func:`vdesign.sizing.codesign.run_codesign`: the
sequential design, the loop problem, the trust-region steps, the verification of both designs) within 60 s of
wall time on this machine. Printed beside the wall time: the process (CPU) time, which a shared machine inflates
less, the time of the steps alone, their count, the masses and the agreement of the in-problem loop with the
verification. Each repeat is a fresh process (cold: imports, loop build).

    python benchmarks/bench_codesign.py [--repeats 1]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "studies" / "prototype_design.toml"
TARGET_S = 60.0

_PROBE = """
import json, sys, time
t0, c0 = time.perf_counter(), time.process_time()
from vdesign.sizing.codesign import run_codesign
from vdesign.study import load_study
result = run_codesign(load_study(sys.argv[1]))
rms, peak = result.agreement()
print(json.dumps({"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
                  "steps_s": result.solve_time, "steps": result.iterations, "accepted": result.accepted,
                  "mass_sequential_kg": result.sequential.best.mass, "mass_codesign_kg": result.result.best.mass,
                  "verified": bool(result.verification is not None and result.verification.passed),
                  "rms_agreement": rms, "peak_agreement": peak}))
"""


def run_once() -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", _PROBE, str(STUDY)], capture_output=True, text=True, env=env,
                         check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    runs = [run_once() for _ in range(args.repeats)]
    wall = statistics.median(r["wall_s"] for r in runs)
    cpu = statistics.median(r["cpu_s"] for r in runs)
    last = runs[-1]
    verdict = "met" if wall <= TARGET_S else "MISSED"
    print(f"co-design of {STUDY.name}: wall {wall:.1f} s (target {TARGET_S:g} s: {verdict}), cpu {cpu:.1f} s, "
          f"trust-region steps {last['steps']} in {last['steps_s']:.1f} s")  # fmt: skip
    rms, peak = 100 * last["rms_agreement"], 100 * last["peak_agreement"]
    print(f"mass {last['mass_sequential_kg'] * 1e3:.1f} g sequential -> {last['mass_codesign_kg'] * 1e3:.1f} g "
          f"co-designed; accepted {last['accepted']}, verified {last['verified']}; in-problem loop against the "
          f"verification: rms {rms:.2g} %, peak {peak:.2g} %")  # fmt: skip


if __name__ == "__main__":
    main()
