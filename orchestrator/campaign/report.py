"""Campaign reports: figures from the results table (PNG, Agg) and a markdown summary.

Figures are pluggable (the registry is :mod:`.figures`, re-exported here).  A figure function
takes the results DataFrame (and keyword options from the campaign's ``report.figures`` entry)
and returns a matplotlib ``Figure``, a dict ``{suffix: Figure}`` for several, or ``None`` when it
has nothing to draw::

    from orchestrator.campaign.report import register_figure

    @register_figure("ejecta_curve")
    def ejecta_curve(table, *, metric="metric.ejecta_mass_kg"):
        ...
        return fig

A campaign lists figures by name, optionally with options::

    [report]
    figures = ["case_table", {name = "metric_vs_param", metric = "restitution_normal",
               x = "contact.restitution", by = "pair.speed"}]

A name ``"package.module:function"`` imports the function on use, so figures living with the
scene that needs them work without being registered here.  This module's generic figures and
those of :mod:`.review_figures` are listed in :data:`.figures.BUNDLED`.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..rundir import atomic_write_text, utc_now
from .errors import CampaignError
from .figures import (PLUGIN_MODULES, FigureFunction, get_figure, known_figures,  # noqa: F401
                      register_figure)
from .table import FIXED

FIGURES_DIR = "figures"
REPORT_FILE = "report.md"


# ---------------------------------------------------------------------------------------------
# helpers for figure functions

def param_columns(table: pd.DataFrame) -> list[str]:
    """The varied-parameter columns of a table."""
    return [c for c in table.columns if c not in FIXED and not c.startswith(("metric.", "upstream."))]


def varying(table: pd.DataFrame, columns: list[str]) -> list[str]:
    """Those of ``columns`` that take more than one value in ``table``."""
    return [c for c in columns if table[c].dropna().astype(str).nunique() > 1]


def numeric_metrics(table: pd.DataFrame) -> list[str]:
    """``metric.*`` columns with at least one finite number (bools and the support columns
    ``metric.support.*`` excluded)."""
    out = []
    for c in table.columns:
        if not c.startswith("metric.") or c.startswith(("metric.support.", "metric.missing.")):
            continue
        vals = [v for v in table[c].tolist() if isinstance(v, (int, float, np.number))
                and not isinstance(v, (bool, np.bool_))]
        if any(math.isfinite(float(v)) for v in vals):
            out.append(c)
    return out


def _metric_column(table: pd.DataFrame, name: str) -> str:
    for cand in (name, f"metric.{name}"):
        if cand in table.columns:
            return cand
    raise CampaignError([("report.figures.metric", name,
                          f"no such column; metrics: {', '.join(numeric_metrics(table))}")])


def _param_column(table: pd.DataFrame, name: str, what: str) -> str:
    for cand in (name, f"param.{name}"):
        if cand in table.columns:
            return cand
    raise CampaignError([(f"report.figures.{what}", name,
                          f"no such parameter column; parameters: {', '.join(param_columns(table))}")])


def _finished(table: pd.DataFrame) -> pd.DataFrame:
    return table[table["status"] == "finished"]


def _as_float(values: Any) -> np.ndarray:
    """Values as floats, None (a missing metric) and anything not a number as NaN."""
    out = []
    for v in list(values):
        try:
            out.append(float(v) if v is not None and not isinstance(v, str) else math.nan)
        except (TypeError, ValueError):
            out.append(math.nan)
    return np.array(out, dtype=float)


def plot_with_gaps(ax: Any, x: Any, y: Any, fmt: str = "o-", **kw: Any) -> Any:
    """Plot y against x with missing values drawn as missing.

    A missing y (None or NaN) breaks the line there, so no segment is drawn through it, and is
    marked by a hollow triangle on the bottom edge of the axes at its x (in the line's colour),
    so that the reader sees a case ran but gave no number.  Returns the line.
    """
    xs, ys = _as_float(x), _as_float(y)
    (line,) = ax.plot(xs, ys, fmt, **kw)
    gone = ~np.isfinite(ys) & np.isfinite(xs)
    if gone.any():
        ax.plot(xs[gone], np.zeros(int(gone.sum())), "v", mfc="none", ms=7, clip_on=False,
                color=line.get_color(), transform=ax.get_xaxis_transform(),
                label="missing (see report)" if kw.get("label") is None else None)
        if not np.isfinite(ys).any():
            ax.text(0.5, 0.5, "no supported value:\nsee the report's missing metrics",
                    transform=ax.transAxes, ha="center", va="center", fontsize=8, color="0.4")
    return line


# ---------------------------------------------------------------------------------------------
# generic figures

def metric_vs_param(table: pd.DataFrame, *, metric: str | list[str] | None = None,
                    x: str | None = None, by: str | None = None,
                    step: str | None = None) -> dict[str, Any] | None:
    """Metrics against a varied parameter, one line per value of another parameter.

    Parameters
    ----------
    metric
        Metric name(s) (``restitution_normal`` or ``metric.restitution_normal``); default:
        every numeric metric that varies (at most 9, one panel each).
    x
        Parameter on the x axis; default: the first varied numeric parameter.
    by
        Parameter to group lines by; default: the next varied parameter (none if there is none).
    step
        Draw this step only; default: one figure per step.
    """
    from matplotlib.figure import Figure

    out: dict[str, Any] = {}
    steps = [step] if step is not None else list(dict.fromkeys(table["step"]))
    missing: list[CampaignError] = []
    for st in steps:
        sub = _finished(table[table["step"] == st])
        if sub.empty:
            continue
        params = varying(sub, param_columns(sub))
        numeric = [c for c in params if pd.api.types.is_numeric_dtype(sub[c])]
        try:  # a column named in the options may belong to another step only
            xcol = _param_column(sub, x, "x") if x else (numeric or params or [None])[0]
            gcol = _param_column(sub, by, "by") if by else next((c for c in params if c != xcol),
                                                                 None)
            metrics = [c for c in numeric_metrics(sub) if sub[c].astype(float).nunique() > 1][:9] \
                if metric is None else \
                [_metric_column(sub, m) for m in ([metric] if isinstance(metric, str) else metric)]
        except CampaignError as err:
            missing.append(err)
            continue
        if xcol is None:
            continue
        if not metrics:
            continue
        ncols = min(3, len(metrics))
        nrows = math.ceil(len(metrics) / ncols)
        fig = Figure(figsize=(4.2 * ncols, 3.2 * nrows), layout="constrained")
        groups = [(None, sub)] if gcol is None else list(sub.groupby(gcol, sort=True))
        for i, mcol in enumerate(metrics):
            ax = fig.add_subplot(nrows, ncols, i + 1)
            for gval, grp in groups:
                grp = grp.sort_values(xcol)
                label = None if gcol is None else f"{gcol} = {gval}"
                plot_with_gaps(ax, grp[xcol], grp[mcol], "o-", label=label)
            ax.set_xlabel(xcol)
            ax.set_ylabel(mcol.removeprefix("metric."))
            ax.grid(alpha=0.3)
            if gcol is not None and i == 0:
                ax.legend(fontsize="small")
        fig.suptitle(f"step {st}" if len(steps) > 1 else str(table["campaign"].iloc[0]))
        out[st if len(steps) > 1 else ""] = fig
    if not out and missing:
        raise missing[0]
    return out or None


def _fmt(v: Any) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if isinstance(v, (float, np.floating)):
        return f"{v:.4g}"
    return str(v)


def summary_columns(table: pd.DataFrame, max_metrics: int = 6) -> list[str]:
    """Columns for a compact view: step, case id, status, varied parameters, a few metrics."""
    params = varying(table, param_columns(table)) or param_columns(table)
    metrics = [c for c in numeric_metrics(table) if table[c].astype(float).nunique() > 1]
    # class labels (a dust collision's ``outcome``) first: text metrics that vary
    labels = [c for c in table.columns if c.startswith("metric.") and c not in metrics
              and all(isinstance(v, str) for v in table[c].dropna()) and table[c].nunique() > 1]
    return ["step", "case_id", "status"] + params + labels + metrics[:max_metrics]


def case_table(table: pd.DataFrame, *, columns: list[str] | None = None,
               max_rows: int = 60) -> Any:
    """A table of all cases (step, case id, status, parameters, a few metrics) as a figure."""
    from matplotlib.figure import Figure

    cols = columns or summary_columns(table)
    shown = table[cols].head(max_rows)
    fig = Figure(figsize=(max(6.0, 1.6 * len(cols)), 0.8 + 0.28 * (len(shown) + 1)))
    ax = fig.add_subplot(1, 1, 1)
    ax.axis("off")
    cells = [[_fmt(v) for v in row] for row in shown.itertuples(index=False)]
    tab = ax.table(cellText=cells or [[""] * len(cols)],
                   colLabels=[c.removeprefix("metric.") for c in cols], loc="upper center")
    tab.auto_set_font_size(False)
    tab.set_fontsize(7)
    tab.auto_set_column_width(list(range(len(cols))))  # long metric names and class labels
    if len(table) > max_rows:
        ax.set_title(f"first {max_rows} of {len(table)} cases", fontsize=8)
    return fig


# ---------------------------------------------------------------------------------------------
# the report

def _save(result: Any, name: str, folder: Path) -> list[Path]:
    if result is None:
        return []
    figs = result if isinstance(result, dict) else {"": result}
    paths = []
    for suffix, fig in figs.items():
        stem = f"{name}-{suffix}" if suffix else name
        path = folder / f"{stem.replace('/', '_')}.png"
        tmp = folder / f".{path.name}.tmp.png"
        fig.savefig(tmp, dpi=110, bbox_inches="tight")
        os.replace(tmp, path)
        paths.append(path)
    return paths


def draw_figures(table: pd.DataFrame, figures: list[str | dict[str, Any]], folder: Path) -> list[Path]:
    """Draw every listed figure into ``folder``; returns the PNG paths."""
    import matplotlib
    matplotlib.use("Agg")
    folder.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    for entry in figures:
        opts = dict(entry) if isinstance(entry, dict) else {"name": entry}
        name = opts.pop("name")
        fn = get_figure(name)
        paths += _save(fn(table, **opts), name.split(":")[-1], folder)
    return paths


def markdown_table(df: pd.DataFrame) -> str:
    """A GitHub markdown table of ``df`` (values formatted to 4 significant digits)."""
    head = "| " + " | ".join(c.removeprefix("metric.") for c in df.columns) + " |"
    rule = "|" + "---|" * len(df.columns)
    body = ["| " + " | ".join(_fmt(v).replace("|", "\\|").replace("\n", " ") for v in row) + " |"
            for row in df.itertuples(index=False)]
    return "\n".join([head, rule, *body])


def _range(values: pd.Series) -> str:
    vals = values.dropna()
    if pd.api.types.is_numeric_dtype(vals) and len(vals):
        return f"{_fmt(vals.min())} .. {_fmt(vals.max())}"
    uniq = [str(v) for v in vals.unique()]
    return "{" + ", ".join(uniq[:6]) + (", ..." if len(uniq) > 6 else "") + "}"


def missing_markdown(table: pd.DataFrame) -> list[str]:
    """The report's "Missing metrics" section: every finished case with a metric the analysis
    could not support (``metric.missing.*``), the metrics and why; empty when none is."""
    cols = [c for c in table.columns if c.startswith("metric.missing.")]
    lines: list[str] = []
    for row in _finished(table).itertuples(index=False):
        r = dict(zip(table.columns, row))  # (itertuples renames dotted columns)
        by_reason: dict[str, list[str]] = {}
        for c in cols:
            reason = r.get(c)
            if reason is not None and not (isinstance(reason, float) and math.isnan(reason)) \
                    and str(reason) != "":
                by_reason.setdefault(str(reason), []).append(c.removeprefix("metric.missing."))
        for reason, names in by_reason.items():
            lines.append(f"- `{r['key']}` [{r['case_id']}]: {', '.join(names)}: {reason}")
    if not lines:
        return []
    return ["## Missing metrics", "", "Cases that ran but whose analysis could not support "
            "these values (they are blank in the table and marked ▽ on the figures):", "",
            *lines, ""]


def summary_markdown(name: str, description: str, table: pd.DataFrame, figures: list[Path],
                     folder: Path) -> str:
    """The text of ``report.md``."""
    counts = table["status"].value_counts().to_dict()
    lines = [f"# Campaign `{name}`", ""]
    if description:
        lines += [description, ""]
    lines += [f"{len(table)} cases: " + ", ".join(f"{n} {s}" for s, n in counts.items()), ""]
    for st, sub in table.groupby("step", sort=False):
        params = varying(sub, param_columns(sub))
        desc = ", ".join(f"`{p}` {_range(sub[p])}" for p in params) or "no varied parameters"
        wall = sub["wall_time_s"].dropna()
        engine = f"; engine time {wall.sum():.1f} s in total" if len(wall) else ""
        lines.append(f"- step `{st}`: {len(sub)} cases; {desc}{engine}")
    lines += ["", "## Cases", "", markdown_table(table[summary_columns(table)]), ""]
    failed = table[table["status"].isin(["failed", "skipped"])]
    if len(failed):
        lines += ["## Failed cases", ""]
        for row in failed.itertuples(index=False):
            r = row._asdict()
            lines.append(f"- `{r['key']}` [{r['case_id']}]: {r['error']}")
        lines.append("")
    lines += missing_markdown(table)
    if figures:
        lines += ["## Figures", ""]
        lines += [f"![{p.stem}]({p.relative_to(folder)})" for p in figures]
        lines.append("")
    lines += [f"_written {utc_now()} from `results.h5`_", ""]
    return "\n".join(lines)


def campaign_report(source: Any, out: str | os.PathLike[str] | None = None) -> Path:
    """Draw the campaign's figures and write ``report.md`` and ``report.html`` (the
    self-contained page, :mod:`orchestrator.campaign.pages`) into its folder; returns the markdown's path.

    ``source`` is a campaign folder or a definition (found under ``out``, default ``runs``).
    """
    from .folder import campaign_folder, is_campaign_folder, read_spec
    from ..rundir import DEFAULT_ROOT
    from .spec import load_campaign
    from .table import read_table

    if isinstance(source, (str, Path)) and Path(source).is_dir() and is_campaign_folder(source):
        folder = Path(source)
        camp = load_campaign(read_spec(folder))
    else:
        camp = load_campaign(source)
        folder = campaign_folder(out if out is not None else DEFAULT_ROOT, camp.name)
    if not (folder / "results.h5").exists() and not (folder / "results.csv").exists():
        raise CampaignError([("campaign", camp.name, f"no results table in {folder}: run the "
                              "campaign first")], camp.source)
    table = read_table(folder)
    figures = draw_figures(table, camp.figures, folder / FIGURES_DIR)
    path = folder / REPORT_FILE
    atomic_write_text(path, summary_markdown(camp.name, camp.description, table, figures, folder))
    from .pages.html import write_html_report  # the page reads the case directories too
    write_html_report(folder, camp.name, camp.description, table, figures)
    return path
