"""The closed loop as one CasADi function: built, parametrised, checked, cached and compiled.

One CasADi function maps the loop state (scaled plant states, controller states, input delay line) and one
reference sample to the next loop state and a record (plant states and outputs at the sample, the command, and
the energy quadratures over the interval). The plant is integrated over each control period by a CasADi
integrator built once (``"cvodes"``, default; ``"idas"``) or by a fixed-step RK4 with enough sub-steps for the
plant's fastest mode (``"rk"``, :func:`rk_substeps`). ``mapaccum`` runs a block of samples in one call from Python
(no per-sample Python overhead); the controller is the same law that :meth:`vdesign.control.base.Controller.step`
evaluates on numbers. :class:`_Loop` is that loop with the setup's numbers built in.

With the RK integrator (no input delay, no discrete plant) the loop's numbers are inputs, not constants
(:func:`parametric_loop`): :func:`vdesign.codegen.parametrise` turns every float of the plant parameters, the
controller, the state scale and the sample time into a symbol, so one function (:class:`_Structure`) serves every
study of the same *structure* (plant and controller types, flags, zeros, sub-step count). That function is built
once per process, checked once against the loop with the numbers built in (:func:`_build_structure`), and
compiled to C once per machine (:func:`vdesign.codegen.compiled`, cached under ``$VDESIGN_CACHE``):
:data:`COMPILED_CHUNK` samples per call, 5-10x faster than CasADi's interpreter. A structure is compiled on a
cache miss once it has run :data:`COMPILE_SAMPLES` samples in the process (``VDESIGN_COMPILE=always`` or
``never`` overrides, :func:`_compile_mode`); without a C compiler it runs interpreted after one
:class:`vdesign.codegen.CompileWarning`. Compiled and interpreted runs give the same bytes. Against the former
loop (numbers as constants, which CasADi folds: ``(2 x) 3 -> 6 x``) results differ by rounding only (smc_1hz:
34 of 120 000 ``trajectory.csv`` cells in the 9th significant digit, and the near-zero end-stop spring energy).

:func:`vdesign.simulation.simulate` drives it: :func:`build_loop` (``parametric_loop(setup, n) or _Loop(setup,
n)``), then
``run_block`` per chunk of samples (``run_step`` sample by sample where a block fails). :mod:`vdesign.codegen`
below holds the C compile cache; this module, which knows plants and controllers, sits in the simulation layer.
"""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from vdesign.control.base import Controller, Reference
from vdesign.errors import VdesignError
from vdesign.plants import Plant

__all__ = [
    "CHUNK",
    "COMPILED_CHUNK",
    "COMPILE_SAMPLES",
    "N_INPUTS",
    "plant_outputs",
    "plant_power_terms",
    "rk_substeps",
    "predicted_substeps",
    "build_loop",
    "LoopSetup",
]


class LoopSetup(Protocol):
    """What the loop is built from, read only (:class:`vdesign.simulation.SimulationSetup` gives it)."""

    @property
    def plant(self) -> Plant: ...

    @property
    def params(self) -> Any: ...

    @property
    def controller(self) -> Controller: ...

    @property
    def control_rate(self) -> float: ...

    @property
    def integrator(self) -> str: ...

    @property
    def rtol(self) -> float: ...

    @property
    def atol(self) -> float: ...

    @property
    def substeps(self) -> int: ...


#: Samples per compiled call: mapaccum's build time grows faster than linearly with its length (10000: 0.22 s,
#: 100: 1 ms, measured), the run time per sample does not, and chunks let a diverging run stop early.
CHUNK = 100

#: Inputs of one loop sample: the reference and its three derivatives, the time, the position sensor's noise.
N_INPUTS = 6


def plant_outputs(plant: Plant, x: Any, u: Any, p: Any, t: Any) -> dict[str, Any]:
    """``plant.outputs`` at time ``t`` for a plant whose load changes in time (``plant.timed``), else without it."""
    if plant.timed is not None and plant.timed(p):
        return plant.outputs(x, u, p, t)  # type: ignore[call-arg]
    return plant.outputs(x, u, p)


def plant_power_terms(plant: Plant, x: Any, u: Any, p: Any, t: Any) -> dict[str, Any]:
    """``plant.power_terms`` at time ``t`` for a timed plant (:func:`plant_outputs`), else without it."""
    if plant.timed is not None and plant.timed(p):
        return plant.power_terms(x, u, p, t)  # type: ignore[call-arg]
    return plant.power_terms(x, u, p)


