"""JKR normal law (docs/physics.md s3, eqs. 6, 8, 9, 10): solver, force-energy consistency, limits."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from jkr_kernel import Material
from jkr_kernel.contact_jkr import (D_CRIT, Y_CRIT, hertz_energy, hertz_force, jkr_contact_radius,
                                    jkr_energy, jkr_force, jkr_y, jkr_y_warm)
from jkr_kernel.material import CYCLE_LOSS_FC_DC, WELL_DEPTH_FC_DC


def test_contact_radius_solves_eq9_on_stable_branch():
    # residual of eq. 9, delta/delta0 = 3 x^2 - 2 x^(1/2) with x = y^2, at machine precision
    # (|residual| <= 8 eps * max(1, |d|)); and y stays on the stable branch y >= 6^(-1/3).
    d = np.concatenate([np.linspace(-D_CRIT, 5, 4001), np.geomspace(5, 1e9, 200)])
    for dd in d:
        y = jkr_y(dd)
        assert y >= Y_CRIT
        res = 3 * y**4 - 2 * y - dd
        assert abs(res) <= 8 * np.finfo(float).eps * max(1.0, abs(dd), 3 * y**4), (dd, y, res)
    ys = np.array([jkr_y(dd) for dd in d])
    assert np.all(np.diff(ys) >= 0)          # a(delta) increases monotonically


def test_pull_off_edge():
    # at delta = -delta_c exactly: a = a0 (1/6)^(2/3) (the fold, d(delta)/da = 0)
    assert jkr_y(-D_CRIT) == pytest.approx(Y_CRIT, rel=1e-15, abs=0)
    assert (jkr_y(-D_CRIT) ** 2) == pytest.approx((1 / 6) ** (2 / 3), rel=1e-14, abs=0)
    # just inside the edge the root is close to the fold value: y - y_c ~ sqrt(2 (d + d_c)/f'').
    # Tolerance 3 %: the cubic Taylor term contributes ~1.2 (y - y_c) relative (1.6 % at
    # eps = 1e-3), and at eps = 1e-14 the ulp of d (1.1e-16) makes eps itself uncertain by 1 %.
    for eps in (1e-14, 1e-10, 1e-6, 1e-3):
        y = jkr_y(-D_CRIT + eps)
        assert y > Y_CRIT
        approx = Y_CRIT + math.sqrt(2 * eps / (36 * Y_CRIT**2))
        assert abs((y - Y_CRIT) / (approx - Y_CRIT) - 1.0) < 0.03, eps
    # below the edge (only transiently, in the step a contact breaks) it is clamped
    assert jkr_y(-D_CRIT - 0.1) == Y_CRIT


def test_warm_start_equals_cold_solve():
    # the time-stepping warm start must give the same root to ~1 ulp
    @njit
    def both(d, y0):
        out = np.empty((d.shape[0], 2))
        for k in range(d.shape[0]):
            out[k, 0] = jkr_y(d[k])
            out[k, 1] = jkr_y_warm(d[k], y0[k])
        return out

    rng = np.random.default_rng(1)
    d = rng.uniform(-D_CRIT, 20, 20000)
    y0 = np.array([jkr_y(q) for q in d + rng.normal(0, 0.05, d.size)])
    out = both(d, y0)
    assert np.max(np.abs(out[:, 0] - out[:, 1]) / out[:, 0]) < 1e-15 * 4


@pytest.mark.parametrize("name", ["ice", "silicate"])
def test_force_is_derivative_of_energy(name, request):
    # F = dU/d(delta) (= -dU/d(distance)) by central differences, h = 1e-6 delta_0.
    # Truncation error ~ h^2 U''' ~ 1e-12 F_c; round-off ~ eps U / h, with U up to ~60 F_c
    # delta_0 at 10 delta_0, i.e. ~1e-8 (F_c + |F|); tolerance 1e-7 (F_c + |F|). Points stop
    # 0.005 delta_0 short of the fold where U''' blows up.
    m = request.getfixturevalue(name)
    fc, d0 = m.f_c, m.delta_0
    h = 1e-6 * d0
    for delta in np.linspace(-0.82 * d0, 10 * d0, 301):
        fd = (jkr_energy(delta + h, fc, d0) - jkr_energy(delta - h, fc, d0)) / (2 * h)
        f = jkr_force(delta, fc, d0)
        assert abs(fd - f) < 1e-7 * (fc + abs(f)), delta / d0


def test_equilibrium_and_constants(ice):
    fc, d0 = ice.f_c, ice.delta_0
    # zero force at delta_0 with a = a0 (eq. 8 at x = 1)
    assert abs(jkr_force(d0, fc, d0)) < 1e-14 * fc
    assert jkr_contact_radius(d0, ice.a0, d0) == pytest.approx(ice.a0, rel=1e-14, abs=0)
    # touching: F(0) = 4 (x^3 - x^1.5) F_c with x = (2/3)^(2/3) -> -8/9 F_c, and U(0) = 0
    assert jkr_force(0.0, fc, d0) == pytest.approx(-8 / 9 * fc, rel=1e-13, abs=0)
    assert abs(jkr_energy(0.0, fc, d0)) < 1e-15 * fc * d0
    # maximum pull-off force is F_c (at x = (1/4)^(2/3)); the displacement-controlled break is at
    # delta_c = 0.8255 delta_0 (docs/physics.md: 0.825) with F = -5/9 F_c
    ds = np.linspace(-D_CRIT * d0, 0, 20001)
    fmin = min(jkr_force(q, fc, d0) for q in ds)
    # sampled on a grid of 20001 points: the minimum is missed by O(grid step^2) ~ 1e-8
    assert fmin == pytest.approx(-fc, rel=1e-6, abs=0)
    assert ice.delta_c / d0 == pytest.approx(0.8255, abs=1e-4)
    # eq. 10: E_break = 1.54 F_c delta_c is the well depth U(-delta_c) - U(delta_0) = 1.5426
    well = jkr_energy(-ice.delta_c, fc, d0) - jkr_energy(d0, fc, d0)
    assert well / (fc * ice.delta_c) == pytest.approx(WELL_DEPTH_FC_DC, rel=1e-12, abs=0)
    assert WELL_DEPTH_FC_DC == pytest.approx(1.54, rel=2e-3, abs=0)  # eq. 10 rounds 1.5426
    # a contact made at touching and broken at -delta_c costs U(-delta_c) - U(0) = 0.9355 F_c delta_c
    cyc = jkr_energy(-ice.delta_c, fc, d0) - jkr_energy(0.0, fc, d0)
    assert cyc / (fc * ice.delta_c) == pytest.approx(CYCLE_LOSS_FC_DC, rel=1e-12, abs=0)
    assert CYCLE_LOSS_FC_DC == pytest.approx(0.9355, abs=1e-4)


def test_gamma_to_zero_recovers_hertz():
    # eq. 6 -> eq. 4 as gamma -> 0 at fixed compression. The gamma^(1/2) terms of the force
    # (-sqrt(16 pi gamma E* a^3)) and of the contact radius (delta = a^2/R - sqrt(4 pi gamma a/E*))
    # cancel at first order, so F_JKR/F_Hertz - 1 ~ gamma.
    base = dict(radius=1e-7, density=1000.0, youngs_modulus=7e9, poisson=0.25)
    delta = 2e-9
    devs = []
    for g in (1e-2, 1e-4, 1e-6, 1e-8):
        m = Material(surface_energy=g, **base)
        fj = jkr_force(delta, m.f_c, m.delta_0)
        fh = hertz_force(delta, m.e_star, m.reduced_radius)
        devs.append(abs(fj / fh - 1.0))
    assert devs[-1] < 1e-3
    assert all(a > b for a, b in zip(devs, devs[1:]))
    # each factor 100 in gamma reduces the deviation by ~100 once gamma is small
    for a, b in zip(devs[1:], devs[2:]):
        assert 60 < a / b < 140, devs
    # Hertz energy/force consistency (eq. 4 integrated)
    m = Material(surface_energy=0.0, **base)
    h = 1e-15
    fd = (hertz_energy(delta + h, m.e_star, m.reduced_radius)
          - hertz_energy(delta - h, m.e_star, m.reduced_radius)) / (2 * h)
    # central difference with h = 1e-15 m: rounding of U over 2 h dominates (~1e-8)
    assert fd == pytest.approx(hertz_force(delta, m.e_star, m.reduced_radius), rel=1e-6, abs=0)
