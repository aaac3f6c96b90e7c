"""Small-amplitude frequency response of the closed loop: measured on the simulated loop, beside the linear model's.

Measured (:func:`measured_response`): a stepped sine. At each frequency the study's own loop
(:func:`vdesign.assemble.setup_from_study` of the study as written: the nonlinear plant as simulated, with what its
duty sizes and tunes, not resized or retuned to the test sine) tracks ``x_d = x_0 + A sin(2 pi f t)`` about the
start position ``x_0`` (``[cylinder] initial_position``; the trajectory's offset is not taken), faded in over
:data:`FADE_PERIODS` periods (the C3 envelope of :mod:`vdesign.trajectory`), left to settle, and the
fundamental of the measured position and of the reference is fitted by least squares over the last
:data:`FIT_PERIODS` whole periods (``y ~ c + a cos(w t) + b sin(w t)``); the gain is the ratio of the two
amplitudes and the phase their difference. The residual of the fit (harmonics, drift, noise) is reported as
``distortion_pct`` of the fundamental: a large one says the loop is not linear at that amplitude (saturation,
cavitation, a boundary layer left). The settling time is the linear model's (five time constants of its slowest
closed-loop pole), at least :data:`SETTLE_PERIODS` periods.

A swept sine (chirp) was not used: the compiled loop runs some 100-300 times faster than real time
(:mod:`vdesign.simulation`), so the 13 default frequencies of the thesis rig take 1-3 s (7 s on a stiff oil
circuit with air, most of it building the loop), and a stepped sine measures every frequency in steady state,
with its distortion; a chirp's estimate carries the loop's transient at every frequency and needs a window
against leakage, which blurs a resonance.

Default amplitude (:func:`default_amplitude`): :data:`AMPLITUDE_FRACTION` (1 %) of the cylinder's stroke, the
small-signal amplitude actuator data sheets quote the response at; a plant without a stroke (``[plant] type =
"linear"``) takes the same fraction of ``[trajectory] amplitude``.

Linear model (:func:`linear_loop`): the design's linear plant (:class:`vdesign.control.tuning.LinearPlant`
from :func:`vdesign.assemble.linear_plant_from_study`, mid-stroke, chambers at their static pressures, the
plant *as built*: the plant's own flow gain, bulk modulus, damping and leakage, not the controller's model of
them; eq 3-3 for ``[plant] type = "linear"``), discretised exactly with the zero-order hold at the control rate,
with its transport delay in whole samples, closed by the controller's own discrete law linearised about the
operating point (CasADi Jacobians of :meth:`vdesign.control.base.Controller.law`, the same law the simulation
runs). For a PID or Smith-PID that is the law itself (below saturation); ``T = L_r/(1 + L)`` with ``L`` the loop
broken at the command. For the integral SMC it is the law inside its boundary layer: with a perfect model its
error dynamics ``(p + lambda)^3 int(e) = 0`` make the reference-to-output response 1 at every frequency;
what remains in the linear prediction is what the law does not cancel: the hold and delay, the stator it
neglects or inverts through filtered differences, the hydraulic mode a quasi-static law leaves out, and the
difference between the controller's model and the plant as built. Coulomb friction is left out of both the
plant and the law's model: a relay has no small-signal gain (the smoothed law's slope at rest, ``F_c/v_c``, is
no sine's). Gain and phase margins are those of ``L`` (:func:`vdesign.control.tuning.loop_margins`) for the
linear laws (:data:`LINEAR_LAWS`). What the linear model cannot show is the actuator's travel: a sine of
amplitude ``A`` asks the linear loop for a command ``A |U/X_d|``, reported over the travel
(``linear_command_pct``); above 100 % the measured response is the saturated loop's. On the thesis rig (700 kPa
with air, ``w_h`` = 2.9 Hz) the SMC cancels the plant to beyond 20 Hz in the linear model, and the 0.7 mm
stator travel sets the measured -3 dB point at 1 mm (about 5.5 Hz).

Examples
--------
>>> import numpy as np
>>> t = np.arange(2000) / 1000.0
>>> ref, y = np.sin(2 * np.pi * 2.0 * t), 0.5 * np.sin(2 * np.pi * 2.0 * t - np.pi / 4) + 0.1
>>> g, resid = fit_fundamental(t, y, 2.0)
>>> r, _ = fit_fundamental(t, ref, 2.0)
>>> round(abs(g / r), 6), round(float(np.degrees(np.angle(g / r))), 6)
(0.5, -45.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vdesign import glossary
from vdesign.display import Displayed
from vdesign.errors import VdesignError, VdesignWarning

__all__ = [
    "FrequencyResponse",
    "LinearLoop",
    "measured_response",
    "linear_loop",
    "default_amplitude",
    "default_frequencies",
    "fit_fundamental",
    "bandwidth",
    "AMPLITUDE_FRACTION",
]

#: Default sine amplitude as a fraction of the cylinder stroke (of ``[trajectory] amplitude`` without one) [-].
AMPLITUDE_FRACTION = 0.01
#: Periods over which the sine is faded in (C3 envelope, :mod:`vdesign.trajectory`).
FADE_PERIODS = 2
#: Least periods left to settle after the fade-in before the fit.
SETTLE_PERIODS = 3
#: Whole periods the fundamental is fitted over.
FIT_PERIODS = 4
#: Longest settling time taken from the linear model's slowest pole [s] (a pole near 1 would ask for hours).
MAX_SETTLE = 30.0
#: Controller types whose law is linear below saturation: their loop's classical margins are reported.
LINEAR_LAWS = ("pid", "smith-pid")
#: Frequencies of the default grid.
GRID_POINTS = 13
#: Distance from 1 within which a closed-loop pole is a conserved quantity, not a mode (:class:`LinearLoop`).
CONSERVED_TOL = 1e-9
#: The -3 dB level [dB].
HALF_POWER_DB = -20.0 * math.log10(math.sqrt(2.0))


# ------------------------------------------------------------------------------------------------ the fit
def fit_fundamental(t: NDArray[np.float64], y: NDArray[np.float64], frequency: float) -> tuple[complex, float]:
    """Least-squares fundamental of ``y(t)`` at ``frequency`` [Hz]: its phasor and the residual's rms.

    ``y ~ c + a cos(w t) + b sin(w t)``; the phasor is ``a - j b`` (``Re(Y e^(j w t))``), so the ratio of two
    phasors is the gain and phase of one signal against the other.

    Returns
    -------
    (complex, float)
        Phasor [unit of ``y``] and rms of ``y`` minus the fit [unit of ``y``].
    """
    w = 2.0 * math.pi * frequency
    basis = np.column_stack([np.ones_like(t), np.cos(w * t), np.sin(w * t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    resid = y - basis @ coef
    return complex(coef[1], -coef[2]), float(np.sqrt(np.mean(resid**2)))


def bandwidth(frequencies: NDArray[np.float64], gain_db: NDArray[np.float64]) -> float:
    """The first frequency at which the gain falls through -3 dB [Hz], interpolated linearly in ``log f``.

    ``inf`` when the gain stays above -3 dB over the whole grid (the bandwidth lies above its top), ``nan``
    when it is below -3 dB already at the lowest frequency (or no point was measured).

    Examples
    --------
    >>> f = np.array([1.0, 10.0, 100.0])
    >>> round(bandwidth(f, np.array([0.0, -2.0, -4.0])), 3)  # -3.0103 dB: 0.505 of a decade above 10 Hz
    32.0
    >>> bandwidth(f, np.array([0.0, -1.0, -2.0])), bandwidth(f, np.array([-5.0, -6.0, -7.0]))
    (inf, nan)
    """
    f, g = np.asarray(frequencies, float), np.asarray(gain_db, float)
    ok = np.isfinite(g)
    f, g = f[ok], g[ok]
    if f.size == 0 or g[0] < HALF_POWER_DB:
        return math.nan
    below = np.flatnonzero(g < HALF_POWER_DB)
    if below.size == 0:
        return math.inf
    k = int(below[0])
    s = (HALF_POWER_DB - g[k - 1]) / (g[k] - g[k - 1])
    return float(10.0 ** (math.log10(f[k - 1]) + s * (math.log10(f[k]) - math.log10(f[k - 1]))))


def _phase_at(frequencies: NDArray[np.float64], phase_deg: NDArray[np.float64], frequency: float) -> float:
    f, p = np.asarray(frequencies, float), np.asarray(phase_deg, float)
    ok = np.isfinite(p)
    f, p = f[ok], p[ok]
    if f.size == 0 or not (f[0] * (1 - 1e-9) <= frequency <= f[-1] * (1 + 1e-9)):
        span = f"{f[0]:g} to {f[-1]:g} Hz" if f.size else "no frequency"
        raise VdesignError(f"{frequency:g} Hz is outside the measured grid ({span}): measure it (frequencies=...)")
    return float(np.interp(math.log10(frequency), np.log10(f), p))


# ------------------------------------------------------------------------------------------------ linear model
@dataclass(frozen=True)
class LinearLoop:
    """The linear model's closed loop of a study (:func:`linear_loop`), discrete at the control rate.

    Attributes
    ----------
    a, b, c : ndarray
        Closed loop ``s+ = a s + b r``, ``x = c s`` from the reference ``r = [x_d, x_d', x_d'', x_d''']``
        (deviations from the operating point) to the sampled position.
    c_u, d_u : ndarray
        The command ``u = c_u s + d_u r`` [command units].
    limit : float
        Command limit (stator travel) [command units].
    dt : float
        Sample time [s].
    loop : callable
        ``loop(f) -> L`` at frequencies ``f`` [Hz]: the loop broken at the command (``u = -L u``).
    model : str
        One line: which plant and controller the model is.
    """

    a: NDArray[np.float64]
    b: NDArray[np.float64]
    c: NDArray[np.float64]
    c_u: NDArray[np.float64]
    d_u: NDArray[np.float64]
    limit: float
    dt: float
    loop: Any
    model: str

    def response(self, frequencies: Any) -> NDArray[np.complex128]:
        """Reference-to-position ``T`` at ``frequencies`` [Hz] (a sampled sine and its derivatives in)."""
        return self._through(frequencies, self.c, np.zeros((1, 4)))

    def command(self, frequencies: Any) -> NDArray[np.complex128]:
        """Reference-to-command ``U/X_d`` at ``frequencies`` [Hz] [command units per m]."""
        return self._through(frequencies, self.c_u, self.d_u)

    def _through(self, frequencies: Any, c: NDArray, d: NDArray) -> NDArray[np.complex128]:
        from vdesign.control.loop import frequency_response

        f = np.atleast_1d(np.asarray(frequencies, float))
        g = frequency_response(self.a, self.b, c, d, self.dt, f)[:, 0, :]
        w = 2.0 * math.pi * f
        phasor = np.column_stack([np.ones_like(w), 1j * w, -(w**2), -1j * w**3])  # d^k/dt^k of e^(j w t)
        return np.sum(g * phasor, axis=1)

    def _poles(self) -> NDArray[np.float64]:
        """Magnitudes of the closed-loop poles, less those at 1 to rounding (:data:`CONSERVED_TOL`): a conserved
        quantity (the chambers' total mass in a closed circuit, a Smith model's integrator) no input moves."""
        poles = np.linalg.eigvals(self.a)
        return np.abs(poles[np.abs(poles - 1.0) > CONSERVED_TOL])

    @property
    def stable(self) -> bool:
        """Every closed-loop pole inside the unit circle (conserved quantities aside)."""
        return bool(np.max(self._poles(), initial=0.0) < 1.0)

    @property
    def settling_time(self) -> float:
        """Five time constants of the slowest closed-loop pole [s] (``inf`` for an unstable loop)."""
        slow = float(np.max(self._poles(), initial=0.0))
        if slow >= 1.0:
            return math.inf
        if slow <= 0.0:
            return 0.0
        return 5.0 * (-self.dt / math.log(slow))

    def margins(self) -> tuple[float, float, float]:
        """Phase margin [deg], gain margin [-] and gain crossover [Hz] of ``L`` up to the Nyquist frequency.

        The worst of every crossing (:func:`vdesign.control.tuning.loop_margins`). For an SMC's linearisation the
        loop gain crosses unity more than once and its open loop holds the law's model feedback: a negative
        phase margin of a stable closed loop is possible there, so they are not reported for it.
        """
        from vdesign.control.tuning import loop_margins

        nyquist = 0.5 / self.dt
        f = np.logspace(math.log10(nyquist) - 5.0, math.log10(nyquist * 0.999), 6000)
        big_l = self.loop(f)
        pm, gm = loop_margins(2.0 * math.pi * f, big_l)
        mag = np.abs(big_l)
        cross = np.flatnonzero(np.diff(np.sign(mag - 1.0)) != 0)
        fc = float(f[cross[-1]]) if cross.size else math.nan
        return pm, gm, fc


def _zoh(a: NDArray[np.float64], b: NDArray[np.float64], dt: float) -> tuple[NDArray, NDArray]:
    """Exact zero-order-hold discretisation of ``x' = a x + b u`` (Franklin, Powell & Workman sec. 4.3.3)."""
    from scipy.linalg import expm

    n, m = a.shape[0], b.shape[1]
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = a, b
    e = expm(big * dt)
    return e[:n, :n], e[:n, n:]


