"""Scene factories and theory reference formulas shared by the tests, benchmarks and docs.

The factories are pure functions returning wire-format scene dicts (docs/wire-format.md):
lengths in the scene's ``units`` (cm unless stated), moduli in MPa, densities in kg/m^3,
fiber angles in degrees, shrinkage as a fraction (0.01 = 1 %, positive shrinks). A
``mesh`` argument is a preset name ("preview", "default", "accurate") or a wire-format mesh
dict. Curvatures are in 1/length of the scene's units, positive toward the top ply.

The reference formulas are written from the literature, independently of the solver's own
code (this module imports nothing from :mod:`solver`). Their plies are dicts with
``E1, E2, G12, nu12`` (MPa), ``theta`` (degrees), ``h`` (length) and the eigenstrains
``e1`` along and ``e2`` across the fiber (negative shrinks); :func:`reference_plies` makes
them from a scene's plies with the model's Green eigenstrain.

Sections: materials and plies; the bilayer ribbon and the paper's four setups; cross-ply
squares, +-45 strips and the small CLT plate; the hard cases; reference formulas.
"""

from __future__ import annotations

import math

import numpy as np

# -- materials and plies -----------------------------------------------------------------------


def isotropic(E, *, nu=0.3, density=1200.0):
    """Custom isotropic-stiffness material, G12 = E / (2 (1 + nu)).

    Parameters
    ----------
    E : float
        Young's modulus, MPa.
    nu : float
        Poisson ratio.
    density : float
        kg/m^3.

    Returns
    -------
    dict
        Wire-format custom material (E1 = E2 = E).
    """
    return {"E1": E, "E2": E, "G12": E / (2.0 * (1.0 + nu)), "nu12": nu, "density": density}


#: isotropic-stiffness resin of the validation scenes: E = 3500 MPa, nu = 0.3
RESIN = isotropic(3500.0)
#: the solver's "carbon_epoxy" preset (MPa, kg/m^3), repeated here for the theory side
CARBON_EPOXY = {"E1": 142000.0, "E2": 10300.0, "G12": 7200.0, "nu12": 0.27, "density": 1580.0}
#: a generic carbon/epoxy ply (MPa, kg/m^3) for the small-deflection CLT checks
CARBON_GENERIC = {"E1": 140000.0, "E2": 10000.0, "G12": 5000.0, "nu12": 0.3, "density": 1600.0}
#: the paper's shrinkage: 1 %
EPS = 0.01

#: preset names :func:`reference_plies` can resolve
REFERENCE_PRESETS = {"carbon_epoxy": CARBON_EPOXY}


def ply(*, thickness, material, angle=0.0, shrinkage=0.0, fibers=None):
    """One wire-format ply.

    Parameters
    ----------
    thickness : float
        Ply thickness, scene units.
    material : str or dict
        Preset name or custom material (MPa, kg/m^3).
    angle : float
        Uniform fiber angle, degrees from x (ignored when ``fibers`` is given).
    shrinkage : float or dict
        Fraction (0.01 = 1 %): a number shrinks across the fibers, or
        ``{"transverse": ..., "fiber": ...}``.
    fibers : dict, optional
        Wire-format fiber field (pixels, regions, ...) instead of the uniform ``angle``.

    Returns
    -------
    dict
    """
    return {"thickness": thickness,
            "material": dict(material) if isinstance(material, dict) else material,
            "fibers": fibers or {"kind": "uniform", "angle": angle}, "shrinkage": shrinkage}


def _mesh(mesh):
    return {"preset": mesh} if isinstance(mesh, str) else dict(mesh)


def _rectangle(kind, length, width, plies, mesh, units="cm"):
    return {"units": units, "surface": {"kind": kind, "length": length, "width": width},
            "plies": plies, "mesh": _mesh(mesh)}


# -- the bilayer ribbon and the paper's four setups --------------------------------------------


def bilayer_ribbon(*, thickness, shrinkage, bottom=RESIN, top=RESIN, h_bottom=None,
                   length=10.0, width=4.0, fibers=None, mesh="default", units="cm"):
    """Timoshenko's bilayer: a passive bottom ply at 0 deg, the top ply at 90 deg shrinking
    across its fibers, i.e. along the ribbon (x).

    Parameters
    ----------
    thickness : float
        Laminate thickness t, scene units.
    shrinkage : float
        Shrinkage of the top ply (0.01 = 1 %).
    bottom, top : str or dict
        Ply materials (preset name or custom, MPa); default the isotropic :data:`RESIN`.
    h_bottom : float, optional
        Bottom ply thickness, scene units (default t / 2).
    length, width : float
        Ribbon size along x and y, scene units.
    fibers : (dict, dict), optional
        Fiber fields of the bottom and top ply replacing the uniform 0 and 90 deg.
    mesh : str or dict
        Mesh preset or wire-format mesh.
    units : str
        "mm", "cm" or "m".

    Returns
    -------
    dict
        The scene.
    """
    h_bottom = thickness / 2 if h_bottom is None else h_bottom
    fibers = fibers or (None, None)
    plies = [ply(thickness=h_bottom, material=bottom, angle=0.0, fibers=fibers[0]),
             ply(thickness=thickness - h_bottom, material=top, angle=90.0, shrinkage=shrinkage,
                 fibers=fibers[1])]
    return _rectangle("ribbon", length, width, plies, mesh, units)


