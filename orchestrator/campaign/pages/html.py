"""``report.html``: one self-contained page per campaign (figures embedded, no network).

Layout: the campaign's name, description and counts; then one section per step with its
table (:mod:`.step_tables`) and one card per finished case (its headline metrics beside their
references, its warnings and notes, its figures); the campaign-level figures; the failed cases
with the line that explains them; the cases whose headline metric is missing, and why.
"""
from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from .case_figures import case_figures
from .headline import HEADLINES, headline_rows
from .step_tables import step_tables

REPORT_HTML = "report.html"

_STYLE = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;margin:2em auto;max-width:1100px;
color:#222;line-height:1.4;padding:0 1em}
h1{font-size:1.6em}h2{font-size:1.3em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
h3{font-size:1.05em;margin:.2em 0 .5em}
table{border-collapse:collapse;font-size:.85em;margin:.5em 0 1em}
th,td{border:1px solid #ddd;padding:.25em .6em;text-align:left;vertical-align:top}
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}
.card{border:1px solid #ddd;border-radius:6px;padding:.8em 1em;margin:1em 0;background:#fcfcfc}
.meta{color:#666;font-size:.85em}.warn{color:#8a4b00;background:#fff6e5;padding:.3em .6em;
border-left:3px solid #e0a000;margin:.3em 0;font-size:.9em}.ok{color:#2a6a2a}.bad{color:#a00}
figure{display:inline-block;margin:.4em .8em .4em 0;vertical-align:top}
figure img{max-width:480px;border:1px solid #eee}figcaption{font-size:.8em;color:#555;max-width:480px}
.scroll{overflow-x:auto}details{margin:.3em 0 1em;font-size:.9em}
"""


@dataclass
class CaseView:
    """What the report shows of one case (read once from its run directory)."""

    key: str
    step: str
    case_id: str
    scene: str
    engine: str
    status: str
    kind: str | None = None
    wall_time_s: float | None = None
    metrics: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    scene_dict: dict[str, Any] = field(default_factory=dict)
    run_dir: Path | None = None
    error: str | None = None


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return {}


def _text(v: Any) -> str:
    return "" if v is None or (isinstance(v, float) and v != v) else str(v)


def case_view(row: dict[str, Any]) -> CaseView:
    """A :class:`CaseView` from a results-table row (plus its run directory, when present)."""
    view = CaseView(key=_text(row.get("key")), step=_text(row.get("step")),
                    case_id=_text(row.get("case_id")), scene=_text(row.get("scene")),
                    engine=_text(row.get("engine")), status=_text(row.get("status")),
                    error=_text(row.get("error")) or None)
    wall = row.get("wall_time_s")
    view.wall_time_s = float(wall) if isinstance(wall, (int, float)) and wall == wall else None
    run_dir = _text(row.get("run_dir"))
    if run_dir and Path(run_dir).is_dir():
        view.run_dir = Path(run_dir)
        result = _read_json(view.run_dir / "result.json")
        view.metrics = result.get("metrics") or {}
        view.warnings = list(result.get("warnings") or [])
        view.notes = list(result.get("notes") or [])
        view.scene_dict = _read_toml(view.run_dir / "scene.toml")
        view.kind = view.scene_dict.get("kind")
    return view


def _img(path: Path, caption: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    cap = html.escape(caption)
    return (f'<figure><img alt="{cap}" src="data:image/png;base64,{data}">'
            f"<figcaption>{cap}</figcaption></figure>")


def _table_html(df: pd.DataFrame) -> str:
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    body = []
    for row in df.itertuples(index=False):
        cells = []
        for v in row:
            text = html.escape(_text(v))
            num = text[:1].isdigit() or text[:1] == "-"
            cells.append(f'<td class="num">{text}</td>' if num else f"<td>{text}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f'<div class="scroll"><table><tr>{head}</tr>{"".join(body)}</table></div>'


def _headline_html(view: CaseView) -> str:
    rows = headline_rows(view.kind or "", view.metrics, view.scene_dict)
    if not rows:
        return ""
    body = "".join(f"<tr><td>{html.escape(label)}</td><td class='num'>{html.escape(value)}</td>"
                   f"<td>{html.escape(ref)}</td></tr>" for label, value, ref in rows)
    return f"<table><tr><th>metric</th><th>value</th><th>reference</th></tr>{body}</table>"


def card_html(view: CaseView) -> str:
    """The card of one case: title, headline metrics, warnings, notes, figures."""
    wall = f", engine time {view.wall_time_s:.1f} s" if view.wall_time_s is not None else ""
    title = f"{html.escape(view.scene)} <span class='meta'>[{html.escape(view.case_id)}] " \
            f"{html.escape(view.engine)}{wall}</span>"
    parts = [f"<div class='card'><h3>{title}</h3>", _headline_html(view)]
    parts += [f"<div class='warn'>warning: {html.escape(w)}</div>" for w in view.warnings]
    if view.notes:
        parts.append("<div class='meta'>" + "<br>".join(html.escape(n) for n in view.notes) + "</div>")
    if view.run_dir is not None and view.kind:
        parts += [_img(p, cap) for p, cap in case_figures(view.kind, view.run_dir)]
    parts.append("</div>")
    return "".join(parts)


def missing_headlines(views: list[CaseView]) -> list[tuple[CaseView, str]]:
    """Finished cases whose first headline metric is absent, with the reason the case gives."""
    out = []
    for v in views:
        heads = HEADLINES.get(v.kind or "", ())
        if v.status != "finished" or not heads:
            continue
        key = heads[0].key
        if v.metrics.get(key) is None:
            why = (v.metrics.get("missing") or {}).get(key) \
                or next((w for w in v.warnings if key.split("_")[0] in w), None) \
                or "no reason recorded"
            out.append((v, f"{key}: {why}"))
    return out


def _failed_html(views: list[CaseView]) -> str:
    failed = [v for v in views if v.status in ("failed", "skipped", "interrupted")]
    if not failed:
        return ""
    items = "".join(f"<li><code>{html.escape(v.key)}</code> [{html.escape(v.case_id)}] "
                    f"{html.escape(v.status)}: {html.escape(v.error or '')}</li>" for v in failed)
    return f"<h2>Failed cases</h2><ul>{items}</ul>"


def _missing_html(views: list[CaseView]) -> str:
    missing = missing_headlines(views)
    if not missing:
        return ""
    items = "".join(f"<li><code>{html.escape(v.key)}</code> [{html.escape(v.case_id)}]: "
                    f"{html.escape(why)}</li>" for v, why in missing)
    return f"<h2>Headline metric missing</h2><ul>{items}</ul>"


def report_html(name: str, description: str, table: pd.DataFrame,
                campaign_figures: list[Path]) -> str:
    """The text of ``report.html`` for a campaign's results table."""
    views = [case_view(r) for r in table.to_dict("records")]
    counts = table["status"].value_counts().to_dict() if "status" in table.columns else {}
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
             f"<title>{html.escape(name)}: campaign report</title><style>{_STYLE}</style></head><body>",
             f"<h1>Campaign <code>{html.escape(name)}</code></h1>"]
    if description:
        parts.append(f"<p>{html.escape(description)}</p>")
    parts.append("<p class='meta'>" + html.escape(f"{len(table)} cases: " + ", ".join(
        f"{n} {s}" for s, n in counts.items())) + "</p>")
    for step, shown in step_tables(table):
        parts.append(f"<h2>Step <code>{html.escape(step)}</code></h2>")
        if len(shown) == 1:  # one case: its card leads, every quantity folded away below it
            shown = pd.DataFrame({"quantity": list(shown.columns), "value": list(shown.iloc[0])})
            folded = (f"<details><summary>all {len(shown)} quantities of this case</summary>"
                      f"{_table_html(shown)}</details>")
        else:
            parts.append(_table_html(shown))
            folded = ""
        parts += [card_html(v) for v in views if v.step == step and v.status == "finished"]
        parts.append(folded)
    if campaign_figures:
        parts.append("<h2>Campaign figures</h2>")
        parts += [_img(p, p.stem.replace("_", " ")) for p in campaign_figures if p.exists()]
    parts += [_failed_html(views), _missing_html(views)]
    stamp = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    parts.append(f"<p class='meta'>written {stamp} from the campaign's results table and each "
                 "case's result.json</p></body></html>")
    return "\n".join(p for p in parts if p)


def write_html_report(folder: str | os.PathLike[str], name: str, description: str,
                      table: pd.DataFrame, campaign_figures: list[Path]) -> Path:
    """Write ``report.html`` into the campaign folder (atomically); returns its path."""
    from ...rundir import atomic_write_text

    path = Path(folder) / REPORT_HTML
    atomic_write_text(path, report_html(name, description, table, campaign_figures))
    return path