#: Measurements a linearised law may read, in this order (the plant outputs :mod:`vdesign.plants` names).
_MEASURED = ("position", "velocity", "acceleration", "pressure_a", "pressure_b", "offset")


def _plant_model(study: Any, plant: Any, params: Any) -> tuple[NDArray, NDArray, NDArray, NDArray, float, str]:
    """Continuous ``(A, B)`` and the measurement map ``m = Cm x + Dm u_held`` of the linear plant, its transport
    delay [s] and a one-line description; rows of ``Cm``/``Dm`` follow :data:`_MEASURED`."""
    from vdesign.plants.linear import LinearParams
    from vdesign.plants.pump_cylinder import PumpCylinderParams

    if isinstance(params, LinearParams):
        a = np.array([[0.0, 1.0], [0.0, -params.pole]])
        b = np.array([[0.0], [params.gain]])
        cm = np.array([[1, 0], [0, 1], [0, -params.pole], [0, 0], [0, 0], [0, 0]], dtype=float)
        dm = np.array([[0], [0], [params.gain], [0], [0], [1]], dtype=float)
        text = f"eq 3-3 plant {params.gain:g}/(s(s+{params.pole:g})) e^(-{params.delay:g} s)"
        return a, b, cm, dm, float(params.delay), text
    if not isinstance(params, PumpCylinderParams):
        raise VdesignError(f"no linear model of the {plant.name} plant here (pump-cylinder and linear plants)")
    from vdesign.assemble import linear_plant_from_study

    # the plant as built: the controller's model values ([controller] pump_constant, ...) are not the plant's
    ctl = study.controller.model_copy(
        update={"pump_constant": None, "bulk_modulus": None, "damping": None, "leakage_factor": None}
    )
    lin = linear_plant_from_study(study.model_copy(update={"controller": ctl}), plant, params)
    a, b, _ = lin.statespace()
    n = a.shape[0]
    cm = np.zeros((len(_MEASURED), n))
    dm = np.zeros((len(_MEASURED), 1))
    cm[0, 0] = cm[1, 1] = cm[3, 2] = cm[4, 3] = 1.0
    cm[2] = a[1]  # v' of the linear model (no direct term: the command acts through the pressures)
    if n > 4:
        cm[5, 4] = 1.0  # the stator's offset
    else:
        dm[5, 0] = 1.0  # an ideal stator: the offset is the held command
    text = (f"linear pump-cylinder at mid-stroke (w_h {lin.natural_frequency / (2 * math.pi):.3g} Hz, "
            f"stator {'ideal' if n == 4 else f'{lin.actuator_bandwidth / (2 * math.pi):.3g} Hz'})")  # fmt: skip
    return a, b, cm, dm, float(lin.delay), text


