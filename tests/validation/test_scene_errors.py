"""Bad scenes give an error whose path names the offending field and whose message is a sentence.

Schema errors come from pydantic (turned into FastAPI's shape by ``validation_detail``),
geometric ones from ``validate_geometry`` / ``build_mesh`` as ``SceneError``. Both end up as
``[{"loc": ["body", ...], "msg": "...", "type": "..."}]``.
"""

from __future__ import annotations

import copy
import json
import math

import pytest
from pydantic import ValidationError

from solver.geometry import meshing
from solver.laminate.materials import PRESETS
from solver.scene.checks import parse_scene, validate_geometry
from solver.scene.errors import SceneError, format_path, validation_detail
from solver.scene.schema import Scene

BASE = {
    "version": 1,
    "units": "cm",
    "surface": {"kind": "plate", "length": 10, "width": 10},
    "plies": [
        {"thickness": 0.2, "material": "carbon_epoxy", "fibers": {"kind": "uniform", "angle": 0}},
        {
            "thickness": 0.2,
            "material": "carbon_epoxy",
            "fibers": {"kind": "uniform", "angle": 90},
            "shrinkage": 0.03,
        },
    ],
}


def scene_with(**changes):
    d = copy.deepcopy(BASE)
    for path, value in changes.items():
        keys = [int(k) if k.isdigit() else k for k in path.split("__")]
        target = d
        for k in keys[:-1]:
            target = target[k]
        if value is _DELETE:
            del target[keys[-1]]
        else:
            target[keys[-1]] = value
    return d


_DELETE = object()


def errors_of(data) -> list[dict]:
    """The FastAPI-shaped error list for ``data`` (schema, then geometry)."""
    try:
        parse_scene(data)
    except SceneError as exc:
        return exc.to_detail()
    raise AssertionError("scene was accepted")


def assert_plain_sentence(msg: str):
    assert msg[0].isalpha() or msg[0] == "'", msg
    assert msg.endswith("."), msg
    for jargon in ("Input should", "Value error", "pydantic", "{", "}", "union_tag", "model_type"):
        assert jargon not in msg, msg
    assert len(msg.split()) >= 4, msg


def only_error(data, loc):
    errs = errors_of(data)
    locs = [e["loc"] for e in errs]
    assert ["body", *loc] in locs, (loc, errs)
    err = errs[locs.index(["body", *loc])]
    assert_plain_sentence(err["msg"])
    json.dumps(errs)  # serializable as an HTTP body
    return err


# -- the valid base ----------------------------------------------------------------------------


def test_base_scene_is_valid_and_round_trips():
    s = parse_scene(BASE)
    again = Scene.model_validate(s.model_dump())
    assert again == s
    assert s.mesh.preset == "default" and s.mesh.pattern == "random" and s.mesh.seed == 0
    assert s.solver.tolerance == 1e-8 and s.solver.max_iterations == 200
    assert s.plies[0].shrinkage == 0.0 and s.effects.names() == []


def test_schema_generates():
    schema = Scene.model_json_schema()
    text = json.dumps(schema)
    assert "carbon_epoxy" in text and "freeform" in text and "exclusiveMaximum" in text
    assert schema["additionalProperties"] is False


# -- schema errors -----------------------------------------------------------------------------


@pytest.mark.parametrize("value", [-0.1, 0, "thick", None])
def test_bad_thickness(value):
    err = only_error(scene_with(plies__1__thickness=value), ["plies", 1, "thickness"])
    assert err["msg"].startswith("plies[1].thickness must be")


def test_negative_thickness_message():
    err = only_error(scene_with(plies__1__thickness=-1), ["plies", 1, "thickness"])
    assert err["msg"] == "plies[1].thickness must be greater than 0."


def test_no_plies():
    err = only_error(scene_with(plies=[]), ["plies"])
    assert "at least 1 ply" in err["msg"]


def test_missing_surface():
    err = only_error(scene_with(surface=_DELETE), ["surface"])
    assert "required" in err["msg"]


