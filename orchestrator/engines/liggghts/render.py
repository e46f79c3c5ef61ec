"""Rendering LIGGGHTS decks from Jinja templates (what to run).

Follows signac-flow's use of Jinja: a base deck with blocks that scene decks extend, values
formatted by filters (``num`` keeps full float precision), ``StrictUndefined`` so a missing
value is an error, and a guard that refuses impossible combinations before rendering.
"""
from __future__ import annotations

import importlib.util
import math
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import jinja2
import numpy as np

from ... import __version__
from ...errors import ImpossibleCombinationError
from ...plan import Plan
from . import deck_guard
from ...scene.model import (KERNEL_EFFECTS, AggregateScene, BedScene, DropScene, HornScene,
                           ImpactScene,
                           PairScene, ProjectileScene)

#: Files the deck writes, relative to the run directory.
TRAJECTORY_FILE = "trajectory.dump"
FINAL_FILE = "final.dump"
RESTART_FILE = "bed.restart"
#: Columns of the final full-precision dump.
FINAL_COLUMNS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz",
                 "radius", "mass"]
_INT_COLUMNS = {"id", "type"}
#: Largest solid fraction at which insert/pack can place grains in the pour region.
MAX_POUR_FRACTION = 0.2
#: Relative margin above the time-step bounds before LIGGGHTS' own check warns.
CHECK_MARGIN = 1.0 + 1e-3


def templates_dir() -> Path:
    """The deck templates: ``$ORCHESTRATOR_TEMPLATES`` if set, else the installed package data
    ``orchestrator.templates`` (the repository's ``templates/``, mapped by ``setup.py``; an
    editable install maps it to the checkout), else ``templates/`` of an uninstalled checkout."""
    env = os.environ.get("ORCHESTRATOR_TEMPLATES")
    if env:
        return Path(env)
    spec = importlib.util.find_spec("orchestrator.templates")
    if spec is not None and spec.submodule_search_locations:
        return Path(next(iter(spec.submodule_search_locations)))
    return Path(__file__).resolve().parents[3] / "templates"


def num(value: Any) -> str:
    """Format a number for the deck with full precision (shortest exact round trip)."""
    if isinstance(value, bool):
        raise TypeError(f"refusing to render a boolean {value!r} as a number")
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"refusing to render a non-finite number {x!r} into a deck")
    return repr(x)


def vec(values: Any) -> str:
    """Space-separated numbers, each through :func:`num`."""
    return " ".join(num(v) for v in values)


def refuse(message: str) -> None:
    """Template-side guard: raise from inside a template."""
    raise ImpossibleCombinationError([("<template>", None, message)])


@lru_cache(maxsize=4)
def _environment(folder: str) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(folder),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=False,
        lstrip_blocks=False,
        autoescape=False,
    )
    env.filters["num"] = num
    env.filters["vec"] = vec
    env.globals["refuse"] = refuse
    return deck_guard.harden(env)


def environment() -> jinja2.Environment:
    """The Jinja environment for decks (built once per templates folder; Jinja re-reads a
    template whose file changed)."""
    return _environment(str(templates_dir()))


def dump_format(columns: list[str], digits: int) -> str:
    """A ``dump_modify format`` line: integers for id/type, ``%.<digits>g`` otherwise."""
    return " ".join("%d" if c in _INT_COLUMNS else f"%.{digits}g" for c in columns)


def distinct_primes(seed: int, count: int) -> list[int]:
    """``count`` distinct primes above 10000, chosen reproducibly from ``seed``
    (LIGGGHTS wants every insertion-related seed to be a distinct prime > 10000)."""
    limit = 200_000
    sieve = np.ones(limit, dtype=bool)
    sieve[:2] = False
    for p in range(2, int(limit**0.5) + 1):
        if sieve[p]:
            sieve[p * p::p] = False
    primes = np.flatnonzero(sieve)
    primes = primes[primes > 10000]
    rng = np.random.default_rng(seed)
    return [int(p) for p in rng.choice(primes, size=count, replace=False)]


def _pair_matrix(plan: Plan, param: str, default: float | None) -> list[float]:
    """An ntypes x ntypes matrix (row-major) of a contact parameter with per-pair overrides."""
    names = [t.name for t in plan.types]
    n = len(names)
    base = getattr(plan.scene.contact, param)
    base = default if base is None else base
    m = [[base] * n for _ in range(n)]
    for pc in plan.scene.contact.pairs:
        v = getattr(pc, param)
        if v is None or pc.between[0] not in names or pc.between[1] not in names:
            continue
        i, j = names.index(pc.between[0]), names.index(pc.between[1])
        m[i][j] = m[j][i] = v
    return [x for row in m for x in row]