def _law_jacobians(ctl: Any, meas0: dict[str, float], ref0: float) -> tuple[NDArray, ...]:
    """``(F, Gm, Gr, H, Jm, Jr)`` of ``xc+ = F xc + Gm m + Gr r``, ``u = H xc + Jm m + Jr r`` at the operating
    point: the controller's law linearised (CasADi), its state first run to rest at the operating point."""
    import casadi as ca

    from vdesign.control.base import Reference

    nc = int(ctl.n_states)
    r0 = np.array([ref0, 0.0, 0.0, 0.0])
    xc0 = np.asarray(ctl.initial_state(), float)
    for _ in range(nc + 2):  # flags and filters to their steady values (the PID's "started" flag)
        _, nxt = ctl.law(xc0, 0.0, meas0, Reference(*r0))
        xc0 = np.asarray(nxt, float).reshape(-1)
    xc = ca.SX.sym("xc", nc)
    m = ca.SX.sym("m", len(_MEASURED))
    r = ca.SX.sym("r", 4)
    meas: dict[str, Any] = dict(meas0) | {name: m[i] for i, name in enumerate(_MEASURED)}
    u, nxt = ctl.law(xc if nc else np.zeros(0), 0.0, meas, Reference(r[0], r[1], r[2], r[3]))
    nxt = ca.vertcat(*[nxt[i] for i in range(nc)]) if nc else ca.SX.zeros(0, 1)
    u = ca.SX(u)
    fun = ca.Function("lin", [xc, m, r], [ca.jacobian(nxt, xc), ca.jacobian(nxt, m), ca.jacobian(nxt, r),
                                          ca.jacobian(u, xc), ca.jacobian(u, m), ca.jacobian(u, r)])  # fmt: skip
    m0 = np.array([meas0[name] for name in _MEASURED], float)
    out = fun(xc0, m0, r0)
    return tuple(np.array(o, dtype=float).reshape(o.shape) for o in out)


