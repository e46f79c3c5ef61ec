"""Finished work survives upgrades: case ids come from the canonical scene, in which fields
added after the id schema are left out while they hold their default.

``tests/data/runroot_v1`` is a run root written by orchestrator 1f593c3 (before this rule):
``pair-quartz`` and ``drop-quartz`` run alone and the ``pair-two-step`` campaign, trimmed to
each case's ``result.json`` and ``scene.toml`` (``@RUNROOT@`` stands for the folder), plus
``ids_v1.json``, the ids that code gave every bundled preset and every campaign case.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from pydantic import Field

from orchestrator import api
from orchestrator.api import _prepare, case_id_of
from orchestrator.campaign import run_campaign
from orchestrator.campaign.spec import load_campaign
from orchestrator.plan import make_plan
from orchestrator.rundir import case_id
from orchestrator.scene import model as scene_model
from orchestrator.scene.canonical import baseline, canonical_scene, field_paths
from orchestrator.scene.loader import load_scene
from orchestrator.scene.validate import scene_to_dict

FIXTURE = Path(__file__).with_name("data") / "runroot_v1"
IDS_V1 = json.loads((FIXTURE / "ids_v1.json").read_text())


@pytest.fixture()
def old_root(tmp_path) -> Path:
    root = tmp_path / "runs"
    shutil.copytree(FIXTURE, root)
    for path in root.rglob("*"):
        if path.is_file() and path.suffix in (".json", ".csv"):
            path.write_text(path.read_text().replace("@RUNROOT@", str(root)))
    return root


def _files(root: Path) -> dict[str, set[str]]:
    return {str(d.relative_to(root)): {p.name for p in d.iterdir() if p.name != ".lock"}
            for d in root.glob("*/*") if (d / "result.json").exists()}


#: Ids that changed on purpose since the fixture was written, and why.
CHANGED_ON_PURPOSE = {
    "dust-bpca-collision:jkr": "aggregate set-up 2: new generators, bonds at JKR equilibrium",
    "dust-bpca-collision:liggghts": "aggregate set-up 2 (the id of a scene LIGGGHTS refuses)",
}


@pytest.mark.parametrize("key", sorted(IDS_V1["presets"]))
def test_every_preset_keeps_its_id(key):
    name, engine = key.split(":")
    _, _, cid = _prepare(name, None, engine)
    if key in CHANGED_ON_PURPOSE:
        assert cid != IDS_V1["presets"][key], f"{key}: {CHANGED_ON_PURPOSE[key]}"
    else:
        assert cid == IDS_V1["presets"][key]


def test_campaign_cases_keep_their_ids():
    """Every case keeps its id except the dust-aggregate cases (aggregate set-up 2, above):
    those get new ids, and nothing else does."""
    for name, ids in IDS_V1["campaigns"].items():
        cases = [c for c in load_campaign(name).expand() if c.case_id]
        dust = [c.case_id for c in cases if (c.scene or {}).get("kind") == "aggregate"]
        kept = sorted(c.case_id for c in cases if c.case_id not in dust)
        assert set(kept) <= set(ids) and not set(dust) & set(ids), name
        if not dust:
            assert kept == ids, name


def test_old_run_root_is_reused_by_run_and_campaign(old_root):
    before = _files(old_root)
    for preset in ("pair-quartz", "drop-quartz"):
        res = api.run(preset, old_root)
        assert res.reused and res.ok, preset
    table = run_campaign("pair-two-step", old_root, progress=False)
    assert list(table["status"]) == ["finished"] * 6
    assert table["reused"].all()
    # nothing ran: no deck, log or dump appeared in any case directory
    assert _files(old_root) == before


def test_baseline_lists_exactly_the_fields_of_today():
    for cls in (scene_model.BedScene, scene_model.PairScene, scene_model.ImpactScene,
                scene_model.PenetrationScene, scene_model.HornScene,
                scene_model.AggregateScene, scene_model.DropScene):
        kind = cls.model_fields["kind"].annotation.__args__[0]
        listed = {p.split(" ", 1)[1] for p in baseline() if p.startswith(kind + " ")}
        assert listed <= set(field_paths(cls)), kind


class _PairSetupPlus(scene_model.PairSetup):
    spin: float = Field(default=0.0, ge=0, description="a field added later, rad/s")


class _Extra(scene_model._Strict):
    knob: int = 3


class _PairScenePlus(scene_model.PairScene):
    pair: _PairSetupPlus
    extra: _Extra = Field(default_factory=_Extra)
    note: str | None = None


class _BedScenePlus(scene_model.BedScene):
    extra: _Extra = Field(default_factory=_Extra)


def test_a_new_defaulted_field_changes_no_id():
    for preset, plus in (("pair-quartz", _PairScenePlus), ("bed-quick", _BedScenePlus),
                         ("dust-sticking", _PairScenePlus)):
        sc = load_scene(preset)
        upgraded = plus.model_validate(scene_to_dict(sc))
        assert "extra" in scene_to_dict(upgraded)  # the full dump would change the id
        # today's scene is its full dump less the fields added since schema 1 at their default
        # (contact.breaking, "displacement")
        full = scene_to_dict(sc)
        assert full["contact"].pop("breaking") == "displacement"
        assert canonical_scene(upgraded) == canonical_scene(sc) == full
        engine = make_plan(sc).engine
        assert case_id(canonical_scene(upgraded), engine) == case_id_of(sc, make_plan(sc))


def test_a_new_field_off_its_default_changes_the_id():
    sc = load_scene("pair-quartz")
    data = scene_to_dict(sc)
    base = case_id(canonical_scene(_PairScenePlus.model_validate(data)), "liggghts")
    spun = _PairScenePlus.model_validate({**data, "pair": {**data["pair"], "spin": 2.0}})
    knob = _PairScenePlus.model_validate({**data, "extra": {"knob": 4}})
    assert canonical_scene(spun)["pair"]["spin"] == 2.0
    assert canonical_scene(knob)["extra"] == {"knob": 4}
    ids = {base, case_id(canonical_scene(spun), "liggghts"),
           case_id(canonical_scene(knob), "liggghts")}
    assert len(ids) == 3


def test_load_controlled_breaking_changes_the_id_and_the_default_does_not():
    sc = load_scene("dust-sticking")
    load = load_scene("dust-sticking", ["contact.breaking=load"])
    explicit = load_scene("dust-sticking", ["contact.breaking=displacement"])
    assert "breaking" not in canonical_scene(sc)["contact"]
    assert canonical_scene(load)["contact"]["breaking"] == "load"
    assert case_id_of(explicit, make_plan(explicit)) == case_id_of(sc, make_plan(sc)) \
        == IDS_V1["presets"]["dust-sticking:jkr"]
    assert case_id_of(load, make_plan(load)) != case_id_of(sc, make_plan(sc))


def test_schema_one_fields_stay_hashed_at_their_default():
    # an explicitly given default and an omitted one are the same scene, and old fields at
    # their default remain in the canonical form (so old ids are unchanged)
    sc = load_scene("pair-quartz")
    explicit = load_scene("pair-quartz", ["pair.gap=0.05"])
    assert canonical_scene(sc) == canonical_scene(explicit)
    assert canonical_scene(sc)["pair"]["gap"] == 0.05