def test_ragged_pixel_matrix_points_at_the_row():
    fibers = {"kind": "pixels", "angles": [[0, 45, 90], [0, 45, 90], [0, 45]]}
    err = only_error(scene_with(plies__0__fibers=fibers), ["plies", 0, "fibers", "angles", 2])
    assert "row 0 has 3" in err["msg"]
    assert err["type"] == "value_error.scene"


@pytest.mark.parametrize(
    "angles, loc",
    [([], ["plies", 0, "fibers", "angles"]), ([[0, 1], []], ["plies", 0, "fibers", "angles", 1])],
)
def test_empty_pixel_matrix(angles, loc):
    only_error(scene_with(plies__0__fibers={"kind": "pixels", "angles": angles}), loc)


def test_unknown_material_lists_presets():
    err = only_error(scene_with(plies__1__material="carbon-epoxy"), ["plies", 1, "material"])
    for name in PRESETS:
        assert name in err["msg"]
    assert "carbon-epoxy" in err["msg"]


def test_material_of_wrong_type():
    err = only_error(scene_with(plies__1__material=7), ["plies", 1, "material"])
    assert "carbon_epoxy" in err["msg"]


def test_custom_material_errors():
    mat = {"E1": 100, "E2": 10, "G12": 5, "nu12": 0.3}  # no density
    only_error(scene_with(plies__0__material=mat), ["plies", 0, "material", "density"])
    mat = {"E1": 100, "E2": 10, "G12": 5, "nu12": 0.3, "density": 1500, "alpha3": 1}
    err = only_error(scene_with(plies__0__material=mat), ["plies", 0, "material", "alpha3"])
    assert "alpha1" in err["msg"]  # lists the known fields
    mat = {"E1": 10, "E2": 10, "G12": 5, "nu12": 1.2, "density": 1500}
    err = only_error(scene_with(plies__0__material=mat), ["plies", 0, "material"])
    assert "nu12" in err["msg"]


@pytest.mark.parametrize("value", [1.0, 1.5, -1.0, {"transverse": 1.0}, {"fiber": -2}])
def test_shrinkage_of_100_percent_or_more(value):
    loc = ["plies", 1, "shrinkage"]
    if isinstance(value, dict):
        loc.append(next(iter(value)))
    err = only_error(scene_with(plies__1__shrinkage=value), loc)
    assert "100 %" in err["msg"]


def test_shrinkage_not_a_number():
    only_error(scene_with(plies__1__shrinkage="3%"), ["plies", 1, "shrinkage"])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_nan_and_inf_anywhere(bad):
    cases = [
        (scene_with(surface__length=bad), ["surface", "length"]),
        (scene_with(plies__0__fibers__angle=bad), ["plies", 0, "fibers", "angle"]),
        (scene_with(plies__1__shrinkage=bad), ["plies", 1, "shrinkage"]),
        (
            scene_with(plies__0__fibers={"kind": "pixels", "angles": [[0, bad]]}),
            ["plies", 0, "fibers", "angles", 0, 1],
        ),
        (scene_with(effects={"gravity": {"g": bad}}), ["effects", "gravity", "g"]),
    ]
    for data, loc in cases:
        err = only_error(data, loc)
        assert "finite" in err["msg"], err


def test_nan_in_json_text():
    body = json.dumps(scene_with(surface__width=math.nan))  # Python writes NaN
    assert "NaN" in body
    err = only_error(json.loads(body), ["surface", "width"])
    assert "NaN" in err["msg"]


def test_unknown_fields_are_caught():
    err = only_error(scene_with(plies__0__thikness=0.2), ["plies", 0, "thikness"])
    assert "thickness" in err["msg"] and "spelling" in err["msg"]
    only_error(scene_with(surfce={}), ["surfce"])
    only_error(scene_with(surface__lenght=3), ["surface", "lenght"])


def test_unknown_kinds():
    err = only_error(scene_with(surface={"kind": "disc", "radius": 1}), ["surface"])
    assert "plate" in err["msg"] and "disc" in err["msg"]
    err = only_error(scene_with(plies__0__fibers={"angle": 3}), ["plies", 0, "fibers"])
    assert "kind" in err["msg"]


