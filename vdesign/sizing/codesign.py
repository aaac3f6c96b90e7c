"""Co-design: the vane pump's geometry and its sliding-mode gains chosen together against the closed-loop duty.

The sequential design (:func:`vdesign.sizing.solve.run_design`) sizes the pump against proxies of the loop (a
flow margin through the stator, a natural-frequency ratio) and the verification simulates the loop afterwards.
Here the loop is inside the problem: IPOPT moves the geometry ``R, r, W, L, x_max`` (the vane count ``N`` and
the bore held at the sequential design's) and the integral SMC's ``lambda, k, phi``
(:class:`vdesign.control.smc.SlidingMode`) while the closed loop runs the duty in the constraints.

The loop is the simulator's own: the one-sample function of :mod:`vdesign.simulation` whose plant and controller
numbers are inputs (:func:`vdesign.codegen.parametrise`), built on the sequential design's study (its plant,
controller, stator model, state scale and RK4 sub-steps). The numbers that follow from the geometry and the gains
are replaced by CasADi expressions of the decision variables, each from its one formula: the pump constant
:func:`vdesign.pumps.vane.pump_constant`, the gap leakage of :func:`vdesign.sizing.problem.vane_terms` (the
plant's ``L_f`` and the SMC model's), the stator travel ``x_max`` (the plant's stator, the law's limit and its
model's), and the three gains. Before the problem is built the map is evaluated at the sequential design and
must give the numbers the simulator runs with (to 1e-9), so a change of the pump model cannot go unnoticed.

Horizon: the verification's run of the duty (:func:`vdesign.sizing.verify.best_study`: the sine faded in over one
period, then at least five periods and 1 s), the metrics over the verification's window (from ``metrics_start``,
the end of the fade-in). One period after the fade-in is not enough: the prototype's loop beats at about a
seventh of the duty frequency (its integral and the stator), and its rms error over the first period after the
fade-in (0.98 %) is 23 % below that over the verification's five (1.28 %), so neither a periodicity condition nor
a one-period window describes what the verification measures.

Constraints from the loop, at every sample of the window: the peak chamber pressure above the atmosphere and the
pressure difference at most ``[requirements] max_pressure`` (the verification's ``overpressure`` and
``pressure_ok``), the lower chamber at least the vapour pressure plus the circuit's cavitation margin (at most the
atmosphere, :func:`vdesign.criteria.judge`), the stator short of its travel (:data:`vdesign.criteria.AT_TRAVEL`:
the loop keeps authority); over the window the rms tracking error at most ``[design] tracking_error_limit`` of the
amplitude. The sequential registry's constraints stay except the proxies the loop replaces (:data:`PROXIES`); the
boundary layer keeps ``(k/phi) dt`` at most :data:`BOUNDARY_RATE` (the discrete law's stability,
:mod:`vdesign.control.smc`). The objective is the pump mass.

Solution: a trust-region loop of IPOPT steps (sequential linear programming in the loop's constraints). The loop
is rolled over the horizon in one CasADi function (single shooting: the closed loop is stable, the duty short)
and its constraints and their exact Jacobian with respect to the eight variables come from CasADi's algorithmic
differentiation through every sample (:func:`loop_constraint_function`, checked against central differences in
the tests). Each step is one IPOPT solve (exact Hessian) of the mass under the registry's constraints, exactly,
and the loop's, linearised at the current design, within a relative trust radius of it (:func:`_subproblem`); the
step is accepted when the loop rolled at the new design meets every constraint within ``[design] tolerance``
and the mass has not grown, and the radius grows, else it shrinks. Every accepted design is feasible on the true
loop, so the result is never heavier than the sequential design it starts from. The full-space alternatives
were measured on the prototype and dropped: multiple shooting over 40-sample intervals with IPOPT's
limited-memory Hessian (298 variables, 8303 constraints, 0.8 s a Jacobian) jittered at a constraint violation of
0.08 after 100 iterations; single shooting in one IPOPT problem with the limited-memory Hessian entered the
restoration phase after 49 iterations, and with the exact Hessian took minutes an iteration. The loop switches
(the command held at the travel, the integral frozen while it winds, ``sat(s/phi)``), which a quasi-Newton
Hessian of the whole problem does not survive; the trust region's acceptance on the true loop does.

Certification as the sequential design's: the status of IPOPT's last accepted step, every constraint evaluated
again on numbers (the loop rolled with the same function, the registry on floats) within ``[design] tolerance``,
then the ordinary verification (:func:`vdesign.sizing.verify.run_verification`) of the co-designed study. The
in-problem loop and the verification agree on the rms error within :data:`RMS_AGREEMENT` and on the peak
pressure difference within :data:`PEAK_AGREEMENT` (relative); the verification's own pass decides. What it does
not yet do: the piston pump, the energy objective, the stator force and motor torque over the loop (the
registry's stator force stays), the operating cases of ``[[requirements.case]]`` inside the problem (the
verification still runs them), a free bore or shaft speed (both held at the sequential design's).
"""

from __future__ import annotations

import math
import time
import tomllib
from dataclasses import dataclass, field
from dataclasses import replace as dataclasses_replace
from typing import Any

import numpy as np

from vdesign.sizing.problem import DesignPoint, Params, cycle_input_energy, objective_for, vane_terms
from vdesign.sizing.requirements import Requirements, requirements_from_study
from vdesign.sizing.solve import BACKOFF, BINDING_TOL, DesignResult, DesignRow, run_design
from vdesign.study import Study, StudyError

