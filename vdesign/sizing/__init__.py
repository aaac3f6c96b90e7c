"""Design layer: size a vane pump to a requirement, check a pump against it, verify the choice closed loop.

Library entry points (the CLI's ``vdesign design`` and ``vdesign check``):

- :func:`run_design` ``(study) -> DesignResult``: IPOPT per vane count from a convex (GP) warm start;
  ``to_frame()`` gives ``design.csv``; ``sensitivity_frame()`` the multipliers in engineering units.
- :func:`write_best_study` ``(result, study, path)``: ``design_best.toml``, a complete study.
- :func:`run_verification` ``(result, study) -> VerifyResult``: closed-loop run on the duty; ``verify.csv``.
- :func:`run_check` ``(study) -> CheckResult``: the study's ``[pump]`` against its ``[requirements]``.

An infeasible requirement raises :class:`InfeasibleRequirement` (a ``ValueError``) naming the most violated
constraint.
"""

from vdesign.sizing.check import run_check
from vdesign.sizing.solve import DesignResult, InfeasibleRequirement, run_design
from vdesign.sizing.table import CheckResult
from vdesign.sizing.verify import VerifyResult, run_verification, write_best_study

__all__ = [
    "run_design",
    "run_check",
    "write_best_study",
    "run_verification",
    "DesignResult",
    "CheckResult",
    "VerifyResult",
    "InfeasibleRequirement",
]
