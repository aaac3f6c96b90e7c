"""Failure criteria of a closed-loop run: when a run that completed has still failed.

A run that integrates to its end can still describe an actuator that does not work: a chamber above its rated
pressure, a low side that releases gas, a command that switches between its limits every sample, a stator that
sits at its travel while the duty asks for less. :func:`judge` reads a :class:`vdesign.simulation.SimulationResult`
and returns a :class:`RunVerdict` with one :class:`Criterion` per rule below, each evaluated over the metrics
window (``t >= metrics_start``: the start transient, from rest at full speed, is not the duty). ``vdesign
simulate`` (``summary.csv``) and the design's verification (``verify.csv``) both judge with it, so the two give
the same verdict on the same run.

``overpressure``
    The peak chamber pressure above the atmosphere (gauge: a pump's and a cylinder's pressure rating is the
    pressure its body holds against the ambient, ISO 5598) exceeds the study's limit: ``[requirements]
    max_pressure``, else a valve circuit's relief pressure at full flow (:func:`pressure_limit`). A study that
    states no limit is not judged on pressure (the row says so). No tolerance beyond the limit: a rating is a
    bound, not a target.
``cavitation``
    The lower chamber is below the vapour pressure plus the circuit's margin (``[circuit] cavitation_margin``, by
    default :data:`vdesign.hydraulics.circuit.GAS_RELEASE_MARGIN`: the pressure below which the dissolved air comes
    out), or below the atmosphere where that is lower, for more than :data:`CAVITATION_FRACTION` of the window. A
    fluid stored under air is saturated at the atmosphere and releases none at or above it (Henry's law), so a
    chamber resting at the atmosphere does not fail, whatever the margin a design keeps above it.
``chatter``
    The command reverses faster than the reference needs: a reversal is a sign change between successive
    command increments ``u_k - u_(k-1)`` of at least :data:`CHATTER_STEP` of the input limit; the run chatters
    when its reversals per second exceed those of the reference velocity's increments (what a command that
    follows the reference needs: two per period of a sine) by more than :data:`CHATTER_SHARE` of the control
    rate.
``saturation``
    The stator is at its travel (the offset within :data:`AT_TRAVEL` of it: the pump at full displacement, no
    authority left) for more than :data:`SATURATION_FRACTION` of the window although the duty does not need it:
    the offset that delivers the reference's flow (:func:`_duty_offset`: piston flow, the chambers' compression
    and the leakage) stays below :data:`SATURATION_HEADROOM` of the travel; or it is there because the duty needs
    more than the whole travel (the pump cannot deliver the reference's flow at all). Between the two the duty
    itself keeps the stator near its travel, which is the design's choice, not a failure. Judged on the
    pump-controlled plant only (the other plants give no pump constant to compute the need from).

Examples
--------
>>> t = np.arange(1000) / 1000.0
>>> reversing = np.where(np.arange(1000) % 2 == 0, 1.0, -1.0)  # the command flips every sample
>>> round(reversal_rate(reversing, t, 1.0), 1), round(reversal_rate(np.sin(2 * np.pi * t), t, 1.0), 1)
(998.0, 0.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vdesign import glossary
from vdesign.hydraulics.circuit import GAS_RELEASE_MARGIN
from vdesign.hydraulics.cylinder import AMBIENT_PRESSURE

__all__ = [
    "CAVITATION_FRACTION",
    "CHATTER_STEP",
    "CHATTER_SHARE",
    "SATURATION_FRACTION",
    "SATURATION_HEADROOM",
    "AT_TRAVEL",
    "Criterion",
    "RunVerdict",
    "judge",
    "judge_study",
    "pressure_limit",
    "reversal_rate",
]

#: Share of the metrics window the low side may spend below vapour pressure + margin [-]: gas released there
#: re-dissolves over minutes, not within a cycle (Merritt 1967, sec. 2.6), so it accumulates cycle after cycle;
#: one sample in a hundred admits a check valve's cracking transient, not a low side that dips every cycle.
CAVITATION_FRACTION = 0.01
#: A command increment smaller than this fraction of the input limit is not counted as a reversal [-]: a smooth
#: command on a sampled sine moves by 2 pi f / f_s of its amplitude per sample (under 1 % at 20 samples per
#: period of a command at a sixth of its limit), a bang-bang switch by up to twice the limit.
CHATTER_STEP = 0.01
#: Reversals per control sample a command may make beyond the reference's own [-]: a loop sampled at ``f_s``
#: controls nothing above about ``f_s / 10`` (sampling 10 to 30 times the closed-loop bandwidth, Astrom and
#: Wittenmark, Computer-Controlled Systems, sec. 7.3), and an oscillation at ``f_s / 10`` reverses ``f_s / 5``
#: times a second: beyond that the command is the discrete law's limit cycle, not control.
CHATTER_SHARE = 0.2
#: Share of the metrics window the command may spend at its limit when the duty does not need the limit [-]:
#: a loop with authority to spare touches its limit in transients only; a twentieth of the duty at the limit is a
#: loop that has lost control of the error for a part of every cycle.
SATURATION_FRACTION = 0.05
#: The stator counts as at its travel from this share of it on [-]: the clipped command of an ideal stator puts
#: it exactly there; a second-order stator approaches its travel asymptotically under a held command.
AT_TRAVEL = 0.99
#: Share of the travel below which the duty's own peak offset leaves the loop room to correct errors [-] (the
#: rest, a tenth, is the authority a tracking loop keeps for its error; the design's flow margin sizes more).
SATURATION_HEADROOM = 0.9


@dataclass(frozen=True)
class Criterion:
    """One failure criterion of a run.

    Attributes
    ----------
    name : str
        ``overpressure``, ``cavitation``, ``chatter`` or ``saturation``.
    value, limit : float
        The measured quantity and its bound [SI; shares as fractions, rates in 1/s]; NaN when not judged.
    ok : bool
        The run meets it (True when not judged).
    text : str
        One line with the numbers, or why it is not judged.
    """

    name: str
    value: float
    limit: float
    ok: bool
    text: str


@dataclass(frozen=True)
class RunVerdict:
    """The failure criteria of one run (:func:`judge`); ``status`` and ``reason`` go to ``summary.csv``."""

    run_status: str
    criteria: tuple[Criterion, ...]
    pressure_source: str = ""
    duty_offset: float = math.nan

    @property
    def ok(self) -> bool:
        """The run completed and meets every criterion."""
        return self.run_status == "ok" and all(c.ok for c in self.criteria)

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the criteria not met."""
        return tuple(c.name for c in self.criteria if not c.ok)

    @property
    def status(self) -> str:
        """``ok``; the run's own status when it did not complete; else the failed criteria joined by ``+``."""
        if self.run_status != "ok":
            return self.run_status
        return "+".join(self.failed) or "ok"

    @property
    def reason(self) -> str:
        """One line naming each failed criterion with its numbers (empty when :attr:`ok`)."""
        return "; ".join(c.text for c in self.criteria if not c.ok)

    def get(self, name: str) -> Criterion:
        """The criterion ``name``."""
        return next(c for c in self.criteria if c.name == name)

    def to_row(self) -> dict[str, Any]:
        """Columns in engineering units: ``peak_chamber_pressure_bar``, ``pressure_limit_bar``,
        ``low_pressure_pct``, ``low_pressure_limit_pct``, ``command_reversals_Hz``, ``reversal_limit_Hz``,
        ``at_travel_pct`` (the stator offset), ``at_travel_limit_pct``, ``duty_offset_pct``, ``reason``."""
        p, c, r, s = (self.get(n) for n in ("overpressure", "cavitation", "chatter", "saturation"))
        return {
            "peak_chamber_pressure_bar": glossary.to_unit(p.value, "_bar"),
            "pressure_limit_bar": glossary.to_unit(p.limit, "_bar"),
            "low_pressure_pct": glossary.to_unit(c.value, "_pct"),
            "low_pressure_limit_pct": glossary.to_unit(c.limit, "_pct"),
            "command_reversals_Hz": r.value,
            "reversal_limit_Hz": r.limit,
            "at_travel_pct": glossary.to_unit(s.value, "_pct"),
            "at_travel_limit_pct": glossary.to_unit(s.limit, "_pct"),
            "duty_offset_pct": glossary.to_unit(self.duty_offset, "_pct"),
            "reason": self.reason,
        }


