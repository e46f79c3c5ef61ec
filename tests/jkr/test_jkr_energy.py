"""Energy conservation and bookkeeping closure; instability detection."""
from __future__ import annotations

import numpy as np
import pytest

from jkr_kernel import Effects, NumericalInstabilityError, Simulation
from jkr_kernel import aggregates as A


def _tetrahedron(m, squeeze=0.5):
    e = 2 * m.radius - squeeze * m.delta_0
    return np.array([[0, 0, 0], [e, 0, 0], [e / 2, e * np.sqrt(3) / 2, 0],
                     [e / 2, e * np.sqrt(3) / 6, e * np.sqrt(2 / 3)]])


def test_energy_conserved_without_inelastic_events(ice):
    # 4 bonded grains, all springs on, no damping, random small velocities/spins: nothing reaches
    # a limit (asserted: every dissipation channel stays exactly 0). Over 1e5 steps at
    # dt = 0.002 t_c the total energy stays within 1e-6 of the energy scale (sum of |terms|,
    # dominated by the bond energies). The error is velocity Verlet's bounded O(dt^2)
    # oscillation: 2.0e-5, 5.0e-6, 8.0e-7 at dt/t_c = 0.01, 0.005, 0.002 (measured).
    m = ice
    rng = np.random.default_rng(0)
    v = rng.normal(size=(4, 3)) * 0.05
    v -= v.mean(axis=0)
    w = rng.normal(size=(4, 3)) * 3e6
    sim = Simulation(_tetrahedron(m), v, w, m, Effects(), dt=0.002 * m.jkr_time,
                     energy_check_every=100)
    sim.run(100_000)
    h = sim.energy_history()
    for ch in ("breaking", "formation", "rolling", "sliding", "twisting", "damping"):
        assert np.all(h[f"dissipated_{ch}"] == 0.0), ch
    dev = np.abs(h["total"] - h["total"][0]).max()
    scale = h["scale"].max()
    k_osc = h["kinetic"].max()
    print(f"\nmax |E - E0| = {dev / scale:.2e} of the energy scale, {dev / k_osc:.2e} of the "
          f"largest kinetic energy")
    assert dev <= 1e-6 * scale
    # momentum is conserved to round-off (each contact's force is stored once and applied with
    # opposite signs); 1e5 steps of round-off in v += dt F/(2m) leave ~1e-13 of |v|
    p = sim.state()["velocities"].sum(axis=0)
    assert np.abs(p).max() < 1e-11 * np.abs(v).max()


@pytest.mark.parametrize("damping", [None, 0.3])
def test_bookkeeping_closes_with_inelastic_events(ice, damping):
    # two 60-grain BPCA aggregates at 20 m/s, all channels active (breaking, rolling, sliding,
    # twisting, and damping in the second case) at the recommended dt = 0.02 t_c: kinetic +
    # stored + dissipated stays constant to <= 1e-4 of the energy scale (measured 5.5e-6 and
    # 7.7e-6; second order in dt).
    m = ice
    a = A.bpca(60, m.radius, seed=1)
    b = A.bpca(60, m.radius, seed=2)
    c = A.collision_setup(a, b, m.radius, 20.0, seed=3)
    sim = Simulation(c.positions, c.velocities, c.omegas, m, Effects(normal_damping=damping),
                     dt=0.02 * m.jkr_time, energy_check_every=50)
    sim.run(3000)
    h = sim.energy_history()
    dev = np.abs(h["total"] - h["total"][0]).max() / h["scale"].max()
    e = sim.energies()
    k0 = h["kinetic"][0]
    frac = {ch: e[f"dissipated_{ch}"] / k0 for ch in
            ("breaking", "formation", "rolling", "sliding", "twisting", "damping")}
    print(f"\ndamping={damping}: closure {dev:.2e}; dissipated / K0: "
          + ", ".join(f"{k} {v:.4f}" for k, v in frac.items()) + f"; {sim.counters}")
    assert dev <= 1e-4
    for ch in ("rolling", "sliding", "twisting"):
        assert frac[ch] > 1e-3
    if damping:
        assert frac["damping"] > 1e-2
    else:
        assert frac["breaking"] > 1e-3 and sim.counters["broken"] > 0


def test_nan_is_caught_at_its_step_with_grain_ids(ice):
    m = ice
    x = _tetrahedron(m)
    sim = Simulation(x, None, None, m, Effects(), dt=0.01 * m.jkr_time, ids=[100, 101, 102, 103])
    sim.run(5)
    sim._v[3, 1] = np.nan                          # corrupt the state behind the API's back
    with pytest.raises(NumericalInstabilityError) as err:
        sim.run(10)
    assert err.value.reason == "nan"
    assert err.value.step == 6
    assert err.value.grain_ids[0] == 103
    assert set(err.value.grain_ids[1:]) == {100, 101, 102}      # its contact partners
    assert "step 6" in str(err.value)


def test_absurd_time_step_is_stopped(ice):
    # with allow_large_dt a 100x too large step is accepted, and the run must stop with an error
    # (interpenetration, NaN or an energy jump), naming step and grains
    m = ice
    a = A.bpca(30, m.radius, seed=4)
    b = A.bpca(30, m.radius, seed=5)
    c = A.collision_setup(a, b, m.radius, 30.0, seed=6)
    sim = Simulation(c.positions, c.velocities, c.omegas, m, Effects(), dt=10 * m.jkr_time,
                     allow_large_dt=True, energy_check_every=5)
    with pytest.raises(NumericalInstabilityError) as err:
        sim.run(5000)
    assert err.value.step > 0 and len(err.value.grain_ids) > 0
    assert err.value.reason in ("nan", "overlap", "energy_jump")
