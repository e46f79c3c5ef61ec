"""Dust-aggregate generators (BPCA, BCCA), structure diagnostics, and a collision set-up.

Generators are ballistic hit-and-stick: a grain (BPCA) or a cluster of the same size (BCCA)
comes from infinity along a random direction with a random offset and sticks where it first
touches, so every new contact is at distance 2 r exactly (to round-off: the contact position
is the root of |d - s u|^2 = 4 r^2, about 1e-15 relative). Randomness comes from a
``numpy.random.Generator`` (or an int seed), so results are reproducible.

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


def _rng(seed: int | np.random.Generator | None) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


def _check_radius(radius: float) -> float:
    r = float(radius)
    if not (math.isfinite(r) and r > 0):
        raise ValueError(f"radius = {radius!r}: must be > 0 m")
    return r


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


def _frame(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(u, a)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    return e1, e2


def _first_contact(fixed: np.ndarray, moving: np.ndarray, u: np.ndarray, b: np.ndarray,
                   two_r: float) -> float | None:
    """Travel s of ``moving`` (shifted by the in-plane offset b, coming from -inf along u) to
    its first touch with ``fixed``; None on a miss."""
    d = fixed[:, None, :] - (moving[None, :, :] + b)          # (k, l, 3)
    along = d @ u
    perp2 = np.einsum("klc,klc->kl", d, d) - along * along
    hit = perp2 <= two_r * two_r
    if not hit.any():
        return None
    s = along[hit] - np.sqrt(np.maximum(two_r * two_r - perp2[hit], 0.0))
    return float(s.min())


def _first_contact_grain(fixed: np.ndarray, u: np.ndarray, e1: np.ndarray, e2: np.ndarray,
                         b1: float, b2: float, two_r: float) -> float | None:
    # projected coordinates keep full precision (no large start distance)
    q1 = fixed @ e1 - b1
    q2 = fixed @ e2 - b2
    perp2 = q1 * q1 + q2 * q2
    hit = perp2 <= two_r * two_r
    if not hit.any():
        return None
    a = fixed[hit] @ u
    return float((a - np.sqrt(two_r * two_r - perp2[hit])).min())


def bpca(n: int, radius: float, seed: int | np.random.Generator | None = None) -> np.ndarray:
    """Ballistic particle-cluster aggregate of ``n`` grains of radius ``radius`` [m].

    Returns
    -------
    (n, 3) array of grain centres [m], centre of mass at the origin; row k is the k-th grain
    added, so ``x[:m]`` is the aggregate at size m.
    """
    n = int(n)
    if n < 1:
        raise ValueError(f"n = {n}: at least one grain")
    r = _check_radius(radius)
    rng = _rng(seed)
    two_r = 2.0 * r
    x = np.zeros((n, 3))
    csum = np.zeros(3)
    rext = 0.0
    for k in range(1, n):
        cur = x[:k]
        c = csum / k
        rel = cur - c
        while True:
            u = random_unit_vector(rng)
            e1, e2 = _frame(u)
            rho = (rext + two_r) * math.sqrt(rng.random())
            ang = 2.0 * math.pi * rng.random()
            b1, b2 = rho * math.cos(ang), rho * math.sin(ang)
            s = _first_contact_grain(rel, u, e1, e2, b1, b2, two_r)
            if s is not None:
                break
        p = c + b1 * e1 + b2 * e2 + s * u
        x[k] = p
        csum += p
        rext = max(rext, float(np.linalg.norm(x[:k + 1] - csum / (k + 1), axis=1).max()))
    return x - x.mean(axis=0)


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
            ra = float(np.linalg.norm(a, axis=1).max())
            rb = float(np.linalg.norm(b, axis=1).max())
            while True:
                u = random_unit_vector(rng)
                e1, e2 = _frame(u)
                rho = (ra + rb + two_r) * math.sqrt(rng.random())
                ang = 2.0 * math.pi * rng.random()
                off = rho * (math.cos(ang) * e1 + math.sin(ang) * e2)
                s = _first_contact(a, b, u, off, two_r)
                if s is not None:
                    break
            m = np.vstack([a, b + off + s * u])
            merged.append(m - m.mean(axis=0))
        clusters = merged
        sizes.append(clusters[0].shape[0])
        rgs.append(np.array([radius_of_gyration(c) for c in clusters]))
    x = clusters[0]
    if return_hierarchy:
        return BCCAResult(positions=x, level_sizes=sizes, level_rg=rgs)
    return x


# ------------------------------------------------------------------------- diagnostics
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
    """Pairs (i < j) with d <= 2 r (1 + tol)."""
    from scipy.spatial import cKDTree

    return cKDTree(np.asarray(x)).query_pairs(2.0 * radius * (1.0 + tol), output_type="ndarray")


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

    Each aggregate is centred on its centre of mass and (if ``rotate``) given a random
    orientation from ``seed``. Aggregate b is placed at +x so that the closest grains are
    ``gap`` apart (default r/2) along the line of motion, offset by ``impact_parameter`` [m] in
    y; the velocities are +v_rel m_b/M (a) and -v_rel m_a/M (b), so the centre of mass is at
    rest.
    """
    r = _check_radius(radius)
    if not (math.isfinite(v_rel) and v_rel >= 0):
        raise ValueError(f"v_rel = {v_rel!r}: must be >= 0 m/s")
    rng = _rng(seed)
    a = np.asarray(agg_a, float)
    b = np.asarray(agg_b, float)
    a = a - a.mean(axis=0)
    b = b - b.mean(axis=0)
    if rotate:
        a = a @ random_rotation(rng).T
        b = b @ random_rotation(rng).T
    gap = 0.5 * r if gap is None else float(gap)
    b = b + np.array([0.0, float(impact_parameter), 0.0])
    # smallest x shift of b such that no pair is closer than 2 r + gap
    from scipy.spatial import cKDTree

    shift = (a[:, 0].max() - b[:, 0].min()) + 2.0 * r + gap
    tree = cKDTree(a)
    while True:
        bb = b + np.array([shift, 0.0, 0.0])
        if not tree.query_ball_point(bb, 2.0 * r + gap, return_length=True).any():
            break
        shift += r
    # move b back as far as allowed along -x (first contact along the line of motion)
    ty = a[:, 1:][:, None, :] - bb[:, 1:][None, :, :]
    p2 = (ty**2).sum(axis=2)
    reach = (2.0 * r + gap) ** 2
    hit = p2 < reach
    if hit.any():
        dxs = bb[:, 0][None, :] - a[:, 0][:, None]
        room = dxs - np.sqrt(np.maximum(reach - p2, 0.0))
        back = float(room[hit].min())
        if back > 0:
            bb[:, 0] -= back
    x = np.vstack([a, bb])
    na, nb = len(a), len(b)
    m_tot = na + nb
    v = np.zeros_like(x)
    v[:na, 0] = v_rel * nb / m_tot
    v[na:, 0] = -v_rel * na / m_tot
    labels = np.concatenate([np.zeros(na, np.int64), np.ones(nb, np.int64)])
    return CollisionSetup(positions=x, velocities=v, omegas=np.zeros_like(x), labels=labels)
