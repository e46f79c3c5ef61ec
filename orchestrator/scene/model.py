"""The scene model: what to simulate, as validated, engine-free data.

A scene is a TOML document (or the equivalent Python objects).  Every length is in metres,
every time in seconds, every speed in m/s, every modulus in Pa and every energy in J.  The scene
lists the *effects* it calls for; nothing else is rendered or computed (see
:mod:`orchestrator.physics.effects`).

Scene kinds
-----------
``bed``
    Pour grains into a box under gravity and let them settle until the kinetic energy per grain
    falls below a threshold; save the settled bed for later scenes.
``pair``
    Two grains on a collision course (head-on or oblique), no container; used for contact-law
    checks and the cross-check between engines.
``impact``
    A projectile fired into a bed settled by a ``bed`` scene (run first, or reused); the run
    stops when the grains' kinetic energy has decayed (the crater has stopped growing).
``penetration``
    A large sphere pushed at low speed into a settled bed; its depth, speed and contact force
    are recorded to fit the granular drag law.
``horn``
    Grains laid on the floor of the sampler horn (an STL mesh) are launched upward with the
    Housen & Holsapple ejecta law in microgravity; the metric is the mass reaching the catcher.
``drop``
    One grain bouncing on a plane wall (wall restitution and contact time).
``aggregate``
    Two BPCA or BCCA dust aggregates of JKR grains collide (the JKR kernel's regime).
``pile``
    Grains at rest on a jittered lattice in a box settle under gravity for a fixed time; both
    engines run it from the same initial positions (the engines' cross-check).
"""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, field_validator, model_validator

from .materials import Material
from .safe import SafeName, SafeOverride, SafeRelPath, SafeText, check_magnitude

#: Effects a scene may call for.  Each one turns on exactly the deck commands (or kernel code)
#: that implement it; see :mod:`orchestrator.physics.effects` for what each one renders.
EFFECTS: dict[str, str] = {
    "gravity": "uniform gravitational acceleration (scene.gravity)",
    "walls": "plane walls of the container (scene.container.walls)",
    "friction": "Coulomb friction with tangential history (contact.friction)",
    "rolling_resistance": "rolling friction, LIGGGHTS 'cdt' model (contact.rolling_friction)",
    "cohesion": "simplified JKR cohesion, LIGGGHTS 'sjkr' (contact.cohesion_energy_density)",
    "adhesion": "JKR adhesion of the Wada et al. (2007) model (material surface_energy; JKR kernel)",
    "sliding": "JKR sliding spring with its critical displacement (JKR kernel)",
    "rolling": "JKR rolling spring with critical displacement xi_crit (JKR kernel)",
    "twisting": "JKR twisting spring with its critical angle (JKR kernel)",
    "normal_damping": "viscous normal dashpot, damping ratio contact.normal_damping (JKR kernel)",
}

#: Effects only the JKR kernel implements.
KERNEL_EFFECTS = frozenset({"adhesion", "sliding", "rolling", "twisting", "normal_damping"})

EffectName = Literal["gravity", "walls", "friction", "rolling_resistance", "cohesion", "adhesion",
                     "sliding", "rolling", "twisting", "normal_damping"]
Vector3 = Annotated[list[float], Field(min_length=3, max_length=3)]
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


class _Strict(BaseModel):
    """Base for scene sections: unknown keys are errors, types are not coerced from strings."""

    model_config = ConfigDict(extra="forbid", strict=True, validate_default=True,
                              allow_inf_nan=False)

    @field_validator("*", mode="after")
    @classmethod
    def _physical_magnitude(cls, v: object) -> object:
        return check_magnitude(v)


class SizeClass(_Strict):
    """One radius class of a discrete size distribution."""

    radius: float = Field(gt=0, description="grain radius, m")
    fraction: float = Field(gt=0, le=1, description="number fraction of grains in this class")


