"""Import layers: no circles among the campaign modules or between the physics and post layers
(imports inside functions count), and checking a campaign imports neither pandas nor matplotlib.

The scan is ``benchmarks/import_cycles.py`` (``python benchmarks/import_cycles.py`` lists every
remaining circle of ``orchestrator/`` and ``jkr_kernel/``).
"""
from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _scanner():
    spec = importlib.util.spec_from_file_location("import_cycles", ROOT / "benchmarks" / "import_cycles.py")
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    sys.modules.setdefault("import_cycles", mod)   # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


SCAN = _scanner()


@pytest.fixture(scope="module")
def graph():
    return SCAN.build_graph()


def test_the_scan_sees_circles_through_function_level_and_package_imports(tmp_path):
    """A toy package with a circle closed inside a function, and one closed through a package's
    ``__init__``: both are found (so the checks below can fail)."""
    pkg = tmp_path / "toy"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from . import b\n")
    (pkg / "b.py").write_text("def f():\n    from .a import f\n")
    (pkg / "sub" / "x.py").write_text("y = 1\n")
    (pkg / "c.py").write_text("from .sub.x import y\n")
    (pkg / "sub" / "z.py").write_text("import toy.c\n")
    (pkg / "sub" / "__init__.py").write_text("from .x import y\nfrom . import z\n")
    g = SCAN.build_graph(SCAN.module_files(tmp_path, ("toy",)), tmp_path)
    comps = SCAN.strongly_connected(g.edges)
    assert ["toy.a", "toy.b"] in comps
    assert ["toy.c", "toy.sub", "toy.sub.z"] in comps
    assert SCAN.strongly_connected(SCAN.layer_graph(g).edges) == [["toy.a", "toy.b"],
                                                                     ["toy.c", "toy.sub"]]


def test_no_circle_among_the_campaign_modules(graph):
    comps = [c for c in SCAN.strongly_connected(graph.edges)
             if any(m.startswith("orchestrator.campaign") for m in c)]
    assert not comps, "\n".join(SCAN.describe(graph, SCAN.shortest_cycle(graph.edges, c)) for c in comps)


def test_physics_sits_below_post(graph):
    """post uses physics (crater scaling laws); physics never uses post."""
    layers = SCAN.layer_graph(graph)
    assert "orchestrator.physics" in layers.edges["orchestrator.post"]
    assert "orchestrator.post" not in layers.edges["orchestrator.physics"], \
        layers.where[("orchestrator.physics", "orchestrator.post")]
    comps = [c for c in SCAN.strongly_connected(layers.edges)
             if {"orchestrator.physics", "orchestrator.post", "orchestrator.geometry"} & set(c)]
    assert not comps


_CHECK = """
import json, sys
from orchestrator.campaign import load_campaign
camp = load_campaign(sys.argv[1])
cases = camp.expand()
print(json.dumps({"cases": len(cases), "loaded": [m for m in ("pandas", "matplotlib", "h5py")
                                                  if m in sys.modules]}))
"""


@pytest.mark.parametrize("campaign", ["pair-restitution-sweep", "review-fig4-drag"])
def test_checking_a_campaign_imports_no_pandas_or_matplotlib(campaign):
    """Loading a campaign and expanding it into validated cases (what ``campaign expand``
    does) runs in a fresh interpreter without importing pandas, matplotlib or h5py."""
    out = subprocess.run([sys.executable, "-c", _CHECK, campaign], cwd=ROOT, check=True,
                         capture_output=True, text=True, timeout=300)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["cases"] > 0 and res["loaded"] == []


def test_bundled_figures_resolve_to_functions():
    from orchestrator.campaign.figures import BUNDLED, get_figure, known_figures

    assert set(BUNDLED) <= set(known_figures())
    for name, target in BUNDLED.items():
        fn = get_figure(name)
        assert callable(fn) and f"{fn.__module__}:{fn.__name__}" == target
