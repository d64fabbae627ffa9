"""Sparse Newton solver for spring/membrane systems and the self-morphing laminate model.

Headless use::

    import solver
    result = solver.simulate(scene)      # scene: dict in wire format v1 (docs/wire-format.md)
    result.summary.k1, result.mesh.vertices   # numpy arrays; result.to_dict() for JSON

Subpackages, in pipeline order: :mod:`solver.scene` (schema, checks, errors),
:mod:`solver.geometry` (panel, arrangement, meshing, curvature), :mod:`solver.laminate`
(materials, CLT, ply fields, shell model), :mod:`solver.effects`, :mod:`solver.terms`
(energy terms), :mod:`solver.core` (System, Newton, linear algebra, continuation).
"""

from . import terms
from .core.newton import MinimizeResult, minimize
from .core.system import System
from .fit import FitResult, fit
from .mesh_size import estimate_vertices
from .result import Result
from .scene.checks import parse_scene
from .scene.errors import SceneError
from .scene.schema import Scene
from .simulate import simulate
from .sweep import sweep
from .warm_start import WarmStart, mesh_key

__all__ = ["FitResult", "MinimizeResult", "Result", "Scene", "SceneError", "System",
           "WarmStart", "estimate_vertices", "fit", "mesh_key", "minimize", "parse_scene",
           "simulate", "sweep", "terms"]
__version__ = "0.1.0"