class Grains(_Strict):
    """The grains of a bed: material, radius (or a discrete distribution) and how many."""

    material: SafeName
    radius: float | None = Field(default=None, gt=0, description="monodisperse radius, m")
    distribution: list[SizeClass] | None = Field(default=None, min_length=1)
    count: int | None = Field(default=None, gt=0, description="number of grains")
    fill_height: float | None = Field(
        default=None, gt=0, description="target settled bed height, m (alternative to count)")
    packing_guess: float = Field(
        default=0.6, gt=0.3, lt=0.75,
        description="solid fraction assumed to turn fill_height into a count")
    insertion_speed: float = Field(
        default=0.5, ge=0, description="initial downward speed of inserted grains, m/s")

    @model_validator(mode="after")
    def _one_size_one_amount(self) -> "Grains":
        if (self.radius is None) == (self.distribution is None):
            raise ValueError("give exactly one of grains.radius or grains.distribution")
        if (self.count is None) == (self.fill_height is None):
            raise ValueError("give exactly one of grains.count or grains.fill_height")
        if self.distribution is not None:
            total = sum(c.fraction for c in self.distribution)
            if not math.isclose(total, 1.0, rel_tol=0, abs_tol=1e-9):
                raise ValueError(f"grains.distribution fractions sum to {total:.12g}, not 1")
        return self

    @property
    def radii(self) -> list[float]:
        """Radii of all size classes, m."""
        if self.distribution is not None:
            return [c.radius for c in self.distribution]
        return [float(self.radius)]  # type: ignore[arg-type]

    @property
    def fractions(self) -> list[float]:
        """Number fractions matching :attr:`radii`."""
        if self.distribution is not None:
            return [c.fraction for c in self.distribution]
        return [1.0]

    @property
    def mean_volume(self) -> float:
        """Number-weighted mean grain volume, m^3."""
        return sum(f * 4.0 / 3.0 * math.pi * r**3 for r, f in zip(self.radii, self.fractions))


class Container(_Strict):
    """An axis-aligned box, m.  ``walls`` lists which of its faces are solid walls."""

    lo: Vector3
    hi: Vector3
    walls: list[Literal["floor", "ceiling", "x", "y"]] = Field(
        default_factory=lambda: ["floor", "x", "y"])
    wall_material: SafeName | None = Field(
        default=None, description="material of the walls (default: the grain material)")

    @model_validator(mode="after")
    def _positive_extent(self) -> "Container":
        for axis, (a, b) in zip("xyz", zip(self.lo, self.hi)):
            if not b > a:
                raise ValueError(f"container.hi[{axis}] = {b!r} must exceed container.lo[{axis}] = {a!r}")
        return self

    @property
    def size(self) -> tuple[float, float, float]:
        """Edge lengths (Lx, Ly, Lz), m."""
        return tuple(b - a for a, b in zip(self.lo, self.hi))  # type: ignore[return-value]

    @property
    def periodic(self) -> tuple[bool, bool, bool]:
        """Periodic axes: x and y without side walls; z never (floor, or an open top)."""
        return ("x" not in self.walls, "y" not in self.walls, False)

    @property
    def boundary(self) -> str:
        """LAMMPS ``boundary`` flags: ``p`` periodic, ``f`` walled, ``fm`` an open top."""
        px, py, _ = self.periodic
        return " ".join(["p" if px else "f", "p" if py else "f",
                         "f" if "ceiling" in self.walls else "fm"])


class PairContact(_Strict):
    """Contact parameters for one pair of materials, overriding the scene-wide ones."""

    between: Annotated[list[SafeName], Field(min_length=2, max_length=2)]
    restitution: float | None = Field(default=None, gt=0, le=1)
    friction: float | None = Field(default=None, ge=0)
    rolling_friction: float | None = Field(default=None, ge=0)
    cohesion_energy_density: float | None = Field(default=None, ge=0)


class Contact(_Strict):
    """The contact law and its parameters (scene-wide; ``pairs`` overrides per material pair)."""

    model: Literal["hertz", "jkr"] = "hertz"
    restitution: float | None = Field(default=None, gt=0, le=1,
                                      description="normal coefficient of restitution e (Hertz)")
    friction: float | None = Field(default=None, ge=0, description="Coulomb friction mu")
    rolling_friction: float | None = Field(default=None, ge=0, description="rolling friction mu_r")
    cohesion_energy_density: float | None = Field(
        default=None, ge=0, description="sjkr cohesion energy density, J/m^3")
    normal_damping: float | None = Field(
        default=None, ge=0, description="JKR normal dashpot damping ratio zeta (dimensionless)")
    breaking: Literal["displacement", "load"] = Field(
        default="displacement",
        description="where a stretched JKR contact breaks (effect 'adhesion' only): "
                    "'displacement' at -delta_c, the end of the stable branch (Wada et al. 2007); "
                    "'load' at the maximum tensile force F_c, stretch 4^(-2/3) delta_0, as LAMMPS' "
                    "GRANULAR jkr (docs/physics.md §5)")
    softening: float = Field(
        default=1.0, gt=0, le=1,
        description="E_sim / E_real: Young's moduli are multiplied by this to buy a larger dt")
    pairs: list[PairContact] = Field(default_factory=list)


