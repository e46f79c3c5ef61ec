"""The sticking-threshold search of JKR pair scenes: bisection on the head-on
speed on the kernel, its stability checks (bracket shrinking, monotone outcome) and the
validation of the ``[sticking]`` section.

Tolerances.  The model's threshold is the energy balance (1/2) m* v^2 = 0.9355 F_c delta_c
(5.9545 m/s for 0.1 um ice, jkr_kernel/README.md).  With the grains touching half a step
before a force evaluation (the default, ``sticking.align_touching``) the measured error is
O(dt^2): -1.2e-5 at 0.02 t_c, -1.7e-4 at 0.1 t_c; the preset's bisection resolution is 1e-6.
We assert 0.1 %, six times the worst error measured over 0.002-0.1 t_c.  With the scene's
gap (``align_touching = false``) the touching phase varies with the speed and the outcome
flips within 5.913-5.991 m/s at 0.02 t_c (-0.7 % / +0.6 %): there we assert 1 %.
"""
from __future__ import annotations

import copy
import csv
import math

import pytest

from orchestrator import api
from orchestrator.engines.sticking import (Outcome, StickingSearchError, bisect_sticking,
                                           monotonicity_violation, verify_speeds)
from orchestrator.errors import ImpossibleCombinationError, RunFailedError, SceneError
from orchestrator.scene import load_scene

V_MODEL = 5.954548  # m/s, sqrt(2 * 0.9355 F_c delta_c / m*) for 0.1 um ice
V_EQ10 = 7.639881   # m/s, sqrt(2 * 1.54 F_c delta_c / m*) (eq. 10)

STICKING = {
    "name": "sticking-test", "kind": "pair", "effects": ["adhesion", "sliding", "rolling", "twisting"],
    "pair": {"material": "ice", "radius": 1e-7, "speed": 6.0},
    "sticking": {"lo": 4.0, "hi": 8.0, "tolerance": 1e-5},
    "contact": {"model": "jkr"},
}


def _scene(**sections) -> dict:
    s = copy.deepcopy(STICKING)
    for key, value in sections.items():
        if isinstance(value, dict):
            s.setdefault(key, {}).update(value)
        else:
            s[key] = value
    return s


def _rows(res) -> list[dict]:
    with open(res.path / "sticking.csv") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def preset_result(tmp_path_factory):
    return api.run("dust-sticking", tmp_path_factory.mktemp("sticking"))


def test_bisection_converges_to_the_models_energy_balance(preset_result):
    m = preset_result.metrics
    assert preset_result.ok and preset_result.engine == "jkr"
    assert preset_result.dt_over_tau == pytest.approx(0.02, rel=1e-12, abs=0)
    # the constants above carry 7 digits
    assert m["sticking_energy_balance_m_s"] == pytest.approx(V_MODEL, rel=1e-6, abs=0)
    assert m["sticking_eq10_m_s"] == pytest.approx(V_EQ10, rel=1e-6, abs=0)
    assert m["sticking_speed_m_s"] == pytest.approx(V_MODEL, rel=1e-3, abs=0)  # see the docstring
    lo, hi = m["sticking_bracket_m_s"]
    assert lo < m["sticking_speed_m_s"] < hi and m["sticking_relative_half_width"] <= 1e-6
    # 4 m/s wide to a half width of 1e-6 x 5.95 m/s: ceil(log2(4 / 1.19e-5)) = 19 halvings
    assert m["sticking_bisection_steps"] == 19 == sum(r["phase"] == "bisect" for r in _rows(preset_result))
    assert preset_result.steps == sum(int(r["steps"]) for r in _rows(preset_result))


def test_bracket_halves_every_step_and_the_outcome_is_monotone(preset_result):
    m = preset_result.metrics
    widths = m["sticking_bracket_widths_m_s"]
    assert widths[0] == 4.0
    for before, after in zip(widths, widths[1:]):
        assert after == pytest.approx(0.5 * before, rel=1e-12, abs=0)
    rows = _rows(preset_result)
    outcomes = [Outcome(float(r["speed_m_s"]), r["stuck"] == "True", float(r["v_out_m_s"]),
                        int(r["steps"])) for r in rows]
    assert monotonicity_violation(outcomes) is None and m["sticking_monotone"] is True
    assert [r["phase"] for r in rows].count("verify") == 3
    lo, hi = m["sticking_bracket_m_s"]
    for r in rows:  # every bisection step keeps the final bracket inside its own
        if r["phase"] == "bisect":
            assert float(r["lo_m_s"]) <= lo and hi <= float(r["hi_m_s"])
    # a bounced pair leaves at sqrt(v^2 - v_s^2); the break happens up to one step late:
    # measured -0.32 % at this speed (+0.30 % at 6.47, -0.43 % at 8 m/s); 0.6 %
    v = 7.416407864998739
    fast = next(o for o in outcomes if o.speed == pytest.approx(v, rel=1e-12, abs=0))
    assert fast.v_out == pytest.approx(math.sqrt(v * v - V_MODEL**2), rel=6e-3, abs=0)


