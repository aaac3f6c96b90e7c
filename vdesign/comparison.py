"""Efficiency sweep: the pump-controlled actuator against its valve-controlled baseline (thesis ch. V, Fig 5-3).

For each frequency of ``[efficiency] frequencies`` (thesis: 0.5, 1, 1.5, 2 Hz; by default
:data:`vdesign.study.FREQUENCY_SPREAD` times the duty frequency, :func:`vdesign.study.efficiency_frequencies`)
both systems track the same sine, ``x = A sin(2 pi f t)`` (``A`` from ``[trajectory] amplitude``), with the
same cylinder and a load of ``[efficiency] mass`` (thesis: 29.5 kg; by default ``[load] mass``), faded in over
one warm-up period (C3 envelope, :mod:`vdesign.trajectory`) and then ``[efficiency] cycles`` cycles; energies
are taken over the cycles after the warm-up
(:func:`vdesign.energy.energy_balance`).

- pump: the study's pump-controlled plant and controller (:func:`vdesign.assemble.setup_from_study`), input
  energy the vane pump's shaft energy (thesis eqs 5-1, 5-2);
- valve: the same cylinder and load behind a 4-way valve and a supply (:func:`vdesign.assemble.valve_plant_from_study`).
  Like the pump, it is one piece of hardware for the whole sweep: unless the study fixes them, valve rating,
  supply pressure and supply pump flow are sized once for the duty cycles of all frequencies together (the most
  demanding one sets them). Its supply pump pays the same loss models as the vane pump (leakage, drag,
  friction: :func:`vdesign.assemble.supply_pump_losses`) unless ``[supply] losses = "efficiency"``. It runs the
  study's controller type tuned to *its own* plant (``tuning = "auto"`` on the valve plant: for SMC
  :class:`vdesign.control.valve_flow.ValveFlowSMC` on the valve's own model, each metering edge at its pressures
  so that a single-rod cylinder's cap and annulus flows are each right, ``lambda`` bounded by the spool or, when
  the hydraulics are faster than the spool, by the spool and ``w_h/3``), not the pump loop's gains.

- load-sensing valve (``ls_`` columns): the same valve behind a load-sensing pump whose outlet follows the
  highest load pressure plus a margin (:func:`vdesign.assemble.load_sensing_twin`, ``"load-sensing"`` of
  :mod:`vdesign.hydraulics.supply`; margin ``[supply] ls_margin`` or the rule of
  :func:`vdesign.plants.valve_cylinder.size_load_sensing`), its controller tuned to it as well. The
  fixed-pressure supply is the valve circuit's worst case; load sensing is what the pump-controlled literature
  compares against. ``valve_savings_pct`` and ``ls_savings_pct`` are ``1 - E_pump/E_valve``.

The valve is sized for flow (duty and compression flow + 10 %) and for speed: its natural frequency at least
:data:`vdesign.plants.valve_cylinder.VALVE_BANDWIDTH_RATIO` times the actuator's hydraulic natural frequency
(:func:`vdesign.plants.valve_cylinder.size_baseline`), since a slow spool, not a small one, is what kept the
valve loop from tracking; ``valve_sizing`` states both baselines.

Beside the efficiency, per system: the four-quadrant efficiencies (``pumping_efficiency_pct``,
``motoring_efficiency_pct``, :mod:`vdesign.energy`) and the input energy and useful work per period of the
measured window (``energy_per_cycle_J``, ``useful_work_per_cycle_J``).

All efficiencies (``pump_efficiency_pct``, ``valve_efficiency_pct``, ``ls_efficiency_pct``) are one definition,
:attr:`vdesign.energy.EnergyBalance.efficiency_pct`: the energy the load keeps (its viscous and Coulomb
dissipation, positive external work) over the net input energy plus any energy the window drew from storage, in
[0, 100] % on any duty; kinetic energy the mass takes and gives back is not useful work (``work_out_J``, the
positive rod work, counts it and is reported for reference only).

Energies are compared only where both loops track within the study's tracking limit (``[design]
tracking_error_limit``, 10 % without ``[design]``): ``compared``, ``valve_over_pump_energy_pct`` and a one-line
``comparison`` per frequency say which loop does not track when they are not. Every balance term of both circuits
is a column (``pump_<term>_J`` and ``valve_<term>_J``, the same names: ``leakage_loss``, ``pump_drag_loss``,
``pump_friction_loss`` are each circuit's own pump), NaN for a run that did not complete.

A valve or supply that cannot drive the duty is reported as such (``valve_status`` =
``"supply-pressure-too-low"`` or ``"valve-too-small"``, from
:func:`vdesign.plants.valve_cylinder.check_drive` with the compression flow), and the run is still made.

Examples
--------
>>> from vdesign.study import parse_study
>>> table_i = {"speed": "1750 rpm", "stator_radius": "17 mm", "rotor_radius": "16 mm", "vane_width": "3.3 mm",
...            "depth": "16 mm", "vane_count": 4, "max_offset": "0.7 mm"}  # the thesis pump
>>> rig = {"pump": table_i, "fluid": {"preset": "water"}, "cylinder": {"bore": "19.05 mm", "stroke": "101.6 mm"},
...        "load": {"mass": "10 kg", "viscous": "400 N*s/m"},  # the thesis rig (chapter II, Table II)
...        "controller": {"type": "smc", "lambda": "19.5 1/s", "gain": "2e7 mm/s^3"}}  # Table III
>>> rig["fluid"] |= {"effective_bulk_modulus": "700 kPa"}  # thesis Table II
>>> rig["cylinder"] |= {"precharge": "5 bar"}
>>> chapter_v = {"cycles": 1, "frequencies": ["0.5 Hz", "1 Hz", "1.5 Hz", "2 Hz"], "mass": "29.5 kg"}
>>> duty = {"amplitude": "5 mm", "frequency": "1 Hz", "duration": "5 s"}
>>> study = parse_study(rig | {"trajectory": duty, "efficiency": chapter_v}, name="doc")
>>> res = run_efficiency(study)
>>> row = res.to_frame().iloc[0]
>>> row.pump_status, row.valve_status
('ok', 'ok')
>>> list(res.to_frame().frequency_Hz)  # thesis ch. V
[0.5, 1.0, 1.5, 2.0]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from vdesign import glossary
from vdesign.display import Displayed
from vdesign.energy import BALANCE_TERMS, EnergyBalance, energy_balance, energy_summary
from vdesign.errors import VdesignWarning
from vdesign.simulation import SimulationResult, TrackingSummary
from vdesign.study import StudyError

__all__ = ["EfficiencyPoint", "EfficiencyResult", "run_efficiency", "efficiency_studies", "energy_summary"]

#: Tracking error above which a completed run is flagged [% of the amplitude]; the default of ``[design]
#: tracking_error_limit`` (10 %) when the study has no ``[design]``.
TRACKING_LIMIT_PCT = 10.0


@dataclass(frozen=True)
class EfficiencyPoint:
    """Both systems at one frequency.

    Attributes
    ----------
    frequency : float
        Sine frequency [Hz].
    amplitude : float
        Sine amplitude [m].
    pump, valve : EnergyBalance or None
        Energy of each run over the measured cycles (None when the run did not complete).
    pump_tracking, valve_tracking : TrackingSummary
        Tracking of each run over the measured cycles.
    pump_status, valve_status : str
        ``"ok"``; the simulation status when a run failed; ``"tracking"`` (error above the limit) or
        ``"stator-saturated"`` (the pump could not deliver the flow); for the valve ``"valve-saturated"`` (error
        above the limit with the spool at full stroke: the valve and supply lack the authority in transients the
        steady drive check does not see) or ``"supply-pressure-too-low"`` / ``"valve-too-small"`` from the
        drive check.
    pump_message, valve_message : str
        One line each.
    drive : DriveCheck
        The valve and supply against the duty.
    in_envelope : bool
        The frequency is at or below the duty's.
    ls, ls_tracking, ls_status, ls_message
        The load-sensing valve loop's energy, tracking, status (as ``valve_status``, without the drive check)
        and line.
    """

    frequency: float
    amplitude: float
    pump: EnergyBalance | None
    valve: EnergyBalance | None
    pump_tracking: TrackingSummary
    valve_tracking: TrackingSummary
    pump_status: str
    valve_status: str
    pump_message: str
    valve_message: str
    drive: Any
    in_envelope: bool = True
    ls: EnergyBalance | None = None
    ls_tracking: TrackingSummary | None = None
    ls_status: str = "not run"
    ls_message: str = ""

    @property
    def ls_compared(self) -> bool:
        """The pump loop and the load-sensing valve loop both completed and track within the limit."""
        return self.pump_status == "ok" and self.ls_status == "ok" and None not in (self.pump, self.ls)

    @property
    def compared(self) -> bool:
        """Both loops completed and track within the limit (status ``"ok"``): only then are energies compared."""
        return self.pump_status == "ok" and self.valve_status == "ok" and None not in (self.pump, self.valve)

    @property
    def comparison(self) -> str:
        """One line: the energy ratio, or which loop does not track and why the energies are not compared."""
        if self.compared:
            assert self.pump is not None and self.valve is not None
            return (f"both track: the valve circuit takes {self.valve.energy_in / self.pump.energy_in:.3g} x the "
                    f"pump circuit's input energy")  # fmt: skip
        failed = [f"{name} loop {status} ({message})" for name, status, message in (
            ("pump", self.pump_status, self.pump_message), ("valve", self.valve_status, self.valve_message))
            if status != "ok"]  # fmt: skip
        outside = "" if self.in_envelope else "above the duty frequency the pump was sized for; "
        return f"not compared: {outside}" + "; ".join(failed)


@dataclass(frozen=True, repr=False)
class EfficiencyResult(Displayed):
    """The efficiency sweep of a study (:func:`run_efficiency`).

    Attributes
    ----------
    name : str
        Study name.
    mass : float
        Load mass of the sweep [kg].
    points : tuple of EfficiencyPoint
        One per frequency, in the study's order.
    valve_sizing : str
        One line: how the valve baselines were sized.
    ls_margin, ls_max_pressure : float
        The load-sensing supply's margin and its compensator's pressure above tank [Pa].
    warnings : tuple of VdesignWarning
        The run's diagnostics (:mod:`vdesign.diagnostics`), as the CLI prints them after ``warning:``.
    defaults_used : tuple of str
        The stated-rule defaults the run took (``key = value unit (rule)``).
    """

    name: str
    mass: float
    points: tuple[EfficiencyPoint, ...]
    valve_sizing: str = ""
    ls_margin: float = math.nan
    ls_max_pressure: float = math.nan

    warnings: tuple[VdesignWarning, ...] = ()
    defaults_used: tuple[str, ...] = ()

    def _display_items(self) -> dict[str, Any]:
        return {"study": self.name, "mass_kg": self.mass, "frequencies": len(self.points), "ok": self.ok}

    @property
    def status(self) -> str:
        """``"ok"`` when every run of the three systems inside the design's envelope is ok, else ``"partial"``; a
        frequency above the duty's is reported, not failed (the pump was not sized for it)."""
        ok = all(p.pump_status == p.valve_status == p.ls_status == "ok" for p in self.points if p.in_envelope)
        return "ok" if ok else "partial"

    @property
    def ok(self) -> bool:
        """True when every run is ok."""
        return self.status == "ok"

    def to_frame(self) -> Any:
        """One row per frequency (glossary columns; ``pump_``/``valve_`` prefixes per system)."""
        import pandas as pd

        rows = []
        for pt in self.points:
            row: dict[str, Any] = {"frequency_Hz": pt.frequency, "amplitude_mm": glossary.to_unit(pt.amplitude, "_mm")}
            row["pump_efficiency_pct"] = _get(pt.pump, "efficiency_pct")
            row["valve_efficiency_pct"] = _get(pt.valve, "efficiency_pct")
            row["ls_efficiency_pct"] = _get(pt.ls, "efficiency_pct")
            # four-quadrant efficiencies and energy per cycle (vdesign.energy)
            for prefix, bal in (("pump_", pt.pump), ("valve_", pt.valve), ("ls_", pt.ls)):
                row[f"{prefix}pumping_efficiency_pct"] = _get(bal, "pumping_efficiency_pct")
                row[f"{prefix}motoring_efficiency_pct"] = _get(bal, "motoring_efficiency_pct")
                cycles = _cycles(bal, pt.frequency)
                row[f"{prefix}energy_per_cycle_J"] = _get(bal, "energy_in") / cycles
                row[f"{prefix}useful_work_per_cycle_J"] = _get(bal, "useful_work") / cycles
            row["valve_savings_pct"] = _savings(pt.pump, pt.valve, pt.compared)
            row["ls_savings_pct"] = _savings(pt.pump, pt.ls, pt.ls_compared)
            row["pump_thesis_efficiency_pct"] = _get(pt.pump, "thesis_efficiency_pct")
            row["valve_thesis_efficiency_pct"] = _get(pt.valve, "thesis_efficiency_pct")
            row["pump_energy_in_J"] = _get(pt.pump, "energy_in")
            row["valve_energy_in_J"] = _get(pt.valve, "energy_in")
            row["work_out_J"] = _get(pt.pump, "work_out")
            row["thesis_work_J"] = _get(pt.pump, "thesis_work")
            row["valve_work_out_J"] = _get(pt.valve, "work_out")
            row["valve_thesis_work_J"] = _get(pt.valve, "thesis_work")
            # every loss of both circuits side by side (NaN for a run that did not complete)
            for prefix, bal in (("pump_", pt.pump), ("valve_", pt.valve), ("ls_", pt.ls)):
                cols = (bal if bal is not None else _EMPTY).columns(prefix)
                row |= {k: (v if bal is not None else math.nan) for k, v in cols.items() if k not in row}
            # energies are compared only where both loops track within the limit
            ratio = pt.valve.energy_in / pt.pump.energy_in if pt.compared and pt.pump and pt.valve else math.nan
            row["compared"] = pt.compared
            row["valve_over_pump_energy_pct"] = glossary.to_unit(ratio, "_pct")
            row["comparison"] = pt.comparison
            row["pump_rms_error_pct"] = pt.pump_tracking.rms_error_pct
            row["valve_rms_error_pct"] = pt.valve_tracking.rms_error_pct
            row["pump_peak_offset_mm"] = pt.pump_tracking.max_offset_mm
            row["pump_saturated_pct"] = pt.pump_tracking.saturated_pct
            row["valve_saturated_pct"] = pt.valve_tracking.saturated_pct
            row["ls_rms_error_pct"] = pt.ls_tracking.rms_error_pct if pt.ls_tracking is not None else math.nan
            row["ls_saturated_pct"] = pt.ls_tracking.saturated_pct if pt.ls_tracking is not None else math.nan
            row["ls_compared"] = pt.ls_compared
            row |= glossary.to_columns(
                {
                    "ls_margin_bar": self.ls_margin,
                    "ls_max_supply_bar": self.ls_max_pressure,
                    "supply_bar": pt.drive.available_pressure,
                    "needed_supply_bar": pt.drive.needed_pressure,
                    "rated_flow_L_min": pt.drive.rated_flow,
                    "needed_rated_flow_L_min": pt.drive.needed_rated_flow,
                }
            )
            row["in_envelope"] = pt.in_envelope
            row["valve_sizing"] = self.valve_sizing
            row["pump_status"] = pt.pump_status
            row["valve_status"] = pt.valve_status
            row["pump_message"] = pt.pump_message
            row["valve_message"] = pt.valve_message
            row["ls_status"] = pt.ls_status
            row["ls_message"] = pt.ls_message
            rows.append(row)
        return pd.DataFrame(rows)

    def plot(self, path: Any) -> None:
        """Efficiency versus frequency, both systems, both work definitions (thesis Fig 5-3), saved to ``path``."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        frame = self.to_frame()
        fig, ax = plt.subplots(figsize=(7, 4.5))
        # runs that are not ok (no tracking, a drive that cannot do the duty) are hollow markers off the lines:
        # their numbers are not a comparison
        for system, marker, color, name in (
            ("pump", "o", "C0", "pump-controlled"),
            ("valve", "s", "C3", "valve-controlled"),
            ("ls", "^", "C2", "valve, load-sensing"),
        ):
            ok = frame[f"{system}_status"] == "ok"
            good, bad = frame[ok], frame[~ok]
            ax.plot(
                good.frequency_Hz,
                good[f"{system}_efficiency_pct"],
                f"{marker}-",
                color=color,
                label=f"{name}, useful work",
            )
            ax.plot(good.frequency_Hz, good[f"{system}_thesis_efficiency_pct"], f"{marker}--", color=color, alpha=0.6,
                    label=f"{name}, thesis eq 5-3")  # fmt: skip
            if not bad.empty:
                ax.plot(bad.frequency_Hz, bad[f"{system}_efficiency_pct"], marker, mfc="none", color=color,
                        label=f"{name}: run not ok ({', '.join(sorted(set(bad[f'{system}_status'])))})")  # fmt: skip
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("efficiency [%]")
        ax.set_ylim(bottom=0.0)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"{self.name}: efficiency, {self.mass:g} kg")
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)


#: A balance with every term, for the column names of a run that did not complete.
_EMPTY = EnergyBalance("none", 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, terms=dict.fromkeys(BALANCE_TERMS, 0.0))


def _get(bal: EnergyBalance | None, name: str) -> float:
    return float(getattr(bal, name)) if bal is not None else math.nan


def _cycles(bal: EnergyBalance | None, frequency: float) -> float:
    """Periods in the balance's window [-] (NaN without a balance)."""
    return (bal.end - bal.start) * frequency if bal is not None else math.nan


