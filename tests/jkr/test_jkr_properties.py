"""Properties every correct integrator of this model has, checked on small scenes:

* conservation of linear and angular momentum (L = sum m x cross v + I omega) to round-off in
  collisions with breaking, rolling, sliding and twisting (JKR) and with damping (Hertz): each
  contact's force is applied with opposite signs and its torques balance the moment of the
  pair forces, and velocity Verlet keeps both sums exactly up to rounding. Hertz sliding
  conserves P; its torques do not balance (an expected failure, with the numbers);
* time reversibility of the elastic scheme (run forward, flip velocities and spins, run back);
* its measured order of convergence, 2;
* invariance under rotation, translation, Galilean boost and a permutation of the grain ids.

All scenes are built by ``kernel_scenes`` (one place to adapt the kernel's constructor).
Tolerances are round-off: the measured value and the margin are next to each assertion.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from jkr_kernel import Effects, Material
from jkr_kernel.aggregates import random_rotation
from kernel_scenes import (aggregate_collision, angular_momentum, jittered_lattice,
                           linear_momentum, make_simulation, reverse_motion)

def _jkr_collision(m: Material):
    """Two 40-grain ice aggregates at 20 m/s, offset by 3 r, with random spins of 20 m/s / r:
    contacts break, form, roll, slide and twist within the first 1000 steps."""
    x, v, w = aggregate_collision(m, 40, 20.0, seed=5, impact_parameter=3.0)
    w = w + (20.0 / m.radius) * np.random.default_rng(9).normal(size=w.shape)
    return x, v, w


def _hertz_cluster(m: Material):
    """64 soft glass grains on a jittered lattice at 1.99 r spacing (every neighbour pair in
    contact), random velocities of 0.05 m/s and spins of 0.05 m/s / r."""
    x = jittered_lattice((4, 4, 4), m.radius, 1.99 * m.radius, 0.004 * m.radius, seed=3)
    rng = np.random.default_rng(4)
    v = 0.05 * rng.normal(size=x.shape)
    w = (0.05 / m.radius) * rng.normal(size=x.shape)
    return x, v, w


def _tetrahedron(m: Material, squeeze: float = 0.5):
    """4 bonded ice grains (edge 2 r - squeeze delta_0), small random velocities and spins: the
    elastic springs oscillate without reaching a limit (no inelastic event)."""
    e = 2 * m.radius - squeeze * m.delta_0
    x = np.array([[0, 0, 0], [e, 0, 0], [e / 2, e * math.sqrt(3) / 2, 0],
                  [e / 2, e * math.sqrt(3) / 6, e * math.sqrt(2 / 3)]])
    rng = np.random.default_rng(0)
    v = rng.normal(size=(4, 3)) * 0.05
    v -= v.mean(axis=0)
    w = rng.normal(size=(4, 3)) * 3e6
    return x, v, w


def _scene(name: str, ice: Material, glass: Material):
    """(material, effects, dt, positions, velocities, omegas) of a named scene: ``jkr`` (all
    springs), ``hertz`` (Coulomb sliding and damping), ``hertz-normal`` (damping only)."""
    if name == "jkr":
        return (ice, Effects(), 0.02 * ice.jkr_time, *_jkr_collision(ice))
    sliding = name == "hertz"
    return (glass, Effects.hertz(restitution=0.5, friction=0.5, sliding=sliding), 2e-6,
            *_hertz_cluster(glass))


def _momentum_scales(m, x, v, w):
    """sum m |v| and sum (m |x cross v| + I |omega|): the magnitudes whose rounding the
    momentum sums carry."""
    p = m.mass * np.abs(v).sum()
    ell = m.mass * np.linalg.norm(np.cross(x, v), axis=1).sum()
    return p, ell + m.moment_of_inertia * np.linalg.norm(w, axis=1).sum()


def _momentum_drift(name, ice, glass, n_steps=3000):
    """Relative change of P and L over ``n_steps`` steps of scene ``name``, and its energies."""
    m, eff, dt, x, v, w = _scene(name, ice, glass)
    sim = make_simulation(x, v, w, material=m, effects=eff, dt=dt, energy_check_every=100,
                          max_initial_overlap=0.02 * m.radius)
    n = len(x)
    mass, inertia = np.full(n, m.mass), np.full(n, m.moment_of_inertia)
    p0, l0 = linear_momentum(mass, v), angular_momentum(mass, inertia, x, v, w)
    sim.run(n_steps)
    st = sim.state()
    p_scale, l_scale = _momentum_scales(m, st["positions"], st["velocities"], st["omegas"])
    dp = np.abs(linear_momentum(mass, st["velocities"]) - p0).max() / p_scale
    dl = np.abs(angular_momentum(mass, inertia, st["positions"], st["velocities"], st["omegas"])
                - l0).max() / l_scale
    print(f"\n{name}: |dP| = {dp:.2e} sum m|v|, |dL| = {dl:.2e} of its scale after {n_steps} "
          "steps")
    return dp, dl, sim


#: the dissipation channels each scene must really exercise
CHANNELS = {"jkr": ("breaking", "rolling", "sliding", "twisting"),
            "hertz": ("sliding", "damping"), "hertz-normal": ("damping",)}


@pytest.mark.parametrize("name", ["jkr", "hertz-normal"])
def test_momentum_and_angular_momentum_are_conserved_to_round_off(name, ice, glass):
    dp, dl, sim = _momentum_drift(name, ice, glass)
    e = sim.energies()
    for ch in CHANNELS[name]:
        assert e[f"dissipated_{ch}"] > 0.0, ch
    if name == "jkr":
        assert sim.counters["broken"] > 0 and sim.counters["formed"] > 0
    # measured 7e-16 / 2e-15 (JKR) after 3000 steps: a random walk of a few eps per step;
    # 1e-13 leaves a margin of 50, while a torque that does not balance the moment of the pair
    # force (a lever r instead of r - delta/2) would change L by ~delta/r = 1e-3 per contact time
    assert dp < 1e-13
    assert dl < 1e-13


def test_hertz_sliding_conserves_linear_momentum(ice, glass):
    dp, _dl, sim = _momentum_drift("hertz", ice, glass)
    e = sim.energies()
    assert e["dissipated_sliding"] > 0.0 and e["dissipated_damping"] > 0.0
    assert dp < 1e-13          # as above: round-off, margin 50


@pytest.mark.xfail(strict=True, reason=(
    "Hertz-mode tangential torques use the lever r on both grains (-r nc x F_t on i and j), "
    "while the pair forces act (2 r - delta) apart: each sliding contact adds delta nc x F_t "
    "to dL/dt. Measured |dL| = 1.6e-5 of sum(m|x x v| + I|w|) after 3000 steps (64 soft glass "
    "grains, mu = 0.5); the lever r - delta/2 (the contact point) would balance it."))
def test_hertz_sliding_conserves_angular_momentum(ice, glass):
    _dp, dl, _sim = _momentum_drift("hertz", ice, glass)
    assert dl < 1e-13


def _elastic(name, ice, glass):
    """(material, effects, dt, positions, velocities, omegas) of an elastic scene: ``jkr``,
    the bonded tetrahedron with every spring (dt = 0.01 t_c); ``hertz``, the 64-grain glass
    cluster without friction or damping (dt = 2 us = tau/3.4 at its speeds), which flies
    apart: its contacts break (and, run backwards, form again)."""
    if name == "jkr":
        return (ice, Effects(), 0.01 * ice.jkr_time, *_tetrahedron(ice))
    return (glass, Effects.hertz(restitution=None, sliding=False), 2e-6, *_hertz_cluster(glass))


def _elastic_sim(m, eff, dt, x, v, w):
    return make_simulation(x, v, w, material=m, effects=eff, dt=dt, energy_check_every=100,
                           max_initial_overlap=0.02 * m.radius)


@pytest.mark.parametrize("name", ["jkr", "hertz"])
def test_elastic_scheme_is_time_reversible(name, ice, glass):
    m, eff, dt, x0, v0, w0 = _elastic(name, ice, glass)
    sim = _elastic_sim(m, eff, dt, x0, v0, w0)
    n = 2000                                       # JKR: 20 t_c, ~10 oscillation periods
    sim.run(n)
    mid = sim.state()
    assert np.abs(mid["positions"] - x0).max() > 1e-3 * m.radius   # it really moved
    reverse_motion(sim)
    sim.run(n)
    st = sim.state()
    if name == "jkr":                              # bonded: no contact event at all
        e = sim.energies()
        assert all(e[f"dissipated_{ch}"] == 0.0 for ch in
                   ("breaking", "formation", "rolling", "sliding", "twisting", "damping"))
    else:                                          # every broken contact formed again
        assert sim.counters["broken"] > 100 and sim.n_contacts == len(_initial_contacts(m, x0))
    dx = np.abs(st["positions"] - x0).max() / m.radius
    dv = np.abs(st["velocities"] + v0).max() / np.abs(v0).max()
    dw = np.abs(st["omegas"] + w0).max() / np.abs(w0).max()
    print(f"\n{name} back to the start: |dx| = {dx:.2e} r, |dv| = {dv:.2e} v0, |dw| = {dw:.2e} w0")
    # measured 5.0e-15 r (JKR) and 8.7e-16 r (Hertz): the rounding of x (eps |x| ~ 2e-16 of
    # 2 r) over 4000 steps
    assert dx < 1e-13
    # velocities carry the rounding of x over a contact time: eps 2 r / t_c = 4.9e-12 v0 for
    # the JKR bond; measured 2.2e-11 v0 and 4.6e-12 w0 (Hertz 2.6e-13 v0); 1e-9 leaves a
    # margin of 45
    assert dv < 1e-9
    assert dw < 1e-9


def _initial_contacts(m, x):
    from scipy.spatial import cKDTree
    return cKDTree(x).query_pairs(2 * m.radius)


@pytest.mark.parametrize("name,t_end,tol", [("jkr", 500, 0.05), ("hertz", 1000, 0.1)])
def test_elastic_scheme_is_second_order(name, t_end, tol, ice, glass):
    """Position error at a fixed time against dt/32, for dt, dt/2, dt/4 (``t_end`` in steps of
    the coarsest dt)."""
    m, eff, dt, x0, v0, w0 = _elastic(name, ice, glass)
    ref = _elastic_sim(m, eff, dt / 32, x0, v0, w0)
    ref.run(32 * t_end)
    xr = ref.state()["positions"]
    errs = []
    for f in (1, 2, 4):
        s = _elastic_sim(m, eff, dt / f, x0, v0, w0)
        s.run(f * t_end)
        errs.append(np.abs(s.state()["positions"] - xr).max())
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    print(f"\n{name}: position errors {[f'{e / m.radius:.3e} r' for e in errs]}, "
          f"orders {[f'{o:.3f}' for o in orders]}")
    # measured 2.004 and 2.017 (JKR; the reference at dt/32 adds 1/256 of the finest error),
    # 1.971 and 2.034 (Hertz: contacts break, and F ~ delta^(3/2) is not smooth at touching,
    # hence 0.1); a first-order term anywhere (e.g. a pointer update by omega dt instead of
    # the exact rotation) would pull the order towards 1
    for o in orders:
        assert o == pytest.approx(2.0, rel=0, abs=tol)


def _transformed_runs(name, ice, glass, n_steps):
    """The reference run and the same scene rotated, translated, boosted and permuted."""
    m, eff, dt, x, v, w = _scene(name, ice, glass)

    def run(x_, v_, w_, ids=None):
        s = make_simulation(x_, v_, w_, material=m, effects=eff, dt=dt, ids=ids,
                            energy_check_every=100, max_initial_overlap=0.02 * m.radius)
        s.run(n_steps)
        return s.state(), s.energies(), s.time

    ref, e_ref, t = run(x, v, w)
    q = random_rotation(np.random.default_rng(4))
    shift = np.array([7.3, -3.1, 2.2]) * m.radius
    boost = np.array([3.0, -2.0, 1.0]) * np.abs(v).max()
    perm = np.random.default_rng(7).permutation(len(x))
    out = {
        "rotation": (run(x @ q.T, v @ q.T, w @ q.T),
                     (ref["positions"] @ q.T, ref["velocities"] @ q.T, ref["omegas"] @ q.T)),
        "translation": (run(x + shift, v, w),
                        (ref["positions"] + shift, ref["velocities"], ref["omegas"])),
        "boost": (run(x, v + boost, w),
                  (ref["positions"] + boost * t, ref["velocities"] + boost, ref["omegas"])),
        "permutation": (run(x[perm], v[perm], w[perm], ids=perm),
                        (ref["positions"][perm], ref["velocities"][perm], ref["omegas"][perm])),
    }
    return m, v, w, e_ref, out


@pytest.mark.parametrize("name", ["jkr", "hertz"])
def test_results_are_invariant_under_rotation_translation_boost_and_permutation(name, ice, glass):
    m, v, w, e_ref, out = _transformed_runs(name, ice, glass, 1500)
    v_scale, w_scale = np.abs(v).max(), np.abs(w).max()
    # frame-independent energies (the kinetic energy changes under a boost)
    keys = [k for k in e_ref if k.startswith(("dissipated", "stored"))]
    for kind, ((st, e, _t), (x_exp, v_exp, w_exp)) in out.items():
        dx = np.abs(st["positions"] - x_exp).max() / m.radius
        dv = np.abs(st["velocities"] - v_exp).max() / v_scale
        dw = np.abs(st["omegas"] - w_exp).max() / w_scale
        de = max(abs(e[k] - e_ref[k]) for k in keys) / e_ref["scale"]
        print(f"\n{name} {kind}: |dx| {dx:.1e} r, |dv| {dv:.1e} v, |dw| {dw:.1e} w, "
              f"|dE| {de:.1e} of the scale")
        # the transform rounds every coordinate (eps |x| ~ 1e-15 r); the collision amplifies
        # that: measured (JKR, 1500 steps) <= 8.6e-13 r, 4.8e-12 v, 5.1e-13 w, 2.4e-14 E
        # (300 steps: 15x less); 1e-10 keeps a margin of 20 or more, while a frame-dependent
        # term (a torque sign, an absolute velocity in a dashpot) gives O(1) differences
        assert dx < 1e-10, kind
        assert dv < 1e-10, kind
        assert dw < 1e-10, kind
        assert de < 1e-10, kind
