"""Closed-loop simulation: a discrete controller with zero-order hold, the plant integrated between samples.

The whole loop is compiled once per run: one CasADi function maps the loop state (scaled plant states,
controller states, input delay line) and one reference sample to the next loop state and a record (plant
states and outputs at the sample, the command, and the energy quadratures over the interval). The plant is
integrated over each control period by a CasADi integrator built once (``"cvodes"``, default; ``"idas"``)
or by a fixed-step RK4 with enough sub-steps for the plant's fastest mode (``"rk"``). ``mapaccum`` runs all
samples in one call from Python (no per-sample Python overhead); the controller is the same law that
:meth:`vdesign.control.base.Controller.step` evaluates on numbers.

With the RK integrator (no input delay, no discrete plant) the loop's numbers are inputs, not constants:
:func:`vdesign.codegen.parametrise` turns every float of the plant parameters, the controller, the state
scale and the sample time into a symbol, so one function serves every study of the same *structure* (plant
and controller types, flags, zeros, sub-step count). That function is built once per process, checked once
against the loop with the numbers built in, and compiled to C once per machine (:func:`vdesign.codegen.compiled`,
cached under ``$VDESIGN_CACHE``): :data:`COMPILED_CHUNK` samples per call, 5-10x faster than CasADi's
interpreter. A structure is compiled on a cache miss once it has run :data:`COMPILE_SAMPLES` samples in the
process (``VDESIGN_COMPILE=always`` or ``never`` overrides); without a C compiler it runs interpreted after one
:class:`vdesign.codegen.CompileWarning`. Compiled and interpreted runs give the same bytes. Against the former
loop (numbers as constants, which CasADi folds: ``(2 x) 3 -> 6 x``) results differ by rounding only (smc_1hz:
34 of 120 000 ``trajectory.csv`` cells in the 9th significant digit, and the near-zero end-stop spring energy).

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
>>> duty = {"amplitude": "20 mm", "frequency": "1 Hz", "duration": "0.05 s"}
>>> study = parse_study(rig | {"trajectory": duty}, name="doc")
>>> result = simulate(setup_from_study(study))
>>> result.status, len(result.time)
('ok', 50)
"""

from __future__ import annotations

import math
import os
import time as _time
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vdesign.control.base import Controller, OpenLoop, Reference
from vdesign.display import Displayed
from vdesign.errors import VdesignError, VdesignWarning
from vdesign.plants import Plant
from vdesign.trajectory import ReferenceSamples, Trajectory, as_given, sample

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
    position_noise : float
        Rms of the white noise on the measured position (the potentiometer) [m]; 0 for an ideal sensor.
    noise_seed : int
        Seed of that noise (``numpy.random.default_rng``).
    control : {"offset", "swash_angle"}
        What the plant's displacement input is: a vane pump's stator offset [m] (``offset_mm`` columns) or a
        piston pump's swash angle [rad] (``swash_angle_deg`` columns).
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
    position_noise: float = 0.0
    noise_seed: int = 0
    control: str = "offset"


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
    cavitation_run_pct: float = 0.0
    energy_in_J: float = float("nan")
    work_out_J: float = float("nan")
    useful_work_J: float = float("nan")
    thesis_work_J: float = float("nan")
    efficiency_pct: float = float("nan")
    thesis_efficiency_pct: float = float("nan")
    balance_residual_pct: float = float("nan")
    output_suffix: str = "_mm"  # column unit of the errors: "_mm", or a state-space model's output unit
    input_suffix: str = "_mm"  # column unit of the actuator: stator offset, or the model's input unit
    # velocity metrics of a velocity loop and the stepper's missed steps (vdesign.control.velocity, .stepped)
    extra: dict[str, float] = field(default_factory=dict)
    control: str = "offset"  # "swash_angle": max_offset_mm holds the largest swash angle in degrees

    def to_row(self) -> dict[str, Any]:
        """The summary as ``{column: value}`` (error and offset columns in the run's units)."""
        skip = ("output_suffix", "input_suffix", "extra", "control")
        row = {k: v for k, v in self.__dict__.items() if k not in skip}
        row |= self.extra
        peak = "peak_swash_angle_deg" if self.control == "swash_angle" else "peak_offset_mm"
        renames = {
            "rms_error_mm": f"rms_error{self.output_suffix}",
            "max_error_mm": f"max_error{self.output_suffix}",
            "max_offset_mm": f"max_input{self.input_suffix}" if self.input_suffix != "_mm" else peak,
        }
        return {renames.get(k, k): v for k, v in row.items()}

    def to_frame(self) -> Any:
        """A one-row pandas DataFrame of :meth:`to_row`."""
        import pandas as pd

        return pd.DataFrame([self.to_row()])


