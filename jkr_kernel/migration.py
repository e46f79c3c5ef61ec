"""Ballistic aggregation with migration (BAM): compact dust aggregates of a chosen mean
coordination number and filling factor, reproducible from a seed.

The growth of Shen, Draine & Johnson (2008, ApJ 689, 260; BAM1 / BAM2), with a launch disk that
can be narrowed:

1. a grain comes along a uniformly random direction u with an offset uniform on a disk about
   the centre of mass of radius ``launch_disk`` x (the aggregate's extent + 2 r) (1: the whole
   cross-section, as BPCA; 0: every shot aimed at the centre of mass) and stops at its first
   contact, grain i;
2. **first migration** (with probability ``min(migrations, 1)``): it moves to the nearest
   point (to where it stopped) that touches grain i and one more grain j without overlapping
   any grain (the circle of points 2 r from both, over the j within 4 r of i);
3. **second migration** (with probability ``max(migrations - 1, 0)``, after a first one): it
   moves to the nearest point touching i, j and a third grain l (the two points 2 r from all
   three), again without overlaps.

A migration that finds no free position leaves the grain where it was.  Each added grain then
brings 1, 2 or 3 contacts, so the mean coordination number is about 2 (1 + migrations) (plus
the contacts made by chance); narrowing the launch disk packs the grains closer to the centre
and raises the filling factor.  Measured at N = 300, seed 1 (filling factor N (r/R_c)^3,
R_c = sqrt(5/3) R_g; coordination 2 P / N, pairs with centres at most 2 r (1 + 1e-6) apart):

=========== =========== ======== =====
migrations  launch_disk phi(R_c) Z
=========== =========== ======== =====
0           1.0         0.140    1.99
0           0.0         0.252    1.99
1           1.0         0.235    3.98
1           0.5         0.334    3.98
2           1.0         0.354    5.96
2           0.5         0.501    5.96
=========== =========== ======== =====

(with ``shots`` = 10, the last row reads 0.630 and 5.96).  Z stays just below 6: each grain
makes at most three contacts as it arrives.

Every contact is at 2 r to round-off (the positions are roots of exact constructions: the
first contact along the shot, the nearest point of a circle, trilateration) and no pair is
closer than 2 r (1 - 1e-9).  Cost: O(N^2) (each shot tests every grain): ~2 s for 300 grains
with two migrations (x ``shots``); use :mod:`jkr_kernel.aggregate_cache` to keep them.
"""
from __future__ import annotations

import math

import numpy as np

from .aggregates import _check_count, _check_radius, _frame, _rng, random_unit_vector

#: Version of the output for a given seed and options (the aggregate cache keys on it).
BAM_VERSION = 1

#: Relative tolerance of the overlap test of a migrated position (pairs closer than
#: 2 r (1 - OVERLAP_TOL) are overlaps).
OVERLAP_TOL = 1e-9


def _check_options(migrations: float, launch_disk: float) -> tuple[float, float]:
    m, f = float(migrations), float(launch_disk)
    if not (math.isfinite(m) and 0.0 <= m <= 2.0):
        raise ValueError(f"migrations = {migrations!r}: must be in [0, 2]")
    if not (math.isfinite(f) and 0.0 <= f <= 1.0):
        raise ValueError(f"launch_disk = {launch_disk!r}: must be in [0, 1]")
    return m, f


def _check_shots(shots: int) -> int:
    if isinstance(shots, bool) or int(shots) != shots or not 1 <= int(shots) <= 100:
        raise ValueError(f"shots = {shots!r}: a whole number from 1 to 100")
    return int(shots)


def _first_contact(x: np.ndarray, p0: np.ndarray, u: np.ndarray,
                   two_r: float) -> tuple[int, float] | None:
    """The grain first touched by a grain moving from p0 along u, and the distance moved."""
    d = x - p0
    along = d @ u
    perp2 = (d * d).sum(axis=1) - along**2
    ok = (perp2 < two_r**2) & (along > 0)
    if not ok.any():
        return None
    s = along[ok] - np.sqrt(two_r**2 - perp2[ok])
    j = int(np.argmin(s))
    return int(np.flatnonzero(ok)[j]), float(s[j])


def _free(x: np.ndarray, q: np.ndarray, two_r: float) -> bool:
    return float(((x - q) ** 2).sum(axis=1).min()) >= (two_r * (1.0 - OVERLAP_TOL)) ** 2


def _circle_nearest(xi: np.ndarray, xj: np.ndarray, p: np.ndarray,
                    two_r: float) -> np.ndarray | None:
    """The point 2 r from both xi and xj nearest to p (None if none or not unique)."""
    d = float(np.linalg.norm(xj - xi))
    if d >= 2.0 * two_r:
        return None
    n = (xj - xi) / d
    c = 0.5 * (xi + xj)
    w = p - c
    w = w - (w @ n) * n
    nw = float(np.linalg.norm(w))
    if nw < 1e-12 * two_r:
        return None
    return c + math.sqrt(two_r**2 - 0.25 * d * d) * w / nw


