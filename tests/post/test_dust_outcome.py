"""Outcome classes of dust-aggregate collisions: constructed end states with known classes, the
convergence check, and kernel runs (two grains that stick or bounce, aggregates that never
touch, a shattered pair, and the measured BPCA cases)."""
from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from orchestrator.post.dust_outcome import (BOUNCE_WHOLE, CONVERGENCE_TOL, MERGED_LOSS,
                                            RESTRUCTURE_TOL, Outcome, RemnantHistory, classify,
                                            convergence, fragments)

R = 1e-7  # grain radius, m


def _chain(n: int, x0: float = 0.0) -> np.ndarray:
    """n touching grains along y starting at x = x0, m."""
    return np.column_stack([np.full(n, x0), 2 * R * np.arange(n), np.zeros(n)])


def _bonds(first: int, n: int) -> list[tuple[int, int]]:
    return [(i, i + 1) for i in range(first, first + n - 1)]


def _case(n_a: int, n_b: int, contacts: list[tuple[int, int]], v_end: np.ndarray | None = None,
          x_end: np.ndarray | None = None):
    """Two chains approaching along x at 1 m/s; the end state has ``contacts``."""
    labels = np.repeat([0, 1], [n_a, n_b])
    x0 = np.vstack([_chain(n_a), _chain(n_b, 10 * R)])
    v0 = np.where(labels[:, None] == 0, [[0.5, 0, 0]], [[-0.5, 0, 0]])
    v = v0 if v_end is None else v_end
    x = x0 if x_end is None else x_end
    frag = fragments(len(labels), np.array(contacts, dtype=np.int64).reshape(-1, 2))
    return classify(labels, frag, x0, x, v0, v)


def test_aggregates_that_never_touch_are_missed():
    c = _case(5, 5, _bonds(0, 5) + _bonds(5, 5))
    assert c.outcome is Outcome.MISSED and not c.touched
    assert (c.remnants.largest, c.remnants.second, c.remnants.fragments) == (1.0, 1.0, 2)


def test_two_grains_that_stick_hit_and_stick():
    c = _case(1, 1, [(0, 1)], v_end=np.zeros((2, 3)))
    assert c.outcome is Outcome.HIT_AND_STICK
    assert (c.remnants.largest, c.remnants.second, c.remnants.fragments) == (2.0, 0.0, 1)
    assert c.restructuring == 0.0  # single grains have no structure to change


def test_two_grains_that_bounce():
    v0 = np.array([[0.5, 0, 0], [-0.5, 0, 0]])
    c = _case(1, 1, [], v_end=-0.3 * v0)
    assert c.outcome is Outcome.BOUNCING
    assert (c.remnants.largest, c.remnants.second, c.remnants.fragments) == (1.0, 1.0, 2)


def test_a_shattered_pair_fragments_without_growth():
    v_end = np.random.default_rng(1).normal(size=(20, 3))
    c = _case(10, 10, [], v_end=v_end)
    assert c.outcome is Outcome.FRAGMENTATION
    assert (c.remnants.largest, c.remnants.fragments) == (0.1, 20)


def test_remnant_larger_than_the_larger_aggregate_is_growth():
    # 6 grains of a and 6 of b joined (12 > 10), everything else single
    contacts = _bonds(0, 6) + _bonds(10, 6) + [(5, 10)]
    c = _case(10, 10, contacts, v_end=np.zeros((20, 3)))
    assert c.outcome is Outcome.FRAGMENTATION_GROWTH and c.remnants.largest == 1.2
    # exactly as large as the larger aggregate (10 of 20 + 10): no growth
    c = _case(20, 10, _bonds(0, 5) + _bonds(20, 5) + [(4, 20)], v_end=np.zeros((30, 3)))
    assert c.outcome is Outcome.FRAGMENTATION and c.remnants.largest == 0.5


