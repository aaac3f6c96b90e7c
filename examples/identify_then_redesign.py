"""Identify my rig's bulk modulus and damping from a log, then size a pump with the identified values.

Run: ``python examples/identify_then_redesign.py [OUTDIR]``. A "rig" with values the guesses do not know is
simulated to stand in for a measured log (offset in, position out, as ``vdesign simulate`` writes it); gray-box
PEM identifies them from the log; the identified fluid and load values go into a design study, which is sized.
"""

from __future__ import annotations

import sys
from pathlib import Path

import vdesign as vd

STUDIES = Path(__file__).resolve().parent.parent / "studies"

# what the rig really has (unknown to the guesses of identify_prototype.toml: 1 MPa, 300 N s/m)
TRUE = {"fluid.effective_bulk_modulus": "5 MPa", "load.viscous": "550 N*s/m"}


def main(out: Path) -> vd.DesignOutcome:
    out.mkdir(parents=True, exist_ok=True)
    guesses = vd.load_study(STUDIES / "identify_prototype.toml")
    rig = guesses.with_changes(TRUE, trajectory__amplitude="0.2 mm", trajectory__frequency="1.5 Hz")
    log = out / "rig_log.csv"
    vd.simulate(rig).to_frame().to_csv(log, index=False)

    found = vd.identify(log, method="pem", study=guesses)
    found.to_frame().to_csv(out / "fit.csv", index=False)
    for key, value in found.parameters.items():
        print(f"{key} = {value:.4g} (SI)")
    print("validation fit:", ", ".join(f"{k} {v:.2f} %" for k, v in found.fit.items()))

    # the identified fluid and load, not the pump constant (that belongs to the rig's pump, not the new one)
    identified = {k: v for k, v in found.parameters.items() if not k.startswith("pump.")}
    study = vd.load_study(STUDIES / "prototype_design.toml").with_changes(identified, design__vane_counts=[5, 7])
    try:
        designed = vd.design(study)
    except vd.InfeasibleRequirement as exc:
        # the soft identified column (5 MPa with air) cannot give the natural frequency 3 x 5 Hz: a slower duty
        print(f"at {study.requirements.frequency:g} Hz: {exc}")
        designed = vd.design(study.with_changes({"requirements.frequency": "2 Hz"}))
    designed.to_frame().to_csv(out / "design.csv", index=False)
    check = designed.verification
    reason = "" if designed.passed else f" ({check.failure_reason() if check is not None else 'not run'})"
    print(f"redesigned: N = {designed.count}, mass {designed.mass:.3f} kg, verified: {designed.passed}{reason}")
    return designed


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/examples"))
