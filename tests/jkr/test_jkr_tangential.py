"""Rolling, sliding and twisting springs with their inelastic limits (docs/physics.md s3, eq. 11),
and the compiled force law against an independent NumPy reference."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from jkr_kernel import Effects, Simulation
from jkr_kernel.tangential import roll_correct, slide_correct


def _spinning_pair(m, omega1, omega2, dt_frac=0.01):
    r = m.radius
    d = 2 * r - 0.999 * m.delta_0                 # at equilibrium: no normal oscillation
    x = np.array([[0.0, 0.0, 0.0], [d, 0.0, 0.0]])
    w = np.array([omega1, omega2], dtype=float)
    return Simulation(x, None, w, m, Effects(), dt=dt_frac * m.jkr_time, energy_check_every=10)


def _run_tracking(sim, axis, n_steps):
    """Run step by step, recording the relative rotation angle about ``axis`` and energies."""
    theta = 0.0
    w_prev = sim.state()["omegas"]
    rows = []

    def cb(s):
        nonlocal theta, w_prev
        w = s._w
        # each drift rotated grain g by omega_(n+1/2) dt = (w_prev + w)/2 dt to O(dt^3)
        theta += 0.5 * s.dt * float(((w_prev[0] - w_prev[1]) + (w[0] - w[1])) @ axis)
        w_prev = w.copy()
        e = s.energies()
        rows.append((theta, e["dissipated_rolling"], e["dissipated_twisting"],
                     e["dissipated_sliding"], e["total"], e["scale"]))
    sim.run(n_steps, callback_every=1, callback=cb)
    return np.array(rows)


def test_rolling_by_90_degrees_dissipates_e_roll(ice):
    # Opposite spins about z (normal to n_c = x): pure rolling, no sliding/twisting. Rolling the
    # contact by 90 degrees (the contact point moves a quarter circle on each grain, relative
    # pointer rotation pi) dissipates E_roll = 6 pi^2 gamma r xi_crit (r grain radius)
    # = 12 pi^2 gamma R xi_crit (R = r/2 reduced), eq. 11. With k_r = 4 F_c/R and
    # xi = R (n1 + n2): D(theta_rel) = k_r R xi_c (theta_rel - xi_c/R), so at theta_rel = pi the
    # expected value is E_roll (1 - xi_c/(pi R)) (the elastic loading phase, 0.5 % here).
    m = ice
    e_roll = m.e_roll
    assert e_roll == pytest.approx(12 * math.pi**2 * m.surface_energy * m.reduced_radius * m.xi_crit,
                                   rel=1e-14, abs=0)
    omega = math.sqrt(50 * e_roll / m.moment_of_inertia)   # rotational energy 50 E_roll
    sim = _spinning_pair(m, (0, 0, omega), (0, 0, -omega))
    rows = _run_tracking(sim, np.array([0.0, 0.0, 1.0]), int(1.2 * math.pi / (2 * omega * sim.dt)))
    th, dr = rows[:, 0], rows[:, 1]
    assert th[-1] > math.pi
    d_at = float(np.interp(math.pi, th, dr))
    expect = e_roll * (1 - m.xi_crit / (math.pi * m.reduced_radius))
    print(f"\nD_roll(90 deg) = {d_at:.6e} J; E_roll = {e_roll:.6e} J (ratio {d_at / e_roll:.5f}); "
          f"with the elastic phase: {expect:.6e} J (ratio {d_at / expect:.6f})")
    # E_roll itself: the elastic loading phase costs xi_c/(pi R) = 0.51 % (measured 0.99486)
    assert d_at == pytest.approx(e_roll, rel=0.01, abs=0)
    # with it: the test's O(dt^2) angle integration only, measured 4.7e-5; 5e-4
    assert d_at == pytest.approx(expect, rel=5e-4, abs=0)
    # nothing else dissipates, the springs stay at their limits, and the total is closed
    assert np.all(rows[:, 2] == 0) and np.all(rows[:, 3] < 1e-6 * e_roll)
    c = sim.contacts()
    xi = m.reduced_radius * np.linalg.norm(c["n1"] + c["n2"], axis=1)
    assert xi.max() <= m.xi_crit * (1 + 1e-9)
    assert np.abs(rows[:, 4] - rows[0, 4]).max() < 1e-5 * rows[:, 5].max()


def test_twisting_limit(ice):
    # Opposite spins about n_c: pure twisting. D(theta) = k_t phi_c (theta_rel - phi_c) after the
    # elastic phase (linear-in-overshoot booking, see _kernel_template.py); 0.02 % tolerance for
    # the angle integration in the test.
    m = ice
    e_t = m.k_twist * m.phi_twist_crit * math.pi
    omega = math.sqrt(50 * e_t / m.moment_of_inertia)
    sim = _spinning_pair(m, (omega, 0, 0), (-omega, 0, 0))
    rows = _run_tracking(sim, np.array([1.0, 0.0, 0.0]), int(1.2 * math.pi / (2 * omega * sim.dt)))
    d_at = float(np.interp(math.pi, rows[:, 0], rows[:, 2]))
    expect = m.k_twist * m.phi_twist_crit * (math.pi - m.phi_twist_crit)
    print(f"\nD_twist(pi) / expected = {d_at / expect:.6f}")
    # the angle integration in the test, measured < 5e-7; 2e-4
    assert d_at == pytest.approx(expect, rel=2e-4, abs=0)
    assert np.all(rows[:, 1] < 1e-6 * expect)
    assert abs(sim.contacts()["twist"][0]) <= m.phi_twist_crit * (1 + 1e-12)
    assert np.abs(rows[:, 4] - rows[0, 4]).max() < 1e-5 * rows[:, 5].max()


def test_sliding_by_co_rotation_stays_at_limit(ice):
    # equal spins: the contact points slide past each other; the spring saturates at the
    # critical sliding displacement (2 - nu) a0/(16 pi) and the total stays closed
    m = ice
    omega = 2e9        # rotational energy ~30x what the sliding spring dissipates in the run
    sim = _spinning_pair(m, (0, 0, omega), (0, 0, omega))
    rows = _run_tracking(sim, np.array([0.0, 0.0, 1.0]), 300)
    c = sim.contacts()
    x = sim.state()["positions"]
    nc = (x[1] - x[0]) / np.linalg.norm(x[1] - x[0])
    w_ = m.radius * (c["n1"][0] - c["n2"][0])
    zeta = w_ - (w_ @ nc) * nc
    # held at the limit each step; the overshoot of one step is cut back (1e-6)
    assert np.linalg.norm(zeta) == pytest.approx(m.xi_slide_crit, rel=1e-6, abs=0)
    assert rows[-1, 3] > 0
    assert np.abs(rows[:, 4] - rows[0, 4]).max() < 1e-5 * rows[:, 5].max()


def test_pointer_corrections_are_exact_on_the_sphere():
    rng = np.random.default_rng(3)
    for _ in range(200):
        nc = rng.normal(size=3)
        nc /= np.linalg.norm(nc)
        n1 = nc + rng.normal(scale=0.05, size=3)
        n1 /= np.linalg.norm(n1)
        n2 = -nc + rng.normal(scale=0.05, size=3)
        n2 /= np.linalg.norm(n2)
        kappa = rng.uniform(0.1, 0.99)
        a, b = (np.array(q) for q in slide_correct(tuple(n1), tuple(n2), tuple(nc), kappa))
        assert np.linalg.norm(a) == pytest.approx(1, abs=1e-15)
        assert np.linalg.norm(b) == pytest.approx(1, abs=1e-15)
        perp = lambda q: q - (q @ nc) * nc  # noqa: E731
        # sliding displacement scaled exactly; tangential rolling part untouched
        assert np.allclose(perp(a - b), kappa * perp(n1 - n2), atol=1e-15)
        assert np.allclose(perp(a + b), perp(n1 + n2), atol=1e-15)
        lam = rng.uniform(0.1, 0.99)
        a, b = (np.array(q) for q in roll_correct(tuple(n1), tuple(n2), lam))
        assert np.linalg.norm(a) == pytest.approx(1, abs=1e-15)
        assert np.allclose(a + b, lam * (n1 + n2), atol=1e-15)


# --------------------------------------------------------------------------- reference
def _reference_pair(m, xi, xj, n1, n2, phi):
    """Independent NumPy/SciPy evaluation of the JKR + spring force law for one contact.
    Returns force on i, torque on i, torque on j."""
    r, red = m.radius, m.reduced_radius
    dvec = xj - xi
    # distance as sqrt(dx^2 + dy^2 + dz^2), like the kernel: the compression 2 r - d carries a
    # cancellation of ~2r/delta = 200, so a 1-ulp difference in d (np.linalg.norm scales and sums
    # differently) would already show up as ~1e-12 near the zero of the normal force. The test is
    # about the force law, not about the rounding of the input geometry. Likewise n_c as
    # dvec * (1/d): zeta = w - (w.n_c) n_c cancels |w|/|zeta| ~ 1e3, so 1 ulp in n_c is ~1e-13.
    dist = math.sqrt(dvec[0] ** 2 + dvec[1] ** 2 + dvec[2] ** 2)
    nc = dvec * (1.0 / dist)
    dd = (2 * r - dist) / m.delta_0
    yc = 6 ** (-1 / 3)
    y = brentq(lambda y: 3 * y**4 - 2 * y - dd, yc, max(2.0, (abs(dd) + 2) ** 0.25 + 1),
               xtol=1e-300, rtol=1e-15, maxiter=500)
    y -= (3 * y**4 - 2 * y - dd) / (12 * y**3 - 2)   # one Newton polish to full precision
    fn = 4 * m.f_c * (y**6 - y**3)                 # eq. 8, positive repulsive
    w = r * (n1 - n2)                              # sliding (Wada 2007)
    zeta = w - (w @ nc) * nc
    xi_r = red * (n1 + n2)                         # rolling
    f_terms = [fn * nc, m.k_slide * (w @ nc) / dist * zeta]
    ti_terms = [-m.k_slide * r * np.cross(n1, zeta), -m.k_roll * red * np.cross(n1, xi_r),
                -m.k_twist * phi * nc]
    tj_terms = [m.k_slide * r * np.cross(n2, zeta), -m.k_roll * red * np.cross(n2, xi_r),
                m.k_twist * phi * nc]
    scale = lambda ts: sum(np.linalg.norm(t) for t in ts)  # noqa: E731
    return ((-sum(f_terms), scale(f_terms)), (sum(ti_terms), scale(ti_terms)),
            (sum(tj_terms), scale(tj_terms)))


def test_compiled_force_law_matches_numpy_reference(ice):
    # 200 random contacts (compression -0.8 delta_c .. 4 delta_0, random pointer tilts and twist
    # below the limits, so no correction fires): forces and torques agree to 1e-12 relative.
    # "Relative" is |got - want| over the sum of the magnitudes of the terms that make up the
    # vector (normal + sliding force; sliding + rolling + twisting torque): where the terms
    # cancel, a per-vector relative error would only measure that cancellation.
    m = ice
    rng = np.random.default_rng(7)
    n_c = 200
    r = m.radius
    pos = []
    deltas = rng.uniform(-0.8 * m.delta_c, 4 * m.delta_0, n_c)
    for k in range(n_c):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        base = np.array([10 * r * k, 0.0, 0.0])
        pos += [base, base + (2 * r - deltas[k]) * u]
    x = np.array(pos)
    sim = Simulation(x, None, None, m, Effects(), dt=0.01 * m.jkr_time,
                     contact_tolerance=m.delta_c / (2 * r), max_initial_overlap=5 * m.delta_0)
    assert sim.n_contacts == n_c
    lay = sim.layout
    pf, pint = sim._contact_state, sim._contact_pairs
    refs = []
    for p in range(n_c):
        i, j = pint[p, 0], pint[p, 1]
        nc = (x[j] - x[i]) / np.linalg.norm(x[j] - x[i])
        def tilt(v, s):
            q = rng.normal(size=3)
            q -= (q @ v) * v
            out = v + s * q / np.linalg.norm(q)
            return out / np.linalg.norm(out)
        n1 = tilt(nc, rng.uniform(0.2, 0.5) * m.xi_slide_crit / (2 * r))
        n2 = tilt(-nc, rng.uniform(0.2, 0.5) * m.xi_slide_crit / (2 * r))
        phi = rng.uniform(-0.5, 0.5) * m.phi_twist_crit
        pf[p, lay["N1"]:lay["N1"] + 3] = n1
        pf[p, lay["N2"]:lay["N2"] + 3] = n2
        pf[p, lay["PHI"]] = phi
        refs.append((i, j, _reference_pair(m, x[i], x[j], n1, n2, phi)))
    sim.evaluate_forces()
    e = sim.energies()
    assert e["dissipated_sliding"] == 0 and e["dissipated_rolling"] == 0
    st = sim.state()
    worst = 0.0
    for i, j, ((fi, sf), (ti, sti), (tj, stj)) in refs:
        for got, want, sc in ((st["forces"][i], fi, sf), (st["forces"][j], -fi, sf),
                              (st["torques"][i], ti, sti), (st["torques"][j], tj, stj)):
            err = np.linalg.norm(got - want) / sc
            worst = max(worst, err)
    print(f"\nworst relative deviation compiled vs reference: {worst:.2e}")
    assert worst < 1e-12


def test_static_corrections_book_linear_overshoot(ice):
    # a contact whose sliding spring is stretched beyond the limit: one evaluation resets it to
    # the limit and books k_s xi_c (|zeta| - xi_c) (rolling spring zero -> nothing else changes)
    m = ice
    r = m.radius
    x = np.array([[0.0, 0.0, 0.0], [2 * r - m.delta_0, 0.0, 0.0]])
    sim = Simulation(x, None, None, m, Effects(), dt=0.01 * m.jkr_time)
    lay = sim.layout
    t = 3.0 * m.xi_slide_crit / (2 * r)              # |zeta| = 3 xi_c, antisymmetric tilt
    n1 = np.array([math.cos(t), math.sin(t), 0.0])
    n2 = np.array([-math.cos(t), math.sin(t) * -1.0, 0.0])
    # n1 - n2 = 2 (cos t, sin t, 0): zeta = 2 r sin t; n1 + n2 = 0 (no rolling)
    sim._contact_state[0, lay["N1"]:lay["N1"] + 3] = n1
    sim._contact_state[0, lay["N2"]:lay["N2"] + 3] = n2
    z0 = 2 * r * math.sin(t)
    sim.evaluate_forces()
    c = sim.contacts()
    wv = r * (c["n1"][0] - c["n2"][0])
    z1 = np.linalg.norm(wv - wv[0] * np.array([1.0, 0, 0]))
    assert z1 == pytest.approx(m.xi_slide_crit, rel=1e-12, abs=0)
    d = sim.energies()["dissipated_sliding"]
    assert d == pytest.approx(m.k_slide * m.xi_slide_crit * (z0 - m.xi_slide_crit), rel=1e-10, abs=0)