__all__ = [
    "CodesignResult",
    "LoopProblem",
    "LoopMetrics",
    "loop_problem",
    "run_codesign",
    "PROXIES",
    "RMS_AGREEMENT",
    "PEAK_AGREEMENT",
]

#: Registry constraints the loop replaces: the flow margins (with and without the stator's lag) and the natural
#: frequency ratio are proxies of the tracking and pressure the loop now computes.
PROXIES = ("net_flow", "stator_flow", "natural_frequency")

#: Most ``(k/phi) dt`` of the boundary layer (:mod:`vdesign.control.smc`: stable well below 1).
BOUNDARY_RATE = 0.4
#: Gain factors the co-design may move the sequential gains by, down and up.
GAIN_RANGE = 3.0
#: Relative agreement of the in-problem loop's rms error with the verification's. Both run the same samples of
#: the same loop function; they differ by the geometry's rounding to 9 digits in ``design_best.toml`` and by the
#: RK4 sub-steps the simulator picks for the co-designed plant's stiffness (the in-problem loop keeps the
#: sequential design's).
RMS_AGREEMENT = 0.02
#: Relative agreement of the in-problem peak pressure difference with the verification's.
PEAK_AGREEMENT = 0.02

#: IPOPT options of each trust-region step (the sequential design's tolerances, exact Hessian: the loop enters
#: the step linearised).
IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "print_time": False,
    "ipopt.sb": "yes",
    "ipopt.max_iter": 300,
    "ipopt.tol": 1e-9,
    "ipopt.constr_viol_tol": 1e-9,
}
#: IPOPT statuses whose step is tried on the loop.
_SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: Trust radius of the first step, its largest and smallest (a relative change of every variable).
TRUST_RADIUS = 0.05
MAX_RADIUS = 0.4
MIN_RADIUS = 1e-3
#: Samples per chunk of a per-sample loop constraint in a trust-region step (its worst sample stands for it).
CHUNK = 20
#: Weight of the elastic slack of the linearised loop constraints (and of the loop's violation in the merit the
#: steps are accepted by), against the mass over the sequential design's.
PENALTY = 100.0
#: Most trust-region steps, and the relative gain of the merit below which an accepted step ends the loop.
TRUST_STEPS = 30
STEP_TOLERANCE = 1e-5

_GAINS = ("lambda", "gain", "boundary_layer")


@dataclass(frozen=True)
class LoopMetrics:
    """The loop's numbers over the window of one design (SI)."""

    rms_error: float
    max_error: float
    rms_error_pct: float
    peak_pressure: float  # largest |P_a - P_b| [Pa]
    peak_chamber: float  # largest chamber pressure above the atmosphere [Pa]
    lowest_pressure: float  # lowest chamber pressure (absolute) [Pa]
    peak_offset: float  # largest |y| [m]


def _loop_machinery() -> tuple[Any, Any, int]:
    """The simulator's parametrised loop builder, the walker that lifts a setup's numbers, and the loop's input
    count (one place that names them)."""
    from vdesign.closedloop import N_INPUTS, parametric_loop
    from vdesign.codegen import parametrise

    return parametric_loop, parametrise, N_INPUTS


