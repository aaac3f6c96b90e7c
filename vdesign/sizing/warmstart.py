"""Convex warm start: a geometric program (cvxpy, ``gp=True``) that approximates the sizing problem.

The NLP of :mod:`vdesign.sizing.problem` is not convex, but its terms are close to monomials and
posynomials in the positive variables ``R, r, W, L, x_max, D``; the GP is convex in their logarithms, so it
has one optimum, found without a starting point. It is IPOPT's start. Every number in it is a ``cvxpy.Parameter``
(one coefficient per posynomial term), so it is a parametrised (DPP) problem compiled once per structure and
re-solved for every vane count and sweep point in a few milliseconds. The compiled cone program is stored in
the cache folder (:class:`_ConeProgram`) and solved with Clarabel directly, so a process that finds it there
does not import cvxpy.
Approximations (the NLP corrects them all):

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
>>> from vdesign.sizing.requirements import requirements_from_study
>>> rig = {"fluid": {"preset": "water"}, "cylinder": {"bore": "19.05 mm", "stroke": "101.6 mm"},
...        "load": {"mass": "10 kg", "viscous": "400 N*s/m"}, "pump": {"speed": "1750 rpm"},
...        "stator": {"bandwidth": "7 Hz"}}  # the thesis rig: Table I speed, Table II load, chapter II
>>> duty = {"amplitude": "5 mm", "frequency": "5 Hz", "max_pressure": "10 bar", "stator_force_limit": "150 N",
...         "stator_moving_mass": "50 g", "shaft_radius": "6 mm"}  # as studies/prototype_design.toml
>>> req = requirements_from_study(parse_study(rig | {"requirements": duty}))
>>> from vdesign.schema import DesignSection
>>> z = geometric_start(req, 4, DesignSection(), "mass")
>>> bool(z is not None and z[4] > 0.2)
True
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vdesign.sizing.problem import _duty_forces
from vdesign.sizing.requirements import Requirements

if TYPE_CHECKING:
    from vdesign.schema import DesignSection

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

    Notes
    -----
    Every number of the GP is a ``cvxpy.Parameter`` (a coefficient of one posynomial term, from
    :func:`_coefficients`), so the problem is compiled once per structure (the objective, the piston-area
    exponent and which terms are zero) and re-solved for every vane count and every sweep point (DPP). The
    compiled program is kept per process and, across processes, in the cache folder (:class:`_ConeProgram`);
    a coefficient or bound that is not positive and finite gives None, as an infeasible GP does.
    """
    lo, hi = bounds_mm(req, design)
    values = _coefficients(req, design, objective, N)
    key = (objective, values["exponent"], tuple(sorted(k for k, v in values.items() if _scalar_zero(v))))
    cached = _CACHE.get(key)
    if cached is None:
        cached = _CACHE[key] = _ConeProgram.of(key, values, objective)
    z = cached.solve(
        {
            "coefficients": np.array([values[name] for name in _scalar_names(values)], dtype=float),
            "lo": np.asarray(values["lo"], dtype=float),
            "hi": np.asarray(values["hi"], dtype=float),
        }
    )
    return None if z is None else np.clip(z, lo, hi)


_CACHE: dict[Any, Any] = {}


def _scalar_zero(value: Any) -> bool:
    return np.ndim(value) == 0 and float(value) == 0.0


