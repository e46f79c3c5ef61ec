"""The ``bed`` kind: pour grains into a box under gravity, settle them, save the settled bed."""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..engines.liggghts.deck import (FINAL_FILE, RESTART_FILE, Box, DeckContext,
                                     container_walls, distinct_primes, run_schedule)
from ..scene.kind import Problem, SceneKind, body, fill_count, named_materials, register
from ..scene.support import bed_support_problems
from ..scene.model import BedScene

#: Largest solid fraction at which insert/pack can place grains in the pour region.
MAX_POUR_FRACTION = 0.2
_SETTLED = re.compile(r"ORCHESTRATOR_SETTLED settled=(\w+) step=(\d+) ke_grain=(\S+)")
_INSERTED = re.compile(r"a total of (\d+) particle templates")


@dataclass(frozen=True)
class SizeClassRow:
    """One particle template: radius (m), number fraction, density (kg/m^3), its prime seed."""

    radius: float
    fraction: float
    density: float
    seed: int


@dataclass(frozen=True, kw_only=True)
class BedDeck(DeckContext):
    """``bed.deck.j2``: the box, the poured grains and the settling loop."""

    box: Box
    count: int
    grain_material: str
    size_classes: tuple[SizeClassRow, ...]
    distribution_seed: int
    insertion_seed: int
    pour: Box
    insertion_speed: float
    restart_file: str = RESTART_FILE
    ke_threshold: float
    min_steps: int
    check_every_steps: int
    max_checks: int


def pour_region(scene: BedScene) -> dict[str, list[float]]:
    """The box grains are inserted into: the container, inset by one largest radius, m."""
    rmax = max(scene.grains.radii)
    lo = [a + rmax for a in scene.container.lo]
    hi = [b - rmax for b in scene.container.hi]
    lo[2] = scene.container.lo[2] + 2.0 * rmax
    return {"lo": lo, "hi": hi}


def settle_schedule(plan: Any) -> dict[str, Any]:
    """Steps of the settling loop and the kinetic-energy threshold per grain (J)."""
    s = plan.scene
    st = s.settle
    threshold = st.ke_threshold
    if threshold is None:
        # default: 1e-4 of m g d for the mean grain (documented in the scene model)
        r3 = s.grains.mean_volume * 3.0 / (4.0 * math.pi)
        d = 2.0 * r3 ** (1.0 / 3.0)
        m = plan.type_of(s.grains.material).material.density * s.grains.mean_volume
        threshold = 1e-4 * m * s.gravity.magnitude * d
    return {"ke_threshold": threshold,
            **run_schedule(st.min_time, st.max_time, st.check_every, plan.timestep.dt)}


def bed_materials(bed: BedScene) -> list[tuple[Any, str]]:
    """Grains then walls (atom types 1, 2 unless they are the same material)."""
    return [(bed, bed.grains.material), (bed, bed.container.wall_material or bed.grains.material)]


def bed_bodies(bed: BedScene, types: list[Any]) -> list[Any]:
    """One body per radius class (atom type 1) and the wall."""
    by_name = {t.name: t for t in types}
    out = [body(types[0], r) for r in bed.grains.radii]
    out.append(body(by_name[bed.container.wall_material or bed.grains.material], math.inf))
    return out