# -------------------------------------------------------------------------------------------- building
def _rk4(fun: Any, x: Any, u: Any, t0: Any, h: float, n: int) -> tuple[Any, Any]:
    """``n`` RK4 steps of ``(dx, dq) = fun(x, u, t)``; returns the end state and the integral of ``dq``."""
    q = None
    t = t0
    for _ in range(n):
        k1x, k1q = fun(x, u, t)
        k2x, k2q = fun(x + h / 2 * k1x, u, t + h / 2)
        k3x, k3q = fun(x + h / 2 * k2x, u, t + h / 2)
        k4x, k4q = fun(x + h * k3x, u, t + h)
        x = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        dq = h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        q = dq if q is None else q + dq
        t = t + h
    return x, q


def _stiffness(plant: Plant, params: Any, x0: np.ndarray, scale: np.ndarray) -> float:
    """Largest |eigenvalue| of the scaled Jacobian at the probe states and at mid-travel command [1/s]."""
    import casadi as ca

    z = ca.SX.sym("z", len(x0))
    u = ca.SX.sym("u")
    ode = plant.f(0.0, z * ca.DM(scale), u, params) / ca.DM(scale)
    jac = ca.Function("plant_jacobian", [z, u], [ca.jacobian(ode, z)])
    return _worst_eigenvalue(lambda zz, uu: jac(zz, uu), plant, params, x0, scale)


def _probe_states(plant: Plant, params: Any, x0: np.ndarray) -> list[np.ndarray]:
    """States at which the plant's stiffness is probed: the initial state, each pressure at half and 1.5x its
    start value (check valves closed at the start open there, :mod:`vdesign.hydraulics.circuit`), and the plant's
    own ``stiffness_probes``."""
    probes = [x0]
    for j, name in enumerate(plant.state_names(params)):
        if name.startswith("pressure") and x0[j] > 0.0:
            for factor in (0.5, 1.5):
                probe = np.array(x0, dtype=float)
                probe[j] *= factor
                probes.append(probe)
    if plant.stiffness_probes is not None:
        probes.extend(np.asarray(xp, dtype=float) for xp in plant.stiffness_probes(params, x0))
    return probes


def _worst_eigenvalue(jac: Any, plant: Plant, params: Any, x0: np.ndarray, scale: np.ndarray) -> float:
    """Largest |eigenvalue| of the scaled ``jac(z, u)`` over :func:`_probe_states` and ``u = 0``, half the
    input limit and the plant's ``stiffness_commands`` [1/s] (one rule for the loop with numbers built in and the
    parametrised one)."""
    limit = plant.input_limit(params)
    u_mid = 0.5 * limit if math.isfinite(limit) else 0.0
    commands = (0.0, u_mid) + (tuple(plant.stiffness_commands(params)) if plant.stiffness_commands else ())
    worst = 0.0
    for xp in _probe_states(plant, params, x0):
        for uu in commands:
            jacobian = np.array(jac(xp / scale, uu))
            if not np.all(np.isfinite(jacobian)):
                names = plant.state_names(params)
                rows = sorted({names[i] for i in np.nonzero(~np.isfinite(jacobian))[0]})
                raise VdesignError(
                    f"the plant's equations are not finite at its initial state (the rate of {', '.join(rows)}): a "
                    "study value is outside its physical range (a bulk modulus, volume, area or mass near zero)"
                )
            eig = np.linalg.eigvals(jacobian)
            worst = max(worst, float(np.max(np.abs(eig))))
    return worst


