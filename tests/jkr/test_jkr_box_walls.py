"""Axis-aligned Hertz plane walls with Coulomb wall friction (Hertz mode): the wall law on every
face, a sphere sliding on a frictional floor, a grain at rest in a corner, energy closure with
wall friction, validation and compile-time specialisation.

The wall contact is LIGGGHTS' ``fix wall/gran model hertz tangential history primitive``
(``jkr_kernel/walls.py``): R = r, m* = m, F_n = (4/3) E* sqrt(r) delta^(3/2) (eq. 4), history
spring k_t = 8 G* sqrt(r delta) held to mu_w |F_n| (eq. 3), LIGGGHTS' damping form (docs/physics.md s1).
All frictional tests share one effect set (the pile's: Hertz, sliding, damping, gravity, walls
with friction), so they compile one kernel.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from jkr_kernel import Effects, Material, PlaneWall, Simulation, Walls, box_walls
from jkr_kernel.codegen import generated_source

ELASTIC = Effects.hertz(restitution=None, sliding=False)
G = 9.81




def _frictional(restitution=0.5, friction=0.5):
    """The pile's effect set: Hertz, grain-grain friction, damping."""
    return Effects.hertz(restitution=restitution, friction=friction, sliding=True)


def _e_star(m, w):
    return 1.0 / ((1 - m.poisson**2) / m.youngs_modulus + (1 - w.poisson**2) / w.youngs_modulus)


def _hertz(e_star, r, delta):
    return 4.0 / 3.0 * e_star * math.sqrt(r) * max(delta, 0.0) ** 1.5


@pytest.mark.parametrize("axis,side", [(0, 1), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1)])
def test_wall_force_is_minus_dU_dx_on_every_face(glass, steel, axis, side):
    m, r = glass, glass.radius
    e_star = _e_star(m, steel)
    pos = 0.01 * side  # a wall off the origin

    def at(delta):
        x = np.zeros((1, 3))
        x[0, axis] = pos + side * (r - delta)
        sim = Simulation(x, None, None, m, ELASTIC, dt=1e-7, walls=Walls([PlaneWall("xyz"[axis], pos, side)], material=steel),
                         max_initial_overlap=1e-2 * r)
        return sim.state()["forces"][0], sim.energies()["stored_normal"], x[0, axis]

    for delta in (1e-7, 5e-7, 1e-6):
        f, u, xa = at(delta)
        # the overlap the kernel sees: x = pos + s (r - delta) is rounded to ulp(x) = 2e-18 m,
        # i.e. 2e-11 of delta = 1e-7 m, so the expected values use the overlap of the stored x
        seen = r - side * (xa - pos)
        assert abs(seen - delta) < 4 * np.spacing(abs(xa))
        h = 1e-3 * delta
        up, um = at(delta + h), at(delta - h)
        dudx = (up[1] - um[1]) / (up[2] - um[2])
        # same overlap, closed forms: only the rounding of the powers remains (a few ulp)
        assert f[axis] == pytest.approx(side * _hertz(e_star, r, seen), rel=1e-14, abs=0)
        assert u == pytest.approx(8 / 15 * e_star * math.sqrt(r) * seen**2.5, rel=1e-14, abs=0)
        # central difference: truncation (h/delta)^2 (3/2)(1/2)/6 = 1.25e-7 of F, x rounding
        # 1e-8; 1e-6 leaves a margin of 7
        assert f[axis] == pytest.approx(-dudx, rel=1e-6, abs=0)
        assert f[(axis + 1) % 3] == 0.0 and f[(axis + 2) % 3] == 0.0