def reversal_rate(u: np.ndarray, t: np.ndarray, step: float) -> float:
    """Sign changes per second between successive increments of ``u`` of at least ``step`` (smaller ones are
    skipped, not counted as a change) [1/s].

    Parameters
    ----------
    u : numpy.ndarray
        Samples of the signal [any unit].
    t : numpy.ndarray
        Their times [s], evenly spaced.
    step : float
        Least increment counted [unit of ``u``]; 0 counts every non-zero increment.
    """
    u = np.asarray(u, dtype=float)
    t = np.asarray(t, dtype=float)
    if u.size < 3 or t[-1] <= t[0]:
        return 0.0
    du = np.diff(u)
    du = du[np.isfinite(du) & (np.abs(du) >= step) & (np.abs(du) > 0.0)]
    signs = np.sign(du)
    duration = (t[-1] - t[0]) * u.size / (u.size - 1)  # each sample stands for one period
    return float(np.count_nonzero(signs[1:] != signs[:-1]) / duration)


def pressure_limit(study: Any) -> tuple[float, str]:
    """The study's chamber pressure limit [Pa, gauge] and where it comes from (``nan, ""`` when it states none).

    ``[requirements] max_pressure``; a valve-controlled plant without it takes its supply's limit from the
    plant (:func:`judge`).
    """
    rq = getattr(study, "requirements", None)
    if rq is not None and getattr(rq, "max_pressure", None) is not None:
        return float(rq.max_pressure), "requirements.max_pressure"
    return math.nan, ""


