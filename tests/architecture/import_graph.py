"""The import graph of the project's packages, read from the source (AST), and its cycles.

Every ``import`` and ``from ... import`` counts, at module level or inside a function; only
the imports under ``if TYPE_CHECKING:`` do not (they never run).  ``from package import name``
is an edge to the submodule ``package.name`` where that is a module, else to ``package``.
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("orchestrator", "jkr_kernel")


def module_files(root: Path = ROOT, packages: tuple[str, ...] = PACKAGES) -> dict[str, Path]:
    """Dotted module name -> file, for every module of ``packages`` (``__init__`` as the package)."""
    out = {}
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the import nodes inside ``if TYPE_CHECKING:`` blocks."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else \
                test.attr if isinstance(test, ast.Attribute) else None
            if name == "TYPE_CHECKING":
                for sub in node.body:
                    skip.update(id(n) for n in ast.walk(sub))
    return skip


def _resolve(module: str, is_package: bool, level: int, target: str | None) -> str:
    """The absolute name of a (possibly relative) import in ``module``."""
    if level == 0:
        return target or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def import_graph(files: dict[str, Path] | None = None) -> dict[str, set[str]]:
    """Module -> the project modules it imports."""
    files = files if files is not None else module_files()
    graph: dict[str, set[str]] = {m: set() for m in files}
    for module, path in files.items():
        tree = ast.parse(path.read_text(), str(path))
        skip = _type_checking_nodes(tree)
        is_package = path.name == "__init__.py"
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(module, is_package, node.level, node.module)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in files else base
                           for a in node.names]
            else:
                continue
            graph[module].update(t for t in targets if t in files and t != module)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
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

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def layer_of(module: str) -> str:
    """The layer a module belongs to: its subpackage (``orchestrator.engines``), or the module
    itself for the package's top-level modules (``orchestrator.plan``) and the root."""
    parts = module.split(".")
    return ".".join(parts[:2])


def layer_graph(graph: dict[str, set[str]], files: dict[str, Path] | None = None) -> dict[str, set[str]]:
    """The import graph between layers (subpackages and top-level modules); imports of the root
    package (``orchestrator/__init__``, which imports the API) are left out, since every module
    implies it."""
    files = files if files is not None else module_files()
    roots = set(PACKAGES)
    out: dict[str, set[str]] = {}
    for module, targets in graph.items():
        if module in roots:
            continue
        src = layer_of(module)
        out.setdefault(src, set())
        for t in targets:
            if t in roots:
                continue
            dst = layer_of(t)
            out.setdefault(dst, set())
            if dst != src:
                out[src].add(dst)
    return out


if __name__ == "__main__":
    g = import_graph()
    for comp in cycles(g):
        print("modules:", " <-> ".join(comp))
    for comp in cycles(layer_graph(g)):
        print("layers: ", " <-> ".join(comp))
