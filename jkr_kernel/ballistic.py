"""Numba kernels of ballistic hit-and-stick: first contact of a moving body with a fixed one.

Two searches, both exact (they return the same first contact as testing every pair):

* :func:`first_contact_projected`: a rigid cluster ``b`` moves along ``u`` from -inf towards a
  fixed cluster ``a``. Only pairs whose projections on the plane normal to ``u`` are closer than
  the contact distance can touch, so the projections of ``a`` go into a 2-D cell grid (cells of
  edge >= contact distance) and each grain of ``b`` is tested against the grains of the 3 x 3
  cells around its projection: O(N_a + N_b) time and memory per shot (BCCA, collision set-up).
* :func:`bpca_grow`: grains shot one by one at a growing aggregate held in a dense 3-D cell grid
  (linked lists, cells of edge ``h``). The ray is followed from where it enters the aggregate's
  bounding sphere in segments of length ``h``; each segment tests the grains of the cells within
  the contact distance of it (each cell once per ray), and the walk stops as soon as no later
  grain can touch earlier than the best contact found: O(path length / h) per shot.

Lengths are in metres (any unit works: only ratios enter). Inputs are validated by the Python
callers in :mod:`jkr_kernel.aggregates`; these kernels assume finite, well-shaped arrays.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

# grids of at most this many cells per grain of the fixed body (2-D search); larger cells
# keep the memory O(N) when the projections are spread thinly over a large area
_CELLS_PER_GRAIN = 4
# below this number of pairs the 2-D search tests every pair (the grid does not pay)
_BRUTE_PAIRS = 256


@njit(cache=True, nogil=True, error_model="numpy")
def _project(x, u, e1, e2):
    n = x.shape[0]
    p = np.empty((n, 3))
    for i in range(n):
        p[i, 0] = x[i, 0] * e1[0] + x[i, 1] * e1[1] + x[i, 2] * e1[2]
        p[i, 1] = x[i, 0] * e2[0] + x[i, 1] * e2[1] + x[i, 2] * e2[2]
        p[i, 2] = x[i, 0] * u[0] + x[i, 1] * u[1] + x[i, 2] * u[2]
    return p


@njit(cache=True, nogil=True, error_model="numpy")
def _pair_travel(pa, pb, i, j, d2, strict):
    """Travel of b's grain j to touch a's grain i (inf when their projections are too far)."""
    q1 = pa[i, 0] - pb[j, 0]
    q2 = pa[i, 1] - pb[j, 1]
    p2 = q1 * q1 + q2 * q2
    if p2 < d2 or (p2 == d2 and not strict):
        return (pa[i, 2] - pb[j, 2]) - math.sqrt(max(d2 - p2, 0.0))
    return math.inf


@njit(cache=True, nogil=True, error_model="numpy")
def first_contact_projected(a, b, u, e1, e2, dist, strict):
    """Smallest travel s [m] of ``b`` along the unit vector ``u`` at which a grain of ``b`` is
    ``dist`` [m] from a grain of ``a`` (pairs whose projections on the plane (e1, e2) normal to
    ``u`` are at most ``dist`` apart; below ``dist`` if ``strict``). Returns (s, hit); s is
    +inf on a miss. ``a``: (N_a, 3), ``b``: (N_b, 3) [m]; e1, e2, u: orthonormal."""
    pa = _project(a, u, e1, e2)
    pb = _project(b, u, e1, e2)
    na, nb = pa.shape[0], pb.shape[0]
    d2 = dist * dist
    best = math.inf
    if na * nb <= _BRUTE_PAIRS:
        for i in range(na):
            for j in range(nb):
                s = _pair_travel(pa, pb, i, j, d2, strict)
                if s < best:
                    best = s
        return best, best < math.inf
    # region where both projections can meet: a's box clipped to b's box grown by dist
    lo = np.empty(2)
    hi = np.empty(2)
    for d in range(2):
        alo, ahi = pa[0, d], pa[0, d]
        for i in range(na):
            alo = min(alo, pa[i, d])
            ahi = max(ahi, pa[i, d])
        blo, bhi = pb[0, d], pb[0, d]
        for j in range(nb):
            blo = min(blo, pb[j, d])
            bhi = max(bhi, pb[j, d])
        lo[d] = max(alo, blo - dist)
        hi[d] = min(ahi, bhi + dist)
        if lo[d] > hi[d]:
            return best, False
    h = dist
    area = (hi[0] - lo[0] + dist) * (hi[1] - lo[1] + dist)
    if area / (h * h) > _CELLS_PER_GRAIN * na + 64:
        h = math.sqrt(area / (_CELLS_PER_GRAIN * na + 64))
    nx = int((hi[0] - lo[0]) / h) + 1
    ny = int((hi[1] - lo[1]) / h) + 1
    # counting sort of a's grains inside the region into the cells
    start = np.zeros(nx * ny + 1, np.int64)
    cell = np.full(na, -1, np.int64)
    for i in range(na):
        if lo[0] <= pa[i, 0] <= hi[0] and lo[1] <= pa[i, 1] <= hi[1]:
            cx = min(int((pa[i, 0] - lo[0]) / h), nx - 1)
            cy = min(int((pa[i, 1] - lo[1]) / h), ny - 1)
            cell[i] = cx * ny + cy
            start[cell[i] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(start[nx * ny], np.int64)
    for i in range(na):
        if cell[i] >= 0:
            order[fill[cell[i]]] = i
            fill[cell[i]] += 1
    for j in range(nb):
        x0 = int(math.floor((pb[j, 0] - dist - lo[0]) / h))
        x1 = int(math.floor((pb[j, 0] + dist - lo[0]) / h))
        y0 = int(math.floor((pb[j, 1] - dist - lo[1]) / h))
        y1 = int(math.floor((pb[j, 1] + dist - lo[1]) / h))
        for cx in range(max(x0, 0), min(x1, nx - 1) + 1):
            for cy in range(max(y0, 0), min(y1, ny - 1) + 1):
                c = cx * ny + cy
                for q in range(start[c], start[c + 1]):
                    s = _pair_travel(pa, pb, order[q], j, d2, strict)
                    if s < best:
                        best = s
    return best, best < math.inf


# ------------------------------------------------------------------------------ BPCA
@njit(cache=True, nogil=True, error_model="numpy")
def grid_insert(x, i, head, nxt, lo, dims, h):
    """Put grain i in its cell of the dense 3-D grid; False if it lies outside the grid."""
    c = np.empty(3, np.int64)
    for d in range(3):
        c[d] = int(math.floor((x[i, d] - lo[d]) / h))
        if c[d] < 0 or c[d] >= dims[d]:
            return False
    idx = (c[0] * dims[1] + c[1]) * dims[2] + c[2]
    nxt[i] = head[idx]
    head[idx] = i
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def _frame(u):
    # same construction as aggregates._frame: e1 = u x a / |u x a|, e2 = u x e1
    if abs(u[0]) < 0.9:
        a0, a1, a2 = 1.0, 0.0, 0.0
    else:
        a0, a1, a2 = 0.0, 1.0, 0.0
    e1 = np.empty(3)
    e1[0] = u[1] * a2 - u[2] * a1
    e1[1] = u[2] * a0 - u[0] * a2
    e1[2] = u[0] * a1 - u[1] * a0
    nrm = math.sqrt(e1[0] ** 2 + e1[1] ** 2 + e1[2] ** 2)
    for d in range(3):
        e1[d] /= nrm
    e2 = np.empty(3)
    e2[0] = u[1] * e1[2] - u[2] * e1[1]
    e2[1] = u[2] * e1[0] - u[0] * e1[2]
    e2[2] = u[0] * e1[1] - u[1] * e1[0]
    return e1, e2


@njit(cache=True, nogil=True, error_model="numpy")
def _ray_first_contact(x, c, u, e1, e2, b1, b2, half, two_r, head, nxt, stamp, ray, lo,
                       dims, h):
    """First contact (travel along u from -half) of a grain on the line c + b1 e1 + b2 e2 + t u
    with the grains in the grid; inf on a miss. Each cell is visited once (stamp == ray)."""
    d2 = two_r * two_r
    best = math.inf
    t = -half
    i0 = np.empty(3, np.int64)
    i1 = np.empty(3, np.int64)
    while t < half:
        t2 = min(t + h, half)
        empty = False
        for d in range(3):
            o = c[d] + b1 * e1[d] + b2 * e2[d]
            p1 = o + t * u[d]
            p2 = o + t2 * u[d]
            i0[d] = max(int(math.floor((min(p1, p2) - two_r - lo[d]) / h)), 0)
            i1[d] = min(int(math.floor((max(p1, p2) + two_r - lo[d]) / h)), dims[d] - 1)
            if i0[d] > i1[d]:
                empty = True
        if not empty:
            for ix in range(i0[0], i1[0] + 1):
                for iy in range(i0[1], i1[1] + 1):
                    base = (ix * dims[1] + iy) * dims[2]
                    for iz in range(i0[2], i1[2] + 1):
                        idx = base + iz
                        if stamp[idx] == ray:
                            continue
                        stamp[idx] = ray
                        g = head[idx]
                        while g >= 0:
                            r0 = x[g, 0] - c[0]
                            r1 = x[g, 1] - c[1]
                            r2 = x[g, 2] - c[2]
                            q1 = r0 * e1[0] + r1 * e1[1] + r2 * e1[2] - b1
                            q2 = r0 * e2[0] + r1 * e2[1] + r2 * e2[2] - b2
                            pp = q1 * q1 + q2 * q2
                            if pp <= d2:
                                s = (r0 * u[0] + r1 * u[1] + r2 * u[2]) - math.sqrt(d2 - pp)
                                if s < best:
                                    best = s
                            g = nxt[g]
        # grains not visited yet project beyond t2 on the line: they touch after t2 - 2r
        if best <= t2 - two_r:
            break
        t = t2
    return best


@njit(cache=True, nogil=True, error_model="numpy")
def _exact_extent(x, k, c):
    rmax = 0.0
    for i in range(k):
        rr = (x[i, 0] - c[0]) ** 2 + (x[i, 1] - c[1]) ** 2 + (x[i, 2] - c[2]) ** 2
        rmax = max(rmax, rr)
    return math.sqrt(rmax)


@njit(cache=True, nogil=True, error_model="numpy")
def bpca_grow(x, k, csum, cref, fstate, istate, head, nxt, stamp, lo, dims, h, normals,
              uniforms, j, two_r):
    """Add grains to the BPCA ``x[:k]`` with the shots ``normals[j:]`` (direction: a normalised
    Gaussian 3-vector) and ``uniforms[j:]`` (offset: radius sqrt(U0), angle 2 pi U1 on the
    launch disk). The launch disk has radius R + 2r about the centre of mass, R an upper
    bound of the aggregate's extent kept as R_ref + |c - c_ref| (R_ref: exact extent about
    c_ref, recomputed when the centre has drifted by 5 % of it); a larger disk only adds misses,
    so hits stay uniform over the aggregate's cross-section. ``fstate[0]`` = R_ref [m],
    ``istate[0]`` = ray counter (cell stamps).

    Returns (k, j, status): status 0 = shots used up, 1 = aggregate complete, 2 = the last grain
    (k - 1) lies outside the grid (the caller grows the grid, then inserts it)."""
    n = x.shape[0]
    c = np.empty(3)
    u = np.empty(3)
    while k < n:
        if j >= normals.shape[0]:
            return k, j, 0
        for d in range(3):
            c[d] = csum[d] / k
        drift = math.sqrt((c[0] - cref[0]) ** 2 + (c[1] - cref[1]) ** 2 + (c[2] - cref[2]) ** 2)
        if drift > 0.05 * (fstate[0] + two_r):
            for d in range(3):
                cref[d] = c[d]
            fstate[0] = _exact_extent(x, k, c)
            drift = 0.0
        bound = fstate[0] + drift
        nv = math.sqrt(normals[j, 0] ** 2 + normals[j, 1] ** 2 + normals[j, 2] ** 2)
        rho = (bound + two_r) * math.sqrt(uniforms[j, 0])
        ang = 2.0 * math.pi * uniforms[j, 1]
        for d in range(3):
            u[d] = normals[j, d] / max(nv, 1e-300)
        j += 1
        if nv <= 1e-12:
            continue
        e1, e2 = _frame(u)
        b1, b2 = rho * math.cos(ang), rho * math.sin(ang)
        # grains within `bound` of c and 2r of the line project on it within +-half of t = 0
        side = max(rho - two_r, 0.0)
        half = math.sqrt(max(bound * bound - side * side, 0.0)) + 1e-9 * two_r
        istate[0] += 1
        s = _ray_first_contact(x, c, u, e1, e2, b1, b2, half, two_r, head, nxt, stamp,
                               istate[0], lo, dims, h)
        if s == math.inf:
            continue
        for d in range(3):
            x[k, d] = c[d] + b1 * e1[d] + b2 * e2[d] + s * u[d]
            csum[d] += x[k, d]
        rr = math.sqrt((x[k, 0] - cref[0]) ** 2 + (x[k, 1] - cref[1]) ** 2
                       + (x[k, 2] - cref[2]) ** 2)
        fstate[0] = max(fstate[0], rr)
        k += 1
        if not grid_insert(x, k - 1, head, nxt, lo, dims, h):
            return k, j, 2
    return k, j, 1


@njit(cache=True, nogil=True, error_model="numpy")
def grid_fill(x, k, head, nxt, lo, dims, h):
    """Put grains 0..k-1 in the grid (empty on entry); False if one lies outside it."""
    for i in range(k):
        if not grid_insert(x, i, head, nxt, lo, dims, h):
            return False
    return True
