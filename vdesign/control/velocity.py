"""Velocity loops: the piston velocity measured as the velocity-control paper's rig measures it, a PID on it, metrics.

The velocity-control paper's rig (its sec. 2) has no velocity sensor: "the velocity of hydraulic
cylinder detected with potentiometer ... with derivative function can be estimated". :class:`VelocityPID` does the same
inside the discrete loop: the potentiometer reading (the measured ``position``, clipped to the track's ``sensor_range``
and carrying the run's seeded noise, :mod:`vdesign.simulation`) is differenced over one sample, ``(x_k - x_{k-1})/dt``,
and smoothed by a Butterworth low-pass of order 1 or 2 at ``cutoff`` (``scipy.signal.butter``, bilinear transform
with pre-warping, so the -3 dB point is exactly at ``cutoff``). The PID is the one of :func:`vdesign.control.pid.
pid_terms` (clamping anti-windup, the filtered derivative acting on the measured velocity, not on the error)
on the velocity error normalised by ``error_scale``; its output, clipped to ``+-command_scale``, over
``command_scale`` is the fraction of the full actuator command (full spool opening, full swash angle). A rig's
gains in volts per volt keep their numbers: ``error_scale`` is the velocity one volt of the differentiated sensor
signal stands for, ``command_scale`` the volts of full command.

The velocity-control paper's PID (eq 33) prints the discrete sum ``K_i sum e(i)`` and difference ``K_D [e(k) - e(k-1)]``
without the sample time; its rig ran Simulink's PID block, whose gains are those of the continuous form ``P + I/s + D
s`` used here (``ki`` [1/s], ``kd`` [s]). The paper gives no unit for its velocity error nor for the command: a study
states them through ``error_scale`` and the normalised command.

:func:`velocity_metrics` gives the worst step's rise time (10-90 %), overshoot and settling time
(:mod:`vdesign.steps`), and the steady-state and rms error of a velocity response.

Examples
--------
>>> from vdesign.control.base import Reference
>>> c = VelocityPID(kp=0.5, ki=0.0, kd=0.0, error_scale=0.01, dt=1e-3, limit=2.0, cutoff=50.0)
>>> c.reset()
>>> round(c.step(0.0, {"position": 0.0}, Reference(0.0, 0.01, 0.0, 0.0)), 6)  # 0.5 x 1 x 2.0 (full command)
1.0
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from vdesign import glossary
from vdesign.control.base import Controller, Reference, state_vector
from vdesign.control.pid import pid_terms
from vdesign.symbolic import math_for

__all__ = ["VelocityPID", "lowpass_coefficients", "VelocityMetrics", "velocity_metrics"]


def lowpass_coefficients(order: int, cutoff: float, dt: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Digital Butterworth low-pass ``(b, a)`` of ``order`` 1 or 2 at ``cutoff`` [Hz] for sample time ``dt`` [s].

    Parameters
    ----------
    order : int
        1 or 2.
    cutoff : float
        -3 dB frequency [Hz], below the Nyquist frequency ``1/(2 dt)``.
    dt : float
        Sample time [s].

    Returns
    -------
    b, a : tuple of float
        Numerator and denominator (``a[0] = 1``), length ``order + 1``.

    Notes
    -----
    ``scipy.signal.butter(order, cutoff, fs=1/dt)`` (bilinear transform, pre-warped): unit gain at DC.

    Examples
    --------
    >>> b, a = lowpass_coefficients(1, 10.0, 1e-3)
    >>> round(sum(b) / sum(a), 12)  # unit DC gain
    1.0
    """
    from scipy.signal import butter

    if order not in (1, 2):
        raise ValueError(f"velocity filter order must be 1 or 2, got {order!r}")
    if not 0.0 < cutoff < 0.5 / dt:
        raise ValueError(f"velocity filter cutoff {cutoff:g} Hz must lie between 0 and the Nyquist {0.5 / dt:g} Hz")
    b, a = butter(order, cutoff, fs=1.0 / dt)
    return tuple(float(v) for v in b), tuple(float(v) for v in a)