class LoopProblem:
    """The closed loop of a study's sequential design as a function of geometry and gains.

    Parameters
    ----------
    study : Study
        The input study (vane pump, integral SMC, position duty).
    sequential : DesignResult
        Its sequential design (:func:`vdesign.sizing.solve.run_design`).
    """

    def __init__(self, study: Study, sequential: DesignResult) -> None:
        import casadi as ca

        from vdesign.assemble import setup_from_study
        from vdesign.control.smc import SlidingMode
        from vdesign.criteria import AT_TRAVEL
        from vdesign.hydraulics.circuit import GAS_RELEASE_MARGIN
        from vdesign.hydraulics.cylinder import AMBIENT_PRESSURE
        from vdesign.sizing.verify import best_study_text
        from vdesign.trajectory import sample

        if sequential.pump != "vane":
            raise StudyError('design.method: the co-design sizes a vane pump ([design] pump = "vane")')
        if study.controller.type != "smc":
            raise StudyError('design.method: the co-design tunes the integral SMC ([controller] type = "smc")')
        self.study = study
        self.sequential = sequential
        best = sequential.best
        assert best.point is not None
        self.N = best.count
        self.bore = float(best.point.bore)
        # the study the verification runs: the sequential pump, its gains written, its charge fixed
        self.base_study = _fixed_charge(study, sequential)
        from vdesign.study import parse_study

        chosen = parse_study(tomllib.loads(best_study_text(sequential, self.base_study)), name="design_best")
        self.chosen = chosen
        self.req = requirements_from_study(self.base_study)
        self.params = Params.of(self.req)
        setup = setup_from_study(chosen)
        ctl = setup.controller
        if not isinstance(ctl, SlidingMode):
            raise StudyError("design.method: the co-design needs the integral SMC on the pump-cylinder plant")
        self.setup = setup
        self.rate = setup.control_rate
        self.dt = 1.0 / self.rate
        # the verification's run: the duty faded in, then its window (vdesign.sizing.verify.best_study)
        n = max(1, int(round(setup.trajectory.duration * self.rate)))
        self.n_samples = n
        t_all = np.arange(self.n_samples) / self.rate
        self.window = np.nonzero((t_all >= setup.metrics_start) & (np.arange(self.n_samples) < n))[0]
        build_loop, parametrise, n_inputs = _loop_machinery()
        loop = build_loop(setup, self.n_samples)
        if loop is None:
            raise StudyError("design.method: the co-design needs the RK integrator without an input delay "
                             '([simulation] integrator = "rk")')  # fmt: skip
        self.step = loop.structure.step
        self.values = np.asarray(loop.values, dtype=float)
        self.s0 = np.asarray(loop.s0, dtype=float)
        self.n_record = int(loop.n_record)
        self.n_plant = len(loop.names)
        names = loop.names
        self._rows = {name: names.index(name) for name in ("position", "pressure_a", "pressure_b", "offset")}
        self._rows["command"] = self.n_plant  # the record: plant states, then the command
        # which lifted numbers the geometry and the gains set
        p, scale = setup.params, tuple(float(v) for v in setup.plant.state_scale(setup.params))
        (p_s, ctl_s, _, _), _, values, _ = parametrise((p, ctl, scale, self.dt), ca.SX)
        if not np.array_equal(np.asarray(values), self.values):
            raise RuntimeError("the loop's parameter vector is not the lifted setup's")
        slots: dict[str, list[int]] = {"pump_constant": [], "leakage": [], "travel": []}

        def add(key: str, sym: Any, value: float) -> None:  # a zero stays a number in the loop (not lifted)
            if isinstance(sym, ca.SX) and value != 0.0:
                slots[key].append(int(str(sym)[1:]))

        add("pump_constant", p_s.pump_constant, p.pump_constant)
        add("leakage", p_s.leakage_coefficient, p.leakage_coefficient)
        add("travel", p_s.stator.travel, p.stator.travel)
        model, model_s = ctl.model, ctl_s.model
        if model.pump_constant == p.pump_constant:  # the law's model is the plant's (no [controller] pump_constant)
            add("pump_constant", model_s.pump_constant, model.pump_constant)
        if model.leakage_coefficient == p.leakage_coefficient:
            add("leakage", model_s.leakage_coefficient, model.leakage_coefficient)
        add("travel", model_s.stator.travel, model.stator.travel)
        add("travel", ctl_s.limit, ctl.limit)
        for key, sym in (("lambda", ctl_s.lam), ("gain", ctl_s.k), ("boundary_layer", ctl_s.boundary_layer)):
            slots[key] = []
            add(key, sym, 1.0)
        self.slots = slots
        self.gains0 = {"lambda": float(ctl.lam), "gain": float(ctl.k), "boundary_layer": float(ctl.boundary_layer)}
        # the geometry as design_best.toml writes it (9 significant digits): the simulator's plant is built from it
        pump = chosen.pump
        self.z0 = np.array([pump.stator_radius, pump.rotor_radius, pump.vane_width, pump.depth, pump.max_offset]) * 1e3
        # the reference over the horizon, as simulate() samples it
        t = np.arange(self.n_samples) / self.rate
        ref = sample(setup.trajectory, t)
        self.reference = np.asarray(ref.position, dtype=float)
        self.inputs = np.vstack([ref.position, ref.velocity, ref.acceleration, ref.jerk, t, np.zeros_like(t)])
        assert self.inputs.shape[0] == n_inputs
        self.amplitude = float(self.req.amplitude)
        self.limit_pct = float((study.design.tracking_error_limit if study.design else 0.1) * 100.0)
        circuit = p.circuit
        margin = float(circuit.margin) if circuit is not None else GAS_RELEASE_MARGIN
        self.cavitation_floor = min(float(p.vapour_pressure) + margin, AMBIENT_PRESSURE)
        self.ambient = AMBIENT_PRESSURE
        self.at_travel = AT_TRAVEL
        # the map at the sequential design gives the simulator's numbers
        c_check = np.array(self._values_of(self.z0, np.ones(3)), dtype=float).ravel()
        if not np.allclose(c_check, self.values, rtol=1e-9, atol=0.0):
            bad = int(np.argmax(np.abs(c_check - self.values) / np.abs(self.values)))
            raise RuntimeError(f"the geometry map gives {c_check[bad]!r} for loop number {bad}, the simulator "
                               f"{self.values[bad]!r}")  # fmt: skip

    # ------------------------------------------------------------------ numbers of the loop from the design
    def point(self, z: Any) -> DesignPoint:
        """The geometry of the optimizer's vector ``z`` [mm] (five entries; the bore held)."""
        return DesignPoint(z[0] * 1e-3, z[1] * 1e-3, z[2] * 1e-3, z[3] * 1e-3, z[4] * 1e-3, self.bore)

    def gains(self, g: Any) -> dict[str, Any]:
        """The gains of the factor vector ``g`` (over the sequential design's)."""
        return {key: self.gains0[key] * g[i] for i, key in enumerate(_GAINS)}

    def plant_numbers(self, z: Any) -> dict[str, Any]:
        """``k_p`` (:func:`vdesign.pumps.vane.pump_constant`), ``L_f`` (:func:`vdesign.sizing.problem.vane_terms`)
        and the travel of geometry ``z`` [mm], as the plant takes them."""
        from vdesign.pumps.vane import pump_constant

        d = self.point(z)
        terms = vane_terms(self.req)
        if self.req.pump_constant is not None:
            k_p: Any = self.req.pump_constant + 0.0 * d.R
        else:
            k_p = pump_constant(d.R, d.W, d.L, self.N, self.req.speed)
        return {"pump_constant": k_p, "leakage": terms.leakage(d, self.params, self.N), "travel": terms.control(d)}

    def _values_of(self, z: Any, g: Any) -> list[Any]:
        numbers = self.plant_numbers(z) | self.gains(g)
        c: list[Any] = [float(v) for v in self.values]
        for key, indices in self.slots.items():
            for i in indices:
                c[i] = numbers[key]
        return c

    def values_of(self, z: Any, g: Any) -> Any:
        """The loop's parameter vector for geometry ``z`` [mm] and gain factors ``g`` (numbers or symbols)."""
        import casadi as ca

        c = self._values_of(z, g)
        if any(isinstance(v, (ca.SX, ca.MX)) for v in c):
            return ca.vertcat(*c)
        return np.array(c, dtype=float)

    # ------------------------------------------------------------------ the loop rolled
    def roll(self, z: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Records and loop states of the loop over the horizon for geometry ``z`` [mm] and gain factors ``g``
        (numbers)."""
        import casadi as ca

        c = self.values_of(np.asarray(z, dtype=float), np.asarray(g, dtype=float))
        acc = self.step.mapaccum("codesign_roll", self.n_samples)
        s_all, rec = acc(self.s0, self.inputs, ca.repmat(ca.DM(c), 1, self.n_samples))
        return np.array(rec), np.array(s_all)

    def metrics(self, z: np.ndarray, g: np.ndarray) -> LoopMetrics:
        """The loop's window metrics of a design (numbers: the numpy re-check)."""
        rec, _ = self.roll(z, g)
        return self.metrics_of(rec)

    def metrics_of(self, rec: np.ndarray) -> LoopMetrics:
        w = self.window
        e = rec[self.row["position"], w] - self.reference[w]
        pa, pb = rec[self.row["pressure_a"], w], rec[self.row["pressure_b"], w]
        rms = float(np.sqrt(np.mean(e**2)))
        return LoopMetrics(
            rms_error=rms,
            max_error=float(np.max(np.abs(e))),
            rms_error_pct=rms / self.amplitude * 100.0,
            peak_pressure=float(np.max(np.abs(pa - pb))),
            peak_chamber=float(max(np.max(pa), np.max(pb))) - self.ambient,
            lowest_pressure=float(min(np.min(pa), np.min(pb))),
            peak_offset=float(np.max(np.abs(rec[self.row["offset"], w]))),
        )

    def rms_function(self) -> Any:
        """``(z [mm], g) -> (rms tracking error [m], its gradient)`` over the window, the loop rolled in one
        CasADi function (single shooting) and differentiated by CasADi: the gradient the co-design's constraints
        are built from, for comparison with finite differences of :meth:`metrics`."""
        import casadi as ca

        zs, gs = ca.SX.sym("z", 5), ca.SX.sym("g", 3)
        numbers = ca.Function("codesign_numbers", [zs, gs], [self.values_of(zs, gs)])
        z, g = ca.MX.sym("z", 5), ca.MX.sym("g", 3)
        acc = self.step.mapaccum("codesign_roll", self.n_samples)
        _, rec = acc(ca.DM(self.s0), ca.DM(self.inputs), ca.repmat(numbers(z, g), 1, self.n_samples))
        a, b = int(self.window[0]), int(self.window[-1]) + 1
        e = rec[self.row["position"], a:b] - ca.DM(self.reference[a:b]).T
        rms = ca.sqrt(ca.sum2(e * e) / (b - a))
        return ca.Function("codesign_rms", [z, g], [rms, ca.gradient(rms, ca.vertcat(z, g))])

    #: The records the loop's constraints read, in this order.
    ROWS = ("position", "pressure_a", "pressure_b", "offset")

    def rows_of(self, rec: np.ndarray) -> dict[str, np.ndarray]:
        """The :data:`ROWS` of a roll's records (numbers)."""
        return {name: rec[self.row[name]] for name in self.ROWS}

    @property
    def row(self) -> dict[str, int]:
        """Record rows of :data:`ROWS` (the plant's states, then the command)."""
        return self._rows

    def loop_constraints(self, rows: dict[str, Any], x_max: Any) -> dict[str, Any]:
        """The loop's constraints, normalised (feasible ``<= 0``), from the horizon's :data:`ROWS` (a ``1 x n``
        CasADi row or a numpy vector each): ``tracking`` (one), and per sample of the window ``chamber_a``,
        ``chamber_b``, ``pressure_difference`` (both signs), ``cavitation_a``, ``cavitation_b``, ``stator_travel``
        (both signs)."""
        w = self.window
        req = self.req
        a, b = int(w[0]), int(w[-1]) + 1
        allowed = self.limit_pct / 100.0 * self.amplitude
        if isinstance(rows["position"], np.ndarray):
            pa, pb, y = rows["pressure_a"][a:b], rows["pressure_b"][a:b], rows["offset"][a:b]
            e = rows["position"][a:b] - self.reference[a:b]
            rms: Any = np.sqrt(np.mean(e * e))
        else:
            import casadi as ca

            pa, pb, y = rows["pressure_a"][:, a:b], rows["pressure_b"][:, a:b], rows["offset"][:, a:b]
            e = rows["position"][:, a:b] - ca.DM(self.reference[a:b]).T
            rms = ca.sqrt(ca.sum2(e * e) / (b - a))
        pmax = req.max_pressure
        return {
            "tracking": rms / allowed - 1.0,
            "chamber_a": (pa - self.ambient) / pmax - 1.0,
            "chamber_b": (pb - self.ambient) / pmax - 1.0,
            "pressure_difference": (pa - pb) / pmax - 1.0,
            "pressure_difference_neg": (pb - pa) / pmax - 1.0,
            "cavitation_a": 1.0 - pa / self.cavitation_floor,
            "cavitation_b": 1.0 - pb / self.cavitation_floor,
            "stator_travel": y / (self.at_travel * x_max) - 1.0,
            "stator_travel_neg": -y / (self.at_travel * x_max) - 1.0,
        }

    def registry(self) -> tuple[Any, ...]:
        """The sequential registry's constraints the co-design keeps (all but :data:`PROXIES`)."""
        from vdesign.sizing.problem import constraint_registry

        return tuple(c for c in constraint_registry(self.req) if c.name not in PROXIES)

    def mass(self, z: Any) -> Any:
        """Pump mass of geometry ``z`` [mm] (the sequential objective, :func:`objective_for` ``"mass"``) [kg]."""
        return objective_for("mass", self.req).fn(self.point(z), self.params, self.N)


def loop_problem(study: Study, sequential: DesignResult | None = None) -> LoopProblem:
    """The :class:`LoopProblem` of ``study`` (its sequential design run when not given)."""
    return LoopProblem(study, sequential if sequential is not None else run_design(study))


def _fixed_charge(study: Study, sequential: DesignResult) -> Study:
    """``study`` with its circuit's charge fixed at the sequential design's when the study leaves it to the design
    (the co-design keeps that charge: it is rounded up to 0.01 bar, no smooth function of the geometry)."""
    req = sequential.requirements
    if req.circuit.charge_pressure is not None:
        return study
    charge = math.ceil(sequential.charge_pressure / 1e3) * 1e3
    circuit = study.circuit.model_copy(update={"charge_pressure": charge})
    update: dict[str, Any] = {"circuit": circuit}
    if circuit.type == "closed":
        update["cylinder"] = study.cylinder.model_copy(update={"precharge": charge})
    return study.model_copy(update=update)


# ------------------------------------------------------------------------------------------------ the NLP
@dataclass(frozen=True)
class CodesignResult:
    """A co-design beside the sequential design it started from.

    Attributes
    ----------
    sequential : DesignResult
        The sequential design.
    result : DesignResult
        The co-designed pump as a one-row design result (its best row), for :mod:`vdesign.sizing.verify`.
    study : Study
        The study the co-design's verification runs: the input's, the gains written (``tuning = "given"``) and
        the charge fixed (:func:`_fixed_charge`).
    gains, sequential_gains : dict
        ``lambda`` [1/s], ``gain`` [m/s^3], ``boundary_layer`` [m/s^2].
    loop, sequential_loop : LoopMetrics
        The in-problem loop (numpy re-check) at the co-design and at the sequential design.
    status : str
        IPOPT's return status.
    accepted : bool
        IPOPT succeeded and every constraint holds on numbers within ``[design] tolerance``.
    binding : tuple of str
        Constraints at their limit (the loop's by name, each sample's family once).
    multipliers : dict
        Largest multiplier per constraint (family) [objective fraction per normalised unit].
    """

    sequential: DesignResult
    result: DesignResult
    study: Study
    gains: dict[str, float]
    sequential_gains: dict[str, float]
    loop: LoopMetrics
    sequential_loop: LoopMetrics
    status: str
    iterations: int
    accepted: bool
    binding: tuple[str, ...]
    multipliers: dict[str, float]
    worst_violation: float
    tolerance: float
    solve_time: float
    wall_time: float
    verification: Any = None
    sequential_verification: Any = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_frame(self) -> Any:
        """``codesign.csv``: the sequential and the co-designed pump side by side, a row each (SI values turned into
        the columns' units by :mod:`vdesign.glossary`)."""
        import pandas as pd

        from vdesign.glossary import to_column_unit
        from vdesign.sizing.problem import VARIABLES

        rows = []
        runs = (
            ("sequential", self.sequential, self.sequential_gains, self.sequential_loop, self.sequential_verification),
            ("codesign", self.result, self.gains, self.loop, self.verification),
        )
        for label, res, gains, loop, ver in runs:
            best = res.best
            assert best.point is not None
            rec: dict[str, Any] = {"design": label, "vane_count": best.count}
            for (_, column), value in zip(VARIABLES, best.point.to_mm(), strict=True):
                rec[column] = float(value)
            si = {
                "mass_kg": best.mass,
                "input_energy_J": best.input_energy,
                "lambda_rad_s": gains["lambda"],
                "smc_gain_m_s3": gains["gain"],
                "boundary_layer_m_s2": gains["boundary_layer"],
                "loop_rms_error_pct": loop.rms_error_pct / 100.0,
                "loop_max_error_mm": loop.max_error,
                "loop_peak_load_pressure_bar": loop.peak_pressure,
                "loop_peak_chamber_pressure_bar": loop.peak_chamber,
                "loop_lowest_pressure_bar": loop.lowest_pressure,
                "loop_peak_offset_mm": loop.peak_offset,
                "verify_rms_error_pct": ver.rms_error_pct / 100.0 if ver is not None else math.nan,
                "verify_peak_load_pressure_bar": ver.peak_pressure if ver is not None else math.nan,
            }
            rec |= {column: to_column_unit(value, column) for column, value in si.items()}
            rec["verify_pass"] = bool(ver.passed) if ver is not None else False
            own = label == "codesign"
            rec["status"] = self.status if own else best.solver_status
            rec["accepted"] = self.accepted if own else best.accepted
            rec["binding"] = ";".join(best.binding)
            rec["multipliers"] = " ".join(f"{k}={v:.4g}" for k, v in self.multipliers.items()) if own else ""
            margins = best.margins if own else best.margins | self.extra.get("sequential_loop_margins", {})
            for name, margin in margins.items():
                rec[f"margin_{name}_pct"] = to_column_unit(margin, "margin_pct")
            rows.append(rec)
        return pd.DataFrame.from_records(rows)

    def headline(self) -> dict[str, Any]:
        """The two designs' few numbers for the terminal."""
        seq, own = self.sequential.best, self.result.best
        head: dict[str, Any] = {
            "status": self.status,
            "mass_kg (sequential -> codesign)": f"{seq.mass:.4g} -> {own.mass:.4g}",
            "lambda_rad_s": f"{self.sequential_gains['lambda']:.4g} -> {self.gains['lambda']:.4g}",
            "smc_gain_m_s3": f"{self.sequential_gains['gain']:.4g} -> {self.gains['gain']:.4g}",
            "boundary_layer_m_s2": f"{self.sequential_gains['boundary_layer']:.4g} -> "
            f"{self.gains['boundary_layer']:.4g}",
            "loop_rms_error_pct": f"{self.sequential_loop.rms_error_pct:.4g} -> {self.loop.rms_error_pct:.4g}",
            "binding": ", ".join(self.binding) or "none",
            "wall_time_s": self.wall_time,
        }
        if self.verification is not None:
            head["verify_rms_error_pct"] = self.verification.rms_error_pct
            head["agreement"] = self.agreement_text()
        return head

    def agreement(self) -> tuple[float, float]:
        """Relative difference of the in-problem loop from the verification: rms error, peak pressure difference."""
        ver = self.verification
        if ver is None:
            return math.nan, math.nan
        rms = abs(self.loop.rms_error_pct - ver.rms_error_pct) / ver.rms_error_pct
        peak = abs(self.loop.peak_pressure - ver.peak_pressure) / ver.peak_pressure
        return rms, peak

    def agreement_text(self) -> str:
        rms, peak = self.agreement()
        return (f"in-problem loop against the verification: rms error {100 * rms:.3g} % apart (at most "
                f"{100 * RMS_AGREEMENT:g} %), peak pressure difference {100 * peak:.3g} % (at most "
                f"{100 * PEAK_AGREEMENT:g} %)")  # fmt: skip

    @property
    def agrees(self) -> bool:
        rms, peak = self.agreement()
        return bool(rms <= RMS_AGREEMENT and peak <= PEAK_AGREEMENT)

    def reason(self) -> str:
        """Why the co-design is not certified (empty when it is)."""
        if self.status != "Solve_Succeeded":
            return f"IPOPT returned {self.status}"
        if not self.worst_violation <= self.tolerance:
            return f"a constraint is violated by {self.worst_violation:.3g} (normalised) on the numpy re-check"
        return ""


def loop_constraint_function(lp: LoopProblem) -> Any:
    """``x = (z [mm], g) -> the loop's constraints`` and ``x -> (the constraints, their Jacobian)``: the loop
    rolled over the horizon in one CasADi function (single shooting), the constraints of
    :meth:`LoopProblem.loop_constraints` stacked family by family (their names and sizes the third item), the
    Jacobian by CasADi's algorithmic differentiation through every sample."""
    import casadi as ca

    zs, gs = ca.SX.sym("z", 5), ca.SX.sym("g", 3)
    numbers = ca.Function("codesign_numbers", [zs, gs], [lp.values_of(zs, gs)])
    x = ca.MX.sym("x", 8)
    acc = lp.step.mapaccum("codesign_roll", lp.n_samples)
    _, rec = acc(ca.DM(lp.s0), ca.DM(lp.inputs), ca.repmat(numbers(x[:5], x[5:]), 1, lp.n_samples))
    rows = {name: rec[lp.row[name], :] for name in lp.ROWS}
    families = lp.loop_constraints(rows, x[4] * 1e-3)
    g = ca.vertcat(*[ca.vec(v) for v in families.values()])
    sizes = [int(v.numel()) for v in families.values()]
    named = list(zip(families, sizes, strict=True))
    return ca.Function("codesign_loop", [x], [g]), ca.Function("codesign_loop_jac", [x], [g, ca.jacobian(g, x)]), named


def _subproblem(lp: LoopProblem, n_loop: int) -> tuple[Any, list[tuple[str, int]]]:
    """IPOPT's subproblem of one trust-region step: the mass over the geometry and the gain factors, the sequential
    registry (but :data:`PROXIES`) and the boundary-layer rate exactly, the loop's constraints linearised at the
    current design (parameters ``value``, ``jacobian``, ``x_k``), every variable within ``radius`` of ``x_k``
    (relative)."""
    import casadi as ca

    x = ca.SX.sym("x", 8)
    slack = ca.SX.sym("slack")  # elastic: how far the linearised loop may stay violated, at PENALTY per unit
    xk = ca.SX.sym("xk", 8)
    value = ca.SX.sym("value", n_loop)
    jac = ca.SX.sym("jac", n_loop, 8)
    radius = ca.SX.sym("radius")
    z, gf = x[:5], x[5:]
    point = lp.point(z)
    registry = lp.registry()
    blocks: list[tuple[str, Any]] = [("loop", value + ca.mtimes(jac, x - xk) - slack)]
    for cst in registry:
        gi = cst.normalized(point, lp.params, lp.N)
        if ca.depends_on(gi, x):
            blocks.append((cst.name, gi))
    gains = lp.gains(gf)
    blocks.append(("boundary_layer", gains["gain"] / gains["boundary_layer"] * lp.dt / BOUNDARY_RATE - 1.0))
    step = (x - xk) / ca.fabs(xk)
    blocks.append(("trust_up", step - radius))
    blocks.append(("trust_down", -step - radius))
    g = ca.vertcat(*[b for _, b in blocks])
    f = lp.mass(z) / float(lp.mass(lp.z0)) + PENALTY * slack
    p = ca.vertcat(xk, value, ca.vec(jac), radius)
    nlp = {"x": ca.vertcat(x, slack), "p": p, "f": f, "g": g}
    solver = ca.nlpsol("codesign_step", "ipopt", nlp, IPOPT_OPTIONS)
    return solver, [(name, int(b.numel())) for name, b in blocks]


def _solve(lp: LoopProblem, tol: float) -> dict[str, Any]:
    """The trust-region loop (module docstring): from the sequential design, each step an IPOPT solve of
    :func:`_subproblem`, accepted when the loop rolled at the new design meets every constraint (the numpy
    re-check) and the mass does not grow; the radius doubles on an accepted step and halves on a rejected one."""
    loop, loop_jac, families = loop_constraint_function(lp)
    # each family's samples in chunks of CHUNK: a step takes the worst sample of every chunk (its value and its
    # gradient), which keeps the subproblem small; the acceptance checks every sample
    chunks: list[np.ndarray] = []
    first = 0
    for _, size in families:
        chunks.extend(np.arange(b, min(b + CHUNK, first + size)) for b in range(first, first + size, CHUNK))
        first += size
    reduced = [(name, int(math.ceil(size / CHUNK))) for name, size in families]

    def linearised(xx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        full, jacobian = (np.array(v) for v in loop_jac(xx))
        full = full.ravel()
        rows = np.array([c[int(np.argmax(full[c]))] for c in chunks])
        return full[rows], jacobian[rows, :]

    solver, blocks = _subproblem(lp, len(chunks))
    lo, hi = _bounds(lp)
    lbx = np.concatenate([lo, np.full(3, 1.0 / GAIN_RANGE)])
    ubx = np.concatenate([hi, np.full(3, GAIN_RANGE)])
    x = np.concatenate([lp.z0, np.ones(3)])
    t0 = time.perf_counter()
    value, jac = linearised(x)
    mass = float(lp.mass(x[:5]))
    mass0 = mass
    radius = TRUST_RADIUS

    def merit(m: float, worst: float) -> float:  # the subproblem's objective on the true loop
        return m / mass0 + PENALTY * max(worst - tol, 0.0)

    current = merit(mass, float(np.max(value)))
    history: list[dict[str, Any]] = []
    last: dict[str, Any] = {"status": "not run", "lam_g": np.zeros(0), "iterations": 0}
    for _ in range(TRUST_STEPS):
        p = np.concatenate([x, value.ravel(), jac.ravel(order="F"), [radius]])
        start = np.append(x, max(float(np.max(value)), 0.0))
        # the sequential design's back-off: design_best.toml's 9 digits keep a binding constraint met
        sol = solver(x0=start, p=p, lbx=np.append(lbx, 0.0), ubx=np.append(ubx, np.inf), lbg=-np.inf, ubg=-BACKOFF)
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        trial = np.clip(np.array(sol["x"]).ravel()[:8], lbx, ubx)
        trial_value = np.array(loop(trial)).ravel() if status in _SOLVED else None
        trial_mass = float(lp.mass(trial[:5]))
        worst = float(np.max(trial_value)) if trial_value is not None else math.inf
        trial_merit = merit(trial_mass, worst) if math.isfinite(worst) else math.inf
        # a feasible design stays feasible and does not grow; an infeasible one gets less violated
        ok = trial_merit <= current * (1.0 + 1e-12) and (worst <= tol or current > merit(mass, -1.0) + 1e-12)
        history.append({"radius": radius, "status": status, "mass": trial_mass, "accepted": ok, "worst": worst})
        if ok:
            gain = (current - trial_merit) / current
            x, mass, current = trial, trial_mass, trial_merit
            last = {"status": status, "lam_g": np.array(sol["lam_g"]).ravel(), "iterations": int(stats["iter_count"])}
            value, jac = linearised(x)
            if gain < STEP_TOLERANCE:
                break
            radius = min(2.0 * radius, MAX_RADIUS)
        else:
            radius *= 0.5
            if radius < MIN_RADIUS:
                break
    if last["status"] == "not run":  # no step accepted: the sequential design stands, its subproblem's status
        last["status"] = history[-1]["status"] if history else "not run"
    return {"x": x, "lam_g": last["lam_g"], "status": last["status"], "iterations": len(history),
            "time": time.perf_counter() - t0, "blocks": blocks, "families": reduced, "history": history}  # fmt: skip


def _certify(lp: LoopProblem, z: np.ndarray, g: np.ndarray, tol: float) -> tuple[LoopMetrics, dict[str, float], float]:
    """The numpy re-check of a design: the loop rolled on numbers, every constraint's worst normalised value."""
    rec, _ = lp.roll(z, g)
    worst: dict[str, float] = {
        name: float(np.max(np.asarray(v))) for name, v in lp.loop_constraints(lp.rows_of(rec), z[4] * 1e-3).items()
    }
    point = lp.point(z)
    for cst in lp.registry():
        worst[cst.name] = float(cst.normalized(point, lp.params, lp.N))
    gains = lp.gains(g)
    worst["boundary_layer"] = gains["gain"] / gains["boundary_layer"] * lp.dt / BOUNDARY_RATE - 1.0
    return lp.metrics_of(rec), worst, max(worst.values())


def run_codesign(study: Study, sequential: DesignResult | None = None, *, verify: bool = True) -> CodesignResult:
    """Co-design the study's vane pump and its SMC gains from its sequential design (module docstring).

    Parameters
    ----------
    study : Study
        A validated study (vane pump, ``[controller] type = "smc"``).
    sequential : DesignResult, optional
        Its sequential design; run when not given.
    verify : bool, optional
        Run the verification simulation of both designs (:func:`vdesign.sizing.verify.run_verification`).

    Returns
    -------
    CodesignResult
    """
    from vdesign.sizing.verify import run_verification

    t_start = time.perf_counter()
    lp = loop_problem(study, sequential)
    seq = lp.sequential
    design = study.design
    assert design is not None
    tol = float(design.tolerance)
    run = _solve(lp, tol)
    x = run["x"]
    z, g = x[:5], x[5:8]
    status = str(run["status"])
    loop, worst, violation = _certify(lp, z, g, tol)
    seq_loop, seq_worst, _ = _certify(lp, lp.z0, np.ones(3), tol)
    accepted = status == "Solve_Succeeded" and violation <= tol
    # binding constraints and their multipliers, per family (the loop's constraints are one per sample)
    binding: list[str] = []
    multipliers: dict[str, float] = {}
    k = 0
    named: list[tuple[str, np.ndarray]] = []
    for name, size in run["blocks"]:
        lam = run["lam_g"][k : k + size] if run["lam_g"].size else np.zeros(size)
        k += size
        if name == "loop":  # the linearised loop constraints, family by family
            j = 0
            for family, n in run["families"]:
                named.append((family, lam[j : j + n]))
                j += n
        elif not name.startswith("trust"):
            named.append((name, lam))
    for name, lam in named:  # at its limit, or active in the last accepted step (a multiplier)
        peak = float(np.max(np.abs(lam))) if lam.size else 0.0
        if peak > 1e-8:
            multipliers[name] = peak
        if worst.get(name, -1.0) >= -BINDING_TOL or peak > 1e-8:
            binding.append(name)
    lo_mm, hi_mm = _bounds(lp)
    for i, (name, _) in enumerate(_VARIABLE_NAMES):
        if z[i] <= lo_mm[i] * (1 + 1e-6):
            binding.append(f"{name}>=min")
        if z[i] >= hi_mm[i] * (1 - 1e-6):
            binding.append(f"{name}<=max")
    point = lp.point(z)
    margins = {cst.name: -float(cst.normalized(point, lp.params, lp.N)) for cst in lp.registry()}
    margins |= {f"loop_{name}": -value for name, value in worst.items() if name not in margins}
    mass = float(lp.mass(z))
    row = DesignRow(
        count=lp.N,
        point=point,
        objective=mass * 1e3,
        status="optimal" if accepted else "rejected",
        solver_status=status,
        accepted=accepted,
        start="sequential",
        iterations=int(run["iterations"]),
        solve_time=run["time"],
        margins=margins,
        binding=tuple(binding),
        mass=mass,
        envelope=float(objective_for("envelope", lp.req).fn(point, lp.params, lp.N)),
        input_energy=float(cycle_input_energy(point, lp.params, lp.N, lp.req)),
    )
    gains = {key: float(v) for key, v in lp.gains(g).items()}
    cd_study = _with_gains(lp.base_study, gains)
    cd_result = dataclasses_replace(
        seq, rows=(row,), best=row, requirements=lp.req, constraints=lp.registry(), solve_times=(run["time"],)
    )
    verification = run_verification(cd_result, cd_study) if verify and accepted else None
    seq_verification = run_verification(seq, _with_gains(lp.base_study, lp.gains0)) if verify else None
    return CodesignResult(
        sequential=seq,
        result=cd_result,
        study=cd_study,
        gains=gains,
        sequential_gains=dict(lp.gains0),
        loop=loop,
        sequential_loop=seq_loop,
        status=status,
        iterations=row.iterations,
        accepted=accepted,
        binding=tuple(binding),
        multipliers=multipliers,
        worst_violation=violation,
        tolerance=tol,
        solve_time=run["time"],
        wall_time=time.perf_counter() - t_start,
        verification=verification,
        sequential_verification=seq_verification,
        extra={
            "sequential_loop_margins": {
                f"loop_{name}": -value for name, value in seq_worst.items() if name not in seq.best.margins
            }
        },  # fmt: skip
    )


_VARIABLE_NAMES = (("stator_radius", 0), ("rotor_radius", 1), ("vane_width", 2), ("depth", 3), ("max_offset", 4))


def _bounds(lp: LoopProblem) -> tuple[np.ndarray, np.ndarray]:
    from vdesign.sizing.warmstart import bounds_mm

    assert lp.study.design is not None
    lo, hi = bounds_mm(lp.req, lp.study.design)
    return lo[:5], hi[:5]


def _with_gains(study: Study, gains: dict[str, float]) -> Study:
    """``study`` with the SMC gains written (``tuning = "given"``)."""
    update = {"lambda_": gains["lambda"], "gain": gains["gain"], "boundary_layer": gains["boundary_layer"]}
    return study.model_copy(update={"controller": study.controller.model_copy(update=update | {"tuning": "given"})})


def _requirements(study: Study) -> Requirements:
    return requirements_from_study(study)
