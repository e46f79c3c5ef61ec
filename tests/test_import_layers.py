"""Import layers: checking a campaign imports neither pandas nor matplotlib, and the bundled
figures resolve lazily (the import circles themselves: ``tests/architecture``)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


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
