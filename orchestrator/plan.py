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
from .scene.model import (AggregateScene, BedScene, DropScene, HornScene, ImpactScene, PairScene, PenetrationScene,
                          ProjectileScene, SceneModel)
from .scene.validate import load_bed_of, resolve_material

#: LIGGGHTS refuses Young's moduli above this in SI units without ``hard_particles yes``.
HARD_PARTICLE_LIMIT = 1.0e9
#: ... and below this without ``soft_particles yes``.
SOFT_PARTICLE_LIMIT = 5.0e6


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
    #: Scenes this one starts from (``{"bed": BedScene}`` for an impact).
    dependencies: dict[str, SceneModel] = field(default_factory=dict)
    #: Run directories of the finished dependencies, filled in by the API before running.
    inputs: dict[str, str] = field(default_factory=dict)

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
    def soft_particles(self) -> bool:
        """True when some modulus is below LIGGGHTS' lower limit (5e6 Pa)."""
        return any(t.youngs_modulus < SOFT_PARTICLE_LIMIT for t in self.types)

    @property
    def max_radius(self) -> float:
        """Largest grain radius, m."""
        s = self.scene
        if isinstance(s, BedScene):
            return max(s.grains.radii)
        if isinstance(s, ProjectileScene):
            return max(max(self.dependencies["bed"].grains.radii), s.projectile.radius)
        if isinstance(s, HornScene):
            return s.grains.radius
        if isinstance(s, AggregateScene):
            return s.aggregates.radius
        if isinstance(s, DropScene):
            return s.drop.radius
        return max(s.pair.radius, s.pair.radius2)


def _typed_materials(scene: SceneModel, bed: BedScene | None = None) -> list[tuple[str, Material]]:
    """(name, material) per atom type, in type order: grains, walls, then the other body.
    ``bed``: the bed an impact/penetration scene starts from (loaded here if not given)."""
    out: list[tuple[str, Material]] = []

    def add(owner: SceneModel, name: str) -> None:
        if name not in [n for n, _ in out]:
            out.append((name, resolve_material(owner, name)))

    if isinstance(scene, BedScene):
        add(scene, scene.grains.material)
        add(scene, scene.container.wall_material or scene.grains.material)
    elif isinstance(scene, ProjectileScene):
        bed = bed or load_bed_of(scene)
        add(bed, bed.grains.material)
        add(bed, bed.container.wall_material or bed.grains.material)
        add(scene, scene.projectile.material)
    elif isinstance(scene, HornScene):
        add(scene, scene.grains.material)
        add(scene, scene.horn.wall_material)
    elif isinstance(scene, AggregateScene):
        add(scene, scene.aggregates.material)
    elif isinstance(scene, DropScene):
        add(scene, scene.drop.material)
        add(scene, scene.drop.wall)
    else:
        add(scene, scene.pair.material)
        add(scene, scene.pair.material2)
    return out


def atom_types(scene: SceneModel, bed: BedScene | None = None) -> list[AtomType]:
    """Atom types in render order (1-based), moduli multiplied by ``contact.softening``
    (a projectile's own material by ``projectile.softening`` where set)."""
    return [AtomType(i, name, mat, mat.youngs_modulus * _softening_of(scene, name))
            for i, (name, mat) in enumerate(_typed_materials(scene, bed), start=1)]


