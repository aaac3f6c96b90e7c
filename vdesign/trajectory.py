"""Reference trajectories and their derivatives, sampled at the control rate.

``step`` (optionally smoothed over ``rise_time`` by a C3 septic polynomial), ``ramp`` (linear from ``offset`` to
``offset + amplitude`` over ``rise_time``), ``sine``, ``random``
(band-limited: a seeded sum of sines with random phases up to ``bandwidth``) and ``csv`` (a column of a
file). A ``rise_time`` fades a sine or random signal in: it is multiplied by the same septic ``s(tau/T_r)``,
which rises from 0 to 1 with its first three derivatives zero at both ends, so the reference and its first
three derivatives start from rest and stay continuous (C3) into the full signal. Derivatives up to the third
(the sliding-mode controller needs the reference jerk) are analytic for step, sine and random.

A csv recording is passed through a causal low-pass, ``(a/(s + a))^4`` with its gain -3 dB at ``bandwidth``
(:func:`filter_pole`), run forward from rest at the recording's first value: the loop tracks the recording
delayed (by ``0.277/bandwidth`` at low frequency), never a reference that moves before the recording does. The
reference's derivatives are the same filter's states (exact derivatives of the signal the loop tracks, no
differencing); its step response is monotonic, so a recorded step is not overshot by the reference.

``quantity = "velocity"`` makes the signal a *velocity* reference [m/s] (velocity-control paper sec. 5:
constant-velocity steps): the samples' ``velocity`` is the signal, ``acceleration`` and ``jerk`` its first two
derivatives, and ``position`` its integral from ``origin`` (trapezoidal, on a grid of at most 1 ms, interpolated at
``t``; for csv the filter's own integral state, exact, from the first sample).

Examples
--------
>>> traj = Trajectory(kind="sine", amplitude=0.02, frequency=1.0, duration=1.0)
>>> ref = sample(traj, np.array([0.0, 0.25]))
>>> [round(float(v), 6) for v in ref.position]
[0.0, 0.02]
>>> round(float(ref.velocity[0]), 6)  # 2 pi f A
0.125664
>>> v = Trajectory(kind="step", amplitude=0.02, duration=2.0, quantity="velocity")
>>> ref = sample(v, np.array([0.5, 1.0]))
>>> [round(float(x), 6) for x in ref.velocity], [round(float(x), 6) for x in ref.position]
([0.02, 0.02], [0.01, 0.02])
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np

from vdesign.errors import VdesignError

__all__ = [
    "Trajectory",
    "ReferenceSamples",
    "sample",
    "as_given",
    "filter_pole",
    "TrajectoryError",
    "recorded_bandwidth",
    "OCCUPIED_POWER",
]


class TrajectoryError(VdesignError):
    """A trajectory that cannot be built (missing file or column, bad values)."""


@dataclass(frozen=True)
class Trajectory:
    """A reference signal.

    Parameters
    ----------
    kind : {"step", "ramp", "sine", "random", "csv"}
        Signal type.
    amplitude : float
        Step height, sine amplitude or peak of the random signal [m] (stator offset [m] for open loop; [m/s]
        for a velocity reference).
    frequency : float
        Sine frequency [Hz].
    duration : float
        Length of the run [s].
    offset : float
        Constant added to the signal [m].
    start : float
        Time the step/sine/random signal begins [s]; before it the reference is ``offset``.
    rise_time : float
        Smoothing time of the step, duration of the ramp, fade-in time of a sine or random signal [s] (0: an ideal
        step, a sine at full amplitude from ``start``; a ramp needs it positive).
    bandwidth : float
        Highest frequency of the random signal; for csv the -3 dB frequency of the causal filter the recording
        and its derivatives are taken through [Hz].
    seed : int
        Random seed.
    file, column, time_column, unit : str
        CSV source: the file, the value column, the time column (its name's suffix is its unit: ``time_s``,
        ``time_ms``) and the unit of a value column whose name carries none (``position_mm`` carries its own).
    quantity : {"position", "velocity"}
        What the signal is, and so what the loop controls: the piston position [m] or its velocity [m/s].
    origin : float
        Position at ``t = 0`` the integral of a velocity reference starts from [m].
    """

    kind: Literal["step", "ramp", "sine", "random", "csv"] = "sine"
    amplitude: float = 0.02
    frequency: float = 1.0
    duration: float = 5.0
    offset: float = 0.0
    start: float = 0.0
    rise_time: float = 0.0
    bandwidth: float = 2.0
    seed: int = 0
    file: str | None = None
    column: str | None = None
    time_column: str = "time_s"
    unit: str = "mm"
    quantity: Literal["position", "velocity"] = "position"
    origin: float = 0.0

    @property
    def nominal_amplitude(self) -> float:
        """The amplitude position errors are expressed against (``rms_error_pct``) [m]; 0 for a velocity reference
        (the run then takes half the span of its position reference)."""
        return 0.0 if self.quantity == "velocity" else abs(self.amplitude)


class ReferenceSamples(NamedTuple):
    """Reference and derivatives at the sample times [m, m/s, m/s^2, m/s^3]."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray


def _septic(tau: np.ndarray) -> tuple[np.ndarray, ...]:
    """``s(tau) = 35 t^4 - 84 t^5 + 70 t^6 - 20 t^7`` and its first three tau-derivatives (C3 smoothstep)."""
    t = np.clip(tau, 0.0, 1.0)
    inside = (tau > 0.0) & (tau < 1.0)
    s0 = 35 * t**4 - 84 * t**5 + 70 * t**6 - 20 * t**7
    s1 = (140 * t**3 - 420 * t**4 + 420 * t**5 - 140 * t**6) * inside
    s2 = (420 * t**2 - 1680 * t**3 + 2100 * t**4 - 840 * t**5) * inside
    s3 = (840 * t - 5040 * t**2 + 8400 * t**3 - 4200 * t**4) * inside
    return s0, s1, s2, s3


def _faded(traj: Trajectory, tau: np.ndarray, signal: tuple[np.ndarray, ...]) -> ReferenceSamples:
    """``offset + E(tau) x(tau)`` and its derivatives by Leibniz's rule, ``E = s(tau/T_r)`` the septic envelope.

    ``(E x)^(n) = sum_k C(n, k) E^(k) x^(n-k)`` with ``E^(k) = s^(k)(tau/T_r)/T_r^k``; ``E = 1`` for
    ``T_r = 0`` (no fade-in).
    """
    x0, x1, x2, x3 = signal
    if traj.rise_time <= 0.0:
        return ReferenceSamples(traj.offset + x0, x1, x2, x3)
    tr = traj.rise_time
    s0, s1, s2, s3 = _septic(tau / tr)
    e1, e2, e3 = s1 / tr, s2 / tr**2, s3 / tr**3
    return ReferenceSamples(
        traj.offset + s0 * x0,
        e1 * x0 + s0 * x1,
        e2 * x0 + 2.0 * e1 * x1 + s0 * x2,
        e3 * x0 + 3.0 * e2 * x1 + 3.0 * e1 * x2 + s0 * x3,
    )


def _random_components(traj: Trajectory) -> tuple[np.ndarray, np.ndarray, float]:
    """Frequencies [rad/s], phases and the peak-normalising factor of the random signal."""
    rng = np.random.default_rng(traj.seed)
    df = 1.0 / max(traj.duration, 1.0)
    freqs = np.arange(df, traj.bandwidth + 0.5 * df, df)
    if freqs.size == 0:
        freqs = np.array([traj.bandwidth])
    omega = 2.0 * math.pi * freqs
    phase = rng.uniform(0.0, 2.0 * math.pi, size=omega.size)
    grid = np.linspace(0.0, traj.duration, max(2000, int(20 * traj.bandwidth * traj.duration)))
    peak = float(np.max(np.abs((np.sin(np.outer(grid, omega) + phase) - np.sin(phase)).sum(axis=1))))
    return omega, phase, peak