def setup1(*, thickness=0.2, shrinkage=EPS, fibers=None, mesh="preview"):
    """The paper's setup 1: a 10 x 4 cm carbon_epoxy ribbon, plies 0/90 of t / 2 each, the
    top one shrinking (``examples/setup1_bilayer_ribbon.json`` at the defaults).

    Parameters
    ----------
    thickness : float
        Laminate thickness, cm.
    shrinkage : float
        Shrinkage of the top ply across its fibers.
    fibers : (dict, dict), optional
        Fiber fields of the bottom and top ply replacing the uniform 0 and 90 deg.
    mesh : str or dict
        Mesh preset or wire-format mesh.

    Returns
    -------
    dict
    """
    return bilayer_ribbon(thickness=thickness, shrinkage=shrinkage, bottom="carbon_epoxy",
                          top="carbon_epoxy", fibers=fibers, mesh=mesh)


def pixel_fibers(pattern="uniform"):
    """The setup-2 pixel matrices (4 x 10 pixels of 1 cm) of the bottom and top ply.

    Parameters
    ----------
    pattern : {"uniform", "checkerboard"}
        "uniform": all 0 deg (bottom) and 90 deg (top). "checkerboard": the same fibers
        written as values alternating 0/180 and 90/-90, so that every pixel border is
        forced into the mesh while the physics does not change.

    Returns
    -------
    list of dict
        Two wire-format pixel fiber fields.
    """
    if pattern == "uniform":
        return [{"kind": "pixels", "angles": [[0.0] * 10] * 4},
                {"kind": "pixels", "angles": [[90.0] * 10] * 4}]
    if pattern == "checkerboard":
        return [{"kind": "pixels", "angles": [[0.0 if (i + j) % 2 else 180.0 for j in range(10)]
                                              for i in range(4)]},
                {"kind": "pixels", "angles": [[90.0 if (i + j) % 2 else -90.0 for j in range(10)]
                                              for i in range(4)]}]
    raise ValueError(f"unknown pixel pattern {pattern!r}")


def setup2(*, thickness=0.2, shrinkage=EPS, pattern="uniform", mesh="preview"):
    """The paper's setup 2: setup 1 with its fibers given as pixel matrices
    (``examples/setup2_pixelized_ribbon.json`` at the defaults).

    Parameters
    ----------
    pattern : {"uniform", "checkerboard"}
        Pixel values, see :func:`pixel_fibers`.
    thickness, shrinkage, mesh
        As for :func:`setup1`.

    Returns
    -------
    dict
    """
    return setup1(thickness=thickness, shrinkage=shrinkage, fibers=pixel_fibers(pattern),
                  mesh=mesh)


def setup3(*, thickness=0.2, shrinkage=EPS, width=4.0, length=10.0, mesh="preview"):
    """The paper's setup 3, the frustrated ribbon: carbon_epoxy plies 0/90 of t / 2 each,
    both shrinking across their fibers (``examples/setup3_frustrated_ribbon.json``).

    Parameters
    ----------
    thickness : float
        Laminate thickness, cm.
    shrinkage : float
        Shrinkage of both plies across their fibers.
    width, length : float
        Ribbon size, cm.
    mesh : str or dict
        Mesh preset or wire-format mesh.

    Returns
    -------
    dict
    """
    plies = [ply(thickness=thickness / 2, material="carbon_epoxy", angle=a, shrinkage=shrinkage)
             for a in (0.0, 90.0)]
    return _rectangle("ribbon", length, width, plies, mesh)


