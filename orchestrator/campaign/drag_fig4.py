"""Review Fig. 4 at one impact speed, from the depth-aware drag fit (``drag_fig4_depth``).

The review draws F against v for grain restitution e = 0.2 / 0.5 / 0.8 (friction mu = 0.5) and
grain friction mu = 0.1 / 0.5 / 0.8 (e = 0.5) with the lines 1/2 C_D rho_t S v^2 for
C_D = 0.5, 1, 2.  Here every penetration case of a campaign is grouped by its grains' (e, mu)
(read from the case's ``scene.toml``, so cases from several steps group together), and each
group's C_D comes from :func:`orchestrator.post.drag_depth.fixed_depth_group_fit`: the depth
friction k z held at a k measured by a pooled fit over several impact speeds (at one speed v^2
and z are too collinear to fit k), every impact one say.  A group with one impact takes as its
scatter error the aim-to-aim standard deviation of the reference group's single impacts (the
bed under the aim point is the dominant random factor); each group is also paired with the
reference group aim by aim (same bed, same aim: that randomness cancels).
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..post.drag_depth import fit_samples
from .review_figures import _drag_axes, _figure, _finished


def case_material(run_dir: str | Path) -> tuple[float, float, str]:
    """Grain restitution, grain friction and the aim point (as text) of a case's resolved scene."""
    scene = tomllib.loads((Path(run_dir) / "scene.toml").read_text())
    contact = scene.get("contact", {})
    aim = scene.get("projectile", {}).get("aim", [0.0, 0.0])
    return float(contact["restitution"]), float(contact["friction"]), str([float(a) for a in aim])


def _cases(table: pd.DataFrame) -> list[dict[str, Any]]:
    """Finished penetration cases with their (e, mu, aim), samples and scales."""
    out = []
    for _, row in _finished(table, "metric.cross_section_m2").iterrows():
        samples = fit_samples(row["run_dir"])
        if samples is None:
            continue
        e, mu, aim = case_material(row["run_dir"])
        out.append({"e": e, "mu": mu, "aim": aim, "samples": samples,
                    "rho_t": float(row["metric.bulk_density_kg_m3"]),
                    "area": float(row["metric.cross_section_m2"]),
                    "max_depth_m": float(row.get("metric.max_depth_m", math.nan))})
    return out


def _paired(single: dict[str, float], ref: dict[str, float]) -> tuple[float, int]:
    """Mean of C_D minus the reference's C_D over the aims both groups have, and how many."""
    d = [single[a] - ref[a] for a in single if a in ref]
    return (float(np.mean(d)) if d else math.nan), len(d)


def drag_fig4_groups(table: pd.DataFrame, *, depth_coefficient_N_per_m: float,
                     depth_coefficient_err_N_per_m: float = 0.0, reference_e: float = 0.5,
                     reference_mu: float = 0.5) -> pd.DataFrame:
    """One row per grain (e, mu): runs, aims, C_D with its error (scatter and k parts), c,
    the mean deepest point, and C_D paired with the reference (e, mu) at the same aims.

    ``depth_coefficient_N_per_m`` (k, N/m) and its error come from a pooled depth-aware fit
    over impact speeds (:func:`orchestrator.post.drag_depth.pooled_depth_drag_fit`).
    """
    from ..post.drag_depth import fixed_depth_fit, fixed_depth_group_fit

    cases = _cases(table)
    if not cases:
        return pd.DataFrame()
    k, k_err = depth_coefficient_N_per_m, depth_coefficient_err_N_per_m
    by: dict[tuple[float, float], list[dict[str, Any]]] = {}
    for c in cases:
        by.setdefault((c["e"], c["mu"]), []).append(c)
    single = {key: {c["aim"]: fixed_depth_fit(*c["samples"], c["rho_t"], c["area"], k)
                    ["drag_coefficient"] for c in grp} for key, grp in by.items()}
    ref_key = (reference_e, reference_mu)
    ref_cd = list(single.get(ref_key, {}).values())
    one_run_sd = float(np.std(ref_cd, ddof=1)) if len(ref_cd) >= 2 else math.nan
    rows = []
    for key, grp in by.items():
        first = grp[0]
        fit = fixed_depth_group_fit([c["samples"] for c in grp], first["rho_t"], first["area"],
                                    k, k_err, one_run_sd)
        diff, pairs = _paired(single[key], single.get(ref_key, {}))
        rows.append({"e": key[0], "mu": key[1], "aims": sorted(c["aim"] for c in grp),
                     **{n: v for n, v in fit.items() if n != "runs_drag_coefficient"},
                     "max_depth_m": float(np.nanmean([c["max_depth_m"] for c in grp])),
                     "paired_diff": diff, "paired_runs": pairs, "one_run_sd": one_run_sd,
                     "bulk_density_kg_m3": first["rho_t"], "cross_section_m2": first["area"],
                     "_samples": [c["samples"] for c in grp]})
    return pd.DataFrame(rows).sort_values(["mu", "e"], ignore_index=True)