def _relief_limit(params: Any) -> tuple[float, str]:
    """A valve circuit's supply limit [Pa, gauge] from the plant's parameters: the relief valve's cracking
    pressure plus its override at full flow (``"relief"``), the regulated pressure (``"ideal"``); else NaN."""
    supply = getattr(params, "supply", None)
    if supply is None or not hasattr(supply, "pressure"):
        return math.nan, ""
    if getattr(supply, "model", "") == "relief":
        return float(supply.pressure + supply.relief_override) - AMBIENT_PRESSURE, "supply relief at full flow"
    return float(supply.pressure) - AMBIENT_PRESSURE, "supply pressure"


def _duty_offset(result: Any, window: np.ndarray) -> float:
    """The offset the duty needs as a share of the travel (NaN without a pump constant) [-].

    The pump's flow that moves the piston along the reference, compresses the chambers to the reference's load
    pressure and makes up the leakage at it, ``|a x_d' + C d(dp_d)/dt| + L_f |dp_d|``, over ``k_p`` (the linear
    pump-cylinder model, Merritt 1967 sec. 6.4); ``dp_d`` is the reference's load force
    (:func:`vdesign.plants.valve_cylinder.load_demand`) over the area it acts on, ``C`` the two chambers'
    compliance in series (closed circuit) or the filling chamber's alone (a charged circuit holds the other).
    """
    from vdesign.plants.valve_cylinder import load_demand

    p = result.params
    k_p = getattr(p, "pump_constant", None)
    cyl = getattr(p, "cylinder", None)
    load = getattr(p, "load", None)
    limit = float(result.limit)
    if k_p is None or cyl is None or load is None or not math.isfinite(limit) or limit <= 0.0:
        return math.nan
    t = np.asarray(result.time, dtype=float)
    ref = result.reference
    v = np.asarray(ref.velocity, dtype=float)
    try:
        force = np.asarray(load_demand(load, ref.position, v, ref.acceleration, t), dtype=float)
    except ValueError:
        return math.nan
    dp = np.where(force >= 0.0, force / cyl.area_a, force / cyl.area_b)
    ddp = np.gradient(dp, t) if t.size > 1 else np.zeros_like(dp)
    modulus = float(p.bulk_modulus)
    va, vb = float(cyl.volume_a0), float(cyl.volume_b0)
    series = va * vb / (va + vb) / modulus
    compliance = np.where(v >= 0.0, va, vb) / modulus if getattr(p, "charged", False) else np.full_like(v, series)
    area = np.where(v >= 0.0, cyl.area_a, cyl.area_b)
    offset = (area * v + compliance * ddp + float(getattr(p, "leakage_coefficient", 0.0)) * dp) / k_p
    need = np.abs(offset[window])
    return float(np.max(need) / limit) if need.size else math.nan


