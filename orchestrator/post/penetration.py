"""Granular drag on a penetrating sphere: fit F(v) = 1/2 C_D rho_t S v^2 + b v + c (review Fig. 4).

The projectile's record (``projectile.txt``: step, position, velocity, total force) gives the
contact force F_c = F - m g; the drag is its component against the motion, -F_c . v/|v|.  Depth is
measured from the projectile's height at first contact with the bed: the first record whose
contact force exceeds ``CONTACT_FORCE_FRACTION`` of its weight (or 1e-9 N without gravity) and
that opens a contact lasting ``MIN_BED_CONTACT_RADII`` projectile radii of travel (a shorter one,
followed by more than ``CONTACT_GAP_RADII`` of free flight, is a stray grain met above the bed:
one such grain 7 mm above the surface put the fit window of a 70 m/s impact into free flight).  The fit uses the
samples from ``penetration.fit_from_depth`` projectile radii below first contact (default 0.5:
during entry the force is a collisional spike on a growing cap, several times 1/2 rho_t S v^2,
not drag) until the projectile first stops moving into the bed (a
rebounding projectile is not in steady drag), while the speed is above
``FIT_MIN_SPEED_FRACTION`` of the impact speed (the last, quasi-static stage is set by
depth-dependent friction, not by speed).  Uncertainties come from a moving-block
bootstrap over the time series, because successive force samples are strongly correlated.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..physics.gravity import gravity_vector
from .crater import bed_bulk_density, bed_solid_fraction
from .support import fit_problem, set_missing, set_support
from .track import read_track

FIT_MIN_SPEED_FRACTION = 0.1
CONTACT_FORCE_FRACTION = 0.01
#: A contact counts as the bed once it has lasted this travel of the projectile (in projectile
#: radii); a gap of free flight shorter than ``CONTACT_GAP_RADII`` (0.2 R: one grain diameter at
#: D/d = 10) does not end it: that is the surface's roughness (a grain lying on top of the
#: surface layer, kicked down or away), while a longer one follows a grain lying clear of the bed.
MIN_BED_CONTACT_RADII = 0.1
CONTACT_GAP_RADII = 0.2
BOOTSTRAP_SAMPLES = 300
#: Fewest samples in a fit window for the fit to be made.
MIN_FIT_SAMPLES = 10


def drag_series(track: dict[str, np.ndarray], mass: float, gravity: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Speed (m/s) and drag force opposing the motion (N) of every record."""
    v = np.column_stack([track["vx"], track["vy"], track["vz"]])
    f = np.column_stack([track["fx"], track["fy"], track["fz"]]) - mass * gravity
    speed = np.linalg.norm(v, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        drag = -np.einsum("ij,ij->i", f, v) / speed
    return speed, drag


def fit_drag(speed: np.ndarray, drag: np.ndarray, rho_t: float, area: float,
             linear: bool = True) -> np.ndarray:
    """Least-squares (C_D, b, c) of drag = 1/2 C_D rho_t S v^2 + b v + c.

    ``linear=False`` fits b = 0 (returned as 0): over a speed range of a few x the three basis
    functions are nearly collinear, so C_D and b trade off; without b, C_D is better determined
    (the inertial-plus-friction form of Katsuragi & Durian, docs/physics.md §2).
    """
    cols = [0.5 * rho_t * area * speed**2, speed, np.ones_like(speed)]
    if not linear:
        del cols[1]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), drag, rcond=None)
    return coef if linear else np.array([coef[0], 0.0, coef[1]])


#: The coefficients of a drag fit (None, with the reason, when the fit cannot be made; their
#: ``*_err`` and ``fit_speed_range_m_s`` are None then too).
FIT_METRICS = ("drag_coefficient", "linear_coefficient_N_s_per_m", "constant_force_N")


def _fit_missing(out: dict[str, Any], reason: str) -> None:
    """Mark the drag fit as not made, for ``reason``."""
    set_missing(out, reason, *FIT_METRICS)
    out.update(drag_coefficient_err=None, linear_coefficient_err=None, constant_force_err=None,
               fit_speed_range_m_s=None)


