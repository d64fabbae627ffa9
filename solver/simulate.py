"""``simulate(scene)``: from a panel description to its cured shape and curvature fields.

Pipeline (each step its own module):

1. :mod:`solver.scene` validates the scene (schema, then geometry).
2. :mod:`solver.meshing` triangulates the panel conforming to every region boundary,
   and assigns each face its ply stack (angle, thickness, material, shrinkage).
3. :mod:`solver.clt` turns each face's stack into CLT stiffness and natural strain and
   curvature; :mod:`solver.model` builds the shell system (:mod:`solver.terms.shell`).
4. :func:`solver.newton.minimize` finds a stable equilibrium, starting from the shape
   linear theory predicts (the flat panel bent to the mean natural curvature).
5. :mod:`solver.curvature` estimates principal curvatures on the deformed mid-surface.

Residual scale: ``residual = ||grad E|| / ||grad E(flat)||``, the net nodal force
relative to the net force the eigenstrains exert on the flat panel. Both are nodal
force norms of the same mesh, so the ratio is free of units and moduli, and nearly of
mesh size. (A panel with no active ply has a zero scale; its flat start is then an
exact equilibrium with residual 0.)
"""

from __future__ import annotations

import time

import numpy as np
import shapely

from . import continuation as _continuation
from . import effects
from .clt import green_from_stretch, laminate, plane_stress_Q, principal
from .curvature import principal_curvatures
from .errors import SceneError
from .meshing import build_mesh, ply_fields
from .model import build_shell_model
from .result import Result
from .scene import Scene, panel_polygon, parse_scene

DEFAULT_MAX_VERTICES = 200_000


STRESS_SCALE = {"mm": 1.0, "cm": 100.0, "m": 1.0e6}  # N/unit^2 per MPa
LENGTH_M = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}  # metres per unit


def eigenstrains(fields, thermal=None) -> np.ndarray:
    """Green eigenstrain (P, m, 3) of every ply at every face, in the material frame.

    Shrinkage s (positive = shrinks) is a stretch 1 - s; its Green strain is
    ((1 - s)^2 - 1) / 2. Along the fiber: ``shrink_fiber``; across: ``shrink_transverse``.
    The thermal effect multiplies in its stretch 1 + alpha delta_T.
    """
    l1 = 1.0 - np.asarray(fields.shrink_fiber, dtype=float)
    l2 = 1.0 - np.asarray(fields.shrink_transverse, dtype=float)
    if thermal is not None:
        f1, f2 = effects.thermal.stretch_factors(fields, thermal)
        l1, l2 = l1 * f1, l2 * f2
    e = np.zeros(fields.thickness.shape + (3,))
    e[..., 0] = green_from_stretch(l1)
    e[..., 1] = green_from_stretch(l2)
    return e


def _check_effects(fx) -> None:
    """Combinations of effects that have no equilibrium, as clear scene errors."""
    if fx.gravity is not None and not fx.supports and fx.ground is None and fx.gravity.g > 0:
        raise SceneError(("effects", "gravity"), "A free panel under gravity just falls: add "
                         "supports or a ground to effects.")
    if fx.ground is not None and fx.gravity is not None and not np.allclose(
            fx.gravity.direction, [0.0, 0.0, -1.0]):
        raise SceneError(("effects", "ground"), "The ground is the horizontal plane below the "
                         "panel: use it with gravity pointing down, direction [0, 0, -1].")