def linear_loop(study: Any) -> LinearLoop:
    """The linear model's closed loop of ``study`` (module docstring).

    Raises
    ------
    ValueError
        When the plant or the controller has no linear model here (one line: valve-cylinder, state-space and
        identified plants, a stepper-driven swashplate, a velocity loop, a controller other than PID, Smith-PID
        and SMC).
    """
    from dataclasses import replace

    from vdesign.assemble import controller_from_study, plant_from_study
    from vdesign.hydraulics.load import Load

    if study.trajectory.quantity != "position":
        raise VdesignError('the frequency response is of a position loop ([trajectory] quantity = "position")')
    if study.swashplate is not None:
        raise VdesignError("no linear model of a stepper-driven swashplate (its steps are not a linear law)")
    if study.controller.type not in (*LINEAR_LAWS, "smc"):
        raise VdesignError(f"no linear model of the {study.controller.type} controller here (pid, smith-pid, smc)")
    plant, params = plant_from_study(study)
    if isinstance(getattr(params, "load", None), Load) and params.load.coulomb != 0.0:
        # Coulomb friction is a relay: no small-signal gain; the smoothed law's slope at rest is F_c/v_c, which
        # no sine of a finite amplitude sees. Left out of the law's model as the linear plant leaves it out.
        params = replace(params, load=replace(params.load, coulomb=0.0))
    ctl = controller_from_study(study, plant, params)
    a, b, cm, dm, delay, text = _plant_model(study, plant, params)
    dt = 1.0 / study.simulation.control_rate
    ad, bd = _zoh(a, b, dt)
    d = int(round(delay / dt))
    x0 = np.asarray(plant.initial_state(params), float)
    outs = plant.outputs(x0, 0.0, params)
    meas0 = {k: float(v) for k, v in outs.items()}
    for name in _MEASURED:
        if not math.isfinite(meas0.get(name, math.nan)):
            meas0[name] = 0.0  # not measured by this plant (the linear plant's pressures): no law reads it
    ff, gm, gr, hh, jm, jr = _law_jacobians(ctl, meas0, float(x0[0]))
    # loop state [plant x (n), delay line (d), held input (1), controller (nc)]; u = H xc + Jm m + Jr r
    n, nc = ad.shape[0], ff.shape[0]
    ns = n + d + 1 + nc
    # the plant's measurement in loop states
    meas_map = np.zeros((len(_MEASURED), ns))
    meas_map[:, :n] = cm
    meas_map[:, n + d] = dm[:, 0]
    u_row = np.zeros((1, ns))
    u_row[0, n + d + 1 :] = hh[0] if nc else 0.0
    u_row += jm @ meas_map
    big_a = np.zeros((ns, ns))
    big_b = np.zeros((ns, 4))
    # the input the plant receives: the oldest of the delay line, or u itself without a delay
    if d > 0:
        plant_in = np.zeros((1, ns))
        plant_in[0, n] = 1.0
        plant_in_r = np.zeros((1, 4))
    else:
        plant_in, plant_in_r = u_row, jr
    big_a[:n] = ad @ np.eye(n, ns) + bd @ plant_in
    big_b[:n] = bd @ plant_in_r
    for i in range(d - 1):
        big_a[n + i, n + i + 1] = 1.0
    if d > 0:
        big_a[n + d - 1] = u_row[0]
        big_b[n + d - 1] = jr[0]
    big_a[n + d] = plant_in[0]
    big_b[n + d] = plant_in_r[0]
    if nc:
        big_a[n + d + 1 :] = ff @ np.eye(nc, ns, n + d + 1) + gm @ meas_map
        big_b[n + d + 1 :] = gr
    c = np.zeros((1, ns))
    c[0, 0] = 1.0
    limit = float(plant.input_limit(params))

    def loop(f: Any) -> NDArray[np.complex128]:
        """``L(z)``: the command through the plant and the law's feedback back to the command, negated."""
        from vdesign.control.loop import frequency_response

        f = np.atleast_1d(np.asarray(f, float))
        z = np.exp(2j * math.pi * f * dt)
        p_m = frequency_response(ad, bd, cm, np.zeros((len(_MEASURED), 1)), dt, f)[:, :, 0]
        p_m = (p_m + dm[:, 0][None, :] / z[:, None]) * z[:, None] ** (-d)  # held input, delay line
        k_m = frequency_response(ff, gm, hh, jm, dt, f)[:, 0, :] if nc else np.broadcast_to(jm[0], p_m.shape)
        return -np.sum(k_m * p_m, axis=1)

    kind = study.controller.type
    return LinearLoop(a=big_a, b=big_b, c=c, c_u=u_row, d_u=jr, limit=limit, dt=dt, loop=loop,
                      model=f"{text}, {kind} law linearised")  # fmt: skip


