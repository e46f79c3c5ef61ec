"""The aggregate scene's BAM structure and the structure / compression metrics of a case
(orchestrator/kinds/aggregate.py, orchestrator/post/dust_compression.py)."""
from __future__ import annotations

import math

import pytest

from orchestrator import api
from orchestrator.scene import load_scene
from orchestrator.errors import SceneError


def test_bam_options_only_with_bam():
    with pytest.raises(SceneError) as err:
        load_scene("dust-bpca-collision", ["aggregates.migrations=2.0"])
    assert "aggregates.migrations" in [f for f, _, _ in err.value.problems]
    with pytest.raises(SceneError):
        load_scene("dust-compact-bounce", ["aggregates.migrations=2.5"])
    assert load_scene("dust-compact-bounce").aggregates.structure == "BAM"


def test_tiny_bam_collision_reports_the_measured_start_structure(tmp_path):
    # two 30-grain BAM aggregates with two migrations: each added grain brings 3 contacts,
    # so Z = 2 (3 * 29 + ...) / 30 is near 6 minus the first grains' deficit (measured, with
    # the bonds pulled to equilibrium and any pair closer than 2 r counted)
    res = api.run("dust-compact-bounce", tmp_path, overrides=[
        "aggregates.sizes=[30, 30]", "aggregates.duration_crossings=0.05",
        "aggregates.min_duration_jkr_times=5.0", "output.dump_every=1000000"])
    m = res.metrics
    assert res.status == "finished"
    assert 4.5 < m["initial_coordination_number"] < 6.1
    assert 0.2 < m["initial_filling_factor"] < 0.9
    assert m["impact_energy_J"] > 0 and math.isfinite(m["impact_energy_over_e_roll"])


def test_tiny_bcca_collision_reports_compression(tmp_path):
    res = api.run("dust-bcca-compression", tmp_path, overrides=[
        "aggregates.sizes=[16, 16]", "aggregates.speed=0.5",
        "aggregates.duration_crossings=0.05", "aggregates.min_duration_jkr_times=50.0",
        "output.dump_every=1000000"])
    m = res.metrics
    assert res.status == "finished"
    for key in ("impact_energy_over_e_roll", "hit_and_stick_radius_of_gyration_m",
                "initial_coordination_number", "kinetic_energy_over_impact_energy"):
        assert math.isfinite(m[key]), key
    if m["outcome"] in ("hit_and_stick", "sticking_with_restructuring"):
        assert 0.5 < m["compression_rg_ratio"] < 1.5
    else:
        assert m["compression_rg_ratio"] is None
