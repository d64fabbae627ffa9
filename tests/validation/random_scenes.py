"""Random scenes for the vertex-estimate tests: plates, ribbons, freeform outlines with holes,
many tiny holes, pixels, cutters, supports, mesh sizes from fine to far beyond the panel.

Each family is a function of a :class:`Draw`, which hands out numbers: from a numpy
generator (:class:`RngDraw`, for calibration scripts) or from hypothesis
(:class:`HypothesisDraw`, for the tests, so that failures shrink). ``target`` is the
largest vertex count a family aims at (the area term alone), to keep real meshes quick.
"""

from __future__ import annotations

import math

import numpy as np

PLY0 = {"thickness": 0.02, "material": "carbon_epoxy", "fibers": {"kind": "uniform", "angle": 0}}


class RngDraw:
    def __init__(self, rng: np.random.Generator):
        self.rng = rng

    def u(self, lo, hi):
        return float(self.rng.uniform(lo, hi))

    def i(self, lo, hi):
        return int(self.rng.integers(lo, hi + 1))

    def choice(self, seq):
        return seq[int(self.rng.integers(len(seq)))]


class HypothesisDraw:
    def __init__(self, data):
        self.data = data

    def u(self, lo, hi):
        from hypothesis import strategies as st

        return self.data.draw(st.floats(lo, hi, allow_nan=False, allow_infinity=False))

    def i(self, lo, hi):
        from hypothesis import strategies as st

        return self.data.draw(st.integers(lo, hi))

    def choice(self, seq):
        from hypothesis import strategies as st

        return self.data.draw(st.sampled_from(list(seq)))


def _lu(d, lo, hi):
    """Log-uniform in [lo, hi]."""
    return math.exp(d.u(math.log(lo), math.log(hi)))


def _mesh(d, area, target):
    """A mesh spec: a preset, or a size from fine (about ``target`` vertices) to huge."""
    kind = d.choice(["preset", "size", "size", "huge"])
    spec: dict = {}
    if kind == "preset":
        spec["preset"] = d.choice(["preview", "default", "accurate"])
    elif kind == "size":
        n = _lu(d, 4.0, target)  # vertices of the area term
        spec["size"] = math.sqrt(2.0 * area / (math.sqrt(3.0) * n))
    else:
        spec["size"] = math.sqrt(area) * _lu(d, 1.0, 1e9)
    pattern = d.choice(["random", "random", "regular"])
    if pattern == "regular":
        spec["pattern"] = "regular"
    elif d.i(0, 2) == 0:
        spec["seed"] = d.i(1, 1000)
    return spec


def _ply(kind_fibers):
    return {"thickness": 0.02, "material": "carbon_epoxy", "fibers": kind_fibers,
            "shrinkage": 0.01}


def _scene(surface, area, d, target, fibers=None, effects=None):
    s = {"surface": surface, "plies": [PLY0, _ply(fibers or {"kind": "uniform", "angle": 90})],
         "mesh": _mesh(d, area, target)}
    if effects:
        s["effects"] = effects
    return s


def rect(d, target=20_000):
    L = _lu(d, 0.5, 50.0)
    W = L / _lu(d, 1.0, 30.0)
    kind = d.choice(["plate", "ribbon"])
    return _scene({"kind": kind, "length": L, "width": W}, L * W, d, target)


def _star(d, n, r, cx=0.0, cy=0.0, noise=0.3):
    th = np.sort(np.array([d.u(0, 2 * math.pi) for _ in range(n)]))
    th = np.unique(np.round(th, 9))
    if len(th) < 3:
        th = np.array([0.0, 2.1, 4.2])
    rr = r * (1.0 - noise * np.array([d.u(0, 1) for _ in range(len(th))]))
    return [[float(cx + a * math.cos(t)), float(cy + a * math.sin(t))] for a, t in zip(rr, th, strict=True)]


def _circle(n, r, cx, cy, phase=0.0):
    return [[cx + r * math.cos(phase + 2 * math.pi * k / n), cy + r * math.sin(phase + 2 * math.pi * k / n)]
            for k in range(n)]


def freeform(d, target=20_000):
    """A star-shaped outline of 3-300 points with up to 20 small polygonal holes."""
    import shapely
    from shapely.geometry import Polygon

    R = _lu(d, 1.0, 20.0)
    n = d.i(3, 300)
    smooth = d.i(0, 1)
    boundary = (_circle(n, R, 0, 0) if smooth and n >= 8 else _star(d, n, R))
    outline = Polygon(boundary)
    if not outline.is_valid:
        boundary = _circle(max(n, 3), R, 0, 0)
        outline = Polygon(boundary)
    holes: list = []
    placed: list = []
    for _ in range(d.i(0, 20)):
        r = R * _lu(d, 1e-3, 0.15)
        cx, cy = d.u(-0.7 * R, 0.7 * R), d.u(-0.7 * R, 0.7 * R)
        ring = _circle(d.i(3, 40), r, cx, cy, d.u(0, 1))
        poly = Polygon(ring)
        if not outline.contains_properly(poly.buffer(1e-3 * R)):
            continue
        if any(poly.buffer(1e-3 * R).intersects(q) for q in placed):
            continue
        placed.append(poly)
        holes.append(ring)
    surface = {"kind": "freeform", "boundary": boundary, "holes": holes}
    area = float(shapely.Polygon(boundary, holes).area)
    return _scene(surface, area, d, target)


