"""The ``sticking_threshold`` observable: registered for JKR pairs, its exact
value the model's energy balance, and usable in a small dt sweep of ``dust-sticking``."""
from __future__ import annotations

import pytest

from conftest import PAIR
from orchestrator.accuracy import format_table, get_observable, recommend, run_sweep
from orchestrator.accuracy.sweep import AccuracyError
from orchestrator.scene import load_scene

V_MODEL = 5.954548  # m/s: (1/2) m* v^2 = 0.9355 F_c delta_c, 0.1 um ice


def test_sticking_threshold_is_registered_for_jkr_pairs_with_the_energy_balance():
    obs = get_observable("sticking_threshold")
    assert (obs.metric, obs.unit, obs.error) == ("sticking_speed_m_s", "m/s", "relative")
    assert obs.applies_to("pair", "jkr") and not obs.applies_to("pair", "liggghts")
    assert not obs.applies_to("aggregate", "jkr")
    scene = load_scene("dust-sticking")
    assert obs.exact(scene) == pytest.approx(V_MODEL, rel=1e-6, abs=0)  # V_MODEL has 7 digits
    damped = load_scene("dust-sticking", ['effects=["adhesion", "rolling", "normal_damping"]',
                                          "contact.normal_damping=0.1"])
    assert obs.exact(damped) is None  # damping raises the threshold: no exact value
    with pytest.raises(AccuracyError, match="not produced by 'pair' scenes on 'liggghts'"):
        run_sweep(dict(PAIR), "dt", ["sticking_threshold"], values=[0.05])


def test_tiny_dt_sweep_of_the_sticking_threshold(tmp_path):
    sw = run_sweep("dust-sticking", "dt", ["sticking_threshold"], values=[0.05, 0.02],
                   root=tmp_path, overrides=["sticking.tolerance=1e-5"])
    assert [v.status for v in sw.variants] == ["finished", "finished"]
    ref, coarse = sw.variants
    # O(dt^2): -1.2e-5 at 0.02 t_c (test_sticking.py), bisection to 1e-5; 1e-4
    assert ref.value == 0.02 and ref.values["sticking_threshold"] == pytest.approx(V_MODEL, rel=1e-4, abs=0)
    # touching aligned half a step before a force evaluation: O(dt^2), 4.6e-5 at 0.05 t_c
    assert coarse.errors["sticking_threshold"] < 2e-4
    assert all(v.exact_errors["sticking_threshold"] < 2e-4 for v in sw.variants)
    assert coarse.steps < ref.steps
    assert recommend(sw, {"sticking_threshold": 0.01}) is coarse
    assert "sticking_threshold [m/s]" in format_table(sw)
