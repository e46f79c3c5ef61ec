"""Shared granular metrics on plain arrays (SI units), used by both engines' scenes.

All functions take numpy arrays -- positions (N, 3) in m, radii (N,) in m,
velocities (N, 3) in m/s, masses (N,) in kg -- and know nothing of files or
engines.  ``Frame`` objects provide the arrays (``frame.positions``,
``frame["radius"]``, ``frame.velocities``).

Conventions and tolerances
--------------------------
* Solid volume is the sum of sphere volumes: the small overlaps of soft-sphere
  contacts are counted twice (a relative error of order the overlap/radius).
* :func:`sphere_box_volumes` is exact up to quadrature round-off (tested to
  < 1e-10 relative): spheres cut by one pair of parallel faces use the
  spherical-cap formula; spheres cut by faces of two or three axes integrate
  the exact disk-rectangle area along z = r sin(t) with 16-node Gauss-Legendre
  rules, split at every t where the disk touches an edge line or passes a
  corner and mapped with a cosine substitution that smooths the
  (t - t*)**1.5 behaviour there.
* Contacts (:func:`contact_pairs`, from :mod:`orchestrator.geometry.contacts`): grains i,
  j touch when ``|x_i - x_j| <= (r_i + r_j) + contact_tolerance * (r_i + r_j) / 2``, i.e.
  the gap is at most ``contact_tolerance`` times the pair's mean radius
  (default 1e-3).  Walls are not grains: wall contacts are not counted, which
  is why :func:`mean_coordination` takes a mask (see :func:`interior_mask`).
* :func:`bed_height` (default ``"solid_fraction"``): the solid-fraction profile
  in thin horizontal slabs (exact sphere-slab volumes), smoothed over one
  median grain diameter; its bulk value is the median of the smoothed profile
  where it exceeds half its maximum; the height is the highest z where the
  smoothed profile is at least half the bulk value.  For a layered (lattice)
  bed this is the top of the top layer; isolated grains above the bed do not
  move it.  ``"surface_median"`` is the median of :func:`surface_height_map`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from ..geometry.contacts import as_positions, as_radii, contact_pairs, coordination_numbers

__all__ = [
    "bed_height",
    "contact_pairs",
    "coordination_numbers",
    "interior_mask",
    "kinetic_energy",
    "masses_from_radii",
    "mean_coordination",
    "porosity_in_window",
    "solid_fraction_profile",
    "sphere_box_volumes",
    "sphere_inertias",
    "surface_height_map",
    "track_ids",
]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)
_U = 0.5 * (_GL_X + 1.0)  # nodes on [0, 1]
_WU = 0.5 * _GL_W
# cosine substitution z = a + (b - a) (1 - cos(pi u)) / 2
_S = 0.5 * (1.0 - np.cos(np.pi * _U))
_DS = 0.5 * np.pi * np.sin(np.pi * _U) * _WU
_CHUNK = 2048


# ----------------------------------------------------------------------------- volumes


def _cap_below(t: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Volume of the ball of radius r (centred at 0) below the plane z = t."""
    t = np.clip(t, -r, r)
    return np.pi * (r + t) ** 2 * (2.0 * r - t) / 3.0


