"""Load-controlled breaking, ``Effects(breaking="load")`` (docs/physics.md §5, JKR constants).

JKR theory (Johnson, Kendall & Roberts 1971; Johnson 1987, Contact Mechanics): two spheres
of reduced radius R with work of adhesion w = 2 gamma (two surfaces of surface energy gamma)
separate under a prescribed load at the largest tensile force P_c = (3/2) pi w R = 3 pi gamma R
(= F_c), where the contact radius is a = a0 / 4^(1/3); under a prescribed displacement the
contact lives on to the end of the stable branch, a = a0 / 6^(2/3), delta = -delta_c, where the
tensile force has fallen to (5/9) P_c.  The references below are computed from eq. 6 and eq. 7
in their dimensional form, not from the kernel's normalised helpers.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from jkr_kernel import Effects, KernelSpec, Material, Simulation
from jkr_kernel.codegen import generated_source
from jkr_kernel.contact_jkr import jkr_energy, jkr_force
from jkr_kernel.material import CYCLE_LOSS_LOAD_FC_DC

LOAD = Effects(rolling=False, sliding=False, twisting=False, breaking="load")


def _eq6(m: Material, a: float) -> float:
    """Eq. 6: F = (4/3) E* a^3 / R - sqrt(16 pi gamma E* a^3) [N]."""
    return (4.0 / 3.0 * m.e_star * a**3 / m.reduced_radius
            - math.sqrt(16.0 * math.pi * m.surface_energy * m.e_star * a**3))


def _eq7(m: Material, a: float) -> float:
    """Eq. 7: delta = (a^2 / R) [1 - (2/3) (a/a0)^(-3/2)] [m]."""
    return a * a / m.reduced_radius * (1.0 - 2.0 / 3.0 * (a / m.a0) ** -1.5)


@pytest.mark.parametrize("name", ["ice", "silicate"])
def test_load_controlled_pull_off_is_the_jkr_maximum_tensile_force(name, request):
    m = request.getfixturevalue(name)
    # dF/da = 4 E* a^2 / R - (3/2) sqrt(16 pi gamma E*) a^(1/2) = 0 (eq. 6), solved numerically
    def slope(a: float) -> float:
        return (4.0 * m.e_star * a * a / m.reduced_radius
                - 1.5 * math.sqrt(16.0 * math.pi * m.surface_energy * m.e_star * a))

    a_p = brentq(slope, 0.3 * m.a0, 0.9 * m.a0, xtol=1e-16 * m.a0, rtol=1e-15)
    w = 2.0 * m.surface_energy
    p_c = 1.5 * math.pi * w * m.reduced_radius
    assert a_p == pytest.approx(m.a0 / 4.0 ** (1.0 / 3.0), rel=1e-12, abs=0)
    assert -_eq6(m, a_p) == pytest.approx(p_c, rel=1e-12, abs=0)
    assert m.f_c == pytest.approx(p_c, rel=1e-14, abs=0)
    assert -_eq7(m, a_p) == pytest.approx(m.delta_pull, rel=1e-12, abs=0)
    assert m.delta_pull / m.delta_0 == pytest.approx(4.0 ** (-2.0 / 3.0), rel=1e-14, abs=0)
    # the kernel's force law there, and at the displacement-controlled end (-delta_c, (5/9) P_c;
    # at the fold a is a square root of the distance to it, so one ulp of delta_c/delta_0 moves
    # F by ~1e-8: tolerance 1e-7)
    assert jkr_force(-m.delta_pull, m.f_c, m.delta_0) == pytest.approx(-p_c, rel=1e-12, abs=0)
    assert jkr_force(-m.delta_c, m.f_c, m.delta_0) == pytest.approx(-5 / 9 * p_c, rel=1e-7,
                                                                     abs=0)
    assert m.breaking_stretch("load") == m.delta_pull
    assert m.breaking_stretch("displacement") == m.delta_c


def test_cycle_loss_of_the_load_rule_by_quadrature(ice):
    # U(-delta_p) - U(0) = integral of F d(delta) along eq. 6 and 7 parametrised by a, from
    # touching (eq. 7 = 0, solved numerically) to the pull-off radius a0 / 4^(1/3)
    m = ice
    a_touch = brentq(lambda a: _eq7(m, a), 0.5 * m.a0, m.a0, xtol=1e-16 * m.a0, rtol=1e-15)
    a_p = m.a0 / 4.0 ** (1.0 / 3.0)
    r_red = m.reduced_radius

    def integrand(a: float) -> float:
        # d(delta)/da of eq. 7: 2 a / R - a0^(3/2) / (3 R sqrt(a))
        return _eq6(m, a) * (2.0 * a / r_red - m.a0**1.5 / (3.0 * r_red * math.sqrt(a)))

    loss, err = quad(integrand, a_touch, a_p, epsabs=0.0, epsrel=1e-11)
    assert loss / (m.f_c * m.delta_c) == pytest.approx(CYCLE_LOSS_LOAD_FC_DC, rel=1e-8, abs=0)
    assert CYCLE_LOSS_LOAD_FC_DC == pytest.approx(0.4620, abs=1e-4)
    assert m.e_cycle_load == pytest.approx(
        jkr_energy(-m.delta_pull, m.f_c, m.delta_0) - jkr_energy(0.0, m.f_c, m.delta_0),
        rel=1e-12, abs=0)
    assert m.cycle_loss("load") == m.e_cycle_load and m.cycle_loss() == m.e_cycle


def test_breaking_rule_is_validated_and_compiled_as_a_flag(ice, glass):
    with pytest.raises(ValueError, match="breaking"):
        Effects(breaking="force")
    with pytest.raises(ValueError, match="breaking"):
        Effects(rolling=False, twisting=False, hertz_mode=True, breaking="load").resolve_hertz(
            glass)
    spec = LOAD.kernel_key(ice, gravity=False)
    assert spec.load_breaking and spec.key == "jkr_r0s0t0d0g0_bl"
    assert Effects().kernel_key(ice, gravity=False).key == "jkr_r1s1t1d0g0"   # unchanged
    assert "\nBREAK_LOAD = True\n" in generated_source(spec)
    assert "\nBREAK_LOAD = False\n" in generated_source(KernelSpec(False, False, False, False,
                                                                   False, False))


def _stretched_pair(m: Material, delta: float, effects: Effects) -> Simulation:
    """Two grains at rest at compression ``delta`` (negative: stretched), bonded."""
    x = np.array([[0.0, 0.0, 0.0], [2 * m.radius - delta, 0.0, 0.0]])
    tol = max(1e-9, -delta / (2 * m.radius) * 1.001)
    return Simulation(x, None, None, m, effects, dt=0.01 * m.jkr_time, contact_tolerance=tol,
                      max_initial_overlap=4 * m.delta_0)


def test_compiled_force_is_minus_the_gradient_of_the_stored_energy(ice):
    # the load kernel's static force on grain 2 against -dU/dx by central differences of the
    # stored normal energy, h = 1e-6 delta_0, over the load rule's branch (-delta_p, 3 delta_0):
    # truncation ~h^2 U''' ~ 1e-12 F_c, round-off ~eps U/h ~ 1e-9 F_c; tolerance 1e-7 F_c
    m = ice
    h = 1e-6 * m.delta_0
    for delta in np.linspace(-0.999 * m.delta_pull, 3 * m.delta_0, 41):
        f = _stretched_pair(m, delta, LOAD).state()["forces"][1, 0]
        up = _stretched_pair(m, delta - h, LOAD).energies()["stored_normal"]   # x2 + h
        down = _stretched_pair(m, delta + h, LOAD).energies()["stored_normal"]
        assert abs(f + (up - down) / (2 * h)) < 1e-7 * m.f_c, delta / m.delta_0
        assert f == pytest.approx(jkr_force(delta, m.f_c, m.delta_0), rel=1e-12, abs=1e-20)


def _pull_apart(m: Material, effects: Effects, energy: float, dt_frac: float = 0.01):
    """A bonded pair at touching (delta = 0) separating with relative kinetic energy
    ``energy`` [J]; returns the simulation after 60 t_c and the compressions seen in contact."""
    v = math.sqrt(2.0 * energy / m.reduced_mass)
    x = np.array([[0.0, 0.0, 0.0], [2 * m.radius, 0.0, 0.0]])
    vel = np.array([[-0.5 * v, 0.0, 0.0], [0.5 * v, 0.0, 0.0]])
    sim = Simulation(x, vel, None, m, effects, dt=dt_frac * m.jkr_time, energy_check_every=100)
    seen = []

    def watch(s: Simulation) -> bool:
        if s.n_contacts:
            p = s.state()["positions"]
            seen.append(2 * m.radius - (p[1, 0] - p[0, 0]))
        return True

    sim.run(int(60 / dt_frac), callback_every=1, callback=watch)
    return sim, np.array(seen), v


@pytest.mark.parametrize("name", ["ice", "silicate"])
def test_load_rule_breaks_at_the_pull_off_where_wadas_rule_holds(name, request):
    # 1.5 e_cycle_load of kinetic energy is between the two rules' cycle losses (0.4620 and
    # 0.9355 F_c delta_c): the load rule breaks the contact just beyond -delta_p, Wada's keeps it
    m = request.getfixturevalue(name)
    k0 = 1.5 * m.e_cycle_load
    sim, seen, v = _pull_apart(m, LOAD, k0)
    assert sim.n_contacts == 0 and sim.counters["broken"] == 1
    # the last compression in contact lies within one step's travel of -delta_p
    step = v * 0.01 * m.jkr_time
    assert -m.delta_pull <= seen.min() <= -m.delta_pull + step
    e = sim.energies()
    v_out = float(sim.state()["velocities"][1, 0] - sim.state()["velocities"][0, 0])
    # booked loss: the stored energy of the last evaluation less its last half kick, i.e.
    # e_cycle_load less O(F_c v dt); the kinetic energy left is K0 - that (energy closure)
    print(f"\n{name}: breaking booked {e['dissipated_breaking'] / m.e_cycle_load:.6f} "
          f"e_cycle_load, closure {(e['total'] - sim.history[0]['total']) / k0:.2e} K0")
    assert e["dissipated_breaking"] == pytest.approx(m.e_cycle_load, rel=0.02, abs=0)
    assert 0.5 * m.reduced_mass * v_out**2 + e["dissipated_breaking"] == pytest.approx(
        k0, rel=1e-4, abs=0)
    assert abs(e["total"] - sim.history[0]["total"]) < 1e-4 * k0
    held, seen_d, _ = _pull_apart(m, Effects.normal_only(), k0)
    assert held.n_contacts == 1 and held.counters["broken"] == 0
    assert -m.delta_c < seen_d.min() < -m.delta_pull


def _bisect(head_on, m, effects, lo, hi, iters=13):
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        stuck, _v, _s = head_on(m, mid, effects=effects)
        lo, hi = (mid, hi) if stuck else (lo, mid)
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("name", ["ice", "silicate"])
def test_head_on_threshold_rebound_and_energy_books(name, request, head_on):
    m = request.getfixturevalue(name)
    v_model = math.sqrt(2.0 * m.e_cycle_load / m.reduced_mass)
    v_stick = _bisect(head_on, m, LOAD, 0.7 * v_model, 1.3 * v_model)
    v_wada = math.sqrt(2 * m.e_cycle / m.reduced_mass)
    print(f"\n{name}: load rule v_stick = {v_stick:.5f} m/s, energy balance {v_model:.5f} "
          f"(ratio {v_stick / v_model:.5f}); Wada's rule {v_wada:.4f}")
    # the residual is the O(dt) formation step of the fixture's unaligned start (the sticking
    # search aligns it away); measured below 0.3 % at dt = 0.01 t_c, tolerance 0.5 %
    assert v_stick == pytest.approx(v_model, rel=5e-3, abs=0)
    for f in (1.5, 2.0, 3.0):
        v = f * v_stick
        stuck, v_out, sim = head_on(m, v, effects=LOAD)
        assert not stuck
        expect = math.sqrt(v * v - v_stick * v_stick)
        e = sim.energies()
        lost = 0.5 * m.reduced_mass * (v * v - v_out * v_out)
        k0 = 0.5 * m.reduced_mass * v * v
        print(f"  v = {v:.4f}: v_out = {v_out:.5f}, sqrt(v^2 - v_s^2) = {expect:.5f}; breaking "
              f"{e['dissipated_breaking'] / m.e_cycle_load:.4f} e_cycle_load; closure "
              f"{(e['total'] - sim.history[0]['total']) / k0:.2e} K0")
        # the contact is seen at its last step up to one step's travel v_out dt short of
        # -delta_p, where the force is F_c (5/9 F_c at -delta_c for Wada's rule): the loss falls
        # short of e_cycle_load by up to F_c v_out dt, so v_out exceeds sqrt(v^2 - v_s^2) by up
        # to F_c dt / (m* v_out) = 1.3 % at 1.5 v_s (measured 0.51 % ice, 1.16 % silicate);
        # tolerance 1.2 times that bound (v_s itself is known to 0.1 %)
        bound = m.f_c * 0.01 * m.jkr_time / (m.reduced_mass * expect)
        assert -0.2 * bound < v_out / expect - 1.0 < 1.2 * bound
        assert e["dissipated_breaking"] + e["dissipated_formation"] == pytest.approx(
            lost, rel=0, abs=3e-4 * k0)
        # the booked loss is that of the last evaluation in contact: short of e_cycle_load by
        # up to F_c v_out dt (measured 0.6-2.1 % ice, 1.1-4.0 % silicate at 1.5-3 v_s; the
        # bound is 2.8-8.3 %), or a little above it by the last half kick's work
        short = 1.0 - e["dissipated_breaking"] / m.e_cycle_load
        step_work = m.f_c * v_out * 0.01 * m.jkr_time / m.e_cycle_load
        assert -0.1 * step_work < short < step_work


def test_bookkeeping_closes_in_aggregate_collisions_with_the_load_rule(ice):
    # as tests/jkr/test_jkr_energy.py for Wada's rule: two 60-grain BPCA aggregates at 20 m/s,
    # all springs, no damping, dt = 0.02 t_c: the total stays within 1e-4 of the energy scale
    # (measured 5.2e-6) while contacts break (24) with their spring energies
    from jkr_kernel import aggregates as A

    m = ice
    c = A.collision_setup(A.bpca(60, m.radius, seed=1), A.bpca(60, m.radius, seed=2), m.radius,
                          20.0, seed=3)
    sim = Simulation(c.positions, c.velocities, c.omegas, m,
                     Effects(breaking="load"), dt=0.02 * m.jkr_time,
                     energy_check_every=50)
    sim.run(3000)
    h = sim.energy_history()
    dev = np.abs(h["total"] - h["total"][0]).max() / h["scale"].max()
    print(f"\nclosure {dev:.2e}; {sim.counters}")
    assert dev <= 1e-4
    assert sim.counters["broken"] > 0 and sim.energies()["dissipated_breaking"] > 0
