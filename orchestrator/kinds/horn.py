"""The ``horn`` kind: grains laid on the floor of the sampler horn (an STL mesh) are launched
upward with the Housen & Holsapple ejecta law in microgravity; the metric is the mass reaching
the catcher."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..engines.liggghts.deck import Box, DeckContext, DumpSpec
from ..engines.liggghts.horn_setup import horn_fields
from ..physics.launch import floor_layer, inner_radius, max_launch_speed
from ..scene.kind import Problem, SceneKind, body, register
from ..scene.model import HornScene
from .projectile import stopped_by_criterion


@dataclass(frozen=True, kw_only=True)
class HornDeck(DeckContext):
    """``horn.deck.j2``: the launched grains (data file), the mesh, the catcher and the stop loop."""

    box: Box
    data_file: str
    mesh_file: str
    wall_type: int
    #: Floor and catcher heights, m.
    floor_z: float
    catcher_z: float
    catch: DumpSpec
    check_every_steps: int
    max_checks: int
    launched_grains: int
    #: Slowest and fastest launch speeds, m/s.
    launch_speed_range: list[float]


@register
class HornKind(SceneKind):
    """Grains launched up the sampler horn in microgravity."""

    name = "horn"
    model = HornScene
    template = "horn.deck.j2"

    def material_refs(self, scene: HornScene) -> list[tuple[str, str]]:
        return [("grains.material", scene.grains.material),
                ("horn.wall_material", scene.horn.wall_material)]

    def checks(self, scene: HornScene, deps: dict[str, Any]) -> list[Problem]:
        probs: list[Problem] = []
        for effect in ("gravity", "walls"):
            if not scene.has(effect):
                probs.append(("effects", scene.effects, f"the horn scene needs '{effect}'"))
        h, g = scene.horn, scene.grains
        if g.radius * 4 > h.top_radius:
            probs.append(("grains.radius", g.radius, "grains must be well below the catcher "
                          f"entrance (horn.top_radius = {h.top_radius})"))
        try:
            floor_layer(h.cylinder_radius, g.radius, g.count, inner_radius(scene), scene.seed)
        except ValueError as err:
            probs.append(("grains.count", g.count,
                          f"does not fit in one layer on the horn floor: {err}"))
        if scene.horn.wall_material == g.material:
            probs.append(("horn.wall_material", scene.horn.wall_material,
                          "must differ from the grain material: the walls need their own atom type "
                          "so that grain-wall e and mu are set apart from grain-grain"))
        return probs

    def materials(self, scene: HornScene, deps: dict[str, Any]) -> list[tuple[Any, str]]:
        return [(scene, scene.grains.material), (scene, scene.horn.wall_material)]

    def max_radius(self, scene: HornScene, deps: dict[str, Any]) -> float:
        return scene.grains.radius

    def expected_speed(self, scene: HornScene) -> float:
        """Twice the fastest launch speed (a grain rebounding from the wall meets an outgoing one)."""
        return 2.0 * max_launch_speed(scene)

    def bodies(self, scene: HornScene, types: list[Any], deps: dict[str, Any]) -> list[Any]:
        by_name = {t.name: t for t in types}
        return [body(by_name[scene.grains.material], scene.grains.radius),
                body(by_name[scene.horn.wall_material], math.inf)]

    def grain_count(self, scene: HornScene, deps: dict[str, Any]) -> int:
        return scene.grains.count

    def deck(self, plan: Any, case_id: str, common: dict[str, Any]) -> tuple[HornDeck, dict[str, str]]:
        fields_, files = horn_fields(plan)
        common.update(fields_)
        return HornDeck(**common), files

    def collect(self, plan: Any, directory: Path, screen: str, context: HornDeck
                ) -> tuple[dict[str, Any], list[str], dict[str, Any]]:
        from ..post import horn as horn_analysis

        stopped = stopped_by_criterion(screen)
        warnings = []
        if not stopped:
            warnings.append(f"grains still rising below the catcher at launch.max_time = "
                            f"{plan.scene.launch.max_time:g} s")
        metrics = horn_analysis.analyse_horn(directory)
        metrics["stopped_by_criterion"] = stopped
        return metrics, warnings, {}
