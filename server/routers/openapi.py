"""OpenAPI pieces: the scene as the request body, the result, the error responses.

The routes read the body themselves (size limit, NaN handling, validation off the event
loop), so FastAPI does not see a body parameter; the scene schema is declared here and the
models' JSON Schemas are merged into ``components.schemas`` by :func:`install`, which also
adds to the scene's components the rules the geometric checks enforce
(:func:`annotate_scene`): as JSON Schema where it can say them (``not``, ``anyOf``,
``minItems``), else in the descriptions (the panel's minimum size, thickness against the
panel, slivers, ...).
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from ..exports import MEDIA_TYPES

JOB_EXAMPLE = "3f2b9c0e8a7d4e21b6c5a4f3e2d1c0b9"

#: the example scene of the API reference (a small bilayer ribbon)
SCENE_EXAMPLE = {
    "surface": {"kind": "ribbon", "length": 4, "width": 2},
    "plies": [
        {"thickness": 0.1, "material": "carbon_epoxy",
         "fibers": {"kind": "uniform", "angle": 0}},
        {"thickness": 0.1, "material": "carbon_epoxy",
         "fibers": {"kind": "uniform", "angle": 90}, "shrinkage": 0.01},
    ],
    "mesh": {"preset": "preview"},
}

SCENE_BODY = {
    "requestBody": {
        "required": True,
        "content": {"application/json": {
            "schema": {"$ref": "#/components/schemas/Scene"},
            "example": SCENE_EXAMPLE,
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
#: 422 of the routes without a body
QUERY_ERROR: dict[str, Any] = {"description": "A bad query parameter (`format`, `fields`): "
                                              "`detail` names it and why",
                               "content": _DETAIL}

_BINARY = {"type": "string", "format": "binary"}
#: the 200 answer of the routes that return a result: JSON (whole, or the ``fields`` named)
#: or, with ``format``, a file
RESULT_RESPONSE: dict[str, Any] = {
    "description": "The result (wire format v1; with `fields`, only those fields), or with "
                   "`format` the file: `obj` model/obj, `ply` application/x-ply, `glb` "
                   "model/gltf-binary, `3dm` application/x-3dm (`Content-Disposition: "
                   "attachment`)",
    "content": {
        MEDIA_TYPES["json"]: {"schema": {"anyOf": [
            {"$ref": "#/components/schemas/Result"},
            {"$ref": "#/components/schemas/ResultFields"},
        ]}},
        **{MEDIA_TYPES[f]: {"schema": _BINARY} for f in ("obj", "ply", "glb", "3dm")},
    },
}


def install(app: FastAPI) -> None:
    from solver.result import Result
    from solver.scene.schema import Scene
    from solver.sweep.spec import SweepSpec

    def openapi() -> dict[str, Any]:
        if app.openapi_schema:
            return app.openapi_schema
        schema = get_openapi(title=app.title, version=app.version,
                             description=app.description, routes=app.routes)
        comps = schema.setdefault("components", {}).setdefault("schemas", {})
        for model in (Scene, Result, SweepSpec):
            s = model.model_json_schema(ref_template="#/components/schemas/{model}")
            for name, sub in s.pop("$defs", {}).items():
                comps.setdefault(name, sub)
            comps[model.__name__] = s
        # ?fields=: the same properties, none required
        partial = {k: v for k, v in comps["Result"].items() if k not in ("required", "title")}
        partial["title"] = "ResultFields"
        partial["description"] = "The fields of the result named by `?fields=`."
        comps["ResultFields"] = partial
        annotate_scene(comps)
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


def _append(schema: dict | None, text: str) -> None:
    """Append a sentence to ``schema``'s description (once)."""
    if schema is None:
        return
    old = schema.get("description", "")
    if text not in old:
        schema["description"] = f"{old.rstrip()} {text}".strip()


def _prop(comps: dict, model: str, name: str) -> dict | None:
    return comps.get(model, {}).get("properties", {}).get(name)


