"""Closed-loop simulation: a discrete controller with zero-order hold, the plant integrated between samples.

The whole loop is compiled once per run: one CasADi function maps the loop state (scaled plant states,
controller states, input delay line) and one reference sample to the next loop state and a record (plant
states and outputs at the sample, the command, and the energy quadratures over the interval). The plant is
integrated over each control period by a CasADi integrator built once (``"cvodes"``, default; ``"idas"``)
or by a fixed-step RK4 with enough sub-steps for the plant's fastest mode (``"rk"``). ``mapaccum`` runs all
samples in one call from Python (no per-sample Python overhead); the controller is the same law that
:meth:`vdesign.control.base.Controller.step` evaluates on numbers.

Plant states are scaled by :func:`state_scale` before integration (one scalar ``abstol`` for Pa and m).
A run whose states become non-finite or non-physical (:func:`physical_bounds`: pressure above 1e9 Pa, the
piston far through an end stop), or whose integrator fails, stops with ``status = "diverged"`` or
``"failed"`` and a message naming the time and the state.

Examples
--------
>>> from vdesign.assemble import setup_from_study
>>> from vdesign.study import parse_study
>>> table_i = {"speed": "1750 rpm", "stator_radius": "17 mm", "rotor_radius": "16 mm", "vane_width": "3.3 mm",
...            "depth": "16 mm", "vane_count": 4, "max_offset": "0.7 mm"}  # the thesis pump
>>> rig = {"pump": table_i, "fluid": {"preset": "water"}, "cylinder": {"bore": "19.05 mm", "stroke": "101.6 mm"},
...        "load": {"mass": "10 kg", "viscous": "400 N*s/m"},  # the thesis rig (chapter II, Table II)
...        "controller": {"type": "smc", "lambda": "19.5 1/s", "gain": "2e7 mm/s^3"}}  # Table III
>>> study = parse_study(rig | {"trajectory": {"duration": "0.05 s"}}, name="doc")
>>> result = simulate(setup_from_study(study))
>>> result.status, len(result.time)
('ok', 50)
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vdesign.control.base import Controller, Reference
from vdesign.plants import Plant
from vdesign.trajectory import ReferenceSamples, Trajectory, sample

#: Samples per compiled call: mapaccum's build time grows faster than linearly with its length (10000: 0.22 s,
#: 100: 1 ms, measured), the run time per sample does not, and chunks let a diverging run stop early.
CHUNK = 100

__all__ = [
    "SimulationSetup",
    "SimulationResult",
    "TrackingSummary",
    "simulate",
    "run_study",
    "plot_tracking",
    "physical_bounds",
    "PRESSURE_BOUND",
]


@dataclass(frozen=True)
class SimulationSetup:
    """Everything a run needs (built from a study by :func:`vdesign.assemble.setup_from_study`).

    Parameters
    ----------
    plant : Plant
        The dynamic model.
    params : object
        The plant's parameter dataclass.
    controller : Controller
        The discrete law (its ``dt`` must equal ``1/control_rate``).
    trajectory : Trajectory
        The reference.
    control_rate : float
        Controller sample rate [Hz].
    integrator : {"cvodes", "idas", "rk"}
        Plant integration between samples.
    rtol, atol : float
        Integrator tolerances (on scaled states).
    substeps : int
        Minimum RK4 sub-steps per control period (``"rk"``; raised automatically for stiff plants).
    metrics_start : float
        Errors in :meth:`SimulationResult.summary` are taken from this time on [s].
    name : str
        Study name.
    """

    plant: Plant
    params: Any
    controller: Controller
    trajectory: Trajectory
    control_rate: float = 1000.0
    integrator: str = "rk"
    rtol: float = 1e-6
    atol: float = 1e-8
    substeps: int = 2
    metrics_start: float = 0.0
    name: str = "study"


@dataclass(frozen=True)
class TrackingSummary:
    """Tracking metrics of a run (errors from ``metrics_start`` on)."""

    status: str
    rms_error_mm: float
    max_error_mm: float
    rms_error_pct: float
    max_offset_mm: float
    saturated_pct: float
    samples: int
    wall_time_s: float
    cavitation_pct: float = 0.0
    energy_in_J: float = float("nan")
    work_out_J: float = float("nan")
    thesis_work_J: float = float("nan")
    efficiency_pct: float = float("nan")
    thesis_efficiency_pct: float = float("nan")
    balance_residual_pct: float = float("nan")
    output_suffix: str = "_mm"  # column unit of the errors: "_mm", or a state-space model's output unit
    input_suffix: str = "_mm"  # column unit of the actuator: stator offset, or the model's input unit

    def to_frame(self) -> Any:
        """A one-row pandas DataFrame (error and offset columns in the run's units)."""
        import pandas as pd

        row = {k: v for k, v in self.__dict__.items() if k not in ("output_suffix", "input_suffix")}
        renames = {
            "rms_error_mm": f"rms_error{self.output_suffix}",
            "max_error_mm": f"max_error{self.output_suffix}",
            "max_offset_mm": f"max_input{self.input_suffix}" if self.input_suffix != "_mm" else "peak_offset_mm",
        }
        return pd.DataFrame([{renames.get(k, k): v for k, v in row.items()}])


@dataclass(frozen=True)
class SimulationResult:
    """One run, one entry per control sample ``t_k = k / control_rate``.

    Attributes
    ----------
    status : str
        ``"ok"``, ``"diverged"`` (a state became non-finite or non-physical) or ``"failed"`` (the integrator
        failed).
    message : str
        What happened, with the time and the state when not ok.
    time : numpy.ndarray
        Sample times [s].
    reference : ReferenceSamples
        Reference and its derivatives [m, m/s, ...].
    states : numpy.ndarray
        Plant states at the samples, shape (samples, n) [SI], named by ``state_names``.
    offset_command : numpy.ndarray
        The controller's command [m] (before any input delay).
    outputs : dict of numpy.ndarray
        The plant's named outputs at each sample [SI].
    energy : dict of numpy.ndarray
        Energy of each ``power_terms`` entry over ``[t_k, t_k+1]`` [J].
    plant_name : str
        The plant's name (``"pump-cylinder"``, ``"valve-cylinder"``, ...).
    params : object
        The plant's parameters (for :mod:`vdesign.energy`).
    """

    status: str
    message: str
    name: str
    time: np.ndarray
    reference: ReferenceSamples
    state_names: tuple[str, ...]
    states: np.ndarray
    offset_command: np.ndarray
    outputs: dict[str, np.ndarray]
    energy: dict[str, np.ndarray]
    amplitude: float
    limit: float
    metrics_start: float = 0.0
    wall_time: float = 0.0
    final_state: np.ndarray = field(default_factory=lambda: np.zeros(0))
    plant_name: str = ""
    params: Any = None

    @property
    def ok(self) -> bool:
        """True when the run completed."""
        return self.status == "ok"

    @property
    def position(self) -> np.ndarray:
        """Piston position [m]."""
        return self.outputs["position"]

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``x - x_d`` [m] (thesis sign, eq 4-7)."""
        return self.outputs["position"] - self.reference.position

    def cumulative_energy(self, name: str) -> np.ndarray:
        """Energy of ``name`` from 0 to each sample time [J] (0 at the first sample)."""
        q = self.energy[name]
        return np.concatenate([[0.0], np.cumsum(q)[:-1]]) if q.size else q

    def summary(self) -> TrackingSummary:
        """RMS and peak tracking error, also as a percentage of the reference amplitude; energy and efficiency.

        Energy in, work out (positive mechanical work and the thesis's eq 5-3), efficiency (eq 5-4) and the
        balance residual come from :func:`vdesign.energy.energy_balance` from ``metrics_start`` on, NaN for plants
        without an energy model.
        """
        mask = self.time >= self.metrics_start
        err = self.error[mask]
        err = err[np.isfinite(err)]
        rms = float(np.sqrt(np.mean(err**2))) if err.size else float("nan")
        peak = float(np.max(np.abs(err))) if err.size else float("nan")
        cmd = self.offset_command[np.isfinite(self.offset_command)]
        sat = float(np.mean(np.abs(cmd) >= self.limit * (1 - 1e-9)) * 100.0) if cmd.size else 0.0
        from vdesign.energy import summary_numbers

        # samples (in the metrics window) with a chamber within 0.1 bar of the vapour pressure: the fluid column
        # has broken and the cylinder does not follow the pump
        vapour = getattr(self.params, "vapour_pressure", None)
        cavitation = 0.0
        if vapour is not None and "pressure_a" in self.outputs and mask.any():
            pa, pb = self.outputs["pressure_a"][mask], self.outputs["pressure_b"][mask]
            cavitation = float(np.mean((pa < vapour + 1e4) | (pb < vapour + 1e4)) * 100.0)
        # a state-space plant's output is in its own units (no metres to turn into millimetres)
        scale = 1.0 if self.plant_name == "statespace" else 1e3
        return TrackingSummary(
            **summary_numbers(self, self.metrics_start),
            status=self.status,
            rms_error_mm=rms * scale,
            max_error_mm=peak * scale,
            rms_error_pct=rms / self.amplitude * 100.0 if self.amplitude > 0 else float("nan"),
            max_offset_mm=float(np.max(np.abs(self.outputs["offset"]))) * scale if self.time.size else 0.0,
            saturated_pct=sat,
            samples=int(self.time.size),
            wall_time_s=self.wall_time,
            cavitation_pct=cavitation,
            output_suffix=_unit_suffix(getattr(self.params, "output_unit", "")) if scale == 1.0 else "_mm",
            input_suffix=_unit_suffix(getattr(self.params, "input_unit", "")) if scale == 1.0 else "_mm",
        )

    def to_frame(self) -> Any:
        """A pandas DataFrame in engineering units (one row per sample; pressures absolute).

        An identified state-space plant has no cylinder: its columns are the model's own outputs and input in the
        units ``[plant] output_unit`` and ``input_unit`` name (``reference_L_min``, ``output_L_min``, ...).
        """
        import pandas as pd

        out = self.outputs
        if self.plant_name == "statespace":
            y_unit = _unit_suffix(getattr(self.params, "output_unit", ""))
            u_unit = _unit_suffix(getattr(self.params, "input_unit", ""))
            names = getattr(self.params, "output_names", ())
            cols: dict[str, Any] = {
                "time_s": self.time,
                f"reference{y_unit}": self.reference.position,
                f"output{y_unit}": out["position"],
                f"error{y_unit}": self.error,
                f"command{u_unit}": self.offset_command,
                f"input{u_unit}": out["offset"],
            }
            for i in range(sum(1 for k in out if k[1:].isdigit() and k.startswith("y"))):
                cols[f"y{i}_{names[i]}" if i < len(names) else f"y{i}"] = out[f"y{i}"]
            return pd.DataFrame(cols)
        cols = {
            "time_s": self.time,
            "reference_mm": self.reference.position * 1e3,
            "position_mm": out["position"] * 1e3,
            "error_mm": self.error * 1e3,
            "velocity_mm_s": out["velocity"] * 1e3,
            "offset_mm": out["offset"] * 1e3,
            "offset_command_mm": self.offset_command * 1e3,
            "pressure_a_bar": out["pressure_a"] * 1e-5,
            "pressure_b_bar": out["pressure_b"] * 1e-5,
            "flow_L_min": out["pump_flow"] * 6e4,
        }
        if "kinetic_energy" in out:
            cols["kinetic_energy_J"] = out["kinetic_energy"]
        shaft = out.get("shaft_power", out.get("supply_shaft_power"))
        if shaft is not None:  # pump shaft w tau (thesis eq 5-1), or the valve supply pump's shaft
            cols["shaft_power_W"] = shaft
        for name in self.energy:
            cols[f"energy_{name}_J"] = self.cumulative_energy(name)
        return pd.DataFrame(cols)


def _unit_suffix(unit: str) -> str:
    """A column suffix for a unit as a study writes it: ``"L/min"`` -> ``"_L_min"``, ``""`` -> ``"_model"``.

    >>> _unit_suffix("L/min"), _unit_suffix("V"), _unit_suffix("")
    ('_L_min', '_V', '_model')
    """
    text = unit.strip().replace("/", "_").replace("^", "").replace("*", "_").replace(" ", "_")
    return f"_{text}" if text else "_model"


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
    """Largest |eigenvalue| of the scaled Jacobian at the initial state and at mid-travel command [1/s]."""
    import casadi as ca

    z = ca.SX.sym("z", len(x0))
    u = ca.SX.sym("u")
    ode = plant.f(0.0, z * ca.DM(scale), u, params) / ca.DM(scale)
    jac = ca.Function("plant_jacobian", [z, u], [ca.jacobian(ode, z)])
    limit = plant.input_limit(params)
    u_mid = 0.5 * limit if math.isfinite(limit) else 0.0
    worst = 0.0
    for uu in (0.0, u_mid):
        eig = np.linalg.eigvals(np.array(jac(x0 / scale, uu)))
        worst = max(worst, float(np.max(np.abs(eig))))
    return worst


class _Loop:
    """The compiled closed loop of one setup."""

    def __init__(self, setup: SimulationSetup, n_samples: int) -> None:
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

        # plant over one interval, scaled states z = x / scale, quadratures of the power terms
        z = ca.SX.sym("z", n)
        u = ca.SX.sym("u")
        tk = ca.SX.sym("tk")
        tau = ca.SX.sym("tau")
        sdm = ca.DM(scale)
        xs = z * sdm
        powers = plant.power_terms(xs, u, p)
        self.power_names = tuple(powers)
        quad = ca.vertcat(*powers.values()) if powers else ca.SX.zeros(0, 1)
        ode = plant.f(tk + tau, xs, u, p) / sdm
        update = getattr(plant, "update", None)  # a discrete plant (vdesign.plants.statespace.DiscretePlant)
        if update is not None:
            period = float(plant.sample_time(p))  # type: ignore[attr-defined]
            if abs(period * setup.control_rate - 1.0) > 1e-9:
                raise ValueError(f"control rate {setup.control_rate:g} Hz does not match the sample time {period:g} s")

            def advance(zk: Any, uk: Any, t: Any) -> tuple[Any, Any]:
                return update(zk * sdm, uk, p) / sdm, ca.MX.zeros(0, 1)  # exactly one sample

            # MX admits controllers evaluated by a callback (vdesign.control.lqg_adapter)
            sym: type[ca.MX] | type[ca.SX] = ca.MX
            self.substeps = 0
        elif setup.integrator in ("cvodes", "idas"):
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
            rhs = ca.Function("rhs", [z, u, tau], [ode, quad])
            stiff = _stiffness(plant, p, self.x0, scale)
            n_sub = max(setup.substeps, int(math.ceil(dt * stiff / 1.0)))
            self.substeps = n_sub

            def advance(zk: Any, uk: Any, t: Any) -> tuple[Any, Any]:
                def fun(xx: Any, uu: Any, tt: Any) -> tuple[Any, Any]:
                    a, b = rhs(xx, uu, tt)
                    return a, b

                return _rk4(fun, zk, uk, t, dt / n_sub, n_sub)

            sym = ca.SX
        else:
            raise ValueError(f"unknown integrator {setup.integrator!r} (cvodes, idas, rk)")

        # one control period of the closed loop
        ns_loop = n + nc + d + 1
        s = sym.sym("s", ns_loop)
        inp = sym.sym("inp", 5)  # reference (4) and t_k
        zk = s[0:n]
        xc = s[n : n + nc]
        buf = s[n + nc : n + nc + d]
        u_held = s[n + nc + d]
        xk = zk * ca.DM(scale)
        t_k = inp[4]
        meas = plant.outputs(xk, u_held, p)
        ref = Reference(inp[0], inp[1], inp[2], inp[3])
        xc_in = xc if nc > 0 else np.zeros(0)
        u_cmd, xc_next = ctl.law(xc_in, t_k, meas, ref)
        u_plant = buf[0] if d > 0 else u_cmd
        buf_next = [buf[i] for i in range(1, d)] + [u_cmd] if d > 0 else []
        z_next, q = advance(zk, u_plant, t_k)
        out = plant.outputs(xk, u_plant, p)
        self.output_names = tuple(out)
        parts = [z_next]
        if nc > 0:
            parts.append(ca.reshape(xc_next, nc, 1) if not isinstance(xc_next, np.ndarray) else ca.DM(xc_next))
        parts += buf_next + [u_plant]
        s_next = ca.vertcat(*parts)
        record = ca.vertcat(xk, u_cmd, *[out[k] for k in self.output_names], q)
        self.n_record = record.shape[0]
        # s, inp and the outputs are all SX or all MX (sym), but the stubs' Function overloads take one kind and
        # cannot follow that correlation through the MX | SX union
        self.step = ca.Function("loop", [s, inp], [s_next, record])  # type: ignore[list-item]
        self.chunk = n_samples
        self.batch = self.step.mapaccum("loop_chunk", n_samples)
        xc0 = ctl.initial_state() if nc > 0 else np.zeros(0)
        self.s0 = np.concatenate([self.x0 / scale, xc0, np.zeros(d), [0.0]])

    def unpack(self, rec: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
        n = self.layout[0]
        states = rec[:n].T
        cmd = rec[n]
        k = n + 1
        outs = {name: rec[k + i] for i, name in enumerate(self.output_names)}
        k += len(self.output_names)
        energy = {name: rec[k + i] for i, name in enumerate(self.power_names)}
        return states, cmd, outs, energy


def simulate(setup: SimulationSetup) -> SimulationResult:
    """Run the closed loop of ``setup`` over the trajectory's duration.

    Parameters
    ----------
    setup : SimulationSetup
        Plant, parameters, controller, trajectory and settings.

    Returns
    -------
    SimulationResult
        Per-sample arrays; ``status`` says whether the run completed.
    """
    wall0 = _time.perf_counter()
    rate = setup.control_rate
    if not rate > 0.0:
        raise ValueError(f"control rate must be positive, got {rate!r}")
    if abs(setup.controller.dt * rate - 1.0) > 1e-9:
        raise ValueError(f"controller dt {setup.controller.dt:g} s does not match the control rate {rate:g} Hz")
    n_samples = max(1, int(round(setup.trajectory.duration * rate)))
    t = np.arange(n_samples) / rate
    ref = sample(setup.trajectory, t)
    loop = _Loop(setup, min(n_samples, CHUNK))
    inputs = np.vstack([ref.position, ref.velocity, ref.acceleration, ref.jerk, t])
    rec, s_last, status, message = _run_chunks(loop, inputs, t, physical_bounds(loop.names, setup.params))
    if status == "ok":
        message = f"completed {n_samples} samples{loop.delay_note}"
    if rec.shape[1] < n_samples:  # stopped part way: pad with NaN
        pad = np.full((rec.shape[0], n_samples - rec.shape[1]), np.nan)
        rec = np.hstack([rec, pad])
    states, cmd, outs, energy = loop.unpack(rec)
    final = s_last[: loop.layout[0]] * loop.scale
    return SimulationResult(
        status=status,
        message=message,
        name=setup.name,
        time=t,
        reference=ref,
        state_names=loop.names,
        states=states,
        offset_command=cmd,
        outputs=outs,
        energy=energy,
        amplitude=setup.trajectory.nominal_amplitude or float(np.ptp(ref.position) / 2.0),
        limit=setup.plant.input_limit(setup.params),
        metrics_start=setup.metrics_start,
        wall_time=_time.perf_counter() - wall0,
        final_state=np.asarray(final, dtype=float).reshape(-1),
        plant_name=setup.plant.name,
        params=setup.params,
    )


#: Largest pressure any state may reach before a run counts as diverged [Pa] (10 kbar: an order of magnitude
#: above the burst rating of ordinary hydraulic hose and tube, and 1000x the prototype's 10 bar).
PRESSURE_BOUND = 1.0e9


def physical_bounds(names: tuple[str, ...], params: Any) -> np.ndarray:
    """``(lo, hi)`` per plant state beyond which a run is non-physical (``inf`` where no bound is known).

    Pressures (states named ``pressure*``): ``-PRESSURE_BOUND/100 <= p <= PRESSURE_BOUND`` (absolute; a liquid
    cavitates long before a 10 MPa tension). Position, when ``params`` has a ``cylinder`` with end stops:
    ``|x| <= stroke/2 + PRESSURE_BOUND max(a_a, a_b) / k_stop``, the stop penetration at which the contact
    spring would push back harder than ``PRESSURE_BOUND`` on the piston (28 mm for the thesis cylinder).

    >>> from vdesign.plants.pump_cylinder import thesis_params
    >>> b = physical_bounds(("position", "velocity", "pressure_a", "pressure_b"), thesis_params())
    >>> round(float(b[0, 1]) * 1e3, 1), float(b[2, 1])  # mm, Pa
    (79.1, 1000000000.0)
    """
    bounds = np.tile([-np.inf, np.inf], (len(names), 1))
    cyl = getattr(params, "cylinder", None)
    for j, name in enumerate(names):
        if name.startswith("pressure"):
            bounds[j] = (-PRESSURE_BOUND / 100.0, PRESSURE_BOUND)
        elif name == "position" and cyl is not None and getattr(cyl, "stop_stiffness", 0.0) > 0.0:
            reach = cyl.stroke / 2.0 + PRESSURE_BOUND * max(cyl.area_a, cyl.area_b) / cyl.stop_stiffness
            bounds[j] = (-reach, reach)
    return bounds


def _run_chunks(
    loop: _Loop, inputs: np.ndarray, t: np.ndarray, bounds: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, str, str]:
    """All samples, ``CHUNK`` per compiled call; stops at the first non-finite or non-physical state (outside
    ``bounds``, see :func:`physical_bounds`) or integrator failure."""
    n_samples = inputs.shape[1]
    n = loop.layout[0]
    s = np.asarray(loop.s0, dtype=float)
    pieces: list[np.ndarray] = []
    k0 = 0
    while k0 < n_samples:
        k1 = min(k0 + CHUNK, n_samples)
        fun = loop.batch if k1 - k0 == loop.chunk else loop.step.mapaccum("loop_tail", k1 - k0)
        try:
            s_all, rec = fun(s, inputs[:, k0:k1])
        except RuntimeError:
            return _stepwise(loop, inputs, t, k0, s, pieces)
        rec = np.array(rec).reshape(loop.n_record, k1 - k0)
        bad = ~np.isfinite(rec[:n])
        if bad.any():
            k = int(np.argmax(bad.any(axis=0)))
            j = int(np.argmax(bad[:, k]))
            pieces.append(rec[:, :k])
            msg = f"state {loop.names[j]!r} became non-finite at t = {t[k0 + k]:.4f} s"
            return np.hstack(pieces), s, "diverged", msg
        if bounds is not None:
            out = (rec[:n] < bounds[:, :1]) | (rec[:n] > bounds[:, 1:])
            if out.any():
                k = int(np.argmax(out.any(axis=0)))
                j = int(np.argmax(out[:, k]))
                pieces.append(rec[:, :k])
                lo, hi = bounds[j]
                msg = (
                    f"state {loop.names[j]!r} = {rec[j, k]:.4g} left its physical range [{lo:.4g}, {hi:.4g}] (SI) "
                    f"at t = {t[k0 + k]:.4f} s: the loop is unstable"
                )
                return np.hstack(pieces), s, "diverged", msg
        pieces.append(rec)
        s = np.array(s_all)[:, -1]
        k0 = k1
    return np.hstack(pieces), s, "ok", ""


def _stepwise(
    loop: _Loop, inputs: np.ndarray, t: np.ndarray, k0: int, s: np.ndarray, pieces: list[np.ndarray]
) -> tuple[np.ndarray, np.ndarray, str, str]:
    """Re-run one failed chunk sample by sample to find where and in which state the integrator failed."""
    n = loop.layout[0]
    records: list[np.ndarray] = []
    for k in range(k0, inputs.shape[1]):
        try:
            s_next, r = loop.step(s, inputs[:, k])
        except RuntimeError as exc:
            z = np.asarray(s[:n], dtype=float)
            j = int(np.argmax(np.where(np.isfinite(z), np.abs(z), np.inf)))
            text = str(exc).strip().splitlines()
            msg = f"integrator failed at t = {t[k]:.4f} s (largest scaled state {loop.names[j]!r} = {z[j]:.3g})" + (
                f": {text[-1][:160]}" if text else ""
            )
            done = np.array(records).T if records else np.zeros((loop.n_record, 0))
            return np.hstack([*pieces, done]), s, "failed", msg
        r = np.array(r).reshape(-1)
        if not np.all(np.isfinite(r[:n])):
            j = int(np.argmax(~np.isfinite(r[:n])))
            done = np.array(records).T if records else np.zeros((loop.n_record, 0))
            return (
                np.hstack([*pieces, done]),
                s,
                "diverged",
                f"state {loop.names[j]!r} became non-finite at t = {t[k]:.4f} s",
            )
        records.append(r)
        s = np.array(s_next).reshape(-1)
    return np.hstack([*pieces, np.array(records).T]), s, "ok", ""


def run_study(study: Any) -> SimulationResult:
    """Simulate a validated :class:`vdesign.study.Study` (the CLI's ``vdesign simulate``).

    Raises
    ------
    vdesign.study.StudyError
        When the study cannot be simulated (one line naming the key).
    """
    from vdesign.assemble import setup_from_study

    return simulate(setup_from_study(study))


def plot_tracking(result: SimulationResult, path: Any) -> None:
    """Save a three-panel tracking plot (output and reference, error, actuator command and actual) to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frame = result.to_frame()
    if result.plant_name == "statespace":
        y_unit = getattr(result.params, "output_unit", "") or "model units"
        u_unit = getattr(result.params, "input_unit", "") or "model units"
        ys, us = (
            _unit_suffix(getattr(result.params, "output_unit", "")),
            _unit_suffix(getattr(result.params, "input_unit", "")),
        )
        columns = (f"reference{ys}", f"output{ys}", f"error{ys}", f"command{us}", f"input{us}")
        labels = (f"output [{y_unit}]", f"error [{y_unit}]", f"input [{u_unit}]", "output", "input")
        unit = y_unit
    else:
        columns = ("reference_mm", "position_mm", "error_mm", "offset_command_mm", "offset_mm")
        labels = ("position [mm]", "error [mm]", "stator offset [mm]", "position", "offset")
        unit = "mm"
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    axes[0].plot(frame.time_s, frame[columns[0]], "k--", label="reference")
    axes[0].plot(frame.time_s, frame[columns[1]], label=labels[3])
    axes[0].set_ylabel(labels[0])
    axes[0].legend(loc="upper right")
    axes[1].plot(frame.time_s, frame[columns[2]])
    axes[1].set_ylabel(labels[1])
    axes[2].plot(frame.time_s, frame[columns[3]], label="command")
    axes[2].plot(frame.time_s, frame[columns[4]], label=labels[4])
    axes[2].set_ylabel(labels[2])
    axes[2].set_xlabel("time [s]")
    axes[2].legend(loc="upper right")
    rms = result.summary().rms_error_mm
    fig.suptitle(f"{result.name}: {result.status}, rms error {rms:.3g} {unit}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