def contact_model(effects: set[str]) -> str:
    """The ``model ... tangential ... [cohesion] [rolling_friction]`` keywords for the effects."""
    words = ["model hertz", "tangential " + ("history" if "friction" in effects else "no_history")]
    if "cohesion" in effects:
        words.append("cohesion sjkr")
    if "rolling_resistance" in effects:
        words.append("rolling_friction cdt")
    return " ".join(words)


@dataclass(frozen=True)
class Deck:
    """A rendered deck and the values the engine needs to read its results."""

    text: str
    template: str
    context: dict[str, Any]
    #: Other input files the deck reads, name -> text (e.g. the bed's data file).
    files: dict[str, str] = field(default_factory=dict)


def guard(plan: Plan, np_ranks: int = 1) -> None:
    """Refuse combinations LIGGGHTS cannot run or that cannot mean what the scene says."""
    s = plan.scene
    probs: list[tuple[str, object, str]] = []
    kernel_only = sorted(KERNEL_EFFECTS & set(s.effects))
    if kernel_only or isinstance(s, AggregateScene):
        probs.append(("engine", "liggghts", f"LIGGGHTS has no JKR adhesion with rolling, sliding and "
                      f"twisting resistance ({kernel_only or 'dust aggregates'}): run this scene on the "
                      "JKR kernel (engine 'jkr', the default for it)"))
        raise ImpossibleCombinationError(probs, f"'{s.name}'")
    if "rolling_resistance" in s.effects and "friction" not in s.effects:
        probs.append(("effects", s.effects, "LIGGGHTS' rolling_friction cdt acts through the "
                      "tangential history model: 'rolling_resistance' needs 'friction'"))
    if np_ranks > plan.grain_count:
        probs.append(("--np", np_ranks, f"more MPI ranks than grains ({plan.grain_count})"))
    if isinstance(s, BedScene):
        pour = pour_region(s)
        vol = math.prod(b - a for a, b in zip(pour["lo"], pour["hi"]))
        fraction = plan.grain_count * s.grains.mean_volume / vol if vol > 0 else math.inf
        if fraction > MAX_POUR_FRACTION:
            need = s.container.size[2] * fraction / MAX_POUR_FRACTION
            probs.append(("container.hi[2]", s.container.hi[2],
                          f"pouring {plan.grain_count} grains needs a solid fraction of {fraction:.2f} "
                          f"in the pour region (LIGGGHTS' insert/pack manages <= {MAX_POUR_FRACTION}); "
                          f"make the box at least {need:.4g} m tall or pour fewer grains"))
    if probs:
        raise ImpossibleCombinationError(probs, f"'{s.name}'")


def pour_region(scene: BedScene) -> dict[str, list[float]]:
    """The box grains are inserted into: the container, inset by one largest radius, m."""
    rmax = max(scene.grains.radii)
    lo = [a + rmax for a in scene.container.lo]
    hi = [b - rmax for b in scene.container.hi]
    lo[2] = scene.container.lo[2] + 2.0 * rmax
    return {"lo": lo, "hi": hi}


def _walls(scene: BedScene, wall_type: int) -> list[dict[str, Any]]:
    c = scene.container
    out = []
    if "floor" in c.walls:
        out.append({"id": "wall_floor", "plane": "zplane", "coord": c.lo[2], "type": wall_type})
    if "ceiling" in c.walls:
        out.append({"id": "wall_ceiling", "plane": "zplane", "coord": c.hi[2], "type": wall_type})
    for axis in ("x", "y"):
        if axis in c.walls:
            k = "xy".index(axis)
            out.append({"id": f"wall_{axis}lo", "plane": f"{axis}plane", "coord": c.lo[k], "type": wall_type})
            out.append({"id": f"wall_{axis}hi", "plane": f"{axis}plane", "coord": c.hi[k], "type": wall_type})
    return out