@dataclass(frozen=True, repr=False)
class SimulationResult(Displayed):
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
    reference_given : numpy.ndarray
        The reference as the study gives it, in the loop's quantity (a csv recording before its filter,
        :func:`vdesign.trajectory.as_given`): what :meth:`steps` finds the steps in. Empty for an open-loop run.
    warnings : tuple of VdesignWarning
        The run's diagnostics (:mod:`vdesign.diagnostics`), as the CLI prints them after ``warning:``.
    defaults_used : tuple of str
        The stated-rule defaults the run took (``key = value unit (rule)``).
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
    controller_states: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    controller_columns: tuple[tuple[str, int, float], ...] = ()
    quantity: str = "position"
    control: str = "offset"
    reference_given: np.ndarray = field(default_factory=lambda: np.zeros(0))

    warnings: tuple[VdesignWarning, ...] = ()
    defaults_used: tuple[str, ...] = ()

    def _display_items(self) -> dict[str, Any]:
        return {
            "plant": self.plant_name or self.name,
            "status": self.status,
            "samples": len(self.time),
            "duration_s": float(self.time[-1]) if len(self.time) else 0.0,
        }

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

    def steps(self) -> list[Any]:
        """Per-step numbers of the controlled quantity (position, or velocity for a velocity loop) for each step
        of the reference as given (:func:`vdesign.steps.step_metrics`); empty without steps or for open loop."""
        from vdesign.steps import step_metrics

        if self.reference_given.size != self.time.size or not self.time.size:
            return []
        response = self.outputs["velocity" if self.quantity == "velocity" else "position"]
        return step_metrics(self.time, response, self.reference_given)

    def steps_table(self) -> dict[str, list[Any]]:
        """``steps.csv``: a row per step of :meth:`steps`, levels and errors in the loop's units (``_mm``,
        ``_mm_s``, a state-space model's output unit); ``{}`` when the reference has no step."""
        if self.plant_name == "statespace":
            suffix, scale = _unit_suffix(getattr(self.params, "output_unit", "")), 1.0
        else:
            suffix, scale = ("_mm_s" if self.quantity == "velocity" else "_mm"), 1e3
        rows = [{"step": k + 1} | m.to_row(suffix, scale) for k, m in enumerate(self.steps())]
        return {key: [row[key] for row in rows] for key in rows[0]} if rows else {}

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
        # samples with a chamber within 0.1 bar of the vapour pressure (the fluid column has broken and the
        # cylinder does not follow the pump), in the metrics window and over the whole run (vdesign.cavitation)
        from vdesign.cavitation import diagnose
        from vdesign.energy import summary_numbers

        cav = diagnose(self)
        # a state-space plant's output is in its own units (no metres to turn into millimetres)
        scale = 1.0 if self.plant_name == "statespace" else 1e3
        peak_scale = 180.0 / np.pi if self.control == "swash_angle" else scale
        extra: dict[str, float] = {}
        steps = self.steps()
        if self.quantity == "velocity":
            from vdesign.control.velocity import velocity_metrics

            extra |= velocity_metrics(
                self.time, self.outputs["velocity"], self.reference.velocity, self.metrics_start, steps
            ).to_row()
        elif steps:  # the worst step's numbers (each step's in steps.csv, vdesign.steps)
            from vdesign.steps import worst_step

            extra |= worst_step(steps)
        for column, index, factor in self.controller_columns:
            if column == "missed_steps":  # an open-loop stepper's lost steps over the run (vdesign.pumps.stepper)
                done = self.controller_states[:, index] if self.controller_states.size else np.zeros(1)
                finite = done[np.isfinite(done)]
                extra["missed_steps"] = float(finite[-1] * factor) if finite.size else float("nan")
        return TrackingSummary(
            **summary_numbers(self, self.metrics_start),
            status=self.status,
            rms_error_mm=rms * scale,
            max_error_mm=peak * scale,
            rms_error_pct=rms / self.amplitude * 100.0 if self.amplitude > 0 else float("nan"),
            max_offset_mm=float(np.max(np.abs(self.outputs["offset"]))) * peak_scale if self.time.size else 0.0,
            saturated_pct=sat,
            samples=int(self.time.size),
            wall_time_s=self.wall_time,
            cavitation_pct=cav.window_pct,
            cavitation_run_pct=cav.run_pct,
            output_suffix=_unit_suffix(getattr(self.params, "output_unit", "")) if scale == 1.0 else "_mm",
            input_suffix=_unit_suffix(getattr(self.params, "input_unit", "")) if scale == 1.0 else "_mm",
            extra=extra,
            control=self.control,
        )

    def _control_columns(self) -> dict[str, np.ndarray]:
        """The displacement input, actual and commanded: ``offset_mm`` or a piston pump's ``swash_angle_deg``."""
        if self.control == "swash_angle":
            return {
                "swash_angle_deg": np.degrees(self.outputs["offset"]),
                "swash_angle_command_deg": np.degrees(self.offset_command),
            }
        return {"offset_mm": self.outputs["offset"] * 1e3, "offset_command_mm": self.offset_command * 1e3}

    def to_frame(self) -> Any:
        """A pandas DataFrame of :meth:`columns`."""
        import pandas as pd

        return pd.DataFrame(self.columns())

    def columns(self) -> dict[str, np.ndarray]:
        """The per-sample table in engineering units, ``{column: array}`` (pressures absolute).

        An identified state-space plant has no cylinder: its columns are the model's own outputs and input in the
        units ``[plant] output_unit`` and ``input_unit`` name (``reference_L_min``, ``output_L_min``, ...).
        """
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
            return cols
        cols = {
            "time_s": self.time,
            "reference_mm": self.reference.position * 1e3,
            "position_mm": out["position"] * 1e3,
            "error_mm": self.error * 1e3,
            "velocity_mm_s": out["velocity"] * 1e3,
            **self._control_columns(),
            "pressure_a_bar": out["pressure_a"] * 1e-5,
            "pressure_b_bar": out["pressure_b"] * 1e-5,
            "flow_L_min": out["pump_flow"] * 6e4,
        }
        if "valve_flow_a" in out:  # a charged circuit (vdesign.hydraulics.circuit): check-valve flows, supply
            cols["valve_flow_a_L_min"] = out["valve_flow_a"] * 6e4
            cols["valve_flow_b_L_min"] = out["valve_flow_b"] * 6e4
            cols["supply_pressure_bar"] = out["supply_pressure"] * 1e-5
        if self.quantity == "velocity":
            cols["velocity_reference_mm_s"] = self.reference.velocity * 1e3
            cols["velocity_error_mm_s"] = (out["velocity"] - self.reference.velocity) * 1e3
        for column, index, factor in self.controller_columns:  # measured velocity, swash angle, missed steps
            cols[column] = self.controller_states[:, index] * factor
        if "load_force" in out:
            cols["load_force_N"] = out["load_force"]
        if "kinetic_energy" in out:
            cols["kinetic_energy_J"] = out["kinetic_energy"]
        shaft = out.get("shaft_power", out.get("supply_shaft_power"))
        if shaft is not None:  # pump shaft w tau (thesis eq 5-1), or the valve supply pump's shaft
            cols["shaft_power_W"] = shaft
        for name in self.energy:
            cols[f"energy_{name}_J"] = self.cumulative_energy(name)
        return cols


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
            eig = np.linalg.eigvals(np.array(jac(xp / scale, uu)))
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


