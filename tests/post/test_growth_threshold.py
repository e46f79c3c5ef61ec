"""The u_crit estimator (orchestrator.post.growth) on synthetic sweeps with a known crossing."""
from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.post.growth import crossing_speed, growth_threshold, mean_growth


def test_linear_crossing_is_exact():
    u, brk = crossing_speed(np.array([20.0, 40.0, 60.0, 80.0]), np.array([0.9, 0.5, 0.1, -0.3]))
    assert u == pytest.approx(65.0, rel=1e-12, abs=0)
    assert brk == (60.0, 80.0)


def test_no_crossing_is_nan():
    assert math.isnan(crossing_speed(np.array([1.0, 2.0]), np.array([0.5, 0.2]))[0])
    assert math.isnan(crossing_speed(np.array([1.0, 2.0]), np.array([-0.1, -0.2]))[0])


def _sweep(u_true: float, b_offsets: np.ndarray, speeds: np.ndarray, noise: float,
           rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Growth linear in speed, g = (u_true - u)/50 + offset(b) + noise, offsets summing to 0:
    the mean over b crosses zero at u_true (up to the noise)."""
    uu, bb = np.meshgrid(speeds, np.arange(len(b_offsets)), indexing="ij")
    g = (u_true - uu) / 50.0 + b_offsets[bb] + noise * rng.standard_normal(uu.shape)
    return uu.ravel(), g.ravel(), bb.ravel()


def test_mean_over_impact_parameters_recovers_the_known_crossing():
    offsets = np.array([0.6, 0.2, -0.2, -0.6])  # head-on grows more, grazing less; mean 0
    u, g, b = _sweep(70.0, offsets, np.array([30.0, 50.0, 80.0, 110.0]), 0.0,
                     np.random.default_rng(1))
    res = growth_threshold(u, g, b, samples=400)
    assert res.u_crit == pytest.approx(70.0, rel=1e-9, abs=0)
    assert res.bracket == (50.0, 80.0)
    assert res.impact_parameters == 4
    # the paired bootstrap sees the spread of the offsets: 50 * 0.6 / sqrt(4) ~ 13 m/s scale
    assert 5.0 < res.error < 30.0
    assert res.low < 70.0 < res.high


def test_bootstrap_error_covers_the_truth_over_noisy_repeats():
    rng = np.random.default_rng(7)
    offsets = np.array([0.3, 0.1, -0.1, -0.3, 0.2, -0.2])
    hits, errs = 0, []
    for _ in range(40):
        u, g, b = _sweep(70.0, offsets, np.array([40.0, 60.0, 80.0, 100.0]), 0.15, rng)
        res = growth_threshold(u, g, b, samples=300, seed=int(rng.integers(1 << 30)))
        errs.append(res.error)
        hits += abs(res.u_crit - 70.0) <= 2.0 * res.error
    # a 2-sigma interval should hold the truth in most repeats (95 % if the error is right;
    # the stratified offsets make the bootstrap conservative)
    assert hits >= 34, (hits, np.mean(errs))


def test_single_impact_parameter_has_no_scatter():
    res = growth_threshold(np.array([40.0, 80.0]), np.array([0.5, -0.5]), samples=50)
    assert res.u_crit == pytest.approx(60.0, rel=1e-12, abs=0)
    assert res.error == 0.0


def test_missing_case_is_left_out_of_its_speed():
    speeds, mean, sem, count = mean_growth(np.array([10.0, 10.0, 20.0]), np.array([1.0, 0.0, -1.0]),
                                           np.array([0, 1, 0]))
    assert list(mean) == [0.5, -1.0] and count == 1
    assert sem[0] == pytest.approx(0.5, rel=1e-12, abs=0) and sem[1] == 0.0


def test_unequal_inputs_are_refused():
    with pytest.raises(ValueError, match="same number"):
        growth_threshold(np.array([1.0, 2.0]), np.array([0.1]))