def _assemble_loop(
    plant: Plant,
    p: Any,
    ctl: Controller,
    scale: Any,
    layout: tuple[int, int, int],
    advance: Any,
    sym: Any,
) -> tuple[Any, Any, Any, Any, tuple[str, ...]]:
    """One control period of the closed loop: ``(s, inp, s_next, record, output_names)`` as symbols.

    ``s`` = scaled plant states, controller states, input delay line, held input; ``inp`` = reference (4),
    ``t_k`` and the position sensor's noise at ``t_k`` (added to the ``position`` the controller measures);
    ``record`` = plant states, command, outputs, the quadratures of ``advance(z, u, t_k)`` and the controller's
    next state.
    """
    import casadi as ca

    n, nc, d = layout
    ns_loop = n + nc + d + 1
    s = sym.sym("s", ns_loop)
    inp = sym.sym("inp", N_INPUTS)  # reference (4), t_k, position noise
    zk = s[0:n]
    xc = s[n : n + nc]
    buf = s[n + nc : n + nc + d]
    u_held = s[n + nc + d]
    xk = zk * scale
    t_k = inp[4]
    meas = dict(plant_outputs(plant, xk, u_held, p, t_k))
    meas["position"] = meas["position"] + inp[5]  # the sensor's noise; the plant's own position is unchanged
    ref = Reference(inp[0], inp[1], inp[2], inp[3])
    xc_in = xc if nc > 0 else np.zeros(0)
    u_cmd, xc_next = ctl.law(xc_in, t_k, meas, ref)
    u_plant = buf[0] if d > 0 else u_cmd
    buf_next = [buf[i] for i in range(1, d)] + [u_cmd] if d > 0 else []
    z_next, q = advance(zk, u_plant, t_k)
    out = plant_outputs(plant, xk, u_plant, p, t_k)
    output_names = tuple(out)
    parts = [z_next]
    xc_col = None
    if nc > 0:
        xc_col = ca.reshape(xc_next, nc, 1) if not isinstance(xc_next, np.ndarray) else ca.DM(xc_next)
        parts.append(xc_col)
    parts += buf_next + [u_plant]
    s_next = ca.vertcat(*parts)
    record = ca.vertcat(xk, u_cmd, *[out[k] for k in output_names], q, *([xc_col] if xc_col is not None else []))
    return s, inp, s_next, record, output_names


def _rk_rhs(plant: Plant, p: Any, scale: Any, n: int, extra: Any) -> tuple[Any, tuple[str, ...]]:
    """``rhs(z, u, tau, extra) -> (dz/dt, powers)`` on scaled states, and the power names."""
    import casadi as ca

    z = ca.SX.sym("z", n)
    u = ca.SX.sym("u")
    tau = ca.SX.sym("tau")
    xs = z * scale
    powers = plant_power_terms(plant, xs, u, p, tau)
    quad = ca.vertcat(*powers.values()) if powers else ca.SX.zeros(0, 1)
    ode = plant.f(tau, xs, u, p) / scale
    # f and power_terms each rebuild the plant's intermediate terms: common subexpressions merged once here
    # (0.6 ms) take the loop from ~1530 to ~1230 operations per sample; merged operations give the same bits
    ode, quad = ca.cse([ode, quad])
    return ca.Function("rhs", [z, u, tau, extra], [ode, quad]), tuple(powers)