def _coefficients(req: Requirements, design: DesignSection, objective: str, N: int) -> dict[str, Any]:
    """The GP's numbers for ``req`` and ``N``: one coefficient per posynomial term (see the module docstring).

    ``exponent`` (the piston-area monomial's power, 2 without a rod) is structural; every other entry
    becomes a positive ``cvxpy.Parameter`` unless it is zero, when its term is left out.
    """
    lo, hi = bounds_mm(req, design)
    mu, p, w = req.viscosity, req.max_pressure, req.speed
    cl, rho, c = req.clearances, req.slot_depth_ratio, req.construction
    # piston area as a monomial a0 (D/D0)^k (exact without a rod)
    d0 = 0.5 * (req.bore_bounds[0] + req.bore_bounds[1])
    a0 = math.pi / 4.0 * (d0**2 - req.rod**2)
    k = 2.0 * d0**2 / (d0**2 - req.rod**2)
    flow = 2.0 * w * N * math.sin(math.pi / N) / math.pi  # ideal flow over R x L
    axial = cl.axial**3 / (12.0 * mu)
    leak = {  # leakage coefficient terms: const, (x + gap)/W, L/W, L/r
        "ep": 4.0 * N * rho / (2.0 * math.pi * (1.0 - rho / 2.0)) * axial,
        "ve": 4.0 * axial,
        "vt": 2.0 * cl.tip**3 / (12.0 * mu),
        "vs": 2.0 * cl.side**3 / (12.0 * mu * rho),
    }
    demand = (1.0 + req.flow_margin) * req.amplitude * 2.0 * math.pi * req.frequency * a0
    eta = 1.0 - req.min_volumetric_efficiency
    bw = (2.0 * math.pi * req.bandwidth) ** 2 / req.stator_force_limit
    w_t = 2.0 * math.pi * req.natural_frequency_ratio * req.frequency
    nat = req.mass * w_t**2 / (2.0 * req.bulk_modulus * a0**2)
    values: dict[str, Any] = {
        "exponent": k,
        "lo": lo,
        "hi": hi,
        "area": (d0 * 1e3) ** -k,
        "gap": req.min_rotor_gap,
        "flow_demand": demand / flow,
        **{f"flow_{name}": p * value / flow for name, value in leak.items()},
        **{f"eta_{name}": p * value / (flow * eta) for name, value in leak.items()},
        "fit": N / (req.max_slot_fraction * 2.0 * math.pi),
        "guide": 2.0 / (2.0 + rho),
        "hub": (req.shaft_radius + req.min_hub_wall) / (1.0 - rho),
        "vane_stress": 3.0 * p / req.vane_stress_limit,
        "ring_stress": p / (c.stator_wall * req.ring_stress_limit),
        "force_ring": c.graphite_density * math.pi * 2.0 * c.stator_wall * bw,
        "force_wall": c.graphite_density * math.pi * c.stator_wall**2 * bw,
        "force_moving": req.stator_moving_mass * bw,
        "force_friction": req.stator_friction * 2.0 * p / req.stator_force_limit,
        "nat_volume": nat * (req.dead_volume + req.port_volume),
        "nat_swept": nat * a0 * req.stroke / 2.0,
        "nat_pump": nat * math.pi / 2.0,
        "tip": w / req.tip_speed_limit,
        "wall": c.stator_wall + c.min_housing_wall,
        "body": 2.0 * c.end_plate_thickness + 2.0 * c.end_wall,
    }
    if objective == "mass":
        values.update(
            cost_housing=4.0 * c.housing_density,
            cost_ring=c.graphite_density * math.pi * 2.0 * c.stator_wall,
            cost_rotor=c.steel_density * math.pi,
        )
    elif objective == "envelope":
        values["cost_housing"] = 4.0
        values["body"] = values["body"] + c.shaft_extension
    else:
        force, vel, dt = _duty_forces(req, 32)
        p2 = float(np.sum((force / a0) ** 2) * dt)
        period = 1.0 / req.frequency
        values.update({f"cost_{name}": value * p2 for name, value in leak.items()})
        values.update(
            cost_face=math.pi * mu * w * w * period / cl.axial,
            cost_tip=N * mu * w * w * period / cl.tip,
            cost_const=req.losses.seal_torque * w * period + max(float(np.sum(force * vel) * dt), 1e-9),
        )
    return values


