"""Dust-aggregate figures and tables from campaign tables (the review's section 6).

* ``dust_growth`` (6.2, eq. 12): mean net growth L1/N_big - 1 over impact parameters against
  u / sqrt(E_break/m), one line per (material, size), with each size's u_crit (the zero
  crossing, :mod:`orchestrator.post.growth`); and u_crit / sqrt(E_break/m) against aggregate
  size beside eq. 12's 20.
* ``dust_ejecta`` (6.4, eq. 13): ejecta mass (grains outside the largest remnant) against
  M_proj u / u_crit with u_crit = 20 sqrt(E_break/m), the fitted power law
  (:mod:`orchestrator.post.dust_ejecta`) and eq. 13.
* ``dust_regime`` (section 6 overview): every aggregate case of this and the named other
  campaigns (found beside this one in the run root) as its outcome class, against the impact
  energy over E_roll and the filling factor of the aggregates before the collision.

Definitions (docs/physics.md, sections 3 and 4): E_break = 1.54 F_c delta_c (eq. 10), E_roll =
12 pi^2 gamma R xi_crit (eq. 11), m the grain mass; impact energy E_imp = (1/2) mu u^2 with the
reduced mass mu = m N_a N_b / (N_a + N_b) and u the relative speed; filling factor phi = N r^3 /
R_c^3, R_c = sqrt(5/3) R_g.
"""
from __future__ import annotations

import functools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

#: The metric that marks a finished aggregate case.
AGGREGATE_METRIC = "metric.largest_remnant_over_larger_aggregate"
#: Columns tried, in order, for the filling factor of the aggregates before the collision.
FILLING_FACTOR_COLUMNS = ("metric.initial_filling_factor", "metric.aggregate_filling_factor",
                          "metric.measured_filling_factor", "metric.filling_factor")
#: Columns tried, in order, for the impact energy over E_roll (computed from the scene if none).
ENERGY_COLUMNS = ("metric.impact_energy_over_e_roll", "metric.e_imp_over_e_roll")
#: The review's critical growth speed over sqrt(E_break/m) (eq. 12).
EQ12_FACTOR = 20.0


@functools.lru_cache(maxsize=4096)
def case_setup(run_dir: str) -> dict[str, Any]:
    """The aggregate set-up of a finished case (from its ``scene.toml``) and its grain
    constants: ``material``, ``structure``, ``n_a``, ``n_b``, ``speed`` (m/s),
    ``impact_parameter`` (over R_c,a + R_c,b), ``mass`` (kg), ``e_break``, ``e_roll`` (J),
    ``speed_scale`` = sqrt(E_break/m) (m/s)."""
    import jkr_kernel

    from ..scene import load_scene
    from ..scene.validate import resolve_material

    scene = load_scene(Path(run_dir) / "scene.toml")
    a = scene.aggregates
    mat = resolve_material(scene, a.material)
    km = jkr_kernel.Material(radius=a.radius, density=mat.density,
                             youngs_modulus=mat.youngs_modulus, poisson=mat.poisson_ratio,
                             surface_energy=mat.surface_energy)
    return {"material": a.material, "structure": a.structure, "n_a": a.sizes[0],
            "n_b": a.sizes[1], "speed": a.speed, "impact_parameter": a.impact_parameter,
            "mass": km.mass, "e_break": km.e_break, "e_roll": km.e_roll,
            "speed_scale": math.sqrt(km.e_break / km.mass)}


def _first(row: pd.Series, columns: tuple[str, ...]) -> tuple[float, str | None]:
    for c in columns:
        if c in row.index and pd.notna(row[c]):
            return float(row[c]), c
    return math.nan, None


def _setup_or_none(row: pd.Series) -> dict[str, Any] | None:
    """:func:`case_setup` of the row's run directory, None when its scene cannot be read (a
    case of another version's scene model, or a folder that is gone)."""
    from ..errors import OrchestratorError

    try:
        return case_setup(str(row["run_dir"]))
    except (OSError, OrchestratorError, ValueError, AttributeError):
        return None


