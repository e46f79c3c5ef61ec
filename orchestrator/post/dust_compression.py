"""Compression of a dust-aggregate collision against the hit-and-stick case (review section 6.1;
Wada et al. 2008, ApJ 677, 1296; Suyama et al. 2008, ApJ 684, 1310; docs/physics.md, section 3).

* **Impact energy** E_imp = (1/2) mu v^2, the kinetic energy in the centre-of-mass frame:
  mu = m N_a N_b / (N_a + N_b) the reduced mass of the two aggregates (m the grain mass), v
  their relative speed at the start.  For two 4096-grain ice BCCA, E_imp = E_roll at 0.33 m/s.
* **E_roll** = 6 pi^2 gamma r xi_crit (eq. 11 with R the reduced radius r / 2), supplied by the
  caller (the grains' material).
* **Hit-and-stick case**: the two aggregates as they start, the second moved rigidly along the
  line of the relative motion until its first grain touches the first aggregate (centres 2 r
  apart) -- what the collision would give without any restructuring.  Its R_g, filling factor
  and fractal dimension are the reference of the compression ratios.
* **Compression** (only when the largest remnant holds both aggregates, otherwise None):
  ``compression_rg_ratio`` = R_g(largest remnant) / R_g(hit-and-stick) (< 1: compressed) and
  ``filling_factor_over_hit_and_stick`` = phi(largest) / phi(hit-and-stick), both filling
  factors with R_c = sqrt(5/3) R_g.

The structure observables (and their definitions) are those of :mod:`.aggregate_structure`.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from .aggregate_structure import (correlation_dimension, filling_factor, radius_of_gyration,
                                  rg_n_dimension, structure_summary)
from .dust_outcome import velocity_sums

__all__ = ["impact_energy", "first_contact_shift", "hit_and_stick", "initial_structure",
           "compression_metrics"]


def impact_energy(n_a: int, n_b: int, grain_mass: float, speed: float) -> float:
    """E_imp = (1/2) mu v^2, mu = m N_a N_b / (N_a + N_b), J (``grain_mass`` kg, ``speed``
    the relative speed, m/s)."""
    mu = grain_mass * n_a * n_b / (n_a + n_b)
    return 0.5 * mu * speed**2


#: Grains of aggregate a whose shadow pairs :func:`first_contact_shift` holds at a time.
_SHADOW_BLOCK = 4096


def _perpendicular_frame(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(u, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


def first_contact_shift(a: np.ndarray, b: np.ndarray, u: np.ndarray,
                        contact: float) -> float | None:
    """Smallest s >= 0 such that ``b + s u`` has a grain at distance ``contact`` (m) of a
    grain of ``a`` (no pair closer before); None when b passes a without touching.

    Parameters
    ----------
    a, b : (N_a, 3), (N_b, 3) arrays
        Grain centres, m, no pair closer than ``contact``.
    u : (3,) array
        Direction of motion of b (normalised here).
    contact : float
        Centre distance at contact (2 r), m.
    """
    from scipy.spatial import cKDTree

    u = np.asarray(u, dtype=float)
    u = u / np.linalg.norm(u)
    e1, e2 = _perpendicular_frame(u)
    pa = np.column_stack([a @ e1, a @ e2])
    tree_b = cKDTree(np.column_stack([b @ e1, b @ e2]))
    best = math.inf
    # the pairs overlapping in projection, a block of a's grains at a time: head-on, each
    # grain of a has many of b's in its shadow, and the Python lists of all of them at once
    # took 0.9 GB at 2 x 256,000 grains (measured, benchmarks/bench_dust_memory.py)
    for lo in range(0, len(pa), _SHADOW_BLOCK):
        for i, js in enumerate(tree_b.query_ball_point(pa[lo:lo + _SHADOW_BLOCK], contact),
                               start=lo):
            if not js:
                continue
            d = b[js] - a[i]
            along = d @ u
            disc = contact**2 - ((d**2).sum(axis=1) - along**2)
            s = -along - np.sqrt(np.maximum(disc, 0.0))
            ok = (disc >= 0) & (s >= -1e-12 * contact)
            if ok.any():
                best = min(best, float(s[ok].min()))
    return None if best == math.inf else max(best, 0.0)


def hit_and_stick(x0: np.ndarray, v0: np.ndarray, labels: np.ndarray,
                  radius: float) -> np.ndarray | None:
    """The hit-and-stick configuration (module docstring) of the start state: positions x0
    (m), velocities v0 (m/s), aggregate labels 0/1; None when the two would miss."""
    labels = np.asarray(labels)
    return _hit_and_stick_along(x0, _mean_velocities(velocity_sums(labels, v0), labels),
                                labels, radius)


def _mean_velocities(sums: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Mean velocity (2, 3) of aggregates 0 and 1 from their :func:`velocity_sums` (m/s;
    what ``v[labels == k].mean(axis=0)`` gives, bit for bit)."""
    return sums / np.array([[(labels == 0).sum()], [(labels == 1).sum()]], dtype=float)


