"""Shared fixtures for the JKR-kernel tests (tests/jkr only)."""
from __future__ import annotations

import numpy as np
import pytest

from jkr_kernel import Effects, Material, Simulation


@pytest.fixture(scope="session")
def ice() -> Material:
    return Material.ice()


@pytest.fixture(scope="session")
def silicate() -> Material:
    return Material.silicate()


@pytest.fixture(scope="session")
def glass() -> Material:
    """Soft 1 mm glass grains (a LIGGGHTS-like scene; gamma = 0: the kernel's Hertz mode)."""
    return Material(radius=1e-3, density=2500.0, youngs_modulus=5e7, poisson=0.25,
                    surface_energy=0.0, name="soft glass")


@pytest.fixture(scope="session")
def steel() -> Material:
    """A wall material 4x stiffer than ``glass``."""
    return Material(radius=1e-3, density=7800.0, youngs_modulus=2e8, poisson=0.3,
                    surface_energy=0.0, name="stiff wall")


def _head_on(material: Material, v: float, effects: Effects | None = None, dt_frac: float = 0.01,
             max_tc: float = 300.0) -> tuple[bool, float, Simulation]:
    """Head-on collision of two grains at relative speed v; returns (stuck, v_out, sim)."""
    r = material.radius
    gap = 1e-3 * r
    x = np.array([[-r - gap, 0.0, 0.0], [r + gap, 0.0, 0.0]])
    vel = np.array([[0.5 * v, 0.0, 0.0], [-0.5 * v, 0.0, 0.0]])
    sim = Simulation(x, vel, None, material, effects or Effects.normal_only(),
                     dt=dt_frac * material.jkr_time, energy_check_every=500)
    n_max = int(max_tc / dt_frac)

    def stop(s: Simulation) -> bool:
        return not (s.counters["formed"] >= 1 and s.n_contacts == 0)

    sim.run(n_max, callback_every=200, callback=stop)
    st = sim.state()
    v_out = float(st["velocities"][1, 0] - st["velocities"][0, 0])
    return sim.n_contacts == 1, v_out, sim


@pytest.fixture(scope="session")
def head_on():
    return _head_on