# ------------------------------------------------------------------------------------------------ measured
@dataclass(frozen=True)
class ResponsePoint:
    """One frequency of the stepped sine.

    Attributes
    ----------
    frequency : float
        [Hz].
    gain : complex
        Measured position phasor over the reference's (NaN when the run did not complete).
    distortion : float
        Rms of the fit's residual over the rms of the fundamental [-].
    saturated : float
        Share of samples with the command at its limit [-].
    status, message : str
        The run's.
    """

    frequency: float
    gain: complex
    distortion: float
    saturated: float
    status: str
    message: str


@dataclass(frozen=True, repr=False)
class FrequencyResponse(Displayed):
    """Measured closed-loop frequency response of a study and its linear model's (:func:`measured_response`).

    Attributes
    ----------
    name : str
        Study name.
    amplitude : float
        Sine amplitude [m].
    amplitude_rule : str
        How the amplitude was chosen (one line).
    frequencies : ndarray
        [Hz], increasing.
    gain_db, phase_deg : ndarray
        Measured position over reference [dB], [deg] (phase unwrapped from the lowest frequency).
    linear_gain_db, linear_phase_deg : ndarray
        The linear model's (NaN without one).
    linear_command : ndarray
        Command amplitude the linear loop asks at ``amplitude``, over the command limit [-] (above 1 the
        actuator saturates and the linear prediction does not hold at this amplitude; 0 without a limit).
    points : tuple of ResponsePoint
        Per frequency: distortion, saturation, run status.
    linear_model : str
        What the linear model is, or why there is none.
    phase_margin, gain_margin, crossover : float
        Of the linear loop [deg], [-], [Hz], for a linear law (:data:`LINEAR_LAWS`); NaN for another (the SMC:
        :meth:`LinearLoop.margins` gives those of its linearisation) or without a linear model.
    wall_time : float
        Time the measurement took [s].
    linear : LinearLoop or None
        The linear model itself (for a finer curve than the grid).
    warnings : tuple of VdesignWarning
        The run's diagnostics (:mod:`vdesign.diagnostics`), as the CLI prints them after ``warning:``.
    defaults_used : tuple of str
        The stated-rule defaults the run took (``key = value unit (rule)``).
    """

    name: str
    amplitude: float
    amplitude_rule: str
    frequencies: NDArray[np.float64]
    gain_db: NDArray[np.float64]
    phase_deg: NDArray[np.float64]
    linear_gain_db: NDArray[np.float64]
    linear_phase_deg: NDArray[np.float64]
    linear_command: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    points: tuple[ResponsePoint, ...] = ()
    linear_model: str = ""
    phase_margin: float = math.nan
    gain_margin: float = math.nan
    crossover: float = math.nan
    wall_time: float = 0.0
    linear: LinearLoop | None = None

    warnings: tuple[VdesignWarning, ...] = ()
    defaults_used: tuple[str, ...] = ()

    def _display_items(self) -> dict[str, Any]:
        return {
            "study": self.name,
            "frequencies": len(self.frequencies),
            "bandwidth_Hz": self.bandwidth,
            "amplitude_mm": glossary.to_unit(self.amplitude, "_mm"),
            "phase_margin_deg": self.phase_margin,
        }

    @property
    def bandwidth(self) -> float:
        """Measured -3 dB bandwidth [Hz] (:func:`bandwidth`: ``inf`` above the grid, ``nan`` below it)."""
        return bandwidth(self.frequencies, self.gain_db)

    @property
    def travel_frequency(self) -> float:
        """Lowest frequency at which the linear loop's command at :attr:`amplitude` reaches the actuator's travel
        [Hz], on a fine grid over the measured span: ``inf`` when it stays below it, NaN without a linear model or
        a command limit. Above it the loop saturates and the linear prediction stops holding; the measured gain
        falls as the saturation deepens (measured at 1 mm: thesis rig SMC, 7 Hz stator, travel 5.2 Hz and -3 dB
        at 5.5 Hz; ideal stator 5.9 and 7.4 Hz)."""
        if self.linear is None or not math.isfinite(self.linear.limit):
            return math.nan
        f = np.logspace(math.log10(self.frequencies[0]), math.log10(self.frequencies[-1]), 400)
        level = 20.0 * np.log10(self.amplitude * np.abs(self.linear.command(f)) / self.linear.limit)
        # the first rise through 0 dB, as bandwidth() finds the first fall through -3 dB
        if level[0] >= 0.0:
            return float(f[0])
        return bandwidth(f, HALF_POWER_DB - level)

    @property
    def peak_db(self) -> float:
        """Largest measured gain [dB] (a resonance peak when above 0; NaN when nothing was measured)."""
        g = self.gain_db[np.isfinite(self.gain_db)]
        return float(np.max(g)) if g.size else math.nan

    @property
    def linear_bandwidth(self) -> float:
        """The linear model's -3 dB bandwidth on the same grid [Hz] (same conventions)."""
        return bandwidth(self.frequencies, self.linear_gain_db)

    def phase_lag(self, frequency: float) -> float:
        """Measured phase lag at ``frequency`` [Hz] (positive when the position lags) [deg], interpolated in
        ``log f``; ValueError outside the grid."""
        return -_phase_at(self.frequencies, self.phase_deg, frequency)

    def linear_phase_lag(self, frequency: float) -> float:
        """The linear model's phase lag at ``frequency`` [Hz] [deg] (as :meth:`phase_lag`)."""
        return -_phase_at(self.frequencies, self.linear_phase_deg, frequency)

    @property
    def ok(self) -> bool:
        """Every run completed."""
        return all(p.status == "ok" for p in self.points)

    def to_frame(self) -> Any:
        """One row per frequency (glossary columns)."""
        import pandas as pd

        return pd.DataFrame(
            {
                "frequency_Hz": self.frequencies,
                "amplitude_mm": np.full(self.frequencies.size, glossary.to_unit(self.amplitude, "_mm")),
                "gain_dB": self.gain_db,
                "phase_deg": self.phase_deg,
                "linear_gain_dB": self.linear_gain_db,
                "linear_phase_deg": self.linear_phase_deg,
                "linear_command_pct": glossary.to_unit(self.linear_command, "_pct"),
                "distortion_pct": [100.0 * p.distortion for p in self.points],
                "saturated_pct": [100.0 * p.saturated for p in self.points],
                "status": [p.status for p in self.points],
            }
        )

    def summary(self) -> str:
        """One line: both bandwidths and the linear loop's margins."""

        def bw(value: float) -> str:
            if not np.isfinite(self.gain_db).any():
                return "not measured (no run completed)"
            if math.isinf(value):
                return f"above {self.frequencies[-1]:.3g} Hz"
            if math.isnan(value):
                return f"below {self.frequencies[0]:.3g} Hz"
            return f"{value:.3g} Hz"

        linear_bw = bw(self.linear_bandwidth) if self.linear is not None else "none"
        text = (f"{self.name}: -3 dB bandwidth {bw(self.bandwidth)} measured at {self.amplitude * 1e3:.3g} mm, "
                f"linear model {linear_bw}")  # fmt: skip
        if self.peak_db > -HALF_POWER_DB:
            k = int(np.nanargmax(self.gain_db))
            text += f"; resonance peak {self.peak_db:.3g} dB at {self.frequencies[k]:.3g} Hz"
        if math.isfinite(self.phase_margin) or math.isfinite(self.gain_margin):
            text += f"; linear loop: phase margin {self.phase_margin:.3g} deg, gain margin "
            text += f"{20 * math.log10(self.gain_margin):.3g} dB" if math.isfinite(self.gain_margin) else "inf"
            text += f", crossover {self.crossover:.3g} Hz"
        if math.isfinite(self.travel_frequency):
            text += (f"; the linear loop's command reaches the actuator's travel at {self.travel_frequency:.3g} Hz "
                     "at this amplitude")  # fmt: skip
        saturated = [p for p in self.points if p.saturated > 0.0]
        if saturated:
            text += (f"; the command saturated at {len(saturated)} of {len(self.points)} frequencies, from "
                     f"{saturated[0].frequency:.3g} Hz: there the measured gain and phase are the saturated loop's, "
                     "not a small-signal response (a smaller amplitude measures it)")  # fmt: skip
        return text

    def plot(self, path: Any) -> None:
        """Bode plot, measured (markers) and linear model (line), saved to ``path``."""
        import textwrap

        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (ax_g, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(7, 6.5))
        f = self.frequencies
        if self.linear is not None:
            fine = np.logspace(math.log10(f[0]), math.log10(f[-1]), 400)
            g = self.linear.response(fine)
            ax_g.semilogx(fine, 20.0 * np.log10(np.abs(g)), "-", color="C1", label="linear model")
            ax_p.semilogx(fine, _unwrapped_deg(g), "-", color="C1")
        # hollow: the command reached its limit in the run (the loop is not linear at this amplitude there)
        sat = np.array([p.saturated > 0.0 for p in self.points], dtype=bool)
        for mask, face, label in ((~sat, "C0", "simulated loop"), (sat, "none", "simulated, command saturated")):
            if mask.any():
                ax_g.semilogx(f[mask], self.gain_db[mask], "o", color="C0", mfc=face,
                              label=f"{label}, {self.amplitude * 1e3:.3g} mm")  # fmt: skip
                ax_p.semilogx(f[mask], self.phase_deg[mask], "o", color="C0", mfc=face)
        ax_g.axhline(HALF_POWER_DB, color="0.5", lw=0.8, ls="--")
        if math.isfinite(self.travel_frequency):
            for ax in (ax_g, ax_p):
                ax.axvline(self.travel_frequency, color="C3", lw=0.8, ls=":")
            ax_g.plot([], [], color="C3", lw=0.8, ls=":", label="linear command at the travel")
        ax_g.set_ylabel("gain [dB]")
        ax_p.set_ylabel("phase [deg]")
        ax_p.set_xlabel("frequency [Hz]")
        for ax in (ax_g, ax_p):
            ax.grid(True, which="both", alpha=0.3)
        ax_g.legend(fontsize=8)
        ax_g.set_title("\n".join(textwrap.wrap(self.summary(), 110)), fontsize=7)
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)