def linear_guess(rest: np.ndarray, s_star: np.ndarray, area: np.ndarray,
                 thickness: float | None = None, *, n_mesh: int | None = None,
                 edges: np.ndarray | None = None) -> np.ndarray:
    """The flat panel bent to the area-mean natural curvature, relaxed for its size.

    Rolls the panel isometrically onto a cylinder about the principal direction of the
    larger |curvature| (ties: the first principal direction, deterministically), and
    stretches the rest coordinates by the mean natural in-plane strain. The other
    principal curvature is added as a parabolic term; a saddle on a panel longest along
    a bisector of its principal axes is a helicoid about that bisector instead (a
    twisted strip). A doubly curved natural shape is
    incompatible (a saddle or a dome cannot be reached without stretching): with
    ``thickness`` given, both curvatures come from :func:`relaxed_curvatures`, a
    uniform-curvature model of that trade-off, which shrinks a saddle on large panels and
    turns it into a near-cylinder past the saddle-to-cylinder transition (Hyer 1981).

    ``rest`` (N, 2) -> (N, 3). With ``n_mesh`` and ``edges`` (E, 2) given (the layout of
    :mod:`solver.model`: mesh vertices, then one director vertex per edge), the
    directors are placed so that each mid-edge normal is the guessed surface's normal at
    the edge midpoint; mapping their flat rest positions instead tilts every mid-edge
    normal by O(k h), an O(1) error in the discrete curvature.
    """
    n = len(rest) if n_mesh is None else n_mesh
    surf = _guess_surface(rest[:n], s_star, area, thickness)
    X = surf(rest)
    if edges is not None and len(rest) > n and surf.curved:
        lo, hi = edges[:, 0], edges[:, 1]
        mid = 0.5 * (rest[lo] + rest[hi])
        d = 1e-6 * surf.span
        du = surf(mid + [d, 0.0]) - surf(mid - [d, 0.0])
        dv = surf(mid + [0.0, d]) - surf(mid - [0.0, d])
        nrm = np.cross(du, dv)
        chord = X[hi] - X[lo]
        t = chord / np.linalg.norm(chord, axis=1, keepdims=True)
        nrm -= np.sum(nrm * t, axis=1, keepdims=True) * t
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        ell = np.linalg.norm(rest[hi] - rest[lo], axis=1)
        # the rest apex is on the left of lo -> hi (model.py): z x t there, n x t here
        X[n + np.arange(len(edges))] = (0.5 * (X[lo] + X[hi])
                                        + (np.sqrt(3.0) / 2.0) * ell[:, None]
                                        * np.cross(nrm, t))
    return X


def _guess_surface(rest: np.ndarray, s_star: np.ndarray, area: np.ndarray,
                   thickness: float | None):
    """The map (P, 2) -> (P, 3) of :func:`linear_guess`, its parameters from the mesh
    vertices ``rest``; attributes ``curved`` (False: the flat identity) and ``span``."""
    w = area / area.sum()
    Kbar = w @ s_star[:, 3:]
    ebar = w @ s_star[:, :3]
    k1, k2, ang = (float(v) for v in principal(Kbar))
    c = rest.mean(axis=0)
    u_dir = np.array([np.cos(ang), np.sin(ang)])
    v_dir = np.array([-u_dir[1], u_dir[0]])
    k_big, k_small = (k1, k2) if abs(k1) >= abs(k2) else (k2, k1)
    if abs(k2) > abs(k1):
        u_dir, v_dir = v_dir, -u_dir
    E = np.array([[ebar[0], 0.5 * ebar[2]], [0.5 * ebar[2], ebar[1]]])
    span = float(np.max(np.ptp(rest, axis=0))) or 1.0

    def stretched(P):  # rest positions about the centre, stretched by the natural strain
        return (np.asarray(P, dtype=float) - c) @ (np.eye(2) + E).T

    if abs(k_big) * span < 1e-9:
        def flat(P):
            P = np.asarray(P, dtype=float)
            return np.c_[P, np.zeros(len(P))]
        flat.curved, flat.span = False, span
        return flat
    if thickness is not None:
        # the panel's narrowest extent over all directions (a +-45 strip's principal axes
        # are its diagonals: along them it looks wide)
        th = np.linspace(0.0, np.pi, 90, endpoint=False)
        narrow = float(np.ptp(rest @ np.stack([np.cos(th), np.sin(th)]), axis=0).min())
        k_big, k_small = relaxed_curvatures(k_big, k_small, width=narrow, thickness=thickness)
    # K is the second fundamental form per reference length^2; along the stretched
    # coordinate u the cylinder turns by K / lambda_u^2 per length, lambda_u^2 = 1 + 2 E_uu
    # (a 6 % difference at 5 % shrinkage, a radian of end rotation on a rolled ribbon).
    k_big = k_big / (1.0 + 2.0 * float(u_dir @ E @ u_dir))
    k_small = k_small / (1.0 + 2.0 * float(v_dir @ E @ v_dir))

    H, d = 0.5 * (k_big + k_small), 0.5 * (k_big - k_small)  # mean, twist in (s, r) axes
    s_dir, r_dir = (u_dir + v_dir) / np.sqrt(2.0), (u_dir - v_dir) / np.sqrt(2.0)
    Q = stretched(rest)
    ext_s, ext_r = np.ptp(Q @ s_dir), np.ptp(Q @ r_dir)
    if (k_big * k_small < 0.0 and abs(k_small) >= 0.5 * abs(k_big)
            and max(ext_s, ext_r) > max(np.ptp(Q @ u_dir), np.ptp(Q @ v_dir))):
        # a saddle on a panel longest along a bisector of its principal axes: in the
        # bisector axes s, r it is mostly a twist d s r; roll it into a helicoid about the
        # longer bisector (the shape of a twisted strip) instead of a cylinder along a
        # principal direction, which a long twisted strip is far from. (A panel longest
        # along a principal axis, like the paper's setup 3, keeps the cylinder.)
        if ext_s < ext_r:  # twist about r instead: the same saddle with (s, r) -> (r, -s)
            s_dir, r_dir, d = r_dir, -s_dir, -d

        def helicoid(P):
            Q = stretched(P)
            s_, r_ = Q @ s_dir, Q @ r_dir
            X = np.empty((len(Q), 3))
            X[:, :2] = c + np.outer(s_, s_dir) + np.outer(r_ * np.cos(d * s_), r_dir)
            X[:, 2] = r_ * np.sin(d * s_) + 0.5 * H * (s_**2 + r_**2)
            return X

        helicoid.curved, helicoid.span = True, span
        return helicoid

    def surface(P):
        # cylinder of curvature k_big along u; its axis is along v; centre on the +z side
        Q = stretched(P)
        u, v = Q @ u_dir, Q @ v_dir
        phi = k_big * u
        X = np.empty((len(u), 3))
        X[:, :2] = c + np.outer(np.sin(phi) / k_big, u_dir) + np.outer(v, v_dir)
        X[:, 2] = (1.0 - np.cos(phi)) / k_big + 0.5 * k_small * v**2 * np.cos(phi)
        return X

    surface.curved, surface.span = True, span
    return surface