def _savings(pump: EnergyBalance | None, valve: EnergyBalance | None, compared: bool) -> float:
    """``1 - E_pump / E_valve`` [%]: input energy the pump-controlled system saves against a valve system."""
    if not compared or pump is None or valve is None or not valve.energy_in > 0.0:
        return math.nan
    return 100.0 * (1.0 - pump.energy_in / valve.energy_in)


def efficiency_studies(study: Any, frequency: float) -> tuple[Any, Any]:
    """The pump-controlled and valve-controlled studies of one sweep point (sine, efficiency mass, windows).

    Parameters
    ----------
    study : Study
        The efficiency study.
    frequency : float
        Sine frequency [Hz].

    Returns
    -------
    (Study, Study)
        Copies of ``study`` with ``[trajectory]`` a sine at ``frequency`` over ``1 + cycles`` periods,
        ``[load] mass`` from ``[efficiency] mass`` (:func:`vdesign.study.efficiency_mass`), the sine faded in
        over the warm-up period (``[trajectory]
        rise_time``, default one period) and ``[simulation] metrics_start`` after it, and ``[plant] type``
        ``"pump-cylinder"`` and ``"valve-cylinder"``; the valve study's controller has the study's type and model
        values but ``tuning = "auto"`` and no gains: it is tuned to the valve plant
        (:func:`vdesign.assemble.auto_gains`).
    """
    from vdesign.study import efficiency_mass

    eff = study.efficiency
    period = 1.0 / frequency
    # the warm-up cycle fades the sine in (C3 envelope, vdesign.trajectory) unless the study sets a rise time
    rise = study.trajectory.rise_time if study.trajectory.rise_time > 0.0 else period
    warm_up = max(period, rise)
    traj = study.trajectory.model_copy(
        update={
            "type": "sine",
            "frequency": frequency,
            "duration": warm_up + eff.cycles * period,
            "start": 0.0,
            "rise_time": rise,
        }  # fmt: skip
    )
    common = {
        "trajectory": traj,
        "load": study.load.model_copy(update={"mass": efficiency_mass(study)}),
        "simulation": study.simulation.model_copy(update={"metrics_start": warm_up}),
    }
    pump = study.model_copy(update=common | {"plant": study.plant.model_copy(update={"type": "pump-cylinder"})})
    # the valve loop is tuned to its own plant: the study's gains are the pump loop's
    ctl = study.controller
    valve_ctl = ctl if ctl.type == "lqg" else ctl.model_copy(update=dict.fromkeys(_GAINS) | {"tuning": "auto"})
    valve = study.model_copy(
        update=common | {"plant": study.plant.model_copy(update={"type": "valve-cylinder"}), "controller": valve_ctl}
    )
    return pump, valve


