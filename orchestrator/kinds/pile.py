"""The ``pile`` kind: identical grains at rest on a jittered lattice settle in their container.

Both engines run it from the same initial positions (:func:`lattice_positions`): LIGGGHTS
reads them from a LAMMPS data file (``templates/pile.deck.j2``); the JKR kernel runs in Hertz
mode with its plane walls (the grain-wall restitution and friction from ``contact.pairs``,
Coulomb wall friction).  The run lasts ``pile.duration`` rounded up to whole kinetic-energy
sample intervals (``output.thermo_every`` steps: LIGGGHTS' thermo lines, the kernel's
callbacks), so both engines sample the same steps.  The analysis
(:mod:`orchestrator.post.pile`): bulk porosity, coordination, and the kinetic-energy decay.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..engines.liggghts.deck import FINAL_FILE, Box, DeckContext, container_walls, pair_matrix
from ..physics.jkr import kernel_material
from ..scene.kind import Problem, SceneKind, body, named_materials, register
from ..scene.model import PileScene

#: The LAMMPS data file with the initial grains (LIGGGHTS).
DATA_FILE = "pile.data"


@dataclass(frozen=True, kw_only=True)
class PileDeck(DeckContext):
    """``pile.deck.j2``: the grains' data file, their count and material, the run length."""

    box: Box
    count: int
    grain_material: str
    data_file: str = DATA_FILE
    steps: int


def lattice_spacing(scene: PileScene) -> float:
    """Lattice spacing a = (container x edge) / ``sites_per_row``, m (along x, y and z)."""
    c = scene.container
    return (c.hi[0] - c.lo[0]) / scene.pile.sites_per_row


def layers(scene: PileScene) -> int:
    """Lattice layers the grains fill, from the floor up."""
    return math.ceil(scene.pile.count / scene.pile.sites_per_row**2)


def lattice_top(scene: PileScene) -> float:
    """Height of the highest lattice site above the floor, m."""
    return (layers(scene) - 0.5) * lattice_spacing(scene)


def lattice_positions(scene: PileScene) -> np.ndarray:
    """Grain centres (N, 3) [m]: lattice sites lo + ((i, j, k) + 1/2) a, filled layer by layer
    from the floor, each moved by a uniform offset in +-jitter d (seeded by ``scene.seed``)."""
    p = scene.pile
    rng = np.random.default_rng(scene.seed)
    m = p.sites_per_row
    k, rest = np.divmod(np.arange(p.count), m * m)
    j, i = np.divmod(rest, m)
    sites = np.array(scene.container.lo, float) + \
        (np.column_stack([i, j, k]) + 0.5) * lattice_spacing(scene)
    d = 2.0 * p.radius
    return sites + rng.uniform(-p.jitter * d, p.jitter * d, size=sites.shape)


def run_steps(plan: Any) -> int:
    """Steps of the run: ``pile.duration`` rounded up to whole sample intervals."""
    every = plan.scene.output.thermo_every
    n = math.ceil(plan.scene.pile.duration / plan.timestep.dt)
    return every * math.ceil(n / every)


def wall_material(scene: PileScene) -> str:
    """The walls' material (default: the grains')."""
    return scene.container.wall_material or scene.pile.material


def grain_wall_value(plan: Any, param: str, default: float | None) -> float | None:
    """A grain-wall contact parameter (``contact.pairs`` over the scene-wide value)."""
    n = len(plan.types)
    grain = plan.type_of(plan.scene.pile.material).index
    wall = plan.type_of(wall_material(plan.scene)).index
    return pair_matrix(plan, param, default)[(grain - 1) * n + wall - 1]


def lattice_problems(scene: PileScene) -> list[Problem]:
    """The lattice must fit in the container without overlaps."""
    p, c = scene.pile, scene.container
    a, d = lattice_spacing(scene), 2.0 * p.radius
    probs: list[Problem] = []
    if 2.0 * p.jitter * d >= a - d:
        probs.append(("pile.jitter", p.jitter, f"2 x jitter x d must stay below the lattice gap "
                      f"a - d = {a - d:.4g} m (a = {a:.4g} m) so that no grains overlap"))
    if p.sites_per_row * a > (c.hi[1] - c.lo[1]) * (1.0 + 1e-12):
        probs.append(("container.hi[1]", c.hi[1], f"the lattice ({p.sites_per_row} sites of "
                      f"{a:.4g} m along y) does not fit in the container"))
    top = c.lo[2] + lattice_top(scene) + p.radius * (1.0 + 2.0 * p.jitter)
    if top > c.hi[2]:
        probs.append(("container.hi[2]", c.hi[2], f"{layers(scene)} lattice layers reach "
                      f"z = {top:.4g} m: make the container taller or use more sites per row"))
    return probs