def judge(result: Any, max_pressure: float = math.nan, source: str = "") -> RunVerdict:
    """Every failure criterion of the module docstring on ``result``.

    Parameters
    ----------
    result : SimulationResult
        The run (its ``params``, ``limit`` and ``metrics_start`` set, as :func:`vdesign.simulation.simulate` does).
    max_pressure : float
        Chamber pressure limit [Pa, gauge]; NaN: the plant's relief if it has one, else not judged.
    source : str
        Where ``max_pressure`` comes from (``requirements.max_pressure``), for the reason line.

    Returns
    -------
    RunVerdict
    """
    t = np.asarray(result.time, dtype=float)
    window = t >= result.metrics_start
    if not window.any():
        window = np.ones_like(t, dtype=bool)
    out = result.outputs
    p = result.params
    pressures = "pressure_a" in out and "pressure_b" in out
    nan = math.nan
    if not math.isfinite(max_pressure):
        max_pressure, source = _relief_limit(p)
    # overpressure: the peak chamber pressure above the atmosphere
    if pressures:
        pa, pb = np.asarray(out["pressure_a"])[window], np.asarray(out["pressure_b"])[window]
        done = np.isfinite(pa) & np.isfinite(pb)
        pa, pb = pa[done], pb[done]
    if pressures and pa.size:
        peak = float(max(np.max(pa), np.max(pb))) - AMBIENT_PRESSURE
        if math.isfinite(max_pressure):
            ok = peak <= max_pressure
            text = f"peak chamber pressure {peak / 1e5:.3g} bar (gauge) > {max_pressure / 1e5:.3g} bar ({source})"
        else:
            ok, text = True, "no pressure limit stated ([requirements] max_pressure): not judged"
        over = Criterion("overpressure", peak, max_pressure, ok, text)
    else:
        over = Criterion("overpressure", nan, max_pressure, True, "no chamber pressures: not judged")
    # cavitation: the lower chamber below vapour + margin
    vapour = getattr(p, "vapour_pressure", None)
    if pressures and pa.size and vapour is not None:
        circuit = getattr(p, "circuit", None)
        margin = float(getattr(circuit, "margin", GAS_RELEASE_MARGIN)) if circuit is not None else GAS_RELEASE_MARGIN
        # fluid saturated with air at the atmosphere releases none at or above it (Henry's law): a chamber that
        # rests at the atmosphere does not cavitate, whatever the margin above a high vapour pressure (water's)
        floor = min(float(vapour) + margin, AMBIENT_PRESSURE)
        share = float(np.mean(np.minimum(pa, pb) < floor))
        low = float(min(np.min(pa), np.min(pb)))
        cav = Criterion(
            "cavitation", share, CAVITATION_FRACTION, share <= CAVITATION_FRACTION,
            f"a chamber below vapour pressure + margin ({floor / 1e5:.3g} bar absolute, lowest {low / 1e5:.3g} bar) "
            f"in {100 * share:.3g} % of the window > {100 * CAVITATION_FRACTION:g} %",
        )  # fmt: skip
    else:
        cav = Criterion("cavitation", nan, CAVITATION_FRACTION, True, "no chamber pressures: not judged")
    # chatter: command reversals beyond the reference's
    u = np.asarray(result.offset_command, dtype=float)[window]
    tw = t[window]
    limit = float(result.limit)
    finite_u = u[np.isfinite(u)]
    scale = limit if math.isfinite(limit) and limit > 0.0 else float(np.max(np.abs(finite_u), initial=0.0))
    rate = reversal_rate(u, tw, CHATTER_STEP * scale) if scale > 0.0 else 0.0
    v_ref = np.asarray(result.reference.velocity, dtype=float)[window]
    ref_rate = reversal_rate(v_ref, tw, 1e-9 * float(np.max(np.abs(v_ref), initial=0.0)))
    control_rate = 1.0 / float(t[1] - t[0]) if t.size > 1 else nan
    allowed = ref_rate + CHATTER_SHARE * control_rate
    chatter = Criterion(
        "chatter", rate, allowed, not rate > allowed,
        f"command reverses {rate:.4g} times/s > {allowed:.4g} allowed (reference {ref_rate:.3g}/s + "
        f"{CHATTER_SHARE:g} x the {control_rate:.4g} Hz control rate): the command chatters",
    )  # fmt: skip
    # saturation: at the limit although the duty does not need it
    need = _duty_offset(result, window)
    y = np.asarray(out.get("offset", np.zeros(0)), dtype=float)[window] if "offset" in out else np.zeros(0)
    y = y[np.isfinite(y)]
    if math.isfinite(need) and y.size:
        at = float(np.mean(np.abs(y) >= AT_TRAVEL * limit))
        needed = SATURATION_HEADROOM <= need <= 1.0
        if need > 1.0:  # the duty asks for more than the pump's full displacement: no loop can follow it
            text = (f"stator at its travel in {100 * at:.3g} % of the window > {100 * SATURATION_FRACTION:g} %: the "
                    f"duty needs {100 * need:.3g} % of the travel, more than the pump delivers")  # fmt: skip
        else:
            text = (f"stator at its travel in {100 * at:.3g} % of the window > {100 * SATURATION_FRACTION:g} % while "
                    f"the duty needs {100 * need:.3g} % of it (< {100 * SATURATION_HEADROOM:g} %)")  # fmt: skip
        sat = Criterion("saturation", at, SATURATION_FRACTION, needed or at <= SATURATION_FRACTION, text)
    else:
        sat = Criterion("saturation", nan, SATURATION_FRACTION, True, "no pump constant or stator: not judged")
    return RunVerdict(str(result.status), (over, cav, chatter, sat), source, need)


def judge_study(result: Any, study: Any) -> RunVerdict:
    """:func:`judge` with the pressure limit of ``study`` (:func:`pressure_limit`): ``vdesign simulate``'s verdict."""
    return judge(result, *pressure_limit(study))
