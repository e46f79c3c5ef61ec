"""BAM generator (jkr_kernel/migration.py): reproducible from a seed, exact contacts, no
overlaps, and the coordination number / filling factor its options choose (measured)."""
from __future__ import annotations

import numpy as np
import pytest

import jkr_kernel.aggregate_cache as C
import jkr_kernel.migration as M
from jkr_kernel.aggregates import contact_pairs, filling_factor

R = 1.0e-7


def _measured(x: np.ndarray) -> tuple[float, float]:
    z = 2.0 * len(contact_pairs(x, R, tol=1e-6)) / len(x)
    return filling_factor(x, R, "Rc"), z


def test_same_seed_same_aggregate_and_options_matter():
    a = M.bam(80, R, seed=3, migrations=1.5, launch_disk=0.5)
    assert np.array_equal(a, M.bam(80, R, seed=3, migrations=1.5, launch_disk=0.5))
    assert not np.array_equal(a, M.bam(80, R, seed=4, migrations=1.5, launch_disk=0.5))
    assert not np.array_equal(a, M.bam(80, R, seed=3, migrations=1.0, launch_disk=0.5))


@pytest.mark.parametrize("migrations", [0.0, 1.0, 2.0])
def test_contacts_are_exact_and_nothing_overlaps(migrations):
    x = M.bam(120, R, seed=1, migrations=migrations, launch_disk=0.5)
    d = np.linalg.norm(x[:, None] - x[None], axis=2)[np.triu_indices(len(x), 1)]
    assert d.min() >= 2.0 * R * (1.0 - 1e-9)                    # no overlaps
    touching = d[d <= 2.0 * R * (1.0 + 1e-6)]
    assert np.abs(touching / (2.0 * R) - 1.0).max() < 1e-9     # contacts at 2 r
    # connected: every grain arrived touching the aggregate
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    p = contact_pairs(x, R, tol=1e-6)
    g = coo_matrix((np.ones(len(p)), (p[:, 0], p[:, 1])), shape=(len(x), len(x)))
    assert connected_components(g, directed=False)[0] == 1


def test_coordination_follows_the_migrations():
    # each added grain brings 1 + migrations contacts: Z ~ 2 (1 + migrations), a little less
    # where a migration finds no free place, a little more for chance contacts
    for m, z_expected in ((0.0, 2.0), (1.0, 4.0), (2.0, 6.0)):
        _, z = _measured(M.bam(200, R, seed=2, migrations=m))
        assert z == pytest.approx(z_expected, abs=0.25)


def test_filling_factor_spans_bpca_to_compact():
    # BPCA-like (no migration, full disk) ~0.14 like bpca() (0.136 at N = 4000); two
    # migrations with a half disk above 0.4 (0.50 at N = 300)
    phi_low, _ = _measured(M.bam(300, R, seed=1, migrations=0.0, launch_disk=1.0))
    phi_high, _ = _measured(M.bam(300, R, seed=1, migrations=2.0, launch_disk=0.5))
    assert 0.10 < phi_low < 0.18
    assert phi_high > 0.4


def test_options_are_checked():
    with pytest.raises(ValueError, match="migrations"):
        M.bam(10, R, migrations=2.5)
    with pytest.raises(ValueError, match="launch_disk"):
        M.bam(10, R, launch_disk=-0.1)


def test_bam_is_cached_under_its_options(tmp_path, monkeypatch):
    opts = {"migrations": 2.0, "launch_disk": 0.5}
    x = C.cached_aggregate("BAM", 60, R, seed=(5, 0), root=tmp_path, options=opts)
    assert np.array_equal(x, M.bam(60, R, np.random.default_rng((5, 0)), **opts))
    path = C.cache_path(tmp_path, "BAM", 60, R, (5, 0), options=opts)
    assert path.is_file() and "migrations2.0" in path.name

    def no_generation(*args, **kwargs):
        raise AssertionError("generated again instead of reading the cache")

    monkeypatch.setattr(M, "bam", no_generation)
    assert np.array_equal(C.cached_aggregate("BAM", 60, R, seed=(5, 0), root=tmp_path,
                                             options=opts), x)
    with pytest.raises(AssertionError, match="generated again"):
        C.cached_aggregate("BAM", 60, R, seed=(5, 0), root=tmp_path,
                           options={"migrations": 1.0, "launch_disk": 0.5})
    with pytest.raises(ValueError, match="takes none"):
        C.cached_aggregate("BPCA", 60, R, seed=1, options=opts)
    # BPCA / BCCA keys are those of before (no options in the name)
    assert C.cache_key("BPCA", 50, R, (4, 1)) == f"bpca_n50_r{R!r}_seed4-1_v2"
