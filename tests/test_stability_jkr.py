"""Hard cases on the JKR kernel that must stay numerically stable, each small:

* a contact driven to the edge of pull-off and back, many times;
* a pair at rest in equilibrium for 10^6 steps;
* stiff silicate (E = 56 GPa, the review's value) at the guarded dt;
* a compressed aggregate (filling factor >= 0.4, coordination >= 6);
* the sticking outcome is monotone in speed, so bisection converges without oscillating.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import jkr_kernel
from jkr_kernel import Effects, Material, Simulation
from jkr_kernel.aggregates import coordination_number, filling_factor

NORMAL_ONLY = Effects.normal_only()


def _pair_at(delta: float, m: Material, v_rel: float = 0.0) -> Simulation:
    """Two grains compressed by ``delta`` (m), approaching at ``v_rel`` (negative: separating)."""
    x = np.array([[0.0, 0.0, 0.0], [2 * m.radius - delta, 0.0, 0.0]])
    v = np.array([[0.5 * v_rel, 0.0, 0.0], [-0.5 * v_rel, 0.0, 0.0]])
    return Simulation(x, v, material=m, effects=NORMAL_ONLY, energy_check_every=500)


def _separation_history(sim: Simulation, steps: int, every: int) -> np.ndarray:
    seps = []
    sim.run(steps, callback_every=every,
            callback=lambda s: seps.append(np.linalg.norm(np.diff(s.state()["positions"], axis=0))))
    return np.array(seps)


def test_pull_off_edge_many_times():
    """From equilibrium, the pair is given 97 % of the well depth U(-delta_c) - U(delta_0) as
    relative kinetic energy: it oscillates between compression and a stretch close to -delta_c
    (where a -> a0 (1/6)^(2/3), the last stable contact radius) without ever breaking."""
    m = Material.ice()
    v = math.sqrt(2 * 0.97 * m.e_well / m.reduced_mass)
    sim = _pair_at(m.delta_0, m, v_rel=-v)
    e0 = sim.energies()["total"]
    seps = _separation_history(sim, 40_000, 5)
    stretch = seps - 2 * m.radius  # = -delta
    cycles = np.count_nonzero(np.diff(np.sign(stretch - stretch.mean())) > 0)
    assert cycles >= 20, cycles
    assert sim.counters["broken"] == 0 and sim.n_contacts == 1
    assert stretch.max() > 0.8 * m.delta_c  # reaches the edge of pull-off every cycle...
    assert stretch.max() < m.delta_c  # ...and never beyond it
    # no damping, no inelastic event: the total is conserved (1e-5 of the well depth)
    assert abs(sim.energies()["total"] - e0) < 1e-5 * m.e_well


def test_pair_at_rest_for_a_million_steps():
    m = Material.ice()
    sim = _pair_at(m.delta_0, m)
    sim.run(1_000_000)
    d = 2 * m.radius - float(np.linalg.norm(np.diff(sim.state()["positions"], axis=0)))
    # the equilibrium is a zero-force point: round-off only (1e-9 of delta_0)
    assert abs(d - m.delta_0) < 1e-9 * m.delta_0
    assert np.all(np.abs(sim.state()["velocities"]) < 1e-9)
    assert sim.counters["broken"] == 0


def test_stiff_silicate_at_the_guarded_dt():
    m = Material(radius=1e-7, density=2650.0, youngs_modulus=5.6e10, poisson=0.17,
                 surface_energy=0.025)
    dt = jkr_kernel.max_dt(m)
    v = 3.0 * math.sqrt(2 * m.e_cycle / m.reduced_mass)  # well above sticking: it bounces
    x = np.array([[0.0, 0.0, 0.0], [2.1 * m.radius, 0.0, 0.0]])
    vel = np.array([[0.5 * v, 0, 0], [-0.5 * v, 0, 0]])
    sim = Simulation(x, vel, material=m, effects=Effects(), dt=dt, energy_check_every=200)
    e0 = sim.energies()["total"]
    sim.run(int(60 * m.jkr_time / dt))
    e = sim.energies()
    assert np.all(np.isfinite(sim.state()["positions"]))
    assert sim.counters["broken"] == 1 and sim.n_contacts == 0
    # stable at the largest accepted dt (5x the recommended 0.02 t_c): the bookkeeping error of
    # the make/break events grows ~dt there (measured 2.3e-3 of the initial energy, against
    # ~1e-4 at 0.02 t_c), so 1e-2 bounds it; an instability would be orders of magnitude more
    assert abs(e["total"] - e0) < 1e-2 * e0


def _fcc_cluster(cells: int, r: float) -> np.ndarray:
    a = 2 * math.sqrt(2) * r  # touching neighbours along face diagonals
    base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    pts = [(np.array([i, j, k]) + b) * a for i in range(cells) for j in range(cells)
           for k in range(cells) for b in base]
    return np.array(pts)


def test_compressed_aggregate_stays_stable():
    m = Material.ice()
    x = _fcc_cluster(3, m.radius)
    x = x * (1 - 1e-12)  # touching to round-off: every neighbour pair starts in contact
    phi = filling_factor(x, m.radius)
    z = coordination_number(x, m.radius, tol=1e-6)
    assert phi >= 0.4 and z >= 6, (phi, z)
    rng = np.random.default_rng(3)
    v = rng.normal(0.0, 0.05, size=x.shape)  # a gentle shake: 5 cm/s per component
    v -= v.mean(axis=0)
    sim = Simulation(x, v, material=m, effects=Effects(), energy_check_every=250)
    e0 = sim.energies()["total"]
    sim.run(5000)
    assert np.all(np.isfinite(sim.state()["positions"]))
    e = sim.energies()
    # the touching lattice falls into the JKR wells (stored normal -> -2e-15 J, kinetic up
    # 300x); against that energy scale (sum of the magnitudes of all terms) the total holds to
    # 1e-4 (measured 5.8e-6), and nothing breaks apart
    scale = sum(abs(v) for k, v in e.items() if k not in ("kinetic", "stored", "dissipated", "total"))
    assert abs(e["total"] - e0) < 1e-4 * scale
    assert sim.counters["broken"] == 0


def test_sticking_outcome_is_monotone_so_bisection_converges():
    m = Material.ice()
    v_star = math.sqrt(2 * m.e_cycle / m.reduced_mass)  # the model's head-on threshold

    def sticks(v: float) -> bool:
        x = np.array([[0.0, 0.0, 0.0], [2.02 * m.radius, 0.0, 0.0]])
        vel = np.array([[0.5 * v, 0, 0], [-0.5 * v, 0, 0]])
        sim = Simulation(x, vel, material=m, effects=NORMAL_ONLY)
        sim.run(int(80 * m.jkr_time / sim.dt))
        return sim.n_contacts > 0

    speeds = v_star * np.array([0.5, 0.8, 0.95, 0.99, 1.01, 1.05, 1.2, 2.0])
    outcome = [sticks(v) for v in speeds]
    assert outcome == [True] * 4 + [False] * 4, outcome
    lo, hi = speeds[3], speeds[4]
    for _ in range(8):  # each step halves the bracket and keeps it ordered
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if sticks(mid) else (lo, mid)
        assert lo < hi
    # the O(dt) formation step (contact first seen at delta >= 0): measured +0.62 % at the
    # default dt = 0.02 t_c (+0.23 % at 0.01 t_c), bisection resolution 8e-5; 0.8 %
    assert 0.5 * (lo + hi) == pytest.approx(v_star, rel=8e-3, abs=0)
