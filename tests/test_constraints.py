"""One constraint registry: the shared constraints are one set of expressions that each pump's registry places.

The expected names and order of the vane registry are those of its docstring before the shared constraints
moved to :mod:`vdesign.sizing.constraints` (commit 61282ef): the refactor changed where they are written, not
what the optimizer sees (the designs themselves are compared with ``tests/data/designs_802b3e4.csv`` by
``tests/test_design_speed.py``).
"""

from __future__ import annotations

import pytest

from vdesign.sizing.constraints import shared_constraints
from vdesign.sizing.piston import piston_registry, piston_requirements, piston_terms
from vdesign.sizing.problem import constraint_registry, vane_terms
from vdesign.sizing.requirements import requirements_from_study
from vdesign.study import parse_study

RIG = {"fluid": {"preset": "iso-vg-46"}, "cylinder": {"bore": "25 mm", "stroke": "120 mm"},
       "load": {"mass": "30 kg", "viscous": "800 N*s/m"}, "pump": {"speed": "1200 rpm"},
       "stator": {"bandwidth": "9 Hz"}}  # fmt: skip
DUTY = {"amplitude": "10 mm", "frequency": "2 Hz", "max_pressure": "30 bar", "stator_force_limit": "200 N",
        "stator_moving_mass": "40 g", "shaft_radius": "5 mm"}  # fmt: skip
VANE_ORDER = ["net_flow", "stator_flow", "load_pressure", "volumetric_efficiency", "rotor_gap", "vane_fit",
              "vane_guide", "hub", "vane_stress", "ring_stress", "stator_force", "stator_bandwidth",
              "natural_frequency", "tip_speed", "ripple"]  # fmt: skip
SHARED = ["net_flow", "stator_flow", "load_pressure", "volumetric_efficiency", "stator_bandwidth", "natural_frequency"]


@pytest.mark.parametrize("extra", [{}, {"circuit": {"type": "closed-charged", "charge_pressure": "5 bar"}}])
def test_the_vane_registry_keeps_its_names_and_order(extra):
    req = requirements_from_study(parse_study(RIG | extra | {"requirements": DUTY}))
    names = [c.name for c in constraint_registry(req)]
    assert names[: len(VANE_ORDER)] == VANE_ORDER
    assert names[len(VANE_ORDER) :] == (["charge_pressure", "peak_pressure"] if extra else [])


def test_both_pumps_carry_every_shared_constraint_once():
    study = parse_study(RIG | {"requirements": DUTY, "design": {"pump": "piston"}})
    req = requirements_from_study(study)
    vane = [c.name for c in constraint_registry(req)]
    piston = [c.name for c in piston_registry(req, piston_requirements(study))]
    for name in SHARED:
        assert vane.count(name) == 1 and piston.count(name) == 1, name
    own_vane, own_piston = set(vane) - set(SHARED), set(piston) - set(SHARED)
    # both have a hub and a ripple, each its own rule (rotor under slots / block wall; chamber / piston kinematics)
    assert own_vane & own_piston == {"hub", "ripple"}
    assert set(shared_constraints(req, vane_terms(req))) == set(SHARED)
    assert set(shared_constraints(req, piston_terms(req, piston_requirements(study)))) == set(SHARED)
