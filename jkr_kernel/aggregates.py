"""Dust-aggregate generators (BPCA, BCCA), structure diagnostics, and a collision set-up.

Generators are ballistic hit-and-stick: a grain (BPCA) or a cluster of the same size (BCCA)
comes from infinity along a random direction with a random offset and sticks where it first
touches, so every new contact is at distance 2 r exactly (to round-off: the contact position
is the root of |d - s u|^2 = 4 r^2, about 1e-15 relative). Randomness comes from a
``numpy.random.Generator`` (or an int seed), so results are reproducible. The first contact
of a shot is found on cell grids (:mod:`jkr_kernel.ballistic`), exactly as testing every pair
would find it: O(N log N) time and O(N) memory for N grains.

Definitions (state them with every number):

* radius of gyration R_g = sqrt(<|x_k - x_cm|^2>) over grain centres;
* filling factor, "R_c" definition (default, common in the Wada/Suyama papers):
  phi = N r^3 / R_c^3 with R_c = sqrt(5/3) R_g (the radius of a homogeneous sphere with the
  same R_g); "R_g" definition: phi_g = N (r / R_g)^3 = (5/3)^(3/2) phi = 2.15 phi;
* fractal dimension: BCCA, slope of log N against log <R_g> over the levels of the hierarchy
  (N = 2^k, all clusters of a level averaged, levels with N >= 16 by default); BPCA, the same
  fit over the growth sequence (the first n grains of a BPCA are the aggregate at size n);
* coordination number: 2 x (pairs with d <= 2 r (1 + tol)) / N.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from . import ballistic as _bal
from .neighbors import pairs_within


def _rng(seed: int | np.random.Generator | None) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


def _check_radius(radius: float) -> float:
    r = float(radius)
    if not (math.isfinite(r) and r > 0):
        raise ValueError(f"radius = {radius!r}: must be > 0 m")
    return r


def _check_count(n: int) -> int:
    if isinstance(n, bool) or int(n) != n:
        raise ValueError(f"n = {n!r}: must be a whole number of grains")
    if int(n) < 1:
        raise ValueError(f"n = {n!r}: at least one grain")
    return int(n)


def _check_positions(x: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
        raise ValueError(f"{name}: shape {arr.shape}, need (N >= 1, 3) grain centres in m")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: positions must be finite (m)")
    return arr


def random_unit_vector(rng: np.random.Generator) -> np.ndarray:
    """Uniformly distributed direction on the unit sphere."""
    while True:
        v = rng.normal(size=3)
        n = float(np.linalg.norm(v))
        if n > 1e-12:
            return v / n


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """Uniformly distributed rotation matrix (normalised Gaussian quaternion)."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _cross(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    # scalar cross product (np.cross costs ~100 us per call, most of a small BCCA merge)
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _frame(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors e1, e2 with (e1, e2, u) orthonormal: e1 = u x a / |u x a|, e2 = u x e1."""
    a = (1.0, 0.0, 0.0) if abs(u[0]) < 0.9 else (0.0, 1.0, 0.0)
    c = _cross(u, a)
    nrm = math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
    e1 = (c[0] / nrm, c[1] / nrm, c[2] / nrm)
    return np.array(e1), np.array(_cross(u, e1))


# version of each generator's output for a given seed; the aggregate cache keys on it, so bump
# it whenever a change alters the positions a seed gives. BPCA 2: shots drawn in batches and a
# launch disk from an extent bound (1: one shot at a time, exact extent); BCCA 2: cell-grid
# contact search (the same aggregates as 1 to round-off)
GENERATOR_VERSION: dict[str, int] = {"BPCA": 2, "BCCA": 2}

# grid cell edge of the BPCA search / contact distance 2 r (the search is exact for any edge:
# the aggregate does not depend on it). bpca(128000): 1.31 s at 1, 0.37 s at 2, 0.41 s at 3
_BPCA_CELL = 2.0
# shots drawn per batch from the generator (a constant, so that bpca(m, seed) is the first m
# grains of bpca(n, seed) for every m <= n)
_SHOTS = 8192


def _bpca_grid(x: np.ndarray, k: int, h: float) -> tuple[np.ndarray, ...]:
    """Dense grid (head, next, stamp, lo, dims) around x[:k], padded by a quarter of the extent
    plus 4 cells per side so that it is rebuilt O(log N) times while the aggregate grows."""
    lo_b = x[:k].min(axis=0)
    hi_b = x[:k].max(axis=0)
    pad = 0.25 * float((hi_b - lo_b).max()) + 4.0 * h
    lo = lo_b - pad
    dims = (np.floor((hi_b - lo_b + 2.0 * pad) / h) + 1).astype(np.int64)
    cells = int(np.prod(dims))
    head = np.full(cells, -1, np.int32)
    nxt = np.full(x.shape[0], -1, np.int32)
    stamp = np.full(cells, -1, np.int32)
    if not _bal.grid_fill(x, k, head, nxt, lo, dims, h):
        raise RuntimeError("BPCA grid does not cover the aggregate")  # cannot happen: padded
    return head, nxt, stamp, lo, dims


def bpca(n: int, radius: float, seed: int | np.random.Generator | None = None) -> np.ndarray:
    """Ballistic particle-cluster aggregate of ``n`` grains of radius ``radius`` [m].

    Each grain comes along a uniformly random direction, with an offset uniform on a disk
    about the centre of mass that covers the aggregate's cross-section, and sticks at its
    first contact; shots that miss are drawn again. Shots are drawn from ``seed`` in batches
    of a fixed size, so the same seed gives the same aggregate and ``bpca(m, seed)`` is the
    first m grains of ``bpca(n, seed)`` (before centring). The search uses a cell grid of the
    aggregate (:func:`jkr_kernel.ballistic.bpca_grow`): O(N log N) time, O(N) memory.

    Returns
    -------
    (n, 3) array of grain centres [m], centre of mass at the origin; row k is the k-th grain
    added, so ``x[:m]`` is the aggregate at size m.
    """
    n = _check_count(n)
    r = _check_radius(radius)
    rng = _rng(seed)
    two_r = 2.0 * r
    h = _BPCA_CELL * two_r
    x = np.zeros((n, 3))
    csum = np.zeros(3)
    cref = np.zeros(3)
    fstate = np.zeros(1)
    istate = np.zeros(1, np.int64)
    k = 1
    head, nxt, stamp, lo, dims = _bpca_grid(x, k, h)
    while k < n:
        normals = rng.normal(size=(_SHOTS, 3))
        uniforms = rng.random((_SHOTS, 2))
        j = 0
        while k < n and j < _SHOTS:
            k, j, status = _bal.bpca_grow(x, k, csum, cref, fstate, istate, head, nxt, stamp,
                                          lo, dims, h, normals, uniforms, j, two_r)
            if status == 2:
                head, nxt, stamp, lo, dims = _bpca_grid(x, k, h)
    return x - x.mean(axis=0)


def _bcca_shot(a: np.ndarray, b: np.ndarray, rng: np.random.Generator,
               two_r: float) -> np.ndarray:
    """Merge two centred clusters: b is shot at a until they touch; the merged cluster."""
    ra = float(np.linalg.norm(a, axis=1).max())
    rb = float(np.linalg.norm(b, axis=1).max())
    while True:
        u = random_unit_vector(rng)
        e1, e2 = _frame(u)
        rho = (ra + rb + two_r) * math.sqrt(rng.random())
        ang = 2.0 * math.pi * rng.random()
        off = rho * (math.cos(ang) * e1 + math.sin(ang) * e2)
        s, hit = _bal.first_contact_projected(a, b + off, u, e1, e2, two_r, False)
        if hit:
            return np.vstack([a, b + off + s * u])


@dataclass
class BCCAResult:
    """A BCCA aggregate and the R_g of every cluster of its hierarchy."""

    positions: np.ndarray
    level_sizes: list[int] = field(default_factory=list)
    level_rg: list[np.ndarray] = field(default_factory=list)


def bcca(n: int, radius: float, seed: int | np.random.Generator | None = None,
         return_hierarchy: bool = False) -> np.ndarray | BCCAResult:
    """Ballistic cluster-cluster aggregate of ``n = 2^k`` grains [m].

    Clusters of equal size are paired level by level; the second cluster is rotated at random
    and shot along a random direction with a random offset until the two touch.
    """
    n = int(n)
    if n < 1 or (n & (n - 1)) != 0:
        raise ValueError(f"n = {n}: BCCA needs a power of two")
    r = _check_radius(radius)
    rng = _rng(seed)
    two_r = 2.0 * r
    clusters = [np.zeros((1, 3)) for _ in range(n)]
    sizes: list[int] = [1]
    rgs: list[np.ndarray] = [np.zeros(n)]
    while len(clusters) > 1:
        merged = []
        for a, b in zip(clusters[0::2], clusters[1::2]):
            a = a - a.mean(axis=0)
            b = (b - b.mean(axis=0)) @ random_rotation(rng).T
            m = _bcca_shot(a, b, rng, two_r)
            merged.append(m - m.mean(axis=0))
        clusters = merged
        sizes.append(clusters[0].shape[0])
        rgs.append(np.array([radius_of_gyration(c) for c in clusters]))
    x = clusters[0]
    if return_hierarchy:
        return BCCAResult(positions=x, level_sizes=sizes, level_rg=rgs)
    return x


# ------------------------------------------------------------------------- diagnostics
def bonded_at_equilibrium(x: np.ndarray, radius: float, overlap: float) -> np.ndarray:
    """The aggregate scaled about its centroid so that every touching pair (centres 2r apart,
    as the generators leave them) overlaps by ``overlap`` (centres 2r - overlap apart).

    Hit-and-stick generators place grains just touching; a JKR bond there is not at rest (its
    equilibrium compression is delta_0), so every bond of a fresh aggregate would spring in
    and ring, and the released energy breaks bonds before any collision.  Scaling the whole
    aggregate by (2r - delta_0) / 2r puts every bond of the tree at equilibrium at once.

    Parameters
    ----------
    x : (N, 3) array
        Grain centres, m, with bonded pairs at 2r.
    radius : float
        Grain radius r, m.
    overlap : float
        Equilibrium overlap delta_0 of a bond, m (0 <= overlap < 2r).
    """
    x = _check_positions(x, "x")
    r = _check_radius(radius)
    if not (0.0 <= overlap < 2.0 * r):
        raise ValueError(f"overlap = {overlap!r}: must be in [0, 2 radius)")
    centre = x.mean(axis=0)
    return centre + (x - centre) * ((2.0 * r - overlap) / (2.0 * r))


def radius_of_gyration(x: np.ndarray) -> float:
    """R_g = sqrt(<|x - x_cm|^2>) of the grain centres [m]."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(((x - x.mean(axis=0)) ** 2).sum(axis=1).mean()))


def filling_factor(x: np.ndarray, radius: float, definition: str = "Rc") -> float:
    """Filling factor: "Rc" -> N r^3 / R_c^3, R_c = sqrt(5/3) R_g; "Rg" -> N (r/R_g)^3."""
    n = np.asarray(x).shape[0]
    rg = radius_of_gyration(x)
    if definition == "Rc":
        rc = math.sqrt(5.0 / 3.0) * rg
    elif definition == "Rg":
        rc = rg
    else:
        raise ValueError(f"definition = {definition!r}: 'Rc' or 'Rg'")
    return n * (radius / rc) ** 3


def contact_pairs(x: np.ndarray, radius: float, tol: float = 1e-9) -> np.ndarray:
    """Pairs (i < j) with d <= 2 r (1 + tol), sorted (the kernel's cell grid:
    :func:`~jkr_kernel.neighbors.pairs_within`)."""
    return pairs_within(np.asarray(x, dtype=float), 2.0 * radius * (1.0 + tol))


def _any_pair_across(a: np.ndarray, b: np.ndarray, reach: float) -> bool:
    """Whether a point of ``b`` lies within ``reach`` (<=, m) of a point of ``a``."""
    pairs = pairs_within(np.vstack([a, b]), reach)
    return bool(((pairs[:, 0] < len(a)) & (pairs[:, 1] >= len(a))).any())


def coordination_number(x: np.ndarray, radius: float, tol: float = 1e-9) -> float:
    """Mean number of touching neighbours, 2 P / N."""
    return 2.0 * len(contact_pairs(x, radius, tol)) / np.asarray(x).shape[0]


def contact_distance_error(x: np.ndarray, radius: float, tol: float = 1e-6) -> float:
    """Largest |d - 2r| / 2r over touching pairs (d <= 2r (1 + tol)); and overlaps show up too."""
    p = contact_pairs(x, radius, tol)
    if len(p) == 0:
        return 0.0
    d = np.linalg.norm(x[p[:, 1]] - x[p[:, 0]], axis=1)
    return float(np.abs(d / (2.0 * radius) - 1.0).max())


def fractal_dimension_fit(sizes: Sequence[float], rg: Sequence[float]) -> float:
    """D from a least-squares fit log N = D log R_g + const."""
    ls = np.log(np.asarray(sizes, dtype=float))
    lr = np.log(np.asarray(rg, dtype=float))
    slope = np.polyfit(lr, ls, 1)[0]
    return float(slope)


def bcca_fractal_dimension(res: BCCAResult | Sequence[BCCAResult], min_size: int = 16) -> float:
    """Fractal dimension of BCCA hierarchies: fit of log N against log <R_g>, the mean over all
    clusters of a level (pooled over several aggregates if a sequence is given), for the levels
    with N >= min_size. One 1024-grain aggregate has only 1, 2, 4, ... clusters on its top
    levels, so single-aggregate values scatter (1.76-2.09 over 10 seeds, mean 1.91); pooling a
    few aggregates gives a stable estimate."""
    results = [res] if isinstance(res, BCCAResult) else list(res)
    sizes_all = results[0].level_sizes
    sizes, rg = [], []
    for k, size in enumerate(sizes_all):
        if size < min_size:
            continue
        sizes.append(size)
        rg.append(float(np.mean(np.concatenate([q.level_rg[k] for q in results]))))
    if len(sizes) < 2:
        raise ValueError("need at least two hierarchy levels above min_size")
    return fractal_dimension_fit(sizes, rg)


def growth_fractal_dimension(x: np.ndarray, min_size: int = 64, points: int = 12) -> float:
    """Fractal dimension of a sequentially grown aggregate (BPCA) from R_g of its prefixes."""
    n = np.asarray(x).shape[0]
    sizes = np.unique(np.geomspace(min_size, n, points).astype(int))
    rg = [radius_of_gyration(x[:s]) for s in sizes]
    return fractal_dimension_fit(sizes, rg)


def describe(x: np.ndarray, radius: float) -> dict[str, float]:
    """N, R_g, both filling factors, coordination number and the contact-distance error."""
    return {"n": int(np.asarray(x).shape[0]), "radius_of_gyration": radius_of_gyration(x),
            "filling_factor_Rc": filling_factor(x, radius, "Rc"),
            "filling_factor_Rg": filling_factor(x, radius, "Rg"),
            "coordination_number": coordination_number(x, radius),
            "contact_distance_error": contact_distance_error(x, radius)}


# ------------------------------------------------------------------------- collisions
@dataclass
class CollisionSetup:
    """Positions [m], velocities [m/s], omegas [rad/s] and the aggregate label (0/1)."""

    positions: np.ndarray
    velocities: np.ndarray
    omegas: np.ndarray
    labels: np.ndarray


def collision_setup(agg_a: np.ndarray, agg_b: np.ndarray, radius: float, v_rel: float,
                    impact_parameter: float = 0.0, seed: int | np.random.Generator | None = None,
                    gap: float | None = None, rotate: bool = True) -> CollisionSetup:
    """Place two aggregates for a collision along x.

    Placement rule: each aggregate is centred on its centre of mass and (if ``rotate``) given a
    random orientation from ``seed``. Aggregate b is placed at +x so that the closest grains are
    ``gap`` apart (default r/2) along the line of motion, offset by ``impact_parameter`` [m] in
    y: b starts beyond a's extent along x (no pair closer than 2 r + gap) and is moved back
    along -x to its first contact at distance 2 r + gap (pairs closer than that across the line
    of motion; if there are none it stays where it started). The search is the cell grid of
    :func:`jkr_kernel.ballistic.first_contact_projected`: O(N) time and memory. The
    velocities are +v_rel m_b/M (a) and -v_rel m_a/M (b) [m/s], so the centre of mass is at
    rest.
    """
    r = _check_radius(radius)
    if not (math.isfinite(v_rel) and v_rel >= 0):
        raise ValueError(f"v_rel = {v_rel!r}: must be >= 0 m/s")
    rng = _rng(seed)
    a = _check_positions(agg_a, "agg_a")
    b = _check_positions(agg_b, "agg_b")
    a = a - a.mean(axis=0)
    b = b - b.mean(axis=0)
    if rotate:
        a = a @ random_rotation(rng).T
        b = b @ random_rotation(rng).T
    gap = 0.5 * r if gap is None else float(gap)
    if not (math.isfinite(gap) and gap >= 0):
        raise ValueError(f"gap = {gap!r}: must be a finite distance >= 0 m")
    b = b + np.array([0.0, float(impact_parameter), 0.0])
    # smallest x shift of b such that no pair is closer than 2 r + gap
    shift = (a[:, 0].max() - b[:, 0].min()) + 2.0 * r + gap
    while True:
        bb = b + np.array([shift, 0.0, 0.0])
        if not _any_pair_across(a, bb, 2.0 * r + gap):
            break
        shift += r
    # move b back along -x to its first contact with a at distance 2 r + gap: the ballistic
    # first contact along u = -x, pairs closer than 2 r + gap across the line of motion
    u = np.array([-1.0, 0.0, 0.0])
    e1, e2 = _frame(u)
    back, hit = _bal.first_contact_projected(a, bb, u, e1, e2, 2.0 * r + gap, True)
    if hit and back > 0:
        bb[:, 0] -= back
    x = np.vstack([a, bb])
    na, nb = len(a), len(b)
    m_tot = na + nb
    v = np.zeros_like(x)
    v[:na, 0] = v_rel * nb / m_tot
    v[na:, 0] = -v_rel * na / m_tot
    labels = np.concatenate([np.zeros(na, np.int64), np.ones(nb, np.int64)])
    return CollisionSetup(positions=x, velocities=v, omegas=np.zeros_like(x), labels=labels)