def drag_fit_problem(speed: np.ndarray, rho_t: float, area: float, linear: bool = True,
                     min_samples: int = MIN_FIT_SAMPLES) -> str | None:
    """Why the drag fit of :func:`fit_drag` cannot be made on these samples, or None.

    Parameters
    ----------
    speed : (n,) array
        Speeds of the samples in the fit window, m/s.
    rho_t, area : float
        Bulk density (kg/m^3) and cross-section (m^2), which scale the v^2 column.
    linear : bool
        Whether the fit has the b v term (3 parameters, else 2).
    min_samples : int
        Fewest samples accepted (successive samples are correlated, so this is well above
        the number of parameters).
    """
    speed = np.asarray(speed, dtype=float)
    if len(speed) < min_samples:
        return f"{len(speed)} samples in the fit window, below the minimum of {min_samples}"
    cols = [0.5 * rho_t * area * speed**2, speed, np.ones_like(speed)]
    names = ["1/2 rho S v^2", "v", "1"]
    if not linear:
        del cols[1], names[1]
    return fit_problem(np.column_stack(cols), names)


def block_bootstrap(speed: np.ndarray, drag: np.ndarray, rho_t: float, area: float,
                    rng: np.random.Generator, samples: int = BOOTSTRAP_SAMPLES) -> np.ndarray:
    """Standard deviations of (C_D, b, c) from a moving-block bootstrap (block ~ n^(1/3))."""
    n = len(speed)
    block = max(2, int(round(n ** (1.0 / 3.0))) * 2)
    starts_max = n - block
    if starts_max <= 0:
        return np.full(3, np.nan)
    fits = []
    for _ in range(samples):
        starts = rng.integers(0, starts_max + 1, size=math.ceil(n / block))
        idx = (starts[:, None] + np.arange(block)[None, :]).ravel()[:n]
        fits.append(fit_drag(speed[idx], drag[idx], rho_t, area))
    return np.std(np.array(fits), axis=0, ddof=1)


def analyse_penetration(case: Path, bed_dir: Path, scene: Any, context: Any,
                        dt: float) -> dict[str, Any]:
    """Drag-law fit and penetration depth of a penetration case; writes PNG plots.

    ``context``: the penetration's deck context
    (:class:`orchestrator.kinds.penetration.PenetrationDeck`); its ``projectile.mass`` (kg)
    is read.
    """
    p = scene.projectile
    mass = context.projectile.mass
    g = gravity_vector(scene)
    track = read_track(case / "projectile.txt")
    if track is None or len(track["step"]) == 0:
        out = {"max_depth_m": None, "fit": None, "samples_in_fit": 0}
        _fit_missing(out, "no projectile record (projectile.txt)")
        set_missing(out, "no projectile record (projectile.txt)", "max_depth_m")
        return out
    speed, drag = drag_series(track, mass, g)
    f_c = np.column_stack([track["fx"], track["fy"], track["fz"]]) - mass * g
    touching = np.linalg.norm(f_c, axis=1) > max(CONTACT_FORCE_FRACTION * mass * np.linalg.norm(g), 1e-9)
    if not touching.any():
        out = {"max_depth_m": 0.0, "fit": None, "samples_in_fit": 0}
        set_support(out, "drag_coefficient", samples=0, parameters=3, min_samples=MIN_FIT_SAMPLES)
        _fit_missing(out, "the projectile never touched the bed")
        return out
    position = np.column_stack([track["x"], track["y"], track["z"]])
    first = first_bed_contact(touching, position, p.radius)
    depth = track["z"][first] - track["z"]
    rho_t = bed_bulk_density(bed_dir)
    area = math.pi * p.radius**2
    # the penetration phase: from first contact until the projectile first stops moving
    # into the bed (a rebounding projectile is not in steady drag any more)
    v = np.column_stack([track["vx"], track["vy"], track["vz"]])
    inward = v[first] / max(np.linalg.norm(v[first]), 1e-300)
    k = np.arange(len(speed))
    outward = np.flatnonzero((k > first) & (v @ inward <= 0.0))
    end = int(outward[0]) if outward.size else len(speed) - 1
    fit_depth = scene.penetration.fit_from_depth * p.radius
    sel = (k >= first) & (k <= end) & (speed > FIT_MIN_SPEED_FRACTION * p.speed) \
        & (depth >= fit_depth) & np.isfinite(drag)
    rebound = float(max(0.0, depth[end] - depth[end:].min()))
    out: dict[str, Any] = {"bulk_density_kg_m3": rho_t, "cross_section_m2": area,
                           "contact_speed_m_s": float(speed[first]),
                           "max_depth_m": float(depth.max()), "final_depth_m": float(depth[-1]),
                           "final_speed_m_s": float(speed[-1]), "samples_in_fit": int(sel.sum()),
                           "first_stop_depth_m": float(depth[end]),
                           "rebound_height_m": rebound, "rebounded": bool(rebound > p.radius),
                           "fit_from_depth_m": fit_depth,
                           "speed_at_fit_depth_m_s": _speed_at_depth(depth, speed, first, fit_depth)}
    set_support(out, "drag_coefficient", samples=int(sel.sum()), parameters=3,
                min_samples=MIN_FIT_SAMPLES, records_in_contact=int(end - first + 1),
                bulk_density_from=bed_solid_fraction(bed_dir)[1])
    problem = drag_fit_problem(speed[sel], rho_t, area)
    if problem is not None:
        out["fit"] = None
        if end - first < MIN_FIT_SAMPLES:
            problem += (f" (the projectile stopped moving into the bed {end - first} records "
                        "after first contact)")
        _fit_missing(out, problem)
        return out
    coef = fit_drag(speed[sel], drag[sel], rho_t, area)
    err = block_bootstrap(speed[sel], drag[sel], rho_t, area, np.random.default_rng(scene.seed))
    out.update({"drag_coefficient": float(coef[0]), "drag_coefficient_err": float(err[0]),
                "linear_coefficient_N_s_per_m": float(coef[1]), "linear_coefficient_err": float(err[1]),
                "constant_force_N": float(coef[2]), "constant_force_err": float(err[2]),
                "fit_speed_range_m_s": [float(speed[sel].min()), float(speed[sel].max())]})
    _plots(case, speed, drag, sel, coef, rho_t, area, depth, track["step"] * dt, out)
    (case / "penetration.json").write_text(json.dumps({
        "time_s": (track["step"] * dt).tolist(), "depth_m": depth.tolist(),
        "speed_m_s": speed.tolist(), "drag_N": drag.tolist(), "in_fit": sel.tolist()}))
    return out


