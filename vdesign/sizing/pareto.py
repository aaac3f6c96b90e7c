"""Pareto fronts: the non-dominated subset of a set of points.

Examples
--------
>>> import numpy as np
>>> non_dominated(np.array([[1.0, 3.0], [2.0, 2.0], [3.0, 3.0], [2.0, 1.0]])).tolist()
[True, False, False, True]
"""

from __future__ import annotations

import numpy as np

__all__ = ["TIE_DIGITS", "non_dominated"]

#: Significant digits at which objectives are compared: those every CSV file carries (``%.9g``,
#: :func:`vdesign.io.write_csv`), so that a front read back from ``pareto.csv`` is non-dominated as written (a
#: design that is lighter only in the 16th digit, e.g. the same body with another vane count, does not stay beside
#: a better one, and designs that print alike are ties).
TIE_DIGITS = 9


def non_dominated(values: np.ndarray, senses: tuple[str, ...] | None = None, digits: int = TIE_DIGITS) -> np.ndarray:
    """Mask of the rows of ``values`` that no other row dominates.

    Parameters
    ----------
    values : ndarray, shape (n, k)
        Objective values, one row per point.
    senses : tuple of "min" | "max", optional
        Direction of each objective (default: minimise all).
    digits : int, optional
        Significant digits the values are compared at [-] (:data:`TIE_DIGITS`, as the CSV files write them).

    Returns
    -------
    ndarray of bool, shape (n,)
        True where no other row is at least as good in every objective and better in one, the values rounded to
        ``digits`` significant digits. Rows with a non-finite value are never on the front. Duplicates (equal in
        every objective at those digits) are all kept.

    Examples
    --------
    >>> non_dominated(np.array([[1.5684967, 16.7058294], [1.5684967 * (1 - 1e-15), 16.4370469]]), ("min", "max"))
    array([ True, False])
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 2:
        raise ValueError("values must be a 2-D array (points x objectives)")
    signs = np.array([1.0 if s == "min" else -1.0 for s in (senses or ("min",) * values.shape[1])])
    finite = np.all(np.isfinite(values), axis=1)
    written = np.vectorize(lambda x: float(f"{x:.{digits}g}") if np.isfinite(x) else x, otypes=[float])
    v = (written(values) if values.size else values) * signs
    mask = finite.copy()
    others = v[finite]
    for i in np.flatnonzero(finite):
        dominated = np.any(np.all(others <= v[i], axis=1) & np.any(others < v[i], axis=1))
        mask[i] = not dominated
    return mask
