"""The final state of a dust-aggregate collision for the eye: an OVITO-readable dump and a
picture of the remnant and the fragments, coloured by the aggregate each grain came from.

``remnant.dump`` is LAMMPS ``dump custom`` text (one frame) with the columns
``id type x y z radius origin fragment``: ``origin`` 0 for aggregate A (the first of
``aggregates.sizes``), 1 for B; ``type`` = origin + 1 (what OVITO colours by default);
``fragment`` the rank of the grain's fragment by size (0 = the largest remnant, 1 the second,
...; ties in the order of the fragment labels). OVITO reads it with its LAMMPS dump reader
(radius column -> particle radius). ``remnant.png`` shows the largest remnant and, beside it,
the other fragments, coloured by origin (:func:`draw_remnant`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

DUMP_FILE = "remnant.dump"
PICTURE_FILE = "remnant.png"
#: Colours of aggregates A and B (full, light).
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
    return float(np.clip(20000.0 / max(n, 1), 0.1, 20.0))


def _scatter_by_origin(ax, xy: np.ndarray, labels: np.ndarray, size: float, shade: int) -> None:
    """One scatter of points coloured by origin, drawn in a shuffled (seeded) order so that
    neither aggregate's colour covers the other's."""
    order = np.random.default_rng(0).permutation(len(xy))
    colours = np.where(labels[order] == 0, COLOURS[0][shade], COLOURS[1][shade])
    ax.scatter(xy[order, 0], xy[order, 1], s=size, c=colours, lw=0, rasterized=True)


def draw_remnant(path: Path, x: np.ndarray, labels: np.ndarray, frag: np.ndarray,
                 title: str = "") -> None:
    """Draw ``remnant.png``, two views of the final state projected on the x-z plane (the
    collision runs along x): the largest remnant alone, each grain in the colour of its
    aggregate (A blue, B orange); and the whole field, the remnant in grey and every other
    fragment in the colour of its grains' aggregates."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    labels = np.asarray(labels)
    big = fragment_rank(frag) == 0
    xz = x[:, [0, 2]] * 1e6
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 5.2))
    _scatter_by_origin(left, xz[big], labels[big], _marker_size(int(big.sum())), 0)
    left.set_title(f"largest remnant: {int((big & (labels == 0)).sum())} grains from A, "
                   f"{int((big & (labels == 1)).sum())} from B", fontsize=9)
    right.scatter(xz[big, 0], xz[big, 1], s=_marker_size(len(x)), c="#b0b0b0", lw=0,
                  rasterized=True)
    rest = ~big
    _scatter_by_origin(right, xz[rest], labels[rest], 4.0 * _marker_size(len(x)), 0)
    right.set_title(f"other fragments: {int(len(np.unique(frag)) - 1)}, "
                    f"{int((rest & (labels == 0)).sum())} grains from A, "
                    f"{int((rest & (labels == 1)).sum())} from B (remnant grey)", fontsize=9)
    for ax in (left, right):
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (um, collision axis)")
        ax.set_ylabel("z (um)")
    handles = [Line2D([], [], ls="", marker="o", color=COLOURS[k][0], label=f"from {'AB'[k]}")
               for k in (0, 1)]
    left.legend(handles=handles, fontsize=8, loc="upper left")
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
