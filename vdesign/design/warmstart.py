"""Convex warm start: a geometric program (cvxpy, ``gp=True``) that approximates the sizing problem.

The NLP of :mod:`vdesign.design.problem` is not convex, but its terms are close to monomials and
posynomials in the positive variables ``R, r, W, L, x_max, D``; the GP is convex in their logarithms, so it
has one optimum, found without a starting point. It seeds IPOPT. Approximations (the NLP corrects them all):

- displacement ``4 pi R x L`` per revolution (thin vanes, many vanes, :func:`vdesign.pumps.vane.displacement`'s
  limit) times ``N sin(pi/N)/pi`` (the vane-count factor of its exact slope at zero offset, without the
  vane-width term);
- leakage (:func:`vdesign.pumps.losses.leakage_paths`) with ``R - r ~ x + gap`` (the rotor gap binds) and
  the engaged slot length ``~ slot_depth / 2``: end plates ``const N h_a^3``, vane ends ``(x + gap) h_a^3 / W``,
  tips ``L h_t^3 / W``, sides ``L h_s^3 / r``;
- vane extension ``R + x - r ~ 2 x + gap`` in the vane stress;
- stator pressure force ``2 p R L`` (the half-bore resultant of :func:`vdesign.pumps.vane.stator_pressure_force`);
- natural frequency of the mean chamber volume with the whole bore ``pi R^2 L`` as pump volume (conservative);
- piston area ``pi D^2/4`` as a monomial fitted at mid-range when a rod is present;
- mass: housing block ``rho (2 (R + t + x + wall))^2 body`` with the minimum wall, plus ring and rotor
  (cavity subtraction dropped); envelope the same box; input energy: load work plus leakage, face and tip drag;
- the flow ripple is left out.

Examples
--------
>>> from vdesign.study import parse_study
>>> from vdesign.design.requirements import requirements_from_study
>>> rig = {"fluid": {"preset": "water"}, "cylinder": {"bore": "19.05 mm", "stroke": "101.6 mm"},
...        "load": {"mass": "10 kg", "viscous": "400 N*s/m"}, "pump": {"speed": "1750 rpm"},
...        "stator": {"bandwidth": "7 Hz"}}  # the thesis rig: Table I speed, Table II load, chapter II
>>> duty = {"amplitude": "5 mm", "frequency": "5 Hz", "max_pressure": "10 bar", "stator_force_limit": "150 N",
...         "stator_moving_mass": "50 g", "shaft_radius": "6 mm"}  # as studies/prototype_design.toml
>>> req = requirements_from_study(parse_study(rig | {"requirements": duty}))
>>> from vdesign.study import DesignSection
>>> z = geometric_start(req, 4, DesignSection(), "mass")
>>> bool(z is not None and z[4] > 0.2)
True
"""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign.design.problem import _duty_forces
from vdesign.design.requirements import Requirements

if TYPE_CHECKING:
    from vdesign.study import DesignSection

__all__ = ["geometric_start", "box_starts", "bounds_mm"]


def bounds_mm(req: Requirements, design: DesignSection) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the optimizer's vector [mm]."""
    pairs = [design.stator_radius, design.rotor_radius, design.vane_width, design.depth, design.max_offset]
    pairs.append(req.bore_bounds)
    lo = np.array([p[0] for p in pairs]) * 1e3
    hi = np.array([p[1] for p in pairs]) * 1e3
    return lo, hi


def box_starts(req: Requirements, design: DesignSection, count: int) -> list[np.ndarray]:
    """``count`` deterministic starts inside the box [mm] (fractions 0.5, 0.25, 0.75, 0.125, ...).

    The rotor starts just inside the bore (``r = R - x - 2 gap``), which the geometry constraints want.
    """
    lo, hi = bounds_mm(req, design)
    fractions = [0.5, 0.25, 0.75, 0.125, 0.875, 0.375, 0.625]
    starts = []
    for t in fractions[:count]:
        z = lo + t * (hi - lo)
        z[1] = np.clip(z[0] - z[4] - 2e3 * req.min_rotor_gap, lo[1], hi[1])
        starts.append(z)
    return starts


def geometric_start(req: Requirements, N: int, design: DesignSection, objective: str) -> np.ndarray | None:
    """Solve the geometric-programming approximation for vane count ``N``.

    Parameters
    ----------
    req : Requirements
        The requirement.
    N : int
        Vane count [-].
    design : DesignSection
        Bounds.
    objective : str
        ``mass``, ``envelope`` or ``input_energy``.

    Returns
    -------
    z : numpy.ndarray or None
        ``[R, r, W, L, x_max, D]`` [mm], clipped to the bounds; None when the GP is infeasible or fails.
    """
    import cvxpy as cp

    lo, hi = bounds_mm(req, design)
    key = (req, design, objective)
    cached = _CACHE.get(key)
    if cached is None:
        cached = _build_gp(req, design, objective)
        _CACHE.clear()
        _CACHE[key] = cached
    problem, v, coeff = cached
    coeff["end_plate"].value = 4.0 * N * req.slot_depth_ratio / (2.0 * math.pi * (1.0 - req.slot_depth_ratio / 2.0))
    coeff["count"].value = float(N)
    coeff["flow"].value = N * math.sin(math.pi / N) / math.pi
    try:
        # an inaccurate GP solution is still a fine start (IPOPT and the numpy re-check decide); cvxpy's
        # warning about it would only clutter the terminal
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Solution may be inaccurate", category=UserWarning)
            problem.solve(gp=True, solver=cp.CLARABEL)
    except (cp.error.SolverError, cp.error.DGPError, ValueError, ZeroDivisionError):
        return None
    if problem.status not in ("optimal", "optimal_inaccurate") or v.value is None:
        return None
    return np.clip(np.asarray(v.value, dtype=float), lo, hi)


