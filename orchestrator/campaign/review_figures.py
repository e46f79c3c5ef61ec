"""The review's figures drawn from campaign tables (listed in :data:`.figures.BUNDLED`).

* ``ejecta_curves`` (Fig. 2): V(>v)/R_c^3 against v/sqrt(g R_c) for every impact case (from each
  case's ``crater.json``), one line per (e, mu), with Housen & Holsapple (2011) for sand.
* ``drag_curves`` (Fig. 4): drag force against speed for every penetration case (from
  ``penetration.json``), with 1/2 C_D rho S v^2 for C_D = 0.5, 1, 2.
* ``drag_ensemble`` (Fig. 4, pooled): cases that differ only in ``projectile.aim`` (or ``seed``)
  are realisations of one (e, mu): their drag samples binned by speed and one pooled fit, its
  error from the scatter of the single-run fits.
* ``horn_recovery`` (Fig. 5): recovered mass fraction against the wall restitution, one line per
  wall friction.
* ``dust_remnant``: largest remnant over the larger original aggregate against collision
  speed, each case marked by its outcome class, with the growth boundary and the speed
  20 sqrt(E_break / m) of the review's eq. 12 marked (docs/physics.md).
Each returns a matplotlib Figure, or None when the table holds no case it can draw.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .report import plot_with_gaps


def _finished(table: pd.DataFrame, scene_kind_metric: str) -> pd.DataFrame:
    t = table[table["status"] == "finished"]
    return t[t[scene_kind_metric].notna()] if scene_kind_metric in t.columns else t.iloc[0:0]


def _ran(table: pd.DataFrame, metric: str) -> pd.DataFrame:
    """Finished cases of the scene kind that reports ``metric``, those where it is missing
    included (drawn as gaps by :func:`~orchestrator.campaign.report.plot_with_gaps`)."""
    t = table[table["status"] == "finished"]
    if metric not in t.columns:
        return t.iloc[0:0]
    why = metric.replace("metric.", "metric.missing.", 1)
    return t[t[metric].notna() | (t[why].notna() if why in t.columns else False)]


_FIXED_PREFIXES = ("metric.", "upstream.")


def _param_columns(table: pd.DataFrame) -> list[str]:
    """Varied-parameter columns: dotted scene paths (``param.<path>`` where they clash)."""
    from .table import FIXED

    return [c for c in table.columns if c not in FIXED and not c.startswith(_FIXED_PREFIXES)]


def _col(table: pd.DataFrame, name: str) -> str | None:
    for cand in (name, f"param.{name}"):
        if cand in table.columns:
            return cand
    return None


def _label(row: pd.Series) -> str:
    params = [c for c in _param_columns(row.to_frame().T)]
    return ", ".join(f"{c.removeprefix('param.').split('.')[-1]} = {row[c]}" for c in params
                     if pd.notna(row[c])) or str(row["case_id"])


def _figure(ncols: int = 1):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5 * ncols, 4.2))
    return fig, [fig.add_subplot(1, ncols, k + 1) for k in range(ncols)]


def ejecta_curves(table: pd.DataFrame) -> Any:
    """Fig. 2: cumulative ejecta volume against launch speed, normalised by the crater."""
    from ..physics.ejecta import hh2011_ejecta_curve
    from ..scene import load_scene

    rows = _finished(table, "metric.ejecta_count")
    if rows.empty:
        return None
    fig, (ax,) = _figure()
    hh_done = False
    for _, row in rows.iterrows():
        path = Path(row["run_dir"]) / "crater.json"
        if not path.exists():
            continue
        data = json.loads(path.read_text())
        ej = data["ejecta"]
        R = row["metric.crater_radius_m"]
        scene = load_scene(Path(row["run_dir"]) / "scene.toml")
        g = scene.gravity.magnitude
        speeds = np.array(ej["speed"])
        if not len(speeds) or not R or not math.isfinite(R):  # no ejecta, or no crater radius
            continue
        rho_b = row["metric.bulk_density_kg_m3"]
        from ..scene.validate import load_bed_of, resolve_material

        bed = load_bed_of(scene)
        rho_g = resolve_material(bed, bed.grains.material).density
        vol = rho_g * 4.0 / 3.0 * math.pi * np.array(ej["radius"]) ** 3 / rho_b
        order = np.argsort(-speeds)
        ax.loglog(speeds[order] / math.sqrt(g * R), np.cumsum(vol[order]) / R**3, ".-", ms=2,
                  lw=0.8, label=_label(row))
        if not hh_done:
            p = scene.projectile
            delta = resolve_material(scene, p.material).density
            hh = hh2011_ejecta_curve(p.radius, p.speed, delta, rho_b, g)
            ax.loglog(hh.v_norm, hh.volume_norm, "k--", lw=1, label="Housen & Holsapple 2011")
            hh_done = True
    ax.set_xlabel(r"$v/\sqrt{g R_c}$")
    ax.set_ylabel(r"$V(>v)/R_c^3$")
    ax.set_ylim(bottom=1e-4)
    ax.set_title("ejecta speed-volume (review Fig. 2)")
    ax.legend(fontsize=6)
    return fig


def drag_curves(table: pd.DataFrame) -> Any:
    """Fig. 4: drag force against speed for every penetration case."""
    rows = _finished(table, "metric.cross_section_m2")
    if rows.empty:
        return None
    fig, (ax,) = _figure()
    vmax, rho_s = 0.0, None
    for _, row in rows.iterrows():
        series = _fit_samples(row)
        if series is None:
            continue
        v, f = series
        cd = row.get("metric.drag_coefficient")
        cd_text = f"{float(cd):.2g}" if cd is not None and math.isfinite(float(cd)) else "missing"
        ax.plot(v, f, ".", ms=2, label=f"{_label(row)}: C_D = {cd_text}")
        vmax = max(vmax, float(v.max()) if len(v) else 0.0)
        rho_s = row["metric.bulk_density_kg_m3"] * row["metric.cross_section_m2"]
    if rho_s:
        _drag_axes(ax, rho_s, vmax, "penetration drag (review Fig. 4)")
    return fig


def _fit_samples(row: pd.Series) -> tuple[np.ndarray, np.ndarray] | None:
    """Speed (m/s) and drag (N) inside a penetration case's fit window (``penetration.json``),
    or None when the case wrote none."""
    path = Path(row["run_dir"]) / "penetration.json"
    if not path.exists():
        return None
    d = json.loads(path.read_text())
    sel = np.array(d["in_fit"], bool)
    return np.array(d["speed_m_s"])[sel], np.array(d["drag_N"])[sel]


def _drag_axes(ax: Any, rho_s: float, vmax: float, title: str) -> None:
    """The review's reference lines 1/2 C_D rho_t S v^2 (C_D = 0.5, 1, 2), labels, legend."""
    vv = np.linspace(0, vmax, 100)
    for cd, ls in ((0.5, ":"), (1.0, "--"), (2.0, "-.")):
        ax.plot(vv, 0.5 * cd * rho_s * vv**2, "k" + ls, lw=0.8,
                label=f"1/2 C_D rho S v^2, C_D = {cd:g}")
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("drag force (N)")
    ax.set_title(title)
    ax.legend(fontsize=5)


