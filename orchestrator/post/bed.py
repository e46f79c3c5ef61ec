"""Analysis of a settled granular bed: bulk porosity, bed height, coordination number.

The porosity window keeps at least two grain diameters from every wall, from the floor and
from the free surface, so wall ordering and the loose surface layer stay out of the bulk value.
Axes without walls are periodic and use the full width.

Every value states its support (``metrics["support"]``: grains whose centre is in the window,
the window's volume and its height in grain diameters) and its standard error:

* porosity: from sub-windows: the window cut in halves along each axis (8 blocks of equal
  volume), error = sd(block porosities) / sqrt(8);
* mean coordination: sd(z) / sqrt(n) over the n grains in the window.

Below :data:`MIN_WINDOW_HEIGHT_DIAMETERS` or :data:`MIN_WINDOW_GRAINS` the porosity, solid
fraction and coordination are ``None`` and ``metrics["missing"]`` says why (the thresholds
and the measurement behind them are in ``orchestrator/post/README.md``).  The whole-bed solid
fraction (all grains over floor area x bed height) is always given: it includes the wall and
surface layers, so it is not the bulk value, but it rests on every grain.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics
from .support import set_missing, set_support

#: Distance kept from walls, floor and surface, in grain diameters.
WINDOW_MARGIN_DIAMETERS = 2.0
#: Thinnest porosity window, in grain diameters, for which porosity is reported: below one
#: diameter the sub-window error underestimates the measured window-to-window spread
#: (0.0076 against 0.0109 at 0.25 d on bed-quick; 0.9 to 1.35 times it from 1 d up).
MIN_WINDOW_HEIGHT_DIAMETERS = 1.0
#: Fewest grain centres in the window for porosity and coordination to be reported: the
#: porosity's spread over window positions on bed-quick is 0.066 / sqrt(N) for every window
#: shape measured, so 200 grains keep it below 0.005 (half a percentage point).
MIN_WINDOW_GRAINS = 200
#: Sub-windows per axis for the porosity's standard error.
SUBWINDOWS_PER_AXIS = 2


def bed_window(positions: np.ndarray, radii: np.ndarray, lo: list[float], hi: list[float],
               walls: list[str]) -> tuple[np.ndarray, np.ndarray, float]:
    """The bulk window (lo, hi) in m and the bed height (m above the floor).

    The free surface is where the smoothed solid-fraction profile falls to half its bulk
    value (:func:`orchestrator.post.metrics.bed_height`).  With no grains the height is 0 and
    the window empty.
    """
    if len(radii) == 0:
        return np.array(lo, dtype=float), np.array(lo, dtype=float), 0.0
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


def porosity_support(positions: np.ndarray, radii: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                     per_axis: int = SUBWINDOWS_PER_AXIS) -> dict[str, Any]:
    """Porosity of a window with its sub-window standard error and its sample.

    Parameters
    ----------
    positions : (N, 3) array, m
    radii : (N,) array, m
    lo, hi : (3,) arrays, m
        Window corners (hi > lo on every axis).
    per_axis : int
        Sub-windows per axis (``per_axis**3`` blocks of equal volume).

    Returns
    -------
    dict
        ``porosity`` (window), ``porosity_err`` (sd of the block porosities / sqrt(blocks); NaN
        for one block), ``grains`` (centres inside), ``window_volume_m3``.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    vols = metrics.sphere_box_volumes(positions, radii, lo, hi) if len(radii) else np.zeros(0)
    near = vols > 0
    x, r = positions[near], radii[near]
    vw = float(np.prod(hi - lo))
    porosity = 1.0 - float(vols.sum()) / vw
    edges = [np.linspace(lo[k], hi[k], per_axis + 1) for k in range(3)]
    blocks = []
    for i in range(per_axis):
        for j in range(per_axis):
            for k in range(per_axis):
                blo = np.array([edges[0][i], edges[1][j], edges[2][k]])
                bhi = np.array([edges[0][i + 1], edges[1][j + 1], edges[2][k + 1]])
                blocks.append(metrics.porosity_in_window(x, r, blo, bhi) if len(r) else 1.0)
    err = float(np.std(blocks, ddof=1) / math.sqrt(len(blocks))) if len(blocks) > 1 else math.nan
    inside = int(np.all((positions >= lo) & (positions <= hi), axis=1).sum()) if len(radii) else 0
    return {"porosity": porosity, "porosity_err": err, "grains": inside, "window_volume_m3": vw}


def _window_problem(height_d: float, grains: int) -> str | None:
    """Why the window cannot support a bulk porosity (None when it can)."""
    if not height_d > 0:
        return (f"bed too shallow for a bulk window {WINDOW_MARGIN_DIAMETERS:g} diameters from "
                f"walls, floor and surface (window height {height_d:.3g} d)")
    if height_d < MIN_WINDOW_HEIGHT_DIAMETERS:
        return (f"bulk window {height_d:.3g} grain diameters high, below the "
                f"{MIN_WINDOW_HEIGHT_DIAMETERS:g} d minimum")
    if grains < MIN_WINDOW_GRAINS:
        return f"{grains} grains in the bulk window, below the {MIN_WINDOW_GRAINS} minimum"
    return None


