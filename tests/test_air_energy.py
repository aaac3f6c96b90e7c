"""Energy balance with entrained air (Merritt's pressure-dependent modulus): residual < 1e-6.

Expected values come from the balance identity itself (:mod:`vdesign.energy`): pointwise, the shaft power less
every loss and storage power is ``m v a`` (Newton's law on the load, computed here from the plant's own
acceleration output); over a run, ``E_in - sum(terms)`` is zero for an exact integration, so the residual is
the integration error and must stay under 1e-6 of the input.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vdesign.assemble import setup_from_study
from vdesign.energy import BALANCE_TERMS, energy_balance
from vdesign.simulation import simulate
from vdesign.study import load_study, parse_study

STUDIES = Path(__file__).resolve().parents[1] / "studies"


def _single_rod(air: float, duration: str = "0.6 s") -> dict:
    """A made-up single-rod EHA unlike the thesis rig: water, 50/32 mm, POCV circuit, ideal stator, 2 Hz."""
    d = tomllib.loads((STUDIES / "eha_single_rod.toml").read_text())
    d["fluid"] = {"preset": "water", "air_fraction": air}
    d["cylinder"].update(bore="50 mm", rod="32 mm")
    d["stator"] = {"model": "ideal", "bandwidth": "15 Hz"}
    d["trajectory"].update(duration=duration, amplitude="15 mm", frequency="2 Hz")
    d.setdefault("simulation", {})["metrics_start"] = "0.1 s"
    return d


def _double_rod(air: float) -> dict:
    """A made-up charged double-rod EHA: ISO VG 46, 36/18 mm, 25 kg, 12 mm at 2 Hz."""
    d = tomllib.loads((STUDIES / "eha_charged.toml").read_text())
    d["fluid"] = {"preset": "iso-vg-46", "air_fraction": air}
    d["cylinder"].update(bore="36 mm", rod="18 mm")
    d["load"].update(mass="25 kg")
    d["trajectory"].update(duration="1 s", amplitude="12 mm", frequency="2 Hz")
    d["simulation"]["metrics_start"] = "0.25 s"
    return d


def _relative_residual(setup) -> float:
    result = simulate(setup)
    assert result.ok, result.status
    bal = energy_balance(result)
    return bal.residual / bal.energy_in


def test_eha_charged_balances_to_1e_6_with_its_air():
    setup = setup_from_study(load_study(STUDIES / "eha_charged.toml"))
    assert setup.params.air is not None and setup.params.air.air_fraction > 0.0
    assert abs(_relative_residual(setup)) < 1e-6


@settings(max_examples=4, deadline=None, derandomize=True)
@given(air=st.floats(0.01, 0.05), single_rod=st.booleans())
def test_made_up_air_circuits_balance_to_1e_6(air, single_rod):
    study = (_single_rod if single_rod else _double_rod)(air)
    setup = setup_from_study(parse_study(study, name="air_case"))
    assert abs(_relative_residual(setup)) < 1e-6


@settings(max_examples=40, deadline=None)
@given(
    air=st.floats(0.0, 0.05),
    pa=st.floats(1.5e4, 8e6),
    pb=st.floats(1.5e4, 8e6),
    v=st.floats(-0.5, 0.5),
    pos=st.floats(-0.05, 0.05),
    u=st.floats(-1.0, 1.0),
)
def test_air_leaves_the_power_identity_pointwise(air, pa, pb, v, pos, u):
    """Shaft (+ charge pump) power minus every balance power is ``m v a``: air changes no power term."""
    setup = setup_from_study(parse_study(_single_rod(air), name="air_case"))
    plant, p = setup.plant, setup.params
    x = np.array(plant.initial_state(p), dtype=float)
    names = plant.state_names(p)
    x[names.index("position")] = pos
    x[names.index("velocity")] = v
    x[names.index("pressure_a")], x[names.index("pressure_b")] = pa, pb
    cmd = u * plant.input_limit(p)
    powers = {k: float(val) for k, val in plant.power_terms(x, cmd, p).items()}
    acc = float(plant.outputs(x, cmd, p)["acceleration"])
    into = powers["shaft"] + powers.get("charge_supply", 0.0)
    spent = sum(powers.get(n, 0.0) for names_ in BALANCE_TERMS.values() for n in names_)
    scale = max(abs(into), abs(spent), abs(p.load.mass * v * acc), 1e-9)
    assert into - spent == pytest.approx(p.load.mass * v * acc, abs=1e-9 * scale)


@pytest.mark.parametrize("name", ["smc_1hz.toml", "eha_single_rod.toml", "efficiency_thesis.toml"])
def test_without_air_the_sub_steps_keep_the_stability_rule(name):
    """No air: ``n = max(substeps, ceil(dt |lambda|max / b))`` (b = 1, or 1/3 with check valves) over the initial
    state, each pressure x0.5/x1.5, the plant's own probes and ``u`` in {0, limit/2} (the rule before air),
    recomputed here from the Jacobian."""
    import math

    import casadi as ca

    from vdesign.closedloop import _stiffness, rk_substeps

    setup = setup_from_study(load_study(STUDIES / name))
    plant, p = setup.plant, setup.params
    assert getattr(p, "air", None) is None
    x0 = np.asarray(plant.initial_state(p), dtype=float)
    sc = np.asarray(plant.state_scale(p), dtype=float)
    z, u = ca.SX.sym("z", x0.size), ca.SX.sym("u")
    jac = ca.Function("j", [z, u], [ca.jacobian(plant.f(0.0, z * ca.DM(sc), u, p) / ca.DM(sc), z)])
    states = [x0]
    for j, nm in enumerate(plant.state_names(p)):
        if nm.startswith("pressure") and x0[j] > 0.0:
            for factor in (0.5, 1.5):
                xp = x0.copy()
                xp[j] *= factor
                states.append(xp)
    states += list(plant.stiffness_probes(p, x0)) if plant.stiffness_probes else []
    lim = plant.input_limit(p)
    lam = max(
        float(np.max(np.abs(np.linalg.eigvals(np.array(jac(xp / sc, uu)))))) for xp in states for uu in (0.0, 0.5 * lim)
    )
    # a charged circuit's check valves take the tighter bound h |lambda| <= 1/3 (pump_cylinder._step_bound)
    bound = 1.0 / 3.0 if getattr(p, "charged", False) else 1.0
    expected = max(setup.substeps, math.ceil(lam / (bound * setup.control_rate)))
    assert rk_substeps(setup, _stiffness(plant, p, x0, sc)) == expected
