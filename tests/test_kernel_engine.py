"""The JKR kernel behind the same scene language, run directory and result.json; routing by
physics; the Hertz mode cross-checked against LIGGGHTS on the same scene."""
from __future__ import annotations

import copy

import pytest

from conftest import PAIR, needs_liggghts
from orchestrator import api
from orchestrator.errors import ImpossibleCombinationError
from orchestrator.plan import make_plan
from orchestrator.post.dump_text import DumpReader
from orchestrator.scene import load_scene

DUST_PAIR = {
    "name": "dust-pair-test", "kind": "pair", "effects": ["adhesion", "sliding", "rolling", "twisting"],
    "pair": {"material": "ice", "radius": 1e-7, "speed": 2.0},
    "contact": {"model": "jkr"},
}

AGGREGATES = {
    "name": "agg-test", "kind": "aggregate", "effects": ["adhesion", "sliding", "rolling", "twisting"],
    "aggregates": {"material": "ice", "radius": 1e-7, "structure": "BPCA", "sizes": [40, 40],
                   "speed": 1.0, "duration_crossings": 1.5},
    "contact": {"model": "jkr"},
    "output": {"dump_every": 2000},
}


def test_routing_follows_the_physics():
    assert make_plan(load_scene(DUST_PAIR)).engine == "jkr"
    assert make_plan(load_scene(AGGREGATES)).engine == "jkr"
    assert make_plan(load_scene(PAIR)).engine == "liggghts"
    assert make_plan(load_scene(PAIR), "jkr").engine == "jkr"


def test_jkr_time_step_is_a_fraction_of_t_c():
    ts = make_plan(load_scene(DUST_PAIR)).timestep
    assert ts.tau_kind == "jkr" and ts.dt_over_tau == pytest.approx(0.02, rel=1e-12, abs=0)


def test_liggghts_refuses_jkr_physics(tmp_path):
    with pytest.raises(ImpossibleCombinationError, match="JKR kernel"):
        api.run(DUST_PAIR, tmp_path / "runs", engine="liggghts")
    assert not (tmp_path / "runs").exists()


def test_kernel_refuses_granular_beds(tmp_path, small_bed):
    with pytest.raises(ImpossibleCombinationError, match="runs 'pair', 'aggregate' and 'drop'"):
        api.run(small_bed, tmp_path / "runs", engine="jkr")


def test_slow_ice_pair_sticks_fast_one_bounces(tmp_path):
    slow = api.run(DUST_PAIR, tmp_path)
    fast_scene = copy.deepcopy(DUST_PAIR)
    fast_scene["pair"]["speed"] = 20.0  # well above the ~7.6 m/s of the JKR energy balance
    fast = api.run(fast_scene, tmp_path)
    assert slow.engine == "jkr" and slow.status == "finished"
    assert slow.metrics["stuck"] is True
    assert fast.metrics["stuck"] is False and fast.metrics["restitution_normal"] > 0.5
    assert (slow.path / "final.dump").exists() and (slow.path / "energy.csv").exists()


def test_aggregate_collision_reports_fragments_and_structure(tmp_path):
    res = api.run(AGGREGATES, tmp_path)
    m = res.metrics
    assert m["outcome"] in ("stuck", "bounced", "fragmented")
    assert 0 < m["largest_remnant_mass_fraction"] <= 1
    assert sum(k * v for k, v in m["fragment_size_distribution"].items()) == 80
    assert m["largest_coordination_number"] > 0
    with DumpReader(res.path / "trajectory.dump") as reader:
        frames = list(reader)
    assert frames and all(f.n_atoms == 80 for f in frames)


@needs_liggghts
def test_hertz_pair_agrees_between_kernel_and_liggghts(tmp_path):
    """Same scene, both engines, same dt (tau/64) and the same Hertz damping form (PHYSICS.md
    §1).  The schemes differ in which sub-step velocity the dashpot sees; at dt = tau/64 that
    moves e by ~dt/tau = 1.6 % at most (measured: 0.4 %), so 1 % is the tolerance on e, the
    contact time and the peak overlap; elastic contacts agree to 1e-3."""
    scene = copy.deepcopy(PAIR)
    lig = api.run(scene, tmp_path)
    ker = api.run(scene, tmp_path, engine="jkr")
    assert lig.engine == "liggghts" and ker.engine == "jkr" and lig.case_id != ker.case_id
    for key in ("restitution_normal", "contact_time_s", "max_overlap_m"):
        assert ker.metrics[key] == pytest.approx(lig.metrics[key], rel=1e-2, abs=0), key
    scene["contact"]["restitution"] = 1.0
    lig_el = api.run(scene, tmp_path)
    ker_el = api.run(scene, tmp_path, engine="jkr")
    for key in ("restitution_normal", "contact_time_s", "max_overlap_m"):
        assert ker_el.metrics[key] == pytest.approx(lig_el.metrics[key], rel=1e-3, abs=0), key


@needs_liggghts
def test_crosscheck_table_passes_on_the_smallest_cases(tmp_path):
    from orchestrator.crosscheck import format_rows, run_crosscheck
    rows = run_crosscheck(tmp_path, ["head-on-elastic", "oblique-friction", "wall", "wall-elastic"])
    assert rows and all(r.ok for r in rows), format_rows(rows)


def test_sliding_without_rolling_is_refused(tmp_path):
    scene = copy.deepcopy(AGGREGATES)
    scene["effects"] = ["adhesion", "sliding", "twisting"]
    with pytest.raises(ImpossibleCombinationError, match="'sliding' needs 'rolling'"):
        api.run(scene, tmp_path / "runs")
    assert not (tmp_path / "runs").exists()


@needs_liggghts
def test_crosscheck_pile_agrees_between_kernel_and_liggghts(tmp_path):
    """The smallest pile (300 grains, floor + 4 frictional steel walls, 0.4 s of settling):
    both engines from the same initial grains; porosity, coordination and the kinetic-energy
    decay agree within the stated tolerances (~2x the seed-to-seed spread, see
    orchestrator/crosscheck.py and the README's cross-check section)."""
    from orchestrator.crosscheck import format_rows, run_crosscheck
    rows = run_crosscheck(tmp_path, ["pile-300"])
    print(format_rows(rows))
    assert {r.observable for r in rows} >= {"porosity", "mean_coordination", "t_ke_1e-3_s"}
    assert all(r.ok for r in rows), format_rows(rows)
    assert (tmp_path / "crosscheck-piles" / "crosscheck-pile-300-s1" / "liggghts" / "final.dump").exists()
