"""What the ``impact`` and ``penetration`` kinds share: a projectile fired into a bed settled
by a ``bed`` scene (run first, or reused)."""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from ..engines.liggghts.deck import DeckContext, container_walls, run_schedule
from ..engines.liggghts.impact_setup import DATA_FILE, TRACK_FILE, ProjectileRow, bed_setup
from ..scene.kind import Problem, SceneKind, body, fill_count
from .bed import bed_bodies, bed_materials

_STOPPED = re.compile(r"ORCHESTRATOR_STOPPED stopped=(\w+) step=(\d+)")


def stopped_by_criterion(screen: str) -> bool:
    """Whether the deck's stop criterion ended the run (not its time limit)."""
    m = _STOPPED.search(screen)
    return bool(m and m.group(1) == "yes")


@dataclass(frozen=True, kw_only=True)
class ProjectileDeck(DeckContext):
    """``impact.deck.j2`` / ``penetration.deck.j2``: the bed read from its data file, the
    projectile and the stop loop."""

    data_file: str
    bed_name: str
    bed_grains: int
    projectile: ProjectileRow
    track_file: str
    track_every: int
    #: Height of the bed's surface, m.
    surface_z: float
    #: Kinetic energy of the projectile, J.
    impact_energy: float
    min_steps: int
    check_every_steps: int
    max_checks: int
    #: The aim point on the bed's floor (x, y), m.
    impact_centre: list[float]


class ProjectileKind(SceneKind):
    """Base of the kinds that fire a projectile into a settled bed."""

    splits_xy = True

    def material_refs(self, scene: Any) -> list[tuple[str, str]]:
        return [("projectile.material", scene.projectile.material)]

    def dependency_sources(self, scene: Any) -> dict[str, tuple[str, list[str]]]:
        return {"bed": (scene.bed.scene, list(scene.bed.set))}

    def checks(self, scene: Any, deps: dict[str, Any]) -> list[Problem]:
        bed = deps["bed"]
        probs: list[Problem] = []
        for effect in ("gravity", "walls"):
            if not scene.has(effect):
                probs.append(("effects", scene.effects, f"an impact into a settled bed needs '{effect}'"))
        if scene.contact.softening != bed.contact.softening and not scene.bed.allow_stiffness_switch:
            probs.append(("contact.softening", scene.contact.softening,
                          f"differs from the bed's ({bed.contact.softening!r}); use the same "
                          "softening, or set bed.allow_stiffness_switch = true (the elastic energy "
                          "the switch injects is then bounded at set-up)"))
        p = scene.projectile
        bed_materials_ = {bed.grains.material, bed.container.wall_material or bed.grains.material}
        if p.softening is not None and p.softening != scene.contact.softening \
                and p.material in bed_materials_:
            probs.append(("projectile.softening", p.softening,
                          f"the projectile is made of the bed's '{p.material}' (one atom type): it "
                          "cannot be softened differently from contact.softening "
                          f"({scene.contact.softening!r})"))
        return probs + _aim_problems(scene, bed)

    def materials(self, scene: Any, deps: dict[str, Any]) -> list[tuple[Any, str]]:
        return bed_materials(deps["bed"]) + [(scene, scene.projectile.material)]

    def softening_of(self, scene: Any, material: str) -> float:
        p = scene.projectile
        if p.softening is not None and material == p.material:
            return p.softening
        return scene.contact.softening

    def max_radius(self, scene: Any, deps: dict[str, Any]) -> float:
        return max(max(deps["bed"].grains.radii), scene.projectile.radius)

    def expected_speed(self, scene: Any) -> float:
        """The projectile's speed."""
        return scene.projectile.speed

    def bodies(self, scene: Any, types: list[Any], deps: dict[str, Any]) -> list[Any]:
        by_name = {t.name: t for t in types}
        return bed_bodies(deps["bed"], types) + [body(by_name[scene.projectile.material],
                                                      scene.projectile.radius)]

    def grain_count(self, scene: Any, deps: dict[str, Any]) -> int:
        """The bed's grains and the projectile."""
        bed = deps["bed"]
        return fill_count(bed.grains, bed.container) + 1

    def notes(self, scene: Any) -> list[str]:
        p = scene.projectile
        if p.softening is None:
            return []
        return [f"projectile ({p.material}): E_sim = {p.softening:g} x E_real"]

    def seed_scene(self, scene: Any, deps: dict[str, Any]) -> Any:
        """The bed's: the projectile's path is deterministic."""
        return deps["bed"]

    def projectile_fields(self, plan: Any, common: dict[str, Any], control: Any
                          ) -> tuple[dict[str, Any], str]:
        """The shared :class:`ProjectileDeck` fields and the data file text."""
        bed = plan.dependencies["bed"]
        setup = bed_setup(plan)
        c = bed.container
        sched = run_schedule(control.min_time, control.max_time, control.check_every,
                             plan.timestep.dt)
        common.update(boundary=c.boundary, max_steps=sched.pop("max_steps"),
                      walls=container_walls(c.lo, c.hi, c.walls,
                                            plan.type_of(c.wall_material or bed.grains.material).index))
        fields_ = dict(common, data_file=DATA_FILE, bed_name=bed.name, bed_grains=setup.bed_grains,
                       projectile=setup.projectile, track_file=TRACK_FILE,
                       surface_z=setup.surface_z, impact_energy=setup.impact_energy,
                       impact_centre=setup.impact_centre, **sched)
        return fields_, setup.data


def _aim_problems(scene: Any, bed: Any) -> list[Problem]:
    """The projectile must fit the bed's box and its aim stay inside it."""
    probs: list[Problem] = []
    p = scene.projectile
    lx, ly, _ = bed.container.size
    if 2.0 * p.radius >= 0.5 * min(lx, ly):
        probs.append(("projectile.radius", p.radius,
                      f"too large for the bed's box ({lx:.4g} m x {ly:.4g} m)"))
    for axis, (name, length) in enumerate((("x", lx), ("y", ly))):
        off = abs(p.aim[axis])
        walled = name in bed.container.walls
        limit = 0.5 * length - (2.0 * p.radius if walled else 0.0)
        if off > limit:
            probs.append((f"projectile.aim[{axis}]", p.aim[axis],
                          f"the aim must stay within {limit:.4g} m of the bed's centre along {name} "
                          + ("(its footprint clear of the side wall by a radius)" if walled
                             else "(half the periodic box)")))
    return probs