def _half_plane_area(a: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Area of {x > a} in the disk of radius rho (a clipped to [-rho, rho])."""
    a = np.clip(a, -rho, rho)
    s = np.sqrt(np.maximum(rho * rho - a * a, 0.0))
    return rho * rho * np.arctan2(s, a) - a * s  # arctan2(s, a) = arccos(a / rho), well conditioned


def _corner_area(a: np.ndarray, b: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Area of {x > a, y > b} in the disk of radius rho, for a, b >= 0."""
    rho2 = rho * rho
    inside = a * a + b * b < rho2
    a = np.minimum(a, rho)
    b = np.minimum(b, rho)
    X = np.sqrt(np.maximum(rho2 - b * b, 0.0))
    sa = np.sqrt(np.maximum(rho2 - a * a, 0.0))
    # integral of (sqrt(rho^2 - x^2) - b) dx for x in [a, X]; arcsin(X / rho) = arctan2(X, b)
    val = (0.5 * (X * b + rho2 * np.arctan2(X, b))
           - 0.5 * (a * sa + rho2 * np.arctan2(a, sa))
           - b * (X - a))
    return np.where(inside, np.maximum(val, 0.0), 0.0)


def _quadrant_area(a: np.ndarray, b: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Area of {x > a, y > b} in the disk of radius rho, any signs."""
    g = _corner_area(np.abs(a), np.abs(b), rho)
    return np.where(
        a >= 0,
        np.where(b >= 0, g, _half_plane_area(a, rho) - g),
        np.where(b >= 0, _half_plane_area(b, rho) - g,
                 np.pi * rho**2 - _half_plane_area(-a, rho) - _half_plane_area(-b, rho) + g),
    )


def _rect_disk_area(x0, x1, y0, y1, rho):
    """Area of the rectangle [x0, x1] x [y0, y1] inside the disk of radius rho at the origin."""
    return (_quadrant_area(x0, y0, rho) - _quadrant_area(x1, y0, rho)
            - _quadrant_area(x0, y1, rho) + _quadrant_area(x1, y1, rho))


def _volumes_by_quadrature(a0: np.ndarray, a1: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Ball-box volumes, box [a0, a1] relative to the centres, by quadrature along z.

    With z = r sin(t) the disk radius is r cos(t), an entire function of t, so
    the only non-smooth points are where the disk touches an edge line or passes
    a corner of the rectangle; the t-range is split there and each piece gets
    Gauss-Legendre nodes through a cosine map that smooths the (t - t*)**1.5
    behaviour at its ends.
    """
    t_lo = np.arcsin(np.clip(a0[:, 2] / r, -1.0, 1.0))
    t_hi = np.arcsin(np.clip(a1[:, 2] / r, -1.0, 1.0))
    xs = (a0[:, 0], a1[:, 0])
    ys = (a0[:, 1], a1[:, 1])
    d = [np.abs(v) for v in xs + ys] + [np.hypot(x, y) for x in xs for y in ys]
    # where the disk radius r cos(t) equals d (none when d >= r: put those at -pi/2, clipped away)
    tstar = [np.where(di < r, np.arccos(np.clip(di / r, 0.0, 1.0)), -0.5 * np.pi) for di in d]
    mid = np.zeros_like(t_lo)  # also split at the equator: no piece longer than pi/2
    edges = np.stack([t_lo, t_hi, mid] + tstar + [-t for t in tstar], axis=1)
    edges = np.sort(np.clip(edges, t_lo[:, None], t_hi[:, None]), axis=1)  # (M, 19)
    lo_e, width = edges[:, :-1], np.diff(edges, axis=1)  # (M, 18)
    t = lo_e[:, :, None] + width[:, :, None] * _S  # (M, 18, n)
    rr = r[:, None, None]
    rho = rr * np.cos(t)
    w = width[:, :, None] * _DS * rho  # dz = r cos(t) dt
    e = (slice(None), None, None)
    area = _rect_disk_area(a0[:, 0][e], a1[:, 0][e], a0[:, 1][e], a1[:, 1][e], rho)
    return np.sum(area * w, axis=(1, 2))


def sphere_box_volumes(positions, radii, lo, hi) -> np.ndarray:
    """Volume of each sphere inside an axis-aligned box, exactly.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Sphere centres (m).
    radii : array_like, shape (N,) or scalar
        Sphere radii (m).
    lo, hi : array_like, shape (3,)
        Box corners (m).

    Returns
    -------
    ndarray, shape (N,)
        Volumes (m**3): 4/3 pi r**3 inside, 0 outside, the exact intersection
        for spheres cut by faces, edges or corners (relative error < 1e-10).
    """
    c = as_positions(positions)
    r = as_radii(radii, len(c))
    lo = np.asarray(lo, dtype=np.float64).reshape(3)
    hi = np.asarray(hi, dtype=np.float64).reshape(3)
    if np.any(hi < lo):
        raise ValueError(f"box hi {hi} below lo {lo}")
    a0 = lo - c
    a1 = hi - c
    rr = r[:, None]
    vol = np.zeros(len(c))
    outside = np.any((a0 >= rr) | (a1 <= -rr), axis=1)
    cut_axes = (a0 > -rr) | (a1 < rr)
    ncut = cut_axes.sum(axis=1)
    full = ~outside & (ncut == 0)
    vol[full] = 4.0 / 3.0 * np.pi * r[full] ** 3
    one = np.flatnonzero(~outside & (ncut == 1))
    if one.size:
        ax = np.argmax(cut_axes[one], axis=1)
        t0, t1, ro = a0[one, ax], a1[one, ax], r[one]
        vol[one] = _cap_below(t1, ro) - _cap_below(t0, ro)
    many = np.flatnonzero(~outside & (ncut >= 2))
    for s in range(0, many.size, _CHUNK):
        idx = many[s:s + _CHUNK]
        vol[idx] = _volumes_by_quadrature(a0[idx], a1[idx], r[idx])
    return vol


def porosity_in_window(positions, radii, lo, hi) -> float:
    """Porosity of an axis-aligned window: 1 - (solid volume inside) / (window volume).

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Grain centres (m).
    radii : array_like, shape (N,)
        Grain radii (m).
    lo, hi : array_like, shape (3,)
        Window corners (m); grains cut by the window count with their exact
        partial volume (:func:`sphere_box_volumes`).

    Returns
    -------
    float
        Porosity (dimensionless, 1 for an empty window).
    """
    lo = np.asarray(lo, dtype=np.float64).reshape(3)
    hi = np.asarray(hi, dtype=np.float64).reshape(3)
    vw = float(np.prod(hi - lo))
    if vw <= 0:
        raise ValueError(f"window volume must be positive, got lo={lo}, hi={hi}")
    solid = float(np.sum(sphere_box_volumes(positions, radii, lo, hi)))
    return 1.0 - solid / vw


def solid_fraction_profile(positions, radii, z_edges, area: float) -> np.ndarray:
    """Solid volume fraction in horizontal slabs, exact in z.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Grain centres (m).
    radii : array_like, shape (N,)
        Grain radii (m).
    z_edges : array_like, shape (K + 1,)
        Increasing, equally spaced slab edges (m).
    area : float
        Horizontal cross-section the grains are counted over (m**2).

    Returns
    -------
    ndarray, shape (K,)
        Solid fraction per slab: sphere-slab volumes (cap formula, exact)
        over ``area * thickness``.  Laterally, each grain counts whole.
    """
    p = as_positions(positions)
    r = as_radii(radii, len(p))
    edges = np.asarray(z_edges, dtype=np.float64)
    k = edges.size - 1
    dz = (edges[-1] - edges[0]) / k
    if k < 1 or not np.allclose(np.diff(edges), dz, rtol=1e-9, atol=0):
        raise ValueError("z_edges must be equally spaced and increasing")
    zc = p[:, 2]
    first = np.floor((zc - r - edges[0]) / dz).astype(np.int64)
    span = int(np.ceil(2.0 * r.max() / dz)) + 2 if r.size else 0
    vol = np.zeros(k)
    for j in range(span):
        s = first + j
        ok = (s >= 0) & (s < k)
        if not ok.any():
            continue
        ss = s[ok]
        v = _cap_below(edges[ss + 1] - zc[ok], r[ok]) - _cap_below(edges[ss] - zc[ok], r[ok])
        vol += np.bincount(ss, weights=v, minlength=k)
    return vol / (area * dz)


def interior_mask(positions, radii, lo, hi, margin: float | None = None) -> np.ndarray:
    """Grains whose centre lies at least ``margin`` inside the box [lo, hi].

    Use it to keep wall contacts and the free surface out of averages: pass the
    container walls as ``lo``/``hi`` (and, e.g., ``hi[2] = bed_height(...)``).

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Grain centres (m).
    radii : array_like, shape (N,)
        Grain radii (m).
    lo, hi : array_like, shape (3,)
        Box (m); use ``-inf``/``inf`` for open sides.
    margin : float, optional
        Distance from every face (m); default two maximum diameters.

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    p = as_positions(positions)
    r = as_radii(radii, len(p))
    if margin is None:
        margin = 4.0 * float(r.max()) if r.size else 0.0
    lo = np.asarray(lo, dtype=np.float64).reshape(3)
    hi = np.asarray(hi, dtype=np.float64).reshape(3)
    return np.all((p >= lo + margin) & (p <= hi - margin), axis=1)


def mean_coordination(positions, radii, *, mask=None, min_contacts: int = 0,
                      contact_tolerance: float = 1e-3, box=None,
                      periodic: Sequence[bool] | None = None) -> float:
    """Mean number of contacts per grain over a subset.

    Contacts are found among *all* grains; the average is taken over the
    grains selected by ``mask`` that have at least ``min_contacts`` contacts.

    Parameters
    ----------
    positions, radii, contact_tolerance, box, periodic
        See :func:`contact_pairs`.
    mask : array_like of bool, shape (N,), optional
        Grains to average over, e.g. :func:`interior_mask` to exclude grains
        touching walls (wall contacts are not counted) and the free surface.
    min_contacts : int
        Exclude rattlers: grains with fewer contacts (e.g. 1 drops free grains,
        2 drops grains that carry no load in a frictional packing, 4 is the
        frictionless convention).

    Returns
    -------
    float
        The mean (NaN if no grain qualifies).
    """
    z = coordination_numbers(positions, radii, contact_tolerance, box, periodic)
    keep = np.ones(z.size, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if keep.shape != z.shape:
        raise ValueError(f"mask must have shape {z.shape}, got {keep.shape}")
    keep = keep & (z >= min_contacts)
    return float(z[keep].mean()) if keep.any() else float("nan")


# ----------------------------------------------------------------------------- surfaces


def surface_height_map(positions, radii, lo_xy, hi_xy, cell_size: float
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Height of the top of the highest grain in each cell of a horizontal grid.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Grain centres (m).
    radii : array_like, shape (N,)
        Grain radii (m).
    lo_xy, hi_xy : array_like, shape (2,)
        Grid extent in x and y (m).
    cell_size : float
        Cell edge (m); the last row/column may be narrower.

    Returns
    -------
    heights : ndarray, shape (nx, ny)
        ``max(z + r)`` (m) over grains whose centre falls in the cell, NaN
        where no centre does.  Indexed ``[ix, iy]`` (x first).
    x_edges : ndarray, shape (nx + 1,)
    y_edges : ndarray, shape (ny + 1,)
    """
    p = as_positions(positions)
    r = as_radii(radii, len(p))
    lo = np.asarray(lo_xy, dtype=np.float64).reshape(2)
    hi = np.asarray(hi_xy, dtype=np.float64).reshape(2)
    if cell_size <= 0 or np.any(hi <= lo):
        raise ValueError("need cell_size > 0 and hi_xy > lo_xy")
    n = np.maximum(np.ceil((hi - lo) / cell_size - 1e-12).astype(int), 1)
    x_edges = np.minimum(lo[0] + cell_size * np.arange(n[0] + 1), hi[0])
    y_edges = np.minimum(lo[1] + cell_size * np.arange(n[1] + 1), hi[1])
    x_edges[-1], y_edges[-1] = hi[0], hi[1]
    ix = np.floor((p[:, 0] - lo[0]) / cell_size).astype(np.int64)
    iy = np.floor((p[:, 1] - lo[1]) / cell_size).astype(np.int64)
    ix = np.where(p[:, 0] == hi[0], n[0] - 1, ix)
    iy = np.where(p[:, 1] == hi[1], n[1] - 1, iy)
    ok = (ix >= 0) & (ix < n[0]) & (iy >= 0) & (iy < n[1])
    top = np.full(n[0] * n[1], -np.inf)
    np.maximum.at(top, ix[ok] * n[1] + iy[ok], p[ok, 2] + r[ok])
    heights = np.where(np.isfinite(top), top, np.nan).reshape(n[0], n[1])
    return heights, x_edges, y_edges


def _running_mean(v: np.ndarray, width: int) -> np.ndarray:
    if width <= 1:
        return v.copy()
    kernel = np.ones(width) / width
    return np.convolve(v, kernel, mode="same")


def bed_height(positions, radii, *, method: str = "solid_fraction", lo_xy=None, hi_xy=None,
               slab: float | None = None, cell_size: float | None = None) -> float:
    """Free-surface height of a granular bed (m).

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Grain centres (m).
    radii : array_like, shape (N,)
        Grain radii (m).
    method : {"solid_fraction", "surface_median"}
        ``"solid_fraction"``: the highest z where the solid-fraction profile,
        smoothed over one median diameter, is at least half its bulk value (the
        median of the smoothed profile where it exceeds half its maximum).
        ``"surface_median"``: the median over cells of
        :func:`surface_height_map` (tops of the highest grains; biased upward by
        up to a radius, sensitive to grains resting on the surface).
    lo_xy, hi_xy : array_like, shape (2,), optional
        Horizontal window (m); grains whose centre is outside are ignored.
        Default: the extent of the grains.
    slab : float, optional
        Slab thickness for the profile (m); default 2/9 of the median radius
        (the smoothing window, one diameter, is then 9 slabs, centred).
    cell_size : float, optional
        Grid cell for ``"surface_median"`` (m); default two median diameters.

    Returns
    -------
    float
        Height (m); NaN for no grains.
    """
    p = as_positions(positions)
    r = as_radii(radii, len(p))
    if lo_xy is None:
        lo_xy = (p[:, :2] - r[:, None]).min(axis=0) if len(p) else np.zeros(2)
    if hi_xy is None:
        hi_xy = (p[:, :2] + r[:, None]).max(axis=0) if len(p) else np.ones(2)
    lo_xy = np.asarray(lo_xy, dtype=np.float64).reshape(2)
    hi_xy = np.asarray(hi_xy, dtype=np.float64).reshape(2)
    inside = np.all((p[:, :2] >= lo_xy) & (p[:, :2] <= hi_xy), axis=1)
    p, r = p[inside], r[inside]
    if len(p) == 0:
        return float("nan")
    rmed = float(np.median(r))
    if method == "surface_median":
        h, _, _ = surface_height_map(p, r, lo_xy, hi_xy, cell_size or 4.0 * rmed)
        return float(np.nanmedian(h))
    if method != "solid_fraction":
        raise ValueError(f"unknown method {method!r}: use 'solid_fraction' or 'surface_median'")
    dz = slab or 2.0 * rmed / 9.0  # one diameter = 9 slabs (an odd, centred window)
    z0 = float((p[:, 2] - r).min()) - dz
    z1 = float((p[:, 2] + r).max()) + 2 * dz
    k = int(np.ceil((z1 - z0) / dz))
    edges = z0 + dz * np.arange(k + 1)
    area = float(np.prod(hi_xy - lo_xy))
    phi = solid_fraction_profile(p, r, edges, area)
    width = max(1, int(round(2.0 * rmed / dz)))
    smooth = _running_mean(phi, width if width % 2 else width + 1)
    dense = smooth >= 0.5 * smooth.max()
    bulk = float(np.median(smooth[dense]))
    level = 0.5 * bulk
    above = np.flatnonzero(smooth >= level)
    j = int(above[-1])
    centres = 0.5 * (edges[:-1] + edges[1:])
    if j + 1 >= smooth.size:
        return float(centres[j])
    s0, s1 = smooth[j], smooth[j + 1]  # s0 >= level > s1
    return float(centres[j] + (s0 - level) / (s0 - s1) * dz)


# ----------------------------------------------------------------------------- energy


def masses_from_radii(radii, density: float) -> np.ndarray:
    """Sphere masses (kg) from radii (m) and material density (kg/m**3)."""
    r = np.asarray(radii, dtype=np.float64)
    return 4.0 / 3.0 * np.pi * r**3 * float(density)


def sphere_inertias(masses, radii) -> np.ndarray:
    """Moments of inertia of solid spheres, 2/5 m r**2 (kg m**2)."""
    return 0.4 * np.asarray(masses, dtype=np.float64) * np.asarray(radii, dtype=np.float64) ** 2


def kinetic_energy(velocities, masses, omegas=None, inertias=None) -> dict[str, float]:
    """Translational and rotational kinetic energy.

    Parameters
    ----------
    velocities : array_like, shape (N, 3)
        m/s.
    masses : array_like, shape (N,)
        kg (see :func:`masses_from_radii`).
    omegas : array_like, shape (N, 3), optional
        Angular velocities (rad/s).
    inertias : array_like, shape (N,), optional
        Moments of inertia (kg m**2), required with ``omegas``
        (see :func:`sphere_inertias`).

    Returns
    -------
    dict
        ``translational`` = sum 1/2 m |v|**2, ``rotational`` = sum 1/2 I |w|**2
        (0 without omegas) and ``total``, all in J.
    """
    v = as_positions(velocities)
    m = np.asarray(masses, dtype=np.float64)
    if m.ndim == 0:
        m = np.full(len(v), float(m))
    if m.shape != (len(v),):
        raise ValueError(f"masses must have shape ({len(v)},), got {m.shape}")
    trans = 0.5 * float(np.sum(m * np.einsum("ij,ij->i", v, v)))
    rot = 0.0
    if omegas is not None:
        if inertias is None:
            raise ValueError("rotational energy needs inertias (e.g. sphere_inertias(masses, radii))")
        w = as_positions(omegas)
        inertia = np.asarray(inertias, dtype=np.float64)
        rot = 0.5 * float(np.sum(inertia * np.einsum("ij,ij->i", w, w)))
    return {"translational": trans, "rotational": rot, "total": trans + rot}


# ----------------------------------------------------------------------------- tracking


def track_ids(frames: Iterable, ids, columns: Sequence[str] | None = None):
    """Follow chosen particles through frames.

    Parameters
    ----------
    frames : iterable of Frame
        E.g. a :class:`~orchestrator.post.dump_text.DumpReader` (streamed).
    ids : array_like of int
        Particle ids to follow.
    columns : sequence of str, optional
        Columns to report (default: all columns of the first frame with
        particles, except ``id``).  A column a frame lacks is NaN there.

    Returns
    -------
    pandas.DataFrame
        One row per (frame, id present in it), columns ``timestep``, ``id``
        and the chosen ones, ordered by timestep then id.  Ids absent from a
        frame (not yet inserted, or lost) have no row for it.
    """
    import pandas as pd

    wanted = np.unique(np.asarray(ids, dtype=np.int64))
    parts = []
    names = list(columns) if columns is not None else None
    for frame in frames:
        if "id" not in frame.columns:
            raise KeyError(f"frame at timestep {frame.timestep} has no 'id' column")
        sel = np.flatnonzero(np.isin(frame["id"], wanted))
        if names is None and frame.n_atoms:
            names = [n for n in frame.names if n != "id"]
        if sel.size == 0:
            continue
        data = {"timestep": np.full(sel.size, frame.timestep, dtype=np.int64), "id": frame["id"][sel]}
        for n in names or []:
            data[n] = frame.columns[n][sel] if n in frame.columns else np.full(sel.size, np.nan)
        parts.append(pd.DataFrame(data))
    if not parts:
        return pd.DataFrame({"timestep": np.empty(0, np.int64), "id": np.empty(0, np.int64),
                             **{n: np.empty(0) for n in names or []}})
    out = pd.concat(parts, ignore_index=True)
    return out.sort_values(["timestep", "id"], kind="stable").reset_index(drop=True)
