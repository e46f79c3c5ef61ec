"""Ejecta of dust-aggregate collisions against the projectile's momentum (docs/physics.md, eq. 13).

The ejecta of a collision are all fragments other than the largest remnant: with N_a + N_b
grains in all and L1 in the largest remnant, M_ej = (N_a + N_b - L1) m (kg; m the grain
mass). The projectile is the smaller aggregate, M_proj = min(N_a, N_b) m. Eq. 13 reads
M_ej = M_proj u / u_crit: the ejecta mass is set by the projectile's momentum, not its energy.

Two power-law fits in log space (least squares, natural logarithms):

* one exponent: M_ej / m = C (M_proj u / (m u_crit))^alpha; eq. 13 is alpha = 1, C = 1;
* two exponents: M_ej / m = C (M_proj / m)^beta (u / u_crit)^alpha_u, which tells momentum
  (alpha_u = beta = 1) from energy (alpha_u = 2 beta) scaling.

Each exponent comes with the standard error of the least-squares fit (residual scatter) and a
bootstrap over cases (resampled with replacement; its standard deviation). Cases with no ejecta
(M_ej = 0) have no logarithm: they are left out and counted.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["EjectaFit", "ejecta_grains", "fit_ejecta"]


def ejecta_grains(n_total: np.ndarray, largest_fraction: np.ndarray) -> np.ndarray:
    """Grains outside the largest remnant: N_total (1 - L1/N_total), rounded to whole grains.

    Parameters
    ----------
    n_total : ndarray
        Grains of both aggregates.
    largest_fraction : ndarray
        Largest remnant over all grains (``largest_remnant_mass_fraction``, dimensionless).
    """
    n = np.asarray(n_total, float)
    return np.rint(n * (1.0 - np.asarray(largest_fraction, float)))


@dataclass(frozen=True)
class EjectaFit:
    """Power-law fits of the ejecta mass (module docstring).

    Attributes
    ----------
    alpha, alpha_err, alpha_boot_err : float
        Exponent of M_proj u / u_crit, its least-squares standard error and its bootstrap
        standard deviation (dimensionless).
    coefficient : float
        C of the one-exponent fit (eq. 13: 1).
    alpha_u, alpha_u_err, beta, beta_err : float
        Exponents of u / u_crit and of M_proj / m in the two-exponent fit, least-squares standard
        errors (nan with fewer than four cases or a single projectile size).
    alpha_u_boot_err, beta_boot_err : float
        Their bootstrap standard deviations.
    cases, left_out : int
        Cases fitted; cases left out for having no ejecta.
    """

    alpha: float
    alpha_err: float
    alpha_boot_err: float
    coefficient: float
    alpha_u: float
    alpha_u_err: float
    beta: float
    beta_err: float
    alpha_u_boot_err: float
    beta_boot_err: float
    cases: int
    left_out: int


def _lstsq(design: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients and their standard errors (nan where the fit has no degrees of freedom or
    the design is singular)."""
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    dof = len(y) - design.shape[1]
    cov_inv = design.T @ design
    if dof <= 0 or np.linalg.matrix_rank(cov_inv) < design.shape[1]:
        return coef, np.full(design.shape[1], np.nan)
    s2 = float(((y - design @ coef) ** 2).sum()) / dof
    return coef, np.sqrt(np.diag(s2 * np.linalg.inv(cov_inv)))


def _fits(lx: np.ndarray, lm: np.ndarray, lu: np.ndarray, ly: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    one = np.column_stack([np.ones_like(lx), lx])
    two = np.column_stack([np.ones_like(lx), lu, lm])
    c1, e1 = _lstsq(one, ly)
    if len(np.unique(lm)) < 2 or len(np.unique(lu)) < 2:
        return c1, e1, np.full(3, np.nan), np.full(3, np.nan)
    c2, e2 = _lstsq(two, ly)
    return c1, e1, c2, e2


def fit_ejecta(m_proj_grains: np.ndarray, speed_over_u_crit: np.ndarray,
               ejecta: np.ndarray, *, samples: int = 1000, seed: int = 2013) -> EjectaFit:
    """Fit the ejecta mass against the projectile's momentum (module docstring).

    Parameters
    ----------
    m_proj_grains : ndarray, shape (C,)
        Grains of the smaller aggregate (M_proj / m).
    speed_over_u_crit : ndarray, shape (C,)
        Collision speed over u_crit (dimensionless).
    ejecta : ndarray, shape (C,)
        Ejecta in grains (M_ej / m; :func:`ejecta_grains`).
    samples : int
        Bootstrap resamples of the cases.
    seed : int
        Seed of the resampling.
    """
    mp, su, ej = (np.asarray(a, float) for a in (m_proj_grains, speed_over_u_crit, ejecta))
    if not len(mp) == len(su) == len(ej):
        raise ValueError(f"{len(mp)} projectile sizes, {len(su)} speeds, {len(ej)} ejecta: need "
                         f"one of each per case")
    keep = ej > 0
    if keep.sum() < 3:
        raise ValueError(f"{int(keep.sum())} cases with ejecta: need at least 3 to fit")
    lm, lu, ly = np.log(mp[keep]), np.log(su[keep]), np.log(ej[keep])
    c1, e1, c2, e2 = _fits(lm + lu, lm, lu, ly)
    rng = np.random.default_rng(seed)
    boot = []
    for _ in range(samples):
        k = rng.integers(0, len(ly), len(ly))
        b1, _, b2, _ = _fits(lm[k] + lu[k], lm[k], lu[k], ly[k])
        boot.append((b1[1], b2[1], b2[2]))
    sd = np.nanstd(np.array(boot), axis=0, ddof=1)
    return EjectaFit(float(c1[1]), float(e1[1]), float(sd[0]), float(np.exp(c1[0])),
                     float(c2[1]), float(e2[1]), float(c2[2]), float(e2[2]),
                     float(sd[1]), float(sd[2]), int(keep.sum()), int((~keep).sum()))
