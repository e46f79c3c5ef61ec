"""Contact times and crater/ejecta scaling against the worked values of docs/physics.md."""
from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.physics.contact_time import (effective_modulus, hertz_contact_time,
                                               rayleigh_time, wall_hertz_contact_time)
from orchestrator.physics.ejecta import (SAND, crater_radius_gravity, ejected_mass_inside,
                                         hh2011_ejecta_curve, launch_speed, power_law_slope,
                                         sample_launch_speeds)
from orchestrator.scene.materials import library

Q = library()["quartz"]


def test_hertz_worked_value_quartz_1mm_100ms():
    # docs/physics.md eq. 1 worked value: quartz, r = 1 mm, v = 100 m/s -> tau ~ 2 microseconds;
    # with the library's quartz (E = 95.5 GPa, nu = 0.08, 2650 kg/m^3) eq. 1 gives 2.20 us,
    # checked to its three digits
    tau = hertz_contact_time(1e-3, Q.density, Q.youngs_modulus, Q.poisson_ratio,
                             1e-3, Q.density, Q.youngs_modulus, Q.poisson_ratio, 100.0)
    assert tau == pytest.approx(2.20e-6, rel=0, abs=0.005e-6)


def test_general_form_equals_equal_sphere_form():
    r, v = 1e-3, 3.0
    tau = hertz_contact_time(r, Q.density, Q.youngs_modulus, Q.poisson_ratio,
                             r, Q.density, Q.youngs_modulus, Q.poisson_ratio, v)
    tau_eq = 5.84 * (Q.density * (1 - Q.poisson_ratio**2) / Q.youngs_modulus) ** 0.4 * r * v**-0.2
    # 2.87 (32 pi^2/9)^(1/5) = 5.847: the two rounded prefactors differ by 0.11 %
    assert tau == pytest.approx(tau_eq, rel=2e-3, abs=0)


def test_contact_time_scalings():
    base = hertz_contact_time(1e-3, 2650, 1e9, 0.2, 1e-3, 2650, 1e9, 0.2, 1.0)
    assert hertz_contact_time(2e-3, 2650, 1e9, 0.2, 2e-3, 2650, 1e9, 0.2, 1.0) == pytest.approx(2 * base, rel=1e-12, abs=0)
    assert hertz_contact_time(1e-3, 2650, 1e9, 0.2, 1e-3, 2650, 1e9, 0.2, 32.0) == pytest.approx(base / 2, rel=1e-12, abs=0)
    # a rigid, immovable wall: twice the reduced mass, twice the reduced radius, E* doubled
    wall = wall_hertz_contact_time(1e-3, 2650, 1e9, 0.2, 1e300, 0.2, 1.0)
    assert wall == pytest.approx(base * (4.0 / (2.0 * 4.0)) ** 0.2, rel=1e-6, abs=0)
    with pytest.raises(ValueError):
        hertz_contact_time(1e-3, 2650, 1e9, 0.2, 1e-3, 2650, 1e9, 0.2, 0.0)


def test_effective_modulus_and_rayleigh():
    assert effective_modulus(1e9, 0.0, 1e9, 0.0) == pytest.approx(5e8, rel=1e-12, abs=0)
    # unlike materials: 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2
    assert effective_modulus(1e9, 0.5, 3e9, 0.0) == pytest.approx(1 / (0.75e-9 + 1 / 3e9),
                                                                  rel=1e-12, abs=0)
    # t_R = pi r sqrt(rho/G)/(0.1631 nu + 0.8766) with G = E/(2(1+nu)), as relations: linear
    # in r, sqrt(rho/E); the nu dependence through G and the denominator (the absolute value is
    # checked against LIGGGHTS' own warning in test_liggghts_runs.py)
    base = rayleigh_time(1e-3, 2650, 1e9, 0.2)
    assert rayleigh_time(3e-3, 2650, 1e9, 0.2) == pytest.approx(3 * base, rel=1e-12, abs=0)
    assert rayleigh_time(1e-3, 4 * 2650, 1e9, 0.2) == pytest.approx(2 * base, rel=1e-12, abs=0)
    assert rayleigh_time(1e-3, 2650, 4e9, 0.2) == pytest.approx(base / 2, rel=1e-12, abs=0)
    ratio = rayleigh_time(1e-3, 2650, 1e9, 0.0) / base
    assert ratio == pytest.approx(math.sqrt(1 / 1.2) * (0.1631 * 0.2 + 0.8766) / 0.8766,
                                  rel=1e-12, abs=0)


