"""Checkpoints: a run continued from a checkpoint is bit-identical to an uninterrupted one.

The kernel is deterministic (tests/jkr/test_jkr_determinism.py); a checkpoint saves every array
the simulation holds, so save -> new process-like Simulation -> restore -> run must give the
very same bits as running straight through, whatever chunks the run was cut into.
"""
from __future__ import annotations

import numba
import numpy as np
import pytest

from jkr_kernel import Effects, Simulation
from jkr_kernel import aggregates as A
from jkr_kernel.checkpoint import CheckpointError, load

KEYS = ("positions", "velocities", "omegas", "forces", "torques", "contacts", "ids")


def _setup(m, n_each=60, v=20.0):
    a = A.bpca(n_each, m.radius, seed=21)
    b = A.bpca(n_each, m.radius, seed=22)
    return A.collision_setup(a, b, m.radius, v, seed=23, gap=0.05 * m.radius)


def _sim(m, c, effects=None, **kw):
    return Simulation(c.positions, c.velocities, c.omegas, m, effects or Effects(),
                      dt=0.02 * m.jkr_time, energy_check_every=100, **kw)


def _assert_same(a: Simulation, b: Simulation) -> None:
    sa, sb = a.state(), b.state()
    for k in KEYS:
        assert np.array_equal(sa[k], sb[k]), k
    assert a.step == b.step
    assert a.energies() == b.energies()
    assert a.counters == b.counters
    ha, hb = a.energy_history(), b.energy_history()
    for k in ha:
        assert np.array_equal(ha[k], hb[k]), k


@pytest.mark.parametrize("effects", [Effects(), Effects(normal_damping=0.3)],
                         ids=["rolling-sliding-twisting", "with-damping"])
def test_restored_run_is_bit_identical(ice, tmp_path, effects):
    c = _setup(ice)
    straight = _sim(ice, c, effects).run(1500)
    first = _sim(ice, c, effects).run(650)   # mid-collision, not on an energy-check boundary
    # the aggregates touch before the checkpoint and keep making and breaking contacts after it
    assert first.counters["formed"] > 0
    path = tmp_path / "ck.npz"
    first.save_checkpoint(path, extra={"mine": np.arange(3)}, extra_meta={"note": "x"})
    resumed = _sim(ice, c, effects)
    ck = resumed.restore_checkpoint(path)
    assert ck.step == 650 and resumed.step == 650
    assert np.array_equal(ck.extra["mine"], np.arange(3)) and ck.extra_meta == {"note": "x"}
    resumed.run(850)
    assert straight.counters["formed"] > first.counters["formed"]
    _assert_same(straight, resumed)


def test_chunked_run_is_bit_identical(ice):
    # the engine cuts a run into callback chunks; the chunking must not change any bit
    c = _setup(ice)
    straight = _sim(ice, c).run(1200)
    chunked = _sim(ice, c)
    chunked.run(1200, callback_every=7, callback=lambda s: None)
    _assert_same(straight, chunked)


def test_checkpoint_saves_every_array(ice, tmp_path):
    # whatever arrays the kernel holds (a reordering kernel adds permutations), all are saved
    c = _setup(ice, 20)
    sim = _sim(ice, c).run(100)
    path = tmp_path / "ck.npz"
    sim.save_checkpoint(path)
    arrays = {k for k, v in vars(sim).items() if isinstance(v, np.ndarray)}
    assert set(load(path).arrays) == arrays
    assert {"_x", "_v", "_w", "_contact_pairs", "_contact_state", "_nbr", "_xref",
            "_slots", "_dtot", "_cnt"} <= arrays


def test_checkpoint_of_another_scene_is_refused(ice, silicate, tmp_path):
    c = _setup(ice, 20)
    path = tmp_path / "ck.npz"
    _sim(ice, c).run(10).save_checkpoint(path)
    with pytest.raises(CheckpointError, match="another scene"):
        _sim(silicate, c).restore_checkpoint(path)
    with pytest.raises(CheckpointError, match="layout|arrays"):
        _sim(ice, c, Effects(rolling=False, sliding=False, twisting=False)).restore_checkpoint(path)
    other = _setup(ice, 25)
    with pytest.raises(CheckpointError, match="grains|another"):
        _sim(ice, other).restore_checkpoint(path)


def test_damaged_checkpoint_is_refused(ice, tmp_path):
    path = tmp_path / "ck.npz"
    path.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        _sim(ice, _setup(ice, 10)).restore_checkpoint(path)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
