"""Shared metrics against analytic values."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import integrate

from orchestrator.post import DumpReader, read_dump
from orchestrator.post.frame import Box
from orchestrator.post.metrics import (
    _rect_disk_area,
    bed_height,
    contact_pairs,
    coordination_numbers,
    interior_mask,
    kinetic_energy,
    masses_from_radii,
    mean_coordination,
    porosity_in_window,
    solid_fraction_profile,
    sphere_box_volumes,
    sphere_inertias,
    surface_height_map,
    track_ids,
)

DATA = Path(__file__).parent / "data"
V1 = 4.0 / 3.0 * np.pi


def cubic_lattice(n: tuple[int, int, int], r: float, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Centres of a simple cubic packing of touching spheres, n cells per axis."""
    axes = [origin[k] + r + 2 * r * np.arange(n[k]) for k in range(3)]
    g = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([a.ravel() for a in g])


# ----------------------------------------------------------------------------- volumes


@pytest.mark.parametrize(
    "lo, hi, fraction",
    [
        ([-2, -2, -2], [2, 2, 2], 1.0),  # fully inside
        ([-2, -2, 0], [2, 2, 2], 0.5),  # hemisphere, z face
        ([0, -2, -2], [2, 2, 2], 0.5),  # hemisphere, x face
        ([-2, -2, -2], [2, 0, 2], 0.5),  # hemisphere, y face (upper side)
        ([0, 0, -2], [2, 2, 2], 0.25),  # quarter at an edge (x, y)
        ([0, -2, 0], [2, 2, 2], 0.25),  # quarter at an edge (x, z)
        ([-2, 0, -2], [2, 2, 0], 0.25),  # quarter at an edge (y, z)
        ([0, 0, 0], [2, 2, 2], 0.125),  # eighth at a corner
        ([-2, -2, -2], [0, 0, 0], 0.125),  # the opposite corner
        ([3, -2, -2], [4, 2, 2], 0.0),  # outside
    ],
)
def test_sphere_box_special_cases(lo, hi, fraction):
    v = sphere_box_volumes([[0.0, 0.0, 0.0]], 1.0, lo, hi)[0]
    assert v == pytest.approx(fraction * V1, rel=1e-10, abs=1e-15)


@pytest.mark.parametrize("h", [0.05, 0.3, 1.0, 1.7])
def test_spherical_cap(h):
    r = 0.002
    v = sphere_box_volumes([[0.0, 0.0, 0.0]], r, [-1, -1, r - h * r], [1, 1, 1])[0]
    cap = np.pi * (h * r) ** 2 * (3 * r - h * r) / 3
    assert v == pytest.approx(cap, rel=1e-13, abs=0)


def _reference_volume(c, r, lo, hi) -> float:
    """Independent adaptive integration of the exact disk-rectangle area along z."""
    a0, a1 = np.asarray(lo) - c, np.asarray(hi) - c

    def area(z):
        rho = np.sqrt(max(r * r - z * z, 0.0))
        return float(_rect_disk_area(np.array(a0[0]), np.array(a1[0]), np.array(a0[1]), np.array(a1[1]),
                                     np.array(rho)))

    zl, zh = max(a0[2], -r), min(a1[2], r)
    if zh <= zl:
        return 0.0
    d = [abs(a0[0]), abs(a1[0]), abs(a0[1]), abs(a1[1])] + [np.hypot(x, y) for x in (a0[0], a1[0]) for y in (a0[1], a1[1])]
    pts = [p for p in (s * np.sqrt(r * r - di * di) for di in d if di < r for s in (-1, 1)) if zl < p < zh]
    val, _ = integrate.quad(area, zl, zh, points=sorted(pts) or None, epsabs=0, epsrel=1e-13, limit=400)
    return val


def test_sphere_box_against_independent_integration():
    rng = np.random.default_rng(7)
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.8, 0.6])
    centres = rng.uniform(-0.2, 1.2, size=(40, 3))
    radii = rng.uniform(0.05, 0.4, size=40)
    got = sphere_box_volumes(centres, radii, lo, hi)
    ref = np.array([_reference_volume(c, r, lo, hi) for c, r in zip(centres, radii)])
    full = V1 * radii**3
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-10 * full.max())
    assert np.all(got <= full * (1 + 1e-12)) and np.all(got >= 0)


