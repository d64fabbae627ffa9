"""Parameter sweeps and data sets: many designs of one scene, solved in parallel, one table.

    import solver
    res = solver.sweep(spec, out="runs/fig7")    # local process pool; client= for Dask
    res.table()                                  # pyarrow.Table, one row per design

``spec`` (docs/sweep.md): a base scene, the fields to vary as RFC 6901 JSON Pointers
(:mod:`solver.pointer`) and a mode, ``"grid"`` or ``{"random": N, "seed": S}``. Modules:
:mod:`.spec` (the pydantic ``SweepSpec`` and its checks), :mod:`.designs` (order, values, ids),
:mod:`.store` (the output folder: journal, Parquet parts, merge, resume), :mod:`.engines`
(this process, a local process pool, Dask distributed), :mod:`.run` (:func:`sweep`).
"""

from .designs import Design, designs, scene_of
from .run import SweepResult, sweep
from .spec import SweepSpec, load_spec
from .store import SweepError

__all__ = ["Design", "SweepError", "SweepResult", "SweepSpec", "designs", "load_spec",
           "scene_of", "sweep"]
