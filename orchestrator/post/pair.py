"""Analysis of a two-grain collision: restitution, contact time, spin.

Reads a trajectory with ``id x y z vx vy vz radius`` (and ``omegax..z`` when present) for the
two grains, finds the frames in contact (centre distance < r1 + r2) and compares the relative
velocity before and after.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def collision_metrics(timesteps: np.ndarray, pos: np.ndarray, vel: np.ndarray, radii: np.ndarray,
                      dt: float, tau_hertz: float, omega: np.ndarray | None = None) -> dict[str, Any]:
    """Metrics of one collision.

    Parameters
    ----------
    timesteps : (F,) int
    pos, vel : (F, 2, 3) arrays of the two grains, m and m/s (sorted by id)
    radii : (2,) m
    dt : time step, s
    tau_hertz : Hertz contact time of docs/physics.md eq. 1, s
    omega : (F, 2, 3) angular velocities, rad/s, or None

    Returns
    -------
    dict
        ``restitution_normal``, ``restitution_tangential`` (ratio of tangential relative
        surface speeds after/before, NaN for head-on), ``contact_time_s``,
        ``contact_time_over_tau``, ``max_overlap_m``, ``spin_after_rad_s``.
    """
    sep = pos[:, 1] - pos[:, 0]
    dist = np.linalg.norm(sep, axis=1)
    overlap = radii.sum() - dist
    touching = np.flatnonzero(overlap > 0)
    if touching.size == 0:
        return {"collided": False}
    first, last = int(touching[0]), int(touching[-1])
    if first == 0 or last == len(timesteps) - 1:
        return {"collided": True, "complete": False}
    before, after = first - 1, last + 1
    n_before = sep[before] / dist[before]
    n_after = sep[after] / dist[after]
    vrel_b = vel[before, 1] - vel[before, 0]
    vrel_a = vel[after, 1] - vel[after, 0]
    vn_b, vn_a = float(vrel_b @ n_before), float(vrel_a @ n_after)
    vt_b = vrel_b - vn_b * n_before
    vt_a = vrel_a - vn_a * n_after
    # contact time: frames in contact, refined by linear interpolation of the overlap sign change
    t = timesteps * dt

    def crossing(i: int, j: int) -> float:
        return float(t[i] + (t[j] - t[i]) * (0 - overlap[i]) / (overlap[j] - overlap[i]))

    duration = crossing(last, after) - crossing(before, first)
    out: dict[str, Any] = {
        "collided": True, "complete": True,
        "restitution_normal": -vn_a / vn_b if vn_b != 0 else float("nan"),
        "restitution_tangential": float(np.linalg.norm(vt_a) / np.linalg.norm(vt_b))
        if np.linalg.norm(vt_b) > 1e-12 * abs(vn_b) else float("nan"),
        "contact_time_s": duration,
        "contact_time_over_tau": duration / tau_hertz,
        "tau_hertz_s": tau_hertz,
        "max_overlap_m": float(overlap.max()),
        "frames_in_contact": int(last - first + 1),
        "support": {"contact_time_s": {"frames_in_contact": int(last - first + 1)}},
    }
    if out["restitution_normal"] > 1.0 + 1e-3:
        out["energy_created"] = True
    if omega is not None:
        out["spin_after_rad_s"] = [float(np.linalg.norm(omega[after, 0])),
                                   float(np.linalg.norm(omega[after, 1]))]
    return out


def analyse_trajectory(path: Path, dt: float, tau_hertz: float, scene: Any) -> dict[str, Any]:
    """Collision metrics from a pair scene's trajectory dump."""
    from .dump_text import iter_dump

    frames = [f for f in iter_dump(path, sort_by_id=True) if len(f) == 2]
    if not frames:  # zero-atom (or one-grain) frames only: nothing to measure
        return {"collided": None, "missing": {"restitution_normal": "no trajectory frame holds "
                                              "both grains", "contact_time_s": "no trajectory "
                                              "frame holds both grains"}}
    ts = np.array([f.timestep for f in frames])
    pos = np.stack([f.positions for f in frames])
    vel = np.stack([np.column_stack([f["vx"], f["vy"], f["vz"]]) for f in frames])
    omega = None
    if all(c in frames[0].columns for c in ("omegax", "omegay", "omegaz")):
        omega = np.stack([np.column_stack([f["omegax"], f["omegay"], f["omegaz"]]) for f in frames])
    return collision_metrics(ts, pos, vel, frames[0]["radius"], dt, tau_hertz, omega)


def collision_warnings(metrics: dict[str, Any]) -> list[str]:
    """What a user must hear about a collision's numbers: energy created, no collision."""
    out = []
    if metrics.get("collided") is None:  # nothing was measured; the reason is in "missing"
        return out
    if not metrics.get("collided"):
        out.append("the grains never touched (passed through each other within one step, or "
                   "missed): the time step is far too large for this speed")
    elif not metrics.get("complete"):
        out.append("the collision did not end within the run: raise pair.duration_contact_times")
    elif metrics.get("energy_created"):
        out.append(f"restitution {metrics['restitution_normal']:.4g} > 1: the integration created "
                   "energy (dt too large)")
    return out


def wall_bounce_metrics(timesteps: np.ndarray, z: np.ndarray, vz: np.ndarray, radius: float,
                        dt: float, tau_wall: float, wall_z: float = 0.0) -> dict[str, Any]:
    """Restitution and contact time of a grain bouncing on the plane z = wall_z.

    Parameters: timesteps (F,), z and vz (F,) of the grain's centre (m, m/s), radius (m),
    dt (s), tau_wall: the Hertz contact time with a flat rigid wall at the impact speed (s).
    """
    overlap = wall_z + radius - z
    touching = np.flatnonzero(overlap > 0)
    if touching.size == 0:
        return {"collided": False}
    first, last = int(touching[0]), int(touching[-1])
    if first == 0 or last == len(z) - 1:
        return {"collided": True, "complete": False}
    t = timesteps * dt

    def crossing(i: int, j: int) -> float:
        return float(t[i] + (t[j] - t[i]) * (0 - overlap[i]) / (overlap[j] - overlap[i]))

    duration = crossing(last, last + 1) - crossing(first - 1, first)
    e = -float(vz[last + 1]) / float(vz[first - 1])
    out = {"collided": True, "complete": True, "restitution_normal": e,
           "contact_time_s": duration, "contact_time_over_tau": duration / tau_wall,
           "tau_wall_s": tau_wall, "max_overlap_m": float(overlap.max())}
    if e > 1.0 + 1e-3:
        out["energy_created"] = True
    return out


def analyse_drop(path: Path, dt: float, tau_wall: float, scene: Any) -> dict[str, Any]:
    """Wall-bounce metrics from a drop scene's trajectory dump."""
    from .dump_text import iter_dump

    frames = [f for f in iter_dump(path) if len(f) == 1]
    ts = np.array([f.timestep for f in frames])
    z = np.array([float(f["z"][0]) for f in frames])
    vz = np.array([float(f["vz"][0]) for f in frames])
    return wall_bounce_metrics(ts, z, vz, scene.drop.radius, dt, tau_wall)
