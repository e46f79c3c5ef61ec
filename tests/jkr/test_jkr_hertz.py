"""Hertz mode (gamma = 0): eq. 4 normal force, LIGGGHTS restitution damping, Coulomb friction."""
from __future__ import annotations

import math

import numpy as np
import pytest

from jkr_kernel import Effects, Material, Simulation, hertz_contact_time, max_dt, recommended_dt
from kernel_scenes import make_simulation



def _pair(m, v, eff, frac=1.0, b=0.0):
    r = m.radius
    x = np.array([[-r - 1e-6, 0, 0], [r + 1e-6, b, 0]])
    vel = np.array([[v / 2, 0, 0], [-v / 2, 0, 0]])
    dt = recommended_dt(m, eff, v) * frac
    return Simulation(x, vel, None, m, eff, dt=dt, energy_check_every=20)


@pytest.mark.parametrize("e", [0.9, 0.5, 0.2])
def test_restitution_reproduced(glass, e):
    # LIGGGHTS damping gives e independent of speed; at dt = tau/50 within 1 % (the dashpot uses
    # the velocity extrapolated to the force time, so the remaining error is O(dt^2))
    for v in (0.1, 1.0):
        sim = _pair(glass, v, Effects.hertz(restitution=e, friction=0.5))
        tau = hertz_contact_time(glass, v)
        sim.run(int(4 * tau / sim.dt))
        st = sim.state()["velocities"]
        e_meas = (st[1, 0] - st[0, 0]) / v
        assert sim.n_contacts == 0
        # documented (jkr_kernel/README.md, "Damping"): within 1 % at tau/50
        assert e_meas == pytest.approx(e, rel=0.01, abs=0), (v, e_meas)


def test_hertz_force_is_eq4(glass):
    m = glass
    r = m.radius
    delta = 1e-5
    x = np.array([[0.0, 0, 0], [2 * r - delta, 0, 0]])
    sim = Simulation(x, None, None, m, Effects.hertz(), dt=1e-7, max_initial_overlap=2 * delta)
    f = sim.state()["forces"]
    expect = 4 / 3 * m.e_star * math.sqrt(m.reduced_radius) * delta**1.5
    assert -f[0, 0] == pytest.approx(expect, rel=1e-12, abs=0)
    assert f[1, 0] == pytest.approx(expect, rel=1e-12, abs=0)


def test_hertz_elastic_energy_and_friction_bookkeeping(glass):
    # no damping, no friction: elastic rebound with e = 1 and energy closed to O(dt^2)
    sim = _pair(glass, 1.0, Effects.hertz(restitution=None, sliding=False), frac=0.5)
    sim.run(int(4 * hertz_contact_time(glass, 1.0) / sim.dt))
    st = sim.state()["velocities"]
    # velocity Verlet returns the elastic rebound to O(dt^2) after the contact: 1e-4
    assert (st[1, 0] - st[0, 0]) == pytest.approx(1.0, rel=1e-4, abs=0)
    # during the contact velocity Verlet's energy error is ~(omega dt)^2/8 ~ 1.2e-4 at tau/100
    # (larger than for JKR: F'' ~ delta^(-1/2) at touching); after the contact the total is back
    # to within 1e-4
    h = sim.energy_history()
    assert np.abs(h["total"] - h["total"][0]).max() < 5e-4 * h["scale"].max()
    assert abs(h["total"][-1] - h["total"][0]) < 1e-4 * h["scale"].max()
    # oblique impact with friction: sliding dissipation appears; total closed to 1 % (the
    # Hertz tangential spring k_t = 8 G* sqrt(R delta) changes with delta, so it is not a
    # potential and the closure is only approximate, as in LIGGGHTS)
    sim = _pair(glass, 1.0, Effects.hertz(restitution=0.7, friction=0.3), b=1.0 * glass.radius)
    sim.run(int(4 * hertz_contact_time(glass, 1.0) / sim.dt))
    e = sim.energies()
    assert e["dissipated_sliding"] > 0 and e["dissipated_damping"] > 0
    h = sim.energy_history()
    assert np.abs(h["total"] - h["total"][0]).max() < 1e-2 * h["scale"].max()


def test_hertz_time_step_rule(glass):
    eff = Effects.hertz()
    tau = hertz_contact_time(glass, 2.0)
    # eq. 1 against the simulated duration of an elastic head-on contact at 2 m/s, counted in
    # steps of tau/400: the exact Hertz prefactor is 2.868 (eq. 1 rounds it to 2.87, +0.07 %),
    # and counting whole steps resolves 0.25 %; 4e-3 leaves a margin of 1.3 over their sum
    r = glass.radius
    sim = make_simulation([[-r - 1e-6, 0, 0], [r + 1e-6, 0, 0]], [[1.0, 0, 0], [-1.0, 0, 0]],
                          material=glass, effects=Effects.hertz(restitution=None, sliding=False),
                          dt=tau / 400, energy_check_every=100)
    steps_in_contact = 0

    def count(s):
        nonlocal steps_in_contact
        steps_in_contact += s.n_contacts > 0

    sim.run(int(1.5 * 400 + 400 * 2e-6 / (2.0 * tau)), callback_every=1, callback=count)
    print(f"\ncontact {steps_in_contact} steps = {steps_in_contact * sim.dt / tau:.5f} tau")
    assert sim.n_contacts == 0 and steps_in_contact > 0
    # measured 399 steps = 0.9975 tau (2.868/2.87 = 0.9993)
    assert steps_in_contact * sim.dt == pytest.approx(tau * 2.868 / 2.87, rel=4e-3, abs=0)
    # the documented rule: dt <= tau/20 at the reference speed
    assert max_dt(glass, eff, 2.0) == pytest.approx(tau / 20, rel=1e-12, abs=0)