def setup4(*, angle=45.0, thickness=0.4, shrinkage=EPS, side=10.0, material="carbon_epoxy",
           mesh="preview"):
    """The paper's setup 4: a square plate, plies at 0 deg and ``angle`` of t / 2 each, both
    shrinking across their fibers (``examples/setup4_square_angle.json`` at the defaults).

    Parameters
    ----------
    angle : float
        Top ply fiber angle, degrees.
    thickness : float
        Laminate thickness, cm.
    shrinkage : float
        Shrinkage of both plies across their fibers.
    side : float
        Plate side, cm.
    material : str or dict
        Ply material (preset name or custom, MPa).
    mesh : str or dict
        Mesh preset or wire-format mesh.

    Returns
    -------
    dict
    """
    plies = [ply(thickness=thickness / 2, material=material, angle=a, shrinkage=shrinkage)
             for a in (0.0, angle)]
    return _rectangle("plate", side, side, plies, mesh)


# -- cross-ply squares, +-45 strips, the small CLT plate ---------------------------------------


def _active_pair(angles, thickness, shrinkage, material):
    """Two plies of t / 2 at ``angles``, both shrinking across their fibers."""
    return [ply(thickness=thickness / 2, material=material, angle=a,
                shrinkage={"transverse": shrinkage, "fiber": 0.0}) for a in angles]


def _natural_length(plies):
    """sqrt(t / k) of a laminate, k its natural curvature: panels much wider than this
    cannot take the natural shape without stretching."""
    return math.sqrt(sum(p["thickness"] for p in plies) / clt_natural_curvature(plies))


def crossply_square(*, x=None, side=None, thickness=0.2, shrinkage=EPS, material=RESIN,
                    divisions=24, mesh=None):
    """[0/90] square, both plies shrinking across their fibers: a saddle below a critical
    side, a near-cylinder above (Hyer, M. W. (1981), "Some observations on the cured shape
    of thin unsymmetric laminates", J. Compos. Mater. 15, 175-194).

    Parameters
    ----------
    x : float, optional
        Side in units of sqrt(t / k), k the CLT natural curvature
        (:func:`clt_natural_curvature`); needs a material :func:`reference_plies` knows.
    side : float, optional
        Side, cm (instead of ``x``).
    thickness : float
        Laminate thickness t, cm.
    shrinkage : float
        Shrinkage of both plies.
    material : str or dict
        Ply material.
    divisions : int
        Without ``mesh``: mesh size side / divisions.
    mesh : str or dict, optional
        Mesh preset or wire-format mesh.

    Returns
    -------
    dict
    """
    plies = _active_pair((0.0, 90.0), thickness, shrinkage, material)
    side = x * _natural_length(plies) if side is None else side
    return _rectangle("plate", side, side, plies,
                      {"size": side / divisions} if mesh is None else mesh)


def strip(*, x, thickness=0.2, shrinkage=EPS, aspect=4.0, material=RESIN, divisions=8,
          mesh=None):
    """+-45 strip: plies at -45/+45 deg, both shrinking across their fibers, a natural
    saddle +-k along the diagonals; narrow strips twist, wide ones coil (Armon, S., Efrati,
    E., Kupferman, R. & Sharon, E. (2011), "Geometry and mechanics in the opening of chiral
    seed pods", Science 333, 1726-1730).

    Parameters
    ----------
    x : float
        Width w in units of sqrt(t / k), as ``x`` of :func:`crossply_square`.
    aspect : float
        Length / width.
    thickness, shrinkage, material, divisions, mesh
        As for :func:`crossply_square`; without ``mesh`` the size is w / divisions.

    Returns
    -------
    dict
    """
    plies = _active_pair((-45.0, 45.0), thickness, shrinkage, material)
    w = x * _natural_length(plies)
    return _rectangle("ribbon", aspect * w, w, plies, {"size": w / divisions} if mesh is None
                      else mesh)


def clt_small_plate(*, angles=(-20.0, 50.0, 10.0), shrinkage=1e-4, ply_thickness=0.1,
                    side=4.0, material=CARBON_GENERIC, mesh="default"):
    """Small-deflection square plate (L^2 k / t << 1), whose shape is CLT's free curvature.

    Ply i shrinks ``shrinkage * (1 + 0.5 i)`` across its fibers.

    Parameters
    ----------
    angles : sequence of float
        Fiber angle of each ply, bottom first, degrees.
    shrinkage : float
        Shrinkage of the bottom ply.
    ply_thickness : float
        Thickness of every ply, cm.
    side : float
        Plate side, cm.
    material : str or dict
        Ply material.
    mesh : str or dict
        Mesh preset or wire-format mesh.

    Returns
    -------
    dict
    """
    plies = [ply(thickness=ply_thickness, material=material, angle=a,
                 shrinkage={"transverse": shrinkage * (1 + 0.5 * i), "fiber": 0.0})
             for i, a in enumerate(angles)]
    return _rectangle("plate", side, side, plies, mesh)


# -- the hard cases: scenes chosen to break solvers (expected outcomes: tests/hard) ------------


