"""Impact cratering analysis: crater profile in time, ejecta launch positions and speeds, the
cumulative ejecta curve of the review's Fig. 2 against Housen & Holsapple (2011).

Definitions (stated because the literature varies):

* Surface: the height map of the tops of the highest grains in square cells of one grain
  diameter (:func:`orchestrator.post.metrics.surface_height_map`); the crater profile is the
  azimuthal mean of (height - initial height) in rings of one diameter around the impact point.
  Moving grains (speed > ``0.5 sqrt(g d)``) are left out of a frame's surface (airborne ejecta).
* Crater radius: where the profile, going outward from its minimum, first rises back to zero
  (linear interpolation); depth: minus the profile minimum; volume: the missing volume inside
  the radius.  The transient crater is the frame of largest volume; the crater has stopped
  growing at the first frame whose volume is within 2 % of that largest volume.
* Ejecta: grains that rise more than one radius above the initial surface under them with an
  upward velocity; launch position and speed are those of the first dump frame in which they do.
  Volumes are bulk volumes, mass / rho_bulk, as in Housen & Holsapple's M/rho.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..physics.ejecta import crater_radius_gravity, hh2011_ejecta_curve, power_law_slope
from .dump_text import DumpReader
from .metrics import surface_height_map
from .support import set_missing, set_support
from .track import read_track

#: A frame's crater has stopped growing once its volume is within this fraction of the largest.
GROWTH_TOLERANCE = 0.02
#: Fewest rings (one grain diameter wide) inside the crater radius for the radius to be
#: reported: a narrower depression is not resolved by the azimuthal profile.
MIN_CRATER_RINGS = 2.0
#: Fewest ejecta grains for the slope of the ejecta curve (its middle 25-90 % of speeds).
MIN_EJECTA_FOR_SLOPE = 20
#: Metrics that follow from the crater radius.
RADIUS_METRICS = ("crater_radius_m", "crater_volume_m3", "depth_to_diameter",
                  "crater_radius_over_pi_scaling")


def _height_map(x: np.ndarray, r: np.ndarray, lo: list[float], hi: list[float], cell: float) -> np.ndarray:
    h, _, _ = surface_height_map(x, r, lo[:2], hi[:2], cell)
    return h


def _cell_centres(lo: list[float], hi: list[float], cell: float, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    xs = lo[0] + (np.arange(shape[0]) + 0.5) * cell
    ys = lo[1] + (np.arange(shape[1]) + 0.5) * cell
    return np.meshgrid(xs, ys, indexing="ij")


def radial_profile(dh: np.ndarray, cx: np.ndarray, cy: np.ndarray, centre: tuple[float, float],
                   ring: float, r_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Azimuthal mean of a height change map in rings of width ``ring`` (m): (r centres, mean)."""
    rr = np.hypot(cx - centre[0], cy - centre[1]).ravel()
    vals = dh.ravel()
    ok = np.isfinite(vals) & (rr < r_max)
    edges = np.arange(0.0, r_max + ring, ring)
    idx = np.digitize(rr[ok], edges) - 1
    sums = np.bincount(idx, weights=vals[ok], minlength=len(edges) - 1)[: len(edges) - 1]
    counts = np.bincount(idx, minlength=len(edges) - 1)[: len(edges) - 1]
    with np.errstate(invalid="ignore"):
        mean = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return 0.5 * (edges[:-1] + edges[1:]), mean


def crater_shape(r: np.ndarray, profile: np.ndarray) -> dict[str, float]:
    """Radius (m), depth (m) and rim height (m) of a radial depression profile."""
    ok = np.isfinite(profile)
    r, p = r[ok], profile[ok]
    if len(p) < 3 or p.min() >= 0:
        return {"radius": 0.0, "depth": 0.0, "rim_height": 0.0, "deepest_at": 0.0,
                "reaches_edge": False}
    k = int(np.argmin(p))
    radius, edge = float(r[-1]), True
    for j in range(k, len(p) - 1):
        if p[j] < 0 <= p[j + 1]:
            radius = float(r[j] + (r[j + 1] - r[j]) * (-p[j]) / (p[j + 1] - p[j]))
            edge = False
            break
    outside = p[r >= radius]
    return {"radius": radius, "depth": float(-p[k]), "deepest_at": float(r[k]),
            "rim_height": float(outside.max()) if outside.size else 0.0, "reaches_edge": edge}


