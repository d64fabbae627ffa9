"""``FitResult``: what :func:`solver.fit` returns (``to_dict()`` for the wire)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["FitResult"]


@dataclass
class FitResult:
    """Outcome of a fit (docs/fit.md, docs/wire-format.md).

    Attributes
    ----------
    status : ``converged``, ``max_iterations``, ``stalled`` or ``cancelled``.
    message : what happened, in sentences (whether the target was reached, too).
    iterations : outer iterations (accepted steps).
    forward_solves : equilibria solved, counted per scene.
    objective : the objective at the returned values (sum of squared residuals,
        docs/fit.md).
    shape_error : the largest RMS distance / panel diagonal over the surface targets
        (None without one).
    values : pointer -> fitted value (a number, or nested lists for an array).
    scenes : the fitted scenes (dicts, ready to simulate).
    results : their forward results (:class:`solver.Result`).
    history : per iteration ``iteration``, ``objective``, ``gradient_norm``,
        ``forward_solves``, ``shape_error``.
    shape_errors : per scene, the shape error (None for a curvature target).
    method : ``least_squares`` or ``lbfgsb``.
    elapsed_s : wall time, seconds.
    diagnostics : counts (tangent and adjoint solves, rejected steps), free-form.
    """

    status: str
    message: str
    iterations: int
    forward_solves: int
    objective: float | None
    shape_error: float | None
    values: dict
    scenes: list
    results: list
    history: list
    shape_errors: list = field(default_factory=list)
    method: str = "least_squares"
    elapsed_s: float = 0.0
    diagnostics: dict = field(default_factory=dict)
    x: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def success(self) -> bool:
        return self.status == "converged"

    @property
    def nit(self) -> int:
        return self.iterations

    def to_dict(self) -> dict[str, Any]:
        """The wire-format dict (JSON-ready: a number that is not finite becomes null)."""
        return _finite({
            "version": 1, "status": self.status, "message": self.message,
            "iterations": int(self.iterations), "forward_solves": int(self.forward_solves),
            "objective": None if self.objective is None else float(self.objective),
            "shape_error": None if self.shape_error is None else float(self.shape_error),
            "shape_errors": [None if e is None else float(e) for e in self.shape_errors],
            "values": self.values, "scenes": self.scenes,
            "results": [r.to_dict() if hasattr(r, "to_dict") else r for r in self.results],
            "history": self.history, "method": self.method,
            "elapsed_s": float(self.elapsed_s), "diagnostics": self.diagnostics,
        })


def _finite(o):
    """A copy with NaN and infinities as None (the wire has finite numbers only)."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    return o