def test_crater_radius_review_case():
    # the review's case: r = 3 mm projectile at 300 m/s into quartz sand (bulk ~1500 kg/m^3);
    # gravity-regime pi-scaling gives a crater of a few cm in a 20 cm box
    R = crater_radius_gravity(3e-3, 300.0, 2650.0, 1500.0, 9.81)
    # H1 = 0.59, mu = 0.41, nu = 0.4: 4.37 cm, checked to its three digits
    assert R == pytest.approx(0.0437, rel=0, abs=5e-5)
    # the gravity regime's exponents: R ~ U^(2 mu/(2+mu)), g^(-mu/(2+mu)), a^(2/(2+mu))
    # (m ~ a^3 and (g a)^(-mu/(2+mu))), and at fixed rho/delta nothing else
    mu = SAND.mu
    R2 = crater_radius_gravity(3e-3, 600.0, 2650.0, 1500.0, 9.81)
    assert R2 / R == pytest.approx(2 ** (2 * mu / (2 + mu)), rel=1e-12, abs=0)
    Rg = crater_radius_gravity(3e-3, 300.0, 2650.0, 1500.0, 4 * 9.81)
    assert Rg / R == pytest.approx(4 ** (-mu / (2 + mu)), rel=1e-12, abs=0)
    Ra = crater_radius_gravity(6e-3, 300.0, 2650.0, 1500.0, 9.81)
    assert Ra / R == pytest.approx(2 ** (2 / (2 + mu)), rel=1e-12, abs=0)
    Rd = crater_radius_gravity(3e-3, 300.0, 2 * 2650.0, 2 * 1500.0, 9.81)
    assert Rd == pytest.approx(R, rel=1e-12, abs=0)


def test_ejecta_curve_slope_and_prefactor():
    c = hh2011_ejecta_curve(3e-3, 300.0, 2650.0, 1500.0, 9.81)
    # middle of the curve: the power law -3 mu = -1.23 (the (1 - x/n2R)^p and n1 terms bend
    # the ends, so fit well inside them)
    slope = power_law_slope(c.v_norm, c.volume_norm, 3.0, 30.0)
    assert slope == pytest.approx(-3 * SAND.mu, abs=0.06)
    # docs/physics.md's derived prefactor: V(>v)/R^3 ~ 0.172 (v/sqrt(gR))^-1.23
    v = 10.0
    V = np.interp(np.log(v), np.log(c.v_norm[::-1]), c.volume_norm[::-1])
    # the pure power law leaves out the (1 - x/(n2 R))^p factor, which lowers the curve by
    # 11 % at v = 10 (measured; -12 % at 30, -17 % at 3): 15 %
    assert V == pytest.approx(0.172 * v**-1.23, rel=0.15, abs=0)


def test_launch_speed_domain_and_mass():
    R = crater_radius_gravity(3e-3, 300.0, 2650.0, 1500.0, 9.81)
    v = launch_speed(np.array([1e-3, 5e-3, 2 * R]), 3e-3, 300.0, 2650.0, 1500.0, R)
    assert np.isnan(v[0]) and np.isfinite(v[1]) and np.isnan(v[2])
    assert ejected_mass_inside(np.array(SAND.n1 * 3e-3), 3e-3, 2650, 1500) == 0.0


def test_sampled_launch_speeds_follow_the_law():
    rng = np.random.default_rng(5)
    x, v = sample_launch_speeds(20000, 3e-3, 300.0, 2650.0, 1500.0, 9.81, rng)
    R = crater_radius_gravity(3e-3, 300.0, 2650.0, 1500.0, 9.81)
    assert np.all(x >= SAND.n1 * 3e-3) and np.all(x <= SAND.n2 * R * (1 + 1e-12))
    # the median launch distance splits the ejected mass in two
    m_total = ejected_mass_inside(np.array(SAND.n2 * R), 3e-3, 2650, 1500)
    m_half = ejected_mass_inside(np.array(np.median(x)), 3e-3, 2650, 1500)
    assert m_half / m_total == pytest.approx(0.5, abs=0.02)
