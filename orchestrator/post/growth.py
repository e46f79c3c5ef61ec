"""The critical growth speed of dust aggregates (docs/physics.md, eq. 12) from a speed sweep.

The review defines u_crit as the collision speed at which the largest aggregate left after a
collision stops being larger than the larger aggregate before it, averaged over impact
parameters (b^2 uniform in [0, (R_a + R_b)^2]). With ``g = L1/N_big - 1`` the net growth of
one case (L1 the grains of the largest remnant, N_big those of the larger original aggregate;
dimensionless, > 0 for growth), the estimator:

1. averages g over the impact parameters at each speed (equal weights: the impact parameters
   are drawn, or stratified, uniformly in b^2, so each stands for the same share of the
   collision cross-section);
2. takes u_crit where that mean first falls from > 0 to <= 0 with rising speed, linearly
   interpolated between the two bracketing speeds (m/s);
3. gives its uncertainty by a paired bootstrap over impact parameters: the same resampled set
   of impact parameters at every speed (the cases at one impact parameter share their
   geometry), the standard deviation and the 16-84 % range of the resampled crossings, and the
   fraction of resamples that have no crossing inside the sweep.

An interpolation error (the mean curve is not straight between the bracketing speeds) is not in
the bootstrap; it is bounded by the bracket itself, which is reported.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["GrowthThreshold", "crossing_speed", "growth_threshold", "mean_growth"]

#: Bootstrap resamples used by :func:`growth_threshold` unless told otherwise.
BOOTSTRAP_SAMPLES = 2000


@dataclass(frozen=True)
class GrowthThreshold:
    """The crossing of the mean net growth through zero.

    Attributes
    ----------
    u_crit : float
        The speed where the mean net growth crosses zero, m/s (nan: no crossing in the sweep).
    error : float
        Standard deviation of the bootstrap crossings, m/s (nan when fewer than two resamples
        cross, 0 with a single impact parameter: no scatter to resample).
    low, high : float
        16th and 84th percentiles of the bootstrap crossings, m/s.
    bracket : tuple of float
        The two measured speeds the crossing lies between, m/s.
    no_crossing_fraction : float
        Fraction of the bootstrap resamples without a crossing inside the sweep.
    speeds : ndarray
        The sorted distinct speeds, m/s.
    mean : ndarray
        Mean net growth at each speed (dimensionless).
    sem : ndarray
        Standard error of that mean over the impact parameters (0 with one impact parameter).
    impact_parameters : int
        Impact parameters per speed (the smallest count over the speeds).
    """

    u_crit: float
    error: float
    low: float
    high: float
    bracket: tuple[float, float]
    no_crossing_fraction: float
    speeds: np.ndarray
    mean: np.ndarray
    sem: np.ndarray
    impact_parameters: int


def crossing_speed(speeds: np.ndarray, values: np.ndarray) -> tuple[float, tuple[float, float]]:
    """The first speed where ``values`` falls from > 0 to <= 0, linearly interpolated, m/s.

    Parameters
    ----------
    speeds : ndarray, shape (S,)
        Increasing speeds, m/s.
    values : ndarray, shape (S,)
        The mean net growth at each speed (dimensionless).

    Returns
    -------
    (float, (float, float))
        The crossing (nan when the values never fall from positive to non-positive, or start
        non-positive) and the bracketing speeds (nan, nan when none).
    """
    s, v = np.asarray(speeds, float), np.asarray(values, float)
    if len(s) < 2 or v[0] <= 0:
        return math.nan, (math.nan, math.nan)
    for k in range(len(s) - 1):
        if v[k] > 0 >= v[k + 1]:
            t = v[k] / (v[k] - v[k + 1])
            return float(s[k] + t * (s[k + 1] - s[k])), (float(s[k]), float(s[k + 1]))
    return math.nan, (math.nan, math.nan)


def _grid(speeds: np.ndarray, growth: np.ndarray, b_index: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cases on a (speed, impact parameter) grid: distinct speeds, distinct impact-parameter
    keys and the growth array (S, B) with nan where a case is missing."""
    us, bs = np.unique(speeds), np.unique(b_index)
    grid = np.full((len(us), len(bs)), np.nan)
    grid[np.searchsorted(us, speeds), np.searchsorted(bs, b_index)] = growth
    return us, bs, grid


