"""Recent equilibria by mesh, so that a re-solve of the same panel starts warm.

A designer dragging a slider in Grasshopper re-solves one panel at other angles or
thicknesses many times a second; each solve runs in a fresh worker process, so the
equilibria are kept here, in the server process. Keyed by :func:`solver.mesh_key` (the
mesh a scene gets); the solver checks the mesh exactly before using a start, so a key
that collides or a stale entry costs a cold start, never a wrong result.

Only the event loop's thread touches a cache (the worker's messages are handed to the
loop), so it needs no lock.
"""

from __future__ import annotations

from collections import OrderedDict

import solver

#: total size of the kept states; a preview state is ~20 KB, a 10k-vertex one ~1 MB
MAX_BYTES = 64 * 1024 * 1024


class WarmCache:
    """A least-recently-used map from mesh key to :class:`solver.WarmStart`.

    ``entries`` = 0 turns it off: :meth:`key` returns None and nothing is kept.
    """

    def __init__(self, entries: int, max_bytes: int = MAX_BYTES):
        self.entries = entries
        self.max_bytes = max_bytes
        self._items: OrderedDict[str, solver.WarmStart] = OrderedDict()
        self.hits = 0
        self.misses = 0

    def key(self, scene: dict) -> str | None:
        """The scene's mesh key, or None when caching is off or the scene is not valid."""
        if self.entries <= 0:
            return None
        try:
            return solver.mesh_key(scene)
        except Exception:  # the solve reports what is wrong with the scene
            return None

    def get(self, key: str | None) -> solver.WarmStart | None:
        if key is None:
            return None
        warm = self._items.get(key)
        if warm is None:
            self.misses += 1
            return None
        self._items.move_to_end(key)
        self.hits += 1
        return warm

    def put(self, key: str | None, warm: solver.WarmStart) -> None:
        if key is None or self.entries <= 0 or warm.nbytes > self.max_bytes:
            return
        self._items[key] = warm
        self._items.move_to_end(key)
        total = sum(w.nbytes for w in self._items.values())
        while len(self._items) > self.entries or total > self.max_bytes:
            _, old = self._items.popitem(last=False)
            total -= old.nbytes

    def stats(self) -> dict:
        return {"entries": len(self._items), "hits": self.hits, "misses": self.misses,
                "bytes": sum(w.nbytes for w in self._items.values())}
