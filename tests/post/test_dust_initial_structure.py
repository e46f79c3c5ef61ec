"""The aggregates' structure before a collision (orchestrator.post.dust_compression.initial_structure:
contacts are pairs with centres at most 2 r apart inside one aggregate)."""
from __future__ import annotations

import numpy as np
import pytest

from orchestrator.post.dust_compression import initial_structure


def test_two_touching_dimers():
    r = 1e-7
    # two dimers (grains overlapping slightly, as bonded grains do), the second one's grain 2
    # touching grain 1 of the first: that contact between the aggregates must not count
    # towards the coordination inside them
    d = 1.999 * r
    x0 = np.array([[0, 0, 0], [d, 0, 0], [2 * d, 0, 0], [2 * d, d, 0]], float)
    out = initial_structure(x0, np.array([0, 0, 1, 1]), r)
    # R_g = d/2 for a dimer: phi = 2 r^3 / (sqrt(5/3) d/2)^3, phi_rg = 2 r^3 / (d/2)^3
    assert out["initial_filling_factor"] == pytest.approx(2 * (2 * r / d) ** 3 / (5 / 3) ** 1.5,
                                                          rel=1e-12, abs=0)
    assert out["initial_filling_factor_rg"] == pytest.approx(2 * (2 * r / d) ** 3, rel=1e-12, abs=0)
    assert out["initial_coordination_number"] == pytest.approx(1.0, rel=1e-12, abs=0)


def test_single_grain_aggregates_have_no_filling_factor():
    out = initial_structure(np.zeros((2, 3)) + [[0, 0, 0], [5e-7, 0, 0]], np.array([0, 1]), 1e-7)
    assert out["initial_filling_factor"] is None
    assert out["initial_coordination_number"] == 0.0
