"""The valve-controlled baseline on single-rod cylinders (vdesign.control.valve_flow).

Expected values: the jerk gains against the plant's own pressure rates (an independent finite difference of
``VALVE_CYLINDER.f``); the law's mode against the hydraulic natural frequency computed here in closed form
(Merritt 1967, eq 6-45); tracking against the study's ``[design] tracking_error_limit``.
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vdesign.comparison import run_efficiency
from vdesign.control.valve_flow import ValveFlowSMC, valve_mode
from vdesign.plants.valve_cylinder import VALVE_CYLINDER, jerk_input_gains, thesis_params
from vdesign.study import load_study, parse_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"


@settings(max_examples=40, deadline=None)
@given(
    ratio=st.floats(0.3, 1.0),
    pa_frac=st.floats(0.05, 0.95),
    pb_frac=st.floats(0.05, 0.95),
    position=st.floats(-0.04, 0.04),
    u=st.sampled_from([0.3, -0.3, 1.0, -1.0]),
)
def test_jerk_gains_match_the_plant_pressure_rates(ratio, pa_frac, pb_frac, position, u):
    # b u = (a_a dP_a/dt - a_b dP_b/dt)|_u - (same)|_0, over m: the jerk the command adds (velocity-control paper eqs
    # 29-31)
    base = thesis_params()
    cyl = base.cylinder
    cylinder = replace(cyl, area_b=ratio * cyl.area_a)
    p = replace(base, cylinder=cylinder)
    ps, pt = p.supply.pressure, p.supply.tank_pressure
    pa, pb = pt + pa_frac * (ps - pt), pt + pb_frac * (ps - pt)
    x = np.array([p.valve.stroke * u, 0.0, position, 0.0, pa, pb])
    x0 = x.copy()
    x0[0] = 0.0
    d1, d0 = np.asarray(VALVE_CYLINDER.f(0.0, x, u, p)), np.asarray(VALVE_CYLINDER.f(0.0, x0, 0.0, p))
    jerk = (cylinder.area_a * (d1[4] - d0[4]) - cylinder.area_b * (d1[5] - d0[5])) / p.load.mass
    b_extend, b_retract = jerk_input_gains(position, pa, pb, p)
    assert jerk == pytest.approx(u * (b_extend if u > 0 else b_retract), rel=1e-9)


def _single_rod(bore: float, rod: float, mass: float, bulk: str, amplitude: str, frequencies: list[float]):
    """``studies/eha_single_rod.toml`` with another cylinder, mass, bulk modulus and duty."""
    raw = copy.deepcopy(dict(load_study(STUDIES / "eha_single_rod.toml").raw))
    raw["cylinder"] = {**raw["cylinder"], "bore": f"{bore} mm", "rod": f"{rod} mm", "stroke": "300 mm"}
    raw["load"] = {**raw["load"], "mass": f"{mass} kg"}
    raw["fluid"] = {**raw["fluid"], "effective_bulk_modulus": bulk}
    raw["trajectory"] = {**raw["trajectory"], "amplitude": amplitude}
    raw["efficiency"] = {"mass": f"{mass} kg", "frequencies": [f"{f} Hz" for f in frequencies]}
    return parse_study(raw, name=f"single_rod_{bore}_{rod}")


CASES = [  # bore, rod [mm], mass [kg], bulk modulus, amplitude, frequencies [Hz]
    (40.0, 25.0, 150.0, "800 MPa", "30 mm", [1.0, 2.0]),  # eha_single_rod with its own 150 kg
    (63.0, 36.0, 400.0, "800 MPa", "20 mm", [1.0, 2.0]),  # a larger rod, heavier, 20 mm
    (50.0, 36.0, 80.0, "50 MPa", "15 mm", [0.5, 1.0]),  # area ratio 2.1 on a soft (aerated) circuit
]


@pytest.mark.parametrize("case", CASES, ids=[f"{c[0]:g}-{c[1]:g}-{c[2]:g}kg-{c[3]}" for c in CASES])
def test_valve_baseline_tracks_on_a_single_rod_cylinder(case):
    bore, rod, mass, bulk, amplitude, frequencies = case
    study = _single_rod(bore, rod, mass, bulk, amplitude, frequencies)
    res = run_efficiency(study)
    limit = 100.0 * study.design.tracking_error_limit
    for row in res.to_frame().itertuples():
        assert row.valve_status == "ok", row.valve_message
        assert row.valve_rms_error_pct <= limit


@pytest.mark.parametrize("case", CASES, ids=[f"{c[0]:g}-{c[1]:g}-{c[3]}" for c in CASES])
def test_valve_law_neglects_the_faster_of_spool_and_hydraulics(case):
    from vdesign.assemble import setup_from_study, valve_plant_from_study

    bore, rod, mass, bulk, amplitude, frequencies = case
    raw = dict(_single_rod(bore, rod, mass, bulk, amplitude, frequencies).raw)
    raw["load"] = {**raw["load"], "mass": f"{mass} kg"}
    study = parse_study({**raw, "plant": {"type": "valve-cylinder"}}, name="valve")
    vp = valve_plant_from_study(study)
    cyl = vp.cylinder
    area = 0.5 * (cyl.area_a + cyl.area_b)
    w_h = math.sqrt(vp.bulk_modulus * area**2 / mass * (1.0 / cyl.volume_a0 + 1.0 / cyl.volume_b0))
    expected = "quasi-static" if w_h >= 2.0 * vp.valve.natural_frequency else "none"
    assert valve_mode(vp) == expected
    setup = setup_from_study(study)
    assert isinstance(setup.controller, ValveFlowSMC) and setup.controller.mode == expected


@settings(max_examples=200, deadline=None)
@given(
    b_extend=st.floats(1e-3, 1e6),
    b_retract=st.floats(1e-3, 1e6),
    lap=st.floats(0.0, 1.0),
    need=st.floats(-1e7, 1e7),
)
def test_lapped_inverse_gives_the_wanted_jerk(b_extend, b_retract, lap, need):
    # the jerk of the lands (Merritt 1967 sec. 5.2: each opens max(+-u + u_l, 0)), computed here independently,
    # at the command the law chooses, is the wanted jerk; u_l = 0 is the critically lapped law need/b_+-
    from vdesign.control.valve_flow import invert_lapped_jerk

    u = float(invert_lapped_jerk(need, b_extend, b_retract, lap))
    jerk = b_extend * max(u + lap, 0.0) - b_retract * max(lap - u, 0.0)
    assert jerk == pytest.approx(need, rel=1e-9, abs=1e-9 * (b_extend + b_retract))
    if lap == 0.0:
        assert u == pytest.approx(need / (b_extend if need >= 0 else b_retract), rel=1e-12)


@pytest.mark.parametrize("study", ["eha_single_rod", "eha_charged"])
def test_underlapped_valve_tracks_like_the_critically_lapped_one(study):
    # the valve loop of two circuits of ours on a 0.02 mm underlap (4 % of the 0.5 mm spool stroke): the law that
    # inverts both metering edges inside the lap tracks within 1.25 x + 0.5 % of the critically lapped valve's
    # error (measured: 5.29 against 5.01 % single-rod, 0.094 against 0.095 % charged; the law that assumed
    # critical lap gave 15.9 % and 0.18 %)
    from vdesign.assemble import setup_from_study
    from vdesign.simulation import simulate

    base = load_study(STUDIES / f"{study}.toml")
    errors = []
    for lap in ("0 mm", "0.02 mm"):
        s = base.with_changes({"plant.type": "valve-cylinder", "valve.underlap": lap, "trajectory.rise_time": "1 s",
                               "trajectory.duration": "3 s", "simulation.metrics_start": "1 s"})  # fmt: skip
        result = simulate(setup_from_study(s))
        assert result.ok, result.message
        errors.append(result.summary().rms_error_pct)
    assert errors[1] <= 1.25 * errors[0] + 0.5, errors
