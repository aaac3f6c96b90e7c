"""Entrained air in the chambers: a chamber stiffness that follows the pressure (Merritt's effective modulus).

A circuit with undissolved air is soft near the tank pressure and stiffens as the pressure squeezes the
bubbles: 1 % of air at 1 atm in a mineral oil of 1.5 GPa gives 10 MPa at 1 atm and 0.6 GPa at 10 atm. A single
effective bulk modulus taken at the charge pressure (what ``[fluid] effective_bulk_modulus`` gives) misses
that; with ``[fluid] air_fraction`` > 0 the plants take each chamber's modulus at its own pressure,
:func:`chamber_bulk_modulus`, from the one formula :func:`vdesign.fluids.effective_bulk_modulus` (Merritt,
Hydraulic Control Systems, 1967, eq 2-39). It evaluates on numbers and on CasADi symbols, so the simulator's
parametrised, code-generated loop (:mod:`vdesign.codegen`) carries it with every number an input.

Examples
--------
>>> air = EntrainedAir(liquid_bulk_modulus=1.5e9, air_fraction=0.01, pressure_floor=1e4)
>>> round(float(chamber_bulk_modulus(air, 101325.0)) / 1e6, 1)  # 1/(0.99/1.5e9 + 0.01/101325) [MPa]
10.1
>>> float(chamber_bulk_modulus(air, -5e3)) == float(chamber_bulk_modulus(air, 1e4))  # held at the floor
True

References
----------
Full records, with DOIs where they exist: ``docs/references.md``.

.. [1] H. E. Merritt, *Hydraulic Control Systems*, Wiley, 1967: the effective bulk modulus with entrained air (eq
   2-39).
.. [2] T. B. Li, *Design and Control of a Variable Displacement Vane Pump for Valveless Hydraulic Actuation*, PhD
   dissertation, Vanderbilt University, 2008 ("the thesis"): the chamber equation (eq 4-3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from vdesign.fluids import effective_bulk_modulus
from vdesign.symbolic import math_for

__all__ = [
    "EntrainedAir",
    "chamber_bulk_modulus",
    "stiffest_pressure",
    "pressure_grid",
    "GAS_SHARE_STIFF",
    "AIR_STEP_BOUND",
    "PROBE_POINTS",
]

#: Share of the chamber compliance left to the gas at :func:`stiffest_pressure` [-]: there the modulus is within
#: 1 % of its high-pressure limit (liquid and hose alone), so the plant's stiffness is probed there.
GAS_SHARE_STIFF = 0.01

#: Largest ``h |lambda|_max`` of an RK4 sub-step in a plant with entrained air [-]
#: (:func:`vdesign.closedloop.rk_substeps`). ``h |lambda| <= 1`` keeps RK4 stable, not accurate: with
#: ``B_e(p)`` the chamber equation is nonlinear (its Jacobian carries ``dB/dp Q/V``) and the energy balance
#: residual, which is the integration error (:mod:`vdesign.energy`), falls as ``(h |lambda|)^4``; it was 1.6e-5
#: of the input at ``h |lambda| = 0.92`` on studies/eha_charged.toml, so 1/3 (a factor 3^4 = 81 more) keeps it
#: under 1e-6 with a margin of about 5.
AIR_STEP_BOUND = 1.0 / 3.0

#: Pressures per chamber of :func:`pressure_grid` [-].
PROBE_POINTS = 9


@dataclass(frozen=True)
class EntrainedAir:
    """The fluid in a chamber: liquid, undissolved air and the hose's compliance.

    Parameters
    ----------
    liquid_bulk_modulus : float
        Bulk modulus of the gas-free liquid [Pa].
    air_fraction : float
        Volume fraction of undissolved air at ``reference_pressure`` [-], 0 <= a < 1.
    reference_pressure : float
        Absolute pressure at which ``air_fraction`` holds [Pa] (``[fluid] reference_pressure``).
    polytropic_index : float
        Gas process exponent [-] (1 isothermal, 1.4 adiabatic; ``[fluid] polytropic_index``).
    compliance_ratio : float
        Hose compliance over the volume it belongs to, ``C/V`` [1/Pa] (``[fluid] hose_compliance`` over the
        mean chamber volume, as the constant modulus takes it).
    pressure_floor : float
        Absolute pressure below which the modulus is held at its value there [Pa], > 0: the fluid's vapour
        (gas-release) pressure, where :func:`vdesign.hydraulics.cylinder.cavitation_factor` takes the stiffness
        to zero anyway; without it the gas term ``e/(n p)`` would divide by a vanishing pressure.
    """

    liquid_bulk_modulus: float
    air_fraction: float
    reference_pressure: float = 101325.0
    polytropic_index: float = 1.0
    compliance_ratio: float = 0.0
    pressure_floor: float = 1.0e4

    def __post_init__(self) -> None:
        for name in ("liquid_bulk_modulus", "reference_pressure", "polytropic_index", "pressure_floor"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"air model {name} must be positive, got {getattr(self, name)!r}")
        if not 0.0 <= self.air_fraction < 1.0:
            raise ValueError(f"air fraction must be in [0, 1), got {self.air_fraction!r}")
        if self.compliance_ratio < 0.0:
            raise ValueError(f"air model compliance_ratio must not be negative, got {self.compliance_ratio!r}")


def chamber_bulk_modulus(air: EntrainedAir, pressure: Any) -> Any:
    """Effective bulk modulus of a chamber at its absolute pressure [Pa] (numbers, arrays or CasADi symbols).

    Parameters
    ----------
    air : EntrainedAir
        The chamber's fluid.
    pressure : array_like
        Absolute chamber pressure [Pa].

    Returns
    -------
    array_like
        ``B_e(max(p, p_floor))`` of :func:`vdesign.fluids.effective_bulk_modulus` (Merritt 1967, eq 2-39) [Pa].

    Notes
    -----
    The chamber equation stays ``dp/dt = B_e(p)/V (Q - dV/dt)`` (thesis eq 4-3), now with the modulus of the
    mixture at ``p``: the tangent stiffness ``-V dp/dV`` of the liquid-gas mixture, which is what Merritt's
    series-spring sum gives, and ``d ln rho/dp`` of the mixture's density law
    (:func:`vdesign.fluids.mixture_volume`), so the plants conserve its mass (:mod:`vdesign.hydraulics.density`).
    Below ``p_floor`` the modulus is held (the
    cavitation factor, ~``(p - p_v)^2``, makes the product C¹ there).

    Examples
    --------
    >>> air = EntrainedAir(liquid_bulk_modulus=2.18e9, air_fraction=0.0, compliance_ratio=0.0)
    >>> float(chamber_bulk_modulus(air, 5e5))  # no air, rigid: the liquid's own modulus
    2180000000.0
    """
    ns = math_for(pressure)
    held = ns.maximum(pressure, air.pressure_floor)
    return effective_bulk_modulus(
        air.liquid_bulk_modulus,
        held,
        air_fraction=air.air_fraction,
        reference_pressure=air.reference_pressure,
        polytropic_index=air.polytropic_index,
        compliance=air.compliance_ratio,
        volume=1.0,
    )


def stiffest_pressure(air: EntrainedAir) -> float:
    """Absolute pressure above which the gas holds under :data:`GAS_SHARE_STIFF` of the compliance [Pa].

    Parameters
    ----------
    air : EntrainedAir
        The chamber's fluid.

    Returns
    -------
    float
        ``p`` with ``e(p)/(n p) = s (1 - e)(1/B_l + C/V)``, ``s`` = :data:`GAS_SHARE_STIFF` (at least the
        reference pressure); the simulator probes the plant's stiffness there, as the modulus only grows
        with pressure and is within ``s`` of its limit beyond it.

    Notes
    -----
    The gas share falls monotonically with ``p``, so the root is bracketed by doubling and found by bisection
    on ``log p`` (60 halvings: far below the 1 % the share defines).

    Examples
    --------
    >>> air = EntrainedAir(liquid_bulk_modulus=1.5e9, air_fraction=0.01)
    >>> p = stiffest_pressure(air)
    >>> round(float(chamber_bulk_modulus(air, p)) / 1.5e9, 3)  # 1/(1 + 0.01), to the bisection's accuracy
    0.99
    """

    def excess(p: float) -> float:
        stiffness = 1.0 / (1.0 / air.liquid_bulk_modulus + air.compliance_ratio)
        liquid = (1.0 - air.air_fraction) * math.exp(-(p - air.reference_pressure) / stiffness)
        gas = air.air_fraction * (air.reference_pressure / p) ** (1.0 / air.polytropic_index)
        e = gas / (liquid + gas)
        return e / (air.polytropic_index * p) - GAS_SHARE_STIFF * (1.0 - e) / stiffness

    lo = air.reference_pressure
    if air.air_fraction == 0.0 or excess(lo) <= 0.0:
        return lo
    hi = 2.0 * lo
    while excess(hi) > 0.0:
        lo, hi = hi, 2.0 * hi
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if excess(mid) > 0.0 else (lo, mid)
    return hi


def pressure_grid(air: EntrainedAir, highest: float = 0.0) -> Any:
    """Absolute pressures at which a plant with entrained air is probed for its stiffness [Pa].

    Parameters
    ----------
    air : EntrainedAir
        The chamber's fluid.
    highest : float
        A pressure the grid must reach besides :func:`stiffest_pressure` (the plant's precharge) [Pa].

    Returns
    -------
    numpy.ndarray
        :data:`PROBE_POINTS` pressures, geometric from ``pressure_floor`` to ``max(stiffest_pressure, highest)``:
        the chamber equation's Jacobian ``d/dp (B_e(p)/V (Q - dV/dt))`` has the ``dB/dp`` term, largest where the
        air is half squeezed, between the two ends.

    Examples
    --------
    >>> air = EntrainedAir(liquid_bulk_modulus=1.5e9, air_fraction=0.01, pressure_floor=1e4)
    >>> g = pressure_grid(air)
    >>> len(g), float(g[0]), bool(g[-1] == stiffest_pressure(air))
    (9, 10000.0, True)
    """
    import numpy as np

    top = max(stiffest_pressure(air), highest, air.pressure_floor)
    return np.geomspace(air.pressure_floor, top, PROBE_POINTS)
