"""The cross-check package without running an engine: no preset read at import, public names
only, the pile's deck from its scene, and its run directories (result.json, reuse, failures)."""
from __future__ import annotations

import ast
import importlib
from pathlib import Path

import numpy as np
import pytest

from orchestrator.crosscheck import PILE_CASES, case_names, pile_run
from orchestrator.crosscheck.pile import PileRun, PileSpec, initial_positions, pile_inputs
from orchestrator.rundir import read_result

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
    spec = PileSpec(count=50, box_diameters=4)
    inputs = pile_inputs(spec)
    deck, data = pile_run.liggghts_deck(spec, inputs)
    c = inputs.plan.scene.container
    assert f"boundary {c.boundary}\n" in deck and c.boundary == "f f fm"
    assert deck.count("wall/gran") == 5            # floor and the four side walls
    assert inputs.plan.scene.gravity.vector == [0.0, 0.0, -9.81]
    assert inputs.positions.shape == (50, 3) and f"{50} atoms" in data


def _fake_run(spec: PileSpec):
    def run(spec_, inputs, directory, timeout=None):
        t = np.linspace(0.0, spec.duration, 50)
        ke = np.exp(-t / 0.02) * 1e-6
        ke[0] = 1e-9                                 # the peak comes after the first sample
        (directory / pile_run.FINAL_FILE).write_text("")
        return PileRun("jkr", initial_positions(spec), t, ke, 0.5)
    return run


def test_a_pile_run_has_a_case_directory_and_a_finished_one_is_reused(tmp_path, monkeypatch):
    spec = PileSpec(count=50, box_diameters=4, duration=0.1)
    inputs = pile_inputs(spec)
    calls = []
    fake = _fake_run(spec)
    monkeypatch.setitem(pile_run._RUNNERS, "jkr",
                        lambda *a, **k: calls.append(1) or fake(*a, **k))
    first = pile_run.run_pile_case(spec, inputs, "jkr", tmp_path)
    directory = tmp_path / inputs.plan.scene.name / first.case_id
    assert first.run_dir == str(directory) and not first.reused
    stored = read_result(directory)
    assert stored["status"] == "finished" and stored["engine"] == "jkr"
    assert stored["metrics"]["steps"] == first.steps and (directory / "scene.toml").exists()
    again = pile_run.run_pile_case(spec, inputs, "jkr", tmp_path)
    assert again.reused and again.metrics == stored["metrics"] and len(calls) == 1
    other = pile_run.run_pile_case(PileSpec(count=50, box_diameters=4, duration=0.1, seed=2),
                                   pile_inputs(PileSpec(count=50, box_diameters=4, duration=0.1,
                                                        seed=2)), "jkr", tmp_path)
    assert other.case_id != first.case_id and len(calls) == 2


def test_a_failed_pile_run_is_recorded_and_run_again(tmp_path, monkeypatch):
    spec = PileSpec(count=50, box_diameters=4, duration=0.1)
    inputs = pile_inputs(spec)

    def boom(*args, **kwargs):
        raise RuntimeError("engine fell over")

    monkeypatch.setitem(pile_run._RUNNERS, "jkr", boom)
    with pytest.raises(RuntimeError, match="fell over"):
        pile_run.run_pile_case(spec, inputs, "jkr", tmp_path)
    cid = pile_run.pile_case_id(spec, inputs, "jkr")
    stored = read_result(tmp_path / inputs.plan.scene.name / cid)
    assert stored["status"] == "failed" and stored["error"]["message"] == "engine fell over"
    monkeypatch.setitem(pile_run._RUNNERS, "jkr", _fake_run(spec))
    assert pile_run.run_pile_case(spec, inputs, "jkr", tmp_path).status == "finished"


def test_pile_cases_keep_their_set_ups():
    assert {n: (s.count, s.box_diameters, s.duration) for n, (s, _) in PILE_CASES.items()} == \
        {"pile-300": (300, 6, 0.4), "pile-1000": (1000, 7, 0.5)}
