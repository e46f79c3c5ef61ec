"""Campaign definitions and expansion: counts, determinism, duplicates, clear errors (no runs)."""
from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import PAIR, SMALL_BED
from orchestrator import api
from orchestrator.campaign import CampaignError, load_campaign, run_campaign
from orchestrator.campaign.executors import check_cores
from orchestrator.campaign.placeholders import PlaceholderError, substitute
from orchestrator.campaign.report import draw_figures, register_figure
from orchestrator.campaign.table import build_table, read_hdf5, write_hdf5

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def tmp_path():
    """A private temporary directory: pytest's numbered ones are pruned by other pytest
    sessions running at the same time, which would delete a campaign under its feet."""
    d = Path(tempfile.mkdtemp(prefix="campaign-test-"))
    yield d
    shutil.rmtree(d, ignore_errors=True)


def pair_campaign(**variations) -> dict:
    return {"name": "t", "scene": copy.deepcopy(PAIR), **variations}


def test_grid_is_the_cartesian_product():
    camp = load_campaign(pair_campaign(grid={"contact.restitution": [0.3, 0.5, 0.7, 0.9],
                                             "pair.speed": [0.5, 2.0]}))
    cases = camp.expand()
    assert len(cases) == 8
    combos = [(c.params["contact.restitution"], c.params["pair.speed"]) for c in cases]
    assert combos == [(e, v) for e in (0.3, 0.5, 0.7, 0.9) for v in (0.5, 2.0)]
    assert all(c.scene["contact"]["restitution"] == c.params["contact.restitution"] for c in cases)
    assert len({c.case_id for c in cases}) == 8


def test_zip_varies_lists_together_and_blocks_multiply():
    camp = load_campaign(pair_campaign(
        zip={"pair.speed": [0.5, 1.0, 2.0], "contact.restitution": [0.9, 0.7, 0.5]},
        grid={"pair.radius": [1e-3, 2e-3]},
        random={"samples": 2, "seed": 3, "fields": {"pair.gap": {"uniform": [0.02, 0.08]}}}))
    cases = camp.expand()
    assert len(cases) == 2 * 3 * 2
    pairs = {(c.params["pair.speed"], c.params["contact.restitution"]) for c in cases}
    assert pairs == {(0.5, 0.9), (1.0, 0.7), (2.0, 0.5)}


def test_random_samples_are_seeded_and_in_bounds():
    spec = {"samples": 6, "seed": 42, "fields": {
        "contact.restitution": {"uniform": [0.3, 0.9]},
        "pair.speed": {"loguniform": [0.1, 10.0]},
        "seed": {"choice": [1, 2, 3]}}}
    a = load_campaign(pair_campaign(random=spec)).expand()
    b = load_campaign(pair_campaign(random=copy.deepcopy(spec))).expand()
    assert [c.case_id for c in a] == [c.case_id for c in b]
    assert len(a) == 6
    for c in a:
        assert 0.3 <= c.params["contact.restitution"] <= 0.9
        assert 0.1 <= c.params["pair.speed"] <= 10.0
        assert c.params["seed"] in (1, 2, 3)
    other = load_campaign(pair_campaign(random={**spec, "seed": 43})).expand()
    assert [c.case_id for c in other] != [c.case_id for c in a]
    # more samples keep the first ones
    more = load_campaign(pair_campaign(random={**spec, "samples": 9})).expand()
    assert [c.case_id for c in more[:6]] == [c.case_id for c in a]


def test_case_ids_are_the_ones_api_run_uses():
    cases = load_campaign(pair_campaign(grid={"contact.restitution": [0.4, 0.6]})).expand()
    for c in cases:
        scene = copy.deepcopy(PAIR)
        scene["contact"]["restitution"] = c.params["contact.restitution"]
        _, _, cid = api._prepare(scene, None, None)
        assert c.case_id == cid


def test_duplicates_collapse():
    camp = load_campaign(pair_campaign(grid={"contact.restitution": [0.5, 0.7, 0.5],
                                             "pair.speed": [1.0, 1]}))
    cases = camp.expand()
    # 6 combinations, 2 scenes: 0.5 twice, and speed 1 (int) validates to the same 1.0
    assert [c.key for c in cases] == ["main:0", "main:2"]
    assert [c.params["contact.restitution"] for c in cases] == [0.5, 0.7]
    # a variation equal to the base scene is the base case
    base = load_campaign(pair_campaign(grid={"contact.restitution": [0.5, 0.5]})).expand()
    assert len(base) == 1