class VelocityPID(Controller):
    """PID on the piston velocity, measured as a filtered difference of the position (module docstring).

    Parameters
    ----------
    kp : float
        Proportional gain [-]: command fraction per ``error_scale`` of velocity error.
    ki : float
        Integral gain [1/s].
    kd : float
        Derivative gain [s].
    error_scale : float
        Velocity error that counts as one unit of error [m/s].
    dt : float
        Sample time [s].
    limit : float
        Full actuator command (the plant's input limit) [plant input units].
    cutoff : float
        -3 dB frequency of the velocity filter [Hz].
    order : {1, 2}
        Order of the Butterworth velocity filter.
    sensor_range : float or None
        Useful track of the potentiometer [m], centred on mid-stroke; the reading is clipped to it.
    derivative_filter : float or None
        Time constant of the PID's derivative filter [s]; default ``10 dt``.
    command_scale : float
        PID output that is the full actuator command [-] (1: the output is the fraction itself).
    derivative_weight : float
        Setpoint weight of the derivative (:class:`vdesign.control.pid.PID`): 0, the measured velocity alone.
    """

    def __init__(
        self,
        kp: float,
        ki: float,
        kd: float,
        error_scale: float,
        dt: float,
        limit: float,
        cutoff: float,
        order: Literal[1, 2] = 1,
        sensor_range: float | None = None,
        derivative_filter: float | None = None,
        command_scale: float = 1.0,
        derivative_weight: float = 0.0,
    ) -> None:
        if not dt > 0.0:
            raise ValueError(f"sample time must be positive, got {dt!r}")
        if not error_scale > 0.0:
            raise ValueError(f"error_scale must be positive, got {error_scale!r}")
        if not (limit > 0.0 and math.isfinite(limit)):
            raise ValueError(f"a velocity loop needs a finite actuator limit, got {limit!r}")
        self.kp, self.ki, self.kd = kp, ki, kd
        self.error_scale = error_scale
        self.dt = dt
        self.limit = limit
        self.order = int(order)
        self.b, self.a = lowpass_coefficients(self.order, cutoff, dt)
        self.sensor_range = sensor_range
        self.tf = derivative_filter if derivative_filter is not None else 10.0 * dt
        if not command_scale > 0.0:
            raise ValueError(f"command_scale must be positive, got {command_scale!r}")
        self.command_scale = command_scale
        if not 0.0 <= derivative_weight <= 1.0:
            raise ValueError(f"derivative_weight must lie in [0, 1], got {derivative_weight!r}")
        self.derivative_weight = derivative_weight
        #: ``(phase margin [deg], gain margin [-], crossover [rad/s])`` of the tuned loop, None for written gains.
        self.margins: tuple[float, float, float] | None = None

    #: Controller states recorded as ``trajectory.csv`` columns: (column, state index, factor to the column unit).
    @property
    def columns(self) -> tuple[tuple[str, int, float], ...]:
        return (("velocity_measured_mm_s", 6 + self.order, glossary.factor("_mm_s")),)

    @property
    def n_states(self) -> int:
        # integral, filtered derivative, previous measurement, started, previous reading, reading seen, filter states
        # (order), filtered velocity
        return 6 + self.order + 1

    def initial_state(self) -> np.ndarray:
        return np.zeros(self.n_states)

    def law(self, xc: Any, t: Any, measurement: Mapping[str, Any], reference: Reference) -> tuple[Any, Any]:
        x = measurement["position"]
        ns = math_for(xc[0], x)
        if self.sensor_range is not None:
            half = 0.5 * self.sensor_range
            x = ns.minimum(ns.maximum(x, -half), half)
        v_raw = ns.where(xc[5] > 0.5, (x - xc[4]) / self.dt, 0.0 * x)  # no previous reading: no velocity
        b, a = self.b, self.a
        z = [xc[6 + i] for i in range(self.order)]
        v = b[0] * v_raw + z[0]
        if self.order == 1:
            z_next = [b[1] * v_raw - a[1] * v]
        else:
            z_next = [b[1] * v_raw - a[1] * v + z[1], b[2] * v_raw - a[2] * v]
        e = (reference.velocity - v) / self.error_scale
        # the measurement in error units, less the weighted reference: the derivative acts on -y, not on e
        y = (v - self.derivative_weight * reference.velocity) / self.error_scale
        y_prev = ns.where(xc[3] > 0.5, xc[2], y)
        full = self.command_scale
        u, i_next, d = pid_terms(e, y, y_prev, xc[0], xc[1], self.kp, self.ki, self.kd, self.tf, self.dt, full)
        return u / full * self.limit, state_vector([i_next, d, y, 1.0, x, 1.0, *z_next, v])