class Gravity(_Strict):
    """Uniform gravity: magnitude (m/s^2) and direction (normalised on use, once, by
    :func:`orchestrator.physics.gravity.unit_direction`)."""

    magnitude: float = Field(default=9.81, gt=0, description="m/s^2")
    direction: Vector3 = Field(default_factory=lambda: [0.0, 0.0, -1.0])

    @field_validator("direction")
    @classmethod
    def _nonzero(cls, v: list[float]) -> list[float]:
        if math.fsum(c * c for c in v) == 0.0:
            raise ValueError("gravity.direction must not be the zero vector")
        return v


class TimeControl(_Strict):
    """How the time step is chosen.

    By default ``dt = min(hertz_fraction * tau_Hertz, rayleigh_fraction * t_Rayleigh)``
    (docs/physics.md eq. 1 and the Rayleigh time).  A user ``dt`` above ``hertz_fraction * tau_Hertz``
    is refused unless ``allow_large_dt`` is true.
    """

    dt: float | None = Field(default=None, gt=0, description="time step, s (default: from physics)")
    hertz_fraction: float = Field(default=0.05, gt=0, le=0.5,
                                  description="dt bound as a fraction of the Hertz contact time")
    rayleigh_fraction: float = Field(default=0.1, gt=0, le=1.0,
                                     description="default dt cap as a fraction of the Rayleigh time")
    allow_large_dt: bool = False
    max_relative_speed: float | None = Field(
        default=None, gt=0, description="largest expected relative speed, m/s (default: estimated)")


class Settle(_Strict):
    """Settling criterion of a bed: stop when kinetic energy per grain < threshold."""

    ke_threshold: float | None = Field(
        default=None, gt=0,
        description="kinetic energy per grain, J (default: 1e-4 m g d of the mean grain)")
    check_every: int = Field(default=1000, gt=0, description="steps between checks")
    min_time: float = Field(default=0.05, ge=0, description="simulated time before checking, s")
    max_time: float = Field(default=2.0, gt=0, description="give up after this simulated time, s")


class Output(_Strict):
    """What is written: dumps (interval in steps, columns), thermo interval, precision."""

    dump_every: int | None = Field(default=None, gt=0, description="steps between dumps (none: no dumps)")
    columns: list[SafeName] = Field(
        default_factory=lambda: ["id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"])
    precision: int = Field(default=10, ge=6, le=17, description="significant digits of dumped reals")
    thermo_every: int = Field(default=1000, gt=0, description="steps between thermo lines")

    @field_validator("columns")
    @classmethod
    def _known_columns(cls, v: list[str]) -> list[str]:
        allowed = {"id", "type", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz",
                   "omegax", "omegay", "omegaz", "radius", "mass", "density"}
        bad = [c for c in v if c not in allowed]
        if bad:
            raise ValueError(f"unknown dump column(s) {bad}; allowed: {sorted(allowed)}")
        if len(set(v)) != len(v):
            raise ValueError("dump columns repeat")
        return v


class PairSetup(_Strict):
    """Two grains approaching each other along x (grain 1 at rest at the origin)."""

    material: SafeName
    other_material: SafeName | None = None
    radius: float = Field(gt=0, description="radius of grain 1, m")
    other_radius: float | None = Field(default=None, gt=0, description="radius of grain 2, m")
    speed: float = Field(gt=0, description="relative approach speed, m/s")
    impact_parameter: float = Field(
        default=0.0, ge=0, description="offset of grain 2 along y, m (0 = head-on)")
    gap: float = Field(default=0.05, gt=0, description="initial surface gap / (r1 + r2)")
    duration_contact_times: float = Field(
        default=3.0, gt=1, description="simulated time in units of the Hertz contact time")

    @property
    def radius2(self) -> float:
        """Radius of grain 2, m."""
        return self.other_radius if self.other_radius is not None else self.radius

    @property
    def material2(self) -> str:
        """Material of grain 2."""
        return self.other_material or self.material