def default_amplitude(study: Any) -> tuple[float, str]:
    """The stepped sine's amplitude [m] and its rule (module docstring: 1 % of the stroke)."""
    from vdesign.assemble import plant_from_study

    _, params = plant_from_study(study)
    cyl = getattr(params, "cylinder", None)
    if cyl is not None:
        return AMPLITUDE_FRACTION * cyl.stroke, f"{AMPLITUDE_FRACTION:.0%} of the {cyl.stroke * 1e3:g} mm stroke"
    amp = float(study.trajectory.need("amplitude", "the frequency response of a plant without a stroke"))
    return AMPLITUDE_FRACTION * abs(amp), f"{AMPLITUDE_FRACTION:.0%} of the trajectory amplitude (no stroke)"


def _half_stroke(study: Any) -> float:
    """Travel from the start position to the nearer stroke end [m]; ``inf`` without a cylinder."""
    from vdesign.assemble import plant_from_study

    _, params = plant_from_study(study)
    cyl = getattr(params, "cylinder", None)
    if cyl is None:
        return math.inf
    return cyl.stroke / 2.0 - abs(getattr(params, "initial_position", 0.0))


def top_frequency(study: Any) -> float:
    """Highest frequency the control rate samples (:data:`vdesign.assemble.MIN_SAMPLES_PER_PERIOD`) [Hz]."""
    from vdesign.assemble import MIN_SAMPLES_PER_PERIOD

    return 0.999 * study.simulation.control_rate / MIN_SAMPLES_PER_PERIOD


