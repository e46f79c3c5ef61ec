"""The ``drop`` kind: one grain bouncing on a plane wall (wall restitution and contact time)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..engines.liggghts.deck import TRAJECTORY_FILE, Box, DeckContext, container_walls
from ..physics.jkr import kernel_material
from ..scene.kind import Problem, SceneKind, body, named_materials, register
from ..scene.model import DropScene


def floor_walls(plan: Any):
    """The drop's floor at z = 0 as :class:`jkr_kernel.Walls`, made of the wall material
    (E softened; Hertz, no adhesion)."""
    import jkr_kernel

    d = plan.scene.drop
    w = plan.type_of(d.wall)
    return jkr_kernel.Walls([jkr_kernel.PlaneWall("z", 0.0, 1)],
                            material=kernel_material(w.material, d.radius, w.youngs_modulus,
                                                     adhesive=False))


def wall_tau(plan: Any) -> float:
    """Hertz contact time of a drop scene's grain on its (flat, rigid) wall at the drop speed,
    s: the kernel's wall contact time (:meth:`jkr_kernel.Walls.contact_time`, docs/physics.md
    eq. 1 with R = r, M = m), the one place it is computed, for both engines."""
    d = plan.scene.drop
    g = plan.type_of(d.material)
    grain = kernel_material(g.material, d.radius, g.youngs_modulus, adhesive=False)
    return floor_walls(plan).contact_time(grain, d.speed)


def run_steps(plan: Any) -> int:
    """Steps of a drop run: the fall across the gap plus ``duration_contact_times`` wall
    contact times."""
    d = plan.scene.drop
    return math.ceil((d.gap * d.radius / d.speed + d.duration_contact_times * wall_tau(plan))
                     / plan.timestep.dt)


@dataclass(frozen=True)
class DropGrain:
    """The dropped grain: atom type, radius (m), density (kg/m^3), position (m), speed (m/s)."""

    type: int
    radius: float
    density: float
    position: list[float]
    speed: float


@dataclass(frozen=True, kw_only=True)
class DropDeck(DeckContext):
    """``drop.deck.j2``: the grain above the floor, the run length and the wall contact time."""

    box: Box
    grain: DropGrain
    steps: int
    #: Hertz contact time on the wall, s (the analysis' time unit).
    tau_wall: float


@register
class DropKind(SceneKind):
    """A grain dropped on the floor."""

    name = "drop"
    model = DropScene
    template = "drop.deck.j2"
    kernel = True
    kernel_samples_trajectory = True

    def material_refs(self, scene: DropScene) -> list[tuple[str, str]]:
        return named_materials(("drop.material", scene.drop.material),
                               ("drop.wall_material", scene.drop.wall_material))

    def checks(self, scene: DropScene, deps: dict[str, Any]) -> list[Problem]:
        if not scene.has("walls"):
            return [("effects", scene.effects, "a grain dropped on the floor needs 'walls'")]
        return []

    def materials(self, scene: DropScene, deps: dict[str, Any]) -> list[tuple[Any, str]]:
        return [(scene, scene.drop.material), (scene, scene.drop.wall)]

    def max_radius(self, scene: DropScene, deps: dict[str, Any]) -> float:
        return scene.drop.radius

    def expected_speed(self, scene: DropScene) -> float:
        """The impact speed."""
        return scene.drop.speed

    def bodies(self, scene: DropScene, types: list[Any], deps: dict[str, Any]) -> list[Any]:
        by_name = {t.name: t for t in types}
        return [body(by_name[scene.drop.material], scene.drop.radius),
                body(by_name[scene.drop.wall], math.inf)]

    def grain_count(self, scene: DropScene, deps: dict[str, Any]) -> int:
        return 1

    def deck(self, plan: Any, case_id: str, common: dict[str, Any]) -> tuple[DropDeck, dict[str, str]]:
        d = plan.scene.drop
        z0 = d.radius * (1.0 + d.gap)
        half = 4.0 * d.radius
        g, w = plan.type_of(d.material), plan.type_of(d.wall)
        lo, hi = [-half, -half, 0.0], [half, half, z0 + half]
        steps = run_steps(plan)
        common.update(boundary="f f fm", walls=container_walls(lo, hi, ["floor"], w.index),
                      max_steps=steps)
        ctx = DropDeck(**common, box=Box(lo, hi),
                       grain=DropGrain(g.index, d.radius, g.material.density, [0.0, 0.0, z0], d.speed),
                       steps=steps, tau_wall=wall_tau(plan))
        return ctx, {}

    def collect(self, plan: Any, directory: Path, screen: str, context: DropDeck
                ) -> tuple[dict[str, Any], list[str], dict[str, Any]]:
        from ..post import pair as pair_analysis

        metrics = pair_analysis.analyse_drop(directory / TRAJECTORY_FILE, plan.timestep.dt,
                                             context.tau_wall, plan.scene)
        return metrics, pair_analysis.collision_warnings(metrics), {}

    # --- JKR kernel
    def kernel_radius(self, scene: DropScene) -> float:
        return scene.drop.radius

    def kernel_problems(self, plan: Any) -> list[Problem]:
        s = plan.scene
        if s.has("adhesion") or s.has("friction"):
            return [("effects", s.effects, "the kernel's plane wall is frictionless Hertz "
                     "(no adhesion, no friction)")]
        return []

    def kernel_state(self, plan: Any) -> dict[str, Any]:
        d = plan.scene.drop
        z0 = d.radius * (1.0 + d.gap)
        return {"positions": np.array([[0.0, 0.0, z0]]),
                "velocities": np.array([[0.0, 0.0, -d.speed]]),
                "omegas": np.zeros((1, 3)), "labels": np.array([0]), "steps": run_steps(plan),
                "callback_every": 1}

    def kernel_walls(self, plan: Any) -> dict[str, Any]:
        """The floor at z = 0, made of the wall material (Hertz, no adhesion)."""
        return {"walls": floor_walls(plan)}

    def kernel_metrics(self, plan: Any, record: Any, sim: Any) -> dict[str, Any]:
        from ..post.pair import wall_bounce_metrics

        pos, vel = np.stack(record.pos), np.stack(record.vel)
        m = wall_bounce_metrics(np.array(record.steps), pos[:, 0, 2], vel[:, 0, 2], record.r,
                                plan.timestep.dt, wall_tau(plan))
        m["energy"] = {k: float(v) for k, v in sim.energies().items()}
        return m