def _read_csv(traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] and values [m or m/s] of a csv reference, each in the unit its column name carries.

    The time column's suffix is its unit (``time_s``, ``time_ms``: :func:`vdesign.study.column_scale`); a time
    column without one is refused, a number of unknown unit is no time. The value column's suffix
    (``position_mm``, ``velocity_mm_s``) is its unit; ``unit`` applies to a column without one and must agree
    with the suffix when it names a unit of the same dimension.
    """
    from vdesign.study import StudyError, column_scale, csv_line, read_csv_frame
    from vdesign.units import UnitError, to_si

    path = Path(traj.file or "")
    if not path.is_file():
        what = "not a regular file" if path.exists() else "no such file"
        raise TrajectoryError(f"trajectory.file: {what} {str(path)!r}")
    try:
        frame = read_csv_frame(path, "trajectory file")
    except StudyError as exc:
        raise TrajectoryError(f"trajectory.file: {exc}") from None
    for key, name in (("trajectory.column", traj.column), ("trajectory.time_column", traj.time_column)):
        if name not in frame.columns:
            raise TrajectoryError(f"{key}: no column {name!r} in {path.name} (columns: {', '.join(frame.columns)})")
    if traj.column == traj.time_column:
        raise TrajectoryError(f"trajectory.column: {traj.column!r} is also the time column (trajectory.time_column)")
    si = "m/s" if traj.quantity == "velocity" else "m"
    try:
        time_scale = column_scale(traj.time_column, "s", f"trajectory.time_column: {path.name}: column")
        value_scale = column_scale(str(traj.column), si, f"trajectory.column: {path.name}: column")
    except StudyError as exc:
        raise TrajectoryError(str(exc)) from None
    if time_scale is None:
        raise TrajectoryError(
            f"trajectory.time_column: {traj.time_column!r} carries no unit: name the column with its unit "
            "as a suffix (time_s, time_ms)"
        )
    try:
        unit_scale = to_si(f"1 {traj.unit}", si)
    except UnitError as exc:
        if value_scale is None:
            raise TrajectoryError(f"trajectory.unit: {exc}") from None
        unit_scale = None  # a unit of another dimension (the default mm of a velocity column): the suffix rules
    if value_scale is not None and unit_scale is not None and not math.isclose(value_scale, unit_scale):
        raise TrajectoryError(
            f"trajectory.unit: {traj.unit!r} disagrees with column {traj.column!r}, whose name says its unit: "
            "set unit to the column's unit or rename the column"
        )
    factor = value_scale if value_scale is not None else float(unit_scale)  # type: ignore[arg-type]
    if len(frame) < 2:
        raise TrajectoryError(f"trajectory.file: {path.name}: {len(frame)} data row(s); a recording needs at least 2")
    time = _numbers(frame, traj.time_column, path) * time_scale
    value = _numbers(frame, str(traj.column), path) * factor
    steps = np.diff(time)
    if not np.all(steps > 0):
        k = int(np.argmin(steps > 0)) + 1  # the first row whose time does not increase
        raise TrajectoryError(
            f"trajectory.file: {path.name}: line {csv_line(frame, k)}, column {traj.time_column!r}: "
            f"{frame[traj.time_column].iloc[k].strip()!r} is not after {frame[traj.time_column].iloc[k - 1].strip()!r} "
            f"on line {csv_line(frame, k - 1)} (the times of a recording increase)"
        )
    return time, value


def _numbers(frame: Any, column: str, path: Path) -> np.ndarray:
    """A text column of a recording as finite floats; the first cell that is not one is named by its file line."""
    import pandas as pd

    from vdesign.study import csv_line

    cells = frame[column].str.strip()
    values = pd.to_numeric(cells, errors="coerce").to_numpy(float)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        row, cell = int(bad[0]), cells.iloc[int(bad[0])]
        what = "empty"
        if cell:
            try:
                float(cell)  # "nan", "inf": a number, but not a finite one
                what = f"{cell!r} is not a finite number"
            except ValueError:
                what = f"{cell!r} is not a number"
        raise TrajectoryError(f"trajectory.file: {path.name}: line {csv_line(frame, row)}, column {column!r}: {what}")
    return values


def _covers(traj: Trajectory, time: np.ndarray, t: np.ndarray) -> None:
    """Refuse sample times outside the recording by more than its own largest step: a reference is never held
    at its first or last value where the file says nothing."""
    if t.size == 0:
        return
    step = float(np.max(np.diff(time)))
    if float(np.max(t)) > time[-1] + step or float(np.min(t)) < time[0] - step:
        name = Path(traj.file or "").name
        raise TrajectoryError(
            f"trajectory.duration: the run samples {float(np.min(t)):g} to {float(np.max(t)):g} s, the recording "
            f"{name} covers {time[0]:g} to {time[-1]:g} s (shorten the duration or extend the file)"
        )


#: Share of a recorded reference's power (its mean removed) below the frequency that stands for its fastest
#: component: the occupied bandwidth of ITU-R Recommendation SM.328 ("Spectra and bandwidth of emissions"), the
#: band holding 99 % of the mean power.
OCCUPIED_POWER = 0.99


def recorded_bandwidth(traj: Trajectory, control_rate: float) -> float:
    """The occupied bandwidth of a csv reference as the controller samples it [Hz].

    The reference (its derivative filter included, as :func:`sample` gives it) is sampled at ``control_rate``
    over ``duration``; the result is the lowest frequency of its discrete spectrum below which
    :data:`OCCUPIED_POWER` of the power lies. A sine gives its own frequency, so the sampling rule a sine obeys
    (:func:`vdesign.assemble.check_sampling`) applies to a recording of it unchanged. A constant recording
    gives 0.

    Parameters
    ----------
    traj : Trajectory
        A ``kind = "csv"`` reference.
    control_rate : float
        Controller sample rate [Hz].

    Returns
    -------
    float
        Frequency [Hz], below the Nyquist frequency ``control_rate / 2``.
    """
    n = max(int(round(traj.duration * control_rate)), 2)
    t = np.arange(n) / control_rate
    x = _signal(traj, t).position
    power = np.abs(np.fft.rfft(x - np.mean(x))) ** 2
    total = float(np.sum(power[1:]))
    if not total > 0.0:
        return 0.0
    share = np.cumsum(power[1:]) / total
    k = int(np.searchsorted(share, OCCUPIED_POWER)) + 1
    return float(np.fft.rfftfreq(n, 1.0 / control_rate)[min(k, power.size - 1)])


#: Poles of the csv reference filter: four equal real poles, ``H(s) = (a / (s + a))^4``. Its step response
#: ``1 - exp(-a t) (1 + a t + (a t)^2/2 + (a t)^3/6)`` rises monotonically (a step of the recording is never
#: overshot by the reference), and its four states are the filtered reference and its first three derivatives.
FILTER_ORDER = 4


def filter_pole(corner: float) -> float:
    """The pole ``a`` [rad/s] of the csv reference filter whose gain is -3 dB at ``corner`` [Hz].

    ``|H(j w)| = (1 + (w/a)^2)^(-2) = 1/sqrt(2)`` at ``w = 2 pi corner``: ``a = 2 pi corner / sqrt(2^(1/4) - 1)``.
    Its delay at low frequency (the group delay at 0, ``4/a``) is ``0.277/corner``.

    >>> round(filter_pole(1.0), 3)
    14.445
    """
    return 2.0 * math.pi * corner / math.sqrt(2.0 ** (1.0 / FILTER_ORDER) - 1.0)


def _causal_filter(t: np.ndarray, x: np.ndarray, corner: float, integral: bool = False) -> np.ndarray:
    """The csv reference filter run forward over the samples ``x`` at evenly spaced ``t``: states per sample.

    ``H(s) = (a/(s + a))^4`` (:func:`filter_pole`) in companion form, states ``y`` and its first three
    derivatives (and the integral of ``y`` from ``t[0]`` when ``integral``), discretised exactly for an input
    linear between samples (first-order hold: the recording is interpolated linearly). It starts at rest at
    ``x[0]`` and runs on deviations from it, so while the input stays at ``x[0]`` the output is ``x[0]``
    exactly: the filter is causal, a sample depends on the recording up to its own time only. Returns an array
    ``(n, 4)`` (``(n, 5)`` with the integral last).
    """
    from scipy.linalg import expm

    a = filter_pole(corner)
    n_states = FILTER_ORDER + (1 if integral else 0)
    A = np.zeros((n_states, n_states))
    for k in range(FILTER_ORDER - 1):
        A[k, k + 1] = 1.0
    A[FILTER_ORDER - 1, :FILTER_ORDER] = [-(a**4), -4.0 * a**3, -6.0 * a**2, -4.0 * a]  # (s + a)^4
    B = np.zeros(n_states)
    B[FILTER_ORDER - 1] = a**4
    if integral:
        A[FILTER_ORDER, 0] = 1.0
    h = float(t[1] - t[0])
    m = np.zeros((n_states + 2, n_states + 2))
    m[:n_states, :n_states] = A * h
    m[:n_states, n_states] = B * h
    m[n_states, n_states + 1] = 1.0
    e = expm(m)  # [[Phi, G0, G1], [0, 1, 1], [0, 0, 1]]: z+ = Phi z + G0 u_k + G1 (u_k+1 - u_k)
    phi, g0, g1 = e[:n_states, :n_states], e[:n_states, n_states], e[:n_states, n_states + 1]
    u = np.asarray(x, dtype=float) - float(x[0])
    out = np.zeros((u.size, n_states))
    z = np.zeros(n_states)
    moved = np.flatnonzero(u != 0.0)
    first = max(int(moved[0]) - 1, 0) if moved.size else u.size  # at rest until the input leaves x[0]
    for k in range(first, u.size - 1):
        z = phi @ z + g0 * u[k] + g1 * (u[k + 1] - u[k])
        out[k + 1] = z
    out[:, 0] += float(x[0])
    if integral:
        out[:, FILTER_ORDER] += float(x[0]) * (t - t[0])
    return out


def _filtered(t: np.ndarray, x: np.ndarray, corner: float) -> ReferenceSamples:
    """A recording through the causal filter: the filtered signal and its first three derivatives."""
    z = _causal_filter(t, x, corner)
    return ReferenceSamples(z[:, 0], z[:, 1], z[:, 2], z[:, 3])


def _recording_at(traj: Trajectory, t: np.ndarray) -> np.ndarray:
    """A csv reference's recording interpolated linearly at ``t`` (inside the recording, :func:`_covers`)."""
    time, value = _read_csv(traj)
    _covers(traj, time, t)
    return np.interp(t, time, value)


