"""The peak load at a velocity reversal: Coulomb friction's sign change rings the mass on its fluid spring.

The expected values integrate the mass on the fluid spring through the friction's ramp numerically (scipy's
``solve_ivp``), independent of the dynamic load factor's closed form in
:func:`vdesign.sizing.constraints.reversal_load_force`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from rig import thesis
from scipy.integrate import solve_ivp

from vdesign.hydraulics.cylinder import hydraulic_natural_frequency
from vdesign.sizing.constraints import peak_load_force, reversal_load_force
from vdesign.sizing.problem import Params
from vdesign.sizing.requirements import requirements_from_study
from vdesign.study import parse_study


def _req(mass: float, coulomb: float, amp: float, freq: float):
    data = {
        "cylinder": {
            "bore": "20 mm",
            "rod": "10 mm",
            "stroke": "40 mm",
            "dead_volume_a": "2 cm^3",
            "dead_volume_b": "2 cm^3",
        },  # fmt: skip
        "fluid": {"preset": "iso-vg-32", "effective_bulk_modulus": "1.2 GPa"},
        "load": {"mass": f"{mass} kg", "viscous": "200 N*s/m", "coulomb": f"{coulomb} N"},
        "requirements": {"amplitude": f"{amp} m", "frequency": f"{freq} Hz", "max_pressure": "60 bar"},
    }
    return requirements_from_study(parse_study(thesis(data)))


def _ringing_peak(mass: float, k_h: float, base: float, step: float, rise: float) -> float:
    """Largest force in the fluid spring ``k_h y`` when the force on the mass ramps from ``base`` by ``step`` over
    ``rise`` s, starting at rest in equilibrium (undamped: ``m y'' = F(t) - k_h y``)."""

    def force(t: float) -> float:
        return base + step * min(max(t / rise, 0.0), 1.0)

    def rhs(t: float, z: np.ndarray) -> list[float]:
        return [z[1], (force(t) - k_h * z[0]) / mass]

    period = 2 * math.pi * math.sqrt(mass / k_h)
    sol = solve_ivp(rhs, (0.0, rise + 3 * period), [base / k_h, 0.0], max_step=period / 400, rtol=1e-10, atol=1e-14)
    return float(np.max(k_h * sol.y[0]))


@pytest.mark.parametrize(("mass", "coulomb", "amp", "freq"),
                         [(4.0, 10.0, 0.5e-3, 15.0), (40.0, 60.0, 2e-3, 5.0), (1.0, 5.0, 0.2e-3, 30.0)])  # fmt: skip
def test_reversal_peak_is_the_ringing_of_the_friction_ramp(mass, coulomb, amp, freq):
    # at the reversal the chambers hold m a w^2 (no spring here) and Coulomb friction ramps through 2 F_c as the
    # velocity passes +-v_s: the largest spring force of that ramp on the mass and its closed circuit's fluid spring
    req = _req(mass, coulomb, amp, freq)
    bore = 0.02
    a = math.pi / 4 * (0.02**2 - 0.01**2)
    side = 2e-6 + req.port_volume + a * 0.02
    w = 2 * math.pi * freq
    w_h = float(hydraulic_natural_frequency(req.bulk_modulus, a, mass, side, side))
    rise = 2 * req.coulomb_velocity / (amp * w**2)
    inertia = mass * amp * w**2
    numeric = _ringing_peak(mass, mass * w_h**2, inertia - coulomb, 2 * coulomb, rise)
    closed = float(reversal_load_force(req, Params.of(req), bore, side))
    assert closed == pytest.approx(numeric, rel=2e-3)


def test_a_viscous_duty_keeps_the_sine_peak():
    # 40 kg, 1 N of Coulomb friction on 15 mm at 0.5 Hz: the viscous force at mid-stroke outweighs the reversal's
    # m a w^2 + F_c + its overshoot (at most 2 F_c), so the sine's quasi-static peak
    # a sqrt((m w^2)^2 + (b w)^2) + F_c stands
    req = _req(40.0, 1.0, 15e-3, 0.5)
    a = math.pi / 4 * (0.02**2 - 0.01**2)
    side = 2e-6 + req.port_volume + a * 0.02
    w = 2 * math.pi * 0.5
    quasi = 15e-3 * math.hypot(40.0 * w**2, 200.0 * w) + 1.0
    assert 15e-3 * 40.0 * w**2 + 3.0 < quasi
    assert float(peak_load_force(req, Params.of(req), 0.02, side)) == pytest.approx(quasi, rel=1e-12)
