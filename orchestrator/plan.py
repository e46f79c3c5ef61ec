"""Planning: a validated scene becomes a Plan (materials per atom type, dt chosen, engine routed).

The plan holds everything an engine needs that follows from physics rather than from the
engine: atom types and their (softened) materials, the grain count, the time step and the time
scales behind it, and the expected speed used for them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .physics.timestep import Body, TimeStepChoice, choose_time_step
from .scene.materials import Material
from .scene.model import BedScene, PairScene, SceneModel
from .scene.validate import resolve_material

#: LIGGGHTS refuses Young's moduli above this in SI units without ``hard_particles yes``.
HARD_PARTICLE_LIMIT = 1.0e9


@dataclass(frozen=True)
class AtomType:
    """One atom type: a material name, the material, and the Young's modulus used (softened), Pa."""

    index: int
    name: str
    material: Material
    youngs_modulus: float


@dataclass
class Plan:
    """What an engine runs: the scene plus everything derived from its physics."""

    scene: SceneModel
    engine: str
    types: list[AtomType]
    timestep: TimeStepChoice
    grain_count: int
    notes: list[str] = field(default_factory=list)

    def type_of(self, material_name: str) -> AtomType:
        """The atom type of a material."""
        for t in self.types:
            if t.name == material_name:
                return t
        raise KeyError(material_name)

    @property
    def hard_particles(self) -> bool:
        """True when some modulus exceeds LIGGGHTS' soft limit (1e9 Pa)."""
        return any(t.youngs_modulus > HARD_PARTICLE_LIMIT for t in self.types)

    @property
    def max_radius(self) -> float:
        """Largest grain radius, m."""
        s = self.scene
        if isinstance(s, BedScene):
            return max(s.grains.radii)
        return max(s.pair.radius, s.pair.radius2)


def _material_names(scene: SceneModel) -> list[str]:
    if isinstance(scene, BedScene):
        names = [scene.grains.material]
        if scene.container.wall_material and scene.container.wall_material not in names:
            names.append(scene.container.wall_material)
        return names
    names = [scene.pair.material]
    if scene.pair.material2 not in names:
        names.append(scene.pair.material2)
    return names


def atom_types(scene: SceneModel) -> list[AtomType]:
    """Atom types in render order (1-based), moduli multiplied by ``contact.softening``."""
    out = []
    for i, name in enumerate(_material_names(scene), start=1):
        mat = resolve_material(scene, name)
        out.append(AtomType(i, name, mat, mat.youngs_modulus * scene.contact.softening))
    return out


def bed_grain_count(scene: BedScene) -> int:
    """Grains to pour: ``grains.count``, or enough to fill ``grains.fill_height`` at the guessed
    packing fraction."""
    g = scene.grains
    if g.count is not None:
        return g.count
    lx, ly, _ = scene.container.size
    return max(1, round(g.fill_height * lx * ly * g.packing_guess / g.mean_volume))


def expected_speed(scene: SceneModel) -> float:
    """Largest expected relative speed, m/s: the user's value, else an estimate.

    Bed: the insertion speed plus free fall over the container height, sqrt(v0^2 + 2 g H).
    Pair: the approach speed.
    """
    if scene.time.max_relative_speed is not None:
        return scene.time.max_relative_speed
    if isinstance(scene, BedScene):
        g = scene.gravity.magnitude if scene.has("gravity") else 0.0
        return math.sqrt(scene.grains.insertion_speed**2 + 2.0 * g * scene.container.size[2])
    return scene.pair.speed


def _bodies(scene: SceneModel, types: list[AtomType]) -> list[Body]:
    if isinstance(scene, BedScene):
        grain = types[0]
        bodies = [Body(r, grain.material.density, grain.youngs_modulus, grain.material.poisson_ratio)
                  for r in scene.grains.radii]
        wall_name = scene.container.wall_material or scene.grains.material
        w = next(t for t in types if t.name == wall_name)
        bodies.append(Body(math.inf, w.material.density, w.youngs_modulus, w.material.poisson_ratio))
        return bodies
    p = scene.pair
    t1 = next(t for t in types if t.name == p.material)
    t2 = next(t for t in types if t.name == p.material2)
    return [Body(p.radius, t1.material.density, t1.youngs_modulus, t1.material.poisson_ratio),
            Body(p.radius2, t2.material.density, t2.youngs_modulus, t2.material.poisson_ratio)]


def route_engine(scene: SceneModel, forced: str | None = None) -> str:
    """The engine for a scene: forced, else the scene's, else chosen from its physics
    (everything the LIGGGHTS scenes call for runs on LIGGGHTS)."""
    return forced or scene.engine or "liggghts"


def make_plan(scene: SceneModel, engine: str | None = None) -> Plan:
    """Derive the plan of a validated scene (raises :class:`TimeStepError` for a bad dt)."""
    types = atom_types(scene)
    t = scene.time
    choice = choose_time_step(_bodies(scene, types), expected_speed(scene), dt=t.dt,
                              hertz_fraction=t.hertz_fraction, rayleigh_fraction=t.rayleigh_fraction,
                              allow_large_dt=t.allow_large_dt)
    count = bed_grain_count(scene) if isinstance(scene, BedScene) else 2
    notes = []
    if scene.contact.softening < 1.0:
        notes.append(f"softened grains: E_sim = {scene.contact.softening:g} x E_real")
    return Plan(scene=scene, engine=route_engine(scene, engine), types=types, timestep=choice,
                grain_count=count, notes=notes)