#: The campaign column that tells realisations of the same physics apart (pooled by
#: ``drag_ensemble``).
REALISATION_COLUMNS = ("projectile.aim", "seed")


def drag_ensembles(table: pd.DataFrame) -> pd.DataFrame:
    """Pooled drag fits of the penetration cases, one row per group of cases that differ only
    in a realisation column (``projectile.aim``, ``seed``); see
    :func:`orchestrator.post.penetration.pooled_drag_fit`."""
    from ..post.penetration import MIN_FIT_SAMPLES, pooled_drag_fit

    rows = _finished(table, "metric.cross_section_m2")
    if rows.empty:
        return pd.DataFrame()
    params = [c for c in _param_columns(rows)
              if c.removeprefix("param.") not in REALISATION_COLUMNS]
    keyed = rows.assign(_key=rows[params].astype(str).agg(", ".join, axis=1) if params else "all")
    real = [c for c in rows.columns if c.removeprefix("param.") in REALISATION_COLUMNS]
    out = []
    for key, grp in keyed.groupby("_key", sort=False):
        series, realisations = [], []
        for _, row in grp.iterrows():
            samples = _fit_samples(row)
            if samples is not None and len(samples[0]) >= MIN_FIT_SAMPLES:
                series.append(samples)
                realisations.append(str([row[c] for c in real]))
        first = grp.iloc[0]
        rho_t, area = float(first["metric.bulk_density_kg_m3"]), float(first["metric.cross_section_m2"])
        fit = pooled_drag_fit(series, rho_t, area)
        label = ", ".join(f"{c.removeprefix('param.').split('.')[-1]} = {first[c]}" for c in params)
        single = fit.pop("runs_drag_coefficient_no_linear", [])
        out.append({"group": label or "all", **{c.removeprefix("param."): first[c] for c in params},
                    **fit, "bulk_density_kg_m3": rho_t, "cross_section_m2": area,
                    "_series": series, "_single_no_linear": dict(zip(realisations, single))})
    return _paired_with_first(pd.DataFrame(out))


