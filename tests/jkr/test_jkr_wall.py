"""One optional frictionless Hertz plane wall (Hertz mode): force law, elastic and damped
bounces, settling under gravity, compile-time specialisation.

The wall is LIGGGHTS' ``fix wall/gran model hertz tangential no_history primitive zplane``:
a flat body of infinite radius and mass, F = (4/3) E* sqrt(r) delta^(3/2),
1/E* = (1 - nu^2)/E + (1 - nu_w^2)/E_w, LIGGGHTS damping with m* = m.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from jkr_kernel import Effects, Material, PlaneWall, Simulation, Walls
from jkr_kernel.codegen import generated_source

ELASTIC = Effects.hertz(restitution=None, sliding=False)
WALL_Z = 0.0




def _e_star(m, w):
    return 1.0 / ((1 - m.poisson**2) / m.youngs_modulus + (1 - w.poisson**2) / w.youngs_modulus)



def _floor(material=None):
    """The plane z = WALL_Z with the grains above it."""
    return Walls([PlaneWall("z", WALL_Z, 1)], material=material)


def _drop(m, v, eff, frac=0.01, gravity=None, gap=1e-6, wall_material=None):
    x = np.array([[0.0, 0.0, WALL_Z + m.radius + gap]])
    vel = np.array([[0.0, 0.0, -v]])
    e_star = _e_star(m, wall_material or m)
    tau = 2.87 * (m.mass**2 / (m.radius * e_star**2 * v)) ** 0.2 if v > 0 else None
    dt = frac * tau if tau else None
    sim = Simulation(x, vel, None, m, eff, dt=dt, gravity=gravity,
                     walls=_floor(material=wall_material), energy_check_every=50)
    return sim, tau, e_star


def test_wall_force_is_minus_dU_ddelta(glass, steel):
    m = glass
    r = m.radius
    e_star = _e_star(m, steel)

    def at(delta):
        x = np.array([[0.0, 0.0, WALL_Z + r - delta]])
        sim = Simulation(x, None, None, m, ELASTIC, dt=1e-7, walls=_floor(material=steel),
                         max_initial_overlap=1e-2 * r)
        return sim.state()["forces"][0, 2], sim.energies()["stored_normal"], x[0, 2]

    for delta in (1e-7, 1e-6, 5e-7):
        f, u, z = at(delta)
        # the overlap of the stored, rounded z (ulp(z) is 1e-11 of delta = 1e-7 m)
        seen = WALL_Z + r - z
        up, um = at(delta + 1e-3 * delta), at(delta - 1e-3 * delta)
        dudd = (up[1] - um[1]) / (um[2] - up[2])
        # closed forms at the same overlap: the rounding of the powers only (a few ulp)
        assert f == pytest.approx(4 / 3 * e_star * math.sqrt(r) * seen**1.5, rel=1e-14, abs=0)
        assert u == pytest.approx(8 / 15 * e_star * math.sqrt(r) * seen**2.5, rel=1e-14, abs=0)
        # force on the grain is +z = -dU/dz = +dU/d(delta); central difference truncation
        # 1.25e-7 of F, 1e-6 leaves a margin of 8
        assert f == pytest.approx(dudd, rel=1e-6, abs=0)


def test_elastic_bounce_speed_and_contact_time(glass):
    sim, tau, _ = _drop(glass, 1.0, ELASTIC, frac=0.005)
    e0 = sim.energies()
    r = glass.radius
    in_contact = 0
    worst = 0.0
    for _ in range(int(3 * tau / sim.dt)):
        sim.run(1)
        if sim.state()["positions"][0, 2] < WALL_Z + r:
            in_contact += 1
        e = sim.energies()
        worst = max(worst, abs(e["total"] - e0["total"]) / e0["kinetic"])
    vz = sim.state()["velocities"][0, 2]
    t_contact = in_contact * sim.dt
    print(f"elastic: v_out = {vz:.6f} m/s, t_contact/tau = {t_contact / tau:.6f}, "
          f"max |dE|/K0 = {worst:.2e}")
    assert vz == pytest.approx(1.0, abs=1e-3)
    # counted in whole steps of tau/200 (0.5 %); eq. 1 rounds 2.868 to 2.87 (0.07 %);
    # measured 200 steps = 1.000000 tau
    assert t_contact == pytest.approx(tau, rel=6e-3, abs=0)
    assert worst < 1e-3
    assert sim.energies()["stored_normal"] == 0.0


@pytest.mark.parametrize("e", [0.5])
def test_damped_bounce_restitution(glass, e):
    sim, tau, _ = _drop(glass, 1.0, Effects.hertz(restitution=e, sliding=False), frac=0.02)
    e0 = sim.energies()
    sim.run(int(3 * tau / sim.dt))
    vz = sim.state()["velocities"][0, 2]
    en = sim.energies()
    closure = abs(en["total"] - e0["total"]) / e0["kinetic"]
    print(f"e = {e}: rebound ratio {vz / 1.0:.5f}, energy closure {closure:.2e}, "
          f"damping {en['dissipated_damping'] / e0['kinetic']:.5f} K0")
    # the dashpot sees the velocity at the force time: O(dt^2); measured 0.49878 (-0.24 %)
    assert vz / 1.0 == pytest.approx(e, rel=5e-3, abs=0)
    # the dashpot's work is booked exactly: the dissipated energy is the lost kinetic energy
    # (to the energy closure, measured 5.4e-4 K0 against a loss of 0.75 K0: 7e-4 of it)
    assert en["dissipated_damping"] == pytest.approx(e0["kinetic"] - en["kinetic"], rel=1e-3, abs=0)
    assert closure < 1e-3


def test_settles_on_wall_under_gravity(glass):
    m = glass
    g = 9.81
    e_star = _e_star(m, m)
    # released at rest 1 um above the wall (impact 4.4 mm/s); dt set for the resting oscillation
    x = np.array([[0.0, 0.0, WALL_Z + m.radius + 1e-6]])
    sim = Simulation(x, None, None, m,
                     Effects.hertz(restitution=0.5, sliding=False), dt=5e-6,
                     gravity=[0.0, 0.0, -g], walls=_floor(), energy_check_every=100)
    e0 = sim.energies()
    drop = m.mass * g * 1e-6
    sim.run(8000)   # 40 ms
    delta = WALL_Z + m.radius - sim.state()["positions"][0, 2]
    expect = (m.mass * g / (4 / 3 * e_star * math.sqrt(m.radius))) ** (2 / 3)
    en = sim.energies()
    closure = abs(en["total"] - e0["total"]) / drop
    vz = sim.state()["velocities"][0, 2]
    print(f"settled: delta/delta_static - 1 = {delta / expect - 1:.2e}, v = {vz:.2e} m/s, "
          f"closure {closure:.2e} of m g h")
    # the damped oscillation has died out: measured -2.1e-12 of the static overlap
    assert delta == pytest.approx(expect, rel=1e-9, abs=0)
    assert abs(vz) < 1e-5
    assert closure < 1e-2


def test_wall_validation(glass, ice):
    x = np.array([[0.0, 0.0, 2e-3]])
    with pytest.raises(ValueError, match="Hertz mode only"):
        Simulation(np.array([[0.0, 0.0, 1.0]]), None, None, ice, Effects(), walls=_floor())
    with pytest.raises(ValueError, match="Walls.material = 'glass'"):
        Walls([PlaneWall("z", 0.0, 1)], material="glass")
    with pytest.raises(ValueError):
        Simulation(x, None, None, glass, ELASTIC, dt=1e-7,
                   walls=Walls([PlaneWall("z", float("nan"), 1)]))
    with pytest.raises(ValueError, match="overlap the wall"):
        Simulation(np.array([[0.0, 0.0, 0.5e-3]]), None, None, glass, ELASTIC, dt=1e-7,
                   walls=_floor())


def test_no_wall_compiles_no_wall_code(glass):
    x = np.array([[0.0, 0.0, 2e-3]])
    plain = Simulation(x, None, None, glass, ELASTIC, dt=1e-7)
    walled = Simulation(x, None, None, glass, ELASTIC, dt=1e-7, walls=_floor())
    assert not plain.spec.wall and walled.spec.wall
    assert plain.spec.key == "hertz_r0s0t0d0g0" and walled.spec.key == "hertz_r0s0t0d0g0_w1"
    assert plain.kernel is not walled.kernel
    assert "WALL = False" in generated_source(plain.spec)
    assert "WALL = True" in generated_source(walled.spec)
    assert plain.kernel.WALL is False and walled.kernel.WALL is True
    assert plain._wall_state.size == 0 and walled._wall_state.shape == (1, 2)
    plain.run(10)
    # numba prunes the dead ``if WALL:`` branch: the wall helper is never compiled for it
    assert plain.kernel._wall_force.signatures == []
    assert plain.energies()["stored_normal"] == 0.0
