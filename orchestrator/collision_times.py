"""Time scales of the two-body scenes, shared by the LIGGGHTS deck, the kernel set-up and the
analysis so that both engines run (and judge) a collision over the same time.

* :func:`approach_time`: how long a grain moving straight at a resting one takes to touch it;
* :func:`drop_wall_contact_time`: the Hertz contact time of a drop scene's grain on its wall
  (docs/physics.md eq. 1 with R = r and M = m: a flat, rigid, immovable wall).
"""
from __future__ import annotations

import math

from .physics.contact_time import wall_hertz_contact_time
from .plan import Plan


def approach_time(separation: float, contact_distance: float, impact_parameter: float,
                  speed: float) -> float:
    """Time until two spheres touch, s.

    Parameters
    ----------
    separation : float
        Initial distance of the centres along the line of motion (x), m.
    contact_distance : float
        Centre distance at touching, r1 + r2, m.
    impact_parameter : float
        Offset b of the moving sphere across the line of motion, m (b < r1 + r2).
    speed : float
        Approach speed, m/s.

    Returns
    -------
    float
        ``(separation - sqrt((r1 + r2)^2 - b^2)) / speed``: the centres touch when their
        x distance is sqrt((r1 + r2)^2 - b^2).
    """
    return (separation - math.sqrt(max(contact_distance**2 - impact_parameter**2, 0.0))) / speed


def drop_wall_contact_time(plan: Plan) -> float:
    """Hertz contact time of a drop scene's grain on its flat, rigid wall at the drop speed, s
    (with the moduli the plan simulates, i.e. softened)."""
    d = plan.scene.drop  # type: ignore[union-attr]
    g, w = plan.type_of(d.material), plan.type_of(d.wall)
    return wall_hertz_contact_time(d.radius, g.material.density, g.youngs_modulus,
                                   g.material.poisson_ratio, w.youngs_modulus,
                                   w.material.poisson_ratio, d.speed)
