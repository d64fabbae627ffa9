"""What the solve workers' fork server imports before it forks any worker.

Everything a solve uses is imported here once, so a worker costs a fork, not an import;
and the thread-pool controller (:func:`server.threads._controller`, a ~7 ms scan of the
loaded libraries) is made here, after every library with a thread pool has loaded, so
each worker inherits it. Only the fork server imports this module.
"""

from __future__ import annotations

import rhino3dm  # noqa: F401
import threadpoolctl  # noqa: F401
import trimesh  # noqa: F401

import solver  # noqa: F401
import solver.simulate  # noqa: F401

from . import exports, threads, worker  # noqa: F401

threads._controller()
