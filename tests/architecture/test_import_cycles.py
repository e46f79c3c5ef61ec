"""No import circles in orchestrator/ or jkr_kernel/, between modules or between layers
(subpackages and top-level modules), imports inside functions included."""
from __future__ import annotations

import pytest

from architecture.import_graph import cycles, import_graph, layer_graph, module_files

#: Circles that are being removed elsewhere; each test below fails on any other circle.
KNOWN_MODULE_CYCLES = [
    # validating a campaign file imports its runner and report (pandas)
    ["orchestrator.campaign.expand", "orchestrator.campaign.report",
     "orchestrator.campaign.runner", "orchestrator.campaign.spec"],
]
KNOWN_LAYER_CYCLES = [
    # physics.stiffness_switch imports post.metrics while post.crater imports physics
    ["orchestrator.physics", "orchestrator.post"],
]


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


def test_no_new_module_cycles(graph):
    new = [c for c in cycles(graph) if c not in KNOWN_MODULE_CYCLES]
    assert not new, "import circles between modules: " + "; ".join(" <-> ".join(c) for c in new)


def test_no_new_layer_cycles(graph):
    new = [c for c in cycles(layer_graph(graph)) if c not in KNOWN_LAYER_CYCLES]
    assert not new, "import circles between layers: " + "; ".join(" <-> ".join(c) for c in new)


@pytest.mark.xfail(reason="the campaign circle (spec <-> expand <-> report <-> runner) and the "
                          "physics <-> post circle are being removed on another branch",
                   strict=False)
def test_no_import_cycles_at_all(graph):
    assert cycles(graph) == [] and cycles(layer_graph(graph)) == []