_CACHE: dict[Any, Any] = {}


def _build_gp(req: Requirements, design: DesignSection, objective: str) -> tuple[Any, Any, dict[str, Any]]:
    """The GP with the vane-count terms as parameters (DPP: compiled once, re-solved per N)."""
    import cvxpy as cp

    lo, hi = bounds_mm(req, design)
    v = cp.Variable(6, pos=True)
    coeff = {k: cp.Parameter(pos=True, value=1.0) for k in ("end_plate", "count", "flow")}
    s = 1e-3
    R, r, W, L, x, D = (v[i] * s for i in range(6))
    mu, p, w = req.viscosity, req.max_pressure, req.speed
    gap = req.min_rotor_gap
    cl = req.clearances
    rho = req.slot_depth_ratio
    c = req.construction
    N = coeff["count"]
    # piston area as a monomial a0 (D/D0)^k (exact without a rod)
    d0 = 0.5 * (req.bore_bounds[0] + req.bore_bounds[1])
    a0 = math.pi / 4.0 * (d0**2 - req.rod**2)
    k = 2.0 * d0**2 / (d0**2 - req.rod**2)
    area = a0 * (D / d0) ** k
    q_ideal = 2.0 * w * R * x * L * coeff["flow"]
    leak = (
        coeff["end_plate"] * cl.axial**3 / (12.0 * mu)
        + 4.0 * (x + gap) * cl.axial**3 / (12.0 * mu * W)
        + 2.0 * L * cl.tip**3 / (12.0 * mu * W)
        + 2.0 * L * cl.side**3 / (12.0 * mu * rho * r)
    )
    demand = (1.0 + req.flow_margin) * req.amplitude * 2.0 * math.pi * req.frequency * area
    moving = c.graphite_density * math.pi * (2.0 * R * c.stator_wall + c.stator_wall**2) * L + req.stator_moving_mass
    w_t = 2.0 * math.pi * req.natural_frequency_ratio * req.frequency
    volume = req.dead_volume + area * req.stroke / 2.0 + req.port_volume + math.pi * R**2 * L / 2.0
    cons = [
        v >= lo,
        v <= hi,
        (demand + leak * p) / q_ideal <= 1.0,
        leak * p / q_ideal <= 1.0 - req.min_volumetric_efficiency,
        (r + x + gap) / R <= 1.0,
        N * W / (req.max_slot_fraction * 2.0 * math.pi * r) <= 1.0,
        2.0 * (R + x) / ((2.0 + rho) * r) <= 1.0,
        (req.shaft_radius + req.min_hub_wall) / ((1.0 - rho) * r) <= 1.0,
        3.0 * p * (2.0 * x + gap) ** 2 / (req.vane_stress_limit * W**2) <= 1.0,
        p * R / (c.stator_wall * req.ring_stress_limit) <= 1.0,
        (moving * x * (2.0 * math.pi * req.bandwidth) ** 2 + req.stator_friction * 2.0 * p * L * R)
        / req.stator_force_limit
        <= 1.0,
        volume * req.mass * w_t**2 / (2.0 * req.bulk_modulus * area**2) <= 1.0,
        w * (R + x) / req.tip_speed_limit <= 1.0,
    ]
    body = 2.0 * c.end_plate_thickness + 2.0 * c.end_wall
    side = 2.0 * (R + c.stator_wall + x + c.min_housing_wall)
    cost: Any
    if objective == "mass":
        cost = (
            c.housing_density * side**2 * (L + body)
            + c.graphite_density * math.pi * 2.0 * R * c.stator_wall * L
            + c.steel_density * math.pi * r**2 * L
        )
    elif objective == "envelope":
        cost = side**2 * (L + body + c.shaft_extension)
    else:
        force, vel, dt = _duty_forces(req, 32)
        p2 = float(np.sum((force / a0) ** 2) * dt)
        period = 1.0 / req.frequency
        drag = (
            math.pi * mu * w * r**4 / cl.axial + N * mu * w * R**2 * W * L / cl.tip
        ) * w * period + req.losses.seal_torque * w * period
        cost = leak * p2 + drag + max(float(np.sum(force * vel) * dt), 1e-9)
    return cp.Problem(cp.Minimize(cost), cons), v, coeff
