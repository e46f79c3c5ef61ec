"""How the porosity of a window scatters as the window shrinks, on a settled bed.

Reads the final dump of a finished bed case (``final.dump``), takes its bulk region (the bed
analysis' margins from walls, floor and free surface) and measures the porosity of many windows
at random positions inside it:

* slabs of the full bulk width and height h (h from 0.25 to 16 grain diameters);
* cubes of edge s (s from 1 to 8 diameters).

For every size it prints the mean and standard deviation of the porosity over positions, the
mean number of grain centres inside, and the sub-window error estimate of
:func:`orchestrator.post.bed.porosity_support` averaged over positions (to compare with the
measured spread).  The thresholds in ``orchestrator.post.bed`` come from this table
(``orchestrator/post/README.md``).

    python benchmarks/porosity_window_spread.py runs/bed-quick/<case-id> [--positions 200]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from orchestrator.post import metrics
from orchestrator.post.bed import bed_window, porosity_support
from orchestrator.post.dump_text import DumpReader
from orchestrator.scene import load_scene


def _windows(bulk_lo: np.ndarray, bulk_hi: np.ndarray, size: np.ndarray, n: int,
             rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    room = bulk_hi - bulk_lo - size
    if np.any(room < 0):
        return []
    starts = bulk_lo + rng.uniform(0.0, 1.0, (n, 3)) * room
    return [(s, s + size) for s in starts]


def _stats(x: np.ndarray, r: np.ndarray, wins: list) -> dict[str, float]:
    phis, counts, errs = [], [], []
    for lo, hi in wins:
        near = np.all((x > lo - r[:, None]) & (x < hi + r[:, None]), axis=1)
        phis.append(metrics.porosity_in_window(x[near], r[near], lo, hi))
        counts.append(int(np.all((x[near] >= lo) & (x[near] <= hi), axis=1).sum()))
        errs.append(porosity_support(x[near], r[near], lo, hi)["porosity_err"])
    return {"mean": float(np.mean(phis)), "sd": float(np.std(phis, ddof=1)),
            "grains": float(np.mean(counts)), "subwindow_err": float(np.nanmean(errs))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", type=Path, help="a finished bed case directory")
    ap.add_argument("--positions", type=int, default=200, help="windows per size")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", type=Path, default=None, help="also write the table here")
    a = ap.parse_args()
    scene = load_scene(a.case / "scene.toml")
    with DumpReader(a.case / "final.dump") as reader:
        fr = reader[-1]
    x, r = fr.positions, fr["radius"]
    c = scene.container
    lo, hi, height = bed_window(x, r, list(c.lo), list(c.hi), list(c.walls))
    d = 2.0 * float(np.median(r))
    rng = np.random.default_rng(a.seed)
    full = metrics.porosity_in_window(x, r, lo, hi)
    print(f"bed height {height * 1e3:.2f} mm, bulk window {np.round((hi - lo) / d, 2)} d, "
          f"porosity {full:.4f}")
    rows = []
    print(f"{'window':>22} {'grains':>8} {'mean':>8} {'sd':>8} {'sub-err':>8}")
    for h in (0.25, 0.5, 1, 1.5, 2, 3, 4, 6, 8, 12, 16):
        size = np.array([hi[0] - lo[0], hi[1] - lo[1], h * d])
        wins = _windows(lo, hi, size, a.positions, rng)
        if wins:
            s = _stats(x, r, wins)
            rows.append({"shape": "slab", "size_d": h, **s})
            print(f"{'slab h = %g d' % h:>22} {s['grains']:8.1f} {s['mean']:8.4f} {s['sd']:8.4f} "
                  f"{s['subwindow_err']:8.4f}")
    for e in (1, 1.5, 2, 3, 4, 5, 6, 8):
        wins = _windows(lo, hi, np.full(3, e * d), a.positions, rng)
        if wins:
            s = _stats(x, r, wins)
            rows.append({"shape": "cube", "size_d": e, **s})
            print(f"{'cube s = %g d' % e:>22} {s['grains']:8.1f} {s['mean']:8.4f} {s['sd']:8.4f} "
                  f"{s['subwindow_err']:8.4f}")
    if a.json:
        a.json.write_text(json.dumps({"bulk_porosity": full, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
