"""Inverse design and calibration: the scene values that make simulated panels match targets.

    import solver
    res = solver.fit(problem)        # problem: a dict (docs/fit.md) or a FitProblem
    res.status, res.values, res.shape_error

Modules, one concept each: :mod:`.problem` (the pydantic ``FitProblem`` and its checks),
:mod:`.surface` (closest points on a mesh, rigid alignment), :mod:`.objective` (surface and
curvature targets as residuals), :mod:`.adjoint` (derivatives through the equilibrium),
:mod:`.result` (``FitResult``), :mod:`.run` (:func:`fit`, the outer loop).
"""

from .problem import FitOptions, FitProblem, load_problem
from .result import FitResult
from .run import fit

__all__ = ["FitOptions", "FitProblem", "FitResult", "fit", "load_problem"]
