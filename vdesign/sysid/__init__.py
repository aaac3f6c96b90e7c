"""System identification: black-box subspace models, data loading, and model validation.

Public API (import from here; the modules are an implementation detail):

- data: :class:`DataError`, :class:`LogData`, :func:`load_log`, :func:`check_io_arrays`, :func:`min_samples`
- black box (LQG paper section 3): :func:`identify_subspace` -> :class:`SubspaceResult`
- validation: :func:`simulate`, :func:`predict`, :func:`estimate_initial_state`, :func:`fit_percent`,
  :func:`residual_test` -> :class:`ResidualTest`

- gray box (thesis chapter IV, Table II): :func:`identify_pem` -> :class:`PEMResult` (:data:`PEM_PARAMETERS`)
- the CLI's entry (``vdesign identify``): :func:`run_identify` -> :class:`IdentifyResult`
"""

from vdesign.sysid.data import DataError, LogData, check_io_arrays, load_log, min_samples
from vdesign.sysid.pem import PARAMETERS as PEM_PARAMETERS
from vdesign.sysid.pem import PEMResult, identify_pem
from vdesign.sysid.run import IdentifyResult, run_identify
from vdesign.sysid.subspace import SubspaceResult, identify_subspace
from vdesign.sysid.validation import (
    ResidualTest,
    estimate_initial_state,
    fit_percent,
    predict,
    residual_test,
    simulate,
)

__all__ = [
    "DataError",
    "LogData",
    "load_log",
    "check_io_arrays",
    "min_samples",
    "SubspaceResult",
    "identify_subspace",
    "simulate",
    "predict",
    "estimate_initial_state",
    "fit_percent",
    "ResidualTest",
    "residual_test",
    "PEMResult",
    "PEM_PARAMETERS",
    "identify_pem",
    "IdentifyResult",
    "run_identify",
]