def test_random_packing_against_monte_carlo():
    rng = np.random.default_rng(11)
    n = 300
    centres = rng.uniform(0, 1, size=(n, 3))
    radii = rng.uniform(0.02, 0.06, size=n)
    lo, hi = np.array([0.1, 0.2, 0.15]), np.array([0.8, 0.9, 0.7])
    exact = sphere_box_volumes(centres, radii, lo, hi).sum()
    # Monte Carlo of the summed indicator (overlaps counted twice, as the metric does)
    from scipy.spatial import cKDTree

    m = 400_000
    pts = rng.uniform(lo, hi, size=(m, 3))
    tree = cKDTree(centres)
    neighbours = tree.query_ball_point(pts, r=radii.max())
    count = 0
    for p, idx in zip(pts, neighbours):
        if idx:
            d = np.linalg.norm(centres[idx] - p, axis=1)
            count += int(np.sum(d < radii[idx]))
    vw = np.prod(hi - lo)
    mc = count / m * vw
    sigma = np.sqrt(count) / m * vw
    assert abs(mc - exact) < 4 * sigma
    assert porosity_in_window(centres, radii, lo, hi) == pytest.approx(1 - exact / vw, rel=1e-14, abs=0)


def test_lattice_porosity_for_any_window_offset():
    r = 0.001
    centres = cubic_lattice((8, 8, 8), r)
    rng = np.random.default_rng(3)
    for _ in range(5):
        lo = 2 * r * (1 + 2 * rng.random(3))
        hi = lo + 2 * r * np.array([3, 4, 2])  # whole periods: exactly pi/6 solid
        assert porosity_in_window(centres, np.full(len(centres), r), lo, hi) == pytest.approx(1 - np.pi / 6, abs=1e-12)


def test_porosity_empty_and_invalid_window():
    assert porosity_in_window(np.empty((0, 3)), np.empty(0), [0, 0, 0], [1, 1, 1]) == 1.0
    with pytest.raises(ValueError):
        porosity_in_window([[0, 0, 0]], [1.0], [0, 0, 0], [1, 0, 1])


def test_solid_fraction_profile_is_exact_in_z():
    r = 0.5
    edges = np.linspace(-1, 1, 9)
    phi = solid_fraction_profile([[0.0, 0.0, 0.0]], [r], edges, area=1.0)
    assert phi.sum() * 0.25 == pytest.approx(V1 * r**3, rel=1e-13, abs=0)
    assert phi[3] == pytest.approx(phi[4], rel=1e-12, abs=0) and phi[0] == 0.0


# ----------------------------------------------------------------------------- contacts


def test_coordination_of_a_cubic_lattice():
    r = 0.003
    pos = cubic_lattice((4, 4, 4), r)
    rad = np.full(len(pos), r)
    z = coordination_numbers(pos, rad)
    ijk = np.round((pos - r) / (2 * r)).astype(int)
    on_faces = ((ijk == 0) | (ijk == 3)).sum(axis=1)
    np.testing.assert_array_equal(z, 6 - on_faces)  # 6 inside, 5 faces, 4 edges, 3 corners
    assert len(contact_pairs(pos, rad)) == 3 * 4 * 4 * 3
    # periodic in all three directions: every grain has 6
    box = Box([0, 0, 0], [8 * r] * 3, boundary=("pp", "pp", "pp"))
    np.testing.assert_array_equal(coordination_numbers(pos, rad, box=box), 6)
    # periodic in x only
    zx = coordination_numbers(pos, rad, box=([0, 0, 0], [8 * r] * 3), periodic=(True, False, False))
    np.testing.assert_array_equal(zx, 6 - ((ijk[:, 1:] == 0) | (ijk[:, 1:] == 3)).sum(axis=1))


def test_contact_tolerance():
    r = 1.0
    pos = np.array([[0, 0, 0], [2.0015, 0, 0], [10, 0, 0]])
    rad = np.full(3, r)
    assert coordination_numbers(pos, rad, contact_tolerance=1e-3).tolist() == [0, 0, 0]
    assert coordination_numbers(pos, rad, contact_tolerance=2e-3).tolist() == [1, 1, 0]
    # polydisperse: the tolerance scales with the pair's mean radius
    pos2 = np.array([[0, 0, 0], [3.0 + 0.9e-3 * 1.5, 0, 0]])
    assert coordination_numbers(pos2, [1.0, 2.0], contact_tolerance=1e-3).tolist() == [1, 1]


def test_mean_coordination_with_masks_and_rattlers():
    r = 0.003
    pos = cubic_lattice((5, 5, 5), r)
    rad = np.full(len(pos), r)
    inner = interior_mask(pos, rad, [0, 0, 0], [10 * r] * 3, margin=2.5 * r)
    assert inner.sum() == 27
    assert mean_coordination(pos, rad, mask=inner) == 6.0
    loose = np.vstack([pos, [[1.0, 1.0, 1.0]]])
    rad2 = np.append(rad, r)
    with_rattler = mean_coordination(loose, rad2)
    without = mean_coordination(loose, rad2, min_contacts=1)
    assert without > with_rattler
    assert np.isnan(mean_coordination(pos, rad, mask=np.zeros(len(pos), bool)))