def tiny_holes(d, target=20_000):
    """A 10 x 10 plate with a g x g grid of small square or triangular holes."""
    g = d.i(1, 40)
    s = 10.0 / g
    a = s * _lu(d, 1e-3, 0.4) / 2
    tri = d.i(0, 1)
    holes = []
    for i in range(g):
        for j in range(g):
            cx, cy = -5 + (i + 0.5) * s, -5 + (j + 0.5) * s
            if tri:
                holes.append([[cx - a, cy - a], [cx + a, cy - a], [cx, cy + a]])
            else:
                holes.append([[cx - a, cy - a], [cx + a, cy - a], [cx + a, cy + a], [cx - a, cy + a]])
    surface = {"kind": "freeform", "boundary": [[-5, -5], [5, -5], [5, 5], [-5, 5]], "holes": holes}
    return _scene(surface, 100.0 - len(holes) * (2 * a) ** 2, d, target)


def pixels(d, target=20_000):
    """A rectangle with a pixel ply: random, blocky or striped angles."""
    L = _lu(d, 1.0, 30.0)
    W = L / _lu(d, 1.0, 8.0)
    R, C = d.i(1, 60), d.i(1, 60)
    values = [0.0, 90.0, 45.0, -30.0][: d.i(1, 4)]
    style = d.choice(["random", "blocks", "stripes"])
    bs = d.i(1, 8)
    seed = d.i(0, 10**6)
    rng = np.random.default_rng(seed)
    if style == "random":
        a = rng.choice(values, size=(R, C))
    elif style == "blocks":
        a = rng.choice(values, size=(R // bs + 1, C // bs + 1)).repeat(bs, 0).repeat(bs, 1)[:R, :C]
    else:
        a = np.array([values[(c // bs) % len(values)] for c in range(C)])[None].repeat(R, 0)
    fibers = {"kind": "pixels", "angles": a.tolist()}
    return _scene({"kind": "plate", "length": L, "width": W}, L * W, d, target, fibers)


def cutters(d, target=20_000):
    """A plate cut by straight or wiggly open cutters and closed loops."""
    L = _lu(d, 1.0, 30.0)
    W = L / _lu(d, 1.0, 5.0)
    cuts = []
    for _ in range(d.i(1, 8)):
        kind = d.choice(["line", "wiggle", "loop"])
        if kind == "loop":
            r = min(L, W) * _lu(d, 0.01, 0.3)
            cx, cy = d.u(-L / 2 + r * 1.1, L / 2 - r * 1.1), d.u(-W / 2 + r * 1.1, W / 2 - r * 1.1)
            ring = _circle(d.i(3, 40), r, cx, cy, d.u(0, 1))
            cuts.append([*ring, ring[0]])
            continue
        # from the left edge to the right (or bottom to top), a little past both
        y0, y1 = d.u(-0.45 * W, 0.45 * W), d.u(-0.45 * W, 0.45 * W)
        k = 2 if kind == "line" else d.i(3, 20)
        xs = np.linspace(-0.51 * L, 0.51 * L, k)
        ys = np.linspace(y0, y1, k)
        if kind == "wiggle":
            ys = ys + np.array([d.u(-0.04, 0.04) * W for _ in range(k)])
            ys = np.clip(ys, -0.49 * W, 0.49 * W)
        pts = [[float(x), float(y)] for x, y in zip(xs, ys, strict=True)]
        if d.i(0, 1):
            pts = [[p[1] * L / W, p[0] * W / L] for p in pts]  # bottom to top instead
        cuts.append(pts)
    fibers = {"kind": "regions", "cutters": cuts, "regions": [], "default_angle": 30.0}
    return _scene({"kind": "plate", "length": L, "width": W}, L * W, d, target, fibers)


def supported(d, target=20_000):
    """A plate held at a few points or along a segment."""
    L = _lu(d, 1.0, 30.0)
    W = L / _lu(d, 1.0, 5.0)
    sup = []
    for _ in range(d.i(1, 3)):
        if d.i(0, 1):
            pts = [[d.u(-L / 2, L / 2), d.u(-W / 2, W / 2)] for _ in range(d.i(1, 20))]
            sup.append({"points": pts})
        else:
            sup.append({"segment": [[d.u(-L / 2, L / 2), d.u(-W / 2, W / 2)],
                                    [d.u(-L / 2, L / 2), d.u(-W / 2, W / 2)]]})
    return _scene({"kind": "plate", "length": L, "width": W}, L * W, d, target,
                  effects={"supports": sup})


FAMILIES = {"rect": rect, "freeform": freeform, "tiny_holes": tiny_holes, "pixels": pixels,
            "cutters": cutters, "supported": supported}


def real_vertices(scene) -> int:
    """Vertex count of the mesh :func:`solver.simulate` builds for ``scene``."""
    from solver import effects
    from solver.geometry.meshing import build_mesh
    from solver.mesh_size import expected_curvature
    from solver.scene.checks import parse_scene
    from solver.simulate import _mesh_constraints

    sc = parse_scene(scene)
    points, segments = _mesh_constraints(effects.active(sc.effects))
    return build_mesh(sc, max_vertices=10**7, extra_points=points, extra_segments=segments,
                      curvature=expected_curvature(sc)).n_vertices