def aggregate_cases(table: pd.DataFrame) -> pd.DataFrame:
    """One row per finished aggregate case with its set-up and the derived quantities:
    ``growth`` (L1/N_big - 1), ``ejecta`` (grains outside the largest remnant),
    ``u_over_scale`` (u / sqrt(E_break/m)), ``e_imp_over_e_roll``, ``filling_factor`` (before the
    collision; ``filling_factor_column`` says which column), ``outcome``, ``converged``."""
    if table.empty or "status" not in table.columns or AGGREGATE_METRIC not in table.columns:
        return pd.DataFrame()
    rows = table[(table["status"] == "finished") & table[AGGREGATE_METRIC].notna()]
    out = []
    for _, row in rows.iterrows():
        s = _setup_or_none(row)
        energy, _ = _first(row, ENERGY_COLUMNS)
        phi, phi_col = _first(row, FILLING_FACTOR_COLUMNS)
        if s is None:  # a scene this version cannot read: only what the row itself says
            if math.isfinite(energy):
                out.append({"campaign": row.get("campaign"), "case_id": row["case_id"],
                            "e_imp_over_e_roll": energy, "filling_factor": phi,
                            "filling_factor_column": phi_col,
                            "outcome": str(row.get("metric.outcome", "?"))})
            continue
        n_big, n_tot = max(s["n_a"], s["n_b"]), s["n_a"] + s["n_b"]
        mu = s["mass"] * s["n_a"] * s["n_b"] / n_tot
        if math.isnan(energy):
            energy = 0.5 * mu * s["speed"] ** 2 / s["e_roll"]
        frac = row.get("metric.largest_remnant_mass_fraction")
        largest = float(row[AGGREGATE_METRIC])
        ejecta = round(n_tot * (1.0 - float(frac))) if frac is not None and pd.notna(frac) \
            else round(n_tot - largest * n_big)
        out.append({**s, "campaign": row.get("campaign"), "case_id": row["case_id"],
                    "n_big": n_big, "n_proj": min(s["n_a"], s["n_b"]),
                    "growth": largest - 1.0, "largest": largest, "ejecta": ejecta,
                    "u_over_scale": s["speed"] / s["speed_scale"],
                    "e_imp_over_e_roll": energy, "filling_factor": phi,
                    "filling_factor_column": phi_col,
                    "outcome": str(row.get("metric.outcome", "?")),
                    "converged": row.get("metric.converged")})
    return pd.DataFrame(out)


def _with_set_up(cases: pd.DataFrame) -> pd.DataFrame:
    """The cases whose scene was read (sizes, speed and grain constants known)."""
    if cases.empty or "n_a" not in cases.columns:
        return pd.DataFrame()
    return cases[cases["n_a"].notna()].astype({"n_a": int, "n_b": int, "n_big": int,
                                                "n_proj": int})


def growth_thresholds(table: pd.DataFrame, *, samples: int = 2000) -> pd.DataFrame:
    """u_crit of every (material, structure, sizes) group of equal aggregates: the zero crossing
    of the mean net growth over impact parameters
    (:func:`orchestrator.post.growth.growth_threshold`), in m/s and over sqrt(E_break/m), with
    the bootstrap standard deviation and 16-84 % range."""
    from ..post.growth import growth_threshold

    cases = _with_set_up(aggregate_cases(table))
    if cases.empty:
        return pd.DataFrame()
    out = []
    for (mat, struct, na, nb), grp in cases.groupby(["material", "structure", "n_a", "n_b"]):
        res = growth_threshold(grp["speed"].to_numpy(), grp["growth"].to_numpy(),
                               grp["impact_parameter"].to_numpy(), samples=samples)
        scale = float(grp["speed_scale"].iloc[0])
        out.append({"material": mat, "structure": struct, "n_a": na, "n_b": nb,
                    "cases": len(grp), "impact_parameters": res.impact_parameters,
                    "speeds": ", ".join(f"{u:g}" for u in res.speeds),
                    "u_crit_m_s": res.u_crit, "u_crit_err_m_s": res.error,
                    "u_crit_low_m_s": res.low, "u_crit_high_m_s": res.high,
                    "bracket_m_s": res.bracket, "no_crossing_fraction": res.no_crossing_fraction,
                    "speed_scale_m_s": scale, "u_crit_over_scale": res.u_crit / scale,
                    "u_crit_over_scale_err": res.error / scale,
                    "not_converged": int(sum(_known_false(c) for c in grp["converged"])),
                    "_result": res})
    return pd.DataFrame(out)


def _known_false(value: Any) -> bool:
    return value is not None and bool(pd.notna(value)) and not bool(value)


def _figure(ncols: int = 1):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5 * ncols, 4.4))
    return fig, [fig.add_subplot(1, ncols, k + 1) for k in range(ncols)]