def first_bed_contact(touching: np.ndarray, position: np.ndarray, radius: float) -> int:
    """Index of the record where the contact with the bed begins.

    Parameters
    ----------
    touching : (K,) bool array
        Whether the projectile is in contact at each record.
    position : (K, 3) array
        The projectile's centre at each record, m; the travel is measured along z only (a
        periodic jump in x or y is no travel).
    radius : float
        Projectile radius R, m.

    Returns
    -------
    int
        The first record of the first run of touching records (gaps of less than
        ``CONTACT_GAP_RADII`` R of travel merged) in which the projectile travels at least
        ``MIN_BED_CONTACT_RADII`` R while touching; the first touching record when no run
        lasts that long.
    """
    on = np.flatnonzero(touching)
    if on.size == 0:
        raise ValueError("the projectile never touched anything")
    step = np.abs(np.diff(position[:, 2]))   # vertical travel per record, m
    travel = np.concatenate([[0.0], np.cumsum(step)])
    start, in_contact = int(on[0]), 0.0      # in_contact: travel between touching records
    for a, b in zip(on[:-1], on[1:]):
        if b == a + 1:
            in_contact += travel[b] - travel[a]
        elif travel[b] - travel[a] >= CONTACT_GAP_RADII * radius:
            if in_contact >= MIN_BED_CONTACT_RADII * radius:
                return start
            start, in_contact = int(b), 0.0   # it ended in free flight: a stray grain
    return start if in_contact >= MIN_BED_CONTACT_RADII * radius else int(on[0])


def _speed_at_depth(depth: np.ndarray, speed: np.ndarray, first: int, target: float) -> float | None:
    """Speed (m/s) when the projectile first reaches ``target`` depth (m), None if never."""
    reached = np.flatnonzero((np.arange(len(depth)) >= first) & (depth >= target))
    return float(speed[reached[0]]) if reached.size else None