@register
class PileKind(SceneKind):
    """A prepared pile settling under gravity (both engines)."""

    name = "pile"
    model = PileScene
    template = "pile.deck.j2"
    kernel = True

    def material_refs(self, scene: PileScene) -> list[tuple[str, str]]:
        return named_materials(("pile.material", scene.pile.material),
                               ("container.wall_material", scene.container.wall_material))

    def checks(self, scene: PileScene, deps: dict[str, Any]) -> list[Problem]:
        probs: list[Problem] = []
        for effect in ("gravity", "walls"):
            if not scene.has(effect):
                probs.append(("effects", scene.effects, f"a pile settles under gravity in its "
                              f"container: add '{effect}'"))
        if "floor" not in scene.container.walls:
            probs.append(("container.walls", scene.container.walls, "a pile needs a 'floor'"))
        return probs + lattice_problems(scene)

    def materials(self, scene: PileScene, deps: dict[str, Any]) -> list[tuple[Any, str]]:
        return [(scene, scene.pile.material), (scene, wall_material(scene))]

    def max_radius(self, scene: PileScene, deps: dict[str, Any]) -> float:
        return scene.pile.radius

    def expected_speed(self, scene: PileScene) -> float:
        """Two grains falling from the top site meet at twice the free-fall speed,
        2 sqrt(2 g h)."""
        return 2.0 * math.sqrt(2.0 * scene.gravity.magnitude * lattice_top(scene))

    def bodies(self, scene: PileScene, types: list[Any], deps: dict[str, Any]) -> list[Any]:
        by_name = {t.name: t for t in types}
        return [body(by_name[scene.pile.material], scene.pile.radius),
                body(by_name[wall_material(scene)], math.inf)]

    def grain_count(self, scene: PileScene, deps: dict[str, Any]) -> int:
        return scene.pile.count

    # --- LIGGGHTS
    def deck(self, plan: Any, case_id: str, common: dict[str, Any]
             ) -> tuple[PileDeck, dict[str, str]]:
        from ..engines.liggghts.datafile import data_file_text

        s = plan.scene
        c = s.container
        grain = plan.type_of(s.pile.material)
        steps = run_steps(plan)
        wall_type = plan.type_of(wall_material(s)).index
        common.update(walls=container_walls(c.lo, c.hi, c.walls, wall_type),
                      boundary=c.boundary, max_steps=steps)
        x = lattice_positions(s)
        n = len(x)
        zeros = np.zeros((n, 3))
        data = data_file_text(np.arange(1, n + 1), np.full(n, grain.index),
                              np.full(n, s.pile.radius), np.full(n, grain.material.density), x,
                              zeros, zeros, len(plan.types), c.lo, c.hi)
        ctx = PileDeck(**common, box=Box(c.lo, c.hi), count=n, grain_material=s.pile.material,
                       steps=steps)
        return ctx, {DATA_FILE: data}

    def collect(self, plan: Any, directory: Path, screen: str, context: Any
                ) -> tuple[dict[str, Any], list[str], dict[str, Any]]:
        from ..engines.liggghts import logparse
        from ..engines.liggghts.profile import LOG_FILE
        from ..post.dump_text import DumpReader

        log = directory / LOG_FILE
        th = logparse.parse_thermo(log.read_text(errors="replace") if log.exists() else screen)
        rows = np.array(th.rows)
        col = {c: k for k, c in enumerate(th.columns)}
        t = rows[:, col["Step"]] * plan.timestep.dt
        ke = rows[:, col["ke_trans"]] + rows[:, col["ke_rot"]]
        with DumpReader(directory / FINAL_FILE, sort_by_id=True) as reader:
            final = reader[-1]
        return _metrics(plan, final.positions, t, ke), [], {}

    # --- JKR kernel
    def kernel_radius(self, scene: PileScene) -> float:
        return scene.pile.radius

    def kernel_problems(self, plan: Any) -> list[Problem]:
        c = plan.scene.container
        if not ("x" in c.walls and "y" in c.walls):
            return [("container.walls", c.walls, "the JKR kernel has no periodic boundaries: "
                     "give the pile its side walls 'x' and 'y'")]
        return []

    def kernel_state(self, plan: Any) -> dict[str, Any]:
        x = lattice_positions(plan.scene)
        n = len(x)
        return {"positions": x, "velocities": np.zeros((n, 3)), "omegas": np.zeros((n, 3)),
                "labels": np.zeros(n, dtype=np.int64), "steps": run_steps(plan),
                "callback_every": plan.scene.output.thermo_every}

    def kernel_walls(self, plan: Any) -> dict[str, Any]:
        """The container's walls (Hertz, the wall material; grain-wall e and mu)."""
        import jkr_kernel
        from jkr_kernel.walls import box_walls

        s = plan.scene
        c = s.container
        wall = plan.type_of(wall_material(s))
        friction = grain_wall_value(plan, "friction", 0.0) if s.has("friction") else 0.0
        return {"walls": jkr_kernel.Walls(
            box_walls(c.lo, c.hi, c.walls),
            material=kernel_material(wall.material, s.pile.radius, wall.youngs_modulus,
                                     adhesive=False),
            restitution=grain_wall_value(plan, "restitution", None), friction=friction)}

    def kernel_options(self, plan: Any) -> dict[str, Any]:
        """LIGGGHTS' neighbour skin, the time-step check at the expected speed, and energy
        checks at the sample interval."""
        s = plan.scene
        return {"skin": plan.max_radius * s.numerics.skin_fraction, "v_ref": plan.timestep.speed,
                "energy_check_every": s.output.thermo_every}

    def kernel_setup_extra(self, plan: Any) -> dict[str, Any]:
        """The walls (faces, grain-wall e and mu) and the options the kernel runs with."""
        w = self.kernel_walls(plan)["walls"]
        return {"walls": {"faces": list(plan.scene.container.walls),
                          "restitution": w.restitution, "friction": w.friction},
                **self.kernel_options(plan)}

    def kernel_metrics(self, plan: Any, record: Any, sim: Any) -> dict[str, Any]:
        t = np.array([row["time_s"] for row in record.energy_rows])
        ke = np.array([row["kinetic"] for row in record.energy_rows])
        m = _metrics(plan, sim.state()["positions"], t, ke)
        e = sim.energies()
        m["energy_closure"] = abs(e["total"] - sim.history[0]["total"]) / e["scale"]
        return m


def _metrics(plan: Any, positions: np.ndarray, t: np.ndarray, ke: np.ndarray) -> dict[str, Any]:
    from ..post.pile import pile_metrics

    s = plan.scene
    return pile_metrics(positions, s.pile.radius, s.container.lo, s.container.hi,
                        s.pile.window_margin, t, ke)
