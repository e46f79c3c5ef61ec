"""The ``pair`` kind: two grains on a collision course (or the sticking-threshold search)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..engines.kernel_setup import pair_state
from ..engines.liggghts.deck import TRAJECTORY_FILE, Box, DeckContext
from ..physics.contact_time import approach_time
from ..scene.kind import Problem, SceneKind, body, named_materials, register
from ..scene.model import PairScene


@dataclass(frozen=True)
class GrainRow:
    """One grain created in the deck: atom type, radius (m), density (kg/m^3), position (m),
    velocity (m/s)."""

    type: int
    radius: float
    density: float
    position: list[float]
    velocity: list[float] | None = None


@dataclass(frozen=True, kw_only=True)
class PairDeck(DeckContext):
    """``pair.deck.j2``: the two grains and the run length (steps)."""

    box: Box
    grain1: GrainRow
    grain2: GrainRow
    steps: int


@register
class PairKind(SceneKind):
    """Two-grain collision."""

    name = "pair"
    model = PairScene
    template = "pair.deck.j2"
    kernel = True
    kernel_samples_trajectory = True

    def material_refs(self, scene: PairScene) -> list[tuple[str, str]]:
        return named_materials(("pair.material", scene.pair.material),
                               ("pair.other_material", scene.pair.other_material))

    def checks(self, scene: PairScene, deps: dict[str, Any]) -> list[Problem]:
        probs: list[Problem] = []
        p = scene.pair
        if p.impact_parameter >= p.radius + p.radius2:
            probs.append(("pair.impact_parameter", p.impact_parameter,
                          f"must be below r1 + r2 = {p.radius + p.radius2:.6g} m or the grains miss"))
        if scene.has("walls"):
            probs.append(("effects", scene.effects, "a pair scene has no container: remove 'walls'"))
        return probs + scene.sticking_problems()

    def materials(self, scene: PairScene, deps: dict[str, Any]) -> list[tuple[Any, str]]:
        return [(scene, scene.pair.material), (scene, scene.pair.material2)]

    def max_radius(self, scene: PairScene, deps: dict[str, Any]) -> float:
        return max(scene.pair.radius, scene.pair.radius2)

    def expected_speed(self, scene: PairScene) -> float:
        """The approach speed."""
        return scene.pair.speed

    def bodies(self, scene: PairScene, types: list[Any], deps: dict[str, Any]) -> list[Any]:
        p = scene.pair
        t1 = next(t for t in types if t.name == p.material)
        t2 = next(t for t in types if t.name == p.material2)
        return [body(t1, p.radius), body(t2, p.radius2)]

    def grain_count(self, scene: PairScene, deps: dict[str, Any]) -> int:
        return 2

    def deck(self, plan: Any, case_id: str, common: dict[str, Any]) -> tuple[PairDeck, dict[str, str]]:
        p = plan.scene.pair
        r1, r2 = p.radius, p.radius2
        contact = r1 + r2
        x2 = contact * (1.0 + p.gap)
        half = 4.0 * max(contact, x2)
        t1, t2 = plan.type_of(p.material), plan.type_of(p.material2)
        duration = approach_time(x2, contact, p.impact_parameter, p.speed) \
            + p.duration_contact_times * plan.timestep.tau_hertz
        steps = math.ceil(duration / plan.timestep.dt)
        common.update(boundary="m m m", max_steps=steps)
        ctx = PairDeck(
            **common, box=Box([-half, -half, -half], [half, half, half]),
            grain1=GrainRow(t1.index, r1, t1.material.density, [0.0, 0.0, 0.0]),
            grain2=GrainRow(t2.index, r2, t2.material.density, [x2, p.impact_parameter, 0.0],
                            [-p.speed, 0.0, 0.0]),
            steps=steps)
        return ctx, {}

    def collect(self, plan: Any, directory: Path, screen: str, context: Any
                ) -> tuple[dict[str, Any], list[str], dict[str, Any]]:
        from ..post import pair as pair_analysis

        metrics = pair_analysis.analyse_trajectory(directory / TRAJECTORY_FILE, plan.timestep.dt,
                                                   plan.timestep.tau_hertz, plan.scene)
        return metrics, pair_analysis.collision_warnings(metrics), {}

    # --- JKR kernel
    def kernel_radius(self, scene: PairScene) -> float:
        return scene.pair.radius

    def kernel_problems(self, plan: Any) -> list[Problem]:
        p = plan.scene.pair
        if p.radius2 != p.radius or p.material2 != p.material:
            return [("pair.other_radius", p.other_radius, "the JKR kernel simulates identical "
                     "grains: give both the same radius and material")]
        return []

    def kernel_state(self, plan: Any) -> dict[str, Any]:
        return pair_state(plan, plan.scene.pair.speed)

    def kernel_metrics(self, plan: Any, record: Any, sim: Any) -> dict[str, Any]:
        from ..post.pair import collision_metrics

        m = collision_metrics(np.array(record.steps), np.stack(record.pos), np.stack(record.vel),
                              np.full(2, record.r), plan.timestep.dt, plan.timestep.tau_hertz,
                              np.stack(record.omega))
        v_final = record.vel[-1][1] - record.vel[-1][0]
        m["stuck"] = bool(sim.n_contacts > 0)
        m["final_relative_speed_m_s"] = float(np.linalg.norm(v_final))
        m["energy"] = {k: float(v) for k, v in sim.energies().items()}
        return m

    def kernel_setup_extra(self, plan: Any) -> dict[str, Any]:
        if plan.scene.finds_sticking:
            return {"sticking": plan.scene.sticking.model_dump()}  # the steps are per speed
        return {}
