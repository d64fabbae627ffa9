"""``GET /v1/schema/scene``: the scene's JSON Schema (``solver.Scene``)."""

from __future__ import annotations

from functools import lru_cache

from fastapi import APIRouter

from solver.scene.schema import Scene

router = APIRouter(prefix="/v1", tags=["schema"])


@lru_cache(maxsize=1)
def scene_schema() -> dict:
    return Scene.model_json_schema()


@router.get("/schema/scene", summary="JSON Schema of the scene (wire format v1)")
async def get_scene_schema() -> dict:
    return scene_schema()
