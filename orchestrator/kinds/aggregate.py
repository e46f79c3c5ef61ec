"""The ``aggregate`` kind: two BPCA or BCCA dust aggregates of JKR grains collide (JKR kernel only)."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..scene.kind import Problem, SceneKind, body, register
from ..scene.model import AggregateScene


@register
class AggregateKind(SceneKind):
    """A collision of two dust aggregates."""

    name = "aggregate"
    model = AggregateScene
    kernel = True
    kernel_only = True
    kernel_tracks_remnants = True

    def material_refs(self, scene: AggregateScene) -> list[tuple[str, str]]:
        return [("aggregates.material", scene.aggregates.material)]

    def checks(self, scene: AggregateScene, deps: dict[str, Any]) -> list[Problem]:
        probs: list[Problem] = []
        if not scene.has("adhesion"):
            probs.append(("effects", scene.effects,
                          "dust aggregates are held by JKR adhesion: add 'adhesion'"))
        if scene.has("walls"):
            probs.append(("effects", scene.effects,
                          "an aggregate collision has no container: remove 'walls'"))
        return probs

    def materials(self, scene: AggregateScene, deps: dict[str, Any]) -> list[tuple[Any, str]]:
        return [(scene, scene.aggregates.material)]

    def max_radius(self, scene: AggregateScene, deps: dict[str, Any]) -> float:
        return scene.aggregates.radius

    def expected_speed(self, scene: AggregateScene) -> float:
        """The relative speed of the aggregates."""
        return scene.aggregates.speed

    def bodies(self, scene: AggregateScene, types: list[Any], deps: dict[str, Any]) -> list[Any]:
        return [body(types[0], scene.aggregates.radius)]

    def grain_count(self, scene: AggregateScene, deps: dict[str, Any]) -> int:
        return sum(scene.aggregates.sizes)

    #: How the initial state is built: 2 = cell-grid generators (per-aggregate seeds, from the
    #: aggregate cache) with every bond started at the JKR equilibrium overlap.
    SET_UP_VERSION = 2

    def id_extras(self, scene: AggregateScene) -> dict[str, Any]:
        return {"aggregate_set_up": self.SET_UP_VERSION}

    # --- JKR kernel
    def kernel_radius(self, scene: AggregateScene) -> float:
        return scene.aggregates.radius

    def kernel_state(self, plan: Any) -> dict[str, Any]:
        """The two aggregates (from the aggregate cache; aggregate k grown from the seed
        (scene seed, k)), every bond at the JKR equilibrium overlap, set on collision course."""
        import jkr_kernel.aggregates as agg
        from jkr_kernel.aggregate_cache import cached_aggregate

        from ..engines.kernel_setup import grain_material

        s = plan.scene
        a = s.aggregates
        r = a.radius
        rng = np.random.default_rng(s.seed)
        # just inside the equilibrium compression: the kernel refuses initial overlaps above
        # delta_0, and the bonds then start at rest within 0.1 % of it
        overlap = 0.999 * grain_material(plan).delta_0
        parts = [agg.bonded_at_equilibrium(
            cached_aggregate(a.structure, n, r, seed=(s.seed, k), root=plan.cache_root), r, overlap)
            for k, n in enumerate(a.sizes)]
        rc = [math.sqrt(5.0 / 3.0) * agg.radius_of_gyration(xx) if len(xx) > 1 else r
              for xx in parts]
        b = a.impact_parameter * (rc[0] + rc[1])
        setup = agg.collision_setup(parts[0], parts[1], r, a.speed, impact_parameter=b, seed=rng)
        duration = max(a.duration_crossings * (rc[0] + rc[1]) / a.speed,
                       a.min_duration_jkr_times * plan.timestep.tau)
        steps = math.ceil(duration / plan.timestep.dt)
        return {"positions": setup.positions, "velocities": setup.velocities,
                "omegas": setup.omegas, "labels": setup.labels, "steps": steps,
                "callback_every": max(1, steps // 200), "aggregate_radii_m": rc}

    def kernel_metrics(self, plan: Any, record: Any, sim: Any) -> dict[str, Any]:
        from ..post.dust import aggregate_metrics

        return aggregate_metrics(sim.state(), record.st["labels"], record.r, plan, sim.energies(),
                                 record.dir, record.energy_rows, record.remnants)