class StickingSearch(_Strict):
    """Bisection on the head-on speed for the sticking threshold (docs/physics.md §3; JKR kernel).

    Each bisection step is one short head-on two-grain run at a speed v, m/s; the grains either
    stay in contact (stuck) or separate (bounced).  The search starts from ``[lo, hi]`` (lo must
    stick, hi must bounce) and stops when the bracket's half width is at most ``tolerance``
    times its midpoint, the reported speed.  ``pair.speed`` is not used by the search.
    """

    find: bool = Field(default=True, description="run the search (false: an ordinary pair run)")
    lo: float = Field(gt=0, description="lower end of the initial bracket, m/s (must stick)")
    hi: float = Field(gt=0, description="upper end of the initial bracket, m/s (must bounce)")
    tolerance: float = Field(
        default=1e-3, gt=0, le=0.1,
        description="relative half width of the final bracket (dimensionless)")
    max_steps: int = Field(default=60, ge=1, le=200, description="bisection steps at most")
    verify: int = Field(
        default=3, ge=0, le=20,
        description="extra speeds spread over the initial bracket, checked against the final "
                    "bracket (the outcome must be monotone in speed)")
    max_jkr_times: float = Field(
        default=500.0, gt=0,
        description="contact time per run at most, in JKR times t_c, before it counts as undecided")
    align_touching: bool = Field(
        default=True,
        description="start grain 2 so that the grains touch half a step before a force "
                    "evaluation (the contact's first kick then matches the continuous impulse "
                    "to O(dt^2) and the outcome is monotone in speed); false: the scene's "
                    "pair.gap, whose touching phase varies with the speed")

    @field_validator("hi")
    @classmethod
    def _hi_above_lo(cls, v: float, info) -> float:
        lo = info.data.get("lo")
        if lo is not None and v <= lo:
            raise ValueError(f"must be above sticking.lo = {lo!r} m/s")
        return v

    @field_validator("max_steps")
    @classmethod
    def _enough_steps(cls, v: int, info) -> int:
        lo, hi, tol = (info.data.get(k) for k in ("lo", "hi", "tolerance"))
        if None not in (lo, hi, tol) and hi > lo:
            need = math.ceil(math.log2(max((hi - lo) / (2.0 * tol * lo), 1.0)))
            if v < need:
                raise ValueError(f"halving [{lo!r}, {hi!r}] m/s to a relative half width of "
                                 f"{tol!r} takes up to {need} steps: raise max_steps or "
                                 "the tolerance")
        return v


class Numerics(_Strict):
    """Numerical knobs that trade accuracy or safety for time (not physics)."""

    skin_fraction: float = Field(
        default=0.4, gt=0, le=4.0,
        description="neighbour-list skin as a fraction of the largest radius in the scene "
                    "(the projectile's in impact and penetration scenes)")


class AggregateSetup(_Strict):
    """Two dust aggregates (BPCA or BCCA) colliding along x, centre of mass at rest."""

    material: SafeName
    radius: float = Field(gt=0, description="monomer radius, m")
    structure: Literal["BPCA", "BCCA", "BAM"] = Field(
        default="BPCA", description="BPCA, BCCA, or BAM (ballistic aggregation with migration: "
        "compact aggregates of chosen coordination and filling factor, jkr_kernel/migration.py)")
    sizes: Annotated[list[Annotated[int, Field(le=1_000_000)]],
                     Field(min_length=2, max_length=2)] = Field(
        description="grains in each aggregate")
    speed: float = Field(gt=0, description="relative speed, m/s")
    impact_parameter: float = Field(
        default=0.0, ge=0, lt=1,
        description="offset / (R_c,a + R_c,b), R_c = sqrt(5/3) R_g (0 = head-on)")
    duration_crossings: float = Field(
        default=3.0, gt=0, description="simulated time in units of (R_c,a + R_c,b) / speed")
    min_duration_jkr_times: float = Field(
        default=200.0, gt=0, description="... but at least this many JKR times t_c")
    migrations: float = Field(
        default=1.0, ge=0, le=2,
        description="BAM only: mean migrations of each added grain after its first contact, "
        "0 to 2 (mean coordination about 2 (1 + migrations))")
    launch_disk: float = Field(
        default=1.0, ge=0, le=1,
        description="BAM only: launch-disk radius over the aggregate's extent + 2 r (1: whole "
        "cross-section, 0: every shot aimed at the centre of mass; smaller is denser)")
    shots: int = Field(
        default=1, ge=1, le=100,
        description="BAM only: candidate positions per added grain, the most central kept "
        "(more is denser)")

    @field_validator("sizes")
    @classmethod
    def _positive_sizes(cls, v: list[int]) -> list[int]:
        if min(v) < 1:
            raise ValueError("aggregate sizes must be >= 1 grain")
        return v


