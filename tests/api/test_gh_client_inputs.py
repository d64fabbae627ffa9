"""gh_client.inputs (plain lists -> wire-format scene) and gh_client.results (display)."""

from __future__ import annotations

import json

import pytest

import solver
from gh_client.inputs import (
    DEFAULT_MATERIAL,
    DEFAULT_PRESET,
    MATERIAL_PRESETS,
    MESH_PRESETS,
    SceneInputError,
    build_scene,
    normalize_units,
    parse_path,
    unit_label,
)
from gh_client.results import (
    colour,
    direction_segments,
    field_values,
    legend_range,
    scale_result,
    status_lines,
)
from solver import parse_scene

RECT = [[-5, -2, 0], [5, -2, 0], [5, 2, 0], [-5, 2, 0], [-5, -2, 0]]
CUT = [[0, -3], [0, 3]]  # splits RECT into a left and a right half
LEFT, RIGHT = [-2.5, 0, 0], [2.5, 0, 0]


def base(**kw):
    args = dict(outline=RECT, angles={(0,): [0], (1,): [90]}, thickness=[0.1],
                shrinkage=[0, 0.01], preset="preview")
    args.update(kw)
    return build_scene(**args)


def error(**kw):
    with pytest.raises(SceneInputError) as ei:
        base(**kw)
    return ei.value


# -- fibers from branches ---------------------------------------------------------------------


def test_uniform_plies():
    s = base()
    assert s["version"] == 1 and s["units"] == "cm" and s["mesh"] == {"preset": "preview"}
    assert s["surface"] == {"kind": "freeform",
                            "boundary": [[-5, -2], [5, -2], [5, 2], [-5, 2]]}
    assert [p["fibers"] for p in s["plies"]] == [{"kind": "uniform", "angle": 0.0},
                                                 {"kind": "uniform", "angle": 90.0}]
    assert [p["thickness"] for p in s["plies"]] == [0.1, 0.1]
    assert [p["shrinkage"] for p in s["plies"]] == [0.0, 0.01]
    assert [p["material"] for p in s["plies"]] == ["carbon_epoxy"] * 2
    parse_scene(s)  # the solver's own validation accepts it
    json.dumps(s, allow_nan=False)


def test_isotropic_ply_and_numbers_as_text():
    s = base(angles={(0,): ["iso"], (1,): [" 45 "]}, material=["isotropic_resin",
                                                                  "carbon_epoxy"])
    assert s["plies"][0]["fibers"] == {"kind": "isotropic"}
    assert s["plies"][1]["fibers"] == {"kind": "uniform", "angle": 45.0}
    assert [p["material"] for p in s["plies"]] == ["isotropic_resin", "carbon_epoxy"]
    parse_scene(s)


def test_regions_one_angle_per_label():
    s = base(angles={(0,): [0], (1,): [90, 45]}, cutters=[CUT], labels=[LEFT, RIGHT])
    f = s["plies"][1]["fibers"]
    assert f == {"kind": "regions", "cutters": [[[0.0, -3.0], [0.0, 3.0]]],
                 "regions": [{"point": [-2.5, 0.0], "angle": 90.0},
                             {"point": [2.5, 0.0], "angle": 45.0}],
                 "default_angle": 0.0}
    assert s["plies"][0]["fibers"]["kind"] == "uniform"  # one value stays uniform
    parse_scene(s)


def test_regions_with_an_extra_default_angle():
    s = base(angles={(0,): [0], (1,): [30, -60]}, cutters=[CUT], labels=[LEFT])
    f = s["plies"][1]["fibers"]
    assert f["regions"] == [{"point": [-2.5, 0.0], "angle": 30.0}]
    assert f["default_angle"] == -60.0
    parse_scene(s)
    s = base(angles={(0,): [0], (1,): [90, 45]}, cutters=[CUT], labels=[LEFT, RIGHT],
             default_angle=15)
    assert s["plies"][1]["fibers"]["default_angle"] == 15.0


def test_pixels_from_row_branches_in_any_order():
    rows = {(1, 1): [90, 45, 90], (1, 0): [0, 0, 30], (0,): [0]}
    s = base(angles=rows)
    assert s["plies"][1]["fibers"] == {"kind": "pixels",
                                       "angles": [[0.0, 0.0, 30.0], [90.0, 45.0, 90.0]]}
    parse_scene(s)


