"""The ``aggregate`` kind: two BPCA or BCCA dust aggregates of JKR grains collide (JKR kernel only)."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..scene.kind import Problem, SceneKind, body, register
from ..scene.model import AggregateScene, AggregateSetup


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
        a = scene.aggregates
        if a.structure != "BAM":
            for name in ("migrations", "launch_disk", "shots"):
                if getattr(a, name) != AggregateSetup.model_fields[name].default:
                    probs.append((f"aggregates.{name}", getattr(a, name),
                                  f"only BAM aggregates take {name} (structure is "
                                  f"{a.structure})"))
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
        options = ({"migrations": a.migrations, "launch_disk": a.launch_disk, "shots": a.shots}
                   if a.structure == "BAM" else None)
        parts = [agg.bonded_at_equilibrium(
            cached_aggregate(a.structure, n, r, seed=(s.seed, k), root=plan.cache_root,
                             options=options), r, overlap)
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

    #: Grains per aggregate of the warm-up copy (:meth:`kernel_warm_up_scene`).
    WARM_UP_SIZE = 40

    def kernel_warm_up_scene(self, scene: AggregateScene) -> dict[str, Any] | None:
        """From :data:`~orchestrator.engines.kernel_warmup.WARM_UP_FROM_GRAINS` grains on: the
        same collision with two aggregates of :data:`WARM_UP_SIZE` grains over one crossing
        time, its frames dumped (the dump writer and the remnant analysis run as in the
        large case)."""
        from ..engines.kernel_warmup import WARM_UP_FROM_GRAINS

        if sum(scene.aggregates.sizes) < WARM_UP_FROM_GRAINS:
            return None
        from ..scene.validate import scene_to_dict

        data = scene_to_dict(scene)
        data["name"] = f"{scene.name}-warm-up"
        agg = data["aggregates"]
        agg["sizes"] = [min(n, self.WARM_UP_SIZE) for n in scene.aggregates.sizes]
        agg["duration_crossings"] = 1.0
        agg["min_duration_jkr_times"] = 1.0
        return data

    def kernel_metrics(self, plan: Any, record: Any, sim: Any) -> dict[str, Any]:
        from ..post.dust import aggregate_metrics

        # the recorder copied the final state out and freed the simulation's arrays
        state, energies = record.final_state, record.final_energies
        out = aggregate_metrics(state, record.st["labels"], record.r, plan, energies,
                                record.dir, record.energy_rows, record.remnants)
        out.update(_compression(plan, record, state, out))
        return out


#: The outcome classes whose largest remnant is the merged aggregate.
_MERGED = ("hit_and_stick", "sticking_with_restructuring")


def _compression(plan: Any, record: Any, state: dict[str, Any],
                 out: dict[str, Any]) -> dict[str, Any]:
    """Fractal dimension of the largest remnant, impact energy over E_roll, the hit-and-stick
    reference and the compression ratios (:mod:`orchestrator.post.dust_compression`).  The
    compression ratios and the R_g-N dimension are None unless the outcome is a sticking
    class (the largest remnant is then the merged aggregate); no warning is raised for that,
    it is what the outcome says."""
    from ..engines.kernel_setup import grain_material
    from ..post.aggregate_structure import correlation_dimension
    from ..post.dust_compression import compression_metrics
    from ..post.dust_outcome import contact_indices, fragments

    labels = np.asarray(record.st["labels"])
    x = np.asarray(state["positions"])
    frag = fragments(len(x), contact_indices(state))
    largest = frag == np.argmax(np.bincount(frag))
    start = record.remnants.start
    grain = grain_material(plan)
    merged = out.get("outcome") in _MERGED
    extra = compression_metrics(np.asarray(start["positions"]), start["velocity_sums"],
                                labels, x, largest, merged, record.r, grain.mass, grain.e_roll)
    extra["largest_fractal_dimension"] = correlation_dimension(x[largest], record.r)
    extra.update(_settling(record.remnants, largest, extra, out))
    return extra


def _settling(history: Any, largest: np.ndarray, extra: dict[str, Any],
              out: dict[str, Any]) -> dict[str, Any]:
    """Whether the compression had settled: R_g of the final largest remnant's grains at two
    thirds of the run over the hit-and-stick R_g (``compression_rg_ratio_at_check``), and the
    kinetic energy left at the end over E_imp (translation and rotation of the grains)."""
    from ..post.aggregate_structure import radius_of_gyration

    res: dict[str, Any] = {"compression_rg_ratio_at_check": None}
    rg_hs = extra.get("hit_and_stick_radius_of_gyration_m")
    if history.check is not None and rg_hs and extra.get("compression_rg_ratio") is not None:
        xc = np.asarray(history.check["positions"])[largest]
        res["compression_rg_ratio_at_check"] = radius_of_gyration(xc) / rg_hs
    kinetic = out.get("energy", {}).get("kinetic")
    res["kinetic_energy_over_impact_energy"] = (kinetic / extra["impact_energy_J"]
                                                if kinetic is not None else None)
    return res
