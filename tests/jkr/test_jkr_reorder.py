"""Spatial reordering (Simulation(reorder=True), ordering.py): the grains are stored in Morton
order, every output stays in the caller's order, and the physics is that of the unordered run
to round-off (only the summation order of forces and energies changes)."""
from __future__ import annotations

import numba
import numpy as np
import pytest

from jkr_kernel import Effects, Simulation
from jkr_kernel import aggregates as A
from jkr_kernel.ordering import morton_order


def _setup(m, n_each):
    a = A.bpca(n_each, m.radius, seed=21)
    b = A.bpca(n_each, m.radius, seed=22)
    return A.collision_setup(a, b, m.radius, 20.0, seed=23, gap=0.05 * m.radius)


def _run(m, c, steps, reorder, ids=None):
    sim = Simulation(c.positions, c.velocities, c.omegas, m, Effects(), dt=0.02 * m.jkr_time,
                     energy_check_every=100, ids=ids, reorder=reorder)
    sim.run(steps)
    return sim


def test_morton_order_is_a_permutation_that_groups_neighbours():
    x = np.random.default_rng(5).random((5000, 3))
    order = morton_order(x, 0.05)
    assert np.array_equal(np.sort(order), np.arange(5000))
    # consecutive grains in Morton order are far closer than in the input order
    gap_in = np.linalg.norm(np.diff(x, axis=0), axis=1).mean()
    gap_out = np.linalg.norm(np.diff(x[order], axis=0), axis=1).mean()
    assert gap_out < 0.3 * gap_in


def test_outputs_are_in_the_callers_order(ice):
    c = _setup(ice, 150)
    ids = np.arange(300, dtype=np.int64) * 7 + 3
    plain = _run(ice, c, 1500, False, ids)
    moved = _run(ice, c, 1500, True, ids)
    assert (moved.order != np.arange(300)).sum() > 250       # the permutation is not trivial
    sp, sm = plain.state(), moved.state()
    assert np.array_equal(sp["ids"], ids) and np.array_equal(sm["ids"], ids)
    assert np.array_equal(moved.ids, ids)
    # same physics to round-off: relative differences ~1e-13 after 1500 steps (the summation
    # order of each grain's contact forces differs); 1e-9 leaves room for the chaotic growth
    for k in ("positions", "velocities", "omegas", "forces"):
        scale = np.abs(sp[k]).max()
        assert np.abs(sp[k] - sm[k]).max() <= 1e-9 * scale, k
    assert plain.counters == moved.counters
    cp, cm = plain.contacts(), moved.contacts()
    as_set = lambda pairs: {tuple(sorted(p)) for p in pairs.tolist()}   # noqa: E731
    assert as_set(cp["ids"]) == as_set(cm["ids"])
    # "index" addresses the caller's arrays: the ids it points at are the contact's ids
    assert np.array_equal(ids[cm["index"]], cm["ids"])
    assert np.array_equal(moved.contact_index(), cm["index"])
    lean = moved.state(forces=False, spins=False, ids=False, contacts=False)
    assert set(lean) == {"positions", "velocities", "step", "time"}
    assert np.array_equal(lean["positions"], sm["positions"])
    ep, em = plain.energies(), moved.energies()
    assert abs(ep["total"] - em["total"]) <= 1e-12 * ep["scale"]


def test_reordered_runs_are_deterministic(ice):
    c = _setup(ice, 100)
    a = _run(ice, c, 600, True).state()
    b = _run(ice, c, 600, True).state()
    for k in ("positions", "velocities", "omegas", "forces", "torques", "contacts"):
        assert np.array_equal(a[k], b[k]), k


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
def test_reordered_results_do_not_depend_on_thread_count(ice):
    c = _setup(ice, 1200)     # 2400 grains: the loops run in parallel
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        a = _run(ice, c, 150, True)
        numba.set_num_threads(2)
        b = _run(ice, c, 150, True)
    finally:
        numba.set_num_threads(old)
    sa, sb = a.state(), b.state()
    for k in ("positions", "velocities", "omegas", "forces", "torques", "contacts"):
        assert np.array_equal(sa[k], sb[k]), k
    assert a.energies() == b.energies()


def test_small_scenes_keep_the_callers_order_by_default(ice):
    c = _setup(ice, 50)
    sim = Simulation(c.positions, c.velocities, c.omegas, ice, Effects(), dt=0.02 * ice.jkr_time)
    assert np.array_equal(sim.order, np.arange(100))
    assert len(c.positions) < Simulation.REORDER_MIN
