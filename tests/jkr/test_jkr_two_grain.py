"""Two-grain head-on collisions and relaxation (docs/physics.md s3, Wada et al. 2007).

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

from scipy.integrate import quad


def _well_integral(y_from: float, y_to: float) -> float:
    """U(y_to) - U(y_from) in F_c delta_0, by quadrature of F d(delta) along the JKR branch.

    Independent of the kernel's closed-form U: eq. 8 F/F_c = 4 (y^6 - y^3) and eq. 9
    delta/delta_0 = 3 y^4 - 2 y (y = sqrt(a/a0)) give d(delta) = delta_0 (12 y^3 - 2) dy.
    """
    val, err = quad(lambda y: 4.0 * (y**6 - y**3) * (12.0 * y**3 - 2.0), y_from, y_to,
                    epsabs=0.0, epsrel=1e-13)
    assert err < 1e-12
    return val


Y_C = 6.0 ** (-1.0 / 3.0)               # pull-off edge (d delta/dy = 0)
Y_TOUCH = (2.0 / 3.0) ** (1.0 / 3.0)    # delta = 0
D_C = -(3 * Y_C**4 - 2 * Y_C)           # delta_c / delta_0
#: U(-delta_c) - U(0) = 0.935503 F_c delta_c (quadrature)
CYCLE_LOSS = _well_integral(Y_TOUCH, Y_C) / D_C
#: U(-delta_c) - U(delta_0) = 1.542585 F_c delta_c, eq. 10's E_break (quadrature)
WELL_DEPTH = _well_integral(1.0, Y_C) / D_C
#: U(0) - U(delta_0) = 0.501136 F_c delta_0 (quadrature)
TOUCH_TO_REST = _well_integral(1.0, Y_TOUCH)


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
    # the residual is the O(dt) formation step (contact seen at delta >= 0): measured +0.23 %
    # (ice) and -0.03 % (silicate) at dt = 0.01 t_c, bisection resolution 7e-5; 0.5 %: margin 2
    assert v_stick == pytest.approx(v_model, rel=5e-3, abs=0)
    # the model's energies against the quadrature of F d(delta) (closed forms agree to 1e-12)
    assert m.e_cycle == pytest.approx(CYCLE_LOSS * m.f_c * m.delta_c, rel=1e-12, abs=0)
    # eq. 10 rounds the well depth 1.54259 to 1.54 (1.7e-3 low)
    assert m.e_break == pytest.approx(WELL_DEPTH * m.f_c * m.delta_c, rel=2e-3, abs=0)
    # (v_stick / v_eq10)^2 = (U(-dc) - U(0)) / E_break: twice the 0.5 % of v_stick
    assert (v_stick / v_eq10) ** 2 == pytest.approx(CYCLE_LOSS / 1.54, rel=1e-2, abs=0)
    # rebound above the threshold follows sqrt(v^2 - v_stick^2): measured within 0.26 % (ice
    # and silicate, v = 1.2-3 v_stick; breaking is seen up to one step late); 0.6 %: margin 2.3
    for f in (1.2, 1.5, 2.0, 3.0):
        v = f * v_stick
        stuck, v_out, sim = head_on(m, v)
        assert not stuck
        expect = math.sqrt(v * v - v_stick * v_stick)
        print(f"  v = {v:.3f}: v_out = {v_out:.4f}, sqrt(v^2 - v_s^2) = {expect:.4f}")
        assert v_out == pytest.approx(expect, rel=6e-3, abs=0)
        # the energy booked as breaking + formation is the kinetic energy lost; the total is
        # closed to velocity Verlet's O(dt^2) error, a fraction of the collision's energy
        # K0 = m* v^2 / 2 (not of the loss, which is 9x smaller at 3 v_stick): measured
        # 5e-5 to 1.3e-4 K0 at dt = 0.01 t_c (1.1e-3 of the loss at 3 v_stick, 3.5e-4 at
        # dt = 0.005 t_c); 3e-4 K0: margin 2.3
        e = sim.energies()
        lost = 0.5 * m.reduced_mass * (v * v - v_out * v_out)
        k0 = 0.5 * m.reduced_mass * v * v
        assert e["dissipated_breaking"] + e["dissipated_formation"] == pytest.approx(
            lost, rel=0, abs=3e-4 * k0)
        # breaking is seen at the first step beyond -delta_c (O(dt)): measured within 1.2 %
        assert e["dissipated_breaking"] == pytest.approx(m.e_cycle, rel=0.02, abs=0)


def test_full_effect_kernel_gives_same_head_on_result(ice, head_on):
    # head-on: no tangential displacement, so the full kernel must reproduce the normal-only one
    v = 7.0
    _s1, v1, _ = head_on(ice, v)
    _s2, v2, sim = head_on(ice, v, effects=Effects())
    assert v1 == pytest.approx(v2, rel=1e-12, abs=0)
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
    assert delta == pytest.approx(m.delta_0, rel=1e-6, abs=0)
    assert a == pytest.approx(m.a0, rel=1e-6, abs=0)
    assert abs(jkr_force(delta, m.f_c, m.delta_0)) < 1e-5 * m.f_c
    # the released well energy U(0) - U(delta_0) = 0.501136 F_c delta_0 (quadrature, above)
    # went into damping, less velocity Verlet's energy error (1e-4 of the scale, below)
    e = sim.energies()
    assert e["dissipated_damping"] == pytest.approx(TOUCH_TO_REST * m.f_c * m.delta_0,
                                                    rel=1e-4, abs=0)
    # bookkeeping: velocity Verlet's energy error is ~(omega dt)^2/8 of the oscillation energy,
    # omega t_c = 1.41 for the normal mode -> ~2.5e-5 at dt = 0.01 t_c; tolerance 1e-4
    assert abs(e["total"] - sim.history[0]["total"]) < 1e-4 * e["scale"]
