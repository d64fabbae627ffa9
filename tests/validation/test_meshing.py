"""The panel mesh: valid, conforming to every region boundary, sized as promised, deterministic;
and the per-ply fields it carries."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from solver.geometry import meshing
from solver.geometry.arrangement import pixel_border_lines
from solver.geometry.meshing import (
    PRESET_FRACTIONS,
    _supports,
    build_mesh,
    estimate_vertices,
    target_size,
)
from solver.laminate.fields import ply_fields
from solver.laminate.materials import PRESETS
from solver.scene.checks import parse_scene
from solver.scene.errors import SceneError

UNIFORM = {"thickness": 0.2, "material": "carbon_epoxy", "fibers": {"kind": "uniform", "angle": 0}}


def scene(surface, plies=None, **mesh):
    return parse_scene(
        {"surface": surface, "plies": plies or [UNIFORM], "mesh": mesh or {"preset": "default"}}
    )


def plate(length=10.0, width=10.0, kind="plate"):
    return {"kind": kind, "length": length, "width": width}


def circle(r, n, cx=0.0, cy=0.0):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([cx + r * np.cos(t), cy + r * np.sin(t)], axis=1).tolist()


FREEFORM_WITH_HOLE = {
    "kind": "freeform",
    "boundary": [[-5, -3], [6, -4], [7, 2], [1, 5], [-4, 3]],
    "holes": [circle(1.5, 24, 0.5, 0.0)],
}

CUTTERS = [
    [[-6, -6], [8, 5]],  # crosses the whole panel
    [[2, -5], [3, 0], [5, 6]],  # a polyline, crossing the first one
    [[-3, -1.5], [-1.5, -1.5], [-1.5, 1.5], [-3, 1.5], [-3, -1.5]],  # a closed loop inside
]


def regions_ply(cutters, labels=(), default=0.0, **extra):
    return dict(
        UNIFORM,
        fibers={
            "kind": "regions",
            "cutters": cutters,
            "regions": list(labels),
            "default_angle": default,
        },
        **extra,
    )


def pixels_ply(angles):
    return dict(UNIFORM, fibers={"kind": "pixels", "angles": angles})


# -- checks ------------------------------------------------------------------------------------


def check_mesh(mesh, panel):
    V, F = mesh.vertices, mesh.faces
    assert V.ndim == 2 and V.shape[1] == 2 and F.ndim == 2 and F.shape[1] == 3
    assert F.dtype.kind == "i" and F.min() >= 0 and F.max() < len(V)
    assert len(np.unique(F)) == len(V), "unused vertices"
    assert len(np.unique(V, axis=0)) == len(V), "duplicate vertices"
    assert np.isfinite(V).all()
    area = mesh.face_areas()
    assert (area > 1e-10 * mesh.size**2).all(), "clockwise or degenerate triangles"
    assert len(np.unique(np.sort(F, axis=1), axis=0)) == len(F), "duplicate triangles"
    # the mesh covers its regions exactly, and they the panel (densely sampled curves are
    # thinned to within SIMPLIFY * h of the outline)
    assert area.sum() == pytest.approx(sum(r.area for r in mesh.regions), rel=1e-9)
    tol = meshing.SIMPLIFY * mesh.size + 1e-9
    assert area.sum() == pytest.approx(panel.area, abs=tol * panel.length)
    # manifold: every edge in one or two triangles
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    _, cnt = np.unique(e, axis=0, return_counts=True)
    assert cnt.max() <= 2
    # boundary edges run along the outline and the holes, with the panel on their left
    b = mesh.boundary_edges
    assert len(b) == (cnt == 1).sum()
    p, q = V[b[:, 0]], V[b[:, 1]]
    assert np.hypot(*(q - p).T).sum() == pytest.approx(panel.length, rel=1e-2)
    mid = 0.5 * (p + q)
    assert (shapely.distance(shapely.points(mid), panel.boundary) <= tol).all()
    normal_in = np.stack([-(q - p)[:, 1], (q - p)[:, 0]], axis=1)
    probe = mid + 1e-4 * normal_in
    assert shapely.contains_xy(panel, probe[:, 0], probe[:, 1]).all()
    # each triangle lies in its region: the centroid and points near each corner are inside
    check_regions(mesh)


def check_regions(mesh):
    V, F = mesh.vertices, mesh.faces
    assert mesh.face_region.shape == (len(F),)
    assert mesh.face_region.min() >= 0 and mesh.face_region.max() < len(mesh.regions)
    c = V[F].mean(axis=1)
    tol = 1e-9 * mesh.size
    for k, region in enumerate(mesh.regions):
        sel = mesh.face_region == k
        assert sel.any(), f"region {k} has no triangles"
        grown = region.buffer(tol)
        for w in (0.0, 0.9, 0.99):
            for corner in range(3):
                pts = c[sel] + w * (V[F[sel, corner]] - c[sel])
                assert shapely.contains_xy(grown, pts[:, 0], pts[:, 1]).all()
        assert mesh.face_areas()[sel].sum() == pytest.approx(region.area, rel=1e-9)


def check_lines_covered(mesh, lines, panel):
    """Every line (clipped to the panel) is a union of mesh edges."""
    V = mesh.vertices
    e = mesh.edges()
    a, b = V[e[:, 0]], V[e[:, 1]]
    for line in lines:
        inside = line.intersection(panel)
        if inside.length == 0:
            continue
        tol = 1e-9 * mesh.size
        on = (
            (shapely.distance(shapely.points(a), inside) < tol)
            & (shapely.distance(shapely.points(b), inside) < tol)
            & (shapely.distance(shapely.points(0.5 * (a + b)), inside) < tol)
        )
        covered = np.hypot(*(b[on] - a[on]).T).sum()
        assert covered == pytest.approx(inside.length, rel=1e-7), line


def polygon_of(s):
    from solver.geometry.panel import panel_polygon

    return panel_polygon(s)


# -- surfaces ----------------------------------------------------------------------------------


@pytest.mark.parametrize("pattern", ["random", "regular"])
@pytest.mark.parametrize(
    "surface",
    [plate(), plate(20, 2, "ribbon"), FREEFORM_WITH_HOLE],
    ids=["plate", "ribbon", "hole"],
)
def test_surfaces_mesh_validly(surface, pattern):
    s = scene(surface, preset="default", pattern=pattern)
    m = build_mesh(s)
    check_mesh(m, polygon_of(s))
    n_est = estimate_vertices(s)
    assert n_est / 2 <= m.n_vertices <= 2 * n_est
    assert len(m.regions) == 1 and (m.face_region == 0).all()


def test_quality():
    m = build_mesh(scene(FREEFORM_WITH_HOLE, preset="default"))
    P = m.vertices[m.faces]
    ang = []
    for i in range(3):
        u = P[:, (i + 1) % 3] - P[:, i]
        v = P[:, (i + 2) % 3] - P[:, i]
        cos = (u * v).sum(1) / np.hypot(*u.T) / np.hypot(*v.T)
        ang.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    assert np.min(ang) > 20  # Triangle's 30 degrees, except at sharp input corners
    e = m.edges()
    lengths = np.hypot(*(m.vertices[e[:, 0]] - m.vertices[e[:, 1]]).T)
    assert 0.7 < np.median(lengths) / m.size < 1.3


def test_regular_pattern_is_a_lattice():
    m = build_mesh(scene(plate(), preset="default", pattern="regular"))
    e = m.edges()
    lengths = np.hypot(*(m.vertices[e[:, 0]] - m.vertices[e[:, 1]]).T)
    assert np.mean(np.abs(lengths / m.size - 1) < 1e-9) > 0.6
    d = m.vertices[e[:, 1]] - m.vertices[e[:, 0]]
    ang = np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 60
    on_boundary = np.zeros(m.n_vertices, dtype=bool)
    on_boundary[m.boundary_edges.ravel()] = True
    lattice = (np.abs(lengths / m.size - 1) < 1e-9) & ~on_boundary[e].any(axis=1)
    assert lattice.sum() > 0.5 * len(e)
    assert np.allclose(np.minimum(ang[lattice], 60 - ang[lattice]), 0, atol=1e-6)


def test_presets_are_ordered_and_relative_to_the_panel():
    sizes = [target_size(scene(plate(), preset=p)) for p in ("preview", "default", "accurate")]
    assert sizes[0] > sizes[1] > sizes[2]
    counts = [
        build_mesh(scene(plate(), preset=p)).n_vertices for p in ("preview", "default", "accurate")
    ]
    assert counts[0] < counts[1] < counts[2]
    assert sizes[1] == pytest.approx(PRESET_FRACTIONS["default"] * 10.0)
    # presets are relative: the same panel drawn 10 times smaller gets the same resolution
    small = build_mesh(scene(plate(1, 1), preset="default"))
    big = build_mesh(scene(plate(), preset="default"))
    assert small.size == pytest.approx(big.size / 10)
    assert small.n_vertices == pytest.approx(big.n_vertices, rel=0.05)


def test_narrow_ribbon_has_three_elements_across():
    s = scene(plate(100, 1, "ribbon"), preset="preview")
    assert target_size(s) == pytest.approx(1 / 3)
    m = build_mesh(s)
    check_mesh(m, polygon_of(s))
    # a vertical line through the middle crosses at least 3 triangles
    x = 0.123
    P = m.vertices[m.faces]
    crossing = (P[..., 0].min(1) < x) & (P[..., 0].max(1) > x)
    assert crossing.sum() >= 3


def test_explicit_size_is_used():
    s = scene(plate(), size=0.5)
    assert target_size(s) == 0.5
    m = build_mesh(s)
    assert m.size == 0.5
    assert abs(m.n_vertices / estimate_vertices(s) - 1) < 0.5


def test_deterministic():
    plies = [pixels_ply([[0, 45], [90, 30]]), regions_ply(CUTTERS)]
    for pattern, seed in (("random", 0), ("regular", 0), ("random", 7)):
        a = build_mesh(
            scene(FREEFORM_WITH_HOLE, plies, preset="preview", pattern=pattern, seed=seed)
        )
        b = build_mesh(
            scene(FREEFORM_WITH_HOLE, plies, preset="preview", pattern=pattern, seed=seed)
        )
        for name in ("vertices", "faces", "face_region", "boundary_edges"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert [r.wkb for r in a.regions] == [r.wkb for r in b.regions]
    c = build_mesh(scene(plate(), preset="preview", seed=1))
    d = build_mesh(scene(plate(), preset="preview", seed=2))
    assert c.vertices.shape != d.vertices.shape or not np.array_equal(c.vertices, d.vertices)
    check_mesh(c, polygon_of(scene(plate())))


# -- conformity to region boundaries ----------------------------------------------------------


@pytest.mark.parametrize("pattern", ["random", "regular"])
def test_cutters_and_pixel_borders_are_mesh_edges(pattern):
    pix = [[0, 0, 45, 90], [0, 30, 45, 90], [10, 10, 10, 90]]
    plies = [pixels_ply(pix), regions_ply(CUTTERS, [{"point": [-2.2, 0], "angle": 45}])]
    s = scene(FREEFORM_WITH_HOLE, plies, preset="default", pattern=pattern)
    m = build_mesh(s)
    panel = polygon_of(s)
    check_mesh(m, panel)
    from solver.geometry.arrangement import cutter_lines

    check_lines_covered(m, cutter_lines(s.plies[1].fibers, panel), panel)
    check_lines_covered(m, pixel_border_lines(s.plies[0].fibers, panel), panel)
    # equal neighbouring pixels are one region: no border between them
    borders = pixel_border_lines(s.plies[0].fibers, panel)
    minx, miny, maxx, maxy = panel.bounds
    full = 3 * (maxy - miny) + 2 * (maxx - minx)
    assert sum(b.length for b in borders) < 0.8 * full
    assert not any(b.distance(shapely.Point(-2.0, miny + 0.5)) < 0.1 for b in borders)
    n_est = estimate_vertices(s)
    assert n_est / 2 <= m.n_vertices <= 2 * n_est


def test_fine_pixels_force_a_fine_mesh_and_the_estimate_knows():
    angles = [[(i + j) % 2 * 90 for j in range(40)] for i in range(30)]  # checkerboard
    s = scene(plate(), [pixels_ply(angles)], preset="preview")
    m = build_mesh(s)
    check_mesh(m, polygon_of(s))
    assert len(m.regions) == 30 * 40
    n_est = estimate_vertices(s)
    assert n_est / 2 <= m.n_vertices <= 2 * n_est


# -- ply fields --------------------------------------------------------------------------------


def test_pixel_angles_per_quadrant():
    s = scene(plate(), [pixels_ply([[10, 20], [30, 40]]), dict(UNIFORM, shrinkage=0.02)])
    m = build_mesh(s)
    f = ply_fields(s, m)
    assert f.angle.shape == (2, m.n_faces)
    c = m.centroids()
    left, bottom = c[:, 0] < 0, c[:, 1] < 0
    assert (f.angle[0][left & bottom] == 10).all()  # row 0 is at min y, column 0 at min x
    assert (f.angle[0][~left & bottom] == 20).all()
    assert (f.angle[0][left & ~bottom] == 30).all()
    assert (f.angle[0][~left & ~bottom] == 40).all()
    assert (f.angle[1] == 0).all()
    assert (f.shrink_transverse[1] == 0.02).all() and (f.shrink_fiber[1] == 0).all()
    assert (f.shrink_transverse[0] == 0).all()
    assert not f.isotropic.any()
    assert (f.E1 == PRESETS["carbon_epoxy"].E1).all()
    assert len(m.regions) == 4


def test_pixels_tile_the_bounding_box_of_a_freeform_panel():
    s = scene(FREEFORM_WITH_HOLE, [pixels_ply([[1, 2, 3]])])
    m = build_mesh(s)
    f = ply_fields(s, m)
    minx, _, maxx, _ = polygon_of(s).bounds
    c = m.centroids()
    col = np.floor((c[:, 0] - minx) / ((maxx - minx) / 3)).astype(int)
    np.testing.assert_array_equal(f.angle[0], np.array([1, 2, 3])[col])


def test_region_labels_override_thickness_and_material():
    labels = [
        {"point": [-2.2, 0], "angle": 45, "thickness": 0.5, "material": "glass_epoxy"},
        {
            "point": [5, -1],
            "angle": -30,
            "material": {"E1": 1000, "E2": 100, "G12": 50, "nu12": 0.3, "density": 900},
        },
    ]
    ply = regions_ply(
        CUTTERS,
        labels,
        default=15.0,
        thickness=0.25,
        shrinkage={"transverse": 0.04, "fiber": 0.001},
    )
    s = scene(FREEFORM_WITH_HOLE, [UNIFORM, ply])
    m = build_mesh(s)
    f = ply_fields(s, m)
    c = m.centroids()
    inloop = shapely.contains_xy(shapely.box(-3, -1.5, -1.5, 1.5), c[:, 0], c[:, 1])
    assert inloop.any()
    assert (f.angle[1][inloop] == 45).all()
    assert (f.thickness[1][inloop] == 0.5).all()
    assert (f.E1[1][inloop] == PRESETS["glass_epoxy"].E1).all()
    assert (f.density[1][inloop] == PRESETS["glass_epoxy"].density).all()
    second = f.angle[1] == -30
    assert (
        second.any() and (f.E1[1][second] == 1000).all() and (f.thickness[1][second] == 0.25).all()
    )
    rest = ~inloop & ~second
    assert (f.angle[1][rest] == 15).all()
    assert (f.thickness[1][rest] == 0.25).all()
    assert (f.E1[1][rest] == PRESETS["carbon_epoxy"].E1).all()
    assert (f.shrink_transverse[1] == 0.04).all() and (f.shrink_fiber[1] == 0.001).all()
    # the other ply is untouched
    assert (f.thickness[0] == 0.2).all() and (f.angle[0] == 0).all()
    # the labelled region is exactly the closed loop
    area = m.face_areas()
    assert area[inloop].sum() == pytest.approx(1.5 * 3.0, rel=1e-9)


def test_isotropic_ply_fields_and_stiffness():
    iso = {
        "thickness": 0.1,
        "material": "isotropic_resin",
        "fibers": {"kind": "isotropic"},
        "shrinkage": 0.03,
    }
    s = scene(plate(), [iso, dict(UNIFORM, fibers={"kind": "uniform", "angle": 90})])
    m = build_mesh(s, max_vertices=10_000)
    f = ply_fields(s, m)
    assert np.isnan(f.angle[0]).all() and f.isotropic[0].all() and not f.isotropic[1].any()
    assert (f.shrink_transverse[0] == 0.03).all() and (f.shrink_fiber[0] == 0.03).all()
    Q = f.Q()
    np.testing.assert_allclose(Q[1, 0], PRESETS["carbon_epoxy"].Q())
    Qb = f.Qbar()
    mat = PRESETS["carbon_epoxy"].Q()
    np.testing.assert_allclose(
        Qb[1, 0][[0, 1, 2]][:, [0, 1, 2]], mat[[1, 0, 2]][:, [1, 0, 2]], atol=1e-9 * mat.max()
    )
    np.testing.assert_allclose(Qb[0, 0], PRESETS["isotropic_resin"].Q(), rtol=1e-12)


def test_qbar_matches_the_textbook_formulas():
    ply = dict(UNIFORM, fibers={"kind": "uniform", "angle": 30})
    s = scene(plate(), [ply], preset="preview")
    f = ply_fields(s, build_mesh(s))
    Q = PRESETS["carbon_epoxy"].Q()
    Q11, Q12, Q22, Q66 = Q[0, 0], Q[0, 1], Q[1, 1], Q[2, 2]
    c, s_ = math.cos(math.radians(30)), math.sin(math.radians(30))
    expected = np.array(
        [
            [
                Q11 * c**4 + 2 * (Q12 + 2 * Q66) * s_**2 * c**2 + Q22 * s_**4,
                (Q11 + Q22 - 4 * Q66) * s_**2 * c**2 + Q12 * (s_**4 + c**4),
                (Q11 - Q12 - 2 * Q66) * s_ * c**3 + (Q12 - Q22 + 2 * Q66) * s_**3 * c,
            ],
            [
                0,
                Q11 * s_**4 + 2 * (Q12 + 2 * Q66) * s_**2 * c**2 + Q22 * c**4,
                (Q11 - Q12 - 2 * Q66) * s_**3 * c + (Q12 - Q22 + 2 * Q66) * s_ * c**3,
            ],
            [0, 0, (Q11 + Q22 - 2 * Q12 - 2 * Q66) * s_**2 * c**2 + Q66 * (s_**4 + c**4)],
        ]
    )
    expected = np.triu(expected) + np.triu(expected, 1).T
    np.testing.assert_allclose(f.Qbar()[0, 0], expected, rtol=1e-12)


# -- random inputs -----------------------------------------------------------------------------

ANGLES = st.sampled_from([0.0, 30.0, 45.0, 90.0, -60.0])


@st.composite
def pixel_matrices(draw):
    rows = draw(st.integers(1, 6))
    cols = draw(st.integers(1, 6))
    return [[draw(ANGLES) for _ in range(cols)] for _ in range(rows)]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    angles=pixel_matrices(),
    length=st.floats(1.0, 30.0),
    width=st.floats(1.0, 30.0),
    pattern=st.sampled_from(["random", "regular"]),
)
def test_random_pixel_matrices(angles, length, width, pattern):
    s = scene(
        plate(length, width), [pixels_ply(angles), UNIFORM], preset="preview", pattern=pattern
    )
    m = build_mesh(s)
    check_mesh(m, polygon_of(s))
    f = ply_fields(s, m)
    a = np.asarray(angles)
    R, C = a.shape
    c = m.centroids()
    col = np.clip(((c[:, 0] + length / 2) / (length / C)).astype(int), 0, C - 1)
    row = np.clip(((c[:, 1] + width / 2) / (width / R)).astype(int), 0, R - 1)
    np.testing.assert_array_equal(f.angle[0], a[row, col])
    # every triangle's corners lie in pixels of its own angle (the mesh follows the borders)
    for k in range(3):
        w = c + 0.999 * (m.vertices[m.faces[:, k]] - c)
        colk = np.clip(((w[:, 0] + length / 2) / (length / C)).astype(int), 0, C - 1)
        rowk = np.clip(((w[:, 1] + width / 2) / (width / R)).astype(int), 0, R - 1)
        np.testing.assert_array_equal(a[rowk, colk], f.angle[0])


@st.composite
def convex_polygons(draw):
    n = draw(st.integers(3, 12))
    coord = st.floats(-10, 10, allow_subnormal=False).map(lambda v: round(v, 9))
    pts = [(draw(coord), draw(coord)) for _ in range(n)]
    hull = shapely.MultiPoint(pts).convex_hull
    if hull.geom_type != "Polygon" or hull.area < 1.0 or meshing.narrowest_width(hull) < 0.2:
        from hypothesis import assume

        assume(False)
    coords = np.asarray(hull.exterior.coords)[:-1]
    if draw(st.booleans()):
        coords = coords[::-1]
    return coords.tolist()


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(
    boundary=convex_polygons(),
    pattern=st.sampled_from(["random", "regular"]),
    preset=st.sampled_from(["preview", "default"]),
)
def test_random_convex_outlines(boundary, pattern, preset):
    s = scene({"kind": "freeform", "boundary": boundary}, preset=preset, pattern=pattern)
    m = build_mesh(s)
    check_mesh(m, polygon_of(s))
    n_est = estimate_vertices(s)
    assert n_est / 2.5 <= m.n_vertices <= 2.5 * n_est


def test_densely_drawn_curves_are_thinned_to_the_mesh_size():
    outline = circle(5.0, 2000)
    s = scene({"kind": "freeform", "boundary": outline}, preset="preview")
    m = build_mesh(s)
    check_mesh(m, polygon_of(s))
    n_est = estimate_vertices(s)
    assert m.n_vertices <= 2.5 * n_est  # not the 2000 outline points
    # the boundary vertices are original outline points, exactly
    b = m.vertices[np.unique(m.boundary_edges)]
    original = {tuple(p) for p in np.asarray(outline)}
    assert all(tuple(p) in original for p in b)
    # a straight, exact outline is not touched: the plate's corners and edges stay exact
    m = build_mesh(scene(plate(), preset="preview"))
    corners = {(-5.0, -5.0), (5.0, -5.0), (5.0, 5.0), (-5.0, 5.0)}
    assert corners <= {tuple(p) for p in m.vertices}
    assert sum(r.area for r in m.regions) == 100.0


def test_mesh_limit_also_holds_after_meshing(monkeypatch):
    # a cutter 1e-3 from the outline is legal but needs a fine mesh in the sliver (about
    # 24,000 vertices): the estimate counts it (it used to say 300) ...
    ply = regions_ply([[[-6, -5 + 1e-3], [6, -5 + 1e-3]]])
    s = scene(plate(), [ply], preset="preview")
    assert estimate_vertices(s) > 20_000
    from solver.geometry import meshing
    from solver.scene.errors import SceneError

    with pytest.raises(SceneError) as info:
        build_mesh(s, max_vertices=2000)
    assert info.value.path == ("mesh",)
    # ... and were it wrong, Triangle's Steiner cap would still stop the mesh at the limit
    monkeypatch.setattr(meshing, "_estimate_vertices", lambda *a, **k: 10)
    with pytest.raises(SceneError) as info:
        build_mesh(s, max_vertices=2000)
    assert info.value.path == ("mesh",) and "2,000" in info.value.message


@pytest.mark.parametrize(
    "boundary",
    [
        # found by fuzzing: subnormal coordinates, and sides 1e-21 long, crashed Triangle
        [
            [-3.3327273082060973, 5e-324],
            [5e-324, 3.9573343627666997],
            [3.9573343627666997, 1.6569717979563487e-270],
        ],
        [
            [2.225073858507203e-309, -1.3151019960822836],
            [-7.996428560212644, 2.744600351424113],
            [-2.0833711090357864e-77, 5.5017636934610294],
            [9.47986665315549, 3.146787975302718e-260],
            [1.8129351829816536e-191, -1.3151019960822836],
        ],
        [
            [1.6684253903023464e-57, -9.564481422239973],
            [-1.8572426877852416e-21, -1.8572426877852416e-21],
            [-3.4291150099787373, -1.8572426877852416e-21],
            [-1.8572426877852416e-21, -9.564481422239973],
        ],
        # a closing point off by rounding noise
        [[0, 0], [4, 0], [4, 3], [0, 3], [1e-13, -1e-13]],
    ],
)
@pytest.mark.parametrize("pattern", ["random", "regular"])
def test_degenerate_drawings_do_not_crash_the_mesher(boundary, pattern):
    s = scene({"kind": "freeform", "boundary": boundary}, preset="preview", pattern=pattern)
    m = build_mesh(s)
    with np.errstate(all="ignore"):
        check_mesh(m, polygon_of(s))
    assert m.n_vertices <= 2 * estimate_vertices(s)


EXTREME_SIZES = [1e-6, 1e-3, 1.0, 1e200, 1e307, 5e307, 1e308, 1.7e308]


@pytest.mark.parametrize("kind", ["plate", "ribbon"])
@pytest.mark.parametrize("length", EXTREME_SIZES)
@pytest.mark.parametrize("width", [1e-3, 1.0, 1.7e308])
def test_vertex_estimate_is_total_on_extreme_sizes(kind, length, width):
    """Every parsed scene gets a count (GEOS fails on rectangles near 1e308: the estimate
    must still answer, with a number over any limit)."""
    sc = {"surface": {"kind": kind, "length": length, "width": width},
          "plies": [dict(UNIFORM, thickness=1e-7)], "mesh": {"preset": "preview"}}
    try:
        parsed = parse_scene(sc)
    except SceneError:
        return
    n = meshing.estimate_vertices(parsed)
    assert isinstance(n, int) and 3 <= n <= meshing.UNCOUNTABLE
    if max(length, width) / min(length, width) > 1e12:
        assert n > 1_000_000


@pytest.mark.parametrize("scale", [1e300, 1e307, 1.7e308])
def test_vertex_estimate_is_total_on_huge_freeform_outlines(scale):
    ring = [[0.0, 0.0], [scale, 0.0], [scale, 0.5 * scale], [0.1 * scale, scale]]
    sc = {"surface": {"kind": "freeform", "boundary": ring},
          "plies": [dict(UNIFORM, thickness=1.0)], "mesh": {"size": 1.0}}
    try:
        parsed = parse_scene(sc)
    except SceneError:
        return
    assert meshing.estimate_vertices(parsed) == meshing.UNCOUNTABLE


def test_support_point_a_hair_off_a_support_segment_is_meshed():
    """A support point 2.5e-26 off a support segment (found by the vertex-estimate
    property test): Triangle crashed on it (segmentation fault) until such points are
    snapped like points a hair apart. Both the estimate and the mesh now complete."""
    sc = parse_scene({
        "surface": {"kind": "plate", "length": 1.0, "width": 0.7625},
        "plies": [UNIFORM],
        "effects": {"supports": [
            {"points": [[-0.4366, -0.3626], [-2.4950859283273002e-26, -0.00006103515625]],
             "fix": "pin"},
            {"segment": [[-1.4632851068839042e-71, -0.09161122836149438],
                         [1.175494351e-38, -2.073010797242165e-243]], "fix": "pin"},
        ]},
        "mesh": {"preset": "preview"},
    })
    est = estimate_vertices(sc, limit=10**6)
    points, segments = _supports(sc)
    mesh = build_mesh(sc, extra_points=points, extra_segments=segments)
    assert 0 < len(mesh.vertices) <= est
    assert np.all(np.isfinite(mesh.vertices)) and len(mesh.faces) > 0


def test_support_points_a_hair_apart_on_a_lattice_are_merged():
    """Two support points 5e-23 apart (the shrunk counterexample of the same property
    test, after the vertex-off-a-segment check had replaced the point-pair one): merged,
    so the lattice mesh has no degenerate triangle."""
    sc = parse_scene({
        "surface": {"kind": "plate", "length": 1.0, "width": 1.0},
        "plies": [UNIFORM],
        "effects": {"supports": [{"points": [[0.0, 0.0], [0.0, 5.105647534846948e-23]],
                                  "fix": "pin"}]},
        "mesh": {"preset": "preview", "pattern": "regular"},
    })
    points, segments = _supports(sc)
    mesh = build_mesh(sc, extra_points=points, extra_segments=segments)
    assert len(mesh.vertices) == estimate_vertices(sc, limit=10**6)  # lattices: exact
