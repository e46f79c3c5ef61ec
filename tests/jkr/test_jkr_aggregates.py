"""BCCA / BPCA generators and structure diagnostics (definitions in jkr_kernel/aggregates.py)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from jkr import _aggregates_reference as ref
from jkr_kernel import aggregate_cache as C
from jkr_kernel import aggregates as A

R = 1e-7


@pytest.fixture(scope="module")
def bcca_set():
    return [A.bcca(1024, R, seed=s, return_hierarchy=True) for s in range(4)]


@pytest.fixture(scope="module")
def bpca4000():
    return A.bpca(4000, R, seed=1)


def test_bcca_structure(bcca_set):
    d_pooled = A.bcca_fractal_dimension(bcca_set)
    singles = [A.bcca_fractal_dimension(q) for q in bcca_set]
    x = bcca_set[0].positions
    info = A.describe(x, R)
    print(f"\nBCCA N=1024: D (pooled over 4, levels N >= 16) = {d_pooled:.3f}; single: "
          + ", ".join(f"{d:.3f}" for d in singles) + f"; {info}")
    assert 1.8 <= d_pooled <= 2.1
    for q in bcca_set:
        # every contact at 2r to round-off, no overlaps; a tree: N - 1 contacts
        assert A.contact_distance_error(q.positions, R) < 1e-12
        assert len(A.contact_pairs(q.positions, R)) == 1023
    # a count over N: exact up to the division's round-off
    assert info["coordination_number"] == pytest.approx(2 * 1023 / 1024, rel=0, abs=1e-12)


def test_bpca_structure(bpca4000):
    x = bpca4000
    info = A.describe(x, R)
    d = A.growth_fractal_dimension(x, min_size=256)
    print(f"\nBPCA N=4000: D (R_g of the growth sequence, N = 256..4000) = {d:.3f}; "
          f"phi(R_c = sqrt(5/3) R_g) = {info['filling_factor_Rc']:.4f}, "
          f"phi(R_g) = {info['filling_factor_Rg']:.4f}, C = {info['coordination_number']:.4f}")
    assert 2.8 <= d <= 3.3                     # ~3 (homogeneous); 3.13 measured (finite size)
    assert 0.12 <= info["filling_factor_Rc"] <= 0.17   # Kozasa et al.: -> 0.15 for large N
    # the same R_g in both definitions: equal to round-off (~1e-16 relative)
    assert info["filling_factor_Rg"] == pytest.approx((5 / 3) ** 1.5 * info["filling_factor_Rc"],
                                                      rel=1e-12, abs=1e-15)
    assert info["contact_distance_error"] < 1e-12
    assert info["coordination_number"] == pytest.approx(2 * 3999 / 4000, rel=0, abs=1e-12)


def test_generators_are_reproducible():
    a = A.bpca(200, R, seed=42)
    b = A.bpca(200, R, seed=np.random.default_rng(42))
    assert np.array_equal(a, b)
    assert not np.array_equal(a, A.bpca(200, R, seed=43))
    c1 = A.bcca(64, R, seed=5)
    c2 = A.bcca(64, R, seed=5)
    assert np.array_equal(c1, c2)
    with pytest.raises(ValueError, match="power of two"):
        A.bcca(100, R)


def test_collision_setup():
    a = A.bpca(300, R, seed=1)
    b = A.bpca(200, R, seed=2)
    c = A.collision_setup(a, b, R, v_rel=10.0, impact_parameter=3 * R, seed=9, gap=0.5 * R)
    x, v = c.positions, c.velocities
    from scipy.spatial import cKDTree
    xa, xb = x[c.labels == 0], x[c.labels == 1]
    d, _ = cKDTree(xa).query(xb)
    # closest pair 2r + gap apart: set by a square root of round-off-level differences, 1e-15
    # relative measured
    assert d.min() == pytest.approx(2.5 * R, rel=1e-9, abs=1e-20)
    # centre of mass at rest, relative speed 10 m/s along x
    assert np.abs(v.sum(axis=0)).max() < 1e-9
    # sums of two exact fractions of v_rel: round-off only
    assert v[c.labels == 0, 0].mean() - v[c.labels == 1, 0].mean() == pytest.approx(
        10.0, rel=1e-12, abs=1e-12)
    # internal contacts preserved (rigid placement)
    assert A.contact_distance_error(xa, R) < 1e-12
    c2 = A.collision_setup(a, b, R, v_rel=10.0, impact_parameter=3 * R, seed=9, gap=0.5 * R)
    assert np.array_equal(c.positions, c2.positions)


# ----------------------------------------------------------- grid search against brute force
def _touches_earlier(x: np.ndarray, radius: float) -> np.ndarray:
    """For each grain k >= 1: does it touch a grain i < k at 2 r to 1e-12 relative?"""
    p = A.contact_pairs(x, radius, tol=1e-9)
    d = np.linalg.norm(x[p[:, 1]] - x[p[:, 0]], axis=1)
    ok = np.zeros(len(x), bool)
    ok[p[np.abs(d / (2 * radius) - 1) < 1e-12, 1]] = True
    return ok[1:]


def _overlaps(x: np.ndarray, radius: float) -> int:
    # pairs closer than 2 r beyond round-off (contacts are exact to ~1e-14 relative)
    return len(cKDTree(x).query_pairs(2 * radius * (1 - 1e-12)))


def test_bpca_grid_search_is_exact(monkeypatch):
    # the grid only chooses which grains a shot is tested against: a cell as large as the
    # aggregate (every grain tested, brute force) must give the same aggregate bit for bit
    x = A.bpca(400, R, seed=7)
    monkeypatch.setattr(A, "_BPCA_CELL", 1000.0)
    brute = A.bpca(400, R, seed=7)
    monkeypatch.setattr(A, "_BPCA_CELL", 0.75)
    fine = A.bpca(400, R, seed=7)
    assert np.array_equal(x, brute) and np.array_equal(x, fine)
    assert _touches_earlier(x, R).all()
    assert _overlaps(x, R) == 0


def test_bpca_prefix_is_the_smaller_aggregate():
    big = A.bpca(300, R, seed=3)[:200]
    small = A.bpca(200, R, seed=3)
    # same grains up to the centring of each (round-off of the mean: ~1e-22 m measured)
    assert np.allclose(big - big.mean(axis=0), small, rtol=0, atol=1e-9 * R)


def test_bpca_statistics_match_the_brute_force_generator():
    # the reference draws one shot at a time from an exact extent, the grid generator draws in
    # batches from an extent bound: different aggregates per seed, the same distribution
    n, seeds = 400, range(8)
    new = [A.bpca(n, R, seed=s) for s in seeds]
    old = [ref.bpca_reference(n, R, seed=s) for s in seeds]
    for x in new:
        assert _touches_earlier(x, R).all()
        assert _overlaps(x, R) == 0
        assert A.coordination_number(x, R) == pytest.approx(2 * (n - 1) / n, rel=0, abs=1e-12)
    for stat in (lambda x: A.filling_factor(x, R), lambda x: A.radius_of_gyration(x) / R):
        a, b = np.array([stat(x) for x in new]), np.array([stat(x) for x in old])
        spread = np.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b))
        # means agree within 3 standard errors of their difference
        assert abs(a.mean() - b.mean()) < 3 * spread, (a.mean(), b.mean(), spread)


def test_bcca_matches_the_brute_force_generator():
    # same random stream, same contact rule: the same aggregates to round-off (measured
    # 8e-14 r at N = 1024); a hit decided differently by round-off would differ by ~r
    for s in range(3):
        x = A.bcca(256, R, seed=s)
        x0 = ref.bcca_reference(256, R, seed=s)
        assert np.abs(x - x0).max() < 1e-9 * R
        assert _overlaps(x, R) == 0
        assert len(A.contact_pairs(x, R)) == 255


def test_collision_setup_matches_the_dense_placement():
    a, b = A.bpca(300, R, seed=1), A.bpca(250, R, seed=2)
    cases = [dict(impact_parameter=0.0, gap=0.05 * R), dict(impact_parameter=3 * R, gap=0.5 * R),
             dict(impact_parameter=1e-6), dict(impact_parameter=1e-4)]   # last: no overlap in y
    for k, kw in enumerate(cases):
        c = A.collision_setup(a, b, R, 20.0, seed=k, **kw)
        c0 = ref.collision_setup_reference(a, b, R, 20.0, seed=k, **kw)
        # same pairs, same arithmetic (projections on the y, z axes are exact): bit for bit
        assert np.array_equal(c.positions, c0.positions)
        assert np.array_equal(c.velocities, c0.velocities)


def test_generator_input_errors():
    with pytest.raises(ValueError, match="n = 0"):
        A.bpca(0, R)
    with pytest.raises(ValueError, match="whole number"):
        A.bpca(2.5, R)
    with pytest.raises(ValueError, match="radius"):
        A.bpca(10, -1.0)
    a = A.bpca(20, R, seed=1)
    with pytest.raises(ValueError, match="agg_b"):
        A.collision_setup(a, a[:, :2], R, 1.0)
    with pytest.raises(ValueError, match="gap"):
        A.collision_setup(a, a, R, 1.0, gap=float("nan"))


# ------------------------------------------------------------------------- aggregate cache
def test_aggregate_cache_reads_the_stored_file(tmp_path, monkeypatch):
    x1 = C.cached_aggregate("BPCA", 50, R, seed=(4, 1), root=tmp_path)
    path = C.cache_path(tmp_path, "BPCA", 50, R, (4, 1))
    assert path.is_file() and path.parent == tmp_path / "cache" / "aggregates"
    assert not list(path.parent.glob("*.tmp"))                 # renamed into place

    def no_generation(*args, **kwargs):
        raise AssertionError("generated again instead of reading the cache")

    monkeypatch.setattr(A, "bpca", no_generation)
    assert np.array_equal(C.cached_aggregate("BPCA", 50, R, seed=(4, 1), root=tmp_path), x1)
    # another seed, radius or generator version is another file: generated (and refused here)
    for kw in (dict(seed=(4, 2)), dict(radius=2 * R)):
        args = dict(seed=(4, 1), radius=R) | kw
        with pytest.raises(AssertionError, match="generated again"):
            C.cached_aggregate("BPCA", 50, args["radius"], seed=args["seed"], root=tmp_path)
    monkeypatch.setitem(A.GENERATOR_VERSION, "BPCA", A.GENERATOR_VERSION["BPCA"] + 1)
    with pytest.raises(AssertionError, match="generated again"):
        C.cached_aggregate("BPCA", 50, R, seed=(4, 1), root=tmp_path)


def test_aggregate_cache_generates_what_the_generator_gives(tmp_path, monkeypatch):
    x = C.cached_aggregate("BCCA", 32, R, seed=9, root=tmp_path)
    assert np.array_equal(x, A.bcca(32, R, seed=9))
    # root from the environment; without a root nothing is written
    monkeypatch.setenv(C.ROOT_ENV, str(tmp_path / "env"))
    C.cached_aggregate("BCCA", 32, R, seed=9)
    assert C.cache_path(tmp_path / "env", "BCCA", 32, R, 9).is_file()
    monkeypatch.delenv(C.ROOT_ENV)
    assert np.array_equal(C.cached_aggregate("bcca", 32, R, seed=9), x)
    # a damaged file is regenerated and replaced
    path = C.cache_path(tmp_path, "BCCA", 32, R, 9)
    path.write_bytes(b"not an npz")
    assert np.array_equal(C.cached_aggregate("BCCA", 32, R, seed=9, root=tmp_path), x)
    with pytest.raises(ValueError, match="seed"):
        C.cached_aggregate("BCCA", 32, R, seed=np.random.default_rng(1), root=tmp_path)
    with pytest.raises(ValueError, match="structure"):
        C.cached_aggregate("DLA", 32, R, seed=1, root=tmp_path)


def test_collision_setup_memory_is_linear():
    # 2 x 20,000 grains: the dense placement needed N_a x N_b arrays (~16 GB); the grid needs
    # ~110 bytes per grain (measured at 2 x 256,000), here < 10 MB; 200 MB leaves room for the
    # allocator's rounding and the interpreter
    import resource

    a, b = A.bpca(20_000, R, seed=1), A.bpca(20_000, R, seed=2)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    c = A.collision_setup(a, b, R, 20.0, seed=3, gap=0.05 * R)
    grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - before
    assert grown < 200e6
    d, _ = cKDTree(c.positions[c.labels == 0]).query(c.positions[c.labels == 1])
    # closest pair 2r + gap apart (1e-15 relative measured)
    assert d.min() == pytest.approx(2.05 * R, rel=1e-9, abs=1e-20)


def test_bonded_at_equilibrium_puts_every_bond_at_the_overlap():
    from jkr_kernel.aggregates import bonded_at_equilibrium, bpca, contact_pairs

    r, overlap = 1e-7, 1.6e-10
    x = bpca(400, r, seed=3)
    bonds = contact_pairs(x, r)
    y = bonded_at_equilibrium(x, r, overlap)
    d = np.linalg.norm(y[bonds[:, 0]] - y[bonds[:, 1]], axis=1)
    # every bond exactly 2r - overlap apart, to round-off of the scaling (1e-16 relative of 2r)
    assert np.max(np.abs(d - (2 * r - overlap))) < 1e-12 * r
    assert np.allclose(y.mean(axis=0), x.mean(axis=0), rtol=0, atol=1e-12 * r)
    with pytest.raises(ValueError, match="overlap"):
        bonded_at_equilibrium(x, r, 2 * r)
