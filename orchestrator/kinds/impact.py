"""The ``impact`` kind: a projectile cratering a settled bed; the run stops when the grains'
kinetic energy has decayed (the crater has stopped growing)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..engines.liggghts.deck import TRAJECTORY_FILE, DumpSpec, dump_spec
from ..engines.liggghts.impact_setup import DATA_FILE, EJECTA_COLUMNS, EJECTA_FILE
from ..scene.kind import Problem, register
from ..scene.support import impact_support_problems
from ..scene.model import ImpactScene
from .projectile import ProjectileDeck, ProjectileKind, stopped_by_criterion

#: Columns of the crater-profile frames when the scene's output asks for no dumps.
PROFILE_COLUMNS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"]


@dataclass(frozen=True, kw_only=True)
class ImpactDeck(ProjectileDeck):
    """``impact.deck.j2``: the ejecta dump and the kinetic-energy stop."""

    ejecta: DumpSpec
    ke_fraction: float
    #: Kinetic energy of all grains below which the run stops, J.
    ke_stop: float


@register
class ImpactKind(ProjectileKind):
    """Projectile impact cratering into a settled bed."""

    name = "impact"
    model = ImpactScene
    template = "impact.deck.j2"

    def support_problems(self, scene: Any, deps: dict[str, Any]) -> list[Problem]:
        return impact_support_problems(scene, deps["bed"])

    def deck(self, plan: Any, case_id: str, common: dict[str, Any]) -> tuple[ImpactDeck, dict[str, str]]:
        s = plan.scene
        cr = s.crater
        fields_, data = self.projectile_fields(plan, common, cr)
        # the crater profile in time needs full frames
        cols = s.output.columns if s.output.dump_every is not None else PROFILE_COLUMNS
        fields_.update(dump=dump_spec(cr.profile_every, TRAJECTORY_FILE, cols, s.output.precision),
                       track_every=cr.ejecta_every)
        ctx = ImpactDeck(**fields_, ejecta=dump_spec(cr.ejecta_every, EJECTA_FILE, EJECTA_COLUMNS, 12),
                         ke_fraction=cr.ke_fraction, ke_stop=cr.ke_fraction * fields_["impact_energy"])
        return ctx, {DATA_FILE: data}

    def collect(self, plan: Any, directory: Path, screen: str, context: ImpactDeck
                ) -> tuple[dict[str, Any], list[str], dict[str, Any]]:
        from ..post import crater as analysis

        scene = plan.scene
        stopped = stopped_by_criterion(screen)
        warnings = []
        if not stopped:
            warnings.append(f"grains still moving at crater.max_time = {scene.crater.max_time:g} s "
                            "(kinetic energy above crater.ke_fraction of the impact energy)")
        metrics = analysis.analyse_impact(directory, Path(plan.inputs["bed"]), scene,
                                          plan.dependencies["bed"], context, plan.timestep.dt)
        metrics["stopped_by_criterion"] = stopped
        return metrics, warnings, {}