def test_union_tags_do_not_leak_into_paths():
    # the regions list inside fibers of kind "regions" keeps its name; the tag is dropped
    fibers = {"kind": "regions", "regions": [{"point": [0, 0], "angle": 0, "thickness": -1}]}
    only_error(
        scene_with(plies__0__fibers=fibers), ["plies", 0, "fibers", "regions", 0, "thickness"]
    )
    fibers = {
        "kind": "regions",
        "regions": [
            {
                "point": [0, 0],
                "angle": 0,
                "material": {"E1": -1, "E2": 1, "G12": 1, "nu12": 0.3, "density": 1},
            }
        ],
    }
    only_error(
        scene_with(plies__0__fibers=fibers),
        ["plies", 0, "fibers", "regions", 0, "material", "E1"],
    )
    err = only_error(
        scene_with(plies__0__fibers={"kind": "regions", "regions": [{"point": [0], "angle": 0}]}),
        ["plies", 0, "fibers", "regions", 0, "point"],
    )
    assert "[x, y]" in err["msg"]


def test_mesh_and_solver_fields():
    only_error(scene_with(mesh={"preset": "fast"}), ["mesh", "preset"])
    only_error(scene_with(mesh={"size": 0}), ["mesh", "size"])
    err = only_error(scene_with(mesh={"size": 1, "preset": "preview"}), ["mesh"])
    assert "only one" in err["msg"]
    only_error(scene_with(mesh={"pattern": "hex"}), ["mesh", "pattern"])
    only_error(scene_with(solver={"tolerance": -1}), ["solver", "tolerance"])
    only_error(scene_with(solver={"max_iterations": 0}), ["solver", "max_iterations"])
    only_error(scene_with(version=2), ["version"])
    only_error(scene_with(units="inch"), ["units"])


def test_isotropic_ply_rules():
    err = only_error(scene_with(plies__0__fibers={"kind": "isotropic"}), ["plies", 0])
    assert "isotropic_resin" in err["msg"]
    data = scene_with(
        plies__0__fibers={"kind": "isotropic"},
        plies__0__material="isotropic_resin",
        plies__0__shrinkage={"transverse": 0.01, "fiber": 0.0},
    )
    only_error(data, ["plies", 0])
    data["plies"][0]["shrinkage"] = 0.01
    parse_scene(data)


def test_validation_detail_accepts_fastapi_errors():
    try:
        Scene.model_validate(scene_with(plies__1__thickness=-1))
    except ValidationError as exc:
        raw = [dict(e, loc=("body", *e["loc"])) for e in exc.errors()]
    detail = validation_detail(raw, Scene)
    assert detail[0]["loc"] == ["body", "plies", 1, "thickness"]
    assert detail[0]["msg"] == "plies[1].thickness must be greater than 0."


# -- geometric errors --------------------------------------------------------------------------


def freeform(boundary, holes=()):
    return {"kind": "freeform", "boundary": boundary, "holes": list(holes)}


SQUARE = [[0, 0], [4, 0], [4, 4], [0, 4]]


def test_outline_of_two_points():
    err = only_error(scene_with(surface=freeform([[0, 0], [1, 1]])), ["surface", "boundary"])
    assert "3 points" in err["msg"]
    # three points of which two coincide (after closing): still two distinct ones
    err = only_error(
        scene_with(surface=freeform([[0, 0], [1, 1], [0, 0]])), ["surface", "boundary"]
    )
    assert "3 distinct points" in err["msg"]


def test_collinear_outline():
    err = only_error(
        scene_with(surface=freeform([[0, 0], [1, 1], [2, 2]])), ["surface", "boundary"]
    )
    assert "no area" in err["msg"]


def test_bow_tie_outline():
    err = only_error(
        scene_with(surface=freeform([[0, 0], [2, 2], [2, 0], [0, 2]])), ["surface", "boundary"]
    )
    assert "crosses itself" in err["msg"] and "(1, 1)" in err["msg"]


