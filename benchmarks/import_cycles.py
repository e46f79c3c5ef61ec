"""List the import circles in ``orchestrator/`` and ``jkr_kernel/`` (imports inside functions too).

Usage, from the repository root::

    python benchmarks/import_cycles.py            # module circles and package-layer circles
    python benchmarks/import_cycles.py --modules  # module circles only

The scan reads the source with :mod:`ast`, so nothing is imported.  Every ``import`` and
``from ... import`` statement counts, wherever it sits (module level, function body,
``if TYPE_CHECKING`` block), because a function-level import still ties the two modules
together: moving one of them breaks the other, and each can only be understood with the other.

Two graphs are reported:

* **modules**: one node per file (a package is its ``__init__.py``).  Importing ``a.b.c`` also
  runs ``a/__init__.py`` and ``a/b/__init__.py``, so those are edges too, except for the packages
  that contain the importing module (they are already being imported when it runs).
* **layers**: one node per first-level part of a top package (``orchestrator.post``,
  ``orchestrator.physics``, ``orchestrator.api``, ...).  A circle here means two layers each use
  the other, even when no single pair of files forms a circle.

Each circle is one strongly connected component (Tarjan), printed with one shortest cycle
through it as an example and the import statements (file:line) that make that cycle.
"""
from __future__ import annotations

import ast
import sys
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

#: The packages scanned, relative to the repository root.
PACKAGES = ("orchestrator", "jkr_kernel")
ROOT = Path(__file__).resolve().parent.parent


@dataclass
class ImportGraph:
    """Directed import graph: ``edges[a]`` are the modules ``a`` imports; ``where[(a, b)]`` the
    ``file:line`` of the statements behind each edge."""

    edges: dict[str, set[str]] = field(default_factory=dict)
    where: dict[tuple[str, str], list[str]] = field(default_factory=dict)

    def add(self, src: str, dst: str, place: str) -> None:
        """Record that ``src`` imports ``dst`` at ``place``."""
        if src == dst:
            return
        self.edges.setdefault(src, set()).add(dst)
        self.edges.setdefault(dst, set())
        places = self.where.setdefault((src, dst), [])
        if place not in places:
            places.append(place)


def module_files(root: Path = ROOT, packages: tuple[str, ...] = PACKAGES) -> dict[str, Path]:
    """Dotted module name -> source file, for every ``.py`` file of ``packages``."""
    out: dict[str, Path] = {}
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def _absolute(module: str, is_package: bool, level: int, name: str | None) -> str:
    """The absolute dotted name of a (possibly relative) ``from`` import's module."""
    if level == 0:
        return name or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join([*base, name] if name else base)


def _targets(node: ast.AST, module: str, is_package: bool, known: set[str]) -> list[str]:
    """Known modules named by one import statement (a ``from x import y`` names ``x.y`` when
    that is a module, else ``x``)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    assert isinstance(node, ast.ImportFrom)
    base = _absolute(module, is_package, node.level, node.module)
    subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in known]
    return subs if len(subs) == len(node.names) else [*subs, base]


def _with_parents(target: str, importer: str, known: set[str]) -> list[str]:
    """``target`` and the packages above it that it runs, less those holding ``importer``."""
    parts = target.split(".")
    mine = importer.split(".")
    out = []
    for k in range(1, len(parts) + 1):
        name = ".".join(parts[:k])
        if name in known and parts[:k] != mine[:k]:
            out.append(name)
    return out


def build_graph(files: dict[str, Path] | None = None, root: Path = ROOT) -> ImportGraph:
    """The module graph of ``files`` (default: :func:`module_files`); imports of modules outside
    them are ignored."""
    files = module_files(root) if files is None else files
    known = set(files)
    graph = ImportGraph()
    for module, path in files.items():
        graph.edges.setdefault(module, set())
        is_package = path.name == "__init__.py"
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            place = f"{path.relative_to(root)}:{node.lineno}"
            for target in _targets(node, module, is_package, known):
                for dst in _with_parents(target, module, known):
                    graph.add(module, dst, place)
    return graph


def layer_of(module: str) -> str:
    """The layer of a module: its top package and the first part below it."""
    return ".".join(module.split(".")[:2])


def layer_graph(graph: ImportGraph) -> ImportGraph:
    """``graph`` with modules merged into their layers (:func:`layer_of`)."""
    out = ImportGraph()
    for src, dsts in graph.edges.items():
        out.edges.setdefault(layer_of(src), set())
        for dst in dsts:
            for place in graph.where[(src, dst)]:
                out.add(layer_of(src), layer_of(dst), place)
    return out


def strongly_connected(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan, iterative), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    comps: list[list[str]] = []
    counter = 0
    for start in sorted(edges):
        if start in index:
            continue
        work = [(start, iter(sorted(edges[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, it = work[-1]
            nxt = next(it, None)
            if nxt is not None:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(edges.get(nxt, ())))))
                elif nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    top = stack.pop()
                    on_stack.discard(top)
                    comp.append(top)
                    if top == node:
                        break
                if len(comp) > 1:
                    comps.append(sorted(comp))
    return sorted(comps)


def shortest_cycle(edges: dict[str, set[str]], component: list[str]) -> list[str]:
    """One shortest cycle through the component's first node, as ``[a, b, ..., a]``."""
    start, inside = component[0], set(component)
    prev: dict[str, str] = {}
    queue = deque([start])
    while queue:
        node = queue.popleft()
        for nxt in sorted(edges[node] & inside):
            if nxt == start:
                path = [node]
                while path[-1] != start:
                    path.append(prev[path[-1]])
                return [*reversed(path), start]
            if nxt not in prev:
                prev[nxt] = node
                queue.append(nxt)
    raise ValueError(f"no cycle through {start}")


def cycles(graph: ImportGraph) -> list[list[str]]:
    """One example cycle per strongly connected component of ``graph``."""
    return [shortest_cycle(graph.edges, comp) for comp in strongly_connected(graph.edges)]


def describe(graph: ImportGraph, cycle: list[str]) -> str:
    """A cycle and the statements behind each of its edges."""
    lines = ["  " + " -> ".join(cycle)]
    for a, b in zip(cycle, cycle[1:]):
        lines.append(f"    {a} -> {b}: {', '.join(graph.where[(a, b)])}")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    """Print the circles; exit status 1 when there are any."""
    modules = build_graph()
    reports = [("module", modules)]
    if "--modules" not in argv:
        reports.append(("layer", layer_graph(modules)))
    found = 0
    for label, graph in reports:
        comps = strongly_connected(graph.edges)
        print(f"{len(comps)} {label} circle(s)")
        for comp in comps:
            print(f"- {len(comp)} {label}s: {', '.join(comp)}")
            print(describe(graph, shortest_cycle(graph.edges, comp)))
        found += len(comps)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
