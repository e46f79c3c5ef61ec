"""Structure of one dust aggregate: radius of gyration, filling factor, coordination number and
fractal dimension (docs/physics.md, section 3, "Filling factor" and "The review's dust results").

Definitions (state them next to every number):

* radius of gyration R_g = sqrt(<|x_k - x_cm|^2>) over the N grain centres, m;
* filling factor phi = N (r / R_c)^3 with R_c = sqrt(5/3) R_g (the radius of the homogeneous
  sphere with the same R_g; Wada et al. 2008, ApJ 677, 1296; Suyama et al. 2008, ApJ 684,
  1310); ``filling_factor_rg`` is N (r / R_g)^3 = (5/3)^(3/2) phi = 2.15 phi;
* coordination number Z = 2 P / N, P the contacts (bonds) among the N grains;
* fractal dimension, two methods:

  - **correlation (mass-radius within the aggregate)**: C(s), the mean number of other grains
    within a distance s of a grain, the mean taken over the grains within R_g of the centre of
    mass (so that the balls of the fit are rarely cut by the aggregate's surface), is fitted
    as C ~ s^D by least squares in log-log over ``points`` distances spaced geometrically from
    3 r (one and a half diameters: past the touching neighbours at 2 r) to R_g.  Known answers
    (``tests/post/test_aggregate_structure.py``): a straight chain 1.08, BCCA aggregates
    1.84-2.02 (single 256- and 1024-grain aggregates), BPCA of 2000 grains 2.75, a compact FCC
    ball of 2000 grains 2.93 (5979 grains: 2.77; the residual surface bias of a ball only ~15
    grains across);
  - **R_g-N relation** over one merger: D = ln(N_merged / N_parent) / ln(R_g,merged /
    R_g,parent), the exponent of N ~ R_g^D between the parents and the merged aggregate
    (the relation of Suyama et al. 2008 along a sequence of mergers; N_parent and R_g,parent
    the means of the two parents).  It is undefined (None) when the merged aggregate is no
    larger than its parents (R_g,merged <= R_g,parent): full compression or a loss.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["radius_of_gyration", "filling_factor", "coordination_number",
           "correlation_dimension", "rg_n_dimension", "structure_summary"]

#: R_c / R_g of a homogeneous sphere.
RC_OVER_RG = math.sqrt(5.0 / 3.0)


def radius_of_gyration(x: np.ndarray) -> float:
    """R_g = sqrt(<|x_k - x_cm|^2>) of the grain centres ``x`` (N, 3), m; 0 for one grain."""
    x = np.asarray(x, dtype=float)
    if len(x) < 2:
        return 0.0
    return float(np.sqrt(((x - x.mean(axis=0)) ** 2).sum(axis=1).mean()))


def filling_factor(n: int, radius: float, rg: float, definition: str = "Rc") -> float | None:
    """Filling factor of ``n`` grains of radius ``radius`` (m) with radius of gyration ``rg``
    (m): ``"Rc"`` N (r / R_c)^3, R_c = sqrt(5/3) R_g (the default); ``"Rg"`` N (r / R_g)^3.
    None when R_g is 0 (a single grain)."""
    if definition not in ("Rc", "Rg"):
        raise ValueError(f"definition = {definition!r}: 'Rc' or 'Rg'")
    if rg <= 0:
        return None
    rc = RC_OVER_RG * rg if definition == "Rc" else rg
    return float(n * (radius / rc) ** 3)


def coordination_number(n: int, n_contacts: int) -> float:
    """Mean contacts per grain Z = 2 P / N (dimensionless)."""
    if n < 1:
        raise ValueError(f"n = {n}: at least one grain")
    return 2.0 * n_contacts / n


def correlation_dimension(x: np.ndarray, radius: float, s_max: float | None = None,
                          points: int = 12) -> float | None:
    """Fractal dimension from the correlation integral (module docstring): slope of
    log C(s) against log s for s from 3 r to ``s_max`` (default R_g), m, about the grains
    within R_g of the centre of mass.

    Parameters
    ----------
    x : (N, 3) array
        Grain centres, m.
    radius : float
        Grain radius r, m.
    s_max : float, optional
        Largest distance of the fit, m (default: the radius of gyration).
    points : int
        Distances in the fit (geometric spacing).

    Returns
    -------
    float or None
        D (dimensionless); None when the fit range is empty (s_max <= 4.5 r, e.g. a few grains).
    """
    from scipy.spatial import cKDTree

    x = np.asarray(x, dtype=float)
    s_lo = 3.0 * radius
    rg = radius_of_gyration(x)
    s_hi = rg if s_max is None else float(s_max)
    if len(x) < 3 or not s_hi > 1.5 * s_lo:
        return None
    s = np.geomspace(s_lo, s_hi, int(points))
    centres = x[np.linalg.norm(x - x.mean(axis=0), axis=1) <= rg]
    # pairs (centre, grain) at most s apart, counted by the two trees at once: the sum over
    # the centres of query_ball_point's lengths, the same integers, without a query per
    # centre and radius (2.6x faster at 8000 grains; still ~N^1.6: 94 s at 128,000 grains
    # on a loaded core); minus the centre itself, over the centres
    pairs = cKDTree(centres).count_neighbors(cKDTree(x), s)
    c = (np.asarray(pairs, dtype=np.int64) - len(centres)) / len(centres)
    if (c <= 0).any():
        return None
    return float(np.polyfit(np.log(s), np.log(c), 1)[0])


def rg_n_dimension(n_parent: float, rg_parent: float, n_merged: float,
                   rg_merged: float) -> float | None:
    """D of N ~ R_g^D between parents (mean grains ``n_parent``, mean R_g ``rg_parent``, m)
    and the merged aggregate (``n_merged``, ``rg_merged``, m); None unless both grew."""
    if not (n_merged > n_parent > 0 and rg_merged > rg_parent > 0):
        return None
    return float(math.log(n_merged / n_parent) / math.log(rg_merged / rg_parent))


def structure_summary(x: np.ndarray, radius: float, n_contacts: int) -> dict[str, float | None]:
    """R_g (m), both filling factors, coordination number and the correlation dimension of
    the grains ``x`` (m) with ``n_contacts`` contacts among them."""
    n = len(x)
    rg = radius_of_gyration(x)
    return {"radius_of_gyration_m": rg,
            "filling_factor": filling_factor(n, radius, rg, "Rc"),
            "filling_factor_rg": filling_factor(n, radius, rg, "Rg"),
            "coordination_number": coordination_number(n, n_contacts),
            "fractal_dimension": correlation_dimension(x, radius)}
