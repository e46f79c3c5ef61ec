"""The accuracy-cost map of a sweep: a printed table, CSV/JSON of it, and a Pareto plot (PNG).

Files written into the report folder, per sweep ``<scene>__<knob>`` (plus ``__<hash>`` of the
``--set`` overrides when there are any):

* ``.csv``: one row per variant (flat columns, SI units in the names);
* ``.txt``: the printed table (:func:`format_table`);
* ``.json``: the whole :class:`~orchestrator.accuracy.sweep.Sweep` (overrides, notes, warnings);
* ``.png``: left, the error of each observable against the wall time (log-log; the Pareto
  front joined, marker area proportional to peak memory, each point labelled with the knob
  value); right, peak memory against wall time.
"""
from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..rundir import atomic_write_text
from .sweep import Sweep, Variant

if TYPE_CHECKING:
    import pandas as pd

MIB = 1024.0 * 1024.0


def _fmt(x: Any, spec: str = ".4g", missing: str = "-") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return missing
    return format(x, spec)


def rows(sw: Sweep) -> list[dict[str, Any]]:
    """Flat rows (one per variant) with SI units in the column names."""
    out = []
    for i, v in enumerate(sw.variants):
        row: dict[str, Any] = {
            "knob": sw.knob, sw.knob_label: v.value, "reference": i == sw.reference,
            "scene_setting": v.is_scene_setting, "status": v.status,
            "dt_s": v.dt_s, "dt_over_tau": v.dt_over_tau, "dt_over_rayleigh": v.dt_over_rayleigh,
            "steps": v.steps, "wall_time_s": v.wall_time_s,
        }
        if sw.includes_bed_cost or v.bed_case_id:
            row["bed_wall_time_s"] = v.bed_wall_time_s
        row.update({"cost_s": v.cost_s, "speedup_vs_reference": v.speedup,
                    "peak_rss_MiB": v.peak_rss_bytes / MIB if v.peak_rss_bytes else None})
        if v.bed_peak_rss_bytes:
            row["bed_peak_rss_MiB"] = v.bed_peak_rss_bytes / MIB
        for name in sw.observables:
            unit = sw.units[name]
            row[f"{name}[{unit}]"] = v.values.get(name)
            eunit = "rel" if sw.error_kinds[name] == "relative" else unit
            row[f"{name}_error[{eunit}]"] = v.errors.get(name)
            row[f"{name}_pareto"] = v.pareto.get(name, False)
            if name in v.exact_errors:
                row[f"{name}_error_vs_exact[{eunit}]"] = v.exact_errors[name]
        row.update({"warnings": v.warning_count, "error": v.error, "case_id": v.case_id,
                    "overrides": " ".join(v.overrides)})
        out.append(row)
    return out


def to_frame(sw: Sweep) -> pd.DataFrame:
    """The table as a DataFrame (columns of :func:`rows`)."""
    import pandas as pd  # here: a run that only loads the CLI does not hold pandas (32 MiB)

    return pd.DataFrame(rows(sw))


def _error_text(sw: Sweep, v: Variant, name: str) -> str:
    e = v.errors.get(name)
    if e is None or (isinstance(e, float) and math.isnan(e)):
        return "-"
    text = f"{100 * e:.3g}%" if sw.error_kinds[name] == "relative" else f"{e:.3g}"
    return text + ("*" if v.pareto.get(name) else "")


def _exact_text(sw: Sweep, v: Variant, name: str) -> str:
    e = v.exact_errors.get(name)
    if e is None or (isinstance(e, float) and math.isnan(e)):
        return "-"
    return f"{100 * e:.3g}%" if sw.error_kinds[name] == "relative" else f"{e:.3g}"