def thin_rollup():
    """t = 0.01 cm, 5 % shrinkage: radius ~ 0.13 cm, the 10 cm ribbon rolls ~12 turns."""
    return bilayer_ribbon(thickness=0.01, shrinkage=0.05, width=0.5, mesh={"size": 0.04})


def shrinkage_30pct():
    """Bilayer ribbon (t = 0.4 cm) at 30 % shrinkage."""
    return bilayer_ribbon(thickness=0.4, shrinkage=0.30, width=2.0, mesh={"size": 0.2})


def stiffness_contrast_1e6():
    """Bilayer ribbon whose passive bottom ply is 1e6 times stiffer than the top one."""
    return bilayer_ribbon(thickness=0.2, shrinkage=0.01, width=2.0, bottom=isotropic(3500.0e6),
                          mesh="preview")


def six_plies():
    """8 x 8 cm carbon plate of six plies at scattered angles and thicknesses."""
    angles = [0, 60, -30, 45, 90, -75]
    return _rectangle("plate", 8, 8, [ply(thickness=0.05 + 0.01 * i, material="carbon_epoxy",
                                          angle=a, shrinkage=0.01 * (i % 3))
                                      for i, a in enumerate(angles)], "preview")


def checkerboard_0_90():
    """6 x 6 cm plate, two plies of 1 cm pixels alternating 0 and 90 deg (complementary)."""
    board = [[0.0 if (r + c) % 2 == 0 else 90.0 for c in range(6)] for r in range(6)]
    flipped = [[90.0 - a for a in row] for row in board]
    plies = [ply(thickness=0.1, material="carbon_epoxy", shrinkage=0.02,
                 fibers={"kind": "pixels", "angles": b}) for b in (board, flipped)]
    return _rectangle("plate", 6, 6, plies, "preview")


def needle_notch():
    """Freeform outline with re-entrant corners and a needle-thin notch (0.02 cm wide,
    3 cm deep)."""
    outline = [[0, 0], [6, 0], [6, 4], [3.01, 4], [3.01, 1.0], [2.99, 1.0], [2.99, 4],
               [0, 4], [0, 2.5], [1, 2.5], [1, 1.5], [0, 1.5]]
    return {
        "surface": {"kind": "freeform", "boundary": outline},
        "plies": [ply(thickness=0.1, material="carbon_epoxy", angle=0, shrinkage=0.0),
                  ply(thickness=0.1, material="carbon_epoxy", angle=60, shrinkage=0.02)],
        "mesh": {"preset": "preview"},
    }


def units_ribbon(unit):
    """The same 4 x 2 cm bilayer ribbon (t = 0.2 cm) written in ``unit``.

    Parameters
    ----------
    unit : {"mm", "cm", "m"}

    Returns
    -------
    dict
    """
    scale = {"mm": 10.0, "cm": 1.0, "m": 0.01}[unit]
    return bilayer_ribbon(thickness=0.2 * scale, shrinkage=0.01, length=4.0 * scale,
                          width=2.0 * scale, units=unit, mesh={"size": 0.25 * scale})


def bifurcation_0_90():
    """[0/90] 10 cm square of isotropic_resin, both plies shrinking 1 %: saddle below the
    critical side length, near-cylinder above; the side is at the measured transition
    (docs/validation.md)."""
    return crossply_square(side=10, thickness=0.2, shrinkage=0.01, material="isotropic_resin",
                           mesh="preview")


def all_passive():
    """Bilayer ribbon with no shrinkage: flat at once."""
    return bilayer_ribbon(thickness=0.2, shrinkage=0.0, width=2.0, mesh="preview")


def near_vertex_limit():
    """Finely meshed 4 x 2 cm bilayer ribbon, for the vertex limit."""
    return bilayer_ribbon(thickness=0.2, shrinkage=0.01, length=4, width=2, mesh={"size": 0.06})


#: name -> factory of every hard case
def pitchfork_strip():
    """+-45 strip at its twist/coil pitchfork (w sqrt(k/t) = 4.725, L = 4 w, h = w / 12):
    the exact Hessian's lowest eigenvalue is -6e-9 of its mean diagonal (docs/model.md)."""
    return strip(x=4.725, aspect=4.0, divisions=12)


def pitchfork_crossply():
    """[0/90] isotropic square near its saddle/cylinder transition (x = 5.938, h = L / 40),
    the slowest of docs/validation.md's cross-ply sweep."""
    return crossply_square(x=5.938, divisions=40)