def as_given(traj: Trajectory, t: np.ndarray) -> np.ndarray:
    """The reference as the study gives it at ``t``, before a csv recording's filter, in the loop's quantity.

    The signal :func:`sample` returns as ``position`` (``velocity`` for a velocity reference), except that a csv
    recording is the file's values interpolated linearly, not the filtered signal the loop tracks: the levels
    and instants its steps are judged against (:mod:`vdesign.steps`).
    """
    t = np.asarray(t, dtype=float)
    if traj.kind == "csv":
        return _recording_at(traj, t)
    return _signal(traj, t).position


def sample(traj: Trajectory, t: np.ndarray) -> ReferenceSamples:
    """The reference and its first three derivatives at times ``t`` [s] (``t`` evenly spaced for csv).

    A velocity reference (``quantity = "velocity"``) is returned as position (its integral from ``origin``),
    velocity, acceleration and jerk (module docstring).

    Parameters
    ----------
    traj : Trajectory
        The signal.
    t : numpy.ndarray
        Sample times [s].

    Returns
    -------
    ReferenceSamples
        Position [m] and its derivatives.
    """
    t = np.asarray(t, dtype=float)
    if traj.quantity == "velocity":
        return _velocity_samples(traj, t)
    return _signal(traj, t)


def _velocity_samples(traj: Trajectory, t: np.ndarray) -> ReferenceSamples:
    """A velocity signal as reference samples: its integral (from ``origin``), itself, its two derivatives."""
    if traj.kind == "csv" and t.size >= 2:  # the position is the filter's own integral of its velocity
        z = _causal_filter(t, _recording_at(traj, t), traj.bandwidth, integral=True)
        return ReferenceSamples(traj.origin + z[:, FILTER_ORDER], z[:, 0], z[:, 1], z[:, 2])
    v = _signal(traj, t)
    if t.size == 0 or traj.kind == "csv":
        return ReferenceSamples(np.full(t.size, traj.origin), v.position, v.velocity, v.acceleration)
    end = max(float(np.max(t)), 0.0)
    n = max(int(math.ceil(end / 1e-3)), 1) + 1  # a grid of at most 1 ms steps
    grid = np.linspace(0.0, end, n)
    vg = _signal(traj, grid).position
    from scipy.integrate import cumulative_trapezoid

    pos = traj.origin + cumulative_trapezoid(vg, grid, initial=0.0) if n > 1 else np.full(1, traj.origin)
    return ReferenceSamples(np.interp(t, grid, pos), v.position, v.velocity, v.acceleration)


