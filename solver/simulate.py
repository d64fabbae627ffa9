"""``simulate(scene)``: from a panel description to its cured shape and curvature fields.

The pipeline, one step per line of :func:`simulate`, each step its own module:

    parse       solver.scene.checks.parse_scene         schema, then geometric checks
    geometry    solver.geometry.panel                   the flat panel polygon
    mesh        solver.geometry.meshing.build_mesh      conforming to every region border
    ply fields  solver.laminate.fields.ply_fields       angle, thickness, material per face
    laminate    solver.laminate.clt.laminate            CLT stiffness, natural strain/curvature
    model       solver.laminate.model + solver.effects  the System, its start, held DOFs
    solve       solver.core.continuation.solve          Newton (+ load steps), stable state
    curvature   solver.analysis.analyze                 curvature, ply sheets, summary
    result      solver.result.Result                    numpy arrays; to_dict() for the wire

Residual scale: ``residual = ||grad E|| / ||grad E(flat)||``, the net nodal force
relative to the net force the eigenstrains exert on the flat panel (evaluated at the
start instead when an effect moved it, e.g. above a ground). Both are nodal force norms
of the same mesh, so the ratio is free of units and moduli, and nearly of mesh size. A
panel with no active ply has a zero scale; its flat start is then an exact equilibrium
with residual 0.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon

from . import effects
from .analysis import analyze, energy_terms
from .core.continuation import solve
from .core.threads import with_solver_threads
from .error_estimate import richardson_estimate
from .geometry.intersection import self_intersections
from .geometry.meshing import PanelMesh, build_mesh
from .geometry.panel import panel_polygon
from .initial_guess import linear_guess
from .laminate.build import STRESS_SCALE, build_laminate
from .laminate.clt import Laminate
from .laminate.fields import PlyFields, ply_fields
from .laminate.model import ShellModel, build_shell_model
from .mesh_size import MeshSize, mesh_size
from .prolong import prolong
from .result import Result
from .scene.checks import parse_scene
from .scene.limits import Limits
from .scene.schema import Scene
from .target_error import solve_to_target
from .warm_start import WarmStart, as_warm_start, branch_report, choose_start

__all__ = ["DEFAULT_MAX_VERTICES", "STRESS_SCALE", "Setup", "build_laminate", "prepare",
           "simulate"]

DEFAULT_MAX_VERTICES = 200_000
LENGTH_M = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}  # metres per unit
#: a crawling mesh this much finer than the preview (edge length) restarts from the
#: preview's equilibrium (_coarse_start)
COARSE_RATIO = 0.7


@dataclass
class Setup:
    """Everything built before the solve (:func:`prepare`); read by :func:`simulate` and by
    callers that need the model itself (e.g. the adjoint of :mod:`solver.fit`).

    Attributes
    ----------
    scene : the parsed :class:`~solver.scene.schema.Scene`.
    active : the scene's active effects (:mod:`solver.effects`).
    panel : the flat panel polygon (shapely).
    mesh : the :class:`~solver.geometry.meshing.Mesh`.
    fields : the per-face :class:`~solver.laminate.fields.PlyFields`.
    laminate : the per-face :class:`~solver.laminate.clt.Laminate`.
    model : the :class:`~solver.laminate.model.ShellModel` with every effect's terms.
    build : the :class:`~solver.effects.Build`: start ``X0`` (N, 3), held DOFs ``fixed``.
    force_scale : the residual's force scale (module docstring).
    guess : True when ``X0`` is the linear-theory start.
    build_s : seconds spent building.
    size : the :class:`~solver.mesh_size.MeshSize` the mesh was built for.
    """

    scene: Scene
    active: list
    panel: Polygon
    mesh: PanelMesh
    fields: PlyFields
    laminate: Laminate
    model: ShellModel
    build: effects.Build
    force_scale: float
    guess: bool
    build_s: float
    size: MeshSize


def prepare(scene, *, max_vertices: int | None = None, limits: Limits | None = None,
            initial_guess: str = "linear") -> Setup:
    """Parse, mesh and build the system of ``scene`` (every step of :func:`simulate`
    before the solve); raises :class:`SceneError` for bad input."""
    if initial_guess not in ("linear", "flat"):
        raise ValueError("initial_guess must be 'linear' or 'flat'")
    t0 = time.perf_counter()
    sc = parse_scene(scene, limits=limits)
    active = effects.active(sc.effects)
    for fx in active:
        fx.check(sc)
    panel = panel_polygon(sc)
    points, segments = _mesh_constraints(active)
    size = mesh_size(sc, panel=panel, active=active)
    mesh = build_mesh(sc, max_vertices=max_vertices or DEFAULT_MAX_VERTICES,
                      extra_points=points, extra_segments=segments, curvature=size.curvature)
    fields = ply_fields(sc, mesh)
    lam = build_laminate(sc, fields, active)
    model = build_shell_model(mesh.vertices, mesh.faces, lam)
    guess = initial_guess == "linear" and not any(fx.flat_start for fx in active)
    build = _build(sc, model, fields, lam, guess, active)
    scale = _force_scale(model, build)
    return Setup(sc, active, panel, mesh, fields, lam, model, build, scale, guess,
                 time.perf_counter() - t0, size)


@with_solver_threads
def simulate(scene, *, progress=None, cancel=None, max_vertices: int | None = None,
             initial_guess: str = "linear", linear_solver: str = "auto",
             continuation: bool = True, limits: Limits | None = None,
             start: Result | WarmStart | None = None) -> Result:
    """Simulate the cured shape of a panel.

    Parameters
    ----------
    scene : dict or Scene
        Wire format v1 (docs/wire-format.md).
    progress : callable, optional
        ``progress(info)`` after every Newton iteration; ``info`` has ``iteration``,
        ``residual``, ``energy``, ``elapsed_s``.
    cancel : callable, optional
        Polled every iteration; returning True cancels (status "cancelled").
    max_vertices : int, optional
        Vertex limit, checked before meshing (default 200,000) against
        :func:`solver.estimate_vertices`, an upper bound of the mesh's vertex count.
    limits : solver.scene.limits.Limits, optional
        Size limits of the scene (points, holes, plies, pixels, cutters), counted before
        any other check; default :data:`solver.scene.limits.DEFAULT_LIMITS`.
    initial_guess : {"linear", "flat"}
        Start from the linear-theory shape (default) or the flat panel.
    linear_solver : {"auto", "cholmod", "superlu"}
    continuation : bool
        Ramp the eigenstrain in load steps when plain Newton fails (default True;
        False only for comparisons).
    start : Result or WarmStart, optional
        A warm start: a previous result (or its :meth:`Result.warm_start`) of a scene
        with the same mesh, e.g. the same panel at other angles, thicknesses or
        shrinkages. Newton starts from that equilibrium instead of ``initial_guess``.
        When the meshes differ, the start is not used and ``diagnostics["start"]`` says
        why. The tolerance means the same either way: the residual's scale is that of
        the flat panel, not of the start.

    Returns
    -------
    Result

    Raises
    ------
    SceneError
        For any bad input (schema or geometry), with the field's path; its subclass
        :class:`solver.scene.limits.SceneTooLarge` for a scene over a size limit or a mesh
        over ``max_vertices``.
    """
    if _target_error(scene) is not None:
        return solve_to_target(scene, simulate, limits=limits,
                               max_vertices=max_vertices or DEFAULT_MAX_VERTICES,
                               cancel=cancel, progress=progress, initial_guess=initial_guess,
                               linear_solver=linear_solver, continuation=continuation)
    t0 = time.perf_counter()
    st = prepare(scene, max_vertices=max_vertices, limits=limits, initial_guess=initial_guess)
    sc, model, mesh, build, scale = st.scene, st.model, st.mesh, st.build, st.force_scale
    cold = "linear" if st.guess else "flat"
    warm = as_warm_start(start)
    X0, start_info = (build.X0, None) if start is None else choose_start(
        warm, model, build, cold)
    t_build = time.perf_counter() - t0

    t1 = time.perf_counter()
    keep_start = not st.guess or any(fx.keep_start for fx in st.active)

    def start_for_load(t):
        return build.X0 if keep_start else _guess(model, st.laminate, t)

    def callback(info):
        if progress is not None:
            progress(dict(iteration=info["iteration"], residual=info["residual"],
                          energy=info["energy"], elapsed_s=time.perf_counter() - t0))
        return bool(cancel()) if cancel is not None else False

    coarse: dict = {}
    res, cont = solve(model.system, X0, set_load=model.shell.set_load,
                      set_membrane=model.shell.set_membrane,
                      coarse_start=_coarse_start(st, coarse, cancel=cancel, limits=limits,
                                                 linear_solver=linear_solver,
                                                 initial_guess=initial_guess),
                      tol=sc.solver.tolerance, max_iter=sc.solver.max_iterations,
                      callback=callback, force_scale=scale, linear_solver=linear_solver,
                      fixed=build.fixed, start_for_load=start_for_load, enabled=continuation)
    t_solve = time.perf_counter() - t1

    t2 = time.perf_counter()
    an = analyze(res.x[: model.n_mesh], model, st.panel)
    terms = energy_terms(model, res.x)
    warnings = _warnings(res.x[: model.n_mesh], mesh.faces, sc.units)
    t_analysis = time.perf_counter() - t2
    estimate = None
    if sc.mesh.estimate_error and res.status != "cancelled":
        estimate = richardson_estimate(sc, mesh.size, an.summary, simulate, cancel=cancel,
                                       max_vertices=max_vertices, initial_guess=initial_guess,
                                       linear_solver=linear_solver, continuation=continuation,
                                       limits=limits)
    if warm is not None and start_info is not None and start_info["used"]:
        start_info.update(branch_report(warm, an.summary))
    curv = an.curvature
    x = res.x[: model.n_mesh]
    result = Result.model_validate(dict(
        version=1, status=res.status, message=res.message, iterations=res.nit,
        residual=float(res.residual),
        energy=dict(total=float(res.energy), terms=terms),
        timing=dict(build_s=t_build, solve_s=t_solve, analysis_s=t_analysis,
                    total_s=time.perf_counter() - t0),
        mesh=dict(vertices=x, faces=mesh.faces, rest=mesh.vertices),
        plies=[dict(vertices=p) for p in an.plies],
        fields=dict(k1=curv.k1, k2=curv.k2, dir1=curv.dir1, dir2=curv.dir2, mean=curv.mean,
                    gaussian=curv.gaussian, region=mesh.face_region),
        summary=an.summary,
        history=[{k: h[k] for k in ("iteration", "energy", "residual", "step", "regularization")}
                 for h in res.history],
        error_estimate=estimate,
        warnings=warnings,
        diagnostics=dict(
            vertices=model.n_mesh, faces=int(mesh.faces.shape[0]), dofs=3 * model.system.n,
            factored_dofs=(3 * model.system.n if model.system.gauge is None
                           else model.system.gauge.n_reduced),
            mesh_size=st.size.to_dict(),
            force_scale=scale, factorizations=res.n_factorizations,
            corrected_steps=res.n_corrected, certified_indefinite=res.n_certified,
            solver_timing=res.timing, assembled_terms=res.terms, stable=res.stable,
            initial_guess=initial_guess, load_steps=cont["load_steps"],
            membrane_steps=cont["membrane_steps"],
            coarse_start=coarse or None,
            plain_newton_status=cont["plain_status"],
            start="warm" if start_info and start_info["used"] else cold,
            warm_start=start_info,
        ),
    ))
    if res.status == "converged":
        result.set_warm_start(WarmStart.of(rest=mesh.vertices, faces=mesh.faces, x=res.x,
                                           summary=an.summary, guess=build.X0))
    return result


def _coarse_start(st: Setup, info: dict, **kw):
    """``coarse_start`` of :func:`solver.core.continuation.solve`: for a mesh finer than
    the preview (by :data:`COARSE_RATIO` in edge length) the same scene solved at preview
    and prolonged onto this mesh (:mod:`solver.prolong`), else None. ``info`` receives that
    solve's ``vertices``, ``iterations``, ``status`` and ``time_s``. Not for a scene with
    held DOFs (their values would come from the other mesh)."""
    sc = st.scene
    if st.build.fixed is not None:
        return None

    def start():  # called only after a crawl: the sizing is not paid by every solve
        preview = sc.model_copy(update={"mesh": sc.mesh.model_copy(update=dict(
            preset="preview", size=None, target_error=None, estimate_error=False))})
        h = mesh_size(preview, panel=st.panel, active=st.active).size
        if st.size.size >= COARSE_RATIO * h:
            return None
        t0 = time.perf_counter()
        r = simulate(preview, **kw)
        info.update(vertices=int(r.diagnostics["vertices"]), iterations=r.iterations,
                    status=r.status, time_s=time.perf_counter() - t0)
        if r.status != "converged":
            return None
        m = st.model
        return prolong(coarse_rest=r.mesh.rest, coarse_x=r.mesh.vertices,
                       coarse_faces=r.mesh.faces, rest=m.rest, faces=st.mesh.faces,
                       elements=m.shell.elements, n_mesh=m.n_mesh, edges=m.edges)

    return start


def _target_error(scene):
    """``mesh.target_error`` of a scene dict or Scene, or None (a malformed one is left to
    the parse, which names it)."""
    if isinstance(scene, Scene):
        return scene.mesh.target_error
    mesh = scene.get("mesh") if isinstance(scene, dict) else None
    return mesh.get("target_error") if isinstance(mesh, dict) else None


def _warnings(x: np.ndarray, faces: np.ndarray, units: str) -> list[str]:
    """Sentences about a valid result that needs care: a panel passing through itself."""
    hit = self_intersections(vertices=x, faces=faces)
    if not hit:
        return []
    p = hit.points[0]
    return [f"The panel passes through itself ({len(hit.faces)} mesh edges cross the "
            f"surface, e.g. at ({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g}) {units}): it rolls past "
            "a full turn, and the model has no self-contact, so this shape is not physical "
            "there."]


def _mesh_constraints(active) -> tuple[np.ndarray, list]:
    """Points (k, 2) and segments every active effect needs in the mesh."""
    parts = [fx.mesh_constraints() for fx in active]
    points = np.vstack([np.zeros((0, 2))] + [p for p, _ in parts])
    return points, [s for _, segs in parts for s in segs]


def _guess(model, lam: Laminate, load: float = 1.0) -> np.ndarray:
    """The linear-theory start (N, 3) for the eigenstrain load ``load``."""
    area = model.shell.kin.area
    H_mean = float(area @ lam.thickness / area.sum())
    return linear_guess(model.rest, load * lam.s_star, area, H_mean, n_mesh=model.n_mesh,
                        edges=model.edges, stiffness=lam.C)


def _build(sc: Scene, model, fields: PlyFields, lam: Laminate, guess: bool,
           active) -> effects.Build:
    """The start shape, then every active effect's terms, held DOFs and start changes."""
    flat = np.c_[model.rest, np.zeros(len(model.rest))]
    V = model.rest[: model.n_mesh]
    build = effects.Build(scene=sc, model=model, fields=fields, area=model.shell.kin.area,
                          length_m=LENGTH_M[sc.units], span=float(np.max(np.ptp(V, axis=0))),
                          X0=_guess(model, lam) if guess else flat)
    for fx in active:
        fx.apply(build)
    return build


def _force_scale(model, build: effects.Build) -> float:
    """The residual's force scale (module docstring)."""
    X = build.X0 if build.start_moved else np.c_[model.rest, np.zeros(len(model.rest))]
    g = model.system.assemble(X, order=1)
    return float(np.linalg.norm(g.gradient)) or g.element_force_norm or 1.0
