"""BCCA / BPCA generators and structure diagnostics (definitions in jkr_kernel/aggregates.py)."""
from __future__ import annotations

import numpy as np
import pytest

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
    assert info["coordination_number"] == pytest.approx(2 * 1023 / 1024, rel=1e-12, abs=0)


def test_bpca_structure(bpca4000):
    x = bpca4000
    info = A.describe(x, R)
    d = A.growth_fractal_dimension(x, min_size=256)
    print(f"\nBPCA N=4000: D (R_g of the growth sequence, N = 256..4000) = {d:.3f}; "
          f"phi(R_c = sqrt(5/3) R_g) = {info['filling_factor_Rc']:.4f}, "
          f"phi(R_g) = {info['filling_factor_Rg']:.4f}, C = {info['coordination_number']:.4f}")
    assert 2.8 <= d <= 3.3                     # ~3 (homogeneous); 3.13 measured (finite size)
    assert 0.12 <= info["filling_factor_Rc"] <= 0.17   # Kozasa et al.: -> 0.15 for large N
    assert info["filling_factor_Rg"] == pytest.approx((5 / 3) ** 1.5 * info["filling_factor_Rc"], rel=1e-12, abs=0)
    assert info["contact_distance_error"] < 1e-12
    assert info["coordination_number"] == pytest.approx(2 * 3999 / 4000, rel=1e-12, abs=0)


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
    assert d.min() == pytest.approx(2.5 * R, rel=1e-6, abs=0)       # closest pair 2r + gap apart
    # centre of mass at rest, relative speed 10 m/s along x
    assert np.abs(v.sum(axis=0)).max() < 1e-9
    assert v[c.labels == 0, 0].mean() - v[c.labels == 1, 0].mean() == pytest.approx(10.0, rel=1e-12, abs=0)
    # internal contacts preserved (rigid placement)
    assert A.contact_distance_error(xa, R) < 1e-12
    c2 = A.collision_setup(a, b, R, v_rel=10.0, impact_parameter=3 * R, seed=9, gap=0.5 * R)
    assert np.array_equal(c.positions, c2.positions)
