"""The kernel's fixed-radius pair search (neighbors.pairs_within), which replaced scipy's k-d
tree in the set-up and the Simulation so that a kernel run does not load scipy.spatial: the
same pairs as the k-d tree (scipy as the independent reference), pairs exactly at the reach
kept, far-apart clusters (the folded grid) found, and a whole small collision run without
scipy.spatial or trimesh in the process."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from scipy.spatial import cKDTree

from jkr_kernel.neighbors import pairs_within


def _tree_pairs(x: np.ndarray, reach: float) -> np.ndarray:
    p = cKDTree(x).query_pairs(reach, output_type="ndarray").astype(np.int64)
    return p[np.lexsort((p[:, 1], p[:, 0]))]


@pytest.mark.parametrize("n, reach", [(2000, 0.05), (3000, 0.12), (50, 0.3)])
def test_same_pairs_as_a_kd_tree(n, reach):
    x = np.random.default_rng(n).random((n, 3))
    got = pairs_within(x, reach)
    assert got.dtype == np.int64 and got.shape[1] == 2
    assert np.all(got[:, 0] < got[:, 1])
    assert len(got) > 0
    assert np.array_equal(got, _tree_pairs(x, reach))


def test_pairs_at_exactly_the_reach_are_kept():
    # a cubic lattice of spacing 0.5 (exact in binary): 3 * 4 * 4 * 3 nearest-neighbour pairs
    g = np.arange(4) * 0.5
    x = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T.copy()
    assert len(pairs_within(x, 0.5)) == 3 * 4 * 4 * 3
    assert len(pairs_within(x, 0.4999)) == 0


def test_far_apart_clusters_fold_the_grid_and_lose_nothing():
    rng = np.random.default_rng(3)
    x = np.vstack([rng.random((400, 3)), rng.random((400, 3)) + [1e4, 0, 0],
                   rng.random((400, 3)) + [0, -3e5, 7e3]])
    got = pairs_within(x, 0.1)
    assert np.array_equal(got, _tree_pairs(x, 0.1))
    assert len(got) > 500


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="reach"):
        pairs_within(np.zeros((3, 3)), 0.0)
    with pytest.raises(ValueError, match="shape"):
        pairs_within(np.zeros((3, 2)), 1.0)
    assert pairs_within(np.zeros((1, 3)), 1.0).shape == (0, 2)


def test_a_kernel_collision_loads_neither_scipy_spatial_nor_trimesh():
    code = textwrap.dedent("""
        import sys
        import orchestrator  # noqa: F401  (every scene kind registered)
        from jkr_kernel import Effects, Material, Simulation
        from jkr_kernel import aggregates as A
        m = Material.ice()
        a = A.bpca(60, m.radius, seed=1)
        b = A.bpca(60, m.radius, seed=2)
        c = A.collision_setup(a, b, m.radius, 20.0, seed=3, gap=0.05 * m.radius)
        A.coordination_number(a, m.radius)
        sim = Simulation(c.positions, c.velocities, c.omegas, m, Effects(), dt=0.02 * m.jkr_time)
        sim.run(20)
        print(sorted(k for k in ("scipy.spatial", "trimesh", "meshio") if k in sys.modules))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_the_command_line_run_path_holds_no_pandas_matplotlib_or_h5py():
    """A kernel run's loop holds the CLI, the scene, the engine and the kernel, not the table
    and plotting libraries (pandas alone is 32 MiB resident, 65 B per grain at 512,000 grains):
    those are imported where a report or the end-of-run analysis needs them."""
    code = textwrap.dedent("""
        import sys
        import orchestrator.cli, orchestrator.api, orchestrator.engines.kernel  # noqa: F401
        import orchestrator.engines.kernel_setup, orchestrator.post.dust_outcome  # noqa: F401
        print(sorted(k for k in ("pandas", "matplotlib", "h5py", "trimesh") if k in sys.modules))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"