HARD_CASES = {
    "thin_rollup": thin_rollup,
    "shrinkage_30pct": shrinkage_30pct,
    "stiffness_contrast_1e6": stiffness_contrast_1e6,
    "six_plies": six_plies,
    "checkerboard_0_90": checkerboard_0_90,
    "needle_notch": needle_notch,
    "units_mm": lambda: units_ribbon("mm"),
    "units_m": lambda: units_ribbon("m"),
    "bifurcation_0_90": bifurcation_0_90,
    "all_passive": all_passive,
    "near_vertex_limit": near_vertex_limit,
    "pitchfork_strip": pitchfork_strip,
    "pitchfork_crossply": pitchfork_crossply,
}


# -- slender panels: the realistic regime (0.1-0.3 mm plies, 10 cm - 1 m, L/t 300-3000) ------


def _carbon(angle, shrinkage, thickness=0.015, fibers=None):
    return ply(thickness=thickness, material="carbon_epoxy", angle=angle, shrinkage=shrinkage,
               fibers=fibers)


def slender_panel(name, *, mesh="preview"):
    """One of :data:`SLENDER_CASES` (units cm; plies of carbon_epoxy unless said).

    Parameters
    ----------
    name : str
        Key of :data:`SLENDER_CASES`.
    mesh : str or dict
        A preset name or a ``mesh`` object.

    Returns
    -------
    dict
    """
    factory = SLENDER_CASES.get(name) or PIXEL_FAMILY[name]
    return dict(factory(), mesh=_mesh(mesh))


def _freeform_cut():
    """A 30 x 20 cm lens-shaped outline with a hole, cut into three regions."""
    t = np.linspace(0.0, 2.0 * np.pi, 40, endpoint=False)
    outline = np.c_[15.0 * np.cos(t), 10.0 * np.sin(t) * (1.0 - 0.25 * np.cos(t))]
    hole = (np.c_[2.0 * np.cos(t[::-1]), 1.5 * np.sin(t[::-1])] + [6.0, 1.0])
    fibers = {"kind": "regions", "cutters": [[[-5.0, -12.0], [-3.0, 12.0]],
                                             [[-14.0, 3.0], [16.0, -2.0]]],
              "regions": [{"point": [-10.0, 0.0], "angle": 90.0},
                          {"point": [5.0, 5.0], "angle": 30.0},
                          {"point": [5.0, -6.0], "angle": -60.0}], "default_angle": 0.0}
    return {"surface": {"kind": "freeform", "boundary": outline.round(6).tolist(),
                        "holes": [hole.round(6).tolist()]},
            "plies": [_carbon(0.0, 0.0), _carbon(0.0, 0.01, fibers=fibers)]}


def _pixels_mixed():
    """A 25 x 25 cm plate whose top ply is a 5 x 5 pixel matrix of mixed angles."""
    angles = [[(37.0 * (3 * r + 7 * c)) % 180.0 - 90.0 for c in range(5)] for r in range(5)]
    return {"surface": {"kind": "plate", "length": 25, "width": 25},
            "plies": [_carbon(0.0, 0.0, 0.02),
                      _carbon(0.0, 0.01, 0.02, fibers={"kind": "pixels", "angles": angles})]}


def pixel_plate(seed, n):
    """A 25 x 25 cm plate like ``pixels_mixed`` whose top ply is an ``n`` x ``n`` matrix of
    random angles in 15-degree steps (``numpy.random.default_rng(seed)``)."""
    rng = np.random.default_rng(seed)
    angles = (rng.integers(0, 12, size=(n, n)) * 15.0 - 90.0).tolist()
    return {"units": "cm", "surface": {"kind": "plate", "length": 25, "width": 25},
            "plies": [_carbon(0.0, 0.0, 0.02),
                      _carbon(0.0, 0.01, 0.02, fibers={"kind": "pixels", "angles": angles})]}


#: name -> factory of a family of mixed-angle pixel plates (``bench/slender.py --family``),
#: the panels on which Newton's budgets before load steps were measured
PIXEL_FAMILY = {f"pixels_s{seed}_{n}x{n}": (lambda seed=seed, n=n: pixel_plate(seed, n))
                for seed, n in ((1, 5), (2, 5), (3, 4), (4, 6), (5, 5), (6, 3))}


def _rect(kind, length, width, plies):
    return {"units": "cm", "surface": {"kind": kind, "length": length, "width": width},
            "plies": plies}


def libshell_square(*, thickness=0.01, mesh=None):
    """libshell's own case (Chen et al. 2018; issue 13): a 1 x 1 m square, isotropic
    E = 1 Pa, nu = 0.3, two plies of ``thickness``/2 at -45/+45, each shrinking 1 % across
    its fibers. libshell (MidedgeAngleTan, 41 x 41 grid) gives a mean dominant curvature
    of 1.0385 /m at ``thickness`` 0.01."""
    s = {"units": "m", "surface": {"kind": "plate", "length": 1, "width": 1},
         "plies": [ply(thickness=thickness / 2, material=isotropic(1e-6), angle=a,
                       shrinkage=0.01) for a in (-45, 45)]}
    if mesh is not None:
        s["mesh"] = {"preset": mesh} if isinstance(mesh, str) else mesh
    return s


