"""Pareto fronts: the non-dominated subset of a set of points.

Examples
--------
>>> import numpy as np
>>> non_dominated(np.array([[1.0, 3.0], [2.0, 2.0], [3.0, 3.0], [2.0, 1.0]])).tolist()
[True, False, False, True]
"""

from __future__ import annotations

import numpy as np

__all__ = ["TIE_RTOL", "non_dominated"]

#: Objective values that agree to this relative difference are ties [-]: the 9 significant digits every CSV file
#: carries, so that a front read back from ``pareto.csv`` is non-dominated as written (a design that is lighter
#: only in the 16th digit, e.g. the same body with another vane count, does not stay beside a better one).
TIE_RTOL = 1e-9


def non_dominated(values: np.ndarray, senses: tuple[str, ...] | None = None, rtol: float = TIE_RTOL) -> np.ndarray:
    """Mask of the rows of ``values`` that no other row dominates.

    Parameters
    ----------
    values : ndarray, shape (n, k)
        Objective values, one row per point.
    senses : tuple of "min" | "max", optional
        Direction of each objective (default: minimise all).
    rtol : float, optional
        Relative difference below which two values of an objective are equal [-] (:data:`TIE_RTOL`).

    Returns
    -------
    ndarray of bool, shape (n,)
        True where no other row is at least as good in every objective and better in one, values within
        ``rtol`` of each other counting as equal. Rows with a non-finite value are never on the front. Duplicates
        (equal in every objective) are all kept.

    Examples
    --------
    >>> non_dominated(np.array([[1.5684967, 16.7058294], [1.5684967 * (1 - 1e-15), 16.4370469]]), ("min", "max"))
    array([ True, False])
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 2:
        raise ValueError("values must be a 2-D array (points x objectives)")
    signs = np.array([1.0 if s == "min" else -1.0 for s in (senses or ("min",) * values.shape[1])])
    v = values * signs
    finite = np.all(np.isfinite(v), axis=1)
    mask = finite.copy()
    others = v[finite]
    for i in np.flatnonzero(finite):
        tie = rtol * np.maximum(np.abs(others), np.abs(v[i]))
        dominated = np.any(np.all(others <= v[i] + tie, axis=1) & np.any(others < v[i] - tie, axis=1))
        mask[i] = not dominated
    return mask
