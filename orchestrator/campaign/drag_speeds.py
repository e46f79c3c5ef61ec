"""The speed ensemble of penetration drag: one depth-aware fit pooled over impact speeds
(``drag_speed_ensemble``).

Inside one impact the sphere slows as it sinks, so speed and depth are almost perfectly
anti-correlated and one trajectory cannot tell inertia (1/2 C_D rho_t S v^2) from a friction
growing with depth (k z).  Impacts at several speeds pass the same depth at different speeds;
:func:`orchestrator.post.drag_depth.pooled_depth_drag_fit` fits
F(v, z) = 1/2 C_D rho_t S v^2 + k z + c over all of them, every impact one say, with jackknife
errors over impacts.  The k it finds is what ``drag_fig4_depth`` holds fixed at one speed.
"""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..post.drag_depth import fit_samples, pooled_depth_drag_fit
from .drag_fig4 import _binned
from .review_figures import _drag_axes, _figure, _finished


def speed_ensemble_fit(table: pd.DataFrame) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The pooled depth-aware fit over a campaign's finished penetration cases, and the cases.

    Returns
    -------
    fit : dict
        :func:`~orchestrator.post.drag_depth.pooled_depth_drag_fit`'s result (C_D, k in N/m,
        c in N, their jackknife errors and 95 % half-widths, runs, samples, the v^2-z
        correlation), plus ``bulk_density_kg_m3`` and ``cross_section_m2``; empty without cases.
    cases : list of dict
        Per case: ``speed`` (the impact speed, m/s: the scene's ``projectile.speed``, or the
        first fitted sample's where the case folder has no scene), ``samples`` (speed m/s,
        depth m, drag N in the fit window).
    """
    rows = _finished(table, "metric.cross_section_m2")
    cases = []
    for _, row in rows.iterrows():
        samples = fit_samples(row["run_dir"])
        if samples is not None and len(samples[0]):
            cases.append({"samples": samples, "run_dir": row["run_dir"],
                          "rho_t": float(row["metric.bulk_density_kg_m3"]),
                          "area": float(row["metric.cross_section_m2"])})
    if not cases:
        return {}, []
    rho_t = float(np.mean([c["rho_t"] for c in cases]))
    area = cases[0]["area"]
    fit = pooled_depth_drag_fit([c["samples"] for c in cases], rho_t, area)
    fit.update(bulk_density_kg_m3=rho_t, cross_section_m2=area)
    for c in cases:
        c["speed"] = _impact_speed(c)
    return fit, cases


def _impact_speed(case: dict[str, Any]) -> float:
    """The case's nominal impact speed (m/s) from its ``scene.toml``; the fit window's first
    speed where there is none (the window starts 0.5 R down, where impacts at one nominal
    speed have slowed by different amounts)."""
    path = Path(case["run_dir"]) / "scene.toml"
    if path.exists():
        speed = tomllib.loads(path.read_text()).get("projectile", {}).get("speed")
        if speed is not None:
            return float(speed)
    return float(case["samples"][0][0])


def _speed_groups(cases: list[dict[str, Any]], tolerance: float = 0.05) -> list[list[dict[str, Any]]]:
    """Cases grouped by impact speed: a case joins the group whose first speed is within
    ``tolerance`` (relative) of its own."""
    groups: list[list[dict[str, Any]]] = []
    for c in sorted(cases, key=lambda c: c["speed"]):
        if groups and c["speed"] <= (1.0 + tolerance) * groups[-1][0]["speed"]:
            groups[-1].append(c)
        else:
            groups.append([c])
    return groups


def drag_speed_ensemble(table: pd.DataFrame) -> Any:
    """Two panels from the pooled depth-aware fit.  Left: the drag with the fitted depth part
    taken off, F - k z, binned against speed per group of impact speeds, with the fitted
    1/2 C_D rho_t S v^2 + c and the review's C_D = 0.5 / 1 / 2 lines.  Right: the drag with the
    fitted speed part taken off, F - 1/2 C_D rho_t S v^2, against depth, with the fitted
    k z + c.  None when no penetration case finished or the fit has no C_D."""
    fit, cases = speed_ensemble_fit(table)
    if "drag_coefficient" not in fit:
        return None
    cd, k, c = fit["drag_coefficient"], fit["depth_coefficient_N_per_m"], fit["constant_force_N"]
    rho_s = fit["bulk_density_kg_m3"] * fit["cross_section_m2"]
    fig, (left, right) = _figure(ncols=2)
    vmax, zmax = 0.0, 0.0
    for group in _speed_groups(cases):
        v = np.concatenate([g["samples"][0] for g in group])
        z = np.concatenate([g["samples"][1] for g in group])
        f = np.concatenate([g["samples"][2] for g in group])
        label = f"{len(group)} impact{'s' * (len(group) > 1)} from {group[0]['speed']:.0f} m/s"
        centre, mean, sem = _binned(v, f - k * z, len(group))
        line = left.errorbar(centre, mean, yerr=sem, fmt="o", ms=3, capsize=2, label=label)
        right.plot(z * 1e3, f - 0.5 * cd * rho_s * v**2, ".", ms=1, alpha=0.4,
                   color=line[0].get_color(), label=label)
        vmax, zmax = max(vmax, float(v.max())), max(zmax, float(z.max()))
    vv = np.linspace(0.0, vmax, 100)
    left.plot(vv, 0.5 * cd * rho_s * vv**2 + c, "r-", lw=1.0,
              label=f"fit: C_D = {cd:.2g} +- {fit['drag_coefficient_err']:.2g}")
    _drag_axes(left, rho_s, vmax, f"F - k z, pooled over {fit['runs']} impacts "
                                  f"(corr(v^2, z) = {fit['speed_depth_correlation']:.2f})")
    left.set_ylabel("drag force - k z (N)")
    zz = np.linspace(0.0, zmax, 50)
    right.plot(zz * 1e3, k * zz + c, "r-", lw=1.0,
               label=f"fit: k = {k:.3g} +- {fit['depth_coefficient_err']:.2g} N/m, "
                     f"c = {c:.3g} +- {fit['constant_force_err']:.2g} N")
    right.set_xlabel("depth below first contact (mm)")
    right.set_ylabel("drag force - 1/2 C_D rho S v^2 (N)")
    right.set_title("the depth part of the same fit")
    right.legend(fontsize=5)
    return fig
