"""Uniform gravity of a scene: its unit direction and acceleration vector (m/s^2)."""
from __future__ import annotations

import math
from typing import Any

import numpy as np


def unit_direction(direction: list[float] | tuple[float, ...]) -> list[float]:
    """``direction`` scaled to unit length (the scene model refuses the zero vector)."""
    norm = math.sqrt(sum(c * c for c in direction))
    return [c / norm for c in direction]


def gravity_vector(scene: Any) -> np.ndarray:
    """The scene's gravitational acceleration, m/s^2: magnitude times unit direction, or
    zero when the scene does not call for the effect ``gravity``."""
    if not scene.has("gravity"):
        return np.zeros(3)
    return scene.gravity.magnitude * np.array(unit_direction(scene.gravity.direction))
