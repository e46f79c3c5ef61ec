"""The JKR kernel behind the same scene language, run directory and result.json; routing by
physics; the Hertz mode cross-checked against LIGGGHTS on the same scene."""
from __future__ import annotations

import copy

import numpy as np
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
    with pytest.raises(ImpossibleCombinationError,
                       match="runs 'pair', 'aggregate', 'drop' and 'pile' scenes, not 'bed'"):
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
    # 1 m/s is a sixth of the ~6 m/s at which even two single ice grains stop sticking: the
    # aggregates merge (measured: one remnant of 79 grains, one grain knocked loose)
    assert m["outcome"] in ("hit_and_stick", "sticking_with_restructuring") and m["net_growth"]
    assert m["largest_remnant_mass_fraction"] >= 0.95
    assert m["largest_remnant_over_larger_aggregate"] >= 1.9        # about both aggregates
    sizes = m["fragment_size_distribution"]
    assert sum(k * v for k, v in sizes.items()) == 80
    n_big = max(sizes)
    assert n_big == round(m["largest_remnant_mass_fraction"] * 80)
    # a connected remnant of N grains has at least N - 1 contacts: coordination >= 2 (N-1)/N
    assert m["largest_coordination_number"] >= 2 * (n_big - 1) / n_big
    with DumpReader(res.path / "trajectory.dump") as reader:
        frames = list(reader)
    assert frames and all(f.n_atoms == 80 for f in frames)
    # the final state for OVITO: origin (A = 0, B = 1) and fragment rank of every grain
    with DumpReader(res.path / "remnant.dump") as reader:
        (final,) = list(reader)
    cols = final.columns
    assert list(cols)[:6] == ["id", "type", "x", "y", "z", "radius"]
    assert (cols["origin"] == 0).sum() == 40 and (cols["origin"] == 1).sum() == 40
    assert np.array_equal(cols["type"], cols["origin"] + 1)
    assert (cols["fragment"] == 0).sum() == n_big == m["largest_fragments_grains"][0]
    origin = m["largest_remnant_origin"]
    assert origin["A"] + origin["B"] == n_big and min(origin.values()) >= 39
    png = (res.path / "remnant.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 10_000


@needs_liggghts
def test_hertz_pair_agrees_between_kernel_and_liggghts(tmp_path):
    """Same scene, both engines, same dt (tau/64) and the same Hertz damping form (docs/physics.md
    §1).  The schemes differ in which sub-step velocity the dashpot sees; at dt = tau/64 that
    moves e by ~dt/tau = 1.6 % at most. Measured: e +0.40 %, contact time +0.43 %, peak
    overlap +0.49 % (deterministic: same scene, same dt), so 7.5e-3 (1.5x the largest). Without
    damping both are velocity Verlet on the same force: measured identical to 4e-16; 1e-9
    leaves room for a different compiler's rounding over the contact's ~64 steps."""
    scene = copy.deepcopy(PAIR)
    lig = api.run(scene, tmp_path)
    ker = api.run(scene, tmp_path, engine="jkr")
    assert lig.engine == "liggghts" and ker.engine == "jkr" and lig.case_id != ker.case_id
    for key in ("restitution_normal", "contact_time_s", "max_overlap_m"):
        assert ker.metrics[key] == pytest.approx(lig.metrics[key], rel=7.5e-3, abs=0), key
    scene["contact"]["restitution"] = 1.0
    lig_el = api.run(scene, tmp_path)
    ker_el = api.run(scene, tmp_path, engine="jkr")
    for key in ("restitution_normal", "contact_time_s", "max_overlap_m"):
        assert ker_el.metrics[key] == pytest.approx(lig_el.metrics[key], rel=1e-9, abs=0), key


#: kernel vs LIGGGHTS, relative differences measured on the cross-check cases (0: identical to
#: round-off, checked to 1e-9 as in the elastic pair test)
CROSSCHECK_MEASURED = {
    ("head-on-elastic", "restitution_normal"): 0.0,
    ("head-on-elastic", "contact_time_s"): 0.0,
    ("head-on-elastic", "contact_time_over_tau"): 0.0,
    ("oblique-friction", "restitution_normal"): 9.6e-4,
    ("oblique-friction", "restitution_tangential"): 2.34e-3,
    ("oblique-friction", "spin_after_rad_s"): 5.88e-3,
    ("wall", "restitution_normal"): 4.25e-3,
    ("wall", "contact_time_s"): 4.23e-3,
    ("wall-elastic", "restitution_normal"): 0.0,
    ("wall-elastic", "contact_time_s"): 0.0,
    ("wall-elastic", "contact_time_over_tau"): 0.0,
}


@needs_liggghts
def test_crosscheck_table_passes_on_the_smallest_cases(tmp_path):
    from orchestrator.crosscheck import format_rows, run_crosscheck
    rows = run_crosscheck(tmp_path, ["head-on-elastic", "oblique-friction", "wall", "wall-elastic"])
    assert rows and all(r.ok for r in rows), format_rows(rows)
    # tighter than the table's stated tolerances (orchestrator/crosscheck/pair.py): what the
    # engines agree to now, deterministic (same scene, same dt), times 1.5
    for r in rows:
        limit = max(1.5 * CROSSCHECK_MEASURED[(r.case, r.observable)], 1e-9)
        assert r.rel_diff <= limit, format_rows([r])


def test_sliding_without_rolling_is_refused(tmp_path):
    scene = copy.deepcopy(AGGREGATES)
    scene["effects"] = ["adhesion", "sliding", "twisting"]
    with pytest.raises(ImpossibleCombinationError, match="'sliding' needs 'rolling'"):
        api.run(scene, tmp_path / "runs")
    assert not (tmp_path / "runs").exists()


@needs_liggghts
@pytest.mark.slow
def test_crosscheck_pile_agrees_between_kernel_and_liggghts(tmp_path):
    """The smallest pile (300 grains, floor + 4 frictional steel walls, 0.4 s of settling):
    both engines from the same initial grains; porosity, coordination and the kinetic-energy
    decay agree within the stated tolerances (~2x the seed-to-seed spread, see
    orchestrator/crosscheck/__init__.py and the README's cross-check section).

    Means over three seeds: the settling is chaotic, so one seed per engine compares two
    independent realisations, and for the late decay (t_ke_1e-4, seed-to-seed spread ~21 %)
    their difference has a standard deviation of ~30 %, against the tolerance of 40 %: a change
    of round-off alone failed it (0.43 with seed 1 after a bit-different kernel build, 0.25 for
    the three-seed means). Three seeds cut that standard deviation to ~17 %."""
    from orchestrator.crosscheck import format_rows, run_crosscheck
    rows = run_crosscheck(tmp_path, ["pile-300"], seeds=[1, 2, 3])
    print(format_rows(rows))
    assert {r.observable for r in rows} >= {"porosity", "mean_coordination", "t_ke_1e-3_s"}
    assert all(r.ok for r in rows), format_rows(rows)
    # each engine's run has its case directory <out>/<scene>/<case id>/ with result.json
    from orchestrator.rundir import read_result
    runs = {read_result(d)["engine"]: d for d in (tmp_path / "crosscheck-pile-300-s1").iterdir()}
    assert set(runs) == {"liggghts", "jkr"}
    for d in runs.values():
        assert read_result(d)["status"] == "finished" and (d / "final.dump").exists()


def test_dust_paper_preset_produces_its_outputs_small(tmp_path):
    # the preset's own path at 2 x 40 grains (2 x 256,000 take hours): class, remnant sizes,
    # origin split, the OVITO dump and the picture are all there when the run finishes
    res = api.run("dust-paper", tmp_path, overrides=["aggregates.sizes=[40, 40]",
                                                      "aggregates.duration_crossings=1.0"],
                  checkpoint_every_steps=500)
    m = res.metrics
    assert res.ok and m["outcome"] in {o for o in (
        "hit_and_stick", "sticking_with_restructuring", "bouncing",
        "fragmentation_with_growth", "fragmentation_without_growth")}
    assert sum(m["largest_remnant_origin"].values()) == m["largest_fragments_grains"][0]
    assert res.info["checkpoints_written"] >= 1 and not (res.path / "checkpoint.npz").exists()
    for name in ("remnant.dump", "remnant.png", "final.dump", "energy.csv", "remnant.csv",
                 "progress.log"):
        assert (res.path / name).stat().st_size > 0, name
    assert load_scene("dust-paper").aggregates.sizes == [256000, 256000]


def test_progress_line_gives_the_current_and_the_peak_memory(tmp_path):
    from orchestrator.engines.kernel_checkpoint import ProgressLog, current_rss_bytes
    log = ProgressLog(tmp_path / "progress.log", total=1000, start_step=200, n_grains=1000)
    # the sitting's first line: no rate yet (not "nan steps/s")
    first = log.line(200, "sitting 2 starts")
    assert "rate not yet known this sitting" in first and "nan" not in first
    assert "ETA ?" in first and first.endswith("sitting 2 starts")
    import re
    now = int(re.search(r"RSS (\d+) MiB", first).group(1))
    peak = int(re.search(r"peak of the sitting (\d+) MiB", first).group(1))
    assert 0 < now <= peak   # resident now never exceeds the process's peak
    assert abs(now - current_rss_bytes() / 2**20) < 50
    log.t0 -= 10.0           # ten seconds later, 100 steps on
    later = log.line(300)
    assert "10 steps/s" in later and "ETA 0:01:10" in later