#: name -> factory (without ``mesh``) of the slender panels of bench/slender.py
SLENDER_CASES = {
    "plate20_0_45": lambda: _rect("plate", 20, 20, [_carbon(0, 0.01), _carbon(45, 0.01)]),
    "plate20_0_90_top": lambda: _rect("plate", 20, 20, [_carbon(0, 0.0), _carbon(90, 0.01)]),
    "ribbon30_0_90_top2": lambda: _rect("ribbon", 30, 10, [_carbon(0, 0.0), _carbon(90, 0.02)]),
    "ribbon40_m30_30": lambda: _rect("ribbon", 40, 10, [_carbon(-30, 0.01, 0.02),
                                                        _carbon(30, 0.01, 0.02)]),
    "plate100_4ply": lambda: _rect("plate", 100, 100, [_carbon(a, 0.005, 0.05)
                                                       for a in (0, 0, 45, 45)]),
    "iso_bilayer_thin": lambda: bilayer_ribbon(thickness=0.003, shrinkage=0.001, length=10.0,
                                               width=2.0, h_bottom=0.001,
                                               bottom=isotropic(3000.0), top=isotropic(1000.0)),
    "libshell_thin": lambda: {"units": "m", "surface": {"kind": "plate", "length": 1,
                                                         "width": 1},
                              "plies": [ply(thickness=0.0015, material=isotropic(1e-6),
                                            angle=a, shrinkage=0.01) for a in (-45, 45)]},
    "ribbon60_6ply": lambda: _rect("ribbon", 60, 15, [_carbon(a, 0.008, 0.01)
                                                      for a in (0, 30, 60, 90, -60, -30)]),
    "plate50_3ply_15": lambda: _rect("plate", 50, 50, [_carbon(15, 0.0, 0.03),
                                                       _carbon(75, 0.01, 0.03),
                                                       _carbon(-20, 0.01, 0.03)]),
    "freeform_cut": _freeform_cut,
    "pixels_mixed": _pixels_mixed,
    "ribbon10_0_90_mild": lambda: _rect("ribbon", 10, 3, [_carbon(0, 0.0, 0.01),
                                                          _carbon(90, 0.003, 0.01)]),
}


# -- generic spring systems --------------------------------------------------------------------


def hanging_net(n=45, *, spacing=1.0, rest=0.97, k=1.0, weight=1e-3):
    """A square spring net hanging from three of its corners under its own weight.

    ``n`` x ``n`` vertices, ``spacing`` apart in the flat start; structural springs along
    the rows and columns and shear springs along both diagonals, of rest length ``rest``
    times their flat length (so the net is taut) and stiffness ``k``; a dead load
    ``weight`` on every vertex along -z; vertices (0, 0), (0, n-1) and (n-1, 0) held.

    Returns
    -------
    system : solver.System
    X0 : (n*n, 3) the flat start.
    fixed : (n*n, 3) bool, the held DOFs.
    """
    from .core.system import System
    from .terms.loads import Loads
    from .terms.springs import Springs

    idx = np.arange(n * n).reshape(n, n)
    pairs = [((slice(None), slice(0, -1)), (slice(None), slice(1, None)), 1.0),
             ((slice(0, -1), slice(None)), (slice(1, None), slice(None)), 1.0),
             ((slice(0, -1), slice(0, -1)), (slice(1, None), slice(1, None)), math.sqrt(2.0)),
             ((slice(0, -1), slice(1, None)), (slice(1, None), slice(0, -1)), math.sqrt(2.0))]
    i = np.concatenate([idx[a].ravel() for a, _, _ in pairs])
    j = np.concatenate([idx[b].ravel() for _, b, _ in pairs])
    L = np.concatenate([np.full(idx[a].size, rest * spacing * f) for a, _, f in pairs])
    ys, xs = np.meshgrid(np.arange(n) * spacing, np.arange(n) * spacing, indexing="ij")
    X0 = np.c_[xs.ravel(), ys.ravel(), np.zeros(n * n)]
    system = System(n * n)
    system.add(Springs(i, j, L, k))
    system.add(Loads(np.arange(n * n), np.tile([0.0, 0.0, -weight], (n * n, 1))))
    fixed = np.zeros((n * n, 3), dtype=bool)
    fixed[[idx[0, 0], idx[0, -1], idx[-1, 0]]] = True
    return system, X0, fixed


