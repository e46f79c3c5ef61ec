"""The length of every function in the project's packages, read from the source (AST).

A function's length is its lines from ``def`` to its last line (decorators left out, the
docstring counted).  ``python tests/architecture/function_length.py`` prints the longest.
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("orchestrator", "jkr_kernel")
#: The longest function the project's standards allow, lines.
MAX_LINES = 120


def function_lengths(root: Path = ROOT, packages: tuple[str, ...] = PACKAGES
                     ) -> list[tuple[int, str]]:
    """``(lines, "path::name")`` of every function and method, longest first."""
    rows = []
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    rows.append((node.end_lineno - node.lineno + 1,
                                 f"{path.relative_to(root)}::{node.name}"))
    return sorted(rows, reverse=True)


if __name__ == "__main__":
    lengths = function_lengths()
    for lines, name in lengths[:5]:
        print(f"{lines:5d}  {name}")
    print(f"functions over {MAX_LINES} lines: {sum(1 for n, _ in lengths if n > MAX_LINES)}")
