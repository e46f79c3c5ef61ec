"""Scenes for the kernel property tests, built in one place.

Every property test (and the thread-count subprocess) constructs its ``jkr_kernel.Simulation``
through :func:`make_simulation`, so a change of the constructor's arguments is adapted here
once. Geometry comes from the kernel's own set-up helpers (``aggregates.bpca``,
``aggregates.collision_setup``) or from :func:`jittered_lattice`.
"""
from __future__ import annotations

import functools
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
        from jkr_kernel import Walls

        kw["walls"] = Walls(walls, material=wall_material, restitution=wall_restitution,
                            friction=wall_friction)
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


# ----------------------------------------------------------------------------- every variant
#: glass-like Hertz grains and the stiffer wall of the kernel tests (tests/jkr/conftest.py)
GLASS = Material(radius=1e-3, density=2500.0, youngs_modulus=5e7, poisson=0.25,
                 surface_energy=0.0, name="soft glass")
STEEL = Material(radius=1e-3, density=7800.0, youngs_modulus=2e8, poisson=0.3,
                 surface_energy=0.0, name="stiff wall")

#: one effect set per compiled kernel variant the suite uses: (JKR?, effects, gravity?,
#: walls?, wall friction)
EFFECT_SETS: dict[str, tuple[bool, Effects, bool, bool, float | None]] = {
    "jkr_r0s0t0d0g0": (True, Effects.normal_only(), False, False, None),
    "jkr_r1s0t0d0g0": (True, Effects(rolling=True, sliding=False, twisting=False), False, False, None),
    "jkr_r0s1t0d0g0": (True, Effects(rolling=False, sliding=True, twisting=False), False, False, None),
    "jkr_r0s0t1d1g0": (True, Effects(rolling=False, sliding=False, twisting=True, normal_damping=0.3),
                       False, False, None),
    "jkr_r1s1t1d0g0": (True, Effects(), False, False, None),
    "jkr_r1s1t1d1g0": (True, Effects(normal_damping=0.3), False, False, None),
    "jkr_r1s1t1d1g1": (True, Effects(normal_damping=0.3), True, False, None),
    "jkr_r0s0t0d0g0_bl": (True, Effects(rolling=False, sliding=False, twisting=False,
                                        breaking="load"), False, False, None),
    "jkr_r1s1t1d0g0_bl": (True, Effects(breaking="load"), False, False, None),
    "hertz_r0s0t0d0g0": (False, Effects.hertz(restitution=None, sliding=False), False, False, None),
    "hertz_r0s1t0d0g0": (False, Effects.hertz(restitution=None, sliding=True), False, False, None),
    "hertz_r0s0t0d1g0": (False, Effects.hertz(restitution=0.5, sliding=False), False, False, None),
    "hertz_r0s1t0d1g0": (False, Effects.hertz(restitution=0.5, sliding=True), False, False, None),
    "hertz_r0s0t0d0g0_w1": (False, Effects.hertz(restitution=None, sliding=False), False, True, None),
    "hertz_r0s0t0d1g0_w1": (False, Effects.hertz(restitution=0.5, sliding=False), False, True, None),
    "hertz_r0s0t0d1g1_w1": (False, Effects.hertz(restitution=0.5, sliding=False), True, True, None),
    "hertz_r0s1t0d1g1_w1": (False, Effects.hertz(restitution=0.5, sliding=True), True, True, None),
    "hertz_r0s1t0d1g1_w1f1": (False, Effects.hertz(restitution=0.5, sliding=True), True, True, 0.3),
}


@functools.lru_cache(maxsize=1)
def _large_collision() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    m = Material.ice()
    return aggregate_collision(m, 1200, 15.0, seed=11, impact_parameter=2.0, spin=2.0 / m.radius)