def _build_gp(values: dict[str, Any], objective: str) -> tuple[Any, Any, dict[str, Any]]:
    """The GP with every coefficient a parameter (DPP: compiled on the first solve, re-solved after)."""
    import cvxpy as cp

    # the scalar coefficients in one vector parameter: setting a parameter's value costs a validation each
    names = _scalar_names(values)
    coef = cp.Parameter(len(names), pos=True, name="coefficients")
    params: dict[str, Any] = {name: coef[i] for i, name in enumerate(names)}
    params.update(lo=cp.Parameter(6, pos=True, name="lo"), hi=cp.Parameter(6, pos=True, name="hi"))

    def posy(*terms: tuple[str, Any]) -> Any:
        """The sum of the nonzero terms ``coefficient * monomial``."""
        kept = [params[name] * expr for name, expr in terms if name in params]
        return sum(kept[1:], kept[0]) if kept else None

    v = cp.Variable(6, pos=True)
    s = 1e-3
    R, r, W, L, x, D = (v[i] * s for i in range(6))
    dk = params["area"] * v[5] ** values["exponent"]  # piston area over a0, (D/D0)^k
    gap_x = x + params["gap"] if "gap" in params else x
    leak = ("ep", 1.0), ("ve", gap_x / W), ("vt", L / W), ("vs", L / r)
    rxl = R * x * L
    limits = [
        posy(("flow_demand", dk / rxl), *((f"flow_{n}", e / rxl) for n, e in leak)),
        posy(("fit", W / r)),
        posy(("guide", (R + x) / r)),
        posy(("hub", 1.0 / r)),
        posy(("vane_stress", (x + gap_x) ** 2 / W**2)),
        posy(("ring_stress", R)),
        posy(("force_ring", R * L * x), ("force_wall", L * x), ("force_moving", x), ("force_friction", L * R)),
        posy(("nat_volume", dk**-2), ("nat_swept", dk**-1), ("nat_pump", R**2 * L * dk**-2)),
        posy(("tip", R + x)),
        posy(*((f"eta_{n}", e / rxl) for n, e in leak)),
    ]
    cons = [v >= params["lo"], v <= params["hi"], (r + gap_x) / R <= 1.0]
    cons += [g <= 1.0 for g in limits if g is not None]
    side = R + x + params["wall"]
    if objective in ("mass", "envelope"):
        cost = posy(("cost_housing", side**2 * (L + params["body"])), ("cost_ring", R * L), ("cost_rotor", r**2 * L))
    else:
        face, tip = r**4, R**2 * W * L
        cost = posy(*((f"cost_{n}", e) for n, e in leak), ("cost_face", face), ("cost_tip", tip))
        cost = cost + params["cost_const"]
    return cp.Problem(cp.Minimize(cost), cons), v, {"coefficients": coef, "lo": params["lo"], "hi": params["hi"]}


