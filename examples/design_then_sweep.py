"""Size a vane pump for a 25 mm bore actuator of my own, then sweep its duty frequency.

Run: ``python examples/design_then_sweep.py [OUTDIR]``. The study is built in Python (no file), the designed pump
is checked closed loop, and the best study is swept over two frequencies; the tables are written as CSV.
"""

from __future__ import annotations

import sys
from pathlib import Path

import vdesign as vd

# a 25 mm bore, 16 mm rod-less cylinder moving 4 kg of oil-driven slide: not the thesis rig
STUDY = {
    "fluid": {"preset": "iso-vg-32", "effective_bulk_modulus": "300 MPa"},
    "pump": {"speed": "1500 rpm"},
    "cylinder": {"type": "double-rod", "bore": "25 mm", "stroke": "60 mm", "precharge": "6 bar"},
    "load": {"mass": "4 kg", "viscous": "250 N*s/m"},
    "stator": {"model": "second-order", "bandwidth": "8 Hz"},
    "controller": {"type": "smc", "lambda": "20 rad/s", "gain": "2e7 mm/s^3"},
    "requirements": {
        "amplitude": "3 mm",
        "frequency": "3 Hz",
        "max_pressure": "20 bar",
        "bandwidth": "5 Hz",
        "stator_bandwidth": "8 Hz",
        "stator_force_limit": "200 N",
        "stator_moving_mass": "60 g",
        "shaft_radius": "6 mm",
    },
    "design": {"vane_counts": [5, 7], "objective": "mass"},
}


def main(out: Path) -> vd.DesignOutcome:
    study = vd.Study.from_dict(STUDY, name="slide25")
    designed = vd.design(study)
    print(
        f"N = {designed.count}, R = {designed.stator_radius * 1e3:.2f} mm, "
        f"r = {designed.rotor_radius * 1e3:.2f} mm, mass {designed.mass:.3f} kg, verified: {designed.passed}"
    )
    out.mkdir(parents=True, exist_ok=True)
    designed.to_frame().to_csv(out / "design.csv", index=False)
    # the best study, swept over the duty frequency (dotted keys as a mapping: Python names cannot hold dots)
    swept = vd.sweep(
        designed.best_study.with_changes(
            {
                "sweep.axes": {"requirements.frequency": ["2 Hz", "4 Hz"]},
                "design.vane_counts": [designed.count] * 2,
            }
        )
    )
    frame = swept.to_frame()
    frame.to_csv(out / "sweep.csv", index=False)
    print(frame[["requirements.frequency_Hz", "status", "mass_kg"]].to_string(index=False))
    return designed


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/examples"))