#: ``[controller]`` gain fields the valve loop does not inherit from the pump loop (tuned to the valve plant).
_GAINS = ("kp", "ki", "kd", "model_gain", "model_pole", "model_delay", "lambda_", "gain", "boundary_layer")


def _tracking_status(
    summary: TrackingSummary, result: SimulationResult, limit_pct: float, pump: bool
) -> tuple[str, str]:
    if not result.ok:
        return result.status, result.message
    text = f"rms error {summary.rms_error_pct:.3g} % of the amplitude, command saturated {summary.saturated_pct:.3g} %"
    if summary.rms_error_pct > limit_pct:
        if pump and summary.saturated_pct > 0.0:
            return "stator-saturated", f"the pump cannot deliver the flow: {text}"
        if summary.saturated_pct > 0.0:
            return "valve-saturated", f"the valve at full stroke cannot meter the flow: {text}"
        return "tracking", f"tracking error above {limit_pct:g} %: {text}"
    return "ok", text


def run_efficiency(study: Any) -> EfficiencyResult:
    """Both systems at every frequency of ``[efficiency] frequencies`` (module docstring).

    Parameters
    ----------
    study : Study
        A pump-controlled study (vane pump); its ``[valve]`` and ``[supply]`` describe the baseline.

    Returns
    -------
    EfficiencyResult

    Raises
    ------
    vdesign.study.StudyError
        When a system cannot be built from the study (one line naming the key).
    """
    import numpy as np

    from vdesign.assemble import (
        check_sampling,
        controller_from_study,
        duty_cycle,
        load_sensing_twin,
        setup_from_study,
        valve_plant_from_study,
    )
    from vdesign.plants.valve_cylinder import check_drive
    from vdesign.simulation import simulate
    from vdesign.study import duty_frequency, efficiency_frequencies, efficiency_mass

    duty = duty_frequency(study)
    limit_pct = 100.0 * study.design.tracking_error_limit if study.design is not None else TRACKING_LIMIT_PCT
    frequencies = efficiency_frequencies(study)
    for i, f in enumerate(frequencies):  # before any run: every frequency the rate can sample
        check_sampling(f, study.simulation.control_rate, f"efficiency.frequencies[{i}]")
    pairs = [efficiency_studies(study, f) for f in frequencies]
    duties = [duty_cycle(valve_study) for _, valve_study in pairs]
    union = (
        np.concatenate([d[0] for d in duties]),
        np.concatenate([d[1] for d in duties]),
        np.concatenate([d[2] for d in duties]),
    )
    fixed_study = pairs[0][1]
    if study.supply is not None and study.supply.model == "load-sensing":  # the fixed baseline stays fixed
        fixed_study = fixed_study.model_copy(update={"supply": study.supply.model_copy(update={"model": "ideal"})})
    vp = valve_plant_from_study(fixed_study, duty=union)  # one valve and supply for the sweep
    # the load-sensing baseline: the same valve behind a load-sensing pump (its own controller tuning)
    try:
        ls_vp, ls_failure = load_sensing_twin(pairs[0][1], vp, union), ""
    except StudyError as exc:  # e.g. a valve too small for any margin: reported beside the other two, not raised
        ls_vp, ls_failure = None, str(exc)
    points = []
    for frequency, (pump_study, valve_study), (force, vel, rate) in zip(frequencies, pairs, duties, strict=True):
        start = pump_study.simulation.metrics_start
        pump_run = simulate(setup_from_study(pump_study))
        base = setup_from_study(valve_study)
        valve_setup = replace(base, params=vp, controller=controller_from_study(valve_study, base.plant, vp))
        valve_run = simulate(valve_setup)
        ls_run, ls_sum, ls_status, ls_message = None, None, "not-built", ls_failure
        if ls_vp is not None:
            ls_setup = replace(base, params=ls_vp, controller=controller_from_study(valve_study, base.plant, ls_vp))
            ls_run = simulate(ls_setup)
            ls_sum = ls_run.summary()
            ls_status, ls_message = _tracking_status(ls_sum, ls_run, limit_pct, pump=False)
        drive = check_drive(
            force, vel, vp.cylinder, vp.valve, vp.supply, vp.density, force_rate=rate, bulk_modulus=vp.bulk_modulus
        )
        pump_sum, valve_sum = pump_run.summary(), valve_run.summary()
        pump_status, pump_message = _tracking_status(pump_sum, pump_run, limit_pct, pump=True)
        valve_status, valve_message = _tracking_status(valve_sum, valve_run, limit_pct, pump=False)
        if not drive.ok:
            valve_status, valve_message = drive.status, f"{drive.message}; {valve_message}"
        points.append(
            EfficiencyPoint(
                frequency=float(frequency),
                amplitude=float(pump_study.trajectory.amplitude),
                pump=energy_balance(pump_run, start) if pump_run.ok else None,
                valve=energy_balance(valve_run, start) if valve_run.ok else None,
                pump_tracking=pump_sum,
                valve_tracking=valve_sum,
                pump_status=pump_status,
                valve_status=valve_status,
                pump_message=pump_message,
                valve_message=valve_message,
                drive=drive,
                in_envelope=duty is None or frequency <= duty * (1.0 + 1e-9),
                ls=energy_balance(ls_run, start) if ls_run is not None and ls_run.ok else None,
                ls_tracking=ls_sum,
                ls_status=ls_status,
                ls_message=ls_message,
            )
        )
    ls = ls_vp.supply if ls_vp is not None else None
    return EfficiencyResult(name=study.name, mass=efficiency_mass(study), points=tuple(points),
                            valve_sizing=_valve_sizing(study, vp, ls, ls_failure),
                            ls_margin=ls.ls_margin if ls is not None else math.nan,
                            ls_max_pressure=ls.pressure - ls.tank_pressure if ls is not None else math.nan)  # fmt: skip