def _binned(v: np.ndarray, f: np.ndarray, runs: int, bins: int = 11
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bin centres (m/s), mean drag (N) and its error (sd / sqrt(runs)) over ``bins`` speed bins."""
    edges = np.linspace(v.min(), v.max(), bins + 1)
    idx = np.clip(np.digitize(v, edges) - 1, 0, bins - 1)
    mean = np.array([f[idx == i].mean() if (idx == i).any() else np.nan for i in range(bins)])
    sem = np.array([f[idx == i].std() / math.sqrt(runs) if (idx == i).any() else np.nan
                    for i in range(bins)])
    return 0.5 * (edges[1:] + edges[:-1]), mean, sem


def _panel(ax: Any, groups: pd.DataFrame, vary: str) -> None:
    """One panel: each group's binned drag and its fitted 1/2 C_D rho_t S v^2 + c."""
    vmax = 0.0
    for _, g in groups.iterrows():
        v = np.concatenate([s[0] for s in g["_samples"]])
        f = np.concatenate([s[2] for s in g["_samples"]])
        centre, mean, sem = _binned(v, f, int(g["runs"]))
        line = ax.errorbar(centre, mean, yerr=sem, fmt="o", ms=3, capsize=2,
                           label=f"{vary} = {g[vary]:g} ({g['runs']} run{'s' * (g['runs'] > 1)}): C_D = "
                                 f"{g['drag_coefficient']:.2g} +- {g['drag_coefficient_err']:.2g}")
        vv = np.linspace(0.0, v.max(), 100)
        rho_s = g["bulk_density_kg_m3"] * g["cross_section_m2"]
        ax.plot(vv, 0.5 * g["drag_coefficient"] * rho_s * vv**2 + g["constant_force_N"], "-",
                color=line[0].get_color(), lw=0.8)
        vmax = max(vmax, float(v.max()))
    rho_s = groups.iloc[0]["bulk_density_kg_m3"] * groups.iloc[0]["cross_section_m2"]
    fixed = "mu" if vary == "e" else "e"
    _drag_axes(ax, rho_s, vmax, f"grain {vary} at {fixed} = {groups.iloc[0][fixed]:g}")


def drag_fig4_depth(table: pd.DataFrame, *, depth_coefficient_N_per_m: float,
                    depth_coefficient_err_N_per_m: float = 0.0, reference_e: float = 0.5,
                    reference_mu: float = 0.5) -> Any:
    """Fig. 4 as the review draws it: left, the groups at mu = ``reference_mu`` (e varied);
    right, those at e = ``reference_e`` (mu varied); binned drag against speed, the fitted
    speed part 1/2 C_D rho_t S v^2 + c of each group (k z, held fixed, is left off the line),
    and the review's C_D = 0.5, 1, 2 lines.  None when no penetration case finished."""
    groups = drag_fig4_groups(table, depth_coefficient_N_per_m=depth_coefficient_N_per_m,
                              depth_coefficient_err_N_per_m=depth_coefficient_err_N_per_m,
                              reference_e=reference_e, reference_mu=reference_mu)
    if groups.empty or "drag_coefficient" not in groups.columns:
        return None
    groups = groups[groups["runs"] > 0]
    fig, axes = _figure(ncols=2)
    for ax, vary, fixed, value in ((axes[0], "e", "mu", reference_mu),
                                   (axes[1], "mu", "e", reference_e)):
        sel = groups[np.isclose(groups[fixed], value)].sort_values(vary)
        if not sel.empty:
            _panel(ax, sel, vary)
    return fig