def test_closed_or_open_outline_both_fine_either_orientation():
    parse_scene(scene_with(surface=freeform(SQUARE)))
    parse_scene(scene_with(surface=freeform([*SQUARE, SQUARE[0]])))
    parse_scene(scene_with(surface=freeform(SQUARE[::-1])))


def test_holes():
    inside = [[1, 1], [2, 1], [2, 2], [1, 2]]
    parse_scene(scene_with(surface=freeform(SQUARE, [inside])))
    crossing = [[3, 1], [5, 1], [5, 2], [3, 2]]
    err = only_error(
        scene_with(surface=freeform(SQUARE, [inside, crossing])), ["surface", "holes", 1]
    )
    assert "inside the outline" in err["msg"]
    overlapping = [[1.5, 1.5], [3, 1.5], [3, 3], [1.5, 3]]
    err = only_error(
        scene_with(surface=freeform(SQUARE, [inside, overlapping])), ["surface", "holes", 1]
    )
    assert "hole 0" in err["msg"]
    bow = [[1, 1], [2, 2], [2, 1], [1, 2]]
    only_error(scene_with(surface=freeform(SQUARE, [bow])), ["surface", "holes", 0])


def regions(cutters, labels, default=0):
    return {"kind": "regions", "cutters": cutters, "regions": labels, "default_angle": default}


HALVES = [[[0, -5], [0, 5]]]  # splits the 10 x 10 plate into x < 0 and x > 0


def test_regions_valid():
    parse_scene(
        scene_with(
            plies__1__fibers=regions(
                HALVES, [{"point": [-2, 0], "angle": 30}, {"point": [2, 0], "angle": -30}]
            )
        )
    )


def test_label_point_outside_the_panel():
    data = scene_with(plies__1__fibers=regions(HALVES, [{"point": [20, 0], "angle": 30}]))
    err = only_error(data, ["plies", 1, "fibers", "regions", 0, "point"])
    assert "outside the panel" in err["msg"]


def test_label_point_in_a_hole():
    data = scene_with(
        surface=freeform(SQUARE, [[[1, 1], [3, 1], [3, 3], [1, 3]]]),
        plies__1__fibers=regions([], [{"point": [2, 2], "angle": 30}]),
    )
    only_error(data, ["plies", 1, "fibers", "regions", 0, "point"])


def test_two_labels_in_one_region():
    labels = [
        {"point": [-2, 0], "angle": 30},
        {"point": [2, 0], "angle": 0},
        {"point": [3, 3], "angle": 45},
    ]
    err = only_error(
        scene_with(plies__1__fibers=regions(HALVES, labels)),
        ["plies", 1, "fibers", "regions", 2, "point"],
    )
    assert "label 1" in err["msg"]


def test_label_on_a_cutter():
    data = scene_with(plies__1__fibers=regions(HALVES, [{"point": [0, 1], "angle": 30}]))
    err = only_error(data, ["plies", 1, "fibers", "regions", 0, "point"])
    assert "on a cutter" in err["msg"]


@pytest.mark.parametrize(
    "cutter",
    [
        [[0, -6], [0, 3]],  # enters the panel but stops inside it
        [[20, 0], [30, 0]],  # outside
        [[-1, -1], [1, 1]],  # entirely inside, open
        [[-5, -5], [5, -5]],  # along the outline
    ],
)
def test_cutter_that_splits_nothing(cutter):
    data = scene_with(plies__1__fibers=regions([HALVES[0], cutter], []))
    err = only_error(data, ["plies", 1, "fibers", "cutters", 1])
    assert "cutter" in err["msg"].lower()


def test_cutter_that_nearly_follows_the_outline():
    data = scene_with(plies__1__fibers=regions([HALVES[0], [[-6, -5 + 1e-7], [6, -5 + 1e-7]]], []))
    err = only_error(data, ["plies", 1, "fibers", "cutters", 1])
    assert "sliver" in err["msg"]


