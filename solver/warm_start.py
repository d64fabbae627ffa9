"""Warm starts: solve a scene from the equilibrium of a recent one on the same mesh.

A designer dragging a slider re-solves the same panel at another angle, thickness or
shrinkage: its mesh is unchanged and its new equilibrium is near the last one. A
:class:`WarmStart` holds a converged state with the mesh it belongs to; ``simulate(scene,
start=...)`` uses it when the new scene's mesh is the same (same rest vertices and faces,
checked exactly, so a stale or mismatched start can only cost a cold start, never a wrong
answer).

:func:`mesh_key` names the mesh a scene will get without meshing it, for caches (the
service keeps recent equilibria by this key). It keeps every field the mesh depends on and
drops the rest (ply thickness, material, shrinkage, region angles, solver settings); of a
pixel matrix it keeps only which neighbouring pixels differ, since the mesher follows the
borders between different angles.

State layout: ``x`` (N, 3) is the full system state of :mod:`solver.laminate.model`, the
mesh vertices first, then one director vertex per mesh edge.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["WarmStart", "as_warm_start", "branch_report", "choose_start", "mesh_key"]


@dataclass(frozen=True, eq=False)
class WarmStart:
    """A converged state and the mesh it belongs to.

    Attributes
    ----------
    rest : (n, 2) rest positions of the mesh vertices.
    faces : (m, 3) faces.
    x : (N, 3) full system state (mesh vertices, then directors).
    summary : the result's summary curvatures ``{"k1", "k2", "dir1_angle"}``.
    guess : (N, 3) the cold start (initial guess) of that solve, for the secant
        predictor of :func:`choose_start`.
    """

    rest: np.ndarray
    faces: np.ndarray
    x: np.ndarray
    summary: dict
    guess: np.ndarray

    @classmethod
    def of(cls, *, rest, faces, x, summary, guess) -> WarmStart:
        """Read-only copies of ``rest`` (n, 2), ``faces`` (m, 3), ``x`` and ``guess`` (N, 3)."""
        arrays = [np.array(a, dtype=dt) for a, dt in ((rest, float), (faces, np.int64),
                                                     (x, float), (guess, float))]
        for a in arrays:
            a.setflags(write=False)
        rest_, faces_, x_, guess_ = arrays
        return cls(rest_, faces_, x_, dict(summary), guess_)

    @property
    def nbytes(self) -> int:
        return int(self.rest.nbytes + self.faces.nbytes + self.x.nbytes + self.guess.nbytes)

    def fits(self, rest: np.ndarray, faces: np.ndarray, n_state: int) -> str | None:
        """None when this start belongs to the mesh (rest, faces) with ``n_state`` system
        vertices; otherwise the reason it does not."""
        if self.rest.shape != rest.shape or self.faces.shape != faces.shape:
            return (f"the start's mesh has {len(self.rest)} vertices and {len(self.faces)} "
                    f"faces, this scene's {len(rest)} and {len(faces)}")
        if not (np.array_equal(self.faces, faces) and np.array_equal(self.rest, rest)):
            return "the start's mesh has other vertex positions or faces"
        if self.x.shape != (n_state, 3) or not np.all(np.isfinite(self.x)):
            return "the start's state does not fit this system"
        return None


def as_warm_start(start) -> WarmStart | None:
    """A :class:`WarmStart` from a :class:`~solver.result.Result`, a WarmStart, or None."""
    if start is None or isinstance(start, WarmStart):
        return start
    ws = getattr(start, "warm_start", None)
    if callable(ws):
        return ws()
    raise TypeError("start must be a Result of simulate, a WarmStart, or None")


def choose_start(warm: WarmStart | None, model, build, cold: str) -> tuple[np.ndarray, dict]:
    """The start (N, 3) of a solve given a warm start, and ``diagnostics["warm_start"]``.

    Candidates: the previous equilibrium; the secant predictor, that equilibrium moved by
    how much the cold start moved between the two scenes (x + G_new - G_old: exact for a
    linear response, so it is best for gently curved panels); and the cold start ``X0``
    itself (named ``cold``, "linear" or "flat"). Newton minimizes the energy, so the
    candidate of least energy is taken (one energy evaluation each). Measured on a slider
    drag (bench/interactive.py): gently curved panels take the secant, strongly rolled
    slender ones the previous equilibrium, whose Newton path is then 2-3 times shorter.
    """
    X0 = build.X0
    if warm is None:
        return X0, {"used": False, "reason": "the start result did not converge, so it "
                    "holds no equilibrium to start from"}
    why = warm.fits(model.rest[: model.n_mesh], model.faces, model.system.n)
    if why is None and build.fixed is not None:
        # held DOFs keep the start's values: they must be the ones this scene holds
        if not np.allclose(warm.x[build.fixed], X0[build.fixed], rtol=0, atol=1e-12):
            why = "the start holds other vertices at other positions (supports)"
    if why is not None:
        return X0, {"used": False, "reason": why}
    candidates = {"previous": warm.x, "secant": warm.x + (X0 - warm.guess), cold: X0}
    energy = {}
    for name, X in candidates.items():
        e = model.system.energy(X)
        energy[name] = float(e) if np.isfinite(e) else None
    finite = {k: v for k, v in energy.items() if v is not None}
    best = min(finite, key=finite.__getitem__) if finite else cold
    info = {"used": best != cold, "predictor": best, "energies": energy}
    info["reason"] = ("same mesh" if best != cold else
                      f"the {cold} start has the least energy of the candidates")
    return candidates[best], info


def branch_report(warm: WarmStart, summary: dict) -> dict:
    """Which branch the warm solve followed, relative to its start.

    A bistable panel has two stable shapes for one scene; a warm start stays on the
    start's branch where a cold start may take the other. The branch is told by the
    dominant curvature (the larger in magnitude): ``"continued"`` when its sign is the
    start's and its direction turned less than 45 degrees, ``"switched"`` otherwise.
    """
    def dominant(s):
        k = s["k1"] if abs(s["k1"]) >= abs(s["k2"]) else s["k2"]
        ang = s["dir1_angle"] if abs(s["k1"]) >= abs(s["k2"]) else s["dir1_angle"] + 90.0
        return k, ang % 180.0

    k0, a0 = dominant(warm.summary)
    k1, a1 = dominant(summary)
    turn = abs((a1 - a0 + 90.0) % 180.0 - 90.0)
    same = (math.copysign(1.0, k0) == math.copysign(1.0, k1)) and turn < 45.0
    return {"branch": "continued" if same else "switched", "dominant_turn_deg": turn,
            "start_summary": dict(warm.summary)}


def mesh_key(scene) -> str:
    """A hex digest naming the mesh ``scene`` (dict or Scene) gets (module docstring).

    Scenes with equal keys get the same mesh, as far as the scene says; the warm start
    itself checks the mesh exactly.
    """
    from .mesh_size import mesh_size
    from .scene.checks import parse_scene

    sc = parse_scene(scene)
    data = sc.model_dump(mode="json", exclude={"solver"})
    for ply in data["plies"]:
        fib = ply["fibers"]
        keep: dict = {"kind": fib["kind"]}
        if fib["kind"] == "pixels":
            a = np.mod(np.asarray(fib["angles"], dtype=float), 180.0)
            keep["pattern"] = np.unique(a, return_inverse=True)[1].reshape(a.shape).tolist()
        elif fib["kind"] == "regions":
            keep["cutters"] = fib["cutters"]
        ply.clear()  # thickness, material and shrinkage do not change the mesh
        ply["fibers"] = keep
    # a preset's size also follows the plies' curvature (solver.mesh_size), in steps
    data["mesh_size"] = repr(mesh_size(sc).size)
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()