def crater_volume(dh: np.ndarray, cx: np.ndarray, cy: np.ndarray, centre: tuple[float, float],
                  radius: float, cell: float) -> float:
    """Missing volume inside ``radius`` (m^3)."""
    inside = (np.hypot(cx - centre[0], cy - centre[1]) <= radius) & np.isfinite(dh)
    return float(-np.clip(dh[inside], None, 0.0).sum() * cell * cell)


def find_ejecta(ejecta_dump: Path, h0: np.ndarray, lo: list[float], cell: float,
                centre: tuple[float, float], projectile_id: int) -> dict[str, np.ndarray]:
    """Launch data of every ejected grain: id, launch distance x (m), speed (m/s), angle (deg),
    radius (m), launch time step."""
    seen: dict[int, tuple] = {}
    nx, ny = h0.shape
    with DumpReader(ejecta_dump) as reader:
        for fr in reader:
            if fr.n_atoms == 0:
                continue
            ids = fr["id"]
            x, y, z = fr["x"], fr["y"], fr["z"]
            vz = fr["vz"]
            ix = np.clip(((x - lo[0]) / cell).astype(int), 0, nx - 1)
            iy = np.clip(((y - lo[1]) / cell).astype(int), 0, ny - 1)
            base = h0[ix, iy]
            base = np.where(np.isfinite(base), base, np.nanmedian(h0))
            launched = (z - fr["radius"] > base + fr["radius"]) & (vz > 0) & (ids != projectile_id)
            for k in np.flatnonzero(launched):
                i = int(ids[k])
                if i in seen:
                    continue
                v = np.array([fr["vx"][k], fr["vy"][k], vz[k]])
                seen[i] = (float(np.hypot(x[k] - centre[0], y[k] - centre[1])),
                           float(np.linalg.norm(v)),
                           float(np.degrees(np.arctan2(v[2], np.hypot(v[0], v[1])))),
                           float(fr["radius"][k]), int(fr.timestep))
    if not seen:
        return {k: np.array([]) for k in ("id", "x", "speed", "angle", "radius", "step")}
    arr = np.array(list(seen.values()))
    return {"id": np.array(list(seen.keys())), "x": arr[:, 0], "speed": arr[:, 1],
            "angle": arr[:, 2], "radius": arr[:, 3], "step": arr[:, 4].astype(int)}