def _paired_with_first(groups: pd.DataFrame) -> pd.DataFrame:
    """C_D (b = 0) of each group minus the first group's, realisation by realisation (the same
    aim on the same bed): the bed's randomness cancels, so a change of e or mu shows with a
    smaller error than the groups' own.  Columns ``paired_diff_no_linear`` (mean difference),
    ``paired_diff_no_linear_err`` (its standard error), ``paired_runs``."""
    if groups.empty:
        return groups
    ref = groups.iloc[0]["_single_no_linear"]
    diffs, errs, counts = [], [], []
    for single in groups["_single_no_linear"]:
        d = np.array([single[k] - ref[k] for k in single if k in ref
                      and np.isfinite(single[k]) and np.isfinite(ref[k])])
        diffs.append(float(d.mean()) if d.size else np.nan)
        errs.append(float(d.std(ddof=1) / math.sqrt(d.size)) if d.size > 1 else np.nan)
        counts.append(int(d.size))
    return groups.assign(paired_diff_no_linear=diffs, paired_diff_no_linear_err=errs,
                         paired_runs=counts)


def drag_ensemble(table: pd.DataFrame) -> Any:
    """Fig. 4 from ensembles: per (e, mu) group, the drag of all its runs binned by speed
    (mean and standard error per bin) and the pooled fit with its standard error over runs."""
    groups = drag_ensembles(table)
    if groups.empty or "drag_coefficient" not in groups.columns:
        return None
    fig, (ax,) = _figure()
    vmax = 0.0
    for k, g in groups.iterrows():
        v = np.concatenate([s[0] for s in g["_series"]])
        f = np.concatenate([s[1] for s in g["_series"]])
        if not len(v):
            continue
        edges = np.linspace(v.min(), v.max(), 12)
        idx = np.clip(np.digitize(v, edges) - 1, 0, len(edges) - 2)
        centre = 0.5 * (edges[1:] + edges[:-1])
        mean = np.array([f[idx == i].mean() if (idx == i).any() else np.nan for i in range(len(centre))])
        sem = np.array([f[idx == i].std() / math.sqrt(max(1, g["runs"])) if (idx == i).any()
                        else np.nan for i in range(len(centre))])
        line = ax.errorbar(centre, mean, yerr=sem, fmt="o", ms=3, capsize=2,
                           label=f"{g['group']} ({g['runs']} runs): C_D = "
                                 f"{g['drag_coefficient']:.2g} +- {g['drag_coefficient_err']:.2g}"
                                 f" (b = 0: {g['drag_coefficient_no_linear']:.2g} +- "
                                 f"{g['drag_coefficient_no_linear_err']:.2g})")
        vv = np.linspace(0, v.max(), 100)
        rho_s = g["bulk_density_kg_m3"] * g["cross_section_m2"]
        ax.plot(vv, 0.5 * g["drag_coefficient"] * rho_s * vv**2
                + g["linear_coefficient_N_s_per_m"] * vv + g["constant_force_N"], "-",
                color=line[0].get_color(), lw=0.8)
        vmax = max(vmax, float(v.max()))
    rho_s = groups.iloc[0]["bulk_density_kg_m3"] * groups.iloc[0]["cross_section_m2"]
    _drag_axes(ax, rho_s, vmax, "penetration drag, pooled over impacts (review Fig. 4)")
    return fig


def horn_recovery(table: pd.DataFrame, *, x: str = "contact.pairs[0].restitution",
                  by: str = "contact.pairs[0].friction") -> Any:
    """Fig. 5: recovered mass fraction against the wall restitution, per wall friction."""
    rows = _ran(table, "metric.recovered_mass_fraction")
    x, by = _col(rows, x), _col(rows, by) or by
    if rows.empty or x is None:
        return None
    fig, (ax,) = _figure()
    groups = rows.groupby(by) if by in rows.columns else [(None, rows)]
    for key, grp in groups:
        grp = grp.sort_values(x)
        plot_with_gaps(ax, grp[x], grp["metric.recovered_mass_fraction"], "o-",
                       label=f"wall mu = {key}" if key is not None else None)
    ax.set_xlabel("grain-wall restitution")
    ax.set_ylabel("fraction of launched mass reaching the catcher")
    ax.set_ylim(0, 1)
    ax.set_title("sampler horn recovery (review Fig. 5)")
    ax.legend(fontsize=7)
    return fig


#: Marker and colour of each dust outcome class (``metric.outcome``) in ``dust_remnant``.
_OUTCOME_STYLE = {
    "missed": ("x", "0.6"), "hit_and_stick": ("o", "tab:green"),
    "sticking_with_restructuring": ("s", "tab:olive"), "bouncing": ("D", "tab:purple"),
    "fragmentation_with_growth": ("^", "tab:blue"),
    "fragmentation_without_growth": ("v", "tab:red"),
}