# -- reference formulas ------------------------------------------------------------------------


def green_strain(shrinkage):
    """Green strain ((1 - s)^2 - 1) / 2 of the cure stretch 1 - s (docs/model.md)."""
    return ((1.0 - shrinkage) ** 2 - 1.0) / 2.0


def reference_plies(plies):
    """Plies for the CLT formulas below from wire-format plies (uniform or isotropic fibers).

    Each ply's eigenstrain is the Green strain (:func:`green_strain`) of its shrinkage, as in
    the model: a number shrinks across the fibers (both ways without fibers).

    Parameters
    ----------
    plies : list of dict
        Wire-format plies, bottom first; materials custom or in :data:`REFERENCE_PRESETS`.

    Returns
    -------
    list of dict
        ``E1, E2, G12, nu12`` (MPa), ``theta`` (deg), ``h`` and the eigenstrains ``e1``
        (along the fiber) and ``e2`` (across).
    """
    out = []
    for p in plies:
        m = p["material"]
        m = REFERENCE_PRESETS[m] if isinstance(m, str) else m
        kind = p["fibers"]["kind"]
        if kind not in ("uniform", "isotropic"):
            raise ValueError(f"no reference for {kind!r} fibers")
        s = p.get("shrinkage", 0.0)
        across, along = ((s["transverse"], s["fiber"]) if isinstance(s, dict)
                         else (s, s if kind == "isotropic" else 0.0))
        out.append(dict(E1=m["E1"], E2=m["E2"], G12=m["G12"], nu12=m["nu12"],
                        theta=p["fibers"].get("angle", 0.0), h=p["thickness"],
                        e1=green_strain(along), e2=green_strain(across)))
    return out


def timoshenko_curvature(eps, h_bottom, h_top, E_bottom, E_top):
    """Curvature of a bilayer whose top layer shrinks by ``eps`` relative to the bottom.

    kappa = 6 eps (1 + m)^2 / (h [3 (1 + m)^2 + (1 + m n)(m^2 + 1/(m n))]),
    m = h_bottom / h_top, n = E_bottom / E_top, h = h_bottom + h_top: Timoshenko, S. (1925),
    "Analysis of bi-metal thermostats", J. Opt. Soc. Am. 11(3), 233-255, eq. (4). Equal
    layers give kappa = 1.5 eps / h. Positive: bends toward the top. Thicknesses in any
    length unit (kappa in its inverse), moduli in any common unit.
    """
    m = h_bottom / h_top
    n = E_bottom / E_top
    h = h_bottom + h_top
    return 6 * eps * (1 + m) ** 2 / (h * (3 * (1 + m) ** 2 + (1 + m * n) * (m * m + 1 / (m * n))))


def Q_bar(E1, E2, G12, nu12, theta_deg):
    """Transformed reduced stiffness (3, 3), engineering shear: Jones, R. M. (1999),
    *Mechanics of Composite Materials*, 2nd ed., Taylor & Francis, eq. 2.84-2.85."""
    nu21 = nu12 * E2 / E1
    d = 1 - nu12 * nu21
    Q11, Q22, Q12, Q66 = E1 / d, E2 / d, nu12 * E2 / d, G12
    t = np.deg2rad(theta_deg)
    c, s = np.cos(t), np.sin(t)
    Qb11 = Q11 * c**4 + 2 * (Q12 + 2 * Q66) * s * s * c * c + Q22 * s**4
    Qb12 = (Q11 + Q22 - 4 * Q66) * s * s * c * c + Q12 * (s**4 + c**4)
    Qb22 = Q11 * s**4 + 2 * (Q12 + 2 * Q66) * s * s * c * c + Q22 * c**4
    Qb16 = (Q11 - Q12 - 2 * Q66) * s * c**3 + (Q12 - Q22 + 2 * Q66) * s**3 * c
    Qb26 = (Q11 - Q12 - 2 * Q66) * s**3 * c + (Q12 - Q22 + 2 * Q66) * s * c**3
    Qb66 = (Q11 + Q22 - 2 * Q12 - 2 * Q66) * s * s * c * c + Q66 * (s**4 + c**4)
    return np.array([[Qb11, Qb12, Qb16], [Qb12, Qb22, Qb26], [Qb16, Qb26, Qb66]])