def dust_growth(table: pd.DataFrame) -> Any:
    """Eq. 12: mean net growth against u / sqrt(E_break/m) per (material, size), and
    u_crit / sqrt(E_break/m) against size with eq. 12's 20."""
    th = growth_thresholds(table)
    if th.empty:
        return None
    fig, (ax, bx) = _figure(2)
    for _, g in th.iterrows():
        res = g["_result"]
        x = res.speeds / g["speed_scale_m_s"]
        label = (f"{g['material']} {g['n_a']}+{g['n_b']} ({g['impact_parameters']} b): "
                 f"{g['u_crit_over_scale']:.3g} +- {g['u_crit_over_scale_err']:.2g}")
        line = ax.errorbar(x, res.mean, yerr=res.sem, fmt="o-", ms=3, capsize=2, lw=0.8,
                           label=label)
        if math.isfinite(g["u_crit_over_scale"]):
            ax.plot([g["u_crit_over_scale"]], [0.0], "|", ms=14, color=line[0].get_color())
    ax.axhline(0.0, color="0.5", lw=0.6, ls=":")
    ax.axvline(EQ12_FACTOR, color="k", lw=0.8, ls="--", label="eq. 12: 20")
    ax.set_xlabel("u / sqrt(E_break / m)")
    ax.set_ylabel("mean over b of L1 / N_big - 1")
    ax.set_title("net growth, averaged over impact parameters")
    ax.legend(fontsize=6)
    for mat, g in th.groupby("material"):
        ok = g[np.isfinite(g["u_crit_over_scale"])]
        bx.errorbar(ok["n_a"], ok["u_crit_over_scale"], yerr=ok["u_crit_over_scale_err"],
                    fmt="o-", capsize=3, label=str(mat))
    bx.axhline(EQ12_FACTOR, color="k", lw=0.8, ls="--", label="eq. 12")
    bx.set_xscale("log")
    top = np.nanmax((th["u_crit_over_scale"] + th["u_crit_over_scale_err"]).to_numpy(float),
                    initial=0.0)
    bx.set_ylim(0, max(1.25 * EQ12_FACTOR, 1.1 * top))
    bx.set_xlabel("grains per aggregate")
    bx.set_ylabel("u_crit / sqrt(E_break / m)")
    bx.set_title("critical growth speed against size")
    bx.legend(fontsize=7)
    return fig


def ejecta_fit(table: pd.DataFrame, *, min_u_over_u_crit: float = 0.0
               ) -> tuple[pd.DataFrame, Any]:
    """The aggregate cases with ``x`` = (M_proj / m)(u / u_crit), u_crit = 20 sqrt(E_break/m),
    and the power-law fit of the ejecta of those with u / u_crit >= ``min_u_over_u_crit``
    (:func:`orchestrator.post.dust_ejecta.fit_ejecta`; None with fewer than three cases with
    ejecta)."""
    from ..post.dust_ejecta import fit_ejecta

    cases = _with_set_up(aggregate_cases(table))
    if cases.empty:
        return cases, None
    su = cases["u_over_scale"] / EQ12_FACTOR
    cases = cases.assign(u_over_u_crit=su, x=cases["n_proj"] * su)
    sel = cases[cases["u_over_u_crit"] >= min_u_over_u_crit]
    if (sel["ejecta"] > 0).sum() < 3:
        return cases, None
    return cases, fit_ejecta(sel["n_proj"].to_numpy(), sel["u_over_u_crit"].to_numpy(),
                             sel["ejecta"].to_numpy())


def dust_ejecta(table: pd.DataFrame) -> Any:
    """Eq. 13: ejecta mass against M_proj u / u_crit, one marker per mass ratio, the fit and
    M_ej = M_proj u / u_crit."""
    cases, fit = ejecta_fit(table)
    if cases.empty:
        return None
    fig, (ax,) = _figure()
    for ratio, g in cases.groupby(cases["n_big"] / cases["n_proj"]):
        pos = g[g["ejecta"] > 0]
        ax.loglog(pos["x"], pos["ejecta"], "o", ms=5, label=f"1:{ratio:.3g}")
    xx = np.geomspace(max(cases["x"].min(), 1e-3), cases["x"].max(), 50)
    ax.loglog(xx, xx, "k--", lw=0.8, label="eq. 13: M_ej = M_proj u / u_crit")
    if fit is not None:
        ax.loglog(xx, fit.coefficient * xx**fit.alpha, "-", color="0.3", lw=0.8,
                  label=f"fit: exponent {fit.alpha:.2f} +- {fit.alpha_err:.2f} "
                        f"(separately, u: {fit.alpha_u:.2f} +- {fit.alpha_u_err:.2f}, "
                        f"M_proj: {fit.beta:.2f} +- {fit.beta_err:.2f})")
    ax.set_xlabel("M_proj u / (m u_crit), u_crit = 20 sqrt(E_break / m)")
    ax.set_ylabel("ejecta mass / m (grains outside the largest remnant)")
    ax.set_title("ejecta against projectile momentum (eq. 13)")
    ax.legend(fontsize=6)
    return fig