def format_table(sw: Sweep) -> str:
    """The sweep as a fixed-width text table (``*``: on the Pareto front of that observable)."""
    exact = [n for n in sw.observables if any(n in v.exact_errors for v in sw.variants)]
    head = [sw.knob_label, "dt [s]", "dt/tau", "dt/t_R"]
    for name in sw.observables:
        head += [f"{name} [{sw.units[name]}]", "error"] + (["vs exact"] if name in exact else [])
    head += ["steps", "wall [s]"]
    if sw.includes_bed_cost:
        head += ["bed [s]", "cost [s]"]
    head += ["x faster", "peak MiB", "status"]
    body = []
    for i, v in enumerate(sw.variants):
        flag = " (ref)" if i == sw.reference else (" (scene)" if v.is_scene_setting else "")
        if i == sw.reference and v.is_scene_setting:
            flag = " (ref, scene)"
        line = [f"{v.value:.4g}{flag}", _fmt(v.dt_s, ".3g"), _fmt(v.dt_over_tau, ".4f"),
                _fmt(v.dt_over_rayleigh, ".3f")]
        for name in sw.observables:
            line += [_fmt(v.values.get(name), ".5g"), _error_text(sw, v, name)]
            if name in exact:
                line += [_exact_text(sw, v, name)]
        line += [_fmt(v.steps, "d"), _fmt(v.wall_time_s, ".3g")]
        if sw.includes_bed_cost:
            line += [_fmt(v.bed_wall_time_s, ".3g"), _fmt(v.cost_s, ".3g")]
        status = v.status + (f" ({v.warning_count} warning{'s' if v.warning_count > 1 else ''})"
                             if v.warning_count else "")
        line += [_fmt(v.speedup, ".3g"), _fmt(v.peak_rss_bytes / MIB if v.peak_rss_bytes else None,
                                              ".1f"), status]
        body.append(line)
    widths = [max(len(r[c]) for r in [head] + body) for c in range(len(head))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in [head] + body]
    lines.insert(1, "  ".join("-" * w for w in widths))
    title = (f"{sw.scene} ({sw.kind}, {sw.engine}): {sw.knob} sweep ({sw.knob_field}); "
             f"tau_Hertz = {_fmt(sw.tau_hertz_s, '.4g')} s, scene dt = {_fmt(sw.scene_dt_s, '.4g')} s")
    if sw.base_overrides:
        title += "\n  with --set " + " --set ".join(sw.base_overrides)
    tail = [f"  note: {n}" for n in sw.notes]
    tail += [f"  {v.status} {sw.knob_label} = {v.value:g}: {v.error.splitlines()[0]}"
             for v in sw.variants if v.error]
    legend = ("  error: relative (%) or absolute (observable's unit) against (ref); * on the "
              "Pareto front; x faster: reference cost / cost"
              + ("; vs exact: against the value the physics should give (restitution: the input "
                 "e; sticking_threshold: the energy balance 0.9355 F_c delta_c)" if exact else ""))
    return "\n".join([title, *lines, legend, *tail])


def stem(sw: Sweep) -> str:
    """File name stem of a sweep's outputs: ``<scene>__<knob>``, plus a short hash of the
    ``--set`` overrides when there are any (so maps of differently scaled scenes coexist)."""
    base = f"{sw.scene}__{sw.knob}"
    if not sw.base_overrides:
        return base
    digest = hashlib.sha1("\n".join(sw.base_overrides).encode()).hexdigest()[:8]
    return f"{base}__{digest}"


def noise_floor(seed_sweep: Sweep) -> dict[str, float]:
    """Observable -> the largest error among the seeds of a ``seed`` sweep (its noise floor)."""
    out = {}
    for name in seed_sweep.observables:
        errs = [v.errors.get(name) for v in seed_sweep.variants if v.ok]
        errs = [e for e in errs if e is not None and math.isfinite(e)]
        if len(errs) > 1:
            out[name] = max(errs)
    return out