class DropSetup(_Strict):
    """One grain moving straight down onto the floor (a plane wall at z = 0)."""

    material: SafeName
    radius: float = Field(gt=0, description="m")
    speed: float = Field(gt=0, description="impact speed, m/s")
    gap: float = Field(default=0.05, gt=0, description="initial gap / radius")
    wall_material: SafeName | None = Field(default=None, description="default: the grain material")
    duration_contact_times: float = Field(
        default=3.0, gt=1, description="simulated time in units of the Hertz contact time")

    @property
    def wall(self) -> str:
        """The wall's material."""
        return self.wall_material or self.material


class PileSetup(_Strict):
    """Identical grains at rest on a jittered simple-cubic lattice in the container, filled
    layer by layer from the floor, settling under gravity for ``duration``.

    The lattice spacing is a = (container x edge) / ``sites_per_row`` along x, y and z; site
    (i, j, k) sits at container.lo + ((i, j, k) + 1/2) a, and each coordinate is moved by a
    uniform random offset in +-``jitter`` d (d = 2 r; seeded by the scene's ``seed``).
    """

    material: SafeName
    radius: float = Field(gt=0, description="grain radius, m")
    count: int = Field(gt=0, le=100_000, description="grains")
    sites_per_row: int = Field(ge=1, le=1000, description="lattice sites along x and along y")
    jitter: float = Field(default=0.0, ge=0, description="largest offset of a coordinate from "
                          "its lattice site, grain diameters")
    duration: float = Field(gt=0, description="simulated time, s (rounded up to whole "
                            "output.thermo_every intervals, the kinetic-energy samples)")
    window_margin: float = Field(
        default=1.0, gt=0, description="distance of the porosity window from the side walls, "
        "the floor and the free surface, grain diameters")


class SceneBase(_Strict):
    """Fields every scene has."""

    name: SafeName
    description: SafeText = ""
    engine: Literal["liggghts", "jkr"] | None = None
    effects: list[EffectName] = Field(default_factory=list)
    materials: dict[SafeName, Material] = Field(default_factory=dict)
    contact: Contact
    gravity: Gravity = Field(default_factory=Gravity)
    time: TimeControl = Field(default_factory=TimeControl)
    output: Output = Field(default_factory=Output)
    numerics: Numerics = Field(default_factory=Numerics)
    seed: int = Field(default=1, ge=0, description="seed for every random choice of the scene")
    #: The folder relative paths in the scene (``bed.scene``) resolve from: that of the file
    #: that names them (None: the current directory).  Not a field: not part of the scene's
    #: data, its TOML or its case id (:mod:`orchestrator.scene.sources`, ``base_dir``).
    _base_dir: Path | None = PrivateAttr(default=None)

    @field_validator("name")
    @classmethod
    def _safe_name(cls, v: str) -> str:
        if not _NAME.match(v):
            raise ValueError("scene name may contain letters, digits, '_', '.', '-' only "
                             "(it names the run directory)")
        return v

    @field_validator("effects")
    @classmethod
    def _unique_effects(cls, v: list[str]) -> list[str]:
        if len(set(v)) != len(v):
            raise ValueError("effects repeat")
        return v

    def has(self, effect: str) -> bool:
        """Whether the scene calls for ``effect``."""
        return effect in self.effects

    def __eq__(self, other: object) -> bool:
        """Scenes are equal when their data are (where their relative paths resolve from,
        ``_base_dir``, is not part of the data)."""
        if not isinstance(other, BaseModel):
            return NotImplemented
        return type(self) is type(other) and self.__dict__ == other.__dict__


class BedScene(SceneBase):
    """Granular bed preparation: pour, settle, save."""

    kind: Literal["bed"]
    grains: Grains
    container: Container
    settle: Settle = Field(default_factory=Settle)