def test_mixed_plies_and_tree_forms():
    tree = [("{0}", [0]), ("{1;0}", [0, 90]), ("{1;1}", [90, 0]), ("2", [10, 20])]
    s = base(angles=tree, thickness=[0.1, 0.05, 0.1], shrinkage=0.01, cutters=[CUT],
             labels=[LEFT, RIGHT])
    assert [p["fibers"]["kind"] for p in s["plies"]] == ["uniform", "pixels", "regions"]
    assert [p["thickness"] for p in s["plies"]] == [0.1, 0.05, 0.1]
    assert [p["shrinkage"] for p in s["plies"]] == [0.01] * 3
    parse_scene(s)
    # a list of lists is one branch per ply
    s = base(angles=[[0], [90]])
    assert [p["fibers"]["angle"] for p in s["plies"]] == [0.0, 90.0]
    # a flat list is one branch: one ply
    s = base(angles=[30], shrinkage=0.01)
    assert len(s["plies"]) == 1 and s["plies"][0]["fibers"]["angle"] == 30.0


def test_parse_path():
    assert parse_path("{1;0}") == (1, 0) and parse_path("2") == (2,) and parse_path(3) == (3,)
    assert parse_path([0, 1]) == (0, 1)
    with pytest.raises(SceneInputError):
        parse_path("{a}")


# -- errors -----------------------------------------------------------------------------------


def test_angle_count_mismatch():
    e = error(angles={(0,): [0], (1,): [90, 45, 30, 10]}, cutters=[CUT], labels=[LEFT, RIGHT])
    assert e.input == "Angles"
    assert str(e).startswith("Angles: branch {1} has 4 angles but there are 2 label points")
    assert "one per label point (2)" in str(e) and "(3)" in str(e)


def test_several_angles_without_labels_suggests_graft():
    e = error(angles=[[0, 90]], shrinkage=0.01)
    assert "no label points" in str(e) and "Graft" in str(e)


def test_regions_need_cutters():
    e = error(angles={(0,): [0], (1,): [90, 45]}, labels=[LEFT, RIGHT])
    assert "no Cutters" in str(e)


def test_tree_shape_errors():
    assert "no branch for ply 1" in str(error(angles={(0,): [0], (2,): [90]}))
    assert "Simplify" in str(error(angles={(0, 0, 0): [0]}))
    assert "mixes" in str(error(angles={(0,): [0], (1,): [0], (1, 0): [0]}))
    assert "without gaps" in str(error(angles={(0,): [0], (1, 0): [0], (1, 2): [0]}))
    e = error(angles={(0,): [0], (1, 0): [0, 0], (1, 1): [0]})
    assert "different lengths" in str(e) and "{1;0}: 2" in str(e)
    assert "is empty" in str(error(angles={(0,): [], (1,): [0]}))
    assert "not an angle" in str(error(angles={(0,): ["north"], (1,): [0]}))
    assert "finite" in str(error(angles={(0,): [float("nan")], (1,): [0]}))
    assert "twice" in str(error(angles=[((0,), [0]), ("{0}", [0])]))
    assert error(angles=None).input == "Angles"


def test_per_ply_value_errors():
    e = error(thickness=[0.1, 0.2, 0.3])
    assert e.input == "Thickness" and "3 values for 2 plies" in str(e)
    assert "greater than 0" in str(error(thickness=[0.1, 0]))
    e = error(shrinkage=[0, 3])
    assert e.input == "Shrinkage" and "0.03 for 3 %" in str(e)
    assert error(shrinkage=None).input == "Shrinkage"
    assert error(shrinkage=[0, "lots"]).input == "Shrinkage"
    assert "not a mesh preset" in str(error(preset="ultra"))
    assert "positive" in str(error(preset=-1))
    assert "JSON" in str(error(material="{not json"))


def test_outline_errors():
    assert error(outline=None).input == "Outline"
    assert "at least 3" in str(error(outline=[[0, 0], [1, 0], [0, 0]]))
    assert "no area" in str(error(outline=[[0, 0], [1, 0], [2, 0]]))
    e = error(outline=[[0, 0, 0], [1, 0, 0], [1, 1, 1], [0, 1, 1]])
    assert "not flat in the XY plane" in str(e) and "Top view" in str(e)
    assert "not a number" in str(error(outline=[[0, 0], [1, "x"], [1, 1]]))
    assert "fewer than 2" in str(error(cutters=[[[0, 0], [0, 0]]]))


# -- outline, holes, units, materials ---------------------------------------------------------