def default_frequencies(study: Any, lin: LinearLoop | None = None) -> NDArray[np.float64]:
    """:data:`GRID_POINTS` log-spaced frequencies from a tenth to three times the linear model's -3 dB bandwidth
    [Hz], below the sampling limit (:func:`top_frequency`); without a linear bandwidth below that limit, two
    decades up to it. A resonance of the linear model above 1 dB inside that span adds its peak frequency (a
    log grid of 13 points passes a lightly damped peak by several dB)."""
    top = top_frequency(study)
    f_lin = math.nan
    if lin is not None:
        f = np.logspace(math.log10(top) - 4.0, math.log10(top), 800)
        gain = 20.0 * np.log10(np.abs(lin.response(f)))
        f_lin = bandwidth(f, gain)
    if math.isfinite(f_lin) and f_lin > 0.0:
        hi = min(3.0 * f_lin, top)
        lo = min(f_lin / 10.0, hi / 30.0)
    else:
        hi, lo = top, top / 100.0
    grid = np.logspace(math.log10(lo), math.log10(hi), GRID_POINTS)
    if lin is not None:
        inside = (f >= lo) & (f <= hi)
        if inside.any() and np.max(gain[inside]) > 1.0:
            peak = float(f[inside][np.argmax(gain[inside])])
            if np.min(np.abs(np.log10(grid / peak))) > 0.01:
                grid = np.sort(np.append(grid, peak))
    return grid


def _point_study(study: Any, frequency: float, amplitude: float, settle: float) -> Any:
    """The study with a faded-in sine of ``amplitude`` at ``frequency``, long enough to settle and fit."""
    period = 1.0 / frequency
    fade = FADE_PERIODS * period
    settle_periods = max(SETTLE_PERIODS, math.ceil(min(settle, MAX_SETTLE) / period))
    duration = fade + (settle_periods + FIT_PERIODS) * period
    traj = study.trajectory.model_copy(
        update={
            "type": "sine",
            "amplitude": amplitude,
            "frequency": frequency,
            "duration": duration,
            "start": 0.0,
            "offset": 0.0,
            "rise_time": fade,
        }  # fmt: skip
    )
    sim = study.simulation.model_copy(update={"metrics_start": fade})
    return study.model_copy(update={"trajectory": traj, "simulation": sim})


