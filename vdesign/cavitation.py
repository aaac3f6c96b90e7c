"""Cavitation of a run: which chamber reached the vapour pressure, when, for how long, and what to change.

A chamber counts as cavitating in a sample when its absolute pressure is within :data:`CAVITATION_BAND` of the
fluid's vapour pressure (the fluid column has broken and the cylinder no longer follows the pump).
:func:`diagnose` reads a :class:`vdesign.simulation.SimulationResult` of the pump-controlled plant and returns a
:class:`CavitationReport`: the share of samples over the whole run and over the metrics window, for each
chamber its first time and total duration, and the least charge pressure for the run's own duty, computed with
:func:`vdesign.hydraulics.circuit.required_charge_pressure` (the rule of the design constraint) from the
reference's load demand ``m x_d'' + F_load(x_d, x_d')`` (:func:`vdesign.plants.valve_cylinder.load_demand`).

Examples
--------
>>> from vdesign.assemble import setup_from_study
>>> from vdesign.simulation import simulate
>>> from vdesign.study import parse_study
>>> table_i = {"speed": "1750 rpm", "stator_radius": "17 mm", "rotor_radius": "16 mm", "vane_width": "3.3 mm",
...            "depth": "16 mm", "vane_count": 4, "max_offset": "0.7 mm"}  # the thesis pump
>>> rig = {"pump": table_i, "fluid": {"preset": "water"}, "load": {"mass": "10 kg", "viscous": "400 N*s/m"},
...        "cylinder": {"bore": "19.05 mm", "stroke": "101.6 mm", "precharge": "1.2 bar"},  # thesis rig
...        "trajectory": {"amplitude": "20 mm", "frequency": "1 Hz", "duration": "1.5 s"}}
>>> report = diagnose(simulate(setup_from_study(parse_study(rig, name="doc"))))
>>> report.cavitated, report.required_charge > 1.2e5
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["CAVITATION_BAND", "ChamberCavitation", "CavitationReport", "diagnose"]

#: A chamber within this of the vapour pressure counts as cavitating [Pa] (0.1 bar).
CAVITATION_BAND = 1.0e4


@dataclass(frozen=True)
class ChamberCavitation:
    """One chamber's cavitation: ``first`` time [s] it reached the band, total ``duration`` [s] in it."""

    chamber: str
    first: float
    duration: float


@dataclass(frozen=True)
class CavitationReport:
    """Cavitation of one run.

    Attributes
    ----------
    run_pct, window_pct : float
        Samples with a chamber at the vapour pressure, over the whole run and from ``metrics_start`` [%].
    chambers : tuple of ChamberCavitation
        The chambers that reached it (A: cap side, B: rod side).
    charge_pressure : float
        The run's charge (precharge) pressure [Pa].
    required_charge : float
        Least charge for the run's duty (NaN when it cannot be computed) [Pa].
    """

    run_pct: float
    window_pct: float
    chambers: tuple[ChamberCavitation, ...] = field(default_factory=tuple)
    charge_pressure: float = float("nan")
    required_charge: float = float("nan")
    lowest: float = float("nan")
    vapour_pressure: float = float("nan")

    @property
    def cavitated(self) -> bool:
        """True when a chamber reached the vapour pressure."""
        return bool(self.chambers)

    def message(self) -> str:
        """One line: which chamber, when, how long, and the charge to set (empty when none cavitated)."""
        if not self.chambers:
            return ""
        parts = [
            f"chamber {c.chamber} reached the vapour pressure at t = {c.first:.3f} s for {c.duration:.3f} s in total"
            for c in self.chambers
        ]
        text = "; ".join(parts) + f" ({self.run_pct:.3g} % of the run, {self.window_pct:.3g} % of the metrics window)"
        if not np.isfinite(self.required_charge):
            pass  # not the pump circuit's charge (a valve-controlled plant)
        elif self.required_charge > self.charge_pressure:
            need = np.ceil(self.required_charge / 1e4) / 10.0
            text += f": raise [circuit] charge_pressure to at least {need:.1f} bar (absolute; now "
            text += f"{self.charge_pressure / 1e5:.3g} bar)"
        else:
            text += ": the charge covers the duty's steady load, so the start or the controller's transient drew the "
            text += "low side down (fade the reference in with [trajectory] rise_time, or soften the gains)"
        if self.lowest < self.vapour_pressure - CAVITATION_BAND:
            text += (
                f"; the integrator stepped below the vapour pressure (to {self.lowest / 1e5:.3g} bar): the explicit "
                'RK4 cannot follow the cavitation knee, use [simulation] integrator = "cvodes"'
            )
        return text