def _valve_sizing(study: Any, vp: Any, ls: Any, ls_failure: str = "") -> str:
    """One line: the valve baselines' supply and valve, and whether the study states them or the sweep sized them
    (``vdesign.assemble.valve_plant_from_study``: the most demanding duty of all frequencies sets them; the
    load-sensing supply, :func:`vdesign.assemble.load_sensing_twin`)."""
    from vdesign.assemble import VALVE_FLOW_MARGIN
    from vdesign.plants.valve_cylinder import VALVE_BANDWIDTH_RATIO, valve_bandwidth

    supply, valve, ss = vp.supply, vp.valve, study.supply
    given_p = ss is not None and ss.pressure is not None
    given_q = ss is not None and ss.pump_flow is not None
    given_v = study.valve is not None and study.valve.size == "given"
    given_wn = given_v or (study.valve is not None and "natural_frequency" in study.valve.model_fields_set)
    how = {True: "as the study states it", False: "sized for the sweep's most demanding duty"}
    w_h = valve_bandwidth(vp.cylinder, vp.load.mass, vp.bulk_modulus) / VALVE_BANDWIDTH_RATIO / (2.0 * math.pi)
    rule = f"at least {VALVE_BANDWIDTH_RATIO:g} x the hydraulic natural frequency {w_h:.4g} Hz, or the valve default"
    fast = "as the study states it" if given_wn else rule
    fixed = (
        f"valve baseline: {supply.model} supply at {(supply.pressure - supply.tank_pressure) * 1e-5:.4g} bar "
        f"({how[given_p]}), its pump {supply.pump_flow * 6e4:.4g} L/min ({how[given_q]}), valve rated "
        f"{valve.rated_flow * 6e4:.4g} L/min ({how[given_v]}: duty and compression flow + "
        f"{100 * VALVE_FLOW_MARGIN:g} %), natural frequency {valve.natural_frequency / (2.0 * math.pi):.4g} Hz ({fast})"
    )
    if ls is None:
        return f"{fixed}; load-sensing baseline not built: {ls_failure}"
    rule = f"the drop at which the valve, fully open, passes the peak flow + {100 * VALVE_FLOW_MARGIN:g} %"
    margin = "as the study states it" if ss is not None and ss.ls_margin is not None else rule
    return (
        f"{fixed}; load-sensing baseline: the same valve, margin {ls.ls_margin * 1e-5:.4g} bar ({margin}), pressure "
        f"compensator at {(ls.pressure - ls.tank_pressure) * 1e-5:.4g} bar, pump {ls.pump_flow * 6e4:.4g} L/min"
    )
