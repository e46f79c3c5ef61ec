"""The ``penetration`` kind: a large sphere pushed at low speed into a settled bed; its depth,
speed and contact force are recorded to fit the granular drag law."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..engines.liggghts.impact_setup import DATA_FILE
from ..scene.kind import Problem, register
from ..scene.support import penetration_support_problems
from ..scene.model import PenetrationScene
from .projectile import ProjectileDeck, ProjectileKind, stopped_by_criterion


@dataclass(frozen=True, kw_only=True)
class PenetrationDeck(ProjectileDeck):
    """``penetration.deck.j2``: the projectile-speed stop."""

    #: Projectile speed below which the run stops, m/s.
    stop_speed: float


@register
class PenetrationKind(ProjectileKind):
    """Low-speed penetration of a large sphere into a settled bed (granular drag)."""

    name = "penetration"
    model = PenetrationScene
    template = "penetration.deck.j2"

    def support_problems(self, scene: Any, deps: dict[str, Any]) -> list[Problem]:
        return penetration_support_problems(scene, deps["bed"])

    def deck(self, plan: Any, case_id: str, common: dict[str, Any]
             ) -> tuple[PenetrationDeck, dict[str, str]]:
        s = plan.scene
        cr = s.penetration
        fields_, data = self.projectile_fields(plan, common, cr)
        fields_["track_every"] = cr.track_every
        ctx = PenetrationDeck(**fields_, stop_speed=cr.stop_speed_fraction * s.projectile.speed)
        return ctx, {DATA_FILE: data}

    def collect(self, plan: Any, directory: Path, screen: str, context: PenetrationDeck
                ) -> tuple[dict[str, Any], list[str], dict[str, Any]]:
        from ..post import penetration as analysis

        scene = plan.scene
        stopped = stopped_by_criterion(screen)
        warnings = []
        if not stopped:
            warnings.append(f"projectile still moving at penetration.max_time = "
                            f"{scene.penetration.max_time:g} s")
        metrics = analysis.analyse_penetration(directory, Path(plan.inputs["bed"]), scene, context,
                                               plan.timestep.dt)
        if metrics.get("rebounded"):
            warnings.append(
                f"the projectile rebounded after {metrics['first_stop_depth_m'] * 1e3:.2g} mm: "
                "no steady penetration, so the drag fit describes a collision, not the "
                "drag law (use a larger projectile / finer grains / higher speed)")
        metrics["stopped_by_criterion"] = stopped
        return metrics, warnings, {}
