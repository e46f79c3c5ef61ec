"""Compiling a large kernel run's functions in a child process first
(``orchestrator.engines.kernel_warmup``): which scenes do it, what the child runs, and that a
failing child costs only a warning."""
from __future__ import annotations

import copy

import pytest

from orchestrator import api
from orchestrator.engines import kernel_warmup
from orchestrator.engines.kernel import KernelEngine
from orchestrator.scene import load_scene
from orchestrator.scene.kind import kind_of
from test_kernel_engine import AGGREGATES as ENGINE_AGGREGATES

# the kernel engine tests' collision, smaller and faster (30 + 30 grains at 5 m/s, 1 crossing)
AGGREGATES = copy.deepcopy(ENGINE_AGGREGATES)
AGGREGATES["name"] = "agg-warm"
AGGREGATES["aggregates"].update(sizes=[30, 30], speed=5.0, duration_crossings=1.0)


def _scene(sizes):
    data = copy.deepcopy(AGGREGATES)
    data["aggregates"]["sizes"] = list(sizes)
    return load_scene(data)


def test_only_large_aggregate_runs_compile_in_a_child():
    kind = kind_of(_scene([30, 30]))
    assert kind.kernel_warm_up_scene(_scene([30, 30])) is None
    big = _scene([16_000, 16_000])
    small = kind.kernel_warm_up_scene(big)
    assert small is not None
    sc = load_scene(small)   # it is a valid scene of the same physics, only smaller and shorter
    assert sc.aggregates.sizes == [kind.WARM_UP_SIZE, kind.WARM_UP_SIZE]
    for field in ("material", "radius", "structure", "speed", "impact_parameter"):
        assert getattr(sc.aggregates, field) == getattr(big.aggregates, field), field
    assert sc.effects == big.effects and sc.seed == big.seed
    assert sc.aggregates.duration_crossings == 1.0


def test_the_child_runs_the_small_scene_to_the_end():
    wall, problem = kernel_warmup.warm_up(copy.deepcopy(AGGREGATES))
    assert problem is None and wall > 0


def test_a_failing_child_is_reported_not_raised():
    bad = copy.deepcopy(AGGREGATES)
    bad["aggregates"]["speed"] = -1.0
    wall, problem = kernel_warmup.warm_up(bad)
    assert problem is not None and "exited 2" in problem and "aggregates.speed = -1.0" in problem
    eng = KernelEngine()
    eng.warm_up_outcome = (wall, problem)
    info, warnings = eng._warm_up_report()
    assert info == {"warm_up_s": wall}
    assert len(warnings) == 1 and "compiled for itself" in warnings[0]


def test_a_run_above_the_threshold_records_its_warm_up(tmp_path, monkeypatch):
    monkeypatch.setattr(kernel_warmup, "WARM_UP_FROM_GRAINS", 50)   # the 60-grain scene is "large"
    res = api.run(copy.deepcopy(AGGREGATES), tmp_path)
    assert res.status == "finished"
    assert res.info["warm_up_s"] > 0
    assert not any("compiling the kernel" in w for w in res.warnings)
    monkeypatch.setattr(kernel_warmup, "WARM_UP_FROM_GRAINS", 1000)
    below = api.run(copy.deepcopy(AGGREGATES), tmp_path / "below")
    assert "warm_up_s" not in below.info
