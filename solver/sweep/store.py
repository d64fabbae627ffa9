"""The output folder of a sweep: ``spec.json``, ``results.parquet``, ``meshes/``, ``parts/``.

Writing scheme (a killed run loses at most the designs in flight):

- every finished design is appended at once to a journal, ``parts/<run>-<seq>.jsonl`` (one
  JSON line, flushed to the OS), after its mesh file, if any, has been written (a row in the
  journal implies its mesh exists);
- every ``batch`` rows the journal is rewritten as a Parquet part ``parts/<run>-<seq>.parquet``
  (written to a temporary name, then renamed) and deleted;
- at the end (also after a cancel or an interrupt) ``results.parquet``, every part and every
  journal are merged into a new ``results.parquet`` (renamed into place), sorted by design
  index, one row per design; then the merged parts are deleted.

A crash at any point leaves rows that are either in ``results.parquet``, a part or a journal
(possibly twice: duplicates are dropped by design index), and a half-written last journal
line, which is ignored. The next run with the same spec reads all of them, computes only the
designs found nowhere and merges. ``.lock`` (an advisory ``flock``) keeps two runs from
writing into one folder at once.
"""

from __future__ import annotations

import contextlib
import importlib
import json
import os
import time
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .designs import Design
from .spec import SweepSpec, canonical, normalized

__all__ = ["RESULT_COLUMNS", "SweepError", "Store", "arrow_schema"]

RESULTS = "results.parquet"
SPEC = "spec.json"
PARTS = "parts"
MESHES = "meshes"
LOCK = ".lock"
METADATA_KEY = b"morphsim.sweep"

#: the result columns after the varied values (name, arrow type name)
RESULT_COLUMNS = (
    ("status", "string"), ("iterations", "int64"), ("residual", "float64"),
    ("time_s", "float64"), ("k1", "float64"), ("k2", "float64"), ("dir1_angle", "float64"),
    ("energy", "float64"), ("vertices", "int64"), ("message", "string"), ("error", "string"),
)


class SweepError(ValueError):
    """The output folder cannot take this sweep (it holds another one, or is in use)."""


def _pa() -> Any:
    """pyarrow (imported when first needed; it ships no type information)."""
    return importlib.import_module("pyarrow")


def _pq() -> Any:
    """pyarrow.parquet."""
    return importlib.import_module("pyarrow.parquet")


def _plain(t) -> bool:
    """An arrow type a varied value can be stored as directly (else: JSON text)."""
    pa = _pa()
    if pa.types.is_list(t):
        return _plain(t.value_type)
    return (pa.types.is_boolean(t) or pa.types.is_int64(t) or pa.types.is_float64(t)
            or pa.types.is_string(t))


def _nested_list(t, depth: int):
    pa = _pa()
    for _ in range(depth):
        t = pa.list_(t)
    return t


def _depth(v: Any) -> int:
    return 1 + _depth(v[0]) if isinstance(v, list) and v else 0


def vary_types(spec: SweepSpec) -> list[tuple[Any, bool]]:
    """Per varied path: (arrow type, stored as JSON text)."""
    from .. import pointer

    pa = _pa()
    out = []
    for v in spec.vary:
        if v.values is None:  # random lower/upper: numbers shaped as the base value
            base = pointer.get(spec.base_scene, v.path)
            item = pa.int64() if v.integer else pa.float64()
            out.append((_nested_list(item, _depth(base)), False))
            continue
        try:
            t = pa.array(v.values).type
        except (pa.ArrowInvalid, pa.ArrowTypeError, OverflowError, TypeError, ValueError):
            t = None
        if t is not None and _plain(t):
            out.append((t, False))
        else:
            out.append((pa.string(), True))
    return out


def arrow_schema(spec: SweepSpec):
    """The table's schema: index, id, one column per varied path (named by the pointer),
    then :data:`RESULT_COLUMNS`."""
    pa = _pa()
    fields = [pa.field("index", pa.int64(), nullable=False), pa.field("id", pa.string(),
                                                                       nullable=False)]
    for v, (t, _) in zip(spec.vary, vary_types(spec), strict=True):
        fields.append(pa.field(v.path, t))
    types = {"string": pa.string(), "int64": pa.int64(), "float64": pa.float64()}
    fields += [pa.field(name, types[t]) for name, t in RESULT_COLUMNS]
    return pa.schema(fields)