def test_invalid_variation_field_is_named_before_anything_runs(tmp_path):
    camp = pair_campaign(grid={"contact.restitutoin": [0.3, 0.5]})
    with pytest.raises(CampaignError) as info:
        run_campaign(camp, tmp_path, progress=False)
    msg = str(info.value)
    assert 'grid."contact.restitutoin"' in msg and "unknown field" in msg
    assert list(tmp_path.iterdir()) == []  # nothing ran, no folder


def test_invalid_variation_value_names_field_value_and_case():
    with pytest.raises(CampaignError) as info:
        load_campaign(pair_campaign(grid={"contact.restitution": [0.5, 1.5]})).expand()
    (field, value, reason), = info.value.problems
    assert field == 'steps.main.grid."contact.restitution"' and value == 1.5
    assert "less than or equal to 1" in reason and "contact.restitution=1.5" in reason


def test_engine_refusals_come_before_anything_runs():
    bed = copy.deepcopy(SMALL_BED)
    with pytest.raises(CampaignError) as info:
        load_campaign({"name": "t", "scene": bed, "grid": {"container.hi[2]": [0.1, 0.02]}}).expand()
    assert 'grid."container.hi[2]"' in str(info.value)


def test_definition_errors_are_named():
    with pytest.raises(CampaignError, match="unknown key"):
        load_campaign({**pair_campaign(), "gird": {}})
    with pytest.raises(CampaignError, match="same length"):
        load_campaign(pair_campaign(zip={"pair.speed": [1.0, 2.0], "contact.restitution": [0.5]}))
    with pytest.raises(CampaignError, match="more than one"):
        load_campaign(pair_campaign(grid={"pair.speed": [1.0]}, set={"pair.speed": 2.0}))
    with pytest.raises(CampaignError, match="loguniform bounds must be positive"):
        load_campaign(pair_campaign(random={"samples": 2, "seed": 1,
                                            "fields": {"pair.speed": {"loguniform": [0, 1]}}}))
    with pytest.raises(CampaignError, match="neither a TOML file"):
        load_campaign({"name": "t", "scene": "no-such-preset"})
    with pytest.raises(CampaignError, match="unknown figure"):
        load_campaign({**pair_campaign(), "report": {"figures": ["no_such_figure"]}})


def test_placeholders_must_name_earlier_steps():
    steps = [{"name": "a", "scene": PAIR},
             {"name": "b", "scene": PAIR, "set": {"contact.restitution": "${steps.c.metrics.x}"}},
             {"name": "c", "scene": PAIR}]
    with pytest.raises(CampaignError, match="comes later"):
        load_campaign({"name": "t", "steps": steps})
    steps[1]["set"] = {"contact.restitution": "${steps.a.metric.x}"}
    with pytest.raises(CampaignError, match="'metric' is not a field"):
        load_campaign({"name": "t", "steps": steps})


def test_dependent_step_is_checked_before_its_earlier_step_ran():
    steps = [{"name": "a", "scene": PAIR},
             {"name": "b", "scene": PAIR,
              "set": {"contact.restitution": "${steps.a.metrics.restitution_normal}"},
              "grid": {"pair.sped": [1.0]}}]
    with pytest.raises(CampaignError, match=r'steps\.b\.grid\."pair\.sped"'):
        load_campaign({"name": "t", "steps": steps}).expand()
    steps[1]["grid"] = {"pair.speed": [1.0, 2.0]}
    cases = load_campaign({"name": "t", "steps": steps}).expand()
    assert [c.resolved for c in cases] == [True, False, False]
    assert cases[1].upstream == {"a": "a:0"}


def test_placeholder_substitution_keeps_types():
    values = {"steps.a.metrics.e": 0.5, "steps.a.run_dir": "/r/x"}
    data = {"x": "${steps.a.metrics.e}", "y": "${steps.a.run_dir}/bed.restart",
            "z": ["keep", "$${literal}"]}
    out = substitute(data, values.__getitem__)
    assert out == {"x": 0.5, "y": "/r/x/bed.restart", "z": ["keep", "${literal}"]}

    def missing(ref):
        raise PlaceholderError(ref)
    with pytest.raises(PlaceholderError):
        substitute({"x": "${steps.b.case_id}"}, missing)


