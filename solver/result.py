"""The result, wire format v1 (docs/wire-format.md), as pydantic v2 models.

Headless, a :class:`Result` holds numpy arrays (``result.mesh.vertices`` is (n, 3),
``result.fields.k1`` is (n,), ...); ``Result.to_dict()`` builds the wire format (nested
lists) at the boundary, for HTTP and the CLI. Every float in a result is finite:
:func:`solver.simulate` never builds a result from NaN or Inf (it returns the best finite
iterate with an honest status).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PlainSerializer,
    PlainValidator,
    PrivateAttr,
    WithJsonSchema,
)


def _tolist(a: np.ndarray) -> list:
    return a.tolist()


def _schema(item: str, ndim: int) -> WithJsonSchema:
    schema: dict = {"type": item}
    for _ in range(ndim):
        schema = {"type": "array", "items": schema}
    return WithJsonSchema(schema)


def _floats(v) -> np.ndarray:
    return np.asarray(v, dtype=float)


def _ints(v) -> np.ndarray:
    return np.asarray(v, dtype=np.int64)


_AS_LISTS = PlainSerializer(_tolist, return_type=list)
# ndarray fields: validated to float / int64 arrays, serialized as nested lists
Vector = Annotated[np.ndarray, PlainValidator(_floats), _AS_LISTS, _schema("number", 1)]
Matrix = Annotated[np.ndarray, PlainValidator(_floats), _AS_LISTS, _schema("number", 2)]
IntVector = Annotated[np.ndarray, PlainValidator(_ints), _AS_LISTS, _schema("integer", 1)]
IntMatrix = Annotated[np.ndarray, PlainValidator(_ints), _AS_LISTS, _schema("integer", 2)]

Status = Literal["converged", "max_iterations", "stalled", "cancelled"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Energy(_Model):
    total: float
    terms: dict[str, float] = Field(default_factory=dict)


class Timing(_Model):
    build_s: float
    solve_s: float
    analysis_s: float
    total_s: float


class MeshOut(_Model):
    vertices: Matrix = Field(description="mid-surface, (n, 3), scene units")
    faces: IntMatrix = Field(description="(m, 3); right-hand normals toward the top ply")
    rest: Matrix = Field(description="flat-panel positions, (n, 2)")


class PlyOut(_Model):
    vertices: Matrix = Field(description="the ply's mid-plane sheet, (n, 3), same faces as the mesh")


class Fields(_Model):
    k1: Vector = Field(description="larger principal curvature per vertex, 1/unit")
    k2: Vector = Field(description="smaller principal curvature per vertex, 1/unit")
    dir1: Matrix = Field(description="(n, 3) unit tangent of k1")
    dir2: Matrix = Field(description="(n, 3) unit tangent of k2")
    mean: Vector = Field(description="(k1 + k2) / 2 per vertex")
    gaussian: Vector = Field(description="k1 k2 per vertex")
    region: IntVector = Field(description="per face: region (arrangement face) index")


class Summary(_Model):
    k1: float
    k2: float
    dir1_angle: float = Field(description="degrees in [0, 180) from +x, in the flat panel")


class Refinement(_Model):
    """One solve of a ``mesh.target_error`` refinement."""

    size: float = Field(description="target edge length, scene units")
    vertices: int
    status: Status
    iterations: int
    k1: float
    k2: float
    relative: float | None = Field(description="estimated error (from the solve before), "
                                   "None for the first")
    time_s: float


class ErrorEstimate(_Model):
    """Discretization error of ``summary`` from a companion solve at twice the mesh size.

    Richardson with the observed order p = 2 (docs/validation.md): the error of the
    fine solve is about (S_h - S_2h) / (2^p - 1).
    """

    relative: float = Field(description="max(|dk1|, |dk2|) / max(|k1|, |k2|) of the summary")
    k1: float = Field(description="Richardson-extrapolated summary k1")
    k2: float = Field(description="Richardson-extrapolated summary k2")
    coarse_k1: float
    coarse_k2: float
    size: float = Field(description="target edge length of the solve, scene units")
    coarse_size: float
    coarse_vertices: int
    coarse_status: Status
    order: float = 2.0
    reliable: bool = Field(description="False when the companion did not converge, is too "
                           "coarse, or differs so much that it is not in the asymptotic range")
    time_s: float
    message: str
    target: float | None = Field(default=None, description="mesh.target_error, when given")
    met: bool | None = Field(default=None, description="target_error: relative <= target "
                             "(and reliable)")
    refinements: list[Refinement] | None = Field(
        default=None, description="target_error: every solve, coarse to fine")


class HistoryItem(_Model):
    iteration: int
    energy: float
    residual: float
    step: float
    regularization: str = "none"


class Result(_Model):
    """Outcome of :func:`solver.simulate`."""

    version: Literal[1] = 1
    status: Status
    message: str
    iterations: int
    residual: float
    energy: Energy
    timing: Timing
    mesh: MeshOut
    plies: list[PlyOut]
    fields: Fields
    summary: Summary
    history: list[HistoryItem]
    error_estimate: ErrorEstimate | None = Field(
        default=None, description="present when scene.mesh.estimate_error is true or "
        "mesh.target_error is given")
    warnings: list[str] = Field(
        default_factory=list, description="sentences about a result that is valid but "
        "needs care, e.g. a panel that passes through itself (no self-contact is modelled)")
    diagnostics: dict = Field(default_factory=dict,
                              description="solver details: term costs, load steps, backend")

    # the full converged state for warm starts (solver.warm_start); not part of the wire
    _warm: Any = PrivateAttr(default=None)

    @property
    def success(self) -> bool:
        return self.status == "converged"

    def warm_start(self):
        """The :class:`~solver.warm_start.WarmStart` of this result (None unless it
        converged): pass it, or the result itself, as ``simulate(scene, start=...)``."""
        return self._warm

    def set_warm_start(self, warm) -> None:
        self._warm = warm

    def to_dict(self) -> dict:
        """The wire-format dict (JSON-ready)."""
        return self.model_dump(mode="json")