def _replace_atomically(path: Path, write) -> None:
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


class Store:
    """The output folder of one sweep run (see the module docstring)."""

    def __init__(self, out: str | os.PathLike, spec: SweepSpec, total: int, *,
                 batch: int = 256):
        self.out = Path(out)
        self.spec = spec
        self.total = total
        self.batch = max(1, int(batch))
        self.schema = arrow_schema(spec)
        self._json_columns = [v.path for v, (_, js) in zip(spec.vary, vary_types(spec),
                                                           strict=True) if js]
        self._run = f"{time.strftime('%Y%m%dT%H%M%S')}-{os.getpid()}-{time.time_ns() % 10**6:06d}"
        self._seq = 0
        self._rows: list[dict] = []
        self._journal: TextIO | None = None
        self._lock_fd: int | None = None

    # -- folder -----------------------------------------------------------------------------

    @property
    def results_path(self) -> Path:
        return self.out / RESULTS

    def open(self) -> None:
        """Check the folder (empty, or holding this same sweep), lock it, write spec.json."""
        norm = normalized(self.spec)
        spec_path = self.out / SPEC
        if self.out.exists() and not self.out.is_dir():
            raise SweepError(f"{self.out} is a file, not a folder.")
        if spec_path.exists():
            try:
                stored = json.loads(spec_path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise SweepError(f"{spec_path} cannot be read ({exc}); use another folder.") from None
            if canonical(stored) != canonical(norm):
                keys = [k for k in norm if canonical(stored.get(k)) != canonical(norm[k])]
                keys += [k for k in stored if k not in norm]
                raise SweepError(
                    f"{self.out} holds a different sweep (its spec.json differs in "
                    f"{', '.join(map(repr, keys)) or 'its layout'}); write into an empty folder, "
                    "or run the same spec to resume it.")
        elif self.out.exists() and any(p.name != LOCK for p in self.out.iterdir()):
            raise SweepError(f"{self.out} is not empty and holds no sweep (no {SPEC}); write "
                             "into an empty or new folder.")
        self.out.mkdir(parents=True, exist_ok=True)
        self._lock()
        if not spec_path.exists():
            _replace_atomically(spec_path, lambda p: p.write_text(
                json.dumps(norm, indent=1) + "\n", encoding="utf-8"))
        if self.spec.want_mesh:
            (self.out / MESHES).mkdir(exist_ok=True)
        (self.out / PARTS).mkdir(exist_ok=True)
        for tmp in (self.out / PARTS).glob("*.tmp"):
            with contextlib.suppress(OSError):
                tmp.unlink()

    def _lock(self) -> None:
        try:
            import fcntl
        except ImportError:  # Windows: no advisory lock
            return
        fd = os.open(self.out / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise SweepError(f"Another sweep is writing into {self.out}; wait for it to end or "
                             "use another folder.") from None
        self._lock_fd = fd

    def close(self) -> None:
        self._close_journal()
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # releases the flock
            self._lock_fd = None

    # -- reading ----------------------------------------------------------------------------

    def _journal_rows(self, path: Path) -> list[dict]:
        rows = []
        with open(path, encoding="utf-8") as f:
            for line in f:
                try:
                    row = json.loads(line)
                except ValueError:
                    continue  # a line cut short by a kill
                if isinstance(row, dict) and isinstance(row.get("index"), int):
                    rows.append(row)
        return rows

    def _sources(self) -> tuple[list[Path], list[Path]]:
        parts = self.out / PARTS
        if not parts.is_dir():
            return [], []
        return sorted(parts.glob("*.parquet")), sorted(parts.glob("*.jsonl"))

    def existing(self) -> dict[int, str]:
        """Design index -> id of every row found in the folder."""
        pq = _pq()
        found: dict[int, str] = {}
        parquet, journals = self._sources()
        if self.results_path.exists():
            parquet = [self.results_path, *parquet]
        for p in parquet:
            t = pq.read_table(p, columns=["index", "id"])
            found.update(zip(t.column("index").to_pylist(), t.column("id").to_pylist(),
                             strict=True))
        for p in journals:
            found.update((r["index"], str(r.get("id"))) for r in self._journal_rows(p))
        return found

    def check_ids(self, found: dict[int, str], designs: list[Design]) -> None:
        """Every stored row is a design of this spec (guards against a spec.json edited by
        hand, or a numpy whose random streams changed)."""
        for i, rid in found.items():
            if not 0 <= i < len(designs) or designs[i].id != rid:
                want = designs[i].id if 0 <= i < len(designs) else "no such design"
                raise SweepError(
                    f"{self.out} has a row for design {i} with id {rid!r}, but this spec gives "
                    f"{want!r}: the folder does not belong to this spec; use another folder.")

    # -- writing ----------------------------------------------------------------------------

    def row(self, design: Design, result: dict) -> dict:
        """The table row of a design: index, id, varied values, result columns."""
        row: dict[str, Any] = {"index": design.index, "id": design.id}
        for v, value in zip(self.spec.vary, design.values, strict=True):
            row[v.path] = canonical(value) if v.path in self._json_columns else value
        for name, _ in RESULT_COLUMNS:
            row[name] = result.get(name)
        return row

    def save_mesh(self, design: Design, mesh: dict[str, np.ndarray]) -> None:
        path = self.out / MESHES / f"{design.id}.npz"

        def write(tmp: Path) -> None:
            savez: Any = np.savez_compressed  # its stubs type **kwds as allow_pickle's bool
            with open(tmp, "wb") as f:
                savez(f, **mesh)

        _replace_atomically(path, write)

    def add(self, row: dict) -> None:
        """Journal one row (durable once this returns); every ``batch`` rows, a part."""
        if self._journal is None:
            self._journal = open(self._journal_path(), "a", encoding="utf-8")
        self._journal.write(json.dumps(row, allow_nan=True) + "\n")
        self._journal.flush()
        self._rows.append(row)
        if len(self._rows) >= self.batch:
            self.flush()

    def _journal_path(self) -> Path:
        return self.out / PARTS / f"{self._run}-{self._seq:05d}.jsonl"

    def _close_journal(self) -> None:
        if self._journal is not None:
            self._journal.close()
            self._journal = None

    def _table(self, rows: list[dict]):
        pa = _pa()
        return pa.Table.from_pylist(rows, schema=self.schema.remove_metadata())

    def flush(self) -> None:
        """The journal's rows as a Parquet part; the journal is then deleted."""
        pq = _pq()
        if not self._rows:
            self._close_journal()
            return
        table = self._table(self._rows)
        part = self.out / PARTS / f"{self._run}-{self._seq:05d}.parquet"
        _replace_atomically(part, lambda p: pq.write_table(table, p))
        journal = self._journal_path()
        self._close_journal()
        with contextlib.suppress(FileNotFoundError):
            journal.unlink()
        self._rows = []
        self._seq += 1

    def merge(self, *, complete: bool) -> int:
        """Merge results.parquet, the parts and the journals into results.parquet; return
        its number of rows."""
        pq = _pq()
        pa = _pa()
        self.flush()
        bare = self.schema.remove_metadata()
        parquet, journals = self._sources()
        tables = []
        for p in ([self.results_path] if self.results_path.exists() else []) + parquet:
            tables.append(pq.read_table(p).select(bare.names).cast(bare))
        for p in journals:
            rows = self._journal_rows(p)
            if rows:
                tables.append(self._table(rows))
        table = pa.concat_tables(tables) if tables else bare.empty_table()
        index = table.column("index").to_numpy()
        _, first = np.unique(index, return_index=True)
        table = table.take(pa.array(first, type=pa.int64()))
        meta = {"version": 1, "designs": self.total, "rows": table.num_rows,
                "complete": bool(complete and table.num_rows == self.total),
                "spec_sha256": _sha256(canonical(normalized(self.spec)))}
        table = table.replace_schema_metadata({METADATA_KEY: json.dumps(meta).encode()})
        _replace_atomically(self.results_path, lambda p: pq.write_table(table, p))
        for p in parquet + journals:
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
        with contextlib.suppress(OSError):
            (self.out / PARTS).rmdir()
        return table.num_rows


def _sha256(text: str) -> str:
    import hashlib

    return hashlib.sha256(text.encode()).hexdigest()

