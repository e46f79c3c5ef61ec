"""Time-step rules.

JKR mode. The natural time unit is the JKR time t_c = sqrt(m delta_c / F_c) (docs/physics.md,
m the grain mass). In these units the stiffest oscillations of a contact are material-independent
to within ~10 %: the normal equilibrium oscillation of a pair has omega t_c = sqrt(2.4 delta_c /
delta_0) = 1.41, the coupled sliding/rotation mode omega t_c ~ 3.2 (ice and silicate). The kernel
refuses

    dt > max_dt = min(DT_MAX_FRACTION * t_c, 0.05 * 2 pi sqrt(m / k_s))

(the second term is Seizinger's guard, docs/physics.md) unless ``allow_large_dt=True``;
DT_MAX_FRACTION = 0.1 keeps omega dt <= 0.32 for every mode (velocity Verlet is stable up to 2).
The recommended step is RECOMMENDED_FRACTION * t_c = 0.02 t_c, for which the energy total of a
collision stays closed to ~1e-4 (see README for the measured numbers); DustCollider uses
0.005 sqrt(m* delta_c / F_c) = 0.0035 t_c.

Hertz mode. The contact duration of eq. 1, tau = 2.87 (m*^2 / (R E*^2 v))^(1/5), at the largest
relative speed v_ref; the review's rule dt <= tau / 20 is the bound, tau / 50 the recommendation.
"""
from __future__ import annotations

import math

from .effects import Effects
from .material import Material

DT_MAX_FRACTION = 0.1
RECOMMENDED_FRACTION = 0.02
HERTZ_MAX_FRACTION = 1.0 / 20.0
HERTZ_RECOMMENDED_FRACTION = 1.0 / 50.0


def jkr_time(material: Material) -> float:
    """JKR time t_c = sqrt(m delta_c / F_c) [s]."""
    return material.jkr_time


def sliding_period(material: Material) -> float:
    """Period of the sliding spring 2 pi sqrt(m / k_s) [s] (Seizinger's time-step guard)."""
    return 2.0 * math.pi * math.sqrt(material.mass / material.k_slide)


def hertz_contact_time(material: Material, v: float) -> float:
    """Hertz contact duration of two equal spheres at relative speed v (eq. 1) [s]."""
    if not (v > 0 and math.isfinite(v)):
        raise ValueError(f"v = {v!r}: the Hertz contact time needs a relative speed > 0 m/s")
    m_red = material.reduced_mass
    return 2.87 * (m_red**2 / (material.reduced_radius * material.e_star**2 * v)) ** 0.2


def _is_hertz(material: Material, effects: Effects | None) -> bool:
    return effects.resolve_hertz(material) if effects is not None else material.is_hertz


def max_dt(material: Material, effects: Effects | None = None, v_ref: float | None = None) -> float:
    """Largest accepted time step [s] (see module docstring)."""
    if _is_hertz(material, effects):
        return HERTZ_MAX_FRACTION * hertz_contact_time(material, v_ref if v_ref else 1.0)
    return min(DT_MAX_FRACTION * material.jkr_time, 0.05 * sliding_period(material))


def recommended_dt(material: Material, effects: Effects | None = None,
                   v_ref: float | None = None) -> float:
    """Recommended time step [s]: 0.02 t_c (JKR) or tau/50 (Hertz)."""
    if _is_hertz(material, effects):
        return HERTZ_RECOMMENDED_FRACTION * hertz_contact_time(material, v_ref if v_ref else 1.0)
    return min(RECOMMENDED_FRACTION * material.jkr_time, max_dt(material, effects))
