"""Depth-aware drag fits: F(v, z) = 1/2 C_D rho_t S v^2 [+ b v] + k z + c, pooled over impacts.

Inside one penetration, depth and speed are almost perfectly anti-correlated (the sphere slows
as it goes deeper; correlation -0.99 in ``penetration-quick``), so one trajectory cannot tell
the inertial term 1/2 C_D rho_t S v^2 from a friction that grows with depth, k z (Katsuragi &
Durian 2007; ``docs/physics.md`` section 2).  Impacts at several speeds pass the same depth at
different speeds, and a fit pooled over them separates the two.

Every run gets the same say in the fit (:func:`run_weights`).  Uncertainties come from a
delete-one jackknife over impacts (runs are independent, samples within a run are not, and
single runs cannot be fitted alone with the depth term), with a 95 % interval from Student's t
with n - 1 degrees of freedom.  ``tests/test_drag_depth.py`` checks
on synthetic ensembles integrated from m z'' = m g - 1/2 C_D rho_t S z'^2 - k z - c that the
intervals cover the true C_D and k in at least 90 % of trials.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

#: Fewest samples a run must have in its fit window to enter a pooled fit.
MIN_RUN_SAMPLES = 10
#: Fewest runs for a pooled depth-aware fit with a jackknife error.
MIN_RUNS = 3

Series = tuple[np.ndarray, np.ndarray, np.ndarray]


def design_matrix(speed: np.ndarray, depth: np.ndarray, rho_t: float, area: float,
                  linear: bool) -> np.ndarray:
    """Columns of the fit: 1/2 rho_t S v^2 (kg/m), [v (m/s)], z (m), 1.

    Parameters
    ----------
    speed, depth : array
        Speed (m/s) and depth below first contact (m) of each sample.
    rho_t : float
        Bulk density of the bed, kg/m^3.
    area : float
        Cross-section S of the projectile, m^2.
    linear : bool
        Include the term b v.
    """
    cols = [0.5 * rho_t * area * speed**2]
    if linear:
        cols.append(speed)
    cols += [depth, np.ones_like(speed)]
    return np.column_stack(cols)


def fit_depth_drag(speed: np.ndarray, depth: np.ndarray, drag: np.ndarray, rho_t: float,
                   area: float, linear: bool = False,
                   weights: np.ndarray | None = None) -> np.ndarray:
    """(Weighted) least-squares (C_D, b, k, c) of drag = 1/2 C_D rho_t S v^2 + b v + k z + c.

    ``weights``: one per sample (1/N^2), default all equal.  Returns C_D (-), b (N s/m; 0 when
    ``linear`` is False), k (N/m), c (N).
    """
    x = design_matrix(speed, depth, rho_t, area, linear)
    if weights is not None:
        root = np.sqrt(np.asarray(weights, float))
        x, drag = x * root[:, None], drag * root
    coef, *_ = np.linalg.lstsq(x, drag, rcond=None)
    return coef if linear else np.array([coef[0], 0.0, coef[1], coef[2]])


def run_weights(runs: Sequence[Series]) -> np.ndarray:
    """Per-sample weights that give every run the same say: 1 / (n_i <F_i^2>) for the n_i
    samples of run i.  Unweighted, the few fastest impacts (forces 50x larger) would decide
    the fit alone, and an error from the scatter over runs would then be too small (measured
    on synthetic 8-run ensembles: 82 % coverage of the 95 % interval unweighted, 92 % weighted)."""
    return np.concatenate([np.full(len(r[2]), 1.0 / (len(r[2]) * max(np.mean(r[2] ** 2), 1e-300)))
                           for r in runs])


def _pool(runs: Sequence[Series]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (np.concatenate([r[0] for r in runs]), np.concatenate([r[1] for r in runs]),
            np.concatenate([r[2] for r in runs]))


def _pooled_fit(runs: Sequence[Series], rho_t: float, area: float, linear: bool) -> np.ndarray:
    return fit_depth_drag(*_pool(runs), rho_t, area, linear, weights=run_weights(runs))


def speed_depth_correlation(runs: Sequence[Series]) -> float:
    """Correlation between v^2 and z over the pooled samples: near -1, the fit cannot separate
    inertia from depth friction."""
    v, z, _ = _pool(runs)
    if len(v) < 3 or np.std(v) == 0 or np.std(z) == 0:
        return math.nan
    return float(np.corrcoef(v**2, z)[0, 1])


def pooled_depth_drag_fit(series: Sequence[Series], rho_t: float, area: float,
                          linear: bool = False) -> dict[str, Any]:
    """One depth-aware drag fit over several independent penetrations.

    Parameters
    ----------
    series : list of (speed, depth, drag)
        Per run, the samples inside its fit window: speed (m/s), depth below first contact (m),
        drag (N).  Runs with fewer than ``MIN_RUN_SAMPLES`` samples are left out.
    rho_t : float
        Bulk density of the bed, kg/m^3.
    area : float
        Cross-section S of the projectile, m^2.
    linear : bool
        Fit the term b v too.

    Returns
    -------
    dict
        ``runs``, ``samples``, ``speed_depth_correlation``; ``drag_coefficient`` (C_D),
        ``depth_coefficient_N_per_m`` (k), ``constant_force_N`` (c) and, with ``linear``,
        ``linear_coefficient_N_s_per_m`` (b); each with ``_err`` (jackknife standard error over
        runs, NaN below ``MIN_RUNS`` runs) and ``_ci95`` (half-width of the 95 % interval).
        ``note`` says why a fit or its errors are missing.
    """
    from scipy.stats import t as student_t

    runs = [tuple(np.asarray(a, float) for a in r) for r in series if len(r[0]) >= MIN_RUN_SAMPLES]
    out: dict[str, Any] = {"runs": len(runs), "samples": int(sum(len(r[0]) for r in runs))}
    n_params = 4 if linear else 3
    if out["samples"] <= n_params:
        out["note"] = f"{out['samples']} samples in {len(runs)} runs: too few for {n_params} terms"
        return out
    out["speed_depth_correlation"] = speed_depth_correlation(runs)
    coef = _pooled_fit(runs, rho_t, area, linear)
    n = len(runs)
    err = np.full(4, math.nan)
    if n >= MIN_RUNS:
        leave_out = np.array([_pooled_fit(runs[:i] + runs[i + 1:], rho_t, area, linear)
                              for i in range(n)])
        err = np.sqrt((n - 1) / n * ((leave_out - leave_out.mean(axis=0)) ** 2).sum(axis=0))
    else:
        out["note"] = f"{n} runs: errors need at least {MIN_RUNS}"
    t95 = float(student_t.ppf(0.975, n - 1)) if n >= 2 else math.nan
    names = [("drag_coefficient", 0), ("depth_coefficient_N_per_m", 2), ("constant_force_N", 3)]
    if linear:
        names.insert(1, ("linear_coefficient_N_s_per_m", 1))
    for name, i in names:
        base = name.removesuffix("_N_per_m").removesuffix("_N_s_per_m").removesuffix("_N")
        out[name] = float(coef[i])
        out[f"{base}_err"] = float(err[i])
        out[f"{base}_ci95"] = float(t95 * err[i])
    return out


def integrate_penetration(speed0: float, mass: float, drag_coefficient: float, k: float,
                          c: float, rho_t: float, area: float, gravity: float = 9.81,
                          b: float = 0.0, dt: float = 2e-6, stop_fraction: float = 0.1
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Speed (m/s), depth (m) and drag (N) of a sphere entering a bed vertically, from
    m z'' = m g - 1/2 C_D rho_t S z'^2 - b z' - k z - c (classical RK4, step ``dt`` s), until
    the speed falls below ``stop_fraction`` of ``speed0``.  A reference trajectory for tests
    and for judging what an ensemble can resolve."""
    def accel(v: float, z: float) -> float:
        return gravity - (0.5 * drag_coefficient * rho_t * area * v * v + b * v + k * z + c) / mass

    v, z = speed0, 0.0
    vs, zs = [v], [z]
    while v > stop_fraction * speed0 and len(vs) < 10_000_000:
        k1v, k1z = accel(v, z), v
        k2v, k2z = accel(v + 0.5 * dt * k1v, z + 0.5 * dt * k1z), v + 0.5 * dt * k1v
        k3v, k3z = accel(v + 0.5 * dt * k2v, z + 0.5 * dt * k2z), v + 0.5 * dt * k2v
        k4v, k4z = accel(v + dt * k3v, z + dt * k3z), v + dt * k3v
        v += dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        z += dt / 6.0 * (k1z + 2 * k2z + 2 * k3z + k4z)
        vs.append(v)
        zs.append(z)
    speed, depth = np.array(vs), np.array(zs)
    drag = 0.5 * drag_coefficient * rho_t * area * speed**2 + b * speed + k * depth + c
    return speed, depth, drag