def test_merged_aggregates_restructured_beyond_the_tolerance():
    n = 10
    contacts = _bonds(0, n) + _bonds(n, n) + [(0, n)]
    x0 = np.vstack([_chain(n), _chain(n, 10 * R)])
    for squeeze, expected in ((1.0 - 0.5 * RESTRUCTURE_TOL, Outcome.HIT_AND_STICK),
                              (1.0 - 2.0 * RESTRUCTURE_TOL, Outcome.STICKING_RESTRUCTURED)):
        x = x0.copy()
        x[:n] = x0[:n].mean(axis=0) + squeeze * (x0[:n] - x0[:n].mean(axis=0))
        c = _case(n, n, contacts, v_end=np.zeros((2 * n, 3)), x_end=x)
        assert c.outcome is expected
        assert c.restructuring == pytest.approx(1.0 - squeeze, rel=1e-9, abs=1e-12)  # exact geometry


def test_merged_allows_the_stated_loss_only():
    n = 200
    lost = int(MERGED_LOSS * n)  # grains of a that may leave a merged remnant
    keep = n - lost
    contacts = _bonds(0, keep) + _bonds(n, n) + [(0, n)]
    assert _case(n, n, contacts, v_end=np.zeros((2 * n, 3))).outcome is Outcome.HIT_AND_STICK
    contacts = _bonds(0, keep - 1) + _bonds(n, n) + [(0, n)]
    c = _case(n, n, contacts, v_end=np.zeros((2 * n, 3)))
    assert c.outcome is Outcome.FRAGMENTATION_GROWTH


def test_bouncing_tolerates_a_small_mass_transfer_only():
    n = 10
    moved = n - int(BOUNCE_WHOLE * n)  # grains of a that may end on b's remnant
    v_end = np.zeros((2 * n, 3))
    contacts = _bonds(0, n - moved) + _bonds(n, n) + [(n - 1, n)]
    assert _case(n, n, contacts, v_end=v_end).outcome is Outcome.BOUNCING
    # one grain more moved: b's remnant (12 grains) is no longer "nearly" b, and it grew
    contacts = _bonds(0, n - moved - 1) + _bonds(n, n) + [(n - 2, n), (n - 1, n)]
    assert _case(n, n, contacts, v_end=v_end).outcome is Outcome.FRAGMENTATION_GROWTH


def test_bad_labels_are_refused_with_the_values():
    with pytest.raises(ValueError, match=r"labels = \[0, 2\]"):
        classify(np.array([0, 2]), np.array([0, 1]), np.zeros((2, 3)), np.zeros((2, 3)),
                 np.zeros((2, 3)), np.zeros((2, 3)))


def test_convergence_flags_a_remnant_that_still_changes():
    growth = _case(10, 10, _bonds(0, 6) + _bonds(10, 6) + [(5, 10)], v_end=np.zeros((20, 3)))
    more = _case(10, 10, _bonds(0, 7) + _bonds(10, 6) + [(6, 10)], v_end=np.zeros((20, 3)))
    report, warnings = convergence(growth, growth, 200, 300)
    assert report["converged"] and warnings == [] and report["change"] == 0.0
    report, warnings = convergence(more, growth, 200, 300)
    assert more.remnants.largest - growth.remnants.largest > CONVERGENCE_TOL
    assert not report["converged"] and len(warnings) == 1 and "not converged" in warnings[0]
    shattered = _case(10, 10, [], v_end=np.ones((20, 3)))
    report, warnings = convergence(more, shattered, 200, 300)
    assert any("changed late" in w for w in warnings)
    report, warnings = convergence(more, None, None, 300)
    assert not report["checked"] and "not checked" in warnings[0]


# -------------------------------------------------------------------------------- kernel runs

def _scene(sizes: list[int], speed: float, crossings: float = 2.0) -> dict:
    return {"name": "dust-outcome", "kind": "aggregate", "seed": 7,
            "effects": ["adhesion", "sliding", "rolling", "twisting"],
            "aggregates": {"material": "ice", "radius": R, "structure": "BPCA", "sizes": sizes,
                           "speed": speed, "duration_crossings": crossings},
            "contact": {"model": "jkr"}, "output": {"dump_every": 10**9}}