class _ConeProgram:
    """The GP as the cone program cvxpy compiles it to, solved with Clarabel without importing cvxpy.

    cvxpy reduces the GP (``gp=True``: logarithms of the variables and parameters) to a cone program whose
    data ``q, A, b`` are a fixed sparse linear map of the vector of log-parameters (DPP). That map depends only
    on the structure (the key of :data:`_CACHE`), so it is compiled once per machine and stored under
    :func:`vdesign.codegen.cache_dir` (``gp-<hash>.npz``, the hash of the structure, the cvxpy and scipy
    versions and this module's source); later processes load it and need neither cvxpy's import (about 0.8 s
    of CPU, most of a cold ``vdesign design``) nor its compilation. The arithmetic is cvxpy's own, step by
    step (``ParamConeProg.apply_parameters``, ``ConicSolver.apply``, ``CLARABEL.solve_via_data`` with one
    solver per structure updated in place as cvxpy's solver cache does, ``exp`` of the log-variables), so the
    start is the one ``problem.solve(gp=True, solver=cp.CLARABEL)`` gives, bit for bit
    (``tests/test_cold_start.py`` compares them).
    """

    _ARRAYS = ("q_data", "q_indices", "q_indptr", "q_shape", "a_data", "a_indices", "a_indptr", "a_shape",
               "index", "pointer", "shape", "columns", "layout")  # fmt: skip
    _PARAMETERS = ("coefficients", "lo", "hi")

    def __init__(self, arrays: dict[str, np.ndarray]) -> None:
        a = arrays
        self.q_map = (a["q_data"], a["q_indices"], a["q_indptr"])  # CSR, (n_x + 1) rows by n_param + 1
        self.a_map = (a["a_data"], a["a_indices"], a["a_indptr"])  # CSR: the values of A's and b's entries
        self.index, self.pointer = a["index"], a["pointer"]  # CSC rows and column starts of [A b]
        self.rows = int(a["shape"][0])
        self.columns = {name: (int(c), int(n)) for name, (c, n) in zip(self._PARAMETERS, a["columns"], strict=True)}
        n_x, offset, size, n_param, constant, zero, nonneg, exp = (int(n) for n in a["layout"])
        self.n_x, self.offset, self.size, self.n_param, self.constant = n_x, offset, size, n_param, constant
        self.cones = (zero, nonneg, exp)
        self.solver: Any = None

    @classmethod
    def of(cls, key: tuple[Any, ...], values: dict[str, Any], objective: str) -> _ConeProgram:
        """The program of structure ``key``: from the cache folder, else compiled by cvxpy (then stored)."""
        path = _cache_path(key)
        arrays = _load(path, cls._ARRAYS)
        if arrays is None or not _consistent(arrays):
            arrays = _compile(values, objective)
            _store(path, arrays)
        return cls(arrays)

    def data(self, values: dict[str, np.ndarray]) -> tuple[_Csc, np.ndarray, _Csc, np.ndarray] | None:
        """Clarabel's ``P, q, A, b`` for these parameter values, as cvxpy forms them; None if one is not positive.

        cvxpy's steps with scipy.sparse (``ParamConeProg.apply_parameters``, ``ConicSolver.apply``,
        ``CLARABEL.solve_via_data``), done here in the same floating-point order without importing scipy
        (0.15 s of CPU): the products of the CSR maps sum each row's terms left to right from 0.0, as
        scipy's ``csr_matvec`` and ``csr_matmat`` do; a sparse-by-sparse product leaves out zero factors
        and zero sums; densifying adds the entries into zeros in order.
        """
        # canonInterface.get_parameter_vector of the log-parameters (Dgp2Dcp.update_parameters)
        pv = np.zeros(self.n_param + 1)
        for name, (col, size) in self.columns.items():
            value = np.asarray(values[name], dtype=float)
            if value.size != size or not np.all(np.isfinite(value)) or not np.all(value > 0.0):
                return None  # cvxpy refuses a positive parameter that is not: no GP, the box starts remain
            pv[col : col + size] = np.log(value).flatten(order="F")
        pv[self.constant] = 1.0
        # q: the objective map times the parameter vector as a sparse column (csr_matmat), less the offset row
        q = _row_sums(*self.q_map, pv, skip_zero_factors=True)[: self.n_x]
        q[q == 0.0] = 0.0  # a zero sum is no entry: +0.0 in the dense vector
        # [A b] in CSC from the values of its entries (csr_matvec); A = -[A b][:, :-1], b = its last column
        values_ab = _row_sums(*self.a_map, pv, skip_zero_factors=False)
        end = int(self.pointer[self.n_x])
        A = _Csc(-values_ab[:end], self.index[:end].copy(), self.pointer[: self.n_x + 1].copy(), (self.rows, self.n_x))
        b = np.zeros(self.rows)
        np.add.at(
            b, self.index[end : int(self.pointer[self.n_x + 1])], values_ab[end : int(self.pointer[self.n_x + 1])]
        )
        empty = np.zeros(0, dtype=self.index.dtype)
        P = _Csc(np.zeros(0), empty, np.zeros(self.n_x + 1, dtype=self.pointer.dtype), (self.n_x, self.n_x))
        return P, q, A, b

    def solve(self, values: dict[str, np.ndarray]) -> np.ndarray | None:
        """``[R, r, W, L, x_max, D]`` [mm] at the GP optimum for these parameter values; None if not solved."""
        import clarabel

        data = self.data(values)
        if data is None:
            return None
        P, q, A, b = data
        zero, nonneg, exp = self.cones
        cones = ([clarabel.ZeroConeT(zero)] if zero else []) + ([clarabel.NonnegativeConeT(nonneg)] if nonneg else [])
        cones += [clarabel.ExponentialConeT() for _ in range(exp)]
        try:
            # CLARABEL.solve_via_data: the structure's solver updated with the new data, else a new one
            solver = None
            if self.solver is not None and self.solver.is_data_update_allowed():
                settings = self.solver.get_settings()
                settings.verbose = False
                try:
                    self.solver.update(P=P, q=q, A=A, b=b, settings=settings)
                    solver = self.solver
                except Exception:
                    solver = None
            if solver is None:
                settings = clarabel.DefaultSettings()
                settings.verbose = False
                solver = clarabel.DefaultSolver(P, q, A, b, cones, settings)
            result = solver.solve()
            self.solver = solver
        except Exception:  # a failed warm start is no start: IPOPT runs from the box starts
            return None
        # cvxpy's statuses optimal and optimal_inaccurate; the variable is exp of its log (Dgp2Dcp.invert)
        if str(result.status) not in ("Solved", "AlmostSolved") or result.x is None:
            return None
        return np.exp(np.asarray(result.x)[self.offset : self.offset + self.size])


