"""What a matplotlib figure shows, for tests that check a plot's content rather than its
existence: axes, labels, and the series each axes draws (label and number of points)."""
from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Any, Iterator

import numpy as np


def figure_summary(fig: Any) -> list[dict[str, Any]]:
    """One dict per axes: ``xlabel``, ``ylabel``, ``title``, ``xscale``, ``yscale``, ``ylim``,
    ``lines`` (list of (label, x, y) with x, y as arrays), ``errorbars`` (list of (label, n))."""
    out = []
    for ax in fig.axes:
        lines = [(ln.get_label(), np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float))
                 for ln in ax.get_lines()]
        errorbars = [(c.get_label(), len(c.lines[0].get_xdata())) for c in ax.containers
                     if hasattr(c, "has_yerr")]
        out.append({"xlabel": ax.get_xlabel(), "ylabel": ax.get_ylabel(), "title": ax.get_title(),
                    "xscale": ax.get_xscale(), "yscale": ax.get_yscale(), "ylim": ax.get_ylim(),
                    "lines": lines, "errorbars": errorbars})
    return out


@contextlib.contextmanager
def saved_figures() -> Iterator[dict[str, list[dict[str, Any]]]]:
    """Record :func:`figure_summary` of every figure saved with ``Figure.savefig`` inside the
    block, keyed by the file name it was saved to."""
    from matplotlib.figure import Figure

    seen: dict[str, list[dict[str, Any]]] = {}
    original = Figure.savefig

    def spy(self, fname, *args, **kwargs):
        seen[Path(str(fname)).name] = figure_summary(self)
        return original(self, fname, *args, **kwargs)

    Figure.savefig = spy
    try:
        yield seen
    finally:
        Figure.savefig = original
