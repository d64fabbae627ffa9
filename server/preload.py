"""What the solve workers' fork server imports before it forks any worker.

Everything a solve uses is imported here once, so a worker costs a fork, not an import;
and the thread-pool controller (:func:`server.threads._controller`, a ~7 ms scan of the
loaded libraries) is made here, after every library with a thread pool has loaded, so
each worker inherits it; so is the solver's own (:func:`solver.core.threads.controller`,
which caps numpy's BLAS during a solve where a worker runs it at more than one thread).
Only the fork server imports this module.
"""

from __future__ import annotations

import rhino3dm  # noqa: F401
import threadpoolctl  # noqa: F401
import trimesh  # noqa: F401

import solver  # noqa: F401
import solver.simulate  # noqa: F401
from solver.core import threads as solver_threads

from . import exports, threads, worker  # noqa: F401

threads._controller()
solver_threads.controller()