def _plots(case: Path, speed, drag, sel, coef, rho_t, area, depth, time, m) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.8))
    a1.plot(speed[sel], drag[sel], ".", ms=2, alpha=0.5, label="DEM (in fit)")
    a1.plot(speed[~sel], drag[~sel], ".", ms=2, alpha=0.3, color="0.6", label="DEM (outside fit)")
    v = np.linspace(0, speed[sel].max(), 100)
    a1.plot(v, 0.5 * coef[0] * rho_t * area * v**2 + coef[1] * v + coef[2], "k-",
            label=f"fit: C_D = {m['drag_coefficient']:.2f} ± {m['drag_coefficient_err']:.2f}")
    for cd, ls in ((0.5, ":"), (1.0, "--"), (2.0, "-.")):
        a1.plot(v, 0.5 * cd * rho_t * area * v**2, ls, color="tab:red", lw=0.8,
                label=f"1/2 C_D rho S v^2, C_D = {cd:g}")
    a1.set_xlabel("speed (m/s)")
    a1.set_ylabel("drag force (N)")
    a1.legend(fontsize=6)
    a2.plot(time * 1e3, depth * 1e3)
    a2.set_xlabel("time (ms)")
    a2.set_ylabel("depth below first contact (mm)")
    fig.tight_layout()
    fig.savefig(case / "drag.png", dpi=120)
    plt.close(fig)


def pooled_drag_fit(series: list[tuple[np.ndarray, np.ndarray]], rho_t: float,
                    area: float) -> dict[str, Any]:
    """One drag fit over several independent penetrations (an ensemble of impacts).

    The force on a sphere a few grains wide fluctuates with the force chains it meets, so one
    run's fit is noisy; pooling runs averages those out.  The pooled coefficients come from one
    least-squares fit over every run's samples; their standard errors from the scatter of the
    single-run fits, sd / sqrt(n) (runs are independent, samples within a run are not), with a
    95 % interval from Student's t with n - 1 degrees of freedom.  (A bootstrap over runs
    covered the truth in only 79 % of synthetic 4-run ensembles at 2 sigma, this error in 86 %,
    as t with 3 degrees of freedom predicts: ``tests/test_drag_ensemble.py``.)

    Parameters
    ----------
    series : list of (speed, drag)
        Per run, the samples inside its fit window: speed (m/s) and drag (N).
    rho_t : float
        Bulk density of the bed, kg/m^3.
    area : float
        Cross-section S of the projectile, m^2.

    Returns
    -------
    dict
        ``runs``, ``samples``; ``drag_coefficient``, ``linear_coefficient_N_s_per_m`` (b, N s/m),
        ``constant_force_N`` (c, N) of the pooled fit; their ``*_err`` (standard errors, NaN
        below 2 runs) and ``drag_coefficient_ci95`` (half-width of the 95 % interval); the same
        with suffix ``_no_linear`` for the fit with b = 0, and its single-run C_D in run order
        (``runs_drag_coefficient_no_linear``, runs with fewer than ``MIN_FIT_SAMPLES`` left out,
        counted in ``runs_left_out``).  With no run left, or collinear pooled columns, the
        coefficients are absent and ``missing["drag_coefficient"]`` says why.
    """
    from scipy.stats import t as student_t

    runs = [(np.asarray(v, float), np.asarray(f, float)) for v, f in series
            if len(v) >= MIN_FIT_SAMPLES]
    out: dict[str, Any] = {"runs": len(runs), "samples": int(sum(len(v) for v, _ in runs)),
                           "runs_left_out": len(series) - len(runs)}
    if not runs:
        out["missing"] = {"drag_coefficient": f"no run with {MIN_FIT_SAMPLES} or more samples "
                                              "in its fit window"}
        return out
    v_all = np.concatenate([v for v, _ in runs])
    f_all = np.concatenate([f for _, f in runs])
    problem = drag_fit_problem(v_all, rho_t, area)
    if problem is not None:  # the coefficients are left out, as with no run at all
        out["missing"] = {"drag_coefficient": problem}
        return out
    n = len(runs)
    for linear, suffix in ((True, ""), (False, "_no_linear")):
        coef = fit_drag(v_all, f_all, rho_t, area, linear)
        err, ci = np.full(3, np.nan), math.nan
        single = np.array([fit_drag(v, f, rho_t, area, linear) for v, f in runs])
        if not linear:
            out["runs_drag_coefficient_no_linear"] = single[:, 0].tolist()
        if n >= 2:
            err = np.std(single, axis=0, ddof=1) / math.sqrt(n)
            ci = float(student_t.ppf(0.975, n - 1) * err[0])
        out.update({f"drag_coefficient{suffix}": float(coef[0]),
                    f"drag_coefficient{suffix}_err": float(err[0]),
                    f"drag_coefficient{suffix}_ci95": ci,
                    f"constant_force{suffix}_N": float(coef[2]),
                    f"constant_force{suffix}_err": float(err[2])})
        if linear:
            out.update({"linear_coefficient_N_s_per_m": float(coef[1]),
                        "linear_coefficient_err": float(err[1])})
    return out
