"""The grains' initial state (positions, velocities, spins, ids), validated before any
compiled code sees it."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


def vectors(name: str, arr: Any, n: int | None) -> np.ndarray:
    """``arr`` as a fresh C-ordered float64 (n, 3) array of finite rows; ValueError naming
    ``name``, the shape or the first bad row otherwise."""
    try:
        a = np.array(arr, dtype=np.float64, copy=True, order="C")
    except (TypeError, ValueError):
        raise ValueError(f"{name}: cannot be converted to a float64 array") from None
    if a.ndim != 2 or a.shape[1] != 3 or (n is not None and a.shape[0] != n):
        want = f"({n}, 3)" if n is not None else "(N, 3)"
        raise ValueError(f"{name}: shape {a.shape}, expected {want}")
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{name}: row {k} is not finite ({a[k].tolist()})")
    return a


@dataclass(frozen=True)
class GrainState:
    """Positions [m], velocities [m/s], spins omega [rad/s] ((N, 3) float64 arrays, owned:
    the simulation advances them in place) and unique ids ((N,) int64) of N >= 1 grains."""

    positions: np.ndarray
    velocities: np.ndarray
    omegas: np.ndarray
    ids: np.ndarray

    @classmethod
    def from_arrays(cls, positions: Any, velocities: Any = None, omegas: Any = None,
                    ids: Any = None) -> "GrainState":
        """Validated copies; velocities and omegas default to zeros, ids to 0..N-1."""
        x = vectors("positions", positions, None)
        n = x.shape[0]
        if n < 1:
            raise ValueError("positions: at least one grain is required")
        v = np.zeros((n, 3)) if velocities is None else vectors("velocities", velocities, n)
        w = np.zeros((n, 3)) if omegas is None else vectors("omegas", omegas, n)
        if ids is None:
            id_array = np.arange(n, dtype=np.int64)
        else:
            id_array = np.array(ids, dtype=np.int64).reshape(-1)
            if id_array.shape[0] != n:
                raise ValueError(f"ids: {id_array.shape[0]} ids for {n} grains")
            if np.unique(id_array).size != n:
                raise ValueError("ids: ids must be unique")
        return cls(x, v, w, id_array)

    @property
    def n(self) -> int:
        """Number of grains."""
        return self.positions.shape[0]

    def max_speed(self) -> float:
        """Largest grain speed |v| [m/s]."""
        v = self.velocities
        return float(np.sqrt((v * v).sum(axis=1)).max())