def _common_context(plan: Plan, case_id: str) -> dict[str, Any]:
    s = plan.scene
    effects = set(s.effects)
    g = s.gravity
    norm = math.sqrt(sum(c * c for c in g.direction))
    out = s.output
    dump = None
    if out.dump_every is not None:
        dump = {"every": out.dump_every, "file": TRAJECTORY_FILE, "columns": out.columns,
                "format": dump_format(out.columns, out.precision)}
    return {
        "orchestrator_version": __version__,
        "scene": s,
        "case_id": case_id,
        "effects": effects,
        "hard_particles": plan.hard_particles,
        "soft_particles": plan.soft_particles,
        "types": [{"index": t.index, "name": t.name, "youngs_modulus": t.youngs_modulus,
                   "poisson_ratio": t.material.poisson_ratio} for t in plan.types],
        "ntypes": len(plan.types),
        "restitution": _pair_matrix(plan, "restitution", None),
        "friction": _pair_matrix(plan, "friction", 0.0) if "friction" in effects
        else [0.0] * len(plan.types) ** 2,
        "rolling_friction": _pair_matrix(plan, "rolling_friction", 0.0),
        "cohesion_energy_density": _pair_matrix(plan, "cohesion_energy_density", 0.0),
        "contact_model": contact_model(effects),
        "dt": plan.timestep.dt,
        "gravity": {"magnitude": g.magnitude, "direction": [c / norm for c in g.direction]},
        "check_every": out.thermo_every,
        # LIGGGHTS warns when dt exceeds these fractions of its Rayleigh and Hertz times (in
        # that order of arguments); the small margin keeps a dt chosen exactly at the bound
        # from warning on rounding alone.  Its "hertz time" uses the full particle mass with
        # R = r/2, i.e. 4^(1/5) = 1.32x eq. 1, so our bound on dt/tau becomes f_H / 4^(1/5).
        "check_hertz_fraction": plan.scene.time.hertz_fraction / 4.0**0.2 * CHECK_MARGIN,
        "check_rayleigh_fraction": plan.scene.time.rayleigh_fraction * CHECK_MARGIN,
        "thermo_every": out.thermo_every,
        "thermo_extra": [],
        "dump": dump,
        "final": {"file": FINAL_FILE, "columns": FINAL_COLUMNS,
                  "format": dump_format(FINAL_COLUMNS, 17)},
        "skin": plan.max_radius * s.numerics.skin_fraction,
        "walls": [],
    }


def bed_context(plan: Plan, case_id: str) -> dict[str, Any]:
    """Template values for a bed scene."""
    s = plan.scene
    assert isinstance(s, BedScene)
    ctx = _common_context(plan, case_id)
    c = s.container
    wall_name = c.wall_material or s.grains.material
    ctx["walls"] = _walls(s, plan.type_of(wall_name).index)
    ctx["boundary"] = c.boundary
    grain = plan.type_of(s.grains.material)
    seeds = distinct_primes(s.seed, len(s.grains.radii) + 2)
    ctx.update({
        "box": {"lo": c.lo, "hi": c.hi},
        "count": plan.grain_count,
        "grain_material": s.grains.material,
        "size_classes": [{"radius": r, "fraction": f, "density": grain.material.density, "seed": sd}
                         for r, f, sd in zip(s.grains.radii, s.grains.fractions, seeds)],
        "distribution_seed": seeds[-2],
        "insertion_seed": seeds[-1],
        "pour": pour_region(s),
        "insertion_speed": s.grains.insertion_speed,
        "restart_file": RESTART_FILE,
        **settle_schedule(plan),
    })
    return ctx


def settle_schedule(plan: Plan) -> dict[str, Any]:
    """Steps of the settling loop and the kinetic-energy threshold per grain (J)."""
    s = plan.scene
    assert isinstance(s, BedScene)
    dt = plan.timestep.dt
    st = s.settle
    threshold = st.ke_threshold
    if threshold is None:
        # default: 1e-4 of m g d for the mean grain (documented in the scene model)
        r3 = s.grains.mean_volume * 3.0 / (4.0 * math.pi)
        d = 2.0 * r3 ** (1.0 / 3.0)
        m = plan.type_of(s.grains.material).material.density * s.grains.mean_volume
        threshold = 1e-4 * m * s.gravity.magnitude * d
    min_steps = max(1, math.ceil(st.min_time / dt))
    max_checks = max(1, math.ceil((st.max_time - st.min_time) / (st.check_every * dt)))
    return {"ke_threshold": threshold, "min_steps": min_steps, "check_every_steps": st.check_every,
            "max_checks": max_checks, "max_steps": min_steps + max_checks * st.check_every}


