"""Figures of the dust structure campaigns (listed in :data:`.figures.BUNDLED`).

* ``dust_compression`` (the review's section 6.1, its Fig. 6): the merged aggregate's radius of
  gyration over the hit-and-stick case (R_g / R_g,HS) and its fractal dimension (correlation
  method, :mod:`orchestrator.post.aggregate_structure`) against E_imp / E_roll
  (E_imp = (1/2) mu v^2, E_roll = 6 pi^2 gamma r xi_crit; :mod:`orchestrator.post.dust_compression`),
  one line per material; the review's onset band E_imp = (0.1-1) E_roll and D = 2.5 marked.
* ``dust_bounce_map`` (section 6.3): the outcome class of each case against the collision speed
  and the measured filling factor (R_c definition) of the colliding aggregates, and against
  their measured coordination number; the review's 30 % and Z = 6 marked.

Each returns a matplotlib Figure, or None when the table holds no case it can draw.
"""
from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from .report import plot_with_gaps
from .review_figures import _OUTCOME_STYLE, _col, _figure, _ran


def _groups(rows: pd.DataFrame, name: str) -> list[tuple[Any, pd.DataFrame]]:
    col = _col(rows, name)
    if col is None or rows[col].nunique() < 2:
        return [(None, rows)]
    return list(rows.groupby(col))


def dust_compression(table: pd.DataFrame) -> Any:
    """R_g / R_g,HS and the fractal dimension against E_imp / E_roll (module docstring)."""
    rows = _ran(table, "metric.impact_energy_over_e_roll")
    if rows.empty:
        return None
    fig, (ax, bx) = _figure(2)
    for key, grp in _groups(rows, "aggregates.material"):
        grp = grp.sort_values("metric.impact_energy_over_e_roll")
        e = grp["metric.impact_energy_over_e_roll"]
        label = str(key) if key is not None else "DEM (JKR kernel)"
        line = plot_with_gaps(ax, e, grp.get("metric.compression_rg_ratio"), "o-", label=label)
        if "metric.compression_rg_ratio_at_check" in grp.columns:
            ax.plot(e, grp["metric.compression_rg_ratio_at_check"], "x", color=line.get_color(),
                    ms=5, label=f"{label}, at 2/3 of the run")
        line = plot_with_gaps(bx, e, grp.get("metric.largest_fractal_dimension"), "o-",
                              label=f"{label}, merged")
        if "metric.hit_and_stick_fractal_dimension" in grp.columns:
            bx.plot(e, grp["metric.hit_and_stick_fractal_dimension"], "--", color=line.get_color(),
                    lw=0.8, label=f"{label}, hit-and-stick")
    for a in (ax, bx):
        a.axvspan(0.1, 1.0, color="0.85", zorder=0, label="review: onset (0.1-1) E_roll")
        a.set_xscale("log")
        a.set_xlabel("E_imp / E_roll")
    ax.axhline(1.0, color="0.5", lw=0.6, ls=":")
    ax.set_ylabel("R_g / R_g (hit-and-stick)")
    bx.axhline(2.5, color="k", lw=0.8, ls="--", label="review: compressed D ~ 2.5")
    bx.set_ylabel("fractal dimension (correlation, 3 r to R_g)")
    ax.set_title("BCCA + BCCA head-on (open triangle: not merged)")
    bx.set_title("largest remnant")
    ax.legend(fontsize=6)
    bx.legend(fontsize=6)
    return fig


def _outcome_scatter(ax: Any, rows: pd.DataFrame, x: str, y: str) -> None:
    classes = rows["metric.outcome"].astype(str) if "metric.outcome" in rows.columns else \
        pd.Series(["?"] * len(rows), index=rows.index)
    # bouncing drawn last (on top): the seeds of a structure share speed and nearly Z
    for cls in sorted(set(classes), key=lambda c: (c == "bouncing", c)):
        sel = classes == cls
        marker, colour = _OUTCOME_STYLE.get(cls, ("*", "k"))
        ax.plot(rows.loc[sel, x], rows.loc[sel, y], marker, color=colour,
                ms=11 if cls == "bouncing" else 7, ls="none", label=cls.replace("_", " "),
                mfc="none" if cls == "bouncing" else colour, mew=2 if cls == "bouncing" else 1)


def dust_bounce_map(table: pd.DataFrame, *, x: str = "aggregates.speed") -> Any:
    """Outcome class against speed and the measured filling factor / coordination number."""
    rows = _ran(table, "metric.initial_filling_factor")
    x = _col(rows, x)
    if rows.empty or x is None:
        return None
    rows = rows[np.isfinite(rows["metric.initial_filling_factor"].astype(float))]
    fig, (ax, bx) = _figure(2)
    _outcome_scatter(ax, rows, x, "metric.initial_filling_factor")
    _outcome_scatter(bx, rows, x, "metric.initial_coordination_number")
    ax.axhline(0.3, color="k", ls="--", lw=0.8, label="review: bouncing above 30 %")
    bx.axhline(6.0, color="k", ls="--", lw=0.8, label="review: bouncing above Z = 6")
    ax.set_ylabel("filling factor N (r/R_c)^3, R_c = sqrt(5/3) R_g (measured)")
    bx.set_ylabel("coordination number 2 P / N (measured)")
    for a in (ax, bx):
        a.set_xscale("log")
        a.set_xlabel("collision speed (m/s)")
        a.legend(fontsize=6)
    return fig