#: Stretching constant of :func:`relaxed_curvatures`, fitted to the simulated free
#: [0/90] squares (docs/validation.md): |k| = 0.85 k at L sqrt(k/t) = 2.3, 0.48 k at 5.
RELAX_BETA = 0.0075


def relaxed_curvatures(k1: float, k2: float, *, width: float, thickness: float):
    """Curvatures (a, b) a free panel of ``width`` takes for natural ones (k1, k2).

    Minimizes the uniform-curvature energy (per D, isotropic, Poisson terms dropped)
    f = (a - k1)^2 + (b - k2)^2 + beta (w^2 / t)^2 (a b)^2: bending toward the natural
    curvature against the stretching a Gaussian curvature a b costs (Gauss's theorema
    egregium; the w^4 scaling is that of Mansfield's and Hyer's plates). For a saddle
    k1 = -k2 = k it gives a = r k with r + beta W^4 r^3 = 1, W = w sqrt(k / t), and loses
    stability at W = (4 / beta)^(1/4) = 4.8, where the minimizer becomes a near-cylinder
    (b -> 0), the larger curvature kept. Used only for the start of Newton's method.
    """
    if k1 == 0.0:
        return k1, k2
    rho = k2 / k1
    x = width * width * abs(k1) / thickness  # W^2 (float products overflow to inf, not raise)
    if not np.isfinite(x) or x > 1e7:  # far past the transition: the cylinder
        return k1, 0.0
    g = RELAX_BETA * x * x  # beta W^4

    def f(z):
        return (z[0] - 1) ** 2 + (z[1] - rho) ** 2 + g * (z[0] * z[1]) ** 2

    def grad_hess(z):
        al, be = z
        p = al * be
        gr = np.array([2 * (al - 1) + 2 * g * p * be, 2 * (be - rho) + 2 * g * p * al])
        H = np.array([[2 + 2 * g * be * be, 4 * g * p], [4 * g * p, 2 + 2 * g * al * al]])
        return gr, H

    # start at the cylinder so that past the transition the minimizer lands on the
    # near-cylinder, not on the (then unstable) symmetric saddle; shifted Newton with
    # backtracking (f is a quartic polynomial: this converges in a few steps)
    z = np.array([1.0, 0.0])
    for _ in range(100):
        gr, H = grad_hess(z)
        lo = float(np.linalg.eigvalsh(H)[0])
        dz = -np.linalg.solve(H + max(0.0, 1e-6 * (1 + g) - lo) * np.eye(2), gr)
        step, f0 = 1.0, f(z)
        while f(z + step * dz) > f0 + 1e-14 * (1.0 + f0) and step > 1e-8:  # round-off slack
            step *= 0.5
        z = z + step * dz
        if float(np.abs(step * dz).max()) < 1e-12:
            break
    if not np.all(np.isfinite(z)):  # cannot happen for finite input; never start from NaN
        return k1, k2
    return float(z[0] * k1), float(z[1] * k1)


