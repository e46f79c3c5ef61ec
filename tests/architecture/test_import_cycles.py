"""No import circles in orchestrator/ or jkr_kernel/, between modules or between layers
(subpackages and top-level modules), imports inside functions included."""
from __future__ import annotations

import pytest

from architecture.import_graph import cycles, import_graph, layer_graph, module_files

@pytest.fixture(scope="module")
def graph():
    return import_graph()


def test_graph_sees_function_level_imports_and_skips_type_checking(tmp_path):
    pkg = tmp_path / "orchestrator"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from . import b\n")
    (pkg / "b.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                              "    from .c import X\nfrom .a import f\n")
    (pkg / "c.py").write_text("from orchestrator import b\n")
    g = import_graph(module_files(tmp_path, ("orchestrator",)))
    assert g["orchestrator.a"] == {"orchestrator.b"}
    assert g["orchestrator.b"] == {"orchestrator.a"}
    assert g["orchestrator.c"] == {"orchestrator.b"}
    assert cycles(g) == [["orchestrator.a", "orchestrator.b"]]


def test_no_module_cycles(graph):
    found = cycles(graph)
    assert not found, "import circles between modules: " + "; ".join(" <-> ".join(c) for c in found)


def test_no_layer_cycles(graph):
    found = cycles(layer_graph(graph))
    assert not found, "import circles between layers: " + "; ".join(" <-> ".join(c) for c in found)
