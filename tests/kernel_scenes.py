"""Scenes for the kernel property tests, built in one place.

Every property test (and the thread-count subprocess) constructs its ``jkr_kernel.Simulation``
through :func:`make_simulation`, so a change of the constructor's arguments is adapted here
once. Geometry comes from the kernel's own set-up helpers (``aggregates.bpca``,
``aggregates.collision_setup``) or from :func:`jittered_lattice`.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from jkr_kernel import Effects, Material, PlaneWall, Simulation
from jkr_kernel import aggregates as A


def make_simulation(positions: Any, velocities: Any = None, omegas: Any = None, *,
                    material: Material, effects: Effects, dt: float, ids: Any = None,
                    gravity: Any = None, walls: list[PlaneWall] | None = None,
                    wall_material: Material | None = None,
                    wall_restitution: float | None = None, wall_friction: float | None = None,
                    **options: Any) -> Simulation:
    """A kernel simulation of the given grains.

    Parameters
    ----------
    positions, velocities, omegas : array_like, shape (N, 3)
        Grain centres [m], velocities [m/s] and angular velocities [rad/s].
    material : Material
        Grain material.
    effects : Effects
        Contact effects (selects the compiled kernel variant).
    dt : float
        Time step [s].
    ids : array_like of int, optional
        Grain ids (default 0..N-1).
    gravity : array_like, shape (3,), optional
        Gravitational acceleration [m/s^2].
    walls : list of PlaneWall, optional
        Plane walls (Hertz mode).
    wall_material, wall_restitution, wall_friction
        Wall properties (see ``jkr_kernel.Simulation``).
    **options
        Further keyword arguments of the constructor (e.g. ``energy_check_every``).

    Returns
    -------
    Simulation
    """
    kw: dict[str, Any] = dict(options)
    if walls:
        kw.update(walls=walls, wall_material=wall_material, wall_restitution=wall_restitution,
                  wall_friction=wall_friction)
    return Simulation(positions, velocities, omegas, material, effects, dt=dt, ids=ids,
                      gravity=gravity, **kw)


def reverse_motion(sim: Simulation) -> None:
    """Flip every velocity and angular velocity of ``sim`` in place (time reversal)."""
    sim._v *= -1.0
    sim._w *= -1.0


def aggregate_collision(material: Material, n_each: int, v_rel: float, seed: int,
                        impact_parameter: float = 0.0, spin: float = 0.0,
                        gap: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two BPCA aggregates of ``n_each`` grains approaching along x at ``v_rel`` [m/s].

    ``impact_parameter`` is in grain radii; ``spin`` [rad/s] is the scale of random grain
    spins (seeded), which exercise rolling and twisting from the first contact on.

    Returns
    -------
    positions [m], velocities [m/s], omegas [rad/s], each (2 n_each, 3).
    """
    r = material.radius
    a = A.bpca(n_each, r, seed=seed)
    b = A.bpca(n_each, r, seed=seed + 1)
    c = A.collision_setup(a, b, r, v_rel, impact_parameter=impact_parameter * r, seed=seed + 2,
                          gap=0.05 * r if gap is None else gap)
    w = np.asarray(c.omegas, float).copy()
    if spin:
        w += spin * np.random.default_rng(seed + 3).normal(size=w.shape)
    return np.asarray(c.positions, float), np.asarray(c.velocities, float), w


def jittered_lattice(shape: tuple[int, int, int], radius: float, spacing: float, jitter: float,
                     seed: int) -> np.ndarray:
    """Grain centres on a cubic lattice of ``shape`` with spacing ``spacing`` [m], each moved
    by a uniform random offset of at most ``jitter`` [m] per axis (seeded); the corner grain
    sits at (radius, radius, radius)."""
    idx = np.stack(np.meshgrid(*(np.arange(s) for s in shape), indexing="ij"), -1).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    return radius + spacing * idx + rng.uniform(-jitter, jitter, size=idx.shape)


def linear_momentum(masses: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    """Total linear momentum sum m v [kg m/s]."""
    return (masses[:, None] * velocities).sum(axis=0)


def angular_momentum(masses: np.ndarray, inertia: np.ndarray, positions: np.ndarray,
                     velocities: np.ndarray, omegas: np.ndarray) -> np.ndarray:
    """Total angular momentum about the origin, sum m x cross v + I omega [kg m^2/s]."""
    orbital = (masses[:, None] * np.cross(positions, velocities)).sum(axis=0)
    return orbital + (inertia[:, None] * omegas).sum(axis=0)
