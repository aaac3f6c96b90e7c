"""Controllers: a discrete interface (:mod:`vdesign.control.base`), PID, Smith predictor + PID, integral SMC."""

from typing import TYPE_CHECKING, Any

from vdesign.control.base import Controller, OpenLoop, Reference

if TYPE_CHECKING:  # pragma: no cover
    from vdesign.control.pid import PID
    from vdesign.control.smc import SlidingMode
    from vdesign.control.smith import SmithPID

_LAZY = {"PID": "vdesign.control.pid", "SlidingMode": "vdesign.control.smc", "SmithPID": "vdesign.control.smith"}


def __getattr__(name: str) -> Any:
    """The controllers load on first use (PEP 562): importing ``vdesign.control.base`` stays cheap."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'vdesign.control' has no attribute {name!r}")


__all__ = ["Controller", "OpenLoop", "Reference", "PID", "SmithPID", "SlidingMode"]
