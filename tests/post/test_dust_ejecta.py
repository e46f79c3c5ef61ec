"""The ejecta fit (orchestrator.post.dust_ejecta) on synthetic cases with known exponents."""
from __future__ import annotations

import numpy as np
import pytest

from orchestrator.post.dust_ejecta import ejecta_grains, fit_ejecta


def _cases():
    mp, su = np.meshgrid([64.0, 128.0, 256.0, 512.0, 1024.0], [0.3, 0.6, 1.2], indexing="ij")
    return mp.ravel(), su.ravel()


def test_exact_momentum_scaling_gives_exponent_one():
    mp, su = _cases()
    fit = fit_ejecta(mp, su, mp * su, samples=50)  # eq. 13 exactly
    assert fit.alpha == pytest.approx(1.0, rel=1e-9, abs=0)
    assert fit.coefficient == pytest.approx(1.0, rel=1e-9, abs=0)
    assert fit.alpha_u == pytest.approx(1.0, rel=1e-9, abs=0) and fit.beta == pytest.approx(1.0, rel=1e-9, abs=0)
    assert fit.alpha_err == pytest.approx(0.0, abs=1e-9)


def test_energy_scaling_is_told_apart_from_momentum():
    mp, su = _cases()
    fit = fit_ejecta(mp, su, 0.5 * mp * su**2, samples=50)
    assert fit.alpha_u == pytest.approx(2.0, rel=1e-9, abs=0) and fit.beta == pytest.approx(1.0, rel=1e-9, abs=0)


def test_noisy_exponent_within_its_errors():
    rng = np.random.default_rng(3)
    mp, su = _cases()
    ej = 2.0 * (mp * su) ** 0.8 * np.exp(0.2 * rng.standard_normal(len(mp)))
    fit = fit_ejecta(mp, su, ej, samples=400)
    # 3 standard errors: fails in ~0.3 % of seeds (this seed is fixed)
    assert abs(fit.alpha - 0.8) < 3 * fit.alpha_err
    assert 0.02 < fit.alpha_err < 0.2 and 0.02 < fit.alpha_boot_err < 0.2


def test_cases_without_ejecta_are_left_out_and_counted():
    mp, su = _cases()
    ej = mp * su
    ej[:2] = 0.0
    fit = fit_ejecta(mp, su, ej, samples=20)
    assert fit.left_out == 2 and fit.cases == len(mp) - 2


def test_ejecta_grains_are_those_outside_the_largest_remnant():
    assert list(ejecta_grains(np.array([2000, 1088]), np.array([0.75, 1.0]))) == [500.0, 0.0]