def rk_substeps(setup: SimulationSetup, stiffness: float) -> int:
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

    def __init__(self, setup: SimulationSetup, structure: _Structure, values: np.ndarray, n_samples: int) -> None:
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


def _parametric_loop(setup: SimulationSetup, n_samples: int) -> _ParamLoop | None:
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
    setup: SimulationSetup,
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
    loop = _parametric_loop(setup, n_samples) or _Loop(setup, n_samples)
    noise = np.zeros_like(t)
    if setup.position_noise > 0.0:
        noise = np.random.default_rng(setup.noise_seed).normal(0.0, setup.position_noise, t.size)
    inputs = np.vstack([ref.position, ref.velocity, ref.acceleration, ref.jerk, t, noise])
    rec, s_last, status, message = _run_chunks(loop, inputs, t, physical_bounds(loop.names, setup.params))
    if status == "ok":
        message = f"completed {n_samples} samples{loop.delay_note}"
    if rec.shape[1] < n_samples:  # stopped part way: pad with NaN
        pad = np.full((rec.shape[0], n_samples - rec.shape[1]), np.nan)
        rec = np.hstack([rec, pad])
    states, cmd, outs, energy = loop.unpack(rec)
    ctl_states = loop.controller_record(rec)
    final = s_last[: loop.layout[0]] * loop.scale
    result = SimulationResult(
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
        controller_states=ctl_states,
        controller_columns=tuple(getattr(setup.controller, "columns", ())),
        quantity=setup.trajectory.quantity,
        control=setup.control,
        reference_given=_reference_given(setup, ref, t),
    )
    if status != "ok":  # a run that cavitated before it stopped says so: the cause is often the charge
        from dataclasses import replace

        from vdesign.cavitation import diagnose

        note = diagnose(result).message()
        if note:
            result = replace(result, message=f"{message}; before that, {note}")
    return result