# ----------------------------------------------------------------------------- surfaces


def test_surface_height_map():
    r = 0.5
    pos = cubic_lattice((4, 2, 3), r)  # tops at z = 3
    pos = np.vstack([pos, [[0.5, 0.5, 5.0]]])  # one grain on top of cell (0, 0)
    h, xe, ye = surface_height_map(pos, np.full(len(pos), r), [0, 0], [4, 3], cell_size=1.0)
    assert h.shape == (4, 3)
    np.testing.assert_array_equal(xe, [0, 1, 2, 3, 4])
    np.testing.assert_array_equal(ye, [0, 1, 2, 3])
    assert h[0, 0] == 5.5
    np.testing.assert_array_equal(h[1:, :2], 3.0)
    assert np.all(np.isnan(h[:, 2]))


def test_bed_height_of_a_layered_bed():
    r = 0.002
    pos = cubic_lattice((10, 10, 6), r)  # top of the top layer: 12 r
    rad = np.full(len(pos), r)
    top = 12 * r
    assert bed_height(pos, rad) == pytest.approx(top, abs=0.05 * r)
    assert bed_height(pos, rad, method="surface_median") == pytest.approx(top, rel=1e-12, abs=0)
    # a few grains bouncing above the bed do not move it
    flyers = np.array([[0.005, 0.005, 0.05], [0.015, 0.012, 0.04], [0.01, 0.01, 0.03]])
    pos2 = np.vstack([pos, flyers])
    rad2 = np.full(len(pos2), r)
    assert bed_height(pos2, rad2) == pytest.approx(top, abs=0.05 * r)
    assert bed_height(pos2, rad2, method="surface_median") == pytest.approx(top, rel=1e-12, abs=0)
    with pytest.raises(ValueError, match="unknown method"):
        bed_height(pos, rad, method="max")
    assert np.isnan(bed_height(np.empty((0, 3)), np.empty(0)))


def test_bed_height_of_a_random_bed():
    """Uniform random centres in [r, H - r]: the half-bulk level sits at the top centre plane."""
    rng = np.random.default_rng(9)
    r, H = 0.001, 0.03
    n = 40_000
    pos = np.column_stack([rng.uniform(0, 0.05, n), rng.uniform(0, 0.05, n), rng.uniform(r, H - r, n)])
    h = bed_height(pos, np.full(n, r), lo_xy=[0, 0], hi_xy=[0.05, 0.05])
    assert h == pytest.approx(H - r, abs=0.3 * r)


# ----------------------------------------------------------------------------- energy


def test_kinetic_energy():
    r = np.array([0.001, 0.002])
    m = masses_from_radii(r, 2500.0)
    np.testing.assert_allclose(m, 4 / 3 * np.pi * r**3 * 2500)
    v = np.array([[1.0, 0, 0], [0, 3.0, 4.0]])
    w = np.array([[0, 0, 10.0], [0, 0, 0]])
    inertia = sphere_inertias(m, r)
    e = kinetic_energy(v, m, omegas=w, inertias=inertia)
    assert e["translational"] == pytest.approx(0.5 * m[0] * 1 + 0.5 * m[1] * 25, rel=1e-12, abs=0)
    assert e["rotational"] == pytest.approx(0.5 * 0.4 * m[0] * r[0] ** 2 * 100, rel=1e-12, abs=0)
    assert e["total"] == pytest.approx(e["translational"] + e["rotational"], rel=1e-12, abs=0)
    assert kinetic_energy(v, m)["rotational"] == 0.0
    with pytest.raises(ValueError, match="inertias"):
        kinetic_energy(v, m, omegas=w)


# ----------------------------------------------------------------------------- tracking


def test_track_ids_over_frames_with_appearing_atoms():
    df = track_ids(DumpReader(DATA / "multi_changing_n.dump"), [1, 3], columns=["x", "vz"])
    assert list(df.columns) == ["timestep", "id", "x", "vz"]
    assert df[["timestep", "id"]].values.tolist() == [[0, 1], [100, 1], [100, 3]]
    assert df["x"].tolist() == [0.01, 0.011, 0.07]
    empty = track_ids(read_dump(DATA / "liggghts_zero_first.dump"), [99])
    assert len(empty) == 0 and "radius" in empty.columns
    all_cols = track_ids(read_dump(DATA / "liggghts_zero_first.dump"), [2])
    assert all_cols["timestep"].tolist() == [100] and "radius" in all_cols.columns