def _hit_and_stick_along(x0: np.ndarray, means: np.ndarray, labels: np.ndarray,
                         radius: float) -> np.ndarray | None:
    a, b = x0[labels == 0], x0[labels == 1]
    rel = means[1] - means[0]  # b's motion seen from a
    if not np.linalg.norm(rel) > 0:
        return None
    shift = first_contact_shift(a, b, rel, 2.0 * radius)
    if shift is None:
        return None
    return np.vstack([a, b + shift * rel / np.linalg.norm(rel)])


def _contacts(x: np.ndarray, radius: float) -> int:
    from scipy.spatial import cKDTree

    return len(cKDTree(x).query_pairs(2.0 * radius, output_type="ndarray"))


def initial_structure(x0: np.ndarray, labels: np.ndarray, radius: float) -> dict[str, Any]:
    """The measured structure of the two aggregates as they start (their contacts: pairs with
    centres at most 2 r apart, what the kernel bonds at its first step): the mean over the two
    of R_g (m), filling factor (R_c definition, and ``filling_factor_rg`` with R_g itself),
    coordination number, fractal dimension."""
    parts = [structure_summary(x0[labels == k], radius, _contacts(x0[labels == k], radius))
             for k in (0, 1)]
    out: dict[str, Any] = {}
    for key in ("radius_of_gyration_m", "filling_factor", "filling_factor_rg",
                "coordination_number", "fractal_dimension"):
        vals = [p[key] for p in parts if p[key] is not None]
        out[f"initial_{key}"] = float(np.mean(vals)) if vals else None
    return out


def compression_metrics(x0: np.ndarray, v0_sums: np.ndarray, labels: np.ndarray,
                        x: np.ndarray, largest: np.ndarray, merged: bool, radius: float,
                        grain_mass: float, e_roll: float) -> dict[str, Any]:
    """Impact energy, hit-and-stick reference and compression of a collision.

    Parameters
    ----------
    x0 : (N, 3) array
        Start positions, m.
    v0_sums : (2, 3) array
        The start velocities summed over aggregate 0 and over aggregate 1, m/s
        (:func:`~orchestrator.post.dust_outcome.velocity_sums`).
    labels : (N,) int array
        Original aggregate (0/1) of each grain.
    x : (N, 3) array
        Final positions, m.
    largest : (N,) bool array
        The grains of the largest remnant.
    merged : bool
        Whether the largest remnant is the merged aggregate (a sticking class).
    radius, grain_mass, e_roll : float
        Grain radius (m), grain mass (kg), E_roll (J).

    Returns
    -------
    dict
        ``impact_energy_J``, ``impact_energy_over_e_roll``, the hit-and-stick R_g (m), filling
        factor and correlation dimension, ``compression_rg_ratio``,
        ``filling_factor_over_hit_and_stick``, ``fractal_dimension_rg_n`` (None unless merged),
        and the start structure (:func:`initial_structure`).
    """
    labels = np.asarray(labels)
    n_a, n_b = int((labels == 0).sum()), int((labels == 1).sum())
    means = _mean_velocities(np.asarray(v0_sums, dtype=float), labels)
    e_imp = impact_energy(n_a, n_b, grain_mass, float(np.linalg.norm(means[0] - means[1])))
    out: dict[str, Any] = {"impact_energy_J": e_imp, "impact_energy_over_e_roll": e_imp / e_roll,
                           **initial_structure(x0, labels, radius)}
    hs = _hit_and_stick_along(x0, means, labels, radius)
    rg_hs = radius_of_gyration(hs) if hs is not None else None
    out["hit_and_stick_radius_of_gyration_m"] = rg_hs
    out["hit_and_stick_filling_factor"] = (filling_factor(len(hs), radius, rg_hs)
                                           if hs is not None else None)
    out["hit_and_stick_fractal_dimension"] = (correlation_dimension(hs, radius)
                                              if hs is not None else None)
    rg = radius_of_gyration(x[largest])
    ok = merged and rg_hs is not None and rg > 0
    out["compression_rg_ratio"] = rg / rg_hs if ok else None
    out["filling_factor_over_hit_and_stick"] = (
        filling_factor(int(largest.sum()), radius, rg) / out["hit_and_stick_filling_factor"]
        if ok else None)
    rg_parent = float(np.mean([radius_of_gyration(x0[labels == k]) for k in (0, 1)]))
    out["fractal_dimension_rg_n"] = (rg_n_dimension(0.5 * (n_a + n_b), rg_parent,
                                                    int(largest.sum()), rg) if merged else None)
    return out
