"""The error and warning family of vdesign: what the library raises for bad input, and what it warns about.

Every error a user can cause (a study key, a flag, a file, a geometry, a requirement no pump meets) is a
:class:`VdesignError`; the CLI exits with status 2 on one of them and prints its message, one line. Any other
exception is a bug: the CLI exits with status 3 and names its type (``VDESIGN_DEBUG=1`` shows the traceback).
:class:`VdesignError` derives from :class:`ValueError`, so ``except ValueError`` keeps catching bad input.

The diagnostics of a completed run (a cavitating chamber, a saturated command, a verification that did not pass)
are :class:`VdesignWarning` instances carried on the result's ``.warnings``; the Python API also issues them
through :mod:`warnings`, so a notebook shows them once, and ``warnings.simplefilter("error", VdesignWarning)``
turns them into errors.

This module imports nothing of vdesign: every layer may raise from it.
"""

from __future__ import annotations

__all__ = [
    "VdesignError",
    "VdesignWarning",
    "CavitationWarning",
    "SaturationWarning",
    "MissedStepsWarning",
    "RobustnessWarning",
    "VerificationWarning",
    "DriveWarning",
    "InertInputWarning",
    "ObjectivesWarning",
]


class VdesignError(ValueError):
    """Bad input or an infeasible requirement: the message is one line naming the key or value and the cause."""


class VdesignWarning(UserWarning):
    """A diagnostic of a run that completed: the numbers are there, but a condition deserves a look."""


class CavitationWarning(VdesignWarning):
    """A chamber sat at the vapour pressure: the cylinder does not follow the pump (raise the charge pressure)."""


class SaturationWarning(VdesignWarning):
    """The stator command was saturated most of the run: the duty asks more flow than the pump gives."""


class MissedStepsWarning(VdesignWarning):
    """The swashplate stepper missed steps: its angle is not the driver's count."""


class RobustnessWarning(VdesignWarning):
    """The sliding-mode controller's robustness condition does not hold: its precision bound is not guaranteed."""


class VerificationWarning(VdesignWarning):
    """A sized design did not pass its closed-loop verification (or a robust design falls short of its target)."""


class DriveWarning(VdesignWarning):
    """The motor of a design is not fully checked (no peak torque in the catalogue) or none fits."""


class InertInputWarning(VdesignWarning):
    """An uncertain input moves no margin of the check over its range (a robust study that cannot see it)."""


class ObjectivesWarning(VdesignWarning):
    """The objectives of a Pareto sweep do not conflict: the front is one design."""