def _reference_given(setup: SimulationSetup, ref: ReferenceSamples, t: np.ndarray) -> np.ndarray:
    """The reference as the study gives it in the loop's quantity (empty for open loop): a csv recording before
    its filter (:func:`vdesign.trajectory.as_given`), any other signal as sampled."""
    if isinstance(setup.controller, OpenLoop):
        return np.zeros(0)
    if setup.trajectory.kind == "csv":
        return as_given(setup.trajectory, t)
    return ref.velocity if setup.trajectory.quantity == "velocity" else ref.position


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


#: Largest pressure any state may reach before a run counts as diverged [Pa] (10 kbar: an order of magnitude
#: above the burst rating of ordinary hydraulic hose and tube, and 1000x the prototype's 10 bar).
PRESSURE_BOUND = 1.0e9


def physical_bounds(names: tuple[str, ...], params: Any) -> np.ndarray:
    """``(lo, hi)`` per plant state beyond which a run is non-physical (``inf`` where no bound is known).

    Pressures (states named ``pressure*``): ``-PRESSURE_BOUND/100 <= p <= PRESSURE_BOUND`` (absolute; a liquid
    cavitates long before a 10 MPa tension). Position, when ``params`` has a ``cylinder`` with end stops:
    ``|x| <= stroke/2 + PRESSURE_BOUND max(a_a, a_b) / k_stop``, the stop penetration at which the contact
    spring would push back harder than ``PRESSURE_BOUND`` on the piston (28 mm for the thesis cylinder). An
    accumulator's ``gas_volume``: not negative.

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
        elif name == "gas_volume":  # an accumulator's gas: a volume cannot be negative
            bounds[j] = (0.0, np.inf)
        elif name == "position" and cyl is not None and getattr(cyl, "stop_stiffness", 0.0) > 0.0:
            reach = cyl.stroke / 2.0 + PRESSURE_BOUND * max(cyl.area_a, cyl.area_b) / cyl.stop_stiffness
            bounds[j] = (-reach, reach)
    return bounds


def _run_chunks(
    loop: Any, inputs: np.ndarray, t: np.ndarray, bounds: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, str, str]:
    """All samples, ``loop.chunk`` per call; stops at the first non-finite or non-physical state (outside
    ``bounds``, see :func:`physical_bounds`) or integrator failure."""
    n_samples = inputs.shape[1]
    n = loop.layout[0]
    s = np.asarray(loop.s0, dtype=float)
    pieces: list[np.ndarray] = []
    k0 = 0
    while k0 < n_samples:
        k1 = min(k0 + loop.chunk, n_samples)
        try:
            s_end, rec = loop.run_block(s, inputs[:, k0:k1])
        except RuntimeError:
            return _stepwise(loop, inputs, t, k0, s, pieces)
        bad = ~np.isfinite(rec[:n])
        out = np.zeros_like(bad)
        if bounds is not None:
            with np.errstate(invalid="ignore"):
                out = (rec[:n] < bounds[:, :1]) | (rec[:n] > bounds[:, 1:])
        k_bad = int(np.argmax(bad.any(axis=0))) if bad.any() else k1 - k0
        k_out = int(np.argmax(out.any(axis=0))) if out.any() else k1 - k0
        if bad.any() and k_bad < k_out:  # a state left its range first: name that one (the first non-physical)
            k = k_bad
            j = int(np.argmax(bad[:, k]))
            pieces.append(rec[:, :k])
            msg = f"state {loop.names[j]!r} became non-finite at t = {t[k0 + k]:.4f} s"
            if bad[:, k].sum() > 1 and bounds is not None:  # all at once: the step failed inside the period
                before = rec[:n, k - 1] if k > 0 else s[:n] * loop.scale
                near = _nearest_bound(before, bounds, loop.scale)
                if near is not None:
                    msg = (
                        f"every state became non-finite at t = {t[k0 + k]:.4f} s, within one control period; the "
                        f"state nearest its physical range before it: {loop.names[near]!r} = {before[near]:.4g} (SI)"
                    )
            return np.hstack(pieces), s, "diverged", msg
        if bounds is not None:
            if out.any():
                k = int(np.argmax(out.any(axis=0)))
                j = int(np.argmax(out[:, k]))
                pieces.append(rec[:, :k])
                lo, hi = bounds[j]
                msg = (
                    f"state {loop.names[j]!r} = {rec[j, k]:.4g} left its physical range [{lo:.4g}, {hi:.4g}] (SI) "
                    f"at t = {t[k0 + k]:.4f} s, the first non-physical state"
                )
                return np.hstack(pieces), s, "diverged", msg
        pieces.append(rec)
        s = s_end
        k0 = k1
    return np.hstack(pieces), s, "ok", ""


def _nearest_bound(x: np.ndarray, bounds: np.ndarray, scale: np.ndarray) -> int | None:
    """Index of the state closest to a finite bound of :func:`physical_bounds`, in units of its scale."""
    with np.errstate(invalid="ignore"):
        gap = np.minimum(np.abs(x - bounds[:, 0]), np.abs(bounds[:, 1] - x)) / np.abs(scale)
    gap = np.where(np.isfinite(gap), gap, np.inf)
    return int(np.argmin(gap)) if np.isfinite(gap).any() else None


def _stepwise(
    loop: Any, inputs: np.ndarray, t: np.ndarray, k0: int, s: np.ndarray, pieces: list[np.ndarray]
) -> tuple[np.ndarray, np.ndarray, str, str]:
    """Re-run one failed chunk sample by sample to find where and in which state the integrator failed."""
    n = loop.layout[0]
    records: list[np.ndarray] = []
    for k in range(k0, inputs.shape[1]):
        try:
            s_next, r = loop.run_step(s, inputs[:, k])
        except RuntimeError as exc:
            z = np.asarray(s[:n], dtype=float)
            j = int(np.argmax(np.where(np.isfinite(z), np.abs(z), np.inf)))
            text = str(exc).strip().splitlines()
            msg = f"integrator failed at t = {t[k]:.4f} s (largest scaled state {loop.names[j]!r} = {z[j]:.3g})" + (
                f": {text[-1][:160]}" if text else ""
            )
            done = np.array(records).T if records else np.zeros((loop.n_record, 0))
            return np.hstack([*pieces, done]), s, "failed", msg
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
        s = s_next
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
    from matplotlib.figure import Figure  # not pyplot: no backend machinery (0.1 s), no global figure state

    frame = result.columns()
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
        if result.control == "swash_angle":
            columns = (*columns[:3], "swash_angle_command_deg", "swash_angle_deg")
            labels = ("position [mm]", "error [mm]", "swash angle [deg]", "position", "swash angle")
        unit = "mm"
    fig = Figure(figsize=(8, 7))
    axes = fig.subplots(3, 1, sharex=True)
    time = frame["time_s"]
    axes[0].plot(time, frame[columns[0]], "k--", label="reference")
    axes[0].plot(time, frame[columns[1]], label=labels[3])
    axes[0].set_ylabel(labels[0])
    axes[0].legend(loc="upper right")
    axes[1].plot(time, frame[columns[2]])
    axes[1].set_ylabel(labels[1])
    axes[2].plot(time, frame[columns[3]], label="command")
    axes[2].plot(time, frame[columns[4]], label=labels[4])
    axes[2].set_ylabel(labels[2])
    axes[2].set_xlabel("time [s]")
    axes[2].legend(loc="upper right")
    rms = result.summary().rms_error_mm
    fig.suptitle(f"{result.name}: {result.status}, rms error {rms:.3g} {unit}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