def _softening_of(scene: SceneModel, material: str) -> float:
    """E_sim / E_real of the atom type made of ``material``."""
    if isinstance(scene, ProjectileScene) and scene.projectile.softening is not None \
            and material == scene.projectile.material:
        return scene.projectile.softening
    return scene.contact.softening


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
    Pair: the approach speed.  Impact/penetration: the projectile speed.  Horn: twice the
    fastest launch speed (a grain rebounding from the wall meets an outgoing one).
    """
    if scene.time.max_relative_speed is not None:
        return scene.time.max_relative_speed
    if isinstance(scene, BedScene):
        g = scene.gravity.magnitude if scene.has("gravity") else 0.0
        return math.sqrt(scene.grains.insertion_speed**2 + 2.0 * g * scene.container.size[2])
    if isinstance(scene, ProjectileScene):
        return scene.projectile.speed
    if isinstance(scene, AggregateScene):
        return scene.aggregates.speed
    if isinstance(scene, DropScene):
        return scene.drop.speed
    if isinstance(scene, HornScene):
        from .physics.launch import max_launch_speed
        return 2.0 * max_launch_speed(scene)  # a rebounding grain meets an outgoing one
    return scene.pair.speed


def _body(t: AtomType, radius: float) -> Body:
    return Body(radius, t.material.density, t.youngs_modulus, t.material.poisson_ratio)


def _bodies(scene: SceneModel, types: list[AtomType], bed: BedScene | None = None) -> list[Body]:
    by_name = {t.name: t for t in types}
    if isinstance(scene, (BedScene, *ProjectileScene)):
        bed = scene if isinstance(scene, BedScene) else (bed or load_bed_of(scene))
        bodies = [_body(types[0], r) for r in bed.grains.radii]
        bodies.append(_body(by_name[bed.container.wall_material or bed.grains.material], math.inf))
        if isinstance(scene, ProjectileScene):
            bodies.append(_body(by_name[scene.projectile.material], scene.projectile.radius))
        return bodies
    if isinstance(scene, HornScene):
        return [_body(by_name[scene.grains.material], scene.grains.radius),
                _body(by_name[scene.horn.wall_material], math.inf)]
    if isinstance(scene, AggregateScene):
        return [_body(types[0], scene.aggregates.radius)]
    if isinstance(scene, DropScene):
        return [_body(by_name[scene.drop.material], scene.drop.radius),
                _body(by_name[scene.drop.wall], math.inf)]
    p = scene.pair
    t1 = next(t for t in types if t.name == p.material)
    t2 = next(t for t in types if t.name == p.material2)
    return [Body(p.radius, t1.material.density, t1.youngs_modulus, t1.material.poisson_ratio),
            Body(p.radius2, t2.material.density, t2.youngs_modulus, t2.material.poisson_ratio)]


def route_engine(scene: SceneModel, forced: str | None = None) -> str:
    """The engine for a scene: forced, else the scene's, else chosen from its physics: JKR
    adhesion (and dust aggregates) -> the JKR kernel, everything else -> LIGGGHTS."""
    if forced or scene.engine:
        return forced or scene.engine  # type: ignore[return-value]
    if scene.has("adhesion") or isinstance(scene, AggregateScene):
        return "jkr"
    return "liggghts"


def make_plan(scene: SceneModel, engine: str | None = None) -> Plan:
    """Derive the plan of a validated scene (raises :class:`TimeStepError` for a bad dt)."""
    bed = load_bed_of(scene) if isinstance(scene, ProjectileScene) else None  # loaded once
    types = atom_types(scene, bed)
    t = scene.time
    chosen_engine = route_engine(scene, engine)
    if scene.has("adhesion"):
        from .physics.jkr import jkr_time_step
        choice = jkr_time_step(scene, types[0], expected_speed(scene))
    else:
        choice = choose_time_step(_bodies(scene, types, bed), expected_speed(scene), dt=t.dt,
                                  hertz_fraction=t.hertz_fraction,
                                  rayleigh_fraction=t.rayleigh_fraction,
                                  allow_large_dt=t.allow_large_dt)
    deps: dict[str, SceneModel] = {}
    if isinstance(scene, BedScene):
        count = bed_grain_count(scene)
    elif isinstance(scene, ProjectileScene):
        deps["bed"] = bed
        count = bed_grain_count(bed) + 1
    elif isinstance(scene, HornScene):
        count = scene.grains.count
    elif isinstance(scene, AggregateScene):
        count = sum(scene.aggregates.sizes)
    elif isinstance(scene, DropScene):
        count = 1
    else:
        count = 2
    notes = []
    if scene.contact.softening < 1.0:
        notes.append(f"softened grains: E_sim = {scene.contact.softening:g} x E_real")
    if isinstance(scene, ProjectileScene) and scene.projectile.softening is not None:
        notes.append(f"projectile ({scene.projectile.material}): E_sim = "
                     f"{scene.projectile.softening:g} x E_real")
    if choice.user_dt and choice.tau_kind == "hertz" and choice.dt > t.hertz_fraction * choice.tau_hertz:
        notes.append(f"dt = {choice.dt_over_tau:.3g} tau_Hertz is above the bound "
                     f"{t.hertz_fraction:g} tau_Hertz (allowed by time.allow_large_dt): expect "
                     "energy errors")
    return Plan(scene=scene, engine=chosen_engine, types=types, timestep=choice,
                grain_count=count, notes=notes, dependencies=deps)