def test_outline_at_constant_height_and_holes_from_rings():
    hole = [[-1, -1, 3], [1, -1, 3], [1, 1, 3], [-1, 1, 3]]
    outer = [[p[0], p[1], 3] for p in RECT]
    s = base(outline=[hole, outer])  # the largest ring is the outline, whatever the order
    assert s["surface"]["boundary"] == [[-5, -2], [5, -2], [5, 2], [-5, 2]]
    assert s["surface"]["holes"] == [[[-1, -1], [1, -1], [1, 1], [-1, 1]]]
    parse_scene(s)
    s = base(holes=[hole])
    assert len(s["surface"]["holes"]) == 1
    s = base(outline={"kind": "plate", "length": 10, "width": 10})
    assert s["surface"] == {"kind": "plate", "length": 10, "width": 10}


def test_units():
    assert normalize_units("Millimeters") == ("mm", 1.0)
    assert normalize_units("UnitSystem.Meters") == ("m", 1.0)
    assert normalize_units("cm") == ("cm", 1.0)
    assert normalize_units(None) == ("cm", 1.0)
    assert normalize_units("Inches") == ("cm", 2.54)
    assert normalize_units("feet") == ("cm", 30.48)
    with pytest.raises(SceneInputError) as ei:
        normalize_units("Yards")
    assert ei.value.input == "Units" and "inches" in str(ei.value)
    assert [unit_label(u) for u in ("Millimeters", "UnitSystem.Centimeters", "metres",
                                    "Inches", "feet", None)] == ["mm", "cm", "m", "in", "ft",
                                                                 "cm"]
    with pytest.raises(SceneInputError):
        unit_label("Yards")

    s = base(units="Millimeters", thickness=[1.0])
    assert s["units"] == "mm" and s["plies"][0]["thickness"] == 1.0
    s = base(units="inches", angles={(0,): [0], (1,): [90, 45]}, cutters=[CUT],
             labels=[LEFT, RIGHT], thickness=[0.04], preset=0.5)
    assert s["units"] == "cm"
    assert s["surface"]["boundary"][0] == [-5 * 2.54, -2 * 2.54]
    assert s["plies"][0]["thickness"] == pytest.approx(0.04 * 2.54)
    f = s["plies"][1]["fibers"]
    assert f["cutters"][0][1] == [0.0, 3 * 2.54]
    assert f["regions"][0]["point"] == [-2.5 * 2.54, 0.0]
    assert s["mesh"] == {"size": pytest.approx(1.27)}
    parse_scene(s)


def test_materials_and_mesh_size():
    custom = {"E1": 40000, "E2": 9000, "G12": 4000, "nu12": 0.28, "density": 1900}
    s = base(material=[json.dumps(custom), "glass_epoxy"], preset="0.5")
    assert s["plies"][0]["material"] == custom
    assert s["plies"][1]["material"] == "glass_epoxy"
    assert s["mesh"] == {"size": 0.5}
    s = base(material=None, preset=None, solver={"max_iterations": 50})
    assert s["plies"][0]["material"] == "carbon_epoxy" and s["mesh"] == {"preset": "default"}
    assert s["solver"] == {"max_iterations": 50}
    s = base(preset="Accurate", shrinkage=[{"transverse": 0.01, "fiber": 0.001}, 0])
    assert s["mesh"] == {"preset": "accurate"}
    assert s["plies"][0]["shrinkage"] == {"transverse": 0.01, "fiber": 0.001}
    parse_scene(s)


# -- results ----------------------------------------------------------------------------------

RESULT = {
    "status": "converged", "message": "stable", "iterations": 7, "residual": 2e-10,
    "timing": {"total_s": 0.25},
    "mesh": {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "faces": [[0, 1, 2]],
             "rest": [[0, 0], [1, 0], [0, 1]]},
    "plies": [{"vertices": [[0, 0, 0.1], [1, 0, 0.1], [0, 1, 0.1]]}],
    "fields": {"k1": [0.1, 0.2, -0.4], "k2": [0, 0, 0], "mean": [0.05, 0.1, -0.2],
               "gaussian": [0.01, 0, 0], "dir1": [[1, 0, 0], [0, 1, 0], [1, 0, 0]],
               "dir2": [[0, 1, 0], [1, 0, 0], [0, 1, 0]]},
    "summary": {"k1": 0.1, "k2": 0.0, "dir1_angle": 0.0},
}


