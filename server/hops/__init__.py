"""Grasshopper Hops: the Morph component as a Hops function at ``/hops/morph``.

Include it with ``app.include_router(hops.router)``. Routes (no prefix):

- ``GET /hops`` - the list of components this server offers (one: ``/hops/morph``).
- ``GET /hops/morph`` - the component's metadata: ``Description``, ``Inputs`` and ``Outputs``
  (each ``Name``, ``Nickname``, ``Description``, ``ParamType``, ``ResultType``, ``AtLeast``,
  ``AtMost``; inputs also ``Default``), the shape ``ghhops_server`` emits.
- ``POST /hops/solve``, ``POST /solve`` and ``POST /hops/morph`` - a solve. Hops posts to the
  component's URL with its last segment replaced by ``solve`` (``.../hops/solve`` for
  ``.../hops/morph``); ``ghhops_server``'s legacy route is ``/solve`` at the root. The body's
  ``pointer`` names the component (``"morph"``, ``"hops/morph"``, ``"/hops/morph"`` or the
  full URL; missing means morph).

The routes need the app's :class:`server.service.SolveService` (the
:data:`server.common.ServiceDep` dependency): every solve runs in its worker pool.

Modules, one concept each:

- :mod:`.params` - the component's inputs, outputs and metadata.
- :mod:`.protocol` - the Resthopper wire format: input trees in, output trees and answer out.
- :mod:`.curves` - rhino3dm curves, surfaces and Breps -> point rings and polylines.
- :mod:`.scene` - a request -> a checked scene (via :func:`gh_client.inputs.build_scene`).
- :mod:`.budget` - the time budget, predicted solve time and size checks.
- :mod:`.outputs` - a result -> the output trees (mesh, curvatures, Status).
- :mod:`.errors` - bad input -> messages that name the component input.
- :mod:`.routes` - the APIRouter and its endpoints.
"""

from __future__ import annotations

from .budget import BUDGET_FRACTION, HOPS_TIMEOUT_S, predicted_seconds
from .errors import HopsInputError
from .params import COMPONENT, COMPONENT_URI, INPUTS, OUTPUTS, component_metadata
from .routes import router, solve_payload
from .scene import build_hops_scene

__all__ = [
    "BUDGET_FRACTION",
    "COMPONENT",
    "COMPONENT_URI",
    "HOPS_TIMEOUT_S",
    "INPUTS",
    "OUTPUTS",
    "HopsInputError",
    "build_hops_scene",
    "component_metadata",
    "predicted_seconds",
    "router",
    "solve_payload",
]
