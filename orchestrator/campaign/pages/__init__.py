"""Reports a person reads: per-step figures and headline metrics, tables that fit their steps,
and a self-contained HTML page (``report.html``) beside the campaign's ``report.md``.

The package reads what the runs left behind (the campaign's results table, each case's
``result.json``, ``scene.toml`` and its figures) and never re-runs anything.
"""
from .html import write_html_report

__all__ = ["write_html_report"]