def _stretches(mask: np.ndarray, t: np.ndarray, dt: float) -> tuple[float, float]:
    """First time and total duration of ``mask`` (True samples, each lasting ``dt``)."""
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]), float(idx.size * dt)


def diagnose(result: Any) -> CavitationReport:
    """Cavitation of a run of the pump-controlled plant (zeros for a plant without chamber pressures).

    Parameters
    ----------
    result : SimulationResult
        The run (its ``params`` set, as :func:`vdesign.simulation.simulate` does).

    Returns
    -------
    CavitationReport
    """
    p = result.params
    vapour = getattr(p, "vapour_pressure", None)
    out = result.outputs
    if vapour is None or "pressure_a" not in out or result.time.size == 0:
        return CavitationReport(0.0, 0.0)
    t = np.asarray(result.time, dtype=float)
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    pa, pb = np.asarray(out["pressure_a"]), np.asarray(out["pressure_b"])
    done = np.isfinite(pa) & np.isfinite(pb)
    cav_a = done & (pa < vapour + CAVITATION_BAND)
    cav_b = done & (pb < vapour + CAVITATION_BAND)
    either = cav_a | cav_b
    window = t >= result.metrics_start
    run_pct = float(np.mean(either[done]) * 100.0) if done.any() else 0.0
    window_pct = float(np.mean(either[window & done]) * 100.0) if (window & done).any() else 0.0
    chambers = tuple(
        ChamberCavitation(name, *_stretches(mask, t, dt)) for name, mask in (("A", cav_a), ("B", cav_b)) if mask.any()
    )
    precharge = getattr(p, "precharge", None)
    charge = float(precharge) if precharge is not None else float("nan")
    pumped = result.plant_name == "pump-cylinder"  # the [circuit] charge is the pump circuit's
    required = _required_charge(result) if chambers and pumped else float("nan")
    lowest = float(min(np.min(pa[done]), np.min(pb[done]))) if done.any() else float("nan")
    return CavitationReport(run_pct, window_pct, chambers, charge, required, lowest, float(vapour))


def _required_charge(result: Any) -> float:
    """:func:`vdesign.hydraulics.circuit.required_charge_pressure` for the run's reference and circuit [Pa]."""
    from vdesign.hydraulics.circuit import CircuitSpec, required_charge_pressure
    from vdesign.plants.valve_cylinder import load_demand

    p = result.params
    cyl = getattr(p, "cylinder", None)
    load = getattr(p, "load", None)
    if cyl is None or load is None:
        return float("nan")
    ref = result.reference
    force = np.asarray(load_demand(load, ref.position, ref.velocity, ref.acceleration, result.time), dtype=float)
    circuit = getattr(p, "circuit", None)
    if circuit is None:
        spec = CircuitSpec(kind="closed")
    else:
        valve, acc = circuit.valve, circuit.accumulator
        spec = CircuitSpec(
            kind=circuit.kind,
            supply="accumulator" if acc is not None else ("charge-pump" if circuit.kind != "closed" else None),
            cracking_pressure=valve.cracking_pressure if valve is not None else 0.0,
            flow_coefficient=valve.flow_coefficient if valve is not None else None,
            pilot_ratio=valve.pilot_ratio if valve is not None and valve.pilot_ratio > 0 else 3.0,
            accumulator_volume=acc.volume if acc is not None else None,
            accumulator_precharge=acc.precharge if acc is not None else None,
            polytropic_exponent=acc.polytropic_exponent if acc is not None else 1.4,
        )
    excursion = float(np.max(np.abs(ref.position - p.initial_position)))
    if not excursion > 0.0:
        return float("nan")
    from vdesign.hydraulics.circuit import GAS_RELEASE_MARGIN

    margin = GAS_RELEASE_MARGIN if circuit is None else circuit.margin
    return float(
        required_charge_pressure(
            spec,
            vapour_pressure=p.vapour_pressure,
            margin=margin,
            area_a=cyl.area_a,
            area_b=cyl.area_b,
            side_volume=0.5 * (cyl.volume_a0 + cyl.volume_b0),
            amplitude=excursion,
            peak_push=max(float(np.max(force, initial=0.0)), 0.0),
            peak_pull=max(float(-np.min(force, initial=0.0)), 0.0),
            peak_velocity=float(np.max(np.abs(ref.velocity))),
            bulk_modulus=p.bulk_modulus,
            stroke=cyl.stroke,
        )
    )
