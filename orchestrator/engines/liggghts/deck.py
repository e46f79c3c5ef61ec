"""The typed values a LIGGGHTS deck is rendered from, and the helpers that build them.

This is the lower layer of deck rendering: :mod:`.render` (the Jinja side), the scene kinds
(:mod:`orchestrator.kinds`, which build their deck contexts) and the set-up helpers
(:mod:`.impact_setup`, :mod:`.horn_setup`) import it; it imports none of them.

Every context is a frozen dataclass; the templates read its fields by name (Jinja reads
attributes the way it reads dictionary keys).  Lengths are in m, times in s, speeds in m/s,
energies in J, moduli in Pa.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ...physics.gravity import unit_direction
from ...version import __version__

#: Files the deck writes, relative to the run directory.
TRAJECTORY_FILE = "trajectory.dump"
FINAL_FILE = "final.dump"
RESTART_FILE = "bed.restart"
#: Columns of the final full-precision dump.
FINAL_COLUMNS = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz",
                 "radius", "mass"]
_INT_COLUMNS = {"id", "type"}
#: Relative margin above the time-step bounds before LIGGGHTS' own check warns.
CHECK_MARGIN = 1.0 + 1e-3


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


def contact_model(effects: set[str] | frozenset[str]) -> str:
    """The ``model ... tangential ... [cohesion] [rolling_friction]`` keywords for the effects."""
    words = ["model hertz", "tangential " + ("history" if "friction" in effects else "no_history")]
    if "cohesion" in effects:
        words.append("cohesion sjkr")
    if "rolling_resistance" in effects:
        words.append("rolling_friction cdt")
    return " ".join(words)


@dataclass(frozen=True)
class Box:
    """An axis-aligned box, m."""

    lo: list[float]
    hi: list[float]


@dataclass(frozen=True)
class Wall:
    """One primitive plane wall: fix id, ``xplane``/``yplane``/``zplane``, coordinate (m), atom type."""

    id: str
    plane: str
    coord: float
    type: int


def container_walls(lo: list[float], hi: list[float], walls: list[str], wall_type: int) -> list[Wall]:
    """The plane walls of a box's solid faces (``floor``, ``ceiling``, ``x``, ``y``), in deck order:
    floor, ceiling, x lo/hi, y lo/hi."""
    out = []
    if "floor" in walls:
        out.append(Wall("wall_floor", "zplane", lo[2], wall_type))
    if "ceiling" in walls:
        out.append(Wall("wall_ceiling", "zplane", hi[2], wall_type))
    for axis in ("x", "y"):
        if axis in walls:
            k = "xy".index(axis)
            out.append(Wall(f"wall_{axis}lo", f"{axis}plane", lo[k], wall_type))
            out.append(Wall(f"wall_{axis}hi", f"{axis}plane", hi[k], wall_type))
    return out


@dataclass(frozen=True)
class DumpSpec:
    """A ``dump custom``: steps between frames, file, columns and the ``dump_modify format``."""

    every: int
    file: str
    columns: list[str]
    format: str


def dump_spec(every: int, file: str, columns: list[str], digits: int) -> DumpSpec:
    """A dump of ``columns`` every ``every`` steps with ``digits`` significant digits."""
    return DumpSpec(every, file, list(columns), dump_format(columns, digits))


@dataclass(frozen=True)
class TypeRow:
    """One atom type's elastic constants as rendered (Young's modulus softened), Pa."""

    index: int
    name: str
    youngs_modulus: float
    poisson_ratio: float


@dataclass(frozen=True)
class GravityRow:
    """Gravity as rendered: magnitude (m/s^2) and unit direction."""

    magnitude: float
    direction: list[float]


@dataclass(frozen=True)
class DeckContext:
    """What every deck is rendered from (``base.deck.j2``); kinds extend it with their own fields."""

    orchestrator_version: str
    scene: Any
    case_id: str
    effects: frozenset[str]
    hard_particles: bool
    soft_particles: bool
    types: list[TypeRow]
    ntypes: int
    restitution: list[float | None]
    friction: list[float]
    rolling_friction: list[float]
    cohesion_energy_density: list[float]
    contact_model: str
    dt: float
    gravity: GravityRow
    check_every: int
    check_hertz_fraction: float
    check_rayleigh_fraction: float
    thermo_every: int
    thermo_extra: list[str]
    dump: DumpSpec | None
    final: DumpSpec
    skin: float
    walls: list[Wall]
    boundary: str = "f f f"
    #: ``processors`` keywords (None: LIGGGHTS' own split).
    processors: str | None = None
    #: Steps of the whole run where known (0: not known before it runs).
    max_steps: int = 0

    def template_values(self) -> dict[str, Any]:
        """The fields as template variables (one level deep: nested values stay typed)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def pair_matrix(plan: Any, param: str, default: float | None) -> list[float]:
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


