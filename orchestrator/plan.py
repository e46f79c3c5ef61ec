"""Planning: a validated scene becomes a Plan (materials per atom type, dt chosen, engine routed).

The plan holds everything an engine needs that follows from physics rather than from the
engine: atom types and their (softened) materials, the grain count, the time step and the time
scales behind it, and the expected speed used for them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .physics.timestep import TimeStepChoice, choose_time_step
from .scene.kind import kind_of
from .scene.materials import Material, resolve_material
from .scene.model import SceneModel
from .scene.validate import load_dependencies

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
    #: The run root, filled in by the API: engines keep reusable inputs under it (generated
    #: dust aggregates under ``<root>/cache/``); None: nothing is cached.
    cache_root: str | None = None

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
        """Largest grain (or projectile) radius, m."""
        return kind_of(self.scene).max_radius(self.scene, self.dependencies)


def _typed_materials(scene: SceneModel, deps: dict[str, SceneModel]) -> list[tuple[str, Material]]:
    """(name, material) per atom type, in type order (the kind's: grains, walls, then the
    other body); a material named twice is one type."""
    out: list[tuple[str, Material]] = []
    for owner, name in kind_of(scene).materials(scene, deps):
        if name not in [n for n, _ in out]:
            out.append((name, resolve_material(owner, name)))
    return out


def _atom_types(scene: SceneModel, deps: dict[str, SceneModel]) -> list[AtomType]:
    """Atom types in render order (1-based), moduli multiplied by ``contact.softening``
    (a projectile's own material by ``projectile.softening`` where set)."""
    kind = kind_of(scene)
    return [AtomType(i, name, mat, mat.youngs_modulus * kind.softening_of(scene, name))
            for i, (name, mat) in enumerate(_typed_materials(scene, deps), start=1)]


def expected_speed(scene: SceneModel) -> float:
    """Largest expected relative speed, m/s: the user's value, else the kind's estimate
    (bed: insertion plus free fall; pair, drop, aggregate: the approach speed; impact and
    penetration: the projectile speed; horn: twice the fastest launch speed)."""
    if scene.time.max_relative_speed is not None:
        return scene.time.max_relative_speed
    return kind_of(scene).expected_speed(scene)


def route_engine(scene: SceneModel, forced: str | None = None) -> str:
    """The engine for a scene: forced, else the scene's, else chosen from its physics: JKR
    adhesion (and the kernel-only kinds, dust aggregates) -> the JKR kernel, everything
    else -> LIGGGHTS."""
    if forced or scene.engine:
        return forced or scene.engine  # type: ignore[return-value]
    if scene.has("adhesion") or kind_of(scene).kernel_only:
        return "jkr"
    return "liggghts"


def make_plan(scene: SceneModel, engine: str | None = None) -> Plan:
    """Derive the plan of a validated scene (raises :class:`TimeStepError` for a bad dt)."""
    kind = kind_of(scene)
    deps = load_dependencies(scene)  # loaded once
    types = _atom_types(scene, deps)
    t = scene.time
    chosen_engine = route_engine(scene, engine)
    if scene.has("adhesion"):
        from .physics.jkr import jkr_time_step
        choice = jkr_time_step(scene, types[0], expected_speed(scene), kind.kernel_radius(scene))
    else:
        choice = choose_time_step(kind.bodies(scene, types, deps), expected_speed(scene), dt=t.dt,
                                  hertz_fraction=t.hertz_fraction,
                                  rayleigh_fraction=t.rayleigh_fraction,
                                  allow_large_dt=t.allow_large_dt)
    notes = []
    if scene.contact.softening < 1.0:
        notes.append(f"softened grains: E_sim = {scene.contact.softening:g} x E_real")
    notes += kind.notes(scene)
    if choice.user_dt and choice.tau_kind == "hertz" and choice.dt > t.hertz_fraction * choice.tau_hertz:
        notes.append(f"dt = {choice.dt_over_tau:.3g} tau_Hertz is above the bound "
                     f"{t.hertz_fraction:g} tau_Hertz (allowed by time.allow_large_dt): expect "
                     "energy errors")
    return Plan(scene=scene, engine=chosen_engine, types=types, timestep=choice,
                grain_count=kind.grain_count(scene, deps), notes=notes, dependencies=deps)
