"""The thesis rig as explicit study values, for tests that build studies in code.

The schema has no thesis defaults: a test that exercises the thesis rig gives its values, from the thesis
(T. B. Li, *Design and control of a variable displacement vane pump for valveless hydraulic actuation*): Table I
(vane pump geometry, 1750 rpm), chapter II (Bimba HL-044-DXDE 19.05 mm bore, 101.6 mm stroke, +-0.7 mm stator
travel as built, ~7 Hz stator actuator, 0-10 bar sensors), the duty of studies/smc_1hz.toml, Table II (slide
damping b_p = 400 N s/m on a 10 kg slide), Table III (SMC lambda = 19.5 rad/s, k = 2e7 mm/s^3); the design limits
are those of ``studies/prototype_design.toml``.
"""

from __future__ import annotations

import copy
from typing import Any

RIG: dict[str, dict[str, Any]] = {
    "fluid": {"preset": "water"},
    "pump": {
        "speed": "1750 rpm",
        "stator_radius": "17 mm",
        "rotor_radius": "16 mm",
        "vane_width": "3.3 mm",
        "depth": "16 mm",
        "vane_count": 4,
        "max_offset": "0.7 mm",
        "rated_pressure": "10 bar",
    },
    "cylinder": {"bore": "19.05 mm", "stroke": "101.6 mm"},
    "load": {"mass": "10 kg", "viscous": "400 N*s/m"},
    "stator": {"bandwidth": "7 Hz"},
    # the duty of studies/smc_1hz.toml (20 mm at 1 Hz for 5 s; the schema has no trajectory defaults)
    "trajectory": {"amplitude": "20 mm", "frequency": "1 Hz", "duration": "5 s"},
}
CONTROLLER = {"type": "smc", "lambda": "19.5 1/s", "gain": "2e7 mm/s^3"}
LIMITS = {"max_pressure": "10 bar", "stator_force_limit": "150 N", "stator_moving_mass": "50 g", "shaft_radius": "6 mm"}


def toml_text(data: dict[str, Any]) -> str:
    """A study mapping of sections of plain values (as :func:`thesis` gives) written as TOML text."""
    import json

    lines = [f"{k} = {json.dumps(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for section, values in data.items():
        if isinstance(values, dict):
            lines.append(f"[{section}]")
            lines += [f"{k} = {json.dumps(v)}" for k, v in values.items() if not isinstance(v, dict)]
            for sub, inner in ((k, v) for k, v in values.items() if isinstance(v, dict)):
                lines.append(f"[{section}.{sub}]")
                lines += [f"{json.dumps(k)} = {json.dumps(v)}" for k, v in inner.items()]
    return "\n".join(lines) + "\n"


def thesis(data: dict[str, Any] | None = None) -> dict[str, Any]:
    """``data`` over the thesis rig: its own keys win; a study without ``[controller]`` gets Table III's SMC,
    one with ``[requirements]`` the prototype's design limits, a piston pump no vane geometry."""
    data = copy.deepcopy(data or {})
    merged: dict[str, Any] = copy.deepcopy(RIG)
    if data.get("pump", {}).get("type") == "piston":
        merged["pump"] = {}
    merged["controller"] = dict(CONTROLLER)
    if "controller" in data:
        merged.pop("controller")
    if "requirements" in data:
        merged["requirements"] = dict(LIMITS)
    for section, values in data.items():
        if isinstance(values, dict) and isinstance(merged.get(section), dict):
            merged[section] = {**merged[section], **values}
        else:
            merged[section] = values
    return merged
