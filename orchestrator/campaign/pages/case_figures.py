"""Per-case figures for the report: the ones the analyses already wrote, and the few they do not
(a bed's solid-fraction profile and a picture of its packing, a pair's overlap and force against
time, a dust collision's final state coloured by origin).

Missing figures are drawn once from the case's own files and kept in the case directory
(``report_*.png``); a later report reuses them while they are newer than ``result.json``.
Nothing here re-runs a case.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np

#: Figures the analyses write, per scene kind, in display order (file name, caption).
ANALYSIS_FIGURES: dict[str, tuple[tuple[str, str], ...]] = {
    "impact": (("crater_profile.png", "crater profile"),
               ("ejecta_curve.png", "ejecta mass against launch distance, with Housen & Holsapple"),
               ("ejecta_launch.png", "ejecta launch positions and speeds")),
    "penetration": (("drag.png", "drag force against speed, with the fit"),),
    "horn": (("horn_recovery.png", "recovery in the sampler horn"),),
    "aggregate": (("energy.png", "energy channels during the collision"),),
}


def _final_frame(case: Path, names: tuple[str, ...]) -> Any | None:
    """The last frame of the first dump found among ``names`` (None if there is none)."""
    from ...post.dump_text import DumpReader

    for name in names:
        path = case / name
        if path.exists():
            with DumpReader(path) as reader:
                if len(reader) == 0:
                    return None
                return reader[-1]
    return None


def _figure(width: float, height: float) -> Any:
    from matplotlib.figure import Figure
    return Figure(figsize=(width, height), layout="constrained")


def bed_figure(case: Path) -> Any | None:
    """Solid fraction against height, and a vertical cut through the settled packing
    (the circles where the plane y = middle of the box cuts the grains)."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    from ...post.metrics import solid_fraction_profile

    frame = _final_frame(case, ("final.dump",))
    if frame is None or frame.n_atoms == 0:
        return None
    pos, radius = frame.positions, np.asarray(frame["radius"], dtype=float)
    lo, hi = frame.box.bounds[:, 0], frame.box.bounds[:, 1]
    top = float((pos[:, 2] + radius).max())
    edges = np.linspace(float(lo[2]), top, 60)
    solid = solid_fraction_profile(pos, radius, edges, float((hi[0] - lo[0]) * (hi[1] - lo[1])))
    fig = _figure(8.5, 3.6)
    ax = fig.add_subplot(1, 2, 1)
    ax.plot(solid, 1e3 * 0.5 * (edges[1:] + edges[:-1]), "-", lw=1.2)
    ax.axvspan(0.55, 0.64, color="0.85", label="random loose .. close packing")
    ax.set_xlabel("solid fraction of the slab")
    ax.set_ylabel("height z (mm)")
    ax.legend(fontsize="small", loc="upper right")
    ax.grid(alpha=0.3)
    cut = fig.add_subplot(1, 2, 2)
    y_mid = 0.5 * float(lo[1] + hi[1])
    dy = pos[:, 1] - y_mid
    hit = np.abs(dy) < radius
    circles = [Circle((1e3 * x, 1e3 * zc), 1e3 * np.sqrt(r * r - d * d))
               for x, zc, r, d in zip(pos[hit, 0], pos[hit, 2], radius[hit], dy[hit])]
    cut.add_collection(PatchCollection(circles, facecolor="tan", edgecolor="0.3", lw=0.3))
    cut.set_xlim(1e3 * float(lo[0]), 1e3 * float(hi[0]))
    cut.set_ylim(1e3 * float(lo[2]), 1e3 * top * 1.05)
    cut.set_aspect("equal")
    cut.set_xlabel("x (mm)")
    cut.set_ylabel("z (mm)")
    cut.set_title("vertical cut through the middle of the bed", fontsize="small")
    return fig


def _time_step(case: Path) -> float | None:
    import json

    try:
        dt = json.loads((case / "result.json").read_text()).get("dt_s")
    except (OSError, ValueError):
        return None
    return float(dt) if isinstance(dt, (int, float)) and dt > 0 else None


def _pair_series(case: Path) -> dict[str, np.ndarray] | None:
    """Time (s), overlap (m) and the normal contact force on grain 1 (N) of a one- or
    two-grain case, from its trajectory dump.

    The force is the rate of change of grain 1's momentum along the line of centres
    (central differences between dumped frames, so it is smoothed over the dump interval);
    for a drop the second body is the wall at z = 0 and the overlap is r - z.
    """
    from ...post.dump_text import DumpReader

    path, dt = case / "trajectory.dump", _time_step(case)
    final = _final_frame(case, ("final.dump",))
    if not path.exists() or dt is None or final is None or "mass" not in final.names:
        return None
    m = float(np.asarray(final.sorted_by_id()["mass"], dtype=float)[0])  # kg
    t, overlap, momentum = [], [], []
    with DumpReader(path) as reader:
        for frame in reader:
            if frame.n_atoms not in (1, 2):
                continue
            f = frame.sorted_by_id()
            r = np.asarray(f["radius"], dtype=float)
            if frame.n_atoms == 2:
                d = f.positions[1] - f.positions[0]
                n = d / np.linalg.norm(d)
                overlap.append(float(r.sum() - np.linalg.norm(d)))
            else:
                n = np.array([0.0, 0.0, -1.0])
                overlap.append(float(r[0] - f.positions[0, 2]))
            t.append(frame.timestep * dt)
            momentum.append(m * float(f.velocities[0] @ n))
    if len(t) < 3:
        return None
    time = np.asarray(t)
    return {"time": time, "overlap": np.maximum(np.asarray(overlap), 0.0),
            "force": -np.gradient(np.asarray(momentum), time)}


