"""Test-only reference: the brute-force (all pairs) BPCA/BCCA generators and the dense
collision set-up, against which the grid-based versions in jkr_kernel.aggregates are checked.
O(N^2) time (and, for the set-up, O(N_a N_b) memory): use on a few hundred grains only."""
from __future__ import annotations

import math

import numpy as np

from jkr_kernel.aggregates import (BCCAResult, CollisionSetup, _check_radius, _frame, _rng,
                                   radius_of_gyration, random_rotation, random_unit_vector)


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


def bpca_reference(n: int, radius: float, seed: int | np.random.Generator | None = None) -> np.ndarray:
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


def bcca_reference(n: int, radius: float, seed: int | np.random.Generator | None = None,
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


def collision_setup_reference(agg_a: np.ndarray, agg_b: np.ndarray, radius: float, v_rel: float,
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