def _u_crit(run_dir: str) -> tuple[float, Any]:
    """20 sqrt(E_break / m) of the case's grains (eq. 12 with eq. 10's E_break), m/s, and the
    case's aggregate set-up."""
    import jkr_kernel

    from ..scene import load_scene
    from ..scene.validate import resolve_material

    scene = load_scene(Path(run_dir) / "scene.toml")
    a = scene.aggregates
    mat = resolve_material(scene, a.material)
    km = jkr_kernel.Material(radius=a.radius, density=mat.density, youngs_modulus=mat.youngs_modulus,
                             poisson=mat.poisson_ratio, surface_energy=mat.surface_energy)
    e_break = 1.54 * km.f_c * km.delta_c  # eq. 10
    return 20.0 * math.sqrt(e_break / km.mass), a


def _known_false(value: Any) -> bool:
    """True for a table cell that says False (bool, or 0.0 from a bool column with gaps)."""
    return value is not None and bool(pd.notna(value)) and not bool(value)


def _dust_series(ax: Any, grp: pd.DataFrame, x: str, label: str | None) -> None:
    """One size group: the largest remnant as a line, each case's class as its marker (open
    when not converged in time), the second remnant as small grey dots."""
    grp = grp.sort_values(x)
    y = grp["metric.largest_remnant_over_larger_aggregate"]
    ax.plot(grp[x], y, "-", color="0.4", lw=0.8, label=label)
    if "metric.second_remnant_over_larger_aggregate" in grp.columns:
        ax.plot(grp[x], grp["metric.second_remnant_over_larger_aggregate"], ".", color="0.6",
                ms=4, label="second remnant" if label is not None and "sizes" not in label
                else None)
    classes = grp["metric.outcome"] if "metric.outcome" in grp.columns else \
        pd.Series(["?"] * len(grp), index=grp.index)
    conv = grp["metric.converged"] if "metric.converged" in grp.columns else \
        pd.Series([None] * len(grp), index=grp.index)
    for xi, yi, cls, ok in zip(grp[x], y, classes, conv):
        marker, colour = _OUTCOME_STYLE.get(str(cls), ("*", "k"))
        ax.plot([xi], [yi], marker, ms=8, color=colour,
                mfc="none" if _known_false(ok) else colour)


def dust_remnant(table: pd.DataFrame, *, x: str = "aggregates.speed") -> Any:
    """Largest remnant over the larger original aggregate against collision speed, each case
    marked by its outcome class (orchestrator.post.dust_outcome), one line per aggregate size;
    the growth boundary (largest = larger original) and 20 sqrt(E_break/m) (eq. 12) marked."""
    rows = _ran(table, "metric.largest_remnant_over_larger_aggregate")  # missing: gaps
    x = _col(rows, x)
    if rows.empty or x is None:
        return None
    fig, (ax,) = _figure()
    sizes = _col(rows, "aggregates.sizes")
    groups = rows.groupby(sizes) if sizes is not None and rows[sizes].nunique() > 1 else \
        [(None, rows)]
    for key, grp in groups:
        _dust_series(ax, grp, x, f"sizes {key}" if key is not None else "DEM (JKR kernel)")
    u_crit, a = _u_crit(rows.iloc[0]["run_dir"])
    ax.axvline(u_crit, color="k", ls="--", lw=0.8, label=f"20 sqrt(E_break/m) = {u_crit:.3g} m/s")
    ax.axhline(1.0, color="0.5", lw=0.6, ls=":", label="growth boundary")
    seen = set(rows["metric.outcome"].astype(str)) if "metric.outcome" in rows.columns else set()
    for cls, (marker, colour) in _OUTCOME_STYLE.items():
        if cls in seen:
            ax.plot([], [], marker, color=colour, ls="none", label=cls.replace("_", " "))
    if "metric.converged" in rows.columns and any(map(_known_false, rows["metric.converged"])):
        ax.plot([], [], "o", color="k", mfc="none", ls="none", label="not converged in time")
    ax.set_xscale("log")
    ax.set_ylim(bottom=0)
    ax.set_xlabel("collision speed (m/s)")
    ax.set_ylabel("largest remnant / larger original aggregate")
    title = f"{a.structure} {a.material} grains" if sizes is not None and len(groups) > 1 else \
        f"{a.structure} {a.sizes[0]}+{a.sizes[1]} {a.material} grains"
    ax.set_title(title)
    ax.legend(fontsize=6)
    return fig