def test_cutters_that_split_together_or_as_loops_are_fine():
    # two open cutters that only close a region together: from the bottom edge to (0, 0),
    # and from the left edge to (0, 0)
    together = [[[0, -5], [0, 0]], [[-5, 0], [0, 0]]]
    parse_scene(scene_with(plies__1__fibers=regions(together, [{"point": [-1, -1], "angle": 5}])))
    loop = [[[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]]
    parse_scene(scene_with(plies__1__fibers=regions(loop, [{"point": [0, 0], "angle": 5}])))
    # a cutter drawn to end exactly on the outline, or a hair short of it
    short = [[[0, -5 + 1e-9], [0, 5 - 1e-9]]]
    parse_scene(scene_with(plies__1__fibers=regions(short, [{"point": [1, 0], "angle": 5}])))


def test_validate_geometry_accepts_a_dict():
    validate_geometry(BASE)
    with pytest.raises(SceneError) as info:
        validate_geometry(scene_with(surface=freeform([[0, 0], [2, 2], [2, 0], [0, 2]])))
    assert info.value.path == ("surface", "boundary")
    assert format_path(("plies", 1, "fibers", "angles", 2)) == "plies[1].fibers.angles[2]"


# -- too large ---------------------------------------------------------------------------------


def test_too_many_vertices_is_caught_before_meshing(monkeypatch):
    def no_meshing(*args, **kwargs):  # pragma: no cover - must not be reached
        raise AssertionError("meshing started")

    monkeypatch.setattr(meshing.triangle, "triangulate", no_meshing)
    monkeypatch.setattr(meshing, "arrangement", no_meshing)
    data = scene_with(mesh={"size": 1e-4})  # ~1e10 vertices
    scene = parse_scene(data)
    with pytest.raises(SceneError) as info:
        meshing.build_mesh(scene)
    assert info.value.path == ("mesh",)
    detail = info.value.to_detail()
    assert detail[0]["loc"] == ["body", "mesh"]
    assert_plain_sentence(detail[0]["msg"])
    assert "200,000" in detail[0]["msg"]
    # a huge pixel matrix is caught from its pixel count, also before meshing
    fine = {
        "kind": "pixels",
        "angles": [[(i + j) % 2 * 90 for j in range(600)] for i in range(600)],
    }
    with pytest.raises(SceneError):
        meshing.build_mesh(
            parse_scene(scene_with(plies__0__fibers=fine, mesh={"preset": "preview"}))
        )
    with pytest.raises(SceneError):
        meshing.build_mesh(scene_with(mesh={"preset": "accurate"}), max_vertices=100)


# -- nothing a client sends crashes the validation --------------------------------------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-5, 5)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.sampled_from(["", "plate", "pixels", "regions", "carbon_epoxy", "x"]),
    lambda kids: (
        st.lists(kids, max_size=4)
        | st.dictionaries(
            st.sampled_from(
                ["kind", "angle", "angles", "point", "length", "width", "E1", "cutters"]
            ),
            kids,
            max_size=3,
        )
    ),
    max_leaves=8,
)

PATHS = [
    ("surface",),
    ("surface", "length"),
    ("surface", "kind"),
    ("plies",),
    ("plies", 0),
    ("plies", 0, "fibers"),
    ("plies", 0, "fibers", "angle"),
    ("plies", 1, "material"),
    ("plies", 1, "shrinkage"),
    ("mesh",),
    ("solver",),
    ("effects",),
    ("units",),
]


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(PATHS), value=JSON)
def test_any_value_anywhere_gives_a_clean_error_or_a_scene(path, value):
    data = copy.deepcopy(BASE)
    target = data
    for k in path[:-1]:
        target = target[k]
    target[path[-1]] = value
    try:
        s = parse_scene(data)
    except SceneError as exc:
        detail = exc.to_detail()
        assert detail
        for d in detail:
            assert d["loc"][0] == "body" and isinstance(d["msg"], str) and d["msg"].endswith(".")
        json.dumps(detail)
        return
    try:
        meshing.build_mesh(s, max_vertices=5_000)
    except SceneError as exc:
        assert exc.path[0] == "mesh"