def test_resume_with_another_thread_count_is_bit_identical(ice, tmp_path):
    # 2 x 1200 grains: the loops run in parallel (PAR_MIN = 2048); a run checkpointed with one
    # thread and continued with two equals one run straight through with two
    old = numba.get_num_threads()
    c = _setup(ice, 1200, v=15.0)
    try:
        numba.set_num_threads(2)
        straight = _sim(ice, c).run(160)
        numba.set_num_threads(1)
        first = _sim(ice, c).run(70)
        first.save_checkpoint(tmp_path / "ck.npz")
        numba.set_num_threads(2)
        resumed = _sim(ice, c)
        resumed.restore_checkpoint(tmp_path / "ck.npz")
        resumed.run(90)
    finally:
        numba.set_num_threads(old)
    _assert_same(straight, resumed)


#: The simulation's attributes that are not arrays: what the constructor derives from its
#: inputs (rebuilt identically when the same case is set up again) and the Python-side state
#: the checkpoint carries in its JSON (step, history, last check).
CONSTRUCTED = {"model", "material", "effects", "hertz", "gravity", "walls", "spec", "v_ref", "dt",
               "skin", "energy_check_every", "energy_tolerance", "max_overlap", "layout",
               "kernel"}
IN_META = {"step", "history", "_last"}


def test_no_state_outside_the_saved_arrays(ice):
    # a new piece of run state (a permutation kept in a list, a tuple of arrays) would not be
    # in the checkpoint: it must be an ndarray attribute, or be added to the checkpoint's meta
    sim = _sim(ice, _setup(ice, 20)).run(50)
    other = {k for k, v in vars(sim).items() if not isinstance(v, np.ndarray)}
    assert other == CONSTRUCTED | IN_META, sorted(other ^ (CONSTRUCTED | IN_META))


def test_checkpoint_of_the_previous_layout_restores_bit_identical(ice, tmp_path):
    """The previous build kept ``ids`` (caller's order) and ``_rank`` (the inverse permutation)
    as arrays; they are derived now (16 B per grain less), and its checkpoints still restore."""
    from jkr_kernel import checkpoint as ckpt

    c = _setup(ice)
    straight = _sim(ice, c, reorder=True).run(900)
    first = _sim(ice, c, reorder=True).run(400)
    arrays = first._arrays()
    assert "ids" not in arrays and "_rank" not in arrays
    rank = np.empty_like(first.order)
    rank[first.order] = np.arange(len(rank))
    arrays.update(ids=first.ids, _rank=rank)
    meta = first._python_state()
    meta["extra_meta"] = {}
    path = tmp_path / "previous.npz"
    ckpt.save(path, arrays, meta, None)
    resumed = _sim(ice, c, reorder=True)
    resumed.restore_checkpoint(path)
    assert "_rank" not in vars(resumed) and "ids" not in vars(resumed)
    resumed.run(500)
    _assert_same(straight, resumed)


def test_checkpoint_without_spatial_order_restores_in_the_callers_order(ice, tmp_path):
    """A checkpoint written by a build that kept the caller's grain order (no ``order``,
    ``_rank``, ``_ids`` arrays, but ``ids``) restores into a simulation that would sort its grains: the
    identity permutation is taken, and the run continues bit for bit as the unsorted one."""
    from jkr_kernel import checkpoint as ckpt
    from jkr_kernel.simulation import _SPATIAL_ORDER

    c = _setup(ice)
    straight = _sim(ice, c, reorder=False).run(900)
    first = _sim(ice, c, reorder=False).run(400)
    path = tmp_path / "legacy.npz"
    arrays = {k: a for k, a in first._arrays().items() if k not in _SPATIAL_ORDER}
    arrays["ids"] = first.ids   # that build kept the ids as an array
    meta = first._python_state()
    meta["extra_meta"] = {}
    ckpt.save(path, arrays, meta, None)
    resumed = _sim(ice, c, reorder=True)
    assert not np.array_equal(resumed.order, np.arange(len(resumed.order)))  # it did sort
    resumed.restore_checkpoint(path)
    assert np.array_equal(resumed.order, np.arange(len(resumed.order)))
    resumed.run(500)
    _assert_same(straight, resumed)


def _widened_checkpoint(ice, tmp_path, extra_slots: int, extra_nbr: int):
    """The straight 1500-step run, and a checkpoint at step 650 whose slot and neighbour tables
    were widened as the kernel does it (old columns copied, zero columns appended), with the
    run it was taken from."""
    c = _setup(ice)
    straight = _sim(ice, c).run(1500)
    first = _sim(ice, c).run(650)
    first._slots = np.pad(first._slots, ((0, 0), (0, extra_slots)))
    first._nbr = np.pad(first._nbr, ((0, 0), (0, extra_nbr)))
    path = tmp_path / "ck.npz"
    first.save_checkpoint(path)
    return c, straight, first, path


