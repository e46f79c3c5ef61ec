"""Setting up a projectile into a settled bed (impact, penetration): the bed as a LAMMPS data
file plus the projectile, and the facts of the set-up the decks and analyses need.

The bed is read from the bed case's full-precision ``final.dump`` (restart files keep neither
materials nor fixes, and cannot grow the number of atom types for the projectile).  Contact
history is not carried over; the bed is at rest, so the first steps only re-mobilise friction.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...errors import OrchestratorError, SceneError
from ...physics.contact_time import sphere_mass
from ...physics.stiffness_switch import describe_switch, stored_elastic_energy, switch_energy_bound
from ...post.dump_text import DumpReader
from ...post.metrics import bed_height
from ...scene.model import BedScene
from .datafile import data_file_text
from .deck import FINAL_FILE

if TYPE_CHECKING:
    from ...plan import Plan

DATA_FILE = "bed.data"
TRACK_FILE = "projectile.txt"
EJECTA_FILE = "ejecta.dump"
#: Largest elastic energy a bed-to-impact stiffness switch may inject, as a fraction of the
#: projectile's kinetic energy: the crater and drag metrics are energy-driven, so 1 % of spurious
#: energy is below the seed-to-seed spread of every impact observable (orchestrator/accuracy).
SWITCH_ENERGY_FRACTION = 0.01
EJECTA_COLUMNS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"]


def impact_point(bed: BedScene, aim: tuple[float, float] | list[float] = (0.0, 0.0)
                 ) -> tuple[float, float]:
    """Where the projectile hits: the centre of the bed's floor plus the ``aim`` offset, m."""
    c = bed.container
    return (0.5 * (c.lo[0] + c.hi[0]) + aim[0], 0.5 * (c.lo[1] + c.hi[1]) + aim[1])


def projectile_start(positions: np.ndarray, radii: np.ndarray, centre: tuple[float, float],
                     radius: float, angle_deg: float, gap: float) -> tuple[np.ndarray, np.ndarray]:
    """Start position (m) and unit direction of a projectile aimed at ``centre`` on the surface.

    The contact point is the top of the highest grain under the projectile's footprint; the
    projectile starts ``gap`` radii back along its path from touching there.
    """
    th = math.radians(angle_deg)
    direction = np.array([math.cos(th), 0.0, -math.sin(th)])
    d_xy = np.hypot(positions[:, 0] - centre[0], positions[:, 1] - centre[1])
    under = d_xy < radius + radii
    z_top = float((positions[under, 2] + radii[under]).max()) if under.any() \
        else float((positions[:, 2] + radii).max())
    touch = np.array([centre[0], centre[1], z_top + radius])
    return touch - direction * (gap * radius), direction


def _check_stiffness_switch(plan: Plan, bed: BedScene, x: np.ndarray, r: np.ndarray,
                            impact_energy: float) -> str:
    """Refuse a bed-to-impact stiffness switch that can inject more than
    ``SWITCH_ENERGY_FRACTION`` of the impact energy; else the note describing it."""
    s_old, s_new = bed.contact.softening, plan.scene.contact.softening
    c = bed.container
    grain = plan.type_of(bed.grains.material).material
    wall = plan.type_of(c.wall_material or bed.grains.material).material
    stored = stored_elastic_energy(
        x, r, grain.youngs_modulus * s_old, grain.poisson_ratio, c.lo, c.hi, c.periodic, c.walls,
        wall.youngs_modulus * s_old, wall.poisson_ratio)
    bound = switch_energy_bound(stored, s_old, s_new)
    if bound > SWITCH_ENERGY_FRACTION * impact_energy:
        raise SceneError([("contact.softening", s_new,
                           f"switching the bed's softening {s_old:g} -> {s_new:g} can inject "
                           f"{bound:.3g} J of elastic energy (stored in the settled bed: "
                           f"{stored:.3g} J), {bound / impact_energy:.3g} of the impact energy "
                           f"{impact_energy:.3g} J (limit {SWITCH_ENERGY_FRACTION:g}); prepare "
                           "the bed at a softening closer to the impact's")])
    return describe_switch(s_old, s_new, bound, impact_energy)


@dataclass(frozen=True)
class ProjectileRow:
    """The projectile as set up: atom id, material, radius (m), speed (m/s), angle (degrees
    above the horizontal), mass (kg) and start position (m)."""

    id: int
    material: str
    radius: float
    speed: float
    angle: float
    mass: float
    start: list[float]


@dataclass(frozen=True)
class BedSetup:
    """A projectile placed above a settled bed.

    Attributes
    ----------
    data : str
        The LAMMPS data file: the bed's grains and the projectile.
    projectile : ProjectileRow
        The projectile.
    bed_grains : int
        Grains of the bed.
    surface_z : float
        Height of the bed's surface, m.
    impact_energy : float
        Kinetic energy of the projectile, J.
    impact_centre : list of float
        The aim point on the bed's floor (x, y), m.
    """

    data: str
    projectile: ProjectileRow
    bed_grains: int
    surface_z: float
    impact_energy: float
    impact_centre: list[float]


def bed_setup(plan: "Plan") -> BedSetup:
    """The bed of a projectile plan (its bed must have finished) with the projectile added;
    a stiffness switch between bed and projectile scene is checked and noted in the plan."""
    s = plan.scene
    bed: BedScene = plan.dependencies["bed"]  # type: ignore[assignment]
    if "bed" not in plan.inputs:
        raise OrchestratorError("the impact's bed has not been run yet (plan.inputs['bed'] unset)")
    final = Path(plan.inputs["bed"]) / FINAL_FILE
    with DumpReader(final, sort_by_id=True) as reader:
        fr = reader[-1]
    x, r = fr.positions, fr["radius"]
    v = np.column_stack([fr["vx"], fr["vy"], fr["vz"]])
    w = np.column_stack([fr["omegax"], fr["omegay"], fr["omegaz"]])
    p = s.projectile
    centre = impact_point(bed, p.aim)
    start, direction = projectile_start(x, r, centre, p.radius, p.angle, p.gap)
    ptype = plan.type_of(p.material)
    pdensity = ptype.material.density
    pid = int(fr["id"].max()) + 1
    c = bed.container
    hi = list(c.hi)
    hi[2] = max(hi[2], float(start[2]) + 4.0 * p.radius)
    grain = plan.type_of(bed.grains.material)
    data = data_file_text(np.append(fr["id"], pid), np.append(fr["type"], ptype.index),
                          np.append(r, p.radius),
                          np.append(np.full(len(r), grain.material.density), pdensity),
                          np.vstack([x, start]), np.vstack([v, p.speed * direction]),
                          np.vstack([w, np.zeros(3)]), len(plan.types), list(c.lo), hi)
    surface = float(bed_height(x, r, lo_xy=c.lo[:2], hi_xy=c.hi[:2]))
    m_p = sphere_mass(p.radius, pdensity)
    e_imp = 0.5 * m_p * p.speed**2
    if s.contact.softening != bed.contact.softening:
        plan.notes.append(_check_stiffness_switch(plan, bed, x, r, e_imp))
    return BedSetup(data=data,
                    projectile=ProjectileRow(pid, p.material, p.radius, p.speed, p.angle, m_p,
                                             start.tolist()),
                    bed_grains=len(r), surface_z=surface, impact_energy=e_imp,
                    impact_centre=list(centre))