class PairScene(SceneBase):
    """Two-grain collision (or, with ``sticking``, a bisection for the sticking threshold)."""

    kind: Literal["pair"]
    pair: PairSetup
    sticking: StickingSearch | None = None

    @property
    def finds_sticking(self) -> bool:
        """Whether the scene asks for the sticking-threshold search."""
        return self.sticking is not None and self.sticking.find

    def sticking_problems(self) -> list[tuple[str, object, str]]:
        """Whole-scene checks of the sticking search, as ``(field, value, reason)``."""
        if not self.finds_sticking:
            return []
        probs: list[tuple[str, object, str]] = []
        if not self.has("adhesion"):
            probs.append(("sticking.find", True, "the sticking threshold needs JKR adhesion: add "
                          "'adhesion' to effects (contact.model = 'jkr'; JKR kernel only)"))
        if self.pair.impact_parameter != 0.0:
            probs.append(("pair.impact_parameter", self.pair.impact_parameter,
                          "the sticking search is head-on (the model's energy balance, "
                          "0.9355 F_c delta_c, holds there): set 0"))
        if self.engine == "liggghts":
            probs.append(("engine", self.engine, "LIGGGHTS has no JKR adhesion: the sticking "
                          "search runs on the JKR kernel (engine 'jkr', the default)"))
        return probs


class BedSource(_Strict):
    """Where an impact or penetration scene gets its settled bed: a bed scene (preset name or
    TOML path, with overrides) that is run first, or reused when it already finished."""

    scene: SafeRelPath = Field(description="bed preset name or TOML path")
    set: list[SafeOverride] = Field(default_factory=list, description="FIELD=VALUE overrides of the bed")
    allow_stiffness_switch: bool = Field(
        default=False,
        description="let contact.softening differ from the bed's; refused at set-up when the "
                    "elastic energy the switch can inject exceeds 1 % of the impact energy")


class Projectile(_Strict):
    """A spherical projectile fired at the bed's surface."""

    material: SafeName
    radius: float = Field(gt=0, description="m")
    speed: float = Field(gt=0, description="impact speed, m/s")
    angle: float = Field(default=90.0, gt=0, le=90, description="degrees above the horizontal")
    gap: float = Field(default=0.5, ge=0, description="initial gap above the surface, projectile radii")
    aim: list[float] = Field(
        default_factory=lambda: [0.0, 0.0], min_length=2, max_length=2,
        description="offset (x, y) of the aim point from the centre of the bed's floor, m; on a "
                    "periodic bed another aim is another, nearly independent, impact on it")
    softening: float | None = Field(
        default=None, gt=0, le=1,
        description="E_sim / E_real of the projectile alone (None: contact.softening); a soft "
                    "projectile material (plastic) softened with the grains would make "
                    "projectile-grain contacts the softest in the scene")


class ImpactControl(_Strict):
    """When the impact run stops: the kinetic energy of all grains has fallen below
    ``ke_fraction`` of the projectile's impact energy (the crater cannot grow any more) after
    at least ``min_time``; ``max_time`` caps the run."""

    ke_fraction: float = Field(default=1e-3, gt=0, lt=1)
    check_every: int = Field(default=2000, gt=0, description="steps between checks")
    min_time: float = Field(default=0.02, ge=0, description="s")
    max_time: float = Field(default=0.5, gt=0, description="s")
    ejecta_every: int = Field(default=200, gt=0,
                              description="steps between dumps of the grains above the surface")
    profile_every: int = Field(default=5000, gt=0,
                               description="steps between full dumps (crater profile in time)")


class PenetrationControl(_Strict):
    """When a penetration run stops: the projectile has slowed below ``stop_speed_fraction`` of
    its impact speed (after ``min_time``), or ``max_time``.  The projectile's depth, velocity and
    total force are recorded every ``track_every`` steps; no full dumps unless output asks."""

    stop_speed_fraction: float = Field(default=0.02, gt=0, lt=1)
    check_every: int = Field(default=500, gt=0, description="steps between checks")
    min_time: float = Field(default=0.005, ge=0, description="s")
    max_time: float = Field(default=0.2, gt=0, description="s")
    track_every: int = Field(default=20, gt=0, description="steps between projectile records")
    fit_from_depth: float = Field(
        default=0.5, ge=0,
        description="the drag fit uses samples from this depth below first contact on, in "
                    "projectile radii: the entry transient (a collisional force spike of several "
                    "times 1/2 rho_t S v^2 while the cap first meets grains, over by 0.45 R in "
                    "penetration-quick) is left out; at 0.5 the cap's section is 0.75 S")