def test_checkpoint_with_widened_tables_restores(ice, tmp_path):
    # a long run widens a grain's slot list when it gains a ninth contact and the neighbour
    # table when a grain gains more neighbours (kernel: _grow_slots, build_half_list); a fresh
    # simulation of the same scene starts narrower, and must still take the checkpoint
    c, straight, _, path = _widened_checkpoint(ice, tmp_path, 4, 8)
    resumed = _sim(ice, c)
    slots, nbr = resumed._slots.shape[1], resumed._nbr.shape[1]
    resumed.restore_checkpoint(path)
    # the columns no grain uses are cut off again: a widened table is not carried for the
    # rest of the run (64 B per grain at 16 neighbour columns)
    assert resumed._slots.shape[1] == slots and resumed._nbr.shape[1] == nbr
    resumed.run(850)
    _assert_same(straight, resumed)


def test_tables_narrow_to_the_widest_grain_not_below(ice, tmp_path):
    # where a grain uses more columns than a fresh simulation has, the restore keeps them all
    c, straight, first, path = _widened_checkpoint(ice, tmp_path, 6, 6)
    used = {"_slots": int(first._nslot.max()), "_nbr": int(first._nnbr.max())}
    assert min(used.values()) >= 3
    resumed = _sim(ice, c)
    # a fresh simulation two columns wide (its own contents are replaced by the checkpoint's)
    resumed._slots, resumed._nbr = resumed._slots[:, :2].copy(), resumed._nbr[:, :2].copy()
    resumed.restore_checkpoint(path)
    assert resumed._slots.shape[1] == used["_slots"] and resumed._nbr.shape[1] == used["_nbr"]
    resumed.run(850)
    _assert_same(straight, resumed)


def test_checkpoint_with_other_grain_rows_is_refused(ice, tmp_path):
    # the widening tables may change width, never their rows (one per grain)
    c = _setup(ice, 20)
    sim = _sim(ice, c).run(10)
    sim._slots = sim._slots[:-1]
    path = tmp_path / "ck.npz"
    sim.save_checkpoint(path)
    with pytest.raises(CheckpointError, match="_slots"):
        _sim(ice, c).restore_checkpoint(path)


def test_sparse_read_is_the_array_bit_for_bit(tmp_path, monkeypatch):
    # the restore reads arrays chunk by chunk and skips all-zero chunks (their pages stay
    # untouched); every byte must still come back, -0.0 and a partial last chunk included
    import zipfile

    from jkr_kernel import checkpoint as ck

    monkeypatch.setattr(ck, "READ_CHUNK", 4096)
    rng = np.random.default_rng(4)
    table = np.zeros((3000, 7))
    table[:800] = rng.normal(size=(800, 7))
    table[2500, 3] = -0.0
    table[2999, 6] = 1.5
    arrays = {"table": table, "ints": rng.integers(-5, 5, size=(1001, 3)).astype(np.int32),
              "empty": np.zeros((0, 2)), "zeros": np.zeros(10_000, np.int64)}
    path = tmp_path / "a.npz"
    ck.write_npz(path, {f"{ck.SIM_PREFIX}{k}": v for k, v in arrays.items()})
    with zipfile.ZipFile(path) as zf:
        for name, ref in arrays.items():
            with zf.open(f"{ck.SIM_PREFIX}{name}.npy") as fh:
                got = ck._read_sparse(fh)
            assert got.dtype == ref.dtype and got.shape == ref.shape, name
            assert got.tobytes() == ref.tobytes(), name


def test_released_simulation_keeps_its_counters_and_refuses_to_run(ice, tmp_path):
    c = _setup(ice, 20)
    sim = _sim(ice, c).run(50)
    counters, step, ref = sim.counters, sim.step, sim.state(forces=False)
    got = sim.release_state()
    assert set(got) == set(ref)
    for k in ref:
        assert np.array_equal(got[k], ref[k]), k
    assert sim.counters == counters and sim.step == step
    assert sim._x.shape == (0, 3) and sim._contact_state.shape[0] == 0
    for call in (lambda: sim.run(1), sim.energies, sim.state,
                 lambda: sim.save_checkpoint(tmp_path / "ck.npz")):
        with pytest.raises(RuntimeError, match="freed"):
            call()


def test_taking_grains_is_the_constructor_and_empties_the_dict(ice):
    # the engine hands its grains over (so they can be freed); the simulation must be the
    # one the constructor builds from the same arrays, bit for bit
    c = _setup(ice, 30)
    ref = _sim(ice, c).run(200)
    grains = {"positions": c.positions.copy(), "velocities": c.velocities.copy(),
              "omegas": c.omegas.copy(), "labels": c.labels}
    took = Simulation.taking_grains(grains, ice, Effects(), dt=0.02 * ice.jkr_time,
                                    energy_check_every=100).run(200)
    assert set(grains) == {"labels"}
    _assert_same(ref, took)
