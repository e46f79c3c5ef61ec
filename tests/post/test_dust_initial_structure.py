"""The aggregates' structure before a collision (orchestrator.post.dust.initial_structure)."""
from __future__ import annotations

import numpy as np
import pytest

from orchestrator.post.dust import initial_structure


def test_two_touching_dimers():
    r = 1e-7
    # two dimers (grains touching at 2r), far apart, plus one contact between them that must
    # not count towards the coordination inside the aggregates
    x0 = np.array([[0, 0, 0], [2 * r, 0, 0], [10 * r, 0, 0], [10 * r, 2 * r, 0]], float)
    contacts = np.array([[0, 1], [2, 3], [1, 2]])
    out = initial_structure(x0, contacts, np.array([0, 0, 1, 1]), r)
    # R_g = r for a dimer: phi = 2 r^3 / (sqrt(5/3) r)^3, phi_rg = 2
    assert out["initial_filling_factor"] == pytest.approx(2 / (5 / 3) ** 1.5, rel=1e-12)
    assert out["initial_filling_factor_rg"] == pytest.approx(2.0, rel=1e-12)
    assert out["initial_coordination_number"] == pytest.approx(1.0, rel=1e-12)


def test_single_grain_aggregates_have_no_filling_factor():
    out = initial_structure(np.zeros((2, 3)) + [[0, 0, 0], [5e-7, 0, 0]], np.zeros((0, 2), int),
                            np.array([0, 1]), 1e-7)
    assert out["initial_filling_factor"] is None
    assert out["initial_coordination_number"] == 0.0