def clt_abd(plies):
    """CLT stiffness and eigenstrain resultants of a ply stack about its mid-plane.

    Jones (1999), *Mechanics of Composite Materials*, eq. 4.22-4.28; the same in Hyer, M. W.
    (1998), *Stress Analysis of Fiber-Reinforced Composite Materials*, McGraw-Hill.
    ``plies``: bottom first, see :func:`reference_plies`. Returns (A, B, D, N, M):
    N = A eps + B kappa - N_eig in the standard convention, with the eigenstrain force and
    moment resultants N, M (engineering shear).
    """
    H = sum(p["h"] for p in plies)
    z = -H / 2
    A = np.zeros((3, 3))
    B = np.zeros((3, 3))
    D = np.zeros((3, 3))
    N = np.zeros(3)
    M = np.zeros(3)
    for p in plies:
        z0, z1 = z, z + p["h"]
        Q = Q_bar(p["E1"], p["E2"], p["G12"], p["nu12"], p["theta"])
        t = np.deg2rad(p["theta"])
        c, s = np.cos(t), np.sin(t)
        # eigenstrain to x-y axes (tensor rotation, engineering shear)
        e1, e2 = p["e1"], p["e2"]
        e = np.array([e1 * c * c + e2 * s * s, e1 * s * s + e2 * c * c, 2 * (e1 - e2) * s * c])
        A += Q * (z1 - z0)
        B += Q * (z1**2 - z0**2) / 2
        D += Q * (z1**3 - z0**3) / 3
        N += Q @ e * (z1 - z0)
        M += Q @ e * (z1**2 - z0**2) / 2
        z = z1
    return A, B, D, N, M


def clt_free_state(plies):
    """(mid-plane strain (3,), curvature (3,)) of the free laminate, small strain (CLT,
    :func:`clt_abd`).

    The curvature has the model's sign convention: positive bends toward the top ply
    (minus CLT's kappa = -w_xx).
    """
    A, B, D, N, M = clt_abd(plies)
    sol = np.linalg.solve(np.block([[A, B], [B, D]]), np.r_[N, M])
    return sol[:3], -sol[3:]


def clt_free_curvature(plies):
    """Free curvature (kx, ky, kxy engineering) of a laminate with ply eigenstrains (CLT,
    :func:`clt_free_state`); positive bends toward the top ply."""
    return clt_free_state(plies)[1]


def clt_natural_curvature(plies):
    """k = the larger |principal curvature| of the free laminate (CLT with the Green
    eigenstrain), from wire-format ``plies`` (:func:`reference_plies`)."""
    k1, k2, _ = principal_curvatures_2d(clt_free_curvature(reference_plies(plies)))
    return float(max(abs(k1), abs(k2)))


def clt_geometric_curvature_x(plies):
    """Geometric curvature of the natural cylinder about y: K_xx / (1 + 2 eps*_xx).

    K is the CLT curvature per reference length^2 and eps* the natural mid-plane strain
    (:func:`clt_free_state`); along x the natural mid-surface is stretched by
    (1 + 2 eps*_xx)^(1/2), and the curvature is measured on it (docs/model.md).
    """
    e, K = clt_free_state(plies)
    return float(K[0] / (1.0 + 2.0 * e[0]))


def bilayer_finite_strain(eps):
    """k t / eps of two equal isotropic layers, the top one shrinking by the stretch 1 - eps.

    This model's exact answer (docs/model.md): CLT with the Green eigenstrain
    e = ((1 - eps)^2 - 1) / 2 gives K = 1.5 |e| / t per reference length^2, and the
    mid-surface is stretched by e / 2, so k t / eps = 1.5 (1 - eps/2) / (1 - eps + eps^2/2);
    Timoshenko's (1925) 1.5 to first order in eps.
    """
    return 1.5 * (1 - eps / 2) / (1 - eps + eps * eps / 2)


def bilayer_finite_strain_estimate(eps):
    """k t / eps ~ 1.5 / (1 - eps/2): Timoshenko's (1925) 1.5 per reference length, measured
    on the mid-surface shrunk by eps / 2. Agrees with :func:`bilayer_finite_strain` to
    second order in eps (0.27 % apart at eps = 0.1)."""
    return 1.5 / (1 - eps / 2)


def principal_curvatures_2d(k):
    """(k1, k2, angle of k1 in degrees [0, 180)) of a curvature (kx, ky, kxy engineering):
    the eigenvalues of [[kx, kxy/2], [kxy/2, ky]] (Mohr's circle), k1 >= k2."""
    kx, ky, kxy = k
    mean = 0.5 * (kx + ky)
    r = np.hypot(0.5 * (kx - ky), 0.5 * kxy)
    ang = np.rad2deg(0.5 * np.arctan2(kxy, kx - ky)) % 180.0
    return mean + r, mean - r, ang


def angle_diff(a, b):
    """Difference of two axial angles in degrees, in [0, 90]."""
    d = abs((a - b) % 180.0)
    return min(d, 180.0 - d)