def cumulative_volume(speeds: np.ndarray, volumes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """V(>v): speeds sorted descending and the cumulative volume of ejecta at least that fast."""
    order = np.argsort(-speeds)
    return speeds[order], np.cumsum(volumes[order])


def analyse_impact(case: Path, bed_dir: Path, scene: Any, bed: Any, context: Any,
                   dt: float) -> dict[str, Any]:
    """Crater and ejecta metrics of an impact case; writes ``crater.json`` and PNG plots.

    ``context``: the impact's deck context (:class:`orchestrator.kinds.impact.ImpactDeck`):
    its ``impact_centre`` (m), ``projectile`` (id, mass in kg) and ``surface_z`` (m) are read.
    """
    c = bed.container
    lo, hi = list(c.lo), list(c.hi)
    with DumpReader(bed_dir / "final.dump") as reader:
        f0 = reader[-1]
    d = 2.0 * float(np.median(f0["radius"]))
    cell = d
    h0 = _height_map(f0.positions, f0["radius"], lo, hi, cell)
    cx, cy = _cell_centres(lo, hi, cell, h0.shape)
    centre = tuple(context.impact_centre)
    pid = int(context.projectile.id)
    g = scene.gravity.magnitude
    r_max = 0.5 * min(hi[0] - lo[0], hi[1] - lo[1]) - d
    v_cut = 0.5 * math.sqrt(g * d)

    frames = []
    empty_frames = 0
    with DumpReader(case / "trajectory.dump") as reader:
        for fr in reader:
            if fr.n_atoms == 0:  # no grains, no surface: the frame says nothing of the crater
                empty_frames += 1
                continue
            keep = fr["id"] != pid
            if "vx" in fr:
                speed = np.sqrt(fr["vx"] ** 2 + fr["vy"] ** 2 + fr["vz"] ** 2)
                keep &= speed < v_cut
            h = _height_map(fr.positions[keep], fr["radius"][keep], lo, hi, cell)
            dh = h - h0
            rr, prof = radial_profile(dh, cx, cy, centre, d, r_max)
            shape = crater_shape(rr, prof)
            vol = crater_volume(dh, cx, cy, centre, shape["radius"], cell)
            frames.append({"step": fr.timestep, "time_s": fr.timestep * dt, "profile": prof,
                           **shape, "volume": vol})
    if not frames:
        out = {"crater_frames": 0, "frames_without_atoms": empty_frames}
        set_missing(out, "no trajectory frame with grains to measure the surface in",
                    *RADIUS_METRICS, "crater_depth_m", "ejecta_slope")
        return out
    vols = np.array([f["volume"] for f in frames])
    k_max = int(np.argmax(vols))
    grown = np.flatnonzero(vols >= (1.0 - GROWTH_TOLERANCE) * vols.max())
    final, transient = frames[-1], frames[k_max]

    rho_bulk = bed_bulk_density(bed_dir, f0)
    p = scene.projectile
    delta = context.projectile.mass / (4.0 / 3.0 * math.pi * p.radius**3)
    R_c = final["radius"] if final["radius"] > 0 else float("nan")
    ej = find_ejecta(case / "ejecta.dump", h0, lo, cell, centre, pid)
    ej_vol = grain_density(f0) * 4.0 / 3.0 * math.pi * ej["radius"] ** 3 / rho_bulk
    v_sorted, V_cum = cumulative_volume(ej["speed"], ej_vol)
    v_norm = v_sorted / math.sqrt(g * R_c) if R_c == R_c else v_sorted
    V_norm = V_cum / R_c**3 if R_c == R_c else V_cum
    slope, slope_range = _middle_slope(v_norm, V_norm)
    hh = hh2011_ejecta_curve(p.radius, p.speed, delta, rho_bulk, g)
    R_pi = crater_radius_gravity(p.radius, p.speed, delta, rho_bulk, g)
    track = read_track(case / "projectile.txt")

    out: dict[str, Any] = {
        "crater_radius_m": final["radius"], "crater_depth_m": final["depth"],
        "crater_rim_height_m": final["rim_height"], "crater_volume_m3": final["volume"],
        "depth_to_diameter": final["depth"] / (2 * final["radius"]) if final["radius"] else None,
        "transient_crater_radius_m": transient["radius"], "transient_crater_depth_m": transient["depth"],
        "transient_time_s": transient["time_s"],
        "growth_end_time_s": frames[int(grown[0])]["time_s"],
        "pi_scaling_radius_m": R_pi,
        "crater_radius_over_pi_scaling": final["radius"] / R_pi,
        "bulk_density_kg_m3": rho_bulk, "bulk_density_from": bed_solid_fraction(bed_dir)[1],
        "ejecta_count": int(len(ej["id"])),
        "ejecta_bulk_volume_m3": float(ej_vol.sum()),
        "ejecta_slope": slope, "ejecta_slope_range": slope_range,
        "hh2011_slope": -3 * 0.41,
        # depth of the projectile's lowest point below the initial free surface
        "projectile_penetration_m": (context.surface_z - (track["z"][-1] - p.radius))
        if track else None,
        "crater_reaches_box_edge": bool(final["reaches_edge"]),
        "crater_deepest_at_m": final["deepest_at"],
        "crater_frames": len(frames),
    }
    out["frames_without_atoms"] = empty_frames
    if track is None:
        set_missing(out, "no projectile record (projectile.txt)", "projectile_penetration_m")
    _crater_support(out, final, d, r_max, len(frames))
    _ejecta_support(out, len(ej["id"]), slope, slope_range, v_norm)
    _write_outputs(case, frames, rr, ej, v_norm, V_norm, hh, out, R_c, d)
    return out


def _crater_support(out: dict[str, Any], final: dict[str, Any], d: float, r_max: float,
                    n_frames: int) -> None:
    """State the crater radius' support (rings inside it, frames) and drop an unsupported one."""
    rings = final["radius"] / d if d > 0 else 0.0
    set_support(out, "crater_radius_m", rings=rings, ring_width_m=d, analysed_radius_m=r_max,
                frames=n_frames, min_rings=MIN_CRATER_RINGS)
    if final["radius"] <= 0:
        set_missing(out, "no depression below the initial surface", *RADIUS_METRICS,
                    "crater_depth_m")
    elif final["reaches_edge"]:
        set_missing(out, f"the depression reaches the edge of the analysed disc (r = "
                    f"{r_max * 1e3:.3g} mm): the radius is only a lower bound (use a wider bed)",
                    *RADIUS_METRICS)
    elif rings < MIN_CRATER_RINGS:
        set_missing(out, f"crater radius {rings:.2g} grain diameters, below the "
                    f"{MIN_CRATER_RINGS:g} rings the profile needs to resolve it", *RADIUS_METRICS)


def _ejecta_support(out: dict[str, Any], n_ejecta: int, slope: float | None,
                    slope_range: list[float] | None, v_norm: np.ndarray) -> None:
    """State the ejecta slope's support (ejecta grains, points in its fit) or why it is missing."""
    in_fit = int(((v_norm >= slope_range[0]) & (v_norm <= slope_range[1])).sum()) \
        if slope_range else 0
    set_support(out, "ejecta_slope", ejecta_grains=n_ejecta, points_in_fit=in_fit,
                min_ejecta=MIN_EJECTA_FOR_SLOPE)
    if slope is not None:
        return
    if n_ejecta == 0:
        set_missing(out, "no ejecta", "ejecta_slope")
    elif n_ejecta < MIN_EJECTA_FOR_SLOPE:
        set_missing(out, f"{n_ejecta} ejecta grains, below the {MIN_EJECTA_FOR_SLOPE} the "
                    "slope needs", "ejecta_slope")
    else:
        set_missing(out, "fewer than 3 distinct points in the middle of the ejecta curve",
                    "ejecta_slope")


def _middle_slope(v_norm: np.ndarray, V_norm: np.ndarray) -> tuple[float | None, list[float] | None]:
    """Slope of the middle of the measured curve: between the 25th and 90th percentiles of the
    ejecta speeds (the fastest few come from the jetting near the impact point, the slowest
    from the rim and are cut by the dump threshold)."""
    if len(v_norm) < MIN_EJECTA_FOR_SLOPE:
        return None, None
    lo, hi = np.percentile(v_norm, [25, 90])
    try:
        return power_law_slope(v_norm, V_norm, float(lo), float(hi)), [float(lo), float(hi)]
    except ValueError:
        return None, None


def grain_density(frame: Any) -> float:
    """Density of the grains of a frame with ``mass`` and ``radius`` columns, kg/m^3."""
    return float(frame["mass"][0] / (4.0 / 3.0 * math.pi * frame["radius"][0] ** 3))


def bed_solid_fraction(bed_dir: Path) -> tuple[float, str]:
    """The bed's solid fraction from its ``result.json`` and where it comes from.

    Returns
    -------
    (float, str)
        The bulk-window solid fraction and ``"bulk window"``; where the bed's window was too
        small for one (``solid_fraction`` None), the whole-bed value (grain volume over floor
        area x bed height, which includes the looser wall and surface layers) and
        ``"whole bed"``.

    Raises
    ------
    ValueError
        If the result holds neither.
    """
    res = json.loads((bed_dir / "result.json").read_text())
    m = res["metrics"]
    if m.get("solid_fraction") is not None:
        return float(m["solid_fraction"]), "bulk window"
    if m.get("solid_fraction_whole_bed") is not None:
        return float(m["solid_fraction_whole_bed"]), "whole bed"
    raise ValueError(f"{bed_dir / 'result.json'}: metrics.solid_fraction is missing "
                     f"({(m.get('missing') or {}).get('solid_fraction', 'no reason given')}) and "
                     "there is no solid_fraction_whole_bed: re-analyse the bed")


def bed_bulk_density(bed_dir: Path, final_frame: Any = None) -> float:
    """Bulk density of the bed (kg/m^3): solid fraction x grain density, from its result
    (``final_frame``: the bed's final state, when the caller has read it already); the solid
    fraction as :func:`bed_solid_fraction` gives it."""
    phi, _ = bed_solid_fraction(bed_dir)
    if final_frame is None:
        with DumpReader(bed_dir / "final.dump") as reader:
            final_frame = reader[-1]
    return phi * grain_density(final_frame)


def _write_outputs(case: Path, frames: list[dict], rr: np.ndarray, ej: dict, v_norm: np.ndarray,
                   V_norm: np.ndarray, hh: Any, metrics: dict[str, Any], R_c: float, d: float) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    picks = sorted(set(np.linspace(0, len(frames) - 1, min(6, len(frames))).astype(int)))
    for k in picks:
        f = frames[k]
        prof = f["profile"]
        ax.plot(np.concatenate([-rr[::-1], rr]) * 1e3, np.concatenate([prof[::-1], prof]) * 1e3,
                label=f"t = {f['time_s'] * 1e3:.1f} ms")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("distance from impact point (mm)")
    ax.set_ylabel("surface change (mm)")
    radius, depth = metrics.get("crater_radius_m"), metrics.get("crater_depth_m")
    ax.set_title("crater profile (radius "
                 + (f"{radius * 1e3:.1f} mm" if radius is not None else "not resolved")
                 + (f", depth {depth * 1e3:.1f} mm)" if depth is not None else ")"))
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(case / "crater_profile.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5, 4))
    if len(v_norm):
        ax.loglog(v_norm, V_norm, ".", ms=3, label=f"DEM ({len(v_norm)} ejecta)")
    ax.loglog(hh.v_norm, hh.volume_norm, "-", label="Housen & Holsapple 2011 (sand)")
    floor = min([*(V_norm[V_norm > 0] if len(v_norm) else []), hh.volume_norm.max()]) / 10.0
    ax.set_ylim(bottom=max(floor, 1e-6))
    ax.set_xlabel(r"$v / \sqrt{g R_c}$")
    ax.set_ylabel(r"$V(>v) / R_c^3$")
    s = metrics.get("ejecta_slope")
    ax.set_title(f"ejecta: slope {s:.2f} vs -1.23" if s is not None else "ejecta")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(case / "ejecta_curve.png", dpi=120)
    plt.close(fig)

    if len(ej["x"]):
        fig, ax = plt.subplots(figsize=(5, 4))
        ax.semilogy(ej["x"] / R_c, ej["speed"], ".", ms=3)
        ax.set_xlabel("launch distance / crater radius")
        ax.set_ylabel("launch speed (m/s)")
        fig.tight_layout()
        fig.savefig(case / "ejecta_launch.png", dpi=120)
        plt.close(fig)

    table = {"profile_r_m": rr.tolist(),
             "frames": [{k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in f.items()}
                        for f in frames],
             "ejecta": {k: v.tolist() for k, v in ej.items()}}
    (case / "crater.json").write_text(json.dumps(table))
