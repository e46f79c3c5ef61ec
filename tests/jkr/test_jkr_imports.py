"""jkr_kernel stands alone: it never imports the orchestrator and its modules import each
other without circles (imports inside functions included)."""
from __future__ import annotations

import ast
from pathlib import Path

import jkr_kernel

PACKAGE = Path(jkr_kernel.__file__).resolve().parent
MODULES = {p.stem: p for p in PACKAGE.glob("*.py")}


def _imports(path: Path) -> tuple[set[str], set[str]]:
    """(package modules imported by ``path``, top-level names of the other imports)."""
    inner: set[str] = set()
    outer: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "jkr_kernel":
                    inner.add(parts[1] if len(parts) > 1 else "__init__")
                else:
                    outer.add(parts[0])
        elif isinstance(node, ast.ImportFrom):
            parts = (node.module or "").split(".")
            if node.level == 0 and parts[0] != "jkr_kernel":
                outer.add(parts[0])
            elif len(parts) > (1 if node.level == 0 else 0) and parts[-1]:
                inner.add(parts[1] if node.level == 0 else parts[0])
            else:    # ``from jkr_kernel import X`` / ``from . import X``
                inner |= {a.name if a.name in MODULES else "__init__" for a in node.names}
    inner.discard(path.stem)
    return inner, outer


def test_never_imports_the_orchestrator():
    for name, path in MODULES.items():
        assert "orchestrator" not in _imports(path)[1], name


def test_no_import_circles():
    graph = {name: _imports(path)[0] for name, path in MODULES.items()}

    def reaches(start: str) -> set[str]:
        seen: set[str] = set()
        todo = list(graph[start])
        while todo:
            m = todo.pop()
            if m not in seen:
                seen.add(m)
                todo += graph.get(m, ())
        return seen

    circles = sorted(name for name in graph if name in reaches(name))
    assert circles == []
