"""Closed-loop simulation: a discrete controller with zero-order hold, the plant integrated between samples.

The whole loop is one CasADi function, built (or found in the process's memo and the machine's compile cache)
by :func:`vdesign.closedloop.build_loop`. :func:`simulate` runs it over the
trajectory in chunks, stops a run that diverges and gathers the records into a :class:`SimulationResult`.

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

import time as _time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vdesign import glossary
from vdesign.closedloop import build_loop
from vdesign.control.base import Controller, OpenLoop
from vdesign.display import Displayed
from vdesign.errors import VdesignWarning
from vdesign.plants import Plant
from vdesign.trajectory import ReferenceSamples, Trajectory, as_given, sample

__all__ = [
    "SimulationSetup",
    "SimulationResult",
    "TrackingSummary",
    "simulate",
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
            suffix, scale = glossary.column_suffix(getattr(self.params, "output_unit", "")), 1.0
        else:
            suffix = "_mm_s" if self.quantity == "velocity" else "_mm"
            scale = glossary.factor(suffix)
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
        sat = float(glossary.to_unit(np.mean(np.abs(cmd) >= self.limit * (1 - 1e-9)), "_pct")) if cmd.size else 0.0
        # samples with a chamber within 0.1 bar of the vapour pressure (the fluid column has broken and the
        # cylinder does not follow the pump), in the metrics window and over the whole run (vdesign.cavitation)
        from vdesign.cavitation import diagnose
        from vdesign.energy import summary_numbers

        cav = diagnose(self)
        # a state-space plant's output is in its own units (no metres to turn into millimetres)
        scale = 1.0 if self.plant_name == "statespace" else glossary.factor("_mm")
        peak_scale = glossary.factor("_deg") if self.control == "swash_angle" else scale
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
            rms_error_pct=glossary.to_unit(rms / self.amplitude, "_pct") if self.amplitude > 0 else float("nan"),
            max_offset_mm=float(np.max(np.abs(self.outputs["offset"]))) * peak_scale if self.time.size else 0.0,
            saturated_pct=sat,
            samples=int(self.time.size),
            wall_time_s=self.wall_time,
            cavitation_pct=cav.window_pct,
            cavitation_run_pct=cav.run_pct,
            output_suffix=glossary.column_suffix(getattr(self.params, "output_unit", "")) if scale == 1.0 else "_mm",
            input_suffix=glossary.column_suffix(getattr(self.params, "input_unit", "")) if scale == 1.0 else "_mm",
            extra=extra,
            control=self.control,
        )

    def _control_columns(self) -> dict[str, np.ndarray]:
        """The displacement input, actual and commanded: ``offset_mm`` or a piston pump's ``swash_angle_deg``."""
        if self.control == "swash_angle":
            return glossary.to_columns(
                {"swash_angle_deg": self.outputs["offset"], "swash_angle_command_deg": self.offset_command}
            )
        return glossary.to_columns({"offset_mm": self.outputs["offset"], "offset_command_mm": self.offset_command})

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
            y_unit = glossary.column_suffix(getattr(self.params, "output_unit", ""))
            u_unit = glossary.column_suffix(getattr(self.params, "input_unit", ""))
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
        si = {  # SI values, in the unit of each column name below (vdesign.glossary.to_columns)
            "time_s": self.time,
            "reference_mm": self.reference.position,
            "position_mm": out["position"],
            "error_mm": self.error,
            "velocity_mm_s": out["velocity"],
        }
        cols = glossary.to_columns(si) | self._control_columns()
        si = {"pressure_a_bar": out["pressure_a"], "pressure_b_bar": out["pressure_b"], "flow_L_min": out["pump_flow"]}
        if "valve_flow_a" in out:  # a charged circuit (vdesign.hydraulics.circuit): check-valve flows, supply
            si["valve_flow_a_L_min"] = out["valve_flow_a"]
            si["valve_flow_b_L_min"] = out["valve_flow_b"]
            si["supply_pressure_bar"] = out["supply_pressure"]
        if self.quantity == "velocity":
            si["velocity_reference_mm_s"] = self.reference.velocity
            si["velocity_error_mm_s"] = out["velocity"] - self.reference.velocity
        cols |= glossary.to_columns(si)
        for column, index, scale in self.controller_columns:  # measured velocity, swash angle, missed steps
            cols[column] = self.controller_states[:, index] * scale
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
    loop = build_loop(setup, n_samples)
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


def plot_tracking(result: SimulationResult, path: Any) -> None:
    """Save a three-panel tracking plot (output and reference, error, actuator command and actual) to ``path``."""
    from matplotlib.figure import Figure  # not pyplot: no backend machinery (0.1 s), no global figure state

    frame = result.columns()
    if result.plant_name == "statespace":
        y_unit = getattr(result.params, "output_unit", "") or "model units"
        u_unit = getattr(result.params, "input_unit", "") or "model units"
        ys, us = (
            glossary.column_suffix(getattr(result.params, "output_unit", "")),
            glossary.column_suffix(getattr(result.params, "input_unit", "")),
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