def write_outputs(sw: Sweep, folder: str | Path,
                  noise: dict[str, float] | None = None) -> dict[str, Path]:
    """Write the CSV, JSON, text table and PNG of a sweep into ``folder``; name -> path.

    ``noise`` (observable -> error, e.g. from :func:`noise_floor`) is drawn on the plot as
    the level below which differences are seed-to-seed noise.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = {ext: folder / f"{stem(sw)}.{ext}" for ext in ("csv", "json", "txt", "png")}
    atomic_write_text(paths["csv"], to_frame(sw).to_csv(index=False))
    atomic_write_text(paths["json"], json.dumps(sw.to_dict(), indent=2, default=str))
    atomic_write_text(paths["txt"], format_table(sw) + "\n")
    pareto_plot(sw, paths["png"], noise=noise)
    return paths


def pareto_plot(sw: Sweep, path: str | Path, noise: dict[str, float] | None = None) -> Path:
    """Error vs wall time (and peak memory vs wall time) of a sweep, as a PNG (Agg).

    ``noise``: observable -> seed-to-seed error, drawn as a dotted line of its colour.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, axm) = plt.subplots(1, 2, figsize=(11, 4.5), gridspec_kw={"width_ratios": [3, 2]})
    ok = [(i, v) for i, v in enumerate(sw.variants) if v.ok and v.cost_s]
    rss = [v.peak_rss_bytes or 0 for _, v in ok]
    lo_rss, hi_rss = (min(rss), max(rss)) if rss else (0, 0)
    spread = hi_rss - lo_rss if hi_rss > 1.1 * lo_rss else 0

    def area(v: Variant) -> float:
        """Marker area: 40..300 pt^2 over the sweep's range of peak memory."""
        return 40 + 260 * ((v.peak_rss_bytes or 0) - lo_rss) / spread if spread else 80.0
    floor = _error_floor(sw)
    for k, name in enumerate(sw.observables):
        color = f"C{k}"
        pts = [(v.cost_s, v.errors.get(name), v, i) for i, v in ok]
        pts = [p for p in pts if p[1] is not None and not math.isnan(p[1])]
        for cost, err, v, i in pts:
            size = area(v)
            marker = "*" if i == sw.reference else "o"
            ax.scatter(cost, max(err, floor), s=size * (2 if marker == "*" else 1), marker=marker,
                       color=color, alpha=0.75, edgecolors="k", linewidths=0.5)
            ax.annotate(f"{v.value:.3g}", (cost, max(err, floor)), textcoords="offset points",
                        xytext=(5, 4), fontsize=8)
        front = sorted((c, max(e, floor)) for c, e, v, _ in pts if v.pareto.get(name))
        if front:
            ax.plot(*zip(*front), color=color, lw=1, ls="--")
        eunit = "relative" if sw.error_kinds[name] == "relative" else sw.units[name]
        ax.plot([], [], "o", color=color, label=f"{name} (error, {eunit})")
        if noise and name in noise and noise[name] > 0:
            ax.axhline(noise[name], color=color, lw=1, ls="-.",
                       label=f"{name}: seed-to-seed spread {noise[name]:.2g}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.axhline(floor, color="0.6", lw=0.8, ls=":")
    ax.text(0.01, 0.02, f"reference (*) drawn at {floor:.1e}", transform=ax.transAxes, fontsize=7,
            color="0.4")
    ax.set_xlabel("cost: wall time of the run" + (" + its bed" if sw.includes_bed_cost else "")
                  + " [s]")
    ax.set_ylabel("error against the reference")
    ax.set_title(f"{sw.scene}: {sw.knob} ({sw.knob_label}); marker area ~ peak memory", fontsize=10)
    ax.legend(fontsize=8)
    for i, v in ok:
        axm.scatter(v.cost_s, (v.peak_rss_bytes or 0) / MIB, color="C0",
                    marker="*" if i == sw.reference else "o")
        axm.annotate(f"{v.value:.3g}", (v.cost_s, (v.peak_rss_bytes or 0) / MIB),
                     textcoords="offset points", xytext=(5, 4), fontsize=8)
    axm.set_xscale("log")
    axm.set_xlabel("cost [s]")
    axm.set_ylabel("peak memory of the engine [MiB]")
    axm.set_title("peak memory (sampled RSS)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def _error_floor(sw: Sweep) -> float:
    """Where zero errors (the reference) are drawn on the log axis: a decade below the smallest
    positive error, or 1e-6."""
    pos = [e for v in sw.variants for e in v.errors.values()
           if e is not None and not math.isnan(e) and e > 0 and math.isfinite(e)]
    return min(pos) / 10.0 if pos else 1e-6