def mean_growth(speeds: np.ndarray, growth: np.ndarray, b_index: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The mean net growth over impact parameters at each speed.

    Parameters
    ----------
    speeds : ndarray, shape (C,)
        Collision speed of each case, m/s.
    growth : ndarray, shape (C,)
        Net growth L1/N_big - 1 of each case (dimensionless).
    b_index : ndarray, shape (C,), optional
        The impact parameter of each case (any sortable key); default: all cases at a speed are
        independent samples.

    Returns
    -------
    speeds, mean, sem : ndarray
        Distinct speeds (m/s), the mean growth and its standard error at each.
    count : int
        The smallest number of cases at one speed.
    """
    speeds, growth = np.asarray(speeds, float), np.asarray(growth, float)
    if b_index is None:
        b_index = _rank_within(speeds)
    us, _, grid = _grid(speeds, growth, np.asarray(b_index))
    n = (~np.isnan(grid)).sum(axis=1)
    mean = np.nanmean(grid, axis=1)
    sd = np.array([np.nanstd(row, ddof=1) if k > 1 else 0.0 for row, k in zip(grid, n)])
    return us, mean, sd / np.sqrt(np.maximum(n, 1)), int(n.min())


def _rank_within(speeds: np.ndarray) -> np.ndarray:
    """0, 1, 2, ... for the cases of each speed in their order (a key when none is given)."""
    out = np.zeros(len(speeds), int)
    for u in np.unique(speeds):
        sel = np.flatnonzero(speeds == u)
        out[sel] = np.arange(len(sel))
    return out


def growth_threshold(speeds: np.ndarray, growth: np.ndarray, b_index: np.ndarray | None = None,
                     *, samples: int = BOOTSTRAP_SAMPLES, seed: int = 12345) -> GrowthThreshold:
    """u_crit from a sweep: the zero crossing of the mean growth, with a paired bootstrap.

    Parameters
    ----------
    speeds, growth, b_index : ndarray, shape (C,)
        As :func:`mean_growth`. A missing (speed, impact parameter) case is left out of that
        speed's mean.
    samples : int
        Bootstrap resamples of the impact parameters.
    seed : int
        Seed of the resampling (reproducible numbers).

    Returns
    -------
    GrowthThreshold
    """
    speeds, growth = np.asarray(speeds, float), np.asarray(growth, float)
    if len(speeds) != len(growth) or len(speeds) == 0:
        raise ValueError(f"{len(speeds)} speeds and {len(growth)} growth values: need the same "
                         f"number, at least one")
    if b_index is None:
        b_index = _rank_within(speeds)
    us, mean, sem, count = mean_growth(speeds, growth, b_index)
    u_crit, bracket = crossing_speed(us, mean)
    _, bs, grid = _grid(speeds, growth, np.asarray(b_index))
    rng = np.random.default_rng(seed)
    boot = np.full(samples, np.nan)
    if len(bs) > 1:
        for k in range(samples):
            pick = grid[:, rng.integers(0, len(bs), len(bs))]
            with np.errstate(invalid="ignore"):
                m = np.nanmean(pick, axis=1) if not np.isnan(pick).all(axis=1).any() else None
            if m is not None:
                boot[k] = crossing_speed(us, m)[0]
    crossed = boot[~np.isnan(boot)]
    if len(bs) == 1:
        err, low, high = (0.0, u_crit, u_crit)
    elif len(crossed) > 1:
        err = float(crossed.std(ddof=1))
        low, high = (float(q) for q in np.percentile(crossed, [16, 84]))
    else:
        err, low, high = (math.nan, math.nan, math.nan)
    miss = 1.0 - len(crossed) / samples if len(bs) > 1 else float(math.isnan(u_crit))
    return GrowthThreshold(u_crit, err, low, high, bracket, miss, us, mean, sem, count)