@dataclass(frozen=True)
class _Csc:
    """A compressed-sparse-column matrix as Clarabel's Python binding reads one.

    The binding takes any object with ``data``, ``indices``, ``indptr``, ``shape`` and
    ``has_canonical_format`` (the attributes of ``scipy.sparse.csc_array``; ``cscmatrix_py.rs`` of
    Clarabel.rs).
    """

    data: np.ndarray
    indices: np.ndarray
    indptr: np.ndarray
    shape: tuple[int, int]

    @property
    def has_canonical_format(self) -> bool:
        """scipy's test: column pointers non-decreasing, row indices strictly increasing inside each column."""
        if np.any(np.diff(self.indptr) < 0):
            return False
        increasing = np.diff(self.indices) > 0
        starts = self.indptr[1:-1]
        starts = starts[(starts > 0) & (starts < self.indices.size)]
        increasing[starts - 1] = True  # a pair across a column boundary is no pair
        return bool(np.all(increasing))


def _row_sums(
    data: np.ndarray, indices: np.ndarray, indptr: np.ndarray, x: np.ndarray, skip_zero_factors: bool
) -> np.ndarray:
    """``y[i] = sum_k data[k] * x[indices[k]]`` over row ``i`` of a CSR map, summed left to right from 0.0.

    ``skip_zero_factors`` leaves out the terms whose ``x`` is zero (a sparse right-hand side has no entry
    there).
    """
    terms = data * x[indices]
    keep = (x[indices] != 0.0).tolist() if skip_zero_factors else None
    values = terms.tolist()
    out = np.zeros(indptr.size - 1)
    bounds = indptr.tolist()
    for i in range(indptr.size - 1):
        total = 0.0
        for k in range(bounds[i], bounds[i + 1]):
            if keep is None or keep[k]:
                total += values[k]
        out[i] = total
    return out


def _consistent(a: dict[str, np.ndarray]) -> bool:
    """The stored arrays fit together (a file that does not is compiled again, never indexed out of range)."""
    try:
        layout, columns = a["layout"], a["columns"]
        if layout.shape != (8,) or columns.shape != (3, 2) or a["shape"].shape != (2,):
            return False
        n_x, offset, size, n_param, constant = (int(v) for v in layout[:5])
        for name in ("q", "a"):
            rows, cols = (int(v) for v in a[f"{name}_shape"])
            data, indices, indptr = a[f"{name}_data"], a[f"{name}_indices"], a[f"{name}_indptr"]
            if cols != n_param + 1 or indptr.shape != (rows + 1,) or indptr[0] != 0 or np.any(np.diff(indptr) < 0):
                return False
            if data.shape != indices.shape or indptr[-1] != data.size or np.any((indices < 0) | (indices >= cols)):
                return False
        index, pointer, rows = a["index"], a["pointer"], int(a["shape"][0])
        ok = int(a["q_shape"][0]) == n_x + 1 and pointer.shape == (n_x + 2,) and pointer[0] == 0
        ok = ok and index.size == int(a["a_shape"][0]) == pointer[-1] and not np.any(np.diff(pointer) < 0)
        ok = ok and not np.any((index < 0) | (index >= rows)) and 0 <= offset and offset + size <= n_x
        ok = ok and 0 <= constant <= n_param and all(0 <= c and c + n <= n_param for c, n in columns.tolist())
        ok = ok and a["q_data"].dtype.kind == a["a_data"].dtype.kind == "f"
        # a NaN or inf entry (a damaged file) would make every warm start fail silently, never rebuilt
        return bool(ok and np.isfinite(a["q_data"]).all() and np.isfinite(a["a_data"]).all())
    except (KeyError, TypeError, ValueError, IndexError):
        return False


