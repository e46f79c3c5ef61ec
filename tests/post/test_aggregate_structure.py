"""Structure observables of one aggregate and the compression against hit-and-stick, each
against a case with a known answer (orchestrator/post/aggregate_structure.py,
orchestrator/post/dust_compression.py)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import jkr_kernel.aggregates as agg
from orchestrator.post.aggregate_structure import (coordination_number, correlation_dimension,
                                                   filling_factor, radius_of_gyration,
                                                   rg_n_dimension)
from orchestrator.post.dust_compression import (first_contact_shift, hit_and_stick,
                                                impact_energy)

R = 1.0e-7


def chain(n: int) -> np.ndarray:
    x = np.zeros((n, 3))
    x[:, 0] = np.arange(n) * 2.0 * R
    return x


def fcc_sphere(radius_in_grains: float) -> np.ndarray:
    """Grains on an FCC lattice with touching neighbours (2 r apart) inside a sphere."""
    k = int(radius_in_grains) + 2
    g = np.mgrid[-k:k + 1, -k:k + 1, -k:k + 1].reshape(3, -1).T
    g = g[g.sum(axis=1) % 2 == 0] * math.sqrt(2.0) * R
    return g[np.linalg.norm(g, axis=1) <= radius_in_grains * R]


def test_chain_radius_of_gyration_and_filling_factor_are_exact():
    n = 101
    x = chain(n)
    # R_g of n equally spaced points a apart: a sqrt((n^2 - 1) / 12)
    rg = 2.0 * R * math.sqrt((n * n - 1) / 12.0)
    assert radius_of_gyration(x) == pytest.approx(rg, rel=1e-12, abs=0)
    assert filling_factor(n, R, rg) == pytest.approx(n * (R / (math.sqrt(5 / 3) * rg)) ** 3,
                                                     rel=1e-12, abs=0)
    assert filling_factor(n, R, rg, "Rg") / filling_factor(n, R, rg) == pytest.approx(
        (5 / 3) ** 1.5, rel=1e-12, abs=0)
    assert coordination_number(n, n - 1) == pytest.approx(2.0 * (n - 1) / n, rel=1e-12, abs=0)


def test_homogeneous_sphere_filling_factor_is_its_packing_fraction():
    # a compact FCC ball: the R_c definition reads the lattice's packing fraction
    # (pi / sqrt(18) = 0.7405) to within the surface roughness of a 14-grain radius ball
    x = fcc_sphere(14.0)
    phi = filling_factor(len(x), R, radius_of_gyration(x))
    assert phi == pytest.approx(math.pi / math.sqrt(18.0), rel=0.05, abs=0)


def test_correlation_dimension_of_a_chain_is_one():
    # 1.08: the fit starts at 3 r, where the discrete count (3 grains within 1.5 diameters)
    # still reads above the continuum line
    assert correlation_dimension(chain(200), R) == pytest.approx(1.0, abs=0.1)


def test_correlation_dimension_of_a_compact_sphere_is_near_three():
    # 2.93 for 2000 grains; the balls about grains within R_g of the centre still reach the
    # surface (documented bias, 2.77 at 5979 grains): far above any fractal aggregate
    assert correlation_dimension(fcc_sphere(14.0), R) == pytest.approx(3.0, abs=0.15)
    assert correlation_dimension(fcc_sphere(20.0), R) == pytest.approx(3.0, abs=0.3)


def test_correlation_dimension_of_bcca_is_near_two():
    # BCCA: D ~ 1.9 from the hierarchy fit (jkr_kernel/README.md); the correlation fit of
    # single 1024-grain aggregates reads 1.84-2.02, their mean within 0.15 of 1.95
    d = [correlation_dimension(agg.bcca(1024, R, seed=s), R) for s in (1, 2, 3, 4)]
    assert np.mean(d) == pytest.approx(1.95, abs=0.15)
    assert max(d) < 2.3 and min(d) > 1.6


def test_too_small_aggregates_have_no_dimension():
    assert correlation_dimension(chain(2), R) is None


def test_rg_n_dimension_known_answers():
    # two chains of n merge end to end into one of 2n: R_g ~ N -> D -> 1
    n = 200
    d_chain = rg_n_dimension(n, radius_of_gyration(chain(n)), 2 * n,
                             radius_of_gyration(chain(2 * n)))
    assert d_chain == pytest.approx(1.0, abs=1e-4)
    # homogeneous spheres: R_g ~ N^(1/3) -> D = 3 exactly for continuum balls
    rg1 = math.sqrt(3 / 5) * 1.0
    rg2 = math.sqrt(3 / 5) * 2 ** (1 / 3)
    assert rg_n_dimension(1000, rg1, 2000, rg2) == pytest.approx(3.0, rel=1e-12, abs=0)
    # BCCA hierarchy levels: every merger of two equal clusters
    res = agg.bcca(1024, R, seed=5, return_hierarchy=True)
    d = [rg_n_dimension(res.level_sizes[k], float(np.mean(res.level_rg[k])),
                        res.level_sizes[k + 1], float(np.mean(res.level_rg[k + 1])))
         for k in range(4, len(res.level_sizes) - 1)]
    assert np.mean(d) == pytest.approx(1.9, abs=0.3)
    assert rg_n_dimension(100, 2.0, 200, 1.9) is None  # compressed below the parents


def test_impact_energy_of_two_4096_grain_ice_bcca_is_e_roll_at_033_m_s():
    # docs/physics.md, section 3: E_imp = E_roll at 0.33 m/s for two 4096-grain ice BCCA
    import jkr_kernel

    ice = jkr_kernel.Material.ice()
    v = math.sqrt(2.0 * ice.e_roll / (ice.mass * 4096 / 2))
    assert impact_energy(4096, 4096, ice.mass, v) == pytest.approx(ice.e_roll, rel=1e-12, abs=0)
    assert v == pytest.approx(0.33, abs=0.005)


def test_first_contact_shift_of_two_grains_head_on_and_offset():
    a = np.zeros((1, 3))
    b = np.array([[10.0 * R, 0.0, 0.0]])
    u = np.array([-1.0, 0.0, 0.0])
    assert first_contact_shift(a, b, u, 2 * R) == pytest.approx(8.0 * R, rel=1e-12, abs=0)
    off = np.array([[10.0 * R, R, 0.0]])  # offset r: contact at |x| = sqrt(4 - 1) r
    assert first_contact_shift(a, off, u, 2 * R) == pytest.approx((10 - math.sqrt(3)) * R,
                                                                   rel=1e-12, abs=0)
    assert first_contact_shift(a, np.array([[10 * R, 3 * R, 0.0]]), u, 2 * R) is None


def test_hit_and_stick_of_two_chains_is_one_chain():
    a = chain(50)
    b = chain(50) + np.array([200.0 * R, 0.0, 0.0])
    x0 = np.vstack([a, b])
    labels = np.repeat([0, 1], 50)
    v0 = np.zeros_like(x0)
    v0[:50, 0] = 1.0
    v0[50:, 0] = -1.0
    hs = hit_and_stick(x0, v0, labels, R)
    assert radius_of_gyration(hs) == pytest.approx(radius_of_gyration(chain(100)), rel=1e-9,
                                                   abs=0)
    assert hit_and_stick(x0, np.zeros_like(x0), labels, R) is None


def test_correlation_dimension_is_the_per_centre_count_bit_for_bit():
    # the two-tree count must give the very number of the per-centre ball queries it
    # replaced (sum of the counts, minus the centres themselves, over the centres)
    from scipy.spatial import cKDTree

    from orchestrator.post.aggregate_structure import radius_of_gyration

    x = agg.bpca(1500, R, seed=5)
    rg = radius_of_gyration(x)
    s = np.geomspace(3 * R, rg, 12)
    centres = x[np.linalg.norm(x - x.mean(axis=0), axis=1) <= rg]
    tree = cKDTree(x)
    c = np.array([(tree.query_ball_point(centres, si, return_length=True) - 1).mean()
                  for si in s])
    assert correlation_dimension(x, R) == float(np.polyfit(np.log(s), np.log(c), 1)[0])


def test_first_contact_shift_in_blocks_is_the_all_pairs_one(monkeypatch):
    # a's grains are taken a block at a time (bounded memory); the smallest shift over the
    # blocks must be the one over all shadow pairs at once, bit for bit
    import orchestrator.post.dust_compression as dc
    from scipy.spatial import cKDTree

    a = agg.bpca(300, R, seed=8)
    b = agg.bpca(300, R, seed=9) + np.array([40 * R, 1.5 * R, 0.0])
    u = np.array([-1.0, 0.0, 0.0])
    e1, e2 = dc._perpendicular_frame(u)
    pa, pb = np.column_stack([a @ e1, a @ e2]), np.column_stack([b @ e1, b @ e2])
    best = math.inf
    for i, js in enumerate(cKDTree(pa).query_ball_tree(cKDTree(pb), 2 * R)):
        if js:
            d = b[js] - a[i]
            along = d @ u
            disc = (2 * R)**2 - ((d**2).sum(axis=1) - along**2)
            s = -along - np.sqrt(np.maximum(disc, 0.0))
            ok = (disc >= 0) & (s >= -1e-12 * 2 * R)
            if ok.any():
                best = min(best, float(s[ok].min()))
    monkeypatch.setattr(dc, "_SHADOW_BLOCK", 7)
    assert math.isfinite(best) and first_contact_shift(a, b, u, 2 * R) == max(best, 0.0)