def _vertex_average(values: np.ndarray, faces: np.ndarray, weights: np.ndarray, n: int):
    """Area-weighted average of per-face values (m, ...) at the n vertices."""
    flat = values.reshape(values.shape[0], -1)
    idx = faces.ravel()
    wts = np.repeat(weights, 3)
    den = np.bincount(idx, weights=wts, minlength=n)
    out = np.stack([np.bincount(idx, weights=np.repeat(flat[:, j], 3) * wts, minlength=n)
                    for j in range(flat.shape[1])], axis=1)
    return (out / np.where(den > 0, den, 1.0)[:, None]).reshape((n,) + values.shape[1:])


def _axial_median(angles_deg: np.ndarray) -> float:
    """Median of axial angles (mod 180), robust to the wrap at 0/180."""
    if angles_deg.size == 0:
        return 0.0
    t = np.deg2rad(angles_deg) * 2.0
    mean = np.arctan2(np.mean(np.sin(t)), np.mean(np.cos(t)))
    d = np.angle(np.exp(1j * (t - mean)))
    a = float(np.mod(np.rad2deg(0.5 * (mean + np.median(d))), 180.0))
    return 0.0 if a > 180.0 - 1e-3 else a  # 179.9999 is the x axis too: report it as 0


def simulate(scene, *, progress=None, cancel=None, max_vertices: int | None = None,
             initial_guess: str = "linear", linear_solver: str = "auto",
             continuation: bool = True) -> Result:
    """Simulate the cured shape of a panel.

    Parameters
    ----------
    scene : dict or Scene
        Wire format v1.
    progress : callable, optional
        ``progress(info)`` after every Newton iteration; ``info`` has ``iteration``,
        ``residual``, ``energy``, ``elapsed_s``.
    cancel : callable, optional
        Polled every iteration; returning True cancels (status "cancelled").
    max_vertices : int, optional
        Vertex limit, checked before meshing (default 200,000).
    initial_guess : {"linear", "flat"}
        Start from the linear-theory shape (default) or the flat panel.
    linear_solver : {"auto", "cholmod", "superlu"}
    continuation : bool
        Ramp the eigenstrain in load steps when plain Newton fails (default True;
        False only for comparisons).

    Returns
    -------
    Result
    """
    t0 = time.perf_counter()
    sc: Scene = parse_scene(scene)
    fx = sc.effects
    _check_effects(fx)
    pts, segs = effects.supports.constraint_geometry(fx.supports)
    mesh = build_mesh(sc, max_vertices=max_vertices or DEFAULT_MAX_VERTICES,
                      extra_points=pts, extra_segments=segs)
    fields = ply_fields(sc, mesh)
    V, F = mesh.vertices, mesh.faces
    n = V.shape[0]
    angle = np.deg2rad(np.nan_to_num(fields.angle, nan=0.0))
    # moduli: MPa = N/mm^2 -> N/unit^2, so forces are newtons in every unit system
    Q = plane_stress_Q(fields.E1, fields.E2, fields.G12, fields.nu12) * STRESS_SCALE[sc.units]
    lam = laminate(thickness=fields.thickness, Q=Q, angle=angle,
                   eigenstrain=eigenstrains(fields, fx.thermal))
    if not (np.all(np.isfinite(lam.C)) and np.all(np.isfinite(lam.s_star))):
        raise SceneError(("plies",), "The plies' stiffness or thickness is too large to "
                         "compute with (the laminate stiffness overflows); check the units "
                         "and magnitudes of thickness and moduli.")
    model = build_shell_model(V, F, lam)
    system = model.system
    area = model.shell.kin.area
    X_flat = np.c_[model.rest, np.zeros(len(model.rest))]
    H_mean = float(area @ lam.thickness / area.sum())
    fixed = None
    if initial_guess == "linear" and not fx.supports:
        X0 = linear_guess(model.rest, lam.s_star, area, H_mean, n_mesh=model.n_mesh,
                          edges=model.edges)
    elif initial_guess in ("linear", "flat"):
        X0 = X_flat  # supported DOFs keep their flat positions: start flat
    else:
        raise ValueError("initial_guess must be 'linear' or 'flat'")
    if fx.gravity is not None:
        system.add(effects.gravity.term(F, area, fields, LENGTH_M[sc.units], fx.gravity))
    if fx.ground is not None:
        g = fx.gravity.g if fx.gravity is not None else 0.0
        w = effects.gravity.vertex_weights(F, area, fields, LENGTH_M[sc.units], g)
        span = float(np.max(np.ptp(V, axis=0)))
        barrier, X0 = effects.ground.term(X0, n, span, float(np.mean(w)), fx.ground)
        system.add(barrier)
    if fx.supports:
        fixed = effects.supports.fixed_mask(model, fx.supports, float(np.max(np.ptp(V, axis=0))))
    g_flat = system.assemble(X_flat if fx.ground is None else X0, order=1)
    scale = float(np.linalg.norm(g_flat.gradient)) or g_flat.element_force_norm or 1.0
    t_build = time.perf_counter() - t0

    t1 = time.perf_counter()

    def callback(info):
        if progress is not None:
            progress(dict(iteration=info["iteration"], residual=info["residual"],
                          energy=info["energy"], elapsed_s=time.perf_counter() - t0))
        return bool(cancel()) if cancel is not None else False

    def start_for_load(lam):
        if fx.supports or fx.ground is not None:
            return X0
        return linear_guess(model.rest, lam * model.shell._full[0], area, H_mean,
                            n_mesh=model.n_mesh, edges=model.edges)

    res, cont = _continuation.solve(
        system, model.shell, X0, tol=sc.solver.tolerance, max_iter=sc.solver.max_iterations,
        callback=callback, force_scale=scale, linear_solver=linear_solver, fixed=fixed,
        start_for_load=start_for_load if initial_guess == "linear" else None,
        enabled=continuation)
    t_solve = time.perf_counter() - t1

    t2 = time.perf_counter()
    x = res.x[:n]
    curv = principal_curvatures(vertices=x, faces=F)
    area = model.shell.kin.area
    # ply sheets: offsets of the mid-surface along the normal, at each ply's mid-plane
    zmid = 0.5 * (lam.z[:-1] + lam.z[1:])  # (P, m)
    zv = _vertex_average(zmid.T, F, area, n)  # (n, P)
    plies = [{"vertices": (x + zv[:, p, None] * curv.normals).tolist()} for p in range(zmid.shape[0])]
    # summary over interior vertices (rest distance to the outline >= 1/4 of the max)
    panel = panel_polygon(sc)
    dist = shapely.distance(panel.boundary, shapely.points(V))
    interior = dist >= 0.25 * float(np.max(dist))
    # dir1 pulled back to the flat panel through the vertex-averaged deformation gradient
    Fd = np.einsum("mac,mad->mcd", x[F], model.shell.kin.b)  # (m, 3, 2)
    Fv = _vertex_average(Fd, F, area, n)
    rhs = np.einsum("ncd,nc->nd", Fv, curv.dir1)
    FtF = np.einsum("ncd,nce->nde", Fv, Fv) + 1e-300 * np.eye(2)
    d_rest = np.linalg.solve(FtF, rhs[..., None])[..., 0]
    ang = np.mod(np.rad2deg(np.arctan2(d_rest[:, 1], d_rest[:, 0])), 180.0)
    summary = dict(k1=float(np.median(curv.k1[interior])), k2=float(np.median(curv.k2[interior])),
                   dir1_angle=_axial_median(ang[interior]))
    terms = _energy_terms(model, res.x)
    t_an = time.perf_counter() - t2
    estimate = None
    if sc.mesh.estimate_error and res.status != "cancelled":
        estimate = _error_estimate(sc, mesh.size, summary, cancel=cancel,
                                   max_vertices=max_vertices, initial_guess=initial_guess,
                                   linear_solver=linear_solver, continuation=continuation)
    total = time.perf_counter() - t0
    result = dict(
        version=1, status=res.status, message=res.message, iterations=res.nit,
        residual=float(res.residual),
        energy=dict(total=float(res.energy), terms=terms),
        timing=dict(build_s=t_build, solve_s=t_solve, analysis_s=t_an, total_s=total),
        mesh=dict(vertices=x.tolist(), faces=F.tolist(), rest=V.tolist()),
        plies=plies,
        fields=dict(k1=curv.k1.tolist(), k2=curv.k2.tolist(), dir1=curv.dir1.tolist(),
                    dir2=curv.dir2.tolist(), mean=curv.mean.tolist(),
                    gaussian=curv.gaussian.tolist(), region=mesh.face_region.tolist()),
        summary=summary,
        history=[{k: h[k] for k in ("iteration", "energy", "residual", "step", "regularization")}
                 for h in res.history],
        error_estimate=estimate,
        diagnostics=dict(
            vertices=n, faces=int(F.shape[0]), dofs=3 * system.n,
            force_scale=scale, factorizations=res.n_factorizations,
            solver_timing=res.timing, assembled_terms=res.terms, stable=res.stable,
            initial_guess=initial_guess, load_steps=cont["load_steps"],
            plain_newton_status=cont["plain_status"],
        ),
    )
    return Result.model_validate(result)


