"""Two-grain head-on collisions and relaxation (PHYSICS.md s3, Wada et al. 2007).

Energy balance of the model. A contact is made at touching (delta = 0) and broken at
delta = -delta_c; without damping the approach and the compression are conservative, so a head-on
collision loses exactly U(-delta_c) - U(0) = 0.9355 F_c delta_c of relative kinetic energy
(``Material.e_cycle``; Seizinger's DustSimulation prints the same "sticking velocity"). The pair
sticks when (1/2) m* v^2 < e_cycle. Note: eq. 10's E_break = 1.54 F_c delta_c is the depth of the
well measured from delta_0 (the energy to separate a *resting* contact); taking it as the head-on
threshold overestimates v_stick by 1/sqrt(0.6064) = 1.28 (7.64 m/s instead of 5.95 m/s for
0.1 um ice). Both numbers are asserted below.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from jkr_kernel import Effects, Simulation
from jkr_kernel.contact_jkr import jkr_contact_radius, jkr_force


def _bisect_threshold(head_on, m, lo, hi, iters=13):
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        stuck, _v, _s = head_on(m, mid)
        if stuck:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("name", ["ice", "silicate"])
def test_sticking_threshold_and_rebound(name, request, head_on):
    m = request.getfixturevalue(name)
    v_model = math.sqrt(2.0 * m.e_cycle / m.reduced_mass)     # (1/2) m* v^2 = U(-dc) - U(0)
    v_eq10 = math.sqrt(2.0 * m.e_break / m.reduced_mass)      # (1/2) m* v^2 = 1.54 F_c delta_c
    v_stick = _bisect_threshold(head_on, m, 0.7 * v_model, 1.3 * v_model)
    print(f"\n{name}: v_stick = {v_stick:.4f} m/s; energy balance with U(-dc)-U(0): "
          f"{v_model:.4f} m/s (ratio {v_stick / v_model:.4f}); with eq. 10 E_break: {v_eq10:.4f} m/s")
    # 5 % (brief); the residual is the O(dt) formation step (contact seen at delta >= 0)
    assert v_stick == pytest.approx(v_model, rel=0.05)
    assert (v_stick / v_eq10) ** 2 == pytest.approx(0.9355 / 1.54, rel=0.05)
    # rebound above the threshold follows sqrt(v^2 - v_stick^2) (5 %)
    for f in (1.2, 1.5, 2.0, 3.0):
        v = f * v_stick
        stuck, v_out, sim = head_on(m, v)
        assert not stuck
        expect = math.sqrt(v * v - v_stick * v_stick)
        print(f"  v = {v:.3f}: v_out = {v_out:.4f}, sqrt(v^2 - v_s^2) = {expect:.4f}")
        assert v_out == pytest.approx(expect, rel=0.05)
        # the energy booked as breaking + formation is the kinetic energy lost (1e-3: the
        # total is closed to O(dt^2); the formation term is part of the loss)
        e = sim.energies()
        lost = 0.5 * m.reduced_mass * (v * v - v_out * v_out)
        assert e["dissipated_breaking"] + e["dissipated_formation"] == pytest.approx(lost, rel=1e-3)
        assert e["dissipated_breaking"] == pytest.approx(m.e_cycle, rel=0.02)


def test_full_effect_kernel_gives_same_head_on_result(ice, head_on):
    # head-on: no tangential displacement, so the full kernel must reproduce the normal-only one
    v = 7.0
    _s1, v1, _ = head_on(ice, v)
    _s2, v2, sim = head_on(ice, v, effects=Effects())
    assert v1 == pytest.approx(v2, rel=1e-12)
    assert sim.energies()["dissipated_rolling"] == 0.0


@pytest.mark.parametrize("name", ["ice", "silicate"])
def test_pair_at_rest_relaxes_to_equilibrium(name, request):
    m = request.getfixturevalue(name)
    r = m.radius
    x = np.array([[0.0, 0.0, 0.0], [2 * r, 0.0, 0.0]])          # touching, at rest
    sim = Simulation(x, None, None, m, Effects(normal_damping=0.5), dt=0.01 * m.jkr_time)
    sim.run(int(200 / 0.01))                                     # 200 t_c >> damping time
    st = sim.state()
    d = np.linalg.norm(st["positions"][1] - st["positions"][0])
    delta = 2 * r - d
    a = jkr_contact_radius(delta, m.a0, m.delta_0)
    print(f"\n{name}: delta/delta0 = {delta / m.delta_0:.9f}, a/a0 = {a / m.a0:.9f}")
    # equilibrium is the zero-force point F(delta_0) = 0 with a = a0 (eq. 8 at x = 1)
    assert delta == pytest.approx(m.delta_0, rel=1e-6)
    assert a == pytest.approx(m.a0, rel=1e-6)
    assert abs(jkr_force(delta, m.f_c, m.delta_0)) < 1e-5 * m.f_c
    # the released well energy U(0) - U(delta_0) = 0.5006 F_c delta_0 went into damping
    e = sim.energies()
    assert e["dissipated_damping"] == pytest.approx(0.5006 * m.f_c * m.delta_0, rel=1e-3)
    # bookkeeping: velocity Verlet's energy error is ~(omega dt)^2/8 of the oscillation energy,
    # omega t_c = 1.41 for the normal mode -> ~2.5e-5 at dt = 0.01 t_c; tolerance 1e-4
    assert abs(e["total"] - sim.history[0]["total"]) < 1e-4 * e["scale"]
