"""One formula for numbers and for CasADi symbols.

Physics functions that the optimizer needs are written once. They do arithmetic with Python operators
(which numpy arrays and CasADi ``SX``/``MX`` both accept) and take their transcendental functions from
``ns = math_for(*args)``: numpy for numbers and arrays, CasADi for symbols. Branches are written as
smooth or ``ns.where`` expressions so that the optimizer sees a differentiable function.

Examples
--------
>>> ns = math_for(2.0)
>>> float(ns.sqrt(4.0))
2.0
>>> import casadi as ca
>>> x = ca.SX.sym("x")
>>> str(math_for(x).sqrt(x))
'sqrt(x)'
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np

__all__ = ["math_for", "is_symbolic", "NUMPY"]

NUMPY = SimpleNamespace(
    sin=np.sin,
    cos=np.cos,
    tan=np.tan,
    sqrt=np.sqrt,
    arcsin=np.arcsin,
    arctan=np.arctan,
    arctan2=np.arctan2,
    exp=np.exp,
    log=np.log,
    tanh=np.tanh,
    abs=np.abs,
    maximum=np.maximum,
    minimum=np.minimum,
    where=np.where,
    floor=np.floor,
    sign=np.sign,
    pi=np.pi,
    symbolic=False,
)

_CASADI: SimpleNamespace | None = None


def _casadi_namespace() -> SimpleNamespace:
    global _CASADI
    if _CASADI is None:
        import casadi as ca

        _CASADI = SimpleNamespace(
            sin=ca.sin,
            cos=ca.cos,
            tan=ca.tan,
            sqrt=ca.sqrt,
            arcsin=ca.asin,
            arctan=ca.atan,
            arctan2=ca.atan2,
            exp=ca.exp,
            log=ca.log,
            tanh=ca.tanh,
            abs=ca.fabs,
            maximum=ca.fmax,
            minimum=ca.fmin,
            where=ca.if_else,
            floor=ca.floor,
            sign=ca.sign,
            pi=np.pi,
            symbolic=True,
        )
    return _CASADI


def is_symbolic(value: Any) -> bool:
    """True when ``value`` is a CasADi expression or matrix (``SX``, ``MX`` or ``DM``)."""
    return type(value).__module__.startswith("casadi")


def math_for(*args: Any) -> SimpleNamespace:
    """The math namespace for ``args``: CasADi's when any argument is a CasADi object, else numpy's."""
    if any(is_symbolic(a) for a in args):
        return _casadi_namespace()
    return NUMPY
