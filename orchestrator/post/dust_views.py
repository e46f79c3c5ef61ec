"""The final state of a dust-aggregate collision for the eye: an OVITO-readable dump and a
picture of the remnant and the fragments, coloured by the aggregate each grain came from.

``remnant.dump`` is LAMMPS ``dump custom`` text (one frame) with the columns
``id type x y z radius origin fragment``: ``origin`` 0 for aggregate A (the first of
``aggregates.sizes``), 1 for B; ``type`` = origin + 1 (what OVITO colours by default);
``fragment`` the rank of the grain's fragment by size (0 = the largest remnant, 1 the second,
...; ties in the order of the fragment labels). OVITO reads it with its LAMMPS dump reader
(radius column -> particle radius). ``remnant.png`` projects the grains on the x-z and x-y
planes (the collision runs along x): the largest remnant in full colour, the other fragments
in light colours on top of it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

DUMP_FILE = "remnant.dump"
PICTURE_FILE = "remnant.png"
#: Colours of aggregates A and B: (remnant, other fragments).
COLOURS = {0: ("#1f4e9c", "#8fb4ea"), 1: ("#c8551b", "#f3b58f")}


def fragment_rank(frag: np.ndarray) -> np.ndarray:
    """Each grain's fragment rank by size (0 = largest); ties keep the order of the labels."""
    sizes = np.bincount(frag)
    order = np.argsort(-sizes, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[frag]


def write_remnant_dump(path: Path, x: np.ndarray, r: float, labels: np.ndarray,
                       frag: np.ndarray, step: int = 0) -> None:
    """Write ``remnant.dump`` (module docstring): positions ``x`` (m), grain radius ``r`` (m),
    origin ``labels`` (0/1) and fragment labels ``frag`` of each grain."""
    from .dump_writer import DumpWriter

    n = len(x)
    labels = np.asarray(labels, dtype=np.int64)
    box = np.array([x.min(axis=0) - r, x.max(axis=0) + r]) if n else np.zeros((2, 3))
    cols = {"id": np.arange(1, n + 1), "type": labels + 1, "x": x[:, 0], "y": x[:, 1],
            "z": x[:, 2], "radius": np.full(n, float(r)), "origin": labels,
            "fragment": fragment_rank(frag).astype(np.int64)}
    with DumpWriter(path, boundary=("ss", "ss", "ss"), float_format="%.10g") as wr:
        wr.write_frame(int(step), box, cols)


def _marker_size(n: int) -> float:
    """Scatter marker area (points^2) that keeps 10^2 to 10^6 grains readable."""
    return float(np.clip(4000.0 / max(n, 1), 0.05, 20.0))


def draw_remnant(path: Path, x: np.ndarray, labels: np.ndarray, frag: np.ndarray,
                 title: str = "") -> None:
    """Draw ``remnant.png``: two projections (x-z, x-y) of the final state, the largest
    remnant in the full colour of each grain's aggregate, other fragments in light colours."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = np.asarray(labels)
    big = fragment_rank(frag) == 0
    um = x * 1e6
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.2))
    size = _marker_size(len(x))
    for ax, (k, name) in zip(axes, ((2, "z"), (1, "y"))):
        for lab in (0, 1):
            sel = big & (labels == lab)
            ax.scatter(um[sel, 0], um[sel, k], s=size, c=COLOURS[lab][0], lw=0, rasterized=True,
                       label=f"remnant, from {'AB'[lab]} ({int(sel.sum())} grains)")
        for lab in (0, 1):
            sel = ~big & (labels == lab)
            ax.scatter(um[sel, 0], um[sel, k], s=2.0 * size, c=COLOURS[lab][1], lw=0,
                       rasterized=True,
                       label=f"other fragments, from {'AB'[lab]} ({int(sel.sum())} grains)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (um, collision axis)")
        ax.set_ylabel(f"{name} (um)")
    axes[0].legend(fontsize=7, markerscale=max(1.0, 6.0 / np.sqrt(size)), loc="upper left")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def remnant_origin(labels: np.ndarray, frag: np.ndarray) -> dict[str, int]:
    """Grains of the largest remnant from aggregate A and from B."""
    big = fragment_rank(frag) == 0
    labels = np.asarray(labels)
    return {"A": int((big & (labels == 0)).sum()), "B": int((big & (labels == 1)).sum())}


def largest_fragments(frag: np.ndarray, count: int = 10) -> list[int]:
    """Grains of the ``count`` largest fragments, largest first."""
    return [int(s) for s in np.sort(np.bincount(frag))[::-1][:count]]