def large_scene(key: str) -> Simulation:
    """A scene of >= 2048 grains (above the kernel's parallel threshold) for variant ``key``:
    two colliding 1200-grain ice aggregates with random spins (JKR), or 13^3 soft glass grains
    on a jittered lattice in contact, moving at random, optionally in a box (Hertz)."""
    jkr, eff, grav, walled, mu_w = EFFECT_SETS[key]
    if jkr:
        m = Material.ice()
        x, v, w = (a.copy() for a in _large_collision())
        return make_simulation(x, v, w, material=m, effects=eff, dt=0.02 * m.jkr_time,
                               gravity=[0.0, 0.0, -9.81] if grav else None,
                               energy_check_every=50)
    m = GLASS
    x = jittered_lattice((13, 13, 13), m.radius, 1.99 * m.radius, 0.004 * m.radius, seed=3)
    rng = np.random.default_rng(4)
    v, w = 0.05 * rng.normal(size=x.shape), (0.05 / m.radius) * rng.normal(size=x.shape)
    walls = None
    if walled:
        from jkr_kernel import box_walls
        walls = box_walls([0.0, 0.0, 0.0], [x.max() + m.radius] * 3, faces=("floor", "x", "y"))
    return make_simulation(x, v, w, material=m, effects=eff, dt=2e-6,
                           gravity=[0.0, 0.0, -9.81] if grav else None, walls=walls,
                           wall_material=STEEL, wall_friction=mu_w, energy_check_every=50,
                           max_initial_overlap=0.02 * m.radius)


def fingerprint(sim: Simulation) -> str:
    """SHA-256 of the full state (positions, velocities, spins, forces, torques, contacts) and
    of the energy bookkeeping."""
    import hashlib
    st = sim.state()
    h = hashlib.sha256()
    for k in ("positions", "velocities", "omegas", "forces", "torques", "contacts"):
        h.update(np.ascontiguousarray(st[k]).tobytes())
    h.update(repr(sorted(sim.energies().items())).encode())
    return h.hexdigest()


def distinct_worker_threads(n: int) -> int:
    """How many distinct numba threads a parallel loop actually uses at ``n`` threads (a
    threading layer may cap the request silently, as TBB does on a 2-core machine)."""
    import numba

    @numba.njit(parallel=True)
    def probe(k):
        ids = np.zeros(k, np.int64)
        for i in numba.prange(k):
            ids[i] = numba.np.ufunc.parallel._get_thread_id()
        return ids

    numba.set_num_threads(n)
    return int(np.unique(probe(100_000)).size)


def thread_fingerprints(keys: list[str], threads: list[int], steps: int) -> dict[str, Any]:
    """Run each variant's large scene ``steps`` steps at each thread count; return
    ``{"workers": {n: distinct threads}, "sets": {key: {"spec": compiled key,
    "threads": {n: fingerprint}}}}``."""
    import numba
    out: dict[str, Any] = {}
    for key in keys:
        row: dict[str, Any] = {"threads": {}}
        for n in threads:
            numba.set_num_threads(n)
            sim = large_scene(key)
            row["spec"] = sim.kernel.SPEC.key
            row["grains"], row["contacts"] = len(sim.ids), sim.n_contacts
            sim.run(steps)
            row["threads"][str(n)] = fingerprint(sim)
        out[key] = row
    import jkr_kernel
    return {"layer": numba.threading_layer(), "sets": out, "kernel": jkr_kernel.__file__,
            "workers": {str(n): distinct_worker_threads(n) for n in threads}}


def _warm(keys: list[str]) -> None:
    import numba
    numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
    for key in keys:
        large_scene(key).run(1)


def warm_cache(jobs: int | None = None) -> None:
    """Compile (or load from the cache) every variant in ``EFFECT_SETS``, serial and parallel
    paths: one step of each large scene with up to 2 threads, the variants shared out over
    ``jobs`` processes (default: the CPU count, at most 4; each variant is its own cache
    file). ``dev.sh test`` runs this first, so that no single test pays for a compilation
    (and the per-test timeout does not)."""
    import multiprocessing
    import os
    keys = list(EFFECT_SETS)
    jobs = max(1, min(jobs or os.cpu_count() or 1, 4, len(keys)))
    if jobs == 1:
        _warm(keys)
        return
    with multiprocessing.get_context("spawn").Pool(jobs) as pool:
        pool.map(_warm, [keys[k::jobs] for k in range(jobs)])


def main(argv: list[str]) -> None:
    """``kernel_scenes.py --warm`` or ``kernel_scenes.py STEPS THREADS...`` (prints JSON)."""
    import json
    if argv[:1] == ["--warm"]:
        warm_cache()
        return
    print(json.dumps(thread_fingerprints(list(EFFECT_SETS), [int(a) for a in argv[1:]],
                                         int(argv[0]))))


if __name__ == "__main__":
    import sys
    main(sys.argv[1:])
