"""Spatial ordering of grains: a Morton (Z-order) permutation, so that grains close in space
are close in memory.

Generators and set-ups list grains in the order they were made (a BPCA grain's neighbours are
spread over the whole array), so a contact's two grains are usually far apart in memory and
every contact evaluation misses the caches. Sorting the grains along a Morton curve of cells of
edge ``cell`` puts neighbours a few rows apart; the initial contacts, sorted by grain, follow.
The permutation is a pure function of the positions (a stable sort), hence deterministic.
"""
from __future__ import annotations

import numpy as np

#: bits per axis of the Morton code (3 x 21 = 63 bits)
BITS = 21


def _spread_bits(q: np.ndarray) -> np.ndarray:
    """Insert two zero bits between the low 21 bits of each uint64 (the classic magic-number
    bit spread)."""
    q = q & np.uint64(0x1FFFFF)
    q = (q | (q << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    q = (q | (q << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    q = (q | (q << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    q = (q | (q << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    q = (q | (q << np.uint64(2))) & np.uint64(0x1249249249249249)
    return q


def morton_order(x: np.ndarray, cell: float) -> np.ndarray:
    """Permutation (int64, length N) that lists the grains at positions ``x`` [m] ((N, 3)) in
    Morton order of the cells of edge ``cell`` [m] (cells beyond 2^21 along an axis are
    clamped; ties keep the input order)."""
    x = np.asarray(x, dtype=np.float64)
    if x.shape[0] == 0:
        return np.zeros(0, np.int64)
    q = np.floor((x - x.min(axis=0)) / float(cell))
    q = np.clip(q, 0, 2**BITS - 1).astype(np.uint64)
    code = (_spread_bits(q[:, 0]) << np.uint64(2)) | (_spread_bits(q[:, 1]) << np.uint64(1)) \
        | _spread_bits(q[:, 2])
    return np.argsort(code, kind="stable").astype(np.int64)
