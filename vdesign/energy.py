"""Energy of a run: input energy, actuator work, efficiency and a loss breakdown that balances (thesis ch. V).

Input energy (thesis eqs 5-1, 5-2) is the shaft energy ``E = int w tau dt``: of the vane pump for the
pump-controlled plant (``shaft`` of :func:`vdesign.plants.pump_cylinder.power_terms`, with
:class:`~vdesign.plants.pump_cylinder.PumpTorque` from the pump model), of the supply pump for the
valve-controlled plant (``supply_shaft`` = supply pressure x supply flow / pump efficiency,
:func:`vdesign.hydraulics.supply.supply_powers`). Both come from quadratures inside the integration loop.

Work out, two ways:

- ``thesis_work``: thesis eq 5-3 as printed, ``W = int m |x''| d|x|`` with absolute values, i.e.
  ``int m |a| |v| dt``. For ``x = A sin(w t)`` it is ``2 m A^2 w^2`` per cycle, twice the positive work the
  mass receives (the thesis counts deceleration as work too);
- ``work_out``: the physical positive mechanical work delivered to the load, ``int max(F v, 0) dt`` with
  ``F = P_a a_a - P_b a_b - p_amb (a_a - a_b)`` the hydraulic force on the piston.

Quadrant-wise (the four-quadrant operation of a pump-controlled actuator, whose pump also motors): the window
splits by the direction of the power over each sample interval
(:func:`quadrant_energies`). Where the rod power ``F v`` is positive the actuator drives the load (pumping
quadrants) and the pumping efficiency is ``int F v dt / int w tau dt`` over those intervals; where the load drives
the actuator (``F v < 0``: an aiding load, a decelerating mass) and power comes out of the shaft (``w tau < 0``),
the unit motors and the motoring efficiency is ``int w tau dt / int F v dt`` there, the share of the load's power
that comes back to the shaft. Intervals where the load drives but the drive still puts power in (both feed the
losses: a valve supply, which cannot regenerate, or a pump whose losses exceed what it gets back) belong to
neither; without motoring intervals the motoring efficiency is NaN. ``w tau`` is the input power of
:data:`_INPUT` (the supply pump's shaft for the valve circuit) plus a charge pump's.

Both are integrated from the control samples (trapezoid; 1 kHz against a 2 Hz motion). Neither is a sound
numerator for an efficiency on an inertial duty: positive rod work counts the kinetic energy the mass takes while
it accelerates, and the pump gets most of it back while the mass decelerates (the shaft power turns negative),
so ``work_out / energy_in`` reached 150-300 % at 1.5-2 Hz on a 150 kg load. ``thesis_efficiency_pct`` keeps
eq 5-4 with eq 5-3 as printed, for comparison with thesis Fig 5-3 only (it is not bounded by 100 %).

Efficiency (thesis eq 5-4, ``useful work / input energy``, with both terms defined so that it is a share of the
energy bought, in [0, 100] % for any duty, circuit and window):

- useful work ``W_u`` is the energy the load keeps: what its viscous and Coulomb elements dissipate plus the net
  work done on the outside world (external force, ambient pressure) when that is positive. Energy stored in the
  mass or the spring and given back is not useful work;
- input ``E_u = E_in + max(-W_ext, 0) + max(-dE_stored, 0)``: the net shaft energy (a regenerative drive is
  credited with what the pump returns while the load drives it: ``regenerated`` reports how much), plus the energy
  an overrunning load put in, plus what the window drew from storage (``dE_stored`` = fluid + accumulator +
  kinetic + spring energy change).

By the balance below, ``E_u = W_u + losses + max(dE_stored, 0) + residual``, so with every loss term
non-negative ``0 <= W_u / E_u <= 1`` up to the residual. The same definition serves the pump- and the
valve-controlled circuit (:mod:`vdesign.comparison`), so their efficiencies compare like with like.

The balance (every term an integral of :func:`power_terms` over the same window, except the kinetic energy,
taken from the states at the window's ends):

``E_in = output (external) work + leakage + precompression + pump drag + pump friction + supply pump loss +
relief + throttling + check valves + load viscous + load Coulomb + end-stop damping + d(fluid) +
d(accumulator) + d(kinetic) + d(spring) + residual``

The pump moves mass between its ports (:mod:`vdesign.hydraulics.density`): what its shaft puts into the
fluid, ``Q_pump (P_a - P_b)``, exceeds the enthalpy the delivered mass gains by the precompression loss
(``~ Q dp^2/(2 B)``, the energy of the volume ``Q dp/B`` the fluid gives up to being compressed, throttled when
it meets the outlet); the fluid energy is ``sum m u(p)``, whose change the quadrature ``sum m' h - p dV/dt``
integrates.

A charged circuit (:mod:`vdesign.hydraulics.circuit`) adds the check valves' loss and the change of the energy
stored in its accumulator (gas and liquid); a relief-held charge pump adds the enthalpy it delivers, ``~ p_c Q``, to
the input.

``residual`` measures the integration error only; it is reported in % of the input. Pointwise the power terms
close exactly, ``shaft - sum(losses, storage powers) = m v a`` (for any density law: each enthalpy flow enters
one loss or storage term with each sign, :mod:`vdesign.hydraulics.density`), and every
term but the kinetic energy is a quadrature in the same RK stages as the states; so the residual is the RK4
error of ``int m v a dt`` against ``m (v_1^2 - v_0^2)/2`` from the states, i.e. of the trajectory itself. It is
kept a state difference on purpose: as a quadrature too, the balance would close by construction and stop
measuring that error. Air makes the chamber equation nonlinear (``dB/dp Q/V`` in its Jacobian), which
:func:`vdesign.closedloop.rk_substeps`
resolves with :data:`vdesign.hydraulics.air.AIR_STEP_BOUND`. "Load damping" is the
viscous term ``b_p v^2`` (thesis Table II's damping coefficient).

Examples
--------
>>> from vdesign.assemble import setup_from_study
>>> from vdesign.simulation import simulate
>>> from vdesign.study import parse_study
>>> table_i = {"speed": "1750 rpm", "stator_radius": "17 mm", "rotor_radius": "16 mm", "vane_width": "3.3 mm",
...            "depth": "16 mm", "vane_count": 4, "max_offset": "0.7 mm"}  # the thesis pump
>>> rig = {"pump": table_i, "fluid": {"preset": "water"}, "cylinder": {"bore": "19.05 mm", "stroke": "101.6 mm"},
...        "load": {"mass": "10 kg", "viscous": "400 N*s/m"},  # the thesis rig (chapter II, Table II)
...        "controller": {"type": "smc", "lambda": "19.5 1/s", "gain": "2e7 mm/s^3"}}  # Table III
>>> duty = {"amplitude": "20 mm", "frequency": "1 Hz", "duration": "1 s"}
>>> result = simulate(setup_from_study(parse_study(rig | {"trajectory": duty}, name="doc")))
>>> bal = energy_balance(result)
>>> abs(bal.residual_pct) < 0.1, 0.0 < bal.efficiency_pct < 100.0
(True, True)
>>> bal.useful_work == bal.terms["load_viscous_loss"] + bal.terms["load_coulomb_loss"] + max(bal.terms[
...     "external_work"], 0.0)
True

References
----------
Full records, with DOIs where they exist: ``docs/references.md``.

.. [1] T. B. Li, *Design and Control of a Variable Displacement Vane Pump for Valveless Hydraulic Actuation*, PhD
   dissertation, Vanderbilt University, 2008 ("the thesis"): input energy, work and efficiency (ch. V, eqs 5-1 to
   5-4, Fig 5-3), the load's damping (Table II).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from vdesign.errors import VdesignError
from vdesign.hydraulics.cylinder import AMBIENT_PRESSURE

__all__ = [
    "EnergyBalance",
    "BALANCE_TERMS",
    "STORAGE_TERMS",
    "energy_balance",
    "thesis_work",
    "positive_work",
    "quadrant_energies",
    "QuadrantEnergies",
    "piston_force",
    "summary_numbers",
    "energy_summary",
]

#: Names of :attr:`EnergyBalance.terms` [J], in the order of the balance (module docstring), and the power terms
#: of each plant that make them up.
BALANCE_TERMS: dict[str, tuple[str, ...]] = {
    "external_work": ("external",),
    "leakage_loss": ("leakage",),
    "precompression_loss": ("precompression",),
    "pump_drag_loss": ("pump_drag",),
    "pump_friction_loss": ("pump_friction",),
    "supply_pump_loss": ("pump_loss",),
    "relief_loss": ("relief",),
    "throttling_loss": ("throttle_pa", "throttle_at", "throttle_pb", "throttle_bt"),
    "check_valve_loss": ("check_valve",),
    "load_viscous_loss": ("viscous",),
    "load_coulomb_loss": ("coulomb",),
    "end_stop_loss": ("end_stop_damping",),
    "fluid_energy_change": ("compression", "supply_compression"),
    "accumulator_energy_change": ("accumulator",),
    "kinetic_energy_change": (),
    "spring_energy_change": ("spring", "end_stop_spring"),
}

#: Balance terms that are energy stored (and possibly given back), not dissipated.
STORAGE_TERMS = (
    "fluid_energy_change",
    "accumulator_energy_change",
    "kinetic_energy_change",
    "spring_energy_change",
)

#: The input-energy power term of each plant.
_INPUT = {"pump-cylinder": "shaft", "valve-cylinder": "supply_shaft"}
#: Further input terms, present when the plant has them (a charged circuit's charge pump).
_EXTRA_INPUT = ("charge_supply",)


@dataclass(frozen=True)
class EnergyBalance:
    """Energy of one run over a window ``[start, end]``.

    Attributes
    ----------
    system : str
        The plant (``"pump-cylinder"`` or ``"valve-cylinder"``).
    start, end : float
        The window [s].
    energy_in : float
        Shaft (input) energy, thesis eq 5-2, plus a charge pump's hydraulic energy [J].
    hydraulic_energy : float
        Hydraulic energy out of the pump (``Q_pump (P_a - P_b)``) or the supply pump [J].
    work_out : float
        Positive mechanical work on the load, ``int max(F v, 0) dt`` [J]: it counts kinetic energy the mass gives
        back, so it is not the efficiency's numerator (:attr:`useful_work`).
    thesis_work : float
        Thesis eq 5-3, ``int m |x''| d|x|`` [J].
    terms : dict of float
        The balance terms of :data:`BALANCE_TERMS` [J].
    residual : float
        ``energy_in - sum(terms)`` [J].
    regenerated : float
        Shaft energy the pump returned to the drive while the load drove it, ``int max(-w tau, 0) dt`` [J]; the
        net ``energy_in`` is already reduced by it (0 for the valve circuit's supply pump).
    quadrants : QuadrantEnergies or None
        Rod and input energy split by the sign of the rod power (:func:`quadrant_energies`).
    """

    system: str
    start: float
    end: float
    energy_in: float
    hydraulic_energy: float
    work_out: float
    thesis_work: float
    terms: dict[str, float] = field(default_factory=dict)
    residual: float = 0.0
    regenerated: float = 0.0
    quadrants: QuadrantEnergies | None = None

    @property
    def pumping_efficiency_pct(self) -> float:
        """``int F v / int w tau`` over the intervals where the actuator drives the load x 100 % (module docstring);
        NaN without such intervals or quadrant energies."""
        q = self.quadrants
        return 100.0 * q.pumping_work / q.pumping_input if q is not None and q.pumping_input > 0.0 else math.nan

    @property
    def motoring_efficiency_pct(self) -> float:
        """``int w tau / int F v`` over the intervals where the load drives the actuator and the shaft gives power
        back x 100 % (module docstring); NaN without such intervals."""
        q = self.quadrants
        return 100.0 * q.motoring_return / q.motoring_work if q is not None and q.motoring_work > 0.0 else math.nan

    @property
    def residual_pct(self) -> float:
        """Residual in % of the input energy."""
        return 100.0 * self.residual / self.energy_in if self.energy_in != 0.0 else float("nan")

    @property
    def stored_energy_change(self) -> float:
        """Change of the energy stored in fluid, accumulator gas, moving mass and springs over the window [J]."""
        return sum(self.terms.get(name, 0.0) for name in STORAGE_TERMS)

    @property
    def useful_work(self) -> float:
        """Energy the load keeps, ``W_u`` [J]: its viscous and Coulomb dissipation plus positive net external work.

        Notes
        -----
        See the module docstring: kinetic and spring energy given back to the actuator is not useful work.
        """
        t = self.terms
        return t.get("load_viscous_loss", 0.0) + t.get("load_coulomb_loss", 0.0) + max(t.get("external_work", 0.0), 0.0)

    @property
    def efficiency_input(self) -> float:
        """The input of the efficiency, ``E_u = E_in + max(-W_ext, 0) + max(-dE_stored, 0)`` [J] (module docstring)."""
        drawn = max(-self.terms.get("external_work", 0.0), 0.0) + max(-self.stored_energy_change, 0.0)
        return self.energy_in + drawn

    @property
    def efficiency_pct(self) -> float:
        """``useful_work / efficiency_input`` x 100 % (thesis eq 5-4 on the useful work; in [0, 100] %).

        Notes
        -----
        The module docstring gives the definition and why it is bounded; NaN when nothing was put in.
        """
        basis = self.efficiency_input
        return 100.0 * self.useful_work / basis if basis > 0.0 else float("nan")

    @property
    def thesis_efficiency_pct(self) -> float:
        """``thesis_work / energy_in`` x 100 % (thesis eq 5-4 with eq 5-3)."""
        return 100.0 * self.thesis_work / self.energy_in if self.energy_in > 0.0 else float("nan")

    def columns(self, prefix: str = "") -> dict[str, float]:
        """Wide columns in glossary names (``{prefix}energy_in_J``, ``{prefix}<term>_J``, ...)."""
        cols = {
            f"{prefix}energy_in_J": self.energy_in,
            f"{prefix}hydraulic_energy_J": self.hydraulic_energy,
            f"{prefix}work_out_J": self.work_out,
            f"{prefix}thesis_work_J": self.thesis_work,
            f"{prefix}useful_work_J": self.useful_work,
            f"{prefix}efficiency_input_J": self.efficiency_input,
            f"{prefix}regenerated_J": self.regenerated,
            f"{prefix}efficiency_pct": self.efficiency_pct,
            f"{prefix}thesis_efficiency_pct": self.thesis_efficiency_pct,
            f"{prefix}pumping_efficiency_pct": self.pumping_efficiency_pct,
            f"{prefix}motoring_efficiency_pct": self.motoring_efficiency_pct,
        }
        q = self.quadrants if self.quadrants is not None else QuadrantEnergies(*(math.nan,) * 4)
        cols |= {f"{prefix}{name}_J": float(value) for name, value in q._asdict().items()}
        cols |= {f"{prefix}{name}_J": value for name, value in self.terms.items()}
        cols[f"{prefix}balance_residual_J"] = self.residual
        cols[f"{prefix}balance_residual_pct"] = self.residual_pct
        return cols

    def to_frame(self) -> Any:
        """The balance as a table: a row per term, ``term``, ``energy_J``, ``share_pct`` (of the input)."""
        import pandas as pd

        rows = [("energy_in", self.energy_in)]
        rows += list(self.terms.items())
        rows.append(("residual", self.residual))
        scale = 100.0 / self.energy_in if self.energy_in != 0.0 else float("nan")
        return pd.DataFrame(
            {
                "term": [r[0] for r in rows],
                "energy_J": [r[1] for r in rows],
                "share_pct": [r[1] * scale for r in rows],
            }
        )


def piston_force(cylinder: Any, pressure_a: Any, pressure_b: Any) -> Any:
    """Hydraulic force on the piston, ``P_a a_a - P_b a_b - p_amb (a_a - a_b)`` [N] (thesis eq 4-1).

    Parameters
    ----------
    cylinder : Cylinder
        Piston areas.
    pressure_a, pressure_b : array_like
        Absolute chamber pressures [Pa].

    Examples
    --------
    >>> from vdesign.hydraulics.cylinder import Cylinder
    >>> round(float(piston_force(Cylinder(283.5e-6, 283.5e-6, 0.1, 3e-5, 3e-5), 6e5, 5e5)), 2)
    28.35
    """
    return (
        pressure_a * cylinder.area_a
        - pressure_b * cylinder.area_b
        - AMBIENT_PRESSURE * (cylinder.area_a - cylinder.area_b)
    )


def _trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t))) if y.size > 1 else 0.0


def thesis_work(mass: float, acceleration: Any, velocity: Any, time: Any) -> float:
    """Thesis eq 5-3, ``W = int m |x''| d|x| = int m |a| |v| dt`` [J] (trapezoid over the samples).

    Parameters
    ----------
    mass : float
        Moved mass [kg] (thesis ch. V: 29.5 kg).
    acceleration, velocity : array_like
        Samples of the mass's acceleration [m/s^2] and velocity [m/s].
    time : array_like
        Sample times [s].

    Notes
    -----
    For ``x = A sin(w t)`` over whole cycles, ``int |sin cos| d(wt) = 2`` per cycle, so ``W = 2 m A^2 w^2``
    per cycle.

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 20001)
    >>> w = 2 * np.pi
    >>> round(thesis_work(1.0, -w**2 * np.sin(w * t), w * np.cos(w * t), t) / (2 * w**2), 6)
    1.0
    """
    a, v, tt = (np.asarray(z, dtype=float) for z in (acceleration, velocity, time))
    return _trapezoid(mass * np.abs(a) * np.abs(v), tt)


def positive_work(force: Any, velocity: Any, time: Any) -> float:
    """Positive mechanical work delivered to the load, ``int max(F v, 0) dt`` [J] (trapezoid).

    Parameters
    ----------
    force : array_like
        Force the actuator exerts on the load, positive in +x [N] (:func:`piston_force`).
    velocity : array_like
        Load velocity [m/s].
    time : array_like
        Sample times [s].

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 20001)
    >>> round(positive_work(np.sin(2 * np.pi * t), np.ones_like(t), t) * np.pi, 6)  # int max(sin, 0) = 1/pi
    1.0
    """
    f, v, tt = (np.asarray(z, dtype=float) for z in (force, velocity, time))
    return _trapezoid(np.maximum(f * v, 0.0), tt)


class QuadrantEnergies(NamedTuple):
    """Rod and input energy over a window, split by the sign of the rod power (:func:`quadrant_energies`) [J]."""

    pumping_work: float
    """``int F v dt`` where ``F v > 0``: work the actuator puts into the load."""
    pumping_input: float
    """``int w tau dt`` over the same intervals."""
    motoring_work: float
    """``-int F v dt`` where ``F v < 0`` and ``w tau < 0``: work the load puts into the motoring unit (positive)."""
    motoring_return: float
    """``-int w tau dt`` over the same intervals: energy given back to the drive (positive)."""


def quadrant_energies(rod_power: Any, input_energy: Any, time: Any) -> QuadrantEnergies:
    """Split a window into pumping and motoring intervals by the sign of the rod power (module docstring).

    Parameters
    ----------
    rod_power : array_like
        ``F v`` at the samples ``time`` [W] (one more sample than intervals).
    input_energy : array_like
        Input (shaft) energy over each interval ``[t_k, t_k+1]`` [J].
    time : array_like
        Sample times [s].

    Returns
    -------
    QuadrantEnergies
        An interval is pumping when its trapezoid rod energy is positive, motoring when that and its input energy
        are both negative; the rest (the load drives, the drive still puts power in) is neither.

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 6)
    >>> q = quadrant_energies([1.0, 1.0, 1.0, -1.0, -1.0, -1.0], [0.5, 0.5, 0.0, -0.1, 0.2], t)
    >>> [round(v, 12) for v in q]  # pumping work, its input, motoring work, its return; 3rd, 5th in neither
    [0.4, 1.0, 0.2, 0.1]
    """
    p, e, tt = (np.asarray(z, dtype=float) for z in (rod_power, input_energy, time))
    rod = 0.5 * (p[1:] + p[:-1]) * np.diff(tt)
    if rod.shape != e.shape:
        raise ValueError(f"quadrant_energies: {rod.size} intervals of rod power, {e.size} of input energy")
    out, back = rod > 0.0, (rod < 0.0) & (e < 0.0)
    return QuadrantEnergies(
        float(np.sum(rod[out])), float(np.sum(e[out])), float(-np.sum(rod[back])), float(-np.sum(e[back]))
    )


def energy_balance(result: Any, start: float | None = None) -> EnergyBalance:
    """Input energy, work out and the balance of a :class:`vdesign.simulation.SimulationResult`.

    Parameters
    ----------
    result : SimulationResult
        A run of the pump- or valve-controlled plant (its ``params`` must be set, as :func:`simulate` does).
    start : float, optional
        Window start [s], rounded down to a sample; default the run's start. The window ends at the end of the
        run.

    Returns
    -------
    EnergyBalance

    Raises
    ------
    ValueError
        For a plant without an energy model (no shaft quadrature).
    """
    name = result.plant_name
    key = _INPUT.get(name)
    if key is None or key not in result.energy or result.params is None:
        raise VdesignError(f"no energy model for the {name or 'unnamed'!r} plant (it needs a shaft power term)")
    t = result.time
    k0 = int(np.searchsorted(t, start - 1e-12)) if start is not None else 0
    k0 = min(max(k0, 0), max(t.size - 1, 0))
    p = result.params
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    t_end = float(t[-1]) + dt

    def total(names: tuple[str, ...]) -> float:
        return float(sum(np.sum(result.energy[n][k0:]) for n in names if n in result.energy))

    terms = {term: total(names) for term, names in BALANCE_TERMS.items()}
    iv = result.state_names.index("velocity")
    v0 = float(result.states[k0, iv])
    v1 = float(result.final_state[iv])
    terms["kinetic_energy_change"] = 0.5 * p.load.mass * (v1 * v1 - v0 * v0)
    energy_in = total((key, *_EXTRA_INPUT))
    regenerated = float(-np.sum(np.minimum(result.energy[key][k0:], 0.0)))
    hydraulic = total(("pump_hydraulic",))
    out = result.outputs
    tt = np.append(t[k0:], t_end)
    vel = np.append(out["velocity"][k0:], v1)
    force = piston_force(p.cylinder, out["pressure_a"], out["pressure_b"])[k0:]
    ip_a, ip_b = result.state_names.index("pressure_a"), result.state_names.index("pressure_b")
    f_end = piston_force(p.cylinder, result.final_state[ip_a], result.final_state[ip_b])
    force = np.append(force, f_end)
    acc = out["acceleration"][k0:]
    work = positive_work(force, vel, tt)
    shaft = sum(result.energy[n][k0:] for n in (key, *_EXTRA_INPUT) if n in result.energy)
    quadrants = quadrant_energies(force * vel, shaft, tt)
    tw = thesis_work(p.load.mass, acc, vel[:-1], tt[:-1])
    residual = energy_in - sum(terms.values())
    return EnergyBalance(
        system=name,
        start=float(t[k0]) if t.size else 0.0,
        end=t_end,
        energy_in=energy_in,
        hydraulic_energy=hydraulic,
        work_out=work,
        thesis_work=tw,
        terms=terms,
        residual=residual,
        regenerated=regenerated,
        quadrants=quadrants,
    )


_NAN_SUMMARY = {
    "energy_in_J": math.nan,
    "work_out_J": math.nan,
    "useful_work_J": math.nan,
    "thesis_work_J": math.nan,
    "efficiency_pct": math.nan,
    "thesis_efficiency_pct": math.nan,
    "balance_residual_pct": math.nan,
}


def summary_numbers(result: Any, start: float | None = None) -> dict[str, float]:
    """The energy fields of :class:`vdesign.simulation.TrackingSummary` (NaN without an energy model or run)."""
    if not result.ok or _INPUT.get(result.plant_name) not in result.energy or result.params is None:
        return dict(_NAN_SUMMARY)
    bal = energy_balance(result, start)
    return {
        "energy_in_J": bal.energy_in,
        "work_out_J": bal.work_out,
        "useful_work_J": bal.useful_work,
        "thesis_work_J": bal.thesis_work,
        "efficiency_pct": bal.efficiency_pct,
        "thesis_efficiency_pct": bal.thesis_efficiency_pct,
        "balance_residual_pct": bal.residual_pct,
    }


def energy_summary(result: Any, study: Any = None) -> dict[str, float]:
    """Energy in, work out, efficiency and balance residual of a run, for ``vdesign simulate``.

    Parameters
    ----------
    result : SimulationResult
        The run.
    study : Study, optional
        Its study; the window starts at ``[simulation] metrics_start`` (default the run's own).

    Returns
    -------
    dict
        ``energy_in_J``, ``work_out_J``, ``useful_work_J``, ``thesis_work_J``, ``efficiency_pct``,
        ``thesis_efficiency_pct``, ``balance_residual_pct`` (NaN when the plant has no energy model or the run did
        not complete).
    """
    start = study.simulation.metrics_start if study is not None else result.metrics_start
    return summary_numbers(result, start)