def test_legend_and_colours():
    vals = field_values(RESULT, "K1")
    assert legend_range(vals) == (-0.4, 0.4)  # symmetric about 0 by default
    assert legend_range(vals, lo=-1, hi=2) == (-1.0, 2.0)
    assert legend_range(vals, hi=0.3) == (-0.3, 0.3)
    assert legend_range(vals, lo=-0.5) == (-0.5, 0.5)
    assert legend_range(vals, lo=2, hi=1) == (1.0, 2.0)
    assert legend_range([0.0, 0.0]) == (-1.0, 1.0)
    lo, hi = legend_range([0.5], 0.5, 0.5)
    assert lo < 0.5 < hi
    assert colour(-1, -1, 1) == (33, 102, 172)  # blue
    assert colour(0, -1, 1) == (247, 247, 247)  # white
    assert colour(1, -1, 1) == (178, 24, 43)  # red
    assert colour(5, -1, 1) == colour(1, -1, 1)  # clamped
    assert colour(float("nan"), -1, 1) == (128, 128, 128)
    with pytest.raises(ValueError):
        field_values(RESULT, "k3")


def test_direction_segments_and_scaling():
    segs = direction_segments(RESULT, length=2.0)
    assert segs[0] == ((-1.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    assert segs[1] == ((1.0, -1.0, 0.0), (1.0, 1.0, 0.0))
    segs = direction_segments(RESULT, length=2.0, proportional=True)
    assert segs[0] == ((-0.25, 0.0, 0.0), (0.25, 0.0, 0.0))  # |0.1| / 0.4
    auto = direction_segments(RESULT)
    edge = (1 + 1 + 2 ** 0.5) / 3
    assert auto[0][1][0] == pytest.approx(0.4 * edge)

    r = scale_result(RESULT, 2.54)
    assert r["mesh"]["vertices"][1] == [pytest.approx(1 / 2.54), 0, 0]
    assert r["fields"]["k1"][0] == pytest.approx(0.254)
    assert r["fields"]["gaussian"][0] == pytest.approx(0.01 * 2.54 ** 2)
    assert r["summary"]["k1"] == pytest.approx(0.254)
    assert RESULT["fields"]["k1"][0] == 0.1  # the original is unchanged
    assert scale_result(RESULT, 1.0) is RESULT


def test_status_lines():
    lines = status_lines(RESULT, "cm")
    assert lines[0] == "converged: stable"
    assert lines[1] == "k1 = 0.1 1/cm, k2 = 0 1/cm, dir1 = 0.0 deg"
    assert lines[2] == "residual 2.00e-10, 7 iterations, 0.25 s, 3 vertices"


# -- the presets the client knows are the solver's -----------------------------------------------


def _schema_enums(schema, key):
    """Every ``enum`` found under a property named ``key`` anywhere in a JSON Schema."""
    found = []

    def walk(node, prop=None):
        if isinstance(node, dict):
            if prop == key and "enum" in node:
                found.append(node["enum"])
            for k, v in node.items():
                if k == "properties" and isinstance(v, dict):
                    for name, sub in v.items():
                        walk(sub, name)
                else:
                    walk(v, prop if k in ("anyOf", "oneOf", "allOf") else None)
        elif isinstance(node, list):
            for v in node:
                walk(v, prop)

    walk(schema)
    return found


def test_presets_match_the_solver():
    """gh_client keeps its own copy of the preset names (it must not import solver): they
    are the names the solver's scene schema accepts, and the defaults are among them."""
    schema = solver.Scene.model_json_schema()
    mesh = _schema_enums(schema, "preset")
    assert mesh and all(sorted(e) == sorted(MESH_PRESETS) for e in mesh), mesh
    materials = [e for e in _schema_enums(schema, "material") if all(isinstance(x, str)
                                                                     for x in e)]
    assert materials and all(sorted(e) == sorted(MATERIAL_PRESETS) for e in materials), materials
    assert DEFAULT_MATERIAL in MATERIAL_PRESETS and DEFAULT_PRESET in MESH_PRESETS


@pytest.mark.parametrize("text,target", [("1%", 0.01), (" 0.5 % ", 0.005), ("50%", 0.5)])
def test_preset_as_a_target_error(text, target):
    """'Preset' 1% = mesh.target_error 0.01: the solver refines until its estimate is below."""
    s = base(preset=text)
    assert s["mesh"] == {"target_error": pytest.approx(target)}
    assert parse_scene(s).mesh.target_error == pytest.approx(target)


@pytest.mark.parametrize("text", ["0%", "-1%", "60%", "abc%", "%"])
def test_bad_target_error_names_the_preset_input(text):
    err = error(preset=text)
    assert str(err).startswith("Preset") and "target error" in str(err)