@pytest.mark.parametrize("speed, expected, largest, second", [
    (3.0, Outcome.HIT_AND_STICK, 2.0, 0.0),   # below the 5.95 m/s of 0.9355 F_c delta_c
    (20.0, Outcome.BOUNCING, 1.0, 1.0),
])
def test_two_ice_grains_on_the_kernel(tmp_path, speed, expected, largest, second):
    from orchestrator import api

    m = api.run(_scene([1, 1], speed), tmp_path).metrics
    assert m["outcome"] == expected.value
    assert (m["largest_remnant_over_larger_aggregate"], m["second_remnant_over_larger_aggregate"]) \
        == (largest, second)
    assert "stuck" not in m and m["convergence"]["converged"]


def test_aggregates_moving_apart_never_touch_on_the_kernel():
    """Two BPCA aggregates set up for a collision, then sent apart: missed, although their
    relaxing bonds shed grains (momentum is exchanged only between the aggregates)."""
    import jkr_kernel
    from jkr_kernel import aggregates as agg

    mat = jkr_kernel.Material.ice()
    rng = np.random.default_rng(3)
    setup = agg.collision_setup(agg.bpca(30, R, rng), agg.bpca(30, R, rng), R, 5.0, seed=rng)
    v0 = -setup.velocities
    sim = jkr_kernel.Simulation(setup.positions, v0, setup.omegas, mat,
                                jkr_kernel.Effects(rolling=True, sliding=True, twisting=True),
                                ids=np.arange(1, 61))
    hist = RemnantHistory(setup.labels, 3000, sim.dt)
    hist.sample(sim.state())
    sim.run(3000, callback_every=100, callback=lambda s: hist.sample(s.state()) or True)
    st = sim.state()
    frag = fragments(60, np.asarray(st["contacts"]) - 1)
    c = classify(setup.labels, frag, setup.positions, st["positions"], v0, st["velocities"])
    assert c.outcome is Outcome.MISSED and hist.first_contact_step is None


def test_shattered_bpca_pair_on_the_kernel(tmp_path):
    from orchestrator import api

    m = api.run(_scene([20, 20], 300.0), tmp_path).metrics
    assert m["outcome"] == Outcome.FRAGMENTATION.value
    assert m["largest_remnant_over_larger_aggregate"] <= 0.2 and m["fragments"] >= 30


def test_bpca_500_at_100_m_s_fragments_without_growth(tmp_path):
    """The new user's case: both aggregates shattered.  Measured (bonds started at the JKR
    equilibrium, aggregates from seeds (1, 0) and (1, 1)): largest 0.064 of one aggregate, 755
    fragments, no grain shed before contact; 0.042 at two thirds of the run, so the debris is
    still re-accreting and the time check flags it (0.20 after three crossings).  The largest
    fragment of a shattered pair is chaotic: fused multiply-adds in the contact loop (a change
    at round-off) moved it from 0.064 to 0.132, so the bound is 0.25, far below the 0.94 of
    80 m/s and the 1 of growth, which is what separates the classes."""
    from orchestrator import api

    res = api.run(_scene([500, 500], 100.0), tmp_path)
    m = res.metrics
    assert m["outcome"] == Outcome.FRAGMENTATION.value and not m["net_growth"]
    assert m["largest_remnant_over_larger_aggregate"] < 0.25 and m["fragments"] > 500
    assert m["convergence"]["grains_detached_before_contact"] == 0
    assert not m["convergence"]["converged"]
    assert any("not converged in time" in w for w in res.warnings)
    assert (res.path / "remnant.csv").exists()