def pair_context(plan: Plan, case_id: str) -> dict[str, Any]:
    """Template values for a two-grain collision."""
    s = plan.scene
    assert isinstance(s, PairScene)
    p = s.pair
    ctx = _common_context(plan, case_id)
    r1, r2 = p.radius, p.radius2
    contact = r1 + r2
    x2 = contact * (1.0 + p.gap)
    half = 4.0 * max(contact, x2)
    t1, t2 = plan.type_of(p.material), plan.type_of(p.material2)
    approach = (x2 - math.sqrt(max(contact**2 - p.impact_parameter**2, 0.0))) / p.speed
    duration = approach + p.duration_contact_times * plan.timestep.tau_hertz
    steps = math.ceil(duration / plan.timestep.dt)
    ctx.update({
        "box": {"lo": [-half, -half, -half], "hi": [half, half, half]},
        "boundary": "m m m",
        "grain1": {"type": t1.index, "radius": r1, "density": t1.material.density,
                   "position": [0.0, 0.0, 0.0]},
        "grain2": {"type": t2.index, "radius": r2, "density": t2.material.density,
                   "position": [x2, p.impact_parameter, 0.0], "velocity": [-p.speed, 0.0, 0.0]},
        "steps": steps,
        "max_steps": steps,
    })
    return ctx


def drop_context(plan: Plan, case_id: str) -> dict[str, Any]:
    """Template values for a grain dropped onto the floor."""
    s = plan.scene
    assert isinstance(s, DropScene)
    d = s.drop
    ctx = _common_context(plan, case_id)
    z0 = d.radius * (1.0 + d.gap)
    half = 4.0 * d.radius
    g = plan.type_of(d.material)
    from ...physics.contact_time import wall_hertz_contact_time

    w = plan.type_of(d.wall)
    tau_w = wall_hertz_contact_time(d.radius, g.material.density, g.youngs_modulus,
                                    g.material.poisson_ratio, w.youngs_modulus,
                                    w.material.poisson_ratio, d.speed)
    steps = math.ceil((d.gap * d.radius / d.speed + d.duration_contact_times * tau_w) / plan.timestep.dt)
    ctx.update({
        "box": {"lo": [-half, -half, 0.0], "hi": [half, half, z0 + half]},
        "boundary": "f f fm",
        "walls": [{"id": "wall_floor", "plane": "zplane", "coord": 0.0, "type": w.index}],
        "grain": {"type": g.index, "radius": d.radius, "density": g.material.density,
                  "position": [0.0, 0.0, z0], "speed": d.speed},
        "steps": steps, "max_steps": steps, "tau_wall": tau_w,
    })
    return ctx


def render_deck(plan: Plan, case_id: str, np_ranks: int = 1) -> Deck:
    """Guard and render the deck of a plan."""
    guard(plan, np_ranks)
    s = plan.scene
    files: dict[str, str] = {}
    if isinstance(s, BedScene):
        template, ctx = "bed.deck.j2", bed_context(plan, case_id)
    elif isinstance(s, PairScene):
        template, ctx = "pair.deck.j2", pair_context(plan, case_id)
    elif isinstance(s, ProjectileScene):
        from .impact_setup import impact_context

        template = "impact.deck.j2" if isinstance(s, ImpactScene) else "penetration.deck.j2"
        ctx, files = impact_context(plan, case_id, _common_context(plan, case_id))
    elif isinstance(s, DropScene):
        template, ctx = "drop.deck.j2", drop_context(plan, case_id)
    elif isinstance(s, HornScene):
        from .horn_setup import horn_context

        template = "horn.deck.j2"
        ctx, files = horn_context(plan, case_id, _common_context(plan, case_id))
    else:  # pragma: no cover - the scene union is closed
        raise ImpossibleCombinationError([("kind", s.kind, "no LIGGGHTS deck for this kind")])
    # a settled bed fills the bottom of its box: splitting z would leave ranks idle
    ctx["processors"] = "* * 1" if np_ranks > 1 and isinstance(s, (BedScene, ProjectileScene)) \
        else None
    if ctx.get("max_steps"):  # short runs: let LIGGGHTS' time-step check look >= ~20 times
        ctx["check_every"] = max(1, min(s.output.thermo_every, int(ctx["max_steps"]) // 20))
    text = deck_guard.check_deck(environment().get_template(template).render(**ctx))
    return Deck(text=text, template=template, context=ctx, files=files)
