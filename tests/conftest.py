"""Shared fixtures: small scenes that run in seconds, and a LIGGGHTS marker."""
from __future__ import annotations

import copy
import shutil
import sys

import pytest

HAVE_LIGGGHTS = shutil.which("liggghts") is not None
needs_liggghts = pytest.mark.skipif(not HAVE_LIGGGHTS, reason="liggghts is not on PATH "
                                    "(apt-get install --no-install-recommends liggghts)")

SMALL_BED = {
    "name": "bed-test",
    "kind": "bed",
    "effects": ["gravity", "walls", "friction"],
    "grains": {"material": "quartz", "radius": 1.0e-3, "count": 400, "insertion_speed": 0.5},
    "container": {"lo": [0.0, 0.0, 0.0], "hi": [0.012, 0.012, 0.1], "walls": ["floor", "x", "y"]},
    "contact": {"restitution": 0.5, "friction": 0.5, "softening": 1.0e-4},
    "settle": {"check_every": 500, "min_time": 0.05, "max_time": 1.0},
    "output": {"dump_every": 5000, "thermo_every": 500},
}

PAIR = {
    "name": "pair-test",
    "kind": "pair",
    "effects": [],
    "pair": {"material": "quartz", "radius": 1.0e-3, "speed": 1.0},
    "contact": {"restitution": 0.5},
    "output": {"dump_every": 1, "precision": 17, "thermo_every": 100,
               "columns": ["id", "type", "x", "y", "z", "vx", "vy", "vz",
                           "omegax", "omegay", "omegaz", "radius"]},
}


@pytest.fixture
def small_bed() -> dict:
    """A 400-grain bed that settles in a few seconds."""
    return copy.deepcopy(SMALL_BED)


@pytest.fixture
def pair_scene() -> dict:
    """Two quartz grains head-on at 1 m/s."""
    return copy.deepcopy(PAIR)


def pytest_terminal_summary(terminalreporter) -> None:
    """Name any kernel variant this session compiled that ``kernel_scenes.EFFECT_SETS`` lacks:
    it is neither warmed by ``dev.sh test`` nor covered by the thread-count matrix."""
    codegen = sys.modules.get("jkr_kernel.codegen")
    if codegen is None:
        return
    from kernel_scenes import EFFECT_SETS
    extra = sorted(set(codegen._MODULES) - set(EFFECT_SETS))
    if extra:
        terminalreporter.write_line("kernel variants missing from kernel_scenes.EFFECT_SETS "
                                    f"(add them): {', '.join(extra)}", yellow=True)