def test_scene_gap_phase_gives_the_threshold_within_one_percent(tmp_path):
    res = api.run(_scene(sticking={"align_touching": False, "tolerance": 1e-4}), tmp_path)
    # measured -0.36 %; the outcome flips within -0.7 % / +0.6 % of V_MODEL (docstring): 1 %
    assert res.metrics["sticking_speed_m_s"] == pytest.approx(V_MODEL, rel=0.01, abs=0)


def test_non_monotone_outcome_and_bad_brackets_fail():
    def island(v: float) -> Outcome:  # sticks below 5 m/s and again in 6.4-6.5 m/s
        stuck = v < 5.0 or 6.4 < v < 6.5
        return Outcome(v, stuck, 0.0 if stuck else 1.0, 1)

    assert any(6.4 < v < 6.5 for v in verify_speeds(4.0, 8.0, 4.99, 5.01, 3))
    rows: list[dict] = []
    with pytest.raises(StickingSearchError, match="not monotone in speed: stuck at 6.47"):
        bisect_sticking(island, 4.0, 8.0, 1e-3, 60, verify=3, rows=rows)
    assert rows[-1]["phase"] == "verify"  # kept for sticking.csv
    b = bisect_sticking(island, 4.0, 8.0, 1e-3, 60, verify=0)  # no verify: not seen
    assert b.speed == pytest.approx(5.0, rel=1e-3, abs=0)
    with pytest.raises(StickingSearchError, match=r"sticking.lo = 5.5: the grains bounce"):
        bisect_sticking(island, 5.5, 8.0, 1e-3, 60)
    with pytest.raises(StickingSearchError, match=r"sticking.hi = 4.5: the grains stick"):
        bisect_sticking(island, 4.0, 4.5, 1e-3, 60)
    with pytest.raises(StickingSearchError, match=r"sticking.max_steps = 3"):
        bisect_sticking(island, 4.0, 8.0, 1e-3, 3)


def test_a_bracket_that_misses_the_threshold_is_recorded_as_failed(tmp_path):
    with pytest.raises(RunFailedError, match=r"sticking.lo = 7.0: the grains bounce"):
        api.run(_scene(sticking={"lo": 7.0, "hi": 8.0}), tmp_path)
    (case,) = (tmp_path / "sticking-test").iterdir()
    assert '"status": "failed"' in (case / "result.json").read_text()
    assert (case / "sticking.csv").read_text().count(",bracket,") == 2  # lo bounced, hi ran


@pytest.mark.parametrize("mod, field, reason", [
    (dict(sticking={"hi": 3.0}), "sticking.hi", "must be above sticking.lo = 4.0 m/s"),
    (dict(sticking={"lo": -1.0}), "sticking.lo", "greater than 0"),
    (dict(sticking={"tolerance": 0.0}), "sticking.tolerance", "greater than 0"),
    (dict(sticking={"max_steps": 5}), "sticking.max_steps", "takes up to 16 steps"),
    (dict(sticking={"bracket": [4, 8]}), "sticking.bracket", "unknown field"),
    (dict(effects=[], contact={"model": "hertz", "restitution": 0.5}), "sticking.find",
     "needs JKR adhesion"),
    (dict(pair={"impact_parameter": 5e-8}), "pair.impact_parameter", "head-on"),
    (dict(engine="liggghts"), "engine", "LIGGGHTS has no JKR adhesion"),
])
def test_invalid_sticking_fields_are_refused(mod, field, reason):
    with pytest.raises(SceneError) as info:
        load_scene(_scene(**mod))
    err = info.value
    assert field in err.fields, str(err)
    line = next(ln for ln in str(err).splitlines() if ln.strip().startswith(f"{field} = "))
    assert reason in line, line


def test_liggghts_refuses_the_search_and_find_false_runs_a_plain_pair(tmp_path):
    with pytest.raises(ImpossibleCombinationError, match="JKR kernel"):
        api.run(_scene(), tmp_path / "runs", engine="liggghts")
    assert not (tmp_path / "runs").exists()
    plain = api.run(_scene(sticking={"find": False}), tmp_path)
    assert "sticking_speed_m_s" not in plain.metrics and plain.metrics["stuck"] is False
