"""Supports: points or segments of the flat panel held fixed (Dirichlet conditions).

The mesh is built with every support point as a vertex and every support segment as a
chain of mesh edges (:func:`constraint_geometry`), so a support acts exactly where it
is drawn. ``pin`` holds the mid-surface vertices; ``clamp`` also holds the director
vertices of the supported edges (a segment) or of every edge at the point (points),
which fixes the surface normal there: the rotation of every ply's sheet.
Supported DOFs keep their flat-panel positions; a supported panel therefore starts
from the flat shape.
"""

from __future__ import annotations

import numpy as np

from .base import Build, Effect


def _on_segment(V, a, b, tol):
    a, b = np.asarray(a, float), np.asarray(b, float)
    t = b - a
    L2 = float(t @ t)
    u = np.clip(((V - a) @ t) / L2, 0.0, 1.0) if L2 > 0 else np.zeros(len(V))
    d = np.linalg.norm(V - (a + u[:, None] * t), axis=1)
    return d <= tol


class Supports(Effect):
    name = "supports"
    flat_start = True
    keep_start = True

    def mesh_constraints(self):
        pts: list[tuple[float, ...]] = []
        segs: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
        for sup in self.spec:
            if sup.points is not None:
                pts.extend(tuple(p) for p in sup.points)
            else:
                segs.append((tuple(sup.segment[0]), tuple(sup.segment[1])))
        return np.asarray(pts, dtype=float).reshape(-1, 2), segs

    def apply(self, build: Build) -> None:
        mask = fixed_mask(build.model, self.spec, build.span)
        build.fixed = mask if build.fixed is None else (build.fixed | mask)


def fixed_mask(model, supports, size: float) -> np.ndarray:
    """Boolean (N, 3) mask of held DOFs for the shell model's vertices."""
    V = model.rest[: model.n_mesh]
    E = model.edges
    mask = np.zeros((model.rest.shape[0], 3), dtype=bool)
    tol = 1e-6 * size
    for s in supports:
        if s.points is not None:
            P = np.asarray(s.points, float)
            idx = np.argmin(np.linalg.norm(V[None] - P[:, None], axis=2), axis=1)
            on = np.zeros(len(V), dtype=bool)
            on[idx] = True
            edges = on[E[:, 0]] | on[E[:, 1]]
        else:
            on = _on_segment(V, s.segment[0], s.segment[1], tol)
            edges = on[E[:, 0]] & on[E[:, 1]]
        mask[: model.n_mesh][on] = True
        if s.fix == "clamp":
            mask[model.n_mesh + np.flatnonzero(edges)] = True
    return mask