def _cache_path(key: tuple[Any, ...]) -> Path:
    """``gp-<hash>.npz`` in the cache folder: structure, cvxpy and scipy versions, this module's source."""
    from importlib import metadata

    from vdesign.codegen import cache_dir

    digest = hashlib.sha256(repr(key).encode())
    for package in ("cvxpy", "scipy"):
        try:
            digest.update(f"\0{package} {metadata.version(package)}".encode())
        except metadata.PackageNotFoundError:
            digest.update(f"\0{package} ?".encode())
    digest.update(b"\0" + Path(__file__).read_bytes())
    return cache_dir() / f"gp-{digest.hexdigest()[:32]}.npz"


def _load(path: Path, names: tuple[str, ...]) -> dict[str, np.ndarray] | None:
    """The stored arrays, or None when the file is missing, unreadable or incomplete (then it is rebuilt)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {name: data[name] for name in names}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None


def _store(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write the arrays atomically (own temporary file, then rename); a cache that cannot be written is skipped."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".gp-", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as handle:
                np.savez(handle, **arrays)  # type: ignore[arg-type]
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError:
        pass


def _compile(values: dict[str, Any], objective: str) -> dict[str, np.ndarray]:
    """Compile the GP with cvxpy (:func:`_build_gp`) and take out its cone program's parameter map."""
    import cvxpy as cp

    problem, v, params = _build_gp(values, objective)
    params["coefficients"].value = np.array([values[name] for name in _scalar_names(values)], dtype=float)
    params["lo"].value, params["hi"].value = values["lo"], values["hi"]
    data, chain, inverse = problem.get_problem_data(cp.CLARABEL, gp=True)
    program = data[cp.settings.PARAM_PROB]
    names = [type(r).__name__ for r in chain.reductions]
    dgp = chain.reductions[names.index("Dgp2Dcp")]
    stuffing = inverse[names.index("ConeMatrixStuffing")]
    dims = program.cone_dims
    # what the solve replays and nothing else (attributes that older cvxpy versions lack count as empty)
    others = [getattr(dims, name, ()) for name in ("soc", "psd", "p3d", "pnd")]
    quadratic = getattr(program, "P", None)
    bounds = [getattr(program, name, None) for name in ("lb_tensor", "ub_tensor")]
    if any(len(c) for c in others) or (quadratic is not None and quadratic.nnz) or any(b is not None for b in bounds):
        raise RuntimeError("the warm-start GP compiled to cones or terms that _ConeProgram does not replay")
    if program.reduced_A.mapping_nonzero is not None:
        raise RuntimeError("the warm-start GP compiled with explicit zeros kept in A")
    log_param = {name: dgp.canon_methods._parameters[params[name]].id for name in _ConeProgram._PARAMETERS}
    columns = [(program.param_id_to_col[i], program.param_id_to_size[i]) for i in log_param.values()]
    q, a = program.q, program.reduced_A.reduced_mat
    index, pointer, shape = program.reduced_A.problem_data_index
    constant = program.param_id_to_col[-1]  # cvxpy.lin_ops.lin_op.CONSTANT_ID
    offset = stuffing.var_offsets[dgp.canon_methods._variables[v].id]
    layout = (program.x.size, offset, v.size, program.total_param_size, constant, dims.zero, dims.nonneg, dims.exp)
    return {
        "q_data": q.data, "q_indices": q.indices, "q_indptr": q.indptr, "q_shape": np.array(q.shape),
        "a_data": a.data, "a_indices": a.indices, "a_indptr": a.indptr, "a_shape": np.array(a.shape),
        "index": np.asarray(index), "pointer": np.asarray(pointer), "shape": np.array(shape),
        "columns": np.array(columns), "layout": np.array(layout),
    }  # fmt: skip


def _scalar_names(values: dict[str, Any]) -> list[str]:
    """The nonzero scalar coefficients, in a fixed order (the entries of the GP's vector parameter)."""
    return [k for k, v in values.items() if k not in ("exponent", "lo", "hi") and not _scalar_zero(v)]