def test_too_many_ranks_for_the_cores_is_refused(tmp_path):
    cores = os.cpu_count() or 1
    with pytest.raises(CampaignError, match="exceeds the"):
        check_cores(cores, 2)
    with pytest.raises(CampaignError, match="workers x np"):
        run_campaign(pair_campaign(), tmp_path, workers=cores + 1, progress=False)
    assert list(tmp_path.iterdir()) == []
    proc = subprocess.run([sys.executable, "-m", "orchestrator", "campaign", "run",
                           "pair-restitution-sweep", "--workers", str(cores), "--np", "2",
                           "--out", str(tmp_path)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 2 and "exceeds the" in proc.stderr


def test_bundled_campaigns_expand():
    assert len(load_campaign("pair-restitution-sweep").expand()) == 8
    bed = load_campaign("bed-friction").expand()
    assert [c.params["contact.friction"] for c in bed] == [0.0, 0.25, 0.5]
    assert all(c.scene["grains"]["count"] == 2000 for c in bed)
    two = load_campaign("pair-two-step").expand()
    assert [c.step for c in two] == ["first"] * 2 + ["second"] * 4


def test_scene_path_is_relative_to_the_campaign_file(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "pair.toml").write_text(
        'name = "p"\nkind = "pair"\n[pair]\nmaterial = "glass"\nradius = 1e-3\nspeed = 1.0\n'
        '[contact]\nrestitution = 0.5\n')
    (tmp_path / "sub" / "c.toml").write_text(
        'name = "c"\nscene = "pair.toml"\n[zip]\n"pair.speed" = [1.0, 2.0]\n')
    cases = load_campaign(tmp_path / "sub" / "c.toml").expand()
    assert [c.scene["pair"]["material"] for c in cases] == ["glass", "glass"]


def test_hdf5_table_round_trip(tmp_path):
    rows = [{"campaign": "t", "step": "main", "key": "main:0", "case_id": "abc", "scene": "s",
             "contact.restitution": 0.5, "status": "finished", "steps": 10, "reused": False,
             "metric.ok": True, "metric.e": 0.49, "error": None},
            {"campaign": "t", "step": "main", "key": "main:1", "case_id": "def", "scene": "s",
             "contact.restitution": 0.7, "status": "failed", "steps": None, "reused": True,
             "metric.ok": None, "metric.e": float("nan"), "error": "X: y"}]
    df = build_table(rows)
    write_hdf5(df, tmp_path / "r.h5", "t")
    back = read_hdf5(tmp_path / "r.h5")
    assert list(back.columns) == list(df.columns)
    assert back["case_id"].tolist() == ["abc", "def"]
    assert back["reused"].tolist() == [False, True]
    assert back["metric.ok"].tolist() == [True, None]
    assert pd.isna(back["error"][0]) and back["error"][1] == "X: y"
    np.testing.assert_allclose(back["contact.restitution"], [0.5, 0.7])
    assert np.isnan(back["steps"][1]) and back["steps"][0] == 10


def test_figures_are_pluggable(tmp_path):
    seen = {}

    @register_figure("test_only_figure")
    def fig(table, *, scale=1.0):
        from matplotlib.figure import Figure
        seen["rows"], seen["scale"] = len(table), scale
        f = Figure()
        f.add_subplot().plot(table["x"] * scale)
        return f

    table = pd.DataFrame({"x": [1.0, 2.0], "step": ["main"] * 2, "status": ["finished"] * 2,
                          "campaign": ["t"] * 2})
    paths = draw_figures(table, [{"name": "test_only_figure", "scale": 2.0}], tmp_path)
    assert seen == {"rows": 2, "scale": 2.0}
    assert [p.name for p in paths] == ["test_only_figure.png"] and paths[0].stat().st_size > 0
    load_campaign({**pair_campaign(), "report": {"figures": ["test_only_figure"]}})


def test_fields_that_steps_set_differently_become_columns():
    # two steps that differ only in what they `set` (the ice/silicate steps of a growth
    # campaign): without the set field as a column their rows could not be told apart
    camp = load_campaign({"name": "t", "steps": [
        {"name": "slow", "scene": copy.deepcopy(PAIR),
         "set": {"pair.speed": 0.5, "pair.radius": 2.0e-3},
         "grid": {"contact.restitution": [0.5, 0.9]}},
        {"name": "fast", "scene": copy.deepcopy(PAIR),
         "set": {"pair.speed": 2.0, "pair.radius": 2.0e-3},
         "grid": {"contact.restitution": [0.5, 0.9]}}]})
    cases = camp.expand()
    assert [(c.step, c.params) for c in cases] == [
        ("slow", {"contact.restitution": 0.5, "pair.speed": 0.5}),
        ("slow", {"contact.restitution": 0.9, "pair.speed": 0.5}),
        ("fast", {"contact.restitution": 0.5, "pair.speed": 2.0}),
        ("fast", {"contact.restitution": 0.9, "pair.speed": 2.0})]
    # the same radius in every step is no column; the case ids are those of the scenes
    assert len({c.case_id for c in cases}) == 4
    table = build_table([{"step": c.step, **c.params} for c in cases])
    assert "pair.radius" not in table.columns and list(table["pair.speed"]) == [0.5, 0.5, 2.0, 2.0]
