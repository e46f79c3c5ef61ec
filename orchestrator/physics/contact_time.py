"""Contact time scales of elastic spheres (docs/physics.md section 1).

All quantities SI: radii m, densities kg m^-3, moduli Pa, speeds m s^-1, times s.
"""
from __future__ import annotations

import math


def reduced(a: float, b: float) -> float:
    """Reduced value a b / (a + b) (reduced radius R or reduced mass M); ``inf`` acts as a wall."""
    if math.isinf(a):
        return b
    if math.isinf(b):
        return a
    return a * b / (a + b)


def effective_modulus(e1: float, nu1: float, e2: float, nu2: float) -> float:
    """Effective modulus E*, Pa: 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2 (docs/physics.md, eq. 4)."""
    return 1.0 / ((1.0 - nu1**2) / e1 + (1.0 - nu2**2) / e2)


def sphere_mass(radius: float, density: float) -> float:
    """Mass of a sphere, kg."""
    return 4.0 / 3.0 * math.pi * radius**3 * density


def hertz_contact_time(r1: float, rho1: float, e1: float, nu1: float,
                       r2: float, rho2: float, e2: float, nu2: float, speed: float) -> float:
    """Duration of an elastic Hertz collision of two spheres, s.

    tau = 2.87 (M^2 / (R E*^2 v))^(1/5)  (docs/physics.md eq. 1; for equal spheres this is
    5.84 [rho (1 - nu^2)/E]^(2/5) r v^(-1/5)).

    Parameters
    ----------
    r1, r2 : float
        Radii, m.
    rho1, rho2 : float
        Densities, kg m^-3.
    e1, e2 : float
        Young's moduli, Pa.
    nu1, nu2 : float
        Poisson's ratios.
    speed : float
        Relative normal impact speed v, m s^-1.
    """
    if speed <= 0:
        raise ValueError(f"speed = {speed!r}: the contact time needs a positive impact speed")
    m = reduced(sphere_mass(r1, rho1), sphere_mass(r2, rho2))
    r = reduced(r1, r2)
    es = effective_modulus(e1, nu1, e2, nu2)
    return 2.87 * (m**2 / (r * es**2 * speed)) ** 0.2


def wall_hertz_contact_time(r: float, rho: float, e: float, nu: float,
                            e_wall: float, nu_wall: float, speed: float) -> float:
    """Hertz contact time of a sphere on a flat rigid-body wall, s: :func:`hertz_contact_time`
    with the wall as a body of infinite radius and mass (R = r, M = m).  The time-step rule
    uses it for wall bodies; the JKR kernel's walls compute the same time from kernel
    materials (:meth:`jkr_kernel.Walls.contact_time`, which the ``drop`` kind reports)."""
    return hertz_contact_time(r, rho, e, nu, math.inf, math.inf, e_wall, nu_wall, speed)


def rayleigh_time(radius: float, density: float, youngs_modulus: float, poisson_ratio: float) -> float:
    """Rayleigh-wave time of a grain, s: t_R = pi r sqrt(rho/G) / (0.1631 nu + 0.8766),
    G = E / (2 (1 + nu)) (docs/physics.md section 1; the criterion of LIGGGHTS' check/timestep/gran)."""
    g = youngs_modulus / (2.0 * (1.0 + poisson_ratio))
    return math.pi * radius * math.sqrt(density / g) / (0.1631 * poisson_ratio + 0.8766)


def approach_time(x2: float, contact: float, impact_parameter: float, speed: float) -> float:
    """Time for grain 2, starting at x = ``x2`` (m) and offset ``impact_parameter`` (m) along y,
    to touch grain 1 at the origin at ``speed`` (m/s) when touching is at centre distance
    ``contact`` (m), s."""
    return (x2 - math.sqrt(max(contact**2 - impact_parameter**2, 0.0))) / speed
