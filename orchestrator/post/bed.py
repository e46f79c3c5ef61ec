"""Analysis of a settled granular bed: bulk porosity, bed height, coordination number.

The porosity window keeps at least two grain diameters from every wall, from the floor and
from the free surface (issue 2), so wall ordering and the loose surface layer stay out of the
bulk value.  Axes without walls are periodic and use the full width.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from . import metrics

#: Distance kept from walls, floor and surface, in grain diameters.
WINDOW_MARGIN_DIAMETERS = 2.0


def bed_window(positions: np.ndarray, radii: np.ndarray, lo: list[float], hi: list[float],
               walls: list[str]) -> tuple[np.ndarray, np.ndarray, float]:
    """The bulk window (lo, hi) in m and the bed height (m above the floor).

    The free surface is where the smoothed solid-fraction profile falls to half its bulk
    value (:func:`orchestrator.post.metrics.bed_height`).
    """
    d = 2.0 * float(radii.max())
    top = float(metrics.bed_height(positions, radii, lo_xy=lo[:2], hi_xy=hi[:2]))
    margin = WINDOW_MARGIN_DIAMETERS * d
    wlo = np.array(lo, dtype=float)
    whi = np.array(hi, dtype=float)
    for k, axis in enumerate("xy"):
        if axis in walls:
            wlo[k] += margin
            whi[k] -= margin
    wlo[2] = lo[2] + margin
    whi[2] = top - margin
    return wlo, whi, top - lo[2]


def bed_metrics(positions: np.ndarray, radii: np.ndarray, lo: list[float], hi: list[float],
                walls: list[str]) -> dict[str, Any]:
    """Porosity (bulk window), bed height (m), mean coordination number (grains in the window).

    Parameters
    ----------
    positions : (N, 3) array, m
    radii : (N,) array, m
    lo, hi : container corners, m
    walls : which container faces are walls (``floor``, ``x``, ``y``, ``ceiling``)
    """
    wlo, whi, height = bed_window(positions, radii, lo, hi, walls)
    out: dict[str, Any] = {"bed_height_m": height, "grains": int(len(radii)),
                           "window_lo_m": wlo.tolist(), "window_hi_m": whi.tolist()}
    if np.any(whi <= wlo):
        out.update(porosity=None, solid_fraction=None, mean_coordination=None,
                   note="bed too small for a bulk window two diameters from walls and surface")
        return out
    porosity = float(metrics.porosity_in_window(positions, radii, wlo, whi))
    z = metrics.coordination_numbers(positions, radii)
    inside = np.all((positions >= wlo) & (positions <= whi), axis=1)
    out.update(porosity=porosity, solid_fraction=1.0 - porosity,
               mean_coordination=float(z[inside].mean()) if inside.any() else None,
               grains_in_window=int(inside.sum()))
    return out


def analyse_final(path: Path, scene: Any) -> dict[str, Any]:
    """Bed metrics from the final full-precision dump of a bed scene."""
    from .dump_text import DumpReader

    with DumpReader(path) as reader:
        frame = reader[-1]
    c = scene.container
    return bed_metrics(frame.positions, frame["radius"], list(c.lo), list(c.hi), list(c.walls))