def test_sphere_sliding_on_a_frictional_floor_decelerates_at_mu_g(glass, steel):
    """v(t) = v0 - mu g t while the contact slides; rolling without slip sets in at
    t = 2 v0/(7 mu g), v = 5/7 v0 (solid sphere, I = 2/5 m r^2), and stays."""
    m, r, mu, v0 = glass, glass.radius, 0.3, 0.1
    d_static = (m.mass * G / (4 / 3 * _e_star(m, steel) * math.sqrt(r))) ** (2 / 3)
    sim = Simulation(np.array([[0.0, 0.0, r - d_static]]), np.array([[v0, 0.0, 0.0]]), None, m,
                     _frictional(), dt=2e-6, gravity=[0.0, 0.0, -G],
                     walls=Walls([PlaneWall("z", 0.0, 1)], material=steel, restitution=0.5,
                                 friction=mu), energy_check_every=100, max_initial_overlap=1e-2 * r)
    e0 = sim.energies()
    t, v, w = [], [], []
    for _ in range(150):   # 30 ms, 1.5 x the sliding time
        sim.run(100)
        st = sim.state()
        t.append(sim.time)
        v.append(st["velocities"][0, 0])
        w.append(st["omegas"][0, 1])
    t, v, w = map(np.array, (t, v, w))
    t_roll = 2 * v0 / (7 * mu * G)
    sliding = t < 0.8 * t_roll
    fit = np.polyfit(t[sliding], v[sliding], 1)
    slope = fit[0]
    e = sim.energies()
    print(f"deceleration {-slope:.6f} m/s^2 (mu g = {mu * G:.6f}), v_end/v0 = {v[-1] / v0:.6f}, "
          f"closure {(e['total'] - e0['total']) / e0['kinetic']:.2e} K0")
    # measured 2.943000 m/s^2 = mu g to 7 digits; 1e-4 (the README's documented fit error)
    assert -slope == pytest.approx(mu * G, rel=1e-4, abs=0)
    # a straight line; its intercept is v0 less the short stick phase that loads the spring
    assert np.abs(np.polyval(fit, t[sliding]) - v[sliding]).max() < 1e-6 * v0
    assert fit[1] == pytest.approx(v0, rel=5e-3, abs=0)
    # measured 0.714286 v0; 1e-4 as documented (the sampled end of the slip phase)
    assert v[-1] == pytest.approx(5 / 7 * v0, rel=1e-4, abs=0)
    assert w[-1] * r == pytest.approx(v[-1], rel=1e-4, abs=0)     # rolling without slip
    # energy: the lost kinetic energy is booked (sliding + damping), the total is closed
    assert e["dissipated_sliding"] > 0.9 * (e0["kinetic"] - e["kinetic"])
    assert abs(e["total"] - e0["total"]) < 1e-3 * e0["kinetic"]


def test_grain_comes_to_rest_in_a_corner(glass, steel):
    """Gravity tilted into the corner of floor, x and y walls: the grain stops with every wall
    pressed; the wall forces balance gravity and each normal force differs from its share of
    m g by at most what Coulomb friction at the other two walls can carry."""
    m, r, mu = glass, glass.radius, 0.4
    g = np.array([-2.0, -1.0, -G])
    walls = box_walls([0.0, 0.0, 0.0], [0.01, 0.01, 0.01], ("floor", "x", "y"))
    x = np.array([[r + 1e-7, r + 1e-7, r + 1e-7]])
    sim = Simulation(x, None, None, m, _frictional(), dt=5e-6, gravity=g,
                     walls=Walls(walls, material=steel, restitution=0.3, friction=mu),
                     energy_check_every=200)
    e0 = sim.energies()
    sim.run(10_000)   # 50 ms
    st = sim.state()
    e_star = _e_star(m, steel)
    fn = np.array([_hertz(e_star, r, r - st["positions"][0, k]) for k in range(3)])
    load = -m.mass * g
    print(f"v = {np.abs(st['velocities']).max():.2e} m/s, normal forces / m|g_k| = {fn / load}, "
          f"net force {np.abs(st['forces']).max() / (m.mass * G):.2e} m g")
    assert np.abs(st["velocities"]).max() < 1e-6
    assert np.abs(st["omegas"]).max() * r < 1e-6
    assert np.abs(st["forces"]).max() < 1e-6 * m.mass * G
    assert (fn > 0).all()
    for k in range(3):
        others = fn.sum() - fn[k]
        assert abs(fn[k] - load[k]) <= mu * others * (1 + 1e-6) + 1e-9 * m.mass * G
    en = sim.energies()
    assert abs(en["total"] - e0["total"]) < 1e-2 * m.mass * G * 1e-7 + 1e-3 * en["scale"]