class _ProjectileIntoBed(SceneBase):
    """A projectile fired into a bed settled by a bed scene."""

    bed: BedSource
    projectile: Projectile


class ImpactScene(_ProjectileIntoBed):
    """Projectile impact cratering into a settled bed."""

    kind: Literal["impact"]
    crater: ImpactControl = Field(default_factory=ImpactControl)

    @property
    def control(self) -> ImpactControl:
        """The run-control section."""
        return self.crater


class PenetrationScene(_ProjectileIntoBed):
    """Low-speed penetration of a large sphere into a settled bed (granular drag)."""

    kind: Literal["penetration"]
    penetration: PenetrationControl = Field(default_factory=PenetrationControl)

    @property
    def control(self) -> PenetrationControl:
        """The run-control section."""
        return self.penetration


class HornSetup(_Strict):
    """Sampler-horn geometry (m) and its wall material."""

    cylinder_radius: float = Field(default=0.1, gt=0, description="inner radius, m")
    cylinder_length: float = Field(default=0.6, gt=0, description="m")
    cone_length: float = Field(default=0.4, gt=0, description="m")
    top_radius: float = Field(default=0.03, gt=0, description="radius at the catcher entrance, m")
    catcher_height: float = Field(default=0.05, gt=0, description="top part counted as catcher, m")
    sections: int = Field(default=48, ge=8, le=720, description="facets around the axis")
    wall_material: SafeName = "aluminium"

    @model_validator(mode="after")
    def _shape(self) -> "HornSetup":
        if self.top_radius > self.cylinder_radius:
            raise ValueError("horn.top_radius must not exceed horn.cylinder_radius (the cone narrows)")
        if self.catcher_height >= self.cylinder_length + self.cone_length:
            raise ValueError("horn.catcher_height must be shorter than the horn")
        return self


class HornGrains(_Strict):
    """One layer of grains laid on the floor inside the horn."""

    material: SafeName
    radius: float = Field(gt=0, description="m")
    count: int = Field(gt=0)


class Launch(_Strict):
    """Launch speeds from the Housen & Holsapple (2011) ejecta law (docs/physics.md §2) for the
    impact of a projectile at the horn's centre; each grain leaves at the speed v(x) of its
    distance x from the centre, radially outward at ``angle`` above the horizontal."""

    projectile_radius: float = Field(default=4.2e-3, gt=0, description="m (5 g tantalum: 4.2 mm)")
    projectile_density: float = Field(default=16650.0, gt=0, description="kg/m^3")
    projectile_speed: float = Field(default=300.0, gt=0, description="m/s")
    target_bulk_density: float = Field(default=1500.0, gt=0, description="kg/m^3")
    angle: float = Field(default=45.0, gt=0, le=90, description="degrees above the horizontal")
    min_distance: float | None = Field(
        default=None, gt=0,
        description="no grains closer than this to the axis, m (default 1.2 n1 a, the footprint)")
    max_time: float = Field(default=1.5, gt=0, description="s")
    check_every: int = Field(default=5000, gt=0, description="steps between stop checks")
    catch_every: int = Field(default=500, gt=0, description="steps between catcher dumps")


class HornScene(SceneBase):
    """Grains launched up the sampler horn in microgravity; how much reaches the catcher."""

    kind: Literal["horn"]
    horn: HornSetup = Field(default_factory=HornSetup)
    grains: HornGrains
    launch: Launch = Field(default_factory=Launch)


class DropScene(SceneBase):
    """A grain bouncing on a plane wall (restitution, contact time; engine cross-check)."""

    kind: Literal["drop"]
    drop: DropSetup


class AggregateScene(SceneBase):
    """A collision of two dust aggregates (JKR kernel)."""

    kind: Literal["aggregate"]
    aggregates: AggregateSetup


class PileScene(SceneBase):
    """A prepared pile settling in its container (both engines; the engines' cross-check)."""

    kind: Literal["pile"]
    pile: PileSetup
    container: Container


ProjectileScene = (ImpactScene, PenetrationScene)
Scene = Annotated[Union[BedScene, PairScene, ImpactScene, PenetrationScene, HornScene,
                        AggregateScene, DropScene, PileScene], Field(discriminator="kind")]
SceneModel = Union[BedScene, PairScene, ImpactScene, PenetrationScene, HornScene, AggregateScene,
                   DropScene, PileScene]
