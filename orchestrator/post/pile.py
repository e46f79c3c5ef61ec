"""Analysis of a settled pile (the ``pile`` scene kind): bulk porosity, coordination and the
decay of the kinetic energy.

Settling is chaotic, so two engines (or two seeds) agree only statistically; the observables
are chosen to be robust: the porosity from exact sphere-box volumes in a window
``window_margin`` diameters inside the side walls, the floor and the free surface; the mean
coordination number of the grains with centres in that window and of all grains (contacts by
cKDTree, gaps <= 1e-3 r count); and the times at which the kinetic energy falls below 1e-3 and
1e-4 of its peak (interpolated in log KE between samples).  SI units throughout.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from . import metrics
from .support import set_missing


def decay_time(t: np.ndarray, ke: np.ndarray, fraction: float) -> float:
    """First time after the KE peak at which KE < fraction x peak [s], interpolated in
    log KE between samples (NaN if it never does).

    Parameters
    ----------
    t : ndarray [s]
        Sample times.
    ke : ndarray [J]
        Kinetic energy at those times.
    fraction : float
        The level, as a fraction of the peak.
    """
    k0 = int(np.argmax(ke))
    level = fraction * ke[k0]
    below = np.flatnonzero(ke[k0:] < level)
    if below.size == 0:
        return math.nan
    k = k0 + int(below[0])
    la, lb = math.log(ke[k - 1]), math.log(max(ke[k], 1e-300))
    return float(t[k - 1] + (t[k] - t[k - 1]) * (la - math.log(level)) / (la - lb))


def pile_window(positions: np.ndarray, radius: float, lo: Sequence[float], hi: Sequence[float],
                margin_diameters: float) -> tuple[np.ndarray, np.ndarray, float]:
    """The porosity window (lo, hi) [m], ``margin_diameters`` grain diameters inside the box
    ``lo``-``hi`` [m] (side walls and floor) and below the free surface
    (``metrics.bed_height``: where the smoothed solid-fraction profile falls to half its bulk
    value), and the pile height above ``lo[2]`` [m]."""
    r = np.full(len(positions), radius)
    top = float(metrics.bed_height(positions, r, lo_xy=list(lo[:2]), hi_xy=list(hi[:2])))
    margin = margin_diameters * 2.0 * radius
    wlo = np.array(lo, float) + margin
    whi = np.array(hi, float) - margin
    whi[2] = top - margin
    return wlo, whi, top - lo[2]


def pile_metrics(positions: np.ndarray, radius: float, lo: Sequence[float],
                 hi: Sequence[float], margin_diameters: float, time_s: np.ndarray,
                 kinetic_J: np.ndarray) -> dict[str, Any]:
    """Porosity (exact sphere-box volumes in :func:`pile_window`), coordination (grains with
    centres in the window, and all grains) and the KE decay of a settled pile.

    Parameters
    ----------
    positions : ndarray (N, 3) [m]
        Final grain centres.
    radius : float [m]
        Grain radius (one size).
    lo, hi : sequence of float [m]
        The container.
    margin_diameters : float
        Distance of the window from the walls, floor and surface, in grain diameters.
    time_s, kinetic_J : ndarray
        Kinetic-energy samples [s], [J] (translation plus rotation).
    """
    r = np.full(len(positions), radius)
    wlo, whi, height = pile_window(positions, radius, lo, hi, margin_diameters)
    z = metrics.coordination_numbers(positions, r)
    inside = np.all((positions >= wlo) & (positions <= whi), axis=1)
    out: dict[str, Any] = {
        "pile_height_m": height, "window_lo_m": wlo.tolist(), "window_hi_m": whi.tolist(),
        "grains_in_window": int(inside.sum()),
        "coordination_all": float(z.mean()),
        "ke_peak_J": float(kinetic_J.max()),
        "t_ke_peak_s": float(time_s[int(np.argmax(kinetic_J))]),
        "ke_final_over_peak": float(kinetic_J[-1] / kinetic_J.max()),
    }
    if inside.any() and bool(np.all(whi > wlo)):
        out["porosity"] = float(metrics.porosity_in_window(positions, r, wlo, whi))
        out["mean_coordination"] = float(z[inside].mean())
    else:
        set_missing(out, f"the porosity window {margin_diameters:g} d inside the walls, floor and "
                    f"surface of a pile {height:.4g} m high holds no grain", "porosity",
                    "mean_coordination")
    for fraction, key in ((1e-3, "t_ke_1e-3_s"), (1e-4, "t_ke_1e-4_s")):
        out[key] = decay_time(time_s, kinetic_J, fraction)
        if math.isnan(out[key]):
            set_missing(out, f"the kinetic energy did not fall below {fraction:g} of its peak "
                        f"within the run ({time_s[-1]:.4g} s)", key)
    return out