def fixed_depth_fit(speed: np.ndarray, depth: np.ndarray, drag: np.ndarray, rho_t: float,
                    area: float, k: float, k_err: float = 0.0) -> dict[str, float]:
    """One run's C_D and c with the depth friction held at ``k``:
    drag - k z = 1/2 C_D rho_t S v^2 + c.

    For runs at one speed (where v^2 and z are too collinear for k to be fitted), with k taken
    from a pooled fit over several speeds (:func:`pooled_depth_drag_fit`).

    Parameters
    ----------
    speed, depth, drag : array
        Samples in the fit window: speed (m/s), depth below first contact (m), drag (N).
    rho_t : float
        Bulk density of the bed, kg/m^3.
    area : float
        Cross-section S of the projectile, m^2.
    k, k_err : float
        The fixed depth coefficient and its standard error, N/m.

    Returns
    -------
    dict
        ``drag_coefficient`` (C_D), ``constant_force_N`` (c, N) and ``drag_coefficient_k_err``:
        how far C_D moves when k moves by ``k_err``.  The fit is linear in k, so this is exact:
        |dC_D/dk| k_err, with dC_D/dk = -(the v^2 coefficient of z regressed on v^2 and 1).
    """
    speed, depth, drag = (np.asarray(a, float) for a in (speed, depth, drag))
    x = design_matrix(speed, depth, rho_t, area, linear=False)[:, [0, 2]]
    coef, *_ = np.linalg.lstsq(x, drag - k * depth, rcond=None)
    slope, *_ = np.linalg.lstsq(x, depth, rcond=None)
    return {"drag_coefficient": float(coef[0]), "constant_force_N": float(coef[1]),
            "drag_coefficient_k_err": float(abs(slope[0]) * k_err)}


