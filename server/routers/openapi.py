"""OpenAPI pieces: the scene as the request body, the result, the error responses.

The routes read the body themselves (size limit, NaN handling, validation off the event
loop), so FastAPI does not see a body parameter; the scene schema is declared here and the
models' JSON Schemas are merged into ``components.schemas`` by :func:`install`.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

JOB_EXAMPLE = "3f2b9c0e8a7d4e21b6c5a4f3e2d1c0b9"

SCENE_BODY = {
    "requestBody": {
        "required": True,
        "content": {"application/json": {
            "schema": {"$ref": "#/components/schemas/Scene"},
            "example": {
                "surface": {"kind": "ribbon", "length": 4, "width": 2},
                "plies": [
                    {"thickness": 0.1, "material": "carbon_epoxy",
                     "fibers": {"kind": "uniform", "angle": 0}},
                    {"thickness": 0.1, "material": "carbon_epoxy",
                     "fibers": {"kind": "uniform", "angle": 90}, "shrinkage": 0.01},
                ],
                "mesh": {"preset": "preview"},
            },
        }},
    }
}

_DETAIL = {"application/json": {"schema": {"$ref": "#/components/schemas/HTTPValidationError"}}}
ERRORS: dict[int | str, dict[str, Any]] = {
    400: {"description": "The body is not JSON"},
    401: {"description": "Missing or wrong API key (when MORPH_API_KEY is set)"},
    413: {"description": "Body too large, or the mesh would have too many vertices "
                         "(for /v1/simulate: more than the synchronous limit; use /v1/jobs)",
          "content": _DETAIL},
    422: {"description": "The scene is invalid: `detail` lists each field's path and why",
          "content": _DETAIL},
    503: {"description": "Busy (queue full) or shutting down; see Retry-After"},
}


def install(app: FastAPI) -> None:
    from solver.result import Result
    from solver.scene.schema import Scene

    def openapi() -> dict[str, Any]:
        if app.openapi_schema:
            return app.openapi_schema
        schema = get_openapi(title=app.title, version=app.version,
                             description=app.description, routes=app.routes)
        comps = schema.setdefault("components", {}).setdefault("schemas", {})
        for model in (Scene, Result):
            s = model.model_json_schema(ref_template="#/components/schemas/{model}")
            for name, sub in s.pop("$defs", {}).items():
                comps.setdefault(name, sub)
            comps[model.__name__] = s
        for name in ("HTTPValidationError", "ValidationError"):
            comps.setdefault(name, _FASTAPI_ERRORS[name])
        app.openapi_schema = schema
        return schema

    # FastAPI's documented way to customise the schema is to replace this method
    app.openapi = openapi  # type: ignore[method-assign]


_FASTAPI_ERRORS = {
    "ValidationError": {
        "title": "ValidationError", "type": "object", "required": ["loc", "msg", "type"],
        "properties": {
            "loc": {"title": "Location", "type": "array",
                    "items": {"anyOf": [{"type": "string"}, {"type": "integer"}]}},
            "msg": {"title": "Message", "type": "string"},
            "type": {"title": "Error Type", "type": "string"},
        },
    },
    "HTTPValidationError": {
        "title": "HTTPValidationError", "type": "object",
        "properties": {"detail": {"title": "Detail", "type": "array",
                                  "items": {"$ref": "#/components/schemas/ValidationError"}}},
    },
}