def annotate_scene(comps: dict) -> None:
    """Add to the scene's component schemas the rules that ``solver.parse_scene`` checks
    beyond its pydantic schema: as JSON Schema where JSON Schema can state them, in the
    description otherwise. Idempotent, and harmless where the models already say it."""
    from solver.scene import schema as scene_schema

    # the constants of solver.scene.schema, read defensively (the solver owns them)
    min_size = getattr(scene_schema, "MIN_PANEL_SIZE", 1e-6)
    sliver = getattr(scene_schema, "SLIVER_WIDTH", 1e-5)
    t_lo = getattr(scene_schema, "MIN_THICKNESS_RATIO", None)
    t_hi = getattr(scene_schema, "MAX_THICKNESS_RATIO", 1.0)
    size = (f"The panel's bounding-box diagonal must be at least {min_size:g} scene "
            "units (smaller is a units slip).")
    for model in ("PlateSurface", "RibbonSurface"):
        _append(comps.get(model), size + " For a rectangle: hypot(length, width) >= "
                f"{min_size:g}.")
        _append(_prop(comps, model, "length"), "Along x, scene units; > 0.")
        _append(_prop(comps, model, "width"), "Along y, scene units; > 0.")
    _append(comps.get("FreeformSurface"), size)
    _append(_prop(comps, "FreeformSurface", "boundary"),
            "At least 3 distinct points; must not cross itself and must enclose area "
            "(the first point may be repeated at the end; either orientation).")
    _append(_prop(comps, "FreeformSurface", "holes"),
            "Each hole lies strictly inside the outline (not touching it) and apart from "
            "the other holes.")
    across = "the panel's bounding-box diagonal" if t_hi == 1 else f"{t_hi:g} of the panel's bounding-box diagonal"
    thick = f"Scene units; > 0 and less than {across}"
    if t_lo is not None:
        thick += f", and at least {t_lo:g} of that diagonal"
        thick += f"; the plies together (each at its thickest) must also be less than {across}"
    thick += " (otherwise a units slip)."
    _append(_prop(comps, "Ply", "thickness"), thick)
    _append(_prop(comps, "RegionLabel", "thickness"), "Overrides the ply's thickness in "
            "this region. " + thick)
    _append(_prop(comps, "RegionLabel", "point"), "Strictly inside the panel and not on a "
            "cutter; at most one label per region.")
    _append(_prop(comps, "PixelFibers", "angles"), "Rows of angles (degrees), row 0 at min "
            "y; every row the same length.")
    _append(comps.get("RegionFibers"),
            "Every cutter must split the panel (alone or with other cutters); open cutters "
            "are extended by 1e-6 of the panel's size at both ends. A region thinner than "
            f"{sliver:g} of the panel's diagonal is an error.")
    _append(_prop(comps, "CustomMaterial", "nu12"),
            "|nu12| < sqrt(E1/E2), which keeps the stiffness positive definite.")
    _append(comps.get("IsotropicFibers"), "Needs an isotropic material (E1 = E2, "
            "G12 = E1/(2(1+nu12)), e.g. 'isotropic_resin'), and a shrinkage given as one "
            "number or with equal transverse and fiber values.")
    mesh = comps.get("MeshSpec")
    if mesh is not None:
        _append(mesh, "Give one of `preset`, `size` and `target_error` (none: preset "
                "'default').")
        types = {"preset": "string", "size": "number", "target_error": "number"}
        pairs = [("preset", "size"), ("preset", "target_error"), ("size", "target_error")]
        mesh.setdefault("not", {"anyOf": [
            {"required": [a, b], "properties": {a: {"type": types[a]}, b: {"type": types[b]}}}
            for a, b in pairs]})
        _append(_prop(comps, "MeshSpec", "size"), "Capped at the panel's diagonal.")
    direction = _prop(comps, "Gravity", "direction")
    if direction is not None:
        _append(direction, "Non-zero; normalized by the solver.")
        direction.setdefault("not", {"items": {"const": 0}})
    support = comps.get("Support")
    if support is not None:
        _append(support, "Give `points` (non-empty) or `segment`, not both.")
        support.setdefault("anyOf", [
            {"required": ["points"], "properties": {"points": {"type": "array", "minItems": 1}}},
            {"required": ["segment"], "properties": {"segment": {"type": "array"}}},
        ])
        support.setdefault("not", {"required": ["points", "segment"],
                                   "properties": {"points": {"type": "array"},
                                                  "segment": {"type": "array"}}})
