"""O(N) neighbour search: a cell grid built by counting sort, and a half Verlet list.

The grid has cells of edge >= cutoff. Its size is bounded by a few cells per grain: along a
direction whose extent would need more cells than the bound, cell coordinates are taken modulo
the grid size (a "folded" grid). Folding never loses a neighbour (true neighbour cells map to
neighbouring folded cells); it can only add far grains to a cell, which the distance test
removes. So memory stays O(N) even when fragments fly far apart.

The list holds, for each grain i, the grains j > i closer than cutoff = 2 r + skin, in a
deterministic order (grid traversal order, grain index order inside a cell). It is valid as long
as no grain moved more than skin/2 since the build; the integrator checks this every step.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .params import BLOCK, PAR_MIN


@njit(cache=True, nogil=True, error_model="numpy")
def _grid_dims(x, cell, max_cells):
    n = x.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for d in range(3):
        lo[d] = x[0, d]
        hi[d] = x[0, d]
    for i in range(n):
        for d in range(3):
            v = x[i, d]
            if v < lo[d]:
                lo[d] = v
            if v > hi[d]:
                hi[d] = v
    dims = np.empty(3, np.int64)
    for d in range(3):
        dims[d] = int(math.floor((hi[d] - lo[d]) / cell)) + 1
    wrap = np.zeros(3, np.int64)
    # fold the longest directions until the grid has at most max_cells cells
    for _ in range(64):
        tot = dims[0] * dims[1] * dims[2]
        if tot <= max_cells:
            break
        k = 0
        for d in range(1, 3):
            if dims[d] > dims[k]:
                k = d
        newd = max(3, dims[k] // 2)
        if newd == dims[k]:
            break
        dims[k] = newd
        wrap[k] = 1
    return lo, dims, wrap


@njit(cache=True, nogil=True, error_model="numpy")
def _cell_coord(v, lo, cell):
    return int(math.floor((v - lo) / cell))


@njit(cache=True, nogil=True, error_model="numpy")
def _cell_id(x, i, lo, cell, dims, wrap):
    c = 0
    for d in range(3):
        q = _cell_coord(x[i, d], lo[d], cell)
        if wrap[d] == 1:
            q = q % dims[d]
        c = c * dims[d] + q
    return c


@njit(cache=True, nogil=True, error_model="numpy")
def build_grid(x, cell, max_cells):
    """Counting-sort grains into a (possibly folded) grid.

    The cell of a grain is recomputed from its position where it is needed instead of being
    stored, and the tables are int32: the grid's transient memory is ``start`` and ``fill``,
    8 B per cell (at most ``max_cells``), and ``order``, 4 B per grain (a stored (N, 3) int64
    coordinate table, an int64 cell id and int64 tables made the peak of a list rebuild up to
    136 B per grain at 4 N cells, against 36 B now).

    Returns
    -------
    lo, dims, wrap, start (ncell+1) int32, order (N) int32 grains sorted by cell (stable:
    index order within a cell).
    """
    n = x.shape[0]
    lo, dims, wrap = _grid_dims(x, cell, max_cells)
    ncell = dims[0] * dims[1] * dims[2]
    # int32: every entry is a grain index or count (< N < 2^31)
    start = np.zeros(ncell + 1, np.int32)
    for i in range(n):
        start[_cell_id(x, i, lo, cell, dims, wrap) + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int32)
    for i in range(n):
        c = _cell_id(x, i, lo, cell, dims, wrap)
        order[fill[c]] = i
        fill[c] += 1
    return lo, dims, wrap, start, order


@njit(cache=True, nogil=True, error_model="numpy")
def _fill_block(b, x, cut2, lo, cell, dims, wrap, start, order, nbr, nnbr):
    n = x.shape[0]
    cap = nbr.shape[1]
    lo_i = b * BLOCK
    hi_i = min(n, lo_i + BLOCK)
    most = 0
    for i in range(lo_i, hi_i):
        cnt = 0
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2]
        ci0 = _cell_coord(xi0, lo[0], cell)
        ci1 = _cell_coord(xi1, lo[1], cell)
        ci2 = _cell_coord(xi2, lo[2], cell)
        for ox in range(-1, 2):
            cx = ci0 + ox
            if wrap[0] == 1:
                cx = cx % dims[0]
            elif cx < 0 or cx >= dims[0]:
                continue
            for oy in range(-1, 2):
                cy = ci1 + oy
                if wrap[1] == 1:
                    cy = cy % dims[1]
                elif cy < 0 or cy >= dims[1]:
                    continue
                for oz in range(-1, 2):
                    cz = ci2 + oz
                    if wrap[2] == 1:
                        cz = cz % dims[2]
                    elif cz < 0 or cz >= dims[2]:
                        continue
                    c = (cx * dims[1] + cy) * dims[2] + cz
                    for q in range(start[c], start[c + 1]):
                        j = order[q]
                        if j <= i:
                            continue
                        dx = x[j, 0] - xi0
                        dy = x[j, 1] - xi1
                        dz = x[j, 2] - xi2
                        if dx * dx + dy * dy + dz * dz < cut2:
                            if cnt < cap:
                                nbr[i, cnt] = j
                            cnt += 1
        nnbr[i] = cnt
        if cnt > most:
            most = cnt
    return most


@njit(cache=True, nogil=True, parallel=True, error_model="numpy")
def _fill_parallel(x, cut2, lo, cell, dims, wrap, start, order, nbr, nnbr, most):
    nb = most.shape[0]
    for b in prange(nb):
        most[b] = _fill_block(np.int64(b), x, cut2, lo, cell, dims, wrap, start, order, nbr,
                              nnbr)


@njit(cache=True, nogil=True, error_model="numpy")
def build_half_list(x, cutoff, nbr, nnbr, parallel=False):
    """(Re)build the half Verlet list; grows ``nbr`` when a grain has more neighbours.

    Parameters
    ----------
    x : (N, 3) float64 positions [m].
    cutoff : float, list cutoff 2 r + skin [m].
    nbr : (N, cap) int32 neighbour table (output; may be replaced by a wider one).
    nnbr : (N,) int32 neighbour counts (output).
    parallel : bool, use the parallel fill (large N, several threads).

    Returns
    -------
    nbr : the (possibly reallocated) table.
    """
    n = x.shape[0]
    if n == 0:
        return nbr
    cell = cutoff
    max_cells = max(64, 4 * n)
    lo, dims, wrap, start, order = build_grid(x, cell, max_cells)
    # with fewer than 3 cells along a folded direction the 27-cell stencil would visit a cell
    # twice; _grid_dims never folds below 3 cells.
    nb = (n + BLOCK - 1) // BLOCK
    most = np.zeros(nb, np.int64)
    cut2 = cutoff * cutoff
    for _ in range(8):
        if parallel and n >= PAR_MIN:
            _fill_parallel(x, cut2, lo, cell, dims, wrap, start, order, nbr, nnbr, most)
        else:
            for b in range(nb):
                most[b] = _fill_block(b, x, cut2, lo, cell, dims, wrap, start, order, nbr,
                                      nnbr)
        need = 0
        for b in range(nb):
            if most[b] > need:
                need = most[b]
        if need <= nbr.shape[1]:
            break
        nbr = np.zeros((n, need + 8), np.int32)
    return nbr


@njit(cache=True, nogil=True, error_model="numpy")
def _flatten_pairs(nbr, nnbr):
    total = 0
    for i in range(nnbr.shape[0]):
        total += nnbr[i]
    out = np.empty((total, 2), np.int64)
    k = 0
    for i in range(nnbr.shape[0]):
        for c in range(nnbr[i]):
            out[k, 0] = i
            out[k, 1] = nbr[i, c]
            k += 1
    return out


def pairs_within(x: np.ndarray, reach: float) -> np.ndarray:
    """Every pair of points closer than or at ``reach``, from the kernel's own cell grid.

    The set-up's and the :class:`~jkr_kernel.simulation.Simulation`'s fixed-radius pair
    searches (initial bonds, overlap checks, the contact count of a generated aggregate) use
    this instead of a k-d tree, so that a kernel run does not load ``scipy.spatial`` (~24 MiB
    of resident libraries, ~50 B per grain at 512,000 grains).  Memory: an (N, w) int32 table
    of the neighbours closer than ``reach`` (w the most any point has) and the pairs.

    Parameters
    ----------
    x : (N, 3) array of float
        Points [m].
    reach : float
        Largest centre distance of a listed pair [m] (> 0, finite).

    Returns
    -------
    (P, 2) int64 array
        Index pairs (i < j) with ``|x_j - x_i| <= reach`` (the Euclidean norm, as
        ``numpy.linalg.norm`` computes it), sorted by i, then j.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"x has shape {x.shape}: expected (N, 3) positions")
    reach = float(reach)
    if not (math.isfinite(reach) and reach > 0.0):
        raise ValueError(f"reach = {reach!r}: must be a finite distance > 0 m")
    n = x.shape[0]
    if n < 2:
        return np.zeros((0, 2), np.int64)
    # the grid's test is d^2 < cutoff^2: a cutoff a hair above reach keeps the pairs at reach,
    # and the exact test below drops the rest
    nnbr = np.zeros(n, np.int32)
    nbr = build_half_list(x, reach * (1.0 + 1e-9), np.zeros((n, 8), np.int32), nnbr, False)
    pairs = _flatten_pairs(nbr, nnbr)
    del nbr
    d = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
    pairs = pairs[d <= reach]
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
