"""Crater scaling and ejecta laws (Housen & Holsapple 2011), as compiled in docs/physics.md section 2.

Symbols: projectile radius ``a`` (m), speed ``U`` (m/s), density ``delta`` (kg/m^3); target bulk
density ``rho`` (kg/m^3); gravity ``g`` (m/s^2); crater radius ``R`` (m); launch distance ``x`` from
the impact point (m).  Constants default to the sand values of docs/physics.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ScalingConstants:
    """Housen & Holsapple (2011) constants (dimensionless); defaults: sand (docs/physics.md §2)."""

    mu: float = 0.41
    nu: float = 0.4
    k: float = 0.3
    C1: float = 0.55
    H1: float = 0.59
    n1: float = 1.2
    n2: float = 1.3
    p: float = 0.3


SAND = ScalingConstants()


def crater_radius_gravity(a: float, U: float, delta: float, rho: float, g: float,
                          c: ScalingConstants = SAND) -> float:
    """Gravity-regime crater radius R, m (docs/physics.md §2):

    R (rho/m)^(1/3) = H1 (rho/delta)^((2+mu-6nu)/(3(2+mu))) (g a / U^2)^(-mu/(2+mu)).
    """
    m = 4.0 / 3.0 * math.pi * a**3 * delta
    density_term = (rho / delta) ** ((2.0 + c.mu - 6.0 * c.nu) / (3.0 * (2.0 + c.mu)))
    gravity_term = (g * a / U**2) ** (-c.mu / (2.0 + c.mu))
    return c.H1 * density_term * gravity_term * (m / rho) ** (1.0 / 3.0)


def launch_speed(x: np.ndarray, a: float, U: float, delta: float, rho: float, R: float,
                 c: ScalingConstants = SAND) -> np.ndarray:
    """Ejecta launch speed v(x), m/s, valid for n1 a <= x <= n2 R (NaN outside):

    v(x)/U = C1 [(x/a)(rho/delta)^nu]^(-1/mu) (1 - x/(n2 R))^p.
    """
    x = np.asarray(x, dtype=float)
    v = U * c.C1 * ((x / a) * (rho / delta) ** c.nu) ** (-1.0 / c.mu) \
        * np.clip(1.0 - x / (c.n2 * R), 0.0, None) ** c.p
    return np.where((x >= c.n1 * a) & (x <= c.n2 * R), v, np.nan)


def ejected_mass_inside(x: np.ndarray, a: float, delta: float, rho: float,
                        c: ScalingConstants = SAND) -> np.ndarray:
    """Mass launched inside distance x, kg: M(<x) = m (3k/(4 pi)) (rho/delta) [(x/a)^3 - n1^3]."""
    x = np.asarray(x, dtype=float)
    m = 4.0 / 3.0 * math.pi * a**3 * delta
    return np.clip(m * 3.0 * c.k / (4.0 * math.pi) * (rho / delta) * ((x / a) ** 3 - c.n1**3),
                   0.0, None)


@dataclass(frozen=True)
class EjectaCurve:
    """Cumulative ejecta volume faster than v, normalised as in the review's Fig. 2.

    Attributes
    ----------
    v_norm : ndarray
        v / sqrt(g R), decreasing.
    volume_norm : ndarray
        V(>v) / R^3 with V the bulk volume (ejected mass / rho).
    R : float
        Crater radius used for the normalisation, m.
    """

    v_norm: np.ndarray
    volume_norm: np.ndarray
    R: float


def hh2011_ejecta_curve(a: float, U: float, delta: float, rho: float, g: float,
                        c: ScalingConstants = SAND, samples: int = 400) -> EjectaCurve:
    """The Housen & Holsapple (2011) ejecta curve V(>v)/R^3 against v/sqrt(gR).

    Launch speed falls with distance, so the ejecta faster than v(x) are those launched inside
    x: V(>v(x)) = M(<x)/rho.  R is the gravity-regime crater radius.
    """
    R = crater_radius_gravity(a, U, delta, rho, g, c)
    x = np.geomspace(c.n1 * a * (1 + 1e-9), c.n2 * R * (1 - 1e-9), samples)
    v = launch_speed(x, a, U, delta, rho, R, c)
    vol = ejected_mass_inside(x, a, delta, rho, c) / rho
    return EjectaCurve(v_norm=v / math.sqrt(g * R), volume_norm=vol / R**3, R=R)


def power_law_slope(v_norm: np.ndarray, volume_norm: np.ndarray, lo: float, hi: float) -> float:
    """Least-squares slope of log V against log v for lo <= v_norm <= hi."""
    v = np.asarray(v_norm, dtype=float)
    V = np.asarray(volume_norm, dtype=float)
    sel = (v >= lo) & (v <= hi) & (V > 0) & np.isfinite(v)
    if sel.sum() < 3:
        raise ValueError(f"fewer than 3 points with {lo} <= v/sqrt(gR) <= {hi}")
    return float(np.polyfit(np.log(v[sel]), np.log(V[sel]), 1)[0])


def sample_launch_speeds(n: int, a: float, U: float, delta: float, rho: float, g: float,
                         rng: np.random.Generator, c: ScalingConstants = SAND) -> tuple[np.ndarray, np.ndarray]:
    """Draw ``n`` ejecta (launch distance x in m, launch speed in m/s) with the HH2011 mass
    distribution: x is sampled so that M(<x) is uniform, then v = v(x)."""
    R = crater_radius_gravity(a, U, delta, rho, g, c)
    m_total = float(ejected_mass_inside(np.array(c.n2 * R), a, delta, rho, c))
    u = rng.uniform(0.0, 1.0, n)
    m = 4.0 / 3.0 * math.pi * a**3 * delta
    scale = m * 3.0 * c.k / (4.0 * math.pi) * (rho / delta)
    x = a * (u * m_total / scale + c.n1**3) ** (1.0 / 3.0)
    return x, launch_speed(x, a, U, delta, rho, R, c)