def test_energy_closure_with_wall_friction(glass, steel):
    """A grain thrown with spin into a closed box (all six walls, steel, e_w = 0.6, mu_w = 0.4)
    for 50 ms: dozens of wall impacts, sliding and sticking. Every wall's spring, Coulomb
    cut-back, the work k_t does not do, dashpots and separations are booked: the total stays
    constant to the integrator's O(dt^2) (halving dt cuts the error ~4x)."""
    m = glass
    walls = box_walls([0.0, 0.0, 0.0], [6e-3, 5e-3, 5e-3], ("floor", "ceiling", "x", "y"))

    def closure(dt):
        sim = Simulation([[1.5e-3, 1.5e-3, 1.5e-3]], [[0.3, 0.2, -0.25]], [[60.0, -40.0, 30.0]],
                         m, _frictional(), dt=dt, gravity=[0.0, 0.0, -G],
                         walls=Walls(walls, material=steel, restitution=0.6, friction=0.4),
                         energy_check_every=500)
        e0 = sim.energies()
        sim.run(round(0.05 / dt))
        e = sim.energies()
        return abs(e["total"] - e0["total"]) / e0["kinetic"], e, e0

    c1, e, e0 = closure(2e-6)
    c2, _, _ = closure(1e-6)
    print(f"closure {c1:.2e} K0 (dt = 2 us), {c2:.2e} K0 (1 us); K = {e['kinetic'] / e0['kinetic']:.3f}"
          f" K0, sliding {e['dissipated_sliding'] / e0['kinetic']:.3f}, damping "
          f"{e['dissipated_damping'] / e0['kinetic']:.3f}, separation "
          f"{e['dissipated_breaking'] / e0['kinetic']:.2e}")
    assert e["dissipated_sliding"] > 0.05 * e0["kinetic"]
    assert e["dissipated_damping"] > 0.05 * e0["kinetic"]
    assert e["dissipated_breaking"] != 0.0     # springs left loaded at separation are booked
    assert c1 < 1e-3
    assert c2 < c1 / 2.5


def test_box_wall_validation(glass, steel):
    x = np.array([[2e-3, 2e-3, 2e-3]])
    floor = [PlaneWall("z", 0.0, 1)]
    with pytest.raises(ValueError, match="a jkr_kernel.Walls is required"):
        Simulation(x, None, None, glass, ELASTIC, dt=1e-7, walls=floor)
    with pytest.raises(ValueError, match="Walls.friction = -0.1"):
        Walls(floor, friction=-0.1)
    with pytest.raises(ValueError, match=r"Walls.restitution = 0.0: must lie in \(0, 1\]"):
        Walls(floor, restitution=0.0)
    with pytest.raises(ValueError, match=r"Walls.planes = \(\): give at least one wall"):
        Walls([])
    with pytest.raises(ValueError, match="PlaneWall"):
        Walls([("z", 0.0, 1)])
    with pytest.raises(ValueError, match="PlaneWall.axis = 'w'"):
        PlaneWall("w", 0.0)
    with pytest.raises(ValueError, match="PlaneWall.side = 0"):
        PlaneWall("x", 0.0, 0)
    with pytest.raises(ValueError, match="face 'top'"):
        box_walls([0, 0, 0], [1, 1, 1], ("top",))
    with pytest.raises(Exception, match=r"overlap the wall x <= 0.0025"):
        Simulation(x, None, None, glass, ELASTIC, dt=1e-7,
                   walls=Walls([PlaneWall("x", 2.5e-3, -1)]))


def test_wall_friction_is_compiled_only_when_present(glass, steel):
    x = np.array([[2e-3, 2e-3, 2e-3]])
    walls = box_walls([0.0, 0.0, 0.0], [4e-3, 4e-3, 4e-3])
    smooth = Simulation(x, None, None, glass, ELASTIC, dt=1e-7, walls=Walls(walls))
    rough = Simulation(x, None, None, glass, _frictional(), dt=1e-7, gravity=[0, 0, -G],
                       walls=Walls(walls, material=steel, friction=0.3))
    assert smooth.spec.key == "hertz_r0s0t0d0g0_w1" and not smooth.spec.wall_friction
    assert rough.spec.key == "hertz_r0s1t0d1g1_w1f1"
    assert "WALL_FRICTION = False" in generated_source(smooth.spec)
    assert "WALL_FRICTION = True" in generated_source(rough.spec)
    assert smooth._wall_state.shape == (1, 2 * 5) and rough._wall_state.shape == (1, 14 * 5)
    assert smooth._wall_table.shape == (5, 7)
    smooth.run(10)
    # numba prunes the dead ``if WALL_FRICTION:`` branch: the tangential helper is never compiled
    assert smooth.kernel._wall_tangential.signatures == []
    assert smooth.kernel.WALL_FRICTION is False and rough.kernel.WALL_FRICTION is True
    rough.run(10)
    assert smooth.kernel is not rough.kernel