#: observed order of the curvature error in h (docs/validation.md: 2.2 and 2.1 on the
#: two bilayer ribbons, 2.1 on setup 3, 1.4 on setup 4)
RICHARDSON_ORDER = 2.0


def _error_estimate(sc: Scene, h: float, summary: dict, **kw) -> dict:
    """Richardson estimate from a companion solve of the same scene at mesh size 2 h.

    With S_h = S + C h^p, the fine solve's error is (S_h - S_2h) / (2^p - 1). Measured
    against the known errors of the accuracy study, the estimate is within 0.9-1.2x on
    the bilayer ribbons (the mesh-independent finite-strain offset of a small plate is
    not a discretization error and is not estimated).
    """
    t0 = time.perf_counter()
    coarse_mesh = sc.mesh.model_copy(update=dict(preset=None, size=2.0 * h, estimate_error=False))
    rc = simulate(sc.model_copy(update=dict(mesh=coarse_mesh)), **kw)
    f = 1.0 / (2.0**RICHARDSON_ORDER - 1.0)
    d1 = summary["k1"] - rc.summary.k1
    d2 = summary["k2"] - rc.summary.k2
    kmax = max(abs(summary["k1"]), abs(summary["k2"]))
    diff = max(abs(d1), abs(d2))
    rel = f * diff / kmax if kmax > 0.0 else 0.0
    n_coarse = int(rc.diagnostics["vertices"])
    why = []
    if rc.status != "converged":
        why.append(f"the companion solve ended '{rc.status}'")
    if n_coarse < 40:
        why.append(f"the companion mesh has only {n_coarse} vertices")
    if diff > 0.5 * kmax:
        why.append(f"the two solves differ by {100 * diff / kmax:.0f} % (not in the asymptotic "
                   "range, or on different branches of a bistable panel)")
    msg = (f"Richardson (order {RICHARDSON_ORDER:g}) from a companion solve at mesh size "
           f"{2.0 * h:.4g}: estimated relative curvature error {100 * rel:.3g} %")
    msg += ("; unreliable: " + "; ".join(why)) if why else "."
    return dict(relative=rel, k1=summary["k1"] + f * d1, k2=summary["k2"] + f * d2,
                coarse_k1=rc.summary.k1, coarse_k2=rc.summary.k2, size=h, coarse_size=2.0 * h,
                coarse_vertices=n_coarse, coarse_status=rc.status, order=RICHARDSON_ORDER,
                reliable=not why, time_s=time.perf_counter() - t0, message=msg)


def _energy_terms(model, X) -> dict:
    """Split the laminate energy into membrane, bending, coupling and frustration."""
    sh = model.shell
    s = sh._measures(X[sh.elements], 0)[0]
    d = s - sh.s_star
    A = sh.kin.area
    de, dk = d[:, :3], d[:, 3:]
    C = sh.C
    mem = 0.5 * np.einsum("mi,mij,mj->m", de, C[:, :3, :3], de)
    ben = 0.5 * np.einsum("mi,mij,mj->m", dk, C[:, 3:, 3:], dk)
    cou = np.einsum("mi,mij,mj->m", de, C[:, :3, 3:], dk)
    out = dict(membrane=float(A @ mem), bending=float(A @ ben), coupling=float(A @ cou),
               frustration=float(A @ sh.frustration))
    for t in model.system.terms[1:]:
        out[t.name] = out.get(t.name, 0.0) + t.energy(X)
    return out
