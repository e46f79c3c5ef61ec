"""A bed named by a relative path resolves from the folder of the file that names it (the scene
file, or the campaign file for what a campaign sets), not from the current directory; absolute
paths and preset names work as before, and the path string (not where it resolved) enters
the case id, so finished cases keep their ids."""
from __future__ import annotations

from pathlib import Path

import pytest
import tomli_w

from orchestrator.api import case_id_of
from orchestrator.campaign.spec import load_campaign
from orchestrator.errors import SceneError
from orchestrator.plan import make_plan
from orchestrator.scene.loader import dump_scene_toml, load_scene, scene_data
from orchestrator.scene.validate import load_dependencies


def _write(path: Path, data: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(tomli_w.dumps(data))
    return path


@pytest.fixture()
def folders(tmp_path, monkeypatch):
    """``scenes/impact.toml`` naming ``beds/bed.toml`` (relative to ``scenes/``), and a
    current directory elsewhere that holds no ``beds/`` folder."""
    scenes = tmp_path / "scenes"
    bed, _ = scene_data("bed-impact-quick")
    bed["name"] = "my-bed"
    _write(scenes / "beds" / "bed.toml", bed)
    impact, _ = scene_data("impact-quick")
    impact["bed"]["scene"] = "beds/bed.toml"
    _write(scenes / "impact.toml", impact)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    return scenes, impact


def test_a_relative_bed_resolves_from_the_scene_files_folder(folders):
    scenes, _ = folders
    sc = load_scene(scenes / "impact.toml")
    assert load_dependencies(sc)["bed"].name == "my-bed"
    assert make_plan(sc).dependencies["bed"].name == "my-bed"
    assert 'scene = "beds/bed.toml"' in dump_scene_toml(sc)   # kept as written
    again = load_scene(sc)                                      # a validated scene keeps it
    assert load_dependencies(again)["bed"].name == "my-bed"


def test_the_case_id_is_that_of_the_path_as_written(folders, monkeypatch):
    scenes, impact = folders
    sc = load_scene(scenes / "impact.toml")
    new_id = case_id_of(sc, make_plan(sc))
    monkeypatch.chdir(scenes)        # how the same scene resolved before: from the cwd
    old = load_scene(impact)
    assert case_id_of(old, make_plan(old)) == new_id


def test_absolute_paths_presets_and_dicts(folders, tmp_path):
    scenes, impact = folders
    absolute = dict(impact, bed=dict(impact["bed"], scene=str(scenes / "beds" / "bed.toml")))
    assert load_dependencies(load_scene(absolute))["bed"].name == "my-bed"
    preset = dict(impact, bed=dict(impact["bed"], scene="bed-impact-quick"))
    _write(tmp_path / "other" / "impact.toml", preset)
    assert load_dependencies(load_scene(tmp_path / "other" / "impact.toml"))["bed"].name == \
        "bed-impact-quick"
    with pytest.raises(SceneError) as err:          # a dict's relative path: from the cwd
        load_scene(impact)
    assert err.value.problems[0][0].startswith("bed.scene")
    assert load_dependencies(load_scene(impact, base_dir=scenes))["bed"].name == "my-bed"


def test_a_path_set_on_the_command_line_resolves_from_the_cwd(folders, tmp_path):
    scenes, _ = folders
    _write(Path.cwd() / "here.toml", dict(scene_data(scenes / "beds" / "bed.toml")[0],
                                           name="bed-here"))
    sc = load_scene(scenes / "impact.toml", ["bed.scene=here.toml"])
    assert load_dependencies(sc)["bed"].name == "bed-here"


def test_campaigns_resolve_from_the_file_that_names_the_path(folders, tmp_path):
    scenes, impact = folders
    # the scene file names the bed: from the scene file's folder
    camp = tmp_path / "camp"
    camp.mkdir()
    (camp / "a.toml").write_text(f'name = "a"\nscene = "{scenes / "impact.toml"}"\n'
                                 '[grid]\n"projectile.speed" = [50.0, 60.0]\n')
    cases = load_campaign(camp / "a.toml").expand()
    assert all(c.case_id for c in cases) and len(cases) == 2
    assert {c.scene_dir for c in cases} == {str(scenes)}
    # the campaign sets the path: from the campaign file's folder
    _write(camp / "beds" / "other.toml", dict(scene_data(scenes / "beds" / "bed.toml")[0],
                                              name="camp-bed"))
    (camp / "b.toml").write_text('name = "b"\nscene = "impact-quick"\n'
                                 '[set]\n"bed.scene" = "beds/other.toml"\n')
    (case,) = load_campaign(camp / "b.toml").expand()
    assert case.scene_dir == str(camp)
    sc = load_scene(case.scene, base_dir=case.scene_dir)
    assert load_dependencies(sc)["bed"].name == "camp-bed"


def test_a_folder_named_like_a_preset_does_not_hide_it(tmp_path, monkeypatch):
    """The run root holds a folder per scene name (``runs/bed-quick/``): a campaign file kept
    there, or a command run from there, still means the preset by that name."""
    (tmp_path / "impact-quick").mkdir()
    (tmp_path / "bed-impact-quick").mkdir()
    (tmp_path / "camp.toml").write_text('name = "c"\nscene = "impact-quick"\n'
                                        '[grid]\n"projectile.speed" = [50.0]\n')
    (case,) = load_campaign(tmp_path / "camp.toml").expand()
    assert load_scene(case.scene, base_dir=case.scene_dir).name == "impact-quick"
    monkeypatch.chdir(tmp_path)
    sc = load_scene("impact-quick")
    assert sc.name == "impact-quick"
    assert load_dependencies(sc)["bed"].name == "bed-impact-quick"
