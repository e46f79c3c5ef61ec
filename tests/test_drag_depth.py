"""Depth-aware pooled drag fits on synthetic ensembles with a known answer."""
from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.post.drag_depth import (fit_depth_drag, integrate_penetration,
                                          pooled_depth_drag_fit, speed_depth_correlation)
from orchestrator.post.penetration import fit_drag

# a 20 mm glass sphere into a quartz bed (bed-penetration-quick's scales)
R, RHO_P, RHO_T = 0.01, 2500.0, 1600.0
MASS, AREA = 4.0 / 3.0 * math.pi * R**3 * RHO_P, math.pi * R**2
C_D, K, C = 1.0, 4000.0, 5.0      # -, N/m, N: at 20 m/s and 2 cm depth inertia and friction are alike
SPEEDS = (10.0, 20.0, 40.0, 70.0)
AIMS = 2


def _run(rng, speed0, cd, k, c, noise=0.1, corr=0.9, every=2):
    """One noisy impact: the law integrated with this run's own coefficients, sampled like the
    DEM record, plus AR(1) force noise of ``noise`` x the mean drag (force chains)."""
    v, z, f = integrate_penetration(speed0, MASS, cd, k, c, RHO_T, AREA, dt=1e-5)
    v, z, f = v[::every], z[::every], f[::every]
    eps = np.empty(len(f))
    eps[0] = rng.standard_normal()
    for i in range(1, len(f)):
        eps[i] = corr * eps[i - 1] + math.sqrt(1 - corr**2) * rng.standard_normal()
    return v, z, f + noise * np.mean(np.abs(f)) * eps


def _ensemble(rng, speeds=SPEEDS, aims=AIMS, spread=0.1):
    """Runs whose coefficients scatter by ``spread`` around the truth (the packing under each
    aim point differs); the truth is the ensemble's mean law."""
    return [_run(rng, s, C_D * (1 + spread * rng.standard_normal()),
                 K * (1 + spread * rng.standard_normal()), C + 2.0 * rng.standard_normal())
            for s in speeds for _ in range(aims)]


def test_noise_free_law_is_recovered_exactly():
    runs = [integrate_penetration(s, MASS, C_D, K, C, RHO_T, AREA, dt=1e-5) for s in SPEEDS]
    fit = pooled_depth_drag_fit(runs, RHO_T, AREA)
    # exact data, well-conditioned 3-column least squares: round-off only
    assert fit["drag_coefficient"] == pytest.approx(C_D, rel=1e-9, abs=0)
    assert fit["depth_coefficient_N_per_m"] == pytest.approx(K, rel=1e-9, abs=0)
    assert fit["constant_force_N"] == pytest.approx(C, rel=1e-7, abs=0)


def test_one_trajectory_cannot_separate_inertia_from_depth_friction():
    """Within one impact v^2 and z are nearly collinear: the speed-only fit of that run is
    biased far from the truth, and the pooled correlation over speeds is much weaker."""
    v, z, f = integrate_penetration(20.0, MASS, C_D, K, C, RHO_T, AREA, dt=1e-5)
    one = [(v, z, f)]
    assert speed_depth_correlation(one) < -0.9
    speed_only = fit_drag(v, f, RHO_T, AREA, linear=False)[0]
    assert abs(speed_only - C_D) > 0.3  # friction read as inertia
    pooled = [integrate_penetration(s, MASS, C_D, K, C, RHO_T, AREA, dt=1e-5) for s in SPEEDS]
    assert abs(speed_depth_correlation(pooled)) < 0.9


def test_intervals_cover_the_true_coefficients_in_at_least_90_percent_of_trials():
    rng = np.random.default_rng(2026)
    trials, cover_cd, cover_k = 100, 0, 0
    for _ in range(trials):
        fit = pooled_depth_drag_fit(_ensemble(rng), RHO_T, AREA)
        cover_cd += abs(fit["drag_coefficient"] - C_D) <= fit["drag_coefficient_ci95"]
        cover_k += abs(fit["depth_coefficient_N_per_m"] - K) <= fit["depth_coefficient_ci95"]
    # nominal 95 % (measured 92-96 % over 150 trials); the bar is 90 % (1 sd of 100 trials: 3 %)
    assert cover_cd / trials >= 0.90, cover_cd
    assert cover_k / trials >= 0.90, cover_k


def test_too_few_runs_or_samples_say_why():
    rng = np.random.default_rng(1)
    two = _ensemble(rng, speeds=(20.0, 70.0), aims=1)
    fit = pooled_depth_drag_fit(two, RHO_T, AREA)
    assert math.isnan(fit["drag_coefficient_err"]) and "at least 3" in fit["note"]
    tiny = [(np.ones(3), np.ones(3), np.ones(3))]
    fit = pooled_depth_drag_fit(tiny, RHO_T, AREA)
    assert "drag_coefficient" not in fit and "too few" in fit["note"]


def test_linear_term_variant_recovers_b():
    runs = [integrate_penetration(s, MASS, C_D, K, C, RHO_T, AREA, b=3.0, dt=1e-5) for s in SPEEDS]
    coef = fit_depth_drag(*(np.concatenate(a) for a in zip(*runs)), RHO_T, AREA, linear=True)
    assert coef[1] == pytest.approx(3.0, rel=1e-6, abs=0)
    assert coef[0] == pytest.approx(C_D, rel=1e-9, abs=0)