def fixed_depth_group_fit(series: Sequence[Series], rho_t: float, area: float, k: float,
                          k_err: float = 0.0, one_run_sd: float = math.nan) -> dict[str, Any]:
    """C_D of a group of impacts of one material with k held fixed (:func:`fixed_depth_fit`).

    Every run gets the same say: C_D and c are the means of the single-run fits.  The error
    combines the scatter over runs (sd / sqrt(n); with one run, ``one_run_sd``, the scatter of
    single impacts measured on another group, NaN if not given) and the error of k (the same
    for every run, so not reduced by averaging): err = sqrt(scatter^2 + k part^2).

    Returns
    -------
    dict
        ``runs``, ``runs_drag_coefficient`` (single-run C_D, run order), ``drag_coefficient``,
        ``constant_force_N``, ``drag_coefficient_scatter_err``, ``drag_coefficient_k_err``,
        ``drag_coefficient_err``; without a run with ``MIN_RUN_SAMPLES`` samples, only
        ``runs`` = 0 and a ``note``.
    """
    fits = [fixed_depth_fit(*r, rho_t, area, k, k_err) for r in series
            if len(r[0]) >= MIN_RUN_SAMPLES]
    n = len(fits)
    if n == 0:
        return {"runs": 0, "note": f"no run with {MIN_RUN_SAMPLES} or more samples in its fit window"}
    cd = np.array([f["drag_coefficient"] for f in fits])
    scatter = float(np.std(cd, ddof=1) / math.sqrt(n)) if n >= 2 else float(one_run_sd)
    k_part = float(np.mean([f["drag_coefficient_k_err"] for f in fits]))
    return {"runs": n, "runs_drag_coefficient": cd.tolist(), "drag_coefficient": float(cd.mean()),
            "constant_force_N": float(np.mean([f["constant_force_N"] for f in fits])),
            "drag_coefficient_scatter_err": scatter, "drag_coefficient_k_err": k_part,
            "drag_coefficient_err": float(math.hypot(scatter, k_part))}


def fit_samples(run_dir: str | Path) -> Series | None:
    """Speed (m/s), depth below first contact (m) and drag (N) inside a penetration case's fit
    window (its ``penetration.json``), or None when the case wrote none."""
    path = Path(run_dir) / "penetration.json"
    if not path.exists():
        return None
    d = json.loads(path.read_text())
    sel = np.array(d["in_fit"], bool)
    return tuple(np.array(d[key], float)[sel] for key in ("speed_m_s", "depth_m", "drag_N"))


def drag_at_depth(samples: Series, depth: float, half_width: float) -> float | None:
    """Mean drag (N) of the fit-window samples within ``half_width`` (m) of ``depth`` (m) below
    first contact, or None when none is there (the sphere stopped short, or the window ended)."""
    _, z, f = samples
    near = np.abs(z - depth) <= half_width
    return float(f[near].mean()) if near.any() else None
