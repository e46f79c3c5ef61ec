"""Bit-identical results at 1, 2 and 4 numba threads for every compiled kernel variant.

The kernel's parallel loops write only their own rows and add block sums in block order, so
the thread count must not change a single bit. Each variant runs a scene above the parallel
threshold (``kernel_scenes.large_scene``: >= 2048 grains, contacts forming, breaking, rolling,
sliding, twisting, damping, gravity and walls as the variant has them) for 100 steps at each
thread count; the full state and the energy bookkeeping are hashed.

The runs happen in a subprocess: ``NUMBA_NUM_THREADS`` (the most threads ``set_num_threads``
may ask for) is fixed when numba starts, and the TBB layer caps its workers at the core count,
so the subprocess uses numba's own ``workqueue`` layer, which starts the threads it is asked
for (checked: the number of distinct threads a parallel loop uses is reported and asserted).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from jkr_kernel.params import PAR_MIN
from kernel_scenes import EFFECT_SETS

THREADS = [1, 2, 4]
SCENES = Path(__file__).resolve().parents[1] / "kernel_scenes.py"


@pytest.fixture(scope="module")
def fingerprints() -> dict:
    root = str(SCENES.parents[1])                  # this checkout's jkr_kernel, not an installed one
    env = dict(os.environ, NUMBA_NUM_THREADS=str(max(THREADS)), NUMBA_THREADING_LAYER="workqueue",
               PYTHONPATH=os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")])))
    proc = subprocess.run([sys.executable, str(SCENES), "100", *map(str, THREADS)],
                          capture_output=True, text=True, env=env, timeout=600,
                          cwd=root)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.slow
# 18 kernel variants loaded (compiled, on a cold cache) in a fresh process, 3 thread counts
@pytest.mark.timeout(600)
def test_every_variant_is_bit_identical_at_1_2_and_4_threads(fingerprints):
    assert fingerprints["layer"] == "workqueue"
    assert Path(fingerprints["kernel"]).resolve().is_relative_to(SCENES.parents[1].resolve())
    # the thread counts were really used
    assert {int(k): v for k, v in fingerprints["workers"].items()} == {n: n for n in THREADS}
    sets = fingerprints["sets"]
    assert set(sets) == set(EFFECT_SETS)
    for key, row in sets.items():
        assert row["spec"] == key                      # the variant it claims to test
        # above the threshold of both the grain loops and the pair loop: the parallel paths run
        assert min(row["grains"], row["contacts"]) >= PAR_MIN, (key, row)
        assert len(set(row["threads"].values())) == 1, (key, row["threads"])