def test_bpca_300_at_60_m_s_fragments_with_growth(tmp_path):
    """A small stand-in for 4000 + 4000 at 100 m/s (fragmentation with growth, recorded in
    docs/physics.md): measured largest 1.303 of one aggregate, converged over 4 crossings."""
    from orchestrator import api

    res = api.run(_scene([300, 300], 60.0, crossings=4.0), tmp_path)
    m = res.metrics
    assert m["outcome"] == Outcome.FRAGMENTATION_GROWTH.value and m["net_growth"]
    assert 1.0 < m["largest_remnant_over_larger_aggregate"] < 2.0
    assert m["convergence"]["converged"] and res.warnings == []


def test_history_counts_grains_shed_before_contact_and_keeps_the_check_state():
    from orchestrator.post.dust_outcome import detachment_warning

    labels = np.repeat([0, 1], [4, 4])
    x, v = np.zeros((8, 3)), np.zeros((8, 3))
    hist = RemnantHistory(labels, 300, 1e-12)

    def state(step, pairs):  # contacts as 1-based ids, as the kernel gives them
        return {"step": step, "positions": x, "velocities": v,
                "contacts": np.array(pairs, dtype=np.int64).reshape(-1, 2) + 1}

    hist.sample(state(0, _bonds(0, 4) + _bonds(4, 4)))
    hist.sample(state(100, _bonds(0, 3) + _bonds(4, 4)))      # grain 3 left aggregate a
    hist.sample(state(200, _bonds(0, 3) + _bonds(4, 4) + [(2, 4)]))  # the aggregates touch
    hist.sample(state(250, [(0, 4)]))                           # shattering after contact
    assert hist.first_contact_step == 200 and hist.detached_before_contact == 1
    assert hist.check is not None and hist.check["step"] == 200  # first sample >= 2/3 of 300
    assert [r["fragments"] for r in hist.rows] == [2, 3, 2, 7]
    assert "1 grains" in detachment_warning(hist)[0]
    # the check state is classified when taken: its velocities and fragments are not kept
    assert set(hist.check) == {"positions", "step", "classification"}
    frag = fragments(8, np.array(_bonds(0, 3) + _bonds(4, 4) + [(2, 4)]))
    assert hist.check["classification"] == classify(labels, frag, x, x, v, v)


def test_history_checkpoint_round_trip_and_old_checkpoints():
    from orchestrator.post.dust_outcome import history_from_checkpoint, history_to_checkpoint

    labels = np.repeat([0, 1], [4, 4])
    rng = np.random.default_rng(7)
    x0, v0 = rng.random((8, 3)), rng.random((8, 3))
    x1, v1 = x0 + 0.1, v0 * 0.5
    hist = RemnantHistory(labels, 30, 1e-12)
    pairs = np.array(_bonds(0, 4) + _bonds(4, 4) + [(3, 4)], dtype=np.int64) + 1
    hist.sample({"step": 0, "positions": x0, "velocities": v0, "contacts": pairs})
    hist.sample({"step": 25, "positions": x1, "velocities": v1, "contacts": pairs})
    arrays, meta = history_to_checkpoint(hist)
    assert sorted(arrays) == ["check_positions", "start_positions", "start_velocity_sums"]
    assert arrays["start_velocity_sums"].shape == (2, 3)
    meta = json.loads(json.dumps(meta))     # the checkpoint's meta is JSON
    back = RemnantHistory(labels, 30, 1e-12)
    history_from_checkpoint(back, arrays, meta)
    assert back.check["classification"] == hist.check["classification"]
    assert back.check["step"] == 25 and np.array_equal(back.check["positions"], x1)
    # a checkpoint of the earlier layout (the start velocities, the check's velocities and
    # fragments as arrays)
    del meta["check_classification"]
    frag = fragments(8, pairs - 1)
    old = RemnantHistory(labels, 30, 1e-12)
    earlier = {"start_positions": x0, "start_velocities": v0, "check_positions": x1,
               "check_velocities": v1, "check_frag": frag}
    history_from_checkpoint(old, earlier, meta)
    assert old.check["classification"] == hist.check["classification"]
    assert np.array_equal(old.start["velocity_sums"], hist.start["velocity_sums"])
    # the sums give classify's class and the start means bit for bit
    assert classify(labels, frag, x0, x1, v0, v1) == hist.check["classification"]
    assert np.array_equal(hist.start["velocity_sums"][0] / 4, v0[:4].mean(axis=0))


