"""Assembly benchmark of the shell term against one factorization of its Hessian. Not a test.

Issue 13 asks that assembly take at most 30 % of a Newton iteration from 500 to 64k mesh
vertices. One iteration assembles once at order 2 (energy, gradient, exact Hessian) and
factors that Hessian once or more; the line search adds order-0 evaluations. For each mesh
of the paper's setup 1 (``solver.cases.setup1``: a 10 x 4 cm carbon/epoxy 0/90 bilayer)
this prints the time of one

- ``Shell.evaluate`` at order 0, 1 and 2 (the shell term alone: kinematics, material,
  element gradients and Hessians (m, 18, 18)),
- ``System.assemble(X, order=2)`` (every term, the scatter into CSR, the round-off floor),
- numeric CHOLMOD factorization of that Hessian (``solver.core.linalg.Factorizer``; the
  symbolic analysis is done once before timing, as in a solve; the Hessian at the start
  may be indefinite, so a diagonal shift is added until it factors),

and the ratio assembly / (assembly + factorization). Times are medians of ``--repeats``
runs (fewer on the largest mesh), the configuration is the solver's own start (the
linear-theory guess), and system vertices count the director vertex of every mesh edge.

Meshes (``mesh.size``): 368 faces (preset "preview"), ~4k (0.159), ~32k (0.056) and
~128k faces (0.028; ~64k mesh vertices, ~1M unknowns: about a minute per factorization
on 2 cores, and ~3 GB of memory).

Usage::

    python bench/assembly.py                    # 368, 4k, 32k faces
    python bench/assembly.py --sizes all        # also 128k
    python bench/assembly.py --sizes 368,4k --repeats 9 --json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

import numpy as np
import scipy
import scipy.sparse as sp
from common import json_safe, print_table

import solver
from solver import cases
from solver.core.linalg import Factorizer, NotPositiveDefinite, available_backends
from solver.simulate import prepare

#: mesh name -> mesh.size of setup 1 (None: the "preview" preset)
SIZES = {"368": None, "4k": 0.159, "32k": 0.056, "128k": 0.028}
DEFAULT_SIZES = ("368", "4k", "32k")


def build(name: str):
    """The prepared setup 1 (:func:`solver.simulate.prepare`) of mesh ``name``."""
    size = SIZES[name]
    return prepare(cases.setup1(mesh="preview" if size is None else {"size": size}))


def median_time(f, repeats: int) -> float:
    """Median wall time (s) of ``repeats`` calls of ``f`` after one warm-up call."""
    f()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def factorable(H: sp.csr_matrix, fac: Factorizer):
    """(H + mu I, mu): the smallest shift mu in 0, 1e-8, 1e-7, ... times the mean
    diagonal for which ``fac`` factors, so that the timed factorization completes."""
    scale = float(np.mean(np.abs(H.diagonal())))
    eye = sp.identity(H.shape[0], format="csr")
    for mu in [0.0] + [scale * 10.0**p for p in range(-8, 3)]:
        A = (H + mu * eye).tocsr() if mu else H
        try:
            fac.factor(A)
            return A, mu
        except NotPositiveDefinite:
            continue
    raise RuntimeError("no shift up to 100 x the mean diagonal makes the Hessian factor")


def measure(shell, system, X, repeats: int, factor: bool = True) -> dict:
    """Times (s) of one shell evaluation per order, one assembly and one factorization.

    ``shell`` is any object with the ``Shell.evaluate`` interface (the benchmark passes
    ``system``'s shell term; a comparison can pass another implementation, together with
    a system holding it).
    """
    row = {f"shell_o{o}_s": median_time(lambda o=o: shell.evaluate(X, o), repeats)
           for o in (0, 1, 2)}
    row["assemble_s"] = median_time(lambda: system.assemble(X, order=2), repeats)
    if factor:
        fac = Factorizer()
        A, mu = factorable(system.assemble(X, order=2).hessian, fac)
        row["factor_s"] = median_time(lambda: fac.factor(A), repeats)
        row["shift"] = mu
        row["ratio"] = row["assemble_s"] / (row["assemble_s"] + row["factor_s"])
    return row


def run(names, repeats: int) -> list[dict]:
    rows = []
    for name in names:
        st = build(name)
        model = st.model
        reps = max(1, repeats // 3) if name == "128k" else repeats
        row = dict(mesh=name, faces=int(model.faces.shape[0]), vertices=int(model.n_mesh),
                   system_vertices=int(model.system.n), dofs=3 * int(model.system.n),
                   repeats=reps)
        row.update(measure(model.shell, model.system, st.build.X0, reps))
        rows.append(row)
    return rows


def table(rows: list[dict]) -> None:
    heads = ["mesh", "faces", "sys verts", "shell o0 ms", "o1 ms", "o2 ms", "assemble ms",
             "factor ms", "assemble/(a+f)"]
    cells = [[r["mesh"], str(r["faces"]), str(r["system_vertices"]),
              f"{1e3 * r['shell_o0_s']:.2f}", f"{1e3 * r['shell_o1_s']:.2f}",
              f"{1e3 * r['shell_o2_s']:.2f}", f"{1e3 * r['assemble_s']:.2f}",
              f"{1e3 * r['factor_s']:.2f}", f"{r['ratio']:.2f}"] for r in rows]
    print_table(heads, cells)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default=",".join(DEFAULT_SIZES),
                    help=f"comma-separated meshes from {', '.join(SIZES)}, or 'all'")
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per measurement")
    ap.add_argument("--json", action="store_true", help="print JSON instead of the table")
    args = ap.parse_args(argv)
    names = list(SIZES) if args.sizes == "all" else [s.strip() for s in args.sizes.split(",")]
    for n in names:
        if n not in SIZES:
            ap.error(f"unknown mesh {n!r}; choose from {', '.join(SIZES)}")
    info = dict(python=platform.python_version(), numpy=np.__version__,
                scipy=scipy.__version__, solver=solver.__version__, cpus=os.cpu_count(),
                backends=available_backends(),
                load_average=os.getloadavg() if hasattr(os, "getloadavg") else None)
    rows = run(names, max(1, args.repeats))
    if args.json:
        print(json.dumps(json_safe({"info": info, "rows": rows}), indent=1))
    else:
        print("bench/assembly.py:", ", ".join(f"{k}={v}" for k, v in info.items()))
        print("Wall-clock medians on a shared machine; compare ratios within one run.")
        table(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
