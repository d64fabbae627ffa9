"""Grasshopper Hops: the Morph component as a Hops function at ``/hops/morph``, and the Fit
function at ``/hops/fit`` (:mod:`.fit`: fiber angles fitted to a target shape).

Include it with ``app.include_router(hops.router)``. Routes (no prefix):

- ``GET /hops`` - the Function Source for Hops' Function Manager: the list of functions this
  server offers (``morph``, ``fit``), each ``Uri`` relative to ``/hops`` (``/morph``,
  ``/fit``).
- ``GET /hops/morph`` - the function's metadata: ``Description``, ``Inputs`` and ``Outputs``
  (each ``Name``, ``Nickname``, ``Description``, ``ParamType``, ``ResultType``, ``AtLeast``,
  ``AtMost``; inputs also ``Default``), the shape ``ghhops_server`` emits. Hops GETs it twice
  when its Path is set.
- ``POST /solve`` - a solve, as current Hops sends it: to ``"http://" + authority +
  "/solve"`` (the Path's host and port, plain http, the server's root) with ``"pointer":
  "hops/morph"``. A reverse proxy in front must forward ``/solve`` at the root over http.
  ``POST /hops/solve`` (older Hops: the Path's last segment replaced by ``solve``) and
  ``POST /hops/morph`` are solves too. The body's ``pointer`` names the function
  (``"morph"``, ``"hops/morph"``, ``"/hops/morph"`` or the full URL; missing means morph).

Hops caches every 200 answer in memory by the exact request text (no expiry, until the user
clears it in Hops' settings): :mod:`.routes` answers 200 only what the same request always
gets, and 503 / 504 / 500 for the rest. Errors answered by the middleware on these paths are
in the shape Hops reads (:class:`server.middleware.HopsErrors`); the GETs need no API key,
the POSTs accept Hops' ``RhinoComputeKey`` header (:class:`server.middleware.ApiKey`).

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
- :mod:`.fit` - the Fit function: inputs, outputs, the fit problem, its budget, its outputs.
- :mod:`.routes` - the APIRouter and its endpoints.
"""

from __future__ import annotations

from .budget import BUDGET_FRACTION, HOPS_TIMEOUT_S, predicted_seconds
from .errors import HopsInputError
from .params import (
    COMPONENT,
    COMPONENT_URI,
    FUNCTION_SOURCE,
    INPUTS,
    OUTPUTS,
    component_metadata,
)
from .routes import router, solve_payload
from .scene import build_hops_scene

__all__ = [
    "BUDGET_FRACTION",
    "COMPONENT",
    "COMPONENT_URI",
    "FUNCTION_SOURCE",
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
