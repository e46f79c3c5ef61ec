"""Contact geometry of spheres: which grains touch, with the minimum image across periodic axes.

Both the post-processor (coordination numbers, :mod:`orchestrator.post.metrics`) and the
physics layer (the elastic energy stored in a bed's contacts,
:mod:`orchestrator.physics.stiffness_switch`) need it, so it sits below both.  Positions and
radii are in m.  Grains i, j touch when ``|x_i - x_j| <= (r_i + r_j) (1 + contact_tolerance / 2)``,
i.e. the gap is at most ``contact_tolerance`` times the pair's mean radius.  Walls are not
grains: wall contacts are not counted.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["as_positions", "as_radii", "contact_pairs", "coordination_numbers", "minimum_image"]


def as_positions(positions) -> np.ndarray:
    """``positions`` as a float64 (N, 3) array, m (ValueError naming the shape otherwise)."""
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"positions must have shape (N, 3), got {p.shape}")
    return p


def as_radii(radii, n: int) -> np.ndarray:
    """``radii`` (one value or N) as a float64 (N,) array of non-negative radii, m."""
    r = np.asarray(radii, dtype=np.float64)
    if r.ndim == 0:
        r = np.full(n, float(r))
    if r.shape != (n,):
        raise ValueError(f"radii must have shape ({n},), got {r.shape}")
    if np.any(r < 0):
        raise ValueError("radii must be non-negative")
    return r


def minimum_image(delta: np.ndarray, length: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """Separation vectors ``delta`` (M, 3) [m] folded to their nearest periodic image along the
    ``periodic`` axes of a box with edge lengths ``length`` (3,) [m]; other axes unchanged."""
    return delta - np.where(periodic, np.round(delta / length) * length, 0.0)


def _box_geometry(box, periodic) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    if box is None:
        return None
    if hasattr(box, "lo") and hasattr(box, "hi"):
        lo, hi = np.asarray(box.lo, float), np.asarray(box.hi, float)
        if periodic is None and getattr(box, "boundary", None) is not None:
            periodic = box.periodic
        if getattr(box, "tilt", None) is not None and np.any(np.asarray(box.tilt) != 0):
            raise ValueError("periodic contacts in a triclinic box are not supported")
    else:
        lo, hi = (np.asarray(v, dtype=np.float64).reshape(3) for v in box)
    per = np.array([True] * 3 if periodic is None else list(periodic), dtype=bool).reshape(3)
    return lo, hi, per


def contact_pairs(positions, radii, contact_tolerance: float = 1e-3, box=None,
                  periodic: Sequence[bool] | None = None) -> np.ndarray:
    """Pairs of grains in contact.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Grain centres (m).
    radii : array_like, shape (N,)
        Grain radii (m).
    contact_tolerance : float
        Largest gap counted as contact, relative to the pair's mean radius:
        ``d_ij <= (r_i + r_j) * (1 + contact_tolerance / 2)``.
    box : Box or (lo, hi), optional
        Needed for periodic images.
    periodic : sequence of 3 bool, optional
        Periodic axes (default: from ``box.boundary`` 'pp' flags if ``box`` is a
        :class:`~orchestrator.post.frame.Box`, else all three when a box is given).

    Returns
    -------
    ndarray of int64, shape (M, 2)
        Index pairs ``i < j`` (minimum image across periodic axes).
    """
    from scipy.spatial import cKDTree

    p = as_positions(positions)
    r = as_radii(radii, len(p))
    if len(p) < 2:
        return np.empty((0, 2), dtype=np.int64)
    factor = 1.0 + 0.5 * float(contact_tolerance)
    cutoff = 2.0 * float(r.max()) * factor
    geom = _box_geometry(box, periodic)
    if geom is not None and geom[2].any():
        lo, hi, per = geom
        length = hi - lo
        if np.any(length[per] <= 2 * cutoff):
            raise ValueError("periodic box is too small for the contact cutoff")
        q = p - lo
        q[:, per] = np.mod(q[:, per], length[per])
        # non-periodic axes: pad the torus so that no image comes within the cutoff
        span = q.max(axis=0) - np.minimum(q.min(axis=0), 0.0)
        q[:, ~per] -= np.minimum(q.min(axis=0), 0.0)[~per]
        boxsize = np.where(per, length, span + 4.0 * cutoff + 1.0)
        q = np.minimum(q, np.nextafter(boxsize, 0))
        tree = cKDTree(q, boxsize=boxsize)
        pairs = tree.query_pairs(cutoff, output_type="ndarray")
        delta = q[pairs[:, 0]] - q[pairs[:, 1]]
        delta = minimum_image(delta, boxsize, per)
    else:
        tree = cKDTree(p)
        pairs = tree.query_pairs(cutoff, output_type="ndarray")
        delta = p[pairs[:, 0]] - p[pairs[:, 1]]
    if pairs.size == 0:
        return np.empty((0, 2), dtype=np.int64)
    dist = np.sqrt(np.einsum("ij,ij->i", delta, delta))
    touch = dist <= (r[pairs[:, 0]] + r[pairs[:, 1]]) * factor
    out = np.sort(pairs[touch].astype(np.int64), axis=1)
    return out[np.lexsort((out[:, 1], out[:, 0]))]


def coordination_numbers(positions, radii, contact_tolerance: float = 1e-3, box=None,
                         periodic: Sequence[bool] | None = None) -> np.ndarray:
    """Number of grain-grain contacts of every grain.

    Parameters
    ----------
    positions, radii, contact_tolerance, box, periodic
        See :func:`contact_pairs`.

    Returns
    -------
    ndarray of int64, shape (N,)
        Contacts per grain (walls not counted).
    """
    p = as_positions(positions)
    pairs = contact_pairs(p, radii, contact_tolerance, box, periodic)
    return np.bincount(pairs.ravel(), minlength=len(p)).astype(np.int64)