def _signal(traj: Trajectory, t: np.ndarray) -> ReferenceSamples:
    """The signal (position or velocity, as ``quantity`` says) and its first three derivatives at ``t``."""
    on = (t >= traj.start).astype(float)
    tau = np.maximum(t - traj.start, 0.0)
    zeros = np.zeros_like(t)
    if traj.kind == "step":
        if traj.rise_time > 0.0:
            s0, s1, s2, s3 = _septic(tau / traj.rise_time)
            tr = traj.rise_time
            a = traj.amplitude
            return ReferenceSamples(traj.offset + a * s0, a * s1 / tr, a * s2 / tr**2, a * s3 / tr**3)
        return ReferenceSamples(traj.offset + traj.amplitude * on, zeros, zeros.copy(), zeros.copy())
    if traj.kind == "ramp":
        if not traj.rise_time > 0.0:
            raise TrajectoryError("trajectory.rise_time: a ramp needs a positive rise time (its duration)")
        rising = (tau < traj.rise_time) * on
        slope = traj.amplitude / traj.rise_time
        value = traj.offset + traj.amplitude * np.minimum(tau / traj.rise_time, 1.0)
        return ReferenceSamples(value, slope * rising, zeros, zeros.copy())
    if traj.kind == "sine":
        w = 2.0 * math.pi * traj.frequency
        amp = traj.amplitude * on
        signal = (
            amp * np.sin(w * tau),
            amp * w * np.cos(w * tau),
            -amp * w**2 * np.sin(w * tau),
            -amp * w**3 * np.cos(w * tau),
        )
        return _faded(traj, tau, signal)
    if traj.kind == "random":
        omega, phase, peak = _random_components(traj)
        arg = np.outer(tau, omega) + phase
        gain = traj.amplitude / peak
        sin0 = np.sin(arg) - np.sin(phase)  # starts at the offset
        signal = (
            gain * on * sin0.sum(axis=1),
            gain * on * (omega * np.cos(arg)).sum(axis=1),
            -gain * on * (omega**2 * np.sin(arg)).sum(axis=1),
            -gain * on * (omega**3 * np.cos(arg)).sum(axis=1),
        )
        return _faded(traj, tau, signal)
    if traj.kind == "csv":
        x = _recording_at(traj, t)
        if t.size < 2:
            return ReferenceSamples(x, zeros, zeros.copy(), zeros.copy())
        return _filtered(t, x, traj.bandwidth)
    raise TrajectoryError(f"trajectory.type: unknown trajectory {traj.kind!r}")
