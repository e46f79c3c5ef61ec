"""What changing the grains' stiffness costs a settled bed: the elastic energy a switch injects.

A bed settled with softened grains (``contact.softening = s_old``) holds its own weight with
overlaps delta_old.  Starting an impact with another softening ``s_new`` keeps those overlaps
for the first step, so each contact's Hertz energy U = (8/15) E* sqrt(R) delta^(5/2)
(the integral of docs/physics.md eq. 4) jumps by the factor s_new/s_old:

* stiffening (s_new > s_old) releases at most (s_new/s_old - 1) U_old as kinetic energy;
* softening (s_new < s_old) lets every contact sink until the weight is carried again,
  overlaps growing by (s_old/s_new)^(2/3); the work of the contact forces on that sinking is
  bounded by F delta_old ((s_old/s_new)^(2/3) - 1) = (5/2) U_old ((s_old/s_new)^(2/3) - 1)
  (F delta = (5/2) U for a Hertz contact).

Both bounds take the stored energy of the settled frame, summed over grain-grain and grain-wall
contacts.  All quantities SI: positions and radii m, moduli Pa, energies J.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..geometry.contacts import contact_pairs, minimum_image
from .contact_time import effective_modulus


def hertz_energy(e_star: float | np.ndarray, reduced_radius: float | np.ndarray,
                 overlap: np.ndarray) -> np.ndarray:
    """Elastic energy of Hertz contacts, J: U = (8/15) E* sqrt(R) delta^(5/2) (eq. 4 integrated).

    Parameters
    ----------
    e_star : float or ndarray
        Effective modulus E*, Pa.
    reduced_radius : float or ndarray
        Reduced radius R, m (the grain radius for a wall).
    overlap : ndarray
        Overlaps delta >= 0, m.
    """
    d = np.clip(np.asarray(overlap, dtype=float), 0.0, None)
    return 8.0 / 15.0 * e_star * np.sqrt(reduced_radius) * d**2.5


def stored_elastic_energy(positions: np.ndarray, radii: np.ndarray, youngs: float,
                          poisson: float, lo: Sequence[float], hi: Sequence[float],
                          periodic: Sequence[bool], walls: Sequence[str],
                          wall_youngs: float, wall_poisson: float) -> float:
    """Hertz energy stored in a monomaterial bed's contacts, J.

    Parameters
    ----------
    positions : ndarray, shape (N, 3)
        Grain centres, m.
    radii : ndarray, shape (N,)
        Grain radii, m.
    youngs, poisson : float
        The grains' (simulated) Young's modulus (Pa) and Poisson ratio.
    lo, hi : sequence of 3 float
        Container corners, m.
    periodic : sequence of 3 bool
        Periodic axes.
    walls : sequence of str
        The container's walls: ``floor``, ``ceiling``, ``x`` (both x faces), ``y``.
    wall_youngs, wall_poisson : float
        The walls' (simulated) modulus (Pa) and Poisson ratio.
    """
    p = np.asarray(positions, dtype=float)
    r = np.asarray(radii, dtype=float)
    lo_a, hi_a = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    per = np.asarray(periodic, dtype=bool)
    total = 0.0
    pairs = contact_pairs(p, r, 0.0, (lo_a, hi_a), per)
    if pairs.size:
        i, j = pairs[:, 0], pairs[:, 1]
        delta = minimum_image(p[i] - p[j], hi_a - lo_a, per)
        overlap = r[i] + r[j] - np.sqrt(np.einsum("ij,ij->i", delta, delta))
        total += float(hertz_energy(effective_modulus(youngs, poisson, youngs, poisson),
                                    r[i] * r[j] / (r[i] + r[j]), overlap).sum())
    e_wall = effective_modulus(youngs, poisson, wall_youngs, wall_poisson)
    faces: list[tuple[int, float, float]] = []  # (axis, plane, +1 for a lower face)
    if "floor" in walls:
        faces.append((2, lo_a[2], 1.0))
    if "ceiling" in walls:
        faces.append((2, hi_a[2], -1.0))
    for name, axis in (("x", 0), ("y", 1)):
        if name in walls:
            faces += [(axis, lo_a[axis], 1.0), (axis, hi_a[axis], -1.0)]
    for axis, plane, sign in faces:
        overlap = r - sign * (p[:, axis] - plane)
        total += float(hertz_energy(e_wall, r, overlap).sum())
    return total


def switch_energy_bound(stored: float, s_old: float, s_new: float) -> float:
    """Upper bound of the kinetic energy a stiffness switch can inject, J (module docstring).

    Parameters
    ----------
    stored : float
        Elastic energy of the settled bed at ``s_old``, J.
    s_old, s_new : float
        Softening (E_sim / E_real) of the bed and of the scene started from it.
    """
    if s_new >= s_old:
        return (s_new / s_old - 1.0) * stored
    return 2.5 * ((s_old / s_new) ** (2.0 / 3.0) - 1.0) * stored


def describe_switch(s_old: float, s_new: float, bound: float, reference: float) -> str:
    """One line for result notes: the switch, its energy bound and its share of ``reference``."""
    share = bound / reference if reference > 0 else math.inf
    return (f"bed stiffness switched: softening {s_old:g} -> {s_new:g}; elastic energy "
            f"injected <= {bound:.3g} J = {100 * share:.3g} % of the impact energy")
