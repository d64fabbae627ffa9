"""``GET /v1/schema/scene``, ``GET /v1/schema/sweep`` and ``GET /v1/schema/fit``: the JSON
Schemas of the scene (``solver.Scene``), of the sweep spec (``solver.sweep.SweepSpec``) and
of the fit problem (``solver.fit.FitProblem``)."""

from __future__ import annotations

from functools import lru_cache

from fastapi import APIRouter

from solver.fit.problem import FitProblem
from solver.scene.schema import Scene
from solver.sweep.spec import SweepSpec

router = APIRouter(prefix="/v1", tags=["schema"])


@lru_cache(maxsize=1)
def scene_schema() -> dict:
    return Scene.model_json_schema()


@lru_cache(maxsize=1)
def sweep_schema() -> dict:
    return SweepSpec.model_json_schema()


@router.get("/schema/scene", summary="JSON Schema of the scene (wire format v1)")
async def get_scene_schema() -> dict:
    return scene_schema()


@router.get("/schema/sweep", summary="JSON Schema of a sweep spec (docs/sweep.md)")
async def get_sweep_schema() -> dict:
    return sweep_schema()


@lru_cache(maxsize=1)
def fit_schema() -> dict:
    return FitProblem.model_json_schema()


@router.get("/schema/fit", summary="JSON Schema of a fit problem (docs/fit.md)")
async def get_fit_schema() -> dict:
    return fit_schema()
