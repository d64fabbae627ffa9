"""The package boundaries, read from the source (every import statement, nested ones too).

- ``solver`` imports neither ``server`` nor ``gh_client`` (it is the standalone package).
- ``gh_client`` imports only the standard library (Python 2.7's names included, for
  IronPython), the .NET runtime (``System``, ``clr``) and Rhino; Rhino and Grasshopper in
  exactly one module, ``gh_client/rhino.py``.
- ``server`` imports of ``gh_client`` are only ``gh_client.inputs`` and ``gh_client.results``,
  at module level.
- No import cycles among the modules of the three packages.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("solver", "server", "gh_client")
#: standard-library modules of Python 2.7 that Python 3 renamed or dropped
PY2_STDLIB = {"urllib2", "httplib", "Queue", "StringIO", "cStringIO", "urlparse", "__builtin__"}
DOTNET = {"System", "clr"}
RHINO = {"Rhino", "Grasshopper", "rhinoscriptsyntax", "scriptcontext", "ghpythonlib"}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path):
    """(imported module, line, at module level) for every import in ``path``; relative
    imports resolved; ``from pkg import name`` counts as an import of ``pkg.name`` when that
    is a module of ours, else of ``pkg``."""
    mod = _module_name(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    top = set(map(id, tree.body))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node.lineno, id(node) in top
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for a in node.names:
                sub = f"{target}.{a.name}"
                yield (sub if sub in MODULES else target), node.lineno, id(node) in top


FILES = sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))
MODULES = {_module_name(p): p for p in FILES}
GRAPH = {m: [(t, line, top) for t, line, top in _imports(p)] for m, p in MODULES.items()}


def _ours(name: str) -> bool:
    return name.split(".")[0] in PACKAGES


def test_solver_imports_neither_server_nor_gh_client():
    bad = [f"{m}:{line} imports {t}" for m, edges in GRAPH.items() if m.startswith("solver")
           for t, line, _ in edges if t.split(".")[0] in ("server", "gh_client")]
    assert not bad, bad


def test_gh_client_uses_only_the_standard_library_and_rhino():
    stdlib = set(sys.stdlib_module_names) | PY2_STDLIB
    bad, rhino_modules = [], set()
    for m, edges in GRAPH.items():
        if not m.startswith("gh_client"):
            continue
        for t, line, _ in edges:
            root = t.split(".")[0]
            if root in RHINO:
                rhino_modules.add(m)
            elif root not in stdlib | DOTNET and root != "gh_client" and root != "__future__":
                bad.append(f"{m}:{line} imports {t}")
    assert not bad, bad
    assert rhino_modules == {"gh_client.rhino"}, rhino_modules


def test_server_imports_only_inputs_and_results_of_gh_client_at_module_level():
    bad = [f"{m}:{line} imports {t}" + ("" if top else " inside a function")
           for m, edges in GRAPH.items() if m.startswith("server")
           for t, line, top in edges if t.startswith("gh_client")
           and (t not in ("gh_client.inputs", "gh_client.results") or not top)]
    assert not bad, bad


def _cycles() -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    succ = {m: sorted({t for t, _, _ in edges if t in MODULES and t != m})
            for m, edges in GRAPH.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out = []
    for root in succ:
        if root in index:
            continue
        work = [(root, iter(succ[root]))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(succ[w])))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def test_no_import_cycles():
    assert not _cycles()


def test_the_cycle_finder_finds_a_cycle(monkeypatch):
    """The check above could fail: a cycle added to the graph is reported."""
    a, b = "solver.simulate", "solver.result"
    monkeypatch.setitem(GRAPH, b, GRAPH[b] + [(a, 1, True)])
    assert any(a in c and b in c for c in _cycles())
