"""The package's import graph has no circles (issue 18 item 13; docs/architecture.md: imports
point down).

Every module under ``src/cdpr`` is parsed with ``ast``; every ``import`` and ``from ... import``
counts wherever it stands -- at the top, inside a function (the circle through
``sim/result.py`` closed through imports inside functions) and under ``if TYPE_CHECKING:`` (a
dependency all the same; the ``workspace/plot.py`` <-> ``workspace/result.py`` circle is one).
Relative imports are resolved against the importing module's package; ``from pkg import name``
is an edge to ``pkg.name`` where that is a module, else to ``pkg``.  The strongly connected
components of more than one module are the circles.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

import cdpr

SRC = Path(cdpr.__file__).resolve().parent.parent


def module_names(root: Path, package: str) -> dict[str, tuple[Path, bool]]:
    """Module name -> (file, is a package's ``__init__``) for every ``.py`` under root/package."""
    out = {}
    for f in sorted((root / package).rglob("*.py")):
        parts = list(f.relative_to(root).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        out[".".join(parts[:-1] if is_pkg else parts)] = (f, is_pkg)
    return out


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the nodes under ``if TYPE_CHECKING:`` (or ``typing.TYPE_CHECKING``)."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            t = node.test
            if (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or \
                    (isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"):
                out.update(id(n) for b in node.body for n in ast.walk(b))
    return out


def import_graph(root: Path, package: str) -> dict[str, dict[str, tuple[int, bool]]]:
    """module -> {imported module of the package: (line of its first import, type hints only)}."""
    mods = module_names(root, package)

    def known(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, dict[str, tuple[int, bool]]] = {}
    for mod, (path, is_pkg) in mods.items():
        here = mod.split(".") if is_pkg else mod.split(".")[:-1]
        edges: dict[str, tuple[int, bool]] = {}
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        typing_only = _type_checking_nodes(tree)
        for node in ast.walk(tree):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here[:len(here) - (node.level - 1)]
                    stem = ".".join(base + ([node.module] if node.module else []))
                else:
                    stem = node.module or ""
                targets = [f"{stem}.{a.name}" for a in node.names]
            for t in targets:
                dep = known(t) if t == package or t.startswith(package + ".") else None
                if dep is None or dep == mod:
                    continue
                hint = id(node) in typing_only
                line, only_hints = edges.get(dep, (node.lineno, True))
                edges[dep] = (line, only_hints and hint)
        graph[mod] = edges
    return graph


def circles(graph: dict[str, dict[str, tuple[int, bool]]]) -> list[frozenset[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[frozenset[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(frozenset(comp))

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10 * len(graph) + 100))
    try:
        for v in sorted(graph):
            if v not in index:
                visit(v)
    finally:
        sys.setrecursionlimit(limit)
    return out


def describe(graph: dict[str, dict[str, tuple[int, bool]]], comp: frozenset[str]) -> str:
    """One circle through the component, each step with the file and line of its import."""
    start = min(comp)
    # breadth-first from start back to start inside the component
    prev: dict[str, str] = {}
    frontier = [start]
    while frontier and start not in prev:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v]):
                if w in comp and w not in prev:
                    prev[w] = v
                    nxt.append(w)
        frontier = nxt
    path = [start]
    v = prev[start]
    while v != start:
        path.append(v)
        v = prev[v]
    path.append(start)
    path.reverse()
    steps = [f"{a} -> {b} (line {graph[a][b][0]}{', type hints only' if graph[a][b][1] else ''})"
             for a, b in zip(path, path[1:])]
    return f"{sorted(comp)}: " + "; ".join(steps)


def test_no_import_circle():
    graph = import_graph(SRC, "cdpr")
    assert "cdpr.plotting" in graph and "cdpr.sim.result" in graph  # the walk saw the package
    found = circles(graph)
    assert not found, "import circles:\n" + "\n".join(describe(graph, c) for c in found)


def reachable(graph: dict[str, dict[str, tuple[int, bool]]], start: str) -> set[str]:
    seen, todo = set(), [start]
    while todo:
        v = todo.pop()
        for w in graph[v]:
            if w not in seen:
                seen.add(w)
                todo.append(w)
    return seen


def test_plotting_does_not_depend_on_the_reproduction_nor_robot_on_kinematics():
    """The two circles of item 13 this branch removes, asserted by name."""
    graph = import_graph(SRC, "cdpr")
    assert not {m for m in reachable(graph, "cdpr.plotting") if m.startswith("cdpr.reproduce")}
    assert "cdpr.kinematics" not in reachable(graph, "cdpr.robot")
    assert "cdpr.plotting" not in reachable(graph, "cdpr._metrics")


def test_drawing_a_run_reaches_nothing_that_leads_back_to_the_result_nor_the_batch_path_the_registry():
    """The last two circles, asserted by name: ``SimulationResult.plot`` / ``.animate`` call
    plotting and animation, which reach neither ``sim`` nor ``cases`` nor the viewer's sources
    (they read a run through ``_run_log.RunLog``); ``tensions._batch`` takes the ``Method`` of
    ``tensions._method``, not of the package."""
    graph = import_graph(SRC, "cdpr")
    assert {"cdpr.plotting", "cdpr.animation"} <= set(graph["cdpr.sim.result"])  # the methods stay
    for drawing in ("cdpr.plotting", "cdpr.animation"):
        above = {m for m in reachable(graph, drawing)
                 if m == "cdpr.sim" or m.startswith(("cdpr.sim.", "cdpr.cases", "cdpr.viewer.sources"))}
        assert not above, (drawing, above)
    assert "cdpr.tensions._method" in graph["cdpr.tensions._batch"]
    assert "cdpr.tensions" not in reachable(graph, "cdpr.tensions._batch")


def write(root: Path, rel: str, text: str) -> None:
    p = root / rel
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)


@pytest.mark.parametrize("closing", [
    "from ..a import f\n",                                     # relative, top level
    "def g():\n    from pkg.a import f\n",                       # absolute, inside a function
    "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .. import a\n",  # type-only, module import
])
def test_the_graph_finds_a_circle_however_it_closes(tmp_path, closing):
    """The builder itself: a circle pkg.a -> pkg.sub.b -> pkg.a closed three ways is found."""
    write(tmp_path, "pkg/__init__.py", "")
    write(tmp_path, "pkg/a.py", "from .sub import b\n\ndef f():\n    return b\n")
    write(tmp_path, "pkg/sub/__init__.py", "")
    write(tmp_path, "pkg/sub/b.py", closing)
    write(tmp_path, "pkg/c.py", "import pkg.a\nimport numpy\n")  # reaches the circle, is not in it
    graph = import_graph(tmp_path, "pkg")
    assert circles(graph) == [frozenset({"pkg.a", "pkg.sub.b"})]
    assert "pkg.sub.b -> pkg.a" in describe(graph, circles(graph)[0])


def test_the_graph_finds_no_circle_where_there_is_none(tmp_path):
    write(tmp_path, "pkg/__init__.py", "from . import a\n")
    write(tmp_path, "pkg/a.py", "from . import b\nfrom .b import x\n")
    write(tmp_path, "pkg/b.py", "x = 1\n")
    assert circles(import_graph(tmp_path, "pkg")) == []