class _Records:
    """Splits a loop's records into states, command, outputs and energies (``layout``, names set by the loop)."""

    layout: tuple[int, int, int]
    output_names: tuple[str, ...]
    power_names: tuple[str, ...]

    def unpack(self, rec: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
        n = self.layout[0]
        states = rec[:n].T
        cmd = rec[n]
        k = n + 1
        outs = {name: rec[k + i] for i, name in enumerate(self.output_names)}
        k += len(self.output_names)
        energy = {name: rec[k + i] for i, name in enumerate(self.power_names)}
        return states, cmd, outs, energy

    def controller_record(self, rec: np.ndarray) -> np.ndarray:
        """The controller's state after each sample, shape (samples, controller states)."""
        k = self.layout[0] + 1 + len(self.output_names) + len(self.power_names)
        return rec[k : k + self.layout[1]].T


class _Loop(_Records):
    """The closed loop of one setup, its numbers built into the CasADi function (every integrator)."""

    def __init__(self, setup: LoopSetup, n_samples: int) -> None:
        import casadi as ca

        plant, p, ctl = setup.plant, setup.params, setup.controller
        self.dt = dt = 1.0 / setup.control_rate
        self.names = plant.state_names(p)
        n = len(self.names)
        self.scale = scale = np.asarray(plant.state_scale(p), dtype=float)
        self.x0 = np.asarray(plant.initial_state(p), dtype=float)
        delay = plant.input_delay(p)
        self.delay_samples = d = int(round(delay * setup.control_rate))
        self.delay_note = ""
        if d > 0 and abs(d * dt - delay) > 1e-9 * max(delay, 1.0):
            self.delay_note = f" (input delay {delay:g} s rounded to {d} control periods)"
        nc = ctl.n_states
        self.layout = (n, nc, d)
        self.compiled = False

        # plant over one interval, scaled states z = x / scale, quadratures of the power terms
        sdm = ca.DM(scale)
        update = getattr(plant, "update", None)  # a discrete plant (vdesign.plants.statespace.DiscretePlant)
        if update is not None:
            period = float(plant.sample_time(p))  # type: ignore[attr-defined]
            if abs(period * setup.control_rate - 1.0) > 1e-9:
                raise ValueError(f"control rate {setup.control_rate:g} Hz does not match the sample time {period:g} s")
            self.power_names: tuple[str, ...] = ()

            def advance(zk: Any, uk: Any, t: Any) -> tuple[Any, Any]:
                return update(zk * sdm, uk, p) / sdm, ca.MX.zeros(0, 1)  # exactly one sample

            # MX admits controllers evaluated by a callback (vdesign.control.lqg_adapter)
            sym: type[ca.MX] | type[ca.SX] = ca.MX
            self.substeps = 0
        elif setup.integrator in ("cvodes", "idas"):
            z = ca.SX.sym("z", n)
            u = ca.SX.sym("u")
            tk = ca.SX.sym("tk")
            tau = ca.SX.sym("tau")
            xs = z * sdm
            powers = plant_power_terms(plant, xs, u, p, tk + tau)
            self.power_names = tuple(powers)
            quad = ca.vertcat(*powers.values()) if powers else ca.SX.zeros(0, 1)
            ode = plant.f(tk + tau, xs, u, p) / sdm
            dae: dict[str, Any] = {"x": z, "p": ca.vertcat(u, tk), "t": tau, "ode": ode}
            if powers:
                dae["quad"] = quad
            opts = {"abstol": setup.atol, "reltol": setup.rtol, "max_num_steps": 20000}
            integ = ca.integrator("plant", setup.integrator, dae, 0.0, dt, opts)

            def advance(zk: Any, uk: Any, t: Any) -> tuple[Any, Any]:
                res = integ(x0=zk, p=ca.vertcat(uk, t))
                return res["xf"], (res["qf"] if powers else ca.MX.zeros(0, 1))

            sym = ca.MX
            self.substeps = 0
        elif setup.integrator == "rk":
            rhs, self.power_names = _rk_rhs(plant, p, sdm, n, ca.SX.zeros(0, 1))
            self.substeps = n_sub = rk_substeps(setup, _stiffness(plant, p, self.x0, scale))

            def advance(zk: Any, uk: Any, t: Any) -> tuple[Any, Any]:
                def fun(xx: Any, uu: Any, tt: Any) -> tuple[Any, Any]:
                    a, b = rhs(xx, uu, tt, ca.SX.zeros(0, 1))
                    return a, b

                return _rk4(fun, zk, uk, t, dt / n_sub, n_sub)

            sym = ca.SX
        else:
            raise ValueError(f"unknown integrator {setup.integrator!r} (cvodes, idas, rk)")

        s, inp, s_next, record, self.output_names = _assemble_loop(plant, p, ctl, sdm, self.layout, advance, sym)
        self.n_record = record.shape[0]
        self.step = ca.Function("loop", [s, inp], [s_next, record])
        self.chunk = min(n_samples, CHUNK)
        self.batch = self.step.mapaccum("loop_chunk", self.chunk)
        xc0 = ctl.initial_state() if nc > 0 else np.zeros(0)
        self.s0 = np.concatenate([self.x0 / scale, xc0, np.zeros(d), [0.0]])

    def run_block(self, s: np.ndarray, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(s after the block, records)`` of ``inputs.shape[1] <= chunk`` samples from loop state ``s``."""
        m = inputs.shape[1]
        fun = self.batch if m == self.chunk else self.step.mapaccum("loop_tail", m)
        s_all, rec = fun(s, inputs)
        return np.array(s_all)[:, -1], np.array(rec).reshape(self.n_record, m)

    def run_step(self, s: np.ndarray, inp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One sample: ``(next loop state, record)``."""
        s_next, r = self.step(s, inp)
        return np.array(s_next).reshape(-1), np.array(r).reshape(-1)


def rk_substeps(setup: LoopSetup, stiffness: float) -> int:
    """RK4 sub-steps per control period: ``setup.substeps``, raised so that ``h |lambda|_max <= b``.

    ``b`` is the plant's ``step_bound`` (:class:`vdesign.plants.Plant`), 1 without one (RK4's stability rule).
    """
    dt = 1.0 / setup.control_rate
    step_bound = setup.plant.step_bound
    bound = float(step_bound(setup.params)) if step_bound is not None else 1.0
    return max(setup.substeps, int(math.ceil(dt * stiffness / bound)))


def predicted_substeps(plant: Plant, params: Any, control_rate: float, substeps: int, integrator: str = "rk") -> int:
    """The RK4 sub-steps per control period :func:`simulate` will take on ``plant`` (the rule of
    :func:`rk_substeps` on the same stiffness probes), found from the plant alone before any loop is built;
    ``substeps`` for the variable-step integrators and discrete plants, whose step count is bounded per sample."""
    if integrator != "rk" or getattr(plant, "update", None) is not None:
        return int(substeps)
    x0 = np.asarray(plant.initial_state(params), dtype=float)
    scale = np.asarray(plant.state_scale(params), dtype=float)
    dt = 1.0 / control_rate
    bound = float(plant.step_bound(params)) if plant.step_bound is not None else 1.0
    return max(int(substeps), int(math.ceil(dt * _stiffness(plant, params, x0, scale) / bound)))


# --------------------------------------------------------------------------- parametrised and compiled loop
#: Samples per call of the compiled loop (the generated C loops over them; a tail block is padded). Calls from
#: Python cost ~20 us each: 1000 per call ran 10 000 samples in 6.3 ms, 100 per call in 8.2 ms (measured).
COMPILED_CHUNK = 1000

#: A loop structure is compiled on a cache miss once the samples it has run in this process, this run
#: included, reach this many (the build takes ~0.25 s, the interpreted loop ~6 us per sample, the compiled one
#: ~0.6 us: 5000 samples is where a build starts to pay within a few runs); a cached library is used at once.
COMPILE_SAMPLES = 5000

#: Name of the compiled block: the recipe (``_block_function`` of COMPILED_CHUNK samples) is in the name, so the
#: cache key can come from the one-sample loop's source (vdesign.codegen.compiled, ``key_of``).
_COMPILED_NAME = f"vdesign_loop_block{COMPILED_CHUNK}_v1"

#: Loop structures kept per process (least recently used are dropped).
_MAX_STRUCTURES = 32


@dataclass
class _Structure:
    """A closed loop whose numbers are inputs: ``step(s, inp, c)``; built once per structure and process."""

    step: Any
    n_record: int
    output_names: tuple[str, ...]
    power_names: tuple[str, ...]
    blocks: dict[int, Any] = field(default_factory=dict)
    compiled: Any = None
    looked_up: bool = False
    failed: bool = False
    samples: int = 0
    key: str | None = None  # vdesign.codegen.structure_key of the compiled block, or None: key on its source

    def facts(self) -> dict[str, Any]:
        """What a cache hit needs besides the library (stored next to it)."""
        return {"n_record": self.n_record, "output_names": self.output_names, "power_names": self.power_names}

    def block(self, m: int) -> Any:
        """``(s, inputs[5 x m], c) -> (s after each sample, records)``, interpreted."""
        if m not in self.blocks:
            self.blocks[m] = _block_function(self.step, m, f"loop_block{m}")
        return self.blocks[m]


def _block_function(step: Any, m: int, name: str) -> Any:
    """``m`` samples of ``step`` in one function, the parameters ``c`` broadcast to every sample."""
    import casadi as ca

    acc = step.mapaccum("acc", m)
    s = ca.MX.sym("s", step.size1_in(0))
    inp = ca.MX.sym("inp", step.size1_in(1), m)
    c = ca.MX.sym("c", step.size1_in(2))
    return ca.Function(name, [s, inp, c], acc(s, inp, ca.repmat(c, 1, m)), ["s", "inp", "c"], ["s_all", "rec"])


def _compiled_block(step: Any, build: bool, key: str | None = None, facts: dict[str, Any] | None = None) -> Any:
    """The compiled COMPILED_CHUNK-sample block of ``step`` from the cache (or built when ``build``), or None.

    With a structure ``key`` (:func:`vdesign.codegen.structure_key`) the library is found without ``step``'s
    source, and ``facts`` are stored with it; without one, the key is ``step``'s generated source.
    """
    from vdesign.codegen import compiled

    def block() -> Any:  # built on a cache miss only (a mapaccum of 1000 takes ~0.1 s to build)
        return _block_function(step, COMPILED_CHUNK, _COMPILED_NAME)

    block.__name__ = _COMPILED_NAME
    if key is not None:
        return compiled(block, build=build, key=key, meta=facts)
    return compiled(block, build=build, key_of=step)


class _LazyStep:
    """The one-sample loop of a structure found in the cache, built only when called (a failed block's re-run)."""

    def __init__(self, rebuild: Any) -> None:
        self._rebuild = rebuild
        self._fun: Any = None

    def _get(self) -> Any:
        if self._fun is None:
            structure = self._rebuild()
            if structure is None:
                raise RuntimeError("the loop of a cached compiled library could not be rebuilt")
            self._fun = structure.step
        return self._fun

    def __call__(self, *args: Any) -> Any:
        return self._get()(*args)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._get(), name)


def _cached_structure(key: str | None, rebuild: Any, sizes: tuple[int, int] | None = None) -> _Structure | None:
    """The structure of a compiled library cached under ``key``, without building its symbols; else None.

    ``sizes`` are the loop state's and the parameter vector's lengths of the setup that asks: a library whose
    block takes other sizes (another structure under the key) is not used, nor is one whose record fails
    :func:`vdesign.codegen.compiled`'s checks (size, hash, signature).
    """
    from vdesign.codegen import compiled, library_meta, library_path

    if key is None or _compile_mode() == "never":
        return None
    path = library_path(_COMPILED_NAME, key)
    facts = library_meta(path) if path is not None else None
    if facts is None:
        return None

    def unbuilt() -> Any:  # never called: build=False only looks the library up
        raise AssertionError("a cache look-up does not build")

    unbuilt.__name__ = _COMPILED_NAME
    fun = compiled(unbuilt, build=False, key=key, meta=facts)
    try:
        structure = _Structure(
            step=_LazyStep(rebuild),
            n_record=int(facts["n_record"]),
            output_names=tuple(str(v) for v in facts["output_names"]),
            power_names=tuple(str(v) for v in facts["power_names"]),
            compiled=fun,
            looked_up=True,
            key=key,
        )
    except (KeyError, TypeError, ValueError):
        return None
    if fun is None or fun.size1_out(1) != structure.n_record:
        return None
    expected = (COMPILED_CHUNK, N_INPUTS) + (sizes or (fun.size1_in(0), fun.size1_in(2)))
    have = (fun.size2_in(1), fun.size1_in(1), fun.size1_in(0), fun.size1_in(2))
    if fun.n_in() != 3 or have != expected:
        from vdesign.codegen import _warn_once

        _warn_once(f"the cached library {path} takes inputs of sizes {have}, this loop {expected}: not used")
        return None
    return structure


_STRUCTURES: OrderedDict[Any, _Structure | None] = OrderedDict()
_JACOBIANS: OrderedDict[Any, Any] = OrderedDict()  # (z, u, c) -> d(dz/dt)/dz of a plant structure, or None


def _compile_mode() -> str:
    mode = os.environ.get("VDESIGN_COMPILE", "auto").strip().lower() or "auto"
    if mode not in ("auto", "always", "never"):
        raise VdesignError(f"VDESIGN_COMPILE must be auto, always or never, got {mode!r}")
    return mode


class _ParamLoop(_Records):
    """The closed loop of one setup on a shared :class:`_Structure`: the setup's numbers go in as ``c``."""

    def __init__(self, setup: LoopSetup, structure: _Structure, values: np.ndarray, n_samples: int) -> None:
        plant, p, ctl = setup.plant, setup.params, setup.controller
        self.names = plant.state_names(p)
        self.scale = np.asarray(plant.state_scale(p), dtype=float)
        self.x0 = np.asarray(plant.initial_state(p), dtype=float)
        self.layout = (len(self.names), ctl.n_states, 0)
        self.delay_note = ""
        self.structure = structure
        self.values = values
        self.n_record = structure.n_record
        self.output_names = structure.output_names
        self.power_names = structure.power_names
        xc0 = ctl.initial_state() if ctl.n_states > 0 else np.zeros(0)
        self.s0 = np.concatenate([self.x0 / self.scale, xc0, [0.0]])
        mode = _compile_mode()
        structure.samples += n_samples
        if structure.compiled is None and mode != "never" and not structure.failed:
            build = mode == "always" or structure.samples >= COMPILE_SAMPLES
            if build or not structure.looked_up:  # a cache look-up once per structure, a build when it pays
                structure.looked_up = True
                structure.compiled = _compiled_block(structure.step, build, structure.key, structure.facts())
                structure.failed = build and structure.compiled is None  # no retry in this process
        self.compiled = structure.compiled is not None
        self.chunk = COMPILED_CHUNK if self.compiled else min(n_samples, CHUNK)
        self._buffers: dict[int, _Buffers] = {}

    def run_block(self, s: np.ndarray, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(s after the block, records)`` of ``inputs.shape[1] <= chunk`` samples from loop state ``s``."""
        m = inputs.shape[1]
        if self.compiled:  # the compiled block always runs COMPILED_CHUNK samples: pad with the last input
            fun = self.structure.compiled
            width = COMPILED_CHUNK
        else:
            fun = self.structure.block(m)
            width = m
        if width not in self._buffers:
            self._buffers[width] = _Buffers(fun, width, self.values)
        return self._buffers[width].run(s, inputs)

    def run_step(self, s: np.ndarray, inp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One sample: ``(next loop state, record)``."""
        s_next, r = self.structure.step(s, inp, self.values)
        return np.array(s_next).reshape(-1), np.array(r).reshape(-1)


class _Buffers:
    """Calls of a block function through ``casadi.Function.buffer``: inputs and outputs in numpy arrays.

    Converting a 30 x 1000 ``DM`` result to numpy costs ~1 ms, more than the compiled block takes to compute
    it; the buffer lets the function read and write the arrays in place (column-major: a ``(width, rows)``
    C-order array is a ``rows x width`` CasADi matrix).
    """

    def __init__(self, fun: Any, width: int, values: np.ndarray) -> None:
        self.width = width
        self.s = np.zeros(fun.size1_in(0))
        self.inp = np.zeros((width, fun.size1_in(1)))
        self.c = np.ascontiguousarray(values, dtype=float)
        self.s_all = np.zeros((width, fun.size1_out(0)))
        self.rec = np.zeros((width, fun.size1_out(1)))
        self.buffer, self.trigger = fun.buffer()
        for i, arr in enumerate((self.s, self.inp, self.c)):
            self.buffer.set_arg(i, arr.data)
        for i, arr in enumerate((self.s_all, self.rec)):
            self.buffer.set_res(i, arr.data)

    def run(self, s: np.ndarray, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = inputs.shape[1]
        self.s[:] = s
        self.inp[:m] = inputs.T
        self.inp[m:] = inputs[:, -1]
        self.trigger()
        if self.buffer.ret() != 0:  # as a direct call raises: the caller re-runs the block sample by sample
            raise RuntimeError(f"loop block evaluation failed (status {self.buffer.ret()})")
        return self.s_all[m - 1].copy(), self.rec[:m].T.copy()


def parametric_loop(setup: LoopSetup, n_samples: int) -> _ParamLoop | None:
    """The setup's loop on a memoised parametrised structure, or ``None`` where that does not apply.

    Applies to the RK integrator without an input delay or a discrete plant: the loop is then one ``SX``
    function whose inputs carry every float of the plant parameters and the controller
    (:func:`vdesign.codegen.parametrise`). Its structure is checked once per process against the loop with
    the numbers built in (:class:`_Loop`) at the initial state and a perturbed one; a structure that
    disagrees, or whose formulas need numbers (a branch on a parameter), is remembered and runs as
    :class:`_Loop`.
    """
    import casadi as ca

    from vdesign.codegen import NotParametric, parametrise, symbols_only

    plant, p, ctl = setup.plant, setup.params, setup.controller
    if setup.integrator != "rk" or getattr(plant, "update", None) is not None or plant.input_delay(p) != 0.0:
        return None
    scale = tuple(float(v) for v in plant.state_scale(p))
    dt = 1.0 / setup.control_rate
    try:
        (p_s, ctl_s, scale_s, dt_s), signature, values, symbols = parametrise((p, ctl, scale, dt), ca.SX)
    except NotParametric:
        return None
    n = len(scale)
    c = ca.vertcat(*symbols) if symbols else ca.SX.zeros(0, 1)
    base_key = (plant, signature, n, setup.substeps)
    c_num = np.array(values, dtype=float)
    if base_key not in _JACOBIANS:
        try:
            with symbols_only():
                z = ca.SX.sym("z", n)
                u = ca.SX.sym("u")
                sv = ca.vertcat(*scale_s)
                ode = plant.f(0.0, z * sv, u, p_s) / sv
                jac = ca.Function("plant_jacobian", [z, u, c], [ca.jacobian(ode, z)])
        except (NotParametric, RuntimeError, TypeError):
            jac = None
        _remember(_JACOBIANS, base_key, jac)
    jac = _JACOBIANS[base_key]
    if jac is None:
        return None
    x0 = np.asarray(plant.initial_state(p), dtype=float)
    stiff = _worst_eigenvalue(lambda zz, uu: jac(zz, uu, c_num), plant, p, x0, np.array(scale))
    n_sub = rk_substeps(setup, stiff)
    key = (base_key, n_sub)
    if key in _STRUCTURES:
        _STRUCTURES.move_to_end(key)
        structure = _STRUCTURES[key]
    else:
        from vdesign.codegen import structure_key

        skey = structure_key(_COMPILED_NAME, plant, signature, n, setup.substeps, n_sub)

        def build() -> _Structure | None:
            return _build_structure(setup, p_s, ctl_s, scale_s, dt_s, c, n_sub, c_num, skey)

        x_size = n + setup.controller.n_states + 1  # the loop state: plant, controller, last command
        structure = _cached_structure(skey, build, (x_size, int(c_num.size))) or build()
        _remember(_STRUCTURES, key, structure)
    if structure is None:
        return None
    return _ParamLoop(setup, structure, c_num, n_samples)


def _remember(memo: OrderedDict[Any, Any], key: Any, value: Any) -> None:
    memo[key] = value
    while len(memo) > _MAX_STRUCTURES:
        memo.popitem(last=False)


def _build_structure(
    setup: LoopSetup,
    p_s: Any,
    ctl_s: Any,
    scale_s: tuple[Any, ...],
    dt_s: Any,
    c: Any,
    n_sub: int,
    c_num: np.ndarray,
    key: str | None = None,
) -> _Structure | None:
    """Build the parametrised loop and check it against :class:`_Loop` (``None`` when they disagree)."""
    import casadi as ca

    from vdesign.codegen import NotParametric, symbols_only

    plant = setup.plant
    n = len(scale_s)
    layout = (n, setup.controller.n_states, 0)
    try:
        with symbols_only():
            sv = ca.vertcat(*scale_s)
            rhs, power_names = _rk_rhs(plant, p_s, sv, n, c)

            def advance(zk: Any, uk: Any, t: Any) -> tuple[Any, Any]:
                def fun(xx: Any, uu: Any, tt: Any) -> tuple[Any, Any]:
                    a, b = rhs(xx, uu, tt, c)
                    return a, b

                return _rk4(fun, zk, uk, t, dt_s / n_sub, n_sub)

            s, inp, s_next, record, output_names = _assemble_loop(plant, p_s, ctl_s, sv, layout, advance, ca.SX)
            step = ca.Function("loop", [s, inp, c], [s_next, record], ["s", "inp", "c"], ["s_next", "rec"])
    except (NotParametric, RuntimeError, TypeError):
        return None
    if step.has_free():
        return None
    structure = _Structure(
        step=step,
        n_record=int(record.shape[0]),
        output_names=output_names,
        power_names=power_names,
        key=key,
    )
    if _compile_mode() != "never":
        structure.looked_up = True
        structure.compiled = _compiled_block(step, False, key, structure.facts())
        if structure.compiled is not None:  # built, after the check below, by an earlier run
            return structure
    # the same numbers through the loop with them built in: equal to rounding, or this structure is not used
    reference = _Loop(setup, 1)
    if reference.substeps != n_sub or reference.n_record != record.shape[0]:
        return None
    rng = np.random.default_rng(0)
    s0 = reference.s0
    for trial in range(3):
        s_try = (
            s0 if trial == 0 else s0 * (1.0 + 0.01 * rng.standard_normal(s0.size)) + 0.01 * rng.standard_normal(s0.size)
        )
        inp_try = np.zeros(N_INPUTS) if trial == 0 else rng.standard_normal(N_INPUTS) * 1e-2
        a = np.concatenate([np.array(v).ravel() for v in step(s_try, inp_try, c_num)])
        b = np.concatenate([np.array(v).ravel() for v in reference.step(s_try, inp_try)])
        # CasADi folds built-in constants ((2 x) 3 -> 6 x): the two differ by rounding, not more
        finite = np.abs(b[np.isfinite(b)])
        atol = 1e-12 * float(np.max(finite, initial=0.0))
        if not np.allclose(a, b, rtol=1e-9, atol=atol, equal_nan=True):
            return None
    return structure


def build_loop(setup: LoopSetup, n_samples: int) -> _Loop | _ParamLoop:
    """The closed loop of ``setup`` for a run of ``n_samples``: on a shared parametrised structure
    (:func:`parametric_loop`) where that applies, else with its numbers built in (:class:`_Loop`)."""
    return parametric_loop(setup, n_samples) or _Loop(setup, n_samples)
