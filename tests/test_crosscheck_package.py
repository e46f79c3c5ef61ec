"""The cross-check package: no preset read at import, public names only, the pile as an
ordinary ``pile`` scene (its deck from the scene), and its run directories through
``api.run`` (result.json, the case lock, reuse, failures; a tiny kernel run)."""
from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

from orchestrator.crosscheck import PILE_CASES, case_names, pile_run
from orchestrator.crosscheck.pile import PileSpec, pile_scene
from orchestrator.engines.base import get_engine
from orchestrator.engines.kernel import KernelEngine
from orchestrator.errors import RunFailedError
from orchestrator.physics.gravity import gravity_vector
from orchestrator.kinds.pile import lattice_positions
from orchestrator.plan import make_plan
from orchestrator.rundir import read_result
from orchestrator.scene.loader import load_scene

PACKAGE = Path(__file__).resolve().parent.parent / "orchestrator" / "crosscheck"


def test_importing_the_package_reads_no_preset(monkeypatch):
    import orchestrator.crosscheck.pair as pair
    import orchestrator.scene.loader as loader

    def refuse(*args, **kwargs):
        raise AssertionError("a preset was read at import time")

    monkeypatch.setattr(loader, "scene_data", refuse)
    importlib.reload(pair)           # runs the module's top level with the refusing reader
    monkeypatch.undo()
    importlib.reload(pair)
    assert pair.PAIR_CASES["wall"].scene()["kind"] == "drop"
    assert case_names()[-2:] == ["pile-300", "pile-1000"]


def test_the_package_uses_no_private_name_of_another_module():
    found = []
    for path in sorted(PACKAGE.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level != 1:   # outside the package
                found += [f"{path.name}: {node.module}.{a.name}" for a in node.names
                          if a.name.startswith("_")]
            if isinstance(node, ast.Attribute) and node.attr.startswith("_") \
                    and not node.attr.startswith("__") and isinstance(node.value, ast.Name) \
                    and node.value.id not in {"self", "cls"}:
                found.append(f"{path.name}: {node.value.id}.{node.attr}")
    assert not found


def test_the_pile_deck_takes_boundary_walls_and_gravity_from_its_scene():
    scene = load_scene(pile_scene(PileSpec(count=50, box_diameters=4)))
    assert scene.kind == "pile"
    files = get_engine("liggghts").input_files(make_plan(scene, "liggghts"), "deck-test")
    deck, data = files["in.deck"], files["pile.data"]
    c = scene.container
    assert f"boundary {c.boundary}\n" in deck and c.boundary == "f f fm"
    assert deck.count("wall/gran") == 5            # floor and the four side walls
    assert "fix gravity all gravity 9.81 vector 0.0 0.0 -1.0\n" in deck
    assert gravity_vector(scene).tolist() == [0.0, 0.0, -9.81]
    assert lattice_positions(scene).shape == (50, 3) and "50 atoms" in data


def _tiny(seed: int = 1) -> PileSpec:
    return PileSpec(count=50, box_diameters=4, duration=0.01, seed=seed)


def test_a_pile_run_has_a_case_directory_and_a_finished_one_is_reused(tmp_path):
    first = pile_run.run_pile_case(_tiny(), "jkr", tmp_path)
    directory = tmp_path / "crosscheck-pile-50-s1" / first.case_id
    assert first.run_dir == str(directory) and first.ok and not first.reused
    stored = read_result(directory)
    assert stored["status"] == "finished" and stored["engine"] == "jkr"
    assert stored["steps"] == first.steps > 0 and (directory / "scene.toml").exists()
    assert (directory / "final.dump").exists() and "porosity" in stored["metrics"]
    again = pile_run.run_pile_case(_tiny(), "jkr", tmp_path)
    assert again.reused and again.case_id == first.case_id
    other = pile_run.run_pile_case(_tiny(seed=2), "jkr", tmp_path)
    assert other.case_id != first.case_id and not other.reused


def test_a_failed_pile_run_is_recorded_and_run_again(tmp_path, monkeypatch):
    def boom(self, plan, directory, **kwargs):
        raise RunFailedError("engine fell over")

    monkeypatch.setattr(KernelEngine, "execute", boom)
    with pytest.raises(RunFailedError, match="fell over"):
        pile_run.run_pile_case(_tiny(), "jkr", tmp_path)
    (directory,) = (tmp_path / "crosscheck-pile-50-s1").iterdir()
    stored = read_result(directory)
    assert stored["status"] == "failed" and "engine fell over" in stored["error"]["message"]
    monkeypatch.undo()
    again = pile_run.run_pile_case(_tiny(), "jkr", tmp_path)
    assert again.status == "finished" and again.run_dir == str(directory)


def test_pile_cases_keep_their_set_ups():
    assert {n: (s.count, s.box_diameters, s.duration) for n, (s, _) in PILE_CASES.items()} == \
        {"pile-300": (300, 6, 0.4), "pile-1000": (1000, 7, 0.5)}
