"""Every registered scene kind passes the conformance tests (:mod:`scene_kinds.conformance`)."""
from __future__ import annotations

import pytest
from scene_kinds.conformance import SceneKindConformance

from orchestrator.errors import SceneError
from orchestrator.scene.kind import registered_kinds
from orchestrator.scene.loader import load_scene
from orchestrator.scene.model import EFFECTS
from orchestrator.scene.validate import KIND_NAMES


class TestBed(SceneKindConformance):
    kind = "bed"
    impossible = (['container.walls=["x", "y"]'], "container.walls")
    # 60 grains poured and run for 0.02 s of settling (not settled: a warning, still analysed)
    tiny = ("bed-quick", ["grains.count=60", "settle.min_time=0.01",
                          "settle.max_time=0.02", "settle.check_every=500"], None)
    metrics = ["bed_height_m", "grains", "settled"]


class TestPair(SceneKindConformance):
    kind = "pair"
    impossible = (["pair.impact_parameter=1.0"], "pair.impact_parameter")
    tiny = ("pair-quartz", [], None)
    metrics = ["restitution_normal", "contact_time_s", "collided"]


class TestPairOnTheKernel(SceneKindConformance):
    kind = "pair"
    impossible = (["pair.impact_parameter=1.0"], "pair.impact_parameter")
    tiny = ("dust-pair", [], None)
    metrics = ["collided", "stuck", "final_relative_speed_m_s"]


class TestDrop(SceneKindConformance):
    kind = "drop"
    impossible = (["effects=[]"], "effects")
    tiny = ("drop-quartz", [], None)
    metrics = ["restitution_normal", "contact_time_s", "tau_wall_s"]


class TestAggregate(SceneKindConformance):
    kind = "aggregate"
    impossible = (["aggregates.impact_parameter=1.5"], "aggregates.impact_parameter")
    tiny = ("dust-bpca-collision", ["aggregates.sizes=[3, 3]", "aggregates.duration_crossings=0.05",
                                    "aggregates.min_duration_jkr_times=5.0",
                                    "output.dump_every=1000000"], None)
    metrics = ["net_growth", "fragments", "largest_remnant_mass_fraction"]


class TestImpact(SceneKindConformance):
    kind = "impact"
    impossible = (["projectile.radius=1.0"], "projectile.radius")
    # onto the synthetic two-layer bed, 2 ms of impact
    tiny = ("impact-quick", ["crater.min_time=0.001", "crater.max_time=0.002",
                             "crater.check_every=500", "crater.profile_every=500",
                             "crater.ejecta_every=100"], None)
    metrics = ["crater_frames", "stopped_by_criterion"]


class TestPenetration(SceneKindConformance):
    kind = "penetration"
    impossible = (["projectile.aim=[1.0, 0.0]"], "projectile.aim[0]")
    tiny = ("penetration-quick", ["penetration.min_time=0.001", "penetration.max_time=0.002",
                                  "penetration.check_every=500"], None)
    metrics = ["max_depth_m", "stopped_by_criterion"]


class TestHorn(SceneKindConformance):
    kind = "horn"
    impossible = (["grains.radius=0.02"], "grains.radius")
    tiny = ("horn-quick", ["grains.count=40", "launch.max_time=0.01", "launch.check_every=1000",
                           "launch.catch_every=500"], None)
    metrics = ["launched_grains", "caught_grains", "recovered_mass_fraction"]


class TestPile(SceneKindConformance):
    kind = "pile"
    impossible = (["pile.jitter=0.2"], "pile.jitter")
    # 20 grains, 5 ms of settling (KE still rising: the decay times are NaN, not asked for)
    tiny = ("pile-quick", ["pile.count=20", "pile.duration=0.005"], None)
    metrics = ["pile_height_m", "coordination_all", "ke_peak_J"]


class TestPileOnTheKernel(SceneKindConformance):
    kind = "pile"
    impossible = (['container.walls=["x", "y"]'], "container.walls")
    tiny = ("pile-quick", ["pile.count=20", "pile.duration=0.005"], "jkr")
    metrics = ["pile_height_m", "coordination_all", "ke_peak_J", "energy_closure"]


def test_every_registered_kind_has_its_conformance_tests():
    tested = {cls.kind for cls in SceneKindConformance.__subclasses__()}
    assert tested == set(registered_kinds())


def test_the_model_and_the_registry_name_the_same_kinds():
    assert sorted(KIND_NAMES) == sorted(registered_kinds())
    for name, kind in registered_kinds().items():
        assert kind.model.model_fields["kind"].annotation.__args__ == (name,)


def test_messages_list_every_effect_and_every_kind():
    with pytest.raises(SceneError) as err:
        load_scene("pair-quartz", ['effects=["gravitation"]'])
    (reason,) = [r for f, _, r in err.value.problems if f.startswith("effects")]
    assert all(e in reason for e in EFFECTS), reason
    with pytest.raises(SceneError) as err:
        load_scene("pair-quartz", ['kind="stack"'])
    (reason,) = [r for f, _, r in err.value.problems if f == "kind"]
    assert all(f"'{k}'" in reason for k in registered_kinds()), reason