@dataclass(frozen=True)
class VelocityMetrics:
    """Velocity tracking numbers of a run (:func:`velocity_metrics`) [s, %, m/s, m/s]."""

    rise_time: float
    overshoot_pct: float
    steady_state_error: float
    rms_error: float
    settling_time: float = float("nan")

    def to_row(self) -> dict[str, float]:
        """The summary.csv columns (mm/s)."""
        return {
            "velocity_rise_time_s": self.rise_time,
            "velocity_overshoot_pct": self.overshoot_pct,
            "velocity_settling_time_s": self.settling_time,
            "velocity_steady_state_error_mm_s": glossary.to_unit(self.steady_state_error, "_mm_s"),
            "velocity_rms_error_mm_s": glossary.to_unit(self.rms_error, "_mm_s"),
        }


#: Share of the metrics window, at its end, over which the steady-state error is averaged.
STEADY_FRACTION = 0.1


def velocity_metrics(
    t: np.ndarray, velocity: np.ndarray, reference: np.ndarray, start: float = 0.0, steps: list[Any] | None = None
) -> VelocityMetrics:
    """Rise, overshoot and settling of the worst step, steady-state and rms error over ``t >= start``.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times [s].
    velocity : numpy.ndarray
        Piston velocity [m/s].
    reference : numpy.ndarray
        Velocity reference [m/s].
    start : float
        Start of the metrics window of the steady-state and rms error [s].
    steps : list of vdesign.steps.StepMetrics, optional
        The run's steps; by default those of ``reference`` (:func:`vdesign.steps.step_metrics`).

    Returns
    -------
    VelocityMetrics
        NaN where a number is undefined (a reference without a step, a level never crossed).

    Notes
    -----
    Rise time (10-90 %), overshoot (% of the step size) and settling time (2 % band) are the worst over the
    reference's steps (:func:`vdesign.steps.worst_step`; each step's in ``steps.csv``), each step measured from
    its start level to its end level, so a step to or from zero has its size as the base. Steady-state error:
    the mean of ``r - v`` over the last :data:`STEADY_FRACTION` of the window. Rms error: of ``v - r`` over the
    window.

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 10001)
    >>> m = velocity_metrics(t, 1.0 - np.exp(-t), np.ones_like(t))  # first order, tau = 1 s, from rest
    >>> round(m.rise_time, 3)  # ln 9 tau
    2.197
    """
    from vdesign.steps import step_metrics, worst_step

    t = np.asarray(t, dtype=float)
    if steps is None:
        steps = step_metrics(t, velocity, reference)
    worst = worst_step(steps)
    mask = (t >= start) & np.isfinite(velocity) & np.isfinite(reference)
    tw, vw, rw = t[mask], np.asarray(velocity, float)[mask], np.asarray(reference, float)[mask]
    nan = float("nan")
    if tw.size < 2:
        return VelocityMetrics(worst["rise_time_s"], worst["overshoot_pct"], nan, nan, worst["settling_time_s"])
    rms = float(np.sqrt(np.mean((vw - rw) ** 2)))
    tail = tw >= tw[-1] - STEADY_FRACTION * (tw[-1] - tw[0])
    steady = float(np.mean(rw[tail] - vw[tail]))
    return VelocityMetrics(worst["rise_time_s"], worst["overshoot_pct"], steady, rms, worst["settling_time_s"])
