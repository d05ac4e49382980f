"""The package reads as the paper's pipeline: stages in one order, lower never importing higher, no cycles.

Every import of the package (module level and inside functions) is read from the source with ``ast``;
nothing is imported.  The stage order is written down once, here, and in docs/index.md.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "hdmesh"

#: the stages, lowest first; a module may import its own stage's package and lower stages only.
#: Packages that share a rank are peers: neither may import the other (2D and 3D are independent).
STAGES = [
    ["errors", "_version", "_arrays"],  # the exception tree, the version, read-only arrays
    ["kernel"],                # 2.1, 3.1: exact canonical Delaunay, removal, insertion, quantization
    ["geometry", "io"],        # shared mesh tables and measures; readers, writers, samples
    ["mesh"],                  # the data model (Level, Hierarchy, load)
    ["quality"],               # 4.2: Volume and Angle tests
    ["image2d", "tetra3d"],    # 2.2-2.3: 2D content-based hierarchy; 3.1: 3D alpha hierarchy
    ["codec"],                 # 1, 2.1: the node-only progressive stream
    ["video"],                 # 1: the mesh tracked through a sequence, motion coding
    ["batch"],                 # many jobs at once on Dask (runs the command it is handed)
    ["viz"],                   # pictures
    ["cli"],                   # the command line
    ["__init__", "__main__"],  # the package face
]
RANK = {name: i for i, names in enumerate(STAGES) for name in names}
MAX_LINES = 600


def _modules() -> dict[str, Path]:
    mods = {}
    for p in SRC.rglob("*.py"):
        parts = ("hdmesh",) + p.relative_to(SRC).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = p
    return mods


MODULES = _modules()


def _stage(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "__init__"
    return parts[1]


def _imports(module: str, path: Path) -> set[str]:
    """The package's modules that ``module`` imports anywhere in its source.

    ``from P import M`` names module ``P.M`` where that is a module, else the package ``P`` itself (a
    name from its face).
    """
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_pkg = path.name == "__init__.py"
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name in MODULES)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = module.split(".") if is_pkg else module.split(".")[:-1]
                pkg = pkg[: len(pkg) - (node.level - 1)]
                base = ".".join(pkg + ([base] if base else []))
            for a in node.names:
                if f"{base}.{a.name}" in MODULES:
                    out.add(f"{base}.{a.name}")
                elif base in MODULES:
                    out.add(base)
    out.discard(module)
    return out


GRAPH = {m: _imports(m, p) for m, p in MODULES.items()}


def test_every_stage_is_listed():
    assert {_stage(m) for m in MODULES} <= set(RANK), "a new top-level module or package needs a stage"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_lower_stage_never_imports_a_higher_one(module):
    mine = _stage(module)
    bad = []
    for dep in sorted(GRAPH[module]):
        theirs = _stage(dep)
        if theirs == mine:
            continue
        if RANK[theirs] > RANK[mine] or (RANK[theirs] == RANK[mine] and mine != "__init__"):
            bad.append(f"{dep} ({theirs})")
    assert not bad, f"{module} ({mine}) imports a higher or peer stage: {', '.join(bad)}"


def _cycles(graph):
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, on, stack, comps, counter = {}, {}, set(), [], [], [0]
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        comps.append(sorted(comp))
    return comps


def test_no_import_cycle():
    assert _cycles(GRAPH) == []


def test_the_cycle_finder_finds_one():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_a_peer_or_upward_import_is_seen():
    assert "hdmesh.kernel.api" in GRAPH["hdmesh.kernel"]
    assert RANK["codec"] > RANK["image2d"] == RANK["tetra3d"]


@pytest.mark.parametrize("module", sorted(MODULES))
def test_module_is_small(module):
    n = len(MODULES[module].read_text(encoding="utf-8").splitlines())
    assert n <= MAX_LINES, f"{module} has {n} lines (at most {MAX_LINES}: split it by job)"


@pytest.mark.parametrize("module", sorted(m for m, p in MODULES.items() if p.name == "__init__.py"))
def test_package_init_is_a_face(module):
    """A package ``__init__`` holds a docstring, imports, ``__all__`` and lazy look-up only."""
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    allowed = (ast.Import, ast.ImportFrom, ast.Expr)
    logic = []
    for node in tree.body:
        if isinstance(node, allowed):
            continue
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            continue  # __all__, __version__, the lazy table
        if isinstance(node, ast.FunctionDef) and node.name in ("__getattr__", "__dir__"):
            continue  # PEP 562 lazy attributes of the top-level face
        logic.append(getattr(node, "name", type(node).__name__))
    assert not logic, f"{module}/__init__.py holds logic: {logic}"
