"""Every bundled campaign loads and expands, with the number of cases its definition implies.

The expected count is read from the TOML independently of the expander: per step, the product
of its ``grid`` list lengths, times the common length of its ``zip`` lists, times
``random.samples``, times the number of cases of every earlier step its placeholders
(``${steps.NAME...}``) refer to. Cases without such a dependency are resolved at expansion
(scene and case id known), the others wait for their upstream cases.
"""
from __future__ import annotations

import math
import re
import tomllib

import pytest

from orchestrator.campaign import load_campaign
from orchestrator.campaign.spec import campaign_preset_names, campaign_preset_path

PRESETS = campaign_preset_names()
_PLACEHOLDER = re.compile(r"\$\{steps\.([A-Za-z0-9_-]+)\.")


def _steps(data: dict) -> list[dict]:
    """The steps of a campaign definition (a single-step campaign is its own step 'main')."""
    return data["steps"] if "steps" in data else [dict(data, name="main")]


def _own_count(step: dict) -> int:
    n = math.prod(len(v) for v in step.get("grid", {}).values())
    zips = {len(v) for v in step.get("zip", {}).values()}
    assert len(zips) <= 1, f"zip lists of unequal length in step {step['name']}"
    n *= zips.pop() if zips else 1
    n *= step.get("random", {}).get("samples", 1)
    return n


def _depends_on(step: dict) -> set[str]:
    return set(_PLACEHOLDER.findall(repr(step.get("set", {}))))


def expected_cases(data: dict) -> dict[str, tuple[int, int, bool]]:
    """step name -> (number of cases, of its own variations, resolved at expansion)."""
    out: dict[str, tuple[int, int, bool]] = {}
    for step in _steps(data):
        ups = _depends_on(step)
        own = _own_count(step)
        out[step["name"]] = (own * math.prod(out[u][0] for u in ups), own, not ups)
    return out


def test_the_bundled_campaigns_are_all_found():
    assert len(PRESETS) >= 9 and "demo" in PRESETS


@pytest.mark.parametrize("name", PRESETS)
def test_bundled_campaign_loads_and_expands(name):
    data = tomllib.loads(campaign_preset_path(name).read_text())
    camp = load_campaign(name)
    assert camp.name == data["name"] and camp.description
    cases = camp.expand()
    expect = expected_cases(data)
    assert [s.name for s in camp.steps] == list(expect)
    for step, (n, own, resolved) in expect.items():
        mine = [c for c in cases if c.step == step]
        assert len(mine) == n, (step, len(mine), n)
        # each of the step's own variations once per combination of upstream cases
        assert sorted(c.index for c in mine) == sorted(list(range(own)) * (n // own))
        assert all(c.resolved == resolved for c in mine), step
        for c in mine:
            # only declared fields vary, and a resolved case is a complete scene of its kind
            varied = set(_steps_by_name(data)[step].get("grid", {})) \
                | set(_steps_by_name(data)[step].get("zip", {})) \
                | set(_steps_by_name(data)[step].get("set", {}))
            assert set(c.params) <= varied, (c.key, c.params)
            if resolved:
                assert c.scene is not None and c.scene["name"] == c.scene_name
    keys = [c.key for c in cases]
    assert len(set(keys)) == len(keys)
    ids = [c.case_id for c in cases if c.resolved]
    assert len(set(ids)) == len(ids)                  # no two cases run the same scene


def _steps_by_name(data: dict) -> dict[str, dict]:
    return {s["name"]: s for s in _steps(data)}
