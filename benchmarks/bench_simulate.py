"""Benchmark (run by hand): 10 s of SMC tracking at 1 kHz on the thesis prototype, in-process.

    python benchmarks/bench_simulate.py [--duration 10] [--baseline-duration 2] [--repeats 7]

Prints the median wall and CPU time of ``vdesign.simulation`` over ``--repeats`` runs for each path, with peers
measured in the same run (the machine is shared: compare the ratios):

- ``compiled``: the closed loop as generated C (:mod:`vdesign.codegen`), structure memoised in the process;
- ``compiled, first``: the same in a fresh process state (structure built, library loaded from the cache);
- ``interpreted``: the same function evaluated by CasADi (``VDESIGN_COMPILE=never``: no compiler);
- ``numbers built in``: the loop as it was built before (one CasADi function with the study's numbers as
  constants, rebuilt for every run);
- ``solve_ivp``: the closed loop written the usual way, a Python loop calling the controller's ``step`` and
  ``scipy.integrate.solve_ivp`` (LSODA, same tolerances) on the numpy plant per control period (timed over
  ``--baseline-duration`` and scaled to ``--duration``).

Targets: <= 10 ms, >= 1000x real time (both on CPU time: the machine is shared), >= 200x
solve_ivp per period (wall times of the same run).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections import OrderedDict
from pathlib import Path

import numpy as np

import vdesign.closedloop as closed
import vdesign.simulation as sim
from vdesign.assemble import setup_from_study
from vdesign.control.base import Reference
from vdesign.study import load_study
from vdesign.trajectory import sample

STUDY = Path(__file__).resolve().parents[1] / "studies" / "smc_1hz.toml"


def baseline(setup, duration: float) -> tuple[float, np.ndarray]:
    """The usual way: Python loop, controller.step, solve_ivp per control period."""
    from scipy.integrate import solve_ivp

    plant, p, ctl = setup.plant, setup.params, setup.controller
    dt = 1.0 / setup.control_rate
    n = int(round(duration * setup.control_rate))
    t = np.arange(n) * dt
    ref = sample(setup.trajectory, t)
    x = plant.initial_state(p)
    ctl.reset()
    u_held = 0.0
    pos = np.empty(n)
    start = time.perf_counter()
    for k in range(n):
        meas = plant.outputs(x, u_held, p)
        u = ctl.step(t[k], meas, Reference(ref.position[k], ref.velocity[k], ref.acceleration[k], ref.jerk[k]))
        sol = solve_ivp(
            lambda tt, xx, u=u: plant.f(tt, xx, u, p),
            (t[k], t[k] + dt),
            x,
            method="LSODA",
            rtol=1e-6,
            atol=1e-8 * plant.state_scale(p),
        )
        pos[k] = x[0]
        x = sol.y[:, -1]
        u_held = u
    return time.perf_counter() - start, pos


def _built_in(setup) -> None:
    """The former path: the loop with the numbers as constants (vdesign.closedloop._Loop), built every run."""
    n = int(round(setup.trajectory.duration * setup.control_rate))
    t = np.arange(n) / setup.control_rate
    ref = sample(setup.trajectory, t)
    loop = closed._Loop(setup, n)
    inputs = np.vstack([ref.position, ref.velocity, ref.acceleration, ref.jerk, t])
    sim._run_chunks(loop, inputs, t, sim.physical_bounds(loop.names, setup.params))


def _median_time(fn, repeats: int, fresh: bool = False) -> tuple[float, float]:
    """Median wall and CPU (this process) seconds of ``fn()``."""
    walls, cpus = [], []
    for _ in range(repeats):
        if fresh:
            closed._STRUCTURES = OrderedDict()
            closed._JACOBIANS = OrderedDict()
        c0 = time.process_time()
        t0 = time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--baseline-duration", type=float, default=2.0)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    study = load_study(STUDY)
    study = study.model_copy(update={"trajectory": study.trajectory.model_copy(update={"duration": args.duration})})
    setup = setup_from_study(study)
    load0 = os.getloadavg()[0]

    os.environ["VDESIGN_COMPILE"] = "always"
    res = sim.simulate(setup)  # builds (or finds) the library
    compiled = _median_time(lambda: sim.simulate(setup), args.repeats)
    first = _median_time(lambda: sim.simulate(setup), args.repeats, fresh=True)
    os.environ["VDESIGN_COMPILE"] = "never"
    closed._STRUCTURES = OrderedDict()
    ref_res = sim.simulate(setup)
    interpreted = _median_time(lambda: sim.simulate(setup), args.repeats)
    built_in = _median_time(lambda: _built_in(setup), max(3, args.repeats // 2))
    os.environ["VDESIGN_COMPILE"] = "auto"
    c0 = time.process_time()
    base_time, base_pos = baseline(setup, args.baseline_duration)
    base_cpu = (time.process_time() - c0) / args.baseline_duration * args.duration
    base = base_time / args.baseline_duration * args.duration, base_cpu
    load1 = os.getloadavg()[0]

    n = int(args.duration * setup.control_rate)
    diff = float(np.max(np.abs(res.position[: base_pos.size] - base_pos))) * 1e3
    same = np.array_equal(res.states, ref_res.states)
    print(f"SMC tracking (smc_1hz.toml), {args.duration:g} s at {setup.control_rate:g} Hz ({n} samples), median of")
    print(f"{args.repeats} runs; load average {load0:.1f} -> {load1:.1f} on {os.cpu_count()} cores\n")
    print(f"{'path':34s} {'wall':>9s} {'cpu':>9s} {'x real time':>12s} {'x solve_ivp':>12s}")
    print(f"{'':34s} {'':>9s} {'':>9s} {'(cpu)':>12s} {'(wall)':>12s}")
    rows = [
        ("compiled (structure in process)", compiled),
        ("compiled, first in a process", first),
        ("interpreted (no compiler)", interpreted),
        ("numbers built in (before)", built_in),
        ("solve_ivp/LSODA per period", base),
    ]
    for name, (wall, cpu) in rows:
        print(
            f"{name:34s} {wall * 1e3:6.2f} ms {cpu * 1e3:6.2f} ms {args.duration / cpu:11.0f}x {base[0] / wall:11.1f}x"
        )
    print(
        f"\ncompiled vs interpreted: {interpreted[1] / compiled[1]:.1f}x less cpu, identical states: {same}; "
        f"vs numbers built in: {built_in[1] / compiled[1]:.1f}x"
    )
    print(f"max position difference compiled vs solve_ivp: {diff:.2e} mm")
    cpu = compiled[1]
    ok = cpu <= 0.010, args.duration / cpu >= 1000, base[0] / compiled[0] >= 200
    print(
        f"targets: <= 10 ms (cpu) {'met' if ok[0] else 'NOT met'}; >= 1000x real time (cpu) "
        f"{'met' if ok[1] else 'NOT met'}; >= 200x solve_ivp (wall, same run) {'met' if ok[2] else 'NOT met'}"
    )
    print("(solve_ivp's CPU time exceeds its wall time: numpy's BLAS threads; the ratio uses wall times)")


if __name__ == "__main__":
    main()
