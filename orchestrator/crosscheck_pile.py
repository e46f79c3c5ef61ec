"""The cross-check's small settled pile (issue 7): the same grains settle on both engines.

N identical quartz-like grains (softened, E_sim = softening x E) start at rest on a jittered
simple-cubic lattice in a box with a floor and four side walls (steel, softened by the same
factor) and settle under gravity for a fixed time. Both engines get the same initial positions,
the same dt, the same grain-grain and grain-wall e and mu (no rolling resistance, no cohesion):

* LIGGGHTS reads the grains from a LAMMPS data file (``datafile.data_file_text``) in a deck
  (``templates/pile.deck.j2``) built from the shared deck context of a ``bed`` plan, so the
  materials, the contact model (``hertz`` + ``tangential history``), walls, gravity and dt are
  rendered by the same code as every other deck;
* the JKR kernel runs in Hertz mode (LIGGGHTS' damping form) with its plane walls
  (``jkr_kernel.walls``: the same contact law, Coulomb wall friction).

Compared (settling is chaotic: the engines cannot agree grain by grain, only statistically):
the bulk porosity and mean coordination number of the bed analysis (``post.bed.bed_metrics``:
exact sphere-box porosity in a window two diameters from walls, floor and surface; contacts by
cKDTree), the wall-free coordination of all grains, and the kinetic-energy decay (the time KE
falls below 1e-3 and 1e-4 of its peak, interpolated in log KE between samples).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

#: Files of a LIGGGHTS pile run.
DATA_FILE = "pile.data"
DECK_FILE = "in.deck"


@dataclass(frozen=True)
class PileSpec:
    """A pile set-up; SI units.

    Parameters
    ----------
    count : int
        Grains (<= 1000 for the cross-check).
    box_diameters : int
        Floor edge L in grain diameters (L x L); the lattice has box_diameters - 1 sites a row.
    radius : float [m]
    material, wall_material : str
        Scene-language material names (``materials.toml``).
    softening : float
        E_sim / E for grains and walls (1e-4: quartz 9.55 MPa, steel 20 MPa).
    restitution, friction : float
        Grain-grain e and mu.
    wall_restitution, wall_friction : float
        Grain-wall e_w and mu_w.
    duration : float [s]
        Simulated time.
    jitter : float
        Lattice jitter: uniform in +-jitter d per coordinate.
    sample_every : int
        Steps between kinetic-energy samples (LIGGGHTS' thermo interval).
    window_margin : float
        Distance of the porosity window from the side walls, the floor and the free surface,
        in grain diameters (1: a 300-grain pile keeps 4 d x 4 d x 4.4 d, ~60 grains' volume;
        the bed analysis' 2 d would leave ~20 grains and a noisier porosity).
    seed : int
        Seed of the jitter.
    """

    count: int = 300
    box_diameters: int = 6
    radius: float = 1.0e-3
    material: str = "quartz"
    wall_material: str = "steel"
    softening: float = 1.0e-4
    restitution: float = 0.5
    friction: float = 0.5
    wall_restitution: float = 0.6
    wall_friction: float = 0.3
    duration: float = 0.4
    jitter: float = 0.08
    sample_every: int = 200
    window_margin: float = 1.0
    seed: int = 1

    @property
    def box_lo(self) -> list[float]:
        """Box corner, m."""
        return [0.0, 0.0, 0.0]

    @property
    def box_hi(self) -> list[float]:
        """Opposite corner, m (z: one diameter above the lattice top)."""
        length = self.box_diameters * 2.0 * self.radius
        return [length, length, self.lattice_top + 2.0 * self.radius]

    @property
    def per_row(self) -> int:
        """Lattice sites along x and y."""
        return self.box_diameters - 1

    @property
    def spacing(self) -> float:
        """Lattice spacing a = L / (sites per row), m (1.2 d for the default box)."""
        return self.box_diameters * 2.0 * self.radius / self.per_row

    @property
    def lattice_top(self) -> float:
        """Height of the highest lattice site, m."""
        layers = math.ceil(self.count / self.per_row**2)
        return (layers - 0.5) * self.spacing

    @property
    def walls(self) -> list[str]:
        """The box faces that are walls (scene language)."""
        return ["floor", "x", "y"]

    def __post_init__(self) -> None:
        if not (1 <= self.count <= 1000):
            raise ValueError(f"PileSpec.count = {self.count}: the cross-check pile has 1..1000 grains")
        if self.box_diameters < 3:
            raise ValueError(f"PileSpec.box_diameters = {self.box_diameters}: needs >= 3")
        gap = self.spacing - 2.0 * self.radius
        if not (0.0 <= self.jitter and 2.0 * self.jitter * 2.0 * self.radius < gap):
            raise ValueError(f"PileSpec.jitter = {self.jitter}: 2 x jitter x d must stay below "
                             f"the lattice gap {gap:.3g} m so that no grains overlap")


def initial_positions(spec: PileSpec) -> np.ndarray:
    """Grain centres (N, 3) [m]: lattice sites ((i + 1/2) a, (j + 1/2) a, (k + 1/2) a), filled
    layer by layer from the floor, each moved by a uniform jitter in +-jitter d (seeded)."""
    rng = np.random.default_rng(spec.seed)
    m = spec.per_row
    k, rest = np.divmod(np.arange(spec.count), m * m)
    j, i = np.divmod(rest, m)
    sites = (np.column_stack([i, j, k]) + 0.5) * spec.spacing
    d = 2.0 * spec.radius
    return sites + rng.uniform(-spec.jitter * d, spec.jitter * d, size=sites.shape)


def pile_scene(spec: PileSpec) -> dict[str, Any]:
    """The pile as ``bed`` scene data: it gives both engines their materials, contact
    parameters (the grain-wall pair as a ``contact.pairs`` override), gravity and dt."""
    fall = spec.lattice_top
    g = 9.81
    return {
        "name": f"crosscheck-pile-{spec.count}-s{spec.seed}", "kind": "bed",
        "effects": ["gravity", "walls", "friction"], "seed": spec.seed,
        "grains": {"material": spec.material, "radius": spec.radius, "count": spec.count,
                   "insertion_speed": 0.0},
        "container": {"lo": spec.box_lo, "hi": spec.box_hi, "walls": spec.walls,
                      "wall_material": spec.wall_material},
        "contact": {"restitution": spec.restitution, "friction": spec.friction,
                    "softening": spec.softening,
                    "pairs": [{"between": [spec.material, spec.wall_material],
                               "restitution": spec.wall_restitution,
                               "friction": spec.wall_friction}]},
        "gravity": {"magnitude": g},
        # two grains falling from the top meet at twice the free-fall speed
        "time": {"max_relative_speed": 2.0 * math.sqrt(2.0 * g * fall)},
        "output": {"thermo_every": spec.sample_every},
    }


def pile_plan(spec: PileSpec):
    """The plan of :func:`pile_scene` (types, softened moduli, dt)."""
    from .plan import make_plan
    from .scene import load_scene

    return make_plan(load_scene(pile_scene(spec)), "liggghts")


@dataclass
class PileRun:
    """One engine's settled pile: final state, KE samples, wall time."""

    engine: str
    positions: np.ndarray
    time_s: np.ndarray
    kinetic_J: np.ndarray
    wall_time_s: float
    metrics: dict[str, Any] = field(default_factory=dict)


def steps_of(spec: PileSpec, dt: float) -> int:
    """Steps of the run: the duration rounded up to whole sample intervals."""
    n = math.ceil(spec.duration / dt)
    return spec.sample_every * math.ceil(n / spec.sample_every)


# ----------------------------------------------------------------------------- LIGGGHTS
def liggghts_deck(spec: PileSpec, plan: Any, x: np.ndarray) -> tuple[str, str]:
    """(deck text, data file text) of the pile on LIGGGHTS."""
    from .engines.liggghts.datafile import data_file_text
    from .engines.liggghts.render import _common_context, _walls, environment

    s = plan.scene
    grain = plan.type_of(spec.material)
    n = len(x)
    steps = steps_of(spec, plan.timestep.dt)
    ctx = _common_context(plan, s.name)
    ctx.update({
        "boundary": "f f fm", "processors": None,    # one rank
        "walls": _walls(s, plan.type_of(spec.wall_material).index),
        "data_file": DATA_FILE, "count": n, "grain_material": spec.material,
        "steps": steps, "max_steps": steps,
        "check_every": max(1, min(s.output.thermo_every, steps // 20)),
    })
    deck = environment().get_template("pile.deck.j2").render(**ctx)
    zeros = np.zeros((n, 3))
    data = data_file_text(np.arange(1, n + 1), np.full(n, grain.index), np.full(n, spec.radius),
                          np.full(n, grain.material.density), x, zeros, zeros, len(plan.types),
                          spec.box_lo, spec.box_hi)
    return deck, data


def run_liggghts(spec: PileSpec, plan: Any, x: np.ndarray, directory: Path,
                 timeout: float | None = None) -> PileRun:
    """Run the pile on LIGGGHTS (1 rank) in ``directory``; KE from the thermo lines."""
    from .engines.liggghts import logparse
    from .engines.liggghts.engine import run_deck
    from .engines.liggghts.profile import LiggghtsProfile
    from .engines.liggghts.render import FINAL_FILE
    from .post.dump_text import DumpReader

    directory.mkdir(parents=True, exist_ok=True)
    deck, data = liggghts_deck(spec, plan, x)
    (directory / DECK_FILE).write_text(deck)
    (directory / DATA_FILE).write_text(data)
    out, screen, log = run_deck(LiggghtsProfile(), directory, DECK_FILE, deck, timeout=timeout)
    th = logparse.parse_thermo(log or screen)
    rows = np.array(th.rows)
    col = {c: k for k, c in enumerate(th.columns)}
    t = rows[:, col["Step"]] * plan.timestep.dt
    ke = rows[:, col["ke_trans"]] + rows[:, col["ke_rot"]]
    with DumpReader(directory / FINAL_FILE, sort_by_id=True) as reader:
        fr = reader[-1]
    return PileRun("liggghts", fr.positions, t, ke, out.wall_time_s)


# ----------------------------------------------------------------------------- kernel
def kernel_simulation(spec: PileSpec, plan: Any, x: np.ndarray):
    """The pile as a :class:`jkr_kernel.Simulation` (Hertz mode, plane walls)."""
    import jkr_kernel
    from jkr_kernel.walls import box_walls

    from .physics.jkr import kernel_material

    grain, wall = plan.type_of(spec.material), plan.type_of(spec.wall_material)
    mat = kernel_material(grain.material, spec.radius, grain.youngs_modulus, adhesive=False)
    wmat = kernel_material(wall.material, spec.radius, wall.youngs_modulus, adhesive=False)
    eff = jkr_kernel.Effects.hertz(restitution=spec.restitution, friction=spec.friction)
    g = plan.scene.gravity
    return jkr_kernel.Simulation(
        x, None, None, mat, eff, dt=plan.timestep.dt, gravity=[0.0, 0.0, -g.magnitude],
        walls=jkr_kernel.Walls(box_walls(spec.box_lo, spec.box_hi, spec.walls), material=wmat,
                               restitution=spec.wall_restitution, friction=spec.wall_friction),
        v_ref=plan.timestep.speed, energy_check_every=spec.sample_every,
        skin=plan.max_radius * plan.scene.numerics.skin_fraction,   # LIGGGHTS' neighbor skin
        ids=np.arange(1, len(x) + 1))


def run_kernel(spec: PileSpec, plan: Any, x: np.ndarray) -> PileRun:
    """Run the pile on the JKR kernel; KE sampled every ``sample_every`` steps."""
    import time

    sim = kernel_simulation(spec, plan, x)
    t, ke = [0.0], [sim.energies()["kinetic"]]

    def sample(s: Any) -> bool:
        t.append(s.time)
        ke.append(s.energies()["kinetic"])
        return True

    t0 = time.perf_counter()
    sim.run(steps_of(spec, plan.timestep.dt), callback_every=spec.sample_every, callback=sample)
    wall = time.perf_counter() - t0
    e = sim.energies()
    run = PileRun("jkr", sim.state()["positions"], np.array(t), np.array(ke), wall)
    run.metrics["energy_closure"] = abs(e["total"] - sim.history[0]["total"]) / e["scale"]
    return run


# ----------------------------------------------------------------------------- analysis
def decay_time(t: np.ndarray, ke: np.ndarray, fraction: float) -> float:
    """First time after the KE peak at which KE < fraction x peak [s], interpolated in
    log KE between samples (NaN if it never does)."""
    k0 = int(np.argmax(ke))
    level = fraction * ke[k0]
    below = np.flatnonzero(ke[k0:] < level)
    if below.size == 0:
        return math.nan
    k = k0 + int(below[0])
    la, lb = math.log(ke[k - 1]), math.log(max(ke[k], 1e-300))
    return float(t[k - 1] + (t[k] - t[k - 1]) * (la - math.log(level)) / (la - lb))


def pile_window(spec: PileSpec, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The porosity window (lo, hi) [m], ``window_margin`` diameters inside the side walls, the
    floor and the free surface (``metrics.bed_height``: where the smoothed solid-fraction
    profile falls to half its bulk value), and the pile height [m]."""
    from .post import metrics

    r = np.full(len(positions), spec.radius)
    top = float(metrics.bed_height(positions, r, lo_xy=spec.box_lo[:2], hi_xy=spec.box_hi[:2]))
    margin = spec.window_margin * 2.0 * spec.radius
    lo = np.array(spec.box_lo, float) + margin
    hi = np.array(spec.box_hi, float) - margin
    hi[2] = top - margin
    return lo, hi, top - spec.box_lo[2]


def pile_metrics(spec: PileSpec, run: PileRun) -> dict[str, Any]:
    """Porosity (exact sphere-box volumes in :func:`pile_window`), coordination (grains with
    centres in the window, and all grains; contacts by cKDTree, gaps <= 1e-3 r count) and the
    KE decay of a settled pile."""
    from .post import metrics

    r = np.full(len(run.positions), spec.radius)
    lo, hi, height = pile_window(spec, run.positions)
    z = metrics.coordination_numbers(run.positions, r)
    inside = np.all((run.positions >= lo) & (run.positions <= hi), axis=1)
    out: dict[str, Any] = {
        "porosity": float(metrics.porosity_in_window(run.positions, r, lo, hi)),
        "pile_height_m": height, "window_lo_m": lo.tolist(), "window_hi_m": hi.tolist(),
        "grains_in_window": int(inside.sum()),
        "mean_coordination": float(z[inside].mean()) if inside.any() else math.nan,
        "coordination_all": float(z.mean()),
        "ke_peak_J": float(run.kinetic_J.max()),
        "t_ke_peak_s": float(run.time_s[int(np.argmax(run.kinetic_J))]),
        "t_ke_1e-3_s": decay_time(run.time_s, run.kinetic_J, 1e-3),
        "t_ke_1e-4_s": decay_time(run.time_s, run.kinetic_J, 1e-4),
        "ke_final_over_peak": float(run.kinetic_J[-1] / run.kinetic_J.max()),
        "wall_time_s": run.wall_time_s,
    }
    out.update(run.metrics)
    return out


def run_pile(spec: PileSpec, out: str | Path, engines: tuple[str, ...] = ("liggghts", "jkr"),
             timeout: float | None = None) -> dict[str, dict[str, Any]]:
    """Run one seed of the pile on the engines; metrics per engine. LIGGGHTS' files go to
    ``out/<scene name>/liggghts``."""
    plan = pile_plan(spec)
    x = initial_positions(spec)
    res: dict[str, dict[str, Any]] = {}
    for engine in engines:
        if engine == "liggghts":
            run = run_liggghts(spec, plan, x, Path(out) / plan.scene.name / "liggghts", timeout)
        elif engine == "jkr":
            run = run_kernel(spec, plan, x)
            _write_final(Path(out) / plan.scene.name / "jkr", run.positions, spec.radius)
        else:
            raise ValueError(f"engine = {engine!r}: 'liggghts' or 'jkr'")
        m = pile_metrics(spec, run)
        m["dt_s"] = plan.timestep.dt
        m["steps"] = steps_of(spec, plan.timestep.dt)
        res[engine] = m
    return res


def _write_final(directory: Path, x: np.ndarray, r: float) -> None:
    """The kernel's final grains as a full-precision dump (as the kernel engine writes it)."""
    from .engines.kernel import FINAL_FILE, _dump_text

    directory.mkdir(parents=True, exist_ok=True)
    zeros = np.zeros_like(x)
    (directory / FINAL_FILE).write_text(_dump_text(x, zeros, zeros, np.zeros(len(x), int), r))


def seeds_of(spec: PileSpec, seeds: list[int]) -> list[PileSpec]:
    """The spec once per seed."""
    return [replace(spec, seed=s) for s in seeds]
