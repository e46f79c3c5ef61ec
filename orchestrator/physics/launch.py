"""Grains laid on the horn floor and their launch velocities (Housen & Holsapple 2011 ejecta law).

Each grain leaves at the speed v(x) of its distance x from the impact point (the horn's axis),
radially outward at the launch angle (docs/physics.md §2); x < n1 a is the projectile's footprint and
holds no grains.  The gravity-regime crater radius uses the scene's (micro)gravity.
"""
from __future__ import annotations

import math

import numpy as np

from .ejecta import SAND, crater_radius_gravity, launch_speed


#: Most lattice sites :func:`floor_layer` builds (memory and time stay small).
MAX_SITES = 1e7


def floor_layer(cylinder_radius: float, grain_radius: float, count: int, inner_radius: float,
                seed: int) -> np.ndarray:
    """``count`` non-overlapping grain centres (m) in one layer on the floor (z = r), inside
    the ring inner_radius < rho < cylinder_radius - r: a hexagonal lattice (spacing 2.1 r), jittered by 1 % of
    a radius, of which ``count`` sites are drawn at random."""
    r = grain_radius
    spacing = 2.0 * r * 1.05
    rmax = cylinder_radius - 1.1 * r
    sites_estimate = math.pi * max(rmax, 0.0) ** 2 / (spacing**2 * math.sqrt(3) / 2)
    if sites_estimate > MAX_SITES:
        raise ValueError(f"the floor lattice would have {sites_estimate:.3g} sites (grains far "
                         f"smaller than the horn; at most {MAX_SITES:.0e})")
    rows = np.arange(-rmax, rmax + spacing, spacing * math.sqrt(3) / 2)
    sites = []
    for k, y in enumerate(rows):
        xs = np.arange(-rmax, rmax + spacing, spacing) + (spacing / 2 if k % 2 else 0.0)
        sites.extend((x, y) for x in xs)
    sites = np.array(sites).reshape(-1, 2)  # no rows when the grain is wider than the horn
    rho = np.hypot(sites[:, 0], sites[:, 1])
    sites = sites[(rho <= rmax) & (rho >= inner_radius + r)]
    if len(sites) < count:
        raise ValueError(f"only {len(sites)} grains fit on the floor, {count} requested")
    rng = np.random.default_rng(seed)
    pick = sites[rng.choice(len(sites), size=count, replace=False)]
    pick = pick + rng.uniform(-0.01 * r, 0.01 * r, size=pick.shape)
    return np.column_stack([pick, np.full(count, r * 1.001)])


def launch_velocities(positions: np.ndarray, launch, gravity: float) -> np.ndarray:
    """Launch velocity (m/s) of each grain from the ejecta law, radially outward at the angle."""
    a, U, delta, rho = (launch.projectile_radius, launch.projectile_speed,
                        launch.projectile_density, launch.target_bulk_density)
    R = crater_radius_gravity(a, U, delta, rho, gravity)
    x = np.hypot(positions[:, 0], positions[:, 1])
    v = launch_speed(x, a, U, delta, rho, R)
    th = math.radians(launch.angle)
    radial = positions[:, :2] / x[:, None]
    return np.column_stack([(v * math.cos(th))[:, None] * radial, v * math.sin(th)])


def max_launch_speed(scene) -> float:
    """The fastest launch speed of a horn scene (innermost grains), m/s.  The largest relative
    speed of two grains is up to twice this (one rebounding from the wall into another)."""
    L = scene.launch
    x = inner_radius(scene) + scene.grains.radius
    R = crater_radius_gravity(L.projectile_radius, L.projectile_speed, L.projectile_density,
                              L.target_bulk_density, scene.gravity.magnitude)
    v = launch_speed(np.array([x]), L.projectile_radius, L.projectile_speed, L.projectile_density,
                     L.target_bulk_density, R)
    return float(v[0])


def inner_radius(scene) -> float:
    """Radius of the empty zone around the axis (m): ``launch.min_distance``, else 1.2 n1 a
    (just outside the projectile's footprint, where the ejecta law starts)."""
    if scene.launch.min_distance is not None:
        return scene.launch.min_distance
    return 1.2 * SAND.n1 * scene.launch.projectile_radius