#: Impact parameter (over R_c,a + R_c,b) from which ``dust_regime`` draws a case open
#: (oblique): grazing passes that exchange or shed a few grains are classed ``bouncing`` too.
OBLIQUE = 0.5
#: Marker and colour of each outcome class in ``dust_regime``.
REGIME_STYLE = {
    "hit_and_stick": ("o", "tab:green"), "sticking_with_restructuring": ("s", "tab:olive"),
    "bouncing": ("D", "tab:purple"), "fragmentation_with_growth": ("^", "tab:blue"),
    "fragmentation_without_growth": ("v", "tab:red"), "missed": ("x", "0.6"),
}


def campaign_tables(table: pd.DataFrame, campaigns: list[str]) -> pd.DataFrame:
    """This table and the tables of the named campaigns found beside it in the run root
    (``<root>/campaigns/<name>``, the root read from this table's run directories,
    ``<root>/<scene>/<case-id>``); campaigns not found are skipped."""
    from .table import read_table

    parts = [table]
    if "run_dir" in table.columns and len(table):
        root = Path(str(table["run_dir"].dropna().iloc[0])).parents[1]
        for name in campaigns:
            folder = root / "campaigns" / name
            if (folder / "results.h5").exists() or (folder / "results.csv").exists():
                parts.append(read_table(folder))
    merged = pd.concat(parts, ignore_index=True, sort=False)
    return merged.drop_duplicates(subset=["case_id"]) if "case_id" in merged.columns else merged


def dust_regime(table: pd.DataFrame, *, campaigns: list[str] | None = None) -> Any:
    """Section 6 overview: each aggregate case's outcome class against E_imp / E_roll and the
    filling factor before the collision, from this table and the named campaigns' tables."""
    cases = aggregate_cases(campaign_tables(table, list(campaigns or [])))
    if cases.empty:
        return None
    missed = int((cases["outcome"] == "missed").sum())  # never touched: no outcome to map
    cases = cases[cases["outcome"] != "missed"]
    fig, (ax,) = _figure()
    no_phi = cases["filling_factor"].isna()
    b = cases["impact_parameter"] if "impact_parameter" in cases.columns else \
        pd.Series(np.nan, index=cases.index)
    oblique = b.fillna(0.0) >= OBLIQUE
    for cls, g in cases.groupby("outcome"):
        marker, colour = REGIME_STYLE.get(cls, ("*", "k"))
        for sel, face in ((~oblique, colour), (oblique, "none")):
            ok = g[g["filling_factor"].notna() & sel.loc[g.index]]
            ax.semilogx(ok["e_imp_over_e_roll"], ok["filling_factor"], marker, color=colour,
                        mfc=face, ms=5, alpha=0.7, ls="none",
                        label=f"{cls.replace('_', ' ')} ({len(g)})" if face != "none" else None)
    if oblique.any():
        ax.plot([], [], "o", color="k", mfc="none", ls="none",
                label=f"open: b >= {OBLIQUE} (R_c,a + R_c,b), oblique")
    ax.axhline(0.3, color="0.5", lw=0.6, ls=":", label="filling factor 0.3 (bouncing, 6.3)")
    ax.set_ylim(0, max(0.35, float(np.nanmax(cases["filling_factor"].to_numpy(float),
                                             initial=0.0)) * 1.1))
    for lo, hi in ((0.1, 1.0),):
        ax.axvspan(lo, hi, color="0.9", zorder=0, label="E_imp = (0.1-1) E_roll (6.1)")
    cols = sorted({c for c in cases["filling_factor_column"].dropna()})
    ax.set_xlabel("E_imp / E_roll, E_imp = (1/2) mu u^2")
    ax.set_ylabel("filling factor before the collision (R_c = sqrt(5/3) R_g)")
    title = f"dust outcomes: {len(cases)} cases, {cases['campaign'].nunique()} campaigns"
    if no_phi.any():
        title += f" ({int(no_phi.sum())} without a filling factor, not drawn)"
    if missed:
        title += f"; {missed} that never touched (missed) left out"
    ax.set_title(title, fontsize=8)
    ax.legend(fontsize=6, title=", ".join(c.removeprefix("metric.") for c in cols) or None,
              title_fontsize=6, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    return fig


def thresholds_json(th: pd.DataFrame) -> str:
    """The thresholds table as JSON (without the fit objects), for reports and the README."""
    return json.dumps(th.drop(columns=["_result"]).to_dict(orient="records"), indent=1,
                      default=float)