def test_a_spilled_history_keeps_its_positions_in_files_and_classifies_the_same(tmp_path):
    from orchestrator.post.dust_outcome import (SpilledArray, history_from_checkpoint,
                                                history_to_checkpoint)

    labels = np.repeat([0, 1], [4, 4])
    rng = np.random.default_rng(8)
    x0, v0 = rng.random((8, 3)), rng.random((8, 3))
    x1, v1 = x0 + 0.1, v0 * 0.5
    pairs = np.array(_bonds(0, 4) + _bonds(4, 4) + [(3, 4)], dtype=np.int64) + 1
    kept, spilled = RemnantHistory(labels, 30, 1e-12), RemnantHistory(labels, 30, 1e-12, tmp_path)
    for hist in (kept, spilled):
        hist.sample({"step": 0, "positions": x0, "velocities": v0, "contacts": pairs})
        hist.sample({"step": 25, "positions": x1, "velocities": v1, "contacts": pairs})
    assert isinstance(spilled.start["positions"], SpilledArray)
    assert isinstance(spilled.check["positions"], SpilledArray)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(RemnantHistory.SPILL_FILES.values())
    assert spilled.check["classification"] == kept.check["classification"]
    assert np.asarray(spilled.start["positions"]).tobytes() == x0.tobytes()
    # the checkpoint holds the same bytes either way, and restores into a spilled history
    arrays, meta = history_to_checkpoint(spilled)
    path = tmp_path / "ck.npz"
    np.savez(path, **arrays)
    with np.load(path) as z:
        assert z["check_positions"].tobytes() == x1.tobytes()
        back = RemnantHistory(labels, 30, 1e-12, tmp_path / "again")
        (tmp_path / "again").mkdir()
        history_from_checkpoint(back, {k: z[k] for k in z.files}, json.loads(json.dumps(meta)))
    assert np.asarray(back.check["positions"]).tobytes() == x1.tobytes()
    back.drop_spilled()
    assert list((tmp_path / "again").iterdir()) == []


def test_a_run_with_spilled_positions_gives_the_same_metrics(tmp_path, monkeypatch):
    from orchestrator import api
    from orchestrator.engines import kernel

    scene = _scene([60, 60], 40.0)
    kept = api.run(copy.deepcopy(scene), tmp_path / "kept").metrics
    monkeypatch.setattr(kernel, "SPILL_FROM_GRAINS", 100)
    res = api.run(copy.deepcopy(scene), tmp_path / "spilled")
    assert res.metrics == kept
    assert not any(Path(res.run_dir).glob("remnant_*_positions.npy"))   # removed at the end


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fragments_are_scipys_connected_components(seed):
    # the union-find labels must be scipy's, label for label (fragment ranks break ties by
    # label, so a renumbering would change remnant.dump): random graphs with isolated
    # grains, repeated pairs and pairs in either order
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    rng = np.random.default_rng(seed)
    n = 3000
    idx = rng.integers(0, n, size=(1400, 2))
    idx = idx[idx[:, 0] != idx[:, 1]]
    idx = np.vstack([idx, idx[:50, ::-1]])
    ref = connected_components(coo_matrix((np.ones(len(idx)), (idx[:, 0], idx[:, 1])),
                                          shape=(n, n)), directed=False)[1]
    got = fragments(n, idx)
    assert got.dtype == np.int32 and np.array_equal(got, ref)
    assert np.array_equal(fragments(n, idx.astype(np.int32)), ref)
    assert np.array_equal(fragments(4, np.zeros((0, 2), np.int64)), np.arange(4))


def test_fragments_refuse_indices_outside_the_grains():
    with pytest.raises(ValueError, match="outside"):
        fragments(3, np.array([[0, 3]]))