@register
class BedKind(SceneKind):
    """Granular bed preparation."""

    name = "bed"
    model = BedScene
    template = "bed.deck.j2"
    splits_xy = True

    def material_refs(self, scene: BedScene) -> list[tuple[str, str]]:
        return named_materials(("grains.material", scene.grains.material),
                               ("container.wall_material", scene.container.wall_material))

    def support_problems(self, scene: BedScene, deps: dict[str, Any]) -> list[Problem]:
        return bed_support_problems(scene)

    def checks(self, scene: BedScene, deps: dict[str, Any]) -> list[Problem]:
        probs: list[Problem] = []
        if not scene.has("gravity"):
            probs.append(("effects", scene.effects, "a bed scene settles under gravity: add 'gravity'"))
        if not scene.has("walls"):
            probs.append(("effects", scene.effects, "a bed scene needs its container: add 'walls'"))
        if "floor" not in scene.container.walls:
            probs.append(("container.walls", scene.container.walls, "a bed needs a 'floor'"))
        dmax = 2.0 * max(scene.grains.radii)
        for k, (axis, length) in enumerate(zip("xyz", scene.container.size)):
            if length < 2.0 * dmax:
                probs.append((f"container.hi[{k}]", scene.container.hi[k],
                              f"box edge {axis} = {length:.6g} m is smaller than two grain "
                              f"diameters ({2 * dmax:.6g} m)"))
        return probs

    def materials(self, scene: BedScene, deps: dict[str, Any]) -> list[tuple[Any, str]]:
        return bed_materials(scene)

    def max_radius(self, scene: BedScene, deps: dict[str, Any]) -> float:
        return max(scene.grains.radii)

    def expected_speed(self, scene: BedScene) -> float:
        """The insertion speed plus free fall over the container height, sqrt(v0^2 + 2 g H)."""
        g = scene.gravity.magnitude if scene.has("gravity") else 0.0
        return math.sqrt(scene.grains.insertion_speed**2 + 2.0 * g * scene.container.size[2])

    def bodies(self, scene: BedScene, types: list[Any], deps: dict[str, Any]) -> list[Any]:
        return bed_bodies(scene, types)

    def grain_count(self, scene: BedScene, deps: dict[str, Any]) -> int:
        return fill_count(scene.grains, scene.container)

    def deck_problems(self, plan: Any) -> list[Problem]:
        s = plan.scene
        pour = pour_region(s)
        vol = math.prod(b - a for a, b in zip(pour["lo"], pour["hi"]))
        fraction = plan.grain_count * s.grains.mean_volume / vol if vol > 0 else math.inf
        if fraction <= MAX_POUR_FRACTION:
            return []
        need = s.container.size[2] * fraction / MAX_POUR_FRACTION
        return [("container.hi[2]", s.container.hi[2],
                 f"pouring {plan.grain_count} grains needs a solid fraction of {fraction:.2f} "
                 f"in the pour region (LIGGGHTS' insert/pack manages <= {MAX_POUR_FRACTION}); "
                 f"make the box at least {need:.4g} m tall or pour fewer grains")]

    def deck(self, plan: Any, case_id: str, common: dict[str, Any]) -> tuple[BedDeck, dict[str, str]]:
        s = plan.scene
        c = s.container
        wall_name = c.wall_material or s.grains.material
        grain = plan.type_of(s.grains.material)
        seeds = distinct_primes(s.seed, len(s.grains.radii) + 2)
        pour = pour_region(s)
        common.update(walls=container_walls(c.lo, c.hi, c.walls, plan.type_of(wall_name).index),
                      boundary=c.boundary)
        ctx = BedDeck(
            **common, box=Box(c.lo, c.hi), count=plan.grain_count, grain_material=s.grains.material,
            size_classes=tuple(SizeClassRow(r, f, grain.material.density, sd) for r, f, sd
                               in zip(s.grains.radii, s.grains.fractions, seeds)),
            distribution_seed=seeds[-2], insertion_seed=seeds[-1],
            pour=Box(pour["lo"], pour["hi"]), insertion_speed=s.grains.insertion_speed,
            **settle_schedule(plan))
        return ctx, {}

    def collect(self, plan: Any, directory: Path, screen: str, context: Any
                ) -> tuple[dict[str, Any], list[str], dict[str, Any]]:
        from ..post import bed as bed_analysis

        scene = plan.scene
        warnings: list[str] = []
        m = _SETTLED.search(screen)
        settled = bool(m and m.group(1) == "yes")
        info = {"settle_step": int(m.group(2)) if m else None}
        if not settled:
            warnings.append(f"bed did not settle below the kinetic-energy threshold within "
                            f"settle.max_time = {scene.settle.max_time:g} s")
        metrics = bed_analysis.analyse_final(directory / FINAL_FILE, scene)
        metrics["settled"] = settled
        metrics["ke_per_grain_final_J"] = float(m.group(3)) if m else None
        inserted = [int(n) for n in _INSERTED.findall(screen)]
        metrics["grains_requested"] = plan.grain_count
        metrics["grains_inserted"] = inserted[-1] if inserted else None
        if inserted and inserted[-1] < plan.grain_count:
            warnings.append(f"only {inserted[-1]} of {plan.grain_count} grains could be inserted "
                            "(make the container taller or pour fewer grains)")
        return metrics, warnings, info
