"""The valve baseline's supply pump pays the vane pump's loss models (vdesign.hydraulics.supply, assemble).

Expected values: the power identities of :func:`vdesign.hydraulics.supply.supply_powers` written out here
(``L dp^2``, ``w tau_drag``, ``w (tau_f0 + tau_f1 dp)``); the sized supply pump against
:class:`vdesign.pumps.vane.VanePump` evaluated directly (its net flow at the supply pressure, and its shaft
torque ``D dp/(2 pi) + drag + friction`` times the speed), on a study unlike the thesis rig.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vdesign.assemble import supply_pump_losses, valve_plant_from_study, vane_pump
from vdesign.hydraulics.supply import ATMOSPHERE, Supply, SupplyPumpLosses, supply_powers
from vdesign.study import StudyError, parse_study

#: 32 mm bore, 60 kg, ISO VG 46, 1450 rpm: not the thesis rig
STUDY = {
    "fluid": {"preset": "iso-vg-46", "effective_bulk_modulus": "300 MPa"},
    "pump": {"speed": "1450 rpm", "stator_radius": "20 mm", "rotor_radius": "18 mm", "max_offset": "1.5 mm",
             "vane_width": "3.3 mm", "depth": "16 mm", "vane_count": 4},  # the thesis' vanes, depth and count
    "cylinder": {"bore": "32 mm", "stroke": "150 mm", "dead_volume_a": "5 cm^3", "dead_volume_b": "5 cm^3",
                 "precharge": "10 bar"},
    "load": {"mass": "60 kg", "viscous": "800 N*s/m"},
    "trajectory": {"amplitude": "10 mm", "frequency": "1.5 Hz", "duration": "2 s"},
}  # fmt: skip


@given(
    head=st.floats(1e4, 3e7),
    q=st.floats(-1e-3, 1e-3),
    leak=st.floats(0.0, 1e-10),
    drag=st.floats(0.0, 1.0),
    friction=st.floats(0.0, 1.0),
    slope=st.floats(0.0, 1e-7),
    speed=st.floats(10.0, 400.0),
)
@settings(max_examples=60, deadline=None)
def test_supply_pump_powers_balance(head, q, leak, drag, friction, slope, speed):
    loss = SupplyPumpLosses(speed, leak, drag, friction, slope)
    supply = Supply(pressure=ATMOSPHERE + head, losses=loss)
    pw = supply_powers(supply.pressure, q, supply)
    assert float(pw.leakage) == pytest.approx(leak * head**2)
    assert float(pw.drag) == pytest.approx(speed * drag)
    assert float(pw.friction) == pytest.approx(speed * (friction + slope * head))
    # flow on demand, no regeneration: the shaft pays the delivered power (if any) plus the three losses
    assert float(pw.shaft) == pytest.approx(
        max(head * q, 0.0) + leak * head**2 + speed * (drag + friction + slope * head)
    )
    total = pw.hydraulic + pw.pump_loss + pw.leakage + pw.drag + pw.friction
    assert float(pw.shaft) == pytest.approx(float(total), rel=1e-12, abs=1e-12)
    assert float(pw.pump_loss) >= 0.0


@pytest.mark.parametrize(("flow_L_min", "head_bar"), [(2.0, 5.0), (8.0, 20.0), (0.5, 60.0)])
def test_supply_pump_is_the_studys_vane_pump_sized_for_the_flow(flow_L_min, head_bar):
    study = parse_study(STUDY, name="mine")
    flow, head = flow_L_min / 6e4, head_bar * 1e5
    loss = supply_pump_losses(study, flow, head)
    base = vane_pump(study)
    # the depth that makes the net flow at the head equal the flow, by bisection here
    lo, hi = 1e-6, 10.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        pump = replace(base, geometry=replace(base.geometry, depth=mid))
        lo, hi = (mid, hi) if float(pump.net_flow(pump.max_control, head)) < flow else (lo, mid)
    pump = replace(base, geometry=replace(base.geometry, depth=0.5 * (lo + hi)))
    assert loss.speed == pytest.approx(1450 * 2 * math.pi / 60)
    assert loss.leakage_coefficient == pytest.approx(pump.leakage_coefficient(), rel=1e-6)
    # shaft power delivering the flow at the head = w x the vane pump's own shaft torque at full offset
    supply = Supply(pressure=ATMOSPHERE + head, losses=loss)
    shaft = float(supply_powers(supply.pressure, flow, supply).shaft)
    assert shaft == pytest.approx(pump.speed * float(pump.shaft_torque(pump.max_control, head)), rel=1e-6)


def test_valve_baseline_has_a_real_supply_pump_by_default():
    vp = valve_plant_from_study(parse_study(STUDY, name="mine"))
    assert vp.supply.losses is not None and vp.supply.losses.drag > 0.0 and vp.supply.losses.friction > 0.0
    # relief override: 7 % of the sized supply pressure (not a fixed 5 bar)
    assert vp.supply.relief_override == pytest.approx(0.07 * (vp.supply.pressure - vp.supply.tank_pressure))
    lumped = valve_plant_from_study(parse_study(STUDY | {"supply": {"losses": "efficiency"}}, name="mine"))
    assert lumped.supply.losses is None


@pytest.mark.parametrize(
    ("supply", "key"),
    [({"pump_efficiency": 0.8}, "supply.pump_efficiency"), ({"losses": "lumped"}, "supply.losses")],
)
def test_supply_loss_model_bad_input(supply, key):
    with pytest.raises(StudyError, match=key):
        parse_study(STUDY | {"supply": supply}, name="bad")


def test_a_pump_that_leaks_more_than_it_pumps_is_a_one_line_error():
    study = parse_study(STUDY | {"pump": STUDY["pump"] | {"tip_clearance": "200 um", "axial_clearance": "300 um"}},
                        name="leaky")  # fmt: skip
    with pytest.raises(StudyError, match="supply.losses: .* leaks more than it pumps"):
        supply_pump_losses(study, 1.0 / 6e4, 200e5)
