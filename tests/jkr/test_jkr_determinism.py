"""Determinism: bit-for-bit identical results for repeated runs and across thread counts."""
from __future__ import annotations

import numba
import numpy as np
import pytest

from jkr_kernel import Effects, Simulation
from jkr_kernel import aggregates as A


def _collide(m, n_each, steps):
    a = A.bpca(n_each, m.radius, seed=11)
    b = A.bpca(n_each, m.radius, seed=12)
    c = A.collision_setup(a, b, m.radius, 15.0, seed=13, gap=0.05 * m.radius)
    sim = Simulation(c.positions, c.velocities, c.omegas, m, Effects(), dt=0.02 * m.jkr_time,
                     energy_check_every=100)
    sim.run(steps)
    st = sim.state()
    return st, sim.energies()


def _same(a, b):
    sa, ea = a
    sb, eb = b
    for k in ("positions", "velocities", "omegas", "forces", "torques", "contacts"):
        assert np.array_equal(sa[k], sb[k]), k
    assert ea == eb


def test_repeated_runs_are_bitwise_identical(ice):
    _same(_collide(ice, 80, 800), _collide(ice, 80, 800))


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
def test_results_do_not_depend_on_thread_count(ice):
    # 2 x 1200 grains: above the size at which the loops run in parallel. Each parallel block
    # writes only its own rows and all sums are formed per block and added in block order, so
    # 1 and 2 threads give the same bits.
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        r1 = _collide(ice, 1200, 150)
        numba.set_num_threads(2)
        r2 = _collide(ice, 1200, 150)
    finally:
        numba.set_num_threads(old)
    _same(r1, r2)