def common_fields(plan: Any, case_id: str) -> dict[str, Any]:
    """The :class:`DeckContext` fields of a plan, as keyword arguments (a kind's context
    class adds its own and may replace ``walls``, ``boundary``, ``dump``, ``thermo_extra``)."""
    s = plan.scene
    effects = frozenset(s.effects)
    out = s.output
    dump = None
    if out.dump_every is not None:
        dump = dump_spec(out.dump_every, TRAJECTORY_FILE, out.columns, out.precision)
    n = len(plan.types)
    return dict(
        orchestrator_version=__version__, scene=s, case_id=case_id, effects=effects,
        hard_particles=plan.hard_particles, soft_particles=plan.soft_particles,
        types=[TypeRow(t.index, t.name, t.youngs_modulus, t.material.poisson_ratio)
               for t in plan.types],
        ntypes=n,
        restitution=pair_matrix(plan, "restitution", None),
        friction=pair_matrix(plan, "friction", 0.0) if "friction" in effects else [0.0] * n**2,
        rolling_friction=pair_matrix(plan, "rolling_friction", 0.0),
        cohesion_energy_density=pair_matrix(plan, "cohesion_energy_density", 0.0),
        contact_model=contact_model(effects),
        dt=plan.timestep.dt,
        gravity=GravityRow(s.gravity.magnitude, unit_direction(s.gravity.direction)),
        check_every=out.thermo_every,
        # LIGGGHTS warns when dt exceeds these fractions of its Rayleigh and Hertz times (in
        # that order of arguments); the small margin keeps a dt chosen exactly at the bound
        # from warning on rounding alone.  Its "hertz time" uses the full particle mass with
        # R = r/2, i.e. 4^(1/5) = 1.32x eq. 1, so our bound on dt/tau becomes f_H / 4^(1/5).
        check_hertz_fraction=s.time.hertz_fraction / 4.0**0.2 * CHECK_MARGIN,
        check_rayleigh_fraction=s.time.rayleigh_fraction * CHECK_MARGIN,
        thermo_every=out.thermo_every,
        thermo_extra=[],
        dump=dump,
        final=dump_spec(1, FINAL_FILE, FINAL_COLUMNS, 17),
        skin=plan.max_radius * s.numerics.skin_fraction,
        walls=[],
    )


def run_schedule(min_time: float, max_time: float, check_every: int, dt: float) -> dict[str, int]:
    """Steps of a run that checks a stop criterion: ``min_steps`` first, then at most
    ``max_checks`` checks every ``check_every_steps``; ``max_steps`` in all (times in s)."""
    min_steps = max(1, math.ceil(min_time / dt))
    max_checks = max(1, math.ceil((max_time - min_time) / (check_every * dt)))
    return {"min_steps": min_steps, "check_every_steps": check_every, "max_checks": max_checks,
            "max_steps": min_steps + max_checks * check_every}


__all__ = ["Box", "CHECK_MARGIN", "DeckContext", "DumpSpec", "FINAL_COLUMNS", "FINAL_FILE",
           "GravityRow", "RESTART_FILE", "TRAJECTORY_FILE", "TypeRow", "Wall", "common_fields",
           "container_walls", "contact_model", "distinct_primes", "dump_format", "dump_spec",
           "num", "pair_matrix", "run_schedule", "vec"]