def _trilaterate(a: np.ndarray, b: np.ndarray, c: np.ndarray, p: np.ndarray,
                 two_r: float) -> np.ndarray | None:
    """Of the points 2 r from a, b and c, the one nearest to p (None if there are none)."""
    ex = b - a
    dab = float(np.linalg.norm(ex))
    ex = ex / dab
    i = float(ex @ (c - a))
    ey = c - a - i * ex
    ney = float(np.linalg.norm(ey))
    if ney < 1e-9 * two_r:
        return None
    ey = ey / ney
    j = float(ey @ (c - a))
    xx = 0.5 * dab
    yy = (i * i + j * j - 2.0 * i * xx) / (2.0 * j)
    z2 = two_r**2 - xx * xx - yy * yy
    if z2 < 0:
        return None
    ez = np.cross(ex, ey)
    base = a + xx * ex + yy * ey
    cands = (base + math.sqrt(z2) * ez, base - math.sqrt(z2) * ez)
    return min(cands, key=lambda q: float(np.linalg.norm(q - p)))


def _nearest_free(x: np.ndarray, p: np.ndarray, cands: list[np.ndarray | None],
                  two_r: float) -> int | None:
    best, best_d = None, math.inf
    for k, q in enumerate(cands):
        if q is not None and _free(x, q, two_r):
            d = float(np.linalg.norm(q - p))
            if d < best_d:
                best, best_d = k, d
    return best


def _migrate_once(x: np.ndarray, i: int, p: np.ndarray, two_r: float) -> tuple[np.ndarray, int] | None:
    near = np.flatnonzero(((x - x[i]) ** 2).sum(axis=1) < (2.0 * two_r) ** 2)
    near = near[near != i]
    cands = [_circle_nearest(x[i], x[j], p, two_r) for j in near]
    k = _nearest_free(x, p, cands, two_r)
    return None if k is None else (cands[k], int(near[k]))


def _migrate_twice(x: np.ndarray, i: int, j: int, p: np.ndarray,
                   two_r: float) -> np.ndarray | None:
    reach = (2.0 * two_r) ** 2
    near = np.flatnonzero((((x - x[i]) ** 2).sum(axis=1) < reach)
                          & (((x - x[j]) ** 2).sum(axis=1) < reach))
    near = near[(near != i) & (near != j)]
    cands = [_trilaterate(x[i], x[j], x[l], p, two_r) for l in near]
    k = _nearest_free(x, p, cands, two_r)
    return None if k is None else cands[k]


def _shot(x: np.ndarray, rng: np.random.Generator, launch_disk: float,
          two_r: float) -> tuple[int, np.ndarray] | None:
    """One ballistic shot at the aggregate x: the grain touched and the contact position."""
    cm = x.mean(axis=0)
    ext = float(np.linalg.norm(x - cm, axis=1).max()) + two_r
    u = random_unit_vector(rng)
    e1, e2 = _frame(u)
    rho = launch_disk * ext * math.sqrt(rng.random())
    ang = 2.0 * math.pi * rng.random()
    p0 = cm - 3.0 * ext * u + rho * (math.cos(ang) * e1 + math.sin(ang) * e2)
    hit = _first_contact(x, p0, u, two_r)
    if hit is None:
        return None
    return hit[0], p0 + hit[1] * u


def _place(x: np.ndarray, rng: np.random.Generator, m: float, f: float,
           two_r: float) -> np.ndarray:
    """One added grain: a shot (repeated until it hits), then its migrations."""
    while True:
        hit = _shot(x, rng, f, two_r)
        if hit is not None:
            break
    i, p = hit
    draw = rng.random()
    if draw < m:
        one = _migrate_once(x, i, p, two_r)
        if one is not None:
            p, j = one
            if draw < m - 1.0:
                two = _migrate_twice(x, i, j, p, two_r)
                p = p if two is None else two
    return p


def bam(n: int, radius: float, seed: int | np.random.Generator | None = None,
        migrations: float = 1.0, launch_disk: float = 1.0, shots: int = 1) -> np.ndarray:
    """A BAM aggregate of ``n`` grains of radius ``radius`` [m] (module docstring).

    Parameters
    ----------
    n : int
        Grains.
    radius : float
        Grain radius r, m.
    seed : int or Generator, optional
        The randomness (the same seed gives the same aggregate).
    migrations : float
        Mean migrations of each added grain, 0 to 2 (0: BPCA-like, 1: BAM1, 2: BAM2); the
        fractional part is the probability of the last one.
    launch_disk : float
        Radius of the launch disk over the aggregate's extent + 2 r, 0 to 1.
    shots : int
        Candidate positions per added grain (each a shot and its migrations); the grain goes
        to the one nearest to the centre of mass (1: plain BAM; more: denser, towards the
        "deepest pocket" growth of Bennett 1972, J. Appl. Phys. 43, 2727).

    Returns
    -------
    (n, 3) array of grain centres [m], centre of mass at the origin.
    """
    n = _check_count(n)
    r = _check_radius(radius)
    m, f = _check_options(migrations, launch_disk)
    shots = _check_shots(shots)
    rng = _rng(seed)
    two_r = 2.0 * r
    x = np.zeros((n, 3))
    for k in range(1, n):
        cands = [_place(x[:k], rng, m, f, two_r) for _ in range(shots)]
        cm = x[:k].mean(axis=0)
        x[k] = min(cands, key=lambda q: float(((q - cm) ** 2).sum()))
    return x - x.mean(axis=0)
