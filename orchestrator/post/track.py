"""The projectile record of impact and penetration decks (``projectile.txt``, written by their
``fix print``): step, position (m), velocity (m/s) and total force (N) of the projectile."""
from __future__ import annotations

from pathlib import Path

import numpy as np

TRACK_COLUMNS = ["step", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz"]


def read_track(path: Path) -> dict[str, np.ndarray] | None:
    """Columns of the projectile record by name, or None when the file is missing or empty."""
    if not Path(path).exists():
        return None
    data = np.loadtxt(path, comments="#", ndmin=2)
    if data.size == 0:
        return None
    return {n: data[:, i] for i, n in enumerate(TRACK_COLUMNS)}
