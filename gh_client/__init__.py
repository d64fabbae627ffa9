"""morphsim's Grasshopper client: standard library only, IronPython 2.7 and CPython 3.9+.

- :mod:`gh_client.client` - :class:`Client` for the HTTP service (wire format v1 dicts).
- :mod:`gh_client.transport` - urllib and .NET (IronPython) HTTP transports.
- :mod:`gh_client.inputs` - the inputs' presets, defaults and units; plain lists -> a
  scene dict (:func:`build_scene`).
- :mod:`gh_client.results` - result fields, colour legend, direction segments, summaries.
- :mod:`gh_client.worker` - the background job state machine of the components.
- :mod:`gh_client.component` - the Morph component's solution, shared by both scripts.
- :mod:`gh_client.rhino` - Rhino/Grasshopper types <-> plain lists (the only module that
  imports Rhino; not imported here, so the package works outside Rhino).
- ``gh_client/components/`` - the scripts to paste into a GhPython (Rhino 7) or Script
  (Rhino 8) component. Set-up: ``docs/grasshopper.md``.
"""

from __future__ import absolute_import

from .client import Client, ClientError
from .inputs import SceneInputError, build_scene
from .worker import JobWorker

__version__ = "0.1.0"

__all__ = ["Client", "ClientError", "JobWorker", "SceneInputError", "build_scene"]