def _whole_bed_solid_fraction(radii: np.ndarray, lo: list[float], hi: list[float],
                              height: float) -> float | None:
    area = (hi[0] - lo[0]) * (hi[1] - lo[1])
    if not height > 0 or len(radii) == 0:
        return None
    return float(np.sum(4.0 / 3.0 * np.pi * radii**3) / (area * height))


def bed_metrics(positions: np.ndarray, radii: np.ndarray, lo: list[float], hi: list[float],
                walls: list[str]) -> dict[str, Any]:
    """Porosity (bulk window), bed height (m), mean coordination number (grains in the window).

    Parameters
    ----------
    positions : (N, 3) array, m
    radii : (N,) array, m
    lo, hi : container corners, m
    walls : which container faces are walls (``floor``, ``x``, ``y``, ``ceiling``)

    Returns
    -------
    dict
        ``bed_height_m``, ``grains``, ``window_lo_m``/``window_hi_m``, ``window_height_d``,
        ``window_volume_m3``, ``grains_in_window``; ``porosity``/``solid_fraction`` with
        ``*_err``, ``mean_coordination`` with ``mean_coordination_err`` (None below the minimum
        support, see the module docstring), ``solid_fraction_whole_bed``, ``support`` and,
        when something is missing, ``missing``.
    """
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    wlo, whi, height = bed_window(positions, radii, lo, hi, walls)
    d = 2.0 * float(np.median(radii)) if len(radii) else math.nan
    window_h = float(whi[2] - wlo[2])
    height_d = window_h / d if d > 0 else 0.0
    open_window = bool(np.all(whi > wlo))
    vw = float(np.prod(whi - wlo)) if open_window else 0.0
    out: dict[str, Any] = {"bed_height_m": height, "grains": int(len(radii)),
                           "window_lo_m": wlo.tolist(), "window_hi_m": whi.tolist(),
                           "window_height_d": height_d, "window_volume_m3": vw,
                           "solid_fraction_whole_bed": _whole_bed_solid_fraction(radii, lo, hi, height)}
    set_support(out, "solid_fraction_whole_bed", grains=int(len(radii)))
    names = ("porosity", "solid_fraction", "mean_coordination")
    out.update({f"{name}_err": None for name in names})  # no value, no error (reason: missing)
    if not open_window or len(radii) == 0:
        out["grains_in_window"] = 0
        for name in ("porosity", "mean_coordination"):
            set_support(out, name, grains=0, window_volume_m3=vw, window_height_d=height_d,
                        min_grains=MIN_WINDOW_GRAINS, min_height_d=MIN_WINDOW_HEIGHT_DIAMETERS)
        if len(radii) == 0:
            reason = "no grains in the bed"
        elif height_d > 0:
            reason = (f"container too narrow for a bulk window {WINDOW_MARGIN_DIAMETERS:g} "
                      "diameters from its side walls")
        else:
            reason = _window_problem(height_d, 0)
        set_missing(out, reason, *names)
        return out
    inside = np.all((positions >= wlo) & (positions <= whi), axis=1)
    n = int(inside.sum())
    out["grains_in_window"] = n
    for name in ("porosity", "mean_coordination"):
        set_support(out, name, grains=n, window_volume_m3=vw, window_height_d=height_d,
                    min_grains=MIN_WINDOW_GRAINS, min_height_d=MIN_WINDOW_HEIGHT_DIAMETERS)
    problem = _window_problem(height_d, n)
    if problem is not None:
        set_missing(out, problem, *names)
        return out
    ps = porosity_support(positions, radii, wlo, whi)
    z = metrics.coordination_numbers(positions, radii)[inside].astype(float)
    out.update(porosity=ps["porosity"], porosity_err=ps["porosity_err"],
               solid_fraction=1.0 - ps["porosity"], solid_fraction_err=ps["porosity_err"],
               mean_coordination=float(z.mean()),
               mean_coordination_err=float(z.std(ddof=1) / math.sqrt(n)))
    return out


def analyse_final(path: Path, scene: Any) -> dict[str, Any]:
    """Bed metrics from the final full-precision dump of a bed scene."""
    from .dump_text import DumpReader

    with DumpReader(path) as reader:
        frame = reader[-1]
    c = scene.container
    if frame.n_atoms == 0:
        return bed_metrics(np.empty((0, 3)), np.empty(0), list(c.lo), list(c.hi), list(c.walls))
    return bed_metrics(frame.positions, frame["radius"], list(c.lo), list(c.hi), list(c.walls))