def pair_figure(case: Path) -> Any | None:
    """Overlap and contact force against time."""
    series = _pair_series(case)
    if series is None:
        return None
    fig = _figure(8.0, 3.2)
    t_us = 1e6 * series["time"]
    touching = np.flatnonzero(series["overlap"] > 0)
    if touching.size:  # the contact and as long again on either side
        t0, t1 = t_us[touching[0]], t_us[touching[-1]]
        keep = (t_us >= t0 - (t1 - t0)) & (t_us <= t1 + (t1 - t0))
        t_us, series = t_us[keep], {k: v[keep] for k, v in series.items()}
    ax = fig.add_subplot(1, 2, 1)
    ax.plot(t_us, 1e6 * series["overlap"], ".-", ms=3)
    ax.set_xlabel("time (us)")
    ax.set_ylabel("overlap (um)")
    ax.grid(alpha=0.3)
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.plot(t_us, series["force"], ".-", ms=3, color="C1")
    ax2.set_xlabel("time (us)")
    ax2.set_ylabel("normal force on grain 1 (N)")
    ax2.grid(alpha=0.3)
    return fig


#: Grains drawn at most in a picture of a dust collision (every k-th along the view beyond).
MAX_DRAWN_GRAINS = 40_000


def dust_figure(case: Path) -> Any | None:
    """The final state of an aggregate collision, grains coloured by the aggregate they came
    from (ids 1..N_a: the first aggregate)."""
    frame = _final_frame(case, ("final.dump", "trajectory.dump"))
    if frame is None or frame.n_atoms == 0:
        return None
    f = frame.sorted_by_id()
    pos = f.positions
    ids = np.asarray(f.ids)
    n_first = int(len(ids) // 2)  # equal halves unless the scene says otherwise
    sizes = _aggregate_sizes(case)
    if sizes is not None:
        n_first = sizes[0]
    first = ids <= ids.min() + n_first - 1
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle, Patch

    centre = np.median(pos, axis=0)
    radius = np.asarray(f["radius"], dtype=float) if "radius" in f.names else \
        np.full(len(ids), 1e-7)
    colours = np.where(first, "tab:blue", "tab:red")
    fig = _figure(8.0, 3.8)
    for i, (a, b, name) in enumerate(((0, 2, "x-z"), (0, 1, "x-y"))):
        ax = fig.add_subplot(1, 2, i + 1)
        x, y = 1e6 * (pos[:, a] - centre[a]), 1e6 * (pos[:, b] - centre[b])
        # grains drawn to scale (projected discs), back to front along the viewing axis
        depth = pos[:, 3 - a - b]
        order = np.argsort(depth)
        if order.size > MAX_DRAWN_GRAINS:  # a fixed, even subsample keeps big cases quick
            order = order[:: int(np.ceil(order.size / MAX_DRAWN_GRAINS))]
        discs = [Circle((x[k], y[k]), 1e6 * radius[k]) for k in order]
        ax.add_collection(PatchCollection(discs, facecolor=colours[order], edgecolor="0.2",
                                          lw=0.2, alpha=0.85))
        pad = 2e6 * radius.max()
        ax.set_xlim(x.min() - pad, x.max() + pad)
        ax.set_ylim(y.min() - pad, y.max() + pad)
        if i == 0:
            ax.legend(handles=[Patch(color="tab:blue", label="aggregate 1"),
                               Patch(color="tab:red", label="aggregate 2")], fontsize="small",
                      loc="best", framealpha=0.6)
        ax.set_aspect("equal")
        ax.set_xlabel(f"{name[0]} (um)")
        ax.set_ylabel(f"{name[-1]} (um)")
    fig.suptitle("final state: remnant and fragments by origin", fontsize="small")
    return fig


def _aggregate_sizes(case: Path) -> tuple[int, int] | None:
    import tomllib

    path = case / "scene.toml"
    if not path.exists():
        return None
    sizes = tomllib.loads(path.read_text()).get("aggregates", {}).get("sizes")
    return (int(sizes[0]), int(sizes[1])) if sizes and len(sizes) == 2 else None


#: Figures drawn for the report, per kind: (file name, caption, drawing function).
REPORT_FIGURES: dict[str, tuple[tuple[str, str, Callable[[Path], Any]], ...]] = {
    "bed": (("report_bed.png", "solid fraction against height; a vertical cut through the packing",
             bed_figure),),
    "pair": (("report_pair.png", "overlap and contact force against time (force from the "
              "change of momentum between dumped frames)", pair_figure),),
    "drop": (("report_pair.png", "overlap with the wall and contact force against time",
              pair_figure),),
    "aggregate": (("report_remnant.png", "final state coloured by origin", dust_figure),),
}


def _fresh(png: Path, case: Path) -> bool:
    result = case / "result.json"
    return png.exists() and (not result.exists() or png.stat().st_mtime >= result.stat().st_mtime)


def case_figures(kind: str, case: Path) -> list[tuple[Path, str]]:
    """(PNG path, caption) of every figure of a finished case, drawing the report's own once.

    A figure that cannot be drawn from the case's files (no dump, a format the drawing does
    not expect) is left out rather than failing the report.
    """
    out = [(case / name, caption) for name, caption in ANALYSIS_FIGURES.get(kind, ())
           if (case / name).exists()]
    for name, caption, draw in REPORT_FIGURES.get(kind, ()):
        png = case / name
        if not _fresh(png, case):
            try:
                fig = draw(case)
            except (OSError, ValueError, KeyError):  # files the drawing cannot read: no figure
                continue
            if fig is None:
                continue
            tmp = case / f".{name}.tmp.png"
            fig.savefig(tmp, dpi=100)
            tmp.replace(png)
        out.append((png, caption))
    return out