def measured_response(
    study: Any,
    frequencies: Any = None,
    amplitude: float | None = None,
    *,
    linear: bool = True,
    budget: bool = False,
) -> FrequencyResponse:
    """The closed loop's small-amplitude frequency response, stepped sine on the simulated loop (module docstring).

    Parameters
    ----------
    study : Study
        A position-tracking study; its ``[trajectory]`` is replaced by the sine (type, amplitude, frequency,
        duration, start, rise time), everything else is the study's.
    frequencies : sequence of float, optional
        [Hz], each below ``control_rate / 20`` (:func:`vdesign.assemble.check_sampling`); default
        :func:`default_frequencies`.
    amplitude : float, optional
        Sine amplitude [m]; default :func:`default_amplitude`.
    linear : bool
        Compute the linear model beside it (:func:`linear_loop`); when it has none, its columns are NaN and
        ``linear_model`` says why.
    budget : bool
        Check the work of all the runs before the first (:mod:`vdesign.budget`, as ``vdesign simulate`` does
        for one): a BudgetError above a limit.

    Returns
    -------
    FrequencyResponse

    Raises
    ------
    vdesign.study.StudyError
        A frequency the rate cannot sample, an amplitude beyond the stroke, a study that cannot run (one line).
    """
    import time
    from dataclasses import replace

    from vdesign.assemble import check_sampling, setup_from_study, trajectory_from_study
    from vdesign.simulation import simulate
    from vdesign.study import StudyError

    wall0 = time.perf_counter()
    if study.trajectory.quantity != "position":
        raise StudyError('trajectory.quantity: the frequency response is of a position loop ("position")')
    if study.controller.type == "open-loop":
        raise StudyError("controller.type: open-loop has no loop to measure (its reference is the stator offset)")
    if study.plant.type == "statespace":
        raise StudyError(
            "plant.type: the frequency response is of a cylinder's position in metres; a state-space model's output "
            "is in its own units (vdesign simulate's loop.csv gives an LQG loop's)"
        )
    lin: LinearLoop | None = None
    note = ""
    if linear:
        try:
            lin = linear_loop(study)
        except ValueError as exc:
            note = f"no linear model: {exc}"
    if amplitude is None:
        amp, rule = default_amplitude(study)
    else:
        try:
            amp, rule = float(amplitude), "as given"
        except (TypeError, ValueError):
            raise StudyError(f"amplitude: must be a length in m, got {amplitude!r}") from None
        if not (math.isfinite(amp) and amp > 0.0):
            raise StudyError(f"amplitude: must be a positive length, got {amplitude!r} m")
    half = _half_stroke(study)
    if amp >= half:
        raise StudyError(f"amplitude: {amp * 1e3:g} mm reaches beyond the {half * 1e3:g} mm the piston has from its "
                         "start position to the nearer stroke end")  # fmt: skip
    if frequencies is None:
        freqs = default_frequencies(study, lin)
    else:
        try:
            freqs = np.sort(np.atleast_1d(np.asarray(frequencies, dtype=float)))
        except (TypeError, ValueError):
            raise StudyError(f"frequencies: must be numbers in Hz, got {frequencies!r}") from None
        if freqs.size == 0 or not np.all(np.isfinite(freqs) & (freqs > 0.0)):
            got = ", ".join(f"{f:g} Hz" for f in freqs) or "none"
            raise StudyError(f"frequencies: each must be a positive frequency, got {got}")
    for i, f in enumerate(freqs):
        check_sampling(float(f), study.simulation.control_rate, f"frequencies[{i}]")
    settle = lin.settling_time if lin is not None and lin.stable else 0.0
    studies = [_point_study(study, float(f), amp, settle) for f in freqs]
    if budget:
        _check_budget(studies)
    # the study's own loop, built for its own duty: what the study leaves to be sized or tuned from the duty (a
    # charge pressure, a valve and supply, the SMC's k and phi under tuning = "auto") would otherwise be sized
    # for each small test sine, and each frequency would measure another actuator
    base = setup_from_study(study)
    points = []
    for f, s in zip(freqs, studies, strict=True):
        setup = replace(base, trajectory=trajectory_from_study(s), metrics_start=s.simulation.metrics_start)
        run = simulate(setup)
        rate = s.simulation.control_rate
        n_fit = int(round(FIT_PERIODS * rate / f))
        t, y, r = run.time[-n_fit:], run.position[-n_fit:], run.reference.position[-n_fit:]
        summary = run.summary()
        if not run.ok or not np.all(np.isfinite(y)):
            points.append(ResponsePoint(float(f), complex(math.nan, math.nan), math.nan,
                                        summary.saturated_pct / 100.0, run.status, run.message))  # fmt: skip
            continue
        gy, resid = fit_fundamental(t, y, float(f))
        gr, _ = fit_fundamental(t, r, float(f))
        distortion = resid / (abs(gy) / math.sqrt(2.0)) if abs(gy) > 0 else math.inf
        points.append(ResponsePoint(float(f), gy / gr, distortion, summary.saturated_pct / 100.0, "ok",
                                    run.message))  # fmt: skip
    g = np.array([p.gain for p in points])
    gain_db = 20.0 * np.log10(np.abs(g))
    phase = _unwrapped_deg(g)
    lin_db = lin_deg = lin_cmd = np.full(freqs.size, math.nan)
    pm = gm = fc = math.nan
    model, model_note = note, ""
    if lin is not None:
        gl = lin.response(freqs)
        lin_db, lin_deg = 20.0 * np.log10(np.abs(gl)), _unwrapped_deg(gl)
        lin_cmd = amp * np.abs(lin.command(freqs)) / lin.limit if math.isfinite(lin.limit) else np.zeros(freqs.size)
        if study.controller.type in LINEAR_LAWS:
            pm, gm, fc = lin.margins()
        else:
            model_note = f"; no classical margins: the {study.controller.type} law is not linear"
        model = (lin.model if lin.stable else f"{lin.model} (UNSTABLE closed loop)") + model_note
    return FrequencyResponse(
        name=study.name,
        amplitude=amp,
        amplitude_rule=rule,
        frequencies=freqs,
        gain_db=gain_db,
        phase_deg=phase,
        linear_gain_db=lin_db,
        linear_phase_deg=lin_deg,
        linear_command=lin_cmd,
        points=tuple(points),
        linear_model=model,
        phase_margin=pm,
        gain_margin=gm,
        crossover=fc,
        wall_time=time.perf_counter() - wall0,
        linear=lin,
    )


def _check_budget(studies: list[Any]) -> None:
    """The work of every run together (:func:`vdesign.budget.estimate` of each as a ``simulate``), checked."""
    from vdesign.budget import Estimate, check, estimate

    runs = [estimate(s, "simulate") for s in studies]
    longest = max(runs, key=lambda e: e.longest)
    work = Estimate(
        "response",
        samples=sum(e.samples for e in runs),
        state_steps=sum(e.state_steps for e in runs),
        longest=longest.longest,
        states=longest.states,
        substeps=longest.substeps,
        keys=f"the frequencies (the lowest, {studies[0].trajectory.frequency:g} Hz, runs longest: "
        f"{FADE_PERIODS + SETTLE_PERIODS + FIT_PERIODS} periods or more), simulation.control_rate, the plant's "
        "stiffness",
        point_seconds=sum(e.point_seconds for e in runs),
        build_bytes=longest.build_bytes,
        what=longest.what,
    )
    check(work, force=False)


def _unwrapped_deg(g: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Phase [deg] unwrapped along the grid from its first finite point (NaN where ``g`` is NaN)."""
    out = np.full(g.size, math.nan)
    ok = np.isfinite(g)
    if ok.any():
        out[ok] = np.degrees(np.unwrap(np.angle(g[ok])))
    return out
